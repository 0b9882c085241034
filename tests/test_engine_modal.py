"""The engine's modal realisation (dzvload.sim.modal + the compiled kernel).

Checked against independent methods: the fine-step reference integration
(dzvload.sim.reference, solve_ivp) and the dense realisation (scipy's expm of every mode)
on a 210-state flexible model with the rate limit and the position limit active; the
modal sub-step maps against expm; the phi functions against their closed forms.
"""

import math

import numpy as np
import pytest
import scipy.linalg
from test_engine_plants import make_large_plant, make_plant

from dzvload.sim import MODE_NAMES, Actuator, ClosedLoop, Controller, cas, modal, sas, simulate
from dzvload.sim.engine import check_loop
from dzvload.sim.equations import equations
from dzvload.sim.reference import reference_simulate

KNOTS_T = [0.0, 0.2, 0.4, 1.2, 1.6, 2.4, 2.6, 100.0]  # push-pull, knots on the grid
KNOTS_V = [0.0, 0.0, 1.0, 1.0, -1.0, -1.0, 0.0, 0.0]
LIMIT_MODES = {"rate_up", "rate_down"}


def _grid(T, dt):
    return np.arange(round(T / dt) + 1) * dt


@pytest.fixture(scope="module")
def big_plant():
    plant = make_large_plant(m_alpha=2.0, seed=3)
    assert plant.A.shape == (210, 210)
    return plant


@pytest.fixture(scope="module")
def big(big_plant):
    """210-state statically unstable flexible aircraft + SAS, lagged actuator, push-pull."""
    loop = ClosedLoop(big_plant, sas(1.0, 0.3), Actuator.paper_elevator(0.05), label="big")
    t = _grid(2.8, 2e-3)
    r = 0.6 * np.interp(t, KNOTS_T, KNOTS_V)
    modal_res = simulate([loop], t, r[None], method="modal")
    dense_res = simulate([loop], t, r[None], method="dense")
    return loop, t, r, modal_res, dense_res


def test_big_model_drives_both_limits(big):
    _, _, _, res, _ = big
    assert res.method == "modal"
    modes = {MODE_NAMES[m] for m in np.unique(res.modes)}
    assert LIMIT_MODES <= modes and modes & {"saturated_high", "saturated_low"}
    limit = np.radians(30.0)
    assert np.abs(res.signals["elevator_cmd"]).max() > 1.2 * limit            # commanded beyond the limit
    assert np.abs(res.signals["elevator"]).max() > 0.95 * limit               # ... and moving up to it
    assert (np.abs(np.abs(res.signals["elevator_rate"]) - limit) < 1e-9).sum() > 100  # rate-limited spans


def test_modal_and_dense_match_the_reference_on_210_states(big):
    loop, t, r, mo, de = big
    ref = reference_simulate(loop, t, r, max_step=2e-3)
    for name, expected in ref.items():
        peak = np.abs(expected).max()
        for res in (mo, de):
            err = np.abs(res.signals[name][0] - expected).max() / peak
            assert err <= 1e-4, (res.method, name, err)


def test_modal_equals_dense_to_rounding_on_210_states(big):
    _, _, _, mo, de = big
    np.testing.assert_array_equal(mo.modes, de.modes)
    for name, v in de.signals.items():
        np.testing.assert_allclose(mo.signals[name], v, rtol=0, atol=1e-8 * np.abs(v).max(), err_msg=name)


@pytest.mark.parametrize("ctrl", ["sas", "cas"])
def test_modal_equals_dense_ideal_actuator_210_states(ctrl):
    loop = ClosedLoop(make_large_plant(m_alpha=-4.0, seed=1), sas(1.0, 0.3) if ctrl == "sas" else cas(-0.5, -1.0, 0.5),
                      Actuator.paper_elevator(0.0))
    t = _grid(2.8, 2e-3)
    r = (0.6 if ctrl == "sas" else 0.5) * np.interp(t, KNOTS_T, KNOTS_V)
    mo = simulate([loop], t, r[None], method="modal")
    de = simulate([loop], t, r[None], method="dense")
    assert mo.method == "modal" and LIMIT_MODES <= {MODE_NAMES[m] for m in np.unique(mo.modes)}
    np.testing.assert_array_equal(mo.modes, de.modes)
    for name, v in de.signals.items():
        np.testing.assert_allclose(mo.signals[name], v, rtol=0, atol=1e-8 * np.abs(v).max(), err_msg=name)


