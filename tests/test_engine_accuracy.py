"""The engine's accuracy contract: agreement with an independent fine-step integration.

dzvload.sim.reference integrates the same loop equations with solve_ivp (tight
tolerances, the actuator nonlinearity evaluated exactly in the right-hand side). On a
push-pull manoeuvre that drives the actuator into both its rate limit and its position
limit, every recorded signal must agree to 1e-4 of its peak for dt = 1e-3 ... 1e-2 s.
"""

import numpy as np
import pytest
from test_engine_plants import make_plant

from dzvload.sim import MODE_NAMES, Actuator, ClosedLoop, cas, sas, simulate
from dzvload.sim.reference import reference_simulate

RHO = PMAX = np.radians(30.0)
T_END, DT_REF = 4.5, 1e-3
KNOTS_T = [0.0, 0.3, 0.5, 2.0, 2.4, 4.0, 4.2, 100.0]  # all on every grid used below
KNOTS_V = [0.0, 0.0, 1.0, 1.0, -1.0, -1.0, 0.0, 0.0]


def _grid(dt):
    return np.arange(round(T_END / dt) + 1) * dt


def _push_pull(t, amplitude):
    return amplitude * np.interp(t, KNOTS_T, KNOTS_V)


def _loops():
    # statically unstable aircraft (M_alpha > 0) stabilised by alpha feedback, lagged actuator
    sas_loop = ClosedLoop(make_plant(m_alpha=2.0), sas(1.0, 0.3), Actuator.paper_elevator(0.05), label="sas")
    # CAS (controller state) with the ideal actuator (tau = 0)
    cas_loop = ClosedLoop(make_plant(m_alpha=-4.0), cas(-0.5, -1.0, 0.5), Actuator.paper_elevator(0.0), label="cas")
    return {"sas": (sas_loop, 0.6), "cas": (cas_loop, 1.0)}


@pytest.fixture(scope="module", params=["sas", "cas"])
def case(request):
    loop, amplitude = _loops()[request.param]
    t = _grid(DT_REF)
    ref = reference_simulate(loop, t, _push_pull(t, amplitude))
    return loop, amplitude, ref


def test_reference_case_hits_both_limits(case):
    loop, _, ref = case
    assert np.abs(ref["elevator_cmd"]).max() > PMAX * 1.2           # commanded beyond the limit
    limited = np.abs(np.abs(ref["elevator_rate"]) - RHO) < 1e-9
    assert limited.sum() > 500                                       # long rate-limited spans
    saturated = (np.abs(ref["elevator_cmd"]) > PMAX) & ~limited
    assert saturated.sum() > 20                                      # moving to / held at the limit
    assert np.abs(ref["elevator"]).max() > PMAX * (1 - 5e-3)


@pytest.mark.parametrize("dt", [1e-3, 2e-3, 5e-3, 1e-2])
def test_engine_matches_fine_step_reference(case, dt):
    loop, amplitude, ref = case
    t = _grid(dt)
    res = simulate([loop], t, _push_pull(t, amplitude)[None])
    modes = {MODE_NAMES[m] for m in np.unique(res.modes)}
    assert {"rate_up", "rate_down"} <= modes and modes & {"saturated_high", "saturated_low"}
    every = round(dt / DT_REF)
    for name, v in res.signals.items():
        expected = ref[name][::every]
        keep = np.ones(t.size, dtype=bool)
        if name == "elevator_rate" and loop.actuator.ideal:
            # The ideal rate jumps where the reference slope jumps and at mode switches; the
            # lagged oracle smooths the jump over a few tau_ideal. A switch can fall on a
            # sample (here delta reaches the 30 deg limit after exactly 1 s at 30 deg/s),
            # where either side's rate is right: skip knots and samples next to a switch.
            keep[np.isin(np.round(t, 9), KNOTS_T)] = False
            switch = np.flatnonzero(np.diff(res.modes[0]))
            keep[switch] = keep[switch + 1] = False
        err = np.abs(v[0] - expected)[keep].max() / np.abs(expected).max()
        assert err <= 1e-4, (name, err)


# ----------------------------------------------------- exact feed-forward between samples
def _elements():
    from dzvload import filters, shapers

    return {
        "zv": shapers.design("zv", 5.94, 0.1),
        "dzv": shapers.design("dzv", 5.94, 0.1, alpha=0.0),
        "d0.25zv": shapers.design("dzv", 5.94, 0.1, alpha=0.25),
        "dzv*zv": shapers.cascade(shapers.design("dzv", 5.94, 0.1), shapers.design("zv", 12.58, 0.05)),
        "butterworth": filters.design("butterworth", omega=5.94, order=2),
        "notch": filters.design("notch", omega=5.94, q=0.34),
    }


