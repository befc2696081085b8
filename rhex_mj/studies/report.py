"""The report: every figure the thesis states (its chapters 3 and 4) beside ours, with the difference.

``build_report`` runs what it needs (free-leg laps, the flight tests of options 1-7, the design
table, the missions) and writes ``renders/REPORT.md`` with its plots under ``renders/report/``.
The command is ``python -m rhex_mj.report`` (``rhex_mj/report.py``). The design pictures are
``rhex_mj.media``'s stills (offscreen GL chosen there, no environment variable set here).
The 3D sections at the end (what the planar model hides, the 3D wall's Monte Carlo) are
``rhex_mj.studies.report3d``'s.

The comparison table is a list of rows built by the functions in ``ROW_BUILDERS``, each taking
the shared ``Context`` (which runs and caches the simulations) and returning ``Row`` objects.
To add a comparison, write one such function and append it to ``ROW_BUILDERS``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import mujoco

from rhex_mj.errors import RhexError
from rhex_mj.hardware.design import CRITERIA, Design, build_spec, design_rows, markdown_table, select
from rhex_mj.hardware.endurance import thesis_factor
from rhex_mj.media.plots import design_figure, flight_figures
from rhex_mj.media.video import QUALITY, VideoSettings, still
from rhex_mj.missions.flight_test import run_flight
from rhex_mj.missions.ground import free_leg_lap_s
from rhex_mj.missions.registry import MISSIONS, run_mission
from rhex_mj.output import atomic_write_text
from rhex_mj.paths import RENDERS_DIR, SCENE_XML
from rhex_mj.physics.model import compile_spec
from rhex_mj.physics.sim import Simulation
from rhex_mj.studies.report3d import planar_hides_section, robustness_section

Value = float | int | str | bool | None


@dataclass
class Row:
    """One figure: what the thesis says beside what we get."""

    section: str
    quantity: str
    thesis: Value
    ours: Value
    unit: str = ""
    note: str = ""
    digits: int = 2

    def _fmt(self, v: Value) -> str:
        if v is None:
            return "-"
        if isinstance(v, bool):
            return "yes" if v else "no"
        if isinstance(v, (int, float)):
            return f"{v:.{self.digits}f}" + (f" {self.unit}" if self.unit else "")
        return str(v)

    @property
    def thesis_text(self) -> str:
        return self._fmt(self.thesis)

    @property
    def ours_text(self) -> str:
        return self._fmt(self.ours)

    @property
    def difference(self) -> str:
        """ours - thesis (and in %) for numbers; same/differs for words and yes/no."""
        a, b = self.thesis, self.ours
        if a is None or b is None:
            return "-"
        if isinstance(a, bool) or isinstance(b, bool) or isinstance(a, str) or isinstance(b, str):
            return "same" if a == b else "differs"
        diff = b - a
        pct = f" ({diff / a * 100:+.0f} %)" if a else ""
        return f"{diff:+.{self.digits}f}{pct}"


# -- measurements ---------------------------------------------------------------------------------

def design_picture(design, path: Path, width: int = 800, height: int = 450) -> Path:
    """A still of ``design`` standing on the floor, body shell see-through (fans and packs show).

    Built from the scene XML with the design applied, plus a camera aimed at the torso; the
    rendering itself is ``rhex_mj.render``'s.
    """
    spec, _ = build_spec(design, SCENE_XML)
    shell = spec.geom("shell")
    if shell is not None:
        shell.rgba = [0.75, 0.78, 0.82, 0.3]
    spec.worldbody.add_camera(name="design_view", pos=[0.42, -0.46, 0.34],
                              mode=mujoco.mjtCamLight.mjCAMLIGHT_TARGETBODY, targetbody="torso")
    sim = Simulation(compile_spec(spec, "design picture"))
    settings = VideoSettings(width=width, height=height, camera="design_view", quality=QUALITY,
                             caption=False)
    return still(sim, path, settings)


@dataclass
class Context:
    """Runs each simulation the rows need once, and remembers it."""

    figures_dir: Path | None = None
    _flights: dict = field(default_factory=dict)
    _design: tuple | None = None
    _laps: dict = field(default_factory=dict)
    _missions: dict = field(default_factory=dict)
    figures: list[tuple[str, Path]] = field(default_factory=list)  # (caption, path)

    def flight(self, option: int, rear_throttle: float = 1.0) -> dict:
        key = (option, rear_throttle)
        if key not in self._flights:
            summary, log, _ = run_flight(option, rear_throttle)
            self._flights[key] = summary
            if self.figures_dir is not None:
                which = ("x", "z", "pitch", "yaw") if rear_throttle != 1.0 else ("z", "yaw")
                for path in flight_figures(log, summary, self.figures_dir, which):
                    self.figures.append((f"option {option}" + (f", rear {rear_throttle:g}"
                                                               if rear_throttle != 1.0 else ""), path))
        return self._flights[key]

    def mission(self, name: str) -> dict:
        """The mission's summary (run once, headless, as ``python -m rhex_mj.mission NAME``)."""
        if name not in self._missions:
            self._missions[name] = run_mission(name)[0]
        return self._missions[name]

    def design(self) -> tuple[list[dict], dict]:
        if self._design is None:
            rows = design_rows()
            self._design = (rows, select(rows))
        return self._design

    def lap(self, torque_nm: float) -> tuple[float, float]:
        if torque_nm not in self._laps:
            self._laps[torque_nm] = free_leg_lap_s(torque_nm)
        return self._laps[torque_nm]


