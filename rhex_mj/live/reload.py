"""Rebuild the simulation when a file it is made of is saved: the viewer's live-edit logic.

Headless and testable on its own (``rhex_mj.view`` only draws it). A ``Source`` is what the
user asked to see: a mission (by name or ``.toml`` path, with any ``--set`` overrides, built by
``rhex_mj.missions.registry``) or a bare robot XML (a ``Simulation`` with the ground mission's
gait). A ``Reloader`` polls the
modification stamps of every file the model is made of (the XML, its ``<include>``s and meshes,
the mission's TOML and any file it names, the component catalog) and, on a change, builds a
fresh ``Simulation`` from the keyframe. A broken edit reports the compiler's one line (file,
line, what; for a mission world, the included file that holds the broken element, not the
world's top file at "line 0") and keeps the last good simulation running; the next save tries
again.

Forces are installed per ``Simulation.advance`` call (``forces.installed``), so the new model's
``ForceModel`` is the only callback that runs once the new simulation is stepped; the old one is
dropped with its model.
"""

from __future__ import annotations

import os
import re
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco

from rhex_mj.errors import ModelError, RhexError
from rhex_mj.hardware.design import selected_design, thrusters_of
from rhex_mj.missions.ground import gait_from
from rhex_mj.missions.registry import MISSIONS, build_mission, load_mission
from rhex_mj.missions.spec import Override
from rhex_mj.paths import CATALOG_DIR, MISSIONS_DIR
from rhex_mj.physics.forces import ForceModel
from rhex_mj.physics.model import load_model
from rhex_mj.physics.sim import Simulation

_DATA_SUFFIXES = (".xml", ".toml", ".stl", ".obj", ".msh", ".png", ".mjb")

Stamp = tuple[int, int, int] | None
"""(mtime_ns, size, inode) of a file, None while it is missing. A save by rename changes the
inode, an in-place save the mtime or the size."""


def stamp(path: Path) -> Stamp:
    try:
        st = os.stat(path)
    except OSError:
        return None
    return (st.st_mtime_ns, st.st_size, st.st_ino)


def xml_files(path: Path) -> list[Path]:
    """The XML and everything it pulls in (``<include>``s, meshes, textures, height fields).

    Includes come from MuJoCo's own scanner; asset files are resolved the way the compiler does
    (against the top file's folder and the final ``meshdir``/``texturedir``), because the scanner
    ignores a ``<compiler meshdir>`` given after an include. A file that does not parse yields
    what can be found: it is watched all the same, so a fix is seen.
    """
    path = Path(path).resolve()
    found = [path]
    try:
        deps = [Path(d) for d in mujoco.mju_getXMLDependencies(str(path))]
    except Exception:  # noqa: BLE001 - any parse failure: watch the file itself
        deps = []
    found += [d.resolve() for d in deps if d.suffix == ".xml" or d.is_file()]
    try:
        spec = mujoco.MjSpec.from_file(str(path))
    except Exception:  # noqa: BLE001
        return list(dict.fromkeys(found))
    top = path.parent
    for folder, files in ((spec.meshdir, [m.file for m in spec.meshes]),
                          (spec.texturedir, [t.file for t in spec.textures]),
                          (spec.meshdir, [h.file for h in spec.hfields])):
        found += [(top / folder / f).resolve() for f in files if f]
    return list(dict.fromkeys(found))


def _named_files(node: Any, base: Path) -> Iterable[Path]:
    """Every string in a parsed TOML that names an existing data file relative to ``base``."""
    if isinstance(node, dict):
        for value in node.values():
            yield from _named_files(value, base)
    elif isinstance(node, list):
        for value in node:
            yield from _named_files(value, base)
    elif isinstance(node, str) and node.endswith(_DATA_SUFFIXES):
        candidate = (base / node).resolve()
        if candidate.is_file():
            yield candidate


