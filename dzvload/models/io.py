"""Plant files: ``.npz`` (read/write) and MATLAB ``.mat`` (read), with signal-name maps.

File contents (same variable names in both formats)
---------------------------------------------------
``A, B, C, D``
    Real matrices (n x n, n x m, p x n, p x m), continuous time, SI units.
``inputs``, ``outputs``
    Names (string arrays; in MATLAB a cell array of char vectors or a char matrix).
``states`` (optional)
    State names; ``x1 .. xn`` if absent.

A file (``.npz`` or ``.mat``) holds either one plant (variables ``A``, ``B``...) or
several mass cases side by side under a prefix each (``mc1_A``, ``mc1_B``, ...,
``mc2_A``...); an ``.npz`` written by dzvload also holds ``meta_json`` (or
``<prefix>_meta_json``): the plant's meta (SAS gains, 1 g loads, fuel fraction ...).

A signal map ``{user_name: standard_name}`` renames inputs and outputs on reading so
that a user's model speaks dzvload's standard names (``elevator``, ``nz_cg``, ``Mx``...).
Every problem raises :class:`dzvload.errors.ModelError` naming the file and variable.
"""

from __future__ import annotations

import io as _io
import json
import zipfile
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from dzvload.errors import ModelError, shown
from dzvload.models.statespace import Plant

MATRICES = ("A", "B", "C", "D")


def _names(value: Any, where: str) -> list[str]:
    """Names from a numpy string array, a MATLAB cell array or a char matrix."""
    arr = np.asarray(value)
    if arr.dtype.kind in "US":
        # numpy string array, or a MATLAB char matrix (loadmat: one padded row per name)
        return [str(v).strip() for v in arr.reshape(-1)]
    if arr.dtype == object:
        out = []
        for v in arr.reshape(-1):
            inner = np.asarray(v)
            if inner.dtype.kind not in "US":
                raise ModelError(where, f"cell of {inner.dtype}", "text names (cell array of char vectors)")
            out.append("".join(str(x) for x in inner.reshape(-1)).strip())
        return out
    raise ModelError(where, f"array of {arr.dtype}", "text names (string array or cell array of char vectors)")


def _matrix(value: Any, where: str) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ModelError(where, type(value).__name__, "a real numeric matrix") from None
    if arr.ndim == 0:
        arr = arr.reshape(1, 1)
    if arr.ndim == 1:
        arr = arr.reshape(-1, 1)
    if arr.ndim != 2:
        raise ModelError(where, f"shape {arr.shape}", "a 2-D matrix")
    if not np.all(np.isfinite(arr)):
        i, j = np.argwhere(~np.isfinite(arr))[0]
        raise ModelError(f"{where}[{i},{j}]", float(arr[i, j]), "finite entries only")
    return arr


def _plant_from_vars(get, where: str, name: str, signal_map: Mapping[str, str] | None) -> Plant:
    """Build a Plant from a variable getter ``get(var) -> value or None``."""
    mats = {}
    for key in MATRICES:
        v = get(key)
        if v is None:
            raise ModelError(f"{where}:{key}", None, f"variables {', '.join(MATRICES)}, inputs, outputs")
        mats[key] = _matrix(v, f"{where}:{key}")
    n = mats["A"].shape[0]
    for key in ("inputs", "outputs"):
        if get(key) is None:
            raise ModelError(f"{where}:{key}", None, "a list of signal names")
    inputs = _names(get("inputs"), f"{where}:inputs")
    outputs = _names(get("outputs"), f"{where}:outputs")
    st = get("states")
    states = _names(st, f"{where}:states") if st is not None else [f"x{i + 1}" for i in range(n)]
    try:
        plant = Plant(A=mats["A"], B=mats["B"], C=mats["C"], D=mats["D"], inputs=inputs, outputs=outputs,
                      states=states, name=name, meta={"source": where})
    except ModelError as exc:
        raise ModelError(f"{where}:{exc.where.split('.', 1)[-1]}", exc.value, exc.allowed) from None
    if signal_map:
        plant = plant.rename(dict(signal_map), where=f"{where}: signal_map")
    return plant


