"""Robustness report of a sweep: how each load reduction is distributed over the perturbations.

For every sweep point, mass case, controller, load and metric, the runner computes the
reduction (Eq. 26) against the aircraft without feed-forward (the reference controller) *at
the same sweep point and mass case*, so a plant perturbation changes the reference too and
the reduction measures only what the feed-forward element does.

The report gives, per controller, load and metric, the distribution of that reduction
over all sweep points and mass cases: mean, quantiles, the worst case (the smallest
reduction, with the point and mass case where it occurs) and the best case; and, for each
swept parameter, the reduction against the parameter value (binned medians and plots). A
``plant.modes[k].omega_scale`` parameter is shown as the frequency error
``100 (scale - 1)`` [%] of that mode.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Iterable, Mapping, Sequence

import numpy as np
import pandas as pd

from dzvload.errors import InputError

if TYPE_CHECKING:
    from dzvload.report.styles import Style

#: Quantiles of the distribution reported by :func:`summary`.
QUANTILES = (0.05, 0.25, 0.5, 0.75, 0.95)


def param_columns(df: pd.DataFrame) -> list[str]:
    """Swept-path columns of a result table (everything after the fixed columns)."""
    fixed = {"point", "mass_case", "controller", "signal", "metric", "value", "unit", "reduction"}
    return [c for c in df.columns if c not in fixed]


#: Per-case reduction metrics of the runner (Eq. 26 against the reference of the same point).
REDUCTION_METRICS = ("peak_reduction", "peak_total_reduction", "absorbed_reduction")


#: The reduction metrics in words, for axis labels and titles.
METRIC_WORDS = {
    "peak_reduction": "peak incremental load",
    "peak_total_reduction": "peak total load (static 1 g load added)",
    "absorbed_reduction": "total absorbed load (Eq. 27)",
}


#: Units of a swept path from the ending of its last name (the schema's unit suffixes).
_SUFFIX_UNITS = (("_deg_s", "deg/s"), ("_rad_s", "rad/s"), ("_deg", "deg"), ("_s", "s"), ("_hz", "Hz"), ("_pa", "Pa"))


def reductions(df: pd.DataFrame, metrics: Iterable[str] | None = None) -> pd.DataFrame:
    """The per-case reductions (Eq. 26) of a result table.

    The runner computes them for every case against the reference controller of the same
    sweep point and mass case (so a perturbed plant changes the reference too).

    Parameters
    ----------
    df : pandas.DataFrame
        Result rows (``point, mass_case, controller, signal, metric, value, unit`` and the
        swept-path columns).
    metrics : iterable of str, optional
        Reduction metrics to keep (default: :data:`REDUCTION_METRICS`).

    Returns
    -------
    pandas.DataFrame
        Columns ``point, mass_case, controller, signal, metric, reduction`` [%] and the
        swept-path columns.
    """
    keep = list(metrics) if metrics is not None else list(REDUCTION_METRICS)
    sel = df[df["metric"].isin(keep)]
    if sel.empty:
        raise InputError("metrics", keep, f"reduction metrics present in the results ({sorted(set(df['metric']))})")
    out = sel[["point", "mass_case", "controller", "signal", "metric", "value"] + param_columns(df)].rename(columns={"value": "reduction"})
    return out.sort_values(["controller", "signal", "metric", "point", "mass_case"], kind="stable").reset_index(drop=True)


def unstable_cases(df: pd.DataFrame) -> pd.DataFrame:
    """Rows of cases whose perturbed closed loop was unstable (not simulated)."""
    return df[(df["signal"] == "loop") & (df["metric"] == "unstable")].reset_index(drop=True)


def summary(red: pd.DataFrame, quantiles: Sequence[float] = QUANTILES) -> pd.DataFrame:
    """Distribution of the reduction per controller, signal and metric.

    Parameters
    ----------
    red : pandas.DataFrame
        Output of :func:`reductions`.
    quantiles : sequence of float
        Quantiles in (0, 1) to report (linear interpolation, ``numpy.quantile``).

    Returns
    -------
    pandas.DataFrame
        One row per (controller, signal, metric): ``n``, ``mean``, ``std``, ``worst`` (the
        minimum reduction [%]), ``q05`` ..., ``best`` (maximum), ``worst_point``,
        ``worst_mass_case``.
    """
    rows = []
    for (c, s, m), g in red.groupby(["controller", "signal", "metric"], sort=True):
        v = g["reduction"].to_numpy()
        ok = np.isfinite(v)
        row = {"controller": c, "signal": s, "metric": m, "n": int(ok.sum())}
        if ok.any():
            vv = v[ok]
            i = int(np.flatnonzero(ok)[np.argmin(vv)])
            row.update(mean=float(vv.mean()), std=float(vv.std(ddof=1)) if vv.size > 1 else 0.0, worst=float(vv.min()))
            for q in quantiles:
                row[f"q{round(100 * q):02d}"] = float(np.quantile(vv, q))
            row.update(best=float(vv.max()), worst_point=int(g["point"].iloc[i]), worst_mass_case=str(g["mass_case"].iloc[i]))
        rows.append(row)
    return pd.DataFrame(rows)


def axis_label(path: str) -> tuple[str, float, float]:
    """Axis label, scale and offset for showing a swept path (frequency error for omega scales)."""
    if path.endswith(".omega_scale"):
        mode = path[len("plant.") : -len(".omega_scale")]
        return f"frequency error of {mode} [%]", 100.0, -1.0
    if path.endswith(".zeta_scale"):
        mode = path[len("plant.") : -len(".zeta_scale")]
        return f"damping error of {mode} [%]", 100.0, -1.0
    unit = next((u for suffix, u in _SUFFIX_UNITS if path.lower().endswith(suffix)), "-")
    return f"{path} [{unit}]", 1.0, 0.0


def binned(red: pd.DataFrame, path: str, bins: int = 10) -> pd.DataFrame:
    """Reduction against a swept parameter: quantiles in equal-width bins of its value.

    Parameters
    ----------
    red : pandas.DataFrame
        Output of :func:`reductions`.
    path : str
        Swept path (a column of *red*).
    bins : int
        Number of bins (a grid parameter with fewer distinct values uses one bin per value).

    Returns
    -------
    pandas.DataFrame
        ``controller, signal, metric, x`` (bin centre, in the unit of :func:`axis_label`),
        ``n, worst, q25, median, q75``.
    """
    if path not in red.columns:
        raise InputError("--parameter", path, f"one of the swept paths {param_columns(red)}")
    _, k, off = axis_label(path)
    x = (red[path].to_numpy() + off) * k
    uniq = np.unique(x)
    if uniq.size <= bins:
        centre = x
    else:
        edges = np.linspace(x.min(), x.max(), bins + 1)
        idx = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, bins - 1)
        centre = 0.5 * (edges[idx] + edges[idx + 1])
    d = red.assign(x=centre)
    g = d.groupby(["controller", "signal", "metric", "x"], sort=True)["reduction"]
    out = g.agg(
        n="count",
        worst="min",
        q25=lambda s: float(np.quantile(s, 0.25)),
        median="median",
        q75=lambda s: float(np.quantile(s, 0.75)),
    ).reset_index()
    return out


def plot_vs_parameter(red: pd.DataFrame, path: str, signal: str, metric: str, out: str | Path, bins: int = 10,
                      styles: Mapping[str, "Style"] | None = None) -> Path:
    """Plot the reduction of one load and metric against a swept parameter, per controller.

    Dots are the individual cases (all mass cases and points), lines the binned median with
    the inter-quartile band, dashed the binned worst case.

    Parameters
    ----------
    red : pandas.DataFrame
        Output of :func:`reductions`.
    path : str
        Swept path on the x axis.
    signal, metric : str
        Load (e.g. ``Mx``) and metric (e.g. ``peak``).
    out : str or pathlib.Path
        PNG file to write.
    bins : int
        Bins of :func:`binned`.
    styles : mapping, optional
        ``{controller: Style}`` of the study (:func:`dzvload.report.styles.study_styles`): the
        colours, legend labels and order of the run's figures; without it the controllers are
        drawn in name order with matplotlib's default colours.

    Returns
    -------
    pathlib.Path
        The written file.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    label, k, off = axis_label(path)
    sel = red[(red["signal"] == signal) & (red["metric"] == metric)]
    if sel.empty:
        raise InputError("--signal", f"{signal}/{metric}", "a load and metric present in the results")
    b = binned(sel, path, bins)
    present = list(dict.fromkeys(sel["controller"]))
    order = [c for c in styles if c in present] + sorted(c for c in present if c not in styles) if styles else sorted(present)
    words = METRIC_WORDS.get(metric, metric)
    fig, ax = plt.subplots(figsize=(7.0, 4.2), dpi=110)
    for i, c in enumerate(order):
        g = sel[sel["controller"] == c]
        st = (styles or {}).get(c)
        color = st.color if st is not None else f"C{i % 10}"
        ax.plot((g[path] + off) * k, g["reduction"], ".", ms=3, alpha=0.35, color=color)
        bb = b[b["controller"] == c]
        ax.plot(bb["x"], bb["median"], "-", color=color, label=st.label if st is not None else str(c))
        ax.fill_between(bb["x"], bb["q25"], bb["q75"], color=color, alpha=0.15, lw=0)
        ax.plot(bb["x"], bb["worst"], "--", color=color, lw=0.8)
    ax.set_xlabel(label)
    ax.set_ylabel(f"reduction of the {words.split(' (')[0]} [%]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, ncol=2, loc="upper center", bbox_to_anchor=(0.5, -0.14), frameon=False)
    ax.set_title(f"{signal}: reduction of the {words} (Eq. 26)\n"
                 "dots: cases; line: median; band: inter-quartile range; dashed: worst case", fontsize=8)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, metadata={"Software": None}, bbox_inches="tight")
    plt.close(fig)
    return out


