"""Analysis of shapers: zeros, cancelled modes, residual vibration, datasheets.

Zeros
-----
A shaper is an entire function of s with infinitely many zeros (a quasi-polynomial). The
zeros of a product are those of its factors, so each factor is solved on its own:

* two impulses (ZV, Eq. 5) and ``A = 0`` distributed delays have closed forms;
* otherwise the argument principle counts the zeros in a rectangle
  ``[x_lo, x_hi] x [-delta, Y]`` whose real-part bounds come from a dominant-term argument
  (:meth:`ImpulseTrain.strip`, :meth:`DistributedDelay.strip`), ``Y`` grows until at least
  ``k`` zeros are inside, and the rectangle is bisected until each piece holds one zero,
  which Newton's method then converges to from the piece's centre (a multiple zero of an
  impulse train is found as a simple zero of the (n-1)-th derivative). Every zero is checked
  to satisfy ``|S| <= 1e-9 * (sum of term magnitudes)``.

Residual vibration
------------------
``V(w, zeta) = exp(-zeta w D) |S(p)|`` with ``p = -zeta w + j w sqrt(1 - zeta^2)`` and D the
shaper duration: the amplitude of the vibration left after the shaped command ends, relative
to an unshaped unit impulse (Singer & Seering 1990 definition; for lumped shapers it is
``exp(-zeta w t_N) sqrt(C^2 + S^2)``).
"""

from __future__ import annotations

import functools
import math
import warnings
from typing import Any, Optional

import numpy as np

from dzvload.errors import InputError
from dzvload.shapers.factors import DistributedDelay, ImpulseTrain, Mode

__all__ = [
    "shaper_zeros",
    "factor_zeros",
    "cancelled_modes",
    "sensitivity",
    "insensitivity_band",
    "describe",
    "datasheet",
]

_TINY = 1e-13  # |f| / magnitude below this on a contour: a zero is (nearly) on it
_RESIDUAL = 1e-9  # accepted |f| / magnitude at a zero


# ----------------------------------------------------------------------------------------
# argument principle + bisection + Newton
# ----------------------------------------------------------------------------------------
def _edge_phase(fn, mag, a: complex, b: complex, n0: int) -> Optional[float]:
    """Change of arg f along the segment a -> b.

    Sampling is refined until consecutive phase steps are < 0.4 rad *and* every step is
    shorter than half the Newton distance ``|f / f'|`` at its ends, so that a (multiple)
    zero close to the segment cannot hide between two samples.
    """
    length = abs(b - a)
    t = np.linspace(0.0, 1.0, n0)
    s = a + (b - a) * t
    f = fn(s, 0)
    dist = np.abs(f) / np.maximum(np.abs(fn(s, 1)), 1e-300)
    for _ in range(80):
        if np.any(np.abs(f) <= _TINY * mag(s, 0)):
            return None
        d = np.angle(f[1:] / f[:-1])
        h = np.diff(t) * length
        bad = (np.abs(d) > 0.4) | (h > 0.5 * np.minimum(dist[:-1], dist[1:]))
        if not bad.any():
            return float(d.sum())
        if np.diff(t)[bad].min() < 1e-14:
            return None
        tm = 0.5 * (t[:-1][bad] + t[1:][bad])
        sm = a + (b - a) * tm
        fm = fn(sm, 0)
        dm = np.abs(fm) / np.maximum(np.abs(fn(sm, 1)), 1e-300)
        order = np.argsort(np.concatenate([t, tm]), kind="stable")
        t = np.concatenate([t, tm])[order]
        s = np.concatenate([s, sm])[order]
        f = np.concatenate([f, fm])[order]
        dist = np.concatenate([dist, dm])[order]
    return None


def _count(fn, mag, box, rate: float) -> Optional[int]:
    """Number of zeros inside the rectangle ``box = (x0, x1, y0, y1)`` (None: undecided)."""
    x0, x1, y0, y1 = box
    corners = [complex(x0, y0), complex(x1, y0), complex(x1, y1), complex(x0, y1)]
    total = 0.0
    for a, b in zip(corners, corners[1:] + corners[:1]):
        n0 = int(min(4000, 9 + 4.0 * abs(b - a) * rate))
        dphi = _edge_phase(fn, mag, a, b, n0)
        if dphi is None:
            return None
        total += dphi
    w = total / (2 * math.pi)
    n = round(w)
    return int(n) if abs(w - n) < 0.05 else None


