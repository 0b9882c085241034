"""Modes from files in the aircraft YAML (``modes.file``): round trip against
the beam FE path, the lumped-mass variant, and bad input."""

import os
from pathlib import Path

import numpy as np
import pytest
import yaml
from threadpoolctl import threadpool_limits

from dzvload.aero import config as cfgmod
from dzvload.aero.aircraft import build_aircraft, case_modes
from dzvload.aero.beam import ModalModel, constrained_modes, rigid_mass_matrix, write_modal_csv
from dzvload.aero.coupled import freqresp
from dzvload.aero.pipeline import build_case
from dzvload.aero.trim import element_cut_rows, trim
from dzvload.errors import InputError, ModelError


def _abcd(p):
    return p.A, p.B, p.C, p.D


def _nastran_like(fe: ModalModel, seed: int = 1) -> ModalModel:
    """The FE modes as another solver might print them: grids renumbered (1001, 1011, ...)
    and in another order, rigid modes in another basis (mixed, mass-normalised, Ry not
    about the CG), every other elastic mode with the opposite sign."""
    rng = np.random.default_rng(seed)
    perm = rng.permutation(len(fe.grid_xyz))
    dof = (6 * perm[:, None] + np.arange(6)).ravel()
    phi = fe.phi[dof].copy()
    mm = fe.mass_matrix[np.ix_(dof, dof)]
    phi[:, :3] = phi[:, :3] @ np.array([[1.0, 0.2, 0.0], [0.0, 1.0, 0.0], [0.0, 15.0, 1.0]])
    phi[:, :3] /= np.sqrt(np.diag(phi[:, :3].T @ mm @ phi[:, :3]))
    sign = np.ones(fe.n_modes)
    sign[3::2] = -1.0
    return ModalModel(fe.grid_xyz[perm], phi * sign, fe.omega, np.r_[np.ones(3), fe.modal_mass[3:]], fe.damping, 3,
                      fe.rigid_names, mm, fe.total_mass, fe.cg, tuple(int(1001 + 10 * k) for k in perm))


def _yaml_with_files(tmp_path: Path, entry: dict, cases=(4,)) -> Path:
    raw = yaml.safe_load(open(cfgmod.default_config_path()))
    raw["mass_cases"] = [c for c in raw["mass_cases"] if c["number"] in cases]
    raw["modes"]["file"] = [entry] if isinstance(entry, dict) else entry
    p = tmp_path / "aircraft" / "bwb_files.yaml"
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(yaml.safe_dump(raw))
    return p


@pytest.fixture(scope="module")
def fe_mc4(bwb_chain, bwb_mc4_modes):
    return (bwb_chain[1], *bwb_mc4_modes)


@pytest.fixture()
def files(tmp_path, fe_mc4):
    """MC4's modes written with write_modal_csv into aircraft/modes/ (relative to the YAML)."""
    _, _, fe = fe_mc4
    d = tmp_path / "aircraft" / "modes"
    d.mkdir(parents=True)
    write_modal_csv(_nastran_like(fe), d / "mc4_modes.csv", d / "mc4_shapes.csv", mass_matrix_csv=d / "mc4_mass.csv")
    return {"mass_case": 4, "modes_csv": "modes/mc4_modes.csv", "shapes_csv": "modes/mc4_shapes.csv",
            "mass_matrix_csv": "modes/mc4_mass.csv"}


def test_chain_from_files_equals_chain_from_fe(tmp_path, files, fe_mc4, monkeypatch):
    ac, case, fe = fe_mc4
    path = _yaml_with_files(tmp_path, files)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)          # relative paths start at the YAML file, not the working directory
    cfg = cfgmod.load(path)
    assert Path(cfg.modes.file[0].shapes_csv) == path.parent / "modes" / "mc4_shapes.csv"
    acf = build_aircraft(cfg)
    modal = case_modes(acf, cfg.mass_cases[0])
    assert modal.source == "file" and modal.rigid_names == ("Tx", "Tz", "Ry")
    # rigid modes regenerated about the CG of the file's masses: those of the FE
    assert np.allclose(modal.cg, fe.cg, rtol=0, atol=1e-9)
    assert np.allclose(modal.phi[:, :3], fe.phi[:, :3], rtol=0, atol=1e-12)
    assert np.allclose(np.abs(modal.phi[:, 3:]), np.abs(fe.phi[:, 3:]), rtol=0, atol=0)
    assert modal.grid_ids[0] == 1001 and modal.total_mass == pytest.approx(fe.total_mass, rel=1e-13)

    with threadpool_limits(limits=1):  # the FE modes of the files were computed on one BLAS thread
        m_file, m_fe = build_case(acf, cfg.mass_cases[0]), build_case(ac, case)
    # static 1g loads of the trim (force summation; no element stiffness behind files, so no MD)
    fs = m_fe.trim.loads_force_summation
    assert np.allclose(m_file.trim.loads_force_summation, fs, rtol=0, atol=1e-9 * np.max(np.abs(fs)))
    assert m_file.trim.loads_mode_displacement is None
    assert m_file.trim.alpha == pytest.approx(m_fe.trim.alpha, rel=1e-10)
    # the coupled plants: same poles, same frequency response of every output (Eq. 11-17)
    assert m_file.full.states == m_fe.full.states and m_file.full.outputs == m_fe.full.outputs
    lam_f = np.sort_complex(np.linalg.eigvals(m_file.full.A))
    lam_e = np.sort_complex(np.linalg.eigvals(m_fe.full.A))
    assert np.max(np.abs(lam_f - lam_e)) < 1e-8 * np.max(np.abs(lam_e))
    w = np.geomspace(0.1, 30.0, 120)
    g_f, g_e = freqresp(*_abcd(m_file.full), w)[:, :, 0], freqresp(*_abcd(m_fe.full), w)[:, :, 0]
    assert np.all(np.max(np.abs(g_f - g_e), axis=0) < 1e-6 * np.max(np.abs(g_e), axis=0))


