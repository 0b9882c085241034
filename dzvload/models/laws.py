"""Default SAS/CAS loop gains and their linear closed loops (for design checks).

Laws (elevator positive trailing edge down, i.e. nose down; for a conventional aircraft,
whose elevator moment derivative M_delta is negative in this convention, the stabilising SAS
gains are positive and the CAS gains that track a nose-up command are negative):

* SAS (Section 3, Fig. 3b: alpha feedback, plus pitch-rate damping)::

      elevator_cmd = pilot + k_alpha * alpha + k_q * q

* CAS (pitch-rate command: PI on the pitch-rate error, plus the alpha feedback), in the
  convention of :func:`dzvload.sim.cas`::

      elevator_cmd = kp * (q_cmd - q) + ki * integral(q_cmd - q) dt + k_alpha * alpha

The actuator is a first-order servo ``d(elevator)/dt = (elevator_cmd - elevator) / tau``
(the nonlinear rate and position limits belong to :mod:`dzvload.sim`; the linear loops
here serve gain design and stability checks).

Gains are designed by exact pole placement (Ackermann, :func:`acker`) on the
short-period approximation of the plant: the elastic and aerodynamic-lag states are
residualised (static elastic correction, the "singular perturbation" reduction also
used in the paper's model reduction, Section 3.4), then u and theta are dropped.
The full-order loop with the actuator is then checked by its eigenvalues.

The aeroelastic chain's plants (``dzvload.aero``, the built-in ``bwb_fem``) need more: their
first wing mode and slowest aerodynamic lag sit in the short-period band, so their gains
come from :func:`design_sas_gains_full`, a requirement on the full-order loop (stability
with 6 dB gain margins each way, a minimum decay rate of the flight band including the
first wing mode, the smallest gains that meet it); :func:`sas_gain_margins` measures the
margins and :func:`sas_closed_loop` is the loop with the ideal actuator.
"""

from __future__ import annotations

import numpy as np

from dzvload.errors import ModelError
from dzvload.models.statespace import Plant

RIGID_STATES = ("u", "w", "q", "theta")


def residualise(plant: Plant, keep: tuple[str, ...] = RIGID_STATES) -> Plant:
    """Static (singular-perturbation) residualisation: states not in *keep* set to quasi-steady.

    With x = [x_s; x_f] and dx_f/dt = 0:
    ``A_r = A_ss - A_sf A_ff^-1 A_fs``, ``B_r = B_s - A_sf A_ff^-1 B_f``,
    ``C_r = C_s - C_f A_ff^-1 A_fs``, ``D_r = D - C_f A_ff^-1 B_f``.

    Parameters
    ----------
    plant : Plant
    keep : tuple of str
        State names kept (dynamic).
    """
    ks = [plant.index(n, "state") for n in keep]
    fs = [i for i in range(plant.n_states) if i not in ks]
    A, B, C, D = plant.A, plant.B, plant.C, plant.D
    if not fs:
        return plant
    Aff = A[np.ix_(fs, fs)]
    try:
        X = np.linalg.solve(Aff, np.hstack([A[np.ix_(fs, ks)], B[fs, :]]))
    except np.linalg.LinAlgError:
        raise ModelError(plant.name, "singular fast subsystem", "invertible elastic/lag dynamics") from None
    Xa, Xb = X[:, : len(ks)], X[:, len(ks):]
    return Plant(
        A=A[np.ix_(ks, ks)] - A[np.ix_(ks, fs)] @ Xa, B=B[ks, :] - A[np.ix_(ks, fs)] @ Xb,
        C=C[:, ks] - C[:, fs] @ Xa, D=D - C[:, fs] @ Xb,
        inputs=plant.inputs, outputs=plant.outputs, states=tuple(keep), name=plant.name + ":residualised",
        meta=dict(plant.meta),
    )


def short_period(plant: Plant) -> tuple[np.ndarray, np.ndarray, float]:
    """Short-period approximation in (w, q) of the residualised plant.

    Returns
    -------
    A2 : ndarray (2, 2), B2 : ndarray (2, 1)
        For states (w [m/s], q [rad/s]) and input elevator [rad].
    alpha_per_w : float
        d alpha / d w [s/m] (= cos(alpha0)/V), to convert a w gain into an alpha gain.
    """
    red = residualise(plant)
    i = [red.index("w", "state"), red.index("q", "state")]
    e = red.index("elevator", "input")
    alpha_row, _ = red.output_matrix(["alpha"])
    return red.A[np.ix_(i, i)], red.B[i, :][:, [e]], float(alpha_row[0, i[0]])


