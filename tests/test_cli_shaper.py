"""CLI: design-shaper, analyze-shaper, design-graph, design-filter (exit codes, JSON, output)."""

from __future__ import annotations

import csv
import json

import pytest

from dzvload.cli import main

KEYS = {"type", "omega", "zeta", "alpha", "A", "T", "impulses", "zeros", "cancelled_mode", "duration"}


def run(capsys, *args: str) -> tuple[int, str, str]:
    with pytest.raises(SystemExit) as exc:
        main(list(args))
    out, err = capsys.readouterr()
    return exc.value.code, out, err


def test_design_shaper_datasheet(capsys):
    code, out, err = run(capsys, "design-shaper", "--zeta", "0.1", "--omega", "5.94")
    assert code == 0 and err == ""
    for piece in ("A                     0.425421", "0.812079 s", "S(s) = 0.4254 + 0.9434 (e^(-0.2030 s) - e^(-0.8121 s))/s",
                  "cancelled pole", "omega = 5.94 rad/s, zeta = 0.1", "first zeros", "duration", "band V<=0.05"):
        assert piece in out


def test_design_shaper_json(capsys):
    code, out, _ = run(capsys, "design-shaper", "--zeta", "0.1", "--omega", "5.94", "--json")
    assert code == 0
    d = json.loads(out)
    assert KEYS <= set(d)
    assert d["type"] == "dzv" and d["alpha"] == 0.25 and round(d["A"], 4) == 0.4254
    assert d["T"] == pytest.approx(0.812079, abs=1e-6)
    assert d["impulses"] == {"amplitudes": [pytest.approx(d["A"])], "times": [0.0]}
    assert d["cancelled_mode"]["omega"] == pytest.approx(5.94) and d["cancelled_mode"]["zeta"] == pytest.approx(0.1)
    assert set(d["zeros"][0]) == {"re", "im"}


@pytest.mark.parametrize("kind", ["zv", "zvd", "zvdd", "ei", "ei2", "ei3"])
def test_design_shaper_lumped_json(capsys, kind):
    code, out, _ = run(capsys, "design-shaper", "--zeta", "0.05", "--omega", "5.94", "--type", kind, "--json")
    assert code == 0
    d = json.loads(out)
    assert KEYS <= set(d) and d["type"] == kind and d["T"] is None and d["alpha"] is None
    assert sum(d["impulses"]["amplitudes"]) == pytest.approx(1.0)


def test_design_shaper_cascade(capsys):
    code, out, _ = run(capsys, "design-shaper", "--omega", "5.94", "--zeta", "0.1", "--omega", "12.58", "--zeta",
                       "0.05", "--json")
    assert code == 0
    d = json.loads(out)
    assert d["type"] == "cascade" and d["omega"] == [5.94, 12.58] and d["zeta"] == [0.1, 0.05]
    assert [m["omega"] for m in d["cancelled_modes"]] == pytest.approx([5.94, 12.58])
    code, out, _ = run(capsys, "design-shaper", "--omega", "5.94", "--omega", "12.58", "--zeta", "0.1")
    assert code == 0 and out.count("component") == 2


def test_analyze_shaper_eq18(capsys):
    code, out, _ = run(capsys, "analyze-shaper", "--A", "0.4254", "--T", "0.4020", "--alpha", "0.25", "--json")
    assert code == 0
    d = json.loads(out)
    assert KEYS <= set(d)
    assert d["cancelled_mode"]["omega"] == pytest.approx(12.0, abs=0.01)
    code, out, _ = run(capsys, "analyze-shaper", "--A", "0.4254", "--T", "0.4020", "--alpha", "0.25", "--omega", "5.94")
    assert code == 0
    assert "cancels the mode omega = 11.99" in out and "does NOT cancel" in out and "T = 0.812" in out


def test_analyze_shaper_impulses(capsys):
    code, out, _ = run(capsys, "analyze-shaper", "--amplitudes", "0.5,0.5", "--times", "0,0.5", "--json")
    assert code == 0
    d = json.loads(out)
    assert d["cancelled_mode"]["omega"] == pytest.approx(2 * 3.141592653589793, rel=1e-12)
    code, out, err = run(capsys, "analyze-shaper", "--amplitudes", "0.5", "--amplitudes", "0.4", "--times", "0",
                         "--times", "0.5")
    assert code == 0 and "warning:" in err and "not unity" in err


