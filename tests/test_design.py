"""Designs applied to the robot through MjSpec, the export, and the design table's selection."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import math
import tomllib

import mujoco
import numpy as np
import pytest

from rhex_mj import design as design_cli
from rhex_mj import flight as flight_cli
from rhex_mj.hardware import design as dz
from rhex_mj.hardware import layouts
from rhex_mj.hardware.catalog import (BATTERIES_TOML, PROPULSION_TOML, ROLL_TOML,
                                      default_catalog, load_catalog)
from rhex_mj.hardware.fit import design_fit
from rhex_mj.hardware.roll_table import roll_design_rows
from rhex_mj.hardware.design3d import build_model3d
from rhex_mj.hardware.roll import RollDesign
from rhex_mj.missions.spec import HybridDesign
from rhex_mj.errors import RhexError
from rhex_mj.physics.forces import KGF_N
from rhex_mj.physics.model import load_model, robot_mass
from rhex_mj.physics.model3d import SLIDER_ACTUATOR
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


LOAD_AND_WEIGH = ("import mujoco, sys; m = mujoco.MjModel.from_xml_path(sys.argv[1]); "
                  "print(m.nbody, m.nmesh, sum(m.body_mass))")


@pytest.mark.parametrize("xml", [ROBOT_XML, MISSIONS_DIR / "pond.xml"], ids=lambda p: p.name)
def test_export_carries_its_mesh_and_loads_after_the_folder_moves(tmp_path, xml):
    """Issue 9 §4: the export and its meshes/ folder are the whole robot; move them anywhere."""
    made = tmp_path / "made" / "d"
    assert design_cli.main(["export", "6", "1", "-o", str(made / "robot.xml"),
                            "--xml", str(xml)]) == 0
    assert (made / "meshes" / "c_leg.stl").read_bytes() == \
        (ROBOT_XML.parent / "meshes" / "c_leg.stl").read_bytes()
    moved = tmp_path / "elsewhere" / "deeper" / "d"
    moved.parent.mkdir(parents=True)
    shutil.move(str(made), str(moved))
    assert not made.exists()
    # a fresh process in an unrelated folder: nothing of the checkout on the relative paths
    res = subprocess.run([sys.executable, "-c", LOAD_AND_WEIGH, str(moved / "robot.xml")],
                         cwd=tmp_path / "elsewhere", text=True, capture_output=True, check=True)
    nbody, nmesh, mass = res.stdout.split()
    ref, _ = dz.build_model(dz.selected_design(), xml)
    assert int(nbody) == ref.nbody and int(nmesh) == ref.nmesh == 1
    assert float(mass) == pytest.approx(ref.body_mass.sum())
    exported = mujoco.MjModel.from_xml_path(str(moved / "robot.xml"))
    assert np.allclose(exported.body_inertia, ref.body_inertia)
    assert np.array_equal(exported.mesh_vert, ref.mesh_vert)  # the same leg mesh, not a stand-in
    assert mujoco.mj_name2id(exported, mujoco.mjtObj.mjOBJ_KEY, "stand") >= 0


def test_export_refused_writes_nothing(tmp_path):
    with pytest.raises(RhexError, match="no battery 5"):
        design_cli.main(["export", "6", "5", "-o", str(tmp_path / "d" / "robot.xml")])
    assert not (tmp_path / "d").exists()
    with pytest.raises(RhexError, match="it is a folder"):
        design_cli.main(["export", "6", "1", "-o", str(tmp_path)])
    assert list(tmp_path.iterdir()) == []


def test_table_selects_option_6_battery_1_by_its_criteria(tmp_path):
    rows = dz.design_rows()
    assert len(rows) == 7 * 3
    s = dz.select(rows)
    assert (s["option"], s["battery"]) == (6, 1)
    assert s["thrust_kgf"] == pytest.approx(5.88)  # thesis Table 3.15
    assert s["cost_eur"] == pytest.approx(454)  # thesis Table 3.15: 340 + 2 x 57
    # the masses from the catalog's parts and the robot file's body and legs
    cat, bare = default_catalog(), load_model(ROBOT_XML)
    body = float(bare.body_mass[mujoco.mj_name2id(bare, mujoco.mjtObj.mjOBJ_BODY, "torso")])
    parts = 2 * cat.unit(6).mass_g / 1000 + 2 * cat.battery(1).mass_g / 1000
    assert s["component_sum_kg"] == pytest.approx(body + parts)
    assert s["mass_kg"] == pytest.approx(robot_mass(bare) + parts)
    assert s["thrust_to_weight"] == pytest.approx(4.2 * 1.4 * KGF_N / (s["mass_kg"] * KGF_N))
    assert s["endurance_thesis_s"] == 67  # thesis Table 3.14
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
    assert design_cli.main(["table", "--json", str(out), "--markdown", "--roll-control", "vanes"]) == 0
    text = capsys.readouterr().out
    assert text.startswith("| option | battery |") and "**6**" in text
    # issue 9 §6: the Markdown keeps the selection line the text table has; here the rows carry
    # the roll control a 3D mission flies by default (vanes)
    selected = [line for line in text.splitlines() if line.startswith("selected: ")]
    assert selected == [dz.selection_line(dz.select(roll_design_rows(HybridDesign().roll_control)))]
    assert selected[0].startswith("selected: option 6 with battery 1")
    assert "roll control: vanes" in selected[0]
    assert design_cli.main(["table", "--roll-control", "vanes"]) == 0
    assert selected[0] in capsys.readouterr().out.splitlines()
    assert design_cli.main(["table"]) == 0  # the default is the thesis's table: no roll control
    plain = [line for line in capsys.readouterr().out.splitlines() if line.startswith("selected: ")]
    assert plain == [dz.selection_line(dz.select(roll_design_rows("none")))] and "454 EUR" in plain[0]
    data = json.loads(out.read_text())
    keys = {"option", "battery", "suitable", "reason", "mass_kg", "thrust_n", "thrust_to_weight",
            "endurance_s", "endurance_thesis_s", "endurance_power_s", "cost_eur"}
    assert len(data["rows"]) == 21 and all(keys <= set(r) for r in data["rows"])
    assert keys | {"criteria"} <= set(data["selected"])
    assert data["selected"]["option"] == 6 and len(data["selected"]["criteria"]) == len(dz.CRITERIA)
    assert [r["endurance_thesis_s"] for r in data["rows"] if r["option"] == 1] == [None] * 3
    roll_keys = {"roll_control", "roll_mass_kg", "roll_cost_eur", "roll_authority_nm",
                 "offset_2mm_nm", "offset_5mm_nm"}
    assert all(roll_keys <= set(r) for r in [*data["rows"], data["selected"]])
    assert {r["roll_control"] for r in data["rows"]} == {"vanes"}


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
    assert design_cli.main(["table", "--units-toml", str(units), "--json", str(out)]) == 0
    data = json.loads(out.read_text())
    assert len(data["rows"]) == 8 * 3
    assert (data["selected"]["option"], data["selected"]["battery"]) == (8, 1)  # lighter still
    assert flight_cli.main(["8", "--units-toml", str(units), "--seconds", "1",
                        "--json", str(tmp_path / "f.json")]) == 0
    f = json.loads((tmp_path / "f.json").read_text())
    assert f["thrust_n"] == pytest.approx(4.0 * 1.4 * KGF_N) and f["lifts_off"]


# -- the one set of fit rules ------------------------------------------------------------------

def test_design_fit_rules_by_the_numbers():
    """Each rule against the catalog's figures and the body's size, not the code's own words."""
    cat = default_catalog()
    width_cm = layouts.BODY_SIZE_M[1] * 100
    for option, unit in cat.units.items():
        for number, pack in cat.batteries.items():
            design = dz.Design.of(option, number)
            fits, reasons = design_fit(design)
            too_wide = unit.diameter_cm > width_cm
            wrong_cells = unit.cells is not None and pack.cells != unit.cells
            # two packs in the bays fore and aft of a central duct: each bay is
            # (25 cm - duct) / 2 long and the whole body wide and high; one pack each
            duct = unit.diameter_cm / 100 if unit.kind == "edf" else 0.0
            bay = ((layouts.BODY_SIZE_M[0] - duct) / 2, *layouts.BODY_SIZE_M[1:])
            dims = sorted(d / 1000 for d in pack.dimensions_mm)
            packs_fit = all(a <= b + 1e-9 for a, b in zip(dims, sorted(bay)))
            assert fits == (not too_wide and not wrong_cells and packs_fit), (option, number)
            assert len(reasons) == too_wide + wrong_cells + (not packs_fit)
    assert design_fit(dz.Design.of(4, 1)) == (False, ["38.1 cm rotor is wider than the 12 cm body"])
    assert design_fit(dz.Design.of(6, 1)) == (True, [])


