"""The battery's charge through a flight: drawn from the throttle, bounded by full-throttle endurance.

``Charge`` is the state of the packs in the air (how much is used); the packs themselves, as the
catalog lists them, are ``hardware.catalog.BatteryPack``.

The thesis (§3.4.1, eq. 50-52) only gives the pack's life at full throttle. Between zero and full
we use the ideal-rotor law, written out so it can be checked:

- a fan's thrust and its shaft torque both grow as the square of its speed (constant thrust and
  torque coefficients), so at throttle u = T / T_max the speed is sqrt(u) of full speed and the
  torque u of full torque;
- the motor current is I_m = tau / K_t (eq. 51), so I_m = u I_full;
- the speed controller chops the pack voltage with a duty equal to the speed share, sqrt(u), so
  the pack delivers duty x I_m: **I_pack(u) = I_full u^(3/2)** (the pack's power goes as
  T^(3/2), the momentum-theory power of a rotor).

At full throttle this is the current that empties the usable charge in ``endurance_s`` (the
thesis's figure or its formula, chosen in the mission file), so the share of the charge used is
the integral of u^(3/2) dt / endurance_s. "Exhausted" means the usable charge is gone: the 20 %
that eq. 52 keeps back is already left out of ``endurance_s``, and the fans stop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from rhex_mj.errors import RhexError

CURRENT_EXPONENT = 1.5
"""I_pack proportional to u^1.5 (module docstring)."""


def current_share(throttle: float, exponent: float = CURRENT_EXPONENT) -> float:
    """Pack current at ``throttle`` (0..1 of full thrust) as a share of the full-throttle current."""
    u = min(max(throttle, 0.0), 1.0)
    return u ** exponent


def seconds_at(throttle: float, endurance_s: float, exponent: float = CURRENT_EXPONENT) -> float:
    """How long a full battery lasts held at ``throttle``: endurance_s / u^exponent."""
    share = current_share(throttle, exponent)
    return math.inf if share <= 0 else endurance_s / share


@dataclass
class Charge:
    """Charge used so far, as a share of the usable charge (0 full, 1 exhausted)."""

    endurance_s: float  # usable charge lasts this long at full throttle
    exponent: float = CURRENT_EXPONENT
    used: float = 0.0  # share of the usable charge already drawn (a part-charged start > 0)
    exhausted_at_s: float | None = field(default=None)

    def __post_init__(self) -> None:
        if not (self.endurance_s > 0 and math.isfinite(self.endurance_s)):
            raise RhexError(f"battery endurance must be a positive number of seconds, got {self.endurance_s}")
        if not 0 <= self.used <= 1:
            raise RhexError(f"battery charge already used must be between 0 and 1, got {self.used}")
        if self.exponent <= 0:
            raise RhexError(f"battery current exponent must be > 0, got {self.exponent}")

    @property
    def remaining(self) -> float:
        return max(0.0, 1.0 - self.used)

    @property
    def exhausted(self) -> bool:
        return self.used >= 1.0

    def draw(self, throttle: float, seconds: float, now_s: float = 0.0) -> float:
        """Run at ``throttle`` for ``seconds`` (ending at ``now_s``); returns the throttle the pack
        can actually give (0 once exhausted). Throttle is held constant between control events,
        so this integral is exact."""
        if self.exhausted:
            return 0.0
        share = current_share(throttle, self.exponent)
        if share <= 0.0 or seconds <= 0.0:
            return throttle
        need = share * seconds / self.endurance_s
        if self.used + need >= 1.0:  # runs dry inside this interval
            left = (1.0 - self.used) * self.endurance_s / share
            self.exhausted_at_s = now_s - seconds + left
            self.used = 1.0
            return 0.0
        self.used += need
        return throttle

    def share_for(self, throttle: float, seconds: float) -> float:
        """Share of the usable charge that ``seconds`` at ``throttle`` would draw."""
        return current_share(throttle, self.exponent) * seconds / self.endurance_s


Battery = Charge
"""The old name, kept while ``control/pilot.py``, ``missions/hybrid.py`` and ``tests/test_pilot.py``
(other owners' files) still import it; new code says ``Charge``."""
