"""Rational function approximation of GAFs: Roger and Karpel's minimum state (Eq. 10).

With the non-dimensional Laplace variable ``p = s b_ref / V`` (``p = ik`` on the
imaginary axis)::

    Q(p) ~ A0 + A1 p + A2 p^2 + D (p I - R)^-1 E p,      R = -diag(gamma)      (Eq. 10)

Roger's form has one lag matrix per root, ``sum_j A_{j+2} p / (p + gamma_j)``; it is the
minimum-state form with ``D = [A_3 .. A_{n+2}]`` and ``E`` a stack of identities.
Columns may be fitted without ``A1, A2`` (``derivative_cols=False``): the control
columns are fitted as ``A0 + lag terms`` so that the state space needs the deflection
only, not its rates (see :mod:`.coupled`). ``A0`` is fixed to ``Q(0)`` when ``k = 0`` is
among the data (exact steady aerodynamics); ``slope0`` fixes chosen columns' slope
``dQ/dp`` at ``p = 0`` too (exact quasi-steady derivatives of the rigid-body translations).

Karpel's minimum-state fit (Karpel 1982, J. Aircraft 19(3); Tiffany & Adams 1988, NASA
TP-2776) alternates two linear least-squares problems, for ``E`` with ``D`` fixed and for
``D`` with ``E`` fixed. ``A1, A2`` are projected out of both, and because all entries share
the same basis functions of ``k`` the normal equations are Hadamard products, so one
iteration costs a few small matrix products.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dzvload.errors import InputError, ModelError


@dataclass
class RationalApprox:
    """Fitted rational approximation of a GAF matrix (Eq. 10).

    Attributes
    ----------
    lags : array (n_lag,)
        Lag roots gamma_j > 0 (non-dimensional, in units of k).
    a0, a1, a2 : arrays (n_rows, n_cols)
        Steady, damping and apparent-mass terms (zero in columns without derivatives).
    d : array (n_rows, n_lag)
    e : array (n_lag, n_cols)
    derivative_cols : bool array (n_cols,)
        Columns fitted with ``A1, A2``.
    kind : str
        ``"minimum-state"`` or ``"roger"``.
    """

    lags: np.ndarray
    a0: np.ndarray
    a1: np.ndarray
    a2: np.ndarray
    d: np.ndarray
    e: np.ndarray
    derivative_cols: np.ndarray
    kind: str = "minimum-state"

    @property
    def n_lag(self) -> int:
        return len(self.lags)

    def evaluate(self, ks) -> np.ndarray:
        """Approximation at reduced frequencies ``ks``: complex array (n_k, n_rows, n_cols)."""
        p = 1j * np.asarray(ks, float)
        lagf = p[:, None] / (p[:, None] + self.lags[None, :])
        out = (self.a0[None] + p[:, None, None] * self.a1[None] + (p * p)[:, None, None] * self.a2[None]
               + _lag_part(self.d, lagf, self.e))
        return out

    def restrict(self, rows, cols) -> "RationalApprox":
        """The approximation of the sub-matrix ``Q[rows][:, cols]``: the same terms, lag
        states that no kept column drives dropped (Eq. 10 holds entry by entry)."""
        rows, cols = np.asarray(rows, int), np.asarray(cols, int)
        e = self.e[:, cols]
        live = np.any(e != 0.0, axis=1)
        return RationalApprox(self.lags[live], self.a0[np.ix_(rows, cols)], self.a1[np.ix_(rows, cols)],
                              self.a2[np.ix_(rows, cols)], self.d[np.ix_(rows, np.flatnonzero(live))], e[live],
                              self.derivative_cols[cols], self.kind)

    def evaluate_s(self, s, b_ref: float, speed: float) -> np.ndarray:
        """Approximation at Laplace values ``s`` [rad/s] (any complex), ``p = s b_ref / V``."""
        p = np.asarray(s, complex) * b_ref / speed
        lagf = p[:, None] / (p[:, None] + self.lags[None, :])
        return (self.a0[None] + p[:, None, None] * self.a1[None] + (p * p)[:, None, None] * self.a2[None]
                + _lag_part(self.d, lagf, self.e))


def _lag_part(d: np.ndarray, lag: np.ndarray, e: np.ndarray) -> np.ndarray:
    """``D diag(lag_k) E`` for every sample k: (n_k, n_rows, n_cols), as matrix products."""
    return (lag[:, None, :] * d[None, :, :]) @ e


def default_lags(k_max: float, n_lag: int) -> np.ndarray:
    """Lag roots spread over the fitted range: gamma_j = 1.7 k_max (j / (n + 1))^2 (Tiffany & Adams 1988)."""
    if n_lag < 1:
        raise InputError("rfa.n_lag", n_lag, "at least one lag root")
    if k_max <= 0:
        raise InputError("rfa.k_max", k_max, "must be > 0")
    j = np.arange(1, n_lag + 1)
    return 1.7 * k_max * (j / (n_lag + 1.0)) ** 2


def relative_weights(ks, k_floor: float, w_min: float = 0.0) -> np.ndarray:
    """Least-squares weights ``clip(k_floor / k, w_min, 1)`` of the reduced frequencies ``ks``.

    Unsteady GAFs grow with k (the apparent mass like k^2), so an unweighted fit spends
    its accuracy on the largest k and leaves the low ones, where the flight mechanics
    live, to a fraction of a per cent of the largest entries. These weights fit the k
    above ``k_floor`` to about the same relative accuracy, weigh the k below it alike,
    and give no k less than ``w_min``: the largest k hold the fit's high-frequency limit
    (the apparent mass), which structural modes far above the tabulated range feel.
    """
    ks = np.asarray(ks, float)
    if not k_floor > 0:
        raise InputError("rfa.weight_k_floor", k_floor, "must be > 0")
    if not 0.0 <= w_min <= 1.0:
        raise InputError("rfa.weight_min", w_min, "from 0 to 1")
    return np.clip(k_floor / np.maximum(ks, 1e-300), w_min, 1.0)


def rigid_body_weights(ks, k_floor: float, w_min: float = 0.0) -> np.ndarray:
    """Weights of the rigid-body columns (Tx, Tz, Ry) in Roger's fit: :func:`relative_weights`
    times ``min(1, k_floor / k)``.

    Beyond its value at k = 0 (exact in the fit), a rigid-body column grows like k: a
    translation acts through its velocity only (``Q = ik S(k)``,
    :func:`dzvload.aero.gafs.quasi_steady_slopes`), and the pitch column's change from its
    steady value is its pitch-rate damping. Weighed like the elastic columns, the small k,
    where these hold the flight-mechanics derivatives, are fitted to a fraction of their
    size; the further factor fits them to about the same relative accuracy at every k below
    ``k_floor``. On an aircraft near neutral static stability (the doublet lattice's BWB)
    a fraction of a per cent of error there became tens of per cent of the low-frequency
    response of its loads. The largest k then weigh little in these columns, and a
    balanced reduction of the state space may find no order without fast poles (the strip
    model's BWB, mass cases 1-3): hence ``rfa.rigid_body_weights`` is off by default.
    """
    ks = np.asarray(ks, float)
    return relative_weights(ks, k_floor, w_min) * np.minimum(1.0, k_floor / np.maximum(ks, 1e-300))


# ----------------------------------------------------------------------------- helpers
def _stack(z: np.ndarray) -> np.ndarray:
    """Complex (n_k, ...) -> real (2 n_k, ...): real parts then imaginary parts."""
    return np.concatenate([z.real, z.imag], axis=0)


def _check(ks, q) -> tuple[np.ndarray, np.ndarray, bool]:
    ks = np.asarray(ks, float)
    q = np.asarray(q, complex)
    if q.ndim != 3 or q.shape[0] != len(ks):
        raise InputError("gaf", q.shape, "GAF data have shape (n_k, n_rows, n_cols) matching the k list")
    if np.any(ks < 0) or len(np.unique(ks)) != len(ks):
        raise InputError("rfa.k", ks.tolist(), "distinct reduced frequencies >= 0")
    if not np.all(np.isfinite(q)):
        raise ModelError("gaf", None, "GAF data contain NaN or inf")
    return ks, q, bool(np.any(ks == 0.0))


class _Problem:
    """Shared bases and projectors of one fit, per column group.

    Groups: ``"d"`` columns with ``A1, A2`` (free slope), ``"s"`` columns with ``A1, A2``
    whose slope at ``p = 0`` is fixed (``A1 = S0 - D R0^-1 E`` eliminated, see
    :func:`minimum_state_fit`), ``"c"`` columns without ``A1, A2``; each group keyed
    ``(kind, rigid)``, its columns those of ``rigid_cols`` (weighed by ``rigid_weights``) or the
    others (weighed by ``weights``).
    """

    def __init__(self, ks, q, lags, derivative_cols, slope0=None, weights=None, rigid_weights=None, rigid_cols=None):
        self.ks, self.q, self.fixed_a0 = _check(ks, q)
        self.wt = None if weights is None else np.tile(np.asarray(weights, float), 2)
        self.wt_r = self.wt if rigid_weights is None else np.tile(np.asarray(rigid_weights, float), 2)
        n_k, n_r, n_c = self.q.shape
        rigid = np.zeros(n_c, bool)
        if rigid_cols is not None:
            rigid[np.asarray(rigid_cols, int)] = True
        self.lags = np.asarray(lags, float)
        if np.any(self.lags <= 0):
            raise InputError("rfa.lags", self.lags.tolist(), "lag roots are > 0")
        dc = np.ones(n_c, bool) if derivative_cols is None else np.asarray(derivative_cols, bool)
        if dc.shape != (n_c,):
            raise InputError("rfa.derivative_cols", dc.shape, f"one flag per column ({n_c})")
        self.dc = dc
        self.slope0, sc = _check_slope(slope0, n_r, n_c, dc)
        self.sc = sc
        p = 1j * self.ks
        if self.fixed_a0:
            i0 = int(np.flatnonzero(self.ks == 0.0)[0])
            self.a0 = self.q[i0].real.copy()
        else:
            self.a0 = None
        self.resid = self.q - (self.a0[None] if self.fixed_a0 else 0.0)
        if np.any(sc):
            self.resid[:, :, sc] -= p[:, None, None] * self.slope0[None][:, :, sc]
        lag_f = p[:, None] / (p[:, None] + self.lags[None, :])
        lag_s = lag_f - p[:, None] / self.lags[None, :]          # p/(p+g) - p/g: zero slope at 0
        kinds = {"d": dc & ~sc, "s": sc, "c": ~dc}
        masks = {(g, r): m & (rigid if r else ~rigid) for g, m in kinds.items() for r in (False, True)}
        self.groups = [(key, np.flatnonzero(m)) for key, m in masks.items() if np.any(m)]
        self.lmat, self.bases, self.proj = {}, {}, {}
        for g, _ in self.groups:
            cols = [] if self.fixed_a0 else [np.ones_like(p)]
            cols += {"d": [p, p * p], "s": [p * p], "c": []}[g[0]]
            self.bases[g] = self._w(_stack(np.column_stack(cols)), g) if cols else np.zeros((2 * n_k, 0))
            self.proj[g] = self._projector(self.bases[g])
            self.lmat[g] = self._w(_stack(lag_s if g[0] == "s" else lag_f), g)   # (2nk, nlag)
        self.rs = _stack(self.resid)  # (2nk, nr, nc), each group's columns with its weights
        for g, cols in self.groups:
            self.rs[:, :, cols] = self._w(self.rs[:, :, cols], g)
        # H_g = L_g^T P_g R  (nlag, nr, ncols in group)
        self.h = {g: (self.lmat[g].T @ (self.proj[g] @ self.rs[:, :, cols].reshape(2 * n_k, -1))).reshape(
                      len(self.lags), n_r, len(cols))
                  for g, cols in self.groups}
        self.lpl = {g: self.lmat[g].T @ self.proj[g] @ self.lmat[g] for g, _ in self.groups}

    def _w(self, z, group: tuple[str, bool]):
        wt = self.wt_r if group[1] else self.wt
        if wt is None:
            return z
        return z * wt.reshape((-1,) + (1,) * (z.ndim - 1))

    @staticmethod
    def _projector(basis: np.ndarray) -> np.ndarray:
        n = basis.shape[0]
        if basis.shape[1] == 0:
            return np.eye(n)
        qb, _ = np.linalg.qr(basis)
        return np.eye(n) - qb @ qb.T

    def lag_stack(self, d: np.ndarray, e: np.ndarray) -> np.ndarray:
        """Stacked lag part ``D L_g E`` per column (real (2 n_k, n_r, n_c)) with each group's lag functions."""
        out = np.zeros_like(self.rs)
        for g, cols in self.groups:
            out[:, :, cols] = _lag_part(d, self.lmat[g], e[:, cols])
        return out

    def coefficients(self, d: np.ndarray, e: np.ndarray, lags: np.ndarray | None = None):
        """A0 (if free), A1, A2 by least squares on the residual after the lag part ``D, E``.

        ``lags`` (default the problem's) are the roots belonging to the columns of ``D``
        (Roger's form repeats them per column).
        """
        lags = self.lags if lags is None else np.asarray(lags, float)
        n_k, n_r, n_c = self.q.shape
        a0 = np.zeros((n_r, n_c)) if self.a0 is None else self.a0.copy()
        a1 = np.zeros((n_r, n_c))
        a2 = np.zeros((n_r, n_c))
        p = 1j * self.ks
        lag_f = p[:, None] / (p[:, None] + lags[None, :])
        lag_s = lag_f - p[:, None] / lags[None, :]
        for g, cols in self.groups:
            lagpart = _lag_part(d, lag_s if g[0] == "s" else lag_f, e[:, cols])
            r = self.rs[:, :, cols] - self._w(_stack(lagpart), g)
            b = self.bases[g]
            if b.shape[1]:
                coef, *_ = np.linalg.lstsq(b, r.reshape(2 * n_k, -1), rcond=None)
                coef = coef.reshape(b.shape[1], n_r, len(cols))
                i = 0
                if self.a0 is None:
                    a0[:, cols] = coef[0]
                    i = 1
                if g[0] == "d":
                    a1[:, cols] = coef[i]
                    a2[:, cols] = coef[i + 1]
                elif g[0] == "s":
                    a2[:, cols] = coef[i]
            if g[0] == "s":
                a1[:, cols] = self.slope0[:, cols] - d @ (e[:, cols] / lags[:, None])
        return a0, a1, a2


def _check_slope(slope0, n_r: int, n_c: int, dc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Validate ``slope0`` (n_rows, n_cols; NaN = free column); returns it and the fixed-column mask."""
    if slope0 is None:
        return np.full((n_r, n_c), np.nan), np.zeros(n_c, bool)
    s0 = np.asarray(slope0, float)
    if s0.shape != (n_r, n_c):
        raise InputError("rfa.slope0", s0.shape, f"one slope per GAF entry ({n_r}, {n_c}), NaN where free")
    fixed = ~np.isnan(s0)
    sc = np.all(fixed, axis=0)
    if np.any(fixed[:, ~sc]):
        raise InputError("rfa.slope0", "partly NaN column", "a column's slopes are all given or all NaN")
    if np.any(sc & ~dc):
        raise InputError("rfa.slope0", np.flatnonzero(sc & ~dc).tolist(),
                         "slopes can be fixed only in columns fitted with A1, A2")
    if not np.all(np.isfinite(s0[:, sc])):
        raise InputError("rfa.slope0", "inf", "finite slopes")
    return s0, sc


def roger_fit(ks, q, lags, derivative_cols=None, slope0=None, weights=None, rigid_weights=None,
              rigid_cols=None) -> RationalApprox:
    """Roger's approximation, linear least squares entry by entry (Eq. 10, Roger form).

    Parameters
    ----------
    ks : array (n_k,)
        Reduced frequencies [-]; include 0 to fix ``A0 = Q(0)``.
    q : complex array (n_k, n_rows, n_cols)
        GAF data.
    lags : array (n_lag,)
        Lag roots gamma_j > 0 [-].
    derivative_cols : bool array (n_cols,), optional
        Columns with ``A1, A2`` terms (default all).
    slope0 : array (n_rows, n_cols), optional
        Slopes ``dQ/dp`` at ``p = 0`` to match exactly, NaN in free columns (see
        :func:`minimum_state_fit`).
    weights : array (n_k,), optional
        Weight of each reduced frequency in the least squares (real and imaginary parts
        alike; :func:`relative_weights`); default all 1. The same for every row, so the
        fit of a column stays one linear operator on the data.
    rigid_weights : array (n_k,), optional
        Weights of the columns ``rigid_cols`` (the rigid-body modes) in place of ``weights``
        (:func:`rigid_body_weights`).
    rigid_cols : sequence of int, optional
        Those columns.

    Returns
    -------
    RationalApprox
        ``kind="roger"``; ``d`` is ``[A_3 .. A_{n+2}]`` (n_rows, n_lag n_cols) and ``e`` the
        matching stack of identities, ``lags`` repeated per column.
    """
    pr = _Problem(ks, q, lags, derivative_cols, slope0, weights, rigid_weights, rigid_cols)
    n_k, n_r, n_c = pr.q.shape
    nl = len(pr.lags)
    alag = np.zeros((nl, n_r, n_c))
    for f, cols in pr.groups:
        b = np.column_stack([pr.bases[f], pr.lmat[f]])
        coef, *_ = np.linalg.lstsq(b, pr.rs[:, :, cols].reshape(2 * n_k, -1), rcond=None)
        coef = coef.reshape(b.shape[1], n_r, len(cols))
        alag[:, :, cols] = coef[pr.bases[f].shape[1]:]
    d = np.concatenate([alag[j] for j in range(nl)], axis=1)  # (nr, nl*nc)
    e = np.vstack([np.eye(n_c)] * nl)
    lags_rep = np.repeat(pr.lags, n_c)
    a0, a1, a2 = pr.coefficients(d, e, lags_rep)
    return RationalApprox(lags_rep, a0, a1, a2, d, e, pr.dc.copy(), kind="roger")


def residual_scales(resid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Row and column weights ``1/sqrt(max |residual|)`` of a tabulated GAF (a floor keeps them finite)."""
    s = np.max(np.abs(resid), axis=0)
    floor = 1e-12 * max(float(s.max()), 1e-300)
    r = 1.0 / np.sqrt(np.max(s, axis=1) + floor)
    c = 1.0 / np.sqrt(np.max(s, axis=0) + floor)
    return r, c


def minimum_state_fit(ks, q, lags, derivative_cols=None, n_iter: int = 200, tol: float = 1e-9,
                      slope0=None) -> RationalApprox:
    """Karpel's minimum-state approximation (Eq. 10) by alternating least squares.

    Parameters
    ----------
    ks, q, lags, derivative_cols
        As for :func:`roger_fit`; one lag state per root, shared by all columns.
    slope0 : array (n_rows, n_cols), optional
        Quasi-steady slopes ``dQ/dp`` at ``p = 0`` to match exactly (NaN in free columns;
        only columns with ``A1, A2``). Eq. 10 has the slope ``A1 + D R0^-1 E`` at ``p = 0``
        (``R0 = diag(gamma)``); a fixed slope eliminates ``A1 = S0 - D R0^-1 E`` and leaves
        the lag functions ``p/(p + gamma) - p/gamma`` and ``A2`` to fit the rest (the
        equality constraints of Tiffany & Adams 1988). The rigid-body translation columns
        need it: a least-squares fit weighted by the largest magnitudes leaves their
        slope (the quasi-steady ``Z_w, M_w`` and the lift tilt) free near ``k = 0``, and
        the rigid-body states of Eq. 13 then feel a spurious force proportional to the
        attitude ``theta`` (see :mod:`.coupled`).
    n_iter : int
        Maximum number of D/E iterations.
    tol : float
        Stop when the relative decrease of the weighted fit error is below ``tol``.

    Returns
    -------
    RationalApprox
        ``kind="minimum-state"``. Entries are weighted by separable row/column scales
        (``1/sqrt`` of their largest unsteady magnitude), so small entries are fitted too.
    """
    ks, q, _ = _check(ks, q)
    lags = np.asarray(lags, float)
    pr0 = _Problem(ks, q, lags, derivative_cols)
    rw, cw = residual_scales(pr0.resid)
    qs = q * rw[None, :, None] * cw[None, None, :]
    s0s = None if slope0 is None else np.asarray(slope0, float) * rw[:, None] * cw[None, :]
    pr = _Problem(ks, qs, lags, derivative_cols, s0s)
    n_k, n_r, n_c = qs.shape
    nl = len(lags)
    # start from Roger's lag matrices: D_j = leading left singular vector of A_{j+2}
    rog = roger_fit(ks, qs, lags, derivative_cols, s0s)
    d = np.zeros((n_r, nl))
    for j in range(nl):
        u, sv, _ = np.linalg.svd(rog.d[:, j * n_c:(j + 1) * n_c], full_matrices=False)
        d[:, j] = u[:, 0] if sv[0] > 0 else 1.0 / np.sqrt(n_r)
    e = np.zeros((nl, n_c))
    prev = np.inf
    for _ in range(n_iter):
        # E step
        dtd = d.T @ d
        for f, cols in pr.groups:
            n_mat = dtd * pr.lpl[f]
            rhs = np.einsum("ij,jic->jc", d, pr.h[f])
            e[:, cols] = np.linalg.lstsq(n_mat, rhs, rcond=None)[0]
        # D step
        n_mat = sum((e[:, cols] @ e[:, cols].T) * pr.lpl[f] for f, cols in pr.groups)
        rhs = sum(np.einsum("jc,jic->ij", e[:, cols], pr.h[f]) for f, cols in pr.groups)
        d = np.linalg.lstsq(n_mat, rhs.T, rcond=None)[0].T
        norm = np.linalg.norm(d, axis=0)
        norm[norm == 0] = 1.0
        d /= norm
        e *= norm[:, None]
        # projected error
        err = 0.0
        lag = pr.lag_stack(d, e)
        for f, cols in pr.groups:
            err += float(np.sum((pr.proj[f] @ (pr.rs[:, :, cols] - lag[:, :, cols]).reshape(2 * n_k, -1)) ** 2))
        if prev - err <= tol * max(prev, 1e-300):
            break
        prev = err
    # unscale
    d_u = d / rw[:, None]
    e_u = e / cw[None, :]
    pr_u = _Problem(ks, q, lags, derivative_cols, slope0)
    a0, a1, a2 = pr_u.coefficients(d_u, e_u)
    return RationalApprox(lags.copy(), a0, a1, a2, d_u, e_u, pr_u.dc.copy(), kind="minimum-state")


def fit_rows(approx: RationalApprox, ks, q_rows, slope0=None) -> RationalApprox:
    """Extra rows (e.g. cut loads) with the lag roots and ``E`` of ``approx`` kept.

    For every new row, ``D`` and ``A1, A2`` follow from one linear least-squares problem
    (the D step of the minimum-state fit), so the new outputs share the lag states.

    Parameters
    ----------
    approx : RationalApprox
        A fit of the GAF matrix whose columns ``q_rows`` share.
    ks : array (n_k,)
    q_rows : complex array (n_k, n_new, n_cols)
    slope0 : array (n_new, n_cols), optional
        Slopes at ``p = 0`` of the new rows to match exactly (NaN in free columns).

    Returns
    -------
    RationalApprox
        Same ``lags``, ``e``; new ``a0, a1, a2, d`` for the new rows.
    """
    pr = _Problem(ks, q_rows, approx.lags, approx.derivative_cols, slope0)
    e = approx.e
    if e.shape[1] != q_rows.shape[2]:
        raise InputError("fit_rows", q_rows.shape, f"the rows need {e.shape[1]} columns")
    n_mat = sum((e[:, cols] @ e[:, cols].T) * pr.lpl[f] for f, cols in pr.groups)
    rhs = sum(np.einsum("jc,jic->ij", e[:, cols], pr.h[f]) for f, cols in pr.groups)
    d = np.linalg.lstsq(n_mat, rhs.T, rcond=None)[0].T
    a0, a1, a2 = pr.coefficients(d, e)
    return RationalApprox(approx.lags.copy(), a0, a1, a2, d, e.copy(), approx.derivative_cols.copy(), approx.kind)


@dataclass(frozen=True)
class FitError:
    """Fit errors: per entry ``max_k |Q - Q~| / max(max_k |Q|, floor)`` and total Frobenius ratio."""

    per_entry: np.ndarray
    total: float
    worst: float


def fit_error(approx: RationalApprox, ks, q, floor_fraction: float = 1e-3) -> FitError:
    """Relative fit errors of ``approx`` against the data ``q`` (n_k, n_rows, n_cols).

    Entries whose largest magnitude is below ``floor_fraction`` of the matrix's largest
    entry are measured against that floor (so that numerically zero entries do not
    dominate ``worst``).
    """
    ks, q, _ = _check(ks, q)
    diff = approx.evaluate(ks) - q
    mag = np.max(np.abs(q), axis=0)
    floor = floor_fraction * float(mag.max()) if mag.size else 0.0
    per = np.max(np.abs(diff), axis=0) / np.maximum(mag, max(floor, 1e-300))
    total = float(np.linalg.norm(diff) / max(np.linalg.norm(q), 1e-300))
    return FitError(per, total, float(per.max()))
