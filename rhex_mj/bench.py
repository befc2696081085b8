"""Speed, measured: ``python -m rhex_mj.bench [--missions ground wall] [--repeat 3] [--envs] [--json PATH]``.

For each mission it runs the whole headless mission (our forces in the passive callback,
controllers, logging, health checks) and then the same compiled model stepped natively by
``mujoco.rollout`` (no Python per step, no callback) through the same number of steps with the
same controls, and reports both speeds and their ratio. Targets: ratio >= 0.7 for every
mission; every mission at >= 50x real time on the 2-core machine. The two alternate
``--repeat`` times; the ratio reported is the median of the pairs' ratios (a noisy neighbour
slows both of a pair alike), the speeds are the fastest runs'. ``--envs`` adds the Gymnasium
envs' agent steps per second (``rhex_mj.envs.env_steps_per_second``), ``--render`` and
``--sweep`` the video path's and the sweeps' benchmarks (``rhex_mj.studies.benchmarks``).
"""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence

import mujoco
import numpy as np
from mujoco import rollout

from rhex_mj import ENV_IDS
from rhex_mj.envs import env_steps_per_second, format_speed
from rhex_mj.errors import ArgumentParser, positive_float, positive_int, run_cli
from rhex_mj.missions.registry import MISSIONS, build_mission, run_mission
from rhex_mj.output import write_json
from rhex_mj.physics.forces import ForceModel
from rhex_mj.studies.benchmarks import render_benchmark, sweep_benchmark


INPUTS = mujoco.mjtState.mjSTATE_CTRL.value | mujoco.mjtState.mjSTATE_QFRC_APPLIED.value
"""What the native replay is fed each step: the controls and our forces as ``qfrc_applied``."""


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


class _TapedForces(ForceModel):
    """The mission's forces, also keeping the generalized force they add at each step."""

    def __call__(self, m, d):
        if m is not self.model:
            return super().__call__(m, d)
        before = d.qfrc_passive.copy()
        super().__call__(m, d)
        step = round(d.time / m.opt.timestep)
        if step < len(self.tape):
            self.tape[step] = d.qfrc_passive - before


def recorded_controls(name: str, nstep: int):
    """The mission's model, its initial full state, its per-step inputs and its log (one untimed
    run of ``nstep`` steps). The inputs are ``ctrl`` and, as ``qfrc_applied``, the generalized force our callback
    added at each step (thrust, torque, drag, resistance), so a native replay flies the mission
    too. Open loop it repeats the run closely but not exactly (the controllers also re-anchor
    the hip set-angles): ``bench_mission`` reports how far it strayed."""
    sim = build_mission(name)
    state = np.empty(mujoco.mj_stateSize(sim.model, mujoco.mjtState.mjSTATE_FULLPHYSICS))
    mujoco.mj_getState(sim.model, sim.data, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    first_ctrl = sim.data.ctrl.copy()
    events: list[tuple[int, np.ndarray]] = []
    sim.controllers = [_Recording(c, events) for c in sim.controllers]
    sim.forces.__class__ = _TapedForces
    sim.forces.tape = np.zeros((nstep, sim.model.nv))
    sim.advance(nstep)
    sim.sample()
    log = sim.log()
    ctrl = np.empty((nstep, sim.model.nu))
    ctrl[:] = first_ctrl
    for step, values in events:
        if step < nstep:
            ctrl[step:] = values
    return sim.model, state, np.hstack([ctrl, sim.forces.tape]), log


def bench_mission(name: str, seconds: float | None = None, repeat: int = 3) -> dict:
    """Our loop against native stepping for one mission: steps/s both ways and the ratio.
    ``seconds`` caps the mission (default: as long as the mission runs by itself: the ground
    walk its 30 s, a flight until its job is done).

    The two alternate, ``repeat`` times each, so a noisy neighbour slows both alike; the ratio
    reported is the median of the pairs' ratios, the speeds are the fastest runs'."""
    summary, _, _ = run_mission(name, seconds=seconds)  # untimed: how many steps it runs
    model, state, inputs, log = recorded_controls(name, summary["steps"])
    seconds = summary["steps"] * float(model.opt.timestep)
    data = mujoco.MjData(model)
    ours, native, ratios = [], [], []
    summary = states = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        summary, _, _ = run_mission(name, seconds=seconds)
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
    # how closely the open-loop replay followed the mission (body x at the end, m)
    qx = 1 + int(model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "root_x")])
    replay_x = float(states[0, -1, qx] + model.body_pos[1][0])
    ours_best, native_best = min(ours), min(native)
    return {
        "mission": name,
        "sim_seconds": seconds,
        "steps": steps,
        "success": summary["success"],
        "ours_wall_s": ours_best,
        "ours_steps_per_s": steps / ours_best,
        "ours_us_per_step": 1e6 * ours_best / steps,
        "native_wall_s": native_best,
        "native_steps_per_s": len(inputs) / native_best,
        "native_us_per_step": 1e6 * native_best / len(inputs),
        "ratio_ours_to_native": float(np.median(ratios)),
        "ratios": ratios,
        "realtime_factor": seconds / ours_best,
        "replay_final_x_m": replay_x,
        "mission_final_x_m": float(log["x"][-1]),
    }


