"""The chain for one aircraft: modes -> GAF -> RFA -> coupled model -> reduction, per mass case."""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np

from dzvload.aero import coupled, rfa
from dzvload.aero.aircraft import Aircraft, build_aircraft, case_modes, cut_resultant
from dzvload.aero.beam import ModalModel
from dzvload.aero.config import AircraftFem, MassCase
from dzvload.aero.reduce import Reduction, reduce_keep, reduce_modal, response_error
from dzvload.aero.strip import generalized_aic
from dzvload.aero.trim import TrimResult, element_cut_rows, trim
from dzvload.errors import InputError
from dzvload.models.statespace import Plant


@dataclass
class Gaf:
    """Generalised aerodynamic forces per dynamic pressure at the reduced frequencies (Eq. 9)."""

    k: np.ndarray
    q_hh: np.ndarray     # (n_k, n_modes, n_modes + 1): modes then elevator column
    q_load: np.ndarray   # (n_k, 6, n_modes + 1): aerodynamic cut loads


@dataclass
class MassCaseModel:
    """Everything built for one mass case."""

    case: MassCase
    modal: ModalModel
    trim: TrimResult
    gaf: Gaf
    fit: rfa.RationalApprox
    load_fit: rfa.RationalApprox
    fit_error: rfa.FitError
    load_fit_error: rfa.FitError
    full: Plant
    reduced: Reduction | None
    rom_error: dict[str, float] = field(default_factory=dict)
    timings: dict[str, float] = field(default_factory=dict)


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


def fit_gaf(ac: Aircraft, gaf: Gaf, slopes: tuple[np.ndarray, np.ndarray] | None = None,
            ) -> tuple[rfa.RationalApprox, rfa.RationalApprox]:
    """Minimum-state (or Roger) fit of the GAFs and, with the same lags and E, the cut loads (Eq. 10).

    ``slopes`` = (GAF, cut-load) slopes at ``p = 0`` to match exactly
    (:func:`quasi_steady_slopes`), NaN in free columns.
    """
    cfg = ac.config.rfa
    lags = np.asarray(cfg.lags, float) if cfg.lags else rfa.default_lags(float(gaf.k.max()), cfg.n_lag)
    nm = gaf.q_hh.shape[1]
    dcols = np.r_[np.ones(nm, bool), False]
    s_hh, s_load = (None, None) if slopes is None else slopes
    if cfg.method == "roger":
        # one linear least-squares operator, entry by entry: the cut-load rows fitted by it are the
        # resultant of the fitted nodal forces, consistent with the modal rows by construction
        return (rfa.roger_fit(gaf.k, gaf.q_hh, lags, dcols, slope0=s_hh),
                rfa.roger_fit(gaf.k, gaf.q_load, lags, dcols, slope0=s_load))
    fit = rfa.minimum_state_fit(gaf.k, gaf.q_hh, lags, dcols, slope0=s_hh)
    return fit, rfa.fit_rows(fit, gaf.k, gaf.q_load, slope0=s_load)


#: Before a balanced reduction, the elastic modes whose in-vacuo frequency exceeds this many
#: times the band's upper frequency (150 rad/s for the default band) are residualised: they
#: respond quasi-statically in the band, and balanced states made of them are fast, lightly
#: damped poles (up to 2800 rad/s, zeta 0.4, on the packaged aircraft) that would need time
#: steps of 0.2 ms.
FAST_FACTOR = 5.0

#: Poles of a balanced model faster than this [1/s] are residualised too (DC exact): a balanced
#: singular perturbation leaves now and then a real pole of a few thousand 1/s, which a 1 ms
#: time step (the shipped studies', |lambda| dt <= 0.5) cannot take. The build's check against
#: the GAFs certifies the result.
POLE_LIMIT = 500.0


