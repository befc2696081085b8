"""rhex-mj: a MuJoCo simulator and design-study toolkit for a hybrid RHex hexapod.

Importing the package registers the missions as Gymnasium environments (``rhex_mj/Ground-v0``,
``rhex_mj/Pond-v0``, ``rhex_mj/Wall-v0``; ``rhex_mj.envs``). The entry points are strings, so
nothing of the simulator is imported until an env is made.
"""

import gymnasium

__version__ = "0.1.0"

ENV_IDS = {
    "rhex_mj/Ground-v0": "rhex_mj.envs.mission_env:GroundEnv",
    "rhex_mj/Pond-v0": "rhex_mj.envs.mission_env:PondEnv",
    "rhex_mj/Wall-v0": "rhex_mj.envs.mission_env:WallEnv",
}
"""Env id -> entry point. No ``max_episode_steps``: each env truncates at its mission's own time
cap, which follows the overrides (the battery, ``mission.seconds``)."""

for _id, _entry in ENV_IDS.items():
    if _id not in gymnasium.registry:
        gymnasium.register(id=_id, entry_point=_entry)
