"""Beam finite elements, free-free modal analysis and modal data import (section 3.2).

Three-dimensional Euler-Bernoulli frame elements (axial, torsion, bending in two planes,
6 DOF per node: ux, uy, uz, rx, ry, rz in structural axes x aft, y right, z up). The
consistent mass matrix is integrated with Gauss quadrature from the section's rigid-body
mass matrix, so a chordwise offset of the section's centre of gravity from the elastic
axis couples bending and torsion. Lumped masses (engines, systems, payload) attach to
nodes through rigid offsets. Fuel is a second distributed mass scaled by the fill
fraction, so a mass case (Table 1) changes the mass matrix only.

:class:`ModalModel` is the common currency of the chain: grid coordinates, mode shapes
on the grid DOFs, modal frequencies/masses/damping and (when known) the physical mass
matrix used for force summation. It comes from :func:`modal_analysis` or from
:func:`read_modal_csv` (modes exported from a FE solver, e.g. Nastran SOL103).
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import scipy.linalg

from dzvload.errors import InputError, ModelError

DOF_NAMES = ("ux", "uy", "uz", "rx", "ry", "rz")
_GAUSS_X, _GAUSS_W = np.polynomial.legendre.leggauss(4)


# --------------------------------------------------------------------------- elements
def element_frame(p1: np.ndarray, p2: np.ndarray, up: np.ndarray) -> np.ndarray:
    """Direction cosines of a beam element.

    Parameters
    ----------
    p1, p2 : array (3,)
        End points [m] in structural axes.
    up : array (3,)
        Reference direction for the element's local e3 (the surface normal for a wing).

    Returns
    -------
    array (3, 3)
        Rows e1 (along the element), e2 = e3 x e1, e3 (up, orthogonalised).
    """
    e1 = np.asarray(p2, float) - np.asarray(p1, float)
    length = np.linalg.norm(e1)
    if length <= 0.0:
        raise ModelError("structure.nodes", length, "elements need two distinct end points")
    e1 = e1 / length
    e3 = np.asarray(up, float) - np.dot(up, e1) * e1
    n3 = np.linalg.norm(e3)
    if n3 < 1e-9:
        raise ModelError("structure.up", list(up), "the up direction must not be along the element")
    e3 = e3 / n3
    e2 = np.cross(e3, e1)
    return np.vstack([e1, e2, e3])


def element_stiffness(length: float, ea: float, gj: float, ei2: float, ei3: float) -> np.ndarray:
    """Local 12x12 stiffness of an Euler-Bernoulli frame element.

    Parameters
    ----------
    length : float
        Element length [m].
    ea : float
        Axial stiffness [N].
    gj : float
        Torsional stiffness [N m^2].
    ei2 : float
        Bending stiffness about local e2 (deflection along e3, out of plane) [N m^2].
    ei3 : float
        Bending stiffness about local e3 (deflection along e2, in plane) [N m^2].

    Returns
    -------
    array (12, 12)
        DOF order per node: u1, u2, u3, r1, r2, r3 (node a, then node b).
    """
    L = float(length)
    k = np.zeros((12, 12))
    a = np.array([[1.0, -1.0], [-1.0, 1.0]])
    k[np.ix_([0, 6], [0, 6])] = ea / L * a
    k[np.ix_([3, 9], [3, 9])] = gj / L * a
    hb = np.array([[12, 6 * L, -12, 6 * L], [6 * L, 4 * L * L, -6 * L, 2 * L * L],
                   [-12, -6 * L, 12, -6 * L], [6 * L, 2 * L * L, -6 * L, 4 * L * L]]) / L**3
    # in-plane: v = u2 with r3 = dv/dx
    k[np.ix_([1, 5, 7, 11], [1, 5, 7, 11])] = ei3 * hb
    # out of plane: w = u3 with r2 = -dw/dx
    t = np.diag([1.0, -1.0, 1.0, -1.0])
    k[np.ix_([2, 4, 8, 10], [2, 4, 8, 10])] = ei2 * (t @ hb @ t)
    return k


def _hermite(xi: float, L: float) -> tuple[np.ndarray, np.ndarray]:
    """Cubic Hermite weights of (v_a, r_a, v_b, r_b) at ``xi`` and their derivative per metre."""
    h = np.array([1 - 3 * xi**2 + 2 * xi**3, L * (xi - 2 * xi**2 + xi**3),
                  3 * xi**2 - 2 * xi**3, L * (-(xi**2) + xi**3)])
    dh = np.array([-6 * xi + 6 * xi**2, L * (1 - 4 * xi + 3 * xi**2),
                   6 * xi - 6 * xi**2, L * (-2 * xi + 3 * xi**2)]) / L
    return h, dh


def _section_rows(linear, h, dh) -> np.ndarray:
    """Rows u1, u2, u3, r1, r2, r3 from the axial/torsion weights and the bending weights ``h``, ``dh``."""
    n = np.zeros((6, 12))
    n[0, [0, 6]] = n[3, [3, 9]] = linear
    n[1, [1, 5, 7, 11]], n[5, [1, 5, 7, 11]] = h, dh
    n[2, [2, 4, 8, 10]], n[4, [2, 4, 8, 10]] = h * [1, -1, 1, -1], -dh * [1, -1, 1, -1]
    return n


def shape_functions(xi: float, length: float) -> np.ndarray:
    """Section displacement and rotation at ``xi`` in [0, 1] from the 12 element DOFs.

    Returns
    -------
    array (6, 12)
        Rows u1, u2, u3, r1, r2, r3 of the section (local axes); linear axial/torsion,
        cubic Hermite bending with r3 = dv/dx and r2 = -dw/dx.
    """
    return _section_rows([1 - xi, xi], *_hermite(xi, float(length)))


def shape_function_slopes(xi: float, length: float) -> np.ndarray:
    """Derivatives along the element axis (per metre) of the rows of :func:`shape_functions`."""
    L = float(length)
    ddh = np.array([-6 + 12 * xi, L * (-4 + 6 * xi), 6 - 12 * xi, L * (-2 + 6 * xi)]) / L**2
    return _section_rows([-1 / L, 1 / L], _hermite(xi, L)[1], ddh)


def rigid_mass_matrix(mass: float, offset, inertia) -> np.ndarray:
    """6x6 mass matrix of a rigid body about a reference point.

    Parameters
    ----------
    mass : float
        Mass [kg] (or mass per length [kg/m] for a beam section).
    offset : array (3,)
        Centre of gravity relative to the reference point [m].
    inertia : array (3,)
        Principal moments of inertia about the centre of gravity, along the axes of
        ``offset`` [kg m^2] (or [kg m^2/m]).
    """
    c = np.asarray(offset, float)
    cx = np.array([[0.0, -c[2], c[1]], [c[2], 0.0, -c[0]], [-c[1], c[0], 0.0]])
    m = np.zeros((6, 6))
    m[:3, :3] = mass * np.eye(3)
    m[:3, 3:] = -mass * cx
    m[3:, :3] = mass * cx
    m[3:, 3:] = np.diag(np.asarray(inertia, float)) + mass * (cx.T @ cx)
    return m


def element_mass(length: float, section_mass: np.ndarray) -> np.ndarray:
    """Consistent 12x12 local mass matrix, integral of N^T M_s N along the element.

    Parameters
    ----------
    length : float
        Element length [m].
    section_mass : array (6, 6)
        Section mass matrix per unit length about the elastic axis, local axes
        (see :func:`rigid_mass_matrix`).
    """
    m = np.zeros((12, 12))
    for x, w in zip(_GAUSS_X, _GAUSS_W):
        xi = 0.5 * (x + 1.0)
        n = shape_functions(xi, length)
        m += 0.5 * w * length * (n.T @ section_mass @ n)
    return m


def _block_rotation(r: np.ndarray, nodes: int = 2) -> np.ndarray:
    return scipy.linalg.block_diag(*([r] * (2 * nodes)))


# --------------------------------------------------------------------------- model
@dataclass
class BeamElement:
    """One element: node indices, stiffness and mass per length (local axes)."""

    nodes: tuple[int, int]
    up: np.ndarray
    ea: float
    gj: float
    ei2: float
    ei3: float
    mass: float = 0.0
    cg: tuple[float, float] = (0.0, 0.0)      # CG offset along local (e2, e3) [m]
    inertia: tuple[float, float, float] = (0.0, 0.0, 0.0)  # about CG per length [kg m^2/m]
    fuel_mass: float = 0.0                    # full-tank fuel per length [kg/m]
    fuel_cg: tuple[float, float] = (0.0, 0.0)
    fuel_inertia: tuple[float, float, float] = (0.0, 0.0, 0.0)
    component: str = ""


@dataclass
class PointMass:
    """Lumped mass at a node, rigidly offset (global axes)."""

    node: int
    mass: float
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    inertia: tuple[float, float, float] = (0.0, 0.0, 0.0)
    name: str = ""
    fuel: bool = False


@dataclass
class BeamModel:
    """Nodes, elements, lumped masses and symmetry-plane nodes of a half model.

    ``symmetric_nodes`` lie on the plane y = 0; for symmetric motion their uy, rx, rz
    are fixed (the half model then has the three rigid-body modes Tx, Tz, Ry).
    """

    nodes: np.ndarray
    elements: list[BeamElement]
    point_masses: list[PointMass] = field(default_factory=list)
    symmetric_nodes: tuple[int, ...] = ()
    node_names: tuple[str, ...] = ()

    @property
    def n_dof(self) -> int:
        return 6 * len(self.nodes)

    def frames(self) -> list[np.ndarray]:
        return [element_frame(self.nodes[e.nodes[0]], self.nodes[e.nodes[1]], e.up) for e in self.elements]

    def stiffness(self) -> np.ndarray:
        """Global stiffness matrix [N/m, N, N m] on all 6 DOF per node."""
        k = np.zeros((self.n_dof, self.n_dof))
        for e, r in zip(self.elements, self.frames()):
            i, j = e.nodes
            length = np.linalg.norm(self.nodes[j] - self.nodes[i])
            t = _block_rotation(r)
            ke = t.T @ element_stiffness(length, e.ea, e.gj, e.ei2, e.ei3) @ t
            idx = np.r_[6 * i:6 * i + 6, 6 * j:6 * j + 6]
            k[np.ix_(idx, idx)] += ke
        return k

    def element_matrices(self, index: int, fuel_fraction: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Global-axes stiffness and mass (12x12) of one element, and its DOF indices."""
        e = self.elements[index]
        r = element_frame(self.nodes[e.nodes[0]], self.nodes[e.nodes[1]], e.up)
        i, j = e.nodes
        length = np.linalg.norm(self.nodes[j] - self.nodes[i])
        t = _block_rotation(r)
        ke = t.T @ element_stiffness(length, e.ea, e.gj, e.ei2, e.ei3) @ t
        ms = rigid_mass_matrix(e.mass, (0.0, *e.cg), e.inertia)
        if e.fuel_mass > 0.0 and fuel_fraction > 0.0:
            ms = ms + rigid_mass_matrix(fuel_fraction * e.fuel_mass, (0.0, *e.fuel_cg),
                                        np.asarray(e.fuel_inertia) * fuel_fraction)
        me = t.T @ element_mass(length, ms) @ t
        idx = np.r_[6 * i:6 * i + 6, 6 * j:6 * j + 6]
        return ke, me, idx

    def mass(self, fuel_fraction: float = 0.0, nodes: np.ndarray | None = None,
             elements: np.ndarray | None = None) -> np.ndarray:
        """Global mass matrix [kg, kg m, kg m^2] for a fuel fill fraction in [0, 1].

        ``elements``/``nodes`` restrict the assembly to a subset (element masses and the
        lumped masses at those nodes), used for the inertial forces outboard of a cut.
        """
        if not 0.0 <= fuel_fraction <= 1.0:
            raise InputError("mass_cases", fuel_fraction, "fuel fractions lie in [0, 1]")
        m = np.zeros((self.n_dof, self.n_dof))
        elist = range(len(self.elements)) if elements is None else elements
        for ie in elist:
            _, me, idx = self.element_matrices(int(ie), fuel_fraction)
            m[np.ix_(idx, idx)] += me
        nset = None if nodes is None else set(int(n) for n in nodes)
        for p in self.point_masses:
            if nset is not None and p.node not in nset:
                continue
            scale = fuel_fraction if p.fuel else 1.0
            if scale == 0.0:
                continue
            idx = np.arange(6 * p.node, 6 * p.node + 6)
            m[np.ix_(idx, idx)] += rigid_mass_matrix(scale * p.mass, p.offset, np.asarray(p.inertia) * scale)
        return m

    def constrained_dofs(self) -> np.ndarray:
        """DOF indices fixed by the symmetry plane (uy, rx, rz of the plane's nodes)."""
        return np.array(sorted(6 * n + d for n in self.symmetric_nodes for d in (1, 3, 5)), dtype=int)