def _pair(frequency: float, damping: float) -> list[complex]:
    wn, z = float(frequency), float(damping)
    if z < 1.0:
        wd = wn * np.sqrt(1.0 - z * z)
        return [complex(-z * wn, wd), complex(-z * wn, -wd)]
    r = wn * np.sqrt(z * z - 1.0)
    return [complex(-z * wn + r, 0.0), complex(-z * wn - r, 0.0)]


def acker(A: np.ndarray, B: np.ndarray, poles: list[complex]) -> np.ndarray:
    """Single-input pole placement by Ackermann's formula, ``K = e_n^T Ctrb^-1 phi(A)``.

    The closed loop ``A - B K`` has the eigenvalues *poles*. Same result as
    ``control.acker`` (a test compares them); written out because importing
    python-control costs about two seconds on every ``dzvload run``.

    Parameters
    ----------
    A : ndarray (n, n), B : ndarray (n, 1)
        Controllable single-input pair.
    poles : list of complex
        n desired eigenvalues (conjugate pairs complete) [1/s].

    Returns
    -------
    ndarray (n,)
        State-feedback gain K.
    """
    A = np.asarray(A, dtype=float)
    b = np.asarray(B, dtype=float).reshape(-1, 1)
    n = A.shape[0]
    ctrb = np.hstack([np.linalg.matrix_power(A, k) @ b for k in range(n)])
    coeffs = np.real(np.poly(np.asarray(poles, dtype=complex)))
    phi = sum(c * np.linalg.matrix_power(A, n - i) for i, c in enumerate(coeffs))
    e_n = np.zeros(n)
    e_n[-1] = 1.0
    return np.linalg.solve(ctrb.T, e_n) @ phi


def design_sas_gains(plant: Plant, frequency: float, damping: float) -> dict[str, float]:
    """SAS gains placing the short-period poles at (frequency [rad/s], damping [-]).

    Returns
    -------
    dict
        ``k_alpha`` [rad/rad], ``k_q`` [rad/(rad/s)] for
        ``elevator = pilot + k_alpha*alpha + k_q*q``.
    """
    A2, B2, apw = short_period(plant)
    K = acker(A2, B2, _pair(frequency, damping))
    return {"k_alpha": float(-K[0] / apw), "k_q": float(-K[1])}


def design_cas_gains(plant: Plant, frequency: float, damping: float, integrator_pole: float) -> dict[str, float]:
    """CAS gains: short-period pair at (frequency, damping) and a real pole at -integrator_pole.

    Returns
    -------
    dict
        ``kp`` [rad/(rad/s)], ``ki`` [rad/rad], ``k_alpha`` [rad/rad] for
        ``elevator = kp*(q_cmd - q) + ki*integral(q_cmd - q) dt + k_alpha*alpha``, the
        arguments of :func:`dzvload.sim.cas`.
    """
    A2, B2, apw = short_period(plant)
    A3 = np.zeros((3, 3))
    A3[:2, :2] = A2
    A3[2, 1] = 1.0
    B3 = np.vstack([B2, [[0.0]]])
    poles = _pair(frequency, damping) + [complex(-float(integrator_pole), 0.0)]
    K = acker(A3, B3, poles)
    return {"kp": float(K[1]), "ki": float(K[2]), "k_alpha": float(-K[0] / apw)}


def _rows(plant: Plant, name: str) -> tuple[np.ndarray, np.ndarray]:
    c, d = plant.output_matrix([name])
    e = plant.index("elevator", "input")
    return c[0], float(d[0, e])


def sas_loop(plant: Plant, gains: dict[str, float], tau: float) -> Plant:
    """Linear SAS closed loop with a first-order actuator.

    Input ``pilot`` [rad] (elevator command added to the feedback); outputs: the
    plant's outputs plus ``elevator`` [rad] (actuator position). States: the plant's
    plus ``actuator``.
    """
    return _loop(plant, gains, tau, "sas")


def cas_loop(plant: Plant, gains: dict[str, float], tau: float) -> Plant:
    """Linear CAS closed loop with a first-order actuator.

    Input ``q_cmd`` [rad/s]; outputs: the plant's outputs plus ``elevator`` [rad].
    States: the plant's plus ``actuator`` and ``q_cmd_integral`` [rad]. From trim,
    ``integral(q - q_cmd) dt = theta - q_cmd_integral`` (theta is the plant's pitch
    perturbation), which is how the integral term is realised here: the command
    integrator then is a separate pole at 0 (driven by q_cmd only) and the rest of
    the loop carries the stability question (see :func:`loop_poles`).
    """
    return _loop(plant, gains, tau, "cas")


