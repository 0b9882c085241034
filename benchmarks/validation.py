"""Regenerate docs/validation.md: flutter of public benchmark wings and the built-in aircraft's self-check.

    python benchmarks/validation.py            # writes docs/validation.md (about ten minutes)

Each case is solved on its tabulated GAFs by the k-method and the p-k method
(dzvload.aero.flutter), and on state spaces of rational fits of those GAFs (Eq. 10-12), against
the published flutter point. The built-in aircraft (configs/aircraft/bwb_fem.yaml) is checked
as `dzvload model build` checks it (dzvload.aero.verify).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
#: States of the shipped plants (`dzvload model build --reduce 40 --sas`).
REDUCE_STATES = 40
sys.path.insert(0, str(ROOT / "tests"))   # the Goland wing's beam model lives beside the tests

import plate2dof  # noqa: E402
from goland import dlm_gafs, goland_wing, strip_gafs  # noqa: E402
from hale import PUBLISHED as HALE_PUBLISHED  # noqa: E402
from hale import RHO as HALE_RHO  # noqa: E402
from hale import hale_strip_gafs, hale_wing  # noqa: E402
from swept15 import MKAERO_K, NASTRAN_INV_K, nastran_crossing, nastran_interpolation, swept_dlm_gafs, swept_wing  # noqa: E402
from swept15 import RHO as SWEPT_RHO  # noqa: E402

from dzvload.aero import coupled, rfa  # noqa: E402
from dzvload.aero.flutter import (  # noqa: E402
    TabulatedGaf,
    crossings,
    first_crossing,
    k_method,
    pk_method,
    state_space_loci,
)


def goland_gafs(method: str):
    """Mass, stiffness, tabulated k and GAFs of the Goland wing's first four clamped modes."""
    g = goland_wing(16)
    if method == "strip":
        ks = np.r_[0.0, np.geomspace(0.01, 2.5, 40)]
        q = strip_gafs(g, ks)
    else:
        ks = np.linspace(0.1, 1.2, 12)
        q = dlm_gafs(g, ks)
    return g.phi.T @ g.beam.mass() @ g.phi, g.phi.T @ g.beam.stiffness() @ g.phi, ks, q, g.b


def hale_gafs(n_modes: int = 10):
    """Mass, stiffness, tabulated k and strip-theory GAFs of the HALE wing's first clamped modes."""
    g = hale_wing(32, n_modes)
    ks = np.r_[0.0, np.geomspace(0.01, 2.5, 40)]
    return g.phi.T @ g.beam.mass() @ g.phi, g.phi.T @ g.beam.stiffness() @ g.phi, ks, hale_strip_gafs(g, ks), g.b


def swept_gafs(arm: str = "normal"):
    """Mass, stiffness, tabulated k and doublet-lattice GAFs of the swept wing's first three modes."""
    g = swept_wing(3)
    ks = np.r_[0.0, np.geomspace(0.01, 3.0, 40)]
    return g.phi.T @ g.mass @ g.phi, g.phi.T @ g.beam.stiffness() @ g.phi, ks, swept_dlm_gafs(g, ks, arm), g.b


def swept_nastran_rows(name: str, source: str, published):
    """The k-method on Nastran's own GAF table (three reduced frequencies, linear in k) at the
    reduced frequencies of its printed KE solution, with arms normal to the bar and streamwise."""
    g = swept_wing(3)
    m, k = g.phi.T @ g.mass @ g.phi, g.phi.T @ g.beam.stiffness() @ g.phi
    ks = 1.0 / np.asarray(NASTRAN_INV_K)
    rows = []
    for arm, what in (("normal", "arms normal to the bar (Nastran's SPLINE2)"), ("streamwise", "streamwise arms")):
        q = nastran_interpolation(swept_dlm_gafs(g, MKAERO_K, arm))
        pt = first_crossing(*k_method(m, k, q, ks, SWEPT_RHO, g.b), ks)
        rows.append((f"{name}: k-method on Nastran's GAF table and k values, {what}", pt.speed, pt.omega))
    v_pub, w_pub = published
    return [(label, source, v, w, v / v_pub - 1.0, w / w_pub - 1.0) for label, v, w in rows]


