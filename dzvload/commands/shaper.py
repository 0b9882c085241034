"""`dzvload` commands for shapers and filters: design-shaper, analyze-shaper, design-graph,
design-filter (registered on the app by :func:`register`).

The commands are thin: they parse, call :mod:`dzvload.shapers` / :mod:`dzvload.filters`, and
print a datasheet or (``--json``) one JSON object. numpy and the library are imported inside
the command functions; scipy and matplotlib are not needed (design-graph imports matplotlib
only to draw its PNG). Library errors name the parameter (``zeta``); here they are re-raised
with the option name (``--zeta``), which the CLI prints as one line with exit code 2.
"""

from __future__ import annotations

import json
import math
import warnings
from typing import Any, Iterator, List, Optional

import typer

from dzvload.errors import DzvloadError, InputError

_OPTION = {
    "zeta": "--zeta",
    "omega": "--omega",
    "alpha": "--alpha",
    "vtol": "--vtol",
    "type": "--type",
    "A": "--A",
    "T": "--T",
    "amplitudes": "--amplitudes",
    "times": "--times",
    "impulses": "--amplitudes",
    "impulses.times": "--times",
    "impulses.amplitudes": "--amplitudes",
    "order": "--order",
    "norm": "--norm",
    "q": "--q",
    "num": "--num",
    "den": "--den",
}


class _as_options:
    """Context manager: re-raise library InputErrors with CLI option names."""

    def __enter__(self) -> "_as_options":
        return self

    def __exit__(self, exc_type, exc, tb) -> bool:
        if isinstance(exc, DzvloadError) and exc.where in _OPTION:
            raise type(exc)(_OPTION[exc.where], exc.value, exc.allowed) from None
        return False


def _number(option: str, text: str, allowed: str) -> float:
    try:
        x = float(text)
    except (TypeError, ValueError):
        raise InputError(option, text, allowed) from None
    if not math.isfinite(x):
        raise InputError(option, text, allowed)
    return x


def _numbers(option: str, values: Optional[List[str]], allowed: str) -> list[float]:
    """Values of a repeatable option; each value may also hold a comma-separated list."""
    out: list[float] = []
    for v in values or []:
        for part in str(v).split(","):
            if part.strip():
                out.append(_number(option, part.strip(), allowed))
    return out


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, bool) or obj is None or isinstance(obj, str):
        return obj
    if type(obj).__name__ == "bool_":  # numpy boolean
        return bool(obj)
    if isinstance(obj, int):
        return obj
    try:
        x = float(obj)
    except (TypeError, ValueError):
        return str(obj)
    return x if math.isfinite(x) else None


def _emit(obj: dict) -> None:
    typer.echo(json.dumps(_jsonable(obj), indent=2))


class _warnings_as_lines:
    """Collect Python warnings and print each as one ``warning:`` line on stderr."""

    def __enter__(self) -> "_warnings_as_lines":
        self._cm = warnings.catch_warnings(record=True)
        self.caught = self._cm.__enter__()
        warnings.simplefilter("always")
        return self

    def __exit__(self, *exc: Any) -> bool:
        self._cm.__exit__(*exc)
        for w in self.caught:
            typer.echo(f"warning: {w.message}", err=True)
        return False


def _modes(omegas: list[float], zetas: list[float]) -> Iterator[tuple[float, float]]:
    if not omegas:
        raise InputError("--omega", None, "at least one natural frequency > 0 [rad/s]")
    if len(zetas) == 1:
        zetas = zetas * len(omegas)
    if len(zetas) != len(omegas):
        raise InputError("--zeta", len(zetas), f"one value, or one per --omega ({len(omegas)})")
    return zip(omegas, zetas)


