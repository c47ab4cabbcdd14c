"""The controller that holds an arm in an identification experiment (``experiment.hold_settings``): its modes are
those of the pose it holds, each group moved along its path to a third of that pose's free resonance as far as
the loop sampled there stays stable and every motor within its command noise; and the ``design`` options that
make it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import flexjoint as fj
from flexjoint.cli import main
from flexjoint.design.budget import DEFAULT_COMMAND_BUDGET
from flexjoint.design.command_noise import command_noise
from flexjoint.design.gains import load_gains
from flexjoint.design.state_feedback import design_mimo
from flexjoint.identification.experiment import HOLD_DAMPING_RATIOS, HOLD_SHARE, hold_settings

BENT = [0.0, 1.2, 0.0, 1.2, 0.0, 1.0, 0.0]  # medical-7dof held bent [rad]


DATA = Path(__file__).parent / "data"


@pytest.fixture(scope="module")
def medical() -> tuple[fj.FlexibleJointRobot, fj.Gains]:
    robot = fj.load_model("medical-7dof")
    return robot, fj.design(robot).gains


#: (model, pose): medical-7dof's default is per group, the Panda's and the UR5's are coupled
CASES = {"medical-home": ("medical-7dof", None), "medical-bent": ("medical-7dof", BENT),
         "panda": (str(DATA / "panda" / "panda.yaml"), None), "ur5": (str(DATA / "ur5" / "ur5.yaml"), None)}


@pytest.mark.parametrize("case", list(CASES))
def test_each_group_lies_on_its_path_to_a_third_of_the_free_resonance_at_the_pose_within_the_noise(
    case: str,
) -> None:
    name, pose = CASES[case]
    robot = fj.load_model(name)
    default = fj.design(robot, scenario="none").gains
    hold = hold_settings(robot, default, q_start=pose)
    q = robot.operating_point if pose is None else np.asarray(pose)
    coupled = bool(default.design.get("coupled"))
    assert hold.get("coupled", False) is coupled
    if coupled:  # all modes together, from the full M(q) and all motor inertias: each mode a group of its own
        free = np.sort(np.linalg.eigvals(np.linalg.solve(robot.J, robot.K) + np.linalg.solve(
            robot.mass_matrix(q), robot.K)).real)[::-1] ** 0.5 / (2 * np.pi)  # fmt: skip
        group = np.arange(robot.n)
    else:
        modes = robot.modal_analysis(q)
        free = np.array([f for gm in modes for f in np.sort(gm.free_hz)[::-1]])
        group = np.repeat(np.arange(len(modes)), [len(gm.free_hz) for gm in modes])
    start, got = np.log(default.design["bandwidth_hz"]), np.log(hold["bandwidth_hz"])
    if "q" not in hold:  # no step along the paths was stable and within the noise: the default as it is
        np.testing.assert_allclose(got, start)
        return
    np.testing.assert_array_equal(hold["q"], q)
    share = (got - start) / (np.log(HOLD_SHARE * free) - start)
    own = np.broadcast_to(default.design["damping_ratio"], share.shape)
    for g in range(group.max() + 1):  # one share of the path per group, a step of 1/8; its damping its own or
        a, z = share[group == g], np.asarray(hold["damping_ratio"])[group == g]  # one of the hold's
        assert np.ptp(a) < 1e-9 and abs(8 * a[0] - round(8 * a[0])) < 1e-9
        assert np.all(z == own[group == g]) or (np.ptp(z) == 0 and z[0] in HOLD_DAMPING_RATIOS)
    gains = fj.design(robot, **hold).gains  # the modes of M at the pose, the loop sampled there stable
    reference = design_mimo(robot, bandwidth_hz=hold["bandwidth_hz"], damping_ratio=hold["damping_ratio"],
                            lambda_J=hold["lambda_J"], q=q, coupled=coupled)  # fmt: skip
    np.testing.assert_allclose(gains.K_P, reference.K_P)
    noise = command_noise(robot, gains, rate_hz=3000.0, q_d=q)
    assert noise.spectral_radius < 0.999
    allowed = np.maximum(command_noise(robot, default, rate_hz=3000.0, q_d=q).fraction_of_limit(),
                         DEFAULT_COMMAND_BUDGET)  # fmt: skip
    assert np.all(noise.fraction_of_limit() <= allowed)


def test_a_heavy_link_is_held_softer_than_the_default_and_a_light_one_at_a_damping_of_less_noise(
    medical: tuple[fj.FlexibleJointRobot, fj.Gains],
) -> None:
    """Medical-7dof's base link held bent is heavy (free resonance 18 Hz: held softer than the default's 7 Hz).
    The Panda's wrist link is light: its default holds its fastest mode at 165 Hz with the damping 0.31 the budget
    fitter chose there; softened to a third of its free resonance (56 Hz) at 0.31, its command noise would be a
    third of motor 7's limit, so the hold takes the damping of least noise there."""
    robot, default = medical
    assert hold_settings(robot, default, q_start=BENT)["bandwidth_hz"][0] < default.design["bandwidth_hz"][0]
    panda = fj.load_model(DATA / "panda" / "panda.yaml")
    own = fj.design(panda, scenario="none").gains
    hold = hold_settings(panda, own)
    assert hold["bandwidth_hz"][0] < 0.5 * own.design["bandwidth_hz"][0]
    assert own.design["damping_ratio"][0] < 0.5 and hold["damping_ratio"][0] in HOLD_DAMPING_RATIOS
    raw = design_mimo(panda, bandwidth_hz=hold["bandwidth_hz"], damping_ratio=own.design["damping_ratio"],
                      lambda_J=hold["lambda_J"], q=hold["q"], coupled=True)  # fmt: skip
    fraction = command_noise(panda, raw, rate_hz=3000.0, q_d=hold["q"]).fraction_of_limit()
    assert fraction is not None and fraction[6] > 0.2