def _loop(plant: Plant, gains: dict[str, float], tau: float, law: str) -> Plant:
    if not tau > 0:
        raise ModelError("actuator_time_constant", tau, "a positive time constant in s")
    e = plant.index("elevator", "input")
    A, B = plant.A, plant.B[:, [e]]
    n = plant.n_states
    ca, da = _rows(plant, "alpha")
    cq, dq = _rows(plant, "q")
    ka = float(gains["k_alpha"])
    kq = float(gains["k_q"]) if law == "sas" else -float(gains["kp"])
    nn = n + (1 if law == "sas" else 2)
    Acl = np.zeros((nn, nn))
    Bcl = np.zeros((nn, 1))
    Acl[:n, :n] = A
    Acl[:n, n] = B[:, 0]
    Acl[n, :n] = (ka * ca + kq * cq) / tau
    Acl[n, n] = (ka * da + kq * dq - 1.0) / tau
    states = plant.states + ("actuator",)
    if law == "sas":
        Bcl[n, 0] = 1.0 / tau
        inp = ("pilot",)
        integ: tuple[str, ...] = ()
    else:
        ki = -float(gains["ki"])
        ith = plant.index("theta", "state")
        Acl[n, ith] += ki / tau
        Acl[n, n + 1] = -ki / tau
        Bcl[n, 0] = -kq / tau
        Bcl[n + 1, 0] = 1.0
        states = states + ("q_cmd_integral",)
        inp = ("q_cmd",)
        integ = ("q_cmd_integral",)
    C = np.zeros((plant.n_outputs + 1, nn))
    C[:-1, :n] = plant.C
    C[:-1, n] = plant.D[:, e]
    C[-1, n] = 1.0
    return Plant(
        A=Acl, B=Bcl, C=C, D=np.zeros((plant.n_outputs + 1, 1)), inputs=inp,
        outputs=plant.outputs + ("elevator",), states=states, name=f"{plant.name}:{law.upper()}",
        meta=dict(plant.meta, law=law, gains=dict(gains), actuator_time_constant=tau,
                  command_integrators=list(integ)),
    )


def loop_poles(loop: Plant) -> np.ndarray:
    """Poles of a loop from :func:`sas_loop`/:func:`cas_loop` without its command integrators.

    A command integrator state (``q_cmd_integral``) has a zero row in A, so its pole
    is exactly 0 and the others are the eigenvalues of A with that row and column
    removed. Sorted by real part, then imaginary part.
    """
    drop = [loop.index(n, "state") for n in loop.meta.get("command_integrators", [])]
    keep = [i for i in range(loop.n_states) if i not in drop]
    ev = np.linalg.eigvals(loop.A[np.ix_(keep, keep)])
    return ev[np.lexsort((ev.imag, ev.real))]


def is_stable(loop: Plant, margin: float = 0.0) -> bool:
    """True if every pole (command integrators excluded) has real part < -margin [1/s]."""
    return bool(np.max(loop_poles(loop).real) < -margin)


# ----------------------------------------------------------------------------- full-order SAS design
def sas_matrix(plant: Plant, gains: dict[str, float], tau: float = 0.0) -> np.ndarray:
    """State matrix of the linear SAS loop on the full plant, ``tau = 0`` allowed.

    ``elevator_cmd = pilot + k_alpha*alpha + k_q*q``; ``tau > 0``: first-order actuator
    (one more state, last); ``tau = 0``: ``elevator = elevator_cmd`` (the study's ideal
    actuator without its limits), solved for the feedthrough of alpha and q.
    """
    e = plant.index("elevator", "input")
    ca, da = _rows(plant, "alpha")
    cq, dq = _rows(plant, "q")
    ka, kq = float(gains["k_alpha"]), float(gains.get("k_q", 0.0))
    k_c, k_d = ka * ca + kq * cq, ka * da + kq * dq
    b = plant.B[:, e]
    if tau > 0:
        return _loop(plant, {"k_alpha": ka, "k_q": kq}, tau, "sas").A
    if tau < 0:
        raise ModelError("actuator_time_constant", tau, "a time constant >= 0 in s")
    if abs(1.0 - k_d) < 1e-12:
        raise ModelError("sas", gains, "a loop without an algebraic singularity (k_alpha D_alpha + k_q D_q != 1)")
    return plant.A + np.outer(b, k_c) / (1.0 - k_d)


