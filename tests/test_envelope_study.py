"""A study over flight points: each point's results equal a one-point study's, the envelope's
tables and claim C7 from their rules, the loop's poles against python-control, bad input."""

from __future__ import annotations

import dataclasses
import json
import shutil

import numpy as np
import pandas as pd
import pytest
import yaml

from dzvload.aero.pipeline import NEARBY_ORDERS
from dzvload.cli import main

CONTROLLERS = [
    {"type": "none", "label": "none"},
    {"type": "filter", "kind": "butterworth", "omega": 5.94, "params": {"order": 2}, "label": "Butterworth"},
    {"type": "shaper", "kind": "dzv", "omega": 5.94, "zeta": 0.1, "params": {"alpha": 0.25}, "label": "DZV"},
]
MANEUVER = {"type": "push_pull", "push_deg": 0.5, "pull_deg": -0.5, "t_start_s": 0.5, "ramp_s": 0.2, "push_s": 1.0, "pull_s": 1.0}
SIM = {"duration_s": 5.0, "dt_s": 0.005, "engine": "dense"}
ACTUATOR = {"elevator": {"tau_s": 0.0, "rate_limit_deg_s": 30.0, "min_deg": -30.0, "max_deg": 30.0}}
#: Two flight points: "lo" flies each mass case's own surrogate plant, "hi" the other's.
FLIGHT = {"lo": {"mach": 0.70, "altitude_m": 9000.0, "dynamic_pressure_pa": 10000.0, "speed_m_s": 213.0},
          "hi": {"mach": 0.85, "altitude_m": 13000.0, "dynamic_pressure_pa": 8600.0, "speed_m_s": 251.0}}


def _check(err: float, out: str) -> dict:
    """A plant file's build check as dzvload model build writes it (commands.aero.check_meta)."""
    problems = [] if err <= 0.05 else [f"its elevator response differs from the GAFs' by {err:.1%} of the peak"]
    return {"passed": not problems, "problems": problems, "response_error_max": err - 0.001,
            "response_error_worst_output": "Fz", "reduced_response_error_max": err,
            "reduced_response_error_worst_output": out, "flutter_speed_difference": 0.004,
            "response_tolerance": 0.05, "flutter_tolerance": 0.02}


#: The build checks the plant files carry: mass case 7's file at "hi" failed its check.
CHECKS = {("4", "lo"): (0.021, "Mx"), ("4", "hi"): (0.034, "My"), ("7", "lo"): (0.043, "Mx"), ("7", "hi"): (0.061, "Mx")}


def _write(c, path, point, mc):
    from dzvload.models.io import write_npz

    plant = dataclasses.replace(c.plant, meta={"sas_gains": dict(c.sas_gains), "static_loads": dict(c.static_loads),
                                               "fuel_fraction": c.fuel_fraction, "flight_point": point, **FLIGHT[point],
                                               "build_check": _check(*CHECKS[(mc, point)])})
    write_npz(plant, path)


def _study(files: dict[str, str], points=None, **extra) -> dict:
    d = {"aircraft": {}, "mass_cases": [{"id": k, "plant": {"file": f}} for k, f in files.items()],
         "controllers": CONTROLLERS, "actuator": ACTUATOR, "maneuver": MANEUVER, "simulation": SIM, "metrics": {"peak": "total"}, **extra}
    if points is not None:
        d["flight_points"] = points
    return d


def _ok(args):
    with pytest.raises(SystemExit) as info:
        main(args)
    assert info.value.code == 0