def test_modal_batch_equals_single_runs_exactly():
    a = ClosedLoop(make_plant(m_alpha=2.0), sas(1.0, 0.3), Actuator.paper_elevator(0.05), label="a")
    b = ClosedLoop(make_plant(n_modes=2), cas(-0.5, -1.0, 0.5), Actuator.paper_elevator(0.0), label="b")
    c = ClosedLoop(make_plant(n_modes=4, lag=True), sas(0.5, 0.2), Actuator.paper_elevator(0.03), label="c")
    loops = [a, b, c, a]
    t = _grid(3.0, 2e-3)
    base = np.interp(t, [0, 0.3, 0.5, 1.5, 1.9, 2.5, 100], [0, 0, 1, 1, -1, 0, 0])
    ref = np.stack([0.6 * base, 1.0 * base, 1.0 * base, 0.3 * base])
    batch = simulate(loops, t, ref, method="modal")
    dense = simulate(loops, t, ref, method="dense")
    assert batch.method == "modal" and len(set(np.unique(batch.modes))) == 5
    np.testing.assert_array_equal(batch.modes, dense.modes)
    for i, loop in enumerate(loops):
        single = simulate([loop], t, ref[i:i + 1], method="modal")
        for name, v in batch.signals.items():
            assert np.array_equal(v[i], single.signals[name][0]), (i, name)
            scale = np.abs(dense.signals[name][i]).max()
            np.testing.assert_allclose(v[i], dense.signals[name][i], rtol=0, atol=1e-9 * scale, err_msg=name)
    # a recorded signal does not depend on which others are recorded (either realisation)
    for method, full in (("modal", batch), ("dense", dense)):
        for record in (["alpha", "My", "elevator_rate"], ["My"], ["theta", "alpha", "q", "Fz", "eta_z_law"]):
            part = simulate(loops, t, ref, record=record, method=method)
            assert list(part.signals) == record
            for name, v in part.signals.items():
                assert np.array_equal(v, full.signals[name]), (method, record, name)


# ---------------------------------------------------------------- building blocks
def test_phi_functions_match_closed_forms():
    z = np.array([0.3 + 0.4j, -0.45, 1e-9 + 0j, 0.0, -0.2 - 0.1j, 2.5 - 1.0j])
    P = modal.phi_table(z, 6)
    nz = z[np.abs(z) > 1e-3]
    np.testing.assert_allclose(P[0], np.exp(z), rtol=1e-15)
    np.testing.assert_allclose(P[1][np.abs(z) > 1e-3], (np.exp(nz) - 1) / nz, rtol=1e-14)
    np.testing.assert_allclose(P[2][np.abs(z) > 1e-3], (np.exp(nz) - 1 - nz) / nz ** 2, rtol=1e-13)
    for j in range(7):
        assert P[j][3] == pytest.approx(1.0 / math.factorial(j), rel=1e-15)  # phi_j(0) = 1/j!
    # phi_j(z) = z phi_(j+1)(z) + 1/j!
    for j in range(6):
        np.testing.assert_allclose(P[j], z * P[j + 1] + 1.0 / math.factorial(j), rtol=1e-14)


