"""Figures drawn from a results directory: files, values, colours, determinism, errors.

The main fixture is a real run (`dzvload run` in-process: runner, results writer, and the
writer's call of :func:`draw_all`) of a small study on the built-in surrogate; a few unit
tests use the synthetic results of ``test_plots_fixture`` where no model is needed.
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from test_plots_fixture import CONTROLLERS, write_synthetic_results

from dzvload import metrics as M
from dzvload.errors import InputError
from dzvload.report import figures, plots, reading
from dzvload.report import styles as report_styles
from dzvload.report.tables import read_metrics_csv

MINI_STUDY = """\
name: mini
description: Two mass cases, three feed-forward elements (figure tests).
aircraft: {builtin: nacre_bwb_surrogate}
mass_cases: [{id: 1}, {id: 4}]
controllers:
  - {type: none, label: none}
  - {type: filter, kind: butterworth, omega: 5.94, label: Butterworth}
  - {type: filter, kind: notch, omega: 5.94, params: {q: 0.3367003367003367}, label: Notch}
  - {type: shaper, kind: dzv, omega: 5.94, zeta: 0.1, params: {alpha: 0.25}, label: DZV}
maneuver: {type: push_pull, push_deg: 2.0, pull_deg: -2.0, t_start_s: 0.5, ramp_s: 0.2, push_s: 1.5, pull_s: 1.5}
simulation: {duration_s: 8.0, dt_s: 0.005}
"""


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    from dzvload.commands.study import run_study

    base = tmp_path_factory.mktemp("mini")
    study = base / "mini.yaml"
    study.write_text(MINI_STUDY, encoding="utf-8")
    out = base / "results"
    assert run_study(str(study), str(out), quiet=True, plots=True) == 0
    return out


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    return write_synthetic_results(tmp_path_factory.mktemp("synthetic") / "run")


def test_the_run_draws_the_study_figures_and_names_the_others(run):
    from typing import get_args

    from dzvload.study import DEFAULT_FIGURES, FigureName

    names = sorted(p.name for p in (run / "figures").iterdir())
    assert names == sorted([
        "freqresp.png", "controllers.png", "loads_mc1.png", "loads_mc4.png", "rigid_body_mc4.png",
        "sensitivity.png", "reductions.png",
    ])
    page = (run / "report.html").read_text(encoding="utf-8")
    assert "not drawn:" not in page and page.count("<figure") == len(names)
    left_out = [n for n in plots.FIGURES if n not in DEFAULT_FIGURES]
    assert left_out == ["design_graph", "plant_freqresp", "total_absorbed"]
    for name in left_out:
        assert f"<li><code>{name}</code>" in page
    assert list(DEFAULT_FIGURES) == [n for n in plots.FIGURES if n in DEFAULT_FIGURES]  # drawing order
    assert list(get_args(FigureName)) == list(plots.FIGURES)


def test_plot_draws_every_figure_in_parallel_as_in_series(run, tmp_path):
    # `dzvload plot DIR` draws all figures; forked workers give the bytes of a serial draw
    import shutil

    load = plots.most_oscillatory_load(reading.load_results(run), "4", "none")
    every = sorted([
        "design_graph.png", "plant_freqresp.png", "freqresp.png", "controllers.png", "loads_mc1.png",
        "loads_mc4.png", f"total_absorbed_{load}_mc4.png", "rigid_body_mc4.png", "sensitivity.png",
        "reductions.png",
    ])
    got = {}
    for workers in (1, 2):
        d = tmp_path / f"w{workers}"
        shutil.copytree(run, d)
        plots.draw_all(d, workers=workers)
        assert sorted(p.name for p in (d / "figures").iterdir()) == every
        page = (d / "report.html").read_text(encoding="utf-8")
        assert "Not drawn by this run" not in page and page.count("<figure") == len(every)
        got[workers] = {p.name: p.read_bytes() for p in (d / "figures").iterdir()}
        got[workers]["report.html"] = page.replace(str(d), "DIR").encode()
    assert got[1] == got[2]


def test_report_figures_all_and_bad_names(tmp_path):
    from dzvload.commands.study import run_study
    from dzvload.errors import DzvloadError

    study = tmp_path / "s.yaml"
    short = MINI_STUDY.replace("duration_s: 8.0", "duration_s: 3.0").replace("mass_cases: [{id: 1}, {id: 4}]",
                                                                            "mass_cases: [{id: 4}]")
    study.write_text(short + "report: {figures: [reductions, rigid_body]}\n", encoding="utf-8")
    assert run_study(str(study), str(tmp_path / "r"), quiet=True) == 0
    assert sorted(p.name for p in (tmp_path / "r" / "figures").iterdir()) == ["reductions.png", "rigid_body_mc4.png"]
    study.write_text(short + "report: {figures: [reductions, loadz]}\n", encoding="utf-8")
    with pytest.raises(DzvloadError) as exc:
        run_study(str(study), str(tmp_path / "r2"), quiet=True)
    assert "report.figures[1]" in str(exc.value) and "loadz" in str(exc.value) and "rigid_body" in str(exc.value)
    assert not (tmp_path / "r2").exists()
    study.write_text(short + "report: {figures: all}\n", encoding="utf-8")
    assert run_study(str(study), str(tmp_path / "r3"), quiet=True) == 0
    # every figure but the envelope's, which a study at one flight point has none of
    assert len(list((tmp_path / "r3" / "figures").iterdir())) == len(plots.FIGURES) - len(plots.ENVELOPE_FIGURES)
    assert "Not drawn by this run" not in (tmp_path / "r3" / "report.html").read_text(encoding="utf-8")


def test_freqresp_lines_are_plant_times_element_second_method(run):
    # |G(jw) FF(jw)| in dB with G = C (jwI - A)^-1 B + D solved here with numpy (not
    # python-control, which Plant.freqresp uses) and FF from the element.
    from dzvload.run import resolve_results

    res = resolve_results(run)
    w = np.array([1.0, 5.94, 12.5, 40.0])
    mc = res.mass_cases[1]
    p = mc.plant
    i, j = list(p.inputs).index("elevator"), list(p.outputs).index("eta_z_law")
    g = np.array([(p.C[j] @ np.linalg.solve(1j * wk * np.eye(p.A.shape[0]) - p.A, p.B[:, i])) + p.D[j, i] for wk in w])
    ctrl = next(c for c in res.controllers if c.label == "DZV")
    ff = {"none": np.ones(w.shape, complex), "DZV": ctrl.element.freqresp(w)}
    styles = report_styles.controller_styles(["none", "DZV"])
    fig = figures.plot_freqresp_with_controllers(w, {mc.id: p.freqresp("elevator", "eta_z_law", w)}, ff, {}, styles)
    lines = {ln.get_color(): ln.get_ydata() for ln in fig.axes[0].get_lines() if len(ln.get_ydata()) == len(w)}
    np.testing.assert_allclose(lines[styles["none"].color], 20 * np.log10(np.abs(g)), atol=1e-9)
    np.testing.assert_allclose(lines[styles["DZV"].color], 20 * np.log10(np.abs(g * ff["DZV"])), atol=1e-9)


def test_sensitivity_curve_vanishes_at_the_design_frequency(run):
    # A shaper designed for (5.94 rad/s, zeta 0.1) cancels that mode: V(w/w0 = 1) = 0 exactly,
    # and V = 1 (100 %) far below... at w -> 0 the residual of an unshaped mode is exp(0)|S(0)| = 1.
    from dzvload.run import resolve_results

    res = resolve_results(run)
    dzv = next(c for c in res.controllers if c.label == "DZV")
    ratio = np.array([1e-9, 0.5, 1.0])
    v = np.asarray(dzv.element.sensitivity(ratio, omega0=5.94))
    assert v[2] == pytest.approx(0.0, abs=1e-9) and v[0] == pytest.approx(1.0, abs=1e-6)
    styles = report_styles.controller_styles(["none", "DZV"])
    fig = figures.plot_sensitivity(ratio, {"DZV": 100 * v}, styles, {"1": [0.98, 2.1]}, 5.94)
    line = [ln for ln in fig.axes[1].get_lines() if ln.get_color() == styles["DZV"].color][0]
    assert line.get_ydata()[2] == pytest.approx(0.0, abs=1e-7)


def test_loads_are_normalised_to_the_reference_peak(synthetic):
    res = reading.load_results(synthetic)
    ctx = plots._Context(res, ["4"])
    loads = plots._need(ctx, "4", report_styles.LOADS)
    fig = figures.plot_loads(res.time, loads, ctx.styles, "4")
    blue = ctx.styles["none"].color
    ref_lines = [ln for ln in fig.axes for ln in ln.get_lines() if ln.get_color() == blue]
    assert len(ref_lines) == 6
    for ln in ref_lines:
        assert np.max(np.abs(ln.get_ydata())) == pytest.approx(1.0, abs=1e-12)
    red = ctx.styles["DZV"].color
    fx = [ln for ln in fig.axes[0].get_lines() if ln.get_color() == red][0]
    np.testing.assert_allclose(fx.get_ydata(), loads["DZV"]["Fx"] / np.max(np.abs(loads["none"]["Fx"])), rtol=1e-12)


def test_total_absorbed_legend_matches_metrics_csv(run):
    # Second method: the runner's metrics.csv (dzvload.metrics.total_absorbed).
    res = reading.load_results(run)
    ctx = plots._Context(res, ["4"])
    hist = {c: res.signal("4", c, "My") for c in res.controllers}
    fig = figures.plot_total_absorbed(res.time, hist, ctx.styles, "My", "4")
    texts = [t.get_text() for t in fig.legends[0].get_texts()]
    df = read_metrics_csv(run / "metrics.csv")
    for c, txt in zip(res.controllers, texts):
        row = df[(df.mass_case == "4") & (df.controller == c) & (df.signal == "My") & (df.metric == "total_absorbed")]
        assert f"{float(row.value.iloc[0]) / 1e3:.4g} kN·m" in txt
    area = fig.axes[2].get_lines()[0]  # |dF/dt| of the reference: its integral is the total
    assert np.sum(area.get_ydata() * np.diff(res.time)) * 1e3 == pytest.approx(float(M.total_absorbed(hist["none"])))


def test_reductions_panel_values_are_the_tables(run):
    res = reading.load_results(run)
    table = plots.reduction_table(res, "none")
    df = read_metrics_csv(run / "metrics.csv")
    row = df[(df.mass_case == "4") & (df.controller == "DZV") & (df.signal == "Mx") & (df.metric == "absorbed_reduction")]
    assert table["total_absorbed"]["DZV"]["Mx"][1] == pytest.approx(float(row.value.iloc[0]))
    # DEL: not in this metrics.csv, computed from the histories
    from dzvload.fatigue import damage_equivalent_load
    from dzvload.metrics import reduction

    ref, y = res.signal("1", "none", "Fz"), res.signal("1", "Notch", "Fz")
    assert table["del"]["Notch"]["Fz"][0] == pytest.approx(
        float(reduction(damage_equivalent_load(ref), damage_equivalent_load(y))))


def test_controller_colours_are_fixed_and_follow_the_paper():
    styles = report_styles.controller_styles(
        ["none", "DZV Eq. 18", "Butterworth", "Bessel", "Notch", "DZV", "custom"],
        {"none": {"type": "none"}, "DZV Eq. 18": {"type": "shaper_params"}, "DZV": {"type": "shaper", "kind": "dzv"},
         "Bessel": {"type": "tf"}, "custom": {"type": "tf"}},
    )
    assert styles["none"].color == report_styles.KIND_COLOURS["none"]
    assert styles["DZV"].color == report_styles.KIND_COLOURS["dzv"]  # the one labelled DZV gets the paper's red
    assert styles["Butterworth"].color == report_styles.KIND_COLOURS["butterworth"]
    assert styles["Bessel"].color == report_styles.KIND_COLOURS["bessel"]  # tf, recognised by its label
    assert styles["Notch"].color == report_styles.KIND_COLOURS["notch"]
    assert styles["DZV Eq. 18"].color == report_styles.PALETTE[0]
    assert styles["custom"].color == report_styles.PALETTE[1]
    assert len({s.color for s in styles.values()}) == len(styles)


def test_same_colour_in_every_figure(synthetic):
    res = reading.load_results(synthetic)
    ctx = plots._Context(res, ["4"])
    f1 = plots._build_loads(ctx)[0][1]
    f2 = plots._build_rigid_body(ctx)[0][1]

    def legend(fig):
        leg = fig.legends[0]
        return {t.get_text(): h.get_color() for t, h in zip(leg.get_texts(), leg.legend_handles)}

    assert legend(f1) == legend(f2) and len(legend(f1)) == len(CONTROLLERS)


def test_legend_names_the_design_parameters():
    d = {"type": "shaper", "kind": "dzv", "omega": 5.94, "zeta": 0.1, "params": {"alpha": 0.25}}
    assert report_styles.describe_controller("DZV", d) == "DZV shaper, ω=5.94 rad/s, ζ=0.1, α=0.25"
    p = {"type": "shaper_params", "A": 0.4254, "T": 0.402, "alpha": 0.25}
    assert report_styles.describe_controller("Eq18", p) == "Eq18: D^α ZV shaper, A=0.4254, T=0.402 s, α=0.25"
    tf = {"type": "tf", "num": [35.28], "den": [1.0, 10.8, 35.28]}
    assert report_styles.describe_controller("B", tf) == "B: TF 35.28/(s²+10.8s+35.28)"
    cas = {"type": "cascade", "stages": [{**d, "omega": 5.94}, {**d, "omega": 12.58}]}
    assert report_styles.describe_controller("C", cas) == "C: cascade of 2 dzv shapers, ω=5.94 and 12.58 rad/s, ζ=0.1, α=0.25"
    assert report_styles.describe_controller("none", {"type": "none"}) == "none: SAS only (no feed-forward)"


def test_figures_are_byte_reproducible(run, tmp_path):
    # draw_all's own output twice (PNG), then every format through save_figure from two
    # separately built figures: no timestamp, version or random id in the bytes.
    a = plots.draw_all(run, figures=["rigid_body"], mass_cases=["4"])
    first = a[0].read_bytes()
    assert plots.draw_all(run, figures=["rigid_body"], mass_cases=["4"]) == a and a[0].read_bytes() == first
    data = {0.25: {"zeta": np.linspace(0, 0.9, 10), "A": np.linspace(0.3, 1, 10), "Tw0": np.linspace(5, 9, 10)}}
    for fmt in figures.FORMATS:
        p1 = figures.save_figure(figures.plot_design_graph(data), tmp_path / "one", fmt)
        b1 = p1.read_bytes()
        p2 = figures.save_figure(figures.plot_design_graph(data), tmp_path / "one", fmt)
        assert p2.suffix == f".{fmt}" and p2.read_bytes() == b1
    svg = (tmp_path / "one.svg").read_text()
    assert "<dc:date>" not in svg and "Matplotlib v" not in svg
    assert b"CreationDate" not in (tmp_path / "one.pdf").read_bytes()


@pytest.mark.parametrize("kwargs,where", [
    ({"figures": ["nope"]}, "--figure"),
    ({"fmt": "jpeg"}, "--format"),
    ({"mass_cases": ["9"]}, "--mass-case"),
    ({"figures": ["freqresp"]}, "--figure"),  # the synthetic study cannot be re-resolved
])
def test_bad_options_are_input_errors(synthetic, kwargs, where):
    with pytest.raises(InputError) as exc:
        plots.draw_all(synthetic, **kwargs)
    assert exc.value.where == where


def test_not_a_results_directory(tmp_path):
    with pytest.raises(InputError) as exc:
        plots.draw_all(tmp_path / "missing")
    assert exc.value.where == "RESULTS_DIR"
    with pytest.raises(InputError):
        plots.draw_all(tmp_path)  # exists, but no timeseries.npz


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "dzvload.cli", *args], capture_output=True, text=True)


def test_cli_plot_one_figure_and_bad_directory(run, tmp_path):
    out = _cli("plot", str(run), "--figure", "rigid_body", "--mass-case", "1", "--format", "pdf")
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().endswith("rigid_body_mc1.pdf")
    bad = _cli("plot", str(tmp_path / "nowhere"))
    assert bad.returncode == 2
    assert bad.stderr.count("\n") == 1 and bad.stderr.startswith("error: RESULTS_DIR")
    assert "Traceback" not in bad.stderr


@pytest.mark.parametrize("loads, shape", [(("Fz", "Mx"), (1, 2)), (("Fx", "Fz", "Mx"), (2, 2)), (("My",), (1, 1))])
def test_load_figures_have_a_panel_per_load_and_span_the_whole_run(loads, shape):
    """A two-load study gets two panels, not a 3 x 2 grid with four empty ones; every panel and
    the total-absorbed figure show the whole run, and each line is the history over the
    reference's peak."""
    t = np.linspace(0.0, 20.0, 2001)
    hist = {"none": {ld: np.sin(t) * np.exp(-t) * (k + 2) for k, ld in enumerate(loads)},
            "DZV": {ld: 0.5 * np.sin(t) * np.exp(-t) * (k + 2) for k, ld in enumerate(loads)}}
    styles = report_styles.controller_styles(["none", "DZV"])
    fig = figures.plot_loads(t, hist, styles, "4")
    shown = [ax for ax in fig.axes if ax.get_visible()]
    assert len(shown) == len(loads) and len(fig.axes) == shape[0] * shape[1]
    for ax in shown:
        assert ax.get_xlim() == (0.0, 20.0)
        ys = {ln.get_color(): ln.get_ydata() for ln in ax.get_lines()}
        assert np.max(np.abs(ys[styles["none"].color])) == pytest.approx(1.0)
    fig = figures.plot_total_absorbed(t, {c: v[loads[0]] for c, v in hist.items()}, styles, loads[0], "4")
    assert all(ax.get_xlim() == (0.0, 20.0) for ax in fig.axes)
