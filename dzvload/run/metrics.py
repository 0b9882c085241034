"""Stage 6 of a run: the tidy metrics rows of every case (``metrics.csv``).

Per case and signal the peaks, the total absorbed load (Eq. 27), the oscillation index and,
against the reference case, the reductions (Eq. 26), the response delays and the actuator
metrics; then the fatigue and handling rows (:mod:`dzvload.fatigue`,
:mod:`dzvload.handling`) and the averages over the mass cases. Pure functions of the
resolved study and the time histories (:mod:`dzvload.metrics` holds the formulas).
"""

from __future__ import annotations

import math
from typing import Any

from dzvload.run.resolve import Resolved
from dzvload.run.simulate import RunOutput

#: Units of the standard signals [SI].
UNITS = {
    "alpha": "rad", "q": "rad/s", "theta": "rad",
    "nz_cg": "m/s^2", "nz_tip_left": "m/s^2", "nz_tip_right": "m/s^2", "eta_z_law": "m/s^2",
    "Fx": "N", "Fy": "N", "Fz": "N", "Mx": "N*m", "My": "N*m", "Mz": "N*m",
    "elevator": "rad", "elevator_rate": "rad/s", "elevator_cmd": "rad",
    # further outputs of the built-in surrogate
    "u": "m/s", "tip_deflection": "m",
}


#: Order of the metrics of one (case, signal) in metrics.csv.
METRIC_ORDER = (
    "peak", "peak_total", "total_absorbed", "oscillation_index",
    "peak_reduction", "peak_total_reduction", "absorbed_reduction", "delay",
    "peak_rate", "time_rate_limited", "time_saturated",
)


#: Metrics averaged over the mass cases (rows with mass_case = "average").
AVERAGED = ("peak_reduction", "peak_total_reduction", "absorbed_reduction", "delay")


#: Extra (fatigue, handling) reductions averaged over the mass cases too.
EXTRA_AVERAGED = ("del_reduction",)


def units(res: Resolved) -> dict[str, str]:
    u = dict(UNITS)
    u["pilot"] = u["feedforward"] = "rad/s" if res.study.loop.type == "cas" else "rad"
    return u