@pytest.mark.parametrize(
    "args,option",
    [
        (["design-shaper", "--zeta", "-0.1", "--omega", "5.94"], "--zeta"),
        (["design-shaper", "--zeta", "1", "--omega", "5.94"], "--zeta"),
        (["design-shaper", "--zeta", "1.5", "--omega", "5.94", "--type", "zv"], "--zeta"),
        (["design-shaper", "--zeta", "0.1", "--omega", "0"], "--omega"),
        (["design-shaper", "--zeta", "0.1", "--omega", "-3"], "--omega"),
        (["design-shaper", "--zeta", "0.1", "--omega", "5.94", "--alpha", "1.1"], "--alpha"),
        (["design-shaper", "--zeta", "0.1", "--omega", "5.94", "--alpha", "-0.5"], "--alpha"),
        (["design-shaper", "--zeta", "0.1", "--omega", "5.94", "--type", "ei", "--vtol", "0"], "--vtol"),
        (["design-shaper", "--zeta", "0.1", "--omega", "5.94", "--type", "ei", "--vtol", "1"], "--vtol"),
        (["design-shaper", "--zeta", "abc", "--omega", "5.94"], "--zeta"),
        (["design-shaper", "--zeta", "0.1", "--omega", "fast"], "--omega"),
        (["design-shaper", "--zeta", "0.1", "--omega", "nan"], "--omega"),
        (["design-shaper", "--zeta", "0.5", "--omega", "5.94", "--type", "ei3"], "--zeta"),
        (["design-shaper", "--zeta", "0.35", "--omega", "5.94", "--type", "ei2", "--vtol", "0.2"], "--zeta"),
        (["design-shaper", "--zeta", "0.1", "--omega", "5.94", "--type", "zz"], "--type"),
        (["design-shaper", "--zeta", "0.1", "--omega", "5.94", "--type", "zv", "--alpha", "0.3"], "--alpha"),
        (["design-shaper", "--zeta", "0.1", "--zeta", "0.2", "--omega", "5", "--omega", "6", "--omega", "7"], "--zeta"),
        (["analyze-shaper", "--A", "1.4", "--T", "0.4"], "--A"),
        (["analyze-shaper", "--A", "0.4", "--T", "-1"], "--T"),
        (["analyze-shaper", "--A", "0.4"], "--T"),
        (["analyze-shaper", "--amplitudes", "0.5,0.5", "--times", "0.2,0.1"], "--times"),
        (["design-filter", "--type", "butterworth", "--omega", "-1"], "--omega"),
        (["design-filter", "--type", "bessel", "--omega", "5", "--norm", "x"], "--norm"),
        (["design-filter", "--type", "butterworth", "--omega", "5", "--order", "0"], "--order"),
        (["design-filter", "--type", "notch", "--omega", "5"], "--q"),
        (["design-filter", "--type", "chebyshev", "--omega", "5"], "--type"),
        (["design-filter", "--type", "tf", "--num", "1", "--den", "1,-1"], "--den"),
    ],
)
def test_bad_input_exit_code_2_one_line(capsys, args, option):
    code, out, err = run(capsys, *args)
    assert code == 2
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ") and option in lines[0]
    assert "Traceback" not in err


def test_design_graph_writes_csv_and_png(capsys, tmp_path):
    code, out, _ = run(capsys, "design-graph", "--out", str(tmp_path))
    assert code == 0
    rows = list(csv.DictReader((tmp_path / "design_graph.csv").open()))
    assert {r["alpha"] for r in rows} == {"0", "0.25", "0.5", "0.75", "1"}
    paper = [r for r in rows if r["alpha"] == "0.25" and r["zeta"] == "0.1"][0]
    assert round(float(paper["A"]), 4) == 0.4254
    zv0 = [r for r in rows if r["alpha"] == "1" and r["zeta"] == "0"][0]
    assert float(zv0["A"]) == 0.5 and float(zv0["T_omega0"]) == pytest.approx(3.141592654)
    png = (tmp_path / "design_graph.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    code, _, _ = run(capsys, "design-graph", "--out", str(tmp_path))
    assert (tmp_path / "design_graph.png").read_bytes() == png  # deterministic


def test_design_filter(capsys):
    code, out, _ = run(capsys, "design-filter", "--type", "butterworth", "--omega", "5.94", "--json")
    assert code == 0
    d = json.loads(out)
    assert [round(c, 2) for c in d["den"]] == [1.0, 8.4, 35.28] and d["dc_gain_is_unity"] is True
    code, out, err = run(capsys, "design-filter", "--type", "tf", "--num", "5.94,2.97,209.6", "--den", "1,7.94,47.16,35.28")
    assert code == 0 and "WARNING" in out and "warning: " in err
    code, out, _ = run(capsys, "design-filter", "--type", "notch", "--omega", "5.94", "--q", "0.3367")
    assert code == 0 and "DC gain               1" in out
    code, out, _ = run(capsys, "design-filter", "--type", "bessel", "--omega", "5.94", "--norm", "mag")
    assert code == 0 and "57.09" in out


def test_shaper_list(capsys):
    code, out, _ = run(capsys, "shaper", "list", "--json")
    assert code == 0
    rows = {r["type"]: r for r in json.loads(out)["shapers"]}
    assert set(rows) == {"zv", "zvd", "zvdd", "ei", "ei2", "ei3", "dzv"}
    assert rows["dzv"]["params"]["alpha"]["default"] == 0.25


@pytest.mark.parametrize("command, units", [("design-shaper", ["[rad/s]"]), ("analyze-shaper", ["[s]", "[rad/s]"]),
                                            ("design-filter", ["[rad/s]"])])
def test_help_keeps_the_units_and_shows_values_only_where_an_option_takes_one(capsys, command, units):
    code, out, _ = run(capsys, command, "--help")
    assert code == 0
    for unit in units:
        assert unit in out, unit
    assert "<bool>" not in out and "<str>" not in out and "list[str]" not in out
    flag = next(line for line in out.splitlines() if line.strip().startswith("--json"))
    assert flag.split()[1] != "BOOLEAN"  # a flag takes no value
