"""`dzvload model ...` commands. ``model_app`` is the group; other modules may add to it."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

model_app = typer.Typer(help="Aircraft models: inspect, build, convert.", no_args_is_help=True, rich_markup_mode=None)


def register(app: typer.Typer) -> None:
    """Add the ``model`` group to *app*."""
    app.add_typer(model_app, name="model")


def _round(x, nd: int = 6):
    if isinstance(x, float):
        return float(f"{x:.{nd}g}")
    if isinstance(x, dict):
        return {k: _round(v, nd) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_round(v, nd) for v in x]
    return x


def case_summary(case, tau: float) -> dict:
    """Everything ``model info`` shows for one mass case (JSON-friendly, SI units)."""
    import numpy as np

    from dzvload.models.laws import loop_poles, sas_loop
    from dzvload.models.statespace import response_peaks
    from dzvload.models.surrogate import classify_poles

    plant = case.plant
    sas = sas_loop(plant, case.sas_gains, tau)

    def poles(ev):
        return [[float(z.real), float(z.imag)] for z in ev if z.imag >= 0]

    info = case.info
    return {
        "id": case.id,
        "name": case.name,
        "fuel_fraction": case.fuel_fraction,
        "mass_kg": info["mass_kg"],
        "x_cg_m": info["x_cg_m"],
        "x_cg_mac": info["x_cg_mac"],
        "I_yy_kg_m2": info["I_yy_kg_m2"],
        "static_margin_rigid": info["static_margin_rigid"],
        "static_margin_flexible": info["static_margin_flexible"],
        "open_loop_stable": bool(np.max(plant.poles().real) < 0),
        "trim": info["trim"],
        "poles_open_loop": poles(plant.poles()),
        "poles_sas": poles(loop_poles(sas)),
        "sas_stable": bool(np.max(loop_poles(sas).real) < 0),
        "modes": classify_poles(case),
        "modes_in_vacuo": info["modes_in_vacuo"],
        "eta_z_peaks_open_loop": [{"w_rad_s": w, "dB": db} for w, db in response_peaks(plant, "elevator", "eta_z_law", 0.3, 60.0)],
        "eta_z_peaks_sas": [{"w_rad_s": w, "dB": db} for w, db in response_peaks(sas, "pilot", "eta_z_law", 0.3, 60.0)],
        "sas_gains": case.sas_gains,
        "cas_gains": case.cas_gains,
        "static_loads": case.static_loads,
    }


def _text(s: dict) -> str:
    from tabulate import tabulate

    lines = [
        f"Mass case {s['id']} ({s['name']}), fuel fraction {s['fuel_fraction']:g}: "
        f"mass {s['mass_kg'] / 1e3:.1f} t, CG {s['x_cg_m']:.2f} m ({100 * s['x_cg_mac']:.1f} % MAC), "
        f"I_yy {s['I_yy_kg_m2']:.3e} kg m2",
        f"  static margin: rigid {100 * s['static_margin_rigid']:+.1f} % MAC, flexible {100 * s['static_margin_flexible']:+.1f} % MAC; "
        f"open loop {'stable' if s['open_loop_stable'] else 'UNSTABLE'}; with SAS {'stable' if s['sas_stable'] else 'UNSTABLE'}",
        f"  trim: alpha0 {s['trim']['alpha0_rad'] * 57.29578:.2f} deg, elevator0 {s['trim']['elevator0_rad'] * 57.29578:.2f} deg, "
        f"thrust {s['trim']['thrust_N'] / 1e3:.1f} kN",
        f"  SAS gains: k_alpha {s['sas_gains']['k_alpha']:.4f}, k_q {s['sas_gains']['k_q']:.4f} s;  "
        f"CAS gains: k_alpha {s['cas_gains']['k_alpha']:.4f}, kp {s['cas_gains']['kp']:.4f} s, ki {s['cas_gains']['ki']:.4f}",
    ]
    rows = [[m["kind"] + (f" {m['mode']}" if m["mode"] else ""), f"{m['real']:.4f}", f"{m['imag']:.4f}", f"{m['wn']:.3f}",
             f"{m['wn'] / 6.283185307:.3f}", f"{m['zeta']:.3f}"] for m in s["modes"]]
    lines.append(tabulate(rows, headers=["open-loop pole", "Re [1/s]", "Im [rad/s]", "wn [rad/s]", "f [Hz]", "zeta"],
                          tablefmt="simple"))
    sas = ", ".join(f"{re:.3f}{im:+.3f}j" for re, im in s["poles_sas"] if abs(complex(re, im)) < 5)
    lines.append(f"  SAS slow poles (|s| < 5): {sas}")
    pk = ", ".join(f"{p['w_rad_s']:.3f} rad/s ({p['dB']:.1f} dB)" for p in s["eta_z_peaks_open_loop"])
    lines.append(f"  eta_z law peaks, open loop [(m/s2)/rad]: {pk}")
    pk = ", ".join(f"{p['w_rad_s']:.3f} rad/s ({p['dB']:.1f} dB)" for p in s["eta_z_peaks_sas"])
    lines.append(f"  eta_z law peaks, with SAS: {pk}")
    sl = ", ".join(f"{k} {v:.4g}" for k, v in s["static_loads"].items())
    lines.append(f"  1g wing-root loads [N, N m]: {sl}")
    return "\n".join(lines)


def plant_summary(plant, tau: float = 0.05) -> dict:
    """What ``model info`` shows for any plant (a file's or the chain's; JSON-friendly, SI).

    Open-loop poles, the lightly damped modes (damping ratio below 0.3), the SAS loop's poles
    when the plant's meta has SAS gains (an actuator of time constant ``tau`` [s]), the
    eta_z-law resonance peaks when the plant has that output, and the meta's 1 g loads.
    """
    import numpy as np

    from dzvload.models.laws import loop_poles, sas_loop
    from dzvload.models.statespace import response_peaks

    ev = plant.poles()
    up = [z for z in ev if z.imag >= 0]

    def modes(roots):
        out = []
        for z in sorted(roots, key=abs):
            wn = abs(z)
            if z.imag > 0 and wn > 0 and -z.real / wn < 0.3:
                out.append({"wn_rad_s": float(wn), "zeta": float(-z.real / wn)})
        return out

    meta = dict(plant.meta or {})
    gains = meta.get("sas_gains")
    s = {"name": plant.name, "states": plant.n_states, "inputs": list(plant.inputs), "outputs": list(plant.outputs),
         "open_loop_stable": bool(np.max(ev.real) < 0),
         "unstable_poles": [[float(z.real), float(z.imag)] for z in up if z.real > 0],
         "lightly_damped_modes": modes(up), "static_loads": meta.get("static_loads"),
         "sas_gains": None if gains is None else {k: gains[k] for k in ("k_alpha", "k_q") if k in gains}}
    if gains is not None and "elevator" in plant.inputs and {"alpha", "q"} <= set(plant.outputs):
        loop = sas_loop(plant, s["sas_gains"], tau)
        lp = loop_poles(loop)
        s["sas_stable"] = bool(np.max(lp.real) < 0)
        s["sas_lightly_damped_modes"] = modes([z for z in lp if z.imag >= 0])
    if "eta_z_law" in plant.outputs and "elevator" in plant.inputs:
        s["eta_z_peaks_open_loop"] = [{"w_rad_s": w, "dB": db}
                                      for w, db in response_peaks(plant, "elevator", "eta_z_law", 0.3, 60.0, n=600)]
    return s


def _plant_text(s: dict) -> str:
    lines = [f"{s['name']}: {s['states']} states, inputs {', '.join(s['inputs'])}; outputs {', '.join(s['outputs'])}",
             "  open loop " + ("stable" if s["open_loop_stable"] else "UNSTABLE: " + ", ".join(
                 f"{re:+.4f}{im:+.4f}j 1/s" for re, im in s["unstable_poles"])),
             "  lightly damped modes (zeta < 0.3): " + (", ".join(f"{m['wn_rad_s']:.3f} rad/s ({m['zeta']:.3f})"
                                                                   for m in s["lightly_damped_modes"][:8]) or "none")]
    if s.get("sas_gains"):
        g = s["sas_gains"]
        lines.append(f"  SAS gains (meta): k_alpha {g.get('k_alpha', float('nan')):.4f}, k_q {g.get('k_q', 0.0):.4f} s; "
                     f"with SAS and a 0.05 s actuator {'stable' if s.get('sas_stable') else 'UNSTABLE'}; modes "
                     + ", ".join(f"{m['wn_rad_s']:.3f} ({m['zeta']:.3f})" for m in s.get("sas_lightly_damped_modes", [])[:6]))
    if s.get("eta_z_peaks_open_loop"):
        lines.append("  eta_z law peaks, open loop: " + ", ".join(f"{p['w_rad_s']:.3f} rad/s ({p['dB']:.1f} dB)"
                                                                 for p in s["eta_z_peaks_open_loop"]))
    if s.get("static_loads"):
        lines.append("  1 g wing-root loads [N, N m] (meta): "
                     + ", ".join(f"{k} {v:.4g}" for k, v in s["static_loads"].items()))
    return "\n".join(lines)


def _info_other(plant_file: Optional[Path], config: Optional[Path], mass_case, as_json: bool) -> None:
    import json

    from dzvload.errors import InputError

    if plant_file is not None:
        from dzvload.models.io import read_plant

        if not plant_file.is_file():
            raise InputError("--plant", str(plant_file), "an existing .npz or .mat plant file")
        plants = [read_plant(plant_file)]
        what = str(plant_file)
    else:
        from dzvload.aero import config as cfgmod
        from dzvload.aero.aircraft import build_aircraft
        from dzvload.aero.pipeline import build_case, select_cases
        from dzvload.blas import single_thread

        cfg = cfgmod.load(config)
        ac = build_aircraft(cfg)
        numbers = mass_case or [None]
        if len(numbers) > 1:
            raise InputError("--mass-case", mass_case, "one mass case with --config (or none: all)")
        with single_thread():
            plants = [build_case(ac, c).full for c in select_cases(cfg, numbers[0])]
        from dataclasses import replace

        plants = [replace(p, name=f"{cfg.name} mass case {c.number}") for p, c in zip(plants, select_cases(cfg, numbers[0]))]
        what = str(config or cfgmod.default_config_path())
    summaries = [_round(plant_summary(p)) for p in plants]
    if as_json:
        typer.echo(json.dumps({"source": what, "plants": summaries}, indent=1, sort_keys=True))
        return
    typer.echo(f"{what}:")
    for s in summaries:
        typer.echo("")
        typer.echo(_plant_text(s))


@model_app.command("info")
def info(
    aircraft: Optional[Path] = typer.Option(None, "--aircraft", metavar="FILE", help="Surrogate aircraft YAML (default: built-in NACRE-class BWB surrogate)."),
    plant_file: Optional[Path] = typer.Option(None, "--plant", metavar="FILE", help="A plant file (.npz or .mat, e.g. from model build) instead of the surrogate."),
    config: Optional[Path] = typer.Option(None, "--config", metavar="FILE", help="An aeroelastic-chain YAML (e.g. configs/aircraft/bwb_fem.yaml): its full plants."),
    mass_case: Optional[list[int]] = typer.Option(None, "--mass-case", metavar="ID", help="Mass case id (repeatable; default: all)."),
    as_json: bool = typer.Option(False, "--json", help="Print JSON instead of text."),
) -> None:
    """Poles (open loop, SAS), modes, static margin and eta_z-law peaks per mass case."""
    import json

    from dzvload.errors import InputError
    from dzvload.models.surrogate import build_mass_cases, load_aircraft_config

    given = [n for n, v in (("--aircraft", aircraft), ("--plant", plant_file), ("--config", config)) if v is not None]
    if len(given) > 1:
        raise InputError(given[1], "", "", message=f"{given[1]}: one of --aircraft, --plant, --config (not {', '.join(given)})")
    if plant_file is not None or config is not None:
        _info_other(plant_file, config, mass_case, as_json)
        return

    cfg = load_aircraft_config(aircraft)
    cases = build_mass_cases(cfg, ids=mass_case or None)
    tau = cfg.control.actuator_time_constant
    summaries = [_round(case_summary(c, tau)) for c in cases]
    if as_json:
        typer.echo(json.dumps({"aircraft": cfg.name, "actuator_time_constant_s": tau, "mass_cases": summaries},
                              indent=1, sort_keys=True))
        return
    typer.echo(f"Aircraft {cfg.name}: Mach {cfg.flight.mach}, q {cfg.flight.dynamic_pressure} Pa "
               f"(SAS checked with a first-order actuator, tau {tau} s)")
    for s in summaries:
        typer.echo("")
        typer.echo(_text(s))


@model_app.command("export")
def export(
    out: Path = typer.Option(..., "--out", metavar="FILE", help="Directory for one .npz per mass case."),
    aircraft: Optional[Path] = typer.Option(None, "--aircraft", metavar="FILE", help="Aircraft YAML (default: built-in surrogate)."),
    mass_case: Optional[list[int]] = typer.Option(None, "--mass-case", metavar="ID", help="Mass case id (repeatable; default: all)."),
) -> None:
    """Write the surrogate's plants as .npz files (readable by every dzvload model reader)."""
    from dzvload.errors import InputError
    from dzvload.models.io import write_npz
    from dzvload.models.surrogate import build_mass_cases, load_aircraft_config

    cfg = load_aircraft_config(aircraft)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError("--out", str(out), f"a writable directory ({exc.strerror})") from None
    for c in build_mass_cases(cfg, ids=mass_case or None):
        path = write_npz(c.plant, out / f"{cfg.name}_mc{c.id}.npz")
        typer.echo(str(path))
