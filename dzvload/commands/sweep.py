"""`dzvload sweep` and `dzvload tune` (registered by :func:`register`).

``dzvload sweep STUDY --output DIR`` runs the study's ``sweep`` section (or ``--sweep FILE``)
over every mass case and controller, locally (``--jobs``, default all cores) or on Dask
(``--workers N`` starts a LocalCluster; ``--scheduler tcp://HOST:PORT`` or
``--scheduler-file FILE`` joins a running one), writes the Parquet dataset and the
robustness report, and resumes an interrupted run in the same directory.

``dzvload tune STUDY --output DIR`` tunes the shaper of ``sweep.tune`` over the same cases.

Heavy imports happen inside the command functions.
"""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer


def _load(study: Path, sweep_file: Optional[Path]):
    """The study and its sweep section (from ``--sweep FILE`` when given)."""
    from dzvload.errors import InputError
    from dzvload.study import load_study, parse_yaml

    st, _ = load_study(study)
    spec = getattr(st, "sweep", None)
    if sweep_file is not None:
        from pydantic import ValidationError

        from dzvload.sweepspec import SweepSpec

        if not sweep_file.is_file():
            raise InputError("--sweep", str(sweep_file), "an existing YAML file with the sweep section")
        data = parse_yaml(sweep_file.read_text(encoding="utf-8"), source=sweep_file.name)
        if isinstance(data, dict) and set(data) == {"sweep"}:
            data = data["sweep"]
        try:
            spec = SweepSpec.model_validate(data)
        except ValidationError as exc:
            err = exc.errors(include_url=False)[0]
            loc = "sweep" + "".join(f"[{x}]" if isinstance(x, int) else f".{x}" for x in err["loc"])
            raise InputError(loc, err.get("input"), err["msg"], message=f"{loc}: {err['msg']}") from None
    if spec is None:
        raise InputError("sweep", None, "a sweep section in the study, or --sweep FILE")
    return st, spec


def _executor(jobs: Optional[int], workers: Optional[int], scheduler: Optional[str], scheduler_file: Optional[str]):
    """The options' executor as a context giving a Dask client, or None for local processes."""
    import contextlib

    from dzvload.errors import InputError
    from dzvload.sweep.executors import dask_client

    if jobs is not None and jobs < 1:
        raise InputError("--jobs", jobs, "at least 1")
    dask = any(x is not None for x in (workers, scheduler, scheduler_file))
    if dask and jobs is not None:
        raise InputError("--jobs", jobs, "local runs only (not with --workers/--scheduler/--scheduler-file)")
    return dask_client(scheduler, scheduler_file, workers) if dask else contextlib.nullcontext(None)


def sweep_command(
    study: Path,
    output: Path,
    sweep_file: Optional[Path] = None,
    jobs: Optional[int] = None,
    workers: Optional[int] = None,
    scheduler: Optional[str] = None,
    scheduler_file: Optional[str] = None,
    chunk_points: Optional[int] = None,
    overwrite: bool = False,
    report: bool = True,
    quiet: bool = False,
) -> int:
    """Run or resume a sweep; print one summary line per stage. Returns the exit code."""
    from dzvload.sweep import execute, robust, store

    ctx = _executor(jobs, workers, scheduler, scheduler_file)
    st, spec = _load(study, sweep_file)
    pl = execute.plan(st, study.resolve().parent, spec, chunk_points=chunk_points)
    echo = (lambda *a, **k: None) if quiet else typer.echo
    echo(
        f"sweep: {pl.n_points} points x {pl.cases_per_point} cases = {pl.n_cases} cases, "
        f"{pl.n_steps} steps each, {pl.n_chunks} chunks of up to {pl.chunk_points} points"
    )

    def on_chunk(chunk: int, done: int, total: int) -> None:
        if not quiet:
            typer.echo(f"  chunk {chunk} written ({done}/{total})", err=True)

    with ctx as client:
        summ = execute.run_sweep(pl, output, jobs=jobs, client=client, overwrite=overwrite, on_chunk=on_chunk)
    rs = store.ResultStore(output)
    df = rs.load()
    echo(
        f"done: {len(summ.computed)} chunks computed, {len(summ.skipped)} already complete; "
        f"{summ.elapsed:.2f} s, {summ.case_steps_per_s:.4g} case-steps/s; {len(df)} rows in {rs.results}"
    )
    echo(f"digest: {store.digest(df)}")
    for line in unstable_lines(df, robust):
        echo(line)
    if report:
        from dzvload.report.styles import study_styles

        _, styles = study_styles(st.model_dump(mode="json"), [c.label for c in st.controllers])
        written = robust.write_report(df, Path(output) / "robustness", styles=styles)
        echo(f"robustness report: {written['summary_md']} ({sum(k.startswith('plot:') for k in written)} plots)")
    return 0


