"""A results directory in a few terminal lines: the averages of Tables A.2/A.3 and the claims.

Read from the Table A.2 CSV (``peak_reduction.csv`` or ``peak_total_reduction.csv``),
``absorbed_reduction.csv`` and ``report.md`` only (no
timeseries), so it is instant on any results directory; ``dzvload show`` prints it and
``dzvload run`` prints it at the end.
"""

from __future__ import annotations

from pathlib import Path

from dzvload.errors import InputError


def averages_table(results_dir: Path) -> str:
    """Load x controller averages over the mass cases [%]: peak (Table A.2) and absorbed (Table A.3)."""
    import pandas as pd
    from tabulate import tabulate

    from dzvload.report.tables import peak_table_csv

    tabs = []
    for name, path in (("peak_reduction.csv or peak_total_reduction.csv", peak_table_csv(results_dir)),
                       ("absorbed_reduction.csv", results_dir / "absorbed_reduction.csv")):
        if path is None or not path.is_file():
            raise InputError("RESULTS_DIR", str(results_dir), "", message=f"RESULTS_DIR: {str(results_dir)!r} - a "
                             f"dzvload run results directory (it has no {name})")
        tabs.append(pd.read_csv(path, index_col=0)["Average"])
    peak, absorbed = tabs
    loads = list(dict.fromkeys(i.split(" - ", 1)[0] for i in peak.index))
    ctrls = list(dict.fromkeys(i.split(" - ", 1)[1] for i in peak.index))
    rows = [[ld] + [peak.get(f"{ld} - {c}", float("nan")) for c in ctrls]
            + [absorbed.get(f"{ld} - {c}", float("nan")) for c in ctrls] for ld in loads]
    heads = ["load"] + [f"peak {c}" for c in ctrls] + [f"absorbed {c}" for c in ctrls]
    if len(ctrls) > 4:   # too wide for one terminal line: one table per metric
        a = tabulate([[r[0]] + r[1:1 + len(ctrls)] for r in rows], headers=["peak [%]"] + ctrls, floatfmt=".2f")
        b = tabulate([[r[0]] + r[1 + len(ctrls):] for r in rows], headers=["absorbed [%]"] + ctrls, floatfmt=".2f")
        return ("Peak reduction, Table A.2 (average over the mass cases):\n" + a
                + "\n\nTotal absorbed reduction, Table A.3 (average over the mass cases):\n" + b)
    return "Reductions [%], averages over the mass cases:\n" + tabulate(rows, headers=heads, floatfmt=".2f")


def claims_lines(results_dir: Path) -> list[str]:
    """``C1 (...): holds`` ... from report.md's claims section, the evaluated ones (empty when none is)."""
    from dzvload.report.words import claim_list

    path = results_dir / "report.md"
    if not path.is_file():
        return []
    lines = path.read_text(encoding="utf-8").splitlines()
    out = []
    for head in ("## The paper's claims", "## Over the flight envelope"):   # C1-C6; C7 over flight points
        start = next((i for i, ln in enumerate(lines) if ln.startswith(head)), None)
        if start is None:
            continue
        end = next((i for i in range(start + 1, len(lines)) if lines[i].startswith("## ")), len(lines))
        out += [f"{c}: {v}" for c, v in claim_list(lines[start:end]) if v != "not evaluated"]
    return out


def summary(results_dir: str | Path) -> str:
    """The averages and the claims' verdicts of a results directory."""
    root = Path(results_dir)
    text = averages_table(root)
    claims = claims_lines(root)
    if claims:
        text += "\n\nThe paper's claims on this aircraft (report.md has the numbers):\n" + "\n".join(f"  {c}" for c in claims)
    return text
