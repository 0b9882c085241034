"""Lumped-delay shapers: each one a small pure function ``(omega, zeta, ...) -> (amplitudes, times)``.

Amplitudes sum to 1 and the first time is 0 (Klipper ``shaper_defs.py`` pattern); the table
that registers them with their valid damping ranges is :data:`dzvload.shapers.registry.SHAPERS`.

* ZV (paper Eq. 3-5; Singer & Seering 1990, Smith 1957 "posicast"), ZVD and ZVDD
  (Singer & Seering 1990; ZVD = ZV * ZV, ZVDD = ZV * ZV * ZV) in closed form.
* EI, two-hump EI and three-hump EI (Singhose, Seering & Singer 1994; Singhose, Porter,
  Tuttle & Singer 1997). Their published closed forms hold for undamped modes. For
  ``zeta > 0`` this module does not use curve fits: it solves the defining constraint
  equations exactly (see :func:`ei_constraints`) by Newton's method, starting from the
  undamped closed form and continuing in zeta. At ``zeta = 0`` the solution *is* the
  published closed form (tested).

Notation: ``K = exp(-zeta pi / sqrt(1 - zeta^2))``, damped period
``T_d = 2 pi / (omega sqrt(1 - zeta^2))``.
"""

from __future__ import annotations

import functools
import math
from typing import Callable

import numpy as np

from dzvload.errors import InputError

__all__ = ["zv", "zvd", "zvdd", "ei", "ei2", "ei3", "ei_constraints", "ei_undamped"]

Impulses = tuple[tuple[float, ...], tuple[float, ...]]


def _k_td(omega: float, zeta: float) -> tuple[float, float]:
    df = math.sqrt(1.0 - zeta * zeta)
    return math.exp(-zeta * math.pi / df), 2.0 * math.pi / (omega * df)


def _normalise(amps: list[float], times: list[float]) -> Impulses:
    total = math.fsum(amps)
    return tuple(a / total for a in amps), tuple(float(t) for t in times)


def zv(omega: float, zeta: float) -> Impulses:
    """Zero-vibration shaper, Eq. 4: ``A = 1/(1+K)`` at 0 and ``1-A`` at ``T = pi/Omega``.

    Parameters
    ----------
    omega : float
        Natural frequency of the mode [rad/s].
    zeta : float
        Damping ratio of the mode [-], ``0 <= zeta < 1``.

    Returns
    -------
    (amplitudes, times)
        Amplitudes [-] (sum 1) and times [s]; zeros by Eq. 5.
    """
    K, td = _k_td(omega, zeta)
    return _normalise([1.0, K], [0.0, 0.5 * td])


def zvd(omega: float, zeta: float) -> Impulses:
    """ZVD shaper (Singer & Seering 1990): ``[1, 2K, K^2]/(1+K)^2`` at ``0, T_d/2, T_d``.

    Parameters are those of :func:`zv`; the zeros are those of ZV, each double.
    """
    K, td = _k_td(omega, zeta)
    return _normalise([1.0, 2.0 * K, K * K], [0.0, 0.5 * td, td])


def zvdd(omega: float, zeta: float) -> Impulses:
    """ZVDD shaper: ``[1, 3K, 3K^2, K^3]/(1+K)^3`` at ``0, T_d/2, T_d, 3T_d/2`` (triple ZV zeros).

    Parameters are those of :func:`zv`.
    """
    K, td = _k_td(omega, zeta)
    return _normalise([1.0, 3.0 * K, 3.0 * K * K, K**3], [0.0, 0.5 * td, td, 1.5 * td])


# ----------------------------------------------------------------------------------------
# extra-insensitive shapers
# ----------------------------------------------------------------------------------------
def ei_undamped(humps: int, vtol: float) -> Impulses:
    """Published closed forms for undamped modes, times in units of ``1/omega`` (T = 2 pi).

    EI (Singhose et al. 1994): ``[(1+V)/4, (1-V)/2, (1+V)/4]`` at ``0, T/2, T``.
    Two-hump EI (Singhose et al. 1997): ``X = (V^2 (sqrt(1-V^2) + 1))^(1/3)``,
    ``a1 = (3X^2 + 2X + 3V^2)/(16X)``, ``a2 = 1/2 - a1``: ``[a1, a2, a2, a1]`` at ``k T/2``.
    Three-hump EI: ``a1 = (1 + 3V + 2 sqrt(2 V (V+1)))/16``, ``a2 = (1-V)/4``,
    ``a3 = 1 - 2(a1 + a2)``: ``[a1, a2, a3, a2, a1]`` at ``k T/2``.

    Parameters
    ----------
    humps : int
        1, 2 or 3.
    vtol : float
        Tolerated residual vibration V [-].
    """
    V = vtol
    if humps == 1:
        amps = [(1 + V) / 4, (1 - V) / 2, (1 + V) / 4]
    elif humps == 2:
        X = (V * V * (math.sqrt(1 - V * V) + 1)) ** (1.0 / 3.0)
        a1 = (3 * X * X + 2 * X + 3 * V * V) / (16 * X)
        amps = [a1, 0.5 - a1, 0.5 - a1, a1]
    elif humps == 3:
        a1 = (1 + 3 * V + 2 * math.sqrt(2 * V * (V + 1))) / 16
        a2 = (1 - V) / 4
        amps = [a1, a2, 1 - 2 * (a1 + a2), a2, a1]
    else:
        raise ValueError(humps)
    return tuple(amps), tuple(math.pi * k for k in range(len(amps)))


