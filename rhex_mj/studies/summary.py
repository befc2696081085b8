"""A sweep's ``summary.md``: its setups, the cheapest that counts, Pareto front, robustness, failures.

A "setup" is one combination of the swept inputs (missions, seeds and disturbances aside): it
counts when it succeeds in every mission, over every Monte-Carlo seed and every swept condition
that is not part of it, and obeys the ``[report] require`` rules (``design_fits``). ``setups``
groups the rows; ``summary_markdown`` writes the page (the figures module draws the plots).
"""

from __future__ import annotations

import re
from collections import Counter, defaultdict
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from rhex_mj.studies.statistics import (in_spec_order, input_names, is_number, pareto_front,
                                        setup_key, varied, wilson_interval)


def row_cost(row: Mapping[str, Any], field: str | None) -> float | None:
    """The setup's cost: the report's field, else a ``cost_eur`` the mission reported."""
    for key in ([field] if field else []) + ["cost_eur", "design_cost_eur"]:  # mission's, catalog's
        v = row.get(key)
        if is_number(v):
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
            nums = [v for v in vals if is_number(v)]
            entry["shown"][f] = (vals[0] if len(vals) == 1 else
                                 f"{fmt(min(nums))} - {fmt(max(nums))}" if nums and len(nums) == len(vals)
                                 else ", ".join(map(fmt, vals)) or None)
        entry["margins"] = {}
        for m in spec.report.margins:
            won = [r for r in members if r.get("success")]  # a failed run has no margin
            vals = [r[m] for r in won if is_number(r.get(m))]
            entry["margins"][m] = min(vals) if vals and len(vals) == len(won) else None
        costs = [c for c in (row_cost(r, spec.report.cost) for r in members) if c is not None]
        entry["cost"] = max(costs) if costs else None
        out.append(entry)
    return out


def fmt(v: Any) -> str:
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
    "too slow: 0.26 m/s ..." keeps its head ("too slow"); a head that only says who ("the pilot:
    stop before the gap 1.16 m 1.2 m ahead: the flight needs ...") keeps what it said, to its own
    colon ("the pilot: stop before the gap # m # m ahead"); an error keeps its whole message."""
    if row.get("error"):
        return _NUMBER.sub("#", str(row["error"]))
    return _NUMBER.sub("#", _head(str(row.get("failure_reason") or "failed")))


_SPEAKERS = ("the pilot",)
"""Heads of a failure reason that name who failed, not what happened."""


def _head(text: str, window: int = 40) -> str:
    """The reason's head: to its first ": " within ``window`` characters (a speaker's words to
    theirs within 80: "stop before the step up 0.50 m 1.2 m ahead" is 42)."""
    if ": " not in text[:window]:
        return text
    head, rest = text.split(": ", 1)
    return f"{head}: {_head(rest, 80)}" if head in _SPEAKERS else head


def sort_key(v: Any) -> tuple:
    return (0, float(v), "") if is_number(v) else (1, 0.0, repr(v))


def short_name(name: str) -> str:
    return name.split(".", 1)[1] if "." in name else name


def _table(header: Sequence[str], body: Sequence[Sequence[Any]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(fmt(c) for c in row) + " |" for row in body]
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
        lines += ["", "Fixed for every run: " + ", ".join(f"{n} = {fmt(rows[0].get(n))}" for n in fixed) + "."]
    if conditions and spec.report.setup:
        lines += ["", "A setup is " + ", ".join(names) + "; it counts when it succeeds over every "
                  + ", ".join(conditions) + " of the sweep (the counts below are over those runs)."]
    if entries:
        lines += ["", "## Setups", ""]
        header = [short_name(n) for n in names]
        header += [f"{mission_label(m)} ok" for m in spec.missions] + [f"worst {m}" for m in spec.report.margins]
        lines += ["Worst margins over the runs of the setup that succeeded.", ""]
        has_cost = any(e["cost"] is not None for e in entries)
        if has_cost:
            header.append("cost EUR")
        header += list(spec.report.show) + ["counts"]
        order = sorted(entries, key=lambda e: (not e["complete"], e["cost"] is None,
                                               e["cost"] if e["cost"] is not None else 0.0,
                                               [sort_key(e["inputs"][n]) for n in names]))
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
                              key=lambda e: [sort_key(e["inputs"][n]) for n in names])
                descs = [", ".join(f"{short_name(k)} = {fmt(e['inputs'][k])}" for k in names)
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
                lines += _table([short_name(n) for n in names] + ["cost EUR", f"worst {m}"],
                                [[good[i]["inputs"][n] for n in names] + [good[i]["cost"], good[i]["margins"][m]]
                                 for i in front])
    if mc:
        d = spec.monte_carlo.ranges
        lines += ["", "## Monte-Carlo robustness", "",
                  f"{spec.monte_carlo.runs} disturbed runs a setup and mission (seed "
                  f"{spec.monte_carlo.seed}; thrust x N(1, {d.thrust_sigma:g}), "
                  f"mass x N(1, {d.mass_sigma:g}), gust "
                  f"{d.gust_speed_mps[0]:g}-{d.gust_speed_mps[1]:g} m/s"
                  f" for {d.gust_duration_s:g} s). Success rate with its 95 % Wilson"
                  " interval:", ""]
        body = []
        for e in entries:
            for m, (k, n) in e["missions"].items():
                lo, hi = wilson_interval(k, n)
                body.append([e["inputs"][x] for x in names] + [mission_label(m), f"{k}/{n}", f"{k / n:.0%}",
                                                                f"{lo:.0%} - {hi:.0%}"])
        lines += _table([short_name(n) for n in names] + ["mission", "successes", "rate", "95 % CI"], body)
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