def design_shaper(
    zeta: List[str] = typer.Option(..., "--zeta", metavar="NUMBER", help="Damping ratio of the mode, 0 <= zeta < 1 (repeat for a cascade)."),
    omega: List[str] = typer.Option(..., "--omega", metavar="RAD_S", help="Natural frequency of the mode [rad/s] (repeat for a cascade)."),
    kind: str = typer.Option("dzv", "--type", metavar="KIND", help="dzv, zv, zvd, zvdd, ei, ei2 or ei3."),
    alpha: Optional[str] = typer.Option(None, "--alpha", metavar="NUMBER", help="dzv only: lumped fraction of the delay, 0..1 [default 0.25]."),
    vtol: Optional[str] = typer.Option(None, "--vtol", metavar="NUMBER", help="EI family only: tolerated vibration, 0 < Vtol < 1 [default 0.05]."),
    n_zeros: int = typer.Option(5, "--zeros", metavar="N", min=0, max=50, help="Number of zeros to list."),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object instead of the datasheet."),
) -> None:
    """Design a zero-vibration shaper for a mode (several --omega: a cascade)."""
    from dzvload import shapers

    omegas = _numbers("--omega", omega, "a number > 0 [rad/s]")
    zetas = _numbers("--zeta", zeta, "a number, 0 <= zeta < 1")
    params: dict[str, float] = {}
    if alpha is not None:
        params["alpha"] = _number("--alpha", alpha, "a number, 0 <= alpha <= 1")
    if vtol is not None:
        params["vtol"] = _number("--vtol", vtol, "a number, 0 < vtol < 1")
    with _as_options():
        designed = [shapers.design(kind, w, z, **params) for w, z in _modes(omegas, zetas)]
        shaper = shapers.cascade(*designed)
        if as_json:
            _emit(shaper.to_dict(n_zeros=n_zeros))
        else:
            typer.echo(shapers.datasheet(shaper, n_zeros=n_zeros))


def analyze_shaper(
    A: Optional[str] = typer.Option(None, "--A", metavar="NUMBER", help="Direct gain A of a D^alpha ZV shaper, 0 <= A <= 1."),
    T: Optional[str] = typer.Option(None, "--T", metavar="SECONDS", help="Overall delay T [s]."),
    alpha: Optional[str] = typer.Option(None, "--alpha", metavar="NUMBER", help="Lumped fraction of the delay, 0..1 [default 0.25]."),
    amplitudes: Optional[List[str]] = typer.Option(None, "--amplitudes", metavar="NUMBERS", help="Impulse amplitudes (comma-separated or repeated)."),
    times: Optional[List[str]] = typer.Option(None, "--times", metavar="SECONDS", help="Impulse times [s] (comma-separated or repeated)."),
    claimed: Optional[str] = typer.Option(None, "--omega", metavar="RAD_S", help="Frequency the shaper is said to cancel [rad/s]: check it."),
    n_zeros: int = typer.Option(5, "--zeros", metavar="N", min=0, max=50, help="Number of zeros to list."),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object instead of the datasheet."),
) -> None:
    """Tell which mode a shaper given by printed parameters cancels, and its zeros."""
    from dzvload import shapers

    by_params = A is not None or T is not None
    by_impulses = bool(amplitudes) or bool(times)
    if by_params == by_impulses:
        raise InputError("--A", A, "give either --A and --T (and --alpha), or --amplitudes and --times")
    with _as_options(), _warnings_as_lines():
        if by_params:
            if A is None or T is None:
                raise InputError("--T" if T is None else "--A", None, "both --A and --T are needed")
            a = _number("--A", A, "a number, 0 <= A <= 1")
            t = _number("--T", T, "a number > 0 [s]")
            al = 0.25 if alpha is None else _number("--alpha", alpha, "a number, 0 <= alpha <= 1")
            shaper = shapers.from_params(a, t, al)
        else:
            if alpha is not None:
                raise InputError("--alpha", alpha, "only with --A/--T")
            amps = _numbers("--amplitudes", amplitudes, "numbers")
            ts = _numbers("--times", times, "numbers >= 0 [s]")
            shaper = shapers.from_impulses(amps, ts)
        mode = shaper.cancelled_mode()
        check = None
        if claimed is not None:
            w = _number("--omega", claimed, "a number > 0 [rad/s]")
            if w <= 0:
                raise InputError("--omega", claimed, "a number > 0 [rad/s]")
            check = _claim(shaper, mode, w, al if by_params else None)
        if as_json:
            out = shaper.to_dict(n_zeros=n_zeros)
            if check is not None:
                out["claimed"] = check
            _emit(out)
            return
        typer.echo(shapers.datasheet(shaper, n_zeros=n_zeros, title=f"Shaper: {shaper.label} (given)"))
        if mode is None:
            typer.echo("  It has no zeros: it cancels no mode.")
        else:
            typer.echo(f"  => its dominant zero pair cancels the mode omega = {mode.omega:.6g} rad/s, "
                       f"zeta = {mode.zeta:.6g}")
            if by_params and 0.0 <= mode.zeta <= shapers.distributed.ZETA_MAX:
                redo = shapers.dazv(mode.omega, mode.zeta, al)
                typer.echo(f"     (exact zero placement for that mode: A = {redo[0]:.6f}, T = {redo[1]:.6f} s)")
        if check is not None:
            verdict = "cancels" if check["cancels"] else "does NOT cancel"
            typer.echo(f"  claimed {check['omega']:.6g} rad/s (zeta {check['zeta']:.6g}): the shaper {verdict} it "
                       f"(|S(p)| = {check['residual']:.3g}, V = {check['V']:.3g})")
            if check.get("exact_T") is not None:
                typer.echo(f"     exact zero placement there: A = {check['exact_A']:.6f}, T = {check['exact_T']:.6f} s")


