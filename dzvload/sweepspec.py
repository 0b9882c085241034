"""The ``sweep`` section of a study: its own pydantic v2 models (``extra="forbid"``).

A sweep varies numeric fields of a study (by their path, e.g. ``controllers[3].omega``,
``maneuver.amplitude_deg``) and the uncertain parameters of the plant (``plant.modes[0].omega_scale``,
``plant.input_gain[elevator]``; see :mod:`dzvload.sweep.paths`). A parameter is either a
*grid* axis (explicit ``values`` or ``grid: {low, high, num}``) or a *sampled* parameter
(``distribution``: any continuous distribution of :mod:`scipy.stats`, drawn by seeded Monte
Carlo or Latin hypercube). The sweep points are the full-factorial product of the grid axes
crossed with ``samples`` draws of the sampled parameters (the same draws in every grid
cell: common random numbers).

YAML example::

    sweep:
      seed: 7
      method: lhs              # or random
      samples: 64
      parameters:
        - path: controllers[DZV].omega
          grid: {low: 5.5, high: 6.5, num: 3}
        - path: plant.modes[0].omega_scale
          distribution: {name: norm, loc: 1.0, scale: 0.05}
        - path: plant.modes[*].zeta_scale
          distribution: {name: uniform, loc: 0.5, scale: 1.0}
      tune:
        controller: DZV
        variables:
          - {path: controllers[DZV].omega, low: 4.0, high: 8.0}
          - {path: controllers[DZV].zeta, low: 0.02, high: 0.3}
        objective: {signal: Mx, metric: peak, statistic: max}
        max_delay: 0.2

This module imports only pydantic at module level, so the study schema can import it cheaply.
"""

from __future__ import annotations

import re
from typing import Annotated, Any, Literal, Optional

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

# A path: a name, then any number of ".name", "[int]", "[*]" or "[key]" selectors.
PATH_RE = re.compile(r"^[A-Za-z_]\w*(?:\.[A-Za-z_]\w*|\[(?:\d+|\*|[^\[\]\s]+)\])*$")


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class Distribution(_Model):
    """A continuous distribution of :mod:`scipy.stats`, frozen with its parameters.

    The value drawn for a unit-uniform number ``u`` is ``getattr(scipy.stats, name)(*args,
    loc=loc, scale=scale).ppf(u)`` (inverse-CDF transform; this is what makes Latin
    hypercube sampling of any distribution possible).
    """

    name: str = Field(description="scipy.stats continuous distribution name: uniform, norm, truncnorm, lognorm, triang, beta, ...")
    args: list[float] = Field(default_factory=list, description="Shape parameters in scipy's order (e.g. truncnorm: [a, b]).")
    loc: float = Field(0.0, description="Location (unit of the swept field).")
    scale: float = Field(1.0, gt=0.0, description="Scale (unit of the swept field).")

    @model_validator(mode="after")
    def _check(self) -> "Distribution":
        import math

        import scipy.stats as st

        dist = getattr(st, self.name, None)
        if not isinstance(dist, st.rv_continuous):
            raise ValueError(f"unknown continuous distribution {self.name!r}; use a scipy.stats name such as uniform, norm, truncnorm, lognorm")
        try:
            frozen = dist(*self.args, loc=self.loc, scale=self.scale)
            mid = float(frozen.ppf(0.5))
        except Exception as exc:  # scipy raises TypeError for a wrong number of shapes
            raise ValueError(f"{self.name}{tuple(self.args)}: {exc}") from None
        if not math.isfinite(mid):
            raise ValueError(f"{self.name} with args={self.args}, loc={self.loc}, scale={self.scale} is not a valid distribution")
        return self

    def frozen(self):
        """The frozen :mod:`scipy.stats` distribution."""
        import scipy.stats as st

        return getattr(st, self.name)(*self.args, loc=self.loc, scale=self.scale)


