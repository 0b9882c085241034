"""Malformed studies: exit code 2, one line naming the YAML path, nothing left behind."""

from __future__ import annotations

import copy
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from dzvload.cli import main

BASE = {
    "aircraft": {"builtin": "nacre_bwb_surrogate"},
    "mass_cases": [{"id": 4}],
    "controllers": [
        {"type": "none"},
        {"type": "shaper", "kind": "dzv", "omega": 5.94, "zeta": 0.1, "params": {"alpha": 0.25}, "label": "DZV"},
        {"type": "filter", "kind": "butterworth", "omega": 5.94, "params": {"order": 2}, "label": "Butterworth"},
        {"type": "tf", "num": [35.28], "den": [1.0, 10.8, 35.28], "label": "Bessel"},
    ],
    "maneuver": {"type": "push_pull", "push_deg": 1.0, "pull_deg": -1.0},
    "simulation": {"duration_s": 10.0, "dt_s": 0.005},
}


def _set(d, path, value):
    keys = path.split(".")
    node = d
    for k in keys[:-1]:
        node = node[int(k)] if isinstance(node, list) else node[k]
    last = keys[-1]
    if isinstance(node, list):
        node[int(last)] = value
    elif value is _DEL:
        del node[last]
    else:
        node[last] = value


_DEL = object()

