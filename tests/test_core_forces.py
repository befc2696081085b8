"""Each added force against its formula, and the full model against analytic solutions."""

import math

import mujoco
import numpy as np
import pytest

from rhex_mj.errors import ModelError
from rhex_mj.physics import forces
from rhex_mj.physics.forces import ForceModel, Thruster, installed
from rhex_mj.control.gait import command_hip
from rhex_mj.missions.ground import free_leg_lap_s
from rhex_mj.physics.model import LEGS, load_model
from rhex_mj.paths import ROBOT_XML, SCENE_XML
from rhex_mj.physics.sim import Simulation

# Option 1 (Table 3.3): Turnigy 2836 with an HY 1047 propeller.
OPTION1_THRUST_N = 1.643 * 9.81
OPTION1_TORQUE_NM = 0.2843


@pytest.mark.parametrize("v", [-2.0, -0.8, -0.1, 0.0, 0.3, 0.8, 1.7])
def test_ground_resistance_is_thesis_eq_6(v):
    expected = math.copysign(0.15 * v * v, v) + 0.15 * v
    assert forces.ground_resistance_n(v) == pytest.approx(expected, abs=1e-15)


def test_ground_resistance_opposes_motion_and_is_odd():
    for v in (0.01, 0.5, 3.0):
        assert forces.ground_resistance_n(v) > 0
        assert forces.ground_resistance_n(-v) == -forces.ground_resistance_n(v)
    assert forces.ground_resistance_n(0.8) == pytest.approx(0.15 * 0.64 + 0.12)


@pytest.mark.parametrize("vz", [-30.0, -4.0, 0.0, 2.5, 12.0])
def test_vertical_drag_is_thesis_eq_23(vz):
    expected = -math.copysign(0.5 * 1.225 * vz * vz * 2.17 * 0.25 * 0.12, vz)
    assert forces.vertical_drag_n(vz) == pytest.approx(expected, abs=1e-15)


def test_reaction_torque_is_proportional_to_thrust():
    k = -OPTION1_TORQUE_NM / OPTION1_THRUST_N
    assert forces.reaction_torque_nm(OPTION1_THRUST_N, k) == pytest.approx(-OPTION1_TORQUE_NM)
    assert forces.reaction_torque_nm(0.5 * OPTION1_THRUST_N, k) == pytest.approx(-0.5 * OPTION1_TORQUE_NM)


def test_terminal_speed_formula():
    m = 3.3
    vt = forces.terminal_speed_mps(m)
    assert forces.vertical_drag_n(-vt) == pytest.approx(m * 9.81)  # drag balances weight
    assert vt == pytest.approx(math.sqrt(2 * m * 9.81 / (1.225 * 2.17 * 0.03)))


def test_thrust_and_torque_reach_the_right_dofs():
    """Thrust at the body centre along body z: generalized forces T(-sin p, cos p) on x, z; the
    reaction torque lands on the yaw hinge only."""
    m = load_model(ROBOT_XML)
    k = -OPTION1_TORQUE_NM / OPTION1_THRUST_N
    f = ForceModel(m, [Thruster("thruster", OPTION1_THRUST_N, k)])
    d = mujoco.MjData(m)
    pitch = math.radians(20)
    d.qpos[f.index.qpos_pitch] = pitch
    f.throttle[0] = 0.5
    with installed(f):
        mujoco.mj_forward(m, d)
    T = 0.5 * OPTION1_THRUST_N
    qf = d.qfrc_passive
    assert qf[f.index.dof_x] == pytest.approx(-T * math.sin(pitch), rel=1e-9)
    assert qf[f.index.dof_z] == pytest.approx(T * math.cos(pitch), rel=1e-9)
    assert qf[f.index.dof_pitch] == pytest.approx(0.0, abs=1e-12)
    assert qf[f.index.dof_yaw] == pytest.approx(-0.5 * OPTION1_TORQUE_NM, rel=1e-9)
    assert f.thrust_n == pytest.approx(T)


def test_resistance_only_in_contact():
    m = load_model(SCENE_XML)
    f = ForceModel(m)
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    d.qvel[f.index.dof_x] = 0.8
    with installed(f):
        mujoco.mj_forward(m, d)
        assert d.ncon > 0 and f.ground_contact
        assert d.qfrc_passive[f.index.dof_x] == pytest.approx(-forces.ground_resistance_n(0.8))
        d.qpos[f.index.qpos_z] = 0.5  # lifted clear of the floor
        mujoco.mj_forward(m, d)
        assert d.ncon == 0 and not f.ground_contact
        assert d.qfrc_passive[f.index.dof_x] == pytest.approx(0.0, abs=1e-12)


