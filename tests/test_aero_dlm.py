"""Doublet-lattice GAFs (dzvload.aero.dlm, panelaero) against closed forms, Theodorsen and published flutter.

Every check compares with a value obtained another way: Helmbold's and Prandtl's lifting-line
lift slopes, Jones' edge-corrected elliptic wing, Theodorsen's 2-D section (strip theory),
the explicitly mirrored full-span lattice, exact rigid-body and cantilever kinematics, the
strip model's planform areas and a UVLM flutter speed of the Goland wing.
"""

import dataclasses
import json
import sys

import numpy as np
import pytest

from dzvload.aero import config as cfgmod
from dzvload.aero import dlm
from dzvload.aero.aircraft import build_aircraft
from dzvload.aero.beam import BeamElement, BeamModel
from dzvload.aero.flutter import first_crossing, k_method
from dzvload.aero.strip import section_matrix
from dzvload.errors import InputError


def _lift_slope(mesh, k_per_m=0.0):
    """Wing lift coefficient per rad of uniform angle of attack (reference: the mesh area)."""
    aic = dlm.SymmetricAic(mesh, 0.0)
    cp = aic.pressure(k_per_m, np.ones(mesh.n))
    return complex((mesh.area * cp).sum() / mesh.area.sum())


def _prandtl_rectangular(aspect_ratio, n=120):
    """Prandtl's lifting line for a flat rectangular wing (section slope 2 pi), Fourier collocation."""
    th = (np.arange(1, n + 1) - 0.5) * np.pi / (2 * n)
    odd = 2 * np.arange(n) + 1
    mu = 2 * np.pi / (4 * aspect_ratio)
    a = np.linalg.solve(np.sin(np.outer(th, odd)) * (mu * odd[None, :] + np.sin(th)[:, None]), mu * np.sin(th))
    return np.pi * aspect_ratio * a[0]


def test_steady_lift_slope_of_a_high_aspect_ratio_rectangular_wing():
    """AR 20 flat plate, 6 x 40 boxes per half: CL_alpha = 5.45/rad (k -> 0).

    Helmbold (DATCOM 4.1.3.2, as used by the strip model): 5.686 (DLM 4.2 % lower);
    Prandtl's lifting line for the rectangular planform: 5.544 (DLM 1.7 % lower, the
    lifting-surface correction of order 1/AR).
    """
    ar = 20.0
    mesh = dlm.rectangular_mesh(ar / 2, 1.0, 6, 40, spacing="cosine")
    cla = _lift_slope(mesh).real
    assert cla == pytest.approx(2 * np.pi * ar / (2 + np.sqrt(ar * ar + 4)), rel=0.05)   # Helmbold
    assert cla == pytest.approx(_prandtl_rectangular(ar), rel=0.025)
    assert cla < _prandtl_rectangular(ar)
    # the oscillatory kernel tends to the steady vortex lattice as k -> 0
    assert abs(_lift_slope(mesh, 1e-5) - cla) < 1e-3 * cla


def test_steady_lift_slope_of_an_elliptic_wing():
    """AR 20 elliptic planform (straight quarter-chord line), 8 x 40 boxes per half: 5.657/rad.

    Lifting line (exact for the elliptic loading): 2 pi A / (A + 2) = 5.712; Jones' edge
    correction 2 pi A / (E A + 2), E = semi-perimeter / span (R. T. Jones, NACA TN 817,
    1941): 5.674.
    """
    ar, s, nc, ns = 20.0, 1.0, 8, 40
    c0 = 8 * s / (np.pi * ar)
    ys = s * np.sin(np.linspace(0.0, 0.5 * np.pi, ns + 1))
    c = c0 * np.sqrt(np.clip(1 - (ys / s) ** 2, 0.0, None))
    edges = np.linspace(0.0, 1.0, nc + 1)
    corners = np.concatenate([dlm.strip_boxes([-0.25 * c[i], ys[i], 0.0], [-0.25 * c[i + 1], ys[i + 1], 0.0],
                                              c[i], c[i + 1], edges, 1) for i in range(ns)])
    n = len(corners)
    mesh = dlm.PanelMesh(corners, np.repeat(np.arange(ns), nc), np.full(n, -1), np.zeros(n), np.full((n, 2, 3), np.nan))
    cla = _lift_slope(mesh).real
    # semi-perimeter of the ellipse (Ramanujan), semi-axes s and c0/2
    a, b = s, 0.5 * c0
    h = ((a - b) / (a + b)) ** 2
    e_jones = np.pi * (a + b) * (1 + 3 * h / (10 + np.sqrt(4 - 3 * h))) / 2 / (2 * s)
    assert cla == pytest.approx(2 * np.pi * ar / (ar + 2), rel=0.02)
    assert cla == pytest.approx(2 * np.pi * ar / (e_jones * ar + 2), rel=0.01)


