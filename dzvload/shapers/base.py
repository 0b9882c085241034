"""The shaper: a product of factors (:mod:`dzvload.shapers.factors`), immutable, with its exact
time response and its analysis (:mod:`dzvload.shapers.analysis`).

For time-domain work every shaper is expanded into a list of terms
``S(s) = sum_k c_k exp(-s d_k) / s**m_k`` (``m_k`` = 0 for impulses, 1 for a distributed
delay, more for cascades of distributed delays), so that for an input ``u``

    y(t) = sum_k c_k (I^{m_k} u)(t - d_k),

with ``I^m`` the m-fold integral. For a piecewise-linear input the m-fold integral is a
piecewise polynomial that is evaluated exactly at any time, so :meth:`Shaper.apply` is exact
for any delay, on or off the sampling grid, and :meth:`Shaper.exact` gives the output as a
piecewise polynomial exact between samples too.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Optional

import numpy as np

from dzvload.errors import InputError
from dzvload.piecewise import check_samples
from dzvload.shapers import analysis
from dzvload.shapers.factors import (
    DistributedDelay,
    Factor,
    ImpulseTrain,
    Mode,
    Term,
    eval_integral,
    merge_terms,
    node_integrals,
    params_text,
)

__all__ = ["DistributedDelay", "ImpulseTrain", "Mode", "Shaper", "Term", "params_text"]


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
            terms = merge_terms((c1 * c2, d1 + d2, m1 + m2) for c1, d1, m1 in terms for c2, d2, m2 in f.terms())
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
        t, u = check_samples(t, u)
        if not self.factors:
            return u.copy()
        u0 = u[..., :1]
        v = u - u0
        slope = np.zeros_like(v)
        if t.size > 1:
            slope[..., :-1] = np.diff(v, axis=-1) / np.diff(t)
        terms = self.terms
        order = max((m for _, _, m in terms), default=0)
        J = node_integrals(t, v, slope, order)
        y = u0 * self.dc_gain + np.zeros_like(v)
        for c, d, m in terms:
            y = y + c * eval_integral(t, v, slope, J, m, t - d)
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

        t, u = check_samples(t, u)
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
        J = node_integrals(t, v, slope, order)
        D = np.zeros((breaks.size, p + 1))
        D[:, 0] = u0 * self.dc_gain
        for c, d, m in terms:
            tau = mid - d
            for j in range(min(m, p) + 1):  # d^j/dt^j of I^m u is I^(m-j) u
                D[:, j] += c * eval_integral(t, v, slope, J, m - j, tau)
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
        return analysis.shaper_zeros(self, k)

    def cancelled_mode(self) -> Optional[Mode]:
        """The mode whose poles the dominant zero pair cancels (lowest-frequency one)."""
        modes = analysis.cancelled_modes(self)
        return min(modes, key=lambda m: m.omega) if modes else None

    def cancelled_modes(self) -> list[Mode]:
        """One cancelled mode per factor (dominant zero pair of each), sorted by frequency."""
        return analysis.cancelled_modes(self)

    def sensitivity(self, w_ratio: Any, zeta: Optional[float] = None, omega0: Optional[float] = None) -> np.ndarray:
        """Residual vibration ``V(w/w0)`` [-] (Singer & Seering); see analysis.sensitivity."""
        return analysis.sensitivity(self, w_ratio, zeta=zeta, omega0=omega0)

    def insensitivity_band(self, vtol: float = 0.05, zeta: Optional[float] = None, omega0: Optional[float] = None):
        """Frequency-ratio band around 1 with ``V <= vtol``; see analysis.insensitivity_band."""
        return analysis.insensitivity_band(self, vtol, zeta=zeta, omega0=omega0)

    def transfer_function(self) -> str:
        """S(s) as text in the form of Eq. 18, one bracket per factor."""
        if not self.factors:
            return "1"
        parts = [f.expression() for f in self.factors]
        return parts[0] if len(parts) == 1 else " * ".join(f"[{p}]" for p in parts)

    def to_dict(self, n_zeros: int = 5) -> dict[str, Any]:
        """JSON-able description; see :func:`dzvload.shapers.analysis.describe`."""
        return analysis.describe(self, n_zeros=n_zeros)

    def __repr__(self) -> str:  # pragma: no cover - cosmetic
        return f"Shaper({self.label!r}, S(s) = {self.transfer_function()})"
