"""The one formatter of validation errors: a pydantic error as one line at its YAML path.

Every input file dzvload reads (studies, sweep sections, aircraft descriptions) is
validated by pydantic models; :func:`error_from_validation` turns the first error into
``<yaml.path>: <value> - <what is allowed>`` (an unknown key lists the allowed ones, a
missing field gives its description, a discriminated union names its tags, a union of
scalars reports the branch of the value's own type), with the value shown through a
bounded view (:func:`dzvload.errors.shown`). A validator that knows a more precise place
raises :class:`Located`.
"""

from __future__ import annotations

import typing
from typing import Annotated, Any, Optional, Union

from pydantic import BaseModel, Tag, ValidationError

from dzvload.errors import DzvloadError, InputError, shown


class Located(ValueError):
    """A validator error that knows its location relative to the validated field.

    The message becomes ``<where>: <shown> - <allowed>``; *shown* defaults to the
    repr of *value*, or ``missing`` when *value* is None.
    """

    def __init__(self, loc: list, value: Any, allowed: str, text: Optional[str] = None):
        self.loc = loc
        self.value = value
        self.allowed = allowed
        self.shown = text if text is not None else ("missing" if value is None else shown(value))
        super().__init__(f"{self.shown} - {allowed}")


def _unwrap(ann: Any) -> Any:
    """Strip Annotated and Optional from an annotation."""
    while True:
        origin = typing.get_origin(ann)
        if origin is Annotated:
            ann = typing.get_args(ann)[0]
            continue
        if origin is Union:
            args = [a for a in typing.get_args(ann) if a is not type(None)]
            if len(args) == 1:
                ann = args[0]
                continue
        return ann


def _union_member(ann: Any, tag: Any) -> Any:
    for member in typing.get_args(ann):
        meta = typing.get_args(member)[1:] if typing.get_origin(member) is Annotated else ()
        cls = _unwrap(member)
        if any(isinstance(m, Tag) and m.tag == tag for m in meta):
            return cls
        if isinstance(cls, type) and issubclass(cls, BaseModel):
            f = cls.model_fields.get("type")
            if f is not None and typing.get_args(f.annotation) == (tag,):
                return cls
            if cls.__name__ == tag:
                return cls
    return None


def _walk(loc: tuple, root: type) -> tuple[Optional[type], Optional[Any]]:
    """Follow a pydantic error location through the schema from *root*: (model, field info) at its end."""
    ann: Any = root
    model: Optional[type] = None
    field = None
    for el in loc:
        ann = _unwrap(ann)
        if typing.get_origin(ann) is Union:
            member = _union_member(ann, el)
            if member is not None:
                ann = member
                continue
            return model, None
        if isinstance(ann, type) and issubclass(ann, BaseModel):
            model = ann
            field = ann.model_fields.get(el) if isinstance(el, str) else None
            if field is None:
                return model, None
            ann = field.annotation
            continue
        origin = typing.get_origin(ann)
        if origin is list and isinstance(el, int):
            ann = typing.get_args(ann)[0]
            field = None
            continue
        if origin is dict:
            ann = typing.get_args(ann)[1]
            field = None
            continue
        return model, field
    return model, field


def format_loc(loc: tuple, data: Any) -> str:
    """A pydantic location as a YAML path (``controllers[2].omega``), union tags dropped.

    Each element is kept when it indexes the input *data*; an element that is not in the
    data is a union tag or internal name and is dropped, except a field name at the end
    (a missing or an unknown key).
    """
    out = ""
    node = data
    for i, el in enumerate(loc):
        last = i == len(loc) - 1
        if isinstance(el, int) and isinstance(node, list) and 0 <= el < len(node):
            out += f"[{el}]"
            node = node[el]
        elif isinstance(el, str) and isinstance(node, dict) and el in node:
            out += ("." if out else "") + el
            node = node[el]
        elif last and isinstance(el, str) and el.isidentifier() and not (isinstance(node, dict) and node.get("type") == el):
            out += ("." if out else "") + el
            node = None
        else:
            node = node if isinstance(node, (dict, list)) else None
    return out or "study"


def _allowed_from_msg(err: dict) -> str:
    msg = err.get("msg", "")
    for prefix in ("Value error, ", "Assertion failed, "):
        if msg.startswith(prefix):
            msg = msg[len(prefix):]
    return msg[:1].lower() + msg[1:]


