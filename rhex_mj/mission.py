"""Run a mission: ``python -m rhex_mj.mission {ground,pond,wall} [options]``.

Each mission is a world and a parameter file in ``missions/`` plus a small module that runs it
and judges it. ``run_mission`` is the one entry point the command line, the sweeps and the
viewer share.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from rhex_mj.config import MissionConfig
from rhex_mj.errors import ArgumentParser, RhexError, positive_float, run_cli
from rhex_mj.output import write_json

MISSIONS = {
    "ground": "rhex_mj.ground",
}
"""Mission name -> module with ``build(config, *, log_hz) -> Simulation`` (set up, controllers
started, nothing run) and ``run(config, *, seconds, progress, on_sample, log_hz)`` returning
``(summary: dict, log: Log, sim: Simulation)``."""


def mission_module(name: str):
    if name not in MISSIONS:
        raise RhexError(f"unknown mission {name!r} (choose from {', '.join(MISSIONS)})")
    return importlib.import_module(MISSIONS[name])


def build_mission(name: str, overrides: Mapping[str, Any] | None = None, *, log_hz: float = 100.0):
    """The mission's ``Simulation``, ready to step (what the viewer drives)."""
    module = mission_module(name)
    return module.build(MissionConfig.load(name, overrides), log_hz=log_hz)


def run_mission(name: str, overrides: Mapping[str, Any] | None = None, *,
                seconds: float | None = None, progress: bool = False, on_sample=None,
                log_hz: float = 100.0):
    """Load ``missions/NAME.toml`` with ``overrides`` and run it: (summary, log, sim)."""
    module = mission_module(name)
    config = MissionConfig.load(name, overrides)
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


def build_parser() -> ArgumentParser:
    p = ArgumentParser(prog="python -m rhex_mj.mission",
                       description="Run a mission headless and report how it went.")
    p.add_argument("mission", help=f"which mission: {', '.join(MISSIONS)}")
    p.add_argument("--seconds", type=positive_float, help="simulated time (default: the mission file's)")
    p.add_argument("--json", type=Path, metavar="PATH", help="write the summary as JSON")
    p.add_argument("--log", type=Path, metavar="PATH", help="write the time series as CSV (100 Hz)")
    p.add_argument("--quiet", action="store_true", help="no progress bar, no summary")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.mission not in MISSIONS:
        raise RhexError(f"unknown mission {args.mission!r} (choose from {', '.join(MISSIONS)})")
    summary, log, _ = run_mission(args.mission, seconds=args.seconds,
                                  progress=not args.quiet and sys.stderr.isatty())
    if args.json:
        write_json(args.json, summary)
    if args.log:
        log.write_csv(args.log)
    if not args.quiet:
        print(format_summary(summary))
    return 0


if __name__ == "__main__":
    sys.exit(run_cli(main))
