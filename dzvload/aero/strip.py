"""Strip theory with Theodorsen's function: generalised aerodynamic forces (Eq. 8-9).

Every lifting surface is cut into streamwise strips. A strip carries Theodorsen's
thin-aerofoil lift and moment for plunge, pitch and a trailing-edge flap (Theodorsen
1935, NACA Report 496), with the circulatory part scaled by ``cl_alpha / 2 pi``
(modified strip theory: the 3-D, compressible lift slope replaces 2 pi; Yates 1958,
NACA RM L57L10). The strip's reference point lies on the structural beam axis; a
spline (linear between the two end nodes of the beam element, rigid arms to the strip)
maps nodal displacements to the strip's normal displacement ``w`` (up), pitch ``alpha``
(nose up) and chordwise displacement ``x`` (aft), and its transpose maps strip forces
back to the nodes, so that ``Q_hh = Phi^T G^T A(ik) G Phi`` as in Eq. 9.

Chordwise forces follow from the trim state (linearised about 1g flight, body axes):
the trim lift ``L0`` tilts with the strip's vertical velocity (``L0 * w_dot / V``), the
lift increment projects on the body x axis by the trim angle of attack
(``-alpha0 * dL``), and a change of local airspeed ``-x_dot`` scales trim lift and drag
(``2 L0 / V``, ``2 D0 / V``).

Conventions: forces per dynamic pressure ``q`` [m^2, m^3]; reduced frequency
``k = omega * b_ref / V`` (Eq. 8 with b_ref = c_ref / 2); a strip sees
``k_i = k * b_i / b_ref``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.special

from dzvload.errors import InputError


def theodorsen(k) -> np.ndarray:
    """Theodorsen's function C(k) = H1(k) / (H1(k) + i H0(k)), Hankel functions of the 2nd kind.

    Parameters
    ----------
    k : float or array
        Reduced frequency omega b / V [-], >= 0. C(0) = 1.

    Returns
    -------
    complex array
    """
    k = np.asarray(k, dtype=float)
    if np.any(k < 0):
        raise InputError("k", float(k.min()), "reduced frequencies are >= 0")
    out = np.ones(k.shape, dtype=complex)
    nz = k > 0
    h1 = scipy.special.hankel2(1, k[nz])
    h0 = scipy.special.hankel2(0, k[nz])
    out[nz] = h1 / (h1 + 1j * h0)
    return out if out.ndim else complex(out)


def t_functions(c: float, a: float) -> dict[str, float]:
    """Theodorsen's flap functions T1, T4, T7, T8, T10, T11 (NACA Report 496).

    Parameters
    ----------
    c : float
        Hinge position in semichords aft of mid-chord (-1 leading edge, 1 trailing edge).
    a : float
        Reference (pitch) axis in semichords aft of mid-chord.
    """
    if not -1.0 <= c <= 1.0:
        raise InputError("control_surface.chord_fraction", c, "the hinge lies on the chord")
    s = np.sqrt(1.0 - c * c)
    ac = np.arccos(c)
    t1 = -s * (2.0 + c * c) / 3.0 + c * ac
    t4 = -ac + c * s
    t7 = -(0.125 + c * c) * ac + 0.125 * c * s * (7.0 + 2.0 * c * c)
    t8 = -s * (2.0 * c * c + 1.0) / 3.0 + c * ac
    t10 = s + ac
    t11 = ac * (1.0 - 2.0 * c) + s * (2.0 - c)
    return {"T1": t1, "T4": t4, "T7": t7, "T8": t8, "T10": t10, "T11": t11}


def section_matrix(k: float, a: float, hinge: float | None = None, cl_scale: float = 1.0) -> np.ndarray:
    """Unsteady lift and moment of a thin aerofoil section (Theodorsen).

    Parameters
    ----------
    k : float
        Reduced frequency omega b / V of the section [-].
    a : float
        Reference axis in semichords aft of mid-chord [-].
    hinge : float, optional
        Flap hinge in semichords aft of mid-chord; no flap when omitted.
    cl_scale : float
        Circulatory scaling cl_alpha / (2 pi) [-].

    Returns
    -------
    complex array (2, 3)
        Rows ``L / (rho V^2 b)`` (up) and ``M / (rho V^2 b^2)`` (nose up, about ``a``);
        columns ``w / b`` (plunge, up), ``alpha`` (nose up), ``beta`` (flap, trailing edge
        down) for harmonic motion at ``k``.
    """
    ik = 1j * k
    ck = theodorsen(k) * cl_scale
    # coefficient vectors over (hbar = h/b down, alpha, beta); q: 3/4-chord angle of attack
    q = np.array([ik, 1.0 + (0.5 - a) * ik, 0.0], dtype=complex)
    lnc = np.pi * np.array([ik * ik, ik - a * ik * ik, 0.0], dtype=complex)
    mnc = np.pi * np.array([a * ik * ik, -(0.5 - a) * ik - (0.125 + a * a) * ik * ik, 0.0], dtype=complex)
    if hinge is not None:
        t = t_functions(hinge, a)
        q[2] = t["T10"] / np.pi + t["T11"] / (2 * np.pi) * ik
        lnc[2] = -t["T4"] * ik - t["T1"] * ik * ik
        mnc[2] = -((t["T4"] + t["T10"]) + (t["T1"] - t["T8"] - (hinge - a) * t["T4"] + 0.5 * t["T11"]) * ik
                   - (t["T7"] + (hinge - a) * t["T1"]) * ik * ik)
    lift = lnc + 2 * np.pi * ck * q
    moment = mnc + 2 * np.pi * (a + 0.5) * ck * q
    out = np.vstack([lift, moment])
    out[:, 0] *= -1.0  # plunge column: up = -hbar
    return out


@dataclass
class Strips:
    """Streamwise aerodynamic strips and their spline to the structural DOFs.

    Attributes (n = number of strips)
    ----------
    point : (n, 3) reference point on the beam axis [m]
    normal : (n, 3) unit normal (lift direction, up)
    span_axis : (n, 3) unit spanwise axis (pitch axis, nose up positive)
    b : (n,) semichord [m]
    a : (n,) reference point in semichords aft of mid-chord
    width : (n,) strip width along the surface [m]
    cl_scale : (n,) cl_alpha / 2 pi
    hinge : (n,) flap hinge in semichords (nan: no flap)
    flap_fraction : (n,) share of the strip width covered by the control surface
    kin : (n, 3, n_dof) rows w (normal), alpha (pitch), x (aft) per nodal DOF
    incidence : (n,) built-in incidence minus zero-lift angle [rad]
    surface : (n,) name of the surface
    """

    point: np.ndarray
    normal: np.ndarray
    span_axis: np.ndarray
    b: np.ndarray
    a: np.ndarray
    width: np.ndarray
    cl_scale: np.ndarray
    hinge: np.ndarray
    flap_fraction: np.ndarray
    kin: np.ndarray
    incidence: np.ndarray
    surface: tuple[str, ...]

    @property
    def n(self) -> int:
        return len(self.b)

    @property
    def area(self) -> np.ndarray:
        return 2.0 * self.b * self.width


def spline_rows(point, normal, span_axis, node_xyz: np.ndarray, nodes, weights, n_dof: int) -> np.ndarray:
    """Kinematic rows of one strip: ``[w, alpha, x] = G u`` (rigid arms, weighted nodes).

    Parameters
    ----------
    point, normal, span_axis : array (3,)
        Strip reference point [m], normal and spanwise axis.
    node_xyz : array (n_node, 3)
        Node coordinates [m].
    nodes, weights : sequence of int, sequence of float
        Attached nodes and interpolation weights (summing to 1).
    n_dof : int
        Number of structural DOFs (6 per node).
    """
    g = np.zeros((3, n_dof))
    xhat = np.array([1.0, 0.0, 0.0])
    for nd, wt in zip(nodes, weights):
        r = np.asarray(point) - node_xyz[nd]
        sl = slice(6 * nd, 6 * nd + 3)
        sr = slice(6 * nd + 3, 6 * nd + 6)
        # u_P = u + theta x r  ->  d.u_P = d.u + theta.(r x d)
        g[0, sl] += wt * np.asarray(normal)
        g[0, sr] += wt * np.cross(r, normal)
        g[1, sr] += wt * np.asarray(span_axis)
        g[2, sl] += wt * xhat
        g[2, sr] += wt * np.cross(r, xhat)
    return g


def strip_force_matrices(strips: Strips, k: float, b_ref: float) -> tuple[np.ndarray, np.ndarray]:
    """Per-strip aerodynamic matrices at one reduced frequency (no trim terms).

    Returns
    -------
    s_motion : complex array (n, 2, 2)
        ``[L, M] / q`` per ``[w, alpha]`` of each strip [m, m^2 per m, rad].
    s_flap : complex array (n, 2)
        ``[L, M] / q`` per rad of control-surface deflection.
    """
    n = strips.n
    s_motion = np.zeros((n, 2, 2), dtype=complex)
    s_flap = np.zeros((n, 2), dtype=complex)
    for i in range(n):
        b = strips.b[i]
        hinge = None if np.isnan(strips.hinge[i]) else float(strips.hinge[i])
        sm = section_matrix(k * b / b_ref, strips.a[i], hinge, strips.cl_scale[i])
        # rho V^2 = 2 q ; L = 2 q b * l, M = 2 q b^2 * m ; columns w/b, alpha, beta
        scale = 2.0 * strips.width[i] * np.array([b, b * b])
        s_motion[i, :, 0] = scale * sm[:, 0] / b
        s_motion[i, :, 1] = scale * sm[:, 1]
        if hinge is not None:
            s_flap[i] = scale * sm[:, 2] * strips.flap_fraction[i]
    return s_motion, s_flap


def generalized_aic(strips: Strips, k: float, b_ref: float, kin_in: np.ndarray | None = None,
                    kin_out: np.ndarray | None = None, trim_lift=None, trim_drag=None,
                    alpha0: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Aerodynamic forces per dynamic pressure at reduced frequency k (Eq. 9).

    Parameters
    ----------
    strips : Strips
    k : float
        Reduced frequency omega b_ref / V [-].
    b_ref : float
        Reference semichord [m].
    kin_in : array (n, 3, n_in), optional
        Strip kinematics per generalised coordinate (``strips.kin @ Phi`` for modes,
        Eq. 9's ``G Phi``); default ``strips.kin`` (nodal DOFs).
    kin_out : array (n, 3, n_out), optional
        Transpose of the force projection (``strips.kin @ Phi`` for generalised forces,
        ``strips.kin @ R^T`` for a cut-load resultant ``R``); default ``kin_in``.
    trim_lift, trim_drag : array (n,), optional
        Trim lift and drag of each strip per dynamic pressure [m^2] (chordwise terms).
    alpha0 : float
        Trim angle of attack of the body axes [rad].

    Returns
    -------
    q_in : complex (n_out, n_in)
        Generalised forces per q per unit generalised displacement.
    q_ctrl : complex (n_out,)
        Generalised forces per q per rad of control deflection.
    f_strip : complex (n, 3, n_in)
        Strip loads ``[F_normal, M_pitch, F_x]`` per q per unit displacement.
    f_strip_ctrl : complex (n, 3)
        Strip loads per q per rad of control deflection.
    """
    s_motion, s_flap = strip_force_matrices(strips, k, b_ref)
    kin = strips.kin if kin_in is None else kin_in
    kout = kin if kin_out is None else kin_out
    n = kin.shape[0]
    f = np.zeros((n, 3, kin.shape[2]), dtype=complex)
    f[:, :2, :] = np.einsum("nij,njd->nid", s_motion, kin[:, :2, :])
    fc = np.zeros((n, 3), dtype=complex)
    fc[:, :2] = s_flap
    if trim_lift is not None:
        ikr = 1j * k / b_ref  # d/dt / V in the frequency domain, per metre
        l0 = np.asarray(trim_lift, float)
        d0 = np.zeros(n) if trim_drag is None else np.asarray(trim_drag, float)
        # chordwise: lift tilt with the vertical velocity, lift projection, airspeed change
        f[:, 2, :] = (l0[:, None] * ikr * kin[:, 0, :] - alpha0 * f[:, 0, :]
                      - 2.0 * d0[:, None] * ikr * kin[:, 2, :])
        fc[:, 2] = -alpha0 * fc[:, 0]
        # normal: local airspeed change scales the trim lift
        f[:, 0, :] += -2.0 * l0[:, None] * ikr * kin[:, 2, :]
    q_in = np.einsum("nio,nid->od", kout, f)
    q_ctrl = np.einsum("nio,ni->o", kout, fc)
    return q_in, q_ctrl, f, fc


def nodal_aic(strips: Strips, k: float, b_ref: float, **kw):
    """:func:`generalized_aic` on the nodal DOFs (``kin_in = kin_out = strips.kin``)."""
    return generalized_aic(strips, k, b_ref, **kw)


def steady_strip_lift(strips: Strips) -> np.ndarray:
    """Steady lift per q per rad of angle of attack of every strip [m^2] (k = 0)."""
    return 2.0 * np.pi * strips.cl_scale * strips.area
