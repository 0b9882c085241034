"""Swept quantities by path: study fields, and plant uncertainty by modal transformation.

Study fields
------------
Any numeric field of a study is named by its YAML path: ``controllers[3].omega``,
``maneuver.amplitude_deg``, ``actuator.rate_limit_deg_s``. A list element is selected by
its 0-based index (``controllers[3]``) or by its name (``controllers[DZV]``: the element's
``label``, ``name`` or ``id``, e.g. a controller's label or a mass case's id). A sweep
point is applied to the study's plain data (``model_dump``) and the result validated again
by the study schema, so every constraint of the schema (ranges, units) holds at every
sweep point and a violation names the path.

Plant uncertainty (``plant.`` paths)
------------------------------------
``plant.modes[k].omega_scale``, ``plant.modes[k].zeta_scale``
    Scale the natural frequency / damping ratio of elastic mode ``k`` (0-based, in order
    of increasing natural frequency; ``[*]`` scales every elastic mode) of every mass
    case's open-loop plant.
``plant.input_gain[NAME]``, ``plant.output_gain[NAME]``
    Gain error of an input (multiplies its column of ``B`` and ``D``) or of an output
    (multiplies its row of ``C`` and ``D``), e.g. elevator effectiveness or a sensor gain.

The modes are changed by a modal transformation of the elastic part of ``A``. With the
eigen-decomposition ``A = V diag(lambda) V^-1`` of the coupled aircraft, the elastic modes
are the ``n_e / 2`` oscillatory pairs (``n_e`` elastic states: a modal displacement and a
velocity per mode) whose eigenvectors carry the largest share of their energy in the
elastic states (participation ``|v_elastic|^2 / |v|^2``), numbered by increasing natural
frequency. A pair ``lambda = omega (-zeta +- j sqrt(1 - zeta^2))`` is moved to ``lambda' =
omega' (-zeta' +- j sqrt(1 - zeta'^2))`` with ``omega' = s_omega omega`` and ``zeta' =
s_zeta zeta``, keeping its eigenvectors (mode shapes, hence the residues ``C v w^T B`` of
every input-output pair) and every other eigenvalue (rigid body, aerodynamic lag states,
unscaled modes)::

    A' = A + V diag(lambda' - lambda) V^-1        (only the moved pairs are non-zero)

So a frequency error of mode k is exactly a shift of that coupled aircraft mode, the one a
shaper is tuned to. The transfer functions change only through the moved poles: each
moved mode keeps its residue (its static contribution ``-r / lambda`` changes with it).
The participation depends on the state scaling; the selection is checked to give the
surrogate's three wing modes in every mass case (tests).
Adding the change rather than rebuilding ``V diag(lambda') V^-1`` keeps an unperturbed plant
exactly equal to the nominal one. ``B``, ``C``, ``D`` are not changed by a mode scale.
"""

from __future__ import annotations

import copy
import re
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np

from dzvload.errors import InputError, ModelError
from dzvload.models.statespace import LIGHT_ZETA

#: Keys that name a list element, tried in this order (controllers have a label, mass cases an id).
_NAME_KEYS = ("label", "name", "id")
_TOKEN = re.compile(r"\.?([A-Za-z_]\w*)|\[([^\[\]]+)\]")


def parse_path(path: str) -> list[str | int]:
    """Split a path into keys (str), indices (int) and selectors (``"[name]"``, ``"[*]"``).

    Parameters
    ----------
    path : str
        E.g. ``controllers[3].omega`` or ``controllers[DZV].zeta``.

    Returns
    -------
    list
        ``["controllers", 3, "omega"]``; a bracketed non-integer is kept as ``"[DZV]"``.
    """
    out: list[str | int] = []
    pos = 0
    for m in _TOKEN.finditer(path):
        if m.start() != pos:
            break
        pos = m.end()
        if m.group(1) is not None:
            out.append(m.group(1))
        else:
            inner = m.group(2)
            out.append(int(inner) if inner.isdigit() else f"[{inner}]")
    if pos != len(path) or not out or not isinstance(out[0], str) or out[0].startswith("["):
        raise InputError(path, None, "a field path like controllers[3].omega")
    return out


