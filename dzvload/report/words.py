"""``report.md``: the results in words, and the paper's claims C1-C6 checked on them.

Everything here is computed from the tidy metrics (``metrics.csv`` rows); nothing is
tuned towards the paper. Verdicts use fixed rules, stated in the report itself:

* Count-based claims: **holds** when the condition is true in every compared instance,
  **partly holds** when in more than half of them, **does not hold** otherwise (C5,
  "most channels", holds from more than half).
* C1: peak reduction > 0 for every feed-forward controller, load and mass case.
* C2: on each *mode-driven* load, the shaper's average peak reduction exceeds both the
  Butterworth's and the Bessel's. Mode-driven loads: the half of the loads with the
  largest oscillation index of the reference response, averaged over mass cases
  (:func:`dzvload.metrics.oscillation_index`), unless the study lists them.
* C3: on each load, Bessel's average peak reduction exceeds Butterworth's.
* C4: mass cases are split at the median detuning ``|w_mode - w_notch| / w_notch``
  (``w_mode``: the closed-loop mode with zeta < 0.3 and omega >= 1 rad/s, i.e. not the
  phugoid, nearest the notch frequency); a controller's loss is the share of its benefit
  it loses off design, ``1 - R_far / R_near`` with ``R`` its mean peak reduction on the
  mode-driven loads over the near or far cases (relative, because the modal share of the
  loads changes with the mass case too). Holds when the notch loses (> 0) and the shaper
  loses a smaller share than the notch. The low-pass filters' shares are shown for
  comparison; when one of them loses as large a share as the notch, the verdict carries a
  caveat (the mass cases, not the detuning, drive the change).
* C5: per load, the shaper's average absorbed reduction exceeds every other
  feed-forward controller's; holds on more than half of the loads.
* C6: the shaper's mean delay of q and theta (:func:`dzvload.metrics.response_delay`)
  exceeds both low-pass filters' (slower) and is at most 3 times the larger of them (same
  order), and its mean peak |q| and |theta| are within 20 % of the low-pass filters' mean
  (rigid-body responses comparable).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field, replace
from typing import Optional, Sequence

import numpy as np

AVERAGE = "average"
#: Thresholds of C6 (documented in the module docstring and in the report).
C6_SAME_ORDER = 3.0
#: Structural modes for C4: lightly damped (zeta below this) ...
C4_MAX_ZETA = 0.3
#: ... and not the phugoid (omega at least this) [rad/s].
C4_MIN_OMEGA = 1.0
C6_COMPARABLE = 0.20


@dataclass
class ReportContext:
    """What the report needs besides the metrics table.

    Attributes
    ----------
    title : str
        Report title.
    summary : list of str
        Lines describing the study (aircraft, loop, manoeuvre, grid).
    mass_cases : list of str
        Mass case ids in study order.
    controllers : list of str
        Controller labels in study order (reference included).
    reference : str
        Label of the reference (type none).
    loads : list of str
        Loads of the tables.
    peak_metric : str
        ``peak_reduction`` or ``peak_total_reduction`` (the Table A.2 basis).
    roles : dict
        ``{"shaper"|"butterworth"|"bessel"|"notch": [labels]}``.
    notch_omega : dict
        ``{notch label: notch frequency [rad/s]}``.
    modes : dict
        ``{mass case: [(omega [rad/s], zeta), ...]}`` of the closed loop.
    mode_driven : list of str, optional
        Loads taken as mode-driven (None: from the oscillation index).
    delay_signals : list of str
        Signals with a ``delay`` metric.
    claims : bool
        Whether to check C1-C6.
    elements : list of str
        One line per feed-forward element (transfer function, cancelled modes, DC gain).
    warnings : list of str
        Warnings of the resolution (e.g. DC gains other than 1).
    aircraft : str
        The aircraft in words (for the comparison with the paper's).
    aircraft_table : str
        Markdown table of the mass cases (fuel, loop gains, modes, 1 g loads).
    model_check : str
        The plants' build checks against their GAFs in one sentence (empty: none recorded).
    """

    title: str
    summary: list[str]
    mass_cases: list[str]
    controllers: list[str]
    reference: str
    loads: list[str]
    peak_metric: str = "peak_reduction"
    roles: dict[str, list[str]] = field(default_factory=dict)
    notch_omega: dict[str, float] = field(default_factory=dict)
    modes: dict[str, list[tuple[float, float]]] = field(default_factory=dict)
    mode_driven: Optional[list[str]] = None
    delay_signals: list[str] = field(default_factory=lambda: ["q", "theta"])
    claims: bool = True
    elements: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    aircraft: str = ""
    aircraft_table: str = ""
    model_check: str = ""


class _Lookup:
    """Fast access to metric values: ``get(mass_case, controller, signal, metric)``."""

    def __init__(self, df) -> None:
        self._d = {(r.mass_case, r.controller, r.signal, r.metric): float(r.value) for r in df.itertuples(index=False)}

    def get(self, mc: str, ctrl: str, sig: str, metric: str) -> float:
        return self._d.get((mc, ctrl, sig, metric), float("nan"))


def _nanmean(values) -> float:
    """Mean of the finite values (NaN when there is none, without a warning)."""
    v = np.asarray(list(values), dtype=float)
    v = v[np.isfinite(v)]
    return float(v.mean()) if v.size else float("nan")


def _verdict(n_true: int, n: int, most: bool = False) -> str:
    if n == 0:
        return "not evaluated"
    if n_true == n:
        return "holds"
    if 2 * n_true > n:
        return "holds" if most else "partly holds"
    return "does not hold"


def _fmt(x: float, nd: int = 2) -> str:
    return "n/a" if x != x else f"{x:.{nd}f}"


def mode_driven_loads(lk: _Lookup, ctx: ReportContext) -> tuple[list[str], dict[str, float]]:
    """The mode-driven loads and the mean oscillation index of every load's reference response."""
    index = {
        load: _nanmean([lk.get(mc, ctx.reference, load, "oscillation_index") for mc in ctx.mass_cases])
        for load in ctx.loads
    }
    if ctx.mode_driven is not None:
        return list(ctx.mode_driven), index
    ranked = sorted(ctx.loads, key=lambda ld: (-index[ld] if index[ld] == index[ld] else np.inf, ctx.loads.index(ld)))
    k = max(1, len(ranked) // 2)
    chosen = set(ranked[:k])
    return [ld for ld in ctx.loads if ld in chosen], index


def _winners_section(lk: _Lookup, ctx: ReportContext, metric: str, name: str) -> list[str]:
    ffs = [c for c in ctx.controllers if c != ctx.reference]
    lines = [f"### {name}", ""]
    if not ffs:
        return lines + ["No feed-forward controller in the study.", ""]
    lines.append(f"Best controller per load (average over mass cases, {name.lower()} [%]):")
    lines.append("")
    for load in ctx.loads:
        vals = [(lk.get(AVERAGE, c, load, metric), c) for c in ffs]
        best = max(vals, key=lambda vc: (vc[0] if vc[0] == vc[0] else -np.inf))
        runner_up = sorted((v for v in vals if v[1] != best[1]), key=lambda vc: -(vc[0] if vc[0] == vc[0] else -np.inf))
        second = f"; next {runner_up[0][1]} {_fmt(runner_up[0][0])}" if runner_up else ""
        lines.append(f"- {load}: **{best[1]}** {_fmt(best[0])}{second}")
    lines.append("")
    lines.append("Best controller per mass case and load:")
    lines.append("")
    header = "| load | " + " | ".join(f"MC {m}" for m in ctx.mass_cases) + " |"
    lines.append(header)
    lines.append("|" + "---|" * (len(ctx.mass_cases) + 1))
    for load in ctx.loads:
        cells = []
        for mc in ctx.mass_cases:
            vals = [(lk.get(mc, c, load, metric), c) for c in ffs]
            v, c = max(vals, key=lambda vc: (vc[0] if vc[0] == vc[0] else -np.inf))
            cells.append(c)
        lines.append(f"| {load} | " + " | ".join(cells) + " |")
    lines.append("")
    overall = []
    for c in ffs:
        overall.append((_nanmean([lk.get(AVERAGE, c, ld, metric) for ld in ctx.loads]), c))
    overall.sort(key=lambda vc: -(vc[0] if vc[0] == vc[0] else -np.inf))
    lines.append("Mean over loads and mass cases: " + ", ".join(f"{c} {_fmt(v)}" for v, c in overall) + ".")
    lines.append("")
    return lines


def _role(ctx: ReportContext, role: str) -> list[str]:
    return [c for c in ctx.roles.get(role, []) if c in ctx.controllers and c != ctx.reference]


def claims_section(lk: _Lookup, ctx: ReportContext) -> list[str]:
    """The verdicts on C1-C6, each with the numbers it rests on."""
    pm = ctx.peak_metric
    ffs = [c for c in ctx.controllers if c != ctx.reference]
    shapers, bw, bes, notch = (_role(ctx, r) for r in ("shaper", "butterworth", "bessel", "notch"))
    lowpass = bw + bes
    driven, osc = mode_driven_loads(lk, ctx)
    out = ["## The paper's claims on this aircraft", ""]
    out.append(
        "Roles: shapers " + (", ".join(shapers) or "none") + "; Butterworth " + (", ".join(bw) or "none")
        + "; Bessel " + (", ".join(bes) or "none") + "; notch " + (", ".join(notch) or "none") + "."
    )
    out.append(
        "Mode-driven loads: " + ", ".join(driven) + " (oscillation index of the reference response, mean over mass cases: "
        + ", ".join(f"{ld} {_fmt(osc[ld])}" for ld in ctx.loads) + ")."
    )
    out.append("")

    # C1
    neg = []
    n = 0
    for c in ffs:
        for ld in ctx.loads:
            for mc in ctx.mass_cases:
                v = lk.get(mc, c, ld, pm)
                n += 1
                if not v > 0:
                    neg.append(f"{ld}/{c}/MC {mc} ({_fmt(v)})")
    v1 = _verdict(n - len(neg), n)
    txt = f"- **C1** (every feed-forward element reduces the peaks): **{v1}** - {n - len(neg)} of {n} (controller, load, mass case) peak reductions are positive."
    if neg:
        txt += " Not reduced: " + ", ".join(neg[:12]) + (" ..." if len(neg) > 12 else "") + "."
    out.append(txt)

    # C2
    if shapers and bw and bes:
        for s in shapers:
            ok, parts = 0, []
            for ld in driven:
                vs = lk.get(AVERAGE, s, ld, pm)
                vl = max(lk.get(AVERAGE, c, ld, pm) for c in bw + bes)
                ok += vs > vl
                parts.append(f"{ld} {_fmt(vs)} vs {_fmt(vl)}")
            out.append(
                f"- **C2** ({s} reduces the mode-driven peaks more than Butterworth and Bessel, on average): "
                f"**{_verdict(ok, len(driven))}** - {ok} of {len(driven)} loads ({'; '.join(parts)}; shaper vs best low-pass)."
            )
    else:
        out.append("- **C2**: not evaluated (needs a shaper, a Butterworth and a Bessel filter).")

    # C3
    if bw and bes:
        ok, parts = 0, []
        for ld in ctx.loads:
            vb = max(lk.get(AVERAGE, c, ld, pm) for c in bes)
            vw = max(lk.get(AVERAGE, c, ld, pm) for c in bw)
            ok += vb > vw
            parts.append(f"{ld} {_fmt(vb)} vs {_fmt(vw)}")
        out.append(
            f"- **C3** (Bessel reduces peaks more than Butterworth): **{_verdict(ok, len(ctx.loads))}** - "
            f"{ok} of {len(ctx.loads)} loads ({'; '.join(parts)}; Bessel vs Butterworth average)."
        )
    else:
        out.append("- **C3**: not evaluated (needs a Butterworth and a Bessel filter).")

    # C4
    out.extend(_claim_c4(lk, ctx, shapers, notch, driven, lowpass))

    # C5
    if shapers and len(ffs) > 1:
        for s in shapers:
            others = [c for c in ffs if c not in shapers]
            if not others:
                continue
            ok, parts = 0, []
            for ld in ctx.loads:
                vs = lk.get(AVERAGE, s, ld, "absorbed_reduction")
                vo = max(lk.get(AVERAGE, c, ld, "absorbed_reduction") for c in others)
                ok += vs > vo
                parts.append(f"{ld} {_fmt(vs)} vs {_fmt(vo)}")
            out.append(
                f"- **C5** ({s} reduces the total absorbed load more than the filters on most channels): "
                f"**{_verdict(ok, len(ctx.loads), most=True)}** - {ok} of {len(ctx.loads)} loads ({'; '.join(parts)}; shaper vs best filter)."
            )
    else:
        out.append("- **C5**: not evaluated (needs a shaper and a filter).")

    # C6
    out.extend(_claim_c6(lk, ctx, shapers, lowpass))
    out.append("")
    return out


def _claim_c4(lk: _Lookup, ctx: ReportContext, shapers: list[str], notch: list[str], driven: list[str],
              lowpass: Sequence[str] = ()) -> list[str]:
    if not (shapers and notch):
        return ["- **C4**: not evaluated (needs a shaper and a notch filter)."]
    lines = []
    for nt in notch:
        w_n = ctx.notch_omega.get(nt)
        if w_n is None or not ctx.modes:
            lines.append(f"- **C4** ({nt}): not evaluated (notch frequency or mode frequencies unknown).")
            continue
        det, wm = {}, {}
        for mc in ctx.mass_cases:
            light = [w for w, z in ctx.modes.get(mc, []) if z < C4_MAX_ZETA and w >= C4_MIN_OMEGA]
            if light:
                wm[mc] = min(light, key=lambda w: abs(w - w_n))
                det[mc] = abs(wm[mc] - w_n) / w_n
        if len(det) < 2:
            lines.append(f"- **C4** ({nt}): not evaluated (fewer than two mass cases with a lightly damped mode).")
            continue
        med = float(np.median(list(det.values())))
        near = [mc for mc in ctx.mass_cases if mc in det and det[mc] <= med]
        far = [mc for mc in ctx.mass_cases if mc in det and det[mc] > med]
        if not far:
            lines.append(f"- **C4** ({nt}): not evaluated (all mass cases equally detuned).")
            continue

        def near_far(c: str, near=near, far=far) -> tuple[float, float]:
            mean = lambda mcs: _nanmean([lk.get(mc, c, ld, ctx.peak_metric) for mc in mcs for ld in driven])
            return mean(near), mean(far)

        def rel_loss(nf: tuple[float, float]) -> float:
            return (nf[0] - nf[1]) / nf[0] if nf[0] > 0 else float("nan")

        nf_n = near_far(nt)
        ln = rel_loss(nf_n)
        # context: the low-pass filters are not tuned to a mode; what they lose comes from
        # the mass cases themselves (modal share of the loads), not from detuning
        ctx_txt = "; ".join(
            f"{c} (not tuned) {_fmt(nf[0])} -> {_fmt(nf[1])} % (loses {_fmt(100 * rel_loss(nf), 0)} %)"
            for c in lowpass for nf in [near_far(c)]
        )
        det_txt = ", ".join(f"MC {mc} {wm[mc]:.3g} rad/s ({100 * det[mc]:.1f} %)" for mc in ctx.mass_cases if mc in det)
        for s in shapers:
            nf_s = near_far(s)
            ls = rel_loss(nf_s)
            holds = ln > 0 and ls < ln
            verdict = "holds" if holds else "does not hold"
            why = "" if ln > 0 else " (the notch does not lose its benefit on the detuned cases)"
            lp_losses = [rel_loss(near_far(c)) for c in lowpass]
            if ln > 0 and any(x >= ln for x in lp_losses):
                why += (" (caveat: an untuned low-pass filter loses as large a share, so the change between the mass "
                        "cases, not the detuning, dominates; C4 is weakly discriminated here)")
            lines.append(
                f"- **C4** ({nt} loses its benefit off its design frequency, {s} loses less): **{verdict}**{why} - "
                f"mean peak reduction on the mode-driven loads, near -> far cases: {nt} {_fmt(nf_n[0])} -> {_fmt(nf_n[1])} % "
                f"(loses {_fmt(100 * ln, 0)} % of its benefit), {s} {_fmt(nf_s[0])} -> {_fmt(nf_s[1])} % (loses {_fmt(100 * ls, 0)} %)"
                + (f"; for comparison {ctx_txt}" if ctx_txt else "") + "; "
                f"near cases MC {', '.join(near)}, far cases MC {', '.join(far)}; nearest structural mode and detuning from "
                f"{w_n:.3g} rad/s: {det_txt}."
            )
    return lines


def _claim_c6(lk: _Lookup, ctx: ReportContext, shapers: list[str], lowpass: list[str]) -> list[str]:
    if not (shapers and lowpass and ctx.delay_signals):
        return ["- **C6**: not evaluated (needs a shaper, a low-pass filter and delay signals)."]
    lines = []

    def mean_metric(c: str, sig: str, metric: str) -> float:
        return _nanmean([lk.get(mc, c, sig, metric) for mc in ctx.mass_cases])

    for s in shapers:
        parts, slower, same_order, comparable = [], True, True, True
        for sig in ctx.delay_signals:
            ds = mean_metric(s, sig, "delay")
            dl = [mean_metric(c, sig, "delay") for c in lowpass]
            slower &= all(ds > d for d in dl)
            same_order &= ds <= C6_SAME_ORDER * max(dl)
            ps = mean_metric(s, sig, "peak")
            pl = float(np.mean([mean_metric(c, sig, "peak") for c in lowpass]))
            comparable &= abs(ps - pl) <= C6_COMPARABLE * abs(pl)
            parts.append(
                f"{sig}: delay {s} {_fmt(1000 * ds, 0)} ms vs " + ", ".join(f"{c} {_fmt(1000 * d, 0)} ms" for c, d in zip(lowpass, dl))
                + f", peak {s} {ps:.4g} vs low-pass mean {pl:.4g}"
            )
        n_ok = int(slower) + int(same_order) + int(comparable)
        verdict = "holds" if n_ok == 3 else ("partly holds" if n_ok == 2 else "does not hold")
        lines.append(
            f"- **C6** ({s} slightly slower than the low-pass filters, same order, rigid-body responses comparable): "
            f"**{verdict}** - slower: {'yes' if slower else 'no'}, same order (<= {C6_SAME_ORDER:g}x): {'yes' if same_order else 'no'}, "
            f"peaks within {100 * C6_COMPARABLE:.0f} %: {'yes' if comparable else 'no'} ({'; '.join(parts)})."
        )
    return lines


_VERDICT = re.compile(r"^- \*\*(C\d)\*\*.*?(?:\*\*(holds|partly holds|does not hold)\*\*|: (not evaluated))")


def claim_verdicts(lines: Sequence[str]) -> dict[str, str]:
    """``{"C1": "holds", ...}`` from the lines of :func:`claims_section` (the first line of each claim)."""
    out: dict[str, str] = {}
    for line in lines:
        m = _VERDICT.match(line)
        if m and m.group(1) not in out:
            out[m.group(1)] = m.group(2) or m.group(3)
    return out


_SUBJECT = re.compile(r"^- \*\*C\d\*\* \((?:.+? loses its benefit off its design frequency, )?(.+?) "
                      r"(?:reduces|loses less|slightly|keeps)")


def claim_list(lines: Sequence[str]) -> list[tuple[str, str]]:
    """Every claim line's ``("C2 (DZV)", "holds")``: the claim, its shaper where it has one, the verdict."""
    out = []
    for line in lines:
        m = _VERDICT.match(line)
        if not m:
            continue
        s = _SUBJECT.match(line)
        out.append((m.group(1) + (f" ({s.group(1)})" if s else ""), m.group(2) or m.group(3)))
    return out


def paper_section(df, ctx: ReportContext, comparison, paper_df) -> list[str]:
    """The paper's Tables A.2/A.3 beside this study's, and the claims on both sets of numbers.

    ``comparison``: :func:`dzvload.report.paper.comparison_frame`; ``paper_df``: the paper's
    tables as tidy metrics (:func:`dzvload.report.paper.paper_metrics`).
    """
    from tabulate import tabulate

    from dzvload.report.paper import PAPER_AIRCRAFT, PAPER_MASS_CASES

    avg = comparison[comparison["mass_case"] == AVERAGE]
    matched = list(dict.fromkeys(avg["controller"]))
    out = ["## Beside the paper", ""]
    out.append(
        f"The paper's Tables A.2 and A.3 come from {PAPER_AIRCRAFT}; this report's from {ctx.aircraft or 'the study aircraft'}. "
        "The controllers, manoeuvre and loop are the paper's, the airframe is not, so the values differ: "
        "compare the rankings and the claims, not the digits. Every value beside the paper's, per mass case, is in "
        "`paper_comparison.csv`."
    )
    out.append("")
    rows = []
    for (load, ctrl), part in avg.groupby(["load", "controller"], sort=False):
        vals = {r.table: r for r in part.itertuples(index=False)}
        row = [f"{load} - {ctrl}"]
        for table in ("A.2", "A.3"):
            r = vals.get(table)
            row += [r.paper, r.model, r.difference] if r is not None else [float("nan")] * 3
        rows.append(row)
    heads = ["Load - controller", "A.2 paper", "A.2 here", "difference", "A.3 paper", "A.3 here", "difference"]
    out.append("Averages over the mass cases [%] (peak reduction, Table A.2; total absorbed reduction, Table A.3):")
    out.append("")
    out.append(tabulate(rows, headers=heads, tablefmt="github", floatfmt=".2f", numalign="right"))
    out.append("")
    keep = [c for c in ctx.controllers if c == ctx.reference or c in matched]
    roles = {r: [c for c in labels if c in matched] for r, labels in ctx.roles.items()}
    mine = replace(ctx, controllers=keep, roles=roles, mass_cases=[m for m in ctx.mass_cases if m in PAPER_MASS_CASES])
    driven, _ = mode_driven_loads(_Lookup(df), mine)
    theirs = replace(mine, modes={}, delay_signals=[], mode_driven=driven, notch_omega={})
    v_here = claim_verdicts(claims_section(_Lookup(df), mine))
    v_paper = claim_verdicts(claims_section(_Lookup(paper_df), theirs))
    out.append(f"The claims for {', '.join(f'`{c}`' for c in matched)} alone, on the paper's numbers and on this aircraft's "
               f"(mode-driven loads as found here: {', '.join(driven)}):")
    out.append("")
    out.append(tabulate([[c, v_paper.get(c, "not evaluated"), v_here.get(c, "not evaluated")] for c in sorted(v_here)],
                        headers=["claim", "paper's tables", "this aircraft"], tablefmt="github"))
    out.append("")
    out.append("C4 and C6 rest on the closed loop's modes and the response delays, which the paper's tables do not hold.")
    out.append("")
    return out


def build_report(df, ctx: ReportContext, peak_table_md: str, absorbed_table_md: str, comparison=None,
                 paper_df=None) -> str:
    """The text of ``report.md``.

    Parameters
    ----------
    df : pandas.DataFrame
        Tidy metrics.
    ctx : ReportContext
        Study context.
    peak_table_md, absorbed_table_md : str
        Markdown bodies of the two reduction tables.
    comparison, paper_df : pandas.DataFrame, optional
        The study's tables beside the paper's and the paper's as tidy metrics
        (:mod:`dzvload.report.paper`); a "Beside the paper" section when given and not empty.
    """
    lk = _Lookup(df)
    basis = "total load (static 1 g load added)" if ctx.peak_metric == "peak_total_reduction" else "incremental load"
    lines = [f"# {ctx.title}", ""]
    lines.extend(f"- {s}" for s in ctx.summary)
    lines.append("")
    if ctx.aircraft_table:
        lines += ["## Aircraft", "", f"{ctx.aircraft[:1].upper() + ctx.aircraft[1:]}." if ctx.aircraft else "", "",
                  ctx.aircraft_table, ""]
        if ctx.model_check:
            lines += [ctx.model_check, ""]
    lines.append(
        "Reductions are Eq. 26 against the reference "
        f"`{ctx.reference}` (positive: lower than without feed-forward); peaks are taken on the {basis}; "
        "the total absorbed load is Eq. 27, the total variation of the sampled load."
    )
    lines.append("")
    if ctx.elements:
        lines.append("## Feed-forward elements")
        lines.append("")
        lines.extend(f"- {e}" for e in ctx.elements)
        lines.append("")
    if ctx.warnings:
        lines.append("Warnings: " + "; ".join(ctx.warnings) + ".")
        lines.append("")
    lines.append("## Who wins where")
    lines.append("")
    lines.extend(_winners_section(lk, ctx, ctx.peak_metric, "Peak reduction"))
    lines.extend(_winners_section(lk, ctx, "absorbed_reduction", "Total absorbed reduction"))
    if ctx.claims:
        lines.extend(claims_section(lk, ctx))
        lines.append(
            "Verdict rules: a count-based claim holds when true in every compared instance, partly holds when true in more "
            "than half, and does not hold otherwise (C5: holds from more than half). Delays: the lag maximising the "
            "normalised cross-correlation with the reference response (dzvload.metrics.response_delay)."
        )
        lines.append("")
    if comparison is not None and len(comparison):
        lines.extend(paper_section(df, ctx, comparison, paper_df))
    lines.append("## Peak reduction [%] (Table A.2 layout)")
    lines.append("")
    lines.append(peak_table_md)
    lines.append("")
    lines.append("## Total absorbed reduction [%] (Table A.3 layout)")
    lines.append("")
    lines.append(absorbed_table_md)
    lines.append("")
    return "\n".join(lines)
