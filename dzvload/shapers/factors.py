"""The factors of a shaper and their exact algebra (Eq. 2-6): lumped and distributed delays.

* :class:`ImpulseTrain` -- lumped delays, ``S(s) = sum_i a_i exp(-s t_i)`` (Eq. 2-3 and the
  ZV family).
* :class:`DistributedDelay` -- the D^alpha ZV shaper of Eq. 2 and Eq. 6,
  ``S(s) = A + B (exp(-s alpha T) - exp(-s T)) / ((1 - alpha) T s)`` with ``B = 1 - A``.
  ``B`` is stored separately so that it stays accurate when ``A -> 1`` (zeta -> 1).

Each factor expands into terms ``c_k exp(-s d_k) / s**m_k`` (:data:`Term`); the m-fold
integral of a piecewise-linear input is evaluated exactly at any time
(:func:`node_integrals`, :func:`eval_integral`), which makes every shaper's time response
exact (:class:`dzvload.shapers.base.Shaper`). The frequency response is evaluated in
closed form with ``expm1`` (no Pade approximation, no cancellation near w = 0).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, Optional

import numpy as np

from dzvload.errors import InputError

__all__ = ["DistributedDelay", "Factor", "ImpulseTrain", "Mode", "Term", "eval_integral", "merge_terms", "node_integrals", "params_text"]

#: One term ``c * exp(-s d) / s**m`` of an expanded shaper transfer function.
Term = tuple[float, float, int]


def params_text(params: dict) -> str:
    """``{"alpha": 0.25, "norm": "delay"}`` -> ``"alpha=0.25,norm=delay"`` (numbers with ``:g``); for labels."""
    return ",".join(f"{k}={v:g}" if isinstance(v, (int, float)) and not isinstance(v, bool) else f"{k}={v}"
                    for k, v in params.items())


@dataclass(frozen=True)
class Mode:
    """A lightly damped pole pair ``-zeta*omega +- j*omega*sqrt(1 - zeta**2)``.

    Attributes
    ----------
    omega : float
        Natural frequency [rad/s].
    zeta : float
        Damping ratio [-] (negative for a pole pair in the right half plane).
    """

    omega: float
    zeta: float

    @classmethod
    def from_root(cls, root: complex) -> "Mode":
        """The mode whose upper pole is *root* [rad/s]."""
        w = abs(root)
        return cls(omega=float(w), zeta=float(-root.real / w) if w > 0 else 1.0)

    @property
    def root(self) -> complex:
        """Upper pole ``-zeta*omega + j*omega*sqrt(1 - zeta**2)`` [rad/s]."""
        return complex(-self.zeta * self.omega, self.omega * math.sqrt(max(0.0, 1.0 - self.zeta**2)))

    def to_dict(self) -> dict[str, float]:
        return {"omega": self.omega, "zeta": self.zeta}


# ----------------------------------------------------------------------------------------
# numerically stable helpers
# ----------------------------------------------------------------------------------------
def _phi(z: np.ndarray) -> np.ndarray:
    """``(1 - exp(-z)) / z`` for complex ``z``, equal to 1 at ``z = 0`` (no cancellation)."""
    z = np.asarray(z, dtype=complex)
    small = np.abs(z) < 1e-3
    zs = np.where(small, 1.0, z)
    out = -np.expm1(-zs) / zs
    series = 1.0 - z / 2.0 + z**2 / 6.0 - z**3 / 24.0
    return np.where(small, series, out)


def _dphi(z: np.ndarray) -> np.ndarray:
    """Derivative of :func:`_phi`: ``(exp(-z) (1 + z) - 1) / z**2``."""
    z = np.asarray(z, dtype=complex)
    small = np.abs(z) < 1e-2
    zs = np.where(small, 1.0, z)
    out = (np.exp(-zs) * (1.0 + zs) - 1.0) / zs**2
    series = -0.5 + z / 3.0 - z**2 / 8.0 + z**3 / 30.0 - z**4 / 144.0
    return np.where(small, series, out)


def _fmt(x: float, digits: int = 4) -> str:
    return f"{x:.{digits}f}"


# ----------------------------------------------------------------------------------------
# factors
# ----------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ImpulseTrain:
    """Lumped-delay factor ``S(s) = sum_i a_i exp(-s t_i)`` (Eq. 2-3).

    Parameters
    ----------
    amplitudes : tuple of float
        Impulse amplitudes a_i [-] (any sign; a designed shaper has sum 1).
    times : tuple of float
        Impulse times t_i [s], non-negative, strictly increasing.
    """

    amplitudes: tuple[float, ...]
    times: tuple[float, ...]

    def __post_init__(self) -> None:
        if len(self.amplitudes) != len(self.times) or not self.amplitudes:
            raise InputError("impulses", (self.amplitudes, self.times), "as many amplitudes as times, at least one")
        t = np.asarray(self.times, dtype=float)
        a = np.asarray(self.amplitudes, dtype=float)
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(a))):
            raise InputError("impulses", (self.amplitudes, self.times), "finite numbers")
        if np.any(a == 0):
            raise InputError("impulses.amplitudes", self.amplitudes, "non-zero amplitudes")
        if t[0] < 0 or np.any(np.diff(t) <= 0):
            raise InputError("impulses.times", self.times, "non-negative and strictly increasing [s]")

    # -- basic properties ------------------------------------------------------------------
    @property
    def duration(self) -> float:
        """Time of the last impulse [s]."""
        return float(self.times[-1])

    @property
    def dc_gain(self) -> float:
        """``S(0)`` = sum of the amplitudes [-]."""
        return float(math.fsum(self.amplitudes))

    def terms(self) -> list[Term]:
        return [(float(a), float(t), 0) for a, t in zip(self.amplitudes, self.times)]

    # -- evaluation --------------------------------------------------------------------------
    def evaluate(self, s: np.ndarray, order: int = 0) -> np.ndarray:
        """``d^order S / ds^order`` at complex ``s`` [s**order]."""
        s = np.asarray(s, dtype=complex)
        out = np.zeros(s.shape, dtype=complex)
        for a, t in zip(self.amplitudes, self.times):
            out += a * (-t) ** order * np.exp(-s * t)
        return out

    def magnitude(self, s: np.ndarray, order: int = 0) -> np.ndarray:
        """Sum of the term magnitudes of :meth:`evaluate` (scale for relative residuals)."""
        x = np.real(np.asarray(s, dtype=complex))
        out = np.zeros(x.shape)
        for a, t in zip(self.amplitudes, self.times):
            out += abs(a) * t**order * np.exp(-x * t)
        return out

    def scaled(self, p: np.ndarray) -> np.ndarray:
        """``exp(Re(p) * duration) * S(p)``, overflow-free for ``Re p <= 0`` (residual vibration)."""
        p = np.asarray(p, dtype=complex)
        out = np.zeros(p.shape, dtype=complex)
        d = self.duration
        for a, t in zip(self.amplitudes, self.times):
            out += a * np.exp(p.real * (d - t) - 1j * p.imag * t)
        return out

    # -- zeros -----------------------------------------------------------------------------
    @property
    def span(self) -> float:
        """Length of the delay range [s] (zero density ~ span/(2 pi) per rad/s)."""
        return float(self.times[-1] - self.times[0])

    def strip(self, y_max: float) -> tuple[float, float]:
        """Real-part bounds [1/s] that contain every zero (dominant-term argument, exact)."""
        a = np.abs(np.asarray(self.amplitudes, dtype=float))
        t = np.asarray(self.times, dtype=float)
        margin = 0.5 / self.span
        right = max(0.0, math.log(max(a[1:].sum() / a[0], 1.0)) / (t[1] - t[0]))
        left = max(0.0, math.log(max(a[:-1].sum() / a[-1], 1.0)) / (t[-1] - t[-2]))
        return -left - margin, right + margin

    def closed_form_zeros(self, k: int) -> Optional[list[complex]]:
        """Zeros of a two-impulse train, Eq. 5 (``None`` when there is no closed form)."""
        if len(self.amplitudes) == 1:
            return []
        if len(self.amplitudes) != 2:
            return None
        a0, a1 = self.amplitudes
        t0, t1 = self.times
        dt = t1 - t0
        # a0 e^{-s t0} + a1 e^{-s t1} = 0  <=>  e^{-s dt} = -a0/a1
        ratio = -a0 / a1
        re = -math.log(abs(ratio)) / dt
        base = 0.0 if ratio > 0 else math.pi  # arg(-a0/a1)
        ims = sorted({abs(base + 2 * math.pi * n) for n in range(-k - 1, k + 2)})
        return [complex(re, im / dt) for im in ims[:k]]

    def expression(self) -> str:
        parts = []
        for a, t in zip(self.amplitudes, self.times):
            if t == 0:
                parts.append(_fmt(a))
            else:
                parts.append(f"{_fmt(a)} e^(-{_fmt(t)} s)")
        return " + ".join(parts).replace("+ -", "- ")


@dataclass(frozen=True)
class DistributedDelay:
    """D^alpha ZV factor (Eq. 2 and 6), ``0 <= alpha < 1``.

    ``S(s) = A + B * exp(-s alpha T) * (1 - exp(-s (1-alpha) T)) / ((1-alpha) T s)``.

    Parameters
    ----------
    A : float
        Gain of the direct (undelayed) path [-].
    B : float
        Weight of the distributed delay, ``1 - A`` [-] (kept separately for accuracy).
    T : float
        Overall delay length [s].
    alpha : float
        Ratio of the lumped part of the delay to T [-], ``0 <= alpha < 1``.
    """

    A: float
    B: float
    T: float
    alpha: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.T) and self.T > 0):
            raise InputError("T", self.T, "T > 0 [s]")
        if not (0.0 <= self.alpha < 1.0):
            raise InputError("alpha", self.alpha, "0 <= alpha < 1 for a distributed delay")
        if not (math.isfinite(self.A) and math.isfinite(self.B)):
            raise InputError("A", self.A, "a finite number")

    @property
    def L(self) -> float:
        """Length of the equally distributed part of the delay, ``(1 - alpha) T`` [s]."""
        return (1.0 - self.alpha) * self.T

    @property
    def duration(self) -> float:
        return float(self.T)

    @property
    def dc_gain(self) -> float:
        return float(self.A + self.B)

    @property
    def density(self) -> float:
        """Height of the distributed kernel ``B / ((1-alpha) T)`` on ``[alpha T, T]`` [1/s]."""
        return self.B / self.L

    def terms(self) -> list[Term]:
        c = self.density
        return [(float(self.A), 0.0, 0), (c, float(self.alpha * self.T), 1), (-c, float(self.T), 1)]

    def evaluate(self, s: np.ndarray, order: int = 0) -> np.ndarray:
        s = np.asarray(s, dtype=complex)
        lump = np.exp(-s * self.alpha * self.T)
        if order == 0:
            return self.A + self.B * lump * _phi(s * self.L)
        if order == 1:
            return self.B * lump * (-self.alpha * self.T * _phi(s * self.L) + self.L * _dphi(s * self.L))
        raise NotImplementedError("derivatives of order > 1 of a distributed delay")

    def magnitude(self, s: np.ndarray, order: int = 0) -> np.ndarray:
        s = np.asarray(s, dtype=complex)
        lump = np.exp(-s.real * self.alpha * self.T)
        tail = 1.0 + np.exp(-s.real * self.L)
        scale = self.T**order
        return scale * (abs(self.A) * (order == 0) + abs(self.B) * lump * tail / np.maximum(1.0, np.abs(s) * self.L))

    def scaled(self, p: np.ndarray) -> np.ndarray:
        """``exp(Re(p) T) * S(p)`` for ``Re p <= 0``, overflow-free."""
        p = np.asarray(p, dtype=complex)
        a = -p.real * self.L  # >= 0
        b = p.imag * self.L
        q = p * self.L
        small = np.abs(q) < 1e-12
        qs = np.where(small, 1.0, q)
        # exp(Re p L) * (1 - exp(-p L)) / (p L) = (e^{-a} - e^{-jb}) / (p L)
        num = np.expm1(-a) - np.expm1(-1j * b)
        tail = np.where(small, 1.0, num / qs)
        lump = np.exp(-1j * p.imag * self.alpha * self.T)
        direct = self.A * np.exp(p.real * self.T)
        return direct + self.B * lump * tail

    @property
    def span(self) -> float:
        return float(self.T)

    def strip(self, y_max: float) -> tuple[float, float]:
        """Real-part bounds [1/s] containing all zeros with ``|Im s| <= y_max``.

        In ``sigma = s T``: for ``Re sigma >= 0`` a zero needs
        ``A (1-alpha) |sigma| <= 2 B``; for ``Re sigma = -u < 0`` the term ``B e^u`` must be
        balanced by ``A (1-alpha) |sigma| + B e^{alpha u}``, which fails for large u.
        """
        A, B, al = self.A, self.B, self.alpha
        Lr = 1.0 - al
        if A <= 0 or B <= 0:
            return -1.0 / self.T, 1.0 / self.T
        # Re sigma >= 0: |phi| <= 1 and <= 2/|sigma|, so a zero needs A <= B e^{-alpha x} and
        # A Lr |sigma| <= 2 B; for Lr x >= ln 2, arg phi(Lr sigma) lies in (-2 pi/3, 2 pi/3),
        # so with alpha |Im sigma| < pi/3 the product cannot reach arg pi (-A/B < 0 at a zero).
        ymax = y_max * self.T
        bounds = [2.0 * B / (A * Lr)]
        if al > 0:
            bounds.append(max(0.0, math.log(B / A) / al))
        if al * ymax < math.pi / 3:  # exp(-alpha sigma) turns arg by less than pi/3
            bounds.append(math.log(2.0) / Lr)
        right = min(bounds) + 0.5
        u = max(1.0, math.log(A / B) + 1.0)

        def dominant(u: float) -> bool:
            # compare in logs to avoid overflow: B e^u (1 - e^{-(1-alpha)u}) > A Lr sqrt(u^2+y^2)
            lhs = math.log(B) + u + math.log(-math.expm1(-Lr * u))
            return lhs > math.log(A * Lr * math.hypot(u, ymax)) + 1e-3

        while not dominant(u):
            u *= 1.5
        return -(u + 0.5) / self.T, right / self.T

    def closed_form_zeros(self, k: int) -> Optional[list[complex]]:
        if self.A == 0:  # S = B e^{-s alpha T} phi(s L): zeros at s L = 2 pi j n, n != 0
            return [complex(0.0, 2 * math.pi * n / self.L) for n in range(1, k + 1)]
        if self.B == 0:
            return []
        return None

    def expression(self) -> str:
        c = self.density
        lead = _fmt(self.A)
        if self.alpha == 0:
            return f"{lead} + {_fmt(c)} (1 - e^(-{_fmt(self.T)} s))/s"
        return f"{lead} + {_fmt(c)} (e^(-{_fmt(self.alpha * self.T)} s) - e^(-{_fmt(self.T)} s))/s"


Factor = ImpulseTrain | DistributedDelay


def merge_terms(terms: Iterable[Term]) -> list[Term]:
    """Combine terms with equal delay (to 1e-13 relative) and equal integral order."""
    acc: dict[tuple[float, int], float] = {}
    keys: list[tuple[float, int]] = []
    for c, d, m in sorted(terms, key=lambda x: (x[1], x[2])):
        hit = None
        for key in keys[-8:]:
            if key[1] == m and abs(key[0] - d) <= 1e-13 * max(1.0, abs(d)):
                hit = key
                break
        if hit is None:
            keys.append((d, m))
            acc[(d, m)] = c
        else:
            acc[hit] += c
    return [(acc[k], k[0], k[1]) for k in keys if acc[k] != 0.0]


# ----------------------------------------------------------------------------------------
# signals
# ----------------------------------------------------------------------------------------
def node_integrals(t: np.ndarray, v: np.ndarray, slope: np.ndarray, order: int) -> list[np.ndarray]:
    """``J[p][..., j] = (I^p v)(t_j)`` for ``p = 0..order``, v piecewise linear, 0 at t_0."""
    h = np.diff(t)
    J = [v]
    fact = [math.factorial(i) for i in range(order + 3)]
    for p in range(1, order + 1):
        inc = v[..., :-1] * h**p / fact[p] + slope[..., :-1] * h ** (p + 1) / fact[p + 1]
        for i in range(1, p):
            inc = inc + J[p - i][..., :-1] * h**i / fact[i]
        zero = np.zeros(v.shape[:-1] + (1,))
        J.append(np.concatenate([zero, np.cumsum(inc, axis=-1)], axis=-1))
    return J


def eval_integral(t, v, slope, J, m: int, tau: np.ndarray) -> np.ndarray:
    """``(I^m v)(tau)`` exactly, for v piecewise linear on t and 0 before t[0]."""
    idx = np.searchsorted(t, tau, side="right") - 1
    before = idx < 0
    idx = np.clip(idx, 0, t.size - 1)
    x = np.where(before, 0.0, tau - t[idx])
    val = v[..., idx] * x**m / math.factorial(m) + slope[..., idx] * x ** (m + 1) / math.factorial(m + 1)
    for i in range(m):
        val = val + J[m - i][..., idx] * x**i / math.factorial(i)
    return np.where(before, 0.0, val)


# ----------------------------------------------------------------------------------------
# the shaper
# ----------------------------------------------------------------------------------------