def sas_closed_loop(plant: Plant, gains: dict[str, float]) -> Plant:
    """Linear SAS loop on the full plant with the ideal actuator (``tau = 0``, the study's
    actuator without its limits): input ``pilot`` [rad], the plant's outputs and states.

    ``elevator = (pilot + k_c x) / (1 - k_d)`` with ``k_c = k_alpha C_alpha + k_q C_q`` and
    ``k_d`` the same of the feedthroughs (:func:`sas_matrix`).
    """
    e = plant.index("elevator", "input")
    ca, da = _rows(plant, "alpha")
    cq, dq = _rows(plant, "q")
    ka, kq = float(gains["k_alpha"]), float(gains.get("k_q", 0.0))
    k_c, k_d = ka * ca + kq * cq, ka * da + kq * dq
    a = sas_matrix(plant, gains, 0.0)
    b, d = plant.B[:, [e]] / (1.0 - k_d), plant.D[:, [e]] / (1.0 - k_d)
    return Plant(A=a, B=b, C=plant.C + d @ k_c[None, :], D=d, inputs=("pilot",), outputs=plant.outputs,
                 states=plant.states, name=f"{plant.name}:SAS", meta=dict(plant.meta, law="sas", gains=dict(gains)))


def flight_band_decay(poles: np.ndarray, band: float = 8.0, n_slow: int = 2) -> float:
    """Decay rate [1/s] of the flight-mechanics band of a closed loop: ``-max Re`` over the
    poles with ``|s| <= band`` [rad/s], leaving out the ``n_slow`` poles of smallest
    modulus (the phugoid, which alpha/q feedback cannot move), or ``-max Re`` over all
    poles when any is unstable (negative then).
    """
    ev = np.asarray(poles, complex)
    ev = ev[np.argsort(np.abs(ev), kind="stable")]
    top = float(np.max(ev.real))
    if top >= 0:
        return -top
    rest = ev[n_slow:]
    rest = rest[np.abs(rest) <= band]
    return float(np.min(-rest.real)) if rest.size else -top


def sas_gain_margins(plant: Plant, gains: dict[str, float], tau: float = 0.0,
                     k_range: tuple[float, float] = (0.05, 20.0)) -> tuple[float, float]:
    """Gain margins [dB] of the SAS loop broken at the elevator command.

    The loop gain is scaled by a factor K (``k_alpha, k_q -> K k_alpha, K k_q``); the loop is
    stable for K in an interval around 1, and the margins are ``20 log10`` of its ends: the
    lower one negative (how much less feedback destabilises: the pitch divergence of an
    unstable airframe returns), the upper one positive. The interval is bracketed on a
    geometric grid of ``k_range`` and its ends refined by bisection to 1e-6 in K; an end
    outside ``k_range`` is reported as -inf / +inf. Both are NaN if K = 1 itself is unstable.
    """
    def stable(k: float) -> bool:
        g = {"k_alpha": k * float(gains["k_alpha"]), "k_q": k * float(gains.get("k_q", 0.0))}
        return bool(np.max(np.linalg.eigvals(sas_matrix(plant, g, tau)).real) < 0.0)

    if not stable(1.0):
        return float("nan"), float("nan")
    lo_k, hi_k = np.geomspace(k_range[0], 1.0, 61)[::-1], np.geomspace(1.0, k_range[1], 61)

    def edge(ks: np.ndarray) -> float:
        good = 1.0
        for k in ks[1:]:
            if not stable(float(k)):
                bad = float(k)
                while abs(bad - good) > 1e-6 * good:
                    mid = 0.5 * (good + bad)
                    good, bad = (mid, bad) if stable(mid) else (good, mid)
                return 20.0 * np.log10(0.5 * (good + bad))
            good = float(k)
        return float("inf") if ks[-1] > 1.0 else float("-inf")

    return edge(lo_k), edge(hi_k)


