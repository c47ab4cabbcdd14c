"""Designs that respect the actuators: the default rule within the command budget, the simulated peak
command, and the certified design free of saturation on its reference scenario (issue 12)."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

import flexjoint as fj
from cli_runner import CliDesign
from flexjoint.cli import main
from flexjoint.design.budget import DEFAULT_COMMAND_BUDGET, budget_design
from flexjoint.model import FlexibleJointRobot
from flexjoint.reports.actuators import actuator_facts, command_peaks, saturation_check
from flexjoint.reports.metrics import motor_metrics
from flexjoint.simulation.scenario import make_scenario, reference_scenario
from flexjoint.stability.linear import DAMPING_WARNING, least_damped


def _limited(robot: FlexibleJointRobot, limit: float) -> FlexibleJointRobot:
    motors = dataclasses.replace(robot.motors, torque_limit=np.full(robot.n, limit))
    return dataclasses.replace(robot, motors=motors)


@pytest.mark.parametrize("name", fj.available_models())
def test_the_default_rule_fits_every_built_in_robot(name: str) -> None:
    """Within the budget; its least-damped mode at q_d at least 0.3 or reported as such."""
    robot = fj.load_model(name)
    fit = budget_design(robot)
    assert fit.met and fit.noise is not None
    frac = fit.noise.fraction_of_limit()
    assert frac is not None and float(np.max(frac)) <= DEFAULT_COMMAND_BUDGET
    # the paper's rule as it is breaks the budget on both: the fitter changed something and says what
    start = fit.start_noise.fraction_of_limit() if fit.start_noise is not None else None
    assert start is not None and float(np.max(start)) > DEFAULT_COMMAND_BUDGET
    assert fit.changes(robot) and all(line.startswith("the command budget changed mode") for line in fit.changes(robot))
    assert fit.gains is not None and fit.gains.design["command_budget_met"] is True
    for d in least_damped(robot, fit.gains):
        assert d.poorly_damped == (d.damping_ratio < DAMPING_WARNING)
    (at_q_d, *_) = least_damped(robot, fit.gains)
    assert at_q_d.damping_ratio >= DAMPING_WARNING


def test_the_budget_design_errors(testbed: FlexibleJointRobot, testbed_mimo: fj.Gains) -> None:
    with pytest.raises(
        fj.DesignError, match=r"command_budget: expected a share of the torque limit in \(0, 1\), got 1.5"
    ):
        budget_design(testbed, command_budget=1.5)
    with pytest.raises(fj.DesignError, match=r"method: expected 'mimo' or 'siso', got 'pid'"):
        budget_design(testbed, method="pid")
    with pytest.raises(fj.DesignError, match=r"coupled: expected the MIMO design, got method 'siso'"):
        budget_design(testbed, method="siso", coupled=True)
    # no budget: the paper's rule unchanged
    plain = budget_design(testbed, command_budget=None)
    assert plain.gains is not None and np.array_equal(plain.gains.K_T, testbed_mimo.K_T)


def test_command_peaks_are_the_simulated_commands(
    testbed: FlexibleJointRobot, arm: FlexibleJointRobot, testbed_mimo: fj.Gains
) -> None:
    gains = testbed_mimo
    assert reference_scenario(testbed) == "trajectory"
    assert reference_scenario(arm) == "point_to_point"
    p = command_peaks(testbed, gains, "trajectory", duration=0.5)
    res = fj.simulate(testbed, gains, make_scenario("trajectory", testbed, duration=0.5), compensation="observer")
    rows = motor_metrics(res)
    np.testing.assert_allclose(p.peak_Nm, [r["peak_command_Nm"] for r in rows])
    assert p.saturated() == [] and saturation_check(testbed, "trajectory", duration=0.5)(gains) is None
    frac = p.fraction_of_limit()
    assert frac is not None and np.allclose(frac, p.peak_Nm / 40.0)
    assert json.loads(json.dumps(p.to_dict()))["motors"][0]["motor"] == "m1"
    # a limit below the holding torque clips: the check names the motor and the share of periods
    weak = _limited(testbed, 2.0)
    q = command_peaks(weak, gains, "trajectory", duration=0.5)
    assert q.saturated() and np.all(q.peak_Nm <= 2.0 + 1e-12)
    why = saturation_check(weak, "trajectory", duration=0.5)(gains)
    assert why is not None and why.startswith("it saturates on trajectory: motor m") and "% of the periods" in why


def test_the_check_keeps_the_peaks_of_the_law_it_simulated_last(
    testbed: FlexibleJointRobot, testbed_mimo: fj.Gains, testbed_siso: fj.Gains
) -> None:
    """A design's report reuses its saturation test's run: the same control law (another record in ``design``)
    gives those peaks, equal to a new simulation's; another law, or no run yet, gives none."""
    check = saturation_check(testbed, "trajectory", duration=0.5)
    assert check.peaks_of(testbed_mimo) is None
    assert check(testbed_mimo) is None
    kept = check.peaks_of(dataclasses.replace(testbed_mimo, design={"another": "record"}))
    assert kept is not None and kept.scenario == "trajectory"
    fresh = command_peaks(testbed, testbed_mimo, "trajectory", duration=0.5)
    assert np.array_equal(kept.peak_Nm, fresh.peak_Nm) and np.array_equal(kept.saturation_pct, fresh.saturation_pct)
    assert check.peaks_of(testbed_siso) is None
    assert check.peaks_of(dataclasses.replace(testbed_mimo, lambda_J=2.0 * testbed_mimo.lambda_J)) is None
    facts = actuator_facts(testbed, testbed_mimo, scenario="trajectory", peaks=kept)
    assert facts.peaks is kept