def compute_metrics(res: Resolved, out: RunOutput) -> list[dict[str, Any]]:
    """Tidy metrics rows (mass_case, controller, signal, metric, value, unit) in a stable order.

    Per case and signal: ``peak``, ``total_absorbed`` (Eq. 27); for plant outputs the
    ``oscillation_index`` and, against the reference, ``peak_reduction`` and
    ``absorbed_reduction`` (Eq. 26); for the loads ``peak_total`` (static 1 g load added)
    and ``peak_total_reduction``; for the delay signals ``delay``; for the actuator
    ``peak_rate`` (elevator_rate), ``time_rate_limited`` and ``time_saturated``. Then the
    averages over mass cases (mass_case ``average``) of the reductions and delays.
    """
    from dzvload import metrics as M

    st = res.study
    t = out.time
    ref = res.reference
    unit_of = units(res)
    outputs = set(str(o) for o in res.mass_cases[0].plant.outputs)
    loads = set(st.metrics.loads)
    delays = set(st.metrics.delay_signals)
    sigs = list(dict.fromkeys(res.record + [s for s in res.simulated if s not in res.record]))
    act = st.actuator.elevator
    rate_lim = math.radians(act.rate_limit_deg_s)
    pmin, pmax = math.radians(act.min_deg), math.radians(act.max_deg)
    rows: list[dict[str, Any]] = []
    per: dict[tuple[str, str, str, str], float] = {}

    def add(mc, ctrl, sig, metric, value, unit):
        rows.append({"mass_case": mc, "controller": ctrl, "signal": sig, "metric": metric, "value": float(value), "unit": unit})
        per[(mc, ctrl, sig, metric)] = float(value)

    base: dict[tuple[str, str], dict[str, float]] = {}
    for mc in res.mass_cases:
        for c in res.controllers:
            sig = out.signals[(mc.id, c.label)]
            vals: dict[str, float] = {}
            for name in sigs:
                y = sig[name]
                vals[f"{name}:peak"] = float(M.peak(y))
                vals[f"{name}:total_absorbed"] = float(M.total_absorbed(y))
                if name in loads:
                    vals[f"{name}:peak_total"] = float(M.peak(y, mc.static_loads.get(name, 0.0)))
            base[(mc.id, c.label)] = vals

    for mc in res.mass_cases:
        rsig = out.signals[(mc.id, ref)]
        rvals = base[(mc.id, ref)]
        for c in res.controllers:
            sig = out.signals[(mc.id, c.label)]
            vals = base[(mc.id, c.label)]
            for name in sigs:
                unit = unit_of.get(name, "")
                metrics_here: dict[str, tuple[float, str]] = {}
                metrics_here["peak"] = (vals[f"{name}:peak"], unit)
                if name in loads:
                    metrics_here["peak_total"] = (vals[f"{name}:peak_total"], unit)
                metrics_here["total_absorbed"] = (vals[f"{name}:total_absorbed"], unit)
                if name in outputs:
                    metrics_here["oscillation_index"] = (float(M.oscillation_index(sig[name])), "-")
                    if c.label != ref:
                        metrics_here["peak_reduction"] = (float(M.reduction(rvals[f"{name}:peak"], vals[f"{name}:peak"])), "%")
                        if name in loads:
                            metrics_here["peak_total_reduction"] = (
                                float(M.reduction(rvals[f"{name}:peak_total"], vals[f"{name}:peak_total"])), "%")
                        metrics_here["absorbed_reduction"] = (
                            float(M.reduction(rvals[f"{name}:total_absorbed"], vals[f"{name}:total_absorbed"])), "%")
                    if c.label != ref and name in delays:
                        metrics_here["delay"] = (M.response_delay(t, rsig[name], sig[name], st.metrics.max_lag_s), "s")
                if name == "elevator_rate":
                    metrics_here["peak_rate"] = (float(M.peak_abs(sig[name])), unit)
                    metrics_here["time_rate_limited"] = (float(M.time_at_limit(t, sig[name], -rate_lim, rate_lim)), "s")
                if name == "elevator":
                    metrics_here["time_saturated"] = (float(M.time_at_limit(t, sig[name], pmin, pmax)), "s")
                for metric in METRIC_ORDER:
                    if metric in metrics_here:
                        v, u = metrics_here[metric]
                        add(mc.id, c.label, name, metric, v, u)

    for c in res.controllers:
        if c.label == ref:
            continue
        for name in sigs:
            for metric in METRIC_ORDER:
                if metric not in AVERAGED:
                    continue
                vals = [per.get((mc.id, c.label, name, metric)) for mc in res.mass_cases]
                if any(v is None for v in vals):
                    continue
                unit = "s" if metric == "delay" else "%"
                add("average", c.label, name, metric, float(M.average(vals)), unit)
    return rows


def extra_metrics(res: Resolved, out: RunOutput) -> list[dict[str, Any]]:
    """Fatigue and handling rows (:func:`dzvload.handling.compute_extra_metrics`).

    Damage-equivalent loads by rainflow counting (Wöhler exponent and cycle count from
    ``metrics``), pitch-rate handling metrics and the feed-forward phase delay, then the
    average over mass cases of the DEL reductions.
    """
    from dzvload import metrics as M
    from dzvload.handling import compute_extra_metrics

    st = res.study
    rows = compute_extra_metrics(
        out.time, out.signals, reference=res.reference, pilot=res.pilot,
        elements={c.label: c.element for c in res.controllers},
        loads=st.metrics.loads, wohler_m=st.metrics.wohler_exponent, n_eq=st.metrics.del_cycles,
    )
    mc_ids = [mc.id for mc in res.mass_cases]
    per = {(r["mass_case"], r["controller"], r["signal"], r["metric"]): r["value"] for r in rows}
    keys = dict.fromkeys((r["controller"], r["signal"], r["metric"]) for r in rows if r["metric"] in EXTRA_AVERAGED)
    for ctrl, sig, metric in keys:
        vals = [per.get((mc, ctrl, sig, metric)) for mc in mc_ids]
        if all(v is not None for v in vals):
            rows.append({"mass_case": "average", "controller": ctrl, "signal": sig, "metric": metric,
                         "value": float(M.average(vals)), "unit": "%"})
    return rows
