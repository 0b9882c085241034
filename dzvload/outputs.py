"""Output directories: one ownership rule for every command that writes one.

A directory holds one dzvload result, named by its manifest: ``manifest.json`` for a
``dzvload run`` result, ``sweep.json`` for a sweep. A command writes into

* a path that does not exist (its parents are created) or an empty directory;
* a result of its own kind that holds nothing but what dzvload wrote there (the run's
  manifest lists its files; a sweep's entries are fixed): ``run`` replaces it, ``sweep``
  resumes it (the same sweep) or refuses another one;
* anything else (another kind of result, files dzvload did not write, a directory of a
  user's own) only with ``--force`` (``run``) / ``--overwrite`` (``sweep``), and then
  replaces it whole. Without it the command stops with exit 2 and one line naming what is
  in the way, before it computes anything. A file, or a path under one, is refused.

A ``run`` result is written into a temporary directory beside the target
(``.<name>.tmp-XXXX``) and swapped into place, under a lock on the parent directory (an
``flock``, released by the kernel whatever ends the process). The swap is one atomic
``renameat2(RENAME_EXCHANGE)`` on Linux, so the target is never missing; elsewhere two
renames, with the old result kept as ``.<name>.old-XXXX`` between them. The next write
of the same target removes the temporary and old siblings a killed run left behind (no
writer holds the lock then), and a target left missing between the two renames is
restored from its old copy first.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import shutil
import sys
import tempfile
from pathlib import Path
from typing import Callable, Iterator

from dzvload.errors import InputError, check_interrupted, shown

RUN_MANIFEST = "manifest.json"
SWEEP_MANIFEST = "sweep.json"
#: Entries of a run result beside the files its manifest lists (not hashed there).
RUN_EXTRA = ("manifest.json", "timings.json", "report.html", "figures")
#: Every entry a sweep writes into its directory.
SWEEP_ENTRIES = ("sweep.json", "design.parquet", "results", "robustness")


def _load_json(path: Path) -> dict | None:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def describe(target: Path) -> tuple[str, list[str]]:
    """What *target* is: ``(state, entries dzvload did not write)``.

    ``state`` is ``missing``, ``empty``, ``run``, ``sweep``, ``foreign`` (a non-empty
    directory without a dzvload manifest) or ``file``.
    """
    target = Path(target)
    if not (target.exists() or target.is_symlink()):
        return "missing", []
    if not target.is_dir():
        return "file", []
    names = sorted(p.name for p in target.iterdir())
    if not names:
        return "empty", []
    run = _load_json(target / RUN_MANIFEST) if RUN_MANIFEST in names else None
    if run is not None and run.get("tool") == "dzvload":
        written = set(run.get("files", {})) | set(RUN_EXTRA)
        return "run", [n for n in names if n not in written]
    if SWEEP_MANIFEST in names and _load_json(target / SWEEP_MANIFEST) is not None:
        return "sweep", [n for n in names if n not in SWEEP_ENTRIES]
    return "foreign", names


def _shown(names: list[str], limit: int = 4) -> str:
    more = f", ... ({len(names)} in all)" if len(names) > limit else ""
    return ", ".join(repr(n) for n in names[:limit]) + more


def check(target: Path, kind: str, force: bool = False, where: str = "--output") -> str:
    """Raise :class:`InputError` unless *kind* (``run`` or ``sweep``) may write *target*.

    Returns the target's state (:func:`describe`); with *force* a directory of any other
    content is accepted (the caller replaces it whole).
    """
    target = Path(target)
    flag = "--force" if kind == "run" else "--overwrite"
    _check_name_lengths(target, where)
    for parent in target.parents:
        if parent.exists() or parent.is_symlink():
            if not parent.is_dir():
                raise InputError(where, str(target), "", message=f"{where}: {str(target)!r} - a path whose parents are "
                                 f"directories ({str(parent)!r} is a file)")
            if not os.access(parent, os.W_OK | os.X_OK):
                raise InputError(where, str(target), "", message=f"{where}: {str(target)!r} - a path in a writable "
                                 f"directory ({str(parent)!r} is not)")
            break
    state, extra = describe(target)
    if state == "file":
        raise InputError(where, str(target), "", message=f"{where}: {str(target)!r} is a file - a directory "
                         "(new, empty, or an earlier dzvload result)")
    if state in ("missing", "empty") or force:
        return state
    if state == kind and not extra:
        return state
    if state == kind:
        what = f"a {kind} result with files dzvload did not write: {_shown(extra)}"
    elif state == "foreign":
        what = f"a non-empty directory that is no dzvload result ({_shown(extra)})"
    else:
        what = f"a dzvload {state} result"
    raise InputError(where, str(target), "", message=f"{where}: {str(target)!r} is {what} - a new or empty directory, "
                     f"or an earlier {kind} result ({flag} replaces it)")


def _check_name_lengths(target: Path, where: str) -> None:
    """Refuse a path with a component or a length the file system cannot hold (ENAMETOOLONG)."""
    existing = next((p for p in Path(target).absolute().parents if p.is_dir()), None)
    if existing is None:
        return
    try:
        name_max = os.pathconf(existing, "PC_NAME_MAX")
        path_max = os.pathconf(existing, "PC_PATH_MAX")
    except (OSError, ValueError, AttributeError):  # pragma: no cover - no pathconf
        name_max, path_max = 255, 4096
    # the temporary sibling's name is the longest one written: .<name>.tmp-XXXXXXXX
    for part in Path(target).parts:
        n = len(os.fsencode(part)) + (len(".tmp-xxxxxxxx") + 1 if part == Path(target).name else 0)
        if n > name_max:
            raise InputError(where, str(target), "", message=f"{where}: {shown(str(target))} - a path whose names "
                             f"are at most {name_max - 14} bytes (one is {len(os.fsencode(part))})")
    if len(os.fsencode(str(Path(target).absolute()))) + 16 > path_max:
        raise InputError(where, str(target), "", message=f"{where}: {shown(str(target))} - a path of at most "
                         f"{path_max - 16} bytes")


def clear(target: Path) -> None:
    """Remove everything inside *target* (the user asked for it with ``--overwrite``)."""
    for p in Path(target).iterdir():
        if p.is_dir() and not p.is_symlink():
            shutil.rmtree(p)
        else:
            p.unlink()


# ------------------------------------------------------------------- atomic swap
@contextlib.contextmanager
def _lock(path: Path, wait: bool = True) -> Iterator[bool]:
    """An exclusive ``flock`` on a directory while the block runs; yields whether it was got.

    The kernel releases it whatever ends the process, so a lock that can be taken means
    that no live process holds it. ``wait=False`` does not wait for another holder.
    """
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        yield True
        return
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        yield False
        return
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX if wait else fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            yield False
            return
        yield True
    finally:
        os.close(fd)  # releases the lock


def _exchange(a: Path, b: Path) -> bool:
    """Swap two paths atomically (Linux ``renameat2(RENAME_EXCHANGE)``); False where unsupported."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return False
    at_fdcwd, exchange = -100, 2
    rc = fn(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), exchange)
    if rc == 0:
        return True
    err = ctypes.get_errno()
    if err in {errno.ENOSYS, errno.EINVAL, getattr(errno, "ENOTSUP", errno.EINVAL), getattr(errno, "EOPNOTSUPP", errno.EINVAL)}:
        return False  # the file system cannot exchange: two renames instead
    raise OSError(err, os.strerror(err), str(b))


