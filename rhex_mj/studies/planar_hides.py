"""What the planar model hides: roll and lateral drift of the selected design with no roll control.

The thesis's model (and this project's default) is planar: it cannot roll or drift sideways, so
a lateral centre-of-mass error, a crosswind or a small initial roll does nothing to it. On the
3D model (``hardware.design3d``) with the thesis's selected setup (``design.selected_design``:
option 6, battery 1) and ``roll_control = "none"``, ``planar_hides`` measures:

- hovering at the thrust that holds the weight (the throttle fixed at weight / full thrust, hip
  servos holding the legs straight down, no pilot): the time to 30 deg of roll from a 2 mm
  lateral centre-of-mass offset, from a 2 m/s crosswind, from a 2 deg initial roll, and the
  figure each is checked against (T y_c / I for the offset, g tan(roll) of sideways acceleration
  for the initial roll, the side plate's drag for the wind). With the legs straight down the
  robot's centre of mass sits about 1 mm ahead of the thrust line, which pitches it over in
  under a second (``hover_baseline`` with ``trim_pitch=False``; the planar pilot handles that
  one with its legs); to see roll alone, the hover cases move the thrust site onto the centre of
  mass's x (``trim_pitch``);
- walking: the open-loop Buehler clock (``control.gait``, its default parameters) for 30 s on
  the flat floor: distance, speed, lateral drift, heading error, worst roll and pitch;
- the legs' roll authority in the air: zero gravity, no thrust, left legs at +20 rad/s against
  right legs at -20 rad/s: the roll's oscillation and drift (and all six legs together, which
  should give pitch only: its Euler roll is meaningless once pitch passes 90 deg, so its body
  roll rate is given too).

``planar_hides()`` returns the figures as a dict (no files, no printing); ``roll_actuators()``
weighs each roll-control choice (authority at hover against the offsets' torques, mass, cost);
``markdown`` formats both as a section for ``renders/REPORT.md``.
"""

from __future__ import annotations

import copy
import math

import mujoco
import numpy as np

from rhex_mj.control.gait import Gait
from rhex_mj.hardware.design import selected_design
from rhex_mj.hardware.design3d import build_model3d, forces_of
from rhex_mj.hardware.parts import Design
from rhex_mj.hardware.catalog import default_roll_actuators
from rhex_mj.hardware.roll import (RollDesign, com_offset_roll_torque_nm, roll_authority_at_hover_nm,
                                   roll_cost_eur, roll_mass_kg)
from rhex_mj.paths import ROBOT_XML, SCENE_XML
from rhex_mj.physics.aero import Wind
from rhex_mj.physics.forces import GRAVITY_MPS2
from rhex_mj.physics.model import LEGS
from rhex_mj.physics.sim import Command
from rhex_mj.physics.sim3d import Simulation3D

ROLL_LIMIT_DEG = 30.0
LEG_SPIN_RADPS = 20.0


def _crossing_s(log, column: str, limit: float) -> float | None:
    """The first time |column| reaches ``limit`` (interpolated between samples), or None."""
    values, t = np.abs(log[column]), log["t"]
    over = np.nonzero(values >= limit)[0]
    if not len(over):
        return None
    i = int(over[0])
    if i == 0:
        return float(t[0])
    return float(np.interp(limit, values[i - 1:i + 1], t[i - 1:i + 1]))


def _run_until_over(sim: Simulation3D, seconds: float):
    """Run up to ``seconds``, stopping once the body is past 90 deg of roll or 80 deg of pitch
    (over: a thrust that keeps pushing a tumbling body spins it up without end)."""
    chunk = round(0.1 / sim.dt)
    total = round(seconds / sim.dt)
    while sim.step < total:
        sim.advance(min(chunk, total - sim.step))
        roll, pitch, _ = sim.attitude()
        if abs(roll) > math.pi / 2 or abs(pitch) > math.radians(80.0):
            break
    sim.sample()
    return sim.log()


