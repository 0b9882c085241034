"""Cantilever bending-torsion beam (finite elements) and its normal modes.

The beam runs along a straight elastic axis, coordinate ``s`` [m] from the clamped
root (s = 0) to the tip (s = L). Each node has three degrees of freedom:
``w`` vertical displacement [m] (positive down, aircraft z axis), ``w'`` = dw/ds
[rad] and ``phi`` the rotation about the axis [rad] (positive nose up, leading edge
up). Bending uses Hermite cubic elements (Euler-Bernoulli), torsion linear elements
(St-Venant); element matrices are integrated with Gauss-Legendre quadrature.

Mass comes from point masses: a point at axis station ``s`` and chordwise offset
``d`` (perpendicular to the axis in the wing plane, positive forward) moves
vertically by ``h = w(s) - d phi(s)``, so its mass matrix is ``m N_h^T N_h``. A wing
section of mass m, centre of mass offset d_cg and radius of gyration r about it is
two points of m/2 at d_cg ± r (exact mass, static moment and inertia).

References
----------
Przemieniecki, *Theory of Matrix Structural Analysis* (1968), beam elements;
Hodges & Pierce, *Introduction to Structural Dynamics and Aeroelasticity* (2011), ch. 3-4.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
import scipy.linalg

from dzvload.errors import ModelError

DOF_PER_NODE = 3  # w, w', phi


def hermite(xi: np.ndarray, le: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Hermite cubic shape functions on an element of length *le*.

    Parameters
    ----------
    xi : ndarray
        Local coordinate in [0, 1] (xi = s_local / le).
    le : float
        Element length [m].

    Returns
    -------
    N, dN, d2N : ndarray, shape (len(xi), 4)
        Values, first and second derivatives with respect to s for the DOFs
        (w1, w1', w2, w2').
    """
    x = np.atleast_1d(np.asarray(xi, dtype=float))
    n = np.stack([1 - 3 * x**2 + 2 * x**3, le * (x - 2 * x**2 + x**3), 3 * x**2 - 2 * x**3, le * (-(x**2) + x**3)], axis=1)
    dn = np.stack([(-6 * x + 6 * x**2) / le, 1 - 4 * x + 3 * x**2, (6 * x - 6 * x**2) / le, -2 * x + 3 * x**2], axis=1)
    d2n = np.stack([(-6 + 12 * x) / le**2, (-4 + 6 * x) / le, (6 - 12 * x) / le**2, (-2 + 6 * x) / le], axis=1)
    return n, dn, d2n


