"""How sweeps scale: ``python -m rhex_mj.bench_sweep [--mission wall] [--runs 16] [--workers 1 2]``.

Runs the same mission ``--runs`` times through the sweep's process pool with 1, 2, ... workers
and reports runs per second (pool start-up included: it is what a user waits for) and the
speed-up over one worker; target >= 1.8x from 1 to 2 workers on the 2-core machine. Then the
per-run overhead, against a whole run of the mission:
- ``setup_s``: a warm run's time outside the simulation loop (model copy from the cache,
  building the Simulation and controllers, judging) = the row's run_wall_s - summary wall_time_s;
- ``first_run_extra_s``: what a worker's first run costs more (imports, first compile);
- ``startup_s``: starting a worker until it can take a run (measured: time to the first row
  minus that run's own time); the first pool's includes starting the forkserver, which imports
  the missions once, and is the one the overhead counts (later pools reuse the server).
``overhead_fraction`` = (setup + (start-up + first-run extra) / runs per worker) / run time, with
the largest start-up and first-run extra seen;
target < 10 % of a wall-mission run. These machines are noisy (and shared): the load average
at the start is reported beside the numbers, and ``cores_used`` (the runs' CPU seconds over the
pool's wall seconds) says how much CPU the workers actually got; ``speedup_per_core_1_to_2``
divides that out (1.0: nothing lost to running in parallel).
"""

from __future__ import annotations

import os
import statistics
import sys
import time
from collections.abc import Sequence

from rhex_mj.errors import ArgumentParser, positive_float, positive_int, run_cli
from rhex_mj.missions.registry import MISSIONS
from rhex_mj.output import write_json
from rhex_mj.studies.sweep import run_local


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


def main(argv: Sequence[str] | None = None) -> int:
    p = ArgumentParser(prog="python -m rhex_mj.bench_sweep", description=__doc__.splitlines()[0])
    p.add_argument("--mission", help="mission to run (default: wall, else ground)")
    p.add_argument("--runs", type=positive_int, default=16, help="runs per pool (default 16)")
    p.add_argument("--workers", type=positive_int, nargs="+", default=[1, 2],
                   help="pool sizes (default: 1 2)")
    p.add_argument("--seconds", type=positive_float, help="simulated seconds a run (default: the mission's)")
    p.add_argument("--json", metavar="PATH", help="write the results as JSON")
    args = p.parse_args(argv)
    r = sweep_benchmark(args.mission, args.runs, args.workers, args.seconds)
    print(f"{r['mission']}: {r['runs']} runs a pool, {r['cores']} cores, load average "
          f"{r['load_average_at_start']} at the start")
    for pool in r["pools"]:
        print(f"  {pool['workers']} worker(s): {pool['runs_per_s']:.2f} runs/s ({pool['wall_s']:.1f} s), "
              f"run {pool['run_s']:.3f} s (loop {pool['loop_s']:.3f} s, setup {pool['setup_s'] * 1e3:.1f} ms), "
              f"worker start-up {pool['startup_s']:.2f} s, first run +{pool['first_run_extra_s']:.2f} s, "
              f"cores used {pool['cores_used']:.2f}")
    for key, value in r.items():
        if key.startswith("speedup_per_core"):
            print(f"  {key}: {value:.2f} (1.0: the pool loses nothing to parallelism)")
        elif key.startswith("speedup"):
            print(f"  {key}: {value:.2f}x (target >= 1.8x for 1 -> 2)")
    print(f"  overhead a run: setup {r['setup_fraction']:.1%} of a run (model from the cache, build, judge);"
          f" start-up {r['cold_startup_s']:.2f} s once a sweep (= {r['startup_in_runs']:.1f} runs);"
          f" together {r['overhead_fraction']:.1%} over these {r['runs']} runs,"
          f" {r['overhead_fraction_100_runs']:.1%} over 100 (target < 10 %)")
    if args.json:
        write_json(args.json, r)
    return 0


if __name__ == "__main__":
    sys.exit(run_cli(main))
