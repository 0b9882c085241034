"""Build all mass cases of bwb_fem.yaml (full and reduced models) and record figures.

Writes benchmarks/aero_results.json: wall time, states, eta_z-law peaks, RFA fit errors,
ROM errors (max over outputs of max_w |G_full - G_rom| / max_w |G_full|, 0.1-30 rad/s),
the first in-vacuo modes and the static 1g wing-root loads per mass case.

Usage: python benchmarks/bench_aero.py [--reduce 26]
"""

from __future__ import annotations

import os

# single-threaded BLAS: on the shared 2-core machine, threads only contend (about 1.5x faster)
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from dzvload.aero import config  # noqa: E402
from dzvload.aero.aircraft import build_aircraft  # noqa: E402
from dzvload.aero.pipeline import build_case
from dzvload.aero.trim import LOAD_NAMES  # noqa: E402
from dzvload.models.statespace import response_peaks  # noqa: E402


def main(argv=None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    n_red = int(args[args.index("--reduce") + 1]) if "--reduce" in args else None
    cfg = config.load()
    n_red = n_red or cfg.reduce_states
    t0 = time.perf_counter()
    ac = build_aircraft(cfg)
    models = [build_case(ac, c, n_red) for c in cfg.mass_cases]
    wall = time.perf_counter() - t0
    cases = []
    for m in models:
        peaks = [(w, 10 ** (db / 20)) for w, db in response_peaks(m.full, m.full.inputs[0], "eta_z_law", 1.0, 30.0, n=600)]
        cases.append({
            "mass_case": m.case.number, "fuel_fraction": m.case.fuel_fraction,
            "half_model_mass_kg": round(m.modal.total_mass, 1), "x_cg_m": round(float(m.modal.cg[0]), 3),
            "modes_rad_s": [round(float(w), 3) for w in m.modal.omega[3:11]],
            "states_full": m.full.n_states, "states_reduced": m.reduced.model.n_states,
            "eta_z_peaks": [{"rad_s": round(w, 4), "gain_m_s2_per_rad": round(g, 1)} for w, g in peaks],
            "rfa_error_total": round(m.fit_error.total, 5), "rfa_load_error_total": round(m.load_fit_error.total, 5),
            "rom_error_max": round(max(m.rom_error.values()), 5), "rom_error_eta_z": round(m.rom_error["eta_z_law"], 5),
            "rom_error_by_output": {k: round(v, 5) for k, v in m.rom_error.items()},
            "unstable_poles": sorted(round(float(z.real), 4) for z in np.linalg.eigvals(m.full.A) if z.real > 0),
            "trim": {"alpha_deg": round(float(np.rad2deg(m.trim.alpha)), 3),
                     "elevator_deg": round(float(np.rad2deg(m.trim.elevator)), 3), "cl": round(m.trim.cl, 4),
                     "loads_1g": {k: round(float(v), 0) for k, v in zip(LOAD_NAMES, m.trim.loads_force_summation)}},
            "time_s": {k: round(v, 3) for k, v in m.timings.items()},
        })
    out = {"aircraft": cfg.name, "speed_m_s": round(ac.flight.speed, 3), "dynamic_pressure_pa": ac.flight.dynamic_pressure,
           "build_all_cases_s": round(wall, 2), "reduce_states": n_red, "cases": cases}
    path = Path(__file__).with_name("aero_results.json")
    path.write_text(json.dumps(out, indent=2) + "\n")
    print(f"{len(models)} mass cases, full + reduced, in {wall:.1f} s -> {path}")
    for c in cases:
        print(c["mass_case"], c["states_full"], c["states_reduced"], [p["rad_s"] for p in c["eta_z_peaks"]],
              c["rom_error_max"], c["rom_error_eta_z"], c["time_s"]["total"])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
