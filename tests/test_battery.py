"""The charge through a flight (rhex_mj.hardware.charge): the throttle-to-current law and its bound."""

import math

import pytest

from rhex_mj.errors import RhexError
from rhex_mj.hardware import endurance
from rhex_mj.hardware.charge import Charge, current_share, seconds_at
from rhex_mj.hardware.design import Design, build_model, selected_design
from rhex_mj.missions.hybrid import endurance_of
from rhex_mj.missions.spec import MissionSpec
from rhex_mj.physics.forces import GRAVITY_MPS2
from rhex_mj.physics.model import robot_mass


def test_current_law_is_thrust_to_the_three_halves():
    # I_pack = I_full u^1.5: full throttle draws the full-throttle current, a quarter draws 1/8
    assert current_share(1.0) == pytest.approx(1.0)
    assert current_share(0.25) == pytest.approx(0.125)
    assert current_share(0.0) == 0.0
    assert current_share(1.7) == 1.0 and current_share(-0.2) == 0.0  # throttle is clipped
    # at the selected setup's hover throttle (weight over full thrust, from the built model)
    model, thrusters = build_model(selected_design())
    hover = robot_mass(model) * GRAVITY_MPS2 / sum(t.max_thrust_n for t in thrusters)
    assert 0 < hover < 1
    assert seconds_at(hover, 67.0) == pytest.approx(67.0 / hover ** 1.5)
    assert seconds_at(0.0, 67.0) == math.inf


def test_full_throttle_empties_the_usable_charge_in_the_endurance():
    b = Charge(67.0)
    for _ in range(669):
        assert b.draw(1.0, 0.1, now_s=0.0) == 1.0
    assert not b.exhausted and b.used == pytest.approx(66.9 / 67.0)
    assert b.draw(1.0, 0.2, now_s=67.1) == 0.0  # runs dry 0.1 s into this last interval
    assert b.exhausted and b.remaining == 0.0
    assert b.exhausted_at_s == pytest.approx(67.0, abs=1e-9)
    assert b.draw(0.5, 1.0, now_s=68.0) == 0.0  # nothing more once empty


def test_charge_used_is_the_integral_of_the_law():
    b = Charge(100.0, used=0.25)
    profile = [(0.81, 3.0), (1.0, 2.0), (0.5, 4.0), (0.0, 5.0)]
    for u, dt in profile:
        b.draw(u, dt)
    expected = 0.25 + sum(u ** 1.5 * dt for u, dt in profile) / 100.0
    assert b.used == pytest.approx(expected)
    assert b.share_for(0.81, 3.0) == pytest.approx(0.81 ** 1.5 * 3.0 / 100.0)


@pytest.mark.parametrize("kwargs", [dict(endurance_s=0.0), dict(endurance_s=-5.0),
                                    dict(endurance_s=float("nan")), dict(endurance_s=60.0, used=1.5),
                                    dict(endurance_s=60.0, exponent=0.0)])
def test_bad_battery_is_one_clear_error(kwargs):
    with pytest.raises(RhexError):
        Charge(**kwargs)


def test_mission_endurance_comes_from_the_thesis_or_the_formula():
    selected = Design.of(6, 1)
    thesis, source = endurance_of(MissionSpec.load("wall"), selected)
    assert thesis == 67.0 and "3.14" in source  # thesis Table 3.14
    formula, source = endurance_of(MissionSpec.load("wall", {"battery.endurance": "formula"}),
                                   selected)
    # eq. 50-52 by hand: K_t = 60 / (2 pi Kv), I = tau / K_t, life = C / I x 0.8 (2 packs, 2 fans)
    current = 0.69 / (60 / (2 * math.pi * 1200))
    assert formula == pytest.approx(2.9 / current * 3600 * 0.8) and "eq. 50-52" in source
    assert formula == endurance.full_throttle_endurance_s(selected)
    with pytest.raises(RhexError, match="battery.endurance"):
        endurance_of(MissionSpec.load("wall", {"battery.endurance": "guess"}), selected)
