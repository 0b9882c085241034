"""`dzvload` commands: run, show, validate, schema, compare (registered by :func:`register`).

Exit codes: 0 ok, 1 a regression diff (``run --baseline``, ``compare``), 2 bad input.
Heavy imports (numpy, scipy, pandas, the run stages) happen inside the command functions.
"""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer


def _progress(quiet: bool):
    """A rich progress display on stderr (None when quiet or stderr is not a terminal)."""
    from rich.console import Console

    console = Console(stderr=True)
    if quiet or not console.is_terminal:
        return None
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    return Progress(TextColumn("{task.description}"), BarColumn(), TimeElapsedColumn(), console=console, transient=True)


def _matrix(res) -> str:
    """The case matrix in words: ``7 mass cases x 10 flight points x 7 controllers``."""
    points = f" x {len(res.envelope)} flight points" if res.envelope else ""
    return f"{len(res.mass_cases)} mass cases{points} x {len(res.controllers)} controllers"


def _output_dir(study: Path, output: Optional[str]) -> Path:
    return Path(output) if output else Path("results") / study.stem


def run_study(
    study: str,
    output: Optional[str] = None,
    baseline: Optional[str] = None,
    rtol: float = 1e-6,
    atol: float = 1e-9,
    quiet: bool = False,
    plots: bool = True,
    force: bool = False,
) -> int:
    """Run a study and write its results directory; returns the exit code (0 or 1).

    Raises
    ------
    DzvloadError
        Bad input (the CLI turns it into exit code 2); nothing is written then.
    """
    import time

    from dzvload import outputs
    from dzvload.errors import InputError, check_interrupted

    if not rtol >= 0 or not atol >= 0:
        raise InputError("--rtol/--atol", (rtol, atol), "", message=f"--rtol/--atol: {rtol}, {atol} - tolerances >= 0")
    path = Path(study)
    target = _output_dir(path, output)
    outputs.check(target, "run", force)  # before computing anything
    old = None
    if baseline is not None:
        from dzvload.report.baseline import read_results_metrics

        old = read_results_metrics(Path(baseline), "--baseline")

    from dzvload import run as runner
    from dzvload.report.results import write_results

    timings: dict[str, float] = {}
    progress = _progress(quiet)
    stages = ["resolve", "simulate", "metrics", "write"]
    task = None
    figures_task: list = []
    if progress is not None:
        progress.start()
        task = progress.add_task("resolve", total=len(stages))
    try:
        t0 = time.perf_counter()
        res, text = runner.load_and_resolve(path)
        timings["resolve"] = time.perf_counter() - t0
        if not quiet:
            for w in res.warnings:
                (progress.console.print if progress is not None else (lambda m: typer.echo(m, err=True)))(f"warning: {w}")
        clock = {"stage": None, "t": time.perf_counter()}

        def on_stage(name: str) -> None:
            check_interrupted()
            now = time.perf_counter()
            if clock["stage"] is not None:      # a study over flight points passes simulate and metrics once per point
                timings[clock["stage"]] = timings.get(clock["stage"], 0.0) + now - clock["t"]
            clock.update(stage=name, t=now)
            if name in timings:
                return
            if progress is not None:
                label = f"simulate {res.n_cases} cases" if name == "simulate" else name
                progress.update(task, advance=1, description=label)
                progress.refresh()   # every stage drawn once, however busy the process keeps the refresh thread

        def on_figure(done: int, total: int) -> None:
            if progress is None:
                return
            if not figures_task:
                progress.update(task, advance=1, description="write")
                figures_task.append(progress.add_task(f"draw {total} figures", total=total))
                progress.refresh()
            progress.update(figures_task[0], completed=done)

        out, rows = runner.run(res, progress=on_stage)
        on_stage("write")
        write_results(res, out, rows, target, path, text, plots=plots, timings=timings, force=force,
                      plot_progress=on_figure)
        if progress is not None and not figures_task:
            progress.update(task, advance=1)
    finally:
        if progress is not None:
            progress.stop()
    if not quiet:
        from dzvload.report.summary import summary

        typer.echo(summary(target))
        typer.echo(f"{res.n_cases} cases ({_matrix(res)}) -> {target}", err=True)
    if old is not None:
        from dzvload.report.baseline import aircraft_note, compare_metrics, format_diff
        from dzvload.report.tables import read_metrics_csv

        diff = compare_metrics(old, read_metrics_csv(target / "metrics.csv"), rtol=rtol, atol=atol)
        note = aircraft_note(Path(baseline), target)
        if note:
            typer.echo(note)
        if len(diff):
            typer.echo(f"{len(diff)} metrics differ from the baseline {baseline} (rtol={rtol:g}, atol={atol:g}):")
            typer.echo(format_diff(diff))
            return 1
        if not quiet:
            typer.echo(f"all metrics agree with the baseline {baseline} (rtol={rtol:g}, atol={atol:g})", err=True)
    return 0


