"""Doublet-lattice generalised aerodynamic forces (Eq. 8-9) with the ``panelaero`` package.

The lifting surfaces of the strip model (same planform, chords, sweep and dihedral, see
:mod:`.aircraft`) are cut into trapezoidal boxes: every strip (one beam element) gets
``n_chord`` x ``n_span`` boxes with streamwise side edges. On the surface carrying the
elevator the hinge line (constant chord fraction) is a box edge. A box carries a doublet
line at its quarter chord and a collocation point at its three-quarter chord (Albano &
Rodden 1969; Rodden, Taylor & McIntosh 1998); ``panelaero`` (Voss 2020, DLR-IB-AE-GO-2020-137)
gives the influence matrix ``A_jj`` (steady vortex-lattice part plus the oscillatory
doublet-lattice increment, parabolic or quartic kernel approximation) with

    A_jj(k) dcp_j = -w_j,        w_j = alpha_j - i (omega / V) h_j

(``dcp`` the lifting pressure coefficient along the box normal, ``w`` the normalwash per
unit speed: the streamwise slope ``alpha`` (nose up) and the normal displacement ``h`` (up)
of the collocation point for harmonic motion ``e^{i omega t}``).

Symmetric half model: the boxes are mirrored to ``y < 0`` (defined left to right, normals
up, as ``panelaero`` expects) and the symmetric influence matrix is
``A_sym = A_RR + A_RL``. ``panelaero``'s own ``xz_symmetry`` option is not used: its
mirrored boxes are upside down, and its oscillatory part then disagrees with the
explicitly mirrored full-span lattice.

Reduced frequency: dzvload's ``k = omega b_ref / V`` (Eq. 8, ``b_ref = c_ref / 2``);
``panelaero`` takes ``omega / V`` [1/m], i.e. ``k / b_ref``. Mach number: the flight
condition's (compressible kernel, Prandtl-Glauert steady part).

Spline (structure -> aerodynamics): every box point is attached to the beam element of
its strip. The element's own interpolation (linear axial and torsion, cubic Hermite
bending, :func:`.beam.shape_functions`) gives the displacement and rotation of the beam
axis at the point's spanwise station, and a streamwise rigid arm carries them to the
point (:func:`beam_spline` also has arms normal to the axis, the beam-spline convention of
swept-wing models such as MSC Nastran's SPLINE2; `docs/validation.md` compares the two on a
swept wing). The transpose maps box forces back to the nodal DOFs, so that
``Q_hh(ik) = Phi^T G_k^T S A_jj^-1 G_j Phi`` (Eq. 9; ``S`` box area times normal).

Chordwise forces follow the trim state as in :mod:`.strip` (lift tilt, lift projection by
the trim angle of attack, airspeed change), with each box's lift from the doublet-lattice
trim (:func:`dzvload.aero.trim.trim`; a strip trim's lift is spread over the boxes like the
steady angle-of-attack loading) and each strip's drag spread by area.
"""

from __future__ import annotations

import copy
import weakref
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from dzvload.errors import InputError, ModelError

_XHAT = np.array([1.0, 0.0, 0.0])


# --------------------------------------------------------------------------- panelaero
def _panelaero():
    """Import ``panelaero`` (VLM, DLM) without its global ``numpy.seterr(all='ignore')``."""
    saved = np.geterr()
    try:
        from panelaero import DLM, VLM
    except ImportError:
        raise InputError("aero.method", "dlm", "the doublet-lattice method needs the panelaero package "
                         "(pip install 'dzvload[dlm]'), or use method: strip") from None
    finally:
        np.seterr(**saved)
    return VLM, DLM


