"""Whether a design fits the robot: the one set of fit rules (thesis §3.3.6 and §3.4-3.5).

What the physics cannot see and the thesis rules on by hand:

- the rotor or duct lies within the body's 12 cm width (a 38 cm propeller on a 12 cm body
  sticks out: options 1-4 are ruled out by it);
- each bay (the body fore and aft of a central duct, or its two halves) holds its share of the
  packs, in some axis-aligned orientation (``battery_placements`` says where each pack goes);
- the pack has the cell count the motor is meant for, where the catalog says (a 5S pack on a 6S
  motor is Table 3.14's "not suitable").

``design_fit`` applies them; the design table, missions and sweeps all call it, so a design is
ruled out in the same words everywhere. The table's two further criteria (thrust over weight,
endurance) are in ``design.design_row``: a flight shows those itself.
"""

from __future__ import annotations

from rhex_mj.hardware import layouts
from rhex_mj.hardware.catalog import Catalog
from rhex_mj.hardware.parts import Design, Parts, resolve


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


def fit_reasons(design: Design, parts: Parts) -> list[str]:
    """Why ``design`` (resolved as ``parts``) does not fit the robot; empty if it does."""
    unit, battery = parts.unit, parts.battery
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
    return reasons


def design_fit(design: Design, catalog: Catalog | None = None) -> tuple[bool, list[str]]:
    """(fits, reasons): whether the design's parts fit the robot, and why not in words."""
    reasons = fit_reasons(design, resolve(design, catalog))
    return not reasons, reasons
