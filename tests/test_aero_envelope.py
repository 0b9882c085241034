"""Flight points of an aircraft description and `dzvload model build` over mass case x flight point.

Independent references: the ISA's closed forms (q = 0.7 p M^2 with the 1976 sea-level
pressure; q = rho_0 EAS^2 / 2), the three ways of giving a point agreeing with each other, and
the bytes of plants built without the cache or in one process.
"""

import json

import numpy as np
import pytest
import yaml

from dzvload.aero import config as cfgmod
from dzvload.aero.config import FlightPoint
from dzvload.cli import main
from dzvload.errors import InputError
from dzvload.models.atmosphere import P0, isa


def test_flight_point_closed_forms_and_the_three_ways_agree():
    sea = FlightPoint(name="sl", mach=0.5, altitude_m=0.0).flight(9.80665)
    assert sea.dynamic_pressure == pytest.approx(0.7 * P0 * 0.25, rel=1e-12) and sea.temperature == 288.15
    eas = FlightPoint(name="e", mach=0.6, eas_m_s=140.0).flight(9.80665)
    assert eas.dynamic_pressure == pytest.approx(0.5 * 1.225 * 140.0**2, rel=1e-12)
    for h in (3000.0, 11000.0, 15000.0):
        by_h = FlightPoint(name="h", mach=0.8, altitude_m=h).flight(9.80665)
        by_q = FlightPoint(name="q", mach=0.8, dynamic_pressure=by_h.dynamic_pressure).flight(9.80665)
        assert by_q.temperature == pytest.approx(isa(h)[1], rel=1e-9)
        rho_h = isa(h)[2]
        by_eas = FlightPoint(name="v", mach=0.8, eas_m_s=float(np.sqrt(2 * by_h.dynamic_pressure / 1.225))).flight(9.8)
        assert by_eas.dynamic_pressure == pytest.approx(by_h.dynamic_pressure, rel=1e-12)
        assert 0.5 * rho_h * (0.8 * np.sqrt(1.4 * 287.05287 * isa(h)[1])) ** 2 == pytest.approx(by_h.dynamic_pressure,
                                                                                                  rel=1e-9)


@pytest.mark.parametrize("points, message", [
    ([{"name": "a", "mach": 0.8}], "flight_points[0]: {'name': 'a', 'mach': 0.8} - exactly one of altitude_m, "
     "dynamic_pressure, eas_m_s (given: none)"),
    ([{"name": "a", "mach": 0.8, "altitude_m": 9000.0, "eas_m_s": 150.0}], "(given: altitude_m, eas_m_s)"),
    ([{"name": "a", "mach": 0.3, "eas_m_s": 300.0}], "outside the ISA's 0-20 km"),
    ([{"name": "a", "mach": 0.8, "altitude_m": 25000.0}], "flight_points[0].altitude_m: 25000.0"),
    ([{"name": "a", "mach": 1.2, "altitude_m": 9000.0}], "flight_points[0].mach: 1.2"),
    ([{"name": "a b", "mach": 0.8, "altitude_m": 9000.0}], "flight_points[0].name: 'a b'"),
    ([{"name": "a", "mach": 0.8, "altitude_m": 9000.0}, {"name": "a", "mach": 0.7, "altitude_m": 9000.0}],
     "flight point names must be unique"),
])
def test_bad_flight_points_name_their_yaml_path(points, message):
    raw = yaml.safe_load(open(cfgmod.default_config_path()))
    raw["flight_points"] = points
    with pytest.raises(InputError) as exc:
        cfgmod.parse(raw)
    assert message in str(exc.value) and len(str(exc.value).splitlines()) == 1


def test_an_unknown_flight_point_on_the_command_line_is_exit_2(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["model", "build", "--mass-case", "4", "--flight-point", "M099_h99000", "--no-check"])
    err = capsys.readouterr().err.strip()
    assert exc.value.code == 2 and len(err.splitlines()) == 1 and "--flight-point = 'M099_h99000'" in err
    assert "design" in err and "Traceback" not in err


