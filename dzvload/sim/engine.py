"""Batched closed-loop simulation with the nonlinear actuator (exact piecewise-affine stepping).

Method
------
The state of one loop is ``z = [x; xc; delta]`` (plant, controller, actuator). In any
instant the actuator (:mod:`dzvload.sim.actuator`) is in one of five *modes*, and in
each mode the loop is an affine LTI system ``z' = F z + G r + S r' + h``:

====  =================  ===========================================================
code  mode               actuator equation
====  =================  ===========================================================
0     ``linear``         ``tau > 0``: ``delta' = (c - delta)/tau``;
                         ``tau = 0``: ``delta = c`` (eliminated algebraically)
1     ``saturated_high`` ``delta' = (pos_max - delta)/tau``; ``tau = 0``: ``delta = pos_max``
2     ``saturated_low``  as 1 with ``pos_min``
3     ``rate_up``        ``delta' = +rate_limit`` (a ramp)
4     ``rate_down``      ``delta' = -rate_limit``
====  =================  ===========================================================

The reference ``r`` is piecewise linear between samples, so with the extended state
``w = [z; r; r'; 1]`` each mode is ``w' = Omega w`` and one step of length ``h`` is
``w(t + h) = expm(Omega h) w(t)`` -- the exact first-order-hold discretisation
(Van Loan's block exponential). Each mode's region is an intersection of half-spaces
``g_i(w) >= 0`` (guards, affine in ``w``, in rad); leaving guard ``i`` enters a fixed next
mode. A case whose guards change sign in a step (rare: a few times per manoeuvre) is
redone: the crossing is located on the cubic Hermite interpolant of the guard (values
and exact derivatives at both ends), refined by Newton steps on the exact sub-step, and
the step is split there (any number of switches per step). So the result is exact up to
the event-location tolerance (``GUARD_TOL``); the switching error does not grow with ``dt``.

Two realisations of the same exact step
---------------------------------------
``dense`` (this module): the full-step operators ``expm(Omega h)`` of every mode, with
the guard values at both step ends stacked under them, computed once per loop; the hot
loop is one batched matrix-vector product per step, ``O(nz^2)`` per case and step.

``modal`` (:mod:`dzvload.sim.modal`, hot loop compiled with numba): one real eigenvector
basis per loop, that of the loop with no limit active, in which the linear mode is
block diagonal (real 2x2 blocks) and every other mode differs from it by a rank-one
feedback term (only the actuator row changes), whose exact step is kept as a low-rank
correction. ``O(nz)`` per case and step plus the recorded outputs. Used for loops whose
eigenvector basis is well conditioned; others fall back to ``dense``.

Limits of the method: a guard that leaves and re-enters its region within one step
(an excursion shorter than ``dt``) is not seen; the step check
(``|lambda|max * dt <= DT_BOUND``) keeps ``dt`` well below the fastest dynamics. A switch
that falls within rounding of a sample may be booked on either side of it
(:attr:`SimResult.modes`, and for ``tau = 0`` the ``elevator_rate`` there).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np
import scipy.linalg

from dzvload.errors import InputError, SimulationError
from dzvload.sim.loop import ACTUATOR_SIGNALS, ClosedLoop

#: Actuator mode codes stored in :attr:`SimResult.modes`.
MODE_NAMES = ("linear", "saturated_high", "saturated_low", "rate_up", "rate_down")
LIN, SAT_HI, SAT_LO, RATE_UP, RATE_DN = range(5)
_NG = 4  # guards per mode (padded with never-violated rows)

#: Largest allowed ``|lambda|max * dt`` (fastest eigenvalue over all actuator modes).
#: The stepping itself is exact for any ``dt`` (measured: errors at the oracle's accuracy
#: up to ``|lambda|max * dt`` = 5). The bound guards what the method cannot see: guards
#: are checked at step ends, so an excursion into another mode shorter than a step can
#: pass unnoticed, and a sampled signal must resolve the fastest mode (at 0.5: >= 12.6
#: samples per period, sampled peaks within (0.5)^2/8 = 3 %).
DT_BOUND = 0.5
#: Guard tolerance [rad]: a guard value above ``-GUARD_TOL`` counts as satisfied.
GUARD_TOL = 1e-10
#: Relative non-uniformity of the time grid that is accepted.
GRID_RTOL = 1e-6
#: Realisations accepted by :func:`simulate` (``method``).
METHODS = ("auto", "modal", "dense")
#: ``method="auto"`` takes the modal realisation from this many case-steps (cases x
#: samples) on. A fresh process pays about 0.6 s to import numba and load the compiled
#: kernel (measured: import 0.19-0.25 s, first call 0.36-0.50 s); from there on the modal
#: kernel takes 0.1-0.3 us per case-step and the dense numpy realisation 2.5-3.5 us (its
#: batched products are small matrix-vector products, one per case), so below this size
#: numpy alone finishes first and above it the kernel does (benchmarks/RESULTS.md).
AUTO_MODAL_CASE_STEPS = 200_000
_MAX_SWITCHES = 12   # mode switches handled within one step of one case
_CHUNK = 256         # steps between conversions of stored states to signals (dense)


@dataclass(frozen=True)
class SimResult:
    """Signals of a batch simulation.

    Attributes
    ----------
    time : ndarray, shape (N,)
        Sample times [s] (the ``t`` given).
    signals : dict of str to ndarray, shape (B, N)
        Recorded plant outputs (their units) and the actuator signals ``elevator``
        (delta [rad]), ``elevator_rate`` (d(delta)/dt [rad/s], right derivative at
        each sample; at the last sample the left one) and ``elevator_cmd`` (c [rad]).
    labels : tuple of str
        Name of each loop (``loops[i]`` where a loop has no label).
    modes : ndarray of int8, shape (B, N)
        Actuator mode at each sample, valid from it onwards (codes: :data:`MODE_NAMES`).
    method : str
        Realisation used: ``"modal"``, ``"dense"`` or ``"modal+dense"`` (some loops each).
    """

    time: np.ndarray
    signals: Mapping[str, np.ndarray]
    labels: tuple[str, ...]
    modes: np.ndarray
    method: str = ""


# ------------------------------------------------------------------------- equations
def _form(c: float = 0.0, d: float = 0.0, cd: float = 0.0, one: float = 0.0) -> np.ndarray:
    """Coefficients over the basis ``[command, delta, d(command)/dt, 1]`` of one mode."""
    return np.array([c, d, cd, one], dtype=float)


@dataclass
class _Equations:
    """The continuous-time equations of one loop in every actuator mode (no ``dt``).

    Guards and the elevator rate are linear forms over four basis functionals of ``w``:
    ``cmd[m]`` (the command ``c`` with ``delta`` taken from the state, or substituted
    where it is algebraic), ``delta``, ``cdot`` (for ``tau = 0``: ``dc/dt`` in the linear
    mode) and the constant 1.
    """

    nz: int
    p: int                 # degree of the reference between breakpoints (w holds r .. r^(p))
    ideal: bool
    omega: np.ndarray      # (5, nw, nw) continuous dynamics of w; NaN where unreachable
    alg: list              # per mode: None or the (nw,) row with delta = row @ w
    reach: np.ndarray      # (5,) bool
    nxt: np.ndarray        # (5, NG) next mode on leaving guard i (-1: never)
    gco_unit: np.ndarray   # (5, NG, 4) guard forms; rows in dt_rows are multiplied by dt
    dt_rows: np.ndarray    # (5, NG) bool
    rco: np.ndarray        # (5, 4) form of d(delta)/dt
    cmd: np.ndarray        # (5, nw)
    cdot: np.ndarray       # (nw,)
    c_dyn: np.ndarray      # (nw,) the command c with delta taken from the state

    @property
    def nw(self) -> int:
        return self.nz + self.p + 2

    @property
    def j1(self) -> int:
        """Index of the constant 1 in ``w``."""
        return self.nz + self.p + 1

    def gco(self, dt: float) -> np.ndarray:
        """``(5, NG, 4)`` guard forms for the step ``dt`` [s] (``tau = 0`` rate guards in rad)."""
        return np.where(self.dt_rows[:, :, None], self.gco_unit * dt, self.gco_unit)

    def basis(self, m: int) -> np.ndarray:
        """``(4, nw)`` rows of the basis functionals of mode ``m``."""
        e = np.eye(self.nw)
        return np.vstack([self.cmd[m], e[self.nz - 1], self.cdot, e[self.j1]])


def _equations(loop: ClosedLoop, p: int = 1) -> _Equations:
    """The loop's equations in every actuator mode for a reference of degree *p* (memoised on the loop)."""
    eq = loop._cache.get(("equations", p))
    if eq is None:
        eq = _build_equations(loop, p)
        loop._cache[("equations", p)] = eq
    return eq


