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

import sys
from collections.abc import Sequence

from rhex_mj.errors import ArgumentParser, positive_float, positive_int, run_cli
from rhex_mj.output import write_json
from rhex_mj.studies.benchmarks import sweep_benchmark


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