@dataclass(frozen=True)
class Beam:
    """A clamped-free beam mesh.

    Attributes
    ----------
    nodes : ndarray
        Node stations s [m], nodes[0] = 0 (clamped root), nodes[-1] = L.
    """

    nodes: np.ndarray

    @property
    def length(self) -> float:
        """Beam length L [m]."""
        return float(self.nodes[-1])

    @property
    def n_dof(self) -> int:
        """Free DOFs (the root node's three are clamped)."""
        return DOF_PER_NODE * (len(self.nodes) - 1)

    def rows_at(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Interpolation rows at stations *s* (clipped to [0, L]) over the free DOFs.

        Parameters
        ----------
        s : array_like, shape (p,)
            Axis stations [m].

        Returns
        -------
        (rows_w, rows_dw, rows_phi) : ndarray, each shape (p, n_dof)
            w(s) = rows_w @ q [m], w'(s) = rows_dw @ q [rad], phi(s) = rows_phi @ q [rad].
        """
        s = np.clip(np.atleast_1d(np.asarray(s, dtype=float)), 0.0, self.length)
        e = np.clip(np.searchsorted(self.nodes, s, side="right") - 1, 0, len(self.nodes) - 2)
        le = self.nodes[e + 1] - self.nodes[e]
        xi = (s - self.nodes[e]) / le
        x = xi
        n = np.stack([1 - 3 * x**2 + 2 * x**3, le * (x - 2 * x**2 + x**3), 3 * x**2 - 2 * x**3, le * (-(x**2) + x**3)], axis=1)
        dn = np.stack([(-6 * x + 6 * x**2) / le, 1 - 4 * x + 3 * x**2, (6 * x - 6 * x**2) / le, -2 * x + 3 * x**2], axis=1)
        p = s.size
        full = np.zeros((3, p, DOF_PER_NODE * len(self.nodes)))
        i0, i1 = DOF_PER_NODE * e, DOF_PER_NODE * (e + 1)
        r = np.arange(p)
        for col, idx in enumerate((i0, i0 + 1, i1, i1 + 1)):
            full[0, r, idx] = n[:, col]
            full[1, r, idx] = dn[:, col]
        full[2, r, i0 + 2] = 1.0 - xi
        full[2, r, i1 + 2] = xi
        free = full[:, :, DOF_PER_NODE:]
        return free[0], free[1], free[2]

    def rows(self, s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Interpolation rows at one station *s* over the free DOFs (see :meth:`rows_at`).

        Returns
        -------
        (row_w, row_dw, row_phi) : ndarray, each shape (n_dof,)
            w(s) = row_w @ q [m], w'(s) = row_dw @ q [rad], phi(s) = row_phi @ q [rad].
        """
        rw, rdw, rphi = self.rows_at(np.array([float(s)]))
        return rw[0], rdw[0], rphi[0]

    def stiffness(self, ei: Callable[[np.ndarray], np.ndarray], gj: Callable[[np.ndarray], np.ndarray], n_gauss: int = 4) -> np.ndarray:
        """Stiffness matrix over the free DOFs.

        Parameters
        ----------
        ei, gj : callable
            Bending stiffness EI(s) [N·m²] and torsion stiffness GJ(s) [N·m²] as
            vectorised functions of s [m].
        n_gauss : int
            Gauss points per element (4 integrates EI quartic in s exactly).
        """
        xg, wg = np.polynomial.legendre.leggauss(n_gauss)
        xg, wg = 0.5 * (xg + 1.0), 0.5 * wg
        ndof = DOF_PER_NODE * len(self.nodes)
        k = np.zeros((ndof, ndof))
        for e in range(len(self.nodes) - 1):
            s0, le = float(self.nodes[e]), float(self.nodes[e + 1] - self.nodes[e])
            s = s0 + le * xg
            _, _, d2n = hermite(xg, le)
            eiv, gjv = np.asarray(ei(s), float), np.asarray(gj(s), float)
            if np.any(eiv <= 0) or np.any(gjv <= 0):
                raise ModelError("wing.stiffness", "non-positive", "EI and GJ > 0 along the span")
            kb = (d2n.T * (wg * eiv * le)) @ d2n
            dphi = np.array([-1.0, 1.0]) / le
            kt = np.outer(dphi, dphi) * float(np.sum(wg * gjv * le))
            i0, i1 = DOF_PER_NODE * e, DOF_PER_NODE * (e + 1)
            ib = [i0, i0 + 1, i1, i1 + 1]
            it = [i0 + 2, i1 + 2]
            k[np.ix_(ib, ib)] += kb
            k[np.ix_(it, it)] += kt
        return k[DOF_PER_NODE:, DOF_PER_NODE:]

    def height_rows(self, s: np.ndarray, d: np.ndarray) -> np.ndarray:
        """Rows giving the vertical displacement h = w(s) - d phi(s) of points.

        Points inboard of the root (s < 0) belong to the rigid clamp (h = 0); points
        beyond the tip (s > L, e.g. a tip fin) move with the rigid tip section:
        h = w(L) + w'(L) (s - L) - d phi(L).

        Parameters
        ----------
        s, d : ndarray
            Axis station [m] and forward chordwise offset [m] of each point.

        Returns
        -------
        ndarray, shape (len(s), n_dof)
        """
        s = np.asarray(s, dtype=float)
        d = np.asarray(d, dtype=float)
        rw, rdw, rphi = self.rows_at(s)
        out = rw - d[:, None] * rphi + np.maximum(s - self.length, 0.0)[:, None] * rdw
        out[s <= 0.0] = 0.0
        return out

    def mass(self, s: np.ndarray, d: np.ndarray, m: np.ndarray) -> np.ndarray:
        """Mass matrix over the free DOFs from point masses.

        Parameters
        ----------
        s, d : ndarray
            Axis station [m] and forward offset [m] of each point mass.
        m : ndarray
            Masses [kg].
        """
        rows = self.height_rows(s, d)
        return (rows.T * np.asarray(m, float)) @ rows


def uniform_mesh(length: float, n_elements: int) -> Beam:
    """A beam of *n_elements* equal elements over [0, length] [m]."""
    if n_elements < 2:
        raise ModelError("wing.n_elements", n_elements, "at least 2")
    if not length > 0:
        raise ModelError("wing.length", length, "a positive length in m")
    return Beam(nodes=np.linspace(0.0, float(length), n_elements + 1))


def normal_modes(k: np.ndarray, m: np.ndarray, n_modes: int, sign_rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lowest normal modes of (K - w² M) phi = 0, mass normalised.

    Parameters
    ----------
    k, m : ndarray
        Stiffness and mass matrices (symmetric, M positive definite).
    n_modes : int
        Number of modes kept.
    sign_rows : ndarray, shape (r, n_dof)
        Sign convention: each mode is flipped so that the entry of largest magnitude
        of ``sign_rows @ phi`` is positive (deterministic across platforms).

    Returns
    -------
    omega : ndarray, shape (n_modes,)
        Natural frequencies [rad/s], ascending.
    phi : ndarray, shape (n_dof, n_modes)
        Mode shapes with phi^T M phi = I.
    """
    if not 1 <= n_modes <= k.shape[0]:
        raise ModelError("wing.n_modes", n_modes, f"1 to {k.shape[0]}")
    lam, vec = scipy.linalg.eigh(k, m, subset_by_index=[0, n_modes - 1])
    if np.any(lam <= 0):
        raise ModelError("wing", "singular stiffness", "a clamped beam with positive EI and GJ")
    vec = vec / np.sqrt(np.einsum("ij,jk,ki->i", vec.T, m, vec))
    ref = sign_rows @ vec
    for i in range(n_modes):
        j = int(np.argmax(np.abs(ref[:, i])))
        if ref[j, i] < 0:
            vec[:, i] = -vec[:, i]
    return np.sqrt(lam), vec