def _claim(shaper, mode, omega: float, alpha: Optional[float]) -> dict:
    """Does *shaper* cancel the mode (omega, zeta of its own dominant zero or 0)?"""
    import numpy as np

    from dzvload import shapers

    zeta = min(max(mode.zeta, 0.0), shapers.distributed.ZETA_MAX) if mode is not None else 0.0
    root = complex(-zeta * omega, omega * math.sqrt(1.0 - zeta * zeta))
    residual = float(abs(shaper.evaluate(np.asarray(root))))
    out = {
        "omega": omega,
        "zeta": zeta,
        "residual": residual,
        "V": float(shaper.sensitivity(1.0, zeta=zeta, omega0=omega)),
        "cancels": residual <= 1e-6,
        "exact_A": None,
        "exact_T": None,
    }
    if alpha is not None:
        out["exact_A"], out["exact_T"] = shapers.dazv(omega, zeta, alpha)
    return out


def design_graph(
    out: str = typer.Option(".", "--out", metavar="DIR", help="Directory for design_graph.csv and design_graph.png."),
    png: bool = typer.Option(True, "--png/--no-png", help="Also draw the PNG (needs matplotlib)."),
) -> None:
    """Write the D^alpha ZV design graph (Fig. 1): A and T*w0 vs zeta, alpha = 0..1."""
    from dzvload.shapers.distributed import write_design_graph

    try:
        paths = write_design_graph(out, png=png)
    except OSError as exc:
        raise InputError("--out", out, f"a writable directory ({exc.strerror})") from None
    for p in paths:
        typer.echo(str(p))


