"""The robot as a MuJoCo Menagerie model: the folder, the model test, strict XML.

Menagerie (google-deepmind/mujoco_menagerie) checks two things of every model folder, and we
run the same checks on ``assets/`` so the folder could be dropped into it as it is:

- its directory test: a ``README.md`` (the model card), a ``LICENSE`` (that exact name), a
  ``CHANGELOG.md`` and at least one ``scene*.xml``;
- its model test: every scene compiled by plain MuJoCo and stepped for 1 s of simulated time with
  pseudo-random controls from a Halton sequence spread over each actuator's ``ctrlrange``,
  failing on any of MuJoCo's warning counters. We step the missions' worlds the same way, since
  they are shipped scenes too. (Menagerie takes base j + 2 for actuator j; we take the j-th prime,
  which is what makes the dimensions of a Halton sequence independent.)

Every shipped XML must also be strict XML: MuJoCo's own reader accepts a comment holding ``--``,
but the standard library's parser and dm_control's PyMJCF (``mjcf.from_path``, the way people
attach a Menagerie robot to their arenas) reject it. PyMJCF must also resolve the worlds'
``<include file="../assets/rhex.xml"/>`` and the robot's mesh: its compiled model is compared with
MuJoCo's own compile of the same file.
"""

from __future__ import annotations

import re
import tomllib
import xml.etree.ElementTree as ElementTree
from pathlib import Path

import mujoco
import numpy as np
import pytest

from rhex_mj.paths import ASSETS_DIR, MISSIONS_DIR

SCENES = sorted(ASSETS_DIR.glob("scene*.xml"))
WORLDS = sorted(MISSIONS_DIR.glob("*.xml"))
SHIPPED_XMLS = sorted([*ASSETS_DIR.glob("*.xml"), *MISSIONS_DIR.glob("*.xml")])
SIM_SECONDS = 1.0  # Menagerie's _MAX_SIM_TIME: 1000 steps at our 1 ms


def _short(path: Path) -> str:
    return f"{path.parent.name}/{path.name}"


def test_there_are_shipped_xmls_to_check():
    assert {"assets/rhex.xml", "assets/scene.xml", "missions/pond.xml", "missions/wall.xml"} <= {
        _short(p) for p in SHIPPED_XMLS}


# ---------------------------------------------------------------- the directory test

def test_assets_has_what_menageries_directory_test_asks():
    missing = [name for name in ("README.md", "LICENSE", "CHANGELOG.md") if not (ASSETS_DIR / name).is_file()]
    assert not missing, f"assets/ lacks {missing} (Menagerie's model_dir_test)"
    assert SCENES, "assets/ has no scene*.xml (Menagerie's model_dir_test)"


def test_license_is_the_projects_apache_2():
    pyproject = tomllib.loads((ASSETS_DIR.parent / "pyproject.toml").read_text(encoding="utf-8"))
    assert pyproject["project"]["license"]["text"] == "Apache-2.0"
    text = (ASSETS_DIR / "LICENSE").read_text(encoding="utf-8")
    assert "Apache License" in text and "Version 2.0, January 2004" in text
    # the full text, not a pointer to it: all nine sections and the appendix
    for section in range(1, 10):
        assert re.search(rf"^\s*{section}\. \w", text, re.MULTILINE), f"LICENSE lacks section {section}"
    assert "APPENDIX: How to apply the Apache License" in text


def test_model_card_lists_every_joint_actuator_and_sensor_of_the_model():
    card = (ASSETS_DIR / "README.md").read_text(encoding="utf-8")
    model = mujoco.MjModel.from_xml_path(str(ASSETS_DIR / "rhex.xml"))
    named = {
        "joint": [model.joint(i).name for i in range(model.njnt)],
        "actuator": [model.actuator(i).name for i in range(model.nu)],
        "sensor": [model.sensor(i).name for i in range(model.nsensor)],
        "site": [model.site(i).name for i in range(model.nsite)],
        "camera": [model.camera(i).name for i in range(model.ncam)],
        "keyframe": [model.key(i).name for i in range(model.nkey)],
    }
    absent = {kind: [n for n in names if f"`{n}`" not in card] for kind, names in named.items()}
    absent = {kind: names for kind, names in absent.items() if names}
    assert not absent, f"assets/README.md does not name (in backticks) {absent}"


def test_model_card_links_point_at_files_that_exist():
    card = (ASSETS_DIR / "README.md").read_text(encoding="utf-8")
    links = re.findall(r"\]\(([^)#\s]+)\)", card)
    local = [link for link in links if "://" not in link]
    assert any(link.endswith(".png") for link in local), "the model card has no picture"
    broken = [link for link in local if not (ASSETS_DIR / link).exists()]
    assert not broken, f"assets/README.md links to missing files: {broken}"


# ---------------------------------------------------------------- the model test

def halton(index: int, base: int) -> float:
    """The radical inverse of ``index`` in ``base``: its digits mirrored behind the point."""
    value, digit_weight = 0.0, 1.0 / base
    while index > 0:
        index, digit = divmod(index, base)
        value += digit * digit_weight
        digit_weight /= base
    return value


def first_primes(count: int) -> list[int]:
    primes: list[int] = []
    candidate = 2
    while len(primes) < count:
        if all(candidate % p for p in primes if p * p <= candidate):
            primes.append(candidate)
        candidate += 1
    return primes


