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
locked the same walks cross. This hold cannot stop it: it acts at the clock's segment
boundaries, and a stiffer one (4 per radian beyond 3 deg, up to 1 rad) halved the falls of
walks started 1.4-2.1 m before a gap (62 to 31 in 400) and crossed those three courses, but on
development courses 100-139 it fell at other gaps and a step the old hold crossed (5 runs
lost, 1 gained), so it is not used; a duty factor of 0.62 crossed all 400, but some starts
then fail at the bump and slope limits of ``terrain.WALKABLE`` (0.07 m, 10 deg up, 15 down).

``control.attitude.SteeredGait`` is the 3D robot's version, which also keeps a line in y; the
planar robot has no y, so only the heading is held here. Both have ``control.gait.Gait``'s
interface (``start``, ``stop``, ``next_event``, ``update``, ``command(sim, step, out)``), so a
pilot that drives a gait itself can drive this one instead.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from rhex_mj.control.gait import BuehlerClock, SplitGait


@dataclass(frozen=True)
class HeadingGains:
    """Sweep difference per radian of heading error beyond the dead band and per rad/s of yaw
    rate, its limit, and the dead band (the open clock's own stride-to-stride wobble on flat
    ground is about 5 deg): ``missions/course.toml``'s ``[gait]``."""

    sweep_per_rad: float = 1.0
    sweep_per_radps: float = 0.05
    max_sweep_difference_rad: float = 0.6
    deadband_rad: float = math.radians(10.0)

    def __post_init__(self) -> None:
        for name in ("sweep_per_rad", "sweep_per_radps", "max_sweep_difference_rad",
                     "deadband_rad"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"heading gain {name} must be >= 0, got {getattr(self, name)}")


class HeadingGait(SplitGait):
    """The Buehler clock, steered to hold ``heading`` (rad) by a left/right sweep difference
    (module docstring). Two ``Gait`` clocks with the same period and duty factor run in step,
    one for each side; the difference is set at the clock's segment boundaries (where the gait
    commands anyway). A ``Simulation`` controller with ``Gait``'s interface; ``start(sim)``
    arms it. ``sweep_difference`` is the last delta (rad), for the log."""

    def __init__(self, clock: BuehlerClock | None = None, heading: float = 0.0,
                 gains: HeadingGains | None = None, ramp_s: float = 0.3):
        super().__init__(clock, ramp_s)
        self.gains = gains or HeadingGains()
        self.heading = heading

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


def yaw_rate_of(sim) -> float:
    """The body's yaw rate (rad/s): the 3D simulation's body-frame rate about z, else the
    planar root's yaw hinge speed (its gyro's z reading either way)."""
    rates = getattr(sim, "body_rates", None)
    if rates is not None:
        return float(rates()[2])
    return float(sim.data.qvel[sim.index.dof_yaw])
