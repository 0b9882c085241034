"""International Standard Atmosphere (ISA 1976, up to 20 km) and the flight condition.

The paper gives the flight point as Ma = 0.85 and dynamic pressure q = 11069 Pa
(caption of Fig. 4). For a perfect gas q = 0.5 rho V² = 0.5 gamma p M², so the static
pressure is p = q / (0.7 M²) and the ISA altitude follows from p.

References
----------
U.S. Standard Atmosphere, 1976 (NOAA/NASA/USAF), layers 0-11 km (lapse rate
-6.5 K/km) and 11-20 km (isothermal, 216.65 K).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

from dzvload.errors import ModelError

#: Specific gas constant of air [J/(kg·K)].
R_AIR = 287.05287
#: Ratio of specific heats of air [-].
GAMMA = 1.4
#: Standard gravity [m/s²].
G0 = 9.80665
#: Sea-level ISA pressure [Pa] and temperature [K].
P0, T0 = 101325.0, 288.15
#: Troposphere lapse rate [K/m].
LAPSE = -0.0065
#: Tropopause altitude [m], temperature [K] and pressure [Pa].
H11 = 11000.0
T11 = T0 + LAPSE * H11
P11 = P0 * (T11 / T0) ** (-G0 / (LAPSE * R_AIR))
#: Upper limit of the isothermal layer [m].
H20 = 20000.0
P20 = P11 * math.exp(-G0 * (H20 - H11) / (R_AIR * T11))


@dataclass(frozen=True)
class FlightCondition:
    """A steady level flight point in the ISA.

    Attributes
    ----------
    mach : float
        Mach number [-].
    dynamic_pressure : float
        q = 0.5 rho V² [Pa].
    altitude : float
        Geopotential ISA altitude [m].
    pressure, temperature, density : float
        Static values [Pa], [K], [kg/m³].
    speed_of_sound, speed : float
        [m/s]; speed is the true airspeed V.
    """

    mach: float
    dynamic_pressure: float
    altitude: float
    pressure: float
    temperature: float
    density: float
    speed_of_sound: float
    speed: float

    def to_dict(self) -> dict[str, float]:
        """Plain dict of the attributes (SI)."""
        return asdict(self)


def isa(altitude: float) -> tuple[float, float, float]:
    """ISA pressure, temperature and density at a geopotential altitude.

    Parameters
    ----------
    altitude : float
        Geopotential altitude [m], 0 <= h <= 20000.

    Returns
    -------
    (pressure [Pa], temperature [K], density [kg/m³])
    """
    h = float(altitude)
    if not (0.0 <= h <= H20):
        raise ModelError("altitude", h, "0 to 20000 m (ISA troposphere and lower stratosphere)")
    if h <= H11:
        t = T0 + LAPSE * h
        p = P0 * (t / T0) ** (-G0 / (LAPSE * R_AIR))
    else:
        t = T11
        p = P11 * math.exp(-G0 * (h - H11) / (R_AIR * T11))
    return p, t, p / (R_AIR * t)


def altitude_from_pressure(pressure: float) -> float:
    """Inverse of :func:`isa` for the pressure: geopotential altitude [m] at *pressure* [Pa]."""
    p = float(pressure)
    if not (P20 <= p <= P0):
        raise ModelError("pressure", p, f"{P20:.0f} to {P0:.0f} Pa (ISA 0-20 km)")
    if p >= P11:
        return (T0 / LAPSE) * ((p / P0) ** (-LAPSE * R_AIR / G0) - 1.0)
    return H11 - R_AIR * T11 / G0 * math.log(p / P11)


def flight_condition(mach: float, dynamic_pressure: float) -> FlightCondition:
    """Flight condition from Mach number and dynamic pressure (ISA).

    Parameters
    ----------
    mach : float
        Mach number [-], 0 < M < 1 (subsonic surrogate).
    dynamic_pressure : float
        q [Pa] > 0.

    Returns
    -------
    FlightCondition
        With p = q / (0.5 gamma M²), the ISA altitude at p, and V = M a.
    """
    if not (0.0 < mach < 1.0):
        raise ModelError("flight.mach", mach, "0 < Mach < 1")
    if not dynamic_pressure > 0.0:
        raise ModelError("flight.dynamic_pressure", dynamic_pressure, "a positive value in Pa")
    p = dynamic_pressure / (0.5 * GAMMA * mach**2)
    h = altitude_from_pressure(p)
    _, t, rho = isa(h)
    a = math.sqrt(GAMMA * R_AIR * t)
    return FlightCondition(
        mach=float(mach), dynamic_pressure=float(dynamic_pressure), altitude=h, pressure=p,
        temperature=t, density=rho, speed_of_sound=a, speed=mach * a,
    )


def flight_condition_at_temperature(mach: float, dynamic_pressure: float, temperature: float) -> FlightCondition:
    """Flight condition from Mach number, dynamic pressure and a given static temperature.

    For an aircraft description that states its temperature rather than an ISA altitude:
    ``p = q / (0.5 gamma M²)``, ``rho = p / (R T)``, ``V = M sqrt(gamma R T)`` (so that
    ``0.5 rho V² = q``). *altitude* is the ISA pressure altitude of ``p``, NaN outside 0-20 km.

    Parameters
    ----------
    mach : float
        Mach number [-], 0 < M < 1.
    dynamic_pressure : float
        q [Pa] > 0.
    temperature : float
        Static temperature [K] > 0.
    """
    if not (0.0 < mach < 1.0):
        raise ModelError("flight.mach", mach, "0 < Mach < 1")
    if not dynamic_pressure > 0.0:
        raise ModelError("flight.dynamic_pressure", dynamic_pressure, "a positive value in Pa")
    if not temperature > 0.0:
        raise ModelError("flight.temperature", temperature, "a positive value in K")
    p = dynamic_pressure / (0.5 * GAMMA * mach**2)
    h = altitude_from_pressure(p) if P20 <= p <= P0 else float("nan")
    a = math.sqrt(GAMMA * R_AIR * temperature)
    return FlightCondition(
        mach=float(mach), dynamic_pressure=float(dynamic_pressure), altitude=h, pressure=p,
        temperature=float(temperature), density=p / (R_AIR * temperature), speed_of_sound=a, speed=mach * a,
    )
