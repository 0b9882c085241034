"""Dense realisation of the engine's exact step: the full-step exponential of every mode (numpy).

The full-step operators ``expm(Omega_m h)`` of every mode, with the guard values at both
step ends stacked under them, are computed once per loop; the hot loop is one batched
matrix-vector product per step, ``O(nz^2)`` per case and step. Cases with a mode switch or
a reference breakpoint inside a step are redone by :func:`dzvload.sim.events.redo_step`.
Used for small problems (a fresh process finishes before numba would have loaded) and for
loops without a well-conditioned modal basis.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
import scipy.linalg

from dzvload.blas import single_thread
from dzvload.sim.equations import GUARD_TOL, NG, EquationView, ModeEquations, equations
from dzvload.sim.events import initial_state, redo_step
from dzvload.sim.loop import ClosedLoop

_CHUNK = 256         # steps between conversions of stored states to signals (dense)


@dataclass
class DenseModes(EquationView):
    """Dense per-loop mode data for a time step ``dt`` (see the module docstring)."""

    eq: ModeEquations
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
        ops = np.full((5, self.nz + 2 * NG, self.full.shape[1]), np.nan)
        for m in range(5):
            if self.reach[m]:
                E = self.full[m]
                ops[m] = np.vstack([E[: self.nz], self.guards[m] @ E, self.guards[m]])
        return ops


def realise(loop: ClosedLoop, dt: float, p: int = 1) -> DenseModes:
    """The dense realisation of a loop for the step ``dt`` [s] and reference degree *p* (memoised for the last ``dt``)."""
    got = loop.memo.get(("dense", p))
    if got is not None and got.dt == dt:
        return got
    eq = equations(loop, p)
    gco = eq.gco(dt)
    guards = np.stack([gco[m] @ eq.basis(m) for m in range(5)])
    full = np.full((5, eq.nw, eq.nw), np.nan)
    md = DenseModes(eq=eq, dt=dt, guards=guards, full=full)
    with single_thread(eq.nw):
        for m in range(5):
            if eq.reach[m]:
                full[m] = md.step(m, dt)
    loop.memo[("dense", p)] = md
    return md


def march(ops, modes, loop_of, mds, z0, R, events, dt, flush):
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
            w_end, M[b, j], modes[b] = redo_step(md, int(modes[b]), w[b, :, 0].copy(), dt, brk.get(b, ()))
            out[b, :nz, 0] = w_end[:nz]
            cur[b] = ops[loop_of[b]][modes[b]]
        w[:, :nz] = out[:, :nz]
        if j == _CHUNK - 1:
            flush(k0, k + 1, W, M)
            k0 = k + 1
    flush(k0, N, W[:, : N - k0], M[:, : N - k0])


def signal_rows(loop: ClosedLoop, record: Sequence[str], p: int = 1) -> np.ndarray:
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


def simulate_group(loops, where_idx, mds_of, dt, R, events, record, signals, modes_out) -> None:
    """Simulate loops of one state size and reference degree (dense); write into ``signals[name][where_idx]``.

    ``mds_of[b]`` is the dense realisation of ``loops[b]``; ``R``, ``events`` the group's
    references (:func:`dzvload.sim.engine.reference_table`).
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
        w0, modes[b] = initial_state(mds[loop_of[b]], loops[b], R[b, 0])
        z0[b] = w0[:nz]

    plain = [name for name in record if name != "elevator_rate"]
    want_rate = "elevator_rate" in record
    # signal rows over w (B, nw, n_plain [+ 5 rate rows, one per mode])
    rows = [signal_rows(loops[b], record, p) for b in range(B)]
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

    march(ops, modes, loop_of, mds, z0, np.ascontiguousarray(R.transpose(1, 0, 2)), events, dt, flush)
