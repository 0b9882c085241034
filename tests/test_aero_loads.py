"""Wing-root cut loads of the aeroelastic chain: force summation against two independent
recoveries (Eq. 11-16).

- Force summation (FS, the model's outputs): aerodynamic + d'Alembert loads of the grids
  outboard of the cut, ``R_o (F - M Phi eta'')``.
- Mode displacement (MD): the internal force of the first outboard element from the
  modal displacement, ``E Phi xi`` (``trim.element_cut_rows``).
- Mode acceleration (MA): MD of the kept modes' stiffness and damping forces plus the
  quasi-static response of the modes left out, ``E Phi (xi + 2 zeta/omega xi') + S F``
  (``trim.mode_acceleration_rows``).

With every mode kept and no structural damping all three are one number (completeness of
the modes); with a truncated mode set FS == MA still holds exactly, MD misses the static
part of the modes left out. In the state-space model FS == MA holds only if the cut-load
RFA rows are fitted like the modal rows (``coupled.fit_output_rows``); an unweighted row
fit (the chain before this check) broke it by ~10 % of the peak root bending moment.
"""

from dataclasses import replace

import numpy as np
import pytest
import yaml

from dzvload.aero import config as cfgmod
from dzvload.aero import coupled, rfa
from dzvload.aero.aircraft import build_aircraft, cut_resultant
from dzvload.aero.beam import modal_analysis
from dzvload.aero.pipeline import build_case, fit_weights, rigid_fit_weights, select_cases
from dzvload.aero.strip import generalized_aic
from dzvload.aero.trim import element_cut_rows, mode_acceleration_rows, trim


def _abcd(p):
    return p.A, p.B, p.C, p.D

LOADS = ("Fx", "Fy", "Fz", "Mx", "My", "Mz")
W = np.geomspace(0.01, 20.0, 48)   # rad/s: quasi-static to beyond the second wing mode


def _with_modes(cfg, **modes):
    return cfg.model_copy(update={"modes": cfg.modes.model_copy(update=modes)})


def _coarse_cfg():
    """bwb_fem on a coarse mesh (16 nodes, 78 elastic modes) so that a model with every mode is cheap."""
    raw = yaml.safe_load(open(cfgmod.default_config_path()))
    for comp, els in zip(raw["components"], ([1, 1, 1, 1], [3], [8])):
        comp["elements"] = els
    raw["modes"] = {"n_elastic": 10, "damping": 0.0}
    return cfgmod.parse(raw)


def _rel(ref, other):
    """Per load: max over frequency of |ref - other| / max |ref|."""
    return np.max(np.abs(ref - other), axis=0) / np.max(np.abs(ref), axis=0)


def _fs(m, w=W):
    i = [m.full.outputs.index(n) for n in LOADS]
    return coupled.freqresp(*_abcd(m.full), w)[:, i, 0]


def _md(ac, m, w=W):
    """Mode-displacement loads of the model's own motion (same A, B as the plant)."""
    ne = m.modal.n_modes - m.modal.n_rigid
    c = np.zeros((6, m.full.n_states))
    c[:, [m.full.states.index(f"xi_{j + 1}") for j in range(ne)]] = (element_cut_rows(ac) @ m.modal.phi)[:, 3:]
    return coupled.freqresp(m.full.A, m.full.B, c, np.zeros((6, 1)), w)[:, :, 0]


def _row_gaf(ac, m, rows, ks):
    """GAFs (n_k, n_rows, n_modes + 1) of arbitrary nodal output rows (6 x n_dof), as the chain's cut loads."""
    n = m.modal.n_modes
    kin_m = np.einsum("nid,dm->nim", ac.strips.kin, m.modal.phi)
    kin_r = np.einsum("nid,ld->nil", ac.strips.kin, rows)
    tk = dict(trim_lift=m.trim.strip_lift, trim_drag=m.trim.strip_drag, alpha0=m.trim.alpha)
    out = np.zeros((len(ks), rows.shape[0], n + 1), complex)
    for i, k in enumerate(ks):
        qi, qc, _, _ = generalized_aic(ac.strips, float(k), ac.b_ref, kin_in=kin_m, kin_out=kin_r, **tk)
        out[i, :, :n], out[i, :, n] = qi, qc
    return out


def _slopes(ac, m, rows):
    """The chain's fixed quasi-steady slopes of the modal rows, and the same slopes for ``rows``."""
    from dzvload.aero.gafs import quasi_steady_slopes

    s_hh, _ = quasi_steady_slopes(ac, m.modal, m.trim)
    cols = np.flatnonzero(np.all(np.isfinite(s_hh), axis=0))
    h = 1e-4
    tiny = _row_gaf(ac, m, rows, [0.0, h, 2.0 * h])
    s = np.full(tiny.shape[1:], np.nan)
    s[:, cols] = 2.0 * tiny[1][:, cols].imag / h - tiny[2][:, cols].imag / (2.0 * h)
    return s_hh, s


