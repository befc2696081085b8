"""The live viewer on the 3D robot (issue 11: "the live viewer runs ``--model 3d`` with the same
keys"), headless: every key the viewer offers, pressed through the front ends' own key handling
(the desktop viewer's GLFW codes, the web viewer's commands and Studio's buttons) on a 3D pond
and wall, with the planar model beside it for comparison, and the effect read from the
simulation's state.
"""

from __future__ import annotations

import math
import os
import shutil
from pathlib import Path

import mujoco
import numpy as np
import pytest

from rhex_mj.control.pilot import Phase
from rhex_mj.live.desktop import press_key
from rhex_mj.live.reload import Reloader, Source
from rhex_mj.live.viewer import ACTIONS, KEYS, Session, arrow_ends, follow_camera
from rhex_mj.live.web import RhexCommand, RhexSim
from rhex_mj.missions.spec import MissionSpec, Override, parse_set
from rhex_mj.paths import ASSETS_DIR, MISSIONS_DIR
from rhex_mj.physics.forces import GRAVITY_MPS2
from rhex_mj.physics.model3d import FREE_JOINT, euler_from_quat
from rhex_mj.physics.sim3d import Simulation3D

GLFW = {"Space": 32, "Backspace": 259, "7": 55, "8": 56, "9": 57}
"""GLFW's key codes of the keys ``KEYS`` lists (glfw3.h)."""


class Clock:
    """The session's wall clock, moved by the test."""

    def __init__(self):
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def session(mission: str, model: str, *more: str, messages: list[str] | None = None):
    """A ``Session`` on ``mission`` with ``--model model`` (and ``--set`` values), as
    ``python -m rhex_mj.view MISSION --model MODEL`` makes it, on a clock the test moves."""
    said = messages if messages is not None else []
    source = Source.parse(mission)
    source = Source(mission=source.mission,
                    overrides=tuple(map(parse_set, more)) + (Override("robot.model", model, "--model"),))
    clock = Clock()
    s = Session(Reloader(source, on_message=said.append, settle_s=0.0), clock=clock,
                on_message=said.append)
    return s, clock


def run_for(s: Session, clock: Clock, seconds: float) -> None:
    """Let ``seconds`` of wall time pass, a frame (1/60 s) at a time, as the front ends tick."""
    for _ in range(round(seconds * 60)):
        clock.now += 1 / 60
        s.tick()


def press(s: Session, key: str) -> None:
    """``key`` (a name from ``KEYS``) typed into the desktop viewer: its GLFW code through the
    desktop front end's key handling."""
    assert press_key(s, GLFW[key])


def start_qpos(sim) -> np.ndarray:
    """The pose a mission starts from: the ``stand`` keyframe moved to the start (x, dz), and,
    for the 3D robot, rolled by ``start_roll_deg``."""
    m = sim.model
    key = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "stand")
    q = m.key_qpos[key].copy()
    q[sim.index.qpos_x] += sim.start_x_m
    q[sim.index.qpos_z] += sim.start_dz_m
    return q


def test_every_key_the_help_lists_is_handled_on_the_3d_ground():
    """Each of ``KEYS`` is one the desktop viewer passes on (the walk on the 3D ground has no
    thrusters and no phases, and says so); a key of MuJoCo's own is left to it."""
    messages: list[str] = []
    s, _ = session("ground", "3d", messages=messages)
    assert {k for k, _ in KEYS} == set(GLFW)
    for key in GLFW:
        press(s, key)
    assert isinstance(s.sim, Simulation3D)
    said = " | ".join(messages)
    for words in ("paused", "reset: reloaded", "no thrusters", "no controller here has phases",
                  "reload: reloaded"):
        assert words in said, said
    assert not press_key(s, 65)  # 'A': MuJoCo's own key, not ours
    with pytest.raises(ValueError, match="unknown viewer action"):
        s.press("fly")
    assert set(ACTIONS) == {"pause", "reset", "thrust", "phase", "reload", "step"}


