"""Structural filters: Butterworth, Bessel, notch (Eq. 23) with roll-off (Eq. 24), explicit TF.

A :class:`Filter` is a rational transfer function ``N(s) / D(s)`` with the same interface as a
:class:`dzvload.shapers.Shaper` where it matters: ``freqresp(w)``, ``apply(t, u)``,
``step(t)``, ``dc_gain``, ``label``, ``to_dict()``.

* Butterworth (Eq. 19 for n = 2): poles ``w_c exp(j pi (2k + n - 1) / (2n))``, k = 1..n; at
  5.94 rad/s and n = 2 this is Eq. 20, ``35.28 / (s^2 + 8.4 s + 35.28)``.
* Bessel (Eq. 21): ``theta_n(0) / theta_n(s k / w_c)`` with the reverse Bessel polynomial
  ``theta_n(s) = sum_k (2n-k)! / (2^(n-k) k! (n-k)!) s^k`` and ``k`` set by the normalisation,
  as in ``scipy.signal.bessel``: ``"delay"`` (k = 1, group delay 1/w_c at DC), ``"phase"``
  (k = theta_n(0)^(1/n), phase midpoint at w_c), ``"mag"`` (|H(j w_c)| = 1/sqrt(2)).
  Eq. 22 as printed matches none of them (docs/paper-notes.md, item 4): give it with :func:`from_tf`.
* Notch, Eq. 23 ``(s^2 + w^2) / (s^2 + Q w s + w^2)``, optionally times the roll-off
  ``w / (s + w)`` of Eq. 24 (unit DC gain, denominator constant w^3). Eq. 25 as printed has
  DC gain 5.94 (docs/paper-notes.md, item 3); it can be given with :func:`from_tf`, which warns.

The designs are written with numpy (poles and polynomials in closed form) so that the CLI
answers fast; tests check them against ``scipy.signal.butter`` / ``bessel(analog=True)``.

``apply`` is the exact response to a piecewise-linear input (first-order-hold exact
discretisation, Franklin & Powell), starting from the steady state at ``u[0]``.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import Any, Optional, Sequence

import numpy as np

from dzvload.errors import InputError, number
from dzvload.piecewise import check_samples
from dzvload.shapers.base import params_text
from dzvload.shapers.registry import DCGainWarning

__all__ = ["Filter", "butterworth", "bessel", "notch", "from_tf", "identity", "design", "DCGainWarning",
           "BESSEL_NORMS", "FILTER_TYPES"]

BESSEL_NORMS = ("phase", "delay", "mag")
FILTER_TYPES = ("butterworth", "bessel", "notch", "tf")
_DC_TOL = 1e-6


def _positive(where: str, value: Any, unit: str = "rad/s") -> float:
    x = number(where, value)
    if x <= 0:
        raise InputError(where, value, f"{where.lstrip('-')} > 0 [{unit}]")
    return x


def _order(value: Any) -> int:
    try:
        x = float(value)
    except (TypeError, ValueError):
        x = float("nan")
    if isinstance(value, bool) or not (math.isfinite(x) and x.is_integer() and 1 <= x <= 12):
        raise InputError("order", value, "an integer 1 <= order <= 12")
    return int(x)


def _roots_dicts(r: np.ndarray) -> list[dict[str, float]]:
    r = sorted(np.asarray(r, dtype=complex), key=lambda z: (abs(z), z.imag))
    return [{"re": float(z.real), "im": float(z.imag)} for z in r]


@dataclass(frozen=True, eq=False)
class Filter:
    """A rational structural filter ``H(s) = N(s) / D(s)``, immutable.

    Build one with :func:`butterworth`, :func:`bessel`, :func:`notch`, :func:`from_tf`,
    :func:`design` or :func:`identity`.

    Attributes
    ----------
    kind : str
        ``"butterworth"``, ``"bessel"``, ``"notch"``, ``"tf"`` or ``"none"``.
    num, den : tuple of float
        Polynomial coefficients in descending powers of s (``den[0] = 1``).
    params : dict
        Design parameters (JSON-able): ``order``, ``omega`` [rad/s], ``norm``, ``q``, ``rolloff``.
    """

    kind: str
    num: tuple[float, ...]
    den: tuple[float, ...]
    params: dict = field(default_factory=dict)
    name: Optional[str] = None

    # -- properties ------------------------------------------------------------------------
    @property
    def label(self) -> str:
        if self.name:
            return self.name
        if self.kind == "none":
            return "none"
        extra = params_text(self.params)
        return f"{self.kind}({extra})" if extra else self.kind

    @property
    def order(self) -> int:
        return len(self.den) - 1

    @property
    def dc_gain(self) -> float:
        """``H(0) = N(0) / D(0)`` [-]."""
        return float(self.num[-1] / self.den[-1])

    @property
    def poles(self) -> np.ndarray:
        """Poles [rad/s]."""
        return np.roots(self.den) if self.order else np.zeros(0, dtype=complex)

    @property
    def zeros(self) -> np.ndarray:
        """Finite zeros [rad/s]."""
        num = np.trim_zeros(np.asarray(self.num, dtype=float), "f")
        return np.roots(num) if num.size > 1 else np.zeros(0, dtype=complex)

    @property
    def dc_group_delay(self) -> float:
        """Group delay at w = 0, ``D'(0)/D(0) - N'(0)/N(0)`` [s] (lag of a slow input)."""
        n1 = self.num[-2] if len(self.num) > 1 else 0.0
        d1 = self.den[-2] if len(self.den) > 1 else 0.0
        return float(d1 / self.den[-1] - n1 / self.num[-1])

    # -- frequency domain ------------------------------------------------------------------
    def evaluate(self, s: Any) -> np.ndarray:
        """``H(s)`` at complex ``s`` [1/s]."""
        s = np.asarray(s, dtype=complex)
        return np.polyval(self.num, s) / np.polyval(self.den, s)

    def freqresp(self, w: Any) -> np.ndarray:
        """Frequency response ``H(j w)`` for angular frequencies *w* [rad/s]."""
        return self.evaluate(1j * np.asarray(w, dtype=float))

    def bandwidth(self) -> Optional[float]:
        """Lowest frequency where ``|H(jw)| = |H(0)| / sqrt(2)`` [rad/s] (None if never)."""
        if self.order == 0:
            return None
        target = abs(self.dc_gain) / math.sqrt(2.0)
        w_hi = 1.0 + float(np.max(np.abs(self.poles)))
        grid = np.geomspace(1e-4 * w_hi, 1e3 * w_hi, 4000)
        below = np.abs(self.freqresp(grid)) < target
        if not below.any():
            return None
        i = int(np.argmax(below))
        if i == 0:
            return float(grid[0])
        lo, hi = grid[i - 1], grid[i]
        for _ in range(100):
            mid = 0.5 * (lo + hi)
            if abs(self.freqresp(mid)) < target:
                hi = mid
            else:
                lo = mid
        return float(0.5 * (lo + hi))

    # -- time domain -----------------------------------------------------------------------
    def _ss(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """Controller canonical form of N/D (:func:`dzvload.sim.loop.canonical_form`)."""
        from dzvload.sim.loop import canonical_form

        A, B, C, D = canonical_form(self.num, self.den)
        return A, B, C, float(D[0, 0])

    @staticmethod
    def _foh(A: np.ndarray, B: np.ndarray, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Exact FOH step: ``x+ = Phi x + G0 u_k + G1 (u_{k+1} - u_k)``."""
        from scipy.linalg import expm

        n = A.shape[0]
        M = np.zeros((n + 2, n + 2))
        M[:n, :n] = A
        M[:n, n] = B[:, 0]
        M[n, n + 1] = 1.0
        E = expm(M * h)
        return E[:n, :n], E[:n, n], E[:n, n + 1] / h

    def _simulate(self, t: np.ndarray, u: np.ndarray, x0: np.ndarray) -> np.ndarray:
        """Outputs at t for a piecewise-linear input u (batch, n), state x0 (batch, order).

        Steps one interval at a time with the exact FOH step (any grid).
        """
        A, B, C, D = self._ss()
        y = np.empty_like(u)
        x = x0.copy()
        h = np.diff(t)
        uniform = h.size == 0 or np.allclose(h, h[0], rtol=1e-10, atol=0.0)
        cache: dict[float, tuple] = {}
        c = C[0]
        y[:, 0] = x @ c + D * u[:, 0]
        for k in range(h.size):
            key = float(h[0]) if uniform else float(h[k])
            if key not in cache:
                cache[key] = self._foh(A, B, key)
            Phi, G0, G1 = cache[key]
            x = x @ Phi.T + np.outer(u[:, k], G0) + np.outer(u[:, k + 1] - u[:, k], G1)
            y[:, k + 1] = x @ c + D * u[:, k + 1]
        return y

    def _modal_from_rest(self, dt: float, u: np.ndarray, block: int = 16) -> Optional[np.ndarray]:
        """Exact FOH response on a uniform grid from rest (``u[:, 0] = 0``), vectorised.

        The FOH recursion ``x+ = Phi x + G0 u_k + G1 (u_{k+1} - u_k)`` is diagonalised
        (``Phi = V diag(a) V^-1``, distinct filter poles), and each first-order modal
        recurrence ``z_{j+1} = a z_j + f_j`` is solved block by block: inside a block of
        ``L`` samples by one product with the Toeplitz matrix of powers ``a^(j-1-i)``, then
        the block-end states are carried across blocks. Returns None when the eigenvector
        matrix is ill-conditioned (the caller then steps one sample at a time).
        """
        A, B, C, D = self._ss()
        Phi, G0, G1 = self._foh(A, B, dt)
        lam, V = np.linalg.eig(Phi)
        if np.linalg.cond(V) > 1e8:
            return None
        Vinv = np.linalg.inv(V)
        c_modal = C[0] @ V
        b0, b1 = Vinv @ G0, Vinv @ G1
        nb, n = u.shape
        steps = n - 1
        L = max(1, min(block, steps))
        nblk = -(-steps // L)
        f = np.zeros((nb, nblk * L, lam.size), dtype=complex)
        f[:, :steps] = u[:, :-1, None] * b0 + np.diff(u, axis=1)[:, :, None] * b1
        f = f.reshape(nb, nblk, L, lam.size)
        j = np.arange(1, L + 1)[:, None]
        i = np.arange(L)[None, :]
        expo = j - 1 - i
        T = np.where(expo[..., None] >= 0, lam[None, None, :] ** np.maximum(expo, 0)[..., None], 0.0)
        part = np.einsum("jim,bkim->bkjm", T, f)  # block-local particular solutions
        powers = lam[None, :] ** j  # a^j, j = 1..L
        z = np.empty_like(part)
        carry = np.zeros((nb, lam.size), dtype=complex)
        for k in range(nblk):
            z[:, k] = powers[None] * carry[:, None, :] + part[:, k]
            carry = z[:, k, -1]
        z = z.reshape(nb, nblk * L, lam.size)[:, :steps]
        y = np.empty_like(u)
        y[:, 0] = D * u[:, 0]
        y[:, 1:] = np.real(z @ c_modal) + D * u[:, 1:]
        return y

    def apply(self, t: Any, u: Any) -> np.ndarray:
        """Filter a sampled signal exactly (piecewise-linear input, at rest at ``u[0]`` before t[0]).

        Parameters
        ----------
        t : array_like, shape (n,)
            Strictly increasing sample times [s] (uniform grids are fastest).
        u : array_like, shape (..., n)
            Input samples, time on the last axis.

        Returns
        -------
        numpy.ndarray, shape (..., n)
            Output; a constant input gives ``dc_gain`` times that constant.
        """
        t, u = check_samples(t, u)
        if self.order == 0:
            return u * self.dc_gain
        shape = u.shape
        ub = u.reshape(-1, t.size)
        h = np.diff(t)
        if h.size and np.allclose(h, h[0], rtol=1e-10, atol=0.0):
            # Linear and at rest at u[0]: y = dc*u[0] + response of (u - u[0]) from rest.
            u0 = ub[:, :1]
            y = self._modal_from_rest(float(h[0]), ub - u0)
            if y is not None:
                return (self.dc_gain * u0 + y).reshape(shape)
        A, B, _, _ = self._ss()
        xss = -np.linalg.solve(A, B[:, 0])  # steady state per unit input
        x0 = np.outer(ub[:, 0], xss)
        return self._simulate(t, ub, x0).reshape(shape)

    def step(self, t: Any) -> np.ndarray:
        """Exact unit-step response (step applied at t = 0, at rest before) [-].

        Parameters
        ----------
        t : array_like
            Times [s]; negative times give 0.
        """
        t = np.asarray(t, dtype=float)
        if self.order == 0:
            return np.where(t >= 0, self.dc_gain, 0.0)
        grid = np.unique(np.concatenate([[0.0], t[t > 0]]))
        u = np.ones((1, grid.size))
        y = self._simulate(grid, u, np.zeros((1, self.order)))[0]
        return np.where(t >= 0, np.interp(np.maximum(t, 0.0), grid, y), 0.0)

    # -- description -----------------------------------------------------------------------
    def transfer_function(self) -> str:
        def poly(c: Sequence[float]) -> str:
            n = len(c) - 1
            parts = []
            for i, a in enumerate(c):
                p = n - i
                if a == 0:
                    continue
                mag = f"{abs(a):.4g}"
                term = mag if p == 0 else (("" if abs(a) == 1 else mag + " ") + ("s" if p == 1 else f"s^{p}"))
                parts.append(("- " if a < 0 else "+ ") + term)
            text = " ".join(parts) or "0"
            return text[2:] if text.startswith("+ ") else "-" + text[2:]

        return f"({poly(self.num)}) / ({poly(self.den)})"

    def to_dict(self) -> dict[str, Any]:
        """JSON-able description: type, label, params, num, den, dc_gain (+ unit flag), poles, zeros."""
        dc = self.dc_gain
        return {
            "type": self.kind,
            "label": self.label,
            "params": dict(self.params),
            "num": list(self.num),
            "den": list(self.den),
            "transfer_function": "H(s) = " + self.transfer_function(),
            "order": self.order,
            "dc_gain": dc,
            "dc_gain_is_unity": abs(dc - 1.0) <= _DC_TOL,
            "dc_group_delay": self.dc_group_delay if self.order else 0.0,
            "bandwidth_3db": self.bandwidth(),
            "poles": _roots_dicts(self.poles),
            "zeros": _roots_dicts(self.zeros),
        }

    def datasheet(self) -> str:
        """Plain-text datasheet."""
        d = self.to_dict()
        lines = [f"Filter: {self.label}"]

        def row(name: str, value: str) -> None:
            lines.append(f"  {name:<22}{value}")

        for k, v in self.params.items():
            row(k, f"{v:g}" if isinstance(v, float) else str(v))
        lines.append(f"  {d['transfer_function']}")
        if "order" not in self.params:
            row("order", str(d["order"]))
        warn = "" if d["dc_gain_is_unity"] else "   <-- WARNING: not 1, the steady state is scaled"
        row("DC gain", f"{d['dc_gain']:.10g}{warn}")
        row("DC group delay", f"{d['dc_group_delay']:.6f} s")
        if d["bandwidth_3db"] is not None:
            row("-3 dB frequency", f"{d['bandwidth_3db']:.6g} rad/s")
        for p in self.poles:
            w = abs(p)
            row("pole", f"{p.real:.4f} {'+' if p.imag >= 0 else '-'} j{abs(p.imag):.4f}  (omega {w:.4g} rad/s, zeta {-p.real / w:.4g})")
        for z in self.zeros:
            row("zero", f"{z.real:.4f} {'+' if z.imag >= 0 else '-'} j{abs(z.imag):.4f}")
        return "\n".join(lines)


# ----------------------------------------------------------------------------------------
# constructors
# ----------------------------------------------------------------------------------------
def _unit_dc(den: np.ndarray) -> tuple[tuple[float, ...], tuple[float, ...]]:
    den = np.real(np.asarray(den))  # conjugate-pair poles: imaginary parts are rounding
    den = den / den[0]
    return (float(den[-1]),), tuple(float(c) for c in den)


def butterworth(order: int, omega: float) -> Filter:
    """Butterworth low-pass (Eq. 19 for order 2).

    Parameters
    ----------
    order : int
        Filter order n, 1..12.
    omega : float
        Cut-off (-3 dB) frequency w_c [rad/s].

    Returns
    -------
    Filter
        Unit DC gain; ``butterworth(2, 5.94)`` is Eq. 20.
    """
    n = _order(order)
    wc = _positive("omega", omega)
    k = np.arange(1, n + 1)
    poles = wc * np.exp(1j * np.pi * (2 * k + n - 1) / (2 * n))
    num, den = _unit_dc(np.poly(poles))
    return Filter("butterworth", num, den, {"order": n, "omega": wc})


def _reverse_bessel(n: int) -> np.ndarray:
    """Coefficients of the reverse Bessel polynomial theta_n (Eq. 21), descending powers of s."""
    asc = [math.factorial(2 * n - k) / (2 ** (n - k) * math.factorial(k) * math.factorial(n - k)) for k in range(n + 1)]
    return np.asarray(asc[::-1], dtype=float)


def bessel(order: int, omega: float, norm: str = "phase") -> Filter:
    """Bessel (Thomson) low-pass, Eq. 21, with ``scipy.signal.bessel``'s normalisations.

    Parameters
    ----------
    order : int
        Filter order n, 1..12.
    omega : float
        Characteristic frequency w_c [rad/s].
    norm : {"phase", "delay", "mag"}
        ``"phase"``: phase midpoint (-n pi/4) at w_c; ``"delay"``: DC group delay 1/w_c
        (Eq. 21 with theta_n(s / w_c)); ``"mag"``: -3 dB at w_c.

    Returns
    -------
    Filter
        Unit DC gain. Order 2 at 5.94 rad/s: ``35.28/(s^2 + 10.29 s + 35.28)`` (phase),
        ``35.28/(s^2 + 17.82 s + 105.9)`` (delay), ``57.09/(s^2 + 13.09 s + 57.09)`` (mag).
    """
    n = _order(order)
    wc = _positive("omega", omega)
    if norm not in BESSEL_NORMS:
        raise InputError("norm", norm, "one of " + ", ".join(BESSEL_NORMS))
    theta = _reverse_bessel(n)  # descending; theta[-1] = theta_n(0)
    if norm == "delay":
        k = 1.0
    elif norm == "phase":
        k = theta[-1] ** (1.0 / n)
    else:  # |theta(0) / theta(j x)| = 1/sqrt(2) at x = k; |theta(j x)| grows with x
        target = 2.0 * theta[-1] ** 2
        lo, hi = 0.0, 1.0
        while abs(np.polyval(theta, 1j * hi)) ** 2 < target:
            hi *= 2.0
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            if abs(np.polyval(theta, 1j * mid)) ** 2 < target:
                lo = mid
            else:
                hi = mid
        k = 0.5 * (lo + hi)
    # H(s) = theta(0) / theta(s k / wc): coefficient of s^p scales by (k / wc)^p
    powers = np.arange(n, -1, -1)
    num, den_t = _unit_dc(theta * (k / wc) ** powers)
    return Filter("bessel", num, den_t, {"order": n, "omega": wc, "norm": norm})


def notch(omega: float, q: float, rolloff: bool = True) -> Filter:
    """Notch filter, Eq. 23, optionally with the first-order roll-off of Eq. 24.

    Parameters
    ----------
    omega : float
        Notch frequency w_p [rad/s] (also the roll-off corner).
    q : float
        Fading factor Q [-] of Eq. 23 (denominator ``s^2 + Q w_p s + w_p^2``), > 0.
    rolloff : bool
        Multiply by ``w_p / (s + w_p)`` (Eq. 24).

    Returns
    -------
    Filter
        Unit DC gain. With w_p = 5.94 and Q w_p = 2 (Q = 0.3367) and roll-off:
        ``(5.94 s^2 + 209.6) / (s^3 + 7.94 s^2 + 47.16 s + 209.6)`` (cf. Eq. 25, docs/paper-notes.md, item 3).
    """
    wp = _positive("omega", omega)
    qq = _positive("q", q, unit="-")
    num = np.array([1.0, 0.0, wp * wp])
    den = np.array([1.0, qq * wp, wp * wp])
    if rolloff:
        num = wp * num
        den = np.polymul(den, [1.0, wp])
    return Filter("notch", tuple(float(c) for c in num), tuple(float(c) for c in den),
                  {"omega": wp, "q": qq, "rolloff": bool(rolloff)})


def from_tf(num: Sequence[float], den: Sequence[float], name: Optional[str] = None) -> Filter:
    """Filter from explicit coefficients (descending powers of s), e.g. Eq. 22 or Eq. 25.

    Parameters
    ----------
    num, den : sequence of float
        Numerator and denominator; proper (deg num <= deg den), stable (poles with Re < 0).
    name : str, optional
        Label.

    Warns
    -----
    DCGainWarning
        When ``N(0)/D(0)`` differs from 1 by more than 1e-6 (Eq. 25 as printed: 5.94).
    """
    try:
        n = [number("num", c) for c in num]
        d = [number("den", c) for c in den]
    except TypeError:
        raise InputError("num", num, "sequences of numbers") from None
    n = list(np.trim_zeros(np.asarray(n, dtype=float), "f")) or [0.0]
    d = list(np.trim_zeros(np.asarray(d, dtype=float), "f"))
    if not d:
        raise InputError("den", den, "a non-zero polynomial")
    if len(n) > len(d):
        raise InputError("num", num, f"degree <= that of den ({len(d) - 1}): a proper transfer function")
    if d[-1] == 0.0:
        raise InputError("den", den, "D(0) != 0 (no pole at s = 0)")
    if n[-1] == 0.0:
        raise InputError("num", num, "N(0) != 0 (a feed-forward element must pass steady inputs)")
    lead = d[0]
    n = [c / lead for c in n]
    d = [c / lead for c in d]
    if len(d) > 1 and np.any(np.roots(d).real >= 0):
        raise InputError("den", den, "stable poles only (Re p < 0)")
    f = Filter("tf", tuple(n), tuple(d), {}, name=name)
    if abs(f.dc_gain - 1.0) > _DC_TOL:
        warnings.warn(f"filter {f.label}: DC gain {f.dc_gain:.6g}, not 1", DCGainWarning, stacklevel=2)
    return f


def identity() -> Filter:
    """``H(s) = 1`` with the Filter interface."""
    return Filter("none", (1.0,), (1.0,))


def design(kind: str, **params: Any) -> Filter:
    """Build a filter by type name.

    Parameters
    ----------
    kind : str
        ``butterworth`` (order, omega), ``bessel`` (order, omega, norm), ``notch`` (omega, q,
        rolloff) or ``tf`` (num, den).
    **params
        The keyword arguments of that constructor; ``order`` defaults to 2.

    Raises
    ------
    InputError
        ``where`` is ``type``, or the name of an unknown or missing parameter.
    """
    import inspect

    makers = {"butterworth": butterworth, "bessel": bessel, "notch": notch, "tf": from_tf}
    name = str(kind).lower()
    if name not in makers:
        raise InputError("type", kind, "one of " + ", ".join(makers))
    maker = makers[name]
    sig = inspect.signature(maker)
    known = [p for p in sig.parameters if p != "name"]
    for key, value in params.items():
        if key not in known:
            raise InputError(key, value, f"not a parameter of {name} (its parameters: {', '.join(known)})")
    if name in ("butterworth", "bessel"):
        params.setdefault("order", 2)
    for p in known:
        if sig.parameters[p].default is inspect.Parameter.empty and p not in params:
            raise InputError(p, None, f"required by {name}")
    return maker(**params)
