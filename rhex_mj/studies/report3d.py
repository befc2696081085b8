"""The report's 3D sections: what the planar model hides, and the 3D wall's Monte-Carlo verdict.

``rhex_mj.studies.report.build_report`` appends these to ``renders/REPORT.md``:

- ``planar_hides_section``: ``studies.planar_hides``'s figures (time to 30 deg of roll from a
  2 mm lateral centre-of-mass offset, a 2 m/s crosswind and a 2 deg initial roll with no roll
  actuator; the open-loop walk's drift and heading error over 30 s; the legs spun left against
  right in zero gravity) and the roll actuators' authority, mass and cost, with the legs' roll
  set against the notes' earlier reading (``shared/BEYOND-NOTES.md``: about +/-4 deg and
  0.5 deg/s). That drift depends on the window it is fitted over: ``leg_roll_by_window`` fits it
  over windows of several lengths, which shows the 0.5 deg/s to be a short window's reading of
  the oscillation;
- ``robustness_section``: the shipped sweep ``missions/sweeps/wall_3d_robustness.toml``'s
  success rates with their Wilson intervals, read from its ``summary.json`` copied under
  ``renders/wall_3d_robustness/`` (the sweep takes minutes: the report does not rerun it).
"""

from __future__ import annotations

import json
from pathlib import Path

from rhex_mj.hardware.design import selected_design
from rhex_mj.hardware.parts import Design
from rhex_mj.studies.planar_hides import legs_in_the_air, markdown, planar_hides, roll_actuators

NOTES_LEG_ROLL_DEG = 4.0
NOTES_LEG_DRIFT_DEGPS = 0.5
"""The notes' earlier zero-gravity reading of the legs' roll (shared/BEYOND-NOTES.md, "3D")."""
DRIFT_WINDOWS_S = (1.5, 3.0, 10.0, 30.0)
"""Run lengths the legs' roll drift is fitted over (each fit from 1 s to the end of its run)."""
ROBUSTNESS_DIR = "wall_3d_robustness"
"""Where under renders/ the 3D wall's Monte-Carlo summary is kept."""


def leg_roll_by_window(design: Design | None = None,
                       windows_s: tuple[float, ...] = DRIFT_WINDOWS_S) -> list[dict]:
    """The legs spun left against right in zero gravity, run for each length of ``windows_s``:
    the roll drift fitted from 1 s to the end, the oscillation about it, the largest roll."""
    design = design or selected_design()
    return [legs_in_the_air(design, seconds) for seconds in windows_s]


def planar_hides_section(figures: dict | None = None, actuators: list[dict] | None = None,
                         windows: list[dict] | None = None) -> str:
    """The REPORT.md section "What the planar model hides" (figures computed when not given)."""
    figures = figures if figures is not None else planar_hides()
    actuators = actuators if actuators is not None else roll_actuators()
    windows = windows if windows is not None else leg_roll_by_window()
    lr = figures["legs_left_against_right"]
    lines = [markdown(figures, actuators).rstrip("\n"), ""]
    lines += [
        f"Against the notes' earlier reading (`shared/BEYOND-NOTES.md`: about +/-"
        f"{NOTES_LEG_ROLL_DEG:.0f} deg and {NOTES_LEG_DRIFT_DEGPS} deg/s of drift): the "
        "oscillation "
        f"is of that size (+/-{lr['roll_oscillation_deg']:.1f} deg here), but the drift is not a "
        f"drift. Fitted from 1 s to the end of runs of different lengths:",
        "",
        "| run s | roll drift deg/s | oscillation +/- deg | largest roll deg |",
        "|---|---|---|---|",
    ]
    lines += [f"| {w['seconds']:g} | {w['roll_drift_degps']:+.3f} | "
              f"{w['roll_oscillation_deg']:.2f} | {w['max_abs_roll_deg']:.2f} |" for w in windows]
    longest = max(windows, key=lambda w: w["seconds"])
    lines += [
        "",
        "A short fit reads the oscillation's slope as a drift (near the notes' 0.5 deg/s over "
        f"half a second); over {longest['seconds']:g} s the roll stays within "
        f"{longest['max_abs_roll_deg']:.1f} deg and the fitted drift is "
        f"{longest['roll_drift_degps']:+.3f} deg/s: the legs' offset centres of mass circle once "
        "a turn and their roll momentum averages out. Spinning the legs is no roll actuator in "
        "the air; the vanes or the slider above are.",
        "",
    ]
    return "\n".join(lines)


