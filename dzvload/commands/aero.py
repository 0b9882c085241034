"""`dzvload model build|modes|trim`: the physics-based aeroelastic chain (dzvload.aero).

Adds commands to the ``model`` group of :mod:`dzvload.commands.model`. Heavy imports
happen inside the command functions.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Optional

import typer

from dzvload.commands.model import model_app


def register(app: typer.Typer) -> None:  # pragma: no cover - commands attach to model_app on import
    """Nothing to add: the commands live in the ``model`` group."""


_CONFIG = typer.Option(None, "--config", metavar="FILE", help="Aircraft FE/aero YAML (default: packaged bwb_fem.yaml).")
_CASE = typer.Option(None, "--mass-case", metavar="ID", help="Mass case number (default: all).")
_POINT = typer.Option(None, "--flight-point", metavar="NAME", help="A point of the description's flight_points "
                      "(default: its flight).")


def _load(config: Optional[Path]):
    from dzvload.aero import config as cfgmod

    return cfgmod.load(config)


def _out_paths(out: Path, grid: list[tuple[int, str | None]], named: bool = False) -> list[Path]:
    """FILE.npz for one plant, else FILE_mc<N>.npz, with flight points FILE_mc<N>_<point>.npz."""
    if out.suffix != ".npz":
        from dzvload.errors import InputError

        raise InputError("--out", str(out), "a file name ending in .npz")
    if len(grid) == 1 and not named:
        return [out]
    return [out.with_name(f"{out.stem}_mc{n}{'_' + p if named else ''}{out.suffix}") for n, p in grid]


def _finite(x: float):
    """A rounded float for JSON, None for NaN or infinity (not built; flutter by one method only)."""
    import math

    return round(float(x), 6) if math.isfinite(x) else None


def _search_text(r: dict) -> str:
    def one(t):
        if t["response_error_max"] is None and t.get("problem"):
            return f"{t['n_lag']}: not built"
        fl = "flutter by one method only" if t["flutter_speed_difference"] is None else \
            f"flutter {t['flutter_speed_difference']:.1%}"
        return f"{t['n_lag']}: {t['response_error_max']:.1%} ({t['response_error_worst_output']}), {fl}"

    return (f"mass case {r['mass_case']}: rfa.n_lag auto chose {r['rfa_n_lag']} lags (tried "
            + "; ".join(one(t) for t in r["rfa_lag_search"]) + ")")


def case_report(ac, m) -> dict:
    """JSON-friendly summary of one built mass case (SI units)."""
    import numpy as np

    from dzvload.models.statespace import response_peaks

    peaks = response_peaks(m.full, "elevator", "eta_z_law", 1.0, 30.0, n=600)
    out = {
        "mass_case": m.case.number,
        "fuel_fraction": m.case.fuel_fraction,
        "half_model_mass_kg": round(float(m.modal.total_mass), 3),
        "x_cg_m": round(float(m.modal.cg[0]), 4),
        "states_full": m.full.n_states,
        "states_reduced": None if m.reduced is None else m.reduced.model.n_states,
        "eta_z_peaks_rad_s": [round(w, 4) for w, _ in peaks],
        "rfa_n_lag": int(len(np.unique(m.fit.lags))),    # lag roots (a Roger fit repeats them per column)
        "rfa_error_total": round(m.fit_error.total, 6),
        "rfa_load_error_total": round(m.load_fit_error.total, 6),
        "unstable_poles": [[round(float(z.real), 5), round(float(z.imag), 5)]
                           for z in np.linalg.eigvals(m.full.A) if z.real > 0 and z.imag >= 0],
        "build_time_s": round(m.timings["total"], 3),
    }
    if m.lag_search:
        out["rfa_lag_search"] = [{"n_lag": t.n_lag, "response_error_max": _finite(t.response_error),
                                  "response_error_worst_output": t.worst_output or None,
                                  "flutter_speed_difference": _finite(t.flutter_error), "passed": t.passed,
                                  **({"problem": t.problem} if t.problem else {})} for t in m.lag_search]
    if m.reduced is not None:
        out["rom_error_max"] = round(max(m.rom_error.values()), 6)
        out["rom_error_eta_z"] = round(m.rom_error["eta_z_law"], 6)
        out["rom_error_worst_output"] = max(m.rom_error, key=m.rom_error.get)
    return out


def _plant(ac, m, reduced: bool, sas: bool = False, check: dict | None = None):
    """The built plant; with ``sas`` its meta carries SAS gains designed on it and the 1 g loads,
    with ``check`` (a :func:`build_check`) what :func:`check_meta` keeps of it."""
    from dataclasses import replace

    from dzvload.aero.trim import LOAD_NAMES

    ss = m.reduced.model if reduced else m.full
    meta = {"source": "dzvload.aero", "aircraft": ac.config.name, "mass_case": m.case.number,
            "fuel_fraction": m.case.fuel_fraction, "reduced": reduced,
            "reduction": None if not reduced else m.reduced.method,
            "speed_m_s": ac.flight.speed, "dynamic_pressure_pa": ac.flight.dynamic_pressure, "mach": ac.flight.mach,
            "static_loads": {k: float(v) for k, v in zip(LOAD_NAMES, m.trim.loads_force_summation)},
            # for dzvload sweep's plant.modes: the modal states, or the balanced states that replace them
            "elastic_states": [s for s in ss.states if s.startswith(("xi", "bal"))]}
    if check is not None:           # a study's report says whether its plants passed
        meta["build_check"] = check_meta(check)
    plant = replace(ss, name=f"{ac.config.name}_mc{m.case.number}", meta=meta)
    if sas:
        import numpy as np

        from dzvload.models.laws import design_sas_gains_full, sas_gain_margins

        g = design_sas_gains_full(plant)
        gm = {f"tau_{tau:g}_s": [None if not np.isfinite(v) else round(float(v), 4) for v in sas_gain_margins(plant, g, tau)]
              for tau in (0.0, 0.05)}
        plant = replace(ss, name=plant.name, meta=dict(meta, sas_gains=g, sas_design="design_sas_gains_full",
                                                        sas_gain_margins_db=gm))
    return plant


@model_app.command("build")
def build_cmd(
    config: Optional[Path] = _CONFIG,
    mass_case: Optional[int] = _CASE,
    reduce: Optional[int] = typer.Option(None, "--reduce", metavar="N", help="Total states of the reduced model "
                                         "(the flight-mechanics states, and a minimum-state fit's lag states, are "
                                         "kept as they are); spa takes the nearest order within four whose model "
                                         "has no pole faster than 400 1/s."),
    method: str = typer.Option("spa", "--method", metavar="METHOD", help="Reduction: spa (the elastic modes above "
                               "150 rad/s residualised, then balanced singular perturbation of the other states, "
                               "exact at DC; default), modal (keep the lowest elastic modes and every lag state, "
                               "residualise the other modes: for minimum-state fits) or truncate (balanced "
                               "truncation: drops the quasi-static elastic deflection, not suited to these plants)."),
    out: Optional[Path] = typer.Option(None, "--out", metavar="FILE", help="Write the plant(s) to FILE.npz "
                                       "(FILE_mc<N>.npz for several mass cases)."),
    sas: bool = typer.Option(False, "--sas", help="Design SAS gains on each written plant "
                             "(dzvload.models.laws.design_sas_gains_full) and store them in its meta."),
    check: bool = typer.Option(True, "--check/--no-check", help="Check each full state space against its own "
                               "GAFs: elevator responses of the eta_z law and the wing-root loads, and flutter by "
                               "the p-k method (dzvload.aero.verify); a misfit is a warning."),
    strict: bool = typer.Option(False, "--strict", help="Refuse (exit 2, nothing written) a state space that "
                                "fails the check."),
    json_out: bool = typer.Option(False, "--json", help="Print the summary as JSON."),
    flight_point: Optional[list[str]] = typer.Option(None, "--flight-point", metavar="NAME", help="Build at this "
                                                     "point of the description's flight_points (repeatable; all: "
                                                     "every one); default: its flight."),
    workers: int = typer.Option(1, "--workers", min=1, metavar="N", help="Local worker processes, one plant each."),
    scheduler: Optional[str] = typer.Option(None, "--scheduler", metavar="ADDRESS", help="Build on the Dask "
                                            "cluster of this scheduler (tcp://HOST:PORT), one plant per task; its "
                                            "workers must reach the description's modal files."),
    scheduler_file: Optional[str] = typer.Option(None, "--scheduler-file", metavar="FILE", help="Build on the Dask "
                                                 "cluster of this scheduler file (dask scheduler --scheduler-file)."),
    cache: Optional[Path] = typer.Option(None, "--cache", metavar="DIR", help="Reuse plants built before with the "
                                         "same description, point, options and dzvload (content hash); store new ones."),
) -> None:
    """Build full (and reduced) coupled aeroelastic plants from an FE/aero description (section 3).

    Linear algebra runs on one BLAS thread, and a plant is the same bytes however and wherever
    it is built (one process, local workers, a Dask cluster; docs/architecture.md, Rules).
    """
    from dzvload.blas import single_thread
    from dzvload.errors import InputError

    if strict and not check:
        raise InputError("--strict", True, "the check (--strict refuses what it finds; drop --no-check)")
    if scheduler is not None and scheduler_file is not None:
        raise InputError("--scheduler-file", scheduler_file, "one of --scheduler and --scheduler-file")
    dask = scheduler is not None or scheduler_file is not None
    if dask and workers > 1:
        raise InputError("--workers", workers, "local processes only (the Dask cluster has its own workers)")
    with single_thread():
        _build(config, mass_case, reduce, method, out, sas, json_out, check, strict, flight_point, workers, cache,
               (scheduler, scheduler_file) if dask else None)


def build_check(ac, m) -> dict:
    """A built mass case against its GAFs (:mod:`dzvload.aero.verify`): the elevator responses
    of the full state space and of the reduced model it writes (when reduced), and flutter of
    the full state space."""
    import numpy as np

    from dzvload.aero import verify

    w = verify.response_grid()
    if m.verification is not None and np.array_equal(m.verification[0], w):
        _, exact, fc = m.verification            # the lag search checked this state space already
    else:
        exact = verify.exact_response(ac, m, w)  # once, for the full and the reduced model
        fc = verify.flutter_comparison(ac, m)
    resp = verify.response_errors(exact, w, m.full)
    worst = max(resp, key=resp.get)
    fl = flutter_summary(fc)
    problems = []
    if resp[worst] > verify.RESPONSE_TOLERANCE:
        problems.append(f"its elevator response differs from the GAFs' by {resp[worst]:.1%} of the peak ({worst}; "
                        f"at most {verify.RESPONSE_TOLERANCE:.0%} allowed)")
    out = {"response_error": {k: round(v, 6) for k, v in resp.items()}, "response_error_max": round(resp[worst], 6),
           "response_error_worst_output": worst}
    if m.reduced is not None:
        red = verify.response_errors(exact, w, m.reduced.model)
        rw = max(red, key=red.get)
        out.update(reduced_response_error={k: round(v, 6) for k, v in red.items()},
                   reduced_response_error_max=round(red[rw], 6), reduced_response_error_worst_output=rw)
        if red[rw] > verify.RESPONSE_TOLERANCE:
            problems.append(f"the reduced model's elevator response differs from the GAFs' by {red[rw]:.1%} of the "
                            f"peak ({rw}; at most {verify.RESPONSE_TOLERANCE:.0%} allowed)")
    if fc.pk.unconverged:
        where = ", ".join(f"{b} at {v:.0f} m/s" for b, v in fc.pk.unconverged[:3])
        more = len(fc.pk.unconverged) - 3
        problems.append(f"the p-k iteration did not settle for {where}" + (f" and {more} more" if more > 0 else "")
                        + ": the flutter check is incomplete there")
    fast = verify.unstable_above_table(ac, m)
    if fast.size:
        out["unstable_above_table_rad_s"] = [round(float(abs(z.imag)), 3) for z in fast]
        problems.append(f"it has an unstable mode at {abs(fast[0].imag):.4g} rad/s (real part {fast[0].real:.3g} 1/s), "
                        f"above the GAF table's {m.gaf.k.max() * ac.flight.speed / ac.b_ref:.4g} rad/s: the fit's "
                        "extrapolation destabilises it")
    err = fc.flutter_error
    if err is not None and err > verify.FLUTTER_TOLERANCE:
        what = "flutters in the range only by one method" if not math.isfinite(err) else f"flutters {err:.1%} off"
        problems.append(f"it {what} against the p-k solution on the GAFs (at most {verify.FLUTTER_TOLERANCE:.0%})")
    return {**out, "flutter": fl, "problems": problems}


def check_meta(check: dict) -> dict:
    """What a plant file keeps of its :func:`build_check`: the largest response differences
    (full and, if reduced, the written model), the flutter-speed difference, the
    tolerances and the problems (none: passed)."""
    from dzvload.aero import verify

    out = {"passed": not check["problems"], "problems": list(check["problems"]),
           "response_error_max": check["response_error_max"],
           "response_error_worst_output": check["response_error_worst_output"],
           "flutter_speed_difference": check["flutter"]["flutter_speed_difference"],
           "response_tolerance": verify.RESPONSE_TOLERANCE, "flutter_tolerance": verify.FLUTTER_TOLERANCE}
    if "reduced_response_error_max" in check:
        out["reduced_response_error_max"] = check["reduced_response_error_max"]
        out["reduced_response_error_worst_output"] = check["reduced_response_error_worst_output"]
    return out


def _label(r: dict) -> str:
    return f"mass case {r['mass_case']}" + (f" at {r['flight_point']}" if r.get("flight_point") else "")


_AIRCRAFT: dict = {}


def build_job(cfg, number: int, point: str | None, reduce, method: str, sas: bool, check: bool,
              want_plant: bool) -> tuple[dict, object]:
    """One plant of the grid: mass case ``number`` at flight point ``point`` (None: the
    description's ``flight``), its summary row and, with ``want_plant``, the plant to write."""
    from dzvload.aero.aircraft import build_aircraft
    from dzvload.aero.pipeline import build_case, select_cases

    cfg_p = cfg.at_point(point)
    key = cfg_p.model_dump_json()
    if key not in _AIRCRAFT:       # one aircraft per point in this process (its DLM influence matrices too)
        _AIRCRAFT.clear()
        _AIRCRAFT[key] = build_aircraft(cfg_p)
    ac = _AIRCRAFT[key]
    m = build_case(ac, select_cases(cfg, number)[0], reduce, method)
    row = case_report(ac, m)
    fl = ac.flight
    if point is not None:
        row["flight_point"] = point
    row["flight"] = {"mach": fl.mach, "dynamic_pressure_pa": round(fl.dynamic_pressure, 6),
                     "speed_m_s": round(fl.speed, 6),
                     "altitude_m": round(fl.altitude, 3) if math.isfinite(fl.altitude) else None,
                     "density_kg_m3": round(fl.density, 8)}
    t1 = time.perf_counter()
    if check:
        row["check"] = build_check(ac, m)
        row["check_time_s"] = round(time.perf_counter() - t1, 3)
    plant = None
    if want_plant:
        plant = _plant(ac, m, reduce is not None, sas, row.get("check"))
        if point is not None:       # a study over the envelope reads where the plant flies from its meta
            plant.meta["flight_point"] = point
            plant.meta["altitude_m"] = row["flight"]["altitude_m"]
        if sas:
            row["sas_gains"] = {k: round(v, 6) for k, v in plant.meta["sas_gains"].items()}
    return row, plant


def _grid_task(plan, index: int, tag):
    """Task body for dzvload.sweep.executors: one plant on one BLAS thread."""
    from dzvload.blas import single_thread

    cfg, options = plan
    t0 = time.perf_counter()
    with single_thread():
        out = build_job(cfg, tag[0], tag[1], **options)
    return tag, index, out, time.perf_counter() - t0


def plant_key(cfg, number: int, point: str | None, options: dict) -> str:
    """Content hash of everything a plant depends on: the description at its flight point (other
    points and mass cases left out), the mass case, the build options, the modal files' bytes
    and dzvload's code."""
    import hashlib
    import json

    from dzvload.digests import code_digest, sha256_file

    cfg_p = cfg.at_point(point)
    case = next(c for c in cfg.mass_cases if c.number == number)
    files = {}
    for f in cfg.modes.file or []:
        for name in ("modes_csv", "shapes_csv", "masses_csv", "mass_matrix_csv"):
            path = getattr(f, name)
            if path is not None:
                files[path] = sha256_file(Path(path))
    ident = {"description": cfg_p.model_dump(mode="json", exclude={"flight_points", "mass_cases"}),
             "mass_case": case.model_dump(mode="json"), "options": options, "files": files, "code": code_digest()}
    return hashlib.sha256(json.dumps(ident, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def _from_cache(cache: Path, key: str, want_plant: bool):
    """The cached (row, npz bytes) of ``key``, or None: missing, or not matching its recorded hash."""
    import json

    from dzvload.digests import sha256_bytes

    meta, npz = cache / f"{key}.json", cache / f"{key}.npz"
    try:
        rec = json.loads(meta.read_text())
        data = npz.read_bytes() if rec.get("npz_sha256") else None
    except (OSError, ValueError):
        return None
    if rec.get("key") != key or (data is not None and sha256_bytes(data) != rec["npz_sha256"]):
        return None
    if want_plant and data is None:
        return None
    return rec["row"], data


def _to_cache(cache: Path, key: str, row: dict, data: bytes | None) -> None:
    import json
    import os

    from dzvload.digests import sha256_bytes

    cache.mkdir(parents=True, exist_ok=True)
    if data is not None:
        tmp = cache / f".{key}.npz.{os.getpid()}"
        tmp.write_bytes(data)
        os.replace(tmp, cache / f"{key}.npz")
    rec = {"key": key, "npz_sha256": None if data is None else sha256_bytes(data), "row": row}
    tmp = cache / f".{key}.json.{os.getpid()}"
    tmp.write_text(json.dumps(rec, indent=1, sort_keys=True))
    os.replace(tmp, cache / f"{key}.json")


def _points(cfg, names: list[str] | None) -> list[str | None]:
    if not names:
        return [None]
    if names == ["all"]:
        if not cfg.flight_points:
            from dzvload.errors import InputError

            raise InputError("--flight-point", "all", f"flight_points in {cfg.source} (it has none)")
        return [f.name for f in cfg.flight_points]
    for n in names:
        cfg.at_point(n)          # an unknown name is an input error
    return list(dict.fromkeys(names))


def _results(todo: list, workers: int, dask: Optional[tuple]):
    """The built plants of *todo* as they finish: local processes, or the Dask cluster of
    *dask* = (scheduler address, scheduler file)."""
    from dzvload.sweep.executors import dask_client, dask_results, local_results

    if dask is None:
        yield from local_results(_grid_task, todo, min(workers, len(todo)), 0)
        return
    import hashlib

    cfg, options = todo[0][0]
    label = "build-" + hashlib.sha256((cfg.model_dump_json() + repr(sorted(options.items()))).encode()).hexdigest()[:16]
    with dask_client(*dask) as client:
        yield from dask_results(_grid_task, todo, client, label=label)


def _progress_bar(total: int):
    """A rich progress bar of the plants on a terminal's stderr (None elsewhere)."""
    from rich.console import Console

    console = Console(stderr=True)
    if not console.is_terminal:
        return None
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    bar = Progress(TextColumn("build plants"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                   console=console, transient=True)
    bar.add_task("build", total=total)
    return bar


def _build(config, mass_case, reduce, method, out, sas, json_out, check=True, strict=False, flight_point=None,
           workers=1, cache=None, dask=None) -> None:
    import json
    import os

    from tabulate import tabulate

    from dzvload.aero.pipeline import select_cases
    from dzvload.errors import InputError

    if method not in ("spa", "truncate", "modal"):
        raise InputError("--method", method, "spa, truncate or modal")
    if sas and out is None:
        raise InputError("--sas", True, "--out FILE.npz (the gains are stored in the written plants' meta)")
    cfg = _load(config)
    cases = select_cases(cfg, mass_case)
    points = _points(cfg, flight_point)
    grid = [(c.number, p) for c in cases for p in points]
    paths = _out_paths(out, grid, named=points != [None]) if out is not None else []
    if paths:                  # before anything is built: a plant that cannot be written is not worth building
        try:
            out.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise InputError("--out", str(out), f"a file in a directory that can be made ({exc.strerror})") from None
    want_plant = bool(paths)
    options = {"reduce": reduce, "method": method, "sas": sas, "check": check, "want_plant": want_plant}
    results: dict[int, tuple[dict, bytes | None]] = {}
    keys = {}
    if cache is not None:
        for i, (n, p) in enumerate(grid):
            keys[i] = plant_key(cfg, n, p, {k: v for k, v in options.items() if k != "want_plant"})
            hit = _from_cache(cache, keys[i], want_plant)
            if hit is not None:
                results[i] = hit
    todo = [((cfg, options), i, grid[i]) for i in range(len(grid)) if i not in results]
    if todo:
        from dzvload.models.io import npz_bytes

        bar = _progress_bar(len(grid))   # a terminal only; the summary follows on stdout
        if bar is not None:
            bar.start()
            bar.update(bar.task_ids[0], completed=len(results))
        try:
            for _tag, i, (row, plant), _dt in _results(todo, workers, dask):
                data = npz_bytes(plant) if plant is not None else None
                results[i] = (row, data)
                if cache is not None:
                    _to_cache(cache, keys[i], row, data)
                if bar is not None:
                    bar.console.print(f"{_label(row)}: built in {row['build_time_s']:.1f} s"
                                      + (f", checked in {row['check_time_s']:.1f} s" if check else ""))
                    bar.update(bar.task_ids[0], completed=len(results))
        finally:
            if bar is not None:
                bar.stop()
    rows = [results[i][0] for i in range(len(grid))]
    misfits = [f"{_label(r)}: the state space fails its check: " + "; ".join(r["check"]["problems"])
               for r in rows if check and r["check"]["problems"]]
    if strict and misfits:
        from dzvload.errors import ModelError

        raise ModelError("model build", None, "", message=misfits[0] + " (--strict: nothing written)")
    for i, path in enumerate(paths):
        tmp = path.with_name(f".{path.name}.{os.getpid()}")
        tmp.write_bytes(results[i][1])
        os.replace(tmp, path)
    for line in misfits:
        typer.echo(f"warning: {line}", err=True)
    for r in rows:
        if sas and not r["sas_gains"]["requirement_met"]:
            typer.echo(f"warning: {_label(r)}: no SAS gain meets the requirement (the best has a worst-case decay "
                       f"rate of {r['sas_gains']['decay_rate']:.4f} 1/s)", err=True)
    if json_out:
        typer.echo(json.dumps({"aircraft": cfg.name, "cases": rows, "files": [str(p) for p in paths]}, indent=2))
        return
    head = ["case", "point", "fuel", "states", "ROM", "eta_z peaks [rad/s]", "RFA err", "ROM err max", "ROM err eta_z",
            "vs GAFs: resp err", "reduced", "flutter diff", "time [s]"]

    def flutter_text(r):
        d = r["check"]["flutter"]["flutter_speed_difference"]
        if r["check"]["flutter"]["flutter_only_in_one"]:
            return "one only"
        return "none in range" if r["check"]["flutter"]["pk_flutter"] is None and d == 0 else f"{d:.2%}"

    table = [[r["mass_case"], r.get("flight_point", "-"), r["fuel_fraction"], r["states_full"], r["states_reduced"] or "-",
              ", ".join(f"{w:.3f}" for w in r["eta_z_peaks_rad_s"]), f"{r['rfa_error_total']:.2%}",
              f"{r['rom_error_max']:.2%}" if "rom_error_max" in r else "-",
              f"{r['rom_error_eta_z']:.2%}" if "rom_error_eta_z" in r else "-",
              f"{r['check']['response_error_max']:.1%} ({r['check']['response_error_worst_output']})" if check else "-",
              f"{r['check']['reduced_response_error_max']:.1%} ({r['check']['reduced_response_error_worst_output']})"
              if check and "reduced_response_error_max" in r["check"] else "-",
              flutter_text(r) if check else "-", r["build_time_s"]] for r in rows]
    if points == [None]:
        for t in table:
            del t[1]
        del head[1]
        f = rows[0]["flight"]
        typer.echo(f"{cfg.name}: Ma {f['mach']}, q {f['dynamic_pressure_pa']:.0f} Pa, V {f['speed_m_s']:.2f} m/s")
    else:
        at = {r["flight_point"]: r["flight"] for r in rows}
        typer.echo(f"{cfg.name}: " + "; ".join(f"{p} Ma {at[p]['mach']}, q {at[p]['dynamic_pressure_pa']:.0f} Pa"
                                              for p in points))
    typer.echo(tabulate(table, headers=head))
    for r in rows:
        if "rfa_lag_search" in r:
            typer.echo(_search_text(r))
    for r in rows:
        if "sas_gains" in r:
            g = r["sas_gains"]
            typer.echo(f"{_label(r)}: SAS k_alpha {g['k_alpha']:.6f}, k_q {g['k_q']:.6f} s, "
                       f"worst-case decay rate {g['decay_rate']:.4f} 1/s")
    for p in paths:
        typer.echo(f"wrote {p}")


@model_app.command("modes")
def modes_cmd(
    config: Optional[Path] = _CONFIG,
    mass_case: Optional[int] = _CASE,
    n: int = typer.Option(12, "--n", metavar="N", min=1, help="Elastic modes to list."),
    json_out: bool = typer.Option(False, "--json", help="Print JSON."),
) -> None:
    """Free-free modal table (in vacuo) per mass case: frequency and where the mode moves."""
    import json

    import numpy as np
    from tabulate import tabulate

    from dzvload.aero.aircraft import build_aircraft, case_modes
    from dzvload.aero.pipeline import select_cases

    cfg = _load(config)
    ac = build_aircraft(cfg)
    result = []
    for case in select_cases(cfg, mass_case):
        modal = case_modes(ac, case)  # beam FE modes, or the YAML's modes.file of this mass case
        comp_nodes = {c: sorted({nd for ie in els for nd in ac.beam.elements[ie].nodes})
                      for c, els in ac.component_elements.items()}
        rows = []
        for j in range(modal.n_rigid, min(modal.n_rigid + n, modal.n_modes)):
            ph = modal.phi[:, j].reshape(-1, 6)
            # kinetic-energy share per component (nodal translational part)
            share = {c: float(np.sum(ph[nodes, :3] ** 2)) for c, nodes in comp_nodes.items()}
            tot = sum(share.values()) or 1.0
            dom = max(share, key=share.get)
            axis = "xyz"[int(np.argmax(np.sum(ph[:, :3] ** 2, axis=0)))]
            rows.append({"mode": j - modal.n_rigid + 1, "omega_rad_s": round(float(modal.omega[j]), 4),
                         "f_hz": round(float(modal.omega[j] / (2 * np.pi)), 4), "component": dom,
                         "share": round(share[dom] / tot, 3), "direction": axis,
                         "tip_z": round(float(modal.phi[6 * ac.sensor_nodes["tip"] + 2, j]), 5)})
        result.append({"mass_case": case.number, "fuel_fraction": case.fuel_fraction,
                       "half_model_mass_kg": round(modal.total_mass, 3),
                       "cg_m": [round(float(v), 4) for v in modal.cg], "modes": rows})
    if json_out:
        typer.echo(json.dumps({"aircraft": cfg.name, "cases": result}, indent=2))
        return
    for r in result:
        typer.echo(f"mass case {r['mass_case']} (fuel {r['fuel_fraction']}): half-model mass "
                   f"{r['half_model_mass_kg']:.0f} kg, CG x {r['cg_m'][0]:.3f} m")
        typer.echo(tabulate([[m["mode"], m["omega_rad_s"], m["f_hz"], m["component"], m["share"], m["direction"], m["tip_z"]]
                             for m in r["modes"]],
                            headers=["mode", "omega [rad/s]", "f [Hz]", "mostly", "share", "dir", "tip z"]))
        typer.echo("")


@model_app.command("trim")
def trim_cmd(
    config: Optional[Path] = _CONFIG,
    mass_case: Optional[int] = _CASE,
    flight_point: Optional[str] = _POINT,
    json_out: bool = typer.Option(False, "--json", help="Print JSON."),
) -> None:
    """Flexible 1g trim and static wing-root loads per mass case (section 3.1)."""
    import json

    import numpy as np
    from tabulate import tabulate

    from dzvload.aero.aircraft import build_aircraft, case_modes
    from dzvload.aero.pipeline import select_cases
    from dzvload.aero.trim import LOAD_NAMES, trim

    cfg = _load(config).at_point(flight_point)
    ac = build_aircraft(cfg)
    rows = []
    for case in select_cases(cfg, mass_case):
        tr = trim(ac, case_modes(ac, case))
        tip = float(tr.u[6 * ac.sensor_nodes["tip"] + 2])
        rows.append({"mass_case": case.number, "alpha_deg": round(float(np.rad2deg(tr.alpha)), 4),
                     "elevator_deg": round(float(np.rad2deg(tr.elevator)), 4), "cl": round(tr.cl, 5),
                     "tip_deflection_m": round(tip, 4),
                     "loads": {k: round(float(v), 1) for k, v in zip(LOAD_NAMES, tr.loads_force_summation)},
                     # None for modes from files: no element stiffness to recover forces from
                     "loads_mode_displacement": None if tr.loads_mode_displacement is None else
                     {k: round(float(v), 1) for k, v in zip(LOAD_NAMES, tr.loads_mode_displacement)}})
    if json_out:
        typer.echo(json.dumps({"aircraft": cfg.name, "flight_point": flight_point,
                               "flight": {"mach": ac.flight.mach, "dynamic_pressure_pa": ac.flight.dynamic_pressure},
                               "frame": "structural axes x aft, y right, z up; "
                               "loads on the outboard wing at the cut", "cases": rows}, indent=2))
        return
    typer.echo(tabulate([[r["mass_case"], r["alpha_deg"], r["elevator_deg"], r["cl"], r["tip_deflection_m"],
                          *[r["loads"][k] for k in LOAD_NAMES]] for r in rows],
                        headers=["case", "alpha [deg]", "elev [deg]", "CL", "tip dz [m]", "Fx [N]", "Fy [N]",
                                 "Fz [N]", "Mx [N m]", "My [N m]", "Mz [N m]"]))


def flutter_summary(fc) -> dict:
    """JSON-friendly summary of one mass case's flutter comparison (SI units, None when not in range)."""

    def onset(c):
        if c is None:
            return None
        return {"speed_m_s": round(c.speed, 3), "omega_rad_s": round(c.omega, 4), "mode": c.branch,
                "below_range": c.from_start}

    err = fc.flutter_error
    at = fc.at_flight_speed()
    return {
        "mass_case": fc.mass_case,
        "speeds_m_s": [round(float(fc.speeds[0]), 3), round(float(fc.speeds[-1]), 3), len(fc.speeds)],
        "pk_flutter": onset(fc.first("pk")),
        "state_space_flutter": onset(fc.first("state_space")),
        "k_method_flutter": None if fc.k_method is None else
        {"speed_m_s": round(fc.k_method.speed, 3), "omega_rad_s": round(fc.k_method.omega, 4)},
        "pk_divergence": onset(fc.first("pk", "divergence")),
        "state_space_divergence": onset(fc.first("state_space", "divergence")),
        "flutter_speed_difference": None if err is None or not math.isfinite(err) else round(err, 6),
        "flutter_only_in_one": err is not None and not math.isfinite(err),
        "at_flight_speed": {"modes": at["n_modes"], "frequency_difference": round(at["frequency"], 6),
                            "damping_ratio_difference": round(at["damping_ratio"], 6)},
        "ignored_modes": list(fc.ignored),
        "pk_unconverged": [{"mode": b, "speed_m_s": round(v, 3)} for b, v in fc.pk.unconverged],
        "unstable_roots_1_s": [[round(float(z.real), 5), round(float(z.imag), 5)] for z in fc.unstable_roots],
        "k_max": fc.k_max,
    }


def _speed_text(o) -> str:
    if o is None:
        return "-"
    return ("<= " if o["below_range"] else "") + f"{o['speed_m_s']:.1f} ({o['omega_rad_s']:.2f}, {o['mode']})"


def _flutter_files(tmp: Path, results: list, summaries: list[dict], plots: bool) -> None:
    import json

    import numpy as np
    import pandas as pd

    from dzvload.digests import sha256_file

    rows = []
    for fc in results:
        for method, loci in (("pk", fc.pk), ("state_space", fc.state_space)):
            for j, label in enumerate(loci.labels):
                r = loci.roots[:, j]
                for i, v in enumerate(fc.speeds):
                    if not np.isfinite(r[i]):
                        continue
                    rows.append({"mass_case": fc.mass_case, "method": method, "mode": label, "speed_m_s": float(v),
                                 "sigma_1_s": float(r[i].real), "omega_rad_s": float(abs(r[i].imag)),
                                 "g": float(loci.g[i, j]), "damping_ratio": float(loci.zeta[i, j])})
    pd.DataFrame(rows).to_csv(tmp / "vg.csv", index=False, float_format="%.10g", lineterminator="\n")
    flat = [{"mass_case": s["mass_case"],
             **{f"{key}_{part}": (s[key] or {}).get(part) for key in ("pk_flutter", "state_space_flutter",
                                                                        "k_method_flutter", "pk_divergence")
                for part in ("speed_m_s", "omega_rad_s")},
             "flutter_speed_difference": s["flutter_speed_difference"],
             "frequency_difference_at_flight_speed": s["at_flight_speed"]["frequency_difference"],
             "damping_ratio_difference_at_flight_speed": s["at_flight_speed"]["damping_ratio_difference"]}
            for s in summaries]
    pd.DataFrame(flat).to_csv(tmp / "flutter.csv", index=False, float_format="%.10g", lineterminator="\n")
    names = ["vg.csv", "flutter.csv"]
    if plots:
        from dzvload.report.figures import flutter_figure, save_figure

        for fc in results:
            fig = flutter_figure(fc.speeds, fc.pk.g, fc.pk.omega, fc.state_space.g, fc.state_space.omega,
                                 fc.pk.labels, f"mass case {fc.mass_case}", fc.flight_speed)
            names.append(save_figure(fig, tmp / f"vg_mc{fc.mass_case}.png", "png").name)
    manifest = {"tool": "dzvload", "kind": "flutter", "summary": summaries,
                "files": {n: sha256_file(tmp / n) for n in names}}
    (tmp / "manifest.json").write_text(json.dumps(manifest, indent=2) + "\n", encoding="utf-8")


@model_app.command("flutter")
def flutter_cmd(
    config: Optional[Path] = _CONFIG,
    mass_case: Optional[int] = _CASE,
    speeds: Optional[str] = typer.Option(None, "--speeds", metavar="MIN:MAX:N", help="True airspeeds [m/s] at the "
                                         "flight point's density and Mach (default 0.4 to 1.6 times the flight "
                                         "speed, 61 speeds)."),
    modes: int = typer.Option(20, "--modes", metavar="N", min=1, help="Elastic modes in the solution, besides the "
                              "rigid ones."),
    out: Optional[Path] = typer.Option(None, "--out", "-o", metavar="DIR", help="Write vg.csv (every root), "
                                       "flutter.csv (the onsets) and a V-g/V-f figure per mass case."),
    plots: bool = typer.Option(True, "--plots/--no-plots", help="Draw the figures into --out."),
    force: bool = typer.Option(False, "--force", help="Replace a --out directory that is no dzvload result."),
    json_out: bool = typer.Option(False, "--json", help="Print the summary as JSON."),
    flight_point: Optional[str] = _POINT,
) -> None:
    """Flutter and divergence by the p-k method on the GAFs, beside the built state space and the k-method.

    Each mass case is built as `model build` does (no reduction); its GAFs (splines in k)
    and its state space (the rational fit, rebuilt at each speed) are solved for the same
    modes. Modes without aerodynamic force are left out; unstable rigid-body roots of the
    state space at the flight speed are listed.
    """
    from dzvload.blas import single_thread

    with single_thread():
        _flutter(config, mass_case, speeds, modes, out, plots, force, json_out, flight_point)


def _flutter(config, mass_case, speeds, modes, out, plots, force, json_out, flight_point=None) -> None:
    import json

    from tabulate import tabulate

    from dzvload import outputs
    from dzvload.aero.aircraft import build_aircraft
    from dzvload.aero.pipeline import build_case, select_cases
    from dzvload.aero.verify import flutter_comparison, speed_grid

    cfg = _load(config).at_point(flight_point)
    cases = select_cases(cfg, mass_case)
    ac = build_aircraft(cfg)
    grid = speed_grid(ac.flight.speed, speeds)
    if out is not None:
        outputs.check(out, "run", force, where="--out")
    results, summaries = [], []
    for case in cases:
        fc = flutter_comparison(ac, build_case(ac, case), grid, modes)
        results.append(fc)
        summaries.append(flutter_summary(fc))
    if out is not None:
        outputs.commit(out, lambda tmp: _flutter_files(tmp, results, summaries, plots), force)
    if json_out:
        typer.echo(json.dumps({"aircraft": cfg.name, "mach": ac.flight.mach, "density_kg_m3": ac.flight.density,
                               "flight_speed_m_s": ac.flight.speed, "cases": summaries}, indent=2))
        return
    typer.echo(f"{cfg.name}: Ma {ac.flight.mach}, rho {ac.flight.density:.4f} kg/m^3 held, flight speed "
               f"{ac.flight.speed:.2f} m/s; speeds {grid[0]:.1f}-{grid[-1]:.1f} m/s ({len(grid)}); {modes} elastic modes")
    head = ["case", "flutter p-k [m/s] (rad/s, mode)", "state space", "diff", "k-method", "divergence p-k",
            "at V: freq diff", "damping diff"]
    table = []
    for s in summaries:
        d = s["flutter_speed_difference"]
        km = s["k_method_flutter"]
        table.append([s["mass_case"], _speed_text(s["pk_flutter"]), _speed_text(s["state_space_flutter"]),
                      "only one" if s["flutter_only_in_one"] else f"{d:.2%}",
                      "-" if km is None else f"{km['speed_m_s']:.1f} ({km['omega_rad_s']:.2f})",
                      _speed_text(s["pk_divergence"]), f"{s['at_flight_speed']['frequency_difference']:.2%}",
                      f"{s['at_flight_speed']['damping_ratio_difference']:.4f}"])
    typer.echo(tabulate(table, headers=head))
    for s in summaries:
        notes = []
        if s["ignored_modes"]:
            notes.append("no aerodynamic force (ignored): " + ", ".join(s["ignored_modes"]))
        if s["unstable_roots_1_s"]:
            notes.append("unstable rigid-body roots of the state space at the flight speed: "
                         + ", ".join(f"{re:+.4f}{im:+.4f}j 1/s" for re, im in s["unstable_roots_1_s"]))
        for n in notes:
            typer.echo(f"mass case {s['mass_case']}: {n}")
    if out is not None:
        typer.echo(f"wrote {out}")