def _newton(fn, mag, s: complex, mult: int = 1, iters: int = 80) -> Optional[complex]:
    """Newton's method on f (mult = 1) or on f^(mult-1) (a zero of multiplicity mult)."""
    try:
        return _newton_steps(fn, mag, s, mult, iters)
    except (OverflowError, ZeroDivisionError):
        return None


def _newton_steps(fn, mag, s: complex, mult: int, iters: int) -> Optional[complex]:
    order = mult - 1
    for _ in range(iters):
        try:
            f = complex(fn(np.asarray(s), order))
            df = complex(fn(np.asarray(s), order + 1))
        except NotImplementedError:  # no higher derivatives: modified Newton on f
            f = complex(fn(np.asarray(s), 0)) * mult
            df = complex(fn(np.asarray(s), 1))
            order = 0
        if df == 0 or not math.isfinite(abs(f)):
            return None
        step = f / df
        s = s - step
        if abs(step) <= 4e-16 * max(1.0, abs(s)):
            break
    res = abs(complex(fn(np.asarray(s), 0))) / float(mag(np.asarray(s), 0))
    tol = _RESIDUAL if mult == 1 else _RESIDUAL**0.5
    return s if res <= tol else None


def _order_key(z: complex) -> tuple[float, float]:
    """Sort by imaginary part (to 10 significant digits, so ties are broken by real part)."""
    return float(f"{z.imag:.10g}"), z.real


def _inside(s: complex, box) -> bool:
    x0, x1, y0, y1 = box
    return x0 <= s.real <= x1 and y0 <= s.imag <= y1


def _solve(fn, mag, box, n: int, rate: float, scale: float, depth: int = 0) -> list[complex]:
    """All n zeros inside box (bisection until one per piece, then Newton)."""
    if n <= 0:
        return []
    x0, x1, y0, y1 = box
    centre = complex(0.5 * (x0 + x1), 0.5 * (y0 + y1))
    size = max(x1 - x0, y1 - y0)
    if n == 1 or size < 1e-4 * scale:
        # one zero, or a small box holding a multiple zero (or a tight cluster)
        r = _newton(fn, mag, centre, mult=n)
        if r is not None and _inside(r, box):
            return [r] * n
    if depth > 200:
        raise ArithmeticError("zero search: too many bisections")
    for frac in (0.5, 0.5731, 0.4387, 0.6523, 0.3361):
        if x1 - x0 >= y1 - y0:
            xm = x0 + frac * (x1 - x0)
            first, second = (x0, xm, y0, y1), (xm, x1, y0, y1)
        else:
            ym = y0 + frac * (y1 - y0)
            first, second = (x0, x1, y0, ym), (x0, x1, ym, y1)
        n1 = _count(fn, mag, first, rate)
        if n1 is not None and 0 <= n1 <= n:
            break
    else:
        r = _newton(fn, mag, centre, mult=n) if n > 1 else None
        if r is not None:
            return [r] * n
        raise ArithmeticError("zero search could not split a box")
    return _solve(fn, mag, first, n1, rate, scale, depth + 1) + _solve(fn, mag, second, n - n1, rate, scale, depth + 1)


@functools.lru_cache(maxsize=256)
def _factor_zeros_cached(factor, k: int) -> tuple[complex, ...]:
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):  # Newton may wander far
        return _factor_zeros_search(factor, k)


def _factor_zeros_search(factor, k: int) -> tuple[complex, ...]:
    closed = factor.closed_form_zeros(k)
    if closed is not None:
        return tuple(closed)
    fn, mag = factor.evaluate, factor.magnitude
    span = factor.span
    scale = 2 * math.pi / span
    rate = span  # phase of exp(-s d) turns by d per unit of Im s
    delta = 0.0137 * scale
    y_top = (k + 1.37) * scale
    for _ in range(60):
        x_lo, x_hi = factor.strip(y_top)
        box = (x_lo, x_hi, -delta, y_top)
        n = _count(fn, mag, box, rate)
        if n is None:
            y_top *= 1.0173
            continue
        if n >= k:
            break
        y_top *= 1.5
    else:
        raise ArithmeticError("zero search: could not enclose the requested zeros")
    roots = _solve(fn, mag, box, n, rate, scale)
    out = []
    for r in roots:
        if abs(r.imag) <= 1e-9 * scale:
            out.append(complex(r.real, 0.0))
        elif r.imag > 0:
            out.append(r)
    out.sort(key=_order_key)
    for r in out:
        res = abs(complex(fn(np.asarray(r), 0))) / float(mag(np.asarray(r), 0))
        if res > _RESIDUAL**0.5:
            warnings.warn(f"zero {r} of {factor} has relative residual {res:.1e}", RuntimeWarning, stacklevel=3)
    return tuple(out[:k])


