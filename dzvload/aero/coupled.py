"""Coupled rigid/elastic equations of motion in state space (Eq. 11-16).

Generalised coordinates ``eta = [Tx, Tz, Ry, xi]`` (rigid modes about the CG, then
elastic modes). With the minimum-state RFA (Eq. 10, ``p = s b / V``)::

    Mbar = M_s - q (b/V)^2 A2,  Bbar = B_s - q (b/V) A1,  Kbar = K_s - q A0         (Eq. 11)
    Mbar eta'' + Bbar eta' + Kbar eta = q D x_a + q A0c delta
    x_a' = (V/b) R x_a + E_h eta' + E_c delta'                                       (Eq. 12)

The control columns are fitted without A1, A2 (see :mod:`.rfa`), so the elevator rate
enters only the lag equation; the shift ``x~_a = x_a - E_c delta`` removes it exactly:
``x~_a' = (V/b) R x~_a + (V/b) R E_c delta + E_h eta'`` and ``D x_a = D x~_a + D E_c delta``.
Hence the plant needs the deflection only.

The rigid coordinates become flight-dynamic states by Eq. 13
(``x = -Tx, u = -Tx', h = Tz, w = V Ry - Tz', theta = Ry, q = Ry'``); the state vector
is ordered as Eq. 15, ``[x, u, h, w, theta, q, xi, xi', x_a]``. ``x`` and ``h`` do not
feed back into anything (no aerodynamic force depends on a position) and no output
reads them, so the plant drops them unless asked (``keep_positions=True``).

Outputs (Eq. 16): ``alpha = w / V``, ``q``, ``theta``; accelerations from
``C_vel (A x + B u)`` at the sensor grids (incremental, up positive); ``eta_z_law``
(Eq. 17; the half model is symmetric, so the left and right tips are equal); wing-root
loads by force summation: aerodynamic loads of the grids outboard of the cut (their
own RFA rows, sharing the lag states) plus the d'Alembert forces ``-R M Phi eta''``.

The cut-load rows must be fitted *consistently* with the modal rows
(:func:`fit_output_rows`): the same lag roots, ``E`` and the same column weights as the
minimum-state fit. The least-squares fit of a row is then linear in the row's data, so the
fitted loads are the resultant of the same fitted nodal forces whose projection drives the
modes, and force summation equals the mode-acceleration recovery of the model's own
motion (to rounding). An unweighted refit of the load rows (``rfa.fit_rows`` alone)
breaks that equilibrium by the difference of the two fits' errors: 10 % of the peak
root bending moment of the packaged BWB (mass case 4), more with other fits.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from dzvload.aero.rfa import RationalApprox
from dzvload.errors import ModelError
from dzvload.models.statespace import Plant

OUTPUT_NAMES = ("alpha", "q", "theta", "nz_cg", "nz_tip_left", "nz_tip_right", "eta_z_law",
                "Fx", "Fy", "Fz", "Mx", "My", "Mz")
FM_NAMES = ("x", "u", "h", "w", "theta", "q")


def freqresp(a, b, c, d, w) -> np.ndarray:
    """G(jw) = C (jw I - A)^-1 B + D, shape (n_w, p, m).

    Diagonalises A once (modal form) when its eigenvectors are well conditioned, else, and
    for every system over :data:`dzvload.models.statespace.SCHUR_STATES` states (a Roger
    fit's repeated lag roots leave its eigenvectors useless), one Schur decomposition and a
    triangular solve per frequency (:func:`dzvload.models.statespace.freqresp_schur`).
    """
    import scipy.linalg

    from dzvload.models.statespace import SCHUR_STATES, freqresp_schur

    w = np.asarray(w, float)
    if a.shape[0] > SCHUR_STATES:
        return freqresp_schur(a, b, c, d, w)
    lam, v = scipy.linalg.eig(a)
    if np.linalg.cond(v) < 1e8:
        cv = c @ v
        vb = np.linalg.solve(v, b)
        return np.einsum("pi,ki,im->kpm", cv, 1.0 / (1j * w[:, None] - lam[None, :]), vb) + d[None]
    return freqresp_schur(a, b, c, d, w)


def eq13_transform(speed: float) -> np.ndarray:
    """Eq. 13: ``[x, u, h, w, theta, q] = T [Tx, Tz, Ry, Tx', Tz', Ry']``."""
    v = speed
    return np.array([[-1, 0, 0, 0, 0, 0],
                     [0, 0, 0, -1, 0, 0],
                     [0, 1, 0, 0, 0, 0],
                     [0, 0, v, 0, -1, 0],
                     [0, 0, 1, 0, 0, 0],
                     [0, 0, 0, 0, 0, 1]], dtype=float)


def modal_state_space(mass, damping, stiffness, fit: RationalApprox, q: float, speed: float, b_ref: float):
    """Aeroelastic state space in modal coordinates ``[eta, eta', x~_a]`` (Eq. 11-12).

    Parameters
    ----------
    mass, damping, stiffness : arrays (n,)
        Generalised structural mass [kg], damping [N s/m], stiffness [N/m].
    fit : RationalApprox
        Rows: the n modes; columns: the n modes then one control column (no A1, A2).
    q : float
        Dynamic pressure [Pa].
    speed : float
        Airspeed V [m/s].
    b_ref : float
        Reference semichord [m].

    Returns
    -------
    A, B : arrays
        ``x' = A x + B delta``.
    acc_a, acc_b : arrays
        Rows giving ``eta'' = acc_a x + acc_b delta``.
    """
    n = len(mass)
    if fit.a0.shape != (n, n + 1):
        raise ModelError("rfa", fit.a0.shape, f"expected GAF rows {n} and columns {n + 1}")
    t = b_ref / speed
    mbar = np.diag(mass) - q * t * t * fit.a2[:, :n]
    bbar = np.diag(damping) - q * t * fit.a1[:, :n]
    kbar = np.diag(stiffness) - q * fit.a0[:, :n]
    try:
        minv = np.linalg.inv(mbar)
    except np.linalg.LinAlgError:
        raise ModelError("rfa", None, "singular aeroelastic mass matrix") from None
    nl = fit.n_lag
    r = -np.diag(fit.lags)
    eh, ec = fit.e[:, :n], fit.e[:, n]
    acc_a = np.hstack([-minv @ kbar, -minv @ bbar, q * minv @ fit.d])
    acc_b = (q * minv @ (fit.a0[:, n] + fit.d @ ec))[:, None]
    a = np.zeros((2 * n + nl, 2 * n + nl))
    a[:n, n:2 * n] = np.eye(n)
    a[n:2 * n] = acc_a
    a[2 * n:, n:2 * n] = eh
    a[2 * n:, 2 * n:] = r / t
    b = np.zeros((2 * n + nl, 1))
    b[n:2 * n] = acc_b
    b[2 * n:, 0] = (r @ ec) / t
    return a, b, acc_a, acc_b


def fit_output_rows(fit: RationalApprox, ks, q_modal, q_rows, slope_modal=None, slope_rows=None,
                    check_tol: float = 1e-6) -> RationalApprox:
    """Rows of extra aerodynamic outputs (cut loads, Eq. 16) fitted consistently with ``fit`` (Eq. 10).

    Force summation adds the aerodynamic loads of the outboard grids, ``R_o F(p)``, to the
    d'Alembert forces of the modes that ``Phi^T F(p)`` drives. Both must be approximations
    of the *same* nodal forces, or the model's loads are not in equilibrium with its
    motion. The least-squares problem for the ``D`` (and ``A1, A2``) of one row, with the
    lags and ``E`` of ``fit`` fixed, is linear in that row's data; with the column weights
    of the minimum-state fit (:func:`dzvload.aero.rfa.minimum_state_fit` weights column
    ``c`` by ``1/sqrt(max |Q_c - Q_c(0)|)``) it reproduces the modal rows of ``fit``, so
    the fitted load rows are the resultant of the fitted nodal forces. ``rfa.fit_rows``
    alone weights all columns equally and is consistent only for Roger's fit (whose
    columns are independent).

    Parameters
    ----------
    fit : RationalApprox
        The GAF fit (rows = modes, columns = modes + controls).
    ks : array (n_k,)
        Reduced frequencies of the data [-].
    q_modal : complex array (n_k, n_modes, n_cols)
        The data ``fit`` was fitted to (gives the column weights and the self-check).
    q_rows : complex array (n_k, n_new, n_cols)
        Data of the new rows.
    slope_modal, slope_rows : arrays, optional
        Slopes at ``p = 0`` fixed in the fit of ``q_modal`` and to fix in the new rows
        (NaN in free columns), as given to the GAF fit.
    check_tol : float
        The modal rows are refitted the same way; their values at ``ks`` must match
        ``fit``'s to this relative tolerance (else ModelError; :func:`consistent_fit`
        replaces the modal rows instead).

    Returns
    -------
    RationalApprox
        Same ``lags`` and ``e`` as ``fit``; ``a0, a1, a2, d`` of the new rows.
    """
    modal, rows = consistent_fit(fit, ks, q_modal, q_rows, slope_modal, slope_rows, check_tol=check_tol)
    if modal is not fit:
        raise ModelError("rfa", _value_deviation(modal, fit, ks), "the load rows cannot be fitted consistently "
                         "with the GAF fit (its modal rows are not reproduced by the weighted row fit)")
    return rows


def _value_deviation(a: RationalApprox, b: RationalApprox, ks) -> float:
    """``max |a(ik) - b(ik)| / max |b(ik)|`` over the reduced frequencies ``ks``."""
    va, vb = a.evaluate(ks), b.evaluate(ks)
    return float(np.max(np.abs(va - vb)) / max(float(np.max(np.abs(vb))), 1e-300))


def consistent_fit(fit: RationalApprox, ks, q_modal, q_rows, slope_modal=None, slope_rows=None,
                   check_tol: float = 1e-6) -> tuple[RationalApprox, RationalApprox]:
    """The GAF fit and the rows of extra outputs, fitted by one linear operator (Eq. 10, 16).

    The modal rows are refitted the way the load rows are (the lags, ``E`` and column
    weights of ``fit``, see :func:`fit_output_rows`). When the refit reproduces ``fit``'s
    values at the data's reduced frequencies to ``check_tol`` (relative), ``fit`` is kept;
    otherwise (an ill-conditioned row problem, a Roger fit with many lags, where least
    squares has many near-equal solutions) the refitted modal rows replace it, so that the
    loads are the resultant of the same fitted nodal forces that drive the modes.
    Returns ``(modal_fit, row_fit)``.
    """
    from dzvload.aero import rfa

    ks = np.asarray(ks, float)
    q_modal = np.asarray(q_modal, complex)
    i0 = np.flatnonzero(ks == 0.0)
    resid = q_modal - (q_modal[int(i0[0])].real[None] if len(i0) else 0.0)
    _, cw = rfa.residual_scales(resid)
    scaled = replace(fit, e=fit.e * cw[None, :])

    def weighted(q, slope):
        kw = {} if slope is None else {"slope0": np.asarray(slope, float) * cw[None, :]}
        f = rfa.fit_rows(scaled, ks, np.asarray(q, complex) * cw[None, None, :], **kw)
        return RationalApprox(fit.lags.copy(), f.a0 / cw, f.a1 / cw, f.a2 / cw, f.d, fit.e.copy(),
                              fit.derivative_cols.copy(), fit.kind)

    again = weighted(q_modal, slope_modal)
    modal = fit if _value_deviation(again, fit, ks) <= check_tol else again
    return modal, weighted(q_rows, slope_rows)


def output_rows(row_fit: RationalApprox, fit: RationalApprox, acc_a, acc_b, q: float, speed: float,
                b_ref: float, inertia=None) -> tuple[np.ndarray, np.ndarray]:
    """Output rows ``y = C x + D delta`` in the coordinates ``[eta, eta', x~_a]`` of
    :func:`modal_state_space` for the aerodynamic rows ``row_fit`` (Eq. 10, 12, 16)::

        y = q [A0 eta + t A1 eta' + t^2 A2 eta'' + D x~_a + (A0c + D E_c) delta] - I eta''

    (``t = b_ref / V``; ``eta''`` from the equations of motion), with the d'Alembert
    resultant ``I = inertia`` (6 x n) for force summation, none otherwise.
    """
    n = fit.a0.shape[0]
    t = b_ref / speed
    lf = row_fit
    ec = fit.e[:, n]
    ld_x = np.hstack([q * lf.a0[:, :n], q * t * lf.a1[:, :n], q * lf.d])
    ld_acc = q * t * t * lf.a2[:, :n]
    if inertia is not None:
        ld_acc = ld_acc - inertia
    return ld_x + ld_acc @ acc_a, q * (lf.a0[:, n] + lf.d @ ec) + ld_acc @ acc_b[:, 0]


def build(modal_mass, modal_damping, modal_stiffness, fit: RationalApprox, load_fit: RationalApprox,
          inertia_cut: np.ndarray, sensor_z: dict[str, np.ndarray], q: float, speed: float, b_ref: float,
          n_rigid: int = 3, keep_positions: bool = False) -> Plant:
    """Full coupled model with the standard outputs (Eq. 12-17).

    Parameters
    ----------
    modal_mass, modal_damping, modal_stiffness : arrays (n,)
        Generalised structural matrices (diagonal).
    fit : RationalApprox
        GAF fit, rows = modes, columns = modes + elevator.
    load_fit : RationalApprox
        Fit of the aerodynamic cut loads (6 rows, same columns, lag roots and ``E``),
        consistent with ``fit`` (:func:`fit_output_rows`).
    inertia_cut : array (6, n)
        Resultant about the cut of ``M Phi`` on the grids outboard of the cut
        (d'Alembert loads ``-inertia_cut eta''``).
    sensor_z : dict
        ``{"cg": phi_z, "tip": phi_z}``: vertical displacement of the sensor grids per mode.
    q, speed, b_ref : float
        Dynamic pressure [Pa], airspeed [m/s], reference semichord [m].
    n_rigid : int
        Leading rigid modes (Tx, Tz, Ry).
    keep_positions : bool
        Keep the states x and h of Eq. 13.
    """
    n = len(modal_mass)
    if n_rigid != 3:
        raise ModelError("modes", n_rigid, "the longitudinal chain needs the rigid modes Tx, Tz, Ry")
    a, b, acc_a, acc_b = modal_state_space(modal_mass, modal_damping, modal_stiffness, fit, q, speed, b_ref)
    nl = fit.n_lag
    ne = n - n_rigid
    # outputs in modal state coordinates
    rows, drows = [], []
    nx = a.shape[0]

    def st(idx_block, i):
        v = np.zeros(nx)
        v[idx_block * n + i] = 1.0
        return v

    rows.append((speed * st(0, 2) - st(1, 1)) / speed)   # alpha = w / V = Ry - Tz'/V
    drows.append(0.0)
    rows.append(st(1, 2))                                 # q = Ry'
    drows.append(0.0)
    rows.append(st(0, 2))                                 # theta = Ry
    drows.append(0.0)
    acc = {}
    for key in ("cg", "tip"):
        phi_z = sensor_z[key]
        acc[key] = (phi_z @ acc_a, float(phi_z @ acc_b[:, 0]))
    for key in ("cg", "tip", "tip"):
        rows.append(acc[key][0])
        drows.append(acc[key][1])
    rows.append(acc["tip"][0] - acc["cg"][0])            # Eq. 17 with equal tips
    drows.append(acc["tip"][1] - acc["cg"][1])
    # loads: q [A0 eta + t A1 eta' + t^2 A2 eta'' + D x~_a + (A0c + D E_c) delta] - I eta''
    ld_c, ld_d = output_rows(load_fit, fit, acc_a, acc_b, q, speed, b_ref, inertia_cut)
    c = np.vstack([np.array(rows), ld_c])
    d = np.r_[np.array(drows, float), ld_d][:, None]
    # Eq. 13 / Eq. 15 ordering: [x u h w theta q | xi | xi' | x_a]
    tr = eq13_transform(speed)
    rigid_idx = np.r_[0:3, n:n + 3]
    el_idx = np.r_[3:n]
    elv_idx = np.r_[n + 3:2 * n]
    lag_idx = np.r_[2 * n:2 * n + nl]
    perm = np.r_[rigid_idx, el_idx, elv_idx, lag_idx]
    s = np.eye(nx)[perm]                 # x_perm = s x
    blk = np.eye(nx)
    blk[:6, :6] = tr
    tfull = blk @ s                      # x_new = tfull x
    tinv = np.linalg.inv(tfull)
    a_new = tfull @ a @ tinv
    b_new = tfull @ b
    c_new = c @ tinv
    names = list(FM_NAMES) + [f"xi_{i + 1}" for i in range(ne)] + [f"xi_dot_{i + 1}" for i in range(ne)] \
        + [f"lag_{i + 1}" for i in range(nl)]
    if not keep_positions:
        drop = [0, 2]
        if np.max(np.abs(a_new[:, drop])) > 1e-9 * max(np.max(np.abs(a_new)), 1.0) or \
                np.max(np.abs(c_new[:, drop])) > 1e-9 * max(np.max(np.abs(c_new)), 1.0):
            raise ModelError("coupled", None, "positions x, h feed back; keep_positions=True is needed")
        keep = np.setdiff1d(np.arange(nx), drop)
        a_new, b_new, c_new = a_new[np.ix_(keep, keep)], b_new[keep], c_new[:, keep]
        names = [names[i] for i in keep]
    return Plant(a_new, b_new, c_new, d, inputs=("elevator",), outputs=OUTPUT_NAMES, states=tuple(names), name="bwb_fem")