def _q(amps: np.ndarray, taus: np.ndarray, zeta: float, r: float) -> tuple[complex, complex]:
    """Scaled residual vector Q(r) = exp(-zeta r tau_N) S(p(r)) and dQ/dr (omega = 1 units)."""
    kappa = zeta * (taus - taus[-1]) - 1j * math.sqrt(1 - zeta * zeta) * taus
    e = amps * np.exp(r * kappa)
    return complex(e.sum()), complex((e * kappa).sum())


def _layout(humps: int) -> tuple[int, int, int, bool]:
    """(impulses, free zero ratios, free hump ratios, central hump at r = 1)."""
    return {1: (3, 2, 0, True), 2: (4, 2, 2, False), 3: (5, 4, 2, True)}[humps]


def ei_constraints(humps: int, zeta: float, vtol: float, x: np.ndarray) -> np.ndarray:
    """Residuals of the EI constraint equations (all zero at a solution).

    Unknowns ``x = [a_1..a_n, tau_2..tau_n, zero ratios, hump ratios]`` with times
    ``tau = omega t`` [rad] and ratios ``r = w/omega``. Equations, with V the residual
    vibration of :func:`dzvload.shapers.analysis.sensitivity`:

    * ``sum a_i = 1``;
    * ``V(r) = 0`` (real and imaginary part of S) at every zero ratio, and at ``r = 1`` for
      the two-hump EI;
    * ``V(r)^2 = Vtol^2`` and ``d V^2 / dr = 0`` at every hump ratio, and at ``r = 1`` for
      EI and three-hump EI.

    Parameters
    ----------
    humps : int
        1 (EI), 2 or 3.
    zeta : float
        Damping ratio of the mode [-].
    vtol : float
        Hump height V_tol [-].
    x : numpy.ndarray
        Unknowns as above.
    """
    n, nz, nh, central = _layout(humps)
    amps = x[:n]
    taus = np.concatenate([[0.0], x[n : 2 * n - 1]])
    zr = x[2 * n - 1 : 2 * n - 1 + nz]
    hr = x[2 * n - 1 + nz :]
    res = [amps.sum() - 1.0]
    zeros = list(zr) if central else list(zr) + [1.0]
    humps_r = list(hr) + ([1.0] if central else [])
    for r in zeros:
        q, _ = _q(amps, taus, zeta, r)
        res += [q.real, q.imag]
    for r in humps_r:
        q, dq = _q(amps, taus, zeta, r)
        res += [q.real * q.real + q.imag * q.imag - vtol**2, 2.0 * (q.conjugate() * dq).real]
    return np.asarray(res)


def _newton_system(fun: Callable[[np.ndarray], np.ndarray], x0: np.ndarray, tol: float = 1e-13) -> np.ndarray | None:
    """Damped Newton with a forward-difference Jacobian for a small square system.

    (scipy.optimize would do, but importing it costs ~0.3 s and the CLI must answer fast;
    tests check the result against scipy.optimize.least_squares.)
    """
    with np.errstate(over="ignore", invalid="ignore"):
        return _newton_iterations(fun, np.array(x0, dtype=float), tol)


def _newton_iterations(fun: Callable[[np.ndarray], np.ndarray], x: np.ndarray, tol: float) -> np.ndarray | None:
    f = fun(x)
    for _ in range(60):
        norm = float(np.linalg.norm(f))
        if norm < tol:
            return x
        J = np.empty((f.size, x.size))
        for j in range(x.size):
            h = 1e-7 * max(1.0, abs(x[j]))
            xp = x.copy()
            xp[j] += h
            J[:, j] = (fun(xp) - f) / h
        try:
            dx = np.linalg.solve(J, -f)
        except np.linalg.LinAlgError:
            return None
        lam = 1.0
        while lam > 1e-4:
            xn = x + lam * dx
            fn = fun(xn)
            if np.all(np.isfinite(fn)) and np.linalg.norm(fn) < norm:
                break
            lam *= 0.5
        else:
            return None
        x, f = xn, fn
    return x if float(np.linalg.norm(f)) < 1e-10 else None


