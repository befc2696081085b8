"""Speed of the 3D missions: our loop against MuJoCo's native stepping of the same 3D model.

``bench_mission_3d(name)`` does for a mission run with ``robot.model = "3d"`` what
``rhex_mj.bench.bench_mission`` does for the planar one: it runs the whole headless mission
(forces in the passive callback, pilot, logging, health checks), records its controls and the
generalized force our callback added at every step, then replays them through
``mujoco.rollout`` with no callback (native stepping, no Python per step) and reports both
speeds, their ratio (the median of ``repeat`` alternating pairs) and the real-time factor.
Targets (issue 11): ratio >= 0.7 and >= 50x real time.

It is a layer module beside ``rhex_mj/bench.py`` (which is the command): the taping here works
on any force model class (``ForceModel3D`` included), where the planar bench swaps the class for
a planar-only subclass. ``python -m rhex_mj.studies.bench3d [MISSION ...] [--repeat N]``
prints one line a mission.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Mapping, Sequence
from typing import Any

import mujoco
import numpy as np
from mujoco import rollout

from rhex_mj.errors import ArgumentParser, RhexError, positive_float, positive_int, run_cli
from rhex_mj.missions.registry import build_mission, run_mission

INPUTS = mujoco.mjtState.mjSTATE_CTRL.value | mujoco.mjtState.mjSTATE_QFRC_APPLIED.value
"""What the native replay is fed each step: the controls and our forces as ``qfrc_applied``."""
MODEL_3D = {"robot.model": "3d"}
MISSIONS_3D = ("ground", "wall", "pond")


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


def bench_mission_3d(name: str, seconds: float | None = None, repeat: int = 3,
                     overrides: Mapping[str, Any] | None = None) -> dict:
    """Our 3D mission loop against native stepping: steps/s both ways, ratio, real-time factor.

    ``overrides`` are added to ``robot.model = "3d"``; ``seconds`` caps the mission (default:
    as long as it runs by itself)."""
    overrides = {**MODEL_3D, **(overrides or {})}
    summary, _, _ = run_mission(name, overrides, seconds=seconds)  # untimed: how many steps
    model, state, inputs, log = recorded_controls(name, summary["steps"], overrides)
    seconds = summary["steps"] * float(model.opt.timestep)
    data = mujoco.MjData(model)
    ours, native, ratios = [], [], []
    states = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        summary, _, _ = run_mission(name, overrides, seconds=seconds)
        ours.append(time.perf_counter() - t0)
        previous = mujoco.get_mjcb_passive()
        mujoco.set_mjcb_passive(None)  # native means native: no Python in the step
        try:
            t0 = time.perf_counter()
            states, _ = rollout.rollout(model, data, state[None], inputs[None], control_spec=INPUTS)
            native.append(time.perf_counter() - t0)
        finally:
            mujoco.set_mjcb_passive(previous)
        ratios.append((summary["steps"] / ours[-1]) / (len(inputs) / native[-1]))
    steps = summary["steps"]
    free = model.jnt_qposadr[0]  # the free joint comes first: its x is the body's world x
    ours_best, native_best = min(ours), min(native)
    return {
        "mission": name, "model": "3d", "sim_seconds": seconds, "steps": steps,
        "success": summary["success"],
        "ours_wall_s": ours_best, "ours_steps_per_s": steps / ours_best,
        "ours_us_per_step": 1e6 * ours_best / steps,
        "native_wall_s": native_best, "native_steps_per_s": len(inputs) / native_best,
        "native_us_per_step": 1e6 * native_best / len(inputs),
        "ratio_ours_to_native": float(np.median(ratios)), "ratios": ratios,
        "realtime_factor": seconds / ours_best,
        "replay_final_x_m": float(states[0, -1, 1 + free]),
        "mission_final_x_m": float(log["x"][-1]),
    }


def format_row(r: dict) -> str:
    return (f"{r['mission']:6s} 3d {r['sim_seconds']:5.1f} s sim  ours "
            f"{r['ours_us_per_step']:5.1f} us/step ({r['realtime_factor']:5.0f}x real time)  "
            f"native {r['native_us_per_step']:5.1f} us/step  ratio "
            f"{r['ratio_ours_to_native']:.2f} (median)  (replay ended at x = "
            f"{r['replay_final_x_m']:.1f} m, the mission at "
            f"{r['mission_final_x_m']:.1f} m)")


def main(argv: Sequence[str] | None = None) -> int:
    p = ArgumentParser(prog="python -m rhex_mj.studies.bench3d",
                       description=__doc__.splitlines()[0])
    p.add_argument("missions", nargs="*",
                   help="missions to time on the 3D model (default: ground, wall, pond)")
    p.add_argument("--seconds", type=positive_float, default=None, help="cap on simulated seconds")
    p.add_argument("--repeat", type=positive_int, default=3, help="pairs of runs (ours, native)")
    args = p.parse_args(argv)
    for name in args.missions:
        if name not in MISSIONS_3D:
            raise RhexError(f"unknown mission {name!r} (choose from {', '.join(MISSIONS_3D)})")
    for name in args.missions or MISSIONS_3D:
        print(format_row(bench_mission_3d(name, args.seconds, args.repeat)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(run_cli(main))
