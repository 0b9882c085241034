"""A results directory read back (``timeseries.npz``, ``metrics.csv``, the study and manifest): :class:`Results`."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

import numpy as np

from dzvload.errors import InputError


@dataclass
class Results:
    """The content of a results directory that the figures and the report read.

    Attributes
    ----------
    root : Path
        The results directory.
    time : numpy.ndarray, shape (n,)
        Time grid [s].
    signals : dict
        ``{(mass_case, controller): {signal: array (n,)}}`` in SI units.
    mass_cases, controllers : list of str
        In the order of ``timeseries.npz``.
    resolved : dict
        ``study_resolved.json`` ({} if absent).
    """

    root: Path
    time: np.ndarray
    signals: dict[tuple[str, str], dict[str, np.ndarray]]
    mass_cases: list[str]
    controllers: list[str]
    resolved: dict = field(default_factory=dict)

    def signal(self, mass_case: str, controller: str, name: str) -> np.ndarray | None:
        """One time history [SI], or None when it was not recorded."""
        return self.signals.get((mass_case, controller), {}).get(name)


def read_json(path: Path) -> dict:
    if not path.is_file():
        return {}
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise InputError("RESULTS_DIR", str(path), f"readable JSON ({exc})") from None


def load_results(results_dir: str | Path, timeseries: Mapping[str, np.ndarray] | None = None) -> Results:
    """Read the time histories and JSON files of a results directory.

    Parameters
    ----------
    results_dir : str or Path
        Directory written by ``dzvload run`` (or its temporary directory).
    timeseries : mapping, optional
        The arrays just written to its ``timeseries.npz``, in the order written (the run
        passes them to save reading the file back); default: read the file.

    Returns
    -------
    Results

    Raises
    ------
    InputError
        The directory does not exist or has no readable ``timeseries.npz``.
    """
    from dzvload.handling import signals_from_timeseries

    root = Path(results_dir)
    allowed = "a results directory written by `dzvload run` (with timeseries.npz)"
    if not root.is_dir():
        raise InputError("RESULTS_DIR", str(root), allowed)
    ts = root / "timeseries.npz"
    if not ts.is_file():
        raise InputError("RESULTS_DIR", str(root), allowed)
    if timeseries is not None:
        arrays = dict(timeseries)
    else:
        try:
            with np.load(ts, allow_pickle=False) as npz:
                arrays = {k: np.asarray(npz[k]) for k in npz.files}
        except (OSError, ValueError) as exc:
            raise InputError("RESULTS_DIR", str(ts), f"a readable timeseries.npz ({exc})") from None
    time, signals = signals_from_timeseries(arrays)
    mass_cases: list[str] = []
    controllers: list[str] = []
    for mc, ctrl in signals:
        if mc not in mass_cases:
            mass_cases.append(mc)
        if ctrl not in controllers:
            controllers.append(ctrl)
    return Results(
        root=root,
        time=time,
        signals=signals,
        mass_cases=mass_cases,
        controllers=controllers,
        resolved=read_json(root / "study_resolved.json"),
    )
