"""``report.html``: one self-contained page (figures as base64 PNG, inline CSS, no network).

Order of the page: the verdict (which controller reduces which wing-root load most, per
mass case and on average, from ``metrics.csv``), the Tables A.2/A.3 equivalents
(``peak_reduction.csv``, ``absorbed_reduction.csv``), the figures, the claims check (the
section of ``report.md`` that the runner wrote), the study's inputs (a readable summary
of ``study_resolved.json`` and the verbatim ``study.yaml``) and the manifest. Everything
is read from the results directory; nothing is recomputed except the ranking of the
reductions. The bytes depend only on the results (no date, no path of the machine).
"""

from __future__ import annotations

import base64
import html
import json
from pathlib import Path
from typing import Any, Mapping, Sequence

from dzvload.report.tables import peak_metric as peak_metric_of

LOADS = ("Fx", "Fy", "Fz", "Mx", "My", "Mz")
_LOAD_HTML = {"Fx": "F<sub>x</sub>", "Fy": "F<sub>y</sub>", "Fz": "F<sub>z</sub>",
              "Mx": "M<sub>x</sub>", "My": "M<sub>y</sub>", "Mz": "M<sub>z</sub>"}
_LOAD_MEANING = {"Fx": "shear force along x", "Fy": "shear force along y", "Fz": "shear force along z",
                 "Mx": "bending moment", "My": "torsional moment", "Mz": "moment about z"}
_AVERAGE = "average"
#: Sections of report.md shown in full after the claims (heading -> anchor).
_SHOWN = {"Beside the paper": "paper", "Aircraft": "aircraft"}

_CSS = """
body{font-family:DejaVu Sans,Helvetica,Arial,sans-serif;max-width:1100px;margin:1.5em auto;padding:0 1em;
color:#222;line-height:1.45;font-size:15px}
h1{font-size:1.6em;margin-bottom:.2em}h2{border-bottom:2px solid #ddd;padding-bottom:.2em;margin-top:1.8em}
h3{margin-top:1.3em}
table{border-collapse:collapse;margin:.6em 0 1em 0;font-size:.9em}
th,td{border:1px solid #ccc;padding:.25em .55em;text-align:right}th{background:#f3f3f3}
td.l,th.l{text-align:left}
.neg{color:#b00020}.best{font-weight:bold;background:#fff6d6}
.chip{display:inline-block;width:.8em;height:.8em;border-radius:2px;margin-right:.35em;vertical-align:-1px}
figure{margin:1.2em 0;border:1px solid #e4e4e4;padding:.6em;background:#fff}
figure img{max-width:100%;height:auto;display:block;margin:0 auto}
figcaption{font-size:.9em;color:#444;margin-top:.4em}
pre{background:#f7f7f7;border:1px solid #e2e2e2;padding:.7em;overflow-x:auto;font-size:.85em}
.note{color:#555;font-size:.92em}.verdict li{margin:.25em 0}
nav a{margin-right:1em}
"""


# --------------------------------------------------------------------------- small helpers
def _e(text: Any) -> str:
    return html.escape(str(text), quote=True)


def _read_text(path: Path) -> str | None:
    return path.read_text(encoding="utf-8") if path.is_file() else None


def _fmt(v: float, digits: int = 2) -> str:
    if v != v:  # NaN
        return "–"
    return f"{v:.{digits}f}"


def _mc_label(mc: str) -> str:
    return f"MC {mc}" if str(mc).isdigit() else str(mc)


def _chip(color: str | None) -> str:
    return f'<span class="chip" style="background:{_e(color)}"></span>' if color else ""


def markdown_to_html(text: str) -> str:
    """Render Markdown (CommonMark + tables) with raw HTML escaped, not passed through."""
    from markdown_it import MarkdownIt

    md = MarkdownIt("commonmark", {"html": False}).enable("table")
    return md.render(text)


def markdown_sections(text: str) -> list[tuple[str, str]]:
    """Split Markdown into ``(heading, body)`` at its level-2 headings (``## ...``).

    Text before the first level-2 heading is returned with the heading ``""``.
    """
    out: list[tuple[str, list[str]]] = [("", [])]
    fence = False
    for line in text.splitlines():
        if line.lstrip().startswith("```"):
            fence = not fence
        if not fence and line.startswith("## "):
            out.append((line[3:].strip(), []))
        else:
            out[-1][1].append(line)
    return [(h, "\n".join(b).strip("\n")) for h, b in out]


