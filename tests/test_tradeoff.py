"""Trade-off fronts (dzvload tradeoff): fronts, equal-lag choice, lag measures, resume, bad input.

The numbers of a family's design are checked against the same design run as a study
(``dzvload run``: the run path, not the sweep path), the front against brute force, the
phase delay against the closed form of an undamped ZV shaper.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
import yaml

from dzvload.cli import main
from dzvload.sweep import tradeoff as T

STUDY = {
    "name": "small",
    "aircraft": {"builtin": "nacre_bwb_surrogate"},
    "mass_cases": [{"id": 4}],
    "controllers": [
        {"type": "none", "label": "none"},
        {"type": "filter", "kind": "butterworth", "omega": 5.94, "params": {"order": 2}, "label": "Butterworth"},
        {"type": "filter", "kind": "bessel", "omega": 5.94, "params": {"order": 2}, "label": "Bessel"},
        {"type": "shaper", "kind": "dzv", "omega": 5.94, "zeta": 0.1, "params": {"alpha": 0.25}, "label": "DZV"},
    ],
    "maneuver": {"type": "push_pull", "push_deg": 2.0, "pull_deg": -2.0, "t_start_s": 0.5, "ramp_s": 0.2,
                 "push_s": 1.5, "pull_s": 1.5},
    "simulation": {"duration_s": 8.0, "dt_s": 0.005},
    "metrics": {"delay_signals": ["q", "theta"]},
    "tradeoff": {"families": [
        {"name": "BW", "controller": {"type": "filter", "kind": "butterworth", "omega": 5.94, "params": {"order": 2}},
         "parameters": [{"path": "omega", "values": [3.0, 5.94, 9.0]}, {"path": "params.order", "values": [2, 4]}]},
        {"name": "Bes", "controller": {"type": "filter", "kind": "bessel", "omega": 5.94, "params": {"order": 2}},
         "parameters": [{"path": "omega", "grid": {"low": 3.0, "high": 9.0, "num": 3}}]},
        {"name": "DaZV", "controller": {"type": "shaper", "kind": "dzv", "omega": 5.94, "zeta": 0.1, "params": {"alpha": 0.25}},
         "parameters": [{"path": "params.alpha", "values": [0.0, 0.25, 1.0]}, {"path": "omega", "values": [5.94]}]},
    ]},
}


def _cli(argv, capsys):
    with pytest.raises(SystemExit) as info:
        main([str(a) for a in argv])
    cap = capsys.readouterr()
    return info.value.code, cap.out, cap.err


def _write(tmp, data) -> str:
    p = tmp / "study.yaml"
    p.write_text(yaml.safe_dump(data, sort_keys=False))
    return str(p)


@pytest.fixture(scope="module")
def done(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("tradeoff")
    study = _write(tmp, STUDY)
    with pytest.raises(SystemExit) as info:
        main(["tradeoff", study, "-o", str(tmp / "out"), "-j", "1", "--quiet"])
    assert info.value.code == 0
    run = dict(STUDY)
    run.pop("tradeoff")
    (tmp / "run.yaml").write_text(yaml.safe_dump(run, sort_keys=False))
    with pytest.raises(SystemExit) as info:
        main(["run", str(tmp / "run.yaml"), "-o", str(tmp / "run"), "--quiet", "--no-plots"])
    assert info.value.code == 0
    return tmp


def test_non_dominated_against_brute_force():
    rng = np.random.default_rng(3)
    lag, val = rng.uniform(0, 1, 60), rng.uniform(0, 1, 60)
    lag[5], val[5] = lag[4], val[4]  # a tie: neither dominates the other
    got = T.non_dominated(lag, val)
    for i in range(60):
        dominated = any(lag[j] <= lag[i] and val[j] >= val[i] and (lag[j] < lag[i] or val[j] > val[i]) for j in range(60))
        assert got[i] == (not dominated)
    assert got[4] == got[5]
    assert T.non_dominated([0.1, np.nan], [1.0, 2.0]).tolist() == [True, False]


def test_a_family_design_has_the_numbers_of_the_same_design_run_as_a_study(done):
    tab = pd.read_csv(done / "out" / "tradeoff.csv")
    met = pd.read_csv(done / "run" / "metrics.csv", dtype={"mass_case": str})
    bw = tab[(tab["family"] == "BW") & (tab["parameters"] == "omega=5.94, params.order=2")]
    assert len(bw) == 6  # one row per load
    for r in bw.itertuples():
        for col, metric in (("peak_reduction_pct", "peak_reduction"), ("absorbed_reduction_pct", "absorbed_reduction")):
            ref = met[(met["mass_case"] == "4") & (met["controller"] == "Butterworth") & (met["signal"] == r.load)
                      & (met["metric"] == metric)]["value"].iloc[0]
            assert getattr(r, col) == pytest.approx(ref, rel=1e-5, abs=1e-6)
        dq = met[(met["mass_case"] == "4") & (met["controller"] == "Butterworth") & (met["signal"] == "q")
                 & (met["metric"] == "delay")]["value"].iloc[0]
        assert r.delay_q_s == pytest.approx(dq, rel=1e-5)


def test_fronts_and_the_equal_lag_choice_from_the_table(done):
    tab = pd.read_csv(done / "out" / "tradeoff.csv")
    info = yaml.safe_load((done / "out" / "tradeoff.json").read_text())
    lag = f"{info['lag']}_s"
    assert info["lag"] == "phase_delay"  # the default
    wide = tab.pivot_table(index=["family", "point", lag], columns="load", values="peak_reduction_pct").reset_index()
    wide["mean"] = wide[["Fx", "Fy", "Fz", "Mx", "My", "Mz"]].mean(axis=1)
    fronts = pd.read_csv(done / "out" / "fronts.csv")
    for fam, g in wide.groupby("family"):
        f = fronts[(fronts["family"] == fam) & (fronts["reduction"] == "peak") & (fronts["load"] == "mean")]
        expect = {int(p) for p, keep in zip(g["point"], T.non_dominated(g[lag], g["mean"])) if keep}
        assert set(f["point"]) == expect
    eq = pd.read_csv(done / "out" / "equal_lag.csv")
    for k, target in enumerate(info["targets_s"]):
        for fam, g in wide.groupby("family"):
            ok = g[g[lag] <= target * (1 + 1e-5)]  # the CSV holds 6 digits
            chosen = eq[(eq["target"] == k) & (eq["family"] == fam)]
            if not len(ok):
                assert not len(chosen)
                continue
            assert int(chosen["point"].iloc[0]) == int(ok.sort_values(["mean", lag], ascending=[False, True])["point"].iloc[0])
    assert info["reference"] == "DZV" and [t / info["targets_s"][0] for t in info["targets_s"]] == pytest.approx([1, 0.5, 1.5, 2])
    text = (done / "out" / "equal_lag.md").read_text()
    assert "**C2**" in text and "**C5**" in text and (done / "out" / "figures" / "front_Mx.png").stat().st_size > 10000
    assert "data:image/png;base64," in (done / "out" / "report.html").read_text()


def test_resume_computes_nothing_and_writes_the_same_bytes(done, capsys):
    before = {p.name: p.read_bytes() for p in (done / "out").iterdir() if p.is_file()}
    code, out, err = _cli(["tradeoff", done / "study.yaml", "-o", done / "out", "-j", "1"], capsys)
    assert code == 0 and "0 chunks computed, 4 already complete" in out
    assert {p.name: p.read_bytes() for p in (done / "out").iterdir() if p.is_file()} == before


def test_phase_delay_of_an_undamped_zv_is_half_its_length():
    # ZV at zeta 0: FF = (1 + exp(-s T)) / 2 = exp(-s T/2) cos(w T/2): a delay of T/2 = pi/(2 w0)
    # at every frequency below w0
    from dzvload.shapers import design

    zv = design("zv", 5.0, 0.0)
    loop = type("Loop", (), {"elastic_modes": lambda self: [9.0], "modes": lambda self: [(0.1, 0.05), (3.0, 0.7), (9.0, 0.02)]})()
    assert T._short_period(loop) == 3.0
    assert T._phase_delays([zv, None], [loop]) == pytest.approx([math.pi / 10.0, 0.0], rel=1e-9)


@pytest.mark.parametrize("change, where, fragment", [
    (lambda d: d["tradeoff"]["families"][0]["parameters"].__setitem__(0, {"path": "omega", "grid": {"low": 9, "high": 3, "num": 4}}),
     "tradeoff.families[0].parameters[0].grid", "inverted"),
    (lambda d: d["tradeoff"]["families"][1]["controller"].__setitem__("kind", "chebyshev"),
     "tradeoff.families[1].controller.kind", "chebyshev"),
    (lambda d: d["tradeoff"].__setitem__("lag", "delay_nz"), "tradeoff.lag", "delay_q"),
    (lambda d: d["tradeoff"].__setitem__("reference", "DVZ"), "tradeoff.reference", "DZV"),
    (lambda d: d["tradeoff"]["families"][0]["parameters"].__setitem__(0, {"path": "omgea", "values": [3.0]}),
     "tradeoff.families[0].parameters[0].path", "omgea"),
    (lambda d: d["tradeoff"]["families"][0]["parameters"].__setitem__(0, {"path": "omega", "values": []}),
     "tradeoff.families[0].parameters[0].values", "at least 1"),
])
def test_bad_input_is_one_line_at_its_yaml_path(tmp_path, capsys, change, where, fragment):
    import copy

    d = copy.deepcopy(STUDY)
    change(d)
    code, _, err = _cli(["tradeoff", _write(tmp_path, d), "-o", tmp_path / "out", "-j", "1"], capsys)
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert code == 2 and len(lines) == 1 and lines[0].startswith(f"error: {where}") and fragment in lines[0], err
    assert not (tmp_path / "out").exists()


def test_a_directory_that_is_not_a_tradeoff_is_refused(tmp_path, capsys):
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "mine.txt").write_text("keep")
    code, _, err = _cli(["tradeoff", _write(tmp_path, STUDY), "-o", tmp_path / "out", "-j", "1"], capsys)
    assert code == 2 and "error: --output" in err and "--overwrite" in err
    assert (tmp_path / "out" / "mine.txt").read_text() == "keep"


def test_handling_metrics_of_a_design_are_those_of_the_run(done):
    # the pitch-rate metrics recorded per design equal metrics.csv of the same design run as a study
    tab = pd.read_csv(done / "out" / "tradeoff.csv")
    met = pd.read_csv(done / "run" / "metrics.csv", dtype={"mass_case": str})
    row = tab[(tab["family"] == "BW") & (tab["parameters"] == "omega=5.94, params.order=2")].iloc[0]
    for col, sig, metric in (("pitch_rate_time_delay_s", "q", "pitch_rate_time_delay"),
                             ("pitch_rate_rise_time_s", "q", "pitch_rate_rise_time"),
                             ("attitude_dropback_rad", "theta", "attitude_dropback")):
        ref = met[(met["mass_case"] == "4") & (met["controller"] == "Butterworth") & (met["signal"] == sig)
                  & (met["metric"] == metric)]["value"].iloc[0]
        assert row[col] == pytest.approx(ref, rel=1e-5, abs=1e-9)


@pytest.mark.dask
def test_a_dask_cluster_gives_the_same_tradeoff(done, tmp_path, capsys):
    code, _, err = _cli(["tradeoff", done / "study.yaml", "-o", tmp_path / "dask", "--workers", "2", "--quiet"], capsys)
    assert code == 0, err
    for name in ("tradeoff.csv", "fronts.csv", "equal_lag.md"):
        assert (tmp_path / "dask" / name).read_bytes() == (done / "out" / name).read_bytes()
