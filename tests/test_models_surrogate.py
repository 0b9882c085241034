"""Built-in surrogate BWB: physics checks against closed forms and second methods."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import scipy.integrate
import yaml

from dzvload.errors import ModelError
from dzvload.models import build_mass_cases, cas_loop, is_stable, load_aircraft_config, response_peaks, sas_loop
from dzvload.models.aircraft_config import parse_aircraft_config
from dzvload.models.atmosphere import G0
from dzvload.models.datcom import datcom_lift_slope
from dzvload.models.statespace import LOAD_OUTPUTS, STANDARD_OUTPUTS
from dzvload.models.surrogate import _Model, _root_loads


@pytest.fixture(scope="module")
def cfg():
    return load_aircraft_config()


@pytest.fixture(scope="module")
def cases(cfg):
    return build_mass_cases(cfg)


def variant(cfg, **changes):
    d = json.loads(cfg.model_dump_json())
    for key, val in changes.items():
        t = d
        parts = key.split(".")
        for p in parts[:-1]:
            t = t[int(p)] if isinstance(t, list) else t[p]
        t[parts[-1]] = val
    return parse_aircraft_config(d)


def test_seven_mass_cases_with_standard_signals(cases):
    assert [c.id for c in cases] == [1, 2, 3, 4, 5, 6, 7]
    assert [c.fuel_fraction for c in cases] == [0, 1 / 16, 1 / 8, 1 / 4, 1 / 2, 3 / 4, 1]  # Table 1
    for c in cases:
        assert c.plant.inputs == ("elevator",)
        assert set(STANDARD_OUTPUTS) <= set(c.plant.outputs)
        assert set(c.static_loads) == set(LOAD_OUTPUTS)


def test_deterministic(cfg, cases):
    again = build_mass_cases(cfg, ids=[4])[0]
    ref = cases[3]
    for m in "ABCD":
        assert getattr(again.plant, m).tobytes() == getattr(ref.plant, m).tobytes()
    assert again.static_loads == ref.static_loads and again.sas_gains == ref.sas_gains


def test_mc4_eta_z_peaks_two_ways(cases):
    plant = cases[3].plant
    # (1) python-control exact response, refined maxima
    peaks = [w for w, _ in response_peaks(plant, "elevator", "eta_z_law", 3.0, 30.0)]
    # (2) direct (jwI - A)^-1 B solve on a fine grid
    w = np.linspace(3.0, 30.0, 27001)
    c, d = plant.output_matrix(["eta_z_law"])
    n = plant.n_states
    g = np.array([(c @ np.linalg.solve(1j * wk * np.eye(n) - plant.A, plant.B) + d)[0, 0] for wk in w])
    mag = np.abs(g)
    direct = [w[i] for i in range(1, len(w) - 1) if mag[i] > mag[i - 1] and mag[i] >= mag[i + 1]]
    for target in (5.94, 12.58):  # paper, Fig. 7
        a = min(peaks, key=lambda x: abs(x - target))
        b = min(direct, key=lambda x: abs(x - target))
        assert abs(a - target) / target < 0.03
        assert abs(b - target) / target < 0.03
        assert abs(a - b) < 2e-3


def test_free_free_frequencies_fall_as_fuel_is_added(cases):
    """Rayleigh: adding mass never raises a structural eigenfrequency (same stiffness)."""
    for i in range(3):
        f = [c.info["modes_in_vacuo"][i]["free_free_rad_s"] for c in cases]
        assert all(b <= a + 1e-9 for a, b in zip(f, f[1:]))
    first = [min(response_peaks(c.plant, "elevator", "eta_z_law", 3.0, 30.0))[0] for c in cases]
    assert first[0] > first[3] > first[6]


def test_stability_open_loop_and_default_gains(cases, cfg):
    tau = cfg.control.actuator_time_constant
    unstable_open = []
    for c in cases:
        ev = c.plant.poles()
        elastic = ev[np.abs(ev.imag) > 3.0]
        assert np.all(elastic.real < 0), f"MC{c.id} flutters"
        if np.max(ev.real) > 0:
            unstable_open.append(c.id)
        assert is_stable(sas_loop(c.plant, c.sas_gains, tau)), f"MC{c.id} SAS"
        assert is_stable(cas_loop(c.plant, c.cas_gains, tau)), f"MC{c.id} CAS"
        assert c.sas_gains["k_alpha"] > 0 and c.sas_gains["k_q"] > 0
    assert unstable_open  # statically unstable in part of the envelope (Fig. 3a)
    flex = [c.info["static_margin_flexible"] for c in cases]
    assert flex[0] > 0 > flex[-1]


def test_mass_cg_inertia_hand_sum(cfg, cases):
    c1, c7 = cases[0], cases[6]
    items = [(i.mass, i.x, i.radius_of_gyration) for i in cfg.centre_body]
    wings = 2 * (cfg.wing.structure_mass + cfg.wing.tip_fin.mass)
    assert abs(c1.info["mass_kg"] - (sum(m for m, _, _ in items) + wings)) < 1e-6
    fuel = sum(t.capacity * (2 if t.kind == "wing" else 1) for t in cfg.fuel.tanks)
    assert abs(c7.info["mass_kg"] - c1.info["mass_kg"] - fuel) < 1e-6


def test_datcom_lift_slope_formula():
    # A = 6, M = 0.85, tan(L/2) = 0.6, kappa = 0.95, evaluated by hand
    beta = math.sqrt(1 - 0.85**2)
    ref = 2 * math.pi * 6 / (2 + math.sqrt(4 + (6 * beta / 0.95) ** 2 * (1 + 0.36 / beta**2)))
    assert abs(datcom_lift_slope(6.0, 0.85, 0.6, 0.95) - ref) < 1e-12
    assert 4.0 < ref < 6.0


def _schrenk(cfg, mdl, y):
    c = np.interp(y, [s.y for s in cfg.planform], [s.chord for s in cfg.planform])
    s = cfg.planform[-1].y
    ce = 4 * mdl.S / (math.pi * 2 * s) * math.sqrt(max(0.0, 1 - (y / s) ** 2))
    return 0.5 * (c + ce)


def test_static_1g_root_loads_hand_calculation(cfg):
    """Stiff, untwisted wing without dihedral: 1g Fz, Mx from lift and weight outboard of the cut."""
    stiff = variant(cfg, **{"wing.bending_stiffness_root": 1e13, "wing.torsion_stiffness_root": 1e13,
                            "wing.dihedral_deg": 0.0, "aero.cd0": 0.0, "aero.incidence": [{"y": 0.0, "incidence_deg": 0.0}]})
    mdl = _Model(stiff, stiff.mass_cases[0])  # MC1: no fuel
    from dzvload.models.surrogate import _static_root_loads

    loads = _static_root_loads(mdl)
    a0 = mdl.trim.alpha0
    ae = a0 - math.radians(stiff.aero.zero_lift_aoa_deg)
    yr, tip = stiff.wing.root_cut_y, stiff.planform[-1].y
    q = 11069.0
    k = mdl.cl_alpha * q * ae
    lift = k * scipy.integrate.quad(lambda y: _schrenk(stiff, mdl, y), yr, tip, points=[yr], limit=200)[0]
    lift_m = k * scipy.integrate.quad(lambda y: _schrenk(stiff, mdl, y) * (y - yr), yr, tip, limit=200)[0]
    w = stiff.wing
    cp = lambda y: np.interp(y, [s.y for s in stiff.planform], [s.chord for s in stiff.planform]) ** w.mass_exponent
    norm = scipy.integrate.quad(cp, yr, tip)[0]
    mom = scipy.integrate.quad(lambda y: cp(y) * (y - yr), yr, tip)[0]
    weight = G0 * math.cos(a0) * (w.structure_mass + w.tip_fin.mass)
    weight_m = G0 * math.cos(a0) * (w.structure_mass * mom / norm + w.tip_fin.mass * (tip - yr))
    # lift is perpendicular to the flight path: its body-z share is cos(alpha0); induced drag adds d sin(alpha0)
    fz = lift * math.cos(a0) - weight
    mx = lift_m * math.cos(a0) - weight_m
    assert abs(loads["Fz"] - fz) / abs(fz) < 2e-3
    assert abs(loads["Mx"] - mx) / abs(mx) < 5e-3
    assert loads["Fz"] > 0 and loads["Mx"] > 0  # net lift outboard, bending tip up


def test_root_loads_under_alpha_and_inertia_relief(cfg):
    """Force summation rows: aerodynamic load of a unit alpha and inertial load of a unit pitch acceleration."""
    stiff = variant(cfg, **{"wing.bending_stiffness_root": 1e13, "wing.torsion_stiffness_root": 1e13,
                            "wing.dihedral_deg": 0.0})
    mdl = _Model(stiff, stiff.mass_cases[0])
    r = mdl.rows()
    ix = r["ix"]
    loads = _root_loads(mdl, r)
    V, U0 = mdl.fc.speed, r["U0"]
    yr, tip = stiff.wing.root_cut_y, stiff.planform[-1].y
    # a unit w gives d(alpha) = U0/V^2; the wing's additional lift q CL_alpha c_s(y) d(alpha)
    dal = U0 / V**2
    lift = 11069.0 * mdl.cl_alpha * dal * scipy.integrate.quad(lambda y: _schrenk(stiff, mdl, y), yr, tip, limit=200)[0]
    fz_w = loads[LOAD_OUTPUTS.index("Fz"), ix.w]
    assert abs(fz_w - lift * math.cos(mdl.trim.alpha0)) / lift < 0.02  # small extra terms: dynamic-pressure, drag
    # pure pitch acceleration: d'Alembert force -m a_z with a_z = -x qdot on every outboard point
    p = mdl.pts
    sel = p.wing
    x = mdl.x_pt[sel]
    fz_qd = loads[LOAD_OUTPUTS.index("Fz"), ix.qd]
    mx_qd = loads[LOAD_OUTPUTS.index("Mx"), ix.qd]
    # loads frame z up: Fz = -(sum of body-z forces) = -(sum m x) ... computed from the YAML masses by quadrature
    w = stiff.wing
    X_cg = mdl.X_cg
    xle = lambda y: np.interp(y, [s.y for s in stiff.planform], [s.x_le for s in stiff.planform])
    ch = lambda y: np.interp(y, [s.y for s in stiff.planform], [s.chord for s in stiff.planform])
    cp = lambda y: ch(y) ** w.mass_exponent
    norm = scipy.integrate.quad(cp, yr, tip)[0]
    sx = w.structure_mass / norm * scipy.integrate.quad(lambda y: cp(y) * (X_cg - xle(y) - w.mass_axis * ch(y)), yr, tip)[0]
    sx += w.tip_fin.mass * (X_cg - w.tip_fin.x)
    sxy = w.structure_mass / norm * scipy.integrate.quad(
        lambda y: cp(y) * (X_cg - xle(y) - w.mass_axis * ch(y)) * (y - yr), yr, tip)[0]
    sxy += w.tip_fin.mass * (X_cg - w.tip_fin.x) * (tip - yr)
    assert abs(fz_qd - (-sx)) / abs(sx) < 0.01
    assert abs(mx_qd - (-sxy)) / abs(sxy) < 0.01
    assert np.sum(p.m[sel]) == pytest.approx(w.structure_mass + w.tip_fin.mass)
    assert np.allclose(x, mdl.X_cg - p.X[sel])


def test_short_period_approximation_matches_eigenvalues(cfg):
    """Stiff wing, quasi-steady: 2x2 short period from hand-integrated strip derivatives."""
    stiff = variant(cfg, **{"wing.bending_stiffness_root": 1e13, "wing.torsion_stiffness_root": 1e13,
                            "aero.unsteady": False})
    case = build_mass_cases(stiff, ids=[4])[0]
    mdl = _Model(stiff, stiff.mass_cases[3])
    q, V = 11069.0, mdl.fc.speed
    tip = stiff.planform[-1].y
    ys = [s.y for s in stiff.planform]
    xle = lambda y: np.interp(y, ys, [s.x_le for s in stiff.planform])
    ch = lambda y: np.interp(y, ys, [s.chord for s in stiff.planform])
    brk = [s.y for s in stiff.planform]
    la = lambda y: q * mdl.cl_alpha * _schrenk(stiff, mdl, y)  # N/rad per m
    xq = lambda y: mdl.X_cg - xle(y) - 0.25 * ch(y)
    x3 = lambda y: mdl.X_cg - xle(y) - 0.75 * ch(y)
    integ = lambda f: 2 * scipy.integrate.quad(f, 0, tip, points=brk, limit=400)[0]
    Zw = -integ(la) / V
    Mw = integ(lambda y: la(y) * xq(y)) / V
    Zq = integ(lambda y: la(y) * x3(y)) / V
    Mq = -integ(lambda y: la(y) * xq(y) * x3(y)) / V
    m, I = mdl.mass, mdl.I_yy
    A2 = np.array([[Zw / m, (Zq / m + V)], [Mw / I, Mq / I]])
    sp = np.linalg.eigvals(A2)
    ev = case.plant.poles()
    for s in sp:
        near = ev[np.argmin(np.abs(ev - s))]
        assert abs(near - s) / abs(s) < 0.05


def test_config_errors_name_yaml_path(tmp_path, cfg):
    d = json.loads(cfg.model_dump_json())
    d["wing"]["n_modez"] = 3
    f = tmp_path / "a.yaml"
    f.write_text(yaml.safe_dump(d))
    with pytest.raises(ModelError, match=r"wing\.n_modez"):
        load_aircraft_config(f)
    d = json.loads(cfg.model_dump_json())
    d["mass_cases"][2]["fuel_fraction"] = 1.5
    f.write_text(yaml.safe_dump(d))
    with pytest.raises(ModelError, match=r"mass_cases\[2\]\.fuel_fraction"):
        load_aircraft_config(f)
    with pytest.raises(ModelError, match="readable"):
        load_aircraft_config(tmp_path / "none.yaml")
    f.write_text("a: [1, 2")
    with pytest.raises(ModelError, match="YAML syntax"):
        load_aircraft_config(f)
    with pytest.raises(ModelError, match="--mass-case"):
        build_mass_cases(cfg, ids=[8])


def test_yaml_every_parameter_commented():
    import re
    from importlib.resources import files

    text = (files("dzvload") / "data" / "aircraft" / "nacre_bwb_surrogate.yaml").read_text()
    data = yaml.safe_load(text)
    assert data["flight"] == {"mach": 0.85, "dynamic_pressure": 11069.0}
    # every "key: number/list/mapping" line carries a comment (list rows of Table 1 and of the
    # incidence table are covered by their block's comment)
    pat = re.compile(r"^\s*(- )?\{?\w+: [-0-9\[{]")
    bare = [ln for ln in text.splitlines() if pat.match(ln) and "#" not in ln
            and "fuel_fraction" not in ln and "incidence_deg" not in ln]
    assert bare == []


def test_acker_matches_python_control():
    """Ackermann pole placement against python-control's acker (second method)."""
    import control

    from dzvload.models.laws import acker

    rng = np.random.default_rng(7)
    for n in (2, 3, 4):
        A = rng.normal(size=(n, n))
        B = rng.normal(size=(n, 1))
        poles = [-1.0 + 2.0j, -1.0 - 2.0j, -3.0, -0.5][:n] if n != 3 else [-1.0 + 2.0j, -1.0 - 2.0j, -3.0]
        K = acker(A, B, poles)
        K_ref = np.asarray(control.acker(A, B, poles)).reshape(-1)
        assert np.allclose(K, K_ref, rtol=1e-9, atol=1e-12)
        assert np.allclose(np.sort_complex(np.linalg.eigvals(A - B @ K[None, :])), np.sort_complex(np.array(poles)), atol=1e-8)


