"""``python -m rhex_mj.train_ppo [--env rhex_mj/Ground-v0] [--timesteps 20000] [--num-envs 2]
[--set KEY=VALUE ...] [--seed 0] [--episodes 1] [--out DIR]``: a short PPO run on a mission env,
beside the built-in pilot (the RL example).

Uses stable-baselines3 (the optional ``[rl]`` extra: ``pip install -e ".[rl]"``, which brings
PyTorch; not part of CI's install). Without it the command says so in one line and exits 2.
The envs' observations span their arenas (hundreds of metres for the ground walk), so the
observations and rewards are normalised (``VecNormalize``) for the network. After training, the
learned policy and ``rhex_mj.envs.PilotPolicy`` (the mission's own gait and pilot) each run
``--episodes`` episodes and their returns are printed side by side; the model is saved as
``DIR/ppo_<mission>.zip`` with the normaliser's statistics beside it (``.vecnormalize.pkl``).
"""

from __future__ import annotations

import importlib.util
import sys
from collections.abc import Sequence
from pathlib import Path

import gymnasium
import numpy as np

import rhex_mj
from rhex_mj.envs import PilotPolicy, run_episode
from rhex_mj.errors import ArgumentParser, RhexError, positive_int, run_cli
from rhex_mj.missions.spec import parse_set
from rhex_mj.output import USER_OUT_DIR, check_output_folder

INSTALL_HINT = 'pip install -e ".[rl]"'


def build_parser() -> ArgumentParser:
    p = ArgumentParser(prog="python -m rhex_mj.train_ppo",
                       description="A short PPO run on a mission env (stable-baselines3, the [rl] "
                                   "extra), its returns beside the built-in pilot's.")
    p.add_argument("--env", default="rhex_mj/Ground-v0", choices=sorted(rhex_mj.ENV_IDS),
                   help="the env to train on (default: %(default)s)")
    p.add_argument("--timesteps", type=positive_int, default=20_000,
                   help="agent steps of training over all envs (default: %(default)s)")
    p.add_argument("--num-envs", type=positive_int, default=2,
                   help="envs stepped in subprocesses (default: %(default)s)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a mission key by its dotted name (repeatable)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--episodes", type=positive_int, default=1,
                   help="evaluation episodes of each policy (default: %(default)s)")
    p.add_argument("--out", default=None, help="folder for the model (default: out/rl)")
    return p


def require_sb3() -> None:
    """A one-line ``RhexError`` unless stable-baselines3 can be imported."""
    if importlib.util.find_spec("stable_baselines3") is None:
        raise RhexError(f"train_ppo needs stable-baselines3, which is not installed: {INSTALL_HINT}")


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    require_sb3()
    overrides = [parse_set(text) for text in args.set]
    kwargs = {"overrides": overrides, "source": "--set"}
    gymnasium.make(args.env, **kwargs).close()  # a typo or a bad value: before training
    out = check_output_folder(Path(args.out) if args.out else USER_OUT_DIR / "rl", "--out")

    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv, VecNormalize

    # "rhex_mj:" makes each subprocess import rhex_mj (which registers the envs) before making one
    venv = make_vec_env(f"rhex_mj:{args.env}", n_envs=args.num_envs, seed=args.seed,
                        env_kwargs=kwargs, vec_env_cls=SubprocVecEnv if args.num_envs > 1 else None)
    venv = VecNormalize(venv)
    model = PPO("MlpPolicy", venv, seed=args.seed, verbose=0)
    model.learn(total_timesteps=args.timesteps)
    name = args.env.split("/")[-1].split("-")[0].lower()
    model.save(out / f"ppo_{name}.zip")
    venv.save(str(out / f"ppo_{name}.vecnormalize.pkl"))
    venv.training = False

    def learned(obs: np.ndarray) -> np.ndarray:
        action, _ = model.predict(venv.normalize_obs(obs[None]), deterministic=True)
        return action[0]

    env = gymnasium.make(args.env, **kwargs)
    try:
        rows = []
        for label, policy in (("PPO", learned), ("PilotPolicy", PilotPolicy(env))):
            returns = [run_episode(env, policy, seed=args.seed + k)[0] for k in range(args.episodes)]
            rows.append(f"  {label:12s} mean return {np.mean(returns):10.2f} over {len(returns)} episode(s)")
    finally:
        env.close()
        venv.close()
    print(f"{args.env}: PPO for {args.timesteps} steps (model in {out})")
    print("\n".join(rows))
    return 0


if __name__ == "__main__":
    sys.exit(run_cli(main))
