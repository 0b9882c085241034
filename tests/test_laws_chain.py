"""SAS gains of the aeroelastic chain's plants (dzvload.models.laws.design_sas_gains_full).

The shipped bwb_fem plants (dzvload/data/aircraft/bwb_fem/) are open-loop unstable in
pitch. The closed loops are rebuilt here with python-control (``ss``, ``feedback``,
``series``), not with laws.sas_matrix, and their poles checked: stable with the study's
gains for the ideal and a 0.05 s actuator, and for loop-gain factors 0.5 and 2 (the 6 dB gain
margins of MIL-F-9490D that the design asks for).
"""

from __future__ import annotations

from pathlib import Path

import control as ct
import numpy as np
import pytest
import yaml

from dzvload.models.io import read_npz
from dzvload.models.laws import design_sas_gains, design_sas_gains_full, sas_closed_loop, sas_gain_margins

DATA = Path(__file__).resolve().parents[1] / "dzvload" / "data"
FILES = [DATA / "aircraft" / "bwb_fem" / f"bwb_mc{i}.npz" for i in range(1, 8)]
STUDY = DATA / "studies" / "bwb_fem_pushpull.yaml"


def _cl_poles(plant, k_alpha, k_q, tau):
    """Poles of elevator_cmd = pilot + k_alpha alpha + k_q q, by python-control."""
    ia, iq = plant.outputs.index("alpha"), plant.outputs.index("q")
    p = ct.ss(plant.A, plant.B, plant.C[[ia, iq]], plant.D[[ia, iq]])
    if tau > 0:
        p = ct.series(ct.ss(ct.tf([1.0], [tau, 1.0])), p)
    k = ct.ss(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((1, 0)), [[k_alpha, k_q]])
    return ct.poles(ct.feedback(p, k, sign=+1))


@pytest.fixture(scope="module")
def study_gains():
    """The gains the study uses (``aircraft: {builtin: bwb_fem}`` takes them from the files' meta)."""
    assert yaml.safe_load(STUDY.read_text())["aircraft"] == {"builtin": "bwb_fem"}
    return {str(i): {k: read_npz(FILES[i - 1]).meta["sas_gains"][k] for k in ("k_alpha", "k_q")} for i in range(1, 8)}


@pytest.mark.parametrize("i", range(1, 8))
def test_open_loop_pitch_divergence(i):
    """One unstable pole, real: the flexible aircraft is statically unstable (not the phugoid)."""
    ev = np.linalg.eigvals(read_npz(FILES[i - 1]).A)
    un = ev[ev.real > 0]
    assert len(un) == 1 and abs(un[0].imag) < 1e-9 and 0.5 < un[0].real < 2.0

SCALES = (0.5, 1.0, 2.0)


@pytest.mark.parametrize("i", range(1, 8))
def test_study_gains_stabilise_full_order_loop(i, study_gains):
    plant = read_npz(FILES[i - 1])
    g = study_gains[str(i)]
    assert g["k_alpha"] > 0 and g["k_q"] >= 0  # nose-down elevator for alpha and q up (laws.py convention)
    for tau in (0.0, 0.05):
        for scale in SCALES:
            ev = _cl_poles(plant, scale * g["k_alpha"], scale * g["k_q"], tau)
            assert np.max(ev.real) < 0, (tau, scale, np.max(ev.real))


def _worst_decay(plant, g):
    """Slowest decay rate [1/s] of the flight band (|s| <= 8, the two phugoid poles left out) over
    tau in {0, 0.05 s} and gain factors {0.5, 1, 2}, from the python-control closed loops."""
    worst = np.inf
    for tau in (0.0, 0.05):
        for scale in SCALES:
            ev = _cl_poles(plant, scale * g["k_alpha"], scale * g["k_q"], tau)
            ev = ev[np.argsort(np.abs(ev), kind="stable")][2:]
            worst = min(worst, float(np.min(-ev[np.abs(ev) <= 8.0].real)))
    return worst


