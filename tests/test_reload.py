"""The live viewer's reload logic, headless: edits rebuild, broken edits keep the last good model,
callbacks follow the new model; and every XML we ship compiles with plain MuJoCo."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import mujoco
import numpy as np
import pytest

from rhex_mj.physics.sim import Command

from rhex_mj.errors import RhexError
from rhex_mj.paths import ASSETS_DIR, MISSIONS_DIR
from rhex_mj.live.reload import Reloader, Source, xml_files
from rhex_mj.live.viewer import Session

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture
def assets(tmp_path):
    """A copy of assets/ to edit (the committed files are never touched)."""
    shutil.copytree(ASSETS_DIR, tmp_path / "assets")
    return tmp_path / "assets"


def save(path: Path, text: str) -> None:
    """Write like an editor, and make sure the stamp moves even on a coarse clock."""
    before = path.stat().st_mtime_ns
    path.write_text(text)
    if path.stat().st_mtime_ns == before:
        os.utime(path, ns=(before + 1_000_000, before + 1_000_000))


def reloader_for(xml: Path, messages: list[str]) -> Reloader:
    return Reloader(Source(xml=xml), on_message=messages.append, settle_s=0.0)


def shell_rgba(sim) -> np.ndarray:
    m = sim.model
    return m.geom_rgba[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "shell")].copy()


def test_watches_the_xml_its_includes_meshes_and_the_gait_file(assets):
    r = reloader_for(assets / "scene.xml", [])
    names = {p.name for p in r.files}
    assert {"scene.xml", "rhex.xml", "c_leg.stl", "ground.toml"} <= names
    assert all(p.is_absolute() for p in r.files)


def test_mission_watches_its_toml_and_world():
    r = Reloader(Source.parse("ground"), on_message=lambda _: None)
    files = set(r.files)
    assert (MISSIONS_DIR / "ground.toml").resolve() in files
    assert (ASSETS_DIR / "scene.xml").resolve() in files
    assert (ASSETS_DIR / "rhex.xml").resolve() in files  # through scene.xml's <include>


def test_saving_an_included_file_rebuilds_and_restarts(assets):
    messages: list[str] = []
    r = reloader_for(assets / "scene.xml", messages)
    first = r.sim
    first.advance(300)
    assert first.time > 0.29
    assert not r.poll()  # nothing saved: nothing happens

    robot = assets / "rhex.xml"
    save(robot, robot.read_text().replace('name="shell" rgba="0.75 0.78 0.82 1"',
                                          'name="shell" rgba="1 0 0 1"'))
    assert r.poll()
    assert r.sim is not first and r.generation == 2 and r.error is None
    assert r.sim.step == 0  # restarted from the keyframe
    key = mujoco.mj_name2id(r.sim.model, mujoco.mjtObj.mjOBJ_KEY, "stand")
    np.testing.assert_allclose(r.sim.data.qpos, r.sim.model.key_qpos[key])
    # the edit is in the new model (material colour of the shell)
    mat = mujoco.mj_name2id(r.sim.model, mujoco.mjtObj.mjOBJ_MATERIAL, "shell")
    np.testing.assert_allclose(r.sim.model.mat_rgba[mat], [1, 0, 0, 1])
    assert "rhex.xml changed" in messages[-1] and "reloaded" in messages[-1]
    assert not r.poll()  # and only once


def test_a_broken_edit_keeps_the_last_good_model_and_a_fix_resumes(assets):
    messages: list[str] = []
    r = reloader_for(assets / "scene.xml", messages)
    good = r.sim
    robot = assets / "rhex.xml"
    text = robot.read_text()
    lines = text.splitlines()
    at = next(i for i, line in enumerate(lines) if '<geom name="shell"' in line)
    lines[at] = lines[at].replace("<geom ", '<geom typo="1" ')
    save(robot, "\n".join(lines) + "\n")

    assert not r.poll()
    assert r.sim is good and r.generation == 1
    # the compiler's line: the file, the line, what is wrong
    assert "rhex.xml" in r.error and f"line {at + 1}" in r.error and "typo" in r.error
    assert "keeping the last good model" in messages[-1]
    good.advance(100)  # the last good model still runs
    assert good.time > 0.09
    assert not r.poll()  # the same broken file is not retried until it is saved again

    save(robot, text)
    assert r.poll()
    assert r.sim is not good and r.error is None and "(fixed)" in messages[-1]


def test_a_model_that_is_not_the_robot_is_reported_not_raised(assets):
    messages: list[str] = []
    r = reloader_for(assets / "scene.xml", messages)
    robot = assets / "rhex.xml"
    save(robot, robot.read_text().replace('name="hip_fl" class="hip"', 'name="hip_xx" class="hip"'))
    assert not r.poll()
    assert "hip_fl" in r.error  # RobotIndex's one line, not a traceback


def test_a_broken_mission_file_keeps_the_model(tmp_path):
    toml = tmp_path / "ground.toml"
    toml.write_text((MISSIONS_DIR / "ground.toml").read_text().replace(
        '"../assets/scene.xml"', f'"{(ASSETS_DIR / "scene.xml").as_posix()}"'))
    messages: list[str] = []
    r = Reloader(Source.parse(str(toml)), on_message=messages.append, settle_s=0.0)
    good = r.sim
    save(toml, toml.read_text().replace("period_s = 0.25", "period_s = -1"))
    assert not r.poll() and r.sim is good
    assert "period_s" in r.error
    save(toml, toml.read_text().replace("period_s = -1", "period_s = 0.3"))
    assert r.poll() and r.sim.controllers[0].clock.period_s == 0.3


def test_callbacks_are_for_the_new_model_only(assets):
    """After a reload the new ForceModel is the one installed while stepping; the old one is
    never called again, and nothing stays installed between steps."""
    r = reloader_for(assets / "scene.xml", [])
    old = r.sim
    calls = {"old": 0, "new": 0}

    def counting(forces, name):
        original = type(forces).__call__

        class Counting(type(forces)):
            def __call__(self, m, d):
                calls[name] += 1
                return original(self, m, d)

        forces.__class__ = Counting

    counting(old.forces, "old")
    old.advance(50)
    assert calls["old"] >= 50
    robot = assets / "rhex.xml"
    save(robot, robot.read_text().replace('mass="3.15"', 'mass="3.5"'))
    assert r.poll()
    new = r.sim
    assert new.forces is not old.forces and new.forces.model is new.model
    counting(new.forces, "new")
    seen = []

    class Spy:
        def next_event(self, step):
            return step if step < 3 else None

        def update(self, sim, step):
            seen.append(mujoco.get_mjcb_passive())

    new.controllers.append(Spy())
    calls["old"] = 0
    new.advance(100)
    assert calls == {"old": 0, "new": calls["new"]} and calls["new"] >= 100
    assert seen and all(cb is new.forces for cb in seen)
    assert mujoco.get_mjcb_passive() is None  # restored between chunks
    # the old model, if anybody stepped it, gets none of the new model's forces
    mujoco.mj_step(old.model, old.data)
    assert calls["old"] == 0


def test_startup_errors_are_one_line(tmp_path):
    with pytest.raises(RhexError, match="no such XML"):
        Source.parse(str(tmp_path / "missing.xml"))
    with pytest.raises(RhexError, match="unknown mission 'nowhere'"):
        Source.parse("nowhere")
    bad = tmp_path / "bad.xml"
    bad.write_text("<mujoco><worldbody><geom type='sphere' size='-1' oops='2'/></worldbody></mujoco>")
    with pytest.raises(RhexError, match=r"bad.xml line 1"):
        Reloader(Source(xml=bad), on_message=lambda _: None)


def test_session_thrust_override_pause_reset_and_phases(assets):
    """The viewer's controls, headless: thrust full/off beats the controllers, pause stops
    the clock, reset restarts, next_phase reaches controllers that have it."""
    now = [0.0]
    messages: list[str] = []
    s = Session(reloader_for(assets / "scene.xml", messages), clock=lambda: now[0],
                on_message=messages.append)
    sim = s.sim
    assert len(sim.forces.throttle) == 1  # the bare XML gets the selected EDF pair

    class Pilot:  # stands in for a mission's pilot: sets the throttle at its events
        phase = "walk"

        def __init__(self):
            self.asked = 0
            self._next = 0

        def next_event(self, step):
            return self._next

        def update(self, sim, step):
            self._next = step + 10
            return Command(throttle=0.3)

        def next_phase(self):
            self.asked += 1
            self.phase = "fly"

    pilot = Pilot()
    sim.controllers.append(pilot)
    s._sim = None
    s._adopt()  # guard the new controller as a reload would

    now[0] += 0.05
    assert s.tick() == 50
    assert sim.forces.throttle[0] == pytest.approx(0.3)
    s.set_thrust("full")
    now[0] += 0.05
    s.tick()
    assert sim.forces.throttle[0] == 1.0 and sim.forces.thrust_n == pytest.approx(5.88 * 9.81)
    s.set_thrust("off")
    now[0] += 0.05
    s.tick()
    assert sim.forces.throttle[0] == 0.0 and sim.forces.thrust_n == 0.0
    s.set_thrust("pilot")
    assert sim.forces.throttle[0] == pytest.approx(0.3)  # what the pilot last asked for

    s.next_phase()
    assert pilot.asked == 1 and "phase: fly" in messages[-1]

    s.toggle_pause()
    t = sim.time
    now[0] += 1.0
    assert s.tick() == 0 and sim.time == t
    s.toggle_pause()
    now[0] += 5.0  # a stall: at most max_lag_s of simulated time is made up
    assert s.tick() == round(s.max_lag_s / sim.dt)

    s.set_thrust("off")
    s.reset()
    assert s.sim is not sim and s.sim.step == 0
    assert s.sim.throttle_override == 0.0  # the override carries over to the rebuilt simulation


def test_session_without_thrusters_says_so():
    messages: list[str] = []
    s = Session(Reloader(Source.parse("ground"), on_message=messages.append),
                on_message=messages.append)
    s.set_thrust("full")
    assert s.thrust == "pilot" and "no thrusters" in messages[-1]
    s.next_phase()
    assert "no controller here has phases" in messages[-1]


SHIPPED_XML = sorted([*ASSETS_DIR.rglob("*.xml"), *MISSIONS_DIR.rglob("*.xml")])


@pytest.mark.parametrize("path", SHIPPED_XML, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_shipped_xml_compiles_with_plain_mujoco(path):
    """What `python -m mujoco.viewer --mjcf FILE` and MuJoCo Studio do: no generation at run
    time may be needed to open our files. A fragment meant only for <include> is skipped."""
    text = path.read_text()
    if "<mujoco" not in text:
        pytest.skip("an <include> fragment, not a model")
    model = mujoco.MjModel.from_xml_path(str(path))  # mujoco.viewer's loader
    studio = mujoco.MjSpec.from_file(str(path)).compile()  # MuJoCo Studio's (studio.parser)
    assert (studio.nbody, studio.ngeom, studio.nu) == (model.nbody, model.ngeom, model.nu)
    data = mujoco.MjData(model)
    mujoco.mj_step(model, data, nstep=10)
    assert np.isfinite(data.qpos).all()
    for dep in xml_files(path):
        assert dep.is_file()


def test_view_command_line(capsys):
    """--help lists the keys; a bad target is one line and exit status 2, before any viewer."""
    from rhex_mj.errors import run_cli
    from rhex_mj.live.viewer import KEYS
    from rhex_mj.view import main

    with pytest.raises(SystemExit) as exit_info:
        main(["--help"])
    assert exit_info.value.code == 0
    text = capsys.readouterr().out
    for key, _ in KEYS:
        assert key in text
    assert "pause" in text and "thrust" in text and "phase" in text

    assert run_cli(main, ["nowhere"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unknown mission 'nowhere'" in err
    with pytest.raises(SystemExit) as exit_info:
        main(["ground", "--port", "70000"])
    assert exit_info.value.code == 2


@pytest.fixture
def checkout(tmp_path):
    """A copy of assets/ and missions/ side by side, as in the checkout (missions include
    ../assets/rhex.xml)."""
    shutil.copytree(ASSETS_DIR, tmp_path / "assets")
    shutil.copytree(MISSIONS_DIR, tmp_path / "missions")
    return tmp_path


@pytest.mark.parametrize("mission", ["ground", "wall", "pond"])
@pytest.mark.parametrize("edit, words", [
    ('<geom material="no_such_material" ', "material 'no_such_material' not found"),  # compile
    ('<geom typo="1" ', "unrecognized attribute: 'typo'"),                          # schema
])
def test_a_broken_robot_in_a_mission_world_names_the_robots_file_and_line(checkout, mission,
                                                                           edit, words):
    """A typo in assets/rhex.xml while a mission world is shown: the reload error names
    rhex.xml and the typo's line, not the world's file at line 0."""
    messages: list[str] = []
    reloader = Reloader(Source(mission=str(checkout / "missions" / f"{mission}.toml")),
                        on_message=messages.append, settle_s=0.0)
    robot = checkout / "assets" / "rhex.xml"
    assert robot.resolve() in reloader.files
    lines = robot.read_text().splitlines()
    at = next(i for i, line in enumerate(lines) if 'name="shell_collision"' in line)
    lines[at] = lines[at].replace("<geom ", edit, 1)
    save(robot, "\n".join(lines) + "\n")
    assert not reloader.poll()
    error = reloader.error
    assert error.startswith(str(Path(os.path.relpath(robot)))) or error.startswith(str(robot)), error
    assert f"rhex.xml line {at + 1}:" in error and words in error
    assert "line 0" not in error and f"{mission}.xml" not in error
    assert "keeping the last good model" in messages[-1]


def test_locating_an_element_leaves_other_messages_alone(tmp_path):
    from rhex_mj.live.reload import locate_element

    xml = tmp_path / "a.xml"
    xml.write_text('<mujoco>\n  <worldbody>\n    <geom name="ball" size="1"/>\n')
    unplaced = "w.xml: Error: mesh 'm' not found in geom 0 Element name 'ball', id 0, line 0"
    assert locate_element(unplaced, [xml]).endswith("a.xml line 3: mesh 'm' not found in geom 0"
                                                    " (element 'ball')")
    assert locate_element("w.xml line 7: something else", [xml]) == "w.xml line 7: something else"
    assert locate_element(unplaced.replace("'ball'", "'nowhere'"), [xml]) == unplaced.replace(
        "'ball'", "'nowhere'")


def test_set_overrides_survive_a_reload(checkout):
    """``view --set`` values are part of the source: every rebuild applies them again."""
    from rhex_mj.missions.spec import parse_set

    source = Source(mission=str(checkout / "missions" / "ground.toml"),
                    overrides=(parse_set("gait.period_s=0.5"),))
    reloader = Reloader(source, on_message=lambda _: None, settle_s=0.0)
    assert reloader.sim.controllers[0].clock.period_s == 0.5
    toml = checkout / "missions" / "ground.toml"
    save(toml, toml.read_text() + "\n# saved\n")
    assert reloader.poll()
    assert reloader.generation == 2 and reloader.sim.controllers[0].clock.period_s == 0.5


@pytest.mark.parametrize("argv, words", [
    (["ground", "--set", "gait.perod_s=0.3"], "did you mean gait.period_s?"),
    (["ground", "--set", "gait.period_s=-1"], "--set: gait.period_s must be > 0"),
    (["ground", "--set", "gait.period_s"], "expected KEY=VALUE"),
    (["assets/rhex.xml", "--set", "gait.period_s=1"], "--set changes a mission's values"),
])
def test_view_set_is_checked_before_any_viewer(capsys, monkeypatch, argv, words):
    from rhex_mj import view
    from rhex_mj.errors import run_cli

    def no_viewer(*args, **kwargs):
        raise AssertionError("a viewer started")

    monkeypatch.chdir(ROOT)
    monkeypatch.setattr(view, "run_web", no_viewer)
    monkeypatch.setattr(view, "run_desktop", no_viewer)
    assert run_cli(view.main, argv) == 2
    err = capsys.readouterr().err.strip()
    assert words in err and len(err.splitlines()) == 1, err
