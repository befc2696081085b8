"""REPORT.md's 3D sections: the figures in the text against a fresh computation and the formulas."""

from __future__ import annotations

import json
import math
import re

import mujoco
import numpy as np
import pytest

from rhex_mj.hardware.catalog import default_roll_actuators
from rhex_mj.hardware.design import selected_design
from rhex_mj.hardware.design3d import build_model3d
from rhex_mj.hardware.roll import RollDesign
from rhex_mj.paths import ROBOT_XML
from rhex_mj.physics.aero import BODY_SIDE_M2
from rhex_mj.physics.forces import AIR_DENSITY_KGPM3, GRAVITY_MPS2, PLATE_DRAG_COEFFICIENT
from rhex_mj.studies import report, report3d, robustness3d
from rhex_mj.studies.planar_hides import planar_hides, roll_actuators
from rhex_mj.studies.statistics import wilson_interval


@pytest.fixture(scope="module")
def section() -> str:
    figures = planar_hides(hover_s=0.6, walk_s=2.0, air_s=2.0)
    windows = report3d.leg_roll_by_window(windows_s=(1.5, 10.0))
    return report3d.planar_hides_section(figures, roll_actuators(), windows)


def _number_after(text: str, prefix: str) -> float:
    match = re.search(re.escape(prefix) + r"\s*([-+]?\d+\.\d+)", text)
    assert match, f"{prefix!r} not in the section"
    return float(match.group(1))


def test_the_offsets_time_to_30_degrees_is_sqrt_2_phi_i_over_t_yc(section):
    """t30 = sqrt(2 phi I / (T y_c)): I the roll inertia about the centre of mass, T = M g."""
    offset = 0.002
    model, _ = build_model3d(selected_design(), RollDesign("none", offset), ROBOT_XML)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    torso = model.body("torso").id
    mass = float(model.body_subtreemass[torso])
    # each body's inertia about the x axis through the whole robot's centre of mass
    com = data.subtree_com[torso]
    inertia = 0.0
    for b in range(1, model.nbody):
        rot = data.ximat[b].reshape(3, 3)
        body_inertia = rot @ np.diag(model.body_inertia[b]) @ rot.T
        arm = data.xipos[b] - com
        inertia += body_inertia[0, 0] + model.body_mass[b] * (arm[1] ** 2 + arm[2] ** 2)
    t30 = math.sqrt(2 * math.radians(30.0) * inertia / (mass * GRAVITY_MPS2 * offset))
    simulated = _number_after(section, "| 2 mm lateral centre-of-mass offset |")
    stated = _number_after(section, "sqrt(2 phi I / (T y_c)) =")
    assert stated == pytest.approx(t30, rel=1e-3)
    assert simulated == pytest.approx(t30, rel=0.02)
    assert 0.2 < simulated < 0.4  # the short answer: a 2 mm error tips it over in 0.3 s


def test_the_wind_and_initial_roll_rows_state_their_formulas(section):
    drag = 0.5 * AIR_DENSITY_KGPM3 * PLATE_DRAG_COEFFICIENT * BODY_SIDE_M2 * 2.0 ** 2
    assert _number_after(section, "side plate drag") == pytest.approx(drag, abs=5e-4)
    tilt = -GRAVITY_MPS2 * math.tan(math.radians(2.0))
    assert _number_after(section, "(-g tan 2 deg =") == pytest.approx(tilt, abs=5e-4)
    sideways = _number_after(section, "| 2 deg initial roll | not within the run s | sideways")
    assert sideways == pytest.approx(tilt, rel=0.03)


def test_the_legs_roll_is_an_oscillation_not_a_drift(section):
    rows = re.findall(r"^\| (\d+(?:\.\d+)?) \| ([-+]\d+\.\d+) \| (\d+\.\d+) \| (\d+\.\d+) \|$",
                      section, re.M)
    by_length = {float(r[0]): [float(x) for x in r[1:]] for r in rows}
    assert set(by_length) == {1.5, 10.0}
    short, long = by_length[1.5], by_length[10.0]
    assert abs(short[0]) > 10 * abs(long[0])  # a half-second fit reads the swing as a drift
    assert abs(long[0]) < 0.05 and long[2] < 4.0  # bounded: no roll authority
    assert "0.5 deg/s" in section and "+/-4 deg" in section


