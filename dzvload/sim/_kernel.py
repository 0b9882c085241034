"""Compiled hot loop of the modal realisation (:mod:`dzvload.sim.modal`), numba.

:func:`march` advances every case over the whole grid. Per case and step: the
block-diagonal modal step (real 2x2 blocks), the exact input columns of ``r, r', 1``
(and ``delta`` for ``tau = 0``), the rank-``k`` correction of a non-linear mode, 2-3
functionals (command, deflection, command rate) for the guards, and the recorded
outputs. A step at whose end a guard of the current actuator mode is violated is redone
with the switch located inside it by :func:`_redo`, the same algorithm as
:func:`dzvload.sim.engine._redo_step` (cubic Hermite root of the guard, Newton on the
exact sub-step, any number of switches per step), on the sub-step maps of
:class:`dzvload.sim.modal.ModalModes` (``phi`` functions, the rank-one series).

Cases are independent, so a case's result does not depend on the batch it is in.
Compiled once per machine and cached on disk (``cache=True``); all per-loop data come
in one named tuple (:class:`KData`, built by :func:`dzvload.sim.modal.kernel_data`).
"""

from __future__ import annotations

from collections import namedtuple

import numba as nb
import numpy as np

_OPTS = dict(cache=True, nogil=True, fastmath={"reassoc", "contract", "nsz"}, boundscheck=False)
_EXACT = dict(cache=True, nogil=True, boundscheck=False)  # event location: no reassociation

#: Per-loop arrays (first axis: loop; then mode where it applies), padded.
KData = namedtuple("KData", [
    "nd", "npair", "jr",        # (L,) modal coordinates, complex pairs, index of r in zeta
    "al", "be", "ar",           # (L, npmax) Re/Im exp(lambda dt) of pairs, (L, nrmax) of reals
    "psi", "psi_on", "E",       # (L, 5, ne, nz) input columns of e, (L, 5, ne) used, (L, 5, ne, ne) e-step
    "alg_on", "alg_row",        # (L,) tau = 0, (L, nw) delta = alg_row @ zeta in the linear mode
    "rank", "U", "W",           # (L, 5) rank, (L, 5, rmax, nz), (L, 5, rmax, nw) full-step correction
    "frow", "nf", "gco", "rco",  # (L, 5, 3, nw) functionals, (L, 5) used, (L, 5, NG, 4) guards, (L, 5, 4) rate
    "nxt",                      # (L, 5, NG) next mode per guard
    "lam", "Gc", "GNc", "uc",   # (L, nlmax) eigenvalues, (L, 5, ne, nlmax) G, (L, 5, p+1, ne, nlmax) G N^j,
                                # (L, 5, nlmax) u (complex)
    "Npow", "v",                # (L, 5, p+1, ne, ne) N^j / j!, (L, 5, nw) rank-one rows
    "ser", "p",                 # (L, 5, pmax, nw) series rows l_k, (L, 5) their number
    "snap_on", "snap",          # (L, 5) delta held (tau = 0 saturated) and its value
    "lo", "hi",                 # (L,) position limits of the deflection [rad]
])

_MAX_SWITCHES = 12  # as dzvload.sim.engine._MAX_SWITCHES


@nb.njit(inline="always", **_OPTS)
def _functionals(fr, nf, z, f):
    """``f[:3]`` = the functionals (command, delta, command rate) at ``z``; ``f[3]`` = 1."""
    nw = z.shape[0]
    for q in range(3):
        acc = 0.0
        if q < nf:
            frq = fr[q]
            for i in range(nw):
                acc += frq[i] * z[i]
        f[q] = acc
    f[3] = 1.0


@nb.njit(inline="always", **_OPTS)
def _store(out, modes_out, row, k, m, z, f, traj, act_slot, rc, lo, hi):
    """Sample ``k``: the state ``z`` into the case's trajectory (plant outputs are formed
    from it afterwards, :func:`dzvload.sim.modal.simulate_group`), the actuator signals
    from the functionals ``f``, the mode."""
    if traj.shape[0]:
        tk = traj[k]
        for i in range(z.shape[0]):
            tk[i] = z[i]
    if act_slot[0] >= 0:  # rounding never takes the deflection past its limits
        out[act_slot[0], row, k] = min(max(f[1], lo), hi)
    if act_slot[1] >= 0:
        out[act_slot[1], row, k] = rc[0] * f[0] + rc[1] * f[1] + rc[2] * f[2] + rc[3]
    if act_slot[2] >= 0:
        out[act_slot[2], row, k] = f[0]
    modes_out[row, k] = m


