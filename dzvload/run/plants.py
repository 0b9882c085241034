"""Stage 1 of a run: the mass cases, one :class:`MassCase` type whatever the plant source.

Every source gives the same thing: the built-in surrogate (built from its YAML,
:mod:`dzvload.models.surrogate`), the built-in chain aircraft ``bwb_fem`` (its shipped
plants, :mod:`dzvload.aero`), and a user's model files (``.npz``/``.mat``,
:mod:`dzvload.models.io`): the plant with dzvload's standard signal names and the eta_z law
(Eq. 17) where it can be formed, the SAS/CAS gains (the study's, else the source's), the
static 1 g loads, and the closed loop with the study's actuator. Every input file read is
recorded with its SHA-256.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Optional, Sequence

from dzvload import study as S
from dzvload.digests import sha256_file
from dzvload.errors import DzvloadError, InputError, ModelError, located, relocated


@dataclass
class MassCase:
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
        Static 1 g wing-root loads [N, N m] the model or the study gives (a load neither
        gives is absent).
    loop : dzvload.sim.ClosedLoop
        Plant + SAS/CAS + actuator.
    modes : list of (omega, zeta)
        Oscillatory closed-loop modes (actuator unlimited), omega [rad/s].
    gains : dict
        The SAS gains ``k_alpha`` [rad/rad], ``k_q`` [s] or the CAS gains ``kp``, ``ki``,
        ``k_alpha`` in the loop.
    flight_point : str or None
        The flight point of the plant in a study over flight points (``flight_points``).
    """

    id: str
    name: str
    where: str
    fuel_fraction: Optional[float]
    plant: Any
    static_loads: dict[str, float]
    loop: Any
    modes: list[tuple[float, float]] = field(default_factory=list)
    gains: dict[str, float] = field(default_factory=dict)
    flight_point: Optional[str] = None


def input_record(role: str, path: Path, shown: str) -> dict[str, str]:
    """An input file's record in the manifest: its YAML role, its path as written, its SHA-256."""
    return {"role": role, "path": shown, "sha256": sha256_file(path)}


#: Built surrogate mass cases by (configuration digest or None for the shipped one, id).
#: The build is deterministic and its results immutable, so a process builds each once.
_SURROGATE_CACHE: dict[tuple[Optional[str], str], Any] = {}


def builtin_cases(study, known: Sequence[str], what: str) -> list[tuple[Optional[S.MassCaseSpec], str, str]]:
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
            raise located(InputError, w, repr(ref), f"a mass case of {what}: {', '.join(known)}")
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
            raise located(InputError, "aircraft.config", repr(ac.config), "an existing surrogate configuration file (relative to the study file)")
        inputs.append(input_record("aircraft.config", config, ac.config))
        key = inputs[-1]["sha256"]
    else:
        key = None
        default = _default_surrogate_config()
        if default is not None:
            inputs.append(input_record("aircraft.config (default)", default, "dzvload/data/aircraft/" + default.name))
    where_cfg = "aircraft.config" if config is not None else "aircraft"
    try:
        cfg = load_aircraft_config(config)
    except DzvloadError as exc:
        raise relocated(exc, where_cfg) from None
    known = {str(m.id): m.id for m in cfg.mass_cases}
    wanted = builtin_cases(study, list(known), "the surrogate")
    todo = [known[r] for _, r, _ in wanted if (key, r) not in _SURROGATE_CACHE]
    if todo:
        try:
            built = build_mass_cases(cfg, ids=list(dict.fromkeys(todo)))
        except DzvloadError as exc:
            raise relocated(exc, where_cfg) from None
        for c in built:
            _SURROGATE_CACHE[(key, str(c.id))] = c
    return [(m, _SURROGATE_CACHE[(key, r)], w) for m, r, w in wanted]


#: Shipped chain plants by (mass case id, flight point or None) (read once per process; immutable).
_CHAIN_CACHE: dict[tuple[str, Optional[str]], dict] = {}


CHAIN_CASES = ("1", "2", "3", "4", "5", "6", "7")


