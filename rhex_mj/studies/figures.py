"""A sweep's results at a glance: summary.md and the plots, written into its folder.

- ``success_map.png``: success over any two variables (a heat map of the success rate on a grid,
  a scatter for sampled variables), one panel per mission, plus "every mission" for a setup;
- ``cost_margin.png``: cost against the worst margin of each setup, with the Pareto front
  (cheaper and safer: no other setup is both) among the setups that complete every mission;
- ``sensitivity.png``: how much of each margin's spread each variable explains (the main-effect
  index Var(E[margin | variable]) / Var(margin), from the runs themselves), with the direction
  (Spearman sign); ``effects.png``: each margin against each variable, so the shape shows too.

``report`` writes them all (the sweep calls it at its end; ``python -m rhex_mj.sweep_plots DIR``
redraws them from ``DIR/runs.jsonl``). The numbers come from ``statistics``, the page's text from
``summary``; this module only draws. each figure draws on its own Agg canvas
(``media.canvas``): matplotlib's global backend is never touched.
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from rhex_mj.media.canvas import new_figure, save_figure
from rhex_mj.output import atomic_write_text
from rhex_mj.physics.disturbances import DISTURBANCE_KEYS
from rhex_mj.studies.margins import eval_margin
from rhex_mj.studies.statistics import (in_spec_order, input_names, is_number, pareto_front,
                                        sensitivities, setup_key, varied)
from rhex_mj.studies.summary import fmt, mission_label, setup_names, setups, short_name, sort_key, summary_markdown


def plot_success_map(rows, x: str, y: str | None, path: Path, missions: Sequence[str],
                     require: Sequence[str] = ()) -> Path:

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
    fig = new_figure((4.6 * len(panels), 4.0))
    axes = fig.subplots(1, len(panels), squeeze=False)
    for ax, (title, rs) in zip(axes[0], panels):
        xv = [r.get(x) for r in rs]
        yv = [r.get(y) for r in rs] if y else [0] * len(rs)
        xs, ys = sorted(set(map(repr, xv))), sorted(set(map(repr, yv)))
        lookup_x = {repr(v): v for v in xv}
        lookup_y = {repr(v): v for v in yv}
        xs.sort(key=lambda k: (not is_number(lookup_x[k]), lookup_x[k] if is_number(lookup_x[k]) else k))
        ys.sort(key=lambda k: (not is_number(lookup_y[k]), lookup_y[k] if is_number(lookup_y[k]) else k))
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
            ax.set_xticks(range(len(xs)), [fmt(lookup_x[s]) for s in xs], rotation=45, fontsize=8)
            ax.set_yticks(range(len(ys)), [fmt(lookup_y[s]) for s in ys] if y else [], fontsize=8)
        else:
            ok = np.array([bool(r.get("success")) for r in rs])
            xa, ya = _positions(ax, "x", xv, xs, lookup_x), _positions(ax, "y", yv, ys, lookup_y)
            ax.scatter(xa[ok], ya[ok], c="tab:green", marker="o", s=18, label="success")
            ax.scatter(xa[~ok], ya[~ok], c="tab:red", marker="x", s=18, label="failed")
            ax.legend(fontsize=7, loc="best")
        ax.set_xlabel(short_name(x))
        if y:
            ax.set_ylabel(short_name(y))
        ax.set_title(title)
    fig.suptitle("success map (green: every run succeeded)")
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
    return path


def _positions(ax, axis: str, values: Sequence[Any], keys: Sequence[str], lookup: Mapping[str, Any]) -> np.ndarray:
    """Where each run sits along one axis of the scatter: its value if every value is a number,
    else the index of its value among the sorted distinct ones (a text variable such as
    ``design.roll_control``), with those values as the tick labels."""
    if all(is_number(v) for v in values):
        return np.asarray(values, dtype=float)
    where = {k: i for i, k in enumerate(keys)}
    (ax.set_xticks if axis == "x" else ax.set_yticks)(range(len(keys)), [fmt(lookup[k]) for k in keys],
                                                      fontsize=8)
    return np.array([where[repr(v)] for v in values], dtype=float)


def plot_cost_margin(entries, margin: str, path: Path, names: Sequence[str] = ()) -> Path | None:

    pts = [(e["cost"], e["margins"].get(margin), e) for e in entries if e["cost"] is not None]
    if not pts:
        return None
    fig = new_figure((6.4, 4.4))
    ax = fig.subplots()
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
            ax.annotate(", ".join(f"{short_name(n)} {fmt(good[i][2]['inputs'][n])}" for n in names),
                        (good[i][0], good[i][1]), fontsize=7, xytext=(3, 3), textcoords="offset points")
    ax.set_xlabel("cost (EUR)")
    ax.set_ylabel(f"worst {margin}")
    ax.set_title("cost against margin, per setup")
    ax.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
    return path


def _groups(x: Sequence[Any], y: np.ndarray) -> list[tuple[Any, np.ndarray]]:
    """(value, margins) per distinct value of x, or per quantile bin of a sampled x (as
    ``main_effect`` groups them), in increasing x."""
    if len({repr(v) for v in x}) > 12 and all(is_number(v) for v in x):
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
    keys = sorted(by, key=lambda k: sort_key(first[k]))
    return [(first[k], np.array(by[k])) for k in keys]


def plot_effects(rows, margins: Sequence[str], names: Sequence[str], path: Path) -> Path | None:
    """Each margin against each variable: the mean over the other variables, and the range."""

    margins, names = list(margins)[:4], list(names)[:6]
    if not margins or not names:
        return None
    fig = new_figure((max(6.0, 2.8 * len(names) + 0.6), 2.3 * len(margins) + 0.8))
    axes = fig.subplots(len(margins), len(names), squeeze=False, sharey="row")
    for i, m in enumerate(margins):
        mine = [r for r in rows if is_number(r.get(m))]
        y = np.array([r[m] for r in mine], dtype=float)
        for j, n in enumerate(names):
            ax = axes[i][j]
            groups = _groups([r.get(n) for r in mine], y) if len(mine) else []
            if groups:
                numeric = all(is_number(v) for v, _ in groups)
                xs = [float(v) for v, _ in groups] if numeric else list(range(len(groups)))
                ax.fill_between(xs, [g.min() for _, g in groups], [g.max() for _, g in groups],
                                color="tab:blue", alpha=0.2, lw=0)
                ax.plot(xs, [g.mean() for _, g in groups], "o-", color="tab:blue", ms=3)
                if not numeric or (len(groups) <= 8 and len({repr(r.get(n)) for r in mine}) <= 8):
                    ax.set_xticks(xs, [fmt(v) for v, _ in groups], fontsize=7)
            ax.axhline(0.0, color="gray", lw=0.6, ls=":")
            if i == len(margins) - 1:
                ax.set_xlabel(short_name(n) if not n.startswith("mc.") else n, fontsize=8)
            if j == 0:
                ax.set_ylabel(m, fontsize=8)
            ax.tick_params(labelsize=7)
    fig.suptitle("margins of the runs that succeeded against each variable\n"
                 "(line: mean over the rest, band: min to max)", fontsize=9)
    fig.tight_layout()
    save_figure(fig, path, dpi=100)
    return path


def plot_sensitivity(sens: Mapping[str, Mapping[str, tuple[float, int]]], path: Path) -> Path | None:

    margins = [m for m in sens if sens[m]]
    if not margins:
        return None
    rows = max(len(sens[m]) for m in margins)
    fig = new_figure((max(7.0, 4.4 * len(margins)), 1.9 + 0.4 * rows))
    axes = fig.subplots(1, len(margins), squeeze=False)
    for ax, m in zip(axes[0], margins):
        items = sorted(sens[m].items(), key=lambda kv: kv[1][0])
        names = [short_name(k) if not k.startswith("mc.") else k for k, _ in items]
        vals = [v[0] for _, v in items]
        colors = ["tab:green" if v[1] > 0 else "tab:red" if v[1] < 0 else "tab:gray" for _, v in items]
        ax.barh(names, vals, color=colors)
        ax.set_xlim(0, 1)
        ax.set_xlabel("share of spread explained")
        ax.set_title(m, fontsize=9)
    fig.suptitle("sensitivity of margins (green: grows with the variable, red: shrinks, grey: mixed)",
                 fontsize=9)
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
    return path


# ---------------------------------------------------------------------------------------------
# summary.md
# ---------------------------------------------------------------------------------------------


def report(spec, rows: Sequence[Mapping[str, Any]], out: Path, *, wall_s: float = 0.0,
           ran: int = 0, map_vars: tuple[str, str] | None = None) -> Path:
    """Write summary.md and the plots into ``out``; returns summary.md's path."""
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
        pick = (design + [n for n in DISTURBANCE_KEYS if n in names])[:2]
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
