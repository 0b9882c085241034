"""Benchmark of `dzvload sweep` on the paper study (studies/nacre_bwb_pushpull.yaml, 20 s).

A Monte Carlo robustness sweep of the paper's aircraft (7 mass cases x 7 controllers = 49
cases per sweep point, 4001 steps of 5 ms): Latin hypercube over the frequency and the
damping of the first wing mode. Measured:

1. compute per sweep point in one process for several ``batch_points`` (the engine's batch);
2. a subset sweep locally (process pool, all cores) and on a Dask LocalCluster of 1 and 2
   workers: wall time, case-steps per second, startup (cluster start + workers resolving
   the study once);
3. the scheduling overhead per chunk: the round trip of a task that returns a table of one
   chunk's size, on the Dask cluster and on the local pool, and the overhead seen in the
   runs (wall x workers - compute) / chunks;
4. the chunk size that keeps that overhead below 2 % of a chunk's compute;
5. the time for 100,000 cases, extrapolated from the measured rates, and measured by a full
   run when the extrapolation fits in ``--budget`` seconds (``--full``).

Writes benchmarks/sweep_results.json. Usage::

    python benchmarks/bench_sweep.py [--points 48] [--full] [--budget 600]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
STUDY = ROOT / "studies" / "nacre_bwb_pushpull.yaml"
OUT = ROOT / "benchmarks" / "sweep_results.json"


def _spec(samples: int, batch_points: int = 8, chunk_points: int | None = None, seed: int = 2026):
    from dzvload.sweepspec import SweepSpec

    return SweepSpec.model_validate({
        "seed": seed,
        "method": "lhs",
        "samples": samples,
        "batch_points": batch_points,
        "chunk_points": chunk_points,
        "parameters": [
            {"path": "plant.modes[0].omega_scale", "distribution": {"name": "norm", "loc": 1.0, "scale": 0.05}},
            {"path": "plant.modes[0].zeta_scale", "distribution": {"name": "uniform", "loc": 0.5, "scale": 1.0}},
        ],
    })


def _noop_table(n_rows: int, paths: list[str]):
    """A task body: a result table of *n_rows* rows (what a chunk sends back)."""
    from dzvload.sweep.store import rows_table

    cols = {"point": [0] * n_rows, "mass_case": ["1"] * n_rows, "controller": ["DZV"] * n_rows, "signal": ["Mx"] * n_rows,
            "metric": ["peak"] * n_rows, "value": [1.0] * n_rows, "unit": ["N*m"] * n_rows}
    for p in paths:
        cols[p] = [1.0] * n_rows
    return rows_table(cols, paths)


def _roundtrips_dask(client, n_rows: int, paths: list[str], n: int = 30) -> float:
    t = []
    for _i in range(n):
        t0 = time.perf_counter()
        client.submit(_noop_table, n_rows, paths, pure=False).result()
        t.append(time.perf_counter() - t0)
    return statistics.median(t[3:])


def _roundtrips_pool(n_rows: int, paths: list[str], n: int = 30) -> float:
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    with ProcessPoolExecutor(max_workers=2, mp_context=mp.get_context("spawn")) as pool:
        pool.submit(_noop_table, 1, paths).result()  # start the workers
        t = []
        for _i in range(n):
            t0 = time.perf_counter()
            pool.submit(_noop_table, n_rows, paths).result()
            t.append(time.perf_counter() - t0)
    return statistics.median(t[3:])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=48, help="sweep points of the subset runs (x 49 cases)")
    ap.add_argument("--full", action="store_true", help="run the 100,000 cases if the extrapolation fits in --budget")
    ap.add_argument("--budget", type=float, default=600.0, help="wall-time budget of the full run [s]")
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args(argv)

    from distributed import Client, LocalCluster

    from dzvload.blas import single_thread
    from dzvload.study import load_study
    from dzvload.sweep import execute, store

    study, _ = load_study(STUDY)
    base = STUDY.parent
    work = Path(tempfile.mkdtemp(prefix="bench_sweep_"))
    res: dict = {
        "study": str(STUDY.relative_to(ROOT)),
        "machine": {"cpus": os.cpu_count(), "python": platform.python_version(), "load_average_start": os.getloadavg()},
        "sweep": "LHS over plant.modes[0].omega_scale ~ N(1, 0.05) and plant.modes[0].zeta_scale ~ U(0.5, 1.5)",
    }
    try:
        # ------------------------------------------------------------ 1. batch size, one process
        t0 = time.perf_counter()
        pl0 = execute.plan(study, base, _spec(16, 1, 16))
        res["resolve_s"] = time.perf_counter() - t0
        cpp, steps = pl0.cases_per_point, pl0.n_steps
        res.update(cases_per_point=cpp, steps_per_case=steps, dt_s=study.simulation.dt_s, duration_s=study.simulation.duration_s)
        scan = []
        for bp in (1, 4, 8, 16):
            pl = execute.plan(study, base, _spec(16, bp, 16))
            with single_thread():
                execute.run_chunk(pl, 0)  # warm caches (feed-forward outputs)
                t0 = time.perf_counter()
                execute.run_chunk(pl, 0)
                dt = time.perf_counter() - t0
            scan.append({"batch_points": bp, "s_per_point": dt / 16, "case_steps_per_s": 16 * cpp * steps / dt})
            print(f"batch_points {bp:2d}: {dt / 16 * 1e3:.0f} ms per point, {16 * cpp * steps / dt:.3g} case-steps/s", flush=True)
        res["batch_scan_one_process"] = scan
        best = min(scan, key=lambda r: r["s_per_point"])
        bp = best["batch_points"]
        t_point = best["s_per_point"]
        res["batch_points"] = bp

        # ------------------------------------------------------------ 2. subset runs
        n = args.points
        chunk = bp  # small chunks: many chunks, so the overhead per chunk is visible
        runs = []

        def record(name, summ, workers, startup):
            n_chunks = len(summ.computed)
            over = (summ.elapsed * workers - summ.compute) / max(n_chunks, 1)
            row = {"executor": name, "workers": workers, "points": summ.n_points, "cases": summ.n_cases, "chunks": n_chunks,
                   "chunk_points": summ.n_points // max(summ.n_chunks, 1), "wall_s": summ.elapsed, "compute_s": summ.compute,
                   "startup_s": startup, "case_steps_per_s": summ.case_steps_per_s, "overhead_per_chunk_s": over}
            runs.append(row)
            print(f"{name}: {summ.n_cases} cases in {summ.elapsed:.1f} s (+{startup:.1f} s startup), "
                  f"{summ.case_steps_per_s:.3g} case-steps/s, overhead {over * 1e3:.0f} ms/chunk", flush=True)
            return row

        pl = execute.plan(study, base, _spec(n, bp, chunk))
        digests = {}
        s = execute.run_sweep(pl, work / "local1", jobs=1)
        record("local, 1 process", s, 1, 0.0)
        digests["local1"] = store.digest(store.ResultStore(work / "local1").load())
        t0 = time.perf_counter()
        s = execute.run_sweep(pl, work / "local2", jobs=os.cpu_count())
        record(f"local pool, {os.cpu_count()} processes", s, os.cpu_count(), 0.0)
        digests["local_pool"] = store.digest(store.ResultStore(work / "local2").load())
        pool_rt = _roundtrips_pool(chunk * cpp * 44, pl.param_paths)
        for workers in (1, 2):
            t0 = time.perf_counter()
            with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None, host="127.0.0.1") as cluster, \
                    Client(cluster) as client:
                client.wait_for_workers(workers, timeout=120)
                start = time.perf_counter() - t0
                # workers resolve the study once (cached per process): a one-chunk warm-up sweep
                warm = execute.plan(study, base, _spec(bp * workers, bp, bp, seed=1))
                t1 = time.perf_counter()
                execute.run_sweep(warm, work / f"warm{workers}", client=client)
                start += time.perf_counter() - t1
                s = execute.run_sweep(pl, work / f"dask{workers}", client=client)
                record(f"dask LocalCluster, {workers} worker(s)", s, workers, start)
                digests[f"dask{workers}"] = store.digest(store.ResultStore(work / f"dask{workers}").load())
                if workers == 2:
                    dask_rt = _roundtrips_dask(client, chunk * cpp * 44, pl.param_paths)
        res["subset_runs"] = runs
        res["digests_equal"] = len(set(digests.values())) == 1
        res["digests"] = digests

        # ------------------------------------------------------------ 3-4. overhead and chunk size
        res["roundtrip_per_chunk_s"] = {"dask_2_workers": dask_rt, "local_pool": pool_rt}
        over = max(r["overhead_per_chunk_s"] for r in runs if r["executor"].startswith("dask"))
        over = max(over, dask_rt)
        cp = bp * math.ceil(over / (0.02 * t_point) / bp)
        res["overhead_per_chunk_s"] = over
        res["balanced_chunk_points"] = cp
        res["balanced_chunk_cases"] = cp * cpp
        print(f"overhead per chunk {over * 1e3:.0f} ms vs {t_point * 1e3:.0f} ms per point: chunk >= {cp} points ({cp * cpp} cases) for < 2 %", flush=True)

        # ------------------------------------------------------------ 5. 100,000 cases
        n_full = math.ceil(100_000 / cpp)
        d2 = next(r for r in runs if r["executor"].startswith("dask") and r["workers"] == 2)
        rate2 = d2["case_steps_per_s"]
        startup2 = d2["startup_s"]
        predicted = startup2 + n_full * cpp * steps / rate2 + res["resolve_s"]
        res["full"] = {"points": n_full, "cases": n_full * cpp, "case_steps": n_full * cpp * steps,
                       "predicted_s_dask_2_workers": predicted, "target_s": 600.0}
        print(f"100,000 cases = {n_full} points: predicted {predicted:.0f} s on 2 Dask workers", flush=True)
        if args.full and predicted <= args.budget:
            plf = execute.plan(study, base, _spec(n_full, bp, None))
            t0 = time.perf_counter()
            with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None, host="127.0.0.1") as cluster, \
                    Client(cluster) as client:
                s = execute.run_sweep(plf, work / "full", client=client)
            wall = time.perf_counter() - t0
            df = store.ResultStore(work / "full").load()
            res["full"].update(measured_wall_s=wall, measured_case_steps_per_s=s.computed_cases * steps / wall,
                               chunk_points=plf.chunk_points, chunks=plf.n_chunks, rows=len(df),
                               dataset_bytes=sum(p.stat().st_size for p in (work / "full" / "results").glob("*.parquet")))
            print(f"full run: {s.n_cases} cases in {wall:.0f} s", flush=True)
        else:
            res["full"]["measured_wall_s"] = None
        res["machine"]["load_average_end"] = os.getloadavg()
    finally:
        shutil.rmtree(work, ignore_errors=True)
    args.out.write_text(json.dumps(res, indent=2) + "\n", encoding="utf-8")
    print(f"written {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
