"""The HALE wing of Patil, Hodges & Cesnik (2001, J. Aircraft 38(1): 88-94) as a clamped beam model.

Semispan 16 m, chord 1 m, elastic axis and CG at 50 % chord, 0.75 kg/m, torsional inertia
0.1 kg m about the elastic axis, GJ 1e4 N m^2, flatwise EI 2e4 N m^2, chordwise EI 4e6 N m^2;
20 km altitude (rho 0.0889 kg/m^3). Published linear flutter point (their Table 3, strip
theory with Peters' inflow): 32.21 m/s, 22.61 rad/s. Used by tests/test_aero_flutter.py and
benchmarks/validation.py.
"""

from __future__ import annotations

import numpy as np
from goland import Goland

from dzvload.aero.beam import BeamElement, BeamModel, constrained_modes

LENGTH, CHORD, RHO = 16.0, 1.0, 0.0889
MASS, INERTIA, GJ, EI_FLAP, EI_CHORD = 0.75, 0.1, 1e4, 2e4, 4e6
PUBLISHED = (32.21, 22.61)  # flutter speed [m/s], frequency [rad/s]


def hale_wing(n: int = 32, n_modes: int = 6) -> Goland:
    """Clamped at y = 0, ``n`` elements, its first ``n_modes`` clamped modes (the beam model of
    tests/goland.py's type: beam, stations, modes, semichord)."""
    ys = np.linspace(0, LENGTH, n + 1)
    nodes = np.column_stack([np.zeros(n + 1), ys, np.zeros(n + 1)])
    els = [BeamElement((i, i + 1), np.array([0, 0, 1.0]), 1e10, GJ, EI_FLAP, EI_CHORD, mass=MASS,
                       inertia=(INERTIA, 0, 0)) for i in range(n)]
    bm = BeamModel(nodes, els)
    _, vec = constrained_modes(bm.stiffness(), bm.mass(), np.arange(6))
    return Goland(bm, ys, vec[:, :n_modes], CHORD / 2)


def hale_strip_gafs(g: Goland, ks) -> np.ndarray:
    """Strip-theory GAFs with the elastic axis at mid-chord (a = 0)."""
    from dzvload.aero.strip import Strips, generalized_aic, spline_rows

    bm, ys, b = g.beam, g.ys, g.b
    n = len(ys) - 1
    kin = np.array([spline_rows([0, 0.5 * (ys[i] + ys[i + 1]), 0], [0, 0, 1], [0, 1, 0], bm.nodes, [i, i + 1],
                                [0.5, 0.5], bm.n_dof) for i in range(n)])
    st = Strips(None, None, None, np.full(n, b), np.zeros(n), np.diff(ys), np.ones(n),
                np.full(n, np.nan), np.zeros(n), kin, np.zeros(n), ("w",) * n)
    kin_m = np.einsum("nid,dm->nim", kin, g.phi)
    return np.stack([generalized_aic(st, float(k), b, kin_in=kin_m)[0] for k in ks])
