"""Flutter of the aeroelastic chain: the k-method (V-g), the p-k method and the state space's roots.

k-method: harmonic motion at reduced frequency k,
``[K/omega^2 (1 + i g) - M - rho/2 (b/k)^2 Q(ik)] q = 0`` (Theodorsen & Garrick; Bisplinghoff,
Ashley & Halfman 1955, section 9-6). Artificial damping ``g`` crosses zero at flutter; there
the k-method is exact.

p-k method (Hassig 1971, J. Aircraft 8(11)): at each airspeed the roots of
``s^2 M + s (C - q (b/V) Im Q/k) + K - q Re Q`` with ``Q`` at the reduced frequency of the
root itself, ``k = |Im s| b / V``, iterated. It tracks each mode's frequency and damping over
speed, real roots (divergence) included; at zero damping it is exact like the k-method.

The state space of Eq. 11-12 (:mod:`.coupled`) has the rational fit of Eq. 10 in place of the
tabulated GAFs; its eigenvalues beside the p-k roots measure what the fit does to flutter.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from dzvload.errors import ModelError


@dataclass(frozen=True)
class FlutterPoint:
    """Flutter speed [m/s], frequency [rad/s], reduced frequency [-] and branch index."""

    speed: float
    omega: float
    k: float
    branch: int


def k_method(mass: np.ndarray, stiffness: np.ndarray, q_of_k, ks, rho: float, b_ref: float):
    """V-g curves of a modal system.

    Parameters
    ----------
    mass, stiffness : array (n, n)
        Generalised mass [kg] and stiffness [N/m] (structural damping folded into
        ``stiffness`` as ``K (1 + i g_s)`` if wanted). Rigid modes (zero stiffness) take
        part in the motion and give no branch of their own (NaN).
    q_of_k : callable
        ``q_of_k(k) -> complex (n, n)``: generalised aerodynamic force per dynamic
        pressure (Eq. 9), positive doing work on the modes.
    ks : array
        Reduced frequencies omega b_ref / V [-], > 0, descending preferred.
    rho : float
        Air density [kg/m^3].
    b_ref : float
        Reference semichord [m].

    Returns
    -------
    speed, omega, g : arrays (n_k, n)
        Sorted per k by frequency ([m/s], [rad/s], [-]).
    """
    ks = np.asarray(ks, float)
    n = mass.shape[0]
    speed = np.zeros((len(ks), n))
    omega = np.zeros((len(ks), n))
    g = np.zeros((len(ks), n))
    for i, k in enumerate(ks):
        a = mass + 0.5 * rho * (b_ref / k) ** 2 * q_of_k(k)
        # K q = mu A q, mu = omega^2 / (1 + i g); rigid modes (zero stiffness) give mu = 0: no branch
        mu = scipy.linalg.eigvals(stiffness, a)
        tiny = 1e-12 * max(float(np.max(np.abs(mu))), 1e-300)
        with np.errstate(invalid="ignore", divide="ignore"):
            lam = np.where(np.abs(mu) > tiny, 1.0 / mu, complex(np.nan, np.nan))   # (1 + i g) / omega^2
        lam = lam[np.argsort(-np.nan_to_num(lam.real, nan=-np.inf))]
        with np.errstate(invalid="ignore", divide="ignore"):
            w = np.where(lam.real > 0, 1.0 / np.sqrt(np.abs(lam.real)), np.nan)
        omega[i], g[i] = w, lam.imag / lam.real
        speed[i] = w * b_ref / k
    return speed, omega, g


def first_crossing(speed: np.ndarray, omega: np.ndarray, g: np.ndarray, ks: np.ndarray,
                   noise: float = 1e-8) -> FlutterPoint:
    """Lowest-speed zero crossing of g from stable (g < 0) to unstable (g > 0), linearly interpolated.

    A sign change between values of ``|g|`` below ``noise`` is rounding, not flutter: a mode
    without aerodynamic force has no damping but the rounding of its (zero) coupling.
    """
    best = None
    for j in range(g.shape[1]):
        for i in range(len(ks) - 1):
            g0, g1 = g[i, j], g[i + 1, j]
            if not (np.isfinite(g0) and np.isfinite(g1)):
                continue
            if max(abs(g0), abs(g1)) <= noise:
                continue
            if g0 < 0.0 <= g1 or g1 < 0.0 <= g0:
                t = -g0 / (g1 - g0)
                v = speed[i, j] + t * (speed[i + 1, j] - speed[i, j])
                if (g0 < 0.0) != (speed[i + 1, j] > speed[i, j]):
                    continue  # crossing towards stability with increasing speed
                pt = FlutterPoint(float(v), float(omega[i, j] + t * (omega[i + 1, j] - omega[i, j])),
                                  float(ks[i] + t * (ks[i + 1] - ks[i])), j)
                if best is None or pt.speed < best.speed:
                    best = pt
    if best is None:
        raise ModelError("flutter", None, "no flutter crossing in the given reduced-frequency range")
    return best


# ----------------------------------------------------------------------------- p-k method
class TabulatedGaf:
    """GAFs per dynamic pressure tabulated at reduced frequencies, interpolated in ``k``.

    Cubic splines (``scipy.interpolate.CubicSpline``, not-a-knot) through the real and the
    imaginary parts of every entry. ``k`` below the smallest tabulated value is clamped
    to it; above the largest the GAFs are unknown (``None``): no extrapolation.
    """

    def __init__(self, ks, q):
        from scipy.interpolate import CubicSpline

        ks = np.asarray(ks, float)
        q = np.asarray(q, complex)
        order = np.argsort(ks)
        ks, q = ks[order], q[order]
        if len(ks) < 4 or np.any(np.diff(ks) <= 0.0) or ks[0] < 0.0:
            raise ModelError("aero.k", ks.tolist(), "at least 4 distinct reduced frequencies >= 0")
        self.k = ks
        self.k_max = float(ks[-1])
        positive = ks[ks > 0.0]
        self.k_floor = float(positive[0])
        self._re = CubicSpline(ks, q.real, axis=0)
        self._im = CubicSpline(ks, q.imag, axis=0)

    def __call__(self, k: float) -> np.ndarray | None:
        """``Q(ik)``, or None beyond the table."""
        if k > self.k_max * (1.0 + 1e-12):
            return None
        k = max(float(k), float(self.k[0]))
        return self._re(k) + 1j * self._im(k)

    def stiffness_damping(self, k: float) -> tuple[np.ndarray, np.ndarray] | None:
        """``(Re Q(ik), Im Q(ik) / k)`` (Hassig's split), or None beyond the table.

        Below the smallest positive tabulated ``k`` the aerodynamic damping ``Im Q / k`` is
        held at its value there: Theodorsen's ``k log k`` term gives it no finite limit at
        ``k = 0`` in rotation and elastic columns.
        """
        if k > self.k_max * (1.0 + 1e-12):
            return None
        kd = max(float(k), self.k_floor)
        return self._re(max(float(k), float(self.k[0]))), self._im(kd) / kd


def coupled_modes(q, tol: float = 1e-10) -> np.ndarray:
    """Modes with an aerodynamic force: their GAF row or column is not zero to ``tol``.

    ``q`` complex (n_k, n, n): a mode whose row and column are below ``tol`` times the
    largest mode's (an in-plane mode under strip theory, say) has structural damping only;
    its damping is rounding noise and any "crossing" of it is not flutter.
    """
    q = np.abs(np.asarray(q, complex))
    size = np.max(q, axis=(0, 2)) + np.max(q, axis=(0, 1))
    return size > tol * max(float(size.max()), 1e-300)


@dataclass(frozen=True)
class RootLoci:
    """Roots ``s = sigma + i omega`` [1/s] of tracked modes over airspeed (NaN where unknown).

    ``damping`` is ``g = 2 sigma / omega`` (the V-g convention: positive is unstable, about
    twice the damping ratio with the sign reversed); for a real root it is ``+-inf``.
    """

    speed: np.ndarray          # (n_v,) [m/s]
    roots: np.ndarray          # complex (n_v, n_b) [1/s]
    labels: tuple[str, ...]    # one per branch
    unconverged: tuple[tuple[str, float], ...] = ()   # (branch, speed) where the p-k iteration did not settle

    @property
    def omega(self) -> np.ndarray:
        return np.abs(self.roots.imag)

    @property
    def zeta(self) -> np.ndarray:
        with np.errstate(invalid="ignore", divide="ignore"):
            return -self.roots.real / np.abs(self.roots)

    @property
    def g(self) -> np.ndarray:
        with np.errstate(invalid="ignore", divide="ignore"):
            return 2.0 * self.roots.real / self.omega


@dataclass(frozen=True)
class Crossing:
    """An instability onset on one branch: ``kind`` "flutter" (oscillatory) or "divergence" (real root).

    ``speed`` [m/s] and ``omega`` [rad/s] are interpolated linearly between the speeds
    around the sign change of the root's real part; ``from_start`` marks a branch already
    unstable at the first speed (then ``speed`` is that speed).
    """

    kind: str
    speed: float
    omega: float
    branch: str
    from_start: bool = False


def _as_matrix(x, n: int) -> np.ndarray:
    x = np.asarray(x, float)
    return np.diag(x) if x.ndim == 1 else x


def pk_roots(mass, damping, stiffness, gaf: TabulatedGaf, speed: float, k: float, rho: float, b_ref: float):
    """All ``2n`` roots ``s`` [1/s] of Hassig's p-k equation at one airspeed and reduced frequency.

    ``[s^2 M + s (C - q (b/V) Im Q(ik)/k) + K - q Re Q(ik)] eta = 0``, ``q = rho V^2 / 2``
    (Hassig 1971, J. Aircraft 8(11); ``Q`` positive doing work on the modes). None when ``k``
    is beyond the table.
    """
    sd = gaf.stiffness_damping(k)
    if sd is None:
        return None
    qr, qi_k = sd
    n = mass.shape[0]
    q = 0.5 * rho * speed * speed
    kq = stiffness - q * qr
    cq = damping - q * (b_ref / speed) * qi_k
    minv = np.linalg.inv(mass)
    a = np.zeros((2 * n, 2 * n))
    a[:n, n:] = np.eye(n)
    a[n:, :n] = -minv @ kq
    a[n:, n:] = -minv @ cq
    return scipy.linalg.eigvals(a)


def _pk_root(m, c, kk, gaf, v, k, guess, rho, b_ref, tol, max_iter):
    """The root nearest ``guess`` with ``k = |Im s| b / V``: secant steps on the fixed point,
    then, if they do not settle (a root turning real), the plain fixed-point iteration.

    None beyond the GAF table, False without convergence.
    """

    def root_at(k):
        r = pk_roots(m, c, kk, gaf, v, k, rho, b_ref)
        if r is None:
            return None
        up = r[r.imag >= 0.0]
        return up[np.argmin(np.abs(up - guess))]

    k0 = k
    for secant in (True, False):
        k, prev = k0, None
        for _ in range(max_iter):
            s = root_at(k)
            if s is None:
                return None
            h = abs(s.imag) * b_ref / v - k               # fixed-point residual
            if abs(h) <= tol * max(k + h, gaf.k_floor):
                return s
            k_next = k + h
            if secant and prev is not None and prev[1] != h:
                k_sec = k - h * (k - prev[0]) / (h - prev[1])
                if k_sec >= 0.0:
                    k_next = k_sec
            prev = (k, h)
            k = k_next
    return False


def pk_method(mass, damping, stiffness, gaf: TabulatedGaf, speeds, rho: float, b_ref: float,
              branches=None, labels=None, tol: float = 1e-7, max_iter: int = 60) -> RootLoci:
    """p-k flutter solution: the roots of the tracked modes over the airspeeds ``speeds``.

    Each branch starts at the lowest speed from its in-vacuo root ``i omega_j`` and
    continues from its root at the previous speeds (linear extrapolation). At every speed
    the reduced frequency is iterated to match the root, ``k = |Im s| b / V``, until it
    changes by less than ``tol`` (relative); the root nearest the prediction is taken. At
    zero damping the p-k roots solve the harmonic equation exactly (they then agree with
    the k-method); elsewhere their damping is the usual p-k estimate. Speeds where the
    iteration needs the GAFs beyond the table's largest ``k`` give NaN, and so do those where
    it does not settle in ``max_iter`` steps (listed in ``unconverged``; the branch continues
    from its last root).

    Parameters
    ----------
    mass, damping, stiffness : arrays (n,) or (n, n)
        Generalised structural matrices.
    gaf : TabulatedGaf
        ``Q(ik)`` of the same n modes.
    speeds : array
        Airspeeds [m/s] at constant density ``rho`` (the Mach of the GAFs held).
    branches : sequence of int, optional
        Modes to track (default: those with ``stiffness > 0`` and an aerodynamic force,
        :func:`coupled_modes`).
    labels : sequence of str, optional
        Names of the tracked branches.
    """
    n = np.asarray(mass).shape[0]
    m, c, kk = _as_matrix(mass, n), _as_matrix(damping, n), _as_matrix(stiffness, n)
    speeds = np.asarray(speeds, float)
    if speeds.ndim != 1 or len(speeds) < 2 or np.any(np.diff(speeds) <= 0.0) or speeds[0] <= 0.0:
        raise ModelError("speeds", speeds.tolist(), "increasing airspeeds > 0, at least two")
    omega0 = np.sqrt(np.maximum(np.diag(kk) / np.diag(m), 0.0))
    if branches is None:
        aero = coupled_modes(np.stack([gaf(float(k)) for k in gaf.k]))
        branches = [j for j in range(n) if np.diag(kk)[j] > 0.0 and aero[j]]
    branches = list(branches)
    labels = tuple(labels) if labels is not None else tuple(f"mode {j + 1}" for j in branches)
    roots = np.full((len(speeds), len(branches)), complex(np.nan, np.nan))
    unconverged = []
    for b_i, j in enumerate(branches):
        for i, v in enumerate(speeds):
            known = np.flatnonzero(np.isfinite(roots[:i, b_i]))     # the branch so far
            if len(known) >= 2 and known[-1] == i - 1 and known[-2] == i - 2:
                w = (v - speeds[i - 1]) / (speeds[i - 1] - speeds[i - 2])
                guess = roots[i - 1, b_i] + w * (roots[i - 1, b_i] - roots[i - 2, b_i])
            elif len(known):
                guess = roots[known[-1], b_i]
            else:
                guess = 1j * omega0[j]
            s = _pk_root(m, c, kk, gaf, v, abs(guess.imag) * b_ref / v, guess, rho, b_ref, tol, max_iter)
            if s is False:        # no settled root here (a branch switching with a neighbour): left unknown
                unconverged.append((labels[b_i], float(v)))
            elif s is not None:
                roots[i, b_i] = s
    return RootLoci(speeds, roots, labels, tuple(unconverged))


def state_space_loci(a_of_speed, speeds, reference: RootLoci) -> RootLoci:
    """The eigenvalues of a state space ``A(V)`` nearest each reference root, speed by speed.

    ``a_of_speed(V)`` returns the system matrix at airspeed ``V``; the result has the
    reference's branches (NaN where the reference is NaN).
    """
    out = np.full(reference.roots.shape, complex(np.nan, np.nan))
    for i, v in enumerate(np.asarray(speeds, float)):
        lam = np.linalg.eigvals(a_of_speed(float(v)))
        up = lam[lam.imag >= 0.0]
        for b_i, ref in enumerate(reference.roots[i]):
            if np.isfinite(ref):
                out[i, b_i] = up[np.argmin(np.abs(up - ref))]
    return RootLoci(np.asarray(speeds, float), out, reference.labels)


def crossings(loci: RootLoci, noise: float = 1e-9) -> list[Crossing]:
    """Every instability onset of the loci, lowest speed first.

    A branch whose real part never exceeds ``noise`` times its root's magnitude is neutral
    (no aerodynamic damping) and has none. A root crossing into the right half plane is
    flutter when oscillatory, divergence when real.
    """
    out = []
    v = loci.speed
    for b_i, label in enumerate(loci.labels):
        r = loci.roots[:, b_i]
        ok = np.isfinite(r)
        if not ok.any() or np.max(np.abs(r[ok].real)) <= noise * np.max(np.abs(r[ok])):
            continue
        first = int(np.flatnonzero(ok)[0])
        if r[first].real > 0.0:
            kind = "flutter" if r[first].imag > 0.0 else "divergence"
            out.append(Crossing(kind, float(v[first]), float(abs(r[first].imag)), label, True))
        for i in range(len(v) - 1):
            r0, r1 = r[i], r[i + 1]
            if not (np.isfinite(r0) and np.isfinite(r1)) or not (r0.real <= 0.0 < r1.real):
                continue
            t = -r0.real / (r1.real - r0.real)
            w = abs(r0.imag) + t * (abs(r1.imag) - abs(r0.imag))
            kind = "flutter" if r1.imag > 0.0 else "divergence"
            out.append(Crossing(kind, float(v[i] + t * (v[i + 1] - v[i])), float(w), label))
    return sorted(out, key=lambda c: c.speed)
