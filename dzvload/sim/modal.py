"""Modal realisation of the engine's exact step: O(n) per case and step (the fast path).

The equations are those of :mod:`dzvload.sim.engine` (extended state
``w = [x; xc; delta; r; r'; 1]``, five actuator modes, ``w' = Omega_m w``); only the
coordinates and the way the exact step map ``expm(Omega_m h)`` is applied differ.

Basis (computed once per loop)
------------------------------
``F`` is the linear mode's dynamics (the loop with no limit active): of ``[x; xc; delta]``
for ``tau > 0`` (``nd = nz`` states), of ``[x; xc]`` for ``tau = 0`` (``nd = nz - 1``;
``delta`` stays a separate coordinate). Its real eigenvector basis
``V = [Re v_1 .. Re v_p | Im v_1 .. Im v_p | real eigenvectors]`` gives the coordinates
``zeta = [q; e]`` with ``w = [V q; e]``, ``e`` the remaining entries of ``w`` (``r, r', 1``,
and ``delta`` for ``tau = 0``). In them ``F`` is block diagonal: a complex pair
``sigma +- j omega`` is the real block ``[[sigma, omega], [-omega, sigma]]``, and any
function of it is ``[[Re f, Im f], [-Im f, Re f]]`` with ``f`` taken at ``sigma + j omega``.

Modes
-----
In every mode ``zeta' = (B_m + u_m v_m^T) zeta`` with the *base*
``B_m = [[Lambda, G_m], [0, N_m]]`` (``N_m`` nilpotent: ``r' = s``, ``delta' = +-rate``) and
a rank-one feedback term that is zero in the linear mode:

* ``tau > 0``: every mode has the linear mode's base; the modes differ only in the
  actuator row ``delta' = ...``, so ``u = V^-1 e_delta``, ``v_m`` = the row's change;
* ``tau = 0``: outside the linear mode ``delta`` is a coordinate that drives the plant
  (column of ``G_m``) and the base keeps the linear mode's feedback ``delta = alg @ w``;
  the rank-one term ``u = -V^-1 b_z``, ``v = alg`` removes it again.

The exact step of the base is ``q(h) = exp(Lambda h) q + h phi1(Lambda h) G e
+ h^2 phi2(Lambda h) G N e`` and ``e(h) = (I + N h) e`` (the ``phi_k`` functions:
``phi_k(z) = sum_i z^i / (i + k)!``). The rank-one term adds exactly (Duhamel, Taylor
series of ``v^T expm(Omega t)``)::

    expm(Omega_m h) - expm(B_m h) = sum_k  h^(k+1) phi_(k+1)(Lambda h) u  l_k^T,
    l_0 = v,  l_(k+1)^T = l_k^T Omega_m,

whose terms fall like ``(|lambda| h)^k / k!`` (``|lambda| h <= 0.5`` by the engine's step
check): the sum is a low-rank matrix, compressed by an SVD to its numerical rank for the
full step. Sub-steps (event location) use the series directly, still ``O(n)`` per term.

A loop whose eigenvector basis is ill-conditioned (``kappa_1(V) > KAPPA_MAX``, e.g. a
defective or nearly defective ``F``) or whose series does not converge cleanly has no
modal realisation (:func:`realise` returns None): the engine uses the dense one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from dzvload.blas import single_thread
from dzvload.sim.equations import GUARD_TOL, LIN, EquationView, ModeEquations, equations, linear_eig, n_dynamic
from dzvload.sim.events import initial_state
from dzvload.sim.loop import ClosedLoop

#: Largest accepted 1-norm condition number of the real eigenvector basis.
KAPPA_MAX = 1e8
#: Largest accepted relative residual ``||F V - V Lambda|| / (||F|| ||V||)`` of the basis.
RESIDUAL_MAX = 1e-9
#: Terms of the rank-one correction series at most; a longer series means no modal form.
SERIES_MAX = 60
#: The series stops when two consecutive terms fall below this fraction of the largest.
SERIES_TOL = 1e-17
#: Largest accepted ratio of the largest series term to the sum (cancellation).
SERIES_CANCEL_MAX = 1e6
#: Singular values of the full-step correction kept: above this times max(1, the largest).
RANK_TOL = 1e-15


# ------------------------------------------------------------------ small numerics
def phi_table(z: np.ndarray, jmax: int) -> np.ndarray:
    """``phi_0 .. phi_jmax`` at the points ``z``: ``phi_j(z) = sum_i z^i / (i + j)!``.

    ``phi_0 = exp``, ``phi_1(z) = (e^z - 1)/z``, ``phi_(j) = z phi_(j+1) + 1/j!``. For
    ``|z| <= 1`` (always, in the engine: ``|lambda| dt <= 0.5``) the top one is summed
    (20 terms, error < 1/20!) and the others follow by that recurrence downwards, which
    is stable there; otherwise each is summed on its own.

    Parameters
    ----------
    z : ndarray of complex, shape (k,)
        Points (eigenvalue x time step) [-].
    jmax : int
        Highest order, >= 1.

    Returns
    -------
    ndarray of complex, shape (jmax + 1, k)
    """
    z = np.asarray(z, dtype=complex)
    out = np.empty((jmax + 1, z.size), dtype=complex)
    amax = float(np.abs(z).max()) if z.size else 0.0
    inv_fact = [1.0 / math.factorial(j) for j in range(jmax + 1)]
    n_terms = 20 if amax <= 1.0 else 20 + int(4 * amax)
    tops = [jmax] if amax <= 1.0 else range(1, jmax + 1)
    for j in tops:
        term = np.full(z.size, inv_fact[j], dtype=complex)
        s = term.copy()
        for i in range(1, n_terms):
            term = term * z / (j + i)
            s += term
        out[j] = s
    if amax <= 1.0:
        for j in range(jmax - 1, 0, -1):
            out[j] = z * out[j + 1] + inv_fact[j]
    out[0] = np.exp(z)
    return out


def block_apply(f: np.ndarray, x: np.ndarray, npair: int) -> np.ndarray:
    """``f(Lambda) @ x`` in the real modal coordinates.

    Parameters
    ----------
    f : ndarray of complex, shape (npair + nreal,)
        ``f`` at the representative eigenvalues (pairs first, then the real ones).
    x : ndarray, shape (nd,) or (nd, k)
        Coordinates ``[Re-part coordinates (npair); Im-part (npair); real (nreal)]``.
    npair : int
        Number of complex pairs.
    """
    a, b, fr = f[:npair].real, f[:npair].imag, f[npair:].real
    if x.ndim == 2:
        a, b, fr = a[:, None], b[:, None], fr[:, None]
    out = np.empty(x.shape)
    x1, x2 = x[:npair], x[npair:2 * npair]
    out[:npair] = a * x1 + b * x2
    out[npair:2 * npair] = a * x2 - b * x1
    out[2 * npair:] = fr * x[2 * npair:]
    return out


def block_row(f: np.ndarray, rows: np.ndarray, npair: int) -> np.ndarray:
    """``rows @ f(Lambda)`` for row vectors ``rows`` (..., nd) in the real modal coordinates."""
    a, b, fr = f[:npair].real, f[:npair].imag, f[npair:].real
    out = np.empty(rows.shape)
    r1, r2 = rows[..., :npair], rows[..., npair:2 * npair]
    out[..., :npair] = a * r1 - b * r2
    out[..., npair:2 * npair] = b * r1 + a * r2
    out[..., 2 * npair:] = fr * rows[..., 2 * npair:]
    return out


def to_complex(x: np.ndarray, npair: int) -> np.ndarray:
    """Real modal coordinates as one complex number per eigenvalue: ``x1 - j x2`` for a pair.

    In this form ``block_apply(f, x)`` is the elementwise product ``f * to_complex(x)``.
    """
    return np.concatenate([x[:npair] - 1j * x[npair:2 * npair], x[2 * npair:]])


def to_real(xc: np.ndarray, npair: int) -> np.ndarray:
    """Inverse of :func:`to_complex`."""
    return np.concatenate([xc[:npair].real, -xc[:npair].imag, xc[npair:].real])


def real_eigenbasis(F: np.ndarray, lam: np.ndarray, Vc: np.ndarray):
    """Real eigenvector basis of ``F`` from LAPACK's eigen-decomposition, or None.

    Returns
    -------
    (lam_rep, V, Vinv, npair, kappa) or None
        ``lam_rep``: one eigenvalue per pair (positive imaginary part), then the real
        ones; ``V``, ``Vinv``: the real basis and its inverse; ``kappa``: 1-norm
        condition number. None when the basis is ill-conditioned or inaccurate
        (:data:`KAPPA_MAX`, :data:`RESIDUAL_MAX`).
    """
    pair, real = lam.imag > 0, lam.imag == 0
    if np.count_nonzero(lam.imag < 0) != np.count_nonzero(pair):
        return None
    Vp = Vc[:, pair]
    V = np.hstack([Vp.real, Vp.imag, Vc[:, real].real])
    lam_rep = np.concatenate([lam[pair], lam[real]])
    npair = int(np.count_nonzero(pair))
    try:
        Vinv = np.linalg.inv(V)
    except np.linalg.LinAlgError:
        return None
    kappa = float(np.linalg.norm(V, 1) * np.linalg.norm(Vinv, 1))
    if not kappa <= KAPPA_MAX:
        return None
    resid = np.linalg.norm(F @ V - block_row(lam_rep, V, npair)) / max(np.linalg.norm(F) * np.linalg.norm(V), 1e-300)
    if not resid <= RESIDUAL_MAX:
        return None
    return lam_rep, V, Vinv, npair, kappa


# ------------------------------------------------------------------ realisation
@dataclass
class ModalModes(EquationView):
    """Modal realisation of one loop for a step ``dt`` (module docstring).

    Offers the interface of the engine's event handling (``advance``, ``gvals``,
    ``grates``, ``c_value``, ``algebraic``, ``nz``, ``ideal``, ``reach``, ``nxt``) on the
    modal coordinates ``zeta`` (same layout of ``r, r', 1`` and, for ``tau = 0``, of
    ``delta`` as the engine's ``w``), and the full-step arrays of the compiled kernel.
    """

    eq: ModeEquations
    dt: float
    nd: int                 # modal coordinates
    npair: int
    lam: np.ndarray         # (npair + nreal,) complex representative eigenvalues
    V: np.ndarray           # (nd, nd)
    Vinv: np.ndarray
    kappa: float
    gco: np.ndarray         # (5, NG, 4) guard forms over (cmd, delta, cdot, 1)
    frow: np.ndarray        # (5, 3, nw) the functionals cmd, delta, cdot over zeta
    nf: np.ndarray          # (5,) functionals used (2, or 3 in the linear mode for tau = 0)
    c_row: np.ndarray       # (nw,) c with delta taken from the state, over zeta
    G: np.ndarray           # (5, nd, ne) base input columns of e
    GN: np.ndarray          # (5, p + 1, nd, ne) G @ N^j, j = 0 .. p
    Gc: np.ndarray          # (5, nl, ne) G, G N^j and u in complex form (to_complex)
    GNc: np.ndarray         # (5, p + 1, nl, ne)
    uc: np.ndarray          # (5, nl)
    N: np.ndarray           # (5, ne, ne)
    Npow: np.ndarray        # (5, p + 1, ne, ne) N^j / j!: e(h) = sum_j h^j Npow[j] e
    corr: np.ndarray        # (5,) bool: rank-one term present
    u: np.ndarray           # (5, nd)
    v: np.ndarray           # (5, nw)
    series: list            # per mode None or (p, nw) rows l_k
    snap: np.ndarray        # (5,) delta held at this value (tau = 0 saturated), else NaN
    alg_row: np.ndarray | None  # (nw,) delta = alg_row @ zeta in the linear mode (tau = 0)
    # full step (dt)
    alpha: np.ndarray       # (npair,) Re exp(lambda dt)
    beta: np.ndarray        # (npair,) Im exp(lambda dt)
    areal: np.ndarray       # (nreal,)
    psi: np.ndarray         # (5, ne, nd) exact input columns of e over one step
    E: np.ndarray           # (5, ne, ne) e after one step
    U: list                 # per mode (rank, nd) correction columns (transposed)
    W: list                 # per mode (rank, nw) correction rows
    out_rows: np.ndarray | None = None  # (p, nw) every plant output over zeta (memoised)

    @property
    def ranks(self) -> list[int]:
        """Rank of the full-step correction of each mode (0 for the linear mode)."""
        return [0 if U is None else U.shape[0] for U in self.U]

    def to_modal(self, row: np.ndarray) -> np.ndarray:
        """A row over the engine's ``w`` as a row over ``zeta`` (``row @ blockdiag(V, I)``)."""
        row = np.asarray(row, dtype=float)
        return np.concatenate([row[..., : self.nd] @ self.V, row[..., self.nd:]], axis=-1)

    def to_physical(self, zeta: np.ndarray) -> np.ndarray:
        """The engine's ``w`` from ``zeta``."""
        return np.concatenate([self.V @ zeta[: self.nd], zeta[self.nd:]])

    def from_physical(self, w: np.ndarray) -> np.ndarray:
        """``zeta`` from the engine's ``w``."""
        return np.concatenate([self.Vinv @ w[: self.nd], w[self.nd:]])

    # -- event-handling interface (dzvload.sim.events)
    def advance(self, m: int, h: float, w: np.ndarray, full: bool = False) -> np.ndarray:
        """``zeta`` after a sub-step ``h`` [s] in mode ``m`` (``full``: the precomputed step)."""
        nd, npair = self.nd, self.npair
        q, e = w[:nd], w[nd:]
        if full:
            new_q = np.empty(nd)
            a, b = self.alpha, self.beta
            new_q[:npair] = a * q[:npair] + b * q[npair:2 * npair]
            new_q[npair:2 * npair] = a * q[npair:2 * npair] - b * q[:npair]
            new_q[2 * npair:] = self.areal * q[2 * npair:]
            new_q += self.psi[m].T @ e
            if self.U[m] is not None:
                new_q += self.U[m].T @ (self.W[m] @ w)
            new_e = self.E[m] @ e
        else:
            L = self.series[m]
            nj = self.GN.shape[1]  # p + 1 input terms
            P = phi_table(self.lam * h, nj if L is None else max(nj, L.shape[0] + 1))
            qc = P[0] * to_complex(q, npair)
            for j in range(nj):  # h^(j+1) phi_(j+1)(Lambda h) G N^j e
                qc = qc + (h ** (j + 1) * P[j + 1]) * (self.GNc[m, j] @ e)
            if L is not None:
                hk = (L @ w) * h ** np.arange(1, L.shape[0] + 1)
                qc += (hk @ P[1:L.shape[0] + 1]) * self.uc[m]
            new_q = to_real(qc, npair)
            new_e = e.copy()
            for j in range(1, nj):
                new_e = new_e + h ** j * (self.Npow[m, j] @ e)
            if not np.isnan(self.snap[m]):
                new_e[0] = self.snap[m]
        out = np.concatenate([new_q, new_e])
        if m == LIN and self.alg_row is not None:
            out[nd] = self.alg_row @ out
        return out

    def deriv(self, m: int, w: np.ndarray) -> np.ndarray:
        """``d(zeta)/dt`` in mode ``m``."""
        nd = self.nd
        q, e = w[:nd], w[nd:]
        dq = self.lam * to_complex(q, self.npair) + self.Gc[m] @ e
        if self.corr[m]:
            dq += self.uc[m] * (self.v[m] @ w)
        out = np.concatenate([to_real(dq, self.npair), self.N[m] @ e])
        if m == LIN and self.alg_row is not None:
            out[nd] = self.alg_row @ out
        return out

    def _forms(self, m: int, f: np.ndarray) -> np.ndarray:
        return self.gco[m] @ np.append(f, 1.0)

    def gvals(self, m: int, w: np.ndarray) -> np.ndarray:
        """Guard values [rad] of mode ``m`` at ``zeta``."""
        return self._forms(m, self.frow[m] @ w)

    def grates(self, m: int, w: np.ndarray) -> np.ndarray:
        """Time derivatives of the guards of mode ``m`` [rad/s]."""
        return self.gco[m][:, :3] @ (self.frow[m] @ self.deriv(m, w))

    def c_value(self, w: np.ndarray) -> float:
        """The command ``c`` with ``delta`` taken from the state [rad]."""
        return float(self.c_row @ w)

    def algebraic(self, m: int, w: np.ndarray) -> float | None:
        """``delta`` where it is algebraic in mode ``m`` (``tau = 0``), else None."""
        if m == LIN and self.alg_row is not None:
            return float(self.alg_row @ w)
        return None if np.isnan(self.snap[m]) else float(self.snap[m])

    def rate(self, m: int, w: np.ndarray) -> float:
        """``d(delta)/dt`` [rad/s] (right derivative) in mode ``m``."""
        return float(self.eq.rco[m] @ np.append(self.frow[m] @ w, 1.0))


def _basis(loop: ClosedLoop):
    """:func:`real_eigenbasis` of the loop's linear-mode dynamics (memoised), or None."""
    got = loop.memo.get("real_basis")
    if got is None:
        eq = equations(loop)
        nd = n_dynamic(eq)
        lam, Vc = linear_eig(loop)
        with single_thread(nd):
            got = real_eigenbasis(eq.omega[LIN, :nd, :nd], lam, Vc) if nd else None
        loop.memo["real_basis"] = got if got is not None else False
    return got or None


def _rank_one(eq: ModeEquations, loop: ClosedLoop, m: int) -> tuple[np.ndarray, np.ndarray]:
    """The rank-one term ``u v^T`` of mode ``m`` (not the linear one) in the engine's coordinates.

    Returns ``u`` over the ``nd`` dynamic states and ``v`` over ``w`` (module docstring).
    """
    nz = eq.nz
    nd = n_dynamic(eq)
    jd = nz - 1
    if not eq.ideal:
        u = np.zeros(nd)
        u[jd] = 1.0
        return u, eq.omega[m, jd] - eq.omega[LIN, jd]
    P = loop.parts
    return -np.concatenate([P.b, P.Bcy @ P.dm]), eq.alg[LIN]


def rank_one_radius_bound(loop: ClosedLoop) -> float | None:
    """Upper bound [1/s] of ``|lambda|`` over the non-linear modes' dynamics, or None.

    In the complex eigen-coordinates of the linear mode each other mode is
    ``D + u v^T`` (``D`` diagonal, rank-one ``u v^T``, module docstring). An eigenvalue
    ``mu`` with ``|mu| > R = max |D_ii|`` solves ``1 = sum_i u_i v_i / (mu - D_ii)``, so
    ``|mu| - R <= sum_i |u_i v_i|``: the spectral radius is at most
    ``R + sum_i |u_i v_i|``. None when the loop has no well-conditioned modal basis.
    """
    basis = _basis(loop)
    if basis is None:
        return None
    lam, V, Vinv, npair, _ = basis
    eq = equations(loop)
    nd = n_dynamic(eq)
    worst = 0.0
    for m in range(1, 5):
        if not eq.reach[m]:
            continue
        u, v = _rank_one(eq, loop, m)
        ut, vt = Vinv @ u, v[:nd] @ V
        pairs = np.hypot(ut[:npair], ut[npair:2 * npair]) @ np.hypot(vt[:npair], vt[npair:2 * npair])
        worst = max(worst, float(pairs + np.abs(ut[2 * npair:]) @ np.abs(vt[2 * npair:])))
    return float(np.abs(lam).max()) + worst


def realise(loop: ClosedLoop, dt: float, p: int = 1) -> ModalModes | None:
    """The modal realisation of a loop for the step ``dt`` [s] and a reference of degree *p*, or None.

    None means no modal form (the engine uses the dense one). Memoised on the loop (the
    basis for good, the step data for the last ``dt``). The caller has checked stability
    and ``dt`` (:func:`dzvload.sim.engine.check_loop`).
    """
    got = loop.memo.get(("modal", p))
    if got is not None and (got is False or got.dt == dt):
        return got or None
    with single_thread(loop.n_states):
        md = _build(loop, dt, p)
    loop.memo[("modal", p)] = md if md is not None else False
    return md


def _build(loop: ClosedLoop, dt: float, p: int = 1) -> ModalModes | None:
    eq = equations(loop, p)
    nz, nw = eq.nz, eq.nw
    nd = n_dynamic(eq)
    ne = nw - nd
    jd = nz - 1
    Om = eq.omega
    basis = _basis(loop)
    if basis is None:
        return None
    lam_rep, V, Vinv, npair, kappa = basis

    def to_modal(row):
        return np.concatenate([row[..., :nd] @ V, row[..., nd:]], axis=-1)

    G = np.zeros((5, nd, ne))
    N = np.zeros((5, ne, ne))
    u = np.zeros((5, nd))
    v = np.zeros((5, nw))
    corr = np.zeros(5, dtype=bool)
    snap = np.full(5, np.nan)
    alg_row = None
    for m in range(5):
        if not eq.reach[m]:
            continue
        base = Om[m].copy()
        if m != LIN:
            u[m], v[m] = _rank_one(eq, loop, m)
            corr[m] = True
        if not eq.ideal:
            if m != LIN:
                diff = Om[m] - Om[LIN]
                diff[jd] = 0.0
                if np.any(diff):  # pragma: no cover - structure of the equations
                    raise RuntimeError("modes differ outside the actuator row (internal error)")
                base = Om[LIN].copy()
        elif m == LIN:
            base[jd] = 0.0  # delta is algebraic: set after the step
            alg_row = to_modal(eq.alg[LIN])
        else:
            base[:nd] -= np.outer(u[m], v[m])  # add the linear mode's feedback: dynamics F
            if eq.alg[m] is not None:  # saturated: delta held at the limit
                snap[m] = float(eq.alg[m][eq.j1])
        if np.any(base[nd:, :nd]):  # pragma: no cover - structure of the equations
            raise RuntimeError("exogenous rows depend on the state (internal error)")
        N[m] = base[nd:, nd:]
        if np.any(np.linalg.matrix_power(N[m], p + 1)):  # pragma: no cover - structure of the equations
            raise RuntimeError(f"exogenous dynamics are not nilpotent of order {p + 1} (internal error)")
        G[m] = Vinv @ base[:nd, nd:]
        if corr[m]:
            u[m] = Vinv @ u[m]
            v[m] = to_modal(v[m])
    GN = np.zeros((5, p + 1, nd, ne))
    Npow = np.zeros((5, p + 1, ne, ne))
    for m in range(5):
        Nj = np.eye(ne)
        for j in range(p + 1):
            GN[m, j] = G[m] @ Nj
            Npow[m, j] = Nj / math.factorial(j)
            Nj = Nj @ N[m]
    frow = np.zeros((5, 3, nw))
    nf = np.full(5, 2)
    ejd = np.eye(nw)[jd]
    for m in range(5):
        frow[m] = to_modal(np.vstack([eq.cmd[m], ejd, eq.cdot]))
    if eq.ideal:
        nf[LIN] = 3

    # full step
    zdt = lam_rep * dt
    phi = phi_table(zdt, SERIES_MAX + 1)
    alpha, beta = phi[0, :npair].real.copy(), phi[0, :npair].imag.copy()
    areal = phi[0, npair:].real.copy()
    psi = np.zeros((5, ne, nd))
    E = np.zeros((5, ne, ne))
    series: list = [None] * 5
    Us: list = [None] * 5
    Ws: list = [None] * 5
    for m in range(5):
        if not eq.reach[m]:
            continue
        acc = block_apply(dt * phi[1], GN[m, 0], npair)
        for j in range(1, p + 1):
            acc = acc + block_apply(dt ** (j + 1) * phi[j + 1], GN[m, j], npair)
        psi[m] = acc.T
        E[m] = np.eye(ne)
        for j in range(1, p + 1):
            E[m] = E[m] + dt ** j * Npow[m, j]
        if not np.isnan(snap[m]):
            E[m, 0] = 0.0
            E[m, 0, ne - 1] = snap[m]
        if corr[m]:
            got = _correction(lam_rep, npair, G[m], N[m], u[m], v[m], phi, dt)
            if got is None:
                return None
            series[m], Us[m], Ws[m] = got
    def cplx(X):  # (5, nd, ...) -> (5, nl, ...)
        return np.stack([to_complex(x, npair) for x in X])

    return ModalModes(
        eq=eq, dt=dt, nd=nd, npair=npair, lam=lam_rep, V=V, Vinv=Vinv, kappa=kappa, gco=eq.gco(dt),
        frow=frow, nf=nf, c_row=to_modal(eq.c_dyn), G=G, GN=GN, Gc=cplx(G),
        GNc=np.stack([[to_complex(x, npair) for x in GN[m]] for m in range(5)]), uc=cplx(u), N=N, Npow=Npow,
        corr=corr, u=u, v=v, series=series,
        snap=snap, alg_row=alg_row, alpha=alpha, beta=beta, areal=areal, psi=psi, E=E, U=Us, W=Ws,
    )


def _correction(lam, npair, G, N, u, v, P, dt):
    """Series rows ``l_k`` and the compressed full-step correction of one mode, or None.

    Returns ``(L (p, nw), U (rank, nd), W (rank, nw))`` with the full-step correction
    ``U.T @ W`` (module docstring).
    """
    nd = u.size
    rows, cols, sizes = [], [], []
    ell = v.copy()
    un = float(np.linalg.norm(u))
    for k in range(SERIES_MAX):
        col = block_apply(dt ** (k + 1) * P[k + 1], u, npair)
        rows.append(ell)
        cols.append(col)
        sizes.append(float(np.linalg.norm(col)) * float(np.linalg.norm(ell)))
        big = max(sizes)
        if big == 0.0:
            break
        if k >= 2 and sizes[-1] + sizes[-2] <= SERIES_TOL * big:
            break
        ld = ell[:nd]
        ell = np.concatenate([block_row(lam, ld, npair), ld @ G + ell[nd:] @ N]) + float(ld @ u) * v
    else:
        return None
    if un == 0.0 or max(sizes) == 0.0:
        return np.zeros((0, v.size)), np.zeros((0, nd)), np.zeros((0, v.size))
    L = np.array(rows)
    C = np.array(cols).T                        # (nd, p)
    Q1, R1 = np.linalg.qr(C)
    Q2, R2 = np.linalg.qr(L.T)
    Us, S, Vt = np.linalg.svd(R1 @ R2.T)
    if max(sizes) > SERIES_CANCEL_MAX * max(S[0], 1e-300):
        return None
    rank = int(np.count_nonzero(S > RANK_TOL * max(1.0, S[0])))
    U = (Q1 @ (Us[:, :rank] * S[:rank])).T
    W = Vt[:rank] @ Q2.T
    return L, np.ascontiguousarray(U), np.ascontiguousarray(W)


# ------------------------------------------------------------------ group driver
#: Largest trajectory buffers of the chunks of cases in work at once [bytes] (plant outputs are formed per chunk).
TRAJ_BYTES = 64 * 2**20


def threads() -> int:
    """Threads the compiled kernel runs in: ``DZVLOAD_THREADS``, else the cores this process may use.

    Cases are independent and each is computed the same way on any thread, so the result
    does not depend on this number. Worker processes of a sweep use 1 (they already take a
    core each).
    """
    import os

    env = os.environ.get("DZVLOAD_THREADS", "").strip()
    if env:
        try:
            return max(1, int(env))
        except ValueError:
            return 1
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def _all_output_rows(md: ModalModes, loop: ClosedLoop) -> np.ndarray:
    """``(p, nw)`` every plant output of the loop as rows over ``zeta`` (memoised).

    All outputs are formed in one product and the recorded ones selected, so a recorded
    signal does not depend on which others are recorded.
    """
    if md.out_rows is None:
        P = loop.parts
        n, nz = P.A.shape[0], md.nz
        rows = np.zeros((P.C.shape[0], md.nw))
        rows[:, :n], rows[:, nz - 1] = P.C, P.d
        md.out_rows = np.ascontiguousarray(md.to_modal(rows))
    return md.out_rows


def kernel_data(loops: list, mds: list):
    """The compiled kernel's per-loop arrays (:class:`dzvload.sim._kernel.KData`), padded.

    Parameters
    ----------
    loops, mds : list
        Distinct loops of one state size and reference degree, and their :class:`ModalModes`.
    """
    from dzvload.sim._kernel import KData

    L = len(mds)
    nz, nw = mds[0].nz, mds[0].nw
    ng = mds[0].gco.shape[1]
    nj = mds[0].GN.shape[1]
    nemax = max(md.nw - md.nd for md in mds)
    npmax = max(1, max(md.npair for md in mds))
    nrmax = max(1, max(md.nd - 2 * md.npair for md in mds))
    nlmax = max(1, max(md.lam.size for md in mds))
    rmax = max(1, max(max(md.ranks) for md in mds))
    pmax = max(1, max(max(0 if S is None else S.shape[0] for S in md.series) for md in mds))
    d = dict(
        nd=np.array([md.nd for md in mds], dtype=np.int64), npair=np.array([md.npair for md in mds], dtype=np.int64),
        jr=np.full(L, nz, dtype=np.int64),
        al=np.zeros((L, npmax)), be=np.zeros((L, npmax)), ar=np.zeros((L, nrmax)),
        psi=np.zeros((L, 5, nemax, nz)), psi_on=np.zeros((L, 5, nemax), dtype=np.bool_),
        E=np.zeros((L, 5, nemax, nemax)),
        alg_on=np.zeros(L, dtype=np.bool_), alg_row=np.zeros((L, nw)),
        rank=np.zeros((L, 5), dtype=np.int64), U=np.zeros((L, 5, rmax, nz)), W=np.zeros((L, 5, rmax, nw)),
        frow=np.zeros((L, 5, 3, nw)), nf=np.zeros((L, 5), dtype=np.int64), gco=np.zeros((L, 5, ng, 4)),
        rco=np.zeros((L, 5, 4)), nxt=np.zeros((L, 5, ng), dtype=np.int64),
        lam=np.zeros((L, nlmax), dtype=complex), Gc=np.zeros((L, 5, nemax, nlmax), dtype=complex),
        GNc=np.zeros((L, 5, nj, nemax, nlmax), dtype=complex), uc=np.zeros((L, 5, nlmax), dtype=complex),
        Npow=np.zeros((L, 5, nj, nemax, nemax)), v=np.zeros((L, 5, nw)), ser=np.zeros((L, 5, pmax, nw)),
        p=np.zeros((L, 5), dtype=np.int64), snap_on=np.zeros((L, 5), dtype=np.bool_), snap=np.zeros((L, 5)),
        lo=np.array([lp.actuator.pos_min for lp in loops], dtype=float),
        hi=np.array([lp.actuator.pos_max for lp in loops], dtype=float),
    )
    for i, md in enumerate(mds):
        nd, npair, ne, nl = md.nd, md.npair, md.nw - md.nd, md.lam.size
        d["al"][i, :npair], d["be"][i, :npair] = md.alpha, md.beta
        d["ar"][i, : nd - 2 * npair] = md.areal
        d["lam"][i, :nl] = md.lam
        if md.alg_row is not None:
            d["alg_on"][i] = True
            d["alg_row"][i] = md.alg_row
        for m in range(5):
            if not md.reach[m]:
                continue
            d["psi"][i, m, :ne, :nd] = md.psi[m]
            d["psi_on"][i, m, :ne] = np.any(md.psi[m] != 0.0, axis=1)
            d["E"][i, m, :ne, :ne] = md.E[m]
            if md.U[m] is not None and md.U[m].shape[0]:
                r = md.U[m].shape[0]
                d["rank"][i, m] = r
                d["U"][i, m, :r, :nd] = md.U[m]
                d["W"][i, m, :r] = md.W[m]
            d["frow"][i, m] = md.frow[m]
            d["nf"][i, m] = md.nf[m]
            d["gco"][i, m] = md.gco[m]
            d["rco"][i, m] = md.eq.rco[m]
            d["nxt"][i, m] = np.maximum(md.nxt[m], 0)  # -1 (never left) only pads never-violated guards
            d["Gc"][i, m, :ne, :nl] = md.Gc[m].T
            d["GNc"][i, m, :, :ne, :nl] = md.GNc[m].transpose(0, 2, 1)
            d["uc"][i, m, :nl] = md.uc[m]
            d["Npow"][i, m, :, :ne, :ne] = md.Npow[m]
            d["v"][i, m] = md.v[m]
            if md.series[m] is not None:
                p = md.series[m].shape[0]
                d["p"][i, m] = p
                d["ser"][i, m, :p] = md.series[m]
            if not np.isnan(md.snap[m]):
                d["snap_on"][i, m] = True
                d["snap"][i, m] = md.snap[m]
    return KData(**d)


def _events_csr(events: dict, B: int, nr: int):
    """The breakpoints of ``events[k] = {b: [(u, derivs)]}`` per case in time order (CSR arrays)."""
    per_case: list[list] = [[] for _ in range(B)]
    for k in sorted(events):
        for b, evs in events[k].items():
            per_case[b].extend((k, u, e) for u, e in evs)
    counts = np.array([len(x) for x in per_case], dtype=np.int64)
    ev_off = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    flat = [ev for x in per_case for ev in x]
    ev_k = np.array([ev[0] for ev in flat], dtype=np.int64)
    ev_u = np.array([ev[1] for ev in flat], dtype=float)
    ev_e = np.array([ev[2] for ev in flat], dtype=float).reshape(len(flat), nr)
    return ev_off, ev_k, ev_u, ev_e


def simulate_group(loops, mds, where_idx, dt, R, events, record, store, modes_out) -> None:
    """Simulate loops of one state size and reference degree with their modal realisations (compiled kernel).

    The kernel steps every case and writes the actuator signals; the plant outputs are
    formed afterwards from the cases' state trajectories, all outputs of a loop in one
    matrix product per case (single-threaded BLAS), a chunk of cases at a time
    (:data:`TRAJ_BYTES`).

    Parameters
    ----------
    loops : list of ClosedLoop
        The group's cases (B_g).
    mds : list of ModalModes
        Their realisations.
    where_idx : ndarray of int, shape (B_g,)
        Rows of the cases in ``store`` and ``modes_out``.
    dt : float
        Time step [s].
    R, events
        The group's references on the step grid (``dzvload.sim.engine.reference_table``):
        ``R`` (B_g, N, p + 1), ``events[k] = {b: [(u, derivs), ...]}``.
    record : list of str
        Recorded signals, the order of ``store``'s first axis.
    store : ndarray, shape (len(record), B, N)
        Output signals, written in place.
    modes_out : ndarray of int8, shape (B, N)
        Modes, written in place.
    """
    from dzvload.sim import _kernel

    B, N = len(loops), R.shape[1]
    uniq: dict[int, int] = {}
    loop_of = np.empty(B, dtype=np.int64)
    ulp, umd = [], []
    for b, (lp, md) in enumerate(zip(loops, mds)):
        if id(lp) not in uniq:
            uniq[id(lp)] = len(umd)
            ulp.append(lp)
            umd.append(md)
        loop_of[b] = uniq[id(lp)]
    plant = [name for name in record if name not in ("elevator", "elevator_rate", "elevator_cmd")]
    act_slot = np.array([record.index(s) if s in record else -1 for s in ("elevator", "elevator_rate", "elevator_cmd")],
                        dtype=np.int64)
    data = kernel_data(ulp, umd)
    nw = umd[0].nw
    ev_off, ev_k, ev_u, ev_e = _events_csr(events, B, R.shape[2])
    Z = np.zeros((B, nw))
    mode = np.empty(B, dtype=np.int64)
    for b in range(B):
        Z[b], mode[b] = initial_state(umd[loop_of[b]], loops[b], R[b, 0])
    rows = np.asarray(where_idx, dtype=np.int64)
    R = np.ascontiguousarray(R)
    cols = {id(lp): [lp.outputs.index(name) for name in plant] for lp in ulp}
    slots = [record.index(name) for name in plant]
    out_rows = [_all_output_rows(md, lp) for lp, md in zip(ulp, umd)]
    n_threads = max(1, min(threads(), B))
    size = max(1, min(-(-B // n_threads), TRAJ_BYTES // max(1, N * nw * 8 * n_threads)))
    chunks = [np.arange(c0, min(B, c0 + size), dtype=np.int64) for c0 in range(0, B, size)]

    def work(my_chunks) -> None:
        traj = np.empty((size, N, nw)) if plant else np.zeros((1, 0, nw))
        for cases in my_chunks:
            _kernel.march(data, cases, Z, mode, loop_of, rows, R, ev_off, ev_k, ev_u, ev_e, dt, GUARD_TOL, act_slot,
                          store, modes_out, traj)
            for j, b in enumerate(cases if plant else ()):
                Y = out_rows[loop_of[b]] @ traj[j].T  # (p, N): every plant output, one row each
                for s, c in zip(slots, cols[id(loops[b])]):
                    store[s, rows[b]] = Y[c]

    with single_thread(nw):  # the output products: one BLAS thread each
        if n_threads == 1:
            work(chunks)
        else:  # the kernel releases the GIL: cases are independent, the result is the same
            from concurrent.futures import ThreadPoolExecutor

            with ThreadPoolExecutor(n_threads) as pool:
                for f in [pool.submit(work, chunks[i::n_threads]) for i in range(n_threads)]:
                    f.result()
