"""Parametric sweeps: many headless mission runs over a design space, in parallel, resumable.

``python -m rhex_mj.sweep SWEEP.toml [--workers N] [--out DIR] [--resume] [--scheduler ADDRESS]``

A sweep file (examples in ``missions/sweeps/``) names missions and variables. Every variable is
a dotted override into the mission file (``"gait.period_s"``, ``"design.option"``), given as

- a list: ``"design.battery" = [1, 2, 3]``
- a range: ``{ start = 0.2, stop = 0.3, step = 0.05 }`` (stop included) or ``{ ..., num = 5 }``
- a Latin-hypercube sample: ``{ low = 0.15, high = 0.35 }`` (``integer = true`` for whole
  numbers) or ``{ choices = [5, 6, 7] }``; ``[sweep] samples`` points, ``[sweep] seed``.
Any of them can carry ``missions = ["wall"]`` to apply to those missions only. Lists and ranges
combine as a grid, times the sample. ``[monte_carlo]`` repeats every point over seeded random
disturbances (thrust scatter, mass error, a gust; see ``Disturbance``) and the summary gives
each point's success rate with a Wilson interval.

Results stream to ``DIR/runs.jsonl``, one JSON line a run, written whole and flushed as each run
ends: the run id (a hash of the mission file's values as the run sees them, its length and its
disturbance: the same run has the same id in every sweep), every input, every field of the mission
summary, the catalog facts of its design (cost, mass, fit), the run's wall time and
the error text of a run that raised. ``--resume`` skips the ids already there and drops a torn
last line; a run that raises, hangs past ``[sweep] run_timeout_s`` (local pool) or kills its
worker is a failed row, never a dead sweep. At the end: ``table.csv`` (sorted by run id, so the same sweep
gives the same table on any backend), ``summary.md`` and plots (``rhex_mj.sweep_plots``).

Backends. Locally a pool of worker processes (forked from a forkserver that has imported the
missions once; spawned where there is none), one per core by default, each running one run at a
time: MuJoCo's callbacks are global to a process, so runs never share one. Each worker turns on
the model cache (``rhex_mj.model.set_model_cache``): a world file is compiled once per worker and
every run gets its own copy. ``--scheduler tcp://HOST:PORT`` sends the same runs
to a dask.distributed cluster (workers need rhex_mj installed; a lock keeps one run at a time per
worker process even when a worker has several threads); ``--scheduler local`` starts a
LocalCluster. Same seeds, same numbers, whichever backend.
"""

from __future__ import annotations

import ast
import hashlib
import itertools
import json
import math
import os
import sys
import threading
import time
import tomllib
import traceback
from collections import deque
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from rhex_mj.errors import ArgumentParser, RhexError, positive_int, run_cli
from rhex_mj.output import atomic_write_text, write_json

TABLE_NAME = "runs.jsonl"
TIMING_FIELDS = frozenset({"run_wall_s", "run_cpu_s", "wall_time_s", "realtime_factor", "worker"})
"""Row fields that measure the machine, not the robot: left out when comparing tables."""
ROW_FIELDS = ("run_id", "mission", "status", "success", "failure_reason", "error", "seed",
              "run_wall_s", "worker")
MC_KEYS = ("mc.thrust_scale", "mc.mass_scale", "mc.gust_mps", "mc.gust_start_s")
"""The disturbance inputs of a Monte-Carlo row, in the order the success map prefers them."""


# ---------------------------------------------------------------------------------------------
# Sweep files
# ---------------------------------------------------------------------------------------------

@dataclass
class Variable:
    """One swept input: a dotted override, its values (grid) or its sampling range (LHS)."""

    name: str
    values: list | None = None  # grid values
    low: float | None = None  # LHS, continuous
    high: float | None = None
    integer: bool = False
    choices: list | None = None  # LHS, categorical
    missions: tuple[str, ...] | None = None  # None: every mission of the sweep

    @property
    def sampled(self) -> bool:
        return self.values is None

    def applies(self, mission: str) -> bool:
        return self.missions is None or mission in self.missions


@dataclass
class MonteCarlo:
    """Random disturbances, drawn per seed (the same draws for every design point)."""

    runs: int = 0
    seed: int = 0
    thrust_sigma: float = 0.0  # each thruster's max thrust x N(1, sigma)
    mass_sigma: float = 0.0  # body mass x N(1, sigma)
    gust_speed_mps: tuple[float, float] = (0.0, 0.0)  # uniform wind speed of the gust
    gust_duration_s: float = 1.0
    gust_start_s: tuple[float, float] = (0.0, 0.0)  # uniform start time

    @property
    def active(self) -> bool:
        return self.runs > 0

    def draw(self, index: int) -> dict:
        """The disturbance of Monte-Carlo run ``index`` (depends only on seed and index)."""
        rng = np.random.default_rng([self.seed, index])
        thrust = 1.0 + self.thrust_sigma * rng.standard_normal()
        mass = 1.0 + self.mass_sigma * rng.standard_normal()
        speed = rng.uniform(*self.gust_speed_mps)
        sign = 1.0 if rng.random() < 0.5 else -1.0  # head or tail wind
        start = rng.uniform(*self.gust_start_s)
        out = {"mc.thrust_scale": round(max(thrust, 0.0), 6),
               "mc.mass_scale": round(max(mass, 0.05), 6),
               "mc.gust_mps": round(sign * speed, 6),
               "mc.gust_start_s": round(start, 6),
               "mc.gust_duration_s": self.gust_duration_s}
        return out


