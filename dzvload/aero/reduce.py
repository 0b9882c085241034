"""Balanced reduction of the elastic part, keeping flight-mechanics and lag states (section 3.4).

The states are split into kept ones ``x_k`` (flight mechanics and lag states) and the
elastic ones ``x_e``. The elastic block is a stable system whose inputs are the elevator
and the kept states (through ``A_ek``) and whose outputs are the plant outputs and the
feedback into the kept equations (``A_ke x_e``)::

    x_e' = A_ee x_e + [B_e  A_ek] [delta; x_k],    z = [C_e; A_ke] x_e

Each port is normalised by its peak gain from the elevator in the full model over the
frequency band, then the block is reduced by square-root balanced truncation or its
singular perturbation variant (SPA, DC gain kept) and reassembled; SPA's feedthrough
enters the kept equations and the outputs.

The gramians are limited to the band of interest (Gawronski & Juang 1990): with full
band gramians the Hankel singular values of an aeroelastic model are dominated by the
acceleration response of high-frequency modes far outside the flight-control band, and
truncation keeps those instead of the in-band modes. Band-limited gramians alone do not
preserve stability (their Lyapunov equations have indefinite right-hand sides): balanced
with both, the reduced elastic block of ``bwb_fem`` had unstable poles (6 to 1e4 1/s,
depending on the order and on BLAS rounding), which the reassembled model inherited. So
the controllability gramian solves the Lyapunov equation with the band-limited
right-hand side made positive semi-definite (``|X|``, Gugercin & Antoulas 2004, applied
to one side only): in balanced coordinates ``A S + S A^T + |X| = 0`` with ``S`` diagonal
positive, so truncation and SPA (truncation of the reciprocal system) keep the block
stable. The observability gramian stays band-limited (it is the side that suppresses the
high-frequency accelerations). The reduction is computed balancing-free from the
dominant subspaces only (SPA depends on ``span V1`` and ``span W1`` alone: the
residualised coordinates span ``null(W1^T)``, the residualising equations
``null(V1^T)``), so the tiny, rounding-dominated Hankel singular values never enter; the
block's DC gain is then kept exactly. The reassembled model is checked to have as many
unstable poles as the full one. Truncation drops the quasi-static deflection of the
discarded states and with it the flexible stability derivatives: on ``bwb_fem`` it moves
the pitch pole and misses the response by 80-1800 % at 26-34 states; use SPA there.

With ``w_max=None`` the classical gramians are used; then
``||G - G_r||_inf <= 2 sum(discarded HSV)`` holds (tested, and the implementation is
checked against python-control's ``balred``, SLICOT AB09AD).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from dzvload.aero.coupled import freqresp
from dzvload.errors import InputError, ModelError
from dzvload.models.statespace import Plant

#: The seed of the random draws inside :func:`band_matrix`'s matrix logarithm.
LOGM_SEED = 0


def band_matrix(a, w_max: float) -> np.ndarray:
    """``S = (1 / 2 pi) int_{-w}^{w} (j v I - A)^-1 dv = (j / 2 pi) log((A + j w I)(A - j w I)^-1)`` (real)."""
    import scipy.linalg

    n = a.shape[0]
    # M = (A + jwI)(A - jwI)^-1 by a solve, not an explicit inverse
    m = np.linalg.solve((a - 1j * w_max * np.eye(n)).T, (a + 1j * w_max * np.eye(n)).T).T
    # logm picks its square roots and Pade degree from randomized 1-norm estimates
    # (scipy.sparse.linalg.onenormest's random +-1 columns, from numpy's global generator): on the
    # packaged aircraft two draws give results that differ in the last digit (2.6e-16 of the
    # largest entry), which the balancing turns into two bases of the reduced model. A fixed
    # draw, the caller's generator state restored, makes the plant the same bytes in every process.
    state = np.random.get_state()
    np.random.seed(LOGM_SEED)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # logm's 1e-13 accuracy notes
            s = 1j / (2 * np.pi) * scipy.linalg.logm(m)
    finally:
        np.random.set_state(state)
    return s.real


def _psd_part(x: np.ndarray) -> np.ndarray:
    """``|X|``: the symmetric matrix with the absolute eigenvalues of ``X``."""
    lam, v = np.linalg.eigh(0.5 * (x + x.T))
    return (v * np.abs(lam)[None, :]) @ v.T


def gramians(a, b, c, w_max: float | None = None, stable: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Controllability and observability gramians of a stable system.

    With ``w_max`` [rad/s] they are limited to the band [0, w_max] (Gawronski & Juang
    1990, Int. J. Systems Sci. 21(2)): ``A P + P A^T + X = 0``, ``X = S B B^T + B B^T S^T``
    with :func:`band_matrix` ``S`` (equivalently ``P_w = S P + P S^T``), and the dual for ``Q``.
    ``stable=True`` replaces ``X`` by ``|X|`` in the controllability equation (positive
    semi-definite: balancing then preserves stability, Gugercin & Antoulas 2004, Int. J.
    Control 77(8)); the observability gramian stays band-limited.
    """
    import scipy.linalg

    bb, cc = b @ b.T, c.T @ c
    if w_max is not None:
        s = band_matrix(a, w_max)
        bb, cc = s @ bb + bb @ s.T, s.T @ cc + cc @ s
        if stable:
            bb = _psd_part(bb)
    p = scipy.linalg.solve_continuous_lyapunov(a, -bb)
    q = scipy.linalg.solve_continuous_lyapunov(a.T, -cc)
    return 0.5 * (p + p.T), 0.5 * (q + q.T)