@pytest.mark.parametrize("tau", [0.05, 0.0])
def test_modal_step_maps_equal_expm_in_every_mode(tau):
    loop = ClosedLoop(make_plant(m_alpha=2.0, n_modes=4, lag=True), cas(-0.5, -1.0, 0.5), Actuator.paper_elevator(tau))
    dt = 2e-3
    check_loop(loop, dt, "x")
    md = modal.realise(loop, dt)
    eq = equations(loop)
    rng = np.random.default_rng(0)
    nz = eq.nz
    for m in range(5):
        for h, full in ((dt, True), (dt, False), (0.37 * dt, False)):
            w = rng.standard_normal(eq.nw)
            w[nz + 2] = 1.0
            if eq.alg[m] is not None:  # an algebraic delta starts consistent with the mode
                w[nz - 1] = eq.alg[m] @ w
            expected = scipy.linalg.expm(eq.omega[m] * h) @ w
            if eq.alg[m] is not None:
                expected[nz - 1] = eq.alg[m] @ expected
            got = md.to_physical(md.advance(m, h, md.from_physical(w), full=full))
            np.testing.assert_allclose(got, expected, rtol=0, atol=1e-11 * np.abs(expected).max(),
                                       err_msg=f"mode {MODE_NAMES[m]} h={h} full={full}")
        # derivative of the extended state: Omega w
        w = rng.standard_normal(eq.nw)
        w[nz + 2] = 1.0
        if eq.alg[m] is not None:
            w[nz - 1] = eq.alg[m] @ w
        np.testing.assert_allclose(md.to_physical(md.deriv(m, md.from_physical(w)))[: nz + 2],
                                   (eq.omega[m] @ w)[: nz + 2], rtol=0, atol=1e-10 * np.abs(eq.omega[m] @ w).max())


def test_rank_one_bound_covers_the_other_modes_spectrum(big_plant):
    exact = float(np.abs(np.linalg.eigvals(big_plant.A)).max())
    for tau in (0.05, 0.0):
        loop = ClosedLoop(big_plant, sas(1.0, 0.3), Actuator.paper_elevator(tau))
        bound = modal.rank_one_radius_bound(loop)
        assert max(exact, 1.0 / 0.05 if tau else 0.0) <= bound < 3.0 * exact


def test_defective_loop_falls_back_to_the_dense_realisation():
    """A Jordan block the feedback does not see: no eigenvector basis, so no modal form."""
    p = make_plant(m_alpha=-4.0)
    n = p.A.shape[0]
    A = np.zeros((n + 2, n + 2))
    A[:n, :n] = p.A
    A[n:, n:] = [[-3.0, 1.0], [0.0, -3.0]]  # defective, driven by the elevator, not fed back
    B = np.vstack([p.B, [[0.0, 0.0], [2.0, 0.0]]])
    C = np.hstack([p.C, np.zeros((p.C.shape[0], 2))])
    C[4, n] = 1.0e3
    p.A, p.B, p.C = A, B, C
    loop = ClosedLoop(p, Controller([], np.zeros((0, 2)), np.zeros((1, 0)), [[1.0, 1.0]], ("alpha",)),
                      Actuator.paper_elevator(0.05))
    t = _grid(2.0, 2e-3)
    r = 0.6 * np.interp(t, KNOTS_T, KNOTS_V)
    assert modal.realise(loop, 2e-3) is None
    res = simulate([loop], t, r[None], method="modal")
    assert res.method == "dense"
    ref = reference_simulate(loop, t, r, record=["Fz", "elevator"])
    for name in ("Fz", "elevator"):
        assert np.abs(res.signals[name][0] - ref[name]).max() <= 1e-4 * np.abs(ref[name]).max()


def test_the_deflection_never_leaves_its_limits_even_in_a_departure():
    """A statically unstable aircraft held in position saturation departs (its states grow
    by orders of magnitude); the recorded deflection still stays within the limits exactly,
    on both realisations (rounding in the growing modal coordinates once carried it 8e-6 rad
    past -30 deg)."""
    plant = make_large_plant(n_modes=13, n_lag=4, m_alpha=4.0, seed=2)
    act = Actuator.paper_elevator(0.05)
    loop = ClosedLoop(plant, sas(1.0, 0.3), act)
    t = _grid(20.0, 1e-3)
    ref = np.radians(60.0) * np.interp(t, [0.0, 1.0, 1.1, 3.1, 3.3, 5.3, 5.4, 100.0], [0, 0, -1, -1, 1, 1, 0, 0])
    for method in ("modal", "dense"):
        res = simulate([loop], t, ref[None], method=method)
        assert np.abs(res.signals["q"]).max() > 1e3  # departed
        d = res.signals["elevator"]
        assert d.min() >= act.pos_min and d.max() <= act.pos_max, method