def robustness_section(renders_dir: str | Path) -> str:
    """The 3D wall's Monte-Carlo success rates from ``renders_dir/wall_3d_robustness/``'s
    ``rates.json`` (written by ``rhex_mj.studies.robustness3d``), or a line saying how to make
    them when it is not there."""
    folder = Path(renders_dir) / ROBUSTNESS_DIR
    path = folder / "rates.json"
    head = ["## The 3D wall in a random world (Monte Carlo)", ""]
    if not path.is_file():
        return "\n".join(head + [
            f"(not measured yet: run `python -m rhex_mj.studies.robustness3d`, which runs "
            f"`missions/sweeps/wall_3d_robustness.toml` and writes {ROBUSTNESS_DIR}/rates.json)",
            ""])
    data = json.loads(path.read_text())
    lines = head + [data["description"], "",
                    "| roll control | runs | successes | success rate | Wilson 95 % interval |",
                    "|---|---|---|---|---|"]
    for r in data["rates"]:
        lines.append(f"| {r['roll_control']} | {r['runs']} | {r['successes']} | "
                     f"{100 * r['rate']:.1f} % | {100 * r['low']:.1f}-{100 * r['high']:.1f} % |")
    for r in data["rates"]:
        if r["successes"] and r.get("worst_in_flight_roll_deg") is not None:
            lines += ["", f"With {r['roll_control']}, over all {r['runs']} runs: |roll| in flight "
                      f"at most {r['worst_in_flight_roll_deg']:.1f} deg, touchdown at most "
                      f"{r['worst_touchdown_mps']:.2f} m/s."]
        if r["failures"]:
            reasons = "; ".join(f"{n} x {why}" for why, n in r["failures"])
            lines += ["", f"Failures with {r['roll_control']}: {reasons}; "
                      f"{r['failed_after_touchdown']} of {r['runs'] - r['successes']} after "
                      "touchdown (the failure's time past the landing time); the failed runs' "
                      f"worst in-flight roll {r['failed_worst_in_flight_roll_deg']:.1f} deg"
                      + (f", worst touchdown {r['failed_worst_touchdown_mps']:.2f} m/s."
                         if r["failed_worst_touchdown_mps"] is not None else ".")]
    vanes = [r for r in data["rates"] if r["roll_control"] != "none"]
    if vanes:
        lines += ["", "Successes by the size of the lateral centre-of-mass error:", "",
                  "| \\|offset\\| mm | " + " | ".join(r["roll_control"] for r in data["rates"])
                  + " |", "|---|" + "---|" * len(data["rates"])]
        for i, b in enumerate(data["rates"][0]["by_offset"]):
            cells = [f"{r['by_offset'][i]['successes']}/{r['by_offset'][i]['runs']}"
                     for r in data["rates"]]
            lines.append(f"| {b['offset_mm'][0]:g}-{b['offset_mm'][1]:g} | " + " | ".join(cells)
                         + " |")
    lines += ["", f"Run time: {data['wall_time_s']:.0f} s for {data['total_runs']} runs on "
              f"{data['workers']} workers ({data['machine']}). Table: "
              f"[{ROBUSTNESS_DIR}/summary.md]({ROBUSTNESS_DIR}/summary.md).", ""]
    return "\n".join(lines)