def _ma(ac, m, full, w=W, unweighted=False):
    """Mode-acceleration loads of the state-space model's own motion.

    The aerodynamic forces on the modes left out come from their own RFA rows, fitted with
    the model's lags and E (like the cut loads), then ``S F`` is added to the kept modes'
    stiffness + damping forces.
    """
    mod, fit, fl = m.modal, m.fit, ac.flight
    n = mod.n_modes
    s_rows = mode_acceleration_rows(ac, full, n - mod.n_rigid)
    q_ma = _row_gaf(ac, m, s_rows, m.gaf.k)
    s_hh, s_ma = _slopes(ac, m, s_rows)
    if fit.kind == "roger":     # the chain fits a Roger model's rows with Roger's own operator
        n_cols = fit.a0.shape[1]
        ma_fit = rfa.roger_fit(m.gaf.k, q_ma, fit.lags[::n_cols], fit.derivative_cols, slope0=s_ma,
                               weights=fit_weights(ac, m.gaf.k), rigid_weights=rigid_fit_weights(ac, m.gaf.k),
                               rigid_cols=range(mod.n_rigid))
    elif unweighted:
        kw = {} if s_ma is None else {"slope0": s_ma}
        ma_fit = rfa.fit_rows(fit, m.gaf.k, q_ma, **kw)
    else:
        ma_fit = coupled.fit_output_rows(fit, m.gaf.k, m.gaf.q_hh, q_ma, s_hh, s_ma)
    damp = 2.0 * mod.damping * mod.omega * mod.modal_mass
    a, b, acc_a, acc_b = coupled.modal_state_space(mod.modal_mass, damp, mod.modal_stiffness, fit, fl.dynamic_pressure, fl.speed,
                                                   ac.b_ref)
    c_aero, d_aero = coupled.output_rows(ma_fit, fit, acc_a, acc_b, fl.dynamic_pressure, fl.speed, ac.b_ref)
    e_phi = element_cut_rows(ac) @ mod.phi
    c = c_aero.copy()
    c[:, :n] += e_phi
    c[:, n + 3:2 * n] += e_phi[:, 3:] * (2.0 * mod.damping[3:] / mod.omega[3:])
    return coupled.freqresp(a, b, c, d_aero[:, None], w)[:, :, 0]


@pytest.fixture(scope="module")
def bwb(bwb_chain, bwb_build, bwb_mc4_modes):
    case, full = bwb_mc4_modes
    return bwb_chain[1], case, full, bwb_build(4, rfa="minimum_state")   # the weighted row fit is minimum-state's


# ------------------------------------------------------------------ statics (trim, Eq. 11 at p = 0)
def test_static_trim_force_summation_equals_mode_acceleration_for_any_mode_set(bwb):
    ac, _, full, _ = bwb
    e = element_cut_rows(ac)
    tr_all = trim(ac, full)
    scale = np.max(np.abs(tr_all.loads_force_summation))
    # rounding-limited (element forces of the stiff centre body): 2.3e-6 measured
    assert np.allclose(tr_all.loads_force_summation, tr_all.loads_mode_displacement, rtol=0, atol=1e-5 * scale)
    # the trim's nodal loads are self-equilibrated (lift = weight, no pitching moment, no drag force)
    tz = np.zeros(ac.n_dof)
    tz[2::6] = 1.0
    assert abs(tz @ tr_all.nodal_force) < 1e-6 * tr_all.weight
    for ne in (4, 20, 60):
        tr = trim(ac, full.truncate(ne))
        fs, md = tr.loads_force_summation, tr.loads_mode_displacement
        ma = e @ tr.u + mode_acceleration_rows(ac, full, ne) @ tr.nodal_force
        assert np.allclose(ma, fs, rtol=0, atol=1e-5 * scale)  # element-force recovery rounding: ~2e-6 measured
        assert np.max(np.abs(md - fs)) > 1e-3 * scale          # MD alone misses the modes left out
    # with all modes the correction vanishes
    assert np.max(np.abs(mode_acceleration_rows(ac, full, full.n_modes - 3))) == 0.0


