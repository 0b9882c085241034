"""Handling-quality, actuator and fatigue metrics beyond the paper's tables.

The paper claims (C6) that the DZV shaper is "slightly slower" than the low-pass filters
and that the rigid-body responses stay comparable; it shows this only as plots (Fig. 8,
Fig. A.14). These pure functions put numbers on it, per mass case and controller:

Pitch-rate response (signal ``q``), measured on its first lobe after the manoeuvre onset
``t0`` (the first lobe starts where ``|q|`` first exceeds 10 % of its maximum and ends
where ``q`` changes sign):

- ``pitch_rate_peak``: ``max |q|`` over the run [rad/s];
- ``pitch_rate_rise_time``: time from 10 % to 90 % of the first-lobe peak [s];
- ``pitch_rate_time_delay``: the effective time delay of MIL-STD-1797A (time-domain
  pitch-rate criterion, "t1"), adapted to the first lobe: the time at which the tangent
  to ``q`` at its steepest point on the rising edge crosses ``q = 0``, minus ``t0`` [s].

Attitude (signal ``theta``): ``attitude_dropback``, Gibson's dropback adapted to a
manoeuvre that ends at ``t_end`` (the last time the pilot input is away from rest):
``(theta_pk - theta_ss) * sign(theta_pk - theta(t0))`` with ``theta_pk`` the attitude at
its first extremum after ``t_end`` (``theta(t_end)`` if there is none) and ``theta_ss`` the
attitude at the end of the run [rad]. Positive: the attitude falls back towards where it
started after the input ends; negative: it keeps going.

Delay added by the feed-forward element (signal ``feedforward``): ``phase_delay``,
``tau(w) = -arg FF(jw) / w`` at ``w_ref`` [s], the phase unwrapped from 0 rad/s. With
``w_ref = None`` (default) the limit ``w -> 0``: the group delay at DC, which is the
centroid of the element's impulse response and does not depend on a chosen frequency.
Closed forms: pure delay ``T``; ZV shaper ``(1-A) T``; D^alpha ZV shaper
``(1-A)(1+alpha) T/2``; Butterworth 2nd order ``sqrt(2)/w_p``; first-order lag ``tau``.
(The delay seen on the aircraft's response, a time-domain fit against the SAS-only
response, is the runner's ``delay`` metric, :func:`dzvload.metrics.response_delay`.)

Actuator (signals ``elevator`` [rad], ``elevator_rate`` [rad/s]): ``peak_position``,
``peak_rate``, and the time spent at the position and rate limits (``|x| >= (1 - rtol) *
limit``, measured exactly on the piecewise-linear signal), ``time_at_position_limit``,
``time_at_rate_limit`` [s]. The runner already writes ``peak``, ``peak_rate``,
``time_rate_limited`` and ``time_saturated`` (the same measure,
:func:`dzvload.metrics.time_at_limit`, with its default tolerance), so
:func:`compute_extra_metrics` leaves these rows out unless ``actuator=True``.

Fatigue (wing-root loads): damage-equivalent load ``del`` and its reduction against the
reference controller ``del_reduction`` [%], see :mod:`dzvload.fatigue`.

:func:`compute_extra_metrics` returns all of them as tidy rows
``(mass_case, controller, signal, metric, value, unit)`` for ``metrics.csv``.

References
----------
MIL-STD-1797A, Flying Qualities of Piloted Aircraft, 4.2.1.2 (pitch-rate time response,
effective time delay). J. C. Gibson, "Piloted handling qualities design criteria for
high order flight control systems", AGARD CP-333, 1982 (attitude dropback).
"""

from __future__ import annotations

from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from dzvload.errors import InputError
from dzvload.fatigue import DEFAULT_N_EQ, DEFAULT_WOHLER_M, damage_equivalent_load
from dzvload.metrics import reduction, time_at_limit

#: Wing-root load channels and their SI units.
LOAD_UNITS: dict[str, str] = {"Fx": "N", "Fy": "N", "Fz": "N", "Mx": "N*m", "My": "N*m", "Mz": "N*m"}

#: Fraction of the peak that defines the onset/end of a signal and the first lobe.
ONSET_FRACTION = 0.01
LOBE_FRACTION = 0.10


