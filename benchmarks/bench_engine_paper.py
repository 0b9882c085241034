"""Paper study benchmarks: ``dzvload run`` as a process, the engine alone, and the same
closed loops written the way a python-control / scipy user writes them.

Cases: ``studies/nacre_bwb_pushpull.yaml`` (7 mass cases x 7 feed-forward controllers,
SAS loop, ideal actuator, +-2 deg push-pull, 20 s at dt = 5 ms; no actuator limit
becomes active in it).

* linear comparison (the study as configured): every loop is linear, so
  ``control.forced_response`` and ``scipy.signal.lsim`` on
  :meth:`ClosedLoop.linear_matrices` apply, per case; reference: ``solve_ivp`` (DOP853,
  rtol 1e-12) on the same linear ODE.
* nonlinear comparison: the ideal actuator (tau = 0) cannot be written as an ODE for
  ``control.nlsys``, so this comparison gives both sides the same lagged servo,
  tau = 0.05 s, and a +-8 deg push-pull (4x the study's) so that the rate and position
  limits are active; python-control: ``control.nlsys`` with the limits in its update
  function and ``control.input_output_response`` (default solver settings, and tight
  ones); reference: :func:`dzvload.sim.reference.reference_simulate` (DOP853, rtol 1e-10).
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
from pathlib import Path

import numpy as np
from common import CHAIN_STUDY, STUDY, rel_errors, subprocess_time, timed, worst

from dzvload import run as runner
from dzvload.sim import Actuator, ClosedLoop, simulate
from dzvload.sim.reference import reference_simulate

SERVO_TAU = 0.05     # [s] the nonlinear comparison's actuator lag (module docstring)
AMPLITUDE = 4.0      # pilot signal scale of the nonlinear comparison


def _study():
    res, _ = runner.load_and_resolve(STUDY)
    ff = runner.feedforward_outputs(res)
    loops, refs, keys = [], [], []
    for mc in res.mass_cases:
        for c in res.controllers:
            loops.append(mc.loop)
            refs.append(ff[c.label])
            keys.append((mc.id, c.label))
    return res, loops, np.vstack(refs), keys


def _subset(n_cases: int, total: int) -> list[int]:
    """``n_cases`` case indices spread over the case matrix (one per mass case first)."""
    step = max(1, total // n_cases)
    idx = [(i * step + (i % 7)) % total for i in range(n_cases)]
    return sorted(set(idx))


# ---------------------------------------------------------------- whole process
def bench_process(quick: bool, study: Path = STUDY) -> dict:
    """``dzvload run`` of a study as a whole process (with and without figures)."""
    exe = [sys.executable, "-m", "dzvload.cli", "run", str(study), "--quiet"]
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for label, extra, rep in (("no_plots", ["--no-plots"], 1 if quick else 3), ("with_plots", [], 1)):
            runs = []
            for i in range(rep):
                target = Path(tmp) / f"{label}{i}"
                runs.append(subprocess_time(exe + ["-o", str(target)] + extra, 1))
                stages = json.loads((target / "timings.json").read_text())
            walls = sorted(r["wall_s"] for r in runs)
            out[label] = {"wall_s": walls[len(walls) // 2], "cpu_s": sorted(r["cpu_s"] for r in runs)[len(runs) // 2],
                          "runs": rep, "wall_all_s": [round(w, 3) for w in walls],
                          "stages_last_run_s": {k: round(v, 3) for k, v in stages.items() if isinstance(v, float)}}
    return out


# ---------------------------------------------------------------- engine alone
def bench_engine(quick: bool) -> dict:
    """``dzvload.sim.simulate`` on the study's 49 cases: auto, dense and modal; warm and fresh."""
    res, loops, ref, _ = _study()
    uniq = list({id(lp): lp for lp in loops}.values())
    rep = 3 if quick else 7
    out = {"cases": len(loops), "samples": int(res.time.size), "plant_states": int(uniq[0].parts.A.shape[0]),
           "recorded_signals": len(res.simulated)}
    for method in ("auto", "dense", "modal"):
        simulate(loops, res.time, ref, record=res.simulated, method=method)  # warm-up (and kernel load)

        def fresh(method=method):
            for lp in uniq:
                lp.memo.clear()  # set-up included (eigen-analysis, discretisation)
            return simulate(loops, res.time, ref, record=res.simulated, method=method)

        t_fresh, sim = timed(fresh, rep)
        t_warm, _ = timed(lambda method=method: simulate(loops, res.time, ref, record=res.simulated, method=method), rep)
        out[method] = {"fresh_setup": t_fresh, "cached_setup": t_warm, "realisation": sim.method,
                       "modes_seen": sorted(int(m) for m in np.unique(sim.modes))}
    t_cases, _ = timed(lambda: runner.simulate_cases(res), rep)
    out["runner_simulate_cases"] = t_cases
    return out