def factor_zeros(factor: ImpulseTrain | DistributedDelay, k: int) -> list[complex]:
    """First *k* zeros of one factor in the closed upper half plane, by imaginary part [rad/s]."""
    return list(_factor_zeros_cached(factor, int(k)))


def shaper_zeros(shaper, k: int = 5) -> list[complex]:
    """First *k* zeros of a shaper in the closed upper half plane, sorted by imaginary part.

    Parameters
    ----------
    shaper : Shaper
        The shaper.
    k : int
        Number of zeros wanted (conjugates are implied, multiple zeros repeated).

    Returns
    -------
    list of complex
        Zeros [rad/s]; ``S(z) ~ 0`` is verified for each.
    """
    if k < 0:
        raise InputError("k", k, "k >= 0")
    zs: list[complex] = []
    for f in shaper.factors:
        zs.extend(factor_zeros(f, k))
    zs.sort(key=_order_key)
    return zs[:k]


def cancelled_modes(shaper) -> list[Mode]:
    """Mode cancelled by the dominant (lowest, non-real) zero pair of every factor.

    Returns
    -------
    list of Mode
        Sorted by natural frequency [rad/s]; empty for the identity.
    """
    modes = []
    for f in shaper.factors:
        scale = 2 * math.pi / f.span if f.span > 0 else 1.0
        for z in factor_zeros(f, 3):
            if z.imag > 1e-9 * scale:
                modes.append(Mode.from_root(z))
                break
    return sorted(modes, key=lambda m: m.omega)


# ----------------------------------------------------------------------------------------
# residual vibration
# ----------------------------------------------------------------------------------------
def _reference(shaper, zeta: Optional[float], omega0: Optional[float]) -> tuple[float, float]:
    if zeta is None or omega0 is None:
        mode = None
        if shaper.omega is None or shaper.zeta is None:
            mode = shaper.cancelled_mode()
        if zeta is None:
            zeta = shaper.zeta if shaper.zeta is not None else (mode.zeta if mode else 0.0)
        if omega0 is None:
            omega0 = shaper.omega if shaper.omega is not None else (mode.omega if mode else 1.0)
    if not (0.0 <= zeta < 1.0):
        raise InputError("zeta", zeta, "0 <= zeta < 1")
    if not (omega0 > 0 and math.isfinite(omega0)):
        raise InputError("omega0", omega0, "omega0 > 0 [rad/s]")
    return float(zeta), float(omega0)


def sensitivity(shaper, w_ratio: Any, zeta: Optional[float] = None, omega0: Optional[float] = None) -> np.ndarray:
    """Residual vibration ``V(w/w0)`` of a mode with damping *zeta* [-].

    Parameters
    ----------
    shaper : Shaper
        The shaper.
    w_ratio : array_like
        Mode frequency over the reference frequency, ``w / omega0`` [-].
    zeta : float, optional
        Damping ratio of the mode [-]; default the design damping (or the cancelled one).
    omega0 : float, optional
        Reference frequency [rad/s]; default the design frequency (or the cancelled one).

    Returns
    -------
    numpy.ndarray
        ``V = exp(-zeta w D) |S(-zeta w + j w sqrt(1-zeta^2))|`` [-]; 1 without shaping,
        0 at a cancelled mode.
    """
    zeta, omega0 = _reference(shaper, zeta, omega0)
    w = np.asarray(w_ratio, dtype=float) * omega0
    p = w * complex(-zeta, math.sqrt(1.0 - zeta**2))
    out = np.ones(p.shape, dtype=complex)
    for f in shaper.factors:
        out = out * f.scaled(p)
    return np.abs(out)