def _siblings(target: Path) -> list[Path]:
    return sorted(p for p in target.parent.glob(f".{target.name}.*-*")
                  if p.name.startswith((f".{target.name}.tmp-", f".{target.name}.old-")) and p.is_dir())


def recover(target: Path) -> None:
    """Under the parent's lock: restore a target a killed swap left missing, remove stale siblings.

    A sibling is stale when no live writer holds its lock (a writer locks its temporary
    directory while it builds it).
    """
    sibs = _siblings(target)
    if not (target.exists() or target.is_symlink()):
        old = [p for p in sibs if p.name.startswith(f".{target.name}.old-")]
        if old:
            newest = max(old, key=lambda p: p.stat().st_mtime)
            os.replace(newest, target)
            sibs.remove(newest)
    for p in sibs:
        with _lock(p, wait=False) as free:
            if free:
                shutil.rmtree(p, ignore_errors=True)


def commit(target: Path, build: Callable[[Path], None], force: bool = False) -> None:
    """Build a ``run`` result in a temporary directory beside *target*, then swap it in.

    Parameters
    ----------
    target : Path
        Final results directory.
    build : callable
        ``build(tmp_dir)`` writes every file into *tmp_dir*.
    force : bool
        Replace a directory that is not an earlier run result (``--force``).
    """
    target = Path(target).absolute()
    check(target, "run", force)
    created = [p for p in reversed(target.parents) if not p.exists()]
    tmp = None
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.tmp-", dir=target.parent))
        with _lock(tmp):  # this temporary directory is alive while it is locked
            build(tmp)
            check_interrupted()  # a signal whose exception Python dropped stops the run here
            os.chmod(tmp, 0o755)
            with _lock(target.parent):
                recover(target)
                check(target, "run", force)  # again: a concurrent writer may have changed it
                if not target.exists():
                    os.replace(tmp, target)
                elif _exchange(tmp, target):  # tmp now holds the old result
                    shutil.rmtree(tmp, ignore_errors=True)
                else:
                    old = tmp.with_name(tmp.name.replace(".tmp-", ".old-", 1))
                    os.replace(target, old)
                    os.replace(tmp, target)
                    shutil.rmtree(old, ignore_errors=True)
        tmp = None
    except BaseException:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
        for parent in reversed(created):
            try:
                parent.rmdir()
            except OSError:
                pass
        raise
