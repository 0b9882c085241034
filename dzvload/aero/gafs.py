"""Generalised aerodynamic forces of a mass case's modes, the elevator and the wing-root cuts (Eq. 8-9).

Tabulated at the configured reduced frequencies by strip theory or the doublet lattice, with
the exact quasi-steady slopes of the rigid translation columns that the rational fit matches.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from dzvload.aero.aircraft import Aircraft, cut_resultant
from dzvload.aero.beam import ModalModel
from dzvload.aero.strip import generalized_aic
from dzvload.aero.trim import TrimResult


@dataclass
class Gaf:
    """Generalised aerodynamic forces per dynamic pressure at the reduced frequencies (Eq. 9)."""

    k: np.ndarray
    q_hh: np.ndarray     # (n_k, n_modes, n_modes + 1): modes then elevator column
    q_load: np.ndarray   # (n_k, 6, n_modes + 1): aerodynamic cut loads



def compute_gaf(ac: Aircraft, modal: ModalModel, tr: TrimResult | None) -> Gaf:
    """GAFs of the modes and the elevator, and of the cut loads, at the configured k (Eq. 8-9).

    ``aero.method``: ``strip`` (Theodorsen strips, :mod:`.strip`) or ``dlm`` (doublet
    lattice, :mod:`.dlm`, needs the optional ``panelaero`` package).
    """
    if ac.config.aero.method == "dlm":
        from dzvload.aero import dlm

        return Gaf(*dlm.aircraft_gaf(ac, modal, tr))
    ks = np.asarray(ac.config.aero.k, float)
    kin_m = np.einsum("nid,dm->nim", ac.strips.kin, modal.phi)
    r_out = cut_resultant(ac.beam, ac.outboard_nodes, ac.cut_node)
    kin_l = np.einsum("nid,ld->nil", ac.strips.kin, r_out)
    kin_out = np.concatenate([kin_m, kin_l], axis=2)
    trim_kw = {} if tr is None else dict(trim_lift=tr.strip_lift, trim_drag=tr.strip_drag, alpha0=tr.alpha)
    nm = modal.n_modes
    q_hh = np.zeros((len(ks), nm, nm + 1), complex)
    q_l = np.zeros((len(ks), 6, nm + 1), complex)
    for i, k in enumerate(ks):
        qi, qc, _, _ = generalized_aic(ac.strips, float(k), ac.b_ref, kin_in=kin_m, kin_out=kin_out, **trim_kw)
        q_hh[i, :, :nm] = qi[:nm]
        q_hh[i, :, nm] = qc[:nm]
        q_l[i, :, :nm] = qi[nm:]
        q_l[i, :, nm] = qc[nm:]
    return Gaf(ks, q_hh, q_l)


def quasi_steady_slopes(ac: Aircraft, modal: ModalModel, tr: TrimResult | None, h: float = 1e-4,
                        ) -> tuple[np.ndarray, np.ndarray]:
    """Exact slopes ``dQ/dp`` at ``p = 0`` of the rigid translation columns (Tx, Tz), NaN elsewhere.

    A rigid translation acts on the aerodynamics through its velocity only, so its GAF
    column is ``Q(ik) = ik S(k)`` with a finite quasi-steady limit ``S(0)`` (for Tz: the
    lift and moment of a uniform angle of attack ``-z'/V``, and the trim-lift tilt, i.e.
    the ``g theta`` term of the flight-path equations). It is taken from the GAFs at two
    tiny reduced frequencies, ``S = 2 Im Q(h)/h - Im Q(2h)/(2h)`` (Richardson; the
    circulatory lag ``C(k) = 1 - pi k/2 + ...`` then leaves an ``O(h^2 log h)`` error).
    Rotation and elastic columns stay free (their circulatory slope has Theodorsen's
    ``k log k`` term, no finite limit).

    Returns
    -------
    slope_hh : array (n_modes, n_modes + 1), slope_load : array (6, n_modes + 1)
    """
    aero = ac.config.aero.model_copy(update={"k": [0.0, h, 2.0 * h]})
    tiny = compute_gaf(replace(ac, config=ac.config.model_copy(update={"aero": aero})), modal, tr)
    cols = [modal.rigid_names.index(n) for n in ("Tx", "Tz")]

    def slope(qq):
        out = np.full(qq.shape[1:], np.nan)
        out[:, cols] = 2.0 * qq[1][:, cols].imag / h - qq[2][:, cols].imag / (2.0 * h)
        return out

    return slope(tiny.q_hh), slope(tiny.q_load)
