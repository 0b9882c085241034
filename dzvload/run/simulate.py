"""Stage 5 of a run: the case matrix through the engine in one batched call (:class:`RunOutput`).

Each case's engine input is exact between samples (:func:`engine_input`): the reference case
takes the pilot samples, a shaper its output as a piecewise polynomial
(:meth:`dzvload.shapers.Shaper.exact`), a filter the loop with the filter ahead of its
controller (:meth:`dzvload.sim.ClosedLoop.with_prefilter`). The recorded ``feedforward``
signal is each element's ``apply`` (exact at the samples).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from dzvload.errors import DzvloadError, SimulationError, located, relocated
from dzvload.run.resolve import Resolved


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
                raise located(SimulationError, c.where, f"output of shape {y.shape}", "a finite feed-forward output on the time grid")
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


def case_inputs(res: Resolved, shaped: Optional[dict] = None) -> tuple[list[tuple[str, str]], list, list]:
    """The case matrix (mass case x controller) as the engine takes it.

    Returns
    -------
    (keys, loops, refs)
        ``keys[b] = (mass case id, controller label)``; ``loops[b]``, ``refs[b]`` from
        :func:`engine_input` (a shaper's exact output computed once for all mass cases,
        and for every call given the same memo *shaped*).
    """
    keys, loops, refs = [], [], []
    shaped = {} if shaped is None else shaped
    for mc in res.mass_cases:
        for c in res.controllers:
            keys.append((mc.id, c.label))
            loop, ref = engine_input(mc.loop, c.element, res.time, res.pilot, shaped)
            loops.append(loop)
            refs.append(ref)
    return keys, loops, refs


def simulate_cases(res: Resolved, shaped: Optional[dict] = None) -> RunOutput:
    """The case matrix (mass case x controller) in one batched :func:`dzvload.sim.simulate` call
    (*shaped*: a memo of the shapers' exact outputs, shared by the flight points of a study)."""
    from dzvload.sim import simulate

    ff = feedforward_outputs(res)
    keys, loops, refs = case_inputs(res, shaped)
    try:
        sim = simulate(loops, res.time, refs, record=res.simulated, method=res.study.simulation.engine)
    except DzvloadError as exc:
        raise relocated(exc, "simulation") from None
    signals: dict[tuple[str, str], dict[str, np.ndarray]] = {}
    for b, key in enumerate(keys):
        sig = {name: np.asarray(sim.signals[name][b], dtype=float) for name in res.simulated}
        sig["pilot"] = res.pilot
        sig["feedforward"] = ff[key[1]]
        signals[key] = sig
    return RunOutput(time=np.asarray(sim.time, dtype=float), signals=signals, method=sim.method)