# --------------------------------------------------------------------------- helpers
def _check_pair(t, y, where: str) -> tuple[np.ndarray, np.ndarray]:
    tt = np.asarray(t, dtype=float)
    yy = np.asarray(y, dtype=float)
    if tt.ndim != 1 or yy.shape != tt.shape or tt.size < 2:
        raise InputError(where, f"shapes {tt.shape} and {yy.shape}", "time and signal of the same length >= 2")
    if not (np.all(np.isfinite(tt)) and np.all(np.isfinite(yy))):
        raise InputError(where, "non-finite samples", "finite time and signal values")
    if np.any(np.diff(tt) <= 0):
        raise InputError(where, "time not increasing", "a strictly increasing time grid")
    return tt, yy


def _crossing(t: np.ndarray, y: np.ndarray, level: float, start: int, stop: int) -> float:
    """First time in ``t[start:stop+1]`` where ``y`` rises through *level* (linear interpolation)."""
    seg = y[start : stop + 1]
    idx = np.nonzero(seg >= level)[0]
    if idx.size == 0:
        return float("nan")
    i = start + int(idx[0])
    if i == 0 or y[i - 1] >= level:
        return float(t[i])
    frac = (level - y[i - 1]) / (y[i] - y[i - 1])
    return float(t[i - 1] + frac * (t[i] - t[i - 1]))


def _away_from_start(t, u, fraction: float, what: str):
    """``(t, mask)`` of samples farther from ``u[0]`` than *fraction* of ``max |u - u[0]|``;
    the mask is None for a signal that never moves."""
    tt, uu = _check_pair(t, u, what)
    dev = np.abs(uu - uu[0])
    if dev.max() == 0:
        return tt, None
    return tt, dev > fraction * dev.max()


def onset_time(t, u, fraction: float = ONSET_FRACTION) -> float:
    """First time the signal leaves its initial value by more than *fraction* of its range.

    Parameters
    ----------
    t : array_like, shape (n,)
        Time [s].
    u : array_like, shape (n,)
        Signal, e.g. the pilot's elevator input [rad].
    fraction : float
        Threshold as a fraction of ``max |u - u[0]|`` [-].

    Returns
    -------
    float
        Onset time [s]; NaN for a signal that never moves.
    """
    tt, away = _away_from_start(t, u, fraction, "onset signal")
    return float(tt[np.argmax(away)]) if away is not None else float("nan")


def end_time(t, u, fraction: float = ONSET_FRACTION) -> float:
    """Last time the signal is away from its initial value by more than *fraction* of its range.

    Parameters
    ----------
    t : array_like, shape (n,)
        Time [s].
    u : array_like, shape (n,)
        Signal, e.g. the pilot's elevator input [rad].
    fraction : float
        Threshold as a fraction of ``max |u - u[0]|`` [-].

    Returns
    -------
    float
        End time [s]; NaN for a signal that never moves.
    """
    tt, away = _away_from_start(t, u, fraction, "end signal")
    return float(tt[len(away) - 1 - np.argmax(away[::-1])]) if away is not None else float("nan")


def first_lobe(y, fraction: float = LOBE_FRACTION) -> tuple[float, int, int]:
    """The first lobe of a response: its sign and sample range.

    Parameters
    ----------
    y : array_like, shape (n,)
        Response that starts at rest (e.g. pitch rate [rad/s]).
    fraction : float
        The lobe starts where ``|y|`` first exceeds *fraction* of ``max |y|`` [-].

    Returns
    -------
    sign : float
        +1 or -1, the sign of ``y`` on the lobe (0 for a zero response).
    start, stop : int
        Indices of the lobe's first sample above the threshold and of its last sample
        before ``y`` changes sign (or the last sample).
    """
    yy = np.asarray(y, dtype=float)
    peak = np.max(np.abs(yy))
    if peak == 0:
        return 0.0, 0, len(yy) - 1
    start = int(np.argmax(np.abs(yy) > fraction * peak))
    sign = float(np.sign(yy[start]))
    rest = np.nonzero(sign * yy[start:] < 0)[0]
    stop = len(yy) - 1 if rest.size == 0 else start + int(rest[0]) - 1
    return sign, start, stop