def _build(args, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["model", "build", "--mass-case", "4", "--no-check", "--json", *args])
    cap = capsys.readouterr()
    assert exc.value.code == 0, cap.err
    return json.loads(cap.out)


def test_grid_build_writes_one_plant_per_point_and_the_cache_reuses_only_what_is_unchanged(tmp_path, capsys,
                                                                                          monkeypatch):
    """Mass case 4 at two points: files FILE_mc4_<point>.npz with the point's flight condition
    in their meta; a second build reads both from the cache (nothing built, same bytes); a
    changed point rebuilds only that point; a cache entry whose bytes do not match its hash
    is rebuilt. The output and cache directories are made."""
    import dzvload.commands.aero as cmd
    from dzvload.models.io import read_npz

    raw = yaml.safe_load(open(cfgmod.default_config_path()))
    cfg_path = tmp_path / "bwb.yaml"
    cfg_path.write_text(yaml.safe_dump(raw))
    out, cache = tmp_path / "out" / "bwb.npz", tmp_path / "cache"      # neither directory there yet
    args = ["--config", str(cfg_path), "--flight-point", "design", "--flight-point", "M070_h09000",
            "--out", str(out), "--cache", str(cache)]
    first = _build(args, capsys)
    files = [tmp_path / "out" / "bwb_mc4_design.npz", tmp_path / "out" / "bwb_mc4_M070_h09000.npz"]
    assert first["files"] == [str(f) for f in files]
    plants = [read_npz(f) for f in files]
    assert [p.meta["flight_point"] for p in plants] == ["design", "M070_h09000"]
    assert plants[0].meta["dynamic_pressure_pa"] == pytest.approx(11069.0, rel=1e-12)
    assert plants[1].meta["mach"] == 0.70
    assert plants[1].meta["dynamic_pressure_pa"] == pytest.approx(0.7 * isa(9000.0)[0] * 0.49, rel=1e-12)
    assert [r["flight_point"] for r in first["cases"]] == ["design", "M070_h09000"]
    data = [f.read_bytes() for f in files]

    built = []
    real = cmd.build_job

    def counting(cfg, number, point, *a, **k):
        built.append(point)
        return real(cfg, number, point, *a, **k)

    monkeypatch.setattr(cmd, "build_job", counting)
    for f in files:
        f.unlink()
    again = _build(args, capsys)
    assert built == [] and [f.read_bytes() for f in files] == data and again["cases"] == first["cases"]

    raw["flight_points"] = [dict(p, mach=0.72) if p["name"] == "M070_h09000" else p for p in raw["flight_points"]]
    cfg_path.write_text(yaml.safe_dump(raw))
    changed = _build(args, capsys)
    assert built == ["M070_h09000"] and files[0].read_bytes() == data[0] and files[1].read_bytes() != data[1]
    assert read_npz(files[1]).meta["mach"] == 0.72 and changed["cases"][0] == first["cases"][0]

    entry = next(p for p in cache.glob("*.npz") if p.read_bytes() == data[0])
    broken = bytearray(entry.read_bytes())
    broken[len(broken) // 2] ^= 0xFF
    entry.write_bytes(bytes(broken))
    built.clear()
    _build(args, capsys)
    assert built == ["design"] and files[0].read_bytes() == data[0]


def test_grid_build_in_worker_processes_gives_the_bytes_of_one_process(tmp_path, capsys):
    one, two = tmp_path / "a" / "p.npz", tmp_path / "b" / "p.npz"
    pts = ["--flight-point", "M078_h11000", "--flight-point", "M085_h13000"]
    _build([*pts, "--out", str(one)], capsys)
    _build([*pts, "--out", str(two), "--workers", "2"], capsys)
    for name in ("p_mc4_M078_h11000.npz", "p_mc4_M085_h13000.npz"):
        assert (one.parent / name).read_bytes() == (two.parent / name).read_bytes()


@pytest.mark.dask
@pytest.mark.slow(reason="four plant builds of the packaged BWB, two on a Dask LocalCluster (about 40 s)")
def test_grid_build_on_a_dask_cluster_gives_the_bytes_of_one_process(tmp_path, capsys):
    from distributed import LocalCluster

    one, two = tmp_path / "a" / "p.npz", tmp_path / "b" / "p.npz"
    pts = ["--flight-point", "M078_h11000", "--flight-point", "M085_h13000"]
    _build([*pts, "--out", str(one)], capsys)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                      host="127.0.0.1") as cluster:
        got = _build([*pts, "--out", str(two), "--scheduler", cluster.scheduler_address], capsys)
    assert [r["flight_point"] for r in got["cases"]] == ["M078_h11000", "M085_h13000"]
    for name in ("p_mc4_M078_h11000.npz", "p_mc4_M085_h13000.npz"):
        assert (one.parent / name).read_bytes() == (two.parent / name).read_bytes()


