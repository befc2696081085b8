"""The thesis's free-air flight tests of propulsion options 1-7 (§3.3.5-3.3.6, SPEC §5).

The thesis's robot (Table 3.2: body and legs, no fan or battery mass) hangs in free air (the
robot XML alone has no floor), every rotor at full throttle (or the tandem's rear at
``--rear-throttle``) for 10 s. The legs are held by their servos at a trim angle that puts the
system's centre of mass on the thrust line, as in the thesis's planar model where a leg
pointing down has its CoM under its hip. A C-leg's arc bulges forward (its CoM sits 0.032 m ahead
of the hip when the leg points down), so the trim angle is computed from the compiled model,
not assumed: without it the thrust would pitch the body from the first instant.

Nothing runs in Python per step: one controller sets the throttles and the leg holds at t = 0.

    python -m rhex_mj.flight 6 --json out.json --log out.csv --plot renders/flight
    python -m rhex_mj.flight 3 --rear-throttle 0.995
"""

from __future__ import annotations

import math
import sys
from collections.abc import Sequence

import mujoco
import numpy as np

from rhex_mj.hardware.catalog import Catalog, add_catalog_arguments, catalog_from_arguments
from rhex_mj.hardware.design import Design, build_spec, resolve
from rhex_mj.errors import (ArgumentParser, RhexError, nonnegative_float, positive_float,
                            positive_int, run_cli)
from rhex_mj.physics.forces import GRAVITY_MPS2, AirAndGround, ForceModel
from rhex_mj.control.gait import command_hip
from rhex_mj.physics.model import LEGS, RobotIndex, compile_spec, robot_mass
from rhex_mj.paths import ROBOT_XML
from rhex_mj.physics.sim import Log, Simulation

TRIM_KEY = "flight_trim"
EXTRA_COLUMNS = ("ax", "az", "pitch_rate_dps", "yaw_rate_dps", "pitch_acc_dps2", "yaw_acc_dps2")
"""Logged beside the base columns: the accelerations and angular rates the thesis plots."""


def flight_design(option: int, catalog: Catalog | None = None) -> Design:
    """The thesis's flight-test robot with ``option``'s propulsion: thrust only, no added mass."""
    return Design.of(option, 1, batteries=0, component_masses=False, catalog=catalog)


def thrust_centre_x(thrusters, positions_x: Sequence[float], throttles: Sequence[float]) -> float:
    """Where the resultant thrust acts along the body x (thrust-weighted mean of the sites)."""
    t = np.asarray([th.max_thrust_n for th in thrusters]) * np.clip(throttles, 0, 1)
    return float(np.dot(t, positions_x) / t.sum()) if t.sum() > 0 else 0.0


def com_offset_x(m: mujoco.MjModel, d: mujoco.MjData, index: RobotIndex, hip_angle: float) -> float:
    """The system CoM's x in the body frame with every leg at ``hip_angle`` (body level)."""
    d.qpos[:] = 0.0
    d.qpos[index.hip_qpos] = hip_angle
    mujoco.mj_kinematics(m, d)
    mujoco.mj_comPos(m, d)
    return float(d.subtree_com[index.torso][0] - d.xpos[index.torso][0])


def trim_angle(m: mujoco.MjModel, target_x: float = 0.0) -> float:
    """The common hip angle that puts the system CoM at ``target_x`` (the thrust line).

    Scans the legs' lower half-turn for a sign change and bisects it; the root closest to
    straight down wins (legs hanging, as in the thesis). Raises if no angle reaches the line.
    """
    d = mujoco.MjData(m)
    index = RobotIndex.of(m)
    grid = np.linspace(-math.pi / 2, math.pi / 2, 181)
    f = np.array([com_offset_x(m, d, index, a) - target_x for a in grid])
    roots = [i for i in range(len(grid) - 1) if f[i] == 0 or f[i] * f[i + 1] < 0]
    if not roots:
        raise RhexError(f"no leg pose puts the CoM on the thrust line at x = {target_x:+.3f} m")
    i = min(roots, key=lambda j: abs(grid[j]))
    lo, hi = grid[i], grid[i + 1]
    flo = f[i]
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        fm = com_offset_x(m, d, index, mid) - target_x
        if (fm < 0) == (flo < 0):
            lo, flo = mid, fm
        else:
            hi = mid
    return 0.5 * (lo + hi)


