"""Named-signal continuous LTI plant (``Plant``) and the standard signal names.

A :class:`Plant` is an immutable continuous-time state-space model
``dx/dt = A x + B u``, ``y = C x + D u`` whose inputs, outputs and states carry
names. The rest of dzvload addresses signals only by name (see
:data:`STANDARD_INPUTS`, :data:`STANDARD_OUTPUTS`), so a plant read from a file
and the built-in surrogate aircraft are interchangeable.

Units (SI): the input ``elevator`` in rad (positive trailing edge down, which
gives a nose-down pitching moment); ``alpha`` and ``theta`` in rad, ``q`` in rad/s;
accelerations ``nz_*`` and ``eta_z_law`` in m/s² (incremental, positive up);
wing-root loads ``Fx, Fy, Fz`` in N and ``Mx, My, Mz`` in N·m.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from dzvload.errors import ModelError

#: A mode is lightly damped (oscillatory: the time-step check, the report, a sweep's
#: ``plant.modes``) when its damping ratio is below this.
LIGHT_ZETA = 0.5

#: Standard input names.
STANDARD_INPUTS: tuple[str, ...] = ("elevator",)
#: Rigid-body outputs [rad, rad/s, rad].
RIGID_OUTPUTS: tuple[str, ...] = ("alpha", "q", "theta")
#: Incremental vertical accelerations [m/s², positive up].
ACCEL_OUTPUTS: tuple[str, ...] = ("nz_cg", "nz_tip_left", "nz_tip_right")
#: Wing-root cut loads [N, N·m].
LOAD_OUTPUTS: tuple[str, ...] = ("Fx", "Fy", "Fz", "Mx", "My", "Mz")
#: Every standard output name the rest of dzvload may ask for.
STANDARD_OUTPUTS: tuple[str, ...] = RIGID_OUTPUTS + ACCEL_OUTPUTS + ("eta_z_law",) + LOAD_OUTPUTS

#: Weights of the eta_z law (Eq. 17): 0.5 left tip + 0.5 right tip - centre of gravity.
ETA_Z_LAW_WEIGHTS: Mapping[str, float] = MappingProxyType(
    {"nz_tip_left": 0.5, "nz_tip_right": 0.5, "nz_cg": -1.0}
)


def _as_matrix(value: Any, name: str, where: str) -> np.ndarray:
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ModelError(f"{where}.{name}", type(value).__name__, f"a real numeric matrix ({exc})") from None
    if arr.ndim == 1 and arr.size == 0:
        arr = arr.reshape(0, 0)
    if arr.ndim != 2:
        raise ModelError(f"{where}.{name}", f"shape {arr.shape}", "a 2-D matrix")
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise ModelError(f"{where}.{name}[{bad[0]},{bad[1]}]", float(arr[tuple(bad)]), "finite entries only")
    arr.setflags(write=False)
    return arr


def _as_names(value: Iterable[Any], name: str, where: str, count: int) -> tuple[str, ...]:
    if isinstance(value, str):
        raise ModelError(f"{where}.{name}", value, "a sequence of names, not one string")
    names = tuple(str(v).strip() for v in value)
    if len(names) != count:
        raise ModelError(f"{where}.{name}", f"{len(names)} names", f"exactly {count} names (matrix size)")
    for i, n in enumerate(names):
        if not n:
            raise ModelError(f"{where}.{name}[{i}]", n, "a non-empty name")
    seen: set[str] = set()
    for n in names:
        if n in seen:
            raise ModelError(f"{where}.{name}", n, "unique names (this one is repeated)")
        seen.add(n)
    return names


@dataclass(frozen=True, eq=False)
class Plant:
    """Immutable continuous LTI plant with named signals.

    Parameters
    ----------
    A, B, C, D : array_like
        State-space matrices, shapes (n, n), (n, m), (p, n), (p, m); float64, finite.
        Time in s; signal units as named (see module docstring).
    inputs, outputs, states : sequence of str
        Unique names, lengths m, p and n.
    name : str
        A label (mass case, file name...).
    meta : mapping
        Free-form description (JSON-friendly values); stored as a copy (treat it as read-only).

    Raises
    ------
    ModelError
        On wrong shapes, non-finite entries, or missing/repeated names.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    states: tuple[str, ...]
    name: str = "plant"
    meta: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        where = self.name or "plant"
        A = _as_matrix(self.A, "A", where)
        B = _as_matrix(self.B, "B", where)
        C = _as_matrix(self.C, "C", where)
        D = _as_matrix(self.D, "D", where)
        n = A.shape[0]
        if A.shape != (n, n) or n == 0:
            raise ModelError(f"{where}.A", f"shape {A.shape}", "a square matrix with at least one state")
        if B.shape[0] != n:
            raise ModelError(f"{where}.B", f"shape {B.shape}", f"{n} rows (the number of states)")
        m = B.shape[1]
        if m == 0:
            raise ModelError(f"{where}.B", f"shape {B.shape}", "at least one input column")
        if C.shape[1] != n:
            raise ModelError(f"{where}.C", f"shape {C.shape}", f"{n} columns (the number of states)")
        p = C.shape[0]
        if p == 0:
            raise ModelError(f"{where}.C", f"shape {C.shape}", "at least one output row")
        if D.shape != (p, m):
            raise ModelError(f"{where}.D", f"shape {D.shape}", f"shape ({p}, {m}) (outputs x inputs)")
        object.__setattr__(self, "A", A)
        object.__setattr__(self, "B", B)
        object.__setattr__(self, "C", C)
        object.__setattr__(self, "D", D)
        object.__setattr__(self, "inputs", _as_names(self.inputs, "inputs", where, m))
        object.__setattr__(self, "outputs", _as_names(self.outputs, "outputs", where, p))
        object.__setattr__(self, "states", _as_names(self.states, "states", where, n))
        object.__setattr__(self, "name", str(self.name))
        object.__setattr__(self, "meta", dict(self.meta))

    # ------------------------------------------------------------------ sizes
    @property
    def n_states(self) -> int:
        """Number of states n."""
        return self.A.shape[0]

    @property
    def n_inputs(self) -> int:
        """Number of inputs m."""
        return self.B.shape[1]

    @property
    def n_outputs(self) -> int:
        """Number of outputs p."""
        return self.C.shape[0]

    # ------------------------------------------------------------------ names
    def index(self, name: str, kind: str = "output") -> int:
        """Position of signal *name* among the plant's outputs, inputs or states.

        Parameters
        ----------
        name : str
            Signal name.
        kind : {"output", "input", "state"}
            Which list to look in.

        Raises
        ------
        ModelError
            If the name is not there.
        """
        names = {"output": self.outputs, "input": self.inputs, "state": self.states}.get(kind)
        if names is None:
            raise ModelError("kind", kind, "one of output, input, state")
        try:
            return names.index(name)
        except ValueError:
            raise ModelError(f"{self.name}.{kind}s", name, "one of " + ", ".join(names)) from None

    def has_outputs(self, names: Iterable[str]) -> bool:
        """True if every name in *names* is an output."""
        return all(n in self.outputs for n in names)

    def output_matrix(self, names: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
        """Rows of C and D for the outputs *names* (in that order).

        Returns
        -------
        C_sel : ndarray, shape (len(names), n)
        D_sel : ndarray, shape (len(names), m)
        """
        idx = [self.index(n) for n in names]
        return self.C[idx, :].copy(), self.D[idx, :].copy()

    # -------------------------------------------------------------- analysis
    def poles(self) -> np.ndarray:
        """Eigenvalues of A [1/s], sorted by real part, then imaginary part."""
        ev = np.linalg.eigvals(self.A)
        return ev[np.lexsort((ev.imag, ev.real))]

    def to_control(self):
        """The plant as a :class:`control.StateSpace` (with signal names)."""
        import control

        return control.ss(
            self.A, self.B, self.C, self.D,
            inputs=list(self.inputs), outputs=list(self.outputs), states=list(self.states),
        )

    def freqresp(self, input: str, output: str, w: Any) -> np.ndarray:
        """Exact frequency response G(jw) from *input* to *output*.

        ``G(jw) = C (jw I - A)^-1 B + D``: one LU solve of ``(jw I - A) x = B`` per
        frequency (numpy's batched solve; no fitting, no Padé); above :data:`SCHUR_STATES`
        states :func:`freqresp_schur`. Tests check it against python-control's evaluation,
        which does the same solve but costs ~1.3 s to import.

        Parameters
        ----------
        input, output : str
            Signal names.
        w : array_like
            Angular frequencies [rad/s].

        Returns
        -------
        ndarray of complex, shape like ``w`` (1-D)
            Output units per input unit (e.g. (m/s²)/rad).
        """
        i = self.index(input, "input")
        j = self.index(output, "output")
        w_arr = np.atleast_1d(np.asarray(w, dtype=np.float64))
        if w_arr.ndim != 1 or not np.all(np.isfinite(w_arr)):
            raise ModelError("w", "array", "a 1-D array of finite frequencies in rad/s")
        n = self.A.shape[0]
        d = self.D[j, i]
        if n == 0:
            return np.full(w_arr.shape, d, dtype=complex)
        if n > SCHUR_STATES:
            return freqresp_schur(self.A, self.B[:, [i]], self.C[[j], :], self.D[[j]][:, [i]], w_arr)[:, 0, 0]
        out = np.empty(w_arr.shape, dtype=complex)
        b, c = self.B[:, i].astype(complex), self.C[j, :]
        eye = np.eye(n)
        for k0 in range(0, w_arr.size, 256):  # blocks bound the (n_w, n, n) work array
            wk = w_arr[k0:k0 + 256]
            m = 1j * wk[:, None, None] * eye - self.A
            try:
                x = np.linalg.solve(m, np.broadcast_to(b, (wk.size, n))[..., None])[..., 0]
            except np.linalg.LinAlgError:
                raise ModelError("w", "a frequency on a pole", "frequencies that are not poles of the plant") from None
            out[k0:k0 + wk.size] = x @ c + d
        return out

    # ------------------------------------------------------------ transforms
    def _replace(self, **changes: Any) -> "Plant":
        fields = dict(
            A=self.A, B=self.B, C=self.C, D=self.D, inputs=self.inputs, outputs=self.outputs,
            states=self.states, name=self.name, meta=dict(self.meta),
        )
        fields.update(changes)
        return Plant(**fields)

    def add_output(self, name: str, c_row: Any, d_row: Any = None) -> "Plant":
        """A new plant with one more output ``y_new = c_row x + d_row u``.

        Parameters
        ----------
        name : str
            New (unique) output name.
        c_row : array_like, shape (n,)
        d_row : array_like, shape (m,), optional
            Zero if omitted.
        """
        c = np.asarray(c_row, dtype=np.float64).reshape(-1)
        d = np.zeros(self.n_inputs) if d_row is None else np.asarray(d_row, dtype=np.float64).reshape(-1)
        if c.size != self.n_states:
            raise ModelError(f"{name}.c_row", f"{c.size} entries", f"{self.n_states} entries (one per state)")
        if d.size != self.n_inputs:
            raise ModelError(f"{name}.d_row", f"{d.size} entries", f"{self.n_inputs} entries (one per input)")
        return self._replace(
            C=np.vstack([self.C, c]), D=np.vstack([self.D, d]), outputs=self.outputs + (name,)
        )

    def with_outputs(self, combos: Mapping[str, Mapping[str, float]]) -> "Plant":
        """A new plant with outputs that are linear combinations of existing outputs.

        Parameters
        ----------
        combos : mapping
            ``{new_name: {existing_output: weight, ...}, ...}``, for example
            ``{"eta_z_law": ETA_Z_LAW_WEIGHTS}`` (Eq. 17).
        """
        plant = self
        for new_name, weights in combos.items():
            if not weights:
                raise ModelError(f"with_outputs.{new_name}", {}, "at least one weighted output")
            c = np.zeros(self.n_states)
            d = np.zeros(self.n_inputs)
            for out, wgt in weights.items():
                cj, dj = plant.output_matrix([out])
                c = c + float(wgt) * cj[0]
                d = d + float(wgt) * dj[0]
            plant = plant.add_output(new_name, c, d)
        return plant

    def with_eta_z_law(self) -> "Plant":
        """This plant with ``eta_z_law`` (Eq. 17) derived from the three accelerations.

        Returns the plant itself if it already has ``eta_z_law``.

        Raises
        ------
        ModelError
            If ``eta_z_law`` is missing and so is one of ``nz_cg``, ``nz_tip_left``,
            ``nz_tip_right``.
        """
        if "eta_z_law" in self.outputs:
            return self
        missing = [n for n in ETA_Z_LAW_WEIGHTS if n not in self.outputs]
        if missing:
            raise ModelError(
                f"{self.name}.outputs", ", ".join(missing),
                "eta_z_law, or all of nz_cg, nz_tip_left, nz_tip_right to derive it (Eq. 17)",
            )
        return self.with_outputs({"eta_z_law": ETA_Z_LAW_WEIGHTS})

    def select(self, inputs: Sequence[str] | None = None, outputs: Sequence[str] | None = None) -> "Plant":
        """A plant restricted to the given inputs and outputs (same states), in that order."""
        ins = list(self.inputs if inputs is None else inputs)
        outs = list(self.outputs if outputs is None else outputs)
        ii = [self.index(n, "input") for n in ins]
        jj = [self.index(n, "output") for n in outs]
        return self._replace(
            B=self.B[:, ii], C=self.C[jj, :], D=self.D[np.ix_(jj, ii)], inputs=tuple(ins), outputs=tuple(outs)
        )

    def rename(self, mapping: Mapping[str, str], where: str = "signal_map") -> "Plant":
        """A plant whose input/output names are renamed by *mapping* (old -> new).

        Names not in the mapping keep their names. Every key must be an input or an
        output of the plant.
        """
        known = set(self.inputs) | set(self.outputs)
        for old in mapping:
            if old not in known:
                raise ModelError(f"{where}.{old}", old, "an input or output name of " + self.name)

        def _ren(names: tuple[str, ...]) -> tuple[str, ...]:
            return tuple(mapping.get(n, n) for n in names)

        return self._replace(inputs=_ren(self.inputs), outputs=_ren(self.outputs))

    def require(self, outputs: Iterable[str] = (), inputs: Iterable[str] = ()) -> "Plant":
        """Check that the plant has the named signals; return it (eta_z_law derived if possible).

        Raises
        ------
        ModelError
            Naming every missing signal.
        """
        plant = self
        outs = list(outputs)
        if "eta_z_law" in outs and "eta_z_law" not in plant.outputs and plant.has_outputs(ETA_Z_LAW_WEIGHTS):
            plant = plant.with_eta_z_law()
        miss_in = [n for n in inputs if n not in plant.inputs]
        miss_out = [n for n in outs if n not in plant.outputs]
        if miss_in:
            raise ModelError(f"{plant.name}.inputs", ", ".join(miss_in), "inputs the study needs (map names with a signal map)")
        if miss_out:
            raise ModelError(f"{plant.name}.outputs", ", ".join(miss_out), "outputs the study needs (map names with a signal map)")
        return plant


#: Above this many states a frequency response takes one Schur decomposition and a
#: triangular solve per frequency (O(n^2)) instead of an LU solve per frequency (O(n^3)).
SCHUR_STATES = 200


_SCHUR_CACHE: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}