# (id, changes {dotted path: value} or raw YAML text, expected fragment of the error line)
CASES = [
    ("yaml-syntax", "aircraft: [builtin\ncontrollers: 1\n", "line 2"),
    ("yaml-duplicate-key", "aircraft: {builtin: nacre_bwb_surrogate}\naircraft: {builtin: x}\n", "duplicate key"),
    ("yaml-not-mapping", "- 1\n- 2\n", "study: [1, 2] - a YAML mapping"),
    ("yaml-empty", "", "study: None - a YAML mapping"),
    ("unknown-top-key", {"simulaton": {}}, "simulaton: unknown key - allowed keys: name, description, aircraft"),
    ("unknown-nested-key", {"controllers.1.omegaa": 5.0}, "controllers[1].omegaa: unknown key - allowed keys: label, type, kind, omega"),
    ("wrong-type", {"maneuver.push_deg": "five"}, "maneuver.push_deg: 'five' - input should be a valid number"),
    ("bool-for-number", {"controllers.1.omega": True}, "controllers[1].omega: True - input should be a valid number"),
    ("out-of-range-zeta", {"controllers.1.zeta": 1.5}, "controllers[1].zeta: 1.5 - input should be less than 1"),
    ("negative-dt", {"simulation.dt_s": -0.01}, "simulation.dt_s: -0.01 - input should be greater than 0"),
    ("nan-dt", {"simulation.dt_s": float("nan")}, "simulation.dt_s: nan - input should be a finite number"),
    ("unknown-engine", {"simulation.engine": "fast"}, "simulation.engine: 'fast' - input should be 'auto', 'dense' or 'modal'"),
    ("inf-omega", {"controllers.1.omega": float("inf")}, "controllers[1].omega: inf - input should be a finite number"),
    ("missing-section", {"simulation": _DEL}, "simulation: missing - required"),
    ("duplicate-label", {"controllers.2.label": "DZV"}, "controllers[2].label: 'DZV' - unique labels"),
    ("no-reference", {"controllers.0": {"type": "shaper", "kind": "zv", "omega": 6.0, "zeta": 0.1, "label": "ZV"}},
     "controllers: 0 controllers of type none - exactly one"),
    ("unknown-controller-type", {"controllers.1.type": "smoother"}, "controllers[1].type: 'smoother' - one of none, shaper"),
    ("unknown-shaper-kind", {"controllers.1.kind": "dzw"}, "controllers[1].kind: 'dzw' - one of zv, zvd"),
    ("unknown-shaper-param", {"controllers.1.params": {"beta": 0.3}}, "controllers[1].params.beta: 0.3 - not a parameter of dzv"),
    ("shaper-param-range", {"controllers.1.params": {"alpha": 1.5}}, "controllers[1].params.alpha: 1.5 - 0 <= alpha <= 1"),
    ("filter-order", {"controllers.2.params": {"order": 0}}, "controllers[2].params.order: 0.0 - an integer 1 <= order <= 12"),
    ("unknown-filter-kind", {"controllers.2.kind": "chebyshev"}, "controllers[2].kind: 'chebyshev' - one of butterworth"),
    ("unstable-tf", {"controllers.3.den": [1.0, -1.0, 35.28]}, "controllers[3].den: [1.0, -1.0, 35.28] - stable poles only"),
    ("improper-tf", {"controllers.3.num": [1.0, 0.0, 0.0, 35.28]}, "controllers[3].num: [1.0, 0.0, 0.0, 35.28] - degree <= that of den"),
    ("mixed-cascade", {"controllers.3": {"type": "cascade", "label": "mix", "stages": [
        {"type": "shaper", "kind": "zv", "omega": 6.0, "zeta": 0.1},
        {"type": "filter", "kind": "butterworth", "omega": 6.0, "params": {"order": 2}}]}},
     "controllers[3].stages: shapers and filters mixed - stages that are all shapers or all filters"),
    ("impulses-length", {"controllers.3": {"type": "shaper_impulses", "label": "x", "amplitudes": [0.5, 0.5], "times": [0.0]}},
     "controllers[3]: "),
    ("unknown-mass-case", {"mass_cases.0.id": 9}, "mass_cases[0].id: 9 - a mass case of the surrogate: 1, 2, 3, 4, 5, 6, 7"),
    ("duplicate-mass-case", {"mass_cases": [{"id": 4}, {"id": 4}]}, "mass_cases[1].id: 4 - unique mass case ids"),
    ("missing-config", {"aircraft.config": "nope.yaml"}, "aircraft.config: 'nope.yaml' - an existing surrogate configuration file"),
    ("missing-csv", {"maneuver": {"type": "csv", "file": "nope.csv"}}, "maneuver.file: "),
    ("csv-nan", {"maneuver": {"type": "csv", "file": "nan.csv"}}, "maneuver.file: "),
    ("unknown-record-signal", {"simulation.record": ["Mx", "Mq"]}, "simulation.record[1]: 'Mq' - a signal of the model"),
    ("unknown-load", {"metrics": {"loads": ["Fx", "Fw"]}}, "metrics.loads[1]: 'Fw' - a plant output"),
    ("unknown-role-label", {"report": {"roles": {"bessel": ["Besel"]}}}, "report.roles.bessel[0]: 'Besel' - a controller label"),
    ("dt-not-dividing", {"simulation.dt_s": 0.003}, "must be a whole number of steps"),
    ("dt-too-coarse-mode", {"simulation.dt_s": 0.1}, "simulation.dt_s: 0.1 - a time step <="),
    ("unstable-loop", {"mass_cases.0.sas": {"k_alpha": -30.0, "k_q": 0.0}}, "mass_cases[0]: closed loop (sas) unstable"),
    ("actuator-limit-sign", {"actuator": {"elevator": {"min_deg": 5.0}}}, "actuator.elevator.min_deg: 5.0 - an incremental limit below 0 deg"),
    ("rate-limit-zero", {"actuator": {"elevator": {"rate_limit_deg_s": 0}}}, "actuator.elevator.rate_limit_deg_s: 0 - input should be greater than 0"),
    ("gains-of-wrong-loop", {"loop": "cas", "mass_cases.0.sas": {"k_alpha": 1.0}}, "mass_cases[0].sas: "),
    ("start-after-end", {"maneuver.t_start_s": 12.0}, "maneuver.t_start_s: 12.0 - a start before the end of the simulation"),
    ("files-aircraft-missing-file", {"aircraft": {"signals": {"elevator": "de", "outputs": {"q": "q"}}},
                                     "mass_cases": [{"id": 1, "plant": {"file": "mc1.npz"}}]},
     "mass_cases[0].plant.file: 'mc1.npz' - an existing .npz or .mat model file"),
    ("files-aircraft-unknown-output", {"aircraft": {"signals": {"elevator": "de", "outputs": {"pitch": "q"}}},
                                       "mass_cases": [{"id": 1, "plant": {"file": "mc1.npz"}}]},
     "aircraft.signals.outputs: {'pitch': 'q'} - unknown output name 'pitch'"),
]


def _write(tmp_path: Path, spec) -> Path:
    p = tmp_path / "study.yaml"
    if isinstance(spec, str):
        p.write_text(spec)
        return p
    d = copy.deepcopy(BASE)
    for k, v in spec.items():
        _set(d, k, v)
    (tmp_path / "nan.csv").write_text("time_s,elevator_deg\n0,0\n1,nan\n")
    p.write_text(yaml.safe_dump(d, sort_keys=False))
    return p


def _run(argv, capsys):
    with pytest.raises(SystemExit) as info:
        main(argv)
    cap = capsys.readouterr()
    return info.value.code, cap.out, cap.err