FITS = (("roger", 4), ("minimum-state", 6), ("minimum-state", 2))


def flutter_row(name, source, published, m, k, ks, q, b, rho, speeds, fits=FITS, with_k_method=True):
    """One table row per solution: speed, frequency and the error against the published point."""
    gaf = TabulatedGaf(ks, q)
    rows = []
    if with_k_method:
        kk = np.geomspace(float(ks.max()), max(float(ks[ks > 0].min()), 0.05), 400)
        kpt = first_crossing(*k_method(m, k, gaf, kk, rho, b), kk)
        rows.append((f"{name}: k-method on the GAFs", kpt.speed, kpt.omega))
    lo = pk_method(m, np.zeros_like(m), k, gaf, speeds, rho, b)
    pk = next(c for c in crossings(lo) if c.kind == "flutter")
    rows.append((f"{name}: p-k on the GAFs", pk.speed, pk.omega))
    n = m.shape[0]
    qc = np.concatenate([q, np.zeros((len(ks), n, 1))], axis=2)
    dc = np.r_[np.ones(n, bool), False]
    for kind, n_lag in fits:
        lags = rfa.default_lags(float(ks.max()), n_lag)
        fit = (rfa.roger_fit if kind == "roger" else rfa.minimum_state_fit)(ks, qc, lags, dc)

        def a_of(v, fit=fit):
            return coupled.modal_state_space(np.diag(m), np.zeros(n), np.diag(k), fit, 0.5 * rho * v * v, v, b)[0]

        ss = next(c for c in crossings(state_space_loci(a_of, speeds, lo)) if c.kind == "flutter")
        rows.append((f"{name}: state space, {kind} fit, {n_lag} lags", ss.speed, ss.omega))
    v_pub, w_pub = published
    return [(label, source, v, w, v / v_pub - 1.0, w / w_pub - 1.0) for label, v, w in rows]


#: The reduced frequencies of the packaged aircraft on the doublet lattice: its table with points between.
DLM_K = [0.0, 0.01, 0.02, 0.035, 0.05, 0.075, 0.1, 0.15, 0.2, 0.25, 0.3, 0.4, 0.5, 0.65, 0.8, 0.9, 1.0, 1.1,
         1.25, 1.5, 2.0, 2.5]
#: States of its plants (the nearest order without fast poles is taken).
DLM_REDUCE_STATES = 50


def bwb_rows(rfa_update: dict | None = None, reduce_states: int | None = None, aero_update: dict | None = None):
    """Every mass case of the packaged aircraft (its fit replaced by ``rfa_update``, its
    aerodynamics by ``aero_update``) as ``dzvload model build`` checks it: the full state
    space's response and flutter against the GAFs, and with ``reduce_states`` the response of
    the reduced model it writes."""
    import time

    from dzvload.aero import config as cfgmod
    from dzvload.aero.aircraft import build_aircraft
    from dzvload.aero.pipeline import build_case
    from dzvload.aero.verify import exact_response, flutter_comparison, response_errors, response_grid
    from dzvload.blas import single_thread

    cfg = cfgmod.load()
    if rfa_update:
        cfg = cfg.model_copy(update={"rfa": cfg.rfa.model_copy(update=rfa_update)})
    if aero_update:
        cfg = cfg.model_copy(update={"aero": cfg.aero.model_copy(update=aero_update)})
    ac = build_aircraft(cfg)
    out = []
    with single_thread():
        for case in cfg.mass_cases:
            t0 = time.perf_counter()
            m = build_case(ac, case, reduce_states)
            dt = time.perf_counter() - t0
            w = response_grid()
            exact = exact_response(ac, m, w)
            resp = response_errors(exact, w, m.full)
            red = response_errors(exact, w, m.reduced.model) if reduce_states else None
            wide = flutter_comparison(ac, m, speeds=np.linspace(100.0, 700.0, 61))
            pk, ss = wide.first("pk"), wide.first("state_space")
            out.append({"case": case.number, "resp": resp, "red": red, "pk": pk, "ss": ss, "km": wide.k_method,
                        "states": m.full.n_states, "time": dt,
                        "written": None if m.reduced is None else m.reduced.model.n_states})
    return ac, out


