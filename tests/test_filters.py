"""Structural filters against the paper's printed filters, scipy.signal and closed forms."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from dzvload import filters
from dzvload.errors import InputError
from dzvload.filters import DCGainWarning

W0 = 5.94


def test_butterworth_at_5_94_is_eq20():
    f = filters.butterworth(2, W0)
    # Eq. 20: 35.28 / (s^2 + 8.4 s + 35.28)
    assert f.den[0] == 1.0
    assert round(f.den[1], 1) == 8.4 and round(f.den[2], 2) == 35.28 and round(f.num[0], 2) == 35.28
    assert f.den[1] == pytest.approx(math.sqrt(2) * W0, rel=1e-14)  # Eq. 19
    assert f.dc_gain == 1.0
    assert abs(f.freqresp(W0)) == pytest.approx(1 / math.sqrt(2), rel=1e-12)


@pytest.mark.parametrize("order", [1, 2, 3, 4, 6])
def test_butterworth_matches_scipy(order):
    from scipy.signal import butter

    b, a = butter(order, W0, analog=True)
    f = filters.butterworth(order, W0)
    assert np.allclose(f.den, a, rtol=1e-12) and np.allclose(f.num, b[-1:], rtol=1e-12)


@pytest.mark.parametrize("norm", ["phase", "delay", "mag"])
@pytest.mark.parametrize("order", [1, 2, 3, 5, 8])
def test_bessel_matches_scipy(order, norm):
    from scipy.signal import bessel

    b, a = bessel(order, W0, analog=True, norm=norm)
    f = filters.bessel(order, W0, norm)
    assert np.allclose(f.den, a / a[0], rtol=1e-10) and np.allclose(f.num, b[-1:] / a[0], rtol=1e-10)
    assert f.dc_gain == pytest.approx(1.0, abs=1e-14)


def test_bessel_second_order_and_eq22():
    # docs/paper-notes.md, item 4: phase-normalised 10.29 s, -3 dB at 5.94: 57.09/(s^2 + 13.09 s + 57.09);
    # Eq. 22 (10.8 s) is none of the standard normalisations.
    phase = filters.bessel(2, W0, "phase")
    assert phase.den[1] == pytest.approx(math.sqrt(3) * W0, rel=1e-13) and round(phase.den[1], 2) == 10.29
    mag = filters.bessel(2, W0, "mag")
    assert round(mag.den[1], 2) == 13.09 and round(mag.den[2], 2) == 57.09
    assert abs(mag.freqresp(W0)) == pytest.approx(1 / math.sqrt(2), rel=1e-12)
    delay = filters.bessel(2, W0, "delay")
    assert delay.dc_group_delay == pytest.approx(1 / W0, rel=1e-13)  # theta_2 = s^2 + 3 s + 3
    for f in (phase, mag, delay):
        assert abs(f.den[1] - 10.8) > 0.4


def test_notch_eq23_eq24_and_printed_eq25():
    q = 2.0 / W0  # Q w_p = 2 as in Eq. 25's denominator
    f = filters.notch(W0, q, rolloff=True)
    assert f.den == pytest.approx((1.0, 7.94, 47.1636, W0**3), rel=1e-12)  # w_p^3 = 209.6
    assert f.num == pytest.approx((W0, 0.0, W0**3), rel=1e-12)
    assert f.dc_gain == pytest.approx(1.0, abs=1e-14)
    assert abs(f.freqresp(W0)) < 1e-12  # the notch
    plain = filters.notch(W0, q, rolloff=False)
    assert plain.order == 2 and abs(plain.freqresp(1e3)) == pytest.approx(1.0, abs=1e-5)
    # Eq. 25 as printed: DC gain 5.94 -> warning and a flag (docs/paper-notes.md, item 3)
    with pytest.warns(DCGainWarning):
        e25 = filters.from_tf([5.94, 2.97, 209.6], [1.0, 7.94, 47.16, 35.28])
    assert e25.dc_gain == pytest.approx(209.6 / 35.28) and round(e25.dc_gain, 2) == 5.94
    assert e25.to_dict()["dc_gain_is_unity"] is False
    assert f.to_dict()["dc_gain_is_unity"] is True


def test_eq22_by_coefficients_has_unit_gain_and_no_warning():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        f = filters.from_tf([35.28], [1.0, 10.8, 35.28])
    assert f.dc_gain == 1.0


def _lsim_reference(f, t, u):
    from scipy.signal import lsim, tf2ss

    A, B, C, D = tf2ss(f.num, f.den)
    x0 = -np.linalg.solve(A, B[:, 0]) * u[0]
    _, y, _ = lsim((A, B, C, D), u, t, X0=x0, interp=True)
    return y


@pytest.mark.parametrize("make", [lambda: filters.butterworth(2, W0), lambda: filters.bessel(4, W0, "phase"),
                                  lambda: filters.notch(W0, 0.3367), lambda: filters.notch(W0, 0.5, rolloff=False)])
def test_apply_matches_scipy_lsim(make):
    # lsim with linear input interpolation is exact for piecewise-linear input too (second method)
    f = make()
    t = np.linspace(0.0, 4.0, 801)
    rng = np.random.default_rng(0)
    u = np.interp(t, np.linspace(0, 4, 41), rng.normal(size=41)) + 0.7
    assert np.allclose(f.apply(t, u), _lsim_reference(f, t, u), atol=1e-9)


def test_apply_nonuniform_grid_matches_ode_solution():
    from scipy.integrate import solve_ivp
    from scipy.signal import tf2ss

    f = filters.bessel(3, W0, "mag")
    rng = np.random.default_rng(1)
    t = np.sort(np.concatenate([[0.0, 3.0], rng.uniform(0, 3, 60)]))
    u = rng.normal(size=t.size)
    A, B, C, D = tf2ss(f.num, f.den)
    x0 = -np.linalg.solve(A, B[:, 0]) * u[0]
    sol = solve_ivp(lambda tt, x: A @ x + B[:, 0] * np.interp(tt, t, u), (0, 3), x0, t_eval=t, rtol=1e-11,
                    atol=1e-13, max_step=0.01)
    ref = (C @ sol.y)[0] + D[0, 0] * u
    assert np.allclose(f.apply(t, u), ref, atol=1e-8)


def test_steady_state_start_and_first_order_step():
    f = filters.butterworth(1, 2.0)  # 2 / (s + 2): step 1 - exp(-2 t)
    t = np.array([-1.0, 0.0, 0.1, 0.5, 2.0])
    assert np.allclose(f.step(t), np.where(t < 0, 0, 1 - np.exp(-2 * np.maximum(t, 0))), atol=1e-14)
    t = np.linspace(0, 5, 101)
    assert np.allclose(filters.notch(W0, 0.4).apply(t, np.full(t.size, -2.5)), -2.5, atol=1e-12)
    with pytest.warns(DCGainWarning):
        g = filters.from_tf([3.0], [1.0, 1.0])
    assert np.allclose(g.apply(t, np.ones(t.size)), 3.0, atol=1e-12)


def test_notch_step_is_not_monotone_unlike_butterworth():
    # section 2: the notch gives a non-monotonic step response
    t = np.linspace(0, 6, 3001)
    assert np.any(np.diff(filters.notch(W0, 0.3367).step(t)) < -1e-6)
    assert np.all(np.diff(filters.butterworth(1, W0).step(t)) >= -1e-15)


def test_filter_input_errors():
    cases = [
        (lambda: filters.butterworth(0, W0), "order"),
        (lambda: filters.butterworth(2.5, W0), "order"),
        (lambda: filters.butterworth(2, -1.0), "omega"),
        (lambda: filters.bessel(2, W0, "fast"), "norm"),
        (lambda: filters.notch(W0, 0.0), "q"),
        (lambda: filters.from_tf([1.0, 0.0, 0.0], [1.0, 1.0]), "num"),
        (lambda: filters.from_tf([1.0], [1.0, -1.0]), "den"),
        (lambda: filters.from_tf([1.0], [1.0, 1.0, 0.0]), "den"),
        (lambda: filters.from_tf(["x"], [1.0]), "num"),
        (lambda: filters.design("chebyshev", order=2, omega=W0), "type"),
    ]
    for make, where in cases:
        with pytest.raises(InputError) as err:
            make()
        assert err.value.where == where


@settings(max_examples=15, deadline=None)
@given(order=st.integers(1, 6), omega=st.floats(0.5, 50.0), norm=st.sampled_from(filters.BESSEL_NORMS))
def test_property_unit_dc_gain_and_stability(order, omega, norm):
    for f in (filters.butterworth(order, omega), filters.bessel(order, omega, norm)):
        assert f.dc_gain == pytest.approx(1.0, abs=1e-12)
        assert np.all(f.poles.real < 0)
        assert abs(f.freqresp(0.0)) == pytest.approx(1.0, abs=1e-12)


def test_design_by_name_locates_bad_parameters():
    f = filters.design("bessel", omega=W0, norm="mag")
    assert f.order == 2 and f.params["norm"] == "mag"
    with pytest.raises(InputError) as err:
        filters.design("notch", omega=W0, Q=0.3)
    assert err.value.where == "Q"
    with pytest.raises(InputError) as err:
        filters.design("notch", omega=W0)
    assert err.value.where == "q"


@pytest.mark.parametrize("make", [
    lambda: filters.notch(5.94, 2 / 5.94),
    lambda: filters.butterworth(8, 3.0),
    lambda: filters.bessel(6, 5.94, "mag"),
    lambda: filters.from_tf([5.94, 2.97, 209.6], [1, 7.94, 47.16, 35.28]),  # Eq. 25 as printed
])
def test_uniform_grid_fast_path_matches_scipy_lsim(make):
    """The vectorised modal FOH path of apply() against scipy.signal.lsim (linear interpolation)."""
    import warnings

    import scipy.signal

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        f = make()
    t = np.arange(0.0, 12.0 + 5e-4, 1e-3)
    u = 0.3 + np.interp(t, [0, 1, 1.2, 3, 3.4, 5, 5.2], [0, 0, 1, 1, -1, -1, 0])
    y = f.apply(t, u)
    _, y_ref, _ = scipy.signal.lsim((f.num, f.den), u - u[0], t)
    y_ref = y_ref + f.dc_gain * u[0]
    assert np.max(np.abs(y - y_ref)) <= 1e-9 * np.max(np.abs(y_ref))


@given(st.integers(1, 6), st.integers(0, 6), st.integers(0, 2**32 - 1))
@settings(max_examples=60, deadline=None)
def test_canonical_form_realises_the_transfer_function(n, m, seed):
    # the loop's realisation of a prefilter against N(s)/D(s) evaluated directly, and
    # against scipy.signal.tf2ss's realisation (a second method) at the same points
    from scipy.signal import tf2ss

    from dzvload.sim.loop import canonical_form

    m = min(m, n)
    rng = np.random.default_rng(seed)
    den, num = rng.normal(size=n + 1), rng.normal(size=m + 1)
    den[0] = np.sign(den[0]) * (0.5 + abs(den[0]))
    A, B, C, D = canonical_form(num, den)
    assert A.shape == (n, n) and B.shape == (n, 1) and C.shape == (1, n) and D.shape == (1, 1)
    As, Bs, Cs, Ds = tf2ss(num, den)
    for s in (0.3j, 1.0 + 2.0j, -0.7 + 5.0j):
        h = (C @ np.linalg.solve(s * np.eye(n) - A, B))[0, 0] + D[0, 0]
        hs = (Cs @ np.linalg.solve(s * np.eye(n) - As, Bs))[0, 0] + Ds[0, 0]
        exact = np.polyval(num, s) / np.polyval(den, s)
        assert abs(h - exact) <= 1e-9 * max(1.0, abs(exact))
        assert abs(h - hs) <= 1e-9 * max(1.0, abs(exact))


def test_canonical_form_of_a_constant_has_no_state():
    from dzvload.sim.loop import canonical_form

    A, B, C, D = canonical_form([3.0], [1.5])
    assert A.shape == (0, 0) and B.shape == (0, 1) and C.shape == (1, 0) and D[0, 0] == 2.0
    with pytest.raises(InputError):
        canonical_form([1.0, 2.0, 3.0], [1.0, 1.0])
