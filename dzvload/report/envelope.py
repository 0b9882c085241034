"""A study over flight points: the envelope's tables, claim C7 and its two figures.

A study with ``flight_points`` runs every mass case at every point; its results directory is
the reference point's (the first), as a one-point study writes it, plus:

- ``flight_points.csv``: each point's name, Mach, altitude, dynamic pressure and airspeed
  (from its plants' meta, as ``dzvload model build --flight-point`` writes them);
- ``flight_points/<name>/``: that point's Table A.2/A.3 files and ``modes.csv``;
- ``envelope_summary.csv`` / ``.md`` (:func:`summary_frame`): per reduction metric (Eq. 26
  of the peak and of Eq. 27), load and controller, the value at the reference point (mean
  over its mass cases), the mean over every (mass case, point), and the worst and best
  case with the mass case and point where it occurs;
- ``envelope_poles.csv`` (:func:`poles_frame`): the poles of the bare airframe and of the
  SAS/CAS loop of every mass case at every point (the data of the paper's Fig. 3a).

Claim C7 (:func:`claim_c7`), the paper's conclusion that the shaper's robustness "with respect
to flight envelope and aircraft configuration changes appears acceptable", in measurable form.
A controller's *envelope score* at a point is its reduction averaged over the study's loads
and the point's mass cases. C7 holds for a shaper when (a) at every point its score keeps at
least :data:`C7_KEEP` of its score at the reference point, for the peak (Table A.2) and the
total absorbed (Table A.3) reduction alike, and (b) its total absorbed score exceeds every
low-pass filter's at more than half the points; it partly holds when one of (a), (b) does,
and does not hold otherwise. A metric whose reference-point score is not positive cannot
be kept and is left out of (a), with a note.

Figures: ``envelope_poles`` (the poles of every plant, bare and in the loop, near the
origin: the flight-mechanics modes and the first wing modes) and ``envelope_map`` (each
controller's envelope scores on a Mach-altitude map).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from dzvload.report.tables import AVERAGE, FLIGHT_POINT

#: Share of its reference-point score a shaper keeps at every flight point for C7 (a).
C7_KEEP = 0.5
#: The envelope's files in a results directory (besides ``flight_points/<name>/``).
POINTS_CSV = "flight_points.csv"
SUMMARY = "envelope_summary"
POLES_CSV = "envelope_poles.csv"
#: Poles drawn by ``envelope_poles``: |s| at most this [rad/s].
POLE_RADIUS = 16.0


def points_frame(points):
    """``flight_points.csv``: one row per point (name, Mach, altitude [m], q [Pa], V [m/s]), in study order."""
    import pandas as pd

    rows = [{"flight_point": p.name, "mach": p.mach, "altitude_m": p.altitude_m,
             "dynamic_pressure_pa": p.dynamic_pressure_pa, "speed_m_s": p.speed_m_s} for p in points]
    return pd.DataFrame(rows, columns=["flight_point", "mach", "altitude_m", "dynamic_pressure_pa", "speed_m_s"])


def _case_rows(df, metric: str):
    """Rows of *metric* of single mass cases (no averages) at every point."""
    return df[(df["metric"] == metric) & (df["mass_case"] != AVERAGE)]


def summary_frame(df, metrics: Sequence[str], loads: Sequence[str], controllers: Sequence[str], reference_point: str):
    """The envelope summary: per metric, load and controller, over every (mass case, point).

    Parameters
    ----------
    df : pandas.DataFrame
        Tidy metrics with a ``flight_point`` column.
    metrics : sequence of str
        Reduction metrics [%], e.g. ``peak_total_reduction`` and ``absorbed_reduction``.
    loads, controllers : sequence of str
        Row order (the reference controller left out).
    reference_point : str
        The point whose mass-case average is the ``reference_point`` column.

    Returns
    -------
    pandas.DataFrame
        Columns ``metric, load, controller, reference_point, mean, worst, worst_mass_case,
        worst_point, best, best_mass_case, best_point`` [%]; the worst is the smallest
        reduction, ties to the first in the study's order.
    """
    import pandas as pd

    rows = []
    for metric in metrics:
        cases = _case_rows(df, metric)
        avg = df[(df["metric"] == metric) & (df["mass_case"] == AVERAGE) & (df[FLIGHT_POINT] == reference_point)]
        at_ref = {(r.controller, r.signal): float(r.value) for r in avg.itertuples(index=False)}
        for load in loads:
            for ctrl in controllers:
                sub = cases[(cases["controller"] == ctrl) & (cases["signal"] == load)]
                if not len(sub):
                    continue
                v = sub["value"].to_numpy(dtype=float)
                lo, hi = int(np.nanargmin(v)), int(np.nanargmax(v))
                rows.append({
                    "metric": metric, "load": load, "controller": ctrl,
                    "reference_point": at_ref.get((ctrl, load), float("nan")), "mean": float(np.nanmean(v)),
                    "worst": float(v[lo]), "worst_mass_case": str(sub["mass_case"].iloc[lo]),
                    "worst_point": str(sub[FLIGHT_POINT].iloc[lo]),
                    "best": float(v[hi]), "best_mass_case": str(sub["mass_case"].iloc[hi]),
                    "best_point": str(sub[FLIGHT_POINT].iloc[hi]),
                })
    return pd.DataFrame(rows, columns=["metric", "load", "controller", "reference_point", "mean", "worst",
                                       "worst_mass_case", "worst_point", "best", "best_mass_case", "best_point"])


def summary_markdown(summary, titles: Mapping[str, str], reference_point: str) -> str:
    """The envelope summary as Markdown: one table per metric (2 decimals, like the paper)."""
    from tabulate import tabulate

    out = []
    for metric, title in titles.items():
        sub = summary[summary["metric"] == metric]
        if not len(sub):
            continue
        rows = [[f"{r.load} - {r.controller}", r.reference_point, r.mean, r.worst,
                 f"MC {r.worst_mass_case} at {r.worst_point}", r.best, f"MC {r.best_mass_case} at {r.best_point}"]
                for r in sub.itertuples(index=False)]
        out += [f"### {title}", "", tabulate(rows, headers=["Load - controller", f"{reference_point} (mean)",
                                                             "envelope mean", "worst", "worst at", "best", "best at"],
                                            tablefmt="github", floatfmt=".2f", numalign="right"), ""]
    return "\n".join(out)


def scores(df, metric: str, loads: Sequence[str], controllers: Sequence[str], points: Sequence[str]) -> dict:
    """``{(controller, point): score}``: the reduction *metric* averaged over *loads* and the
    point's mass cases (the envelope score of C7 and of ``envelope_map``) [%]."""
    cases = _case_rows(df, metric)
    cases = cases[cases["signal"].isin(list(loads))]
    got = cases.groupby(["controller", FLIGHT_POINT], sort=False)["value"].mean()
    return {(c, p): float(got.get((c, p), float("nan"))) for c in controllers for p in points}


