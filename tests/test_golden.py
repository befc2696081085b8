"""Behaviour preserved across the layer move: today's outputs against the recordings in tests/golden.

``tests/golden/`` holds what main produced before ``rhex_mj`` was split into layers (its README
names the commit): the default missions' summaries and 100 Hz logs, and the example sweeps'
tables. The same commands run here and must give the same numbers. Only the fields below may
differ, each because an issue changed it on purpose; a run's own timing never compares.
"""

from __future__ import annotations

import csv
import gzip
import io
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from rhex_mj.missions.registry import run_mission

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = ROOT / "tests" / "golden"

TIMING = {"wall_time_s", "realtime_factor", "run_wall_s", "run_cpu_s", "worker", "run_id"}
"""How long a run took and where: never the same twice."""

CHANGED_ON_PURPOSE: dict[str, str] = {
    "sim_time_s": "issue 9 §2: a flying mission ends when its job is done, not at a fixed 30/16 s",
    "steps": "issue 9 §2: the mission ends when its job is done (fewer steps)",
    "final_x_m": "issue 9 §2: the pond ends 1.5 s after walking 1 m on, not at 30 s",
    "final_z_m": "issue 9 §2: read at the new end of the mission",
    "distance_m": "issue 9 §2: final_x_m - start x, at the new end",
    "max_abs_yaw_deg": "issue 9 §2: the maximum over a shorter log",
    "time_cap_s": "issue 9 §2: new, the mission's time cap (derived from the battery)",
    "ended_because": "issue 9 §2: new, job done / failure certain / time cap",
    "touchdown_speed_mps": "issue 9 §1: the sink speed in the physics step contact began, not a tick later",
    "touchdown_pitch_deg": "issue 9 §1: read in the physics step contact began",
    "touchdown_x_m": "issue 9 §1: the body's x at the contact's time (from the log), not at the tick",
    "landing_time_s": "issue 9 §1: the physics step contact began, not the next control tick",
    "airborne_s": "issue 9 §1: landing_time_s - takeoff_time_s (landing at the contact's step)",
    "flight_distance_m": "issue 9 §1: touchdown_x_m - the lift-off x",
    "max_abs_pitch_in_flight_deg": "issue 9 §1: the flight ends at the contact's step",
    "touchdown_impact_speed_mps": "issue 9 §1: new, the whole speed at first contact (a crash's impact)",
    "crashed": "issue 9 §1: new, the first contact after lift-off came before the descent",
    "design_fits": "issue 9 §6: new, the design table's fit rules applied to the flown design",
    "design_fit_reasons": "issue 9 §6: new, why the design does not fit (empty if it does)",
    "design_fit_reason": "issue 10: a sweep row's fit reasons in the words of the one rule set (hardware.fit)",
    "touchdown_margin_mps": "issue 9 §1: the sweeps' derived 1.5 - touchdown_speed_mps (the speed now read at contact)",
    "model": "issue 11: new, the robot model flown (planar / 3d)",
    "max_abs_roll_deg": "issue 11: new, |roll| over the run (0 in planar)",
    "max_abs_roll_in_flight_deg": "issue 11: new, |roll| from lift-off to touchdown (0 in planar)",
    "final_y_m": "issue 11: new, lateral position at the end (0 in planar)",
    "max_lateral_m": "issue 11: new, largest |y| (0 in planar)",
    "heading_error_deg": "issue 11: new, final yaw less the start's (planar: its yaw hinge's)",
    # issue 12: the battery pays for walking in the pond and wall too (hardware.charge.HipMeter,
    # as in the course); the flight is bit for bit the same, only the charge's account moves
    "battery_used_fraction": "issue 12: the fans' share plus the hips' energy / the packs' energy",
    "battery_left": "issue 12: 1 - battery_used_fraction, the hips' draw included",
    "battery_used": "issue 12: the log's charge used, the hips' draw included",
    "walking_energy_j": "issue 12: new, the hip motors' electrical energy (pond and wall)",
}
"""Field -> why it may differ from the recording (the issue that changed it)."""

SKIP = TIMING | set(CHANGED_ON_PURPOSE)


def same(a, b) -> bool:
    """Equal as recorded: numbers to 1e-9 relative (a reordered sum may move the last bits)."""
    try:
        fa, fb = float(a), float(b)
    except (TypeError, ValueError):
        return a == b
    if math.isnan(fa) or math.isnan(fb):
        return math.isnan(fa) and math.isnan(fb)
    return math.isclose(fa, fb, rel_tol=1e-9, abs_tol=1e-12)