@dataclass
class Report:
    margins: list[str] = field(default_factory=list)  # summary fields, larger is safer
    cost: str | None = None  # summary or row field; default: cost from the catalog
    map: tuple[str, str] | None = None  # the two variables of the success map
    require: list[str] = field(default_factory=list)  # row fields that must be true too
    derived: dict[str, str] = field(default_factory=dict)  # margin name -> expression of fields
    show: list[str] = field(default_factory=list)  # more row fields in the setups table
    setup: list[str] = field(default_factory=list)  # the variables that make a setup (default: all)


_EXPR_NODES = (ast.Expression, ast.BinOp, ast.UnaryOp, ast.Add, ast.Sub, ast.Mult, ast.Div,
               ast.USub, ast.UAdd, ast.Constant, ast.Name, ast.Load)


def parse_margin(path: Path, text: str) -> tuple[str, str | None]:
    """``"field"`` or ``"name = expression"`` (numbers, row fields, + - * /): (name, expression).

    Margins are "larger is safer"; a figure where smaller is safer becomes one by subtraction,
    e.g. ``"battery_left = 1 - battery_used_fraction"``.
    """
    name, _, expr = text.partition("=")
    name, expr = name.strip(), expr.strip()
    if not name.isidentifier():
        raise _err(path, "report.margins", f"entry {text!r}: {name!r} is not a field name")
    if not _:
        return name, None
    try:
        tree = ast.parse(expr, mode="eval")
    except SyntaxError:
        raise _err(path, "report.margins", f"entry {text!r}: {expr!r} is not an expression") from None
    for node in ast.walk(tree):
        if not isinstance(node, _EXPR_NODES) or (isinstance(node, ast.Constant)
                                                 and not isinstance(node.value, (int, float))):
            raise _err(path, "report.margins", f"entry {text!r}: only numbers, field names and + - * /")
    return name, expr


def eval_margin(expr: str, row: Mapping[str, Any]) -> float | None:
    """The value of a margin expression on a row; None where a field is missing or not a number."""
    def ev(node):
        if isinstance(node, ast.Expression):
            return ev(node.body)
        if isinstance(node, ast.Constant):
            return float(node.value)
        if isinstance(node, ast.Name):
            v = row.get(node.id)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise LookupError(node.id)
            return float(v)
        if isinstance(node, ast.UnaryOp):
            return -ev(node.operand) if isinstance(node.op, ast.USub) else ev(node.operand)
        a, b = ev(node.left), ev(node.right)
        op = type(node.op)
        if op is ast.Div:
            return a / b if b != 0 else math.nan
        return a + b if op is ast.Add else a - b if op is ast.Sub else a * b

    try:
        value = ev(ast.parse(expr, mode="eval"))
    except LookupError:
        return None
    return value if math.isfinite(value) else None


@dataclass
class SweepSpec:
    path: Path
    name: str
    missions: list[str]
    variables: list[Variable]
    seconds: float | None = None
    samples: int = 0
    seed: int = 0
    run_timeout_s: float | None = None
    monte_carlo: MonteCarlo = field(default_factory=MonteCarlo)
    report: Report = field(default_factory=Report)


def _err(path: Path, key: str, what: str) -> RhexError:
    return RhexError(f"{path}: {key} {what}")


def _number(path, key, value, *, positive=False, whole=False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise _err(path, key, f"must be a number (got {value!r})")
    if whole and not float(value).is_integer():
        raise _err(path, key, f"must be a whole number (got {value!r})")
    if positive and value <= 0:
        raise _err(path, key, f"must be > 0 (got {value!r})")
    return int(value) if whole else value


def _range_values(path: Path, key: str, spec: dict) -> list:
    start = _number(path, f"{key}.start", spec["start"])
    if "stop" not in spec:
        raise _err(path, f"{key}.stop", "is missing")
    stop = _number(path, f"{key}.stop", spec["stop"])
    if ("step" in spec) == ("num" in spec):
        raise _err(path, key, "needs exactly one of step or num")
    if "num" in spec:
        num = _number(path, f"{key}.num", spec["num"], positive=True, whole=True)
        values = np.linspace(start, stop, num)
    else:
        step = _number(path, f"{key}.step", spec["step"])
        if step == 0 or (stop - start) * step < 0:
            raise _err(path, key, f"step {step!r} does not go from {start!r} to {stop!r}")
        count = int(math.floor((stop - start) / step + 1e-9)) + 1
        values = start + step * np.arange(count)
    if all(isinstance(v, int) and not isinstance(v, bool) for v in
           (start, stop, spec.get("step", 1))) and "num" not in spec:
        return [int(round(v)) for v in values]
    return [round(float(v), 12) for v in values]


def _variable(path: Path, name: str, spec: Any, missions: list[str]) -> Variable:
    key = f"variables.{name!r}" if "." in name else f"variables.{name}"
    if "." not in name:
        raise _err(path, key, "must be a dotted mission-file name such as \"gait.period_s\"")
    only = None
    if isinstance(spec, dict):
        spec = dict(spec)
        if "missions" in spec:
            only = spec.pop("missions")
            if not isinstance(only, list) or not all(m in missions for m in only):
                raise _err(path, f"{key}.missions", f"must list missions of this sweep ({', '.join(missions)})")
            only = tuple(only)
        if set(spec) == {"values"}:
            spec = spec["values"]
    if isinstance(spec, list):
        if not spec:
            raise _err(path, key, "has no values")
        return Variable(name, values=list(spec), missions=only)
    if not isinstance(spec, dict):
        return Variable(name, values=[spec], missions=only)
    if "start" in spec:
        unknown = set(spec) - {"start", "stop", "step", "num"}
        if unknown:
            raise _err(path, key, f"has unknown keys {sorted(unknown)} for a range")
        return Variable(name, values=_range_values(path, key, spec), missions=only)
    if "choices" in spec:
        if not isinstance(spec["choices"], list) or not spec["choices"] or len(spec) > 1:
            raise _err(path, key, "choices must be a non-empty list (and nothing else)")
        return Variable(name, choices=list(spec["choices"]), missions=only)
    if "low" in spec and "high" in spec:
        unknown = set(spec) - {"low", "high", "integer"}
        if unknown:
            raise _err(path, key, f"has unknown keys {sorted(unknown)} for a sample")
        low = _number(path, f"{key}.low", spec["low"])
        high = _number(path, f"{key}.high", spec["high"])
        if high <= low:
            raise _err(path, key, f"high must be > low (got {low!r}, {high!r})")
        return Variable(name, low=low, high=high, integer=bool(spec.get("integer", False)),
                        missions=only)
    raise _err(path, key, "must be a list, a range {start, stop, step|num}, a sample {low, high}"
                          " or {choices}")


def _pair(path, key, value) -> tuple[float, float]:
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return (float(value), float(value))
    if (isinstance(value, list) and len(value) == 2
            and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)
            and value[0] <= value[1]):
        return (float(value[0]), float(value[1]))
    raise _err(path, key, f"must be a number or [low, high] (got {value!r})")