def unstable_lines(df, robust, limit: int = 20) -> list[str]:
    """One line per sweep point and mass case whose perturbed loop was unstable (not simulated)."""
    bad = robust.unstable_cases(df)
    if not len(bad):
        return []
    params = robust.param_columns(df)
    worst = bad.groupby(["point", "mass_case"], sort=True).agg(
        value=("value", "max"), **{p: (p, "first") for p in params}).reset_index()
    out = [f"warning: {len(worst)} (point, mass case) loops unstable with the perturbation, not simulated "
           "(largest real part of their poles):"]
    for d in worst.head(limit).to_dict("records"):
        what = ", ".join(f"{p} {d[p]:.4g}" if isinstance(d[p], float) else f"{p} {d[p]}" for p in params)
        out.append(f"  point {d['point']}, mass case {d['mass_case']}: {d['value']:+.4g} 1/s ({what})")
    if len(worst) > limit:
        out.append(f"  ... and {len(worst) - limit} more (robustness/ lists them all)")
    return out


def tune_command(
    study: Path,
    output: Path,
    sweep_file: Optional[Path] = None,
    seed: Optional[int] = None,
    maxiter: Optional[int] = None,
    max_delay: Optional[float] = None,
    quiet: bool = False,
) -> int:
    """Tune the shaper of ``sweep.tune``; write tune.json and tune.md. Returns the exit code."""
    from dzvload.errors import InputError
    from dzvload.sweep import tune as T

    st, spec = _load(study, sweep_file)
    if spec.tune is None:
        raise InputError("sweep.tune", None, "a tune section (controller, variables, objective, max_delay)")
    upd = {}
    if maxiter is not None:
        if maxiter < 1:
            raise InputError("--maxiter", maxiter, "at least 1")
        upd["maxiter"] = maxiter
    if max_delay is not None:
        if not max_delay > 0:
            raise InputError("--max-delay", max_delay, "a delay > 0 [s]")
        upd["max_delay"] = max_delay
    tspec = spec.tune.model_copy(update=upd)
    prob = T.setup(st, study.resolve().parent, spec, tspec)
    echo = (lambda *a, **k: None) if quiet else typer.echo
    echo(f"tune: {len(prob.paths)} variables, {prob.n_cases} cases per candidate")

    def progress(gen: int, best: float) -> None:
        if not quiet:
            typer.echo(f"  generation {gen}: J = {best:.6g}", err=True)

    res = T.tune(prob, seed=seed, progress=progress)
    written = T.write_result(res, output)
    echo(T.report_markdown(res))
    echo(f"written: {written['json']}, {written['markdown']}")
    return 0


def tradeoff_command(
    study: Path,
    output: Path,
    jobs: Optional[int] = None,
    workers: Optional[int] = None,
    scheduler: Optional[str] = None,
    scheduler_file: Optional[str] = None,
    overwrite: bool = False,
    quiet: bool = False,
) -> int:
    """Run or resume a trade-off (load reduction against lag per family). Returns the exit code."""
    import time

    from dzvload.study import load_study
    from dzvload.sweep import tradeoff as T

    ctx = _executor(jobs, workers, scheduler, scheduler_file)
    t0 = time.perf_counter()
    st, _ = load_study(study)
    tp = T.plan(st, study.resolve().parent)
    echo = (lambda *a, **k: None) if quiet else typer.echo
    n_mc = len(tp.designs.nominal.mass_cases)
    echo(f"tradeoff: {len(tp.families)} families, {tp.n_designs} designs x {n_mc} mass cases "
         f"(+ the study's {len(st.controllers) - 1} designs); lag: {tp.spec.lag}, reference {tp.reference}")

    def on_chunk(i: int, chunk: int, done: int, total: int) -> None:
        if not quiet:
            name = tp.families[i].name if i < len(tp.families) else "the study's designs"
            typer.echo(f"  {name}: chunk {chunk} written ({done}/{total})", err=True)

    with ctx as client:
        result = T.run(tp, output, jobs=jobs, client=client, overwrite=overwrite, on_chunk=on_chunk)
    computed = sum(len(s.computed) for s in result["summaries"])
    skipped = sum(len(s.skipped) for s in result["summaries"])
    echo(f"done in {time.perf_counter() - t0:.1f} s: {computed} chunks computed, {skipped} already complete")
    echo(f"written: {', '.join(sorted(result['written']))} in {output}")
    for c in result["claims"]:
        echo(f"  {c['claim']} ({c['family']}, at the lag of {tp.reference}): {c['verdict']}")
    return 0