# ------------------------------------------------------------------ dynamics, exact strip aerodynamics (no RFA)
def test_exact_frequency_domain_all_modes_fs_equals_md(bwb):
    """Harmonic elevator response with the strip GAFs at each frequency (Eq. 9, no Eq. 10 fit),
    undamped structure: FS == MD == MA with all 177 elastic modes; MD alone is off with 40."""
    ac, _, full0, m = bwb
    full = replace(full0, damping=np.zeros(full0.n_modes))
    fl = ac.flight
    r_out = cut_resultant(ac.beam, ac.outboard_nodes, ac.cut_node)
    e = element_cut_rows(ac)
    tk = dict(trim_lift=m.trim.strip_lift, trim_drag=m.trim.strip_drag, alpha0=m.trim.alpha)

    def loads(modal, w):
        n = modal.n_modes
        kin_m = np.einsum("nid,dm->nim", ac.strips.kin, modal.phi)
        s_rows = mode_acceleration_rows(ac, full, n - 3)
        rows = np.vstack([r_out, s_rows])
        kin_o = np.concatenate([kin_m, np.einsum("nid,ld->nil", ac.strips.kin, rows)], axis=2)
        qi, qc, _, _ = generalized_aic(ac.strips, w * ac.b_ref / fl.speed, ac.b_ref, kin_in=kin_m,
                                       kin_out=kin_o, **tk)
        z = np.diag(modal.modal_mass * (modal.omega**2 - w * w)) - fl.dynamic_pressure * qi[:n]
        eta = np.linalg.solve(z, fl.dynamic_pressure * qc[:n])
        f_rows = fl.dynamic_pressure * (qi[n:] @ eta + qc[n:])
        fs = f_rows[:6] + w * w * (r_out @ modal.mass_matrix @ modal.phi @ eta)
        md = e @ modal.phi @ eta
        return fs, md, md + f_rows[6:]

    for w in (0.05, 2.0, 5.94, 12.58, 20.0):
        fs, md, ma = loads(full, w)
        assert np.allclose(md, fs, rtol=1e-5, atol=0), w
        fs40, md40, ma40 = loads(full.truncate(40), w)
        assert np.allclose(ma40, fs40, rtol=1e-5, atol=0), w
        assert np.max(np.abs(md40 - fs40) / np.abs(fs40)) > 1e-3, w


# ------------------------------------------------------------------ dynamics, the state-space model
def test_state_space_force_summation_equals_mode_acceleration(bwb):
    """The chain's MC4 plant (94 elastic modes, 2 % damping): FS == MA to ~1e-6 of the peak
    over 0.01-20 rad/s; MD differs by more than 1 % (the static part of the 83 modes left out)."""
    ac, _, full, m = bwb
    fs = _fs(m)
    ma = _ma(ac, m, full)
    assert np.all(_rel(fs, ma) < 2e-5), _rel(fs, ma)
    md = _md(ac, m)
    assert np.max(_rel(fs, md)[[2, 3]]) > 1e-2


def test_unweighted_load_row_fit_breaks_the_equilibrium(bwb):
    """The defect that made FS and MD differ by ~10 %: cut-load rows fitted with equal column
    weights are not the resultant of the same fitted forces that drive the modes."""
    ac, _, full, m = bwb
    ma_unweighted = _ma(ac, m, full, unweighted=True)
    ma = _ma(ac, m, full)
    # the two MA recoveries see the same motion; only the fit of their aerodynamic rows differs
    assert np.max(_rel(ma, ma_unweighted)[[2, 3]]) > 5e-3  # 0.85 % measured, against < 1e-6 consistent


def test_state_space_all_modes_fs_equals_md_and_md_converges():
    """Coarse BWB, undamped structure: with every mode in the plant FS == MD (~1e-6);
    with fewer modes MD misses up to tens of percent while MA still matches FS."""
    cfg = _coarse_cfg()
    ac = build_aircraft(cfg)
    case = select_cases(cfg, 4)[0]
    full = modal_analysis(ac.beam, case.fuel_fraction, None, 0.0)
    n_all = full.n_modes - full.n_rigid
    errs = {}
    for ne in (6, 20, n_all):
        acn = replace(ac, config=_with_modes(cfg, n_elastic=ne))
        m = build_case(acn, case)
        fs = _fs(m)
        errs[ne] = _rel(fs, _md(acn, m))
        assert np.all(_rel(fs, _ma(acn, m, full)) < 2e-5), ne
    assert np.all(errs[n_all] < 2e-5), errs[n_all]
    assert np.max(errs[6]) > 1e-2 and np.max(errs[20]) > 1e-3


@pytest.mark.parametrize("n_lag, rigid", [(4, False), (8, False), (8, True)])
def test_roger_fits_build_with_loads_in_equilibrium(n_lag, rigid):
    """rfa: {method: roger} builds end to end, its cut-load rows fitted by Roger's own operator
    (linear entry by entry, test_roger_fit_is_linear_in_the_data), and the plant's
    force-summation loads equal the mode-acceleration recovery of its motion; with the
    rigid-body weights too (rfa.rigid_body_weights)."""
    cfg = _coarse_cfg()
    cfg = cfg.model_copy(update={"rfa": cfg.rfa.model_copy(update={"method": "roger", "n_lag": n_lag,
                                                                   "rigid_body_weights": rigid})})
    ac = build_aircraft(cfg)
    case = select_cases(cfg, 4)[0]
    m = build_case(ac, case)
    assert m.fit.kind == "roger" and m.fit_error.total < 0.05
    full = modal_analysis(ac.beam, case.fuel_fraction, None, 0.0)
    assert np.all(_rel(_fs(m), _ma(ac, m, full)) < 2e-5)