def test_mirrored_half_model_equals_the_full_span_lattice():
    half = dlm.rectangular_mesh(3.0, 1.0, 4, 6)
    c = half.corners
    left = c[:, [3, 2, 1, 0]] * np.array([1.0, -1.0, 1.0])   # mirror, still defined left to right
    full = dataclasses.replace(half, corners=np.concatenate([c, left]), strip=np.r_[half.strip, half.strip],
                               element=np.r_[half.element, half.element], flap=np.r_[half.flap, half.flap],
                               hinge=np.concatenate([half.hinge, half.hinge]))
    sym = dlm.SymmetricAic(half, 0.5)
    ful = dlm.SymmetricAic(full, 0.5, symmetric=False)
    rng = np.random.default_rng(1)
    w = rng.standard_normal(half.n) + 1j * rng.standard_normal(half.n)
    for k in (0.0, 0.8):
        cp_sym = sym.pressure(k, w)
        cp_full = ful.pressure(k, np.r_[w, w])
        assert np.allclose(cp_sym, cp_full[:half.n], rtol=1e-9, atol=1e-12)
        assert np.allclose(cp_full[:half.n], cp_full[half.n:], rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("k", [0.1, 0.3, 0.5, 1.0])
def test_section_loads_at_midspan_match_theodorsen_for_aspect_ratio_20(k):
    """Root strip (midspan of the full wing) of an AR 20 rectangular wing, 6 x 24 boxes per half.

    Heave and pitch about the quarter chord, k = omega b / V: lift within 4 % of
    Theodorsen's (measured 0.3-2.9 %), moment about the quarter chord within 3 % of
    |L| c (measured <= 2.5 %: a centre-of-pressure offset of a few per cent of chord).
    """
    c, b = 1.0, 0.5
    mesh = dlm.rectangular_mesh(10.0, c, 6, 24)
    aic = dlm.SymmetricAic(mesh, 0.0)
    pj, pk = mesh.collocation, mesh.force_point
    root = mesh.strip == 0
    kpm = k / b
    x_ref = 0.25 * c
    w = np.column_stack([-1j * kpm * np.ones(mesh.n),                         # heave 1 m up
                         1.0 - 1j * kpm * (-(pj[:, 0] - x_ref))])              # pitch 1 rad nose up
    cp = aic.pressure(kpm, w)
    lift = (cp[root] * mesh.chord[root, None]).sum(axis=0)                     # L / q per unit span
    moment = (-(pk[root, 0] - x_ref)[:, None] * cp[root] * mesh.chord[root, None]).sum(axis=0)
    sm = section_matrix(k, -0.5)                                               # L/(rho V^2 b), M/(rho V^2 b^2)
    lift_ref = 2.0 * b * np.array([sm[0, 0] / b, sm[0, 1]])                    # rho V^2 = 2 q
    moment_ref = 2.0 * b * b * np.array([sm[1, 0] / b, sm[1, 1]])
    assert np.all(np.abs(lift - lift_ref) < 0.04 * np.abs(lift_ref))
    assert np.all(np.abs(moment - moment_ref) < 0.03 * np.abs(lift_ref) * c)


def test_goland_wing_flutter_with_doublet_lattice():
    """Goland wing (data as in test_aero_strip), 6 x 16 boxes, k-method on GAFs splined in k.

    At rho = 1.02 kg/m^3 the linear UVLM of SHARPy gives 166 m/s (its regression test
    tests/linear/goland_wing/test_goland_flutter.py, flutter_ref_speed = 166); the DLM here
    gives 166 m/s at 70.6 rad/s. At sea level (1.225 kg/m^3) 154 m/s: the 3-D lift loss of
    the AR 6.7 wing puts flutter above the 2-D strip-theory 137 m/s.
    """
    import scipy.interpolate
    from goland import dlm_gafs, goland_wing

    g = goland_wing(16)
    bm, phi, b = g.beam, g.phi, g.b
    k_tab = np.linspace(0.2, 1.0, 9)
    q_tab = dlm_gafs(g, k_tab)
    spline = scipy.interpolate.CubicSpline(k_tab, q_tab, axis=0)
    ks = np.geomspace(1.0, 0.2, 160)
    mass, stiff = phi.T @ bm.mass() @ phi, phi.T @ bm.stiffness() @ phi
    fp = first_crossing(*k_method(mass, stiff, spline, ks, 1.02, b), ks)
    assert fp.speed == pytest.approx(166.0, rel=0.03)
    assert fp.omega == pytest.approx(70.0, rel=0.03)
    sea = first_crossing(*k_method(mass, stiff, spline, ks, 1.225, b), ks)
    assert sea.speed > 1.05 * 137.0


def test_beam_spline_is_exact_for_rigid_motion_and_a_cantilever_tip_load():
    length, n, ei = 4.0, 4, 2.0e6
    ys = np.linspace(0, length, n + 1)
    nodes = np.column_stack([np.full(n + 1, 0.3), ys, np.zeros(n + 1)])
    bm = BeamModel(nodes, [BeamElement((i, i + 1), np.array([0, 0, 1.0]), 1e9, 1e6, ei, 1e8) for i in range(n)])
    mesh = dlm.rectangular_mesh(length, 1.0, 3, 2 * n)
    elem = mesh.strip // 2
    for pts in (mesh.collocation, mesh.force_point):
        g = dlm.beam_spline(bm, elem, pts, mesh.normal)
        heave = np.zeros(bm.n_dof)
        heave[2::6] = 1.0
        pitch = np.zeros(bm.n_dof)                 # 1 rad nose up about y through x = 0.3
        pitch[4::6] = 1.0
        pitch[2::6] = 0.0
        assert np.allclose(g[:, 0] @ heave, 1.0) and np.allclose(g[:, 1] @ heave, 0.0)
        assert np.allclose(g[:, 1] @ pitch, 1.0)
        assert np.allclose(g[:, 0] @ pitch, -(pts[:, 0] - 0.3))
        # tip load P on a cantilever: w = P y^2 (3 L - y) / (6 EI), a cubic the Hermite element reproduces
        p = 1000.0
        u = np.zeros(bm.n_dof)
        u[2::6] = p * ys**2 * (3 * length - ys) / (6 * ei)
        u[3::6] = p * ys * (2 * length - ys) / (2 * ei)          # rx = dw/dy
        y = pts[:, 1]
        assert np.allclose(g[:, 0] @ u, p * y**2 * (3 * length - y) / (6 * ei), rtol=1e-12, atol=1e-15)


def test_bwb_mesh_covers_the_strip_planform_and_the_elevator():
    cfg = cfgmod.load()
    ac = build_aircraft(cfg)
    mesh = dlm.aircraft_mesh(ac, 6, 2)
    per_strip = np.bincount(mesh.strip, weights=mesh.area, minlength=ac.strips.n)
    assert np.allclose(per_strip, ac.strips.area, rtol=1e-9)
    assert np.all(mesh.normal[:, 2] > 0.9)
    elev = cfg.controls["elevator"]
    on = (ac.strips.flap_fraction > 0)
    assert mesh.area[mesh.flap > 0].sum() == pytest.approx(elev.chord_fraction * ac.strips.area[on].sum(), rel=1e-9)
    # the hinge line lies at 1 - chord_fraction of the local chord (stations of the YAML)
    comp = next(c for c in cfg.components if c.name == elev.component)
    sa, sb = comp.stations[0], comp.stations[1]
    f = comp.lifting.axis_chord_fraction
    for i in np.flatnonzero(mesh.flap > 0):
        for end in mesh.hinge[i]:
            t = (end[1] - sa.axis[1]) / (sb.axis[1] - sa.axis[1])
            chord = sa.chord + t * (sb.chord - sa.chord)
            x_le = sa.axis[0] + t * (sb.axis[0] - sa.axis[0]) - f * chord
            assert end[0] == pytest.approx(x_le + (1 - elev.chord_fraction) * chord, rel=1e-12)
    with pytest.raises(InputError, match="aero.dlm_panels"):
        dlm.aircraft_mesh(ac, 1, 1)


def test_influence_matrices_are_kept_across_mass_and_stiffness_changes_not_across_mach():
    """Two aircraft that differ only in a stiffness share their influence matrices (a tuning
    loop, a second command in one process); another Mach number gets its own, and a fresh set
    gives the same pressures bit for bit."""
    import copy

    import yaml

    raw = yaml.safe_load(open(cfgmod.default_config_path()))
    stiffer, faster = copy.deepcopy(raw), copy.deepcopy(raw)
    for st in next(c for c in stiffer["components"] if c["name"] == "wing")["stations"]:
        st["ei_out"] = 2.0 * float(st["ei_out"])
    faster["flight"]["mach"] = 0.80
    a = dlm.dlm_model(build_aircraft(cfgmod.parse(raw))).aic
    assert dlm.dlm_model(build_aircraft(cfgmod.parse(stiffer))).aic is a
    b = dlm.dlm_model(build_aircraft(cfgmod.parse(faster))).aic
    assert b is not a and b.mach == 0.80 and a.mach == raw["flight"]["mach"]
    w = np.ones(a.mesh.n)
    fresh = dlm.SymmetricAic(a.mesh, a.mach, a.kernel)
    assert np.array_equal(fresh.pressure(0.03, w), a.pressure(0.03, w))


def test_flap_normalwash_is_a_rotation_about_the_hinge_line():
    """Unswept hinge at 75 % chord: w = beta (1 + i k (x - x_h)) aft of it, 0 ahead (thin-aerofoil flap)."""
    mesh = dlm.rectangular_mesh(2.0, 1.0, 4, 2)
    aft = mesh.collocation[:, 0] > 0.75
    hinge = np.full((mesh.n, 2, 3), np.nan)
    hinge[aft] = [[0.75, 0.0, 0.0], [0.75, 1.0, 0.0]]
    mesh = dataclasses.replace(mesh, flap=aft.astype(float), hinge=hinge)
    w = dlm.flap_normalwash(mesh, 0.4)
    assert np.allclose(w[~aft], 0.0)
    assert np.allclose(w[aft], 1.0 + 0.4j * (mesh.collocation[aft, 0] - 0.75))


def test_missing_panelaero_is_an_input_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "panelaero", None)
    with pytest.raises(InputError, match="aero.method.*panelaero"):
        dlm.SymmetricAic(dlm.rectangular_mesh(1.0, 1.0, 2, 2), 0.0)