def _sqrt_factor(g: np.ndarray) -> np.ndarray:
    """``L`` with ``L L^T = g`` from the eigenvalues above rounding (rank-truncated)."""
    lam, v = np.linalg.eigh(g)
    k = lam > max(lam[-1], 0.0) * g.shape[0] * np.finfo(float).eps
    return v[:, k] * np.sqrt(lam[k])[None, :]


def hankel_singular_values(a, b, c, w_max: float | None = None, stable: bool = False) -> np.ndarray:
    """(Band-limited) Hankel singular values, descending (see :func:`gramians`)."""
    p, q = gramians(a, b, c, w_max, stable)
    sv = np.linalg.svd(_sqrt_factor(q).T @ _sqrt_factor(p), compute_uv=False)
    return np.r_[np.sort(sv)[::-1], np.zeros(a.shape[0] - len(sv))]


def balanced_reduction(a, b, c, d, order: int, method: str = "spa", w_max: float | None = None):
    """Square-root balanced truncation or singular perturbation of a stable system.

    Parameters
    ----------
    a, b, c, d : arrays
        Stable continuous system.
    order : int
        Reduced order (1 .. n).
    method : {"spa", "truncate"}
        ``"spa"`` residualises the discarded balanced states (DC gain kept).
    w_max : float, optional
        Balance band-limited gramians on [0, w_max] rad/s (stability-preserving
        controllability side, see :func:`gramians`); full band when omitted, where
        ``||G - G_r||_inf <= 2 sum(discarded HSV)`` holds.

    Returns
    -------
    ar, br, cr, dr : arrays
        Reduced system, stable.
    hsv : array
        Hankel singular values of the gramians used, descending.
    """
    basis = BalancedBasis(a, b, c, d, method, w_max)
    return (*basis.reduced(order), basis.hsv)


