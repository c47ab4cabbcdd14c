"""The motor-command metrics (RMS, peak, white-noise part, saturation) on synthetic signals, the paper's
claims from the metrics, and both in ``simulate --json`` and ``compare``."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

import flexjoint as fj
from flexjoint.cli import main
from flexjoint.model import FlexibleJointRobot, make_group
from flexjoint.reports import check_claims, motor_metrics
from flexjoint.simulation import SimulationResult

DT = 1.0 / 3000.0


def commands(u: np.ndarray, limit: list[float] | None) -> SimulationResult:
    N, n = u.shape
    return SimulationResult(np.arange(N) * DT, {"u_m": u}, tuple(f"j{k}" for k in range(n)), {"torque_limit_Nm": limit})


def test_the_definitions_on_a_smooth_command_with_white_noise() -> None:
    rng = np.random.default_rng(0)
    t = np.arange(30000) * DT
    smooth = 5.0 * np.sin(2 * np.pi * 2.0 * t)  # holds and moves the load
    sigma = 0.3
    u = np.stack([smooth + rng.normal(0.0, sigma, t.size), np.clip(smooth, -4.0, 4.0)], axis=1)
    m1, m2 = motor_metrics(commands(u, [40.0, 4.0]))
    assert (m1["motor"], m2["motor"]) == ("m1", "m2")
    assert m1["rms_command_Nm"] == pytest.approx(np.sqrt(25.0 / 2 + sigma**2), rel=0.01)
    assert m1["peak_command_Nm"] == pytest.approx(np.max(np.abs(u[:, 0])))
    assert m1["noise_command_Nm"] == pytest.approx(sigma, rel=0.02)  # the white part only
    assert m1["saturation_pct"] == 0.0
    # the clipped, noise-free command: no noise, clipped where |5 sin| > 4
    # a smooth signal leaks only its step per sample: at most A omega dt / 2 = 0.01 N m here
    assert m2["noise_command_Nm"] <= 5.0 * 2 * np.pi * 2.0 * DT / 2
    assert m2["peak_command_Nm"] == 4.0
    expected = 100.0 * np.mean(np.abs(smooth) >= 4.0)
    assert m2["saturation_pct"] == pytest.approx(expected, abs=1e-9) and 35.0 < expected < 45.0


def test_no_limit_no_saturation_figure() -> None:
    (m,) = motor_metrics(commands(np.ones((10, 1)), None))
    assert m["saturation_pct"] is None and m["noise_command_Nm"] == 0.0 and m["rms_command_Nm"] == 1.0


def test_claims_come_from_the_metrics(testbed: FlexibleJointRobot) -> None:
    def rows(ripple5: float, response4: float, error4: float) -> list[dict[str, float | str | None]]:
        return [
            {"joint": "j4", "rms_torque_ripple_Nm": 1.0, "torque_response_s": response4, "rms_error_rad": error4},
            {"joint": "j5", "rms_torque_ripple_Nm": ripple5, "torque_response_s": 1.0, "rms_error_rad": 1.0},
        ]

    c1, c2, c3 = check_claims(testbed, rows(0.2, 0.1, 0.01), rows(0.1, 0.12, None))  # type: ignore[arg-type]
    assert (c1.joint, c1.metric, c1.siso, c1.mimo, c1.holds) == ("j5", "rms_torque_ripple_Nm", 0.2, 0.1, True)
    assert c1.relative == pytest.approx(0.5) and "holds; MIMO 0.1 vs SISO 0.2 N m (+50.0 %)" in c1.sentence()
    assert (c2.joint, c2.holds) == ("j4", False) and c2.relative == pytest.approx(-0.2)
    assert c3.holds is None and "not measurable" in c3.sentence()


def test_the_paper_joints_of_another_robot(testbed: FlexibleJointRobot) -> None:
    g = testbed.groups[0]
    renamed = FlexibleJointRobot(
        "renamed", ("a", "b"), (make_group(["a", "b"], ["a", "b"], g.stiffness, g.damping, "differential"),),
        testbed.motors, testbed.rigid_body,
    )  # fmt: skip
    assert fj.reports.claims.paper_joints(renamed) == ("a", "b")
    single = FlexibleJointRobot(
        "uncoupled", ("a", "b"),
        (make_group(["a"], ["a", "b"], 3000.0, 3.0), make_group(["b"], ["a", "b"], 2000.0, 1.0)),
        testbed.motors, testbed.rigid_body,
    )  # fmt: skip
    assert check_claims(single, [], []) == []


def test_simulate_json_has_the_motors(tmp_path, capsys: pytest.CaptureFixture[str]) -> None:  # type: ignore[no-untyped-def]
    gains = tmp_path / "g.json"
    assert main(["design", "testbed-45", "-o", str(gains)]) == 0
    capsys.readouterr()
    code = main(["simulate", "testbed-45", "--gains", str(gains), "--duration", "0.3", "--json", "-o", str(tmp_path)])
    data = json.loads(capsys.readouterr().out)
    assert code == 0 and [m["motor"] for m in data["motors"]] == ["m1", "m2"]
    assert set(data["motors"][0]) == {"motor", *fj.reports.MOTOR_METRICS}
    res = fj.load_result(tmp_path / "result.npz")
    assert data["motors"] == json.loads(json.dumps(motor_metrics(res)))
    assert (tmp_path / "commands.png").exists() and (tmp_path / "motors.json").exists()


def test_compare_reports_commands_and_claims(testbed: FlexibleJointRobot, tmp_path) -> None:  # type: ignore[no-untyped-def]
    cmp = fj.compare(testbed, duration=0.5)
    data = cmp.to_dict()
    assert [(m["controller"], m["motor"]) for m in data["motors"]] == [
        (c, m) for c in ("SISO", "MIMO", "MIMO-certified") for m in ("m1", "m2")
    ]
    assert [c["claim"] for c in data["claims"]] == [text for text, *_ in fj.reports.claims.CLAIMS]
    for c in data["claims"]:
        siso = next(r for r in cmp.metrics["SISO"] if r["joint"] == c["joint"])[c["metric"]]
        mimo = next(r for r in cmp.metrics["MIMO"] if r["joint"] == c["joint"])[c["metric"]]
        assert (c["siso"], c["mimo"], c["holds"]) == (siso, mimo, mimo < siso)
    text = cmp.write_report(tmp_path / "r").read_text()
    assert "## Motor commands" in text and "## The paper's claims" in text and "![commands](commands.png)" in text
    assert json.loads((tmp_path / "r" / "metrics.json").read_text())["claims"] == json.loads(json.dumps(data["claims"]))


def test_saturation_is_counted_in_a_run(testbed: FlexibleJointRobot) -> None:
    """A low torque limit: the metric equals the share of periods at the limit, and the run records the limit."""
    low = dataclasses.replace(testbed, motors=dataclasses.replace(testbed.motors, torque_limit=np.array([1.0, 1.0])))
    res = fj.simulate(low, fj.design_mimo(low), fj.trajectory(low, amplitude=0.3, duration=0.5))
    assert res.metadata["torque_limit_Nm"] == [1.0, 1.0]
    m1, _ = motor_metrics(res)
    assert m1["peak_command_Nm"] == 1.0 and 0.0 < m1["saturation_pct"] < 100.0
    assert m1["saturation_pct"] == pytest.approx(100.0 * np.mean(np.abs(res.u_m[:, 0]) == 1.0))
