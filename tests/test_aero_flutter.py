"""Flutter by the p-k method, the k-method and the state space's roots (dzvload.aero.flutter, .verify).

Independent references: the closed-form roots of a one-mode system whose aerodynamics are
exactly linear in ``p`` (the p-k equation is then the true equation of motion), the Goland
wing's published flutter point, and the k-method on the same GAFs (exact at zero damping);
the HALE wing's published point; MSC Nastran's printed KE solution of its swept-wing test
problem PT145 (tests/swept15.py); its PKNL solution of a rigid plate on pitch and plunge
springs (tests/plate2dof.py).
"""

import json
import math

import numpy as np
import plate2dof
import pytest
from goland import goland_wing, strip_gafs
from hale import hale_strip_gafs, hale_wing
from swept15 import swept_dlm_gafs, swept_wing
from typer.testing import CliRunner

from dzvload.aero import coupled, rfa
from dzvload.aero.flutter import (
    TabulatedGaf,
    coupled_modes,
    crossings,
    first_crossing,
    k_method,
    pk_method,
    state_space_loci,
)
from dzvload.cli import app, main

RHO, B = 1.225, 0.1
M1, C1, K1 = 2.0, 3.0, 800.0           # kg, N s/m, N/m
Q0, Q1 = 0.8, 2.5                       # Q(p) = Q0 + Q1 p per dynamic pressure (p = s b / V)
KS = np.r_[0.0, np.geomspace(0.01, 3.0, 30)]


def _linear_gaf():
    return TabulatedGaf(KS, (Q0 + 1j * KS * Q1)[:, None, None])


def _exact_roots(v):
    """Roots of m s^2 + (c - q b/V Q1) s + k - q Q0 = 0 (upper half plane first)."""
    q = 0.5 * RHO * v * v
    return np.roots([M1, C1 - q * B / v * Q1, K1 - q * Q0])


def test_pk_roots_of_a_mode_with_aerodynamics_linear_in_p_are_the_closed_form():
    speeds = np.linspace(2.0, 30.0, 57)
    lo = pk_method(np.array([M1]), np.array([C1]), np.array([K1]), _linear_gaf(), speeds, RHO, B)
    for i, v in enumerate(speeds):
        ref = _exact_roots(v)
        ref = ref[np.argmax(ref.imag)]
        assert lo.roots[i, 0] == pytest.approx(ref, rel=1e-9, abs=1e-9)
    # aerodynamic damping cancels the structural at q b Q1 / V = C1: V = 2 C1 / (rho b Q1), exactly,
    # because the root's real part is linear in V; the frequency there is sqrt((K1 - q Q0) / M1)
    (fl,) = [c for c in crossings(lo) if c.kind == "flutter"]
    v_f = 2.0 * C1 / (RHO * B * Q1)
    assert fl.speed == pytest.approx(v_f, rel=1e-10)
    assert fl.omega == pytest.approx(math.sqrt((K1 - 0.5 * RHO * v_f**2 * Q0) / M1), rel=2e-3)  # |Im| linear between speeds


def test_pk_speeds_where_the_iteration_does_not_settle_are_unknown_and_listed():
    """One iteration only (so none settles except where the guess is exact): NaN roots, the
    speeds listed per branch, no exception; with the default the same system converges everywhere."""
    speeds = np.linspace(5.0, 40.0, 8)
    lo = pk_method(np.array([[M1]]), np.array([[C1]]), np.array([[K1]]), _linear_gaf(), speeds, RHO, B, max_iter=1)
    missing = [v for (_, v) in lo.unconverged]
    assert missing and all(np.isnan(lo.roots[list(speeds).index(v), 0]) for v in missing)
    assert all(np.isfinite(lo.roots[i, 0]) for i, v in enumerate(speeds) if v not in missing)
    full = pk_method(np.array([[M1]]), np.array([[C1]]), np.array([[K1]]), _linear_gaf(), speeds, RHO, B)
    assert full.unconverged == () and np.all(np.isfinite(full.roots))


def test_a_real_root_crossing_zero_is_divergence():
    # no aerodynamic damping: the stiffness K1 - q Q0 vanishes at V = sqrt(2 K1 / (rho Q0))
    gaf = TabulatedGaf(KS, np.full((len(KS), 1, 1), Q0 + 0j))
    v_d = math.sqrt(2.0 * K1 / (RHO * Q0))
    lo = pk_method(np.array([M1]), np.array([C1]), np.array([K1]), gaf, np.linspace(0.5, 1.5, 201) * v_d, RHO, B)
    (dv,) = [c for c in crossings(lo) if c.kind == "divergence"]
    assert dv.speed == pytest.approx(v_d, rel=2e-3) and dv.omega == 0.0