@dataclass(frozen=True)
class Source:
    """What the viewer shows: a mission (name or ``.toml``) or a robot XML file."""

    mission: str | None = None
    xml: Path | None = None
    overrides: tuple[Override, ...] = ()  # --set, applied at every build

    @classmethod
    def parse(cls, text: str) -> "Source":
        """A command-line argument: ``ground``, ``missions/pond.toml`` or ``assets/rhex.xml``."""
        if text.endswith(".xml"):
            path = Path(text)
            if not path.is_file():
                raise RhexError(f"{text}: no such XML file")
            return cls(xml=path.resolve())
        if text.endswith(".toml"):
            if not Path(text).is_file():
                raise RhexError(f"{text}: no such mission file")
            return cls(mission=str(Path(text).resolve()))
        if text not in MISSIONS:
            raise RhexError(f"unknown mission {text!r} (choose from {', '.join(MISSIONS)},"
                            " or give a mission .toml or a robot .xml file)")
        return cls(mission=text)

    @property
    def label(self) -> str:
        if self.mission is None:
            return _short(self.xml)
        name = self.mission
        return f"mission {_short(Path(name)) if name.endswith('.toml') else name}"

    def build(self, log_hz: float = 100.0) -> Simulation:
        """A fresh simulation at its start (keyframe), controllers started."""
        if self.mission is not None:
            return build_mission(self.mission, self.overrides, log_hz=log_hz)
        return build_xml(self.xml, log_hz=log_hz)

    def files(self) -> list[Path]:
        """Every file a change to which changes the simulation (deduplicated, in order)."""
        if self.mission is not None:
            _, spec = load_mission(self.mission, self.overrides)
            found = [Path(spec.path).resolve()]
            named = [*map(Path, spec.files()), *_named_files(dict(spec.table), Path(spec.path).parent)]
            for path in dict.fromkeys(p.resolve() for p in named):
                found += xml_files(path) if path.suffix == ".xml" else [path]
            found += sorted(CATALOG_DIR.glob("*.toml"))
        else:
            found = xml_files(self.xml) + [(MISSIONS_DIR / "ground.toml").resolve()]
        return list(dict.fromkeys(found))


def build_xml(path: Path, log_hz: float = 100.0) -> Simulation:
    """A robot XML on its own: the ground mission's gait walking it, and the selected thruster
    at the ``thruster`` site if the model has one (off until the user switches it on): the
    design table's pick from the catalog (its thrust only; the XML's masses stay as written)."""
    model = load_model(path)
    thrusters = [t for t in thrusters_of(selected_design())
                 if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, t.site) >= 0]
    gait = gait_from(load_mission("ground")[1])
    sim = Simulation(model, ForceModel(model, thrusters), controllers=[gait], log_hz=log_hz)
    gait.start(sim)
    return sim


_UNPLACED = re.compile(r"^(?:.*?: )?(?:Error: )?(?P<what>.*?)\s*Element name '(?P<name>[^']+)',"
                       r" id \d+, line 0\s*$")
"""MuJoCo's compiler on an edited spec knows the element but not its file or line: ``Error:
material 'x' not found in geom 4 Element name 'shell', id 4, line 0``."""


def locate_element(message: str, files: Iterable[Path]) -> str:
    """Name the file and line that define the element a compile error is about.

    A compile error of a mission world (its spec edited by the design, then compiled) comes
    back as ``missions/wall.xml: ... line 0`` whatever file holds the element; the element's
    name is unique in the model, so the first of the model's XML files that has
    ``name="that"`` is where it is. The message as it was when none has it."""
    match = _UNPLACED.match(" ".join(message.split()))
    if not match:
        return message
    name_attr = re.compile(r"""\bname\s*=\s*["']%s["']""" % re.escape(match.group("name")))
    for path in files:
        if Path(path).suffix != ".xml":
            continue
        try:
            lines = Path(path).read_text().splitlines()
        except (OSError, UnicodeDecodeError):
            continue
        for number, line in enumerate(lines, 1):
            if name_attr.search(line):
                return (f"{_short(Path(path))} line {number}: {match.group('what').rstrip(' .')}"
                        f" (element {match.group('name')!r})")
    return message


def describe(exc: BaseException, files: Iterable[Path] = ()) -> str:
    """One line for any build failure (our own errors already are one line), with the file and
    line of the element a compile error is about when ``files`` (the model's) have it."""
    if isinstance(exc, RhexError):
        return locate_element(str(exc), files)
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


