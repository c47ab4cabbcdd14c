"""The MuJoCo model of a flexible-joint robot (flexjoint.model.mjcf): MuJoCo computes flexjoint's plant.

Properties, not golden numbers: MuJoCo's mass matrix, bias and passive forces equal
Pinocchio's ``M``, ``g``, ``C dq`` and ``K Delta + D dDelta`` at seeded random states,
for the built-in 7-DOF arm and for a small tree with tilted frames, unaligned axes, a
prismatic joint, a general coupling and a link order that is not the URDF's; and the
closed loop stepped in MuJoCo follows flexjoint's simulator.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import flexjoint as fj
from flexjoint.errors import ValidationError
from flexjoint.model import FlexibleJointRobot, Motors, make_group, to_mjcf
from flexjoint.model.mjcf import _quaternion
from flexjoint.model.pinocchio_model import PinocchioModel
from flexjoint.simulation import point_to_point, trajectory

mujoco = pytest.importorskip("mujoco")

Q_START = [0.0, 0.5, 0.0, 0.8, 0.0, 0.4, 0.0]

TREE_URDF = """<?xml version="1.0"?>
<robot name="tree">
  <link name="base"/>
  <link name="l1">
    <inertial><origin xyz="0.02 -0.01 0.12" rpy="0.1 0.2 -0.3"/><mass value="1.3"/>
      <inertia ixx="0.02" iyy="0.03" izz="0.025" ixy="0.002" ixz="-0.001" iyz="0.003"/></inertial>
  </link>
  <link name="l1_tool">
    <inertial><origin xyz="0 0.05 0" rpy="0 0 0"/><mass value="0.3"/>
      <inertia ixx="0.001" iyy="0.001" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="l2">
    <inertial><origin xyz="0.1 0.01 0.0" rpy="0 0 0"/><mass value="0.8"/>
      <inertia ixx="0.004" iyy="0.01" izz="0.012" ixy="0.0005" ixz="0" iyz="-0.0004"/></inertial>
  </link>
  <link name="l3">
    <inertial><origin xyz="0 0 0.05" rpy="0.3 0 0"/><mass value="0.5"/>
      <inertia ixx="0.002" iyy="0.002" izz="0.001" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="a" type="revolute">
    <parent link="base"/><child link="l1"/>
    <origin xyz="0.1 0.0 0.3" rpy="0.4 -0.2 0.7"/><axis xyz="0.6 0 0.8"/>
    <limit lower="-2" upper="2" effort="10" velocity="3"/>
  </joint>
  <joint name="tool" type="fixed">
    <parent link="l1"/><child link="l1_tool"/><origin xyz="0 0 0.2" rpy="0 0.5 0"/>
  </joint>
  <joint name="b" type="revolute">
    <parent link="l1"/><child link="l2"/>
    <origin xyz="0 0.05 0.25" rpy="-1.2 0.3 0.1"/><axis xyz="1 0 0"/>
    <limit lower="-2" upper="2" effort="10" velocity="3"/>
  </joint>
  <joint name="c" type="prismatic">
    <parent link="l1"/><child link="l3"/>
    <origin xyz="0.05 0 0.1" rpy="0 0 2.5"/><axis xyz="0 0.6 -0.8"/>
    <limit lower="-0.2" upper="0.2" effort="10" velocity="1"/>
  </joint>
</robot>
"""


def full_mass_matrix(m: Any, d: Any) -> np.ndarray:
    """MuJoCo's dense mass matrix (``mj_fullM`` takes the data from MuJoCo 4 on, ``qM`` before)."""
    M = np.zeros((m.nv, m.nv))
    try:
        mujoco.mj_fullM(m, d, M)
    except TypeError:
        mujoco.mj_fullM(m, M, d.qM)
    return M


