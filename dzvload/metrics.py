"""Metrics of a study: pure functions on sampled responses.

All functions take signals with time on the last axis (``(..., N)``; the engine's
``(batch, N)`` arrays work as they are) and reduce over it. Units follow the signal:
a peak of a force is in N, its total absorbed load is in N as well (Eq. 27 integrates
``|dF/dt|`` over time), reductions are in per cent, delays and times in s.

Definitions
-----------
peak
    ``max_t |y(t) + y_static|``; ``y_static = 0`` gives the incremental peak, the
    static 1 g load of the mass case gives the peak of the total load.
total absorbed (Eq. 27)
    ``int_0^T |dy/dt| dt``, computed exactly for the piecewise-linear signal through
    the samples: the total variation ``sum_n |y[n+1] - y[n]|`` (no numerical
    derivative, no smoothing). A static offset does not change it.
reduction (Eq. 26)
    ``100 (m_ref - m) / m_ref`` [%] of a metric ``m`` against the reference ``m_ref``
    (the SAS-only aircraft, controller ``none``). Positive: the controller lowers it.
eta_z law (Eq. 17)
    ``0.5 nz_tip_left + 0.5 nz_tip_right - nz_cg``.
response delay
    The lag ``tau`` [s] that maximises the normalised cross-correlation
    ``rho(tau) = <y, x_tau> / (|y| |x_tau|)`` on the simulation window, where
    ``x_tau(t) = x(t - tau)`` is the reference response shifted by ``tau`` (piecewise
    linear between samples, at rest at ``x(t0)`` before the window and held at its
    last value after it). Positive: ``y`` lags the reference. For ``y(t) = g x(t - d)``
    with ``g > 0`` the maximum ``rho = 1`` is reached exactly at ``tau = d``, whatever
    the gain ``g``, so the delay measures timing, not amplitude. Searched on integer
    sample lags within ``+-max_lag``, then refined continuously within one sample
    (in closed form: between two sample lags ``rho`` is a linear function over the
    root of a quadratic, whose stationary point solves a linear equation).
time at limit
    Time during which a signal is at (or beyond) a limit, within a relative tolerance,
    measured exactly on the signal linear between its samples. Against the continuous
    signal the error is below one step at each entry into or exit from the limit.
oscillation index
    ``TV(y) / (2 (max y - min y)) - 1`` (dimensionless). A response that starts and
    ends at the same value has ``TV >= 2 (max - min)``; the index is 0 when the
    response only goes once to each extreme and back (quasi-static), and grows with
    every extra oscillation. Used by the report to tell mode-driven loads from
    quasi-static ones.
"""

from __future__ import annotations

import numpy as np


def peak(y: np.ndarray, static: float | np.ndarray = 0.0) -> np.ndarray:
    """Peak magnitude ``max_t |y + static|``.

    Parameters
    ----------
    y : array_like, shape (..., N)
        Incremental response (unit of the signal, e.g. N or N·m).
    static : float or array_like, shape (...)
        Static 1 g value added before taking the magnitude (same unit); 0 for the
        incremental peak.

    Returns
    -------
    numpy.ndarray, shape (...)
        The peak (same unit as *y*).
    """
    y = np.asarray(y, dtype=float)
    s = np.asarray(static, dtype=float)[..., None]
    return np.max(np.abs(y + s), axis=-1)


def total_absorbed(y: np.ndarray) -> np.ndarray:
    """Total absorbed load, Eq. 27: ``int |dy/dt| dt`` as the total variation of the samples.

    Parameters
    ----------
    y : array_like, shape (..., N)
        Response samples (unit U, e.g. N).

    Returns
    -------
    numpy.ndarray, shape (...)
        ``sum_n |y[n+1] - y[n]|`` [U], exact for the piecewise-linear signal through
        the samples.
    """
    y = np.asarray(y, dtype=float)
    return np.sum(np.abs(np.diff(y, axis=-1)), axis=-1)