def select(items: list, token: str | int, where: str) -> int:
    """Index of the list element named by *token* (an int or ``"[name]"``)."""
    if isinstance(token, int):
        if not 0 <= token < len(items):
            raise InputError(where, token, f"an index from 0 to {len(items) - 1}")
        return token
    key = token[1:-1]

    def name_of(it: Any) -> str | None:
        if not isinstance(it, Mapping):
            return None
        for k in _NAME_KEYS:
            if it.get(k) is not None:
                return str(it[k])
        return None

    names = [name_of(it) for it in items]
    hits = [i for i, n in enumerate(names) if n == key]
    if len(hits) != 1:
        raise InputError(where, key, f"one of the names {[n for n in names if n is not None]}" if not hits else "a unique name")
    return hits[0]


def set_path(data: Any, path: str, value: float) -> Any:
    """Return a deep copy of *data* (nested dicts/lists) with the field at *path* set.

    Parameters
    ----------
    data : dict
        Plain study data (``Study.model_dump()``).
    path : str
        Field path; the field must exist and hold a number (or be ``None``), except a key of
        a ``params`` mapping (shaper/filter design parameters), which may be added.
    value : float
        New value, in the unit of the field (degrees for ``*_deg``).

    Returns
    -------
    dict
        The modified copy.
    """
    tokens = parse_path(path)
    out = copy.deepcopy(data)
    node = out
    for k, tok in enumerate(tokens):
        last = k == len(tokens) - 1
        if isinstance(node, list):
            key = select(node, tok, path)
        elif isinstance(node, Mapping) and isinstance(tok, str) and not tok.startswith("["):
            if tok not in node and not (k == len(tokens) - 1 and k > 0 and tokens[k - 1] == "params"):
                raise InputError(path, None, f"a field of the study; {'.'.join(map(str, tokens[:k])) or 'the study'} has {sorted(node)}")
            key = tok
        else:
            raise InputError(path, None, "a path through fields and list elements of the study")
        if last:
            old = node.get(key) if isinstance(node, Mapping) else node[key]
            if isinstance(old, bool) or not (old is None or isinstance(old, (int, float))):
                raise InputError(path, old, "a numeric field")
            node[key] = int(value) if isinstance(old, int) and float(value).is_integer() else float(value)
        else:
            node = node[key]
    return out


def is_plant_path(path: str) -> bool:
    """True for a plant-uncertainty path (``plant.``...)."""
    return path.startswith("plant.")


def apply_study_values(study: Any, values: Mapping[str, float]) -> Any:
    """The study with its fields at the given paths set, validated again by its schema.

    Parameters
    ----------
    study : pydantic.BaseModel
        A validated study.
    values : mapping of str to float
        Path -> value (plant paths are ignored here).

    Returns
    -------
    pydantic.BaseModel
        A new study of the same type (the same object when nothing is set).
    """
    from pydantic import ValidationError

    items = [(p, v) for p, v in values.items() if not is_plant_path(p)]
    if not items:
        return study
    data = study.model_dump(mode="json", by_alias=True)
    for p, v in items:
        data = set_path(data, p, v)
    try:
        return type(study).model_validate(data)
    except ValidationError as exc:
        from dzvload.validation import error_from_validation

        err = error_from_validation(exc, data, type(study))
        raise InputError(err.where, err.value, err.allowed, message=f"{err.message} (at sweep point {dict(items)})") from None


# ----------------------------------------------------------------------------- plant


@dataclass(frozen=True)
class PlantPerturbation:
    """Uncertainty applied to every mass case's open-loop plant at one sweep point.

    Attributes
    ----------
    omega_scale, zeta_scale : dict of int to float
        Elastic mode index (0-based, by increasing natural frequency; -1 means every mode)
        -> scale of its natural frequency / damping ratio (dimensionless).
    input_gain, output_gain : dict of str to float
        Input / output name -> gain factor (dimensionless).
    """

    omega_scale: dict[int, float] = field(default_factory=dict)
    zeta_scale: dict[int, float] = field(default_factory=dict)
    input_gain: dict[str, float] = field(default_factory=dict)
    output_gain: dict[str, float] = field(default_factory=dict)

    @property
    def is_identity(self) -> bool:
        """True when nothing is changed (all factors 1)."""
        return all(v == 1.0 for d in (self.omega_scale, self.zeta_scale, self.input_gain, self.output_gain) for v in d.values())


_PLANT_RE = re.compile(
    r"^plant\.(?:modes\[(?P<mode>\d+|\*)\]\.(?P<what>omega_scale|zeta_scale)|(?P<gain>input_gain|output_gain)\[(?P<name>[^\[\]]+)\])$"
)