# --------------------------------------------------------------------------- modal model
@dataclass
class ModalModel:
    """Modes of the free aircraft on grid DOFs (6 per grid, structural axes).

    Attributes
    ----------
    grid_xyz : array (n_grid, 3)
        Grid coordinates [m].
    phi : array (6 n_grid, n_modes)
        Mode shapes; rigid modes first (1 m / 1 rad, section 3.2), elastic modes mass
        normalised.
    omega : array (n_modes,)
        Natural frequencies [rad/s] (0 for rigid modes).
    modal_mass : array (n_modes,)
        Generalised masses [kg, kg m^2] (1 for mass-normalised elastic modes).
    damping : array (n_modes,)
        Structural damping ratios [-].
    n_rigid : int
        Number of leading rigid-body modes.
    rigid_names : tuple of str
        Names of the rigid modes (``Tx``, ``Tz``, ``Ry``).
    mass_matrix : array (6 n_grid, 6 n_grid) or None
        Physical mass matrix, needed for force summation.
    total_mass, cg : float, array (3,)
        Mass [kg] and centre of gravity [m] of the (half) model.
    grid_ids : tuple of int
        Grid numbers of the rows of ``phi`` (6 per grid).
    source : str
        ``"fe"`` (:func:`modal_analysis`) or ``"file"`` (modal data read from files).
    """

    grid_xyz: np.ndarray
    phi: np.ndarray
    omega: np.ndarray
    modal_mass: np.ndarray
    damping: np.ndarray
    n_rigid: int
    rigid_names: tuple[str, ...]
    mass_matrix: np.ndarray | None
    total_mass: float
    cg: np.ndarray
    grid_ids: tuple[int, ...] = ()
    source: str = "fe"

    @property
    def n_modes(self) -> int:
        return self.phi.shape[1]

    @property
    def modal_stiffness(self) -> np.ndarray:
        return self.modal_mass * self.omega**2

    def truncate(self, n_elastic: int) -> "ModalModel":
        """Keep the rigid modes and the first ``n_elastic`` elastic modes."""
        n_el = self.n_modes - self.n_rigid
        if not 0 <= n_elastic <= n_el:
            raise InputError("modes.n_elastic", n_elastic, f"between 0 and {n_el} elastic modes are available")
        sl = slice(0, self.n_rigid + n_elastic)
        return ModalModel(self.grid_xyz, self.phi[:, sl], self.omega[sl], self.modal_mass[sl],
                          self.damping[sl], self.n_rigid, self.rigid_names, self.mass_matrix,
                          self.total_mass, self.cg, self.grid_ids, self.source)