def load_sweep(path: str | Path) -> SweepSpec:
    """Read and check a sweep file; any mistake is one line naming the file and the key."""
    from rhex_mj.missions.registry import MISSIONS

    path = Path(path)
    if not path.is_file():
        raise RhexError(f"{path}: no such sweep file")
    try:
        data = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise RhexError(f"{path}: {exc}") from None
    unknown = set(data) - {"sweep", "variables", "monte_carlo", "report"}
    if unknown:
        raise _err(path, f"[{sorted(unknown)[0]}]", "is not a sweep section"
                   " (sweep, variables, monte_carlo, report)")
    head = data.get("sweep", {})
    missions = head.get("missions", ["ground"])
    if isinstance(missions, str):
        missions = [missions]
    if not isinstance(missions, list) or not missions:
        raise _err(path, "sweep.missions", "must be a list of mission names")
    for i, m in enumerate(missions):
        if not isinstance(m, str):
            raise _err(path, "sweep.missions", f"must be names or .toml files (got {m!r})")
        if m.endswith(".toml"):  # a mission file of one's own, relative to the sweep file
            file = (path.parent / m).resolve()
            if not file.is_file():
                raise _err(path, "sweep.missions", f"names {m!r}: no such mission file {file}")
            missions[i] = str(file)
        elif m not in MISSIONS:
            raise _err(path, "sweep.missions", f"names unknown mission {m!r} (known: {', '.join(MISSIONS)},"
                       " or a mission .toml file)")
    variables = [_variable(path, k, v, missions) for k, v in data.get("variables", {}).items()]
    spec = SweepSpec(path=path, name=str(head.get("name", path.stem)), missions=missions,
                     variables=variables)
    if "seconds" in head:
        spec.seconds = float(_number(path, "sweep.seconds", head["seconds"], positive=True))
    if "run_timeout_s" in head:
        spec.run_timeout_s = float(_number(path, "sweep.run_timeout_s", head["run_timeout_s"], positive=True))
    spec.seed = _number(path, "sweep.seed", head.get("seed", 0), whole=True)
    sampled = [v for v in variables if v.sampled]
    spec.samples = _number(path, "sweep.samples", head.get("samples", 0), whole=True)
    if sampled and spec.samples <= 0:
        raise _err(path, "sweep.samples", f"must be > 0: {sampled[0].name} is sampled")
    if spec.samples and not sampled:
        raise _err(path, "sweep.samples", "is set but no variable is sampled ({low, high} or {choices})")
    mc = data.get("monte_carlo", {})
    if mc:
        known = {"runs", "seed", "thrust_sigma", "mass_sigma", "gust_speed_mps",
                 "gust_duration_s", "gust_start_s"}
        if set(mc) - known:
            raise _err(path, f"monte_carlo.{sorted(set(mc) - known)[0]}", "is not a Monte-Carlo setting")
        spec.monte_carlo = MonteCarlo(
            runs=_number(path, "monte_carlo.runs", mc.get("runs", 0), positive=True, whole=True),
            seed=_number(path, "monte_carlo.seed", mc.get("seed", 0), whole=True),
            thrust_sigma=float(_number(path, "monte_carlo.thrust_sigma", mc.get("thrust_sigma", 0.0))),
            mass_sigma=float(_number(path, "monte_carlo.mass_sigma", mc.get("mass_sigma", 0.0))),
            gust_speed_mps=_pair(path, "monte_carlo.gust_speed_mps", mc.get("gust_speed_mps", 0.0)),
            gust_duration_s=float(_number(path, "monte_carlo.gust_duration_s",
                                          mc.get("gust_duration_s", 1.0), positive=True)),
            gust_start_s=_pair(path, "monte_carlo.gust_start_s", mc.get("gust_start_s", 0.0)))
    rep = data.get("report", {})
    margins = rep.get("margins", [])
    if isinstance(margins, str):
        margins = [margins]
    if not isinstance(margins, list) or not all(isinstance(m, str) for m in margins):
        raise _err(path, "report.margins", "must be a list of summary field names")
    require = rep.get("require", [])
    if not isinstance(require, list) or not all(isinstance(m, str) for m in require):
        raise _err(path, "report.require", "must be a list of row field names (e.g. design_fits)")
    show = rep.get("show", [])
    if not isinstance(show, list) or not all(isinstance(m, str) for m in show):
        raise _err(path, "report.show", "must be a list of row field names (e.g. design_mass_kg)")
    setup = rep.get("setup", [])
    names = [v.name for v in variables]
    if not isinstance(setup, list) or not all(n in names for n in setup):
        raise _err(path, "report.setup", f"must list variables of the sweep ({', '.join(names)})")
    unknown = set(rep) - {"margins", "cost", "map", "require", "show", "setup"}
    if unknown:
        raise _err(path, f"report.{sorted(unknown)[0]}",
                   "is not a report setting (margins, cost, map, require, show, setup)")
    parsed = [parse_margin(path, m) for m in margins]
    spec.report = Report(margins=[n for n, _ in parsed], cost=rep.get("cost"), require=require,
                         derived={n: e for n, e in parsed if e is not None}, show=show,
                         setup=setup)
    if "map" in rep:
        m = rep["map"]
        names = [v.name for v in variables] + (list(MC_KEYS) if spec.monte_carlo.active else [])
        if not (isinstance(m, list) and len(m) == 2 and all(x in names for x in m)):
            raise _err(path, "report.map", f"must name two variables of the sweep ({', '.join(names)})")
        spec.report.map = (m[0], m[1])
    return spec


