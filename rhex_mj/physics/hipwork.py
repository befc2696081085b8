"""The hips' positive shaft work, summed in the force callback at every physics step.

What the battery pays for walking (issue 12; ``hardware.charge.HipMeter`` turns it into
electrical energy over the drive's efficiency). ``physics.forces.ForceModel.meter_hips`` turns
it on; the planar step function makes the sum inline, any other step function is wrapped by
``metered``. It is here, in the callback that runs every step anyway, because a meter of its
own at 250 Hz split MuJoCo's chunked stepping into 4-step chunks, and one aligned with the
pilot's 100 or 200 Hz misread the gait's power by 15-23 %.

Why the sum is exact: the callback of step k + 1 sees the hips' actuator torque of step k
(``qfrc_actuator``: MuJoCo computes it after the passive forces, so it still holds step k's)
and the speed step k ended with (``qvel``); the semi-implicit step moves each hip by
dt x that speed, so dt x the sum over the hips of max(tau omega, 0) is exactly the positive
work the hip actuators did in step k on the simulated trajectory (a braking hip counts
nothing). ``ForceModel.hip_work_j()`` is the sum over every step so far, the last step's term
read at once. The callback tells a step from an ``mj_forward`` (a reset, a viewer) by MuJoCo's
time: only a call at a later time than the last one's counts.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import mujoco


class HipWork:
    """The hips' positive shaft work so far (``joules``, J) and the MuJoCo time of the force
    callback's last call (module docstring)."""

    __slots__ = ("joules", "last_t")

    def __init__(self) -> None:
        self.joules = 0.0
        self.last_t = math.inf  # the first call only notes its time


def positive_power_w(tau, speed, hips: Sequence[int]) -> float:
    """The sum over ``hips`` of tau omega where it is > 0 (a NaN is kept: a diverged state stays
    visible), in hip order from 0.0: the operations the planar step function makes inline."""
    w = 0.0
    for h in hips:
        p = tau[h] * speed[h]
        if not p <= 0.0:
            w += p
    return w


def metered(inner: Callable[[mujoco.MjModel, mujoco.MjData], None], model: mujoco.MjModel,
            data: mujoco.MjData, work: HipWork, hips: Sequence[int]
            ) -> Callable[[mujoco.MjModel, mujoco.MjData], None]:
    """``inner`` (a step function made for ``data``) with the hips' work added to ``work``
    first: for a step function that does not sum it inline (the 3D model's)."""
    tau, speed = memoryview(data.qfrc_actuator), memoryview(data.qvel)
    dt = float(model.opt.timestep)

    def step(m: mujoco.MjModel, d: mujoco.MjData) -> None:
        if d is data and m is model:
            t = d.time
            if t > work.last_t:
                work.joules += positive_power_w(tau, speed, hips) * dt
            work.last_t = t
        inner(m, d)

    step.meters_hips = True
    return step
