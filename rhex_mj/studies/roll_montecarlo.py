"""Does the selected design stay upright when the world is not symmetric? A Monte-Carlo answer.

Each run flies the wall mission's shape on the 3D robot (``control.waypoints.WaypointPilot``:
up to 7.5 m, 3 m across, down onto the floor) with the design's roll control and a random
world: wind 0-3 m/s from any direction with gusts up to 1 m/s, a lateral centre-of-mass error
within +/-5 mm, an initial roll within +/-5 deg, a thrust scatter within +/-5 %. A run succeeds
when its roll stays within ``ROLL_LIMIT_DEG`` in flight, it lands sinking at most
``TOUCHDOWN_LIMIT_MPS``, upright (``UPRIGHT_DEG``) within ``PLACE_LIMIT_M`` of its landing point.

``draw_cases(n, seed)`` gives the worlds (the same for a seed, whatever the design), ``fly_case``
one run's figures, ``monte_carlo`` the success rate with its Wilson 95 % interval. This is the
study behind issue 11's shipped sweep; the missions' own judge and sweep engine are not used
(they do not run the 3D model yet).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from rhex_mj.control.attitude import AttitudeController
from rhex_mj.control.waypoints import Leg3D, WaypointPilot
from rhex_mj.hardware.design import selected_design
from rhex_mj.hardware.design3d import build_model3d, forces_of
from rhex_mj.hardware.parts import Design
from rhex_mj.hardware.roll import RollDesign
from rhex_mj.paths import SCENE_XML
from rhex_mj.physics.aero import Wind
from rhex_mj.physics.sim3d import Simulation3D

ROLL_LIMIT_DEG = 15.0
TOUCHDOWN_LIMIT_MPS = 1.5
UPRIGHT_DEG = 10.0
PLACE_LIMIT_M = 0.5
FLIGHT_S = 30.0
CLIMB_TO_M, ACROSS_M = 7.5, 3.0


@dataclass(frozen=True)
class World:
    """One run's random world."""

    wind_mps: float
    wind_direction_deg: float
    gust_mps: float
    com_offset_y_m: float
    start_roll_deg: float
    thrust_scale: float
    seed: int


def draw_cases(n: int, seed: int = 0) -> list[World]:
    """``n`` worlds drawn uniformly within the module docstring's ranges (fixed for a seed)."""
    rng = np.random.default_rng(seed)
    return [World(wind_mps=float(rng.uniform(0.0, 3.0)),
                  wind_direction_deg=float(rng.uniform(0.0, 360.0)),
                  gust_mps=float(rng.uniform(0.0, 1.0)),
                  com_offset_y_m=float(rng.uniform(-0.005, 0.005)),
                  start_roll_deg=float(rng.uniform(-5.0, 5.0)),
                  thrust_scale=float(rng.uniform(0.95, 1.05)),
                  seed=int(rng.integers(0, 2**31 - 1))) for _ in range(n)]


def fly_case(world: World, control: str = "vanes", design: Design | None = None) -> dict:
    """Fly one world; its figures and verdict."""
    design = design or selected_design()
    model, built = build_model3d(design, RollDesign(control, world.com_offset_y_m), SCENE_XML)
    wind = Wind(world.wind_mps, world.wind_direction_deg, world.gust_mps, seed=world.seed)
    forces = forces_of(model, built, wind)
    forces.set_thrust_scale(world.thrust_scale)
    sim = Simulation3D(model, forces, start_roll_deg=world.start_roll_deg)
    x0, y0, z0 = (float(v) for v in sim.body_pos())
    attitude = AttitudeController(sim, built, target=(x0, y0, z0))
    pilot = WaypointPilot(sim, attitude, [Leg3D((x0, y0, CLIMB_TO_M)),
                                          Leg3D((x0 + ACROSS_M, y0, CLIMB_TO_M)),
                                          Leg3D((x0 + ACROSS_M, y0, z0 - 0.05))])
    sim.controllers = [pilot]
    log = sim.run(FLIGHT_S)
    t = log["t"]
    lifted, landed = pilot.lifted_off_s, pilot.landed_s
    air = (t >= (lifted if lifted is not None else math.inf)) & (t <= (landed or math.inf))
    roll_air = float(np.abs(log["roll_deg"][air]).max()) if air.any() else None
    touchdown = sim.touchdown_after(lifted) if lifted is not None else None
    miss = math.hypot(log["x"][-1] - x0 - ACROSS_M, log["y"][-1] - y0)
    reasons = []
    if lifted is None:
        reasons.append("never lifted off")
    if roll_air is not None and roll_air > ROLL_LIMIT_DEG:
        reasons.append(f"roll {roll_air:.1f} deg in flight > {ROLL_LIMIT_DEG:g}")
    if touchdown is None:
        reasons.append("did not land")
    elif touchdown.sink_speed_mps > TOUCHDOWN_LIMIT_MPS:
        reasons.append(f"touchdown {touchdown.sink_speed_mps:.2f} m/s > {TOUCHDOWN_LIMIT_MPS:g}")
    if abs(log["roll_deg"][-1]) > UPRIGHT_DEG or abs(log["pitch_deg"][-1]) > UPRIGHT_DEG:
        reasons.append("not upright at the end")
    if miss > PLACE_LIMIT_M:
        reasons.append(f"landed {miss:.2f} m from its point")
    return {**asdict(world), "control": control, "success": not reasons,
            "reason": "; ".join(reasons) or "landed upright on its point",
            "max_abs_roll_in_flight_deg": roll_air,
            "touchdown_sink_mps": touchdown.sink_speed_mps if touchdown else None,
            "miss_m": miss, "final_y_m": float(log["y"][-1] - y0)}


def wilson_interval(successes: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """The Wilson score interval of a success rate (95 % for z = 1.96)."""
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return centre - half, centre + half


def monte_carlo(n: int = 200, seed: int = 0, control: str = "vanes",
                design: Design | None = None) -> dict:
    """Fly ``n`` drawn worlds with ``control``: every run's figures and the success rate."""
    runs = [fly_case(world, control, design) for world in draw_cases(n, seed)]
    ok = sum(r["success"] for r in runs)
    low, high = wilson_interval(ok, n)
    return {"control": control, "runs": runs, "n": n, "successes": ok,
            "success_rate": ok / n if n else 0.0, "wilson_low": low, "wilson_high": high}