def write_report(df: pd.DataFrame, out_dir: str | Path, metrics: Sequence[str] | None = None, signals: Sequence[str] | None = None,
                 styles: Mapping[str, "Style"] | None = None) -> dict[str, Path]:
    """Write the robustness report: summary CSV and Markdown, binned CSV and plots.

    Parameters
    ----------
    df : pandas.DataFrame
        Result rows of a sweep.
    out_dir : str or pathlib.Path
        Directory to write into (created).
    metrics : sequence of str, optional
        Reduction metrics to report (default: :data:`REDUCTION_METRICS`).
    signals : sequence of str, optional
        Loads to plot (default: every signal).
    styles : mapping, optional
        The study's controller styles (see :func:`plot_vs_parameter`).

    Returns
    -------
    dict of str to pathlib.Path
        What was written (``summary_csv``, ``summary_md``, ``binned_csv``, one ``plot:...``
        entry per figure).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    red = reductions(df, [m for m in (metrics or REDUCTION_METRICS) if m in set(df["metric"])])
    summ = summary(red)
    n_unstable = len(unstable_cases(df))
    written: dict[str, Path] = {}
    p = out / "robustness_summary.csv"
    summ.to_csv(p, index=False, float_format="%.6g")
    written["summary_csv"] = p
    p = out / "robustness_summary.md"
    head = (
        f"# Robustness of the load reductions\n\n{df['point'].nunique()} sweep points, "
        f"{red['mass_case'].nunique()} mass cases; reduction [%] of each load (Eq. 26) against the "
        f"reference at the same point; worst = smallest reduction. Unstable cases (not simulated): {n_unstable}.\n\n"
    )
    p.write_text(head + summ.to_markdown(index=False, floatfmt=".2f") + "\n", encoding="utf-8")
    written["summary_md"] = p
    paths = [c for c in param_columns(red) if red[c].nunique() > 1]
    if paths:
        bins = pd.concat([binned(red, c, 10).assign(parameter=c) for c in paths], ignore_index=True)
        p = out / "robustness_binned.csv"
        bins.to_csv(p, index=False, float_format="%.6g")
        written["binned_csv"] = p
        combos = sorted(set(zip(red["signal"], red["metric"])))
        for path in paths:
            for s, m in combos:
                if signals is None or s in signals:
                    safe = "".join(ch if ch.isalnum() else "_" for ch in path).strip("_")
                    f = out / f"reduction_{s}_{m}_vs_{safe}.png"
                    written[f"plot:{s}:{m}:{path}"] = plot_vs_parameter(red, path, s, m, f, styles=styles)
    return written