# --------------------------------------------------------------------------- mesh
@dataclass(frozen=True)
class PanelMesh:
    """Trapezoidal aerodynamic boxes of the right half (y >= 0).

    Attributes (n = number of boxes)
    ----------
    corners : (n, 4, 3)
        Corner points [m]: 1 leading edge inboard, 2 trailing edge inboard, 3 trailing edge
        outboard, 4 leading edge outboard (x aft, y right, z up).
    strip : (n,) int
        Strip (beam element of a lifting surface) of each box; -1 when not tied to one.
    element : (n,) int
        Beam element the box is splined to (-1: none).
    flap : (n,) float
        Share of the box span on the control surface, for boxes aft of the hinge [-].
    hinge : (n, 2, 3)
        Hinge line ends (inboard, outboard) of the control surface boxes [m] (nan elsewhere).
    """

    corners: np.ndarray
    strip: np.ndarray
    element: np.ndarray
    flap: np.ndarray
    hinge: np.ndarray

    @property
    def n(self) -> int:
        return self.corners.shape[0]

    @property
    def p1(self) -> np.ndarray:
        """Inboard end of the quarter-chord doublet line."""
        c = self.corners
        return c[:, 0] + 0.25 * (c[:, 1] - c[:, 0])

    @property
    def p3(self) -> np.ndarray:
        """Outboard end of the quarter-chord doublet line."""
        c = self.corners
        return c[:, 3] + 0.25 * (c[:, 2] - c[:, 3])

    @property
    def force_point(self) -> np.ndarray:
        """Mid-span point of the doublet line (quarter chord): where the box load acts."""
        return 0.5 * (self.p1 + self.p3)

    @property
    def collocation(self) -> np.ndarray:
        """Mid-span three-quarter-chord point: where the normalwash is imposed."""
        c = self.corners
        le = 0.5 * (c[:, 0] + c[:, 3])
        te = 0.5 * (c[:, 1] + c[:, 2])
        return le + 0.75 * (te - le)

    @property
    def chord(self) -> np.ndarray:
        """Streamwise box chord at mid-span [m]."""
        c = self.corners
        return 0.5 * (np.linalg.norm(c[:, 1] - c[:, 0], axis=1) + np.linalg.norm(c[:, 2] - c[:, 3], axis=1))

    @property
    def normal(self) -> np.ndarray:
        """Unit normal (up for boxes defined left to right)."""
        c = self.corners
        nv = np.cross(c[:, 2] - c[:, 0], c[:, 3] - c[:, 1])
        return nv / np.linalg.norm(nv, axis=1)[:, None]

    @property
    def area(self) -> np.ndarray:
        """Box area [m^2]."""
        c = self.corners
        return 0.5 * np.linalg.norm(np.cross(c[:, 2] - c[:, 0], c[:, 3] - c[:, 1]), axis=1)

    @property
    def span_axis(self) -> np.ndarray:
        """Unit spanwise axis normal x (pitch axis, nose up positive)."""
        s = np.cross(self.normal, _XHAT)
        return s / np.linalg.norm(s, axis=1)[:, None]


def strip_boxes(le_in, le_out, chord_in: float, chord_out: float, chord_edges, n_span: int) -> np.ndarray:
    """Corners of the boxes of one streamwise strip (a trapezoid with streamwise sides).

    Parameters
    ----------
    le_in, le_out : array (3,)
        Leading-edge points of the inboard and outboard strip edges [m].
    chord_in, chord_out : float
        Streamwise chords there [m].
    chord_edges : array
        Chordwise box edges as fractions of the local chord, from 0 to 1.
    n_span : int
        Boxes across the strip.

    Returns
    -------
    array (n_span * n_chord, 4, 3)
        Spanwise-major, chordwise-minor order.
    """
    le_in, le_out = np.asarray(le_in, float), np.asarray(le_out, float)
    f = np.asarray(chord_edges, float)
    out = []
    for i in range(n_span):
        ta, tb = i / n_span, (i + 1) / n_span
        la, lb = le_in + ta * (le_out - le_in), le_in + tb * (le_out - le_in)
        ca, cb = chord_in + ta * (chord_out - chord_in), chord_in + tb * (chord_out - chord_in)
        for j in range(len(f) - 1):
            out.append([la + f[j] * ca * _XHAT, la + f[j + 1] * ca * _XHAT,
                        lb + f[j + 1] * cb * _XHAT, lb + f[j] * cb * _XHAT])
    return np.array(out, float)


