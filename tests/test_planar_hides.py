"""What the planar model hides: the study's figures checked against their formulas."""

import math

import numpy as np
import pytest

from rhex_mj.control.gait import Gait
from rhex_mj.hardware.design import build_model, selected_design
from rhex_mj.paths import SCENE_XML
from rhex_mj.physics.aero import BODY_SIDE_M2, Wind
from rhex_mj.physics.forces import (AIR_DENSITY_KGPM3, GRAVITY_MPS2, PLATE_DRAG_COEFFICIENT,
                                    ForceModel)
from rhex_mj.physics.sim import Simulation
from rhex_mj.studies.planar_hides import (hover_case, legs_in_the_air, markdown, planar_hides,
                                          roll_actuators, roll_rate_from_offset, walking_case)

DESIGN = selected_design()


def test_a_2mm_offset_rolls_to_30_degrees_as_t_yc_over_i_says():
    case = hover_case(DESIGN, offset_m=0.002, seconds=0.6)
    formula = roll_rate_from_offset(DESIGN, 0.002)
    assert case["time_to_30deg_roll_s"] == pytest.approx(formula["time_to_30deg_s"], rel=0.02)
    assert abs(case["pitch_at_that_time_deg"]) < 1.0  # trimmed: roll alone


def test_trim_takes_out_the_fore_aft_offsets_pitch():
    untrimmed = hover_case(DESIGN, seconds=1.5, trim_pitch=False)
    trimmed = hover_case(DESIGN, seconds=1.5)
    assert untrimmed["time_to_30deg_pitch_s"] is not None
    assert trimmed["time_to_30deg_pitch_s"] is None and trimmed["max_abs_roll_deg"] == 0.0


def test_an_initial_roll_tilts_the_thrust_sideways_at_g_tan_roll():
    case = hover_case(DESIGN, start_roll_deg=2.0, seconds=0.5)
    assert case["early_lateral_acceleration_mps2"] == pytest.approx(
        -GRAVITY_MPS2 * math.tan(math.radians(2.0)), rel=0.02)
    assert case["roll_at_0_5s_deg"] == pytest.approx(2.0, abs=0.05)  # neutral at first


def test_a_crosswind_pushes_at_the_side_plates_drag():
    case = hover_case(DESIGN, wind=Wind(2.0, 90.0), seconds=0.5)
    force = 0.5 * AIR_DENSITY_KGPM3 * PLATE_DRAG_COEFFICIENT * BODY_SIDE_M2 * 2.0 ** 2
    assert case["side_drag_at_start_n"] == pytest.approx(force)
    acceleration = case["early_lateral_acceleration_mps2"]
    assert acceleration == pytest.approx(force / case["mass_kg"], rel=0.05)


def test_3d_walk_keeps_the_planar_speed_and_drifts_sideways():
    walk = walking_case(DESIGN, seconds=8.0)
    model, thrusters = build_model(DESIGN, SCENE_XML)
    sim = Simulation(model, ForceModel(model, thrusters))
    gait = Gait()
    sim.controllers = [gait]
    gait.start(sim)
    log = sim.run(8.0)
    late = log["t"] >= 5.0
    planar_speed = float(np.polyfit(log["t"][late], log["x"][late], 1)[0])
    assert walk["speed_mps"] == pytest.approx(planar_speed, rel=0.1)
    assert walk["max_lateral_m"] > 0.0 and walk["max_abs_roll_deg"] < 15.0


def test_legs_in_the_air_roll_weakly_and_all_together_only_pitch():
    left_right = legs_in_the_air(DESIGN, seconds=3.0)
    assert left_right["max_abs_roll_deg"] < 6.0 and abs(left_right["roll_drift_degps"]) < 0.5
    assert left_right["max_abs_pitch_deg"] < 1.0
    together = legs_in_the_air(DESIGN, seconds=3.0, all_legs_same_way=True)
    assert together["max_abs_pitch_deg"] > 30.0 and together["max_abs_roll_rate_degps"] < 1.0


def test_planar_hides_returns_every_figure():
    figures = planar_hides(hover_s=0.5, walk_s=1.0, air_s=1.0)
    assert set(figures) == {"design", "hover_untrimmed", "hover_baseline", "com_offset_2mm",
                            "com_offset_2mm_formula", "crosswind_2mps", "initial_roll_2deg",
                            "walk", "legs_left_against_right", "legs_all_together"}
    assert figures["design"] == {"option": 6, "battery": 1, "roll_control": "none"}


def test_roll_actuators_weigh_each_choice_and_the_section_carries_the_figures():
    rows = {r["roll_control"]: r for r in roll_actuators()}
    assert set(rows) == {"none", "vanes", "slider"}
    assert rows["none"]["authority_nm"] == 0.0
    assert rows["vanes"]["authority_nm"] > rows["vanes"]["offset_5mm_nm"]  # vanes hold 5 mm
    assert rows["slider"]["offset_2mm_nm"] < rows["slider"]["authority_nm"] \
        < rows["slider"]["offset_5mm_nm"]  # the slider holds 2 mm, not 5 mm
    figures = planar_hides(hover_s=0.5, walk_s=1.0, air_s=1.0)
    text = markdown(figures, list(rows.values()))
    assert f"| 2 mm lateral centre-of-mass offset | " \
           f"{figures['com_offset_2mm']['time_to_30deg_roll_s']:.3f} s" in text
    assert "| 2 m/s crosswind | not within the run s" in text  # 0.5 s is too short for the wind
    assert f"| vanes | {rows['vanes']['authority_nm']:.3f} |" in text