def test_halton_is_the_radical_inverse():
    # 1, 2, 3, 4 in base 2: 0.1, 0.01, 0.11, 0.001 (binary); 5 in base 3 is 12, mirrored 0.21
    assert [halton(i, 2) for i in range(5)] == [0.0, 0.5, 0.25, 0.75, 0.125]
    assert halton(5, 3) == pytest.approx(2 / 3 + 1 / 9)
    assert first_primes(6) == [2, 3, 5, 7, 11, 13]
    for base in (2, 3, 5, 7, 11):  # and MuJoCo's own mju_Halton agrees
        for index in (0, 1, 7, 100, 999):
            assert halton(index, base) == pytest.approx(mujoco.mju_Halton(index, base), abs=1e-15)


def halton_controls(model: mujoco.MjModel, step: int, bases: list[int]) -> np.ndarray:
    """Menagerie's control noise: each actuator anywhere in its ctrlrange (or [-1, 1] if none)."""
    limited = model.actuator_ctrllimited.astype(bool)
    low = np.where(limited, model.actuator_ctrlrange[:, 0], -1.0)
    high = np.where(limited, model.actuator_ctrlrange[:, 1], 1.0)
    unit = np.array([halton(step, base) for base in bases])
    return low + (high - low) * unit


def warnings_raised(data: mujoco.MjData) -> dict[str, int]:
    return {mujoco.mjtWarning(i).name: int(count) for i, count in enumerate(data.warning.number) if count}


def step_as_menagerie_does(model: mujoco.MjModel, data: mujoco.MjData) -> None:
    bases = first_primes(model.nu)
    step = 0
    while data.time < SIM_SECONDS:
        data.ctrl[:] = halton_controls(model, step, bases)
        mujoco.mj_step(model, data)
        step += 1


@pytest.mark.parametrize("path", [*SCENES, *WORLDS], ids=_short)
def test_compiles_and_steps_with_halton_controls_without_warnings(path: Path):
    model = mujoco.MjModel.from_xml_path(str(path))  # plain MuJoCo: no rhex_mj forces
    data = mujoco.MjData(model)
    assert model.nu == 12
    step_as_menagerie_does(model, data)
    assert data.time >= SIM_SECONDS
    assert not warnings_raised(data), f"{_short(path)}: MuJoCo warnings {warnings_raised(data)}"
    assert np.isfinite(data.qpos).all() and np.isfinite(data.qvel).all()


def test_halton_controls_cover_the_ctrlrange():
    model = mujoco.MjModel.from_xml_path(str(ASSETS_DIR / "scene.xml"))
    bases = first_primes(model.nu)
    controls = np.array([halton_controls(model, step, bases) for step in range(1000)])
    low, high = model.actuator_ctrlrange[:, 0], model.actuator_ctrlrange[:, 1]
    assert (controls >= low).all() and (controls <= high).all()
    # 1000 Halton points fill each range to within a few of its largest base's digits
    span = (controls.max(axis=0) - controls.min(axis=0)) / (high - low)
    assert (span > 0.95).all(), span
    # the dimensions are not copies of each other (Menagerie's j + 2 makes base 4 follow base 2)
    correlation = np.corrcoef(controls.T)[np.triu_indices(model.nu, 1)]
    assert np.abs(correlation).max() < 0.2


def test_the_warning_check_sees_a_warning():
    model = mujoco.MjModel.from_xml_path(str(ASSETS_DIR / "scene.xml"))
    data = mujoco.MjData(model)
    data.qvel[0] = np.nan  # MuJoCo counts it as a bad qvel and resets the state
    printed: list[str] = []
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(printed.append)  # not into MUJOCO_LOG.TXT in the checkout
    try:
        mujoco.mj_step(model, data)
    finally:
        mujoco.set_mju_user_warning(previous)
    assert "mjWARN_BADQVEL" in warnings_raised(data)
    assert any("QVEL" in message for message in printed)


# ---------------------------------------------------------------- strict XML

@pytest.mark.parametrize("path", SHIPPED_XMLS, ids=_short)
def test_parses_as_strict_xml(path: Path):
    try:
        root = ElementTree.parse(path).getroot()
    except ElementTree.ParseError as error:
        pytest.fail(f"{_short(path)} is not strict XML: {error} (a comment may not hold '--')")
    assert root.tag == "mujoco"


def _compare_to_mujocos_compile(path: Path, physics_model) -> None:
    reference = mujoco.MjModel.from_xml_path(str(path))
    for size in ("nq", "nv", "nu", "nbody", "ngeom", "nmesh", "nsensor", "nsite", "nkey"):
        assert getattr(physics_model, size) == getattr(reference, size), f"{_short(path)}: {size}"
    np.testing.assert_allclose(physics_model.body_mass, reference.body_mass)
    np.testing.assert_allclose(physics_model.body_inertia, reference.body_inertia)
    np.testing.assert_allclose(physics_model.geom_size, reference.geom_size)
    np.testing.assert_allclose(physics_model.mesh_vert, reference.mesh_vert)  # the C-leg's STL was found
    np.testing.assert_allclose(physics_model.actuator_gainprm, reference.actuator_gainprm)


@pytest.mark.parametrize("path", SHIPPED_XMLS, ids=_short)
def test_loads_with_dm_control_pymjcf(path: Path):
    try:
        from dm_control import mjcf
    except ImportError:
        pytest.fail("dm_control is a test dependency (dev extra: dm_control>=1.0.52); "
                    "install it with pip install -e '.[dev]'")
    model = mjcf.from_path(str(path))  # a strict XML reader, and its own <include> resolution
    assert model.find("body", "torso") is not None, f"{_short(path)}: the robot was not included"
    physics = mjcf.Physics.from_mjcf_model(model)
    _compare_to_mujocos_compile(path, physics.model)
