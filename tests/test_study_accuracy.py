"""The shipped rate-limited study against an independent fine-step integration.

``studies/nacre_bwb_pushpull_limits.yaml`` drives the ideal (tau = 0) elevator actuator
into its 30 deg/s rate limit. The whole runner path (surrogate plant, SAS loop, exact
feed-forward, batched engine) is compared with :func:`dzvload.sim.reference.reference_simulate`
(solve_ivp, Radau, the tau -> 0 limit) on mass case 4 for the SAS-only aircraft and the
DZV shaper (the oracle given the shaped signal exactly): every load and the elevator agree to
1e-5 of their peaks (measured 3-5e-7, the oracle's tau -> 0 limit).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from study_reference import SIGNALS, reference_errors, run_subset

from dzvload import run as runner

STUDY = Path(__file__).resolve().parents[1] / "studies" / "nacre_bwb_pushpull_limits.yaml"


@pytest.fixture(scope="module")
def run4():
    return run_subset(STUDY)


@pytest.mark.slow(reason="solve_ivp fine-tolerance reference of whole study cases")
@pytest.mark.parametrize("label", ["none", "DZV"])
def test_rate_limited_study_matches_fine_step_reference(run4, label):
    res, out = run4
    rate = np.abs(out.signals[(res.mass_cases[0].id, label)]["elevator_rate"])
    assert np.mean(rate > 0.999 * np.deg2rad(30.0)) > 0.01  # the rate limit is active
    for name, err in reference_errors(res, out, label).items():
        assert err < 1e-5, (name, err)


def test_engine_choice_in_the_study_gives_the_same_loads():
    """``simulation.engine: modal`` and ``dense`` agree within 1e-6 of each peak on the rate-limited study."""
    res, _ = runner.load_and_resolve(STUDY)
    res.mass_cases[:] = [mc for mc in res.mass_cases if mc.id in ("1", "4")]
    res.controllers[:] = [c for c in res.controllers if c.label in ("none", "DZV")]
    outs = {}
    for engine in ("dense", "modal"):
        res.study = res.study.model_copy(update={"simulation": res.study.simulation.model_copy(update={"engine": engine})})
        outs[engine] = runner.simulate_cases(res)
        assert outs[engine].method == engine
    for key, sig in outs["dense"].signals.items():
        for name in SIGNALS:
            peak = np.max(np.abs(sig[name]))
            err = np.max(np.abs(outs["modal"].signals[key][name] - sig[name])) / peak
            assert err < 1e-6, (key, name, err)