def register(app: typer.Typer) -> None:
    """Add ``run``, ``validate``, ``schema`` and ``compare`` to *app*."""

    @app.command("run")
    def run_cmd(
        study: str = typer.Argument(..., metavar="STUDY", help="Study YAML file."),
        output: Optional[str] = typer.Option(None, "--output", "-o", metavar="DIR", help="Results directory (default results/<study-stem>)."),
        baseline: Optional[str] = typer.Option(None, "--baseline", metavar="DIR", help="Earlier results directory to compare metrics.csv with; exit 1 if any metric moved."),
        rtol: float = typer.Option(1e-6, "--rtol", metavar="NUMBER", help="Relative tolerance of the baseline comparison."),
        atol: float = typer.Option(1e-9, "--atol", metavar="NUMBER", help="Absolute tolerance of the baseline comparison (unit of each metric)."),
        quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress bar, no summary line."),
        no_plots: bool = typer.Option(False, "--no-plots", help="Do not draw figures."),
        force: bool = typer.Option(False, "--force", help="Replace an output directory that is not an earlier run result (its whole content)."),
    ) -> None:
        """Run a study: one batched simulation of mass cases x controllers, metrics, tables, report."""
        code = run_study(study, output, baseline, rtol, atol, quiet, plots=not no_plots, force=force)
        if code:
            raise typer.Exit(code)

    @app.command("show")
    def show_cmd(
        results: Path = typer.Argument(..., metavar="RESULTS_DIR", help="A dzvload run results directory."),
    ) -> None:
        """Print a results directory's Table A.2/A.3 averages and the claims' verdicts."""
        from dzvload.report.summary import summary

        typer.echo(summary(results))

    @app.command("validate")
    def validate_cmd(study: str = typer.Argument(..., metavar="STUDY", help="Study YAML file.")) -> None:
        """Check a study (schema, files, signal names, loop stability, time step) without simulating."""
        from dzvload.run import load_and_resolve

        res, _ = load_and_resolve(study)
        for w in res.warnings:
            typer.echo(f"warning: {w}", err=True)
        typer.echo(
            f"{study}: ok - {_matrix(res)} = {res.n_cases} cases, "
            f"{res.time.size} samples of {res.study.simulation.dt_s:g} s"
        )

    @app.command("schema")
    def schema_cmd() -> None:
        """Print the JSON Schema of a study file."""
        import json

        from dzvload.study import json_schema

        typer.echo(json.dumps(json_schema(), indent=2))

    @app.command("compare")
    def compare_cmd(
        dir_a: str = typer.Argument(..., metavar="DIR_A", help="Results directory (old)."),
        dir_b: str = typer.Argument(..., metavar="DIR_B", help="Results directory (new)."),
        rtol: float = typer.Option(1e-6, "--rtol", metavar="NUMBER", help="Relative tolerance."),
        atol: float = typer.Option(1e-9, "--atol", metavar="NUMBER", help="Absolute tolerance (unit of each metric)."),
    ) -> None:
        """Compare the metrics.csv of two results directories; exit 1 if any metric differs."""
        from dzvload.report.baseline import aircraft_note, compare_metrics, format_diff, read_results_metrics

        old = read_results_metrics(Path(dir_a), "DIR_A")
        new = read_results_metrics(Path(dir_b), "DIR_B")
        diff = compare_metrics(old, new, rtol=rtol, atol=atol)
        note = aircraft_note(Path(dir_a), Path(dir_b))
        if note:
            typer.echo(note)
        if len(diff):
            typer.echo(f"{len(diff)} metrics differ (rtol={rtol:g}, atol={atol:g}):")
            typer.echo(format_diff(diff))
            raise typer.Exit(1)
        typer.echo(f"{len(new)} metrics agree (rtol={rtol:g}, atol={atol:g})")
