"""A sweep's results at a glance: summary.md and three plots.

- ``success_map.png``: success over any two variables (a heat map of the success rate on a grid,
  a scatter for sampled variables), one panel per mission, plus "every mission" for a setup;
- ``cost_margin.png``: cost against the worst margin of each setup, with the Pareto front
  (cheaper and safer: no other setup is both) among the setups that complete every mission;
- ``sensitivity.png``: how much of each margin's spread each variable explains (the main-effect
  index Var(E[margin | variable]) / Var(margin), from the runs themselves), with the direction
  (Spearman sign); ``effects.png``: each margin against each variable, so the shape shows too.

``python -m rhex_mj.sweep_plots DIR [--map X Y]`` redraws them from ``DIR/runs.jsonl``.
A "setup" is one combination of the swept inputs (missions, seeds and disturbances aside).
"""

from __future__ import annotations

import math
import numbers
import re
import sys
from collections import Counter, defaultdict
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from rhex_mj.errors import ArgumentParser, RhexError, run_cli
from rhex_mj.output import atomic_write_text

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


def _is_number(v: Any) -> bool:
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


def row_cost(row: Mapping[str, Any], field: str | None) -> float | None:
    """The setup's cost: the report's field, else a ``cost_eur`` the mission reported."""
    for key in ([field] if field else []) + ["cost_eur", "design_cost_eur"]:  # mission's, catalog's
        v = row.get(key)
        if _is_number(v):
            return float(v)
    return None


def setup_names(rows, spec) -> list[str]:
    """The inputs that make a setup: ``[report] setup``, else every swept input (not mc.*)."""
    return list(spec.report.setup) if spec.report.setup else input_names(rows)


def setups(rows: Sequence[Mapping[str, Any]], spec) -> list[dict]:
    """One entry per setup: its inputs, per-mission successes, worst margins, cost.

    The rows of a setup are every run with its inputs: the missions, the Monte-Carlo seeds and
    any swept input that is not part of the setup (a wall height, say): a setup counts when it
    succeeds in all of them.
    """
    names = setup_names(rows, spec)
    groups: dict[tuple, list] = defaultdict(list)
    for r in rows:
        groups[setup_key(r, names)].append(r)
    out = []
    for key, members in groups.items():
        first = members[0]
        entry = {"inputs": {n: first.get(n) for n in names}, "rows": members, "missions": {}}
        for mission in spec.missions:
            mine = [r for r in members if r["mission"] == mission]
            if mine:
                entry["missions"][mission] = (sum(bool(r.get("success")) for r in mine), len(mine))
        entry["complete"] = bool(entry["missions"]) and all(
            k == n for k, n in entry["missions"].values()) and len(entry["missions"]) == len(spec.missions)
        entry["unmet"] = sorted({f for f in spec.report.require for r in members if r.get(f) is not True})
        if entry["unmet"]:  # e.g. design_fits: a rule the physics cannot see
            entry["complete"] = False
        why = []
        for mission in spec.missions:
            bad = [r for r in members if r["mission"] == mission and not r.get("success")]
            if bad:
                kinds = Counter(reason_kind(r) for r in bad)
                top, k = kinds.most_common(1)[0]
                more = f"; {len(bad) - k} other" if len(bad) > k else ""
                why.append(f"fails {mission_label(mission)} ({top}{more})")
        if entry["unmet"]:
            notes = sorted({str(r["design_fit_reason"]) for r in members if r.get("design_fit_reason")})
            why.append("; ".join(notes) if notes else "not " + ", ".join(entry["unmet"]))
        entry["verdict"] = "yes" if entry["complete"] else "no: " + "; ".join(why)
        entry["shown"] = {}
        for f in spec.report.show:
            vals = sorted({r.get(f) for r in members if r.get(f) is not None}, key=repr)
            nums = [v for v in vals if _is_number(v)]
            entry["shown"][f] = (vals[0] if len(vals) == 1 else
                                 f"{_fmt(min(nums))} - {_fmt(max(nums))}" if nums and len(nums) == len(vals)
                                 else ", ".join(map(_fmt, vals)) or None)
        entry["margins"] = {}
        for m in spec.report.margins:
            won = [r for r in members if r.get("success")]  # a failed run has no margin
            vals = [r[m] for r in won if _is_number(r.get(m))]
            entry["margins"][m] = min(vals) if vals and len(vals) == len(won) else None
        costs = [c for c in (row_cost(r, spec.report.cost) for r in members) if c is not None]
        entry["cost"] = max(costs) if costs else None
        out.append(entry)
    return out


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
    if len(set(labels)) > 12 and all(_is_number(v) for v in x):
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
    if not all(_is_number(v) for v in x):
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
        mine = [r for r in rows if _is_number(r.get(m))]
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
# ---------------------------------------------------------------------------------------------

