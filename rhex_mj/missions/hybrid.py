"""The hybrid missions, pond and wall (thesis chapter 4, SPEC §8): build, run and judge them.

``missions/pond.toml`` and ``missions/wall.toml`` hold everything a user changes: the obstacle's
geometry (applied by geom name to the world XML beside it, so the TOML is what counts and the
XML opens on its own with the same numbers), the start, the design, the battery, the pilot's
gains and thresholds, and the success criteria. The robot sees the obstacle through the mission's
geometry (``FlightPlan.surface``: the height of the ground under any x), as a map.

A mission is judged as a user would (``judge``):

- pond: no robot geom ever below the water surface over the pond; it lands on the far bank and
  walks on; upright (|pitch| < ``max_abs_pitch_deg``) and touching down no faster than
  ``max_touchdown_speed_mps``; the battery not exhausted;
- wall: never touches the wall's face; lands on the top, upright, within the same limits.

A mission the robot cannot fly (too little thrust, too little battery) is refused before take-off
with a reason; the run then ends early.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from rhex_mj.hardware import design as design_mod
from rhex_mj.hardware import endurance
from rhex_mj.hardware.charge import Battery
from rhex_mj.missions.config import MissionConfig
from rhex_mj.errors import RhexError
from rhex_mj.physics.forces import ForceModel
from rhex_mj.missions.ground import gait_from
from rhex_mj.physics.model import cached_model, compile_spec, included_files, robot_mass
from rhex_mj.control.pilot import (FAILED, PHASES, REFUSED, STAND, WALK, Airframe, FlightPlan, Gains, Pilot,
                           geom_bounds)
from rhex_mj.physics.sim import Simulation

MISSION_KINDS = ("pond", "wall")
BOX_HALF_WIDTH_M = 1.5  # the obstacles' half width across the robot's path (y), drawn only


# -- geometry ------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Pond:
    """A pit of water between two banks whose tops are at ``bank_z``."""

    x0: float
    x1: float
    water_z: float
    floor_z: float
    bank_z: float
    near_start_x: float
    far_end_x: float

    @classmethod
    def of(cls, config: MissionConfig) -> "Pond":
        n = config.number
        pond = cls(x0=n("world.pond_x0_m"), x1=n("world.pond_x1_m"),
                   water_z=n("world.water_surface_z_m"), floor_z=n("world.pond_floor_z_m"),
                   bank_z=n("world.bank_top_z_m", 0.0),
                   near_start_x=n("world.near_bank_start_x_m"), far_end_x=n("world.far_bank_end_x_m"))
        where = config.path
        if not pond.near_start_x < pond.x0 < pond.x1 < pond.far_end_x:
            raise RhexError(f"{where}: world needs near_bank_start_x_m < pond_x0_m < pond_x1_m < "
                            "far_bank_end_x_m")
        if not pond.floor_z < pond.water_z < pond.bank_z:
            raise RhexError(f"{where}: world needs pond_floor_z_m < water_surface_z_m < bank_top_z_m")
        return pond

    def surface(self, x: float) -> float:
        return self.bank_z if (x <= self.x0 or x >= self.x1) else self.floor_z

    def apply(self, spec: mujoco.MjSpec) -> None:
        """Size the world's named geoms to these numbers."""
        _box(spec, "near_bank", self.near_start_x, self.x0, self.floor_z, self.bank_z)
        _box(spec, "far_bank", self.x1, self.far_end_x, self.floor_z, self.bank_z)
        _box(spec, "water", self.x0, self.x1, self.floor_z, self.water_z)
        floor = _geom(spec, "pond_floor")
        floor.pos = [0.0, 0.0, self.floor_z]

    def summary(self) -> dict:
        return {"pond_x0_m": self.x0, "pond_x1_m": self.x1, "pond_width_m": self.x1 - self.x0,
                "water_surface_z_m": self.water_z}


@dataclass(frozen=True)
class Wall:
    """A box standing on the floor: face at x, height, flat top depth deep."""

    x: float
    height: float
    depth: float

    @classmethod
    def of(cls, config: MissionConfig) -> "Wall":
        n = config.number
        return cls(x=n("world.wall_x_m"), height=n("world.wall_height_m", positive=True),
                   depth=n("world.wall_depth_m", positive=True))

    def surface(self, x: float) -> float:
        return self.height if self.x <= x <= self.x + self.depth else 0.0

    def apply(self, spec: mujoco.MjSpec) -> None:
        _box(spec, "wall", self.x, self.x + self.depth, 0.0, self.height)

    def summary(self) -> dict:
        return {"wall_x_m": self.x, "wall_height_m": self.height, "wall_depth_m": self.depth}


