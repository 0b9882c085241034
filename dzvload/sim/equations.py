"""The equations of one closed loop in each actuator mode (shared by both realisations).

The state of one loop is ``z = [x; xc; delta]`` (plant, controller, actuator), extended by
the reference's coordinates and a constant: ``w = [z; r; r'; ...; r^(p); 1]`` (the
reference a polynomial of degree ``p`` between its breakpoints). In any instant the
actuator (:mod:`dzvload.sim.actuator`) is in one of five *modes*, and in each mode the loop
is the linear system ``w' = Omega_m w``:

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

Each mode's region is an intersection of half-spaces ``g_i(w) >= 0`` (guards, affine in
``w``, in rad); leaving guard ``i`` enters a fixed next mode. :func:`equations` builds and
memoises them on the loop (``loop.memo``); :class:`EquationView` is what the event handling
(:mod:`dzvload.sim.events`) reads of a realisation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dzvload.blas import single_thread
from dzvload.sim.loop import ClosedLoop

#: Actuator mode codes stored in :attr:`SimResult.modes`.
MODE_NAMES = ("linear", "saturated_high", "saturated_low", "rate_up", "rate_down")


LIN, SAT_HI, SAT_LO, RATE_UP, RATE_DN = range(5)


NG = 4  # guards per mode (padded with never-violated rows)


#: Guard tolerance [rad]: a guard value above ``-GUARD_TOL`` counts as satisfied.
GUARD_TOL = 1e-10


MAX_SWITCHES = 12   # mode switches handled within one step of one case


def form(c: float = 0.0, d: float = 0.0, cd: float = 0.0, one: float = 0.0) -> np.ndarray:
    """Coefficients over the basis ``[command, delta, d(command)/dt, 1]`` of one mode."""
    return np.array([c, d, cd, one], dtype=float)


@dataclass
class ModeEquations:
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


def equations(loop: ClosedLoop, p: int = 1) -> ModeEquations:
    """The loop's equations in every actuator mode for a reference of degree *p* (memoised on the loop)."""
    eq = loop.memo.get(("equations", p))
    if eq is None:
        eq = build_equations(loop, p)
        loop.memo[("equations", p)] = eq
    return eq


def build_equations(loop: ClosedLoop, p: int = 1) -> ModeEquations:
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
        table[LIN] = [(form(c=-1, one=pmax_), SAT_HI, pmax), (form(c=1, one=-pmin_), SAT_LO, pmin),
                      (form(c=-1, d=1, one=rt), RATE_UP, rho), (form(c=1, d=-1, one=rt), RATE_DN, rho)]
        table[SAT_HI] = [(form(c=1, one=-pmax_), LIN, pmax), (form(d=1, one=rt - pmax_), RATE_UP, rho)]
        table[SAT_LO] = [(form(c=-1, one=pmin_), LIN, pmin), (form(d=-1, one=rt + pmin_), RATE_DN, rho)]
        table[RATE_UP] = [(form(c=1, d=-1, one=-rt), LIN, rho), (form(d=-1, one=pmax_ - rt), SAT_HI, pmax)]
        table[RATE_DN] = [(form(c=-1, d=1, one=-rt), LIN, rho), (form(d=1, one=-pmin_ - rt), SAT_LO, pmin)]
        rco[LIN] = form(c=1.0 / tau, d=-1.0 / tau)
        rco[SAT_HI] = form(d=-1.0 / tau, one=pmax_ / tau)
        rco[SAT_LO] = form(d=-1.0 / tau, one=pmin_ / tau)
    else:
        # the two rate guards of the linear mode are dt * (rho -+ dc/dt): in rad, like the others
        table[LIN] = [(form(cd=-1, one=rho_), RATE_UP, rho), (form(cd=1, one=rho_), RATE_DN, rho),
                      (form(c=-1, one=pmax_), SAT_HI, pmax), (form(c=1, one=-pmin_), SAT_LO, pmin)]
        table[SAT_HI] = [(form(c=1, one=-pmax_), LIN, pmax)]
        table[SAT_LO] = [(form(c=-1, one=pmin_), LIN, pmin)]
        table[RATE_UP] = [(form(c=1, d=-1), LIN, rho), (form(d=-1, one=pmax_), SAT_HI, pmax)]
        table[RATE_DN] = [(form(c=-1, d=1), LIN, rho), (form(d=1, one=-pmin_), SAT_LO, pmin)]
        rco[LIN] = form(cd=1.0)
    rco[RATE_UP] = form(one=rho_)
    rco[RATE_DN] = form(one=-rho_)

    gco = np.tile(form(one=1.0), (5, NG, 1))  # padding: the constant 1, never violated
    dt_rows = np.zeros((5, NG), dtype=bool)
    nxt = np.full((5, NG), -1)
    for m in range(5):
        if not reach[m]:
            continue
        i = 0
        for j, (row, target, limit) in enumerate(table[m]):
            # a guard built on an infinite limit never applies
            if np.isfinite(limit) and reach[target]:
                gco[m, i], nxt[m, i] = row, target
                dt_rows[m, i] = ideal and m == LIN and j < 2
                i += 1
    return ModeEquations(nz=nz, p=p, ideal=ideal, omega=omega, alg=alg, reach=reach, nxt=nxt, gco_unit=gco,
                      dt_rows=dt_rows, rco=rco, cmd=cmd, cdot=cdot, c_dyn=c_dyn)


def n_dynamic(eq: ModeEquations) -> int:
    """States of the linear mode's dynamics: ``nz`` (``tau > 0``) or ``nz - 1`` (``tau = 0``)."""
    return eq.nz - 1 if eq.ideal else eq.nz


def linear_eig(loop: ClosedLoop) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues and eigenvectors of the loop with no limit active (memoised).

    The matrix is the linear mode's dynamics: of ``[x; xc; delta]`` for ``tau > 0``, of
    ``[x; xc]`` for ``tau = 0`` (the same matrix as :meth:`ClosedLoop.linear_matrices`).
    """
    got = loop.memo.get("linear_eig")
    if got is None:
        eq = equations(loop)
        nd = n_dynamic(eq)
        F = eq.omega[LIN, :nd, :nd]
        with single_thread(nd):
            got = np.linalg.eig(F) if nd else (np.zeros(0, complex), np.zeros((0, 0), complex))
        loop.memo["linear_eig"] = got
    return got


class EquationView:
    """What the event handling (:func:`redo_step`, :func:`settle`) reads of a loop's
    :class:`ModeEquations` ``eq``; shared by :class:`DenseModes` and ``dzvload.sim.modal.ModalModes``."""

    eq: ModeEquations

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
