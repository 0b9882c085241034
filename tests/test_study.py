"""Study schema: validation, one-line errors naming the YAML path, JSON Schema."""

from __future__ import annotations

import copy
import json

import pytest

from dzvload import study as S
from dzvload.errors import InputError

BASE = {
    "aircraft": {"builtin": "nacre_bwb_surrogate"},
    "controllers": [
        {"type": "none"},
        {"type": "shaper", "kind": "dzv", "omega": 5.94, "zeta": 0.1, "params": {"alpha": 0.25}, "label": "DZV"},
        {"type": "shaper_params", "A": 0.4254, "T": 0.4020, "alpha": 0.25, "label": "DZV Eq. 18"},
        {"type": "filter", "kind": "butterworth", "omega": 5.94, "label": "Butterworth"},
        {"type": "tf", "num": [35.28], "den": [1, 10.8, 35.28], "label": "Bessel Eq. 22"},
        {"type": "cascade", "label": "2 modes", "stages": [
            {"type": "shaper", "kind": "dzv", "omega": 5.94, "zeta": 0.1},
            {"type": "shaper", "kind": "dzv", "omega": 12.58, "zeta": 0.1},
        ]},
    ],
    "maneuver": {"type": "push_pull", "push_deg": 5.0, "pull_deg": -5.0},
    "simulation": {"duration_s": 20.0, "dt_s": 0.005},
}


def _study(**changes):
    d = copy.deepcopy(BASE)
    for path, value in changes.items():
        node = d
        keys = path.split("__")
        for k in keys[:-1]:
            node = node[int(k)] if k.isdigit() else node[k]
        last = keys[-1]
        if value is _DEL:
            if last.isdigit():
                del node[int(last)]
            else:
                del node[last]
        elif last.isdigit():
            node[int(last)] = value
        else:
            node[last] = value
    return d


_DEL = object()


def test_valid_study_and_defaults():
    st = S.validate_data(copy.deepcopy(BASE))
    assert st.reference_label() == "none"
    assert st.loop.type == "sas"
    a = st.actuator.elevator
    assert (a.tau_s, a.rate_limit_deg_s, a.min_deg, a.max_deg) == (0.0, 30.0, -30.0, 30.0)  # paper, section 5
    assert st.metrics.loads == list(S.LOADS)
    assert st.controllers[5].stages[1].omega == 12.58


def test_loop_shorthand():
    assert S.validate_data(_study(loop="cas")).loop.type == "cas"


@pytest.mark.parametrize(
    "changes, expected",
    [
        ({"controllers__1__omega": -5.94}, "controllers[1].omega: -5.94 - input should be greater than 0 (natural frequency of the mode to cancel [rad/s])"),
        ({"controllers__1__omegaa": 5.0}, "controllers[1].omegaa: unknown key - allowed keys: label, type, kind, omega, zeta, params"),
        ({"controllers__1__omega": _DEL}, "controllers[1].omega: missing - required"),
        ({"controllers__1__type": "shaperx"}, "controllers[1].type: 'shaperx' - one of none, shaper, shaper_params"),
        ({"controllers__1__type": _DEL}, "controllers[1].type: missing - one of none"),
        ({"controllers__1__label": "none"}, "controllers[1].label: 'none' - unique labels (also used by controllers[0])"),
        ({"controllers__1__label": "a/b"}, "controllers[1].label: 'a/b' - a name without '/' or"),
        ({"controllers__1__label": _DEL}, "controllers[1].label: missing - every controller needs a label"),
        ({"controllers__0": _DEL}, "controllers: 0 controllers of type none - exactly one"),
        ({"controllers__5__stages__1__zeta": 1.5}, "controllers[5].stages[1].zeta: 1.5 - input should be less than 1"),
        ({"controllers__2__A": 1.2}, "controllers[2].A: 1.2 - input should be less than or equal to 1"),
        ({"controllers__1__zeta": "0.1"}, "controllers[1].zeta: '0.1' - input should be a valid number"),
        ({"controllers__1__omega": True}, "controllers[1].omega: True - input should be a valid number"),
        ({"maneuver__push_deg": "five"}, "maneuver.push_deg: 'five' - input should be a valid number"),
        ({"maneuver__type": "pushpull"}, "maneuver.type: 'pushpull' - one of push_pull, doublet, step, checked, csv"),
        ({"maneuver__t_start_s": 25.0}, "maneuver.t_start_s: 25.0 - a start before the end of the simulation"),
        ({"simulation__dt_s": 0.0033}, "must be a whole number of steps"),
        ({"simulation__dt_s": float("nan")}, "simulation.dt_s: nan - input should be a finite number"),
        ({"simulation__dt_s": 0.0}, "simulation.dt_s: 0.0 - input should be greater than 0"),
        ({"simulation__record": ["q", "q"]}, "simulation.record: ['q', 'q'] - signal 'q' listed twice"),
        ({"foo": 1}, "foo: unknown key - allowed keys: name, description, aircraft, mass_cases, controllers"),
        ({"aircraft__builtin": "x"}, "aircraft.builtin: 'x' - input should be 'bwb_fem' or 'nacre_bwb_surrogate'"),
        ({"aircraft__bogus": 1}, "aircraft.bogus: unknown key - allowed keys: builtin, config"),
        ({"aircraft": {"format": "npz"}, "mass_cases": None}, "mass_cases: missing - required without aircraft.file"),
        ({"aircraft": {"format": "npz"}, "mass_cases": [{"id": 1}]}, "mass_cases[0].plant: missing - a plant file (or give aircraft.file"),
        ({"mass_cases": [{"id": 1}, {"id": 1}]}, "mass_cases[1].id: 1 - unique mass case ids (also used by mass_cases[0])"),
        ({"mass_cases": [{"id": 1, "static_loads": {"Fq": 1.0}}]}, "unknown load 'Fq'; allowed: Fx, Fy, Fz, Mx, My, Mz"),
        ({"mass_cases": [{"id": 1, "fuel_fraction": 2.0}]}, "mass_cases[0].fuel_fraction: 2.0 - input should be less than or equal to 1"),
        ({"mass_cases": [{"id": 1, "plant": {"file": "a.npz"}}]}, "mass_cases[0].plant: {'file': 'a.npz'} - with the built-in aircraft only plant.case"),
        ({"mass_cases": [{"id": 1, "cas": {"kp": 1.0, "ki": 0.0}}]}, "mass_cases[0].cas: {'kp': 1.0, 'ki': 0.0, 'k_alpha': 0.0} - with loop sas give sas gains"),
        ({"mass_cases": []}, "mass_cases: [] - list should have at least 1 item"),
        ({"actuator": {"elevator": {"min_deg": 3.0}}}, "actuator.elevator.min_deg: 3.0 - an incremental limit below 0 deg"),
        ({"actuator": {"elevator": {"rate_limit_deg_s": -1}}}, "actuator.elevator.rate_limit_deg_s: -1 - input should be greater than 0"),
        ({"actuator": {"aileron": {}}}, "actuator.aileron: unknown key - allowed keys: elevator"),
        ({"loop": "xas"}, "loop.type: 'xas' - input should be 'sas' or 'cas'"),
        ({"metrics": {"peak": "max"}}, "metrics.peak: 'max' - input should be 'incremental' or 'total'"),
        ({"controllers__4__num": []}, "controllers[4].num: [] - list should have at least 1 item"),
        ({"controllers__5__stages": [{"type": "none"}]}, "controllers[5].stages[0].type: 'none' - one of shaper, shaper_params"),
    ],
)
def test_errors_name_the_yaml_path(changes, expected):
    with pytest.raises(InputError) as info:
        S.validate_data(_study(**changes))
    msg = str(info.value)
    assert expected in msg
    assert "\n" not in msg


