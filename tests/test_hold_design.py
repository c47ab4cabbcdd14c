"""The controller that holds an arm in an identification experiment (``experiment.hold_settings``): its modes are
those of the pose it holds, each moved along its path to a third of that pose's free resonance, its sampled loop
stable there; and the ``design`` options that make it."""

from __future__ import annotations

import numpy as np
import pytest

import flexjoint as fj
from flexjoint.cli import main
from flexjoint.design.command_noise import command_noise
from flexjoint.design.state_feedback import design_mimo
from flexjoint.identification.experiment import HOLD_SHARE, hold_settings

BENT = [0.0, 1.2, 0.0, 1.2, 0.0, 1.0, 0.0]  # medical-7dof held bent [rad]


@pytest.fixture(scope="module")
def medical() -> tuple[fj.FlexibleJointRobot, fj.Gains]:
    robot = fj.load_model("medical-7dof")
    return robot, fj.design(robot).gains


@pytest.mark.parametrize("pose", [None, BENT])
def test_each_mode_lies_on_its_path_to_a_third_of_the_free_resonance_at_the_pose(
    medical: tuple[fj.FlexibleJointRobot, fj.Gains], pose: list[float] | None
) -> None:
    robot, default = medical
    hold = hold_settings(robot, default, q_start=pose)
    q = robot.operating_point if pose is None else np.asarray(pose)
    np.testing.assert_array_equal(hold["q"], q)
    free = np.array([f for gm in robot.modal_analysis(q) for f in np.sort(gm.free_hz)[::-1]])
    start, got = np.log(default.design["bandwidth_hz"]), np.log(hold["bandwidth_hz"])
    share = (got - start) / (np.log(HOLD_SHARE * free) - start)  # one share of the path for every mode
    np.testing.assert_allclose(share, share[0], atol=1e-9)
    assert share[0] in (1.0, 0.75, 0.5, 0.25)
    gains = fj.design(robot, **hold).gains  # the modes of M at the pose, the loop sampled there stable
    reference = design_mimo(robot, bandwidth_hz=hold["bandwidth_hz"], damping_ratio=hold["damping_ratio"],
                            lambda_J=hold["lambda_J"], q=q)  # fmt: skip
    np.testing.assert_allclose(gains.K_P, reference.K_P)
    assert command_noise(robot, gains, rate_hz=3000.0, sources=False, q_d=q).spectral_radius < 0.999


def test_a_light_link_is_held_stiffer_than_the_default_and_a_heavy_one_softer(
    medical: tuple[fj.FlexibleJointRobot, fj.Gains],
) -> None:
    """The base link of medical-7dof is light upright (free resonance ~115 Hz: held stiffer than the default's
    7 Hz) and heavy bent (~18 Hz: held softer)."""
    robot, default = medical
    upright, bent = (hold_settings(robot, default, q_start=p)["bandwidth_hz"][0] for p in (None, BENT))
    own = default.design["bandwidth_hz"][0]
    assert upright > own > bent


def test_the_pose_of_a_hold_design_needs_the_hold_rule(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["design", "medical-7dof", "--q-start", ",".join(map(str, BENT))]) == 2
    err = capsys.readouterr().err.strip()
    assert err == ("flexjoint: error: --q-start: expected --bandwidth-hz hold with it (where the experiment holds "
                   "the robot), got no --bandwidth-hz")  # fmt: skip
    assert main(["design", "medical-7dof", "--bandwidth-hz", "hold", "--q-start", "0,1"]) == 2
    assert capsys.readouterr().err.strip() == "flexjoint: error: --q-start: expected shape (7,), got shape (2,)"


def test_a_pose_is_only_for_a_design_with_per_mode_options() -> None:
    robot = fj.load_model("medical-7dof")
    with pytest.raises(fj.DesignError, match=r"^q: expected a MIMO design per group with per-mode options \(the "
                                             r"pose its modes are taken at\), got certified, coupled, SISO or no "
                                             r"per-mode option$"):  # fmt: skip
        fj.design(robot, q=BENT)
