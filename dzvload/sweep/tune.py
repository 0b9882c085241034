"""``dzvload tune``: shaper parameters that minimise a load objective over every case.

Problem
-------
The design variables are numeric fields of one controller of the study, named by path
(``controllers[DZV].omega`` [rad/s], ``controllers[DZV].zeta``, ``controllers[DZV].params.alpha``,
``controllers[DZV2].stages[1].omega`` for a cascade...), each within ``[low, high]``. For a
candidate ``x`` the objective is a statistic (max, mean or a quantile) over every mass case
and every sweep point of one metric of one output (e.g. the peak of Mx), optionally divided
by the same case's value without feed-forward::

    J(x) = stat_{points p, mass cases m}  metric(y_pm(x)) / metric(y_pm(none))

subject to the responsiveness bound ``tau(x) <= max_delay``, where ``tau`` is the added
equivalent time delay of the element: its DC group delay ``-d arg S(j w) / d w`` at
``w -> 0`` (the centroid of its impulse response; for the D^alpha ZV shaper
``(1 - A)(1 + alpha) T / 2``, for the ZV shaper ``(1 - A) T``, for the second-order
Butterworth filter of Eq. 19 ``sqrt(2) / w_p``).

Method
------
:func:`scipy.optimize.differential_evolution` (global, derivative-free: the worst case is
not smooth in ``x``), vectorised so that a whole generation is ONE batched engine call,
with the delay bound as a :class:`scipy.optimize.NonlinearConstraint` (Lampinen's
feasibility rules: infeasible candidates are never simulated) and seeded, so the result is
reproducible. The study's own design is placed in the initial population (``x0``) when it
lies within the bounds. Optionally a bounded Nelder-Mead run from the best member polishes
the result (the bound enforced by a penalty). The SAS-only responses are simulated once.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Optional, Sequence

import numpy as np

from dzvload.errors import DzvloadError, InputError, SimulationError
from dzvload.sweep import paths as P
from dzvload.sweep.sampling import design as make_design
from dzvload.sweepspec import SweepSpec, TuneSpec


def _metric_fn(name: str) -> Callable[[np.ndarray, float], np.ndarray]:
    """The objective metric: metric name (as in metrics.csv) -> function of (response, static load)."""
    from dzvload import metrics as M

    table = {
        "peak": lambda y, s: M.peak(y),
        "peak_total": lambda y, s: M.peak(y, s),
        "total_absorbed": lambda y, s: M.total_absorbed(y),
    }
    if name not in table:
        raise InputError("sweep.tune.objective.metric", name, f"one of {', '.join(table)}")
    return table[name]


def equivalent_delay(element: Any, omega_ref: float = 1.0) -> float:
    """Added equivalent time delay of a feed-forward element [s]: its DC group delay.

    ``tau = -d arg S(j w) / d w`` at ``w = 0``, from the exact frequency response at two
    small frequencies combined by Richardson extrapolation (error ``O(eps^4)``). For an
    element with unit DC gain and a non-negative impulse response it is the centroid of
    the impulse response.

    Parameters
    ----------
    element : object with ``freqresp(w)``
        Shaper or filter.
    omega_ref : float
        Frequency scale of the element [rad/s] (e.g. its design frequency); the probe
        frequencies are ``1e-3 * omega_ref`` and half of it.

    Returns
    -------
    float
        The delay [s].
    """
    eps = 1e-3 * float(omega_ref)
    w = np.array([eps, eps / 2.0])
    ph = np.angle(np.asarray(element.freqresp(w), dtype=complex) / complex(element.freqresp(np.array([0.0]))[0]))
    tau1, tau2 = -ph[0] / w[0], -ph[1] / w[1]
    return float((4.0 * tau2 - tau1) / 3.0)


# ============================================================================ set-up


def _label_paths(study: Any, path: str) -> str:
    """``controllers[3].x`` -> ``controllers[LABEL].x`` (indices change when controllers are dropped)."""
    toks = P.parse_path(path)
    if len(toks) >= 2 and toks[0] == "controllers" and isinstance(toks[1], int):
        if not 0 <= toks[1] < len(study.controllers):
            raise InputError(path, toks[1], f"an index from 0 to {len(study.controllers) - 1}")
        rest = path[path.index("]") + 1 :]
        return f"controllers[{study.controllers[toks[1]].label}]{rest}"
    return path


def _controller_label(path: str) -> str | None:
    toks = P.parse_path(path)
    if len(toks) >= 2 and toks[0] == "controllers" and isinstance(toks[1], str) and toks[1].startswith("["):
        return toks[1][1:-1]
    return None


@dataclass
class TuneProblem:
    """A resolved tuning problem (see the module docstring).

    Attributes
    ----------
    study : Study
        The study reduced to the reference and the tuned controller.
    base_dir : Path
    tune : TuneSpec
    paths : list of str
        Design-variable paths (controllers named by label).
    bounds : list of (float, float)
    x_study : ndarray
        The study's own values of the design variables.
    points : list
        Per sweep point: the resolved study (reference + tuned controller).
    values : list of dict
        Per sweep point: swept path -> value.
    baseline : ndarray, shape (n_points, n_mass)
        Objective metric of the SAS-only aircraft.
    """

    study: Any
    base_dir: Path
    tune: TuneSpec
    paths: list[str]
    bounds: list[tuple[float, float]]
    x_study: np.ndarray
    points: list[Any]
    values: list[dict[str, float]]
    baseline: np.ndarray
    n_sims: int = 0

    @property
    def label(self) -> str:
        """Label of the tuned controller."""
        return self.tune.controller

    @property
    def n_cases(self) -> int:
        """Cases per objective evaluation (points x mass cases)."""
        return int(self.baseline.size)


def _get_path(data: Any, path: str) -> Any:
    node = data
    for tok in P.parse_path(path):
        if isinstance(node, list):
            node = node[P.select(node, tok, path)]
        else:
            if tok not in node:
                raise InputError(path, None, "a field of the study")
            node = node[tok]
    return node


def setup(study: Any, base_dir: str | Path, spec: SweepSpec | None = None, tune: TuneSpec | None = None) -> TuneProblem:
    """Resolve a tuning problem: reduce the study, resolve every sweep point, simulate the baseline.

    Parameters
    ----------
    study : Study
        Validated study.
    base_dir : str or Path
        Directory of the study file.
    spec : SweepSpec, optional
        Sweep section (default ``study.sweep``; without one, the nominal study only).
    tune : TuneSpec, optional
        Tuning section (default ``spec.tune``).

    Returns
    -------
    TuneProblem
    """
    from dzvload.blas import single_thread
    from dzvload.run import resolve
    from dzvload.sweep.execute import resolve_sweep_point

    base_dir = Path(base_dir)
    spec = spec if spec is not None else getattr(study, "sweep", None)
    if spec is None:
        spec = SweepSpec()
    tune = tune if tune is not None else spec.tune
    if tune is None:
        raise InputError("sweep.tune", None, "a tune section (controller, variables, objective, max_delay)")
    labels = [c.label for c in study.controllers]
    if tune.controller not in labels:
        raise InputError("sweep.tune.controller", tune.controller, f"one of the controller labels {labels}")
    ctrl = next(c for c in study.controllers if c.label == tune.controller)
    if ctrl.type == "none":
        raise InputError("sweep.tune.controller", tune.controller, "a feed-forward controller (not the reference)")
    paths = [_label_paths(study, v.path) for v in tune.variables]
    for i, p in enumerate(paths):
        if _controller_label(p) != tune.controller:
            raise InputError(f"sweep.tune.variables[{i}].path", tune.variables[i].path, f"a field of the tuned controller controllers[{tune.controller}]")
    ref = study.reference_label()
    # only the reference and the tuned controller are simulated; report roles that name the
    # dropped controllers do not apply to the reduced study
    report = study.report.model_copy(update={"roles": type(study.report.roles)()})
    reduced = study.model_copy(update={"controllers": [c for c in study.controllers if c.label in (ref, tune.controller)], "report": report})
    obj = tune.objective
    data = reduced.model_dump(mode="json")
    x_study = np.array([float(_get_path(data, p)) if _get_path(data, p) is not None else np.nan for p in paths])
    sweep_paths = []
    for i, prm in enumerate(spec.parameters):
        p = prm.path if P.is_plant_path(prm.path) else _label_paths(study, prm.path)
        lab = _controller_label(p) if not P.is_plant_path(p) else None
        if p in paths:
            raise InputError(f"sweep.parameters[{i}].path", prm.path, "a path that is not also a tuned variable")
        if lab is not None and lab != tune.controller and lab in labels:
            continue  # a swept field of a controller that is not tuned does not affect J
        sweep_paths.append((prm.path, p))
    with single_thread():
        nominal = resolve(reduced, base_dir).flattened()   # over flight points: tuned for the worst of the envelope
    if obj.signal not in [str(o) for o in nominal.mass_cases[0].plant.outputs]:
        raise InputError("sweep.tune.objective.signal", obj.signal, f"a plant output: {', '.join(map(str, nominal.mass_cases[0].plant.outputs))}")
    _metric_fn(obj.metric)
    des = make_design(spec)
    points, values = [], []
    for k in range(len(des)):
        vals = {p: float(des[orig].iat[k]) for orig, p in sweep_paths}
        pt = resolve_sweep_point(nominal, reduced, base_dir, vals, spec.elastic_states)
        if pt.unstable:
            raise SimulationError("sweep.parameters", vals, "perturbations that keep every closed loop stable (tuning needs every case)")
        points.append(pt.res)
        values.append(vals)
    prob = TuneProblem(
        study=reduced, base_dir=base_dir, tune=tune, paths=paths, bounds=[(v.low, v.high) for v in tune.variables],
        x_study=x_study, points=points, values=values, baseline=np.zeros((len(points), len(nominal.mass_cases))),
    )
    with single_thread():
        prob.baseline = _simulate_metric(prob, [None])[0]
    return prob


# ============================================================================ evaluation


def _element(prob: TuneProblem, x: Sequence[float]) -> Any:
    """The tuned controller's feed-forward element for design vector *x*."""
    from dzvload.run import checked_element

    data = prob.study.model_dump(mode="json")
    for p, v in zip(prob.paths, x):
        data = P.set_path(data, p, float(v))
    from pydantic import ValidationError

    try:
        st = type(prob.study).model_validate(data)
    except ValidationError as exc:
        from dzvload.validation import error_from_validation

        raise error_from_validation(exc, data, type(prob.study)) from None
    i = [c.label for c in st.controllers].index(prob.label)
    return checked_element(st.controllers[i], f"controllers[{i}]")