_SCALAR_TAGS = {"bool": (bool,), "float": (int, float), "int": (int,), "str": (str,)}


def _first_error(errors: list[dict]) -> dict:
    """The error to report. A value that fails every branch of a union of scalars (``bool |
    float | str``) gives one error per branch: report the branch of the value's own type
    (``q: inf`` fails as a number, not as a boolean), without the branch name in the path."""
    err = errors[0]
    loc = tuple(err["loc"])
    if not loc or loc[-1] not in _SCALAR_TAGS:
        return err
    value = err.get("input")
    siblings = [e for e in errors if tuple(e["loc"])[:-1] == loc[:-1] and tuple(e["loc"])[-1] in _SCALAR_TAGS]
    own = [e for e in siblings if isinstance(value, _SCALAR_TAGS[tuple(e["loc"])[-1]])
           and not (isinstance(value, bool) and tuple(e["loc"])[-1] != "bool")]
    chosen = own[0] if own else err
    return dict(chosen, loc=loc[:-1])


def error_from_validation(exc: ValidationError, data: Any, root: type, cls: type = InputError,
                          prefix: str = "") -> DzvloadError:
    """The first error of a pydantic ValidationError as a one-line error of class *cls*.

    Parameters
    ----------
    exc : ValidationError
    data : Any
        The validated input (the error locations index it).
    root : type
        The pydantic model validated (the schema the locations walk through).
    cls : type
        :class:`~dzvload.errors.InputError` (default) or another :class:`DzvloadError`.
    prefix : str
        Put before the YAML path (e.g. the file name of an aircraft description).
    """
    err = _first_error(exc.errors(include_url=False))
    loc = tuple(err["loc"])
    ctx = err.get("ctx") or {}
    orig = ctx.get("error")
    if isinstance(orig, Located):
        # Located locations are relative to the validated field
        where = prefix + format_loc(loc + tuple(orig.loc), data)
        return cls(where, orig.value, orig.allowed, message=f"{where}: {orig.shown} - {orig.allowed}")
    where = prefix + format_loc(loc, data)
    model, field = _walk(loc, root)
    kind = err.get("type", "")
    if kind == "extra_forbidden":
        key = loc[-1] if loc else "?"
        keys = ", ".join(model.model_fields) if model is not None else "see `dzvload schema`"
        return cls(where, key, keys, message=f"{where}: unknown key - allowed keys: {keys}")
    desc = ""
    if field is not None and field.description and (kind == "missing" or not _is_model_annotation(field.annotation)):
        d = field.description.rstrip(".")
        desc = f" ({d[:1].lower() + d[1:]})"
    if kind == "missing":
        return cls(where, None, "required", message=f"{where}: missing - required{desc}")
    if kind in ("union_tag_invalid", "union_tag_not_found"):
        tags = ", ".join(_union_tags(loc, root))
        if kind == "union_tag_not_found":
            return cls(where + ".type", None, tags, message=f"{where}.type: missing - one of {tags}")
        value = ctx.get("tag", err.get("input"))
        return cls(where + ".type", value, tags, message=f"{where}.type: {shown(value)} - one of {tags}")
    value = err.get("input")
    allowed = _allowed_from_msg(err)
    return cls(where, value, allowed, message=f"{where}: {shown(value)} - {allowed}{desc}")


def _is_model_annotation(ann: Any) -> bool:
    ann = _unwrap(ann)
    return (isinstance(ann, type) and issubclass(ann, BaseModel)) or typing.get_origin(ann) is Union


def _union_tags(loc: tuple, root: type) -> list[str]:
    """The 'type' tags of the discriminated union at *loc* (e.g. controller types)."""
    ann: Any = root
    for el in loc:
        ann = _unwrap(ann)
        if isinstance(ann, type) and issubclass(ann, BaseModel):
            f = ann.model_fields.get(el) if isinstance(el, str) else None
            if f is None:
                return []
            ann = f.annotation
        elif typing.get_origin(ann) is list:
            ann = typing.get_args(ann)[0]
        elif typing.get_origin(ann) is Union:
            member = _union_member(ann, el)
            if member is None:
                return []
            ann = member
    ann = _unwrap(ann)
    tags = []
    for member in typing.get_args(ann):
        cls = _unwrap(member)
        f = getattr(cls, "model_fields", {}).get("type")
        if f is not None:
            tags.extend(typing.get_args(f.annotation))
    return [str(t) for t in tags]
