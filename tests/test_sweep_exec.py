"""Sweeps through the real pipeline: executors, chunking, worker loss, interruption, resume.

A tiny sweep of the built-in surrogate (two of its mass cases, the reference + a DZV shaper +
a Butterworth filter, 6 s push-pull, 12 sweep points = 72 cases in 6 chunks) is run

* in this process (the reference),
* with another chunk size (same rows, same digest),
* on a local process pool (same bytes per chunk),
* on a real ``distributed.LocalCluster`` (2 worker processes on loopback, one thread each)
  while one worker is killed (SIGKILL) in the middle: the dataset is complete and equal,
* interrupted (KeyboardInterrupt in the driver; SIGKILL of a whole run in a subprocess) and
  resumed: completed chunks are not recomputed, the result is equal.

Timeouts are generous (2-core machine); the simulation itself takes about a second.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest
import yaml

from dzvload.sweep import execute, store
from dzvload.sweepspec import SweepSpec

STUDY = """
name: tiny
aircraft: {builtin: nacre_bwb_surrogate, config: aircraft.yaml}
controllers:
  - {type: none}
  - {type: shaper, label: DZV, kind: dzv, omega: 5.83, zeta: 0.13, params: {alpha: 0.25}}
  - {type: filter, label: Butterworth, kind: butterworth, omega: 5.94, params: {order: 2}}
maneuver: {type: push_pull, push_deg: 2.0, pull_deg: -2.0, t_start_s: 0.5, ramp_s: 0.2, push_s: 1.0, pull_s: 1.0}
simulation: {duration_s: 6.0, dt_s: 0.005}
metrics: {loads: [Fz, Mx]}
"""
SWEEP = {
    "seed": 7,
    "method": "lhs",
    "samples": 6,
    "batch_points": 2,
    "chunk_points": 2,
    "parameters": [
        {"path": "controllers[DZV].omega", "values": [5.5, 6.0]},
        {"path": "plant.modes[0].omega_scale", "distribution": {"name": "norm", "loc": 1.0, "scale": 0.05}},
    ],
}


@pytest.fixture(scope="module")
def case(tmp_path_factory):
    """A study directory with a two-mass-case surrogate configuration, and the reference run."""
    from dzvload.study import load_study

    d = tmp_path_factory.mktemp("sweep")
    import dzvload

    src = Path(dzvload.__file__).parent / "data" / "aircraft" / "nacre_bwb_surrogate.yaml"
    cfg = yaml.safe_load(src.read_text(encoding="utf-8"))
    cfg["mass_cases"] = [m for m in cfg["mass_cases"] if m["id"] in (1, 4)]
    (d / "aircraft.yaml").write_text(yaml.safe_dump(cfg, sort_keys=False), encoding="utf-8")
    (d / "study.yaml").write_text(STUDY, encoding="utf-8")
    (d / "sweep.yaml").write_text(yaml.safe_dump(SWEEP), encoding="utf-8")
    study, _ = load_study(d / "study.yaml")
    spec = SweepSpec.model_validate(SWEEP)
    plan = execute.plan(study, d, spec)
    ref = d / "ref"
    summ = execute.run_sweep(plan, ref, jobs=1)
    assert summ.computed == list(range(6)) and summ.n_cases == 72
    return {"dir": d, "study": study, "spec": spec, "plan": plan, "ref": ref, "df": store.ResultStore(ref).load()}


def _chunk_bytes(out: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted((out / "results").glob("chunk-*.parquet"))}


def test_reference_run_is_complete_and_consistent(case):
    df, plan = case["df"], case["plan"]
    assert sorted(df["point"].unique()) == list(range(12))
    red = df[(df["metric"] == "peak_reduction") & (df["signal"] == "Mx")]
    # every non-reference controller, at every point and mass case
    assert len(red) == 12 * 2 * 2
    # a reduction is Eq. 26 of the stored peaks of the same point and mass case
    peaks = df[(df["metric"] == "peak") & (df["signal"] == "Mx")].set_index(["point", "mass_case", "controller"])["value"]
    for _, r in red.iterrows():
        ref = peaks[(r["point"], r["mass_case"], "none")]
        val = peaks[(r["point"], r["mass_case"], r["controller"])]
        assert r["value"] == pytest.approx(100.0 * (ref - val) / ref, rel=1e-12)
    # the swept values are those of the design
    des = plan.design
    got = df.groupby("point")[["controllers[DZV].omega", "plant.modes[0].omega_scale"]].first()
    np.testing.assert_array_equal(got.to_numpy(), des[["controllers[DZV].omega", "plant.modes[0].omega_scale"]].to_numpy())


def test_perturbation_changes_the_aircraft_and_nominal_point_is_the_plain_run(case):
    """A frequency scale of 1 reproduces `dzvload run`'s numbers exactly; other scales change them."""
    from dzvload import run as runner

    plan = case["plan"]
    study = plan.study
    res = runner.resolve(study, case["dir"])
    rows = runner.compute_metrics(res, runner.simulate_cases(res))
    plain = {(r["mass_case"], r["controller"], r["signal"], r["metric"]): r["value"] for r in rows}
    pt = execute.resolve_sweep_point(res, study, case["dir"], {"controllers[DZV].omega": 5.83, "plant.modes[0].omega_scale": 1.0}, None)
    out = execute._simulate_block([pt], {})[0]
    again = {(r["mass_case"], r["controller"], r["signal"], r["metric"]): r["value"] for r in runner.compute_metrics(pt.res, out)}
    assert again == plain
    pt2 = execute.resolve_sweep_point(res, study, case["dir"], {"plant.modes[0].omega_scale": 1.05}, None)
    from dzvload.sweep.paths import elastic_modes

    el = execute.elastic_mask(res.mass_cases[0].plant, None)
    w0 = elastic_modes(res.mass_cases[0].plant.A, el)[0].omega
    w1 = elastic_modes(pt2.res.mass_cases[0].plant.A, el)[0].omega
    assert w1 == pytest.approx(1.05 * w0, rel=1e-9)


