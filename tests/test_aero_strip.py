"""Strip theory (Theodorsen) and the k-method flutter check against published values."""

import numpy as np
import pytest

from dzvload.aero.flutter import first_crossing, k_method
from dzvload.aero.strip import (
    Strips,
    generalized_aic,
    section_matrix,
    spline_rows,
    t_functions,
    theodorsen,
)
from dzvload.models.datcom import datcom_lift_slope


@pytest.mark.parametrize("k, f, g", [(0.05, 0.9090, -0.1306), (0.1, 0.8319, -0.1723), (0.2, 0.7276, -0.1886),
                                     (0.5, 0.5979, -0.1507), (1.0, 0.5394, -0.1003)])
def test_theodorsen_function_matches_table(k, f, g):
    # Bisplinghoff, Ashley & Halfman, Aeroelasticity (1955), Table 5-1 (F + iG)
    c = theodorsen(k)
    assert c.real == pytest.approx(f, abs=6e-5)
    assert c.imag == pytest.approx(g, abs=6e-5)


def test_theodorsen_limits():
    assert theodorsen(0.0) == 1.0
    assert abs(theodorsen(200.0) - 0.5) < 2e-3


def test_steady_flap_matches_thin_aerofoil_theory():
    # thin aerofoil, flap of chord fraction E, theta_f = arccos(1 - 2 (1 - E)):
    # dCl/dbeta = 2 (pi - theta_f + sin theta_f), dCm_c/4/dbeta = -sin(theta_f) (1 - cos(theta_f)) / 2
    for e in (0.15, 0.25, 0.4):
        th = np.arccos(1 - 2 * (1 - e))
        hinge = 1 - 2 * e
        s = section_matrix(0.0, -0.5, hinge)          # about the quarter chord
        cl = s[0, 2] * 2   # L / (rho V^2 b) -> Cl = L / (q 2b) = 2 * l ... with rho V^2 = 2 q: Cl = l
        cl = s[0, 2].real  # L/(rho V^2 b) = q 2 b Cl / (2 q b) = Cl
        cm = s[1, 2].real / 2  # M/(rho V^2 b^2) = q 4 b^2 Cm / (2 q b^2) = 2 Cm
        assert cl == pytest.approx(2 * (np.pi - th + np.sin(th)), rel=1e-12)
        assert cm == pytest.approx(-np.sin(th) * (1 - np.cos(th)) / 2, rel=1e-12)
    assert t_functions(1.0, 0.0)["T10"] == pytest.approx(0.0)


def test_steady_pitch_lift_slope_and_moment():
    s = section_matrix(0.0, 0.2)
    assert s[0, 1].real == pytest.approx(2 * np.pi)              # Cl_alpha
    assert s[1, 1].real / 2 == pytest.approx(2 * np.pi * (0.2 + 0.5) / 2)  # Cm about a: Cl * (a + 1/2) b / (2b)


def test_datcom_limits():
    # large aspect ratio, incompressible, unswept -> 2 pi
    assert datcom_lift_slope(1e4, 0.0, 0.0) == pytest.approx(2 * np.pi, rel=1e-3)
    # elliptic-wing-like value for AR = 6: 2 pi A / (2 + sqrt(A^2 + 4))
    assert datcom_lift_slope(6.0, 0.0, 0.0) == pytest.approx(2 * np.pi * 6 / (2 + np.sqrt(40)))


def test_goland_wing_flutter_with_strip_theory():
    """Goland wing (Goland 1945, J. Appl. Mech. 12(4)): flutter 137 m/s, 70.7 rad/s at sea level.

    Data: semispan 6.096 m, chord 1.8288 m, elastic axis 33 % and CG 43 % chord, 35.71 kg/m,
    pitch inertia 8.64 kg m about the elastic axis, EI 9.77e6 N m^2, GJ 0.987e6 N m^2,
    rho 1.225 kg/m^3. Strip-theory results in the literature lie at 135.6-137.2 m/s and
    70.2-70.7 rad/s (e.g. Patil, Hodges & Cesnik, J. Aircraft 38(1), 2001).
    """
    from goland import goland_wing

    n = 16
    g = goland_wing(n)
    bm, ys, phi, b = g.beam, g.ys, g.phi, g.b
    nodes = bm.nodes
    kin = np.array([spline_rows([0, 0.5 * (ys[i] + ys[i + 1]), 0], [0, 0, 1], [0, 1, 0], nodes, [i, i + 1],
                                [0.5, 0.5], bm.n_dof) for i in range(n)])
    st = Strips(None, None, None, np.full(n, b), np.full(n, 2 * (0.33 - 0.5)), np.diff(ys), np.ones(n),
                np.full(n, np.nan), np.zeros(n), kin, np.zeros(n), ("w",) * n)
    kin_m = np.einsum("nid,dm->nim", kin, phi)

    def q_of_k(k):
        return generalized_aic(st, k, b, kin_in=kin_m)[0]

    ks = np.geomspace(2.0, 0.1, 120)
    speed, omega, g = k_method(phi.T @ bm.mass() @ phi, phi.T @ bm.stiffness() @ phi, q_of_k, ks, 1.225, b)
    fp = first_crossing(speed, omega, g, ks)
    assert fp.speed == pytest.approx(137.0, rel=0.02)
    assert fp.omega == pytest.approx(70.5, rel=0.02)