@pytest.mark.parametrize("model", ["planar", "3d"])
def test_thrust_key_overrides_the_pilot_and_the_robot_climbs(model):
    """7 cycles pilot -> off -> full: with the fans off the pond robot never leaves the ground
    (it walks to its take-off point and stands); full thrust, whatever the pilot asks, lifts it
    with the acceleration T/m - g (the fans' full thrust against the weight); 7 again gives
    the throttle back to the pilot."""
    s, clock = session("pond", model)
    sim = s.sim
    assert isinstance(sim, Simulation3D) == (model == "3d")
    press(s, "7")
    assert s.thrust == "off" and sim.throttle_override == 0.0
    run_for(s, clock, 12.0)  # past the planned take-off (11.7 s)
    assert sim.mission.pilot.throttle > 0  # the pilot asked for thrust ...
    assert (sim.forces.throttle == 0.0).all() and sim.forces.thrust_n == 0.0  # ... none came
    assert sim.body_pos()[2] < sim.log()["z"][0] + 0.05  # still standing
    press(s, "7")
    assert s.thrust == "full" and (sim.forces.throttle == 1.0).all()
    z0, t0 = float(sim.body_pos()[2]), sim.time
    mass, full = sim.mission.airframe.mass_kg, sim.mission.airframe.max_thrust_n
    run_for(s, clock, 0.5)
    # the force the last step applied: full thrust, less what the 3D roll keeper's yaw split s
    # costs a contra-rotating pair at full throttle (one rotor capped: T (1 - |s|/2))
    split = abs(float(sim.forces.yaw_split[0])) if model == "3d" else 0.0
    assert sim.forces.thrust_n == pytest.approx(full * (1.0 - split / 2.0), rel=1e-9)
    climbed = float(sim.body_pos()[2]) - z0
    a = full / mass - GRAVITY_MPS2
    # the free rise 1/2 a t^2 with a = T/m - g: within 10 % (the unloading legs push a little
    # at first; the thrust tilts a little, and the 3D keeper's split takes a little of it)
    assert climbed == pytest.approx(0.5 * a * (sim.time - t0) ** 2, rel=0.10)
    run_for(s, clock, 1.0)
    assert float(sim.body_pos()[2]) - z0 > 1.0  # it climbs
    press(s, "7")
    assert s.thrust == "pilot" and sim.throttle_override is None
    assert sim.forces.throttle[0] == pytest.approx(sim.commanded_throttle[0])


def test_the_3d_climb_matches_the_planar_one_under_full_thrust():
    """Full thrust from the same start: the free-joint robot rises as the planar one does
    (the same thrust and weight; a symmetric start does not roll)."""
    heights = {}
    for model in ("planar", "3d"):
        s, clock = session("wall", model)
        press(s, "7")
        press(s, "7")
        run_for(s, clock, 0.8)
        heights[model] = float(s.sim.body_pos()[2])
        if model == "3d":
            assert abs(math.degrees(s.sim.roll)) < 2.0
    assert heights["3d"] == pytest.approx(heights["planar"], rel=0.05)


@pytest.mark.parametrize("model", ["planar", "3d"])
def test_pause_stops_the_clock_and_the_state(model):
    s, clock = session("wall", model)
    run_for(s, clock, 0.5)
    press(s, "Space")
    assert s.paused
    q, t = s.sim.data.qpos.copy(), s.sim.time
    run_for(s, clock, 1.0)
    assert s.sim.time == t
    np.testing.assert_array_equal(s.sim.data.qpos, q)
    press(s, "Space")
    run_for(s, clock, 0.2)
    assert s.sim.time > t


def test_reset_restores_the_start_pose_and_roll_of_the_free_joint():
    """Backspace after a flight: a new 3D simulation at step 0, in the start pose (keyframe,
    start x, and the mission's initial roll in the free joint's quaternion), with a new pilot
    (standing, no lift-off, a full charge) and the thrust override kept."""
    s, clock = session("wall", "3d", "start.roll_deg=3")
    first = s.sim
    roll0 = math.degrees(first.roll)
    assert roll0 == pytest.approx(3.0, abs=1e-6)
    press(s, "7")
    press(s, "7")  # full
    run_for(s, clock, 1.5)
    assert first.body_pos()[2] > 1.0 and first.time > 1.4
    press(s, "Backspace")
    sim = s.sim
    assert sim is not first and isinstance(sim, Simulation3D) and sim.step == 0
    q = start_qpos(sim)
    i = sim.index.qpos_quat
    np.testing.assert_allclose(sim.data.qpos[:i], q[:i], atol=1e-12)  # x, y, z
    np.testing.assert_allclose(sim.data.qpos[i + 4:], q[i + 4:], atol=1e-12)  # the legs
    roll, pitch, yaw = euler_from_quat(*sim.data.qpos[i:i + 4])
    r0, p0, y0 = euler_from_quat(*q[i:i + 4])
    assert math.degrees(roll - r0) == pytest.approx(3.0, abs=1e-9)
    assert (pitch, yaw) == pytest.approx((p0, y0), abs=1e-12)
    assert np.linalg.norm(sim.data.qpos[i:i + 4]) == pytest.approx(1.0)
    assert not sim.data.qvel.any()
    pilot = sim.mission.pilot
    assert pilot.liftoff_t is None and pilot.phase is Phase.STAND
    assert pilot.battery.used == sim.mission.spec.battery.used_fraction
    assert s.thrust == "full" and sim.throttle_override == 1.0