def test_the_roll_actuator_rows_carry_the_catalogs_parts_and_their_authority(section):
    """Vanes: k M g delta_max h, h the vanes' depth below the centre of mass; slider: g m s_max
    (the packs moved across); a y_c offset's torque M g y_c; mass and cost from the catalog."""
    for name, part in default_roll_actuators().items():
        row = re.search(rf"^\| {name} \| (\d+\.\d+) \| (\d+\.\d+) / (\d+\.\d+) \| "
                        rf"(\d+\.\d+) \| (\d+) \|$", section, re.M)
        assert row, name
        authority, two_mm, five_mm, mass, cost = (float(x) for x in row.groups())
        model, _ = build_model3d(selected_design(), RollDesign(name), ROBOT_XML)
        data = mujoco.MjData(model)
        mujoco.mj_forward(model, data)
        torso = model.body("torso").id
        total = float(model.body_subtreemass[torso])
        weight = total * GRAVITY_MPS2
        if part.kind == "vanes":
            lever = part.below_centre_m - (data.xpos[torso][2] - data.subtree_com[torso][2])
            expected = part.gain_per_rad * weight * math.radians(part.deflection_limit_deg) * lever
        else:
            packs = sum(float(model.body_mass[b]) for b in range(model.nbody)
                        if model.body(b).name.startswith("battery_"))
            expected = GRAVITY_MPS2 * packs * part.travel_mm / 1000.0
        assert authority == pytest.approx(expected, abs=1e-3)
        assert two_mm == pytest.approx(weight * 0.002, abs=1e-3)
        assert five_mm == pytest.approx(weight * 0.005, abs=1e-3)
        assert mass == pytest.approx(part.mass_g / 1000.0, abs=5e-4)
        assert cost == pytest.approx(part.cost_eur, abs=0.5)


def test_robustness_section_reads_the_rates_or_says_how_to_make_them(tmp_path):
    assert "not measured yet" in report3d.robustness_section(tmp_path)
    rows = ([{"design.roll_control": "vanes", "success": True, "design.com_offset_y_m": 0.0005}]
            * 196
            + [{"design.roll_control": "vanes", "success": False, "design.com_offset_y_m": -0.0045,
                "failure_reason": "rolled over: roll reached -91 deg at t = 12.30 s",
                "landing_time_s": 11.9, "max_abs_roll_in_flight_deg": 11.0,
                "touchdown_speed_mps": 0.3}] * 4)
    folder = tmp_path / report3d.ROBUSTNESS_DIR
    folder.mkdir()
    (folder / "rates.json").write_text(json.dumps({
        "description": "d", "total_runs": 200, "ran": 200, "workers": 2, "wall_time_s": 300.0,
        "machine": "m", "rates": robustness3d.rates(rows)}))
    text = report3d.robustness_section(tmp_path)
    low, high = wilson_interval(196, 200)
    assert f"| vanes | 200 | 196 | 98.0 % | {100 * low:.1f}-{100 * high:.1f} % |" in text
    assert "4 x rolled over; 4 of 4 after touchdown" in text
    assert "| 0-1 | 196/196 |" in text and "| 4-5 | 0/4 |" in text


def test_rates_count_successes_wilson_and_failures_after_touchdown():
    rows = [{"design.roll_control": "none", "success": False, "design.com_offset_y_m": 0.002,
             "failure_reason": "rolled past the limit in flight: roll +40 deg at t = 3.10 s",
             "landing_time_s": None, "max_abs_roll_in_flight_deg": 40.0},
            {"design.roll_control": "none", "success": False, "design.com_offset_y_m": 0.005,
             "failure_reason": "tipped after landing: pitch -30 deg at t = 12.00 s",
             "landing_time_s": 11.5, "max_abs_roll_in_flight_deg": 9.0},
            {"design.roll_control": "none", "success": True, "design.com_offset_y_m": -0.0031}]
    (none,) = robustness3d.rates(rows)
    assert (none["runs"], none["successes"], none["rate"]) == (3, 1, pytest.approx(1 / 3))
    assert (none["low"], none["high"]) == wilson_interval(1, 3)
    assert none["failed_after_touchdown"] == 1 and none["failed_worst_in_flight_roll_deg"] == 40.0
    assert [b["runs"] for b in none["by_offset"]] == [0, 0, 1, 1, 1]  # 5 mm counts in the last
    assert not none["meets_target"]


def test_build_report_appends_the_3d_sections(tmp_path):
    path = report.build_report(tmp_path, [], pictures=False)
    text = path.read_text()
    assert "## What the planar model hides" in text
    assert "## The 3D wall in a random world (Monte Carlo)" in text