def test_the_state_space_of_an_exact_rational_function_has_the_pk_roots():
    # Q(p) = Q0 + Q1 p is its own rational approximation (no lag term): the state space's
    # eigenvalues are the p-k roots, speed by speed
    fit = rfa.RationalApprox(np.array([1.0]), np.array([[Q0, 0.0]]), np.array([[Q1, 0.0]]), np.zeros((1, 2)),
                             np.zeros((1, 1)), np.zeros((1, 2)), np.array([True, False]))
    speeds = np.linspace(2.0, 30.0, 15)
    lo = pk_method(np.array([M1]), np.array([C1]), np.array([K1]), _linear_gaf(), speeds, RHO, B)

    def a_of(v):
        return coupled.modal_state_space(np.array([M1]), np.array([C1]), np.array([K1]), fit, 0.5 * RHO * v * v, v, B)[0]

    ss = state_space_loci(a_of, speeds, lo)
    assert np.allclose(ss.roots, lo.roots, rtol=1e-10, atol=1e-10)


# ------------------------------------------------------------------ the Goland wing
@pytest.fixture(scope="module")
def goland():
    """Mass, stiffness and strip-theory GAFs of the first four clamped modes, tabulated in k."""
    g = goland_wing(16)
    ks = np.r_[0.0, np.geomspace(0.01, 2.5, 40)]
    return g.phi.T @ g.beam.mass() @ g.phi, g.phi.T @ g.beam.stiffness() @ g.phi, ks, strip_gafs(g, ks), g.b


def test_goland_pk_flutter_equals_the_k_method_and_the_published_point(goland):
    """Goland 1945: 137 m/s, 70.7 rad/s at sea level (strip theory 135.6-137.2 m/s, 70.2-70.7 rad/s)."""
    m, k, ks, q, b = goland
    gaf = TabulatedGaf(ks, q)
    lo = pk_method(m, np.zeros_like(m), k, gaf, np.linspace(20.0, 200.0, 91), RHO, b)
    fl = next(c for c in crossings(lo) if c.kind == "flutter")
    kk = np.geomspace(2.0, 0.1, 400)
    sp, om, g = k_method(m, k, gaf, kk, RHO, b)
    ref = first_crossing(sp, om, g, kk)
    assert fl.speed == pytest.approx(ref.speed, rel=1e-3)    # both exact at g = 0; 1e-4 measured
    assert fl.omega == pytest.approx(ref.omega, rel=1e-3)
    assert fl.speed == pytest.approx(137.0, rel=0.02)
    assert fl.omega == pytest.approx(70.5, rel=0.02)
    assert fl.branch == "mode 2"                             # the torsion mode goes unstable


@pytest.mark.parametrize("kind, n_lag, within", [("roger", 6, 0.02), ("minimum-state", 6, 0.02),
                                                 ("minimum-state", 2, None)])
def test_goland_state_space_flutter_is_as_good_as_its_fit(goland, kind, n_lag, within):
    """Roger or minimum-state with 6 lags: the state space flutters within 2 % of the GAFs'
    p-k solution (0.4 % and 1.0 % measured); a 2-lag minimum-state fit misses by 21 %."""
    m, k, ks, q, b = goland
    qc = np.concatenate([q, np.zeros((len(ks), 4, 1))], axis=2)    # Eq. 12 has a control column
    dc = np.r_[np.ones(4, bool), False]
    lags = rfa.default_lags(float(ks.max()), n_lag)
    fit = (rfa.roger_fit if kind == "roger" else rfa.minimum_state_fit)(ks, qc, lags, dc)
    speeds = np.linspace(20.0, 200.0, 91)
    lo = pk_method(m, np.zeros_like(m), k, TabulatedGaf(ks, q), speeds, RHO, b)

    def a_of(v):
        return coupled.modal_state_space(np.diag(m), np.zeros(4), np.diag(k), fit, 0.5 * RHO * v * v, v, b)[0]

    ss = state_space_loci(a_of, speeds, lo)
    v_pk = next(c.speed for c in crossings(lo) if c.kind == "flutter")
    v_ss = next(c.speed for c in crossings(ss) if c.kind == "flutter")
    err = abs(v_ss - v_pk) / v_pk
    assert err < within if within else err > 0.1


# ------------------------------------------------------------------ the HALE wing of Patil, Hodges & Cesnik
@pytest.fixture(scope="module")
def hale():
    """Mass, stiffness and strip-theory GAFs of its first ten clamped modes, tabulated in k."""
    g = hale_wing(32, 10)
    ks = np.r_[0.0, np.geomspace(0.01, 2.5, 40)]
    return g.phi.T @ g.beam.mass() @ g.phi, g.phi.T @ g.beam.stiffness() @ g.phi, ks, hale_strip_gafs(g, ks), g.b


