"""A URDF's effort and velocity limits: read per joint as the URDF writes them, the effort the motors' default
torque limit (a model file's own limit wins), and said so in the model's summary.

The URDF's numbers are read here independently of Pinocchio, with :mod:`xml.etree`.
"""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

import flexjoint as fj
from cli_runner import Cli
from flexjoint.model.limits import effort_torque_limit, torque_limit_origin

DATA = Path(__file__).resolve().parent / "data"
WIDE = DATA / "wide_arm" / "arm.yaml"
URDFS = [DATA / "wide_arm" / "arm.urdf", DATA / "iiwa" / "model.urdf", DATA / "gripper_arm" / "arm.urdf"]


def urdf_limits(path: Path, joints: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray]:
    """``(effort, velocity)`` of ``joints`` as the URDF's ``<limit>`` elements write them, ``inf`` where absent or 0."""
    found = {j.get("name"): j.find("limit") for j in ET.parse(path).getroot().iter("joint")}

    def read(attr: str) -> np.ndarray:
        values = [float(found[j].get(attr, "0")) if found[j] is not None else 0.0 for j in joints]  # type: ignore[union-attr]
        return np.array([v if v > 0.0 else np.inf for v in values])

    return read("effort"), read("velocity")


def variant(tmp_path: Path, **edits: str) -> Path:
    """The wide arm's model with its URDF edited (``old=new`` text replacements, ``_`` for a space)."""
    text = (DATA / "wide_arm" / "arm.urdf").read_text(encoding="utf-8")
    for old, new in edits.items():
        text = text.replace(old.replace("_", " ").replace("~", '"'), new.replace("~", '"'))
    (tmp_path / "arm.urdf").write_text(text, encoding="utf-8")
    model = tmp_path / "arm.yaml"
    model.write_text(WIDE.read_text(encoding="utf-8"), encoding="utf-8")
    return model


@pytest.mark.parametrize("urdf", URDFS, ids=[p.parent.name for p in URDFS])
def test_effort_and_velocity_limits_are_the_urdf_s(urdf: Path) -> None:
    model = next(urdf.parent.glob("*.yaml"))
    robot = fj.load_model(model)
    effort, velocity = urdf_limits(urdf, robot.joints)
    np.testing.assert_array_equal(robot.rigid_body.effort_limits(), effort)
    np.testing.assert_array_equal(robot.rigid_body.velocity_limits(), velocity)
    assert robot.rigid_body.effort_limits().shape == (robot.n,)


def test_the_limits_follow_the_model_s_joint_order(tmp_path: Path) -> None:
    """The model file lists the joints in another order than the URDF: each joint keeps its own limits."""
    text = WIDE.read_text(encoding="utf-8").replace("joints: [pan, lift, elbow]", "joints: [elbow, pan, lift]")
    (tmp_path / "arm.urdf").write_text((DATA / "wide_arm" / "arm.urdf").read_text(encoding="utf-8"), encoding="utf-8")
    (tmp_path / "arm.yaml").write_text(text, encoding="utf-8")
    robot = fj.load_model(tmp_path / "arm.yaml")
    assert robot.joints == ("elbow", "pan", "lift")
    np.testing.assert_array_equal(robot.rigid_body.effort_limits(), [28.0, 150.0, 150.0])
    np.testing.assert_array_equal(robot.rigid_body.velocity_limits(), [3.2, 3.15, 3.15])
    np.testing.assert_array_equal(robot.motors.torque_limit, [28.0, 150.0, 150.0])  # type: ignore[arg-type]


def test_a_rigid_body_without_limits_has_none(testbed: fj.FlexibleJointRobot) -> None:
    assert np.all(np.isinf(testbed.rigid_body.effort_limits()))
    assert np.all(np.isinf(testbed.rigid_body.velocity_limits()))
    assert effort_torque_limit(testbed.joints, testbed.groups, testbed.rigid_body) == (
        None, "the rigid body gives no effort limits"
    )  # fmt: skip


def test_without_a_torque_limit_in_the_file_the_urdf_effort_is_the_limit() -> None:
    robot = fj.load_model(WIDE)
    effort, _ = urdf_limits(DATA / "wide_arm" / "arm.urdf", robot.joints)
    np.testing.assert_array_equal(robot.motors.torque_limit, effort)  # type: ignore[arg-type]
    assert torque_limit_origin(robot) == ("urdf effort", "the URDF's <limit effort>")


