"""Runner: case matrix, one batched simulation, metrics against second methods, output files."""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from dzvload import run as runner
from dzvload.report.tables import read_metrics_csv

STUDY = {
    "name": "small",
    "aircraft": {"builtin": "nacre_bwb_surrogate"},
    "mass_cases": [{"id": 4}, {"id": 7}],
    "controllers": [
        {"type": "none"},
        {"type": "shaper", "kind": "dzv", "omega": 5.94, "zeta": 0.1, "params": {"alpha": 0.25}, "label": "DZV"},
        {"type": "filter", "kind": "butterworth", "omega": 5.94, "params": {"order": 2}, "label": "Butterworth"},
    ],
    "maneuver": {"type": "push_pull", "push_deg": 0.5, "pull_deg": -0.5, "t_start_s": 0.5, "ramp_s": 0.2, "push_s": 1.5, "pull_s": 1.5},
    "simulation": {"duration_s": 8.0, "dt_s": 0.005},
}


def _write(tmp_path: Path, study: dict, name: str = "small.yaml") -> Path:
    p = tmp_path / name
    p.write_text(yaml.safe_dump(study, sort_keys=False))
    return p


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    """A resolved small study, its run output and metrics rows (shared by the tests)."""
    d = tmp_path_factory.mktemp("small")
    path = _write(d, STUDY)
    res, text = runner.load_and_resolve(path)
    out, rows = runner.run(res)
    return res, out, rows, path


def test_case_matrix_in_one_simulate_call(tmp_path, monkeypatch):
    import dzvload.sim as sim

    calls = []
    real = sim.simulate

    def counting(loops, t, ref, record=None, method="auto"):
        calls.append((len(loops), len(ref)))
        return real(loops, t, ref, record=record, method=method)

    monkeypatch.setattr(sim, "simulate", counting)
    res, _ = runner.load_and_resolve(_write(tmp_path, STUDY))
    out = runner.simulate_cases(res)
    assert calls == [(6, 6)]  # 2 mass cases x 3 controllers, ONE call
    assert set(out.signals) == {(m, c) for m in ("4", "7") for c in ("none", "DZV", "Butterworth")}


def test_feedforward_is_exact_apply_of_pilot(small):
    res, out, _, _ = small
    dzv = next(c for c in res.controllers if c.label == "DZV").element
    np.testing.assert_array_equal(out.signals[("4", "DZV")]["feedforward"], dzv.apply(res.time, res.pilot))
    np.testing.assert_array_equal(out.signals[("4", "none")]["feedforward"], res.pilot)
    # pilot: push-pull 0.5 deg, 0.2 s ramps from 0.5 s
    assert res.pilot.max() == pytest.approx(math.radians(0.5))
    assert res.pilot[res.time <= 0.5].max() == 0.0


def test_linear_response_matches_lsim(small):
    """Second method: with no actuator limit active, the loop is LTI, and scipy's lsim gives
    its response. none: the pilot (straight lines between samples, exact in lsim's
    first-order hold); Butterworth: the filter in series with the loop (python-control's
    series connection) driven by the pilot; DZV: the exact shaped signal on a grid 40 times
    finer (the hold's error falls like the step squared). The engine takes every
    feed-forward element exactly between its own samples, so all three agree."""
    import control
    from scipy.signal import lsim

    res, out, rows, _ = small
    lim = {(r["mass_case"], r["controller"], r["metric"]): r["value"] for r in rows if r["metric"] in ("time_rate_limited", "time_saturated")}
    assert all(v == 0.0 for v in lim.values())  # small manoeuvre: linear regime
    mc = res.mass_cases[0]
    F, G, C, D = mc.loop.linear_matrices()
    outs = list(mc.plant.outputs)
    t, u = res.time, res.pilot
    els = {c.label: c.element for c in res.controllers}
    fine = np.linspace(t[0], t[-1], 40 * (t.size - 1) + 1)
    bw = els["Butterworth"]
    series = control.series(control.tf(list(bw.num), list(bw.den)), control.ss(F, G, C, D))
    second = {
        "none": lsim((F, G, C, D), u, t, interp=True)[1],
        "Butterworth": lsim((series.A, series.B, series.C, series.D), u, t, interp=True)[1],
        "DZV": lsim((F, G, C, D), els["DZV"].apply(fine, np.interp(fine, t, u)), fine, interp=True)[1][::40],
    }
    for ctrl, y in second.items():
        for name in ("Mx", "Fz", "q", "eta_z_law"):
            got = out.signals[(mc.id, ctrl)][name]
            ref = y[:, outs.index(name)]
            assert np.max(np.abs(got - ref)) <= 1e-6 * np.max(np.abs(ref)), (ctrl, name)


