"""What ``dzvload.sim.simulate()`` does by default, against python-control, in one run.

    python benchmarks/bench_engine_default.py [--quick]

writes ``benchmarks/engine_default_results.json`` and ``benchmarks/ENGINE_DEFAULT.md``.

Cases (the engine contract's measurement): 7 plants x 5 push-pull amplitudes = 35 cases,
20 s at dt = 1 ms (20001 samples), SAS loop, fresh loops every run (set-up included:
eigen-analysis, discretisation), numba kernel already loaded in the process (its load in a
fresh process is measured separately). Two plant families:

* ``unseen``: a plant dzvload never saw, written to ``.npz`` and read back as a user's
  own model would be: ``tests/test_engine_plants.make_large_plant`` with 13 elastic modes
  and 4 lag states (34 states), statically unstable, one plant per seed 1..7;
* ``bwb_fem``: the built-in aircraft's 7 shipped 32-state plants and their SAS gains.

Two configurations:

* limits active: a 0.05 s servo with the paper's limits (the ideal actuator is no ODE for
  python-control), push-pull with 0.1 s ramps (:data:`LIMIT_AMPLITUDES_DEG`); against ``control.nlsys`` +
  ``control.input_output_response`` per case (default and tight solver settings), errors
  against :func:`dzvload.sim.reference.reference_simulate` (DOP853, rtol 1e-10);
* no limit active: amplitudes 0.05-0.25 deg; against per-case ``control.forced_response``
  and ``scipy.signal.lsim`` of :meth:`ClosedLoop.linear_matrices`.

Ratios are per case (python-control's time for the cases it ran / their number, over
dzvload's time for all 35 / 35). The machine's 1-minute load average is recorded before
and after, with the bare ``python -c "import numpy"`` time, so the figures can be read on
a noisy machine.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from common import ROOT, machine, rel_errors, timed, worst

from dzvload.sim import Actuator, ClosedLoop, sas, simulate
from dzvload.sim.reference import reference_simulate

HERE = Path(__file__).resolve().parent
SERVO_TAU = 0.05
#: Push-pull amplitudes of the limits-active cases [deg]: the rate limit active in every case,
#: the position limit in part of them. The built-in BWB departs (statically unstable) as soon
#: as its elevator saturates, so its amplitudes stay below that.
LIMIT_AMPLITUDES_DEG = {"unseen": (5.0, 10.0, 20.0, 30.0, 40.0), "bwb_fem": (5.0, 5.25, 5.5, 5.75, 6.0)}
LINEAR_AMPLITUDES_DEG = (0.05, 0.1, 0.15, 0.2, 0.25)
TARGET_IORESP, TARGET_FORCED = 200.0, 20.0


def _grid() -> np.ndarray:
    return np.arange(20001) * 1e-3


def _push_pull(t: np.ndarray, amplitude: float) -> np.ndarray:
    """Push-pull with 0.1 s ramps (faster than the 30 deg/s rate limit from 3 deg on)."""
    return amplitude * np.interp(t, [0.0, 1.0, 1.1, 3.1, 3.3, 5.3, 5.4, 100.0], [0, 0, -1, -1, 1, 1, 0, 0])


def _unseen_plants(tmp: Path) -> list:
    """Seven user plants through the file route (np.savez, then dzvload's reader)."""
    from test_engine_plants import make_large_plant

    from dzvload.models.io import read_npz

    out = []
    for seed in range(1, 8):
        p = make_large_plant(n_modes=13, n_lag=4, m_alpha=2.0, seed=seed)
        f = tmp / f"user_{seed}.npz"
        np.savez(f, A=p.A, B=p.B, C=p.C, D=p.D, inputs=np.array(p.inputs), outputs=np.array(p.outputs))
        out.append((read_npz(f), {"k_alpha": 1.0, "k_q": 0.3}))
    return out


def _bwb_plants() -> list:
    from importlib.resources import files

    from dzvload.models.io import read_npz

    out = []
    for k in range(1, 8):
        p = read_npz(Path(str(files("dzvload") / "data" / "aircraft" / "bwb_fem" / f"bwb_mc{k}.npz")))
        out.append((p, p.meta["sas_gains"]))
    return out


def _loops(plants, tau):
    return [ClosedLoop(p, sas(g["k_alpha"], g["k_q"]), Actuator.paper_elevator(tau), label=f"plant {i}")
            for i, (p, g) in enumerate(plants)]


def _cases(plants, tau, amplitudes_deg):
    t = _grid()
    base = _loops(plants, tau)
    loops, refs = [], []
    for lp in base:
        for a in amplitudes_deg:
            loops.append(lp)
            refs.append(_push_pull(t, np.radians(a)))
    return base, loops, t, np.vstack(refs)


def _fresh(loops):
    for lp in {id(x): x for x in loops}.values():
        lp.memo.clear()


def _run_default(loops, t, refs, rep):
    def run():
        _fresh(loops)
        return simulate(loops, t, refs)

    simulate(loops[:1], t, refs[:1], method="modal")  # the kernel loaded (its cost: first_call)
    return timed(run, rep)


def _nlsys(loop: ClosedLoop):
    """The loop as a python-control user writes it (states [x; delta], limits in the update)."""
    import control as ct

    P, ctrl, act = loop.parts, loop.controller, loop.actuator
    n = P.A.shape[0]
    idx = [loop.outputs.index(m) for m in ctrl.measured]
    Cm, dm = P.C[idx], P.d[idx]

    def updfcn(_t, xs, u, _params):
        x, delta = xs[:n], xs[n]
        c = float(ctrl.D[0] @ np.concatenate([[u[0]], Cm @ x + dm * delta]))
        rate = np.clip((np.clip(c, act.pos_min, act.pos_max) - delta) / act.tau, -act.rate_limit, act.rate_limit)
        return np.concatenate([P.A @ x + P.b * delta, [rate]])

    def outfcn(_t, xs, _u, _params):
        return np.concatenate([P.C @ xs[:n] + P.d * xs[n], [xs[n]]])

    return ct.nlsys(updfcn, outfcn, inputs=1, outputs=P.C.shape[0] + 1, states=n + 1)


def bench_limits(plants, quick: bool, family: str) -> dict:
    import control as ct

    base, loops, t, refs = _cases(plants, SERVO_TAU, LIMIT_AMPLITUDES_DEG[family])
    rep = 3 if quick else 5
    tm, res = _run_default(loops, t, refs, rep)
    rate = (res.modes == 3) | (res.modes == 4)  # actuator modes rate_up, rate_down
    sat = (res.modes == 1) | (res.modes == 2)   # saturated_high, saturated_low
    out = {"cases": len(loops), "samples": int(t.size), "plant_states": int(base[0].parts.A.shape[0]),
           "default": dict(tm, realisation=res.method, per_case_s=tm["wall_s"] / len(loops)),
           "rate_limit_active_cases": int(rate.any(axis=1).sum()), "position_limit_active_cases": int(sat.any(axis=1).sum())}
    for method in ("modal", "dense"):
        def run(method=method):
            _fresh(loops)
            return simulate(loops, t, refs, method=method)

        tmm, _ = timed(run, 1 if method == "dense" else rep)
        out[method] = dict(tmm, per_case_s=tmm["wall_s"] / len(loops))
    pick = list(range(0, len(loops), 5))[: (2 if quick else 7)]  # one case per plant
    names = list(loops[0].outputs) + ["elevator"]
    errs = {"default": [], "control_default": [], "control_tight": []}
    for label, kw in (("control_default", None), ("control_tight", {"rtol": 1e-8, "atol": 1e-10})):
        def ioresp(kw=kw):
            return [ct.input_output_response(_nlsys(loops[i]), t, refs[i], solve_ivp_kwargs=kw).outputs for i in pick]

        tmc, outs = timed(ioresp, 1)
        out[label] = dict(tmc, cases=len(pick), per_case_s=tmc["wall_s"] / len(pick))
        out[f"{label}_outputs"] = outs
    n_ref = 2 if quick else 3
    for j, i in enumerate(pick[:n_ref]):
        ref = reference_simulate(loops[i], t, refs[i], record=names)
        errs["default"].append(rel_errors({k: v[i] for k, v in res.signals.items()}, ref))
        for label in ("control_default", "control_tight"):
            errs[label].append(rel_errors(dict(zip(names, out[f"{label}_outputs"][j])), ref))
    for label in ("control_default", "control_tight"):
        del out[f"{label}_outputs"]
        out[label]["max_rel_error"] = worst(errs[label])
        out[f"ratio_{label}"] = out[label]["per_case_s"] / out["default"]["per_case_s"]
    out["default"]["max_rel_error"] = worst(errs["default"])
    out["error_cases"] = n_ref
    return out


def bench_linear(plants, quick: bool) -> dict:
    import control as ct
    import scipy.signal

    base, loops, t, refs = _cases(plants, SERVO_TAU, LINEAR_AMPLITUDES_DEG)
    rep = 3 if quick else 5
    tm, res = _run_default(loops, t, refs, rep)
    assert np.all(res.modes == 0), "a limit is active: the linear comparison does not apply"
    out = {"cases": len(loops), "default": dict(tm, realisation=res.method, per_case_s=tm["wall_s"] / len(loops))}
    pick = list(range(len(loops)))[: (7 if quick else 35)]

    def forced():
        got = []
        for i in pick:
            A, B, C, D = loops[i].linear_matrices()
            got.append(ct.forced_response(ct.ss(A, B, C, D), t, refs[i]).outputs)
        return got

    def lsim():
        return [scipy.signal.lsim(loops[i].linear_matrices(), refs[i], t)[1].T for i in pick]

    for label, fn in (("forced_response", forced), ("lsim", lsim)):
        tmc, outs = timed(fn, 1)
        out[label] = dict(tmc, cases=len(pick), per_case_s=tmc["wall_s"] / len(pick))
        out[f"ratio_{label}"] = out[label]["per_case_s"] / out["default"]["per_case_s"]
        names = list(loops[0].outputs) + ["elevator", "elevator_cmd"]
        out[label]["max_rel_diff_to_dzvload"] = worst(
            [rel_errors(dict(zip(names, outs[j])), {k: v[i] for k, v in res.signals.items()}) for j, i in enumerate(pick[:5])])
    return out


def first_call() -> dict:
    """A fresh process: numba import, then the first modal call (kernel from the on-disk cache)."""
    code = (
        "import time, sys; sys.path.insert(0, 'tests'); import numpy as np;"
        "from test_engine_plants import make_plant; from dzvload.sim import Actuator, ClosedLoop, sas, simulate;"
        "loop = ClosedLoop(make_plant(), sas(1.0, 0.3), Actuator.paper_elevator(0.05));"
        "t = np.arange(2001) * 1e-3; r = 0.6 * np.interp(t, [0, 0.3, 0.5, 1.0, 1.2, 9], [0, 0, 1, 1, -1, -1]);"
        "t0 = time.perf_counter(); import numba; t1 = time.perf_counter();"
        "simulate([loop], t, r[None], method='modal'); t2 = time.perf_counter(); print(t1 - t0, t2 - t1)"
    )
    runs = [subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True)
            for _ in range(3)]
    vals = sorted((tuple(float(x) for x in r.stdout.split()) for r in runs), key=lambda v: v[0] + v[1])
    imp, call = vals[1]
    return {"numba_import_s": imp, "first_modal_call_s": call}