def chain_point_names() -> list[str]:
    """The flight points of the built-in bwb_fem, in its description's order (its shipped
    plants at each are ``dzvload/data/aircraft/bwb_fem/envelope/bwb_mc<N>_<point>.npz``)."""
    from dzvload.aero.config import default_config_path, load

    return [f.name for f in load(default_config_path()).flight_points]


def _chain(study, inputs: list, point: Optional[str] = None) -> list[tuple[Optional[S.MassCaseSpec], dict, str]]:
    """``(spec or None, defaults, yaml path)`` of every mass case the study asks for, from the
    shipped plants of the aeroelastic chain (``builtin: bwb_fem``), at flight *point* (None:
    the description's own flight). *defaults* holds the plant, its SAS gains, 1 g loads, fuel
    fraction and name (from the file's meta); each file read is recorded in *inputs*."""
    from importlib.resources import files

    from dzvload.models.io import read_npz

    out = []
    for m, ref, where in builtin_cases(study, CHAIN_CASES, "the built-in bwb_fem"):
        shown, role = f"bwb_fem/bwb_mc{ref}.npz", f"aircraft (bwb_fem mass case {ref})"
        if point is not None:
            shown, role = f"bwb_fem/envelope/bwb_mc{ref}_{point}.npz", f"aircraft (bwb_fem mass case {ref} at {point})"
        path = Path(str(files("dzvload") / "data" / "aircraft")) / shown
        inputs.append(input_record(role, path, f"dzvload/data/aircraft/{shown}"))
        if (ref, point) not in _CHAIN_CACHE:
            plant = read_npz(path)
            meta = plant.meta
            _CHAIN_CACHE[(ref, point)] = {
                "id": ref, "name": f"mass case {ref}", "fuel_fraction": meta.get("fuel_fraction"), "plant": plant,
                "sas_gains": {k: meta["sas_gains"][k] for k in ("k_alpha", "k_q")}, "static_loads": meta["static_loads"],
            }
        out.append((m, _CHAIN_CACHE[(ref, point)], where))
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
        raise located(InputError, fwhere, repr(rel), "an existing .npz or .mat model file (relative to the study file)")
    fmt = ac.format if ac.format != "auto" else path.suffix.lower().lstrip(".")
    if fmt not in ("npz", "mat"):
        raise located(InputError, fwhere, repr(rel), "a .npz or .mat file (or set aircraft.format)")
    if fmt != path.suffix.lower().lstrip("."):
        raise located(InputError, "aircraft.format", repr(fmt), f"the format of the file's extension ({rel})")
    if not any(r["path"] == rel for r in inputs):
        inputs.append(input_record(fwhere, path, rel))
    return path, fmt


def _read_model(path: Path, rel: str, fwhere: str, prefix: Optional[str], pwhere: str):
    """A plant of a model file, errors located at the YAML path (*pwhere* for a prefix)."""
    from dzvload.models import io as mio

    try:
        return mio.read_plant(path, prefix=prefix)
    except DzvloadError as exc:
        exc.where = str(exc.where or "").replace(str(path), rel)
        at = pwhere if prefix is not None and "prefix" in str(exc.allowed) else fwhere
        raise relocated(exc, at, ModelError) from None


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
            raise located(ModelError, "aircraft.signals", "missing",
                       f"a signal map: {rel} has no input named 'elevator' (inputs: {', '.join(names_in)})")
        if not any(o in STANDARD_OUTPUTS for o in names_out):
            raise located(ModelError, "aircraft.signals", "missing",
                       f"a signal map: no output of {rel} has a standard name ({', '.join(names_out)}); "
                       f"standard: {', '.join(STANDARD_OUTPUTS)}")
        return raw
    elevator = _file_signal(sig.elevator, names_in)
    if elevator is None:
        raise located(ModelError, "aircraft.signals.elevator", repr(sig.elevator), f"an input of {rel}: {', '.join(names_in)}")
    mapping = {elevator: "elevator"}
    extra: list[tuple[str, str]] = []          # (file output, another standard name it feeds)
    for std, name in sig.outputs.items():
        got = _file_signal(name, names_out)
        if got is None:
            raise located(ModelError, f"aircraft.signals.outputs.{std}", repr(name), f"an output of {rel}: {', '.join(names_out)}")
        if got in mapping:
            extra.append((got, std))           # one file signal, several standard names (a symmetric model's tips)
        else:
            mapping[got] = std
    clash = [n for n in names_out if n not in mapping and n in set(mapping.values()) | {s for _, s in extra}]
    if clash:
        raise located(ModelError, "aircraft.signals.outputs", repr(clash[0]),
                   f"a map that does not give a standard name already used by another output of {rel}")
    if extra:
        rows = list(range(len(names_out))) + [names_out.index(f) for f, _ in extra]
        raw = replace(raw, C=raw.C[rows], D=raw.D[rows], outputs=tuple(names_out) + tuple(f"{f} ({s})" for f, s in extra))
        mapping.update({f"{f} ({s})": s for f, s in extra})
    try:
        return raw.rename(mapping, where="aircraft.signals")
    except DzvloadError as exc:
        raise relocated(exc, "aircraft.signals", ModelError) from None


