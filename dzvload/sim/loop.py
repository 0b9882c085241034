"""Linear SAS/CAS controllers and the closed loop plant + controller + actuator.

The block scheme is the paper's Fig. 6b (section 4.2): the pilot signal passes the
feed-forward element (shaper or structural filter; applied *outside* the loop, before
the engine), the result ``r`` is combined with the SAS or CAS feedback into the actuator
command ``c``, the actuator (:mod:`dzvload.sim.actuator`) moves the elevator ``delta``
and the aircraft responds.

Equations of one loop (all signals incremental from trim, SI units)::

    plant       x'  = A x + b delta              b = plant.B[:, input]
                y   = C x + d delta              d = plant.D[:, input]
                ym  = y[controller.measured]     (= Cm x + dm delta)
    controller  xc' = Ac xc + Bc [r; ym]
                c   = Cc xc + Dc [r; ym]
    actuator    delta from c (lag, rate limit, saturation; see actuator.py)

Other plant inputs (gusts ...) are held at zero. Gains enter exactly as given: the
sign that makes a feedback path negative is the caller's (it depends on the plant's
sign conventions).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple, Protocol, Sequence

import numpy as np

from dzvload.errors import InputError, ModelError
from dzvload.sim.actuator import Actuator

#: Elastic modes: lightly damped oscillatory poles of a loop (zeta below this) ...
ELASTIC_ZETA = 0.3
#: ... above this frequency [rad/s] (phugoid and short period of a transport aircraft lie below).
ELASTIC_MIN_OMEGA = 2.0

#: Signals the engine adds to every result; a plant output may not use these names.
ACTUATOR_SIGNALS = ("elevator", "elevator_rate", "elevator_cmd")


class PlantLike(Protocol):
    """What the engine needs from a plant (``dzvload.models.Plant`` provides it).

    Attributes
    ----------
    A, B, C, D : array_like
        Continuous-time state-space matrices, shapes (n, n), (n, m), (p, n), (p, m).
    inputs : sequence of str
        The m input names (one of them drives the actuator, normally ``"elevator"``).
    outputs : sequence of str
        The p output names (``alpha`` [rad], ``q`` [rad/s], loads ...).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    inputs: Sequence[str]
    outputs: Sequence[str]


def _matrix(value, where: str, shape: tuple[int, int], error=InputError) -> np.ndarray:
    arr = np.array(value, dtype=float, copy=True)
    if arr.size == 0:
        arr = arr.reshape(shape)
    if arr.ndim != 2 or arr.shape != shape:
        raise error(where, getattr(arr, "shape", None), f"a matrix of shape {shape}")
    if not np.all(np.isfinite(arr)):
        raise error(where, "non-finite entries", "finite numbers")
    arr.setflags(write=False)
    return arr