def _run(tmp, name, study, *args):
    p = tmp / f"{name}.yaml"
    p.write_text(yaml.safe_dump(study, sort_keys=False))
    out = tmp / f"out_{name}"
    _ok(["run", str(p), "--output", str(out), "--quiet", *args])
    return out


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """The envelope study over lo and hi, and the two one-point studies of the same files."""
    from dzvload.models import build_mass_cases

    tmp = tmp_path_factory.mktemp("envelope")
    (tmp / "plants").mkdir()
    cases = {str(c.id): c for c in build_mass_cases(ids=[4, 7])}
    for mc, other in (("4", "7"), ("7", "4")):
        _write(cases[mc], tmp / "plants" / f"mc{mc}_lo.npz", "lo", mc)
        _write(cases[other], tmp / "plants" / f"mc{mc}_hi.npz", "hi", mc)
    env = _run(tmp, "env", _study({k: f"plants/mc{k}_{{flight_point}}.npz" for k in ("4", "7")}, ["lo", "hi"]), "--no-plots")
    one = {p: _run(tmp, p, _study({k: f"plants/mc{k}_{p}.npz" for k in ("4", "7")}), "--no-plots") for p in ("lo", "hi")}
    return tmp, env, one


def test_each_point_equals_a_one_point_study_of_its_files(runs):
    _, env, one = runs
    m = pd.read_csv(env / "metrics.csv", dtype=str, keep_default_na=False)
    assert list(m.columns[:3]) == ["mass_case", "flight_point", "controller"]
    assert list(dict.fromkeys(m["flight_point"])) == ["lo", "hi"]
    for p in ("lo", "hi"):
        alone = pd.read_csv(one[p] / "metrics.csv", dtype=str, keep_default_na=False)
        here = m[m["flight_point"] == p].drop(columns="flight_point").reset_index(drop=True)
        pd.testing.assert_frame_equal(here, alone)       # the same text: every digit written
        for f in ("peak_total_reduction.csv", "absorbed_reduction.csv", "modes.csv"):
            assert (env / "flight_points" / p / f).read_bytes() == (one[p] / f).read_bytes(), (p, f)
    for f in ("peak_total_reduction.csv", "absorbed_reduction.csv", "modes.csv", "timeseries.npz"):
        assert (env / f).read_bytes() == (one["lo"] / f).read_bytes(), f     # the reference point's own
    man = json.loads((env / "manifest.json").read_text())
    assert man["cases"]["flight_points"] == 2 and man["cases"]["cases"] == 2 * 2 * 3
    assert "flight_points/hi/absorbed_reduction.md" in man["files"] and "envelope_summary.csv" in man["files"]
    units = json.loads((env / "units.json").read_text())["files"]
    assert units["metrics.csv"]["columns"]["flight_point"] == "-" and "envelope_poles.csv" in units


def test_the_envelope_summary_from_the_points_tables(runs):
    """Worst, best and mean of each (load, controller) over the per-point Table A.2/A.3 files."""
    _, env, _ = runs
    summ = pd.read_csv(env / "envelope_summary.csv", dtype={"worst_mass_case": str, "best_mass_case": str})
    tabs = {p: {m: pd.read_csv(env / "flight_points" / p / f"{m}.csv", index_col=0)
                for m in ("peak_total_reduction", "absorbed_reduction")} for p in ("lo", "hi")}
    assert len(summ) == 2 * 6 * 2
    for r in summ.itertuples(index=False):
        vals = {(mc, p): tabs[p][r.metric].loc[f"{r.load} - {r.controller}", mc] for p in tabs for mc in ("4", "7")}
        tol = {"rel": 1e-9, "abs": 1e-9}   # the files' %.10g
        assert r.worst == pytest.approx(min(vals.values()), **tol)
        assert r.best == pytest.approx(max(vals.values()), **tol)
        assert r.mean == pytest.approx(np.mean(list(vals.values())), **tol)
        assert vals[(r.worst_mass_case, r.worst_point)] == pytest.approx(r.worst, **tol)
        assert r.reference_point == pytest.approx(tabs["lo"][r.metric].loc[f"{r.load} - {r.controller}", "Average"], **tol)
    # the points swap the plants: mass case 4 at hi is mass case 7's plant at lo
    lo, hi = tabs["lo"]["absorbed_reduction"], tabs["hi"]["absorbed_reduction"]
    np.testing.assert_allclose(hi["4"], lo["7"], rtol=1e-9)
    report = (env / "report.md").read_text()
    assert "## Over the flight envelope" in report and "- **C7** (DZV keeps" in report


