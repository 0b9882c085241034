"""Mode switches located inside a step (shared by the dense realisation and the modal one's Python maps).

A case whose guards change sign in a step is redone: the crossing is located on the cubic
Hermite interpolant of the guard (values and exact derivatives at both ends), refined by
Newton steps on the exact sub-step, and the step is split there (any number of switches
per step); a breakpoint of the reference inside the step splits it too (its derivatives
jump). So the result is exact up to the event-location tolerance (``GUARD_TOL``); the
switching error does not grow with ``dt``. The compiled kernel
(:mod:`dzvload.sim._kernel`) carries the same algorithm in numba.

A realisation ``md`` offers ``advance(m, h, w, full)``, ``gvals``, ``grates``,
``c_value``, ``algebraic`` and the :class:`~dzvload.sim.equations.EquationView` properties.
"""

from __future__ import annotations

import numpy as np

from dzvload.sim.equations import GUARD_TOL, LIN, MAX_SWITCHES, RATE_DN, RATE_UP
from dzvload.sim.loop import ClosedLoop


def settle(md, m: int, w: np.ndarray) -> int:
    """Follow guard transitions at one instant until the mode's guards hold.

    At a switching instant rounding can leave two modes each violating a guard by a
    hair (e.g. the ideal actuator at a rate-limit exit with the command a few microradians
    past the deflection while it moves faster than the limit): the transitions then cycle.
    The mode whose worst guard is least violated is taken; the violation is rounding-sized
    and the next step's guards settle it.
    """
    best_m, best_g = m, -np.inf
    for _ in range(8):
        g = md.gvals(m, w)
        i = int(np.argmin(g))
        if g[i] >= -GUARD_TOL:
            return m
        if g[i] > best_g:
            best_m, best_g = m, float(g[i])
        m = int(md.nxt[m, i])
    return best_m


def hermite_root(g0: float, d0: float, g1: float, d1: float) -> float:
    """Smallest u in [0, 1] where the cubic Hermite interpolant of a guard reaches 0.

    ``g0, g1`` are the guard values at the sub-step ends, ``d0, d1`` its derivatives
    times the sub-step length.
    """
    if g0 <= 0.0:
        return 0.0
    coeffs = [2 * g0 + d0 - 2 * g1 + d1, -3 * g0 - 2 * d0 + 3 * g1 - d1, d0, g0]
    roots = np.roots(coeffs)
    real = roots.real[np.abs(roots.imag) <= 1e-9 * (1.0 + np.abs(roots.real))]
    real = real[(real >= 0.0) & (real <= 1.0 + 1e-12)]
    if real.size:
        return float(min(real.min(), 1.0))
    return g0 / (g0 - g1)  # fallback: linear interpolation


def initial_mode(md, w: np.ndarray, pos: tuple[float, float]) -> int:
    """Mode at the first sample; for ``tau = 0`` delta may have to ramp to clip(c)."""
    if md.ideal and md.reach[RATE_UP]:
        jd = md.nz - 1
        gap = float(np.clip(md.c_value(w), *pos) - w[jd])
        if gap > GUARD_TOL:
            return settle(md, RATE_UP, w)
        if gap < -GUARD_TOL:
            return settle(md, RATE_DN, w)
    return settle(md, LIN, w)


def redo_step(md, m: int, w0: np.ndarray, dt: float, breaks=()) -> tuple[np.ndarray, int, int]:
    """One step of one case with mode switches located inside it.

    ``md`` is a realisation (:class:`DenseModes` or :class:`dzvload.sim.modal.ModalModes`)
    and ``w0`` the extended state at the step start in its coordinates. *breaks* are the
    reference's breakpoints inside the step, ``(u, derivs)`` with ``u`` in (0, 1) the
    fraction of the step (increasing) and ``derivs`` the reference coordinates
    ``r .. r^(p)`` of the new piece there. Returns the extended state at the step end,
    the mode valid from the step start and the end mode.
    """
    m = settle(md, m, w0)
    m_start = m
    w, ua = w0, 0.0
    jr = md.nz
    for ub, derivs in list(breaks) + [(1.0, None)]:
        w, m = advance_interval(md, m, w, ua, ub, dt)
        if derivs is not None:  # a corner of the reference: its derivatives jump
            w = w.copy()
            w[jr:jr + len(derivs)] = derivs
            m = settle(md, m, w)
        ua = ub
    return w, m_start, m


def advance_interval(md, m: int, w: np.ndarray, ua: float, ub: float, dt: float) -> tuple[np.ndarray, int]:
    """``w`` from the fraction *ua* to *ub* of a step, mode switches located inside; returns (w, mode)."""
    u0 = ua
    for _ in range(MAX_SWITCHES):
        H = (ub - u0) * dt
        w_end = md.advance(m, H, w, full=u0 == 0.0 and ub == 1.0)
        g1 = md.gvals(m, w_end)
        viol = np.flatnonzero(g1 < -GUARD_TOL)
        if viol.size == 0:
            return w_end, m
        g0 = md.gvals(m, w)
        d0 = md.grates(m, w) * H
        d1 = md.grates(m, w_end) * H
        roots = [hermite_root(g0[i], d0[i], g1[i], d1[i]) for i in viol]
        k = int(np.argmin(roots))
        i, u = int(viol[k]), roots[k]
        w_u = md.advance(m, u * H, w)
        for _newton in range(4):  # refine the crossing on the exact sub-step
            gi = md.gvals(m, w_u)[i]
            if abs(gi) <= 0.1 * GUARD_TOL:
                break
            slope = md.grates(m, w_u)[i] * H
            if slope == 0.0:
                break
            u_new = min(max(u - gi / slope, 0.0), 1.0)
            if u_new == u:
                break
            u = u_new
            w_u = md.advance(m, u * H, w)
        w = w_u
        u0 = u0 + u * (ub - u0)
        m = settle(md, int(md.nxt[m, i]), w)
        if u0 >= ub:
            return w, m
    # pathological chattering: accept the current mode to the end of the interval
    return md.advance(m, (ub - u0) * dt, w), m


def initial_state(md, lp: ClosedLoop, e0: np.ndarray) -> tuple[np.ndarray, int]:
    """Extended state at the first sample (trim; algebraic delta for ``tau = 0``) and its mode.

    *e0* are the reference coordinates ``r .. r^(p)`` at the first sample.
    """
    nz = md.nz
    w0 = np.zeros(md.nw)
    w0[nz:nz + len(e0)] = e0
    w0[-1] = 1.0
    mode = initial_mode(md, w0, (lp.actuator.pos_min, lp.actuator.pos_max))
    delta = md.algebraic(mode, w0)
    if delta is not None:  # tau = 0: delta is algebraic at the first sample
        w0[nz - 1] = delta
    return w0, mode
