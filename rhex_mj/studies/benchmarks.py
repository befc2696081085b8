"""Benchmarks of the video path and of sweeps, as functions the ``bench*`` commands call.

- ``render_benchmark``: frame costs at 640x480 (fast and full quality), rendering and encoding
  a mission's frames alone (``baseline``, which ``python -m rhex_mj.bench_render --baseline``
  runs in a fresh process) and ``python -m rhex_mj.mission MISSION --video`` end to end, and
  their ratio (``format_result`` words it);
- ``sweep_benchmark``: runs per second through the sweep's process pool against workers, and
  the per-run overhead (``python -m rhex_mj.bench_sweep`` says what each figure means);
- ``course_pool_benchmark``: K development seeds x the five difficulties of one course planner
  through the sweep's process pool, timed, and the time of issue 12's 100 seeds x 5
  difficulties projected from it (``python -m rhex_mj.bench --courses``).

Here, in a layer, rather than in the commands, so that one command (``bench``) can use another's
benchmark without importing a command.
"""

from __future__ import annotations

import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

import imageio_ffmpeg

from rhex_mj.errors import RhexError
from rhex_mj.media.frames import FAST, QUALITY, FrameRenderer, VideoSettings, caption_of
from rhex_mj.media.video import VideoRecorder
from rhex_mj.missions.registry import MISSIONS, build_mission, mission_time_cap_s, run_mission
from rhex_mj.studies.sweep import run_id, run_local

# -- the video path ------------------------------------------------------------------------------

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


# -- sweeps --------------------------------------------------------------------------------------

def _tasks(mission: str, runs: int, seconds: float | None) -> list[dict]:
    return [{"run_id": f"bench{i:04d}", "mission": mission, "overrides": {}, "seconds": seconds,
             "seed": None, "disturbance": None, "source": None} for i in range(runs)]


def pool_throughput(mission: str, runs: int, workers: int, seconds: float | None) -> dict:
    """Wall time of ``runs`` identical runs on a fresh pool of ``workers`` processes."""
    t0 = time.perf_counter()
    rows, first_at = [], {}
    for row in run_local(_tasks(mission, runs, seconds), workers):
        now = time.perf_counter() - t0
        if row["status"] != "ok":
            raise RuntimeError(f"benchmark run failed: {row['error']}")
        first_at.setdefault(row["worker"], (now, row))
        rows.append(row)
    wall = time.perf_counter() - t0
    by_worker: dict[int, list[dict]] = {}
    for r in rows:
        by_worker.setdefault(r["worker"], []).append(r)
    warm = [r for rs in by_worker.values() for r in rs[1:]]
    setup = [r["run_wall_s"] - r["wall_time_s"] for r in warm] or [0.0]
    first_extra = [rs[0]["run_wall_s"] - statistics.median(x["run_wall_s"] for x in rs[1:])
                   for rs in by_worker.values() if len(rs) > 1]
    startup = [t - row["run_wall_s"] for t, row in first_at.values()]
    run_s = statistics.median(r["run_wall_s"] for r in (warm or rows))
    return {
        "workers": workers, "runs": runs, "wall_s": wall, "runs_per_s": runs / wall,
        "run_s": run_s, "loop_s": statistics.median(r["wall_time_s"] for r in (warm or rows)),
        "setup_s": statistics.median(setup),
        "first_run_extra_s": statistics.median(first_extra) if first_extra else 0.0,
        "startup_s": statistics.median(startup),
        "success": all(r["success"] for r in rows),
        # cores the workers actually got: CPU seconds of the runs over wall seconds of the pool
        # (on a shared machine this, not the code, caps the speed-up)
        "cores_used": sum(r["run_cpu_s"] for r in rows) / wall,
    }


def sweep_benchmark(mission: str | None = None, runs: int = 16, workers: Sequence[int] = (1, 2),
                    seconds: float | None = None) -> dict:
    """Runs per second against workers, and the per-run overhead (see the module's docstring)."""
    mission = mission or ("wall" if "wall" in MISSIONS else "ground")
    load = os.getloadavg()[0]
    results = [pool_throughput(mission, runs, w, seconds) for w in workers]
    base = results[0]
    out = {"mission": mission, "seconds": seconds, "runs": runs, "cores": os.cpu_count(),
           "load_average_at_start": round(load, 2), "pools": results}
    for r in results[1:]:
        out[f"speedup_{base['workers']}_to_{r['workers']}"] = r["runs_per_s"] / base["runs_per_s"]
        # the speed-up per core actually obtained: what the pool does with the CPU it gets
        out[f"speedup_per_core_{base['workers']}_to_{r['workers']}"] = (
            (r["runs_per_s"] / r["cores_used"]) / (base["runs_per_s"] / base["cores_used"]))
    ref = results[-1]
    per_worker = runs / ref["workers"]
    # start-up as a fresh sweep pays it: the first pool's, which started the forkserver
    cold = max(r["startup_s"] for r in results)
    first = max(max(r["first_run_extra_s"], 0.0) for r in results)
    overhead = ref["setup_s"] + (cold + first) / per_worker
    out["cold_startup_s"] = cold
    out["startup_in_runs"] = (cold + first) / ref["run_s"]  # paid once a sweep, in runs
    # the same for a 100-run sweep on the last pool's workers (start-up spread thinner)
    out["overhead_fraction_100_runs"] = (ref["setup_s"] + (cold + first) * ref["workers"] / 100) / ref["run_s"]
    out["overhead_per_run_s"] = overhead
    out["overhead_fraction"] = overhead / ref["run_s"]
    out["setup_fraction"] = ref["setup_s"] / ref["run_s"]
    return out


# -- courses -------------------------------------------------------------------------------------

