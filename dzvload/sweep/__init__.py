"""Sweeps, robustness studies and shaper tuning over the case matrix.

Modules: :mod:`~dzvload.sweepspec` (the ``sweep`` section of a study),
:mod:`~dzvload.sweep.sampling` (grids, Monte Carlo, Latin hypercube),
:mod:`~dzvload.sweep.paths` (set study fields by path; plant uncertainty by modal
transformation), :mod:`~dzvload.sweep.execute` (chunks through the batched engine, locally
or on Dask), :mod:`~dzvload.sweep.store` (Parquet results, atomic chunks, resume),
:mod:`~dzvload.sweep.robust` (robustness report) and :mod:`~dzvload.sweep.tune` (shaper
tuning). Only the schema is imported here, so that the study schema can import it cheaply.
"""

from dzvload.sweepspec import SweepSpec

__all__ = ["SweepSpec"]