def test_the_report_says_which_plants_failed_their_build_check(runs):
    """The plants' build checks (their files' meta) in the report: one sentence over every
    plant of every point, the worst written-model difference named, and a warning for the
    plant that failed, also in the one-point study that flies it and not in the other."""
    _, env, one = runs
    report = (env / "report.md").read_text()
    assert ("The build's check of each plant against its own GAFs (`dzvload model build`): 3 of 4 passed "
            "(failed: mass case 7 at hi); the largest elevator-response difference 6.1 % of the peak (Mx, mass case 7 "
            "at hi; at most 5 %), the largest flutter-speed difference from the p-k solution 0.4 %.") in report
    warning = ("mass_cases[1] at flight point hi: its model file failed the build's check against its GAFs: its "
               "elevator response differs from the GAFs' by 6.1% of the peak")
    assert warning in report
    assert "its model file failed" in (one["hi"] / "report.md").read_text()
    lo = (one["lo"] / "report.md").read_text()
    assert "its model file failed" not in lo and "2 of 2 passed; the largest elevator-response difference 4.3 %" in lo


def test_the_envelope_score_is_the_tables_average_over_the_loads(runs):
    from dzvload.report.envelope import scores
    from dzvload.report.tables import read_metrics_csv

    _, env, _ = runs
    df = read_metrics_csv(env / "metrics.csv")
    loads = ["Fx", "Fy", "Fz", "Mx", "My", "Mz"]
    got = scores(df, "absorbed_reduction", loads, ["Butterworth", "DZV"], ["lo", "hi"])
    for p in ("lo", "hi"):
        tab = pd.read_csv(env / "flight_points" / p / "absorbed_reduction.csv", index_col=0)
        for c in ("Butterworth", "DZV"):
            assert got[(c, p)] == pytest.approx(np.mean([tab.loc[f"{ld} - {c}", "Average"] for ld in loads]), rel=1e-9)  # %.10g


def test_the_loop_poles_equal_python_control_feedback(runs):
    """envelope_poles.csv: the SAS loop (ideal actuator, c = r + k_alpha alpha + k_q q) closed by control.feedback."""
    import control

    from dzvload.models.io import read_npz

    tmp, env, _ = runs
    poles = pd.read_csv(env / "envelope_poles.csv", dtype={"mass_case": str})
    for mc, p in (("4", "lo"), ("7", "hi")):
        plant = read_npz(tmp / "plants" / f"mc{mc}_{p}.npz")
        rows = [list(plant.outputs).index(s) for s in ("alpha", "q")]
        e = list(plant.inputs).index("elevator")
        g = plant.meta["sas_gains"]
        sys = control.ss(plant.A, plant.B[:, [e]], plant.C[rows], plant.D[rows][:, [e]])
        closed = control.feedback(sys, np.array([[g["k_alpha"], g["k_q"]]]), sign=+1)
        want = np.sort_complex(np.asarray(control.poles(closed)))
        want = want[want.imag >= -1e-9]
        sub = poles[(poles["mass_case"] == mc) & (poles["flight_point"] == p)]
        for loop, ref in (("loop", want), ("open", np.linalg.eigvals(plant.A))):
            got = sub[sub["loop"] == loop]
            z = got["real"].to_numpy() + 1j * got["imag"].to_numpy()
            ref = ref[ref.imag >= -1e-9]
            assert len(z) == len(ref)
            d = np.abs(z[:, None] - ref[None, :]).min(axis=1)
            assert d.max() <= 1e-7 * max(1.0, np.abs(ref).max()), (mc, p, loop, d.max())


def test_the_envelope_figures_draw_and_a_one_point_study_has_none(runs, capsys):
    _, env, one = runs
    _ok(["plot", str(env), "--figure", "envelope_poles", "--figure", "envelope_map"])
    assert (env / "figures" / "envelope_poles.png").stat().st_size > 10_000
    assert (env / "figures" / "envelope_map.png").stat().st_size > 10_000
    with pytest.raises(SystemExit) as info:
        main(["plot", str(one["lo"]), "--figure", "envelope_map"])
    assert info.value.code == 2 and "one flight point" in capsys.readouterr().err