# --------------------------------------------------------------------------- pitch rate
def pitch_rate_metrics(t, q, t0: float = 0.0) -> dict[str, float]:
    """Peak, rise time and effective time delay of a pitch-rate response.

    Parameters
    ----------
    t : array_like, shape (n,)
        Time [s].
    q : array_like, shape (n,)
        Pitch rate [rad/s], at rest before the manoeuvre.
    t0 : float
        Manoeuvre onset [s] (see :func:`onset_time`).

    Returns
    -------
    dict
        ``pitch_rate_peak`` = ``max |q|`` [rad/s]; ``pitch_rate_rise_time`` = 10 % to 90 %
        of the first-lobe peak [s]; ``pitch_rate_time_delay`` = zero crossing of the
        tangent at the steepest point of the first lobe's rising edge, minus *t0* [s]
        (MIL-STD-1797A effective time delay). NaN where undefined (no response).
    """
    tt, qq = _check_pair(t, q, "q")
    sign, start, stop = first_lobe(qq)
    out = {"pitch_rate_peak": float(np.max(np.abs(qq))), "pitch_rate_rise_time": float("nan"),
           "pitch_rate_time_delay": float("nan")}
    if sign == 0:
        return out
    y = sign * qq
    ipk = start + int(np.argmax(y[start : stop + 1]))
    ypk = y[ipk]
    # rising edge: from the last sample at or below 0 before the lobe up to its peak
    below = np.nonzero(y[: start + 1] <= 0)[0]
    i0 = int(below[-1]) if below.size else 0
    t10 = _crossing(tt, y, 0.1 * ypk, i0, ipk)
    t90 = _crossing(tt, y, 0.9 * ypk, i0, ipk)
    out["pitch_rate_rise_time"] = t90 - t10
    if ipk > i0:
        slope = np.diff(y[i0 : ipk + 1]) / np.diff(tt[i0 : ipk + 1])
        k = int(np.argmax(slope))
        tm = 0.5 * (tt[i0 + k] + tt[i0 + k + 1])
        ym = 0.5 * (y[i0 + k] + y[i0 + k + 1])
        out["pitch_rate_time_delay"] = float(tm - ym / slope[k] - t0)
    return out


def attitude_dropback(t, theta, t0: float, t_end: float) -> float:
    """Attitude dropback after the end of the manoeuvre (Gibson, adapted).

    Parameters
    ----------
    t : array_like, shape (n,)
        Time [s].
    theta : array_like, shape (n,)
        Pitch attitude [rad].
    t0 : float
        Manoeuvre onset [s].
    t_end : float
        End of the pilot input [s] (see :func:`end_time`).

    Returns
    -------
    float
        ``(theta_pk - theta_ss) * sign(theta_pk - theta(t0))`` [rad]: ``theta_pk`` is the
        attitude at its first extremum after *t_end* (``theta(t_end)`` without one),
        ``theta_ss`` the final attitude. Positive = drops back towards the start.
    """
    tt, th = _check_pair(t, theta, "theta")
    th0 = float(np.interp(t0, tt, th))
    after = np.nonzero(tt >= t_end)[0]
    if after.size < 2:
        return float("nan")
    seg = th[after]
    d = np.diff(seg)
    turn = np.nonzero(d[:-1] * d[1:] < 0)[0]
    th_pk = float(seg[turn[0] + 1]) if turn.size else float(seg[0])
    th_ss = float(th[-1])
    sgn = np.sign(th_pk - th0)
    return float((th_pk - th_ss) * sgn)


# --------------------------------------------------------------------------- added delay
def phase_delay(element: Any, w_ref: float | None = None) -> float:
    """Equivalent time delay of a feed-forward element from its phase.

    ``tau = -arg FF(j w_ref) / w_ref`` with the phase unwrapped continuously from 0 rad/s;
    ``w_ref = None`` gives the limit ``w -> 0`` (group delay at DC, the centroid of the
    impulse response).

    Parameters
    ----------
    element : object
        Anything with ``freqresp(w) -> complex array`` (a shaper or filter), unit DC gain
        not required but a non-zero one is.
    w_ref : float or None
        Reference frequency [rad/s], > 0, or None for the DC limit.

    Returns
    -------
    float
        The equivalent delay [s].
    """
    if w_ref is None:
        w = np.array([1e-4])
        return float(-np.angle(np.asarray(element.freqresp(w), dtype=complex)[0]) / w[0])
    if not (np.isfinite(w_ref) and w_ref > 0):
        raise InputError("w_ref", w_ref, "a reference frequency > 0 rad/s")
    w = np.linspace(w_ref / 4000.0, w_ref, 4000)
    h = np.asarray(element.freqresp(w), dtype=complex)
    phase = np.unwrap(np.angle(h))
    return float(-phase[-1] / w_ref)