def test_aero_method_and_panels_in_the_yaml():
    import yaml

    raw = yaml.safe_load(open(cfgmod.default_config_path()))
    assert cfgmod.parse(raw).aero.method == "strip"
    raw["aero"].update(method="dlm", dlm_panels=[8, 2])
    cfg = cfgmod.parse(raw)
    assert cfg.aero.method == "dlm" and cfg.aero.dlm_panels == (8, 2) and cfg.aero.dlm_kernel == "parabolic"
    raw["aero"]["dlm_panels"] = [0, 1]
    with pytest.raises(InputError, match=r"aero\.dlm_panels"):
        cfgmod.parse(raw)
    raw["aero"].update(dlm_panels=[8, 1], method="vlm")
    with pytest.raises(InputError, match=r"aero\.method"):
        cfgmod.parse(raw)


@pytest.mark.slow(reason="doublet-lattice GAFs of the whole BWB at every reduced frequency")
def test_model_build_with_dlm_from_the_yaml(tmp_path, capsys):
    """``dzvload model build`` reads ``aero.method: dlm`` (coarse boxes to keep it fast)."""
    import yaml

    import dzvload.commands.aero  # noqa: F401
    from dzvload.cli import main

    raw = yaml.safe_load(open(cfgmod.default_config_path()))
    raw["aero"].update(method="dlm", dlm_panels=[4, 1])
    path = tmp_path / "bwb_dlm.yaml"
    path.write_text(yaml.safe_dump(raw))
    with pytest.raises(SystemExit) as exc:
        main(["model", "build", "--config", str(path), "--mass-case", "4", "--json"])
    assert exc.value.code == 0
    rep = json.loads(capsys.readouterr().out)["cases"][0]
    assert rep["states_full"] > 100 and rep["rfa_error_total"] < 0.1 and len(rep["eta_z_peaks_rad_s"]) >= 2
    raw["aero"]["dlm_panels"] = [1, 1]
    path.write_text(yaml.safe_dump(raw))
    with pytest.raises(SystemExit) as exc:
        main(["model", "build", "--config", str(path), "--mass-case", "4"])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and "aero.dlm_panels" in err and "Traceback" not in err