def canonical_form(num, den) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Controllable canonical form ``(A, B, C, D)`` of a proper ``N(s)/D(s)``.

    The realisation ``scipy.signal.tf2ss`` returns (companion matrix with ``-den[1:]/den[0]``
    in its first row, ``B = e_1``, ``C = num[1:] - D den[1:]`` after normalising by
    ``den[0]``), without importing scipy.signal (a second at start-up). A constant has no
    state. Shapes ``(n, n), (n, 1), (1, n), (1, 1)``.

    Parameters
    ----------
    num, den : sequence of float
        Coefficients in descending powers of s, ``len(num) <= len(den)``, ``den[0] != 0``.
    """
    den = np.trim_zeros(np.atleast_1d(np.asarray(den, dtype=float)), "f")
    num = np.atleast_1d(np.asarray(num, dtype=float))
    if den.size == 0 or num.size > den.size:
        raise InputError("transfer function", (tuple(num), tuple(den)), "a proper N(s)/D(s) with D(s) not zero")
    padded = np.zeros(den.size)
    padded[den.size - num.size:] = num
    num, den = padded / den[0], den / den[0]
    n = den.size - 1
    d = float(num[0])
    A = np.zeros((n, n))
    B = np.zeros((n, 1))
    if n:
        A[0, :] = -den[1:]
        A[1:, :-1] = np.eye(n - 1)
        B[0, 0] = 1.0
    C = (num[1:] - d * den[1:])[None, :]
    return A, B, C, np.array([[d]])


@dataclass(frozen=True)
class Controller:
    """A linear controller from ``[r; measured outputs]`` to the actuator command.

    ``xc' = A xc + B [r; ym]``, ``c = C xc + D [r; ym]``; ``c`` [rad].

    Parameters
    ----------
    A : array_like, shape (nc, nc)
        Controller dynamics [1/s].
    B : array_like, shape (nc, 1 + len(measured))
        Input matrix; column 0 takes the reference ``r``, the others the measured outputs.
    C : array_like, shape (1, nc)
        Output matrix.
    D : array_like, shape (1, 1 + len(measured))
        Feed-through; ``D[0, 0]`` is the reference path gain.
    measured : tuple of str
        Plant output names fed back, in the column order of ``B`` and ``D``.
    name : str
        A short description (``"sas"``, ``"cas"``, ...).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    measured: tuple[str, ...] = ()
    name: str = ""

    def __post_init__(self) -> None:
        measured = tuple(str(m) for m in self.measured)
        if len(set(measured)) != len(measured):
            raise InputError("controller.measured", measured, "distinct plant output names")
        nc = np.asarray(self.A).shape[0] if np.asarray(self.A).ndim == 2 else 0
        ni = 1 + len(measured)
        object.__setattr__(self, "measured", measured)
        object.__setattr__(self, "A", _matrix(self.A, "controller.A", (nc, nc)))
        object.__setattr__(self, "B", _matrix(self.B, "controller.B", (nc, ni)))
        object.__setattr__(self, "C", _matrix(self.C, "controller.C", (1, nc)))
        object.__setattr__(self, "D", _matrix(self.D, "controller.D", (1, ni)))

    @property
    def n_states(self) -> int:
        """Number of controller states nc."""
        return self.A.shape[0]

    def with_prefilter(self, num, den) -> "Controller":
        """This controller with a rational filter ``N(s)/D(s)`` on its reference input.

        The filter (a structural filter of Fig. 6b, ahead of the SAS/CAS) becomes part of
        the controller: its states come first, ``xf' = Af xf + bf r``, and the controller
        sees ``cf xf + df r`` where it saw ``r``. The filter starts at rest (zero state).
        Its realisation is the controllable canonical form (:func:`canonical_form`), balanced
        by a diagonal similarity (``scipy.linalg.matrix_balance``).

        Parameters
        ----------
        num, den : sequence of float
            Coefficients in descending powers of s; proper (``len(num) <= len(den)``).
        """
        import scipy.linalg

        if len(num) > len(den):
            raise InputError("prefilter", (tuple(num), tuple(den)), "a proper transfer function (degree of num <= den)")
        Af, bf, cf, df = canonical_form(num, den)
        nf = Af.shape[0]
        if nf:
            _, (scale, _perm) = scipy.linalg.matrix_balance(Af, permute=False, separate=True)
            Af = Af * scale[None, :] / scale[:, None]
            bf = bf / scale[:, None]
            cf = cf * scale[None, :]
        nc, nm = self.n_states, len(self.measured)
        br, by = self.B[:, :1], self.B[:, 1:]
        dr, dy = self.D[:, :1], self.D[:, 1:]
        A = np.block([[Af, np.zeros((nf, nc))], [br @ cf, self.A]])
        B = np.block([[bf, np.zeros((nf, nm))], [br @ df, by]])
        C = np.hstack([dr @ cf, self.C])
        D = np.hstack([dr @ df, dy])
        return Controller(A, B, C, D, self.measured, f"{self.name}+prefilter" if self.name else "prefilter")


def _gain(value, where: str) -> float:
    try:
        g = float(value)
    except (TypeError, ValueError):
        raise InputError(where, value, "a real number") from None
    if not np.isfinite(g):
        raise InputError(where, value, "a finite real number")
    return g


def sas(k_alpha: float, k_q: float = 0.0) -> Controller:
    """Stability augmentation: ``c = r + k_alpha * alpha + k_q * q`` (Fig. 6b, switch 1).

    The feed-forward-shaped pilot elevator command ``r`` [rad] adds directly to the
    feedback. No controller states.

    Parameters
    ----------
    k_alpha : float
        Angle-of-attack feedback gain [rad/rad], sign as given.
    k_q : float
        Pitch-rate feedback gain [rad/(rad/s)] = [s], sign as given; 0 measures no ``q``.

    Returns
    -------
    Controller
        Measures ``alpha`` (if ``k_alpha != 0``) and ``q`` (if ``k_q != 0``).
    """
    gains = {"alpha": _gain(k_alpha, "sas.k_alpha"), "q": _gain(k_q, "sas.k_q")}
    measured = tuple(name for name, g in gains.items() if g != 0.0)
    D = np.array([[1.0] + [gains[m] for m in measured]])
    return Controller(
        A=np.zeros((0, 0)), B=np.zeros((0, 1 + len(measured))), C=np.zeros((1, 0)), D=D,
        measured=measured, name="sas",
    )