def test_callback_is_restored_and_does_not_leak_into_other_models():
    m = load_model(ROBOT_XML)
    other = load_model(ROBOT_XML)
    f = ForceModel(m)
    od = mujoco.MjData(other)
    od.qvel[f.index.dof_z] = -10.0
    sentinel_calls = []

    def sentinel(model, data):
        sentinel_calls.append(model)

    mujoco.set_mjcb_passive(sentinel)
    try:
        with installed(f):
            mujoco.mj_forward(other, od)  # another model stepped inside our block
            assert od.qfrc_passive[f.index.dof_z] == pytest.approx(0.0, abs=1e-12)
            assert sentinel_calls and sentinel_calls[-1] is other  # passed on, untouched
        assert mujoco.get_mjcb_passive() is sentinel
        with pytest.raises(RuntimeError):
            with installed(f):
                raise RuntimeError("boom")
        assert mujoco.get_mjcb_passive() is sentinel
    finally:
        mujoco.set_mjcb_passive(None)


def _hold_legs(sim, angle=0.0):
    for leg in range(len(LEGS)):
        command_hip(sim, leg, angle, 0.0)


def test_free_fall_reaches_terminal_speed():
    """Released in free air (the robot XML has no floor), thrust off: v -> sqrt(2 m g / (rho Cd A))."""
    m = load_model(ROBOT_XML)
    sim = Simulation(m)
    _hold_legs(sim)
    mass = float(m.body_subtreemass[sim.index.torso])
    vt = forces.terminal_speed_mps(mass)
    log = sim.run(15.0)
    vz = log["vz"]
    assert -vz[-1] == pytest.approx(vt, rel=0.01)
    # and the whole history follows v(t) = vt tanh(g t / vt)
    t = log["t"]
    expected = -vt * np.tanh(9.81 * t / vt)
    assert np.max(np.abs(vz - expected)) < 0.01 * vt


def test_single_rotor_yaw_reaches_45_degrees_in_analytic_time():
    """Option 1's rotor at rated torque spins the robot: theta = tau t^2 / (2 I), so 45 deg at
    t = sqrt(pi I / (2 tau)), I the compiled model's composite yaw inertia."""
    m = load_model(ROBOT_XML)
    k = -OPTION1_TORQUE_NM / OPTION1_THRUST_N
    f = ForceModel(m, [Thruster("thruster", OPTION1_THRUST_N, k)])
    sim = Simulation(m, forces=f)
    _hold_legs(sim)
    full = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, sim.data, full)
    inertia = full[sim.index.dof_yaw, sim.index.dof_yaw]
    expected = math.sqrt(math.pi * inertia / (2 * OPTION1_TORQUE_NM))
    f.throttle[0] = 1.0
    log = sim.run(1.0)
    yaw = np.abs(log["yaw_deg"])
    t45 = np.interp(45.0, yaw, log["t"])
    assert t45 == pytest.approx(expected, rel=0.02)
    assert t45 < 0.5  # the thesis: 45 deg in under half a second


def test_free_leg_laps_match_constant_torque_kinematics():
    lap_fast, inertia = free_leg_lap_s(0.005)
    lap_slow, _ = free_leg_lap_s(0.001)
    assert lap_fast == pytest.approx(math.sqrt(4 * math.pi * inertia / 0.005), rel=0.02)
    assert lap_slow == pytest.approx(math.sqrt(4 * math.pi * inertia / 0.001), rel=0.02)
    assert lap_slow / lap_fast == pytest.approx(math.sqrt(5), rel=0.02)  # thesis: 1 s vs 2 s


def test_centre_thruster_shortcut_equals_the_general_jacobian():
    """A thruster at the torso's origin skips mj_applyFT; both ways give the same forces."""
    m = load_model(ROBOT_XML)
    k = -OPTION1_TORQUE_NM / OPTION1_THRUST_N
    fast = ForceModel(m, [Thruster("thruster", OPTION1_THRUST_N, k)])
    general = ForceModel(m, [Thruster("thruster", OPTION1_THRUST_N, k)])
    general._at_origin = [False]
    assert fast._at_origin == [True]
    rng = np.random.default_rng(1)
    for _ in range(5):
        d = mujoco.MjData(m)
        d.qpos[:] = rng.uniform(-1.5, 1.5, m.nq)
        d.qvel[:] = rng.uniform(-3, 3, m.nv)
        out = []
        for f in (fast, general):
            f.throttle[0] = 0.7
            with installed(f):
                mujoco.mj_forward(m, d)
            out.append(d.qfrc_passive.copy())
        np.testing.assert_allclose(out[0], out[1], atol=1e-12)


