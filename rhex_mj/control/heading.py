"""Heading hold on the ground for the planar robot: the Buehler clock with a left/right sweep
difference, from the yaw the robot measures.

The open-loop clock drifts in yaw (the planar model's root keeps a yaw hinge): each stride's
contact leaves a small yaw impulse, and over a course's 40 m these add up to tens of degrees,
enough to turn the robot away from the course. RHex turns by sweeping its legs farther on one
side than on the other (Saranli, Buehler & Koditschek 2001: the clock's turning parameter), so
the hold is the same clock on two sides: the left legs sweep s - delta, the right s + delta, and
the side that sweeps farther pushes farther each stride, turning the robot toward the other
(delta > 0 turns it left, toward +yaw). delta = k_psi (psi* - psi) - k_r r (psi the body's yaw,
r its yaw rate: what an IMU on the body reads), within ``max_sweep_difference_rad``, acting
only on the error beyond ``deadband_rad``: within a few degrees the open clock turns itself back
(a yawed body's push along the planar model's x slide aligns it), and left alone there the legs
meet every edge as the open clock does, the clock the walkable limits were measured with.

Gaps (issue 12; ``tests/test_course_heading.py``): with the course's duty factor of 0.55 one
tripod stands alone through most of each stance. Where one of its front feet lands on a gap's
near lip the corner pushes that side on, the body yaws 1.5-2 rad/s for 0.1 s (10-14 deg), the
next foot on the lip doubles it, and the yawed robot drops a leg in and tumbles: the falls at
gaps of 0.09-0.12 m on development courses 147 and 152 (0.25) and 141 (0.5). With the yaw hinge
locked the same walks cross. A hold that reads the yaw only at the clock's segment boundaries
(0.11 s apart through a stance) answers after the second kick, so this one reads it again every
``RECHECK_S`` and re-anchors both sides' clocks to a new sweep difference at once, and acts
beyond 3 deg (the flat-ground wobble is about +-1.5 deg) at 2 per radian. Over 400 walks at gaps
of 0.10 and 0.12 m started 1.4-2.1 m before them: 62 fell with the old hold (1 per radian beyond
10 deg, read at the boundaries), 43 with these gains read at the boundaries only, 8 with this
hold. Stiffer (4 per radian, up to 1 rad) fell 3 times in 400 but lost a step-up start at 0.07 m;
a duty factor of 0.62 fell none but failed starts at the bump and slope limits.

``control.attitude.SteeredGait`` is the 3D robot's version, which also keeps a line in y; the
planar robot has no y, so only the heading is held here. Both have ``control.gait.Gait``'s
interface (``start``, ``stop``, ``next_event``, ``update``, ``command(sim, step, out)``), so a
pilot that drives a gait itself can drive this one instead.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from rhex_mj.control.gait import BuehlerClock, SplitGait


RECHECK_S = 0.01
"""Between the clock's segment boundaries the steer is read this often (0 or less: never)."""
RESTEER_RAD = 0.02
"""... and the clocks re-anchored where it moved more than this."""


@dataclass(frozen=True)
class HeadingGains:
    """Sweep difference per radian of heading error beyond the dead band and per rad/s of yaw
    rate, its limit, and the dead band (the open clock's own stride-to-stride wobble on flat
    ground is about +-1.5 deg): ``missions/course.toml``'s ``[gait]``."""

    sweep_per_rad: float = 2.0
    sweep_per_radps: float = 0.05
    max_sweep_difference_rad: float = 0.6
    deadband_rad: float = math.radians(3.0)

    def __post_init__(self) -> None:
        for name in ("sweep_per_rad", "sweep_per_radps", "max_sweep_difference_rad",
                     "deadband_rad"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"heading gain {name} must be >= 0, got {getattr(self, name)}")


class HeadingGait(SplitGait):
    """The Buehler clock, steered to hold ``heading`` (rad) by a left/right sweep difference
    (module docstring). Two ``Gait`` clocks with the same period and duty factor run in step,
    one for each side; the difference is set at the clock's segment boundaries (where the gait
    commands anyway) and, every ``recheck_s`` between them, where it has moved (0: at the
    boundaries only, as before issue 12's gaps). A ``Simulation`` controller with ``Gait``'s
    interface; ``start(sim)`` arms it. ``sweep_difference`` is the last delta (rad), for the
    log."""

    def __init__(self, clock: BuehlerClock | None = None, heading: float = 0.0,
                 gains: HeadingGains | None = None, ramp_s: float = 0.3,
                 recheck_s: float = RECHECK_S):
        super().__init__(clock, ramp_s)
        self.gains = gains or HeadingGains()
        self.heading = heading
        self.recheck_s = recheck_s
        self._every: int | None = None
        self._check = 0

    def steer(self, yaw: float, yaw_rate: float) -> float:
        """The sweep difference (rad) for a measured yaw (rad) and yaw rate (rad/s)."""
        g = self.gains
        error = math.remainder(self.heading - yaw, 2 * math.pi)
        if abs(error) <= g.deadband_rad:
            return 0.0
        beyond = error - math.copysign(g.deadband_rad, error)
        delta = g.sweep_per_rad * beyond - g.sweep_per_radps * yaw_rate
        return max(-g.max_sweep_difference_rad, min(g.max_sweep_difference_rad, delta))

    def sweep_difference_for(self, sim) -> float:
        return self.steer(float(sim.yaw), yaw_rate_of(sim))

    def start(self, sim) -> None:
        super().start(sim)
        self._every = max(1, round(self.recheck_s / sim.dt)) if self.recheck_s > 0 else None
        self._check = sim.step

    def next_event(self, step: int) -> int | None:
        nxt = super().next_event(step)
        if nxt is None or self._every is None or self._check < step:
            return nxt
        return min(nxt, self._check)

    def command(self, sim, step: int, out) -> None:
        """As ``SplitGait.command`` at the clock's segment boundaries; between them, every
        ``recheck_s``, the steer is read again and, where it moved more than
        ``RESTEER_RAD``, both sides' clocks are re-anchored to it now (module doc: gaps)."""
        sides = (self.left, self.right)
        at_boundary = any(g.active and step >= g._next for g in sides)
        if self._every is not None and step >= self._check:
            self._check = step + self._every
            running = all(g.active and not g._ramp and step >= g._clock_start for g in sides)
            if not at_boundary and running and abs(self.sweep_difference_for(sim)
                                                   - self.sweep_difference) > RESTEER_RAD:
                for g in sides:
                    g._next = step  # the clock's own event, brought forward to now
                at_boundary = True
        if at_boundary:
            super().command(sim, step, out)


def yaw_rate_of(sim) -> float:
    """The body's yaw rate (rad/s): the 3D simulation's body-frame rate about z, else the
    planar root's yaw hinge speed (its gyro's z reading either way)."""
    rates = getattr(sim, "body_rates", None)
    if rates is not None:
        return float(rates()[2])
    return float(sim.data.qvel[sim.index.dof_yaw])
