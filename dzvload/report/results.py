"""Assemble the files of a results directory from a run (see :mod:`dzvload.report.writer`)."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any, Optional

import numpy as np

from dzvload.digests import sha256_bytes, sha256_file
from dzvload.outputs import commit
from dzvload.report import manifest as man
from dzvload.report import tables
from dzvload.report.writer import dump_json, write_npz


def data_files(peak_metric: str) -> tuple[str, ...]:
    """Files written by :func:`write_results` (before figures), in writing order.

    The Table A.2 files are named after their metric (:func:`dzvload.report.tables.peak_metric`).
    """
    return ("metrics.csv", f"{peak_metric}.csv", f"{peak_metric}.md", "absorbed_reduction.csv",
            "absorbed_reduction.md", "modes.csv", "units.json", "timeseries.npz", "study.yaml",
            "study_resolved.json", "report.md")


def _roles(res) -> dict[str, list[str]]:
    spec = res.study.report.roles
    auto = {
        "shaper": [c.label for c in res.controllers if c.kind == "shaper"],
        "butterworth": [c.label for c in res.controllers if c.kind == "butterworth"],
        "bessel": [c.label for c in res.controllers if c.kind == "bessel"],
        "notch": [c.label for c in res.controllers if c.kind == "notch"],
    }
    return {k: list(getattr(spec, k)) if getattr(spec, k) is not None else v for k, v in auto.items()}


def _summary(res, study_name: str) -> list[str]:
    st = res.study
    m = st.maneuver
    ac = st.aircraft
    aircraft = f"built-in {ac.builtin}" if hasattr(ac, "builtin") else "model files"
    a = st.actuator.elevator
    mcs = ", ".join(f"{mc.id} ({mc.name})" for mc in res.mass_cases)
    points = ""
    if res.envelope:
        points = f" x {len(res.envelope)} flight points"
        mcs += f"; flight points {', '.join(p.flight_point.name for p in res.envelope)} (reference {res.flight_point.name})"
    return [
        f"Study `{study_name}`: {len(res.mass_cases)} mass cases{points} x {len(res.controllers)} controllers = {res.n_cases} cases, "
        f"one batched simulation{' per flight point' if res.envelope else ''}.",
        f"Aircraft: {aircraft}; mass cases {mcs}.",
        f"Loop: {st.loop.type.upper()}; elevator actuator tau = {a.tau_s:g} s, rate limit {a.rate_limit_deg_s:g} deg/s, "
        f"position {a.min_deg:g} .. {a.max_deg:g} deg.",
        f"Manoeuvre: {m.type} ({', '.join(f'{k}={v}' for k, v in m.model_dump().items() if k != 'type')}).",
        f"Grid: {st.simulation.duration_s:g} s, dt = {st.simulation.dt_s:g} s ({res.time.size} samples).",
        "Controllers: " + ", ".join(f"`{c.label}` ({c.kind})" for c in res.controllers) + ".",
    ]


def _aircraft_words(res) -> str:
    """The study's aircraft in words: the built-in model's name, or the model files."""
    ac = res.study.aircraft
    if hasattr(ac, "builtin"):
        what = {"bwb_fem": "the project's aeroelastic-chain BWB (configs/aircraft/bwb_fem.yaml, strip theory)",
                "nacre_bwb_surrogate": "the project's documented surrogate BWB (configs/aircraft/nacre_bwb_surrogate.yaml)"}
        return f"built-in `{ac.builtin}`, " + what.get(ac.builtin, "a built-in model")
    files = sorted({(Path(i["path"]).name, i["sha256"][:12]) for i in res.inputs
                    if i["role"].startswith(("aircraft", "mass_cases"))})
    if not files:
        return "the study's model files"
    return "the model files " + ", ".join(f"`{n}` (SHA-256 {h}...)" for n, h in files)


def _model_check_words(res) -> str:
    """The plants' build checks against their GAFs (their meta ``build_check``, as
    ``dzvload model build`` writes it), in one sentence; empty when no plant carries one."""
    mcs = [mc for p in (res.envelope or [res]) for mc in p.mass_cases]
    checked = [(mc, mc.plant.meta["build_check"]) for mc in mcs if "build_check" in (getattr(mc.plant, "meta", None) or {})]
    if not checked:
        return ""

    def where(mc):
        return f"mass case {mc.id}" + (f" at {mc.flight_point}" if mc.flight_point else "")

    def written(chk):     # the model the study flies: the reduced one where the build reduced it
        return chk.get("reduced_response_error_max", chk["response_error_max"]), \
            chk.get("reduced_response_error_worst_output", chk["response_error_worst_output"])

    mc, chk = max(checked, key=lambda c: written(c[1])[0])
    err, out = written(chk)
    failed = [where(m) for m, c in checked if not c["passed"]]
    flut = [c["flutter_speed_difference"] for _, c in checked if c["flutter_speed_difference"] is not None]
    text = (f"The build's check of each plant against its own GAFs (`dzvload model build`): "
            f"{len(checked) - len(failed)} of {len(checked)} passed"
            + (f" (failed: {', '.join(failed)})" if failed else "")
            + f"; the largest elevator-response difference {100 * err:.1f} % of the peak ({out}, {where(mc)}; "
            f"at most {100 * chk['response_tolerance']:g} %)")
    if flut:
        text += f", the largest flutter-speed difference from the p-k solution {100 * max(flut):.1f} %"
    return text + "."


def _aircraft_table(res) -> str:
    """One Markdown row per mass case: fuel, loop gains, its lightly damped modes, its 1 g loads."""
    from tabulate import tabulate

    def loads_text(mc):
        if not mc.static_loads:
            return "none given"
        return ", ".join(f"{k} {v / 1e3:.4g} {'kN' if k.startswith('F') else 'kN m'}" for k, v in mc.static_loads.items())

    def modes_text(mc):
        light = [(w, z) for w, z in mc.modes if z < 0.3][:3]
        return ", ".join(f"{w:.3g} ({z:.3f})" for w, z in light) or "-"

    rows = [[mc.id, mc.name, "-" if mc.fuel_fraction is None else f"{mc.fuel_fraction:g}",
             ", ".join(f"{k} {v:.4g}" for k, v in mc.gains.items()), modes_text(mc), loads_text(mc)]
            for mc in res.mass_cases]
    gains = "k_alpha [rad/rad], k_q [s]" if res.study.loop.type == "sas" else "kp, ki, k_alpha"
    return tabulate(rows, headers=["mass case", "name", "fuel fraction", f"gains ({gains})",
                                   "closed-loop modes, zeta < 0.3: omega [rad/s] (zeta)", "1 g wing-root loads"],
                    tablefmt="github", disable_numparse=True)


def _element_line(c) -> str:
    """One line describing a controller's element: transfer function, cancelled modes, DC gain."""
    el = c.element
    if el is None:
        return f"`{c.label}`: no feed-forward element (reference)."
    parts = [f"`{c.label}` ({c.kind})"]
    tf = getattr(el, "transfer_function", None)
    if callable(tf):
        try:
            parts.append(f"S(s) = {tf()}")
        except Exception:  # noqa: BLE001 - description only
            pass
    elif hasattr(el, "num") and hasattr(el, "den"):
        parts.append(f"num {[float(f'{x:.6g}') for x in el.num]}, den {[float(f'{x:.6g}') for x in el.den]}")
    modes = getattr(el, "cancelled_modes", None)
    if callable(modes):
        try:
            ms = modes()
        except Exception:  # noqa: BLE001 - description only
            ms = []
        if ms:
            parts.append("cancels " + ", ".join(f"{m.omega:.4g} rad/s (zeta {m.zeta:.3g})" for m in ms))
    dur = getattr(el, "duration", None)
    if isinstance(dur, (int, float)):
        parts.append(f"duration {dur:.4g} s")
    dc = getattr(el, "dc_gain", None)
    if isinstance(dc, (int, float)):
        parts.append(f"DC gain {dc:.6g}")
    return "; ".join(parts) + "."


