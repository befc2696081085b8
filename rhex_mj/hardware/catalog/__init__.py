"""The thesis's component catalog as data: propulsion units and battery packs, loaded from TOML.

``propulsion.toml`` (Tables 3.3-3.9) and ``batteries.toml`` (Tables 3.10-3.14) sit beside this
file (``paths.CATALOG_DIR``); a user edits or extends them. A catalog entry for a pack is a
``BatteryPack``; the charge a pack holds during a flight is ``hardware.charge.Charge``. Loading checks every entry against a declared schema (field
name, type, sign) so a typo, a missing field or a negative mass is one clear ``RhexError`` that
names the file and the entry, not a ``KeyError`` deep inside a design study.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import MISSING, dataclass, field, fields
from functools import lru_cache
from pathlib import Path
from typing import Any

from rhex_mj.errors import RhexError
from rhex_mj.hardware.layouts import LAYOUTS
from rhex_mj.paths import CATALOG_DIR

PROPULSION_TOML = CATALOG_DIR / "propulsion.toml"
BATTERIES_TOML = CATALOG_DIR / "batteries.toml"
ROLL_TOML = CATALOG_DIR / "roll.toml"

KINDS = ("propeller", "edf")
NOT_SUITABLE = "not suitable"


class CatalogError(RhexError):
    """A catalog file that does not load or an entry that breaks the schema."""


@dataclass(frozen=True)
class PropulsionUnit:
    """One propulsion option: a motor with its propeller or ducted fan (one piece's ratings)."""

    option: int
    table: str
    kind: str
    layout: str
    motor: str
    rotor: str
    diameter_cm: float
    thrust_kgf: float  # rated thrust of ONE piece
    torque_nm: float  # rated torque of one piece
    kv_rpm_per_v: float
    rpm: float | None = None
    mass_g: float | None = None  # one piece; None where the thesis gives none (propellers)
    power_w: float | None = None
    cost_eur: float | None = None  # the thesis's "Total Cost" of the unit
    cells: int | None = None  # LiPo cells the motor is meant for

    @property
    def label(self) -> str:
        return f"option {self.option} ({self.motor} / {self.rotor})"


@dataclass(frozen=True)
class BatteryPack:
    """One LiPo pack of the catalog (Tables 3.10-3.13): its ratings, size, price."""

    number: int
    table: str
    name: str
    cells: int
    voltage_v: float
    capacity_mah: float
    mass_g: float
    dimensions_mm: tuple[float, float, float]
    cost_eur: float
    c_rating: float | None = None
    thesis_inertia_kgm2: tuple[float, float] | None = None
    thesis_endurance_s: dict[int, float | str] | None = field(default=None, hash=False)
    """Table 3.14, by option (left out of the hash: a dict is not hashable)."""

    @property
    def label(self) -> str:
        return f"battery {self.number} ({self.name})"

    def thesis_endurance(self, option: int) -> float | str | None:
        """Table 3.14's entry for this pack with ``option``: seconds, "not suitable", or None."""
        if not self.thesis_endurance_s:
            return None
        return self.thesis_endurance_s.get(option)


@dataclass(frozen=True)
class RollActuatorPart:
    """One roll actuator a 3D design may carry (``roll.toml``): exit vanes or a battery slider.

    Vanes need ``gain_per_rad``, ``deflection_limit_deg``, ``time_constant_s`` and
    ``below_centre_m``; a slider needs ``travel_mm`` and ``speed_mmps``."""

    name: str
    kind: str
    mass_g: float
    cost_eur: float
    source: str
    gain_per_rad: float | None = None
    deflection_limit_deg: float | None = None
    time_constant_s: float | None = None
    below_centre_m: float | None = None
    travel_mm: float | None = None
    speed_mmps: float | None = None


ROLL_KINDS = {"vanes": ("gain_per_rad", "deflection_limit_deg", "time_constant_s",
                        "below_centre_m"),
              "slider": ("travel_mm", "speed_mmps")}
"""Each roll actuator kind and the fields it needs."""


# -- schema ----------------------------------------------------------------------------------
# Each field: (type, rule). Rules: "pos" > 0, "nonneg" >= 0, "any", or a tuple of allowed values.
_UNIT_SCHEMA: dict[str, tuple[type, Any]] = {
    "option": (int, "pos"), "table": (str, "any"), "kind": (str, KINDS), "layout": (str, "layout"),
    "motor": (str, "any"), "rotor": (str, "any"), "diameter_cm": (float, "pos"),
    "thrust_kgf": (float, "nonneg"), "torque_nm": (float, "nonneg"),
    "kv_rpm_per_v": (float, "pos"), "rpm": (float, "pos"), "mass_g": (float, "nonneg"),
    "power_w": (float, "nonneg"), "cost_eur": (float, "nonneg"), "cells": (int, "pos"),
}
_BATTERY_SCHEMA: dict[str, tuple[type, Any]] = {
    "number": (int, "pos"), "table": (str, "any"), "name": (str, "any"), "cells": (int, "pos"),
    "voltage_v": (float, "pos"), "capacity_mah": (float, "pos"), "mass_g": (float, "nonneg"),
    "dimensions_mm": (list, 3), "cost_eur": (float, "nonneg"), "c_rating": (float, "pos"),
    "thesis_inertia_kgm2": (list, 2), "thesis_endurance_s": (dict, "endurance"),
}

_ROLL_SCHEMA: dict[str, tuple[type, Any]] = {
    "name": (str, "any"), "kind": (str, tuple(ROLL_KINDS)), "mass_g": (float, "nonneg"),
    "cost_eur": (float, "nonneg"), "source": (str, "any"), "gain_per_rad": (float, "pos"),
    "deflection_limit_deg": (float, "pos"), "time_constant_s": (float, "pos"),
    "below_centre_m": (float, "nonneg"), "travel_mm": (float, "pos"), "speed_mmps": (float, "pos"),
}


def _required(cls) -> set[str]:
    return {f.name for f in fields(cls) if f.default is MISSING}


def _number(value: Any, where: str, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise CatalogError(f"{where}: {name} must be a number, got {value!r}")
    return float(value)


def _check(entry: dict, schema: dict, cls, where: str) -> dict:
    unknown = sorted(set(entry) - set(schema))
    if unknown:
        raise CatalogError(f"{where}: unknown field {unknown[0]!r} "
                           f"(known: {', '.join(schema)})")
    missing = sorted(_required(cls) - set(entry))
    if missing:
        raise CatalogError(f"{where}: missing field {missing[0]!r}")
    out: dict[str, Any] = {}
    for name, value in entry.items():
        typ, rule = schema[name]
        if typ is str:
            if not isinstance(value, str) or not value.strip():
                raise CatalogError(f"{where}: {name} must be a non-empty text, got {value!r}")
            if rule == "layout" and value not in LAYOUTS:
                raise CatalogError(f"{where}: layout {value!r} is not one of {', '.join(LAYOUTS)}")
            if isinstance(rule, tuple) and value not in rule:
                raise CatalogError(f"{where}: {name} {value!r} is not one of {', '.join(rule)}")
            out[name] = value
        elif typ in (int, float):
            x = _number(value, where, name)
            if typ is int and x != int(x):
                raise CatalogError(f"{where}: {name} must be a whole number, got {value!r}")
            if rule == "pos" and not x > 0:
                raise CatalogError(f"{where}: {name} must be > 0, got {value!r}")
            if rule == "nonneg" and x < 0:
                raise CatalogError(f"{where}: {name} must not be negative, got {value!r}")
            out[name] = int(x) if typ is int else x
        elif typ is list:
            if not isinstance(value, list) or len(value) != rule:
                raise CatalogError(f"{where}: {name} must be a list of {rule} numbers, got {value!r}")
            xs = tuple(_number(v, where, name) for v in value)
            if any(v <= 0 for v in xs):
                raise CatalogError(f"{where}: {name} must hold positive numbers, got {value!r}")
            out[name] = xs
        elif typ is dict:
            if not isinstance(value, dict):
                raise CatalogError(f"{where}: {name} must be a table of option = seconds")
            table: dict[int, float | str] = {}
            for key, v in value.items():
                if not str(key).isdigit():
                    raise CatalogError(f"{where}: {name} key {key!r} is not an option number")
                if v == NOT_SUITABLE:
                    table[int(key)] = NOT_SUITABLE
                else:
                    x = _number(v, where, f"{name}.{key}")
                    if x <= 0:
                        raise CatalogError(f"{where}: {name}.{key} must be > 0 s or "
                                           f"{NOT_SUITABLE!r}, got {v!r}")
                    table[int(key)] = x
            out[name] = table
    return out


def _read(path: Path, key: str) -> list[dict]:
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise CatalogError(f"{path}: no such catalog file") from None
    except tomllib.TOMLDecodeError as exc:
        raise CatalogError(f"{path}: {exc}") from None
    entries = data.get(key)
    if not isinstance(entries, list) or not entries:
        raise CatalogError(f"{path}: no [[{key}]] entries")
    return entries


def _where(path: Path, key: str, i: int, entry: dict, id_field: str) -> str:
    ident = entry.get(id_field, f"#{i + 1}") if isinstance(entry, dict) else f"#{i + 1}"
    return f"{path}: [[{key}]] {id_field} {ident}"


def _load(path: Path, key: str, id_field: str, cls, schema) -> dict:
    """Every ``[[key]]`` entry of ``path`` as a checked ``cls``, by its ``id_field``."""
    entries: dict = {}
    for i, entry in enumerate(_read(path, key)):
        where = _where(path, key, i, entry, id_field)
        if not isinstance(entry, dict):
            raise CatalogError(f"{where}: not a table")
        item = cls(**_check(entry, schema, cls, where))
        ident = getattr(item, id_field)
        if ident in entries:
            raise CatalogError(f"{where}: {'option' if key == 'unit' else key} {ident} appears twice")
        entries[ident] = item
    return entries


def load_units(path: str | Path = PROPULSION_TOML) -> dict[int, PropulsionUnit]:
    """The propulsion units of ``path``, by option number."""
    return _load(Path(path), "unit", "option", PropulsionUnit, _UNIT_SCHEMA)


def load_batteries(path: str | Path = BATTERIES_TOML) -> dict[int, BatteryPack]:
    """The batteries of ``path``, by number."""
    return _load(Path(path), "battery", "number", BatteryPack, _BATTERY_SCHEMA)


def load_roll_actuators(path: str | Path = ROLL_TOML) -> dict[str, RollActuatorPart]:
    """The roll actuators of ``path``, by name; each with the fields its kind needs."""
    path = Path(path)
    parts = _load(path, "roll_actuator", "name", RollActuatorPart, _ROLL_SCHEMA)
    for name, part in parts.items():
        if name == "none":
            raise CatalogError(f"{path}: [[roll_actuator]] name 'none' is reserved (no actuator)")
        for needed in ROLL_KINDS[part.kind]:
            if getattr(part, needed) is None:
                raise CatalogError(f"{path}: [[roll_actuator]] name {name}: a {part.kind} "
                                   f"actuator needs {needed}")
    return parts


@lru_cache(maxsize=1)
def default_roll_actuators() -> dict[str, RollActuatorPart]:
    """The roll actuators shipped beside this module (loaded once)."""
    return load_roll_actuators()


@dataclass(frozen=True)
class Catalog:
    """Every propulsion unit and battery, looked up by number."""

    units: dict[int, PropulsionUnit]
    batteries: dict[int, BatteryPack]

    def unit(self, option: int) -> PropulsionUnit:
        try:
            return self.units[option]
        except KeyError:
            raise CatalogError(f"no propulsion option {option} in the catalog "
                               f"(options: {', '.join(map(str, sorted(self.units)))})") from None

    def battery(self, number: int) -> BatteryPack:
        try:
            return self.batteries[number]
        except KeyError:
            raise CatalogError(f"no battery {number} in the catalog "
                               f"(batteries: {', '.join(map(str, sorted(self.batteries)))})") from None


def load_catalog(propulsion: str | Path = PROPULSION_TOML,
                 batteries: str | Path = BATTERIES_TOML) -> Catalog:
    """Load and check both catalog files."""
    return Catalog(load_units(propulsion), load_batteries(batteries))


def add_catalog_arguments(parser) -> None:
    """The ``--units-toml`` / ``--batteries-toml`` options every command that reads the catalog takes."""
    parser.add_argument("--units-toml", default=str(PROPULSION_TOML),
                        help="propulsion catalog to read (default: the shipped propulsion.toml)")
    parser.add_argument("--batteries-toml", default=str(BATTERIES_TOML),
                        help="battery catalog to read (default: the shipped batteries.toml)")


def catalog_from_arguments(args) -> Catalog:
    return load_catalog(args.units_toml, args.batteries_toml)


@lru_cache(maxsize=1)
def default_catalog() -> Catalog:
    """The catalog shipped beside this module (loaded once)."""
    return load_catalog()
