"""Run a sweep: the case matrix in chunks through the batched engine, locally or on Dask.

The case matrix is sweep points x mass cases x controllers. Sweep points are numbered
0..N-1 (:func:`dzvload.sweep.sampling.design`) and cut into

* **blocks** of ``batch_points`` consecutive points: one block is ONE call of the batched
  engine :func:`dzvload.sim.simulate` (all its points x mass cases x controllers), and
* **chunks** of ``chunk_points`` consecutive points (a whole number of blocks): the unit
  of scheduling, storage (one Parquet file) and resume.

Block boundaries are multiples of ``batch_points`` counted from point 0, whatever the chunk
size, so every case is computed by exactly the same engine call whichever executor, number
of workers or chunk size is used: the numbers are equal bit for bit. Every random draw
was fixed by the design before any chunk exists (from the seed and the global index).

Executors (:mod:`dzvload.sweep.executors`; no task queue of our own: the standard library's
and Dask's are used as they are)

* local, ``jobs = 1``: in this process.
* local, ``jobs > 1`` (default: all cores): :class:`concurrent.futures.ProcessPoolExecutor`
  (spawned processes, one BLAS thread each). A worker that dies breaks the pool; the pool
  is then started again and the unfinished chunks resubmitted (up to ``max_restarts``).
* Dask: an existing scheduler (``tcp://HOST:PORT`` or a scheduler file) or a
  :class:`distributed.LocalCluster` of ``workers`` processes with one thread each. A chunk
  lost with its worker is rescheduled by the Dask scheduler on another worker.

The driver writes each chunk as it arrives (:mod:`dzvload.sweep.store`: temporary file, then
:func:`os.replace`), so an interrupted run leaves only complete chunks, and a new run with
the same output directory computes only the missing ones.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping, Optional, Sequence

import numpy as np
import pandas as pd

from dzvload.blas import single_thread
from dzvload.digests import code_digest
from dzvload.errors import DzvloadError, InputError, ModelError, SimulationError
from dzvload.sweep import paths as P
from dzvload.sweep.executors import dask_results, local_results
from dzvload.sweep.sampling import design as make_design
from dzvload.sweep.store import ResultStore, rows_table
from dzvload.sweepspec import SweepSpec

#: Default number of cases per chunk, when the study does not set ``sweep.chunk_points``
#: (see benchmarks/sweep_results.json: large enough that scheduling costs < 2 % of a chunk).
DEFAULT_CHUNK_CASES = 2000
#: Metrics of a run that are not stored per case (they are averages).
_SKIP_MASS_CASES = ("average",)
#: Signals stored by default besides the study's loads and delay signals.
_DEFAULT_EXTRA_SIGNALS = ("eta_z_law",)


# =============================================================================== plan


@dataclass(frozen=True)
class SweepPlan:
    """Everything needed to run (or resume) a sweep; picklable.

    Attributes
    ----------
    study : pydantic.BaseModel
        The validated study, with ``simulation.record`` set to the stored signals.
    base_dir : str
        Directory the study's relative paths refer to.
    spec : SweepSpec
        The sweep section.
    design : pandas.DataFrame
        Design table (index ``point``).
    chunk_points : int
        Sweep points per chunk.
    signals, metrics : tuple of str
        Stored signals and metrics (empty ``metrics``: every metric of a run).
    cases_per_point : int
        Mass cases x controllers.
    n_steps : int
        Time samples per simulation.
    key : str
        SHA-256 identifying the sweep (study, spec, chunking, dzvload version and code).
    study_key : str
        SHA-256 of the study alone (workers cache its resolution under it).
    handling : bool
        Store the handling metrics of q and theta too (:func:`dzvload.handling.compute_extra_metrics`
        without the fatigue rows: pitch-rate peak, rise time and effective delay, attitude dropback).
    nominal : Resolved or None
        The nominal study resolved (:func:`dzvload.run.resolve`), shipped to the workers with the plan
        (about 0.2 MB for the paper study) so that no worker builds the aircraft again.
    """

    study: Any
    base_dir: str
    spec: SweepSpec
    design: pd.DataFrame
    chunk_points: int
    signals: tuple[str, ...]
    metrics: tuple[str, ...]
    cases_per_point: int
    n_steps: int
    key: str
    study_key: str = ""
    handling: bool = False
    nominal: Any = field(default=None, repr=False, compare=False)

    @property
    def n_points(self) -> int:
        """Number of sweep points."""
        return len(self.design)

    @property
    def n_chunks(self) -> int:
        """Number of chunks."""
        return max(1, math.ceil(self.n_points / self.chunk_points))

    @property
    def n_cases(self) -> int:
        """Number of simulated cases (points x mass cases x controllers)."""
        return self.n_points * self.cases_per_point

    @property
    def param_paths(self) -> list[str]:
        """Swept paths in spec order."""
        return [p.path for p in self.spec.parameters]

    def chunk_bounds(self, chunk: int) -> tuple[int, int]:
        """Points ``[start, stop)`` of chunk *chunk*."""
        start = chunk * self.chunk_points
        return start, min(start + self.chunk_points, self.n_points)

    def manifest(self) -> dict:
        """JSON description written to ``sweep.json``."""
        from dzvload import __version__

        return {
            "format": "dzvload-sweep/1",
            "key": self.key,
            "dzvload": __version__,
            "n_points": self.n_points,
            "n_chunks": self.n_chunks,
            "chunk_points": self.chunk_points,
            "batch_points": self.spec.batch_points,
            "cases_per_point": self.cases_per_point,
            "n_cases": self.n_cases,
            "n_steps": self.n_steps,
            "parameters": self.param_paths,
            "signals": list(self.signals),
            "metrics": list(self.metrics),
            "seed": self.spec.seed,
            "method": self.spec.method,
            "reference": self.study.reference_label(),
            "code": code_digest(),
        }


def _canonical(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), default=str)


def default_signals(study: Any) -> tuple[str, ...]:
    """Signals stored by default: the study's loads and eta_z_law."""
    return tuple(dict.fromkeys(list(study.metrics.loads) + list(_DEFAULT_EXTRA_SIGNALS)))


