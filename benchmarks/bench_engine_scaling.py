"""Engine scaling: plant states x batch size x steps, time per case-step and peak memory.

Models: :func:`test_engine_plants.make_large_plant` (rigid body ``u, alpha, q, theta``,
aerodynamic lag states, elastic modes from 5.94 to 100 rad/s, state rotated by a random
orthogonal matrix so that ``A`` is dense), sizes n = 10, 30, 100, 210 plant states;
7 mass-case variants (different ``M_alpha`` and seed) shared by the batch; SAS loop, the
paper's actuator with a 0.05 s lag; a push-pull repeated every 10 s at five amplitudes
(all drive the rate limit, the larger ones the position limit too); dt = 1 ms; four
recorded signals (Fz, My, elevator, elevator rate). Every run starts from fresh loops,
so the set-up (eigen-analysis, discretisation) is included.

Peak memory: ``tracemalloc`` peak of one extra run (numpy's arrays are traced). A
combination is skipped when its estimate exceeds :data:`MAX_SECONDS` or
:data:`MAX_BYTES`.
"""

from __future__ import annotations

import json
import sys
import tracemalloc

import numpy as np
from common import push_pull_train, timed
from test_engine_plants import make_large_plant

from dzvload.sim import Actuator, ClosedLoop, sas, simulate

SIZES = {10: (2, 2), 30: (12, 2), 100: (46, 4), 210: (99, 8)}   # n -> (elastic modes, lag states)
BATCHES = (1, 35, 1000, 10000)
STEPS = (2_000, 20_000, 200_000)
RECORD = ["Fz", "My", "elevator", "elevator_rate"]
DT = 1e-3
MAX_SECONDS = 60.0
MAX_BYTES = 8e9
AMPLITUDES = (0.3, 0.45, 0.6, 0.75, 0.9)  # [rad] pilot command of the SAS


def _plants(n: int) -> list:
    nm, nl = SIZES[n]
    return [make_large_plant(n_modes=nm, n_lag=nl, m_alpha=-4.0 + 1.0 * i, seed=i) for i in range(7)]


def _case(plants, B: int, N: int, tau: float = 0.05):
    loops0 = [ClosedLoop(p, sas(1.0, 0.3), Actuator.paper_elevator(tau)) for p in plants[: min(B, 7)]]
    t = np.arange(N) * DT
    base = {a: push_pull_train(t, a) for a in AMPLITUDES}
    ref = np.stack([base[AMPLITUDES[b % len(AMPLITUDES)]] for b in range(B)])
    return loops0, t, ref


def _batch(loops0, B):
    fresh = [ClosedLoop(lp.plant, lp.controller, lp.actuator) for lp in loops0]
    return [fresh[b % len(fresh)] for b in range(B)]


def _bytes_estimate(B: int, N: int) -> float:
    """Signals + modes + the reference, with a factor 1.5 for the caller's copies."""
    return 1.5 * B * N * (8 * len(RECORD) + 1 + 8)


def _run_one(plants, B, N, method, repeat, cost_per_case_step):
    loops0, t, ref = _case(plants, B, N)
    est_s = B * N * cost_per_case_step
    est_b = _bytes_estimate(B, N)
    if est_s > MAX_SECONDS or est_b > MAX_BYTES:
        return {"skipped": True, "estimate_s": est_s, "estimate_GB": est_b / 1e9,
                "reason": ("time" if est_s > MAX_SECONDS else "") + (" memory" if est_b > MAX_BYTES else "")}
    if est_s < 5.0:  # several timed runs, then one for the memory
        tm, res = timed(lambda: simulate(_batch(loops0, B), t, ref, record=RECORD, method=method), repeat)
        tracemalloc.start()
        simulate(_batch(loops0, B), t, ref, record=RECORD, method=method)
    else:  # one run, timed and traced (few Python allocations: tracemalloc costs it little)
        tracemalloc.start()
        tm, res = timed(lambda: simulate(_batch(loops0, B), t, ref, record=RECORD, method=method), 1)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return dict(tm, realisation=res.method, ns_per_case_step=tm["wall_s"] / (B * N) * 1e9,
                cpu_ns_per_case_step=tm["cpu_s"] / (B * N) * 1e9, peak_MB=peak / 1e6,
                bytes_per_case_step=peak / (B * N), switches=int((np.diff(res.modes, axis=1) != 0).sum()),
                estimate_s=est_s)