def _simulate_metric(prob: TuneProblem, elements: Sequence[Any]) -> np.ndarray:
    """Objective metric per (candidate, point, mass case); ``None`` is the reference.

    One batched engine call for all candidates, points and mass cases.
    """
    from dzvload.run import engine_input
    from dzvload.sim import simulate

    obj = prob.tune.objective
    fn = _metric_fn(obj.metric)
    loops, refs, statics = [], [], []
    for el in elements:
        for r in prob.points:
            shaped: dict = {}
            for mc in r.mass_cases:
                loop, ref = engine_input(mc.loop, el, r.time, r.pilot, shaped)
                loops.append(loop)
                refs.append(ref)
                statics.append(mc.static_loads.get(obj.signal, 0.0))
    r0 = prob.points[0]
    sim = simulate(loops, r0.time, refs, record=[obj.signal], method=r0.study.simulation.engine)
    prob.n_sims += len(loops)
    y = sim.signals[obj.signal]
    vals = np.array([float(fn(y[b], statics[b])) for b in range(len(loops))])
    return vals.reshape(len(elements), len(prob.points), len(r0.mass_cases))


def _statistic(v: np.ndarray, tune: TuneSpec) -> float:
    flat = v.reshape(-1)
    if tune.objective.statistic == "max":
        return float(flat.max())
    if tune.objective.statistic == "mean":
        return float(flat.mean())
    return float(np.quantile(flat, tune.objective.q))