def test_lumped_masses_file_gives_force_summation_equal_to_mode_displacement(tmp_path, fe_mc4):
    """CONM2-like grid masses (masses_csv) with the modes of the beam stiffness for those
    masses: the chain's static force summation (gravity from the file's masses) equals
    the mode-displacement recovery from the beam's element stiffness."""
    ac, case, fe = fe_mc4
    m_c = fe.mass_matrix
    lumped = np.zeros_like(m_c)
    for n in range(len(ac.beam.nodes)):
        sl = slice(6 * n, 6 * n + 6)
        mass = float(np.sum(m_c[6 * n + 2, 2::6]))                    # translational row sum
        lumped[sl, sl] = rigid_mass_matrix(mass, (0.05, 0.0, 0.02), np.maximum(np.diag(m_c[sl, sl])[3:], 1.0))
    lam, vec = constrained_modes(ac.beam.stiffness(), lumped, ac.beam.constrained_dofs())
    el = vec[:, 3:]
    from dzvload.aero.beam import mass_properties, rigid_body_modes

    total, cg = mass_properties(lumped, ac.beam.nodes)
    rigid, names = rigid_body_modes(ac.beam.nodes, cg)
    modal = ModalModel(ac.beam.nodes, np.column_stack([rigid, el]), np.r_[np.zeros(3), np.sqrt(lam[3:])],
                       np.r_[np.diag(rigid.T @ lumped @ rigid), np.ones(el.shape[1])],
                       np.r_[np.zeros(3), np.full(el.shape[1], 0.02)], 3, names, lumped, total, cg,
                       tuple(range(len(ac.beam.nodes))))
    d = tmp_path / "aircraft"
    d.mkdir()
    write_modal_csv(modal, d / "m.csv", d / "s.csv", masses_csv=d / "g.csv")
    cfg = cfgmod.load(_yaml_with_files(tmp_path, {"mass_case": 4, "modes_csv": "m.csv", "shapes_csv": "s.csv",
                                                  "masses_csv": "g.csv"}))
    acf = build_aircraft(cfg)
    tr = trim(acf, case_modes(acf, cfg.mass_cases[0]))
    md = element_cut_rows(acf) @ tr.u
    fs = tr.loads_force_summation
    assert np.allclose(md, fs, rtol=0, atol=1e-5 * np.max(np.abs(fs)))  # element-force recovery rounding: ~2e-6 measured
    assert tr.weight == pytest.approx(total * cfg.flight.gravity, rel=1e-12)


def test_writer_refuses_a_consistent_mass_matrix_as_grid_masses(tmp_path, fe_mc4):
    _, _, fe = fe_mc4
    with pytest.raises(ModelError, match="mass_matrix_csv"):
        write_modal_csv(fe, tmp_path / "m.csv", tmp_path / "s.csv", masses_csv=tmp_path / "g.csv")


# ------------------------------------------------------------------ bad input: InputError naming the YAML path
def _expect(path_or_raw, match, tmp_path=None, build=False):
    with pytest.raises(InputError, match=match) as exc:
        cfg = cfgmod.load(path_or_raw)
        if build:
            ac = build_aircraft(cfg)
            case_modes(ac, cfg.mass_cases[0])
    assert "bwb_files.yaml" in str(exc.value)
    return str(exc.value)


def test_missing_file(tmp_path, files):
    files = dict(files, shapes_csv="modes/nowhere.csv")
    msg = _expect(_yaml_with_files(tmp_path, files), r"modes\.file\[0\]\.shapes_csv")
    assert "nowhere.csv" in msg and "existing file" in msg


def test_wrong_columns(tmp_path, files):
    p = tmp_path / "aircraft" / "modes" / "mc4_shapes.csv"
    lines = p.read_text().splitlines()
    p.write_text("\n".join(line.rsplit(",", 1)[0] for line in lines) + "\n")      # drop column R3
    msg = _expect(_yaml_with_files(tmp_path, files), r"modes\.file\[0\].*mc4_shapes\.csv", build=True)
    assert "R3" in msg and "columns required" in msg


