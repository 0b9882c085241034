"""Aircraft from model files (.npz, .mat): same results as the built-in route; bad files."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from dzvload import run as runner
from dzvload.cli import main
from dzvload.errors import InputError

# file names of the standard signals in the "user" files
USER_NAMES = {"alpha": "AoA", "q": "pitch_rate", "theta": "pitch", "nz_cg": "nz_CG", "nz_tip_left": "nz_L",
              "nz_tip_right": "nz_R", "Fx": "WR_Fx", "Fy": "WR_Fy", "Fz": "WR_Fz", "Mx": "WR_Mx", "My": "WR_My", "Mz": "WR_Mz"}

CONTROLLERS = [
    {"type": "none"},
    {"type": "shaper", "kind": "dzv", "omega": 5.94, "zeta": 0.1, "params": {"alpha": 0.25}, "label": "DZV"},
]
MANEUVER = {"type": "push_pull", "push_deg": 0.5, "pull_deg": -0.5, "t_start_s": 0.5, "ramp_s": 0.2, "push_s": 1.0, "pull_s": 1.0}
SIM = {"duration_s": 5.0, "dt_s": 0.005}


@pytest.fixture(scope="module")
def surrogate():
    """Mass cases 4 and 7 of the surrogate (as the runner builds them)."""
    d = {"aircraft": {"builtin": "nacre_bwb_surrogate"}, "mass_cases": [{"id": 4}, {"id": 7}],
         "controllers": CONTROLLERS, "maneuver": MANEUVER, "simulation": SIM}
    from dzvload.models import build_mass_cases
    from dzvload.study import validate_data

    res = runner.resolve(validate_data(d), ".")
    out, rows = runner.run(res)
    cases = {str(c.id): c for c in build_mass_cases(ids=[4, 7])}  # the same deterministic build
    return cases, out, rows


def _user_plant(plant):
    """The surrogate plant as a user's model: own names, no eta_z_law (it must be derived)."""
    keep = [o for o in plant.outputs if o in USER_NAMES]
    sub = plant.select(outputs=keep)
    return sub.rename({"elevator": "de", **{k: USER_NAMES[k] for k in keep}})


def _signals():
    return {"elevator": "de", "outputs": dict(USER_NAMES)}


def _mass_case(c, **plant):
    return {"id": c.id, "name": c.name, "fuel_fraction": c.fuel_fraction, "plant": plant,
            "sas": {"k_alpha": c.sas_gains["k_alpha"], "k_q": c.sas_gains["k_q"]}, "static_loads": dict(c.static_loads)}


def _study(aircraft, mass_cases):
    return {"aircraft": aircraft, "mass_cases": mass_cases, "controllers": CONTROLLERS, "maneuver": MANEUVER, "simulation": SIM}


def test_npz_files_give_the_builtin_results(surrogate, tmp_path):
    from dzvload.models.io import write_npz

    cases, out_b, rows_b = surrogate
    for k, c in cases.items():
        write_npz(_user_plant(c.plant), tmp_path / f"mc{k}.npz")
    st = _study({"signals": _signals()}, [_mass_case(c, file=f"mc{k}.npz") for k, c in cases.items()])
    p = tmp_path / "files.yaml"
    p.write_text(yaml.safe_dump(st, sort_keys=False))
    res, _ = runner.load_and_resolve(p)
    assert "eta_z_law" in res.mass_cases[0].plant.outputs  # derived (Eq. 17)
    assert [i["path"] for i in res.inputs] == ["mc4.npz", "mc7.npz"]
    out, rows = runner.run(res)
    for key in (("4", "DZV"), ("7", "none")):
        for sig in ("Mx", "Fz", "q", "eta_z_law", "elevator"):
            np.testing.assert_allclose(out.signals[key][sig], out_b.signals[key][sig], rtol=0, atol=1e-9 * np.abs(out_b.signals[key][sig]).max())
    val = lambda rr: {(r["mass_case"], r["controller"], r["signal"], r["metric"]): r["value"] for r in rr}
    a, b = val(rows), val(rows_b)
    for k in (("average", "DZV", "Mx", "peak_total_reduction"), ("7", "DZV", "Fx", "absorbed_reduction")):
        assert a[k] == pytest.approx(b[k], rel=1e-7)


