"""The aeroelastic chain on the packaged BWB (dzvload.aero.pipeline) and its CLI commands."""

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from dzvload.aero import config as cfgmod
from dzvload.aero.aircraft import build_aircraft
from dzvload.aero.coupled import freqresp
from dzvload.aero.pipeline import build_case, mode_displacement_loads, select_cases
from dzvload.errors import InputError
from dzvload.models.io import read_npz
from dzvload.models.laws import sas_closed_loop
from dzvload.models.statespace import response_peaks as plant_peaks

SHIPPED_MC4 = Path(__file__).resolve().parents[1] / "dzvload" / "data" / "aircraft" / "bwb_fem" / "bwb_mc4.npz"


@pytest.fixture(scope="module")
def bwb(bwb_chain, bwb_build):
    return bwb_chain[1], bwb_build(4, 40)      # the shipped plant's build (Roger fit, balanced SPA to 40 states)


def test_static_loads_force_summation_equals_mode_displacement(bwb):
    ac, m = bwb
    fs, md = m.trim.loads_force_summation, m.trim.loads_mode_displacement
    # rounding-limited (element force recovery from a stiff centre body): 2e-6 measured
    assert np.allclose(fs, md, rtol=1e-5, atol=1e-5 * np.max(np.abs(fs)))
    assert fs[2] > 0 and fs[3] > 0          # net upward shear and bending on the outboard wing at 1g
    # lift balances weight
    assert m.trim.cl * ac.flight.dynamic_pressure * ac.strips.area.sum() == pytest.approx(m.trim.weight)


def test_full_model_size_and_eq13_states(bwb):
    ac, m = bwb
    ne = m.modal.n_modes - m.modal.n_rigid
    assert m.full.states[:4] == ("u", "w", "theta", "q")
    assert sum(s.startswith(("xi_", "xi_dot_")) for s in m.full.states) == 2 * ne == 2 * ac.config.modes.n_elastic
    # Roger's fit: n_lag lag states per GAF column (every mode and the elevator)
    assert sum(s.startswith("lag_") for s in m.full.states) == ac.config.rfa.n_lag * (m.modal.n_modes + 1)
    assert m.full.n_states == 4 + 2 * ne + ac.config.rfa.n_lag * (m.modal.n_modes + 1)


def _window_peak(peaks, lo, hi):
    inside = [p for p in peaks if lo <= p[0] <= hi]
    assert inside, f"no eta_z-law peak in [{lo}, {hi}] rad/s"
    return max(inside, key=lambda p: p[1])


def eta_z_peaks(plant):
    """Resonance peaks (rad/s, dB) of the plant's only input to eta_z_law in 1-30 rad/s."""
    return plant_peaks(plant, plant.inputs[0], "eta_z_law", 1.0, 30.0, n=600)


def _sas_loop_mc4(m):
    """MC4's full model in the SAS loop with the study's gains (designed on the shipped 40-state plant)."""
    g = read_npz(SHIPPED_MC4).meta["sas_gains"]
    return sas_closed_loop(m.full, g)


def test_eta_z_peaks_of_mass_case_4(bwb):
    """Fig. 7: MC4's elevator -> eta_z-law response of the SAS aircraft (the paper's "original
    aircraft", section 5) peaks at 5.94 and 12.58 rad/s (first and second wing bending; the outer
    wing's mass and stiffness are tuned for it on the shipped plant, benchmarks/tune_bwb_fem.py).
    Full 1368-state model; without the SAS the first peak lies 2 % higher."""
    _, m = bwb
    pk = eta_z_peaks(_sas_loop_mc4(m))
    assert _window_peak(pk, 3.0, 9.0)[0] == pytest.approx(5.94, rel=5e-3)
    assert _window_peak(pk, 9.0, 18.0)[0] == pytest.approx(12.58, rel=5e-3)
    open_loop = eta_z_peaks(m.full)
    assert 5.94 < _window_peak(open_loop, 3.0, 9.0)[0] < 5.94 * 1.03


@pytest.mark.slow(reason="builds the chain model of all seven mass cases")
def test_eta_z_peaks_move_down_with_fuel():
    """More fuel in the wing tanks, lower wing-bending frequencies: the first peak of MC1 lies
    above MC4's, MC7's below (Table 1 cases, same structure)."""
    cfg = cfgmod.load()
    ac = build_aircraft(cfg)
    first = {}
    for n in (1, 7):
        mc = build_case(ac, select_cases(cfg, n)[0])
        first[n] = _window_peak(eta_z_peaks(mc.full), 3.0, 9.0)[0]
    assert first[1] > 5.94 * 1.05 and first[7] < 5.94 / 1.05


def test_two_dominant_eta_z_peaks_of_mass_case_4(bwb):
    """Fig. 7 shows two peaks below 30 rad/s: the third one of bwb_fem (23.1 rad/s, a mode with
    centre-body bending, zeta 0.05) must stay below the first (the centre-body box's stiffness
    sets it; at 1.67 x the shipped EI it was the larger, |G| 874 against 784)."""
    _, m = bwb
    pk = eta_z_peaks(_sas_loop_mc4(m))
    w = sorted(p[0] for p in sorted(pk, key=lambda p: -p[1])[:2])
    assert w[0] == pytest.approx(5.94, rel=5e-3)
    assert w[1] == pytest.approx(12.58, rel=5e-3)