class BalancedBasis:
    """The balancing of a stable system (:func:`balanced_reduction`), computed once for
    reductions to several orders (:meth:`reduced`)."""

    def __init__(self, a, b, c, d, method: str = "spa", w_max: float | None = None):
        import scipy.linalg

        if method not in ("spa", "truncate"):
            raise InputError("--method", method, "spa or truncate")
        roots = np.linalg.eigvals(a)
        if np.max(roots.real) >= 0:
            r = roots[np.argmax(roots.real)]
            raise ModelError("reduce", None, f"the elastic block is not stable: a root at {r.real:.3g} "
                             f"{'+-' if r.imag else '+'} {abs(r.imag):.4g}i 1/s (flutter or divergence at this q, "
                             "or the rational fit's extrapolation)")
        self.n, self.method, self.d = a.shape[0], method, d
        # diagonal similarity (exact powers of 2) against the bad scaling of modal/lag coordinates
        _, (sc, _) = scipy.linalg.matrix_balance(a, permute=False, separate=True)
        self.a, self.b, self.c = a / sc[:, None] * sc[None, :], b / sc[:, None], c * sc[None, :]
        p, q = gramians(self.a, self.b, self.c, w_max, stable=True)
        self.lc, self.lo = _sqrt_factor(p), _sqrt_factor(q)
        self.u, self.sv, self.vt = np.linalg.svd(self.lo.T @ self.lc, full_matrices=False)
        self.hsv = np.r_[self.sv, np.zeros(self.n - len(self.sv))]

    def reduced(self, order: int):
        """``(ar, br, cr, dr)`` of the reduced system of ``order`` states."""
        import scipy.linalg

        n, a_s, b_s, c_s, d, sv = self.n, self.a, self.b, self.c, self.d, self.sv
        if not 1 <= order <= n:
            raise InputError("--reduce", order, f"between 1 and {n} states for this block")
        if order > len(sv) or sv[order - 1] <= 0.0:
            raise ModelError("reduce", order, f"the block has only {int(np.sum(sv > 0))} states above rounding")
        s_half = 1.0 / np.sqrt(sv[:order])
        v1 = self.lc @ self.vt[:order].T * s_half[None, :]         # n x r, W1^T V1 = I
        w1 = self.lo @ self.u[:, :order] * s_half[None, :]
        if self.method == "truncate" or order == n:
            return w1.T @ a_s @ v1, w1.T @ b_s, c_s @ v1, d.copy()
        # SPA from the dominant subspaces: x = V1 z1 + V2 z2, V2 = null(W1^T), W2 ~ null(V1^T)
        v2 = scipy.linalg.null_space(w1.T)
        w2 = scipy.linalg.null_space(v1.T)
        w2 = np.linalg.solve(v2.T @ w2, w2.T)        # rows: W2^T with W2^T V2 = I, W2^T V1 = 0
        a11, a12, a21, a22 = w1.T @ a_s @ v1, w1.T @ a_s @ v2, w2 @ a_s @ v1, w2 @ a_s @ v2
        try:
            x = np.linalg.solve(a22, np.hstack([a21, w2 @ b_s]))
        except np.linalg.LinAlgError:
            raise ModelError("reduce", order, "the residualised balanced states are singular") from None
        xa, xb = x[:, :order], x[:, order:]
        c2 = c_s @ v2
        return a11 - a12 @ xa, w1.T @ b_s - a12 @ xb, c_s @ v1 - c2 @ xa, d - c2 @ xb


def residualise_fast(a, b, c, d, w_fast: float):
    """Singular perturbation of the modes faster than ``w_fast`` [rad/s or 1/s] (section 3.4).

    An ordered real Schur form ``A = Z T Z^T`` puts the eigenvalues with ``|lambda| <= w_fast``
    first; the Sylvester equation ``T11 X - X T22 + T12 = 0`` decouples the two blocks, and the
    fast block is residualised (``x_f' = 0``): ``A_r = T11``, ``B_r = B1 - X B2``, ``C_r = C1``,
    ``D_r = D - (C1 X + C2) T22^-1 B2`` (DC gain kept). Returns ``(a_r, b_r, c_r, d_r)``; the
    system itself when no mode is that fast.
    """
    import scipy.linalg

    n = a.shape[0]
    t, z, n_slow = scipy.linalg.schur(a, output="real", sort=lambda re, im: np.hypot(re, im) <= w_fast)
    if n_slow == n:
        return a, b, c, d
    t11, t12, t22 = t[:n_slow, :n_slow], t[:n_slow, n_slow:], t[n_slow:, n_slow:]
    x = scipy.linalg.solve_sylvester(t11, -t22, -t12)
    bt, ct = z.T @ b, c @ z
    b1, b2, c1, c2 = bt[:n_slow], bt[n_slow:], ct[:, :n_slow], ct[:, n_slow:]
    return t11, b1 - x @ b2, c1, d - (c1 @ x + c2) @ np.linalg.solve(t22, b2)


@dataclass
class Reduction:
    """Reduced model and what was discarded."""

    model: Plant
    hsv: np.ndarray           # (band-limited) Hankel singular values of the scaled elastic block
    bound: float              # 2 * sum of the discarded ones (an H-inf bound for the full band only)
    method: str


