"""The study file: pydantic v2 schema, YAML loading and one-line error messages.

A study names an aircraft (the built-in surrogate or model files), its mass cases, the
feed-forward controllers to compare (``none`` is the SAS-only reference), the feedback
loop (SAS or CAS, the switch positions of Fig. 6b), the actuator, the pilot manoeuvre,
the simulation grid, and what to measure and report. Every model forbids unknown keys;
every field carries a description with its unit. ``dzvload schema`` prints the JSON
Schema generated from these models.

Units: SI inside (rad, rad/s, s, N, N·m, m/s²). Fields in degrees end in ``_deg`` (or
``_deg_s`` for deg/s); times end in ``_s`` except the paper's symbols ``T`` (shaper
delay [s]); ``omega`` is always rad/s, never Hz or deg/s.

Errors: :func:`load_study` raises :class:`dzvload.errors.InputError` with a one-line
message ``<yaml.path>: <value> - <what is allowed>``, for YAML syntax errors (with the
line), duplicate or unknown keys (listing the allowed ones), wrong types and out-of-range
values. Checks that need the aircraft model (signal names, stability, time step) are done
by :func:`dzvload.run.resolve`, with the same message format.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Annotated, Any, Literal, Optional, Union, get_args

from pydantic import BaseModel, ConfigDict, Discriminator, Field, Tag, ValidationError, field_validator, model_validator

from dzvload.errors import InputError, shown
from dzvload.sweepspec import SweepSpec, TradeoffSpec
from dzvload.validation import Located, error_from_validation
from dzvload.yamlio import parse_yaml

#: Standard plant output names (see :mod:`dzvload.models.statespace`).
STANDARD_OUTPUTS = (
    "alpha", "q", "theta", "nz_cg", "nz_tip_left", "nz_tip_right", "eta_z_law",
    "Fx", "Fy", "Fz", "Mx", "My", "Mz",
)
#: Wing-root loads (Tables A.2/A.3).
LOADS = ("Fx", "Fy", "Fz", "Mx", "My", "Mz")
#: Signals of the actuator recorded by the engine.
ACTUATOR_SIGNALS = ("elevator", "elevator_rate", "elevator_cmd")
#: Signals added by the runner: the pilot's manoeuvre and the feed-forward element's output.
RUNNER_SIGNALS = ("pilot", "feedforward")

def name_problem(v: str) -> Optional[str]:
    """Why *v* cannot name a file or a table row (labels and ids become both), or None.

    Refused: empty, surrounding spaces, the path separators ``/`` and ``\\``, the names
    ``.`` and ``..``, and any character that does not print (control characters such as
    NUL or tab, line breaks, and the format characters of Unicode, e.g. the bidirectional
    overrides that make a name read differently from what it is).
    """
    if not v:
        return "a non-empty name"
    if v.strip() != v:
        return "a name without surrounding spaces"
    if v in (".", ".."):
        return "a name other than '.' and '..'"
    if "/" in v or "\\" in v:
        return "a name without '/' or '\\' (it becomes part of file names)"
    bad = next((ch for ch in v if not ch.isprintable()), None)
    if bad is not None:
        return f"a name of printable characters (U+{ord(bad):04X} is not one)"
    return None


#: A flight point's name (as in an aircraft description's flight_points).
FLIGHT_POINT_NAME = re.compile(r"[A-Za-z0-9_.-]+")
#: The placeholder in a model file's path that a flight point's name replaces.
FLIGHT_POINT_FIELD = "{flight_point}"


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, frozen=True, allow_inf_nan=False)


# --------------------------------------------------------------------------- aircraft


class BuiltinAircraft(_Model):
    """A built-in aircraft with seven mass cases (Table 1).

    ``bwb_fem``: the BWB of the aeroelastic chain (:mod:`dzvload.aero`, paper section 3; the
    shipped 32-state plants ``dzvload/data/aircraft/bwb_fem/bwb_mc<N>.npz`` with the SAS gains
    and 1 g wing-root loads in their meta). ``nacre_bwb_surrogate``: the hand-made surrogate of
    :mod:`dzvload.models` (analytic modes, fast; configurable by ``config``).
    """

    builtin: Literal["bwb_fem", "nacre_bwb_surrogate"] = Field(description="Name of the built-in aircraft model.")
    config: Optional[str] = Field(
        None, description="nacre_bwb_surrogate only: surrogate configuration YAML file (path relative to the study file); default: the shipped one."
    )

    @model_validator(mode="after")
    def _config_only_for_surrogate(self) -> "BuiltinAircraft":
        if self.builtin != "nacre_bwb_surrogate" and self.config is not None:
            raise Located(["config"], self.config, "only with builtin nacre_bwb_surrogate (bwb_fem is built by dzvload model build)")
        return self


class SignalMap(_Model):
    """Which input and outputs of a model file are the standard dzvload signals."""

    elevator: str = Field(description="Name (or 0-based index as a string) of the elevator input in the file [rad].")
    outputs: dict[str, str] = Field(
        default_factory=dict,
        description=(
            "Standard output name -> name (or 0-based index as a string) in the file; one file output "
            "may feed several standard names (a symmetric model's tips). Outputs the file already names "
            "by their standard names need no entry. Standard names: "
            "alpha [rad], q [rad/s], theta [rad], nz_cg, nz_tip_left, nz_tip_right, eta_z_law [m/s^2], "
            "Fx, Fy, Fz [N], Mx, My, Mz [N m]. eta_z_law (Eq. 17) is formed from the three accelerations "
            "when it is not given."
        ),
    )

    @field_validator("outputs")
    @classmethod
    def _standard_names(cls, v: dict[str, str]) -> dict[str, str]:
        bad = [k for k in v if k not in STANDARD_OUTPUTS]
        if bad:
            raise ValueError(f"unknown output name {bad[0]!r}; allowed: {', '.join(STANDARD_OUTPUTS)}")
        return v


class FileAircraft(_Model):
    """An aircraft given as continuous state-space models in .npz or .mat files.

    One file here (``aircraft.file``) holding one plant, or one plant per mass case under
    a variable prefix each (``mc1_A``, ``mc1_B``, ...: without ``mass_cases`` every prefix
    is a mass case, with them ``mass_cases[i].plant.prefix`` picks); or one file per mass
    case (``mass_cases[i].plant.file``). A file whose signals already have the standard
    names needs no ``signals`` map. SAS/CAS gains, 1 g loads and the fuel fraction stored
    in a file's meta (``dzvload model build --sas``) are the mass case's defaults.
    """

    file: Optional[str] = Field(None, description="Model file shared by all mass cases (.npz or .mat, relative to the study file).")
    format: Literal["auto", "npz", "mat"] = Field("auto", description="File format; auto: from the file extension.")
    signals: Optional[SignalMap] = Field(
        None, description="Signal-name map of the file(s) (default: the file uses the standard names: input elevator, outputs alpha, q, ...)."
    )


def _aircraft_tag(v: Any) -> str:
    if isinstance(v, dict):
        return "surrogate" if "builtin" in v else "model_files"
    return "surrogate" if isinstance(v, BuiltinAircraft) else "model_files"


Aircraft = Annotated[
    Union[Annotated[BuiltinAircraft, Tag("surrogate")], Annotated[FileAircraft, Tag("model_files")]],
    Discriminator(_aircraft_tag),
]


# --------------------------------------------------------------------------- mass cases


class PlantRef(_Model):
    """Where the plant of a mass case comes from."""

    case: Optional[Union[int, str]] = Field(None, description="Built-in surrogate: id of its mass case (default: this mass case's id).")
    file: Optional[str] = Field(None, description="Model file of this mass case (.npz/.mat, relative to the study file).")
    prefix: Optional[str] = Field(None, description="Variable-name prefix of this mass case inside its file (plant.file, else aircraft.file; .npz or .mat): 'mc4' reads mc4_A, mc4_B, mc4_C, mc4_D, mc4_inputs, mc4_outputs.")


class SasGains(_Model):
    """SAS gains (Fig. 6b, switch position 1): alpha and pitch-rate feedback to the elevator."""

    k_alpha: float = Field(description="Angle-of-attack feedback gain [rad elevator / rad alpha].")
    k_q: float = Field(0.0, description="Pitch-rate feedback gain [rad elevator / (rad/s)] = [s].")


class CasGains(_Model):
    """CAS gains (Fig. 6b, switch position 2): PI pitch-rate tracking plus alpha feedback."""

    kp: float = Field(description="Proportional gain on the pitch-rate error [rad elevator / (rad/s)] = [s].")
    ki: float = Field(description="Integral gain on the pitch-rate error [rad elevator / rad].")
    k_alpha: float = Field(0.0, description="Angle-of-attack feedback gain [rad elevator / rad alpha].")


class MassCaseSpec(_Model):
    """One mass case (Table 1): plant, loop gains and static 1 g wing-root loads."""

    id: Union[int, str] = Field(description="Identifier used in tables and output keys (e.g. 1..7).")
    name: Optional[str] = Field(None, description="Readable name (default: from the model, or 'mass case <id>').")
    fuel_fraction: Optional[float] = Field(None, ge=0.0, le=1.0, description="Fuel as a fraction of full fuel [-] (Table 1).")
    plant: Optional[PlantRef] = Field(None, description="Plant reference (default: the built-in surrogate case with this id).")
    sas: Optional[SasGains] = Field(None, description="SAS gains (default: the surrogate's for this mass case).")
    cas: Optional[CasGains] = Field(None, description="CAS gains (default: the surrogate's for this mass case).")
    static_loads: Optional[dict[str, float]] = Field(
        None,
        description="Static 1 g wing-root loads added for total-load metrics: Fx, Fy, Fz [N], Mx, My, Mz [N m] (default: the surrogate's; 0 for files).",
    )

    @field_validator("id")
    @classmethod
    def _id_ok(cls, v: Union[int, str]) -> Union[int, str]:
        s = str(v)
        problem = name_problem(s)
        if problem:
            raise ValueError(problem)
        if s == "average":
            raise ValueError("'average' is reserved for the average over mass cases")
        return v

    @field_validator("static_loads")
    @classmethod
    def _loads_ok(cls, v: Optional[dict[str, float]]) -> Optional[dict[str, float]]:
        if v is not None:
            bad = [k for k in v if k not in LOADS]
            if bad:
                raise ValueError(f"unknown load {bad[0]!r}; allowed: {', '.join(LOADS)}")
        return v


# --------------------------------------------------------------------------- controllers

class _Element(_Model):
    label: Optional[str] = Field(
        None, min_length=1, max_length=60,
        description="Name in tables, plots and output keys (no '/'); required for a controller, optional for a cascade stage.",
    )

    @field_validator("label")
    @classmethod
    def _label_ok(cls, v: Optional[str]) -> Optional[str]:
        problem = None if v is None else name_problem(v)
        if problem:
            raise ValueError(problem)
        return v


class ShaperDesign(_Element):
    """A shaper designed by :func:`dzvload.shapers.design` to cancel one mode (Eq. 2-6)."""

    type: Literal["shaper"] = Field(description="Designed shaper.")
    kind: str = Field(description="Shaper family of dzvload.shapers: zv, zvd, zvdd, ei, ei2, ei3, dzv (D^alpha ZV, params.alpha).")
    omega: float = Field(gt=0.0, description="Natural frequency of the mode to cancel [rad/s].")
    zeta: float = Field(ge=0.0, lt=1.0, description="Damping ratio of the mode to cancel [-].")
    params: dict[str, float] = Field(default_factory=dict, description="Further design parameters of the kind: alpha [-] of dzv (default 0.25), vtol [-] of the EI family.")


class ShaperParams(_Element):
    """A D^alpha ZV shaper given by its printed parameters (Eq. 2, 6): ``A + (1-A) Gamma(s)``."""

    type: Literal["shaper_params"] = Field(description="Shaper by (A, T, alpha), e.g. Eq. 18.")
    A: float = Field(ge=0.0, le=1.0, description="Gain of the direct path [-].")
    T: float = Field(gt=0.0, description="Overall delay length [s].")
    alpha: float = Field(ge=0.0, le=1.0, description="Lumped share of the delay [-] (0: DZV, 1: ZV).")


class ShaperImpulses(_Element):
    """A lumped-delay shaper given by its impulses: ``sum_i a_i exp(-s t_i)``."""

    type: Literal["shaper_impulses"] = Field(description="Shaper by impulse amplitudes and times.")
    amplitudes: list[float] = Field(min_length=1, description="Impulse amplitudes [-] (they should sum to 1).")
    times: list[float] = Field(min_length=1, description="Impulse times [s], non-negative.")

    @model_validator(mode="after")
    def _same_length(self) -> "ShaperImpulses":
        if len(self.amplitudes) != len(self.times):
            raise ValueError(f"amplitudes ({len(self.amplitudes)}) and times ({len(self.times)}) must have the same length")
        return self


class FilterDesign(_Element):
    """A structural filter designed by :mod:`dzvload.filters` (Eq. 19, 21, 24)."""

    type: Literal["filter"] = Field(description="Designed filter.")
    kind: str = Field(description="Filter family of dzvload.filters: butterworth, bessel, notch.")
    omega: float = Field(gt=0.0, description="Cut-off (butterworth, bessel) or notch frequency w_p [rad/s].")
    params: dict[str, Union[bool, float, str]] = Field(
        default_factory=dict,
        description="Further design parameters: order [-] (butterworth, bessel), norm phase|delay|mag (bessel), q [-] fading factor Q and rolloff true|false (notch, Eq. 23-24).",
    )


class TransferFunction(_Element):
    """An explicit rational transfer function ``num(s)/den(s)``, s in rad/s (e.g. Eq. 22, Eq. 25)."""

    type: Literal["tf"] = Field(description="Explicit transfer function.")
    num: list[float] = Field(min_length=1, description="Numerator coefficients, highest power of s first [s^k units].")
    den: list[float] = Field(min_length=1, description="Denominator coefficients, highest power of s first [s^k units].")


class Cascade(_Element):
    """Elements in series (e.g. two shapers for two modes)."""

    type: Literal["cascade"] = Field(description="Series connection of the stages.")
    stages: list["Element"] = Field(min_length=1, description="Feed-forward elements applied one after the other.")


Element = Annotated[
    Union[ShaperDesign, ShaperParams, ShaperImpulses, FilterDesign, TransferFunction, Cascade],
    Field(discriminator="type"),
]
Cascade.model_rebuild()


class NoController(_Element):
    """No feed-forward element: the SAS/CAS-only reference aircraft of Eq. 26."""

    type: Literal["none"] = Field(description="No feed-forward element (reference).")
    label: Optional[str] = Field("none", min_length=1, max_length=60, description="Name of the reference in tables (default 'none').")


Controller = Annotated[
    Union[NoController, ShaperDesign, ShaperParams, ShaperImpulses, FilterDesign, TransferFunction, Cascade],
    Field(discriminator="type"),
]


# --------------------------------------------------------------------------- loop, actuator


class LoopSpec(_Model):
    """Feedback loop around the aircraft (Fig. 6b); gains per mass case in ``mass_cases``."""

    type: Literal["sas", "cas"] = Field(
        "sas",
        description="sas: alpha (and q) feedback, the pilot signal is an elevator command [rad]; cas: PI pitch-rate tracking, the pilot signal is a pitch-rate demand [rad/s].",
    )


class SurfaceActuator(_Model):
    """First-order servo with rate and position limits: a command limiter ahead of a rate-limited lag.

    ``d(delta)/dt = clip((clip(delta_cmd, min, max) - delta) / tau, -rate, rate)``: the
    position limit acts on the command (the flight-control computer's command limiter,
    the Simulink chain saturation -> 1/tau -> rate saturation -> integrator), so the
    deflection approaches a limit as the lag does and never passes it. With ``tau_s = 0``
    it is an ideal rate limiter followed by saturation: the surface follows the command
    as fast as the rate limit allows (the paper's actuator, section 5).
    """

    tau_s: float = Field(0.0, ge=0.0, description="Servo time constant [s]; 0 = ideal rate limiter + saturation.")
    rate_limit_deg_s: float = Field(30.0, gt=0.0, description="Rate limit of the deflection [deg/s] (paper: 30).")
    min_deg: float = Field(-30.0, description="Lower position limit of the command and so of the deflection, incremental on the trim [deg] (paper: -30).")
    max_deg: float = Field(30.0, description="Upper position limit of the command and so of the deflection, incremental on the trim [deg] (paper: +30).")

    @model_validator(mode="after")
    def _order(self) -> "SurfaceActuator":
        if not self.min_deg < 0.0:
            raise Located(["min_deg"], self.min_deg, "an incremental limit below 0 deg (trim inside the limits)")
        if not self.max_deg > 0.0:
            raise Located(["max_deg"], self.max_deg, "an incremental limit above 0 deg (trim inside the limits)")
        return self


class ActuatorSpec(_Model):
    """Actuators per control surface."""

    elevator: SurfaceActuator = Field(default_factory=SurfaceActuator, description="Elevator actuator.")


# --------------------------------------------------------------------------- manoeuvres


class PushPull(_Model):
    """Push-pull: ramp to ``push_deg``, hold ``push_s``, ramp to ``pull_deg``, hold ``pull_s``, ramp to 0."""

    type: Literal["push_pull"] = Field(description="Push-pull manoeuvre (Section 5, Fig. 8a).")
    push_deg: float = Field(description="Command held during the push [deg] (deg/s of pitch-rate demand with loop cas), signed.")
    pull_deg: float = Field(description="Command held during the pull [deg] (deg/s with loop cas), signed.")
    t_start_s: float = Field(1.0, ge=0.0, description="Start of the first ramp [s].")
    ramp_s: float = Field(0.2, ge=0.0, description="Duration of each of the three ramps [s].")
    push_s: float = Field(2.0, ge=0.0, description="Hold at push_deg [s].")
    pull_s: float = Field(2.0, ge=0.0, description="Hold at pull_deg [s].")


class Doublet(_Model):
    """Doublet: ``+amplitude`` for a half period, ``-amplitude`` for a half period, then 0."""

    type: Literal["doublet"] = Field(description="Doublet.")
    amplitude_deg: float = Field(description="Amplitude [deg] (deg/s with loop cas), signed.")
    t_start_s: float = Field(1.0, ge=0.0, description="Start [s].")
    half_period_s: float = Field(gt=0.0, description="Duration of each half [s].")
    ramp_s: float = Field(0.1, ge=0.0, description="Ramp duration [s].")


class Step(_Model):
    """Step with a linear ramp."""

    type: Literal["step"] = Field(description="Step.")
    amplitude_deg: float = Field(description="Final value [deg] (deg/s with loop cas), signed.")
    t_start_s: float = Field(1.0, ge=0.0, description="Start of the ramp [s].")
    ramp_s: float = Field(0.0, ge=0.0, description="Ramp duration [s]; 0: a jump (one time step).")


class Checked(_Model):
    """CS-25.331(c)(2) checked manoeuvre: ``delta_1 sin(omega t)`` up to ``t_max = 3 pi / (2 omega)``."""

    type: Literal["checked"] = Field(description="CS-25.331(c)(2) checked pitch manoeuvre.")
    amplitude_deg: float = Field(description="delta_1, displacement in the initial direction [deg], signed.")
    omega: float = Field(gt=0.0, description="Circular frequency of the control motion [rad/s] (short-period frequency).")
    t_start_s: float = Field(1.0, ge=0.0, description="Start [s].")
    return_s: float = Field(0.5, ge=0.0, description="Linear return to neutral after t_max [s].")
    reverse_limit_deg: Optional[float] = Field(None, gt=0.0, description="Truncation of the reverse motion [deg]; default: none.")


class CsvSignal(_Model):
    """A pilot signal from a CSV file (header row), interpolated linearly on the grid."""

    type: Literal["csv"] = Field(description="Signal from a CSV file.")
    file: str = Field(description="CSV file (relative to the study file).")
    time_column: str = Field("time_s", description="Column of the time [s].")
    value_column: str = Field("elevator_deg", description="Column of the command.")
    unit: Literal["deg", "rad"] = Field("deg", description="Unit of the command column (deg/s, rad/s with loop cas).")
    t_start_s: float = Field(0.0, ge=0.0, description="Shift of the signal in time [s].")
    scale: float = Field(1.0, description="Factor applied to the values [-].")


Maneuver = Annotated[Union[PushPull, Doublet, Step, Checked, CsvSignal], Field(discriminator="type")]


# --------------------------------------------------------------------------- simulation, metrics, report


class SimulationSpec(_Model):
    """Time grid and recorded signals."""

    duration_s: float = Field(gt=0.0, le=3600.0, description="Simulated time [s].")
    dt_s: float = Field(gt=0.0, description=(
        "Time step [s] (checked against the fastest mode; the simulation is exact between samples for any step, "
        "shaper corners and filter dynamics included)."))
    samples_per_period: float = Field(
        10.0, ge=2.0, description="Minimum samples per period 2 pi / omega of the fastest lightly damped plant mode (zeta < 0.5) [-]."
    )
    samples_per_delay: float = Field(2.0, ge=1.0, description=(
        "Samples in the shortest positive delay of a shaper below which validate and run note that the sampled "
        "feed-forward signal shows the shaper's corners only to within a step (no error: the engine takes the "
        "shaped signal exactly between samples) [-]."))
    record: Optional[list[str]] = Field(
        None,
        description="Signals to record (plant outputs, elevator, elevator_rate, elevator_cmd, pilot, feedforward); default: all.",
    )
    timeseries_dtype: Literal["float32", "float64"] = Field(
        "float32",
        description=(
            "Precision of the signals stored in timeseries.npz (the time grid is always float64). The metrics, "
            "tables and report are computed from the float64 simulation either way; float32 (7 significant "
            "digits, half the size) is plenty for figures and post-processing, float64 keeps every bit."
        ),
    )
    engine: Literal["auto", "dense", "modal"] = Field(
        "auto",
        description=(
            "Engine realisation: dense (numpy, exact piecewise-affine steps), modal (numba-compiled modal form, "
            "faster for large or long batches; pays ~0.45 s once per process to load its kernel), or auto "
            "(modal when the dense run is estimated to take more than 1 s). Results agree within 1e-6 of each peak."
        ),
    )

    @model_validator(mode="after")
    def _grid(self) -> "SimulationSpec":
        n = self.duration_s / self.dt_s
        if n < 10:
            raise ValueError(f"duration_s / dt_s = {n:g}: at least 10 steps are needed")
        if n > 2_000_000:
            raise ValueError(f"duration_s / dt_s = {n:g}: at most 2e6 steps")
        if abs(n - round(n)) > 1e-6 * max(1.0, n):
            raise ValueError(f"duration_s ({self.duration_s}) must be a whole number of steps dt_s ({self.dt_s})")
        return self

    @field_validator("record")
    @classmethod
    def _record_unique(cls, v: Optional[list[str]]) -> Optional[list[str]]:
        if v is not None:
            if not v:
                raise ValueError("at least one signal (or leave record out for all)")
            dup = sorted({s for s in v if v.count(s) > 1})
            if dup:
                raise ValueError(f"signal {dup[0]!r} listed twice")
        return v


class MetricsSpec(_Model):
    """What to measure (see :mod:`dzvload.metrics`)."""

    loads: list[str] = Field(list(LOADS), min_length=1, description="Loads of the reduction tables (Tables A.2/A.3).")
    peak: Literal["incremental", "total"] = Field(
        "incremental", description="Peak reduction table on the incremental load or on the total load (static 1 g load added)."
    )
    delay_signals: list[str] = Field(["q", "theta"], description="Signals whose delay against the reference is measured (C6).")
    max_lag_s: float = Field(2.0, gt=0.0, description="Largest delay searched [s].")
    wohler_exponent: float = Field(
        4.0, gt=0.0, description="Wöhler (S-N) exponent m of the damage-equivalent loads (4: metal structure) [-]."
    )
    del_cycles: float = Field(
        1.0, gt=0.0, description="Equivalent cycle count N_eq of the damage-equivalent loads, per run [-]."
    )

    @field_validator("loads", "delay_signals")
    @classmethod
    def _unique(cls, v: list[str]) -> list[str]:
        dup = sorted({s for s in v if v.count(s) > 1})
        if dup:
            raise ValueError(f"signal {dup[0]!r} listed twice")
        return v


class Roles(_Model):
    """Which controllers play which part in the paper's claims C1-C6 (default: from their type)."""

    shaper: Optional[list[str]] = Field(None, description="Labels of the shapers (DZV family) (default: every shaper controller and cascade).")
    butterworth: Optional[list[str]] = Field(None, description="Labels of Butterworth filters (default: filter kind butterworth).")
    bessel: Optional[list[str]] = Field(None, description="Labels of Bessel filters (default: kind bessel).")
    notch: Optional[list[str]] = Field(None, description="Labels of notch filters (default: kind notch).")


#: Figures of a study (:data:`dzvload.report.plots.FIGURES` has their captions), in drawing order.
FigureName = Literal["design_graph", "plant_freqresp", "freqresp", "controllers", "loads", "total_absorbed",
                     "rigid_body", "sensitivity", "reductions", "envelope_poles", "envelope_map"]

#: The figures ``dzvload run`` draws unless ``report.figures`` says otherwise: those of the
#: study's results. ``dzvload plot DIR`` draws every figure; left out by default are the
#: D^alpha ZV design graph (the same for every study; ``dzvload design-shaper`` draws it),
#: the aircraft alone (each panel of ``freqresp`` has it as the SAS-only line) and the
#: construction of Eq. 27. The envelope's figures are drawn for a study over flight points only.
DEFAULT_FIGURES: tuple[str, ...] = ("freqresp", "controllers", "loads", "rigid_body", "sensitivity", "reductions",
                                    "envelope_poles", "envelope_map")


class ReportSpec(_Model):
    """Options of report.md and report.html."""

    title: Optional[str] = Field(None, description="Title of report.md (default: the study name).")
    claims: bool = Field(True, description="Check the paper's claims C1-C6, and C7 over flight points (docs/paper-notes.md), on the results.")
    roles: Roles = Field(default_factory=Roles, description="Controller roles for the claims.")
    mode_driven: Optional[list[str]] = Field(
        None, description="Loads taken as mode-driven in C2/C4 (default: the half of the loads with the largest oscillation index)."
    )
    figures: list[FigureName] = Field(
        list(DEFAULT_FIGURES), description=(
            "Figures dzvload run draws (and report.html shows): 'all' or a list of names "
            f"(default: {', '.join(DEFAULT_FIGURES)}; dzvload plot DIR draws every figure)."
        )
    )

    @field_validator("figures", mode="before")
    @classmethod
    def _all_figures(cls, v: Any) -> Any:
        return list(get_args(FigureName)) if v == "all" else v


class Study(_Model):
    """A dzvload batch study (``dzvload run study.yaml``)."""

    name: Optional[str] = Field(None, description="Study name (default: the file stem).")
    description: str = Field("", description="Free text.")
    aircraft: Aircraft = Field(description="Aircraft model: the built-in surrogate or model files.")
    mass_cases: Optional[list[MassCaseSpec]] = Field(
        None, min_length=1, description=(
            "Mass cases to run (default: every mass case of the built-in aircraft, or every plant of aircraft.file)."
        )
    )
    controllers: list[Controller] = Field(min_length=1, description="Feed-forward controllers; exactly one of type none (the reference).")
    loop: LoopSpec = Field(default_factory=LoopSpec, description="Feedback loop (Fig. 6b); 'sas' or 'cas' is short for {type: ...}.")
    actuator: ActuatorSpec = Field(default_factory=ActuatorSpec, description="Actuators.")
    maneuver: Maneuver = Field(description="Pilot manoeuvre.")
    simulation: SimulationSpec = Field(description="Time grid and recording.")
    metrics: MetricsSpec = Field(default_factory=MetricsSpec, description="Metrics.")
    report: ReportSpec = Field(default_factory=ReportSpec, description="Report options.")
    flight_points: Optional[Union[Literal["all"], list[str]]] = Field(
        None, description=(
            "Flight points to run every mass case at (the case matrix becomes mass case x flight point x "
            "controller): 'all' or a list of names of the built-in bwb_fem's flight_points "
            "(dzvload/data/aircraft/bwb_fem.yaml), or, with model files, a list of names put into the files' "
            "'{flight_point}' placeholder (the files of dzvload model build --flight-point). The first point is "
            "the reference: its tables, report and figures are the results directory's own; every point's "
            "tables are in flight_points/<name>/ and the envelope's in envelope_summary.csv. "
            "Default: one flight point (the plants as given)."
        )
    )
    sweep: Optional[SweepSpec] = Field(
        None, description="Parameter sweep / Monte Carlo / tuning of this study (dzvload sweep, dzvload tune); ignored by dzvload run."
    )
    tradeoff: Optional[TradeoffSpec] = Field(
        None, description="Load reduction against signal lag per family of designs (dzvload tradeoff); ignored by dzvload run."
    )

    @field_validator("loop", mode="before")
    @classmethod
    def _loop_shorthand(cls, v: Any) -> Any:
        return {"type": v} if isinstance(v, str) else v

    @field_validator("controllers")
    @classmethod
    def _controllers_ok(cls, v: list[Any]) -> list[Any]:
        for i, c in enumerate(v):
            if c.label is None:
                raise Located([i, "label"], None, "every controller needs a label (used in tables)")
        seen: dict[str, int] = {}
        for i, c in enumerate(v):
            if c.label in seen:
                raise Located([i, "label"], c.label, f"unique labels (also used by controllers[{seen[c.label]}])")
            seen[c.label] = i
        refs = [i for i, c in enumerate(v) if c.type == "none"]
        if len(refs) != 1:
            raise Located([], None, "exactly one (the SAS/CAS-only reference of Eq. 26)", text=f"{len(refs)} controllers of type none")
        return v

    @field_validator("mass_cases")
    @classmethod
    def _mass_ids_unique(cls, v: Optional[list[MassCaseSpec]]) -> Optional[list[MassCaseSpec]]:
        if v is not None:
            seen: dict[str, int] = {}
            for i, m in enumerate(v):
                key = str(m.id)
                if key in seen:
                    raise Located([i, "id"], m.id, f"unique mass case ids (also used by mass_cases[{seen[key]}])")
                seen[key] = i
        return v

    @field_validator("flight_points")
    @classmethod
    def _points_ok(cls, v: Optional[Union[str, list[str]]]) -> Optional[Union[str, list[str]]]:
        if isinstance(v, list):
            if not v:
                raise ValueError("at least one flight point name (or 'all')")
            seen: dict[str, int] = {}
            for i, name in enumerate(v):
                if not FLIGHT_POINT_NAME.fullmatch(name):
                    raise Located([i], name, "a flight point name of letters, digits, '_', '.' and '-'")
                if name in seen:
                    raise Located([i], name, f"unique flight point names (also flight_points[{seen[name]}])")
                seen[name] = i
        return v

    @model_validator(mode="after")
    def _cross(self) -> "Study":
        self._check_flight_points()
        if isinstance(self.aircraft, FileAircraft):
            shared = self.aircraft.file is not None
            if self.mass_cases is None and not shared:
                raise Located(["mass_cases"], None, "required without aircraft.file (one model file per mass case)")
            for i, m in enumerate(self.mass_cases or []):
                p = m.plant
                if not shared and (p is None or p.file is None):
                    raise Located(
                        ["mass_cases", i, "plant"], None if p is None else p.model_dump(exclude_none=True),
                        "a plant file (or give aircraft.file: its plant, or a prefix into it)",
                    )
                if p is not None and p.case is not None:
                    raise Located(["mass_cases", i, "plant", "case"], p.case, "only with the built-in aircraft")

        else:
            for i, m in enumerate(self.mass_cases or []):
                if m.plant is not None and (m.plant.file is not None or m.plant.prefix is not None):
                    raise Located(["mass_cases", i, "plant"], m.plant.model_dump(exclude_none=True), "with the built-in aircraft only plant.case")
            if self.loop.type == "cas" and self.aircraft.builtin == "bwb_fem":
                for i, m in enumerate(self.mass_cases or []):
                    if m.cas is None:
                        raise Located(["mass_cases", i, "cas"], None, "CAS gains {kp, ki, k_alpha}: the built-in bwb_fem has SAS gains only")
                if not self.mass_cases:
                    raise Located(["loop"], "cas", "sas with builtin bwb_fem (it has SAS gains only; give mass_cases with cas gains for a CAS)")
        ts = self.maneuver.t_start_s
        if ts >= self.simulation.duration_s:
            raise Located(["maneuver", "t_start_s"], ts, f"a start before the end of the simulation ({self.simulation.duration_s} s) [s]")
        if self.loop.type == "cas" and self.mass_cases:
            for i, m in enumerate(self.mass_cases):
                if m.sas is not None:
                    raise Located(["mass_cases", i, "sas"], m.sas.model_dump(), "with loop cas give cas gains")
        if self.loop.type == "sas" and self.mass_cases:
            for i, m in enumerate(self.mass_cases):
                if m.cas is not None:
                    raise Located(["mass_cases", i, "cas"], m.cas.model_dump(), "with loop sas give sas gains")
        return self

    def _check_flight_points(self) -> None:
        """Flight points need plants that differ by point: the built-in bwb_fem's, or files whose
        path holds ``{flight_point}`` (and such a path needs flight points)."""
        paths = []
        if isinstance(self.aircraft, FileAircraft):
            paths = [(["aircraft", "file"], self.aircraft.file)]
            paths += [(["mass_cases", i, "plant", "file"], m.plant.file) for i, m in enumerate(self.mass_cases or [])
                      if m.plant is not None]
            paths = [(w, f) for w, f in paths if f is not None]
        if self.flight_points is None:
            for w, f in paths:
                if FLIGHT_POINT_FIELD in f:
                    raise Located(w, f, "a path without {flight_point}, or give flight_points (the names to put there)")
            return
        if isinstance(self.aircraft, BuiltinAircraft):
            if self.aircraft.builtin != "bwb_fem":
                raise Located(["flight_points"], self.flight_points,
                              "flight points only with the built-in bwb_fem or model files (the surrogate has one flight point)")
            return
        if self.flight_points == "all":
            raise Located(["flight_points"], "all", "a list of point names: model files have no description listing them")
        for w, f in paths:
            if FLIGHT_POINT_FIELD not in f:
                raise Located(w, f, "a path with the placeholder {flight_point} (one file per flight point, e.g. "
                              "bwb_mc4_{flight_point}.npz as dzvload model build --flight-point writes them)")

    def reference_label(self) -> str:
        """Label of the controller of type none."""
        return next(c.label for c in self.controllers if c.type == "none")


# --------------------------------------------------------------------------- loading


def validate_data(data: Any) -> Study:
    """Validate parsed YAML data into a :class:`Study` (errors as one-line InputError)."""
    if not isinstance(data, dict):
        raise InputError("study", None, "", message=f"study: {shown(data)} - a YAML mapping with the keys {', '.join(Study.model_fields)}")
    try:
        return Study.model_validate(data)
    except ValidationError as exc:
        raise error_from_validation(exc, data, Study) from None


def load_study(path: str | Path) -> tuple[Study, str]:
    """Read and validate a study file.

    Parameters
    ----------
    path : str or Path
        The study YAML file.

    Returns
    -------
    (Study, str)
        The validated study and the file's text (copied verbatim into the results).

    Raises
    ------
    InputError
        Unreadable file, YAML syntax error, schema violation (one line naming the YAML path).
    """
    p = Path(path)
    if not p.is_file():
        raise InputError("STUDY", str(p), "", message=f"STUDY: {str(p)!r} - an existing study YAML file")
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError("STUDY", str(p), "", message=f"STUDY: {str(p)!r} - a readable UTF-8 text file ({exc.__class__.__name__})") from None
    data = parse_yaml(text, source=p.name)
    return validate_data(data), text


def resolve_path(base: Path, value: str) -> Path:
    """A path from the study file, relative to the study's directory *base*."""
    q = Path(value).expanduser()
    return q if q.is_absolute() else (base / q)


def with_resolved_paths(study: Study, base: Path) -> Study:
    """A copy of *study* whose file paths are absolute (for ``study_resolved.json``)."""

    def r(v: Optional[str]) -> Optional[str]:
        return None if v is None else str(resolve_path(base, v).resolve())

    upd: dict[str, Any] = {}
    ac = study.aircraft
    if isinstance(ac, BuiltinAircraft):
        upd["aircraft"] = ac.model_copy(update={"config": r(ac.config)})
    else:
        upd["aircraft"] = ac.model_copy(update={"file": r(ac.file)})
    if study.mass_cases is not None:
        mcs = []
        for m in study.mass_cases:
            if m.plant is not None and m.plant.file is not None:
                m = m.model_copy(update={"plant": m.plant.model_copy(update={"file": r(m.plant.file)})})
            mcs.append(m)
        upd["mass_cases"] = mcs
    if isinstance(study.maneuver, CsvSignal):
        upd["maneuver"] = study.maneuver.model_copy(update={"file": r(study.maneuver.file)})
    return study.model_copy(update=upd)


def json_schema() -> dict:
    """The JSON Schema of a study file (``dzvload schema``)."""
    return Study.model_json_schema()


def deg(x: float) -> float:
    """Degrees to radians (the only place study degrees become SI)."""
    return math.radians(x)