def cas(kp: float, ki: float, k_alpha: float = 0.0) -> Controller:
    """Pitch-rate command augmentation, PI on ``r - q`` (Fig. 6b, switch 2).

    ``c = kp * (r - q) + ki * xc + k_alpha * alpha`` with the state
    ``xc = integral of (r - q) dt`` [rad] (``xc' = r - q``, ``xc(0) = 0``).
    ``r`` is the feed-forward-shaped pitch-rate command [rad/s].

    Parameters
    ----------
    kp : float
        Proportional gain [rad/(rad/s)] = [s].
    ki : float
        Integral gain [rad/rad] = [1]; 0 gives a P controller without a state.
    k_alpha : float
        Angle-of-attack feedback gain [rad/rad]; 0 measures no ``alpha``.

    Returns
    -------
    Controller
        Measures ``q`` (and ``alpha`` if ``k_alpha != 0``); one state if ``ki != 0``.
    """
    kp = _gain(kp, "cas.kp")
    ki = _gain(ki, "cas.ki")
    k_alpha = _gain(k_alpha, "cas.k_alpha")
    measured = ("q", "alpha") if k_alpha != 0.0 else ("q",)
    extra = [k_alpha] if k_alpha != 0.0 else []
    D = np.array([[kp, -kp] + extra])
    if ki == 0.0:
        return Controller(np.zeros((0, 0)), np.zeros((0, len(measured) + 1)), np.zeros((1, 0)), D, measured, "cas")
    B = np.array([[1.0, -1.0] + [0.0] * len(extra)])
    return Controller(np.zeros((1, 1)), B, np.array([[ki]]), D, measured, "cas")


class LoopParts(NamedTuple):
    """The matrices of one loop's equations (module docstring), as float arrays.

    ``c = kx @ x + kxc @ xc + kdelta * delta + dcr * r`` with ``kx = Dcy @ Cm``,
    ``kxc = Cc``, ``kdelta = Dcy @ dm``.
    """

    A: np.ndarray      # (n, n) plant dynamics
    b: np.ndarray      # (n,)   plant input column of the actuated input
    C: np.ndarray      # (p, n) plant outputs
    d: np.ndarray      # (p,)   plant feed-through of the actuated input
    Cm: np.ndarray     # (nm, n) measured outputs
    dm: np.ndarray     # (nm,)
    Ac: np.ndarray     # (nc, nc)
    bcr: np.ndarray    # (nc,)   controller input column of r
    Bcy: np.ndarray    # (nc, nm)
    kx: np.ndarray     # (n,)
    kxc: np.ndarray    # (nc,)
    kdelta: float
    dcr: float


