"""Regenerate the committed renders: ``python -m rhex_mj.render [MISSION ...] [--out DIR]``.

A clip of each mission (``renders/NAME.mp4``, the wall also as a small GIF for the README), the
3D clips of ``CLIPS_3D`` with their mission (the 3D wall in a 3 m/s crosswind from the
``behind`` camera, where roll shows: ``renders/wall_3d_crosswind.mp4`` and ``.gif``; name
``wall_3d_crosswind`` alone to make only those),
the mission sheets the README shows (``renders/plots/NAME/mission.png`` for the missions that
fly, from the same run as the clip) and ``renders/rhex.png``, the README's picture. This command runs the missions and hands their
frames to ``rhex_mj.media`` (which only takes frames); a video of one run of your own is
``python -m rhex_mj.mission NAME --video``.
"""

from __future__ import annotations

import sys
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

from rhex_mj.errors import ArgumentParser, RhexError, run_cli
from rhex_mj.media.frames import CHASE, STILL, VideoSettings, still
from rhex_mj.media.mission_plots import write_sheet
from rhex_mj.media.video import VideoRecorder
from rhex_mj.missions.registry import MISSIONS, build_mission, mission_time_cap_s, run_mission
from rhex_mj.output import check_output_file, check_output_folder
from rhex_mj.paths import RENDERS_DIR

CLIP_SECONDS = {"ground": 10.0}
"""Clip length for renders/ where a whole mission would be long to watch (the rest: the whole)."""
CLIP_CAMERA = {"pond": CHASE, "course": CHASE}
"""The pond from the ``side`` camera is sky and mud while the robot flies 3 m up: chase it (and
the course, which the side camera sees from its start)."""
CLIP_OVERRIDES = {"course": {"course.seed": 7, "course.difficulty": 0.6, "pilot.planner": "auto"}}
"""The course clip is the README's first course command: the sensing planner, whose decisions
the caption shows as it makes them (the default oracle says its plan once, at the start)."""
GIFS = {"wall": VideoSettings(width=320, height=240, fps=10)}
"""GIFs for the README, which shows a GIF inline but only links an MP4 (~1.7 MB for the wall)."""
CLIPS_3D = {"wall_3d_crosswind": ("wall", {"robot.model": "3d", "wind.speed_mps": 3.0,
                                             "wind.direction_deg": 90.0})}
"""Clips of the 3D robot: name -> (mission, overrides), filmed from the ``behind`` camera
(``physics.model3d.BEHIND_CAMERA``), as an MP4 and a small GIF."""
CAMERA_3D = "behind"
GIF_3D = VideoSettings(width=320, height=240, fps=10, camera=CAMERA_3D)
SHEETS = ("pond", "wall")
"""Missions whose plot sheet (``plots/NAME/mission.png``) the README shows."""
STILL_AT_S = 2.74
"""The picture: mid-stride on the flat, three tripods' worth of walking in..."""
STILL_ZOOM = 4.0
"""...in a close side view (the side camera's lens four times longer)."""


def record_mission(name: str, path: str | Path, overrides: Mapping[str, Any] | None = None, *,
                   settings: VideoSettings = VideoSettings(), seconds: float | None = None,
                   progress: bool = False):
    """Run a mission while filming it: (summary, log, sim), the video at ``path``."""
    cap_s = mission_time_cap_s(name, overrides, seconds=seconds)  # the progress bar's length
    with VideoRecorder(path, settings, seconds=cap_s, progress=progress) as video:
        return run_mission(name, overrides, seconds=seconds, on_sample=video)


def render_plan(out: Path, missions: Sequence[str]) -> list[tuple[str, Path, VideoSettings]]:
    """(mission or 3D clip, file, settings) of every clip ``make_renders`` writes into ``out``:
    a mission's clips, then the 3D clips of the missions chosen (or chosen by name)."""
    plan = []
    for name in missions:
        if name in CLIPS_3D:
            continue
        camera = CLIP_CAMERA.get(name, "side")
        plan.append((name, out / f"{name}.mp4", VideoSettings(camera=camera)))
        if name in GIFS:
            plan.append((name, out / f"{name}.gif", replace(GIFS[name], camera=camera)))
    for clip, (mission, _) in CLIPS_3D.items():
        if clip in missions or mission in missions:
            plan.append((clip, out / f"{clip}.mp4", VideoSettings(camera=CAMERA_3D)))
            plan.append((clip, out / f"{clip}.gif", GIF_3D))
    return plan


def make_renders(out: str | Path = RENDERS_DIR, missions: Sequence[str] | None = None, *,
                 progress: bool = False) -> list[Path]:
    """Regenerate ``out``: the clips of ``render_plan``, the sheets and ``rhex.png``; the paths
    written (every place checked before the first mission runs)."""
    out = Path(out)
    chosen = list(missions or MISSIONS)
    plan = render_plan(out, chosen)
    planar = any(c not in CLIPS_3D for c in chosen)  # rhex.png comes with the planar clips
    check_output_folder(out, "--out")
    for _, path, settings in plan:
        check_output_file(path, "video")
        settings.check("gif" if path.suffix == ".gif" else "h264")
    if planar:
        check_output_file(out / "rhex.png", "image")
    for name in set(SHEETS) & set(chosen):
        check_output_file(out / "plots" / name / "mission.png", "plot")
    written = []
    for name, path, settings in plan:
        if name in CLIPS_3D:
            mission, overrides = CLIPS_3D[name]
            record_mission(mission, path, overrides, settings=settings, progress=progress)
            written.append(path)
            continue
        summary, log, sim = record_mission(name, path, CLIP_OVERRIDES.get(name),
                                           seconds=CLIP_SECONDS.get(name),
                                           settings=settings, progress=progress)
        written.append(path)
        if name in SHEETS and path.suffix == ".mp4":
            written.append(write_sheet(summary, log, sim, out / "plots" / name / "mission.png"))
    if not planar:
        return written
    sim = build_mission("ground")
    sim.advance(round(STILL_AT_S / sim.dt))
    written.append(still(sim, out / "rhex.png", STILL, zoom=STILL_ZOOM))
    return written


def build_parser() -> ArgumentParser:
    p = ArgumentParser(prog="python -m rhex_mj.render",
                       description="Regenerate the committed renders: a clip of each mission "
                                   "and rhex.png (for videos of one run: mission --video).")
    p.add_argument("missions", nargs="*", help="which clips (default: all of "
                   f"{', '.join([*MISSIONS, *CLIPS_3D])})")
    p.add_argument("--out", type=Path, default=RENDERS_DIR, help="folder (default renders/)")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    for name in args.missions:
        if name not in MISSIONS and name not in CLIPS_3D:
            raise RhexError(f"unknown mission {name!r} (choose from "
                            f"{', '.join([*MISSIONS, *CLIPS_3D])})")
    for path in make_renders(args.out, args.missions or None, progress=sys.stderr.isatty()):
        print(f"wrote {path} ({path.stat().st_size / 1e6:.1f} MB)")
    return 0


if __name__ == "__main__":
    sys.exit(run_cli(main))