@nb.njit(inline="always", **_OPTS)
def _step(npair, nd, jr, alp, bet, arl, ps, on, Em, rk, Um, Wm, alg, ag, z, new):
    """``new`` = ``zeta`` after one full step (precomputed maps of one loop and mode)."""
    nw = z.shape[0]
    ne = nw - nd
    for i in range(npair):
        p1 = z[i]
        p2 = z[npair + i]
        new[i] = alp[i] * p1 + bet[i] * p2
        new[npair + i] = alp[i] * p2 - bet[i] * p1
    for i in range(2 * npair, nd):
        new[i] = arl[i - 2 * npair] * z[i]
    for j in range(ne):
        if on[j]:
            e = z[nd + j]
            pj = ps[j]
            for i in range(nd):
                new[i] += pj[i] * e
    for q in range(rk):
        wq = Wm[q]
        a = 0.0
        for i in range(nw):
            a += wq[i] * z[i]
        uq = Um[q]
        for i in range(nd):
            new[i] += a * uq[i]
    for j in range(ne):
        acc = 0.0
        for jj in range(ne):
            acc += Em[j, jj] * z[nd + jj]
        new[nd + j] = acc
    if alg:  # tau = 0, linear: delta = c, algebraic
        acc = ag[jr] * new[jr]
        for i in range(nd):
            acc += ag[i] * new[i]
        new[nd] = acc


@nb.njit(**_OPTS)
def _full_step(d, lp, m, z, new):
    """``new`` = ``zeta`` after one full step ``dt`` in mode ``m`` of loop ``lp``."""
    _step(d.npair[lp], d.nd[lp], d.jr[lp], d.al[lp], d.be[lp], d.ar[lp], d.psi[lp, m], d.psi_on[lp, m], d.E[lp, m],
          d.rank[lp, m], d.U[lp, m], d.W[lp, m], m == 0 and d.alg_on[lp], d.alg_row[lp], z, new)


# ----------------------------------------------------------------- event location
@nb.njit(**_EXACT)
def _phi(zh, jmax, P):
    """``P[j] = phi_j(zh)``, ``j = 0 .. jmax`` (as :func:`dzvload.sim.modal.phi_table`)."""
    nl = zh.shape[0]
    amax = 0.0
    for i in range(nl):
        amax = max(amax, abs(zh[i]))
    inv_fact = np.empty(jmax + 1)
    inv_fact[0] = 1.0
    for j in range(1, jmax + 1):
        inv_fact[j] = inv_fact[j - 1] / j
    n_terms = 20 if amax <= 1.0 else 20 + int(4 * amax)
    lo = jmax if amax <= 1.0 else 1
    for j in range(lo, jmax + 1):
        for i in range(nl):
            term = inv_fact[j] + 0j
            s = term
            for t in range(1, n_terms):
                term = term * zh[i] / (j + t)
                s += term
            P[j, i] = s
    if amax <= 1.0:
        for j in range(jmax - 1, 0, -1):
            for i in range(nl):
                P[j, i] = zh[i] * P[j + 1, i] + inv_fact[j]
    for i in range(nl):
        P[0, i] = np.exp(zh[i])


