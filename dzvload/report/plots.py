"""Figures of a study, drawn from its results directory (matplotlib, Agg, no pyplot state).

:func:`draw_all` reads a results directory written by ``dzvload run`` (``timeseries.npz``,
``metrics.csv``, ``study.yaml``, ``study_resolved.json``, ``manifest.json``) and writes
the figures into ``<results>/figures/``, then the self-contained ``report.html``
(:mod:`dzvload.report.html`). Nothing is simulated: time histories come from
``timeseries.npz``; frequency responses, feed-forward outputs and shaper sensitivities
need the plants and the feed-forward elements, which are re-resolved from the saved study
(``study_resolved.json``: ``study.yaml`` validated, with absolute input paths) by
:func:`dzvload.run.resolve_results` (models and designs only, no simulation).

Figures (``NAME`` for ``dzvload plot --figure``; the paper's figure in brackets):

- ``design_graph`` (Fig. 1): gain A and normalised delay T·w0 of the D^alpha ZV shapers
  versus zeta, alpha = 0 ... 1.
- ``plant_freqresp`` (Fig. 7): |G(jw)| elevator -> eta_z law of every mass case, modes
  marked, with a zoom on the modes.
- ``freqresp`` (Fig. 9): |G(jw) FF(jw)| of every mass case with each controller.
- ``controllers`` (Fig. 8): each element's output for the study's manoeuvre, and its exact
  frequency response (magnitude, phase delay; delays included, no Padé).
- ``loads`` (Figs. 10-12): wing-root Fx ... Mz against time, normalised to the SAS-only
  peak, one figure per chosen mass case (default 1, 4, 7).
- ``total_absorbed`` (Fig. 13): the construction of the total absorbed load (Eq. 27).
- ``rigid_body`` (Fig. A.14): eta_z law, pitch rate and pitch angle.
- ``sensitivity``: residual vibration of the study's shapers versus w/w0, with the mass
  cases' mode frequencies marked.
- ``reductions`` (beyond the paper): average peak, total-absorbed and damage-equivalent
  load reductions per load and controller, with the spread over the mass cases.
- ``envelope_poles`` (Fig. 3a; a study over flight points): the poles near the origin of
  every mass case at every flight point, bare airframe and loop (``envelope_poles.csv``).
- ``envelope_map`` (a study over flight points): each controller's reduction, averaged over
  the loads and mass cases, on a Mach-altitude map (``metrics.csv``, ``flight_points.csv``).

Every controller keeps one colour in every figure (SAS-only blue, Butterworth amber,
Bessel green, notch magenta, DZV red as in the paper, others from a fixed palette in
study order). Quantities are shown in kN, kN·m, deg, deg/s; SI inside. Output bytes
are deterministic: no timestamps or version strings in the files.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable, Optional, Sequence

import numpy as np

from dzvload.errors import DzvloadError, InputError
from dzvload.report.figures import (
    FORMATS,
    RC,
    figure_bytes,
    figure_png_bytes,
    plot_controllers,
    plot_design_graph,
    plot_freqresp_with_controllers,
    plot_loads,
    plot_plant_freqresp,
    plot_reductions,
    plot_rigid_body,
    plot_sensitivity,
    plot_total_absorbed,
)
from dzvload.report.reading import Results, load_results
from dzvload.report.styles import (
    KIND_COLOURS,
    LOADS,
    mass_case_label,
    study_styles,
)

#: Figure names and one-line captions, in drawing order.
FIGURES: dict[str, str] = {
    "design_graph": "Design graph of the D^alpha ZV shapers (cf. paper Fig. 1)",
    "plant_freqresp": "Elevator to eta_z law frequency response of every mass case (cf. paper Fig. 7)",
    "freqresp": "Elevator to eta_z law with each feed-forward element, every mass case (cf. paper Fig. 9)",
    "controllers": "Feed-forward elements: manoeuvre response and exact frequency response (cf. paper Fig. 8)",
    "loads": "Normalised wing-root loads (cf. paper Figs. 10-12)",
    "total_absorbed": "Construction of the total absorbed load, Eq. 27 (cf. paper Fig. 13)",
    "rigid_body": "eta_z law, pitch rate and pitch angle (cf. paper Fig. A.14)",
    "sensitivity": "Residual vibration of the study's shapers against frequency error",
    "reductions": "Average load reductions per controller (summary of Tables A.2, A.3 and fatigue)",
    "envelope_poles": "Poles of every mass case at every flight point, bare and in the loop (cf. paper Fig. 3a)",
    "envelope_map": "Each controller's load reduction on a Mach-altitude map of the flight points",
}

#: Figures of a study over flight points only (left out of a one-point study's draw).
ENVELOPE_FIGURES = ("envelope_poles", "envelope_map")


DEFAULT_MASS_CASES = ("1", "4", "7")


class FigureUnavailable(Exception):
    """A figure cannot be drawn from these results (the reason is its message)."""


@dataclass
class Drawn:
    """One drawn figure: its name, file stem, caption, written path and PNG bytes."""

    name: str
    stem: str
    caption: str
    path: Path
    png: bytes


class _Context:
    """What the figure builders share: the results, styles, chosen mass cases, resolved study."""

    def __init__(self, results: Results, mass_cases: Sequence[str] | None, resolved: Any = None):
        self.results = results
        self.reference, self.styles = study_styles(results.resolved, results.controllers)
        self.mass_cases = _choose_mass_cases(results.mass_cases, mass_cases)
        self._resolved: Any = resolved
        self._resolve_error: str | None = None
        self._plant_w: np.ndarray | None = None
        self._plant_g: dict[str, np.ndarray] = {}

    def plant_responses(self, w: np.ndarray) -> dict[str, np.ndarray]:
        """Elevator -> eta_z law of every mass case on *w* (computed once for the figures that share *w*)."""
        if self._plant_w is None or not np.array_equal(self._plant_w, w):
            self._plant_g = _plant_responses(self.resolved(), w)
            self._plant_w = np.array(w, copy=True)
        return self._plant_g

    # per-mass-case figures use this mass case when only one is drawn
    @property
    def focus_case(self) -> str:
        mcs = self.mass_cases
        return mcs[len(mcs) // 2]

    def resolved(self):
        """The study re-resolved (plants, elements; :func:`dzvload.run.resolve_results`); FigureUnavailable if not possible."""
        if self._resolved is None and self._resolve_error is None:
            try:
                self._resolved = _resolve_study(self.results)
            except (DzvloadError, ImportError, FileNotFoundError) as exc:
                self._resolve_error = f"the study could not be re-resolved ({exc})"
        if self._resolve_error is not None:
            raise FigureUnavailable(self._resolve_error)
        return self._resolved


def _choose_mass_cases(available: Sequence[str], wanted: Sequence[str] | None) -> list[str]:
    if wanted:
        bad = [str(m) for m in wanted if str(m) not in available]
        if bad:
            raise InputError("--mass-case", bad[0], f"one of the results' mass cases: {', '.join(available)}")
        return [str(m) for m in wanted]
    chosen = [m for m in DEFAULT_MASS_CASES if m in available]
    if chosen:
        return chosen
    if len(available) <= 3:
        return list(available)
    return [available[0], available[len(available) // 2], available[-1]]


def _resolve_study(results: Results):
    """Re-resolve plants and feed-forward elements from the saved study (no simulation)."""
    from dzvload.run import resolve_results

    return resolve_results(results.root, check=False)


def _need(ctx: _Context, mass_case: str, signals: Sequence[str]) -> dict[str, dict[str, np.ndarray]]:
    """``{controller: {signal: history}}`` of one mass case, only the controllers that have them."""
    out: dict[str, dict[str, np.ndarray]] = {}
    for c in ctx.results.controllers:
        got = {s: ctx.results.signal(mass_case, c, s) for s in signals}
        got = {s: v for s, v in got.items() if v is not None}
        if got:
            out[c] = got
    if ctx.reference not in out:
        missing = ", ".join(signals)
        raise FigureUnavailable(f"no recorded {missing} of the reference '{ctx.reference}' for mass case {mass_case}")
    return out


def _build_loads(ctx: _Context, mass_cases: Sequence[str] | None = None):
    items = []
    for mc in mass_cases or ctx.mass_cases:
        loads = _need(ctx, mc, LOADS)
        fig = plot_loads(ctx.results.time, loads, ctx.styles, mc, ctx.reference)
        items.append((f"loads_mc{mc}", fig, f"{mass_case_label(mc)}: wing-root forces and moments normalised to the "
                      f"SAS-only peak (cf. paper Figs. 10-12)."))
    return items


def most_oscillatory_load(results: Results, mass_case: str, reference: str) -> str:
    """The wing-root load whose reference response oscillates most (largest oscillation index).

    The oscillation index is :func:`dzvload.metrics.oscillation_index` (total variation over
    twice the range, minus 1); ties go to the first load of Fx ... Mz.
    """
    from dzvload.metrics import oscillation_index

    best, best_val = LOADS[0], -np.inf
    for load in LOADS:
        y = results.signal(mass_case, reference, load)
        if y is not None:
            v = float(oscillation_index(y))
            if np.isfinite(v) and v > best_val:
                best, best_val = load, v
    return best


def _build_total_absorbed(ctx: _Context, load: str | None = None):
    mc = ctx.focus_case
    load = load or most_oscillatory_load(ctx.results, mc, ctx.reference)
    hist = {c: v[load] for c, v in _need(ctx, mc, [load]).items()}
    fig = plot_total_absorbed(ctx.results.time, hist, ctx.styles, load, mc, ctx.reference)
    return [(f"total_absorbed_{load}_mc{mc}", fig,
             f"{mass_case_label(mc)}: construction of the total absorbed {load} (Eq. 27, cf. paper Fig. 13, which "
             f"shows Fx); {load} is the most oscillatory wing-root load of the SAS-only aircraft here.")]


def _build_rigid_body(ctx: _Context):
    mc = ctx.focus_case
    resp = _need(ctx, mc, ["eta_z_law", "q", "theta"])
    fig = plot_rigid_body(ctx.results.time, resp, ctx.styles, mc)
    return [(f"rigid_body_mc{mc}", fig, f"{mass_case_label(mc)}: η_z law, pitch rate and pitch angle "
             "(cf. paper Fig. A.14).")]


def _peak_metric(results: Results) -> str:
    met = results.resolved.get("metrics") if isinstance(results.resolved, dict) else None
    from dzvload.report.tables import peak_metric

    return peak_metric(met.get("peak") if isinstance(met, dict) else "incremental")


def reduction_table(results: Results, reference: str) -> dict[str, dict[str, dict[str, list[float]]]]:
    """Per-mass-case reductions [%] of the wing-root loads, for :func:`plot_reductions`.

    Peak (Eq. 26; incremental or total as the study's ``metrics.peak`` says) and total
    absorbed (Eq. 27) reductions are read from ``metrics.csv``, the numbers of Tables
    A.2/A.3, and so are the damage-equivalent-load reductions (``del_reduction``).

    Parameters
    ----------
    results : Results
    reference : str
        The SAS-only controller.

    Returns
    -------
    dict
        ``{"peak" | "total_absorbed" | "del": {controller: {load: [% per mass case]}}}``.
    """
    df = None
    path = results.root / "metrics.csv"
    if path.is_file():
        from dzvload.report.tables import read_metrics_csv, reference_rows

        df = reference_rows(read_metrics_csv(path))
    lookup: dict[tuple[str, str, str, str], float] = {}
    if df is not None:
        for r in df.itertuples(index=False):
            lookup[(str(r.metric), str(r.mass_case), str(r.controller), str(r.signal))] = float(r.value)
    metric_of = {"peak": _peak_metric(results), "total_absorbed": "absorbed_reduction", "del": "del_reduction"}
    ctrls = [c for c in results.controllers if c != reference]
    out: dict[str, dict[str, dict[str, list[float]]]] = {k: {} for k in metric_of}
    for key, metric in metric_of.items():
        for c in ctrls:
            per_load: dict[str, list[float]] = {}
            for load in LOADS:
                vals = [lookup[(metric, mc, c, load)] for mc in results.mass_cases if (metric, mc, c, load) in lookup]
                if vals:
                    per_load[load] = vals
            if per_load:
                out[key][c] = per_load
    return {k: v for k, v in out.items() if v}


def _build_reductions(ctx: _Context):
    table = reduction_table(ctx.results, ctx.reference)
    if not table:
        raise FigureUnavailable("no wing-root load reductions in metrics.csv or the time histories")
    basis = "total load" if _peak_metric(ctx.results) == "peak_total_reduction" else "incremental load"
    titles = {"peak": f"(a) peak {basis}, Eq. 26 (Table A.2)",
              "total_absorbed": "(b) total absorbed load, Eq. 27 (Table A.3)",
              "del": "(c) damage-equivalent load (rainflow, Wöhler m = 4, N_eq = 1 per run)"}
    styles = {c: s for c, s in ctx.styles.items() if c != ctx.reference}
    fig = plot_reductions(table, styles, titles)
    return [("reductions", fig, "Average reduction of the wing-root loads against the SAS-only aircraft over the "
             "mass cases (bars), with the range over the mass cases (whiskers); beyond the paper: panel (c), fatigue.")]


def _envelope(ctx: _Context):
    from dzvload.report.envelope import read_envelope

    got = read_envelope(ctx.results.root)
    if got is None:
        raise FigureUnavailable("the study has one flight point (no flight_points.csv, envelope_poles.csv)")
    return got


def _build_envelope_poles(ctx: _Context):
    import matplotlib

    from dzvload.report.envelope import plot_poles

    _, poles = _envelope(ctx)
    cmap = matplotlib.colormaps["viridis"]
    mcs = list(dict.fromkeys(poles["mass_case"]))
    colours = {mc: matplotlib.colors.to_hex(cmap(i / max(len(mcs) - 1, 1) * 0.85)) for i, mc in enumerate(mcs)}
    return [("envelope_poles", plot_poles(poles, colours),
             "Poles near the origin of every mass case at every flight point: the bare airframe (crosses; right of the "
             "black line unstable) and the loop with its SAS/CAS (circles) (cf. paper Fig. 3a).")]


def _build_envelope_map(ctx: _Context):
    from dzvload.report.envelope import plot_map, scores
    from dzvload.report.tables import read_metrics_csv

    points, _ = _envelope(ctx)
    if points["mach"].isna().any() or points["altitude_m"].isna().any():
        raise FigureUnavailable("the plants' meta do not say where every flight point flies (Mach, altitude)")
    df = read_metrics_csv(ctx.results.root / "metrics.csv")
    loads = [ld for ld in LOADS if ld in set(df["signal"])]
    ctrls = [c for c in ctx.results.controllers if c != ctx.reference]
    names = list(points["flight_point"])
    peak = _peak_metric(ctx.results)
    titles = {peak: "peak", "absorbed_reduction": "total absorbed"}
    values = {m: scores(df, m, loads, ctrls, names) for m in titles}
    return [("envelope_map", plot_map(values, points, ctrls, titles),
             "Each controller's reduction (Eq. 26) of the peak (top) and the total absorbed (bottom) wing-root loads, "
             "averaged over the loads and the mass cases, at every flight point.")]


def _build_design_graph(ctx: _Context):
    from dzvload.shapers.distributed import FIG1_ALPHAS, design_graph

    zetas = [i / 100 for i in range(96)]  # 0 ... 0.95
    rows = design_graph(zetas, FIG1_ALPHAS)
    data: dict[float, dict[str, np.ndarray]] = {}
    for alpha in FIG1_ALPHAS:
        sel = [r for r in rows if r["alpha"] == alpha]
        data[float(alpha)] = {"zeta": np.array([r["zeta"] for r in sel]), "A": np.array([r["A"] for r in sel]),
                              "Tw0": np.array([r["T_omega0"] for r in sel])}
    fig = plot_design_graph(data)
    return [("design_graph", fig, "Design graph of the D^α ZV shapers: gain A and normalised delay T·ω₀ "
             "against the damping ratio ζ of the cancelled mode, α = 0 (DZV) … 1 (ZV) (cf. paper Fig. 1).")]


def _frequency_grid(modes: Iterable[float]) -> np.ndarray:
    w = np.logspace(-1, 2, 1500)
    return np.unique(np.concatenate([w, np.asarray(list(modes), dtype=float)]))


def _design_frequency(ctrl) -> float | None:
    """The frequency an element was designed for [rad/s]: ``omega`` of its spec, else its cancelled mode."""
    omega = getattr(ctrl.spec, "omega", None)
    if omega is not None:
        return float(omega)
    el = ctrl.element
    mode = el.cancelled_mode() if el is not None and hasattr(el, "cancelled_mode") else None
    return float(mode.omega) if mode is not None else None


def _design_frequencies(ctrl) -> list[float]:
    """Every mode an element acts on [rad/s]: a shaper's cancelled modes (all stages), a filter's omega."""
    el = ctrl.element
    if el is not None and hasattr(el, "cancelled_modes"):
        return sorted(float(m.omega) for m in el.cancelled_modes())
    w = _design_frequency(ctrl)
    return [w] if w else []


def _modes_by_case(ctx: _Context, res) -> dict[str, list[float]]:
    """Elastic modes [rad/s] of each mass case's loop (:meth:`dzvload.sim.ClosedLoop.elastic_modes`)."""
    return {mc.id: mc.loop.elastic_modes() for mc in res.mass_cases}


def _plant_responses(res, w: np.ndarray) -> dict[str, np.ndarray]:
    """Pilot signal -> eta_z law of every mass case's loop (the study's SAS/CAS with the actuator,
    its limits removed: :meth:`dzvload.sim.ClosedLoop.linear_matrices`), exact on *w*."""
    out = {}
    for mc in res.mass_cases:
        if "eta_z_law" not in mc.plant.outputs:
            raise FigureUnavailable(f"the model of mass case {mc.id} has no eta_z law (Eq. 17: nz_tip_left, "
                                    "nz_tip_right and nz_cg, or eta_z_law itself)")
        out[mc.id] = mc.loop.freqresp(w, "eta_z_law")
    return out


def _element_responses(res, w: np.ndarray) -> dict[str, np.ndarray]:
    out = {}
    for c in res.controllers:
        out[c.label] = np.ones(w.shape, dtype=complex) if c.element is None else np.asarray(c.element.freqresp(w))
    return out


def _build_plant_freqresp(ctx: _Context):
    res = ctx.resolved()
    modes = _modes_by_case(ctx, res)
    w = _frequency_grid(m for ms in modes.values() for m in ms)
    fig = plot_plant_freqresp(w, ctx.plant_responses(w), modes)
    return [("plant_freqresp", fig, "Frequency response from the pilot's elevator command to the η_z law (Eq. 17) of "
             "the aircraft in its loop (SAS/CAS and actuator, limits removed: the paper's original aircraft), every "
             "mass case; triangles mark the elastic modes of the loop (cf. paper Fig. 7).")]


def _build_freqresp(ctx: _Context):
    res = ctx.resolved()
    modes = _modes_by_case(ctx, res)
    w = _frequency_grid(m for ms in modes.values() for m in ms)
    ff = _element_responses(res, w)
    fig = plot_freqresp_with_controllers(w, ctx.plant_responses(w), ff, modes, ctx.styles)
    return [("freqresp", fig, "|G(jω)·FF(jω)| from the pilot's elevator command to the η_z law with each feed-forward "
             "element ahead of the loop (SAS/CAS and actuator, limits removed), every mass case; dotted lines: elastic "
             "modes of the loop (cf. paper Fig. 9).")]


def _build_controllers(ctx: _Context):
    res = ctx.resolved()
    designs = sorted({round(f, 6) for c in res.controllers for f in _design_frequencies(c)})
    w = _frequency_grid(designs)
    mc = ctx.focus_case
    t = ctx.results.time
    outputs = {}
    computed = None
    for c in res.controllers:
        y = ctx.results.signal(mc, c.label, "feedforward")
        if y is None:
            if computed is None:
                from dzvload.run import feedforward_outputs

                computed = feedforward_outputs(res)
            y = np.interp(t, res.time, computed[c.label])
        outputs[c.label] = y
    pilot = ctx.results.signal(mc, ctx.reference, "pilot")
    if pilot is None:
        pilot = np.interp(t, res.time, res.pilot)
    fig = plot_controllers(t, pilot, outputs, w, _element_responses(res, w), ctx.styles, designs)
    return [("controllers", fig, "Feed-forward elements: (a) output for the study's manoeuvre; (b) exact magnitude "
             "and (c) phase delay of FF(jω), delays included (cf. paper Fig. 8).")]


def _build_sensitivity(ctx: _Context):
    res = ctx.resolved()
    shapers = [c for c in res.controllers if c.element is not None and hasattr(c.element, "sensitivity")]
    if not shapers:
        raise FigureUnavailable("the study has no shaper")
    # one reference frequency for all: the design frequency of the shaper in the DZV colour,
    # else the lowest design frequency
    designs = {c.label: _design_frequency(c) for c in shapers}
    main = [c.label for c in shapers if ctx.styles[c.label].color == KIND_COLOURS["dzv"] and designs[c.label]]
    omega0 = designs[main[0]] if main else min(w for w in designs.values() if w)
    modes = {mc.id: [w / omega0 for w in mc.loop.elastic_modes()] for mc in res.mass_cases}
    second = [ms[1] for ms in modes.values() if len(ms) > 1]
    hi = min(max(1.6, 1.15 * max(second)) if second else 1.6, 4.0)
    ratio = np.linspace(0.4, hi, 1201)
    curves = {c.label: 100.0 * np.asarray(c.element.sensitivity(ratio, omega0=omega0)) for c in shapers}
    fig = plot_sensitivity(ratio, curves, ctx.styles, modes, omega0)
    return [("sensitivity", fig, "Residual vibration of each shaper of the study against the frequency of the mode "
             f"(design damping, ω₀ = {omega0:.4g} rad/s), with the elastic mode frequencies of every mass case above.")]


_BUILDERS: dict[str, Callable[[_Context], list]] = {
    "design_graph": _build_design_graph,
    "plant_freqresp": _build_plant_freqresp,
    "freqresp": _build_freqresp,
    "controllers": _build_controllers,
    "loads": _build_loads,
    "total_absorbed": _build_total_absorbed,
    "rigid_body": _build_rigid_body,
    "sensitivity": _build_sensitivity,
    "reductions": _build_reductions,
    "envelope_poles": _build_envelope_poles,
    "envelope_map": _build_envelope_map,
}


#: Figures drawn from the re-resolved study (plants, elements), not only the time histories.
_NEED_RESOLVED = ("plant_freqresp", "freqresp", "controllers", "sensitivity")


def _tasks(names: Sequence[str], ctx: _Context) -> list[tuple[str, Optional[str]]]:
    """The drawing work in units a process takes whole: ``(figure name, mass case or None)``,
    the per-mass-case loads figures one unit each."""
    tasks: list[tuple[str, Optional[str]]] = []
    for name in names:
        tasks.extend([("loads", mc) for mc in ctx.mass_cases] if name == "loads" else [(name, None)])
    return tasks


def _workers(asked: int | None, n_tasks: int) -> int:
    import multiprocessing
    import os

    if asked is not None:
        if int(asked) < 1:
            raise InputError("--workers", asked, "an integer >= 1")
        n = int(asked)
    else:
        n = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    if "fork" not in multiprocessing.get_all_start_methods() or sys.platform == "darwin":
        return 1  # no fork (Windows), or fork unsafe with the system's frameworks (macOS)
    return max(1, min(n, n_tasks))


def _draw_task(ctx: _Context, task: tuple[str, Optional[str]], fmt: str, want_png: bool) -> list[tuple[str, Any]]:
    """Draw one unit of work: ``[(name, (stem, caption, file bytes, png bytes) or the reason it cannot be drawn)]``."""
    import matplotlib

    name, mass_case = task
    with matplotlib.rc_context(RC):
        try:
            items = _build_loads(ctx, [mass_case]) if mass_case is not None else _BUILDERS[name](ctx)
        except FigureUnavailable as exc:
            return [(name, str(exc))]
        out: list[tuple[str, Any]] = []
        for stem, fig, caption in items:
            data = figure_bytes(fig, fmt)
            png = b"" if not want_png else (data if fmt == "png" else figure_png_bytes(fig))
            out.append((name, (stem, caption, data, png)))
    return out


_SHARED: dict[str, Any] = {}


def _worker_init(parent_pid: int) -> None:
    """A drawing worker: dies with its parent (:mod:`dzvload.guard`); Ctrl-C and SIGTERM are
    the parent's to handle (it cancels the work and cleans up), so the worker ignores the
    terminal's SIGINT and ends quietly on SIGTERM."""
    import signal

    from dzvload.guard import die_with_parent

    die_with_parent(parent_pid)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _draw_shared(index: int) -> list[tuple[str, Any]]:
    """A forked worker's unit of work (the context was inherited, not pickled), on one BLAS
    thread (the workers share the cores)."""
    from dzvload.blas import single_thread

    ctx, tasks, fmt, want_png = _SHARED["job"]
    with single_thread():
        return _draw_task(ctx, tasks[index], fmt, want_png)


def _draw_in_processes(ctx: _Context, tasks, fmt: str, want_png: bool, n: int, tick: Callable[[int], None]) -> list:
    import multiprocessing
    import os
    from concurrent.futures import ProcessPoolExecutor, as_completed

    # imported and the font list loaded once, here, for every worker to inherit
    import matplotlib.backends.backend_agg  # noqa: F401
    import matplotlib.figure  # noqa: F401
    import matplotlib.font_manager  # noqa: F401

    order = sorted(range(len(tasks)), key=lambda i: -_COST.get(tasks[i][0], 1.0))
    _SHARED["job"] = (ctx, tasks, fmt, want_png)
    pool = ProcessPoolExecutor(max_workers=n, mp_context=multiprocessing.get_context("fork"),
                               initializer=_worker_init, initargs=(os.getpid(),))
    try:
        futures = {i: pool.submit(_draw_shared, i) for i in order}
        for k, _ in enumerate(as_completed(futures.values()), start=1):
            tick(k)
        return [futures[i].result() for i in range(len(tasks))]
    finally:  # an interrupt or an error: the figures not started are cancelled, those drawn awaited
        pool.shutdown(wait=True, cancel_futures=True)
        _SHARED.clear()


#: Relative drawing time of one figure (measured on the built-in aircraft's study), to hand
#: the longest work out first.
_COST = {"freqresp": 1.3, "plant_freqresp": 1.3, "reductions": 1.6, "loads": 1.1, "design_graph": 1.0,
         "controllers": 0.9, "rigid_body": 0.9, "total_absorbed": 0.7, "sensitivity": 0.6}


def draw_all(results_dir: str | Path, figures: Iterable[str] | None = None, fmt: str = "png",
             mass_cases: Sequence[str] | None = None, html: bool = True, resolved: Any = None,
             workers: int | None = None, timeseries: Any = None,
             progress: Callable[[int, int], None] | None = None,
             selection: Sequence[str] | None = None) -> list[Path]:
    """Draw the figures of a results directory into ``<results>/figures/`` (and report.html).

    Parameters
    ----------
    results_dir : str or Path
        Results directory (``dzvload run`` passes its temporary directory before moving it).
    figures : iterable of str, optional
        Names from :data:`FIGURES`; default all of them. A figure asked for by name that
        cannot be drawn is an error; with the default, such a figure is left out and the
        reason is given in report.html.
    fmt : str
        ``png`` (default), ``svg`` or ``pdf``.
    mass_cases : sequence of str, optional
        Mass cases of the per-mass-case figures (default 1, 4, 7 where present; the middle
        one of them for the single-mass-case figures).
    html : bool
        Write ``report.html`` (only when all figures are drawn).
    resolved : dzvload.run.Resolved, optional
        The resolved study of these results, to save re-resolving it from
        ``study_resolved.json`` (plants and elements are only read, never changed).
    workers : int, optional
        Processes that draw (default: one per available core, at most one per figure;
        1 draws in this process). Each figure is drawn whole in one process and only this
        process writes files, so the bytes are those of a serial draw. Parallel drawing
        forks (POSIX with ``fork``); elsewhere the figures are drawn here one by one.
    timeseries : mapping, optional
        The arrays of the directory's ``timeseries.npz`` as written (saves reading it back).
    progress : callable, optional
        Called as ``progress(done, total)`` after each unit of drawing work.
    selection : sequence of str, optional
        With ``figures`` None: the figures of the full draw (a study's ``report.figures``;
        default all), drawn as by the default; report.html names the others and the
        command that draws them.

    Returns
    -------
    list of Path
        The files written, in drawing order (report.html last).

    Raises
    ------
    InputError
        Not a results directory, unknown figure name or format, unknown mass case, or a
        figure asked for by name that these results cannot give.
    """
    if fmt not in FORMATS:
        raise InputError("--format", fmt, f"one of {', '.join(FORMATS)}")
    explicit = figures is not None
    names = list(dict.fromkeys(figures)) if explicit else list(FIGURES)
    for name in names:
        if name not in FIGURES:
            raise InputError("--figure", name, f"one of {', '.join(FIGURES)}")
    left_out: list[str] = []
    if not explicit and selection is not None:
        for name in selection:
            if name not in FIGURES:
                raise InputError("report.figures", name, f"one of {', '.join(FIGURES)}")
        left_out = [n for n in names if n not in selection]
        names = [n for n in names if n in selection]
    results = load_results(results_dir, timeseries)
    if not explicit and not (results.root / "flight_points.csv").is_file():   # one flight point: nothing to map
        names = [n for n in names if n not in ENVELOPE_FIGURES]
        left_out = [n for n in left_out if n not in ENVELOPE_FIGURES]
    ctx = _Context(results, mass_cases, resolved)
    outdir = results.root / "figures"
    outdir.mkdir(exist_ok=True)
    if not explicit:  # a full redraw replaces every figure: no stale file of another selection stays
        for old in sorted(outdir.iterdir()):
            if old.is_file() and old.suffix.lstrip(".") in FORMATS:
                old.unlink()
    want_png = html and not explicit
    tasks = _tasks(names, ctx)
    if any(name in _NEED_RESOLVED for name, _ in tasks):
        try:  # once, before the work is shared out
            ctx.resolved()
        except FigureUnavailable:
            pass
    n = _workers(workers, len(tasks))
    tick = (lambda k: progress(k, len(tasks))) if progress is not None else (lambda k: None)
    if n > 1:
        done = _draw_in_processes(ctx, tasks, fmt, want_png, n, tick)
    else:
        done = []
        for task in tasks:
            done.append(_draw_task(ctx, task, fmt, want_png))
            tick(len(done))
    drawn: list[Drawn] = []
    skipped: dict[str, str] = {}
    for got in done:  # in task order: files, report.html and the error are those of a serial draw
        for name, item in got:
            if isinstance(item, str):
                if explicit:
                    raise InputError("--figure", name, f"a figure these results can give: {item}") from None
                skipped.setdefault(name, item)
                continue
            stem, caption, data, png = item
            path = (outdir / stem).with_suffix(f".{fmt}")
            path.write_bytes(data)
            drawn.append(Drawn(name, stem, caption, path, png))
    written = [d.path for d in drawn]
    if html and not explicit:
        from dzvload.report.html import write_report

        written.append(write_report(results.root, drawn, skipped, styles=ctx.styles, reference=ctx.reference,
                                    left_out={n: FIGURES[n] for n in left_out}))
    return written
