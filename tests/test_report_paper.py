"""The paper's Tables A.2/A.3 as data and the report's comparison with them (dzvload.report.paper).

References: the values printed in the paper's Appendix A (spot values and every printed
average against the mean of its row), and verdicts on the claims worked out by hand from
those tables.
"""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from dzvload.cli import main
from dzvload.report import paper
from dzvload.report.words import claim_verdicts


def test_every_printed_average_is_the_mean_of_its_row():
    tables = paper.paper_tables()
    assert set(tables) == {"A.2", "A.3"}
    for t in tables.values():
        assert t.shape == (24, 8)
        means = t[list(paper.PAPER_MASS_CASES)].mean(axis=1)
        assert np.all(np.abs(means - t["Average"]) <= 0.006), (means - t["Average"]).abs().max()


def test_spot_values_as_printed():
    a2, a3 = paper.paper_tables()["A.2"], paper.paper_tables()["A.3"]
    assert a2.loc["Fx - DZV", "1"] == 48.40 and a2.loc["Fx - DZV", "Average"] == 44.08
    assert a2.loc["My - Notch", "5"] == -0.47                 # a negative reduction, as printed
    assert a3.loc["Mz - Bessel", "Average"] == 63.72
    # Table A.3(b) prints this row as "M_z - Notch" among the M_y rows
    assert a3.loc["My - Notch"].tolist() == [19.28, 3.47, 12.70, 9.09, 40.58, 43.65, 43.65, 24.63]
    assert a3.loc["Mz - Notch", "Average"] == 51.82


def test_labels_match_the_papers_controllers_only_by_name():
    assert paper.paper_name("dzv") == "DZV" and paper.paper_name(" Bessel ") == "Bessel"
    assert paper.paper_name("DZV 2 modes") is None and paper.paper_name("none") is None


def test_report_sets_the_paper_beside_the_surrogate(tmp_path, capsys):
    """The shipped surrogate study: the paper's averages beside the model's, the difference the
    model's minus the paper's, and the claims on the paper's own numbers as worked out by hand
    from Tables A.2/A.3 (C1 partly: the notch's My reductions are negative on mass cases 5-7;
    C2: DZV beats both low-pass filters on Fx, Fz, Mz; C3: Bessel above Butterworth on all six
    loads; C5: DZV's absorbed reduction is the largest on 4 of 6 loads, not Fy and Mz)."""
    out = tmp_path / "r"
    with pytest.raises(SystemExit) as exc:
        main(["run", "studies/nacre_bwb_pushpull.yaml", "-o", str(out), "--no-plots"])
    printed = capsys.readouterr()
    assert exc.value.code == 0, printed.err
    with pytest.raises(SystemExit) as exc:
        main(["show", str(out)])
    shown = capsys.readouterr().out
    assert exc.value.code == 0 and shown == printed.out      # run ends with what show prints
    peak_avg = pd.read_csv(out / "peak_total_reduction.csv", index_col=0)["Average"]
    row = next(ln for ln in shown.splitlines() if ln.startswith("Mz "))   # first table: Table A.2
    assert float(row.split()[5]) == pytest.approx(peak_avg["Mz - DZV"], abs=0.005)
    assert "  C2 (DZV): " in shown and "  C2 (DZV 2 modes): " in shown
    cmp = pd.read_csv(out / "paper_comparison.csv", dtype={"mass_case": str})
    assert len(cmp) == 2 * 6 * 4 * 8
    assert set(cmp["controller"]) == {"Butterworth", "Bessel", "Notch", "DZV"}
    assert np.allclose(cmp["difference"], cmp["model"] - cmp["paper"])
    peak = pd.read_csv(out / "peak_total_reduction.csv", index_col=0)
    row = cmp[(cmp.table == "A.2") & (cmp.load == "Mz") & (cmp.controller == "DZV") & (cmp.mass_case == "4")].iloc[0]
    assert row.paper == 32.01 and row.model == pytest.approx(peak.loc["Mz - DZV", "4"], rel=1e-9)
    text = (out / "report.md").read_text()
    section = text[text.index("## Beside the paper"):text.index("## Peak reduction [%]")]
    assert "confidential" in section and "`nacre_bwb_surrogate`" in section
    lines = section.splitlines()
    table = lines[lines.index(next(ln for ln in lines if ln.startswith("| claim"))):]
    verdicts = {r.split("|")[1].strip(): (r.split("|")[2].strip(), r.split("|")[3].strip()) for r in table[2:8]}
    assert {c: v[0] for c, v in verdicts.items()} == {"C1": "partly holds", "C2": "holds", "C3": "holds",
                                                       "C4": "not evaluated", "C5": "holds", "C6": "not evaluated"}
    files = json.loads((out / "manifest.json").read_text())["files"]
    assert "paper_comparison.csv" in files


def test_claim_verdicts_read_the_first_line_of_each_claim():
    lines = ["- **C1** (every ...): **partly holds** - 3 of 4", "- **C2**: not evaluated (needs a shaper)",
             "- **C2** (again): **holds**", "- **C5** (x): **does not hold** - 1 of 6"]
    assert claim_verdicts(lines) == {"C1": "partly holds", "C2": "not evaluated", "C5": "does not hold"}