# --------------------------------------------------------------------------- verdict
def _metric_values(df, metric: str) -> dict[tuple[str, str, str], float]:
    """``{(mass_case, controller, load): value}`` of one metric, wing-root loads only."""
    sub = df[(df["metric"] == metric) & df["signal"].isin(LOADS)]
    return {(str(r.mass_case), str(r.controller), str(r.signal)): float(r.value) for r in sub.itertuples(index=False)}


def rank_reductions(values: Mapping[tuple[str, str, str], float], mass_cases: Sequence[str],
                    controllers: Sequence[str], loads: Sequence[str] = LOADS) -> dict[tuple[str, str], tuple[str, float]]:
    """The controller with the largest reduction per (mass case or ``average``, load).

    Parameters
    ----------
    values : mapping
        ``{(mass_case, controller, load): reduction [%]}``.
    mass_cases : sequence of str
        Mass cases to rank (``average`` may be among them).
    controllers : sequence of str
        Candidate controllers (the reference excluded), in study order; ties go to the
        first.
    loads : sequence of str
        Loads to rank.

    Returns
    -------
    dict
        ``{(mass_case, load): (controller, reduction [%])}`` where any value exists.
    """
    out: dict[tuple[str, str], tuple[str, float]] = {}
    for mc in mass_cases:
        for load in loads:
            cand = [(c, values[(mc, c, load)]) for c in controllers
                    if (mc, c, load) in values and values[(mc, c, load)] == values[(mc, c, load)]]
            if cand:
                best = max(cand, key=lambda cv: cv[1])  # first maximum in study order
                out[(mc, load)] = best
    return out


def _verdict_sentences(best_avg: Mapping[str, tuple[str, float]], what: str) -> str:
    """One list item: which controller has the largest average reduction of which loads."""
    by_ctrl: dict[str, list[str]] = {}
    for load, (c, v) in best_avg.items():
        by_ctrl.setdefault(c, []).append(f"{_LOAD_HTML[load]} ({_fmt(v, 1)} %)")
    parts = [f"<b>{_e(c)}</b> on {len(ls)} of {len(best_avg)}: " + ", ".join(ls)
             for c, ls in sorted(by_ctrl.items(), key=lambda kv: -len(kv[1]))]
    return f"<li><b>{_e(what)}</b>, largest average reduction: " + "; ".join(parts) + ".</li>"


def _verdict_table(best: Mapping[tuple[str, str], tuple[str, float]], mass_cases: Sequence[str],
                   colors: Mapping[str, str], loads: Sequence[str]) -> str:
    cols = list(mass_cases)
    head = "".join(f"<th>{_e('Average' if mc == _AVERAGE else _mc_label(mc))}</th>" for mc in cols)
    rows = []
    for load in loads:
        cells = []
        for mc in cols:
            if (mc, load) in best:
                c, v = best[(mc, load)]
                cls = ' class="l neg"' if v < 0 else ' class="l"'
                cells.append(f"<td{cls}>{_chip(colors.get(c))}{_e(c)} {_fmt(v, 1)}</td>")
            else:
                cells.append('<td class="l">–</td>')
        rows.append(f'<tr><th class="l">{_LOAD_HTML.get(load, _e(load))}</th>{"".join(cells)}</tr>')
    return f'<table><tr><th class="l">load</th>{head}</tr>{"".join(rows)}</table>'


def _increases(values: Mapping[tuple[str, str, str], float], controllers: Sequence[str], what: str) -> list[str]:
    """One sentence per controller that increases a load on some mass case (negative reduction)."""
    out = []
    for c in controllers:
        parts, worst = [], None
        for load in LOADS:
            bad = [(mc, v) for (mc, cc, ld), v in values.items() if cc == c and ld == load and mc != _AVERAGE and v < 0]
            if bad:
                parts.append(f"{_LOAD_HTML[load]} ({', '.join(_mc_label(mc) for mc, _ in bad)})")
                low = min(bad, key=lambda mv: mv[1])
                if worst is None or low[1] < worst[2]:
                    worst = (load, low[0], low[1])
        if parts:
            out.append(f"{_e(c)} increases the {_e(what)} of " + ", ".join(parts)
                       + f"; worst {_fmt(worst[2], 2)} % ({_LOAD_HTML[worst[0]]}, {_mc_label(worst[1])})")
    return out


