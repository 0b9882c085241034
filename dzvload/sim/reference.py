"""Independent check of the engine: fine-step continuous-time integration of one loop.

The loop's equations (:mod:`dzvload.sim.loop`) are integrated directly from the plant
and controller matrices with :func:`scipy.integrate.solve_ivp` (tight tolerances, small
``max_step``), the actuator equation of :mod:`dzvload.sim.actuator` (clip of the lag
rate, clip of the command) evaluated exactly in the right-hand side. Nothing of the engine's mode logic or
discretisation is used. The integration restarts at every kink of the reference (a sample
where the slope of a sampled reference changes, or a breakpoint of an exactly given one,
e.g. a shaper's output between samples), so the right-hand side is smooth in time inside
each call except at actuator switches, which the error control resolves. A structural
filter ahead of the loop can be integrated alongside (``prefilter``).

For an ideal actuator (``tau = 0``) the reference integrates the lagged actuator with a
tiny ``tau_ideal`` instead (the ``tau -> 0`` limit, stiff, with the implicit Radau
method): in tracking its deflection lags the ideal one by ``tau_ideal * |dc/dt|``
<= ``tau_ideal * rate_limit``, after a switch the difference decays as
``exp(-t / tau_ideal)``. Its ``elevator_rate`` is then the lagged rate, which differs
from the ideal right derivative only within a few ``tau_ideal`` of a switch and at
samples where the reference slope jumps (the ideal rate jumps there too).

This is a slow test oracle (seconds for a few seconds of simulated time), not a solver
for studies.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
from scipy.integrate import solve_ivp

from dzvload.sim.loop import ClosedLoop


def _knots(ref: np.ndarray, dt: float) -> list[int]:
    """Sample indices where the reference's slope changes (plus both ends)."""
    slope = np.diff(ref) / dt
    scale = float(np.max(np.abs(slope))) if slope.size else 0.0
    jumps = np.flatnonzero(np.abs(np.diff(slope)) > 1e-9 * scale) + 1 if scale > 0 else np.zeros(0, dtype=int)
    return [0, *[int(k) for k in jumps], ref.size - 1]


def reference_simulate(
    loop: ClosedLoop,
    t: np.ndarray,
    ref,
    record: Sequence[str] | None = None,
    *,
    prefilter: tuple[Sequence[float], Sequence[float]] | None = None,
    rtol: float = 1e-10,
    atol: float = 1e-12,
    max_step: float = 1e-3,
    tau_ideal: float = 1e-7,
) -> dict[str, np.ndarray]:
    """Integrate one closed loop from trim with ``solve_ivp``.

    Parameters
    ----------
    loop : ClosedLoop
    t : ndarray, shape (N,)
        Increasing sample times [s] (uniform).
    ref : ndarray, shape (N,), or callable with ``breaks``
        Reference [rad or rad/s]: samples, piecewise linear between them, or a signal
        evaluated at any time (a :class:`dzvload.piecewise.PiecewisePolynomial`) whose
        ``breaks`` are its kinks; the integration restarts at every kink.
    record : sequence of str, optional
        Signals to return (plant outputs, ``elevator``, ``elevator_rate``,
        ``elevator_cmd``); default all.
    prefilter : (num, den), optional
        A rational filter (descending powers of s) between ``ref`` and the loop,
        integrated alongside from rest (its state-space form from
        ``scipy.signal.tf2ss``).
    rtol, atol : float
        Tolerances of ``solve_ivp`` (``atol`` in state units).
    max_step : float
        Largest integrator step [s].
    tau_ideal : float
        Lag [s] standing in for ``tau = 0``.

    Returns
    -------
    dict of str to ndarray, shape (N,)
    """
    from scipy.signal import tf2ss

    t = np.asarray(t, dtype=float)
    plant, ctrl, act = loop.plant, loop.controller, loop.actuator
    A = np.asarray(plant.A, float)
    j = list(plant.inputs).index(loop.input)
    b = np.asarray(plant.B, float)[:, j]
    C = np.asarray(plant.C, float)
    d = np.asarray(plant.D, float)[:, j]
    outputs = list(plant.outputs)
    idx = [outputs.index(m) for m in ctrl.measured]
    n, nc = A.shape[0], ctrl.A.shape[0]
    tau = act.tau if act.tau > 0.0 else tau_ideal
    lo, hi, rho = act.pos_min, act.pos_max, act.rate_limit
    if prefilter is not None:
        Af, Bf, Cf, Df = (np.atleast_2d(np.asarray(x, dtype=float)) for x in tf2ss(*prefilter))
    else:
        Af, Bf, Cf, Df = np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.ones((1, 1))
    nf = Af.shape[0]

    if callable(ref):
        signal = ref
        kinks = [float(x) for x in np.asarray(ref.breaks, dtype=float) if t[0] < x < t[-1]]
    else:
        samples = np.asarray(ref, dtype=float)

        def signal(tt):
            return np.interp(tt, t, samples)

        dt_ = (t[-1] - t[0]) / (t.size - 1)
        kinks = [float(t[k]) for k in _knots(samples, dt_)[1:-1]]

    def parts(tt, z):
        x, xc, delta, xf = z[:n], z[n:n + nc], z[n + nc], z[n + nc + 1:]
        r = float(Cf[0] @ xf + Df[0, 0] * float(signal(tt)))
        y = C @ x + d * delta
        u = np.concatenate([[r], y[idx]])
        c = float(ctrl.C[0] @ xc + ctrl.D[0] @ u)
        rate = min(max((min(max(c, lo), hi) - delta) / tau, -rho), rho)
        return x, xc, delta, xf, u, y, c, rate

    def rhs(tt, z):
        x, xc, delta, xf, u, _, _, rate = parts(tt, z)
        return np.concatenate([A @ x + b * delta, ctrl.A @ xc + ctrl.B @ u, [rate],
                               Af @ xf + Bf[:, 0] * float(signal(tt))])

    method = "DOP853" if act.tau > 0.0 else "Radau"
    Z = np.empty((t.size, n + nc + 1 + nf))
    z = np.zeros(n + nc + 1 + nf)
    Z[0] = z
    edges = [float(t[0]), *kinks, float(t[-1])]
    for a, e in zip(edges[:-1], edges[1:]):
        inside = np.flatnonzero((t >= a) & (t < e))
        sol = solve_ivp(rhs, (a, e), z, method=method, t_eval=np.r_[t[inside], e],
                        rtol=rtol, atol=atol, max_step=max_step)
        if not sol.success:  # pragma: no cover - an oracle failure is a test failure
            raise RuntimeError(f"reference integration failed: {sol.message}")
        Z[inside] = sol.y[:, :-1].T
        z = sol.y[:, -1]
    Z[-1] = z

    names = list(record) if record is not None else outputs + ["elevator", "elevator_rate", "elevator_cmd"]
    out = {name: np.empty(t.size) for name in names}
    for k in range(t.size):
        _, _, delta, _, _, y, c, rate = parts(t[k], Z[k])
        for name in names:
            if name == "elevator":
                out[name][k] = delta
            elif name == "elevator_rate":
                out[name][k] = rate
            elif name == "elevator_cmd":
                out[name][k] = c
            else:
                out[name][k] = y[outputs.index(name)]
    return out