def test_eta_z_law_is_eq17(small):
    _, out, _, _ = small
    s = out.signals[("7", "DZV")]
    np.testing.assert_allclose(s["eta_z_law"], 0.5 * s["nz_tip_left"] + 0.5 * s["nz_tip_right"] - s["nz_cg"], atol=1e-9)


def _value(rows, mc, ctrl, sig, metric):
    hits = [r["value"] for r in rows if (r["mass_case"], r["controller"], r["signal"], r["metric"]) == (mc, ctrl, sig, metric)]
    assert len(hits) == 1, (mc, ctrl, sig, metric)
    return hits[0]


def test_metrics_against_direct_numpy(small):
    res, out, rows, _ = small
    mc = res.mass_cases[1]
    ref = out.signals[(mc.id, "none")]["Mx"]
    y = out.signals[(mc.id, "DZV")]["Mx"]
    static = mc.static_loads["Mx"]
    assert _value(rows, mc.id, "DZV", "Mx", "peak") == pytest.approx(np.abs(y).max(), rel=1e-12)
    assert _value(rows, mc.id, "DZV", "Mx", "peak_total") == pytest.approx(np.abs(y + static).max(), rel=1e-12)
    tv = lambda v: np.abs(np.diff(v)).sum()
    assert _value(rows, mc.id, "DZV", "Mx", "total_absorbed") == pytest.approx(tv(y), rel=1e-12)
    assert _value(rows, mc.id, "DZV", "Mx", "peak_reduction") == pytest.approx(
        100 * (np.abs(ref).max() - np.abs(y).max()) / np.abs(ref).max(), rel=1e-10)
    assert _value(rows, mc.id, "DZV", "Mx", "absorbed_reduction") == pytest.approx(100 * (tv(ref) - tv(y)) / tv(ref), rel=1e-10)
    # averages over the two mass cases
    per = [_value(rows, m.id, "Butterworth", "Fz", "absorbed_reduction") for m in res.mass_cases]
    assert _value(rows, "average", "Butterworth", "Fz", "absorbed_reduction") == pytest.approx(np.mean(per))
    # no reductions or delays for the reference itself
    assert not [r for r in rows if r["controller"] == "none" and r["metric"] in ("peak_reduction", "delay")]
    # elevator metrics
    assert _value(rows, mc.id, "none", "elevator_rate", "peak_rate") == pytest.approx(
        np.abs(out.signals[(mc.id, "none")]["elevator_rate"]).max())


def test_delay_positive_for_lowpass(small):
    # A unit-DC low-pass adds phase lag: pitch rate lags the reference by about the
    # filter's DC group delay sqrt(2)/w_c (Butterworth, order 2) = 0.238 s.
    _, _, rows, _ = small
    d = _value(rows, "4", "Butterworth", "q", "delay")
    assert d == pytest.approx(math.sqrt(2) / 5.94, rel=0.25)
    assert _value(rows, "4", "DZV", "q", "delay") > 0


def test_metrics_order_is_stable(small):
    _, _, rows, _ = small
    keys = [(r["mass_case"], r["controller"]) for r in rows]
    firsts = list(dict.fromkeys(keys))
    assert firsts[:6] == [(m, c) for m in ("4", "7") for c in ("none", "DZV", "Butterworth")]
    assert firsts[-1][0] == "average"


def test_run_writes_files_deterministically(small, tmp_path):
    from dzvload.report.results import write_results

    res, out, rows, path = small
    a, b = tmp_path / "a", tmp_path / "b"
    write_results(res, out, rows, a, path, "", plots=False)
    # the second run is a full re-run from the YAML, not a re-write of the same arrays
    res2, _ = runner.load_and_resolve(path)
    out2, rows2 = runner.run(res2)
    write_results(res2, out2, rows2, b, path, "", plots=False)
    names = sorted(p.name for p in a.iterdir())
    assert names == sorted(p.name for p in b.iterdir())
    assert {"metrics.csv", "peak_reduction.csv", "peak_reduction.md", "absorbed_reduction.csv", "absorbed_reduction.md",
            "timeseries.npz", "study.yaml", "study_resolved.json", "manifest.json", "timings.json", "report.md",
            "modes.csv", "units.json"} <= set(names)
    for n in names:
        if n != "timings.json":
            assert (a / n).read_bytes() == (b / n).read_bytes(), n