#: The reduced frequencies of the doublet-lattice BWB below: the packaged table with points between.
DLM_K = [0.0, 0.01, 0.02, 0.035, 0.05, 0.075, 0.1, 0.15, 0.2, 0.25, 0.3, 0.4, 0.5, 0.65, 0.8, 0.9, 1.0, 1.1,
         1.25, 1.5, 2.0, 2.5]


@pytest.mark.slow(reason="the whole BWB on the doublet lattice at 22 reduced frequencies and at the check's 80")
def test_the_bwb_on_the_doublet_lattice_passes_its_check_with_the_rigid_body_weights():
    """The packaged BWB with ``aero: {method: dlm}``, the k table :data:`DLM_K` and
    ``rfa.rigid_body_weights``: mass case 4's full state space and its plant of 50 states
    (the nearest order without fast poles) within 5 % of the GAFs' responses (measured: eta_z
    law 3.8 % and 4.3 %, the loads 0.1-1.0 %). Without the rigid-body weights the loads miss
    by more than 30 % (41 % measured, below 0.6 rad/s): on the doublet lattice this aircraft
    is near neutral static stability, and its low-frequency response turns a fraction of a
    per cent of error in the rigid-body columns' flight-mechanics terms into tens of per cent."""
    from dataclasses import replace

    from dzvload.aero import pipeline, verify
    from dzvload.aero.gafs import quasi_steady_slopes

    cfg = cfgmod.load(None)
    cfg = cfg.model_copy(update={"aero": cfg.aero.model_copy(update={"method": "dlm", "k": DLM_K}),
                                 "rfa": cfg.rfa.model_copy(update={"rigid_body_weights": True})})
    ac = build_aircraft(cfg)
    m = pipeline.build_case(ac, pipeline.select_cases(cfg, 4)[0], reduce_states=50)
    w = verify.response_grid()
    exact = verify.exact_response(ac, m, w)
    full, red = verify.response_errors(exact, w, m.full), verify.response_errors(exact, w, m.reduced.model)
    assert max(full.values()) < verify.RESPONSE_TOLERANCE and max(red.values()) < verify.RESPONSE_TOLERANCE
    plain = replace(ac, config=cfg.model_copy(update={"rfa": cfg.rfa.model_copy(update={"rigid_body_weights": False})}))
    fit, load_fit = pipeline.fitted(plain, m.gaf, quasi_steady_slopes(plain, m.modal, m.trim), n_rigid=m.modal.n_rigid)
    errs = verify.response_errors(exact, w, pipeline.state_space(plain, m.modal, fit, load_fit))
    assert min(errs[x] for x in ("Fz", "Mx", "My")) > 0.3