def test_mat_file_with_prefixes(surrogate, tmp_path):
    import scipy.io

    cases, out_b, _ = surrogate
    data = {}
    for k, c in cases.items():
        pl = _user_plant(c.plant)
        data.update({f"mc{k}_A": pl.A, f"mc{k}_B": pl.B, f"mc{k}_C": pl.C, f"mc{k}_D": pl.D,
                     f"mc{k}_inputs": np.array(pl.inputs, dtype=object), f"mc{k}_outputs": np.array(pl.outputs, dtype=object)})
    scipy.io.savemat(tmp_path / "bwb.mat", data)
    st = _study({"file": "bwb.mat", "signals": _signals()}, [_mass_case(c, prefix=f"mc{k}") for k, c in cases.items()])
    p = tmp_path / "mat.yaml"
    p.write_text(yaml.safe_dump(st, sort_keys=False))
    res, _ = runner.load_and_resolve(p)
    out, _ = runner.run(res)
    ref = out_b.signals[("7", "DZV")]["My"]
    np.testing.assert_allclose(out.signals[("7", "DZV")]["My"], ref, atol=1e-9 * np.abs(ref).max())


def test_one_file_signal_feeds_both_tips_and_standard_names_need_no_map(surrogate, tmp_path):
    """A symmetric model with one tip acceleration maps it to both tips (the surrogate's two tip
    rows are equal, so the results are the built-in ones); a file whose outputs already carry
    the standard names needs only its elevator, here by its 0-based index."""
    from dzvload.models.io import write_npz

    cases, out_b, _ = surrogate
    c = cases["4"]
    pl = _user_plant(c.plant)
    write_npz(pl.select(outputs=[o for o in pl.outputs if o != "nz_R"]), tmp_path / "sym.npz")
    sig = _signals()
    sig["outputs"]["nz_tip_right"] = "nz_L"
    st = _study({"signals": sig}, [_mass_case(c, file="sym.npz")])
    (tmp_path / "sym.yaml").write_text(yaml.safe_dump(st, sort_keys=False))
    res, _ = runner.load_and_resolve(tmp_path / "sym.yaml")
    out, _ = runner.run(res)
    for s in ("nz_tip_left", "nz_tip_right", "eta_z_law", "Mx"):
        ref = out_b.signals[("4", "DZV")][s]
        np.testing.assert_allclose(out.signals[("4", "DZV")][s], ref, rtol=0, atol=1e-9 * np.abs(ref).max())
    std = c.plant.select(outputs=[o for o in c.plant.outputs if o != "eta_z_law"])
    write_npz(std, tmp_path / "std.npz")
    st = _study({"signals": {"elevator": "0"}}, [_mass_case(c, file="std.npz")])
    (tmp_path / "std.yaml").write_text(yaml.safe_dump(st, sort_keys=False))
    res, _ = runner.load_and_resolve(tmp_path / "std.yaml")
    out, _ = runner.run(res)
    ref = out_b.signals[("4", "DZV")]["eta_z_law"]
    np.testing.assert_allclose(out.signals[("4", "DZV")]["eta_z_law"], ref, rtol=0, atol=1e-9 * np.abs(ref).max())


# ------------------------------------------------------------------- bad model files


def _bad(tmp_path, capsys, study, fragment):
    p = tmp_path / "bad.yaml"
    p.write_text(yaml.safe_dump(study, sort_keys=False))
    before = sorted(x.name for x in tmp_path.iterdir())
    with pytest.raises(SystemExit) as info:
        main(["run", str(p), "--output", str(tmp_path / "out"), "--quiet", "--no-plots"])
    err = capsys.readouterr().err.strip()
    assert info.value.code == 2, err
    assert len(err.splitlines()) == 1 and err.startswith("error: ")
    assert fragment in err, err
    assert sorted(x.name for x in tmp_path.iterdir()) == before


def _write_plant(path, plant, **override):
    from dzvload.models.io import write_npz

    tmp = path.with_suffix(".tmp.npz")
    write_npz(plant, tmp)
    with np.load(tmp) as z:
        arrays = {k: z[k] for k in z.files}
    tmp.unlink()
    arrays.update(override)
    np.savez(path, **arrays)


@pytest.mark.parametrize(
    "override, fragment",
    [
        ("nan", "mass_cases[0].plant.file: mc.npz:A[0,0] = nan - finite entries only"),
        ("rows", "mass_cases[0].plant.file: "),
        ("nz", "aircraft.signals.outputs.nz_cg: 'nz_CG' - an output of mc.npz"),
    ],
)
def test_bad_npz(surrogate, tmp_path, capsys, override, fragment):
    cases, _, _ = surrogate
    c = cases["4"]
    pl = _user_plant(c.plant)
    if override == "nan":
        A = np.array(pl.A)
        A[0, 0] = np.nan
        _write_plant(tmp_path / "mc.npz", pl, A=A)
    elif override == "rows":
        _write_plant(tmp_path / "mc.npz", pl, B=np.zeros((pl.A.shape[0] + 1, 1)))
    else:
        pl = pl.select(outputs=[o for o in pl.outputs if o != "nz_CG"])
        _write_plant(tmp_path / "mc.npz", pl)
    _bad(tmp_path, capsys, _study({"signals": _signals()}, [_mass_case(c, file="mc.npz")]), fragment)