def test_output_files_content(small, tmp_path):
    from dzvload.digests import sha256_file
    from dzvload.report.results import write_results

    res, out, rows, path = small
    target = tmp_path / "r"
    write_results(res, out, rows, target, path, "", plots=False)
    # study.yaml: verbatim copy
    assert (target / "study.yaml").read_bytes() == path.read_bytes()
    # timeseries: time (float64) plus mass_case/controller/signal keys, the signals rounded to float32
    with np.load(target / "timeseries.npz") as z:
        np.testing.assert_array_equal(z["time"], res.time)
        assert z["time"].dtype == np.float64 and z["7/DZV/Mx"].dtype == np.float32
        np.testing.assert_array_equal(z["7/DZV/Mx"], out.signals[("7", "DZV")]["Mx"].astype(np.float32))
        assert "4/none/elevator_rate" in z.files and "4/Butterworth/feedforward" in z.files
    # units.json: every CSV of the directory described, each column with its unit
    units = json.loads((target / "units.json").read_text())["files"]
    assert set(units) == {p.name for p in target.glob("*.csv")}
    assert units["modes.csv"]["columns"]["omega_rad_s"] == "rad/s"
    assert units["peak_reduction.csv"]["table"] == "A.2" and units["peak_reduction.csv"]["columns"]["Average"] == "%"
    assert "'peak_reduction' of metrics.csv" in units["peak_reduction.csv"]["holds"]
    # metrics.csv: tidy columns, round trip at 10 significant digits
    df = read_metrics_csv(target / "metrics.csv")
    assert list(df.columns) == ["mass_case", "controller", "signal", "metric", "value", "unit"]
    assert len(df) == len(rows)
    assert df["value"].to_numpy() == pytest.approx([r["value"] for r in rows], rel=1e-9, nan_ok=True)
    # Table A.2 layout: rows "<load> - <controller>", mass cases then Average (mean of the row)
    import pandas as pd

    tab = pd.read_csv(target / "peak_reduction.csv", index_col=0)
    assert list(tab.columns) == ["4", "7", "Average"]
    assert list(tab.index[:2]) == ["Fx - DZV", "Fx - Butterworth"] and len(tab) == 12
    np.testing.assert_allclose(tab["Average"], tab[["4", "7"]].mean(axis=1), rtol=1e-9)
    assert "| Fx - DZV" in (target / "peak_reduction.md").read_text()
    # manifest: hashes of the study and of the files, no timings
    man = json.loads((target / "manifest.json").read_text())
    assert man["study"]["sha256"] == sha256_file(path)
    for name, digest in man["files"].items():
        assert sha256_file(target / name) == digest
    assert man["cases"]["cases"] == 6 and man["cases"]["simulate_calls"] == 1
    assert set(man["versions"]) >= {"dzvload", "numpy", "scipy", "control", "pydantic", "pandas", "python"}
    assert any(i["role"].startswith("aircraft.config") for i in man["inputs"])
    assert "total" in json.loads((target / "timings.json").read_text())
    # resolved study re-validates (the plots re-resolve from it)
    again = runner.resolve_results(target)
    assert [c.label for c in again.controllers] == ["none", "DZV", "Butterworth"]


def test_report_md_states_claims_and_winners(small, tmp_path):
    from dzvload.report.results import write_results

    res, out, rows, path = small
    target = tmp_path / "r"
    write_results(res, out, rows, target, path, "", plots=False)
    text = (target / "report.md").read_text()
    assert "## Who wins where" in text and "## The paper's claims on this aircraft" in text
    for claim in ("C1", "C2", "C3", "C4", "C5", "C6"):
        assert f"**{claim}**" in text
    # no Bessel and no notch here: those claims are not evaluated rather than invented
    assert "**C3**: not evaluated" in text and "**C4**: not evaluated" in text
    # the winner per load is the controller with the largest average reduction in metrics
    fx = {c: _value(rows, "average", c, "Fx", "peak_reduction") for c in ("DZV", "Butterworth")}
    best = max(fx, key=fx.get)
    assert f"- Fx: **{best}** {fx[best]:.2f}" in text


def test_plots_hook(small, tmp_path, monkeypatch):
    import sys
    import types

    from dzvload.report.results import write_results

    res, out, rows, path = small
    seen = []
    fake = types.ModuleType("dzvload.report.plots")

    def draw_all(d, **kw):
        seen.append(sorted(p.name for p in Path(d).iterdir()))

    fake.draw_all = draw_all
    monkeypatch.setitem(sys.modules, "dzvload.report.plots", fake)
    write_results(res, out, rows, tmp_path / "r", path, "", plots=True)
    assert seen and "metrics.csv" in seen[0] and "manifest.json" in seen[0] and "timeseries.npz" in seen[0]
    # absent module: tolerated
    monkeypatch.setitem(sys.modules, "dzvload.report.plots", None)
    write_results(res, out, rows, tmp_path / "r2", path, "", plots=True)
    assert (tmp_path / "r2" / "metrics.csv").is_file()