def bench_grid(quick: bool) -> dict:
    sizes = (10, 210) if quick else tuple(SIZES)
    batches = (1, 35, 1000) if quick else BATCHES
    steps = (2_000, 20_000) if quick else STEPS
    out = {}
    for n in sizes:
        plants = _plants(n)
        # calibration: cost per case-step of this size (warm kernel, fresh loops)
        loops0, t, ref = _case(plants, 35, 2_000)
        simulate(_batch(loops0, 35), t, ref, record=RECORD, method="modal")
        cal, _ = timed(lambda loops0=loops0, t=t, ref=ref: simulate(_batch(loops0, 35), t, ref, record=RECORD, method="modal"), 3)
        cost = cal["wall_s"] / (35 * 2_000)
        rows = {}
        for B in batches:
            for N in steps:
                rows[f"B={B},N={N}"] = dict(B=B, N=N, **_run_one(plants, B, N, "modal", 3, cost))
        if n <= 30:
            rows["dense B=35,N=20000"] = dict(B=35, N=20_000, **_run_one(plants, 35, 20_000, "dense", 3 if n <= 30 else 1,
                                                                           cost * (40 if n <= 30 else 400)))
        out[f"n={n}"] = {"plant_states": n, "loop_states": n + 1, "calibration_ns_per_case_step": cost * 1e9,
                         "runs": rows}
    return out


def bench_target(quick: bool) -> dict:
    """210 states x 35 cases x 20 s at 1 kHz (7 mass-case variants x 5 references)."""
    plants = _plants(210)
    out = {}
    full_record = None
    for tau in (0.05, 0.0):
        loops0, _, _ = _case(plants, 35, 10, tau)
        t = np.arange(20_001) * DT
        amps = (0.1, 0.2, 0.3, 0.4, 0.5)
        ref = np.stack([amps[j] * np.interp(t, [0, 1.0, 1.5, 3.0, 4.0, 5.5, 6.0, 100], [0, 0, 1, 1, -1, -1, 0, 0])
                        for _ in range(7) for j in range(5)])
        order = [b // 5 for b in range(35)]
        rec8 = ["Fz", "My", "Mx", "Fx", "eta_z_law", "elevator", "elevator_rate", "elevator_cmd"]
        full_record = list(plants[0].outputs) + ["elevator", "elevator_rate", "elevator_cmd"]
        for label, rec in (("8_signals", rec8), ("all_signals", full_record)):
            def run(rec=rec, loops0=loops0, order=order, t=t, ref=ref):
                fresh = [ClosedLoop(lp.plant, lp.controller, lp.actuator) for lp in loops0]
                return simulate([fresh[i] for i in order], t, ref, record=rec)
            run()
            tm, res = timed(run, 3 if quick else 5)
            out[f"tau={tau},{label}"] = dict(tm, realisation=res.method, signals=len(rec),
                                              switches=int((np.diff(res.modes, axis=1) != 0).sum()),
                                              modes_seen=sorted(int(m) for m in np.unique(res.modes)))
        if not quick and tau == 0.05:
            def dense(rec=rec8, loops0=loops0, order=order, t=t, ref=ref):
                fresh = [ClosedLoop(lp.plant, lp.controller, lp.actuator) for lp in loops0]
                return simulate([fresh[i] for i in order], t, ref, record=rec, method="dense")
            tm, dres = timed(dense, 1)
            mres = run(rec8)
            diff = max(float(np.abs(mres.signals[k] - dres.signals[k]).max() / np.abs(dres.signals[k]).max())
                       for k in rec8)
            out["tau=0.05,8_signals,dense"] = dict(tm, realisation=dres.method, max_rel_diff_modal_vs_dense=diff)
    return out


def run(quick: bool) -> dict:
    return {"target_210x35x20s": bench_target(quick), "grid": bench_grid(quick)}


if __name__ == "__main__":
    print(json.dumps(run("--quick" in sys.argv), indent=1, default=float))
