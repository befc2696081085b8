"""Watch the robot live while editing its files: ``python -m rhex_mj.view [MISSION | XML] [--web]``.

The command: options, and which front end. The viewer runs our loop, not MuJoCo's bare physics
(``rhex_mj.live.viewer.Session``); saving a file the model is made of reloads it
(``rhex_mj.live.reload``). Two front ends draw the same ``Session``: MuJoCo's desktop viewer
where there is a display (``rhex_mj.live.desktop``), and otherwise (or with ``--web``) MuJoCo
Studio's web viewer, served on loopback only (``rhex_mj.live.web``). The desktop viewer kills
the process when it cannot open a window, so it is never tried without DISPLAY.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
from collections.abc import Sequence

from rhex_mj.errors import ArgumentParser, RhexError, nonnegative_float, positive_float, run_cli
from rhex_mj.live.desktop import run_desktop
from rhex_mj.live.reload import Reloader, Source
from rhex_mj.live.viewer import KEYS, Session, model_name
from rhex_mj.live.web import run_web
from rhex_mj.missions.spec import Override, parse_set


def has_display() -> bool:
    return bool(os.environ.get("DISPLAY"))


def build_parser() -> ArgumentParser:
    keys = "\n".join(f"  {k:10s} {what}" for k, what in KEYS)
    p = ArgumentParser(
        prog="python -m rhex_mj.view",
        description="Show a mission or a robot XML live, with our forces, gait and pilot running."
                    " Saving the XML (or a file it includes, a mesh, the mission's TOML)"
                    " reloads it and restarts from the keyframe; a broken edit prints the"
                    " error and keeps the last good model.",
        epilog=f"keys (both viewers, either --model; also buttons in the web viewer's 'RHex live'"
               f" window):\n"
               f"{keys}\n"
               "Studio's own pause, reset, reload and step buttons work too; in the web viewer"
               " Esc frees the camera (orbit with the mouse), [ and ] step through the model's"
               " cameras (the robot's 'side' camera follows it; on the 3D robot 'behind' shows"
               " its roll, and the status shows y, roll and yaw).\n"
               "Without a DISPLAY the web viewer is used: open the printed URL on this machine"
               " (or tunnel it: ssh -L PORT:127.0.0.1:PORT).",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("target", nargs="?", default="ground",
                   help="a mission name (ground, ...), a mission .toml, or a robot .xml"
                        " (walked by the ground gait); default: ground")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="set",
                   help="change one value of the mission file by its dotted name (repeatable), "
                        "e.g. --set pilot.cruise_height_m=4; kept across reloads")
    p.add_argument("--model", choices=("planar", "3d"),
                   help="the robot model (a mission's robot.model): 3d puts the torso on a free "
                        "joint (roll and sideways drift; the 'behind' camera shows roll)")
    p.add_argument("--web", action="store_true",
                   help="MuJoCo Studio's web viewer on 127.0.0.1 (the default without a DISPLAY)")
    p.add_argument("--port", type=_port, default=0,
                   help="web viewer port (default 0: the first free one from 8080)")
    p.add_argument("--paused", action="store_true", help="start paused")
    p.add_argument("--speed", type=positive_float, default=1.0,
                   help="simulated seconds per wall second (default 1)")
    p.add_argument("--seconds", type=nonnegative_float, default=None,
                   help="close after this many wall-clock seconds (for scripts and tests)")
    return p


def _port(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a port number") from None
    if not 0 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"{text!r} must be between 0 and 65535")
    return value


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    source = Source.parse(args.target)
    if args.set:
        if source.mission is None:
            raise RhexError("--set changes a mission's values; a robot XML has none (view a "
                            "mission, or edit the XML: it reloads when saved)")
        source = dataclasses.replace(source, overrides=tuple(map(parse_set, args.set)))
    if args.model:
        if source.mission is None:
            raise RhexError("--model picks a mission's robot model; a robot XML is walked as it"
                            " is (view a mission: python -m rhex_mj.view ground --model 3d)")
        source = dataclasses.replace(source, overrides=tuple(source.overrides)
                                     + (Override("robot.model", args.model, "--model"),))
    session = Session(Reloader(source, on_message=print), on_message=_print_flush)
    session.speed = args.speed
    session.paused = args.paused
    print(f"watching {len(session.reloader.files)} files of {source.label}"
          f" ({model_name(session.sim)} robot)", flush=True)
    web = args.web or not has_display()
    if not args.web and not has_display():
        print("no DISPLAY: MuJoCo's desktop viewer needs one (without it, it ends the process);"
              " using the web viewer", flush=True)
    try:
        if web:
            run_web(session, args.port, args.seconds)
        else:
            run_desktop(session, args.seconds)
    except KeyboardInterrupt:
        print("closed", flush=True)
    return 0


def _print_flush(text: str) -> None:
    print(text, flush=True)


if __name__ == "__main__":
    sys.exit(run_cli(main))
