"""One error family for everything a user can get wrong.

The command line turns a :class:`DzvloadError` into exit code 2 and one line on stderr,
``error: <where>: <value> - <allowed>``, with no traceback unless ``--debug`` is given.
``where`` is an option name (``--zeta``) or a YAML path (``controllers[2].omega``);
values are shown through :func:`shown`, a bounded view (a huge value never makes a huge
message).
"""

from __future__ import annotations

from typing import Any


class DzvloadError(ValueError):
    """A user-facing error: names *where* it is, the offending *value* and what is *allowed*."""

    def __init__(self, where: str, value: Any = None, allowed: str = "", *, message: str | None = None):
        self.where = where
        self.value = value
        self.allowed = allowed
        if message is None:
            shown = "" if value is None else f" = {value!r}"
            message = f"{where}{shown}: {allowed}" if allowed else f"{where}{shown}"
        self.message = message
        super().__init__(message)

    def __str__(self) -> str:  # pragma: no cover - trivial
        return self.message


class InputError(DzvloadError):
    """Invalid parameters, options or study content."""


class ModelError(DzvloadError):
    """An aircraft model that cannot be used (missing signals, wrong shapes, NaN...)."""


class SimulationError(DzvloadError):
    """A study that cannot be simulated as asked (unstable loop, step too coarse...)."""


def number(where: str, value: Any) -> float:
    """*value* as a finite float, or an :class:`InputError` at *where* (booleans are no numbers)."""
    import math

    if isinstance(value, bool):
        raise InputError(where, value, "a number")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InputError(where, value, "a number") from None
    if not math.isfinite(x):
        raise InputError(where, value, "a finite number")
    return x


def located(cls: type, where: str, shown_value: str, allowed: str, value: Any = None) -> DzvloadError:
    """An error of class *cls* with the one-line message ``<where>: <shown_value> - <allowed>``."""
    return cls(where, value, allowed, message=f"{where}: {shown_value} - {allowed}")


def relocated(exc: DzvloadError, where: str, cls: type | None = None) -> DzvloadError:
    """An error of another module located again at a YAML path (its own ``where`` kept as detail)."""
    cls = cls or type(exc)
    inner = str(exc.where or "")
    value = "invalid" if exc.value is None else shown(exc.value)
    detail = exc.allowed or str(exc)
    prefix = f"{inner} = " if inner and inner != where else ""
    return cls(where, exc.value, detail, message=f"{where}: {prefix}{value} - {detail}")


def shown(value: Any, n: int = 60) -> str:
    """A bounded ``repr``: containers cut after a few items and levels (their order kept),
    long texts cut, the whole at most *n* characters; never the repr of a huge value."""
    s = _bounded(value, 3)
    return s if len(s) <= n else s[: n - 3] + "..."


def _bounded(value: Any, depth: int, items: int = 6, text: int = 80) -> str:
    if isinstance(value, (list, tuple)):
        if depth <= 0:
            return "[...]" if isinstance(value, list) else "(...)"
        parts = [_bounded(v, depth - 1) for v in value[:items]] + (["..."] if len(value) > items else [])
        body = ", ".join(parts)
        return f"[{body}]" if isinstance(value, list) else (f"({body},)" if len(value) == 1 else f"({body})")
    if isinstance(value, dict):
        if depth <= 0:
            return "{...}"
        parts = [f"{_bounded(k, 0)}: {_bounded(v, depth - 1)}" for k, v in list(value.items())[:items]]
        return "{" + ", ".join(parts + (["..."] if len(value) > items else [])) + "}"
    if isinstance(value, str) and len(value) > text:
        return repr(value[:text]) + "..."
    return repr(value)


class Interrupted(BaseException):
    """SIGINT or SIGTERM, raised in the main thread so that every ``finally`` runs (temporary
    files go). Not a KeyboardInterrupt: typer would turn that into a silent exit code."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


_PENDING: list[int] = []


def signalled(signum: int) -> None:
    """The command line's signal handler: note the signal, raise :class:`Interrupted`.

    Python drops an exception raised while a weak-reference callback or a finaliser runs
    (the import system runs such callbacks), so a signal can go unseen; the note stays, and
    :func:`check_interrupted` raises it at the next point that writes results.
    """
    _PENDING.append(int(signum))
    raise Interrupted(signum)


def check_interrupted() -> None:
    """Raise :class:`Interrupted` if a signal was noted (see :func:`signalled`) and not yet raised here."""
    if _PENDING:
        raise Interrupted(_PENDING[-1])