def rectangular_mesh(semispan: float, chord: float, n_chord: int, n_span: int, x_le: float = 0.0,
                     spacing: str = "uniform") -> PanelMesh:
    """Flat unswept rectangular half wing from y = 0 to ``semispan`` (test and check cases).

    ``spacing="cosine"`` clusters the spanwise edges towards the tip (``y = s sin(pi t / 2)``).
    """
    if spacing == "cosine":
        ys = semispan * np.sin(0.5 * np.pi * np.linspace(0.0, 1.0, n_span + 1))
    else:
        ys = np.linspace(0.0, semispan, n_span + 1)
    edges = np.linspace(0.0, 1.0, n_chord + 1)
    corners = np.concatenate([strip_boxes([x_le, ys[i], 0.0], [x_le, ys[i + 1], 0.0], chord, chord, edges, 1)
                              for i in range(n_span)])
    n = corners.shape[0]
    return PanelMesh(corners, np.repeat(np.arange(n_span), n_chord), np.full(n, -1), np.zeros(n),
                     np.full((n, 2, 3), np.nan))


def _chord_edges(n_chord: int, flap_fraction: float | None) -> np.ndarray:
    if flap_fraction is None:
        return np.linspace(0.0, 1.0, n_chord + 1)
    n_flap = min(max(1, int(round(n_chord * flap_fraction))), n_chord - 1)
    hinge = 1.0 - flap_fraction
    return np.r_[np.linspace(0.0, hinge, n_chord - n_flap + 1), np.linspace(hinge, 1.0, n_flap + 1)[1:]]


def aircraft_mesh(ac, n_chord: int, n_span: int) -> PanelMesh:
    """Boxes on the lifting surfaces of an :class:`~.aircraft.Aircraft` (one strip per element).

    The planform is the strip model's: beam axis at ``axis_chord_fraction`` of the chord,
    chords linear between stations, the element end points giving span, sweep and dihedral.
    """
    cfg = ac.config
    if n_chord < 1 or n_span < 1:
        raise InputError("aero.dlm_panels", [n_chord, n_span], "positive box counts (chordwise, spanwise)")
    elev = cfg.controls["elevator"]
    xyz = ac.beam.nodes
    corners, strip_of, elem_of, flap, hinge = [], [], [], [], []
    i_strip = 0
    for comp in cfg.components:
        if comp.lifting is None:
            continue
        has_flap = comp.name == elev.component
        if has_flap and n_chord < 2:
            raise InputError("aero.dlm_panels", [n_chord, n_span],
                             f"at least 2 chordwise boxes on {comp.name}, so that the elevator hinge is a box edge")
        edges = _chord_edges(n_chord, elev.chord_fraction if has_flap else None)
        f_axis = comp.lifting.axis_chord_fraction
        elems = ac.component_elements[comp.name]
        seg_of = [(iseg, j, nel) for iseg, nel in enumerate(comp.elements) for j in range(nel)]
        if len(seg_of) != len(elems):
            raise ModelError("aero.dlm", comp.name, "strip/element bookkeeping mismatch")
        for ie, (iseg, j, nel) in zip(elems, seg_of):
            sa, sb = comp.stations[iseg], comp.stations[iseg + 1]
            n1, n2 = ac.beam.elements[ie].nodes
            c1 = sa.chord + (sb.chord - sa.chord) * j / nel
            c2 = sa.chord + (sb.chord - sa.chord) * (j + 1) / nel
            if abs(0.5 * (c1 + c2) - 2.0 * ac.strips.b[i_strip]) > 1e-9 * max(c1, c2):
                raise ModelError("aero.dlm", comp.name, "box chords do not match the strip chords")
            le1 = xyz[n1] - f_axis * c1 * _XHAT
            le2 = xyz[n2] - f_axis * c2 * _XHAT
            if xyz[n2, 1] < xyz[n1, 1]:  # boxes run left to right
                le1, le2, c1, c2 = le2, le1, c2, c1
            box = strip_boxes(le1, le2, c1, c2, edges, n_span)
            corners.append(box)
            strip_of += [i_strip] * len(box)
            elem_of += [ie] * len(box)
            nb = len(edges) - 1
            j_hinge = int(np.argmin(np.abs(edges - (1.0 - elev.chord_fraction)))) if has_flap else nb
            for i in range(n_span):
                row = box[i * nb:(i + 1) * nb]
                ya, yb = row[0, 0, 1], row[0, 3, 1]
                ov = max(0.0, min(yb, elev.y_range[1]) - max(ya, elev.y_range[0])) if has_flap else 0.0
                for jb in range(nb):
                    on_flap = jb >= j_hinge and ov > 0.0
                    flap.append(ov / (yb - ya) if on_flap else 0.0)
                    # hinge line: leading edge of the row's first box aft of the hinge
                    hinge.append([row[j_hinge, 0], row[j_hinge, 3]] if on_flap else np.full((2, 3), np.nan))
            i_strip += 1
    if i_strip != ac.strips.n:
        raise ModelError("aero.dlm", i_strip, f"{ac.strips.n} strips expected")
    fl = np.array(flap)
    if not np.any(fl > 0):
        raise InputError("controls.elevator.y_range", list(elev.y_range), "covers no aerodynamic box")
    return PanelMesh(np.concatenate(corners), np.array(strip_of), np.array(elem_of), fl, np.array(hinge, float))


