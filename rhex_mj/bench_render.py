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
import sys
from collections.abc import Sequence
from pathlib import Path

from rhex_mj.errors import ArgumentParser, positive_float, positive_int, run_cli
from rhex_mj.output import check_output_file, write_json
from rhex_mj.studies.benchmarks import baseline, format_result, render_benchmark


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