def _build_equations(loop: ClosedLoop, p: int = 1) -> _Equations:
    P = loop.parts
    act = loop.actuator
    n, nc = P.A.shape[0], P.Ac.shape[0]
    nz = n + nc + 1
    nw = nz + p + 2
    jd, jr, j1 = nz - 1, nz, nz + p + 1
    e = np.eye(nw)
    rho, pmax, pmin, tau = act.rate_limit, act.pos_max, act.pos_min, act.tau
    ideal = act.ideal
    reach = np.array([True, np.isfinite(pmax), np.isfinite(pmin), np.isfinite(rho), np.isfinite(rho)])
    c_dyn = np.zeros(nw)  # c with delta taken from the state
    c_dyn[:n], c_dyn[n:jd], c_dyn[jd], c_dyn[jr] = P.kx, P.kxc, P.kdelta, P.dcr

    alg: list = [None] * 5
    if ideal:
        row, gain = loop.ideal_delta()
        alg[LIN] = np.zeros(nw)
        alg[LIN][: n + nc], alg[LIN][jr] = row, gain
        if reach[SAT_HI]:
            alg[SAT_HI] = pmax * e[j1]
        if reach[SAT_LO]:
            alg[SAT_LO] = pmin * e[j1]

    omega = np.full((5, nw, nw), np.nan)
    for m in range(5):
        if not reach[m]:
            continue
        into = e[jd] if alg[m] is None else alg[m]  # how delta enters the other equations
        O = np.zeros((nw, nw))
        O[:n, :n] = P.A
        O[:n] += np.outer(P.b, into)
        O[n:jd, :n] = P.Bcy @ P.Cm
        O[n:jd, n:jd] = P.Ac
        O[n:jd, jr] = P.bcr
        O[n:jd] += np.outer(P.Bcy @ P.dm, into)
        for j in range(p):  # r^(j)' = r^(j+1): the reference is a polynomial of degree p
            O[jr + j, jr + j + 1] = 1.0
        if alg[m] is not None:
            O[jd] = alg[m] @ O
        elif m == LIN:
            O[jd] = (c_dyn - e[jd]) / tau
        elif m in (SAT_HI, SAT_LO):
            O[jd] = ((pmax if m == SAT_HI else pmin) * e[j1] - e[jd]) / tau
        else:
            O[jd] = (rho if m == RATE_UP else -rho) * e[j1]
        omega[m] = O

    cmd = np.zeros((5, nw))
    for m in range(5):
        if alg[m] is None:
            cmd[m] = c_dyn
        else:
            cmd[m] = c_dyn.copy()
            cmd[m, jd] = 0.0
            cmd[m] += P.kdelta * alg[m]
    cdot = omega[LIN, jd].copy() if ideal else np.zeros(nw)

    # Guards: (form >= 0 inside the mode, next mode, the limit the form is built on).
    # Forms are built with infinite limits replaced by 0 and dropped below.
    fin = lambda v: v if np.isfinite(v) else 0.0  # noqa: E731
    rho_, pmax_, pmin_ = fin(rho), fin(pmax), fin(pmin)
    table: dict[int, list] = {m: [] for m in range(5)}
    rco = np.zeros((5, 4))
    if not ideal:
        rt = rho_ * tau
        table[LIN] = [(_form(c=-1, one=pmax_), SAT_HI, pmax), (_form(c=1, one=-pmin_), SAT_LO, pmin),
                      (_form(c=-1, d=1, one=rt), RATE_UP, rho), (_form(c=1, d=-1, one=rt), RATE_DN, rho)]
        table[SAT_HI] = [(_form(c=1, one=-pmax_), LIN, pmax), (_form(d=1, one=rt - pmax_), RATE_UP, rho)]
        table[SAT_LO] = [(_form(c=-1, one=pmin_), LIN, pmin), (_form(d=-1, one=rt + pmin_), RATE_DN, rho)]
        table[RATE_UP] = [(_form(c=1, d=-1, one=-rt), LIN, rho), (_form(d=-1, one=pmax_ - rt), SAT_HI, pmax)]
        table[RATE_DN] = [(_form(c=-1, d=1, one=-rt), LIN, rho), (_form(d=1, one=-pmin_ - rt), SAT_LO, pmin)]
        rco[LIN] = _form(c=1.0 / tau, d=-1.0 / tau)
        rco[SAT_HI] = _form(d=-1.0 / tau, one=pmax_ / tau)
        rco[SAT_LO] = _form(d=-1.0 / tau, one=pmin_ / tau)
    else:
        # the two rate guards of the linear mode are dt * (rho -+ dc/dt): in rad, like the others
        table[LIN] = [(_form(cd=-1, one=rho_), RATE_UP, rho), (_form(cd=1, one=rho_), RATE_DN, rho),
                      (_form(c=-1, one=pmax_), SAT_HI, pmax), (_form(c=1, one=-pmin_), SAT_LO, pmin)]
        table[SAT_HI] = [(_form(c=1, one=-pmax_), LIN, pmax)]
        table[SAT_LO] = [(_form(c=-1, one=pmin_), LIN, pmin)]
        table[RATE_UP] = [(_form(c=1, d=-1), LIN, rho), (_form(d=-1, one=pmax_), SAT_HI, pmax)]
        table[RATE_DN] = [(_form(c=-1, d=1), LIN, rho), (_form(d=1, one=-pmin_), SAT_LO, pmin)]
        rco[LIN] = _form(cd=1.0)
    rco[RATE_UP] = _form(one=rho_)
    rco[RATE_DN] = _form(one=-rho_)

    gco = np.tile(_form(one=1.0), (5, _NG, 1))  # padding: the constant 1, never violated
    dt_rows = np.zeros((5, _NG), dtype=bool)
    nxt = np.full((5, _NG), -1)
    for m in range(5):
        if not reach[m]:
            continue
        i = 0
        for j, (form, target, limit) in enumerate(table[m]):
            # a guard built on an infinite limit never applies
            if np.isfinite(limit) and reach[target]:
                gco[m, i], nxt[m, i] = form, target
                dt_rows[m, i] = ideal and m == LIN and j < 2
                i += 1
    return _Equations(nz=nz, p=p, ideal=ideal, omega=omega, alg=alg, reach=reach, nxt=nxt, gco_unit=gco,
                      dt_rows=dt_rows, rco=rco, cmd=cmd, cdot=cdot, c_dyn=c_dyn)


