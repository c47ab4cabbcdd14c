"""The feed-forward in C (``export-c --feedforward``): ``fj_feedforward_start`` and ``fj_feedforward_step`` compute,
sample by sample, the reference state ``reference_states`` computes in Python, on both built-in robots and on
another maker's URDF arm; they keep their contract on non-finite input; software in the loop with them
reproduces the Python run."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import flexjoint as fj
from flexjoint.cli import main
from flexjoint.errors import ValidationError
from flexjoint.export import CompiledController, export_c
from flexjoint.export.check_feedforward import FEEDFORWARD_AGREEMENT, check_feedforward_export, smooth_reference
from flexjoint.export.compiled import compiler
from flexjoint.model.feedforward_code import check_inverse_dynamics, feedforward_c_code
from flexjoint.model.sensors import Sensors
from flexjoint.runtime.controller import StateFeedbackController
from flexjoint.runtime.feedforward import reference_states
from flexjoint.simulation import scenario as sc
from scripts import ROOT

needs_cc = pytest.mark.skipif(compiler() is None, reason="no C compiler: 'cc' (or $CC) is not on the path")
MODELS = {"testbed-45": "testbed-45", "medical-7dof": "medical-7dof",
          "ur5": str(ROOT / "tests" / "data" / "ur5" / "ur5.yaml")}  # fmt: skip
FJ_ERROR_NONFINITE, FJ_ERROR_ORDER = 1, 5


@pytest.fixture(scope="module")
def exported(tmp_path_factory: pytest.TempPathFactory) -> dict[str, tuple[fj.FlexibleJointRobot, CompiledController]]:
    """Each robot's default design exported with the feed-forward (at 3 kHz), compiled."""
    out = {}
    for key, name in MODELS.items():
        robot = fj.load_model(name)
        d = tmp_path_factory.mktemp(f"ff-{key}")
        export_c(robot, fj.design(robot).gains, d, feedforward=True)
        out[key] = (robot, CompiledController(d))
    return out


@needs_cc
@pytest.mark.parametrize("key", list(MODELS))
def test_the_c_feedforward_and_command_agree_with_reference_states_and_the_python_controller(
    exported: dict[str, tuple[fj.FlexibleJointRobot, CompiledController]], key: str
) -> None:
    """Every period of a 2 s smooth reference (each joint a sine of 0.3-1.5 Hz): ``fj_feedforward_step`` then
    ``fj_motor_command`` against ``reference_states`` then the Python controller, to 1e-10 of the command."""
    robot, c = exported[key]
    check = check_feedforward_export(robot, c, periods=2000)
    assert check.motor_command <= FEEDFORWARD_AGREEMENT and check.nonfinite, check
    # and the reference state itself, on a second reference with the friction switched off: the struct holds
    # theta_d [rad] and u0 [N m]
    t = np.arange(500) / c.rate_hz
    D = smooth_reference(robot, t, seed=3)
    states = reference_states(robot, t, D, model=c.gains.controller_model(robot.K, robot.D, robot.J))
    py = StateFeedbackController(robot, c.gains)
    assert c.feedforward_start(*D[:, 0]) == 0
    c.set_feedforward_friction(False)
    for k in range(t.size):
        assert c.feedforward_step(*D[:, k]) == 0
        py.set_reference_state(states.q_d[k], states.theta_d[k], states.dtheta_d[k], states.ddtheta_d[k],
                               states.tau_d[k], states.dtau_d[k])  # fmt: skip
        np.testing.assert_allclose(c.theta_d, py.theta_d, rtol=0, atol=1e-12 * max(1.0, np.abs(py.theta_d).max()))
        np.testing.assert_allclose(c.u0, py.u0, rtol=0, atol=1e-10 * np.abs(py.u0).max())


@needs_cc
def test_non_finite_input_or_a_step_before_the_start_leaves_both_structs_unchanged(
    exported: dict[str, tuple[fj.FlexibleJointRobot, CompiledController]],
) -> None:
    robot, c = exported["medical-7dof"]
    row = smooth_reference(robot, np.zeros(1))[:, 0]
    assert c.feedforward_start(*row) == 0 and c.feedforward_step(*row) == 0
    ff, ctrl = c.feedforward_state, c.controller_state
    for slot in range(4):
        for bad in (np.nan, np.inf, -np.inf):
            rows = [np.array(r) for r in row]
            rows[slot][2] = bad
            assert c.feedforward_start(*rows) == FJ_ERROR_NONFINITE
            assert c.feedforward_step(*rows) == FJ_ERROR_NONFINITE
            assert np.array_equal(c.feedforward_state, ff) and np.array_equal(c.controller_state, ctrl)
    c._f[:] = 0.0  # a struct never started
    assert c.feedforward_step(*row) == FJ_ERROR_ORDER and np.array_equal(c.controller_state, ctrl)