def _verdict(a: bool, b: bool) -> str:
    return "holds" if a and b else ("partly holds" if a or b else "does not hold")


def claim_c7(df, *, metrics: Mapping[str, str], loads: Sequence[str], points: Sequence[str],
             shapers: Sequence[str], lowpass: Sequence[str]) -> list[str]:
    """C7's lines for report.md (rule in the module docstring), each with its numbers.

    Parameters
    ----------
    metrics : mapping
        ``{metric: name in words}``: the Table A.2 metric first, ``absorbed_reduction`` last.
    points : sequence of str
        The study's flight points, the reference first.
    shapers, lowpass : sequence of str
        Controller labels in the shaper and the low-pass filter roles.
    """
    if not shapers or len(points) < 2:
        return ["- **C7**: not evaluated (needs a shaper and at least two flight points)."]
    ref = points[0]
    absorbed = list(metrics)[-1]
    score = {m: scores(df, m, loads, list(shapers) + list(lowpass), points) for m in metrics}
    out = []
    for s in shapers:
        keep_ok, parts, notes = True, [], []
        for m, words in metrics.items():
            r = score[m][(s, ref)]
            if not r > 0:
                notes.append(f"{words}: {r:.2f} % at {ref}, nothing to keep")
                continue
            ratio = {p: score[m][(s, p)] / r for p in points}
            worst = min(points, key=lambda p: (ratio[p], points.index(p)))
            keep_ok &= ratio[worst] >= C7_KEEP
            parts.append(f"{words} {r:.2f} % at {ref}, worst {score[m][(s, worst)]:.2f} % at {worst} "
                         f"({100 * ratio[worst]:.0f} %)")
        if not parts:
            keep_ok = False
        if lowpass:
            best_lp = {p: max(score[absorbed][(c, p)] for c in lowpass) for p in points}
            wins = [p for p in points if score[absorbed][(s, p)] > best_lp[p]]
            beat_ok = len(wins) > len(points) / 2
            lost = [p for p in points if p not in wins]
            beat = (f"beats the low-pass filters on the total absorbed score at {len(wins)} of {len(points)} points"
                    + (f" (not at {', '.join(lost[:6])}{' ...' if len(lost) > 6 else ''})" if lost else ""))
        else:
            beat_ok, beat = False, "no low-pass filter to compare with"
        text = (f"- **C7** ({s} keeps its load reductions over the flight envelope: at every point at least "
                f"{100 * C7_KEEP:.0f} % of its {ref} score, and beats the low-pass filters at most points): "
                f"**{_verdict(keep_ok, beat_ok)}** - " + "; ".join(parts + notes) + f"; {beat}.")
        out.append(text)
    return out