@dataclass(frozen=True, eq=False)
class ClosedLoop:
    """Plant + linear controller + actuator, the loop of Fig. 6b.

    Parameters
    ----------
    plant : PlantLike
        Continuous LTI plant with named inputs and outputs (:class:`PlantLike`).
    controller : Controller
        SAS/CAS or any linear controller (:func:`sas`, :func:`cas`).
    actuator : Actuator
        Lag, rate limit and saturation of the actuated input.
    input : str
        Name of the plant input the actuator drives [rad].
    label : str
        Name used in error messages (``where``); the engine falls back to ``loops[i]``.

    Raises
    ------
    ModelError
        If the plant's matrices are inconsistent or non-finite, lack ``input`` or a
        measured output, or use a reserved signal name (:data:`ACTUATOR_SIGNALS`).
    """

    plant: PlantLike
    controller: Controller
    actuator: Actuator
    input: str = "elevator"
    label: str = ""
    parts: LoopParts = field(init=False, repr=False)
    #: Memo of the simulation layer (equations, eigen-analysis, realisations per time step
    #: and reference degree, filtered variants of this loop); the loop is immutable, so what
    #: is computed from it once stays valid.
    memo: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "parts", self._build_parts())
        self.memo["outputs"] = tuple(str(o) for o in self.plant.outputs)

    @property
    def outputs(self) -> tuple[str, ...]:
        """The plant's output names (as when the loop was built)."""
        got = self.memo.get("outputs")
        if got is None:
            got = self.memo["outputs"] = tuple(str(o) for o in self.plant.outputs)
        return got

    @property
    def n_states(self) -> int:
        """Plant + controller + actuator states (``n + nc + 1``), the engine's state size."""
        return self.parts.A.shape[0] + self.controller.n_states + 1

    def _build_parts(self) -> LoopParts:
        where = self.label or "plant"
        p = self.plant
        for attr in ("A", "B", "C", "D", "inputs", "outputs"):
            if not hasattr(p, attr):
                raise ModelError(f"{where}.{attr}", None, "a plant with A, B, C, D, inputs, outputs")
        inputs = [str(s) for s in p.inputs]
        outputs = [str(s) for s in p.outputs]
        n = np.asarray(p.A).shape[0] if np.asarray(p.A).ndim == 2 else -1
        A = _matrix(p.A, f"{where}.A", (n, n), ModelError)
        B = _matrix(p.B, f"{where}.B", (n, len(inputs)), ModelError)
        C = _matrix(p.C, f"{where}.C", (len(outputs), n), ModelError)
        D = _matrix(p.D, f"{where}.D", (len(outputs), len(inputs)), ModelError)
        if len(set(outputs)) != len(outputs):
            raise ModelError(f"{where}.outputs", outputs, "distinct output names")
        clash = [o for o in outputs if o in ACTUATOR_SIGNALS]
        if clash:
            raise ModelError(f"{where}.outputs", clash[0], f"output names other than {', '.join(ACTUATOR_SIGNALS)}")
        if self.input not in inputs:
            raise ModelError(f"{where}.inputs", self.input, f"one of the plant inputs {inputs}")
        missing = [m for m in self.controller.measured if m not in outputs]
        if missing:
            raise ModelError(
                f"{where}.outputs", missing[0], f"a plant output the controller measures (plant has {outputs})"
            )
        j = inputs.index(self.input)
        idx = [outputs.index(m) for m in self.controller.measured]
        ctrl = self.controller
        Cm, dm = C[idx, :], D[idx, j]
        Dcy = ctrl.D[0, 1:]
        return LoopParts(
            A=A, b=B[:, j].copy(), C=C, d=D[:, j].copy(), Cm=Cm, dm=dm,
            Ac=ctrl.A, bcr=ctrl.B[:, 0].copy(), Bcy=ctrl.B[:, 1:],
            kx=Dcy @ Cm, kxc=ctrl.C[0].copy(), kdelta=float(Dcy @ dm), dcr=float(ctrl.D[0, 0]),
        )

    def with_prefilter(self, num, den) -> "ClosedLoop":
        """The loop with a rational filter ``N(s)/D(s)`` ahead of its controller (:meth:`Controller.with_prefilter`).

        The engine then steps the filter exactly with the loop: a structural filter's
        output enters the loop exact between samples. Memoised per filter (same
        coefficients, same loop object), so its realisations are computed once.
        """
        key = ("prefilter", tuple(float(x) for x in num), tuple(float(x) for x in den))
        got = self.memo.get(key)
        if got is None:
            got = ClosedLoop(self.plant, self.controller.with_prefilter(num, den), self.actuator, self.input, self.label)
            self.memo[key] = got
        return got

    def modes(self) -> list[tuple[float, float]]:
        """Oscillatory modes of the loop with no actuator limit active: ``(omega [rad/s], zeta)``, sorted.

        One per complex pole pair (imaginary part > 1e-9) of :meth:`linear_matrices`.
        """
        F = self.linear_matrices()[0]
        lam = np.linalg.eigvals(F) if F.size else np.zeros(0, complex)
        out = []
        for z in lam:
            if z.imag > 1e-9:
                w = abs(z)
                out.append((float(w), float(-z.real / w)))
        out.sort()
        return out

    def elastic_modes(self, min_omega: float = ELASTIC_MIN_OMEGA, max_zeta: float = ELASTIC_ZETA) -> list[float]:
        """Frequencies [rad/s] of the loop's elastic modes: its lightly damped oscillatory poles.

        A pole pair of :meth:`modes` counts when ``zeta < max_zeta`` and ``omega >= min_omega``:
        the phugoid is lightly damped too but slow, the short period fast enough but well
        damped. These are the modes a feed-forward element ahead of the loop meets (the
        paper's "original aircraft").
        """
        return [w for w, z in self.modes() if z < max_zeta and w >= min_omega]

    def freqresp(self, w, output: str) -> np.ndarray:
        """Frequency response [unit of *output* per unit of r] from the reference to *output*, no limit active.

        Exact on the frequencies *w* [rad/s] (a linear solve of :meth:`linear_matrices` per
        frequency); *output* is a plant output, ``elevator`` or ``elevator_cmd``.
        """
        a, b, c, d = self.linear_matrices()
        names = list(self.outputs) + ["elevator", "elevator_cmd"]
        if output not in names:
            raise ModelError(f"{self.label or 'loop'}.outputs", output, f"one of {', '.join(names)}")
        j = names.index(output)
        w = np.asarray(w, dtype=float)
        x = np.linalg.solve(1j * w[:, None, None] * np.eye(a.shape[0]) - a, np.broadcast_to(b[:, :1], (w.size,) + b[:, :1].shape))
        return (x[:, :, 0] @ c[j]) + d[j, 0]

    def linear_matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The loop with every actuator limit removed, from ``r`` to ``[y; delta; c]``.

        State ``[x; xc; delta]`` for ``tau > 0`` (``delta' = (c - delta) / tau``) and
        ``[x; xc]`` for ``tau = 0`` (``delta = c`` eliminated algebraically).

        Returns
        -------
        A, B, C, D : ndarray
            Continuous state-space matrices; outputs are the plant outputs followed by
            ``elevator`` (delta) and ``elevator_cmd`` (c).

        Raises
        ------
        ModelError
            For ``tau = 0`` when ``1 - kdelta <= 0`` (the algebraic loop through the
            ideal actuator has no well-posed solution).
        """
        P = self.parts
        n, nc = P.A.shape[0], P.Ac.shape[0]
        tau = self.actuator.tau
        # rows of c and the state derivative over [x; xc; delta] and r
        if tau > 0.0:
            nz = n + nc + 1
            c_row = np.concatenate([P.kx, P.kxc, [P.kdelta]])
            F = np.zeros((nz, nz))
            G = np.zeros(nz)
            F[:n, :n] = P.A
            F[:n, -1] = P.b
            F[n:n + nc, :n] = P.Bcy @ P.Cm
            F[n:n + nc, n:n + nc] = P.Ac
            F[n:n + nc, -1] = P.Bcy @ P.dm
            G[n:n + nc] = P.bcr
            F[-1] = c_row / tau
            F[-1, -1] -= 1.0 / tau
            G[-1] = P.dcr / tau
            delta_row, delta_r = np.eye(nz)[-1], 0.0
            cmd_row, cmd_r = c_row, P.dcr
        else:
            delta_row, delta_r = self.ideal_delta()
            nz = n + nc
            F = np.zeros((nz, nz))
            G = np.zeros(nz)
            F[:n, :n] = P.A
            F[n:n + nc, :n] = P.Bcy @ P.Cm
            F[n:n + nc, n:] = P.Ac
            bz = np.concatenate([P.b, P.Bcy @ P.dm])  # how delta enters [x'; xc']
            F += np.outer(bz, delta_row)
            G += bz * delta_r
            G[n:n + nc] += P.bcr
            cmd_row, cmd_r = delta_row, delta_r
        Cy = np.zeros((P.C.shape[0], nz))
        Cy[:, :n] = P.C
        Cy += np.outer(P.d, delta_row)
        Cout = np.vstack([Cy, delta_row, cmd_row])
        Dout = np.concatenate([P.d * delta_r, [delta_r, cmd_r]])[:, None]
        return F, G[:, None], Cout, Dout

    def ideal_delta(self) -> tuple[np.ndarray, float]:
        """For ``tau = 0``: ``delta = c = row @ [x; xc] + gain * r`` solved from the algebraic loop.

        Returns
        -------
        row : ndarray, shape (n + nc,)
            ``[kx, kxc] / (1 - kdelta)``.
        gain : float
            ``dcr / (1 - kdelta)``.
        """
        P = self.parts
        den = 1.0 - P.kdelta
        if not den > 1e-9:
            raise ModelError(
                (self.label or "loop") + ".controller",
                P.kdelta,
                "a loop gain kdelta (controller feed-through x plant feed-through of the actuated input) < 1"
                " for tau = 0",
            )
        return np.concatenate([P.kx, P.kxc]) / den, P.dcr / den