@nb.njit(**_EXACT)
def _sub_step(d, lp, m, h, w, out, P, qc, zh, c):
    """``out`` = ``zeta`` after a sub-step ``h`` [s] in mode ``m`` (``ModalModes.advance``)."""
    nw = w.shape[0]
    jr = d.jr[lp]
    nd = d.nd[lp]
    npair = d.npair[lp]
    nl = nd - npair
    ne = nw - nd
    p = d.p[lp, m]
    nj = d.GNc.shape[2]  # input terms h^(j+1) phi_(j+1) G N^j e, j < nj
    jmax = max(nj, p + 1)
    lam = d.lam[lp]
    for i in range(nl):
        zh[i] = lam[i] * h
    _phi(zh[:nl], jmax, P)
    ser = d.ser[lp, m]
    hk = h
    for k in range(p):
        acc = 0.0
        sk = ser[k]
        for i in range(nw):
            acc += sk[i] * w[i]
        c[k] = acc * hk
        hk *= h
    GNc, uc = d.GNc[lp, m], d.uc[lp, m]
    for i in range(nl):
        if i < npair:
            q = w[i] - 1j * w[npair + i]
        else:
            q = w[npair + i] + 0j
        acc = P[0, i] * q
        hj = h
        for j in range(nj):
            gne = 0j
            Gj = GNc[j]
            for jj in range(ne):
                gne += Gj[jj, i] * w[nd + jj]
            acc += (hj * P[j + 1, i]) * gne
            hj *= h
        corr = 0j
        for k in range(p):
            corr += c[k] * P[k + 1, i]
        qc[i] = acc + corr * uc[i]
    for i in range(npair):
        out[i] = qc[i].real
        out[npair + i] = -qc[i].imag
    for i in range(npair, nl):
        out[npair + i] = qc[i].real
    Np = d.Npow[lp, m]
    for j in range(ne):
        acc2 = w[nd + j]
        hl = h
        for ll in range(1, nj):
            Nl = Np[ll]
            for jj in range(ne):
                acc2 += hl * Nl[j, jj] * w[nd + jj]
            hl *= h
        out[nd + j] = acc2
    if d.snap_on[lp, m]:
        out[nd] = d.snap[lp, m]
    if m == 0 and d.alg_on[lp]:
        ag = d.alg_row[lp]
        acc = ag[jr] * out[jr]
        for i in range(nd):
            acc += ag[i] * out[i]
        out[nd] = acc


@nb.njit(**_EXACT)
def _deriv(d, lp, m, w, out):
    """``out`` = d(zeta)/dt in mode ``m`` (``ModalModes.deriv``)."""
    nw = w.shape[0]
    jr = d.jr[lp]
    nd = d.nd[lp]
    npair = d.npair[lp]
    nl = nd - npair
    ne = nw - nd
    lam = d.lam[lp]
    Gc, uc = d.Gc[lp, m], d.uc[lp, m]
    s = 0.0
    if m != 0:
        vm = d.v[lp, m]
        for i in range(nw):
            s += vm[i] * w[i]
    for i in range(nl):
        if i < npair:
            q = w[i] - 1j * w[npair + i]
        else:
            q = w[npair + i] + 0j
        acc = lam[i] * q
        for j in range(ne):
            acc += Gc[j, i] * w[nd + j]
        acc += uc[i] * s
        if i < npair:
            out[i] = acc.real
            out[npair + i] = -acc.imag
        else:
            out[npair + i] = acc.real
    Nm = d.Npow[lp, m, 1]
    for j in range(ne):
        acc2 = 0.0
        for jj in range(ne):
            acc2 += Nm[j, jj] * w[nd + jj]
        out[nd + j] = acc2
    if m == 0 and d.alg_on[lp]:
        ag = d.alg_row[lp]
        acc3 = ag[jr] * out[jr]
        for i in range(nd):
            acc3 += ag[i] * out[i]
        out[nd] = acc3


@nb.njit(**_EXACT)
def _gvals(d, lp, m, w, f, g):
    fr = d.frow[lp, m]
    nf = d.nf[lp, m]
    nw = w.shape[0]
    for q in range(3):
        acc = 0.0
        if q < nf:
            for i in range(nw):
                acc += fr[q, i] * w[i]
        f[q] = acc
    gm = d.gco[lp, m]
    for i in range(gm.shape[0]):
        g[i] = gm[i, 0] * f[0] + gm[i, 1] * f[1] + gm[i, 2] * f[2] + gm[i, 3]


@nb.njit(**_EXACT)
def _grates(d, lp, m, w, f, g, dw):
    _deriv(d, lp, m, w, dw)
    fr = d.frow[lp, m]
    nf = d.nf[lp, m]
    nw = w.shape[0]
    for q in range(3):
        acc = 0.0
        if q < nf:
            for i in range(nw):
                acc += fr[q, i] * dw[i]
        f[q] = acc
    gm = d.gco[lp, m]
    for i in range(gm.shape[0]):
        g[i] = gm[i, 0] * f[0] + gm[i, 1] * f[1] + gm[i, 2] * f[2]