@pytest.mark.parametrize("args, message", [
    (["--scheduler", "tcp://127.0.0.1:1", "--workers", "2"], "--workers = 2: local processes only"),
    (["--scheduler", "tcp://127.0.0.1:1", "--scheduler-file", "s.json"], "--scheduler-file = 's.json': one of"),
])
def test_a_dask_build_takes_one_executor(args, message, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["model", "build", "--mass-case", "4", "--no-check", *args])
    err = capsys.readouterr().err.strip()
    assert exc.value.code == 2 and len(err.splitlines()) == 1 and message in err, err


@pytest.mark.parametrize("command", [["model", "trim"], ["model", "build", "--no-check"]])
def test_a_point_that_cannot_be_trimmed_is_exit_2_at_its_yaml_path(command, tmp_path, capsys):
    """Mach 0.05 at 19 km (q = 11 Pa) would need an angle of attack of hundreds of degrees."""
    raw = yaml.safe_load(open(cfgmod.default_config_path()))
    raw["flight_points"].append({"name": "slow", "mach": 0.05, "altitude_m": 19000.0})
    cfg = tmp_path / "slow.yaml"
    cfg.write_text(yaml.safe_dump(raw))
    out = tmp_path / "out" / "p.npz"
    with pytest.raises(SystemExit) as exc:
        main([*command, "--config", str(cfg), "--mass-case", "4", "--flight-point", "slow",
              *(["--out", str(out)] if "build" in command else [])])
    err = capsys.readouterr().err.strip()
    assert exc.value.code == 2 and len(err.splitlines()) == 1, err
    assert err.startswith(f"error: flight_points[{len(raw['flight_points']) - 1}] = 'a 1 g trim at alpha ") and \
        "|alpha| <= 15 deg and |elevator| <= 30 deg" in err, err
    assert not out.exists()


def test_trim_at_a_flight_point(capsys):
    """`model trim --flight-point design` (the paper's point given by its dynamic pressure) is the
    trim at the description's own flight; at 9 km and Mach 0.70 the point's dynamic pressure is
    the ISA's, and its lift coefficient carries the same weight: CL q is the same."""
    def trim_json(*extra):
        with pytest.raises(SystemExit) as exc:
            main(["model", "trim", "--mass-case", "4", "--json", *extra])
        assert exc.value.code == 0
        return json.loads(capsys.readouterr().out)

    own, design, low = trim_json(), trim_json("--flight-point", "design"), trim_json("--flight-point", "M070_h09000")
    assert design["cases"][0]["alpha_deg"] == own["cases"][0]["alpha_deg"]
    assert design["cases"][0]["loads"] == pytest.approx(own["cases"][0]["loads"], rel=1e-6)
    q = low["flight"]["dynamic_pressure_pa"]
    assert q == pytest.approx(0.7 * isa(9000.0)[0] * 0.49, rel=1e-12)
    assert low["cases"][0]["cl"] * q == pytest.approx(own["cases"][0]["cl"] * own["flight"]["dynamic_pressure_pa"],
                                                      rel=1e-4)
    assert low["cases"][0]["alpha_deg"] != own["cases"][0]["alpha_deg"]
    with pytest.raises(SystemExit) as exc:
        main(["model", "trim", "--flight-point", "nope"])
    assert exc.value.code == 2 and "--flight-point = 'nope'" in capsys.readouterr().err