def _load_npz(p: Path) -> dict[str, Any]:
    try:
        with np.load(p, allow_pickle=False) as data:
            return {k: data[k] for k in data.files}
    except Exception as exc:  # a damaged file fails in many ways inside numpy and zipfile
        raise ModelError(str(p), type(exc).__name__, f"a readable .npz file ({shown(str(exc), 80)})") from None


def _natural(s: str):
    import re

    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", s)]


def _prefixes(names) -> list[str]:
    """``p`` for every ``p_A`` variable name, sorted naturally (``mc2`` before ``mc10``)."""
    return sorted((k[:-2] for k in names if k.endswith("_A") and len(k) > 2), key=_natural)


def npz_prefixes(path: str | Path) -> list[str]:
    """Mass-case prefixes in a ``.npz`` file: ``p`` for every ``p_A`` array."""
    return _prefixes(_load_npz(Path(path)))


def read_npz(path: str | Path, signal_map: Mapping[str, str] | None = None, name: str | None = None,
             prefix: str | None = None) -> Plant:
    """Read a plant from a ``.npz`` file.

    Parameters
    ----------
    path : str or Path
    signal_map : mapping, optional
        ``{name_in_file: standard_name}`` for inputs and outputs.
    name : str, optional
        Plant name (default: the name stored in the file, else the file stem).
    prefix : str, optional
        Variable prefix of the mass case (``"mc1"`` reads ``mc1_A``, ``mc1_B``...);
        ``None`` reads ``A``, ``B``...

    Raises
    ------
    ModelError
        Unreadable file, missing variable or prefix, wrong shape, non-finite entry, bad names.
    """
    p = Path(path)
    files = _load_npz(p)
    pre = f"{prefix}_" if prefix else ""
    if prefix and f"{pre}A" not in files:
        found = _prefixes(files)
        raise ModelError(f"{p}:{pre}A", prefix, "a prefix present in the file: " + (", ".join(found) or "none"))
    stored = files.get(pre + "name")
    label = name or (str(np.asarray(stored).reshape(-1)[0]) if stored is not None else
                     (f"{p.stem}:{prefix}" if prefix else p.stem))
    where = f"{p}:{prefix}" if prefix else str(p)
    plant = _plant_from_vars(lambda k: files.get(pre + k), where, label, signal_map)
    if pre + "meta_json" in files:
        try:
            meta = json.loads(str(np.asarray(files[pre + "meta_json"]).reshape(-1)[0]))
        except ValueError:
            raise ModelError(f"{p}:{pre}meta_json", "text", "valid JSON") from None
        plant = Plant(A=plant.A, B=plant.B, C=plant.C, D=plant.D, inputs=plant.inputs, outputs=plant.outputs,
                      states=plant.states, name=plant.name, meta=dict(meta, source=where))
    return plant


def write_npz(plant: Plant, path: str | Path) -> Path:
    """Write a plant to ``.npz`` (byte-for-byte deterministic: fixed zip timestamps).

    Stores ``A, B, C, D, inputs, outputs, states, name`` and ``meta_json`` (the plant's
    meta as JSON, keys sorted).

    Returns
    -------
    Path
        The written file.
    """
    p = Path(path)
    data = npz_bytes(plant)
    try:
        p.write_bytes(data)
    except OSError as exc:
        raise ModelError(str(p), "write", f"a writable path ({exc.strerror})") from None
    return p