def design_filter(
    kind: str = typer.Option(..., "--type", metavar="KIND", help="butterworth, bessel, notch or tf."),
    omega: Optional[str] = typer.Option(None, "--omega", metavar="RAD_S", help="Cut-off / notch frequency [rad/s]."),
    order: Optional[str] = typer.Option(None, "--order", metavar="N", help="Order of butterworth/bessel [default 2]."),
    norm: Optional[str] = typer.Option(None, "--norm", metavar="NORM", help="bessel: phase, delay or mag [default phase]."),
    q: Optional[str] = typer.Option(None, "--q", metavar="NUMBER", help="notch: fading factor Q of Eq. 23 (> 0)."),
    rolloff: bool = typer.Option(True, "--rolloff/--no-rolloff", help="notch: add the roll-off of Eq. 24."),
    num: Optional[List[str]] = typer.Option(None, "--num", metavar="COEFFS", help="tf: numerator, descending powers (comma-separated)."),
    den: Optional[List[str]] = typer.Option(None, "--den", metavar="COEFFS", help="tf: denominator, descending powers (comma-separated)."),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object instead of the datasheet."),
) -> None:
    """Design a structural filter and print its datasheet (DC gain, poles, -3 dB, delay)."""
    from dzvload import filters

    name = kind.lower()
    if name not in filters.FILTER_TYPES:
        raise InputError("--type", kind, "one of " + ", ".join(filters.FILTER_TYPES))
    used = {"omega": omega, "order": order, "norm": norm, "q": q, "num": num or None, "den": den or None}
    needs = {"butterworth": {"omega", "order"}, "bessel": {"omega", "order", "norm"},
             "notch": {"omega", "q"}, "tf": {"num", "den"}}[name]
    for key, value in used.items():
        if value is not None and key not in needs:
            raise InputError(f"--{key}", value, f"not an option of --type {name} (its options: "
                             + ", ".join(f"--{k}" for k in sorted(needs)) + ")")
    if not rolloff and name != "notch":
        raise InputError("--no-rolloff", None, "only with --type notch")
    with _as_options(), _warnings_as_lines():
        if name == "tf":
            if not num or not den:
                raise InputError("--den" if num else "--num", None, "both --num and --den are needed")
            flt = filters.from_tf(_numbers("--num", num, "numbers"), _numbers("--den", den, "numbers"))
        else:
            if omega is None:
                raise InputError("--omega", None, "a frequency > 0 [rad/s] is needed")
            w = _number("--omega", omega, "a number > 0 [rad/s]")
            if name == "notch":
                if q is None:
                    raise InputError("--q", None, "the fading factor Q > 0 is needed")
                flt = filters.notch(w, _number("--q", q, "a number > 0"), rolloff=rolloff)
            else:
                n = 2 if order is None else order
                if name == "butterworth":
                    flt = filters.butterworth(n, w)
                else:
                    flt = filters.bessel(n, w, norm or "phase")
        if as_json:
            _emit(flt.to_dict())
        else:
            typer.echo(flt.datasheet())


shaper_app = typer.Typer(help="Shaper table: the designs dzvload knows.", no_args_is_help=True, rich_markup_mode=None)


@shaper_app.command("list")
def list_shapers(as_json: bool = typer.Option(False, "--json", help="Print one JSON object.")) -> None:
    """List the shaper kinds with their damping range, parameters and source."""
    from dzvload.shapers import SHAPERS

    rows = [
        {
            "type": r.name,
            "structure": r.structure,
            "zeta_max": r.zeta_max,
            "params": {p.name: {"default": p.default, "allowed": p.allowed} for p in r.params},
            "reference": r.reference,
        }
        for r in SHAPERS.values()
    ]
    if as_json:
        _emit({"shapers": rows})
        return
    for r in rows:
        extra = ", ".join(f"{k}={v['default']:g} ({v['allowed']})" for k, v in r["params"].items()) or "-"
        typer.echo(f"{r['type']:<5} {r['structure']:<12} 0 <= zeta <= {r['zeta_max']:<7g} {extra:<34} {r['reference']}")


def register(app: typer.Typer) -> None:
    """Add design-shaper, analyze-shaper, design-graph, design-filter and ``shaper list`` to *app*."""
    app.add_typer(shaper_app, name="shaper")
    app.command("design-shaper")(design_shaper)
    app.command("analyze-shaper")(analyze_shaper)
    app.command("design-graph")(design_graph)
    app.command("design-filter")(design_filter)