def test_failed_write_leaves_nothing(small, tmp_path, monkeypatch):
    import sys
    import types

    from dzvload.report.results import write_results

    res, out, rows, path = small
    fake = types.ModuleType("dzvload.report.plots")

    def boom(d, **kw):
        raise RuntimeError("plotting failed")

    fake.draw_all = boom
    monkeypatch.setitem(sys.modules, "dzvload.report.plots", fake)
    target = tmp_path / "deep" / "er" / "r"
    with pytest.raises(RuntimeError):
        write_results(res, out, rows, target, path, "", plots=True)
    assert list(tmp_path.iterdir()) == []  # no target, no temporary directory, no parents


def test_existing_result_is_replaced(small, tmp_path):
    """An earlier run result is replaced whole; one holding a file dzvload did not write is
    refused (the file is kept) unless forced."""
    from dzvload.errors import InputError
    from dzvload.report.results import write_results

    res, out, rows, path = small
    target = tmp_path / "r"
    write_results(res, out, rows, target, path, "", plots=False)
    (target / "metrics.csv").write_text("edited")  # a file of the result, changed
    write_results(res, out, rows, target, path, "", plots=False)
    assert (target / "metrics.csv").read_text() != "edited"
    (target / "stale.txt").write_text("old")
    with pytest.raises(InputError, match="files dzvload did not write: 'stale.txt'"):
        write_results(res, out, rows, target, path, "", plots=False)
    assert (target / "stale.txt").read_text() == "old"
    write_results(res, out, rows, target, path, "", plots=False, force=True)
    assert not (target / "stale.txt").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r"]


def test_cas_loop_tracks_pitch_rate_demand(tmp_path):
    # CAS (Fig. 6b position 2): PI on the pitch-rate error, so a step demand is tracked with
    # zero steady error (integral action) - checks the CAS gain sign convention end to end.
    study = dict(STUDY, mass_cases=[{"id": 4}], controllers=[{"type": "none"}], loop="cas",
                 maneuver={"type": "step", "amplitude_deg": 1.0, "t_start_s": 0.5, "ramp_s": 0.5},
                 simulation={"duration_s": 20.0, "dt_s": 0.005})
    res, _ = runner.load_and_resolve(_write(tmp_path, study))
    out, rows = runner.run(res)
    q = out.signals[("4", "none")]["q"]
    # after the transient, q holds the demand within 10 % (the slow drift is the gravity
    # term of the linear model, theta growing while q is held); a wrong sign of the gains
    # would make the loop unstable or drive q away from the demand
    t = res.time
    window = (t >= 4.0) & (t <= 20.0)
    assert np.max(np.abs(q[window] / math.radians(1.0) - 1.0)) < 0.10
    assert _value(rows, "4", "none", "pilot", "peak") == pytest.approx(math.radians(1.0))
    assert [r["unit"] for r in rows if r["signal"] == "pilot"][0] == "rad/s"


def test_saturation_and_rate_limit_metrics(tmp_path):
    # A large fast step: the elevator moves at the rate limit, then sits on the position limit.
    study = dict(STUDY, mass_cases=[{"id": 4}], controllers=[{"type": "none"}],
                 actuator={"elevator": {"rate_limit_deg_s": 10.0, "min_deg": -3.0, "max_deg": 3.0}},
                 maneuver={"type": "step", "amplitude_deg": 8.0, "t_start_s": 0.5, "ramp_s": 0.0},
                 simulation={"duration_s": 4.0, "dt_s": 0.005})
    res, _ = runner.load_and_resolve(_write(tmp_path, study))
    out, rows = runner.run(res)
    s = out.signals[("4", "none")]
    assert _value(rows, "4", "none", "elevator_rate", "peak_rate") == pytest.approx(math.radians(10.0))
    # closed form: 3 deg at 10 deg/s takes 0.3 s of rate-limited motion (starting from trim)
    assert _value(rows, "4", "none", "elevator_rate", "time_rate_limited") >= 0.3 - 0.01
    sat = _value(rows, "4", "none", "elevator", "time_saturated")
    assert sat > 0 and np.max(s["elevator"]) == pytest.approx(math.radians(3.0))
    # second method: the steps that begin and end on the limit (the signal is linear between
    # samples; the steps into and out of the limit add less than rtol of a step)
    at = np.isclose(s["elevator"], math.radians(3.0), rtol=1e-6) | np.isclose(s["elevator"], -math.radians(3.0), rtol=1e-6)
    assert sat == pytest.approx(0.005 * np.count_nonzero(at[:-1] & at[1:]), abs=1e-5)


