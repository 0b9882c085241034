"""Stage 2 of a run: the feed-forward elements, designed and checked (:class:`FeedForward`).

A controller of the study becomes a :class:`dzvload.shapers.Shaper` (designed, by its printed
parameters or impulses, or a cascade of them: the exact product) or a
:class:`dzvload.filters.Filter` (designed, explicit, or a cascade: the polynomial product);
a mixed cascade is refused (its output could not be stepped exactly). Errors of the
designers are located at the controller's YAML path; DC-gain warnings are collected.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Optional

import numpy as np

from dzvload.errors import DzvloadError, InputError, located, shown


@dataclass
class FeedForward:
    """A feed-forward controller: its label, spec, element (None for the reference) and kind."""

    label: str
    where: str
    spec: Any
    element: Any
    kind: str  # none, shaper, butterworth, bessel, notch, tf, cascade, ...


_SHAPER_TYPES = ("shaper", "shaper_params", "shaper_impulses")


_FILTER_TYPES = ("filter", "tf")


def _is_shaper_spec(spec) -> bool:
    return spec.type in _SHAPER_TYPES or (spec.type == "cascade" and all(_is_shaper_spec(st) for st in spec.stages))


def _is_filter_spec(spec) -> bool:
    return spec.type in _FILTER_TYPES or (spec.type == "cascade" and all(_is_filter_spec(st) for st in spec.stages))


def _build_element(spec, where: str, warns: Optional[list[str]] = None):
    """The feed-forward element of a controller spec (a Shaper or a Filter object).

    A cascade of shapers is :func:`dzvload.shapers.cascade` (exact product); a cascade of
    filters is the product of their polynomials (:func:`dzvload.filters.from_tf`). A
    mixed cascade is refused: its output could not be computed exactly.
    """
    from dzvload import filters, shapers

    if spec.type == "shaper":
        return shapers.design(spec.kind, spec.omega, spec.zeta, **spec.params)
    if spec.type == "shaper_params":
        return shapers.from_params(spec.A, spec.T, spec.alpha)
    if spec.type == "shaper_impulses":
        return shapers.from_impulses(spec.amplitudes, spec.times)
    if spec.type == "filter":
        return filters.design(spec.kind, omega=spec.omega, **spec.params)
    if spec.type == "tf":
        return filters.from_tf(spec.num, spec.den, name=spec.label)
    if spec.type == "cascade":
        parts = [checked_element(st, f"{where}.stages[{j}]", warns) for j, st in enumerate(spec.stages)]
        if _is_shaper_spec(spec):
            return shapers.cascade(*parts)
        if _is_filter_spec(spec):
            num, den = np.array([1.0]), np.array([1.0])
            for f in parts:
                num, den = np.polymul(num, f.num), np.polymul(den, f.den)
            return filters.from_tf(list(num), list(den), name=spec.label)
        raise located(InputError, f"{where}.stages", "shapers and filters mixed",
                   "stages that are all shapers or all filters (a mixed cascade has no exact output)")
    raise AssertionError(spec.type)  # pragma: no cover - the schema forbids other types


_SPEC_FIELDS = ("kind", "omega", "zeta", "params", "A", "T", "alpha", "amplitudes", "times", "num", "den", "stages")


#: Names other modules use in ``where`` for a spec field.
_WHERE_ALIASES = {"type": "kind", "impulses": "amplitudes", "impulses.times": "times"}


def checked_element(spec, where: str, warns: Optional[list[str]] = None):
    """:func:`_build_element` with errors located at the spec field; DC-gain warnings go to *warns*."""
    import warnings

    from dzvload.shapers import DCGainWarning

    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", DCGainWarning)
            el = _build_element(spec, where, warns)
    except DzvloadError as exc:
        if exc.where and str(exc.where).startswith(where):
            raise
        inner = str(exc.where or "").lstrip("-")
        inner = _WHERE_ALIASES.get(inner, inner)
        if inner in _SPEC_FIELDS and inner in type(spec).model_fields:
            loc = f"{where}.{inner}"
        elif spec.type in ("shaper", "filter") and inner in spec.params:
            loc = f"{where}.params.{inner}"
        elif spec.type in ("shaper", "filter") and inner and inner not in type(spec).model_fields:
            loc = f"{where}.params"
        else:
            loc = where
        value = "invalid" if exc.value is None else shown(exc.value)
        raise InputError(loc, exc.value, exc.allowed, message=f"{loc}: {value} - {exc.allowed or exc}") from None
    for w in caught:
        if issubclass(w.category, DCGainWarning) and warns is not None:
            warns.append(f"{where} ({spec.label or spec.type}): {w.message}")
    return el


def _kind(spec) -> str:
    """Role of a controller: none, shaper, butterworth, bessel, notch or tf."""
    if spec.type == "none":
        return "none"
    if _is_shaper_spec(spec):
        return "shaper"
    if spec.type == "filter":
        return spec.kind.lower()
    return "tf"


def build_controllers(study, warns: Optional[list[str]] = None) -> list[FeedForward]:
    """The study's controllers with their feed-forward elements designed and checked.

    Design warnings (e.g. a filter's DC gain) are appended to *warns* when given.
    """
    out = []
    for i, spec in enumerate(study.controllers):
        where = f"controllers[{i}]"
        el = None if spec.type == "none" else checked_element(spec, where, warns)
        out.append(FeedForward(label=spec.label, where=where, spec=spec, element=el, kind=_kind(spec)))
    return out


def min_delay(element) -> Optional[float]:
    """Shortest positive delay of a feed-forward element [s] (None: no delay, e.g. a filter).

    From the expanded terms ``c exp(-s d) / s^m`` of a shaper: the smallest ``d > 0``.
    """
    terms = getattr(element, "terms", None)
    if terms is None:
        return None
    if callable(terms):
        terms = terms()
    ds = [float(t[1]) for t in terms if float(t[1]) > 0]
    return min(ds) if ds else None


def notch_frequency(ctrl: FeedForward) -> Optional[float]:
    """Notch frequency [rad/s]: the designed omega, or |zero| of an explicit numerator's lightest zero pair."""
    spec = ctrl.spec
    if spec.type == "filter":
        return float(spec.omega)
    if spec.type == "tf":
        z = np.roots(spec.num)
        z = z[np.abs(z.imag) > 0]
        if z.size:
            return float(np.abs(z[np.argmin(np.abs(z.real) / np.abs(z))]))
    return None