def _geom(spec: mujoco.MjSpec, name: str):
    geom = spec.geom(name)
    if geom is None:
        raise RhexError(f"the mission's world has no geom named {name!r}")
    return geom


def _box(spec: mujoco.MjSpec, name: str, x_lo: float, x_hi: float, z_lo: float, z_hi: float) -> None:
    geom = _geom(spec, name)
    geom.pos = [(x_lo + x_hi) / 2, 0.0, (z_lo + z_hi) / 2]
    geom.size = [(x_hi - x_lo) / 2, BOX_HALF_WIDTH_M, (z_hi - z_lo) / 2]


def box_extent(model: mujoco.MjModel, name: str) -> tuple[float, float, float, float]:
    """(x_lo, x_hi, z_lo, z_hi) of a world box geom in a compiled model (for checks and plots)."""
    g = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)
    if g < 0:
        raise RhexError(f"the model has no geom named {name!r}")
    pos, size = model.geom_pos[g], model.geom_size[g]
    return (float(pos[0] - size[0]), float(pos[0] + size[0]), float(pos[2] - size[2]),
            float(pos[2] + size[2]))


def obstacle_of(config: MissionConfig):
    kind = mission_kind(config)
    return Pond.of(config) if kind == "pond" else Wall.of(config)


def mission_kind(config: MissionConfig) -> str:
    kind = config.raw("mission.name")
    if kind not in MISSION_KINDS:
        raise RhexError(f"{config.path}: mission.name must be one of {', '.join(MISSION_KINDS)}")
    return kind


# -- design, battery, pilot from the file --------------------------------------------------------

def design_from(config: MissionConfig) -> design_mod.Design:
    """``[design]``: option and battery (absent: the design table's selection), packs, payload."""
    chosen = design_mod.selected_design()
    option = config.integer("design.option", chosen.option, min=1)
    battery = config.integer("design.battery", chosen.battery, min=1)
    return design_mod.Design.of(option, battery,
                                batteries=config.integer("design.batteries", chosen.batteries, min=0),
                                payload_kg=config.number("design.payload_kg", 0.0, min=0.0))


def endurance_of(config: MissionConfig, design: design_mod.Design) -> tuple[float, str]:
    """Full-throttle endurance (s) and where the figure comes from."""
    source = config.raw("battery.endurance", "thesis")
    formula = endurance.full_throttle_endurance_s(design)
    if source == "thesis":
        thesis = endurance.thesis_endurance_s(design)
        if thesis is not None:
            return thesis, "thesis Table 3.14"
        return formula, "formula eq. 50-52 (the thesis gives no figure for this pair)"
    if source == "formula":
        return formula, "formula eq. 50-52"
    raise RhexError(f"{config.path}: battery.endurance must be 'thesis' or 'formula' (got {source!r})")


def gains_from(config: MissionConfig) -> Gains:
    """The ``[pilot]`` numbers that are gains (the rest describe the route)."""
    n = config.number
    kw = {}
    positive = ("cruise_speed_mps", "climb_rate_mps", "descent_rate_mps", "touchdown_rate_mps",
                "descent_gain_per_s", "altitude_gain_per_s", "climb_rate_gain_per_s",
                "climb_rate_integral_per_s2",
                "position_gain_per_s", "speed_gain_per_s", "max_pitch_deg", "pitch_natural_hz",
                "pitch_damping_ratio", "max_leg_speed_rad_s", "control_hz", "takeoff_ramp_s",
                "blend_s", "land_ramp_s", "share_s", "momentum_gain_per_s", "max_tab_rad",
                "tab_speed_rad_s", "min_thrust_to_weight", "max_trim_offset_mm")
    for name in positive:
        kw[name] = n(f"pilot.{name}", getattr(Gains, name), positive=True)
    kw["reserve_fraction"] = n("battery.reserve_fraction", Gains.reserve_fraction, min=0.0, max=1.0)
    check = config.raw("battery.check_before_flight", True)
    if not isinstance(check, bool):
        raise RhexError(f"{config.path}: battery.check_before_flight must be true or false")
    kw["battery_check"] = check
    if kw["max_pitch_deg"] >= 60:
        raise RhexError(f"{config.path}: pilot.max_pitch_deg must be < 60")
    return Gains(**kw)