def register(app: typer.Typer) -> None:
    """Add the ``sweep``, ``tune`` and ``tradeoff`` commands to *app*."""

    @app.command("tradeoff")
    def tradeoff(
        study: Path = typer.Argument(..., metavar="STUDY", help="Study YAML file (its tradeoff section, or the defaults)."),
        output: Path = typer.Option(..., "--output", "-o", metavar="DIR", help="Output directory (resumed if it holds the same trade-off)."),
        jobs: Optional[int] = typer.Option(None, "--jobs", "-j", metavar="N", help="Local worker processes (default: all cores; 1: in this process)."),
        workers: Optional[int] = typer.Option(None, "--workers", metavar="N", help="Start a Dask LocalCluster with N worker processes."),
        scheduler: Optional[str] = typer.Option(None, "--scheduler", metavar="ADDRESS", help="Dask scheduler address, e.g. tcp://HOST:8786."),
        scheduler_file: Optional[str] = typer.Option(None, "--scheduler-file", metavar="FILE", help="Dask scheduler file."),
        overwrite: bool = typer.Option(False, "--overwrite", help="Replace a different trade-off's results in --output."),
        quiet: bool = typer.Option(False, "--quiet", "-q", help="Print nothing but errors."),
    ) -> None:
        """Load reduction against signal lag, each feed-forward family at its best (fronts, equal-lag tables)."""
        raise typer.Exit(tradeoff_command(study, output, jobs, workers, scheduler, scheduler_file, overwrite, quiet))

    @app.command("sweep")
    def sweep(
        study: Path = typer.Argument(..., metavar="STUDY", help="Study YAML file with a sweep section."),
        output: Path = typer.Option(..., "--output", "-o", metavar="DIR", help="Output directory (resumed if it holds the same sweep)."),
        sweep_file: Optional[Path] = typer.Option(None, "--sweep", metavar="FILE", help="YAML file with the sweep section (instead of the study's)."),
        jobs: Optional[int] = typer.Option(None, "--jobs", "-j", metavar="N", help="Local worker processes (default: all cores; 1: in this process)."),
        workers: Optional[int] = typer.Option(None, "--workers", metavar="N", help="Start a Dask LocalCluster with N worker processes."),
        scheduler: Optional[str] = typer.Option(None, "--scheduler", metavar="ADDRESS", help="Dask scheduler address, e.g. tcp://HOST:8786."),
        scheduler_file: Optional[str] = typer.Option(None, "--scheduler-file", metavar="FILE", help="Dask scheduler file."),
        chunk_points: Optional[int] = typer.Option(None, "--chunk-points", metavar="N", help="Sweep points per chunk, rounded up to a multiple of sweep.batch_points (default: sweep.chunk_points or ~2000 cases)."),
        overwrite: bool = typer.Option(False, "--overwrite", help="Replace the results of a different sweep in --output."),
        report: bool = typer.Option(True, "--report/--no-report", help="Write the robustness report (OUTPUT/robustness)."),
        quiet: bool = typer.Option(False, "--quiet", "-q", help="Print nothing but errors."),
    ) -> None:
        """Run a sweep / Monte Carlo study over the case matrix; Parquet results, robustness report."""
        code = sweep_command(study, output, sweep_file, jobs, workers, scheduler, scheduler_file, chunk_points, overwrite, report, quiet)
        raise typer.Exit(code)

    @app.command("tune")
    def tune(
        study: Path = typer.Argument(..., metavar="STUDY", help="Study YAML file with sweep.tune."),
        output: Path = typer.Option(..., "--output", "-o", metavar="DIR", help="Directory for tune.json and tune.md."),
        sweep_file: Optional[Path] = typer.Option(None, "--sweep", metavar="FILE", help="YAML file with the sweep section (instead of the study's)."),
        seed: Optional[int] = typer.Option(None, "--seed", metavar="N", help="Optimiser seed (default: sweep.tune.seed or 0)."),
        maxiter: Optional[int] = typer.Option(None, "--maxiter", metavar="N", help="Differential-evolution generations."),
        max_delay: Optional[float] = typer.Option(None, "--max-delay", metavar="SECONDS", help="Bound on the added equivalent delay [s]."),
        quiet: bool = typer.Option(False, "--quiet", "-q", help="Print nothing but errors."),
    ) -> None:
        """Tune shaper parameters (omega, zeta, alpha, cascade stages) against a load objective."""
        code = tune_command(study, output, sweep_file, seed, maxiter, max_delay, quiet)
        raise typer.Exit(code)