def test_phase_key_takes_the_3d_robot_off_now_and_it_flies():
    """8 on the 3D pond while it walks: take off here (the pilot halts, trims and lifts off
    standing, long before the planned point at 11.7 s), the roll keeper holding it level."""
    messages: list[str] = []
    s, clock = session("pond", "3d", messages=messages)
    run_for(s, clock, 1.0)
    press(s, "8")
    assert "phase:" in messages[-1]
    run_for(s, clock, 6.0)
    pilot = s.sim.mission.pilot
    assert pilot.liftoff_t is not None and pilot.liftoff_t < 4.0  # halt, trim, ramp: ~1.3 s
    assert s.sim.body_pos()[2] > 1.0
    assert abs(math.degrees(s.sim.roll)) < 10.0


def test_the_web_viewers_buttons_and_studios_controls_act_on_a_3d_session():
    """The web front end's sim side, without a browser: our buttons (RhexCommand) and Studio's
    pause, speed, reset and single step."""
    from mujoco.studio import messages as studio_messages
    from mujoco.studio import sim as studio_sim

    s, clock = session("wall", "3d")
    sim_side = RhexSim(s)

    class Handle:  # the viewer end of Studio's pipe: what our plugin tells the page
        def __init__(self):
            self.sent = []

        def send_to_viewer(self, message):
            self.sent.append(message)

    sim_side.handle = handle = Handle()
    sim_side.on_command(RhexCommand(action="thrust"))
    sim_side.on_command(RhexCommand(action="thrust"))
    assert s.thrust == "full" and (s.sim.forces.throttle == 1.0).all()
    t = s.sim.time
    sim_side.on_command(RhexCommand(action="step"))
    assert s.sim.time == pytest.approx(t + round(1 / 60 / s.sim.dt) * s.sim.dt)
    sim_side.on_command(RhexCommand(action="pause"))
    assert s.paused and handle.sent[-1].pause_state == studio_sim.PauseState.NORMAL_PAUSED
    sim_side.on_step_control(studio_messages.StepControlSnapshot(
        pause_state=studio_sim.PauseState.UNPAUSED, speed=50.0))
    assert not s.paused and s.speed == 0.5
    run_for(s, clock, 1.0)
    assert s.sim.time == pytest.approx(t + 1 / 60 + 0.5, abs=0.02)  # half speed
    assert s.sim.body_pos()[2] > 0.3
    sim_side.on_reset(studio_messages.ResetEvent())
    assert s.sim.step == 0 and isinstance(s.sim, Simulation3D)
    sim_side.on_single_step(studio_messages.SingleStepEvent())
    assert s.sim.step == round(1 / 60 / s.sim.dt)
    sim_side.on_command(RhexCommand(action="nothing we know"))  # ignored, not raised


def test_status_camera_and_arrows_on_the_3d_robot():
    """The status lines carry y, roll and yaw on the 3D robot (not on the planar one); the
    follow camera tracks the 3D torso; the thrust arrow starts at the thruster, along its axis,
    1 cm per newton."""
    s, clock = session("pond", "3d", "start.roll_deg=4")
    assert "(3d robot" in s.status()[0]
    line = s.status()[1]
    assert "roll +4 deg" in line and "y +0.00 m" in line and "yaw" in line
    planar, _ = session("pond", "planar")
    assert "roll" not in planar.status()[1] and "(planar robot" in planar.status()[0]
    press(s, "7")
    press(s, "7")
    run_for(s, clock, 0.2)
    sim = s.sim
    cam = mujoco.MjvCamera()
    assert follow_camera(cam, sim.model, sim.data)
    assert cam.trackbodyid == sim.index.torso
    ((site, thrust_n),) = s.thrust_arrows()
    assert thrust_n == pytest.approx(sim.mission.airframe.max_thrust_n)
    start, end = arrow_ends(sim.model, sim.data, site, thrust_n)
    sid = mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_SITE, site)
    np.testing.assert_allclose(start, sim.data.site_xpos[sid])
    assert np.linalg.norm(end - start) == pytest.approx(0.01 * thrust_n)