def plan_from(config: MissionConfig, obstacle, air: Airframe, start_x: float) -> FlightPlan:
    """The route over the obstacle, from the geometry and the ``[pilot]`` thresholds."""
    n = config.number
    takeoff = config.raw("pilot.takeoff", "halt" if isinstance(obstacle, Pond) else "stand")
    clearance = n("pilot.clearance_m", 0.3, min=0.0)
    beyond = n("pilot.land_beyond_edge_m", positive=True)
    speed = n("pilot.landing_speed_mps", 0.0, min=0.0)
    if isinstance(obstacle, Pond):
        takeoff_x = obstacle.x0 - n("pilot.takeoff_before_edge_m", 0.5, min=0.0)
        if takeoff_x <= start_x:
            raise RhexError(f"{config.path}: the take-off point (x = {takeoff_x:g} m) is behind the start")
        cruise = obstacle.bank_z + air.reach_m + n("pilot.cruise_height_m", positive=True)
        safe = obstacle.bank_z + air.reach_m + clearance
        descent_x = obstacle.x1 + beyond
        if descent_x >= obstacle.far_end_x - 3.0:
            raise RhexError(f"{config.path}: pilot.land_beyond_edge_m leaves no far bank to walk on")
        text = f"the flight over the {obstacle.x1 - obstacle.x0:g} m pond"
    else:
        takeoff_x = start_x
        if start_x + 0.4 >= obstacle.x:
            raise RhexError(f"{config.path}: the robot starts at the wall's face (x = {start_x:g} m)")
        safe = obstacle.height + air.reach_m + clearance
        cruise = safe + 0.3  # aim above the gate so the climb passes it briskly
        descent_x = obstacle.x + beyond
        if not obstacle.x + 0.5 <= descent_x <= obstacle.x + obstacle.depth - 0.5:
            raise RhexError(f"{config.path}: pilot.land_beyond_edge_m must put the landing at least "
                            f"0.5 m inside the {obstacle.depth:g} m top")
        text = f"the flight over the {obstacle.height:g} m wall"
    return FlightPlan(takeoff=takeoff, takeoff_x_m=takeoff_x, safe_z_m=safe, cruise_z_m=max(cruise, safe),
                      descent_x_m=descent_x, landing_speed_mps=speed, surface=obstacle.surface,
                      description=text, settle_s=n("pilot.settle_s", 0.8, min=0.0),
                      walk_on=isinstance(obstacle, Pond))


def robot_reach(model: mujoco.MjModel, index) -> float:
    """Radius about the body centre that holds every colliding geom, whatever the leg angles."""
    reach = 0.0
    for g in index.robot_geoms:
        body = int(model.geom_bodyid[g])
        extent = float(np.linalg.norm(model.geom_pos[g]) + model.geom_rbound[g])
        if body != index.torso:  # a leg: its hip's distance plus the leg's reach about the hip
            extent += float(np.linalg.norm(model.body_pos[body][[0, 2]]))
        reach = max(reach, extent)
    return reach


# -- watching the obstacle -----------------------------------------------------------------------