def test_unknown_elevator_name(surrogate, tmp_path, capsys):
    from dzvload.models.io import write_npz

    c = surrogate[0]["4"]
    write_npz(_user_plant(c.plant), tmp_path / "mc.npz")
    sig = dict(_signals(), elevator="delta_e")
    _bad(tmp_path, capsys, _study({"signals": sig}, [_mass_case(c, file="mc.npz")]),
         "aircraft.signals.elevator: 'delta_e' - an input of mc.npz: de")


def test_no_eta_z_law_possible_is_a_warning(surrogate, tmp_path, capsys):
    """A model without the accelerations of Eq. 17 runs (nothing in the study needs the eta_z
    law); one warning line says which figures are left out."""
    from dzvload.models.io import write_npz

    c = surrogate[0]["4"]
    pl = _user_plant(c.plant)
    pl = pl.select(outputs=[o for o in pl.outputs if o != "nz_R"])
    write_npz(pl, tmp_path / "mc.npz")
    sig = _signals()
    del sig["outputs"]["nz_tip_right"]
    p = tmp_path / "study.yaml"
    p.write_text(yaml.safe_dump(_study({"signals": sig}, [_mass_case(c, file="mc.npz")]), sort_keys=False))
    with pytest.raises(SystemExit) as info:
        main(["run", str(p), "--output", str(tmp_path / "out"), "--no-plots"])
    err = capsys.readouterr().err
    assert info.value.code == 0, err
    warns = [ln for ln in err.splitlines() if ln.startswith("warning: ") and not ln.startswith("warning: actuator:")]
    assert warns == ["warning: aircraft: no eta_z_law output and no nz_tip_right to form it (Eq. 17): "
                     "the eta_z-law figures are left out"]


def test_missing_gains_for_files(surrogate, tmp_path, capsys):
    from dzvload.models.io import write_npz

    c = surrogate[0]["4"]
    write_npz(_user_plant(c.plant), tmp_path / "mc.npz")
    mc = _mass_case(c, file="mc.npz")
    del mc["sas"]
    _bad(tmp_path, capsys, _study({"signals": _signals()}, [mc]), "mass_cases[0].sas: missing - SAS gains")


def test_mat_unknown_prefix(surrogate, tmp_path, capsys):
    import scipy.io

    c = surrogate[0]["4"]
    pl = _user_plant(c.plant)
    scipy.io.savemat(tmp_path / "bwb.mat", {"mc4_A": pl.A, "mc4_B": pl.B, "mc4_C": pl.C, "mc4_D": pl.D,
                                            "mc4_inputs": np.array(pl.inputs, dtype=object),
                                            "mc4_outputs": np.array(pl.outputs, dtype=object)})
    _bad(tmp_path, capsys, _study({"file": "bwb.mat", "signals": _signals()}, [_mass_case(c, prefix="mc5")]),
         "mass_cases[0].plant.prefix: bwb.mat:mc5_A = 'mc5' - a prefix present in the file: mc4")


def test_npz_unknown_prefix(surrogate, tmp_path, capsys):
    c = surrogate[0]["4"]
    _write_prefixed_npz(tmp_path / "bwb.npz", {"mc4": _user_plant(c.plant)})
    _bad(tmp_path, capsys, _study({"file": "bwb.npz", "signals": _signals()}, [_mass_case(c, prefix="mc5")]),
         "mass_cases[0].plant.prefix: bwb.npz:mc5_A = 'mc5' - a prefix present in the file: mc4")


def test_a_prefix_is_needed_when_the_file_has_several_plants(surrogate, tmp_path, capsys):
    c = surrogate[0]["4"]
    _write_prefixed_npz(tmp_path / "bwb.npz", {"mc4": _user_plant(c.plant), "mc7": _user_plant(c.plant)})
    _bad(tmp_path, capsys, _study({"file": "bwb.npz", "signals": _signals()}, [_mass_case(c)]),
         "mass_cases[0].plant.prefix: missing - the mass case's prefix in bwb.npz: mc4, mc7")


