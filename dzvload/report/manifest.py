"""``manifest.json`` (deterministic) and ``timings.json`` (wall-clock, not reproducible).

The manifest records what produced a results directory: the dzvload version, the
versions of Python and of the numerical libraries, the SHA-256 of the study file and of
every input file it read (aircraft configuration or model files, CSV signals), the case
matrix size, and the SHA-256 of every other file of the directory. It holds nothing that
changes from one run to the next, so the same study in the same environment gives the
same bytes. Wall-clock timings go to the separate ``timings.json``, the only file of a
results directory that differs between two runs of the same study (plus figures, if
the plotting helper's output is not byte-stable).
"""

from __future__ import annotations

import json
import platform
from typing import Any, Mapping, Sequence

LIBRARIES = ("numpy", "scipy", "numba", "control", "pydantic", "pandas", "pyyaml", "tabulate", "rainflow", "typer", "rich")
MANIFEST = "manifest.json"
TIMINGS = "timings.json"
#: Files of a results directory that are not byte-reproducible.
NOT_REPRODUCIBLE = (TIMINGS,)


def library_versions() -> dict[str, str]:
    """Installed versions of Python and of :data:`LIBRARIES` ("not installed" when absent)."""
    from importlib.metadata import PackageNotFoundError, version

    from dzvload import __version__

    out = {"dzvload": __version__, "python": platform.python_version()}
    for name in LIBRARIES:
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = "not installed"
    return out


def dump_json(obj: Any) -> str:
    """Deterministic JSON text (sorted keys only where a dict's order is not meaningful: none here)."""
    return json.dumps(obj, indent=2, ensure_ascii=False, allow_nan=True) + "\n"


def build_manifest(
    study_name: str,
    study_file: str,
    study_sha256: str,
    inputs: Sequence[Mapping[str, str]],
    cases: Mapping[str, Any],
    files: Mapping[str, str],
) -> dict:
    """The manifest as a dict (see the module docstring).

    Parameters
    ----------
    study_name : str
        Name of the study.
    study_file : str
        File name of the study (no directory, so that the bytes do not depend on where
        the study lives).
    study_sha256 : str
        Digest of the study file's bytes.
    inputs : sequence of mapping
        ``{"role": <yaml path>, "path": <as written in the study>, "sha256": ...}``.
    cases : mapping
        Case-matrix counts (mass cases, controllers, cases, steps).
    files : mapping
        ``{file name: sha256}`` of the other files of the results directory.
    """
    return {
        "tool": "dzvload",
        "versions": library_versions(),
        "study": {"name": study_name, "file": study_file, "sha256": study_sha256},
        "inputs": [dict(i) for i in inputs],
        "cases": dict(cases),
        "files": dict(sorted(files.items())),
        "timings": f"see {TIMINGS} (kept out of this file so that it is reproducible)",
    }