def test_trim_newton_matches_scipy_fsolve(cfg):
    """The 1 g trim solved by the module's Newton iteration equals MINPACK's hybrd (scipy.optimize.fsolve)."""
    import scipy.optimize

    for spec in cfg.mass_cases:
        mdl = _Model(cfg, spec)
        z_n = np.r_[mdl.trim.alpha0, mdl.trim.delta0, mdl.trim.thrust, mdl.trim.eta0]
        z_f = scipy.optimize.fsolve(mdl._trim_residual, z_n * 1.05 + np.r_[0.01, -0.01, 0.0, np.zeros(mdl.n)], xtol=1e-13)
        assert np.max(np.abs(mdl._trim_residual(z_f))) < 1e-9
        np.testing.assert_allclose(z_n, z_f, rtol=1e-8, atol=1e-12)
        assert np.max(np.abs(mdl._trim_residual(z_n))) < 1e-12


def test_newton_solve_closed_form_and_failure():
    """Newton on a system with a known root; a system without a root reports failure instead of a number."""
    from dzvload.models.surrogate import newton_solve

    def f(z):  # root: x = 2, y = ln 3
        return np.array([z[0] ** 2 - 4.0, np.exp(z[1]) - 3.0 + 0.1 * (z[0] - 2.0)])

    z, msg = newton_solve(f, np.array([1.0, 0.0]), np.ones(2))
    assert msg == "converged"
    np.testing.assert_allclose(z, [2.0, math.log(3.0)], rtol=0, atol=1e-12)
    z, msg = newton_solve(lambda z: np.array([z[0] ** 2 + 1.0]), np.array([0.5]), np.ones(1))
    assert msg != "converged"