def read_csv_gz(path: Path) -> list[dict]:
    with gzip.open(path, "rt", newline="") as f:
        return list(csv.DictReader(f))


def differences(now: dict, then: dict, where: str) -> list[str]:
    keys = (set(now) | set(then)) - SKIP
    return [f"{where}: {k} is {now.get(k)!r}, was {then.get(k)!r}"
            for k in sorted(keys) if not same(now.get(k), then.get(k))]


@pytest.mark.parametrize("name", ["ground", "pond", "wall"])
def test_default_mission_matches_its_recording(name, tmp_path):
    summary, log, _ = run_mission(name)
    then = json.loads((GOLDEN / "missions" / f"{name}.json").read_text())
    problems = differences(json.loads(json.dumps(summary)), then, f"{name} summary")

    log_path = tmp_path / "log.csv"
    log.write_csv(log_path)
    now_rows = list(csv.DictReader(io.StringIO(log_path.read_text())))
    then_rows = read_csv_gz(GOLDEN / "missions" / f"{name}.csv.gz")
    # A mission that now ends when its job is done is shorter: compare the time both ran.
    rows = min(len(now_rows), len(then_rows))
    assert rows > 0.5 * len(then_rows), f"{name}: the log has {len(now_rows)} rows, was {len(then_rows)}"
    columns = (set(now_rows[0]) & set(then_rows[0])) - SKIP
    for i in range(rows):
        bad = [c for c in columns if not same(now_rows[i][c], then_rows[i][c])]
        if bad:
            problems.append(f"{name} log row {i} (t = {then_rows[i]['t']} s): "
                            + ", ".join(f"{c} {now_rows[i][c]} was {then_rows[i][c]}" for c in sorted(bad)))
            break
    assert not problems, "\n".join(problems[:20])


def run_key(row: dict) -> tuple:
    """A run by what it is (mission, the sweep's variables, the Monte-Carlo seed), not by its id:
    the id hashes the mission file too, which the truth issue edited."""
    return (row["mission"], row.get("seed", ""),
            *sorted((k, row[k]) for k in row if "." in k and row[k] != ""))


CHANGED_IN_SWEEPS: dict[tuple[str, str], str] = {
    ("pond_width", "max_abs_pitch_deg"):
        "issue 9 §2: the pond ends 1.5 s after walking 1 m on; the old maximum came later in the walk",
    ("pond_width", "pitch_margin_deg"): "issue 9 §2: 30 - max_abs_pitch_deg, as above",
    **{("wall_height", f): "issue 9 §2: the 16 m walls now land (the mission lasts as long as its job; "
                           "it used to end at 16 s mid-descent)"
       for f in ("success", "failure_reason", "final_phase", "battery_used_fraction", "battery_left")},
    **{("wall_pitch_gains", f): "issue 9 §2: two slow-pitch runs that timed out at 16 s now fly on "
                                "(one lands, one crashes later)"
       for f in ("success", "failure_reason", "final_phase", "battery_used_fraction", "battery_left",
                 "max_leg_speed_rad_s", "max_abs_pitch_deg", "pitch_margin_deg")},
}
"""(Sweep, field) -> why that sweep's field may differ: the rows whose runs now last longer."""


SWEEPS = sorted(p.name.removesuffix(".csv.gz") for p in (GOLDEN / "sweeps").glob("*.csv.gz"))


@pytest.mark.slow
def test_example_sweeps_match_their_recordings(tmp_path):
    problems = []
    for name in SWEEPS:
        out = tmp_path / name
        proc = subprocess.run([sys.executable, "-m", "rhex_mj.sweep", str(ROOT / "missions" / "sweeps" / f"{name}.toml"),
                               "--workers", "2", "--out", str(out)],
                              capture_output=True, text=True, timeout=600)
        assert proc.returncode == 0, f"{name}: {proc.stderr[-1500:]}"
        with open(out / "table.csv", newline="") as f:
            now = {run_key(r): r for r in csv.DictReader(f)}
        then = {run_key(r): r for r in read_csv_gz(GOLDEN / "sweeps" / f"{name}.csv.gz")}
        assert set(now) == set(then), f"{name}: the runs differ: {sorted(set(now) ^ set(then))[:5]}"
        changed = {f for (sweep, f) in CHANGED_IN_SWEEPS if sweep == name}
        for key in sorted(then):
            problems += differences({k: v for k, v in now[key].items() if k not in changed},
                                    {k: v for k, v in then[key].items() if k not in changed},
                                    f"{name} run {key}")
    assert not problems, "\n".join(problems[:30])
