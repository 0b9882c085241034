"""A study run as a chain of stages, each a module of pure functions with typed inputs and outputs.

    plants    -> MassCase       every plant source, one type (plant, gains, 1 g loads, loop),
                                at a flight point of the study's flight_points
    elements  -> FeedForward    shapers and filters designed and checked
    checks                      signals, stability, time step (one-line errors at YAML paths)
    resolve   -> Resolved       the stages in order, the time grid, the pilot signal
    simulate  -> RunOutput      the case matrix through the engine in one call
    metrics   -> rows           the tidy metrics of metrics.csv

:func:`run` is the chain after the resolve: simulate, then measure. A user may call any
stage alone; the sweep and tuning layers call :func:`resolve_point` and
:func:`case_inputs` instead of resolving whole studies.
"""

from __future__ import annotations

from typing import Any, Callable, Optional

from dzvload.blas import single_thread
from dzvload.run.elements import FeedForward, build_controllers, checked_element, min_delay, notch_frequency
from dzvload.run.metrics import UNITS, compute_metrics, extra_metrics
from dzvload.run.plants import MassCase, build_actuator
from dzvload.run.resolve import (
    FlightPointInfo,
    Resolved,
    load_and_resolve,
    pilot_signal,
    resolve,
    resolve_point,
    resolve_results,
    time_grid,
)
from dzvload.run.simulate import RunOutput, case_inputs, engine_input, feedforward_outputs, simulate_cases

__all__ = [
    "FeedForward", "FlightPointInfo", "MassCase", "Resolved", "RunOutput", "UNITS", "build_actuator", "build_controllers", "case_inputs",
    "checked_element", "compute_metrics", "engine_input", "extra_metrics", "feedforward_outputs", "load_and_resolve",
    "min_delay", "notch_frequency", "pilot_signal", "resolve", "resolve_point", "resolve_results", "run",
    "simulate_cases", "time_grid",
]


def run(res: Resolved, progress: Optional[Callable[[str], None]] = None) -> tuple[RunOutput, list[dict[str, Any]]]:
    """Simulate the case matrix and compute the metrics (*progress* is told each stage).

    A study over flight points: one batched simulation per point, then its metrics (averages
    over its mass cases) with a ``flight_point`` key, points in order; the time histories
    returned are the reference point's (only one point's are held at a time). The metrics are
    computed on one BLAS thread: their last digits do not depend on the machine's cores.
    """
    out: Optional[RunOutput] = None
    rows: list[dict[str, Any]] = []
    shaped: dict = {}
    for p in res.envelope or [res]:
        if progress:
            progress("simulate")
        o = simulate_cases(p, shaped)
        if progress:
            progress("metrics")
        with single_thread():   # BLAS's vector sums do not depend on the machine's threads (and do not wait on them)
            got = compute_metrics(p, o) + extra_metrics(p, o)
        rows += [{"flight_point": p.flight_point.name, **r} for r in got] if res.envelope else got
        out = o if out is None else out
    return out, rows
