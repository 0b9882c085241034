"""Sweep results on disk: a Parquet dataset partitioned by chunk, written atomically.

Layout of an output directory::

    OUT/sweep.json                 manifest: what was swept and how it is chunked
    OUT/design.parquet             the design table (one row per sweep point)
    OUT/results/chunk-000000.parquet
    OUT/results/chunk-000001.parquet ...

Each chunk file holds one row per case and metric: ``point`` (global sweep point index),
``mass_case``, ``controller``, ``signal``, ``metric``, ``value``, ``unit``, then the value of
every swept path at that point (one float column per path, named by the path). Rows are in
point order, then in the runner's order. ``pandas.read_parquet(OUT / "results")`` and
``dask.dataframe.read_parquet(OUT / "results")`` read the whole dataset.

Atomicity and resume: a chunk is written to a hidden temporary file in ``results/``
(``.chunk-000007.*.tmp``, ignored by pyarrow, pandas and Dask), flushed to disk, then renamed
onto its final name with :func:`os.replace`. A file named ``chunk-NNNNNN.parquet`` is
therefore always complete; a run that dies leaves at most a temporary file, which the next
run deletes. On resume the chunks present (and readable) are not recomputed.

Determinism: a chunk file is a pure function of its rows (explicit Arrow schema, no pandas
metadata, no timestamps), so the same sweep gives the same bytes whatever executor, number of
workers or order of completion. :func:`digest` hashes the rows of the whole dataset in point
order, so it does not depend on the chunk size either.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import tempfile
from pathlib import Path
from typing import Any, Iterable, Mapping

from dzvload.errors import check_interrupted

FORMAT = "dzvload-sweep/1"
RESULTS = "results"
MANIFEST = "sweep.json"
DESIGN = "design.parquet"
_CHUNK_RE = re.compile(r"^chunk-(\d{6})\.parquet$")
_BASE_COLUMNS = ("point", "mass_case", "controller", "signal", "metric", "value", "unit")


def chunk_name(chunk: int) -> str:
    """File name of chunk *chunk* (``chunk-000042.parquet``)."""
    return f"chunk-{chunk:06d}.parquet"


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:  # pragma: no cover - platforms without directory fds
        return
    try:
        os.fsync(fd)
    except OSError:  # pragma: no cover
        pass
    finally:
        os.close(fd)


def atomic_write_bytes(path: Path, data: bytes) -> None:
    """Write *data* to *path* through a hidden temporary file and :func:`os.replace`.

    Parameters
    ----------
    path : pathlib.Path
        Final file name; its directory must exist.
    data : bytes
        Content.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    _fsync_dir(path.parent)