# --------------------------------------------------------------------------- spline
def beam_spline(beam, elements: np.ndarray, points: np.ndarray, normals: np.ndarray,
                arm: str = "streamwise") -> np.ndarray:
    """Kinematic rows ``[h, alpha, x] = G u`` of aerodynamic points on beam elements.

    Each point is carried by a rigid arm from the beam axis of its element; the axis motion
    there is the element's own interpolation (linear axial/torsion, cubic Hermite bending).
    ``alpha`` is the streamwise slope of the interpolated surface, ``-dh/dx``.

    Parameters
    ----------
    beam : BeamModel
    elements : array (n,) int
        Element index of every point.
    points : array (n, 3)
        Point coordinates [m].
    normals : array (n, 3)
        Unit surface normals (up).
    arm : {"streamwise", "normal"}
        ``"streamwise"``: the arm runs streamwise from the axis point at the same spanwise
        station (the strips' convention, :mod:`.strip`); ``alpha`` is then the arm's
        rotation. ``"normal"``: the arm is normal to the beam axis (ribs square to a swept
        spar, the beam-spline convention of MSC Nastran's SPLINE2); on a swept axis the
        slope then also carries the twist gradient, ``d(theta)/ds`` times the arm's
        streamwise change of station. The projection of every point should fall on its
        element; beyond the element's ends it is held at the nearest end.

    Returns
    -------
    array (n, 3, n_dof)
        Rows: ``h`` normal displacement (up), ``alpha`` rotation about the spanwise axis
        ``normal x x`` (nose up), ``x`` chordwise displacement (aft).
    """
    from dzvload.aero.beam import element_frame, shape_function_slopes, shape_functions

    if arm not in ("streamwise", "normal"):
        raise InputError("aero.spline_arm", arm, "streamwise or normal")
    n = len(points)
    g = np.zeros((n, 3, beam.n_dof))
    for i in range(n):
        e = beam.elements[int(elements[i])]
        a, b = e.nodes
        xa, xb = beam.nodes[a], beam.nodes[b]
        r = element_frame(xa, xb, e.up)
        length = float(np.linalg.norm(xb - xa))
        d = xb - xa
        if arm == "streamwise":
            dyz = d[1:] @ d[1:]
            xi = float(np.clip((points[i, 1:] - xa[1:]) @ d[1:] / dyz, 0.0, 1.0)) if dyz > 0 else 0.5
        else:
            xi = float(np.clip((points[i] - xa) @ d / (d @ d), 0.0, 1.0))
        axis_pt = xa + xi * d
        sf = shape_functions(xi, length)
        t = scipy.linalg.block_diag(r, r, r, r)
        gu = r.T @ sf[0:3] @ t        # (3, 12) translation of the axis point, global axes
        gt = r.T @ sf[3:6] @ t        # (3, 12) rotation
        lever = points[i] - axis_pt
        nrm = normals[i]
        span = np.cross(nrm, _XHAT)
        span /= np.linalg.norm(span)
        idx = np.r_[6 * a:6 * a + 6, 6 * b:6 * b + 6]
        # u_P = u_A + theta x lever  ->  d . u_P = d . u_A + theta . (lever x d)
        g[i, 0, idx] = nrm @ gu + np.cross(lever, nrm) @ gt
        g[i, 2, idx] = _XHAT @ gu + np.cross(lever, _XHAT) @ gt
        if arm == "streamwise":
            g[i, 1, idx] = span @ gt
        else:
            # -dh/dx: the axis station moves by ds/dx = t.x, the lever by x - t (t.x)
            tan = d / length
            ds_dx = float(tan @ _XHAT) if 0.0 < xi < 1.0 else 0.0
            sd = shape_function_slopes(xi, length)
            du, dt = r.T @ sd[0:3] @ t, r.T @ sd[3:6] @ t
            dlever = _XHAT - ds_dx * tan
            g[i, 1, idx] = -(ds_dx * (nrm @ du + np.cross(lever, nrm) @ dt) + np.cross(dlever, nrm) @ gt)
    return g