def build_case(ac: Aircraft, case: MassCase, reduce_states: int | None = None, method: str = "spa",
               keep_positions: bool = False, band: tuple[float, float] = (0.1, 30.0)) -> MassCaseModel:
    """Run the chain for one mass case (section 3).

    Parameters
    ----------
    ac : Aircraft
    case : MassCase
    reduce_states : int, optional
        Total states of the reduced model; no reduction when omitted.
    method : {"spa", "truncate", "modal"}
        Balanced reduction (:func:`.reduce.reduce_keep`) of every state but the flight
        mechanics (and a minimum-state fit's lag states, :func:`kept_states`), after the
        elastic modes above :data:`FAST_FACTOR` times ``band[1]`` are residualised; or
        residualisation of the highest elastic modes only (:func:`.reduce.reduce_modal`).
    keep_positions : bool
        Keep the states x and h of Eq. 13 (no output depends on them).
    band : (float, float)
        Frequency band [rad/s] for port scaling and the reported ROM error.
    """
    t0 = time.perf_counter()
    cfg = ac.config
    full_modes = case_modes(ac, case)     # beam FE modes, or the modes.file of this mass case
    t1 = time.perf_counter()
    tr = trim(ac, full_modes)
    t2 = time.perf_counter()
    modal = full_modes.truncate(cfg.modes.n_elastic)
    gaf = compute_gaf(ac, modal, tr)
    slopes = quasi_steady_slopes(ac, modal, tr)
    t3 = time.perf_counter()
    fit, load_fit = fit_gaf(ac, gaf, slopes)
    if fit.kind != "roger":
        # minimum-state: cut-load rows weighted like the modal rows, force summation in equilibrium
        # with the modes (the modal rows refitted with them when the row problem has many
        # near-equal solutions)
        fit, load_fit = coupled.consistent_fit(fit, gaf.k, gaf.q_hh, gaf.q_load, *slopes)
    ferr = rfa.fit_error(fit, gaf.k, gaf.q_hh)
    lerr = rfa.fit_error(load_fit, gaf.k, gaf.q_load)
    t4 = time.perf_counter()
    r_out = cut_resultant(ac.beam, ac.outboard_nodes, ac.cut_node)
    inertia_cut = r_out @ modal.mass_matrix @ modal.phi
    sensor_z = {key: modal.phi[6 * ac.sensor_nodes[key] + 2] for key in ("cg", "tip")}
    fl = ac.flight
    damp = 2.0 * modal.damping * modal.omega * modal.modal_mass
    full = coupled.build(modal.modal_mass, damp, modal.modal_stiffness, fit, load_fit, inertia_cut, sensor_z,
                         fl.dynamic_pressure, fl.speed, ac.b_ref, modal.n_rigid, keep_positions)
    t5 = time.perf_counter()
    red, err = None, {}
    if reduce_states is not None:
        keep = kept_states(full, fit.kind)
        if method == "modal":
            red = reduce_modal(full, reduce_states)
        else:
            # the structural modes far above the band first, quasi-statically (exact at DC): a
            # balanced model of them keeps fast, lightly damped states that set the time step
            n_slow = int(np.sum(modal.omega[modal.n_rigid:] <= FAST_FACTOR * band[1]))
            pre = full if n_slow == modal.n_modes - modal.n_rigid else \
                reduce_modal(full, full.n_states - 2 * (modal.n_modes - modal.n_rigid - n_slow)).model
            red = reduce_keep(pre, keep, reduce_states, method, band, w_fast=POLE_LIMIT)
        err = response_error(full, red.model, np.geomspace(band[0], band[1], 300))
    t6 = time.perf_counter()
    timings = {"modes": t1 - t0, "trim": t2 - t1, "gaf": t3 - t2, "rfa": t4 - t3, "state_space": t5 - t4,
               "reduce": t6 - t5, "total": t6 - t0}
    return MassCaseModel(case, modal, tr, gaf, fit, load_fit, ferr, lerr, full, red, err, timings)


def kept_states(full, fit_kind: str) -> list[str]:
    """States a balanced reduction keeps unchanged: the flight mechanics, and the lag states of a
    minimum-state fit (a few lags shared by all modes). A Roger fit's lags (n_lag per column,
    hundreds of states) are reduced with the elastic block they belong to.
    """
    if fit_kind == "roger":
        return [s for s in full.states if not s.startswith(("xi", "lag"))]
    return [s for s in full.states if not s.startswith("xi")]


def select_cases(cfg: AircraftFem, number: int | None) -> list[MassCase]:
    """All mass cases, or the one numbered ``number``."""
    if number is None:
        return list(cfg.mass_cases)
    for c in cfg.mass_cases:
        if c.number == number:
            return [c]
    raise InputError("--mass-case", number, "one of " + ", ".join(str(c.number) for c in cfg.mass_cases))


def build_all(cfg: AircraftFem, number: int | None = None, reduce_states: int | None = None,
              method: str = "spa") -> tuple[Aircraft, list[MassCaseModel]]:
    """The aircraft and its mass-case models."""
    ac = build_aircraft(cfg)
    return ac, [build_case(ac, c, reduce_states, method) for c in select_cases(cfg, number)]


def mode_displacement_loads(ac: Aircraft, modal: ModalModel) -> np.ndarray:
    """6 x n_modes cut loads per modal displacement (mode-displacement method)."""
    return element_cut_rows(ac) @ modal.phi