def _engine_case(loop, element, t, u):
    """(loop, reference) as the runner hands them to the engine."""
    from dzvload.run import engine_input

    return engine_input(loop, element, t, u)


def _limited(res) -> set:
    return {MODE_NAMES[m] for m in np.unique(res.modes)}


@pytest.mark.slow(reason="one fine-tolerance solve_ivp reference per feed-forward element (about 15 s each)")
@pytest.mark.parametrize("name", ["zv", "dzv", "d0.25zv", "dzv*zv", "butterworth", "notch"])
def test_exact_feedforward_matches_a_reference_that_restarts_at_its_kinks(name):
    """Shaped signals have corners between samples (a ZV delay of 0.532 s, the ends of a
    distributed-delay window) and filters have dynamics of their own: the engine takes both
    exactly (a shaper's output as a piecewise polynomial with its breakpoints inside the
    steps, a filter ahead of the controller), so on a 1 ms and a 5 ms grid, with the rate
    and the position limit active, every signal agrees with solve_ivp restarted at every
    kink of the shaped signal (or with the filter integrated alongside) to 1e-6 of its
    peak (measured 4e-10 .. 3e-8), on both realisations."""
    loop, _ = _loops()["sas"]
    amplitude = 0.8  # the smoothest element (the cascade) also reaches the position limit
    el = _elements()[name]
    tf = _grid(DT_REF)
    uf = _push_pull(tf, amplitude)
    if hasattr(el, "exact"):
        ref = reference_simulate(loop, tf, el.exact(tf, uf), rtol=1e-11, atol=1e-13)
    else:
        ref = reference_simulate(loop, tf, uf, prefilter=(el.num, el.den), rtol=1e-11, atol=1e-13)
    for dt in (1e-3, 5e-3):
        t = _grid(dt)
        lp, r = _engine_case(loop, el, t, _push_pull(t, amplitude))
        every = round(dt / DT_REF)
        for method in ("dense", "modal"):
            res = simulate([lp], t, [r], method=method)
            assert res.method == method
            assert {"rate_up", "rate_down"} <= _limited(res) and _limited(res) & {"saturated_high", "saturated_low"}
            for sig, v in res.signals.items():
                expected = ref[sig][::every]
                err = np.abs(v[0] - expected).max() / np.abs(expected).max()
                assert err <= 1e-6, (dt, method, sig, err)


@pytest.mark.slow(reason="a stiff Radau reference of the ideal actuator (tau_ideal = 1e-8)")
def test_exact_feedforward_with_the_ideal_actuator():
    """The CAS loop with the ideal actuator (tau = 0) and the DZV shaper on a 5 ms grid: within
    1e-6 of the tau -> 0 reference (measured 2.5e-7, the oracle's tau_ideal = 1e-8 times the
    rate: it falls tenfold with tau_ideal)."""
    loop, amplitude = _loops()["cas"]
    el = _elements()["dzv"]
    tf = _grid(DT_REF)
    ref = reference_simulate(loop, tf, el.exact(tf, _push_pull(tf, amplitude)), rtol=1e-11, atol=1e-13,
                             tau_ideal=1e-8)
    t = _grid(5e-3)
    lp, r = _engine_case(loop, el, t, _push_pull(t, amplitude))
    for method in ("dense", "modal"):
        res = simulate([lp], t, [r], method=method)
        assert {"rate_up", "rate_down"} <= _limited(res)
        for sig, v in res.signals.items():
            if sig == "elevator_rate":  # the ideal rate jumps; the lagged oracle's does not
                continue
            expected = ref[sig][::5]
            assert np.abs(v[0] - expected).max() <= 1e-6 * np.abs(expected).max(), (method, sig)


@pytest.mark.parametrize("name", ["zv", "dzv", "d0.25zv", "dzv*zv", "butterworth", "notch"])
def test_results_do_not_depend_on_the_grid(name):
    """The same case on grids of 1, 2, 5 and 10 ms agrees at the common samples to 1e-8 of
    each peak (sampling the shaped signal as straight lines instead gave 1e-5 .. 1e-3)."""
    loop, amplitude = _loops()["sas"]
    el = _elements()[name]
    runs = {}
    for dt in (1e-3, 2e-3, 5e-3, 1e-2):
        t = _grid(dt)
        lp, r = _engine_case(loop, el, t, _push_pull(t, amplitude))
        runs[dt] = simulate([lp], t, [r], method="modal")
    fine = runs[1e-3]
    for dt, res in runs.items():
        every = round(dt / 1e-3)
        for sig, v in res.signals.items():
            if sig == "elevator_rate":  # a right derivative: it may jump at a sample
                continue
            expected = fine.signals[sig][0, ::every]
            assert np.abs(v[0] - expected).max() <= 1e-8 * np.abs(expected).max(), (dt, sig)