# -- the rows, section by section -----------------------------------------------------------------

def ground_rows(ctx: Context) -> list[Row]:
    """§4: the free leg's laps (the thesis's ground-model figure: about 1 s at 0.005 N m, 2 s at
    0.001 N m). A C-leg is half a planar leg: same lap time as the pair."""
    fast, inertia = ctx.lap(0.005)
    slow, _ = ctx.lap(0.001)
    note = (f"thesis: a lap in its scripted ground model; ours: one free C-leg in MuJoCo, "
            f"I_hip = {inertia:.3e} kg m², sqrt(4 pi I / tau) = "
            f"{math.sqrt(4 * math.pi * inertia / 0.005):.2f} s")
    return [Row("§4 ground", "free-leg lap, 0.005 N·m", 1.0, fast, "s", note),
            Row("§4 ground", "free-leg lap, 0.001 N·m", 2.0, slow, "s",
                f"t = {math.sqrt(4 * math.pi * inertia / 0.001):.2f} s by the formula"),
            Row("§4 ground", "lap ratio 0.001 : 0.005 N·m", 2.0, slow / fast, "",
                "constant torque: sqrt(5) = 2.24; the thesis's 1 s vs 2 s rounds it")]


def walk_rows(ctx: Context) -> list[Row]:
    """§4: the walk's settled speed. The thesis scripts a 1.5 N stance push; ours is contact."""
    s = ctx.mission("ground")
    return [Row("§4 ground", "walking speed, settled", 0.8, s["mean_speed_mps"], "m/s",
                f"mean over the last 10 s of a 30 s walk; Buehler clock, contact-driven; "
                f"max |pitch| {s['max_abs_pitch_deg']:.1f}°")]


def mission_rows(ctx: Context) -> list[Row]:
    """Thesis chapter 4: what the thesis reports of the pond and wall flights."""
    rows: list[Row] = []
    if "pond" in MISSIONS:
        s = ctx.mission("pond")
        rows += [Row("§8 pond", "crossed and landed on the far bank", True, bool(s["success"]), "",
                     s["failure_reason"] or "the thesis stops at 'passed over'"),
                 Row("§8 pond", "time airborne", 8.0, s.get("airborne_s"), "s", "thesis: about 10 s to 18 s"),
                 Row("§8 pond", "distance covered in the air", 12.0, s.get("flight_distance_m"), "m",
                     "our pilot lands 3 m past the far edge"),
                 Row("§8 pond", "peak height", 10.0, s.get("max_height_m"), "m",
                     "thesis: above 10 m; ours cruises 3 m up by choice (pond.toml); "
                     "pilot.cruise_height_m=10 flies the thesis's 10 m and still lands")]
    if "wall" in MISSIONS:
        s = ctx.mission("wall")
        rows += [Row("§8 wall", "passed over the 7 m wall", True, bool(s["success"]), "",
                     s["failure_reason"] or "and landed on its top"),
                 Row("§8 wall", "peak height", 7.0, s.get("max_height_m"), "m", "thesis: climbs above 7 m")]
    return rows


