"""The ``dzvload`` command line: a thin typer app.

Commands live in :mod:`dzvload.commands` (one module per topic, each with a
``register(app)`` function); they parse options, call the library and print. Heavy
imports (numpy, scipy, matplotlib) happen inside the command functions so that
``dzvload --help`` and the design commands start fast.

Exit codes: 0 success; 1 a baseline comparison found metrics that moved; 2 bad input (a
:class:`dzvload.errors.DzvloadError`, a usage error, or an operating-system error such as
an unreadable file or an impossible path: one line on stderr, no traceback unless
``--debug``); 130 interrupted (SIGINT, Ctrl-C) and 143 terminated (SIGTERM), each with one
line saying what was kept.
"""

from __future__ import annotations

import sys
from typing import Optional

import typer

from dzvload import __version__
from dzvload.commands import aero as _aero_cmds  # noqa: F401  (adds build/modes/trim to `dzvload model`)
from dzvload.commands import model as _model_cmds
from dzvload.commands import plot as _plot_cmds
from dzvload.commands import shaper as _shaper_cmds
from dzvload.commands import study as _study_cmds
from dzvload.commands import sweep as _sweep_cmds
from dzvload.errors import Interrupted, signalled

app = typer.Typer(
    name="dzvload",
    help="Feed-forward shapers and structural filters for manoeuvre-load alleviation on flexible aircraft.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,  # help as written: units in brackets stay, no type tags beside flags
    context_settings={"help_option_names": ["-h", "--help"]},
)

_STATE = {"debug": False}


def _version_callback(value: bool) -> None:
    if value:
        typer.echo(f"dzvload {__version__}")
        raise typer.Exit(0)


@app.callback()
def _root(
    version: Optional[bool] = typer.Option(
        None, "--version", callback=_version_callback, is_eager=True, help="Print the version and exit."
    ),
    debug: bool = typer.Option(False, "--debug", help="Show tracebacks instead of one-line errors."),
) -> None:
    """dzvload: design shapers and filters, run load-alleviation studies."""
    _STATE["debug"] = debug


for _mod in (_shaper_cmds, _model_cmds, _study_cmds, _plot_cmds, _sweep_cmds):
    _mod.register(app)


def _on_signal(signum, frame):  # pragma: no cover - exercised by the fault tests in a subprocess
    signalled(signum)


def _unraisable(info) -> None:  # pragma: no cover - a signal during a finaliser, in a subprocess
    """A signal's exception that Python could not raise (it came during a finaliser) is
    noted already (:func:`dzvload.errors.signalled`) and raised at the next stage: no
    traceback for it. Anything else goes to Python's own hook."""
    if not isinstance(info.exc_value, Interrupted):
        sys.__unraisablehook__(info)


_INTERRUPTED = ("nothing of an unfinished run was written; a sweep keeps its finished chunks "
                "and the same command resumes it")


def main(argv: Optional[list[str]] = None) -> None:
    """Entry point of the console script (exit codes: module docstring)."""
    import signal

    from dzvload.errors import DzvloadError, shown

    args = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in args
    if argv is None:  # the console script, not a call from Python
        signal.signal(signal.SIGTERM, _on_signal)
        signal.signal(signal.SIGINT, _on_signal)
        sys.unraisablehook = _unraisable
    try:
        rv = app(args=args, standalone_mode=False, prog_name="dzvload")
    except DzvloadError as exc:
        if debug:
            raise
        typer.echo(f"error: {exc}", err=True)
        sys.exit(2)
    except (typer.Abort, KeyboardInterrupt):
        typer.echo(f"interrupted (SIGINT): {_INTERRUPTED}", err=True)
        sys.exit(130)
    except Interrupted as exc:
        term = exc.signum == signal.SIGTERM
        typer.echo(f"{'terminated (SIGTERM)' if term else 'interrupted (SIGINT)'}: {_INTERRUPTED}", err=True)
        sys.exit(143 if term else 130)
    except OSError as exc:
        if debug:
            raise
        path = exc.filename if exc.filename is not None else "?"
        reason = exc.strerror or type(exc).__name__
        typer.echo(f"error: {shown(str(path), 120)}: {reason} - a path that can be read and written", err=True)
        sys.exit(2)
    except typer.Exit as exc:
        sys.exit(exc.exit_code)
    except Exception as exc:
        # click's UsageError (typer vendors click in recent releases, so match by duck
        # type rather than import a private module): bad option values, missing args.
        if debug or not (hasattr(exc, "format_message") and getattr(exc, "exit_code", None) == 2):
            raise
        ctx = getattr(exc, "ctx", None)
        where = f"{ctx.command_path}: " if ctx is not None and getattr(ctx, "command_path", "") else ""
        typer.echo(f"error: {where}{exc.format_message()}", err=True)
        sys.exit(2)
    sys.exit(rv if isinstance(rv, int) else 0)


if __name__ == "__main__":  # pragma: no cover
    main()
