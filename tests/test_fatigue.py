"""Rainflow counting and damage-equivalent loads against published numbers and closed forms."""

from __future__ import annotations

import numpy as np
import pytest

from dzvload.errors import InputError
from dzvload.fatigue import (
    damage_equivalent_load,
    miner_sum,
    rainflow_cycles,
)

# ASTM E1049-85 (2011), Fig. 6: the worked rainflow example. Load history A..I and the
# cycle table the standard prints (range in load units: cycles counted).
ASTM_HISTORY = [-2.0, 1.0, -3.0, 5.0, -1.0, 3.0, -4.0, 4.0, -2.0]
ASTM_TABLE = {10: 0.0, 9: 0.5, 8: 1.0, 7: 0.0, 6: 0.5, 5: 0.0, 4: 1.5, 3: 0.5, 2: 0.0, 1: 0.0}


def _table(cycles):
    out = {r: 0.0 for r in ASTM_TABLE}
    for rng, _mean, count in cycles:
        out[int(round(rng))] += count
    return out


def test_astm_e1049_example_cycle_table():
    assert _table(rainflow_cycles(ASTM_HISTORY)) == ASTM_TABLE


def test_astm_example_full_cycle_e_f():
    # The one full cycle of the example is E-F: from -1 to 3, range 4, mean 1.
    cyc = rainflow_cycles(ASTM_HISTORY)
    full = cyc[cyc[:, 2] == 1.0]
    assert full.tolist() == [[4.0, 1.0, 1.0]]


def test_astm_example_densely_sampled_gives_the_same_table():
    # Linear interpolation between the reversals adds no reversal: same count.
    t = np.arange(len(ASTM_HISTORY))
    tt = np.linspace(0, t[-1], 801)
    assert _table(rainflow_cycles(np.interp(tt, t, ASTM_HISTORY))) == ASTM_TABLE


def test_del_of_constant_amplitude_history_is_its_range():
    # k cycles between -a and a: k full cycles of range 2a, so DEL(N_eq=k) = 2a for any m.
    a, k = 3.5, 7
    x = np.tile([-a, a], k).tolist() + [-a]
    for m in (1.0, 3.0, 4.0, 10.0):
        assert damage_equivalent_load(x, m=m, n_eq=k) == pytest.approx(2 * a, rel=1e-12)


def test_del_of_sine_scales_with_n_eq_closed_form():
    # A sampled sine of amplitude a over 5 periods: 5 cycles of range 2a
    # -> DEL(N_eq=1) = 2a * 5**(1/m).
    t = np.linspace(0.0, 5.0, 5001)
    a, m = 2.0, 4.0
    x = a * np.sin(2 * np.pi * t - np.pi / 2)
    assert damage_equivalent_load(x, m=m) == pytest.approx(2 * a * 5 ** (1 / m), rel=1e-6)


def test_del_two_block_miner_closed_form():
    # Three cycles between -1 and 1, then two between -5 and 5. Worked by hand with the
    # ASTM three-point rule: ranges 2 -> 2.5 cycles, the transition 1 -> -5 (range 6) ->
    # 0.5 cycle, ranges 10 -> 2 cycles. Miner: 2.5*2^m + 0.5*6^m + 2*10^m.
    x = [-1.0, 1.0] * 3 + [-5.0, 5.0] * 2 + [-5.0]
    cyc = rainflow_cycles(x)
    table = {}
    for s, _mean, n in cyc:
        table[round(s, 9)] = table.get(round(s, 9), 0.0) + n
    assert table == {2.0: 2.5, 6.0: 0.5, 10.0: 2.0}
    m = 4.0
    expected = 2.5 * 2**m + 0.5 * 6**m + 2 * 10**m
    assert miner_sum(cyc, m) == pytest.approx(expected)
    assert damage_equivalent_load(x, m=m) == pytest.approx(expected ** (1 / m))
    assert damage_equivalent_load(x, m=m, n_eq=5.0) == pytest.approx((expected / 5) ** (1 / m))