def _undamped_unknowns(humps: int, vtol: float) -> np.ndarray:
    """Unknown vector at zeta = 0: closed form + zero/hump ratios located on a grid."""
    n, nz, nh, central = _layout(humps)
    amps, taus = ei_undamped(humps, vtol)
    a, t = np.asarray(amps), np.asarray(taus)
    r = np.linspace(0.05, 1.95, 19001)
    V = np.abs((a[None, :] * np.exp(-1j * r[:, None] * t[None, :])).sum(axis=1))
    inner = slice(1, -1)
    mins = r[inner][(V[1:-1] < V[:-2]) & (V[1:-1] <= V[2:])]
    maxs = r[inner][(V[1:-1] > V[:-2]) & (V[1:-1] >= V[2:])]
    zr = [m for m in mins if abs(m - 1.0) > 1e-3]
    hr = [m for m in maxs if abs(m - 1.0) > 1e-3]
    if len(zr) != nz or len(hr) != nh:  # pragma: no cover - guarded by tests of all three
        raise ArithmeticError("unexpected undamped EI sensitivity curve")
    return np.concatenate([a, t[1:], zr, hr])


def _valid(humps: int, x: np.ndarray) -> bool:
    n, nz, nh, _ = _layout(humps)
    amps = x[:n]
    taus = np.concatenate([[0.0], x[n : 2 * n - 1]])
    ratios = x[2 * n - 1 :]
    return bool(np.all(amps > 0) and np.all(np.diff(taus) > 0) and np.all(ratios > 0))


@functools.lru_cache(maxsize=128)
def _ei_normalised(humps: int, zeta: float, vtol: float) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Solve the EI constraints for omega = 1 (times in rad), continuing from zeta = 0."""
    x = _newton_system(lambda y: ei_constraints(humps, 0.0, vtol, y), _undamped_unknowns(humps, vtol))
    if x is None or not _valid(humps, x):
        raise InputError("vtol", vtol, f"a tolerance for which the {humps}-hump EI shaper exists (try 0.01 .. 0.2)")
    z, step = 0.0, 0.05
    while z < zeta:
        z_next = min(zeta, z + step)
        guess = x.copy()
        n = _layout(humps)[0]
        # damping stretches the impulse times like 1/sqrt(1 - zeta^2) (as for ZV)
        grow = math.sqrt((1 - z * z) / (1 - z_next * z_next))
        guess[n : 2 * n - 1] *= grow
        xn = _newton_system(lambda y, z_next=z_next: ei_constraints(humps, z_next, vtol, y), guess)
        if xn is None or not _valid(humps, xn):
            if step < 1e-3:
                raise InputError("zeta", zeta, f"no {humps}-hump EI solution beyond zeta = {z:.3f} for vtol = {vtol}")
            step *= 0.5
            continue
        x, z = xn, z_next
    n = _layout(humps)[0]
    amps = x[:n] / x[:n].sum()
    taus = np.concatenate([[0.0], x[n : 2 * n - 1]])
    return tuple(float(a) for a in amps), tuple(float(t) for t in taus)


def _ei(humps: int, omega: float, zeta: float, vtol: float) -> Impulses:
    if not (0.0 < vtol < 1.0):
        raise InputError("vtol", vtol, "0 < vtol < 1")
    amps, taus = _ei_normalised(humps, float(zeta), float(vtol))
    return amps, tuple(t / omega for t in taus)


def ei(omega: float, zeta: float, vtol: float = 0.05) -> Impulses:
    """Extra-insensitive (EI) shaper: 3 impulses, ``V = vtol`` with zero slope at omega.

    Parameters
    ----------
    omega : float
        Natural frequency of the mode [rad/s].
    zeta : float
        Damping ratio of the mode [-].
    vtol : float
        Tolerated residual vibration at omega [-], ``0 < vtol < 1`` (default 0.05).

    Returns
    -------
    (amplitudes, times)
        Amplitudes [-] (sum 1) and times [s]. Undamped: the closed form of
        :func:`ei_undamped`; damped: exact solution of :func:`ei_constraints`.
    """
    return _ei(1, omega, zeta, vtol)


def ei2(omega: float, zeta: float, vtol: float = 0.05) -> Impulses:
    """Two-hump EI shaper: 4 impulses, zero vibration at omega, two humps of height vtol.

    Parameters are those of :func:`ei`.
    """
    return _ei(2, omega, zeta, vtol)


def ei3(omega: float, zeta: float, vtol: float = 0.05) -> Impulses:
    """Three-hump EI shaper: 5 impulses, three humps of height vtol (the middle one at omega).

    Parameters are those of :func:`ei`.
    """
    return _ei(3, omega, zeta, vtol)