class Plant:
    """A compiled MJCF of a robot and its link and motor indices (robot order)."""

    def __init__(self, robot: FlexibleJointRobot, **options: Any) -> None:
        self.robot = robot
        self.m = mujoco.MjModel.from_xml_string(to_mjcf(robot, **options))
        self.d = mujoco.MjData(self.m)
        links = [self.m.joint(j).id for j in robot.joints]
        motors = [self.m.joint(f"motor_{j}").id for j in robot.joints]
        self.lq = self.m.jnt_qposadr[links]
        self.mq = self.m.jnt_qposadr[motors]
        self.lv = self.m.jnt_dofadr[links]
        self.mv = self.m.jnt_dofadr[motors]

    def set_state(self, q: Any, dq: Any, theta_m: Any, dtheta_m: Any) -> None:
        d = self.d
        d.qpos[self.lq], d.qvel[self.lv] = q, dq
        d.qpos[self.mq], d.qvel[self.mv] = theta_m, dtheta_m
        mujoco.mj_forward(self.m, d)


@pytest.fixture(scope="module")
def tree(tmp_path_factory: pytest.TempPathFactory) -> FlexibleJointRobot:
    path: Path = tmp_path_factory.mktemp("tree") / "tree.urdf"
    path.write_text(TREE_URDF)
    joints = ("c", "a", "b")  # not the URDF's order (a, b, c)
    rng = np.random.default_rng(11)
    T_bc = np.array([[0.9, 0.3], [-0.4, 1.1]])
    groups = (
        make_group(["a"], joints, 800.0, 1.5),
        make_group(["b", "c"], joints, [[900.0, -150.0], [-150.0, 700.0]], [[2.0, 0.4], [0.4, 1.0]], T_bc),
    )
    friction = fj.Friction.create([0.5, 0.4, 0.3], [0.2, 0.1, 0.3], [0.01, 0.02, 0.0])
    motors = Motors.create(rng.uniform(0.05, 0.3, 3), torque_limit=[20.0, 20.0, 20.0], friction=friction)
    return FlexibleJointRobot("tree", joints, groups, motors, PinocchioModel(path, joints))


def random_states(robot: FlexibleJointRobot, seed: int, count: int = 10) -> list[tuple[np.ndarray, ...]]:
    """``(q, dq, theta_m, dtheta_m)`` with ``q`` uniform within the URDF's limits."""
    rng = np.random.default_rng(seed)
    lo, hi = robot.rigid_body.joint_limits()  # type: ignore[attr-defined]
    n = robot.n
    return [(rng.uniform(lo, hi), rng.normal(size=n), rng.normal(size=n), rng.normal(size=n)) for _ in range(count)]


@pytest.mark.parametrize("name", ["arm", "tree"])
def test_link_mass_matrix_gravity_and_coriolis_are_pinocchios(name: str, request: pytest.FixtureRequest) -> None:
    robot: FlexibleJointRobot = request.getfixturevalue(name)
    p = Plant(robot)
    rb = robot.rigid_body
    for q, dq, th, dth in random_states(robot, seed=1):
        p.set_state(q, np.zeros(robot.n), th, np.zeros(robot.n))
        M = full_mass_matrix(p.m, p.d)
        np.testing.assert_allclose(M[np.ix_(p.lv, p.lv)], rb.mass_matrix(q), rtol=1e-9, atol=1e-12)
        g = rb.gravity(q)
        np.testing.assert_allclose(p.d.qfrc_bias[p.lv], g, rtol=1e-9, atol=1e-9)
        p.set_state(q, dq, th, dth)
        np.testing.assert_allclose(p.d.qfrc_bias[p.lv] - g, rb.nonlinear_effects(q, dq), rtol=1e-9, atol=1e-9)
        # the rotors: inertia J_m on their own, no coupling with the links, no gravity, no bias
        np.testing.assert_allclose(np.diag(M)[p.mv], robot.motors.inertia, rtol=1e-10)
        assert not np.any(M[np.ix_(p.lv, p.mv)])
        np.testing.assert_allclose(p.d.qfrc_bias[p.mv], 0.0, atol=1e-15)


