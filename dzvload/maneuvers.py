"""Pilot manoeuvres: the exogenous elevator command of a study, sampled on a time grid.

Every function returns the command in radians on the grid ``t`` [s] it is given. The
push-pull, doublet and step manoeuvres are piecewise linear in time (corners at the
breakpoints the user gives); the checked manoeuvre is a sine (CS-25.331(c)(2)); a CSV
signal is interpolated linearly. Before its start every manoeuvre is at rest at 0 (trim),
which is the steady-history convention of every feed-forward element's ``apply``.

A sampled signal is read downstream as piecewise linear between samples, so a corner
that does not fall on a grid point is rounded over one step ``dt``; a ``ramp_s = 0``
jump becomes a ramp over one step.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Sequence

import numpy as np

from dzvload.errors import InputError


def piecewise_linear(t: np.ndarray, times: Sequence[float], values: Sequence[float]) -> np.ndarray:
    """Evaluate a piecewise-linear signal through ``(times, values)`` on ``t``.

    Parameters
    ----------
    t : array_like
        Sample times [s].
    times : sequence of float
        Breakpoint times [s], non-decreasing. Equal consecutive times are a jump
        (right-continuous: the later value holds from that instant on).
    values : sequence of float
        Signal value at each breakpoint (any unit).

    Returns
    -------
    numpy.ndarray
        The signal on ``t``; ``values[0]`` before ``times[0]``, ``values[-1]`` after
        ``times[-1]``.
    """
    t = np.asarray(t, dtype=float)
    tp = np.asarray(times, dtype=float)
    vp = np.asarray(values, dtype=float)
    if tp.ndim != 1 or tp.shape != vp.shape or tp.size == 0:
        raise ValueError("times and values must be 1-D of equal, non-zero length")
    if np.any(np.diff(tp) < 0):
        raise ValueError("breakpoint times must be non-decreasing")
    # Segment index: the last breakpoint at or before each t (jumps resolved to the right).
    i = np.clip(np.searchsorted(tp, t, side="right") - 1, 0, tp.size - 1)
    j = np.minimum(i + 1, tp.size - 1)
    span = tp[j] - tp[i]
    frac = np.where(span > 0, (t - tp[i]) / np.where(span > 0, span, 1.0), 0.0)
    frac = np.clip(frac, 0.0, 1.0)
    out = vp[i] + frac * (vp[j] - vp[i])
    return np.where(t < tp[0], vp[0], out)


def push_pull_breakpoints(
    push: float, pull: float, t_start: float, ramp: float, push_hold: float, pull_hold: float
) -> tuple[list[float], list[float]]:
    """Breakpoints of a push-pull: ramp to *push*, hold, ramp to *pull*, hold, ramp to 0.

    Parameters
    ----------
    push, pull : float
        Command held during the push and the pull phase [rad] (signed).
    t_start : float
        Start of the first ramp [s].
    ramp : float
        Duration of each of the three ramps [s] (>= 0).
    push_hold, pull_hold : float
        Hold durations at *push* and *pull* [s] (>= 0).

    Returns
    -------
    (times, values) : tuple of lists
        Breakpoints for :func:`piecewise_linear` (times in s, values in rad).
    """
    t1 = t_start + ramp
    t2 = t1 + push_hold
    t3 = t2 + ramp
    t4 = t3 + pull_hold
    t5 = t4 + ramp
    return [t_start, t1, t2, t3, t4, t5], [0.0, push, push, pull, pull, 0.0]


def push_pull(
    t: np.ndarray, push: float, pull: float, t_start: float, ramp: float, push_hold: float, pull_hold: float
) -> np.ndarray:
    """Push-pull elevator command [rad] on ``t`` (see :func:`push_pull_breakpoints`)."""
    return piecewise_linear(t, *push_pull_breakpoints(push, pull, t_start, ramp, push_hold, pull_hold))


def doublet(t: np.ndarray, amplitude: float, t_start: float, half_period: float, ramp: float) -> np.ndarray:
    """Doublet [rad]: ``+amplitude`` for one half period, then ``-amplitude``, then 0.

    A doublet is the symmetric push-pull: hold ``half_period - ramp`` at each level so
    that each half lasts *half_period* [s] between ramp midpoints.
    """
    hold = max(half_period - ramp, 0.0)
    return push_pull(t, amplitude, -amplitude, t_start, ramp, hold, hold)


def step(t: np.ndarray, amplitude: float, t_start: float, ramp: float) -> np.ndarray:
    """Step of *amplitude* [rad] at *t_start* [s], reached after a linear *ramp* [s]."""
    return piecewise_linear(t, [t_start, t_start + ramp], [0.0, amplitude])


def checked_tmax(omega: float) -> float:
    """End of the sine of the CS-25.331(c)(2) checked manoeuvre, ``3*pi/(2*omega)`` [s].

    Parameters
    ----------
    omega : float
        Circular frequency of the control motion [rad/s] (the undamped short-period
        frequency of the aircraft with its active controls, per CS-25.331(c)(2)(i)).
    """
    return 3.0 * math.pi / (2.0 * omega)


def checked(
    t: np.ndarray,
    amplitude: float,
    omega: float,
    t_start: float,
    return_time: float,
    reverse_limit: float | None = None,
) -> np.ndarray:
    """CS-25.331(c)(2) checked manoeuvre [rad].

    ``delta(t) = amplitude * sin(omega (t - t_start))`` for
    ``0 <= t - t_start <= t_max = 3 pi / (2 omega)``; afterwards the control returns
    linearly to neutral in *return_time* [s] (0: at once). In the reverse direction the
    command may be truncated at ``-reverse_limit`` (CS-25.331(c)(2)(i)).

    Parameters
    ----------
    amplitude : float
        delta_1, the displacement in the initial direction [rad] (signed).
    omega : float
        Circular frequency [rad/s], > 0.
    t_start : float
        Start time [s].
    return_time : float
        Duration of the return to neutral after t_max [s], >= 0.
    reverse_limit : float, optional
        Magnitude [rad] at which the reverse motion is truncated; None: not truncated.
    """
    t = np.asarray(t, dtype=float)
    tmax = checked_tmax(omega)
    tau = t - t_start
    s = amplitude * np.sin(omega * np.clip(tau, 0.0, tmax))
    if reverse_limit is not None:
        lim = abs(reverse_limit)
        s = np.where(s * np.sign(amplitude) < 0, np.clip(s, -lim, lim), s)
    s_end = amplitude * math.sin(omega * tmax)  # = -amplitude
    if reverse_limit is not None:
        s_end = math.copysign(min(abs(s_end), abs(reverse_limit)), s_end)
    after = tau > tmax
    if return_time > 0:
        decay = np.clip(1.0 - (tau - tmax) / return_time, 0.0, 1.0)
    else:
        decay = np.zeros_like(tau)
    s = np.where(after, s_end * decay, s)
    return np.where(tau < 0, 0.0, s)


def read_csv_signal(path: Path, time_column: str, value_column: str, where: str) -> tuple[np.ndarray, np.ndarray]:
    """Read a time series from a CSV file with a header row.

    Parameters
    ----------
    path : Path
        CSV file (comma separated, one header row).
    time_column, value_column : str
        Column names of the time [s] and of the value.
    where : str
        YAML path used in error messages.

    Returns
    -------
    (times, values) : tuple of numpy.ndarray
        Strictly increasing finite times and finite values.

    Raises
    ------
    InputError
        Missing file or columns, fewer than two rows, non-numeric or non-finite
        entries, times not strictly increasing.
    """
    import pandas as pd

    if not path.is_file():
        raise InputError(where, str(path), "", message=f"{where}: {str(path)!r} - an existing CSV file")
    try:
        frame = pd.read_csv(path)
    except Exception as exc:  # pandas raises several parser error types
        raise InputError(where, str(path), "", message=f"{where}: {str(path)!r} - a CSV file with a header row ({exc})") from None
    for col in (time_column, value_column):
        if col not in frame.columns:
            cols = ", ".join(map(str, frame.columns))
            raise InputError(where, col, "", message=f"{where}: column {col!r} not found - columns are: {cols}")
    try:
        times = frame[time_column].to_numpy(dtype=float)
        values = frame[value_column].to_numpy(dtype=float)
    except (TypeError, ValueError):
        raise InputError(where, str(path), "", message=f"{where}: {str(path)!r} - numeric columns {time_column!r}, {value_column!r}") from None
    if times.size < 2:
        raise InputError(where, str(path), "", message=f"{where}: {times.size} rows - at least 2 rows")
    if not (np.all(np.isfinite(times)) and np.all(np.isfinite(values))):
        raise InputError(where, str(path), "", message=f"{where}: {str(path)!r} contains empty/NaN/inf entries - finite numbers only")
    if np.any(np.diff(times) <= 0):
        raise InputError(where, str(path), "", message=f"{where}: column {time_column!r} - strictly increasing times")
    return times, values


def from_samples(t: np.ndarray, times: np.ndarray, values: np.ndarray, t_start: float = 0.0) -> np.ndarray:
    """Linear interpolation of a sampled signal onto ``t``, shifted by *t_start* [s].

    The signal is taken as ``values[0]`` before its first sample and ``values[-1]``
    after its last one.
    """
    return np.interp(np.asarray(t, dtype=float) - t_start, times, values)
