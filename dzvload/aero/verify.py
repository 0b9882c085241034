"""A built mass-case model checked against its own tabulated GAFs: flutter by three methods.

The state space of Eq. 11-12 carries the rational fit of Eq. 10 in place of the GAFs, so its
flutter and its modes are only as good as the fit. :func:`flutter_comparison` solves the
same structure three ways over a range of airspeeds at the flight point's density and Mach:

* the p-k method on the tabulated GAFs (:func:`dzvload.aero.flutter.pk_method`, splines in k);
* the k-method on the same GAFs (exact at the flutter point; its damping ``g`` elsewhere is
  an artificial structural damping, not the modes');
* the eigenvalues of the state space rebuilt at each speed from the same fit
  (:func:`dzvload.aero.coupled.modal_state_space`), matched to the p-k roots.

Both solutions use the same modes: the rigid modes and the lowest ``n_elastic`` elastic
modes (the fit restricted to them, :meth:`dzvload.aero.rfa.RationalApprox.restrict`), so a
difference between them is the fit's and nothing else. Modes without an aerodynamic force
are left out of the tracking (their damping is structural only) and listed.

Speeds are true airspeeds at the flight altitude (constant density and the GAFs' Mach): a
flutter analysis of the fit, not a matched-point clearance.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dzvload.aero import coupled
from dzvload.aero.flutter import (
    Crossing,
    FlutterPoint,
    RootLoci,
    TabulatedGaf,
    coupled_modes,
    crossings,
    first_crossing,
    k_method,
    pk_method,
    state_space_loci,
)
from dzvload.errors import InputError, ModelError

#: Default speed range as fractions of the flight speed (61 speeds, the flight speed among them).
SPEED_RANGE = (0.4, 1.6, 61)
#: Default number of elastic modes in the flutter solution.
N_ELASTIC = 20
#: The state space's flutter speed must agree with the p-k solution on the GAFs to this fraction.
FLUTTER_TOLERANCE = 0.02


@dataclass
class FlutterComparison:
    """Flutter of one mass case by the p-k method, the k-method and the state space."""

    mass_case: int
    speeds: np.ndarray
    flight_speed: float
    pk: RootLoci
    state_space: RootLoci
    k_method: FlutterPoint | None
    ignored: tuple[str, ...]          # modes without aerodynamic force
    unstable_roots: np.ndarray        # the state space's unstable roots at the flight speed that no branch tracks
    k_max: float

    @property
    def pk_onsets(self) -> list[Crossing]:
        return crossings(self.pk)

    @property
    def state_space_onsets(self) -> list[Crossing]:
        return crossings(self.state_space)

    def first(self, method: str, kind: str = "flutter") -> Crossing | None:
        """The lowest-speed onset of ``kind`` by ``method`` (``pk`` or ``state_space``), None in range."""
        found = [c for c in (self.pk_onsets if method == "pk" else self.state_space_onsets) if c.kind == kind]
        return found[0] if found else None

    @property
    def flutter_error(self) -> float | None:
        """Relative difference of the state space's flutter speed from the p-k one.

        0 when neither flutters in the range, ``inf`` when one does and the other does not,
        None never.
        """
        a, b = self.first("pk"), self.first("state_space")
        if a is None and b is None:
            return 0.0
        if a is None or b is None:
            return float("inf")
        return abs(b.speed - a.speed) / a.speed

    def at_flight_speed(self) -> dict[str, float]:
        """Largest frequency [relative] and damping-ratio [absolute] differences at the flight speed.

        Over the branches inside the GAF table there; ``n_modes`` counts them.
        """
        i = int(np.argmin(np.abs(self.speeds - self.flight_speed)))
        wp, ws = self.pk.omega[i], self.state_space.omega[i]
        zp, zs = self.pk.zeta[i], self.state_space.zeta[i]
        ok = np.isfinite(wp) & np.isfinite(ws)
        if not ok.any():
            return {"n_modes": 0, "frequency": float("nan"), "damping_ratio": float("nan")}
        return {"n_modes": int(ok.sum()),
                "frequency": float(np.max(np.abs(ws[ok] - wp[ok]) / np.maximum(wp[ok], 1e-12))),
                "damping_ratio": float(np.max(np.abs(zs[ok] - zp[ok])))}


def speed_grid(flight_speed: float, spec: str | None = None) -> np.ndarray:
    """Airspeeds [m/s] from ``"MIN:MAX:N"`` (default :data:`SPEED_RANGE` of the flight speed)."""
    if spec is None:
        lo, hi, n = SPEED_RANGE
        return np.linspace(lo, hi, n) * flight_speed
    parts = spec.split(":")
    try:
        lo, hi, n = float(parts[0]), float(parts[1]), int(parts[2])
        if len(parts) != 3:
            raise ValueError
    except (ValueError, IndexError):
        raise InputError("--speeds", spec, "MIN:MAX:N, airspeeds in m/s and a count (e.g. 100:400:61)") from None
    if not (0.0 < lo < hi) or n < 2:
        raise InputError("--speeds", spec, "0 < MIN < MAX [m/s] and N >= 2")
    return np.linspace(lo, hi, n)


def flutter_comparison(ac, m, speeds=None, n_elastic: int = N_ELASTIC,
                       reuse: FlutterComparison | None = None) -> FlutterComparison:
    """Flutter of the built mass case ``m`` (:class:`dzvload.aero.pipeline.MassCaseModel`).

    Parameters
    ----------
    ac : Aircraft
        Gives the reference semichord and the flight point (density, speed).
    m : MassCaseModel
        Its modes, tabulated GAFs and the fit the state space was built from.
    speeds : array, optional
        Airspeeds [m/s] (default :func:`speed_grid`).
    n_elastic : int
        Elastic modes in both solutions (at most the model's).
    reuse : FlutterComparison, optional
        A comparison of the same modes and GAFs (another fit of them) whose p-k and k-method
        solutions are taken as they are: only the state space is solved again.
    """
    modal = m.modal
    nr, nm = modal.n_rigid, modal.n_modes
    if n_elastic < 1:
        raise InputError("--modes", n_elastic, "at least one elastic mode")
    keep = np.arange(min(nr + n_elastic, nm))
    speeds = speed_grid(ac.flight.speed) if speeds is None else np.asarray(speeds, float)
    rho, b = ac.flight.density, ac.b_ref
    mass = modal.modal_mass[keep]
    damp = (2.0 * modal.damping * modal.omega * modal.modal_mass)[keep]
    stiff = modal.modal_stiffness[keep]
    q = m.gaf.q_hh[:, keep][:, :, keep]
    gaf = TabulatedGaf(m.gaf.k, q)
    aero = coupled_modes(q)
    names = [modal.rigid_names[j] if j < nr else f"elastic {j - nr + 1}" for j in keep]
    branches = [j for j in keep if j >= nr and aero[j]]
    ignored = tuple(names[j] for j in keep if j >= nr and not aero[j])
    if not branches:
        raise ModelError("modes", n_elastic, "no elastic mode with an aerodynamic force")
    if reuse is not None and np.array_equal(reuse.speeds, speeds):
        pk = reuse.pk
    else:
        reuse = None
        pk = pk_method(mass, damp, stiff, gaf, speeds, rho, b, branches=branches, labels=[names[j] for j in branches])
    fit = m.fit.restrict(keep, np.r_[keep, nm])    # the control column stays (Eq. 12 needs it)

    def a_of(v):
        return coupled.modal_state_space(mass, damp, stiff, fit, 0.5 * rho * v * v, v, b)[0]

    ss = state_space_loci(a_of, speeds, pk)
    i = int(np.argmin(np.abs(speeds - ac.flight.speed)))
    lam = np.linalg.eigvals(a_of(float(speeds[i])))
    tracked = ss.roots[i][np.isfinite(ss.roots[i])]
    rest = [z for z in lam if z.imag >= 0.0 and z.real > 1e-9 * max(abs(z), 1.0)
            and not np.any(np.isclose(z, tracked, rtol=1e-12, atol=0.0))]
    ks = np.geomspace(gaf.k_max, gaf.k_floor, 200)
    if reuse is not None:
        kpt = reuse.k_method
    else:
        try:
            sp, om, g = k_method(np.diag(mass), np.diag(stiff), gaf, ks, rho, b)
            kpt = first_crossing(sp, om, g, ks)
            kpt = kpt if speeds[0] <= kpt.speed <= speeds[-1] else None
        except ModelError:
            kpt = None
    return FlutterComparison(m.case.number, speeds, float(ac.flight.speed), pk, ss, kpt, ignored,
                             np.array(sorted(rest, key=lambda z: -z.real)), gaf.k_max)


def unstable_above_table(ac, m) -> np.ndarray:
    """The full state space's unstable poles oscillating faster than the GAF table reaches
    (``omega > k_max V / b_ref``), upper half plane, fastest-growing first: neither the
    response nor the flutter check sees them, and no tabulated GAF backs them (the fit's
    extrapolation)."""
    lam = np.linalg.eigvals(m.full.A)
    w_table = float(m.gaf.k.max()) * ac.flight.speed / ac.b_ref
    bad = lam[(lam.real > 1e-9 * np.maximum(np.abs(lam), 1.0)) & (lam.imag > w_table)]
    return bad[np.argsort(-bad.real)]


#: Outputs whose response the build compares with the GAFs' (the eta_z law and the wing-root loads).
RESPONSE_OUTPUTS = ("eta_z_law", "Fx", "Fy", "Fz", "Mx", "My", "Mz")
#: Frequency band [rad/s] and count of the comparison (log spaced).
RESPONSE_BAND = (0.1, 30.0, 80)
#: The state space's response may differ from the GAFs' by this fraction of its peak.
RESPONSE_TOLERANCE = 0.05


def exact_response(ac, m, w) -> np.ndarray:
    """Elevator-to-output frequency response of the mass case from GAFs computed at each frequency.

    No rational fit: at each ``omega`` the GAFs of the modes and the wing-root loads are
    computed at ``k = omega b / V`` by the aircraft's own aerodynamics
    (:func:`dzvload.aero.gafs.compute_gaf`) and the harmonic equations solved,
    ``[-omega^2 M + i omega C + K - q Q(ik)] eta = q Q_c(ik) delta`` (Eq. 9, 11), with the
    outputs of Eq. 16: ``alpha = Ry - i omega Tz / V``, ``q = i omega Ry``, ``theta = Ry``,
    accelerations ``-omega^2 phi_z eta`` and loads ``q Q_load(ik) [eta; delta] + omega^2 I eta``
    (aerodynamic plus d'Alembert, force summation). Returns complex (n_w, 13) in the order of
    :data:`dzvload.aero.coupled.OUTPUT_NAMES`.
    """
    from dataclasses import replace

    from dzvload.aero.aircraft import cut_resultant
    from dzvload.aero.gafs import compute_gaf

    w = np.asarray(w, float)
    v, q, b = ac.flight.speed, ac.flight.dynamic_pressure, ac.b_ref
    aero = ac.config.aero.model_copy(update={"k": [float(x) for x in w * b / v]})
    gaf = compute_gaf(replace(ac, config=ac.config.model_copy(update={"aero": aero})), m.modal, m.trim)
    modal = m.modal
    n = modal.n_modes
    mass, stiff = modal.modal_mass, modal.modal_stiffness
    damp = 2.0 * modal.damping * modal.omega * modal.modal_mass
    r_out = cut_resultant(ac.beam, ac.outboard_nodes, ac.cut_node)
    inertia = r_out @ modal.mass_matrix @ modal.phi
    pz = {key: modal.phi[6 * ac.sensor_nodes[key] + 2] for key in ("cg", "tip")}
    out = np.zeros((len(w), len(coupled.OUTPUT_NAMES)), complex)
    for i, wi in enumerate(w):
        dyn = np.diag(-wi * wi * mass + 1j * wi * damp + stiff) - q * gaf.q_hh[i, :, :n]
        eta = np.linalg.solve(dyn, q * gaf.q_hh[i, :, n])
        acc = -wi * wi * eta
        tz, ry = eta[1], eta[2]
        a_cg, a_tip = pz["cg"] @ acc, pz["tip"] @ acc
        loads = q * (gaf.q_load[i, :, :n] @ eta + gaf.q_load[i, :, n]) - inertia @ acc
        out[i] = [ry - 1j * wi * tz / v, 1j * wi * ry, ry, a_cg, a_tip, a_tip, a_tip - a_cg, *loads]
    return out


def response_grid(band=RESPONSE_BAND) -> np.ndarray:
    """The comparison's frequencies [rad/s]: ``band`` = (low, high, count), log spaced."""
    return np.geomspace(band[0], band[1], int(band[2]))


def response_errors(exact: np.ndarray, w, plant, outputs=RESPONSE_OUTPUTS) -> dict[str, float]:
    """Per output: ``max_w |G_ss - G_gaf| / max_w |G_gaf|`` of ``plant`` against ``exact``
    (:func:`exact_response` on the frequencies ``w``)."""
    ss = coupled.freqresp(plant.A, plant.B, plant.C, plant.D, w)[:, :, 0]
    err = {}
    for name in outputs:
        j = list(coupled.OUTPUT_NAMES).index(name)
        k = list(plant.outputs).index(name)
        peak = float(np.max(np.abs(exact[:, j])))
        err[name] = float(np.max(np.abs(ss[:, k] - exact[:, j])) / peak) if peak > 0 else 0.0
    return err