def mass_properties(mass_matrix: np.ndarray, grid_xyz: np.ndarray) -> tuple[float, np.ndarray]:
    """Total mass [kg] and centre of gravity [m] from a mass matrix on grid DOFs."""
    n = len(grid_xyz)
    tz = np.zeros(6 * n)
    tz[2::6] = 1.0
    total = float(tz @ mass_matrix @ tz)
    if total <= 0.0:
        raise ModelError("structure", total, "the model has no mass")
    # first moments: translation field dotted with the rotation fields about the origin
    ry = _rotation_field(grid_xyz, np.zeros(3), 1)   # about y through origin
    rx = _rotation_field(grid_xyz, np.zeros(3), 0)
    tx = np.zeros(6 * n)
    tx[0::6] = 1.0
    # R_y about origin: u_x = z, u_z = -x  -> tz.M.ry = -sum m x ; tx.M.ry = sum m z
    x_cg = -float(tz @ mass_matrix @ ry) / total
    z_cg = float(tx @ mass_matrix @ ry) / total
    # R_x about origin: u_y = -z, u_z = y -> tz.M.rx = sum m y
    y_cg = float(tz @ mass_matrix @ rx) / total
    return total, np.array([x_cg, y_cg, z_cg])


def _rotation_field(grid_xyz: np.ndarray, centre: np.ndarray, axis: int) -> np.ndarray:
    """Small rotation of 1 rad about ``axis`` through ``centre`` on 6-DOF grids."""
    n = len(grid_xyz)
    w = np.zeros(3)
    w[axis] = 1.0
    d = grid_xyz - centre
    u = np.zeros((n, 6))
    u[:, :3] = np.cross(w, d)
    u[:, 3 + axis] = 1.0
    return u.ravel()


