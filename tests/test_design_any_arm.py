"""Issue 27: designs that hold on any arm.

On each built-in robot, the two third-party arms of the earlier tests and two public arms of other makers
(tests/data: a Franka Emika Panda, seven single joints of equal stiffness and a light wrist; a Universal
Robots UR5, six joints of +-2 pi), the default design (``fj.design``, which ``flexjoint design`` writes) is
certified at home with margin 0.05, its least-damped mode at home is damped at least 0.3, its predicted
command noise is within the budget and it clips no motor on ``point_to_point``; ``--certified`` is at least
as fast. Where a robot does not reach a point yet, the test says which (``xfail`` with ``strict=True``: the
day it holds, the test says so too).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import scipy.linalg
import yaml

import flexjoint as fj
from design_helpers import DesignOf
from flexjoint.design.command_noise import sampled_loop
from flexjoint.reports.actuators import saturation_check
from flexjoint.stability.certified_search import CertifiedSearch

DATA = Path(__file__).parent / "data"
ROBOTS = {
    "testbed-45": "testbed-45",
    "medical-7dof": "medical-7dof",
    "gripper-arm": str(DATA / "gripper_arm" / "arm.yaml"),
    "iiwa": str(DATA / "iiwa" / "iiwa.yaml"),
    "panda": str(DATA / "panda" / "panda.yaml"),
    "ur5": str(DATA / "ur5" / "ur5.yaml"),
}
#: What does not hold yet (none, measured on this version).
NOT_YET: dict[str, str] = {}


@pytest.fixture(scope="module", params=sorted(ROBOTS))
def designed(request: pytest.FixtureRequest, design_of: DesignOf) -> tuple[str, fj.FlexibleJointRobot, fj.DesignResult]:
    name = request.param
    robot, result = design_of(ROBOTS[name])  # fj.design(fj.load_model(ROBOTS[name]))
    return name, robot, result


def _holds(name: str, ok: bool, what: str) -> None:
    if name in NOT_YET and not ok:
        pytest.xfail(NOT_YET[name])
    assert ok, f"{name}: {what}"


def test_the_default_design_holds(designed: tuple[str, fj.FlexibleJointRobot, fj.DesignResult]) -> None:
    name, robot, result = designed
    cert = result.certificate
    smallest = min(c.margin for c in cert.conditions)
    _holds(name, cert.certified and smallest >= 0.05, f"certified {cert.certified}, margin {smallest:.3f}")
    assert result.search is not None  # the search's record: the structure and the least-damped modes
    home = result.search.least_damped[0]
    assert home.where == "q_d" and np.array_equal(home.q, robot.operating_point)
    _holds(name, home.damping_ratio >= 0.3, f"damped {home.damping_ratio:.3f} at home")
    frac = fj.command_noise(robot, result.gains).fraction_of_limit()
    assert frac is not None
    _holds(name, float(np.max(frac)) <= 0.05, f"command noise {100 * float(np.max(frac)):.1f} % of a limit")
    # every mode of the decoupled design is inside the certifiable set
    assert all(m.k_P > 0 and 1 + m.k_T > 0 for m in result.gains.modes)
    clipped = saturation_check(robot, "point_to_point")(result.gains)
    _holds(name, clipped is None, f"point_to_point: {clipped}")


def test_every_design_states_its_least_damped_modes(
    designed: tuple[str, fj.FlexibleJointRobot, fj.DesignResult],
) -> None:
    """At home and at each worst case; a note where the floor is not met there, naming the place."""
    _, robot, result = designed
    assert result.search is not None
    places = [d.where for d in result.search.least_damped]
    assert places[0] == "q_d"
    if not robot.rigid_body.constant_inertia:
        assert len(places) == 1 + len(robot.worst_case)
    if not result.search.damping_floor_met:
        note = next(n for n in result.notes if n.startswith("warning: no constant gains"))
        low = [d for d in result.search.least_damped if d.damping_ratio < 0.3]
        assert low and all(d.where in note for d in low)


@pytest.mark.slow
def test_the_certified_search_is_at_least_as_fast(designed: tuple[str, fj.FlexibleJointRobot, fj.DesignResult],
                                                  design_of: DesignOf) -> None:  # fmt: skip
    name, _, result = designed
    if name in NOT_YET:
        pytest.xfail(NOT_YET[name])
    _, best = design_of(ROBOTS[name], certified=True)  # fj.design(fj.load_model(...), certified=True)
    assert best.certificate.certified and best.search is not None and best.search.saturation_free
    assert best.search.budget_met and best.search.least_damped[0].damping_ratio >= 0.3
    assert min(best.certificate.decay_rate, 1e9) >= result.certificate.decay_rate * (1 - 1e-9)


def test_the_6_joint_arm_is_twice_as_fast_as_the_per_group_rule() -> None:
    """The coupled structure on the UR5: its default design decays at least twice as fast as the per-group design
    with the paper's rule (which sees none of the inertial coupling between joints)."""
    robot = fj.load_model(ROBOTS["ur5"])
    result = fj.design(robot, scenario="none")
    paper = fj.certify(robot, fj.design_mimo(robot)).decay_rate
    assert result.search is not None and result.search.structure == "coupled"
    assert result.certificate.decay_rate >= 2.0 * paper