def _with_average(values: dict, mass_cases: Sequence[str], controllers: Sequence[str]) -> dict:
    """Add ``average`` rows (mean over the mass cases, as the paper's Average column) when missing."""
    if any(k[0] == _AVERAGE for k in values):
        return values
    out = dict(values)
    for c in controllers:
        for load in LOADS:
            vs = [values[(mc, c, load)] for mc in mass_cases if (mc, c, load) in values]
            if vs:
                out[(_AVERAGE, c, load)] = sum(vs) / len(vs)
    return out


def mean_reduction(values: Mapping[tuple[str, str, str], float], controller: str) -> float:
    """Mean over the loads of a controller's ``average`` (over mass cases) reduction [%]; NaN if none."""
    vs = [v for (mc, cc, _ld), v in values.items() if cc == controller and mc == _AVERAGE and v == v]
    return sum(vs) / len(vs) if vs else float("nan")


def _ranking_table(tables: Mapping[str, dict], titles: Mapping[str, str], controllers: Sequence[str],
                   colors: Mapping[str, str], first: str) -> str:
    """Controllers sorted by their mean (over loads and mass cases) reduction of the *first* metric."""
    def mean(metric: str, c: str) -> float:
        return mean_reduction(tables[metric], c)

    def worst(c: str) -> float:
        vs = [v for m in tables.values() for (mc, cc, _ld), v in m.items() if cc == c and mc != _AVERAGE and v == v]
        return min(vs) if vs else float("nan")

    order = sorted(controllers, key=lambda c: -mean(first, c) if mean(first, c) == mean(first, c) else 0.0)
    metrics = list(tables)
    best = {m: max(controllers, key=lambda c: mean(m, c) if mean(m, c) == mean(m, c) else -1e300) for m in metrics}
    head = "".join(f"<th>{_e(titles[m])}</th>" for m in metrics) + "<th>worst single case</th>"
    rows = []
    for c in order:
        cells = []
        for m in metrics:
            v = mean(m, c)
            cls = ["best"] if best[m] == c else []
            if v < 0:
                cls.append("neg")
            attr = f' class="{" ".join(cls)}"' if cls else ""
            cells.append(f"<td{attr}>{_fmt(v)}</td>")
        w = worst(c)
        cells.append(f'<td{" class=neg" if w < 0 else ""}>{_fmt(w)}</td>')
        rows.append(f'<tr><th class="l">{_chip(colors.get(c))}{_e(c)}</th>{"".join(cells)}</tr>')
    return (f'<table><tr><th class="l">controller</th>{head}</tr>{"".join(rows)}</table>'
            '<p class="note">Mean reduction [%] over the loads and mass cases (the mean of the tables\' Average '
            "columns); bold: the largest. Worst single case: the smallest reduction of the controller over every "
            "load, mass case and measure (negative: it increases a load there).</p>")