def rigid_body_modes(grid_xyz: np.ndarray, cg: np.ndarray) -> tuple[np.ndarray, tuple[str, ...]]:
    """Symmetric rigid-body modes Tx, Tz (1 m) and Ry about the CG (1 rad), section 3.2.

    Returns
    -------
    array (6 n_grid, 3), tuple of names
    """
    n = len(grid_xyz)
    tx = np.zeros(6 * n)
    tx[0::6] = 1.0
    tz = np.zeros(6 * n)
    tz[2::6] = 1.0
    ry = _rotation_field(grid_xyz, np.asarray(cg, float), 1)
    return np.column_stack([tx, tz, ry]), ("Tx", "Tz", "Ry")


def constrained_modes(k: np.ndarray, m: np.ndarray, fixed_dofs) -> tuple[np.ndarray, np.ndarray]:
    """Generalised eigenproblem K v = w^2 M v with some DOFs fixed (scipy.linalg.eigh).

    Parameters
    ----------
    k, m : array (n, n)
        Stiffness and mass matrices.
    fixed_dofs : array of int
        DOFs held at zero (clamp, symmetry plane).

    Returns
    -------
    lam : array
        Eigenvalues w^2 [rad^2/s^2], ascending.
    vec : array (n, n_free)
        Mass-normalised shapes on all n DOFs (zero on the fixed ones), deterministic sign.
    """
    free = np.setdiff1d(np.arange(k.shape[0]), np.asarray(fixed_dofs, dtype=int))
    lam, v = scipy.linalg.eigh(k[np.ix_(free, free)], m[np.ix_(free, free)])
    vec = np.zeros((k.shape[0], v.shape[1]))
    vec[free] = v
    return lam, _fix_sign(vec)


def _fix_sign(phi: np.ndarray) -> np.ndarray:
    """Deterministic sign: the largest |component| of every mode is positive."""
    idx = np.argmax(np.abs(phi), axis=0)
    s = np.sign(phi[idx, np.arange(phi.shape[1])])
    s[s == 0] = 1.0
    return phi * s