def test_constant_history_has_zero_del():
    assert damage_equivalent_load(np.full(50, 3.0)) == 0.0
    assert rainflow_cycles([1.0]).shape == (0, 3)


@pytest.mark.parametrize("m,n_eq", [(0.0, 1.0), (-1.0, 1.0), (4.0, 0.0), (float("nan"), 1.0)])
def test_bad_parameters_are_input_errors(m, n_eq):
    with pytest.raises(InputError):
        damage_equivalent_load([0.0, 1.0, 0.0], m=m, n_eq=n_eq)


def test_non_finite_history_is_an_input_error():
    with pytest.raises(InputError):
        rainflow_cycles([0.0, np.nan, 1.0])


def _astm_count(points):
    """ASTM E1049-85 5.4.4 steps 1-6 written out on a sequence of peaks and valleys (test oracle)."""
    out, stack = [], []
    for p in points:
        stack.append(p)
        while len(stack) >= 3:
            X, Y = abs(stack[-1] - stack[-2]), abs(stack[-2] - stack[-3])
            if X < Y:
                break
            if len(stack) == 3:  # Y holds the starting point: half cycle, drop the first point
                out.append((Y, 0.5 * (stack[0] + stack[1]), 0.5))
                stack.pop(0)
            else:  # a full cycle: drop the peak and the valley of Y
                out.append((Y, 0.5 * (stack[-2] + stack[-3]), 1.0))
                del stack[-3:-1]
    out += [(abs(b - a), 0.5 * (a + b), 0.5) for a, b in zip(stack, stack[1:])]
    return out


def test_turning_points_are_the_histories_end_points_and_slope_reversals():
    from dzvload.fatigue import turning_points

    # the standard's example is its own sequence of peaks and valleys, end points included
    assert turning_points(ASTM_HISTORY).tolist() == ASTM_HISTORY
    cases = {
        (): [], (3.0,): [3.0], (3.0, 3.0, 3.0): [3.0],                 # no range at all
        (-42.0, 16.0): [-42.0, 16.0],                                  # two points, one range
        (0.0, 1.0, 2.0, 5.0): [0.0, 5.0],                              # a ramp: its ends only
        (0.0, 1.0, 1.0, 0.0): [0.0, 1.0, 0.0],                         # a plateau reversal counts once
        (0.0, 0.0, 1.0, 1.0): [0.0, 1.0],                              # plateaus at both ends
        (1.0, 2.0, 2.0, 3.0, 0.0): [1.0, 3.0, 0.0],                    # a plateau inside a rise is no reversal
    }
    for hist, want in cases.items():
        assert turning_points(np.array(hist)).tolist() == want, hist


def test_end_ranges_are_half_cycles_by_step_6():
    # two points: one range, one half cycle (step 6)
    assert rainflow_cycles([-42.0, 16.0]).tolist() == [[58.0, -13.0, 0.5]]
    # a monotone ramp sampled densely: one half cycle of its whole rise
    assert rainflow_cycles(np.linspace(-1.0, 4.0, 101)).tolist() == [[5.0, 1.5, 0.5]]
    # a trailing plateau adds nothing
    assert rainflow_cycles([0.0, 2.0, 2.0, 2.0]).tolist() == [[2.0, 1.0, 0.5]]


def test_counts_follow_the_standard_rules_on_random_histories():
    """The count equals steps 1-6 of 5.4.4 applied to the peak-valley sequence, on any history."""
    from dzvload.fatigue import turning_points

    rng = np.random.default_rng(11)
    for _ in range(400):
        n = int(rng.integers(0, 60))
        x = np.round(rng.normal(size=n) * rng.choice([0.5, 3.0, 50.0]))  # rounding makes plateaus
        pts = turning_points(x)
        # peaks and valleys alternate: every interior point is a strict extremum of its neighbours
        if pts.size >= 3:
            d = np.diff(pts)
            assert np.all(d[:-1] * d[1:] < 0)
        got = [tuple(r) for r in rainflow_cycles(x)] if n else []
        assert got == _astm_count(pts.tolist())
