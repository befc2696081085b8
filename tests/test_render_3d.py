"""rhex_mj.render's 3D clip: the 3D wall in a crosswind through the camera behind the robot."""

from __future__ import annotations

from pathlib import Path

import pytest

from rhex_mj import render
from rhex_mj.errors import RhexError
from rhex_mj.media.video import VideoSettings


def test_the_3d_clip_comes_with_its_mission_or_by_name_through_the_behind_camera():
    out = Path("renders")
    with_wall = {p.name: s for _, p, s in render.render_plan(out, ["wall"])}
    assert set(with_wall) == {"wall.mp4", "wall.gif", "wall_3d_crosswind.mp4",
                              "wall_3d_crosswind.gif"}
    assert with_wall["wall_3d_crosswind.mp4"].camera == "behind"
    assert with_wall["wall_3d_crosswind.gif"].camera == "behind"
    alone = [(n, p.name) for n, p, _ in render.render_plan(out, ["wall_3d_crosswind"])]
    assert alone == [("wall_3d_crosswind", "wall_3d_crosswind.mp4"),
                     ("wall_3d_crosswind", "wall_3d_crosswind.gif")]
    assert all("3d" not in p.name for _, p, _ in render.render_plan(out, ["pond"]))
    mission, overrides = render.CLIPS_3D["wall_3d_crosswind"]
    assert mission == "wall" and overrides == {"robot.model": "3d", "wind.speed_mps": 3.0,
                                               "wind.direction_deg": 90.0}


def test_the_3d_wall_films_through_the_behind_camera(tmp_path):
    mission, overrides = render.CLIPS_3D["wall_3d_crosswind"]
    path = tmp_path / "w.gif"
    summary, _, sim = render.record_mission(
        mission, path, overrides, seconds=0.5,
        settings=VideoSettings(width=160, height=120, fps=10, camera="behind"))
    assert summary["model"] == "3d" and path.stat().st_size > 0


def test_an_unknown_clip_is_one_line(capsys):
    with pytest.raises(RhexError, match="unknown mission 'wall_3d'.*wall_3d_crosswind"):
        render.main(["wall_3d"])
