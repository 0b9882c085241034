"""Stage 3 of a run: the checks that need the model (signals, stability, time step).

Which signals are recorded and which the engine must record for the metrics; the study's
default loads and delay signals narrowed to those the model has; every closed loop stable
with no limit active, its lightly damped modes resolved by the time step, the engine's
``|lambda| dt`` bound; a note (no error) when a shaper's delay is shorter than a few steps,
one when a total-load peak (``metrics.peak: total``) has no 1 g load to add, and one when
the study leaves the actuator to its default (its limits change every load).
Every failure is one line at the YAML path (:mod:`dzvload.errors`).
"""

from __future__ import annotations

import math
from typing import Optional, Sequence

from dzvload import study as S
from dzvload.errors import InputError, SimulationError, located
from dzvload.models.statespace import LIGHT_ZETA  # lightly damped: the time-step check and the report
from dzvload.run.elements import FeedForward, min_delay
from dzvload.run.plants import MassCase


def check_signals(study, outputs: Sequence[str]) -> tuple[list[str], list[str]]:
    from dzvload.sim import ACTUATOR_SIGNALS

    known = list(outputs) + list(ACTUATOR_SIGNALS) + list(S.RUNNER_SIGNALS)
    if study.simulation.record is None:
        record = known
    else:
        record = []
        for i, name in enumerate(study.simulation.record):
            if name not in known:
                raise located(InputError, f"simulation.record[{i}]", repr(name), f"a signal of the model: {', '.join(known)}")
            record.append(name)
    for key in ("loads", "delay_signals"):
        for i, name in enumerate(getattr(study.metrics, key)):
            if name not in outputs:
                raise located(InputError, f"metrics.{key}[{i}]", repr(name), f"a plant output: {', '.join(outputs)}")
    if study.report.mode_driven is not None:
        for i, name in enumerate(study.report.mode_driven):
            if name not in study.metrics.loads:
                raise located(InputError, f"report.mode_driven[{i}]", repr(name), f"one of metrics.loads: {', '.join(study.metrics.loads)}")
    labels = [c.label for c in study.controllers]
    for role in ("shaper", "butterworth", "bessel", "notch"):
        for i, lab in enumerate(getattr(study.report.roles, role) or []):
            if lab not in labels:
                raise located(InputError, f"report.roles.{role}[{i}]", repr(lab), f"a controller label: {', '.join(labels)}")
    need = [s for s in list(study.metrics.loads) + list(study.metrics.delay_signals) if s not in record]
    engine = [s for s in record if s not in S.RUNNER_SIGNALS]
    for s in need + ["eta_z_law", "elevator", "elevator_rate"]:
        if s not in engine and (s in outputs or s in ACTUATOR_SIGNALS):
            engine.append(s)
    return record, engine


def signals_of_the_model(study, outputs: Sequence[str]):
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
                raise located(InputError, "metrics.loads", "default (all six)",
                           f"loads the model has: it has none of {', '.join(S.LOADS)} (outputs: {', '.join(outputs)})")
            update[key] = have
    if not update:
        return study
    return study.model_copy(update={"metrics": m.model_copy(update=update)})


def check_time_step(study, mcs: list[MassCase], ctrls: list[FeedForward],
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
        where = mc.where + (f" at flight point {mc.flight_point}" if mc.flight_point else "")
        try:
            check_loop(mc.loop, dt, where)
        except SimulationError as exc:
            if exc.where == "dt":
                raise located(SimulationError, "simulation.dt_s", repr(dt), exc.allowed, dt) from None
            raise located(
                SimulationError, where, f"closed loop ({study.loop.type}) unstable, largest real part {exc.value:.4g} 1/s",
                "a stable closed loop with the actuator unlimited (check the loop gains and their signs)", exc.value,
            ) from None
        mc.modes = mc.loop.modes()
        light = [w for w, z in mc.modes if z < LIGHT_ZETA]
        spp = study.simulation.samples_per_period
        if light and dt > 2 * math.pi / (max(light) * spp):
            raise located(
                SimulationError, "simulation.dt_s", repr(dt),
                f"a time step <= {2 * math.pi / (max(light) * spp):.4g} s: {spp:g} samples per period of the fastest "
                f"lightly damped mode ({max(light):.4g} rad/s, {where})", dt,
            )
    if warns is not None:
        warns.extend(coarse_delay_notes(study, ctrls))


def coarse_delay_notes(study, ctrls: list[FeedForward]) -> list[str]:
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


def static_load_notes(study, mcs: list[MassCase]) -> list[str]:
    """One note per mass case whose 1 g loads lack a load that ``peak: total`` adds them to.

    A missing 1 g load counts as 0 (the peak of that load is then its incremental peak); the
    note names the mass case and the loads, so the tables are not read as total loads.
    """
    if study.metrics.peak != "total":
        return []
    loads = list(study.metrics.loads or ())
    notes = []
    for mc in mcs:
        missing = [name for name in loads if name not in mc.static_loads]
        if missing:
            notes.append(f"{mc.where}.static_loads: no 1 g value of {', '.join(missing)}; metrics.peak: total "
                         f"adds 0 to {'its' if len(missing) == 1 else 'their'} peaks (give the 1 g loads, or peak: incremental)")
    return notes


def model_check_notes(mcs: list[MassCase]) -> list[str]:
    """One note per plant whose file says it failed ``dzvload model build``'s check of its
    state space against its own GAFs (the plant's meta ``build_check``, when the build
    checked it)."""
    notes = []
    for mc in mcs:
        chk = (getattr(mc.plant, "meta", None) or {}).get("build_check")
        if chk and not chk.get("passed", True):
            at = f" at flight point {mc.flight_point}" if mc.flight_point else ""
            notes.append(f"{mc.where}{at}: its model file failed the build's check against its GAFs: "
                         + "; ".join(chk.get("problems") or ["no reason recorded"]))
    return notes


def default_actuator_notes(study) -> list[str]:
    """A note when the study gives no ``actuator`` section (or no ``actuator.elevator``)."""
    given = "actuator" in study.model_fields_set and "elevator" in study.actuator.model_fields_set
    if given:
        return []
    a = study.actuator.elevator
    return [f"actuator: not given - the default elevator actuator is used (tau_s {a.tau_s:g}, rate_limit_deg_s "
            f"{a.rate_limit_deg_s:g}, min_deg {a.min_deg:g}, max_deg {a.max_deg:g}: the paper's, section 5)"]