def _with_record(study: Any, signals: Sequence[str]) -> Any:
    """The study recording only *signals*, measuring delays only of stored signals.

    Fewer signals mean less metric work per case; the response delay (a cross-correlation
    and a scalar optimisation per case) is the most expensive metric, so it is computed
    only for the study's delay signals that the sweep stores.
    """
    sim = study.simulation.model_copy(update={"record": list(signals)})
    met = study.metrics.model_copy(update={"delay_signals": [s for s in study.metrics.delay_signals if s in signals]})
    return study.model_copy(update={"simulation": sim, "metrics": met})


def plan(
    study: Any,
    base_dir: str | os.PathLike,
    spec: SweepSpec | None = None,
    chunk_points: int | None = None,
    signals: Sequence[str] | None = None,
    metrics: Sequence[str] | None = None,
    handling: bool = False,
) -> SweepPlan:
    """Validate a sweep against its study and fix its design and chunking.

    The nominal study and sweep point 0 are resolved here, so that a wrong path, a value
    the schema rejects or a mode index the plant lacks is reported before anything runs.

    Parameters
    ----------
    study : Study
        Validated study.
    base_dir : str or path
        Directory of the study file.
    spec : SweepSpec, optional
        Sweep section (default: ``study.sweep``).
    chunk_points : int, optional
        Points per chunk (default: ``spec.chunk_points``, else about
        :data:`DEFAULT_CHUNK_CASES` cases per chunk); rounded up to a multiple of
        ``spec.batch_points``.
    signals, metrics : sequence of str, optional
        What to store (default: :func:`default_signals`; every metric).
    handling : bool
        Store the handling metrics of the stored q and theta too (:attr:`SweepPlan.handling`).

    Returns
    -------
    SweepPlan
    """
    from dzvload import __version__
    from dzvload.run import resolve

    if spec is None:
        spec = getattr(study, "sweep", None)
        if spec is None:
            raise InputError("sweep", None, "a sweep section in the study (README, Sweeps; its fields: dzvload schema)")
    if not isinstance(spec, SweepSpec):
        spec = SweepSpec.model_validate(spec.model_dump() if hasattr(spec, "model_dump") else spec)
    signals = tuple(signals or spec.signals or default_signals(study))
    metrics = tuple(metrics or spec.metrics or ())
    study = _with_record(study, signals)
    with single_thread():
        nominal = resolve(study, Path(base_dir)).flattened()   # over flight points: (mass case, point) pairs
    design = make_design(spec)
    first = {p: float(design[p].iloc[0]) for p in [q.path for q in spec.parameters]}
    for i, prm in enumerate(spec.parameters):
        try:
            if P.is_plant_path(prm.path):
                P.plant_perturbation({prm.path: first[prm.path]})
            else:
                P.set_path(study.model_dump(mode="json"), prm.path, first[prm.path])
        except DzvloadError as exc:
            raise InputError(f"sweep.parameters[{i}].path", prm.path, exc.allowed or str(exc)) from None
    with single_thread():
        resolve_sweep_point(nominal, study, Path(base_dir), first, spec.elastic_states)  # point 0 must resolve
    cases_per_point = len(nominal.mass_cases) * len(nominal.controllers)
    bp = spec.batch_points
    cp = chunk_points or spec.chunk_points
    if cp is None:
        cp = max(1, math.ceil(DEFAULT_CHUNK_CASES / cases_per_point))
    if cp < 1:
        raise InputError("--chunk-points", cp, "a positive number of sweep points")
    cp = bp * math.ceil(cp / bp)
    ident = {
        "dzvload": __version__,
        "code": code_digest(),
        "study": study.model_dump(mode="json"),
        "spec": spec.model_dump(mode="json"),
        "base_dir": str(Path(base_dir).resolve()),
        "chunk_points": cp,
        "signals": list(signals),
        "metrics": list(metrics or ()),
    }
    if handling:
        ident["handling"] = True
    key = hashlib.sha256(_canonical(ident).encode()).hexdigest()
    bare = {k: v for k, v in ident["study"].items() if k != "sweep"}  # the resolution does not depend on the sweep
    study_key = hashlib.sha256(_canonical({"dzvload": __version__, "study": bare, "base_dir": ident["base_dir"]}).encode()).hexdigest()
    _NOMINAL.clear()
    _NOMINAL[study_key] = nominal  # an in-process run does not resolve the study again
    return SweepPlan(
        study=study, base_dir=str(Path(base_dir).resolve()), spec=spec, design=design, chunk_points=cp,
        signals=tuple(signals), metrics=tuple(metrics or ()), cases_per_point=cases_per_point, handling=handling,
        n_steps=int(nominal.time.size), key=key, study_key=study_key, nominal=nominal,
    )