def hover_case(design: Design, offset_m: float = 0.0, wind: Wind | None = None,
               start_roll_deg: float = 0.0, seconds: float = 3.0, trim_pitch: bool = True) -> dict:
    """Hover at the thrust that holds the weight, no controller: when roll and pitch reach 30 deg.

    ``trim_pitch``: the thrust sites moved along the body's x onto the centre of mass (as it
    stands), so that pitch stays level and roll shows alone."""
    model, built = build_model3d(design, RollDesign("none", offset_m), ROBOT_XML)
    if trim_pitch:
        d = mujoco.MjData(model)
        mujoco.mj_forward(model, d)
        torso = model.body("torso").id
        com_x = float(d.subtree_com[torso][0] - d.xpos[torso][0])
        for t in built.thrusters:
            site = model.site(t.site).id
            model.site_pos[site][0] += com_x
            model.site_sameframe[site] = 0  # the compiler had found it on the body's frame
    forces = forces_of(model, built, wind)
    sim = Simulation3D(model, forces, log_hz=1000.0, start_roll_deg=start_roll_deg)
    mass = float(model.body_subtreemass[sim.index.torso])
    throttle = mass * GRAVITY_MPS2 / forces.max_thrust_n
    sim.apply(Command(throttle=throttle))
    log = _run_until_over(sim, seconds)
    t_roll = _crossing_s(log, "roll_deg", ROLL_LIMIT_DEG)
    at = log["t"] <= (t_roll if t_roll is not None else seconds)
    early = log["t"] <= 0.2
    lateral_acc = 2.0 * (log["y"][early][-1] - log["y"][0]) / 0.2 ** 2  # y = 1/2 a t^2 early on
    return {
        "time_to_30deg_roll_s": t_roll,
        "time_to_30deg_pitch_s": _crossing_s(log, "pitch_deg", ROLL_LIMIT_DEG),
        "pitch_at_that_time_deg": float(log["pitch_deg"][at][-1]),
        "max_abs_roll_deg": float(np.abs(log["roll_deg"]).max()),
        "roll_at_0_5s_deg": float(np.interp(0.5, log["t"], log["roll_deg"])),
        "roll_at_end_deg": float(log["roll_deg"][-1]),
        "lateral_m": float(log["y"][-1] - log["y"][0]),
        "early_lateral_acceleration_mps2": float(lateral_acc),
        "hover_throttle": throttle, "mass_kg": mass, "seconds": float(log["t"][-1]),
        "trim_pitch": trim_pitch,
        "side_drag_at_start_n": _side_drag_at_start(model, built, wind),
    }


def _side_drag_at_start(model, built, wind: Wind | None) -> float:
    if wind is None or wind.calm:
        return 0.0
    forces = forces_of(model, built, wind)
    sim = Simulation3D(model, forces)
    sim.advance(1)
    return float(forces.side_drag_n)


def roll_rate_from_offset(design: Design, offset_m: float) -> dict:
    """The open-loop formula: roll acceleration T y_c / I (about the centre of mass) and the time
    to 30 deg, sqrt(2 phi / alpha), at the hover thrust."""
    model, _ = build_model3d(design, RollDesign("none", offset_m), ROBOT_XML)
    d = mujoco.MjData(model)
    mujoco.mj_forward(model, d)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, d, full)
    torso = model.body("torso").id
    mass = float(model.body_subtreemass[torso])
    arm = d.subtree_com[torso] - d.xpos[torso]
    inertia = float(full[3, 3] - mass * (arm[1] ** 2 + arm[2] ** 2))
    alpha = mass * GRAVITY_MPS2 * offset_m / inertia
    return {"roll_inertia_kgm2": inertia, "roll_acceleration_radps2": alpha,
            "time_to_30deg_s": math.sqrt(2.0 * math.radians(ROLL_LIMIT_DEG) / alpha)}


def walking_case(design: Design, seconds: float = 30.0) -> dict:
    """The open-loop Buehler clock on the flat floor: how far off its line and heading it ends."""
    model, built = build_model3d(design, RollDesign(), SCENE_XML)
    sim = Simulation3D(model, forces_of(model, built))
    gait = Gait()
    sim.controllers = [gait]
    gait.start(sim)
    log = sim.run(seconds)
    t = log["t"]
    late = t >= 5.0
    speed = float(np.polyfit(t[late], log["x"][late], 1)[0]) if late.sum() > 2 else None
    return {
        "seconds": seconds, "distance_m": float(log["x"][-1] - log["x"][0]),
        "speed_mps": speed, "final_y_m": float(log["y"][-1] - log["y"][0]),
        "max_lateral_m": float(np.abs(log["y"] - log["y"][0]).max()),
        "heading_error_deg": float(log["yaw_deg"][-1]),
        "max_abs_roll_deg": float(np.abs(log["roll_deg"]).max()),
        "max_abs_pitch_deg": float(np.abs(log["pitch_deg"]).max()),
    }


