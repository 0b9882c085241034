"""Tidy metrics table and the paper-layout reduction tables (Tables A.2 and A.3).

``metrics.csv`` is tidy: one row per (mass case, controller, signal, metric) with the
columns :data:`METRICS_COLUMNS`, in the study's order (mass cases, then ``average``;
controllers; signals; metrics), floats written with ``%.10g``; a study over flight points
adds the column ``flight_point`` after ``mass_case`` (points in the study's order, each with
its own averages over mass cases). Other tools read it
(``dzvload compare``, ``--baseline``, the plots): the format is a contract.

The Table A.2 and A.3 files have the layout of the paper's tables: one row per
``"<load> - <controller>"`` (load-major, controllers in study order, the reference left
out), one column per mass case and ``Average`` (the arithmetic mean of the per-case
reductions, as in the paper). Each file is named after the metric it holds, as
``metrics.csv`` names it: Table A.2 is ``peak_reduction.csv`` (incremental loads) or
``peak_total_reduction.csv`` (static 1 g loads added, ``metrics.peak: total``), Table A.3
``absorbed_reduction.csv``; each with a ``.md`` twin.

``units.json`` describes every CSV of a results directory: what it holds, the equation and
table it follows, and the unit of each column (:func:`units_sidecar`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Iterable, Mapping, Sequence

METRICS_COLUMNS = ["mass_case", "controller", "signal", "metric", "value", "unit"]
FLOAT_FORMAT = "%.10g"
AVERAGE = "average"

#: The column a study over flight points adds to metrics.csv, after ``mass_case``.
FLIGHT_POINT = "flight_point"
ENVELOPE_COLUMNS = ["mass_case", FLIGHT_POINT] + METRICS_COLUMNS[1:]


def peak_metric(basis: str) -> str:
    """The Table A.2 metric of a study's ``metrics.peak`` basis (``incremental`` or ``total``).

    Its table files carry the same name (``<metric>.csv``/``.md``), so a table and the
    ``metrics.csv`` rows it comes from agree.
    """
    return "peak_total_reduction" if basis == "total" else "peak_reduction"


#: The two Table A.2 metrics; a results directory holds the table of one of them.
PEAK_TABLE_METRICS = ("peak_reduction", "peak_total_reduction")


def peak_table_csv(results_dir: Path) -> Path | None:
    """The Table A.2 CSV of a results directory (either basis), or None when it has none."""
    for metric in PEAK_TABLE_METRICS:
        path = Path(results_dir) / f"{metric}.csv"
        if path.is_file():
            return path
    return None


def units_sidecar(peak: str, has_paper: bool, envelope: bool = False) -> dict:
    """``units.json``: for each CSV of a results directory, what it holds and each column's unit.

    Parameters
    ----------
    peak : str
        The Table A.2 metric (:func:`peak_metric`).
    has_paper : bool
        Whether ``paper_comparison.csv`` is written.
    envelope : bool
        A study over flight points (``metrics.csv`` has ``flight_point``; the envelope's files).
    """
    table_cols = {"load - controller": "-", "<mass case>": "%", "Average": "%"}
    peak_what = ("peak total load (static 1 g load added)" if peak == "peak_total_reduction"
                 else "peak incremental load (from the 1 g trim)")
    out = {
        "note": "units of the CSV columns; '-' is dimensionless or a label",
        "files": {
            "metrics.csv": {
                "holds": "tidy metrics: one row per mass case (or 'average'), controller, signal and metric",
                "columns": {"mass_case": "-", "controller": "-", "signal": "-", "metric": "-",
                            "value": "the row's unit column", "unit": "-"},
            },
            f"{peak}.csv": {
                "holds": f"reduction of the {peak_what} against the reference controller, metric {peak!r} of metrics.csv",
                "equation": "Eq. 26", "table": "A.2", "columns": table_cols,
            },
            "absorbed_reduction.csv": {
                "holds": "reduction of the total absorbed load (Eq. 27) against the reference controller, "
                         "metric 'absorbed_reduction' of metrics.csv",
                "equation": "Eq. 26 of Eq. 27", "table": "A.3", "columns": table_cols,
            },
            "modes.csv": {
                "holds": "lightly damped closed-loop modes per mass case",
                "columns": {"mass_case": "-", "mode": "-", "omega_rad_s": "rad/s", "zeta": "-", "frequency_hz": "Hz"},
            },
        },
    }
    if envelope:
        files = out["files"]
        files["metrics.csv"]["columns"] = {"mass_case": "-", FLIGHT_POINT: "-", **{
            k: v for k, v in files["metrics.csv"]["columns"].items() if k != "mass_case"}}
        files["metrics.csv"]["holds"] += ", at every flight point (averages over the mass cases of each point)"
        for name in (f"{peak}.csv", "absorbed_reduction.csv", "modes.csv"):
            files[name]["holds"] += " (the reference flight point, the first; flight_points/<name>/ has every point's)"
        files["flight_points.csv"] = {
            "holds": "the study's flight points in order (the reference first), from their plants' meta",
            "columns": {FLIGHT_POINT: "-", "mach": "-", "altitude_m": "m", "dynamic_pressure_pa": "Pa", "speed_m_s": "m/s"},
        }
        files["envelope_summary.csv"] = {
            "holds": f"per metric ({peak}, absorbed_reduction), load and controller: the reference point's mean over its "
                     "mass cases, the mean over every (mass case, flight point), the worst and best case and where",
            "equation": "Eq. 26",
            "columns": {"metric": "-", "load": "-", "controller": "-", "reference_point": "%", "mean": "%", "worst": "%",
                        "worst_mass_case": "-", "worst_point": "-", "best": "%", "best_mass_case": "-", "best_point": "-"},
        }
        files["envelope_poles.csv"] = {
            "holds": "poles of the bare airframe (loop 'open') and of the SAS/CAS loop (loop 'loop', no limit active) "
                     "of every mass case at every flight point, upper half-plane (cf. paper Fig. 3a)",
            "columns": {"mass_case": "-", FLIGHT_POINT: "-", "loop": "-", "real": "1/s", "imag": "rad/s"},
        }
    if has_paper:
        out["files"]["paper_comparison.csv"] = {
            "holds": "the paper's printed Tables A.2/A.3 beside this model's values; difference = model - paper",
            "columns": {"table": "-", "load": "-", "controller": "-", "mass_case": "-", "paper": "%", "model": "%",
                        "difference": "percentage points"},
        }
    return out


def metrics_frame(rows: Iterable[Mapping]):
    """The tidy metrics as a :class:`pandas.DataFrame` (columns :data:`METRICS_COLUMNS`, and
    ``flight_point`` after ``mass_case`` when the rows carry one; row order kept)."""
    import pandas as pd

    rows = list(rows)
    cols = ENVELOPE_COLUMNS if rows and FLIGHT_POINT in rows[0] else METRICS_COLUMNS
    df = pd.DataFrame(rows, columns=cols)
    for col in cols:
        if col != "value":
            df[col] = df[col].astype(str)
    df["value"] = df["value"].astype(float)
    return df


def reference_rows(df):
    """The rows of the reference flight point (the first) of a study over flight points; the
    frame as it is otherwise. The results directory's own tables and figures are the
    reference point's."""
    if FLIGHT_POINT not in df.columns or not len(df):
        return df
    return at_point(df, df[FLIGHT_POINT].iloc[0])


def at_point(df, point: str):
    """The rows of one flight point without the ``flight_point`` column (a one-point frame)."""
    if FLIGHT_POINT not in df.columns:
        return df
    return df[df[FLIGHT_POINT] == point].drop(columns=FLIGHT_POINT).reset_index(drop=True)


def write_metrics_csv(df, path: Path) -> None:
    """Write ``metrics.csv`` (``%.10g`` floats, ``\\n`` line ends)."""
    df.to_csv(path, index=False, float_format=FLOAT_FORMAT, na_rep="nan", lineterminator="\n")


def read_metrics_csv(path: Path):
    """Read a ``metrics.csv`` back: key columns as strings, ``value`` as float (``nan`` kept)."""
    import pandas as pd

    df = pd.read_csv(path, dtype=str, keep_default_na=False)
    missing = [c for c in METRICS_COLUMNS if c not in df.columns]
    if missing:
        raise ValueError(f"{path}: missing columns {missing}")
    df["value"] = pd.to_numeric(df["value"].replace({"": "nan"}), errors="coerce")
    return df[ENVELOPE_COLUMNS if FLIGHT_POINT in df.columns else METRICS_COLUMNS]


def reduction_table(df, metric: str, loads: Sequence[str], mass_cases: Sequence[str], controllers: Sequence[str]):
    """A Table A.2/A.3 layout from the tidy metrics.

    Parameters
    ----------
    df : pandas.DataFrame
        Tidy metrics (:func:`metrics_frame`).
    metric : str
        Reduction metric, e.g. ``peak_reduction`` or ``absorbed_reduction`` [%].
    loads : sequence of str
        Row groups (e.g. Fx ... Mz).
    mass_cases : sequence of str
        Column order (mass case ids); ``Average`` is appended from the ``average`` rows.
    controllers : sequence of str
        Controller labels in row order (the reference excluded).

    Returns
    -------
    pandas.DataFrame
        Index ``"<load> - <controller>"``, columns the mass case ids and ``Average`` [%].
    """
    import pandas as pd

    sub = df[df["metric"] == metric]
    lookup = {(r.mass_case, r.controller, r.signal): r.value for r in sub.itertuples(index=False)}
    cols = list(mass_cases) + [AVERAGE]
    data, index = [], []
    for load in loads:
        for ctrl in controllers:
            index.append(f"{load} - {ctrl}")
            data.append([lookup.get((mc, ctrl, load), float("nan")) for mc in cols])
    table = pd.DataFrame(data, index=index, columns=list(mass_cases) + ["Average"])
    table.index.name = "load - controller"
    return table


def write_reduction_table(table, csv_path: Path, md_path: Path, title: str, note: str = "") -> None:
    """Write a reduction table as CSV (``%.10g``) and as Markdown (2 decimals, like the paper)."""
    from tabulate import tabulate

    table.to_csv(csv_path, float_format=FLOAT_FORMAT, na_rep="nan", lineterminator="\n")
    headers = ["Load - controller"] + [f"MC {c}" if str(c) != "Average" else "Average" for c in table.columns]
    body = tabulate(table, headers=headers, tablefmt="github", floatfmt=".2f", numalign="right")
    text = f"# {title}\n\n{body}\n"
    if note:
        text += f"\n{note}\n"
    md_path.write_text(text, encoding="utf-8")


def markdown_table(table) -> str:
    """The Markdown body of a reduction table (for report.md)."""
    from tabulate import tabulate

    headers = ["Load - controller"] + [f"MC {c}" if str(c) != "Average" else "Average" for c in table.columns]
    return tabulate(table, headers=headers, tablefmt="github", floatfmt=".2f", numalign="right")