def flight_rows(ctx: Context) -> list[Row]:
    """Thesis §3.3.5-3.3.6: what each free-air test does."""
    rows: list[Row] = []
    for option in (1, 2):
        s = ctx.flight(option)
        rows += [
            Row("§5 flight", f"option {option}: lifts off", False, s["lifts_off"],
                note=f"thrust {s['thrust_n']:.1f} N < weight {s['weight_n']:.1f} N"),
            Row("§5 flight", f"option {option}: time to 45° yaw", 0.5, s["t_yaw45_s"], "s",
                f"thesis: 'almost 0.5 s', 'less than 0.5 s'; analytic sqrt(pi I / 2 tau) = "
                f"{s['t_yaw45_analytic_s']:.3f} s with I = {s['yaw_inertia_kgm2']:.4f} kg m²"),
        ]
    for option, stated in ((1, 110.0), (2, 102.0)):
        s = ctx.flight(option)
        rows.append(Row("§5 flight", f"option {option}: total rotation in 10 s", stated,
                        s["max_abs_yaw_deg"] / 360.0, "turns",
                        "the thesis gives no unit; read as turns (its ratio 110 : 102 matches "
                        "ours); its own 45° at ~0.5 s would give ~50 turns", digits=1))
    s1 = ctx.flight(1)
    rows.append(Row("§5 flight", "option 1: yaw turned in the first second", 1000.0,
                    abs(s1["yaw_1s_deg"]), "deg",
                    "thesis: 'rotates 1000 degrees (about 3 full rotations) in 1 second'; "
                    f"constant torque gives tau t²/2I = "
                    f"{math.degrees(abs(s1['yaw_torque_nm']) / s1['yaw_inertia_kgm2'] / 2):.0f}°",
                    digits=0))
    s = ctx.flight(3)
    rows += [Row("§5 flight", "option 3, equal throttles: lifts off", True, s["lifts_off"]),
             Row("§5 flight", "option 3, equal throttles: max |pitch|", 0.0, s["max_abs_pitch_deg"],
                 "deg", digits=3),
             Row("§5 flight", "option 3, equal throttles: max |yaw|", 0.0, s["max_abs_yaw_deg"],
                 "deg", digits=3)]
    s = ctx.flight(3, 0.995)
    rows += [Row("§5 flight", "option 3, rear at 0.995: time to 90° pitch", 3.0, s["t_pitch90_s"],
                 "s", f"constant-torque estimate sqrt(pi I / tau) = {s['t_pitch90_analytic_s']:.2f} s; "
                      "drag through the CoM offset speeds it up"),
             Row("§5 flight", "option 3, rear at 0.995: reaches 45° yaw", False,
                 s["t_yaw45_s"] is not None, note=f"max |yaw| {s['max_abs_yaw_deg']:.1f}° (the thesis "
                 "also says 'total rotation ... zero'; our rotors' torque difference does yaw it)")]
    for option in (4, 5, 6, 7):
        s = ctx.flight(option)
        rows += [Row("§5 flight", f"option {option}: lifts off", True, s["lifts_off"],
                     note=f"rise in 10 s {s['z_end_m']:.0f} m (m z'' equation: "
                          f"{s['z_end_analytic_m']:.0f} m)"),
                 Row("§5 flight", f"option {option}: max |yaw|", 0.0, s["max_abs_yaw_deg"], "deg",
                     digits=3)]
    return rows