def case_values(prob: TuneProblem, x: Sequence[float]) -> np.ndarray:
    """Per (point, mass case) objective values of design *x* (relative if asked)."""
    v = _simulate_metric(prob, [_element(prob, x)])[0]
    return v / prob.baseline if prob.tune.objective.relative else v


def objective(prob: TuneProblem, X: np.ndarray) -> np.ndarray:
    """Objective of each candidate (columns of ``X``, shape (n_vars, S)); inf when invalid."""
    X = np.atleast_2d(np.asarray(X, dtype=float))
    if X.shape[0] != len(prob.paths):
        X = X.T
    els, ok = [], []
    for s in range(X.shape[1]):
        try:
            els.append(_element(prob, X[:, s]))
            ok.append(s)
        except DzvloadError:
            continue
    out = np.full(X.shape[1], np.inf)
    if els:
        v = _simulate_metric(prob, els)
        if prob.tune.objective.relative:
            v = v / prob.baseline[None]
        for k, s in enumerate(ok):
            out[s] = _statistic(v[k], prob.tune)
    return out


def delays(prob: TuneProblem, X: np.ndarray) -> np.ndarray:
    """Equivalent delay [s] of each candidate (columns of ``X``); inf when it cannot be built."""
    X = np.atleast_2d(np.asarray(X, dtype=float))
    if X.shape[0] != len(prob.paths):
        X = X.T
    out = np.full(X.shape[1], np.inf)
    for s in range(X.shape[1]):
        try:
            el = _element(prob, X[:, s])
        except DzvloadError:
            continue
        out[s] = equivalent_delay(el, float(getattr(el, "omega", None) or 1.0))
    return out