def legs_in_the_air(design: Design, seconds: float = 10.0, all_legs_same_way: bool = False) -> dict:
    """Zero gravity, no thrust: the legs spun left against right (or all one way)."""
    model, built = build_model3d(design, RollDesign(), ROBOT_XML)
    floating = copy.copy(model)
    floating.opt.gravity[:] = 0.0
    sim = Simulation3D(floating, forces_of(floating, built), log_hz=200.0,
                       extra_columns=[("roll_rate_degps",
                                       lambda: math.degrees(sim.body_rates()[0]))])
    command = Command()
    for i, leg in enumerate(LEGS):
        left = leg.endswith("l")
        speed = LEG_SPIN_RADPS if (left or all_legs_same_way) else -LEG_SPIN_RADPS
        command.hip(i, 0.0, speed)
    sim.apply(command)
    log = sim.run(seconds)
    t, roll, pitch = log["t"], log["roll_deg"], log["pitch_deg"]
    late = t >= min(1.0, seconds / 2)
    fit = np.polyfit(t[late], roll[late], 1)
    slope = float(fit[0])
    detrended = roll[late] - np.polyval(fit, t[late])
    return {
        "seconds": seconds, "leg_speed_radps": LEG_SPIN_RADPS,
        "all_legs_same_way": all_legs_same_way,
        "roll_oscillation_deg": float(np.abs(detrended).max()),
        "roll_drift_degps": slope,
        "max_abs_roll_deg": float(np.abs(roll).max()),
        "max_abs_roll_rate_degps": float(np.abs(log["roll_rate_degps"]).max()),
        "max_abs_pitch_deg": float(np.abs(pitch).max()),
    }


def planar_hides(design: Design | None = None, hover_s: float = 20.0, walk_s: float = 30.0,
                 air_s: float = 10.0) -> dict:
    """Every figure of the module docstring, for ``design`` (default: the selected setup)."""
    design = design or selected_design()
    return {
        "design": {"option": design.option, "battery": design.battery, "roll_control": "none"},
        "hover_untrimmed": hover_case(design, seconds=hover_s, trim_pitch=False),
        "hover_baseline": hover_case(design, seconds=hover_s),
        "com_offset_2mm": hover_case(design, offset_m=0.002, seconds=hover_s),
        "com_offset_2mm_formula": roll_rate_from_offset(design, 0.002),
        "crosswind_2mps": hover_case(design, wind=Wind(2.0, 90.0), seconds=hover_s),
        "initial_roll_2deg": hover_case(design, start_roll_deg=2.0, seconds=hover_s),
        "walk": walking_case(design, walk_s),
        "legs_left_against_right": legs_in_the_air(design, air_s),
        "legs_all_together": legs_in_the_air(design, air_s, all_legs_same_way=True),
    }


def roll_actuators(design: Design | None = None) -> list[dict]:
    """Each roll-control choice on ``design``: its roll authority at hover (N m) beside the roll
    torque of a 2 mm and a 5 mm lateral centre-of-mass error, its mass and cost."""
    design = design or selected_design()
    rows = []
    for control in ("none", *sorted(default_roll_actuators())):
        roll = RollDesign(control)
        model, built = build_model3d(design, roll, ROBOT_XML)
        d = mujoco.MjData(model)
        mujoco.mj_forward(model, d)
        torso = model.body("torso").id
        total = float(model.body_subtreemass[torso])
        below = float(d.xpos[torso][2] - d.subtree_com[torso][2])
        packs = sum(b.mass for b in built.spec.bodies if b.name.startswith("battery_"))
        authority = roll_authority_at_hover_nm(built.part, total, below, packs)
        hover = total * GRAVITY_MPS2
        rows.append({"roll_control": control, "authority_nm": authority,
                     "offset_2mm_nm": com_offset_roll_torque_nm(hover, 0.002),
                     "offset_5mm_nm": com_offset_roll_torque_nm(hover, 0.005),
                     "mass_kg": roll_mass_kg(roll), "cost_eur": roll_cost_eur(roll),
                     "robot_kg": total})
    return rows


