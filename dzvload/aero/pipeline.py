"""The chain for one aircraft: modes -> GAF -> RFA -> coupled model -> reduction, per mass case."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from dzvload.aero import coupled, rfa
from dzvload.aero.aircraft import Aircraft, build_aircraft, case_modes, cut_resultant
from dzvload.aero.beam import ModalModel
from dzvload.aero.config import AircraftFem, MassCase
from dzvload.aero.gafs import Gaf, compute_gaf, quasi_steady_slopes
from dzvload.aero.reduce import Reduction, reduce_keep, reduce_modal, response_error
from dzvload.aero.trim import TrimResult, element_cut_rows, trim
from dzvload.errors import InputError, ModelError
from dzvload.models.statespace import Plant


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
    lag_search: list[LagTrial] = field(default_factory=list)   # ``rfa.n_lag: auto``: the counts tried
    #: when the build already checked its full state space (``rfa.n_lag: auto``): the check's
    #: frequencies, the GAFs' exact response there and the flutter comparison (:mod:`.verify`)
    verification: tuple | None = None


@dataclass(frozen=True)
class LagTrial:
    """One lag count of an ``rfa.n_lag: auto`` build and its full state space against the GAFs."""

    n_lag: int
    response_error: float      # worst output's largest difference, in parts of its peak (NaN: not built)
    worst_output: str
    flutter_error: float       # relative flutter-speed difference from the p-k solution (0: neither flutters)
    passed: bool
    problem: str = ""          # why the fit could not be built, if it could not


def fit_gaf(ac: Aircraft, gaf: Gaf, slopes: tuple[np.ndarray, np.ndarray] | None = None,
            n_lag: int | None = None, n_rigid: int = 0) -> tuple[rfa.RationalApprox, rfa.RationalApprox]:
    """Minimum-state (or Roger) fit of the GAFs and, with the same lags and E, the cut loads (Eq. 10).

    ``slopes`` = (GAF, cut-load) slopes at ``p = 0`` to match exactly
    (:func:`quasi_steady_slopes`), NaN in free columns. ``n_lag`` replaces the configured
    count (needed when it is ``auto``). The first ``n_rigid`` columns, the rigid-body modes,
    take Roger's rigid-body weights when asked (:func:`rigid_fit_weights`).
    """
    cfg = ac.config.rfa
    count = cfg.n_lag if n_lag is None else n_lag
    if count == "auto":
        raise InputError("rfa.n_lag", count, "a number here (build_case searches LAG_LADDER for auto)")
    lags = np.asarray(cfg.lags, float) if cfg.lags else rfa.default_lags(float(gaf.k.max()), count)
    nm = gaf.q_hh.shape[1]
    dcols = np.r_[np.ones(nm, bool), False]
    s_hh, s_load = (None, None) if slopes is None else slopes
    if cfg.method == "roger":
        # one linear least-squares operator, entry by entry: the cut-load rows fitted by it are the
        # resultant of the fitted nodal forces, consistent with the modal rows by construction
        rigid = rigid_fit_weights(ac, gaf.k)
        kw = dict(weights=fit_weights(ac, gaf.k), rigid_weights=rigid, rigid_cols=None if rigid is None else range(n_rigid))
        return (rfa.roger_fit(gaf.k, gaf.q_hh, lags, dcols, slope0=s_hh, **kw),
                rfa.roger_fit(gaf.k, gaf.q_load, lags, dcols, slope0=s_load, **kw))
    fit = rfa.minimum_state_fit(gaf.k, gaf.q_hh, lags, dcols, slope0=s_hh)
    return fit, rfa.fit_rows(fit, gaf.k, gaf.q_load, slope0=s_load)


def fit_weights(ac: Aircraft, ks) -> np.ndarray | None:
    """The weights of the reduced frequencies ``ks`` in Roger's fit (``rfa.weight_k_floor``,
    ``rfa.weight_min``; :func:`.rfa.relative_weights`), None for an unweighted fit."""
    cfg = ac.config.rfa
    return None if cfg.weight_k_floor is None else rfa.relative_weights(ks, cfg.weight_k_floor, cfg.weight_min)


def rigid_fit_weights(ac: Aircraft, ks) -> np.ndarray | None:
    """The weights of the rigid-body columns (Tx, Tz, Ry) in Roger's fit with ``rfa.rigid_body_weights``
    (:func:`.rfa.rigid_body_weights`); None (weighed like the others) without it or for an unweighted fit."""
    cfg = ac.config.rfa
    if cfg.weight_k_floor is None or not cfg.rigid_body_weights:
        return None
    return rfa.rigid_body_weights(ks, cfg.weight_k_floor, cfg.weight_min)


#: Lag counts an ``rfa.n_lag: auto`` build tries, fewest first: the first whose full state space
#: passes the build's check (:data:`.verify.RESPONSE_TOLERANCE`, :data:`.verify.FLUTTER_TOLERANCE`)
#: is taken, else the one nearest to passing.
LAG_LADDER = (2, 4, 6, 8, 10, 12, 16, 20)


def fitted(ac: Aircraft, gaf: Gaf, slopes, n_lag: int | None = None,
           n_rigid: int = 0) -> tuple[rfa.RationalApprox, rfa.RationalApprox]:
    """:func:`fit_gaf`, and for a minimum-state fit the cut-load rows made consistent with the modal rows."""
    fit, load_fit = fit_gaf(ac, gaf, slopes, n_lag, n_rigid)
    if fit.kind != "roger":
        # minimum-state: cut-load rows weighted like the modal rows, force summation in equilibrium
        # with the modes (the modal rows refitted with them when the row problem has many
        # near-equal solutions)
        fit, load_fit = coupled.consistent_fit(fit, gaf.k, gaf.q_hh, gaf.q_load, *slopes)
    return fit, load_fit


def state_space(ac: Aircraft, modal: ModalModel, fit, load_fit, keep_positions: bool = False) -> Plant:
    """The coupled state space of Eq. 11-16 at the flight point."""
    r_out = cut_resultant(ac.beam, ac.outboard_nodes, ac.cut_node)
    inertia_cut = r_out @ modal.mass_matrix @ modal.phi
    sensor_z = {key: modal.phi[6 * ac.sensor_nodes[key] + 2] for key in ("cg", "tip")}
    fl = ac.flight
    damp = 2.0 * modal.damping * modal.omega * modal.modal_mass
    return coupled.build(modal.modal_mass, damp, modal.modal_stiffness, fit, load_fit, inertia_cut, sensor_z,
                         fl.dynamic_pressure, fl.speed, ac.b_ref, modal.n_rigid, keep_positions)


def search_lags(ac: Aircraft, case: MassCase, modal: ModalModel, tr: TrimResult, gaf: Gaf, slopes,
                keep_positions: bool = False):
    """``rfa.n_lag: auto``: fits with the counts of :data:`LAG_LADDER` until the full state space
    agrees with the GAFs (the build's check, :mod:`.verify`, on the full state space).

    Returns the chosen ``(fit, load_fit, full)``, every :class:`LagTrial` and the chosen
    state space's check (:attr:`MassCaseModel.verification`).
    """
    from dzvload.aero import verify

    w = verify.response_grid()
    exact, reuse, trials, best = None, None, [], None
    for n in LAG_LADDER:
        try:
            fit, load_fit = fitted(ac, gaf, slopes, n, modal.n_rigid)
            full = state_space(ac, modal, fit, load_fit, keep_positions)
        except ModelError as exc:
            trials.append(LagTrial(n, float("nan"), "", float("nan"), False, str(exc)))
            continue
        m = MassCaseModel(case, modal, tr, gaf, fit, load_fit, rfa.fit_error(fit, gaf.k, gaf.q_hh),
                          rfa.fit_error(load_fit, gaf.k, gaf.q_load), full, None)
        if exact is None:
            exact = verify.exact_response(ac, m, w)     # the GAFs' response: the same for every count
        resp = verify.response_errors(exact, w, full)
        reuse = verify.flutter_comparison(ac, m, reuse=reuse)
        worst = max(resp, key=resp.get)
        flut = reuse.flutter_error
        ok = resp[worst] <= verify.RESPONSE_TOLERANCE and flut <= verify.FLUTTER_TOLERANCE
        trials.append(LagTrial(n, resp[worst], worst, flut, ok))
        score = max(resp[worst] / verify.RESPONSE_TOLERANCE, flut / verify.FLUTTER_TOLERANCE)
        if best is None or score < best[0]:
            best = (score, fit, load_fit, full, reuse)
        if ok:
            break
    if best is None:
        raise ModelError("rfa.n_lag", "auto", "no lag count of " + ", ".join(map(str, LAG_LADDER))
                         + " gives a state space: " + trials[-1].problem)
    return best[1], best[2], best[3], trials, (w, exact, best[4])


#: Before a balanced reduction, the elastic modes whose in-vacuo frequency exceeds this many
#: times the band's upper frequency (150 rad/s for the default band) are residualised: they
#: respond quasi-statically in the band, and balanced states made of them are fast, lightly
#: damped poles (up to 2800 rad/s, zeta 0.4, on the packaged aircraft) that would need time
#: steps of 0.2 ms.
FAST_FACTOR = 5.0

#: A balanced model's poles may be no faster than this [1/s]: a balanced singular perturbation
#: leaves real poles of several hundred 1/s, which a 1 ms time step (the shipped studies',
#: |lambda| dt <= 0.5) cannot take once the SAS loop has moved them (on the packaged aircraft by
#: up to a fifth: 467 -> 546 1/s). The nearest order within NEARBY_ORDERS states that has none
#: is taken, else the fast poles are residualised (DC exact; :func:`.reduce.reduce_keep`). The
#: build's check against the GAFs certifies the result.
POLE_LIMIT = 400.0
NEARBY_ORDERS = 4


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
    trials: list[LagTrial] = []
    checked = None
    if cfg.rfa.n_lag == "auto":
        fit, load_fit, full, trials, checked = search_lags(ac, case, modal, tr, gaf, slopes, keep_positions)
    else:
        fit, load_fit = fitted(ac, gaf, slopes, n_rigid=modal.n_rigid)
    ferr = rfa.fit_error(fit, gaf.k, gaf.q_hh)
    lerr = rfa.fit_error(load_fit, gaf.k, gaf.q_load)
    t4 = time.perf_counter()
    if not trials:
        full = state_space(ac, modal, fit, load_fit, keep_positions)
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
            try:
                red = reduce_keep(pre, keep, reduce_states, method, band, w_fast=POLE_LIMIT, nearby=NEARBY_ORDERS)
            except ModelError as exc:
                at = f" (mass_cases[{list(cfg.mass_cases).index(case)}])" if case in cfg.mass_cases else ""
                raise ModelError("mass_cases", case.number, message=f"mass case {case.number}{at}: {exc}") from exc
        err = response_error(full, red.model, np.geomspace(band[0], band[1], 300))
    t6 = time.perf_counter()
    timings = {"modes": t1 - t0, "trim": t2 - t1, "gaf": t3 - t2, "rfa": t4 - t3, "state_space": t5 - t4,
               "reduce": t6 - t5, "total": t6 - t0}
    return MassCaseModel(case, modal, tr, gaf, fit, load_fit, ferr, lerr, full, red, err, timings, trials, checked)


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