def _envelope_files(res, df_all, peak_metric: str, peak_title: str, abs_title: str, basis: str, roles) -> dict:
    """What a study over flight points adds to its results directory (:mod:`dzvload.report.envelope`):
    ``{relative path: writer(path)}``, and the report section under the key ``None``."""
    from dzvload.report import envelope as env

    st = res.study
    ref = res.reference
    ffs = [c.label for c in res.controllers if c.label != ref]
    names = [p.flight_point.name for p in res.envelope]
    point_infos = [p.flight_point for p in res.envelope]
    files: dict = {}
    for p in res.envelope:
        name = p.flight_point.name
        sub = tables.at_point(df_all, name)
        mcs = [mc.id for mc in p.mass_cases]
        for metric, title, note in ((peak_metric, peak_title, f"Peaks of the {basis}; reference `{ref}`; flight point {name}."),
                                    ("absorbed_reduction", abs_title, f"Reference `{ref}`; flight point {name}.")):
            tab = tables.reduction_table(sub, metric, st.metrics.loads, mcs, ffs)
            files[f"flight_points/{name}/{metric}.csv"] = (
                lambda path, tab=tab, title=title, note=note: tables.write_reduction_table(
                    tab, path, path.with_suffix(".md"), title, note))
            files[f"flight_points/{name}/{metric}.md"] = None  # written with its CSV
        files[f"flight_points/{name}/modes.csv"] = lambda path, p=p: path.write_text(_modes_csv(p), encoding="utf-8")
    metrics = {peak_metric: "peak", "absorbed_reduction": "total absorbed"}
    summary = env.summary_frame(df_all, list(metrics), st.metrics.loads, ffs, names[0])
    summary_md = env.summary_markdown(summary, {peak_metric: f"{peak_title}", "absorbed_reduction": abs_title}, names[0])
    poles = env.poles_frame(res.envelope)
    csv = {"index": False, "float_format": tables.FLOAT_FORMAT, "na_rep": "nan", "lineterminator": "\n"}
    files[env.POINTS_CSV] = lambda path: env.points_frame(point_infos).to_csv(path, **csv)
    files[f"{env.SUMMARY}.csv"] = lambda path: summary.to_csv(path, **csv)
    files[f"{env.SUMMARY}.md"] = lambda path: path.write_text(
        f"# Envelope summary: reductions [%] over every mass case and flight point\n\n{summary_md}\n", encoding="utf-8")
    files[env.POLES_CSV] = lambda path: poles.to_csv(path, **csv)
    c7 = env.claim_c7(df_all, metrics=metrics, loads=st.metrics.loads, points=names,
                      shapers=roles["shaper"], lowpass=roles["butterworth"] + roles["bessel"]) if st.report.claims else []
    files[None] = env.envelope_section(summary_md, c7, point_infos, poles, names[0])
    return files


