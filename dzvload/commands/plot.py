"""`dzvload plot RESULTS_DIR`: redraw the figures (and report.html) of saved results.

Nothing is simulated: time histories come from ``timeseries.npz``; frequency responses
re-resolve the plants and elements from the saved study (models and designs only).
"""

from __future__ import annotations

from pathlib import Path
from typing import List, Optional

import typer


def register(app: typer.Typer) -> None:
    """Add the ``plot`` command to *app*."""

    @app.command("plot")
    def plot(
        results_dir: Path = typer.Argument(..., metavar="RESULTS_DIR", help="Results directory written by `dzvload run`."),
        figure: Optional[List[str]] = typer.Option(
            None, "--figure", "-f", metavar="NAME",
            help="Figure to draw (repeatable): design_graph, plant_freqresp, freqresp, controllers, loads, "
                 "total_absorbed, rigid_body, sensitivity, reductions. Default: all (also those the study's "
                 "report.figures leaves out), and report.html.",
        ),
        fmt: str = typer.Option("png", "--format", metavar="FORMAT", help="File format: png, svg or pdf."),
        mass_case: Optional[List[str]] = typer.Option(
            None, "--mass-case", "-m", metavar="ID",
            help="Mass case(s) of the per-mass-case figures (repeatable; default 1, 4, 7 where present).",
        ),
        workers: Optional[int] = typer.Option(
            None, "--workers", metavar="N", help="Processes that draw (default: one per core; 1: this process only).",
        ),
    ) -> None:
        """Redraw figures from saved results into RESULTS_DIR/figures (no simulation)."""
        from dzvload.report.plots import draw_all

        written = draw_all(results_dir, figures=figure or None, fmt=fmt, mass_cases=mass_case or None, workers=workers)
        for path in written:
            typer.echo(str(path))