class Monitor:
    """Watches the robot against the obstacle at ``hz`` (a controller that only reads).

    Pond: the lowest robot point over the water, against the water surface (below it = wet).
    Wall: the gap between the robot's bounding boxes and the wall's face and edge until the
    robot is wholly over the top, and any contact with the wall below its top (the face)."""

    def __init__(self, obstacle, model: mujoco.MjModel, index, hz: float = 100.0):
        self.obstacle = obstacle
        self.model = model
        self.geoms = index.robot_geoms
        self.hz = hz
        self.min_clearance = math.inf
        self.wet: dict | None = None
        self.face_touch: dict | None = None
        self.landed = False
        self._wall_geom = (mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "wall")
                           if isinstance(obstacle, Wall) else -1)
        self.reach = robot_reach(model, index)

    def start(self, sim) -> None:
        self._every = max(1, round(1.0 / (self.hz * sim.dt)))
        self._next = sim.step

    def next_event(self, step: int) -> int | None:
        return self._next

    def update(self, sim, step: int) -> None:
        """One look. The robot fits in a circle of radius ``reach`` about the body centre: the
        exact bounding boxes are only worked out when that circle could beat the closest
        approach so far or touch."""
        self._next = step + self._every
        d, ob = sim.data, self.obstacle
        pos = d.xpos[sim.index.torso]
        x, z, r = pos[0], pos[2], self.reach
        if isinstance(ob, Pond):
            if x + r < ob.x0 or x - r > ob.x1:
                return
            coarse = z - r - ob.water_z
            if coarse >= self.min_clearance:
                return
            b = geom_bounds(self.model, d, self.geoms)
            over = (b[:, 1] > ob.x0) & (b[:, 0] < ob.x1)
            if over.any():
                gap = float(b[over, 2].min()) - ob.water_z
                self.min_clearance = min(self.min_clearance, gap)
                if gap < 0 and self.wet is None:
                    self.wet = {"t": sim.time, "x": float(x), "depth_m": -gap}
            return
        if self.landed:
            return
        if x - r > ob.x + 0.05:  # wholly over the top: from here on it is landing
            self.landed = True
            return
        dx, dz = ob.x - x, z - ob.height
        coarse = (math.hypot(dx, dz) if dx > 0 and dz > 0 else (dx if dx > 0 else dz)) - r
        # far from the wall the gap changes slowly: look again in the time it takes to close a
        # quarter of it at 2 m/s (at least every 0.1 s, at most at ``hz``)
        wait = min(0.1, max(0.0, coarse) / 8.0)
        self._next = step + max(self._every, round(wait / sim.dt))
        if coarse >= self.min_clearance:
            return
        b = geom_bounds(self.model, d, self.geoms)
        dx = ob.x - b[:, 1]  # > 0: wholly before the face
        dz = b[:, 2] - ob.height  # > 0: wholly above the top
        gap = np.where((dx > 0) & (dz > 0), np.hypot(dx, dz), np.where(dx > 0, dx, dz))
        self.min_clearance = min(self.min_clearance, float(gap.min()))
        if d.ncon and self.face_touch is None and coarse < 0.05:
            for i in range(d.ncon):
                c = d.contact[i]
                if self._wall_geom in (c.geom1, c.geom2) and c.pos[2] < ob.height - 0.01:
                    self.face_touch = {"t": sim.time, "z": float(c.pos[2])}
                    break


# -- build, run, judge ---------------------------------------------------------------------------

@dataclass
class Mission:
    """Everything ``run`` and ``judge`` need besides the simulation."""

    kind: str
    obstacle: object
    design: design_mod.Design
    airframe: Airframe
    pilot: Pilot
    monitor: Monitor
    endurance_s: float
    endurance_source: str
    extras: dict = field(default_factory=dict)


def compiled_world(world: Path, design: design_mod.Design, obstacle) -> mujoco.MjModel:
    """The world with the design applied and the obstacle sized, compiled (once per process for
    the same files, design and obstacle while the model cache is on: sweep workers)."""
    def make() -> mujoco.MjModel:
        spec, _ = design_mod.build_spec(design, world)
        obstacle.apply(spec)
        return compile_spec(spec, str(world))

    stamp = tuple(p.stat().st_mtime_ns for p in (world, *included_files(world)))
    return cached_model(("mission world", str(world), stamp, design, obstacle), make)