def bench_first_call() -> dict:
    """Fresh processes: numba import, kernel compile (empty cache) and cache load."""
    code = (
        "import time, sys; t0 = time.perf_counter(); import numba; t1 = time.perf_counter();"
        "sys.path.insert(0, 'tests'); import numpy as np; from test_engine_plants import make_plant;"
        "from dzvload.sim import Actuator, ClosedLoop, sas, simulate;"
        "loop = ClosedLoop(make_plant(), sas(1.0, 0.3), Actuator.paper_elevator(0.05));"
        "t = np.arange(2001) * 1e-3; r = 0.6 * np.interp(t, [0, 0.3, 0.5, 1.0, 1.2, 9], [0, 0, 1, 1, -1, -1]);"
        "t2 = time.perf_counter(); simulate([loop], t, r[None], method='modal'); t3 = time.perf_counter();"
        "print(t1 - t0, t3 - t2)"
    )
    import subprocess

    out = {}
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        for label in ("cold_cache", "warm_cache"):
            proc = subprocess.run([sys.executable, "-c", code], cwd=Path(STUDY).parents[1], env=env,
                                  capture_output=True, text=True, check=True)
            imp, call = (float(x) for x in proc.stdout.split())
            out[label] = {"numba_import_s": imp, "first_modal_call_s": call}
    return out


# ---------------------------------------------------------------- linear comparison
def _linear_reference(loop: ClosedLoop, t: np.ndarray, r: np.ndarray) -> dict:
    """solve_ivp (DOP853, rtol 1e-12) on the unlimited loop's ODE, restarted at the input's knots."""
    from scipy.integrate import solve_ivp

    A, B, C, D = loop.linear_matrices()
    dt = t[1] - t[0]
    slope = np.diff(r) / dt
    knots = [0, *list(np.flatnonzero(np.abs(np.diff(slope)) > 1e-12 * max(np.abs(slope).max(), 1e-300)) + 1), t.size - 1]
    Z = np.zeros((t.size, A.shape[0]))
    z = np.zeros(A.shape[0])
    for k0, k1 in zip(knots[:-1], knots[1:]):
        sol = solve_ivp(lambda tt, zz: A @ zz + B[:, 0] * np.interp(tt, t, r), (t[k0], t[k1]), z, method="DOP853",
                        t_eval=t[k0:k1 + 1], rtol=1e-12, atol=1e-14, max_step=dt)
        Z[k0:k1 + 1] = sol.y.T
        z = sol.y[:, -1]
    Y = Z @ C.T + r[:, None] * D[:, 0]
    names = list(loop.outputs) + ["elevator", "elevator_cmd"]
    return {name: Y[:, j] for j, name in enumerate(names)}


