"""The planar robot's yaw keeper (issue 12): the contra-rotating pair's split stops a yaw spin
in a hover. (A course-level regression test stood here: dev seed 85 at 0.6 turned away in the air
without the keeper. After the planner's later changes neither it nor dev 0.6/87, 88, 1.0/65, 110,
nor any of dev 60-79 at 0.6 and 1.0 turns away in the air without it, so no course shows the
keeper's effect today; the hover test does.)"""

from __future__ import annotations

import math

import pytest

from rhex_mj.control.yaw_keeper import YawKeeper
from rhex_mj.physics.forces import GRAVITY_MPS2, ForceModel, Thruster
from rhex_mj.physics.model import RobotIndex, load_model, robot_mass
from rhex_mj.paths import ROBOT_XML
from rhex_mj.physics.sim import Command, Simulation

K_PAIR = 0.2843 / (1.643 * 9.81)  # tau_rated / T_rated of one rotor (option 1, Table 3.3)
SPIN_RADPS = math.radians(40.0)  # what an uneven take-off leaves (15-50 deg/s)


class Hover:
    """Throttle 0.5 of a unit rated at twice the robot's weight: thrust = weight, from the start."""

    def __init__(self):
        self.done = False

    def next_event(self, step):
        return None if self.done else step

    def update(self, sim, step):
        self.done = True
        return Command(throttle=0.5)


def _hovering(with_keeper: bool) -> tuple[Simulation, YawKeeper | None]:
    """The bare robot 3 m up (no ground within reach of the run), in a hover, spinning; its
    pitch held level by a stiff spring on the pitch hinge (a test stand's gimbal: nothing here
    controls pitch, and only the yaw is in question)."""
    m = load_model(ROBOT_XML)
    m.opt.gravity[:] = (0.0, 0.0, -GRAVITY_MPS2)
    pitch_joint = m.dof_jntid[RobotIndex.of(m).dof_pitch]
    m.jnt_stiffness[pitch_joint] = 500.0  # N m/rad, about level (qpos_spring 0)
    m.dof_damping[RobotIndex.of(m).dof_pitch] = 20.0
    weight = robot_mass(m) * GRAVITY_MPS2
    forces = ForceModel(m, [Thruster("thruster", 2.0 * weight, 0.0)], yaw_pairs=[K_PAIR])
    sim = Simulation(m, forces, keyframe=None, start_dz_m=3.0)
    sim.data.qvel[sim.index.dof_yaw] = SPIN_RADPS
    keeper = YawKeeper(sim, K_PAIR) if with_keeper else None
    sim.controllers = [Hover()] + ([keeper] if keeper else [])
    return sim, keeper


def test_the_keeper_stops_a_yaw_spin_in_a_hover_and_without_it_the_spin_goes_on():
    """PD at w = 4 rad/s, damping zeta = 0.8, from yaw 0 at rate r0: the heading peaks at
    (r0 / w_d) exp(-zeta w t_p) sin(w_d t_p), w_d = w sqrt(1 - zeta^2), t_p = atan(w_d /
    (zeta w)) / w_d (4.24 deg for 40 deg/s), and the spin is gone (under 1 deg/s) by 2 s, the
    heading back within 1 deg; with no keeper nothing aloft stops it (the pair's torques
    cancel): 40 deg/s still, 80 deg turned."""
    out = {}
    for with_keeper in (False, True):
        sim, keeper = _hovering(with_keeper)
        log = sim.run(2.0)
        assert not sim.in_contact() and abs(log["z"][-1] - log["z"][0]) < 0.05  # hovering
        rate = math.degrees(sim.data.qvel[sim.index.dof_yaw])
        out[with_keeper] = (rate, log["yaw_deg"])
    rate_free, yaw_free = out[False]
    rate_kept, yaw_kept = out[True]
    assert rate_free == pytest.approx(40.0, abs=1.0)
    assert yaw_free[-1] == pytest.approx(80.0, abs=2.0)
    w, zeta = 4.0, 0.8
    wd = w * math.sqrt(1 - zeta * zeta)
    tp = math.atan(wd / (zeta * w)) / wd
    peak = 40.0 / wd * math.exp(-zeta * w * tp) * math.sin(wd * tp)
    assert max(yaw_kept) == pytest.approx(peak, abs=0.4)  # legs and sampling: a little more
    assert abs(rate_kept) < 1.0
    assert abs(yaw_kept[-1]) < 1.0


def test_the_split_is_the_pd_torque_over_k_t_within_its_limit():
    """One event in the air: s = I_z (w^2 e - 2 zeta w r) / (k T), clipped to +/- max_split."""
    sim, _ = _hovering(False)
    sim.run(0.05)  # thrust on, aloft
    for max_split in (1.0, 0.1):
        keeper = YawKeeper(sim, K_PAIR, heading=1.0, max_split=max_split)
        command = keeper.update(sim, sim.step)
        e = math.remainder(1.0 - sim.yaw, 2 * math.pi)
        r = sim.data.qvel[sim.index.dof_yaw]
        want = keeper.inertia * (16.0 * e - 2 * 0.8 * 4.0 * r) / (K_PAIR * sim.forces.thrust_n)
        assert command.yaw_split == pytest.approx(max(-max_split, min(max_split, want)))
    assert abs(want) > 0.1  # the second keeper's limit did bite


def test_the_keeper_leaves_the_split_even_with_no_thrust():
    sim, _ = _hovering(False)
    keeper = YawKeeper(sim, K_PAIR)
    assert keeper.update(sim, sim.step) is None  # no thrust yet: nothing to command
    keeper.split = 0.4  # as after a flight
    assert keeper.update(sim, sim.step).yaw_split == 0.0
