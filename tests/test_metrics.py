"""Metrics against closed forms and the paper's printed numbers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dzvload import metrics


def test_total_absorbed_of_sine_is_four_amplitudes_per_period():
    # int_0^{2 pi k / w} |d/dt A sin(w t)| dt = 4 A k (closed form); the grid holds the extrema.
    w, amp, k = 3.0, 2.5, 3
    t = np.linspace(0.0, 2 * math.pi * k / w, 4 * k * 50 + 1)
    y = amp * np.sin(w * t) + 7.0  # a static offset must not matter
    assert metrics.total_absorbed(y) == pytest.approx(4 * amp * k, rel=1e-12)


def test_total_absorbed_matches_integral_of_abs_derivative():
    # Second method: trapezoid integral of |dy/dt| from the analytic derivative.
    t = np.linspace(0.0, 10.0, 200001)
    y = np.exp(-0.3 * t) * np.sin(4.0 * t)
    dy = np.exp(-0.3 * t) * (4.0 * np.cos(4.0 * t) - 0.3 * np.sin(4.0 * t))
    ref = np.trapezoid(np.abs(dy), t)
    assert metrics.total_absorbed(y) == pytest.approx(ref, rel=1e-6)


def test_total_absorbed_batched_shape():
    y = np.array([[0.0, 1.0, -1.0, 0.0], [0.0, 0.0, 0.0, 2.0]])
    np.testing.assert_allclose(metrics.total_absorbed(y), [4.0, 2.0])


def test_peak_incremental_and_total():
    y = np.array([[0.0, -3.0, 1.0], [0.0, 2.0, -1.0]])
    np.testing.assert_allclose(metrics.peak(y), [3.0, 2.0])
    # total load with static 1 g values 5 and -4: max |y + s|
    np.testing.assert_allclose(metrics.peak(y, np.array([5.0, -4.0])), [6.0, 5.0])


def test_reduction_eq26():
    assert metrics.reduction(10.0, 7.5) == pytest.approx(25.0)
    assert metrics.reduction(4.0, 5.0) == pytest.approx(-25.0)
    assert np.isnan(metrics.reduction(0.0, 1.0))


# Rows of Table A.2 (per-mass-case reductions) with the printed Average column.
TABLE_A2_ROWS = [
    ([48.40, 2.46, 41.84, 36.54, 61.47, 58.91, 58.92], 44.08),  # F_x - DZV
    ([22.86, 1.78, 18.98, 15.83, 26.76, 42.55, 42.98], 24.54),  # F_x - Butterworth
    ([2.56, 2.22, 1.57, 1.66, -0.47, -0.73, -0.43], 0.91),  # M_y - Notch
    ([38.78, 14.76, 36.03, 32.01, 51.61, 54.87, 54.86], 40.42),  # M_z - DZV
]


@pytest.mark.parametrize("row, printed", TABLE_A2_ROWS)
def test_average_reproduces_paper_average_column(row, printed):
    assert metrics.average(row) == pytest.approx(printed, abs=0.006)


def test_eta_z_law_eq17():
    np.testing.assert_allclose(metrics.eta_z_law(np.array([2.0]), np.array([4.0]), np.array([1.0])), [2.0])


def test_time_at_limit_sine_closed_form():
    # |sin t| >= sin(pi/3) on [0, 2 pi] for a total of 2 (2pi/3 - pi/3) = 2 pi / 3.
    t = np.linspace(0.0, 2 * math.pi, 600001)
    y = np.sin(t)
    lim = math.sin(math.pi / 3)
    got = metrics.time_at_limit(t, y, -lim, lim, rtol=0.0)
    assert got == pytest.approx(2 * math.pi / 3, abs=2e-5)
    assert metrics.time_at_limit(t, y, -np.inf, np.inf) == 0.0


def test_time_at_limit_is_exact_for_the_piecewise_linear_signal():
    # a triangle 0 -> 2 -> 0 is above 1 for half of [0, 2]; 0 -> -2 -> -2 below -1 for 1.5 s
    assert metrics.time_at_limit([0.0, 1.0, 2.0], [0.0, 2.0, 0.0], -1.0, 1.0, rtol=0.0) == pytest.approx(1.0, abs=1e-15)
    assert metrics.time_at_limit([0.0, 1.0, 2.0], [0.0, -2.0, -2.0], -1.0, 1.0, rtol=0.0) == pytest.approx(1.5, abs=1e-15)
    # asymmetric limits, batched: a ramp -1 -> 3 over 4 s spends 1 s above 2 and 0.5 s below -0.5
    y = np.array([[-1.0, 3.0], [3.0, -1.0]])
    np.testing.assert_allclose(metrics.time_at_limit([0.0, 4.0], y, -0.5, 2.0, rtol=0.0), [1.5, 1.5], atol=1e-15)
    # one sample on the limit between two below counts nothing (a point has no duration)
    assert metrics.time_at_limit([0.0, 1.0, 2.0], [0.0, 1.0, 0.0], -1.0, 1.0, rtol=0.0) == 0.0


def test_time_at_limit_of_a_clipped_sine_against_its_closed_form():
    # |clip(1.3 sin 2t)| is at 1 where |sin 2t| >= 1/1.3: arcs of (pi - 2 a)/2 per half period
    # pi/2 in t (a = asin(1/1.3)); [0, 4] s holds two half periods and the start of a third,
    # whose arc begins at 2t = 2 pi + a and is cut at 2t = 8. The sampled clip corners are
    # rounded over one step at each of the 5 arc ends: tolerance 5 dt.
    t = np.linspace(0.0, 4.0, 400001)
    x = np.clip(1.3 * np.sin(2.0 * t), -1.0, 1.0)
    a = np.arcsin(1 / 1.3)
    got = metrics.time_at_limit(t, x, -1.0, 1.0, rtol=1e-9)
    assert got == pytest.approx(2 * (np.pi - 2 * a) / 2 + (8.0 - 2 * np.pi - a) / 2, abs=5 * (t[1] - t[0]))


def test_peak_abs():
    assert metrics.peak_abs(np.array([0.1, -0.7, 0.3])) == pytest.approx(0.7)


def test_oscillation_index():
    # 0 -> 1 -> -1 -> 0 monotone between extremes: index 0
    assert metrics.oscillation_index(np.array([0.0, 1.0, -1.0, 0.0])) == pytest.approx(0.0)
    # one extra swing 0 -> 1 -> 0.5 -> 1 -> 0: TV = 3, range 1, index 0.5
    assert metrics.oscillation_index(np.array([0.0, 1.0, 0.5, 1.0, 0.0])) == pytest.approx(0.5)


def _pulse(t):
    return np.exp(-((t - 3.0) ** 2) / 0.5) * np.sin(2.0 * t)


@pytest.mark.parametrize("d, gain", [(0.0, 1.0), (0.1234, 1.0), (0.37, 0.4), (-0.21, 2.0)])
def test_response_delay_recovers_pure_shift(d, gain):
    t = np.arange(0.0, 10.0, 0.01)
    x = _pulse(t)
    y = gain * np.interp(t - d, t, x)  # exact shift of the piecewise-linear reference
    assert metrics.response_delay(t, x, y, max_lag=1.0) == pytest.approx(d, abs=1e-9)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_response_delay_refinement_equals_bounded_scalar_search(seed):
    """The closed-form sub-sample refinement finds the same maximum as scipy's bounded search."""
    from scipy.optimize import minimize_scalar

    rng = np.random.default_rng(seed)
    t = np.arange(0.0, 8.0, 0.02)
    x = _pulse(t)
    y = np.interp(t - 0.3 * rng.random() - 0.05, t, x) + 0.05 * rng.normal(size=t.size)
    got = metrics.response_delay(t, x, y, max_lag=1.0)
    m = round(got / 0.02)
    rho = lambda tau: -metrics._rho(y, np.interp(t - tau, t, x))  # noqa: E731
    best = min((minimize_scalar(rho, bounds=(lo, lo + 0.02), method="bounded", options={"xatol": 1e-12})
                for lo in ((m - 1) * 0.02, m * 0.02)), key=lambda r: r.fun)
    assert got == pytest.approx(best.x, abs=1e-8)
    assert -metrics._rho(y, np.interp(t - got, t, x)) <= best.fun + 1e-14