def _edge(fun, a: float, b: float) -> float:
    """Bisection for the sign change of fun between a and b."""
    fa = fun(a)
    for _ in range(80):
        m = 0.5 * (a + b)
        fm = fun(m)
        if (fm > 0) == (fa > 0):
            a, fa = m, fm
        else:
            b = m
        if b - a <= 1e-14 * max(1.0, abs(a)):
            break
    return 0.5 * (a + b)


def insensitivity_band(shaper, vtol: float = 0.05, zeta: Optional[float] = None,
                       omega0: Optional[float] = None, r_max: float = 10.0) -> Optional[dict[str, Any]]:
    """Contiguous band of frequency ratios around 1 where ``V <= vtol``.

    Parameters
    ----------
    shaper : Shaper
        The shaper.
    vtol : float
        Tolerated residual vibration [-], ``0 < vtol < 1``.
    zeta, omega0 : float, optional
        Mode damping [-] and reference frequency [rad/s], see :func:`sensitivity`.
    r_max : float
        Largest frequency ratio searched [-].

    Returns
    -------
    dict or None
        ``{"vtol", "zeta", "omega0", "low", "high", "width"}`` with ``low``/``high`` as ratios
        ``w/omega0`` (``high`` None if the band reaches r_max); None when ``V(1) > vtol``.
    """
    if not (0.0 < vtol < 1.0):
        raise InputError("vtol", vtol, "0 < vtol < 1")
    zeta, omega0 = _reference(shaper, zeta, omega0)
    limit = vtol * (1.0 + 1e-9)  # EI humps touch vtol: allow rounding inside the band

    def excess(r: float) -> float:  # exact tolerance at the (transversal) band edges
        return float(sensitivity(shaper, r, zeta, omega0)) - vtol

    if float(sensitivity(shaper, 1.0, zeta, omega0)) > limit:
        return None
    grid = np.linspace(1e-3, r_max, 20000)
    ok = sensitivity(shaper, grid, zeta, omega0) <= limit
    i1 = int(np.searchsorted(grid, 1.0))
    lo_i = i1
    while lo_i > 0 and ok[lo_i - 1]:
        lo_i -= 1
    hi_i = i1 - 1
    while hi_i < grid.size - 1 and ok[hi_i + 1]:
        hi_i += 1
    low = 0.0 if lo_i == 0 else _edge(excess, grid[lo_i - 1], min(grid[lo_i], 1.0))
    high = None if hi_i == grid.size - 1 else _edge(excess, max(grid[hi_i], 1.0), grid[hi_i + 1])
    return {
        "vtol": vtol,
        "zeta": zeta,
        "omega0": omega0,
        "low": low,
        "high": high,
        "width": None if high is None else high - low,
    }


# ----------------------------------------------------------------------------------------
# description
# ----------------------------------------------------------------------------------------
def _factor_params(shaper) -> tuple[Any, Any, Any]:
    """(A, T, alpha) of a single-factor shaper (T, alpha None for lumped)."""
    if not shaper.factors:
        return None, None, None
    if shaper.kind == "params":
        return shaper.params["A"], shaper.params["T"], shaper.params["alpha"]
    f = shaper.factors[0]
    if isinstance(f, DistributedDelay):
        return f.A, f.T, f.alpha
    if shaper.kind == "dzv":  # alpha = 1: exactly ZV, A + (1 - A) e^{-sT}
        return f.amplitudes[0], f.times[-1], 1.0
    return f.amplitudes[0], None, None


def _zero_dicts(zs: list[complex]) -> list[dict[str, float]]:
    return [{"re": float(z.real), "im": float(z.imag)} for z in zs]


