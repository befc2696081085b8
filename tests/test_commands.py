"""Controllers return commands, the simulation applies them, and reads the robot by name.

- what the pilot returns at each event is what is in MuJoCo's data before the next step, and the
  throttle changes at no other time (nothing else writes it);
- a wrapper that drops ``update``'s return value (the viewer's guard does) still has the
  command applied, once;
- the viewer's thrust override wins over the commands and gives back what they last asked for;
- the contact accessors read the XML's ``contact_*`` sensors and agree with MuJoCo's contacts;
- a NaN or an infinity in the state stops the run.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from rhex_mj.control.pilot import Command, Phase, Pilot
from rhex_mj.errors import DivergenceError
from rhex_mj.missions.registry import build_mission
from rhex_mj.physics.model import LEGS, load_model
from rhex_mj.paths import SCENE_XML
from rhex_mj.physics.sim import Simulation


class _Spy:
    """Passes the pilot's events through and keeps what it returned."""

    def __init__(self, inner, drop: bool = False):
        self.inner, self.drop, self.returned = inner, drop, []

    def next_event(self, step):
        return self.inner.next_event(step)

    def update(self, sim, step):
        command = self.inner.update(sim, step)
        if command is not None:
            self.returned.append((step, command))
        return None if self.drop else command

    def __getattr__(self, name):  # command, command_step ...: the pilot's
        return getattr(self.inner, name)


def _fly(name: str, seconds: float, drop: bool = False):
    """Step mission ``name`` one physics step at a time through the spy; per step: the data
    the step started from (throttle, hip set-angles and set-speeds)."""
    sim = build_mission(name)
    pilot = sim.mission.pilot
    spy = _Spy(pilot, drop)
    sim.controllers = [spy if c is pilot else c for c in sim.controllers]
    applied = []
    real_apply = sim.apply

    def apply(command):
        real_apply(command)
        applied.append((sim.step, command))
        for leg, (angle, speed) in command.hips.items():  # the servo's state now holds it
            assert d.act[idx.hip_act_state[leg]] == angle
            assert d.ctrl[idx.hip_pos_act[leg]] == speed == d.ctrl[idx.hip_vel_act[leg]]
        if command.throttle is not None:
            assert (sim.forces.throttle == command.throttle).all()

    sim.apply = apply
    idx, d = sim.index, sim.data
    seen = []
    for _ in range(round(seconds / sim.dt)):
        step = sim.step
        sim.advance(1)
        # act was integrated by the step; ctrl and the throttle are as the step found them
        seen.append((step, sim.forces.throttle.copy(), d.ctrl[idx.hip_pos_act].copy(),
                     d.ctrl[idx.hip_vel_act].copy()))
    return sim, spy, applied, seen


def test_what_the_pilot_returns_is_what_the_simulation_applies():
    sim, spy, applied, seen = _fly("wall", 4.0)
    pilot = spy.inner
    assert pilot.phase in (Phase.CLIMB, Phase.CRUISE)  # it flew: throttle, flight legs
    assert [s for s, _ in applied] == [s for s, _ in spy.returned]  # each command once, at once
    assert all(a is r for (_, a), (_, r) in zip(applied, spy.returned))
    commands = dict(spy.returned)
    throttle = np.zeros(len(sim.forces.thrusters))
    speeds = [None] * len(LEGS)
    for step, thr, pos_speed, vel_speed in seen:
        command = commands.get(step)
        if command is not None:
            if command.throttle is not None:
                throttle[:] = command.throttle
            for leg, (_, speed) in command.hips.items():
                speeds[leg] = speed
        assert np.array_equal(thr, throttle), f"the throttle changed at step {step} with no command"
        for leg, speed in enumerate(speeds):
            if speed is not None:
                assert pos_speed[leg] == speed and vel_speed[leg] == speed
    assert throttle.max() > 0.5  # the flight's throttle came through commands only
    assert sum(1 for _, c in spy.returned if len(c.hips) == 6) > 10  # and the legs' patterns


def test_a_wrapper_that_drops_the_return_value_still_has_the_command_applied_once():
    _, spy_kept, applied_kept, seen_kept = _fly("wall", 3.0)
    _, spy_dropped, applied_dropped, seen_dropped = _fly("wall", 3.0, drop=True)
    assert [s for s, _ in applied_dropped] == [s for s, _ in spy_dropped.returned]
    assert len(applied_dropped) == len(applied_kept)
    for (s1, t1, p1, v1), (s2, t2, p2, v2) in zip(seen_kept, seen_dropped):
        assert s1 == s2 and np.array_equal(t1, t2) and np.array_equal(p1, p2) and np.array_equal(v1, v2)


def test_the_thrust_override_wins_and_gives_back_what_was_commanded():
    sim = build_mission("wall")
    sim.advance(round(3.0 / sim.dt))  # flying
    asked = sim.commanded_throttle.copy()
    assert asked.max() > 0.3 and np.array_equal(sim.forces.throttle, asked)
    sim.override_throttle(0.0)
    sim.advance(20)  # the pilot commands at every event meanwhile
    assert not sim.forces.throttle.any() and sim.forces.thrust_n == 0.0
    assert sim.commanded_throttle.max() > 0.3  # still heard
    sim.override_throttle(None)
    assert np.array_equal(sim.forces.throttle, sim.commanded_throttle)


def test_contact_accessors_read_the_sensors_and_agree_with_mujoco():
    sim = Simulation(load_model(SCENE_XML))  # the robot on the floor, standing on its six toes
    sim.advance(50)
    assert sim.legs_in_contact() == [True] * 6
    assert sim.in_contact() and not sim.body_in_contact()
    # the sensors, read by name, say it too
    d = sim.data
    for leg in LEGS:
        assert d.sensor(f"contact_{leg}").data[0] > 0
    # lifted clear: nothing touches, by sensor or by contact list
    sim.data.qpos[sim.index.qpos_z] += 0.5
    sim.data.qvel[:] = 0
    sim.advance(1)
    assert d.ncon == 0
    assert sim.legs_in_contact() == [False] * 6 and not sim.in_contact()


def test_named_state_accessors_match_the_body():
    sim = build_mission("pond")
    sim.advance(round(1.0 / sim.dt))  # walking
    mujoco.mj_forward(sim.model, sim.data)  # xpos of the present state
    pos = sim.data.xpos[sim.index.torso]
    assert sim.body_x() == pytest.approx(pos[0], abs=1e-12)
    assert sim.body_height() == pytest.approx(pos[2], abs=1e-12)
    vx, vz = sim.body_velocity()
    assert vx == sim.data.qvel[sim.index.dof_x] and vz == sim.data.qvel[sim.index.dof_z]
    assert sim.hip_set_angles() == list(sim.data.act[sim.index.hip_act_state])
    assert isinstance(Command(throttle=0.5), Command) and isinstance(sim.mission.pilot, Pilot)


def test_a_nan_or_infinity_in_the_state_stops_the_run():
    sim = Simulation(load_model(SCENE_XML))
    sim.check_health()  # a fresh state is healthy
    for array, value in ((sim.data.qvel, np.nan), (sim.data.qpos, np.inf), (sim.data.qvel, -np.inf)):
        saved = array.copy()
        array[-1] = value
        with pytest.raises(DivergenceError, match="NaN in the state"):
            sim.check_health()
        array[:] = saved
    sim.check_health()