@pytest.mark.parametrize("name", ["arm", "tree"])
def test_tendons_apply_the_joint_torque_to_links_and_motors(name: str, request: pytest.FixtureRequest) -> None:
    """Link joints get +(K Delta + D dDelta), motor joints -T^T (K Delta + D dDelta) (eq. 4, 5)."""
    robot: FlexibleJointRobot = request.getfixturevalue(name)
    p = Plant(robot, friction=False)
    T, K, D = robot.T, robot.K, robot.D
    for q, dq, th, dth in random_states(robot, seed=2):
        p.set_state(q, dq, th, dth)
        tau = K @ (T @ th - q) + D @ (T @ dth - dq)
        scale = np.max(np.abs(tau))
        np.testing.assert_allclose(p.d.qfrc_passive[p.lv], tau, rtol=1e-9, atol=1e-12 * scale)
        np.testing.assert_allclose(p.d.qfrc_passive[p.mv], -T.T @ tau, rtol=1e-9, atol=1e-12 * scale)
        np.testing.assert_allclose(p.d.qfrc_spring[p.lv], K @ (T @ th - q), rtol=1e-9, atol=1e-12 * scale)


def test_motor_armature_and_friction(tree: FlexibleJointRobot) -> None:
    fr = tree.friction
    on, off = Plant(tree), Plant(tree, friction=False)
    np.testing.assert_array_equal(on.m.dof_armature[on.mv], tree.motors.inertia)
    np.testing.assert_array_equal(on.m.dof_damping[on.mv], fr.viscous)
    np.testing.assert_array_equal(on.m.dof_frictionloss[on.mv], fr.coulomb)
    assert not np.any(on.m.dof_damping[on.lv]) and not np.any(on.m.dof_frictionloss[on.lv])
    assert not np.any(off.m.dof_damping) and not np.any(off.m.dof_frictionloss)
    assert not np.any(on.m.jnt_limited)
    q, dq, th, dth = random_states(tree, seed=3, count=1)[0]
    on.set_state(q, dq, th, dth)
    off.set_state(q, dq, th, dth)
    # viscous friction -f_v dtheta_m is a passive force on the motors only
    friction_force = on.d.qfrc_passive[on.mv] - off.d.qfrc_passive[off.mv]
    np.testing.assert_allclose(friction_force, -fr.viscous * dth, rtol=1e-9, atol=1e-11)
    np.testing.assert_array_equal(on.d.qfrc_passive[on.lv], off.d.qfrc_passive[off.lv])


def test_options_are_written(arm: FlexibleJointRobot) -> None:
    p = Plant(arm, timestep=1e-3, integrator="implicitfast")
    assert p.m.opt.timestep == 1e-3
    assert p.m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    np.testing.assert_array_equal(p.m.opt.gravity, arm.rigid_body.model.gravity.linear)  # type: ignore[attr-defined]
    assert p.m.nq == p.m.nv == 2 * arm.n and p.m.ntendon == sum(2 * g.size for g in arm.groups)



def test_the_document_is_an_indented_tree_with_the_names_as_given(arm: FlexibleJointRobot) -> None:
    """Built with xml.etree: attribute values escaped by the serialiser (a model name with quotes,
    an ampersand and brackets reads back as given), indented by two spaces, the two comments kept."""
    name = 'arm "7" & <tool>'
    text = to_mjcf(replace(arm, name=name))
    root = ET.fromstring(text, parser=ET.XMLParser(target=ET.TreeBuilder(insert_comments=True)))
    assert root.tag == "mujoco" and root.get("model") == name
    assert [c.tag for c in root] == ["compiler", "option", "worldbody", ET.Comment, "tendon"]
    world = root.find("worldbody")
    assert world is not None
    assert [b.get("name") for b in world.iter("body") if b.get("name", "").startswith("rotor_")] == [
        f"rotor_{j}" for j in arm.joints
    ]
    comments = [c.text for c in root.iter(ET.Comment)]
    assert comments == [
        " motors: rotor inertia J_m as armature, motor coordinates ",
        " elastic joints: Delta = T theta_m - q, one tendon per eigenvector of K_i and of D_i ",
    ]
    lines = text.splitlines()
    assert lines[1] == '  <compiler angle="radian" autolimits="false" inertiafromgeom="false" />'
    assert text.endswith("</mujoco>\n") and all((len(x) - len(x.lstrip(" "))) % 2 == 0 for x in lines)
    m = mujoco.MjModel.from_xml_string(text)
    assert m.nq == m.nv == 2 * arm.n and m.ntendon == sum(2 * g.size for g in arm.groups)