# ------------------------------------------------------------------ the consistent row fit itself (Eq. 10)
def _synthetic(seed):
    rng = np.random.default_rng(seed)
    ks = np.r_[0.0, np.geomspace(0.01, 2.0, 14)]
    lags = np.array([0.1, 0.4, 1.2])
    nr, nc = 5, 6
    dc = np.r_[np.ones(nc - 1, bool), False]
    p = 1j * ks
    # column magnitudes spread over 4 decades so that the minimum-state weights matter
    colscale = np.logspace(0, -4, nc)
    a0, a1, a2 = (rng.normal(size=(nr, nc)) * colscale for _ in range(3))
    lagm = rng.normal(size=(3, nr, nc)) * colscale
    q = (a0 + p[:, None, None] * a1 * dc + (p * p)[:, None, None] * a2 * dc
         + sum(lagm[j] * (p / (p + lags[j]))[:, None, None] for j in range(3))
         + 0.05 * colscale * np.exp(-ks)[:, None, None] * np.sin(5 * ks)[:, None, None])
    return ks, q, lags, dc, rng


@pytest.mark.parametrize("weighted", [False, True, "rigid"])
def test_roger_fit_is_linear_in_the_data(weighted):
    """Roger's fit is one linear least-squares operator applied entry by entry, its k = 0 value and
    quasi-steady slopes included, with or without the weights of the reduced frequencies (the
    same for every entry): rows T Q fitted by roger_fit itself are exactly T times the
    fitted Q. The chain fits the cut loads of a Roger model this way (dzvload.aero.pipeline.fit_gaf),
    so they are the resultant of the fitted forces without refitting the modal rows."""
    ks, q, lags, dc, rng = _synthetic(3)
    t = rng.normal(size=(3, q.shape[1]))
    slope = rng.normal(size=q.shape[1:])
    slope[:, ~dc] = np.nan
    w = rfa.relative_weights(ks, 0.05) if weighted else None
    kw = dict(weights=w)
    if weighted == "rigid":   # two columns with the rigid-body weights, one of them with its slope fixed
        kw.update(rigid_weights=rfa.rigid_body_weights(ks, 0.05), rigid_cols=[0, 1])
    fit = rfa.roger_fit(ks, q, lags, dc, slope0=slope, **kw)
    rows = rfa.roger_fit(ks, np.einsum("lr,krc->klc", t, q), lags, dc, slope0=t @ slope, **kw)
    scale = np.max(np.abs(fit.evaluate(ks)))
    assert np.allclose(rows.evaluate(ks), np.einsum("lr,krc->klc", t, fit.evaluate(ks)), rtol=0, atol=1e-9 * scale)
    assert np.allclose(rows.d, t @ fit.d, rtol=0, atol=1e-9 * np.max(np.abs(fit.d)))
    assert np.array_equal(rows.e, fit.e) and np.array_equal(rows.lags, fit.lags)


@pytest.mark.parametrize("kind", ["minimum_state", "roger"])
def test_output_rows_of_linear_combinations_are_the_combinations_of_the_fit(kind):
    """Linearity: rows T Q fitted by fit_output_rows are exactly T times the fitted Q (so fitted
    cut loads are the resultant of the fitted forces), for both RFA kinds."""
    ks, q, lags, dc, rng = _synthetic(3)
    fit = (rfa.minimum_state_fit(ks, q, lags, dc) if kind == "minimum_state" else rfa.roger_fit(ks, q, lags, dc))
    t = rng.normal(size=(3, q.shape[1]))
    rows = coupled.fit_output_rows(fit, ks, q, np.einsum("lr,krc->klc", t, q))
    scale = np.max(np.abs(fit.evaluate(ks)))
    assert np.allclose(rows.evaluate(ks), np.einsum("lr,krc->klc", t, fit.evaluate(ks)), rtol=0, atol=1e-8 * scale)
    assert np.allclose(rows.d, t @ fit.d, rtol=0, atol=1e-8 * np.max(np.abs(fit.d)))
    if kind == "minimum_state":
        # the plain equal-weight refit is not linear in that sense
        plain = rfa.fit_rows(fit, ks, np.einsum("lr,krc->klc", t, q))
        assert not np.allclose(plain.d, t @ fit.d, rtol=0, atol=1e-4 * np.max(np.abs(fit.d)))
