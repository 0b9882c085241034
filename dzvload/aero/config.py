"""Schema of an aircraft FE/aero description (YAML), pydantic v2 with unknown keys rejected.

Angles are given in degrees at this edge only (fields ending ``_deg``). A validation
error becomes :class:`dzvload.errors.InputError` naming the YAML path.
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal, Optional, Union

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    PositiveInt,
    PrivateAttr,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)

from dzvload.errors import InputError


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Flight(_Strict):
    mach: float = Field(..., gt=0.0, lt=1.0, description="Mach number [-]")
    dynamic_pressure: float = Field(..., gt=0.0, description="q [Pa]")
    temperature: float = Field(216.65, gt=0.0, description="static temperature [K] (speed of sound)")
    gravity: float = Field(9.80665, gt=0.0, description="g [m/s^2]")


#: Sea-level ISA density [kg/m^3]: equivalent airspeed's reference, q = rho_0 EAS^2 / 2.
RHO_SEA_LEVEL = 1.225


class FlightPoint(_Strict):
    """A point of the flight envelope: its Mach number and one of ISA altitude, dynamic
    pressure or equivalent airspeed (the others follow from the ISA, :mod:`dzvload.models.atmosphere`)."""

    name: str = Field(..., pattern=r"^[A-Za-z0-9_.-]+$", description="file-name safe label")
    mach: float = Field(..., gt=0.0, lt=1.0, description="Mach number [-]")
    altitude_m: Optional[float] = Field(None, ge=0.0, le=20000.0, description="ISA geopotential altitude [m]")
    dynamic_pressure: Optional[float] = Field(None, gt=0.0, description="q [Pa]")
    eas_m_s: Optional[float] = Field(None, gt=0.0, description="equivalent airspeed [m/s]")

    @model_validator(mode="after")
    def _one_way(self):
        given = [k for k in ("altitude_m", "dynamic_pressure", "eas_m_s") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError("exactly one of altitude_m, dynamic_pressure, eas_m_s (given: "
                             + (", ".join(given) or "none") + ")")
        if self.altitude_m is None:
            from dzvload.models.atmosphere import P0, P20

            p = self.pressure()
            if not P20 <= p <= P0:
                raise ValueError(f"Mach {self.mach} with {given[0]} {getattr(self, given[0])} gives a static pressure of "
                                 f"{p:.0f} Pa, outside the ISA's 0-20 km ({P20:.0f} to {P0:.0f} Pa)")
        return self

    def pressure(self) -> float:
        """Static pressure [Pa]: ISA at the altitude, else ``q / (0.7 M^2)``."""
        from dzvload.models.atmosphere import GAMMA, isa

        if self.altitude_m is not None:
            return isa(self.altitude_m)[0]
        q = self.dynamic_pressure if self.dynamic_pressure is not None else 0.5 * RHO_SEA_LEVEL * self.eas_m_s**2
        return q / (0.5 * GAMMA * self.mach**2)

    def flight(self, gravity: float) -> "Flight":
        """The :class:`Flight` of the point (Mach, dynamic pressure and the ISA temperature there)."""
        from dzvload.models.atmosphere import GAMMA, altitude_from_pressure, isa

        p = self.pressure()
        h = self.altitude_m if self.altitude_m is not None else altitude_from_pressure(p)
        return Flight(mach=self.mach, dynamic_pressure=0.5 * GAMMA * p * self.mach**2, temperature=isa(h)[1],
                      gravity=gravity)


class Reference(_Strict):
    chord: float = Field(..., gt=0.0, description="reference chord c [m]; b_ref = c/2 (Eq. 8)")


class Station(_Strict):
    axis: tuple[float, float, float] = Field(..., description="beam-axis point [m], x aft, y right, z up")
    ea: float = Field(..., gt=0.0, description="axial stiffness [N]")
    gj: float = Field(..., gt=0.0, description="torsional stiffness [N m^2]")
    ei_out: float = Field(..., gt=0.0, description="out-of-plane bending stiffness [N m^2]")
    ei_in: float = Field(..., gt=0.0, description="in-plane bending stiffness [N m^2]")
    mass: float = Field(..., ge=0.0, description="structural + non-structural mass per length [kg/m]")
    cg_aft: float = Field(0.0, description="section CG aft of the beam axis [m]")
    i_torsion: float = Field(0.0, ge=0.0, description="section pitch inertia about its CG [kg m^2/m]")
    chord: Optional[float] = Field(None, gt=0.0, description="streamwise chord [m] (lifting components)")
    incidence_deg: float = Field(0.0, description="incidence minus zero-lift angle [deg]")


class Lifting(_Strict):
    axis_chord_fraction: float = Field(..., gt=0.0, lt=1.0, description="beam axis position on the chord [-]")
    cl_alpha: Union[float, Literal["auto"]] = Field("auto", description="lift slope [1/rad] or DATCOM")


class Component(_Strict):
    name: str
    stations: list[Station] = Field(..., min_length=2)
    elements: list[int] = Field(..., description="elements per segment between stations")
    up: tuple[float, float, float] = Field((0.0, 0.0, 1.0), description="reference normal")
    lifting: Optional[Lifting] = None

    @model_validator(mode="after")
    def _segments(self):
        if len(self.elements) != len(self.stations) - 1 or any(n < 1 for n in self.elements):
            raise ValueError("elements: one positive count per segment between stations")
        if self.lifting is not None and any(s.chord is None for s in self.stations):
            raise ValueError("lifting components need a chord at every station")
        return self


class PointMassCfg(_Strict):
    name: str
    at: tuple[float, float, float] = Field(..., description="CG of the mass [m]; attached to the nearest node")
    mass: float = Field(..., gt=0.0, description="[kg] (half model)")
    inertia: tuple[float, float, float] = Field((0.0, 0.0, 0.0), description="about its CG [kg m^2]")
    component: Optional[str] = Field(None, description="restrict the attachment to this component")


class FuelTank(_Strict):
    name: str
    component: str
    y_range: tuple[float, float] = Field(..., description="spanwise extent [m]")
    mass: float = Field(..., gt=0.0, description="full-tank fuel mass [kg] (half model)")
    cg_aft: float = Field(0.0, description="fuel CG aft of the beam axis [m]")
    i_torsion: float = Field(0.0, ge=0.0, description="fuel pitch inertia per length about its CG [kg m^2/m] when full")


class ControlSurface(_Strict):
    component: str
    y_range: tuple[float, float]
    chord_fraction: float = Field(..., gt=0.0, lt=1.0, description="flap chord over local chord [-]")


class SensorCfg(_Strict):
    component: str
    station: int = Field(..., description="station index (negative from the end)")


class CutCfg(_Strict):
    component: str = Field(..., description="loads of this component outboard of the cut node")
    station: int = 0


class ModalFileCfg(_Strict):
    """Modes of one mass case from files (e.g. a Nastran SOL103 export), used instead of the beam FE.

    Paths are relative to the YAML file. The grids of ``shapes_csv`` must be the nodes of
    the beam axis the components describe (same coordinates within 1 mm): the strips are
    splined to those nodes and the cut is found on them. The first three modes are the
    rigid-body modes (frequency 0; any basis of Tx, Tz, Ry), the others free-free elastic
    modes of the symmetric half model, orthogonal with respect to the given masses.
    """

    mass_case: int = Field(..., ge=1, description="number of the mass case these modes belong to")
    modes_csv: str = Field(..., description="mode, frequency_hz, generalized_mass, damping_ratio [Hz, kg, -]")
    shapes_csv: str = Field(..., description="mode, grid, x, y, z, T1, T2, T3, R1, R2, R3 [m, m, rad]")
    masses_csv: Optional[str] = Field(None, description="lumped grid masses (CONM2-like): grid, mass, offset_x, "
                                      "offset_y, offset_z, ixx, iyy, izz [kg, m, kg m^2]")
    mass_matrix_csv: Optional[str] = Field(None, description="grid mass matrix (DMIG-like, each pair once): "
                                           "grid_i, dof_i, grid_j, dof_j, value [kg, kg m, kg m^2]; dof 1-6 = T1..R3")

    @field_validator("modes_csv", "shapes_csv", "masses_csv", "mass_matrix_csv")
    @classmethod
    def _relative_to_yaml(cls, v, info: ValidationInfo):
        base = (info.context or {}).get("base_dir")
        if v is None or base is None or Path(v).is_absolute():
            return v
        return str(Path(base) / v)

    @model_validator(mode="after")
    def _one_mass_source(self):
        if (self.masses_csv is None) == (self.mass_matrix_csv is None):
            raise ValueError("give exactly one of masses_csv (lumped) or mass_matrix_csv (full): force summation "
                             "and the trim need the grid masses")
        return self


class ModesCfg(_Strict):
    n_elastic: int = Field(..., ge=1, description="elastic modes kept in the dynamic model (the trim uses all)")
    damping: float = Field(0.02, ge=0.0, lt=1.0, description="modal damping ratio of the beam FE modes [-] "
                           "(modes from files carry their own damping_ratio)")
    file: Optional[list[ModalFileCfg]] = Field(None, description="modes from files instead of the beam FE, "
                                               "one set per mass case")


class AeroCfg(_Strict):
    method: Literal["strip", "dlm"] = Field(
        "strip", description="GAF source: Theodorsen strip theory or the doublet-lattice method (panelaero)")
    k: list[float] = Field(..., min_length=4, description="reduced frequencies omega b_ref / V [-], include 0")
    cd0: float = Field(0.012, ge=0.0, description="zero-lift drag coefficient [-]")
    oswald: float = Field(0.85, gt=0.0, le=1.0, description="span efficiency [-]")
    dlm_panels: tuple[PositiveInt, PositiveInt] = Field(
        (12, 1), description="DLM boxes per strip: chordwise (>= 2 on the elevator's surface), spanwise")
    dlm_kernel: Literal["parabolic", "quartic"] = Field(
        "parabolic", description="DLM kernel approximation (Rodden et al. 1971 parabolic, 1998 quartic)")

    @field_validator("k")
    @classmethod
    def _k(cls, v):
        if sorted(set(v)) != list(v) or v[0] != 0.0:
            raise ValueError("ascending distinct values starting at 0")
        return v


class RfaCfg(_Strict):
    method: Literal["minimum_state", "roger"] = "minimum_state"
    n_lag: Union[Literal["auto"], int] = Field(
        8, description="lag roots of the fit, 1 to 40; auto: the fewest of dzvload.aero.pipeline.LAG_LADDER "
        "whose state space passes the build's check against its GAFs")
    lags: Optional[list[float]] = Field(None, description="lag roots [-]; default spread over the k range")
    weight_k_floor: Optional[float] = Field(
        0.05, gt=0.0, description="Roger's fit weighs each tabulated k by weight_k_floor / k, at most 1 and "
        "at least weight_min: about the same relative accuracy from this k on; null: unweighted")
    weight_min: float = Field(0.3, ge=0.0, le=1.0, description="the least weight of a tabulated k in Roger's fit")
    rigid_body_weights: bool = Field(
        False, description="Roger's fit weighs the rigid-body modes' columns by a further min(1, weight_k_floor / k) "
        "(dzvload.aero.rfa.rigid_body_weights): their flight-mechanics derivatives fitted to about the same relative "
        "accuracy at small k. For an aircraft near neutral static stability (the doublet-lattice BWB); it can leave "
        "the balanced reduction no order without poles above 400 1/s")

    @field_validator("n_lag", mode="before")
    @classmethod
    def _count(cls, v):
        if v == "auto" or (type(v) is int and 1 <= v <= 40):
            return v
        raise ValueError("a count from 1 to 40, or auto")

    @model_validator(mode="after")
    def _lags_or_auto(self):
        if self.n_lag == "auto" and self.lags:
            raise ValueError("lags are given, so their count is fixed: drop them or give n_lag as a number")
        return self


class MassCase(_Strict):
    number: int = Field(..., ge=1)
    fuel_fraction: float = Field(..., ge=0.0, le=1.0)


class AircraftFem(_Strict):
    name: str
    description: str = ""
    flight: Flight
    reference: Reference
    components: list[Component] = Field(..., min_length=1)
    point_masses: list[PointMassCfg] = []
    fuel_tanks: list[FuelTank] = []
    controls: dict[str, ControlSurface]
    sensors: dict[str, SensorCfg]
    cut: CutCfg
    modes: ModesCfg
    aero: AeroCfg
    rfa: RfaCfg = RfaCfg()
    mass_cases: list[MassCase] = Field(..., min_length=1)
    flight_points: list[FlightPoint] = Field([], description="the envelope's points, `model build --flight-point`")
    reduce_states: int = Field(26, ge=1, description="default total states of the reduced model")
    _source: str = PrivateAttr("aircraft")
    _flight_where: str = PrivateAttr("flight")

    @property
    def source(self) -> str:
        """Where the description came from (the YAML file), for error messages."""
        return self._source

    @property
    def flight_where(self) -> str:
        """The YAML path of the flight condition flown: ``flight``, or ``flight_points[i]`` (:meth:`at_point`)."""
        return self._flight_where

    @model_validator(mode="after")
    def _refs(self):
        names = [c.name for c in self.components]
        if len(set(names)) != len(names):
            raise ValueError("component names must be unique")
        for t in self.fuel_tanks:
            if t.component not in names:
                raise ValueError(f"fuel tank {t.name}: unknown component {t.component}")
        for key, c in self.controls.items():
            if c.component not in names:
                raise ValueError(f"control {key}: unknown component {c.component}")
        for key, s in self.sensors.items():
            if s.component not in names:
                raise ValueError(f"sensor {key}: unknown component {s.component}")
        if self.cut.component not in names:
            raise ValueError(f"cut: unknown component {self.cut.component}")
        if "elevator" not in self.controls:
            raise ValueError("controls needs an 'elevator'")
        for s in ("cg", "tip"):
            if s not in self.sensors:
                raise ValueError(f"sensors needs '{s}'")
        nums = [m.number for m in self.mass_cases]
        if len(set(nums)) != len(nums):
            raise ValueError("mass case numbers must be unique")
        points = [f.name for f in self.flight_points]
        if len(set(points)) != len(points):
            raise ValueError("flight point names must be unique")
        return self

    def at_point(self, name: str | None) -> "AircraftFem":
        """The description flown at the flight point ``name`` (None: its own ``flight``)."""
        if name is None:
            return self
        i = next((k for k, f in enumerate(self.flight_points) if f.name == name), None)
        if i is None:
            known = ", ".join(f.name for f in self.flight_points) or "none in the description"
            raise InputError("--flight-point", name, f"a flight point of {self.source} ({known})")
        out = self.model_copy(update={"flight": self.flight_points[i].flight(self.flight.gravity)})
        out._source = self._source
        out._flight_where = f"flight_points[{i}]"
        return out


def parse(data: dict, source: str = "aircraft", base_dir: str | Path | None = None) -> AircraftFem:
    """Validate a mapping; errors become :class:`InputError` naming the YAML path.

    ``base_dir`` (the YAML file's directory) resolves the relative paths of ``modes.file``
    (without it they are relative to the working directory); those files must exist.
    ``source`` is kept (``AircraftFem.source``) for later errors.
    """
    ctx = None if base_dir is None else {"base_dir": str(base_dir)}
    try:
        cfg = AircraftFem.model_validate(data, context=ctx)
    except ValidationError as exc:
        from dzvload.validation import error_from_validation

        raise error_from_validation(exc, data, AircraftFem, prefix=f"{source}: ") from None
    cfg._source = source
    _check_modal_files(cfg, source)
    return cfg


def _check_modal_files(cfg: AircraftFem, source: str) -> None:
    """One modal file set per mass case, each file readable."""
    files = cfg.modes.file
    if files is None:
        return
    numbers = [c.number for c in cfg.mass_cases]
    seen = {}
    for i, f in enumerate(files):
        if f.mass_case not in numbers:
            raise InputError(f"{source}: modes.file[{i}].mass_case", f.mass_case,
                             "one of the mass case numbers " + ", ".join(map(str, numbers)))
        if f.mass_case in seen:
            raise InputError(f"{source}: modes.file[{i}].mass_case", f.mass_case,
                             f"already given in modes.file[{seen[f.mass_case]}]; one file set per mass case")
        seen[f.mass_case] = i
        for key in ("modes_csv", "shapes_csv", "masses_csv", "mass_matrix_csv"):
            path = getattr(f, key)
            if path is not None and not Path(path).is_file():
                raise InputError(f"{source}: modes.file[{i}].{key}", path,
                                 "an existing file (relative paths start at the YAML file's directory)")
    missing = [n for n in numbers if n not in seen]
    if missing:
        raise InputError(f"{source}: modes.file", missing, "one modal file set for every mass case; missing "
                         + ", ".join(map(str, missing)))


def default_config_path() -> Path:
    """The packaged BWB description ``dzvload/data/aircraft/bwb_fem.yaml``."""
    return Path(__file__).resolve().parent.parent / "data" / "aircraft" / "bwb_fem.yaml"


def load(path: str | Path | None = None) -> AircraftFem:
    """Read and validate an aircraft FE YAML (default: the packaged BWB)."""
    p = default_config_path() if path is None else Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise InputError("--config", str(p), f"cannot read: {exc.strerror}") from None
    from dzvload.yamlio import parse_yaml

    data = parse_yaml(text, str(p))
    if not isinstance(data, dict):
        raise InputError(str(p), None, "expected a mapping at the top level")
    return parse(data, str(p), p.resolve().parent)
