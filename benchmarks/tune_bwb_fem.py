"""Tune the outer wing of bwb_fem.yaml so that mass case 4's eta_z-law response with the SAS in the
loop (pilot -> eta_z_law, the plant of the study with the SAS gains designed on it) peaks at 5.94 and
12.58 rad/s (Fig. 7 of the paper: the "original aircraft" of the paper is the SAS aircraft, section 5).
Tunes physical inputs, never outputs:

* a factor on the outer wing's mass per length, box structure and non-structural mass together
  (both stations' ``mass`` and ``i_torsion``; the fuel tanks are not changed): it sets the first
  wing mode, which the aerodynamics stiffens much more than the structure does (on the doublet
  lattice the first peak moves by 0.1 % for 30 % more EI_out and by 12 % for 30 % less mass), so
  that the bending stiffness cannot place it;
* a factor on the outer wing's out-of-plane bending stiffness (both stations): it sets the second
  wing mode.

The centre-body box's EI_out is not tuned here; it sets the third peak (about 23 rad/s, a mode with
centre-body bending), which at x2.57 of the initial estimate was larger than the first peak (unlike
Fig. 7); the file has x1.54, where the two dominant closed-loop peaks are the targets.

Each iteration rebuilds mass case 4 (full model and the reduced plant of ``--reduce`` states, by
default the description's ``reduce_states``, by balanced singular perturbation, as ``dzvload model
build --reduce N --sas`` writes it), designs its
SAS (dzvload.models.laws.design_sas_gains_full) and finds the closed loop's peaks, each tracked in
its own window ([3, 9] and [9, 18] rad/s, the highest local maximum inside). Newton on (log mass
factor, log stiffness factor), finite-difference Jacobian, steps limited (the doublet lattice's
influence matrices depend on the geometry only, which the tuning does not change: dzvload.aero.dlm
keeps them). At the end the open-loop peaks, the aeroelastic poles and the closed loop's dominant peaks are
printed. Exit code 1 when it does not converge.

Usage: python benchmarks/tune_bwb_fem.py [--config FILE] [--case 4] [--reduce N] [--tol 1e-3]
Prints the station values to copy into bwb_fem.yaml (or the FILE given, a variant of it).
"""

from __future__ import annotations

import argparse
import copy

import numpy as np
import yaml

from dzvload.aero import config
from dzvload.aero.aircraft import build_aircraft
from dzvload.aero.pipeline import build_case
from dzvload.models.laws import design_sas_gains_full, sas_closed_loop
from dzvload.models.statespace import response_peaks

TARGET = np.array([5.94, 12.58])
REDUCE_METHOD = "spa"                        # the shipped plants (dzvload/data/aircraft/bwb_fem)
WINDOWS = ((3.0, 9.0), (9.0, 18.0))


def configured(raw: dict, mass_scale: float, ei_scale: float) -> dict:
    """The aircraft with the outer wing's mass per length (and torsional inertia) scaled by
    ``mass_scale`` and its EI_out by ``ei_scale``."""
    d = copy.deepcopy(raw)
    wing = next(c for c in d["components"] if c["name"] == "wing")
    for st in wing["stations"]:
        st["mass"] = float(st["mass"]) * mass_scale
        st["i_torsion"] = float(st["i_torsion"]) * mass_scale
        st["ei_out"] = float(st["ei_out"]) * ei_scale
    return d


def analyse(raw: dict, case: int = 4, reduce_states: int | None = None) -> dict:
    """Mass case ``case``: the study's plant, its SAS and the closed loop's eta_z-law peaks."""
    cfg = config.parse(raw)
    m = build_case(build_aircraft(cfg), [c for c in cfg.mass_cases if c.number == case][0],
                   reduce_states or cfg.reduce_states, REDUCE_METHOD)
    plant = m.reduced.model
    gains = design_sas_gains_full(plant)
    loop = sas_closed_loop(plant, gains)
    return {"model": m, "gains": gains, "peaks": eta_z_peaks(loop), "open_peaks": eta_z_peaks(m.full), "loop": loop}


def eta_z_peaks(plant):
    """(omega [rad/s], |G| [(m/s^2)/rad]) of the resonances from the plant's input to eta_z_law in 1-30 rad/s."""
    return [(w, 10 ** (db / 20)) for w, db in response_peaks(plant, plant.inputs[0], "eta_z_law", 1.0, 30.0, n=600)]


def tracked(an: dict) -> np.ndarray:
    out = []
    for lo, hi in WINDOWS:
        inside = [p for p in an["peaks"] if lo < p[0] < hi]
        if not inside:
            raise SystemExit(f"no closed-loop eta_z-law peak in [{lo}, {hi}] rad/s")
        out.append(max(inside, key=lambda p: p[1])[0])
    return np.array(out)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=None, help="aircraft YAML (default: the packaged bwb_fem.yaml)")
    ap.add_argument("--case", type=int, default=4)
    ap.add_argument("--reduce", type=int, default=None,
                    help="states of the plant (dzvload model build --reduce; default: the description's reduce_states)")
    ap.add_argument("--tol", type=float, default=1e-3, help="relative tolerance on both peaks (the SAS redesign "
                    "of every evaluation makes the peaks move by ~1e-3 from step to step below that)")
    args = ap.parse_args(argv)
    raw = yaml.safe_load(open(args.config or config.default_config_path()))
    x = np.zeros(2)                          # log mass factor, log EI_out factor
    h = 0.01
    for it in range(12):
        an = analyse(configured(raw, *np.exp(x)), args.case, args.reduce)
        w = tracked(an)
        r = np.log(TARGET / w)
        print(f"iter {it}: mass x{np.exp(x[0]):.5f}, EI_out x{np.exp(x[1]):.5f}; closed-loop peaks {np.round(w, 4)}",
              flush=True)
        if np.max(np.abs(r)) < args.tol:
            break
        jac = np.column_stack([np.log(tracked(analyse(configured(raw, *np.exp(x + h * e)), args.case, args.reduce)) / w) / h
                               for e in np.eye(2)])
        step = np.linalg.solve(jac, r)
        step *= min(1.0, 0.5 / max(np.max(np.abs(step)), 1e-12))
        x = x + step
    else:
        print("not converged")
        return 1
    d = configured(raw, *np.exp(x))
    print(f"\nouter-wing mass x{np.exp(x[0]):.6f}, EI_out x{np.exp(x[1]):.6f} of the current file")
    for st in next(c for c in d["components"] if c["name"] == "wing")["stations"]:
        print(f"  wing station at {st['axis']}: ei_out: {st['ei_out']:.4e}, mass: {st['mass']:.2f}, "
              f"i_torsion: {st['i_torsion']:.4e}")
    m = an["model"]
    print("SAS gains:", {k: round(v, 6) for k, v in an["gains"].items()})
    print("aeroelastic poles (omega, zeta) up to 30 rad/s:",
          sorted((round(abs(p), 3), round(-p.real / abs(p), 3)) for p in np.linalg.eigvals(m.full.A)
                 if p.imag > 0.5 and abs(p) < 30))
    print("open-loop eta_z-law peaks of the full model (omega, |G|):", [(round(a, 3), round(b, 1)) for a, b in an["open_peaks"]])
    print("closed-loop eta_z-law peaks (omega, |G|):", [(round(a, 3), round(b, 1)) for a, b in an["peaks"]])
    top = sorted(p[0] for p in sorted(an["peaks"], key=lambda p: -p[1])[:2])
    print("two dominant closed-loop peaks:", np.round(top, 4),
          "(the targets)" if np.allclose(top, TARGET, rtol=5e-3) else "(NOT the targets)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
