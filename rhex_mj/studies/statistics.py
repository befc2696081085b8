"""The statistics of a sweep's table: success-rate intervals, Pareto fronts, sensitivities.

Pure functions of rows (dicts of a run's inputs and results), no files and no plots, so the
figures, the summary and any notebook share one version of each:
- ``wilson_interval``: the 95 % Wilson score interval of a success rate k/n;
- ``pareto_front``: the setups no other is both cheaper and safer than;
- ``main_effect`` / ``spearman_sign`` / ``sensitivities``: how much of a margin's spread each
  swept input explains on its own (Var(E[margin | input]) / Var(margin), as epsilon squared),
  and in which direction.
"""

from __future__ import annotations

import math
import numbers
from collections import defaultdict
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

Z95 = 1.959964


def wilson_interval(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval for a success rate k/n (good at small n and near 0 or 1)."""
    if n == 0:
        return (0.0, 1.0)
    p = k / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z / denom * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    lo = 0.0 if k == 0 else max(0.0, centre - half)  # exact at the ends, not 1e-17 off
    hi = 1.0 if k == n else min(1.0, centre + half)
    return (lo, hi)


def pareto_front(points: Sequence[tuple[float, float]]) -> list[int]:
    """Indices of the points no other point beats on both: lower cost (x) and higher margin (y)."""
    order = sorted(range(len(points)), key=lambda i: (points[i][0], -points[i][1]))
    front, best = [], -math.inf
    for i in order:
        if points[i][1] > best:
            front.append(i)
            best = points[i][1]
    return front


def is_number(v: Any) -> bool:
    return (isinstance(v, numbers.Real) and not isinstance(v, (bool, np.bool_))
            and math.isfinite(v))


def input_names(rows: Sequence[Mapping[str, Any]], with_disturbances: bool = False) -> list[str]:
    """The swept inputs present in the rows (dotted names), in a stable order."""
    names = sorted({k for r in rows for k in r if "." in k})
    if not with_disturbances:
        names = [n for n in names if not n.startswith("mc.")]
    return names


def in_spec_order(names: Sequence[str], spec) -> list[str]:
    """The sweep file's order of its variables (then anything else, sorted)."""
    order = {v.name: i for i, v in enumerate(spec.variables)}
    return sorted(names, key=lambda n: (order.get(n, len(order)), n))


def varied(rows, names) -> list[str]:
    return [n for n in names if len({repr(r.get(n)) for r in rows}) > 1]



def setup_key(row: Mapping[str, Any], names: Sequence[str]) -> tuple:
    return tuple(repr(row.get(n)) for n in names)



def main_effect(x: Sequence[Any], y: np.ndarray) -> float | None:
    """Var(E[y | x]) / Var(y): the share of y's spread that x alone explains (0..1).

    Estimated as epsilon squared (the between-group sum of squares less what the same number
    of groups of pure noise would give), so a few runs a group do not read as an effect.

    Grid values group as they are; a variable with many distinct numbers (a sample) is cut into
    quantile bins (about sqrt(n) of them) first.
    """
    y = np.asarray(y, dtype=float)
    if len(y) < 3 or np.var(y) <= 0:
        return None
    labels = [repr(v) for v in x]
    if len(set(labels)) > 12 and all(is_number(v) for v in x):
        xs = np.asarray(x, dtype=float)
        nbins = int(np.clip(round(math.sqrt(len(xs))), 2, 12))
        edges = np.quantile(xs, np.linspace(0, 1, nbins + 1))
        labels = list(np.clip(np.searchsorted(edges, xs, side="right") - 1, 0, nbins - 1))
    means = defaultdict(list)
    for lab, v in zip(labels, y):
        means[lab].append(v)
    if len(means) < 2:
        return None
    n, k = len(y), len(means)
    grand = y.mean()
    ss_total = float(((y - grand) ** 2).sum())
    ss_between = sum(len(v) * (np.mean(v) - grand) ** 2 for v in means.values())
    if n <= k:  # one run a group: nothing left to tell the effect from the noise
        return float(ss_between / ss_total)
    ms_within = (ss_total - ss_between) / (n - k)
    # epsilon squared: the share less what k groups of noise would explain by chance
    return float(max(0.0, (ss_between - (k - 1) * ms_within) / ss_total))


def spearman_sign(x: Sequence[Any], y: np.ndarray) -> int:
    if not all(is_number(v) for v in x):
        return 0
    rx = np.argsort(np.argsort(np.asarray(x, dtype=float)))
    ry = np.argsort(np.argsort(np.asarray(y, dtype=float)))
    if np.std(rx) == 0 or np.std(ry) == 0:
        return 0
    c = np.corrcoef(rx, ry)[0, 1]
    return 0 if abs(c) < 0.1 else (1 if c > 0 else -1)


def sensitivities(rows, margins: Sequence[str]) -> dict[str, dict[str, tuple[float, int]]]:
    """margin -> variable -> (main-effect index, direction) over the runs that ran.

    A design variable's index is over the whole spread. A Monte-Carlo disturbance's (``mc.*``)
    is taken within each setup and averaged (weighted by runs), so that neither a design
    variable's large effect nor opposite effects in different setups hide what a disturbance
    does; its direction is 0 where the setups disagree.
    """
    names = varied(rows, input_names(rows, with_disturbances=True))
    design = input_names(rows)
    out = {}
    for m in margins:
        mine = [r for r in rows if is_number(r.get(m))]
        y = np.array([r[m] for r in mine], dtype=float)
        groups = defaultdict(list)
        for i, r in enumerate(mine):
            groups[setup_key(r, design)].append(i)
        out[m] = {}
        for n in names:
            x = [r.get(n) for r in mine]
            if not n.startswith("mc."):
                s = main_effect(x, y)
                if s is not None:
                    out[m][n] = (s, spearman_sign(x, y))
                continue
            parts = []
            for idx in groups.values():
                s = main_effect([x[i] for i in idx], y[idx])
                if s is not None:
                    parts.append((len(idx), s, spearman_sign([x[i] for i in idx], y[idx])))
            if parts:
                total = sum(k for k, _, _ in parts)
                signs = {sg for _, s, sg in parts if s > 0.05}
                out[m][n] = (sum(k * s for k, s, _ in parts) / total,
                             signs.pop() if len(signs) == 1 else 0)
    return out


# ---------------------------------------------------------------------------------------------
# Plots
