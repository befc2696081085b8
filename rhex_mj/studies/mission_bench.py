"""Speed of a mission: our loop against MuJoCo's native stepping of the same model.

``bench_mission(name, model=...)`` runs the whole headless mission (forces in the passive
callback, controllers, logging, health checks), records its controls and the generalized force
our callback added at every step, then replays them through ``mujoco.rollout`` with no callback
(native stepping, no Python per step) and reports both speeds, their ratio (the median of
``repeat`` alternating pairs: a noisy neighbour slows both of a pair alike) and the real-time
factor, for the planar model or the 3D one (``robot.model = "3d"``). Targets: ratio >= 0.7 and
>= 50x real time. Beside the wall-clock ratio it gives the same ratio in CPU time
(``time.process_time``: the time this process ran, which a neighbour that takes the core for
a while does not add to one side of a pair only), the steadier figure on a shared machine. ``python -m rhex_mj.bench`` (the command) prints one line a mission.

What each side's time holds: ours is ``run_mission`` whole, so it includes reading the mission's
TOML and building the mission (the world's XML parsed and compiled, for a 3D mission the planar
model too, for the pilot's airframe: about 10 ms 3D, 5 ms planar on an idle core) as well as
the judge's summary; native is ``rollout`` alone on the model already compiled (its compile and
``MjData`` are not timed). The row says so.

The open-loop replay repeats the run closely but not exactly (the controllers also re-anchor
the hip set-angles): the row says how far it strayed (the body's x at the end, both ways).
"""


from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from typing import Any

import mujoco
import numpy as np
from mujoco import rollout

from rhex_mj.errors import RhexError
from rhex_mj.missions.registry import build_mission, run_mission
from rhex_mj.missions.spec import MissionSpec, declared_keys

INPUTS = mujoco.mjtState.mjSTATE_CTRL.value | mujoco.mjtState.mjSTATE_QFRC_APPLIED.value
"""What the native replay is fed each step: the controls and our forces as ``qfrc_applied``."""
MODELS = ("planar", "3d")


class _Recording:
    """Wraps a controller: applies each of its commands and keeps the step and ``ctrl``."""

    def __init__(self, controller, events: list):
        self.controller, self.events = controller, events

    def next_event(self, step):
        return self.controller.next_event(step)

    def update(self, sim, step):
        command = self.controller.update(sim, step)
        if command is not None:
            sim.apply(command)
        self.events.append((step, sim.data.ctrl.copy()))


def _tape_forces(forces, nstep: int, nv: int) -> None:
    """Make ``forces`` (any force-model object) also keep the generalized force it adds at each
    step, in ``forces.tape``: its class is swapped for a subclass of its own class."""
    base = type(forces)

    def __call__(self, m, d):
        if m is not self.model:
            return base.__call__(self, m, d)
        before = d.qfrc_passive.copy()
        base.__call__(self, m, d)
        step = round(d.time / m.opt.timestep)
        if step < len(self.tape):
            self.tape[step] = d.qfrc_passive - before

    forces.__class__ = type(f"Taped{base.__name__}", (base,), {"__call__": __call__})
    forces.tape = np.zeros((nstep, nv))


def recorded_controls(name: str, nstep: int, overrides: Mapping[str, Any]):
    """The mission's model, initial full state, per-step inputs (``ctrl`` and our forces as
    ``qfrc_applied``) and log, from one untimed run of ``nstep`` steps."""
    sim = build_mission(name, dict(overrides))
    kind = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.empty(mujoco.mj_stateSize(sim.model, kind))
    mujoco.mj_getState(sim.model, sim.data, state, kind)
    first_ctrl = sim.data.ctrl.copy()
    events: list[tuple[int, np.ndarray]] = []
    sim.controllers = [_Recording(c, events) for c in sim.controllers]
    _tape_forces(sim.forces, nstep, sim.model.nv)
    sim.advance(nstep)
    sim.sample()
    log = sim.log()
    ctrl = np.empty((nstep, sim.model.nu))
    ctrl[:] = first_ctrl
    for step, values in events:
        if step < nstep:
            ctrl[step:] = values
    return sim.model, state, np.hstack([ctrl, sim.forces.tape]), log