def _s(value, spec: str = ".2f", none: str = "not within the run") -> str:
    """A figure formatted, or what its absence means."""
    return none if value is None else format(value, spec)


def markdown(figures: dict, actuators: list[dict] | None = None) -> str:
    """``planar_hides``'s figures (and ``roll_actuators``' rows) as a REPORT.md section."""
    f = figures
    off, formula = f["com_offset_2mm"], f["com_offset_2mm_formula"]
    wind, tilt, base = f["crosswind_2mps"], f["initial_roll_2deg"], f["hover_untrimmed"]
    walk, lr, all6 = f["walk"], f["legs_left_against_right"], f["legs_all_together"]
    lines = [
        "## What the planar model hides (3D, selected setup, no roll control)",
        "",
        f"Option {f['design']['option']} with battery {f['design']['battery']}, hovering at the "
        f"thrust that holds the weight (throttle {off['hover_throttle']:.3f}), hip servos holding "
        "the legs, no pilot (`rhex_mj.studies.planar_hides`). The legs put the centre of mass "
        f"about 1 mm ahead of the thrust line: untrimmed, pitch reaches 30 deg in "
        f"{_s(base['time_to_30deg_pitch_s'])} s (the planar pilot trims that with its legs); the "
        "rows below move the thrust onto the centre of mass to show roll alone.",
        "",
        "| disturbance | time to 30 deg roll | checked against |",
        "|---|---|---|",
        f"| 2 mm lateral centre-of-mass offset | {_s(off['time_to_30deg_roll_s'], '.3f')} s | "
        f"sqrt(2 phi I / (T y_c)) = {formula['time_to_30deg_s']:.3f} s (I = "
        f"{formula['roll_inertia_kgm2']:.5f} kg m^2) |",
        f"| 2 m/s crosswind | {_s(wind['time_to_30deg_roll_s'])} s | side plate drag "
        f"{wind['side_drag_at_start_n']:.3f} N: sideways "
        f"{wind['early_lateral_acceleration_mps2']:.4f} m/s^2 at first (F/M = "
        f"{wind['side_drag_at_start_n'] / wind['mass_kg']:.4f}) |",
        f"| 2 deg initial roll | {_s(tilt['time_to_30deg_roll_s'])} s | sideways "
        f"{tilt['early_lateral_acceleration_mps2']:.3f} m/s^2 at first (-g tan 2 deg = "
        f"{-GRAVITY_MPS2 * math.tan(math.radians(2.0)):.3f}); roll "
        f"{tilt['roll_at_0_5s_deg']:.2f} deg at 0.5 s |",
        "",
        f"Walking, open-loop Buehler clock, {walk['seconds']:.0f} s: {walk['distance_m']:.1f} m at "
        f"{_s(walk['speed_mps'], none='-')} m/s, {walk['final_y_m']:+.2f} m off its line, heading error "
        f"{walk['heading_error_deg']:+.1f} deg, |roll| <= {walk['max_abs_roll_deg']:.1f} deg, "
        f"|pitch| <= {walk['max_abs_pitch_deg']:.1f} deg.",
        "",
        f"Legs in the air (zero gravity, no thrust), left at +{lr['leg_speed_radps']:.0f} rad/s "
        f"against right at -{lr['leg_speed_radps']:.0f}: roll oscillates +/-"
        f"{lr['roll_oscillation_deg']:.1f} deg and drifts {lr['roll_drift_degps']:+.3f} deg/s "
        "(a leg's spin torque is about its hip axis, the body's y: only the legs' offset centres "
        f"of mass couple it into roll); all six together: pitch to {all6['max_abs_pitch_deg']:.0f} "
        f"deg, roll rate {all6['max_abs_roll_rate_degps']:.1f} deg/s.",
    ]
    if actuators:
        lines += ["", "| roll control | authority at hover N m | 2 mm / 5 mm offset N m | "
                  "adds kg | EUR |", "|---|---|---|---|---|"]
        lines += [f"| {r['roll_control']} | {r['authority_nm']:.3f} | {r['offset_2mm_nm']:.3f} / "
                  f"{r['offset_5mm_nm']:.3f} | {r['mass_kg']:.3f} | {r['cost_eur']:.0f} |"
                  for r in actuators]
    return "\n".join(lines) + "\n"
