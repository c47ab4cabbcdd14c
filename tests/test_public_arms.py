"""Two public arms of other makers in ``tests/data``: the Franka Emika Panda and the Universal Robots UR5, their
URDFs as they ship upstream with assumed transmission values. Each loads, has its maker's joint count, a home
pose inside the URDF's joint limits, the URDF's effort limits as torque limits, and finite positive natural
frequencies with the motors held; each folder carries the upstream licence and names its source."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

import flexjoint as fj
from flexjoint.model.pinocchio_model import PinocchioModel

DATA = Path(__file__).parent / "data"

#: model file, URDF, number of joints
ARMS = {
    "panda": (DATA / "panda" / "panda.yaml", DATA / "panda" / "panda.urdf", 7),
    "ur5": (DATA / "ur5" / "ur5.yaml", DATA / "ur5" / "ur5_robot.urdf", 6),
}


def _urdf_joints(urdf: Path) -> dict[str, ET.Element]:
    """The URDF's joints that move (not ``fixed``), by name (the robot's own, not a transmission's)."""
    root = ET.parse(urdf).getroot()
    return {j.get("name", ""): j for j in root.findall("joint") if j.get("type") != "fixed"}


def _limit(joint: ET.Element, attr: str) -> float:
    el = joint.find("limit")
    assert el is not None and el.get(attr) is not None, f"joint {joint.get('name')!r} has no limit {attr}"
    return float(el.get(attr, "nan"))


@pytest.mark.parametrize("arm", list(ARMS))
def test_the_arm_loads_with_its_joints(arm: str) -> None:
    model, urdf, n = ARMS[arm]
    robot = fj.load_model(model)
    assert robot.n == n and len(robot.groups) == n  # one single-joint group per joint
    moving = _urdf_joints(urdf)
    revolute = [name for name, j in moving.items() if j.get("type") == "revolute"]
    assert list(robot.joints) == revolute[:n]
    # every other moving URDF joint (the Panda's fingers) is locked, within its limits
    rigid = robot.rigid_body
    assert isinstance(rigid, PinocchioModel)
    others = [name for name in moving if name not in robot.joints]
    assert sorted(rigid.locked) == sorted(others)
    for name, v in rigid.locked.items():
        assert _limit(moving[name], "lower") <= v <= _limit(moving[name], "upper"), name


@pytest.mark.parametrize("arm", list(ARMS))
def test_home_and_torque_limits_are_the_urdfs(arm: str) -> None:
    model, urdf, _ = ARMS[arm]
    robot = fj.load_model(model)
    joints = _urdf_joints(urdf)
    assert robot.home is not None
    lower = np.array([_limit(joints[j], "lower") for j in robot.joints])
    upper = np.array([_limit(joints[j], "upper") for j in robot.joints])
    assert np.all(lower < robot.home) and np.all(robot.home < upper), (lower, robot.home, upper)
    effort = np.array([_limit(joints[j], "effort") for j in robot.joints])
    assert robot.motors.torque_limit is not None
    np.testing.assert_array_equal(robot.motors.torque_limit, effort)


@pytest.mark.parametrize("arm", list(ARMS))
def test_the_natural_frequencies_are_finite_and_positive(arm: str) -> None:
    """With the motors held (locked) and free, at home and at q = 0."""
    model, _, n = ARMS[arm]
    robot = fj.load_model(model)
    for q in (robot.home, np.zeros(robot.n)):
        modes = robot.modal_analysis(q)
        locked = np.concatenate([gm.locked_hz for gm in modes])
        free = np.concatenate([gm.free_hz for gm in modes])
        assert locked.shape == (n,) and free.shape == (n,)
        assert np.all(np.isfinite(locked)) and np.all(locked > 0.0), locked
        assert np.all(np.isfinite(free)) and np.all(free > 0.0), free


@pytest.mark.parametrize("arm", list(ARMS))
def test_the_folder_names_its_source_and_licence(arm: str) -> None:
    model, urdf, _ = ARMS[arm]
    folder = model.parent
    assert (folder / "LICENSE").is_file()
    readme = (folder / "README.md").read_text(encoding="utf-8")
    assert urdf.name in readme and "upstream" in readme and "commit" in readme
