"""The old reader of mission files, kept only until its last users move to ``missions.spec``.

Every mission module reads the typed ``MissionSpec`` now (``spec.as_spec`` still accepts one of
these objects); what imports this module is listed in the round's report. Delete it when
nothing does.

Mission parameter files (``missions/*.toml``): load, override by dotted name, read with checks.

A mission file has sections (``[world]``, ``[start]``, ``[design]``, ``[gait]``, ``[pilot]``,
``[success]`` ...). Sweeps and command-line options change values by dotted name
(``"gait.period_s"``) without touching the file. A wrong value is reported with the file and the
key: ``missions/wall.toml: gait.period_s must be > 0 (got -1)``.
"""

from __future__ import annotations

import copy
import math
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from rhex_mj.errors import ModelError, RhexError
from rhex_mj.paths import MISSIONS_DIR

_MISSING = object()


class MissionConfig:
    """The parsed contents of one mission file, plus overrides."""

    def __init__(self, data: dict, path: Path):
        self.data = data
        self.path = Path(path)

    @classmethod
    def load(cls, name_or_path: str | Path, overrides: Mapping[str, Any] | None = None) -> "MissionConfig":
        """Load ``missions/NAME.toml`` (or a path) and apply ``{"section.key": value}`` overrides."""
        path = Path(name_or_path)
        if path.suffix != ".toml":
            path = MISSIONS_DIR / f"{name_or_path}.toml"
        if not path.is_file():
            known = sorted(p.stem for p in MISSIONS_DIR.glob("*.toml"))
            raise RhexError(f"unknown mission {str(name_or_path)!r}: no {path}"
                            f" (missions: {', '.join(known)})")
        try:
            data = tomllib.loads(path.read_text())
        except tomllib.TOMLDecodeError as exc:
            raise ModelError(f"{path}: {exc}") from None
        config = cls(data, path)
        for key, value in (overrides or {}).items():
            config.set(key, value)
        return config

    def copy(self) -> "MissionConfig":
        return MissionConfig(copy.deepcopy(self.data), self.path)

    def set(self, dotted: str, value: Any) -> None:
        *sections, key = dotted.split(".")
        node = self.data
        for s in sections:
            node = node.setdefault(s, {})
            if not isinstance(node, dict):
                raise RhexError(f"{self.path}: {dotted} does not name a value (section {s} is a value)")
        node[key] = value

    def raw(self, dotted: str, default: Any = _MISSING) -> Any:
        node: Any = self.data
        for part in dotted.split("."):
            if not isinstance(node, dict) or part not in node:
                if default is _MISSING:
                    raise RhexError(f"{self.path}: missing {dotted}")
                return default
            node = node[part]
        return node

    def number(self, dotted: str, default: Any = _MISSING, *, min: float | None = None,
               positive: bool = False, max: float | None = None) -> float:
        """A finite number, checked against the bounds; errors name the file and the key."""
        value = self.raw(dotted, default)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise RhexError(f"{self.path}: {dotted} must be a number (got {value!r})")
        value = float(value)
        if not math.isfinite(value):
            raise RhexError(f"{self.path}: {dotted} must be finite (got {value})")
        if positive and value <= 0:
            raise RhexError(f"{self.path}: {dotted} must be > 0 (got {value:g})")
        if min is not None and value < min:
            raise RhexError(f"{self.path}: {dotted} must be >= {min:g} (got {value:g})")
        if max is not None and value > max:
            raise RhexError(f"{self.path}: {dotted} must be <= {max:g} (got {value:g})")
        return value

    def integer(self, dotted: str, default: Any = _MISSING, *, min: int | None = None) -> int:
        value = self.raw(dotted, default)
        if isinstance(value, float) and value.is_integer():
            value = int(value)
        if isinstance(value, bool) or not isinstance(value, int):
            raise RhexError(f"{self.path}: {dotted} must be a whole number (got {value!r})")
        if min is not None and value < min:
            raise RhexError(f"{self.path}: {dotted} must be >= {min} (got {value})")
        return value

    def section(self, name: str) -> dict:
        value = self.raw(name, {})
        if not isinstance(value, dict):
            raise RhexError(f"{self.path}: [{name}] must be a section")
        return value

    def file(self, dotted: str) -> Path:
        """A path written relative to the mission file."""
        value = self.raw(dotted)
        if not isinstance(value, str):
            raise RhexError(f"{self.path}: {dotted} must be a file name")
        return (self.path.parent / value).resolve()
