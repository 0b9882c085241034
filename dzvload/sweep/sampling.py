"""Sweep designs: full-factorial grids, seeded Monte Carlo and Latin hypercube samples.

The design of a sweep is a table with one row per *sweep point* and one column per swept
path. Rows are numbered 0..N-1 (the global point index); the grid cells are the outer
loop (row-major in the order the parameters are listed, the first grid parameter varying
slowest) and the draws of the sampled parameters the inner loop::

    point = cell * samples + draw

The same draws are used in every grid cell (common random numbers), so differences between
grid cells are not masked by sampling noise.

Reproducibility: a Monte Carlo draw ``j`` is computed from ``(seed, j)`` alone (its own
:class:`numpy.random.SeedSequence` with ``spawn_key=(j,)``), so it does not depend on how
the points are split into chunks or on how many draws are asked for (asking for more draws
appends points). A Latin hypercube design is a joint property of all its draws:
:class:`scipy.stats.qmc.LatinHypercube` seeded with ``seed`` gives the whole ``samples x d``
matrix, so draw ``j`` depends on ``(seed, samples, j)`` — still never on the chunking.

Values are obtained from unit-uniform numbers by the inverse CDF of the parameter's
:mod:`scipy.stats` distribution.
"""

from __future__ import annotations

import itertools

import numpy as np
import pandas as pd

from dzvload.sweepspec import SweepSpec

# Unit-uniform numbers are kept inside the open interval so that ppf stays finite.
_U_LO = 2.0**-53
_U_HI = 1.0 - 2.0**-53


def grid_values(spec: SweepSpec) -> dict[str, np.ndarray]:
    """Values of each grid axis, in the order the parameters are listed.

    Parameters
    ----------
    spec : SweepSpec
        The sweep section.

    Returns
    -------
    dict of str to ndarray
        Path -> 1-D array of values (``values`` as given, or ``numpy.linspace(low, high, num)``).
    """
    out: dict[str, np.ndarray] = {}
    for p in spec.parameters:
        if p.values is not None:
            out[p.path] = np.asarray(p.values, dtype=float)
        elif p.grid is not None:
            out[p.path] = np.linspace(p.grid.low, p.grid.high, p.grid.num)
    return out


def unit_random(seed: int, draws: np.ndarray, d: int) -> np.ndarray:
    """Monte Carlo unit-uniform numbers, draw ``j`` from ``(seed, j)`` only.

    Parameters
    ----------
    seed : int
        Sweep seed (>= 0).
    draws : array of int
        Global draw indices.
    d : int
        Number of sampled parameters.

    Returns
    -------
    ndarray, shape (len(draws), d)
        Numbers in the open interval (0, 1).
    """
    rows = [
        np.random.default_rng(np.random.SeedSequence(entropy=seed, spawn_key=(int(j),))).random(d)
        for j in np.asarray(draws, dtype=np.int64)
    ]
    u = np.array(rows, dtype=float).reshape(len(rows), d)
    return np.clip(u, _U_LO, _U_HI)


def unit_lhs(seed: int, n: int, d: int) -> np.ndarray:
    """Latin hypercube unit numbers from :class:`scipy.stats.qmc.LatinHypercube`.

    Parameters
    ----------
    seed : int
        Sweep seed (>= 0).
    n : int
        Number of draws.
    d : int
        Number of sampled parameters.

    Returns
    -------
    ndarray, shape (n, d)
        One point per stratum in every column, in the open interval (0, 1).
    """
    from scipy.stats import qmc

    rng = np.random.default_rng(seed)
    try:
        engine = qmc.LatinHypercube(d, rng=rng)
    except TypeError:  # scipy < 1.15 names it seed
        engine = qmc.LatinHypercube(d, seed=rng)
    return np.clip(engine.random(n), _U_LO, _U_HI)


def sampled_values(spec: SweepSpec) -> dict[str, np.ndarray]:
    """Values of the sampled parameters for draws ``0..samples-1``.

    Parameters
    ----------
    spec : SweepSpec
        The sweep section.

    Returns
    -------
    dict of str to ndarray
        Path -> array of ``samples`` values (empty when nothing is sampled).
    """
    sampled = [p for p in spec.parameters if p.sampled]
    if not sampled:
        return {}
    n, d = int(spec.samples), len(sampled)
    if spec.method == "random":
        u = unit_random(spec.seed, np.arange(n), d)
    else:
        u = unit_lhs(spec.seed, n, d)
    return {p.path: np.asarray(p.distribution.frozen().ppf(u[:, k]), dtype=float) for k, p in enumerate(sampled)}


def n_points(spec: SweepSpec) -> int:
    """Number of sweep points: product of grid sizes times the number of draws."""
    cells = 1
    for v in grid_values(spec).values():
        cells *= len(v)
    return cells * (int(spec.samples) if any(p.sampled for p in spec.parameters) else 1)


def design(spec: SweepSpec) -> pd.DataFrame:
    """The sweep design table.

    Parameters
    ----------
    spec : SweepSpec
        The sweep section.

    Returns
    -------
    pandas.DataFrame
        Index ``point`` (0..N-1), integer columns ``cell`` and ``draw``, then one float column
        per parameter path in the order listed in the spec. A sweep without parameters has
        one point (the nominal study).
    """
    grids = grid_values(spec)
    draws = sampled_values(spec)
    n_draw = len(next(iter(draws.values()))) if draws else 1
    cells = list(itertools.product(*grids.values())) if grids else [()]
    n = len(cells) * n_draw
    cols: dict[str, np.ndarray] = {
        "cell": np.repeat(np.arange(len(cells), dtype=np.int64), n_draw),
        "draw": np.tile(np.arange(n_draw, dtype=np.int64), len(cells)),
    }
    grid_names = list(grids)
    cell_arr = np.array(cells, dtype=float).reshape(len(cells), len(grid_names))
    for p in spec.parameters:
        if p.path in grids:
            cols[p.path] = np.repeat(cell_arr[:, grid_names.index(p.path)], n_draw)
        else:
            cols[p.path] = np.tile(draws[p.path], len(cells))
    df = pd.DataFrame(cols, index=pd.RangeIndex(n, name="point"))
    return df
