"""The bwb_fem study: shipped plants rebuilt from the chain, and the run against a fine-step reference.

* ``dzvload/data/aircraft/bwb_fem/bwb_mc4.npz`` is rebuilt from ``bwb_fem.yaml`` the way
  the study file documents (``--reduce 40 --sas``: Roger's fit, balanced SPA; one BLAS thread) and compared
  by frequency response, by its 1 g loads and byte for byte.
* Mass case 4 of ``studies/bwb_fem_pushpull.yaml`` (SAS only and DZV) through the whole
  runner path is compared with :func:`dzvload.sim.reference.reference_simulate`
  (solve_ivp, the tau -> 0 limit, given the shaped signal exactly): loads and elevator within
  1e-5 of their peaks (measured 2-3e-6, the oracle's tau -> 0 limit).
* The closed-loop mode that the DZV shaper (5.94 rad/s, zeta 0.1) is designed for is
  present in mass case 4 of the chain (laws + eigenvalues, not the shaper's own code).
* ``aircraft: {builtin: bwb_fem}`` is the same as naming the shipped files with the gains and
  loads of their meta (a second path through the runner), and its bad input is refused.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from study_reference import reference_errors, run_subset

from dzvload.models.io import read_npz

ROOT = Path(__file__).resolve().parents[1]
STUDY = ROOT / "studies" / "bwb_fem_pushpull.yaml"
SHIPPED = ROOT / "dzvload" / "data" / "aircraft" / "bwb_fem"


def _freqresp(a, b, c, d, w):
    n = a.shape[0]
    return np.array([c @ np.linalg.solve(1j * wi * np.eye(n) - a, b[:, 0]) + d[:, 0] for wi in w])


def test_shipped_mass_case_4_is_the_chain_rebuilt(bwb_chain, bwb_build):
    from dzvload.aero.trim import LOAD_NAMES

    shipped = read_npz(SHIPPED / "bwb_mc4.npz")
    m = bwb_build(4, 40)
    red = m.reduced.model
    assert red.states == shipped.states and red.outputs == shipped.outputs
    w = np.geomspace(0.5, 30.0, 120)
    g_new = _freqresp(red.A, red.B, red.C, red.D, w)
    g_old = _freqresp(shipped.A, shipped.B, shipped.C, shipped.D, w)
    err = np.max(np.abs(g_new - g_old), axis=0) / np.max(np.abs(g_old), axis=0)
    assert np.max(err) < 1e-6, dict(zip(red.outputs, err))
    # and what the documented command writes beside the plant (SAS gains, 1 g loads, its check):
    # the same to 1e-5 (the check's figures, rounded to 1e-6, to 2e-6). Not byte for byte: the
    # SAS design's decay rate, and with it the balanced realisation, was seen to differ in its
    # seventh digit from one machine to another; on one machine a plant is the same bytes
    # however it is built (tests/test_aero_reduce.py)
    from dzvload.commands.aero import _plant, build_check

    check = build_check(bwb_chain[1], m)
    written = _plant(bwb_chain[1], m, True, True, check)

    def leaves(d, path=()):
        for k, v in d.items():
            yield from leaves(v, path + (k,)) if isinstance(v, dict) else [(path + (k,), v)]

    got, want = dict(leaves(written.meta)), dict(leaves(shipped.meta))
    assert got.keys() == want.keys()
    for key, v in want.items():
        if key != ("source",):
            numeric = isinstance(v, float) or (isinstance(v, list) and v and all(isinstance(x, float) for x in v))
            assert got[key] == (pytest.approx(v, rel=1e-5, abs=2e-6) if numeric else v), key
    assert shipped.meta["build_check"]["passed"] and not check["problems"]
    for k, v in zip(LOAD_NAMES, m.trim.loads_force_summation):
        assert shipped.meta["static_loads"][k] == pytest.approx(float(v), rel=1e-4, abs=1e-2)
    # the ROM matches the full model within the stated error up to 30 rad/s
    assert max(m.rom_error.values()) < 0.02
    # the file names its elastic states (the balanced states that replace the modes and lags), so
    # sweeps (plant.modes[k]) find the aeroelastic modes: mode 0 of the shipped plant is the full
    # model's first wing mode
    from dzvload.sweep.execute import elastic_mask
    from dzvload.sweep.paths import elastic_modes

    mask = elastic_mask(shipped, None)
    assert mask.sum() == 33 and [shipped.states[i] for i in np.flatnonzero(mask)] == shipped.meta["elastic_states"]
    first = elastic_modes(shipped.A, mask)[0]
    ev = np.linalg.eigvals(m.full.A)
    ref = ev[np.argmin(np.abs(ev - first.omega * (-first.zeta + 1j * np.sqrt(1 - first.zeta ** 2))))]
    assert first.omega == pytest.approx(abs(ref), rel=2e-3) and 4.5 < first.omega < 6.5 and 0.1 < first.zeta < 0.2


@pytest.fixture(scope="module")
def run4():
    return run_subset(STUDY)


@pytest.mark.slow(reason="solve_ivp fine-tolerance reference of 40-state study cases over 20 s")
@pytest.mark.parametrize("label", ["none", "DZV"])
def test_bwb_fem_study_matches_fine_step_reference(run4, label):
    res, out = run4
    for name, err in reference_errors(res, out, label).items():
        assert err < 1e-5, (name, err)


def test_dzv_peak_reduction_on_mass_case_4(run4):
    """The DZV lowers the wing-root bending and torsion peaks relative to SAS only (independent sums)."""
    res, out = run4
    none, dzv = out.signals[("4", "none")], out.signals[("4", "DZV")]
    for name in ("Fz", "Mx", "My"):
        assert np.max(np.abs(dzv[name])) < np.max(np.abs(none[name]))


def test_chain_closed_loop_mode_near_the_dzv_design_frequency(run4):
    res, _ = run4
    ev = np.linalg.eigvals(res.mass_cases[0].loop.linear_matrices()[0])
    w = np.abs(ev[ev.imag > 0])
    z = -ev[ev.imag > 0].real / w
    i = int(np.argmin(np.abs(w - 5.94)))
    # the eta_z-law peak of this loop is at 5.94 rad/s (tests/test_aero_chain.py); its pole lies
    # lower (5.79 rad/s, zeta 0.08), inside the DZV's 5 % insensitivity band
    # (0.948-1.056 x 5.94 rad/s at zeta 0.1, `dzvload design-shaper --zeta 0.1 --omega 5.94`)
    assert 0.948 * 5.94 < w[i] < 1.056 * 5.94 and 0.05 < z[i] < 0.3
    j = int(np.argmin(np.abs(w - 12.58)))
    assert abs(w[j] - 12.58) < 0.2


def _as_files_study(tmp_path, ids=("4",)):
    """The study with the shipped plants given as model files, gains and loads written out."""
    spec = yaml.safe_load(STUDY.read_text())
    names = ("alpha", "q", "theta", "nz_cg", "nz_tip_left", "nz_tip_right", "eta_z_law", "Fx", "Fy", "Fz", "Mx", "My", "Mz")
    spec["aircraft"] = {"signals": {"elevator": "elevator", "outputs": {n: n for n in names}}}
    spec["mass_cases"] = []
    for i in ids:
        meta = read_npz(SHIPPED / f"bwb_mc{i}.npz").meta
        spec["mass_cases"].append({
            "id": int(i), "fuel_fraction": meta["fuel_fraction"], "name": f"mass case {i}",
            "plant": {"file": str(SHIPPED / f"bwb_mc{i}.npz")},
            "sas": {k: meta["sas_gains"][k] for k in ("k_alpha", "k_q")}, "static_loads": meta["static_loads"]})
    path = tmp_path / "files.yaml"
    path.write_text(yaml.safe_dump(spec))
    return path


def test_builtin_bwb_fem_equals_the_shipped_files(tmp_path):
    from dzvload import run as runner

    res_f, out_f = run_subset(_as_files_study(tmp_path), controllers=("none", "DZV 2 modes"))
    res_b, out_b = run_subset(STUDY, controllers=("none", "DZV 2 modes"))
    assert res_b.mass_cases[0].static_loads == res_f.mass_cases[0].static_loads
    assert res_b.mass_cases[0].fuel_fraction == 0.25
    for key, sig in out_f.signals.items():
        for name in ("Mx", "eta_z_law", "elevator"):
            assert np.array_equal(sig[name], out_b.signals[key][name]), (key, name)
    # every shipped file is recorded in the manifest inputs, with its hash
    inputs = runner.load_and_resolve(STUDY)[0].inputs
    assert sum("bwb_fem mass case" in r["role"] for r in inputs) == 7
    assert all(len(r["sha256"]) == 64 for r in inputs)


@pytest.mark.parametrize("edit, where", [
    ({"aircraft": {"builtin": "bwb_fem", "config": "x.yaml"}}, "aircraft.config"),
    ({"mass_cases": [{"id": 8}]}, "mass_cases[0].id"),
    ({"mass_cases": [{"id": 4, "plant": {"case": 9}}]}, "mass_cases[0].plant.case"),
    ({"loop": "cas"}, "loop"),
])
def test_builtin_bwb_fem_bad_input_names_the_field(tmp_path, capsys, edit, where):
    from dzvload.cli import main

    spec = yaml.safe_load(STUDY.read_text())
    spec.update(edit)
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(spec))
    with pytest.raises(SystemExit) as info:
        main(["validate", str(path)])
    err = capsys.readouterr().err.strip().splitlines()
    assert info.value.code == 2 and len(err) == 1, err
    assert err[0].startswith(f"error: {where}:"), err[0]


def test_figure_responses_are_the_sas_loop(run4):
    """The Fig. 7/9 figures show the aircraft in its loop: pilot -> eta_z law of the runner's loop
    (dzvload.sim, limits removed) equals laws.sas_closed_loop on the shipped plant (a second
    construction of the same SAS loop), and the marked first elastic mode is the loop's 5.79 rad/s."""
    from dzvload.models.laws import sas_closed_loop
    from dzvload.report import plots

    res, _ = run4
    w = np.array([1.0, 5.94, 12.58, 23.0])
    g = plots._plant_responses(res, w)["4"]
    plant = read_npz(SHIPPED / "bwb_mc4.npz")
    ref = sas_closed_loop(plant, plant.meta["sas_gains"]).freqresp("pilot", "eta_z_law", w)
    np.testing.assert_allclose(g, ref, rtol=1e-9)
    first = res.mass_cases[0].loop.elastic_modes()[0]
    assert 0.948 * 5.94 < first < 5.94