def test_quaternion_is_the_rotation() -> None:
    pin = pytest.importorskip("pinocchio")
    rng = np.random.default_rng(5)
    rotations = [pin.exp3(rng.normal(size=3) * s) for s in (0.1, 1.0, 3.0) for _ in range(10)]
    rotations += [np.diag([1.0, -1.0, -1.0]), np.diag([-1.0, 1.0, -1.0]), np.diag([-1.0, -1.0, 1.0])]
    for R in rotations:
        w, x, y, z = _quaternion(np.asarray(R))
        expected = pin.Quaternion(np.asarray(R)).matrix()
        got = pin.Quaternion(w, x, y, z).matrix()
        np.testing.assert_allclose(got, expected, atol=1e-12)


def run_mujoco_loop(
    robot: FlexibleJointRobot, gains: Any, scenario: Any, *, steps_per_period: int = 1, rate_hz: float = 3000.0
) -> np.ndarray:
    """The controller at ``rate_hz`` on the frictionless MuJoCo plant, ideal measurements; ``q`` per period."""
    dt = 1.0 / rate_hz
    p = Plant(robot, timestep=dt / steps_per_period, friction=False)
    N = int(np.floor(scenario.duration / dt + 1e-9)) + 1
    q_d = scenario.q_d(np.arange(N) * dt)
    ctrl = fj.StateFeedbackController(robot, gains)
    q0 = np.asarray(scenario.q_start)
    theta0 = q0 + np.linalg.solve(robot.K, robot.rigid_body.gravity(q0))
    z = np.zeros(robot.n)
    p.set_state(q0, z, robot.transmission.T_inv @ theta0, z)
    K, T, d = robot.K, robot.T, p.d
    out = np.zeros((N, robot.n))
    for k in range(N):
        q, dq, th, dth = d.qpos[p.lq], d.qvel[p.lv], d.qpos[p.mq], d.qvel[p.mv]
        out[k] = q
        ctrl.set_reference(q_d[k])
        d.qfrc_applied[p.mv] = ctrl.motor_command(th, dth, K @ (T @ th - q), K @ (T @ dth - dq))
        for _ in range(steps_per_period):
            mujoco.mj_step(p.m, d)
    return out


def test_closed_loop_follows_flexjoints_simulator(arm: FlexibleJointRobot, arm_mimo: fj.Gains) -> None:
    """0.4 s of the 0.3 rad move on all joints: MuJoCo (RK4 at the control period) against fj.simulate.

    MuJoCo's RK4 at 1/3000 s is converged: half its step changes ``q`` by 7e-11 rad (measured;
    asserted below 1e-9). The difference that remains, 1.5e-5 rad measured (joint 2, at
    t = 0.30 s, mid-move), is flexjoint's: its rigid body is frozen over each control period
    (``M^-1``, ``C dq``, gravity linearised about the period's start), and its substeps do not
    change it (2 or 8 give the same ``q`` to 5e-12 rad). The bound, 4e-5 rad, is 2.7 times that.
    """
    gains = arm_mimo
    sc = trajectory(arm, amplitude=0.3, duration=0.4, q_start=Q_START)
    q_mj = run_mujoco_loop(arm, gains, sc)
    q_half = run_mujoco_loop(arm, gains, sc, steps_per_period=2)
    assert np.max(np.abs(q_mj - q_half)) < 1e-9
    res = fj.simulate(arm, gains, sc, friction=False, sensors=fj.Sensors.ideal(), torque_limits=False)
    q_fj = res.signals["q"]
    assert q_fj.shape == q_mj.shape
    assert np.max(np.abs(q_fj - sc.q_start)) > 0.2  # it moved
    assert np.max(np.abs(q_mj - q_fj)) < 4e-5


