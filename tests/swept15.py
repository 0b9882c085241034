"""The 15-degree swept wing of NASA TN D-1824 (model D) as MSC Nastran's test problem PT145 models it.

A clamped aluminium plate wing (semispan 5.525 in, streamwise chord 2.0706 in, sweep 15 deg,
no taper) as ten bars along the mid-chord line, with the torsional inertia lumped at the
grids (CMASS2), doublet lattice of 6 spanwise x 4 chordwise boxes at Mach 0.45, density
0.967 x 1.145e-7 slinch/in^3, reference semichord 1.0353 in. The deck (``models/aero/pt145.bdf``)
and MSC Nastran 2020's output for it (``models/aero/pt145.f06``, KE-method flutter on three
modes) are in the BSD-3-licensed pyNastran repository (github.com/SteveDoyle2/pyNastran); the
figures below are copied from that output. Nastran's KE method takes the GAFs at the reduced
frequencies of its MKAERO1 entry (0.001, 0.1, 0.2) and interpolates them linearly in k
(FLUTTER IMETH = L). Its beam spline (SPLINE2) carries the boxes on arms normal to the bar
axis. Lengths and masses are converted to SI here. Used by tests/test_aero_flutter.py and
benchmarks/validation.py.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dzvload.aero.beam import BeamElement, BeamModel, constrained_modes

IN, SLINCH, PSI = 0.0254, 175.126836, 6894.757293      # m, kg, Pa per inch, slinch, psi
E, G, RHO_AL = 10.4e6 * PSI, 3.9e6 * PSI, 2.61e-4 * SLINCH / IN**3
AREA, I_FLAT, J_TORSION = 7.175e-2 * IN**2, 9.83e-6 * IN**4, 36.8e-6 * IN**4
I_GRID = 2.8e-6 * SLINCH * IN**2          # CMASS2 torsional inertia per grid [kg m^2] (half at the tip)
LENGTH, N_BARS = 5.72 * IN, 10            # bar axis length [m]
SWEEP = np.radians(15.0)
CHORD, MACH = 2.0706 * IN, 0.45
RHO = 0.967 * 1.145e-7 * SLINCH / IN**3  # [kg/m^3]
ROOT_LE = np.array([-1.03528, 0.0, 0.0]) * IN
TIP_LE = np.array([0.44517, 5.52512, 0.0]) * IN
MKAERO_K = (0.001, 0.1, 0.2)

#: Natural frequencies of the first five modes [Hz] (pt145.f06, real eigenvalues).
NASTRAN_MODES_HZ = (39.96147, 236.4137, 250.4423, 701.4011, 703.4198)
#: KE-method rows at k in [0.1, 0.2] (inside Nastran's GAF table): k, then per mode
#: (velocity [in/s], damping g, frequency [Hz]), modes in the order Nastran prints them.
NASTRAN_KE = (
    (0.1000, (2869.9957, -0.25238915, 44.119966), (6438.5398, 0.13658872, 98.978600), (17339.353, -0.12539420, 266.55499)),
    (0.1111, (2522.6876, -0.20643088, 43.089410), (6391.9643, 0.086104242, 109.17958), (15394.083, -0.10969243, 262.94255)),
    (0.1250, (2198.9038, -0.17008944, 42.254226), (6290.8529, 0.045013048, 120.88529), (13520.469, -0.095176038, 259.80990)),
    (0.1429, (1893.3191, -0.14006482, 41.580372), (6112.9079, 0.010861521, 134.24942), (11707.994, -0.081658724, 257.12663)),
    (0.1667, (1601.8100, -0.11433733, 41.041418), (5831.7574, -0.017230888, 149.42071), (9947.5742, -0.068990294, 254.87576)),
    (0.2000, (1321.1585, -0.091635831, 40.619898), (5412.4678, -0.038924506, 166.40993), (8230.6873, -0.057052865, 253.05797)),
)
#: Nastran's 1/k column gives the reduced frequencies to more digits than its k column.
NASTRAN_INV_K = (10.0, 9.00009, 8.0, 6.99986, 5.99988, 5.0)


@dataclass
class SweptWing:
    beam: BeamModel
    mass: np.ndarray    # the bars' consistent mass plus the grids' torsional inertia
    phi: np.ndarray     # the first clamped modes (n_dof, n)
    b: float            # reference semichord [m]


def swept_wing(n_modes: int = 3) -> SweptWing:
    """Clamped at the root grid, the in-plane DOFs held (Nastran's PS = 126 in the bar's frame)."""
    axis = np.array([np.sin(SWEEP), np.cos(SWEEP), 0.0])
    s = np.linspace(0.0, LENGTH, N_BARS + 1)
    nodes = s[:, None] * axis
    els = [BeamElement((i, i + 1), np.array([0, 0, 1.0]), E * AREA, G * J_TORSION, E * I_FLAT, 1e4 * E * I_FLAT,
                       mass=RHO_AL * AREA) for i in range(N_BARS)]
    bm = BeamModel(nodes, els)
    mass = bm.mass()
    for i in range(1, N_BARS + 1):
        r = slice(6 * i + 3, 6 * i + 6)
        mass[r, r] += (0.5 if i == N_BARS else 1.0) * I_GRID * np.outer(axis, axis)
    fixed = np.unique(np.r_[np.arange(6), [6 * i + d for i in range(N_BARS + 1) for d in (0, 1, 5)]])
    _, vec = constrained_modes(bm.stiffness(), mass, fixed)
    return SweptWing(bm, mass, vec[:, :n_modes], CHORD / 2)


def swept_dlm_gafs(g: SweptWing, ks, arm: str = "normal", kernel: str = "parabolic") -> np.ndarray:
    """Doublet-lattice GAFs (n_k, n, n) on Nastran's 6 x 4 boxes, no mirror image (SYMXZ = 0)."""
    from dzvload.aero import dlm

    corners = dlm.strip_boxes(ROOT_LE, TIP_LE, CHORD, CHORD, np.linspace(0.0, 1.0, 5), 6)
    n = len(corners)
    mesh = dlm.PanelMesh(corners, np.zeros(n, int), np.zeros(n, int), np.zeros(n), np.full((n, 2, 3), np.nan))
    axis = g.beam.nodes[-1] / np.linalg.norm(g.beam.nodes[-1])
    bar = LENGTH / N_BARS

    def rows(points):
        # the bar whose span (along the axis, or in y for a streamwise arm) holds the point
        station = points @ axis if arm == "normal" else points[:, 1] / np.cos(SWEEP)
        elem = np.clip((station // bar).astype(int), 0, N_BARS - 1)
        return np.einsum("nid,dm->nim", dlm.beam_spline(g.beam, elem, points, mesh.normal, arm=arm), g.phi)

    kin_j, kin_k = rows(mesh.collocation), rows(mesh.force_point)
    aic = dlm.SymmetricAic(mesh, MACH, kernel=kernel, symmetric=False)
    return np.array([np.einsum("nio,nid->od", kin_k, dlm.panel_loads(aic, k / g.b, kin_j, kin_k)[0]) for k in ks])


def nastran_interpolation(q_mk):
    """Nastran's IMETH = L: the GAFs at MKAERO_K, linear in k between neighbouring entries."""
    ks = np.asarray(MKAERO_K)

    def q_of_k(k):
        i = int(np.clip(np.searchsorted(ks, k) - 1, 0, len(ks) - 2))
        t = (k - ks[i]) / (ks[i + 1] - ks[i])
        return (1.0 - t) * q_mk[i] + t * q_mk[i + 1]

    return q_of_k


def nastran_crossing() -> tuple[float, float]:
    """Nastran's KE flutter point [m/s, rad/s]: the zero of g in its printed table, interpolated
    linearly between rows as :func:`dzvload.aero.flutter.first_crossing` does."""
    from dzvload.aero.flutter import first_crossing

    ks = 1.0 / np.asarray(NASTRAN_INV_K)
    tab = np.array([row[1:] for row in NASTRAN_KE])          # (k, mode, [V, g, f])
    pt = first_crossing(tab[:, :, 0] * IN, 2 * np.pi * tab[:, :, 2], tab[:, :, 1], ks)
    return pt.speed, pt.omega
