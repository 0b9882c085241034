"""Stage 4 of a run: a study resolved into everything the engine needs (:class:`Resolved`).

:func:`resolve` runs the stages in order (mass cases, elements, checks) and adds the time
grid and the pilot signal; :func:`load_and_resolve` reads the study file first;
:func:`resolve_results` re-resolves a results directory from its ``study_resolved.json``
(for the figures, no simulation); :func:`resolve_point` is the incremental resolve the sweep
and tuning layers use: a study that differs from an already resolved one only in its
controllers, manoeuvre, actuator or time grid reuses the resolved plants.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

import numpy as np

from dzvload import study as S
from dzvload.errors import InputError, ModelError, located
from dzvload.run.checks import (
    check_signals,
    check_time_step,
    default_actuator_notes,
    model_check_notes,
    signals_of_the_model,
    static_load_notes,
)
from dzvload.run.elements import FeedForward, build_controllers
from dzvload.run.plants import MassCase, build_actuator, input_record, mass_cases


@dataclass(frozen=True)
class FlightPointInfo:
    """A flight point of a study over flight points: its name and where it flies (from its
    plants' meta, as ``dzvload model build --flight-point`` writes it; None where unknown)."""

    name: str
    mach: Optional[float] = None
    altitude_m: Optional[float] = None
    dynamic_pressure_pa: Optional[float] = None
    speed_m_s: Optional[float] = None

    @classmethod
    def from_meta(cls, name: str, meta: dict) -> "FlightPointInfo":
        """The point where a plant's meta says it flies (``mach``, ``altitude_m``,
        ``dynamic_pressure_pa``, ``speed_m_s``, as dzvload model build writes them)."""

        def num(key):
            v = meta.get(key)
            return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else None

        return cls(name=name, mach=num("mach"), altitude_m=num("altitude_m"),
                   dynamic_pressure_pa=num("dynamic_pressure_pa"), speed_m_s=num("speed_m_s"))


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
    mass_cases : list of MassCase
    controllers : list of FeedForward
    record : list of str
        Signals written to timeseries.npz.
    simulated : list of str
        Signals the engine records (record plus what the metrics need).
    inputs : list of dict
        Input files read: ``{"role", "path", "sha256"}``.
    warnings : list of str
        One-line warnings (e.g. a filter whose DC gain is not 1).
    flight_point : FlightPointInfo or None
        The flight point of the mass cases (a study over ``flight_points``), else None.
    envelope : list of Resolved
        A study over flight points: every point resolved (mass cases at that point, the
        rest shared), the reference point (this one) first; empty otherwise.
    """

    study: Any
    base_dir: Path
    time: np.ndarray
    pilot: np.ndarray
    mass_cases: list[MassCase]
    controllers: list[FeedForward]
    record: list[str]
    simulated: list[str]
    inputs: list[dict[str, str]]
    warnings: list[str] = field(default_factory=list)
    flight_point: Optional[FlightPointInfo] = None
    envelope: list["Resolved"] = field(default_factory=list)

    @property
    def reference(self) -> str:
        """Label of the reference controller (type none)."""
        return next(c.label for c in self.controllers if c.element is None)

    def flattened(self) -> "Resolved":
        """The sweep and tuning layers' view of a study over flight points: every (mass case,
        point) one mass case with id ``<id>@<point>`` (so a worst case over mass cases is the
        worst over the envelope); the study itself when it has one flight point."""
        if not self.envelope:
            return self
        mcs = [dataclasses.replace(mc, id=f"{mc.id}@{p.flight_point.name}") for p in self.envelope for mc in p.mass_cases]
        return dataclasses.replace(self, mass_cases=mcs, envelope=[], flight_point=None)

    @property
    def n_cases(self) -> int:
        """Size of the case matrix (mass cases x controllers, at every flight point)."""
        return sum(len(p.mass_cases) for p in self.envelope or [self]) * len(self.controllers)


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
    inputs.append(input_record("maneuver.file", path, m.file))
    values = values * m.scale * (math.pi / 180.0 if m.unit == "deg" else 1.0)
    pilot = mv.from_samples(t, times, values, m.t_start_s)
    if abs(pilot[0]) > 1e-12 * max(float(np.max(np.abs(pilot))), 1e-300):
        shown = f"{pilot[0] / (math.pi / 180.0 if m.unit == 'deg' else 1.0) / m.scale:.6g} {m.unit} at t = 0"
        raise located(InputError, "maneuver.file", shown,
                   "a pilot signal that starts at 0 (an increment on the trim: subtract the trim value)")
    return pilot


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
    names = flight_point_names(study)
    at = {p: mass_cases(study, base_dir, inputs, warns, point=p) for p in names or [None]}
    everyone = [mc for mcs in at.values() for mc in mcs]
    first = everyone[0]
    outputs = [str(o) for o in first.plant.outputs]
    for mc in everyone[1:]:
        other = [str(o) for o in mc.plant.outputs]
        missing = [o for o in outputs if o not in other]
        if missing:
            where = mc.where + (f" at flight point {mc.flight_point}" if mc.flight_point else "")
            raise located(ModelError, where, f"no output {missing[0]!r}", f"the same outputs in every mass case ({first.where} has {', '.join(outputs)})")
    study = signals_of_the_model(study, outputs)
    record, engine = check_signals(study, outputs)
    warns.extend(dict.fromkeys(static_load_notes(study, everyone)))   # once per mass case, whatever its points
    warns.extend(model_check_notes(everyone))
    warns.extend(default_actuator_notes(study))
    ctrls = build_controllers(study, warns)
    t = time_grid(study.simulation)
    pilot = pilot_signal(study, t, base_dir, inputs)
    if check:
        for mcs in at.values():
            check_time_step(study, mcs, ctrls, warns)
    else:
        for mc in everyone:
            mc.modes = mc.loop.modes()
    points = [Resolved(study=study, base_dir=base_dir, time=t, pilot=pilot, mass_cases=mcs, controllers=ctrls,
                       record=record, simulated=engine, inputs=inputs, warnings=warns,
                       flight_point=None if p is None else FlightPointInfo.from_meta(p, mcs[0].plant.meta or {}))
              for p, mcs in at.items()]
    if names:
        points[0].envelope = points
    return points[0]


def flight_point_names(study) -> list[str]:
    """The names of the study's ``flight_points`` in order (``all``: the built-in bwb_fem's);
    empty for a study at one flight point."""
    from dzvload.run.plants import chain_point_names

    fp = study.flight_points
    if fp is None:
        return []
    if not isinstance(study.aircraft, S.BuiltinAircraft):
        return list(fp)
    known = chain_point_names()
    if fp == "all":
        return known
    for i, name in enumerate(fp):
        if name not in known:
            raise located(InputError, f"flight_points[{i}]", repr(name), f"a flight point of the built-in bwb_fem: {', '.join(known)}")
    return list(fp)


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
        raise located(InputError, "RESULTS_DIR", repr(str(results_dir)), "a results directory written by dzvload run (with study_resolved.json)")
    data = json.loads(p.read_text(encoding="utf-8"))
    study = S.validate_data(data)
    return resolve(study, Path(results_dir), check=check)


#: Study sections in which a study may differ from a resolved one and still reuse its plants.
INCREMENTAL = ("controllers", "maneuver", "actuator", "simulation")


def resolve_point(nominal: Resolved, study, base_dir: Path | str, sections) -> Resolved:
    """*study* resolved again where it differs from the resolved *nominal*: the incremental resolve.

    Building the aircraft is by far the most expensive part of :func:`resolve`. A study
    that differs from *nominal* only in the sections :data:`INCREMENTAL` reuses its mass
    cases (plants, gains, loads) and rebuilds what depends on the changed sections: the
    feed-forward elements, the time grid and pilot signal, the loops with a new actuator,
    and the checks of the time step. Any other difference resolves the study in full.

    Parameters
    ----------
    nominal : Resolved
        An already resolved study.
    study : Study
        The changed study (validated).
    base_dir : Path
        Directory of the study file.
    sections : iterable of str
        Top-level study sections in which *study* differs from ``nominal.study``.
    """
    from dzvload.sim import ClosedLoop

    sections = set(sections)
    base_dir = Path(base_dir)
    if not sections <= set(INCREMENTAL):
        full = resolve(study, base_dir)
        return full.flattened() if not nominal.envelope else full
    res = dataclasses.replace(nominal, study=study)
    if "controllers" in sections:
        res.controllers = build_controllers(study)
    if sections & {"maneuver", "simulation"}:
        res.time = time_grid(study.simulation)
        res.pilot = pilot_signal(study, res.time, base_dir, [])
    if "actuator" in sections:
        act = build_actuator(study)
        res.mass_cases = [
            dataclasses.replace(mc, loop=ClosedLoop(mc.plant, mc.loop.controller, act, input=mc.loop.input, label=mc.loop.label))
            for mc in res.mass_cases
        ]
    if sections & {"actuator", "simulation"}:
        res.mass_cases = [dataclasses.replace(mc) for mc in res.mass_cases]  # modes are re-assigned by the check
        check_time_step(study, res.mass_cases, res.controllers)
    return res