def build(config: MissionConfig, *, log_hz: float = 100.0) -> Simulation:
    """The mission's simulation, at its start, pilot started (``sim.mission`` holds the rest)."""
    kind = mission_kind(config)
    obstacle = obstacle_of(config)
    design = design_from(config)
    model = compiled_world(config.file("mission.world"), design, obstacle)
    forces = ForceModel(model, design_mod.thrusters_of(design))
    air = Airframe.of(model, forces)
    endurance_s, source = endurance_of(config, design)
    battery = Battery(endurance_s, used=config.number("battery.used_fraction", 0.0, min=0.0, max=1.0))
    start_x = config.number("start.x_m", 0.0)
    plan = plan_from(config, obstacle, air, start_x)
    gait = gait_from(config)
    pilot = Pilot(plan, gains_from(config), air, battery, gait.clock, ramp_s=gait.ramp_s)
    columns = [
        ("phase", lambda: float(pilot.phase)),
        ("throttle", lambda: pilot.throttle),
        ("battery_used", lambda: battery.used),
        ("pitch_target_deg", lambda: math.degrees(pilot.pitch_target)),
    ]
    sim = Simulation(model, forces, log_hz=log_hz, extra_columns=columns, start_x_m=start_x,
                     start_dz_m=config.number("start.z_m", 0.0, min=0.0))
    monitor = Monitor(obstacle, model, sim.index)
    sim.controllers = [pilot, monitor]
    pilot.start(sim)
    monitor.start(sim)
    sim.mission = Mission(kind, obstacle, design, air, pilot, monitor, endurance_s, source)
    return sim


def run(config: MissionConfig, *, seconds: float | None = None, progress: bool = False,
        on_sample=None, log_hz: float = 100.0):
    """Fly the mission for ``seconds`` (default: the file's) and judge it: (summary, log, sim).

    A refused or failed flight ends early, a second after the robot has come to rest or crashed."""
    seconds = seconds if seconds is not None else config.number("mission.seconds", positive=True)
    sim = build(config, log_hz=log_hz)
    pilot = sim.mission.pilot
    t0 = time.perf_counter()
    chunk = max(1, round(1.0 / sim.dt))
    total = round(seconds / sim.dt)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=round(seconds, 3), unit="sim s", leave=False)
    try:
        while sim.step < total:
            n = min(chunk, total - sim.step)
            sim.advance(n, on_sample)
            if bar is not None:
                bar.update(round(n * sim.dt, 3))
            ended = pilot.phase in (REFUSED, FAILED) and pilot.done_at is not None
            if ended and sim.time > pilot.done_at + 1.0 and (pilot.phase == REFUSED or
                                                             sim.forces.ground_contact):
                break
    finally:
        if bar is not None:
            bar.close()
    sim.sample()
    if on_sample is not None:
        on_sample(sim)
    log = sim.log()
    wall = time.perf_counter() - t0
    summary = judge(config, sim, log)
    summary["wall_time_s"] = wall
    summary["realtime_factor"] = sim.time / wall if wall > 0 else math.inf
    return summary, log, sim


