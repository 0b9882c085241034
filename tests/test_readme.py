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