def modal_analysis(model: BeamModel, fuel_fraction: float, n_elastic: int | None = None,
                   damping: float = 0.02, rigid_tol: float = 1e-3) -> ModalModel:
    """Free-free modes of the symmetric half model (section 3.2).

    Parameters
    ----------
    model : BeamModel
        Structure.
    fuel_fraction : float
        Fuel fill fraction in [0, 1] (Table 1).
    n_elastic : int, optional
        Number of elastic modes kept (all when omitted).
    damping : float
        Modal structural damping ratio [-].
    rigid_tol : float
        Eigenvalues below ``rigid_tol`` [rad^2/s^2] count as rigid-body modes.

    Returns
    -------
    ModalModel
        Three rigid modes (Tx, Tz, Ry about the CG) then mass-normalised elastic modes
        sorted by frequency (scipy.linalg.eigh on the constrained K, M).
    """
    k = model.stiffness()
    m = model.mass(fuel_fraction)
    lam, vec = constrained_modes(k, m, model.constrained_dofs())
    n_rigid = int(np.sum(lam < rigid_tol))
    if n_rigid != 3:
        raise ModelError("structure", n_rigid, "a free symmetric half model has exactly 3 rigid-body modes "
                         "(check connectivity and symmetry-plane nodes)")
    total, cg = mass_properties(m, model.nodes)
    rigid, names = rigid_body_modes(model.nodes, cg)
    elastic = vec[:, n_rigid:]
    omega_el = np.sqrt(np.maximum(lam[n_rigid:], 0.0))
    if n_elastic is not None:
        if n_elastic > elastic.shape[1]:
            raise InputError("modes.n_elastic", n_elastic, f"the FE model has {elastic.shape[1]} elastic modes")
        elastic = elastic[:, :n_elastic]
        omega_el = omega_el[:n_elastic]
    phi = np.column_stack([rigid, elastic])
    mr = np.diag(rigid.T @ m @ rigid)
    modal_mass = np.r_[mr, np.ones(elastic.shape[1])]
    omega = np.r_[np.zeros(3), omega_el]
    zeta = np.r_[np.zeros(3), np.full(elastic.shape[1], float(damping))]
    return ModalModel(model.nodes.copy(), phi, omega, modal_mass, zeta, 3, names, m, total, cg,
                      tuple(range(len(model.nodes))))


# --------------------------------------------------------------------------- modal import
def _read_rows(path: Path, required: tuple[str, ...]) -> list[dict[str, str]]:
    try:
        with open(path, newline="") as fh:
            rows = list(csv.DictReader(fh))
    except OSError as exc:
        raise InputError(str(path), None, f"cannot read: {exc.strerror}") from None
    if not rows:
        raise InputError(str(path), None, "no data rows")
    missing = [c for c in required if c not in rows[0]]
    if missing:
        raise InputError(str(path), missing, f"columns required: {', '.join(required)}")
    return rows


def _num(path: Path, line: int, col: str, text: str) -> float:
    try:
        v = float(text)
    except (TypeError, ValueError):
        raise InputError(f"{path}:{line}", text, f"column {col} must be a number") from None
    if not np.isfinite(v):
        raise InputError(f"{path}:{line}", text, f"column {col} must be finite")
    return v


