"""Semi-empirical wing formulas (USAF DATCOM) that both built-in aircraft use.

References
----------
USAF Stability and Control DATCOM, section 4.1.3.2; Raymer, *Aircraft Design*, Eq. 12.6.
"""

from __future__ import annotations

import math

from dzvload.errors import InputError

__all__ = ["datcom_lift_slope"]


def datcom_lift_slope(aspect_ratio: float, mach: float, tan_half_chord_sweep: float, kappa: float = 1.0) -> float:
    """Lift-curve slope of a wing, DATCOM (Helmbold-Diederich/Polhamus) formula.

    CL_alpha = 2 pi A / (2 + sqrt(4 + (A beta / kappa)² (1 + tan² Lambda_c/2 / beta²)))

    Parameters
    ----------
    aspect_ratio : float
        A = b²/S [-].
    mach : float
        Mach number [-] (beta = sqrt(1 - M²)).
    tan_half_chord_sweep : float
        tan of the half-chord sweep [-].
    kappa : float
        Section lift slope over 2 pi [-].

    Returns
    -------
    float
        [1/rad], referred to S.
    """
    if not 0.0 <= mach < 1.0:
        raise InputError("flight.mach", mach, "a subsonic Mach number: 0 <= Mach < 1")
    beta = math.sqrt(1.0 - mach * mach)
    a = aspect_ratio
    return 2.0 * math.pi * a / (2.0 + math.sqrt(4.0 + (a * beta / kappa) ** 2 * (1.0 + tan_half_chord_sweep**2 / beta**2)))