def test_chunk_size_and_local_pool_give_the_same_dataset(case, tmp_path):
    plan = case["plan"]
    other = execute.plan(case["study"], case["dir"], case["spec"], chunk_points=4)
    assert other.n_chunks == 3
    execute.run_sweep(other, tmp_path / "c4", jobs=1)
    df4 = store.ResultStore(tmp_path / "c4").load()
    assert df4.equals(case["df"])
    assert store.digest(df4) == store.digest(case["df"])
    summ = execute.run_sweep(plan, tmp_path / "pool", jobs=2)
    assert sorted(summ.computed) == list(range(6))
    assert _chunk_bytes(tmp_path / "pool") == _chunk_bytes(case["ref"])


@pytest.mark.dask
def test_dask_cluster_survives_a_killed_worker(case, tmp_path):
    from distributed import Client, LocalCluster

    plan = case["plan"]
    killed = []
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, memory_limit="1.5GiB",
                      dashboard_address=None, host="127.0.0.1") as cluster, Client(cluster) as client:
        client.wait_for_workers(2, timeout=60)
        pids = client.run(os.getpid)

        def kill_one(chunk, done, total):
            if killed:
                return
            busy = [w for w, keys in client.processing().items() if keys]
            victim = busy[0] if busy else next(iter(pids))
            os.kill(pids[victim], signal.SIGKILL)
            killed.append((victim, done))

        summ = execute.run_sweep(plan, tmp_path / "dask", client=client, on_chunk=kill_one)
    assert killed and killed[0][1] < 6  # the worker died while chunks were left
    assert sorted(summ.computed) == list(range(6))
    assert _chunk_bytes(tmp_path / "dask") == _chunk_bytes(case["ref"])
    assert store.ResultStore(tmp_path / "dask").load().equals(case["df"])


def test_interrupted_driver_resumes_without_recomputing(case, tmp_path):
    plan = case["plan"]
    out = tmp_path / "int"

    def stop(chunk, done, total):
        if done == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        execute.run_sweep(plan, out, jobs=1, on_chunk=stop)
    assert len(_chunk_bytes(out)) == 2 and not list((out / "results").glob(".*"))
    summ = execute.run_sweep(plan, out, jobs=1)
    assert len(summ.skipped) == 2 and sorted(summ.computed + summ.skipped) == list(range(6))
    assert not set(summ.computed) & set(summ.skipped)
    assert _chunk_bytes(out) == _chunk_bytes(case["ref"])


def test_killed_run_resumes(case, tmp_path):
    """SIGKILL of a whole run (its own process) after its first chunk; a new run finishes it."""
    out = tmp_path / "killed"
    script = textwrap.dedent(f"""
        import time
        from pathlib import Path
        from dzvload.study import load_study
        from dzvload.sweep import execute
        from dzvload.sweepspec import SweepSpec
        import yaml
        d = Path({str(case['dir'])!r})
        study, _ = load_study(d / "study.yaml")
        spec = SweepSpec.model_validate(yaml.safe_load((d / "sweep.yaml").read_text()))
        plan = execute.plan(study, d, spec)
        def slow(chunk, done, total):
            print("chunk", chunk, flush=True)
            time.sleep(30)  # the parent kills this process here
        execute.run_sweep(plan, {str(out)!r}, jobs=1, on_chunk=slow)
    """)
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
        assert line.startswith("chunk"), line
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert len(_chunk_bytes(out)) == 1
    summ = execute.run_sweep(case["plan"], out, jobs=1)
    assert len(summ.skipped) == 1 and len(summ.computed) == 5
    assert _chunk_bytes(out) == _chunk_bytes(case["ref"])


def test_other_sweep_in_the_same_directory_is_refused(case, tmp_path):
    from dzvload.errors import InputError

    spec2 = SweepSpec.model_validate({**SWEEP, "seed": 8})
    plan2 = execute.plan(case["study"], case["dir"], spec2)
    assert plan2.key != case["plan"].key
    with pytest.raises(InputError, match="--output"):
        execute.run_sweep(plan2, case["ref"], jobs=1)


def test_local_pool_survives_a_killed_worker(case, tmp_path):
    import multiprocessing as mp

    killed = []

    def kill_one(chunk, done, total):
        kids = mp.active_children()
        if not killed and kids:
            os.kill(kids[0].pid, signal.SIGKILL)
            killed.append(kids[0].pid)

    summ = execute.run_sweep(case["plan"], tmp_path / "pool", jobs=2, on_chunk=kill_one)
    assert killed
    assert sorted(summ.computed) == list(range(6))
    assert _chunk_bytes(tmp_path / "pool") == _chunk_bytes(case["ref"])