def test_a_200_joint_model_designs_and_certifies(tmp_path: Path) -> None:
    """Single joints with a constant diagonal inertia: the loop splits into 200 small problems (its time is
    bench/bench_design_scale.py's figure; a test does not fail on time)."""
    n = 200
    joints = [f"j{i + 1}" for i in range(n)]
    model = {
        "name": "chain-200",
        "joints": joints,
        "groups": [{"joints": [j], "stiffness": 3000.0 + 10.0 * i, "damping": 2.0} for i, j in enumerate(joints)],
        "motors": {"inertia": [0.1] * n, "torque_limit": [40.0] * n},
        "rigid_body": {"kind": "constant", "mass_matrix": np.diag(np.full(n, 0.5)).tolist(),
                       "gravity_amplitude": [5.0] * n},
    }  # fmt: skip
    path = tmp_path / "chain.yaml"
    path.write_text(yaml.safe_dump(model), encoding="utf-8")
    robot = fj.load_model(path)
    result = fj.design(robot, scenario="none")
    cert = fj.certify(robot, result.gains)
    assert cert.certified and result.rule == "budget" and len(result.gains.modes) == n
    # the commands' default saturation test: the simulation sums over each row's nonzeros (a few seconds, not 30)
    assert saturation_check(robot, "point_to_point")(result.gains) is None
    assert [s.name for s in CertifiedSearch(robot).structures] == ["groups"]  # no inertia couples the joints

    # the block-split predictions equal the whole loop's, solved as one (on the first 8 joints)
    small = {**model, "joints": joints[:8], "groups": model["groups"][:8],
             "motors": {"inertia": [0.1] * 8, "torque_limit": [40.0] * 8},
             "rigid_body": {"kind": "constant", "mass_matrix": np.diag(np.full(8, 0.5)).tolist(),
                            "gravity_amplitude": [5.0] * 8}}  # fmt: skip
    (tmp_path / "small.yaml").write_text(yaml.safe_dump(small), encoding="utf-8")
    r8 = fj.load_model(tmp_path / "small.yaml")
    g8 = fj.design_mimo(r8)
    A_s, B_s, C_u, D_u = sampled_loop(r8, g8)
    sens = r8.sensors
    V = np.diag(np.concatenate([np.full(8, sens.encoder_resolution**2 / 12.0), np.full(8, sens.torque_noise**2)]))
    P = scipy.linalg.solve_discrete_lyapunov(A_s, B_s @ V @ B_s.T)
    whole = np.sqrt(np.diag(C_u @ P @ C_u.T + D_u @ V @ D_u.T))
    noise = fj.command_noise(r8, g8, sources=False)
    assert noise.rms_Nm is not None
    # (a sampled loop of spectral radius 0.99: scipy's Lyapunov solutions of 8 and 64 states agree to 4e-6)
    np.testing.assert_allclose(noise.rms_Nm, whole, rtol=1e-5)
    assert noise.spectral_radius == pytest.approx(float(np.max(np.abs(np.linalg.eigvals(A_s)))), rel=1e-12)
    np.testing.assert_allclose(fj.closed_loop_eigenvalues(r8, g8),
                               np.sort_complex(np.linalg.eigvals(fj.closed_loop_matrix(r8, g8))), rtol=1e-9)