# --------------------------------------------------------------------------- AIC
def _aerogrid(mesh: PanelMesh, mirror: bool, scale: float = 1.0) -> dict:
    """``panelaero`` aerogrid of the boxes (lengths times ``scale``), optionally with their mirror images appended."""
    p1, p3, pl, pj = (scale * p for p in (mesh.p1, mesh.p3, mesh.force_point, mesh.collocation))
    nrm, area, chord = mesh.normal, scale**2 * mesh.area, scale * mesh.chord
    if mirror:
        m = np.array([1.0, -1.0, 1.0])
        # mirrored boxes defined left to right: the outboard end becomes the first point
        p1, p3 = np.vstack([p1, p3 * m]), np.vstack([p3, p1 * m])
        pl, pj = np.vstack([pl, pl * m]), np.vstack([pj, pj * m])
        nrm = np.vstack([nrm, nrm * m])
        area, chord = np.r_[area, area], np.r_[chord, chord]
    return {"offset_j": pj.copy(), "offset_k": pl.copy(), "offset_l": pl.copy(), "offset_P1": p1.copy(),
            "offset_P3": p3.copy(), "N": nrm.copy(), "A": area.copy(), "l": chord.copy(), "n": len(area)}


class SymmetricAic:
    """Factorised influence matrices of a box mesh, computed once per reduced frequency.

    Symmetric half model: ``A_sym = A_RR + A_RL`` of the mesh and its mirror image.

    Parameters
    ----------
    mesh : PanelMesh
        Right-half boxes (mirrored internally unless ``symmetric`` is False).
    mach : float
        Mach number, 0 <= Ma < 1.
    kernel : {"parabolic", "quartic"}
        Doublet-lattice kernel approximation (Rodden et al. 1971 / 1998).
    symmetric : bool
        False: the boxes alone (no mirror image), e.g. a full-span wing meshed explicitly.
    """

    def __init__(self, mesh: PanelMesh, mach: float, kernel: str = "parabolic", symmetric: bool = True):
        if not 0.0 <= mach < 1.0:
            raise InputError("flight.mach", mach, "the doublet-lattice method is subsonic: 0 <= Mach < 1")
        if kernel not in ("parabolic", "quartic"):
            raise InputError("aero.dlm_kernel", kernel, "parabolic or quartic")
        self._vlm, self._dlm = _panelaero()
        self.mesh, self.mach, self.kernel, self.symmetric = mesh, float(mach), kernel, symmetric
        # A_jj is dimensionless and invariant under a uniform scaling of the geometry (with
        # omega/V scaled inversely); panelaero's vortex-lattice part drops induced velocities
        # below an absolute 1e-5 (in length units^2), so the boxes are scaled to a smallest
        # dimension of 1 before they are handed over.
        c = mesh.corners
        width = np.linalg.norm((c[:, 3] - c[:, 0])[:, 1:], axis=1)
        size = float(min(mesh.chord.min(), width.min()))
        if not size > 0.0:
            raise ModelError("aero.dlm", size, "degenerate aerodynamic box (zero chord or span)")
        self._scale = 1.0 / size
        self._grid = _aerogrid(mesh, symmetric, self._scale)
        with np.errstate(all="ignore"):
            self._steady = self._vlm.calc_Ajj(copy.deepcopy(self._grid), self.mach)[0]
        self._lu: dict[float, tuple] = {}

    def matrix(self, k_per_m: float) -> np.ndarray:
        """``A_jj`` (symmetric part) at ``omega / V = k_per_m`` [1/m]: normalwash per pressure coefficient."""
        k = float(k_per_m)
        if not (np.isfinite(k) and k >= 0.0):
            raise InputError("aero.k", k, "finite reduced frequencies >= 0")
        a = self._steady.astype(complex)
        if k > 0.0:
            with np.errstate(all="ignore"):
                a = a + self._dlm.calc_Ajj(copy.deepcopy(self._grid), self.mach, k / self._scale,
                                           method=self.kernel)
        n = self.mesh.n
        a = a[:n, :n] + a[:n, n:] if self.symmetric else a
        if not np.all(np.isfinite(a)):
            raise ModelError("aero.dlm", k, "non-finite influence coefficients (check the box geometry)")
        return a

    def pressure(self, k_per_m: float, w: np.ndarray) -> np.ndarray:
        """Lifting pressure coefficients ``dcp = -A^-1 w`` (``w`` shape (n, ...), per unit speed)."""
        k = float(k_per_m)
        if k not in self._lu:
            self._lu[k] = scipy.linalg.lu_factor(self.matrix(k))
        w = np.asarray(w, complex)
        shape = w.shape
        return -scipy.linalg.lu_solve(self._lu[k], w.reshape(shape[0], -1)).reshape(shape)