# ============================================================================ one point


#: Elastic states of the built-in surrogate (modal displacements and velocities), used when a
#: plant does not list its elastic states in ``meta["elastic_states"]``.
DEFAULT_ELASTIC_STATES = r"eta\d+(_dot)?"


def elastic_mask(plant: Any, pattern: str | None) -> np.ndarray:
    """Elastic states of a plant, for the modal perturbation of :mod:`dzvload.sweep.paths`.

    Parameters
    ----------
    plant : Plant
        Open-loop plant with named states.
    pattern : str or None
        Regular expression matched (``re.fullmatch``) against the state names
        (``sweep.elastic_states``). None: the names in ``plant.meta["elastic_states"]``
        if the plant gives them, else :data:`DEFAULT_ELASTIC_STATES` (the surrogate's
        ``eta1, eta1_dot, ...``).

    Returns
    -------
    ndarray of bool, shape (n,)

    Raises
    ------
    ModelError
        When no state is elastic.
    """
    import re

    states = [str(s) for s in getattr(plant, "states", ())]
    names = (getattr(plant, "meta", None) or {}).get("elastic_states")
    if pattern is None and names is not None:
        mask = np.array([s in set(map(str, names)) for s in states], dtype=bool)
        where, shown = "plant.meta.elastic_states", names
    else:
        pat = pattern if pattern is not None else DEFAULT_ELASTIC_STATES
        mask = np.array([re.fullmatch(pat, s) is not None for s in states], dtype=bool)
        where, shown = "sweep.elastic_states", pat
    if not mask.any():
        raise ModelError(where, shown, f"a regular expression matching the elastic states among {states[:12]}")
    return mask