def verdict_html(df, mass_cases: Sequence[str], controllers: Sequence[str], colors: Mapping[str, str],
                 peak_metric: str = "peak_reduction") -> str:
    """The verdict section from the tidy metrics (peak, total absorbed and, if present, DEL reductions).

    Parameters
    ----------
    df : pandas.DataFrame
        Tidy ``metrics.csv``.
    mass_cases : sequence of str
        Mass cases in study order (``average`` excluded).
    controllers : sequence of str
        Feed-forward controllers in study order (reference excluded).
    colors : mapping
        ``{controller: colour}`` of the figures.
    peak_metric : str
        The metric of Table A.2: ``peak_reduction`` (incremental loads) or
        ``peak_total_reduction`` (static 1 g load added).
    """
    peak_title = ("Peak of the total load (static 1 g + increment; Eq. 26, Table A.2)"
                  if peak_metric == "peak_total_reduction" else "Peak load (Eq. 26, Table A.2)")
    what = {peak_metric: (peak_title, "peak", "peak"),
            "absorbed_reduction": ("Total absorbed load (Eq. 27, Table A.3)", "total absorbed", "total absorbed load"),
            "del_reduction": ("Damage-equivalent load (rainflow, fatigue)", "DEL", "damage-equivalent load")}
    tables: dict[str, dict] = {}
    for metric in what:
        values = _metric_values(df, metric)
        if values:
            tables[metric] = _with_average(values, mass_cases, controllers)
    if not tables:
        return '<p class="note">metrics.csv has no reduction rows: no verdict.</p>'
    lead = []
    for metric, values in tables.items():
        means = {c: mean_reduction(values, c) for c in controllers}
        means = {c: v for c, v in means.items() if v == v}
        if means:
            c = max(means, key=lambda k: means[k])
            lead.append(f"{_e(what[metric][2])}: {_chip(colors.get(c))}<b>{_e(c)}</b> ({_fmt(means[c], 1)} %)")
    n_loads = len({k[2] for v in tables.values() for k in v})
    out = [f"<p><b>Largest average reduction</b> (mean over the {n_loads} loads and the {len(mass_cases)} mass "
           "cases) &mdash; " + "; ".join(lead) + ".</p>",
           "<h3>Ranking of the feed-forward elements</h3>",
           _ranking_table(tables, {m: what[m][1] for m in tables}, controllers, colors, next(iter(tables))),
           '<ul class="verdict">']
    detail = []
    for metric, values in tables.items():
        title, _short, noun = what[metric]
        cols = list(mass_cases) + [_AVERAGE]
        loads = [ld for ld in LOADS if any(k[2] == ld for k in values)]
        best = rank_reductions(values, cols, controllers, loads)
        best_avg = {ld: best[(_AVERAGE, ld)] for ld in loads if (_AVERAGE, ld) in best}
        if best_avg:
            out.append(_verdict_sentences(best_avg, title))
        for sentence in _increases(values, controllers, noun):
            out.append(f'<li class="neg">{sentence}.</li>')
        detail.append(f"<h3>{_e(title)}: the largest reduction per mass case [%]</h3>"
                      + _verdict_table(best, cols, colors, loads))
    out.append("</ul>")
    return "\n".join(out + detail)


# --------------------------------------------------------------------------- paper tables
def reduction_table_html(path: Path) -> str:
    """A Table A.2/A.3 CSV (``load - controller`` rows, mass-case columns, ``Average``) as HTML.

    The best value of each load and column is bold; negative reductions are red.
    """
    import pandas as pd

    table = pd.read_csv(path, index_col=0)
    cols = list(table.columns)
    groups: dict[str, list[str]] = {}
    for idx in table.index:
        groups.setdefault(str(idx).split(" - ")[0], []).append(idx)
    best = {}
    for load, idxs in groups.items():
        for col in cols:
            vals = table.loc[idxs, col].astype(float)
            if vals.notna().any():
                best[(load, col)] = vals.idxmax()
    head = "".join(f"<th>{_e('Average' if str(c) == 'Average' else _mc_label(str(c)))}</th>" for c in cols)
    rows = []
    for idx in table.index:
        load, _, ctrl = str(idx).partition(" - ")
        cells = []
        for col in cols:
            v = float(table.at[idx, col])
            cls = []
            if best.get((load, col)) == idx:
                cls.append("best")
            if v < 0:
                cls.append("neg")
            c = f' class="{" ".join(cls)}"' if cls else ""
            cells.append(f"<td{c}>{_fmt(v)}</td>")
        rows.append(f'<tr><th class="l">{_LOAD_HTML.get(load, _e(load))} – {_e(ctrl)}</th>{"".join(cells)}</tr>')
    return f'<table><tr><th class="l">load – controller</th>{head}</tr>{"".join(rows)}</table>'


# --------------------------------------------------------------------------- inputs
def _describe_maneuver(m: Mapping[str, Any]) -> str:
    typ = m.get("type", "?")
    keys = ", ".join(f"{_e(k)} = {_e(v)}" for k, v in m.items() if k != "type")
    return f"{_e(typ)} ({keys})" if keys else _e(typ)


