"""The predicted command noise (sampled loop, discrete Lyapunov equation) against simulations at rest."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

import flexjoint as fj
from flexjoint.cli import main
from flexjoint.design import command_noise, sampled_loop
from flexjoint.model import FlexibleJointRobot, Sensors

ARM_POSE = np.array([0.0, 0.5, 0.0, 0.8, 0.0, 0.4, 0.0])


def simulated_rms(
    robot: FlexibleJointRobot, gains: fj.Gains, q0: np.ndarray, sensors: Sensors | None = None
) -> np.ndarray:
    """Standard deviation of each motor command at rest, no friction, after 0.5 s of settling [N m]."""
    sc = fj.step(robot, amplitude=0.0, duration=2.0, q_start=q0)
    res = fj.simulate(robot, gains, sc, friction=False, sensors=sensors, torque_limits=False)
    return np.asarray(np.std(res.u_m[1500:], axis=0))


@pytest.mark.parametrize("design", ["testbed_mimo", "testbed_siso", "certified_testbed"])
def test_prediction_equals_the_simulated_noise_on_the_testbed(
    testbed: FlexibleJointRobot, design: str, request: pytest.FixtureRequest
) -> None:
    gains = request.getfixturevalue(design)  # the session's designs of the test-bed
    if design == "certified_testbed":
        gains = gains.gains
    cn = command_noise(testbed, gains)
    assert cn.stable and cn.rms_Nm is not None
    sim = simulated_rms(testbed, gains, np.zeros(2))
    np.testing.assert_allclose(cn.rms_Nm, sim, rtol=0.08)  # measured 1.7-2.8 %
    # the two sources add in variance
    assert cn.from_torque_sensors_Nm is not None and cn.from_encoders_Nm is not None
    np.testing.assert_allclose(cn.rms_Nm**2, cn.from_torque_sensors_Nm**2 + cn.from_encoders_Nm**2, rtol=1e-6)


@pytest.mark.parametrize("rule", ["paper", "default"])
def test_prediction_on_the_whole_arm(rule: str, arm: FlexibleJointRobot, arm_mimo: fj.Gains) -> None:
    """Within 20 % on every motor (issue 12), within 7 % where a motor's jitter spans the encoder quantum;
    above the simulation where it does not (quantisation is not white when the reading hardly changes)."""
    from flexjoint.design.budget import budget_design

    gains = arm_mimo if rule == "paper" else budget_design(arm).gains
    cn = command_noise(arm, gains, q_d=ARM_POSE)
    assert cn.rms_Nm is not None and cn.position_jitter_rad is not None
    sim = simulated_rms(arm, gains, ARM_POSE)
    ratio = cn.rms_Nm / sim
    np.testing.assert_allclose(ratio, 1.0, atol=0.2)  # measured: at most 15 % (the base motor)
    dithered = cn.position_jitter_rad >= 0.5 * arm.sensors.encoder_resolution
    assert dithered.sum() == 6 and not dithered[0]  # the base motor barely moves at rest
    # measured 0.1-5.5 %: a 2 s run is one realisation of the quantisation noise; over seeds 1-3 the
    # per-period and the compiled loop alike give 0.955-1.03 on these motors
    np.testing.assert_allclose(ratio[dithered], 1.0, atol=0.07)
    assert ratio[0] >= 1.0  # measured 1.14-1.15
    # with torque-sensor noise only, the model is exact up to sampling error
    torque_only = Sensors(encoder_resolution=0.0)
    cn_t = command_noise(arm, gains, q_d=ARM_POSE, sensors=torque_only)
    np.testing.assert_allclose(cn_t.rms_Nm, simulated_rms(arm, gains, ARM_POSE, torque_only), rtol=0.08)


def test_noise_scales_with_the_sensors(testbed: FlexibleJointRobot, testbed_mimo: fj.Gains) -> None:
    gains = testbed_mimo
    base = command_noise(testbed, gains, sensors=Sensors(encoder_resolution=0.0, torque_noise=0.02))
    double = command_noise(testbed, gains, sensors=Sensors(encoder_resolution=0.0, torque_noise=0.04))
    np.testing.assert_allclose(double.rms_Nm, 2.0 * base.rms_Nm, rtol=1e-9)  # type: ignore[operator]
    ideal = command_noise(testbed, gains, sensors=Sensors.ideal())
    np.testing.assert_allclose(ideal.rms_Nm, 0.0, atol=1e-12)
    # the robot's own sensors by default
    quiet = dataclasses.replace(testbed, sensors=Sensors(encoder_resolution=0.0, torque_noise=0.04))
    np.testing.assert_allclose(command_noise(quiet, gains).rms_Nm, double.rms_Nm, rtol=1e-12)  # type: ignore[arg-type]
    frac = base.fraction_of_limit()
    assert frac is not None
    np.testing.assert_allclose(frac, base.rms_Nm / 40.0)  # type: ignore[operator]


def test_the_sampled_loop_is_the_compiled_loop(testbed: FlexibleJointRobot, testbed_mimo: fj.Gains) -> None:
    """A small step with ideal sensors and no friction: the compiled loop's state (motor coordinates) follows
    the sampled linear model's ``x[k] - x_eq = (Phi + Gamma G M_x)^k (x[0] - x_eq)``, period by period."""
    gains = testbed_mimo
    amp = 1e-4  # gravity a sin(q) is linear to 1e-12 here
    sc = fj.step(testbed, amplitude=amp, t_start=0.0, duration=0.05)
    res = fj.simulate(testbed, gains, sc, sensors=Sensors.ideal(), friction=False, torque_limits=False, substeps=8,
                      smooth_substeps=None)  # fmt: skip
    A_s, *_ = sampled_loop(testbed, gains, sensors=Sensors.ideal())
    n = testbed.n
    A = A_s[: 4 * n, : 4 * n]  # ideal derivatives: no controller memory
    x = np.hstack([res.theta_m, res.dtheta_m, res.q, res.dq])
    q_d = np.full(n, amp)
    theta_d = q_d + np.linalg.solve(testbed.K, testbed.rigid_body.gravity(q_d))  # the plant's rest (eq. 39)
    x_eq = np.concatenate([testbed.transmission.T_inv @ theta_d, np.zeros(n), q_d, np.zeros(n)])
    e = x[0] - x_eq
    worst = 0.0
    for k in range(1, x.shape[0]):
        e = A @ e
        worst = max(worst, float(np.max(np.abs(x[k, 2 * n : 3 * n] - x_eq[2 * n : 3 * n] - e[2 * n : 3 * n]))))
    assert worst < 1e-7 * amp, worst  # measured 9e-10 amp: the kernel's RK4 error against the exact hold


