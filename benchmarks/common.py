"""Shared helpers of the engine benchmarks (run by ``benchmarks/run_all.py``).

Not part of the unit-test run. Timing: every figure is the median of several runs
(``repeat``), wall-clock and process CPU time both (the machine is shared: CPU time is
the steadier figure, wall time is what a user waits).
"""

from __future__ import annotations

import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Callable

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))  # the test aircraft factories (tests/test_engine_plants.py)

STUDY = ROOT / "studies" / "nacre_bwb_pushpull.yaml"
CHAIN_STUDY = ROOT / "studies" / "bwb_fem_pushpull.yaml"   # the README's main command


def machine() -> dict:
    """CPU model, cores, memory, load and library versions."""
    cpu = platform.processor() or ""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    mem = None
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemTotal"):
                mem = round(int(line.split()[1]) / 2**20, 1)
    except OSError:
        pass
    import control
    import numba
    import scipy

    import dzvload

    blas = ""
    try:
        from threadpoolctl import threadpool_info

        blas = ", ".join(sorted({f"{i['internal_api']} {i['version']} ({i['num_threads']} threads)"
                                 for i in threadpool_info() if i.get("user_api") == "blas"}))
    except ImportError:
        pass
    return {
        "cpu": cpu, "cores": os.cpu_count(), "memory_GiB": mem, "load_avg_1min": os.getloadavg()[0],
        "python": platform.python_version(), "numpy": np.__version__, "scipy": scipy.__version__,
        "control": control.__version__, "numba": numba.__version__, "dzvload": dzvload.__version__, "blas": blas,
        "platform": platform.platform(),
    }


def timed(fn: Callable[[], object], repeat: int) -> tuple[dict, object]:
    """Run ``fn`` ``repeat`` times; medians of wall and CPU time [s] and the last result."""
    walls, cpus = [], []
    out = None
    for _ in range(repeat):
        w, c = time.perf_counter(), time.process_time()
        out = fn()
        walls.append(time.perf_counter() - w)
        cpus.append(time.process_time() - c)
    return {"wall_s": statistics.median(walls), "cpu_s": statistics.median(cpus), "runs": repeat,
            "wall_all_s": [round(x, 4) for x in walls]}, out


def subprocess_time(cmd: list[str], repeat: int, env: dict | None = None) -> dict:
    """Median wall time [s] of a whole process (and its CPU time from ``os.times``)."""
    walls, cpus = [], []
    for _ in range(repeat):
        before = os.times()
        w = time.perf_counter()
        proc = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True)
        walls.append(time.perf_counter() - w)
        after = os.times()
        cpus.append((after.children_user - before.children_user) + (after.children_system - before.children_system))
        if proc.returncode != 0:
            raise RuntimeError(f"{' '.join(cmd)} failed ({proc.returncode}): {proc.stderr[-2000:]}")
    return {"wall_s": statistics.median(walls), "cpu_s": statistics.median(cpus), "runs": repeat,
            "wall_all_s": [round(x, 3) for x in walls]}


def rel_errors(got: dict, ref: dict) -> dict:
    """Max |got - ref| / max |ref| per signal, for the signals both have."""
    out = {}
    for name, r in ref.items():
        if name in got:
            peak = float(np.abs(r).max())
            if peak > 0:
                out[name] = float(np.abs(np.asarray(got[name]) - r).max() / peak)
    return out


def worst(errs: list[dict]) -> float:
    """Largest error over a list of per-signal error dicts."""
    return max(max(e.values()) for e in errs)


def push_pull_train(t: np.ndarray, amplitude: float, period: float = 10.0) -> np.ndarray:
    """Repeated push-pull [rad]: from 1 s of each period, 0.2 s ramps, 2 s holds at +-amplitude."""
    tau = np.mod(t, period)
    kt = [0.0, 1.0, 1.2, 3.2, 3.6, 5.6, 5.8, period]
    kv = [0.0, 0.0, 1.0, 1.0, -1.0, -1.0, 0.0, 0.0]
    return amplitude * np.interp(tau, kt, kv)


def fmt(x: float, digits: int = 3) -> str:
    """Compact number for the tables."""
    if x is None:
        return "-"
    if x == 0:
        return "0"
    if abs(x) >= 1e4 or abs(x) < 1e-3:
        return f"{x:.{digits - 1}e}"
    return f"{x:.{digits}g}"
