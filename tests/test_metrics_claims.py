"""report.md verdicts on the paper's claims, on hand-made metrics with known answers."""

from __future__ import annotations

import pytest

from dzvload.report.tables import metrics_frame
from dzvload.report.words import ReportContext, build_report

MCS = ["1", "2"]
CTRLS = ["none", "DZV", "BW", "BES", "NOTCH"]
LOADS = ["Fx", "Mx"]


def _rows(peak_red, abs_red, delay=None, osc=None, peak=None):
    """peak_red/abs_red: {(ctrl, load): (mc1, mc2)} reductions [%]; averages are the means."""
    rows = []

    def add(mc, c, s, m, v, u="%"):
        rows.append({"mass_case": mc, "controller": c, "signal": s, "metric": m, "value": v, "unit": u})

    for load in LOADS:
        for _i, mc in enumerate(MCS):
            add(mc, "none", load, "oscillation_index", (osc or {}).get(load, 0.5), "-")
    for (c, load), vals in peak_red.items():
        for mc, v in zip(MCS, vals):
            add(mc, c, load, "peak_reduction", v)
        add("average", c, load, "peak_reduction", sum(vals) / len(vals))
    for (c, load), vals in abs_red.items():
        for mc, v in zip(MCS, vals):
            add(mc, c, load, "absorbed_reduction", v)
        add("average", c, load, "absorbed_reduction", sum(vals) / len(vals))
    for (c, sig), (d, p) in (delay or {}).items():
        for mc in MCS:
            add(mc, c, sig, "delay", d, "s")
            add(mc, c, sig, "peak", p, "rad/s")
    return rows


def _ctx(**kw):
    base = dict(title="t", summary=[], mass_cases=MCS, controllers=CTRLS, reference="none", loads=LOADS,
                roles={"shaper": ["DZV"], "butterworth": ["BW"], "bessel": ["BES"], "notch": ["NOTCH"]},
                delay_signals=["q"])
    base.update(kw)
    return ReportContext(**base)


def _line(text, claim, who=None):
    hits = [ln for ln in text.splitlines() if ln.startswith(f"- **{claim}**") and (who is None or f"({who}" in ln)]
    assert len(hits) == 1, (claim, hits)
    return hits[0]


PEAK = {
    ("DZV", "Fx"): (10, 12), ("BW", "Fx"): (4, 5), ("BES", "Fx"): (6, 7), ("NOTCH", "Fx"): (8, 2),
    ("DZV", "Mx"): (3, 3), ("BW", "Mx"): (1, 2), ("BES", "Mx"): (2, 2), ("NOTCH", "Mx"): (2, 1),
}
ABS = {
    ("DZV", "Fx"): (20, 20), ("BW", "Fx"): (10, 10), ("BES", "Fx"): (12, 12), ("NOTCH", "Fx"): (25, 25),
    ("DZV", "Mx"): (5, 5), ("BW", "Mx"): (1, 1), ("BES", "Mx"): (2, 2), ("NOTCH", "Mx"): (3, 3),
}


def test_verdicts_follow_the_rules():
    delay = {("DZV", "q"): (0.30, 1.0), ("BW", "q"): (0.24, 1.1), ("BES", "q"): (0.29, 1.05)}
    text = build_report(metrics_frame(_rows(PEAK, ABS, delay, osc={"Fx": 1.0, "Mx": 0.1})), _ctx(), "", "")
    assert "Mode-driven loads: Fx (" in text  # half of the loads, the most oscillatory
    assert "**holds** - 16 of 16" in _line(text, "C1")
    assert "**holds** - 1 of 1 loads" in _line(text, "C2")  # Fx: 11 > max(4.5, 6.5)
    assert "**holds** - 2 of 2 loads" in _line(text, "C3")  # Fx 6.5 > 4.5, Mx 2 > 1.5
    # C5: Fx 20 < notch 25, Mx 5 > 3: 1 of 2 is not "most"
    assert "**does not hold** - 1 of 2 loads" in _line(text, "C5")
    # C6: 0.30 s > 0.24 and 0.29 (slower), <= 3 x 0.29 (same order), peak 1.0 vs 1.075 (within 20 %)
    assert "**holds** - slower: yes, same order (<= 3x): yes, peaks within 20 %: yes" in _line(text, "C6")
    assert "- Fx: **DZV** 11.00; next BES 6.50" in text


def test_c1_partly_and_c6_not_slower():
    peak = dict(PEAK)
    peak[("BW", "Mx")] = (-0.5, 2)
    delay = {("DZV", "q"): (0.20, 1.0), ("BW", "q"): (0.24, 1.1), ("BES", "q"): (0.29, 1.05)}
    text = build_report(metrics_frame(_rows(peak, ABS, delay)), _ctx(), "", "")
    line = _line(text, "C1")
    assert "**partly holds** - 15 of 16" in line and "Mx/BW/MC 1 (-0.50)" in line
    assert "slower: no" in _line(text, "C6") and "**partly holds**" in _line(text, "C6")


def test_c4_near_far_split():
    # notch tuned at 6 rad/s; mass case 1's mode at 6.1 (near), 2's at 7.0 (far)
    modes = {"1": [(0.04, 0.03), (6.1, 0.1)], "2": [(0.04, 0.03), (7.0, 0.1)]}
    text = build_report(metrics_frame(_rows(PEAK, ABS, osc={"Fx": 1.0, "Mx": 0.1})),
                        _ctx(notch_omega={"NOTCH": 6.0}, modes=modes), "", "")
    line = _line(text, "C4")
    # mode-driven load Fx: notch 8 -> 2 (loses 75 %), DZV 10 -> 12 (loses -20 %): holds; the
    # phugoid (0.04 rad/s) is not taken as the structural mode
    assert "**holds**" in line and "NOTCH 8.00 -> 2.00 % (loses 75 % of its benefit)" in line
    assert "MC 1 6.1 rad/s (1.7 %)" in line and "MC 2 7 rad/s (16.7 %)" in line
    assert "caveat" not in line  # BW 4 -> 5, BES 6 -> 7: the untuned filters do not lose


def test_claims_not_evaluated_without_roles():
    text = build_report(metrics_frame(_rows(PEAK, ABS)), _ctx(roles={"shaper": ["DZV"]}), "", "")
    for claim in ("C2", "C3", "C4", "C6"):
        assert "not evaluated" in _line(text, claim)


@pytest.mark.parametrize("claims", [False])
def test_claims_can_be_switched_off(claims):
    text = build_report(metrics_frame(_rows(PEAK, ABS)), _ctx(claims=claims), "", "")
    assert "**C1**" not in text and "## Who wins where" in text