def _modes_text(root: Path) -> dict[str, str]:
    """``{mass case: "6.52 (ζ 0.152), 18.19 (ζ 0.095), ..."}``: lightly damped closed-loop modes from modes.csv."""
    path = root / "modes.csv"
    out: dict[str, list[str]] = {}
    if not path.is_file():
        return {}
    import csv

    with path.open(encoding="utf-8", newline="") as f:
        for row in csv.DictReader(f):
            try:
                w, z = float(row["omega_rad_s"]), float(row["zeta"])
            except (KeyError, ValueError):
                continue
            if z < 0.3 and w >= 2.0:
                out.setdefault(str(row.get("mass_case")), []).append(f"{w:.2f} (ζ {z:.3f})")
    return {k: ", ".join(v[:4]) + (", …" if len(v) > 4 else "") for k, v in out.items()}


def inputs_html(resolved: Mapping[str, Any], describe, root: Path | None = None,
                mass_cases: Sequence[str] = ()) -> str:
    """A readable summary of the study from ``study_resolved.json`` (whatever keys it has).

    With *root*, the elastic modes of each mass case (``modes.csv``) are listed too.
    """
    study = resolved.get("study", resolved) if isinstance(resolved, Mapping) else {}
    if not isinstance(study, Mapping) or not study:
        return '<p class="note">study_resolved.json is missing: see the verbatim study below.</p>'
    rows = []

    def row(k: str, v: str) -> None:
        rows.append(f'<tr><th class="l">{_e(k)}</th><td class="l">{v}</td></tr>')

    if study.get("name"):
        row("study", _e(study["name"]))
    if study.get("description"):
        row("description", _e(study["description"]))
    ac = study.get("aircraft")
    if isinstance(ac, Mapping):
        row("aircraft", _e(ac.get("builtin") or Path(str(ac.get("file", "?"))).name))
    mcs = study.get("mass_cases")
    if isinstance(mcs, list) and mcs:
        txt = ", ".join(
            f"{_e(m.get('id'))}" + (f" (fuel {100 * float(m['fuel_fraction']):.0f} %)" if m.get("fuel_fraction") is not None else "")
            for m in mcs if isinstance(m, Mapping))
        row("mass cases", txt)
    elif mass_cases:
        row("mass cases", _e(", ".join(mass_cases)) + " (all of the model's; not listed in the study)")
    modes = _modes_text(root) if root is not None else {}
    if modes:
        row("elastic modes (closed loop, modes.csv)",
            "<br>".join(f"{_e(_mc_label(mc))}: {_e(txt)} rad/s" for mc, txt in modes.items()))
    ctrls = study.get("controllers")
    if isinstance(ctrls, list):
        row("controllers", "<br>".join(_e(describe(str(c.get("label", "?")), c)) for c in ctrls if isinstance(c, Mapping)))
    loop = study.get("loop")
    if isinstance(loop, Mapping):
        row("feedback loop", _e(str(loop.get("type", "?")).upper()) + " (Fig. 6b); feed-forward element ahead of it")
    act = (study.get("actuator") or {}).get("elevator") if isinstance(study.get("actuator"), Mapping) else None
    if isinstance(act, Mapping):
        row("elevator actuator", _e(f"rate limit ±{act.get('rate_limit_deg_s')} deg/s, position {act.get('min_deg')} … "
                                    f"{act.get('max_deg')} deg, time constant {act.get('tau_s')} s"))
    man = study.get("maneuver")
    if isinstance(man, Mapping):
        row("manoeuvre", _describe_maneuver(man))
    sim = study.get("simulation")
    if isinstance(sim, Mapping):
        row("simulation", _e(f"{sim.get('duration_s')} s, step {sim.get('dt_s')} s"))
    met = study.get("metrics")
    if isinstance(met, Mapping) and met.get("peak"):
        row("peak of", _e(f"{met.get('peak')} load (Table A.2)"))
    return f"<table>{''.join(rows)}</table>"