def poles_frame(envelope):
    """``envelope_poles.csv``: every pole of the bare airframe (``open``) and of the loop
    (``loop``, no actuator limit active) of each mass case at each point, upper half-plane
    and real axis, sorted by imaginary then real part [1/s, rad/s]."""
    import pandas as pd

    rows = []
    for p in envelope:
        for mc in p.mass_cases:
            for loop, mat in (("open", np.asarray(mc.plant.A, dtype=float)), ("loop", mc.loop.linear_matrices()[0])):
                lam = np.linalg.eigvals(mat)
                lam = lam[lam.imag >= -1e-9]
                lam = lam[np.lexsort((lam.real, np.round(np.abs(lam.imag), 9)))]
                rows += [{"mass_case": mc.id, FLIGHT_POINT: p.flight_point.name, "loop": loop,
                          "real": float(z.real), "imag": float(abs(z.imag))} for z in lam]
    return pd.DataFrame(rows, columns=["mass_case", FLIGHT_POINT, "loop", "real", "imag"])


def unstable_words(poles) -> str:
    """One sentence on the bare airframe's and the loop's unstable poles over the envelope."""
    out = []
    for loop, name in (("open", "bare airframe"), ("loop", "loop")):
        sub = poles[poles["loop"] == loop]
        worst = sub.groupby(["mass_case", FLIGHT_POINT], sort=False)["real"].max()
        n_bad = int((worst > 0).sum())
        text = f"{name}: {n_bad} of {len(worst)} (mass case, point) plants unstable"
        if n_bad:
            (mc, pt) = worst.idxmax()
            text += f", the largest real part {worst.max():.3g} 1/s (mass case {mc} at {pt})"
        out.append(text)
    return "; ".join(out) + "."


def envelope_section(summary_md: str, c7: Sequence[str], points, poles, reference_point: str) -> list[str]:
    """The report.md section of a study over flight points."""
    from tabulate import tabulate

    table = tabulate([[p.name, _num(p.mach, ".3f"), _num(None if p.altitude_m is None else p.altitude_m / 1e3, ".2f"),
                       _num(p.dynamic_pressure_pa, ".0f"), _num(p.speed_m_s, ".1f")] for p in points],
                     headers=["flight point", "Mach", "altitude [km]", "q [Pa]", "V [m/s]"], tablefmt="github",
                     disable_numparse=True)
    return [
        "## Over the flight envelope", "",
        f"Every mass case at {len(points)} flight points; the tables above are the reference point `{reference_point}`'s, "
        "each point's are in `flight_points/<name>/`, every value in `metrics.csv` (column `flight_point`).", "",
        table, "",
        "Poles (`envelope_poles.csv`, Fig. 3a): " + unstable_words(poles), "",
        "C7 rule: a controller's envelope score at a point is its reduction averaged over the loads and the point's "
        f"mass cases; C7 holds when the shaper keeps at least {100 * C7_KEEP:.0f} % of its reference-point score at every "
        "point (peak and total absorbed) and beats the low-pass filters' total absorbed score at more than half the points, "
        "partly holds when one of the two is true.", "",
        *c7, "",
        "Worst and best case of every reduction over the mass cases and flight points (`envelope_summary.csv`):", "",
        summary_md,
    ]


def _num(v, fmt: str) -> str:
    return "-" if v is None or not math.isfinite(v) else format(v, fmt)


# --------------------------------------------------------------------------- figures


def read_envelope(root: Path):
    """``(points, poles)`` frames of a results directory of a study over flight points, or None."""
    import pandas as pd

    p, q = Path(root) / POINTS_CSV, Path(root) / POLES_CSV
    if not p.is_file() or not q.is_file():
        return None
    return pd.read_csv(p, dtype={"flight_point": str}), pd.read_csv(q, dtype={"mass_case": str, FLIGHT_POINT: str})


