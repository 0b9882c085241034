"""Built-in surrogate aircraft: a flexible blended wing body (NACRE/ACFA-2020 class).

The paper's aircraft data are confidential, so dzvload ships its own documented
surrogate (``dzvload/data/aircraft/nacre_bwb_surrogate.yaml``). :func:`build_mass_cases`
turns the YAML into one linear plant per mass case (Table 1) with the standard
signal names of :mod:`dzvload.models.statespace`; the planform, strips, masses and wing
modes it assembles come from :mod:`dzvload.models.layout`.

Model (one linearisation per mass case, steady level flight at Ma 0.85, q = 11069 Pa)
----------------------------------------------------------------------------------
* Axes: body axes at the centre of gravity of the mass case, x forward, y right, z
  down; the trim angle of attack alpha_0 is also the pitch attitude (level flight).
  Rigid-body states u, w [m/s] (body-axis velocity perturbations), q [rad/s],
  theta [rad]; u is kept because gravity couples theta into the x force and because
  Fx at the wing root needs the x acceleration.
* Structure: a rigid centre body (cabin, engines, centre tank) and two flexible outer
  wings, each a bending-torsion beam clamped to the centre body at the root cut
  (:mod:`dzvload.models.beam`). The first ``n_modes`` cantilever modes are kept.
  Rigid and elastic motions are coupled through inertia (attached axes: the mass
  matrix has the terms sum(m h_i) and sum(m x h_i)), so the coupled eigen-frequencies
  are those of the free-free aircraft, and through aerodynamics.
* Aerodynamics: streamwise strips over the whole span. Lift slope per strip from
  Schrenk's spanwise distribution of the DATCOM lift-curve slope; lift at the quarter
  chord, angle of attack at the three-quarter chord (pitch damping). Rigid-body
  aerodynamics are quasi-steady (the paper replaces them with steady data too,
  Section 3.3); the elastic part is unsteady: Jones' two-pole Wagner approximation
  with the outer-wing mean chord (four or six lag states, Eq. 10-12 in spirit) and
  Theodorsen's apparent-mass terms. Lift and drag are perpendicular/parallel to the
  local flow, so the lift vector tilts with the local flow angle (body-x force) and,
  on the outer wing, with the local dihedral (body-y force).
* Elevator: trailing-edge flaps on the centre body; thin-airfoil flap lift times an
  empirical factor, acting at the flap mid-chord (loads of a flap on a low aspect
  ratio body stay on the flap). It loads the centre body only: the wings feel it
  through the aircraft motion (inertial coupling, angle of attack, pitch rate).
* Outputs via Eq. 16: accelerations and inertial loads use the state derivatives
  (C_vel A_ss and C_vel B_ss, so there are D terms).
* Wing-root loads by force summation on the right outer wing (aerodynamic, gravity
  and d'Alembert inertial forces of everything outboard of the cut, inertia relief
  included), about the point where the elastic axis crosses the root cut, in aircraft
  structural axes X aft, Y right, Z up. Fz is the vertical shear, Mx the root bending
  moment (positive tip up), My the moment about the Y axis ("torsion", positive nose
  up), Fx the chordwise shear (positive aft), Fy the spanwise force (positive
  outboard), Mz the in-plane moment (positive tip forward). They are increments on
  the 1g values in ``MassCase.static_loads`` (Section 3.1).

Sign conventions: elevator positive trailing edge down (nose-down pitching moment);
accelerations ``nz_*`` positive up (along -z body); alpha, q, theta positive nose up.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from dzvload.errors import ModelError
from dzvload.models.aircraft_config import AircraftConfig, MassCaseSpec, load_aircraft_config
from dzvload.models.atmosphere import G0, FlightCondition, flight_condition
from dzvload.models.datcom import datcom_lift_slope
from dzvload.models.layout import (
    Planform,
    Strips,
    WingModes,
    build_points,
    build_strips,
    flap_effectiveness,
    gauss_integral,
    wing_modes,
)
from dzvload.models.statespace import ETA_Z_LAW_WEIGHTS, LOAD_OUTPUTS, Plant

__all__ = ["MassCase", "build_mass_cases", "build_mass_case", "load_aircraft_config"]


@dataclass(frozen=True, eq=False)
class MassCase:
    """One mass case of the surrogate aircraft.

    Attributes
    ----------
    id : int
        Mass case number (Table 1: 1..7).
    name : str
    fuel_fraction : float
        Fraction of full fuel [-].
    plant : Plant
        Open-loop aircraft, input ``elevator`` [rad]; outputs the standard names.
    static_loads : dict
        1g wing-root loads (Section 3.1) ``Fx..Mz`` [N, N·m], same axes as the plant
        outputs (which are increments on these).
    sas_gains : dict
        ``k_alpha`` [rad/rad], ``k_q`` [rad/(rad/s)] of the SAS law
        ``elevator = pilot + k_alpha*alpha + k_q*q``.
    cas_gains : dict
        ``kp`` [rad/(rad/s)], ``ki`` [rad/rad], ``k_alpha`` [rad/rad] of the CAS law
        ``elevator = kp*(q_cmd - q) + ki*integral(q_cmd - q) dt + k_alpha*alpha``
        (the arguments of :func:`dzvload.sim.cas`).
    info : dict
        Mass, centre of gravity, inertia, trim, static margins, in-vacuo modes
        (JSON-friendly; SI units, names say which).
    """

    id: int
    name: str
    fuel_fraction: float
    plant: Plant
    static_loads: dict[str, float]
    sas_gains: dict[str, float]
    cas_gains: dict[str, float]
    info: dict[str, Any] = field(default_factory=dict)


# --------------------------------------------------------------------------- linear rows


class _Idx:
    """Positions of the variables xi = [x (states), elevator, accelerations] in a row."""

    def __init__(self, n_modes: int, n_lag: int):
        n = n_modes
        self.n, self.nl = n, n_lag
        self.u, self.w, self.q, self.th = 0, 1, 2, 3
        self.eta = np.arange(4, 4 + n)
        self.etad = np.arange(4 + n, 4 + 2 * n)
        self.lag = np.arange(4 + 2 * n, 4 + 2 * n + n_lag * n).reshape(n_lag, n) if n_lag else np.zeros((0, n), int)
        self.nx = 4 + 2 * n + n_lag * n
        self.de = self.nx
        self.ud, self.wd, self.qd = self.nx + 1, self.nx + 2, self.nx + 3
        self.etadd = np.arange(self.nx + 4, self.nx + 4 + n)
        self.size = self.nx + 4 + n
        self.acc = np.concatenate([[self.ud, self.wd, self.qd], self.etadd])

    def e(self, i: int) -> np.ndarray:
        r = np.zeros(self.size)
        r[i] = 1.0
        return r

    def zeros(self, k: int | None = None) -> np.ndarray:
        return np.zeros(self.size) if k is None else np.zeros((k, self.size))

    def state_names(self) -> tuple[str, ...]:
        names = ["u", "w", "q", "theta"]
        names += [f"eta{i + 1}" for i in range(self.n)]
        names += [f"eta{i + 1}_dot" for i in range(self.n)]
        names += [f"lag{k + 1}_eta{i + 1}" for k in range(self.nl) for i in range(self.n)]
        return tuple(names)


@dataclass(frozen=True)
class _Trim:
    alpha0: float
    delta0: float
    thrust: float
    eta0: np.ndarray
    cl_main: np.ndarray  # per strip
    cl_flap: np.ndarray
    converged: bool


def _strip_static(cfg, st: Strips, modes: WingModes, fc: FlightCondition, k_ind: float,
                  alpha0: float, delta0: float, eta0: np.ndarray):
    """Per-strip trim lift coefficients and the static elastic twist / slope."""
    n = modes.phi.shape[1]
    _, tw, sl, _ = modes.strip_kinematics(st.yc[st.wing], cfg.wing.root_cut_y)
    twist = np.zeros(len(st.yc))
    slope = np.zeros(len(st.yc))
    if n:
        twist[st.wing] = tw @ eta0
        slope[st.wing] = sl @ eta0
    a_loc = st.lift_slope / (fc.dynamic_pressure * st.chord * st.width)
    alpha_zl = math.radians(cfg.aero.zero_lift_aoa_deg)
    cl_main = a_loc * (alpha0 + st.incidence - alpha_zl + twist)
    tau = flap_effectiveness(np.where(st.flap_chord > 0, st.flap_chord / st.chord, 0.0))
    cl_flap = np.where(st.flap_chord > 0, cfg.elevator.effectiveness * tau * a_loc * delta0, 0.0)
    return a_loc, cl_main, cl_flap, twist, slope, tau


def newton_solve(fun, z0: np.ndarray, scale: np.ndarray, tol: float = 1e-13, max_iter: int = 50) -> tuple[np.ndarray, str]:
    """Solve ``fun(z) = 0`` by Newton's method with a forward-difference Jacobian and backtracking.

    Used for the 1 g trim (a smooth, nearly linear system of a few unknowns): it converges
    in a handful of iterations and spares every ``dzvload run`` the ~0.3 s import of
    scipy.optimize (tests check it against ``scipy.optimize.fsolve``).

    Parameters
    ----------
    fun : callable
        Residual, ``(n,) -> (n,)``, scaled so that its entries are of order one.
    z0 : array_like, shape (n,)
        Start point.
    scale : array_like, shape (n,)
        Typical magnitude of each unknown (sets the difference steps).
    tol : float
        Converged when ``max|fun(z)| <= tol`` or the step is below ``tol`` relative to *scale*.

    Returns
    -------
    (z, message)
        ``message`` is ``"converged"`` or says why the iteration stopped.
    """
    z = np.array(z0, dtype=float)
    scale = np.asarray(scale, dtype=float)
    r = np.asarray(fun(z), dtype=float)
    n = z.size
    for _ in range(max_iter):
        if float(np.max(np.abs(r))) <= tol:
            return z, "converged"
        jac = np.empty((r.size, n))
        for j in range(n):
            h = 1e-7 * max(abs(z[j]), scale[j])
            zj = z.copy()
            zj[j] += h
            jac[:, j] = (np.asarray(fun(zj), dtype=float) - r) / h
        try:
            dz = np.linalg.solve(jac, -r)
        except np.linalg.LinAlgError:
            return z, "singular Jacobian"
        norm0, lam = float(np.linalg.norm(r)), 1.0
        while True:
            z_new = z + lam * dz
            r_new = np.asarray(fun(z_new), dtype=float)
            if float(np.linalg.norm(r_new)) < norm0 or lam < 1e-6:
                break
            lam *= 0.5
        small_step = float(np.max(np.abs(lam * dz) / scale)) <= tol
        z, r = z_new, r_new
        if small_step:
            return z, "converged" if float(np.max(np.abs(r))) <= 1e3 * tol else "stalled"
    return z, "converged" if float(np.max(np.abs(r))) <= tol else f"no convergence in {max_iter} iterations"


class _Model:
    """All per-mass-case quantities needed to write the linear rows."""

    def __init__(self, cfg: AircraftConfig, spec: MassCaseSpec):
        self.cfg = cfg
        self.spec = spec
        self.fc = flight_condition(cfg.flight.mach, cfg.flight.dynamic_pressure)
        self.plan = Planform(
            y=np.array([s.y for s in cfg.planform]), x_le=np.array([s.x_le for s in cfg.planform]),
            chord=np.array([s.chord for s in cfg.planform]),
        )
        self.S = self.plan.area()
        self.b = 2.0 * self.plan.semi_span
        self.AR = self.b**2 / self.S
        self.mac = self.plan.mac()
        self.cl_alpha = datcom_lift_slope(self.AR, cfg.flight.mach, self.plan.half_chord_sweep_tan(), cfg.aero.airfoil_lift_slope_ratio)
        self.k_ind = 1.0 / (math.pi * cfg.aero.oswald_efficiency * self.AR)
        self.st = build_strips(cfg, self.plan, self.fc, self.cl_alpha)
        self.pts, self.fuel = build_points(cfg, self.plan, self.st, spec.fuel_fraction)
        p = self.pts
        self.mass = float(np.sum(p.m * p.mult))
        self.X_cg = float(np.sum(p.m * p.mult * p.X) / self.mass)
        self.I_yy = float(np.sum(p.m * p.mult * (p.X - self.X_cg) ** 2))
        self.modes = wing_modes(cfg, self.plan, p)
        self.n = len(self.modes.omega)
        self.yr = cfg.wing.root_cut_y
        # modal heights of the mass points and strip kinematics
        self.H = np.zeros((len(p.m), self.n))
        self.H[p.wing] = self.modes.heights(p.X[p.wing], p.y[p.wing], self.yr)
        self.x_pt = self.X_cg - p.X
        self.L = np.sum((p.m * p.mult)[:, None] * self.H, axis=0)
        self.J = np.sum((p.m * p.mult * self.x_pt)[:, None] * self.H, axis=0)
        st = self.st
        ns = len(st.yc)
        self.sh = np.zeros((ns, self.n))
        self.stw = np.zeros((ns, self.n))
        self.ssl = np.zeros((ns, self.n))
        X_ea = np.full(ns, np.nan)
        h, tw, sl, xe = self.modes.strip_kinematics(st.yc[st.wing], self.yr)
        self.sh[st.wing], self.stw[st.wing], self.ssl[st.wing], X_ea[st.wing] = h, tw, sl, xe
        self.x_ea = self.X_cg - X_ea
        self.x_qc = self.X_cg - (st.xle + 0.25 * st.chord)
        self.x_34 = self.X_cg - (st.xle + 0.75 * st.chord)
        self.x_mid = self.X_cg - (st.xle + 0.5 * st.chord)
        self.x_flap = self.X_cg - (st.xle + st.chord - 0.5 * st.flap_chord)
        self.gamma = np.where(st.wing, math.radians(cfg.wing.dihedral_deg), 0.0)
        # tip sensor on the elastic axis at the tip, root cut reference point
        X_tip = self.modes.X_root + (self.plan.semi_span - self.yr) * math.tan(self.modes.sweep)
        self.x_tip = self.X_cg - X_tip
        self.h_tip = self.modes.heights(np.array([X_tip]), np.array([self.plan.semi_span]), self.yr)[0]
        self.x_cut = self.X_cg - self.modes.X_root
        self.trim = self._solve_trim()

    # ---------------------------------------------------------------- helpers
    def modal_height(self, j: int, x: float) -> np.ndarray:
        """Vertical modal displacement at body x on strip j (streamwise linear)."""
        return self.sh[j] - self.stw[j] * (x - self.x_ea[j])

    # ---------------------------------------------------------------- trim
    def _static_forces(self, alpha0: float, delta0: float, eta0: np.ndarray):
        fc, st = self.fc, self.st
        q = fc.dynamic_pressure
        a_loc, clm, clf, twist, slope, tau = _strip_static(self.cfg, st, self.modes, fc, self.k_ind, alpha0, delta0, eta0)
        qcw = q * st.chord * st.width
        gam = self.gamma - slope  # local dihedral incl. static deflection (slope is dh/dy, z down)
        lm, lf = qcw * clm, qcw * clf
        d = qcw * (self.cfg.aero.cd0 + self.k_ind * (clm + clf) ** 2)
        cm0 = np.where(st.wing, self.cfg.aero.cm0_wing, self.cfg.aero.cm0_centre_body)
        mom = qcw * st.chord * cm0
        sa, ca = math.sin(alpha0), math.cos(alpha0)
        out = dict(
            Fx_main=lm * sa - d * ca, Fz_main=-lm * ca * np.cos(gam) - d * sa, Fy_main=-lm * ca * np.sin(gam),
            Fx_flap=lf * sa, Fz_flap=-lf * ca, M=mom, cl_main=clm, cl_flap=clf, a_loc=a_loc, tau=tau,
            gam=gam, lm=lm, lf=lf, d=d,
        )
        return out

    def _trim_residual(self, z: np.ndarray) -> np.ndarray:
        n = self.n
        alpha0, delta0, thrust = z[0], z[1], z[2]
        eta0 = z[3:3 + n]
        f = self._static_forces(alpha0, delta0, eta0)
        mult = 2.0
        sa, ca = math.sin(alpha0), math.cos(alpha0)
        W = self.mass * G0
        fx = thrust + mult * np.sum(f["Fx_main"] + f["Fx_flap"]) - W * sa
        fz = mult * np.sum(f["Fz_main"] + f["Fz_flap"]) + W * ca
        my = mult * np.sum(-self.x_qc * f["Fz_main"] - self.x_flap * f["Fz_flap"] + f["M"]) \
            - self.cfg.aero.thrust_line_height * thrust
        res = [fx / W, fz / W, my / (W * self.mac)]
        wing = self.st.wing
        h_qc_all = self.sh[wing] - self.stw[wing] * (self.x_qc[wing] - self.x_ea[wing])[:, None]  # modal_height at x_qc
        for i in range(n):
            h_qc = h_qc_all[:, i]
            q_aero = mult * np.sum(f["Fz_main"][wing] * h_qc + f["M"][wing] * self.stw[wing, i])
            q_grav = W * ca * self.L[i] / self.mass
            res.append((self.modes.omega[i] ** 2 * eta0[i] - q_aero - q_grav) / (W * 1e-3))
        return np.array(res)

    def _solve_trim(self) -> _Trim:
        W = self.mass * G0
        cl = W / (self.fc.dynamic_pressure * self.S)
        z0 = np.zeros(3 + self.n)
        z0[0] = cl / self.cl_alpha
        z0[2] = W / 20.0
        scale = np.ones_like(z0)
        scale[2] = W / 20.0
        sol, msg = newton_solve(self._trim_residual, z0, scale)
        res = self._trim_residual(sol)
        ok = msg == "converged" and float(np.max(np.abs(res))) < 1e-9
        if not ok:
            raise ModelError(f"mass_cases[{self.spec.id}]", "trim", f"a trimmable aircraft (solver: {msg.strip()})")
        f = self._static_forces(sol[0], sol[1], sol[3:])
        if abs(sol[1]) > math.radians(30.0):
            raise ModelError(f"mass_cases[{self.spec.id}].trim", f"elevator {math.degrees(sol[1]):.1f} deg", "|trim elevator| <= 30 deg")
        return _Trim(alpha0=float(sol[0]), delta0=float(sol[1]), thrust=float(sol[2]), eta0=sol[3:].copy(),
                     cl_main=f["cl_main"], cl_flap=f["cl_flap"], converged=ok)

    # ---------------------------------------------------------------- rows
    def rows(self) -> dict[str, Any]:
        """Linear rows over xi of every force, moment and generalised-force equation."""
        cfg, fc, st, tr = self.cfg, self.fc, self.st, self.trim
        n = self.n
        unsteady = cfg.aero.unsteady and n > 0
        nl = 2 if unsteady else 0
        ix = _Idx(n, nl)
        self.ix = ix
        V, q = fc.speed, fc.dynamic_pressure
        a0 = tr.alpha0
        U0, W0 = V * math.cos(a0), V * math.sin(a0)
        sa, ca = math.sin(a0), math.cos(a0)
        rho = fc.density
        f0 = self._static_forces(a0, tr.delta0, tr.eta0)
        c_ref = self.wing_mac()
        A_k = np.array(cfg.aero.wagner.coefficients)
        p_k = np.array(cfg.aero.wagner.exponents) * 2.0 * V / c_ref  # [1/s]
        self.lag_poles = p_k if unsteady else np.zeros(0)

        def dvz(x: float, hv: np.ndarray) -> np.ndarray:
            r = ix.e(ix.w) - x * ix.e(ix.q)
            for i in range(n):
                r[ix.etad[i]] += hv[i]
            return r

        dvx = ix.e(ix.u)

        def dalpha(x, hv):
            return (U0 * dvz(x, hv) - W0 * dvx) / V**2

        def dVV(x, hv):
            return (U0 * dvx + W0 * dvz(x, hv)) / V**2

        elems = []  # (x, y, Fx, Fy, Fz, M, mult, wing)
        k_ind = self.k_ind
        for j in range(len(st.yc)):
            qcw = q * st.chord[j] * st.width[j]
            wing = bool(st.wing[j])
            a = f0["a_loc"][j]
            hz = np.zeros(n)
            h34 = self.modal_height(j, self.x_34[j]) if wing else hz
            hqc = self.modal_height(j, self.x_qc[j]) if wing else hz
            alpha_rig = (U0 * (ix.e(ix.w) - self.x_34[j] * ix.e(ix.q)) - W0 * dvx) / V**2
            alpha_el = ix.zeros()
            if wing:
                for i in range(n):
                    tw = self.stw[j, i]
                    hv = U0 / V**2 * h34[i]
                    alpha_el[ix.eta[i]] += tw
                    alpha_el[ix.etad[i]] += hv * (1.0 - (A_k.sum() if unsteady else 0.0))
                    if unsteady:
                        for k in range(nl):
                            alpha_el[ix.lag[k, i]] += -A_k[k] * tw + A_k[k] * p_k[k] * hv
            clm0, clf0 = tr.cl_main[j], tr.cl_flap[j]
            dcl_main = a * (alpha_rig + alpha_el)
            dcl_flap = ix.zeros()
            if st.flap_chord[j] > 0:
                dcl_flap[ix.de] = cfg.elevator.effectiveness * f0["tau"][j] * a
            vv_qc = dVV(self.x_qc[j], hqc)
            dl = qcw * (2.0 * clm0 * vv_qc + dcl_main)
            cd0 = cfg.aero.cd0 + k_ind * (clm0 + clf0) ** 2
            dd = qcw * (2.0 * cd0 * vv_qc + 2.0 * k_ind * (clm0 + clf0) * (dcl_main + dcl_flap))
            l0, d0 = f0["lm"][j], f0["d"][j]
            af = dalpha(self.x_qc[j], hqc)
            g0 = f0["gam"][j]
            dgam = ix.zeros()
            if wing:
                for i in range(n):
                    dgam[ix.eta[i]] = -self.ssl[j, i]
            Fx = dl * sa + l0 * ca * af - dd * ca + d0 * sa * af
            Fz = (-dl * ca + l0 * sa * af) * math.cos(g0) + l0 * ca * math.sin(g0) * dgam - dd * sa - d0 * ca * af
            Fy = (-dl * ca + l0 * sa * af) * math.sin(g0) - l0 * ca * math.cos(g0) * dgam
            Mm = 2.0 * f0["M"][j] * vv_qc
            elems.append((self.x_qc[j], st.yc[j], Fx, Fy, Fz, Mm, 2.0, wing, j))
            if st.flap_chord[j] > 0:
                lf0 = f0["lf"][j]
                afl = dalpha(self.x_flap[j], hz)
                dlf = qcw * (2.0 * clf0 * dVV(self.x_flap[j], hz) + dcl_flap)
                elems.append((self.x_flap[j], st.yc[j], dlf * sa + lf0 * ca * afl, ix.zeros(),
                              -dlf * ca + lf0 * sa * afl, ix.zeros(), 2.0, False, j))
            if wing and unsteady:
                bj = 0.5 * st.chord[j]
                mapp = math.pi * rho * bj * bj * st.width[j]
                hmid = self.modal_height(j, self.x_mid[j])
                Fz_nc, M_nc = ix.zeros(), ix.zeros()
                for i in range(n):
                    tw = self.stw[j, i]
                    Fz_nc[ix.etadd[i]] += -mapp * hmid[i]
                    Fz_nc[ix.etad[i]] += -mapp * U0 * tw
                    M_nc[ix.etad[i]] += -mapp * U0 * bj / 2.0 * tw
                    M_nc[ix.etadd[i]] += -mapp * bj * bj / 8.0 * tw
                elems.append((self.x_mid[j], st.yc[j], ix.zeros(), ix.zeros(), Fz_nc, M_nc, 2.0, True, j))

        # point masses: d'Alembert + gravity perturbation
        th0 = a0
        p = self.pts
        gx = -G0 * math.cos(th0) * ix.e(ix.th)
        gz = -G0 * math.sin(th0) * ix.e(ix.th)
        masses = []  # (x, y, Fx, Fz, mult, wing, k)
        for k in range(len(p.m)):
            x = self.x_pt[k]
            ax = ix.e(ix.ud) + W0 * ix.e(ix.q)
            az = ix.e(ix.wd) - U0 * ix.e(ix.q) - x * ix.e(ix.qd)
            for i in range(n):
                az[ix.etadd[i]] += self.H[k, i]
            masses.append((x, p.y[k], p.m[k] * (gx - ax), p.m[k] * (gz - az), p.mult[k], bool(p.wing[k]), k))
        return dict(ix=ix, elems=elems, masses=masses, U0=U0, W0=W0, f0=f0)

    def wing_mac(self) -> float:
        """Mean aerodynamic chord of the outer wing panel [m] (reference chord of the Wagner lag)."""
        yr, tip = self.yr, self.plan.semi_span
        c2, _ = gauss_integral(lambda y: self.plan.c(y) ** 2, yr, tip, 9)
        c1, _ = gauss_integral(lambda y: self.plan.c(y), yr, tip, 9)
        return c2 / c1


def _equations(mdl: _Model, r: dict[str, Any]) -> np.ndarray:
    """Equations of motion as rows over xi (each row = 0): X, Z, pitch, then one per mode."""
    ix = r["ix"]
    n = ix.n
    eq = np.zeros((3 + n, ix.size))
    for (x, _y, Fx, _Fy, Fz, M, mult, wing, j) in r["elems"]:
        eq[0] += mult * Fx
        eq[1] += mult * Fz
        eq[2] += mult * (-x * Fz + M)
        if wing:
            h = mdl.modal_height(j, x)
            for i in range(n):
                eq[3 + i] += mult * (h[i] * Fz + mdl.stw[j, i] * M)
    for (x, _y, Fx, Fz, mult, wing, k) in r["masses"]:
        eq[0] += mult * Fx
        eq[1] += mult * Fz
        eq[2] += mult * (-x * Fz)
        if wing:
            for i in range(n):
                eq[3 + i] += mult * mdl.H[k, i] * Fz
    om = mdl.modes.omega
    zeta = mdl.cfg.wing.damping_ratio
    for i in range(n):
        eq[3 + i, ix.eta[i]] -= om[i] ** 2
        eq[3 + i, ix.etad[i]] -= 2.0 * zeta * om[i]
    return eq


def _root_loads(mdl: _Model, r: dict[str, Any]) -> np.ndarray:
    """Right-wing root loads (Fx..Mz, structural axes X aft, Y right, Z up) as rows over xi."""
    ix = r["ix"]
    F = np.zeros((3, ix.size))
    Mo = np.zeros((3, ix.size))
    xc, yc = mdl.x_cut, mdl.yr
    for (x, y, Fx, Fy, Fz, M, _mult, wing, _j) in r["elems"]:
        if not wing:
            continue
        F += np.array([Fx, Fy, Fz])
        Mo[0] += (y - yc) * Fz
        Mo[1] += -(x - xc) * Fz + M
        Mo[2] += (x - xc) * Fy - (y - yc) * Fx
    for (x, y, Fx, Fz, _mult, wing, _k) in r["masses"]:
        if not wing:
            continue
        F[0] += Fx
        F[2] += Fz
        Mo[0] += (y - yc) * Fz
        Mo[1] += -(x - xc) * Fz
        Mo[2] += -(y - yc) * Fx
    flip = np.array([-1.0, 1.0, -1.0])[:, None]
    return np.vstack([flip * F, flip * Mo])


def _static_root_loads(mdl: _Model) -> dict[str, float]:
    """1g wing-root loads (Section 3.1): trim aerodynamics + gravity on the right outer wing."""
    tr = mdl.trim
    f0 = mdl._static_forces(tr.alpha0, tr.delta0, tr.eta0)
    st = mdl.st
    w = st.wing
    xc, yc = mdl.x_cut, mdl.yr
    Fx = np.sum(f0["Fx_main"][w])
    Fy = np.sum(f0["Fy_main"][w])
    Fz = np.sum(f0["Fz_main"][w])
    dy = st.yc[w] - yc
    dx = mdl.x_qc[w] - xc
    Mx = np.sum(dy * f0["Fz_main"][w])
    My = np.sum(-dx * f0["Fz_main"][w] + f0["M"][w])
    Mz = np.sum(dx * f0["Fy_main"][w] - dy * f0["Fx_main"][w])
    p = mdl.pts
    sel = p.wing
    gx = -G0 * math.sin(tr.alpha0) * p.m[sel]
    gz = G0 * math.cos(tr.alpha0) * p.m[sel]
    dyp = p.y[sel] - yc
    dxp = mdl.x_pt[sel] - xc
    Fx += np.sum(gx)
    Fz += np.sum(gz)
    Mx += np.sum(dyp * gz)
    My += np.sum(-dxp * gz)
    Mz += np.sum(-dyp * gx)
    vals = [-Fx, Fy, -Fz, -Mx, My, -Mz]
    return {k: float(v) for k, v in zip(LOAD_OUTPUTS, vals)}


def _assemble(mdl: _Model) -> tuple[Plant, dict[str, Any]]:
    r = mdl.rows()
    ix = r["ix"]
    eq = _equations(mdl, r)
    acc = eq[:, ix.acc]
    rest = np.delete(eq, ix.acc, axis=1)  # columns: states then elevator
    G = -np.linalg.solve(acc, rest)  # accelerations = G @ [x; elevator]
    nx = ix.nx
    A = np.zeros((nx, nx))
    B = np.zeros((nx, 1))
    A[[ix.u, ix.w, ix.q], :] = G[:3, :nx]
    B[[ix.u, ix.w, ix.q], 0] = G[:3, nx]
    A[ix.th, ix.q] = 1.0
    for i in range(ix.n):
        A[ix.eta[i], ix.etad[i]] = 1.0
        A[ix.etad[i], :] = G[3 + i, :nx]
        B[ix.etad[i], 0] = G[3 + i, nx]
        for k in range(ix.nl):
            A[ix.lag[k, i], ix.lag[k, i]] = -mdl.lag_poles[k]
            A[ix.lag[k, i], ix.etad[i]] = 1.0

    def to_cd(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        rows = np.atleast_2d(rows)
        base = np.delete(rows, ix.acc, axis=1)
        full = base + rows[:, ix.acc] @ G
        return full[:, :nx], full[:, nx:]

    V, U0, W0 = mdl.fc.speed, r["U0"], r["W0"]
    out_rows: dict[str, np.ndarray] = {}
    out_rows["alpha"] = (U0 * ix.e(ix.w) - W0 * ix.e(ix.u)) / V**2
    out_rows["q"] = ix.e(ix.q)
    out_rows["theta"] = ix.e(ix.th)
    out_rows["u"] = ix.e(ix.u)
    az_cg = ix.e(ix.wd) - U0 * ix.e(ix.q)
    out_rows["nz_cg"] = -az_cg
    az_tip = az_cg - mdl.x_tip * ix.e(ix.qd)
    for i in range(ix.n):
        az_tip[ix.etadd[i]] += mdl.h_tip[i]
    out_rows["nz_tip_left"] = -az_tip
    out_rows["nz_tip_right"] = -az_tip
    tipd = ix.zeros()
    for i in range(ix.n):
        tipd[ix.eta[i]] = -mdl.h_tip[i]
    out_rows["tip_deflection"] = tipd
    loads = _root_loads(mdl, r)
    for name, row in zip(LOAD_OUTPUTS, loads):
        out_rows[name] = row
    order = ["alpha", "q", "theta", "nz_cg", "nz_tip_left", "nz_tip_right", *LOAD_OUTPUTS, "u", "tip_deflection"]
    Cs, Ds = zip(*(to_cd(out_rows[k]) for k in order))
    C, D = np.vstack(Cs), np.vstack(Ds)
    plant = Plant(
        A=A, B=B, C=C, D=D, inputs=("elevator",), outputs=tuple(order), states=ix.state_names(),
        name=f"{mdl.cfg.name}:MC{mdl.spec.id}",
        meta={"aircraft": mdl.cfg.name, "mass_case": mdl.spec.id, "fuel_fraction": mdl.spec.fuel_fraction},
    ).with_outputs({"eta_z_law": dict(ETA_Z_LAW_WEIGHTS)})
    # reorder so that eta_z_law follows the accelerations
    names = ["alpha", "q", "theta", "nz_cg", "nz_tip_left", "nz_tip_right", "eta_z_law", *LOAD_OUTPUTS, "u", "tip_deflection"]
    plant = plant.select(outputs=names)
    extra = dict(G=G, eq=eq, rows=r)
    return plant, extra


def _static_margins(mdl: _Model, eq: np.ndarray) -> tuple[float, float]:
    """Static margins [fraction of MAC], rigid and flexible (elastic modes in static equilibrium, restrained)."""
    ix = mdl.ix
    zw, mw = eq[1, ix.w], eq[2, ix.w]
    rigid = mw / (zw * mdl.mac)
    n = ix.n
    if n == 0:
        return float(rigid), float(rigid)
    # static equilibrium of the modes for a unit w: E_eta eta + E_w = 0
    e_eta = eq[3:, ix.eta]
    e_w = eq[3:, ix.w]
    eta = -np.linalg.solve(e_eta, e_w)
    zw_f = zw + eq[1, ix.eta] @ eta
    mw_f = mw + eq[2, ix.eta] @ eta
    return float(rigid), float(mw_f / (zw_f * mdl.mac))


def _in_vacuo(mdl: _Model) -> list[dict[str, float]]:
    """Free-free (coupled rigid-elastic) structural frequencies of the aircraft in vacuo."""
    n = mdl.n
    # generalised coordinates z (heave, down), theta (pitch), eta
    M = np.zeros((2 + n, 2 + n))
    M[0, 0] = mdl.mass
    M[1, 1] = mdl.I_yy
    M[0, 2:] = M[2:, 0] = mdl.L
    M[1, 2:] = M[2:, 1] = -mdl.J
    M[2:, 2:] = np.eye(n)
    K = np.zeros_like(M)
    K[2:, 2:] = np.diag(mdl.modes.omega**2)
    import scipy.linalg

    lam = scipy.linalg.eigh(K, M, eigvals_only=True)
    free = np.sqrt(np.clip(lam[2:], 0.0, None))
    return [
        {"mode": i + 1, "cantilever_rad_s": float(mdl.modes.omega[i]), "free_free_rad_s": float(free[i])}
        for i in range(n)
    ]


def build_mass_case(config: AircraftConfig, spec: MassCaseSpec) -> MassCase:
    """Build one mass case (see :func:`build_mass_cases`)."""
    from dzvload.models.laws import design_cas_gains, design_sas_gains

    mdl = _Model(config, spec)
    plant, extra = _assemble(mdl)
    sm_rigid, sm_flex = _static_margins(mdl, extra["eq"])
    sas = design_sas_gains(plant, config.control.sas.frequency, config.control.sas.damping)
    cas = design_cas_gains(plant, config.control.cas.frequency, config.control.cas.damping, config.control.cas.integrator_pole)
    fc = mdl.fc
    info = {
        "mass_kg": mdl.mass,
        "x_cg_m": mdl.X_cg,
        "x_cg_mac": (mdl.X_cg - _x_mac_le(mdl)) / mdl.mac,
        "I_yy_kg_m2": mdl.I_yy,
        "fuel_kg": {k: float(v) for k, v in mdl.fuel.items()},
        "trim": {"alpha0_rad": mdl.trim.alpha0, "elevator0_rad": mdl.trim.delta0, "thrust_N": mdl.trim.thrust,
                 "eta0": [float(v) for v in mdl.trim.eta0]},
        "static_margin_rigid": sm_rigid,
        "static_margin_flexible": sm_flex,
        "modes_in_vacuo": _in_vacuo(mdl),
        "flight": fc.to_dict(),
        "reference": {"area_m2": mdl.S, "span_m": mdl.b, "mac_m": mdl.mac, "aspect_ratio": mdl.AR,
                      "cl_alpha_per_rad": mdl.cl_alpha, "wing_mac_m": mdl.wing_mac(),
                      "elastic_axis_sweep_rad": mdl.modes.sweep},
        "lag_poles_rad_s": [float(v) for v in mdl.lag_poles],
        "inertial_coupling": {"L_kg": [float(v) for v in mdl.L], "J_kg_m": [float(v) for v in mdl.J]},
    }
    meta = dict(plant.meta)
    meta.update({"mass_kg": mdl.mass, "x_cg_m": mdl.X_cg, "I_yy_kg_m2": mdl.I_yy,
                 "alpha0_rad": mdl.trim.alpha0, "speed_m_s": fc.speed})
    plant = Plant(A=plant.A, B=plant.B, C=plant.C, D=plant.D, inputs=plant.inputs, outputs=plant.outputs,
                  states=plant.states, name=plant.name, meta=meta)
    return MassCase(
        id=spec.id, name=spec.name, fuel_fraction=spec.fuel_fraction, plant=plant,
        static_loads=_static_root_loads(mdl), sas_gains=sas, cas_gains=cas, info=info,
    )


def _x_mac_le(mdl: _Model) -> float:
    """X of the leading edge of the mean aerodynamic chord [m] (area-weighted, both sides)."""
    plan = mdl.plan
    num, _ = gauss_integral(lambda y: plan.c(y) * plan.xle(y), 0.0, plan.semi_span, 40)
    den, _ = gauss_integral(lambda y: plan.c(y), 0.0, plan.semi_span, 40)
    return num / den


def build_mass_cases(config: AircraftConfig | str | Path | None = None,
                     ids: Sequence[int] | None = None) -> list[MassCase]:
    """Build the surrogate aircraft's mass cases (deterministic).

    Parameters
    ----------
    config : AircraftConfig, path or None
        The aircraft description; ``None`` uses the built-in
        ``nacre_bwb_surrogate.yaml`` (7 mass cases of Table 1).
    ids : sequence of int, optional
        Only these mass case ids (in the order of the YAML).

    Returns
    -------
    list of MassCase

    Raises
    ------
    ModelError
        Invalid YAML, an unknown mass case id, an untrimmable case.
    """
    cfg = config if isinstance(config, AircraftConfig) else load_aircraft_config(config)
    specs = list(cfg.mass_cases)
    if ids is not None:
        known = {s.id for s in specs}
        for i in ids:
            if i not in known:
                raise ModelError("--mass-case", i, "one of " + ", ".join(str(k) for k in sorted(known)))
        specs = [s for s in specs if s.id in set(ids)]
    return [build_mass_case(cfg, s) for s in specs]


def classify_poles(case: MassCase) -> list[dict[str, Any]]:
    """Open-loop poles of a mass case with frequency, damping and a kind label.

    The kind comes from the eigenvector's energy: rigid body
    ``m (|u|² + |w|²) + I_yy |q|²``, elastic ``sum(|eta_dot_i|² + w_i² |eta_i|²)`` (unit
    modal masses), aerodynamic lag ``sum(w_i² |lag|²)`` (real poles only); the largest
    share names the pole (``rigid``, ``elastic`` with the dominant cantilever mode, or
    ``aero-lag``).

    Returns
    -------
    list of dict
        One per pole with Im >= 0: ``real, imag`` [1/s], ``wn`` [rad/s], ``zeta`` [-],
        ``kind``, ``mode`` (dominant cantilever mode number or None).
    """
    p = case.plant
    ev, vec = np.linalg.eig(p.A)
    m, iyy = case.info["mass_kg"], case.info["I_yy_kg_m2"]
    om = np.array([d["cantilever_rad_s"] for d in case.info["modes_in_vacuo"]])
    n = len(om)
    idx = {name: i for i, name in enumerate(p.states)}
    out = []
    for k in np.lexsort((ev.imag, ev.real)):
        lam = ev[k]
        if lam.imag < 0:
            continue
        v = vec[:, k]
        rig = m * (abs(v[idx["u"]]) ** 2 + abs(v[idx["w"]]) ** 2) + iyy * abs(v[idx["q"]]) ** 2
        el = np.array([abs(v[idx[f"eta{i + 1}_dot"]]) ** 2 + om[i] ** 2 * abs(v[idx[f"eta{i + 1}"]]) ** 2 for i in range(n)])
        lag = sum(om[i] ** 2 * abs(v[j]) ** 2 for name, j in idx.items() if name.startswith("lag")
                  for i in [int(name.split("_eta")[1]) - 1])
        shares = {"rigid": rig, "elastic": float(el.sum())}
        if abs(lam.imag) < 1e-6 * max(abs(lam), 1.0):
            shares["aero-lag"] = float(lag)  # lag states only give real poles
        kind = max(shares, key=shares.get)
        wn = float(abs(lam))
        out.append({
            "real": float(lam.real), "imag": float(lam.imag), "wn": wn,
            "zeta": float(-lam.real / wn) if wn > 0 else 1.0, "kind": kind,
            "mode": int(np.argmax(el)) + 1 if kind == "elastic" else None,
        })
    return out
