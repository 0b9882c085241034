"""The paper's Tables A.2 and A.3 as data, beside a study's own tables.

``dzvload/data/paper/tables_a2_a3.csv`` holds the printed values of Table A.2 (peak
reduction, Eq. 26) and Table A.3 (total absorbed reduction, Eq. 27 with Eq. 26) [%]: six
loads x four controllers (DZV, Butterworth, Bessel, Notch) x seven mass cases and the
printed average. The row of Table A.3(b) printed as "M_z - Notch" among the M_y rows is
stored as My (``docs/paper-notes.md``, item 5); every printed average is the mean of its
row to the printed two decimals.

A study's controller is compared with the paper's when its label is one of those four
names (case ignored), and its mass case when its id is 1-7. The paper's numbers come from
its own aircraft, whose data are confidential; a study on another aircraft shares the
controllers, manoeuvre and loop but not the airframe, so the comparison reads the ranking
and the claims, not the digits.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Sequence

PAPER_CONTROLLERS = ("DZV", "Butterworth", "Bessel", "Notch")
PAPER_MASS_CASES = tuple(str(i) for i in range(1, 8))
PAPER_AIRCRAFT = ("the paper's flexible blended-wing-body aircraft (confidential data, panel-method "
                  "aerodynamics, seven mass cases)")
TABLES = {"A.2": "peak reduction [%] (Eq. 26)", "A.3": "total absorbed reduction [%] (Eq. 27, Eq. 26)"}


@lru_cache(maxsize=1)
def paper_tables():
    """``{"A.2": table, "A.3": table}``, each indexed ``"<load> - <controller>"`` with columns
    ``"1"``..``"7"`` and ``"Average"`` [%], the layout of :func:`dzvload.report.tables.reduction_table`."""
    from importlib.resources import files

    import pandas as pd

    with (files("dzvload") / "data" / "paper" / "tables_a2_a3.csv").open("r", encoding="utf-8") as f:
        raw = pd.read_csv(f, dtype={"table": str, "load": str, "controller": str})
    out = {}
    for name, part in raw.groupby("table", sort=True):
        t = part.set_index(part["load"] + " - " + part["controller"])[list(PAPER_MASS_CASES) + ["Average"]]
        t.index.name = "load - controller"
        out[str(name)] = t.astype(float)
    return out


def paper_name(label: str) -> str | None:
    """The paper's controller a study label stands for (its name, case ignored), or None."""
    return next((p for p in PAPER_CONTROLLERS if p.casefold() == str(label).strip().casefold()), None)


def comparison_frame(model_tables: dict, loads: Sequence[str], mass_cases: Sequence[str], controllers: Sequence[str]):
    """Tidy rows ``table, load, controller, mass_case, paper, model, difference`` (model - paper) [%].

    ``model_tables`` = ``{"A.2": peak table, "A.3": absorbed table}`` of the study (layout of
    :func:`dzvload.report.tables.reduction_table`); only the controllers and mass cases the
    paper has (see the module docstring) and the averages are compared. Empty when none is.
    """
    import pandas as pd

    paper = paper_tables()
    pairs = [(c, paper_name(c)) for c in controllers if paper_name(c) is not None]
    cols = [mc for mc in mass_cases if mc in PAPER_MASS_CASES] + ["Average"]
    rows = []
    for table in ("A.2", "A.3"):
        mine, theirs = model_tables[table], paper[table]
        for load in loads:
            for label, name in pairs:
                key = f"{load} - {name}"
                if key not in theirs.index:
                    continue
                for mc in cols:
                    p, m = float(theirs.loc[key, mc]), float(mine.loc[f"{load} - {label}", mc])
                    rows.append({"table": table, "load": load, "controller": label, "mass_case": mc.lower(),
                                 "paper": p, "model": m, "difference": m - p})
    return pd.DataFrame(rows, columns=["table", "load", "controller", "mass_case", "paper", "model", "difference"])


def paper_metrics(loads: Sequence[str], controllers: Sequence[str], peak_metric: str):
    """The paper's tables as tidy metrics under the study's labels (for the claims on its numbers).

    Rows ``mass_case, controller, signal, metric, value, unit`` like ``metrics.csv``: Table A.2
    as ``peak_metric``, Table A.3 as ``absorbed_reduction``, mass cases 1-7 and ``average``.
    """
    from dzvload.report.tables import metrics_frame

    paper = paper_tables()
    rows = []
    for table, metric in (("A.2", peak_metric), ("A.3", "absorbed_reduction")):
        for label in controllers:
            name = paper_name(label)
            for load in loads:
                key = f"{load} - {name}"
                if name is None or key not in paper[table].index:
                    continue
                for mc in list(PAPER_MASS_CASES) + ["Average"]:
                    rows.append({"mass_case": mc.lower(), "controller": label, "signal": load, "metric": metric,
                                 "value": float(paper[table].loc[key, mc]), "unit": "%"})
    return metrics_frame(rows)