def test_errors_name_the_argument(arm: FlexibleJointRobot) -> None:
    with pytest.raises(ValidationError, match=r"^robot\.rigid_body: expected a PinocchioModel.*got a ConstantInertia$"):
        to_mjcf(fj.load_model("testbed-45"))
    with pytest.raises(ValidationError, match=r"^integrator: expected one of \['RK4', .*\], got 'rk4'$"):
        to_mjcf(arm, integrator="rk4")
    with pytest.raises(ValidationError, match=r"^timestep: expected a positive time step \[s\], got -0\.001$"):
        to_mjcf(arm, timestep=-1e-3)
    with pytest.raises(ValidationError, match=r"^timestep: expected a positive time step \[s\], got nan$"):
        to_mjcf(arm, timestep=float("nan"))


def test_the_exact_integration_converges_to_mujocos_continuous_model(
    arm: FlexibleJointRobot, arm_mimo: fj.Gains
) -> None:
    """``integration="exact"``: the compiled rigid body at every integrator stage (no frozen ``M``, ``C``,
    ``g``). medical-7dof on ``point_to_point`` for 2 s, moves of 0.3 of each joint's half range (faster than the
    default, which keeps within half the URDF's velocity limit), without friction, ideal sensors: the link
    trajectories agree with MuJoCo's RK4 at half the control period (converged) to 1e-6 rad, where
    the per-period loop is 1.3e-5 rad off."""
    gains = arm_mimo
    sc = point_to_point(arm, amplitude=0.3 * arm.rigid_body.joint_limits()[1], duration=2.0)
    q_mj = run_mujoco_loop(arm, gains, sc, steps_per_period=2)
    kw = {"friction": False, "sensors": fj.Sensors.ideal(), "torque_limits": False}
    exact = fj.simulate(arm, gains, sc, integration="exact", **kw)
    per_period = fj.simulate(arm, gains, sc, integration="per-period", **kw)
    assert exact.metadata["integration"] == "exact"
    assert np.max(np.abs(exact.q - sc.q_start)) > 0.2  # it moved
    assert np.max(np.abs(exact.q - q_mj)) < 1e-6
    assert np.max(np.abs(per_period.q - q_mj)) > 5e-6  # what the frozen rigid body costs


def test_the_fast_integration_is_the_per_period_loop_compiled(arm: FlexibleJointRobot, arm_mimo: fj.Gains) -> None:
    """``integration="fast"`` (the default for a URDF robot): the same frozen rigid body per period, evaluated
    by the compiled code inside the loop instead of Pinocchio from Python: the same trajectory to 1e-12 rad."""
    gains = arm_mimo
    sc = point_to_point(arm, duration=0.5)
    kw = {"friction": False, "sensors": fj.Sensors.ideal()}
    fast = fj.simulate(arm, gains, sc, **kw)
    assert fast.metadata["integration"] == "fast"
    slow = fj.simulate(arm, gains, sc, integration="per-period", **kw)
    np.testing.assert_allclose(fast.q, slow.q, rtol=0, atol=1e-12)
    with pytest.raises(ValidationError, match=r"integration: expected one of \['fast', 'exact', 'per-period'\]"):
        fj.simulate(arm, gains, sc, integration="rk4")


def test_without_a_compiler_a_urdf_robot_falls_back_to_the_per_period_loop(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("FLEXJOINT_CACHE", str(tmp_path))  # nothing built yet
    monkeypatch.setenv("CC", "no-such-compiler-here")
    arm = fj.load_model("medical-7dof")  # a fresh model: nothing compiled on it
    sc = point_to_point(arm, duration=0.05)
    with pytest.warns(UserWarning, match=r"no C compiler: 'no-such-compiler-here' is not on the path .*; the rigid "
                      r"body is evaluated per control period from Python instead"):  # fmt: skip
        res = fj.simulate(arm, fj.design_mimo(arm), sc)
    assert res.metadata["integration"] == "per-period"
    with (
        pytest.warns(UserWarning, match=r"no C compiler"),
        pytest.raises(ValidationError, match=r"integration: expected a rigid body with compiled terms for 'exact'"),
    ):
        fj.simulate(arm, fj.design_mimo(arm), sc, integration="exact")
