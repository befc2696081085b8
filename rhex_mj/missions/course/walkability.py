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

from rhex_mj.control.attitude import SteeredGait, SteeringGains
from rhex_mj.control.gait import BuehlerClock
from rhex_mj.control.heading import RECHECK_S, HeadingGains, HeadingGait
from rhex_mj.hardware.design3d import forces_of
from rhex_mj.hardware.parts import Design
from rhex_mj.missions import hybrid
from rhex_mj.missions.course import terrain
from rhex_mj.missions.spec import MissionSpec
from rhex_mj.paths import MISSIONS_DIR
from rhex_mj.physics.model import RobotIndex
from rhex_mj.physics.sim import Simulation
from rhex_mj.physics.sim3d import Simulation3D

CLOCK = BuehlerClock(period_s=0.25, duty_factor=0.55, sweep_rad=1.2, offset_rad=0.0)
"""The gait the limits were measured with (``missions/course.toml``'s ``[gait]``)."""
SECONDS = 10.0
STARTS = tuple(round(i * 0.07, 2) for i in range(5))
"""Start x of the body centre (m): 0.07 m is a fifth of the 0.35 m the clock walks a stride."""
PAST_END_M = 1.0
RAMP_RUN_M = 2.5
"""A measured slope's run along x."""
LOCKED_YAW_DAMPING = 1000.0
"""N m s/rad on the yaw hinge for ``lock_yaw``: a 2 N m push turns the body 0.1 deg a second."""
STEERING_3D = SteeringGains(sweep_per_rad=1.0, max_sweep_difference_rad=0.6)
"""The 3D course's ``SteeredGait`` gains (``mission.course_gait`` walks the 3D course with
these; ``[gait]``'s heading keys are the planar hold's, ``control.heading``)."""

WALKABLE_3D = terrain.Walkable(
    step_up_m=0.06,  # 0.065: one start in five pitches past 45 deg
    step_down_m=0.07,  # 0.075: three in five roll over (the front leg off the edge leaves a
    # tripod whose support line runs behind the centre of mass: it tips toward that corner)
    gap_m=0.05,  # 0.06: two in five drop a front leg in and roll over
    bump_m=0.06,  # 0.07: two in five tumble
    slope_up_deg=10.0,  # 13 deg: the feet slip, four in five make too little progress
    slope_down_deg=15.0)  # kept at the planar figure: the 3D robot walks down 24 deg, more
# than the course lays (23 deg), so no failing size was found to bound it
"""What the 3D robot's legs cross (``measure(model="3d")``, the same walks as the planar
``terrain.WALKABLE`` with ``SteeredGait``, carrying the course's roll vanes): a planar robot cannot roll, so where one front foot
finds no ground it still stands on the middle pair; the 3D robot, on a tripod, rolls. The 3D
course's sensing planners walk within these."""
BEYOND_3D = {"step_up_m": 0.065, "step_down_m": 0.075, "gap_m": 0.06, "bump_m": 0.07,
             "slope_up_deg": 13.0}
"""Sizes just past each 3D limit at which some start failed."""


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
                clock: BuehlerClock = CLOCK, design: Design | None = None,
                model: str = "planar", gains: HeadingGains | None = None,
                lock_yaw: bool = False,
                recheck_s: float = RECHECK_S) -> tuple[Simulation, object]:
    """Walk ``course`` for ``seconds`` carrying ``design`` (default ``course_design()``) with
    the course's gait, the clock holding its heading (``missions/course.toml``'s ``[gait]``
    defaults: within 10 deg of +x, where a straight walk at a feature stays, it is the open
    clock): (simulation, log). ``model = "3d"``: the free-joint robot with its default roll
    actuator, walked by ``SteeredGait`` with the course's heading gains, as the 3D course.
    Planar only: ``gains`` and ``recheck_s`` another heading hold than the course's
    (``HeadingGains()``, read every ``control.heading.RECHECK_S``);
    ``lock_yaw`` damps the root's yaw hinge so hard that the body cannot turn (an experiment:
    what the walk does without yaw)."""
    world = MISSIONS_DIR / "course.xml"
    design = design or course_design()
    if model == "3d":
        roll = hybrid.roll_design_of(MissionSpec.load("course"))  # its vanes, as the course's
        compiled, built = hybrid.compiled_world3d(world, design, roll, course)
        gait = SteeredGait(clock, gains=STEERING_3D, ramp_s=0.3)
        sim = Simulation3D(compiled, forces_of(compiled, built), controllers=[gait],
                           start_x_m=start_x_m)
    else:
        gait = HeadingGait(clock, heading=0.0, gains=gains, ramp_s=0.3, recheck_s=recheck_s)
        compiled = hybrid.compiled_world(world, design, course)
        if lock_yaw:
            compiled.dof_damping[RobotIndex.of(compiled).dof_yaw] = LOCKED_YAW_DAMPING
        sim = Simulation(compiled, controllers=[gait], start_x_m=start_x_m)
    gait.start(sim)
    return sim, sim.run(seconds)


def walk_at(limit: str, size: float, starts=STARTS, model: str = "planar") -> list[Walk]:
    """Walk at the feature that tests ``limit`` at ``size`` from each start (``model``: the
    planar or the 3D robot; in 3D a roll past ``terrain.UPRIGHT_DEG`` fails too)."""
    course = terrain.custom(features_for(limit, size))
    end = course.obstacles[0].x1_m
    out = []
    for x0 in starts:
        _, log = walk_course(course, x0, model=model)
        pitch = float(np.abs(log["pitch_deg"]).max())
        roll = float(np.abs(log["roll_deg"]).max())  # zeros on the planar robot
        crossed = bool(log["x"][-1] > end + PAST_END_M and pitch <= terrain.UPRIGHT_DEG
                       and roll <= terrain.UPRIGHT_DEG)
        out.append(Walk(x0, crossed, pitch, float(log["x"][-1])))
    return out


def measure(walkable: terrain.Walkable = terrain.WALKABLE, beyond_sizes=None,
            model: str = "planar", limits=None) -> dict[str, tuple[bool, bool]]:
    """For each limit (``limits``, default all): (every start crossed at the limit, some
    start failed beyond it); ``beyond_sizes`` default ``terrain.BEYOND`` (``BEYOND_3D`` for
    ``model = "3d"``)."""
    if beyond_sizes is None:
        beyond_sizes = BEYOND_3D if model == "3d" else terrain.BEYOND
    result = {}
    for limit, beyond in beyond_sizes.items():
        if limits is not None and limit not in limits:
            continue
        at = walk_at(limit, getattr(walkable, limit), model=model)
        past = walk_at(limit, beyond, model=model)
        result[limit] = (all(w.crossed for w in at), not all(w.crossed for w in past))
    return result