def bench_linear(quick: bool) -> dict:
    """The study as configured (no limit active): dzvload vs forced_response vs lsim, per case."""
    import control as ct
    import scipy.signal

    res, loops, ref, keys = _study()
    t = res.time
    n_cases = 14 if quick else len(loops)
    cases = _subset(n_cases, len(loops))
    sub_loops = [loops[i] for i in cases]
    sub_ref = ref[cases]
    names = list(loops[0].outputs) + ["elevator", "elevator_cmd"]
    rep = 3
    sims = {}
    timings = {}
    for method in ("auto", "modal"):
        simulate(sub_loops, t, sub_ref, method=method)
        timings[f"dzvload_{method}"], sims[method] = timed(lambda m=method: simulate(sub_loops, t, sub_ref, method=m), rep)
    assert np.all(sims["auto"].modes == 0), "a limit is active: the linear comparison does not apply"

    def per_case_forced():
        out = []
        for lp, r in zip(sub_loops, sub_ref):
            A, B, C, D = lp.linear_matrices()
            out.append(ct.forced_response(ct.ss(A, B, C, D), t, r).outputs)
        return out

    def per_case_lsim():
        out = []
        for lp, r in zip(sub_loops, sub_ref):
            A, B, C, D = lp.linear_matrices()
            out.append(scipy.signal.lsim((A, B, C, D), r, t)[1].T)
        return out

    rep_other = 1 if quick else 2
    timings["forced_response"], forced = timed(per_case_forced, rep_other)
    timings["lsim"], lsim = timed(per_case_lsim, rep_other)
    n_err = 2 if quick else 7
    errs = {"dzvload_auto": [], "dzvload_modal": [], "forced_response": [], "lsim": []}
    for j in range(n_err):
        i = j * max(1, len(cases) // n_err)
        refsol = _linear_reference(sub_loops[i], t, sub_ref[i])
        for m in ("auto", "modal"):
            errs[f"dzvload_{m}"].append(rel_errors({k: v[i] for k, v in sims[m].signals.items()}, refsol))
        errs["forced_response"].append(rel_errors(dict(zip(names, forced[i])), refsol))
        errs["lsim"].append(rel_errors(dict(zip(names, lsim[i])), refsol))
    B = len(cases)
    out = {"cases": B, "error_cases": n_err, "samples": int(t.size)}
    for name, tm in timings.items():
        out[name] = dict(tm, per_case_s=tm["wall_s"] / B, per_case_cpu_s=tm["cpu_s"] / B,
                         max_rel_error=worst(errs[name]))
    for comp in ("forced_response", "lsim"):
        for m in ("auto", "modal"):
            out[f"ratio_{comp}_over_{m}"] = out[comp]["wall_s"] / out[f"dzvload_{m}"]["wall_s"]
    return out


# ---------------------------------------------------------------- nonlinear comparison
def _nlsys(loop: ClosedLoop):
    """The loop as a python-control user writes it: states [x; xc; delta], limits in updfcn."""
    import control as ct

    P, ctrl, act = loop.parts, loop.controller, loop.actuator
    n, nc = P.A.shape[0], P.Ac.shape[0]
    idx = [loop.outputs.index(m) for m in ctrl.measured]
    Cm, dm = P.C[idx], P.d[idx]

    def command(xs, r):
        x, xc, delta = xs[:n], xs[n:n + nc], xs[n + nc]
        ym = Cm @ x + dm * delta
        return float(ctrl.C[0] @ xc + ctrl.D[0] @ np.concatenate([[r], ym])), ym

    def updfcn(t, xs, u, params):
        x, xc, delta = xs[:n], xs[n:n + nc], xs[n + nc]
        c, ym = command(xs, u[0])
        rate = np.clip((np.clip(c, act.pos_min, act.pos_max) - delta) / act.tau, -act.rate_limit, act.rate_limit)
        dxc = ctrl.A @ xc + ctrl.B @ np.concatenate([[u[0]], ym])
        return np.concatenate([P.A @ x + P.b * delta, dxc, [rate]])

    def outfcn(t, xs, u, params):
        return np.concatenate([P.C @ xs[:n] + P.d * xs[n + nc], [xs[n + nc]]])

    return ct.nlsys(updfcn, outfcn, inputs=1, outputs=P.C.shape[0] + 1, states=n + nc + 1)


def bench_nonlinear(quick: bool) -> dict:
    """Lagged servo + 4x push-pull (limits active): dzvload vs control.input_output_response."""
    import control as ct

    res, loops, ref, keys = _study()
    t = res.time
    servo = {}
    lagged = []
    for lp in loops:
        if id(lp) not in servo:
            servo[id(lp)] = ClosedLoop(lp.plant, lp.controller, Actuator.paper_elevator(SERVO_TAU), label=lp.label)
        lagged.append(servo[id(lp)])
    ref = AMPLITUDE * ref
    cases = _subset(2 if quick else 7, len(loops))
    sub_loops = [lagged[i] for i in cases]
    sub_ref = ref[cases]
    names = list(loops[0].outputs) + ["elevator"]
    out = {"cases": len(cases), "samples": int(t.size), "servo_tau_s": SERVO_TAU, "pilot_scale": AMPLITUDE}
    timings, results = {}, {}
    for method in ("auto", "modal"):
        simulate(sub_loops, t, sub_ref, method=method)
        timings[f"dzvload_{method}"], results[f"dzvload_{method}"] = timed(
            lambda m=method: simulate(sub_loops, t, sub_ref, method=m), 3)
    full = simulate(lagged, t, ref, method="modal")
    out["limits_active"] = {"cases_with_a_limit": int(np.count_nonzero((full.modes != 0).any(axis=1))),
                            "of_cases": len(lagged)}
    variants = {"control_default": None, "control_tight": {"rtol": 1e-8, "atol": 1e-10}}
    pcs = {}
    for label, kw in variants.items():
        def run(kw=kw):
            return [ct.input_output_response(_nlsys(lp), t, r, solve_ivp_kwargs=kw).outputs for lp, r in zip(sub_loops, sub_ref)]

        timings[label], pcs[label] = timed(run, 1 if quick else 2)
    errs = {k: [] for k in timings}
    for i, (lp, r) in enumerate(zip(sub_loops, sub_ref)):
        refsol = reference_simulate(lp, t, r, record=names)
        for m in ("auto", "modal"):
            errs[f"dzvload_{m}"].append(rel_errors({k: v[i] for k, v in results[f"dzvload_{m}"].signals.items()}, refsol))
        for label in variants:
            errs[label].append(rel_errors(dict(zip(names, pcs[label][i])), refsol))
    B = len(cases)
    for name, tm in timings.items():
        out[name] = dict(tm, per_case_s=tm["wall_s"] / B, per_case_cpu_s=tm["cpu_s"] / B,
                         max_rel_error=worst(errs[name]))
    for label in variants:
        for m in ("auto", "modal"):
            out[f"ratio_{label}_over_{m}"] = out[label]["wall_s"] / out[f"dzvload_{m}"]["wall_s"]
    return out


def run(quick: bool) -> dict:
    """All paper-study benchmarks."""
    return {
        "process": bench_process(quick),
        "process_bwb_fem": bench_process(quick, CHAIN_STUDY),
        "engine": bench_engine(quick),
        "first_call": bench_first_call(),
        "linear": bench_linear(quick),
        "nonlinear": bench_nonlinear(quick),
    }


if __name__ == "__main__":
    print(json.dumps(run("--quick" in sys.argv), indent=1, default=float))