def test_a_baseline_is_compared_point_by_point(runs, capsys):
    tmp, env, _ = runs
    copy = tmp / "baseline"
    shutil.copytree(env, copy, dirs_exist_ok=True)
    df = pd.read_csv(copy / "metrics.csv", dtype=str, keep_default_na=False)
    at = df.index[(df["flight_point"] == "hi") & (df["mass_case"] == "7") & (df["controller"] == "DZV")
                  & (df["signal"] == "Mx") & (df["metric"] == "absorbed_reduction")][0]
    df.loc[at, "value"] = "1.5"
    df.to_csv(copy / "metrics.csv", index=False, lineterminator="\n")
    from dzvload.report.baseline import compare_metrics
    from dzvload.report.tables import read_metrics_csv

    diff = compare_metrics(read_metrics_csv(copy / "metrics.csv"), read_metrics_csv(env / "metrics.csv"))
    assert len(diff) == 1 and diff.iloc[0]["flight_point"] == "hi" and diff.iloc[0]["mass_case"] == "7"


def _frame(values: dict) -> pd.DataFrame:
    """Tidy rows of one load at each (controller, point) for both C7 metrics: *values[(c, p)] = (peak, absorbed)*."""
    rows = []
    for (c, p), (pk, ab) in values.items():
        for metric, v in (("peak_total_reduction", pk), ("absorbed_reduction", ab)):
            rows.append({"mass_case": "1", "flight_point": p, "controller": c, "signal": "Mx", "metric": metric,
                         "value": v, "unit": "%"})
    return pd.DataFrame(rows)


@pytest.mark.parametrize("values, verdict", [
    # keeps >= 50 % everywhere and beats the filter at 2 of 3 points
    ({("S", "a"): (10, 40), ("S", "b"): (6, 30), ("S", "c"): (5, 20),
      ("F", "a"): (12, 30), ("F", "b"): (12, 20), ("F", "c"): (12, 25)}, "holds"),
    # peak falls to 40 % at c: (a) fails, (b) holds
    ({("S", "a"): (10, 40), ("S", "b"): (6, 30), ("S", "c"): (4, 30),
      ("F", "a"): (12, 30), ("F", "b"): (12, 20), ("F", "c"): (12, 25)}, "partly holds"),
    # keeps, but beats the filter at 1 of 3 points only
    ({("S", "a"): (10, 40), ("S", "b"): (6, 30), ("S", "c"): (5, 20),
      ("F", "a"): (12, 30), ("F", "b"): (12, 35), ("F", "c"): (12, 25)}, "partly holds"),
    # neither
    ({("S", "a"): (10, 40), ("S", "b"): (1, 10), ("S", "c"): (5, 20),
      ("F", "a"): (12, 50), ("F", "b"): (12, 35), ("F", "c"): (12, 25)}, "does not hold"),
])
def test_claim_c7_by_its_rule(values, verdict):
    from dzvload.report.envelope import claim_c7

    lines = claim_c7(_frame(values), metrics={"peak_total_reduction": "peak", "absorbed_reduction": "total absorbed"},
                     loads=["Mx"], points=["a", "b", "c"], shapers=["S"], lowpass=["F"])
    assert len(lines) == 1 and f"**{verdict}**" in lines[0], lines[0]


def _bad(tmp, capsys, study, fragment):
    p = tmp / "bad.yaml"
    p.write_text(yaml.safe_dump(study, sort_keys=False))
    before = sorted(x.name for x in tmp.iterdir())
    with pytest.raises(SystemExit) as info:
        main(["run", str(p), "--output", str(tmp / "out_bad"), "--quiet", "--no-plots"])
    err = capsys.readouterr().err.strip()
    assert info.value.code == 2, err
    assert len(err.splitlines()) == 1 and fragment in err, err
    assert sorted(x.name for x in tmp.iterdir()) == before