def test_the_sampled_loop_with_filtered_derivatives_is_the_compiled_loop(
    testbed: FlexibleJointRobot, testbed_mimo: fj.Gains
) -> None:
    """The same with the derivative filters (no noise, no quantisation): the augmented state
    ``[x - x_eq; y[k-1] - y_eq]`` of the model follows the compiled loop's records."""
    gains = testbed_mimo
    amp = 1e-4
    sensors = Sensors(encoder_resolution=0.0, torque_noise=0.0)
    sc = fj.step(testbed, amplitude=amp, t_start=0.0, duration=0.05)
    res = fj.simulate(testbed, gains, sc, sensors=sensors, friction=False, torque_limits=False, substeps=8,
                      smooth_substeps=None)  # fmt: skip
    A_s, *_ = sampled_loop(testbed, gains, sensors=sensors)
    n = testbed.n
    x = np.hstack([res.theta_m, res.dtheta_m, res.q, res.dq])
    y = np.hstack([res.theta_m_measured, res.dtheta_m_estimated, res.tau_measured, res.dtau_estimated])
    q_d = np.full(n, amp)
    theta_d = q_d + np.linalg.solve(testbed.K, testbed.rigid_body.gravity(q_d))
    x_eq = np.concatenate([testbed.transmission.T_inv @ theta_d, np.zeros(n), q_d, np.zeros(n)])
    y_eq = np.concatenate([x_eq[:n], np.zeros(n), testbed.rigid_body.gravity(q_d), np.zeros(n)])
    e = np.concatenate([x[1] - x_eq, y[0] - y_eq])  # the kernel starts its filters at the true values
    worst = 0.0
    for k in range(2, x.shape[0]):
        e = A_s @ e
        worst = max(worst, float(np.max(np.abs(x[k, 2 * n : 3 * n] - x_eq[2 * n : 3 * n] - e[2 * n : 3 * n]))))
    assert worst < 1e-6 * amp, worst


def test_an_unstable_sampled_loop_has_no_noise_figure(testbed: FlexibleJointRobot, testbed_mimo: fj.Gains) -> None:
    cn = command_noise(testbed, testbed_mimo, rate_hz=100.0)
    assert not cn.stable and cn.rms_Nm is None and cn.fraction_of_limit() is None
    assert "unstable" in cn.text()
    with pytest.raises(fj.ValidationError, match=r"rate_hz: expected a positive controller rate \[Hz\], got -1"):
        command_noise(testbed, testbed_mimo, rate_hz=-1.0)


def _paper_rule(tmp_path) -> object:  # type: ignore[no-untyped-def]
    path = tmp_path / "paper.json"
    fj.design_mimo(fj.load_model("testbed-45")).save(path)
    return path


