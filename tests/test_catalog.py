"""The catalog files: every field of Tables 3.3-3.14 loaded and checked, bad entries named."""

from __future__ import annotations

import re

import pytest

from rhex_mj.hardware.catalog import (BATTERIES_TOML, PROPULSION_TOML, CatalogError, default_catalog,
                             load_batteries, load_units)


def test_units_hold_every_table_figure():
    units = load_units()
    assert sorted(units) == [1, 2, 3, 4, 5, 6, 7]
    u1 = units[1]  # Table 3.3
    assert (u1.motor, u1.rotor) == ("Turnigy 2836 Brushless 1000kv", "HY 1047 Plastic Blade")
    assert (u1.diameter_cm, u1.thrust_kgf, u1.torque_nm, u1.rpm) == (25.4, 1.643, 0.2843, 10992)
    assert (units[2].diameter_cm, units[2].thrust_kgf, units[2].torque_nm, units[2].rpm) == \
        (30.48, 1.663, 0.2635, 8575)
    for o in (3, 4):  # Tables 3.5, 3.6: the same motor and propeller
        u = units[o]
        assert (u.diameter_cm, u.thrust_kgf, u.torque_nm, u.rpm) == (38.1, 2.369, 0.4323, 8122)
    edf = {5: (11, 759, 5.23, 1.01, 3063, 490), 6: (9, 407, 4.2, 0.69, 2890, 340),
           7: (10, 560, 5.1, 0.85, 3256, 262)}  # Tables 3.7-3.9
    for o, fig in edf.items():
        u = units[o]
        assert (u.diameter_cm, u.mass_g, u.thrust_kgf, u.torque_nm, u.power_w, u.cost_eur) == fig
    assert [units[o].layout for o in range(1, 8)] == [
        "single_rotor", "single_rotor", "tandem", "coaxial_propellers",
        "coaxial_edf", "coaxial_edf", "coaxial_edf"]


def test_kv_agrees_with_the_motor_name():
    """The thesis gives Kv only inside the motor's name: the field must say the same."""
    for u in load_units().values():
        kv = (re.search(r"(\d+)kv", u.motor, re.I) or re.search(r"kv(\d+)", u.motor, re.I)
              or re.search(r"-(\d+)$", u.motor))
        assert kv and float(kv.group(1)) == u.kv_rpm_per_v, u.motor


def test_batteries_hold_every_table_figure():
    b = load_batteries()
    assert [(x.cells, x.voltage_v, x.capacity_mah, x.mass_g, x.dimensions_mm, x.cost_eur)
            for x in (b[1], b[2], b[3])] == [
        (5, 18.5, 2900, 320, (103, 33, 42), 57), (6, 22.2, 2800, 410, (117, 35, 49), 80),
        (6, 22.2, 5000, 507, (136, 45, 41), 124)]
    assert b[1].c_rating == 35
    assert b[1].thesis_endurance(6) == 67 and b[1].thesis_endurance(5) == "not suitable"
    assert b[3].thesis_endurance(5) == 138 and b[2].thesis_endurance(1) is None
    for x in b.values():  # the voltage is 3.7 V a cell
        assert x.voltage_v == pytest.approx(3.7 * x.cells)


def _write(tmp_path, text, name="units.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


GOOD_UNIT = """
[[unit]]
option = 8
table = "mine"
kind = "edf"
layout = "coaxial_edf"
motor = "M 1000kv"
rotor = "F"
diameter_cm = 8
thrust_kgf = 3.0
torque_nm = 0.5
kv_rpm_per_v = 1000
mass_g = 300
"""


def test_a_user_unit_loads(tmp_path):
    units = load_units(_write(tmp_path, GOOD_UNIT))
    assert units[8].mass_g == 300 and units[8].cost_eur is None


@pytest.mark.parametrize("edit, needle", [
    (lambda s: s.replace("thrust_kgf = 3.0\n", ""), "missing field 'thrust_kgf'"),
    (lambda s: s.replace("mass_g = 300", "mass_g = -300"), "mass_g must not be negative"),
    (lambda s: s.replace("mass_g = 300", "mas_g = 300"), "unknown field 'mas_g'"),
    (lambda s: s.replace('"coaxial_edf"', '"quad"'), "layout 'quad' is not one of"),
    (lambda s: s.replace("diameter_cm = 8", 'diameter_cm = "8"'), "diameter_cm must be a number"),
    (lambda s: s + s, "option 8 appears twice"),
    (lambda s: s.replace("option = 8", "option = 8 8"), "units.toml"),
])
def test_bad_unit_is_one_clear_error_naming_file_and_entry(tmp_path, edit, needle):
    path = _write(tmp_path, edit(GOOD_UNIT))
    with pytest.raises(CatalogError) as err:
        load_units(path)
    msg = str(err.value)
    assert needle in msg and str(path) in msg and "\n" not in msg
    if "TOML" not in msg and "Expected" not in msg and needle != "units.toml":
        assert "option 8" in msg


def test_bad_battery_names_the_entry(tmp_path):
    text = BATTERIES_TOML.read_text().replace("mass_g = 410", "mass_g = -1")
    path = _write(tmp_path, text, "batteries.toml")
    with pytest.raises(CatalogError, match=r"batteries.toml: \[\[battery\]\] number 2: mass_g must not"):
        load_batteries(path)
    text = BATTERIES_TOML.read_text().replace("dimensions_mm = [117, 35, 49]", "dimensions_mm = [117, 35]")
    with pytest.raises(CatalogError, match="number 2: dimensions_mm must be a list of 3"):
        load_batteries(_write(tmp_path, text, "b2.toml"))


def test_missing_file_and_unknown_lookup(tmp_path):
    with pytest.raises(CatalogError, match="no such catalog file"):
        load_units(tmp_path / "nope.toml")
    with pytest.raises(CatalogError, match="no propulsion option 9"):
        default_catalog().unit(9)
    with pytest.raises(CatalogError, match="no battery 4"):
        default_catalog().battery(4)
    assert PROPULSION_TOML.is_file()