def plant_perturbation(values: Mapping[str, float]) -> PlantPerturbation:
    """Collect the ``plant.`` entries of a sweep point into a :class:`PlantPerturbation`.

    Parameters
    ----------
    values : mapping of str to float
        Path -> value for one sweep point (study paths are ignored).

    Returns
    -------
    PlantPerturbation
    """
    om: dict[int, float] = {}
    ze: dict[int, float] = {}
    ig: dict[str, float] = {}
    og: dict[str, float] = {}
    for path, v in values.items():
        if not is_plant_path(path):
            continue
        m = _PLANT_RE.match(path)
        if m is None:
            raise InputError(
                path, None, "plant.modes[K].omega_scale, plant.modes[K].zeta_scale (K = 0, 1, ... or *), plant.input_gain[NAME], plant.output_gain[NAME]"
            )
        v = float(v)
        if not np.isfinite(v) or (m.group("what") and v <= 0.0):
            raise InputError(path, v, "a finite value > 0")
        if m.group("what"):
            k = -1 if m.group("mode") == "*" else int(m.group("mode"))
            (om if m.group("what") == "omega_scale" else ze)[k] = v
        else:
            (ig if m.group("gain") == "input_gain" else og)[m.group("name")] = v
    return PlantPerturbation(om, ze, ig, og)


@dataclass(frozen=True)
class ElasticMode:
    """One elastic mode: an eigenvalue pair of ``A`` and where it sits in ``eig(A)``."""

    omega: float  # natural frequency [rad/s]
    zeta: float  # damping ratio [-]
    index: int  # position of the eigenvalue with positive imaginary part
    conj_index: int  # position of its conjugate


def _pairs(w: np.ndarray) -> list[ElasticMode]:
    """Complex-conjugate pairs of eigenvalues *w*, by increasing natural frequency."""
    modes = []
    used: set[int] = set()
    for i in np.argsort(np.abs(w), kind="stable"):
        i = int(i)
        if w[i].imag <= 0.0 or i in used:
            continue
        cand = [j for j in range(len(w)) if j != i and j not in used and w[j].imag < 0.0]
        j = min(cand, key=lambda jj: abs(w[jj] - np.conj(w[i])))
        used.update((i, j))
        om = float(np.abs(w[i]))
        modes.append(ElasticMode(omega=om, zeta=float(-w[i].real / om), index=i, conj_index=int(j)))
    return modes


def elastic_modes(a: np.ndarray, elastic: np.ndarray, w: np.ndarray | None = None, v: np.ndarray | None = None) -> list[ElasticMode]:
    """Elastic modes of ``A``: its lightly damped pairs that are not flight-mechanics modes.

    The flight-mechanics pairs are those of the rigid states with the elastic ones
    residualised (``A_rr - A_re A_ee^-1 A_er``, the quasi-static elastic correction); the pair
    of ``A`` nearest to each of them is left out, whatever the scaling of the states (a
    balanced plant's states carry no physical scale). Of the others, the pairs with damping
    ratio below :data:`dzvload.models.statespace.LIGHT_ZETA` (not the heavily damped pairs of
    the aerodynamic lags) and, when there are more than ``n_e / 2`` for ``n_e`` elastic states,
    those with the largest elastic participation ``|v_elastic|^2 / |v|^2``.

    Parameters
    ----------
    a : ndarray, shape (n, n)
        State matrix [1/s].
    elastic : ndarray of bool, shape (n,)
        True for the elastic states (modal displacements and velocities).
    w, v : ndarray, optional
        ``numpy.linalg.eig(a)``, if already computed.

    Returns
    -------
    list of ElasticMode
        By increasing natural frequency; indices refer to ``eig(a)``.
    """
    a = np.asarray(a, dtype=float)
    if w is None or v is None:
        w, v = np.linalg.eig(a)
    elastic = np.asarray(elastic, dtype=bool)
    part = np.sum(np.abs(v[elastic, :]) ** 2, axis=0) / np.sum(np.abs(v) ** 2, axis=0)
    pairs = _pairs(w)
    rigid = ~elastic
    if rigid.any() and elastic.any():
        a_ee = a[np.ix_(elastic, elastic)]
        try:
            a_r = a[np.ix_(rigid, rigid)] - a[np.ix_(rigid, elastic)] @ np.linalg.solve(a_ee, a[np.ix_(elastic, rigid)])
        except np.linalg.LinAlgError:
            a_r = None
        if a_r is not None:
            for lam in np.linalg.eigvals(a_r):
                if lam.imag > 0.0 and pairs:
                    nearest = min(pairs, key=lambda m: abs(w[m.index] - lam))
                    pairs.remove(nearest)
    pairs = [m for m in pairs if m.zeta < LIGHT_ZETA]
    n_modes = int(elastic.sum()) // 2
    chosen = sorted(pairs, key=lambda m: (-part[m.index], m.index))[:n_modes]
    return sorted(chosen, key=lambda m: (m.omega, m.index))