def npz_bytes(plant: Plant) -> bytes:
    """The bytes :func:`write_npz` writes (a plant to cache or compare without a file)."""
    arrays = {
        "A": plant.A, "B": plant.B, "C": plant.C, "D": plant.D,
        "inputs": np.array(plant.inputs, dtype=str), "outputs": np.array(plant.outputs, dtype=str),
        "states": np.array(plant.states, dtype=str), "name": np.array([plant.name], dtype=str),
        "meta_json": np.array([json.dumps(_jsonable(plant.meta), sort_keys=True)], dtype=str),
    }
    out = _io.BytesIO()
    with zipfile.ZipFile(out, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for key, arr in arrays.items():
            buf = _io.BytesIO()
            np.lib.format.write_array(buf, np.ascontiguousarray(arr), allow_pickle=False)
            info = zipfile.ZipInfo(f"{key}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            zf.writestr(info, buf.getvalue())
    return out.getvalue()


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, Mapping):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    return obj


def _loadmat(p: Path) -> dict[str, Any]:
    import scipy.io

    try:
        data = scipy.io.loadmat(p, squeeze_me=False, chars_as_strings=True)
    except NotImplementedError:
        raise ModelError(str(p), "MATLAB v7.3 (HDF5)", "a .mat file saved with -v7 or older (save(..., '-v7'))") from None
    except Exception as exc:  # a damaged file fails in many ways inside scipy.io (IndexError, ...)
        raise ModelError(str(p), type(exc).__name__, f"a readable .mat file ({shown(str(exc), 80)})") from None
    return {k: v for k, v in data.items() if not k.startswith("__")}


def mat_prefixes(path: str | Path) -> list[str]:
    """Mass-case prefixes in a ``.mat`` file: ``p`` for every ``p_A`` variable (sorted naturally)."""
    return _prefixes(_loadmat(Path(path)))


def read_mat(path: str | Path, prefix: str | None = None, signal_map: Mapping[str, str] | None = None,
             name: str | None = None) -> Plant:
    """Read one plant from a MATLAB ``.mat`` file (scipy.io.loadmat, v4-v7).

    Parameters
    ----------
    path : str or Path
    prefix : str, optional
        Variable prefix of the mass case (``"mc1"`` reads ``mc1_A``, ``mc1_B``...);
        ``None`` reads ``A``, ``B``...
    signal_map : mapping, optional
        ``{name_in_file: standard_name}``.
    name : str, optional
        Plant name (default: file stem, plus ``:prefix``).
    """
    p = Path(path)
    data = _loadmat(p)
    pre = f"{prefix}_" if prefix else ""
    if prefix and f"{pre}A" not in data:
        found = _prefixes(data)
        raise ModelError(f"{p}:{pre}A", prefix, "a prefix present in the file: " + (", ".join(found) or "none"))
    label = name or (f"{p.stem}:{prefix}" if prefix else p.stem)
    return _plant_from_vars(lambda k: data.get(pre + k), str(p) if not prefix else f"{p}:{prefix}", label, signal_map)


def read_plant(path: str | Path, signal_map: Mapping[str, str] | None = None, prefix: str | None = None) -> Plant:
    """Read a plant from ``.npz`` or ``.mat`` by file suffix (``prefix`` selects a mass case)."""
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix == ".npz":
        return read_npz(p, signal_map, prefix=prefix)
    if suffix == ".mat":
        return read_mat(p, prefix, signal_map)
    raise ModelError(str(p), suffix or "(none)", "a .npz or .mat file")


def plant_prefixes(path: str | Path) -> list[str]:
    """Mass-case prefixes of a ``.npz`` or ``.mat`` file (empty: one unprefixed plant)."""
    p = Path(path)
    return npz_prefixes(p) if p.suffix.lower() == ".npz" else mat_prefixes(p)


def read_mass_cases(paths: Sequence[str | Path] | str | Path, signal_map: Mapping[str, str] | None = None,
                    prefixes: Sequence[str] | None = None) -> list[Plant]:
    """Plants for several mass cases: one file each, or one ``.mat`` with a prefix each.

    Parameters
    ----------
    paths : path or sequence of paths
        Several files (one plant each), or a single ``.npz`` or ``.mat`` file.
    signal_map : mapping, optional
    prefixes : sequence of str, optional
        For a single file: the prefixes to read (default: every ``*_A`` prefix, or the
        unprefixed plant if there is none).
    """
    if isinstance(paths, (str, Path)):
        p = Path(paths)
        pre = list(prefixes) if prefixes is not None else plant_prefixes(p)
        if not pre:
            return [read_plant(p, signal_map)]
        return [read_plant(p, signal_map, x) for x in pre]
    if prefixes is not None:
        raise ModelError("prefixes", list(prefixes), "prefixes only with a single file")
    return [read_plant(p, signal_map) for p in paths]
