"""Random disturbances of the robot: their distribution, one seeded draw, and applying it to a run.

Beside the robot and not inside the sweep engine (as MuJoCo Playground keeps its domain
randomisation next to the robot's model), so that any study (a sweep's ``[monte_carlo]``, a
robustness test, a future training environment) disturbs the same robot the same way.

- ``DisturbanceRanges``: how large the disturbances may be (all zero: none);
- ``DisturbanceRanges.draw(seed, index)``: the disturbance of one run, as plain numbers keyed by
  the ``mc.*`` names a sweep's table shows; it depends only on the seed and the index, so a
  run can be repeated anywhere;
- ``Disturbance(values)``: applies one draw to a built ``Simulation`` at its first log sample
  (step 0, before any physics; pass it as ``on_sample``) and ``undo()`` restores the model.

What each does:
- mass error: the torso's mass and inertia x ``mc.mass_scale`` (model fields; the pilot's own
  idea of the mass, taken from the model as compiled, stays nominal, as it would);
- thrust scatter: every thruster's full-throttle thrust x ``mc.thrust_scale``;
- gust: a horizontal force 1/2 rho C_d A v|v| on the body (A: the body's front face,
  0.12 x 0.07 m; C_d 2.17 as for the plan face, thesis eq. 23) for ``mc.gust_duration_s`` from
  ``mc.gust_start_s``; v > 0 pushes forward (a tail wind). The force acts through
  ``xfrc_applied``, which nothing else in the project uses.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import mujoco
import numpy as np

from rhex_mj.physics.forces import AIR_DENSITY_KGPM3, PLATE_DRAG_COEFFICIENT

DISTURBANCE_KEYS = ("mc.thrust_scale", "mc.mass_scale", "mc.gust_mps", "mc.gust_start_s")
"""The inputs a disturbance varies, in the order a success map prefers them."""
BODY_FRONT_AREA_M2 = 0.12 * 0.07
"""The body's front face (width x height), which a horizontal gust pushes on."""
MIN_MASS_SCALE = 0.05
"""A drawn mass error never takes the torso below 5 % of its mass (a normal draw can go < 0)."""


@dataclass(frozen=True)
class DisturbanceRanges:
    """How large the random disturbances are; ``draw`` makes one."""

    thrust_sigma: float = 0.0  # each thruster's max thrust x N(1, sigma)
    mass_sigma: float = 0.0  # body mass x N(1, sigma)
    gust_speed_mps: tuple[float, float] = (0.0, 0.0)  # uniform wind speed of the gust
    gust_duration_s: float = 1.0
    gust_start_s: tuple[float, float] = (0.0, 0.0)  # uniform start time

    def problems(self) -> list[tuple[str, str]]:
        """(field, what is wrong) for every value no draw can use; empty when all are fine."""
        out = []
        for name in ("thrust_sigma", "mass_sigma"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                out.append((name, f"must be >= 0 (a standard deviation; got {value!r})"))
        for name in ("gust_speed_mps", "gust_start_s"):
            low, high = getattr(self, name)
            if not (math.isfinite(low) and math.isfinite(high) and 0 <= low <= high):
                out.append((name, f"must be a number >= 0 or [low, high] with 0 <= low <= high"
                                  f" (got [{low!r}, {high!r}])"))
        if not (math.isfinite(self.gust_duration_s) and self.gust_duration_s > 0):
            out.append(("gust_duration_s", f"must be > 0 (got {self.gust_duration_s!r})"))
        return out

    def draw(self, seed: int, index: int) -> dict[str, float]:
        """The disturbance of run ``index`` (depends only on ``seed`` and ``index``)."""
        rng = np.random.default_rng([seed, index])
        thrust = 1.0 + self.thrust_sigma * rng.standard_normal()
        mass = 1.0 + self.mass_sigma * rng.standard_normal()
        speed = rng.uniform(*self.gust_speed_mps)
        sign = 1.0 if rng.random() < 0.5 else -1.0  # head or tail wind
        start = rng.uniform(*self.gust_start_s)
        return {"mc.thrust_scale": round(max(thrust, 0.0), 6),
                "mc.mass_scale": round(max(mass, MIN_MASS_SCALE), 6),
                "mc.gust_mps": round(sign * speed, 6),
                "mc.gust_start_s": round(start, 6),
                "mc.gust_duration_s": self.gust_duration_s}


def gust_force_n(speed_mps: float) -> float:
    """The push of a horizontal wind of ``speed_mps`` on the body's front face (signed)."""
    return 0.5 * AIR_DENSITY_KGPM3 * PLATE_DRAG_COEFFICIENT * BODY_FRONT_AREA_M2 * speed_mps * abs(speed_mps)


class Disturbance:
    """One drawn disturbance, applied to a built simulation, then undone (see the module)."""

    def __init__(self, values: Mapping[str, float]):
        self.values = dict(values)
        self.sim = None
        self._undo: list = []

    def __call__(self, sim) -> None:  # on_sample: applied once, at the first sample
        if self.sim is None:
            self.apply(sim)

    def apply(self, sim) -> None:
        self.sim = sim
        m, torso = sim.model, sim.index.torso
        scale = self.values.get("mc.mass_scale", 1.0)
        if scale != 1.0:
            mass, inertia = float(m.body_mass[torso]), m.body_inertia[torso].copy()
            m.body_mass[torso] = mass * scale
            m.body_inertia[torso] = inertia * scale
            _set_const(sim)
            self._undo.append(lambda: (m.body_mass.__setitem__(torso, mass),
                                       m.body_inertia.__setitem__(torso, inertia),
                                       _set_const(sim)))
        scale = self.values.get("mc.thrust_scale", 1.0)
        if scale != 1.0 and len(sim.forces.thrusters):
            sim.forces.set_thrust_scale(scale)
        v = self.values.get("mc.gust_mps", 0.0)
        if v:
            sim.controllers.append(Gust(sim, gust_force_n(v), self.values["mc.gust_start_s"],
                                        self.values["mc.gust_duration_s"]))

    def undo(self) -> None:
        for fn in reversed(self._undo):
            fn()
        self._undo.clear()


def _set_const(sim) -> None:
    """Recompute the model's derived constants after a mass edit (subtree masses, inertia
    weights; MuJoCo's subtree sums go stale otherwise) without losing the simulation's state."""
    m, d = sim.model, sim.data
    kind = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.empty(mujoco.mj_stateSize(m, kind))
    mujoco.mj_getState(m, d, state, kind)
    mujoco.mj_setConst(m, d)
    mujoco.mj_setState(m, d, state, kind)
    mujoco.mj_forward(m, d)


class Gust:
    """A controller that switches a constant world-x force on the torso on, then off."""

    def __init__(self, sim, force_n: float, start_s: float, duration_s: float):
        self.force_n = force_n
        self.on = max(sim.step, round(start_s / sim.dt))
        self.off = self.on + max(1, round(duration_s / sim.dt))
        self._next: int | None = self.on

    def next_event(self, step: int) -> int | None:
        return self._next

    def update(self, sim, step: int) -> None:
        f = sim.data.xfrc_applied[sim.index.torso]
        if step < self.off:
            f[0] = self.force_n
            self._next = self.off
        else:
            f[0] = 0.0
            self._next = None