def perturb_plant(plant: Any, pert: P.PlantPerturbation, elastic_states: str | None = None) -> Any:
    """The plant with the modal and gain perturbations of one sweep point.

    See :mod:`dzvload.sweep.paths` for the modal transformation.

    Parameters
    ----------
    plant : Plant
        Open-loop plant (``A, B, C, D, inputs, outputs, states``).
    pert : PlantPerturbation
        What to change.
    elastic_states : str or None
        Regex for the elastic states (default: from the plant's metadata).

    Returns
    -------
    Plant
        A new plant of the same type (the same object when nothing changes).
    """
    if pert.is_identity:
        return plant
    A = np.asarray(plant.A, dtype=float)
    if any(v != 1.0 for v in list(pert.omega_scale.values()) + list(pert.zeta_scale.values())):
        A = P.scale_modes(A, elastic_mask(plant, elastic_states), pert.omega_scale, pert.zeta_scale)
    B, C, D = P.apply_gains(plant.B, plant.C, plant.D, plant.inputs, plant.outputs, pert.input_gain, pert.output_gain)
    if dataclasses.is_dataclass(plant):
        return dataclasses.replace(plant, A=A, B=B, C=C, D=D)
    return type(plant)(A=A, B=B, C=C, D=D, inputs=plant.inputs, outputs=plant.outputs)  # pragma: no cover


@dataclass
class _Point:
    """One sweep point resolved: a :class:`dzvload.run.Resolved` and the rows of unstable cases."""

    res: Any
    unstable: list[dict[str, Any]] = field(default_factory=list)


def resolve_study_point(nominal: Any, study: Any, base_dir: Path, study_vals: Mapping[str, float]) -> Any:
    """The resolved study of a point that sets study fields (:func:`dzvload.run.resolve_point`:
    a point that changes only controllers, the manoeuvre, the actuator or the time grid
    reuses the nominal plants)."""
    from dzvload.run import resolve_point

    new = P.apply_study_values(study, study_vals)
    return resolve_point(nominal, new, base_dir, {P.parse_path(p)[0] for p in study_vals})


def _stability(loop: Any, name: str) -> float | None:
    """Largest real part [1/s] of an unstable loop (actuator unlimited), None when stable."""
    from dzvload.sim import check_stable

    try:
        check_stable(loop, name)
    except SimulationError as exc:
        return float(exc.value)
    return None


def resolve_sweep_point(nominal: Any, study: Any, base_dir: Path, values: Mapping[str, float], elastic_states: str | None) -> _Point:
    """Resolve one sweep point: study fields set and re-resolved, then the plants perturbed.

    A mass case whose perturbed closed loop is unstable is not simulated: it gets a row
    ``signal = loop, metric = unstable, value = largest real part [1/s]`` per controller.
    """
    from dzvload.sim import ClosedLoop

    study_vals = {p: v for p, v in values.items() if not P.is_plant_path(p)}
    res = resolve_study_point(nominal, study, base_dir, study_vals) if study_vals else nominal
    pert = P.plant_perturbation(values)
    if pert.is_identity:
        return _Point(res)
    mcs, unstable = [], []
    for mc in res.mass_cases:
        plant = perturb_plant(mc.plant, pert, elastic_states)
        loop = ClosedLoop(plant, mc.loop.controller, mc.loop.actuator, input=mc.loop.input, label=mc.loop.label)
        worst = _stability(loop, mc.where)
        if worst is not None:
            for c in res.controllers:
                unstable.append({"mass_case": mc.id, "controller": c.label, "signal": "loop", "metric": "unstable", "value": worst, "unit": "1/s"})
            continue
        mcs.append(dataclasses.replace(mc, plant=plant, loop=loop))
    return _Point(dataclasses.replace(res, mass_cases=mcs), unstable)