def judge(config: MissionConfig, sim: Simulation, log) -> dict:
    """The summary a user reads: success, the reason if not, and the flight's figures."""
    ms: Mission = sim.mission
    pilot, monitor, ob = ms.pilot, ms.monitor, ms.obstacle
    n = config.number
    max_pitch = n("success.max_abs_pitch_deg", 30.0, positive=True)
    max_vz = n("success.max_touchdown_speed_mps", 1.5, positive=True)
    td = pilot.touchdown
    t, x, z, pitch = log["t"], log["x"], log["z"], log["pitch_deg"]

    reason = pilot.refusal or pilot.failure
    if reason is None and isinstance(ob, Pond) and monitor.wet is not None:
        w = monitor.wet
        reason = (f"went into the water at t = {w['t']:.2f} s (x = {w['x']:.2f} m): its lowest point "
                  f"{w['depth_m']:.2f} m below the surface")
    if reason is None and isinstance(ob, Wall) and monitor.face_touch is not None:
        f = monitor.face_touch
        reason = f"touched the wall's face at t = {f['t']:.2f} s, {f['z']:.2f} m up"
    if reason is None and pilot.collision is not None:
        c = pilot.collision
        reason = (f"hit something while flying ({c['phase']}) at t = {c['t']:.2f} s, "
                  f"x = {c['x']:.2f} m, z = {c['z']:.2f} m")
    flip = np.flatnonzero(np.abs(pitch) > 90.0)
    if reason is None and flip.size:
        reason = f"flipped over: pitch reached {pitch[flip[0]]:+.0f} deg at t = {t[flip[0]]:.2f} s"
    if reason is None and td is None:
        reason = (f"never landed: still {PHASES[pilot.phase]} at the end (t = {sim.time:.1f} s, "
                  f"z = {z[-1]:.1f} m); give it more --seconds")
    if reason is None:
        if abs(td["pitch_deg"]) >= max_pitch:
            reason = f"not upright at touchdown: pitch {td['pitch_deg']:+.0f} deg (limit {max_pitch:g})"
        elif -td["vz"] > max_vz:
            reason = f"hard landing: touched down at {-td['vz']:.2f} m/s (limit {max_vz:g})"
    if reason is None:
        on = _landed_on(ob, td["x"], td["z"] - ms.airframe.reach_m)
        if on is not None:
            reason = on
    after = t >= td["t"] if td else np.zeros_like(t, bool)
    if reason is None and after.any() and np.abs(pitch[after]).max() >= max_pitch:
        i = np.flatnonzero(after & (np.abs(pitch) >= max_pitch))[0]
        reason = f"tipped after landing: pitch {pitch[i]:+.0f} deg at t = {t[i]:.2f} s"
    if reason is None and isinstance(ob, Pond):
        walk_on = n("success.walk_on_m", 1.0, min=0.0)
        gone = x[-1] - td["x"]
        if pilot.phase != WALK or gone < walk_on:
            reason = (f"did not walk on: {gone:.2f} m past the touchdown point by the end "
                      f"(needs {walk_on:g} m)")
    if reason is None and isinstance(ob, Wall):
        if not (ob.x < x[-1] < ob.x + ob.depth and z[-1] > ob.height) or pilot.phase != STAND:
            reason = f"did not stay on the top: ended at x = {x[-1]:.2f} m, z = {z[-1]:.2f} m"
    if reason is None and pilot.battery.exhausted:
        reason = "the battery ran out"

    liftoff = pilot.liftoff_t
    flying = (t >= liftoff) & (t <= td["t"]) if (liftoff is not None and td) else (
        t >= liftoff if liftoff is not None else np.zeros_like(t, bool))
    x_lift = float(np.interp(liftoff, t, x)) if liftoff is not None else None
    summary = {
        "mission": ms.kind,
        "success": reason is None,
        "failure_reason": reason,
        "sim_time_s": round(sim.time, 6),
        "steps": sim.step,
        "design_option": ms.design.option,
        "design_battery": ms.design.battery,
        "mass_kg": robot_mass(sim.model, sim.index),
        "thrust_to_weight": ms.airframe.thrust_to_weight,
        "takeoff_time_s": liftoff,
        "landing_time_s": td["t"] if td else None,
        "airborne_s": (td["t"] - liftoff) if (td and liftoff is not None) else None,
        "max_height_m": float(z.max()),
        "flight_distance_m": (td["x"] - x_lift) if (td and x_lift is not None) else None,
        "final_x_m": float(x[-1]),
        "final_z_m": float(z[-1]),
        "min_clearance_m": monitor.min_clearance if math.isfinite(monitor.min_clearance) else None,
        "touchdown_speed_mps": -td["vz"] if td else None,
        "touchdown_pitch_deg": td["pitch_deg"] if td else None,
        "touchdown_x_m": td["x"] if td else None,
        "max_abs_pitch_deg": float(np.abs(pitch).max()),
        "max_abs_yaw_deg": float(np.abs(log["yaw_deg"]).max()),
        "distance_m": float(x[-1] - x[0]),
        "max_abs_pitch_in_flight_deg": float(np.abs(pitch[flying]).max()) if flying.any() else None,
        "max_leg_speed_rad_s": pilot.max_leg_speed,
        "battery_used_fraction": pilot.battery.used - n("battery.used_fraction", 0.0),
        "endurance_s": ms.endurance_s,
        "endurance_source": ms.endurance_source,
        "final_phase": PHASES[pilot.phase],
        **ob.summary(),
    }
    return summary


def _landed_on(ob, x: float, ground_z: float) -> str | None:
    """A reason if the touchdown point is not where the mission lands, else None."""
    half = 0.2  # the robot's half length with its legs: the whole robot must be on it
    if isinstance(ob, Pond):
        if x - half < ob.x1 or x > ob.far_end_x:
            return f"did not land on the far bank: touched down at x = {x:.2f} m (bank from {ob.x1:g} m)"
        return None
    if not (ob.x + half <= x <= ob.x + ob.depth - half) or ground_z < ob.height - 0.1:
        return f"did not land on the wall's top: touched down at x = {x:.2f} m, z = {ground_z:.2f} m"
    return None