def test_hale_modes_are_the_closed_forms(hale):
    """Clamped uniform beam: flatwise (1.8751^2, 4.6941^2) sqrt(EI / m L^4), torsion (pi/2)
    sqrt(GJ / I L^2), chordwise 1.8751^2 sqrt(EI_c / m L^4)."""
    import hale as H

    m, k, *_ = hale
    w = np.sort(np.sqrt(np.diag(k) / np.diag(m)))
    flat = np.array([1.87510407, 4.69409113]) ** 2 * math.sqrt(H.EI_FLAP / (H.MASS * H.LENGTH**4))
    tors = 0.5 * math.pi * math.sqrt(H.GJ / (H.INERTIA * H.LENGTH**2))
    chord = 1.87510407**2 * math.sqrt(H.EI_CHORD / (H.MASS * H.LENGTH**4))
    np.testing.assert_allclose(w[:4], np.sort(np.r_[flat, tors, chord]), rtol=2e-4)


def test_hale_flutter_on_the_gafs_is_the_published_point(hale):
    """Patil, Hodges & Cesnik 2001: 32.21 m/s, 22.61 rad/s at 20 km (0.0889 kg/m^3); here
    32.51 m/s, 22.39 rad/s (+0.9 %, -1.0 %: their inflow model is Peters', not Theodorsen's)."""
    import hale as H

    m, k, ks, q, b = hale
    gaf = TabulatedGaf(ks, q)
    lo = pk_method(m, np.zeros_like(m), k, gaf, np.linspace(5.0, 60.0, 111), H.RHO, b)
    fl = next(c for c in crossings(lo) if c.kind == "flutter")
    kk = np.geomspace(2.5, 0.02, 600)
    ref = first_crossing(*k_method(m, k, gaf, kk, H.RHO, b), kk)
    assert fl.speed == pytest.approx(ref.speed, rel=1e-3) and fl.omega == pytest.approx(ref.omega, rel=1e-3)
    assert fl.speed == pytest.approx(H.PUBLISHED[0], rel=0.02)
    assert fl.omega == pytest.approx(H.PUBLISHED[1], rel=0.02)


@pytest.mark.parametrize("kind, n_lag, within", [("roger", 6, 0.02), ("roger", 10, 0.02), ("minimum-state", 8, None)])
def test_hale_state_space_flutter_with_ten_modes(hale, kind, n_lag, within):
    """With ten modes Roger's fit keeps the state space within 2 % of the GAFs' p-k solution
    (-0.9 % with 6 lags, -0.1 % with 10, measured); an 8-lag minimum-state fit flutters 26 %
    below it (it holds with six modes: +0.1 %): the weakness the build check exists for."""
    import hale as H

    m, k, ks, q, b = hale
    n = m.shape[0]
    qc = np.concatenate([q, np.zeros((len(ks), n, 1))], axis=2)
    fit = (rfa.roger_fit if kind == "roger" else rfa.minimum_state_fit)(
        ks, qc, rfa.default_lags(float(ks.max()), n_lag), np.r_[np.ones(n, bool), False])
    speeds = np.linspace(5.0, 60.0, 111)
    lo = pk_method(m, np.zeros_like(m), k, TabulatedGaf(ks, q), speeds, H.RHO, b)

    def a_of(v):
        return coupled.modal_state_space(np.diag(m), np.zeros(n), np.diag(k), fit, 0.5 * H.RHO * v * v, v, b)[0]

    v_pk = next(c.speed for c in crossings(lo) if c.kind == "flutter")
    v_ss = next(c.speed for c in crossings(state_space_loci(a_of, speeds, lo)) if c.kind == "flutter")
    err = abs(v_ss - v_pk) / v_pk
    assert err < within if within else err > 0.2


# ------------------------------------------------------------------ the 15-degree swept wing (Nastran PT145)
@pytest.fixture(scope="module")
def swept():
    g = swept_wing(3)
    return g, g.phi.T @ g.mass @ g.phi, g.phi.T @ g.beam.stiffness() @ g.phi


def test_swept_wing_modes_are_nastrans():
    import swept15 as S

    g = swept_wing(5)
    m, k = g.phi.T @ g.mass @ g.phi, g.phi.T @ g.beam.stiffness() @ g.phi
    np.testing.assert_allclose(np.sqrt(np.diag(k) / np.diag(m)) / (2 * np.pi), S.NASTRAN_MODES_HZ, rtol=2e-6)


def test_swept_wing_ke_roots_are_nastrans_with_its_gaf_table_and_spline(swept):
    """Nastran's GAF table (k = 0.001, 0.1, 0.2, linear in k) and its arms normal to the bar:
    all 18 printed KE roots within 0.5 % (speed, frequency) and 0.003 (damping), the flutter
    point within 0.5 %; streamwise arms put it more than 2 % lower."""
    import swept15 as S

    g, m, k = swept
    ks = 1.0 / np.asarray(S.NASTRAN_INV_K)
    ref = np.array([row[1:] for row in S.NASTRAN_KE])
    v_ref, w_ref = S.nastran_crossing()
    speeds = {}
    for arm in ("normal", "streamwise"):
        q = S.nastran_interpolation(swept_dlm_gafs(g, S.MKAERO_K, arm))
        v, w, damping = k_method(m, k, q, ks, S.RHO, g.b)
        speeds[arm] = first_crossing(v, w, damping, ks)
        if arm == "normal":
            np.testing.assert_allclose(v / S.IN, ref[:, :, 0], rtol=5e-3)
            np.testing.assert_allclose(w / (2 * np.pi), ref[:, :, 2], rtol=5e-3)
            np.testing.assert_allclose(damping, ref[:, :, 1], atol=3e-3)
    assert speeds["normal"].speed == pytest.approx(v_ref, rel=5e-3)
    assert speeds["normal"].omega == pytest.approx(w_ref, rel=5e-3)
    assert speeds["streamwise"].speed < 0.98 * v_ref