class Reloader:
    """Holds the current simulation and replaces it when its files change.

    ``poll()`` is cheap (one ``stat`` per file): call it every frame. A change is acted on once
    the files have been quiet for ``settle_s`` (an editor's save can take several writes).
    ``generation`` counts the simulations built; ``error`` is the last failure's line, None
    once a build succeeds again.
    """

    def __init__(self, source: Source, *, on_message: Callable[[str], None] = print,
                 settle_s: float = 0.15, log_hz: float = 100.0,
                 clock: Callable[[], float] = time.monotonic):
        self.source = source
        self.on_message = on_message
        self.settle_s = settle_s
        self.log_hz = log_hz
        self.clock = clock
        self.error: str | None = None
        self.generation = 0
        self._watch: list[Path] = []
        self._seen: dict[Path, Stamp] = {}
        self._built_from: dict[Path, Stamp] = {}
        self._changed_at = clock()
        # The first build has nothing to fall back on: its error goes to the caller.
        self._scan_files()
        try:
            self.sim: Simulation = source.build(log_hz=log_hz)
        except ModelError as exc:
            raise ModelError(describe(exc, self._watch)) from None
        self._spare = self._spare_build()
        self.generation = 1
        self._scan_files()

    @property
    def files(self) -> list[Path]:
        return list(self._watch)

    def _scan_files(self) -> None:
        """Refresh the list of files to watch and record their stamps as built-from."""
        try:
            files = self.source.files()
        except Exception:  # noqa: BLE001 - a broken TOML: keep watching what we had
            files = []
        self._watch = list(dict.fromkeys([*files, *self._watch]))
        self._seen = {p: stamp(p) for p in self._watch}
        self._built_from = dict(self._seen)

    def changed_files(self) -> list[Path]:
        """Files whose stamp differs from the one the current simulation was built from."""
        return [p for p in self._watch if self._seen.get(p) != self._built_from.get(p)]

    def poll(self) -> bool:
        """Look for saved files; rebuild once they settle. True when a new simulation is in."""
        now = self.clock()
        current = {p: stamp(p) for p in self._watch}
        if current != self._seen:
            self._seen = current
            self._changed_at = now
        if not self.changed_files() or now - self._changed_at < self.settle_s:
            return False
        names = ", ".join(_short(p) for p in self.changed_files())
        return self.rebuild(f"{names} changed")

    def rebuild(self, reason: str = "reload") -> bool:
        """Build from the files as they are now; keep the running simulation on failure."""
        try:
            sim = self.source.build(log_hz=self.log_hz)
        except Exception as exc:  # noqa: BLE001 - any failure must leave the viewer running
            self.error = describe(exc, self._watch)
            self._scan_files()  # don't retry until the next save
            self.on_message(f"{reason}: {self.error} -- keeping the last good model")
            return False
        self.sim = sim
        self._spare = self._spare_build()
        self.generation += 1
        was_broken, self.error = self.error is not None, None
        self._scan_files()
        fixed = " (fixed)" if was_broken else ""
        self.on_message(f"{reason}: reloaded {self.source.label}{fixed}, restarted from the keyframe")
        return True

    def _spare_build(self) -> Simulation | None:
        """A second simulation from the same files, never stepped: what a reset starts while
        the files are broken (a built simulation's controllers keep state a ``start`` does not
        clear: the pilot's phase and charge, the 3D roll keeper's line and integrals). None if
        this build failed (the files changed in between)."""
        try:
            return self.source.build(log_hz=self.log_hz)
        except Exception:  # noqa: BLE001 - the reset falls back to the running model
            return None

    def restart(self) -> None:
        """Back to the start: rebuilt from the files, or, while they are broken, the spare
        built with the last good model (every controller new); once that is used, the last good
        model reset to its keyframe with its controllers started again."""
        if self.rebuild("reset"):
            return
        if self._spare is not None:
            self.sim, self._spare = self._spare, None
            self.generation += 1
            self.on_message("reset: the last good model, built afresh from its keyframe")
            return
        sim = self.sim
        sim.reset()
        for c in sim.controllers:
            start = getattr(c, "start", None)
            if callable(start):
                start(sim)
        self.on_message("reset: the last good model, from its keyframe (controllers restarted,"
                        " not rebuilt: save a good file to start afresh)")


def _short(path: Path) -> str:
    try:
        return str(path.relative_to(Path.cwd()))
    except ValueError:
        return str(path)
