"""`dzvload model build|modes|trim`: the physics-based aeroelastic chain (dzvload.aero).

Adds commands to the ``model`` group of :mod:`dzvload.commands.model`. Heavy imports
happen inside the command functions.
"""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from dzvload.commands.model import model_app


def register(app: typer.Typer) -> None:  # pragma: no cover - commands attach to model_app on import
    """Nothing to add: the commands live in the ``model`` group."""


_CONFIG = typer.Option(None, "--config", metavar="FILE", help="Aircraft FE/aero YAML (default: packaged bwb_fem.yaml).")
_CASE = typer.Option(None, "--mass-case", metavar="ID", help="Mass case number (default: all).")


def _load(config: Optional[Path]):
    from dzvload.aero import config as cfgmod

    return cfgmod.load(config)


def _out_paths(out: Path, numbers: list[int]) -> list[Path]:
    if out.suffix != ".npz":
        from dzvload.errors import InputError

        raise InputError("--out", str(out), "a file name ending in .npz")
    if len(numbers) == 1:
        return [out]
    return [out.with_name(f"{out.stem}_mc{n}{out.suffix}") for n in numbers]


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
        "rfa_error_total": round(m.fit_error.total, 6),
        "rfa_load_error_total": round(m.load_fit_error.total, 6),
        "unstable_poles": [[round(float(z.real), 5), round(float(z.imag), 5)]
                           for z in np.linalg.eigvals(m.full.A) if z.real > 0 and z.imag >= 0],
        "build_time_s": round(m.timings["total"], 3),
    }
    if m.reduced is not None:
        out["rom_error_max"] = round(max(m.rom_error.values()), 6)
        out["rom_error_eta_z"] = round(m.rom_error["eta_z_law"], 6)
        out["rom_error_worst_output"] = max(m.rom_error, key=m.rom_error.get)
    return out


def _plant(ac, m, reduced: bool, sas: bool = False):
    """The built plant; with ``sas`` its meta carries SAS gains designed on it and the 1 g loads."""
    from dataclasses import replace

    from dzvload.aero.trim import LOAD_NAMES

    ss = m.reduced.model if reduced else m.full
    meta = {"source": "dzvload.aero", "aircraft": ac.config.name, "mass_case": m.case.number,
            "fuel_fraction": m.case.fuel_fraction, "reduced": reduced,
            "reduction": None if not reduced else m.reduced.method,
            "speed_m_s": ac.flight.speed, "dynamic_pressure_pa": ac.flight.dynamic_pressure, "mach": ac.flight.mach,
            "static_loads": {k: float(v) for k, v in zip(LOAD_NAMES, m.trim.loads_force_summation)},
            "elastic_states": [s for s in ss.states if s.startswith("xi")]}   # for dzvload sweep's plant.modes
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
                                         "(flight-mechanics and lag states are always kept)."),
    method: str = typer.Option("spa", "--method", metavar="METHOD", help="Reduction: spa (balanced singular perturbation of the "
                               "elastic block, stability preserving, exact at DC; default), modal (keep the lowest "
                               "elastic modes, residualise the others) or truncate (balanced truncation: drops the "
                               "quasi-static elastic deflection, not suited to these plants)."),
    out: Optional[Path] = typer.Option(None, "--out", metavar="FILE", help="Write the plant(s) to FILE.npz "
                                       "(FILE_mc<N>.npz for several mass cases)."),
    sas: bool = typer.Option(False, "--sas", help="Design SAS gains on each written plant "
                             "(dzvload.models.laws.design_sas_gains_full) and store them in its meta."),
    json_out: bool = typer.Option(False, "--json", help="Print the summary as JSON."),
) -> None:
    """Build full (and reduced) coupled aeroelastic plants from an FE/aero description (section 3).

    Linear algebra runs on one BLAS thread, so the plants are the same from run to run
    (the balanced reduction's small Hankel singular values depend on rounding).
    """
    from dzvload.blas import single_thread

    with single_thread():
        _build(config, mass_case, reduce, method, out, sas, json_out)


def _build(config, mass_case, reduce, method, out, sas, json_out) -> None:
    import json

    from tabulate import tabulate

    from dzvload.aero.aircraft import build_aircraft
    from dzvload.aero.pipeline import build_case, select_cases
    from dzvload.errors import InputError

    if method not in ("spa", "truncate", "modal"):
        raise InputError("--method", method, "spa, truncate or modal")
    if sas and out is None:
        raise InputError("--sas", True, "--out FILE.npz (the gains are stored in the written plants' meta)")
    cfg = _load(config)
    cases = select_cases(cfg, mass_case)
    paths = _out_paths(out, [c.number for c in cases]) if out is not None else []
    ac = build_aircraft(cfg)
    rows = []
    for i, case in enumerate(cases):
        m = build_case(ac, case, reduce, method)
        rows.append(case_report(ac, m))
        if paths:
            from dzvload.models.io import write_npz

            plant = _plant(ac, m, reduce is not None, sas)
            if sas:
                rows[-1]["sas_gains"] = {k: round(v, 6) for k, v in plant.meta["sas_gains"].items()}
            write_npz(plant, paths[i])
    if json_out:
        typer.echo(json.dumps({"aircraft": cfg.name, "cases": rows, "files": [str(p) for p in paths]}, indent=2))
        return
    head = ["case", "fuel", "states", "ROM", "eta_z peaks [rad/s]", "RFA err", "ROM err max", "ROM err eta_z", "time [s]"]
    table = [[r["mass_case"], r["fuel_fraction"], r["states_full"], r["states_reduced"] or "-",
              ", ".join(f"{w:.3f}" for w in r["eta_z_peaks_rad_s"]), f"{r['rfa_error_total']:.2%}",
              f"{r['rom_error_max']:.2%}" if "rom_error_max" in r else "-",
              f"{r['rom_error_eta_z']:.2%}" if "rom_error_eta_z" in r else "-", r["build_time_s"]] for r in rows]
    typer.echo(f"{cfg.name}: Ma {ac.flight.mach}, q {ac.flight.dynamic_pressure:.0f} Pa, V {ac.flight.speed:.2f} m/s")
    typer.echo(tabulate(table, headers=head))
    for r in rows:
        if "sas_gains" in r:
            g = r["sas_gains"]
            typer.echo(f"mass case {r['mass_case']}: SAS k_alpha {g['k_alpha']:.6f}, k_q {g['k_q']:.6f} s, "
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
    json_out: bool = typer.Option(False, "--json", help="Print JSON."),
) -> None:
    """Flexible 1g trim and static wing-root loads per mass case (section 3.1)."""
    import json

    import numpy as np
    from tabulate import tabulate

    from dzvload.aero.aircraft import build_aircraft, case_modes
    from dzvload.aero.pipeline import select_cases
    from dzvload.aero.trim import LOAD_NAMES, trim

    cfg = _load(config)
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
        typer.echo(json.dumps({"aircraft": cfg.name, "frame": "structural axes x aft, y right, z up; "
                               "loads on the outboard wing at the cut", "cases": rows}, indent=2))
        return
    typer.echo(tabulate([[r["mass_case"], r["alpha_deg"], r["elevator_deg"], r["cl"], r["tip_deflection_m"],
                          *[r["loads"][k] for k in LOAD_NAMES]] for r in rows],
                        headers=["case", "alpha [deg]", "elev [deg]", "CL", "tip dz [m]", "Fx [N]", "Fy [N]",
                                 "Fz [N]", "Mx [N m]", "My [N m]", "Mz [N m]"]))
