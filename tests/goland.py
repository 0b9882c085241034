"""The Goland wing (Goland 1945, J. Appl. Mech. 12(4)) as a clamped beam model, shared by the flutter tests.

Semispan 6.096 m, chord 1.8288 m, elastic axis 33 % and CG 43 % chord, 35.71 kg/m, pitch
inertia 8.64 kg m about the elastic axis, EI 9.77e6 N m^2, GJ 0.987e6 N m^2.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dzvload.aero.beam import BeamElement, BeamModel, constrained_modes

LENGTH, CHORD = 6.096, 1.8288


@dataclass
class Goland:
    beam: BeamModel
    ys: np.ndarray      # node stations along the span [m]
    phi: np.ndarray     # the first four clamped modes (n_dof, 4)
    b: float            # semichord [m]


def goland_wing(n: int = 16) -> Goland:
    """Clamped at y = 0, ``n`` elements; CG 0.1 c aft of the elastic axis."""
    ei, gj, m = 9.77e6, 0.987e6, 35.71
    b, e = CHORD / 2, 0.1 * CHORD
    ys = np.linspace(0, LENGTH, n + 1)
    nodes = np.column_stack([np.zeros(n + 1), ys, np.zeros(n + 1)])
    els = [BeamElement((i, i + 1), np.array([0, 0, 1.0]), 1e10, gj, ei, 1e4 * ei, mass=m, cg=(-e, 0.0),
                       inertia=(8.64 - m * e * e, 0, 0)) for i in range(n)]
    bm = BeamModel(nodes, els)
    _, vec = constrained_modes(bm.stiffness(), bm.mass(), np.arange(6))
    return Goland(bm, ys, vec[:, :4], b)


def strip_gafs(g: Goland, ks) -> np.ndarray:
    """Strip-theory (Theodorsen) GAFs of the wing's modes at the reduced frequencies ``ks`` (n_k, 4, 4)."""
    from dzvload.aero.strip import Strips, generalized_aic, spline_rows

    bm, ys, b = g.beam, g.ys, g.b
    n = len(ys) - 1
    kin = np.array([spline_rows([0, 0.5 * (ys[i] + ys[i + 1]), 0], [0, 0, 1], [0, 1, 0], bm.nodes, [i, i + 1],
                                [0.5, 0.5], bm.n_dof) for i in range(n)])
    st = Strips(None, None, None, np.full(n, b), np.full(n, 2 * (0.33 - 0.5)), np.diff(ys), np.ones(n),
                np.full(n, np.nan), np.zeros(n), kin, np.zeros(n), ("w",) * n)
    kin_m = np.einsum("nid,dm->nim", kin, g.phi)
    return np.stack([generalized_aic(st, float(k), b, kin_in=kin_m)[0] for k in ks])


def dlm_gafs(g: Goland, ks, chordwise: int = 6) -> np.ndarray:
    """Doublet-lattice GAFs (``chordwise`` x one box per element) at the reduced frequencies ``ks``."""
    import dataclasses

    from dzvload.aero import dlm

    bm, b = g.beam, g.b
    mesh = dlm.rectangular_mesh(LENGTH, CHORD, chordwise, len(g.ys) - 1, x_le=-0.33 * CHORD)
    mesh = dataclasses.replace(mesh, element=mesh.strip)
    kin_j = np.einsum("nid,dm->nim", dlm.beam_spline(bm, mesh.element, mesh.collocation, mesh.normal), g.phi)
    kin_k = np.einsum("nid,dm->nim", dlm.beam_spline(bm, mesh.element, mesh.force_point, mesh.normal), g.phi)
    aic = dlm.SymmetricAic(mesh, 0.0)
    return np.array([np.einsum("nio,nid->od", kin_k, dlm.panel_loads(aic, k / b, kin_j, kin_k)[0]) for k in ks])