def hinge_inertia(m: mujoco.MjModel, axis: str = "yaw", key: str = TRIM_KEY) -> float:
    """The composite inertia about the ``yaw`` or ``pitch`` hinge in the trim pose.

    The mass matrix's diagonal entry: every body the hinge carries, legs in their held pose.
    """
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, key))
    mujoco.mj_forward(m, d)
    full = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, full)
    index = RobotIndex.of(m)
    dof = index.dof_yaw if axis == "yaw" else index.dof_pitch
    return float(full[dof, dof])


def pitch90_time_s(inertia: float, torque_nm: float) -> float | None:
    """A constant pitch torque from rest turns 90 deg at t = sqrt(pi I / tau)."""
    return math.sqrt(math.pi * inertia / abs(torque_nm)) if abs(torque_nm) > 1e-12 else None


def free_air_rise_m(mass_kg: float, thrust_n: float, t_s: float, k_drag: float,
                    g: float = GRAVITY_MPS2) -> float:
    """Closed form of m z'' = T - m g - k z'|z'| from rest: z = +/-(m/k) ln cosh(t sqrt(|F| k)/m).

    The net force F = T - m g keeps its sign, so the speed never reverses and the quadratic drag
    has one sign: the equation integrates exactly (terminal speed sqrt(|F|/k)).
    """
    net = thrust_n - mass_kg * g
    if net == 0 or k_drag == 0:
        return 0.5 * net / mass_kg * t_s * t_s
    a = t_s * math.sqrt(abs(net) * k_drag) / mass_kg
    logcosh = a + math.log1p(math.exp(-2 * a)) - math.log(2.0)  # ln cosh a, safe for large a
    return math.copysign(mass_kg / k_drag * logcosh, net)


def yaw45_time_s(inertia: float, torque_nm: float) -> float | None:
    """A constant torque from rest turns 45 deg at t = sqrt(pi I / (2 tau)) (phi = tau t^2 / 2I)."""
    return math.sqrt(math.pi * inertia / (2 * abs(torque_nm))) if torque_nm else None


class HoldThrottle:
    """At t = 0: set every throttle and hold each leg at the trim angle (set-speed 0); then idle."""

    def __init__(self, throttles: Sequence[float], hip_angle: float):
        self.throttles = np.asarray(throttles, dtype=float)
        self.hip_angle = hip_angle
        self._done = False

    def next_event(self, step: int) -> int | None:
        return None if self._done else step

    def update(self, sim, step: int) -> None:
        sim.forces.throttle[:] = self.throttles
        for leg in range(len(LEGS)):
            command_hip(sim, leg, self.hip_angle, 0.0)
        self._done = True


def build_flight(option: int, rear_throttle: float = 1.0, catalog: Catalog | None = None,
                 log_hz: float = 100.0, design: Design | None = None) -> tuple[Simulation, dict]:
    """The free-air test for ``option``: its simulation (nothing run yet) and the trim it uses."""
    design = design or flight_design(option, catalog)
    spec, thrusters = build_spec(design, ROBOT_XML, catalog)
    throttles = [1.0] * len(thrusters)
    if rear_throttle != 1.0:
        if len(thrusters) != 2:
            raise RhexError(f"--rear-throttle needs a tandem layout (two rotors); option "
                            f"{option} has {len(thrusters)} thruster")
        throttles[1] = rear_throttle
    model = compile_spec(spec, f"option {option}")
    sites_x = [float(model.site_pos[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, t.site)][0])
               for t in thrusters]
    target = thrust_centre_x(thrusters, sites_x, [1.0] * len(thrusters))
    angle = trim_angle(model, target)

    index = RobotIndex.of(model)
    qpos = np.array(model.qpos0)
    qpos[index.hip_qpos] = angle
    act = np.zeros(model.na)
    act[index.hip_act_state] = angle
    spec.add_key(name=TRIM_KEY, qpos=qpos.tolist(), act=act.tolist())
    model = compile_spec(spec, f"option {option}")

    forces = ForceModel(model, thrusters, AirAndGround())
    box: dict[str, Simulation] = {}

    def col(fn):
        return lambda: fn(box["sim"].data, index)

    extra = [("ax", col(lambda d, i: d.qacc[i.dof_x])), ("az", col(lambda d, i: d.qacc[i.dof_z])),
             ("pitch_rate_dps", col(lambda d, i: math.degrees(d.qvel[i.dof_pitch]))),
             ("yaw_rate_dps", col(lambda d, i: math.degrees(d.qvel[i.dof_yaw]))),
             ("pitch_acc_dps2", col(lambda d, i: math.degrees(d.qacc[i.dof_pitch]))),
             ("yaw_acc_dps2", col(lambda d, i: math.degrees(d.qacc[i.dof_yaw])))]
    sim = Simulation(model, forces, [HoldThrottle(throttles, angle)], log_hz=log_hz,
                     keyframe=TRIM_KEY, extra_columns=extra)
    box["sim"] = sim
    info = {"design": design, "layout": resolve(design, catalog).layout.name,
            "thrusters": thrusters, "throttles": throttles,
            "trim_angle_rad": angle, "thrust_centre_x_m": target}
    return sim, info


