"""How big an obstacle the legs cross: short open-loop walks at one feature (issue 12).

``walk_at(kind, size)`` lays a course of that one feature (``terrain.custom``) and walks the
course's gait (the Buehler clock with its heading hold, ``control.heading``) at it from ``STARTS`` start points a fifth of a stride apart (where the feet meet
an edge in the stride changes the outcome); ``measure()`` runs every limit of
``terrain.Walkable`` at its value and at the failing size in ``terrain.BEYOND``. A walk crosses
when the body centre is 1 m past the feature's end within ``SECONDS`` and its pitch never went
past ``terrain.UPRIGHT_DEG``.

Each walk is 10 s of simulated time, about 0.15 s of one core.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from rhex_mj.control.gait import BuehlerClock
from rhex_mj.control.heading import HeadingGait
from rhex_mj.hardware.parts import Design
from rhex_mj.missions import hybrid
from rhex_mj.missions.course import terrain
from rhex_mj.missions.spec import MissionSpec
from rhex_mj.paths import MISSIONS_DIR
from rhex_mj.physics.sim import Simulation

CLOCK = BuehlerClock(period_s=0.25, duty_factor=0.55, sweep_rad=1.2, offset_rad=0.0)
"""The gait the limits were measured with (``missions/course.toml``'s ``[gait]``)."""
SECONDS = 10.0
STARTS = tuple(round(i * 0.07, 2) for i in range(5))
"""Start x of the body centre (m): 0.07 m is a fifth of the 0.35 m the clock walks a stride."""
PAST_END_M = 1.0
RAMP_RUN_M = 2.5
"""A measured slope's run along x."""


def features_for(limit: str, size: float) -> list[tuple[str, dict]]:
    """The one-feature course that tests a ``Walkable`` field at ``size`` (m or deg)."""
    if limit == "step_up_m":
        return [("step", {"height": size, "width": 0.0})]
    if limit == "step_down_m":
        return [("step", {"height": -size, "width": 0.0})]
    if limit == "gap_m":
        return [("gap", {"height": -terrain.FLOOR_DEPTH_M, "width": size})]
    if limit == "bump_m":
        return [("rough", {"height": size, "width": 2.5})]
    if limit in ("slope_up_deg", "slope_down_deg"):
        rise = RAMP_RUN_M * math.tan(math.radians(size))
        return [("slope", {"height": rise if limit == "slope_up_deg" else -rise,
                           "width": RAMP_RUN_M})]
    raise KeyError(limit)


@dataclass(frozen=True)
class Walk:
    """One walk at a feature: did it cross, and how far it pitched and got."""

    start_x_m: float
    crossed: bool
    max_abs_pitch_deg: float
    final_x_m: float


def course_design() -> Design:
    """The design the course mission carries (``missions/course.toml``'s ``[design]``): the
    limits are measured with its mass (fans, packs), not the bare robot's."""
    return hybrid.design_from(MissionSpec.load("course"))


def walk_course(course: terrain.Course, start_x_m: float = 0.0, seconds: float = SECONDS,
                clock: BuehlerClock = CLOCK, design: Design | None = None
                ) -> tuple[Simulation, object]:
    """Walk ``course`` for ``seconds`` carrying ``design`` (default ``course_design()``) with
    the course's gait, the clock holding its heading (``missions/course.toml``'s ``[gait]``
    defaults: within 10 deg of +x, where a straight walk at a feature stays, it is the open
    clock): (simulation, log)."""
    world = MISSIONS_DIR / "course.xml"
    model = hybrid.compiled_world(world, design or course_design(), course)
    gait = HeadingGait(clock, heading=0.0, ramp_s=0.3)
    sim = Simulation(model, controllers=[gait], start_x_m=start_x_m)
    gait.start(sim)
    return sim, sim.run(seconds)


def walk_at(limit: str, size: float, starts=STARTS) -> list[Walk]:
    """Walk at the feature that tests ``limit`` at ``size`` from each start."""
    course = terrain.custom(features_for(limit, size))
    end = course.obstacles[0].x1_m
    out = []
    for x0 in starts:
        _, log = walk_course(course, x0)
        pitch = float(np.abs(log["pitch_deg"]).max())
        crossed = bool(log["x"][-1] > end + PAST_END_M and pitch <= terrain.UPRIGHT_DEG)
        out.append(Walk(x0, crossed, pitch, float(log["x"][-1])))
    return out


def measure(walkable: terrain.Walkable = terrain.WALKABLE) -> dict[str, tuple[bool, bool]]:
    """For each limit: (every start crossed at the limit, some start failed beyond it)."""
    result = {}
    for limit, beyond in terrain.BEYOND.items():
        at = walk_at(limit, getattr(walkable, limit))
        past = walk_at(limit, beyond)
        result[limit] = (all(w.crossed for w in at), not all(w.crossed for w in past))
    return result
