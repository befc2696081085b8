"""From a sweep spec to its runs: count them first, refuse a sweep too large, then make them lazily.

A run (a *task*) is a dict: ``run_id``, ``mission``, ``overrides`` (dotted name -> value),
``seconds``, ``seed`` (the Monte-Carlo index or None), ``disturbance`` (its drawn values or
None) and ``source`` (the sweep file, which a bad value is blamed on).

Lists and ranges combine as a grid, times the Latin-hypercube sample, times the Monte-Carlo
seeds, for each mission; a variable that does not apply to a mission does not multiply its runs.
``count_runs`` is arithmetic on those sizes (no run is made), so a ten-million-point grid is
refused in microseconds; ``iter_tasks`` then makes the runs one at a time (the grid by index,
never as a list), so memory does not grow with the sweep beyond the ids a resume must know.

Why a limit at all (``DEFAULT_MAX_RUNS``, ``--max-runs`` raises it): 100 000 runs is already
about a day of CPU (the ground mission takes about 1 s a run, the flights several), a results
table of about 170 MB (a flight's row is 1.7 kB of JSON) and 5 s just to make the runs' ids
before the first one starts; a sweep past it is far more often a typo (a step of 0.001 for 0.1,
a ``samples`` with three zeros too many) than a plan, and it would otherwise sit silent for
hours while its table grows. Refusing ten million runs takes about 2 ms (0.4 s for the whole
command, the interpreter's start included).
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
import tomllib
from collections.abc import Iterator, Mapping
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from rhex_mj.errors import RhexError
from rhex_mj.missions.spec import mission_path
from rhex_mj.studies.sweep.spec import SweepSpec, Variable

DEFAULT_MAX_RUNS = 100_000
"""Sweeps larger than this are refused unless ``--max-runs`` says more (see the module)."""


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


def _grid(spec: SweepSpec, mission: str) -> list[Variable]:
    return [v for v in spec.variables if not v.sampled and v.applies(mission)]


def _samples_apply(spec: SweepSpec, mission: str) -> bool:
    return any(v.sampled and v.applies(mission) for v in spec.variables)


def count_runs(spec: SweepSpec) -> int:
    """How many runs the sweep makes, from the sizes alone (duplicate values aside)."""
    per_seed = max(1, spec.monte_carlo.runs) if spec.monte_carlo.active else 1
    total = 0
    for mission in spec.missions:
        points = math.prod(len(v.values) for v in _grid(spec, mission))
        if _samples_apply(spec, mission):
            points *= spec.samples
        total += points * per_seed
    return total


def check_size(spec: SweepSpec, max_runs: int = DEFAULT_MAX_RUNS) -> int:
    """The number of runs, or a one-line refusal naming the sizes when it is above ``max_runs``."""
    n = count_runs(spec)
    if n > max_runs:
        sizes = [f"{v.name}: {len(v.values)}" for v in spec.variables if not v.sampled]
        if spec.samples:
            sizes.append(f"samples: {spec.samples}")
        if spec.monte_carlo.active:
            sizes.append(f"monte_carlo.runs: {spec.monte_carlo.runs}")
        sizes.append(f"missions: {len(spec.missions)}")
        raise RhexError(f"{spec.path}: the sweep makes {n:,} runs ({', '.join(sizes)}), more than"
                        f" the limit of {max_runs:,}; make it smaller, or raise the limit with"
                        f" --max-runs {n}")
    return n


def sample_points(spec: SweepSpec) -> list[dict]:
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


@lru_cache(maxsize=64)
def _mission_table(path: Path, mtime_ns: int) -> dict:
    try:
        return tomllib.loads(path.read_text())
    except (tomllib.TOMLDecodeError, OSError, UnicodeDecodeError) as exc:
        raise RhexError(f"{path}: {exc}") from None


def _as_the_run_sees_it(mission: str, overrides: Mapping[str, Any]) -> dict:
    """The mission file's parsed values with the overrides set at their dotted names."""
    path = mission_path(mission)
    data = copy.deepcopy(_mission_table(path, path.stat().st_mtime_ns))
    for dotted, value in overrides.items():
        *sections, key = dotted.split(".")
        node = data
        for s in sections:
            node = node.setdefault(s, {})
            if not isinstance(node, dict):
                raise RhexError(f"{path}: {dotted} does not name a value (section {s} is a value)")
        node[key] = value
    return data


def run_id(mission: str, overrides: Mapping[str, Any], seconds: float | None,
           disturbance: Mapping[str, Any] | None) -> str:
    """A stable id: the same mission, inputs, length and disturbance give the same id anywhere.

    The inputs are the mission file as the run sees it (its parsed values with the overrides
    applied), so an edit of the mission file makes new runs on ``--resume`` rather than reusing
    rows of the old file, and a comment changes nothing. (World XML and catalog edits are not
    seen: start a new ``--out`` after one.)
    """
    key = {"mission": mission, "config": _as_the_run_sees_it(mission, overrides), "seconds": seconds,
           "disturbance": dict(sorted((disturbance or {}).items()))}
    text = json.dumps(key, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _grid_points(grid: list[Variable]) -> Iterator[list[tuple[str, Any]]]:
    """Every combination of the grid variables' values, in ``itertools.product`` order, made by
    index (a lazy range is never turned into a list)."""
    sizes = [len(v.values) for v in grid]
    for k in range(math.prod(sizes)):
        point = []
        for var, size, stride in zip(grid, sizes, _strides(sizes)):
            point.append((var.name, var.values[(k // stride) % size]))
        yield point


def _strides(sizes: list[int]) -> list[int]:
    out, stride = [], 1
    for size in reversed(sizes):
        out.append(stride)
        stride *= size
    return out[::-1]


def iter_tasks(spec: SweepSpec) -> Iterator[dict]:
    """Every run of the sweep, one at a time, each id once (see the module for a task's keys)."""
    grid = [v for v in spec.variables if not v.sampled]
    samples = sample_points(spec)
    by_name = {v.name: v for v in spec.variables}
    mc = spec.monte_carlo
    no_draw = [(None, None)]
    draws = [[(i, mc.draw(i)) for i in mc.draw_indices(j)] if mc.active else no_draw
             for j in range(len(samples) if mc.per_sample else 1)]
    seen: set[str] = set()
    for mission in spec.missions:
        for combo in _grid_points(grid):
            for j, sample in enumerate(samples):
                overrides = {k: x for k, x in combo if by_name[k].applies(mission)}
                overrides.update({k: x for k, x in sample.items() if by_name[k].applies(mission)})
                for seed, disturbance in draws[j if mc.per_sample else 0]:
                    rid = run_id(mission, overrides, spec.seconds, disturbance)
                    if rid in seen:  # a variable that does not apply to this mission
                        continue
                    seen.add(rid)
                    yield {"run_id": rid, "mission": mission, "overrides": overrides,
                           "seconds": spec.seconds, "seed": seed, "disturbance": disturbance,
                           "source": spec.source}


def expand(spec: SweepSpec, max_runs: int = DEFAULT_MAX_RUNS) -> list[dict]:
    """Every run of the sweep as a list (refused above ``max_runs``, before any is made)."""
    check_size(spec, max_runs)
    return list(iter_tasks(spec))