def test_a_file_without_standard_names_needs_a_map(surrogate, tmp_path, capsys):
    from dzvload.models.io import write_npz

    c = surrogate[0]["4"]
    write_npz(_user_plant(c.plant), tmp_path / "mc.npz")
    st = {"aircraft": {"file": "mc.npz"}, "controllers": CONTROLLERS, "maneuver": MANEUVER, "simulation": SIM}
    _bad(tmp_path, capsys, st, "aircraft.signals: missing - a signal map: mc.npz has no input named 'elevator' (inputs: de)")
    pl = _user_plant(c.plant).rename({"de": "elevator"})
    write_npz(pl, tmp_path / "mc.npz")
    _bad(tmp_path, capsys, st, "aircraft.signals: missing - a signal map: no output of mc.npz has a standard name (AoA,")


def _write_prefixed_npz(path, plants):
    """Several plants in one .npz, one variable prefix each (mc4_A, mc4_B, ...)."""
    arrays = {}
    for pre, pl in plants.items():
        arrays.update({f"{pre}_A": pl.A, f"{pre}_B": pl.B, f"{pre}_C": pl.C, f"{pre}_D": pl.D,
                       f"{pre}_inputs": np.array(pl.inputs), f"{pre}_outputs": np.array(pl.outputs)})
    np.savez(path, **arrays)


def test_a_standard_names_npz_runs_with_no_map_and_no_mass_cases(surrogate, tmp_path):
    """The README's own-model path: one plant with the standard names, written with np.savez;
    the study names the file and nothing else about the aircraft (one mass case, id 1; SAS
    gains, 1 g loads and fuel fraction from the file's meta). Same loads as the built-in route."""
    cases, out_b, _ = surrogate
    c = cases["4"]
    pl = c.plant.select(outputs=[o for o in c.plant.outputs if o in USER_NAMES])  # standard names, no eta_z_law
    meta = {"sas_gains": dict(c.sas_gains), "static_loads": dict(c.static_loads), "fuel_fraction": c.fuel_fraction}
    import json

    np.savez(tmp_path / "aircraft.npz", A=pl.A, B=pl.B, C=pl.C, D=pl.D, inputs=np.array(pl.inputs),
             outputs=np.array(pl.outputs), meta_json=np.array([json.dumps(meta)]))
    st = {"aircraft": {"file": "aircraft.npz"}, "controllers": CONTROLLERS, "maneuver": MANEUVER, "simulation": SIM}
    p = tmp_path / "own.yaml"
    p.write_text(yaml.safe_dump(st, sort_keys=False))
    res, _ = runner.load_and_resolve(p)
    assert [mc.id for mc in res.mass_cases] == ["1"] and "eta_z_law" in res.mass_cases[0].plant.outputs
    assert res.mass_cases[0].static_loads == pytest.approx(dict(c.static_loads))
    out, _ = runner.run(res)
    for sig in ("Mx", "Fz", "eta_z_law"):
        ref = out_b.signals[("4", "DZV")][sig]
        np.testing.assert_allclose(out.signals[("1", "DZV")][sig], ref, rtol=0, atol=1e-9 * np.abs(ref).max())


def test_a_multi_case_npz_runs_every_prefix(surrogate, tmp_path):
    """One .npz with a prefix per mass case, like a .mat: without mass_cases every prefix is
    a mass case (id = prefix); the signal map may name signals by 0-based index."""
    cases, out_b, _ = surrogate
    _write_prefixed_npz(tmp_path / "bwb.npz", {f"mc{k}": _user_plant(c.plant) for k, c in cases.items()})
    user = _user_plant(cases["4"].plant)
    sig = {"elevator": "0", "outputs": {std: str(list(user.outputs).index(name)) for std, name in USER_NAMES.items()}}
    mcs = [dict(_mass_case(c, prefix=f"mc{k}"), id=f"mc{k}") for k, c in cases.items()]
    st = _study({"file": "bwb.npz", "signals": sig}, mcs)
    p = tmp_path / "multi.yaml"
    p.write_text(yaml.safe_dump(st, sort_keys=False))
    res, _ = runner.load_and_resolve(p)
    assert [mc.id for mc in res.mass_cases] == ["mc4", "mc7"]
    out, _ = runner.run(res)
    ref = out_b.signals[("7", "DZV")]["My"]
    np.testing.assert_allclose(out.signals[("mc7", "DZV")]["My"], ref, atol=1e-9 * np.abs(ref).max())
    # no mass_cases: the file's prefixes are the mass cases (gains must then come from the file or fail)
    del st["mass_cases"]
    p.write_text(yaml.safe_dump(st, sort_keys=False))
    with pytest.raises(InputError, match=r"^mass_cases: missing - mass cases with SAS gains: plant 'mc4' of aircraft.file"):
        runner.load_and_resolve(p)