def test_certified_design_keeps_off_the_torque_limit(
    testbed: FlexibleJointRobot, certified_testbed: fj.CertifiedDesign
) -> None:
    """accept: the first candidate in order of the objective that passes is chosen, a rejection moves at least
    10 % slower and names the torque limit; when every candidate is rejected the result says so."""
    calls: list[float] = []

    def reject_first(g: fj.Gains) -> str | None:
        calls.append(fj.certify(testbed, g).decay_rate)
        return "it saturates on test: motor m1" if len(calls) == 1 else None

    free = certified_testbed
    chosen = fj.certified_design(testbed, accept=reject_first)
    assert len(calls) == 2 and chosen.saturation_free is True
    assert chosen.limited_by.startswith("the torque limit: a faster certified design it saturates on test")
    assert chosen.certificate.certified and chosen.certificate.decay_rate < free.certificate.decay_rate
    never = fj.certified_design(testbed, accept=lambda g: "it saturates on test: motor m2")
    assert never.saturation_free is False and never.limited_by.startswith("NOT free of saturation")
    assert never.gains.design["saturation_free"] is False


@pytest.mark.slow
@pytest.mark.parametrize(("name", "scenario"), [("testbed-45", "trajectory"), ("medical-7dof", "point_to_point")])
def test_certified_designs_run_on_the_robot(name: str, scenario: str, cli_design: CliDesign) -> None:
    """Issue 12, done when #1: `design --certified` then `simulate` (default sensors, friction with observer):
    no motor clipped, command noise at most 10 % of each limit."""
    run, path = cli_design(name, "--certified")  # flexjoint design NAME --certified -o g.json
    assert run.code == 0, run.err
    robot = fj.load_model(name)
    res = fj.simulate(
        robot, fj.load_gains(path, robot.n), make_scenario(scenario, robot), compensation="observer", seed=0
    )
    for row, lim in zip(motor_metrics(res), robot.motors.torque_limit, strict=True):
        assert row["saturation_pct"] == 0.0, row
        assert row["noise_command_Nm"] <= 0.10 * lim, row


def test_the_default_rule_on_a_third_party_arm() -> None:
    """bullet3's KUKA iiwa URDF with equal joint stiffness and 12 N m wrist limits: the paper's rule makes the
    last joint's loop (356 Hz natural) unstable at 3 kHz and, slowed for that, breaks the budget; the fitted rule
    keeps every motor within it (the grid search raises that light mode's damping and slows it), is certified,
    and clips no motor on the point-to-point motion."""
    from pathlib import Path

    robot = fj.load_model(Path(__file__).parent / "data" / "iiwa" / "iiwa.yaml")
    paper = fj.command_noise(robot, fj.design_mimo(robot))
    assert not paper.stable
    fit = budget_design(robot)
    assert fit.met and fit.gains is not None and fit.noise is not None
    frac = fit.noise.fraction_of_limit()
    assert frac is not None and float(np.max(frac)) <= DEFAULT_COMMAND_BUDGET
    assert fit.damping_ratios[6] > 1.0 and fit.speed_factors[6] < 1.0  # the light last joint: more damped, slower
    assert any("mode 7 [lbr_iiwa_joint_7]: damping ratio raised to 1.40" in line for line in fit.changes(robot))
    assert fj.certify(robot, fit.gains).certified
    assert command_peaks(robot, fit.gains, duration=2.0).saturated() == []


