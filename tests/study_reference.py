"""Shared by the study-accuracy tests: one mass case of a shipped study through the runner,
checked against the fine-step continuous-time reference (dzvload.sim.reference)."""

from __future__ import annotations

import numpy as np

from dzvload import run as runner
from dzvload.sim.reference import reference_simulate

SIGNALS = ["elevator", "q", "eta_z_law", "Fx", "Fy", "Fz", "Mx", "My", "Mz"]


def run_subset(study, mass_cases=("4",), controllers=("none", "DZV")):
    """Resolve *study*, keep the given mass cases and controllers, simulate them (runner path)."""
    res, _ = runner.load_and_resolve(study)
    res.mass_cases[:] = [mc for mc in res.mass_cases if mc.id in mass_cases]
    res.controllers[:] = [c for c in res.controllers if c.label in controllers]
    return res, runner.simulate_cases(res)


def reference_errors(res, out, label, t_end=8.0, signals=SIGNALS):
    """``{signal: max |y - y_ref| / max |y_ref|}`` over ``[0, t_end]`` for the first mass case.

    The reference integration gets the feed-forward element exactly: a shaper's output as
    its piecewise polynomial (restarting at each of its kinks), a filter integrated
    alongside the loop, the pilot itself for the reference case.
    """
    mc = res.mass_cases[0]
    sig = out.signals[(mc.id, label)]
    n = int(round(t_end / (res.time[1] - res.time[0]))) + 1
    t, u = res.time[:n], res.pilot[:n]
    el = next(c.element for c in res.controllers if c.label == label)
    if el is None:
        ref = reference_simulate(mc.loop, t, u, record=list(signals))
    elif hasattr(el, "exact"):
        ref = reference_simulate(mc.loop, t, el.exact(t, u), record=list(signals))
    else:
        ref = reference_simulate(mc.loop, t, u, record=list(signals), prefilter=(el.num, el.den))
    return {name: float(np.max(np.abs(sig[name][:n] - ref[name])) / np.max(np.abs(ref[name]))) for name in signals}
