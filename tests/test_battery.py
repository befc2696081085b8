"""The battery through a flight (rhex_mj.battery): the throttle-to-current law and its bound."""

import math

import pytest

from rhex_mj.hardware.charge import Battery, current_share, seconds_at
from rhex_mj.errors import RhexError


def test_current_law_is_thrust_to_the_three_halves():
    # I_pack = I_full u^1.5: full throttle draws the full-throttle current, a quarter draws 1/8
    assert current_share(1.0) == pytest.approx(1.0)
    assert current_share(0.25) == pytest.approx(0.125)
    assert current_share(0.0) == 0.0
    assert current_share(1.7) == 1.0 and current_share(-0.2) == 0.0  # throttle is clipped
    # at the selected setup's hover throttle (46.7 N of 57.7 N) the pack lasts 1.37x longer
    hover = 4.75952 * 9.81 / 57.6828
    assert seconds_at(hover, 67.0) == pytest.approx(67.0 / hover ** 1.5)
    assert seconds_at(0.0, 67.0) == math.inf


def test_full_throttle_empties_the_usable_charge_in_the_endurance():
    b = Battery(67.0)
    for _ in range(669):
        assert b.draw(1.0, 0.1, now_s=0.0) == 1.0
    assert not b.exhausted and b.used == pytest.approx(66.9 / 67.0)
    assert b.draw(1.0, 0.2, now_s=67.1) == 0.0  # runs dry 0.1 s into this last interval
    assert b.exhausted and b.remaining == 0.0
    assert b.exhausted_at_s == pytest.approx(67.0, abs=1e-9)
    assert b.draw(0.5, 1.0, now_s=68.0) == 0.0  # nothing more once empty


def test_charge_used_is_the_integral_of_the_law():
    b = Battery(100.0, used=0.25)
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
        Battery(**kwargs)


def test_mission_endurance_comes_from_the_thesis_or_the_formula():
    from rhex_mj.missions.config import MissionConfig
    from rhex_mj.hardware.design import Design
    from rhex_mj.missions.hybrid import endurance_of

    selected = Design.of(6, 1)
    thesis, source = endurance_of(MissionConfig.load("wall"), selected)
    assert thesis == pytest.approx(67.0) and "3.14" in source  # Table 3.14
    formula, source = endurance_of(MissionConfig.load("wall", {"battery.endurance": "formula"}), selected)
    assert formula == pytest.approx(96.3, abs=0.5) and "eq. 50-52" in source
    with pytest.raises(RhexError, match="battery.endurance"):
        endurance_of(MissionConfig.load("wall", {"battery.endurance": "guess"}), selected)