def test_top_level_must_be_mapping():
    with pytest.raises(InputError, match="study: \\[1, 2\\] - a YAML mapping"):
        S.validate_data([1, 2])


def test_yaml_syntax_error_has_line():
    with pytest.raises(InputError, match=r"s\.yaml line 2, column \d+: YAML syntax error"):
        S.parse_yaml("a: [1, 2\nb: 3\n", "s.yaml")


def test_yaml_duplicate_key_rejected():
    with pytest.raises(InputError, match="s.yaml line 3: 'a' - each key once per mapping"):
        S.parse_yaml("x: 0\na: 1\na: 2\n", "s.yaml")


def test_yaml_exponent_float():
    # YAML 1.1 reads 1e-3 as a string; the study loader reads it as the number 0.001.
    assert S.parse_yaml("a: 1e-3\nb: -2E+2\nc: 1.5\n") == {"a": 0.001, "b": -200.0, "c": 1.5}


def test_load_study_missing_file(tmp_path):
    with pytest.raises(InputError, match="STUDY: .* - an existing study YAML file"):
        S.load_study(tmp_path / "nope.yaml")


def test_load_study_roundtrip(tmp_path):
    import yaml

    p = tmp_path / "s.yaml"
    p.write_text(yaml.safe_dump(BASE))
    st, text = S.load_study(p)
    assert text == p.read_text()
    assert len(st.controllers) == len(BASE["controllers"])


def test_resolved_paths(tmp_path):
    d = _study(maneuver={"type": "csv", "file": "sig/pilot.csv"})
    st = S.validate_data(d)
    r = S.with_resolved_paths(st, tmp_path)
    assert r.maneuver.file == str((tmp_path / "sig/pilot.csv").resolve())
    # JSON round trip of the resolved study validates again (plots re-resolve from it)
    again = S.validate_data(json.loads(json.dumps(r.model_dump(mode="json"))))
    assert again == r


def _props(schema):
    defs = schema.get("$defs", {})
    for name, d in defs.items():
        for prop, spec in d.get("properties", {}).items():
            yield f"{name}.{prop}", spec


def test_json_schema_every_field_documented():
    schema = S.json_schema()
    assert schema["additionalProperties"] is False
    missing = [name for name, spec in _props(schema) if not spec.get("description")]
    assert not missing, missing
    for name, d in schema["$defs"].items():
        if d.get("type") == "object":
            assert d.get("additionalProperties") is False, name


def test_degrees_only_in_deg_fields():
    # Convention: every field whose description gives [deg] ends in _deg or _deg_s.
    for name, spec in _props(S.json_schema()):
        field = name.split(".", 1)[1]
        desc = spec.get("description", "")
        if "[deg" in desc:
            assert field.endswith(("_deg", "_deg_s")), name
