"""The planar robot's heading held in the air by its contra-rotating pair's split: ``YawKeeper``.

The planar robot's root has a yaw hinge (about the body z). Its fans' reaction torques cancel,
so nothing aloft stops a yaw spin the take-off leaves (an uneven, pitched stance pushes off
with 15-50 deg/s), and the course watch ends the run as "turned away in the air". The 3D robot
holds its heading with the pair's differential speed (``control.attitude``, thesis chapter 3's
contra-rotating pair): a split s gives a yaw torque k T s (``physics.forces``). This keeper does
the same for the planar robot: while airborne with thrust on, a PD on the body's own yaw and
yaw rate (what an IMU gives) sets the torque I_z (w^2 e - 2 zeta w r), turned into the split
s = tau / (k T) within +/- ``max_split``. On the ground, or with no thrust, the split is even
(one command when it changes): the legs and the gait hold the heading there.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from rhex_mj.physics.sim import Command

YAW_RADPS = 4.0
"""The heading loop's natural frequency, rad/s: the 3D cascade's (``AttitudeGains.yaw_radps``)."""

DAMPING = 0.8
"""The loop's damping ratio (the 3D cascade's)."""

PERIOD_S = 0.005
"""How often it runs (200 Hz, the 3D attitude loop's rate)."""


class YawKeeper:
    """A ``Simulation`` controller: heading ``heading`` (rad) held in the air by the yaw split
    of the force model's contra-rotating pair ``k_pair`` (N m per N, ``ForceModel.yaw_pairs``).
    ``max_split`` bounds the split (1: one rotor carries it all; any split costs thrust only
    where a rotor reaches its cap). ``split`` is the last one commanded."""

    def __init__(self, sim, k_pair: float, heading: float = 0.0, yaw_radps: float = YAW_RADPS,
                 damping: float = DAMPING, max_split: float = 1.0, period_s: float = PERIOD_S):
        if not (k_pair > 0 and math.isfinite(k_pair)):
            raise ValueError(f"the yaw keeper needs a contra-rotating pair (k > 0), got {k_pair}")
        if not 0 < max_split <= 1:
            raise ValueError(f"max_split must be in (0, 1], got {max_split}")
        self.k_pair = float(k_pair)
        self.heading = float(heading)
        self.kp = yaw_radps * yaw_radps
        self.kd = 2.0 * damping * yaw_radps
        self.max_split = float(max_split)
        self.every = max(1, round(period_s / sim.dt))
        self._next = sim.step
        self._qvel = memoryview(sim.data.qvel)
        self._dof_yaw = int(sim.index.dof_yaw)
        self.inertia = yaw_inertia(sim)
        self.split = 0.0

    def next_event(self, step: int) -> int:
        return self._next

    def update(self, sim, step: int) -> Command | None:
        self._next = step + self.every
        thrust = sim.forces.thrust_n
        if thrust <= 0.0 or sim.in_contact():
            if self.split == 0.0:
                return None
            self.split = 0.0
            return Command(yaw_split=0.0)
        e = math.remainder(self.heading - sim.yaw, 2.0 * math.pi)
        rate = self._qvel[self._dof_yaw]
        torque = self.inertia * (self.kp * e - self.kd * rate)
        s = torque / (self.k_pair * thrust)
        lim = self.max_split
        s = lim if s > lim else (-lim if s < -lim else s)
        self.split = s
        return Command(yaw_split=s)


def yaw_inertia(sim) -> float:
    """The robot's moment of inertia about its yaw hinge, kg m^2 (the joint-space inertia's
    diagonal at the yaw DOF, legs and armature included, in the pose of the last step or
    ``mj_forward``: ``Simulation.reset`` makes one)."""
    m = sim.model
    full = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, sim.data, full)
    dof = int(sim.index.dof_yaw)
    return float(full[dof, dof])