COURSE_DIFFICULTIES = (0.0, 0.25, 0.5, 0.75, 1.0)
COURSE_PROJECTED_SEEDS = 100
"""Issue 12: 100 seeds x 5 difficulties of ``auto`` in <= 20 minutes on the 2-core machine."""
COURSE_TARGET_S = 20 * 60.0


def _course_tasks(seeds: Sequence[int], difficulties: Sequence[float], planner: str) -> list[dict]:
    tasks = []
    for seed in seeds:
        for d in difficulties:
            overrides = {"course.seed": int(seed), "course.difficulty": float(d),
                         "pilot.planner": planner}
            tasks.append({"run_id": run_id("course", overrides, None, None), "mission": "course",
                          "overrides": overrides, "seconds": None, "seed": None,
                          "disturbance": None, "source": "the course benchmark"})
    return tasks


def course_pool_benchmark(seeds: int = 10, workers: int = 2, planner: str = "auto",
                          difficulties: Sequence[float] = COURSE_DIFFICULTIES,
                          first_seed: int = 0) -> dict:
    """``seeds`` development courses (from ``first_seed``; 0-199 are the development seeds) x
    ``difficulties`` of ``planner`` on a fresh pool of ``workers`` processes: the wall time of
    the whole (the pool's start-up included), each run's wall and CPU time, and the time of
    ``COURSE_PROJECTED_SEEDS`` seeds x the same difficulties projected from it two ways: from
    the wall time (x projected runs / runs: the same mix of difficulties, the start-up counted
    as often), which a loaded machine inflates, and from the runs' CPU time over the workers
    (what the same pool takes when its workers have their cores: on a shared machine the
    figure to compare with the target, and ``cores_used`` says how far the two part)."""
    tasks = _course_tasks(range(first_seed, first_seed + seeds), difficulties, planner)
    load = os.getloadavg()[0]
    t0 = time.perf_counter()
    rows = list(run_local(tasks, workers))
    wall = time.perf_counter() - t0
    failed = [r for r in rows if r["status"] != "ok"]
    if failed:
        raise RhexError(f"course benchmark run failed: {failed[0]['error']}")
    projected_runs = COURSE_PROJECTED_SEEDS * len(difficulties)
    projected = wall * projected_runs / len(rows)
    cpu = sum(r["run_cpu_s"] for r in rows)
    projected_cpu = cpu * projected_runs / len(rows) / min(workers, os.cpu_count() or 1)
    by_d = {}
    for r in rows:
        by_d.setdefault(r["course_difficulty"], []).append(r)
    return {
        "planner": planner, "seeds": [first_seed, first_seed + seeds - 1],
        "difficulties": list(difficulties), "workers": workers, "runs": len(rows),
        "cores": os.cpu_count(), "load_average_at_start": load,
        "wall_s": wall, "run_wall_s_mean": statistics.mean(r["run_wall_s"] for r in rows),
        "run_cpu_s_total": cpu, "cores_used": cpu / wall,
        "sim_s_total": sum(r["sim_time_s"] for r in rows),
        "realtime_factor_per_run": (sum(r["sim_time_s"] for r in rows)
                                    / sum(r["wall_time_s"] for r in rows)),
        "successes": sum(bool(r["success"]) for r in rows),
        "per_difficulty": {str(d): {"runs": len(rs),
                                    "run_wall_s_mean": statistics.mean(r["run_wall_s"] for r in rs),
                                    "successes": sum(bool(r["success"]) for r in rs)}
                           for d, rs in sorted(by_d.items())},
        "projected_runs": projected_runs, "projected_wall_s": projected,
        "projected_meets_target": projected <= COURSE_TARGET_S, "target_s": COURSE_TARGET_S,
        "projected_from_cpu_s": projected_cpu,
        "projected_from_cpu_meets_target": projected_cpu <= COURSE_TARGET_S,
    }


def format_course_pool(r: dict) -> str:
    verdict = "within" if r["projected_meets_target"] else "OVER"
    cpu_verdict = "within" if r["projected_from_cpu_meets_target"] else "OVER"
    return "\n".join([
        f"courses: {r['planner']}, development seeds {r['seeds'][0]}-{r['seeds'][1]} x"
        f" {len(r['difficulties'])} difficulties = {r['runs']} runs on {r['workers']} workers"
        f" ({r['cores']} cores, load average {r['load_average_at_start']:.1f} at the start)",
        f"  measured   {r['wall_s']:7.1f} s wall ({r['run_wall_s_mean']:.2f} s a run,"
        f" {r['cores_used']:.2f} cores used, {r['realtime_factor_per_run']:.0f}x real time a run,"
        f" {r['successes']}/{r['runs']} succeeded)",
        "  per difficulty (s a run): " + ", ".join(
            f"{d}: {v['run_wall_s_mean']:.2f}" for d, v in r["per_difficulty"].items()),
        f"  projection {r['projected_wall_s']:7.1f} s ({r['projected_wall_s'] / 60:.1f} min) for"
        f" {r['projected_runs'] // len(r['difficulties'])} seeds x {len(r['difficulties'])}"
        f" difficulties (measured x {r['projected_runs']}/{r['runs']}; {verdict} the issue's"
        f" {r['target_s'] / 60:.0f} min)",
        f"  projection {r['projected_from_cpu_s']:7.1f} s ({r['projected_from_cpu_s'] / 60:.1f} min)"
        f" from the runs' CPU time ({r['run_cpu_s_total'] / r['runs']:.2f} CPU s a run) over"
        f" {min(r['workers'], r['cores'])} workers with their cores ({cpu_verdict} the"
        f" {r['target_s'] / 60:.0f} min)",
    ])
