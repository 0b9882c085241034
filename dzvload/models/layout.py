"""Layout of the built-in surrogate aircraft: planform, aerodynamic strips, mass points, wing modes.

The pure functions of the aircraft description (:mod:`dzvload.models.aircraft_config`)
that :mod:`dzvload.models.surrogate` assembles into one linear plant per mass case:
the planform and its Schrenk lift distribution, the streamwise strips with their lift
slopes, the discrete masses of one fuel loading, and the cantilever modes of the outer
wings (:mod:`dzvload.models.beam`). Lengths in m, masses in kg, angles in rad.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from dzvload.errors import ModelError
from dzvload.models.aircraft_config import AircraftConfig
from dzvload.models.atmosphere import FlightCondition
from dzvload.models.beam import Beam, normal_modes, uniform_mesh

__all__ = ["Planform", "Strips", "MassPoints", "WingModes", "build_strips", "build_points", "wing_modes",
           "fuel_loading", "elliptic_strip", "schrenk_strip", "flap_effectiveness", "gauss_integral"]


# --------------------------------------------------------------------------- geometry


@dataclass(frozen=True)
class Planform:
    y: np.ndarray
    x_le: np.ndarray
    chord: np.ndarray

    @property
    def semi_span(self) -> float:
        return float(self.y[-1])

    def c(self, y: Any) -> np.ndarray:
        return np.interp(y, self.y, self.chord)

    def xle(self, y: Any) -> np.ndarray:
        return np.interp(y, self.y, self.x_le)

    def area(self) -> float:
        """Reference area of both sides [m²]."""
        return float(2.0 * np.trapezoid(self.chord, self.y))

    def mac(self) -> float:
        """Mean aerodynamic chord (2/S) int c² dy over both sides [m]."""
        total = 0.0
        for y0, y1, c0, c1 in zip(self.y[:-1], self.y[1:], self.chord[:-1], self.chord[1:]):
            total += (y1 - y0) * (c0 * c0 + c0 * c1 + c1 * c1) / 3.0
        return float(2.0 * total / self.area())

    def half_chord_sweep_tan(self) -> float:
        """Area-weighted tangent of the half-chord sweep of the panels [-]."""
        num = den = 0.0
        for i in range(len(self.y) - 1):
            dy = self.y[i + 1] - self.y[i]
            xh0 = self.x_le[i] + 0.5 * self.chord[i]
            xh1 = self.x_le[i + 1] + 0.5 * self.chord[i + 1]
            a = 0.5 * (self.chord[i] + self.chord[i + 1]) * dy
            num += a * (xh1 - xh0) / dy
            den += a
        return float(num / den)


@functools.lru_cache(maxsize=None)
def _leggauss(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre points and weights on [-1, 1] (cached: the builder asks for the same few n)."""
    return np.polynomial.legendre.leggauss(n)


def _ell_f(eta: np.ndarray) -> np.ndarray:
    """Antiderivative of sqrt(1 - eta²)."""
    eta = np.clip(eta, -1.0, 1.0)
    return 0.5 * (eta * np.sqrt(1.0 - eta * eta) + np.arcsin(eta))


def _ell_g(eta: np.ndarray) -> np.ndarray:
    """Antiderivative of eta sqrt(1 - eta²)."""
    eta = np.clip(eta, -1.0, 1.0)
    return -((1.0 - eta * eta) ** 1.5) / 3.0


def elliptic_strip(y1: np.ndarray, y2: np.ndarray, semi_span: float) -> tuple[np.ndarray, np.ndarray]:
    """Integral of sqrt(1-(y/s)²) over [y1, y2] [m] and its first moment [m²] (closed form)."""
    e1, e2 = np.asarray(y1) / semi_span, np.asarray(y2) / semi_span
    return semi_span * (_ell_f(e2) - _ell_f(e1)), semi_span**2 * (_ell_g(e2) - _ell_g(e1))