def test_swept_wing_pk_and_roger_state_space_flutter(swept):
    """GAFs at 41 reduced frequencies: p-k equals the k-method, within 1 % of Nastran's KE point
    (+0.8 % measured: its three-point table is the difference); a 6-lag Roger state space within
    0.5 % of the p-k solution."""
    import swept15 as S

    g, m, k = swept
    ks = np.r_[0.0, np.geomspace(0.01, 3.0, 40)]
    q = swept_dlm_gafs(g, ks)
    gaf = TabulatedGaf(ks, q)
    speeds = np.linspace(20.0, 200.0, 181)
    lo = pk_method(m, np.zeros_like(m), k, gaf, speeds, S.RHO, g.b)
    fl = next(c for c in crossings(lo) if c.kind == "flutter")
    kk = np.geomspace(3.0, 0.05, 400)
    ref = first_crossing(*k_method(m, k, gaf, kk, S.RHO, g.b), kk)
    assert fl.speed == pytest.approx(ref.speed, rel=1e-3) and fl.omega == pytest.approx(ref.omega, rel=1e-3)
    assert fl.speed == pytest.approx(S.nastran_crossing()[0], rel=0.01)
    n = m.shape[0]
    qc = np.concatenate([q, np.zeros((len(ks), n, 1))], axis=2)
    fit = rfa.roger_fit(ks, qc, rfa.default_lags(3.0, 6), np.r_[np.ones(n, bool), False])

    def a_of(v):
        return coupled.modal_state_space(np.diag(m), np.zeros(n), np.diag(k), fit, 0.5 * S.RHO * v * v, v, g.b)[0]

    ss = next(c for c in crossings(state_space_loci(a_of, speeds, lo)) if c.kind == "flutter")
    assert ss.speed == pytest.approx(fl.speed, rel=5e-3)


# ------------------------------------------------------------------ a rigid plate on pitch and plunge springs (Nastran PKNL)
@pytest.fixture(scope="module")
def plate():
    p = plate2dof.plate()
    ks = np.r_[0.0, np.geomspace(0.01, 2.5, 40)]
    m, k = p.modal
    return p, m, k, ks, plate2dof.plate_dlm_gafs(p, ks)


def test_plate_modes_are_nastrans():
    p = plate2dof.plate()
    m, k = p.modal
    np.testing.assert_allclose(np.sqrt(np.diag(k) / np.diag(m)), plate2dof.NASTRAN_MODES_RAD_S, rtol=1e-6)


def test_plate_roots_at_low_density_against_nastrans_pknl(plate):
    """Nastran's first PKNL point (0.0179 kg/m^3, 152.4 m/s): both frequencies within 0.2 % and
    the plunge mode's decay rate within 2 %; the pitch mode decays 20 % faster than Nastran's
    (measured +20.1 %: the doublet lattice's pitch damping about the leading edge; cause not
    found), held under 25 % so that a change shows."""
    p, m, k, ks, q = plate
    lo = pk_method(m, np.zeros_like(m), k, TabulatedGaf(ks, q), np.linspace(20.0, 152.383, 60), 0.0179037, p.b)
    plunge, pitch = sorted(lo.roots[-1], key=lambda s: s.imag)
    assert plunge.imag == pytest.approx(17.1977, rel=2e-3) and pitch.imag == pytest.approx(66.0547, rel=2e-3)
    assert plunge.real == pytest.approx(-9.88553e-2, rel=0.02)
    assert 1.1 < pitch.real / -1.71903e-1 < 1.25


