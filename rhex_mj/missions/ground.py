"""The ground mission: walk on flat ground with the Buehler-clock gait (thesis §3.2, SPEC §4).

Contact makes the ground phase; the gait drives the hips; the resistance 0.15 v^2 + 0.15 v
acts while any leg touches. Success: the robot walks (mean speed over the last window at or
above the file's minimum), stays upright and does not turn away.
"""

from __future__ import annotations

import math
import time

import mujoco
import numpy as np

from rhex_mj.missions.config import MissionConfig
from rhex_mj.control.gait import BuehlerClock, Gait
from rhex_mj.physics.model import load_model, load_spec, robot_mass
from rhex_mj.paths import ROBOT_XML
from rhex_mj.physics.sim import Log, Simulation


def gait_from(config: MissionConfig) -> Gait:
    """The mission file's ``[gait]`` section as a ``Gait``."""
    clock = BuehlerClock(
        period_s=config.number("gait.period_s", positive=True),
        duty_factor=config.number("gait.duty_factor", positive=True, max=0.99),
        sweep_rad=config.number("gait.sweep_rad", positive=True),
        offset_rad=config.number("gait.offset_rad", 0.0),
    )
    return Gait(clock, ramp_s=config.number("gait.ramp_s", 0.3, min=0.0))


def mean_speed(log: Log, window_s: float) -> float:
    """Mean forward speed over the last ``window_s`` seconds of the log (whole log if shorter)."""
    t, x = log["t"], log["x"]
    start = max(0, int(np.searchsorted(t, t[-1] - window_s)))
    if t[-1] - t[start] <= 0:
        return 0.0
    return float((x[-1] - x[start]) / (t[-1] - t[start]))


def upright_failure(log: Log, max_pitch_deg: float, max_yaw_deg: float) -> str | None:
    """A reason in words if the robot tipped or turned away, else None."""
    pitch, yaw, t = log["pitch_deg"], log["yaw_deg"], log["t"]
    over = np.flatnonzero(np.abs(pitch) > max_pitch_deg)
    if over.size:
        i = over[0]
        verb = "flipped over" if abs(pitch).max() > 90 else "tipped"
        return f"{verb}: pitch reached {pitch[i]:+.0f} deg at t = {t[i]:.2f} s (limit {max_pitch_deg:g})"
    over = np.flatnonzero(np.abs(yaw) > max_yaw_deg)
    if over.size:
        i = over[0]
        return f"turned away: yaw reached {yaw[i]:+.0f} deg at t = {t[i]:.2f} s (limit {max_yaw_deg:g})"
    return None


def build(config: MissionConfig, *, log_hz: float = 100.0) -> Simulation:
    """The mission's simulation, reset to its start, controllers started (nothing run yet)."""
    model = load_model(config.file("mission.world"))
    gait = gait_from(config)
    sim = Simulation(model, controllers=[gait], log_hz=log_hz,
                     start_x_m=config.number("start.x_m", 0.0),
                     start_dz_m=config.number("start.z_m", 0.0, min=0.0))
    gait.start(sim)
    return sim


def run(config: MissionConfig, *, seconds: float | None = None, progress: bool = False,
        on_sample=None, log_hz: float = 100.0):
    """Walk for ``seconds`` (default: the file's) and judge it; returns (summary, log, sim)."""
    seconds = seconds if seconds is not None else config.number("mission.seconds", positive=True)
    sim = build(config, log_hz=log_hz)
    model = sim.model
    t0 = time.perf_counter()
    log = sim.run(seconds, progress=progress, on_sample=on_sample)
    wall = time.perf_counter() - t0

    window = config.number("success.speed_window_s", 10.0, positive=True)
    speed = mean_speed(log, window)
    failure = upright_failure(log, config.number("success.max_abs_pitch_deg", 30.0, positive=True),
                              config.number("success.max_abs_yaw_deg", 30.0, positive=True))
    min_speed = config.number("success.min_mean_speed_mps", 0.0, min=0.0)
    if failure is None and speed < min_speed:
        failure = f"too slow: {speed:.2f} m/s over the last {window:g} s (needs {min_speed:g})"
    summary = {
        "mission": "ground",
        "success": failure is None,
        "failure_reason": failure,
        "sim_time_s": round(sim.time, 6),
        "wall_time_s": wall,
        "steps": sim.step,
        "mass_kg": robot_mass(model, sim.index),
        "mean_speed_mps": speed,
        "max_abs_pitch_deg": float(np.abs(log["pitch_deg"]).max()),
        "max_abs_yaw_deg": float(np.abs(log["yaw_deg"]).max()),
        "final_x_m": float(log["x"][-1]),
        "final_z_m": float(log["z"][-1]),
        "distance_m": float(log["x"][-1] - log["x"][0]),
        "realtime_factor": sim.time / wall if wall > 0 else math.inf,
    }
    return summary, log, sim


def free_leg_lap_s(torque_nm: float, leg: str = "hip_fl") -> tuple[float, float]:
    """One C-leg spun from rest by a constant torque, body fixed, no gravity (the thesis's free
    leg, SPEC §4): (lap time in MuJoCo, the hip axis inertia)."""
    spec = load_spec(ROBOT_XML)
    for j in list(spec.body("torso").joints):
        spec.delete(j)
    for a in list(spec.actuators):
        spec.delete(a)
    for k in list(spec.keys):
        spec.delete(k)
    spec.option.gravity = [0, 0, 0]
    m = spec.compile()
    d = mujoco.MjData(m)
    hip = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, leg)
    dof, qadr = m.jnt_dofadr[hip], m.jnt_qposadr[hip]
    m.dof_damping[dof] = 0.0
    mujoco.mj_forward(m, d)
    full = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, full)
    d.qfrc_applied[dof] = torque_nm
    prev_t, prev_q = 0.0, 0.0
    while d.qpos[qadr] < 2 * math.pi:
        prev_t, prev_q = d.time, float(d.qpos[qadr])
        mujoco.mj_step(m, d)
    lap = prev_t + (2 * math.pi - prev_q) / (d.qpos[qadr] - prev_q) * (d.time - prev_t)
    return float(lap), float(full[dof, dof])