def design_sas_gains_full(plant: Plant, taus: tuple[float, ...] = (0.0, 0.05),
                          gain_scales: tuple[float, ...] = (0.5, 1.0, 2.0), band: float = 8.0,
                          decay_min: float = 0.25, k_max: tuple[float, float] = (24.0, 3.0),
                          n_slow: int = 2) -> dict[str, float]:
    """Smallest SAS gains that meet a decay requirement on the full-order flexible loop.

    The residualised short period of :func:`design_sas_gains` fails on the aeroelastic
    chain's plants (``dzvload.aero``): their slowest aerodynamic lag (about 1.3 rad/s)
    and the first wing mode (5-6.5 rad/s) sit in the short-period band, so the
    quasi-static model misplaces the poles and its gains leave the pitch divergence
    (a real pole at +1.0..+1.5 1/s) unstable. Here the requirement is stated on the
    full-order SAS loop (:func:`sas_matrix`) for every actuator time constant of ``taus``
    [s] and every loop-gain factor of ``gain_scales`` (0.5 / 2: the 6 dB gain margin each
    way of MIL-F-9490D; :func:`sas_gain_margins` measures the margins): every pole stable,
    and every pole of the band ``|s| <= band`` [rad/s] except the ``n_slow`` slowest (the
    phugoid, which alpha and q feedback cannot move) decaying at least as fast as
    ``decay_min`` [1/s] (:func:`flight_band_decay`). This includes the
    first wing mode, which alpha and q feedback couple with the short period. Of the gains
    in the box ``0 <= k_alpha <= k_max[0]``, ``0 <= k_q <= k_max[1]`` that meet it, the
    smallest (in ``(k_alpha/k_max[0])^2 + (k_q/k_max[1])^2``) is returned: more gain buys
    decay but spends actuator rate and couples the structure harder. Search: a 25 x 13
    grid, Nelder-Mead on a penalised norm from the best grid point, then bisection back to
    the requirement's boundary, and the gains rounded to 1e-4 of ``k_max`` where the
    rounded gains still meet it (deterministic). When no gain in the box meets the
    requirement, the gains of the largest worst-case decay are returned and
    ``requirement_met`` is 0.

    Returns
    -------
    dict
        ``k_alpha`` [rad/rad], ``k_q`` [rad/(rad/s)] for ``elevator = pilot + k_alpha*alpha
        + k_q*q``; ``decay_rate`` [1/s] (the worst case of the criterion; > 0 means every case
        is stable); ``decay_min`` [1/s]; ``requirement_met`` (1 or 0).
    """
    import scipy.optimize

    scale = np.asarray(k_max, float)

    def worst(k) -> float:
        out = np.inf
        for sc in gain_scales:
            g = {"k_alpha": sc * float(k[0]), "k_q": sc * float(k[1])}
            for tau in taus:
                out = min(out, flight_band_decay(np.linalg.eigvals(sas_matrix(plant, g, tau)), band, n_slow))
        return out

    def size(k) -> float:
        return float(np.sum((np.asarray(k, float) / scale) ** 2))

    grid = [(a, q) for a in np.linspace(0.0, k_max[0], 25) for q in np.linspace(0.0, k_max[1], 13)]
    vals = np.array([worst(g) for g in grid])
    feasible = [i for i in range(len(grid)) if vals[i] >= decay_min]
    if not feasible:
        k0 = grid[int(np.argmax(vals))]
        res = scipy.optimize.minimize(lambda k: -worst(k), k0, method="Nelder-Mead",
                                      bounds=[(0.0, k_max[0]), (0.0, k_max[1])],
                                      options={"xatol": 1e-6, "fatol": 1e-9, "maxiter": 2000})
        k = res.x if -res.fun >= vals.max() else np.asarray(k0, float)
        return {"k_alpha": float(k[0]), "k_q": float(k[1]), "decay_rate": float(worst(k)),
                "decay_min": float(decay_min), "requirement_met": 0}
    k0 = np.asarray(grid[min(feasible, key=lambda i: (size(grid[i]), i))], float)

    def penalised(k) -> float:
        return size(k) + 10.0 * max(0.0, decay_min - worst(k)) / decay_min

    res = scipy.optimize.minimize(penalised, k0, method="Nelder-Mead",
                                  bounds=[(0.0, k_max[0]), (0.0, k_max[1])],
                                  options={"xatol": 1e-7, "fatol": 1e-10, "maxiter": 2000})
    k = np.asarray(res.x, float)
    if worst(k) < decay_min:                   # back onto the feasible side, along the segment to k0
        good, bad = 0.0, 1.0
        for _ in range(40):
            mid = 0.5 * (good + bad)
            good, bad = (mid, bad) if worst(k0 + mid * (k - k0)) >= decay_min else (good, mid)
        k = k0 + good * (k - k0)
    if size(k) > size(k0):
        k = k0
    step = 1e-4 * scale                        # report gains to 1e-4 of the box (still meeting it)
    for snap in (np.round, np.ceil):
        ks = np.round(np.minimum(snap(k / step) * step, scale), 10)
        if worst(ks) >= decay_min:
            k = ks
            break
    return {"k_alpha": float(k[0]), "k_q": float(k[1]), "decay_rate": float(worst(k)),
            "decay_min": float(decay_min), "requirement_met": 1}