def test_reduced_model_matches_full_model_to_30_rad_s(bwb):
    """Asked for 40 states, mass case 4's build takes 37: the balanced models of 38 to 44 states
    have a pole faster than POLE_LIMIT (the nearest order without one, NEARBY_ORDERS)."""
    from dzvload.aero.pipeline import POLE_LIMIT

    _, m = bwb
    assert m.reduced.model.n_states == 37 and m.reduced.method == "spa"
    assert np.abs(np.linalg.eigvals(m.reduced.model.A)).max() <= POLE_LIMIT
    assert max(m.rom_error.values()) < 0.02
    keep = ["u", "w", "theta", "q"]
    assert m.reduced.model.states[:4] == tuple(keep)  # flight-mechanics states kept as they are
    # unstable (flight-mechanics) poles survive the reduction
    up_full = np.sort(np.linalg.eigvals(m.full.A).real)[-1]
    up_red = np.sort(np.linalg.eigvals(m.reduced.model.A).real)[-1]
    assert up_red == pytest.approx(up_full, rel=1e-2)


def test_eta_z_law_is_tip_minus_cg(bwb):
    _, m = bwb
    i = {n: k for k, n in enumerate(m.full.outputs)}
    c, d = m.full.C, m.full.D
    assert np.allclose(c[i["eta_z_law"]], 0.5 * (c[i["nz_tip_left"]] + c[i["nz_tip_right"]]) - c[i["nz_cg"]])
    assert np.allclose(d[i["eta_z_law"]], 0.5 * (d[i["nz_tip_left"]] + d[i["nz_tip_right"]]) - d[i["nz_cg"]])


def test_dynamic_force_summation_against_mode_displacement(bwb):
    """Second method for the root bending moment: the mode-displacement recovery with the
    model's 94 elastic modes stays within 8 % of force summation in 0.5-20 rad/s (6 %
    measured; what is left is the static part of the modes left out and the structural
    damping force; tests/test_aero_loads.py checks force summation = mode acceleration
    exactly, and statically both agree exactly with all modes, see the trim test)."""
    ac, m = bwb
    ne = m.modal.n_modes - m.modal.n_rigid
    md_modal = mode_displacement_loads(ac, m.modal)[:, m.modal.n_rigid:]   # 6 x ne
    c_md = np.zeros((6, m.full.n_states))
    xi = [m.full.states.index(f"xi_{j + 1}") for j in range(ne)]
    c_md[:, xi] = md_modal
    w = np.geomspace(0.5, 20.0, 40)
    g_fs = m.full.freqresp("elevator", "Mx", w)
    g_md = freqresp(m.full.A, m.full.B, c_md, np.zeros((6, 1)), w)[:, 3, 0]
    assert np.max(np.abs(g_fs - g_md)) / np.max(np.abs(g_fs)) < 0.08


def test_plant_conversion_and_npz_round_trip(bwb, tmp_path):
    io = pytest.importorskip("dzvload.models.io")
    ac, m = bwb
    plant = replace(m.reduced.model, name="bwb_mc4")
    p = io.write_npz(plant, tmp_path / "p.npz")
    back = io.read_npz(p)
    assert back.outputs == plant.outputs and back.states == plant.states
    assert np.array_equal(back.A, plant.A)


def test_config_errors_name_the_yaml_path(tmp_path):
    import yaml

    raw = yaml.safe_load(open(cfgmod.default_config_path()))
    raw["components"][2]["stations"][0]["gj"] = -1.0
    with pytest.raises(InputError, match=r"components\[2\]\.stations\[0\]\.gj"):
        cfgmod.parse(raw)
    raw = yaml.safe_load(open(cfgmod.default_config_path()))
    raw["modes"]["unknown_key"] = 1
    with pytest.raises(InputError, match="modes.unknown_key"):
        cfgmod.parse(raw)
    with pytest.raises(InputError, match="--mass-case"):
        select_cases(cfgmod.load(), 9)


def _cli(args, capsys):
    import dzvload.commands.aero  # noqa: F401  (attaches the commands to the model group)
    from dzvload.cli import main

    with pytest.raises(SystemExit) as exc:
        main(args)
    return exc.value.code, capsys.readouterr()


def test_cli_modes_trim_and_errors(capsys):
    code, out = _cli(["model", "modes", "--mass-case", "4", "--n", "4", "--json"], capsys)
    assert code == 0
    data = json.loads(out.out)
    assert len(data["cases"][0]["modes"]) == 4
    code, out = _cli(["model", "trim", "--mass-case", "1"], capsys)
    assert code == 0 and "Mx" in out.out
    code, out = _cli(["model", "build", "--mass-case", "9"], capsys)
    assert code == 2 and "--mass-case" in out.err and "Traceback" not in out.err


def test_cli_build_writes_npz(tmp_path, capsys):
    io = pytest.importorskip("dzvload.models.io")
    import yaml

    raw = yaml.safe_load(open(cfgmod.default_config_path()))
    raw["rfa"]["method"] = "minimum_state"    # 8 shared lags: a 200-state model that reduces in a second
    cfg = tmp_path / "ms.yaml"
    cfg.write_text(yaml.safe_dump(raw))
    f = tmp_path / "bwb.npz"
    code, out = _cli(["model", "build", "--config", str(cfg), "--mass-case", "4", "--reduce", "30", "--out", str(f),
                      "--json", "--no-check"], capsys)
    assert code == 0
    rep = json.loads(out.out)["cases"][0]
    assert rep["states_reduced"] == 30 and rep["rom_error_max"] < 0.02
    plant = io.read_npz(f)
    assert plant.n_states == 30 and plant.inputs == ("elevator",)
