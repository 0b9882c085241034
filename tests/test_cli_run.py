"""CLI: run, validate, schema, compare, --baseline (exit codes 0 / 1 / 2)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from dzvload.cli import main

REPO = Path(__file__).resolve().parents[1]
STUDY = {
    "aircraft": {"builtin": "nacre_bwb_surrogate"},
    "mass_cases": [{"id": 4}],
    "controllers": [
        {"type": "none"},
        {"type": "shaper", "kind": "dzv", "omega": 5.94, "zeta": 0.1, "params": {"alpha": 0.25}, "label": "DZV"},
    ],
    "maneuver": {"type": "doublet", "amplitude_deg": 0.5, "half_period_s": 1.5, "t_start_s": 0.5},
    "simulation": {"duration_s": 6.0, "dt_s": 0.005, "record": ["Mx", "q", "elevator"]},
}


def _cli(argv, capsys):
    with pytest.raises(SystemExit) as info:
        main(argv)
    cap = capsys.readouterr()
    return info.value.code, cap.out, cap.err


@pytest.fixture()
def study(tmp_path):
    p = tmp_path / "cli.yaml"
    p.write_text(yaml.safe_dump(STUDY, sort_keys=False))
    return p


def test_run_and_baseline_and_compare(study, tmp_path, capsys):
    out = tmp_path / "res"
    code, _, err = _cli(["run", str(study), "--output", str(out), "--no-plots"], capsys)
    assert code == 0, err
    assert "2 cases (1 mass cases x 2 controllers)" in err
    with __import__("numpy").load(out / "timeseries.npz") as z:
        assert sorted(z.files) == sorted(["time"] + [f"4/{c}/{s}" for c in ("none", "DZV") for s in ("Mx", "q", "elevator")])

    # same study against itself: all metrics agree, exit 0
    code, stdout, err = _cli(["run", str(study), "--output", str(tmp_path / "res2"), "--baseline", str(out), "--quiet", "--no-plots"], capsys)
    assert code == 0, stdout + err
    code, stdout, _ = _cli(["compare", str(out), str(tmp_path / "res2")], capsys)
    assert code == 0 and "metrics agree" in stdout

    # a moved metric: exit 1 with a table naming it
    import pandas as pd

    old = tmp_path / "old"
    old.mkdir()
    df = pd.read_csv(out / "metrics.csv", dtype=str, keep_default_na=False)
    i = df.index[(df.controller == "DZV") & (df.signal == "Mx") & (df.metric == "peak")][0]
    df.loc[i, "value"] = repr(float(df.loc[i, "value"]) * 1.01)
    df.to_csv(old / "metrics.csv", index=False)
    code, stdout, _ = _cli(["run", str(study), "--output", str(tmp_path / "res3"), "--baseline", str(old), "--quiet", "--no-plots"], capsys)
    assert code == 1
    assert "1 metrics differ" in stdout
    line = next(ln for ln in stdout.splitlines() if " DZV " in ln and " Mx " in ln)
    assert "peak" in line and "-0.99 %" in line
    assert (tmp_path / "res3" / "metrics.csv").is_file()  # the new results are still written
    code, stdout, _ = _cli(["compare", str(old), str(out)], capsys)
    assert code == 1 and "peak" in stdout
    # loose tolerance: agrees
    code, _, _ = _cli(["compare", str(old), str(out), "--rtol", "0.02"], capsys)
    assert code == 0
    assert "N*m" in next(ln for ln in stdout.splitlines() if " DZV " in ln and " Mx " in ln)   # the unit column
    assert "different aircraft" not in stdout


def test_compare_says_when_the_aircraft_differ(study, tmp_path, capsys):
    a, b = tmp_path / "a", tmp_path / "b"
    assert _cli(["run", str(study), "-o", str(a), "--quiet", "--no-plots"], capsys)[0] == 0
    other = dict(STUDY, aircraft={"builtin": "bwb_fem"}, simulation=dict(STUDY["simulation"], dt_s=0.001))
    p = tmp_path / "other.yaml"
    p.write_text(yaml.safe_dump(other, sort_keys=False))
    assert _cli(["run", str(p), "-o", str(b), "--quiet", "--no-plots"], capsys)[0] == 0
    code, stdout, _ = _cli(["compare", str(a), str(b)], capsys)
    assert code == 1
    assert stdout.startswith("note: the two results come from different aircraft (built-in nacre_bwb_surrogate and "
                             "built-in bwb_fem)")


def test_default_output_dir(study, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, _, err = _cli(["run", str(study), "--quiet", "--no-plots"], capsys)
    assert code == 0, err
    assert (tmp_path / "results" / "cli" / "metrics.csv").is_file()


def test_validate_and_schema(study, capsys):
    code, stdout, _ = _cli(["validate", str(study)], capsys)
    assert code == 0 and "ok - 1 mass cases x 2 controllers = 2 cases, 1201 samples" in stdout
    code, stdout, _ = _cli(["schema"], capsys)
    schema = json.loads(stdout)
    assert code == 0 and schema["title"] == "Study" and "Controller" not in schema.get("required", [])
    assert {"aircraft", "controllers", "maneuver", "simulation"} <= set(schema["required"])


@pytest.mark.parametrize("name, cases", [("nacre_bwb_pushpull", "7 mass cases x 7 controllers = 49 cases"),
                                         ("nacre_bwb_checked", "3 mass cases x 4 controllers = 12 cases")])
def test_shipped_studies_validate(capsys, name, cases):
    link = REPO / "studies" / f"{name}.yaml"
    assert link.is_symlink() and os.readlink(link) == f"../dzvload/data/studies/{name}.yaml"
    code, stdout, err = _cli(["validate", str(link)], capsys)
    assert code == 0, err
    assert cases in stdout


def test_subprocess_schema_is_the_console_entry_point():
    # the console script's module: exit 0, JSON on stdout, nothing on stderr
    r = subprocess.run([sys.executable, "-m", "dzvload.cli", "schema"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stderr == ""
    assert json.loads(r.stdout)["additionalProperties"] is False


def _in_a_terminal(args, cwd) -> tuple[int, str]:
    """Run the console script on a pseudo-terminal; its exit code and everything it wrote."""
    import pty

    master, slave = pty.openpty()
    env = dict(os.environ, TERM="xterm-256color", COLUMNS="100")
    exe = [sys.executable, "-c", "from dzvload.cli import main; import sys; sys.argv[0] = 'dzvload'; main()"]
    proc = subprocess.Popen(exe + [str(a) for a in args], stdin=slave, stdout=slave, stderr=slave, cwd=cwd, env=env)
    os.close(slave)
    chunks = []
    while True:
        try:
            data = os.read(master, 1 << 16)
        except OSError:  # EIO: the child closed the terminal
            break
        if not data:
            break
        chunks.append(data)
    os.close(master)
    return proc.wait(timeout=120), b"".join(chunks).decode("utf-8", "replace")


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="a pseudo-terminal (pty)")
def test_a_run_on_a_terminal_shows_its_stages_and_quiet_shows_nothing(tmp_path):
    d = dict(STUDY, simulation={"duration_s": 20.0, "dt_s": 0.005})
    study = tmp_path / "s.yaml"
    study.write_text(yaml.safe_dump(d, sort_keys=False))
    code, shown = _in_a_terminal(["run", study, "-o", tmp_path / "a"], tmp_path)
    assert code == 0, shown
    # the stage bar and the figures' bar (drawn for over a second), then the summary
    assert "simulate 2 cases" in shown or "metrics" in shown, shown
    assert "draw 6 figures" in shown and "\u2501" in shown, shown
    assert "Peak" in shown or "peak" in shown
    code, shown = _in_a_terminal(["run", study, "-o", tmp_path / "b", "--quiet"], tmp_path)
    assert code == 0 and shown == "", shown