# ============================================================================ optimise


@dataclass
class TuneResult:
    """Result of :func:`tune`.

    Attributes
    ----------
    paths : list of str
        Design variables.
    x : ndarray
        Tuned values.
    objective, delay : float
        ``J`` and the equivalent delay [s] of the tuned element.
    x_study : ndarray
        The study's own design.
    objective_study, delay_study : float
        ``J`` and delay of the study's design.
    cases_tuned, cases_study : ndarray, shape (n_points, n_mass)
        Per-case values (relative when the objective is relative).
    nit, nfev : int
        Generations and candidates evaluated.
    n_sims : int
        Closed-loop simulations run.
    success : bool
    message : str
    seed : int
    """

    paths: list[str]
    x: np.ndarray
    objective: float
    delay: float
    x_study: np.ndarray
    objective_study: float
    delay_study: float
    cases_tuned: np.ndarray
    cases_study: np.ndarray
    nit: int
    nfev: int
    n_sims: int
    success: bool
    message: str
    seed: int
    mass_cases: list[str] = field(default_factory=list)
    spec: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        """JSON-able summary."""
        def f(v: Any) -> Any:
            return None if v is None or (isinstance(v, float) and not math.isfinite(v)) else v

        return {
            "variables": {p: float(v) for p, v in zip(self.paths, self.x)},
            "objective": f(self.objective),
            "delay_s": f(self.delay),
            "study_design": {p: f(float(v)) for p, v in zip(self.paths, self.x_study)},
            "objective_study": f(self.objective_study),
            "delay_study_s": f(self.delay_study),
            "mass_cases": self.mass_cases,
            "cases_tuned": self.cases_tuned.tolist(),
            "cases_study": self.cases_study.tolist(),
            "nit": self.nit,
            "nfev": self.nfev,
            "n_sims": self.n_sims,
            "success": self.success,
            "message": self.message,
            "seed": self.seed,
            "tune": self.spec,
        }


def tune(prob: TuneProblem, seed: int | None = None, progress: Optional[Callable[[int, float], None]] = None) -> TuneResult:
    """Minimise the objective of *prob* under its delay bound (module docstring).

    Parameters
    ----------
    prob : TuneProblem
        From :func:`setup`.
    seed : int, optional
        Optimiser seed (default: ``tune.seed``, else 0).
    progress : callable, optional
        ``progress(generation, best J)`` after each generation.

    Returns
    -------
    TuneResult
    """
    from dzvload.blas import single_thread

    with single_thread():
        return _tune(prob, seed, progress)


