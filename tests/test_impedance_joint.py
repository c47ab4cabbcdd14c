"""Joint impedance on the torque-feedback structure (issue 28): the commanded static stiffness with the joint
elasticity compensated, a storage function that never rises by more than the external work, the controller
file, and the errors of a request no controller can meet."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import flexjoint as fj
from flexjoint.design.impedance import static_compliance
from flexjoint.model.sensors import Sensors
from flexjoint.runtime.impedance import JointImpedanceController
from flexjoint.simulation.scenario import Scenario

DATA = Path(__file__).parent / "data"


def _push(robot: fj.FlexibleJointRobot, q: np.ndarray, torque: np.ndarray, t_on: float, duration: float,
          t_off: float | None = None) -> Scenario:  # fmt: skip
    """Hold ``q`` (the controller's set point) and push the links with ``torque`` [N m] from ``t_on`` (to
    ``t_off``)."""
    end = np.inf if t_off is None else t_off

    def push(t: np.ndarray) -> np.ndarray:
        return ((t >= t_on) & (t < end))[:, None] * torque[None, :]

    return Scenario("hold", duration, lambda t: np.tile(q, (t.size, 1)), push, q.copy(), {"t_start": t_on})


@pytest.mark.parametrize("model", ["medical-7dof", "testbed-45", str(DATA / "panda" / "panda.yaml")])
def test_the_static_compliance_is_the_commanded_one(model: str) -> None:
    """The controller in series with the joints (and the gravity gradient at q_d) is the commanded stiffness, for
    one value, one per joint and a coupled matrix; K_q and D_theta are symmetric positive definite."""
    robot = fj.load_model(model)
    n = robot.n
    rng = np.random.default_rng(28)
    A = rng.normal(size=(n, n))
    coupled = 300.0 * np.eye(n) + 20.0 * (A @ A.T) / n
    for stiffness in (500.0, np.linspace(300.0, 700.0, n), coupled):
        imp = fj.design_joint_impedance(robot, stiffness, 0.7)
        want = np.diag(stiffness) if np.ndim(stiffness) == 1 else np.broadcast_to(stiffness, (n, n)) * (
            np.eye(n) if np.ndim(stiffness) == 0 else 1.0)  # fmt: skip
        np.testing.assert_allclose(np.linalg.inv(static_compliance(robot, imp.K_q, imp.q_d)), want, rtol=1e-9,
                                   atol=1e-9 * float(np.max(want)))  # fmt: skip
        for M in (imp.K_q, imp.D_theta):
            np.testing.assert_array_equal(M, M.T)
            assert np.min(np.linalg.eigvalsh(M)) > 0.0
        # compensated: the controller is stiffer than commanded (the joints' own compliance is taken off)
        assert np.min(np.linalg.eigvalsh(imp.K_q - want)) > 0.0


def test_the_damping_gives_the_slow_modes_their_ratio(arm: fj.FlexibleJointRobot) -> None:
    """Double diagonalisation at q_d: D_theta = Q diag(2 zeta sqrt(k)) Q^T with M + J_theta = Q Q^T, K_d = Q diag(k)
    Q^T; the modes of (M + J_theta, D_theta, K_d) have the damping ratio asked for."""
    imp = fj.design_joint_impedance(arm, 500.0, 0.6)
    M = arm.rigid_body.mass_matrix(imp.q_d) + imp.lambda_J * arm.K
    n = arm.n
    A = np.block([[np.zeros((n, n)), np.eye(n)],
                  [-np.linalg.solve(M, imp.stiffness), -np.linalg.solve(M, imp.D_theta)]])  # fmt: skip
    ev = np.linalg.eigvals(A)
    np.testing.assert_allclose(-ev.real / np.abs(ev), 0.6, rtol=1e-8)
    np.testing.assert_allclose(np.sort(np.abs(ev))[::2] / (2 * np.pi), imp.design["slow_mode_hz"], rtol=1e-8)


def test_a_push_moves_the_joint_by_the_commanded_compliance(arm: fj.FlexibleJointRobot) -> None:
    """500 N m/rad; 5 N m on each joint in turn from 0.2 s to 1.2 s, under gravity with friction, sensor noise and the
    observer: that joint moves tau / K within 2 %, every other by less than 2 % of it (measured: within 0.4 % and
    0.7 %; pushed to 2 s, 0.4 % and 0.4 %)."""
    imp = fj.design_joint_impedance(arm, 500.0)
    n = arm.n
    for j in range(n):
        torque = np.zeros(n)
        torque[j] = 5.0
        run = fj.simulate(arm, imp, _push(arm, imp.q_d, torque, 0.2, 1.2))
        before = run.q[int(0.19 * 3000)]
        moved = run.q[-1] - before
        assert abs(moved[j] / (5.0 / 500.0) - 1.0) < 0.02, (j, moved)
        assert np.max(np.abs(np.delete(moved, j))) < 0.02 * abs(moved[j]), (j, moved)
        np.testing.assert_allclose(before, imp.q_d, atol=2e-4)  # it held the set point before the push
        assert run.metadata["controller"] == "joint_impedance" and not run.metadata["health"]


def test_a_public_arm_yields_by_the_commanded_compliance() -> None:
    """The Panda of the tests (its own URDF, gravity, its wrist joints light): 400 N m/rad on every joint, 4 N m on
    the shoulder, the elbow and the wrist, from 0.2 s to 1.2 s (measured: within 0.1 % and 0.2 %)."""
    robot = fj.load_model(DATA / "panda" / "panda.yaml")
    imp = fj.design_joint_impedance(robot, 400.0)
    for j in (1, 3, 5):
        torque = np.zeros(robot.n)
        torque[j] = 4.0
        run = fj.simulate(robot, imp, _push(robot, imp.q_d, torque, 0.2, 1.2))
        moved = run.q[-1] - run.q[int(0.19 * 3000)]
        assert abs(moved[j] / 0.01 - 1.0) < 0.02 and np.max(np.abs(np.delete(moved, j))) < 0.02 * abs(moved[j])


def _storage(robot: fj.FlexibleJointRobot, imp: fj.ImpedanceGains, run: fj.SimulationResult,
             rows: np.ndarray) -> np.ndarray:  # fmt: skip
    """The storage function at ``rows`` of a run (docs/impedance.md): kinetic energy of the links and of the shaped
    motors, the joints' elastic energy, gravity less its compensation, and the controller's potential on q_bar."""
    rb, K, T = robot.rigid_body, robot.K, robot.T
    K_inv, J_theta = np.linalg.inv(K), imp.lambda_J * K
    law = JointImpedanceController(robot, imp)
    out = np.empty(rows.size)
    for k, i in enumerate(rows):
        q, dq = run.q[i], run.dq[i]
        theta, dtheta = T @ run.theta_m[i], T @ run.dtheta_m[i]
        q_bar = law.static_link_position(theta)
        g_bar = rb.gravity(q_bar)
        U_bar = rb.potential_energy(q_bar) + 0.5 * g_bar @ K_inv @ g_bar
        e = q_bar - imp.q_d
        kinetic = 0.5 * dq @ rb.mass_matrix(q) @ dq + 0.5 * dtheta @ J_theta @ dtheta
        out[k] = kinetic + 0.5 * (theta - q) @ K @ (theta - q) + rb.potential_energy(q) - U_bar + 0.5 * e @ imp.K_q @ e
    return out


def test_the_storage_function_never_rises_by_more_than_the_external_work(arm: fj.FlexibleJointRobot) -> None:
    """Pushed by random link torques for 0.3 s, then released: S(t) - S(0) <= the work of the push (ideal sensors,
    no friction, 30 kHz: close to the continuous loop), S only falls after the release, and the balance
    dS/dt = dq^T tau_ext - dtheta^T D_theta dtheta - dDelta^T D dDelta holds to 0.1 % of the work (measured 0.07 %;
    0.13 % with a term of 2 % of K_q K^-1 g(q_bar) added to the law, which breaks the gradient structure)."""
    imp = fj.design_joint_impedance(arm, 800.0, 0.5)
    rng = np.random.default_rng(7)
    n, rate = arm.n, 30000.0
    amplitude, freq = rng.uniform(-8.0, 8.0, n), rng.uniform(1.0, 6.0, n)

    def tau_ext(t: np.ndarray) -> np.ndarray:
        on = ((t >= 0.05) & (t < 0.35))[:, None]
        return on * amplitude[None, :] * np.sin(2 * np.pi * freq[None, :] * (t[:, None] - 0.05))

    sc = Scenario("push", 0.6, lambda t: np.tile(imp.q_d, (t.size, 1)), tau_ext, imp.q_d.copy(), {"t_start": 0.05})
    ideal = Sensors(encoder_resolution=0.0, torque_noise=0.0, derivative="ideal")
    run = fj.simulate(arm, imp, sc, rate_hz=rate, substeps=2, friction=False, torque_limits=False,
                      sensors=ideal, compensation="none")  # fmt: skip
    rows = np.arange(0, run.t.size, 15)
    S = _storage(arm, imp, run, rows)
    # the result's energy terms are this storage function (computed here on its own), term by term summed
    np.testing.assert_allclose(run.energy[rows, 5], S, rtol=1e-9, atol=1e-9 * float(np.max(np.abs(S))))
    np.testing.assert_allclose(run.energy[:, :5].sum(axis=1), run.energy[:, 5], rtol=1e-12, atol=1e-12)
    power = np.einsum("ij,ij->i", run.dq, tau_ext(run.t))
    theta_dot = run.dtheta_m @ arm.T.T
    d_delta = theta_dot - run.dq
    loss = np.einsum("ij,jk,ik->i", theta_dot, imp.D_theta, theta_dot)
    loss += np.einsum("ij,jk,ik->i", d_delta, arm.D, d_delta)

    def integral(f: np.ndarray) -> np.ndarray:
        return np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(run.t))])[rows]

    work, dissipated = integral(power), integral(loss)
    scale = float(np.max(np.abs(work)))
    assert scale > 0.05  # the push did work [J]
    assert np.max(S - S[0] - work) < 1e-3 * scale
    after = run.t[rows] >= 0.35
    assert np.max(np.diff(S[after])) < 1e-6 * scale
    assert S[-1] < 0.5 * float(np.max(S))  # the damping took the energy out
    assert np.max(np.abs(S - S[0] - work + dissipated)) < 1e-3 * scale


def test_the_controller_file_round_trips(tmp_path: Path, arm: fj.FlexibleJointRobot) -> None:
    imp = fj.design_joint_impedance(arm, np.linspace(300.0, 600.0, arm.n), 0.8)
    back = fj.load_impedance(imp.save(tmp_path / "imp.json"), arm.n)
    for name in ("stiffness", "K_q", "D_theta", "q_d"):
        np.testing.assert_array_equal(getattr(back, name), getattr(imp, name))
    assert (back.damping_ratio, back.lambda_J, back.joints, back.model) == (0.8, imp.lambda_J, imp.joints, imp.model)
    (tmp_path / "bad.json").write_text('{"kind": "joint_impedance", "joints": ["a"], "stiffness": [[-1]]}')
    not_pd = r"bad\.json: stiffness: expected a positive definite matrix, got smallest eigenvalue -1$"
    with pytest.raises(fj.ModelFileError, match=not_pd):
        fj.load_impedance(tmp_path / "bad.json")
    (tmp_path / "gains.json").write_text('{"K_P": [[1]]}')
    other = (r"gains\.json: kind: expected 'joint_impedance' or 'cartesian_impedance' \(an impedance controller "
             r"file\), got None$")
    with pytest.raises(fj.ModelFileError, match=other):
        fj.load_impedance(tmp_path / "gains.json")


@pytest.mark.parametrize(
    ("stiffness", "zeta", "message"),
    [
        (2e4, 0.7, r"stiffness: expected a stiffness below the joints' own with the gravity gradient at q_d, "
                   r"K \+ dg/dq \(smallest eigenvalue 1\d{3}\.?\d* N m/rad\): no controller makes the arm stiffer "
                   r"than its joints, got 2e\+04 N m/rad"),
        ([500.0, 500.0], 0.7, r"stiffness: expected one value, 7 values \(one per joint\) or a 7 x 7 matrix "
                              r"\[N m/rad\], got 2 values"),
        (-5.0, 0.7, r"stiffness: expected a symmetric positive definite stiffness \[N m/rad\], got"),
        (500.0, 0.0, r"damping_ratio: expected a damping ratio in \(0, 10\], got 0\.0"),
        (500.0, float("nan"), r"damping_ratio: expected a damping ratio in \(0, 10\], got nan"),
    ],
)
def test_requests_no_controller_meets_are_named(
    arm: fj.FlexibleJointRobot, stiffness: object, zeta: float, message: str
) -> None:
    with pytest.raises(fj.DesignError, match=message):
        fj.design_joint_impedance(arm, stiffness, zeta)