def scale_modes(
    a: np.ndarray, elastic: np.ndarray, omega_scale: Mapping[int, float], zeta_scale: Mapping[int, float], where: str = "plant.modes"
) -> np.ndarray:
    """``A`` with elastic modes moved by the modal transformation of the module docstring.

    Parameters
    ----------
    a : ndarray, shape (n, n)
        State matrix [1/s].
    elastic : ndarray of bool, shape (n,)
        Elastic states.
    omega_scale, zeta_scale : mapping of int to float
        Mode index (0-based by frequency; -1: every mode) -> factor on omega / zeta.
    where : str
        Path named in errors.

    Returns
    -------
    ndarray, shape (n, n)
        The perturbed real state matrix; *a* itself when every factor is 1.
    """
    if all(s == 1.0 for s in list(omega_scale.values()) + list(zeta_scale.values())):
        return a
    a = np.asarray(a, dtype=float)
    w, v = np.linalg.eig(a)
    modes = elastic_modes(a, elastic, w, v)
    for k in list(omega_scale) + list(zeta_scale):
        if k >= len(modes):
            raise ModelError(f"{where}[{k}]", k, f"a mode index below {len(modes)} (the plant has {len(modes)} elastic modes)")
    dl = np.zeros(len(w), dtype=complex)
    for k, m in enumerate(modes):
        so = omega_scale.get(k, omega_scale.get(-1, 1.0))
        sz = zeta_scale.get(k, zeta_scale.get(-1, 1.0))
        if so == 1.0 and sz == 1.0:
            continue
        om, ze = so * m.omega, sz * m.zeta
        if not -1.0 < ze < 1.0:
            raise ModelError(f"{where}[{k}].zeta_scale", sz, f"a scale keeping the damping ratio below 1 (nominal zeta = {m.zeta:.4g})")
        new = om * complex(-ze, np.sqrt(1.0 - ze * ze))
        dl[m.index] = new - w[m.index]
        dl[m.conj_index] = np.conj(new) - w[m.conj_index]
    cond = float(np.linalg.cond(v))
    if cond > 1e10:
        raise ModelError(where, cond, "a plant with independent eigenvectors (condition number of V below 1e10)")
    return a + ((v * dl) @ np.linalg.inv(v)).real


def apply_gains(
    b: np.ndarray, c: np.ndarray, d: np.ndarray, inputs: Sequence[str], outputs: Sequence[str], input_gain: Mapping[str, float], output_gain: Mapping[str, float]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Input and output gain errors: scale columns of ``B``, ``D`` and rows of ``C``, ``D``.

    Parameters
    ----------
    b, c, d : ndarray
        Input, output and feed-through matrices.
    inputs, outputs : sequence of str
        Names of the plant's inputs and outputs.
    input_gain, output_gain : mapping of str to float
        Name -> factor.

    Returns
    -------
    (B, C, D) : tuple of ndarray
        Scaled copies (the same arrays when nothing is scaled).
    """
    if not input_gain and not output_gain:
        return b, c, d
    b, c, d = np.array(b, dtype=float), np.array(c, dtype=float), np.array(d, dtype=float)
    for name, g in input_gain.items():
        if name not in inputs:
            raise ModelError(f"plant.input_gain[{name}]", name, f"one of the inputs {list(inputs)}")
        j = list(inputs).index(name)
        b[:, j] *= g
        d[:, j] *= g
    for name, g in output_gain.items():
        if name not in outputs:
            raise ModelError(f"plant.output_gain[{name}]", name, f"one of the outputs {list(outputs)}")
        i = list(outputs).index(name)
        c[i, :] *= g
        d[i, :] *= g
    return b, c, d
