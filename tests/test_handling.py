"""Handling, delay and actuator metrics against closed forms."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from dzvload.errors import InputError
from dzvload.fatigue import damage_equivalent_load
from dzvload.handling import (
    actuator_metrics,
    attitude_dropback,
    compute_extra_metrics,
    end_time,
    onset_time,
    phase_delay,
    pitch_rate_metrics,
    rows_to_frame,
    signals_from_timeseries,
)


class _TF:
    """Rational transfer function num/den (s) evaluated with scipy.signal.freqs."""

    def __init__(self, num, den, delay=0.0):
        self.num, self.den, self.delay = num, den, delay

    def freqresp(self, w):
        w = np.asarray(w, dtype=float)
        _, h = signal.freqs(self.num, self.den, worN=w)
        return h * np.exp(-1j * w * self.delay)


def _first_order_q(t, d, tau, t_back):
    """q = 1 - exp(-(t-d)/tau) from d, then falling linearly to -1 after t_back."""
    q = np.where(t > d, 1.0 - np.exp(-(t - d) / tau), 0.0)
    return np.where(t > t_back, q[np.searchsorted(t, t_back)] - 2.0 * (t - t_back), q)


def test_pitch_rate_first_order_closed_forms():
    # Dead time d then first-order rise (tau): max slope at t = d, tangent meets 0 at d
    # -> effective delay d - t0; rise time 10-90 % = tau ln 9; peak |q| = 1 + ... the
    # linear fall to -1.
    t = np.linspace(0.0, 10.0, 20001)
    d, tau, t0 = 0.7, 0.25, 0.2
    q = np.clip(_first_order_q(t, d, tau, 6.0), -1.0, None)
    m = pitch_rate_metrics(t, q, t0)
    assert m["pitch_rate_time_delay"] == pytest.approx(d - t0, abs=1e-3)
    assert m["pitch_rate_rise_time"] == pytest.approx(tau * np.log(9.0), rel=1e-3)
    assert m["pitch_rate_peak"] == pytest.approx(1.0, abs=1e-9)


def test_pitch_rate_negative_first_lobe_is_measured_the_same():
    t = np.linspace(0.0, 10.0, 20001)
    q = -np.clip(_first_order_q(t, 0.7, 0.25, 6.0), -1.0, None)
    m = pitch_rate_metrics(t, q, 0.0)
    assert m["pitch_rate_time_delay"] == pytest.approx(0.7, abs=1e-3)
    assert m["pitch_rate_rise_time"] == pytest.approx(0.25 * np.log(9.0), rel=1e-3)


def test_pitch_rate_second_order_rise_time_second_method():
    # Step response of w^2/(s^2+2 z w s+w^2), first lobe to its overshoot peak: compare
    # with the 10-90 % crossings found by a root finder on the analytic response.
    from scipy.optimize import brentq

    wn, z = 3.0, 0.5
    wd = wn * np.sqrt(1 - z**2)
    phi = np.arccos(z)

    def y(t):
        return 1 - np.exp(-z * wn * t) * np.sin(wd * t + phi) / np.sqrt(1 - z**2)

    tp = np.pi / wd
    ypk = y(tp)
    t = np.linspace(0.0, 2.5 * tp, 50001)
    q = np.where(t < 2.0 * tp, y(t), np.maximum(y(2.0 * tp) - 40 * (t - 2.0 * tp), -0.5))  # sign change
    m = pitch_rate_metrics(t, q)
    t10 = brentq(lambda s: y(s) - 0.1 * ypk, 1e-6, tp)
    t90 = brentq(lambda s: y(s) - 0.9 * ypk, 1e-6, tp)
    assert m["pitch_rate_rise_time"] == pytest.approx(t90 - t10, rel=1e-4)
    # steepest point of a 2nd-order step: y'' = 0 at t* = phi/wd... tangent intercept
    ts = np.arctan(np.sqrt(1 - z**2) / z) / wd
    slope = wn / np.sqrt(1 - z**2) * np.exp(-z * wn * ts) * np.sin(wd * ts)
    assert m["pitch_rate_time_delay"] == pytest.approx(ts - y(ts) / slope, abs=1e-4)


def test_onset_and_end_of_a_push_pull():
    t = np.linspace(0.0, 10.0, 1001)
    u = np.interp(t, [0, 1, 2, 3, 4, 5], [0, 0, 1, -1, 0, 0])
    assert onset_time(t, u, fraction=0.015) == pytest.approx(1.02, abs=1e-9)
    assert end_time(t, u, fraction=0.015) == pytest.approx(3.98, abs=1e-9)
    assert np.isnan(onset_time(t, np.zeros_like(t)))


def _theta(t, te, a, tau1, tau2):
    """Ramp to 1 at te, then 1 + a (exp(-s/tau1) - exp(-s/tau2)) after it (s = t - te)."""
    s = np.clip(t - te, 0.0, None)
    return np.where(t < te, t / te, 1.0 + a * (np.exp(-s / tau1) - np.exp(-s / tau2)))


def test_dropback_closed_form_peak():
    te, a, tau1, tau2 = 2.0, 0.5, 1.0, 0.25
    t = np.linspace(0.0, 40.0, 400001)
    th = _theta(t, te, a, tau1, tau2)
    s_pk = np.log(tau1 / tau2) * tau1 * tau2 / (tau1 - tau2)
    th_pk = 1.0 + a * (np.exp(-s_pk / tau1) - np.exp(-s_pk / tau2))
    assert attitude_dropback(t, th, 0.0, te) == pytest.approx(th_pk - th[-1], abs=1e-8)
    assert th_pk - th[-1] > 0


def test_dropback_negative_when_attitude_keeps_going():
    t = np.linspace(0.0, 10.0, 1001)
    th = np.where(t < 2.0, 0.5 * t, 1.0 + 0.1 * (t - 2.0))  # still climbing at the end
    assert attitude_dropback(t, th, 0.0, 2.0) == pytest.approx(1.0 - th[-1], abs=1e-12)


def test_phase_delay_closed_forms():
    T, tau, wp = 0.4, 0.3, 5.94
    delay = _TF([1.0], [1.0], delay=T)
    lag = _TF([1.0], [tau, 1.0])
    butter = _TF([wp**2], [1.0, np.sqrt(2) * wp, wp**2])
    assert phase_delay(delay) == pytest.approx(T, rel=1e-9)
    assert phase_delay(delay, w_ref=20.0) == pytest.approx(T, rel=1e-9)  # 8 rad: unwrapped
    assert phase_delay(lag) == pytest.approx(tau, rel=1e-6)
    assert phase_delay(lag, w_ref=2.0) == pytest.approx(np.arctan(2.0 * tau) / 2.0, rel=1e-9)
    assert phase_delay(butter) == pytest.approx(np.sqrt(2) / wp, rel=1e-6)
    with pytest.raises(InputError):
        phase_delay(lag, w_ref=-1.0)


def test_phase_delay_of_the_library_shapers_closed_forms():
    # ZV (Eq. 3-4): S = A + (1-A) e^{-sT}, A = 1/(1+K), K = exp(-zeta pi/sqrt(1-zeta^2)),
    # T = pi/(w sqrt(1-zeta^2)); DC group delay = (1-A) T.
    # D^alpha ZV (Eq. 2, 6): the distributed part's centroid is (1+alpha) T/2, so the DC
    # group delay is (1-A)(1+alpha) T/2, with (A, T) from the library's design.
    from dzvload import shapers

    w, z = 5.94, 0.1
    K = np.exp(-z * np.pi / np.sqrt(1 - z**2))
    A, T = 1 / (1 + K), np.pi / (w * np.sqrt(1 - z**2))
    assert phase_delay(shapers.design("zv", w, z)) == pytest.approx((1 - A) * T, rel=1e-6)
    A2, T2 = shapers.dazv(w, z, 0.25)
    assert phase_delay(shapers.design("dzv", w, z, alpha=0.25)) == pytest.approx((1 - A2) * 1.25 * T2 / 2, rel=1e-6)
    # Eq. 18 as printed: A = 0.4254, T = 0.4020 s, alpha = 0.25
    eq18 = shapers.from_params(0.4254, 0.4020, 0.25)
    assert phase_delay(eq18) == pytest.approx((1 - 0.4254) * 1.25 * 0.4020 / 2, rel=1e-6)


def test_actuator_metrics_rate_limited_ramp():
    # Position ramps at the rate limit for 0.5 s, holds at the position limit for 1 s.
    rl, pl = np.radians(30.0), np.radians(15.0)
    t = np.linspace(0.0, 3.0, 3001)
    pos = np.clip(rl * t, 0.0, pl)  # reaches pl at t = 0.5
    pos = np.where(t > 1.5, np.clip(pl - rl * (t - 1.5), 0.0, None), pos)
    rate = np.gradient(pos, t)
    m = actuator_metrics(t, pos, rate, position_limit=pl, rate_limit=rl)
    assert m["peak_position"] == pytest.approx(pl)
    assert m["peak_rate"] == pytest.approx(rl, rel=1e-9)
    assert m["time_at_position_limit"] == pytest.approx(1.0, abs=2e-3)
    assert m["time_at_rate_limit"] == pytest.approx(1.0, abs=3e-3)  # 0.5 up + 0.5 down


def _synthetic_case(t, amp, shift):
    sig = {}
    for name in ("Fx", "Fy", "Fz", "Mx", "My", "Mz"):
        sig[name] = -amp * np.cos(2 * np.pi * t)  # 10 full cycles of range 2 amp
    g = np.exp(-((t - 3.0 - shift) ** 2)) * np.sin(1.5 * (t - shift))
    sig["q"] = g
    sig["theta"] = np.cumsum(g) * (t[1] - t[0])
    sig["elevator"] = 0.1 * g
    sig["elevator_rate"] = np.gradient(sig["elevator"], t)
    return sig


def test_compute_extra_metrics_rows_and_values():
    t = np.linspace(0.0, 10.0, 2001)
    cases = {("1", "none"): _synthetic_case(t, 2.0, 0.0), ("1", "dzv"): _synthetic_case(t, 1.0, 0.25)}
    pilot = np.interp(t, [0, 1, 2, 3, 4, 10], [0, 0, 1, -1, 0, 0])
    lag = _TF([1.0], [0.3, 1.0])
    rows = compute_extra_metrics(t, cases, pilot=pilot, elements={"none": None, "dzv": lag},
                                 position_limit=0.5, rate_limit=1.0, actuator=True)
    df = rows_to_frame(rows)
    assert list(df.columns) == ["mass_case", "controller", "signal", "metric", "value", "unit"]
    get = df.set_index(["mass_case", "controller", "signal", "metric"])["value"]
    # DEL of 10 cycles of range 2 amp with N_eq = 1: 2 amp 10^(1/4); halving amp -> 50 %
    assert get[("1", "none", "Fx", "del")] == pytest.approx(4.0 * 10 ** 0.25, rel=1e-6)
    assert get[("1", "dzv", "Mz", "del_reduction")] == pytest.approx(50.0, rel=1e-9)
    assert get[("1", "dzv", "feedforward", "phase_delay")] == pytest.approx(0.3, rel=1e-6)
    assert get[("1", "none", "feedforward", "phase_delay")] == 0.0
    assert ("1", "none", "Fx", "del_reduction") not in get.index
    no_act = rows_to_frame(compute_extra_metrics(t, cases, pilot=pilot))
    assert not set(no_act.metric) & {"peak_rate", "time_at_rate_limit", "peak_position", "time_at_position_limit"}
    assert get[("1", "dzv", "elevator", "time_at_position_limit")] == 0.0
    assert get[("1", "none", "Fy", "del")] == pytest.approx(damage_equivalent_load(cases[("1", "none")]["Fy"]))
    units = df.set_index("metric")["unit"].to_dict()
    assert units["pitch_rate_time_delay"] == "s" and units["del_reduction"] == "%"


def test_signals_from_timeseries_splits_keys():
    t = np.arange(3.0)
    arrays = {"time": t, "1/none/Fx": t * 2, "1/dzv/Fx": t * 3}
    time, cases = signals_from_timeseries(arrays)
    assert list(cases) == [("1", "none"), ("1", "dzv")]
    assert cases[("1", "dzv")]["Fx"].tolist() == [0.0, 3.0, 6.0]
    with pytest.raises(InputError):
        signals_from_timeseries({"time": t, "bad": t})