def first_crossing_s(t: np.ndarray, y: np.ndarray, level: float) -> float | None:
    """The first time |y| reaches ``level``, interpolated between log samples (None: never)."""
    a = np.abs(y)
    hits = np.flatnonzero(a >= level)
    if not hits.size:
        return None
    i = int(hits[0])
    if i == 0:
        return float(t[0])
    return float(t[i - 1] + (level - a[i - 1]) / (a[i] - a[i - 1]) * (t[i] - t[i - 1]))


def summarize(option: int, sim: Simulation, log: Log, info: dict) -> dict:
    """The test's outcome beside the first-principles figures it must match."""
    m = sim.model
    mass = robot_mass(m, sim.index)
    thrust = float(sum(t.max_thrust_n * u for t, u in zip(info["thrusters"], info["throttles"])))
    yaw_torque = float(sum(t.max_thrust_n * u * t.reaction_nm_per_n
                           for t, u in zip(info["thrusters"], info["throttles"])))
    inertia = hinge_inertia(m, "yaw")
    pitch_inertia = hinge_inertia(m, "pitch")
    sites_x = [float(m.site_pos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, th.site)][0])
               for th in info["thrusters"]]
    pitch_torque = float(sum(th.max_thrust_n * u * (x - info["thrust_centre_x_m"]) for th, u, x
                             in zip(info["thrusters"], info["throttles"], sites_x)))
    t, z, yaw, pitch = log["t"], log["z"], log["yaw_deg"], log["pitch_deg"]
    z0 = float(z[0])
    k = sim.forces.env.drag_coefficient
    return {
        "option": option, "layout": info["layout"],
        "mass_kg": mass, "thrust_n": thrust, "weight_n": mass * GRAVITY_MPS2,
        "throttles": list(info["throttles"]), "seconds": float(t[-1]),
        "trim_hip_angle_deg": math.degrees(info["trim_angle_rad"]),
        "z_start_m": z0, "z_end_m": float(z[-1]) - z0, "x_end_m": float(log["x"][-1]),
        "vz_end_mps": float(log["vz"][-1]),
        "z_end_analytic_m": free_air_rise_m(mass, thrust, float(t[-1]), k),
        "t_yaw45_s": first_crossing_s(t, yaw, 45.0),
        "t_yaw45_analytic_s": yaw45_time_s(inertia, yaw_torque),
        "yaw_inertia_kgm2": inertia, "yaw_torque_nm": yaw_torque,
        "t_pitch90_s": first_crossing_s(t, pitch, 90.0),
        "t_pitch90_analytic_s": pitch90_time_s(pitch_inertia, pitch_torque),
        "pitch_inertia_kgm2": pitch_inertia, "pitch_torque_nm": pitch_torque,
        "max_abs_yaw_deg": float(np.abs(yaw).max()),
        "yaw_1s_deg": float(np.interp(1.0, t, yaw)) if t[-1] >= 1.0 else None,
        "max_abs_pitch_deg": float(np.abs(pitch).max()),
        "max_abs_x_m": float(np.abs(log["x"]).max()),
        "vertical_only": bool(np.abs(pitch).max() < 1.0),
        "lifts_off": bool(float(z.max()) - z0 > 0.01),
        "drag_coefficient": k,
    }