def plot_poles(poles, colours: Mapping[str, str]):
    """Fig. 3a: the poles near the origin of every plant, bare (left) and in the loop (right).

    One colour per mass case (*colours*); every flight point drawn; |s| <= :data:`POLE_RADIUS`.
    """
    from dzvload.report.figures import new_figure
    from dzvload.report.styles import mass_case_label

    fig = new_figure(8.6, 3.9)
    axes = fig.subplots(1, 2, sharey=True)
    for ax, (loop, title) in zip(axes, (("open", "bare airframe"), ("loop", "with the SAS/CAS loop"))):
        sub = poles[(poles["loop"] == loop) & (np.hypot(poles["real"], poles["imag"]) <= POLE_RADIUS)]
        for mc, colour in colours.items():
            here = sub[sub["mass_case"] == mc]
            ax.scatter(here["real"], here["imag"], s=12, marker="x" if loop == "open" else "o",
                       facecolors=colour if loop == "open" else "none", edgecolors=colour, linewidths=0.9,
                       label=mass_case_label(mc))
        ax.axvline(0.0, color="k", lw=0.8)
        ax.set_xlabel("real part [1/s]")
        ax.set_title(title, loc="left")
    axes[0].set_ylabel("imaginary part [rad/s]")
    axes[0].set_ylim(-0.3, POLE_RADIUS)
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], ls="none", marker="s", color=c, markersize=5) for c in colours.values()]
    fig.legend(handles, [mass_case_label(mc) for mc in colours], loc="outside right upper", frameon=False)
    n_pts = poles[FLIGHT_POINT].nunique()
    fig.suptitle(f"Poles of every mass case at {n_pts} flight points (|s| <= {POLE_RADIUS:g} rad/s; cf. paper Fig. 3a)")
    return fig


def plot_map(values: Mapping[str, Mapping[tuple[str, str], float]], points, controllers: Sequence[str],
             titles: Mapping[str, str]):
    """Each controller's envelope score on a Mach-altitude map: one row per metric.

    Parameters
    ----------
    values : mapping
        ``{metric: {(controller, point): score [%]}}`` (:func:`scores`).
    points : pandas.DataFrame
        ``flight_points.csv`` (Mach and altitude of every point).
    controllers : sequence of str
        The feed-forward controllers (columns).
    titles : mapping
        ``{metric: row title}``.
    """
    from dzvload.report.figures import new_figure

    metrics = [m for m in titles if m in values]
    n_c = len(controllers)
    fig = new_figure(min(2.1 * n_c + 1.2, 15.0), 2.3 * len(metrics) + 0.6)
    axes = np.atleast_2d(fig.subplots(len(metrics), n_c, sharex=True, sharey=True, squeeze=False))
    mach = points["mach"].to_numpy(dtype=float)
    alt = points["altitude_m"].to_numpy(dtype=float) / 1e3
    names = list(points["flight_point"])
    for i, m in enumerate(metrics):
        v = np.array([[values[m].get((c, p), np.nan) for p in names] for c in controllers])
        lim = float(np.nanmax(np.abs(v))) if np.isfinite(v).any() else 1.0
        for j, c in enumerate(controllers):
            ax = axes[i, j]
            sc = ax.scatter(mach, alt, c=v[j], cmap="RdYlGn", vmin=-lim, vmax=lim, s=260, marker="s",
                            edgecolors=["k"] + ["0.3"] * (len(names) - 1), linewidths=[1.6] + [0.5] * (len(names) - 1))
            for k, (x, y, val) in enumerate(zip(mach, alt, v[j])):
                text = "-" if not np.isfinite(val) else f"{val:.1f}"
                if k == 0:      # the reference point: its value above its square (it may sit on another point)
                    ax.annotate(text, (x, y), xytext=(0, 9), textcoords="offset points", ha="center", va="bottom",
                                fontsize=6.5, fontweight="bold")
                else:
                    ax.annotate(text, (x, y), ha="center", va="center", fontsize=6.5)
            if i == 0:
                ax.set_title(c, loc="left")
            if i == len(metrics) - 1:
                ax.set_xlabel("Mach")
            if j == 0:
                ax.set_ylabel(f"{titles[m]}\naltitude [km]")
        fig.colorbar(sc, ax=list(axes[i]), label="reduction [%]", shrink=0.9)
    dx = max(float(np.ptp(mach)) * 0.12, 0.01)
    dy = max(float(np.ptp(alt)) * 0.18, 0.4)
    axes[0, 0].set_xlim(mach.min() - dx, mach.max() + dx)
    axes[0, 0].set_ylim(alt.min() - dy, alt.max() + dy)
    fig.suptitle("Envelope score of each controller: reduction averaged over the loads and mass cases at each flight point "
                 f"(thick edge, value above: the reference point {names[0]})")
    return fig