def test_the_table_says_what_design_fit_says():
    """One rule set: every row's reason begins with design_fit's reasons, in its words."""
    for row in dz.design_rows():
        fits, reasons = design_fit(row["design"])
        if not fits:
            assert not row["suitable"] and row["reason"].startswith("; ".join(reasons))


def test_design_with_fills_what_is_not_given_from_the_selection():
    chosen = dz.select(dz.design_rows())["design"]
    assert dz.design_with() == chosen
    assert dz.design_with(batteries=4) == dz.Design.of(chosen.option, chosen.battery, batteries=4)
    assert dz.design_with(7, payload_kg=0.5) == dz.Design.of(7, chosen.battery,
                                                               batteries=chosen.batteries,
                                                               payload_kg=0.5)


# -- roll control in the table (issue 11) -------------------------------------------------------

def roll_toml_parts() -> dict[str, dict]:
    """roll.toml read here with tomllib, not through the catalog loader under test."""
    with open(ROLL_TOML, "rb") as f:
        return {p["name"]: p for p in tomllib.load(f)["roll_actuator"]}


def batteries_toml_mass_kg(number: int) -> float:
    with open(BATTERIES_TOML, "rb") as f:
        packs = tomllib.load(f)["battery"]
    return next(p["mass_g"] for p in packs if p["number"] == number) / 1000


