"""Plant (named LTI), ISA atmosphere and the cantilever beam: closed-form checks."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from dzvload.errors import ModelError
from dzvload.models.atmosphere import flight_condition, flight_condition_at_temperature, isa
from dzvload.models.beam import normal_modes, uniform_mesh
from dzvload.models.statespace import ETA_Z_LAW_WEIGHTS, Plant, response_peaks


def sdof(wn=3.0, zeta=0.05):
    """x'' + 2 zeta wn x' + wn^2 x = wn^2 u; outputs x, and 'accelerations' for eta_z tests."""
    A = [[0.0, 1.0], [-wn * wn, -2 * zeta * wn]]
    B = [[0.0], [wn * wn]]
    C = [[1.0, 0.0], [0.0, 1.0], [2.0, 0.0], [0.0, 3.0], [1.0, 1.0]]
    D = np.zeros((5, 1))
    return Plant(A=A, B=B, C=C, D=D, inputs=["elevator"], outputs=["x", "v", "nz_tip_left", "nz_tip_right", "nz_cg"],
                 states=["x", "v"], name="sdof")


def test_freqresp_matches_closed_form_and_direct_solve():
    wn, z = 3.0, 0.05
    p = sdof(wn, z)
    w = np.array([0.5, wn, 7.0])
    g = p.freqresp("elevator", "x", w)
    exact = wn**2 / (wn**2 - w**2 + 2j * z * wn * w)
    np.testing.assert_allclose(g, exact, rtol=1e-12)
    assert abs(abs(g[1]) - 1 / (2 * z)) < 1e-9


def test_freqresp_of_a_surrogate_plant_equals_python_control():
    """The batched solve equals python-control's evaluation on a 24-state surrogate plant (with D)."""
    import control

    from dzvload.models import build_mass_cases

    plant = build_mass_cases()[3].plant
    w = np.geomspace(0.1, 100.0, 700)
    for out in ("eta_z_law", "Mx", "nz_cg"):
        i, j = plant.index("elevator", "input"), plant.index(out, "output")
        ref = np.asarray(control.ss(plant.A, plant.B[:, [i]], plant.C[[j], :], plant.D[[j], :][:, [i]])(1j * w, squeeze=False))[0, 0]
        # cond(jwI - A) reaches 5e7 at 0.1 rad/s (the phugoid/attitude poles), so both
        # solves carry ~cond * eps = 1e-8 relative rounding there
        np.testing.assert_allclose(plant.freqresp("elevator", out, w), ref, rtol=1e-7, atol=1e-9 * np.max(np.abs(ref)))


def test_response_peak_at_damped_resonance():
    wn, z = 3.0, 0.05
    pk = response_peaks(sdof(wn, z), "elevator", "x", 0.5, 20.0)
    assert len(pk) == 1
    w_peak = wn * math.sqrt(1 - 2 * z * z)
    assert abs(pk[0][0] - w_peak) < 1e-6
    assert abs(pk[0][1] - 20 * math.log10(1 / (2 * z * math.sqrt(1 - z * z)))) < 1e-6


def test_eta_z_law_eq17_derived_from_accelerations():
    p = sdof().with_eta_z_law()
    c, d = p.output_matrix(["eta_z_law"])
    cl, _ = p.output_matrix(["nz_tip_left"])
    cr, _ = p.output_matrix(["nz_tip_right"])
    cg, _ = p.output_matrix(["nz_cg"])
    np.testing.assert_allclose(c, 0.5 * cl + 0.5 * cr - cg)
    assert dict(ETA_Z_LAW_WEIGHTS) == {"nz_tip_left": 0.5, "nz_tip_right": 0.5, "nz_cg": -1.0}
    assert p.with_eta_z_law() is p
    with pytest.raises(ModelError, match="nz_cg"):
        sdof().select(outputs=["x", "nz_tip_left", "nz_tip_right"]).with_eta_z_law()


def test_select_rename_add_output_and_require():
    p = sdof()
    s = p.select(outputs=["v", "x"])
    assert s.outputs == ("v", "x")
    np.testing.assert_array_equal(s.C[1], p.C[0])
    r = p.rename({"x": "theta"})
    assert "theta" in r.outputs and "x" not in r.outputs
    with pytest.raises(ModelError, match="unknown_signal"):
        p.rename({"unknown_signal": "q"})
    a = p.add_output("two_x", [2.0, 0.0])
    assert a.index("two_x") == p.n_outputs
    with pytest.raises(ModelError):
        p.add_output("bad", [1.0])
    assert "eta_z_law" in p.require(outputs=["eta_z_law"]).outputs
    with pytest.raises(ModelError, match="Mx"):
        p.require(outputs=["Mx"])
    with pytest.raises(ModelError, match="rudder"):
        p.require(inputs=["rudder"])


def test_plant_is_immutable():
    p = sdof()
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.name = "other"
    with pytest.raises(ValueError):
        p.A[0, 0] = 5.0


@pytest.mark.parametrize(
    "change, match",
    [
        (dict(A=np.zeros((2, 3))), "square"),
        (dict(B=np.zeros((3, 1))), "rows"),
        (dict(C=np.zeros((5, 3))), "columns"),
        (dict(D=np.zeros((4, 1))), "shape"),
        (dict(A=[[0.0, np.nan], [0.0, 0.0]]), "finite"),
        (dict(outputs=["x", "x", "a", "b", "c"]), "unique"),
        (dict(states=["x"]), "exactly 2"),
        (dict(inputs="elevator"), "sequence"),
    ],
)
def test_plant_validation_errors(change, match):
    p = sdof()
    fields = dict(A=p.A, B=p.B, C=p.C, D=p.D, inputs=p.inputs, outputs=p.outputs, states=p.states, name="t")
    fields.update(change)
    with pytest.raises(ModelError, match=match):
        Plant(**fields)