def table_bytes(table: Any) -> bytes:
    """Serialise a :class:`pyarrow.Table` as Parquet bytes (zstd, statistics on, no metadata)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    sink = pa.BufferOutputStream()
    pq.write_table(table.replace_schema_metadata(None), sink, compression="zstd", write_statistics=True)
    return sink.getvalue().to_pybytes()


def rows_table(rows: Mapping[str, Any], param_paths: Iterable[str]) -> Any:
    """Build a chunk table with the fixed column order and types.

    Parameters
    ----------
    rows : mapping of str to sequence
        Columns ``point`` (int), ``mass_case``, ``controller``, ``signal``, ``metric``,
        ``unit`` (str), ``value`` (float) and one float column per swept path.
    param_paths : iterable of str
        Swept paths, in spec order.

    Returns
    -------
    pyarrow.Table
    """
    import pyarrow as pa

    fields = [
        pa.field("point", pa.int64()),
        pa.field("mass_case", pa.string()),
        pa.field("controller", pa.string()),
        pa.field("signal", pa.string()),
        pa.field("metric", pa.string()),
        pa.field("value", pa.float64()),
        pa.field("unit", pa.string()),
    ] + [pa.field(p, pa.float64()) for p in param_paths]
    schema = pa.schema(fields)
    cols = []
    for f in schema:
        vals = rows[f.name]
        if pa.types.is_string(f.type):
            vals = [str(v) for v in vals]
        cols.append(pa.array(vals, type=f.type))
    return pa.Table.from_arrays(cols, schema=schema)


class ResultStore:
    """An output directory of a sweep.

    Parameters
    ----------
    root : str or pathlib.Path
        Output directory (created if missing).
    """

    def __init__(self, root: str | os.PathLike):
        self.root = Path(root)
        self.results = self.root / RESULTS

    # ------------------------------------------------------------------ manifest
    def read_manifest(self) -> dict | None:
        """The manifest, or None for a directory without one."""
        p = self.root / MANIFEST
        if not p.exists():
            return None
        return json.loads(p.read_text(encoding="utf-8"))

    def open(self, manifest: dict, design: Any, overwrite: bool = False) -> dict:
        """Prepare the directory for a run of the sweep described by *manifest*.

        A new directory gets the manifest and the design table. An existing one must hold the
        same sweep (same ``key``): its manifest is kept and the run resumes. Stale temporary
        files of an interrupted run are deleted.

        Parameters
        ----------
        manifest : dict
            JSON-serialisable description; ``manifest["key"]`` identifies the sweep (study,
            sweep spec and chunking).
        design : pandas.DataFrame
            Design table (index ``point``).
        overwrite : bool
            Replace a directory that holds anything else (another sweep, a run result, files
            dzvload did not write) instead of refusing (:mod:`dzvload.outputs`).

        Returns
        -------
        dict
            The manifest in force.
        """
        from dzvload import outputs
        from dzvload.errors import InputError

        state = outputs.check(self.root, "sweep", overwrite)  # the ownership rule of dzvload.outputs
        old = self.read_manifest() if state == "sweep" else None
        if state not in ("missing", "empty") and (state != "sweep" or outputs.describe(self.root)[1]):
            outputs.clear(self.root)  # --overwrite of another kind of result or foreign content
            old = None
        if old is not None and old.get("key") != manifest["key"]:
            if not overwrite:
                raise InputError(
                    "--output", str(self.root), "",
                    message=f"--output: {str(self.root)!r} holds another sweep (another study, sweep or chunking) - "
                            "a new or empty directory, or the same sweep to resume it (--overwrite replaces it)",
                )
            outputs.clear(self.root)
            old = None
        self.results.mkdir(parents=True, exist_ok=True)
        for tmp in self.results.glob(".chunk-*.tmp"):
            tmp.unlink(missing_ok=True)
        if old is not None:
            return old
        import pyarrow as pa

        atomic_write_bytes(self.root / DESIGN, table_bytes(pa.Table.from_pandas(design.reset_index(), preserve_index=False)))
        atomic_write_bytes(self.root / MANIFEST, (json.dumps(manifest, indent=2, sort_keys=True) + "\n").encode())
        return manifest

    # ------------------------------------------------------------------ chunks
    def chunk_path(self, chunk: int) -> Path:
        """Final path of chunk *chunk*."""
        return self.results / chunk_name(chunk)

    def completed(self, n_chunks: int | None = None) -> set[int]:
        """Chunks whose file exists and has a readable Parquet footer.

        An unreadable file (which :meth:`write_chunk` never leaves behind, but a damaged disk
        might) is deleted, so that the chunk is computed again.
        """
        import pyarrow.parquet as pq

        done: set[int] = set()
        if not self.results.exists():
            return done
        for p in self.results.iterdir():
            m = _CHUNK_RE.match(p.name)
            if not m:
                continue
            k = int(m.group(1))
            if n_chunks is not None and k >= n_chunks:
                continue
            try:
                pq.read_metadata(p)
            except Exception:
                p.unlink(missing_ok=True)
                continue
            done.add(k)
        return done

    def write_chunk(self, chunk: int, table: Any) -> Path:
        """Write one chunk atomically (temporary file, fsync, :func:`os.replace`)."""
        path = self.chunk_path(chunk)
        atomic_write_bytes(path, table_bytes(table))
        check_interrupted()  # a signal whose exception Python dropped: stop, this chunk kept
        return path

    # ------------------------------------------------------------------ reading
    def load(self) -> Any:
        """The whole dataset as a pandas DataFrame, rows in point order."""
        import pandas as pd
        import pyarrow.parquet as pq

        files = sorted(p for p in self.results.glob("chunk-*.parquet") if _CHUNK_RE.match(p.name))
        if not files:
            return pd.DataFrame(columns=list(_BASE_COLUMNS))
        tables = [pq.read_table(p) for p in files]
        import pyarrow as pa

        return pa.concat_tables(tables).to_pandas()

    def design(self) -> Any:
        """The design table (index ``point``)."""
        import pandas as pd

        return pd.read_parquet(self.root / DESIGN).set_index("point")


def digest(df: Any) -> str:
    """SHA-256 of the rows of a result table, independent of how it was chunked.

    Parameters
    ----------
    df : pandas.DataFrame
        Result rows (as :meth:`ResultStore.load` returns them).

    Returns
    -------
    str
        Hex digest of pandas' row hashes (fixed key) in row order.
    """
    import pandas as pd

    h = pd.util.hash_pandas_object(df.reset_index(drop=True), index=False).to_numpy()
    return hashlib.sha256(h.tobytes()).hexdigest()