def test_plate_pk_and_roger_state_space_flutter_against_nastrans_pknl(plate):
    """At Nastran's flutter density (0.407 kg/m^3 on its Mach 0.5 line): the p-k flutter speed
    within 2.5 % of Nastran's 149.3 m/s and the frequency within 7 % of its 39.1 rad/s (measured
    -1.9 % and -5.7 %); a 6-lag Roger state space within 0.5 % of the p-k speed."""
    p, m, k, ks, q = plate
    rho, v_ref, w_ref = plate2dof.nastran_crossing()
    speeds = np.linspace(20.0, 250.0, 231)
    lo = pk_method(m, np.zeros_like(m), k, TabulatedGaf(ks, q), speeds, rho, p.b)
    fl = next(c for c in crossings(lo) if c.kind == "flutter")
    assert fl.speed == pytest.approx(v_ref, rel=0.025) and fl.omega == pytest.approx(w_ref, rel=0.07)
    n = m.shape[0]
    qc = np.concatenate([q, np.zeros((len(ks), n, 1))], axis=2)
    fit = rfa.roger_fit(ks, qc, rfa.default_lags(float(ks.max()), 6), np.r_[np.ones(n, bool), False])

    def a_of(v):
        return coupled.modal_state_space(np.diag(m), np.zeros(n), np.diag(k), fit, 0.5 * rho * v * v, v, p.b)[0]

    ss = next(c for c in crossings(state_space_loci(a_of, speeds, lo)) if c.kind == "flutter")
    assert ss.speed == pytest.approx(fl.speed, rel=5e-3)


