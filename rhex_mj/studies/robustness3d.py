"""The 3D wall's Monte Carlo, run and kept: ``python -m rhex_mj.studies.robustness3d``.

Runs the shipped sweep ``missions/sweeps/wall_3d_robustness.toml`` (the 3D wall in random
worlds: wind 0-3 m/s from any direction with gusts, a lateral centre-of-mass error within
+/-5 mm, an initial roll within +/-5 deg (``start.roll_deg``), thrust scatter; the same
draws with the exit vanes and with no roll control) through the sweep engine (``--workers``,
``--resume`` as
``python -m rhex_mj.sweep``), then writes under ``renders/wall_3d_robustness/``:

- ``rates.json``: per ``design.roll_control``, runs, successes, the success rate with its 95 %
  Wilson interval (``studies.statistics.wilson_interval``) and the failures counted by reason
  (``studies.summary.reason_kind``), with the sweep's wall time, which ``python -m
  rhex_mj.report`` turns into a REPORT.md section (``studies.report3d.robustness_section``);
- ``summary.md``: the sweep's own summary, copied.

The success criteria are the mission file's, as the sweep runs them; nothing here judges.
"""

from __future__ import annotations

import json
import os
import platform
import re
import shutil
import sys
from collections import Counter
from collections.abc import Sequence
from pathlib import Path

from rhex_mj.errors import ArgumentParser, positive_int, run_cli
from rhex_mj.output import write_json
from rhex_mj.paths import RENDERS_DIR
from rhex_mj.studies.report3d import ROBUSTNESS_DIR
from rhex_mj.studies.statistics import wilson_interval
from rhex_mj.studies.summary import reason_kind
from rhex_mj.studies.sweep import load_sweep, sweep

SWEEP_FILE = Path(__file__).resolve().parents[2] / "missions" / "sweeps" / "wall_3d_robustness.toml"
SPLIT_BY = "design.roll_control"
TARGET_RATE, TARGET_LOW = 0.95, 0.90
"""Issue 11's target for the vanes: >= 95 % success, the Wilson lower bound >= 90 %."""


OFFSET_KEY = "design.com_offset_y_m"
OFFSET_BINS_MM = (0.0, 1.0, 2.0, 3.0, 4.0, 5.0)
"""|lateral centre-of-mass error| bins (mm) the success rate is also counted over."""
_AT_T = re.compile(r"at t = ([0-9.]+) s")


def _failure_time_s(row: dict) -> float | None:
    match = _AT_T.search(str(row.get("failure_reason") or ""))
    return float(match.group(1)) if match else None


def _worst(rows: Sequence[dict], key: str) -> float | None:
    values = [float(r[key]) for r in rows if r.get(key) not in (None, "")]
    return max(values) if values else None


def by_offset(group: Sequence[dict]) -> list[dict]:
    """Successes per bin of |design.com_offset_y_m| (``OFFSET_BINS_MM``)."""
    out = []
    for low, high in zip(OFFSET_BINS_MM, OFFSET_BINS_MM[1:]):
        inside = [r for r in group if low <= 1000 * abs(float(r.get(OFFSET_KEY) or 0.0)) < high
                  or (high == OFFSET_BINS_MM[-1] and 1000 * abs(float(r.get(OFFSET_KEY) or 0.0))
                      == high)]
        out.append({"offset_mm": [low, high], "runs": len(inside),
                    "successes": sum(1 for r in inside if r.get("success"))})
    return out


