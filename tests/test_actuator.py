"""dzvload.sim.actuator: parameters and the rate equation."""

import math

import numpy as np
import pytest

from dzvload.errors import InputError
from dzvload.sim import PAPER_ELEVATOR_POSITION_LIMIT, PAPER_ELEVATOR_RATE_LIMIT, Actuator


def test_paper_elevator_is_30_deg_and_30_deg_per_s():
    act = Actuator.paper_elevator(tau=0.05)
    assert PAPER_ELEVATOR_POSITION_LIMIT == pytest.approx(30.0 * math.pi / 180.0, rel=1e-15)
    assert PAPER_ELEVATOR_RATE_LIMIT == pytest.approx(0.5235987755982988, rel=1e-15)
    assert (act.pos_min, act.pos_max, act.rate_limit, act.tau) == (
        -PAPER_ELEVATOR_POSITION_LIMIT, PAPER_ELEVATOR_POSITION_LIMIT, PAPER_ELEVATOR_RATE_LIMIT, 0.05)


def test_rate_is_clipped_lag_towards_the_saturated_command():
    act = Actuator(tau=0.1, rate_limit=0.5, pos_min=-0.3, pos_max=0.4)
    # linear: (0.02 - 0) / 0.1 = 0.2 ; rate-limited: (0.2 - 0)/0.1 = 2 -> 0.5 ;
    # saturated target: clip(1.0) = 0.4, (0.4 - 0.38)/0.1 = 0.2 ; downwards limited
    c = np.array([0.02, 0.2, 1.0, -5.0])
    d = np.array([0.0, 0.0, 0.38, 0.0])
    np.testing.assert_allclose(act.rate(c, d), [0.2, 0.5, 0.2, -0.5], rtol=1e-14)
    assert act.target(-1.0) == -0.3


def test_ideal_actuator_has_no_rate_function():
    act = Actuator(tau=0.0, rate_limit=0.5, pos_min=-0.3, pos_max=0.4)
    assert act.ideal
    with pytest.raises(ValueError):
        act.rate(0.1, 0.0)


def test_infinite_limits_are_allowed():
    act = Actuator(tau=0.05)
    assert act.rate(10.0, 0.0) == pytest.approx(200.0)


@pytest.mark.parametrize(
    "kwargs, where",
    [
        (dict(tau=-0.1), "actuator.tau"),
        (dict(tau=math.nan), "actuator.tau"),
        (dict(tau=math.inf), "actuator.tau"),
        (dict(tau=0.1, rate_limit=0.0), "actuator.rate_limit"),
        (dict(tau=0.1, pos_min=0.1), "actuator.pos_min"),
        (dict(tau=0.1, pos_max=0.0), "actuator.pos_max"),
        (dict(tau="fast"), "actuator.tau"),
    ],
)
def test_bad_parameters_name_the_field(kwargs, where):
    with pytest.raises(InputError) as err:
        Actuator(**kwargs)
    assert err.value.where == where


def test_the_position_limit_acts_on_the_command_not_as_a_stop():
    """With tau > 0 and an asymmetric limit the engine is the command-limiter chain
    ``clip(c) -> 1/tau -> rate limit -> integrator`` (the schema's words): it agrees with a
    solve_ivp integration of that chain, and differs from a servo whose stops catch the
    deflection (an integrator with limited output), which reaches the limit in finite time."""
    from scipy.integrate import solve_ivp
    from test_engine_plants import make_plant

    from dzvload.sim import ClosedLoop, sas, simulate
    from dzvload.sim.reference import reference_simulate

    act = Actuator(tau=0.08, rate_limit=math.radians(60.0), pos_min=math.radians(-12.0), pos_max=math.radians(25.0))
    loop = ClosedLoop(make_plant(m_alpha=2.0), sas(1.0, 0.3), act)
    t = np.arange(3001) * 1e-3
    u = 0.5 * np.interp(t, [0.0, 0.2, 0.4, 1.2, 1.6, 2.4, 2.6, 9.0], [0, 0, 1, 1, -1, -1, 0, 0])
    got = simulate([loop], t, u[None], method="modal").signals
    chain = reference_simulate(loop, t, u)

    P = loop.parts
    n = P.A.shape[0]

    def stops(tt, z):
        x, d = z[:n], z[n]
        c = float(P.kx @ x + P.kdelta * d + P.dcr * np.interp(tt, t, u))
        rate = min(max((c - d) / act.tau, -act.rate_limit), act.rate_limit)
        if (d >= act.pos_max and rate > 0) or (d <= act.pos_min and rate < 0):
            rate = 0.0
        return np.r_[P.A @ x + P.b * d, rate]

    sol = solve_ivp(stops, (0.0, 3.0), np.zeros(n + 1), t_eval=t, max_step=2e-4, rtol=1e-9, atol=1e-12)
    stop_elevator = np.clip(sol.y[n], act.pos_min, act.pos_max)
    peak = np.abs(chain["elevator"]).max()
    assert np.abs(chain["elevator_cmd"]).max() > act.pos_max  # the command passes the limit
    assert np.abs(got["elevator"][0] - chain["elevator"]).max() <= 1e-6 * peak
    assert np.abs(stop_elevator - chain["elevator"]).max() > 0.02 * peak
    # the chain's deflection approaches the upper limit and never passes either limit
    assert got["elevator"].max() <= act.pos_max and got["elevator"].min() >= act.pos_min
