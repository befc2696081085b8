"""A waypoint flight for the 3D attitude controller: ``WaypointPilot`` flies an
``control.attitude.AttitudeController`` through ``Leg3D`` legs by moving its target.

The pond and wall missions fly the planar pilot with a ``RollKeeper`` beside it; this is the
other way to fly the 3D robot, the attitude cascade alone (height, place, roll, pitch, yaw) on
a carrot that travels between waypoints, for flight tests of roll and place in wind
(``studies.roll_montecarlo``, tests/test_attitude.py). It lives apart from the controller it
drives, which it reads only through the controller's target, its period and its ``update``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from rhex_mj.physics.sim3d import Command3D


@dataclass(frozen=True)
class Leg3D:
    """One leg of a ``WaypointPilot``'s flight: fly to ``to`` (x, y, z, m) at most at
    ``speed_mps`` horizontally, ``climb_mps`` up and ``descent_mps`` down."""

    to: tuple[float, float, float]
    speed_mps: float = 1.0
    climb_mps: float = 1.0
    descent_mps: float = 0.5


class WaypointPilot:
    """Flies an ``AttitudeController`` through ``legs`` by moving its target: a carrot that
    travels from waypoint to waypoint within each leg's speed limits (its velocity fed to the
    controller), then lands: once the robot touches the ground after lift-off, the throttle is
    ramped to zero over ``ramp_down_s`` and the controller stops. The legs are held as they are
    (straight down): this is a flight test of roll, pitch and place, not the planar pilot's
    take-off and landing with its legs."""

    def __init__(self, sim, attitude: AttitudeController, legs: list[Leg3D],
                 ramp_down_s: float = 0.5):
        self.attitude, self.legs = attitude, list(legs)
        self.carrot = [float(v) for v in attitude.target]
        self.leg = 0
        self.ramp_down_s = ramp_down_s
        self.lifted_off_s: float | None = None
        self.landed_s: float | None = None
        self._throttle_at_landing = 0.0

    @property
    def done(self) -> bool:
        return self.leg >= len(self.legs)

    def next_event(self, step: int) -> int:
        return self.attitude.next_event(step)

    def update(self, sim, step: int) -> Command3D:
        a = self.attitude
        t = sim.time
        if self.lifted_off_s is None and not sim.in_contact():
            self.lifted_off_s = t
        if self.landed_s is None and self.lifted_off_s is not None and sim.in_contact():
            self.landed_s = t
        if self.landed_s is not None:  # on the ground again: thrust ramped down, nothing else
            a._next = step + a.every
            left = max(0.0, 1.0 - (t - self.landed_s) / self.ramp_down_s)
            return Command3D(throttle=self._throttle_at_landing * left, vanes=(0.0, 0.0),
                             yaw_split=0.0)
        velocity = (0.0, 0.0, 0.0)
        carrot = self.carrot
        if not self.done:
            leg = self.legs[self.leg]
            to = leg.to
            gap = [to[0] - carrot[0], to[1] - carrot[1], to[2] - carrot[2]]
            dt = a.dt
            horizontal = math.hypot(gap[0], gap[1])
            step_h = leg.speed_mps * dt
            if horizontal > step_h:
                gap[0] *= step_h / horizontal
                gap[1] *= step_h / horizontal
            rate = leg.climb_mps if gap[2] > 0 else leg.descent_mps
            gap[2] = max(-rate * dt, min(rate * dt, gap[2]))
            for i in range(3):
                carrot[i] += gap[i]
            velocity = (gap[0] / dt, gap[1] / dt, gap[2] / dt)
            if max(abs(to[i] - carrot[i]) for i in range(3)) < 1e-9:
                self.leg += 1
        a.target[:] = carrot
        a.target_velocity[:] = velocity
        command = a.update(sim, step)
        self._throttle_at_landing = float(command.throttle)
        return command
