"""How long the batteries last at full throttle (thesis §3.4.1, eq. 50-52).

The thesis's method: K_t = 1/K_v with K_v in rad/s per volt, so K_t = 60 / (2 pi K_v[rpm/V])
N m/A (eq. 50); the current at full throttle is I = tau / K_t (eq. 51); the life is
capacity / I x (1 - 0.2), 20 % of the charge kept as discharge safety (eq. 52).

A design has ``units`` motors each drawing I and ``batteries`` packs in parallel (same voltage,
capacities add), so life = batteries x capacity / (units x I) x 0.8: two fans on two packs last
as long as one on one, as the thesis computes.

The thesis's own figures (Table 3.14) are about 1/1.44 of what its formula gives (67 s against
96 s for option 6 with battery 1); no single factor reproduces all four. We report both, and a
third estimate from the unit's electrical power (I = P / V), never one in place of another.
"""

from __future__ import annotations

import math

from rhex_mj.hardware.catalog import Catalog, default_catalog
from rhex_mj.hardware.parts import Design, resolve

DISCHARGE_SAFETY = 0.2
"""Eq. 52: the share of a LiPo's charge left unused (the thesis: "generally 20 %")."""


def torque_constant_nm_per_a(kv_rpm_per_v: float) -> float:
    """Eq. 50: K_t = 1 / K_v, K_v converted from rpm/V to rad/s per volt."""
    return 60.0 / (2.0 * math.pi * kv_rpm_per_v)


def full_throttle_current_a(torque_nm: float, kv_rpm_per_v: float) -> float:
    """Eq. 51: one motor's current at its rated torque."""
    return torque_nm / torque_constant_nm_per_a(kv_rpm_per_v)


def battery_life_s(capacity_mah: float, current_a: float,
                   discharge_safety: float = DISCHARGE_SAFETY) -> float:
    """Eq. 52: capacity / current x (1 - safety), in seconds."""
    if current_a <= 0:
        return math.inf
    return capacity_mah / 1000.0 / current_a * 3600.0 * (1.0 - discharge_safety)


def full_throttle_endurance_s(design: Design, catalog: Catalog | None = None) -> float:
    """The thesis's formula applied to the design (all its motors, all its packs), seconds."""
    parts = resolve(design, catalog)
    if parts.battery is None:
        return 0.0
    current = design.units * full_throttle_current_a(parts.unit.torque_nm, parts.unit.kv_rpm_per_v)
    return battery_life_s(design.batteries * parts.battery.capacity_mah, current)


def power_endurance_s(design: Design, catalog: Catalog | None = None) -> float | None:
    """The same life from the unit's electrical power: I = P / V (None if the thesis gives no P)."""
    parts = resolve(design, catalog)
    if parts.battery is None or parts.unit.power_w is None:
        return None
    current = design.units * parts.unit.power_w / parts.battery.voltage_v
    return battery_life_s(design.batteries * parts.battery.capacity_mah, current)


def thesis_endurance_s(design: Design, catalog: Catalog | None = None) -> float | None:
    """Table 3.14's figure for the design's option and battery, None where it gives none.

    The table is per motor per pack; a design with another ratio of packs to motors scales it
    by batteries / units (the selected setup, two and two, reads the table as it is).
    """
    parts = resolve(design, catalog)
    if parts.battery is None:
        return None
    figure = parts.battery.thesis_endurance(design.option)
    if not isinstance(figure, (int, float)):
        return None
    return float(figure) * design.batteries / design.units


def cells_suitable(design: Design, catalog: Catalog | None = None) -> bool | None:
    """Whether the pack has the cell count the motor wants (None: the catalog does not say)."""
    parts = resolve(design, catalog)
    if parts.battery is None or parts.unit.cells is None:
        return None
    return parts.battery.cells == parts.unit.cells


def thesis_factor(catalog: Catalog | None = None) -> list[dict]:
    """Each Table 3.14 figure against our formula's: the ratio shows the thesis's hidden factor."""
    catalog = catalog or default_catalog()
    out = []
    for number, battery in sorted(catalog.batteries.items()):
        for option in sorted((battery.thesis_endurance_s or {})):
            figure = battery.thesis_endurance(option)
            if not isinstance(figure, (int, float)) or option not in catalog.units:
                continue
            design = Design.of(option, number, catalog=catalog)
            ours = full_throttle_endurance_s(design, catalog)
            out.append({"option": option, "battery": number, "ours_s": ours,
                        "thesis_s": float(figure), "ratio": ours / float(figure)})
    return out