def normalwash(kin_j: np.ndarray, k_per_m: float) -> np.ndarray:
    """``w = alpha - i (omega/V) h`` at the collocation points; ``kin_j`` (n, 3, m) rows h, alpha, x."""
    return kin_j[:, 1, :] - 1j * k_per_m * kin_j[:, 0, :]


def flap_normalwash(mesh: PanelMesh, k_per_m: float) -> np.ndarray:
    """Normalwash per rad of control-surface rotation about its hinge line (trailing edge down)."""
    w = np.zeros(mesh.n, complex)
    idx = np.flatnonzero(mesh.flap > 0)
    if idx.size == 0:
        return w
    h0, h1 = mesh.hinge[idx, 0], mesh.hinge[idx, 1]
    axis = (h1 - h0) / np.linalg.norm(h1 - h0, axis=1)[:, None]   # outboard: TE down is positive
    pj = mesh.collocation[idx]
    # hinge point at the collocation point's spanwise station (streamwise arm)
    d = h1 - h0
    t = np.einsum("ij,ij->i", pj[:, 1:] - h0[:, 1:], d[:, 1:]) / np.einsum("ij,ij->i", d[:, 1:], d[:, 1:])
    arm = pj - (h0 + t[:, None] * d)
    nrm, span = mesh.normal[idx], mesh.span_axis[idx]
    slope = np.einsum("ij,ij->i", span, axis)                      # alpha = span . theta
    disp = np.einsum("ij,ij->i", np.cross(arm, nrm), axis)          # h = n . (theta x arm)
    w[idx] = mesh.flap[idx] * (slope - 1j * k_per_m * disp)
    return w