def reduction(reference: np.ndarray, value: np.ndarray) -> np.ndarray:
    """Reduction in per cent, Eq. 26: ``100 (reference - value) / reference``.

    Parameters
    ----------
    reference : array_like
        Metric of the SAS-only aircraft (any unit, > 0 for a defined result).
    value : array_like
        Same metric with the feed-forward element (same unit).

    Returns
    -------
    numpy.ndarray
        Reduction [%]; NaN where the reference is 0.
    """
    ref = np.asarray(reference, dtype=float)
    val = np.asarray(value, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = 100.0 * (ref - val) / ref
    return np.where(ref == 0.0, np.nan, out)


def average(values: np.ndarray, axis: int = -1) -> np.ndarray:
    """Arithmetic mean over mass cases (the "Average" column of Tables A.2/A.3).

    Parameters
    ----------
    values : array_like
        Per-mass-case reductions [%].
    axis : int
        Axis of the mass cases.
    """
    return np.mean(np.asarray(values, dtype=float), axis=axis)


def eta_z_law(nz_tip_left: np.ndarray, nz_tip_right: np.ndarray, nz_cg: np.ndarray) -> np.ndarray:
    """eta_z law, Eq. 17: ``0.5 nz_tip_left + 0.5 nz_tip_right - nz_cg``.

    Parameters
    ----------
    nz_tip_left, nz_tip_right, nz_cg : array_like
        Incremental vertical accelerations at the left and right wing tip and at the
        centre of gravity [m/s²].

    Returns
    -------
    numpy.ndarray
        Relative wing-tip acceleration [m/s²].
    """
    return 0.5 * np.asarray(nz_tip_left) + 0.5 * np.asarray(nz_tip_right) - np.asarray(nz_cg)


def peak_abs(y: np.ndarray) -> np.ndarray:
    """``max_t |y|`` (e.g. the peak elevator rate [rad/s])."""
    return np.max(np.abs(np.asarray(y, dtype=float)), axis=-1)


def time_at_limit(
    t: np.ndarray, y: np.ndarray, lower: float, upper: float, rtol: float = 1e-6
) -> np.ndarray:
    """Time [s] during which ``y`` is at or beyond ``lower`` or ``upper``.

    ``y`` is taken as linear between its samples (as everywhere in dzvload), and the
    measure of ``{t : y(t) >= upper'} U {t : y(t) <= lower'}`` is exact for that
    interpolant: a segment wholly beyond a threshold counts whole, a segment that crosses
    it counts from the crossing.

    Parameters
    ----------
    t : array_like, shape (N,)
        Increasing sample times [s].
    y : array_like, shape (..., N)
        Signal (same unit as the limits).
    lower, upper : float
        Limits, ``lower < upper`` (e.g. -30 deg and +30 deg in rad; -inf/inf: none).
    rtol : float
        Relative tolerance: the thresholds are ``upper' = upper - rtol |upper|`` and
        ``lower' = lower + rtol |lower|``.

    Returns
    -------
    numpy.ndarray, shape (...)
        The measure [s].
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    h = np.diff(t)
    a, b = y[..., :-1], y[..., 1:]
    total = np.zeros(y.shape[:-1])
    if np.isfinite(upper):
        total = total + np.sum(h * _fraction_beyond(a, b, upper - rtol * abs(upper)), axis=-1)
    if np.isfinite(lower):
        total = total + np.sum(h * _fraction_beyond(-a, -b, -(lower + rtol * abs(lower))), axis=-1)
    return total


def _fraction_beyond(a: np.ndarray, b: np.ndarray, level: float) -> np.ndarray:
    """Fraction of each linear segment ``a -> b`` on which the value is ``>= level``."""
    ina, inb = a >= level, b >= level
    frac = (ina & inb).astype(float)
    one = ina ^ inb
    with np.errstate(divide="ignore", invalid="ignore"):
        f = np.where(ina, (a - level) / (a - b), (b - level) / (b - a))
    return np.where(one, f, frac)


def oscillation_index(y: np.ndarray) -> np.ndarray:
    """``TV(y) / (2 (max y - min y)) - 1`` (dimensionless; NaN for a constant signal)."""
    y = np.asarray(y, dtype=float)
    rng = np.max(y, axis=-1) - np.min(y, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        out = total_absorbed(y) / (2.0 * rng) - 1.0
    return np.where(rng == 0.0, np.nan, out)


def _shifted(t: np.ndarray, x: np.ndarray, tau: float) -> np.ndarray:
    """``x(t - tau)`` for the piecewise-linear *x*, held at its end values outside the window."""
    return np.interp(t - tau, t, x)


def _rho(y: np.ndarray, xs: np.ndarray) -> float:
    den = np.linalg.norm(y) * np.linalg.norm(xs)
    return float(np.dot(y, xs) / den) if den > 0 else float("nan")


def _correlate_valid(a: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``numpy.correlate(a, v, "valid")`` (len(a) >= len(v)) by FFT: ``out[m] = sum_j a[m+j] v[j]``.

    numpy's direct correlation is O(N K) and scipy.signal costs a second to import;
    the FFT product is the same sum to rounding (tested against numpy.correlate).
    """
    n_out = a.size - v.size + 1
    size = 1 << int(a.size + v.size - 1).bit_length()
    full = np.fft.irfft(np.fft.rfft(a, size) * np.conj(np.fft.rfft(v, size)), size)
    return full[:n_out]


def response_delay(t: np.ndarray, reference: np.ndarray, y: np.ndarray, max_lag: float) -> float:
    """Delay [s] of *y* against *reference*: the lag maximising the normalised cross-correlation.

    See the module docstring for the exact definition.

    Parameters
    ----------
    t : array_like, shape (N,)
        Uniform sample times [s].
    reference : array_like, shape (N,)
        Reference response (e.g. pitch rate of the SAS-only aircraft [rad/s]).
    y : array_like, shape (N,)
        Response to compare (same unit).
    max_lag : float
        Largest lag searched, in both directions [s], > 0.

    Returns
    -------
    float
        The delay [s] (positive: *y* lags); NaN when either signal is identically 0.
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(reference, dtype=float)
    y = np.asarray(y, dtype=float)
    if not (np.any(x) and np.any(y)):
        return float("nan")
    dt = float(t[1] - t[0])
    n = t.size
    k = int(min(np.floor(max_lag / dt + 1e-9), n - 1))
    # x padded with its rest value in front and its final value behind: x_k[n] = xp[n + K - k].
    xp = np.concatenate([np.full(k, x[0]), x, np.full(k, x[-1])])
    num = _correlate_valid(xp, y)
    sq = np.concatenate([[0.0], np.cumsum(xp**2)])
    norm_x = np.sqrt(np.maximum(sq[n:] - sq[:-n], 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        rho = num / (norm_x * np.linalg.norm(y))
    rho = np.where(norm_x > 0, rho, -np.inf)
    m = int(np.argmax(rho))  # first maximum: deterministic
    lag0 = (k - m) * dt
    best, best_rho = lag0, float(rho[m])
    for tau_a in (lag0 - dt, lag0):
        if tau_a < -k * dt - 1e-9 * dt or tau_a + dt > k * dt + 1e-9 * dt:
            continue
        s = _best_fraction(y, _shifted(t, x, tau_a), _shifted(t, x, tau_a + dt))
        if s is not None:
            tau = tau_a + s * dt
            r = _rho(y, _shifted(t, x, tau))
            if r > best_rho:
                best, best_rho = tau, r
    return best


def _best_fraction(y: np.ndarray, a: np.ndarray, b: np.ndarray) -> float | None:
    """Interior maximiser ``s`` in (0, 1) of ``rho(s) = <y, x_s> / (|y| |x_s|)``, ``x_s = (1 - s) a + s b``.

    Between two sample lags the shifted reference is exactly this linear blend, so
    ``rho(s) = N(s) / sqrt(Q(s))`` with ``N`` linear and ``Q`` quadratic in ``s``;
    ``d rho / ds = 0`` reduces to ``N' Q - N Q' / 2 = 0``, which is *linear* in ``s``
    (the ``s^2`` terms cancel). Returns its root when it lies inside (0, 1) and is a
    maximum, else None (the maximum is then at a sample lag).
    """
    n0, n1 = float(np.dot(y, a)), float(np.dot(y, b - a))
    aa, ab, bb = float(np.dot(a, a)), float(np.dot(a, b)), float(np.dot(b, b))
    q0, q1, q2 = aa, 2.0 * (ab - aa), aa - 2.0 * ab + bb
    den = 0.5 * n1 * q1 - n0 * q2
    if den == 0.0:
        return None
    s = (0.5 * n0 * q1 - n1 * q0) / den
    if not 0.0 < s < 1.0:
        return None
    # a maximum: the derivative's numerator c0 + c1 s changes sign from + to - (c1 = den < 0)
    return s if den < 0.0 else None