def endurance_rows(ctx: Context) -> list[Row]:
    """Thesis §3.4-3.5: Table 3.14 beside the thesis's own formula and the P/V estimate."""
    rows_, _ = ctx.design()
    out = []
    for r in rows_:
        if r["option"] < 5:
            continue
        thesis = r["endurance_thesis_s"] if r["thesis_verdict"] is None else r["thesis_verdict"]
        if thesis == "not suitable":
            ours_verdict = "not suitable" if not r["suitable"] else "suitable"
            out.append(Row("§6 endurance", f"option {r['option']}, battery {r['battery']}", thesis,
                           ours_verdict, note=r["reason"]))
        else:
            p = r["endurance_power_s"]
            out.append(Row("§6 endurance", f"option {r['option']}, battery {r['battery']}: "
                           "full-throttle life", thesis, r["endurance_s"], "s",
                           f"eq. 50-52 as written; from P/V: {p:.0f} s" if p else "", digits=0))
    return out


def selection_rows(ctx: Context) -> list[Row]:
    """Thesis Table 3.15: the selection and its figures."""
    rows_, s = ctx.design()
    cheapest = min((r for r in rows_ if r["suitable"] and r["cost_eur"] is not None),
                   key=lambda r: r["cost_eur"])
    return [
        Row("§7 selection", "propulsion option", "6", str(s["option"]), note="derived from the criteria"),
        Row("§7 selection", "battery", "1", str(s["battery"])),
        Row("§7 selection", "thrust capacity", 5.88, s["thrust_kgf"], "kgf"),
        Row("§7 selection", "mission time (full throttle)", 67.0, s["endurance_s"], "s",
            "ours: eq. 50-52 as written (see §6)", digits=0),
        Row("§7 selection", "total cost", 454.0, s["cost_eur"], "€",
            f"fan set's Total Cost once + 2 packs; paying both pieces: {s['cost_all_pieces_eur']:.0f} €",
            digits=0),
        Row("§7 selection", "total weight (component sum: body + fans + packs)", 4.52,
            s["component_sum_kg"], "kg"),
        Row("§7 selection", "total weight (with the six legs)", 4.52, s["mass_kg"], "kg"),
        Row("§7 selection", "cheapest suitable setup", "option 6, battery 1",
            f"option {cheapest['option']}, battery {cheapest['battery']}",
            note=f"{cheapest['cost_eur']:.0f} € vs 454 €: option 7 is cheaper (Table 3.9: 262 €) but "
                 "heavier; the thesis's 'cheapest' holds only by mass"),
    ]


ROW_BUILDERS: list[Callable[[Context], list[Row]]] = [ground_rows, walk_rows, flight_rows,
                                                       endurance_rows, selection_rows, mission_rows]
"""Each builder makes one section's rows; append your own to extend the report."""


# -- writing --------------------------------------------------------------------------------------

def rows_markdown(rows: Sequence[Row]) -> str:
    def cell(text: str) -> str:
        return text.replace("|", "\\|")

    lines = ["| section | quantity | thesis | ours | difference | note |", "|---|---|---|---|---|---|"]
    for r in rows:
        lines.append("| " + " | ".join(cell(c) for c in (r.section, r.quantity, r.thesis_text,
                                                          r.ours_text, r.difference, r.note)) + " |")
    return "\n".join(lines)


def flight_table(ctx: Context) -> str:
    lines = ["| option | layout | throttles | mass kg | thrust N | rise in 10 s m | m z'' equation m "
             "| 45° yaw s | 90° pitch s | max yaw ° | max pitch ° |", "|" + "---|" * 11]
    for (option, rear), s in sorted(ctx._flights.items()):
        def f(v, spec=".2f"):
            return "-" if v is None else format(v, spec)

        lines.append(f"| {option} | {s['layout']} | {'/'.join(f'{u:g}' for u in s['throttles'])} | "
                     f"{s['mass_kg']:.3f} | {s['thrust_n']:.1f} | {s['z_end_m']:.2f} | "
                     f"{f(s['z_end_analytic_m']) if s['vertical_only'] else 'n/a (pitches)'} | "
                     f"{f(s['t_yaw45_s'], '.3f')} | {f(s['t_pitch90_s'])} | "
                     f"{s['max_abs_yaw_deg']:.1f} | {s['max_abs_pitch_deg']:.1f} |")
    return "\n".join(lines)