@pytest.mark.parametrize("control", ["vanes", "slider"])
def test_roll_control_adds_its_catalog_mass_and_cost_to_every_row(control):
    part = roll_toml_parts()[control]
    bare = {(r["option"], r["battery"]): r for r in dz.design_rows()}
    rows = roll_design_rows(control)
    assert len(rows) == len(bare) == 21
    for r in rows:
        b = bare[(r["option"], r["battery"])]
        assert r["roll_control"] == control
        assert r["mass_kg"] == pytest.approx(b["mass_kg"] + part["mass_g"] / 1000, abs=1e-12)
        assert r["component_sum_kg"] == pytest.approx(b["component_sum_kg"] + part["mass_g"] / 1000,
                                                      abs=1e-12)
        for key in ("cost_eur", "cost_all_pieces_eur"):
            assert r[key] == (None if b[key] is None else b[key] + part["cost_eur"])
        # the weight the criteria judge is the robot that carries the actuator
        assert r["thrust_to_weight"] == pytest.approx(r["thrust_n"] / (r["mass_kg"] * KGF_N))
    s = dz.select(rows)
    assert (s["option"], s["battery"]) == (6, 1)
    assert s["cost_eur"] == 454 + part["cost_eur"] and s["cost_all_pieces_eur"] == 794 + part["cost_eur"]
    assert f"roll control: {control} (+{part['mass_g'] / 1000:.3f} kg, +{part['cost_eur']} EUR" \
        in dz.selection_line(s)
    # the table's mass is the 3D model's that the mission flies
    model, _ = build_model3d(s["design"], RollDesign(control), ROBOT_XML)
    assert float(model.body_subtreemass[model.body("torso").id]) == pytest.approx(s["mass_kg"])


def _forward(model):
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return data