def read_modal_csv(modes_csv: str | Path, shapes_csv: str | Path, masses_csv: str | Path | None = None,
                   rigid_names: tuple[str, ...] = ("Tx", "Tz", "Ry"),
                   mass_matrix_csv: str | Path | None = None) -> ModalModel:
    """Read modal data exported from a FE solver (e.g. Nastran SOL103 punch converted to CSV).

    Parameters
    ----------
    modes_csv : path
        Columns ``mode, frequency_hz, generalized_mass, damping_ratio`` (one row per mode;
        rigid modes have frequency 0 and come first, in the order of ``rigid_names``).
    shapes_csv : path
        Columns ``mode, grid, x, y, z, T1, T2, T3, R1, R2, R3``: grid coordinates [m] and
        the mode's translations [m] and rotations [rad] in structural axes.
    masses_csv : path, optional
        Columns ``grid, mass, offset_x, offset_y, offset_z, ixx, iyy, izz``: lumped grid
        masses (CONM2-like). Needed for force-summation loads and the CG; without it the
        CG and mass come from the rigid modes' generalised masses.
    rigid_names : tuple of str
        Names of the leading rigid modes.
    mass_matrix_csv : path, optional
        Columns ``grid_i, dof_i, grid_j, dof_j, value``: entries of the symmetric grid mass
        matrix (e.g. Nastran's MGG as DMIG), each unordered pair at most once; ``dof`` 1-6
        = T1, T2, T3, R1, R2, R3 [kg, kg m, kg m^2]. For consistent (non-lumped) masses.
        Added to the grid masses of ``masses_csv`` when both are given.

    Returns
    -------
    ModalModel
    """
    modes_csv, shapes_csv = Path(modes_csv), Path(shapes_csv)
    mrows = _read_rows(modes_csv, ("mode", "frequency_hz", "generalized_mass", "damping_ratio"))
    mode_ids = []
    freq, gm, zeta = [], [], []
    for i, r in enumerate(mrows, start=2):
        mode_ids.append(int(_num(modes_csv, i, "mode", r["mode"])))
        freq.append(_num(modes_csv, i, "frequency_hz", r["frequency_hz"]))
        gm.append(_num(modes_csv, i, "generalized_mass", r["generalized_mass"]))
        zeta.append(_num(modes_csv, i, "damping_ratio", r["damping_ratio"]))
        if gm[-1] <= 0.0:
            raise InputError(f"{modes_csv}:{i}", gm[-1], "generalized_mass must be > 0")
    if len(set(mode_ids)) != len(mode_ids):
        raise InputError(str(modes_csv), mode_ids, "mode numbers must be unique")
    n_rigid = len(rigid_names)
    if any(f != 0.0 for f in freq[:n_rigid]) or any(f <= 0.0 for f in freq[n_rigid:]):
        raise InputError(str(modes_csv), freq[: n_rigid + 1],
                         f"the first {n_rigid} modes are rigid (frequency 0), the others elastic (> 0)")
    cols = ("T1", "T2", "T3", "R1", "R2", "R3")
    srows = _read_rows(shapes_csv, ("mode", "grid", "x", "y", "z") + cols)
    grids: dict[int, np.ndarray] = {}
    values: dict[tuple[int, int], np.ndarray] = {}
    for i, r in enumerate(srows, start=2):
        g = int(_num(shapes_csv, i, "grid", r["grid"]))
        md = int(_num(shapes_csv, i, "mode", r["mode"]))
        xyz = np.array([_num(shapes_csv, i, c, r[c]) for c in ("x", "y", "z")])
        if g in grids and not np.allclose(grids[g], xyz):
            raise InputError(f"{shapes_csv}:{i}", g, "a grid keeps its coordinates across modes")
        grids.setdefault(g, xyz)
        values[(md, g)] = np.array([_num(shapes_csv, i, c, r[c]) for c in cols])
    gids = tuple(sorted(grids))
    xyz = np.array([grids[g] for g in gids])
    phi = np.zeros((6 * len(gids), len(mode_ids)))
    for j, md in enumerate(mode_ids):
        for ig, g in enumerate(gids):
            if (md, g) not in values:
                raise InputError(str(shapes_csv), (md, g), "every mode needs a row for every grid")
            phi[6 * ig:6 * ig + 6, j] = values[(md, g)]
    mass_matrix = None
    if masses_csv is not None:
        masses_csv = Path(masses_csv)
        prow = _read_rows(masses_csv, ("grid", "mass", "offset_x", "offset_y", "offset_z", "ixx", "iyy", "izz"))
        mass_matrix = np.zeros((6 * len(gids), 6 * len(gids)))
        index = {g: i for i, g in enumerate(gids)}
        for i, r in enumerate(prow, start=2):
            g = int(_num(masses_csv, i, "grid", r["grid"]))
            if g not in index:
                raise InputError(f"{masses_csv}:{i}", g, "grid not in the shapes file")
            vals = {c: _num(masses_csv, i, c, r[c]) for c in ("mass", "offset_x", "offset_y", "offset_z", "ixx", "iyy", "izz")}
            sl = slice(6 * index[g], 6 * index[g] + 6)
            mass_matrix[sl, sl] += rigid_mass_matrix(vals["mass"], (vals["offset_x"], vals["offset_y"], vals["offset_z"]),
                                                     (vals["ixx"], vals["iyy"], vals["izz"]))
    if mass_matrix_csv is not None:
        full = _read_mass_matrix(Path(mass_matrix_csv), gids)
        mass_matrix = full if mass_matrix is None else mass_matrix + full
    if mass_matrix is not None:
        total, cg = mass_properties(mass_matrix, xyz)
    else:
        total = float(gm[rigid_names.index("Tz")]) if "Tz" in rigid_names else float(gm[0])
        cg = np.full(3, np.nan)
    omega = 2.0 * np.pi * np.asarray(freq)
    return ModalModel(xyz, phi, omega, np.asarray(gm), np.asarray(zeta), n_rigid, tuple(rigid_names),
                      mass_matrix, total, cg, gids, "file")


def _read_mass_matrix(path: Path, gids: tuple[int, ...]) -> np.ndarray:
    """Symmetric grid mass matrix from ``grid_i, dof_i, grid_j, dof_j, value`` rows."""
    rows = _read_rows(path, ("grid_i", "dof_i", "grid_j", "dof_j", "value"))
    index = {g: i for i, g in enumerate(gids)}
    m = np.zeros((6 * len(gids), 6 * len(gids)))
    seen: dict[tuple[int, int], int] = {}
    for line, r in enumerate(rows, start=2):
        ij = []
        for gc, dc in (("grid_i", "dof_i"), ("grid_j", "dof_j")):
            g = _num(path, line, gc, r[gc])
            d = _num(path, line, dc, r[dc])
            if g != int(g) or int(g) not in index:
                raise InputError(f"{path}:{line}", r[gc], f"column {gc}: a grid of the shapes file")
            if d not in (1, 2, 3, 4, 5, 6):
                raise InputError(f"{path}:{line}", r[dc], f"column {dc}: a component 1-6 (T1, T2, T3, R1, R2, R3)")
            ij.append(6 * index[int(g)] + int(d) - 1)
        key = (min(ij), max(ij))
        if key in seen:
            raise InputError(f"{path}:{line}", r["value"], f"entry already given on line {seen[key]}; "
                             "each unordered pair (grid_i, dof_i), (grid_j, dof_j) at most once")
        seen[key] = line
        v = _num(path, line, "value", r["value"])
        m[ij[0], ij[1]] = v
        m[ij[1], ij[0]] = v
    return m


