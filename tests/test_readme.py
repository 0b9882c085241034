"""The README's examples run as written (extracted from README.md, run in a temporary directory)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from dzvload.cli import main

README = Path(__file__).resolve().parents[1] / "README.md"


def _section(title: str) -> str:
    text = README.read_text(encoding="utf-8")
    start = text.index(f"## {title}\n")
    end = text.find("\n## ", start + 1)
    return text[start:end if end > 0 else None]


def _blocks(section: str, lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", section, flags=re.S)


def test_own_aircraft_example_runs_verbatim(tmp_path, monkeypatch, capsys):
    sec = _section("Your own aircraft")
    (code,) = _blocks(sec, "python")
    (study,) = _blocks(sec, "yaml")
    (cmd,) = [ln.strip() for ln in sec.splitlines() if ln.startswith("    dzvload ")]
    monkeypatch.chdir(tmp_path)
    exec(compile(code, "README:python", "exec"), {})
    (tmp_path / "my_study.yaml").write_text(study)
    with pytest.raises(SystemExit) as info:
        main(cmd.split()[1:] + ["--no-plots"])
    assert info.value.code == 0, capsys.readouterr().err
    out = tmp_path / "results" / "mine"
    peak = (out / "peak_reduction.csv").read_text()
    assert "Mx - DZV" in peak and "Fz - Butterworth" in peak
    ts = np.load(out / "timeseries.npz")
    assert {"1/DZV/Mx", "1/SAS only/q"} <= set(ts.files)


def test_sign_conventions_as_the_readme_states(tmp_path, monkeypatch):
    """The README's SAS sign convention on its own example model (closed-loop eigenvalues by
    hand, no dzvload), and the sign of the CAS gains it states for the surrogate."""
    sec = _section("Your own aircraft")
    assert "### Sign conventions" in sec
    monkeypatch.chdir(tmp_path)
    exec(compile(_blocks(sec, "python")[0], "README:python", "exec"), {})
    m = np.load(tmp_path / "my_aircraft.npz")
    A, B, C, outs = m["A"], m["B"][:, 0], m["C"], list(m["outputs"])
    sas = re.search(r"k_alpha: ([0-9.]+), k_q: ([0-9.]+)", sec)
    k = float(sas.group(1)) * C[outs.index("alpha")] + float(sas.group(2)) * C[outs.index("q")]

    def short_period(sign):            # elevator = sign * (k_alpha alpha + k_q q): A + B k
        return np.linalg.eigvals((A + sign * np.outer(B, k))[:2, :2])

    plain, stated, flipped = np.linalg.eigvals(A[:2, :2]), short_period(1.0), short_period(-1.0)
    assert B[1] < 0                                      # trailing edge down pitches nose down
    assert stated.real.max() < plain.real.max() < 0 and abs(stated).max() > abs(plain).max()
    assert flipped.real.max() > 0
    from dzvload.models import laws, surrogate

    for mc in surrogate.build_mass_cases(surrogate.load_aircraft_config()):
        g = laws.design_cas_gains(mc.plant, 3.0, 0.7, 1.0)
        assert g["kp"] < 0 and g["ki"] < 0


# ------------------------------------------------------------------ every command line of the README
ROOT = README.parent

#: README commands that take long (prefix -> why); each runs in a slow test of its own group.
SLOW = {
    "dzvload sweep": "three sweeps of 3136 cases as the README writes them (70 s, the surrogate's and a Dask resume)",
    "dzvload tune": "differential evolution over 56 cases per candidate (about 20 s)",
    "dzvload model build": "the aeroelastic chain, reduced, SAS-designed and checked for all seven mass cases (about 4 "
                           "min), and mass case 4 at two flight points (about 20 s)",
    "dzvload model flutter": "p-k flutter of all seven mass cases over 61 speeds (about 30 s)",
    "dzvload tradeoff": "120 designs of eight families on the seven mass cases of the built-in aircraft (about 40 s)",
    "dzvload run studies/bwb_fem_envelope.yaml": "490 cases of 20 001 steps over the flight envelope, with its figures "
                                                "(about 21 s)",
}
#: Commands another test runs (they need files an earlier README block writes).
ELSEWHERE = {"dzvload run my_study.yaml -o results/mine": "test_own_aircraft_example_runs_verbatim"}


def readme_commands() -> list[str]:
    """The README's indented ``dzvload`` command lines, comments stripped, in order."""
    out = []
    for line in README.read_text(encoding="utf-8").splitlines():
        if line.startswith("    dzvload "):
            out.append(line.split("  #")[0].strip())
    return out


def _run_line(line: str, capsys) -> int:
    """Run one README line in the current directory through the CLI (``> FILE`` redirects stdout)."""
    import shlex

    words = shlex.split(line)
    target = None
    if ">" in words:
        i = words.index(">")
        words, target = words[:i], words[i + 1]
    capsys.readouterr()
    with pytest.raises(SystemExit) as info:
        main(words[1:])
    out, err = capsys.readouterr()
    if target is not None:
        Path(target).write_text(out, encoding="utf-8")
    assert info.value.code == 0, f"{line}: exit {info.value.code}: {err.strip()[-400:]}"
    return info.value.code


def _checkout(tmp_path, monkeypatch) -> Path:
    """A working directory that looks like the repository's top level to a README command."""
    for name in ("studies", "configs"):
        (tmp_path / name).symlink_to(ROOT / name)
    monkeypatch.chdir(tmp_path)
    return tmp_path


def test_readme_commands_are_all_covered():
    cmds = readme_commands()
    assert len(cmds) >= 20
    for c in cmds:
        assert c in ELSEWHERE or any(c.startswith(p) for p in SLOW) or c.startswith("dzvload "), c


def test_quick_readme_commands_run_verbatim(tmp_path, monkeypatch, capsys):
    """Every README command not marked slow, in README order (a run, then its --baseline check,
    compare and plot of the same results), in a copy of the repository's top level."""
    root = _checkout(tmp_path, monkeypatch)
    quick = [c for c in readme_commands() if c not in ELSEWHERE and not any(c.startswith(p) for p in SLOW)]
    for line in quick:
        _run_line(line, capsys)
    assert (root / "results" / "nacre" / "manifest.json").exists()
    assert (root / "study.schema.json").read_text().lstrip().startswith("{")
    assert any((root / "graph").iterdir())


@pytest.mark.slow(reason="the README's long commands (sweeps, tuning, model build and flutter) verbatim")
@pytest.mark.parametrize("prefix", sorted(SLOW))
def test_slow_readme_commands_run_verbatim(prefix, tmp_path, monkeypatch, capsys):
    _checkout(tmp_path, monkeypatch)
    lines = [c for c in readme_commands() if c.startswith(prefix)]
    assert lines
    for line in lines:
        _run_line(line, capsys)