@nb.njit(**_EXACT)
def _settle(d, lp, m, w, tol, f, g):
    """Follow guard transitions at one instant until the mode's guards hold.

    A cycle (rounding-sized violations on both sides of a switching instant) ends in the
    least-violated mode, as in :func:`dzvload.sim.engine._settle`.
    """
    best_m = m
    best_g = -np.inf
    for _ in range(8):
        _gvals(d, lp, m, w, f, g)
        i = np.argmin(g)
        if g[i] >= -tol:
            return m
        if g[i] > best_g:
            best_m = m
            best_g = g[i]
        m = d.nxt[lp, m, i]
    return best_m


@nb.njit(**_EXACT)
def _cubic(a, b, c, d, u):
    return ((a * u + b) * u + c) * u + d


@nb.njit(**_EXACT)
def _hermite_root(g0, d0, g1, d1):
    """Smallest u in [0, 1] where the cubic Hermite interpolant of a guard reaches 0.

    As :func:`dzvload.sim.engine._hermite_root` (which takes it from ``np.roots``), here
    by bracketing: the cubic is monotone between its turning points, so the first
    breakpoint (turning point in (0, 1), or 1) where it is <= 0 closes the interval of
    the smallest root, which bisection then finds to rounding.
    """
    if g0 <= 0.0:
        return 0.0
    a = 2 * g0 + d0 - 2 * g1 + d1
    b = -3 * g0 - 2 * d0 + 3 * g1 - d1
    c = d0
    # turning points: 3 a u^2 + 2 b u + c = 0
    t1, t2 = 2.0, 2.0
    if a != 0.0:
        disc = b * b - 3.0 * a * c
        if disc >= 0.0:
            sq = np.sqrt(disc)
            q = -(b + np.copysign(sq, b))  # stable quadratic roots
            if q != 0.0:
                t1, t2 = q / (3.0 * a), c / q
            else:
                t1 = -b / (3.0 * a)
    elif b != 0.0:
        t1 = -c / (2.0 * b)
    if t1 > t2:
        t1, t2 = t2, t1
    lo = 0.0
    hi = -1.0
    for x in (t1, t2, 1.0):
        if 0.0 < x <= 1.0 and x > lo:
            if _cubic(a, b, c, g0, x) <= 0.0:
                hi = x
                break
            lo = x
    if hi < 0.0:
        return g0 / (g0 - g1)  # fallback: linear interpolation
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        if mid <= lo or mid >= hi:
            break
        if _cubic(a, b, c, g0, mid) > 0.0:
            lo = mid
        else:
            hi = mid
    return hi


