"""Signals that are polynomials between breakpoints, held exactly.

A shaper's output for a piecewise-linear pilot input is such a signal (its corners fall
between the samples of any grid: at the input's corners shifted by every delay of the
shaper), and so is the sampled reference the engine took before: straight lines between
samples. :class:`PiecewisePolynomial` carries either exactly, so the engine can step a
loop through it without sampling it first (:func:`dzvload.sim.simulate`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from dzvload.errors import InputError

__all__ = ["PiecewisePolynomial", "check_samples", "taylor_shift"]


def check_samples(t: Any, u: Any) -> tuple[np.ndarray, np.ndarray]:
    """A sampled signal as arrays, checked: ``t`` 1-D, finite and strictly increasing [s];
    ``u`` finite with time on its last axis. Taken as straight lines between samples and at
    rest at ``u[..., 0]`` before ``t[0]`` by every feed-forward element."""
    t = np.asarray(t, dtype=float)
    u = np.asarray(u, dtype=float)
    if t.ndim != 1 or t.size < 1:
        raise InputError("t", t.shape, "a 1-D time grid [s] with at least one sample")
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise InputError("t", None, "finite and strictly increasing [s]")
    if u.shape[-1:] != t.shape:
        raise InputError("u", u.shape, f"time on the last axis with {t.size} samples")
    if not np.all(np.isfinite(u)):
        raise InputError("u", None, "finite values")
    return t, u


def taylor_shift(derivs: np.ndarray, x: np.ndarray | float) -> np.ndarray:
    """Derivatives of a polynomial at ``t + x`` from those at ``t``.

    Parameters
    ----------
    derivs : ndarray, shape (..., p + 1)
        ``r(t), r'(t), ..., r^(p)(t)`` of a polynomial of degree ``p``.
    x : float or ndarray broadcasting against ``derivs[..., 0]``
        Shift [s].

    Returns
    -------
    ndarray, shape (..., p + 1)
        ``r^(j)(t + x) = sum_{l >= j} r^(l)(t) x^(l - j) / (l - j)!`` (exact for degree p).
    """
    d = np.asarray(derivs, dtype=float)
    x = np.asarray(x, dtype=float)
    p = d.shape[-1] - 1
    shape = np.broadcast_shapes(d.shape[:-1], x.shape)
    out = np.empty(shape + (p + 1,))
    for j in range(p + 1):  # Horner in x
        acc = np.broadcast_to(d[..., p] / math.factorial(p - j), shape).copy()
        for m in range(p - 1, j - 1, -1):
            acc = acc * x + d[..., m] / math.factorial(m - j)
        out[..., j] = acc
    return out


@dataclass(frozen=True, eq=False)
class PiecewisePolynomial:
    """A signal that is a polynomial of degree ``p`` between breakpoints.

    ``r(t) = sum_j derivs[i, j] (t - breaks[i])**j / j!`` for ``breaks[i] <= t < breaks[i+1]``
    (the last piece runs on to any later time). The signal starts at ``breaks[0]``.

    Attributes
    ----------
    breaks : ndarray, shape (K,)
        Start of each piece [s], strictly increasing.
    derivs : ndarray, shape (K, p + 1)
        ``r, dr/dt, ..., d^p r/dt^p`` at the start of each piece (right limits), in the
        signal's unit per ``s**j``.
    """

    breaks: np.ndarray
    derivs: np.ndarray

    def __post_init__(self) -> None:
        b = np.array(self.breaks, dtype=float, copy=True).reshape(-1)
        d = np.array(self.derivs, dtype=float, copy=True)
        if d.ndim != 2 or d.shape[0] != b.size or b.size == 0 or d.shape[1] < 1:
            raise InputError("signal.derivs", d.shape, f"an array of shape ({b.size}, degree + 1)")
        if not (np.all(np.isfinite(b)) and np.all(np.isfinite(d))):
            raise InputError("signal", "non-finite values", "finite breakpoints and derivatives")
        if np.any(np.diff(b) <= 0):
            raise InputError("signal.breaks", None, "strictly increasing breakpoints [s]")
        b.setflags(write=False)
        d.setflags(write=False)
        object.__setattr__(self, "breaks", b)
        object.__setattr__(self, "derivs", d)

    @property
    def degree(self) -> int:
        """Degree ``p`` of the pieces."""
        return self.derivs.shape[1] - 1

    @classmethod
    def from_samples(cls, t, u) -> "PiecewisePolynomial":
        """Straight lines between samples (degree 1), breaks at every sample.

        After the last sample the slope of the last interval is kept (a single sample
        gives a constant).
        """
        t = np.asarray(t, dtype=float).reshape(-1)
        u = np.asarray(u, dtype=float).reshape(-1)
        if t.shape != u.shape or t.size == 0:
            raise InputError("u", u.shape, f"one value per sample time ({t.size})")
        slope = np.zeros(t.size)
        if t.size > 1:
            slope[:-1] = np.diff(u) / np.diff(t)
            slope[-1] = slope[-2]
        return cls(t, np.column_stack([u, slope]))

    def piece(self, t) -> np.ndarray:
        """Index of the piece that holds each time of *t* (right-continuous; before the start: 0)."""
        return np.clip(np.searchsorted(self.breaks, np.asarray(t, dtype=float), side="right") - 1, 0, None)

    def derivatives(self, t) -> np.ndarray:
        """``(len(t), p + 1)`` derivatives at the times *t* (right limits at a break)."""
        t = np.asarray(t, dtype=float).reshape(-1)
        i = self.piece(t)
        return taylor_shift(self.derivs[i], t - self.breaks[i])

    def __call__(self, t) -> np.ndarray | float:
        """Values at the times *t* (same shape; a float for a scalar time).

        Horner's scheme in ``t - breaks[i]`` on the piece's derivatives over factorials:
        the same operations as the value row of :func:`taylor_shift`, so the same bits.
        """
        p = self.degree
        if np.ndim(t) == 0:  # one time (an integrator's right-hand side): plain floats
            i = max(int(np.searchsorted(self.breaks, t, side="right")) - 1, 0)
            x = float(t) - float(self.breaks[i])
            d = self.derivs[i].tolist()
            acc = d[p] / math.factorial(p)
            for m in range(p - 1, -1, -1):
                acc = acc * x + d[m] / math.factorial(m)
            return acc
        t = np.asarray(t, dtype=float)
        flat = t.reshape(-1)
        i = self.piece(flat)
        x, d = flat - self.breaks[i], self.derivs[i]
        acc = d[:, p] / math.factorial(p)
        for m in range(p - 1, -1, -1):
            acc = acc * x + d[:, m] / math.factorial(m)
        return acc.reshape(t.shape)