def test_bwb_steady_lift_slope_and_gaf_shapes():
    """The BWB's steady lift slope from the DLM (k = 0, rigid pitch) lies within 20 % of the
    DATCOM value the strip model uses (measured -13 % with 6 x 1 boxes: 3-D and
    compressibility effects that DATCOM averages); the GAF arrays have the strip shapes."""
    from dzvload.aero.beam import modal_analysis

    cfg = cfgmod.load()
    cfg = cfg.model_copy(update={"aero": cfg.aero.model_copy(update={"method": "dlm", "dlm_panels": (6, 1),
                                                                      "k": [0.0, 0.2, 0.5, 1.0]})})
    ac = build_aircraft(cfg)
    modal = modal_analysis(ac.beam, 0.25, None, cfg.modes.damping).truncate(4)
    k, q_hh, q_load = dlm.aircraft_gaf(ac, modal)
    assert q_hh.shape == (4, modal.n_modes, modal.n_modes + 1) and q_load.shape == (4, 6, modal.n_modes + 1)
    i_tz, i_ry = modal.rigid_names.index("Tz"), modal.rigid_names.index("Ry")
    cla = q_hh[0, i_tz, i_ry].real / ac.reference_area
    assert cla == pytest.approx(ac.cl_alpha["wing"], rel=0.2)
    # a rigid heave acts through its velocity only: no steady force, Q ~ ik at small k
    assert np.allclose(q_hh[0, :, i_tz], 0.0, atol=1e-9 * abs(q_hh[0, i_tz, i_ry]))