def describe(shaper, n_zeros: int = 5) -> dict[str, Any]:
    """JSON-able description of a shaper (what ``--json`` prints).

    Keys: ``type, label, omega, zeta, alpha, vtol, A, T, impulses, terms,
    transfer_function, zeros, cancelled_mode, cancelled_modes, duration, dc_gain,
    insensitivity_band`` and, for a cascade, ``components`` (omega, zeta, alpha, A, T are
    then lists, one entry per component). ``A`` of a lumped shaper is its first (undelayed)
    amplitude; ``T`` and ``alpha`` are None for lumped shapers.
    """
    mode = shaper.cancelled_mode()
    out: dict[str, Any] = {"type": shaper.kind, "label": shaper.label}
    if shaper.kind == "cascade":
        comps = [describe(c, n_zeros=n_zeros) for c in shaper.components]
        for key in ("omega", "zeta", "alpha", "A", "T"):
            out[key] = [c[key] for c in comps]
        out["vtol"] = None
    else:
        A, T, alpha = _factor_params(shaper)
        out.update(
            omega=shaper.omega,
            zeta=shaper.zeta,
            alpha=alpha,
            vtol=shaper.params.get("vtol"),
            A=A,
            T=T,
        )
    out["impulses"] = shaper.impulses
    out["terms"] = [{"c": c, "d": d, "m": m} for c, d, m in shaper.terms]
    out["transfer_function"] = "S(s) = " + shaper.transfer_function()
    out["zeros"] = _zero_dicts(shaper.zeros(n_zeros))
    out["cancelled_mode"] = mode.to_dict() if mode else None
    out["cancelled_modes"] = [m.to_dict() for m in shaper.cancelled_modes()]
    out["duration"] = shaper.duration
    out["dc_gain"] = shaper.dc_gain
    band = None
    if shaper.factors and (shaper.omega is not None or mode is not None):
        vtol = shaper.params.get("vtol", 0.05)
        band = insensitivity_band(shaper, vtol)
    out["insensitivity_band"] = band
    if shaper.kind == "cascade":
        out["components"] = comps
    return out


def _c(z: complex) -> str:
    if abs(z.real) < 1e-12 * max(1.0, abs(z.imag)):
        z = complex(0.0, z.imag)
    sign = "+-" if z.imag != 0 else ""
    return f"{z.real:.4f} {sign} j{abs(z.imag):.4f}" if sign else f"{z.real:.4f}"


def datasheet(shaper, n_zeros: int = 5, title: Optional[str] = None) -> str:
    """Plain-text datasheet: parameters, S(s) (Eq. 18 form), cancelled pole, zeros, band."""
    d = describe(shaper, n_zeros=n_zeros)
    lines = [title or f"Shaper: {shaper.label}"]

    def row(name: str, value: str) -> None:
        lines.append(f"  {name:<22}{value}")

    comps = shaper.components if shaper.kind == "cascade" else (shaper,)
    for i, c in enumerate(comps):
        cd = describe(c, n_zeros=0) if shaper.kind == "cascade" else d
        if shaper.kind == "cascade":
            lines.append(f" component {i + 1}: {c.label}")
        if cd["omega"] is not None:
            row("design omega", f"{cd['omega']:.6g} rad/s ({cd['omega'] / (2 * math.pi):.6g} Hz)")
            row("design zeta", f"{cd['zeta']:.6g}")
        if cd["alpha"] is not None:
            row("alpha", f"{cd['alpha']:.6g}")
        if cd["vtol"] is not None:
            row("Vtol", f"{cd['vtol']:.6g}")
        if cd["A"] is not None:
            row("A", f"{cd['A']:.6f}")
        if cd["T"] is not None:
            row("T", f"{cd['T']:.6f} s")
            if cd["omega"] is not None:
                row("T*omega0", f"{cd['T'] * cd['omega']:.6f}")
    imp = d["impulses"]
    if imp["times"]:
        row("impulses", ", ".join(f"{a:.4f}@{t:.4f}s" for a, t in zip(imp["amplitudes"], imp["times"])))
    lines.append(f"  {d['transfer_function']}")
    if d["cancelled_modes"]:
        for m in shaper.cancelled_modes():
            row("cancelled pole", f"{_c(m.root)} rad/s  (omega = {m.omega:.6g} rad/s, zeta = {m.zeta:.6g})")
    if d["zeros"]:
        row("first zeros [rad/s]", "")
        for z in shaper.zeros(n_zeros):
            lines.append(f"    {_c(z)}")
    row("duration", f"{d['duration']:.6f} s")
    row("DC gain", f"{d['dc_gain']:.12g}")
    band = d["insensitivity_band"]
    if band is not None:
        hi = "inf" if band["high"] is None else f"{band['high']:.4f}"
        width = "unbounded" if band["width"] is None else f"{band['width']:.4f}"
        row(f"band V<={band['vtol']:g}", f"w/w0 in [{band['low']:.4f}, {hi}] (width {width}, zeta {band['zeta']:g})")
    elif shaper.factors:
        row("insensitivity band", "none (V(1) above tolerance)")
    return "\n".join(lines)