def _meta_defaults(plant) -> Optional[dict]:
    """What a model file's meta gives a mass case: SAS/CAS gains, 1 g loads, fuel fraction, name."""
    meta = getattr(plant, "meta", None) or {}
    got = {k: meta[k] for k in ("sas_gains", "cas_gains", "static_loads", "fuel_fraction") if k in meta}
    return got or None


def _file_cases(study, base_dir: Path, inputs: list, point: Optional[str] = None) -> list[tuple]:
    """``(spec or None, defaults, yaml path, id, plant)`` of every mass case from model files
    (at flight *point*: its name put into the paths' ``{flight_point}``).

    Without ``mass_cases`` the cases are the plants of ``aircraft.file``: its one plant
    (id ``1``) or one per variable prefix (id = the prefix).
    """
    ac = study.aircraft

    def at(rel):
        return rel if point is None else rel.replace(S.FLIGHT_POINT_FIELD, point)

    out = []
    if study.mass_cases is None:
        rel = at(ac.file)
        path, _ = _file_path(study, rel, "aircraft.file", base_dir, inputs)
        from dzvload.models import io as mio

        try:
            prefixes = mio.plant_prefixes(path)
        except DzvloadError as exc:
            exc.where = str(exc.where or "").replace(str(path), rel)
            raise relocated(exc, "aircraft.file", ModelError) from None
        for pre in prefixes or [None]:
            raw = _read_model(path, rel, "aircraft.file", pre, "aircraft.file")
            plant = _standard_names(study, raw, rel)
            out.append((None, _meta_defaults(raw), "aircraft.file", pre or "1", plant))
        return out
    for i, m in enumerate(study.mass_cases):
        where = f"mass_cases[{i}].plant"
        own = m.plant is not None and m.plant.file is not None
        rel, fwhere = (at(m.plant.file), f"{where}.file") if own else (at(ac.file), "aircraft.file")
        path, _ = _file_path(study, rel, fwhere, base_dir, inputs)
        prefix = m.plant.prefix if m.plant is not None else None
        if prefix is None and not own:
            from dzvload.models import io as mio

            found = mio.plant_prefixes(path)
            if found:
                raise located(InputError, f"{where}.prefix", "missing", f"the mass case's prefix in {rel}: {', '.join(found)}")
        raw = _read_model(path, rel, fwhere, prefix, f"{where}.prefix")
        out.append((m, _meta_defaults(raw), f"mass_cases[{i}]", str(m.id), _standard_names(study, raw, rel)))
    return out