def _modes_csv(res) -> str:
    lines = ["mass_case,mode,omega_rad_s,zeta,frequency_hz"]
    for mc in res.mass_cases:
        for k, (w, z) in enumerate(mc.modes):
            lines.append(f"{mc.id},{k + 1},{w:.10g},{z:.10g},{w / (2 * 3.141592653589793):.10g}")
    return "\n".join(lines) + "\n"


def _draw_plots(tmp: Path, res=None, timeseries=None, progress=None) -> Optional[str]:
    """Call the plotting helper if it exists; returns a note when it is absent."""
    import importlib

    try:
        plots = importlib.import_module("dzvload.report.plots")
    except ModuleNotFoundError as exc:
        if exc.name in ("dzvload.report.plots",):
            return "dzvload.report.plots not available"
        raise
    plots.draw_all(tmp, resolved=res, timeseries=timeseries, progress=progress,
                   selection=list(res.study.report.figures) if res is not None else None)
    return None


def write_results(
    res,
    out,
    rows: list[dict[str, Any]],
    target: Path,
    study_path: Path,
    study_text: str,
    *,
    plots: bool = True,
    timings: Optional[dict[str, float]] = None,
    force: bool = False,
    plot_progress=None,
) -> dict[str, float]:
    """Write every file of the results directory *target* atomically.

    Parameters
    ----------
    res : dzvload.run.Resolved
    out : dzvload.run.RunOutput
    rows : list of dict
        Tidy metrics (:func:`dzvload.run.compute_metrics`).
    target : Path
        Results directory.
    study_path : Path
        The study file (copied byte for byte as ``study.yaml``).
    study_text : str
        Its text (unused for the copy; kept for callers without a file).
    plots : bool
        Call :func:`dzvload.report.plots.draw_all` on the temporary directory.
    timings : dict, optional
        Stage timings so far [s]; ``write`` and ``plots`` are added.
    plot_progress : callable, optional
        ``plot_progress(done, total)`` as the figures are drawn.

    Returns
    -------
    dict
        The timings written to ``timings.json``.
    """
    from dzvload.report.words import ReportContext, build_report
    from dzvload.run import notch_frequency
    from dzvload.study import with_resolved_paths

    st = res.study
    name = st.name or Path(study_path).stem
    timings = dict(timings or {})
    df_all = tables.metrics_frame(rows)
    df = tables.reference_rows(df_all)      # a study over flight points: its reference point's tables and report
    mc_ids = [mc.id for mc in res.mass_cases]
    ref = res.reference
    ffs = [c.label for c in res.controllers if c.label != ref]
    peak_metric = tables.peak_metric(st.metrics.peak)
    peak_tab = tables.reduction_table(df, peak_metric, st.metrics.loads, mc_ids, ffs)
    abs_tab = tables.reduction_table(df, "absorbed_reduction", st.metrics.loads, mc_ids, ffs)
    basis = "total loads (static 1 g loads added)" if st.metrics.peak == "total" else "incremental loads"
    roles = _roles(res)
    ctx = ReportContext(
        title=st.report.title or f"dzvload study: {name}",
        summary=_summary(res, name),
        mass_cases=mc_ids,
        controllers=[c.label for c in res.controllers],
        reference=ref,
        loads=list(st.metrics.loads),
        peak_metric=peak_metric,
        roles=roles,
        notch_omega={c.label: w for c in res.controllers if c.label in roles["notch"] and (w := notch_frequency(c)) is not None},
        modes={mc.id: list(mc.modes) for mc in res.mass_cases},
        mode_driven=list(st.report.mode_driven) if st.report.mode_driven is not None else None,
        delay_signals=list(st.metrics.delay_signals),
        claims=st.report.claims,
        elements=[_element_line(c) for c in res.controllers],
        warnings=list(res.warnings),
        aircraft=_aircraft_words(res),
        model_check=_model_check_words(res),
        aircraft_table=_aircraft_table(res),
    )
    from dzvload.report import paper

    comparison = paper.comparison_frame({"A.2": peak_tab, "A.3": abs_tab}, st.metrics.loads, mc_ids, ffs)
    paper_df = paper.paper_metrics(st.metrics.loads, ffs, peak_metric) if len(comparison) else None
    report_md = build_report(df, ctx, tables.markdown_table(peak_tab), tables.markdown_table(abs_tab),
                             comparison, paper_df)
    peak_title = "Peak reduction [%] (Eq. 26, Table A.2 layout)"
    abs_title = "Total absorbed reduction [%] (Eq. 27 and Eq. 26, Table A.3 layout)"
    extra = _envelope_files(res, df_all, peak_metric, peak_title, abs_title, basis, roles) if res.envelope else {}
    if extra:
        report_md += "\n".join(extra.pop(None)) + "\n"
    resolved_json = with_resolved_paths(st, res.base_dir).model_dump(mode="json")
    study_bytes = Path(study_path).read_bytes()

    def build(tmp: Path) -> None:
        t0 = time.perf_counter()
        tables.write_metrics_csv(df_all, tmp / "metrics.csv")
        tables.write_reduction_table(
            peak_tab, tmp / f"{peak_metric}.csv", tmp / f"{peak_metric}.md", peak_title, f"Peaks of the {basis}; reference `{ref}`.",
        )
        tables.write_reduction_table(
            abs_tab, tmp / "absorbed_reduction.csv", tmp / "absorbed_reduction.md", abs_title, f"Reference `{ref}`.",
        )
        (tmp / "modes.csv").write_text(_modes_csv(res), encoding="utf-8")
        dump_json(tmp / "units.json", tables.units_sidecar(peak_metric, bool(len(comparison)), bool(res.envelope)))
        arrays = {"time": out.time}
        dtype = np.dtype(st.simulation.timeseries_dtype)
        for mc in res.mass_cases:
            for c in res.controllers:
                sig = out.signals[(mc.id, c.label)]
                for s in res.record:
                    arrays[f"{mc.id}/{c.label}/{s}"] = np.asarray(sig[s]).astype(dtype, copy=False)
        write_npz(tmp / "timeseries.npz", arrays)
        (tmp / "study.yaml").write_bytes(study_bytes)
        dump_json(tmp / "study_resolved.json", resolved_json)
        (tmp / "report.md").write_text(report_md, encoding="utf-8")
        names = list(data_files(peak_metric))
        for rel, writer in extra.items():
            if writer is not None:
                (tmp / rel).parent.mkdir(parents=True, exist_ok=True)
                writer(tmp / rel)
            names.append(rel)
        if len(comparison):
            comparison.to_csv(tmp / "paper_comparison.csv", index=False, float_format=tables.FLOAT_FORMAT,
                              na_rep="nan", lineterminator="\n")
            names.append("paper_comparison.csv")
        files = {f: sha256_file(tmp / f) for f in names}
        manifest = man.build_manifest(
            study_name=name,
            study_file=Path(study_path).name,
            study_sha256=sha256_bytes(study_bytes),
            inputs=res.inputs,
            cases={
                "mass_cases": len(res.mass_cases), **({"flight_points": len(res.envelope)} if res.envelope else {}),
                "controllers": len(res.controllers), "cases": res.n_cases,
                "samples": int(res.time.size), "dt_s": float(res.study.simulation.dt_s),
                "simulate_calls": len(res.envelope) or 1,
                "engine": out.method,
            },
            files=files,
        )
        dump_json(tmp / man.MANIFEST, manifest)
        timings["write"] = time.perf_counter() - t0
        if plots:
            t1 = time.perf_counter()
            note = _draw_plots(tmp, res, arrays, plot_progress)
            timings["plots"] = time.perf_counter() - t1
            if note:
                timings["plots_note"] = note  # type: ignore[assignment]
        timings["total"] = sum(v for k, v in timings.items() if isinstance(v, float) and k != "total")
        dump_json(tmp / man.TIMINGS, {"note": "wall-clock seconds; not reproducible", **timings})

    commit(target, build, force=force)
    return timings
