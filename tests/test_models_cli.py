"""`dzvload model info/export` end to end (exit codes, JSON content, files)."""

from __future__ import annotations

import json

import pytest

from dzvload.cli import main
from dzvload.models.io import read_npz


def run(args, capsys):
    with pytest.raises(SystemExit) as exc:
        main(args)
    out = capsys.readouterr()
    return exc.value.code, out.out, out.err


def test_model_info_json_mass_case_4(capsys):
    code, out, _ = run(["model", "info", "--mass-case", "4", "--json"], capsys)
    assert code == 0
    data = json.loads(out)
    mc = data["mass_cases"][0]
    assert mc["id"] == 4 and mc["sas_stable"] is True
    peaks = [p["w_rad_s"] for p in mc["eta_z_peaks_open_loop"]]
    assert any(abs(w - 5.94) / 5.94 < 0.03 for w in peaks)
    assert any(abs(w - 12.58) / 12.58 < 0.03 for w in peaks)
    assert {m["kind"] for m in mc["modes"]} >= {"rigid", "elastic"}
    code2, out2, _ = run(["model", "info", "--mass-case", "4", "--json"], capsys)
    assert out2 == out  # deterministic


def test_model_info_text_and_errors(capsys):
    code, out, _ = run(["model", "info", "--mass-case", "1"], capsys)
    assert code == 0 and "eta_z law peaks" in out and "static margin" in out
    code, _, err = run(["model", "info", "--mass-case", "9"], capsys)
    assert code == 2 and err.startswith("error: --mass-case") and "Traceback" not in err
    code, _, err = run(["model", "info", "--aircraft", "/nonexistent.yaml"], capsys)
    assert code == 2 and "readable" in err


def test_model_export_npz(tmp_path, capsys):
    code, out, _ = run(["model", "export", "--out", str(tmp_path), "--mass-case", "2"], capsys)
    assert code == 0
    p = read_npz(out.strip())
    assert p.inputs == ("elevator",) and "eta_z_law" in p.outputs and p.meta["mass_case"] == 2


def test_info_describes_a_plant_file_and_a_chain_config(tmp_path, capsys):
    """A plant file: its poles and modes are the eigenvalues of its A (a second method: numpy),
    its SAS loop's stability and its meta's 1 g loads are shown; a chain YAML gives its full
    plants; two sources at once are refused in one line."""
    import numpy as np

    from dzvload.models.io import read_plant, write_npz
    from dzvload.models.surrogate import build_mass_cases, load_aircraft_config

    case = build_mass_cases(load_aircraft_config(None), ids=[4])[0]
    plant = case.plant
    from dataclasses import replace

    plant = replace(plant, meta=dict(plant.meta or {}, sas_gains=dict(case.sas_gains), static_loads=dict(case.static_loads)))
    write_npz(plant, tmp_path / "mc4.npz")
    code, out, _ = run(["model", "info", "--plant", str(tmp_path / "mc4.npz"), "--json"], capsys)
    assert code == 0
    (s,) = json.loads(out)["plants"]
    ev = np.linalg.eigvals(read_plant(tmp_path / "mc4.npz").A)
    light = sorted(abs(z) for z in ev if z.imag > 0 and -z.real / abs(z) < 0.3)
    assert [m["wn_rad_s"] for m in s["lightly_damped_modes"]] == pytest.approx(light, rel=1e-5)
    assert s["sas_stable"] is True and s["static_loads"]["Mx"] == pytest.approx(case.static_loads["Mx"], rel=1e-5)
    assert s["open_loop_stable"] == bool(np.max(ev.real) < 0)
    code, out, _ = run(["model", "info", "--config", "configs/aircraft/bwb_fem.yaml", "--mass-case", "4"], capsys)
    # 96 modes (2 rigid, 94 elastic) and their rates, and 12 lag states for each of the 98 GAF columns
    assert code == 0 and f"{2 * 96 + 12 * 98} states" in out and "eta_z law peaks" in out
    code, _, err = run(["model", "info", "--plant", str(tmp_path / "mc4.npz"), "--config", "x.yaml"], capsys)
    assert code == 2 and err.strip().startswith("error: --config: one of --aircraft, --plant, --config")
