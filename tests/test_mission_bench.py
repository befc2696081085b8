"""studies.mission_bench: the 3D missions' recorded inputs replay natively, and the taping is neutral."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from mujoco import rollout

from rhex_mj.missions.registry import build_mission
from rhex_mj.studies import mission_bench as bench

MODEL_3D = {"robot.model": "3d"}


def test_taping_the_3d_forces_changes_nothing_and_keeps_what_they_added():
    plain = build_mission("wall", MODEL_3D)
    taped = build_mission("wall", MODEL_3D)
    steps = round(3.0 / plain.dt)  # past take-off: thrust on
    bench._tape_forces(taped.forces, steps, taped.model.nv)
    assert isinstance(taped.forces, type(plain.forces))  # a subclass of ForceModel3D
    plain.advance(steps)
    taped.advance(steps)
    assert np.array_equal(plain.data.qpos, taped.data.qpos)
    vertical = taped.forces.tape[-1][2]  # the free joint's z: thrust and drag, N
    assert vertical == pytest.approx(taped.forces.thrust_n + taped.forces.drag_n, rel=0.05)


def test_the_native_replay_of_a_3d_take_off_follows_the_mission():
    steps = 3000  # 3 s: stand, settle, take off
    model, state, inputs, log = bench.recorded_controls("wall", steps, MODEL_3D)
    assert inputs.shape == (steps, model.nu + model.nv)
    previous = mujoco.get_mjcb_passive()
    mujoco.set_mjcb_passive(None)
    try:
        states, _ = rollout.rollout(model, mujoco.MjData(model), state[None], inputs[None],
                                    control_spec=bench.INPUTS)
    finally:
        mujoco.set_mjcb_passive(previous)
    z = states[0, -1, 1 + model.jnt_qposadr[0] + 2]
    assert z == pytest.approx(float(log["z"][-1]), abs=0.02)
    assert z > float(log["z"][0]) + 0.5  # it did take off, natively too


def test_bench_mission_3d_reports_both_speeds():
    row = bench.bench_mission("wall", seconds=1.0, repeat=1, model="3d")
    assert row["model"] == "3d" and row["steps"] == 1000
    assert row["ratio_ours_to_native"] == pytest.approx(
        row["ours_steps_per_s"] / row["native_steps_per_s"], rel=1e-9)
    # the same ratio in CPU time, one per pair, and its median reported
    assert len(row["ratios_cpu"]) == 1 and row["ratio_cpu_ours_to_native"] == row["ratios_cpu"][0]
    assert row["realtime_factor"] == pytest.approx(1.0 / row["ours_wall_s"], rel=1e-6)
