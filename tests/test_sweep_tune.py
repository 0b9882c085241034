"""`dzvload tune` and the `sweep` / `tune` commands on a tiny surrogate study.

The tuner's fast objective (one batched engine call per generation) is checked against
the runner's full pipeline (resolve, simulate, Eq. 26 metrics) at the tuned design; the
delay bound is checked against the closed-form delay of the tuned D^alpha ZV shaper.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from dzvload.sweep import tune as T
from dzvload.sweepspec import SweepSpec

STUDY = """
name: tiny
aircraft: {builtin: nacre_bwb_surrogate, config: aircraft.yaml}
controllers:
  - {type: none}
  - {type: shaper, label: DZV, kind: dzv, omega: 5.83, zeta: 0.13, params: {alpha: 0.25}}
maneuver: {type: push_pull, push_deg: 2.0, pull_deg: -2.0, t_start_s: 0.5, ramp_s: 0.2, push_s: 1.0, pull_s: 1.0}
simulation: {duration_s: 6.0, dt_s: 0.005}
metrics: {loads: [Mx]}
"""
SWEEP = {
    "seed": 1,
    "method": "random",
    "samples": 2,
    "parameters": [{"path": "plant.modes[0].omega_scale", "distribution": {"name": "uniform", "loc": 0.95, "scale": 0.1}}],
    "tune": {
        "controller": "DZV",
        "variables": [
            {"path": "controllers[1].omega", "low": 4.5, "high": 7.5},
            {"path": "controllers[DZV].zeta", "low": 0.02, "high": 0.3},
        ],
        "objective": {"signal": "Mx", "metric": "peak", "statistic": "max", "relative": True},
        "max_delay": 0.3,
        "maxiter": 2,
        "popsize": 3,
        "polish": False,
    },
}


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    import dzvload
    from dzvload.study import load_study

    d = tmp_path_factory.mktemp("tune")
    src = Path(dzvload.__file__).parent / "data" / "aircraft" / "nacre_bwb_surrogate.yaml"
    cfg = yaml.safe_load(src.read_text(encoding="utf-8"))
    cfg["mass_cases"] = [m for m in cfg["mass_cases"] if m["id"] in (1, 4)]
    (d / "aircraft.yaml").write_text(yaml.safe_dump(cfg, sort_keys=False), encoding="utf-8")
    (d / "study.yaml").write_text(STUDY, encoding="utf-8")
    (d / "sweep.yaml").write_text(yaml.safe_dump(SWEEP), encoding="utf-8")
    study, _ = load_study(d / "study.yaml")
    spec = SweepSpec.model_validate(SWEEP)
    prob = T.setup(study, d, spec)
    return {"dir": d, "study": study, "spec": spec, "prob": prob}


def test_tune_is_reproducible_respects_the_bound_and_matches_the_runner(tiny):
    from dzvload import run as runner
    from dzvload.sweep import paths as P
    from dzvload.sweep.execute import resolve_sweep_point

    prob = tiny["prob"]
    assert prob.paths == ["controllers[DZV].omega", "controllers[DZV].zeta"]
    assert prob.baseline.shape == (2, 2)
    res = T.tune(prob)
    again = T.tune(prob)
    np.testing.assert_array_equal(res.x, again.x)
    assert res.objective == again.objective
    # the study's own design is feasible (its delay is below the bound) and in the initial
    # population: DE cannot end worse
    assert res.delay_study <= 0.3
    assert res.objective <= res.objective_study
    # delay bound, against the closed form (1 - A)(1 + alpha) T / 2 of the tuned shaper
    from dzvload import shapers

    sh = shapers.design("dzv", res.x[0], res.x[1], alpha=0.25)
    f = sh.factors[0]
    closed = (1 - f.A) * (1 + f.alpha) * f.T / 2
    assert res.delay == pytest.approx(closed, rel=1e-9) and closed <= 0.3
    # the objective, recomputed with the runner's pipeline at every sweep point
    tuned = P.apply_study_values(prob.study, dict(zip(prob.paths, res.x)))
    nominal = runner.resolve(tuned, tiny["dir"])
    ratios = []
    for vals in prob.values:
        pt = resolve_sweep_point(nominal, tuned, tiny["dir"], vals, None).res
        rows = runner.compute_metrics(pt, runner.simulate_cases(pt))
        for r in rows:
            if r["controller"] == "DZV" and r["signal"] == "Mx" and r["metric"] == "peak_reduction" and r["mass_case"] != "average":
                ratios.append(1.0 - r["value"] / 100.0)
    assert len(ratios) == 4
    assert res.objective == pytest.approx(max(ratios), rel=1e-9)


def test_tune_rejects_bad_sections(tiny):
    from dzvload.errors import InputError

    bad = SweepSpec.model_validate({**SWEEP, "tune": {**SWEEP["tune"], "controller": "none"}})
    with pytest.raises(InputError, match="feed-forward controller"):
        T.setup(tiny["study"], tiny["dir"], bad)
    bad = SweepSpec.model_validate({**SWEEP, "tune": {**SWEEP["tune"], "objective": {"signal": "Mq"}}})
    with pytest.raises(InputError, match="objective.signal"):
        T.setup(tiny["study"], tiny["dir"], bad)
    bad = SweepSpec.model_validate({**SWEEP, "samples": None, "parameters": [{"path": "controllers[DZV].zeta", "values": [0.1]}]})
    with pytest.raises(InputError, match="not also a tuned variable"):
        T.setup(tiny["study"], tiny["dir"], bad)


def _app():
    import typer

    from dzvload.commands import sweep as cmd

    app = typer.Typer()
    cmd.register(app)
    return app


def test_cli_sweep_and_tune_write_their_outputs(tiny, tmp_path):
    from typer.testing import CliRunner

    d = tiny["dir"]
    small = {k: v for k, v in SWEEP.items() if k != "tune"}
    (tmp_path / "sw.yaml").write_text(yaml.safe_dump({"sweep": small}), encoding="utf-8")
    r = CliRunner().invoke(_app(), ["sweep", str(d / "study.yaml"), "--sweep", str(tmp_path / "sw.yaml"), "-o", str(tmp_path / "out"), "-j", "1"])
    assert r.exit_code == 0, r.output
    assert "digest:" in r.output and (tmp_path / "out" / "robustness" / "robustness_summary.md").is_file()
    pngs = list((tmp_path / "out" / "robustness").glob("*.png"))
    assert pngs and all(p.stat().st_size > 1000 for p in pngs)
    # the second run resumes: nothing to compute
    r2 = CliRunner().invoke(_app(), ["sweep", str(d / "study.yaml"), "--sweep", str(tmp_path / "sw.yaml"), "-o", str(tmp_path / "out"), "-j", "1", "--no-report"])
    assert r2.exit_code == 0 and "0 chunks computed" in r2.output
    r3 = CliRunner().invoke(_app(), ["tune", str(d / "study.yaml"), "--sweep", str(d / "sweep.yaml"), "-o", str(tmp_path / "tune"), "--maxiter", "1"])
    assert r3.exit_code == 0, r3.output
    assert (tmp_path / "tune" / "tune.json").is_file() and "study (paper) design" in (tmp_path / "tune" / "tune.md").read_text()


def test_cli_errors_are_one_line_exit_2(tiny, tmp_path, capsys):
    import dzvload.cli as cli
    from dzvload.commands import sweep as cmd

    if "sweep" not in [c.name for c in cli.app.registered_commands]:
        cmd.register(cli.app)
    d = tiny["dir"]
    with pytest.raises(SystemExit) as e:
        cli.main(["sweep", str(d / "study.yaml"), "--sweep", str(d / "sweep.yaml"), "-o", str(tmp_path / "x"), "--jobs", "0"])
    assert e.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["error: --jobs = 0: at least 1"]
    (tmp_path / "bad.yaml").write_text("sweep: {parameters: [{path: 'controllers[DZV].omegaa', values: [5.0]}]}\n", encoding="utf-8")
    with pytest.raises(SystemExit) as e:
        cli.main(["sweep", str(d / "study.yaml"), "--sweep", str(tmp_path / "bad.yaml"), "-o", str(tmp_path / "x")])
    assert e.value.code == 2
    msg = capsys.readouterr().err.strip().splitlines()
    assert len(msg) == 1 and msg[0].startswith("error: sweep.parameters[0].path"), msg


def test_cli_sweep_names_its_unstable_points(tiny, tmp_path):
    """An alpha sensor of the wrong sign turns the SAS into positive feedback: the sweep does
    not simulate those cases and its last lines name each point, mass case and parameter."""
    from typer.testing import CliRunner

    d = tiny["dir"]
    sw = {"parameters": [{"path": "plant.output_gain[alpha]", "values": [1.0, -1.0]}]}
    (tmp_path / "sw.yaml").write_text(yaml.safe_dump({"sweep": sw}), encoding="utf-8")
    r = CliRunner().invoke(_app(), ["sweep", str(d / "study.yaml"), "--sweep", str(tmp_path / "sw.yaml"),
                                    "-o", str(tmp_path / "out"), "-j", "1", "--no-report"])
    assert r.exit_code == 0, r.output
    lines = r.output.splitlines()
    i = next(k for k, ln in enumerate(lines) if "loops unstable with the perturbation" in ln)
    n = int(lines[i].split()[1])
    listed = lines[i + 1:i + 1 + n]
    assert n >= 1 and all(ln.startswith("  point 1, mass case ") and ln.endswith("(plant.output_gain[alpha] -1)")
                          for ln in listed)
    import pandas as pd

    rows = pd.concat([pd.read_parquet(p) for p in sorted((tmp_path / "out" / "results").glob("*.parquet"))])
    bad = rows[(rows.metric == "unstable")]
    assert sorted(set(bad.mass_case)) == sorted(ln.split()[4].rstrip(":") for ln in listed)
    assert set(bad.point) == {1}