def test_design_and_certify_report_it(tmp_path, capsys: pytest.CaptureFixture[str]) -> None:  # type: ignore[no-untyped-def]
    path = tmp_path / "g.json"
    # the paper's rule as it is (--command-budget 0) breaks the budget, and the output says so
    assert main(["design", "testbed-45", "--command-budget", "0"]) == 0
    out = capsys.readouterr().out
    assert "Predicted command noise at rest" in out and "the command budget changed" not in out
    assert main(["certify", "testbed-45", "--gains", str(_paper_rule(tmp_path))]) == 0
    assert (
        "warning: predicted command noise above the budget (5 % of the torque limit) on motors m1 (7.9 %) and m2 "
        "(7.7 %): " in capsys.readouterr().out
    )
    # the default rule fits the budget and says what it changed
    assert main(["design", "testbed-45", "-o", str(path)]) == 0
    out = capsys.readouterr().out
    assert "Predicted command noise at rest" in out and "warning: predicted command noise" not in out
    assert "the command budget changed mode 1 [j4, j5]: damping ratio lowered to 0.72" in out
    assert "(motor m1 would command 7.9 % of its torque limit in sensor noise)" in out
    assert "command_noise" not in json.loads(path.read_text())  # the gains file holds gains only
    assert main(["design", "testbed-45", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert [m["motor"] for m in data["command_noise"]["motors"]] == ["m1", "m2"]
    assert main(["certify", "testbed-45", "--gains", str(path), "--json"]) == 0
    cert = json.loads(capsys.readouterr().out)
    m1 = cert["command_noise"]["motors"][0]
    assert m1["fraction_of_limit"] == pytest.approx(m1["rms_Nm"] / 40.0)


def test_the_budget_fitter(testbed: FlexibleJointRobot, testbed_mimo: fj.Gains) -> None:
    """BudgetFitter: no budget keeps the rule; a budget lowers the damping of the mode that drives the noise
    first, and the noise then holds; an impossible budget ends at the floors and says so; a sampled-unstable
    design is refused (or slowed) as the moves allow."""
    from flexjoint.design.budget_fitter import DAMPING_RATIO_FLOOR, BudgetFitter, FitConfig, Move

    modes = testbed_mimo.modes
    f0 = [m.locked_hz for m in modes]
    groups = [0] * len(modes)

    def design_at(speed_factors, damping_ratios):  # type: ignore[no-untyped-def]
        bw = [v * f for v, f in zip(speed_factors, f0, strict=True)]
        return fj.design_mimo(testbed, bandwidth_hz=bw, damping_ratio=list(damping_ratios))

    def fit(config: FitConfig, start: float = 1.0):  # type: ignore[no-untyped-def]
        return BudgetFitter(testbed, design_at, f0, groups, config).fit([start, start], [1.0, 1.0])

    free = fit(FitConfig(None))
    assert free.met and free.speed_factors == (1.0, 1.0) and free.damping_ratios == (1.0, 1.0) and free.slowed == ()
    fitter = BudgetFitter(testbed, design_at, f0, groups, FitConfig(0.05))
    fitted = fitter.with_sources(fitter.fit([1.0, 1.0], [1.0, 1.0]))
    assert fitted.met and fitted.softened == (1,) and fitted.slowed == () and fitted.damping_ratios[1] == 1.0
    assert fitted.noise is not None and fitted.start_noise is not None
    frac, start = fitted.noise.fraction_of_limit(), fitted.start_noise.fraction_of_limit()
    assert frac is not None and start is not None and float(np.max(frac)) <= 0.05 < float(np.max(start))
    assert fitted.noise.from_torque_sensors_Nm is not None  # sources split on request
    (line,) = fitted.changes(testbed)
    assert line.startswith("the command budget changed mode 1 [j4, j5]: damping ratio lowered to 0.72")
    tight = fit(FitConfig(1e-4, speed_factor_floor=0.5))
    assert not tight.met and all(v >= 0.5 for v in tight.speed_factors) and tight.softened
    assert all(z >= DAMPING_RATIO_FLOOR for z in tight.damping_ratios)
    worst = tight.worst_motor()
    assert worst is not None and worst[1] > 1e-4
    fast = fit(FitConfig(None, moves=(Move.SOFTEN, Move.SLOW, Move.EXPLORE)), start=4.0)
    assert not fast.met and fast.noise is not None and not fast.noise.stable
    slowed = fit(FitConfig(None), start=4.0)
    assert slowed.met and slowed.noise is not None and slowed.noise.stable and slowed.slowed


def test_budget_fit_s_former_attribute_names_still_read_with_a_warning(testbed: FlexibleJointRobot) -> None:
    from flexjoint.design.budget_fitter import BudgetFitter, FitConfig

    f0 = [m.locked_hz for m in fj.design_mimo(testbed).modes]

    def design_at(speed_factors, damping_ratios):  # type: ignore[no-untyped-def]
        bw = [v * f for v, f in zip(speed_factors, f0, strict=True)]
        return fj.design_mimo(testbed, bandwidth_hz=bw, damping_ratio=list(damping_ratios))

    old = BudgetFitter(testbed, design_at, f0, [0, 0], FitConfig(0.05)).fit([1.0, 1.0], [1.0, 1.0])
    with pytest.warns(DeprecationWarning, match=r"^BudgetFit\.speeds is deprecated, use BudgetFit\.speed_factors$"):
        assert old.speeds == old.speed_factors
    with pytest.warns(DeprecationWarning, match=r"^BudgetFit\.dampings is deprecated"):
        assert old.dampings == old.damping_ratios
    with pytest.warns(DeprecationWarning, match=r"^BudgetFit\.start_dampings is deprecated"):
        assert old.start_dampings == old.start_damping_ratios == (1.0, 1.0)