@pytest.mark.parametrize("i", [1, 4, 7])
def test_design_reproduces_study_gains_and_decay_rate(i, study_gains):
    plant = read_npz(FILES[i - 1])
    g = design_sas_gains_full(plant)
    assert g["k_alpha"] == pytest.approx(study_gains[str(i)]["k_alpha"], rel=1e-5)
    assert g["k_q"] == pytest.approx(study_gains[str(i)]["k_q"], rel=1e-5)
    assert g["k_alpha"] == pytest.approx(plant.meta["sas_gains"]["k_alpha"], rel=1e-5)
    worst = _worst_decay(plant, g)
    assert worst == pytest.approx(g["decay_rate"], rel=1e-6)
    assert worst > 0.0


@pytest.mark.parametrize("i", range(1, 8))
def test_sas_worst_case_decay_meets_the_requirement(i, study_gains):
    """Flight-band poles (the first wing mode included) decay at >= 0.25 1/s for every tau and gain
    factor of the design set, and the gains are the smallest that do: with 5 % less gain some loop
    of the set is unstable (the pitch divergence returns at gain x0.5) or decays slower."""
    plant = read_npz(FILES[i - 1])
    g = study_gains[str(i)]
    assert _worst_decay(plant, g) >= 0.25 - 1e-9
    smaller = {k: 0.95 * v for k, v in g.items()}
    unstable = any(np.max(_cl_poles(plant, sc * smaller["k_alpha"], sc * smaller["k_q"], tau).real) >= 0
                   for tau in (0.0, 0.05) for sc in SCALES)
    assert unstable or _worst_decay(plant, smaller) < 0.25


@pytest.mark.parametrize("i", [1, 7])
def test_gain_margins_against_python_control(i, study_gains):
    """sas_gain_margins: the loop (python-control) is stable just inside the lower margin and
    unstable just outside it; no upper limit up to x20; the 6 dB requirement is met."""
    plant = read_npz(FILES[i - 1])
    g = study_gains[str(i)]
    lo, hi = sas_gain_margins(plant, g, 0.05)
    assert lo <= -6.0 and hi == np.inf
    for f, stable in ((1.001, True), (0.999, False)):
        k = f * 10 ** (lo / 20)
        ev = _cl_poles(plant, k * g["k_alpha"], k * g["k_q"], 0.05)
        assert (np.max(ev.real) < 0) == stable
    assert np.max(_cl_poles(plant, 20 * g["k_alpha"], 20 * g["k_q"], 0.05).real) < 0


@pytest.mark.parametrize("i", [1, 4, 7])
def test_residualised_short_period_design_does_not_stabilise(i):
    """Why the full-order design exists: the quasi-static design leaves the loop unstable."""
    plant = read_npz(FILES[i - 1])
    g = design_sas_gains(plant, 2.2, 0.7)
    assert np.max(_cl_poles(plant, g["k_alpha"], g["k_q"], 0.05).real) > 0


def test_sas_closed_loop_matches_python_control(study_gains):
    """laws.sas_closed_loop (ideal actuator) against python-control's feedback of the same plant:
    same poles, same pilot -> eta_z_law and pilot -> Mx frequency responses."""
    plant = read_npz(FILES[3])
    g = study_gains["4"]
    loop = sas_closed_loop(plant, g)
    ia, iq = plant.outputs.index("alpha"), plant.outputs.index("q")
    p = ct.ss(plant.A, plant.B, plant.C, plant.D)
    k = np.zeros((1, plant.n_outputs))
    k[0, ia], k[0, iq] = g["k_alpha"], g["k_q"]
    ref = ct.feedback(p, ct.ss(np.zeros((0, 0)), np.zeros((0, plant.n_outputs)), np.zeros((1, 0)), k), sign=+1)
    assert np.allclose(np.sort_complex(np.linalg.eigvals(loop.A)), np.sort_complex(ct.poles(ref)), rtol=1e-7, atol=1e-9)
    w = np.geomspace(1.0, 30.0, 40)
    for name in ("eta_z_law", "Mx"):
        r = plant.outputs.index(name)
        mine = loop.freqresp("pilot", name, w)
        theirs = np.array([ref(1j * x)[r, 0] for x in w])
        assert np.allclose(mine, theirs, rtol=1e-7, atol=1e-9 * np.abs(theirs).max()), name
