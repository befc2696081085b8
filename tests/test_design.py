"""Designs applied to the robot through MjSpec, the export, and the design table's selection."""

from __future__ import annotations

import json
import subprocess
import sys

import mujoco
import numpy as np
import pytest

from rhex_mj.hardware import design as dz
from rhex_mj.hardware import layouts
from rhex_mj.hardware.catalog import load_catalog
from rhex_mj.hardware.catalog import BATTERIES_TOML, PROPULSION_TOML
from rhex_mj.errors import RhexError
from rhex_mj.physics.forces import KGF_N
from rhex_mj.physics.model import load_model, robot_mass
from rhex_mj.paths import MISSIONS_DIR, ROBOT_XML, SCENE_XML


def test_body_constants_match_the_robot_file():
    m = load_model(ROBOT_XML)
    g = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "shell_collision")
    assert tuple(2 * m.geom_size[g]) == pytest.approx(layouts.BODY_SIZE_M)


@pytest.mark.parametrize("xml", [ROBOT_XML, SCENE_XML, *sorted(MISSIONS_DIR.glob("*.xml"))],
                         ids=lambda p: p.name)
def test_selected_design_masses_where_they_sit(xml):
    d = dz.selected_design()
    assert (d.option, d.battery, d.units, d.batteries) == (6, 1, 2, 2)
    m, thrusters = dz.build_model(d, xml)
    # body 3.15 + legs 6 x 0.02592 + fans 2 x 0.407 + packs 2 x 0.320
    assert robot_mass(m) == pytest.approx(3.15 + 6 * 0.02592 + 2 * 0.407 + 2 * 0.320)
    assert thrusters[0].site == "thruster"
    assert thrusters[0].max_thrust_n == pytest.approx(4.2 * 1.4 * KGF_N)  # 5.88 kgf
    assert thrusters[0].reaction_nm_per_n == 0.0
    data = mujoco.MjData(m)
    mujoco.mj_forward(m, data)
    site = data.site_xpos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "thruster")]
    torso = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "torso")
    for name in ("piece_upper", "piece_lower"):  # the fans on the thrust axis
        b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)
        assert m.body_mass[b] == pytest.approx(0.407)
        assert np.allclose(data.xipos[b][:2], site[:2])
    half = np.array(layouts.BODY_SIZE_M) / 2
    for name in ("battery_1", "battery_2"):  # packs inside the body, clear of the 9 cm duct
        b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)
        assert m.body_mass[b] == pytest.approx(0.320)
        g = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"{name}_box")
        rel = data.geom_xpos[g] - data.xpos[torso]
        assert np.all(np.abs(rel) + m.geom_size[g] <= half + 1e-9)
        assert abs(rel[0]) - m.geom_size[g][0] >= 0.045 - 1e-9
    # the added masses sit symmetric fore and aft: they add no moment about the axis
    bare = load_model(ROBOT_XML)
    bare_data = mujoco.MjData(bare)
    mujoco.mj_forward(bare, bare_data)
    moment = robot_mass(m) * (data.subtree_com[torso][0] - data.xpos[torso][0])
    bare_moment = robot_mass(bare) * (bare_data.subtree_com[1][0] - bare_data.xpos[1][0])
    assert moment == pytest.approx(bare_moment, abs=1e-12)


def test_layouts_give_the_thesis_thrusts_and_torques():
    single = dz.thrusters_of(dz.Design.of(1, 1))
    assert len(single) == 1
    assert single[0].max_thrust_n == pytest.approx(1.643 * KGF_N)
    assert single[0].reaction_nm_per_n * single[0].max_thrust_n == pytest.approx(-0.2843)
    front, rear = dz.thrusters_of(dz.Design.of(3, 1))
    assert (front.site, rear.site) == ("thruster_front", "thruster_rear")
    assert front.reaction_nm_per_n == -rear.reaction_nm_per_n != 0
    coax = dz.thrusters_of(dz.Design.of(4, 1))
    assert coax[0].max_thrust_n == pytest.approx(2.369 * 1.8 * KGF_N)  # 4.266 kgf
    assert coax[0].reaction_nm_per_n == 0.0
    m, _ = dz.build_model(dz.Design.of(3, 1), ROBOT_XML)
    for site, x in (("thruster_front", 0.125), ("thruster_rear", -0.125)):
        assert m.site_pos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, site)][0] == x


def test_flight_robot_and_payload():
    m, _ = dz.build_model(dz.Design.of(6, 1, batteries=0, component_masses=False), ROBOT_XML)
    assert robot_mass(m) == pytest.approx(3.15 + 6 * 0.02592)
    m, _ = dz.build_model(dz.Design.of(6, 1, payload_kg=0.5), ROBOT_XML)
    assert robot_mass(m) == pytest.approx(4.75952 + 0.5)


def test_bad_designs_are_clear_errors():
    with pytest.raises(RhexError, match="single_rotor layout of 1 piece"):
        dz.build_model(dz.Design(1, 1), ROBOT_XML)
    with pytest.raises(RhexError, match="payload must be >= 0"):
        dz.Design(6, 1, payload_kg=-1)
    with pytest.raises(RhexError, match="no such XML file"):
        dz.build_model(dz.selected_design(), "nope.xml")


