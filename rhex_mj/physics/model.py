"""Load and compile the robot's XML, with errors a user can act on, and find its parts by name.

Every loader in the project goes through here, so a broken file is reported the same way
everywhere: ``assets/rhex.xml line 42: unrecognized attribute 'typo' (element geom)``.
"""

from __future__ import annotations

import copy
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from rhex_mj.errors import ModelError

LEGS = ("fl", "fr", "ml", "mr", "rl", "rr")
"""Leg names: front/middle/rear, left/right. Tripod A is fl, mr, rl; tripod B is fr, ml, rr."""

ROOT_JOINTS = ("root_x", "root_z", "root_pitch", "root_yaw")

_LINE = re.compile(r"Element '([^']*)', line (\d+)")


def _one_line(path: Path, message: str) -> str:
    """Turn MuJoCo's multi-line compiler message into 'FILE line N: what (element E)'."""
    text = " ".join(message.replace("XML Error:", "").split())
    match = _LINE.search(text)
    if match:
        what = _LINE.sub("", text).strip(" ,.")
        return f"{path} line {match.group(2)}: {what} (element {match.group(1)})"
    return f"{path}: {text}"


def _check_exists(path: Path) -> Path:
    path = Path(path)
    if not path.is_file():
        raise ModelError(f"{path}: no such XML file")
    return path


def load_model(path: str | Path) -> mujoco.MjModel:
    """Compile an MJCF file; a missing or broken file raises ``ModelError`` naming file and line."""
    path = _check_exists(Path(path))
    if _MODEL_CACHE is not None:
        return cached_model(("file", str(path.resolve()), path.stat().st_mtime_ns),
                            lambda: _compile_file(path))
    return _compile_file(path)


def _compile_file(path: Path) -> mujoco.MjModel:
    try:
        return mujoco.MjModel.from_xml_path(str(path))
    except ValueError as exc:
        raise ModelError(_locate(path, str(exc))) from None


def included_files(path: Path) -> list[Path]:
    """Every file ``path`` pulls in through ``<include>``, depth first (well-formed files only)."""
    found: list[Path] = []
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError):
        return found
    for node in root.iter("include"):
        child = (path.parent / node.get("file", "")).resolve()
        if child.is_file() and child not in found:
            found += [child, *included_files(child)]
    return found


def _locate(path: Path, message: str) -> str:
    """MuJoCo reports an error inside an included file at the ``<include>`` line of the top
    file; find the file that is really broken, and its line."""
    if "parse error" in message:
        for part in [path, *included_files(path)]:
            try:
                ET.parse(part)
            except ET.ParseError as exc:
                what = str(exc).split(":")[0]
                return f"{part} line {exc.position[0]}: XML is not well-formed ({what})"
    for part in reversed(included_files(path)):
        try:
            mujoco.MjSpec.from_file(str(part))  # the schema check, on that file alone
        except ValueError as exc:
            return _one_line(part, str(exc))
    return _one_line(path, message)


_MODEL_CACHE: dict | None = None
"""Compiled models by key, in this process; None (the default) means every load compiles."""


def set_model_cache(enabled: bool) -> None:
    """Turn this process's model cache on or off (sweep workers turn it on: one compile per design)."""
    global _MODEL_CACHE
    _MODEL_CACHE = {} if enabled else None


def model_cache_on() -> bool:
    """Whether ``cached_model`` keeps models (``set_model_cache``): a caller can skip making a key."""
    return _MODEL_CACHE is not None


def cached_model(key, build) -> mujoco.MjModel:
    """``build()`` once per hashable ``key`` while the cache is on; each caller gets its own copy.

    A copy (``mj_copyModel``, about a millisecond) so that a run that edits its model cannot
    leak into the next one. With the cache off this is just ``build()``.
    """
    if _MODEL_CACHE is None:
        return build()
    if key not in _MODEL_CACHE:
        _MODEL_CACHE[key] = build()
    return copy.copy(_MODEL_CACHE[key])


def load_spec(path: str | Path) -> mujoco.MjSpec:
    """Parse an MJCF file into an editable ``MjSpec`` (same errors as ``load_model``)."""
    path = _check_exists(Path(path))
    try:
        return mujoco.MjSpec.from_file(str(path))
    except ValueError as exc:
        raise ModelError(_locate(path, str(exc))) from None