@needs_cc
@pytest.mark.parametrize("key", ["testbed-45", "medical-7dof"])
def test_software_in_the_loop_with_the_c_feedforward_reproduces_the_python_run(
    exported: dict[str, tuple[fj.FlexibleJointRobot, CompiledController]], key: str
) -> None:
    """Ideal sensors, friction, the observer, the friction feed-forward: the compiled loop calling the C
    feed-forward and controller every period gives the Python controller's run on reference states computed in
    Python to 1e-9 rad."""
    robot, c = exported[key]
    scenario = (sc.trajectory(robot, smooth=True) if key == "testbed-45"
                else sc.point_to_point(robot, smooth=True, duration=1.5))  # fmt: skip
    kw = {"sensors": Sensors.ideal(), "feedforward": True}
    a = fj.simulate(robot, c.gains, scenario, **kw)
    b = fj.simulate(robot, c.gains, scenario, controller=c, **kw)
    assert a.metadata["feedforward_by"] == "flexjoint" and b.metadata["feedforward_by"] == "C"
    np.testing.assert_allclose(b.q, a.q, rtol=0, atol=1e-9)
    assert np.abs(a.q - a.q[0]).max() > 0.05 and a.metadata["friction_feedforward"]  # it moved, friction fed
    with pytest.raises(ValidationError, match=r"^rate_hz: expected 3000 Hz, what the C code's feed-forward was "
                                              r"exported for \("):  # fmt: skip
        fj.simulate(robot, c.gains, scenario, controller=c, feedforward=True, sensors=Sensors.ideal(),
                    rate_hz=2000.0, compensation="none")  # fmt: skip


@needs_cc
def test_the_command_line_runs_the_c_feedforward_in_the_loop(tmp_path: Path,
                                                             capsys: pytest.CaptureFixture[str]) -> None:
    """``export-c --feedforward`` checks it and says so; ``simulate --controller DIR --reference CSV --feedforward``
    runs it; a folder without it still tracks, with the states computed in Python."""
    robot = fj.load_model("testbed-45")
    gains = tmp_path / "g.json"
    assert main(["design", "testbed-45", "-o", str(gains)]) == 0
    assert main(["export-c", "testbed-45", "--gains", str(gains), "-o", str(tmp_path / "rt"), "--feedforward",
                 "--samples", "500"]) == 0  # fmt: skip
    out = capsys.readouterr().out
    assert "feed-forward: fj_feedforward_step and fj_motor_command against reference_states and the Python " in out
    assert "non-finite inputs rejected as documented" in out.splitlines()[-1]
    t = np.arange(0.0, 2.0, 1e-3)
    q = robot.operating_point + 0.2 * (1 - np.cos(np.pi * t))[:, None] * np.array([1.0, -0.5])
    ref = tmp_path / "ref.csv"
    np.savetxt(ref, np.column_stack([t, q]), delimiter=",", header="t,q_d_j4,q_d_j5", comments="", fmt="%.9f")
    runs = {}
    assert main(["export-c", "testbed-45", "--gains", str(gains), "-o", str(tmp_path / "states"),
                 "--samples", "0"]) == 0  # fmt: skip
    for name, source in (("rt", ["--controller", str(tmp_path / "rt")]), ("python", ["--gains", str(gains)]),
                         ("states", ["--controller", str(tmp_path / "states")])):  # fmt: skip
        capsys.readouterr()
        assert main(["simulate", "testbed-45", *source, "--reference", str(ref), "--feedforward", "--ideal-sensors",
                     "--json", "-o", str(tmp_path / f"run-{name}")]) == 0  # fmt: skip
        runs[name] = json.loads(capsys.readouterr().out)
    assert [runs[k]["feedforward_by"] for k in runs] == ["C", "flexjoint", "flexjoint"]
    # the C feed-forward has the friction term, as the Python run; code exported without it is given the reference
    # states and has none
    assert [runs[k]["friction_feedforward"] for k in runs] == [True, True, False]
    q = {name: np.load(tmp_path / f"run-{name}" / "result.npz")["q"] for name in ("rt", "python")}
    assert np.abs(q["rt"] - q["rt"][0]).max() > 0.1  # it moved [rad]
    np.testing.assert_allclose(q["rt"], q["python"], rtol=0, atol=1e-9)  # the same run


def test_the_generated_inverse_dynamics_is_checked_against_the_reference() -> None:
    robot = fj.load_model("medical-7dof")
    code = feedforward_c_code(robot.rigid_body)
    assert code is not None and "fj_inverse_dynamics(const double q[FJ_N]" in code.source
    assert "adam-robotics" in code.origin
    rb = robot.rigid_body

    def off(q: np.ndarray, dq: np.ndarray, ddq: np.ndarray, dddq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return rb.inverse_dynamics(q, dq, ddq) * (1 + 1e-6), rb.inverse_dynamics_rate(q, dq, ddq, dddq)

    with pytest.raises(ValidationError, match=r"^robot\.rigid_body: expected CasADi's F = M ddq \+ C dq \+ g equal "
                                              r"to Pinocchio's, got a difference of [0-9.e-]+ at q = \["):  # fmt: skip
        check_inverse_dynamics(off, rb)


def test_impedance_gains_have_no_feedforward(tmp_path: Path) -> None:
    robot = fj.load_model("testbed-45")
    imp = fj.design_joint_impedance(robot, 200.0)
    with pytest.raises(ValidationError, match=r"^feedforward: expected state-feedback gains \(an impedance law has "
                                              r"no feed-forward\), got ImpedanceGains$"):  # fmt: skip
        export_c(robot, imp, tmp_path, feedforward=True)