def test_bad_scenario_and_budget_options_are_one_line(
    capsys: pytest.CaptureFixture[str], tmp_path, testbed_mimo: fj.Gains
) -> None:  # type: ignore[no-untyped-def]
    assert main(["design", "testbed-45", "--certified", "--scenario", "walk"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (
        "flexjoint: error: --scenario: expected one of ['disturbance', 'hold', 'point_to_point', 'step', 'trajectory'] "
        "or none, got 'walk'"
    )
    path = tmp_path / "g.json"
    testbed_mimo.save(path)
    assert main(["certify", "testbed-45", "--gains", str(path), "--scenario", "walk"]) == 2
    assert "--scenario: expected one of" in capsys.readouterr().err
    assert main(["compare", "testbed-45", "--command-budget", "2"]) == 2
    assert capsys.readouterr().err.strip() == (
        "flexjoint: error: --command-budget: expected a share of the torque limit in [0, 1) (0 for none), got 2.0"
    )
    # the simulated peak is in design --json and certify --json
    assert main(["certify", "testbed-45", "--gains", str(path), "--json"]) == 0
    peaks = json.loads(capsys.readouterr().out)["command_peaks"]
    assert peaks["scenario"] == "trajectory" and [m["motor"] for m in peaks["motors"]] == ["m1", "m2"]
    assert main(["design", "testbed-45", "--scenario", "none", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["command_peaks"] is None


def test_the_actuator_facts_are_the_lines_design_prints(
    capsys: pytest.CaptureFixture[str], testbed: FlexibleJointRobot
) -> None:
    """The library builds the text; ``flexjoint design`` prints it after the design page."""
    result = fj.design(testbed)
    facts = actuator_facts(testbed, result.gains, None, "none")
    lines = facts.lines(result.notes, result.command_budget)
    assert main(["design", "testbed-45", "--scenario", "none"]) == 0
    out = capsys.readouterr().out
    assert out.endswith("\n" + "\n".join(lines) + "\n")
    assert lines[0] == "" and result.notes[0] in lines
    assert lines[-1] == "peak command: not simulated (--scenario none)"
    assert facts.to_dict()["command_peaks"] is None and facts.peaks is None
    # over a budget: one warning, naming every motor over it and its share
    strict = facts.lines((), 0.001)
    (warned,) = [ln for ln in strict if ln.startswith("warning: predicted command noise")]
    assert warned.startswith("warning: predicted command noise above the budget (0.1 % of the torque limit) on motors "
                             "m1 (3.4 %) and m2 (3.2 %): ")  # fmt: skip
    assert not any(ln.startswith("warning: predicted command noise") for ln in lines)


def test_each_problem_is_one_line_naming_everything_it_affects(
    testbed: FlexibleJointRobot, testbed_mimo: fj.Gains
) -> None:
    """Poorly damped modes at two places, two clipped motors: one warning each, naming every place and motor (the
    per-place and per-motor warnings repeated the same sentence)."""
    from dataclasses import replace

    from flexjoint.reports.actuators import CommandPeaks

    facts = actuator_facts(testbed, testbed_mimo, None, "none")
    (d,) = facts.damped
    poor = [replace(d, damping_ratio=0.2), replace(d, where="the worst case of group [j4, j5]", damping_ratio=0.1)]
    peaks = CommandPeaks("trajectory", 1.0, np.array([5.0, 5.0]), np.array([3.7, 15.73]), np.array([5.0, 5.0]))
    warnings = [ln for ln in replace(facts, damped=poor, peaks=peaks).lines() if ln.startswith("warning:")]
    assert len(warnings) == 2
    assert warnings[0].startswith(f"warning: modes damped below 0.3 at q_d ({d.frequency_hz:.3g} Hz, 0.20) and at the "
                                  f"worst case of group [j4, j5] ({d.frequency_hz:.3g} Hz, 0.10): gravity, the "
                                  "non-proportional damping")  # fmt: skip
    assert warnings[1] == ("warning: motors m1 and m2 are clipped at their torque limits in 3.70 % and 15.73 % of the "
                           "periods of trajectory: the certificate assumes no saturation")  # fmt: skip
    one = replace(peaks, saturation_pct=np.array([0.0, 2.5]))
    assert replace(facts, peaks=one).lines()[-1] == ("warning: motor m2 is clipped at its torque limit in 2.50 % of "
                                                     "the periods of trajectory: the certificate assumes no saturation")


def test_a_design_note_on_a_warned_problem_is_folded_into_the_warning(
    testbed: FlexibleJointRobot, testbed_mimo: fj.Gains
) -> None:
    """The rule's note that it cannot meet the budget and the facts' warning naming the motors over it were two
    lines on one problem: the warning says both, the note is left out; other notes stay."""
    gains = dataclasses.replace(testbed_mimo, design={**testbed_mimo.design, "command_budget_met": False})
    facts = actuator_facts(testbed, gains, None, "none")
    note = ("warning: the bandwidth rule cannot keep the predicted command noise within 0 % of the torque limits "
            "(motor m1: 3.4 %): lowering the damping to 0.31 and the speed no longer lowers it")  # fmt: skip
    lines = facts.lines(("the command budget changed mode 1 [j4, j5]: ...", note), 0.001)
    warnings = [ln for ln in lines if ln.startswith("warning:")]
    assert warnings == ["warning: predicted command noise above the budget (0.1 % of the torque limit) on motors m1 "
                        "(7.9 %) and m2 (7.7 %): the bandwidth rule fitted to it cannot lower it further (the damping "
                        "to 0.31, then the speed); the sensors' noise reaches the motor through the position, torque "
                        "and torque-rate feedback"]  # fmt: skip
    assert "the command budget changed mode 1 [j4, j5]: ..." in lines
    assert note in facts.lines((note,), None)  # no budget check: the note is the only word on it