def format_row(r: dict) -> str:
    return (f"{r['mission']:8s} {r['sim_seconds']:5.0f} s sim  ours {r['ours_us_per_step']:5.1f} us/step "
            f"({r['realtime_factor']:5.0f}x real time)  native {r['native_us_per_step']:5.1f} us/step  "
            f"ratio {r['ratio_ours_to_native']:.2f} (median)  (replay ended at x = {r['replay_final_x_m']:.1f} m, "
            f"the mission at {r['mission_final_x_m']:.1f} m)")


def main(argv: Sequence[str] | None = None) -> int:
    p = ArgumentParser(prog="python -m rhex_mj.bench", description=__doc__.splitlines()[0])
    p.add_argument("--missions", nargs="+", default=[m for m in ("ground", "wall", "pond") if m in MISSIONS],
                   choices=sorted(MISSIONS), help="missions to time (default: all)")
    p.add_argument("--seconds", type=positive_float, default=None,
                   help="cap on simulated seconds per mission (default: as long as each runs by itself)")
    p.add_argument("--repeat", type=positive_int, default=3, help="pairs of runs (ours, native) per mission; the ratio is the median of the pairs'")
    p.add_argument("--render", action="store_true", help="also time `mission wall --video` against renderer+encoder alone")
    p.add_argument("--sweep", action="store_true", help="also time sweeps: runs per second against workers")
    p.add_argument("--envs", action="store_true",
                   help="also time the Gymnasium envs (rhex_mj.ENV_IDS): agent steps per second for "
                        "10 s simulated, raw simulation, one env and a vector of envs")
    p.add_argument("--json", metavar="PATH", help="write the results as JSON")
    args = p.parse_args(argv)
    results = {"missions": []}
    print("mission  sim time  our loop (forces + control + log)   MuJoCo alone (rollout)   ratio")
    for name in args.missions:
        row = bench_mission(name, args.seconds, args.repeat)
        results["missions"].append(row)
        print(format_row(row), flush=True)
    if args.render:
        results["render"] = render_benchmark()
        print("render:", results["render"])
    if args.sweep:
        results["sweep"] = sweep_benchmark()
        print("sweep:", results["sweep"])
    if args.envs:
        results["envs"] = []
        for env_id in ENV_IDS:
            speed = env_steps_per_second(env_id, seconds=10)
            results["envs"].append(speed)
            print(format_speed(speed), flush=True)
    if args.json:
        write_json(args.json, results)
    return 0


if __name__ == "__main__":
    sys.exit(run_cli(main))