# -- reloading the 3D model ------------------------------------------------------------------

@pytest.fixture
def checkout(tmp_path):
    """A copy of assets/ and missions/ side by side, as in the checkout."""
    shutil.copytree(ASSETS_DIR, tmp_path / "assets")
    shutil.copytree(MISSIONS_DIR, tmp_path / "missions")
    return tmp_path


def save(path: Path, text: str) -> None:
    before = path.stat().st_mtime_ns
    path.write_text(text)
    if path.stat().st_mtime_ns == before:
        os.utime(path, ns=(before + 1_000_000, before + 1_000_000))


def test_an_edited_robot_xml_reloads_as_the_3d_model(checkout):
    """Saving assets/rhex.xml while the 3D wall runs: the new simulation is the free-joint robot
    again (with the edit, the ``--set`` value and the roll actuator's vanes), restarted from the
    keyframe; key 9 reloads on demand, and a broken edit keeps the running 3D model."""
    messages: list[str] = []
    toml = checkout / "missions" / "wall.toml"
    source = Source(mission=str(toml), overrides=(parse_set("pilot.cruise_speed_mps=1.1"),
                                                  Override("robot.model", "3d", "--model")))
    clock = Clock()
    s = Session(Reloader(source, on_message=messages.append, settle_s=0.0), clock=clock,
                on_message=messages.append)
    run_for(s, clock, 0.5)
    first = s.sim
    robot = checkout / "assets" / "rhex.xml"
    text = robot.read_text()
    save(robot, text.replace('mass="3.15"', 'mass="3.5"'))
    assert s.poll_files()
    sim = s.sim
    assert sim is not first and isinstance(sim, Simulation3D) and sim.step == 0
    free = mujoco.mj_name2id(sim.model, mujoco.mjtObj.mjOBJ_JOINT, FREE_JOINT)
    assert free >= 0 and sim.model.jnt_type[free] == mujoco.mjtJoint.mjJNT_FREE
    torso = sim.index.torso
    assert sim.model.body_mass[torso] > first.model.body_mass[torso] + 0.3  # the edit
    assert sim.mission.spec.pilot.cruise_speed_mps == 1.1  # the --set value kept
    assert sim.mission.extras["model"] == "3d" and "roll_keeper" in sim.mission.extras
    press(s, "9")
    assert s.sim is not sim and isinstance(s.sim, Simulation3D) and "reload" in messages[-1]
    good = s.sim
    save(robot, text.replace('name="hip_fl" class="hip"', 'name="hip_xx" class="hip"'))
    assert not s.poll_files() and s.sim is good
    assert "keeping the last good model" in messages[-1]
    run_for(s, clock, 0.3)
    assert good.time > 0.25  # the 3D model runs on


def test_reset_while_the_files_are_broken_starts_a_fresh_3d_robot(checkout):
    """Backspace while rhex.xml does not compile: the 3D robot built with the last good model
    (a new pilot and roll keeper, a full charge), not the flown one put back on its keyframe
    with stale controllers."""
    toml = checkout / "missions" / "pond.toml"
    source = Source(mission=str(toml), overrides=(Override("robot.model", "3d", "--model"),))
    clock = Clock()
    messages: list[str] = []
    s = Session(Reloader(source, on_message=messages.append, settle_s=0.0), clock=clock,
                on_message=messages.append)
    press(s, "8")  # take off now
    run_for(s, clock, 6.0)
    flown = s.sim
    assert flown.mission.pilot.liftoff_t is not None
    robot = checkout / "assets" / "rhex.xml"
    save(robot, robot.read_text().replace("<geom ", '<geom typo="1" ', 1))
    assert not s.poll_files()
    press(s, "Backspace")
    sim = s.sim
    assert sim is not flown and isinstance(sim, Simulation3D) and sim.step == 0
    np.testing.assert_allclose(sim.data.qpos, start_qpos(sim), atol=1e-12)
    assert sim.mission.pilot.liftoff_t is None and sim.mission.pilot.phase is Phase.WALK
    assert sim.mission.pilot.battery.used == sim.mission.spec.battery.used_fraction
    run_for(s, clock, 1.0)
    assert sim.body_pos()[0] > 0.3  # it walks again, toward the planned take-off
    # the spare is used once; another reset while still broken restarts the model in place
    press(s, "Backspace")
    assert s.sim is sim and sim.step == 0 and "controllers restarted" in messages[-1]
    np.testing.assert_allclose(sim.data.qpos, start_qpos(sim), atol=1e-12)