# ---------------------------------------------------------------------------------------------
# Expanding a sweep into runs
# ---------------------------------------------------------------------------------------------

def latin_hypercube(n: int, d: int, seed: int) -> np.ndarray:
    """n points in [0, 1)^d, one in each of n equal strata along every axis (McKay et al. 1979).

    Written out (a permutation of strata per axis, a uniform offset inside each stratum) rather
    than taken from scipy so that the draws depend only on numpy's generator and the seed.
    """
    rng = np.random.default_rng(seed)
    u = np.empty((n, d))
    for j in range(d):
        u[:, j] = (rng.permutation(n) + rng.random(n)) / n
    return u


def _sample_points(spec: SweepSpec) -> list[dict]:
    sampled = [v for v in spec.variables if v.sampled]
    if not sampled:
        return [{}]
    u = latin_hypercube(spec.samples, len(sampled), spec.seed)
    points = []
    for row in u:
        point = {}
        for var, x in zip(sampled, row):
            if var.choices is not None:
                point[var.name] = var.choices[min(int(x * len(var.choices)), len(var.choices) - 1)]
            elif var.integer:
                lo, hi = math.ceil(var.low), math.floor(var.high)
                point[var.name] = int(min(lo + int(x * (hi - lo + 1)), hi))
            else:
                point[var.name] = round(var.low + x * (var.high - var.low), 9)
        points.append(point)
    return points