def _passive(f, m, d):
    with installed(f):
        mujoco.mj_forward(m, d)
    return d.qfrc_passive.copy()


def test_several_thrusters_add_up_whichever_way_they_are_applied():
    """Two units on the centre site (the loop over thrusters, not the one-thruster path), each
    at its own throttle, give the forces of the sum of their thrusts and torques; the same two
    through mj_applyFT give the same; the thrust read back is the sum."""
    m = load_model(ROBOT_XML)
    k = -OPTION1_TORQUE_NM / OPTION1_THRUST_N
    pair = [Thruster("thruster", OPTION1_THRUST_N, k),
            Thruster("thruster", 0.5 * OPTION1_THRUST_N, -k)]
    fast, general = ForceModel(m, pair), ForceModel(m, pair)
    general._at_origin = [False, False]
    rng = np.random.default_rng(2)
    d = mujoco.MjData(m)
    d.qpos[:] = rng.uniform(-1.5, 1.5, m.nq)
    d.qvel[:] = rng.uniform(-3, 3, m.nv)
    out = []
    for f in (fast, general):
        f.throttle[:] = (0.6, 1.4)  # the second saturates at full thrust
        out.append(_passive(f, m, d))
    np.testing.assert_allclose(out[0], out[1], atol=1e-12)
    thrust = 0.6 * OPTION1_THRUST_N + 1.0 * 0.5 * OPTION1_THRUST_N
    torque = k * 0.6 * OPTION1_THRUST_N - k * 0.5 * OPTION1_THRUST_N
    one = ForceModel(m, [Thruster("thruster", thrust, torque / thrust)])
    one.throttle[0] = 1.0
    np.testing.assert_allclose(_passive(one, m, d), out[0], atol=1e-12)
    assert fast.thrust_n == pytest.approx(thrust, rel=1e-12)


def test_a_new_throttle_array_and_a_thrust_scale_take_effect_in_the_next_step():
    """The step function reads the throttle and the thrusts as they are now: a replaced
    ``throttle`` array and ``set_thrust_scale`` apply from the next step, inside a ``with``
    block that was entered before."""
    m = load_model(ROBOT_XML)
    f = ForceModel(m, [Thruster("thruster", OPTION1_THRUST_N)])
    d = mujoco.MjData(m)
    with installed(f):
        mujoco.mj_forward(m, d)
        assert f.thrust_n == 0.0
        f.throttle = np.array([0.25])
        mujoco.mj_forward(m, d)
        assert f.thrust_n == pytest.approx(0.25 * OPTION1_THRUST_N, rel=1e-12)
        f.set_thrust_scale(0.5)
        mujoco.mj_forward(m, d)
        assert f.thrust_n == pytest.approx(0.125 * OPTION1_THRUST_N, rel=1e-12)
        assert d.qfrc_passive[f.index.dof_z] == pytest.approx(
            0.125 * OPTION1_THRUST_N + forces.vertical_drag_n(d.qvel[f.index.dof_z]), rel=1e-12)


def test_a_second_data_of_the_same_model_gets_its_own_forces():
    """One ForceModel stepping two MjData of its model in turn: each step's forces come from
    the data being stepped (its own velocity's drag), not from the one bound before."""
    m = load_model(ROBOT_XML)
    f = ForceModel(m)
    first, second = mujoco.MjData(m), mujoco.MjData(m)
    first.qvel[f.index.dof_z], second.qvel[f.index.dof_z] = -1.0, -3.0
    with installed(f):
        for d, vz in ((first, -1.0), (second, -3.0), (first, -1.0)):
            mujoco.mj_forward(m, d)
            drag = forces.vertical_drag_n(vz)
            assert d.qfrc_passive[f.index.dof_z] == pytest.approx(drag, rel=1e-12)


# -- the contra-rotating pair's split (the 3D robot's law, on the planar yaw hinge) -----------

K_PAIR = OPTION1_TORQUE_NM / OPTION1_THRUST_N  # tau_rated / T_rated of each rotor


