"""Every shipped study (studies/*.yaml) is packaged and resolves: schema, model, loop stability, time step."""

from __future__ import annotations

from pathlib import Path

import pytest

from dzvload import run as runner

ROOT = Path(__file__).resolve().parents[1]
STUDIES = sorted((ROOT / "studies").glob("*.yaml"))


def test_every_study_is_a_link_into_the_package():
    assert len(STUDIES) >= 6
    for p in STUDIES:
        assert p.resolve().parent == ROOT / "dzvload" / "data" / "studies", p


@pytest.mark.parametrize("path", STUDIES, ids=[p.stem for p in STUDIES])
def test_shipped_study_resolves(path):
    res, _ = runner.load_and_resolve(path)
    assert len(res.mass_cases) >= 3 and res.warnings == []
    builtin = getattr(res.study.aircraft, "builtin", None)
    assert builtin in ("bwb_fem", "nacre_bwb_surrogate")
    if builtin == "bwb_fem":       # the chain's plants need the 1 ms step
        assert res.study.simulation.dt_s <= 1e-3
