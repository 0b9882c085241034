"""The figures themselves: each function takes arrays and styles and returns a matplotlib
``Figure`` (Agg, no pyplot state); nothing is read or computed beyond what is drawn.
Saving is byte-reproducible (:func:`save_figure`: no timestamps or version strings).
Quantities are shown in kN, kN·m, deg, deg/s; SI inside.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from dzvload.errors import InputError
from dzvload.report.styles import KIND_COLOURS, LOAD_TEX, LOAD_UNIT, LOADS, REFERENCE, Style, mass_case_label

FORMATS = ("png", "svg", "pdf")


_SAVE_METADATA = {
    "png": {"Software": None},
    "svg": {"Date": None, "Creator": None},
    "pdf": {"CreationDate": None, "ModDate": None, "Creator": None, "Producer": None},
}


RC = {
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


def new_figure(width: float, height: float):
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), dpi=_DPI, layout="constrained")


def legend_below(fig, handles, labels, ncol: int | None = None) -> None:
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


def plain_log_ticks(ax, lo: float, hi: float) -> None:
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


def plot_lines(ax, x, series: Mapping[str, np.ndarray], styles: Mapping[str, Style]):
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

    target = path.with_suffix(f".{fmt}")
    target.write_bytes(figure_bytes(fig, fmt))
    return target


def figure_bytes(fig, fmt: str) -> bytes:
    """The figure's file in format *fmt* (``png``, ``svg``, ``pdf``) with fixed metadata."""
    import matplotlib

    if fmt not in FORMATS:
        raise InputError("--format", fmt, f"one of {', '.join(FORMATS)}")
    buf = io.BytesIO()
    with matplotlib.rc_context(RC):
        fig.savefig(buf, format=fmt, metadata=_SAVE_METADATA[fmt], dpi=_DPI)
    return buf.getvalue()


def figure_png_bytes(fig) -> bytes:
    """The figure as PNG bytes with fixed metadata (for embedding in the HTML report)."""
    return figure_bytes(fig, "png")


def to_db(h: np.ndarray) -> np.ndarray:
    mag = np.abs(np.asarray(h, dtype=complex))
    with np.errstate(divide="ignore"):
        return 20.0 * np.log10(np.maximum(mag, 1e-300))