def run_flight(option: int, rear_throttle: float = 1.0, seconds: float = 10.0,
               catalog: Catalog | None = None, log_hz: float = 100.0,
               progress: bool = False, design: Design | None = None) -> tuple[dict, Log, Simulation]:
    """Fly the test (default: the thesis's Table 3.2 robot); returns (summary, log, simulation)."""
    sim, info = build_flight(option, rear_throttle, catalog, log_hz, design)
    log = sim.run(seconds, progress=progress)
    return summarize(option, sim, log, info), log, sim


def main(argv: Sequence[str] | None = None) -> int:
    from rhex_mj.output import write_json

    parser = ArgumentParser(prog="python -m rhex_mj.flight",
                            description="Free-air full-throttle flight test of a propulsion option "
                                        "(thesis §3.3.5-3.3.6).")
    parser.add_argument("option", type=positive_int, help="propulsion option (1-7 in the catalog)")
    parser.add_argument("--rear-throttle", type=nonnegative_float, default=1.0,
                        help="tandem only: the rear rotor's throttle, 0..1 (thesis: 0.995)")
    parser.add_argument("--seconds", type=positive_float, default=10.0, help="simulated time")
    parser.add_argument("--battery", type=positive_int,
                        help="fly the whole setup instead: the pieces' masses and two packs of this "
                             "battery (default: the thesis's Table 3.2 robot, thrust only)")
    parser.add_argument("--json", help="write the summary as JSON")
    add_catalog_arguments(parser)
    parser.add_argument("--log", help="write the time series as CSV")
    parser.add_argument("--plot", metavar="DIR", help="draw the thesis's figures as PNGs in DIR")
    args = parser.parse_args(argv)
    if args.rear_throttle > 1.0:
        parser.error("--rear-throttle must be between 0 and 1")

    catalog = catalog_from_arguments(args)
    design = Design.of(args.option, args.battery, catalog=catalog) if args.battery else None
    summary, log, _ = run_flight(args.option, args.rear_throttle, args.seconds, catalog=catalog,
                                 progress=sys.stderr.isatty(), design=design)
    try:
        if args.json:
            write_json(args.json, summary)
        if args.log:
            log.write_csv(args.log)
        if args.plot:
            from rhex_mj.media.plots import flight_figures

            for path in flight_figures(log, summary, args.plot):
                print(f"wrote {path}")
    except OSError as exc:
        raise RhexError(f"cannot write {exc.filename or 'output'}: {exc.strerror or exc}") from None
    s = summary
    yaw = f"{s['t_yaw45_s']:.3f} s" if s["t_yaw45_s"] is not None else "never"
    pitch = f"{s['t_pitch90_s']:.2f} s" if s["t_pitch90_s"] is not None else "never"
    print(f"option {s['option']} ({s['layout']}): mass {s['mass_kg']:.3f} kg, thrust "
          f"{s['thrust_n']:.1f} N vs weight {s['weight_n']:.1f} N, legs trimmed at "
          f"{s['trim_hip_angle_deg']:.1f} deg")
    analytic = (f" (m z'' = T - m g - k z'|z'|: {s['z_end_analytic_m']:+.2f} m)"
                if s["vertical_only"] else "")
    print(f"  after {s['seconds']:g} s: z {s['z_end_m']:+.2f} m{analytic}, "
          f"vz {s['vz_end_mps']:+.2f} m/s, {'lifts off' if s['lifts_off'] else 'does not lift'}")
    print(f"  yaw 45 deg at {yaw} (analytic "
          f"{'-' if s['t_yaw45_analytic_s'] is None else format(s['t_yaw45_analytic_s'], '.3f') + ' s'}), "
          f"max |yaw| {s['max_abs_yaw_deg']:.1f} deg; pitch 90 deg at {pitch}, max |pitch| "
          f"{s['max_abs_pitch_deg']:.1f} deg")
    return 0


if __name__ == "__main__":
    sys.exit(run_cli(main))
