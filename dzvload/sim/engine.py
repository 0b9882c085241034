"""Batched closed-loop simulation with the nonlinear actuator: :func:`simulate` (exact piecewise-affine stepping).

Method
------
In each of the actuator's five modes (linear, saturated high/low, rate-limited up/down)
the loop is linear in its extended state ``w = [x; xc; delta; r; r'; ...; r^(p); 1]``
(plant, controller, actuator, and the reference, a polynomial of degree ``p`` between its
breakpoints): :mod:`dzvload.sim.equations`. One step of any length is the exact matrix
exponential of that mode; mode switches and the reference's breakpoints inside a step are
located there and the step is split (:mod:`dzvload.sim.events`), so the result does not
depend on where the grid falls. Two realisations of the same exact step agree to
rounding: :mod:`dzvload.sim.dense` (numpy, the full-step exponentials) and
:mod:`dzvload.sim.modal` (the unlimited loop's real eigenvector basis, rank-one
corrections, the compiled kernel :mod:`dzvload.sim._kernel`); ``method="auto"`` picks by
the problem's size (:data:`AUTO_MODAL_CASE_STEPS`).

Limits of the method: a guard that leaves and re-enters its region within one step
(an excursion shorter than ``dt``) is not seen; the step check
(``|lambda|max * dt <= DT_BOUND``) keeps ``dt`` well below the fastest dynamics. A switch
that falls within rounding of a sample may be booked on either side of it
(:attr:`SimResult.modes`, and for ``tau = 0`` the ``elevator_rate`` there).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

from dzvload.blas import single_thread
from dzvload.errors import InputError, SimulationError
from dzvload.sim import dense, modal
from dzvload.sim.equations import MODE_NAMES, SAT_HI, SAT_LO, equations, linear_eig
from dzvload.sim.loop import ACTUATOR_SIGNALS, ClosedLoop

__all__ = ["MODE_NAMES", "SimResult", "check_loop", "check_stable", "simulate"]

#: Largest allowed ``|lambda|max * dt`` (fastest eigenvalue over all actuator modes).
#: The stepping itself is exact for any ``dt`` (measured: errors at the oracle's accuracy
#: up to ``|lambda|max * dt`` = 5). The bound guards what the method cannot see: guards
#: are checked at step ends, so an excursion into another mode shorter than a step can
#: pass unnoticed, and a sampled signal must resolve the fastest mode (at 0.5: >= 12.6
#: samples per period, sampled peaks within (0.5)^2/8 = 3 %).
DT_BOUND = 0.5


#: Relative non-uniformity of the time grid that is accepted.
GRID_RTOL = 1e-6


#: Realisations accepted by :func:`simulate` (``method``).
METHODS = ("auto", "modal", "dense")


#: ``method="auto"`` takes the modal realisation from this many case-steps (cases x
#: samples) on. A fresh process pays about 0.6 s to import numba and load the compiled
#: kernel (measured: import 0.19-0.25 s, first call 0.36-0.50 s); from there on the modal
#: kernel takes 0.1-0.3 us per case-step and the dense numpy realisation 2.5-3.5 us (its
#: batched products are small matrix-vector products, one per case), so below this size
#: numpy alone finishes first and above it the kernel does (benchmarks/RESULTS.md).
AUTO_MODAL_CASE_STEPS = 200_000


@dataclass(frozen=True)
class SimResult:
    """Signals of a batch simulation.

    Attributes
    ----------
    time : ndarray, shape (N,)
        Sample times [s] (the ``t`` given).
    signals : dict of str to ndarray, shape (B, N)
        Recorded plant outputs (their units) and the actuator signals ``elevator``
        (delta [rad]), ``elevator_rate`` (d(delta)/dt [rad/s], right derivative at
        each sample; at the last sample the left one) and ``elevator_cmd`` (c [rad]).
    labels : tuple of str
        Name of each loop (``loops[i]`` where a loop has no label).
    modes : ndarray of int8, shape (B, N)
        Actuator mode at each sample, valid from it onwards (codes: :data:`MODE_NAMES`).
    method : str
        Realisation used: ``"modal"``, ``"dense"`` or ``"modal+dense"`` (some loops each).
    """

    time: np.ndarray
    signals: Mapping[str, np.ndarray]
    labels: tuple[str, ...]
    modes: np.ndarray
    method: str = ""


def _fastest(loop: ClosedLoop, exact: bool = True) -> float:
    """``|lambda|max`` [1/s] over the dynamics of every reachable actuator mode (memoised).

    The linear mode: the unlimited loop. The others: the actuator decouples, so their
    spectrum is that of the plant, of the controller and of the actuator row alone
    (``-1/tau`` saturated, 0 on the rate limit). With ``exact=False`` an upper bound
    that needs no further eigen-decomposition may be returned instead
    (:func:`dzvload.sim.modal.rank_one_radius_bound`: each other mode is the linear one
    plus a rank-one feedback term).
    """
    key = "fastest" if exact else "fastest_bound"
    got = loop.memo.get(key)
    if got is None and not exact:
        got = loop.memo.get("fastest")
    if got is None:
        eq = equations(loop)
        lam = linear_eig(loop)[0]
        got = float(np.abs(lam).max()) if lam.size else 0.0
        if eq.reach[1:].any():
            bound = None
            if not exact:
                bound = modal.rank_one_radius_bound(loop)
            if bound is not None:
                got = max(got, bound)
            else:
                P = loop.parts
                with single_thread(P.A.shape[0]):
                    for M in (P.A, P.Ac):
                        if M.size:
                            got = max(got, float(np.abs(np.linalg.eigvals(M)).max()))
            if not eq.ideal and eq.reach[SAT_HI:SAT_LO + 1].any():
                got = max(got, 1.0 / loop.actuator.tau)
        loop.memo[key] = got
    return got


def _check_grid(t) -> tuple[np.ndarray, float]:
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise SimulationError("t", getattr(t, "shape", None), "a 1-D time grid with at least 2 samples")
    if not np.all(np.isfinite(t)):
        raise SimulationError("t", "non-finite values", "finite times")
    dt = (t[-1] - t[0]) / (t.size - 1)
    if not dt > 0.0:
        raise SimulationError("t", float(dt), "an increasing time grid")
    dev = float(np.max(np.abs(t - (t[0] + dt * np.arange(t.size)))))
    if dev > GRID_RTOL * dt:
        raise SimulationError(
            "t", f"max deviation {dev:.3g} s from a uniform grid", f"a uniform grid (within {GRID_RTOL:g} * dt)"
        )
    return t, float(dt)


def _loop_name(loop: ClosedLoop, i: int) -> str:
    return loop.label or f"loops[{i}]"


def check_loop(loop: ClosedLoop, dt: float, name: str) -> None:
    """Check that the unlimited loop is stable and that ``dt`` resolves every mode.

    Parameters
    ----------
    loop : ClosedLoop
    dt : float
        Time step [s].
    name : str
        Name of the loop for ``where``.

    Raises
    ------
    SimulationError
        ``where=name`` with ``value`` = the largest real part [1/s] if the loop with no
        limit active is unstable (eigenvalues with real part up to 1e-9 max(1, |lambda|)
        count as neutral, e.g. a pitch-attitude integrator); ``where="dt"`` if
        ``|lambda|max * dt > DT_BOUND`` for the fastest eigenvalue of any actuator mode.
    """
    with single_thread(loop.n_states):
        check_stable(loop, name)
        _check_dt(loop, dt, name)


def check_stable(loop: ClosedLoop, name: str) -> None:
    """Raise :class:`SimulationError` (``where=name``, value = largest real part [1/s]) if the unlimited loop is unstable."""
    lam = linear_eig(loop)[0]
    if lam.size:
        worst = float(lam.real.max())
        if worst > 1e-9 * max(1.0, float(np.abs(lam).max())):
            raise SimulationError(
                name, worst,
                "a stable closed loop with no actuator limit active (every eigenvalue with negative real part) [1/s]",
            )


def _check_dt(loop: ClosedLoop, dt: float, name: str) -> None:
    if _fastest(loop, exact=False) * dt <= DT_BOUND:
        return
    fast = _fastest(loop)
    if fast * dt > DT_BOUND:
        raise SimulationError(
            "dt", dt,
            f"a time step <= {DT_BOUND / fast:.3g} s for {name}: |lambda|max * dt <= {DT_BOUND} "
            f"with |lambda|max = {fast:.4g} 1/s",
        )


def _numba_available() -> bool:
    try:
        import numba  # noqa: F401
    except ImportError:  # pragma: no cover - numba is a dependency
        return False
    return True


def _choose_modal(method: str, loops: Sequence[ClosedLoop], N: int) -> bool:
    """The realisation by the inputs alone (same input, same output): :data:`AUTO_MODAL_CASE_STEPS`."""
    if method == "dense":
        return False
    if method == "modal":
        if not _numba_available():  # pragma: no cover - numba is a dependency
            raise InputError("method", method, "'dense' or 'auto' (the modal path needs numba)")
        return True
    return len(loops) * N >= AUTO_MODAL_CASE_STEPS and _numba_available()


def simulate(
    loops: Sequence[ClosedLoop],
    t: np.ndarray,
    ref,
    record: Sequence[str] | None = None,
    *,
    method: str = "auto",
) -> SimResult:
    """Simulate a batch of closed loops, each driven by its own reference signal.

    The reference is the output of the feed-forward element, given exactly: either as
    samples on ``t`` (taken as straight lines between samples) or as a
    :class:`dzvload.piecewise.PiecewisePolynomial` whose breakpoints may fall anywhere
    between samples (a shaper's output, :meth:`dzvload.shapers.Shaper.exact`). Every
    loop starts from trim (zero incremental state; the equilibrium when the reference
    starts at 0). Linear parts are discretised exactly, the reference's breakpoints and
    the actuator mode switches are located inside the steps (module docstring), so the
    result does not depend on where the grid falls.

    Parameters
    ----------
    loops : sequence of ClosedLoop, length B
        Loops may differ (mass cases, controllers, actuators); loops with different
        state sizes or reference degrees are simulated in separate groups.
    t : ndarray, shape (N,)
        Uniform time grid [s].
    ref : ndarray, shape (B, N), or sequence of B references
        Reference of each loop: elevator command [rad] for a SAS, pitch-rate command
        [rad/s] for a CAS; each an array of N samples or a ``PiecewisePolynomial`` that
        starts at ``t[0]``.
    record : sequence of str, optional
        Signals to keep: plant outputs and/or ``elevator``, ``elevator_rate``,
        ``elevator_cmd``. Default: every plant output common to all loops (in the first
        loop's order) and the three actuator signals. Memory is ``B x N`` floats per
        recorded signal (plus one byte for the mode). A recorded signal does not depend
        on which other signals are recorded.
    method : {"auto", "modal", "dense"}
        Realisation of the exact step (module docstring; both agree to rounding, far
        inside the accuracy contract). ``"modal"`` falls back to ``"dense"`` for a loop
        whose eigenvector basis is ill-conditioned. ``"auto"``: ``"modal"`` from
        :data:`AUTO_MODAL_CASE_STEPS` cases x samples on, else ``"dense"`` (a choice by
        the inputs alone: same input, same output).

    Returns
    -------
    SimResult

    Raises
    ------
    InputError
        Wrong shapes or non-finite references, unknown ``record`` names or ``method``.
    SimulationError
        Non-uniform grid, an unstable loop, or ``dt`` too coarse (:func:`check_loop`).
    """
    if method not in METHODS:
        raise InputError("method", method, "one of " + ", ".join(METHODS))
    loops = list(loops)
    if not loops or not all(isinstance(lp, ClosedLoop) for lp in loops):
        raise InputError("loops", None, "a non-empty sequence of ClosedLoop")
    t, dt = _check_grid(t)
    B, N = len(loops), t.size
    refs = references(ref, t, B)
    names = [_loop_name(lp, i) for i, lp in enumerate(loops)]
    if record is None:
        common = [o for o in loops[0].outputs if all(o in lp.outputs for lp in loops[1:])]
        record = common + list(ACTUATOR_SIGNALS)
    record = list(dict.fromkeys(str(x) for x in record))
    for name in record:
        if name in ACTUATOR_SIGNALS:
            continue
        for lp, nm in zip(loops, names):
            if name not in lp.outputs:
                have = ", ".join(lp.outputs + ACTUATOR_SIGNALS)
                raise InputError("record", name, f"a signal of every loop ({nm} has {have})")

    degrees = [degree(r) for r in refs]
    use_modal = _choose_modal(method, loops, N)
    modal_of: dict[tuple[int, int], object] = {}
    dense_of: dict[tuple[int, int], dense.DenseModes] = {}
    with single_thread(max(lp.n_states for lp in loops)):
        seen: set[int] = set()
        for i, lp in enumerate(loops):
            if id(lp) not in seen:
                seen.add(id(lp))
                check_stable(lp, names[i])
                _check_dt(lp, dt, names[i])
        if use_modal:
            for lp, p in zip(loops, degrees):
                if (id(lp), p) not in modal_of:
                    modal_of[(id(lp), p)] = modal.realise(lp, dt, p)
        for lp, p in zip(loops, degrees):
            if modal_of.get((id(lp), p)) is None and (id(lp), p) not in dense_of:
                dense_of[(id(lp), p)] = dense.realise(lp, dt, p)

    store = np.empty((len(record), B, N))
    signals = {name: store[j] for j, name in enumerate(record)}
    modes_out = np.empty((B, N), dtype=np.int8)
    groups: dict[tuple[int, int, bool], list[int]] = {}
    for i, (lp, p) in enumerate(zip(loops, degrees)):
        groups.setdefault((lp.n_states, p, modal_of.get((id(lp), p)) is not None), []).append(i)
    used = set()
    for (nz, p, is_modal), idx in groups.items():
        group = [loops[i] for i in idx]
        R, events = reference_table([refs[i] for i in idx], t, dt, p)
        if is_modal:
            modal.simulate_group(group, [modal_of[(id(lp), p)] for lp in group], np.array(idx), dt, R, events,
                                 record, store, modes_out)
            used.add("modal")
        else:
            with single_thread(nz):  # the batched step products and the output products
                dense.simulate_group(group, np.array(idx), [dense_of[(id(lp), p)] for lp in group], dt, R, events,
                                record, signals, modes_out)
            used.add("dense")
    return SimResult(time=t.copy(), signals=signals, labels=tuple(names), modes=modes_out,
                     method="+".join(sorted(used, reverse=True)))


#: A reference breakpoint within this fraction of a step of a sample is taken as at the sample.
BREAK_SNAP = 1e-9


def references(ref, t: np.ndarray, B: int) -> list:
    """The references as a list of B items: (N,) sample arrays or PiecewisePolynomial."""
    from dzvload.piecewise import PiecewisePolynomial

    N = t.size
    if isinstance(ref, (list, tuple)):
        items = list(ref)
        if len(items) != B:
            raise InputError("ref", len(items), f"{B} references (one per loop)")
    else:
        arr = np.asarray(ref, dtype=float)
        if arr.shape != (B, N):
            raise InputError("ref", arr.shape, f"an array of shape ({B}, {N}) (loops x samples)")
        items = list(arr)
    out = []
    for i, r in enumerate(items):
        if isinstance(r, PiecewisePolynomial):
            if r.breaks[0] > t[0] + BREAK_SNAP * (t[1] - t[0]):
                raise InputError(f"ref[{i}]", float(r.breaks[0]), f"a reference that starts at t[0] = {t[0]:g} s")
            out.append(r)
            continue
        a = np.asarray(r, dtype=float)
        if a.shape != (N,):
            raise InputError(f"ref[{i}]", a.shape, f"{N} samples or a PiecewisePolynomial")
        if not np.all(np.isfinite(a)):
            raise InputError("ref", "non-finite values", "finite reference signals")
        out.append(a)
    return out


def degree(r) -> int:
    """Degree of a reference between breakpoints (samples: 1, straight lines)."""
    return 1 if isinstance(r, np.ndarray) else max(1, r.degree)


def reference_table(refs: list, t: np.ndarray, dt: float, p: int):
    """The references of a group on the step grid.

    Returns ``R`` (B, N, p + 1), the reference coordinates ``r .. r^(p)`` at each sample
    (right limits), and the breakpoints strictly inside steps as
    ``events[k] = {b: [(u, derivs), ...]}`` (``u`` the fraction of step ``k``, increasing).
    """
    from dzvload.piecewise import taylor_shift

    B, N = len(refs), t.size
    R = np.zeros((B, N, p + 1))
    events: dict[int, dict[int, list]] = {}
    steps = np.arange(N, dtype=float)
    for b, r in enumerate(refs):
        if isinstance(r, np.ndarray):  # straight lines between samples
            R[b, :, 0] = r
            R[b, :-1, 1] = np.diff(r) / dt
            R[b, -1, 1] = R[b, -2, 1]
            continue
        d = np.zeros((r.breaks.size, p + 1))
        d[:, : r.degree + 1] = r.derivs
        beta = (r.breaks - t[0]) / dt
        near = np.rint(beta)
        on_grid = np.abs(beta - near) <= BREAK_SNAP
        beta_s = np.where(on_grid, near, beta)
        piece = np.clip(np.searchsorted(beta_s, steps, side="right") - 1, 0, None)
        R[b] = taylor_shift(d[piece], (steps - beta_s[piece]) * dt)
        for i in np.flatnonzero(~on_grid & (beta > 0) & (beta < N - 1)):
            k = int(np.floor(beta[i]))
            events.setdefault(k, {}).setdefault(b, []).append((float(beta[i] - k), d[i]))
    return R, events