def _n_dynamic(eq: _Equations) -> int:
    """States of the linear mode's dynamics: ``nz`` (``tau > 0``) or ``nz - 1`` (``tau = 0``)."""
    return eq.nz - 1 if eq.ideal else eq.nz


def _linear_eig(loop: ClosedLoop) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues and eigenvectors of the loop with no limit active (memoised).

    The matrix is the linear mode's dynamics: of ``[x; xc; delta]`` for ``tau > 0``, of
    ``[x; xc]`` for ``tau = 0`` (the same matrix as :meth:`ClosedLoop.linear_matrices`).
    """
    got = loop._cache.get("linear_eig")
    if got is None:
        eq = _equations(loop)
        nd = _n_dynamic(eq)
        F = eq.omega[LIN, :nd, :nd]
        with _blas_single(nd):
            got = np.linalg.eig(F) if nd else (np.zeros(0, complex), np.zeros((0, 0), complex))
        loop._cache["linear_eig"] = got
    return got


def _fastest(loop: ClosedLoop, exact: bool = True) -> float:
    """``|lambda|max`` [1/s] over the dynamics of every reachable actuator mode (memoised).

    The linear mode: the unlimited loop. The others: the actuator decouples, so their
    spectrum is that of the plant, of the controller and of the actuator row alone
    (``-1/tau`` saturated, 0 on the rate limit). With ``exact=False`` an upper bound
    that needs no further eigen-decomposition may be returned instead
    (:func:`dzvload.sim.modal.rank_one_radius_bound`: each other mode is the linear one
    plus a rank-one feedback term).
    """
    key = "fastest" if exact else "fastest_bound"
    got = loop._cache.get(key)
    if got is None and not exact:
        got = loop._cache.get("fastest")
    if got is None:
        eq = _equations(loop)
        lam = _linear_eig(loop)[0]
        got = float(np.abs(lam).max()) if lam.size else 0.0
        if eq.reach[1:].any():
            bound = None
            if not exact:
                from dzvload.sim import modal

                bound = modal.rank_one_radius_bound(loop)
            if bound is not None:
                got = max(got, bound)
            else:
                P = loop.parts
                with _blas_single(P.A.shape[0]):
                    for M in (P.A, P.Ac):
                        if M.size:
                            got = max(got, float(np.abs(np.linalg.eigvals(M)).max()))
            if not eq.ideal and eq.reach[SAT_HI:SAT_LO + 1].any():
                got = max(got, 1.0 / loop.actuator.tau)
        loop._cache[key] = got
    return got


#: Matrices from this order on are handled with single-threaded BLAS (:class:`_blas_single`).
#: 0: all (measured: even an 18 x 18 ``expm`` was 25x slower on two threads of the busy machine).
BLAS_SINGLE_FROM = 0
_THREADPOOLS: list = []  # the threadpoolctl controller, created on first use


class _blas_single:
    """Context: BLAS/LAPACK single-threaded (threadpoolctl) around the engine's set-up.

    The set-up does eigen-decompositions, inverses and exponentials of matrices of a few
    hundred rows at most, where BLAS threads gain little on an idle machine and lose up
    to 100x on a busy one (measured: ``eigvals`` of a 210 x 210 matrix 25 ms on one
    thread, 0.2-3 s on two threads of a shared 2-core machine). Single-threaded, the
    results also do not depend on the machine's core count. Matrices below order
    :data:`BLAS_SINGLE_FROM` are left alone.

    Parameters
    ----------
    n : int
        Order of the matrices handled inside.
    """

    def __init__(self, n: int):
        self.n = n
        self._limits = None

    def __enter__(self):
        if self.n >= BLAS_SINGLE_FROM:
            if not _THREADPOOLS:
                try:
                    from threadpoolctl import ThreadpoolController
                except ImportError:  # pragma: no cover - threadpoolctl is a dependency
                    _THREADPOOLS.append(None)
                else:
                    _THREADPOOLS.append(ThreadpoolController())
            if _THREADPOOLS[0] is not None:
                self._limits = _THREADPOOLS[0].limit(limits=1, user_api="blas")
        return self

    def __exit__(self, *exc):
        if self._limits is not None:
            self._limits.restore_original_limits()
            self._limits = None
        return False


# --------------------------------------------------------------- dense realisation
class _EquationView:
    """What the event handling (:func:`_redo_step`, :func:`_settle`) reads of a loop's
    :class:`_Equations` ``eq``; shared by :class:`_Modes` and ``dzvload.sim.modal.ModalModes``."""

    eq: _Equations

    @property
    def nz(self) -> int:
        return self.eq.nz

    @property
    def ideal(self) -> bool:
        return self.eq.ideal

    @property
    def reach(self) -> np.ndarray:
        return self.eq.reach

    @property
    def nxt(self) -> np.ndarray:
        return self.eq.nxt

    @property
    def nw(self) -> int:
        return self.eq.nw


@dataclass
class _Modes(_EquationView):
    """Dense per-loop mode data for a time step ``dt`` (see the module docstring)."""

    eq: _Equations
    dt: float
    guards: np.ndarray     # (5, NG, nw) guard rows over w
    full: np.ndarray       # (5, nw, nw) expm(omega * dt) with the algebraic rows applied

    def step(self, m: int, h: float) -> np.ndarray:
        """``(nw, nw)`` exact map of ``w`` over a sub-step ``h`` [s] in mode ``m``."""
        E = scipy.linalg.expm(self.eq.omega[m] * h)
        if self.eq.alg[m] is not None:
            E[self.nz - 1] = self.eq.alg[m] @ E
        return E

    def advance(self, m: int, h: float, w: np.ndarray, full: bool = False) -> np.ndarray:
        """``w`` after a sub-step ``h`` [s] in mode ``m`` (``full``: ``h`` is the whole step)."""
        return (self.full[m] if full else self.step(m, h)) @ w

    def gvals(self, m: int, w: np.ndarray) -> np.ndarray:
        """Guard values [rad] of mode ``m`` at ``w``."""
        return self.guards[m] @ w

    def grates(self, m: int, w: np.ndarray) -> np.ndarray:
        """Time derivatives of the guards of mode ``m`` at ``w`` [rad/s]."""
        return self.guards[m] @ (self.eq.omega[m] @ w)

    def c_value(self, w: np.ndarray) -> float:
        """The command ``c`` with ``delta`` taken from the state [rad]."""
        return float(self.eq.c_dyn @ w)

    def algebraic(self, m: int, w: np.ndarray) -> float | None:
        """``delta`` where it is algebraic in mode ``m`` (``tau = 0``), else None."""
        return None if self.eq.alg[m] is None else float(self.eq.alg[m] @ w)

    def operators(self) -> np.ndarray:
        """``(5, nz + 2 NG, nw)``: full step, guards at the step end, guards at the start."""
        ops = np.full((5, self.nz + 2 * _NG, self.full.shape[1]), np.nan)
        for m in range(5):
            if self.reach[m]:
                E = self.full[m]
                ops[m] = np.vstack([E[: self.nz], self.guards[m] @ E, self.guards[m]])
        return ops


def _build_modes(loop: ClosedLoop, dt: float, p: int = 1) -> _Modes:
    """The dense realisation of a loop for the step ``dt`` [s] and reference degree *p* (memoised for the last ``dt``)."""
    got = loop._cache.get(("dense", p))
    if got is not None and got.dt == dt:
        return got
    eq = _equations(loop, p)
    gco = eq.gco(dt)
    guards = np.stack([gco[m] @ eq.basis(m) for m in range(5)])
    full = np.full((5, eq.nw, eq.nw), np.nan)
    md = _Modes(eq=eq, dt=dt, guards=guards, full=full)
    with _blas_single(eq.nw):
        for m in range(5):
            if eq.reach[m]:
                full[m] = md.step(m, dt)
    loop._cache[("dense", p)] = md
    return md


# ------------------------------------------------------------------- event handling
def _settle(md, m: int, w: np.ndarray) -> int:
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


def _hermite_root(g0: float, d0: float, g1: float, d1: float) -> float:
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


def _initial_mode(md, w: np.ndarray, pos: tuple[float, float]) -> int:
    """Mode at the first sample; for ``tau = 0`` delta may have to ramp to clip(c)."""
    if md.ideal and md.reach[RATE_UP]:
        jd = md.nz - 1
        gap = float(np.clip(md.c_value(w), *pos) - w[jd])
        if gap > GUARD_TOL:
            return _settle(md, RATE_UP, w)
        if gap < -GUARD_TOL:
            return _settle(md, RATE_DN, w)
    return _settle(md, LIN, w)


def _redo_step(md, m: int, w0: np.ndarray, dt: float, breaks=()) -> tuple[np.ndarray, int, int]:
    """One step of one case with mode switches located inside it.

    ``md`` is a realisation (:class:`_Modes` or :class:`dzvload.sim.modal.ModalModes`)
    and ``w0`` the extended state at the step start in its coordinates. *breaks* are the
    reference's breakpoints inside the step, ``(u, derivs)`` with ``u`` in (0, 1) the
    fraction of the step (increasing) and ``derivs`` the reference coordinates
    ``r .. r^(p)`` of the new piece there. Returns the extended state at the step end,
    the mode valid from the step start and the end mode.
    """
    m = _settle(md, m, w0)
    m_start = m
    w, ua = w0, 0.0
    jr = md.nz
    for ub, derivs in list(breaks) + [(1.0, None)]:
        w, m = _advance_interval(md, m, w, ua, ub, dt)
        if derivs is not None:  # a corner of the reference: its derivatives jump
            w = w.copy()
            w[jr:jr + len(derivs)] = derivs
            m = _settle(md, m, w)
        ua = ub
    return w, m_start, m


def _advance_interval(md, m: int, w: np.ndarray, ua: float, ub: float, dt: float) -> tuple[np.ndarray, int]:
    """``w`` from the fraction *ua* to *ub* of a step, mode switches located inside; returns (w, mode)."""
    u0 = ua
    for _ in range(_MAX_SWITCHES):
        H = (ub - u0) * dt
        w_end = md.advance(m, H, w, full=u0 == 0.0 and ub == 1.0)
        g1 = md.gvals(m, w_end)
        viol = np.flatnonzero(g1 < -GUARD_TOL)
        if viol.size == 0:
            return w_end, m
        g0 = md.gvals(m, w)
        d0 = md.grates(m, w) * H
        d1 = md.grates(m, w_end) * H
        roots = [_hermite_root(g0[i], d0[i], g1[i], d1[i]) for i in viol]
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
        m = _settle(md, int(md.nxt[m, i]), w)
        if u0 >= ub:
            return w, m
    # pathological chattering: accept the current mode to the end of the interval
    return md.advance(m, (ub - u0) * dt, w), m


# ------------------------------------------------------------------------ hot loop
def _march(ops, modes, loop_of, mds, z0, R, events, dt, flush):
    """Advance all cases of a dense group over the whole grid.

    ``ops[l]`` are the per-loop operators ``(5, nz + 2 NG, nw)``; ``modes`` (B,) the
    current modes (updated in place); ``R`` (N, B, p + 1) the reference coordinates
    ``r .. r^(p)`` at each sample (right limits); ``events[k]`` the cases with reference
    breakpoints inside step ``k``: ``{b: [(u, derivs), ...]}``. Every ``_CHUNK`` samples
    ``flush(k0, k1, W, M)`` receives the extended states ``W`` (B, k1 - k0, nw) (only the
    ``z`` columns filled) and the modes ``M`` (B, k1 - k0) valid from each sample.
    """
    N, B, nr = R.shape
    nz = z0.shape[1]
    nw = nz + nr + 1
    w = np.empty((B, nw, 1))
    w[:, :nz, 0] = z0
    w[:, nw - 1] = 1.0
    cur = np.stack([ops[loop_of[b]][modes[b]] for b in range(B)])
    out = np.empty((B, cur.shape[1], 1))
    W = np.empty((B, _CHUNK, nw))
    M = np.empty((B, _CHUNK), dtype=np.int8)
    k0 = 0
    for k in range(N):
        j = k - k0
        W[:, j, :nz] = w[:, :nz, 0]
        M[:, j] = modes
        if k == N - 1:
            break
        w[:, nz:nz + nr, 0] = R[k]
        np.matmul(cur, w, out=out)
        brk = events.get(k, {})
        redo = set(brk)
        if out[:, nz:].min() < -GUARD_TOL:
            redo.update(int(b) for b in np.flatnonzero(out[:, nz:, 0].min(axis=1) < -GUARD_TOL))
        for b in sorted(redo):
            md = mds[loop_of[b]]
            w_end, M[b, j], modes[b] = _redo_step(md, int(modes[b]), w[b, :, 0].copy(), dt, brk.get(b, ()))
            out[b, :nz, 0] = w_end[:nz]
            cur[b] = ops[loop_of[b]][modes[b]]
        w[:, :nz] = out[:, :nz]
        if j == _CHUNK - 1:
            flush(k0, k + 1, W, M)
            k0 = k + 1
    flush(k0, N, W[:, : N - k0], M[:, : N - k0])


# ---------------------------------------------------------------------- public API
def _check_grid(t) -> tuple[np.ndarray, float]:
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise SimulationError("t", getattr(t, "shape", None), "a 1-D time grid with at least 2 samples")
    if not np.all(np.isfinite(t)):
        raise SimulationError("t", "non-finite values", "finite times")
    dt = (t[-1] - t[0]) / (t.size - 1)
    if not dt > 0.0:
        raise SimulationError("t", float(dt), "an increasing time grid")
    dev = float(np.max(np.abs(t - (t[0] + dt * np.arange(t.size)))))
    if dev > GRID_RTOL * dt:
        raise SimulationError(
            "t", f"max deviation {dev:.3g} s from a uniform grid", f"a uniform grid (within {GRID_RTOL:g} * dt)"
        )
    return t, float(dt)


def _loop_name(loop: ClosedLoop, i: int) -> str:
    return loop.label or f"loops[{i}]"


def check_loop(loop: ClosedLoop, dt: float, name: str) -> None:
    """Check that the unlimited loop is stable and that ``dt`` resolves every mode.

    Parameters
    ----------
    loop : ClosedLoop
    dt : float
        Time step [s].
    name : str
        Name of the loop for ``where``.

    Raises
    ------
    SimulationError
        ``where=name`` with ``value`` = the largest real part [1/s] if the loop with no
        limit active is unstable (eigenvalues with real part up to 1e-9 max(1, |lambda|)
        count as neutral, e.g. a pitch-attitude integrator); ``where="dt"`` if
        ``|lambda|max * dt > DT_BOUND`` for the fastest eigenvalue of any actuator mode.
    """
    with _blas_single(loop.n_states):
        check_stable(loop, name)
        _check_dt(loop, dt, name)


def check_stable(loop: ClosedLoop, name: str) -> None:
    """Raise :class:`SimulationError` (``where=name``, value = largest real part [1/s]) if the unlimited loop is unstable."""
    lam = _linear_eig(loop)[0]
    if lam.size:
        worst = float(lam.real.max())
        if worst > 1e-9 * max(1.0, float(np.abs(lam).max())):
            raise SimulationError(
                name, worst,
                "a stable closed loop with no actuator limit active (every eigenvalue with negative real part) [1/s]",
            )


def _check_dt(loop: ClosedLoop, dt: float, name: str) -> None:
    if _fastest(loop, exact=False) * dt <= DT_BOUND:
        return
    fast = _fastest(loop)
    if fast * dt > DT_BOUND:
        raise SimulationError(
            "dt", dt,
            f"a time step <= {DT_BOUND / fast:.3g} s for {name}: |lambda|max * dt <= {DT_BOUND} "
            f"with |lambda|max = {fast:.4g} 1/s",
        )


def _numba_available() -> bool:
    try:
        import numba  # noqa: F401
    except ImportError:  # pragma: no cover - numba is a dependency
        return False
    return True


def _choose_modal(method: str, loops: Sequence[ClosedLoop], N: int) -> bool:
    """The realisation by the inputs alone (same input, same output): :data:`AUTO_MODAL_CASE_STEPS`."""
    if method == "dense":
        return False
    if method == "modal":
        if not _numba_available():  # pragma: no cover - numba is a dependency
            raise InputError("method", method, "'dense' or 'auto' (the modal path needs numba)")
        return True
    return len(loops) * N >= AUTO_MODAL_CASE_STEPS and _numba_available()


def simulate(
    loops: Sequence[ClosedLoop],
    t: np.ndarray,
    ref,
    record: Sequence[str] | None = None,
    *,
    method: str = "auto",
) -> SimResult:
    """Simulate a batch of closed loops, each driven by its own reference signal.

    The reference is the output of the feed-forward element, given exactly: either as
    samples on ``t`` (taken as straight lines between samples) or as a
    :class:`dzvload.piecewise.PiecewisePolynomial` whose breakpoints may fall anywhere
    between samples (a shaper's output, :meth:`dzvload.shapers.Shaper.exact`). Every
    loop starts from trim (zero incremental state; the equilibrium when the reference
    starts at 0). Linear parts are discretised exactly, the reference's breakpoints and
    the actuator mode switches are located inside the steps (module docstring), so the
    result does not depend on where the grid falls.

    Parameters
    ----------
    loops : sequence of ClosedLoop, length B
        Loops may differ (mass cases, controllers, actuators); loops with different
        state sizes or reference degrees are simulated in separate groups.
    t : ndarray, shape (N,)
        Uniform time grid [s].
    ref : ndarray, shape (B, N), or sequence of B references
        Reference of each loop: elevator command [rad] for a SAS, pitch-rate command
        [rad/s] for a CAS; each an array of N samples or a ``PiecewisePolynomial`` that
        starts at ``t[0]``.
    record : sequence of str, optional
        Signals to keep: plant outputs and/or ``elevator``, ``elevator_rate``,
        ``elevator_cmd``. Default: every plant output common to all loops (in the first
        loop's order) and the three actuator signals. Memory is ``B x N`` floats per
        recorded signal (plus one byte for the mode). A recorded signal does not depend
        on which other signals are recorded.
    method : {"auto", "modal", "dense"}
        Realisation of the exact step (module docstring; both agree to rounding, far
        inside the accuracy contract). ``"modal"`` falls back to ``"dense"`` for a loop
        whose eigenvector basis is ill-conditioned. ``"auto"``: ``"modal"`` from
        :data:`AUTO_MODAL_CASE_STEPS` cases x samples on, else ``"dense"`` (a choice by
        the inputs alone: same input, same output).

    Returns
    -------
    SimResult

    Raises
    ------
    InputError
        Wrong shapes or non-finite references, unknown ``record`` names or ``method``.
    SimulationError
        Non-uniform grid, an unstable loop, or ``dt`` too coarse (:func:`check_loop`).
    """
    if method not in METHODS:
        raise InputError("method", method, "one of " + ", ".join(METHODS))
    loops = list(loops)
    if not loops or not all(isinstance(lp, ClosedLoop) for lp in loops):
        raise InputError("loops", None, "a non-empty sequence of ClosedLoop")
    t, dt = _check_grid(t)
    B, N = len(loops), t.size
    refs = _references(ref, t, B)
    names = [_loop_name(lp, i) for i, lp in enumerate(loops)]
    if record is None:
        common = [o for o in loops[0].outputs if all(o in lp.outputs for lp in loops[1:])]
        record = common + list(ACTUATOR_SIGNALS)
    record = list(dict.fromkeys(str(x) for x in record))
    for name in record:
        if name in ACTUATOR_SIGNALS:
            continue
        for lp, nm in zip(loops, names):
            if name not in lp.outputs:
                have = ", ".join(lp.outputs + ACTUATOR_SIGNALS)
                raise InputError("record", name, f"a signal of every loop ({nm} has {have})")

    degree = [_degree(r) for r in refs]
    use_modal = _choose_modal(method, loops, N)
    modal_of: dict[tuple[int, int], object] = {}
    dense_of: dict[tuple[int, int], _Modes] = {}
    with _blas_single(max(lp.n_states for lp in loops)):
        seen: set[int] = set()
        for i, lp in enumerate(loops):
            if id(lp) not in seen:
                seen.add(id(lp))
                check_stable(lp, names[i])
                _check_dt(lp, dt, names[i])
        if use_modal:
            from dzvload.sim import modal

            for lp, p in zip(loops, degree):
                if (id(lp), p) not in modal_of:
                    modal_of[(id(lp), p)] = modal.realise(lp, dt, p)
        for lp, p in zip(loops, degree):
            if modal_of.get((id(lp), p)) is None and (id(lp), p) not in dense_of:
                dense_of[(id(lp), p)] = _build_modes(lp, dt, p)

    store = np.empty((len(record), B, N))
    signals = {name: store[j] for j, name in enumerate(record)}
    modes_out = np.empty((B, N), dtype=np.int8)
    groups: dict[tuple[int, int, bool], list[int]] = {}
    for i, (lp, p) in enumerate(zip(loops, degree)):
        groups.setdefault((lp.n_states, p, modal_of.get((id(lp), p)) is not None), []).append(i)
    used = set()
    for (nz, p, is_modal), idx in groups.items():
        group = [loops[i] for i in idx]
        R, events = _reference_table([refs[i] for i in idx], t, dt, p)
        if is_modal:
            from dzvload.sim import modal

            modal.simulate_group(group, [modal_of[(id(lp), p)] for lp in group], np.array(idx), dt, R, events,
                                 record, store, modes_out)
            used.add("modal")
        else:
            with _blas_single(nz):  # the batched step products and the output products
                _simulate_group(group, np.array(idx), [dense_of[(id(lp), p)] for lp in group], dt, R, events,
                                record, signals, modes_out)
            used.add("dense")
    return SimResult(time=t.copy(), signals=signals, labels=tuple(names), modes=modes_out,
                     method="+".join(sorted(used, reverse=True)))


# ------------------------------------------------------------------- references
#: A reference breakpoint within this fraction of a step of a sample is taken as at the sample.
BREAK_SNAP = 1e-9


def _references(ref, t: np.ndarray, B: int) -> list:
    """The references as a list of B items: (N,) sample arrays or PiecewisePolynomial."""
    from dzvload.piecewise import PiecewisePolynomial

    N = t.size
    if isinstance(ref, (list, tuple)):
        items = list(ref)
        if len(items) != B:
            raise InputError("ref", len(items), f"{B} references (one per loop)")
    else:
        arr = np.asarray(ref, dtype=float)
        if arr.shape != (B, N):
            raise InputError("ref", arr.shape, f"an array of shape ({B}, {N}) (loops x samples)")
        items = list(arr)
    out = []
    for i, r in enumerate(items):
        if isinstance(r, PiecewisePolynomial):
            if r.breaks[0] > t[0] + BREAK_SNAP * (t[1] - t[0]):
                raise InputError(f"ref[{i}]", float(r.breaks[0]), f"a reference that starts at t[0] = {t[0]:g} s")
            out.append(r)
            continue
        a = np.asarray(r, dtype=float)
        if a.shape != (N,):
            raise InputError(f"ref[{i}]", a.shape, f"{N} samples or a PiecewisePolynomial")
        if not np.all(np.isfinite(a)):
            raise InputError("ref", "non-finite values", "finite reference signals")
        out.append(a)
    return out


def _degree(r) -> int:
    """Degree of a reference between breakpoints (samples: 1, straight lines)."""
    return 1 if isinstance(r, np.ndarray) else max(1, r.degree)


def _reference_table(refs: list, t: np.ndarray, dt: float, p: int):
    """The references of a group on the step grid.

    Returns ``R`` (B, N, p + 1), the reference coordinates ``r .. r^(p)`` at each sample
    (right limits), and the breakpoints strictly inside steps as
    ``events[k] = {b: [(u, derivs), ...]}`` (``u`` the fraction of step ``k``, increasing).
    """
    from dzvload.piecewise import taylor_shift

    B, N = len(refs), t.size
    R = np.zeros((B, N, p + 1))
    events: dict[int, dict[int, list]] = {}
    steps = np.arange(N, dtype=float)
    for b, r in enumerate(refs):
        if isinstance(r, np.ndarray):  # straight lines between samples
            R[b, :, 0] = r
            R[b, :-1, 1] = np.diff(r) / dt
            R[b, -1, 1] = R[b, -2, 1]
            continue
        d = np.zeros((r.breaks.size, p + 1))
        d[:, : r.degree + 1] = r.derivs
        beta = (r.breaks - t[0]) / dt
        near = np.rint(beta)
        on_grid = np.abs(beta - near) <= BREAK_SNAP
        beta_s = np.where(on_grid, near, beta)
        piece = np.clip(np.searchsorted(beta_s, steps, side="right") - 1, 0, None)
        R[b] = taylor_shift(d[piece], (steps - beta_s[piece]) * dt)
        for i in np.flatnonzero(~on_grid & (beta > 0) & (beta < N - 1)):
            k = int(np.floor(beta[i]))
            events.setdefault(k, {}).setdefault(b, []).append((float(beta[i] - k), d[i]))
    return R, events


def _signal_rows(loop: ClosedLoop, record: Sequence[str], p: int = 1) -> np.ndarray:
    """``(nw, len(record) - rate)`` rows of the recorded signals over ``w`` (mode independent)."""
    P = loop.parts
    n, nz = P.A.shape[0], loop.n_states
    nw = nz + p + 2
    rows = []
    for name in record:
        row = np.zeros(nw)
        if name == "elevator":
            row[nz - 1] = 1.0
        elif name == "elevator_cmd":
            row[:n], row[n:nz - 1], row[nz - 1], row[nz] = P.kx, P.kxc, P.kdelta, P.dcr
        elif name == "elevator_rate":
            continue
        else:
            o = loop.outputs.index(name)
            row[:n], row[nz - 1] = P.C[o], P.d[o]
        rows.append(row)
    return np.array(rows).reshape(len(rows), nw).T


def _initial_state(md, lp: ClosedLoop, e0: np.ndarray) -> tuple[np.ndarray, int]:
    """Extended state at the first sample (trim; algebraic delta for ``tau = 0``) and its mode.

    *e0* are the reference coordinates ``r .. r^(p)`` at the first sample.
    """
    nz = md.nz
    w0 = np.zeros(md.nw)
    w0[nz:nz + len(e0)] = e0
    w0[-1] = 1.0
    mode = _initial_mode(md, w0, (lp.actuator.pos_min, lp.actuator.pos_max))
    delta = md.algebraic(mode, w0)
    if delta is not None:  # tau = 0: delta is algebraic at the first sample
        w0[nz - 1] = delta
    return w0, mode


def _simulate_group(loops, where_idx, mds_of, dt, R, events, record, signals, modes_out) -> None:
    """Simulate loops of one state size and reference degree (dense); write into ``signals[name][where_idx]``.

    ``mds_of[b]`` is the dense realisation of ``loops[b]``; ``R``, ``events`` the group's
    references (:func:`_reference_table`).
    """
    B, N, nr = R.shape
    p = nr - 1
    uniq: dict[int, int] = {}
    loop_of = np.empty(B, dtype=int)
    mds, ops = [], []
    for b, lp in enumerate(loops):
        if id(lp) not in uniq:
            uniq[id(lp)] = len(mds)
            md = mds_of[b]
            mds.append(md)
            ops.append(md.operators())
        loop_of[b] = uniq[id(lp)]
    nz = mds[0].nz
    z0 = np.zeros((B, nz))
    modes = np.empty(B, dtype=np.int64)
    for b in range(B):
        w0, modes[b] = _initial_state(mds[loop_of[b]], loops[b], R[b, 0])
        z0[b] = w0[:nz]

    plain = [name for name in record if name != "elevator_rate"]
    want_rate = "elevator_rate" in record
    # signal rows over w (B, nw, n_plain [+ 5 rate rows, one per mode])
    rows = [_signal_rows(loops[b], record, p) for b in range(B)]
    if want_rate:
        rate = [np.nan_to_num(mds[loop_of[b]].eq.omega[:, nz - 1, :]).T for b in range(B)]
        rows = [np.hstack([rows[b], rate[b]]) for b in range(B)]
    rows = np.stack(rows)
    npl = len(plain)
    contiguous = bool(np.all(np.diff(where_idx) == 1))
    rows_of = slice(int(where_idx[0]), int(where_idx[-1]) + 1) if contiguous else where_idx
    lo = np.array([lp.actuator.pos_min for lp in loops])[:, None]
    hi = np.array([lp.actuator.pos_max for lp in loops])[:, None]

    def flush(k0: int, k1: int, W: np.ndarray, M: np.ndarray) -> None:
        W[:, :, nz:nz + nr] = R[:, k0:k1]
        W[:, :, nz + nr] = 1.0
        modes_out[rows_of, k0:k1] = M
        # one product per signal: a signal's rounding does not depend on which others are recorded
        for j, name in enumerate(plain):
            y = np.matmul(W, rows[:, :, j:j + 1])[:, :, 0]
            if name == "elevator":  # rounding never takes the deflection past its limits
                y = np.clip(y, lo, hi)
            signals[name][rows_of, k0:k1] = y
        if want_rate:
            Y = np.matmul(W, rows[:, :, npl:])
            sel = np.take_along_axis(Y, M[:, :, None].astype(np.intp), axis=2)
            signals["elevator_rate"][rows_of, k0:k1] = sel[:, :, 0]

    _march(ops, modes, loop_of, mds, z0, np.ascontiguousarray(R.transpose(1, 0, 2)), events, dt, flush)
