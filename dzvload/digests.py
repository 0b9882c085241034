"""SHA-256 digests of files and bytes (the manifest's input and output records) and of dzvload itself."""

from __future__ import annotations

import hashlib
from pathlib import Path


def sha256_file(path: Path) -> str:
    """SHA-256 hex digest of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def sha256_bytes(data: bytes) -> str:
    """SHA-256 hex digest of bytes."""
    return hashlib.sha256(data).hexdigest()


_CODE_DIGEST: list[str] = []


def code_digest() -> str:
    """SHA-256 of dzvload's own source and data files (part of a sweep's and a cached plant's key).

    A resumed sweep must compute its missing chunks with the code that computed the others,
    and a cached plant is only reused by the code that built it.
    """
    if not _CODE_DIGEST:
        import dzvload

        root = Path(dzvload.__file__).resolve().parent
        h = hashlib.sha256()
        files = sorted(p for p in root.rglob("*") if p.is_file() and "__pycache__" not in p.parts
                       and p.suffix not in (".pyc", ".nbi", ".nbc"))
        for p in files:
            h.update(p.relative_to(root).as_posix().encode() + b"\0")
            h.update(p.read_bytes())
        _CODE_DIGEST.append(h.hexdigest())
    return _CODE_DIGEST[0]