def test_a_total_peak_without_its_1g_load_says_so(tmp_path):
    # a user's model with 1 g loads for Mx only: peak: total adds 0 to Fz, and a warning says so
    A = np.array([[-1.2, 1.0, 0, 0], [-4.0, -1.5, 0, 0], [0, 0, 0, 1], [30.0, 0, -144.0, -1.2]])
    np.savez(tmp_path / "plant.npz", A=A, B=np.array([[-0.15], [-8.0], [0.0], [20.0]]),
             C=np.array([[1.0, 0, 0, 0], [0, 1.0, 0, 0], [0, 0, 2.0e6, 0], [0, 0, 4.0e5, 0]]), D=np.zeros((4, 1)),
             inputs=["elevator"], outputs=["alpha", "q", "Mx", "Fz"])
    study = {"name": "own", "aircraft": {"file": "plant.npz"},
             "mass_cases": [{"id": 1, "sas": {"k_alpha": 0.5, "k_q": 0.2}, "static_loads": {"Mx": 1.0e6}}],
             "controllers": [{"type": "none"}], "maneuver": {"type": "push_pull", "push_deg": -2, "pull_deg": 2},
             "simulation": {"duration_s": 10.0, "dt_s": 0.002}, "metrics": {"peak": "total"}}
    res, _ = runner.load_and_resolve(_write(tmp_path, study))
    (note,) = [w for w in res.warnings if "static_loads" in w]
    assert note.startswith("mass_cases[0].static_loads: no 1 g value of Fz;") and "Mx" not in note
    _, rows = runner.run(res)
    fz = _value(rows, "1", "none", "Fz", "peak")
    assert _value(rows, "1", "none", "Fz", "peak_total") == fz
    assert _value(rows, "1", "none", "Mx", "peak_total") > 1.0e6
    study["metrics"]["peak"] = "incremental"
    res, _ = runner.load_and_resolve(_write(tmp_path, study))
    assert not [w for w in res.warnings if "static_loads" in w]


def test_a_study_without_an_actuator_says_which_it_uses(tmp_path):
    study = {"name": "act", "aircraft": {"builtin": "nacre_bwb_surrogate"}, "mass_cases": [{"id": 4}],
             "controllers": [{"type": "none"}], "maneuver": {"type": "push_pull", "push_deg": -2, "pull_deg": 2},
             "simulation": {"duration_s": 5.0, "dt_s": 0.005}}
    res, _ = runner.load_and_resolve(_write(tmp_path, study))
    (note,) = [w for w in res.warnings if w.startswith("actuator:")]
    assert "rate_limit_deg_s 30" in note and "min_deg -30" in note
    study["actuator"] = {"elevator": {"rate_limit_deg_s": 30.0}}
    res, _ = runner.load_and_resolve(_write(tmp_path, study))
    assert not [w for w in res.warnings if w.startswith("actuator:")]


def test_timeseries_float64_and_total_peak_table(tmp_path):
    """``timeseries_dtype: float64`` stores the simulation's bits; ``peak: total`` names Table A.2 after its metric."""
    from dzvload.report.results import write_results

    study = copy.deepcopy(STUDY)
    study["simulation"]["timeseries_dtype"] = "float64"
    study.setdefault("metrics", {})["peak"] = "total"
    path = _write(tmp_path, study)
    res, _ = runner.load_and_resolve(path)
    out, rows = runner.run(res)
    target = tmp_path / "r"
    write_results(res, out, rows, target, path, "", plots=False)
    with np.load(target / "timeseries.npz") as z:
        np.testing.assert_array_equal(z["7/DZV/Mx"], out.signals[("7", "DZV")]["Mx"])
    assert not (target / "peak_reduction.csv").exists()
    import pandas as pd

    tab = pd.read_csv(target / "peak_total_reduction.csv", index_col=0)
    want = _value(rows, "4", "DZV", "Fx", "peak_total_reduction")
    assert tab.loc["Fx - DZV", "4"] == pytest.approx(want, rel=1e-9)
    assert json.loads((target / "units.json").read_text())["files"]["peak_total_reduction.csv"]["table"] == "A.2"
