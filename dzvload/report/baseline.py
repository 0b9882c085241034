"""Regression comparison of two ``metrics.csv`` tables (``--baseline``, ``dzvload compare``).

Two values agree when ``|new - old| <= atol + rtol * |old|`` (:func:`numpy.isclose`), or
when both are NaN. A row present on one side only is a difference too. The relative
change shown is ``(new - old) / |old|`` (``inf`` for ``old = 0``).
"""

from __future__ import annotations

from pathlib import Path

from dzvload.errors import InputError

KEYS = ["mass_case", "controller", "signal", "metric"]


def read_results_metrics(directory: Path, where: str):
    """``metrics.csv`` of a results directory, or InputError naming *where*."""
    from dzvload.report.tables import read_metrics_csv

    path = Path(directory) / "metrics.csv"
    if not Path(directory).is_dir() or not path.is_file():
        raise InputError(where, str(directory), "", message=f"{where}: {str(directory)!r} - a results directory with metrics.csv")
    try:
        return read_metrics_csv(path)
    except (ValueError, OSError) as exc:
        raise InputError(where, str(path), "", message=f"{where}: {str(path)!r} - a metrics.csv written by dzvload run ({exc})") from None


def compare_metrics(old, new, rtol: float = 1e-6, atol: float = 1e-9):
    """The rows whose value moved between two tidy metrics tables.

    Parameters
    ----------
    old, new : pandas.DataFrame
        Tidy metrics (columns mass_case, controller, signal, metric, value, unit).
    rtol : float
        Relative tolerance [-].
    atol : float
        Absolute tolerance (unit of each metric).

    Returns
    -------
    pandas.DataFrame
        Columns ``mass_case, controller, signal, metric, unit, old, new, rel_change``
        (and ``flight_point`` after ``mass_case`` when either table has it) for every differing row, in the new table's order (rows only in *old* last).
        Empty when everything agrees.
    """
    import numpy as np

    from dzvload.report.tables import FLIGHT_POINT

    keys = list(KEYS)
    if FLIGHT_POINT in old.columns or FLIGHT_POINT in new.columns:   # one point's rows never match another's
        keys.insert(1, FLIGHT_POINT)
        old, new = (d if FLIGHT_POINT in d.columns else d.assign(**{FLIGHT_POINT: ""}) for d in (old, new))
    merged = new.merge(old, on=keys, how="outer", suffixes=("_new", "_old"), indicator=True, sort=False)
    v_old = merged["value_old"].to_numpy(dtype=float)
    v_new = merged["value_new"].to_numpy(dtype=float)
    both = (merged["_merge"] == "both").to_numpy()
    same = np.isclose(v_new, v_old, rtol=rtol, atol=atol, equal_nan=True) & both
    with np.errstate(divide="ignore", invalid="ignore"):
        rel = (v_new - v_old) / np.abs(v_old)
    out = merged.assign(old=v_old, new=v_new, rel_change=rel, unit=merged["unit_new"].fillna(merged["unit_old"]))
    out = out.loc[~same, keys + ["unit", "old", "new", "rel_change"]]
    return out.reset_index(drop=True)


def format_diff(diff, limit: int = 200) -> str:
    """A readable text table of a :func:`compare_metrics` result."""
    from tabulate import tabulate

    def num(x: float) -> str:
        return "-" if x != x else f"{x:.6g}"

    envelope = "flight_point" in diff.columns
    rows = []
    for r in diff.head(limit).itertuples(index=False):
        rel = "-" if r.rel_change != r.rel_change else f"{100.0 * r.rel_change:+.3g} %"
        point = [r.flight_point] if envelope else []
        rows.append([r.mass_case, *point, r.controller, r.signal, r.metric, r.unit, num(r.old), num(r.new), rel])
    headers = ["mass case"] + (["flight point"] if envelope else []) + ["controller", "signal", "metric", "unit", "old",
                                                                        "new", "rel. change"]
    text = tabulate(rows, headers=headers, tablefmt="simple")
    if len(diff) > limit:
        text += f"\n... and {len(diff) - limit} more"
    return text


def aircraft_of(directory: Path) -> tuple[str, tuple]:
    """A results directory's aircraft: its description and what identifies it.

    From ``study_resolved.json`` (the aircraft section) and ``manifest.json`` (the SHA-256 of
    the model files); ``("unknown", ())`` when neither is there.
    """
    import json

    root = Path(directory)
    try:
        ac = json.loads((root / "study_resolved.json").read_text(encoding="utf-8")).get("aircraft", {})
    except (OSError, ValueError):
        ac = {}
    try:
        inputs = json.loads((root / "manifest.json").read_text(encoding="utf-8")).get("inputs", [])
    except (OSError, ValueError):
        inputs = []
    files = tuple(sorted((Path(i.get("path", "")).name, i.get("sha256", "")) for i in inputs
                         if str(i.get("role", "")).startswith(("aircraft", "mass_cases"))))
    if not ac and not files:
        return "unknown", ()
    name = f"built-in {ac['builtin']}" if ac.get("builtin") else "model files " + ", ".join(n for n, _ in files)
    return name, (ac.get("builtin"), ac.get("config"), files)


def aircraft_note(dir_a: Path, dir_b: Path) -> str | None:
    """One line when two results directories come from different aircraft, else None."""
    (name_a, key_a), (name_b, key_b) = aircraft_of(dir_a), aircraft_of(dir_b)
    if not key_a or not key_b or key_a == key_b:
        return None
    return (f"note: the two results come from different aircraft ({name_a} and {name_b}): "
            "their metrics differ because the airframes do, not by a regression")
