"""One look for every figure and page of a study: colours per controller, names of loads and
controllers (the paper's colours: SAS-only blue, Butterworth amber, Bessel green, notch
magenta, DZV red; others from a fixed palette in study order), and the legend text of a
controller's design (:func:`describe_controller`).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

LOADS = ("Fx", "Fy", "Fz", "Mx", "My", "Mz")


REFERENCE = "none"


LOAD_TEX = {"Fx": "$F_x$", "Fy": "$F_y$", "Fz": "$F_z$", "Mx": "$M_x$", "My": "$M_y$", "Mz": "$M_z$"}


LOAD_UNIT = {"Fx": "kN", "Fy": "kN", "Fz": "kN", "Mx": "kN·m", "My": "kN·m", "Mz": "kN·m"}


KIND_COLOURS = {
    "none": "#1f5fbf",
    "butterworth": "#d99a00",
    "bessel": "#2a9d3a",
    "notch": "#c2179e",
    "dzv": "#d62728",
}


PALETTE = ("#7b4fbf", "#8c564b", "#17a2b8", "#555555", "#9a9a00", "#ff7f0e", "#e377c2", "#1b4f72")


@dataclass(frozen=True)
class Style:
    """How one controller is drawn: colour, line style and legend label."""

    name: str
    label: str
    color: str
    linestyle: str = "-"
    linewidth: float = 1.3
    zorder: int = 2


def controller_kind(name: str, description: Mapping[str, Any] | None = None) -> str:
    """Kind of a controller for its colour: none, butterworth, bessel, notch, dzv or other.

    Parameters
    ----------
    name : str
        Controller label in the study.
    description : mapping, optional
        Its study entry (``type``, ``kind``): type none is the reference, a filter has
        its kind, every shaper (designed, by parameters, by impulses, cascade) is of the
        DZV family; otherwise (``tf``, unknown) the label is searched for the names.
    """
    desc = dict(description or {})
    typ, kind = str(desc.get("type", "")).lower(), str(desc.get("kind", "")).lower()
    if typ == "none" or (not desc and name == REFERENCE):
        return "none"
    if typ == "filter" and kind in ("butterworth", "bessel", "notch"):
        return kind
    if typ.startswith("shaper") or typ == "cascade":
        return "dzv"
    text = name.lower()
    for k in ("butterworth", "bessel", "notch"):
        if k in text:
            return k
    return "dzv" if "zv" in text else "other"


def controller_styles(controllers: Sequence[str], descriptions: Mapping[str, Mapping] | None = None,
                      labels: Mapping[str, str] | None = None,
                      roles: Mapping[str, Sequence[str]] | None = None) -> dict[str, Style]:
    """Fixed colours and labels of the study's controllers, the same in every figure.

    Parameters
    ----------
    controllers : sequence of str
        Controller labels in study order (the reference included).
    descriptions : mapping, optional
        ``{label: study entry}`` to recognise each kind (see :func:`controller_kind`).
    labels : mapping, optional
        ``{label: legend text}`` naming the design parameters.
    roles : mapping, optional
        The study's ``report.roles`` (``{"shaper" | "butterworth" | "bessel" | "notch":
        [labels]}``); they override the kind found from the description.

    Returns
    -------
    dict
        ``{label: Style}``. Each paper kind's colour goes to the controller labelled like the
        kind (``DZV``, ``Butterworth``, ``Bessel``, ``Notch``, any case), else to the first of
        that kind; every further controller gets the next colour of a fixed palette, in
        study order.
    """
    descriptions = descriptions or {}
    labels = labels or {}
    role_kind = {"shaper": "dzv", "butterworth": "butterworth", "bessel": "bessel", "notch": "notch"}
    kinds: dict[str, str] = {}
    for name in controllers:
        kinds[name] = controller_kind(name, descriptions.get(name))
    for role, names in (roles or {}).items():
        for name in names or ():
            if name in kinds and role in role_kind:
                kinds[name] = role_kind[role]
    owner: dict[str, str] = {}
    for kind in KIND_COLOURS:
        same = [n for n in controllers if kinds[n] == kind]
        named = [n for n in same if n.lower() == kind]
        if same:
            owner[kind] = (named or same)[0]
    palette = iter(PALETTE)
    styles: dict[str, Style] = {}
    for name in controllers:
        kind = kinds[name]
        color = KIND_COLOURS[kind] if owner.get(kind) == name else next(palette, "#333333")
        ref = kind == "none"
        styles[name] = Style(
            name=name,
            label=labels.get(name, "SAS only (no feed-forward)" if ref else name),
            color=color,
            linewidth=1.6 if ref else 1.3,
            zorder=3 if kind == "dzv" else 2,
        )
    return styles


def mass_case_label(mass_case: str) -> str:
    """'Mass case 4' for a numbered mass case, the name itself otherwise."""
    return f"Mass case {mass_case}" if str(mass_case).isdigit() else str(mass_case)


def fmt_num(v: Any) -> str:
    return f"{v:.4g}" if isinstance(v, float) else str(v)


_SUPERSCRIPT = str.maketrans("0123456789", "⁰¹²³⁴⁵⁶⁷⁸⁹")


def polynomial_text(coeffs: Sequence[float]) -> str:
    """``[1, 10.8, 35.28]`` -> ``s²+10.8s+35.28`` (highest power first, 4 significant digits)."""
    c = [float(x) for x in coeffs]
    n = len(c) - 1
    terms = []
    for k, a in enumerate(c):
        p = n - k
        if a == 0:
            continue
        mag = abs(a)
        num = "" if (mag == 1 and p > 0) else f"{mag:.4g}"
        var = "" if p == 0 else ("s" if p == 1 else "s" + str(p).translate(_SUPERSCRIPT))
        sign = "-" if a < 0 else ("+" if terms else "")
        terms.append(f"{sign}{num}{var}")
    return "".join(terms) or "0"


def _param_text(key: str, val: Any) -> str:
    sym = {"alpha": "α", "q": "Q", "Q": "Q", "order": "order", "vtol": "V_tol"}.get(key, key)
    return f"{sym}={fmt_num(val)}"


def _design_parts(d: Mapping[str, Any], omega_prefix: str = "ω=") -> list[str]:
    """The design numbers of a controller or stage: frequency, damping, params, Eq. 18's A, T, alpha."""
    parts = []
    if "omega" in d:
        parts.append(f"{omega_prefix}{fmt_num(float(d['omega']))} rad/s")
    if "zeta" in d:
        parts.append(f"ζ={fmt_num(float(d['zeta']))}")
    parts += [_param_text(k, v) for k, v in (d.get("params") or {}).items()]
    if d.get("type") == "shaper_params":
        parts += [f"A={fmt_num(float(d['A']))}", f"T={fmt_num(float(d['T']))} s", f"α={fmt_num(float(d['alpha']))}"]
    return parts


