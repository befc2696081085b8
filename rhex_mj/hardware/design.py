"""A design (propulsion option, battery, counts, payload) applied to the robot, and the design table.

The robot XML on disk stays the one truth: ``build_spec`` reads it (or any world that
``<include>``s it) into an ``MjSpec`` and adds what the design brings: each piece's mass where it
sits (a fan or rotor at its thruster, batteries in the bays fore and aft of the duct, a payload
at the centre), the fore/aft thruster sites of a tandem layout, and visual geoms to see them.
The thrust itself is not in the XML: ``build_spec`` returns the ``forces.Thruster`` list that
``forces.ForceModel`` applies.

``python -m rhex_mj.design export OPTION BATTERY -o robot.xml`` writes a variant that loads on
its own; ``python -m rhex_mj.design table`` weighs every option against every battery and picks
the setup by declared criteria (see ``CRITERIA``), as thesis §3.5 does by hand.
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from functools import lru_cache
from pathlib import Path

import mujoco

from rhex_mj.hardware import layouts
from rhex_mj.hardware.catalog import (Battery, Catalog, PropulsionUnit, add_catalog_arguments,
                             catalog_from_arguments, default_catalog)
from rhex_mj.errors import ArgumentParser, ModelError, RhexError, positive_int, run_cli
from rhex_mj.physics.forces import KGF_N, Thruster
from rhex_mj.physics.model import compile_spec, load_model, load_spec
from rhex_mj.paths import ROBOT_XML

PAYLOAD_RADIUS_M = 0.02  # a payload is drawn and weighed as a small solid sphere at the centre


@dataclass(frozen=True)
class Design:
    """What the robot carries: propulsion ``option`` (catalog number) and ``battery`` pack.

    ``units`` is how many propulsion pieces (motor + rotor or fan) and must match the layout
    (1 for a single rotor, 2 for tandem and coaxial pairs: the thesis's "two pieces");
    ``batteries`` how many packs (in parallel: the capacity adds up, the voltage stays).
    ``component_masses`` False gives the thesis's flight-test robot (Table 3.2): thrust only,
    no fan, battery or payload mass.
    """

    option: int
    battery: int
    units: int = 2
    batteries: int = 2
    payload_kg: float = 0.0
    component_masses: bool = True

    def __post_init__(self) -> None:
        if self.units < 1:
            raise RhexError(f"a design needs at least one propulsion unit, got {self.units}")
        if self.batteries < 0:
            raise RhexError(f"battery count must not be negative, got {self.batteries}")
        if not (self.payload_kg >= 0 and math.isfinite(self.payload_kg)):
            raise RhexError(f"payload must be >= 0 kg, got {self.payload_kg}")

    @classmethod
    def of(cls, option: int, battery: int, batteries: int = 2, payload_kg: float = 0.0,
           component_masses: bool = True, catalog: Catalog | None = None) -> "Design":
        """A design with as many pieces as the option's layout takes."""
        unit = (catalog or default_catalog()).unit(option)
        return cls(option, battery, units=layouts.layout(unit.layout).pieces, batteries=batteries,
                   payload_kg=payload_kg, component_masses=component_masses)


@dataclass(frozen=True)
class Parts:
    """A design resolved against the catalog: the unit, its layout, the pack."""

    unit: PropulsionUnit
    layout: layouts.Layout
    battery: Battery | None

    @property
    def diameter_m(self) -> float:
        return self.unit.diameter_cm / 100.0


def resolve(design: Design, catalog: Catalog | None = None) -> Parts:
    """Look the design's parts up and check the counts against the layout."""
    catalog = catalog or default_catalog()
    unit = catalog.unit(design.option)
    lay = layouts.layout(unit.layout)
    if design.units != lay.pieces:
        raise RhexError(f"option {design.option} is a {lay.name} layout of {lay.pieces} "
                        f"piece(s); the design asks for {design.units}")
    battery = catalog.battery(design.battery) if design.batteries > 0 else None
    return Parts(unit, lay, battery)


def thrusters_of(design: Design, catalog: Catalog | None = None) -> list[Thruster]:
    """The design's thrusters (site names as ``build_spec`` makes them)."""
    parts = resolve(design, catalog)
    return [Thruster(p.site, p.max_thrust_n, p.reaction_nm_per_n, p.name)
            for p in parts.layout.thrusters(parts.unit.thrust_kgf, parts.unit.torque_nm)]


@lru_cache(maxsize=1)
def selected_design() -> Design:
    """The setup the design table picks by its criteria (thesis Table 3.15: option 6, battery 1).

    Derived, not typed in: ``design_rows`` weighs the shipped catalog, ``select`` applies
    ``CRITERIA``. Cached: the catalog files are read once per process.
    """
    return select(design_rows())["design"]


# -- the design on the robot ----------------------------------------------------------------

def _visual(spec: mujoco.MjSpec) -> mujoco.MjsDefault | None:
    return spec.find_default("visual")


def battery_placements(parts: Parts, count: int):
    """Each pack's (name, centre, oriented size, fits) in the bays fore and aft of the duct."""
    if parts.battery is None or count == 0:
        return []
    ducted = parts.unit.kind == "edf" and parts.layout.central  # a duct cuts the body
    bays = layouts.battery_bays(parts.diameter_m if ducted else 0.0)
    dims = tuple(d / 1000.0 for d in parts.battery.dimensions_mm)
    if not bays:
        return [(f"battery_{k + 1}", (0.0, 0.0, 0.0), dims, False) for k in range(count)]
    per_bay = [count // len(bays) + (1 if i < count % len(bays) else 0) for i in range(len(bays))]
    out, k = [], 0
    for bay, n in zip(bays, per_bay):
        fit = layouts.stacked_fit(dims, n, bay.size_m)
        oriented, axis = fit if fit else (dims, 0)
        for i in range(n):
            pos = [bay.x_m, 0.0, 0.0]
            pos[axis] += (i - (n - 1) / 2) * oriented[axis]
            k += 1
            out.append((f"battery_{k}", tuple(pos), oriented, fit is not None))
    return out


def build_spec(design: Design, xml: str | Path = ROBOT_XML,
               catalog: Catalog | None = None) -> tuple[mujoco.MjSpec, list[Thruster]]:
    """The robot (or a world including it) read from ``xml`` with ``design`` applied."""
    parts = resolve(design, catalog)
    spec = load_spec(xml)
    torso = spec.body("torso")
    if torso is None:
        raise ModelError(f"{xml}: no body named 'torso' (is it the RHex robot?)")
    visual = _visual(spec)
    site_default = spec.find_default("rhex")
    d = parts.diameter_m
    placements = parts.layout.thrusters(parts.unit.thrust_kgf, parts.unit.torque_nm)

    for p in placements:
        if spec.site(p.site) is None:
            kw = {"default": site_default} if site_default is not None else {}
            torso.add_site(name=p.site, pos=list(p.pos_m), size=[0.01, 0, 0], **kw)

    duct = spec.geom("duct")
    ducted = parts.unit.kind == "edf" and parts.layout.central
    if ducted:
        if duct is not None:  # the fan's duct through the body, at its size
            duct.size[0] = d / 2
    else:  # propellers turn above the body: draw their discs there
        if duct is not None:
            spec.delete(duct)
        disc_z = layouts.BODY_SIZE_M[2] / 2 + 0.01
        for p in placements:
            torso.add_geom(default=visual, name=f"{p.site}_disc",
                           type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[d / 2, 0.003, 0],
                           pos=[p.pos_m[0], 0, disc_z], rgba=[0.25, 0.4, 0.7, 0.4])

    if design.component_masses:
        mass_kg = (parts.unit.mass_g or 0.0) / 1000.0
        if mass_kg > 0:
            height = layouts.BODY_SIZE_M[2] / parts.layout.pieces
            for piece in parts.layout.piece_positions():
                torso.add_body(name=f"piece_{piece.name}", pos=list(piece.pos_m), mass=mass_kg,
                               inertia=list(layouts.disc_inertia(mass_kg, d, height)),
                               ipos=[0, 0, 0], explicitinertial=True)
        if parts.battery is not None:
            mb = parts.battery.mass_g / 1000.0
            for name, pos, size, _ in battery_placements(parts, design.batteries):
                body = torso.add_body(name=name, pos=list(pos), mass=mb,
                                      inertia=list(layouts.box_inertia(mb, size)),
                                      ipos=[0, 0, 0], explicitinertial=True)
                body.add_geom(default=visual, name=f"{name}_box", type=mujoco.mjtGeom.mjGEOM_BOX,
                              size=[s / 2 for s in size], rgba=[0.85, 0.7, 0.1, 1])
        if design.payload_kg > 0:
            m, r = design.payload_kg, PAYLOAD_RADIUS_M
            body = torso.add_body(name="payload", pos=[0, 0, 0], mass=m, ipos=[0, 0, 0],
                                  inertia=[0.4 * m * r * r] * 3, explicitinertial=True)
            body.add_geom(default=visual, name="payload_ball", type=mujoco.mjtGeom.mjGEOM_SPHERE,
                          size=[r, 0, 0], rgba=[0.8, 0.2, 0.2, 1])

    thrusters = [Thruster(p.site, p.max_thrust_n, p.reaction_nm_per_n, p.name) for p in placements]
    return spec, thrusters


def build_model(design: Design, xml: str | Path = ROBOT_XML,
                catalog: Catalog | None = None) -> tuple[mujoco.MjModel, list[Thruster]]:
    """``build_spec`` compiled: the model to simulate and the thrusters for ``ForceModel``."""
    spec, thrusters = build_spec(design, xml, catalog)
    return compile_spec(spec, str(xml)), thrusters


def export_xml(design: Design, out: str | Path, xml: str | Path = ROBOT_XML,
               catalog: Catalog | None = None) -> Path:
    """Write the design as an MJCF file that loads on its own (its mesh folder re-pointed)."""
    from rhex_mj.output import atomic_write_text

    spec, _ = build_spec(design, xml, catalog)
    compile_spec(spec, str(xml))  # refuse to write what does not compile
    out = Path(out)
    src_dir = Path(xml).resolve().parent
    mesh_dir = (src_dir / (spec.meshdir or "")).resolve()
    spec.meshdir = str(mesh_dir)  # absolute while MuJoCo writes (it reloads the meshes) ...
    text = spec.to_xml()
    try:  # ... then relative to the output, so the checkout can move
        rel = os.path.relpath(mesh_dir, out.resolve().parent)
        text = text.replace(f'meshdir="{mesh_dir}', f'meshdir="{rel}', 1)
    except ValueError:  # another drive: the absolute path still loads
        pass
    header = (f"<!-- rhex_mj.design export: option {design.option}, battery {design.battery}, "
              f"{design.units} unit(s), {design.batteries} pack(s), payload {design.payload_kg:g} kg. "
              f"Thrust is applied by rhex_mj.forces; sites mark where. -->\n")
    return atomic_write_text(out, header + text)


# -- masses -------------------------------------------------------------------------------------

@lru_cache(maxsize=1)
def _robot_masses() -> tuple[float, float]:
    """(body, body + legs) of the robot file on disk, kg: one truth for the table."""
    m = load_model(ROBOT_XML)
    torso = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "torso")
    return float(m.body_mass[torso]), float(m.body_subtreemass[torso])


def component_mass_kg(design: Design, catalog: Catalog | None = None) -> float:
    """What the design adds: its pieces, packs and payload, kg."""
    if not design.component_masses:
        return 0.0
    parts = resolve(design, catalog)
    pieces = design.units * (parts.unit.mass_g or 0.0) / 1000.0
    packs = design.batteries * parts.battery.mass_g / 1000.0 if parts.battery else 0.0
    return pieces + packs + design.payload_kg


def design_masses_kg(design: Design, catalog: Catalog | None = None) -> dict[str, float]:
    """The thesis's component sum (body + pieces + packs) and the whole robot (with legs)."""
    body, robot = _robot_masses()
    extra = component_mass_kg(design, catalog)
    return {"component_sum_kg": body + extra, "with_legs_kg": robot + extra}


def cost_eur(design: Design, catalog: Catalog | None = None) -> dict[str, float | None]:
    """Setup cost by the thesis's rule, and with every piece paid for.

    Table 3.15's 454 EUR is option 6's "Total Cost" (340 EUR) once plus two battery-1 packs
    (2 x 57 EUR): the thesis counts a unit's "Total Cost" once for the pair and batteries per
    pack. ``all_pieces_eur`` pays for each piece (2 x 340 + 2 x 57 = 794 EUR for the selection).
    """
    parts = resolve(design, catalog)
    packs = design.batteries * parts.battery.cost_eur if parts.battery else 0.0
    if parts.unit.cost_eur is None:
        return {"thesis_rule_eur": None, "all_pieces_eur": None}
    return {"thesis_rule_eur": parts.unit.cost_eur + packs,
            "all_pieces_eur": design.units * parts.unit.cost_eur + packs}


# -- the design table -----------------------------------------------------------------------------

MIN_THRUST_TO_WEIGHT = 1.2
"""Full thrust over the robot's weight (legs included): hover at <= 83 % throttle, the rest for
climbing against drag and for control."""

MIN_ENDURANCE_S = 60.0
"""Thesis §3.5: "a short flight capability of at least 1 minute" (our formula's figure)."""

CRITERIA = (
    "fits: the rotor or duct within the body's 12 cm width, and each bay (the body fore and aft "
    "of the duct) holds its share of the packs",
    "cells: the pack's cell count is the one the motor is meant for (where the catalog says)",
    f"lifts: full thrust / weight (legs included) >= {MIN_THRUST_TO_WEIGHT:g}",
    f"lasts: full-throttle endurance (thesis formula) >= {MIN_ENDURANCE_S:g} s",
    "then the lightest setup (whole robot); ties broken by the lower cost",
)


def design_rows(catalog: Catalog | None = None, batteries: int = 2,
                payload_kg: float = 0.0) -> list[dict]:
    """One row per propulsion option and battery: fit, mass, thrust, endurance, cost, verdict."""
    catalog = catalog or default_catalog()
    rows = []
    for option in sorted(catalog.units):
        for number in sorted(catalog.batteries):
            design = Design.of(option, number, batteries=batteries, payload_kg=payload_kg,
                               catalog=catalog)
            rows.append(design_row(design, catalog))
    return rows


def design_row(design: Design, catalog: Catalog | None = None) -> dict:
    """The design weighed against ``CRITERIA``: every figure of the table and its verdict."""
    from rhex_mj.hardware import endurance  # imports this module: load it when first needed

    catalog = catalog or default_catalog()
    parts = resolve(design, catalog)
    unit, battery = parts.unit, parts.battery
    masses = design_masses_kg(design, catalog)
    thrust_n = sum(t.max_thrust_n for t in thrusters_of(design, catalog))
    weight_n = masses["with_legs_kg"] * KGF_N
    t2w = thrust_n / weight_n
    reasons = []
    if not layouts.fits_width(parts.diameter_m):
        reasons.append(f"{unit.diameter_cm:g} cm rotor is wider than the "
                       f"{layouts.BODY_SIZE_M[1] * 100:g} cm body")
    packs = battery_placements(parts, design.batteries)
    if packs and not all(fit for *_, fit in packs):
        dims = "x".join(f"{d:g}" for d in battery.dimensions_mm)
        beside = f"beside the {unit.diameter_cm:g} cm duct" if unit.kind == "edf" else "in the body"
        reasons.append(f"{design.batteries} x {dims} mm packs do not fit {beside}")
    if battery and unit.cells is not None and battery.cells != unit.cells:
        reasons.append(f"{battery.cells}S pack for a {unit.cells}S motor")
    if t2w < MIN_THRUST_TO_WEIGHT:
        reasons.append(f"thrust/weight {t2w:.2f} < {MIN_THRUST_TO_WEIGHT:g}")
    ours = endurance.full_throttle_endurance_s(design, catalog)
    if ours is not None and ours < MIN_ENDURANCE_S and not reasons:
        reasons.append(f"endurance {ours:.0f} s < {MIN_ENDURANCE_S:g} s")
    thesis = battery.thesis_endurance(unit.option) if battery else None
    cost = cost_eur(design, catalog)
    return {
        "option": unit.option, "battery": battery.number if battery else None,
        "layout": parts.layout.name, "units": design.units, "batteries": design.batteries,
        "suitable": not reasons, "reason": "; ".join(reasons) if reasons else "fits, lifts and lasts",
        "mass_kg": masses["with_legs_kg"], "component_sum_kg": masses["component_sum_kg"],
        "thrust_n": thrust_n, "thrust_kgf": thrust_n / KGF_N, "thrust_to_weight": t2w,
        "endurance_s": ours,
        "endurance_thesis_s": thesis if isinstance(thesis, (int, float)) else None,
        "thesis_verdict": thesis if isinstance(thesis, str) else None,
        "endurance_power_s": endurance.power_endurance_s(design, catalog),
        "cost_eur": cost["thesis_rule_eur"], "cost_all_pieces_eur": cost["all_pieces_eur"],
        "design": design,
    }


def select(rows: Sequence[dict]) -> dict:
    """The suitable row that is lightest (then cheapest); ``RhexError`` if none is suitable."""
    ok = [r for r in rows if r["suitable"]]
    if not ok:
        raise RhexError("no option and battery meets the criteria: " + "; ".join(CRITERIA))
    best = min(ok, key=lambda r: (r["mass_kg"], r["cost_eur"] if r["cost_eur"] is not None
                                  else math.inf))
    return {**best, "criteria": list(CRITERIA)}


def _jsonable(row: dict) -> dict:
    out = {k: v for k, v in row.items() if k != "design"}
    if "design" in row:
        out["design"] = asdict(row["design"])
    return out


def _fmt(value, spec: str = ".2f") -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return format(value, spec)
    return str(value)


def markdown_table(rows: Sequence[dict], selected: dict | None = None) -> str:
    """The table as Markdown (the selected row in bold)."""
    head = ("| option | battery | mass kg (sum / with legs) | thrust kgf | T/W | endurance s "
            "(ours / thesis / P/V) | cost € | suitable | reason |")
    lines = [head, "|" + "---|" * 9]
    for r in rows:
        mark = "**" if selected and (r["option"], r["battery"]) == (selected["option"],
                                                                   selected["battery"]) else ""
        thesis = _fmt(r["endurance_thesis_s"], ".0f") if r["thesis_verdict"] is None else r["thesis_verdict"]
        lines.append(
            f"| {mark}{r['option']}{mark} | {mark}{r['battery']}{mark} | "
            f"{r['component_sum_kg']:.2f} / {r['mass_kg']:.2f} | {r['thrust_kgf']:.2f} | "
            f"{r['thrust_to_weight']:.2f} | {_fmt(r['endurance_s'], '.0f')} / {thesis} / "
            f"{_fmt(r['endurance_power_s'], '.0f')} | {_fmt(r['cost_eur'], '.0f')} | "
            f"{_fmt(r['suitable'])} | {r['reason']} |")
    return "\n".join(lines)


def _text_table(rows: Sequence[dict], selected: dict) -> str:
    lines = [f"{'opt':>3} {'bat':>3} {'kg':>5} {'kgf':>5} {'T/W':>5} {'end s':>6} {'thesis':>12} "
             f"{'P/V s':>6} {'EUR':>5}  verdict"]
    for r in rows:
        star = "*" if (r["option"], r["battery"]) == (selected["option"], selected["battery"]) else " "
        thesis = _fmt(r["endurance_thesis_s"], ".0f") if r["thesis_verdict"] is None else r["thesis_verdict"]
        lines.append(f"{r['option']:>3} {r['battery']:>3} {r['mass_kg']:5.2f} {r['thrust_kgf']:5.2f} "
                     f"{r['thrust_to_weight']:5.2f} {_fmt(r['endurance_s'], '.0f'):>6} {thesis:>12} "
                     f"{_fmt(r['endurance_power_s'], '.0f'):>6} {_fmt(r['cost_eur'], '.0f'):>5} "
                     f"{star}{'ok' if r['suitable'] else 'no'}: {r['reason']}")
    s = selected
    lines += ["", f"selected: option {s['option']} with battery {s['battery']} ({s['units']} units, "
              f"{s['batteries']} packs): {s['thrust_kgf']:.2f} kgf, {s['cost_eur']:.0f} EUR "
              f"({s['cost_all_pieces_eur']:.0f} EUR paying every piece), mass "
              f"{s['component_sum_kg']:.2f} kg component sum / {s['mass_kg']:.2f} kg with legs "
              f"(thesis Table 3.15: 4.52 kg), endurance {s['endurance_s']:.0f} s "
              f"(thesis {_fmt(s['endurance_thesis_s'], '.0f')} s)",
              "criteria: " + "; ".join(CRITERIA)]
    return "\n".join(lines)


# -- command line ---------------------------------------------------------------------------------

def main(argv: Sequence[str] | None = None) -> int:
    from rhex_mj.output import write_json

    parser = ArgumentParser(prog="python -m rhex_mj.design",
                            description="Apply a design to the robot, or weigh every design.")
    sub = parser.add_subparsers(dest="command", required=True)
    ex = sub.add_parser("export", help="write the robot with a design as a stand-alone MJCF file")
    ex.add_argument("option", type=positive_int, help="propulsion option (catalog number)")
    ex.add_argument("battery", type=positive_int, help="battery number")
    ex.add_argument("-o", "--output", required=True, help="the XML file to write")
    ex.add_argument("--batteries", type=int, default=2, help="packs carried (default 2)")
    ex.add_argument("--payload-kg", type=float, default=0.0, help="payload at the centre, kg")
    ex.add_argument("--xml", default=str(ROBOT_XML), help="robot or world XML to start from")
    tb = sub.add_parser("table", help="every option against every battery, and the selection")
    tb.add_argument("--json", help="write rows and the selection as JSON")
    tb.add_argument("--markdown", action="store_true", help="print the table as Markdown")
    for p in (ex, tb):
        add_catalog_arguments(p)
    args = parser.parse_args(argv)
    catalog = catalog_from_arguments(args)

    if args.command == "export":
        design = Design.of(args.option, args.battery, batteries=args.batteries,
                           payload_kg=args.payload_kg, catalog=catalog)
        try:
            path = export_xml(design, args.output, args.xml, catalog)
        except OSError as exc:
            raise RhexError(f"cannot write {args.output}: {exc.strerror or exc}") from None
        print(f"wrote {path}")
        return 0

    rows = design_rows(catalog)
    selected = select(rows)
    if args.json:
        try:
            write_json(args.json, {"rows": [_jsonable(r) for r in rows],
                                   "selected": _jsonable(selected)})
        except OSError as exc:
            raise RhexError(f"cannot write {args.json}: {exc.strerror or exc}") from None
    print(markdown_table(rows, selected) if args.markdown else _text_table(rows, selected))
    return 0


if __name__ == "__main__":
    sys.exit(run_cli(main))