def panel_loads(aic: SymmetricAic, k_per_m: float, kin_j: np.ndarray, kin_k: np.ndarray, w_ctrl: np.ndarray | None = None,
                trim_lift=None, trim_drag=None, alpha0: float = 0.0) -> tuple[np.ndarray, np.ndarray | None]:
    """Box loads ``[F_normal, 0, F_x]`` per dynamic pressure at one reduced frequency.

    Parameters
    ----------
    aic : SymmetricAic
    k_per_m : float
        ``omega / V`` [1/m] (dzvload's ``k / b_ref``, Eq. 8).
    kin_j, kin_k : arrays (n, 3, m)
        Rows h, alpha, x of the collocation and force points per input (``G Phi`` of Eq. 9).
    w_ctrl : array (n,), optional
        Normalwash of a control surface per rad.
    trim_lift, trim_drag : arrays (n,), optional
        Trim normal force and drag of every box per dynamic pressure [m^2] (chordwise terms).
    alpha0 : float
        Trim angle of attack of the body axes [rad].

    Returns
    -------
    f : complex (n, 3, m)
    f_ctrl : complex (n, 3) or None
    """
    kpm = float(k_per_m)
    mesh = aic.mesh
    sn = mesh.area
    m = kin_j.shape[2]
    w = normalwash(kin_j, kpm)
    cols = w if w_ctrl is None else np.column_stack([w, w_ctrl])
    cp = aic.pressure(kpm, cols)
    f = np.zeros((mesh.n, 3, m), complex)
    f[:, 0, :] = sn[:, None] * cp[:, :m]
    fc = None
    if w_ctrl is not None:
        fc = np.zeros((mesh.n, 3), complex)
        fc[:, 0] = sn * cp[:, m]
    if trim_lift is not None:
        ik = 1j * kpm
        l0 = np.asarray(trim_lift, float)
        d0 = np.zeros(mesh.n) if trim_drag is None else np.asarray(trim_drag, float)
        f[:, 2, :] = l0[:, None] * ik * kin_k[:, 0, :] - alpha0 * f[:, 0, :] - 2.0 * d0[:, None] * ik * kin_k[:, 2, :]
        f[:, 0, :] += -2.0 * l0[:, None] * ik * kin_k[:, 2, :]
        if fc is not None:
            fc[:, 2] = -alpha0 * fc[:, 0]
    return f, fc


# --------------------------------------------------------------------------- aircraft GAF
@dataclass
class DlmModel:
    """Frequency-independent DLM data of an aircraft: boxes, spline rows, influence matrices."""

    mesh: PanelMesh
    kin_j: np.ndarray       # (n, 3, n_dof) rows h, alpha, x at the collocation points
    kin_k: np.ndarray       # (n, 3, n_dof) at the force points
    aic: SymmetricAic
    lift_share: np.ndarray  # (n,) box share of its strip's steady angle-of-attack lift
    area_share: np.ndarray  # (n,) box share of its strip's area


# keyed by the beam model (shared by an Aircraft and its dataclasses.replace copies)
_CACHE: dict[int, tuple[weakref.ref, tuple, DlmModel]] = {}
# influence matrices by box geometry, Mach number and kernel: an aircraft that differs only in its
# masses or stiffnesses (a tuning loop, a second command in one process) reuses them
_AIC_CACHE: dict[tuple, SymmetricAic] = {}
#: Influence-matrix sets kept (each holds its LU factors, about 1.3 MB per reduced frequency at 288 boxes).
AIC_CACHE_SIZE = 2


def _aic(mesh: PanelMesh, mach: float, kernel: str) -> SymmetricAic:
    key = (tuple(np.ascontiguousarray(getattr(mesh, f)).tobytes()
                 for f in ("corners", "collocation", "force_point", "normal", "area", "chord")),
           mesh.n, float(mach), kernel)
    aic = _AIC_CACHE.pop(key, None) or SymmetricAic(mesh, mach, kernel)
    _AIC_CACHE[key] = aic                      # most recently used last
    while len(_AIC_CACHE) > AIC_CACHE_SIZE:
        del _AIC_CACHE[next(iter(_AIC_CACHE))]
    return aic


