"""Shaper objects: factors, the :class:`Shaper` itself and its exact time-domain algebra.

A shaper is a product of *factors* (one per designed shaper; a cascade has several):

* :class:`ImpulseTrain` -- lumped delays, ``S(s) = sum_i a_i exp(-s t_i)`` (Eq. 2-3 and the
  ZV family).
* :class:`DistributedDelay` -- the D^alpha ZV shaper of Eq. 2 and Eq. 6,
  ``S(s) = A + B (exp(-s alpha T) - exp(-s T)) / ((1 - alpha) T s)`` with ``B = 1 - A``.
  ``B`` is stored separately so that it stays accurate when ``A -> 1`` (zeta -> 1).

For time-domain work every shaper is expanded into a list of terms
``S(s) = sum_k c_k exp(-s d_k) / s**m_k`` (``m_k`` = 0 for impulses, 1 for a distributed
delay, more for cascades of distributed delays), so that for an input ``u``

    y(t) = sum_k c_k (I^{m_k} u)(t - d_k),

with ``I^m`` the m-fold integral. For a piecewise-linear input the m-fold integral is a
piecewise polynomial that is evaluated exactly at any time, so :meth:`Shaper.apply` is exact
for any delay, on or off the sampling grid. The frequency response is evaluated per factor
in closed form with ``expm1`` (no Pade approximation, no cancellation near w = 0).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Iterable, Optional

import numpy as np

from dzvload.errors import InputError

__all__ = ["Mode", "ImpulseTrain", "DistributedDelay", "Shaper", "Term"]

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


def _merge_terms(terms: Iterable[Term]) -> list[Term]:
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
def _check_signal(t: Any, u: Any) -> tuple[np.ndarray, np.ndarray]:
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


def _node_integrals(t: np.ndarray, v: np.ndarray, slope: np.ndarray, order: int) -> list[np.ndarray]:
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


def _eval_integral(t, v, slope, J, m: int, tau: np.ndarray) -> np.ndarray:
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
@dataclass(frozen=True, eq=False)
class Shaper:
    """A feed-forward zero-vibration shaper: a product of factors, immutable.

    Build one with :func:`dzvload.shapers.design`, :func:`~dzvload.shapers.from_params`,
    :func:`~dzvload.shapers.from_impulses`, :func:`~dzvload.shapers.cascade` or
    :func:`~dzvload.shapers.identity`; do not call the constructor directly.

    Attributes
    ----------
    kind : str
        ``"zv"``, ``"zvd"``, ``"zvdd"``, ``"ei"``, ``"ei2"``, ``"ei3"``, ``"dzv"``,
        ``"impulses"``, ``"params"``, ``"cascade"`` or ``"none"``.
    factors : tuple
        :class:`ImpulseTrain` / :class:`DistributedDelay` factors whose product is S(s).
    omega : float or None
        Design (nominal) natural frequency [rad/s]; for a cascade the lowest one.
    zeta : float or None
        Design damping ratio [-].
    params : dict
        Design parameters (``alpha``, ``vtol``), JSON-able.
    components : tuple of Shaper
        The shapers a cascade was built from (empty otherwise).
    """

    kind: str
    factors: tuple[Factor, ...]
    omega: Optional[float] = None
    zeta: Optional[float] = None
    params: dict = field(default_factory=dict)
    components: tuple["Shaper", ...] = ()
    name: Optional[str] = None

    # -- structure -------------------------------------------------------------------------
    @property
    def label(self) -> str:
        """Short human-readable name, e.g. ``"dzv(alpha=0.25) 5.94 rad/s zeta=0.1"``."""
        if self.name:
            return self.name
        if self.kind == "none":
            return "none"
        if self.kind == "cascade":
            return " * ".join(c.label for c in self.components)
        extra = params_text(self.params)
        head = f"{self.kind}({extra})" if extra else self.kind
        if self.omega is not None:
            return f"{head} {self.omega:g} rad/s zeta={self.zeta:g}"
        return head

    @property
    def terms(self) -> list[Term]:
        """Expanded terms ``(c_k, d_k [s], m_k)`` of ``S(s) = sum c_k e^{-s d_k} / s^{m_k}``."""
        terms: list[Term] = [(1.0, 0.0, 0)]
        for f in self.factors:
            terms = _merge_terms((c1 * c2, d1 + d2, m1 + m2) for c1, d1, m1 in terms for c2, d2, m2 in f.terms())
        return terms

    @property
    def impulses(self) -> dict[str, list[float]]:
        """The lumped (Dirac) part of the impulse response: ``{"amplitudes", "times" [s]}``."""
        lumped = [(c, d) for c, d, m in self.terms if m == 0]
        return {"amplitudes": [c for c, _ in lumped], "times": [d for _, d in lumped]}

    @property
    def duration(self) -> float:
        """Time after which the impulse response is zero [s]."""
        return float(sum(f.duration for f in self.factors))

    @property
    def dc_gain(self) -> float:
        """``S(0)`` [-]; 1 for every designed shaper."""
        return float(np.prod([f.dc_gain for f in self.factors])) if self.factors else 1.0

    @property
    def is_nonnegative(self) -> bool:
        """True when every impulse and distributed weight is >= 0 (monotone step response)."""
        for f in self.factors:
            if isinstance(f, ImpulseTrain) and min(f.amplitudes) < 0:
                return False
            if isinstance(f, DistributedDelay) and (f.A < 0 or f.B < 0):
                return False
        return True

    # -- frequency domain ------------------------------------------------------------------
    def evaluate(self, s: Any) -> np.ndarray:
        """Transfer function ``S(s)`` at complex ``s`` [1/s] (exact, stable near 0)."""
        s = np.asarray(s, dtype=complex)
        out = np.ones(s.shape, dtype=complex)
        for f in self.factors:
            out = out * f.evaluate(s)
        return out

    def freqresp(self, w: Any) -> np.ndarray:
        """Frequency response ``S(j w)``.

        Parameters
        ----------
        w : array_like
            Angular frequencies [rad/s].

        Returns
        -------
        numpy.ndarray of complex
            Exact response (delays evaluated as ``exp``, no Pade), same shape as ``w``.
        """
        return self.evaluate(1j * np.asarray(w, dtype=float))

    # -- time domain -------------------------------------------------------------------------
    def step(self, t: Any) -> np.ndarray:
        """Exact unit-step response ``sum_k c_k (t - d_k)_+^{m_k} / m_k!`` [-].

        Parameters
        ----------
        t : array_like
            Times [s] (any order; the step is applied at t = 0).
        """
        t = np.asarray(t, dtype=float)
        y = np.zeros(t.shape)
        for c, d, m in self.terms:
            x = t - d
            y = y + np.where(x >= 0, c * np.maximum(x, 0.0) ** m / math.factorial(m), 0.0)
        return np.where(t >= self.duration, self.dc_gain, y)

    def impulse(self, t: Any) -> np.ndarray:
        """Regular (density) part of the impulse response [1/s]; the Dirac part is :attr:`impulses`.

        Parameters
        ----------
        t : array_like
            Times [s].
        """
        t = np.asarray(t, dtype=float)
        y = np.zeros(t.shape)
        for c, d, m in self.terms:
            if m == 0:
                continue
            x = t - d
            y = y + np.where(x >= 0, c * np.maximum(x, 0.0) ** (m - 1) / math.factorial(m - 1), 0.0)
        return np.where(t >= self.duration, 0.0, y)

    def apply(self, t: Any, u: Any) -> np.ndarray:
        """Shape a sampled signal, exactly.

        The input is taken as piecewise linear between samples and at rest at ``u[..., 0]``
        before ``t[0]``; the output at the sample times is then exact (to rounding) for any
        delay, on or off the grid, and any (also non-uniform) grid.

        Parameters
        ----------
        t : array_like, shape (n,)
            Strictly increasing sample times [s].
        u : array_like, shape (..., n)
            Input samples (any unit), time on the last axis.

        Returns
        -------
        numpy.ndarray, shape (..., n)
            Shaped signal in the unit of ``u``.
        """
        t, u = _check_signal(t, u)
        if not self.factors:
            return u.copy()
        u0 = u[..., :1]
        v = u - u0
        slope = np.zeros_like(v)
        if t.size > 1:
            slope[..., :-1] = np.diff(v, axis=-1) / np.diff(t)
        terms = self.terms
        order = max((m for _, _, m in terms), default=0)
        J = _node_integrals(t, v, slope, order)
        y = u0 * self.dc_gain + np.zeros_like(v)
        for c, d, m in terms:
            y = y + c * _eval_integral(t, v, slope, J, m, t - d)
        return y

    def exact(self, t: Any, u: Any):
        """The shaped signal on ``[t[0], t[-1]]`` as an exact piecewise polynomial.

        The input is taken as piecewise linear between samples and at rest at ``u[0]``
        before ``t[0]`` (as :meth:`apply`). Each term ``c_k e^{-s d_k} / s^{m_k}`` of
        ``S(s)`` turns the input's corners into corners at ``t_i + d_k`` and raises the
        degree by ``m_k``, so the output is a polynomial of degree ``1 + max m_k`` between
        the breakpoints ``{t_i + d_k}`` (Eq. 1-2 in the time domain, ``y(t) = sum_k c_k
        (I^{m_k} u)(t - d_k)``). The breakpoints fall anywhere between samples; the
        engine steps through them exactly (:func:`dzvload.sim.simulate`).

        Parameters
        ----------
        t : array_like, shape (n,)
            Strictly increasing sample times [s].
        u : array_like, shape (n,)
            Input samples (any unit).

        Returns
        -------
        dzvload.piecewise.PiecewisePolynomial
            Equal to :meth:`apply` at the samples (to rounding), exact in between.
        """
        from dzvload.piecewise import PiecewisePolynomial, taylor_shift

        t, u = _check_signal(t, u)
        if u.ndim != 1:
            raise InputError("u", u.shape, "one signal (a 1-D array)")
        terms = self.terms if self.factors else [(1.0, 0.0, 0)]
        order = max(m for _, _, m in terms)
        p = 1 + order
        u0 = float(u[0])
        v = u - u0
        slope = np.zeros_like(v)
        if t.size > 1:
            slope[:-1] = np.diff(v) / np.diff(t)
        # the input's corners: where its slope changes (from rest before t[0]); changes at
        # the rounding level of the slopes (a straight ramp's samples) are none
        jump = np.abs(slope - np.r_[0.0, slope[:-1]])
        corners = t[jump > 1e-12 * max(float(np.max(np.abs(slope))), 1e-300)]
        delays = np.unique([d for _, d, _ in terms])
        cand = np.sort((corners[:, None] + delays[None, :]).ravel())
        t_end = float(t[-1])
        tol = 1e-9 * (float(np.min(np.diff(t))) if t.size > 1 else 1.0)
        cand = cand[(cand > t[0] + tol) & (cand < t_end - tol)]
        breaks = [float(t[0])]
        for b in cand:  # breakpoints closer than tol are one
            if b - breaks[-1] > tol:
                breaks.append(float(b))
        breaks = np.array(breaks)
        ends = np.r_[breaks[1:], t_end if t_end > breaks[-1] else breaks[-1] + 1.0]
        mid = 0.5 * (breaks + ends)  # inside every piece: no breakpoint ambiguity
        J = _node_integrals(t, v, slope, order)
        D = np.zeros((breaks.size, p + 1))
        D[:, 0] = u0 * self.dc_gain
        for c, d, m in terms:
            tau = mid - d
            for j in range(min(m, p) + 1):  # d^j/dt^j of I^m u is I^(m-j) u
                D[:, j] += c * _eval_integral(t, v, slope, J, m - j, tau)
            if m + 1 <= p:  # and the (m+1)-th derivative is the input's slope
                idx = np.searchsorted(t, tau, side="right") - 1
                D[:, m + 1] += c * np.where(idx < 0, 0.0, slope[np.clip(idx, 0, None)])
        return PiecewisePolynomial(breaks, taylor_shift(D, breaks - mid))

    # -- analysis (implemented in dzvload.shapers.analysis) --------------------------------
    def zeros(self, k: int = 5) -> list[complex]:
        """First *k* zeros in the closed upper half plane, sorted by imaginary part [rad/s].

        Conjugates are implied; a multiple zero is repeated. See
        :func:`dzvload.shapers.analysis.shaper_zeros`.
        """
        from dzvload.shapers.analysis import shaper_zeros

        return shaper_zeros(self, k)

    def cancelled_mode(self) -> Optional[Mode]:
        """The mode whose poles the dominant zero pair cancels (lowest-frequency one)."""
        from dzvload.shapers.analysis import cancelled_modes

        modes = cancelled_modes(self)
        return min(modes, key=lambda m: m.omega) if modes else None

    def cancelled_modes(self) -> list[Mode]:
        """One cancelled mode per factor (dominant zero pair of each), sorted by frequency."""
        from dzvload.shapers.analysis import cancelled_modes

        return cancelled_modes(self)

    def sensitivity(self, w_ratio: Any, zeta: Optional[float] = None, omega0: Optional[float] = None) -> np.ndarray:
        """Residual vibration ``V(w/w0)`` [-] (Singer & Seering); see analysis.sensitivity."""
        from dzvload.shapers.analysis import sensitivity

        return sensitivity(self, w_ratio, zeta=zeta, omega0=omega0)

    def insensitivity_band(self, vtol: float = 0.05, zeta: Optional[float] = None, omega0: Optional[float] = None):
        """Frequency-ratio band around 1 with ``V <= vtol``; see analysis.insensitivity_band."""
        from dzvload.shapers.analysis import insensitivity_band

        return insensitivity_band(self, vtol, zeta=zeta, omega0=omega0)

    def transfer_function(self) -> str:
        """S(s) as text in the form of Eq. 18, one bracket per factor."""
        if not self.factors:
            return "1"
        parts = [f.expression() for f in self.factors]
        return parts[0] if len(parts) == 1 else " * ".join(f"[{p}]" for p in parts)

    def to_dict(self, n_zeros: int = 5) -> dict[str, Any]:
        """JSON-able description; see :func:`dzvload.shapers.analysis.describe`."""
        from dzvload.shapers.analysis import describe

        return describe(self, n_zeros=n_zeros)

    def __repr__(self) -> str:  # pragma: no cover - cosmetic
        return f"Shaper({self.label!r}, S(s) = {self.transfer_function()})"