def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    return "" if v is None else str(v)


def mission_label(mission: str) -> str:
    """A mission's name, or a mission file's stem (``/x/my_wall.toml`` -> ``my_wall``)."""
    return Path(mission).stem if mission.endswith(".toml") else mission


_NUMBER = re.compile(r"[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?")


def reason_kind(row: Mapping[str, Any]) -> str:
    """Why a run failed, without its numbers, so that like failures count together
    ("touched the wall's face at t = 10.74 s, 0.91 m up" -> "... at t = # s, # m up"); a mission's
    "too slow: 0.26 m/s ..." keeps its head ("too slow"); an error keeps its whole message."""
    if row.get("error"):
        return _NUMBER.sub("#", str(row["error"]))
    text = str(row.get("failure_reason") or "failed")
    return _NUMBER.sub("#", text.split(": ", 1)[0] if ": " in text[:40] else text)


def _sortable(v: Any) -> tuple:
    return (0, float(v), "") if _is_number(v) else (1, 0.0, repr(v))


def _short(name: str) -> str:
    return name.split(".", 1)[1] if "." in name else name


def plot_success_map(rows, x: str, y: str | None, path: Path, missions: Sequence[str],
                     require: Sequence[str] = ()) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = [(mission_label(m), [r for r in rows if r["mission"] == m]) for m in missions]
    if len(missions) > 1 or require:  # a setup counts when each of its runs does
        names = input_names(rows, with_disturbances=True)
        by = defaultdict(list)
        for r in rows:
            by[setup_key(r, names)].append(r)
        merged = [dict(members[0], success=all(bool(r.get("success")) and
                                               all(r.get(f) is True for f in require)
                                               for r in members))
                  for members in by.values()]
        panels.append((" + ".join(["every mission" if len(missions) > 1 else mission_label(missions[0]),
                                   *require]), merged))
    fig, axes = plt.subplots(1, len(panels), figsize=(4.6 * len(panels), 4.0), squeeze=False)
    for ax, (title, rs) in zip(axes[0], panels):
        xv = [r.get(x) for r in rs]
        yv = [r.get(y) for r in rs] if y else [0] * len(rs)
        xs, ys = sorted(set(map(repr, xv))), sorted(set(map(repr, yv)))
        lookup_x = {repr(v): v for v in xv}
        lookup_y = {repr(v): v for v in yv}
        xs.sort(key=lambda k: (not _is_number(lookup_x[k]), lookup_x[k] if _is_number(lookup_x[k]) else k))
        ys.sort(key=lambda k: (not _is_number(lookup_y[k]), lookup_y[k] if _is_number(lookup_y[k]) else k))
        if len(xs) <= 15 and len(ys) <= 15:
            k = np.zeros((len(ys), len(xs)))
            n = np.zeros_like(k)
            for r, a, b in zip(rs, xv, yv):
                i, j = ys.index(repr(b)), xs.index(repr(a))
                n[i, j] += 1
                k[i, j] += bool(r.get("success"))
            rate = np.where(n > 0, k / np.maximum(n, 1), np.nan)
            ax.imshow(rate, origin="lower", cmap="RdYlGn", vmin=0, vmax=1, aspect="auto")
            for i in range(len(ys)):
                for j in range(len(xs)):
                    if n[i, j]:
                        label = f"{int(k[i, j])}/{int(n[i, j])}" if n[i, j] > 1 else ("ok" if k[i, j] else "x")
                        ax.text(j, i, label, ha="center", va="center", fontsize=8)
            ax.set_xticks(range(len(xs)), [_fmt(lookup_x[s]) for s in xs], rotation=45, fontsize=8)
            ax.set_yticks(range(len(ys)), [_fmt(lookup_y[s]) for s in ys] if y else [], fontsize=8)
        else:
            ok = np.array([bool(r.get("success")) for r in rs])
            xa, ya = np.asarray(xv, dtype=float), np.asarray(yv, dtype=float)
            ax.scatter(xa[ok], ya[ok], c="tab:green", marker="o", s=18, label="success")
            ax.scatter(xa[~ok], ya[~ok], c="tab:red", marker="x", s=18, label="failed")
            ax.legend(fontsize=7, loc="best")
        ax.set_xlabel(_short(x))
        if y:
            ax.set_ylabel(_short(y))
        ax.set_title(title)
    fig.suptitle("success map (green: every run succeeded)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_cost_margin(entries, margin: str, path: Path, names: Sequence[str] = ()) -> Path | None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pts = [(e["cost"], e["margins"].get(margin), e) for e in entries if e["cost"] is not None]
    if not pts:
        return None
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    good = [(c, m, e) for c, m, e in pts if e["complete"] and m is not None]
    bad = [(c, m if m is not None else 0.0, e) for c, m, e in pts if not (e["complete"] and m is not None)]
    if bad:
        ax.scatter([p[0] for p in bad], [p[1] for p in bad], c="lightgray", marker="x",
                   label="fails a mission or a rule")
    if good:
        ax.scatter([p[0] for p in good], [p[1] for p in good], c="tab:blue", label="completes all")
        front = pareto_front([(c, m) for c, m, _ in good])
        fx = [good[i][0] for i in front]
        fy = [good[i][1] for i in front]
        ax.step(fx, fy, where="post", c="tab:orange", lw=1.5, label="Pareto front")
        for i in (range(len(good)) if len(good) <= 10 else front):
            ax.annotate(", ".join(f"{_short(n)} {_fmt(good[i][2]['inputs'][n])}" for n in names),
                        (good[i][0], good[i][1]), fontsize=7, xytext=(3, 3), textcoords="offset points")
    ax.set_xlabel("cost (EUR)")
    ax.set_ylabel(f"worst {margin}")
    ax.set_title("cost against margin, per setup")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _groups(x: Sequence[Any], y: np.ndarray) -> list[tuple[Any, np.ndarray]]:
    """(value, margins) per distinct value of x, or per quantile bin of a sampled x (as
    ``main_effect`` groups them), in increasing x."""
    if len({repr(v) for v in x}) > 12 and all(_is_number(v) for v in x):
        xs = np.asarray(x, dtype=float)
        nbins = int(np.clip(round(math.sqrt(len(xs))), 2, 12))
        edges = np.quantile(xs, np.linspace(0, 1, nbins + 1))
        label = np.clip(np.searchsorted(edges, xs, side="right") - 1, 0, nbins - 1)
        return [(float(xs[label == b].mean()), y[label == b]) for b in range(nbins) if (label == b).any()]
    by = defaultdict(list)
    first = {}
    for v, m in zip(x, y):
        by[repr(v)].append(m)
        first.setdefault(repr(v), v)
    keys = sorted(by, key=lambda k: _sortable(first[k]))
    return [(first[k], np.array(by[k])) for k in keys]


def plot_effects(rows, margins: Sequence[str], names: Sequence[str], path: Path) -> Path | None:
    """Each margin against each variable: the mean over the other variables, and the range."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    margins, names = list(margins)[:4], list(names)[:6]
    if not margins or not names:
        return None
    fig, axes = plt.subplots(len(margins), len(names),
                             figsize=(max(6.0, 2.8 * len(names) + 0.6), 2.3 * len(margins) + 0.8),
                             squeeze=False, sharey="row")
    for i, m in enumerate(margins):
        mine = [r for r in rows if _is_number(r.get(m))]
        y = np.array([r[m] for r in mine], dtype=float)
        for j, n in enumerate(names):
            ax = axes[i][j]
            groups = _groups([r.get(n) for r in mine], y) if len(mine) else []
            if groups:
                numeric = all(_is_number(v) for v, _ in groups)
                xs = [float(v) for v, _ in groups] if numeric else list(range(len(groups)))
                ax.fill_between(xs, [g.min() for _, g in groups], [g.max() for _, g in groups],
                                color="tab:blue", alpha=0.2, lw=0)
                ax.plot(xs, [g.mean() for _, g in groups], "o-", color="tab:blue", ms=3)
                if not numeric or (len(groups) <= 8 and len({repr(r.get(n)) for r in mine}) <= 8):
                    ax.set_xticks(xs, [_fmt(v) for v, _ in groups], fontsize=7)
            ax.axhline(0.0, color="gray", lw=0.6, ls=":")
            if i == len(margins) - 1:
                ax.set_xlabel(_short(n) if not n.startswith("mc.") else n, fontsize=8)
            if j == 0:
                ax.set_ylabel(m, fontsize=8)
            ax.tick_params(labelsize=7)
    fig.suptitle("margins of the runs that succeeded against each variable\n"
                 "(line: mean over the rest, band: min to max)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def plot_sensitivity(sens: Mapping[str, Mapping[str, tuple[float, int]]], path: Path) -> Path | None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    margins = [m for m in sens if sens[m]]
    if not margins:
        return None
    rows = max(len(sens[m]) for m in margins)
    fig, axes = plt.subplots(1, len(margins), figsize=(max(7.0, 4.4 * len(margins)), 1.9 + 0.4 * rows),
                             squeeze=False)
    for ax, m in zip(axes[0], margins):
        items = sorted(sens[m].items(), key=lambda kv: kv[1][0])
        names = [_short(k) if not k.startswith("mc.") else k for k, _ in items]
        vals = [v[0] for _, v in items]
        colors = ["tab:green" if v[1] > 0 else "tab:red" if v[1] < 0 else "tab:gray" for _, v in items]
        ax.barh(names, vals, color=colors)
        ax.set_xlim(0, 1)
        ax.set_xlabel("share of spread explained")
        ax.set_title(m, fontsize=9)
    fig.suptitle("sensitivity of margins (green: grows with the variable, red: shrinks, grey: mixed)",
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# ---------------------------------------------------------------------------------------------
# summary.md
# ---------------------------------------------------------------------------------------------

def _table(header: Sequence[str], body: Sequence[Sequence[Any]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(_fmt(c) for c in row) + " |" for row in body]
    return lines


def summary_markdown(spec, rows, entries, sens, plots, wall_s: float, ran: int) -> str:
    ok = sum(1 for r in rows if r.get("success"))
    raised = [r for r in rows if r.get("status") != "ok"]
    lines = [f"# Sweep {spec.name}", "",
             f"`{spec.path}`: missions {', '.join(map(mission_label, spec.missions))}; {len(rows)} runs, {ok} succeeded,"
             f" {len(rows) - ok - len(raised)} failed their mission, {len(raised)} raised or crashed."]
    if ran:
        lines.append(f"This invocation ran {ran} of them in {wall_s:.1f} s"
                     + (f" ({ran / wall_s:.2f} runs/s)." if wall_s > 0 else "."))
    all_names = in_spec_order(input_names(rows), spec)
    fixed = [n for n in all_names if n not in varied(rows, all_names) and rows]
    names = varied(rows, in_spec_order(setup_names(rows, spec), spec))
    conditions = [n for n in varied(rows, all_names) if n not in names]
    mc = spec.monte_carlo.active
    if fixed:
        lines += ["", "Fixed for every run: " + ", ".join(f"{n} = {_fmt(rows[0].get(n))}" for n in fixed) + "."]
    if conditions and spec.report.setup:
        lines += ["", "A setup is " + ", ".join(names) + "; it counts when it succeeds over every "
                  + ", ".join(conditions) + " of the sweep (the counts below are over those runs)."]
    if entries:
        lines += ["", "## Setups", ""]
        header = [_short(n) for n in names]
        header += [f"{mission_label(m)} ok" for m in spec.missions] + [f"worst {m}" for m in spec.report.margins]
        lines += ["Worst margins over the runs of the setup that succeeded.", ""]
        has_cost = any(e["cost"] is not None for e in entries)
        if has_cost:
            header.append("cost EUR")
        header += list(spec.report.show) + ["counts"]
        order = sorted(entries, key=lambda e: (not e["complete"], e["cost"] is None,
                                               e["cost"] if e["cost"] is not None else 0.0,
                                               [_sortable(e["inputs"][n]) for n in names]))
        body = []
        for e in order[:60]:
            cells = [e["inputs"][n] for n in names]
            for m in spec.missions:
                k, n = e["missions"].get(m, (0, 0))
                cells.append(f"{k}/{n}" if n else "-")
            cells += [e["margins"][m] for m in spec.report.margins]
            if has_cost:
                cells.append(e["cost"])
            cells += [e["shown"][f] for f in spec.report.show]
            cells.append(e["verdict"])
            body.append(cells)
        lines += _table(header, body)
        if len(order) > 60:
            lines.append(f"\n({len(order) - 60} more setups in table.csv)")
        complete = [e for e in entries if e["complete"]]
        has_cost = len({e["cost"] for e in entries if e["cost"] is not None}) > 1  # a choice
        if has_cost:
            rules = f" and obeys {', '.join(spec.report.require)}" if spec.report.require else ""
            lines += ["", f"## Cheapest setup that completes every mission{rules}", ""]
            priced = [e for e in complete if e["cost"] is not None]
            if priced:
                cheapest = min(e["cost"] for e in priced)
                ties = sorted((e for e in priced if e["cost"] == cheapest),
                              key=lambda e: [_sortable(e["inputs"][n]) for n in names])
                descs = [", ".join(f"{_short(k)} = {_fmt(e['inputs'][k])}" for k in names)
                         or "the one setup" for e in ties]
                shown = " | ".join(f"**{d}**" for d in descs[:6]) + (" ..." if len(descs) > 6 else "")
                tie = f"; {len(ties)} setups tie" if len(ties) > 1 else ""
                lines.append(f"{shown}: {cheapest:.0f} EUR ({len(complete)} of {len(entries)} setups"
                             f" count{tie}).")
            else:
                lines.append(f"None: no setup of the {len(entries)} completes every mission.")
        if has_cost and spec.report.margins:
            m = spec.report.margins[0]
            good = [e for e in complete if e["cost"] is not None and e["margins"].get(m) is not None]
            if good:
                front = pareto_front([(e["cost"], e["margins"][m]) for e in good])
                lines += ["", f"## Pareto front: cost against worst {m}", ""]
                lines += _table([_short(n) for n in names] + ["cost EUR", f"worst {m}"],
                                [[good[i]["inputs"][n] for n in names] + [good[i]["cost"], good[i]["margins"][m]]
                                 for i in front])
    if mc:
        lines += ["", "## Monte-Carlo robustness", "",
                  f"{spec.monte_carlo.runs} disturbed runs a setup and mission (seed "
                  f"{spec.monte_carlo.seed}; thrust x N(1, {spec.monte_carlo.thrust_sigma:g}), "
                  f"mass x N(1, {spec.monte_carlo.mass_sigma:g}), gust "
                  f"{spec.monte_carlo.gust_speed_mps[0]:g}-{spec.monte_carlo.gust_speed_mps[1]:g} m/s"
                  f" for {spec.monte_carlo.gust_duration_s:g} s). Success rate with its 95 % Wilson"
                  " interval:", ""]
        body = []
        for e in entries:
            for m, (k, n) in e["missions"].items():
                lo, hi = wilson_interval(k, n)
                body.append([e["inputs"][x] for x in names] + [mission_label(m), f"{k}/{n}", f"{k / n:.0%}",
                                                                f"{lo:.0%} - {hi:.0%}"])
        lines += _table([_short(n) for n in names] + ["mission", "successes", "rate", "95 % CI"], body)
    if any(sens.values()):
        lines += ["", "## Sensitivity of the margins", "",
                  "Over the runs that succeeded, the share of each margin's spread that the variable alone explains"
                  " (Var E[margin | variable] / Var margin, as epsilon squared; + grows with it,"
                  " - shrinks; for a disturbance mc.*, the share of the spread within each setup, averaged,"
                  " with no sign where setups disagree):", ""]
        vars_ = sorted({v for m in sens for v in sens[m]})
        body = [[m] + [f"{sens[m][v][0]:.2f}{'+' if sens[m][v][1] > 0 else '-' if sens[m][v][1] < 0 else ''}"
                       if v in sens[m] else "" for v in vars_] for m in sens]
        lines += _table(["margin"] + vars_, body)
    reasons = Counter()
    for r in rows:
        if not r.get("success"):
            reasons[(mission_label(r["mission"]), reason_kind(r))] += 1
    if reasons:
        lines += ["", "## Why runs failed", ""]
        lines += _table(["mission", "reason", "runs"], [[m, t, c] for (m, t), c in reasons.most_common(12)])
    if plots:
        lines += ["", "## Plots", ""] + [f"![{p.stem}]({p.name})" for p in plots]
    return "\n".join(lines) + "\n"


def report(spec, rows: Sequence[Mapping[str, Any]], out: Path, *, wall_s: float = 0.0,
           ran: int = 0, map_vars: tuple[str, str] | None = None) -> Path:
    """Write summary.md and the plots into ``out``; returns summary.md's path."""
    from rhex_mj.studies.sweep import eval_margin

    out = Path(out)
    rows = [dict(r) for r in rows]
    for r in rows:  # derived margins ("battery_left = 1 - battery_used_fraction")
        for name, expr in spec.report.derived.items():
            r[name] = eval_margin(expr, r)
    entries = setups(rows, spec)
    succeeded = [r for r in rows if r.get("success")]  # a margin is how far from failing
    sens = sensitivities(succeeded, spec.report.margins)
    plots = []
    names = varied(rows, input_names(rows, with_disturbances=True))
    chosen = map_vars or spec.report.map
    if chosen is None and names:
        design = [n for n in names if not n.startswith("mc.")]
        from rhex_mj.studies.sweep import MC_KEYS

        pick = (design + [n for n in MC_KEYS if n in names])[:2]
        chosen = (pick[0], pick[1] if len(pick) > 1 else None)
    if chosen is not None and rows:
        plots.append(plot_success_map(rows, chosen[0], chosen[1], out / "success_map.png",
                                      spec.missions, spec.report.require))
    if spec.report.margins and len({e["cost"] for e in entries if e["cost"] is not None}) > 1:
        p = plot_cost_margin(entries, spec.report.margins[0], out / "cost_margin.png",
                             varied(rows, setup_names(rows, spec)))
        if p:
            plots.append(p)
    p = plot_sensitivity(sens, out / "sensitivity.png")
    if p:
        plots.append(p)
    p = plot_effects(succeeded, spec.report.margins, in_spec_order(varied(succeeded, names), spec),
                     out / "effects.png")
    if p:
        plots.append(p)
    return atomic_write_text(out / "summary.md", summary_markdown(spec, rows, entries, sens, plots,
                                                                   wall_s, ran))


def build_parser() -> ArgumentParser:
    p = ArgumentParser(prog="python -m rhex_mj.sweep_plots",
                       description="Redraw a sweep's summary.md and plots from its runs.jsonl.")
    p.add_argument("dir", type=Path, help="the sweep's --out folder")
    p.add_argument("--map", nargs=2, metavar=("X", "Y"), help="variables of the success map")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    import json

    from rhex_mj.studies.sweep import TABLE_NAME, load_sweep, read_table

    args = build_parser().parse_args(argv)
    meta = args.dir / "sweep.json"
    if not meta.is_file():
        raise RhexError(f"{args.dir}: no sweep.json (is it a sweep's --out folder?)")
    spec = load_sweep(json.loads(meta.read_text())["sweep"])
    rows = sorted(read_table(args.dir / TABLE_NAME), key=lambda r: r["run_id"])
    if args.map:
        known = input_names(rows, with_disturbances=True)
        for v in args.map:
            if v not in known:
                raise RhexError(f"--map {v}: not an input of this sweep ({', '.join(known)})")
    print(report(spec, rows, args.dir, map_vars=tuple(args.map) if args.map else None))
    return 0


if __name__ == "__main__":
    sys.exit(run_cli(main))