def test_response_delay_of_sampled_continuous_shift():
    # y sampled from the continuous signal: recovered within O(dt^2) interpolation error.
    t = np.arange(0.0, 10.0, 0.005)
    d = 0.2468
    assert metrics.response_delay(t, _pulse(t), _pulse(t - d), max_lag=1.0) == pytest.approx(d, abs=1e-4)


def test_response_delay_first_order_lag_of_slow_ramp():
    # A first-order lag tau follows a slow smooth pulse with a delay close to tau
    # (group delay of 1/(tau s + 1) at low frequency is tau).
    from scipy.signal import lsim

    tau = 0.05
    t = np.arange(0.0, 40.0, 0.01)
    x = np.exp(-((t - 20.0) ** 2) / 18.0)
    _, y, _ = lsim(([1.0], [tau, 1.0]), x, t)
    assert metrics.response_delay(t, x, y, max_lag=1.0) == pytest.approx(tau, rel=1e-2)


def test_response_delay_zero_signal_is_nan():
    t = np.arange(0.0, 1.0, 0.1)
    assert np.isnan(metrics.response_delay(t, np.zeros_like(t), np.ones_like(t), 0.5))


def test_fft_correlation_equals_numpy_direct():
    """The FFT 'valid' correlation used by response_delay equals numpy.correlate."""
    from dzvload.metrics import _correlate_valid

    rng = np.random.default_rng(3)
    a = rng.normal(size=257)
    v = rng.normal(size=200)
    assert np.allclose(_correlate_valid(a, v), np.correlate(a, v, "valid"), rtol=0, atol=1e-10)
