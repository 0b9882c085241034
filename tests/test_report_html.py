"""report.html: self-contained, ordered, escaped, built from the result files."""

from __future__ import annotations

import base64
import re

import pytest
from test_plots_fixture import CONTROLLERS, write_synthetic_results

from dzvload.report import html as H
from dzvload.report.plots import Drawn
from dzvload.report.styles import controller_styles

# a real 1x1 PNG
_PNG = base64.b64decode(
    "iVBORw0KGgoAAAANSUhEUgAAAAEAAAABCAYAAAAfFcSJAAAADUlEQVR42mP8z8DwHwAFBQIAX8jx0gAAAABJRU5ErkJggg=="
)


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    return write_synthetic_results(tmp_path_factory.mktemp("html") / "run")


def _page(results, skipped=None):
    styles = controller_styles(list(CONTROLLERS))
    drawn = [Drawn("loads", "loads_mc4", "Mass case 4 loads", results / "figures" / "loads_mc4.png", _PNG),
             Drawn("reductions", "reductions", "Reductions", results / "figures" / "reductions.png", _PNG)]
    colors = {k: s.color for k, s in styles.items()}
    return H.build_report_html(results, drawn, skipped or {}, colors, "none", lambda n, d: n)


def test_page_is_self_contained_and_deterministic(results):
    page = _page(results)
    assert page == _page(results)
    refs = re.findall(r'(?:src|href)="([^"]*)"', page)
    assert refs and all(r.startswith("data:image/png;base64,") or r.startswith("#") for r in refs)
    assert "<link" not in page and "<script" not in page
    assert page.count("<figure") == 2
    assert base64.b64encode(_PNG).decode() in page


def test_sections_come_in_the_required_order(results):
    page = _page(results)
    ids = ["verdict", "tables", "figures", "claims", "inputs", "manifest"]
    pos = [page.index(f'id="{i}"') for i in ids]
    assert pos == sorted(pos)
    # the claims section is the one of report.md, rendered as a table
    claims = page[page.index('id="claims"'):page.index('id="inputs"')]
    assert "C1 every element reduces the peaks" in claims and "<table>" in claims


def test_raw_html_of_report_md_is_escaped(results):
    page = _page(results)
    assert "<script>alert(1)</script>" not in page
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in page


def test_verdict_names_the_best_controller_per_load(results):
    # In the synthetic results the ZV-type shaper DZV has the largest reduction everywhere
    # (its values are in metrics.csv); the verdict must say so for peaks and absorbed loads.
    page = _page(results)
    verdict = page[page.index('id="verdict"'):page.index('id="tables"')]
    assert verdict.count("<b>DZV</b> on 6 of 6") == 2
    df = __import__("dzvload.report.tables", fromlist=["read_metrics_csv"]).read_metrics_csv(results / "metrics.csv")
    v = df[(df.mass_case == "average") & (df.controller == "DZV") & (df.signal == "Fx") & (df.metric == "peak_reduction")]
    assert f"F<sub>x</sub> ({float(v.value.iloc[0]):.1f} %)" in verdict


def test_rank_reductions_ties_go_to_study_order():
    values = {("1", "A", "Fx"): 10.0, ("1", "B", "Fx"): 10.0, ("1", "C", "Fx"): 3.0,
              ("1", "A", "Mx"): -1.0, ("1", "B", "Mx"): float("nan"), ("1", "C", "Mx"): -0.5}
    best = H.rank_reductions(values, ["1"], ["A", "B", "C"], ["Fx", "Mx"])
    assert best == {("1", "Fx"): ("A", 10.0), ("1", "Mx"): ("C", -0.5)}


def test_reduction_table_bold_best_and_red_negative(tmp_path):
    p = tmp_path / "t.csv"
    p.write_text("load - controller,1,Average\nFx - A,5.0,4.0\nFx - B,-2.5,6.0\n", encoding="utf-8")
    out = H.reduction_table_html(p)
    assert '<td class="best">5.00</td>' in out
    assert '<td class="neg">-2.50</td>' in out
    assert '<td class="best">6.00</td>' in out


def test_missing_files_are_said_not_invented(tmp_path):
    page = H.build_report_html(tmp_path, [], {"freqresp": "the study could not be re-resolved"}, {}, "none",
                               lambda n, d: n)
    assert "metrics.csv is missing" in page
    assert "Figure <code>freqresp</code> not drawn: the study could not be re-resolved" in page
    assert "study.yaml is missing" in page


def test_markdown_sections_split_at_level_two_headings():
    text = "# T\nintro\n## A\na\n```\n## not a heading\n```\n## B\nb"
    assert [h for h, _ in H.markdown_sections(text)] == ["", "A", "B"]