def _lumped_blocks(mass_matrix: np.ndarray, n_grid: int, tol: float = 1e-12):
    """Per grid (mass, offset, inertia) if ``mass_matrix`` is grid-lumped rigid bodies, else None."""
    scale = max(float(np.max(np.abs(mass_matrix))), 1e-300)
    out = []
    for ig in range(n_grid):
        sl = slice(6 * ig, 6 * ig + 6)
        b = mass_matrix[sl, sl]
        rest = mass_matrix[sl].copy()
        rest[:, sl] = 0.0
        if np.max(np.abs(rest)) > tol * scale:
            return None
        m = b[0, 0]
        if m == 0.0:
            if np.max(np.abs(b)) > tol * scale:
                return None
            out.append(None)
            continue
        cx = b[3:, :3] / m
        off = np.array([cx[2, 1], cx[0, 2], cx[1, 0]])
        inertia = np.diag(b[3:, 3:] - m * (cx.T @ cx))
        if np.max(np.abs(rigid_mass_matrix(m, off, inertia) - b)) > tol * scale:
            return None
        out.append((m, off, inertia))
    return out


def write_modal_csv(modal: ModalModel, modes_csv: str | Path, shapes_csv: str | Path,
                    masses_csv: str | Path | None = None, mass_matrix_csv: str | Path | None = None) -> None:
    """Write a :class:`ModalModel` in the CSV layout read by :func:`read_modal_csv`.

    ``masses_csv`` (CONM2-like grid masses) only for a grid-lumped mass matrix (rigid-body
    blocks with principal inertias on the axes, no coupling between grids; else
    ModelError); ``mass_matrix_csv`` writes any mass matrix exactly (upper triangle).
    """
    with open(modes_csv, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["mode", "frequency_hz", "generalized_mass", "damping_ratio"])
        for j in range(modal.n_modes):
            w.writerow([j + 1, repr(float(modal.omega[j] / (2 * np.pi))), repr(float(modal.modal_mass[j])),
                        repr(float(modal.damping[j]))])
    gids = modal.grid_ids or tuple(range(len(modal.grid_xyz)))
    with open(shapes_csv, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["mode", "grid", "x", "y", "z", "T1", "T2", "T3", "R1", "R2", "R3"])
        for j in range(modal.n_modes):
            for ig, g in enumerate(gids):
                w.writerow([j + 1, g, *map(lambda v: repr(float(v)), modal.grid_xyz[ig]),
                            *map(lambda v: repr(float(v)), modal.phi[6 * ig:6 * ig + 6, j])])
    if (masses_csv is not None or mass_matrix_csv is not None) and modal.mass_matrix is None:
        raise ModelError("masses_csv", None, "the modal model has no mass matrix")
    if masses_csv is not None:
        blocks = _lumped_blocks(modal.mass_matrix, len(gids))
        if blocks is None:
            raise ModelError("masses_csv", None, "the mass matrix is not grid-lumped (consistent element masses "
                             "couple grids): write it with mass_matrix_csv")
        with open(masses_csv, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["grid", "mass", "offset_x", "offset_y", "offset_z", "ixx", "iyy", "izz"])
            for g, blk in zip(gids, blocks):
                if blk is None:
                    continue
                m, off, inertia = blk
                w.writerow([g, repr(float(m)), *map(lambda v: repr(float(v)), off), *map(lambda v: repr(float(v)), inertia)])
    if mass_matrix_csv is not None:
        mm = modal.mass_matrix
        with open(mass_matrix_csv, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["grid_i", "dof_i", "grid_j", "dof_j", "value"])
            for i, j in zip(*np.nonzero(np.triu(mm))):
                w.writerow([gids[i // 6], i % 6 + 1, gids[j // 6], j % 6 + 1, repr(float(mm[i, j]))])


def modal_on_nodes(raw: ModalModel, nodes: np.ndarray, symmetric_nodes=(), where: str = "modes",
                   tol: float = 1e-3, check_tol: float = 1e-4) -> ModalModel:
    """Modes read from files (:func:`read_modal_csv`) on the beam nodes of an aircraft description.

    The chain splines the strips to the beam nodes and sums the cut loads over them, so the
    file's grids must be those nodes: each grid is matched to the node at its coordinates
    (within ``tol`` [m]), one grid per node. The rows of ``phi`` and of the mass matrix
    are put in node order. The rigid modes are replaced by the chain's own ``Tx, Tz`` (1 m)
    and ``Ry`` about the CG (1 rad, section 3.2), after checking that the file's leading
    modes span them (any basis and normalisation: Nastran's mass-normalised SUPORT modes
    about any point are accepted). Checked with relative tolerance ``check_tol``: elastic
    modes orthogonal to the rigid modes and to each other with respect to the mass matrix,
    with the file's generalised masses (the coupled equations, Eq. 11, take the structural
    matrices diagonal; the d'Alembert loads of force summation use the same masses), and
    symmetric (``uy, rx, rz`` zero at the symmetry-plane nodes).

    Parameters
    ----------
    raw : ModalModel
        As read from the files (rows in the file's grid order); needs its mass matrix.
    nodes : array (n_node, 3)
        Beam node coordinates [m].
    symmetric_nodes : sequence of int
        Nodes on the symmetry plane.
    where : str
        Prefix of error locations (the YAML path of the file set).

    Returns
    -------
    ModalModel
        ``source="file"``, ``grid_ids`` = the file's grid numbers in node order.
    """
    nodes = np.asarray(nodes, float)
    if raw.mass_matrix is None:
        raise InputError(where, None, "grid masses are needed (masses_csv or mass_matrix_csv): force summation "
                         "and the trim use them")
    if raw.n_rigid != 3:
        raise InputError(where, raw.n_rigid, "the symmetric half model has three rigid modes Tx, Tz, Ry")
    gxyz = raw.grid_xyz
    node_of = np.empty(len(gxyz), int)
    for ig, p in enumerate(gxyz):
        d = np.linalg.norm(nodes - p, axis=1)
        k = int(np.argmin(d))
        if d[k] > tol:
            raise InputError(f"{where}.shapes_csv", f"grid {raw.grid_ids[ig]} at {p.tolist()}",
                             f"grids are the beam nodes of the components (nearest node {nodes[k].tolist()} "
                             f"is {d[k]:.4g} m away, tolerance {tol} m)")
        node_of[ig] = k
    count = np.bincount(node_of, minlength=len(nodes))
    if np.any(count > 1):
        k = int(np.flatnonzero(count > 1)[0])
        raise InputError(f"{where}.shapes_csv", f"node {nodes[k].tolist()}", "one grid per beam node; "
                         f"grids {[raw.grid_ids[i] for i in np.flatnonzero(node_of == k)]} share it")
    if np.any(count == 0):
        k = int(np.flatnonzero(count == 0)[0])
        raise InputError(f"{where}.shapes_csv", f"beam node at {nodes[k].tolist()}",
                         f"every beam node needs a grid ({int(np.sum(count == 0))} of {len(nodes)} have none)")
    grid_of = np.argsort(node_of)                      # node k <- grid grid_of[k]
    dof = (6 * grid_of[:, None] + np.arange(6)[None, :]).ravel()
    phi = raw.phi[dof]
    mass = raw.mass_matrix[np.ix_(dof, dof)]
    total, cg = mass_properties(mass, nodes)
    rigid, names = rigid_body_modes(nodes, cg)
    # the file's rigid modes span Tx, Tz, Ry
    fr = phi[:, :3]
    coef, *_ = np.linalg.lstsq(rigid, fr, rcond=None)
    res = np.linalg.norm(fr - rigid @ coef, axis=0) / np.maximum(np.linalg.norm(fr, axis=0), 1e-300)
    if np.max(res) > check_tol or np.linalg.matrix_rank(coef, tol=check_tol * np.max(np.abs(coef))) < 3:
        raise InputError(f"{where}.shapes_csv", f"modes 1-3 (residual {np.max(res):.3g})",
                         "the three zero-frequency modes are the symmetric rigid-body modes Tx, Tz, Ry")
    el = phi[:, 3:]
    gm = np.asarray(raw.modal_mass[3:], float)
    if len(symmetric_nodes):
        sym = np.array([6 * n + d for n in symmetric_nodes for d in (1, 3, 5)])
        asym = np.max(np.abs(el[sym]), axis=0) / np.maximum(np.max(np.abs(el), axis=0), 1e-300)
        if np.max(asym) > check_tol:
            j = int(np.argmax(asym))
            raise InputError(f"{where}.shapes_csv", f"mode {j + 4}", f"symmetric modes only: uy, rx, rz vanish on "
                             f"the symmetry plane (relative {asym[j]:.3g})")
    mr = np.diag(rigid.T @ mass @ rigid)
    g_el = el.T @ mass @ el / np.sqrt(np.outer(gm, gm))
    cross = rigid.T @ mass @ el / np.sqrt(np.outer(mr, gm))
    dev_el = np.abs(g_el - np.eye(len(gm)))
    if dev_el.size and np.max(dev_el) > check_tol:
        i, j = np.unravel_index(int(np.argmax(dev_el)), dev_el.shape)
        raise InputError(f"{where}.modes_csv", f"modes {i + 4}, {j + 4}",
                         f"elastic modes orthogonal with respect to the masses, with the file's generalized_mass "
                         f"(phi_i' M phi_j / sqrt(m_i m_j) - delta_ij = {g_el[i, j] - (i == j):.3g}); "
                         "the masses do not belong to these modes")
    if cross.size and np.max(np.abs(cross)) > check_tol:
        i, j = np.unravel_index(int(np.argmax(np.abs(cross))), cross.shape)
        raise InputError(f"{where}.modes_csv", f"mode {j + 4}", f"free-free elastic modes are mass-orthogonal to "
                         f"the rigid mode {names[i]} (relative {cross[i, j]:.3g}); the masses do not belong to "
                         "these modes")
    phi = np.column_stack([rigid, el])
    modal_mass = np.r_[mr, gm]
    damping = np.r_[np.zeros(3), np.asarray(raw.damping[3:], float)]
    return ModalModel(nodes.copy(), phi, np.asarray(raw.omega, float).copy(), modal_mass, damping, 3, names, mass,
                      total, cg, tuple(int(raw.grid_ids[i]) for i in grid_of), "file")