def mark_modes(ax, modes: Sequence[float], color: str = "0.45", annotate: int = 2) -> None:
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
    fig = new_figure(7.0, 3.6)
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
    legend_below(fig, handles, labels, ncol=3)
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

    fig = new_figure(7.2, 4.0)
    ax, axz = fig.subplots(1, 2, width_ratios=[1.25, 1])
    cmap = matplotlib.colormaps["viridis"]
    names = list(responses)
    for i, mc in enumerate(names):
        c = cmap(i / max(len(names) - 1, 1) * 0.85)
        db = to_db(responses[mc])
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
        plain_log_ticks(axz, lo, hi)
        sel = (w >= lo) & (w <= hi)
        vals = np.concatenate([to_db(responses[mc])[sel] for mc in names])
        axz.set_ylim(np.min(vals) - 3, np.max(vals) + 4)
        ax.axvspan(lo, hi, color="0.92", zorder=0)
    axz.set_xlabel("frequency ω [rad/s]")
    axz.set_title("(b) zoom on the first two elastic modes (▼)", loc="left")
    handles, labels = ax.get_legend_handles_labels()
    legend_below(fig, handles, labels, ncol=min(len(names), 4))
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
    fig = new_figure(7.2, 1.9 * nrow + 0.8)
    axes = np.atleast_1d(fig.subplots(nrow, ncol, sharex=True, sharey=True, squeeze=False)).ravel()
    handles = {}
    all_db = []
    for ax, mc in zip(axes, names):
        series = {ctrl: to_db(plants[mc] * ff) for ctrl, ff in elements.items()}
        all_db.append(np.concatenate(list(series.values())))
        handles.update(plot_lines(ax, w, series, styles))
        ax.set_xscale("log")
        mark_modes(ax, modes.get(mc, []))
        ax.set_title(mass_case_label(mc), loc="left")
    top = max(np.max(d) for d in all_db)
    # the lowest in-band response of the reference (the aircraft without feed-forward) stays in view
    low = min(float(np.min(to_db(plants[mc]))) for mc in names)
    for ax in axes[:n]:
        ax.set_ylim(max(low, top - 90.0) - 6.0, top + 14.0)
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
    legend_below(fig, [handles[c] for c in elements], [styles[c].label for c in elements], ncol=2)
    fig.suptitle("Pilot command → $\\eta_z$ law with each feed-forward element, |G(jω)·FF(jω)| in dB re 1 (m/s²)/rad\n"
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
    fig = new_figure(7.2, 6.4)
    gs = fig.add_gridspec(2, 2, height_ratios=[1.0, 1.0])
    ax_t = fig.add_subplot(gs[0, :])
    ax_m = fig.add_subplot(gs[1, 0])
    ax_p = fig.add_subplot(gs[1, 1], sharex=ax_m)
    handles = plot_lines(ax_t, t, {k: np.degrees(v) for k, v in outputs.items()}, styles)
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
        ax_m.semilogx(w, to_db(h), color=st.color, lw=st.linewidth, zorder=st.zorder)
        with np.errstate(divide="ignore", invalid="ignore"):
            delay = -np.unwrap(np.angle(h)) / w
        ax_p.semilogx(w, delay, color=st.color, lw=st.linewidth, zorder=st.zorder)
    for a in (ax_m, ax_p):
        mark_modes(a, design_frequencies, annotate=len(design_frequencies) if a is ax_m else 0)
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
    legend_below(fig, [handles[c] for c in outputs], [styles[c].label for c in outputs], ncol=2)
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
    shown = [ld for ld in LOADS if loads.get(reference, {}).get(ld) is not None]
    forces, moments = [ld for ld in shown if ld.startswith("F")], [ld for ld in shown if ld.startswith("M")]
    nrow = max(len(forces), len(moments), 1)
    ncol = 2 if forces and moments else 1
    fig = new_figure(7.2 if ncol == 2 else 5.0, 2.0 * nrow + 0.6)
    grid = np.atleast_2d(fig.subplots(nrow, ncol, sharex=True, squeeze=False))
    cols = [forces, moments] if ncol == 2 else [forces or moments]   # forces left, moments right
    placed = [(grid[r, k], col[r]) for k, col in enumerate(cols) for r in range(nrow) if r < len(col)]
    for k, col in enumerate(cols):
        for r in range(len(col), nrow):
            grid[r, k].set_visible(False)
    axes = np.array([ax for ax, _ in placed])
    bottom = [grid[len(col) - 1, k] for k, col in enumerate(cols) if col]
    handles = {}
    for ax, load in placed:
        ref = loads[reference][load]
        pk = float(np.max(np.abs(ref)))
        scale = pk if pk > 0 else 1.0
        series = {c: v[load] / scale for c, v in loads.items() if load in v}
        handles.update(plot_lines(ax, t, series, styles))
        ax.set_title(f"{LOAD_TEX[load]}   (SAS-only peak {pk / 1e3:.4g} {LOAD_UNIT[load]})", loc="left")
        ax.set_ylabel(f"{LOAD_TEX[load]} / peak [-]")
    for ax in axes:
        ax.set_xlim(float(t[0]), float(t[-1]))     # the whole run: every figure shows what the metrics measured
    for ax in bottom:
        ax.xaxis.set_tick_params(labelbottom=True)
        ax.set_xlabel("time t [s]")
    order = [c for c in loads if c in handles]
    legend_below(fig, [handles[c] for c in order], [styles[c].label for c in order], ncol=2)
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
    unit = LOAD_UNIT[load]
    fig = new_figure(7.2, 6.6)
    ax_f, ax_d, ax_a = fig.subplots(3, 1, sharex=True)
    tm = 0.5 * (t[1:] + t[:-1])
    totals = {c: float(np.sum(np.abs(np.diff(y)))) for c, y in histories.items()}
    ref_total = totals.get(reference)
    if highlight is None:  # the controller drawn in the paper's DZV colour, else the first one
        highlight = next((c for c in histories if styles[c].color == KIND_COLOURS["dzv"]),
                         next((c for c in histories if c != reference), None))
    filled = {reference, highlight}
    handles = {}
    for c, y in histories.items():
        st = styles[c]
        d = np.diff(y) / np.diff(t) / 1e3
        (h,) = ax_f.plot(t, y / 1e3, color=st.color, lw=st.linewidth, zorder=st.zorder)
        ax_d.plot(tm, d, color=st.color, lw=st.linewidth * 0.8, zorder=st.zorder)
        if c in filled:   # (c) holds the two shaded areas only, so they stay visible; the legend has every total
            ax_a.plot(tm, np.abs(d), color=st.color, lw=st.linewidth * 0.6, zorder=st.zorder)
            ax_a.fill_between(tm, np.abs(d), color=st.color, alpha=0.35, lw=0, zorder=st.zorder - 0.5)
        handles[c] = h
    ax_f.set_ylabel(f"{LOAD_TEX[load]} [{unit}]")
    ax_f.set_title(f"(a) {LOAD_TEX[load]}(t)", loc="left")
    ax_d.set_ylabel(f"d{LOAD_TEX[load]}/dt [{unit}/s]")
    ax_d.set_title("(b) derivative", loc="left")
    ax_a.set_ylabel(f"|d{LOAD_TEX[load]}/dt| [{unit}/s]")
    names = " and ".join(styles[c].name for c in histories if c in filled)
    ax_a.set_title(f"(c) absolute derivative of {names}; shaded area = total absorbed load (Eq. 27)",
                   loc="left")
    ax_a.set_xlabel("time t [s]")
    ax_a.set_xlim(float(t[0]), float(t[-1]))     # the shaded area is Eq. 27 over the whole run
    labels = []
    for c in histories:
        txt = f"{styles[c].label}: {totals[c] / 1e3:.4g} {unit}"
        if c != reference and ref_total:
            txt += f" ({100.0 * (ref_total - totals[c]) / ref_total:+.1f} % reduction)"
        labels.append(txt)
    legend_below(fig, [handles[c] for c in histories], labels, ncol=1)
    fig.suptitle(f"{mass_case_label(mass_case)}: total absorbed {LOAD_TEX[load]} = ∫|d{LOAD_TEX[load]}/dt| dt")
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
    fig = new_figure(7.2, 6.6)
    axes = fig.subplots(3, 1, sharex=True)
    spec = [("eta_z_law", 1.0, "$\\eta_z$ law [m/s²]", "(a) $\\eta_z$ law (Eq. 17)"),
            ("q", np.degrees(1.0), "pitch rate q [deg/s]", "(b) pitch rate"),
            ("theta", np.degrees(1.0), "pitch angle θ [deg]", "(c) pitch angle")]
    handles = {}
    for ax, (sig, k, ylab, title) in zip(axes, spec):
        series = {c: v[sig] * k for c, v in responses.items() if sig in v}
        handles.update(plot_lines(ax, t, series, styles))
        ax.set_ylabel(ylab)
        ax.set_title(title, loc="left")
    axes[-1].set_xlabel("time t [s]")
    axes[-1].set_xlim(float(t[0]), float(t[-1]))
    order = [c for c in responses if c in handles]
    legend_below(fig, [handles[c] for c in order], [styles[c].label for c in order], ncol=2)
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
    fig = new_figure(7.2, 5.6)
    ax_m, ax = fig.subplots(2, 1, sharex=True, height_ratios=[0.09 * max(len(mode_ratios), 4), 3.0])
    handles = plot_lines(ax, ratio, curves, styles)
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
    legend_below(fig, [handles[c] for c in order], [styles[c].label for c in order], ncol=1)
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
    fig = new_figure(7.2, 2.5 * len(panels) + 0.8)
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
    axes[-1].set_xticks(np.arange(len(LOADS)), [LOAD_TEX[ld] for ld in LOADS])
    order = [c for c in styles if c in handles]
    legend_below(fig, [handles[c] for c in order], [styles[c].label for c in order], ncol=2)
    fig.suptitle("Average reduction against the SAS-only aircraft (bar: mean over mass cases; whisker: min to max)")
    return fig


def flutter_figure(speed, pk_g, pk_omega, ss_g, ss_omega, labels: Sequence[str], title: str,
                   flight_speed: float | None = None):
    """V-g and V-f diagrams: p-k branches as lines, the state space's roots as dots of the same colour.

    ``*_g`` and ``*_omega`` are (n_speed, n_branch) arrays (damping ``g = 2 sigma / omega``,
    frequency [rad/s]); NaN points are not drawn, real roots (``g`` infinite) neither.
    """
    from matplotlib import colormaps

    fig = new_figure(7.0, 6.2)
    ax_g, ax_f = fig.subplots(2, 1, sharex=True)
    cmap = colormaps["tab20"]
    handles = []
    for j, label in enumerate(labels):
        colour = cmap(j % 20)
        g, w = np.where(np.isfinite(pk_g[:, j]), pk_g[:, j], np.nan), pk_omega[:, j]
        (h,) = ax_g.plot(speed, g, color=colour, lw=1.2, label=label)
        ax_f.plot(speed, w, color=colour, lw=1.2)
        gs = np.where(np.isfinite(ss_g[:, j]), ss_g[:, j], np.nan)
        ax_g.plot(speed, gs, ls="none", marker=".", ms=3.0, color=colour)
        ax_f.plot(speed, ss_omega[:, j], ls="none", marker=".", ms=3.0, color=colour)
        handles.append(h)
    ax_g.axhline(0.0, color="black", lw=0.8)
    for ax in (ax_g, ax_f):
        if flight_speed is not None:
            ax.axvline(flight_speed, color="0.4", lw=0.8, ls="--")
    ax_g.set_ylabel("damping g = 2 sigma / omega [-]")
    ax_f.set_ylabel("frequency [rad/s]")
    ax_f.set_xlabel("true airspeed [m/s]")
    ax_g.set_title(title + " (lines: p-k on the GAFs; dots: state space; dashed: flight speed)")
    legend_below(fig, handles, list(labels), ncol=5)
    return fig