def dlm_model(ac) -> DlmModel:
    """The DLM data of ``ac``, reused while the beam, the surfaces and the settings are the same."""
    cfg = ac.config
    key = (tuple(cfg.aero.dlm_panels), cfg.aero.dlm_kernel, ac.flight.mach,
           cfg.model_dump_json(include={"components", "controls"}))
    hit = _CACHE.get(id(ac.beam))
    if hit is not None and hit[0]() is ac.beam and hit[1] == key:
        return hit[2]
    mesh = aircraft_mesh(ac, *cfg.aero.dlm_panels)
    kin_j = beam_spline(ac.beam, mesh.element, mesh.collocation, mesh.normal)
    kin_k = beam_spline(ac.beam, mesh.element, mesh.force_point, mesh.normal)
    aic = _aic(mesh, ac.flight.mach, cfg.aero.dlm_kernel)
    # steady angle-of-attack loading (uniform unit normalwash), to spread each strip's trim lift
    load = mesh.area * aic.pressure(0.0, np.ones(mesh.n)).real
    lift_share = np.zeros(mesh.n)
    area_share = np.zeros(mesh.n)
    for s in range(ac.strips.n):
        sel = mesh.strip == s
        area_share[sel] = mesh.area[sel] / mesh.area[sel].sum()
        tot = load[sel].sum()
        lift_share[sel] = load[sel] / tot if tot > 0 else area_share[sel]
    model = DlmModel(mesh, kin_j, kin_k, aic, lift_share, area_share)
    for dead in [kk for kk, v in _CACHE.items() if v[0]() is None]:
        del _CACHE[dead]
    _CACHE[id(ac.beam)] = (weakref.ref(ac.beam), key, model)
    return model


def aircraft_gaf(ac, modal, tr=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """DLM GAFs of the modes and the elevator, and of the cut loads, at the configured k (Eq. 8-9).

    ``Q_hh(ik) = Phi^T G_k^T S A_jj(k)^-1 G_j Phi`` per dynamic pressure (Eq. 9), at
    ``k = omega b_ref / V`` (Eq. 8); the elevator column from the hinge rotation's
    normalwash; the cut-load rows from the same box loads through ``R_out G_k^T``.

    Parameters
    ----------
    ac : Aircraft
    modal : ModalModel
        Modes of the mass case (rigid Tx, Tz, Ry first).
    tr : TrimResult, optional
        Trim state for the chordwise terms: the boxes' trim lift (a strip trim's spread over
        them like the steady loading) and the strips' drag spread by area.

    Returns
    -------
    k : array (n_k,)
    q_hh : complex (n_k, n_modes, n_modes + 1)
        Generalised forces per q (modes, then the elevator column).
    q_load : complex (n_k, 6, n_modes + 1)
        Aerodynamic cut loads per q (Fx, Fy, Fz, Mx, My, Mz about the cut node).
    """
    from dzvload.aero.aircraft import cut_resultant

    dm = dlm_model(ac)
    ks = np.asarray(ac.config.aero.k, float)
    phi = modal.phi
    kin_j = np.einsum("nid,dm->nim", dm.kin_j, phi)
    kin_m = np.einsum("nid,dm->nim", dm.kin_k, phi)
    r_out = cut_resultant(ac.beam, ac.outboard_nodes, ac.cut_node)
    kin_out = np.concatenate([kin_m, np.einsum("nid,ld->nil", dm.kin_k, r_out)], axis=2)
    trim_kw = {}
    if tr is not None:
        strip = dm.mesh.strip
        # a doublet-lattice trim gives each box's lift; a strip trim's is spread like the steady loading
        lift = tr.box_lift if tr.box_lift is not None else np.asarray(tr.strip_lift)[strip] * dm.lift_share
        trim_kw = dict(trim_lift=lift, trim_drag=np.asarray(tr.strip_drag)[strip] * dm.area_share, alpha0=tr.alpha)
    nm = modal.n_modes
    q_hh = np.zeros((len(ks), nm, nm + 1), complex)
    q_l = np.zeros((len(ks), 6, nm + 1), complex)
    for i, k in enumerate(ks):
        kpm = float(k) / ac.b_ref
        f, fc = panel_loads(dm.aic, kpm, kin_j, kin_m, flap_normalwash(dm.mesh, kpm), **trim_kw)
        qi = np.einsum("nio,nid->od", kin_out, f)
        qc = np.einsum("nio,ni->o", kin_out, fc)
        q_hh[i, :, :nm] = qi[:nm]
        q_hh[i, :, nm] = qc[:nm]
        q_l[i, :, :nm] = qi[nm:]
        q_l[i, :, nm] = qc[nm:]
    return ks, q_hh, q_l