def build_report(out_dir: str | Path = RENDERS_DIR,
                 builders: Sequence[Callable[[Context], list[Row]]] | None = None,
                 pictures: bool = True, sections_3d: bool = True) -> Path:
    """Run everything, write ``out_dir/REPORT.md`` and its PNGs; returns the report's path.

    ``sections_3d``: append ``studies.report3d``'s sections (what the planar model hides, the 3D
    wall's Monte-Carlo rates as last measured under ``out_dir``)."""
    out_dir = Path(out_dir)
    fig_dir = out_dir / "report"
    fig_dir.mkdir(parents=True, exist_ok=True)  # an unwritable folder fails now, not after the runs
    ctx = Context(figures_dir=fig_dir)

    def rel(p: Path) -> str:
        return p.relative_to(out_dir).as_posix()

    rows: list[Row] = []
    for build in builders if builders is not None else ROW_BUILDERS:
        rows += build(ctx)
    design_rows_, selected = ctx.design()
    design_png = design_figure(design_rows_, selected, fig_dir / "design_table.png")
    factors = thesis_factor()
    shots: list[str] = []
    if pictures:
        for caption, design, name in (
                (f"selected: option {selected['option']}, battery {selected['battery']}",
                 selected["design"], "design_selected.png"),
                ("option 3 tandem (rotor discs drawn)", Design.of(3, 1), "design_option3.png")):
            try:
                shots.append(f"![{caption}]({rel(design_picture(design, fig_dir / name))})")
            except RhexError as exc:  # no offscreen GL here: the report still gets written
                shots.append(f"(picture of {caption} skipped: {exc})")

    md = ["# rhex-mj: the thesis's figures beside ours", "",
          "Generated by `python -m rhex_mj.report` (do not edit by hand: run it again). "
          "Source: the thesis *Parametric Design Analysis of Hybrid RHex Robot*.", "",
          *shots, "",
          "## Every stated figure", "", rows_markdown(rows), "",
          "## Free-air flight tests (thesis §3.3.5-3.3.6)", "",
          "The thesis's robot (Table 3.2, no fan or battery mass), full throttle for 10 s in free "
          "air, legs held at the trim angle that puts the CoM on the thrust line.", "",
          flight_table(ctx), ""]
    seen = set()
    for caption, path in ctx.figures:
        if caption not in seen:
            md += ["", f"### {caption}", ""]
            seen.add(caption)
        md.append(f"![{caption}: {path.stem}]({rel(path)})")
    md += ["", "## Design table (thesis §3.4-3.5)", "",
           "Every option against every battery, two packs each (in parallel). Mass: with the six "
           "legs, and the thesis's component sum (body + pieces + packs).", "",
           markdown_table(design_rows_, selected), "",
           f"![design table]({rel(design_png)})", "", "Selection criteria, in order:", ""]
    md += [f"{i + 1}. {c}" for i, c in enumerate(CRITERIA)]
    md += ["", "Cost rule: Table 3.15's 454 € is option 6's Total Cost (340 €) counted once for "
           "the fan pair plus two battery-1 packs (2 × 57 €); the design table follows that rule "
           "and also shows the cost with both fan pieces paid for.", "",
           "## Endurance: the thesis's figures against its formula", "",
           "| option | battery | eq. 50-52 s | Table 3.14 s | ratio | eq. 50-52 × ln 2, rounded |",
           "|---|---|---|---|---|---|"]
    md += [f"| {f['option']} | {f['battery']} | {f['ours_s']:.1f} | {f['thesis_s']:.0f} | "
           f"{f['ratio']:.3f} | {round(f['ours_s'] * math.log(2)):.0f} |" for f in factors]
    hits = sum(round(f["ours_s"] * math.log(2)) == f["thesis_s"] for f in factors)
    md += ["", "The formula as the thesis writes it (K_t = 60 / (2 pi K_v), I = tau / K_t, "
           "life = capacity / I x 0.8) gives about 1.44 times each Table 3.14 figure; no single "
           f"factor reproduces all four exactly (a factor ln 2 matches {hits} of {len(factors)} "
           "after rounding: a guess, not the thesis's stated method). We report both.", ""]
    if sections_3d:
        md += [planar_hides_section(), robustness_section(out_dir)]
    return atomic_write_text(out_dir / "REPORT.md", "\n".join(md))
