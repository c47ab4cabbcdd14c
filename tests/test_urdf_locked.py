"""A URDF as it ships: joints the model file does not list are locked (Pinocchio's reduced model)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import flexjoint as fj
from flexjoint.cli import main
from flexjoint.model.pinocchio_model import PinocchioModel

DATA = Path(__file__).parent / "data" / "gripper_arm"
URDF = DATA / "arm.urdf"
ARM = [f"arm_joint{i}" for i in range(1, 8)]


def reference(locked: dict[str, float]) -> tuple[pin.Model, pin.Data]:
    """Pinocchio's own reduced model: the fingers locked at ``locked`` (0 otherwise)."""
    full = pin.buildModelFromUrdf(str(URDF))
    q_ref = pin.neutral(full)
    ids = []
    for name in ("finger_joint1", "finger_joint2"):
        jid = full.getJointId(name)
        q_ref[full.joints[jid].idx_q] = locked.get(name, 0.0)
        ids.append(jid)
    reduced = pin.buildReducedModel(full, ids, q_ref)
    return reduced, reduced.createData()


def random_configurations(model: PinocchioModel, k: int = 20) -> np.ndarray:
    lo, hi = model.joint_limits()
    return np.random.default_rng(7).uniform(lo, hi, size=(k, len(lo)))


def test_extra_joints_are_locked_with_their_masses() -> None:
    rb = PinocchioModel(URDF, ARM, locked={"finger_joint1": 0.03})
    assert rb.locked == {"finger_joint1": 0.03, "finger_joint2": 0.0}
    ref, data = reference(rb.locked)
    assert [ref.names[i] for i in range(1, ref.njoints)] == ARM
    full = pin.buildModelFromUrdf(str(URDF))
    assert rb.total_mass() == pytest.approx(sum(i.mass for i in full.inertias))  # the fingers ride along
    for q in random_configurations(rb):
        np.testing.assert_allclose(rb.gravity(q), pin.computeGeneralizedGravity(ref, data, q), atol=1e-12)
        M = pin.crba(ref, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        np.testing.assert_allclose(rb.mass_matrix(q), M, atol=1e-12)
    # where the fingers sit changes the dynamics (their masses are there)
    closed = PinocchioModel(URDF, ARM)
    q = random_configurations(rb, 1)[0]
    assert not np.allclose(closed.gravity(q), rb.gravity(q), atol=1e-9, rtol=0)


def test_locking_defaults_to_the_nearest_limit() -> None:
    """A joint whose range excludes 0 is locked at its nearer limit."""
    rb = PinocchioModel(URDF, [j for j in ARM if j != "arm_joint4"] + ["finger_joint1", "finger_joint2"])
    assert rb.locked == {"arm_joint4": pytest.approx(-0.0698)}


def test_locking_errors_name_the_joint() -> None:
    with pytest.raises(fj.ValidationError, match=r"locked\.gripper: expected a joint of the URDF \(it has"):
        PinocchioModel(URDF, ARM, locked={"gripper": 0.0})
    with pytest.raises(fj.ValidationError, match=r"locked\.arm_joint2: expected a URDF joint that is not the model's"):
        PinocchioModel(URDF, ARM, locked={"arm_joint2": 0.0})
    with pytest.raises(
        fj.ValidationError,
        match=r"locked\.finger_joint1: expected a position within the joint's limits \[0, 0.04\], got 0.5",
    ):
        PinocchioModel(URDF, ARM, locked={"finger_joint1": 0.5})
    with pytest.raises(fj.ModelFileError, match=r"the model's joints \['arm_joint8'\] are not in the URDF"):
        PinocchioModel(URDF, [*ARM, "arm_joint8"])


def test_the_model_file_and_show(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    robot = fj.load_model(DATA / "arm.yaml")
    assert robot.rigid_body.locked == {"finger_joint1": 0.02, "finger_joint2": 0.0}  # type: ignore[attr-defined]
    assert main(["show", str(DATA / "arm.yaml")]) == 0
    out = capsys.readouterr().out
    assert "locked URDF joint finger_joint1 at 0.02" in out and "locked URDF joint finger_joint2 at 0" in out
    assert "home (operating point): [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785] rad" in out
    # saved and loaded again: the same robot, locks and home included
    path = tmp_path / "copy.yaml"
    fj.save_model(robot, path)
    assert fj.load_model(path) == robot
    text = (DATA / "arm.yaml").read_text().replace("locked: {finger_joint1: 0.02}", "locked: {finger_joint1: 1.0}")
    bad = tmp_path / "bad.yaml"
    bad.write_text(text)
    (tmp_path / "arm.urdf").write_text(URDF.read_text())
    assert main(["show", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "rigid_body.locked.finger_joint1: expected a position within the joint's limits [0, 0.04], got 1" in err