@nb.njit(**_EXACT)
def _interval(d, lp, m, w, ua, ub, dt, tol, wk, P, qc, zh, c, f, g0, g1, r0, r1, dw):
    """``w`` (in place) from the fraction *ua* to *ub* of a step, switches located inside.

    As :func:`dzvload.sim.engine._advance_interval`: cubic Hermite root of the guard,
    Newton on the exact sub-step, any number of switches. Returns the mode at *ub*.
    """
    nw = w.shape[0]
    ng = d.gco.shape[2]
    w_end = wk[1]
    w_u = wk[2]
    u0 = ua
    for _ in range(_MAX_SWITCHES):
        H = (ub - u0) * dt
        if u0 == 0.0 and ub == 1.0:
            _full_step(d, lp, m, w, w_end)
        else:
            _sub_step(d, lp, m, H, w, w_end, P, qc, zh, c)
        _gvals(d, lp, m, w_end, f, g1)
        any_viol = False
        for i in range(ng):
            if g1[i] < -tol:
                any_viol = True
        if not any_viol:
            for i in range(nw):
                w[i] = w_end[i]
            return m
        _gvals(d, lp, m, w, f, g0)
        _grates(d, lp, m, w, f, r0, dw)
        _grates(d, lp, m, w_end, f, r1, dw)
        gi_best = -1
        u = 2.0
        for i in range(ng):
            if g1[i] < -tol:
                ui = _hermite_root(g0[i], r0[i] * H, g1[i], r1[i] * H)
                if ui < u:
                    u = ui
                    gi_best = i
        gi = gi_best
        _sub_step(d, lp, m, u * H, w, w_u, P, qc, zh, c)
        for _newton in range(4):  # refine the crossing on the exact sub-step
            _gvals(d, lp, m, w_u, f, g0)
            val = g0[gi]
            if abs(val) <= 0.1 * tol:
                break
            _grates(d, lp, m, w_u, f, r0, dw)
            slope = r0[gi] * H
            if slope == 0.0:
                break
            u_new = min(max(u - val / slope, 0.0), 1.0)
            if u_new == u:
                break
            u = u_new
            _sub_step(d, lp, m, u * H, w, w_u, P, qc, zh, c)
        for i in range(nw):
            w[i] = w_u[i]
        u0 = u0 + u * (ub - u0)
        m = _settle(d, lp, d.nxt[lp, m, gi], w, tol, f, g0)
        if u0 >= ub:
            return m
    # pathological chattering: accept the current mode to the end of the interval
    _sub_step(d, lp, m, (ub - u0) * dt, w, w_end, P, qc, zh, c)
    for i in range(nw):
        w[i] = w_end[i]
    return m


@nb.njit(**_EXACT)
def _redo(d, lp, m, w0, dt, tol, w_out, wk, ev_u, ev_e, e0, e1):
    """One step of one case with the switches located inside it (``engine._redo_step``).

    ``w0`` is ``zeta`` at the step start; ``zeta`` at the end goes to ``w_out``. The
    reference's breakpoints inside the step are events ``e0 .. e1 - 1``: at the fraction
    ``ev_u[e]`` of the step the reference coordinates become ``ev_e[e]``. Returns the
    mode valid from the step start and the mode at the end. ``wk`` is scratch (3, nw).
    """
    nw = w0.shape[0]
    ng = d.gco.shape[2]
    nl = d.lam.shape[1]
    pmax = d.ser.shape[2]
    nj = d.GNc.shape[2]
    jr = d.jr[lp]
    P = np.empty((max(nj + 1, pmax + 2), nl), dtype=np.complex128)
    qc = np.empty(nl, dtype=np.complex128)
    zh = np.empty(nl, dtype=np.complex128)
    c = np.empty(max(1, pmax))
    f = np.empty(4)
    g0 = np.empty(ng)
    g1 = np.empty(ng)
    r0 = np.empty(ng)
    r1 = np.empty(ng)
    dw = np.empty(nw)
    w = wk[0]
    for i in range(nw):
        w[i] = w0[i]
    m = _settle(d, lp, m, w, tol, f, g0)
    m_start = m
    ua = 0.0
    for e in range(e0, e1 + 1):
        ub = ev_u[e] if e < e1 else 1.0
        m = _interval(d, lp, m, w, ua, ub, dt, tol, wk, P, qc, zh, c, f, g0, g1, r0, r1, dw)
        if e < e1:  # a corner of the reference: its derivatives jump
            ee = ev_e[e]
            for j in range(ee.shape[0]):
                w[jr + j] = ee[j]
            m = _settle(d, lp, m, w, tol, f, g0)
        ua = ub
    for i in range(nw):
        w_out[i] = w[i]
    return m_start, m