# ============================================================================== chunks

_NOMINAL: dict[str, Any] = {}
#: Feed-forward outputs of unchanged elements, per process and sweep (see :func:`_feedforward`).
_FF_CACHE: dict[str, dict] = {}
_FF_CACHE_SIZE = 256


def _nominal(key: str, study: Any, base_dir: str, shipped: Any = None) -> Any:
    """The nominal resolved study: shipped with the plan, else resolved once per process."""
    from dzvload.run import resolve

    if shipped is not None:
        return shipped
    if key not in _NOMINAL:
        _NOMINAL.clear()
        _FF_CACHE.clear()
        _NOMINAL[key] = resolve(study, Path(base_dir)).flattened()
    return _NOMINAL[key]


def _feedforward(res: Any, cache: dict) -> dict[str, np.ndarray]:
    """Each controller's output for the pilot signal, reusing the outputs of unchanged elements.

    The cache key is the controller's spec, the time grid and the pilot signal (by content);
    a new element is applied by :func:`dzvload.run.feedforward_outputs`.
    """
    from dzvload.run import feedforward_outputs

    out: dict[str, np.ndarray] = {}
    missing = []
    sig = hashlib.sha256(np.ascontiguousarray(res.pilot).tobytes() + np.ascontiguousarray(res.time).tobytes()).hexdigest()
    for c in res.controllers:
        key = (c.label, _canonical(c.spec.model_dump(mode="json")), sig)
        if key in cache:
            out[c.label] = cache[key][0]
        else:
            missing.append((c, key))
    if missing:
        sub = dataclasses.replace(res, controllers=[c for c, _ in missing])
        ff = feedforward_outputs(sub)
        for c, key in missing:
            cache[key] = (ff[c.label],)
            out[c.label] = ff[c.label]
    return out


def _simulate_block(points: list[_Point], ff_cache: dict) -> list[Any]:
    """One batched engine call for the stable cases of a block; a RunOutput per point."""
    from dzvload.run import RunOutput, engine_input
    from dzvload.sim import simulate

    groups: dict[tuple, list[int]] = {}
    for i, pt in enumerate(points):
        r = pt.res
        if r.mass_cases:
            sig = (r.time.size, float(r.time[-1]), tuple(r.simulated))
            groups.setdefault(sig, []).append(i)
    outs: list[Any] = [None] * len(points)
    for idx in groups.values():
        keys, loops, refs, recorded = [], [], [], []
        for i in idx:
            r = points[i].res
            ff = _feedforward(r, ff_cache)
            shaped: dict = {}
            for mc in r.mass_cases:
                for c in r.controllers:
                    keys.append((i, mc.id, c.label))
                    loop, ref = engine_input(mc.loop, c.element, r.time, r.pilot, shaped)
                    loops.append(loop)
                    refs.append(ref)
                    recorded.append(ff[c.label])
        r0 = points[idx[0]].res
        try:
            sim = simulate(loops, r0.time, refs, record=r0.simulated, method=r0.study.simulation.engine)
        except SimulationError as exc:
            pts = sorted({k[0] for k in keys})
            raise SimulationError(exc.where, exc.value, f"{exc.allowed} (in a block of sweep points {pts[0]}..{pts[-1]})") from None
        for b, (i, mcid, label) in enumerate(keys):
            r = points[i].res
            if outs[i] is None:
                outs[i] = RunOutput(time=np.asarray(sim.time, dtype=float), signals={})
            sig = {name: np.asarray(sim.signals[name][b], dtype=float) for name in r.simulated}
            sig["pilot"] = r.pilot
            sig["feedforward"] = recorded[b]
            outs[i].signals[(mcid, label)] = sig
    return outs


