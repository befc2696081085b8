"""The report: rows of thesis vs ours with the difference, written with its plots."""

from __future__ import annotations

import pytest

import mujoco

from rhex_mj.hardware.catalog import default_catalog
from rhex_mj.paths import ROBOT_XML
from rhex_mj.physics.model import load_model, robot_mass
from rhex_mj.studies import report
from rhex_mj.studies.report import Context, Row


def test_row_difference():
    assert Row("s", "q", 67.0, 96.3, "s", digits=0).difference == "+29 (+44 %)"
    assert Row("s", "q", True, True).difference == "same"
    assert Row("s", "q", "6", "7").difference == "differs"
    assert Row("s", "q", None, 1.0).difference == "-"


def test_free_leg_laps_follow_constant_torque():
    fast, inertia = report.free_leg_lap_s(0.005)
    assert fast == pytest.approx((4 * 3.141592653589793 * inertia / 0.005) ** 0.5, rel=0.02)


def test_selection_and_endurance_rows():
    ctx = Context()
    rows = {r.quantity: r for r in report.selection_rows(ctx) + report.endurance_rows(ctx)}
    assert rows["propulsion option"].difference == "same"
    assert rows["total cost"].ours == pytest.approx(454)  # thesis Table 3.15: 340 + 2 x 57
    assert rows["thrust capacity"].ours == pytest.approx(5.88)  # thesis Table 3.15
    # the weights: the robot file's body (and legs) plus the catalog's two fans and two packs
    cat, bare = default_catalog(), load_model(ROBOT_XML)
    body = float(bare.body_mass[mujoco.mj_name2id(bare, mujoco.mjtObj.mjOBJ_BODY, "torso")])
    parts = 2 * cat.unit(6).mass_g / 1000 + 2 * cat.battery(1).mass_g / 1000
    assert rows["total weight (component sum: body + fans + packs)"].ours == pytest.approx(body + parts)
    assert rows["total weight (with the six legs)"].ours == pytest.approx(robot_mass(bare) + parts)
    assert rows["option 6, battery 1: full-throttle life"].thesis == 67
    assert rows["option 6, battery 2"].difference == "same"  # both "not suitable"


def test_report_writes_markdown_and_plots(tmp_path):
    def extra(ctx):  # how the lead adds a row
        return [Row("§4 ground", "walking speed", 0.8, 0.81, "m/s")]

    def flights(ctx):
        s = ctx.flight(6)
        return [Row("§5 flight", "option 6: lifts off", True, s["lifts_off"])]

    path = report.build_report(tmp_path, [report.selection_rows, flights, extra])
    text = path.read_text()
    assert path == tmp_path / "REPORT.md"
    assert "| §4 ground | walking speed | 0.80 m/s | 0.81 m/s | +0.01 (+1 %) |" in text
    assert "option 6: lifts off | yes | yes | same" in text
    pngs = sorted(p.name for p in (tmp_path / "report").glob("*.png"))
    assert pngs == ["design_option3.png", "design_selected.png", "design_table.png",
                    "option6_yaw.png", "option6_z.png"]
    for name in pngs:
        assert f"](report/{name})" in text
    assert not list(tmp_path.rglob("*.tmp*"))
    import matplotlib.image as mpimg

    img = mpimg.imread(tmp_path / "report" / "design_selected.png")[..., :3]
    h, w = img.shape[:2]
    centre = img[h // 3: 2 * h // 3, w // 3: 2 * w // 3]
    assert img.std() > 0.05  # not a blank frame
    # the robot (yellow packs) sits in the middle of the picture
    yellow = (centre[..., 0] - centre[..., 2] > 0.2) & (centre[..., 1] - centre[..., 2] > 0.15)
    assert yellow.mean() > 0.01
