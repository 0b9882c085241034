"""Schema of the surrogate aircraft YAML (pydantic v2, unknown keys rejected).

The canonical file is ``dzvload/data/aircraft/nacre_bwb_surrogate.yaml``; every
number in it carries a comment with its source or the assumption behind it.

Coordinates in the YAML are those of a mass-and-balance sheet: ``x`` aft of the
nose [m], ``y`` to the right (starboard) [m]. Angles are given in degrees in fields
named ``*_deg`` and converted to rad on reading.
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal, Optional

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from dzvload.errors import DzvloadError, ModelError


class _Spec(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class FlightSpec(_Spec):
    """Flight point (Section 3, caption of Fig. 4)."""

    mach: float = Field(gt=0.0, lt=1.0, description="Mach number [-]")
    dynamic_pressure: float = Field(gt=0.0, description="Dynamic pressure q [Pa]")


class PlanformStation(_Spec):
    """A planform break: leading edge and chord at a spanwise station (linear between)."""

    y: float = Field(ge=0.0, description="Spanwise station [m] (0 = plane of symmetry)")
    x_le: float = Field(description="Leading-edge position aft of the nose [m]")
    chord: float = Field(gt=0.0, description="Streamwise chord [m]")


class IncidenceStation(_Spec):
    """Geometric incidence (twist) relative to the body x axis at a station (linear between)."""

    y: float = Field(ge=0.0, description="Spanwise station [m]")
    incidence_deg: float = Field(ge=-15.0, le=15.0, description="Section incidence [deg], nose up positive")


class WagnerSpec(_Spec):
    """Jones' two-pole approximation of Wagner's function: phi(tau) = 1 - sum A_k exp(-b_k tau)."""

    coefficients: tuple[float, float] = Field(description="A_k [-]")
    exponents: tuple[float, float] = Field(description="b_k per semichord of travel [-]")

    @field_validator("coefficients")
    @classmethod
    def _coeff(cls, v: tuple[float, float]) -> tuple[float, float]:
        if any(c < 0 for c in v) or sum(v) >= 1.0:
            raise ValueError("coefficients must be >= 0 and sum to less than 1")
        return v

    @field_validator("exponents")
    @classmethod
    def _expo(cls, v: tuple[float, float]) -> tuple[float, float]:
        if any(b <= 0 for b in v):
            raise ValueError("exponents must be > 0")
        return v


class AeroSpec(_Spec):
    """Strip aerodynamics (quasi-steady rigid body, unsteady elastic part)."""

    airfoil_lift_slope_ratio: float = Field(gt=0.5, le=1.2, description="kappa = a_2D / 2 pi in the DATCOM lift-slope formula [-]")
    zero_lift_aoa_deg: float = Field(ge=-10.0, le=5.0, description="Section zero-lift angle [deg]")
    incidence: tuple[IncidenceStation, ...] = Field(min_length=1, description="Twist distribution")
    cm0_centre_body: float = Field(ge=-0.2, le=0.2, description="Section pitching moment about c/4, centre body [-]")
    cm0_wing: float = Field(ge=-0.2, le=0.2, description="Section pitching moment about c/4, outer wing [-]")
    cd0: float = Field(ge=0.0, le=0.05, description="Section profile drag coefficient [-]")
    oswald_efficiency: float = Field(gt=0.3, le=1.0, description="Span efficiency e for the induced drag k = 1/(pi e AR) [-]")
    n_strips_centre_body: int = Field(ge=3, le=200, description="Strips per side on the centre body")
    n_strips_wing: int = Field(ge=5, le=400, description="Strips per side on the outer wing")
    unsteady: bool = Field(description="Wagner lag and apparent mass on the elastic part")
    wagner: WagnerSpec
    thrust_line_height: float = Field(ge=-10.0, le=10.0, description="Thrust line above the centre of gravity [m]")


class ElevatorSpec(_Spec):
    """Elevator (trailing-edge flaps on the centre body, both sides deflect together)."""

    y_inner: float = Field(ge=0.0, description="Inboard edge [m]")
    y_outer: float = Field(gt=0.0, description="Outboard edge [m]")
    chord: float = Field(gt=0.0, description="Flap chord [m]")
    effectiveness: float = Field(gt=0.0, le=1.0, description="Empirical factor on thin-airfoil flap lift [-]")

    @model_validator(mode="after")
    def _span(self) -> "ElevatorSpec":
        if self.y_outer <= self.y_inner:
            raise ValueError("y_outer must be larger than y_inner")
        return self


class TipFinSpec(_Spec):
    """Wing-tip fin (winglet vertical tail), one per side, rigid on the tip rib."""

    mass: float = Field(ge=0.0, description="Mass per fin [kg]")
    x: float = Field(description="Centre of mass aft of the nose [m]")
    radius_of_gyration: float = Field(ge=0.0, description="About its centre of mass, pitch plane [m]")


class WingSpec(_Spec):
    """Outer wing: flexible bending-torsion beam clamped to the rigid centre body."""

    root_cut_y: float = Field(gt=0.0, description="Spanwise position of the wing-root cut (streamwise) [m]")
    front_spar: float = Field(gt=0.0, lt=1.0, description="Front spar, fraction of chord")
    rear_spar: float = Field(gt=0.0, lt=1.0, description="Rear spar, fraction of chord")
    mass_axis: float = Field(gt=0.0, lt=1.0, description="Section centre of mass of the structure, fraction of chord")
    radius_of_gyration: float = Field(gt=0.0, lt=0.5, description="Structure, about its section centre of mass, fraction of chord")
    structure_mass: float = Field(gt=0.0, description="Structural mass outboard of the cut, one wing [kg]")
    mass_exponent: float = Field(ge=0.0, le=4.0, description="Mass per span proportional to chord**p")
    bending_stiffness_root: float = Field(gt=0.0, description="EI at the root [N·m²]")
    torsion_stiffness_root: float = Field(gt=0.0, description="GJ at the root [N·m²]")
    stiffness_exponent: float = Field(ge=0.0, le=6.0, description="EI, GJ proportional to chord**n")
    damping_ratio: float = Field(ge=0.0, lt=0.2, description="Structural modal damping ratio [-]")
    dihedral_deg: float = Field(ge=-10.0, le=15.0, description="Dihedral of the outer wing [deg]")
    n_elements: int = Field(ge=4, le=200, description="Beam finite elements")
    n_modes: int = Field(ge=1, le=10, description="Cantilever modes kept")
    tip_fin: TipFinSpec

    @model_validator(mode="after")
    def _spars(self) -> "WingSpec":
        if self.rear_spar <= self.front_spar:
            raise ValueError("rear_spar must be aft of front_spar")
        return self


class MassItem(_Spec):
    """A rigid mass on the centre body (lumped, pitch inertia by a radius of gyration)."""

    name: str
    mass: float = Field(ge=0.0, description="[kg]")
    x: float = Field(description="Centre of mass aft of the nose [m]")
    radius_of_gyration: float = Field(ge=0.0, description="Pitch radius of gyration about its own centre of mass [m]")


class TankSpec(_Spec):
    """A fuel tank: ``centre`` (rigid, on the centre body) or ``wing`` (one per side)."""

    name: str
    kind: Literal["centre", "wing"]
    capacity: float = Field(gt=0.0, description="Fuel mass when full [kg]; for a wing tank, per side")
    x: Optional[float] = Field(default=None, description="centre tank: centre of mass aft of the nose [m]")
    radius_of_gyration: Optional[float] = Field(default=None, ge=0.0, description="centre tank: pitch [m]")
    y_inner: Optional[float] = Field(default=None, description="wing tank: inboard rib [m]")
    y_outer: Optional[float] = Field(default=None, description="wing tank: outboard rib [m]")

    @model_validator(mode="after")
    def _kind(self) -> "TankSpec":
        if self.kind == "centre" and (self.x is None or self.radius_of_gyration is None):
            raise ValueError("a centre tank needs x and radius_of_gyration")
        if self.kind == "wing":
            if self.y_inner is None or self.y_outer is None:
                raise ValueError("a wing tank needs y_inner and y_outer")
            if self.y_outer <= self.y_inner:
                raise ValueError("y_outer must be larger than y_inner")
        return self


class FuelSpec(_Spec):
    """Tanks and the order in which they are filled (burned in reverse)."""

    density: float = Field(gt=500.0, lt=1000.0, description="Fuel density [kg/m³] (volume check only)")
    tanks: tuple[TankSpec, ...] = Field(min_length=1)
    fill_order: tuple[str, ...] = Field(min_length=1, description="Tank names, first filled first")

    @model_validator(mode="after")
    def _order(self) -> "FuelSpec":
        names = [t.name for t in self.tanks]
        if len(set(names)) != len(names):
            raise ValueError("tank names must be unique")
        if sorted(self.fill_order) != sorted(names):
            raise ValueError("fill_order must list every tank exactly once")
        return self


class SasTarget(_Spec):
    """Short-period pole target of the SAS (alpha + pitch-rate feedback)."""

    frequency: float = Field(gt=0.0, le=10.0, description="[rad/s]")
    damping: float = Field(gt=0.0, lt=1.5, description="[-]")


class CasTarget(_Spec):
    """Pole targets of the CAS (PI on pitch-rate error + alpha feedback)."""

    frequency: float = Field(gt=0.0, le=10.0, description="[rad/s]")
    damping: float = Field(gt=0.0, lt=1.5, description="[-]")
    integrator_pole: float = Field(gt=0.0, le=20.0, description="Real closed-loop pole -p [rad/s]")


class ControlSpec(_Spec):
    """Default loop gains: design targets and the actuator used to check them."""

    actuator_time_constant: float = Field(gt=0.0, le=1.0, description="First-order servo tau [s]")
    sas: SasTarget
    cas: CasTarget


class MassCaseSpec(_Spec):
    """A mass case (Table 1)."""

    id: int = Field(ge=1, description="Mass case number")
    name: str
    fuel_fraction: float = Field(ge=0.0, le=1.0, description="Fraction of full fuel [-]")


class AircraftConfig(_Spec):
    """The whole surrogate aircraft description."""

    name: str
    description: str = ""
    flight: FlightSpec
    planform: tuple[PlanformStation, ...] = Field(min_length=2)
    aero: AeroSpec
    elevator: ElevatorSpec
    wing: WingSpec
    centre_body: tuple[MassItem, ...] = Field(min_length=1)
    fuel: FuelSpec
    control: ControlSpec
    mass_cases: tuple[MassCaseSpec, ...] = Field(min_length=1)

    @model_validator(mode="after")
    def _consistency(self) -> "AircraftConfig":
        ys = [s.y for s in self.planform]
        if ys[0] != 0.0 or any(b <= a for a, b in zip(ys, ys[1:])):
            raise ValueError("planform: stations must start at y = 0 and increase")
        tip = ys[-1]
        if not (0.0 < self.wing.root_cut_y < tip):
            raise ValueError("wing.root_cut_y must lie between 0 and the tip")
        if self.elevator.y_outer > self.wing.root_cut_y:
            raise ValueError("elevator must lie on the centre body (y_outer <= wing.root_cut_y)")
        for t in self.fuel.tanks:
            if t.kind == "wing" and not (self.wing.root_cut_y <= t.y_inner and t.y_outer <= tip):
                raise ValueError(f"fuel tank {t.name}: must lie between the root cut and the tip")
        ids = [m.id for m in self.mass_cases]
        if len(set(ids)) != len(ids):
            raise ValueError("mass_cases: ids must be unique")
        return self


def parse_aircraft_config(data: object, source: str = "aircraft") -> AircraftConfig:
    """Validate a parsed YAML mapping into an :class:`AircraftConfig`.

    Raises
    ------
    ModelError
        ``where`` is the YAML path of the first offending field (prefixed by *source*).
    """
    try:
        return AircraftConfig.model_validate(data)
    except ValidationError as exc:
        from dzvload.validation import error_from_validation

        raise error_from_validation(exc, data, AircraftConfig, ModelError, prefix=f"{source}: ") from None


def load_aircraft_config(path: str | Path | None = None) -> AircraftConfig:
    """Read and validate an aircraft YAML file (default: the built-in surrogate).

    Parameters
    ----------
    path : str or Path, optional
        YAML file. ``None`` reads the packaged ``nacre_bwb_surrogate.yaml``.

    Raises
    ------
    ModelError
        Missing/unreadable file, YAML syntax error, or invalid content (with its YAML path).
    """

    if path is None:
        from importlib.resources import files

        res = files("dzvload") / "data" / "aircraft" / "nacre_bwb_surrogate.yaml"
        text, source = res.read_text(encoding="utf-8"), "nacre_bwb_surrogate.yaml"
    else:
        p = Path(path)
        source = str(p)
        try:
            text = p.read_text(encoding="utf-8")
        except OSError as exc:
            raise ModelError("--aircraft", str(p), f"a readable YAML file ({exc.strerror})") from None
    from dzvload.yamlio import parse_yaml

    try:
        data = parse_yaml(text, source)
    except DzvloadError as exc:
        raise ModelError(exc.where, exc.value, exc.allowed, message=exc.message) from None
    if not isinstance(data, dict):
        raise ModelError(source, type(data).__name__, "a YAML mapping at the top level")
    return parse_aircraft_config(data, source)
