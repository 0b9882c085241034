"""Fatigue metrics of load histories: rainflow counting and damage-equivalent loads.

The paper judges the oscillatory part of the wing-root loading with the "total absorbed"
load (Eq. 27) and calls it "directly related to the fatigue of the airframe". This module
gives the standard fatigue measure beside it: the cycles of a load history are counted by
rainflow counting (ASTM E1049-85, section 5.4.4, through the ``rainflow`` package from
PyPI) and summed with a Wöhler (S-N) curve of slope ``m`` and Palmgren-Miner's linear
damage rule into a damage-equivalent load (DEL):

    DEL = ( sum_i n_i * S_i**m / N_eq ) ** (1/m)

where ``S_i`` is the range (peak to valley) of cycle ``i``, ``n_i`` its count (1 for a
full cycle, 0.5 for a half cycle) and ``N_eq`` the number of equivalent cycles. The DEL
is the constant range that, applied ``N_eq`` times, does the same Miner damage as the
history. dzvload takes ``N_eq = 1`` per run by default: the DEL of one manoeuvre is then
the single load range that is as damaging as the whole manoeuvre response. For a rate
instead (``f_eq`` equivalent cycles per second over a run of duration ``T``) pass
``n_eq = f_eq * T``. The reduction of DEL against the SAS-only aircraft is computed as the
paper computes its peak reduction (Eq. 26). The mean of the cycles is not corrected for
(no Goodman correction): the wing-root loads here are increments about 1 g trim.

References
----------
ASTM E1049-85 (reapproved 2011), Standard Practices for Cycle Counting in Fatigue
Analysis, section 5.4.4 (rainflow counting) and Fig. 6 (worked example).
"""

from __future__ import annotations

import numpy as np

from dzvload.errors import InputError

#: Default Wöhler exponent (slope of the S-N curve): 4, usual for welded/bolted steel
#: joints; use 10-12 for composite structure.
DEFAULT_WOHLER_M = 4.0

#: Default number of equivalent cycles (per run).
DEFAULT_N_EQ = 1.0


def _check_history(x, where: str) -> np.ndarray:
    arr = np.asarray(x, dtype=float)
    if arr.ndim != 1:
        raise InputError(where, f"shape {arr.shape}", "a one-dimensional load history")
    if not np.all(np.isfinite(arr)):
        raise InputError(where, "non-finite samples", "finite load values")
    return arr


def _check_parameters(m: float, n_eq: float) -> None:
    if not (np.isfinite(m) and m > 0):
        raise InputError("wohler_m", m, "a Wöhler exponent > 0")
    if not (np.isfinite(n_eq) and n_eq > 0):
        raise InputError("n_eq", n_eq, "a number of equivalent cycles > 0")


def turning_points(x: np.ndarray) -> np.ndarray:
    """The peaks and valleys of a history that rainflow counting reads (ASTM E1049-85, 5.4.4).

    The standard counts a history as its sequence of peaks and valleys, and its worked
    example (Fig. 6, points A to I) starts and ends the sequence with the history's first
    and last points: a history's end points bound a range that step 6 of the counting
    rules counts as a half cycle. So the points are: the first sample, every sample where
    the slope changes sign (a run of equal values counts once, by its value) and the last
    sample. A constant history is one point (no range, no cycle); two different samples
    are two points (one range). Rainflow counting only ever looks at these points, so
    counting them gives the same cycles as counting the whole history; this vectorised
    pass is the part of the count that grows with the number of samples.

    Parameters
    ----------
    x : array_like
        Load history (any unit), samples in time order (flattened).

    Returns
    -------
    numpy.ndarray, shape (k,)
        The points, in time order; empty for an empty history.
    """
    s = np.asarray(x, dtype=float).ravel()
    if s.size == 0:
        return s.copy()
    w = s[np.r_[True, s[1:] != s[:-1]]]  # each run of equal values once
    if w.size <= 2:
        return w
    d = np.diff(w)
    interior = np.flatnonzero(d[:-1] * d[1:] < 0) + 1
    return np.r_[w[0], w[interior], w[-1]]


def rainflow_cycles(x) -> np.ndarray:
    """Rainflow-count the cycles of a load history (ASTM E1049-85, 5.4.4).

    The peaks and valleys come from :func:`turning_points`; the counting rules (three-point
    comparison, half cycles for the ranges that hold the starting point and for those
    left at the end) are the ``rainflow`` package's ``extract_cycles``.

    Parameters
    ----------
    x : array_like, shape (n,)
        Load history [any unit, e.g. N or N·m], samples in time order.

    Returns
    -------
    numpy.ndarray, shape (k, 3)
        One row per counted cycle: ``range`` (peak minus valley, same unit as *x*),
        ``mean`` (same unit) and ``count`` (1.0 for a full cycle, 0.5 for a half
        cycle), in the order the algorithm extracts them. An empty or constant history
        gives shape (0, 3).
    """
    import rainflow

    arr = _check_history(x, "load history")
    turns = turning_points(arr)
    if turns.size < 2:
        return np.zeros((0, 3))
    if turns.size == 2:  # one range: step 6 counts it as a half cycle
        a, b = float(turns[0]), float(turns[1])
        return np.array([[abs(b - a), 0.5 * (a + b), 0.5]])
    rows = [(rng, mean, count) for rng, mean, count, _i0, _i1 in rainflow.extract_cycles(turns)]
    return np.asarray(rows, dtype=float).reshape(-1, 3)


def miner_sum(cycles: np.ndarray, m: float = DEFAULT_WOHLER_M) -> float:
    """Palmgren-Miner sum ``sum_i n_i * S_i**m`` of counted cycles.

    Parameters
    ----------
    cycles : numpy.ndarray, shape (k, 3)
        Rows ``(range, mean, count)`` as returned by :func:`rainflow_cycles`.
    m : float
        Wöhler exponent [-], > 0.

    Returns
    -------
    float
        The damage sum in units of (load unit)**m; divide by the S-N curve's constant to
        get Miner's damage.
    """
    _check_parameters(m, 1.0)
    cyc = np.asarray(cycles, dtype=float).reshape(-1, 3)
    return float(np.sum(cyc[:, 2] * cyc[:, 0] ** m))


def damage_equivalent_load(x, m: float = DEFAULT_WOHLER_M, n_eq: float = DEFAULT_N_EQ) -> float:
    """Damage-equivalent load range of a load history.

    ``DEL = (sum_i n_i S_i**m / N_eq) ** (1/m)`` with the cycles of *x* counted by
    :func:`rainflow_cycles`.

    Parameters
    ----------
    x : array_like, shape (n,)
        Load history [N or N·m].
    m : float
        Wöhler exponent [-], > 0 (default 4).
    n_eq : float
        Number of equivalent cycles [-], > 0 (default 1 per run; use ``f_eq * T`` for an
        equivalent-cycle rate ``f_eq`` [Hz] over a run of ``T`` [s]).

    Returns
    -------
    float
        The damage-equivalent load range, in the unit of *x*; 0 for a constant history.
    """
    _check_parameters(m, n_eq)
    return float((miner_sum(rainflow_cycles(x), m) / n_eq) ** (1.0 / m))