def test_index_errors():
    p = sdof()
    assert p.index("v") == 1 and p.index("elevator", "input") == 0
    with pytest.raises(ModelError):
        p.index("nope")
    with pytest.raises(ModelError):
        p.index("x", "bogus")


# ----------------------------------------------------------------- atmosphere

@pytest.mark.parametrize(
    "h, p_ref, t_ref, rho_ref",
    [  # U.S. Standard Atmosphere 1976 tables
        (0.0, 101325.0, 288.15, 1.2250),
        (5000.0, 54019.9, 255.65, 0.73612),
        (11000.0, 22632.1, 216.65, 0.36392),
        (15000.0, 12044.6, 216.65, 0.19367),
    ],
)
def test_isa_table(h, p_ref, t_ref, rho_ref):
    p, t, rho = isa(h)
    assert abs(p - p_ref) / p_ref < 2e-5
    assert abs(t - t_ref) < 1e-9
    assert abs(rho - rho_ref) / rho_ref < 2e-4


def test_flight_condition_of_the_paper():
    fc = flight_condition(0.85, 11069.0)
    assert abs(fc.pressure - 11069.0 / (0.7 * 0.85**2)) < 1e-9  # q = 0.7 p M^2
    assert abs(0.5 * fc.density * fc.speed**2 - 11069.0) < 1e-6
    # isothermal layer: h = 11 km + R T11 / g ln(p11 / p), table p11 = 22632.06 Pa
    h = 11000.0 + 287.05287 * 216.65 / 9.80665 * math.log(22632.06 / fc.pressure)
    assert abs(fc.altitude - h) < 0.5
    assert abs(fc.speed - 0.85 * math.sqrt(1.4 * 287.05287 * 216.65)) < 1e-9
    with pytest.raises(ModelError):
        flight_condition(1.2, 11069.0)
    with pytest.raises(ModelError):
        flight_condition(0.85, 100.0)  # above 20 km


def test_flight_condition_at_a_given_temperature_is_the_isa_one_at_the_isa_temperature():
    # Second method: in the isothermal layer (216.65 K) the ISA point of (M, q) has that
    # temperature, so both constructors must agree; and q = 0.5 rho V^2 by construction.
    isa_fc = flight_condition(0.85, 11069.0)
    fc = flight_condition_at_temperature(0.85, 11069.0, 216.65)
    for name in ("pressure", "density", "speed", "speed_of_sound", "altitude"):
        assert getattr(fc, name) == pytest.approx(getattr(isa_fc, name), rel=1e-14), name
    hot = flight_condition_at_temperature(0.85, 11069.0, 250.0)
    assert hot.pressure == pytest.approx(isa_fc.pressure, rel=1e-15)  # p follows from (M, q) alone
    assert 0.5 * hot.density * hot.speed**2 == pytest.approx(11069.0, rel=1e-14)
    assert math.isnan(flight_condition_at_temperature(0.85, 100.0, 216.65).altitude)  # p below the 20 km table
    with pytest.raises(ModelError):
        flight_condition_at_temperature(0.85, 11069.0, 0.0)


# ----------------------------------------------------------------- beam

def _uniform_points(beam, m_per_len, r_gyr, n_gauss=4):
    xg, wg = np.polynomial.legendre.leggauss(n_gauss)
    s, d, m = [], [], []
    for e in range(len(beam.nodes) - 1):
        a, b = beam.nodes[e], beam.nodes[e + 1]
        for x, wt in zip(xg, wg):
            se = 0.5 * (b - a) * x + 0.5 * (a + b)
            dm = m_per_len * 0.5 * (b - a) * wt
            s += [se, se]
            d += [r_gyr, -r_gyr]
            m += [dm / 2, dm / 2]
    return np.array(s), np.array(d), np.array(m)


def test_uniform_cantilever_bending_and_torsion_closed_forms():
    L, EI, GJ, mpl, r = 30.0, 2.0e9, 5.0e8, 400.0, 1.5
    beam = uniform_mesh(L, 24)
    k = beam.stiffness(lambda s: np.full_like(s, EI), lambda s: np.full_like(s, GJ))
    s, d, m = _uniform_points(beam, mpl, r)
    mm = beam.mass(s, d, m)
    om, _ = normal_modes(k, mm, 4, beam.height_rows(np.array([L]), np.array([0.0])))
    b1 = 1.875104 ** 2 * math.sqrt(EI / (mpl * L**4))
    b2 = 4.694091 ** 2 * math.sqrt(EI / (mpl * L**4))
    t1 = math.pi / (2 * L) * math.sqrt(GJ / (mpl * r * r))
    got = sorted(om)
    for ref in (b1, b2, t1):
        assert min(abs(g - ref) / ref for g in got) < 2e-3


def test_tip_mass_single_dof_sqrt_k_over_m():
    """A heavy tip mass on a light cantilever: w = sqrt(k/M) with k = 3 EI / L^3."""
    L, EI, M = 20.0, 1.0e8, 5000.0
    beam = uniform_mesh(L, 10)
    k = beam.stiffness(lambda s: np.full_like(s, EI), lambda s: np.full_like(s, 1e9))
    s, d, m = _uniform_points(beam, 1e-3 * M / L, 0.5)
    mm = beam.mass(np.append(s, L), np.append(d, 0.0), np.append(m, M))
    om, phi = normal_modes(k, mm, 1, beam.height_rows(np.array([L]), np.array([0.0])))
    ref = math.sqrt(3 * EI / L**3 / M)
    assert abs(om[0] - ref) / ref < 2e-3
    assert abs(phi[:, 0] @ mm @ phi[:, 0] - 1.0) < 1e-12