def test_normal_arms_are_exact_for_rigid_motion_and_carry_the_twist_gradient():
    """A swept beam: a rigid pitch gives h = -(x - x0), alpha = 1 at every point for both
    arms; for any nodal field the normal arm's alpha is -dh/dx by central differences."""
    from dzvload.aero import dlm
    from dzvload.aero.beam import BeamElement, BeamModel

    sweep, n, length, x0 = np.radians(30.0), 4, 3.0, 0.2
    axis = np.array([np.sin(sweep), np.cos(sweep), 0.0])
    nodes = np.array([x0, 0.0, 0.0]) + np.linspace(0, length, n + 1)[:, None] * axis
    bm = BeamModel(nodes, [BeamElement((i, i + 1), np.array([0, 0, 1.0]), 1e9, 1e6, 2e6, 1e8) for i in range(n)])
    rng = np.random.default_rng(3)
    s, lever = rng.uniform(0.05, length - 0.05, 25), rng.uniform(-0.5, 0.5, 25)
    pts = np.array([x0, 0, 0]) + s[:, None] * axis + lever[:, None] * np.array([axis[1], -axis[0], 0.0])
    nrm = np.tile([0.0, 0.0, 1.0], (25, 1))
    pitch = np.zeros(bm.n_dof)
    pitch[4::6], pitch[2::6] = 1.0, -(nodes[:, 0] - x0)
    for arm, elem in (("normal", (s // (length / n)).astype(int)),
                      ("streamwise", np.clip((pts[:, 1] / axis[1] // (length / n)).astype(int), 0, n - 1))):
        gk = dlm.beam_spline(bm, elem, pts, nrm, arm=arm)
        np.testing.assert_allclose(gk[:, 0] @ pitch, -(pts[:, 0] - x0), atol=1e-14)
        np.testing.assert_allclose(gk[:, 1] @ pitch, 1.0, atol=1e-14)
    elem = (s // (length / n)).astype(int)
    gk = dlm.beam_spline(bm, elem, pts, nrm, arm="normal")
    u = rng.normal(size=bm.n_dof)
    d = 1e-6
    hp = dlm.beam_spline(bm, elem, pts + [d, 0, 0], nrm, arm="normal")[:, 0] @ u
    hm = dlm.beam_spline(bm, elem, pts - [d, 0, 0], nrm, arm="normal")[:, 0] @ u
    np.testing.assert_allclose(gk[:, 1] @ u, -(hp - hm) / (2 * d), atol=1e-7)
    with pytest.raises(Exception, match="streamwise or normal"):
        dlm.beam_spline(bm, elem, pts, nrm, arm="diagonal")


def test_a_mode_without_aerodynamic_force_has_no_flutter_point(goland):
    """An in-plane mode under strip theory carries no aerodynamic force: its damping is rounding
    noise. Neither the k-method nor the p-k method may report a crossing of it."""
    m, k, ks, q, b = goland
    n = m.shape[0]
    m5, k5 = np.zeros((n + 1, n + 1)), np.zeros((n + 1, n + 1))
    m5[:n, :n], k5[:n, :n] = m, k
    m5[n, n], k5[n, n] = 1.0, 30.0**2                 # a 30 rad/s mode, below the wing's first
    q5 = np.zeros((len(ks), n + 1, n + 1), complex)
    q5[:, :n, :n] = q
    rng = np.random.default_rng(5)      # rounding-level coupling, as a GAF computation leaves it
    noise = 1e-14 * np.max(np.abs(q)) * (rng.normal(size=(len(ks), n)) + 1j * rng.normal(size=(len(ks), n)))
    q5[:, n, :n], q5[:, :n, n] = noise, noise
    assert coupled_modes(q5).tolist() == [True] * n + [False]
    kk = np.geomspace(2.0, 0.05, 300)
    sp, om, g = k_method(m5, k5, TabulatedGaf(ks, q5), kk, RHO, b)
    assert first_crossing(sp, om, g, kk).speed == pytest.approx(137.0, rel=0.02)
    lo = pk_method(m5, np.zeros_like(m5), k5, TabulatedGaf(ks, q5), np.linspace(5.0, 200.0, 79), RHO, b)
    assert "mode 5" not in lo.labels and crossings(lo)[0].speed == pytest.approx(137.0, rel=0.02)


def test_restricting_a_fit_keeps_its_values():
    rng = np.random.default_rng(3)
    ks = np.linspace(0.0, 2.0, 12)
    q = rng.normal(size=(12, 4, 5)) + 1j * rng.normal(size=(12, 4, 5))
    fit = rfa.minimum_state_fit(ks, q, rfa.default_lags(2.0, 3))
    sub = fit.restrict([0, 2], [0, 2, 4])
    assert np.allclose(sub.evaluate(ks), fit.evaluate(ks)[:, [0, 2]][:, :, [0, 2, 4]], rtol=1e-13, atol=1e-13)


# ------------------------------------------------------------------ the command, on the packaged BWB
def test_model_flutter_command_on_the_packaged_bwb(tmp_path):
    """Mass case 4: p-k flutter of the first wing mode near 490 m/s (beyond the flight envelope;
    a check of the fit), the k-method within 2 % of it (no structural damping there), the state
    space's flutter and the pitch divergence of the rigid aircraft reported."""
    r = CliRunner().invoke(app, ["model", "flutter", "--mass-case", "4", "--speeds", "100:700:31", "--modes", "8",
                                 "--json", "--out", str(tmp_path / "fl")])
    assert r.exit_code == 0, r.output
    (s,) = json.loads(r.output)["cases"]
    pk, ss, km = s["pk_flutter"], s["state_space_flutter"], s["k_method_flutter"]
    assert 400.0 < pk["speed_m_s"] < 600.0 and pk["mode"] == "elastic 1"
    assert km["speed_m_s"] == pytest.approx(pk["speed_m_s"], rel=0.02)
    # the summary's speeds are rounded to 1e-3 m/s, its difference to 1e-6
    assert s["flutter_speed_difference"] == pytest.approx(abs(ss["speed_m_s"] - pk["speed_m_s"]) / pk["speed_m_s"],
                                                          rel=1e-3, abs=5e-6)
    assert any(re > 0.5 and im == 0.0 for re, im in s["unstable_roots_1_s"])
    files = json.loads((tmp_path / "fl" / "manifest.json").read_text())["files"]
    assert set(files) == {"vg.csv", "flutter.csv", "vg_mc4.png"}
    head = (tmp_path / "fl" / "vg.csv").read_text().splitlines()[0]
    assert head == "mass_case,method,mode,speed_m_s,sigma_1_s,omega_rad_s,g,damping_ratio"


@pytest.mark.parametrize("speeds", ["100:50:10", "a:b:c", "100:200"])
def test_model_flutter_rejects_a_bad_speed_range(capsys, speeds):
    with pytest.raises(SystemExit) as exc:
        main(["model", "flutter", "--speeds", speeds])
    err = capsys.readouterr().err.strip()
    assert exc.value.code == 2
    assert err.startswith(f"error: --speeds = {speeds!r}: ") and len(err.splitlines()) == 1


# ------------------------------------------------------------------ the build's check against its own GAFs
def test_exact_response_is_the_state_space_when_given_the_fit_as_gafs(bwb_chain, bwb_build, monkeypatch):
    """The harmonic solution of verify.exact_response, fed the rational fit in place of the GAFs,
    is the state space's frequency response (to 1e-7 of each output's peak: the rounding of the
    1368-state model's Schur solve): the comparison measures the fit and nothing else."""
    from dzvload.aero import gafs, verify

    ac, m = bwb_chain[1], bwb_build(4)
    w = np.geomspace(0.2, 30.0, 25)

    def fitted(_ac, _modal, _trim):
        ks = np.asarray(_ac.config.aero.k, float)
        return gafs.Gaf(ks, m.fit.evaluate(ks), m.load_fit.evaluate(ks))

    monkeypatch.setattr(gafs, "compute_gaf", fitted)
    ex = verify.exact_response(ac, m, w)
    ss = coupled.freqresp(m.full.A, m.full.B, m.full.C, m.full.D, w)[:, :, 0]
    for j, name in enumerate(coupled.OUTPUT_NAMES):
        k = m.full.outputs.index(name)
        assert np.max(np.abs(ss[:, k] - ex[:, j])) < 1e-7 * np.max(np.abs(ss[:, k])), name


def test_model_build_checks_its_plant_and_strict_refuses_a_misfit(tmp_path, capsys):
    """The packaged BWB's mass case 4 (Roger's fit) passes the build's check: its elevator
    responses within 5 % of the GAFs' (4.7 % measured, Mx) and no flutter in range by either
    method. The same aircraft with a minimum-state fit of 8 lags misses by tens of percent (83 %
    of the Fz peak measured): the build says so and writes the plant, --strict refuses it with
    one line and writes nothing."""
    import yaml

    from dzvload.aero import config as cfgmod

    out = tmp_path / "mc4.npz"
    with pytest.raises(SystemExit) as exc:
        main(["model", "build", "--mass-case", "4", "--json", "--out", str(out)])
    cap = capsys.readouterr()
    assert exc.value.code == 0 and out.exists() and "warning" not in cap.err
    check = json.loads(cap.out)["cases"][0]["check"]
    assert check["response_error_max"] < 0.05 and not check["problems"]
    assert set(check["response_error"]) == {"eta_z_law", "Fx", "Fy", "Fz", "Mx", "My", "Mz"}
    assert check["flutter"]["pk_flutter"] is None and check["flutter"]["flutter_speed_difference"] == 0.0

    raw = yaml.safe_load(open(cfgmod.default_config_path()))
    raw["rfa"] = {"method": "minimum_state", "n_lag": 8}
    ms = tmp_path / "ms.yaml"
    ms.write_text(yaml.safe_dump(raw))
    with pytest.raises(SystemExit) as exc:
        main(["model", "build", "--config", str(ms), "--mass-case", "4", "--json", "--out", str(out)])
    cap = capsys.readouterr()
    check = json.loads(cap.out)["cases"][0]["check"]
    assert exc.value.code == 0 and check["response_error_max"] > 0.2 and check["problems"]
    assert cap.err.startswith("warning: mass case 4: the state space fails its check: its elevator response")
    strict = tmp_path / "strict.npz"
    with pytest.raises(SystemExit) as exc:
        main(["model", "build", "--config", str(ms), "--mass-case", "4", "--strict", "--out", str(strict)])
    err = capsys.readouterr().err.strip()
    assert exc.value.code == 2 and len(err.splitlines()) == 1 and "--strict: nothing written" in err
    assert not strict.exists()


def test_model_build_searches_the_lag_count_that_passes_its_check(tmp_path, capsys):
    """``rfa.n_lag: auto`` on the packaged aircraft (Roger's fit, mass case 4): counts of
    LAG_LADDER until the full state space passes; every count before the chosen one fails
    the check, the chosen one passes and is the one the build's own check then measures
    (2, 4, 6 lags: 59, 32, 14 % response error; 8 lags: 4.5 %, measured)."""
    import yaml

    from dzvload.aero import config as cfgmod
    from dzvload.aero import verify
    from dzvload.aero.pipeline import LAG_LADDER

    raw = yaml.safe_load(open(cfgmod.default_config_path()))
    raw["rfa"] = {"method": "roger", "n_lag": "auto"}
    path = tmp_path / "auto.yaml"
    path.write_text(yaml.safe_dump(raw))
    with pytest.raises(SystemExit) as exc:
        main(["model", "build", "--config", str(path), "--mass-case", "4", "--json"])
    cap = capsys.readouterr()
    assert exc.value.code == 0 and "warning" not in cap.err
    case = json.loads(cap.out)["cases"][0]
    trials = case["rfa_lag_search"]
    assert [t["n_lag"] for t in trials] == list(LAG_LADDER[:len(trials)]) and len(trials) >= 2
    assert all(not t["passed"] and t["response_error_max"] > verify.RESPONSE_TOLERANCE for t in trials[:-1])
    assert trials[-1]["passed"] and case["rfa_n_lag"] == trials[-1]["n_lag"]
    assert case["check"]["response_error_max"] == pytest.approx(trials[-1]["response_error_max"], abs=1e-6)
    assert case["check"]["response_error_max"] <= verify.RESPONSE_TOLERANCE and not case["check"]["problems"]
    assert case["states_full"] == 4 + 2 * raw["modes"]["n_elastic"] + case["rfa_n_lag"] * (raw["modes"]["n_elastic"] + 4)


@pytest.mark.parametrize("rfa, message", [
    ({"method": "roger", "n_lag": "some"}, "rfa.n_lag: 'some' - a count from 1 to 40, or auto"),
    ({"method": "roger", "n_lag": 0}, "rfa.n_lag: 0 - a count from 1 to 40, or auto"),
    ({"method": "roger", "n_lag": "auto", "lags": [0.1, 0.4]}, "lags are given, so their count is fixed"),
    ({"method": "roger", "n_lag": 12, "weight_k_floor": 0}, "rfa.weight_k_floor: 0 - "),
    ({"method": "roger", "n_lag": 12, "weight_k_floor": "low"}, "rfa.weight_k_floor: 'low' - "),
    ({"method": "roger", "n_lag": 12, "weight_min": 2}, "rfa.weight_min: 2 - "),
])
def test_a_bad_lag_count_names_its_yaml_path(tmp_path, capsys, rfa, message):
    import yaml

    from dzvload.aero import config as cfgmod

    raw = yaml.safe_load(open(cfgmod.default_config_path()))
    raw["rfa"] = rfa
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(raw))
    with pytest.raises(SystemExit) as exc:
        main(["model", "build", "--config", str(path), "--mass-case", "4"])
    err = capsys.readouterr().err.strip()
    assert exc.value.code == 2 and len(err.splitlines()) == 1 and message in err and "Traceback" not in err


def test_schur_frequency_response_equals_the_per_frequency_solve():
    """Above SCHUR_STATES a frequency response takes one Schur decomposition; it equals the
    per-frequency LU solve it replaces (a 260-state plant with a 60-fold repeated pole, as
    Roger's lag roots give, so its eigenvector basis is useless)."""
    from dzvload.models.statespace import SCHUR_STATES, Plant, freqresp_schur

    rng = np.random.default_rng(7)
    n = SCHUR_STATES + 60
    a = rng.normal(size=(n, n)) / np.sqrt(n) - 2.0 * np.eye(n)
    a[:60, :60] = -3.0 * np.eye(60) + np.diag(np.ones(59), 1) * 1e-3     # nearly defective block
    b, c, d = rng.normal(size=(n, 1)), rng.normal(size=(2, n)), rng.normal(size=(2, 1))
    w = np.geomspace(0.1, 30.0, 17)
    ref = np.array([c @ np.linalg.solve(1j * x * np.eye(n) - a, b) + d for x in w])
    assert np.max(np.abs(freqresp_schur(a, b, c, d, w) - ref)) < 1e-11 * np.max(np.abs(ref))
    p = Plant(a, b, c, d, inputs=("u",), outputs=("y1", "y2"), states=tuple(f"x{i}" for i in range(n)))
    assert np.max(np.abs(p.freqresp("u", "y2", w) - ref[:, 1, 0])) < 1e-11 * np.max(np.abs(ref))
    # the same system in badly scaled coordinates (state scales over 8 decades, as modal and lag
    # coordinates have): same response, to the same accuracy (the balancing takes the scales out)
    sc = np.logspace(-4, 4, n)
    a_s, b_s, c_s = a * sc[:, None] / sc[None, :], b * sc[:, None], c / sc[None, :]
    assert np.max(np.abs(freqresp_schur(a_s, b_s, c_s, d, w) - ref)) < 1e-10 * np.max(np.abs(ref))


def test_hale_minimum_state_fit_holds_with_six_modes():
    """The same 8-lag minimum-state fit on the first six modes: within 2 % of their p-k
    solution (+0.1 % measured): the ten-mode miss comes from the higher modes' columns."""
    import hale as H

    g = hale_wing(32, 6)
    m, k = g.phi.T @ g.beam.mass() @ g.phi, g.phi.T @ g.beam.stiffness() @ g.phi
    ks = np.r_[0.0, np.geomspace(0.01, 2.5, 40)]
    q = hale_strip_gafs(g, ks)
    n = m.shape[0]
    fit = rfa.minimum_state_fit(ks, np.concatenate([q, np.zeros((len(ks), n, 1))], axis=2),
                                rfa.default_lags(2.5, 8), np.r_[np.ones(n, bool), False])
    speeds = np.linspace(5.0, 60.0, 111)
    lo = pk_method(m, np.zeros_like(m), k, TabulatedGaf(ks, q), speeds, H.RHO, g.b)

    def a_of(v):
        return coupled.modal_state_space(np.diag(m), np.zeros(n), np.diag(k), fit, 0.5 * H.RHO * v * v, v, g.b)[0]

    v_pk = next(c.speed for c in crossings(lo) if c.kind == "flutter")
    v_ss = next(c.speed for c in crossings(state_space_loci(a_of, speeds, lo)) if c.kind == "flutter")
    assert abs(v_ss / v_pk - 1.0) < 0.02


@pytest.mark.slow(reason="builds mass case 4's 1368-state model twice and its eigenvalues")
def test_the_check_finds_a_mode_the_fit_destabilises_above_the_gaf_table(bwb_chain, bwb_build):
    """Roger's fit weighted with no least weight (rfa.weight_min: 0) leaves the largest k, and
    with them the apparent mass, to a third of the weight they have by default: the highest
    structural mode of mass case 4 (about 3200 rad/s, far above the table's 63 rad/s) becomes
    unstable in the full state space. Neither the response nor the flutter check sees such a
    mode; verify.unstable_above_table does, and the packaged fit (weight_min 0.3) has none."""
    from dataclasses import replace

    from dzvload.aero import verify
    from dzvload.aero.pipeline import build_case, select_cases
    from dzvload.blas import single_thread

    cfg, ac = bwb_chain
    assert verify.unstable_above_table(ac, bwb_build(4)).size == 0
    low = replace(ac, config=cfg.model_copy(update={"rfa": cfg.rfa.model_copy(update={"weight_min": 0.0})}))
    with single_thread():
        m = build_case(low, select_cases(cfg, 4)[0])
    bad = verify.unstable_above_table(low, m)
    assert bad.size == 1 and 3000.0 < bad[0].imag < 3500.0 and bad[0].real > 10.0