def schrenk_strip(plan: "Planform", y1: np.ndarray, y2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Schrenk's additional-lift chord over strips: integral and first moment.

    The additional (angle-of-attack) lift per span is taken proportional to
    ``c_s(y) = (c(y) + c_e(y)) / 2`` with the elliptic chord of equal area
    ``c_e(y) = 4 S / (pi b) sqrt(1 - (2y/b)²)``, so that the whole span carries
    ``q CL_alpha S alpha``.

    Parameters
    ----------
    plan : planform (piecewise-linear chord; strip edges must include its breaks)
    y1, y2 : ndarray
        Strip edges [m].

    Returns
    -------
    (integral of c_s [m²], first moment of c_s [m³]) per strip.

    References
    ----------
    O. Schrenk, *A simple approximation method for obtaining the spanwise lift
    distribution*, NACA TM 948 (1940).
    """
    s = plan.semi_span
    ce0 = 4.0 * plan.area() / (math.pi * 2.0 * s)
    ie, me = elliptic_strip(y1, y2, s)
    x, w = _leggauss(3)  # exact for the linear chord
    ic = np.zeros(len(np.atleast_1d(y1)))
    mc = np.zeros_like(ic)
    for k, (a, b) in enumerate(zip(np.atleast_1d(y1), np.atleast_1d(y2))):
        yy = 0.5 * (b - a) * x + 0.5 * (a + b)
        cc = plan.c(yy)
        ic[k] = 0.5 * (b - a) * np.sum(w * cc)
        mc[k] = 0.5 * (b - a) * np.sum(w * cc * yy)
    return 0.5 * (ic + ce0 * ie), 0.5 * (mc + ce0 * me)


def flap_effectiveness(chord_ratio: np.ndarray) -> np.ndarray:
    """Thin-airfoil flap lift effectiveness tau = dCl/ddelta / (2 pi) for a flap of chord ratio E.

    tau = 1 - (theta_h - sin theta_h)/pi with cos theta_h = 2E - 1 (Glauert; Anderson,
    *Fundamentals of Aerodynamics*, Sec. 4.9).
    """
    th = np.arccos(np.clip(2.0 * np.asarray(chord_ratio, float) - 1.0, -1.0, 1.0))
    return 1.0 - (th - np.sin(th)) / math.pi


@dataclass(frozen=True)
class Strips:
    """Streamwise aerodynamic strips of one side (right), arrays of equal length."""

    y1: np.ndarray
    y2: np.ndarray
    yc: np.ndarray  # lift centroid [m]
    chord: np.ndarray
    xle: np.ndarray  # X aft of nose [m]
    lift_slope: np.ndarray  # dL/dalpha of the strip [N/rad]
    wing: np.ndarray  # bool: outer wing (flexible)
    flap_chord: np.ndarray  # [m], 0 where no elevator
    incidence: np.ndarray  # [rad]

    @property
    def width(self) -> np.ndarray:
        return self.y2 - self.y1


def _strip_edges(cfg: AircraftConfig) -> tuple[np.ndarray, np.ndarray]:
    yr, tip = cfg.wing.root_cut_y, cfg.planform[-1].y
    breaks = [st.y for st in cfg.planform]
    ec = np.linspace(0.0, yr, cfg.aero.n_strips_centre_body + 1)
    ec = np.unique(np.concatenate([ec, [cfg.elevator.y_inner, cfg.elevator.y_outer], [b for b in breaks if b < yr]]))
    ew = np.linspace(yr, tip, cfg.aero.n_strips_wing + 1)
    ew = np.unique(np.concatenate([ew, [b for b in breaks if yr < b < tip]]))
    return ec, ew


def build_strips(cfg: AircraftConfig, plan: Planform, fc: FlightCondition, cl_alpha: float) -> Strips:
    ec, ew = _strip_edges(cfg)
    y1 = np.concatenate([ec[:-1], ew[:-1]])
    y2 = np.concatenate([ec[1:], ew[1:]])
    wing = np.concatenate([np.zeros(len(ec) - 1, bool), np.ones(len(ew) - 1, bool)])
    integ, moment = schrenk_strip(plan, y1, y2)
    yc = moment / integ
    lift_slope = fc.dynamic_pressure * cl_alpha * integ
    el = cfg.elevator
    mid = 0.5 * (y1 + y2)
    flap = np.where((~wing) & (mid > el.y_inner) & (mid < el.y_outer), el.chord, 0.0)
    iy = [st.y for st in cfg.aero.incidence]
    ii = [math.radians(st.incidence_deg) for st in cfg.aero.incidence]
    inc = np.interp(yc, iy, ii) if len(iy) > 1 else np.full_like(yc, ii[0])
    return Strips(y1=y1, y2=y2, yc=yc, chord=plan.c(yc), xle=plan.xle(yc), lift_slope=lift_slope,
                   wing=wing, flap_chord=flap, incidence=inc)


# --------------------------------------------------------------------------- masses


@dataclass(frozen=True)
class MassPoints:
    """Point masses: X aft of nose [m], y [m], mass [kg], multiplicity (2 = mirrored pair), wing flag."""

    X: np.ndarray
    y: np.ndarray
    m: np.ndarray
    mult: np.ndarray
    wing: np.ndarray


def gauss_integral(f, a: float, b: float, n: int = 5) -> tuple[float, float]:
    """Integral of f over [a, b] and its first moment (Gauss-Legendre)."""
    x, w = _leggauss(n)
    yy = 0.5 * (b - a) * x + 0.5 * (a + b)
    fy = f(yy)
    jac = 0.5 * (b - a)
    return float(np.sum(w * fy) * jac), float(np.sum(w * fy * yy) * jac)


def _two_points(X: float, r: float, m: float) -> tuple[list[float], list[float]]:
    """A mass m with radius of gyration r as two points m/2 at X ± r (pitch plane)."""
    return [X - r, X + r], [0.5 * m, 0.5 * m]


def fuel_loading(cfg: AircraftConfig, fraction: float) -> dict[str, float]:
    """Fuel mass in each tank for a fuel fraction, filling tanks in ``fill_order``.

    Parameters
    ----------
    cfg : AircraftConfig
    fraction : float
        Fraction of full fuel [-].

    Returns
    -------
    dict
        Tank name -> fuel mass [kg]; for a wing tank, per side.
    """
    tanks = {t.name: t for t in cfg.fuel.tanks}
    total_cap = sum(t.capacity * (2.0 if t.kind == "wing" else 1.0) for t in cfg.fuel.tanks)
    left = fraction * total_cap
    out = {}
    for name in cfg.fuel.fill_order:
        t = tanks[name]
        cap = t.capacity * (2.0 if t.kind == "wing" else 1.0)
        put = min(cap, max(left, 0.0))
        left -= put
        out[name] = put / (2.0 if t.kind == "wing" else 1.0)
    return out


def build_points(cfg: AircraftConfig, plan: Planform, strips: Strips, fraction: float) -> tuple[MassPoints, dict[str, float]]:
    X: list[float] = []
    Y: list[float] = []
    M: list[float] = []
    MU: list[float] = []
    WG: list[bool] = []

    def add(xs, ms, y, mult, wing):
        X.extend(xs)
        M.extend(ms)
        Y.extend([y] * len(xs))
        MU.extend([mult] * len(xs))
        WG.extend([wing] * len(xs))

    for item in cfg.centre_body:
        add(*_two_points(item.x, item.radius_of_gyration, item.mass), 0.0, 1.0, False)
    fuel = fuel_loading(cfg, fraction)
    w = cfg.wing
    ws = np.flatnonzero(strips.wing)
    yr, tip = w.root_cut_y, plan.semi_span

    def mprime(y):
        return plan.c(y) ** w.mass_exponent

    norm, _ = gauss_integral(mprime, yr, tip, 9)
    for j in ws:
        mj, my = gauss_integral(mprime, strips.y1[j], strips.y2[j])
        yj = my / mj
        cj = float(plan.c(yj))
        xa = float(plan.xle(yj)) + w.mass_axis * cj
        add(*_two_points(xa, w.radius_of_gyration * cj, w.structure_mass * mj / norm), yj, 2.0, True)
    # fuel between the spars: centroid mid-box, uniform slab radius of gyration
    box_mid = 0.5 * (w.front_spar + w.rear_spar)
    box_r = (w.rear_spar - w.front_spar) / math.sqrt(12.0)
    for t in cfg.fuel.tanks:
        mass = fuel[t.name]
        if mass <= 0.0:
            continue
        if t.kind == "centre":
            add(*_two_points(t.x, t.radius_of_gyration, mass), 0.0, 1.0, False)
            continue

        def vol(y):
            return plan.c(y) ** 2

        vt, _ = gauss_integral(vol, t.y_inner, t.y_outer, 9)
        for j in ws:
            a, b = max(strips.y1[j], t.y_inner), min(strips.y2[j], t.y_outer)
            if b <= a:
                continue
            vj, my = gauss_integral(vol, a, b)
            yj = my / vj
            cj = float(plan.c(yj))
            xa = float(plan.xle(yj)) + box_mid * cj
            add(*_two_points(xa, box_r * cj, mass * vj / vt), yj, 2.0, True)
    fin = w.tip_fin
    if fin.mass > 0:
        add(*_two_points(fin.x, fin.radius_of_gyration, fin.mass), tip, 2.0, True)
    pts = MassPoints(X=np.array(X), y=np.array(Y), m=np.array(M), mult=np.array(MU), wing=np.array(WG))
    return pts, fuel


# --------------------------------------------------------------------------- structure


@dataclass(frozen=True)
class WingModes:
    beam: Beam
    sweep: float  # elastic-axis sweep [rad]
    X_root: float  # elastic axis at the root cut, X aft of nose [m]
    omega: np.ndarray  # cantilever frequencies [rad/s]
    phi: np.ndarray  # beam DOF shapes, aircraft-normalised (both wings: modal mass 1)

    def sd(self, X: np.ndarray, y: np.ndarray, y_root: float) -> tuple[np.ndarray, np.ndarray]:
        """Axis station s and forward offset d of points (X aft, y)."""
        dx = -(np.asarray(X) - self.X_root)
        dy = np.asarray(y) - y_root
        sn, cs = math.sin(self.sweep), math.cos(self.sweep)
        return -dx * sn + dy * cs, dx * cs + dy * sn

    def heights(self, X: np.ndarray, y: np.ndarray, y_root: float) -> np.ndarray:
        """Vertical displacement (z down) per unit modal coordinate, shape (points, modes)."""
        s, d = self.sd(X, y, y_root)
        return self.beam.height_rows(s, d) @ self.phi

    def strip_kinematics(self, y: np.ndarray, y_root: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """At the elastic-axis crossing of streamwise strips at spans y.

        Returns
        -------
        h : (strips, modes) vertical displacement, z down [m]
        twist : (strips, modes) streamwise nose-up rotation [rad] = w' sin L + phi cos L
        dhdy : (strips, modes) spanwise slope dh/dy [-] = w' cos L - phi sin L
        X_ea : (strips,) X of the elastic axis [m]
        """
        sn, cs = math.sin(self.sweep), math.cos(self.sweep)
        rw, rdw, rphi = self.beam.rows_at((np.asarray(y, dtype=float) - y_root) / cs)
        w, dw, ph = rw @ self.phi, rdw @ self.phi, rphi @ self.phi
        h, tw, sl = w, dw * sn + ph * cs, dw * cs - ph * sn
        X_ea = self.X_root + (np.asarray(y) - y_root) * math.tan(self.sweep)
        return h, tw, sl, X_ea


def wing_modes(cfg: AircraftConfig, plan: Planform, pts: MassPoints) -> WingModes:
    w = cfg.wing
    yr, tip = w.root_cut_y, plan.semi_span
    ea = 0.5 * (w.front_spar + w.rear_spar)
    X_r = float(plan.xle(yr) + ea * plan.c(yr))
    X_t = float(plan.xle(tip) + ea * plan.c(tip))
    sweep = math.atan2(X_t - X_r, tip - yr)
    length = (tip - yr) / math.cos(sweep)
    beam = uniform_mesh(length, w.n_elements)
    c_root = float(plan.c(yr))

    def ratio(s):
        return (plan.c(yr + np.asarray(s) * math.cos(sweep)) / c_root) ** w.stiffness_exponent

    k = beam.stiffness(lambda s: w.bending_stiffness_root * ratio(s), lambda s: w.torsion_stiffness_root * ratio(s))
    sel = pts.wing
    tmp = WingModes(beam=beam, sweep=sweep, X_root=X_r, omega=np.zeros(0), phi=np.zeros((beam.n_dof, 0)))
    s, d = tmp.sd(pts.X[sel], pts.y[sel], yr)
    m = beam.mass(s, d, pts.m[sel])
    if not np.all(np.linalg.eigvalsh(m) > 0):
        raise ModelError("wing", "mass matrix", "wing masses on every element (more strips or fewer elements)")
    sign_rows = beam.height_rows(np.array([length, length]), np.array([0.0, 0.5 * float(plan.c(tip))]))
    omega, phi = normal_modes(k, m, w.n_modes, sign_rows)
    # both wings move together: normalise the symmetric pair to unit modal mass
    return WingModes(beam=beam, sweep=sweep, X_root=X_r, omega=omega, phi=phi / math.sqrt(2.0))
