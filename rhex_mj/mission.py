"""Run a mission: ``python -m rhex_mj.mission {ground,pond,wall} [options]``.

Each mission is a world and a parameter file in ``missions/`` plus a small module that runs it
and judges it. ``run_mission`` is the one entry point the command line, the sweeps and the
viewer share.
"""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from rhex_mj.errors import ArgumentParser, RhexError, positive_float, positive_int, run_cli
from rhex_mj.output import write_json
from rhex_mj.missions.registry import MISSIONS, format_summary, run_mission
from rhex_mj.paths import RENDERS_DIR



def build_parser() -> ArgumentParser:
    p = ArgumentParser(prog="python -m rhex_mj.mission",
                       description="Run a mission headless and report how it went.")
    p.add_argument("mission", help=f"which mission: {', '.join(MISSIONS)}, or a mission .toml file")
    p.add_argument("--seconds", type=positive_float, help="simulated time (default: the mission file's)")
    p.add_argument("--json", type=Path, metavar="PATH", help="write the summary as JSON")
    p.add_argument("--log", type=Path, metavar="PATH", help="write the time series as CSV (100 Hz)")
    p.add_argument("--quiet", action="store_true", help="no progress bar, no summary")
    p.add_argument("--video", nargs="?", const="", metavar="PATH",
                   help="film the run offscreen (EGL) through the tracking camera 'side' into "
                        "PATH (.mp4 H.264 or .gif; default renders/<mission>.mp4); fast settings, "
                        "no multisampling, shadows or reflections: ~13 ms a 640x480 frame here, "
                        "~105 ms with them")
    p.add_argument("--width", type=positive_int, default=640, help="video width, px (default 640)")
    p.add_argument("--height", type=positive_int, default=480, help="video height, px (default 480)")
    p.add_argument("--fps", type=positive_float, default=30.0, help="video frames per second (default 30)")
    p.add_argument("--camera", default="side",
                   help="the model's camera to film through (default side), or chase: a tracking "
                        "camera 4.5 m out, 30 deg down, that keeps the ground or water in view")
    p.add_argument("--plot", nargs="?", const="", metavar="DIR",
                   help="write the thesis's mission figures (4.1-4.9: x and z against time, the x-z "
                        "path over the obstacle, pitch, thrust) as PNGs into DIR (default "
                        "renders/plots/<mission>)")
    p.add_argument("--option", type=positive_int, metavar="N",
                   help="propulsion option of the catalog (overrides the mission file's design.option)")
    p.add_argument("--battery", type=positive_int, metavar="N",
                   help="battery of the catalog (overrides the mission file's design.battery)")
    return p


def design_overrides(args) -> dict[str, Any]:
    """``--option``/``--battery`` as mission-file overrides (only missions that fly have a design)."""
    overrides = {}
    if args.option is not None:
        overrides["design.option"] = args.option
    if args.battery is not None:
        overrides["design.battery"] = args.battery
    if overrides and MISSIONS.get(args.mission) == "rhex_mj.missions.ground":
        raise RhexError("--option and --battery apply to the missions that fly (pond, wall)")
    return overrides


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    overrides = design_overrides(args)
    video = None
    if args.video is not None:  # imported only here: it picks MuJoCo's headless GL backend
        from rhex_mj.media.video import recorder_for_cli
        video = recorder_for_cli(args.mission, args.video or None, width=args.width,
                                 height=args.height, fps=args.fps, camera=args.camera,
                                 seconds=args.seconds,
                                 progress=not args.quiet and sys.stderr.isatty())
    with video or contextlib.nullcontext():
        summary, log, sim = run_mission(args.mission, overrides, seconds=args.seconds,
                                        on_sample=video, progress=video is None and not args.quiet
                                        and sys.stderr.isatty())
    if args.json:
        write_json(args.json, summary)
    if args.log:
        log.write_csv(args.log)
    if args.plot is not None:
        from rhex_mj.media.mission_plots import write_plots

        folder = Path(args.plot) if args.plot else RENDERS_DIR / "plots" / summary["mission"]
        for path in write_plots(summary, log, sim, folder):
            if not args.quiet:
                print(f"wrote {path}")
    if not args.quiet:
        print(format_summary(summary))
    return 0


if __name__ == "__main__":
    sys.exit(run_cli(main))
