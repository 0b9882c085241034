"""Shared fixtures and the suite's rules for markers and time limits.

- Every test has a time limit (pytest-timeout, ``timeout`` in pyproject.toml): a test that
  hangs fails instead of stalling the run.
- A test that needs longer carries ``@pytest.mark.slow(reason="...")``: the reason is
  required, and such a test gets :data:`SLOW_TIMEOUT` unless it sets its own
  ``@pytest.mark.timeout``. ``python -m pytest -m "not slow"`` is the quick loop.
- Tests that start a Dask cluster carry ``@pytest.mark.dask``.
- The aeroelastic chain's builds of the packaged BWB are session fixtures, built once with
  one BLAS thread (the same plants on any core count, and no thread oversubscription on a
  shared machine).
"""

from __future__ import annotations

import os

import pytest

from dzvload.blas import single_thread

os.environ.setdefault("MPLBACKEND", "Agg")

#: Time limit [s] of a test marked slow (the default limit is pyproject.toml's ``timeout``).
SLOW_TIMEOUT = 900


def pytest_collection_modifyitems(config, items):
    for item in items:
        slow = item.get_closest_marker("slow")
        if slow is None:
            continue
        if not str(slow.kwargs.get("reason", "")).strip():
            raise pytest.UsageError(f"{item.nodeid}: @pytest.mark.slow needs reason='why it takes long'")
        if item.get_closest_marker("timeout") is None:
            item.add_marker(pytest.mark.timeout(SLOW_TIMEOUT))


@pytest.fixture(scope="session")
def bwb_chain():
    """``(config, aircraft)`` of the packaged BWB (``dzvload.aero``), built once."""
    from dzvload.aero import config as cfgmod
    from dzvload.aero.aircraft import build_aircraft

    cfg = cfgmod.load()
    with single_thread():
        return cfg, build_aircraft(cfg)


@pytest.fixture(scope="session")
def bwb_build(bwb_chain):
    """``build(mass_case, reduce_states=None, method="spa", rfa=None)``: the chain's model of a
    mass case of the packaged BWB (:func:`dzvload.aero.pipeline.build_case`), each built once per
    session. ``rfa`` replaces the packaged fit's method (``"minimum_state"``: 8 shared lags, a
    200-state full model that reduces in a second, for tests of the chain's algorithms)."""
    from dataclasses import replace

    from dzvload.aero.pipeline import build_case, select_cases

    cfg, ac = bwb_chain
    built: dict = {}

    def build(mass_case: int = 4, reduce_states: int | None = None, method: str = "spa", rfa: str | None = None):
        key = (mass_case, reduce_states, method, rfa)
        if key not in built:
            air = ac
            if rfa is not None and rfa != cfg.rfa.method:
                air = replace(ac, config=cfg.model_copy(update={"rfa": cfg.rfa.model_copy(update={"method": rfa, "n_lag": 8})}))
            with single_thread():
                built[key] = build_case(air, select_cases(cfg, mass_case)[0], reduce_states, method)
        return built[key]

    return build


@pytest.fixture(scope="session")
def bwb_mc4_modes(bwb_chain):
    """``(mass case 4, its full free-free FE modal model)`` of the packaged BWB."""
    from dzvload.aero.beam import modal_analysis
    from dzvload.aero.pipeline import select_cases

    cfg, ac = bwb_chain
    case = select_cases(cfg, 4)[0]
    with single_thread():
        return case, modal_analysis(ac.beam, case.fuel_fraction, None, cfg.modes.damping)
