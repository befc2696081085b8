"""The mission registry: mission name -> the module that builds, runs and judges it.

``run_mission`` is the one entry point the command line, the sweeps, the benchmarks and the viewer
share; ``build_mission`` hands back the ready-to-step ``Simulation`` (what the viewer drives).
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from rhex_mj.errors import RhexError
from rhex_mj.missions.config import MissionConfig

MISSIONS = {
    "ground": "rhex_mj.missions.ground",
    "pond": "rhex_mj.missions.hybrid",
    "wall": "rhex_mj.missions.hybrid",
}
"""Mission name -> module with ``build(config, *, log_hz) -> Simulation`` (set up, controllers
started, nothing run) and ``run(config, *, seconds, progress, on_sample, log_hz)`` returning
``(summary: dict, log: Log, sim: Simulation)``."""


def load_mission(name: str, overrides: Mapping[str, Any] | None = None):
    """(module, config) for a mission name, or for a path to a mission file of one's own
    (``[mission] name`` says which kind of mission it is)."""
    if name.endswith(".toml"):
        config = MissionConfig.load(Path(name), overrides)
        kind = config.raw("mission.name")
        if kind not in MISSIONS:
            raise RhexError(f"{config.path}: mission.name {kind!r} is not a mission"
                            f" (choose from {', '.join(MISSIONS)})")
        return importlib.import_module(MISSIONS[kind]), config
    if name not in MISSIONS:
        raise RhexError(f"unknown mission {name!r} (choose from {', '.join(MISSIONS)},"
                        " or give a mission .toml file)")
    return importlib.import_module(MISSIONS[name]), MissionConfig.load(name, overrides)


def build_mission(name: str, overrides: Mapping[str, Any] | None = None, *, log_hz: float = 100.0):
    """The mission's ``Simulation``, ready to step (what the viewer drives)."""
    module, config = load_mission(name, overrides)
    return module.build(config, log_hz=log_hz)


def run_mission(name: str, overrides: Mapping[str, Any] | None = None, *,
                seconds: float | None = None, progress: bool = False, on_sample=None,
                log_hz: float = 100.0):
    """Load ``missions/NAME.toml`` with ``overrides`` and run it: (summary, log, sim)."""
    module, config = load_mission(name, overrides)
    return module.run(config, seconds=seconds, progress=progress, on_sample=on_sample,
                      log_hz=log_hz)


def format_summary(summary: Mapping[str, Any]) -> str:
    """A few lines a person reads: verdict first, then the numbers."""
    verdict = "success" if summary["success"] else f"FAILED: {summary['failure_reason']}"
    lines = [f"{summary['mission']}: {verdict}"]
    for key, value in summary.items():
        if key in ("mission", "success", "failure_reason") or value is None:
            continue
        lines.append(f"  {key:24s} {value:.4g}" if isinstance(value, float) else f"  {key:24s} {value}")
    return "\n".join(lines)