def bench_mission(name: str, seconds: float | None = None, repeat: int = 3, *,
                  model: str = "planar", overrides: Mapping[str, Any] | None = None) -> dict:
    """Our mission loop against native stepping: steps/s both ways, ratio, real-time factor.

    ``seconds`` caps the mission (default: as long as it runs by itself: the ground walk its
    30 s, a flight until its job is done); ``overrides`` are added to ``robot.model`` (left out
    for a mission without that key, the course: it has the planar model only)."""
    overrides = {**_model_override(name, model), **(overrides or {})}
    summary, _, _ = run_mission(name, overrides, seconds=seconds)  # untimed: how many steps
    mjmodel, state, inputs, log = recorded_controls(name, summary["steps"], overrides)
    seconds = summary["steps"] * float(mjmodel.opt.timestep)
    data = mujoco.MjData(mjmodel)
    ours, native, ratios, ratios_cpu = [], [], [], []
    states = None
    clock, cpu = time.perf_counter, time.process_time
    for _ in range(repeat):
        t0, c0 = clock(), cpu()
        summary, _, _ = run_mission(name, overrides, seconds=seconds)
        ours.append(clock() - t0)
        ours_cpu = cpu() - c0
        previous = mujoco.get_mjcb_passive()
        mujoco.set_mjcb_passive(None)  # native means native: no Python in the step
        try:
            t0, c0 = clock(), cpu()
            states, _ = rollout.rollout(mjmodel, data, state[None], inputs[None], control_spec=INPUTS)
            native.append(clock() - t0)
            native_cpu = cpu() - c0
        finally:
            mujoco.set_mjcb_passive(previous)
        ratios.append((summary["steps"] / ours[-1]) / (len(inputs) / native[-1]))
        ratios_cpu.append((summary["steps"] / ours_cpu) / (len(inputs) / native_cpu))
    steps = summary["steps"]
    ours_best, native_best = min(ours), min(native)
    return {
        "mission": name, "model": model, "sim_seconds": seconds, "steps": steps,
        "success": summary["success"],
        "ours_wall_s": ours_best, "ours_steps_per_s": steps / ours_best,
        "ours_us_per_step": 1e6 * ours_best / steps,
        "native_wall_s": native_best, "native_steps_per_s": len(inputs) / native_best,
        "native_us_per_step": 1e6 * native_best / len(inputs),
        "ratio_ours_to_native": float(np.median(ratios)), "ratios": ratios,
        "ratio_cpu_ours_to_native": float(np.median(ratios_cpu)), "ratios_cpu": ratios_cpu,
        "realtime_factor": seconds / ours_best,
        "replay_final_x_m": replay_x(mjmodel, states[0, -1]),
        "mission_final_x_m": float(log["x"][-1]),
    }


def _model_override(name: str, model: str) -> dict:
    """``{"robot.model": model}``, or {} for a planar run of a mission kind without that key."""
    kind = MissionSpec.load(name).kind
    if "robot.model" in {k.dotted for k in declared_keys(kind)}:
        return {"robot.model": model}
    if model != "planar":
        raise RhexError(f"the {kind} mission has no robot.model: it runs the planar model only")
    return {}


def replay_x(model: mujoco.MjModel, state: np.ndarray) -> float:
    """The body centre's world x in a rollout's full-physics state (time first, then qpos): the
    planar root's ``root_x`` slide plus the torso's offset, or the 3D free joint's x."""
    joint = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "root_x")
    if joint >= 0:
        return float(state[1 + model.jnt_qposadr[joint]] + model.body_pos[1][0])
    return float(state[1 + model.jnt_qposadr[0]])  # the free joint comes first


def format_row(r: dict) -> str:
    return (f"{r['mission']:6s} {r['model']:6s} {r['sim_seconds']:5.1f} s sim  ours (build "
            f"included) {r['ours_us_per_step']:5.1f} us/step ({r['realtime_factor']:5.0f}x real "
            f"time)  native (compile not timed) {r['native_us_per_step']:5.1f} us/step  ratio "
            f"{r['ratio_ours_to_native']:.2f} (median; CPU time {r['ratio_cpu_ours_to_native']:.2f})"
            f"  (replay ended at x = "
            f"{r['replay_final_x_m']:.1f} m, the mission at "
            f"{r['mission_final_x_m']:.1f} m)")