@pytest.mark.parametrize("u, s", [(0.5, 0.3), (0.5, -0.3), (0.7, 0.6), (0.7, -1.0), (1.0, 0.2)])
def test_a_split_pair_gives_k_times_the_rotor_difference_on_the_yaw_hinge(u, s):
    """Upper rotor u(1+s)T/2, lower u(1-s)T/2, each at most T/2: thrust their sum along the
    body z (T(-sin p, cos p) on x, z) and a yaw torque k(T_upper - T_lower) about the body z,
    which on the planar root is the yaw hinge (no part about the pitch axis); the same through
    the general Jacobian path and through the loop over thrusters."""
    m = load_model(ROBOT_XML)
    T = OPTION1_THRUST_N
    upper = min(u * (1 + s), 1.0) * T / 2
    lower = min(u * (1 - s), 1.0) * T / 2
    pitch = math.radians(25)
    results = []
    for path in ("lone", "general", "loop"):
        thrusters = [Thruster("thruster", T, 0.0)]
        pairs = [K_PAIR]
        if path == "loop":  # a second, idle unit: the loop over thrusters, not the one path
            thrusters, pairs = thrusters + [Thruster("thruster", T, 0.0)], pairs + [0.0]
        f = ForceModel(m, thrusters, yaw_pairs=pairs)
        if path == "general":
            f._at_origin = [False]
        d = mujoco.MjData(m)
        d.qpos[f.index.qpos_pitch] = pitch
        d.qpos[f.index.qpos_yaw] = 0.4
        f.throttle[0] = u
        f.yaw_split[0] = s
        qf = _passive(f, m, d)
        assert qf[f.index.dof_x] == pytest.approx(-(upper + lower) * math.sin(pitch), rel=1e-9)
        assert qf[f.index.dof_z] == pytest.approx((upper + lower) * math.cos(pitch), rel=1e-9)
        assert qf[f.index.dof_pitch] == pytest.approx(0.0, abs=1e-12)
        assert qf[f.index.dof_yaw] == pytest.approx(K_PAIR * (upper - lower), rel=1e-9)
        assert f.thrust_n == pytest.approx(upper + lower, rel=1e-12)
        results.append(qf)
    np.testing.assert_allclose(results[0], results[1], atol=1e-12)
    np.testing.assert_allclose(results[0], results[2], atol=1e-12)


def test_a_split_costs_thrust_only_where_a_rotor_reaches_its_cap():
    T = OPTION1_THRUST_N
    assert forces.split_thrust_n(0.4, T, K_PAIR, 0.5) == pytest.approx((0.4 * T, K_PAIR * 0.4 * T / 2))
    thrust, torque = forces.split_thrust_n(0.8, T, K_PAIR, 0.5)  # upper at its cap: 1.2 -> 1
    assert thrust == pytest.approx((1.0 + 0.4) * T / 2)
    assert torque == pytest.approx(K_PAIR * (1.0 - 0.4) * T / 2)
    assert forces.split_thrust_n(0.8, T, 0.0, 0.5) == (0.8 * T, 0.0)  # not a pair: no split


def test_split_zero_or_no_pair_keeps_the_forces_bit_for_bit():
    """A pair with split 0, and a split on a thruster that is not a pair, give exactly the
    forces of the model without the pair (the pond, wall and ground never split)."""
    m = load_model(ROBOT_XML)
    k = -OPTION1_TORQUE_NM / OPTION1_THRUST_N
    rng = np.random.default_rng(3)
    d = mujoco.MjData(m)
    d.qpos[:] = rng.uniform(-1.5, 1.5, m.nq)
    d.qvel[:] = rng.uniform(-3, 3, m.nv)
    plain = ForceModel(m, [Thruster("thruster", OPTION1_THRUST_N, k)])
    paired = ForceModel(m, [Thruster("thruster", OPTION1_THRUST_N, k)], yaw_pairs=[K_PAIR])
    unpaired = ForceModel(m, [Thruster("thruster", OPTION1_THRUST_N, k)])
    unpaired.yaw_split[0] = 0.7
    out = []
    for f in (plain, paired, unpaired):
        f.throttle[0] = 0.6
        out.append(_passive(f, m, d))
    assert out[0].tobytes() == out[1].tobytes() == out[2].tobytes()


def test_yaw_pairs_must_be_one_non_negative_k_per_thruster():
    m = load_model(ROBOT_XML)
    with pytest.raises(ModelError, match="yaw_pairs"):
        ForceModel(m, [Thruster("thruster", OPTION1_THRUST_N)], yaw_pairs=[K_PAIR, K_PAIR])
    with pytest.raises(ModelError, match="yaw_pairs"):
        ForceModel(m, [Thruster("thruster", OPTION1_THRUST_N)], yaw_pairs=[-1.0])