# --------------------------------------------------------------------------- actuator
def actuator_metrics(t, position, rate, position_limit: float | None = None,
                     rate_limit: float | None = None, rtol: float = 1e-3) -> dict[str, float]:
    """Peak deflection and rate, and the time spent at the actuator's limits.

    Parameters
    ----------
    t : array_like, shape (n,)
        Time [s].
    position : array_like, shape (n,)
        Elevator deflection [rad].
    rate : array_like, shape (n,)
        Elevator rate [rad/s].
    position_limit : float or None
        Position (saturation) limit [rad]; None leaves out ``time_at_position_limit``.
    rate_limit : float or None
        Rate limit [rad/s]; None leaves out ``time_at_rate_limit``.
    rtol : float
        A sample counts as at the limit when ``|x| >= (1 - rtol) * limit`` [-].

    Returns
    -------
    dict
        ``peak_position`` [rad], ``peak_rate`` [rad/s], and where the limits are given
        ``time_at_position_limit``, ``time_at_rate_limit`` [s].
    """
    tt, pos = _check_pair(t, position, "elevator")
    _, rt = _check_pair(t, rate, "elevator_rate")
    out = {"peak_position": float(np.max(np.abs(pos))), "peak_rate": float(np.max(np.abs(rt)))}
    if position_limit is not None:
        out["time_at_position_limit"] = float(time_at_limit(tt, pos, -position_limit, position_limit, rtol))
    if rate_limit is not None:
        out["time_at_rate_limit"] = float(time_at_limit(tt, rt, -rate_limit, rate_limit, rtol))
    return out


# --------------------------------------------------------------------------- tidy rows
_UNITS = {
    "pitch_rate_peak": "rad/s", "pitch_rate_rise_time": "s", "pitch_rate_time_delay": "s",
    "attitude_dropback": "rad", "phase_delay": "s",
    "peak_position": "rad", "peak_rate": "rad/s", "time_at_position_limit": "s",
    "time_at_rate_limit": "s", "del_reduction": "%",
}

_ACTUATOR_SIGNAL = {"peak_position": "elevator", "time_at_position_limit": "elevator",
                    "peak_rate": "elevator_rate", "time_at_rate_limit": "elevator_rate"}


def _row(mass_case, controller, signal, metric, value, unit) -> dict[str, Any]:
    return {"mass_case": mass_case, "controller": controller, "signal": signal,
            "metric": metric, "value": float(value), "unit": unit}


def signals_from_timeseries(arrays: Mapping[str, np.ndarray]) -> tuple[np.ndarray, dict]:
    """Split the arrays of ``timeseries.npz`` into a time grid and signals by case.

    Parameters
    ----------
    arrays : mapping
        ``time`` [s] and keys ``"<mass_case>/<controller>/<signal>"`` (e.g. an opened
        ``numpy.load`` file).

    Returns
    -------
    time : numpy.ndarray
        The time grid [s].
    signals_by_case : dict
        ``{(mass_case, controller): {signal: array}}``, in the order of the keys.
    """
    if "time" not in arrays:
        raise InputError("timeseries.npz", "no 'time' array", "a 'time' array and '<mass_case>/<controller>/<signal>' keys")
    out: dict[tuple[str, str], dict[str, np.ndarray]] = {}
    for key in arrays:
        if key == "time":
            continue
        parts = key.split("/")
        if len(parts) != 3:
            raise InputError("timeseries.npz", key, "keys '<mass_case>/<controller>/<signal>'")
        out.setdefault((parts[0], parts[1]), {})[parts[2]] = np.asarray(arrays[key], dtype=float)
    return np.asarray(arrays["time"], dtype=float), out