def _worst(resp: dict) -> str:
    w = max(resp, key=resp.get)
    return f"{resp[w]:.1%} ({w})"


def _flutter_cells(r: dict) -> str:
    pk, ss, km = r["pk"], r["ss"], r["km"]
    diff = "-" if pk is None or ss is None else f"{ss.speed / pk.speed - 1.0:+.1%}"
    return (f"{'-' if pk is None else f'{pk.speed:.0f}'} | {'-' if ss is None else f'{ss.speed:.0f}'} | {diff} | "
            f"{'-' if km is None else f'{km.speed:.0f}'}")


def main() -> None:
    speeds = np.linspace(20.0, 200.0, 181)
    table = flutter_row("Goland, strip theory", "Goland 1945, J. Appl. Mech. 12(4): 137 m/s, 70.7 rad/s (sea level)",
                        (137.0, 70.7), *goland_gafs("strip"), 1.225, speeds)
    table += flutter_row("Goland, doublet lattice 6 x 16", "SHARPy linear UVLM regression test: 166 m/s at rho 1.02",
                         (166.0, 70.0), *goland_gafs("dlm"), 1.02, speeds)
    table += flutter_row("HALE wing, strip theory, 10 modes",
                         "Patil, Hodges & Cesnik 2001, J. Aircraft 38(1): 32.21 m/s, 22.61 rad/s (20 km)",
                         HALE_PUBLISHED, *hale_gafs(10), HALE_RHO, np.linspace(5.0, 60.0, 111),
                         fits=(("roger", 6), ("roger", 10), ("minimum-state", 8)))
    swept = "15-deg swept wing (NASA TN D-1824), doublet lattice 6 x 4, Mach 0.45"
    swept_ref = "MSC Nastran test problem PT145, KE method: 152.5 m/s, 880.4 rad/s"
    table += swept_nastran_rows(swept, swept_ref, nastran_crossing())
    table += flutter_row(swept, swept_ref, nastran_crossing(), *swept_gafs(), SWEPT_RHO, speeds,
                         fits=(("roger", 4), ("roger", 6), ("minimum-state", 6)))
    plate = plate2dof.plate()
    plate_rho, plate_v, plate_w = plate2dof.nastran_crossing()
    plate_ks = np.r_[0.0, np.geomspace(0.01, 2.5, 40)]
    table += flutter_row("Rigid plate on pitch and plunge springs, doublet lattice 5 x 20, Mach 0.5",
                         f"pyNastran's 2_mode_flutter deck, MSC Nastran 2005 PKNL: {plate_v:.1f} m/s, {plate_w:.1f} rad/s "
                         f"at {plate_rho:.3f} kg/m^3", (plate_v, plate_w),
                         *plate.modal, plate_ks,
                         plate2dof.plate_dlm_gafs(plate, plate_ks), plate.b, plate_rho, np.linspace(20.0, 250.0, 231),
                         fits=(("roger", 4), ("roger", 6), ("minimum-state", 4), ("minimum-state", 2)),
                         with_k_method=False)
    ac, bwb = bwb_rows(reduce_states=REDUCE_STATES)
    _, ms = bwb_rows({"method": "minimum_state", "n_lag": 8})
    _, dl = bwb_rows({"rigid_body_weights": True}, DLM_REDUCE_STATES, {"method": "dlm", "k": DLM_K})
    _, dl_plain = bwb_rows(None, DLM_REDUCE_STATES, {"method": "dlm", "k": DLM_K})
    lines = [
        "# Validation",
        "",
        "Regenerated by `python benchmarks/validation.py`; every number below comes from that run.",
        "",
        "## Flutter of public benchmark wings",
        "",
        "The Goland wing (semispan 6.096 m, chord 1.8288 m, elastic axis 33 % and CG 43 % chord,",
        "35.71 kg/m, EI 9.77e6 N m^2, GJ 0.987e6 N m^2; the beam model in `tests/goland.py`), its first",
        "four clamped modes, GAFs tabulated in k. The k-method and the p-k method solve the tabulated",
        "GAFs (splines in k); the state spaces carry a rational fit of the same table (Eq. 10-12)",
        "and are solved by their eigenvalues at each speed. No structural damping.",
        "",
        "The HALE wing of Patil, Hodges & Cesnik (2001; semispan 16 m, chord 1 m, elastic axis and CG",
        "at mid-chord, 0.75 kg/m, 0.1 kg m, GJ 1e4, flatwise EI 2e4, chordwise EI 4e6 N m^2, 20 km,",
        "0.0889 kg/m^3; the beam model in `tests/hale.py`): a slender wing whose flutter couples the",
        "second bending mode with torsion, with its first ten clamped modes (the beam modes within",
        "0.02 % of the closed forms, `tests/test_aero_flutter.py`). Their aerodynamics is Peters'",
        "finite-state inflow, ours Theodorsen's.",
        "",
        "The 15-degree swept wing of NASA TN D-1824 (model D: an aluminium plate of 5.525 in semispan",
        "and 2.0706 in streamwise chord) as MSC Nastran's test problem PT145 models it: ten bars along",
        "the mid-chord line with the torsional inertia lumped at the grids, 6 x 4 doublet-lattice boxes,",
        "Mach 0.45, 1.183 kg/m^3 (the deck `models/aero/pt145.bdf` and MSC Nastran 2020's output",
        "`models/aero/pt145.f06` are in the BSD-3-licensed pyNastran repository; the model, converted",
        "to SI, in `tests/swept15.py`). Its first five modes equal Nastran's to 1e-6 (39.96, 236.41,",
        "250.44, 701.40 and 703.42 Hz). The reference is the zero of Nastran's printed KE damping,",
        "interpolated between its rows; Nastran computes the GAFs at k = 0.001, 0.1 and 0.2 only and",
        "interpolates them linearly in k, and its beam spline carries the boxes on arms normal to the",
        "bar. The first two rows repeat exactly that (dzvload's doublet lattice, `panelaero`); the",
        "others use GAFs computed at each of 41 reduced frequencies.",
        "",
        "A rigid flat plate (chord 1 m, span 10 m, 280 kg, lumped at the grids of its 3 x 28 shell",
        "elements) on a plunge and a pitch spring of 1e5 N/m and 1e5 N m/rad at the leading edge's",
        "root, one isolated doublet-lattice panel of 5 chordwise x 20 spanwise boxes, Mach 0.5: the",
        "deck `models/aero/2_mode_flutter/0012_flutter.bdf` and MSC Nastran 2005r2's output",
        "`0012_flutter.f06` in the BSD-3-licensed pyNastran repository (the model in",
        "`tests/plate2dof.py`). Its two modes equal Nastran's to 1e-6 (16.758 and 66.779 rad/s).",
        "Nastran's PKNL solution follows a Mach 0.5 line through 98 (density, speed) pairs; the",
        "reference is the zero of its printed damping, interpolated between its rows (0.404 and",
        "0.422 kg/m^3), and dzvload solves the p-k method at that density over speed. The flutter",
        "couples the two modes, which the k-method's V-g curve meets where its speed turns back",
        "(146.5 m/s at k = 0.129, 146.1 m/s at 0.122): it has no crossing with increasing speed",
        "there, so it has no row.",
        "",
        "| solution | reference | speed [m/s] | frequency [rad/s] | speed error | frequency error |",
        "|---|---|---|---|---|---|",
    ]
    for label, source, v, w, dv, dw in table:
        lines.append(f"| {label} | {source} | {v:.1f} | {w:.2f} | {dv:+.1%} | {dw:+.1%} |")
    lines += [
        "",
        "The p-k and k-methods agree to 0.1 % at the flutter point, where both are exact. A state",
        "space is as good as its fit: on the strip-theory table (41 reduced frequencies up to 2.5)",
        "Roger's fit and a 6-lag minimum-state fit stay within 2 % of the p-k solution and a 2-lag",
        "minimum-state fit misses by 21 %; the doublet-lattice table (12 reduced frequencies from",
        "0.1 to 1.2, smoother) is fitted well even with 2 lags (`tests/test_aero_flutter.py` holds",
        "the strip-theory figures as tests). On the HALE wing with ten modes Roger's fit stays within",
        "1 % of the p-k solution, and the minimum-state fit, good with the Goland wing's four modes,",
        "flutters about a quarter below it (with six modes it holds, `tests/test_aero_flutter.py`):",
        "the fit a `dzvload model build` uses is checked against its own GAFs for that reason.",
        "",
        "On the swept wing, with Nastran's GAF table and spline, every one of its 18 printed KE",
        "roots (k from 0.1 to 0.2, three modes) is reproduced within 0.5 % in speed and frequency",
        "and 0.003 in damping, and the flutter point within 0.3 % (`tests/test_aero_flutter.py`).",
        "Streamwise arms, the strip model's convention and dzvload's default, put it 2.7 % lower:",
        "on a swept axis the normal arm's streamwise slope also carries the twist gradient. GAFs",
        "computed at every reduced frequency instead of Nastran's three move it up by 0.8 %.",
        "",
        "On the plate, dzvload flutters 1.9 % below Nastran's speed at 5.7 % lower frequency. At",
        "Nastran's first point (0.0179 kg/m^3, 152.4 m/s) both frequencies agree within 0.12 % and the",
        "plunge mode's decay rate within 0.7 %, but the pitch mode decays 20 % faster than Nastran's",
        "(`tests/test_aero_flutter.py`): the doublet lattice's damping in pitch about the leading",
        "edge differs. dzvload's is 1.08 times Theodorsen's incompressible two-dimensional value at",
        "that k (1.03 times at Mach 0); moving the boxes' displacement or force points within a box",
        "does not explain the difference. The cause is not found.",
        "",
        "Not yet here: the BAH wing (its structural data, the GENEL flexibility matrix of the",
        "Nastran Aeroelastic User's Guide example HA145B, is in no public repository this project",
        "found) and the AGARD 445.6 wing (its plate modes would be needed as modal files).",
        "",
        "## The built-in aircraft against its own GAFs",
        "",
        f"`configs/aircraft/bwb_fem.yaml` (strip theory, Roger's fit with {ac.config.rfa.n_lag} lags per column,",
        f"{ac.config.modes.n_elastic} elastic modes: {bwb[0]['states']} states), as `dzvload model build` checks it",
        "(`dzvload.aero.verify`): the elevator response of the eta_z law and the six wing-root loads from",
        "0.1 to 30 rad/s against the response solved from GAFs computed at each frequency (no fit),",
        "as the largest difference over frequency in parts of the response's peak, for the full state",
        f"space and for the plant of at most {REDUCE_STATES} states the build writes (the elastic modes above",
        "150 rad/s residualised, then a balanced singular perturbation of every state but the flight",
        "mechanics: the fit's and the reduction's errors together); and",
        "flutter by the p-k method on the GAFs against the full state space, from 100 to 700 m/s at",
        "the flight point's density and Mach (the flight speed is 250.8 m/s; no flutter below 1.6",
        "times it). These are the shipped plants (`builtin: bwb_fem`).",
        "",
        "| mass case | full: response error (worst output) | written plant: states | response error | "
        "p-k flutter [m/s] | state space [m/s] | difference | k-method [m/s] | build [s] |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in bwb:
        lines.append(f"| {r['case']} | {_worst(r['resp'])} | {r['written']} | {_worst(r['red'])} | {_flutter_cells(r)} | "
                     f"{r['time']:.0f} |")
    lines += [
        "",
        "(build: modes, trim, GAFs, fit, state space and reduction, one BLAS thread.) The same aircraft",
        "with a minimum-state fit of 8 lags (a few lag roots shared by all columns):",
        "",
        "| mass case | response error (worst output) | Mx response error | p-k flutter [m/s] | state space [m/s] | difference | k-method [m/s] |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in ms:
        lines.append(f"| {r['case']} | {_worst(r['resp'])} | {r['resp']['Mx']:.1%} | {_flutter_cells(r)} |")
    lines += [
        "",
        "The minimum-state fit's overall error is below 1 %, yet its state space's responses differ",
        "from the GAFs' by tens of percent of their peaks: the overall error is dominated by the large",
        "rigid-body entries, while the elevator column and the elastic block, which set the wing",
        "modes' forcing and damping, are fitted to 100 % and more of some entries (on mass case 4,",
        "eta_z law: the elevator column's fit alone gave 37 % of the 53 %, the elastic block's 20 %).",
        "More lags (16, 24), more reduced frequencies, diagonal or structural weights and separate",
        "lags for the elevator column each moved the errors between outputs without bringing all",
        "below 10 %. Roger's fit gives every GAF column its own lag terms and passes the 5 % check;",
        "its full model (repeated lag roots: an ill-conditioned eigenvector basis, so frequency",
        "responses go through one Schur decomposition) costs most of the build time in the",
        "balanced reduction.",
        "",
        "### The same aircraft on the doublet lattice (not yet its default)",
        "",
        "`aero: {method: dlm}` (12 chordwise boxes per strip, the 1 g trim from the same doublet lattice),",
        f"{len(DLM_K)} reduced frequencies (the table above with points between), Roger's fit of 12 lags",
        f"with `rfa: {{rigid_body_weights: true}}`, and plants of about {DLM_REDUCE_STATES} states",
        f"(`dzvload model build --reduce {DLM_REDUCE_STATES} --sas`). The structure is not retuned for these",
        "aerodynamics: mass case 4's open-loop eta_z-law peaks sit at 4.7 and 12.2 rad/s, not at",
        "the paper's 5.94 and 12.58.",
        "",
        "| mass case | full: response error (worst output) | written plant: states | response error | "
        "p-k flutter [m/s] | state space [m/s] | difference | k-method [m/s] | build [s] |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in dl:
        lines.append(f"| {r['case']} | {_worst(r['resp'])} | {r['written']} | {_worst(r['red'])} | {_flutter_cells(r)} | "
                     f"{r['time']:.0f} |")
    lines += [
        "",
        "(The first build computes the doublet lattice's influence matrices at every tabulated k;",
        "the others reuse them.) Without the rigid-body weights the same state spaces miss:",
        "",
        "| mass case | full: response error (worst output) | Fz | written plant: response error |",
        "|---|---|---|---|",
    ]
    for r in dl_plain:
        lines.append(f"| {r['case']} | {_worst(r['resp'])} | {r['resp']['Fz']:.1%} | {_worst(r['red'])} |")
    lines += [
        "",
        "On the doublet lattice this aircraft is near neutral static stability (its slowest poles",
        "an unstable oscillation of about 0.08 rad/s), so its open-loop response below about",
        "0.6 rad/s is large and turns a fraction of a per cent of error in the rigid-body columns'",
        "small-k terms (the lift and moment of a plunge velocity, the pitch damping) into tens of",
        "per cent of the loads. Weighed like the elastic columns those terms are fitted to a",
        "fraction of their size; `rfa.rigid_body_weights` fits them to about the same relative",
        "accuracy at every small k (`dzvload.aero.rfa.rigid_body_weights`). On the strip model it",
        "is off: there it left mass cases 1-3 no balanced order within four of 40 without a pole",
        "above 400 1/s.",
        "",
        "The k-method orders its branches by frequency at each k and does not track modes; on the",
        "free aircraft, where the first wing mode couples with the rigid-body pitch, it can miss",
        "a crossing (mass case 7 above). The p-k method tracks each mode.",
        "",
    ]
    (ROOT / "docs" / "validation.md").write_text("\n".join(lines), encoding="utf-8")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
