"""How fast the envs step: one env, a vector of envs in subprocesses, against the raw simulation.

``env_steps_per_second`` drives the same seeded random actions (uniform in the action space) three
ways for the same simulated time: the mission's ``Simulation`` alone (each action applied as a
``Command`` and ``frame_skip`` physics steps advanced: the raw cost of the physics and our forces),
one env through ``env.step`` (adds the observation, reward and bookkeeping), and
``gymnasium.make_vec(..., vectorization_mode="async")`` with ``num_envs`` subprocesses (steps
counted over all envs). Episodes that end are reset and counted on. This machine's speed drifts
while others share it, so the raw and the single-env runs alternate ``repeat`` times: the speeds
are the fastest runs', the ratio the median of the pairs' (``rhex_mj.bench`` does the same).
``python -m rhex_mj.bench`` prints the result (``format_speed``).
"""

from __future__ import annotations

import time

import gymnasium
import numpy as np

from rhex_mj.physics.model import LEGS
from rhex_mj.physics.sim import Command


def _raw(env, actions: np.ndarray) -> float:
    """Seconds to apply ``actions`` to the env's simulation directly (no observation, no reward)."""
    base = env.unwrapped
    sim = base.sim
    sim.reset()
    controllers, sim.controllers = sim.controllers, []
    n_legs = len(LEGS)
    t0 = time.perf_counter()
    for a in actions:
        angles = sim.hip_set_angles()
        cmd = Command(hips={leg: (angles[leg], float(a[leg]) * base.servo_speed)
                            for leg in range(n_legs)})
        if base.n_thrusters:
            cmd.throttle = (a[n_legs:] + 1.0) / 2.0
        sim.apply(cmd)
        sim.advance(base.frame_skip)
    elapsed = time.perf_counter() - t0
    sim.controllers = controllers
    return elapsed


def _single(env, actions: np.ndarray, seed: int) -> float:
    env.reset(seed=seed)
    t0 = time.perf_counter()
    for a in actions:
        _, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            env.reset()
    return time.perf_counter() - t0


def _vector(env_id: str, num_envs: int, steps: int, seed: int, kwargs: dict, repeat: int) -> float:
    """The fastest of ``repeat`` runs of ``steps`` vector steps, seconds."""
    envs = gymnasium.make_vec(env_id, num_envs=num_envs, vectorization_mode="async", **kwargs)
    try:
        envs.action_space.seed(seed)
        actions = [envs.action_space.sample() for _ in range(steps)]
        best = float("inf")
        for _ in range(repeat):
            envs.reset(seed=seed)
            t0 = time.perf_counter()
            for a in actions:
                envs.step(a)
            best = min(best, time.perf_counter() - t0)
        return best
    finally:
        envs.close()


def env_steps_per_second(env_id: str = "rhex_mj/Ground-v0", seconds: float = 5.0,
                         num_envs: int = 2, seed: int = 0, repeat: int = 3, **env_kwargs) -> dict:
    """Agent steps per second for ``seconds`` of simulated time (module doc): raw simulation,
    one env, ``num_envs`` async envs (their steps added up), and the ratios."""
    env = gymnasium.make(env_id, **env_kwargs)
    try:
        base = env.unwrapped
        steps = max(1, round(seconds / base.step_s))
        env.action_space.seed(seed)
        actions = np.array([env.action_space.sample() for _ in range(steps)], dtype=np.float64)
        pairs = [(_raw(env, actions), _single(env, actions, seed)) for _ in range(max(1, repeat))]
        step_s = base.step_s
    finally:
        env.close()
    vec_s = _vector(env_id, num_envs, steps, seed, env_kwargs, max(1, repeat))
    raw = steps / min(r for r, _ in pairs)
    single = steps / min(s for _, s in pairs)
    vec = num_envs * steps / vec_s
    return {"env_id": env_id, "agent_step_s": step_s, "steps": steps, "num_envs": num_envs,
            "repeat": len(pairs), "raw_steps_per_s": raw, "env_steps_per_s": single,
            "vec_steps_per_s": vec, "env_over_raw": float(np.median([r / s for r, s in pairs])),
            "vec_over_env": vec / single, "env_realtime_factor": single * step_s}


def format_speed(result: dict) -> str:
    """A few lines a person reads."""
    r = result
    return (f"{r['env_id']}: {r['steps']} agent steps of {1000 * r['agent_step_s']:.0f} ms, "
            "random actions\n"
            f"  raw simulation      {r['raw_steps_per_s']:8.0f} steps/s\n"
            f"  env.step            {r['env_steps_per_s']:8.0f} steps/s  "
            f"({100 * r['env_over_raw']:.0f} % of raw, {r['env_realtime_factor']:.0f}x real time)\n"
            f"  async x{r['num_envs']:<2d}           {r['vec_steps_per_s']:8.0f} steps/s  "
            f"({r['vec_over_env']:.2f}x one env)")
