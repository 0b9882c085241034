"""The one table of shaper designs, and the constructors built on it.

Adding a shaper is adding a pure function (``dzvload.shapers.lumped`` or ``.distributed``)
and a row in :data:`SHAPERS` (Klipper ``shaper_defs.py`` pattern).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any, Callable, Sequence

from dzvload.errors import InputError, number
from dzvload.shapers import distributed, lumped
from dzvload.shapers.base import DistributedDelay, ImpulseTrain, Shaper

__all__ = ["ParamDef", "ShaperDef", "SHAPERS", "design", "from_params", "from_impulses", "identity",
           "DCGainWarning"]


class DCGainWarning(UserWarning):
    """A feed-forward element whose steady-state gain S(0) is not 1."""


@dataclass(frozen=True)
class ParamDef:
    """A design parameter with its default and allowed interval.

    Attributes
    ----------
    name : str
        Keyword name (``alpha``, ``vtol``).
    default : float
        Default value.
    low, high : float
        Interval bounds; ``open_low``/``open_high`` exclude them.
    unit : str
        Unit of the parameter ("-" for ratios).
    """

    name: str
    default: float
    low: float
    high: float
    open_low: bool = False
    open_high: bool = False
    unit: str = "-"

    @property
    def allowed(self) -> str:
        lo = "<" if self.open_low else "<="
        hi = "<" if self.open_high else "<="
        return f"{self.low:g} {lo} {self.name} {hi} {self.high:g}"

    def check(self, value: Any) -> float:
        x = number(self.name, value)
        ok_lo = x > self.low if self.open_low else x >= self.low
        ok_hi = x < self.high if self.open_high else x <= self.high
        if not (ok_lo and ok_hi):
            raise InputError(self.name, value, self.allowed)
        return x


ALPHA = ParamDef("alpha", 0.25, 0.0, 1.0)

#: alphas closer to 1 than this are taken as exactly 1 (ZV form): a distributed part shorter
#: than 1e-6 T changes S(s) by < 1e-6 at |s| T < 1 but would cost accuracy in ``apply``
#: (its weight B / ((1 - alpha) T) grows without bound).
ALPHA_SNAP = 1e-6


def _alpha(value: Any) -> float:
    a = ALPHA.check(value)
    return 1.0 if 1.0 - a < ALPHA_SNAP else a
VTOL = ParamDef("vtol", 0.05, 0.0, 1.0, open_low=True, open_high=True)


@dataclass(frozen=True)
class ShaperDef:
    """One row of the shaper table.

    Attributes
    ----------
    name : str
        Kind name used by :func:`design` and the CLI ``--type``.
    function : callable
        Pure design function ``(omega, zeta, **params)``; lumped ones return
        ``(amplitudes, times)``, distributed ones ``(A, T)``.
    zeta_max : float
        Largest damping ratio for which the design exists and is computed (``zeta >= 0``).
    params : tuple of ParamDef
        Extra design parameters.
    structure : str
        ``"lumped"`` or ``"distributed"``.
    reference : str
        Source of the design equations.
    """

    name: str
    function: Callable[..., tuple]
    zeta_max: float
    params: tuple[ParamDef, ...]
    structure: str
    reference: str

    @property
    def zeta_allowed(self) -> str:
        return f"0 <= zeta <= {self.zeta_max:g} for {self.name}" + (" (zeta < 1)" if self.zeta_max > 0.99 else "")


#: The shaper table: name -> definition with its valid damping range.
SHAPERS: dict[str, ShaperDef] = {
    row.name: row
    for row in (
        ShaperDef("zv", lumped.zv, 0.9999, (), "lumped", "Eq. 3-5; Singer & Seering 1990"),
        ShaperDef("zvd", lumped.zvd, 0.9999, (), "lumped", "Singer & Seering 1990"),
        ShaperDef("zvdd", lumped.zvdd, 0.9999, (), "lumped", "Singer & Seering 1990"),
        ShaperDef("ei", lumped.ei, 0.6, (VTOL,), "lumped", "Singhose, Seering & Singer 1994 (constraints solved)"),
        ShaperDef("ei2", lumped.ei2, 0.4, (VTOL,), "lumped", "Singhose, Porter, Tuttle & Singer 1997 (constraints solved)"),
        ShaperDef("ei3", lumped.ei3, 0.25, (VTOL,), "lumped", "Singhose, Porter, Tuttle & Singer 1997 (constraints solved)"),
        ShaperDef("dzv", distributed.dazv, distributed.ZETA_MAX, (ALPHA,), "distributed",
                  "Eq. 1, 2, 6 (Vyhlidal et al. 2013), exact zero placement"),
    )
}


#: Other names accepted by :func:`design` (not listed as kinds of their own).
_ALIASES = {"dazv": "dzv"}


def design(kind: str, omega: float, zeta: float, **params: Any) -> Shaper:
    """Design a shaper that cancels the mode (omega, zeta).

    Parameters
    ----------
    kind : str
        One of :data:`SHAPERS`: ``"zv", "zvd", "zvdd", "ei", "ei2", "ei3", "dzv"``.
    omega : float
        Natural frequency of the mode [rad/s], > 0.
    zeta : float
        Damping ratio of the mode [-], within the kind's range (``0 <= zeta < 1``).
    **params
        ``alpha`` [-] for ``dzv`` (default 0.25; 0 is DZV, 1 is ZV; ``1 - alpha < 1e-6`` is
        taken as 1), ``vtol`` [-] for the EI family (default 0.05).

    Returns
    -------
    Shaper

    Raises
    ------
    InputError
        ``where`` is ``type``, ``omega``, ``zeta`` or the parameter name.
    """
    name = str(kind).lower()
    name = _ALIASES.get(name, name)
    row = SHAPERS.get(name)
    if row is None:
        raise InputError("type", kind, "one of " + ", ".join(SHAPERS))
    w = number("omega", omega)
    if w <= 0:
        raise InputError("omega", omega, "omega > 0 [rad/s]")
    z = number("zeta", zeta)
    if not (0.0 <= z <= row.zeta_max):
        raise InputError("zeta", zeta, row.zeta_allowed)
    known = {p.name: p for p in row.params}
    for key in params:
        if key not in known:
            allowed = ", ".join(known) or "none"
            raise InputError(key, params[key], f"not a parameter of {name} (its parameters: {allowed})")
    values = {p.name: p.check(params.get(p.name, p.default)) for p in row.params}
    if "alpha" in values:
        values["alpha"] = _alpha(values["alpha"])
    if row.structure == "lumped":
        amps, times = row.function(w, z, **values)
        factor: ImpulseTrain | DistributedDelay = ImpulseTrain(tuple(amps), tuple(times))
    else:
        A, B, tau = distributed.dazv_normalised(z, values["alpha"])
        T = tau / w
        factor = ImpulseTrain((A, B), (0.0, T)) if values["alpha"] == 1.0 else DistributedDelay(A, B, T, values["alpha"])
    return Shaper(kind=name, factors=(factor,), omega=w, zeta=z, params=values)


def from_params(A: float, T: float, alpha: float) -> Shaper:
    """Shaper given by printed D^alpha ZV parameters (Eq. 2, 6), e.g. Eq. 18.

    Parameters
    ----------
    A : float
        Direct gain [-], ``0 <= A <= 1``.
    T : float
        Overall delay [s], > 0.
    alpha : float
        Lumped fraction of the delay [-], ``0 <= alpha <= 1`` (1: ZV form ``A + (1-A) e^{-sT}``).

    Returns
    -------
    Shaper
        ``kind = "params"``; use :meth:`Shaper.cancelled_mode` to see which mode it cancels.
    """
    a = number("A", A)
    if not (0.0 <= a <= 1.0):
        raise InputError("A", A, "0 <= A <= 1")
    t = number("T", T)
    if t <= 0:
        raise InputError("T", T, "T > 0 [s]")
    al = _alpha(alpha)
    b = 1.0 - a
    if al < 1.0:
        factor: ImpulseTrain | DistributedDelay = DistributedDelay(a, b, t, al)
    else:
        pairs = [(c, d) for c, d in ((a, 0.0), (b, t)) if c != 0.0]
        factor = ImpulseTrain(tuple(c for c, _ in pairs), tuple(d for _, d in pairs))
    return Shaper(kind="params", factors=(factor,), params={"A": a, "T": t, "alpha": al})


def from_impulses(amplitudes: Sequence[float], times: Sequence[float]) -> Shaper:
    """Shaper given by explicit impulse amplitudes [-] and times [s] (strictly increasing, >= 0).

    Warns with :class:`DCGainWarning` when the amplitudes do not sum to 1 (to 1e-9).
    """
    try:
        amps = tuple(number("amplitudes", a) for a in amplitudes)
        ts = tuple(number("times", t) for t in times)
    except TypeError:
        raise InputError("amplitudes", amplitudes, "sequences of numbers") from None
    if len(amps) != len(ts) or not amps:
        raise InputError("amplitudes", len(amps), f"as many amplitudes as times ({len(ts)}), at least one")
    kept = [(a, t) for a, t in zip(amps, ts) if a != 0.0]
    if not kept:
        raise InputError("amplitudes", amplitudes, "at least one non-zero amplitude")
    train = ImpulseTrain(tuple(a for a, _ in kept), tuple(t for _, t in kept))
    shaper = Shaper(kind="impulses", factors=(train,))
    if abs(shaper.dc_gain - 1.0) > 1e-9:
        warnings.warn(f"impulse amplitudes sum to {shaper.dc_gain:.10g}, not 1: DC gain is not unity",
                      DCGainWarning, stacklevel=2)
    return shaper


def identity() -> Shaper:
    """The ``none`` controller: ``S(s) = 1`` with the full Shaper interface."""
    return Shaper(kind="none", factors=())