def test_export_loads_on_its_own_elsewhere(tmp_path):
    out = tmp_path / "deep" / "robot.xml"
    assert dz.main(["export", "6", "1", "-o", str(out)]) == 0
    code = ("import mujoco, sys; m = mujoco.MjModel.from_xml_path(sys.argv[1]); "
            "print(m.nbody, sum(m.body_mass))")
    res = subprocess.run([sys.executable, "-c", code, str(out)], cwd=tmp_path, text=True,
                         capture_output=True, check=True)
    nbody, mass = res.stdout.split()
    ref, _ = dz.build_model(dz.selected_design(), ROBOT_XML)
    assert int(nbody) == ref.nbody and float(mass) == pytest.approx(ref.body_mass.sum())
    exported = mujoco.MjModel.from_xml_path(str(out))
    assert np.allclose(exported.body_inertia, ref.body_inertia)
    assert mujoco.mj_name2id(exported, mujoco.mjtObj.mjOBJ_KEY, "stand") >= 0


def test_table_selects_option_6_battery_1_by_its_criteria(tmp_path):
    rows = dz.design_rows()
    assert len(rows) == 7 * 3
    s = dz.select(rows)
    assert (s["option"], s["battery"]) == (6, 1)
    assert s["thrust_kgf"] == pytest.approx(5.88)
    assert s["cost_eur"] == pytest.approx(454)  # 340 + 2 x 57
    assert s["component_sum_kg"] == pytest.approx(4.604)
    assert s["mass_kg"] == pytest.approx(4.75952)
    assert s["endurance_thesis_s"] == 67
    by = {(r["option"], r["battery"]): r for r in rows}
    assert all(not by[(o, b)]["suitable"] for o in (1, 2, 3, 4) for b in (1, 2, 3))
    assert "wider than the 12 cm body" in by[(3, 1)]["reason"]
    assert "5S pack for a 6S motor" in by[(5, 1)]["reason"]
    assert "do not fit" in by[(5, 3)]["reason"]  # 136 mm pack in a 12 cm wide body
    assert by[(5, 2)]["suitable"] and by[(7, 1)]["suitable"]
    # the thesis's "not suitable" cells of Table 3.14 are ours too
    for (o, b), r in by.items():
        if r["thesis_verdict"] == "not suitable":
            assert not r["suitable"]


def test_selection_follows_the_catalog_not_a_typed_answer(tmp_path):
    """Make option 6's fans heavier than option 7's: the lightest suitable setup changes."""
    text = PROPULSION_TOML.read_text().replace("mass_g = 407", "mass_g = 700")
    path = tmp_path / "units.toml"
    path.write_text(text)
    cat = load_catalog(path, BATTERIES_TOML)
    s = dz.select(dz.design_rows(cat))
    assert (s["option"], s["battery"]) == (7, 1)


def test_table_cli_json_and_markdown(tmp_path, capsys):
    out = tmp_path / "t.json"
    assert dz.main(["table", "--json", str(out), "--markdown"]) == 0
    text = capsys.readouterr().out
    assert text.startswith("| option | battery |") and "**6**" in text
    data = json.loads(out.read_text())
    keys = {"option", "battery", "suitable", "reason", "mass_kg", "thrust_n", "thrust_to_weight",
            "endurance_s", "endurance_thesis_s", "endurance_power_s", "cost_eur"}
    assert len(data["rows"]) == 21 and all(keys <= set(r) for r in data["rows"])
    assert keys | {"criteria"} <= set(data["selected"])
    assert data["selected"]["option"] == 6 and len(data["selected"]["criteria"]) == len(dz.CRITERIA)
    assert [r["endurance_thesis_s"] for r in data["rows"] if r["option"] == 1] == [None] * 3


@pytest.mark.parametrize("argv, needle", [
    (["export", "9", "1", "-o", "x.xml"], "no propulsion option 9"),
    (["export", "6", "5", "-o", "x.xml"], "no battery 5"),
    (["export", "6", "1"], "required: -o/--output"),
    (["export", "6", "1", "-o", "x.xml", "--xml", "missing.xml"], "no such XML file"),
])
def test_cli_bad_input_exit_2(tmp_path, argv, needle):
    res = subprocess.run([sys.executable, "-m", "rhex_mj.design", *argv], cwd=tmp_path,
                         capture_output=True, text=True)
    assert res.returncode == 2
    assert needle in res.stderr and res.stderr.count("\n") == 1
    assert not (tmp_path / "x.xml").exists()


def test_a_user_catalog_extends_the_table_and_flies(tmp_path, capsys):
    """A user adds option 8 to a copy of the catalog: the table weighs it, flight flies it."""
    from rhex_mj.missions import flight_test as flight
    extra = """
[[unit]]
option = 8
table = "user"
kind = "edf"
layout = "coaxial_edf"
motor = "Test 1500kv"
rotor = "Test fan 80mm"
diameter_cm = 8
thrust_kgf = 4.0
torque_nm = 0.6
kv_rpm_per_v = 1500
mass_g = 250
cost_eur = 200
cells = 5
"""
    units = tmp_path / "units.toml"
    units.write_text(PROPULSION_TOML.read_text() + extra)
    out = tmp_path / "t.json"
    assert dz.main(["table", "--units-toml", str(units), "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert len(data["rows"]) == 8 * 3
    assert (data["selected"]["option"], data["selected"]["battery"]) == (8, 1)  # lighter still
    assert flight.main(["8", "--units-toml", str(units), "--seconds", "1",
                        "--json", str(tmp_path / "f.json")]) == 0
    f = json.loads((tmp_path / "f.json").read_text())
    assert f["thrust_n"] == pytest.approx(4.0 * 1.4 * KGF_N) and f["lifts_off"]