def compute_extra_metrics(
    time,
    signals_by_case: Mapping[tuple[str, str], Mapping[str, np.ndarray]],
    *,
    reference: str = "none",
    pilot=None,
    elements: Mapping[str, Any] | None = None,
    w_ref: float | None = None,
    position_limit: float | None = None,
    rate_limit: float | None = None,
    wohler_m: float = DEFAULT_WOHLER_M,
    n_eq: float = DEFAULT_N_EQ,
    loads: Sequence[str] = tuple(LOAD_UNITS),
    actuator: bool = False,
) -> list[dict[str, Any]]:
    """Fatigue, handling and actuator metrics as tidy rows for ``metrics.csv``.

    Parameters
    ----------
    time : array_like, shape (n,)
        Common time grid [s].
    signals_by_case : mapping
        ``{(mass_case, controller): {signal: array (n,)}}`` with SI signals (as in
        ``timeseries.npz``, see :func:`signals_from_timeseries`). Metrics whose signals
        are missing are left out.
    reference : str
        Label of the SAS-only controller that reductions are taken against (default
        ``"none"``; the runner's is the controller of type none).
    pilot : array_like, shape (n,), optional
        The pilot's manoeuvre signal (before any feed-forward element) [rad, or rad/s with
        a CAS]; it gives the onset ``t0`` and end ``t_end``. Default: each case's recorded
        ``pilot`` signal, else the reference controller's ``elevator_cmd``.
    elements : mapping, optional
        ``{controller: element}`` (objects with ``freqresp(w)``) for ``phase_delay``
        rows; the reference may be missing or None (it adds no delay).
    w_ref : float or None
        Reference frequency of ``phase_delay`` [rad/s]; None = DC limit.
    position_limit, rate_limit : float, optional
        Symmetric actuator limits [rad], [rad/s] for the time-at-limit rows.
    wohler_m : float
        Wöhler exponent of the DEL (default 4).
    n_eq : float
        Equivalent cycles of the DEL (default 1 per run).
    loads : sequence of str
        Load channels for the DEL rows (default ``Fx, Fy, Fz, Mx, My, Mz``).
    actuator : bool
        Add the actuator rows (default False: the runner writes its own).

    Returns
    -------
    list of dict
        Rows with keys ``mass_case, controller, signal, metric, value, unit``, ordered by
        case (input order): fatigue, pitch rate, dropback, phase delay, actuator rows.
    """
    tt = np.asarray(time, dtype=float)
    rows: list[dict[str, Any]] = []
    dels: dict[tuple[str, str, str], float] = {}
    for (mc, ctrl), sig in signals_by_case.items():
        for load in loads:
            if load in sig:
                dels[(mc, ctrl, load)] = damage_equivalent_load(sig[load], m=wohler_m, n_eq=n_eq)

    for (mc, ctrl), sig in signals_by_case.items():
        ref = signals_by_case.get((mc, reference), {})
        for load in loads:
            if (mc, ctrl, load) not in dels:
                continue
            rows.append(_row(mc, ctrl, load, "del", dels[(mc, ctrl, load)], LOAD_UNITS.get(load, "")))
            if ctrl != reference and (mc, reference, load) in dels:
                red = float(reduction(dels[(mc, reference, load)], dels[(mc, ctrl, load)]))
                rows.append(_row(mc, ctrl, load, "del_reduction", red, "%"))

        u = pilot if pilot is not None else sig.get("pilot", ref.get("elevator_cmd", sig.get("elevator_cmd")))
        t0 = onset_time(tt, u) if u is not None else float(tt[0])
        t_end = end_time(tt, u) if u is not None else float("nan")
        if "q" in sig:
            for name, val in pitch_rate_metrics(tt, sig["q"], t0).items():
                rows.append(_row(mc, ctrl, "q", name, val, _UNITS[name]))
        if "theta" in sig and np.isfinite(t_end):
            val = attitude_dropback(tt, sig["theta"], t0, t_end)
            rows.append(_row(mc, ctrl, "theta", "attitude_dropback", val, _UNITS["attitude_dropback"]))
        if elements is not None and ctrl in elements:
            el = elements[ctrl]
            val = 0.0 if el is None else phase_delay(el, w_ref)
            rows.append(_row(mc, ctrl, "feedforward", "phase_delay", val, "s"))
        if actuator and "elevator" in sig and "elevator_rate" in sig:
            act = actuator_metrics(tt, sig["elevator"], sig["elevator_rate"], position_limit, rate_limit)
            for name, val in act.items():
                rows.append(_row(mc, ctrl, _ACTUATOR_SIGNAL[name], name, val, _UNITS[name]))
    return rows


def rows_to_frame(rows: Iterable[Mapping[str, Any]]):
    """Tidy rows as a :class:`pandas.DataFrame` with the ``metrics.csv`` columns.

    Parameters
    ----------
    rows : iterable of mapping
        Rows from :func:`compute_extra_metrics`.

    Returns
    -------
    pandas.DataFrame
        Columns ``mass_case, controller, signal, metric, value, unit``.
    """
    import pandas as pd

    return pd.DataFrame(list(rows), columns=["mass_case", "controller", "signal", "metric", "value", "unit"])