# --------------------------------------------------------------------------- page
def build_report_html(root: Path, drawn: Sequence[Any], skipped: Mapping[str, str],
                      colors: Mapping[str, str], reference: str, describe,
                      left_out: Mapping[str, str] | None = None) -> str:
    """The HTML text of report.html (see the module docstring).

    Parameters
    ----------
    root : Path
        Results directory.
    drawn : sequence
        Drawn figures (objects with ``name``, ``stem``, ``caption``, ``png``).
    skipped : mapping
        ``{figure name: reason}`` of figures that could not be drawn.
    colors : mapping
        ``{controller: colour}``.
    reference : str
        The SAS-only controller.
    describe : callable
        ``describe(label, description) -> legend text`` (from the plots module).
    left_out : mapping, optional
        ``{figure name: caption}`` of figures the study does not draw (``report.figures``).
    """
    from dzvload.report.tables import read_metrics_csv, reference_rows

    resolved = json.loads(_read_text(root / "study_resolved.json") or "{}")
    manifest_text = _read_text(root / "manifest.json")
    report_md = _read_text(root / "report.md") or ""
    study_yaml = _read_text(root / "study.yaml") or ""
    study = resolved.get("study", resolved) if isinstance(resolved, dict) else {}
    title = (study.get("report") or {}).get("title") if isinstance(study.get("report"), dict) else None
    title = title or study.get("name") or root.name

    metrics_path = root / "metrics.csv"
    df = reference_rows(read_metrics_csv(metrics_path)) if metrics_path.is_file() else None
    mass_cases, controllers = [], []
    if df is not None:
        for mc in df["mass_case"]:
            if mc != _AVERAGE and mc not in mass_cases:
                mass_cases.append(mc)
        for c in df["controller"]:
            if c != reference and c not in controllers and c in colors:
                controllers.append(c)
        if not controllers:
            controllers = [c for c in dict.fromkeys(df["controller"]) if c != reference]

    out = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        '<meta name="viewport" content="width=device-width, initial-scale=1">',
        f"<title>{_e(title)} – dzvload report</title>",
        f"<style>{_CSS}</style></head><body>",
        f"<h1>{_e(title)}</h1>",
    ]
    if study.get("description"):
        out.append(f"<p>{_e(study['description'])}</p>")
    out.append('<p class="note">Feed-forward elements (input shapers, structural filters) ahead of the SAS/CAS loop of '
               "a flexible aircraft, compared on the wing-root forces F<sub>x</sub>, F<sub>y</sub>, F<sub>z</sub> and "
               "moments M<sub>x</sub> (bending), M<sub>y</sub> (torsion), M<sub>z</sub> after a pilot manoeuvre, with a "
               f"rate- and position-limited elevator. Reductions are in per cent against the reference "
               f"<b>{_e(reference)}</b> (SAS only, no feed-forward): positive = the element lowers the load.</p>")
    present = {h for h, _ in markdown_sections(report_md)}
    extra = "".join(f'<a href="#{a}">{h.split()[-1].capitalize()}</a>' for h, a in _SHOWN.items() if h in present)
    out.append('<nav><a href="#verdict">Verdict</a><a href="#tables">Tables</a><a href="#figures">Figures</a>'
               f'<a href="#claims">Claims</a>{extra}<a href="#inputs">Inputs</a><a href="#manifest">Manifest</a></nav>')

    basis = study["metrics"].get("peak") if isinstance(study.get("metrics"), dict) else None
    peak_metric = peak_metric_of(basis)

    # verdict
    out.append('<h2 id="verdict">Verdict</h2>')
    if df is None:
        out.append('<p class="note">metrics.csv is missing: no verdict.</p>')
    else:
        legend = " ".join(f"{_chip(colors.get(c))}{_e(c)}" for c in controllers)
        out.append(f'<p class="note">Controllers: {legend}. '
                   f"Mass cases: {', '.join(_e(m) for m in mass_cases)}.</p>")
        out.append(verdict_html(df, mass_cases, controllers, colors, peak_metric))

    # tables
    out.append('<h2 id="tables">Reduction tables (the paper\'s Tables A.2 and A.3)</h2>')
    peak_caption = "Table A.2 equivalent: reduction of the peak load, Eq. 26 [%]"
    if basis == "total":
        peak_caption = "Table A.2 equivalent: reduction of the peak total load (static 1 g load added), Eq. 26 [%]"
    for fname, caption in ((f"{peak_metric}.csv", peak_caption),
                           ("absorbed_reduction.csv", "Table A.3 equivalent: reduction of the total absorbed load, "
                                                      "Eq. 27 [%]")):
        path = root / fname
        out.append(f"<h3>{_e(caption)}</h3>")
        out.append(reduction_table_html(path) if path.is_file() else f'<p class="note">{_e(fname)} is missing.</p>')
    out.append('<p class="note">Bold: the largest reduction of each load and mass case. Red: the element increases '
               "the load.</p>")

    # figures
    out.append('<h2 id="figures">Figures</h2>')
    for i, d in enumerate(drawn, start=1):
        b64 = base64.b64encode(d.png).decode("ascii")
        out.append(f'<figure id="fig-{_e(d.stem)}"><img alt="{_e(d.caption)}" src="data:image/png;base64,{b64}">'
                   f"<figcaption>Figure {i}. {_e(d.caption)}</figcaption></figure>")
    for name, reason in skipped.items():
        out.append(f'<p class="note">Figure <code>{_e(name)}</code> not drawn: {_e(reason)}.</p>')
    if left_out:
        items = "".join(f"<li><code>{_e(n)}</code>: {_e(c)}</li>" for n, c in left_out.items())
        out.append('<p class="note">Not drawn by this run (the study\'s <code>report.figures</code>); '
                   "<code>dzvload plot RESULTS_DIR</code> draws every figure into this report, "
                   "<code>dzvload plot RESULTS_DIR --figure NAME</code> one of them:</p>"
                   f'<ul class="note">{items}</ul>')

    # claims
    out.append('<h2 id="claims">Claims check</h2>')
    sections = markdown_sections(report_md)
    claims = [(h, b) for h, b in sections if "claim" in h.lower()]
    if claims:
        for h, b in claims:
            out.append(f"<h3>{_e(h)}</h3>" + markdown_to_html(b))
    else:
        out.append('<p class="note">report.md has no claims section (claims check off, or report.md missing).</p>')
    for h, b in sections:
        if h in _SHOWN:
            out.append(f'<h2 id="{_SHOWN[h]}">{_e(h)}</h2>' + markdown_to_html(b))
    rest = [(h, b) for h, b in sections if h and "claim" not in h.lower() and h not in _SHOWN]
    if rest:
        out.append("<details><summary>The rest of report.md</summary>")
        for h, b in rest:
            out.append(f"<h3>{_e(h)}</h3>" + markdown_to_html(b))
        out.append("</details>")

    # inputs
    out.append('<h2 id="inputs">Study inputs</h2>')
    out.append(inputs_html(resolved, describe, root, mass_cases))
    out.append("<h3>study.yaml (verbatim)</h3>")
    out.append(f"<pre>{_e(study_yaml)}</pre>" if study_yaml else '<p class="note">study.yaml is missing.</p>')

    # manifest
    out.append('<h2 id="manifest">Manifest</h2>')
    if manifest_text:
        out.append(f"<pre>{_e(manifest_text)}</pre>")
    else:
        out.append('<p class="note">manifest.json is not written yet (the runner writes it after the figures).</p>')
    out.append("</body></html>")
    return "\n".join(out) + "\n"


def write_report(root: Path, drawn: Sequence[Any], skipped: Mapping[str, str], styles: Mapping[str, Any],
                 reference: str, left_out: Mapping[str, str] | None = None) -> Path:
    """Write ``<root>/report.html`` and return its path.

    Parameters
    ----------
    root : Path
        Results directory.
    drawn : sequence
        Drawn figures (:class:`dzvload.report.plots.Drawn`).
    skipped : mapping
        ``{figure name: reason}``.
    styles : mapping
        ``{controller: Style}`` of the figures (colours).
    reference : str
        The SAS-only controller.
    left_out : mapping, optional
        ``{figure name: caption}`` of the figures the study's ``report.figures`` leaves out.
    """
    from dzvload.report.styles import describe_controller

    colors = {name: st.color for name, st in styles.items()}
    text = build_report_html(Path(root), drawn, skipped, colors, reference,
                             lambda label, d: describe_controller(label, d, reference), left_out or {})
    path = Path(root) / "report.html"
    path.write_text(text, encoding="utf-8")
    return path