@pytest.mark.parametrize("change, fragment", [
    ({"flight_points": ["lo", "lo"]}, "flight_points[1]: 'lo' - unique flight point names"),
    ({"flight_points": ["lo", "h/i"]}, "flight_points[1]: 'h/i' - a flight point name"),
    ({"flight_points": "all"}, "flight_points: 'all' - a list of point names"),
    ({"flight_points": ["lo", "zz"]}, "mass_cases[0].plant.file: 'plants/mc4_zz.npz' - an existing"),
    ({"mass_cases": [{"id": 4, "plant": {"file": "plants/mc4_lo.npz"}}]},
     "mass_cases[0].plant.file: 'plants/mc4_lo.npz' - a path with the placeholder {flight_point}"),
    ({"flight_points": None}, "mass_cases[0].plant.file: 'plants/mc4_{flight_point}.npz' - a path without {flight_point}"),
])
def test_bad_flight_points_are_one_line_errors(runs, capsys, change, fragment):
    tmp, _, _ = runs
    st = _study({"4": "plants/mc4_{flight_point}.npz"}, ["lo", "hi"])
    st.update(change)
    if st.get("flight_points") is None:
        st.pop("flight_points")
    _bad(tmp, capsys, st, fragment)


@pytest.mark.parametrize("aircraft, points, fragment", [
    ({"builtin": "nacre_bwb_surrogate"}, ["lo"], "flight_points: ['lo'] - flight points only with the built-in bwb_fem"),
    ({"builtin": "bwb_fem"}, ["design", "nowhere"], "flight_points[1]: 'nowhere' - a flight point of the built-in bwb_fem: design, M070_h09000"),
])
def test_flight_points_of_a_builtin(tmp_path, capsys, aircraft, points, fragment):
    st = {"aircraft": aircraft, "flight_points": points, "controllers": CONTROLLERS, "maneuver": MANEUVER,
          "simulation": {"duration_s": 5.0, "dt_s": 0.001}}
    _bad(tmp_path, capsys, st, fragment)


def test_tuning_over_flight_points_minimises_the_worst_point(runs):
    """The tuner sees every (mass case, point) pair; its objective at the tuned shaper equals the
    worst case over the envelope that a full run of the tuned study gives."""
    from dzvload.study import validate_data
    from dzvload.sweep import paths as P
    from dzvload.sweep import tune as T
    from dzvload.sweepspec import SweepSpec

    tmp, _, _ = runs
    spec = SweepSpec.model_validate({"seed": 3, "tune": {
        "controller": "DZV", "variables": [{"path": "controllers[DZV].omega", "low": 4.0, "high": 8.0}],
        "objective": {"signal": "Mx", "metric": "total_absorbed", "statistic": "max", "relative": True},
        "max_delay": 0.4, "maxiter": 2, "popsize": 3, "polish": False}})
    study = validate_data(_study({k: f"plants/mc{k}_{{flight_point}}.npz" for k in ("4", "7")}, ["lo", "hi"]))
    prob = T.setup(study, tmp, spec)
    assert prob.baseline.shape == (1, 4)                  # 2 mass cases x 2 flight points
    res = T.tune(prob)
    assert sorted(res.mass_cases) == ["4@hi", "4@lo", "7@hi", "7@lo"]
    tuned = P.apply_study_values(prob.study, dict(zip(prob.paths, res.x)))
    out = _run(tmp, "tuned", tuned.model_dump(mode="json", exclude_none=True), "--no-plots")
    m = pd.read_csv(out / "metrics.csv", dtype={"mass_case": str})
    sel = m[(m["controller"] == "DZV") & (m["signal"] == "Mx") & (m["metric"] == "absorbed_reduction")
            & (m["mass_case"] != "average")]
    assert len(sel) == 4
    assert res.objective == pytest.approx(1.0 - sel["value"].min() / 100.0, rel=1e-8)


# --------------------------------------------------------------------------- the built-in bwb_fem's envelope

