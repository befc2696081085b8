"""From a design's runs (one row per mission) to what the optimiser is told, and fronts compared.

- ``outcome``: the objective values (each its worst mission's), the constraint values optuna's
  ``constraints_func`` hands the sampler (<= 0 is met; the size says by how much it is missed),
  whether the design is feasible, and why not. The same function judges the optimiser's trials
  and the Latin-hypercube sweep's points, so the two fronts are comparable.
- ``non_dominated``: the Pareto front of points to be minimised (no other point is at least as
  good in every objective and better in one).
- ``hypervolume``: the volume the front dominates up to a reference point (Zitzler and Thiele
  1998), exact, by slicing along the last objective (in 2-D the area of the staircase); the
  fronts here have tens of points, so the simple recursion is quick.
- ``normaliser``: objectives scaled to [0, 1] over every feasible design both methods found, so
  that an objective in euros and one in fractions weigh alike, with the reference point at 1.1
  (10 % past the worst feasible value of each).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from rhex_mj.studies.margins import eval_margin
from rhex_mj.studies.optimize.spec import WORST_MARGIN, StudySpec

MISSING_PENALTY = 1.0e6
"""Constraint value of a limit whose field a run does not report (a missed limit, by far)."""


def _number(value: Any) -> float | None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        return None
    return float(value)


def margin_values(spec: StudySpec, row: Mapping[str, Any]) -> dict[str, float | None]:
    """Each margin of ``[report] margins`` on one run's row (None where it cannot be had)."""
    return {name: (eval_margin(expr, row) if expr is not None else _number(row.get(name)))
            for name, expr in spec.margins.items()}


def field_value(spec: StudySpec, name: str, row: Mapping[str, Any]) -> float | None:
    """A named figure of one run: a margin, the worst margin, or a row field."""
    if name == WORST_MARGIN:
        values = [v for v in margin_values(spec, row).values() if v is not None]
        return min(values) if values else None
    if name in spec.margins:
        return margin_values(spec, row)[name]
    return _number(row.get(name))


def worst(values: Sequence[float | None], direction: str) -> float | None:
    """The worst of the missions' values: the largest to minimise, the smallest to maximise."""
    known = [v for v in values if v is not None]
    if not known:
        return None
    return max(known) if direction == "minimize" else min(known)


@dataclass
class Outcome:
    values: list[float] | None  # one per objective, None if one cannot be had (a failed trial)
    constraints: list[float]  # <= 0: met
    feasible: bool
    reasons: list[str] = field(default_factory=list)  # why not feasible / why no values
    missions: dict[str, dict] = field(default_factory=dict)  # mission -> success, reason, error


def outcome(spec: StudySpec, rows: Mapping[str, Mapping[str, Any]]) -> Outcome:
    """Judge one design from its rows (mission -> row)."""
    reasons: list[str] = []
    values: list[float] | None = []
    for obj in spec.objectives:
        v = worst([field_value(spec, obj.name, r) for r in rows.values()], obj.direction)
        if v is None:
            reasons.append(f"{obj.name}: no value in any mission")
            values = None
        elif values is not None:
            values.append(v)
    constraints: list[float] = []
    for name in spec.require:
        missed = [m for m, r in rows.items() if r.get(name) is not True]
        constraints.append(float(len(missed)))
        if missed:
            reasons.append(f"{name} false in {', '.join(missed)}")
    for name, limit in spec.at_least.items():
        v = worst([field_value(spec, name, r) for r in rows.values()], "maximize")
        constraints.append(MISSING_PENALTY if v is None else limit - v)
        if v is None or v < limit:
            reasons.append(f"{name} = {'none' if v is None else f'{v:.4g}'} < {limit:g}")
    for name, limit in spec.at_most.items():
        v = worst([field_value(spec, name, r) for r in rows.values()], "minimize")
        constraints.append(MISSING_PENALTY if v is None else v - limit)
        if v is None or v > limit:
            reasons.append(f"{name} = {'none' if v is None else f'{v:.4g}'} > {limit:g}")
    missions = {m: {"success": bool(r.get("success")), "failure_reason": r.get("failure_reason"),
                    "error": r.get("error"), "run_id": r.get("run_id")} for m, r in rows.items()}
    feasible = values is not None and all(c <= 0 for c in constraints)
    return Outcome(values, constraints, feasible, reasons, missions)