def rates(rows: Sequence[dict], split_by: str = SPLIT_BY) -> list[dict]:
    """Success rate and Wilson 95 % interval of the rows, per value of ``split_by``; the failures
    by reason, how many came after touchdown (the reason's time past ``landing_time_s``), the
    worst in-flight roll and touchdown speed of the failed runs and of all, successes by offset
    bin."""
    groups: dict[str, list[dict]] = {}
    for row in rows:
        groups.setdefault(str(row.get(split_by)), []).append(row)
    out = []
    for name, group in sorted(groups.items()):
        k, n = sum(1 for r in group if r.get("success")), len(group)
        low, high = wilson_interval(k, n)
        failures = Counter(reason_kind(r) for r in group if not r.get("success"))
        failed = [r for r in group if not r.get("success")]
        after = [r for r in failed if r.get("landing_time_s") not in (None, "")
                 and _failure_time_s(r) is not None
                 and _failure_time_s(r) >= float(r["landing_time_s"])]

        out.append({"roll_control": name, "runs": n, "successes": k, "rate": k / n if n else 0.0,
                    "low": low, "high": high, "failures": failures.most_common(),
                    "failed_after_touchdown": len(after),
                    "failed_worst_in_flight_roll_deg": _worst(failed, "max_abs_roll_in_flight_deg"),
                    "failed_worst_touchdown_mps": _worst(failed, "touchdown_speed_mps"),
                    "by_offset": by_offset(group),
                    "worst_in_flight_roll_deg": _worst(group, "max_abs_roll_in_flight_deg"),
                    "worst_touchdown_mps": _worst(group, "touchdown_speed_mps"),
                    "meets_target": bool(n and k / n >= TARGET_RATE and low >= TARGET_LOW)})
    return out


def keep(result, renders_dir: Path, workers: int) -> Path:
    """Write ``rates.json`` and copy the sweep's ``summary.md`` under ``renders_dir``."""
    folder = Path(renders_dir) / ROBUSTNESS_DIR
    folder.mkdir(parents=True, exist_ok=True)
    description = (f"`{SWEEP_FILE.relative_to(SWEEP_FILE.parents[2]).as_posix()}`: the 3D wall "
                   "(`robot.model = \"3d\"`), each draw flown with the exit vanes and with no roll "
                   "control; the success criteria are the wall mission's (|roll| in flight, "
                   "touchdown speed, pitch, landing on the top). Target for the vanes: >= "
                   f"{100 * TARGET_RATE:.0f} % with the Wilson lower bound >= "
                   f"{100 * TARGET_LOW:.0f} %.")
    timing = {"ran": result.ran, "wall_time_s": result.wall_s, "workers": workers,
              "machine": f"{os.cpu_count()} cores, {platform.machine()}"}
    old = folder / "rates.json"
    if result.ran == 0 and old.is_file():  # a resume that ran nothing: keep the run's timing
        before = json.loads(old.read_text())
        if before.get("total_runs") == len(result.rows):
            timing = {k: before[k] for k in timing}
    data = {"description": description, "total_runs": len(result.rows), **timing,
            "rates": rates(result.rows)}
    path = write_json(folder / "rates.json", data, "the Monte-Carlo rates")
    summary = Path(result.out) / "summary.md"
    if summary.is_file():  # with the plots it shows
        shutil.copyfile(summary, folder / "summary.md")
        for plot in re.findall(r"\]\(([\w.-]+\.png)\)", summary.read_text()):
            if (Path(result.out) / plot).is_file():
                shutil.copyfile(Path(result.out) / plot, folder / plot)
    return path


def main(argv: Sequence[str] | None = None) -> int:
    p = ArgumentParser(prog="python -m rhex_mj.studies.robustness3d",
                       description="Run the 3D wall's Monte-Carlo sweep and keep its rates.")
    p.add_argument("--sweep", type=Path, default=SWEEP_FILE, help="the sweep file")
    p.add_argument("--out", type=Path, default=Path("sweeps") / "wall_3d_robustness",
                   help="the sweep's results folder")
    p.add_argument("--renders", type=Path, default=RENDERS_DIR, help="where rates.json goes")
    p.add_argument("--workers", type=positive_int, default=2, help="worker processes")
    p.add_argument("--resume", action="store_true", help="finish the sweep already in --out")
    args = p.parse_args(argv)
    spec = load_sweep(args.sweep)
    result = sweep(spec, args.out, workers=args.workers, resume=args.resume,
                   progress=sys.stderr.isatty())
    path = keep(result, args.renders, args.workers)
    for r in rates(result.rows):
        print(f"{r['roll_control']:6s} {r['successes']}/{r['runs']} = {100 * r['rate']:.1f} % "
              f"(Wilson 95 %: {100 * r['low']:.1f}-{100 * r['high']:.1f} %)")
    print(f"{len(result.rows)} runs, {result.ran} run now in {result.wall_s:.0f} s; wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(run_cli(main))