def run_id(mission: str, overrides: Mapping[str, Any], seconds: float | None,
           disturbance: Mapping[str, Any] | None) -> str:
    """A stable id: the same mission, inputs, length and disturbance give the same id anywhere.

    The inputs are the mission file as the run sees it (its parsed values with the overrides
    applied), so an edit of the mission file makes new runs on ``--resume`` rather than reusing
    rows of the old file, and a comment changes nothing. (World XML and catalog edits are not
    seen: start a new ``--out`` after one.)
    """
    from rhex_mj.missions.config import MissionConfig

    config = MissionConfig.load(mission, overrides)
    key = {"mission": mission, "config": config.data, "seconds": seconds,
           "disturbance": dict(sorted((disturbance or {}).items()))}
    text = json.dumps(key, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def expand(spec: SweepSpec) -> list[dict]:
    """Every run of the sweep as a task dict (mission, overrides, seconds, seed, disturbance)."""
    grid = [v for v in spec.variables if not v.sampled]
    combos = list(itertools.product(*[[(v, x) for x in v.values] for v in grid]))
    samples = _sample_points(spec)
    mc = spec.monte_carlo
    draws = [(i, mc.draw(i)) for i in range(mc.runs)] if mc.active else [(None, None)]
    tasks, seen = [], set()
    for mission in spec.missions:
        for combo in combos:
            for sample in samples:
                overrides = {v.name: x for v, x in combo if v.applies(mission)}
                overrides.update({k: x for k, x in sample.items()
                                  if next(v for v in spec.variables if v.name == k).applies(mission)})
                for seed, disturbance in draws:
                    rid = run_id(mission, overrides, spec.seconds, disturbance)
                    if rid in seen:  # a variable that does not apply to this mission
                        continue
                    seen.add(rid)
                    tasks.append({"run_id": rid, "mission": mission, "overrides": overrides,
                                  "seconds": spec.seconds, "seed": seed,
                                  "disturbance": disturbance})
    return tasks


# ---------------------------------------------------------------------------------------------
# One run (in a worker process)
# ---------------------------------------------------------------------------------------------

class Disturbance:
    """Monte-Carlo disturbances applied to a built simulation, then undone (see ``run_one``).

    Applied at the run's first log sample (step 0, before any physics), through the mission's
    ``on_sample`` hook, so no mission needs to know about them:
    - mass error: the torso's mass and inertia x ``mc.mass_scale`` (model fields; the pilot's
      own idea of the mass, taken from the model as compiled, stays nominal, as it would);
    - thrust scatter: every thruster's full-throttle thrust x ``mc.thrust_scale``;
    - gust: a horizontal force 1/2 rho C_d A v|v| on the body (A: the body's front face,
      0.12 x 0.07 m; C_d 2.17 as for the plan face, SPEC §3) for ``mc.gust_duration_s`` from
      ``mc.gust_start_s``; v > 0 pushes forward (a tail wind). The force acts through
      ``xfrc_applied``, which nothing else in the project uses.
    """

    FRONT_AREA_M2 = 0.12 * 0.07

    def __init__(self, values: Mapping[str, float]):
        self.values = dict(values)
        self.sim = None
        self._undo: list = []

    def __call__(self, sim) -> None:  # on_sample
        if self.sim is None:
            self.apply(sim)

    def apply(self, sim) -> None:
        from rhex_mj.physics.forces import AIR_DENSITY_KGPM3, PLATE_DRAG_COEFFICIENT

        self.sim = sim
        m, torso = sim.model, sim.index.torso
        scale = self.values.get("mc.mass_scale", 1.0)
        if scale != 1.0:
            mass, inertia = float(m.body_mass[torso]), m.body_inertia[torso].copy()
            m.body_mass[torso] = mass * scale
            m.body_inertia[torso] = inertia * scale
            _set_const(sim)
            self._undo.append(lambda: (m.body_mass.__setitem__(torso, mass),
                                       m.body_inertia.__setitem__(torso, inertia),
                                       _set_const(sim)))
        scale = self.values.get("mc.thrust_scale", 1.0)
        if scale != 1.0 and len(sim.forces.thrusters):
            sim.forces.set_thrust_scale(scale)
        v = self.values.get("mc.gust_mps", 0.0)
        if v:
            force = 0.5 * AIR_DENSITY_KGPM3 * PLATE_DRAG_COEFFICIENT * self.FRONT_AREA_M2 * v * abs(v)
            sim.controllers.append(_Gust(sim, force, self.values["mc.gust_start_s"],
                                         self.values["mc.gust_duration_s"]))

    def undo(self) -> None:
        for fn in reversed(self._undo):
            fn()
        self._undo.clear()


def _set_const(sim) -> None:
    """Recompute the model's derived constants after a mass edit (subtree masses, inertia
    weights; MuJoCo's subtree sums go stale otherwise) without losing the simulation's state."""
    import mujoco

    m, d = sim.model, sim.data
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.empty(mujoco.mj_stateSize(m, spec))
    mujoco.mj_getState(m, d, state, spec)
    mujoco.mj_setConst(m, d)
    mujoco.mj_setState(m, d, state, spec)
    mujoco.mj_forward(m, d)


class _Gust:
    """A controller that switches a constant world-x force on the torso on, then off."""

    def __init__(self, sim, force_n: float, start_s: float, duration_s: float):
        self.force_n = force_n
        self.on = max(sim.step, round(start_s / sim.dt))
        self.off = self.on + max(1, round(duration_s / sim.dt))
        self._next: int | None = self.on

    def next_event(self, step: int) -> int | None:
        return self._next

    def update(self, sim, step: int) -> None:
        f = sim.data.xfrc_applied[sim.index.torso]
        if step < self.off:
            f[0] = self.force_n
            self._next = self.off
        else:
            f[0] = 0.0
            self._next = None


_RUN_LOCK = threading.Lock()
_WORKER_READY = False


def _prepare_worker() -> None:
    """Once per worker process: the model cache on, so ``load_model`` compiles a world once.

    (A mission that builds its model from an ``MjSpec`` itself, as the pond and wall do, can
    key it with ``rhex_mj.model.cached_model`` to get the same.)
    """
    global _WORKER_READY
    if not _WORKER_READY:
        from rhex_mj.physics.model import set_model_cache

        set_model_cache(True)
        _WORKER_READY = True


_SELECTED = None


def _selected_design():
    global _SELECTED
    if _SELECTED is None:
        from rhex_mj.hardware.design import selected_design

        _SELECTED = selected_design()
    return _SELECTED


def mission_design(module, config):
    """The ``Design`` a mission file (with overrides) flies, or None for a mission without one.

    The mission module's own ``design_from(config)`` if it has one; else the ``[design]`` keys
    (option, battery, batteries, payload_kg), absent ones from the selected setup.
    """
    for name in ("design_from", "design_of", "design_from_config"):
        fn = getattr(module, name, None)
        if callable(fn):
            return fn(config)
    if not isinstance(config.raw("design", None), dict):
        return None
    from rhex_mj.hardware.design import Design

    sel = _selected_design()
    return Design.of(config.integer("design.option", sel.option),
                     config.integer("design.battery", sel.battery),
                     batteries=config.integer("design.batteries", sel.batteries, min=0),
                     payload_kg=config.number("design.payload_kg", 0.0, min=0.0))


def design_facts(design) -> dict:
    """What the catalog says of a design and the physics cannot see: cost, fit, cell count.

    ``design_fits`` is the thesis's size rule (rotor or duct within the 12 cm body, the packs in
    their bays) and its "not suitable" cell-count rule; a sweep's ``[report] require`` can ask
    for it beside mission success.
    """
    from rhex_mj.hardware import design as dm
    from rhex_mj.hardware import layouts
    parts = dm.resolve(design)
    reasons = []
    if not layouts.fits_width(parts.diameter_m):
        reasons.append(f"{parts.unit.diameter_cm:g} cm rotor wider than the body")
    packs = dm.battery_placements(parts, design.batteries)
    if packs and not all(fit for *_, fit in packs):
        reasons.append("packs do not fit the bays")
    if parts.battery and parts.unit.cells is not None and parts.battery.cells != parts.unit.cells:
        reasons.append(f"{parts.battery.cells}S pack for a {parts.unit.cells}S motor")
    cost = dm.cost_eur(design)
    return {"design_option": design.option, "design_battery": design.battery,
            "design_units": design.units, "design_batteries": design.batteries,
            "design_payload_kg": design.payload_kg,
            "design_cost_eur": cost["thesis_rule_eur"],
            "design_cost_all_pieces_eur": cost["all_pieces_eur"],
            "design_mass_kg": dm.design_masses_kg(design)["with_legs_kg"],
            "design_fits": not reasons, "design_fit_reason": "; ".join(reasons) or None}


def _design_row_facts(task) -> dict:
    """``design_facts`` of a task's mission file; {} where the mission has no design."""
    from rhex_mj.missions.registry import load_mission

    try:
        module, config = load_mission(task["mission"], task["overrides"])
        design = mission_design(module, config)
        return design_facts(design) if design is not None else {}
    except RhexError as exc:
        return {"design_fit_reason": f"no design: {exc}", "design_fits": False}


def _jsonable(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if hasattr(value, "item") and not isinstance(value, (list, dict, str)):
        return _jsonable(value.item())
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (str, int, float, bool)) or value is None:
        return value
    return str(value)


def base_row(task: Mapping[str, Any]) -> dict:
    """The inputs part of a row: id, mission, seed, every override and disturbance."""
    row = {"run_id": task["run_id"], "mission": task["mission"], "seed": task["seed"]}
    row.update(task["overrides"])
    row.update(task["disturbance"] or {})
    return row


def failed_row(task: Mapping[str, Any], status: str, error: str, wall_s: float = 0.0) -> dict:
    row = base_row(task)
    row.update({"status": status, "success": False, "failure_reason": None, "error": error,
                "run_wall_s": wall_s, "worker": None})
    return row


def run_one(task: Mapping[str, Any]) -> dict:
    """Run one task and return its row; an exception becomes an error row, never escapes.

    One run at a time per process (the lock): MuJoCo's passive callback is process-global.
    """
    from rhex_mj.missions.registry import run_mission

    with _RUN_LOCK:
        _prepare_worker()
        t0, c0 = time.perf_counter(), time.process_time()
        disturbance = Disturbance(task["disturbance"]) if task["disturbance"] else None
        try:
            summary, _log, _sim = run_mission(task["mission"], task["overrides"],
                                              seconds=task["seconds"], on_sample=disturbance)
        except Exception as exc:  # noqa: BLE001 - a failed row, the sweep goes on
            text = f"{type(exc).__name__}: {exc}".splitlines()[0] if str(exc) else type(exc).__name__
            if not isinstance(exc, RhexError):  # a bug, not a bad design: keep where it was
                tb = traceback.extract_tb(exc.__traceback__)[-1]
                text += f" ({Path(tb.filename).name}:{tb.lineno})"
            row = failed_row(task, "error", text, time.perf_counter() - t0)
            row.update(_design_row_facts(task))
            return row | {"worker": os.getpid(), "run_cpu_s": time.process_time() - c0}
        finally:
            if disturbance is not None:
                disturbance.undo()
        row = base_row(task)
        for key, value in summary.items():
            if key not in row:
                row[key] = _jsonable(value)
        for key, value in _design_row_facts(task).items():
            row.setdefault(key, value)
        row.update({"status": "ok", "success": bool(summary.get("success", False)), "error": None,
                    "run_wall_s": time.perf_counter() - t0, "run_cpu_s": time.process_time() - c0,
                    "worker": os.getpid()})
        return row


# ---------------------------------------------------------------------------------------------
# The table
# ---------------------------------------------------------------------------------------------

def read_table(path: Path, repair: bool = False) -> list[dict]:
    """Rows of a ``runs.jsonl``; a torn last line (the sweep was killed mid-write) is ignored,
    and with ``repair`` cut off the file so that appending goes on from a whole line."""
    path = Path(path)
    if not path.is_file():
        return []
    data = path.read_bytes()
    rows, good_end, start = [], 0, 0
    while start < len(data):
        nl = data.find(b"\n", start)
        if nl < 0:
            break
        line = data[start:nl]
        if line.strip():
            try:
                rows.append(json.loads(line))
            except json.JSONDecodeError:
                if data.find(b"\n", nl + 1) >= 0:  # a bad line in the middle is not a torn tail
                    number = data.count(b"\n", 0, start) + 1
                    raise RhexError(f"{path}: line {number} is not JSON") from None
                break
        start = nl + 1
        good_end = start
    if repair and good_end < len(data):
        with open(path, "r+b") as fh:
            fh.truncate(good_end)
    return rows


class TableWriter:
    """Appends rows as whole lines (one ``write`` each), flushed and synced as they come."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)

    def write(self, row: Mapping[str, Any]) -> None:
        line = json.dumps(_jsonable(dict(row)), separators=(",", ":")) + "\n"
        os.write(self.fd, line.encode())
        os.fsync(self.fd)

    def close(self) -> None:
        os.close(self.fd)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


# ---------------------------------------------------------------------------------------------
# Backends
# ---------------------------------------------------------------------------------------------

def _worker_main(conn) -> None:
    """A pool worker: run the tasks that come down the pipe until it closes."""
    try:
        while True:
            try:
                task = conn.recv()
            except EOFError:
                return
            if task is None:
                return
            conn.send(run_one(task))
    except (KeyboardInterrupt, BrokenPipeError, EOFError, OSError):
        return  # interrupted, or the sweep that fed this worker is gone


class _PoolWorker:
    def __init__(self, ctx):
        self.conn, child = ctx.Pipe()
        self.proc = ctx.Process(target=_worker_main, args=(child,), daemon=True)
        self.proc.start()
        child.close()
        self.task: dict | None = None
        self.since = 0.0

    def give(self, task: dict) -> None:
        self.task, self.since = task, time.perf_counter()
        self.conn.send(task)

    def stop(self, kill: bool = False) -> None:
        if kill and self.proc.is_alive():
            self.proc.kill()
        else:
            try:
                self.conn.send(None)
            except (BrokenPipeError, OSError):
                pass
        self.proc.join(timeout=5)
        if self.proc.is_alive():
            self.proc.kill()
            self.proc.join()
        self.conn.close()


def _context():
    """'forkserver' where there is one: a server process imports numpy, MuJoCo and the mission
    modules once and forks every worker from it (a worker starts in milliseconds, not the
    half second an import takes); else 'spawn'. Never plain 'fork' of this process, which may
    hold threads (tqdm, Dask) or a callback of its own."""
    import multiprocessing

    if "forkserver" in multiprocessing.get_all_start_methods():
        from rhex_mj.missions.registry import MISSIONS

        ctx = multiprocessing.get_context("forkserver")
        ctx.set_forkserver_preload(sorted(set(MISSIONS.values())))
        return ctx
    return multiprocessing.get_context("spawn")


def run_local(tasks: Sequence[dict], workers: int, timeout_s: float | None = None,
              retries: int = 1) -> Iterator[dict]:
    """Rows of ``tasks`` as they finish, from a pool of spawned processes, one run each at a time.

    A worker that dies (a crash in native code, a kill) is replaced and its run tried again
    ``retries`` times, then written as a ``crashed`` row; a run past ``timeout_s`` is killed
    with its worker and written as ``timeout``.
    """
    from multiprocessing.connection import wait

    ctx = _context()
    pending = deque(tasks)
    crashes: dict[str, int] = {}
    pool = [_PoolWorker(ctx) for _ in range(max(1, min(workers, len(pending))))]
    try:
        while True:
            for i, w in enumerate(pool):
                if w.task is None and pending:
                    task = pending.popleft()
                    try:
                        w.give(task)
                    except OSError:  # it died while idle (BrokenPipeError): a new one takes it
                        w.task = None
                        w.stop(kill=True)
                        pool[i] = _PoolWorker(ctx)
                        pool[i].give(task)
            busy = [w for w in pool if w.task is not None]
            if not busy:
                return
            wait_s = None
            if timeout_s is not None:
                now = time.perf_counter()
                wait_s = max(0.0, min(w.since + timeout_s - now for w in busy))
            ready = set(wait([w.conn for w in busy] + [w.proc.sentinel for w in busy], wait_s))
            for i, w in enumerate(pool):
                if w.task is None:
                    continue
                task = w.task
                row = None
                if w.conn in ready or w.conn.poll():
                    try:
                        row = w.conn.recv()
                    except (EOFError, OSError):
                        row = None
                    if row is not None:
                        w.task = None
                        yield row
                        continue
                if w.proc.sentinel in ready or not w.proc.is_alive():
                    code = w.proc.exitcode
                    w.stop(kill=True)
                    pool[i] = _PoolWorker(ctx)
                    crashes[task["run_id"]] = crashes.get(task["run_id"], 0) + 1
                    if crashes[task["run_id"]] > retries:
                        what = f"signal {-code}" if code is not None and code < 0 else f"exit status {code}"
                        yield failed_row(task, "crashed",
                                         f"worker process died ({what}), {crashes[task['run_id']]} times")
                    else:
                        pending.appendleft(task)
                elif timeout_s is not None and time.perf_counter() - w.since > timeout_s:
                    w.stop(kill=True)
                    pool[i] = _PoolWorker(ctx)
                    yield failed_row(task, "timeout", f"run took longer than {timeout_s:g} s",
                                     time.perf_counter() - w.since)
    finally:
        for w in pool:
            w.stop(kill=w.task is not None)


def run_dask(tasks: Sequence[dict], scheduler: str, workers: int) -> Iterator[dict]:
    """Rows of ``tasks`` from a dask.distributed cluster (``local``: a LocalCluster of
    ``workers`` single-threaded processes)."""
    try:
        from distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise RhexError("--scheduler needs dask.distributed: pip install 'rhex-mj[distributed]'") from None
    cluster = None
    try:
        if scheduler == "local":
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                   dashboard_address=None, silence_logs=40)
            client = Client(cluster)
        else:
            try:
                client = Client(scheduler, timeout="10s")
            except (OSError, TimeoutError) as exc:
                raise RhexError(f"cannot reach the Dask scheduler {scheduler}: {exc}") from None
        with client:
            run = run_one  # by reference: workers import it, nothing is pickled
            futures = {client.submit(run, t, key=f"rhex-run-{t['run_id']}", pure=False): t
                       for t in tasks}
            for fut in as_completed(futures):
                try:
                    yield fut.result()
                except Exception as exc:  # noqa: BLE001 - e.g. KilledWorker: a failed row
                    yield failed_row(futures[fut], "crashed", f"{type(exc).__name__}: {exc}")
                fut.release()
    finally:
        if cluster is not None:
            cluster.close()


# ---------------------------------------------------------------------------------------------
# A whole sweep
# ---------------------------------------------------------------------------------------------

@dataclass
class SweepResult:
    spec: SweepSpec
    out: Path
    rows: list[dict]  # this sweep's rows, sorted by run id
    ran: int  # runs done by this invocation (the rest came from the table)
    wall_s: float


def sweep(spec: SweepSpec, out: Path, *, workers: int | None = None, resume: bool = False,
          scheduler: str | None = None, progress: bool = False, report: bool = True) -> SweepResult:
    """Run (or finish) a sweep into ``out``; returns every row of it, sorted by run id."""
    out = Path(out)
    table = out / TABLE_NAME
    tasks = expand(spec)
    if not tasks:
        raise RhexError(f"{spec.path}: the sweep has no runs")
    if table.exists() and table.stat().st_size > 0 and not resume:
        raise RhexError(f"{table} exists: add --resume to finish that sweep, or choose another --out")
    workers = workers or os.cpu_count() or 1
    try:
        out.mkdir(parents=True, exist_ok=True)
        write_json(out / "sweep.json", {"sweep": str(spec.path.resolve()), "name": spec.name,
                                        "missions": spec.missions, "runs": len(tasks),
                                        "variables": [v.name for v in spec.variables]})
        TableWriter(table).close()  # can we append there? better to know before any run
        done = {r["run_id"]: r for r in read_table(table, repair=True)}
    except OSError as exc:
        raise RhexError(f"cannot write the results to {out}: {exc.strerror or exc}") from None
    todo = [t for t in tasks if t["run_id"] not in done]
    t0 = time.perf_counter()
    ran = 0
    if todo:
        from tqdm import tqdm

        rows = (run_dask(todo, scheduler, workers) if scheduler
                else run_local(todo, workers, spec.run_timeout_s))
        failed = 0
        with TableWriter(table) as writer, tqdm(total=len(tasks), initial=len(tasks) - len(todo),
                                                unit="run", desc=spec.name, disable=not progress,
                                                file=sys.stderr) as bar:
            for row in rows:
                writer.write(row)
                ran += 1
                failed += not row.get("success")
                bar.set_postfix(failed=failed, refresh=False)
                bar.update(1)
    wall = time.perf_counter() - t0
    wanted = {t["run_id"] for t in tasks}
    rows = {r["run_id"]: r for r in read_table(table) if r["run_id"] in wanted}
    result = SweepResult(spec, out, [rows[k] for k in sorted(rows)], ran, wall)
    if report:
        write_report(result)
    return result


def columns(rows: Iterable[Mapping[str, Any]]) -> list[str]:
    """Column order for a table: row fields, then inputs, then the summary's fields."""
    seen: dict[str, None] = {}
    for r in rows:
        for k in r:
            seen.setdefault(k, None)
    first = [k for k in ROW_FIELDS if k in seen]
    inputs = sorted(k for k in seen if "." in k)
    rest = [k for k in seen if k not in first and k not in inputs]
    return first + inputs + rest


def write_csv(path: Path, rows: Sequence[Mapping[str, Any]]) -> None:
    import csv
    import io

    cols = columns(rows)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for r in rows:
        w.writerow(["" if r.get(c) is None else json.dumps(r[c]) if isinstance(r[c], (list, dict))
                    else r[c] for c in cols])
    atomic_write_text(path, buf.getvalue())


def comparable(rows: Iterable[Mapping[str, Any]]) -> list[dict]:
    """Rows without the fields that measure the machine (for backend and determinism checks)."""
    return [{k: v for k, v in r.items() if k not in TIMING_FIELDS}
            for r in sorted(rows, key=lambda r: r["run_id"])]


def write_report(result: SweepResult) -> None:
    """table.csv, summary.md and the plots."""
    from rhex_mj.studies import figures as sweep_plots
    derived = result.spec.report.derived
    write_csv(result.out / "table.csv",
              [{**r, **{n: eval_margin(e, r) for n, e in derived.items()}} for r in result.rows])
    sweep_plots.report(result.spec, result.rows, result.out, wall_s=result.wall_s, ran=result.ran)


def sweep_benchmark(**kwargs) -> dict:
    """Runs per second against workers and per-run overhead (``rhex_mj.bench_sweep``)."""
    from rhex_mj.bench_sweep import sweep_benchmark as bench

    return bench(**kwargs)


# ---------------------------------------------------------------------------------------------
# Command line
# ---------------------------------------------------------------------------------------------

def _documented(path: Path, dotted: str) -> bool:
    """Whether the file shows the key, if only commented out (``# option = 6`` in ``[design]``)."""
    import re

    *sections, key = dotted.split(".")
    want, current = ".".join(sections), ""
    pattern = re.compile(rf"^\s*#?\s*{re.escape(key)}\s*=")
    for line in path.read_text().splitlines():
        head = re.match(r"^\s*\[([^\]]+)\]", line)
        if head:
            current = head.group(1).strip()
        elif current == want and pattern.match(line):
            return True
    return False


def unknown_keys(spec: SweepSpec) -> list[str]:
    """Variables that name no value of their mission file: a default in the code, or a typo."""
    from rhex_mj.missions.config import MissionConfig

    notes = []
    for mission in spec.missions:
        config = MissionConfig.load(mission)
        for var in spec.variables:
            if (var.applies(mission) and config.raw(var.name, None) is None
                    and not _documented(config.path, var.name)):
                notes.append(f"{var.name} is not in {config.path.name} (a default of the code,"
                             " or a typo?)")
    return notes


def build_parser() -> ArgumentParser:
    p = ArgumentParser(prog="python -m rhex_mj.sweep",
                       description="Run a parametric sweep of missions in parallel (resumable).")
    p.add_argument("sweep", type=Path, help="sweep file (see missions/sweeps/)")
    p.add_argument("--workers", type=positive_int,
                   help="worker processes (default: one per core); with --scheduler local, the"
                        " LocalCluster's; a tcp:// cluster has its own")
    p.add_argument("--out", type=Path, help="results folder (default: sweeps/NAME)")
    p.add_argument("--resume", action="store_true",
                   help="finish the sweep already in --out (runs already there are skipped)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run on Dask: tcp://HOST:PORT, or 'local' for a LocalCluster")
    p.add_argument("--quiet", action="store_true", help="no progress bar, no summary")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    spec = load_sweep(args.sweep)
    if args.scheduler and not (args.scheduler == "local" or "://" in args.scheduler):
        raise RhexError(f"--scheduler {args.scheduler!r}: give tcp://HOST:PORT or 'local'")
    if not args.quiet:
        for note in unknown_keys(spec):
            print(f"note: {note}", file=sys.stderr)
    out = args.out or Path("sweeps") / spec.name
    result = sweep(spec, out, workers=args.workers, resume=args.resume, scheduler=args.scheduler,
                   progress=not args.quiet and sys.stderr.isatty())
    if not args.quiet:
        ok = sum(1 for r in result.rows if r.get("success"))
        errors = sum(1 for r in result.rows if r.get("status") != "ok")
        print(f"{spec.name}: {len(result.rows)} runs ({result.ran} run now, "
              f"{result.wall_s:.1f} s), {ok} succeeded, {errors} raised or crashed")
        print(f"  {out / TABLE_NAME}\n  {out / 'table.csv'}\n  {out / 'summary.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(run_cli(main))