def _controller(study, spec: Optional[S.MassCaseSpec], default, i_where: str):
    """The SAS/CAS of a mass case and its gains (``{"k_alpha", "k_q"}`` or ``{"kp", "ki", "k_alpha"}``)."""
    from dzvload.sim import cas, sas

    if study.loop.type == "sas":
        g = spec.sas.model_dump() if spec is not None and spec.sas is not None else _gains(_attr(default, "sas_gains", "sas"), ("k_alpha", "k_q"))
        if not g or "k_alpha" not in g:
            raise located(InputError, f"{i_where}.sas", "missing", "SAS gains {k_alpha, k_q} (the model gives none)")
        gains = {"k_alpha": float(g["k_alpha"]), "k_q": float(g.get("k_q", 0.0))}
        return sas(gains["k_alpha"], gains["k_q"]), gains
    if spec is not None and spec.cas is not None:
        g = spec.cas.model_dump()
    else:
        g = _gains(_attr(default, "cas_gains", "cas"), ("kp", "ki", "k_alpha"))
    if not g or "kp" not in g or "ki" not in g:
        raise located(InputError, f"{i_where}.cas", "missing", "CAS gains {kp, ki, k_alpha} (the model gives none)")
    gains = {"kp": float(g["kp"]), "ki": float(g["ki"]), "k_alpha": float(g.get("k_alpha", 0.0))}
    return cas(gains["kp"], gains["ki"], gains["k_alpha"]), gains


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
        raise relocated(exc, "actuator.elevator") from None


def _static_loads(spec: Optional[S.MassCaseSpec], default) -> dict[str, float]:
    """The 1 g loads the model or the study gives (the study's win), in the order of ``S.LOADS``.

    A load neither gives is absent, not 0: :func:`dzvload.run.checks.static_load_notes`
    tells a total-load study so.
    """
    got: dict[str, float] = {}
    d = _attr(default, "static_loads") if default is not None else None
    if d is not None:
        if isinstance(d, dict):
            got.update({k: float(v) for k, v in d.items() if k in S.LOADS})
        else:
            got.update({k: float(getattr(d, k)) for k in S.LOADS if hasattr(d, k)})
    if spec is not None and spec.static_loads is not None:
        got.update(spec.static_loads)
    return {k: got[k] for k in S.LOADS if k in got}


def mass_cases(study, base_dir: Path, inputs: list, warns: Optional[list[str]] = None,
               point: Optional[str] = None) -> list[MassCase]:
    """Every mass case the study asks for, ready to simulate (at flight *point* of the study's
    ``flight_points``; None: the plants as given)."""
    from dzvload.sim import ClosedLoop

    actuator = build_actuator(study)
    files = not isinstance(study.aircraft, S.BuiltinAircraft)
    resolved = []
    if not files:
        chain = study.aircraft.builtin == "bwb_fem"
        for m, c, where in (_chain(study, inputs, point) if chain else _surrogate(study, base_dir, inputs)):
            mc_id = str(m.id) if m is not None else str(_attr(c, "id"))
            resolved.append((m, c, where, mc_id, _attr(c, "plant")))
    else:
        resolved = _file_cases(study, base_dir, inputs, point)

    out = []
    no_law = []
    for m, default, where, mc_id, plant in resolved:
        name = (m.name if m is not None and m.name else None) or str(_attr(default, "name", default=f"mass case {mc_id}"))
        fuel = m.fuel_fraction if m is not None and m.fuel_fraction is not None else _attr(default, "fuel_fraction")
        try:
            plant = plant.with_eta_z_law()
        except DzvloadError as exc:
            if not files:
                raise relocated(exc, where) from None
            no_law.append(str(exc.value))
        try:
            ctrl, gains = _controller(study, m, default, where)
        except InputError:
            if m is not None or not files:
                raise
            raise located(InputError, "mass_cases", "missing",
                       f"mass cases with {study.loop.type.upper()} gains: plant {mc_id!r} of aircraft.file has none in its meta") from None
        try:
            loop = ClosedLoop(plant, ctrl, actuator, label=f"mass case {mc_id}" + (f" at {point}" if point else ""))
        except DzvloadError as exc:
            raise relocated(exc, "aircraft.signals" if files else where) from None
        out.append(MassCase(
            id=mc_id, name=name, where=where, fuel_fraction=None if fuel is None else float(fuel),
            plant=plant, static_loads=_static_loads(m, default), loop=loop, gains=gains, flight_point=point,
        ))
    if no_law and warns is not None:
        warns.append(f"aircraft: no eta_z_law output and no {no_law[0]} to form it (Eq. 17): "
                     "the eta_z-law figures are left out")
    return out