def test_dlm_trim_is_in_equilibrium_by_its_box_forces():
    """``aero.method: dlm``: the 1 g trim from the doublet lattice's steady solution. From the
    boxes' own forces (normal force at the force point, the mesh's normals and positions):
    lift balances the weight and the pitching moment about the CG vanishes; the wing-root
    loads by force summation equal the element forces (mode displacement, all modes); the
    boxes' lift sums to the strips'."""
    from dzvload.aero.aircraft import case_modes
    from dzvload.aero.trim import trim

    cfg = cfgmod.load()
    cfg = cfg.model_copy(update={"aero": cfg.aero.model_copy(update={"method": "dlm", "dlm_panels": (6, 1)})})
    ac = build_aircraft(cfg)
    full = case_modes(ac, cfg.mass_cases[3])
    tr = trim(ac, full)
    mesh = dlm.dlm_model(ac).mesh
    q = ac.flight.dynamic_pressure
    force = q * tr.box_lift[:, None] * mesh.normal                      # [N] at the force points
    assert force[:, 2].sum() == pytest.approx(tr.weight, rel=1e-9)
    arm = mesh.force_point - full.cg
    assert abs(np.cross(arm, force)[:, 1].sum()) < 1e-9 * tr.weight * ac.config.reference.chord
    assert np.allclose(np.bincount(mesh.strip, weights=tr.box_lift, minlength=ac.strips.n), tr.strip_lift, rtol=1e-12)
    scale = np.max(np.abs(tr.loads_force_summation))
    assert np.allclose(tr.loads_force_summation, tr.loads_mode_displacement, rtol=0, atol=1e-5 * scale)
    # the doublet lattice's trim differs from the strips' (less elevator power, less lift inboard)
    strip = trim(build_aircraft(cfgmod.load()), full)
    assert tr.elevator != pytest.approx(strip.elevator, rel=0.1)