def constraint_labels(spec: StudySpec) -> list[str]:
    """Names of the constraint values, in ``outcome``'s order."""
    return ([f"require {n}" for n in spec.require] + [f"{n} >= {v:g}" for n, v in spec.at_least.items()]
            + [f"{n} <= {v:g}" for n, v in spec.at_most.items()])


def minimised(spec: StudySpec, values: Sequence[float]) -> tuple[float, ...]:
    """Objective values turned so that every one is to be made small."""
    return tuple(o.sign * v for o, v in zip(spec.objectives, values))


def dominates(a: Sequence[float], b: Sequence[float]) -> bool:
    """``a`` is at least as small as ``b`` everywhere and smaller somewhere (minimising)."""
    return all(x <= y for x, y in zip(a, b)) and any(x < y for x, y in zip(a, b))


def non_dominated(points: Sequence[Sequence[float]]) -> list[int]:
    """Indices of the points no other point dominates (duplicates all kept)."""
    return [i for i, p in enumerate(points)
            if not any(dominates(q, p) for j, q in enumerate(points) if j != i)]


def hypervolume(points: Sequence[Sequence[float]], reference: Sequence[float]) -> float:
    """The volume dominated by ``points`` (minimising) and bounded by ``reference``; points not
    better than the reference in every objective add nothing."""
    pts = [tuple(p) for p in points if all(x < r for x, r in zip(p, reference))]
    if not pts:
        return 0.0
    d = len(reference)
    if d == 1:
        return reference[0] - min(p[0] for p in pts)
    pts.sort(key=lambda p: p[-1])
    volume = 0.0
    for k, p in enumerate(pts):  # the slab between this point's last objective and the next's
        upper = pts[k + 1][-1] if k + 1 < len(pts) else reference[-1]
        if upper > p[-1]:
            volume += (upper - p[-1]) * hypervolume([q[:-1] for q in pts[:k + 1]], reference[:-1])
    return volume


def normaliser(point_sets: Sequence[Sequence[Sequence[float]]]):
    """(scale, low, high): ``scale(p)`` maps each objective to [0, 1] over every point given
    (an objective that does not vary maps to 0)."""
    allp = [p for ps in point_sets for p in ps]
    d = len(allp[0]) if allp else 0
    low = [min(p[i] for p in allp) for i in range(d)]
    high = [max(p[i] for p in allp) for i in range(d)]

    def scale(p):
        return tuple((x - lo) / (hi - lo) if hi > lo else 0.0 for x, lo, hi in zip(p, low, high))

    return scale, low, high


REFERENCE = 1.1
"""The hypervolume's reference point in normalised objectives (each 10 % past the worst point)."""


def compare_fronts(fronts: Mapping[str, Sequence[Sequence[float]]],
                   scale_by: Sequence[Sequence[float]] | None = None) -> dict:
    """Hypervolume of each named front (minimised objective values) on a common scale: each
    objective normalised over ``scale_by`` (every feasible design both methods found; default:
    the fronts' points), the reference point 1.1 in each (the largest possible value is
    1.1 ** d). Also the normalisation and the reference point in the objectives' units."""
    sets = [list(ps) for ps in fronts.values() if ps]
    if scale_by:
        sets = [list(scale_by)]
    if not sets:
        return {"hypervolume": {k: 0.0 for k in fronts}, "low": [], "high": [], "reference": []}
    scale, low, high = normaliser(sets)
    d = len(low)
    ref = [REFERENCE] * d
    hv = {k: hypervolume([scale(p) for p in ps], ref) if ps else 0.0 for k, ps in fronts.items()}
    raw_ref = [lo + REFERENCE * (hi - lo) if hi > lo else lo for lo, hi in zip(low, high)]
    return {"hypervolume": hv, "low": low, "high": high, "reference": raw_ref, "dims": d}
