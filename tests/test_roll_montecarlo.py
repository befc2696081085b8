"""The roll Monte-Carlo: its worlds, its verdicts and its interval."""

import math

import pytest

from rhex_mj.studies.roll_montecarlo import (ROLL_LIMIT_DEG, World, draw_cases, fly_case,
                                             monte_carlo, wilson_interval)


def test_worlds_are_drawn_within_their_ranges_and_fixed_by_the_seed():
    worlds = draw_cases(50, seed=3)
    assert worlds == draw_cases(50, seed=3) and worlds != draw_cases(50, seed=4)
    assert all(0 <= w.wind_mps <= 3 and 0 <= w.wind_direction_deg < 360 and 0 <= w.gust_mps <= 1
               and abs(w.com_offset_y_m) <= 0.005 and abs(w.start_roll_deg) <= 5
               and 0.95 <= w.thrust_scale <= 1.05 for w in worlds)


def test_wilson_interval_against_the_formula():
    low, high = wilson_interval(190, 200)
    p, n, z = 0.95, 200, 1.96
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    assert (low, high) == pytest.approx((centre - half, centre + half))
    assert wilson_interval(10, 10)[1] == pytest.approx(1.0)


def test_a_hard_world_flies_with_vanes_and_fails_on_roll_without():
    world = World(wind_mps=3.0, wind_direction_deg=135.0, gust_mps=1.0, com_offset_y_m=0.005,
                  start_roll_deg=5.0, thrust_scale=0.95, seed=3)
    vanes = fly_case(world, "vanes")
    assert vanes["success"], vanes["reason"]
    assert vanes["max_abs_roll_in_flight_deg"] <= ROLL_LIMIT_DEG
    none = fly_case(world, "none")
    assert not none["success"] and "roll" in none["reason"]


def test_monte_carlo_counts_its_runs():
    result = monte_carlo(2, seed=1, control="vanes")
    assert result["n"] == 2 and len(result["runs"]) == 2
    assert result["successes"] == sum(r["success"] for r in result["runs"])
    assert result["wilson_low"] <= result["success_rate"] <= result["wilson_high"]