def run_chunk(plan: SweepPlan, chunk: int) -> Any:
    """Compute one chunk: its blocks through the engine, then the metric rows.

    Parameters
    ----------
    plan : SweepPlan
        The sweep.
    chunk : int
        Chunk index.

    Returns
    -------
    pyarrow.Table
        The chunk's rows (see :mod:`dzvload.sweep.store`).
    """
    from dzvload.run import compute_metrics

    base = Path(plan.base_dir)
    nominal = _nominal(plan.study_key, plan.study, plan.base_dir, plan.nominal)
    start, stop = plan.chunk_bounds(chunk)
    bp = plan.spec.batch_points
    paths = plan.param_paths
    signals = set(plan.signals)
    metrics = set(plan.metrics)
    cols: dict[str, list] = {k: [] for k in ("point", "mass_case", "controller", "signal", "metric", "value", "unit")}
    for p in paths:
        cols[p] = []
    ff_cache = _FF_CACHE.setdefault(plan.study_key, {})
    if len(ff_cache) > _FF_CACHE_SIZE:
        ff_cache.clear()
    for b0 in range(start, stop, bp):
        pts = list(range(b0, min(b0 + bp, stop)))
        rows_of = {}
        resolved = []
        for pt in pts:
            values = {p: float(plan.design[p].iat[pt]) for p in paths}
            resolved.append(resolve_sweep_point(nominal, plan.study, base, values, plan.spec.elastic_states))
        outs = _simulate_block(resolved, ff_cache)
        for pt, rp, out in zip(pts, resolved, outs):
            rows = compute_metrics(rp.res, out) if out is not None else []
            if plan.handling and out is not None:
                from dzvload.handling import compute_extra_metrics

                rows += compute_extra_metrics(out.time, out.signals, reference=rp.res.reference, pilot=rp.res.pilot,
                                              loads=())
            rows_of[pt] = rows + rp.unstable
        for pt in pts:
            vals = [float(plan.design[p].iat[pt]) for p in paths]
            for row in rows_of[pt]:
                if row["mass_case"] in _SKIP_MASS_CASES:
                    continue
                if row["signal"] != "loop" and (row["signal"] not in signals or (metrics and row["metric"] not in metrics)):
                    continue
                cols["point"].append(pt)
                for k in ("mass_case", "controller", "signal", "metric", "value", "unit"):
                    cols[k].append(row[k])
                for p, v in zip(paths, vals):
                    cols[p].append(v)
    return rows_table(cols, paths)


def _run_chunk_task(plan: SweepPlan, chunk: int, tag: Any = None) -> tuple[Any, int, Any, float]:
    """Task body for the executors: (tag, chunk, table, compute seconds)."""
    t0 = time.perf_counter()
    with single_thread():
        table = run_chunk(plan, chunk)
    return tag, chunk, table, time.perf_counter() - t0


# ============================================================================== driver


@dataclass
class SweepSummary:
    """What a run did.

    Attributes
    ----------
    out_dir : Path
        Output directory.
    n_points, n_chunks, n_cases : int
        Size of the sweep.
    computed : list of int
        Chunks computed by this run (in completion order).
    skipped : list of int
        Chunks already complete (not recomputed).
    elapsed : float
        Wall time of the run [s].
    compute : float
        Sum of the chunks' compute times [s].
    n_steps : int
        Time samples per case.
    computed_cases : int
        Cases simulated by this run.
    """

    out_dir: Path
    n_points: int
    n_chunks: int
    n_cases: int
    computed: list[int]
    skipped: list[int]
    elapsed: float
    compute: float
    n_steps: int
    computed_cases: int

    @property
    def case_steps_per_s(self) -> float:
        """Case-steps simulated per wall-clock second by this run (NaN when nothing ran)."""
        if not self.computed_cases or self.elapsed <= 0:
            return float("nan")
        return self.computed_cases * self.n_steps / self.elapsed


