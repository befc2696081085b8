"""A design (propulsion option, battery, counts, payload) and its parts looked up in the catalog.

``Design`` says what the robot carries by catalog number; ``resolve`` turns it into ``Parts`` (the
propulsion unit, its layout, the pack) and checks the counts; ``thrusters_of`` gives the
``forces.Thruster`` list the force model applies. The lowest floor of the hardware layer:
``endurance``, ``fit`` and ``design`` (the robot and the design table) all build on it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from rhex_mj.errors import RhexError
from rhex_mj.hardware import layouts
from rhex_mj.hardware.catalog import BatteryPack, Catalog, PropulsionUnit, default_catalog
from rhex_mj.physics.forces import Thruster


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
    battery: BatteryPack | None

    @property
    def diameter_m(self) -> float:
        return self.unit.diameter_cm / 100.0

    def placements(self) -> list[layouts.ThrusterPlacement]:
        """The layout's thrusters from this unit's ratings, with where each one sits."""
        return self.layout.thrusters(self.unit.thrust_kgf, self.unit.torque_nm)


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
    """The design's thrusters (site names as ``design.build_spec`` makes them)."""
    return [p.thruster for p in resolve(design, catalog).placements()]
