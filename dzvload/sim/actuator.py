"""The elevator actuator: first-order lag with a rate limit and a position limit.

The paper (section 5) simulates the elevator with saturation at +-30 deg and a rate
limit of +-30 deg/s; it does not state a lag time constant, so ``tau`` is always given
by the caller.

Semantics (the contract the engine and :mod:`dzvload.sim.reference` both implement)
-----------------------------------------------------------------------------------
``delta`` is the *incremental* deflection from trim [rad] and ``c`` the actuator
command [rad]; the position limits are incremental too (``pos_min < 0 < pos_max``).

* ``tau > 0``::

      d(delta)/dt = clip((clip(c, pos_min, pos_max) - delta) / tau, -rate_limit, +rate_limit)

  a first-order lag towards the saturated command whose speed is clipped. The
  right-hand side is continuous (Lipschitz) in ``c`` and ``delta``. The position limit
  acts on the command, as a flight-control computer's command limiter (the Simulink
  chain saturation -> 1/tau -> rate saturation -> integrator): the deflection approaches
  a limit as the lag does and stays inside. A servo whose stops catch the deflection
  itself (an integrator with limited output) would reach the limit in finite time and
  leave it as soon as the command turns; the two agree for ``tau = 0``.
* ``tau == 0``: an ideal rate limiter followed by saturation. ``delta`` equals
  ``clip(c, pos_min, pos_max)`` exactly while that signal moves no faster than
  ``rate_limit``; otherwise ``delta`` moves at ``+-rate_limit`` towards it until it has
  caught up. This is the limit ``tau -> 0`` of the lagged actuator.

Infinite limits (``rate_limit = inf``, ``pos_min = -inf``, ``pos_max = inf``) switch
the corresponding nonlinearity off.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from dzvload.errors import InputError

#: The paper's elevator position limit, section 5: +-30 deg [rad].
PAPER_ELEVATOR_POSITION_LIMIT = math.radians(30.0)
#: The paper's elevator rate limit, section 5: +-30 deg/s [rad/s].
PAPER_ELEVATOR_RATE_LIMIT = math.radians(30.0)


@dataclass(frozen=True)
class Actuator:
    """A rate- and position-limited first-order actuator (see the module docstring).

    Parameters
    ----------
    tau : float
        Lag time constant [s], ``>= 0``; ``0`` is an ideal rate limiter + saturation.
    rate_limit : float
        Largest deflection rate magnitude [rad/s], ``> 0`` (``inf``: no rate limit).
    pos_min, pos_max : float
        Position limits of the incremental deflection [rad], ``pos_min < 0 < pos_max``
        (``-inf`` / ``inf``: no limit).

    Raises
    ------
    InputError
        If a parameter is NaN or out of its range (``where`` names the field).
    """

    tau: float
    rate_limit: float = math.inf
    pos_min: float = -math.inf
    pos_max: float = math.inf

    def __post_init__(self) -> None:
        for name in ("tau", "rate_limit", "pos_min", "pos_max"):
            value = getattr(self, name)
            if not isinstance(value, (int, float, np.floating, np.integer)) or math.isnan(value):
                raise InputError(f"actuator.{name}", value, "a real number")
            object.__setattr__(self, name, float(value))
        if not (0.0 <= self.tau < math.inf):
            raise InputError("actuator.tau", self.tau, "a finite time constant >= 0 s")
        if not self.rate_limit > 0.0:
            raise InputError("actuator.rate_limit", self.rate_limit, "a rate limit > 0 rad/s (inf for none)")
        if not self.pos_min < 0.0:
            raise InputError("actuator.pos_min", self.pos_min, "an incremental limit < 0 rad (trim inside the limits)")
        if not self.pos_max > 0.0:
            raise InputError("actuator.pos_max", self.pos_max, "an incremental limit > 0 rad (trim inside the limits)")

    @classmethod
    def paper_elevator(cls, tau: float) -> "Actuator":
        """The paper's elevator (section 5): +-30 deg, +-30 deg/s, with lag ``tau`` [s]."""
        return cls(
            tau=tau,
            rate_limit=PAPER_ELEVATOR_RATE_LIMIT,
            pos_min=-PAPER_ELEVATOR_POSITION_LIMIT,
            pos_max=PAPER_ELEVATOR_POSITION_LIMIT,
        )

    @property
    def ideal(self) -> bool:
        """True for ``tau == 0`` (ideal rate limiter + saturation, no lag)."""
        return self.tau == 0.0

    def target(self, c):
        """The saturated command ``clip(c, pos_min, pos_max)`` [rad] (array or scalar)."""
        return np.clip(c, self.pos_min, self.pos_max)

    def rate(self, c, delta):
        """Deflection rate ``d(delta)/dt`` [rad/s] of the lagged actuator (``tau > 0``).

        Parameters
        ----------
        c : float or ndarray
            Actuator command [rad].
        delta : float or ndarray
            Incremental deflection [rad].

        Returns
        -------
        float or ndarray
            ``clip((clip(c, pos_min, pos_max) - delta) / tau, -rate_limit, rate_limit)``.

        Raises
        ------
        ValueError
            For ``tau == 0``, where the rate is not a function of ``(c, delta)``.
        """
        if self.ideal:
            raise ValueError("the ideal actuator (tau = 0) has no rate function of (c, delta)")
        return np.clip((self.target(c) - delta) / self.tau, -self.rate_limit, self.rate_limit)