@pytest.mark.parametrize("name, spec, fragment", CASES, ids=[c[0] for c in CASES])
def test_bad_study_exit_2_one_line_nothing_written(tmp_path, capsys, name, spec, fragment):
    study = _write(tmp_path, spec)
    before = sorted(p.name for p in tmp_path.iterdir())
    out = tmp_path / "results" / "out"
    code, stdout, stderr = _run(["run", str(study), "--output", str(out), "--quiet", "--no-plots"], capsys)
    assert code == 2, stderr
    lines = [ln for ln in stderr.splitlines() if ln.strip()]
    assert len(lines) == 1, stderr
    assert lines[0].startswith("error: ")
    assert fragment in lines[0]
    assert "Traceback" not in stderr
    # nothing left behind: no results directory, no temporary directory
    assert sorted(p.name for p in tmp_path.iterdir()) == before


def test_a_delay_shorter_than_the_step_is_a_note_and_runs_exactly(tmp_path, capsys):
    """A 6 ms impulse spacing on a 5 ms grid: no error (the engine takes the shaped signal
    exactly between samples), a one-line note; the loads equal those of a 1 ms grid."""
    from dzvload import run as runner

    spec = {"controllers.3": {"type": "shaper_impulses", "label": "x", "amplitudes": [0.5, 0.5], "times": [0.0, 0.006]}}
    study = _write(tmp_path, spec)
    code, _, stderr = _run(["validate", str(study)], capsys)
    assert code == 0, stderr
    notes = [ln for ln in stderr.splitlines() if "shortest delay" in ln]
    assert len(notes) == 1 and notes[0].startswith("warning: simulation.dt_s = 0.005 s"), stderr
    out = {}
    for dt in (0.005, 0.001):
        d = yaml.safe_load(study.read_text())
        d["simulation"]["dt_s"] = dt
        study.write_text(yaml.safe_dump(d, sort_keys=False))
        res, _ = runner.load_and_resolve(study)
        out[dt] = runner.simulate_cases(res)
    key = next(k for k in out[0.005].signals if k[1] == "x")
    coarse, fine = out[0.005].signals[key]["Fz"], out[0.001].signals[key]["Fz"][::5]
    assert np.max(np.abs(coarse - fine)) <= 1e-8 * np.max(np.abs(fine))


def test_validate_reports_the_same_error(tmp_path, capsys):
    study = _write(tmp_path, {"controllers.1.zeta": 1.5})
    code, _, err = _run(["validate", str(study)], capsys)
    assert code == 2 and "controllers[1].zeta: 1.5" in err


def test_output_is_a_file(tmp_path, capsys):
    study = _write(tmp_path, {})
    target = tmp_path / "taken"
    target.write_text("x")
    code, _, err = _run(["run", str(study), "--output", str(target), "--quiet", "--no-plots"], capsys)
    assert code == 2 and "--output: " in err and "is a file" in err
    assert target.read_text() == "x"


def test_output_is_a_foreign_directory(tmp_path, capsys):
    study = _write(tmp_path, {})
    target = tmp_path / "mine"
    target.mkdir()
    (target / "thesis.tex").write_text("keep me")
    code, _, err = _run(["run", str(study), "--output", str(target), "--quiet", "--no-plots"], capsys)
    assert code == 2 and "is a non-empty directory that is no dzvload result ('thesis.tex') - " in err
    assert "(--force replaces it)" in err
    assert (target / "thesis.tex").read_text() == "keep me"


def test_baseline_without_metrics(tmp_path, capsys):
    study = _write(tmp_path, {})
    empty = tmp_path / "empty"
    empty.mkdir()
    code, _, err = _run(["run", str(study), "--output", str(tmp_path / "o"), "--baseline", str(empty), "--quiet", "--no-plots"], capsys)
    assert code == 2 and "--baseline: " in err and "metrics.csv" in err
    assert not (tmp_path / "o").exists()


def test_missing_study_file(tmp_path, capsys):
    code, _, err = _run(["run", str(tmp_path / "none.yaml"), "--quiet"], capsys)
    assert code == 2 and "STUDY: " in err


def test_subprocess_bad_yaml_exit_2_one_line(tmp_path):
    study = tmp_path / "s.yaml"
    study.write_text("aircraft: {builtin: nacre_bwb_surrogate}\ncontrollers: [\n")
    r = subprocess.run([sys.executable, "-m", "dzvload.cli", "run", str(study), "--output", str(tmp_path / "o")],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: s.yaml line") and "YAML syntax error" in lines[0]
    assert not (tmp_path / "o").exists()


def test_subprocess_unknown_key(tmp_path):
    d = copy.deepcopy(BASE)
    d["simulation"]["dt"] = 0.01
    study = tmp_path / "s.yaml"
    study.write_text(yaml.safe_dump(d))
    r = subprocess.run([sys.executable, "-m", "dzvload.cli", "validate", str(study)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    assert r.stderr.strip() == (
        "error: simulation.dt: unknown key - allowed keys: duration_s, dt_s, samples_per_period, samples_per_delay, record, timeseries_dtype, engine"
    )