def bare_numpy_import() -> float:
    walls = []
    for _ in range(5):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", "import numpy"], check=True)
        walls.append(time.perf_counter() - t0)
    return float(np.median(walls))


def report(r: dict) -> str:
    L = ["# What `simulate()` does by default, against python-control", "",
         f"Generated by `python benchmarks/bench_engine_default.py{' --quick' if r['quick'] else ''}` on {r['date']} "
         f"in {r['total_s']:.0f} s (raw figures: `benchmarks/engine_default_results.json`). Machine: {r['machine']['cpu']}, "
         f"{r['machine']['cores']} cores; load average {r['load_before']:.2f} before, {r['load_after']:.2f} after; "
         f"bare `python -c \"import numpy\"` {r['bare_numpy_s']:.3f} s (median of 5). Kernel threads: {r['threads']}.", "",
         "35 cases per family (7 plants x 5 amplitudes), 20 s at dt 1 ms, SAS, fresh loops every run (set-up "
         "included); times are medians, per case = total / cases. Errors: max over signals and cases of "
         "|y - y_ref| / peak.", "",
         "| family | configuration | dzvload default (realisation) [s] | per case [ms] | python-control per case [ms] | ratio | target | errors (dzvload / control) |",
         "|---|---|---|---|---|---|---|---|"]
    for fam, blk in r["families"].items():
        lim, lin = blk["limits"], blk["linear"]
        d = lim["default"]
        for label in ("control_default", "control_tight"):
            c = lim[label]
            ratio = lim[f"ratio_{label}"]
            tgt = f">= {TARGET_IORESP:.0f}x: {'met' if ratio >= TARGET_IORESP else '**missed**'}" if label == "control_default" else ""
            L.append(f"| {fam} ({lim['plant_states']} states) | limits active ({lim['rate_limit_active_cases']}/35 rate, "
                     f"{lim['position_limit_active_cases']}/35 position), `input_output_response` "
                     f"{'default' if label == 'control_default' else 'rtol 1e-8'} | {d['wall_s']:.3f} ({d['realisation']}) | "
                     f"{1e3 * d['per_case_s']:.2f} | {1e3 * c['per_case_s']:.0f} | {ratio:.0f}x | {tgt} | "
                     f"{d['max_rel_error']:.1e} / {c['max_rel_error']:.1e} |")
        d = lin["default"]
        for label in ("forced_response", "lsim"):
            c = lin[label]
            ratio = lin[f"ratio_{label}"]
            tgt = f">= {TARGET_FORCED:.0f}x: {'met' if ratio >= TARGET_FORCED else '**missed**'}" if label == "forced_response" else ""
            L.append(f"| {fam} | no limit active, per-case `{label}` | {d['wall_s']:.3f} ({d['realisation']}) | "
                     f"{1e3 * d['per_case_s']:.2f} | {1e3 * c['per_case_s']:.0f} | {ratio:.1f}x | {tgt} | "
                     f"difference {c['max_rel_diff_to_dzvload']:.1e} |")
    L += ["", "Realisations on the limits-active cases (fresh loops):", "",
          "| family | modal [s] | dense [s] |", "|---|---|---|"]
    for fam, blk in r["families"].items():
        L.append(f"| {fam} | {blk['limits']['modal']['wall_s']:.3f} | {blk['limits']['dense']['wall_s']:.2f} |")
    fc = r["first_call"]
    L += ["", f"A fresh process pays {fc['numba_import_s']:.2f} s for numba's import and {fc['first_modal_call_s']:.2f} s "
          "for the first modal call (the compiled kernel loaded from its on-disk cache): `method=\"auto\"` takes the "
          "modal realisation from `AUTO_MODAL_CASE_STEPS` case-steps on, where the dense one would take longer.", ""]
    return "\n".join(L)


def main(argv: list[str]) -> int:
    quick = "--quick" in argv
    t0 = time.perf_counter()
    from dzvload.sim.modal import threads

    r = {"quick": quick, "date": time.strftime("%Y-%m-%d %H:%M"), "machine": machine(),
         "load_before": os.getloadavg()[0], "bare_numpy_s": bare_numpy_import(), "threads": threads()}
    r["first_call"] = first_call()
    r["families"] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for fam, plants in (("unseen", _unseen_plants(Path(tmp))), ("bwb_fem", _bwb_plants())):
            print(fam, "...", flush=True)
            r["families"][fam] = {"limits": bench_limits(plants, quick, fam), "linear": bench_linear(plants, quick)}
    r["load_after"] = os.getloadavg()[0]
    r["total_s"] = time.perf_counter() - t0
    (HERE / "engine_default_results.json").write_text(json.dumps(r, indent=1, default=float) + "\n")
    (HERE / "ENGINE_DEFAULT.md").write_text(report(r) + "\n")
    print(report(r))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
