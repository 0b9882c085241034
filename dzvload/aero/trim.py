"""Flexible 1g trim and static wing-root loads (section 3.1).

Unknowns: angle of attack ``alpha`` (body pitch, level flight), elevator ``delta`` and
the static elastic deformation ``q_e`` (all elastic modes). Equations in mean axes:
lift balances weight, the pitching moment about the CG vanishes, and
``K_e q_e = q Phi_e^T F_aero`` (the generalised weight on elastic modes is zero because
the elastic modes are mass-orthogonal to the rigid translation: inertia relief).
Thrust balances drag and is not modelled. The cut loads follow by force summation
(aero + gravity on the grids outboard of the cut) and, independently, by the mode
displacement method (element stiffness forces at the cut); with all modes they agree.
The steady aerodynamics are the configured method's: Theodorsen strips at k = 0, or with
``aero.method: dlm`` the doublet lattice's steady (vortex-lattice) solution on its boxes.
With fewer modes force summation equals the mode-acceleration recovery
(:func:`mode_acceleration_rows`), the mode-displacement one misses the static part of the
modes left out. Modes from files carry no element stiffness: no mode-displacement loads.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from dzvload.aero.aircraft import Aircraft, cut_resultant
from dzvload.aero.beam import ModalModel
from dzvload.aero.strip import generalized_aic, strip_force_matrices
from dzvload.errors import ModelError

LOAD_NAMES = ("Fx", "Fy", "Fz", "Mx", "My", "Mz")


@dataclass(frozen=True)
class TrimResult:
    """Trimmed 1g state of one mass case.

    Attributes
    ----------
    alpha : float
        Angle of attack of the body axes [rad].
    elevator : float
        Elevator deflection [rad] (trailing edge down positive).
    q_elastic : array
        Static elastic modal coordinates.
    u : array (n_dof,)
        Static nodal displacement (elastic part) [m, rad].
    strip_lift, strip_drag : arrays (n_strip,)
        Trim normal force and drag of every strip per dynamic pressure [m^2].
    cl, cd : float
        Lift and drag coefficients on the lifting area [-].
    loads_force_summation, loads_mode_displacement : arrays (6,)
        Wing-root Fx, Fy, Fz [N], Mx, My, Mz [N m] on the outboard wing (structural axes).
        ``loads_mode_displacement`` is None for modes read from files (no element
        stiffness to recover internal forces from).
    weight : float
        Half-model weight [N].
    nodal_force : array (n_dof,)
        External nodal loads at trim, aerodynamic + gravity [N, N m] (self-equilibrated).
    box_lift : array (n_box,) or None
        With the doublet lattice (``aero.method: dlm``): the normal force of every box per
        dynamic pressure [m^2] (the strips' ``strip_lift`` are their sums).
    """

    alpha: float
    elevator: float
    q_elastic: np.ndarray
    u: np.ndarray
    strip_lift: np.ndarray
    strip_drag: np.ndarray
    cl: float
    cd: float
    loads_force_summation: np.ndarray
    loads_mode_displacement: np.ndarray | None
    weight: float
    nodal_force: np.ndarray | None = None
    box_lift: np.ndarray | None = None


def incidence_loads(ac: Aircraft) -> tuple[np.ndarray, np.ndarray]:
    """Steady strip loads per q from built-in incidence: (n, 3) strip loads and nodal vector."""
    s_motion, _ = strip_force_matrices(ac.strips, 0.0, ac.b_ref)
    f = np.zeros((ac.strips.n, 3))
    f[:, :2] = (s_motion[:, :, 1] * ac.strips.incidence[:, None]).real
    nodal = np.einsum("nid,ni->d", ac.strips.kin, f)
    return f, nodal


def element_cut_rows(ac: Aircraft) -> np.ndarray:
    """6 x n_dof rows giving the mode-displacement cut load ``-(K_e u)`` at the cut node."""
    first = ac.cut_elements[0]
    ke, _, idx = ac.beam.element_matrices(first)
    i, j = ac.beam.elements[first].nodes
    pos = 0 if i == ac.cut_node else 6
    rows = np.zeros((6, ac.n_dof))
    rows[:, idx] = -ke[pos:pos + 6, :]
    return rows


def mode_acceleration_rows(ac: Aircraft, full: ModalModel, n_elastic: int) -> np.ndarray:
    """6 x n_dof static contribution of the elastic modes left out (mode-acceleration method).

    With ``E`` = :func:`element_cut_rows` and the elastic modes ``j`` of ``full`` beyond the
    first ``n_elastic``, ``S = sum_j E phi_j phi_j^T / (m_j omega_j^2)``. For a modal model
    truncated to ``n_elastic`` modes driven by the nodal loads ``F``, the cut loads are::

        mode displacement:  E Phi xi
        mode acceleration:  E Phi (xi + 2 zeta/omega xi') + S F

    The second is the internal force of the quasi-static response of the modes left out
    added to the kept modes' (stiffness + damping) forces; it equals force summation
    ``R_o (F - M Phi eta'')`` exactly when ``full`` holds every mode (completeness of the
    modes, ``M Phi Phi^T = I`` on the free DOFs).
    """
    if full.source != "fe":
        raise ModelError("modes", full.source, "the mode-acceleration rows need the beam FE modes")
    n_el = full.n_modes - full.n_rigid
    if not 0 <= n_elastic <= n_el:
        raise ModelError("modes.n_elastic", n_elastic, f"between 0 and {n_el}")
    j = np.arange(full.n_rigid + n_elastic, full.n_modes)
    phi = full.phi[:, j]
    return (element_cut_rows(ac) @ phi / (full.modal_mass[j] * full.omega[j] ** 2)) @ phi.T


#: The largest trim angle of attack and elevator deflection [rad] a 1 g trim may need: beyond
#: them the linear (strip or doublet-lattice) aerodynamics, and the elevator's travel (the
#: paper's +-30 deg, section 5), no longer hold, and the flight condition is refused.
TRIM_MAX_ALPHA = np.radians(15.0)
TRIM_MAX_ELEVATOR = np.radians(30.0)


def trim(ac: Aircraft, modal: ModalModel) -> TrimResult:
    """Solve the flexible 1g trim of one mass case (use a modal model with all modes).

    A trim beyond :data:`TRIM_MAX_ALPHA` or :data:`TRIM_MAX_ELEVATOR` is a
    :class:`~dzvload.errors.ModelError` at the flight condition's YAML path.

    Parameters
    ----------
    ac : Aircraft
        Model geometry and aerodynamics.
    modal : ModalModel
        Modes of the mass case (rigid Tx, Tz, Ry first); more modes, better statics.
    """
    fl = ac.flight
    q = fl.dynamic_pressure
    phi = modal.phi
    nr = modal.n_rigid
    i_tz, i_ry = modal.rigid_names.index("Tz"), modal.rigid_names.index("Ry")
    boxes = None
    if ac.config.aero.method == "dlm":
        boxes = _dlm_steady(ac, phi)
        q0, qc0, g_inc = boxes.q0, boxes.qc0, boxes.g_inc
    else:
        kin_m = np.einsum("nid,dm->nim", ac.strips.kin, phi)
        q0, qc0, f_m, fc = generalized_aic(ac.strips, 0.0, ac.b_ref, kin_in=kin_m)
        q0, qc0 = q0.real, qc0.real
        f_inc, nodal_inc = incidence_loads(ac)
        g_inc = phi.T @ nodal_inc
    n_e = modal.n_modes - nr
    weight = modal.total_mass * ac.gravity
    # unknowns z = [alpha, delta, q_e]
    cols = [i_ry]
    a = np.zeros((n_e + 2, n_e + 2))
    rhs = np.zeros(n_e + 2)
    e_idx = np.arange(nr, modal.n_modes)
    for row, m in enumerate([i_tz, i_ry]):
        a[row, 0] = q * q0[m, cols[0]]
        a[row, 1] = q * qc0[m]
        a[row, 2:] = q * q0[m, e_idx]
        rhs[row] = -q * g_inc[m] + (weight if m == i_tz else 0.0)
    ke = modal.modal_stiffness[e_idx]
    a[2:, 0] = -q * q0[e_idx, i_ry]
    a[2:, 1] = -q * qc0[e_idx]
    a[2:, 2:] = np.diag(ke) - q * q0[np.ix_(e_idx, e_idx)]
    rhs[2:] = q * g_inc[e_idx]
    try:
        z = np.linalg.solve(a, rhs)
    except np.linalg.LinAlgError:
        raise ModelError("trim", None, "singular trim equations (divergence or no pitch control)") from None
    alpha, delta, qe = float(z[0]), float(z[1]), z[2:]
    if not (abs(alpha) <= TRIM_MAX_ALPHA and abs(delta) <= TRIM_MAX_ELEVATOR):
        raise ModelError(ac.config.flight_where, f"a 1 g trim at alpha {np.degrees(alpha):.4g} deg, elevator "
                         f"{np.degrees(delta):.4g} deg (q = {q:.6g} Pa)",
                         f"a flight condition the linear aerodynamics trims within |alpha| <= "
                         f"{np.degrees(TRIM_MAX_ALPHA):.0f} deg and |elevator| <= {np.degrees(TRIM_MAX_ELEVATOR):.0f} deg")
    gen = np.zeros(modal.n_modes)
    gen[i_ry] = alpha
    gen[e_idx] = qe
    box_lift = None
    if boxes is not None:
        box_lift = boxes.motion @ gen + boxes.flap * delta + boxes.incidence
        strip_lift = np.bincount(boxes.strip, weights=box_lift, minlength=ac.strips.n)
    else:
        # strip normal forces per q at trim (motion + flap + incidence)
        strip_lift = (np.einsum("nim,m->ni", f_m, gen).real + (fc * delta).real + f_inc)[:, 0]
    area = ac.strips.area
    s_half = float(area.sum())
    cl = weight / (q * s_half)
    cd = ac.config.aero.cd0 + cl**2 / (np.pi * ac.config.aero.oswald * ac.aspect_ratio)
    strip_drag = cd * area
    # nodal aero force at trim [N], gravity [N]
    u_el = phi[:, e_idx] @ qe
    u_all = phi @ gen
    if boxes is not None:
        f_aero = q * (boxes.kin_h.T @ box_lift)   # box normal forces at their force points
    else:
        kin = ac.strips.kin
        f_strip = np.einsum("nid,d->ni", np.einsum("nij,njd->nid", strip_force_matrices(ac.strips, 0.0, ac.b_ref)[0],
                                                     kin[:, :2, :]), u_all).real
        f_strip = np.column_stack([f_strip, np.zeros(ac.strips.n)])
        flap = np.zeros((ac.strips.n, 3))
        flap[:, :2] = strip_force_matrices(ac.strips, 0.0, ac.b_ref)[1].real * delta
        f_aero = q * np.einsum("nid,ni->d", kin, f_strip + flap + f_inc)
    tz = np.zeros(ac.n_dof)
    tz[2::6] = 1.0
    f_grav = -ac.gravity * (modal.mass_matrix @ tz)
    r_out = cut_resultant(ac.beam, ac.outboard_nodes, ac.cut_node)
    fs = r_out @ (f_aero + f_grav)
    md = element_cut_rows(ac) @ u_el if modal.source == "fe" else None
    return TrimResult(alpha, delta, qe, u_el, strip_lift, strip_drag, float(cl), float(cd), fs, md, float(weight),
                      f_aero + f_grav, box_lift)


class _SteadyBoxes(NamedTuple):
    """The doublet lattice's steady aerodynamics for the trim, per dynamic pressure."""

    q0: np.ndarray          # (n_modes, n_modes) generalised forces of the modes (Eq. 9 at k = 0)
    qc0: np.ndarray         # (n_modes,) of the elevator
    g_inc: np.ndarray       # (n_modes,) of the strips' built-in incidence (each box at its strip's)
    strip: np.ndarray       # (n_box,) strip of every box
    motion: np.ndarray      # (n_box, n_modes) box normal forces per modal coordinate
    flap: np.ndarray        # (n_box,) per rad of elevator
    incidence: np.ndarray   # (n_box,) from the incidence
    kin_h: np.ndarray       # (n_box, n_dof) normal displacement at the force points: forces to nodes


def _dlm_steady(ac: Aircraft, phi: np.ndarray) -> _SteadyBoxes:
    """The doublet lattice's steady (vortex-lattice) box forces and their generalised forces."""
    from dzvload.aero import dlm

    dm = dlm.dlm_model(ac)
    kin_j = np.einsum("nid,dm->nim", dm.kin_j, phi)
    kin_k = np.einsum("nid,dm->nim", dm.kin_k, phi)
    w_inc = ac.strips.incidence[dm.mesh.strip]
    cols = np.column_stack([dlm.normalwash(kin_j, 0.0), dlm.flap_normalwash(dm.mesh, 0.0), w_inc])
    box = (dm.mesh.area[:, None] * dm.aic.pressure(0.0, cols)).real      # normal force per q [m^2]
    box_motion, box_flap, box_inc = box[:, :-2], box[:, -2], box[:, -1]
    kin_h = kin_k[:, 0, :]                                                # h rows of the modes
    q0, qc0, g_inc = kin_h.T @ box_motion, kin_h.T @ box_flap, kin_h.T @ box_inc
    return _SteadyBoxes(q0, qc0, g_inc, dm.mesh.strip, box_motion, box_flap, box_inc, dm.kin_k[:, 0, :])