def test_the_pose_of_a_hold_design_needs_the_hold_rule(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["design", "medical-7dof", "--q-start", ",".join(map(str, BENT))]) == 2
    err = capsys.readouterr().err.strip()
    assert err == ("flexjoint: error: --q-start: expected --bandwidth-hz hold with it (where the experiment holds "
                   "the robot), got no --bandwidth-hz")  # fmt: skip
    assert main(["design", "medical-7dof", "--bandwidth-hz", "hold", "--q-start", "0,1"]) == 2
    assert capsys.readouterr().err.strip() == "flexjoint: error: --q-start: expected shape (7,), got shape (2,)"


def test_a_pose_is_only_for_a_design_with_per_mode_options() -> None:
    robot = fj.load_model("medical-7dof")
    with pytest.raises(fj.DesignError, match=r"^q: expected a MIMO design with per-mode options \(the pose its "
                                             r"modes are taken at\), got certified, SISO or no per-mode "
                                             r"option$"):  # fmt: skip
        fj.design(robot, q=BENT)


def test_the_command_line_writes_the_librarys_hold_design(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """``flexjoint design --bandwidth-hz hold --q-start`` only calls ``workflow.hold_design``: the same gains."""
    from flexjoint.workflow import hold_design

    path = tmp_path / "hold.json"
    assert main(["design", "medical-7dof", "--bandwidth-hz", "hold", "--q-start", ",".join(map(str, BENT)),
                 "-o", str(path)]) == 0  # fmt: skip
    capsys.readouterr()
    written = load_gains(path)
    made = hold_design(fj.load_model("medical-7dof"), q_start=BENT).gains
    for name in ("K_P", "K_D", "K_T", "K_S"):
        np.testing.assert_allclose(getattr(written, name), getattr(made, name), rtol=1e-12)
    assert written.design["bandwidth_hz"] == pytest.approx(made.design["bandwidth_hz"], rel=1e-12)