def test_grid_off_the_beam_nodes(tmp_path, files):
    p = tmp_path / "aircraft" / "modes" / "mc4_shapes.csv"
    head, *rows = p.read_text().splitlines()
    g0 = rows[0].split(",")[1]

    def shift(line):
        f = line.split(",")
        if f[1] == g0:
            f[3] = repr(float(f[3]) + 0.25)       # y + 0.25 m
        return ",".join(f)

    p.write_text("\n".join([head] + [shift(r) for r in rows]) + "\n")
    msg = _expect(_yaml_with_files(tmp_path, files), r"modes\.file\[0\]\.shapes_csv", build=True)
    assert f"grid {g0}" in msg and "beam nodes" in msg


def test_masses_that_do_not_belong_to_the_modes(tmp_path, files, fe_mc4):
    """The consistent mass matrix lumped (diagonal blocks only): the FE modes are not
    orthogonal with respect to it."""
    _, _, fe = fe_mc4
    d = tmp_path / "aircraft" / "modes"
    mm = fe.mass_matrix
    with open(d / "mc4_grid.csv", "w") as fh:
        fh.write("grid,mass,offset_x,offset_y,offset_z,ixx,iyy,izz\n")
        for n in range(len(fe.grid_xyz)):
            b = mm[6 * n:6 * n + 6, 6 * n:6 * n + 6]
            fh.write(f"{1001 + 10 * n},{float(b[0, 0])!r},0,0,0,{float(b[3, 3])!r},{float(b[4, 4])!r},"
                     f"{float(b[5, 5])!r}\n")
    entry = {k: v for k, v in files.items() if k != "mass_matrix_csv"}
    entry["masses_csv"] = "modes/mc4_grid.csv"
    msg = _expect(_yaml_with_files(tmp_path, entry), r"modes\.file\[0\]\.modes_csv", build=True)
    assert "do not belong" in msg


@pytest.mark.parametrize("change, match", [
    (lambda e: {k: v for k, v in e.items() if k != "mass_matrix_csv"}, r"modes\.file\[0\].*exactly one"),
    (lambda e: dict(e, masses_csv="modes/mc4_mass.csv"), r"modes\.file\[0\].*exactly one"),
    (lambda e: dict(e, mass_case=5), r"modes\.file\[0\]\.mass_case"),
    (lambda e: dict(e, unknown=1), r"modes\.file\[0\]\.unknown"),
])
def test_schema_errors(tmp_path, files, change, match):
    _expect(_yaml_with_files(tmp_path, change(files)), match)


def test_every_mass_case_needs_its_files(tmp_path, files):
    msg = _expect(_yaml_with_files(tmp_path, files, cases=(4, 5)), r"modes\.file")
    assert "5" in msg and "every mass case" in msg


def test_more_elastic_modes_asked_than_in_the_file(tmp_path, files):
    p = _yaml_with_files(tmp_path, files)
    raw = yaml.safe_load(p.read_text())
    raw["modes"]["n_elastic"] = 500
    p.write_text(yaml.safe_dump(raw))
    msg = _expect(p, r"modes\.n_elastic", build=True)
    assert "177" in msg


def test_cli_reports_one_line_and_exit_2(tmp_path, files, capsys):
    import dzvload.commands.aero  # noqa: F401  (attaches the commands to the model group)
    from dzvload.cli import main

    path = _yaml_with_files(tmp_path, dict(files, modes_csv="modes/missing.csv"))
    with pytest.raises(SystemExit) as exc:
        main(["model", "build", "--config", str(path)])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and "Traceback" not in err
    assert "modes.file[0].modes_csv" in err and len(err.strip().splitlines()) == 1
    assert os.path.basename(str(path)) in err


def test_cli_modes_and_trim_use_the_yaml_modes_file(tmp_path, files, fe_mc4, capsys):
    """`dzvload model modes` / `model trim` read modes.file: the same frequencies and 1 g trim as the
    FE modes the files were written from (second path: the beam FE), no mode-displacement loads."""
    import json

    import dzvload.commands.aero  # noqa: F401  (attaches the commands to the model group)
    from dzvload.cli import main

    ac, case, fe = fe_mc4
    path = _yaml_with_files(tmp_path, files)
    with pytest.raises(SystemExit) as exc:
        main(["model", "modes", "--config", str(path), "--json", "--n", "6"])
    assert exc.value.code in (0, None)
    got = [m["omega_rad_s"] for m in json.loads(capsys.readouterr().out)["cases"][0]["modes"]]
    np.testing.assert_allclose(got, np.round(fe.omega[fe.n_rigid:fe.n_rigid + 6], 4), rtol=0, atol=1e-4)
    with pytest.raises(SystemExit) as exc:
        main(["model", "trim", "--config", str(path), "--json"])
    assert exc.value.code in (0, None)
    row = json.loads(capsys.readouterr().out)["cases"][0]
    ref = trim(ac, fe)
    assert row["alpha_deg"] == pytest.approx(np.rad2deg(ref.alpha), abs=2e-4)
    assert row["loads"]["Mx"] == pytest.approx(ref.loads_force_summation[3], rel=1e-6, abs=0.1)
    assert row["loads_mode_displacement"] is None