def _tune(prob: TuneProblem, seed: int | None, progress: Optional[Callable[[int, float], None]]) -> TuneResult:
    from scipy.optimize import NonlinearConstraint, differential_evolution, minimize

    t = prob.tune
    seed = int(seed if seed is not None else (t.seed if t.seed is not None else 0))
    bounds = prob.bounds
    lo = np.array([b[0] for b in bounds])
    hi = np.array([b[1] for b in bounds])
    integrality = np.array([v.integer for v in t.variables])
    cons = ()
    if t.max_delay is not None:
        cons = (NonlinearConstraint(lambda X: np.atleast_2d(delays(prob, X)), -np.inf, t.max_delay),)
    x0 = prob.x_study if np.all(np.isfinite(prob.x_study)) and np.all((prob.x_study >= lo) & (prob.x_study <= hi)) else None
    gen = [0]

    def cb(intermediate_result) -> None:
        gen[0] += 1
        if progress is not None:
            progress(gen[0], float(intermediate_result.fun))

    kw: dict[str, Any] = dict(
        bounds=bounds, maxiter=t.maxiter, popsize=t.popsize, tol=t.tol, polish=False, init="latinhypercube",
        vectorized=True, updating="deferred", constraints=cons, x0=x0, callback=cb,
        integrality=integrality if integrality.any() else None,
    )
    try:
        res = differential_evolution(lambda X: objective(prob, X), rng=seed, **kw)
    except TypeError:  # scipy < 1.15 names it seed
        res = differential_evolution(lambda X: objective(prob, X), seed=seed, **kw)
    x_best, f_best = np.asarray(res.x, dtype=float), float(res.fun)
    nfev, message, success = int(res.nfev), str(res.message), bool(res.success)
    if t.polish and not integrality.any():
        def penalised(x: np.ndarray) -> float:
            x = np.clip(x, lo, hi)
            if t.max_delay is not None:
                d = float(delays(prob, x[:, None])[0])
                if not d <= t.max_delay:
                    return float("inf")
            return float(objective(prob, x[:, None])[0])

        loc = minimize(penalised, x_best, method="Nelder-Mead", bounds=bounds,
                       options={"xatol": 1e-4 * float(np.max(hi - lo)), "fatol": t.tol * max(abs(f_best), 1e-12), "maxfev": 20 * len(bounds) + 20})
        nfev += int(loc.nfev)
        if np.isfinite(loc.fun) and loc.fun < f_best:
            x_best, f_best = np.clip(np.asarray(loc.x, dtype=float), lo, hi), float(loc.fun)
    d_best = float(delays(prob, x_best[:, None])[0])
    cases_tuned = case_values(prob, x_best)
    xs = prob.x_study
    if np.all(np.isfinite(xs)):
        cases_study = case_values(prob, xs)
        j_study = _statistic(cases_study, t)
        d_study = float(delays(prob, xs[:, None])[0])
    else:  # pragma: no cover - a variable the study leaves at its default
        cases_study = np.full_like(cases_tuned, np.nan)
        j_study, d_study = float("nan"), float("nan")
    return TuneResult(
        paths=list(prob.paths), x=x_best, objective=f_best, delay=d_best, x_study=xs, objective_study=j_study, delay_study=d_study,
        cases_tuned=cases_tuned, cases_study=cases_study, nit=int(res.nit), nfev=nfev, n_sims=prob.n_sims,
        success=success, message=message, seed=seed, mass_cases=[mc.id for mc in prob.points[0].mass_cases],
        spec=t.model_dump(mode="json"),
    )


def report_markdown(res: TuneResult) -> str:
    """A Markdown report: tuned design against the study's (paper's) design."""
    t = res.spec
    obj = t["objective"]
    stat = obj["statistic"] + (f" q={obj['q']}" if obj.get("q") is not None else "")
    rel = " / SAS-only" if obj["relative"] else ""
    lines = [
        f"# Tuned controller `{t['controller']}`",
        "",
        f"Objective: {stat} over {res.cases_tuned.size} cases (sweep points x mass cases) of "
        f"`{obj['metric']}({obj['signal']}){rel}`; delay bound: "
        + (f"{t['max_delay']:.4g} s" if t.get("max_delay") is not None else "none")
        + f". Differential evolution, seed {res.seed}, {res.nit} generations, {res.nfev} candidates, {res.n_sims} simulations.",
        "",
        "| | " + " | ".join(f"`{p}`" for p in res.paths) + " | J | equivalent delay [s] |",
        "|---|" + "---|" * (len(res.paths) + 2),
        "| study (paper) design | " + " | ".join(f"{v:.5g}" for v in res.x_study) + f" | {res.objective_study:.5g} | {res.delay_study:.4g} |",
        "| tuned | " + " | ".join(f"{v:.5g}" for v in res.x) + f" | {res.objective:.5g} | {res.delay:.4g} |",
        "",
    ]
    if obj["relative"]:
        lines += ["Reduction of the objective metric (Eq. 26, 100 (1 - value/SAS-only)) [%], per mass case (worst over sweep points):", ""]
        lines.append("| design | " + " | ".join(str(m) for m in res.mass_cases) + " |")
        lines.append("|---|" + "---|" * len(res.mass_cases))
        for name, c in (("study", res.cases_study), ("tuned", res.cases_tuned)):
            red = 100.0 * (1.0 - np.max(c, axis=0))
            lines.append(f"| {name} | " + " | ".join(f"{v:.2f}" for v in red) + " |")
        lines.append("")
    return "\n".join(lines)


def write_result(res: TuneResult, out_dir: str | Path) -> dict[str, Path]:
    """Write ``tune.json`` and ``tune.md`` into *out_dir* (atomic writes)."""
    from dzvload.sweep.store import atomic_write_bytes

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    pj, pm = out / "tune.json", out / "tune.md"
    atomic_write_bytes(pj, (json.dumps(res.to_dict(), indent=2, sort_keys=True) + "\n").encode())
    atomic_write_bytes(pm, (report_markdown(res) + "\n").encode())
    return {"json": pj, "markdown": pm}
