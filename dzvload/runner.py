"""The main job: study -> resolved case matrix -> one batched simulation -> metrics.

:func:`resolve` turns a validated :class:`dzvload.study.Study` into everything a run
needs (plants per mass case, feed-forward elements, the pilot signal, the closed loops),
checking everything that needs the model: signal names, stability of each closed loop,
the time step. :func:`simulate_cases` applies each feed-forward element exactly to the
pilot signal (``apply``, outside the loop) and runs the whole case matrix
(mass case x controller) in ONE call of :func:`dzvload.sim.simulate`.
:func:`compute_metrics` reduces the time histories to the tidy metrics rows.

Every error is a :class:`dzvload.errors.DzvloadError` whose ``where`` is a YAML path
and whose message is one line ``<yaml.path>: <value> - <what is allowed>``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Optional, Sequence

import numpy as np

from dzvload import study as S
from dzvload.errors import DzvloadError, InputError, ModelError, SimulationError

#: Units of the standard signals [SI].
UNITS = {
    "alpha": "rad", "q": "rad/s", "theta": "rad",
    "nz_cg": "m/s^2", "nz_tip_left": "m/s^2", "nz_tip_right": "m/s^2", "eta_z_law": "m/s^2",
    "Fx": "N", "Fy": "N", "Fz": "N", "Mx": "N*m", "My": "N*m", "Mz": "N*m",
    "elevator": "rad", "elevator_rate": "rad/s", "elevator_cmd": "rad",
    # further outputs of the built-in surrogate
    "u": "m/s", "tip_deflection": "m",
}
#: Order of the metrics of one (case, signal) in metrics.csv.
METRIC_ORDER = (
    "peak", "peak_total", "total_absorbed", "oscillation_index",
    "peak_reduction", "peak_total_reduction", "absorbed_reduction", "delay",
    "peak_rate", "time_rate_limited", "time_saturated",
)
#: Metrics averaged over the mass cases (rows with mass_case = "average").
AVERAGED = ("peak_reduction", "peak_total_reduction", "absorbed_reduction", "delay")
#: Extra (fatigue, handling) reductions averaged over the mass cases too.
EXTRA_AVERAGED = ("del_reduction",)
#: Lightly damped modes for the time-step check and the report: zeta below this.
LIGHT_ZETA = 0.5


def _err(cls, where: str, shown: str, allowed: str, value: Any = None) -> DzvloadError:
    return cls(where, value, allowed, message=f"{where}: {shown} - {allowed}")


def _rewrap(exc: DzvloadError, where: str, cls=None) -> DzvloadError:
    """An error of another module re-located at a YAML path (its own ``where`` kept as detail)."""
    cls = cls or type(exc)
    inner = str(exc.where or "")
    shown = "invalid" if exc.value is None else S._short(exc.value)
    detail = exc.allowed or str(exc)
    prefix = f"{inner} = " if inner and inner != where else ""
    return cls(where, exc.value, detail, message=f"{where}: {prefix}{shown} - {detail}")


# =========================================================================== resolved study


@dataclass
class ResolvedMassCase:
    """One mass case, ready to simulate.

    Attributes
    ----------
    id, name : str
        Identifier (as in the outputs) and readable name.
    where : str
        YAML path of the mass case (``mass_cases[3]`` or ``aircraft`` for defaults).
    fuel_fraction : float or None
        Fuel fraction [-].
    plant : object
        The plant (A, B, C, D, inputs, outputs); outputs include eta_z_law.
    static_loads : dict
        Static 1 g wing-root loads [N, N m] (0 when unknown).
    loop : dzvload.sim.ClosedLoop
        Plant + SAS/CAS + actuator.
    modes : list of (omega, zeta)
        Oscillatory closed-loop modes (actuator unlimited), omega [rad/s].
    """

    id: str
    name: str
    where: str
    fuel_fraction: Optional[float]
    plant: Any
    static_loads: dict[str, float]
    loop: Any
    modes: list[tuple[float, float]] = field(default_factory=list)


@dataclass
class ResolvedController:
    """A feed-forward controller: its label, spec, element (None for the reference) and kind."""

    label: str
    where: str
    spec: Any
    element: Any
    kind: str  # none, shaper, butterworth, bessel, notch, tf, cascade, ...


@dataclass
class Resolved:
    """A study with every model and design resolved (see :func:`resolve`).

    Attributes
    ----------
    study : Study
        The validated study.
    base_dir : Path
        Directory the study's relative paths refer to.
    time : ndarray, shape (N,)
        Uniform time grid [s].
    pilot : ndarray, shape (N,)
        Pilot signal [rad] (SAS: elevator command; CAS: pitch-rate demand [rad/s]).
    mass_cases : list of ResolvedMassCase
    controllers : list of ResolvedController
    record : list of str
        Signals written to timeseries.npz.
    simulated : list of str
        Signals the engine records (record plus what the metrics need).
    inputs : list of dict
        Input files read: ``{"role", "path", "sha256"}``.
    warnings : list of str
        One-line warnings (e.g. a filter whose DC gain is not 1).
    """

    study: Any
    base_dir: Path
    time: np.ndarray
    pilot: np.ndarray
    mass_cases: list[ResolvedMassCase]
    controllers: list[ResolvedController]
    record: list[str]
    simulated: list[str]
    inputs: list[dict[str, str]]
    warnings: list[str] = field(default_factory=list)

    @property
    def reference(self) -> str:
        """Label of the reference controller (type none)."""
        return next(c.label for c in self.controllers if c.element is None)

    @property
    def n_cases(self) -> int:
        """Size of the case matrix (mass cases x controllers)."""
        return len(self.mass_cases) * len(self.controllers)


# =========================================================================== plants


def _input_record(role: str, path: Path, shown: str) -> dict[str, str]:
    from dzvload.report.manifest import sha256_file

    return {"role": role, "path": shown, "sha256": sha256_file(path)}


#: Built surrogate mass cases by (configuration digest or None for the shipped one, id).
#: The build is deterministic and its results immutable, so a process builds each once.
_SURROGATE_CACHE: dict[tuple[Optional[str], str], Any] = {}


def _builtin_cases(study, known: Sequence[str], what: str) -> list[tuple[Optional[S.MassCaseSpec], str, str]]:
    """``(spec or None, id of the built-in's mass case, yaml path)`` of every mass case the study
    asks for: all of *known* without ``mass_cases``, else each spec's ``plant.case`` or ``id``."""
    if study.mass_cases is None:
        return [(None, r, "aircraft") for r in known]
    wanted = []
    for i, m in enumerate(study.mass_cases):
        explicit = m.plant is not None and m.plant.case is not None
        ref = m.plant.case if explicit else m.id
        if str(ref) not in known:
            w = f"mass_cases[{i}].plant.case" if explicit else f"mass_cases[{i}].id"
            raise _err(InputError, w, repr(ref), f"a mass case of {what}: {', '.join(known)}")
        wanted.append((m, str(ref), f"mass_cases[{i}]"))
    return wanted


def _surrogate(study, base_dir: Path, inputs: list) -> list[tuple[Optional[S.MassCaseSpec], Any, str]]:
    """``(spec or None, surrogate MassCase, yaml path)`` of every mass case the study asks for.

    Only the requested mass cases are built; the surrogate's configuration file (the
    study's or the shipped one) is recorded in *inputs*.
    """
    try:
        from dzvload.models import build_mass_cases, load_aircraft_config
    except ImportError:  # the package may not re-export them
        from dzvload.models.surrogate import build_mass_cases, load_aircraft_config

    ac = study.aircraft
    config = None
    if ac.config is not None:
        config = S.resolve_path(base_dir, ac.config)
        if not config.is_file():
            raise _err(InputError, "aircraft.config", repr(ac.config), "an existing surrogate configuration file (relative to the study file)")
        inputs.append(_input_record("aircraft.config", config, ac.config))
        key = inputs[-1]["sha256"]
    else:
        key = None
        default = _default_surrogate_config()
        if default is not None:
            inputs.append(_input_record("aircraft.config (default)", default, "dzvload/data/aircraft/" + default.name))
    where_cfg = "aircraft.config" if config is not None else "aircraft"
    try:
        cfg = load_aircraft_config(config)
    except DzvloadError as exc:
        raise _rewrap(exc, where_cfg) from None
    known = {str(m.id): m.id for m in cfg.mass_cases}
    wanted = _builtin_cases(study, list(known), "the surrogate")
    todo = [known[r] for _, r, _ in wanted if (key, r) not in _SURROGATE_CACHE]
    if todo:
        try:
            built = build_mass_cases(cfg, ids=list(dict.fromkeys(todo)))
        except DzvloadError as exc:
            raise _rewrap(exc, where_cfg) from None
        for c in built:
            _SURROGATE_CACHE[(key, str(c.id))] = c
    return [(m, _SURROGATE_CACHE[(key, r)], w) for m, r, w in wanted]


#: Shipped chain plants by mass case id (read once per process; immutable).
_CHAIN_CACHE: dict[str, dict] = {}
CHAIN_CASES = ("1", "2", "3", "4", "5", "6", "7")


def _chain(study, inputs: list) -> list[tuple[Optional[S.MassCaseSpec], dict, str]]:
    """``(spec or None, defaults, yaml path)`` of every mass case the study asks for, from the
    shipped plants of the aeroelastic chain (``builtin: bwb_fem``). *defaults* holds the
    plant, its SAS gains, 1 g loads, fuel fraction and name (from the file's meta); each
    file read is recorded in *inputs*."""
    from importlib.resources import files

    from dzvload.models.io import read_npz

    out = []
    for m, ref, where in _builtin_cases(study, CHAIN_CASES, "the built-in bwb_fem"):
        path = Path(str(files("dzvload") / "data" / "aircraft" / "bwb_fem" / f"bwb_mc{ref}.npz"))
        inputs.append(_input_record(f"aircraft (bwb_fem mass case {ref})", path, f"dzvload/data/aircraft/bwb_fem/{path.name}"))
        if ref not in _CHAIN_CACHE:
            plant = read_npz(path)
            meta = plant.meta
            _CHAIN_CACHE[ref] = {
                "id": ref, "name": f"mass case {ref}", "fuel_fraction": meta.get("fuel_fraction"), "plant": plant,
                "sas_gains": {k: meta["sas_gains"][k] for k in ("k_alpha", "k_q")}, "static_loads": meta["static_loads"],
            }
        out.append((m, _CHAIN_CACHE[ref], where))
    return out


def _default_surrogate_config() -> Optional[Path]:
    """The shipped surrogate configuration file (``dzvload/data/aircraft/``), if present."""
    from importlib.resources import files

    p = Path(str(files("dzvload") / "data" / "aircraft" / "nacre_bwb_surrogate.yaml"))
    return p if p.is_file() else None


def _attr(obj: Any, *names: str, default: Any = None) -> Any:
    for n in names:
        if isinstance(obj, dict) and n in obj:
            return obj[n]
        if hasattr(obj, n):
            return getattr(obj, n)
    return default


def _gains(obj: Any, keys: Sequence[str]) -> Optional[dict[str, float]]:
    if obj is None:
        return None
    if isinstance(obj, dict):
        return {k: float(obj[k]) for k in keys if k in obj}
    if isinstance(obj, (tuple, list)):
        return {k: float(v) for k, v in zip(keys, obj)}
    return {k: float(getattr(obj, k)) for k in keys if hasattr(obj, k)}


def _file_path(study, rel: str, fwhere: str, base_dir: Path, inputs: list) -> tuple[Path, str]:
    """The model file at *rel* (checked, recorded in *inputs*) and its format."""
    ac = study.aircraft
    path = S.resolve_path(base_dir, rel)
    if not path.is_file():
        raise _err(InputError, fwhere, repr(rel), "an existing .npz or .mat model file (relative to the study file)")
    fmt = ac.format if ac.format != "auto" else path.suffix.lower().lstrip(".")
    if fmt not in ("npz", "mat"):
        raise _err(InputError, fwhere, repr(rel), "a .npz or .mat file (or set aircraft.format)")
    if fmt != path.suffix.lower().lstrip("."):
        raise _err(InputError, "aircraft.format", repr(fmt), f"the format of the file's extension ({rel})")
    if not any(r["path"] == rel for r in inputs):
        inputs.append(_input_record(fwhere, path, rel))
    return path, fmt


def _read_model(path: Path, rel: str, fwhere: str, prefix: Optional[str], pwhere: str):
    """A plant of a model file, errors located at the YAML path (*pwhere* for a prefix)."""
    from dzvload.models import io as mio

    try:
        return mio.read_plant(path, prefix=prefix)
    except DzvloadError as exc:
        exc.where = str(exc.where or "").replace(str(path), rel)
        at = pwhere if prefix is not None and "prefix" in str(exc.allowed) else fwhere
        raise _rewrap(exc, at, ModelError) from None


def _file_signal(name: str, names: list[str]) -> Optional[str]:
    """A signal of the file by name, or by its 0-based index given as a string."""
    if name in names:
        return name
    if name.isdigit() and int(name) < len(names):
        return names[int(name)]
    return None


def _standard_names(study, raw, rel: str):
    """The plant with dzvload's standard signal names (``aircraft.signals``, or as the file has them)."""
    from dzvload.models.statespace import STANDARD_OUTPUTS

    names_in, names_out = [str(x) for x in raw.inputs], [str(x) for x in raw.outputs]
    sig = study.aircraft.signals
    if sig is None:
        if "elevator" not in names_in:
            raise _err(ModelError, "aircraft.signals", "missing",
                       f"a signal map: {rel} has no input named 'elevator' (inputs: {', '.join(names_in)})")
        if not any(o in STANDARD_OUTPUTS for o in names_out):
            raise _err(ModelError, "aircraft.signals", "missing",
                       f"a signal map: no output of {rel} has a standard name ({', '.join(names_out)}); "
                       f"standard: {', '.join(STANDARD_OUTPUTS)}")
        return raw
    elevator = _file_signal(sig.elevator, names_in)
    if elevator is None:
        raise _err(ModelError, "aircraft.signals.elevator", repr(sig.elevator), f"an input of {rel}: {', '.join(names_in)}")
    mapping = {elevator: "elevator"}
    for std, name in sig.outputs.items():
        got = _file_signal(name, names_out)
        if got is None:
            raise _err(ModelError, f"aircraft.signals.outputs.{std}", repr(name), f"an output of {rel}: {', '.join(names_out)}")
        if got in mapping:
            raise _err(ModelError, f"aircraft.signals.outputs.{std}", repr(name), "a file signal mapped to one standard name only")
        mapping[got] = std
    clash = [n for n in names_out if n not in mapping and n in mapping.values()]
    if clash:
        raise _err(ModelError, "aircraft.signals.outputs", repr(clash[0]),
                   f"a map that does not give a standard name already used by another output of {rel}")
    try:
        return raw.rename(mapping, where="aircraft.signals")
    except DzvloadError as exc:
        raise _rewrap(exc, "aircraft.signals", ModelError) from None


def _meta_defaults(plant) -> Optional[dict]:
    """What a model file's meta gives a mass case: SAS/CAS gains, 1 g loads, fuel fraction, name."""
    meta = getattr(plant, "meta", None) or {}
    got = {k: meta[k] for k in ("sas_gains", "cas_gains", "static_loads", "fuel_fraction") if k in meta}
    return got or None


def _file_cases(study, base_dir: Path, inputs: list) -> list[tuple]:
    """``(spec or None, defaults, yaml path, id, plant)`` of every mass case from model files.

    Without ``mass_cases`` the cases are the plants of ``aircraft.file``: its one plant
    (id ``1``) or one per variable prefix (id = the prefix).
    """
    ac = study.aircraft
    out = []
    if study.mass_cases is None:
        path, _ = _file_path(study, ac.file, "aircraft.file", base_dir, inputs)
        from dzvload.models import io as mio

        try:
            prefixes = mio.plant_prefixes(path)
        except DzvloadError as exc:
            exc.where = str(exc.where or "").replace(str(path), ac.file)
            raise _rewrap(exc, "aircraft.file", ModelError) from None
        for pre in prefixes or [None]:
            raw = _read_model(path, ac.file, "aircraft.file", pre, "aircraft.file")
            plant = _standard_names(study, raw, ac.file)
            out.append((None, _meta_defaults(raw), "aircraft.file", pre or "1", plant))
        return out
    for i, m in enumerate(study.mass_cases):
        where = f"mass_cases[{i}].plant"
        own = m.plant is not None and m.plant.file is not None
        rel, fwhere = (m.plant.file, f"{where}.file") if own else (ac.file, "aircraft.file")
        path, _ = _file_path(study, rel, fwhere, base_dir, inputs)
        prefix = m.plant.prefix if m.plant is not None else None
        if prefix is None and not own:
            from dzvload.models import io as mio

            found = mio.plant_prefixes(path)
            if found:
                raise _err(InputError, f"{where}.prefix", "missing", f"the mass case's prefix in {rel}: {', '.join(found)}")
        raw = _read_model(path, rel, fwhere, prefix, f"{where}.prefix")
        out.append((m, _meta_defaults(raw), f"mass_cases[{i}]", str(m.id), _standard_names(study, raw, rel)))
    return out
def with_eta_z_law(plant):
    if hasattr(plant, "with_eta_z_law"):
        return plant.with_eta_z_law()
    return _with_eta_z_law(plant)


def _with_eta_z_law(plant):
    """The plant with an ``eta_z_law`` output (Eq. 17) appended when it lacks one.

    Raises
    ------
    ModelError
        When eta_z_law is missing and one of nz_tip_left, nz_tip_right, nz_cg is too.
    """
    outs = [str(o) for o in plant.outputs]
    if "eta_z_law" in outs:
        return plant
    need = ("nz_tip_left", "nz_tip_right", "nz_cg")
    missing = [n for n in need if n not in outs]
    if missing:
        raise ModelError("outputs", missing[0], "eta_z_law, or nz_tip_left, nz_tip_right and nz_cg to form it (Eq. 17)")
    w = np.zeros(len(outs))
    w[outs.index("nz_tip_left")] += 0.5
    w[outs.index("nz_tip_right")] += 0.5
    w[outs.index("nz_cg")] -= 1.0
    C = np.vstack([np.asarray(plant.C, float), w @ np.asarray(plant.C, float)])
    D = np.vstack([np.asarray(plant.D, float), w @ np.asarray(plant.D, float)])
    return _replace_outputs(plant, C, D, outs + ["eta_z_law"])


def _replace_outputs(plant, C, D, outputs):
    import dataclasses

    if hasattr(plant, "with_outputs"):
        return plant.with_outputs(C=C, D=D, outputs=outputs)
    if dataclasses.is_dataclass(plant):
        return dataclasses.replace(plant, C=C, D=D, outputs=tuple(outputs))
    return type(plant)(A=plant.A, B=plant.B, C=C, D=D, inputs=plant.inputs, outputs=tuple(outputs))


def _closed_loop_modes(loop) -> list[tuple[float, float]]:
    """Oscillatory modes (Im > 0) of the loop with the actuator unlimited: (omega [rad/s], zeta)."""
    F = loop.linear_matrices()[0]
    lam = np.linalg.eigvals(F) if F.size else np.zeros(0, complex)
    modes = []
    for z in lam:
        if z.imag > 1e-9:
            w = abs(z)
            modes.append((float(w), float(-z.real / w)))
    modes.sort()
    return modes


def _controller(study, spec: Optional[S.MassCaseSpec], default, i_where: str):
    from dzvload.sim import cas, sas

    if study.loop.type == "sas":
        g = spec.sas.model_dump() if spec is not None and spec.sas is not None else _gains(_attr(default, "sas_gains", "sas"), ("k_alpha", "k_q"))
        if not g or "k_alpha" not in g:
            raise _err(InputError, f"{i_where}.sas", "missing", "SAS gains {k_alpha, k_q} (the model gives none)")
        return sas(g["k_alpha"], g.get("k_q", 0.0))
    if spec is not None and spec.cas is not None:
        g = spec.cas.model_dump()
    else:
        g = _surrogate_cas(_attr(default, "cas_gains", "cas"))
    if not g or "kp" not in g or "ki" not in g:
        raise _err(InputError, f"{i_where}.cas", "missing", "CAS gains {kp, ki, k_alpha} (the model gives none)")
    return cas(g["kp"], g["ki"], g.get("k_alpha", 0.0))


def _surrogate_cas(gains) -> Optional[dict[str, float]]:
    """The surrogate's CAS gains in the convention of :func:`dzvload.sim.cas`.

    The surrogate states its law as ``elevator = k_alpha alpha + k_p (q - q_cmd) +
    k_i int (q - q_cmd) dt``; :func:`dzvload.sim.cas` is ``c = kp (r - q) + ki int (r - q)
    dt + k_alpha alpha``, so ``kp = -k_p`` and ``ki = -k_i``.
    """
    if gains is None:
        return None
    g = _gains(gains, ("k_p", "k_i", "k_alpha", "kp", "ki"))
    if "k_p" in g:
        return {"kp": -g["k_p"], "ki": -g.get("k_i", 0.0), "k_alpha": g.get("k_alpha", 0.0)}
    return g


def build_actuator(study):
    """The elevator actuator of the study (limits converted from degrees to radians)."""
    from dzvload.sim import Actuator

    a = study.actuator.elevator
    try:
        return Actuator(
            tau=a.tau_s, rate_limit=math.radians(a.rate_limit_deg_s),
            pos_min=math.radians(a.min_deg), pos_max=math.radians(a.max_deg),
        )
    except DzvloadError as exc:
        raise _rewrap(exc, "actuator.elevator") from None


def _static_loads(spec: Optional[S.MassCaseSpec], default) -> dict[str, float]:
    out = {ld: 0.0 for ld in S.LOADS}
    d = _attr(default, "static_loads") if default is not None else None
    if d is not None:
        if isinstance(d, dict):
            out.update({k: float(v) for k, v in d.items() if k in out})
        else:
            out.update({k: float(getattr(d, k)) for k in S.LOADS if hasattr(d, k)})
    if spec is not None and spec.static_loads is not None:
        out.update(spec.static_loads)
    return out


def _mass_cases(study, base_dir: Path, inputs: list, warns: Optional[list[str]] = None) -> list[ResolvedMassCase]:
    from dzvload.sim import ClosedLoop

    actuator = build_actuator(study)
    files = not isinstance(study.aircraft, S.BuiltinAircraft)
    resolved = []
    if not files:
        chain = study.aircraft.builtin == "bwb_fem"
        for m, c, where in (_chain(study, inputs) if chain else _surrogate(study, base_dir, inputs)):
            mc_id = str(m.id) if m is not None else str(_attr(c, "id"))
            resolved.append((m, c, where, mc_id, _attr(c, "plant")))
    else:
        resolved = _file_cases(study, base_dir, inputs)

    out = []
    no_law = []
    for m, default, where, mc_id, plant in resolved:
        name = (m.name if m is not None and m.name else None) or str(_attr(default, "name", default=f"mass case {mc_id}"))
        fuel = m.fuel_fraction if m is not None and m.fuel_fraction is not None else _attr(default, "fuel_fraction")
        try:
            plant = with_eta_z_law(plant)
        except DzvloadError as exc:
            if not files:
                raise _rewrap(exc, where) from None
            no_law.append(str(exc.value))
        try:
            ctrl = _controller(study, m, default, where)
        except InputError:
            if m is not None or not files:
                raise
            raise _err(InputError, "mass_cases", "missing",
                       f"mass cases with {study.loop.type.upper()} gains: plant {mc_id!r} of aircraft.file has none in its meta") from None
        try:
            loop = ClosedLoop(plant, ctrl, actuator, label=f"mass case {mc_id}")
        except DzvloadError as exc:
            raise _rewrap(exc, "aircraft.signals" if files else where) from None
        out.append(ResolvedMassCase(
            id=mc_id, name=name, where=where, fuel_fraction=None if fuel is None else float(fuel),
            plant=plant, static_loads=_static_loads(m, default), loop=loop,
        ))
    if no_law and warns is not None:
        warns.append(f"aircraft: no eta_z_law output and no {no_law[0]} to form it (Eq. 17): "
                     "the eta_z-law figures are left out")
    return out
# =========================================================================== controllers

_FILTER_KINDS = ("butterworth", "bessel", "notch")


_SHAPER_TYPES = ("shaper", "shaper_params", "shaper_impulses")
_FILTER_TYPES = ("filter", "tf")


def _is_shaper_spec(spec) -> bool:
    return spec.type in _SHAPER_TYPES or (spec.type == "cascade" and all(_is_shaper_spec(st) for st in spec.stages))


def _is_filter_spec(spec) -> bool:
    return spec.type in _FILTER_TYPES or (spec.type == "cascade" and all(_is_filter_spec(st) for st in spec.stages))


def _build_element(spec, where: str, warns: Optional[list[str]] = None):
    """The feed-forward element of a controller spec (a Shaper or a Filter object).

    A cascade of shapers is :func:`dzvload.shapers.cascade` (exact product); a cascade of
    filters is the product of their polynomials (:func:`dzvload.filters.from_tf`). A
    mixed cascade is refused: its output could not be computed exactly.
    """
    from dzvload import filters, shapers

    if spec.type == "shaper":
        return shapers.design(spec.kind, spec.omega, spec.zeta, **spec.params)
    if spec.type == "shaper_params":
        return shapers.from_params(spec.A, spec.T, spec.alpha)
    if spec.type == "shaper_impulses":
        return shapers.from_impulses(spec.amplitudes, spec.times)
    if spec.type == "filter":
        return filters.design(spec.kind, omega=spec.omega, **spec.params)
    if spec.type == "tf":
        return filters.from_tf(spec.num, spec.den, name=spec.label)
    if spec.type == "cascade":
        parts = [checked_element(st, f"{where}.stages[{j}]", warns) for j, st in enumerate(spec.stages)]
        if _is_shaper_spec(spec):
            return shapers.cascade(*parts)
        if _is_filter_spec(spec):
            num, den = np.array([1.0]), np.array([1.0])
            for f in parts:
                num, den = np.polymul(num, f.num), np.polymul(den, f.den)
            return filters.from_tf(list(num), list(den), name=spec.label)
        raise _err(InputError, f"{where}.stages", "shapers and filters mixed",
                   "stages that are all shapers or all filters (a mixed cascade has no exact output)")
    raise AssertionError(spec.type)  # pragma: no cover - the schema forbids other types


_SPEC_FIELDS = ("kind", "omega", "zeta", "params", "A", "T", "alpha", "amplitudes", "times", "num", "den", "stages")
#: Names other modules use in ``where`` for a spec field.
_WHERE_ALIASES = {"type": "kind", "impulses": "amplitudes", "impulses.times": "times"}


def checked_element(spec, where: str, warns: Optional[list[str]] = None):
    """:func:`_build_element` with errors located at the spec field; DC-gain warnings go to *warns*."""
    import warnings

    from dzvload.shapers import DCGainWarning

    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", DCGainWarning)
            el = _build_element(spec, where, warns)
    except DzvloadError as exc:
        if exc.where and str(exc.where).startswith(where):
            raise
        inner = str(exc.where or "").lstrip("-")
        inner = _WHERE_ALIASES.get(inner, inner)
        if inner in _SPEC_FIELDS and inner in type(spec).model_fields:
            loc = f"{where}.{inner}"
        elif spec.type in ("shaper", "filter") and inner in spec.params:
            loc = f"{where}.params.{inner}"
        elif spec.type in ("shaper", "filter") and inner and inner not in type(spec).model_fields:
            loc = f"{where}.params"
        else:
            loc = where
        shown = "invalid" if exc.value is None else S._short(exc.value)
        raise InputError(loc, exc.value, exc.allowed, message=f"{loc}: {shown} - {exc.allowed or exc}") from None
    for w in caught:
        if issubclass(w.category, DCGainWarning) and warns is not None:
            warns.append(f"{where} ({spec.label or spec.type}): {w.message}")
    return el


def _kind(spec) -> str:
    """Role of a controller: none, shaper, butterworth, bessel, notch or tf."""
    if spec.type == "none":
        return "none"
    if _is_shaper_spec(spec):
        return "shaper"
    if spec.type == "filter":
        return spec.kind.lower()
    return "tf"


def build_controllers(study, warns: Optional[list[str]] = None) -> list[ResolvedController]:
    """The study's controllers with their feed-forward elements designed and checked.

    Design warnings (e.g. a filter's DC gain) are appended to *warns* when given.
    """
    out = []
    for i, spec in enumerate(study.controllers):
        where = f"controllers[{i}]"
        el = None if spec.type == "none" else checked_element(spec, where, warns)
        out.append(ResolvedController(label=spec.label, where=where, spec=spec, element=el, kind=_kind(spec)))
    return out


def min_delay(element) -> Optional[float]:
    """Shortest positive delay of a feed-forward element [s] (None: no delay, e.g. a filter).

    From the expanded terms ``c exp(-s d) / s^m`` of a shaper: the smallest ``d > 0``.
    """
    terms = getattr(element, "terms", None)
    if terms is None:
        return None
    if callable(terms):
        terms = terms()
    ds = [float(t[1]) for t in terms if float(t[1]) > 0]
    return min(ds) if ds else None


def notch_frequency(ctrl: ResolvedController) -> Optional[float]:
    """Notch frequency [rad/s]: the designed omega, or |zero| of an explicit numerator's lightest zero pair."""
    spec = ctrl.spec
    if spec.type == "filter":
        return float(spec.omega)
    if spec.type == "tf":
        z = np.roots(spec.num)
        z = z[np.abs(z.imag) > 0]
        if z.size:
            return float(np.abs(z[np.argmin(np.abs(z.real) / np.abs(z))]))
    return None


# =========================================================================== manoeuvre, grid


def time_grid(sim: S.SimulationSpec) -> np.ndarray:
    """Uniform grid ``0, dt, ..., duration`` [s]."""
    n = int(round(sim.duration_s / sim.dt_s))
    return np.arange(n + 1) * sim.dt_s


def pilot_signal(study, t: np.ndarray, base_dir: Path, inputs: list) -> np.ndarray:
    """The pilot manoeuvre on *t*, in rad (SAS) or rad/s (CAS)."""
    from dzvload import maneuvers as mv

    m = study.maneuver
    r = math.radians
    if m.type == "push_pull":
        return mv.push_pull(t, r(m.push_deg), r(m.pull_deg), m.t_start_s, m.ramp_s, m.push_s, m.pull_s)
    if m.type == "doublet":
        return mv.doublet(t, r(m.amplitude_deg), m.t_start_s, m.half_period_s, m.ramp_s)
    if m.type == "step":
        return mv.step(t, r(m.amplitude_deg), m.t_start_s, m.ramp_s)
    if m.type == "checked":
        lim = None if m.reverse_limit_deg is None else r(m.reverse_limit_deg)
        return mv.checked(t, r(m.amplitude_deg), m.omega, m.t_start_s, m.return_s, lim)
    path = S.resolve_path(base_dir, m.file)
    times, values = mv.read_csv_signal(path, m.time_column, m.value_column, "maneuver.file")
    inputs.append(_input_record("maneuver.file", path, m.file))
    values = values * m.scale * (math.pi / 180.0 if m.unit == "deg" else 1.0)
    pilot = mv.from_samples(t, times, values, m.t_start_s)
    if abs(pilot[0]) > 1e-12 * max(float(np.max(np.abs(pilot))), 1e-300):
        shown = f"{pilot[0] / (math.pi / 180.0 if m.unit == 'deg' else 1.0) / m.scale:.6g} {m.unit} at t = 0"
        raise _err(InputError, "maneuver.file", shown,
                   "a pilot signal that starts at 0 (an increment on the trim: subtract the trim value)")
    return pilot


# =========================================================================== resolve


def _check_signals(study, outputs: Sequence[str]) -> tuple[list[str], list[str]]:
    from dzvload.sim import ACTUATOR_SIGNALS

    known = list(outputs) + list(ACTUATOR_SIGNALS) + list(S.RUNNER_SIGNALS)
    if study.simulation.record is None:
        record = known
    else:
        record = []
        for i, name in enumerate(study.simulation.record):
            if name not in known:
                raise _err(InputError, f"simulation.record[{i}]", repr(name), f"a signal of the model: {', '.join(known)}")
            record.append(name)
    for key in ("loads", "delay_signals"):
        for i, name in enumerate(getattr(study.metrics, key)):
            if name not in outputs:
                raise _err(InputError, f"metrics.{key}[{i}]", repr(name), f"a plant output: {', '.join(outputs)}")
    if study.report.mode_driven is not None:
        for i, name in enumerate(study.report.mode_driven):
            if name not in study.metrics.loads:
                raise _err(InputError, f"report.mode_driven[{i}]", repr(name), f"one of metrics.loads: {', '.join(study.metrics.loads)}")
    labels = [c.label for c in study.controllers]
    for role in ("shaper", "butterworth", "bessel", "notch"):
        for i, lab in enumerate(getattr(study.report.roles, role) or []):
            if lab not in labels:
                raise _err(InputError, f"report.roles.{role}[{i}]", repr(lab), f"a controller label: {', '.join(labels)}")
    need = [s for s in list(study.metrics.loads) + list(study.metrics.delay_signals) if s not in record]
    engine = [s for s in record if s not in S.RUNNER_SIGNALS]
    for s in need + ["eta_z_law", "elevator", "elevator_rate"]:
        if s not in engine and (s in outputs or s in ACTUATOR_SIGNALS):
            engine.append(s)
    return record, engine


def _signals_of_the_model(study, outputs: Sequence[str]):
    """The study with ``metrics.loads`` and ``metrics.delay_signals`` left at their defaults
    narrowed to the signals the model has (a user's model may have fewer loads)."""
    m = study.metrics
    update = {}
    for key in ("loads", "delay_signals"):
        if key in m.model_fields_set:
            continue
        have = [s for s in getattr(m, key) if s in outputs]
        if have != list(getattr(m, key)):
            if key == "loads" and not have:
                raise _err(InputError, "metrics.loads", "default (all six)",
                           f"loads the model has: it has none of {', '.join(S.LOADS)} (outputs: {', '.join(outputs)})")
            update[key] = have
    if not update:
        return study
    return study.model_copy(update={"metrics": m.model_copy(update=update)})


def check_time_step(study, mcs: list[ResolvedMassCase], ctrls: list[ResolvedController],
                    warns: Optional[list[str]] = None) -> None:
    """Check every loop (stable with no limit active, modes resolved by dt); note coarse grids.

    Raises :class:`~dzvload.errors.SimulationError` located at the mass case or
    ``simulation.dt_s`` (exit code 2 from the CLI). A grid with fewer than
    ``samples_per_delay`` samples in a shaper's shortest delay is no error: the engine
    takes the shaped signal exactly between samples (:func:`engine_input`); only the
    sampled feed-forward signal in the results shows the shaper's corners to within a step,
    and a note says so in *warns*.
    """
    from dzvload.sim import check_loop

    dt = study.simulation.dt_s
    for mc in mcs:
        try:
            check_loop(mc.loop, dt, mc.where)
        except SimulationError as exc:
            if exc.where == "dt":
                raise _err(SimulationError, "simulation.dt_s", repr(dt), exc.allowed, dt) from None
            raise _err(
                SimulationError, mc.where, f"closed loop ({study.loop.type}) unstable, largest real part {exc.value:.4g} 1/s",
                "a stable closed loop with the actuator unlimited (check the loop gains and their signs)", exc.value,
            ) from None
        mc.modes = _closed_loop_modes(mc.loop)
        light = [w for w, z in mc.modes if z < LIGHT_ZETA]
        spp = study.simulation.samples_per_period
        if light and dt > 2 * math.pi / (max(light) * spp):
            raise _err(
                SimulationError, "simulation.dt_s", repr(dt),
                f"a time step <= {2 * math.pi / (max(light) * spp):.4g} s: {spp:g} samples per period of the fastest "
                f"lightly damped mode ({max(light):.4g} rad/s, {mc.where})", dt,
            )
    if warns is not None:
        warns.extend(coarse_delay_notes(study, ctrls))


def coarse_delay_notes(study, ctrls: list[ResolvedController]) -> list[str]:
    """One note per shaper whose shortest delay holds fewer than ``samples_per_delay`` samples."""
    dt, spd = study.simulation.dt_s, study.simulation.samples_per_delay
    notes = []
    for c in ctrls:
        d = min_delay(c.element) if c.element is not None else None
        if d is not None and dt > d / spd:
            notes.append(
                f"simulation.dt_s = {dt:g} s: fewer than {spd:g} samples in the shortest delay ({d:.4g} s) of "
                f"{c.where} ({c.label}); the simulation is exact between samples, the sampled feed-forward "
                f"signal shows its corners to within one step"
            )
    return notes


def resolve(study, base_dir: Path | str, *, check: bool = True) -> Resolved:
    """Resolve a validated study: plants, elements, pilot signal, loops; check them.

    Parameters
    ----------
    study : Study
        Validated study (:func:`dzvload.study.load_study`).
    base_dir : Path
        Directory of the study file (relative paths start there).
    check : bool
        Check stability and time step (default True; the plotting helpers may skip it).

    Returns
    -------
    Resolved

    Raises
    ------
    InputError, ModelError, SimulationError
        One line naming the YAML path.
    """
    base_dir = Path(base_dir)
    inputs: list[dict[str, str]] = []
    warns: list[str] = []
    mcs = _mass_cases(study, base_dir, inputs, warns)
    outputs = [str(o) for o in mcs[0].plant.outputs]
    for mc in mcs[1:]:
        other = [str(o) for o in mc.plant.outputs]
        missing = [o for o in outputs if o not in other]
        if missing:
            raise _err(ModelError, mc.where, f"no output {missing[0]!r}", f"the same outputs in every mass case ({mcs[0].where} has {', '.join(outputs)})")
    study = _signals_of_the_model(study, outputs)
    record, engine = _check_signals(study, outputs)
    ctrls = build_controllers(study, warns)
    t = time_grid(study.simulation)
    pilot = pilot_signal(study, t, base_dir, inputs)
    if check:
        check_time_step(study, mcs, ctrls, warns)
    else:
        for mc in mcs:
            mc.modes = _closed_loop_modes(mc.loop)
    return Resolved(study=study, base_dir=base_dir, time=t, pilot=pilot, mass_cases=mcs, controllers=ctrls,
                    record=record, simulated=engine, inputs=inputs, warnings=warns)


def load_and_resolve(path: Path | str, *, check: bool = True) -> tuple[Resolved, str]:
    """:func:`dzvload.study.load_study` then :func:`resolve`; returns (resolved, study text)."""
    study, text = S.load_study(path)
    return resolve(study, Path(path).resolve().parent, check=check), text


def resolve_results(results_dir: Path | str, *, check: bool = False) -> Resolved:
    """Re-resolve the study of a results directory (models and designs, no simulation).

    Reads ``study_resolved.json`` (absolute paths), so it works wherever the results
    directory has been moved, as long as the input files are still where they were.
    """
    import json

    p = Path(results_dir) / "study_resolved.json"
    if not p.is_file():
        raise _err(InputError, "RESULTS_DIR", repr(str(results_dir)), "a results directory written by dzvload run (with study_resolved.json)")
    data = json.loads(p.read_text(encoding="utf-8"))
    study = S.validate_data(data)
    return resolve(study, Path(results_dir), check=check)


# =========================================================================== simulate


@dataclass
class RunOutput:
    """Time histories of every case: ``signals[(mass case id, controller label)][name]`` (N,)."""

    time: np.ndarray
    signals: dict[tuple[str, str], dict[str, np.ndarray]]
    method: str = ""  # engine realisation used (see dzvload.sim.SimResult.method)


def feedforward_outputs(res: Resolved) -> dict[str, np.ndarray]:
    """Each controller's output for the pilot signal (exact ``apply``) [rad or rad/s]."""
    out = {}
    for c in res.controllers:
        if c.element is None:
            out[c.label] = res.pilot.copy()
        else:
            y = np.asarray(c.element.apply(res.time, res.pilot), dtype=float)
            if y.shape != res.pilot.shape or not np.all(np.isfinite(y)):
                raise _err(SimulationError, c.where, f"output of shape {y.shape}", "a finite feed-forward output on the time grid")
            out[c.label] = y
    return out


def engine_input(loop, element, t: np.ndarray, pilot: np.ndarray, shaped: Optional[dict] = None):
    """The loop and reference the engine takes for one case, exact between samples.

    ``element`` None (the reference case): the loop and the pilot samples (straight lines
    between samples, the convention of the manoeuvre). A shaper: the loop and the shaped
    signal as an exact piecewise polynomial (:meth:`dzvload.shapers.Shaper.exact`), whose
    corners fall anywhere between samples. A filter: the loop with the filter ahead of its
    controller (:meth:`dzvload.sim.ClosedLoop.with_prefilter`, stepped exactly with the
    loop) and the pilot samples.

    Parameters
    ----------
    loop : dzvload.sim.ClosedLoop
    element : Shaper, Filter or None
    t, pilot : ndarray, shape (N,)
        Time grid [s] and pilot signal [rad or rad/s].
    shaped : dict, optional
        Memo of shaped signals by ``id(element)`` for one (t, pilot), kept by the caller.

    Returns
    -------
    (ClosedLoop, reference)
    """
    if element is None:
        return loop, pilot
    if hasattr(element, "exact"):
        if shaped is None:
            return loop, element.exact(t, pilot)
        got = shaped.get(id(element))
        if got is None or got[0] is not element:
            got = shaped[id(element)] = (element, element.exact(t, pilot))
        return loop, got[1]
    return loop.with_prefilter(element.num, element.den), pilot


def simulate_cases(res: Resolved) -> RunOutput:
    """The case matrix (mass case x controller) in one batched :func:`dzvload.sim.simulate` call."""
    from dzvload.sim import simulate

    ff = feedforward_outputs(res)
    keys, loops, refs = [], [], []
    shaped: dict = {}
    for mc in res.mass_cases:
        for c in res.controllers:
            keys.append((mc.id, c.label))
            loop, ref = engine_input(mc.loop, c.element, res.time, res.pilot, shaped)
            loops.append(loop)
            refs.append(ref)
    try:
        sim = simulate(loops, res.time, refs, record=res.simulated, method=res.study.simulation.engine)
    except DzvloadError as exc:
        raise _rewrap(exc, "simulation") from None
    signals: dict[tuple[str, str], dict[str, np.ndarray]] = {}
    for b, key in enumerate(keys):
        sig = {name: np.asarray(sim.signals[name][b], dtype=float) for name in res.simulated}
        sig["pilot"] = res.pilot
        sig["feedforward"] = ff[key[1]]
        signals[key] = sig
    return RunOutput(time=np.asarray(sim.time, dtype=float), signals=signals, method=sim.method)


# =========================================================================== metrics


def _units(res: Resolved) -> dict[str, str]:
    u = dict(UNITS)
    u["pilot"] = u["feedforward"] = "rad/s" if res.study.loop.type == "cas" else "rad"
    return u


def compute_metrics(res: Resolved, out: RunOutput) -> list[dict[str, Any]]:
    """Tidy metrics rows (mass_case, controller, signal, metric, value, unit) in a stable order.

    Per case and signal: ``peak``, ``total_absorbed`` (Eq. 27); for plant outputs the
    ``oscillation_index`` and, against the reference, ``peak_reduction`` and
    ``absorbed_reduction`` (Eq. 26); for the loads ``peak_total`` (static 1 g load added)
    and ``peak_total_reduction``; for the delay signals ``delay``; for the actuator
    ``peak_rate`` (elevator_rate), ``time_rate_limited`` and ``time_saturated``. Then the
    averages over mass cases (mass_case ``average``) of the reductions and delays.
    """
    from dzvload import metrics as M

    st = res.study
    t = out.time
    ref = res.reference
    units = _units(res)
    outputs = set(str(o) for o in res.mass_cases[0].plant.outputs)
    loads = set(st.metrics.loads)
    delays = set(st.metrics.delay_signals)
    sigs = list(dict.fromkeys(res.record + [s for s in res.simulated if s not in res.record]))
    act = st.actuator.elevator
    rate_lim = math.radians(act.rate_limit_deg_s)
    pmin, pmax = math.radians(act.min_deg), math.radians(act.max_deg)
    rows: list[dict[str, Any]] = []
    per: dict[tuple[str, str, str, str], float] = {}

    def add(mc, ctrl, sig, metric, value, unit):
        rows.append({"mass_case": mc, "controller": ctrl, "signal": sig, "metric": metric, "value": float(value), "unit": unit})
        per[(mc, ctrl, sig, metric)] = float(value)

    base: dict[tuple[str, str], dict[str, float]] = {}
    for mc in res.mass_cases:
        for c in res.controllers:
            sig = out.signals[(mc.id, c.label)]
            vals: dict[str, float] = {}
            for name in sigs:
                y = sig[name]
                vals[f"{name}:peak"] = float(M.peak(y))
                vals[f"{name}:total_absorbed"] = float(M.total_absorbed(y))
                if name in loads:
                    vals[f"{name}:peak_total"] = float(M.peak(y, mc.static_loads.get(name, 0.0)))
            base[(mc.id, c.label)] = vals

    for mc in res.mass_cases:
        rsig = out.signals[(mc.id, ref)]
        rvals = base[(mc.id, ref)]
        for c in res.controllers:
            sig = out.signals[(mc.id, c.label)]
            vals = base[(mc.id, c.label)]
            for name in sigs:
                unit = units.get(name, "")
                metrics_here: dict[str, tuple[float, str]] = {}
                metrics_here["peak"] = (vals[f"{name}:peak"], unit)
                if name in loads:
                    metrics_here["peak_total"] = (vals[f"{name}:peak_total"], unit)
                metrics_here["total_absorbed"] = (vals[f"{name}:total_absorbed"], unit)
                if name in outputs:
                    metrics_here["oscillation_index"] = (float(M.oscillation_index(sig[name])), "-")
                    if c.label != ref:
                        metrics_here["peak_reduction"] = (float(M.reduction(rvals[f"{name}:peak"], vals[f"{name}:peak"])), "%")
                        if name in loads:
                            metrics_here["peak_total_reduction"] = (
                                float(M.reduction(rvals[f"{name}:peak_total"], vals[f"{name}:peak_total"])), "%")
                        metrics_here["absorbed_reduction"] = (
                            float(M.reduction(rvals[f"{name}:total_absorbed"], vals[f"{name}:total_absorbed"])), "%")
                    if c.label != ref and name in delays:
                        metrics_here["delay"] = (M.response_delay(t, rsig[name], sig[name], st.metrics.max_lag_s), "s")
                if name == "elevator_rate":
                    metrics_here["peak_rate"] = (float(M.peak_abs(sig[name])), unit)
                    metrics_here["time_rate_limited"] = (float(M.time_at_limit(t, sig[name], -rate_lim, rate_lim)), "s")
                if name == "elevator":
                    metrics_here["time_saturated"] = (float(M.time_at_limit(t, sig[name], pmin, pmax)), "s")
                for metric in METRIC_ORDER:
                    if metric in metrics_here:
                        v, u = metrics_here[metric]
                        add(mc.id, c.label, name, metric, v, u)

    for c in res.controllers:
        if c.label == ref:
            continue
        for name in sigs:
            for metric in METRIC_ORDER:
                if metric not in AVERAGED:
                    continue
                vals = [per.get((mc.id, c.label, name, metric)) for mc in res.mass_cases]
                if any(v is None for v in vals):
                    continue
                unit = "s" if metric == "delay" else "%"
                add("average", c.label, name, metric, float(M.average(vals)), unit)
    return rows


def run(res: Resolved, progress: Optional[Callable[[str], None]] = None) -> tuple[RunOutput, list[dict[str, Any]]]:
    """Simulate the case matrix and compute the metrics (*progress* is told each stage)."""
    if progress:
        progress("simulate")
    out = simulate_cases(res)
    if progress:
        progress("metrics")
    rows = compute_metrics(res, out) + extra_metrics(res, out)
    return out, rows


def extra_metrics(res: Resolved, out: RunOutput) -> list[dict[str, Any]]:
    """Fatigue and handling rows (:func:`dzvload.handling.compute_extra_metrics`).

    Damage-equivalent loads by rainflow counting (Wöhler exponent and cycle count from
    ``metrics``), pitch-rate handling metrics and the feed-forward phase delay, then the
    average over mass cases of the DEL reductions.
    """
    from dzvload import metrics as M
    from dzvload.handling import compute_extra_metrics

    st = res.study
    rows = compute_extra_metrics(
        out.time, out.signals, reference=res.reference, pilot=res.pilot,
        elements={c.label: c.element for c in res.controllers},
        loads=st.metrics.loads, wohler_m=st.metrics.wohler_exponent, n_eq=st.metrics.del_cycles,
    )
    mc_ids = [mc.id for mc in res.mass_cases]
    per = {(r["mass_case"], r["controller"], r["signal"], r["metric"]): r["value"] for r in rows}
    keys = dict.fromkeys((r["controller"], r["signal"], r["metric"]) for r in rows if r["metric"] in EXTRA_AVERAGED)
    for ctrl, sig, metric in keys:
        vals = [per.get((mc, ctrl, sig, metric)) for mc in mc_ids]
        if all(v is not None for v in vals):
            rows.append({"mass_case": "average", "controller": ctrl, "signal": sig, "metric": metric,
                         "value": float(M.average(vals)), "unit": "%"})
    return rows