class Grid(_Model):
    """``num`` equally spaced values from ``low`` to ``high`` inclusive (``numpy.linspace``)."""

    low: float = Field(description="First grid value (unit of the swept field).")
    high: float = Field(description="Last grid value (unit of the swept field).")
    num: int = Field(ge=1, description="Number of equally spaced values from low to high.")


class SweepParameter(_Model):
    """One swept quantity: a grid axis (``values`` or ``grid``) or a sampled one (``distribution``)."""

    path: str = Field(description="Study field (controllers[3].omega, maneuver.amplitude_deg, ...) or plant uncertainty (plant.modes[0].omega_scale, ...).")
    values: Optional[list[float]] = Field(None, min_length=1, description="Explicit grid values (unit of the field).")
    grid: Optional[Grid] = Field(None, description="Equally spaced values {low, high, num} (full factorial with the other grids).")
    distribution: Optional[Distribution] = Field(None, description="A scipy.stats distribution sampled by the Monte Carlo / Latin hypercube method.")

    @field_validator("path")
    @classmethod
    def _path_syntax(cls, v: str) -> str:
        if not PATH_RE.match(v):
            raise ValueError(f"{v!r} is not a field path like controllers[3].omega or plant.modes[0].omega_scale")
        return v

    @model_validator(mode="after")
    def _one_kind(self) -> "SweepParameter":
        given = [k for k in ("values", "grid", "distribution") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError(f"give exactly one of values, grid, distribution (got {given or 'none'})")
        return self

    @property
    def sampled(self) -> bool:
        """True for a parameter drawn from a distribution."""
        return self.distribution is not None


class TuneVariable(_Model):
    """A design variable of ``dzvload tune``: a study field path and its bounds."""

    path: str = Field(description="Field of the tuned controller, e.g. controllers[DZV].omega [rad/s].")
    low: float = Field(description="Lower bound of the tuned variable (unit of the field).")
    high: float = Field(description="Upper bound of the tuned variable (unit of the field).")
    integer: bool = Field(False, description="Integer-valued (e.g. a number of cascaded stages).")

    @field_validator("path")
    @classmethod
    def _path_syntax(cls, v: str) -> str:
        if not PATH_RE.match(v) or v.startswith("plant."):
            raise ValueError(f"{v!r} is not a study field path like controllers[3].omega")
        return v

    @model_validator(mode="after")
    def _bounds(self) -> "TuneVariable":
        if not self.low < self.high:
            raise ValueError(f"low ({self.low}) must be below high ({self.high})")
        return self


class TuneObjective(_Model):
    """What ``dzvload tune`` minimises: a statistic over all mass cases and sweep points.

    For each case the value is metric ``metric`` of output ``signal`` (e.g. the peak of Mx);
    with ``relative: true`` it is divided by the same case's value without feed-forward
    (the SAS-only baseline, so 1 - Eq. 26 / 100). The cases are then reduced by
    ``statistic``: ``max`` (worst case), ``mean``, or ``quantile`` (with ``q``).
    """

    signal: str = Field("Mx", description="Output name, e.g. Mx, Fz, eta_z_law.")
    metric: str = Field("peak", description="Metric name as the runner reports it, e.g. peak, total_absorbed.")
    statistic: Literal["max", "mean", "quantile"] = Field("max", description="How the objective metric is reduced over mass cases and sweep points.")
    q: Optional[float] = Field(None, gt=0.0, lt=1.0, description="Quantile for statistic: quantile.")
    relative: bool = Field(True, description="Divide by the SAS-only value of the same case.")

    @model_validator(mode="after")
    def _q(self) -> "TuneObjective":
        if (self.statistic == "quantile") != (self.q is not None):
            raise ValueError("q is given exactly when statistic is quantile")
        return self


class TuneSpec(_Model):
    """``dzvload tune``: shaper parameters minimising an objective under a delay bound."""

    controller: str = Field(description="Name of the study's controller (a shaper) to tune.")
    variables: list[TuneVariable] = Field(min_length=1, description="Controller fields to tune, with their bounds.")
    objective: TuneObjective = Field(default_factory=TuneObjective, description="What to minimise (signal, metric, statistic).")
    max_delay: Optional[float] = Field(
        None, gt=0.0, description="Bound on the added equivalent time delay of the tuned element [s] (DC group delay)."
    )
    maxiter: int = Field(30, ge=1, description="Differential-evolution generations.")
    popsize: int = Field(8, ge=2, description="Population size multiplier (scipy's popsize).")
    seed: Optional[int] = Field(None, ge=0, description="Optimizer seed (default: sweep.seed).")
    tol: float = Field(1e-3, gt=0.0, description="Relative convergence tolerance.")
    polish: bool = Field(True, description="Finish with a bounded Nelder-Mead from the best member.")


class SweepSpec(_Model):
    """The ``sweep`` section of a study."""

    parameters: list[SweepParameter] = Field(default_factory=list, description="Swept fields (by study path) and model uncertainties, each with values, a grid or a distribution.")
    method: Literal["random", "lhs"] = Field("lhs", description="How sampled parameters are drawn.")
    samples: Optional[int] = Field(None, ge=1, description="Draws of the sampled parameters (required when any parameter has a distribution).")
    seed: int = Field(0, ge=0, description="Every draw derives from (seed, global sample index).")
    batch_points: int = Field(
        8, ge=1, description="Sweep points per batched engine call. Part of the numerical definition: results are bit-identical for a fixed value."
    )
    chunk_points: Optional[int] = Field(
        None, ge=1, description="Sweep points per stored chunk (a multiple of batch_points; default: chosen by the executor)."
    )
    signals: Optional[list[str]] = Field(
        None, min_length=1, description="Signals whose metrics are stored (default: metrics.loads, eta_z_law and metrics.delay_signals)."
    )
    metrics: Optional[list[str]] = Field(
        None, min_length=1, description="Metrics stored (default: every metric of the runner: peak, total_absorbed, peak_reduction, ...)."
    )
    elastic_states: Optional[str] = Field(
        None, description="Regular expression matching the names of the elastic states (for plant.modes paths; default: the plant's own list)."
    )
    tune: Optional[TuneSpec] = Field(None, description="Robust tuning problem of dzvload tune.")

    @field_validator("elastic_states")
    @classmethod
    def _regex(cls, v: Optional[str]) -> Optional[str]:
        if v is not None:
            try:
                re.compile(v)
            except re.error as exc:
                raise ValueError(f"not a regular expression: {exc}") from None
        return v

    @model_validator(mode="after")
    def _check(self) -> "SweepSpec":
        sampled = [p for p in self.parameters if p.sampled]
        if sampled and self.samples is None:
            raise ValueError("samples is required when a parameter has a distribution")
        if not sampled and self.samples not in (None, 1):
            raise ValueError("samples is only meaningful with a parameter that has a distribution")
        paths = [p.path for p in self.parameters]
        dup = sorted({p for p in paths if paths.count(p) > 1})
        if dup:
            raise ValueError(f"parameter paths given twice: {dup}")
        if self.chunk_points is not None and self.chunk_points % self.batch_points:
            raise ValueError(f"chunk_points ({self.chunk_points}) must be a multiple of batch_points ({self.batch_points})")
        return self


class TradeoffGrid(_Model):
    """``num`` equally spaced values from ``low`` to ``high`` (``low < high``), or ``geometric`` spacing."""

    low: float = Field(description="First value (unit of the field).")
    high: float = Field(description="Last value, above low (unit of the field).")
    num: int = Field(ge=2, le=200, description="Number of values.")
    geometric: bool = Field(False, description="Geometric spacing (numpy.geomspace; low > 0) instead of linear.")

    @model_validator(mode="after")
    def _increasing(self) -> "TradeoffGrid":
        if not self.high > self.low:
            raise ValueError(f"high = {self.high} must be above low = {self.low} (an empty or inverted range)")
        if self.geometric and not self.low > 0:
            raise ValueError(f"low = {self.low} must be > 0 for a geometric grid")
        return self

    def values(self) -> list[float]:
        import numpy as np

        f = np.geomspace if self.geometric else np.linspace
        return [float(x) for x in f(self.low, self.high, self.num)]


class TradeoffParameter(_Model):
    """One design parameter of a family: a field of its controller and the values it takes."""

    path: str = Field(description="Field of the family's controller: omega, zeta, params.order, params.q, params.alpha, stages[1].omega, ...")
    values: Optional[list[float]] = Field(None, min_length=1, description="Explicit values (unit of the field).")
    grid: Optional[TradeoffGrid] = Field(None, description="Equally (or geometrically) spaced values {low, high, num}.")

    @model_validator(mode="after")
    def _one_kind(self) -> "TradeoffParameter":
        given = [k for k in ("values", "grid") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError(f"give exactly one of values, grid (got {', '.join(given) or 'none'})")
        return self

    def all_values(self) -> list[float]:
        return list(self.values) if self.values is not None else self.grid.values()


class TradeoffFamily(_Model):
    """A family of feed-forward designs: a controller and the parameters varied over it (full factorial)."""

    name: str = Field(min_length=1, max_length=40, description="Name of the family in tables and figures (a file name too).")
    controller: dict[str, Any] = Field(description=(
        "The family's controller, as an entry of controllers (any feed-forward element; checked by dzvload "
        "tradeoff with each design); its parameters are varied."))
    parameters: list[TradeoffParameter] = Field(min_length=1, description="Varied fields of the controller (full factorial).")

    @field_validator("name")
    @classmethod
    def _name_ok(cls, v: str) -> str:
        bad = [ch for ch in v if not ch.isprintable() or ch in "/\\"]
        if bad or v in (".", ".."):
            raise ValueError("a name of printable characters without '/' or '\\', other than '.' and '..'")
        return v


class TradeoffSpec(_Model):
    """Load reduction against signal lag, per family of feed-forward designs (``dzvload tradeoff``)."""

    families: Optional[list[TradeoffFamily]] = Field(
        None, min_length=1, description=(
            "Families and their design ranges (default: Butterworth and Bessel by cut-off and order, notch by "
            "frequency and Q, ZV, ZVD and EI by design frequency, D^alpha ZV by alpha and design frequency, around "
            "the reference design's frequency; a two-mode cascade when the study has one)."
        )
    )
    reference: Optional[str] = Field(
        None, description="Label of the study controller whose lag sets the equal-lag table (default: DZV, else the first shaper)."
    )
    lag: Literal["delay_q", "delay_theta", "phase_delay", "pitch_rate_time_delay"] = Field(
        "phase_delay", description=(
            "Lag measure of the fronts and the equal-lag table [s]: phase delay of the element at the short-period "
            "frequency (default), the response delay of q or theta against the SAS-only aircraft, or the effective "
            "time delay of the pitch-rate response."
        )
    )
    lags: Optional[list[Annotated[float, Field(gt=0.0)]]] = Field(
        None, description="Further lags [s] of the equal-lag table (default: 0.5, 1.5 and 2 times the reference design's)."
    )
    chunk_points: int = Field(10, ge=1, description="Designs per chunk (the unit of parallel work and of resume).")

    @field_validator("families")
    @classmethod
    def _names_unique(cls, v: Optional[list[TradeoffFamily]]) -> Optional[list[TradeoffFamily]]:
        seen: dict[str, int] = {}
        for i, f in enumerate(v or []):
            if f.name in seen:
                raise ValueError(f"families[{i}].name {f.name!r} is used by families[{seen[f.name]}] too: unique names")
            seen[f.name] = i
        return v