def _stage_text(d: Mapping[str, Any]) -> str:
    head = str(d.get("kind") or d.get("type"))
    bits = _design_parts(d, omega_prefix="")
    return f"{head} ({', '.join(bits)})" if bits else head


def describe_controller(name: str, description: Mapping[str, Any], reference: str = REFERENCE) -> str:
    """Legend text naming a controller's design parameters, e.g. ``DZV shaper, ω=5.94 rad/s, ζ=0.1, α=0.25``.

    Parameters
    ----------
    name : str
        Controller label.
    description : mapping
        Its study entry (type, kind, omega, zeta, params, A, T, num, den, stages ...).
    reference : str
        Label of the SAS-only reference.
    """
    d = dict(description)
    if name == reference or d.get("type") == "none":
        return f"{name}: SAS only (no feed-forward)"
    parts: list[str] = []
    typ = d.get("type")
    kind = d.get("kind")
    own = bool(kind) and name.lower() == str(kind).lower()
    if typ in ("shaper", "filter"):
        if kind and not own:
            parts.append(f"{kind} {typ}")
    elif typ == "shaper_params":
        parts.append("D^α ZV shaper")
    elif typ == "shaper_impulses":
        parts.append(f"shaper of {len(d.get('amplitudes', []))} impulses")
    elif typ == "tf":
        num, den = d.get("num", []), d.get("den", [])
        if len(den) <= 5 and len(num) <= 5:
            nt, dt = polynomial_text(num), polynomial_text(den)
            wrap = lambda x: x if not any(ch in x[1:] for ch in "+-") else f"({x})"  # noqa: E731
            parts.append(f"TF {wrap(nt)}/{wrap(dt)}")
        else:
            parts.append(f"explicit TF of order {max(len(den) - 1, 0)}")
    elif typ == "cascade":
        stages = [s for s in d.get("stages", []) if isinstance(s, Mapping)]
        same = {(s.get("type"), s.get("kind"), s.get("zeta"), json.dumps(s.get("params") or {}, sort_keys=True))
                for s in stages}
        if len(same) == 1 and all("omega" in s for s in stages):  # one family at several frequencies
            s0 = stages[0]
            omegas = " and ".join(fmt_num(float(s["omega"])) for s in stages)
            extra = [f"ζ={fmt_num(float(s0['zeta']))}"] if "zeta" in s0 else []
            extra += [_param_text(k, v) for k, v in (s0.get("params") or {}).items()]
            parts.append(f"cascade of {len(stages)} {s0.get('kind') or s0.get('type')} {s0.get('type')}s, "
                         f"ω={omegas} rad/s" + "".join(f", {x}" for x in extra))
        else:
            parts.append("cascade " + " × ".join(_stage_text(s) for s in stages))
    elif typ:
        parts.append(str(typ))
    parts += _design_parts(d)
    if own:  # "Butterworth filter, ω=5.94 rad/s" rather than "Butterworth: butterworth filter, ..."
        return f"{name} {typ}" + "".join(f", {p}" for p in parts)
    return f"{name}: " + ", ".join(parts) if parts else name


def study_styles(study: Any, controllers: Sequence[str]) -> tuple[str, dict[str, Style]]:
    """The reference label and the styles of a study's controllers, as every figure draws them.

    Parameters
    ----------
    study : mapping
        The study in its JSON form (``study_resolved.json``, or a study model's
        ``model_dump(mode="json")``); its ``controllers`` and ``report.roles`` are read.
    controllers : sequence of str
        The controller labels to style, in study order.
    """
    study = study if isinstance(study, Mapping) else {}
    info = study.get("controllers")
    items: list = []
    if isinstance(info, list):
        items = [c for c in info if isinstance(c, Mapping)]
    elif isinstance(info, Mapping):
        items = [{"label": k, **v} if isinstance(v, Mapping) else {"label": k} for k, v in info.items()]
    reference = next((str(c["label"]) for c in items if c.get("type") == "none" and str(c.get("label")) in controllers),
                     REFERENCE if REFERENCE in controllers or not controllers else controllers[0])
    descriptions: dict[str, Mapping] = {}
    labels: dict[str, str] = {}
    for c in items:
        name = str(c.get("label", c.get("name", "")))
        if name:
            descriptions[name] = c
            labels[name] = describe_controller(name, c, reference)
    for name in controllers:
        labels.setdefault(name, "SAS only (no feed-forward)" if name == reference else name)
    report = study.get("report")
    roles = report.get("roles") if isinstance(report, Mapping) else None
    return reference, controller_styles(controllers, descriptions, labels, roles if isinstance(roles, Mapping) else None)