def run_sweep(
    plan: SweepPlan,
    out_dir: str | os.PathLike,
    *,
    jobs: int | None = None,
    client: Any = None,
    overwrite: bool = False,
    max_restarts: int = 3,
    on_chunk: Optional[Callable[[int, int, int], None]] = None,
) -> SweepSummary:
    """Run (or resume) a sweep into *out_dir*.

    Parameters
    ----------
    plan : SweepPlan
        From :func:`plan`.
    out_dir : str or path
        Output directory (see :mod:`dzvload.sweep.store`).
    jobs : int, optional
        Local worker processes (default: all cores); 1 runs in this process. Ignored with
        *client*.
    client : distributed.Client, optional
        Run on this Dask cluster instead (:func:`dzvload.sweep.executors.dask_client`).
    overwrite : bool
        Replace results of a different sweep in *out_dir*.
    max_restarts : int
        Local pool restarts after a worker died.
    on_chunk : callable, optional
        Called as ``on_chunk(chunk, n_done, n_chunks)`` after each chunk is written.

    Returns
    -------
    SweepSummary
    """
    hook = None if on_chunk is None else (lambda i, chunk, done, total: on_chunk(chunk, done, total))
    return run_sweeps([(plan, out_dir)], jobs=jobs, client=client, overwrite=overwrite, max_restarts=max_restarts,
                      on_chunk=hook)[0]


def run_sweeps(
    sweeps: Sequence[tuple[SweepPlan, str | os.PathLike]],
    *,
    jobs: int | None = None,
    client: Any = None,
    overwrite: bool = False,
    max_restarts: int = 3,
    on_chunk: Optional[Callable[[int, int, int, int], None]] = None,
) -> list[SweepSummary]:
    """Run (or resume) several sweeps, each into its own directory, on one executor.

    The chunks of every sweep share the local pool (or the Dask cluster), so a set of
    small sweeps (a trade-off's families) starts its workers once. Each directory is a
    sweep of its own: resumed, refused or replaced as :func:`run_sweep` does.

    Parameters
    ----------
    sweeps : sequence of (SweepPlan, path)
        The plans and their output directories.
    jobs, client, overwrite, max_restarts
        As :func:`run_sweep`.
    on_chunk : callable, optional
        ``on_chunk(sweep index, chunk, n_done, n_chunks)`` after each chunk is written.

    Returns
    -------
    list of SweepSummary
        In the order of *sweeps*.
    """
    t0 = time.perf_counter()
    stores, done, tasks = [], [], []
    for i, (plan, out_dir) in enumerate(sweeps):
        store = ResultStore(out_dir)
        manifest = store.open(plan.manifest(), plan.design, overwrite=overwrite)
        if manifest["key"] != plan.key:  # pragma: no cover - open() refuses this
            raise InputError("--output", str(out_dir), "the same sweep")
        stores.append(store)
        done.append(store.completed(plan.n_chunks))
        tasks.extend((plan, c, i) for c in range(plan.n_chunks) if c not in done[i])
    computed: list[list[int]] = [[] for _ in sweeps]
    compute = [0.0 for _ in sweeps]
    if tasks:
        if client is not None:
            it = dask_results(_run_chunk_task, tasks, client)
        else:
            it = local_results(_run_chunk_task, tasks, jobs or os.cpu_count() or 1, max_restarts)
        with contextlib.closing(it):  # an interrupt here stops the workers (the iterator's cleanup)
            for i, chunk, table, secs in it:
                stores[i].write_chunk(chunk, table)
                computed[i].append(chunk)
                compute[i] += secs
                if on_chunk is not None:
                    on_chunk(i, chunk, len(done[i]) + len(computed[i]), sweeps[i][0].n_chunks)
    elapsed = time.perf_counter() - t0
    out = []
    for i, (plan, out_dir) in enumerate(sweeps):
        out.append(SweepSummary(
            out_dir=Path(out_dir), n_points=plan.n_points, n_chunks=plan.n_chunks, n_cases=plan.n_cases,
            computed=computed[i], skipped=sorted(done[i]), elapsed=elapsed, compute=compute[i], n_steps=plan.n_steps,
            computed_cases=sum(plan.chunk_bounds(c)[1] - plan.chunk_bounds(c)[0] for c in computed[i]) * plan.cases_per_point,
        ))
    return out
