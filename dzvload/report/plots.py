"""Figures of a study, drawn from its results directory (matplotlib, Agg, no pyplot state).

:func:`draw_all` reads a results directory written by ``dzvload run`` (``timeseries.npz``,
``metrics.csv``, ``study.yaml``, ``study_resolved.json``, ``manifest.json``) and writes
the figures into ``<results>/figures/``, then the self-contained ``report.html``
(:mod:`dzvload.report.html`). Nothing is simulated: time histories come from
``timeseries.npz``; frequency responses, feed-forward outputs and shaper sensitivities
need the plants and the feed-forward elements, which are re-resolved from the saved study
(``study_resolved.json``: ``study.yaml`` validated, with absolute input paths) by
:func:`dzvload.run.resolve_results` (models and designs only, no simulation).

Figures (``NAME`` for ``dzvload plot --figure``; the paper's figure in brackets):

- ``design_graph`` (Fig. 1): gain A and normalised delay T·w0 of the D^alpha ZV shapers
  versus zeta, alpha = 0 ... 1.
- ``plant_freqresp`` (Fig. 7): |G(jw)| elevator -> eta_z law of every mass case, modes
  marked, with a zoom on the modes.
- ``freqresp`` (Fig. 9): |G(jw) FF(jw)| of every mass case with each controller.
- ``controllers`` (Fig. 8): each element's output for the study's manoeuvre, and its exact
  frequency response (magnitude, phase delay; delays included, no Padé).
- ``loads`` (Figs. 10-12): wing-root Fx ... Mz against time, normalised to the SAS-only
  peak, one figure per chosen mass case (default 1, 4, 7).
- ``total_absorbed`` (Fig. 13): the construction of the total absorbed load (Eq. 27).
- ``rigid_body`` (Fig. A.14): eta_z law, pitch rate and pitch angle.
- ``sensitivity``: residual vibration of the study's shapers versus w/w0, with the mass
  cases' mode frequencies marked.
- ``reductions`` (beyond the paper): average peak, total-absorbed and damage-equivalent
  load reductions per load and controller, with the spread over the mass cases.

Every controller keeps one colour in every figure (SAS-only blue, Butterworth amber,
Bessel green, notch magenta, DZV red as in the paper, others from a fixed palette in
study order). Quantities are shown in kN, kN·m, deg, deg/s; SI inside. Output bytes
are deterministic: no timestamps or version strings in the files.
"""

from __future__ import annotations

import io
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

import numpy as np

from dzvload.errors import DzvloadError, InputError

#: Figure names and one-line captions, in drawing order.
FIGURES: dict[str, str] = {
    "design_graph": "Design graph of the D^alpha ZV shapers (cf. paper Fig. 1)",
    "plant_freqresp": "Elevator to eta_z law frequency response of every mass case (cf. paper Fig. 7)",
    "freqresp": "Elevator to eta_z law with each feed-forward element, every mass case (cf. paper Fig. 9)",
    "controllers": "Feed-forward elements: manoeuvre response and exact frequency response (cf. paper Fig. 8)",
    "loads": "Normalised wing-root loads (cf. paper Figs. 10-12)",
    "total_absorbed": "Construction of the total absorbed load, Eq. 27 (cf. paper Fig. 13)",
    "rigid_body": "eta_z law, pitch rate and pitch angle (cf. paper Fig. A.14)",
    "sensitivity": "Residual vibration of the study's shapers against frequency error",
    "reductions": "Average load reductions per controller (summary of Tables A.2, A.3 and fatigue)",
}

FORMATS = ("png", "svg", "pdf")
LOADS = ("Fx", "Fy", "Fz", "Mx", "My", "Mz")
DEFAULT_MASS_CASES = ("1", "4", "7")
REFERENCE = "none"

_LOAD_TEX = {"Fx": "$F_x$", "Fy": "$F_y$", "Fz": "$F_z$", "Mx": "$M_x$", "My": "$M_y$", "Mz": "$M_z$"}
_LOAD_UNIT = {"Fx": "kN", "Fy": "kN", "Fz": "kN", "Mx": "kN·m", "My": "kN·m", "Mz": "kN·m"}

# Paper colours (section 5): SAS-only blue, Butterworth yellow (amber here, readable on
# white), Bessel green, notch magenta, DZV red.
_KIND_COLOURS = {
    "none": "#1f5fbf",
    "butterworth": "#d99a00",
    "bessel": "#2a9d3a",
    "notch": "#c2179e",
    "dzv": "#d62728",
}
_PALETTE = ("#7b4fbf", "#8c564b", "#17a2b8", "#555555", "#9a9a00", "#ff7f0e", "#e377c2", "#1b4f72")

_SAVE_METADATA = {
    "png": {"Software": None},
    "svg": {"Date": None, "Creator": None},
    "pdf": {"CreationDate": None, "ModDate": None, "Creator": None, "Producer": None},
}
_RC = {
    "svg.hashsalt": "dzvload",
    "svg.fonttype": "path",
    "pdf.compression": 6,
    "font.size": 8.5,
    "axes.titlesize": 9,
    "axes.labelsize": 8.5,
    "legend.fontsize": 8,
    "xtick.labelsize": 8,
    "ytick.labelsize": 8,
    "axes.grid": True,
    "grid.alpha": 0.35,
    "grid.linewidth": 0.6,
    "lines.linewidth": 1.3,
    "axes.spines.top": False,
    "axes.spines.right": False,
}
_DPI = 150


# ============================================================================ results
@dataclass
class Results:
    """The content of a results directory that the figures and the report read.

    Attributes
    ----------
    root : Path
        The results directory.
    time : numpy.ndarray, shape (n,)
        Time grid [s].
    signals : dict
        ``{(mass_case, controller): {signal: array (n,)}}`` in SI units.
    mass_cases, controllers : list of str
        In the order of ``timeseries.npz``.
    resolved : dict
        ``study_resolved.json`` ({} if absent).
    """

    root: Path
    time: np.ndarray
    signals: dict[tuple[str, str], dict[str, np.ndarray]]
    mass_cases: list[str]
    controllers: list[str]
    resolved: dict = field(default_factory=dict)

    def signal(self, mass_case: str, controller: str, name: str) -> np.ndarray | None:
        """One time history [SI], or None when it was not recorded."""
        return self.signals.get((mass_case, controller), {}).get(name)


def _read_json(path: Path) -> dict:
    if not path.is_file():
        return {}
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise InputError("RESULTS_DIR", str(path), f"readable JSON ({exc})") from None


def load_results(results_dir: str | Path) -> Results:
    """Read the time histories and JSON files of a results directory.

    Parameters
    ----------
    results_dir : str or Path
        Directory written by ``dzvload run`` (or its temporary directory).

    Returns
    -------
    Results

    Raises
    ------
    InputError
        The directory does not exist or has no readable ``timeseries.npz``.
    """
    from dzvload.handling import signals_from_timeseries

    root = Path(results_dir)
    allowed = "a results directory written by `dzvload run` (with timeseries.npz)"
    if not root.is_dir():
        raise InputError("RESULTS_DIR", str(root), allowed)
    ts = root / "timeseries.npz"
    if not ts.is_file():
        raise InputError("RESULTS_DIR", str(root), allowed)
    try:
        with np.load(ts, allow_pickle=False) as npz:
            arrays = {k: np.asarray(npz[k]) for k in npz.files}
    except (OSError, ValueError) as exc:
        raise InputError("RESULTS_DIR", str(ts), f"a readable timeseries.npz ({exc})") from None
    time, signals = signals_from_timeseries(arrays)
    mass_cases: list[str] = []
    controllers: list[str] = []
    for mc, ctrl in signals:
        if mc not in mass_cases:
            mass_cases.append(mc)
        if ctrl not in controllers:
            controllers.append(ctrl)
    return Results(
        root=root,
        time=time,
        signals=signals,
        mass_cases=mass_cases,
        controllers=controllers,
        resolved=_read_json(root / "study_resolved.json"),
    )


