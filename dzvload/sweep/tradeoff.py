"""Load reduction against signal lag: each feed-forward family at its best (``dzvload tradeoff``).

The paper's conclusion holds "if similar signal lags are allowed"; its tables compare fixed
designs. A trade-off varies each *family* of feed-forward designs (a controller of the
study's schema and the fields varied over it, full factorial) and measures every design on
every mass case of the study, as :mod:`dzvload.sweep.execute` measures a sweep point: the
peak reduction of each load (Eq. 26, incremental or total as ``metrics.peak`` says), its
total-absorbed reduction (Eq. 27 with Eq. 26) and the lag it costs, in four measures:

* ``delay_q``, ``delay_theta``: the response delay of q and theta against the SAS-only
  aircraft (:func:`dzvload.metrics.response_delay`), averaged over the mass cases [s];
* ``phase_delay``: ``-arg FF(j w_sp) / w_sp`` of the element (:func:`dzvload.handling.phase_delay`)
  at the short-period frequency ``w_sp`` of each mass case's loop, averaged [s]. ``w_sp``
  is the loop's well-damped pole pair (zeta >= 0.3) with the lowest frequency at or above
  2 rad/s and below its first elastic mode (:meth:`dzvload.sim.ClosedLoop.modes`); a loop
  without one uses the DC limit (group delay);
* ``pitch_rate_time_delay``: the effective time delay of the pitch-rate response
  (:func:`dzvload.handling.pitch_rate_metrics`), averaged [s].

Recorded with them, not used as a lag: the other handling metrics (pitch-rate peak and rise
time, attitude dropback), averaged over the mass cases.

A family's *front* is its non-dominated designs: no other design of the family has a lag
at most as long and a reduction at least as large, one of them strictly. The *equal-lag
table* is the paper's Tables A.2/A.3 redone at a lag: for each family the design with the
largest mean peak reduction over the loads among those whose lag does not exceed it (at
the lag of the reference design, by default the study's DZV, and at 0.5, 1.5 and 2 times
it). Claims C2 and C5 (:mod:`dzvload.report.words`) are checked again on those designs.

Each family is a sweep of its own (``DIR/families/<name>``) and the study's own designs one
more (``DIR/designs``, one point); all their chunks run on one executor
(:func:`dzvload.sweep.execute.run_sweeps`: local processes or Dask), and an interrupted
trade-off resumes where it stopped.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Optional, Sequence

import numpy as np
import pandas as pd

from dzvload.errors import DzvloadError, InputError, relocated

#: The lag measures: their names in words, for tables and axes.
LAG_WORDS = {
    "delay_q": "response delay of q [s]",
    "delay_theta": "response delay of θ [s]",
    "phase_delay": "phase delay at the short-period frequency [s]",
    "pitch_rate_time_delay": "effective time delay of the pitch-rate response [s]",
}

#: Handling metrics recorded per design (mean over the mass cases; :mod:`dzvload.handling`).
HANDLING = (("q", "pitch_rate_peak"), ("q", "pitch_rate_rise_time"), ("q", "pitch_rate_time_delay"),
            ("theta", "attitude_dropback"))

#: Kinds of controllers that count as shapers in the claims (the others are filters).
_SHAPER_TYPES = ("shaper", "shaper_params", "shaper_impulses", "cascade")

#: Well-damped pole pairs (zeta at least this) are rigid-body candidates for the short period.
_SP_ZETA = 0.3
_SP_MIN_OMEGA = 2.0


# ================================================================================ plan


@dataclass
class TradeoffPlan:
    """A planned trade-off: one sweep per family and one of the study's own designs.

    Attributes
    ----------
    study : Study
        The validated study.
    spec : TradeoffSpec
        Its ``tradeoff`` section (defaults filled in).
    families : list of TradeoffFamily
        The families (the spec's, or :func:`default_families`).
    plans : list of SweepPlan
        One per family, in family order.
    designs : SweepPlan
        The study's own controllers (one point).
    reference : str
        Label of the reference design (its lag sets the equal-lag table).
    """

    study: Any
    spec: Any
    families: list
    plans: list
    designs: Any
    reference: str

    @property
    def n_designs(self) -> int:
        """Designs over all families."""
        return sum(p.n_points for p in self.plans)


def reference_design(study: Any, spec: Any) -> Any:
    """The study controller whose lag sets the equal-lag table (``tradeoff.reference``,
    default: the one labelled DZV, else the first shaper)."""
    ctrls = [c for c in study.controllers if c.type != "none"]
    if spec.reference is not None:
        for c in ctrls:
            if c.label == spec.reference:
                return c
        raise InputError("tradeoff.reference", spec.reference,
                         f"a label of a feed-forward controller of the study ({', '.join(c.label for c in ctrls)})")
    for c in ctrls:
        if c.label == "DZV":
            return c
    for c in ctrls:
        if c.type in _SHAPER_TYPES:
            return c
    if ctrls:
        return ctrls[0]
    raise InputError("controllers", [c.label for c in study.controllers], "a feed-forward controller besides the reference")


def _design_point(ctrl: Any) -> tuple[float, float]:
    """(omega, zeta) an element was designed for: its own, a cascade's first stage, or 1 rad/s, 0.1."""
    if getattr(ctrl, "type", None) == "cascade":
        return _design_point(ctrl.stages[0])
    return float(getattr(ctrl, "omega", None) or 1.0), float(getattr(ctrl, "zeta", None) or 0.1)


def default_families(study: Any, reference: Any) -> list:
    """The default families around the reference design's frequency w0 and damping z0.

    Butterworth and Bessel (phase-normalised): cut-off 0.4 ... 4 w0 (10 values, geometric)
    and order 2 and 4; notch with roll-off: frequency 0.85 ... 1.15 w0 (5) and Q 0.2, 0.35,
    0.5, 0.8; ZV and ZVD (7 each) and EI (6): design frequency 0.7 ... 1.4 w0; D^alpha ZV:
    alpha 0, 0.25, 0.5, 1 and design frequency 0.8 ... 1.2 w0 (5); and, when the study has a
    cascade, that cascade with its first two stages' frequencies at 0.85 ... 1.15 of theirs
    (5 x 4): 100 designs, 120 with the cascade.
    """
    from dzvload.sweepspec import TradeoffFamily

    w0, z0 = _design_point(reference)

    def fam(name, controller, parameters):
        return TradeoffFamily.model_validate({"name": name, "controller": controller, "parameters": parameters})

    def grid(lo, hi, n, geometric=False):
        return {"low": lo * w0, "high": hi * w0, "num": n, "geometric": geometric}

    out = [
        fam("Butterworth", {"type": "filter", "kind": "butterworth", "omega": w0, "params": {"order": 2}},
            [{"path": "omega", "grid": grid(0.4, 4.0, 10, True)}, {"path": "params.order", "values": [2, 4]}]),
        fam("Bessel", {"type": "filter", "kind": "bessel", "omega": w0, "params": {"order": 2, "norm": "phase"}},
            [{"path": "omega", "grid": grid(0.4, 4.0, 10, True)}, {"path": "params.order", "values": [2, 4]}]),
        fam("Notch", {"type": "filter", "kind": "notch", "omega": w0, "params": {"q": 0.35}},
            [{"path": "omega", "grid": grid(0.85, 1.15, 5)}, {"path": "params.q", "values": [0.2, 0.35, 0.5, 0.8]}]),
        fam("ZV", {"type": "shaper", "kind": "zv", "omega": w0, "zeta": z0},
            [{"path": "omega", "grid": grid(0.7, 1.4, 7)}]),
        fam("ZVD", {"type": "shaper", "kind": "zvd", "omega": w0, "zeta": z0},
            [{"path": "omega", "grid": grid(0.7, 1.4, 7)}]),
        fam("EI", {"type": "shaper", "kind": "ei", "omega": w0, "zeta": z0},
            [{"path": "omega", "grid": grid(0.7, 1.4, 6)}]),
        fam("D^alpha ZV", {"type": "shaper", "kind": "dzv", "omega": w0, "zeta": z0, "params": {"alpha": 0.25}},
            [{"path": "params.alpha", "values": [0.0, 0.25, 0.5, 1.0]}, {"path": "omega", "grid": grid(0.8, 1.2, 5)}]),
    ]
    casc = next((c for c in study.controllers if c.type == "cascade" and len(c.stages) >= 2
                 and all(getattr(s, "omega", None) for s in c.stages[:2])), None)
    if casc is not None:
        w1, w2 = float(casc.stages[0].omega), float(casc.stages[1].omega)
        spec = casc.model_dump(mode="json", exclude={"label"})
        out.append(fam("two-mode cascade", spec, [
            {"path": "stages[0].omega", "grid": {"low": 0.85 * w1, "high": 1.15 * w1, "num": 5}},
            {"path": "stages[1].omega", "grid": {"low": 0.85 * w2, "high": 1.15 * w2, "num": 4}},
        ]))
    return out


def _relocate(exc: DzvloadError, i: int) -> DzvloadError:
    """An error of a family's generated study (its design is ``controllers[1]``, its varied
    fields ``sweep.parameters[j]``), located again in the ``tradeoff`` section."""
    where = str(exc.where or "")
    if where.startswith("controllers[1]"):
        new = f"tradeoff.families[{i}].controller" + where[len("controllers[1]"):]
        return type(exc)(new, exc.value, exc.allowed, message=str(exc).replace(where, new, 1))
    if where.startswith("sweep.parameters["):
        j = where[len("sweep.parameters["):].split("]", 1)[0]
        return relocated(exc, f"tradeoff.families[{i}].parameters[{j}].path")
    return relocated(exc, f"tradeoff.families[{i}]")


def plan(study: Any, base_dir: str | Path) -> TradeoffPlan:
    """Validate a trade-off and plan its sweeps (each family's first design is resolved here,
    so a bad field, value or kind is an error before anything runs).

    Parameters
    ----------
    study : Study
        Validated study; its ``tradeoff`` section (default: every default) is used.
    base_dir : str or Path
        Directory of the study file.

    Returns
    -------
    TradeoffPlan
    """
    from dzvload.study import validate_data
    from dzvload.sweep import execute
    from dzvload.sweepspec import SweepSpec, TradeoffSpec

    spec = study.tradeoff or TradeoffSpec()
    ref_ctrl = reference_design(study, spec)
    families = list(spec.families) if spec.families else default_families(study, ref_ctrl)
    signals = tuple(dict.fromkeys(list(study.metrics.loads) + [s for s in ("q", "theta") if s in study.metrics.delay_signals]))
    needs = {"delay_q": "q", "delay_theta": "theta", "pitch_rate_time_delay": "q"}.get(spec.lag)
    if needs is not None and needs not in signals:
        raise InputError("tradeoff.lag", spec.lag, f"a lag the study measures (metrics.delay_signals: {list(study.metrics.delay_signals)})")
    data = study.model_dump(mode="json")
    data.pop("sweep", None)
    data.pop("tradeoff", None)
    reference = next(c for c in data["controllers"] if c["type"] == "none")
    plans = []
    for i, f in enumerate(families):
        if f.name == reference["label"]:
            raise InputError(f"tradeoff.families[{i}].name", f.name, f"a name other than the reference's ({reference['label']})")
        ctrl = dict(f.controller)
        ctrl["label"] = f.name
        fam_data = dict(data, controllers=[reference, ctrl])
        fam_data["report"] = {"claims": False}  # roles and mode-driven loads name the study's controllers
        sweep = SweepSpec.model_validate({
            "parameters": [{"path": f"controllers[1].{p.path}", "values": p.all_values()} for p in f.parameters],
            "chunk_points": spec.chunk_points, "batch_points": spec.chunk_points,
        })
        try:
            fam_study = validate_data(fam_data)
            plans.append(execute.plan(fam_study, base_dir, sweep, signals=signals, handling=True))
        except DzvloadError as exc:
            raise _relocate(exc, i) from None
    designs = execute.plan(validate_data(data), base_dir, SweepSpec(), signals=signals, handling=True)
    return TradeoffPlan(study=study, spec=spec, families=families, plans=plans, designs=designs, reference=ref_ctrl.label)


# ================================================================================= run


def run(tp: TradeoffPlan, out_dir: str | Path, *, jobs: int | None = None, client: Any = None,
        overwrite: bool = False, on_chunk: Optional[Callable[[int, int, int, int], None]] = None) -> dict[str, Any]:
    """Run (or resume) the trade-off's sweeps into *out_dir*, then write its tables, figures and report.

    Returns
    -------
    dict
        :func:`analyse`'s tables (``designs``, ``paper``, ``fronts``, ``equal_lag``, ``claims``, ...),
        ``written`` (file paths by name) and ``summaries`` (the sweeps'
        :class:`dzvload.sweep.execute.SweepSummary`).
    """
    from dzvload.sweep import execute

    out = Path(out_dir)
    if out.exists() and not overwrite:
        check_tradeoff_dir(out)
    dirs = [out / "families" / _safe(f.name) for f in tp.families] + [out / "designs"]
    summaries = execute.run_sweeps(list(zip(tp.plans + [tp.designs], dirs)), jobs=jobs, client=client,
                                   overwrite=overwrite, on_chunk=on_chunk)
    result = analyse(tp, dirs)
    result["written"] = write_outputs(tp, result, out)
    result["summaries"] = summaries
    return result


def _safe(name: str) -> str:
    """A family name as a directory name (the schema keeps names printable, without / or \\)."""
    return "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in name)


def check_tradeoff_dir(out: Path) -> None:
    """Refuse an existing *out* that is not a trade-off directory (``--overwrite`` replaces it)."""
    if not out.is_dir():
        raise InputError("--output", str(out), "a directory (or a new path) for the trade-off")
    names = {p.name for p in out.iterdir()}
    ours = {"families", "designs", "tradeoff.csv", "fronts.csv", "equal_lag.csv", "equal_lag.md", "figures", "report.html",
            "tradeoff.json"}
    if names and not names <= ours:
        extra = sorted(names - ours)[:4]
        raise InputError("--output", str(out), f"a new or empty directory, or an earlier trade-off (it holds {extra}; "
                         "--overwrite replaces it)")


# ============================================================================= analyse


def _short_period(loop: Any) -> Optional[float]:
    """The loop's short-period frequency [rad/s] (module docstring), None when it has none."""
    elastic = loop.elastic_modes()
    top = min(elastic) if elastic else math.inf
    cands = [w for w, z in loop.modes() if z >= _SP_ZETA and _SP_MIN_OMEGA <= w < top]
    return min(cands) if cands else None


def _phase_delays(elements: Sequence[Any], loops: Sequence[Any]) -> list[float]:
    """Each element's phase delay at the short-period frequency, averaged over the mass cases [s]."""
    from dzvload.handling import phase_delay

    w_sp = [_short_period(lp) for lp in loops]
    return [float(np.mean([0.0 if el is None else phase_delay(el, w) for w in w_sp])) for el in elements]


def _elements(plan: Any, labels_points: Sequence[tuple[str, int]]) -> list[Any]:
    """The feed-forward element of (controller label, point) of a sweep plan, designed again."""
    from dzvload.run.elements import checked_element
    from dzvload.study import validate_data
    from dzvload.sweep import paths as P

    out = []
    base = plan.study.model_dump(mode="json")
    for label, pt in labels_points:
        data = base
        for p in plan.param_paths:
            data = P.set_path(data, p, float(plan.design[p].iat[pt]))
        st = validate_data(data)
        spec = next(c for c in st.controllers if c.label == label)
        out.append(None if spec.type == "none" else checked_element(spec, f"controllers[{label}]"))
    return out


def _params_text(plan: Any, pt: int, label: str) -> str:
    prefix = "controllers[1]."  # the family's design is the second controller of its study
    parts = []
    for p in plan.param_paths:
        v = float(plan.design[p].iat[pt])
        parts.append(f"{p[len(prefix):] if p.startswith(prefix) else p}={v:.4g}")
    return ", ".join(parts)


def _per_design(df: pd.DataFrame, controllers: Sequence[str], loads: Sequence[str], peak_metric: str) -> pd.DataFrame:
    """Mean over the mass cases, per (point, controller): reductions per load, delays of q and theta."""
    keep = df[df["controller"].isin(list(controllers))]
    rows = []
    for (pt, ctrl), g in keep.groupby(["point", "controller"], sort=True):
        rec: dict[str, Any] = {"point": int(pt), "controller": str(ctrl)}
        for load in loads:
            for key, metric in (("peak", peak_metric), ("absorbed", "absorbed_reduction")):
                v = g.loc[(g["signal"] == load) & (g["metric"] == metric), "value"]
                rec[f"{key}_{load}"] = float(v.mean()) if len(v) else float("nan")
        for s in ("q", "theta"):
            v = g.loc[(g["signal"] == s) & (g["metric"] == "delay"), "value"]
            rec[f"delay_{s}"] = float(v.mean()) if len(v) else float("nan")
        for s, metric in HANDLING:
            v = g.loc[(g["signal"] == s) & (g["metric"] == metric), "value"]
            rec[metric] = float(v.mean()) if len(v) else float("nan")
        rows.append(rec)
    return pd.DataFrame(rows)


def analyse(tp: TradeoffPlan, dirs: Sequence[Path]) -> dict[str, Any]:
    """The trade-off's tables from its sweeps' results: designs, fronts, equal lag, claims."""
    from dzvload.report.tables import peak_metric as peak_metric_of
    from dzvload.sweep.store import ResultStore

    st = tp.study
    loads = list(st.metrics.loads)
    peak_metric = peak_metric_of(st.metrics.peak)
    lag = tp.spec.lag
    loops = [mc.loop for mc in tp.designs.nominal.mass_cases]
    wide = []
    for f, plan, d in zip(tp.families, tp.plans, dirs):
        df = ResultStore(d).load()
        per = _per_design(df, [f.name], loads, peak_metric)
        per["phase_delay"] = _phase_delays(_elements(plan, [(f.name, int(p)) for p in per["point"]]), loops)
        per.insert(0, "family", f.name)
        per["parameters"] = [_params_text(plan, int(p), f.name) for p in per["point"]]
        per["kind"] = f.controller.get("type")
        wide.append(per)
    designs_df = ResultStore(dirs[-1]).load()
    ref_label = st.reference_label()
    own = [c.label for c in st.controllers if c.type != "none"]
    paper = _per_design(designs_df, own, loads, peak_metric)
    paper["phase_delay"] = _phase_delays(_elements(tp.designs, [(c, 0) for c in paper["controller"]]), loops)
    wide_df = pd.concat(wide, ignore_index=True)
    for w in (wide_df, paper):
        w["mean_peak"] = w[[f"peak_{ld}" for ld in loads]].mean(axis=1)
        w["mean_absorbed"] = w[[f"absorbed_{ld}" for ld in loads]].mean(axis=1)
        w["lag"] = w[lag]
    ref_row = paper[paper["controller"] == tp.reference]
    if not len(ref_row) or not np.isfinite(float(ref_row["lag"].iloc[0])):
        raise InputError("tradeoff.reference", tp.reference, f"a design whose {lag} is measured")
    ref_lag = float(ref_row["lag"].iloc[0])
    targets = [ref_lag] + ([float(x) for x in tp.spec.lags] if tp.spec.lags else [0.5 * ref_lag, 1.5 * ref_lag, 2.0 * ref_lag])
    mode_driven = _mode_driven(designs_df, ref_label, loads, st.report.mode_driven)
    return {
        "designs": wide_df, "paper": paper, "fronts": fronts(wide_df, loads), "equal_lag": equal_lag(wide_df, targets, loads),
        "targets": targets, "reference_lag": ref_lag, "mode_driven": mode_driven, "loads": loads,
        "claims": claims_at_equal_lag(wide_df, tp.families, ref_lag, loads, mode_driven),
    }


def _mode_driven(df: pd.DataFrame, reference: str, loads: Sequence[str], given: Optional[Sequence[str]]) -> list[str]:
    """The mode-driven loads of claim C2: the study's, else the half of the loads with the largest
    oscillation index of the reference response, averaged over the mass cases (as report.md)."""
    if given:
        return [ld for ld in loads if ld in set(given)]
    sel = df[(df["controller"] == reference) & (df["metric"] == "oscillation_index") & df["signal"].isin(list(loads))]
    osc = sel.groupby("signal")["value"].mean()
    ranked = sorted(loads, key=lambda ld: -float(osc.get(ld, -np.inf)))
    return ranked[: max(1, len(loads) // 2)]


def non_dominated(lag: np.ndarray, value: np.ndarray) -> np.ndarray:
    """Mask of the designs no other design dominates (lag <= and value >=, one strictly); NaN never counts."""
    lag, value = np.asarray(lag, float), np.asarray(value, float)
    ok = np.isfinite(lag) & np.isfinite(value)
    keep = np.zeros(lag.size, dtype=bool)
    for i in np.flatnonzero(ok):
        better = ok & (lag <= lag[i]) & (value >= value[i]) & ((lag < lag[i]) | (value > value[i]))
        keep[i] = not better.any()
    return keep


def fronts(wide: pd.DataFrame, loads: Sequence[str]) -> pd.DataFrame:
    """Each family's front per objective (peak or absorbed reduction of each load, and their mean)."""
    rows = []
    objectives = [("peak", "mean", "mean_peak"), ("absorbed", "mean", "mean_absorbed")]
    objectives += [(k, ld, f"{k}_{ld}") for k in ("peak", "absorbed") for ld in loads]
    for fam, g in wide.groupby("family", sort=False):
        for kind, load, col in objectives:
            mask = non_dominated(g["lag"].to_numpy(), g[col].to_numpy())
            front = g[mask].sort_values(["lag", col])
            for r in front.itertuples(index=False):
                rows.append({"family": fam, "reduction": kind, "load": load, "point": int(r.point),
                             "parameters": r.parameters, "lag_s": float(r.lag), "reduction_pct": float(getattr(r, col))})
    return pd.DataFrame(rows)


def best_at_lag(wide: pd.DataFrame, target: float) -> pd.DataFrame:
    """Per family, the design with the largest mean peak reduction whose lag is at most *target*
    (ties: the shorter lag, then the lower point number); families without one are left out."""
    ok = wide[np.isfinite(wide["lag"]) & (wide["lag"] <= target * (1.0 + 1e-9) + 1e-12)]
    best = ok.sort_values(["family", "mean_peak", "lag", "point"], ascending=[True, False, True, True])
    best = best.groupby("family", sort=False).head(1)
    order = list(dict.fromkeys(wide["family"]))
    return best.set_index("family").reindex([f for f in order if f in set(best["family"])]).reset_index()


def equal_lag(wide: pd.DataFrame, targets: Sequence[float], loads: Sequence[str]) -> pd.DataFrame:
    """The equal-lag table in tidy form: target lag, family, design, its lag, reductions per load."""
    rows = []
    for k, target in enumerate(targets):
        for r in best_at_lag(wide, target).to_dict("records"):
            for ld in loads:
                rows.append({"target": k, "target_lag_s": float(target), "family": r["family"], "point": int(r["point"]),
                             "parameters": r["parameters"], "lag_s": float(r["lag"]), "load": ld,
                             "peak_reduction_pct": float(r[f"peak_{ld}"]),
                             "absorbed_reduction_pct": float(r[f"absorbed_{ld}"])})
    return pd.DataFrame(rows)


def claims_at_equal_lag(wide: pd.DataFrame, families: Sequence[Any], target: float, loads: Sequence[str],
                        mode_driven: Sequence[str]) -> list[dict[str, Any]]:
    """Claims C2 and C5 on each shaper family's best design at the reference lag.

    C2: on every mode-driven load its peak reduction exceeds those of the Butterworth and
    Bessel families' best designs at the same lag (holds / partly holds on more than half /
    does not hold). C5: its absorbed reduction exceeds every filter family's on more than
    half of the loads (holds), else does not hold.
    """
    best = best_at_lag(wide, target).set_index("family")
    kinds = {f.name: (f.controller.get("type"), f.controller.get("kind")) for f in families}
    shapers = [f for f in best.index if kinds[f][0] in _SHAPER_TYPES]
    lowpass = [f for f in best.index if kinds[f][0] == "filter" and kinds[f][1] in ("butterworth", "bessel")]
    filters = [f for f in best.index if kinds[f][0] in ("filter", "tf")]
    out = []
    for s in shapers:
        if len(lowpass) >= 2 or (lowpass and len({kinds[f][1] for f in lowpass}) == 1):
            wins = [all(best.at[s, f"peak_{ld}"] > best.at[f, f"peak_{ld}"] for f in lowpass) for ld in mode_driven]
            verdict = "holds" if all(wins) else ("partly holds" if sum(wins) > len(wins) / 2 else "does not hold")
            out.append({"claim": "C2", "family": s, "verdict": verdict, "against": lowpass,
                        "detail": {ld: bool(w) for ld, w in zip(mode_driven, wins)}})
        if filters:
            wins = [all(best.at[s, f"absorbed_{ld}"] > best.at[f, f"absorbed_{ld}"] for f in filters) for ld in loads]
            verdict = "holds" if sum(wins) > len(wins) / 2 else "does not hold"
            out.append({"claim": "C5", "family": s, "verdict": verdict, "against": filters,
                        "detail": {ld: bool(w) for ld, w in zip(loads, wins)}})
    return out


# =============================================================================== write


def tidy_table(wide: pd.DataFrame, loads: Sequence[str]) -> pd.DataFrame:
    """tradeoff.csv: one row per design and load (family, parameters, lags, reductions)."""
    rows = []
    for r in wide.to_dict("records"):
        for ld in loads:
            rows.append({"family": r["family"], "point": int(r["point"]), "parameters": r["parameters"],
                         "delay_q_s": r["delay_q"], "delay_theta_s": r["delay_theta"], "phase_delay_s": r["phase_delay"],
                         "pitch_rate_time_delay_s": r["pitch_rate_time_delay"],
                         "pitch_rate_rise_time_s": r["pitch_rate_rise_time"], "pitch_rate_peak_rad_s": r["pitch_rate_peak"],
                         "attitude_dropback_rad": r["attitude_dropback"],
                         "load": ld, "peak_reduction_pct": r[f"peak_{ld}"], "absorbed_reduction_pct": r[f"absorbed_{ld}"]})
    return pd.DataFrame(rows)


def _fmt(x: float, digits: int = 2) -> str:
    return "-" if x is None or not np.isfinite(x) else f"{x:.{digits}f}"


def equal_lag_markdown(tp: TradeoffPlan, result: dict[str, Any]) -> str:
    """equal_lag.md: the paper's Tables A.2/A.3 at equal lag, and claims C2/C5 there."""
    from tabulate import tabulate

    loads = result["loads"]
    lag_words = LAG_WORDS[tp.spec.lag]
    basis = "peak total load (static 1 g load added)" if tp.study.metrics.peak == "total" else "peak load"
    lines = [
        "# Load reduction at equal signal lag",
        "",
        f"Lag measure: {lag_words}, averaged over the {len(tp.designs.nominal.mass_cases)} mass cases. "
        f"Reference design: `{tp.reference}`, lag {result['reference_lag']:.4g} s. For each lag and family: the design "
        "with the largest mean reduction of the peaks over the loads among those whose lag does not exceed it.",
        "",
    ]
    eq = result["equal_lag"]
    for k, target in enumerate(result["targets"]):
        sel = eq[eq["target"] == k]
        title = f"## Lag at most {target:.4g} s" + (f" (the lag of `{tp.reference}`)" if k == 0 else "")
        lines += [title, ""]
        if not len(sel):
            lines += ["No design of any family is this fast.", ""]
            continue
        fams = list(dict.fromkeys(sel["family"]))
        design = {f: sel[sel["family"] == f].iloc[0] for f in fams}
        lines.append("| family | design | lag [s] |")
        lines.append("|---|---|---|")
        for f in fams:
            lines.append(f"| {f} | {design[f]['parameters']} | {design[f]['lag_s']:.4g} |")
        lines.append("")
        for col, caption in (("peak_reduction_pct", f"Reduction of the {basis} [%] (Eq. 26, Table A.2 at equal lag)"),
                             ("absorbed_reduction_pct", "Reduction of the total absorbed load [%] (Eq. 27, Table A.3 at equal lag)")):
            body = [[ld] + [_fmt(float(sel[(sel['family'] == f) & (sel['load'] == ld)][col].iloc[0])) for f in fams] for ld in loads]
            lines += [f"{caption}:", "", tabulate(body, headers=["load"] + fams, tablefmt="github", disable_numparse=True), ""]
    lines += ["## Claims C2 and C5 at the reference design's lag", ""]
    if not result["claims"]:
        lines.append("Not evaluated (needs a shaper family and filter families with a design at that lag).")
    for c in result["claims"]:
        against = ", ".join(c["against"])
        where = ", ".join(f"{ld} {'yes' if ok else 'no'}" for ld, ok in c["detail"].items())
        if c["claim"] == "C2":
            lines.append(f"- **C2** ({c['family']} reduces the mode-driven peaks more than {against}, at equal lag): "
                         f"**{c['verdict']}** ({where}).")
        else:
            lines.append(f"- **C5** ({c['family']} reduces the total absorbed load more than every filter family, "
                         f"{against}, on most loads, at equal lag): **{c['verdict']}** ({where}).")
    lines.append("")
    lines.append(f"Mode-driven loads: {', '.join(result['mode_driven'])}.")
    return "\n".join(lines) + "\n"


def plot_front(wide: pd.DataFrame, paper: pd.DataFrame, load: str, lag_words: str, basis: str, reference: str):
    """Figure: reduction of *load* against lag, one line per family (its front), the study's designs marked."""
    import matplotlib

    from dzvload.report.figures import legend_below, new_figure
    from dzvload.report.styles import LOAD_TEX

    fig = new_figure(7.2, 3.9)
    axes = fig.subplots(1, 2)
    cmap = matplotlib.colormaps["tab10"]
    fams = list(dict.fromkeys(wide["family"]))
    handles, labels = [], []
    for ax, key, title in ((axes[0], "peak", f"(a) {basis}, Eq. 26"), (axes[1], "absorbed", "(b) total absorbed, Eq. 27")):
        col = f"{key}_{load}"
        for i, fam in enumerate(fams):
            g = wide[wide["family"] == fam]
            c = cmap(i % 10)
            ax.plot(g["lag"], g[col], ls="none", marker="o", ms=2.5, color=c, alpha=0.35)
            front = g[non_dominated(g["lag"].to_numpy(), g[col].to_numpy())].sort_values("lag")
            (h,) = ax.plot(front["lag"], front[col], color=c, lw=1.3, marker="o", ms=3.5)
            if key == "peak":
                handles.append(h)
                labels.append(fam)
        for j, r in enumerate(paper.to_dict("records")):
            mk = "*" if r["controller"] == reference else "D"
            (h,) = ax.plot(r["lag"], r[col], ls="none", marker=mk, ms=9 if mk == "*" else 5.5, mfc="white",
                           mec="black", mew=1.1, zorder=5)
            ax.annotate(r["controller"], (r["lag"], r[col]), xytext=(4, 3), textcoords="offset points", fontsize=6.5)
            if key == "peak" and j == 0:
                handles.append(h)
                labels.append("the study's designs (star: the reference design)")
        ax.set_xlabel(lag_words)
        ax.set_ylabel("reduction [%]")
        ax.set_title(title, loc="left")
    legend_below(fig, handles, labels, ncol=4)
    fig.suptitle(f"Wing-root {LOAD_TEX.get(load, load)}: reduction against signal lag, each family's front "
                 "(lines; dots: every design)")
    return fig


def write_outputs(tp: TradeoffPlan, result: dict[str, Any], out: Path) -> dict[str, Path]:
    """tradeoff.csv, fronts.csv, equal_lag.md, tradeoff.json, figures/front_<load>.png, report.html."""
    import json

    import matplotlib

    from dzvload.report.figures import RC, figure_bytes
    from dzvload.sweep.store import atomic_write_bytes

    loads = result["loads"]
    out.mkdir(parents=True, exist_ok=True)
    written: dict[str, Path] = {}

    def put(name: str, data: bytes) -> None:
        atomic_write_bytes(out / name, data)
        written[name] = out / name

    table = tidy_table(result["designs"], loads)
    put("tradeoff.csv", table.to_csv(index=False, float_format="%.6g", lineterminator="\n").encode())
    put("fronts.csv", result["fronts"].to_csv(index=False, float_format="%.6g", lineterminator="\n").encode())
    put("equal_lag.csv", result["equal_lag"].to_csv(index=False, float_format="%.6g", lineterminator="\n").encode())
    md = equal_lag_markdown(tp, result)
    put("equal_lag.md", md.encode())
    summary = {
        "lag": tp.spec.lag, "reference": tp.reference, "reference_lag_s": result["reference_lag"],
        "targets_s": result["targets"], "families": [f.name for f in tp.families],
        "designs": int(len(result["designs"])), "mass_cases": [mc.id for mc in tp.designs.nominal.mass_cases],
        "claims": result["claims"], "mode_driven": result["mode_driven"],
    }
    put("tradeoff.json", (json.dumps(summary, indent=2, sort_keys=True) + "\n").encode())
    (out / "figures").mkdir(exist_ok=True)
    basis = "peak total load" if tp.study.metrics.peak == "total" else "peak load"
    pngs = []
    with matplotlib.rc_context(RC):
        for ld in loads:
            fig = plot_front(result["designs"], result["paper"], ld, LAG_WORDS[tp.spec.lag], basis, tp.reference)
            data = figure_bytes(fig, "png")
            put(f"figures/front_{ld}.png", data)
            pngs.append((ld, data))
    put("report.html", report_html(tp, md, pngs).encode())
    return written


def report_html(tp: TradeoffPlan, md: str, pngs: Sequence[tuple[str, bytes]]) -> str:
    """The trade-off's report.html: the equal-lag tables and claims, and a figure per load."""
    import base64
    import html

    from dzvload.report.html import markdown_to_html

    parts = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
             f"<title>dzvload trade-off: {html.escape(tp.study.name or 'study')}</title>",
             "<style>body{font-family:sans-serif;max-width:60em;margin:2em auto;padding:0 1em}"
             "table{border-collapse:collapse}td,th{border:1px solid #bbb;padding:.2em .5em;text-align:right}"
             "img{max-width:100%}</style></head><body>",
             markdown_to_html(md), "<h2>Reduction against lag, per load</h2>"]
    for ld, data in pngs:
        b64 = base64.b64encode(data).decode("ascii")
        parts.append(f'<figure><img alt="front {html.escape(ld)}" src="data:image/png;base64,{b64}">'
                     f"<figcaption>{html.escape(ld)}: each family's designs (dots) and front (line), the study's "
                     "designs marked.</figcaption></figure>")
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"
