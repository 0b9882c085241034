"""A rigid flat plate on a pitch and a plunge spring: MSC Nastran's two-mode flutter deck in pyNastran.

The deck ``models/aero/2_mode_flutter/0012_flutter.bdf`` (with its includes ``geom.inc``,
``rigid_modes.inc``, ``aero_cards.inc`` and ``flutter_cards.inc``) and MSC Nastran 2005r2's
output for it (``0012_flutter.f06``) are in the BSD-3-licensed pyNastran repository
(github.com/SteveDoyle2/pyNastran); the figures below are copied from that output.

The model: an aluminium plate of chord 1 m, span 10 m and thickness 0.01 m (2800 kg/m^3;
84 CQUAD4 in 3 chordwise x 28 spanwise elements, lumped mass: a quarter of each element's at
each of its corners) tied by an RBE2 to one grid at the leading edge's root, where a plunge
and a pitch spring of 1e5 N/m and 1e5 N m/rad hold it. One doublet-lattice panel of 5
chordwise x 20 spanwise boxes covers the plate, no mirror image (AEROS/AESYM asymmetric),
Mach 0.5, reference chord 1 m (Nastran's reduced frequency ``omega c / 2V``). The flutter
solution (PKNL) follows a Mach 0.5 line through 98 densities, each with its own speed.

Used by tests/test_aero_flutter.py and benchmarks/validation.py.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

CHORD, SPAN, THICKNESS, RHO_AL = 1.0, 10.0, 0.01, 2800.0
K_PLUNGE, K_PITCH = 1e5, 1e5            # CELAS2 at the leading edge [N/m], [N m/rad]
MACH = 0.5
N_CHORD, N_SPAN = 5, 20                 # CAERO1 boxes
#: Chordwise grid lines of the plate (GRID x) [m]; the spanwise ones do not enter a rigid plate.
X_GRID = (0.0, 0.333, 0.667, 1.0)

#: Real eigenvalues of the two modes [rad/s] (0012_flutter.f06).
NASTRAN_MODES_RAD_S = (16.75782, 66.77897)
#: The PKNL flutter summary of the pitch mode (point 2) about its zero of damping: density
#: [kg/m^3], velocity [m/s], damping g, frequency [Hz].
NASTRAN_PKNL = (
    (0.369797, 147.627, -0.117491, 7.37812),
    (0.386688, 148.405, -0.118376, 6.92887),
    (0.404162, 149.179, -0.0245069, 6.24048),
    (0.422234, 149.949, 0.144985, 6.10296),
    (0.440918, 150.716, 0.257468, 6.06176),
)


@dataclass
class Plate:
    mass: np.ndarray        # (2, 2) about the spring grid: plunge h (up), pitch theta (nose up)
    stiffness: np.ndarray   # (2, 2)
    phi: np.ndarray         # (2, 2) mode shapes (columns) in (h, theta)
    b: float                # reference semichord [m]

    @property
    def modal(self) -> tuple[np.ndarray, np.ndarray]:
        """Generalised mass and stiffness of the two modes (diagonal)."""
        return self.phi.T @ self.mass @ self.phi, self.phi.T @ self.stiffness @ self.phi


def plate() -> Plate:
    """Lumped mass of the rigid plate about the leading edge; its two modes.

    A grid at ``x`` moves ``h - x theta`` (Nastran's rotation about +y, nose up), so the
    mass matrix is ``[[m, -S], [-S, I]]`` with the grids' first and second moments.
    """
    x = np.asarray(X_GRID)
    widths = np.diff(x)
    per_line = 0.5 * (np.r_[widths, 0.0] + np.r_[0.0, widths]) * SPAN * THICKNESS * RHO_AL
    m, s, i = per_line.sum(), per_line @ x, per_line @ x**2
    mass = np.array([[m, -s], [-s, i]])
    stiffness = np.diag([K_PLUNGE, K_PITCH])
    _, phi = scipy.linalg.eigh(stiffness, mass)
    return Plate(mass, stiffness, phi, CHORD / 2)


def plate_dlm_gafs(p: Plate, ks, kernel: str = "parabolic") -> np.ndarray:
    """Doublet-lattice GAFs (n_k, 2, 2) of the two modes on Nastran's 5 x 20 boxes."""
    from dzvload.aero import dlm

    mesh = dlm.rectangular_mesh(SPAN, CHORD, N_CHORD, N_SPAN)
    aic = dlm.SymmetricAic(mesh, MACH, kernel=kernel, symmetric=False)

    def rows(points):
        # rows h, alpha, x per physical DOF (h, theta), then per mode
        out = np.zeros((len(points), 3, 2))
        out[:, 0, 0] = 1.0
        out[:, 0, 1] = -points[:, 0]
        out[:, 1, 1] = 1.0
        return out @ p.phi

    kin_j, kin_k = rows(mesh.collocation), rows(mesh.force_point)
    return np.array([np.einsum("nio,nid->od", kin_k, dlm.panel_loads(aic, k / p.b, kin_j, kin_k)[0]) for k in ks])


def nastran_crossing() -> tuple[float, float, float]:
    """Nastran's flutter point on its Mach 0.5 line: density [kg/m^3], speed [m/s] and
    frequency [rad/s] at the zero of the printed damping, linear between its two rows."""
    tab = np.asarray(NASTRAN_PKNL)
    i = int(np.flatnonzero((tab[:-1, 2] < 0.0) & (tab[1:, 2] >= 0.0))[0])
    t = -tab[i, 2] / (tab[i + 1, 2] - tab[i, 2])
    rho, v, _, f = tab[i] + t * (tab[i + 1] - tab[i])
    return float(rho), float(v), float(2 * np.pi * f)
