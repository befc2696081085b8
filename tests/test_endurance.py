"""Battery life at full throttle: the thesis's eq. 50-52 by hand, its Table 3.14, the P/V estimate."""

from __future__ import annotations

import math

import pytest

from rhex_mj.hardware import endurance as en
from rhex_mj.hardware.catalog import default_catalog
from rhex_mj.hardware.design import Design, selected_design


def by_hand(capacity_mah, torque_nm, kv_rpm):
    kt = 1.0 / (kv_rpm * 2 * math.pi / 60)  # eq. 50, Kv in rad/s per volt
    current = torque_nm / kt  # eq. 51
    return capacity_mah / 1000 / current * 3600 * (1 - 0.2)  # eq. 52, hours -> s


def test_selected_setup_by_the_formula_and_the_thesis():
    d = selected_design()
    assert en.full_throttle_endurance_s(d) == pytest.approx(by_hand(2900, 0.69, 1200))
    assert en.thesis_endurance_s(d) == 67.0  # thesis Table 3.14
    assert en.power_endurance_s(d) == pytest.approx(2.9 / (2890 / 18.5) * 3600 * 0.8)


@pytest.mark.parametrize("option, battery, torque, kv, capacity, thesis", [
    (7, 1, 0.85, 1070, 2900, 60), (5, 2, 1.01, 685, 2800, 77), (5, 3, 1.01, 685, 5000, 138)])
def test_other_table_314_cells(option, battery, torque, kv, capacity, thesis):
    d = Design.of(option, battery)
    assert en.full_throttle_endurance_s(d) == pytest.approx(by_hand(capacity, torque, kv))
    assert en.thesis_endurance_s(d) == thesis


def test_the_thesis_factor_is_the_formula_over_table_314():
    """Each ratio is eq. 50-52 by hand (the catalog's ratings) over the Table 3.14 figure; the
    four are not one factor (the thesis's figures hide no single constant)."""
    cat = default_catalog()
    factors = en.thesis_factor()
    table = {(o, n): fig for n, b in cat.batteries.items()
             for o, fig in (b.thesis_endurance_s or {}).items() if isinstance(fig, (int, float))}
    assert {(f["option"], f["battery"]) for f in factors} == set(table)
    ratios = []
    for f in factors:
        unit, pack = cat.unit(f["option"]), cat.battery(f["battery"])
        ours = by_hand(pack.capacity_mah, unit.torque_nm, unit.kv_rpm_per_v)  # 2 packs / 2 motors
        assert f["ours_s"] == pytest.approx(ours)
        assert f["ratio"] == pytest.approx(ours / table[(f["option"], f["battery"])])
        ratios.append(f["ratio"])
    assert max(ratios) - min(ratios) > 0.01  # not one factor


def test_counts_scale_the_life():
    one_pack = Design.of(6, 1, batteries=1)
    two_packs = Design.of(6, 1, batteries=2)
    assert en.full_throttle_endurance_s(two_packs) == pytest.approx(
        2 * en.full_throttle_endurance_s(one_pack))
    assert en.thesis_endurance_s(one_pack) == pytest.approx(33.5)  # per motor per pack, scaled
    assert en.full_throttle_endurance_s(Design.of(6, 1, batteries=0)) == 0.0
    assert en.thesis_endurance_s(Design.of(6, 1, batteries=0)) is None


def test_not_suitable_by_cell_count():
    assert en.cells_suitable(Design.of(6, 1)) is True
    assert en.cells_suitable(Design.of(6, 2)) is False  # 6S pack, 5S motor
    assert en.cells_suitable(Design.of(5, 1)) is False  # 5S pack, 6S motor
    assert en.cells_suitable(Design.of(1, 1)) is None  # the thesis gives no cells for props
    assert en.thesis_endurance_s(Design.of(6, 2)) is None  # Table 3.14: "not suitable"
    assert en.power_endurance_s(Design.of(1, 1)) is None  # no power figure for propellers