def test_vane_authority_is_k_t_delta_h_from_the_catalog():
    part = roll_toml_parts()["vanes"]
    by = {(r["option"], r["battery"]): r for r in roll_design_rows("vanes")}
    row = by[(6, 1)]
    model, _ = build_model3d(row["design"], RollDesign("vanes"), ROBOT_XML)
    data = _forward(model)
    torso = model.body("torso").id
    com_z = data.subtree_com[torso][2]
    below = data.xpos[torso][2] - com_z  # the legs hang below the body centre
    h = part["below_centre_m"] - below
    # first principles: the lever is the vanes' site (where the side force acts) below the CoM
    assert com_z - data.site("roll_vanes").xpos[2] == pytest.approx(h, abs=1e-12)
    thrust = row["mass_kg"] * 9.81  # hover: thrust = weight
    k, delta = part["gain_per_rad"], math.radians(part["deflection_limit_deg"])
    assert row["roll_authority_nm"] == pytest.approx(k * thrust * delta * h)
    assert row["offset_2mm_nm"] == pytest.approx(thrust * 0.002)
    assert row["offset_5mm_nm"] == pytest.approx(thrust * 0.005)
    # 40 g of vanes hold a 5 mm error at hover (0.37 vs 0.24 N m)
    assert row["roll_authority_nm"] > row["offset_5mm_nm"]


def test_slider_authority_is_t_m_s_over_m_from_the_catalog():
    part = roll_toml_parts()["slider"]
    s_max = part["travel_mm"] / 1000
    for row in roll_design_rows("slider"):
        m_packs = row["batteries"] * batteries_toml_mass_kg(row["battery"])
        total = row["mass_kg"]
        assert row["roll_authority_nm"] == pytest.approx(total * 9.81 * m_packs * s_max / total)
    # first principles on the selection: the carriage at full travel moves the whole robot's
    # centre of mass by m s / M, and the hover thrust through the body centre line rolls it by
    # T times that
    row = next(r for r in roll_design_rows("slider") if (r["option"], r["battery"]) == (6, 1))
    model, _ = build_model3d(row["design"], RollDesign("slider"), ROBOT_XML)
    torso = model.body("torso").id
    centred = _forward(model).subtree_com[torso][1]
    data = mujoco.MjData(model)
    data.qpos[model.joint(SLIDER_ACTUATOR).qposadr[0]] = s_max
    mujoco.mj_forward(model, data)
    shift = data.subtree_com[torso][1] - centred
    assert shift == pytest.approx(2 * batteries_toml_mass_kg(1) * s_max / row["mass_kg"])
    assert row["roll_authority_nm"] == pytest.approx(row["mass_kg"] * 9.81 * shift)
    # the slider holds a 2 mm error at hover but not a 5 mm one (0.13 vs 0.09 / 0.24 N m)
    assert row["offset_2mm_nm"] < row["roll_authority_nm"] < row["offset_5mm_nm"]


def test_no_roll_control_is_the_thesis_table_and_selection(capsys):
    bare = dz.design_rows()
    rows = roll_design_rows("none")
    for r, b in zip(rows, bare, strict=True):
        assert {k: r[k] for k in b} == b
        assert r["roll_authority_nm"] == 0.0 and r["roll_mass_kg"] == 0.0
    s = dz.select(rows)
    assert (s["option"], s["battery"]) == (6, 1) and s["cost_eur"] == 454
    assert design_cli.main(["table", "--roll-control", "none"]) == 0
    out = capsys.readouterr().out.splitlines()
    line = next(x for x in out if x.startswith("selected: "))
    assert line.startswith("selected: option 6 with battery 1 (2 units, 2 packs): 5.88 kgf, 454 EUR")
    assert "roll control: none" in line


def test_table_help_says_the_default_and_the_thesis_has_none():
    res = subprocess.run([sys.executable, "-m", "rhex_mj.design", "table", "--help"],
                         capture_output=True, text=True)
    text = " ".join(res.stdout.split())
    assert "default 'none'" in text and "the thesis's table has no roll control" in text
    res = subprocess.run([sys.executable, "-m", "rhex_mj.design", "table", "--roll-control", "fins"],
                         capture_output=True, text=True)
    assert res.returncode == 2 and "invalid choice: 'fins'" in res.stderr
    assert "Traceback" not in res.stderr