# ------------------------------------------------------------------------ hot loop
@nb.njit(**_OPTS)
def march(d, cases, Z, mode, loop_of, rows, R, ev_off, ev_k, ev_u, ev_e, dt, tol, act_slot, out, modes_out, traj):
    """Advance the cases ``cases`` from their state ``Z[b]`` (``zeta`` at sample 0, mode
    ``mode[b]``) over the whole grid; write the recorded signals and modes.

    ``R[b]`` (N, p + 1) are case ``b``'s reference coordinates ``r .. r^(p)`` at each
    sample (right limits); its breakpoints inside steps are the events
    ``ev_off[b] .. ev_off[b + 1] - 1`` (step ``ev_k``, fraction ``ev_u``, new reference
    coordinates ``ev_e``), in time order. ``out`` (n_signals, B, N): elevator, elevator
    rate and command at ``act_slot`` (-1: not recorded); ``rows[b]`` is the case's row in
    ``out`` and ``modes_out``. ``traj[ci]`` (N, nw) receives the ``ci``-th case's state at
    every sample (``traj`` of shape (1, 0, nw): none).
    """
    nw = Z.shape[1]
    nr = R.shape[2]
    n_samples = R.shape[1]
    ng = d.gco.shape[2]
    buf = np.empty(nw)
    wk = np.empty((3, nw))
    f = np.empty(4)
    for ci in range(cases.shape[0]):
        b = cases[ci]
        lp = loop_of[b]
        m = mode[b]
        row = rows[b]
        tr = traj[ci if ci < traj.shape[0] else 0]  # (0, nw) when no trajectory is wanted
        lo, hi = d.lo[lp], d.hi[lp]
        jr = d.jr[lp]
        z = Z[b]
        Rb = R[b]
        new = buf
        swapped = False
        k = 0
        ep, e_end = ev_off[b], ev_off[b + 1]
        for j in range(nr):
            z[jr + j] = Rb[0, j]
        npair, nd = d.npair[lp], d.nd[lp]
        alp, bet, arl, ag = d.al[lp], d.be[lp], d.ar[lp], d.alg_row[lp]
        fr, nfm, gm, rc = d.frow[lp, m], d.nf[lp, m], d.gco[lp, m], d.rco[lp, m]
        ps, on, Em, rk, Um, Wm = d.psi[lp, m], d.psi_on[lp, m], d.E[lp, m], d.rank[lp, m], d.U[lp, m], d.W[lp, m]
        alg = m == 0 and d.alg_on[lp]
        _functionals(fr, nfm, z, f)
        _store(out, modes_out, row, 0, m, z, f, tr, act_slot, rc, lo, hi)
        while k < n_samples - 1:
            e0 = ep
            while ep < e_end and ev_k[ep] == k:
                ep += 1
            viol = ep > e0  # a breakpoint of the reference inside this step: redo it
            if not viol:
                _step(npair, nd, jr, alp, bet, arl, ps, on, Em, rk, Um, Wm, alg, ag, z, new)
                _functionals(fr, nfm, new, f)
                for g in range(ng):
                    if gm[g, 0] * f[0] + gm[g, 1] * f[1] + gm[g, 2] * f[2] + gm[g, 3] < -tol:
                        viol = True
            if viol:
                m_start, m_end = _redo(d, lp, m, z, dt, tol, new, wk, ev_u, ev_e, e0, ep)
                if m_start != m:  # the mode switched exactly at the sample: book it there
                    modes_out[row, k] = m_start
                    if act_slot[1] >= 0:
                        _functionals(d.frow[lp, m_start], d.nf[lp, m_start], z, f)
                        rs = d.rco[lp, m_start]
                        out[act_slot[1], row, k] = rs[0] * f[0] + rs[1] * f[1] + rs[2] * f[2] + rs[3]
                m = m_end
                fr, nfm, gm, rc = d.frow[lp, m], d.nf[lp, m], d.gco[lp, m], d.rco[lp, m]
                ps, on, Em, rk, Um, Wm = d.psi[lp, m], d.psi_on[lp, m], d.E[lp, m], d.rank[lp, m], d.U[lp, m], d.W[lp, m]
                alg = m == 0 and d.alg_on[lp]
            k += 1
            z, new = new, z
            swapped = not swapped
            # the reference coordinates at the new sample (the state carries their propagation)
            if viol:
                for j in range(nr):
                    z[jr + j] = Rb[k, j]
                _functionals(fr, nfm, z, f)
            else:
                for q in range(3):
                    acc = 0.0
                    for j in range(nr):
                        acc += fr[q, jr + j] * (Rb[k, j] - z[jr + j])
                    f[q] += acc
                for j in range(nr):
                    z[jr + j] = Rb[k, j]
            _store(out, modes_out, row, k, m, z, f, tr, act_slot, rc, lo, hi)
        mode[b] = m
        if swapped:  # the state is in the scratch buffer
            zb = Z[b]
            for i in range(nw):
                zb[i] = z[i]
