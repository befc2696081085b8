"""Figures of the flight tests and the design study (PNG, headless matplotlib).

The flight figures are the thesis's set for each option (Figs. 3.15-3.87): body x and z (the
thesis's y) as position, velocity and acceleration; pitch and yaw as angle, rate and
acceleration; the vertical drag force. Mission plots live in
``rhex_mj.media.mission_plots``. Each figure has its own Agg canvas (``rhex_mj.media.canvas``):
no global matplotlib backend is chosen.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from rhex_mj.hardware.design import MIN_THRUST_TO_WEIGHT
from rhex_mj.media.canvas import new_figure, save_figure
from rhex_mj.missions.flight_test import free_air_rise_m
from rhex_mj.physics.sim import Log


def _save(fig, path: Path) -> Path:
    """Save through a temporary name: an interrupted run leaves no half-written PNG."""
    return save_figure(fig, path, dpi=110)


def _stack(t, series: Sequence[tuple[str, np.ndarray]], title: str, path: Path,
           overlay: dict[int, tuple[str, np.ndarray]] | None = None) -> Path:
    fig = new_figure((7, 2.1 * len(series) + 0.6))
    axes = fig.subplots(len(series), 1, sharex=True, squeeze=False)
    for k, (label, y) in enumerate(series):
        ax = axes[k, 0]
        ax.plot(t, y, lw=1.4, label="MuJoCo")
        if overlay and k in overlay:
            name, yo = overlay[k]
            ax.plot(t, yo, "--", lw=1.2, color="k", label=name)
            ax.legend(loc="best", fontsize=8)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("t (s)")
    fig.suptitle(title)
    fig.tight_layout()
    return _save(fig, path)


FLIGHT_FIGURES = ("x", "z", "pitch", "yaw", "drag")


def flight_figures(log: Log, summary: dict, out_dir: str | Path,
                   which: Sequence[str] = FLIGHT_FIGURES) -> list[Path]:
    """The thesis's flight figures for one test (those named in ``which``) as PNGs in
    ``out_dir``; returns their paths."""
    out = Path(out_dir)
    opt = summary["option"]
    throttles = summary.get("throttles", [1.0])
    tag = f"option{opt}" + ("" if min(throttles) >= 1.0 else f"_rear{min(throttles):g}")
    head = f"Option {opt} ({summary['layout']}), throttle {'/'.join(f'{u:g}' for u in throttles)}"
    t = log["t"]
    z = log["z"] - log["z"][0]
    overlay = None
    if summary.get("vertical_only"):
        k = summary.get("drag_coefficient")
        if k is not None:
            za = np.array([free_air_rise_m(summary["mass_kg"], summary["thrust_n"], ti, k) for ti in t])
            overlay = {0: ("m z'' = T - mg - k z'|z'|", za)}
    makers = {
        "x": lambda: _stack(t, [("x (m)", log["x"]), ("vx (m/s)", log["vx"]),
                                ("ax (m/s²)", log["ax"])], f"{head}: body x", out / f"{tag}_x.png"),
        "z": lambda: _stack(t, [("z rise (m)", z), ("vz (m/s)", log["vz"]), ("az (m/s²)", log["az"])],
                            f"{head}: body z (the thesis's y)", out / f"{tag}_z.png", overlay),
        "pitch": lambda: _stack(t, [("pitch (deg)", log["pitch_deg"]),
                                    ("pitch rate (deg/s)", log["pitch_rate_dps"]),
                                    ("pitch acc. (deg/s²)", log["pitch_acc_dps2"])],
                                f"{head}: pitch", out / f"{tag}_pitch.png"),
        "yaw": lambda: _stack(t, [("yaw (deg)", log["yaw_deg"]), ("yaw rate (deg/s)", log["yaw_rate_dps"]),
                                  ("yaw acc. (deg/s²)", log["yaw_acc_dps2"])],
                              f"{head}: yaw", out / f"{tag}_yaw.png"),
        "drag": lambda: _stack(t, [("drag (N)", log["drag_n"])], f"{head}: vertical drag",
                               out / f"{tag}_drag.png"),
    }
    unknown = set(which) - set(makers)
    if unknown:
        raise ValueError(f"unknown flight figure(s): {', '.join(sorted(unknown))}")
    paths = [makers[name]() for name in which]
    return paths


def design_figure(rows: Sequence[dict], selected: dict, path: str | Path) -> Path:
    """Thrust-to-weight against mass for every option and battery; the selection circled."""
    fig = new_figure((7, 4.2))
    ax = fig.add_subplot()
    for r in rows:
        color = "tab:green" if r["suitable"] else "tab:red"
        ax.scatter(r["mass_kg"], r["thrust_to_weight"], color=color, s=30,
                   marker="o" if r["suitable"] else "x")
        ax.annotate(f"{r['option']}/{r['battery']}", (r["mass_kg"], r["thrust_to_weight"]),
                    fontsize=7, xytext=(3, 3), textcoords="offset points")
    ax.scatter(selected["mass_kg"], selected["thrust_to_weight"], s=180, facecolors="none",
               edgecolors="k", label=f"selected: option {selected['option']}, battery "
                                     f"{selected['battery']}")
    ax.axhline(MIN_THRUST_TO_WEIGHT, color="grey", ls="--", lw=1,
               label=f"thrust/weight {MIN_THRUST_TO_WEIGHT:g}")
    ax.set_xlabel("robot mass with legs (kg)")
    ax.set_ylabel("full thrust / weight")
    ax.set_title("Design table: option/battery (green: suitable, red: not)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    return _save(fig, Path(path))