def test_the_file_s_torque_limit_wins(tmp_path: Path) -> None:
    model = variant(tmp_path)
    model.write_text(model.read_text(encoding="utf-8").replace(
        "  inertia: [0.4, 0.4, 0.1]", "  inertia: [0.4, 0.4, 0.1]\n  torque_limit: [90.0, 90.0, 20.0]"
    ), encoding="utf-8")  # fmt: skip
    robot = fj.load_model(model)
    np.testing.assert_array_equal(robot.motors.torque_limit, [90.0, 90.0, 20.0])  # type: ignore[arg-type]
    assert torque_limit_origin(robot) == ("model", "the model's motors.torque_limit")
    # the built-in URDF robots keep their files' limits: their URDFs' efforts are other numbers
    iiwa = fj.load_model(DATA / "iiwa" / "iiwa.yaml")
    np.testing.assert_array_equal(iiwa.motors.torque_limit, [176.0, 176.0, 110.0, 110.0, 12.0, 12.0, 12.0])  # type: ignore[arg-type]


@pytest.mark.parametrize("effort", ["0", "1e9"])
def test_a_joint_without_effort_leaves_the_robot_unlimited(tmp_path: Path, effort: str) -> None:
    """All joints' efforts or none: a limit on some motors only would leave the others unlimited unsaid."""
    robot = fj.load_model(variant(tmp_path, **{"effort=~28~": f'effort="{effort}"'}))
    assert robot.motors.torque_limit is None
    source, why = torque_limit_origin(robot)
    assert source is None
    assert why == (
        "the URDF gives no effort for joint(s) ['elbow'] (none, zero or above 1e+06 N m), and the limit is taken for "
        "all joints or none"
    )
    if effort == "0":  # a zero is the URDF's "unknown"
        assert robot.rigid_body.effort_limits()[2] == np.inf
    else:
        assert robot.rigid_body.effort_limits()[2] == 1e9


def test_a_coupled_group_takes_no_effort(tmp_path: Path) -> None:
    """A differential pair's motors share both joints' torques: the URDF's effort is no motor's limit."""
    model = variant(tmp_path)
    text = model.read_text(encoding="utf-8").replace(
        "  - {joints: [lift], stiffness: 8000.0, damping: 8.0}\n  - {joints: [elbow], stiffness: 3000.0, damping: 3.0}",
        "  - {joints: [lift, elbow], coupling: differential, stiffness: [[8000.0, 0.0], [0.0, 3000.0]],"
        " damping: [[8.0, 0.0], [0.0, 3.0]]}",
    )
    model.write_text(text, encoding="utf-8")
    robot = fj.load_model(model)
    assert robot.motors.torque_limit is None
    assert torque_limit_origin(robot) == (
        None, "joint group ['lift', 'elbow'] is coupled: a motor's torque is not one joint's effort"
    )  # fmt: skip


def test_a_saved_robot_keeps_its_limit(tmp_path: Path) -> None:
    robot = fj.load_model(WIDE)
    path = fj.save_model(robot, tmp_path / "copy" / "arm.yaml")
    again = fj.load_model(path)
    assert again == robot
    np.testing.assert_array_equal(again.motors.torque_limit, robot.motors.torque_limit)  # type: ignore[arg-type]


def test_show_says_where_the_torque_limit_comes_from(cli: Cli, tmp_path: Path) -> None:
    code, out, err = cli("show", str(WIDE))
    assert code == 0 and err == ""
    assert "  torque limit [N m] (the URDF's <limit effort>)\n            150         150          28\n" in out
    assert "velocity limits [rad/s]: 3.15, 3.15, 3.2 (the scenarios' default moves keep within 50 % of them)\n" in out
    code, out, _ = cli("show", str(WIDE), "--json")
    motor, link = json.loads(out)["motor"], json.loads(out)["link"]
    assert code == 0 and motor["torque_limit_Nm"] == [150.0, 150.0, 28.0]
    assert motor["torque_limit_source"] == "urdf effort"
    assert link["velocity_limit_rad_per_s"] == [3.15, 3.15, 3.2]
    # a joint without effort: no limit, and why
    code, out, _ = cli("show", str(variant(tmp_path, **{"effort=~28~": 'effort="0"'})))
    assert code == 0
    assert "  no torque limit: the model file gives none and the URDF gives no effort for joint(s) ['elbow']" in out
    # the test-bed has no URDF: nothing about limits it does not have
    code, out, _ = cli("show", "testbed-45")
    assert "velocity limits" not in out and "no torque limit" not in out
    assert json.loads(cli("show", "testbed-45", "--json").out)["link"]["velocity_limit_rad_per_s"] is None
