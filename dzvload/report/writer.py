"""Byte-reproducible writers of results files (``.npz`` with fixed zip dates, JSON with a fixed layout).

The directory they go into is built and swapped into place by :func:`dzvload.outputs.commit`.
"""

from __future__ import annotations

import io
import json
import zipfile
from pathlib import Path
from typing import Mapping

import numpy as np

_ZIP_DATE = (1980, 1, 1, 0, 0, 0)


def write_npz(path: Path, arrays: Mapping[str, np.ndarray]) -> None:
    """An uncompressed ``.npz`` readable by :func:`numpy.load`, byte-reproducible.

    :func:`numpy.savez` stamps each member with the current time; here every member has
    a fixed date, so the same arrays give the same bytes.
    """
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_STORED, allowZip64=True) as zf:
        for key, value in arrays.items():
            buf = io.BytesIO()
            np.lib.format.write_array(buf, np.ascontiguousarray(value), allow_pickle=False)
            info = zipfile.ZipInfo(f"{key}.npy", date_time=_ZIP_DATE)
            info.compress_type = zipfile.ZIP_STORED
            info.external_attr = 0o644 << 16
            zf.writestr(info, buf.getvalue())


def dump_json(path: Path, obj) -> None:
    """Write JSON with a fixed layout (2-space indent, key order as given, trailing newline)."""
    path.write_text(json.dumps(obj, indent=2, ensure_ascii=False) + "\n", encoding="utf-8")