def _complex_schur(a: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(T, Z, s)`` of ``S^-1 A S = Z T Z^H`` with the balancing ``S = diag(s)`` (exact powers
    of 2), remembered for the last few matrices (by their bytes): a resonance search evaluates
    one plant at many single frequencies."""
    import hashlib

    import scipy.linalg

    key = hashlib.sha256(np.ascontiguousarray(a).tobytes() + str(a.shape).encode()).hexdigest()
    if key not in _SCHUR_CACHE:
        if len(_SCHUR_CACHE) >= 4:
            _SCHUR_CACHE.pop(next(iter(_SCHUR_CACHE)))
        _, (s, _) = scipy.linalg.matrix_balance(a, permute=False, separate=True)
        t, z = scipy.linalg.schur(a / s[:, None] * s[None, :], output="complex")
        _SCHUR_CACHE[key] = (t, z, s)
    return _SCHUR_CACHE[key]


def freqresp_schur(a, b, c, d, w) -> np.ndarray:
    """``G(jw) = C (jw I - A)^-1 B + D`` for every frequency, shape (n_w, p, m).

    A diagonal balancing ``S^-1 A S`` (powers of 2, exact) and one complex Schur decomposition
    of it, ``Z T Z^H`` (backward stable, whatever the conditioning of A's eigenvectors:
    repeated aerodynamic lag roots make that basis useless), then ``(jw I - T) x = Z^H S^-1 B``
    by back substitution per frequency. Without the balancing, the modal and lag coordinates'
    scales cost digits: 7e-5 of the peak on a 200-state aeroelastic plant, against 4e-9 with it.
    """
    import scipy.linalg

    t, z, s = _complex_schur(np.asarray(a, float))
    bz = z.conj().T @ (np.asarray(b, complex) / s[:, None])
    cz = (np.asarray(c, complex) * s[None, :]) @ z
    w = np.asarray(w, float)
    out = np.empty((w.size, cz.shape[0], bz.shape[1]), dtype=complex)
    eye = np.eye(t.shape[0])
    for k, wk in enumerate(w):
        x = scipy.linalg.solve_triangular(1j * wk * eye - t, bz, check_finite=False)
        out[k] = cz @ x + d
    return out


def response_peaks(
    plant: Plant, input: str, output: str, w_min: float = 0.5, w_max: float = 60.0, n: int = 3000,
) -> list[tuple[float, float]]:
    """Resonance peaks of |G(jw)| from *input* to *output* in [w_min, w_max].

    A dense log-spaced grid of the exact response locates the local maxima, each of
    which is then refined by a bounded scalar search on the exact response.

    Parameters
    ----------
    plant : Plant
    input, output : str
        Signal names.
    w_min, w_max : float
        Frequency band [rad/s].
    n : int
        Grid points.

    Returns
    -------
    list of (frequency [rad/s], magnitude [dB])
        In increasing frequency. dB are 20 log10 of output units per input unit.
    """
    import scipy.optimize
    import scipy.signal

    if not (0 < w_min < w_max):
        raise ModelError("w_min, w_max", (w_min, w_max), "0 < w_min < w_max")
    w = np.geomspace(w_min, w_max, int(n))
    mag = np.abs(plant.freqresp(input, output, w))
    idx, _ = scipy.signal.find_peaks(mag)
    out = []
    for i in idx:
        lo, hi = w[i - 1], w[i + 1]

        def neg(x: float) -> float:
            return -float(np.abs(plant.freqresp(input, output, [x])[0]))

        res = scipy.optimize.minimize_scalar(neg, bounds=(lo, hi), method="bounded", options={"xatol": 1e-9 * w[i]})
        wp = float(res.x) if -res.fun >= mag[i] else float(w[i])
        out.append((wp, float(20.0 * np.log10(max(-neg(wp), 1e-300)))))
    return out