# ============================================================================ styles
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
    for kind in _KIND_COLOURS:
        same = [n for n in controllers if kinds[n] == kind]
        named = [n for n in same if n.lower() == kind]
        if same:
            owner[kind] = (named or same)[0]
    palette = iter(_PALETTE)
    styles: dict[str, Style] = {}
    for name in controllers:
        kind = kinds[name]
        color = _KIND_COLOURS[kind] if owner.get(kind) == name else next(palette, "#333333")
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


# ============================================================================ figure helpers
def _new_figure(width: float, height: float):
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), dpi=_DPI, layout="constrained")


def _legend_below(fig, handles, labels, ncol: int | None = None) -> None:
    """One legend under the panels; one column when a label is too long for two side by side."""
    import textwrap

    labels = [textwrap.fill(str(x), 100, subsequent_indent="    ") for x in labels]
    n = len(labels)
    ncol = ncol or min(n, 3)
    longest = max((max(len(line) for line in str(x).splitlines()) for x in labels), default=0)
    if longest * ncol > 110:
        ncol = max(1, 110 // max(longest, 1))
    fig.legend(handles, labels, loc="outside lower center", ncol=min(ncol, max(n, 1)), frameon=False)


_NICE_TICKS = (0.1, 0.2, 0.3, 0.5, 1, 2, 3, 4, 5, 6, 8, 10, 12, 15, 20, 25, 30, 40, 50, 60, 80, 100, 150, 200)


def _plain_log_ticks(ax, lo: float, hi: float) -> None:
    """Plain-number ticks (``6, 8, 10, 15``) on a log x axis spanning less than two decades."""
    from matplotlib.ticker import FixedLocator, NullFormatter, NullLocator, ScalarFormatter

    ticks = [v for v in _NICE_TICKS if lo <= v <= hi]
    if len(ticks) > 8:
        ticks = ticks[:: int(np.ceil(len(ticks) / 8))]
    ax.xaxis.set_major_locator(FixedLocator(ticks))
    fmt = ScalarFormatter()
    fmt.set_scientific(False)
    ax.xaxis.set_major_formatter(fmt)
    ax.xaxis.set_minor_locator(NullLocator())
    ax.xaxis.set_minor_formatter(NullFormatter())


def _plot_lines(ax, x, series: Mapping[str, np.ndarray], styles: Mapping[str, Style]):
    handles = {}
    for name, y in series.items():
        st = styles[name]
        (h,) = ax.plot(x, y, color=st.color, ls=st.linestyle, lw=st.linewidth, zorder=st.zorder, label=st.label)
        handles[name] = h
    return handles


def save_figure(fig, path: Path, fmt: str) -> Path:
    """Save *fig* to ``path`` (suffix set from *fmt*) with fixed metadata; bytes are reproducible.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    path : Path
        Target path; its suffix is replaced by ``.fmt``.
    fmt : str
        ``png``, ``svg`` or ``pdf``.
    """
    import matplotlib

    if fmt not in FORMATS:
        raise InputError("--format", fmt, f"one of {', '.join(FORMATS)}")
    target = path.with_suffix(f".{fmt}")
    buf = io.BytesIO()
    with matplotlib.rc_context(_RC):
        fig.savefig(buf, format=fmt, metadata=_SAVE_METADATA[fmt], dpi=_DPI)
    target.write_bytes(buf.getvalue())
    return target


def figure_png_bytes(fig) -> bytes:
    """The figure as PNG bytes with fixed metadata (for embedding in the HTML report)."""
    import matplotlib

    buf = io.BytesIO()
    with matplotlib.rc_context(_RC):
        fig.savefig(buf, format="png", metadata=_SAVE_METADATA["png"], dpi=_DPI)
    return buf.getvalue()


def _to_db(h: np.ndarray) -> np.ndarray:
    mag = np.abs(np.asarray(h, dtype=complex))
    with np.errstate(divide="ignore"):
        return 20.0 * np.log10(np.maximum(mag, 1e-300))


def _mark_modes(ax, modes: Sequence[float], color: str = "0.45", annotate: int = 2) -> None:
    """Vertical dotted lines at the mode frequencies [rad/s]; the first *annotate* are labelled.

    Labels sit at the top of the axes (the callers leave headroom above the data); a label
    closer than 15 % in frequency to the previous one is left out (no overlap).
    """
    from matplotlib.transforms import blended_transform_factory

    tr = blended_transform_factory(ax.transData, ax.transAxes)
    last = None
    for k, w in enumerate(sorted(modes)):
        ax.axvline(w, color=color, ls=":", lw=0.9, zorder=1)
        if k < annotate and (last is None or w > 1.15 * last):
            ax.text(w, 0.99, f"{w:.2f}", transform=tr, va="top", ha="center", fontsize=6.5, color=color, zorder=5)
            last = w


def _active_window(t: np.ndarray, series: Iterable[np.ndarray], fraction: float = 0.01) -> tuple[float, float]:
    """Time span in which any of the signals is away from its final value by > *fraction* of its range.

    Returns ``(t[0], t_last + margin)`` (margin: 10 % of the span plus 0.5 s), so quiet tails
    of a long run do not squeeze the response.
    """
    last = t[0]
    for y in series:
        y = np.asarray(y, dtype=float)
        dev = np.abs(y - y[-1])
        span = float(np.max(y) - np.min(y))
        if span > 0:
            idx = np.nonzero(dev > fraction * span)[0]
            if idx.size:
                last = max(last, float(t[idx[-1]]))
    end = min(float(t[-1]), last + 0.1 * (last - float(t[0])) + 0.5)
    return float(t[0]), end if end > t[0] else float(t[-1])


# ============================================================================ drawing functions (pure)
def plot_design_graph(data: Mapping[float, Mapping[str, np.ndarray]]):
    """Fig. 1: gain A and normalised delay T·w0 versus zeta for several alpha.

    Parameters
    ----------
    data : mapping
        ``{alpha: {"zeta": array, "A": array, "Tw0": array}}`` (zeta [-], A [-],
        T·w0 [rad]).

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = _new_figure(7.0, 3.6)
    ax_a, ax_t = fig.subplots(1, 2)
    import matplotlib

    cmap = matplotlib.colormaps["viridis"]
    alphas = sorted(data)
    for i, alpha in enumerate(alphas):
        d = data[alpha]
        c = cmap(i / max(len(alphas) - 1, 1) * 0.82)
        lab = "ZV (α = 1)" if alpha == 1 else ("DZV (α = 0)" if alpha == 0 else f"α = {alpha:g}")
        ax_a.plot(d["zeta"], d["A"], color=c, label=lab)
        ax_t.plot(d["zeta"], d["Tw0"], color=c, label=lab)
    ax_a.set_xlabel("damping ratio ζ [-]")
    ax_a.set_ylabel("gain A [-]")
    ax_a.set_title("(a) gain A")
    ax_t.set_xlabel("damping ratio ζ [-]")
    ax_t.set_ylabel("normalised delay T·ω₀ [rad]")
    ax_t.set_title("(b) normalised delay T·ω₀")
    top = max(float(np.nanmax(d["Tw0"])) for d in data.values())
    ax_t.set_ylim(0.0, max(top, 3 * np.pi) * 1.02)
    ticks = np.arange(0, int(ax_t.get_ylim()[1] / np.pi) + 1)
    ax_t.set_yticks(ticks * np.pi, ["0" if k == 0 else ("π" if k == 1 else f"{k}π") for k in ticks])
    if 0.25 in data:  # the paper's design point, Eq. 18: zeta = 0.1, alpha = 0.25, printed A = 0.4254
        ax_a.plot([0.1], [0.4254], marker="o", ms=5, mfc="none", color="k", ls="none",
                  label="Eq. 18 (ζ = 0.1, α = 0.25, A = 0.4254)")
    handles, labels = ax_a.get_legend_handles_labels()
    _legend_below(fig, handles, labels, ncol=3)
    fig.suptitle("$D^\\alpha ZV$ shaper design graph (zero pair placed exactly on the mode)")
    return fig


def plot_plant_freqresp(w: np.ndarray, responses: Mapping[str, np.ndarray], modes: Mapping[str, Sequence[float]]):
    """Fig. 7: |G(jw)| elevator -> eta_z law of every mass case, with a zoom on the first two modes.

    Parameters
    ----------
    w : array_like
        Frequencies [rad/s].
    responses : mapping
        ``{mass_case: G(jw)}`` complex, [(m/s²)/rad].
    modes : mapping
        ``{mass_case: [mode frequency, ...]}`` [rad/s] (lightly damped elastic modes).

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib

    fig = _new_figure(7.2, 4.0)
    ax, axz = fig.subplots(1, 2, width_ratios=[1.25, 1])
    cmap = matplotlib.colormaps["viridis"]
    names = list(responses)
    for i, mc in enumerate(names):
        c = cmap(i / max(len(names) - 1, 1) * 0.85)
        db = _to_db(responses[mc])
        for a in (ax, axz):
            a.semilogx(w, db, color=c, lw=1.1, label=mass_case_label(mc))
        for wm in modes.get(mc, []):
            if w[0] <= wm <= w[-1]:
                k = int(np.argmin(np.abs(w - wm)))
                axz.plot(w[k], db[k], marker="v", color=c, ms=4, ls="none")
    ax.set_xlabel("frequency ω [rad/s]")
    ax.set_ylabel("|G(jω)| [dB re 1 (m/s²)/rad]")
    ax.set_title("(a) pilot command → $\\eta_z$ law", loc="left")
    first_two = [ms[:2] for ms in (sorted(modes.get(mc, [])) for mc in names) if ms]
    if first_two:
        lo = 0.7 * min(m[0] for m in first_two)
        hi = 1.3 * max(m[-1] for m in first_two)
        axz.set_xlim(lo, hi)
        _plain_log_ticks(axz, lo, hi)
        sel = (w >= lo) & (w <= hi)
        vals = np.concatenate([_to_db(responses[mc])[sel] for mc in names])
        axz.set_ylim(np.min(vals) - 3, np.max(vals) + 4)
        ax.axvspan(lo, hi, color="0.92", zorder=0)
    axz.set_xlabel("frequency ω [rad/s]")
    axz.set_title("(b) zoom on the first two elastic modes (▼)", loc="left")
    handles, labels = ax.get_legend_handles_labels()
    _legend_below(fig, handles, labels, ncol=min(len(names), 4))
    fig.suptitle("Aircraft in its loop (SAS/CAS and actuator, limits removed), every mass case")
    return fig


def plot_freqresp_with_controllers(w: np.ndarray, plants: Mapping[str, np.ndarray],
                                   elements: Mapping[str, np.ndarray], modes: Mapping[str, Sequence[float]],
                                   styles: Mapping[str, Style]):
    """Fig. 9: |G(jw) FF(jw)| per mass case, one line per controller.

    Parameters
    ----------
    w : array_like
        Frequencies [rad/s].
    plants : mapping
        ``{mass_case: G(jw)}`` elevator -> eta_z law, complex.
    elements : mapping
        ``{controller: FF(jw)}`` complex (the reference maps to ones).
    modes : mapping
        ``{mass_case: [mode frequency, ...]}`` [rad/s].
    styles : mapping
        ``{controller: Style}``.

    Returns
    -------
    matplotlib.figure.Figure
    """
    names = list(plants)
    n = len(names)
    ncol = 2 if n > 1 else 1
    nrow = int(np.ceil(n / ncol))
    fig = _new_figure(7.2, 1.9 * nrow + 0.8)
    axes = np.atleast_1d(fig.subplots(nrow, ncol, sharex=True, sharey=True, squeeze=False)).ravel()
    handles = {}
    all_db = []
    for ax, mc in zip(axes, names):
        series = {ctrl: _to_db(plants[mc] * ff) for ctrl, ff in elements.items()}
        all_db.append(np.concatenate(list(series.values())))
        handles.update(_plot_lines(ax, w, series, styles))
        ax.set_xscale("log")
        _mark_modes(ax, modes.get(mc, []))
        ax.set_title(mass_case_label(mc), loc="left")
    top = max(np.max(d) for d in all_db)
    for ax in axes[:n]:
        ax.set_ylim(top - 60.0, top + 14.0)
        ax.set_xlim(max(w[0], 0.5), w[-1])
    for ax in axes[n:]:
        ax.set_visible(False)
    for ax in axes[(nrow - 1) * ncol:]:
        ax.set_xlabel("frequency ω [rad/s]")
    if n > ncol and n % ncol:
        axes[n - 1].xaxis.set_tick_params(labelbottom=True)
        axes[n - 1].set_xlabel("frequency ω [rad/s]")
    for r in range(nrow):
        axes[r * ncol].set_ylabel("|G·FF| [dB]")
    _legend_below(fig, [handles[c] for c in elements], [styles[c].label for c in elements], ncol=2)
    fig.suptitle("Pilot command → $\\eta_z$ law with each feed-forward element, |G(jω)·FF(jω)|\n"
                 "(aircraft in its loop, limits removed; dotted: elastic mode frequencies in rad/s)")
    return fig


def plot_controllers(t: np.ndarray, pilot: np.ndarray, outputs: Mapping[str, np.ndarray], w: np.ndarray,
                     responses: Mapping[str, np.ndarray], styles: Mapping[str, Style],
                     design_frequencies: Sequence[float] = ()):
    """Fig. 8: element outputs for the manoeuvre; exact |FF(jw)| and phase delay.

    Parameters
    ----------
    t : array_like
        Time [s].
    pilot : array_like
        The pilot's manoeuvre (element input) [rad].
    outputs : mapping
        ``{controller: FF applied to pilot}`` [rad] (the reference is the pilot itself).
    w : array_like
        Frequencies [rad/s], > 0.
    responses : mapping
        ``{controller: FF(jw)}`` complex, delays included.
    styles : mapping
        ``{controller: Style}``.
    design_frequencies : sequence of float
        Frequencies to mark [rad/s] (the modes the elements were designed for).

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = _new_figure(7.2, 6.4)
    gs = fig.add_gridspec(2, 2, height_ratios=[1.0, 1.0])
    ax_t = fig.add_subplot(gs[0, :])
    ax_m = fig.add_subplot(gs[1, 0])
    ax_p = fig.add_subplot(gs[1, 1], sharex=ax_m)
    handles = _plot_lines(ax_t, t, {k: np.degrees(v) for k, v in outputs.items()}, styles)
    # time window: the manoeuvre and the elements' settling, plus a margin
    ref = np.asarray(pilot, dtype=float)
    moving = np.zeros(len(t), dtype=bool)
    for y in list(outputs.values()) + [ref]:
        y = np.asarray(y, dtype=float)
        span = np.max(np.abs(y - y[-1]))
        if span > 0:
            moving |= np.abs(y - y[-1]) > 0.005 * span
    if moving.any():
        i0, i1 = int(np.argmax(moving)), len(t) - 1 - int(np.argmax(moving[::-1]))
        pad = 0.15 * (t[i1] - t[i0]) + 0.2
        ax_t.set_xlim(max(t[0], t[i0] - pad), min(t[-1], t[i1] + pad))
    ax_t.set_xlabel("time t [s]")
    ax_t.set_ylabel("elevator command [deg]")
    ax_t.set_title("(a) response to the study's manoeuvre (SAS only = the pilot input itself)", loc="left")
    for name, h in responses.items():
        if name == REFERENCE:
            continue
        st = styles[name]
        ax_m.semilogx(w, _to_db(h), color=st.color, lw=st.linewidth, zorder=st.zorder)
        with np.errstate(divide="ignore", invalid="ignore"):
            delay = -np.unwrap(np.angle(h)) / w
        ax_p.semilogx(w, delay, color=st.color, lw=st.linewidth, zorder=st.zorder)
    for a in (ax_m, ax_p):
        _mark_modes(a, design_frequencies, annotate=len(design_frequencies) if a is ax_m else 0)
        a.set_xlabel("frequency ω [rad/s]")
    ax_m.set_ylim(-60.0, 12.0)
    ax_m.set_ylabel("|FF(jω)| [dB]")
    ax_m.set_title("(b) magnitude (exact, delays included)", loc="left")
    ax_p.set_ylabel("phase delay −∠FF(jω)/ω [s]")
    ax_p.set_title("(c) phase delay", loc="left")
    low = w < 0.5 * (min(design_frequencies) if len(design_frequencies) else w[-1])
    dc = [float(np.max(-np.unwrap(np.angle(h[low])) / w[low])) for n, h in responses.items()
          if n != REFERENCE and np.any(low)]
    if dc and max(dc) > 0:
        ax_p.set_ylim(-0.25 * max(dc), 1.6 * max(dc))
    ax_p.axhline(0.0, color="0.3", lw=0.7)
    _legend_below(fig, [handles[c] for c in outputs], [styles[c].label for c in outputs], ncol=2)
    fig.suptitle("Feed-forward elements (dotted: design frequencies, rad/s)")
    return fig


def plot_loads(t: np.ndarray, loads: Mapping[str, Mapping[str, np.ndarray]], styles: Mapping[str, Style],
               mass_case: str, reference: str = REFERENCE):
    """Figs. 10-12: wing-root loads normalised to the reference (SAS-only) peak.

    Parameters
    ----------
    t : array_like
        Time [s].
    loads : mapping
        ``{controller: {load: history}}`` with loads in N and N·m (increments on trim).
    styles : mapping
        ``{controller: Style}``.
    mass_case : str
        For the title.
    reference : str
        Controller whose peak ``max |F|`` normalises each load.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = _new_figure(7.2, 6.6)
    axes = fig.subplots(3, 2, sharex=True).T.ravel()  # column-major: forces left, moments right
    handles = {}
    for ax, load in zip(axes, LOADS):
        ref = loads.get(reference, {}).get(load)
        if ref is None:
            ax.set_visible(False)
            continue
        pk = float(np.max(np.abs(ref)))
        scale = pk if pk > 0 else 1.0
        series = {c: v[load] / scale for c, v in loads.items() if load in v}
        handles.update(_plot_lines(ax, t, series, styles))
        ax.set_title(f"{_LOAD_TEX[load]}   (SAS-only peak {pk / 1e3:.4g} {_LOAD_UNIT[load]})", loc="left")
        ax.set_ylabel(f"{_LOAD_TEX[load]} / peak [-]")
    window = _active_window(t, [v[ld] for v in loads.values() for ld in LOADS if ld in v])
    for ax in axes:
        ax.set_xlim(*window)
    for ax in axes[[2, 5]]:
        ax.set_xlabel("time t [s]")
    order = [c for c in loads if c in handles]
    _legend_below(fig, [handles[c] for c in order], [styles[c].label for c in order], ncol=2)
    fig.suptitle(f"{mass_case_label(mass_case)}: wing-root forces and moments, normalised to the SAS-only peak\n"
                 "(increments on the 1 g trim; peak = max |F(t)| of the SAS-only aircraft)")
    return fig


def plot_total_absorbed(t: np.ndarray, histories: Mapping[str, np.ndarray], styles: Mapping[str, Style],
                        load: str, mass_case: str, reference: str = REFERENCE, highlight: str | None = None):
    """Fig. 13: load, its derivative, and ``|dF/dt|`` with its area (Eq. 27).

    The area is the total variation of the samples (exact for the piecewise-linear
    history), the same number as :func:`dzvload.metrics.total_absorbed`.

    Parameters
    ----------
    t : array_like
        Time [s].
    histories : mapping
        ``{controller: load history}`` [N or N·m].
    styles : mapping
        ``{controller: Style}``.
    load : str
        Load name (``Fx`` ... ``Mz``).
    mass_case : str
        For the title.
    reference : str
        Controller the reductions are taken against.
    highlight : str, optional
        Controller whose area is shaded beside the reference's (default: the one in the
        paper's DZV colour); the others are lines only, their totals in the legend.

    Returns
    -------
    matplotlib.figure.Figure
    """
    unit = _LOAD_UNIT[load]
    fig = _new_figure(7.2, 6.6)
    ax_f, ax_d, ax_a = fig.subplots(3, 1, sharex=True)
    tm = 0.5 * (t[1:] + t[:-1])
    totals = {c: float(np.sum(np.abs(np.diff(y)))) for c, y in histories.items()}
    ref_total = totals.get(reference)
    if highlight is None:  # the controller drawn in the paper's DZV colour, else the first one
        highlight = next((c for c in histories if styles[c].color == _KIND_COLOURS["dzv"]),
                         next((c for c in histories if c != reference), None))
    filled = {reference, highlight}
    handles = {}
    for c, y in histories.items():
        st = styles[c]
        d = np.diff(y) / np.diff(t) / 1e3
        (h,) = ax_f.plot(t, y / 1e3, color=st.color, lw=st.linewidth, zorder=st.zorder)
        ax_d.plot(tm, d, color=st.color, lw=st.linewidth * 0.8, zorder=st.zorder)
        ax_a.plot(tm, np.abs(d), color=st.color, lw=st.linewidth * 0.8, zorder=st.zorder)
        if c in filled:
            ax_a.fill_between(tm, np.abs(d), color=st.color, alpha=0.18, lw=0)
        handles[c] = h
    ax_f.set_ylabel(f"{_LOAD_TEX[load]} [{unit}]")
    ax_f.set_title(f"(a) {_LOAD_TEX[load]}(t)", loc="left")
    ax_d.set_ylabel(f"d{_LOAD_TEX[load]}/dt [{unit}/s]")
    ax_d.set_title("(b) derivative", loc="left")
    ax_a.set_ylabel(f"|d{_LOAD_TEX[load]}/dt| [{unit}/s]")
    names = " and ".join(styles[c].name for c in histories if c in filled)
    ax_a.set_title(f"(c) absolute derivative; shaded area = total absorbed load (Eq. 27), shown for {names}",
                   loc="left")
    ax_a.set_xlabel("time t [s]")
    ax_a.set_xlim(*_active_window(t, list(histories.values())))
    labels = []
    for c in histories:
        txt = f"{styles[c].label}: {totals[c] / 1e3:.4g} {unit}"
        if c != reference and ref_total:
            txt += f" ({100.0 * (ref_total - totals[c]) / ref_total:+.1f} % reduction)"
        labels.append(txt)
    _legend_below(fig, [handles[c] for c in histories], labels, ncol=1)
    fig.suptitle(f"{mass_case_label(mass_case)}: total absorbed {_LOAD_TEX[load]} = ∫|d{_LOAD_TEX[load]}/dt| dt")
    return fig


def plot_rigid_body(t: np.ndarray, responses: Mapping[str, Mapping[str, np.ndarray]], styles: Mapping[str, Style],
                    mass_case: str):
    """Fig. A.14: eta_z law [m/s²], pitch rate [deg/s] and pitch angle [deg].

    Parameters
    ----------
    t : array_like
        Time [s].
    responses : mapping
        ``{controller: {"eta_z_law": m/s², "q": rad/s, "theta": rad}}``.
    styles : mapping
        ``{controller: Style}``.
    mass_case : str
        For the title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = _new_figure(7.2, 6.6)
    axes = fig.subplots(3, 1, sharex=True)
    spec = [("eta_z_law", 1.0, "$\\eta_z$ law [m/s²]", "(a) $\\eta_z$ law (Eq. 17)"),
            ("q", np.degrees(1.0), "pitch rate q [deg/s]", "(b) pitch rate"),
            ("theta", np.degrees(1.0), "pitch angle θ [deg]", "(c) pitch angle")]
    handles = {}
    for ax, (sig, k, ylab, title) in zip(axes, spec):
        series = {c: v[sig] * k for c, v in responses.items() if sig in v}
        handles.update(_plot_lines(ax, t, series, styles))
        ax.set_ylabel(ylab)
        ax.set_title(title, loc="left")
    axes[-1].set_xlabel("time t [s]")
    axes[-1].set_xlim(*_active_window(t, [v[s] for v in responses.values() for s in ("eta_z_law", "q") if s in v]))
    order = [c for c in responses if c in handles]
    _legend_below(fig, [handles[c] for c in order], [styles[c].label for c in order], ncol=2)
    fig.suptitle(f"{mass_case_label(mass_case)}: $\\eta_z$ law, pitch rate and pitch angle (increments on the 1 g trim)")
    return fig


def plot_sensitivity(ratio: np.ndarray, curves: Mapping[str, np.ndarray], styles: Mapping[str, Style],
                     mode_ratios: Mapping[str, Sequence[float]], omega0: float):
    """Residual vibration of the shapers against w/w0, with the mass cases' modes in a strip above.

    Parameters
    ----------
    ratio : array_like
        Frequency ratio w/w0 [-].
    curves : mapping
        ``{controller: residual vibration [%]}`` on *ratio*.
    styles : mapping
        ``{controller: Style}``.
    mode_ratios : mapping
        ``{mass_case: [w_mode / w0, ...]}`` (elastic modes of each mass case).
    omega0 : float
        The reference frequency w0 [rad/s] (a secondary axis shows w in rad/s).

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = _new_figure(7.2, 5.6)
    ax_m, ax = fig.subplots(2, 1, sharex=True, height_ratios=[0.09 * max(len(mode_ratios), 4), 3.0])
    handles = _plot_lines(ax, ratio, curves, styles)
    ax.axhline(5.0, color="0.5", lw=0.8, ls="--")
    ax.text(ratio[-1], 5.0, "5 % ", va="bottom", ha="right", fontsize=7, color="0.4")
    ax.set_ylabel("residual vibration V [%]")
    ax.set_xlim(ratio[0], ratio[-1])
    ymax = max(float(np.nanmax(v)) for v in curves.values()) if curves else 100.0
    ax.set_ylim(0.0, min(max(ymax * 1.05, 10.0), 105.0))
    ax.set_xlabel(f"frequency ratio ω/ω₀ [-] (ω₀ = {omega0:.4g} rad/s)")
    names = list(mode_ratios)
    for i, mc in enumerate(names):
        rs = [r for r in mode_ratios[mc] if ratio[0] <= r <= ratio[-1]]
        ax_m.plot(rs, [i] * len(rs), ls="none", marker="|", ms=9, mew=1.6, color="0.25")
        for r in rs:
            ax.axvline(r, color="0.6", lw=0.5, ls=":", zorder=0)
    ax_m.set_yticks(range(len(names)), [f"MC {m}" if str(m).isdigit() else str(m) for m in names], fontsize=7)
    ax_m.set_ylim(len(names) - 0.4, -0.6)
    ax_m.grid(axis="y", visible=False)
    sec = ax_m.secondary_xaxis("top", functions=(lambda r: r * omega0, lambda w: w / omega0))
    sec.set_xlabel("ω [rad/s]: elastic modes of each mass case (aircraft in its loop)")
    order = [c for c in curves if c in handles]
    _legend_below(fig, [handles[c] for c in order], [styles[c].label for c in order], ncol=1)
    fig.suptitle("Shaper sensitivity: residual vibration of a mode at ω, design damping\n"
                 "(0 % = mode cancelled, 100 % = as without a shaper)")
    return fig


def plot_reductions(table: Mapping[str, Mapping[str, Mapping[str, Sequence[float]]]], styles: Mapping[str, Style],
                    titles: Mapping[str, str]):
    """Grouped bars: average reduction [%] per load and controller, whiskers = mass-case range.

    Parameters
    ----------
    table : mapping
        ``{panel: {controller: {load: [reduction per mass case, %]}}}``.
    styles : mapping
        ``{controller: Style}``.
    titles : mapping
        ``{panel: title}``.

    Returns
    -------
    matplotlib.figure.Figure
    """
    panels = list(table)
    fig = _new_figure(7.2, 2.5 * len(panels) + 0.8)
    axes = np.atleast_1d(fig.subplots(len(panels), 1, sharex=True, squeeze=False)).ravel()
    handles = {}
    for ax, panel in zip(axes, panels):
        ctrls = list(table[panel])
        width = 0.8 / max(len(ctrls), 1)
        x = np.arange(len(LOADS))
        for i, c in enumerate(ctrls):
            vals = [np.asarray(table[panel][c].get(ld, []), dtype=float) for ld in LOADS]
            mean = np.array([np.mean(v) if v.size else np.nan for v in vals])
            lo = np.array([mean[j] - np.min(v) if v.size else 0 for j, v in enumerate(vals)])
            hi = np.array([np.max(v) - mean[j] if v.size else 0 for j, v in enumerate(vals)])
            st = styles[c]
            h = ax.bar(x - 0.4 + width * (i + 0.5), mean, width * 0.92, color=st.color, yerr=[lo, hi],
                       error_kw={"elinewidth": 0.7, "capsize": 1.5, "ecolor": "0.25"})
            handles[c] = h
        ax.axhline(0.0, color="0.2", lw=0.8)
        ax.set_ylabel("reduction [%]")
        ax.set_title(titles.get(panel, panel), loc="left")
        ax.grid(axis="x", visible=False)
    axes[-1].set_xticks(np.arange(len(LOADS)), [_LOAD_TEX[ld] for ld in LOADS])
    order = [c for c in styles if c in handles]
    _legend_below(fig, [handles[c] for c in order], [styles[c].label for c in order], ncol=2)
    fig.suptitle("Average reduction against the SAS-only aircraft (bar: mean over mass cases; whisker: min to max)")
    return fig


# ============================================================================ from a results directory
class FigureUnavailable(Exception):
    """A figure cannot be drawn from these results (the reason is its message)."""


@dataclass
class Drawn:
    """One drawn figure: its name, file stem, caption, written path and PNG bytes."""

    name: str
    stem: str
    caption: str
    path: Path
    png: bytes


class _Context:
    """What the figure builders share: the results, styles, chosen mass cases, resolved study."""

    def __init__(self, results: Results, mass_cases: Sequence[str] | None, resolved: Any = None):
        self.results = results
        self.reference = _reference_label(results)
        info = results.resolved.get("controllers") if isinstance(results.resolved, dict) else None
        descriptions, labels = _controller_descriptions(info, results.controllers, self.reference)
        report = results.resolved.get("report") if isinstance(results.resolved, dict) else None
        roles = report.get("roles") if isinstance(report, dict) else None
        self.styles = controller_styles(results.controllers, descriptions, labels,
                                        roles if isinstance(roles, dict) else None)
        self.mass_cases = _choose_mass_cases(results.mass_cases, mass_cases)
        self._resolved: Any = resolved
        self._resolve_error: str | None = None
        self._plant_w: np.ndarray | None = None
        self._plant_g: dict[str, np.ndarray] = {}

    def plant_responses(self, w: np.ndarray) -> dict[str, np.ndarray]:
        """Elevator -> eta_z law of every mass case on *w* (computed once for the figures that share *w*)."""
        if self._plant_w is None or not np.array_equal(self._plant_w, w):
            self._plant_g = _plant_responses(self.resolved(), w)
            self._plant_w = np.array(w, copy=True)
        return self._plant_g

    # per-mass-case figures use this mass case when only one is drawn
    @property
    def focus_case(self) -> str:
        mcs = self.mass_cases
        return mcs[len(mcs) // 2]

    def resolved(self):
        """The study re-resolved (plants, elements; :func:`dzvload.run.resolve_results`); FigureUnavailable if not possible."""
        if self._resolved is None and self._resolve_error is None:
            try:
                self._resolved = _resolve_study(self.results)
            except (DzvloadError, ImportError, FileNotFoundError) as exc:
                self._resolve_error = f"the study could not be re-resolved ({exc})"
        if self._resolve_error is not None:
            raise FigureUnavailable(self._resolve_error)
        return self._resolved


def _reference_label(results: Results) -> str:
    ctrls = results.resolved.get("controllers") if isinstance(results.resolved, dict) else None
    for c in ctrls if isinstance(ctrls, list) else []:
        if isinstance(c, dict) and c.get("type") == "none" and str(c.get("label")) in results.controllers:
            return str(c["label"])
    if REFERENCE in results.controllers:
        return REFERENCE
    return results.controllers[0] if results.controllers else REFERENCE


def _controller_descriptions(info: Any, names: Sequence[str], reference: str):
    """``({name: description}, {name: legend label})`` from study_resolved.json's controllers."""
    descriptions: dict[str, Mapping] = {}
    labels: dict[str, str] = {}
    items: list = []
    if isinstance(info, list):
        items = [c for c in info if isinstance(c, dict)]
    elif isinstance(info, dict):
        items = [{"label": k, **v} if isinstance(v, dict) else {"label": k} for k, v in info.items()]
    for c in items:
        name = str(c.get("label", c.get("name", "")))
        if name:
            descriptions[name] = c
            labels[name] = describe_controller(name, c, reference)
    for name in names:
        labels.setdefault(name, "SAS only (no feed-forward)" if name == reference else name)
    return descriptions, labels


def _fmt_num(v: Any) -> str:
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
    return f"{sym}={_fmt_num(val)}"


def _stage_text(d: Mapping[str, Any]) -> str:
    typ, kind = d.get("type"), d.get("kind")
    head = str(kind or typ)
    bits = []
    if "omega" in d:
        bits.append(f"{_fmt_num(float(d['omega']))} rad/s")
    if "zeta" in d:
        bits.append(f"ζ={_fmt_num(float(d['zeta']))}")
    bits += [_param_text(k, v) for k, v in (d.get("params") or {}).items()]
    if typ == "shaper_params":
        bits += [f"A={_fmt_num(float(d['A']))}", f"T={_fmt_num(float(d['T']))} s", f"α={_fmt_num(float(d['alpha']))}"]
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
            omegas = " and ".join(_fmt_num(float(s["omega"])) for s in stages)
            extra = [f"ζ={_fmt_num(float(s0['zeta']))}"] if "zeta" in s0 else []
            extra += [_param_text(k, v) for k, v in (s0.get("params") or {}).items()]
            parts.append(f"cascade of {len(stages)} {s0.get('kind') or s0.get('type')} {s0.get('type')}s, "
                         f"ω={omegas} rad/s" + "".join(f", {x}" for x in extra))
        else:
            parts.append("cascade " + " × ".join(_stage_text(s) for s in stages))
    elif typ:
        parts.append(str(typ))
    if "omega" in d:
        parts.append(f"ω={_fmt_num(float(d['omega']))} rad/s")
    if "zeta" in d:
        parts.append(f"ζ={_fmt_num(float(d['zeta']))}")
    parts += [_param_text(k, v) for k, v in (d.get("params") or {}).items()]
    if typ == "shaper_params":
        parts += [f"A={_fmt_num(float(d['A']))}", f"T={_fmt_num(float(d['T']))} s", f"α={_fmt_num(float(d['alpha']))}"]
    if own:  # "Butterworth filter, ω=5.94 rad/s" rather than "Butterworth: butterworth filter, ..."
        return f"{name} {typ}" + "".join(f", {p}" for p in parts)
    return f"{name}: " + ", ".join(parts) if parts else name


def _choose_mass_cases(available: Sequence[str], wanted: Sequence[str] | None) -> list[str]:
    if wanted:
        bad = [str(m) for m in wanted if str(m) not in available]
        if bad:
            raise InputError("--mass-case", bad[0], f"one of the results' mass cases: {', '.join(available)}")
        return [str(m) for m in wanted]
    chosen = [m for m in DEFAULT_MASS_CASES if m in available]
    if chosen:
        return chosen
    if len(available) <= 3:
        return list(available)
    return [available[0], available[len(available) // 2], available[-1]]


def _resolve_study(results: Results):
    """Re-resolve plants and feed-forward elements from the saved study (no simulation)."""
    from dzvload.run import resolve_results

    return resolve_results(results.root, check=False)


# ---------------------------------------------------------------------------- builders
def _need(ctx: _Context, mass_case: str, signals: Sequence[str]) -> dict[str, dict[str, np.ndarray]]:
    """``{controller: {signal: history}}`` of one mass case, only the controllers that have them."""
    out: dict[str, dict[str, np.ndarray]] = {}
    for c in ctx.results.controllers:
        got = {s: ctx.results.signal(mass_case, c, s) for s in signals}
        got = {s: v for s, v in got.items() if v is not None}
        if got:
            out[c] = got
    if ctx.reference not in out:
        missing = ", ".join(signals)
        raise FigureUnavailable(f"no recorded {missing} of the reference '{ctx.reference}' for mass case {mass_case}")
    return out


def _build_loads(ctx: _Context):
    items = []
    for mc in ctx.mass_cases:
        loads = _need(ctx, mc, LOADS)
        fig = plot_loads(ctx.results.time, loads, ctx.styles, mc, ctx.reference)
        items.append((f"loads_mc{mc}", fig, f"{mass_case_label(mc)}: wing-root forces and moments normalised to the "
                      f"SAS-only peak (cf. paper Figs. 10-12)."))
    return items


def most_oscillatory_load(results: Results, mass_case: str, reference: str) -> str:
    """The wing-root load whose reference response oscillates most (largest oscillation index).

    The oscillation index is :func:`dzvload.metrics.oscillation_index` (total variation over
    twice the range, minus 1); ties go to the first load of Fx ... Mz.
    """
    from dzvload.metrics import oscillation_index

    best, best_val = LOADS[0], -np.inf
    for load in LOADS:
        y = results.signal(mass_case, reference, load)
        if y is not None:
            v = float(oscillation_index(y))
            if np.isfinite(v) and v > best_val:
                best, best_val = load, v
    return best


def _build_total_absorbed(ctx: _Context, load: str | None = None):
    mc = ctx.focus_case
    load = load or most_oscillatory_load(ctx.results, mc, ctx.reference)
    hist = {c: v[load] for c, v in _need(ctx, mc, [load]).items()}
    fig = plot_total_absorbed(ctx.results.time, hist, ctx.styles, load, mc, ctx.reference)
    return [(f"total_absorbed_{load}_mc{mc}", fig,
             f"{mass_case_label(mc)}: construction of the total absorbed {load} (Eq. 27, cf. paper Fig. 13, which "
             f"shows Fx); {load} is the most oscillatory wing-root load of the SAS-only aircraft here.")]


def _build_rigid_body(ctx: _Context):
    mc = ctx.focus_case
    resp = _need(ctx, mc, ["eta_z_law", "q", "theta"])
    fig = plot_rigid_body(ctx.results.time, resp, ctx.styles, mc)
    return [(f"rigid_body_mc{mc}", fig, f"{mass_case_label(mc)}: η_z law, pitch rate and pitch angle "
             "(cf. paper Fig. A.14).")]


def _peak_metric(results: Results) -> str:
    met = results.resolved.get("metrics") if isinstance(results.resolved, dict) else None
    total = isinstance(met, dict) and met.get("peak") == "total"
    return "peak_total_reduction" if total else "peak_reduction"


def reduction_table(results: Results, reference: str, wohler_m: float = 4.0) -> dict[str, dict[str, dict[str, list[float]]]]:
    """Per-mass-case reductions [%] of the wing-root loads, for :func:`plot_reductions`.

    Peak (Eq. 26; incremental or total as the study's ``metrics.peak`` says) and total
    absorbed (Eq. 27) reductions are read from ``metrics.csv``, the numbers of Tables
    A.2/A.3. The damage-equivalent-load reductions are read from it too when the run
    wrote ``del_reduction`` rows, and otherwise computed from the time histories
    (rainflow, Wöhler exponent *wohler_m*, ``N_eq = 1``).

    Parameters
    ----------
    results : Results
    reference : str
        The SAS-only controller.
    wohler_m : float
        Wöhler exponent of the computed DEL [-].

    Returns
    -------
    dict
        ``{"peak" | "total_absorbed" | "del": {controller: {load: [% per mass case]}}}``.
    """
    from dzvload.fatigue import damage_equivalent_load, reduction_percent

    df = None
    path = results.root / "metrics.csv"
    if path.is_file():
        from dzvload.report.tables import read_metrics_csv

        df = read_metrics_csv(path)
    lookup: dict[tuple[str, str, str, str], float] = {}
    if df is not None:
        for r in df.itertuples(index=False):
            lookup[(str(r.metric), str(r.mass_case), str(r.controller), str(r.signal))] = float(r.value)
    metric_of = {"peak": _peak_metric(results), "total_absorbed": "absorbed_reduction", "del": "del_reduction"}
    ctrls = [c for c in results.controllers if c != reference]
    out: dict[str, dict[str, dict[str, list[float]]]] = {k: {} for k in metric_of}
    for key, metric in metric_of.items():
        for c in ctrls:
            per_load: dict[str, list[float]] = {}
            for load in LOADS:
                vals = [lookup[(metric, mc, c, load)] for mc in results.mass_cases if (metric, mc, c, load) in lookup]
                if not vals and key == "del":
                    for mc in results.mass_cases:
                        y, r = results.signal(mc, c, load), results.signal(mc, reference, load)
                        if y is not None and r is not None:
                            vals.append(reduction_percent(damage_equivalent_load(r, m=wohler_m),
                                                          damage_equivalent_load(y, m=wohler_m)))
                if vals:
                    per_load[load] = vals
            if per_load:
                out[key][c] = per_load
    return {k: v for k, v in out.items() if v}


def _build_reductions(ctx: _Context):
    table = reduction_table(ctx.results, ctx.reference)
    if not table:
        raise FigureUnavailable("no wing-root load reductions in metrics.csv or the time histories")
    basis = "total load" if _peak_metric(ctx.results) == "peak_total_reduction" else "incremental load"
    titles = {"peak": f"(a) peak {basis}, Eq. 26 (Table A.2)",
              "total_absorbed": "(b) total absorbed load, Eq. 27 (Table A.3)",
              "del": "(c) damage-equivalent load (rainflow, Wöhler m = 4, N_eq = 1 per run)"}
    styles = {c: s for c, s in ctx.styles.items() if c != ctx.reference}
    fig = plot_reductions(table, styles, titles)
    return [("reductions", fig, "Average reduction of the wing-root loads against the SAS-only aircraft over the "
             "mass cases (bars), with the range over the mass cases (whiskers); beyond the paper: panel (c), fatigue.")]


def _build_design_graph(ctx: _Context):
    from dzvload.shapers.distributed import FIG1_ALPHAS, design_graph

    zetas = [i / 100 for i in range(96)]  # 0 ... 0.95
    rows = design_graph(zetas, FIG1_ALPHAS)
    data: dict[float, dict[str, np.ndarray]] = {}
    for alpha in FIG1_ALPHAS:
        sel = [r for r in rows if r["alpha"] == alpha]
        data[float(alpha)] = {"zeta": np.array([r["zeta"] for r in sel]), "A": np.array([r["A"] for r in sel]),
                              "Tw0": np.array([r["T_omega0"] for r in sel])}
    fig = plot_design_graph(data)
    return [("design_graph", fig, "Design graph of the D^α ZV shapers: gain A and normalised delay T·ω₀ "
             "against the damping ratio ζ of the cancelled mode, α = 0 (DZV) … 1 (ZV) (cf. paper Fig. 1).")]


#: Elastic modes: lightly damped oscillatory poles of a plant or loop (zeta below this) ...
ELASTIC_ZETA = 0.3
#: ... above this frequency [rad/s] (phugoid and short period of a transport aircraft lie below).
ELASTIC_MIN_OMEGA = 2.0


def elastic_modes(plant, min_omega: float = ELASTIC_MIN_OMEGA, max_zeta: float = ELASTIC_ZETA) -> list[float]:
    """Frequencies [rad/s] of the plant's elastic modes: its lightly damped oscillatory poles.

    A pole pair counts when ``zeta < max_zeta`` and ``omega >= min_omega``: the phugoid is
    lightly damped too but slow, the short period is fast enough but well damped.

    Parameters
    ----------
    plant : Plant
        Open-loop plant (``poles()`` or ``A``).
    min_omega : float
        Lower frequency bound [rad/s] (leaves the phugoid out).
    max_zeta : float
        Largest damping ratio of a marked mode [-].

    Returns
    -------
    list of float
        Sorted natural frequencies [rad/s].
    """
    poles = plant.poles() if hasattr(plant, "poles") else np.linalg.eigvals(np.asarray(plant.A))
    out = []
    for p in np.asarray(poles, dtype=complex):
        if p.imag > 1e-9:
            w = abs(p)
            if -p.real / w < max_zeta and w >= min_omega:
                out.append(float(w))
    return sorted(out)


def _frequency_grid(modes: Iterable[float]) -> np.ndarray:
    w = np.logspace(-1, 2, 1500)
    return np.unique(np.concatenate([w, np.asarray(list(modes), dtype=float)]))


def _design_frequency(ctrl) -> float | None:
    """The frequency an element was designed for [rad/s]: ``omega`` of its spec, else its cancelled mode."""
    omega = getattr(ctrl.spec, "omega", None)
    if omega is not None:
        return float(omega)
    el = ctrl.element
    mode = el.cancelled_mode() if el is not None and hasattr(el, "cancelled_mode") else None
    return float(mode.omega) if mode is not None else None


def _design_frequencies(ctrl) -> list[float]:
    """Every mode an element acts on [rad/s]: a shaper's cancelled modes (all stages), a filter's omega."""
    el = ctrl.element
    if el is not None and hasattr(el, "cancelled_modes"):
        return sorted(float(m.omega) for m in el.cancelled_modes())
    w = _design_frequency(ctrl)
    return [w] if w else []


def _loop_modes(mc) -> list[float]:
    """Elastic modes [rad/s] of a mass case's loop (SAS/CAS, actuator limits removed): the
    modes the feed-forward element ahead of the loop meets (the paper's "original aircraft")."""
    from types import SimpleNamespace

    return elastic_modes(SimpleNamespace(A=mc.loop.linear_matrices()[0]))


def _modes_by_case(ctx: _Context, res) -> dict[str, list[float]]:
    return {mc.id: _loop_modes(mc) for mc in res.mass_cases}


def _plant_responses(res, w: np.ndarray) -> dict[str, np.ndarray]:
    """Pilot signal -> eta_z law of every mass case's loop (the study's SAS/CAS with the actuator,
    its limits removed: :meth:`dzvload.sim.ClosedLoop.linear_matrices`), exact on *w*."""
    out = {}
    w = np.asarray(w, dtype=float)
    for mc in res.mass_cases:
        if "eta_z_law" not in mc.plant.outputs:
            raise FigureUnavailable(f"the model of mass case {mc.id} has no eta_z law (Eq. 17: nz_tip_left, "
                                    "nz_tip_right and nz_cg, or eta_z_law itself)")
        a, b, c, d = mc.loop.linear_matrices()
        j = list(mc.plant.outputs).index("eta_z_law")
        x = np.linalg.solve(1j * w[:, None, None] * np.eye(a.shape[0]) - a, np.broadcast_to(b[:, :1], (w.size,) + b[:, :1].shape))
        out[mc.id] = (x[:, :, 0] @ c[j]) + d[j, 0]
    return out


def _element_responses(res, w: np.ndarray) -> dict[str, np.ndarray]:
    out = {}
    for c in res.controllers:
        out[c.label] = np.ones(w.shape, dtype=complex) if c.element is None else np.asarray(c.element.freqresp(w))
    return out


def _build_plant_freqresp(ctx: _Context):
    res = ctx.resolved()
    modes = _modes_by_case(ctx, res)
    w = _frequency_grid(m for ms in modes.values() for m in ms)
    fig = plot_plant_freqresp(w, ctx.plant_responses(w), modes)
    return [("plant_freqresp", fig, "Frequency response from the pilot's elevator command to the η_z law (Eq. 17) of "
             "the aircraft in its loop (SAS/CAS and actuator, limits removed: the paper's original aircraft), every "
             "mass case; triangles mark the elastic modes of the loop (cf. paper Fig. 7).")]


def _build_freqresp(ctx: _Context):
    res = ctx.resolved()
    modes = _modes_by_case(ctx, res)
    w = _frequency_grid(m for ms in modes.values() for m in ms)
    ff = _element_responses(res, w)
    fig = plot_freqresp_with_controllers(w, ctx.plant_responses(w), ff, modes, ctx.styles)
    return [("freqresp", fig, "|G(jω)·FF(jω)| from the pilot's elevator command to the η_z law with each feed-forward "
             "element ahead of the loop (SAS/CAS and actuator, limits removed), every mass case; dotted lines: elastic "
             "modes of the loop (cf. paper Fig. 9).")]


def _build_controllers(ctx: _Context):
    res = ctx.resolved()
    designs = sorted({round(f, 6) for c in res.controllers for f in _design_frequencies(c)})
    w = _frequency_grid(designs)
    mc = ctx.focus_case
    t = ctx.results.time
    outputs = {}
    computed = None
    for c in res.controllers:
        y = ctx.results.signal(mc, c.label, "feedforward")
        if y is None:
            if computed is None:
                from dzvload.run import feedforward_outputs

                computed = feedforward_outputs(res)
            y = np.interp(t, res.time, computed[c.label])
        outputs[c.label] = y
    pilot = ctx.results.signal(mc, ctx.reference, "pilot")
    if pilot is None:
        pilot = np.interp(t, res.time, res.pilot)
    fig = plot_controllers(t, pilot, outputs, w, _element_responses(res, w), ctx.styles, designs)
    return [("controllers", fig, "Feed-forward elements: (a) output for the study's manoeuvre; (b) exact magnitude "
             "and (c) phase delay of FF(jω), delays included (cf. paper Fig. 8).")]


def _build_sensitivity(ctx: _Context):
    res = ctx.resolved()
    shapers = [c for c in res.controllers if c.element is not None and hasattr(c.element, "sensitivity")]
    if not shapers:
        raise FigureUnavailable("the study has no shaper")
    # one reference frequency for all: the design frequency of the shaper in the DZV colour,
    # else the lowest design frequency
    designs = {c.label: _design_frequency(c) for c in shapers}
    main = [c.label for c in shapers if ctx.styles[c.label].color == _KIND_COLOURS["dzv"] and designs[c.label]]
    omega0 = designs[main[0]] if main else min(w for w in designs.values() if w)
    modes = {mc.id: [w / omega0 for w in _loop_modes(mc)] for mc in res.mass_cases}
    second = [ms[1] for ms in modes.values() if len(ms) > 1]
    hi = min(max(1.6, 1.15 * max(second)) if second else 1.6, 4.0)
    ratio = np.linspace(0.4, hi, 1201)
    curves = {c.label: 100.0 * np.asarray(c.element.sensitivity(ratio, omega0=omega0)) for c in shapers}
    fig = plot_sensitivity(ratio, curves, ctx.styles, modes, omega0)
    return [("sensitivity", fig, "Residual vibration of each shaper of the study against the frequency of the mode "
             f"(design damping, ω₀ = {omega0:.4g} rad/s), with the elastic mode frequencies of every mass case above.")]


# ============================================================================ entry point
_BUILDERS: dict[str, Callable[[_Context], list]] = {
    "design_graph": _build_design_graph,
    "plant_freqresp": _build_plant_freqresp,
    "freqresp": _build_freqresp,
    "controllers": _build_controllers,
    "loads": _build_loads,
    "total_absorbed": _build_total_absorbed,
    "rigid_body": _build_rigid_body,
    "sensitivity": _build_sensitivity,
    "reductions": _build_reductions,
}


def draw_all(results_dir: str | Path, figures: Iterable[str] | None = None, fmt: str = "png",
             mass_cases: Sequence[str] | None = None, html: bool = True, resolved: Any = None) -> list[Path]:
    """Draw the figures of a results directory into ``<results>/figures/`` (and report.html).

    Parameters
    ----------
    results_dir : str or Path
        Results directory (``dzvload run`` passes its temporary directory before moving it).
    figures : iterable of str, optional
        Names from :data:`FIGURES`; default all of them. A figure asked for by name that
        cannot be drawn is an error; with the default, such a figure is left out and the
        reason is given in report.html.
    fmt : str
        ``png`` (default), ``svg`` or ``pdf``.
    mass_cases : sequence of str, optional
        Mass cases of the per-mass-case figures (default 1, 4, 7 where present; the middle
        one of them for the single-mass-case figures).
    html : bool
        Write ``report.html`` (only when all figures are drawn).
    resolved : dzvload.run.Resolved, optional
        The resolved study of these results, to save re-resolving it from
        ``study_resolved.json`` (plants and elements are only read, never changed).

    Returns
    -------
    list of Path
        The files written, in drawing order (report.html last).

    Raises
    ------
    InputError
        Not a results directory, unknown figure name or format, unknown mass case, or a
        figure asked for by name that these results cannot give.
    """
    if fmt not in FORMATS:
        raise InputError("--format", fmt, f"one of {', '.join(FORMATS)}")
    explicit = figures is not None
    names = list(dict.fromkeys(figures)) if explicit else list(FIGURES)
    for name in names:
        if name not in FIGURES:
            raise InputError("--figure", name, f"one of {', '.join(FIGURES)}")
    results = load_results(results_dir)
    ctx = _Context(results, mass_cases, resolved)
    outdir = results.root / "figures"
    outdir.mkdir(exist_ok=True)
    if not explicit:  # a full redraw replaces every figure: no stale file of another selection stays
        for old in sorted(outdir.iterdir()):
            if old.is_file() and old.suffix.lstrip(".") in FORMATS:
                old.unlink()
    drawn: list[Drawn] = []
    skipped: dict[str, str] = {}
    import matplotlib

    with matplotlib.rc_context(_RC):
        for name in names:
            try:
                items = _BUILDERS[name](ctx)
            except FigureUnavailable as exc:
                if explicit:
                    raise InputError("--figure", name, f"a figure these results can give: {exc}") from None
                skipped[name] = str(exc)
                continue
            for stem, fig, caption in items:
                path = save_figure(fig, outdir / stem, fmt)
                png = b""
                if html and not explicit:
                    png = path.read_bytes() if fmt == "png" else figure_png_bytes(fig)
                drawn.append(Drawn(name, stem, caption, path, png))
    written = [d.path for d in drawn]
    if html and not explicit:
        from dzvload.report.html import write_report

        written.append(write_report(results.root, drawn, skipped, styles=ctx.styles, reference=ctx.reference))
    return written