#: ISA static pressure at 9, 11 and 13 km [Pa] (U.S. Standard Atmosphere 1976 tables).
ISA_PRESSURE = {9000.0: 30742.0, 11000.0: 22632.0, 13000.0: 16510.0}


def _shipped():
    from importlib.resources import files
    from pathlib import Path as _P

    return _P(str(files("dzvload").joinpath("data", "aircraft", "bwb_fem")))


def test_the_shipped_envelope_plants_fly_where_their_points_say():
    """Every mass case at every point of bwb_fem.yaml, its flight in the meta: q = 0.7 p M^2 with
    the standard atmosphere's printed pressure; the design point's plants are the shipped ones."""
    from dzvload.aero.config import default_config_path, load
    from dzvload.models.io import read_npz

    points = load(default_config_path()).flight_points
    assert len(points) == 10
    root = _shipped()
    for fp in points:
        for n in range(1, 8):
            plant = read_npz(root / "envelope" / f"bwb_mc{n}_{fp.name}.npz")
            meta = plant.meta
            assert meta["flight_point"] == fp.name and meta["mach"] == fp.mach
            if fp.altitude_m is not None:
                q = 0.7 * ISA_PRESSURE[fp.altitude_m] * fp.mach**2
                assert meta["dynamic_pressure_pa"] == pytest.approx(q, rel=2e-4)
                assert meta["altitude_m"] == pytest.approx(fp.altitude_m, abs=0.01)
            else:
                assert meta["dynamic_pressure_pa"] == pytest.approx(fp.dynamic_pressure, rel=1e-12)
            assert set(meta["sas_gains"]) >= {"k_alpha", "k_q"}
            # --reduce 60, or the nearest order whose SAS loop has no pole faster than POLE_LIMIT
            assert meta["reduced"] and abs(plant.A.shape[0] - 60) <= NEARBY_ORDERS
            assert meta["build_check"]["passed"], (fp.name, n, meta["build_check"]["problems"])
            if fp.name == "design":   # the study plants' point, reduced to 40 states: both exact at DC (SPA),
                own = read_npz(root / f"bwb_mc{n}.npz")       # to the balanced reductions' rounding
                dc = lambda p: p.D - p.C @ np.linalg.solve(p.A, p.B)  # noqa: E731
                np.testing.assert_allclose(dc(plant), dc(own), rtol=5e-5, atol=1e-9 * np.abs(dc(own)).max())


def test_the_builtin_envelope_study_reads_its_shipped_plants(tmp_path):
    """Mass case 4 of bwb_fem at two points: the design point's metrics are those of a one-point
    study of that point's shipped plant file."""
    sim = {"duration_s": 3.0, "dt_s": 0.001, "engine": "dense"}
    base = {"controllers": CONTROLLERS[::2], "maneuver": MANEUVER, "simulation": sim}
    path = _shipped() / "envelope" / "bwb_mc4_design.npz"
    one = _run(tmp_path, "one", {**base, "aircraft": {"file": str(path)}}, "--no-plots")
    env = _run(tmp_path, "env", {**base, "aircraft": {"builtin": "bwb_fem"}, "mass_cases": [{"id": 4}],
                                 "flight_points": ["design", "M070_h13000"]}, "--no-plots")
    m = pd.read_csv(env / "metrics.csv", dtype=str, keep_default_na=False)
    alone = pd.read_csv(one / "metrics.csv", dtype=str, keep_default_na=False)
    alone["mass_case"] = alone["mass_case"].replace({"1": "4"})    # the file's one plant is id 1
    pd.testing.assert_frame_equal(m[m["flight_point"] == "design"].drop(columns="flight_point").reset_index(drop=True), alone)
    other = m[(m["flight_point"] == "M070_h13000") & (m["metric"] == "absorbed_reduction") & (m["signal"] == "Mx")]
    assert len(other) == 2 and np.isfinite(other["value"].astype(float)).all()
    points = pd.read_csv(env / "flight_points.csv")
    assert list(points["flight_point"]) == ["design", "M070_h13000"]
    assert points["altitude_m"].iloc[1] == pytest.approx(13000.0)