def compile_spec(spec: mujoco.MjSpec, label: str = "model") -> mujoco.MjModel:
    """Compile an edited spec; a compiler complaint becomes a ``ModelError``."""
    try:
        return spec.compile()
    except ValueError as exc:
        raise ModelError(_one_line(Path(label), str(exc))) from None


@dataclass(frozen=True)
class RobotIndex:
    """Addresses of the robot's parts in a compiled model, looked up once by name."""

    torso: int
    qpos_x: int
    qpos_z: int
    qpos_pitch: int
    qpos_yaw: int
    dof_x: int
    dof_z: int
    dof_pitch: int
    dof_yaw: int
    hip_qpos: np.ndarray  # (6,) in LEGS order
    hip_dof: np.ndarray
    hip_pos_act: np.ndarray  # intvelocity halves of the hip servos
    hip_vel_act: np.ndarray  # velocity halves
    hip_act_state: np.ndarray  # index into data.act of each intvelocity servo
    leg_bodies: np.ndarray
    robot_geoms: np.ndarray  # every geom of the robot that can touch the world

    @classmethod
    def of(cls, m: mujoco.MjModel) -> "RobotIndex":
        def jid(name: str) -> int:
            i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
            if i < 0:
                raise ModelError(f"the model has no joint named {name!r} (is it the RHex robot?)")
            return i

        def aid(name: str) -> int:
            i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
            if i < 0:
                raise ModelError(f"the model has no actuator named {name!r}")
            return i

        def bid(name: str) -> int:
            i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)
            if i < 0:
                raise ModelError(f"the model has no body named {name!r}")
            return i

        root = [jid(n) for n in ROOT_JOINTS]
        hips = [jid(f"hip_{leg}") for leg in LEGS]
        pos_act = np.array([aid(f"hip_{leg}_pos") for leg in LEGS])
        torso = bid("torso")
        robot_bodies = {torso, *(bid(f"leg_{leg}") for leg in LEGS)}
        geoms = np.array([g for g in range(m.ngeom)
                          if m.geom_bodyid[g] in robot_bodies and m.geom_contype[g] != 0])
        return cls(
            torso=torso,
            qpos_x=int(m.jnt_qposadr[root[0]]), qpos_z=int(m.jnt_qposadr[root[1]]),
            qpos_pitch=int(m.jnt_qposadr[root[2]]), qpos_yaw=int(m.jnt_qposadr[root[3]]),
            dof_x=int(m.jnt_dofadr[root[0]]), dof_z=int(m.jnt_dofadr[root[1]]),
            dof_pitch=int(m.jnt_dofadr[root[2]]), dof_yaw=int(m.jnt_dofadr[root[3]]),
            hip_qpos=np.array([m.jnt_qposadr[j] for j in hips]),
            hip_dof=np.array([m.jnt_dofadr[j] for j in hips]),
            hip_pos_act=pos_act,
            hip_vel_act=np.array([aid(f"hip_{leg}_vel") for leg in LEGS]),
            hip_act_state=np.array([m.actuator_actadr[a] for a in pos_act]),
            leg_bodies=np.array([bid(f"leg_{leg}") for leg in LEGS]),
            robot_geoms=geoms,
        )


def robot_mass(m: mujoco.MjModel, index: RobotIndex | None = None) -> float:
    """Total mass of the robot (the torso's subtree), kg."""
    index = index or RobotIndex.of(m)
    return float(m.body_subtreemass[index.torso])


def standing_mass_matrix(model: mujoco.MjModel) -> tuple[mujoco.MjData, np.ndarray]:
    """The robot posed at its ``stand`` keyframe (or the model's default pose if it has none),
    forward-computed, and its full joint-space mass matrix there: what the pilot's airframe
    reads its inertias from, for the planar and the 3D model alike."""
    data = mujoco.MjData(model)
    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "stand")
    if key >= 0:
        mujoco.mj_resetDataKeyframe(model, data, key)
    mujoco.mj_forward(model, data)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    return data, full