def port_scales(full: Plant, keep: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Peak gains from the elevator over ``w``: kept states, their rates, outputs.

    Zero gains (decoupled channels) are replaced by 1.
    """
    nk = len(keep)
    c_aug = np.vstack([full.C, np.eye(full.n_states)[keep]])
    g = freqresp(full.A, full.B, c_aug, np.zeros((c_aug.shape[0], full.B.shape[1])), w)[:, :, 0]
    g[:, :full.C.shape[0]] += full.D[:, 0]
    y_s = np.max(np.abs(g[:, :full.C.shape[0]]), axis=0)
    xk = np.max(np.abs(g[:, full.C.shape[0]:]), axis=0)
    dxk = np.max(np.abs(g[:, full.C.shape[0]:] * (1j * w[:, None])), axis=0)
    for arr in (y_s, xk, dxk):
        arr[arr <= 1e-300] = 1.0
    assert len(xk) == nk
    return xk, dxk, y_s


def reduce_keep(full: Plant, keep_names, n_states: int, method: str = "spa",
                w_band: tuple[float, float] = (0.1, 30.0), w_max: float | None = 45.0,
                w_fast: float | None = None, nearby: int = 0) -> Reduction:
    """Reduce the states not in ``keep_names`` to reach ``n_states`` in total (section 3.4).

    Parameters
    ----------
    full : Plant
        Full model.
    keep_names : sequence of str
        States kept unchanged (flight mechanics, lag states).
    n_states : int
        Total states of the reduced model (> number kept).
    method : {"spa", "truncate"}
    w_band : (float, float)
        Band [rad/s] for the port normalisation.
    w_max : float, optional
        Upper limit [rad/s] of the band-limited gramians (None: full band).
    w_fast : float, optional
        The reduced block's poles may be no faster than this [1/s]. When the balanced model
        of the asked order has faster ones, the nearest order within ``nearby`` states
        (``n_states + 1, n_states - 1, n_states + 2, ...``) without any is taken; when
        there is none, the fast poles of the asked order are residualised
        (:func:`residualise_fast`: one state fewer per pole). A residualised fast pole of a
        balanced model can carry a large quasi-static gain, and its lost lag then shows
        across the band (on the packaged aircraft up to a quarter of a wing-root load's peak),
        so another order is the better model.
    nearby : int
        How far from ``n_states`` to look for an order without fast poles.
    """
    keep = np.array([full.states.index(s) for s in keep_names], dtype=int)
    el = np.setdiff1d(np.arange(full.n_states), keep)
    r = n_states - len(keep)
    if r < 1 or r > len(el):
        raise InputError("--reduce", n_states, f"between {len(keep) + 1} and {full.n_states} states "
                         f"({len(keep)} flight-mechanics and lag states are kept)")
    w = np.geomspace(w_band[0], w_band[1], 60)
    s_xk, s_dxk, s_y = port_scales(full, keep, w)
    a, b, c, d = full.A, full.B, full.C, full.D
    a_kk, a_ke, a_ek, a_ee = a[np.ix_(keep, keep)], a[np.ix_(keep, el)], a[np.ix_(el, keep)], a[np.ix_(el, el)]
    b_k, b_e = b[keep], b[el]
    c_k, c_e = c[:, keep], c[:, el]
    ny = c.shape[0]
    b_t = np.hstack([b_e, a_ek * s_xk[None, :]])
    c_t = np.vstack([c_e / s_y[:, None], a_ke / s_dxk[:, None]])
    d_t = np.zeros((c_t.shape[0], b_t.shape[1]))
    basis = BalancedBasis(a_ee, b_t, c_t, d_t, method, w_max)
    hsv = basis.hsv
    ar, br, cr, dr = basis.reduced(r)
    if w_fast is not None and np.max(np.abs(np.linalg.eigvals(ar))) > w_fast:
        tries = [r + s * k for k in range(1, nearby + 1) for s in (1, -1) if 1 <= r + s * k <= len(el)]
        for rt in tries:
            try:
                cand = basis.reduced(rt)
            except ModelError:
                continue
            if np.max(np.abs(np.linalg.eigvals(cand[0]))) <= w_fast:
                ar, br, cr, dr, r = (*cand, rt)
                break
        else:
            ar, br, cr, dr = residualise_fast(ar, br, cr, dr, w_fast)
    n_bal = ar.shape[0]
    # unscale
    in_s = np.r_[1.0, 1.0 / s_xk]
    out_s = np.r_[s_y, s_dxk]
    br = br * in_s[None, :]
    cr = cr * out_s[:, None]
    dr = dr * out_s[:, None] * in_s[None, :]
    br_d, br_x = br[:, :1], br[:, 1:]
    cr_y, cr_k = cr[:ny], cr[ny:]
    dr_yd, dr_yx = dr[:ny, :1], dr[:ny, 1:]
    dr_kd, dr_kx = dr[ny:, :1], dr[ny:, 1:]
    a_red = np.block([[a_kk + dr_kx, cr_k], [br_x, ar]])
    b_red = np.vstack([b_k + dr_kd, br_d])
    c_red = np.hstack([c_k + dr_yx, cr_y])
    d_red = d + dr_yd
    # the block is stable by construction, its feedback loop with the kept states is not:
    # refuse a model whose unstable poles differ in number from the full model's
    n_unst_full = int(np.sum(np.linalg.eigvals(a).real > 0))
    ev = np.linalg.eigvals(a_red)
    if int(np.sum(ev.real > 0)) != n_unst_full:
        raise ModelError("reduce", n_states, f"the {method} model of this order has {int(np.sum(ev.real > 0))} "
                         f"unstable poles (largest real part {ev.real.max():.3g} 1/s), the full model "
                         f"{n_unst_full}; use another order or --method modal")
    names = tuple(full.states[i] for i in keep) + tuple(f"bal_{i + 1}" for i in range(n_bal))
    bound = 2.0 * float(np.sum(hsv[r:]))
    return Reduction(Plant(a_red, b_red, c_red, d_red, full.inputs, full.outputs, names, name=full.name), hsv, bound, method)


def response_error(full: Plant, red: Plant, w) -> dict[str, float]:
    """Per output: ``max_w |G_full - G_red| / max_w |G_full|`` from the first input."""
    gf = freqresp(full.A, full.B, full.C, full.D, w)[:, :, 0]
    gr = freqresp(red.A, red.B, red.C, red.D, w)[:, :, 0]
    peak = np.max(np.abs(gf), axis=0)
    err = np.max(np.abs(gf - gr), axis=0) / np.where(peak > 0, peak, 1.0)
    return {name: float(e) for name, e in zip(full.outputs, err)}


def reduce_modal(full: Plant, n_states: int) -> Reduction:
    """Singular perturbation of the highest elastic modes in modal coordinates (section 3.4).

    Keeps the flight-mechanics and lag states and the lowest elastic modes
    (``xi_j, xi_dot_j`` in the order of the in-vacuo frequencies) and residualises the
    others (``xi_j' = xi_dot_j' = 0``: their quasi-static deflection, DC gain kept). With
    ``x = [x_s; x_f]``: ``A_r = A_ss - A_sf A_ff^-1 A_fs``, ``B_r = B_s - A_sf A_ff^-1 B_f``,
    ``C_r = C_s - C_f A_ff^-1 A_fs``, ``D_r = D - C_f A_ff^-1 B_f``.

    Unlike the balanced reduction of the elastic block (:func:`reduce_keep`), whose reduced
    block is stable but whose reassembly with the kept states is not stability preserving
    in theory (checked there), this needs no gramians and is exact at DC.

    Parameters
    ----------
    full : Plant
        Full model with states ``xi_j, xi_dot_j`` (elastic) and the kept others.
    n_states : int
        Total states of the reduced model: the kept states plus an even number.
    """
    el = [s for s in full.states if s.startswith("xi_") and not s.startswith("xi_dot_")]
    kept = [s for s in full.states if not s.startswith("xi")]
    n_modes = (n_states - len(kept)) // 2
    if n_modes < 1 or n_modes > len(el) or len(kept) + 2 * n_modes != n_states:
        raise InputError("--reduce", n_states, f"the {len(kept)} flight-mechanics and lag states plus an even number "
                         f"of elastic states, between {len(kept) + 2} and {len(kept) + 2 * len(el)}")
    keep_modes = {f"xi_{j}" for j in range(1, n_modes + 1)} | {f"xi_dot_{j}" for j in range(1, n_modes + 1)}
    ks = [i for i, s in enumerate(full.states) if s in kept or s in keep_modes]
    fs = [i for i in range(full.n_states) if i not in ks]
    a, b, c, d = full.A, full.B, full.C, full.D
    try:
        x = np.linalg.solve(a[np.ix_(fs, fs)], np.hstack([a[np.ix_(fs, ks)], b[fs]]))
    except np.linalg.LinAlgError:
        raise ModelError("reduce", None, "the residualised elastic modes are singular (divergence at this q)") from None
    xa, xb = x[:, :len(ks)], x[:, len(ks):]
    ar = a[np.ix_(ks, ks)] - a[np.ix_(ks, fs)] @ xa
    br = b[ks] - a[np.ix_(ks, fs)] @ xb
    cr = c[:, ks] - c[:, fs] @ xa
    dr = d - c[:, fs] @ xb
    names = tuple(full.states[i] for i in ks)
    return Reduction(Plant(ar, br, cr, dr, full.inputs, full.outputs, names, name=full.name), np.zeros(0), float("nan"), "modal")
