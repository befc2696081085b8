"""Benchmark of the video path: ``python -m rhex_mj.bench_render [MISSION] [--seconds S]``.

Three numbers answer "is filming a mission as cheap as it can be?":

- ms a frame at 640x480 for the fast video settings and for full quality (MSAA, shadows,
  reflections), rendering alone;
- render+encode: the time the renderer and the encoder alone need for the mission's frames
  (states recorded by a headless run first, then rendered and streamed to ffmpeg, nothing else);
- end to end: ``python -m rhex_mj.mission MISSION --video`` as a user runs it, process start to
  exit (imports, model load, simulation, rendering, encoding, rename).

Their ratio shows what the simulation, the hook and start-up add to the unavoidable part. Each
part runs in a fresh process so the two do not share a warm GL context or MuJoCo's choice of
backend. ``python -m rhex_mj.bench --render`` runs this command (``--json``) for its figures.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

import imageio_ffmpeg

from rhex_mj.errors import ArgumentParser, RhexError, positive_float, positive_int, run_cli
from rhex_mj.media.frames import FAST, QUALITY, FrameRenderer, VideoSettings, caption_of
from rhex_mj.media.video import VideoRecorder
from rhex_mj.missions.registry import build_mission, mission_time_cap_s, run_mission
from rhex_mj.output import check_output_file, write_json

FRAME_COST_FRAMES = 60


def _cpu_s(*who: int) -> float:
    """User + system CPU seconds of this process and/or its waited-for children."""
    return sum(r.ru_utime + r.ru_stime for r in map(resource.getrusage, who))


def _frame_costs(sim, n: int = FRAME_COST_FRAMES) -> dict:
    """ms a 640x480 frame (render only, no caption) for each quality, on a walking robot."""
    costs = {}
    for name, quality in (("fast", FAST), ("quality", QUALITY)):
        with FrameRenderer(sim.model, VideoSettings(quality=quality, caption=False)) as r:
            r.render_data(sim.data)  # first frame pays for uploading meshes and textures
            t0 = time.perf_counter()
            for _ in range(n):
                sim.advance(33)
                r.render_data(sim.data)
            costs[f"ms_per_frame_{name}"] = 1e3 * (time.perf_counter() - t0) / n
    return costs


def baseline(mission: str, seconds: float | None = None) -> dict:
    """Record the states a video would show, then time rendering and encoding them alone."""
    if seconds is None:
        seconds = mission_time_cap_s(mission)
    settings = VideoSettings()
    states = []

    def keep(sim):  # the recorder's frame times, without rendering
        if sim.time + 1e-9 >= len(states) / settings.fps:
            state = (sim.data.qpos.copy(), caption_of(sim))
            while sim.time + 1e-9 >= len(states) / settings.fps:
                states.append(state)

    t0 = time.perf_counter()
    _, _, sim = run_mission(mission, seconds=seconds)
    headless_s = time.perf_counter() - t0
    _, _, sim = run_mission(mission, seconds=seconds, on_sample=keep)

    m = sim.model
    with tempfile.TemporaryDirectory() as tmp:
        cpu0 = _cpu_s(resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        with VideoRecorder(Path(tmp) / "baseline.mp4", settings) as video:
            for qpos, caption in states:  # the recorder's render thread and ffmpeg, fed at once
                video.film(m, qpos, caption)
        render_encode_s = time.perf_counter() - t0
        render_encode_cpu_s = _cpu_s(resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN) - cpu0
    result = {"mission": mission, "sim_seconds": seconds, "frames": len(states),
              "headless_s": headless_s, "render_encode_s": render_encode_s,
              "render_encode_cpu_s": render_encode_cpu_s}
    build = build_mission(mission)
    build.advance(1000)
    result.update(_frame_costs(build))
    return result


def _run_part(argv: list[str]) -> dict:
    out = subprocess.run([sys.executable, "-m", "rhex_mj.bench_render", *argv],
                         capture_output=True, text=True)
    if out.returncode != 0:
        last = (out.stderr.strip().splitlines() or ["no output"])[-1]
        raise RhexError(f"render benchmark part {' '.join(argv)} failed: {last}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def _end_to_end(mission: str, extra: list[str]) -> tuple[float, int, int, float]:
    """(seconds, frames, bytes, CPU seconds) of ``python -m rhex_mj.mission MISSION --video``."""
    with tempfile.TemporaryDirectory() as tmp:
        video = Path(tmp) / f"{mission}.mp4"
        cpu0 = _cpu_s(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        out = subprocess.run([sys.executable, "-m", "rhex_mj.mission", mission, "--video",
                              str(video), "--quiet", *extra], capture_output=True, text=True)
        seconds = time.perf_counter() - t0
        cpu = _cpu_s(resource.RUSAGE_CHILDREN) - cpu0  # the mission and its ffmpeg
        if out.returncode != 0:
            last = (out.stderr.strip().splitlines() or ["no output"])[-1]
            raise RhexError(f"mission {mission} --video failed: {last}")
        frames, _ = imageio_ffmpeg.count_frames_and_secs(str(video))
        return seconds, frames, video.stat().st_size, cpu


def render_benchmark(mission: str = "wall", seconds: float | None = None, repeat: int = 1) -> dict:
    """Frame costs, render+encode alone, end to end and their ratio (targets: <= 1.3, < 45 s).

    With ``repeat`` > 1 the two runs alternate and the fastest of each counts: other work on a
    shared machine only ever adds time, so the minimum is the best estimate of the cost.
    """
    extra = ["--seconds", f"{seconds:g}"] if seconds is not None else []
    parts, e2e = [], []
    for _ in range(max(1, repeat)):
        parts.append(_run_part(["--baseline", mission, *extra]))
        e2e.append(_end_to_end(mission, extra))
    result = min(parts, key=lambda r: r["render_encode_s"])
    for key in ("ms_per_frame_fast", "ms_per_frame_quality", "headless_s", "render_encode_cpu_s"):
        result[key] = min(r[key] for r in parts)
    end_to_end_s, frames, size, _ = min(e2e)
    if frames != result["frames"]:
        raise RhexError(f"the end-to-end video has {frames} frames, the baseline "
                        f"{result['frames']}: they did not film the same run")
    ratio = end_to_end_s / result["render_encode_s"]
    result.update(end_to_end_s=end_to_end_s, video_bytes=size, ratio=ratio,
                  ms_per_frame_end_to_end=1e3 * end_to_end_s / frames,
                  ok=ratio <= 1.3 and end_to_end_s < 45.0, cpus=os.cpu_count(),
                  end_to_end_cpu_s=min(c for *_, c in e2e),
                  runs={"render_encode_s": [r["render_encode_s"] for r in parts],
                        "end_to_end_s": [t for t, *_ in e2e]},
                  load_average=os.getloadavg()[0])
    return result


def format_result(r: dict) -> str:
    verdict = "meets" if r["ok"] else "MISSES"
    return "\n".join([
        f"video benchmark, {r['mission']} ({r['sim_seconds']:g} s simulated, {r['frames']} frames"
        f" at 640x480, {r['cpus']} CPUs)",
        f"  render 640x480 fast (no MSAA/shadows)  {r['ms_per_frame_fast']:7.1f} ms/frame",
        f"  render 640x480 full quality            {r['ms_per_frame_quality']:7.1f} ms/frame",
        f"  headless mission                       {r['headless_s']:7.2f} s",
        f"  renderer + encoder alone               {r['render_encode_s']:7.2f} s",
        f"  mission --video end to end             {r['end_to_end_s']:7.2f} s"
        f"  ({r['ms_per_frame_end_to_end']:.1f} ms/frame, {r['video_bytes'] / 1e6:.1f} MB)",
        f"  CPU time (process + ffmpeg)            {r['render_encode_cpu_s']:7.2f} s alone,"
        f" {r['end_to_end_cpu_s']:.2f} s end to end"
        f" (ratio {r['end_to_end_cpu_s'] / r['render_encode_cpu_s']:.2f})",
        f"  ratio end to end / render+encode       {r['ratio']:7.2f}"
        f"  ({verdict} the targets: <= 1.3 and < 45 s)",
        f"  runs (s): render+encode {', '.join(f'{t:.1f}' for t in r['runs']['render_encode_s'])};"
        f" end to end {', '.join(f'{t:.1f}' for t in r['runs']['end_to_end_s'])};"
        f" load average {r['load_average']:.1f}",
    ])


def main(argv: Sequence[str] | None = None) -> int:
    p = ArgumentParser(prog="python -m rhex_mj.bench_render",
                       description="Time filming a mission: frame costs, render+encode alone, "
                                   "end to end.")
    p.add_argument("mission", nargs="?", default="wall", help="which mission (default wall)")
    p.add_argument("--seconds", type=positive_float, help="simulated time (default: the file's)")
    p.add_argument("--json", type=Path, metavar="PATH", help="write the figures as JSON")
    p.add_argument("--repeat", type=positive_int, default=1,
                   help="alternate the two timed runs N times and keep the fastest of each")
    p.add_argument("--baseline", action="store_true", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.json:
        check_output_file(args.json, "--json")
    if args.baseline:  # the child process of render_benchmark
        print(json.dumps(baseline(args.mission, args.seconds)))
        return 0
    result = render_benchmark(args.mission, args.seconds, args.repeat)
    if args.json:
        write_json(args.json, result, "--json")
    print(format_result(result))
    return 0


if __name__ == "__main__":
    sys.exit(run_cli(main))
