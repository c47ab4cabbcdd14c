"""The command line's scenarios: ``--amplitude`` and ``--move-time`` reach the built-in scenario of ``simulate``,
``design``, ``certify`` and ``compare``; ``--reference`` is the scenario of ``design``'s and ``certify``'s peak
command and of ``design --certified``'s saturation test; bad values are one line and exit code 2."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import flexjoint as fj
from cli_runner import Cli
from flexjoint.reports.actuators import command_peaks
from test_cli_model import assert_one_error_line
from test_scenarios_checks import write_reference


@pytest.fixture(scope="module")
def gains_file(tmp_path_factory: pytest.TempPathFactory, testbed_mimo: fj.Gains) -> Path:
    path = tmp_path_factory.mktemp("gains") / "g.json"
    testbed_mimo.save(path)
    return path


@pytest.fixture(scope="module")
def refs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    folder = tmp_path_factory.mktemp("refs")
    return {
        "clip": write_reference(folder / "clip.csv", 0.1, 5.0),
        "calm": write_reference(folder / "calm.csv", 0.05, 1.0),
    }


def test_simulate_moves_as_asked(cli: Cli, gains_file: Path, tmp_path: Path) -> None:
    """The run's q_d ends at the amplitude asked, reached after the move time asked."""
    out = tmp_path / "run"
    run = ("simulate", "testbed-45", "--gains", str(gains_file))
    code, _, err = cli(*run, "--scenario", "trajectory", "--amplitude", "0.04,-0.03", "--move-time", "0.2",
                       "--duration", "0.4", "-o", str(out))  # fmt: skip
    assert code == 0, err
    res = fj.load_result(out / "result.npz")
    np.testing.assert_allclose(res.q_d[-1], [0.04, -0.03], atol=1e-12)
    moving = np.flatnonzero(np.any(np.abs(np.diff(res.q_d, axis=0)) > 0.0, axis=1))
    assert res.t[moving[0]] == pytest.approx(0.05, abs=1e-3)  # t_start
    assert res.t[moving[-1] + 1] == pytest.approx(0.25, abs=1e-3)  # t_start + move time
    # point_to_point: one amplitude for every joint, out with alternating signs (after the first rest of 0.5 s)
    code, _, err = cli(*run, "--scenario", "point_to_point", "--amplitude", "0.03", "--move-time", "0.1",
                       "--duration", "0.8", "-o", str(tmp_path / "p2p"))  # fmt: skip
    assert code == 0, err
    res = fj.load_result(tmp_path / "p2p" / "result.npz")
    np.testing.assert_allclose(np.max(res.q_d, axis=0), [0.03, 0.0], atol=1e-12)
    np.testing.assert_allclose(np.min(res.q_d, axis=0), [0.0, -0.03], atol=1e-12)


def test_design_and_certify_simulate_the_moves_asked(
    cli: Cli, gains_file: Path, testbed: fj.FlexibleJointRobot, testbed_mimo: fj.Gains
) -> None:
    """The peak command printed is the library's on the scenario with those moves (same seed, same run)."""
    want = command_peaks(testbed, testbed_mimo, fj.trajectory(testbed, amplitude=0.05, move_time=0.3))
    code, out, err = cli("certify", "testbed-45", "--gains", str(gains_file), "--amplitude", "0.05", "--move-time",
                         "0.3", "--json")  # fmt: skip
    assert code == 0, err
    got = [m["peak_command_Nm"] for m in json.loads(out)["command_peaks"]["motors"]]
    np.testing.assert_array_equal(got, want.peak_Nm)
    default = json.loads(cli("certify", "testbed-45", "--gains", str(gains_file), "--json").out)["command_peaks"]
    assert [m["peak_command_Nm"] for m in default["motors"]] != got  # not the default move
    code, out, err = cli("design", "testbed-45", "--method", "siso", "--amplitude", "0.05", "--move-time", "0.3",
                         "--json")  # fmt: skip
    assert code == 0, err
    siso = fj.design(testbed, method="siso").gains
    want = command_peaks(testbed, siso, fj.trajectory(testbed, amplitude=0.05, move_time=0.3))
    np.testing.assert_array_equal([m["peak_command_Nm"] for m in json.loads(out)["command_peaks"]["motors"]],
                                  want.peak_Nm)  # fmt: skip


def test_compare_moves_as_asked(cli: Cli, tmp_path: Path) -> None:
    code, out, err = cli("compare", "testbed-45", "-o", str(tmp_path / "report"), "--no-certified", "--duration",
                         "0.4", "--amplitude", "0.05", "--move-time", "0.25", "--json")  # fmt: skip
    assert code == 0, err
    scenario = json.loads(out)["settings"]["scenario"]
    assert scenario["name"] == "trajectory" and scenario["move_time"] == 0.25 and scenario["duration"] == 0.4
    assert scenario["amplitude"] == [0.05, 0.05]


def test_certify_checks_the_reference_for_saturation(cli: Cli, gains_file: Path, refs: dict[str, Path]) -> None:
    code, out, err = cli("certify", "testbed-45", "--gains", str(gains_file), "--reference", str(refs["clip"]))
    assert code == 0, err
    assert "Peak command on reference (1 s, simulated with friction and the observer)" in out
    clipped = [ln for ln in out.splitlines() if ln.startswith("warning: motor") and "clipped" in ln]  # one line
    assert len(clipped) == 1 and clipped[0].endswith("% of the periods of reference: the certificate assumes no "
                                                     "saturation")  # fmt: skip
    assert "along the reference (50 configurations)" in out  # and still linearised along it
    code, out, _ = cli("certify", "testbed-45", "--gains", str(gains_file), "--reference", str(refs["calm"]))
    assert code == 0 and "Peak command on reference" in out and "clipped at" not in out
    code, out, _ = cli("certify", "testbed-45", "--gains", str(gains_file), "--reference", str(refs["clip"]),
                       "--scenario", "none")  # fmt: skip
    assert code == 0 and "peak command: not simulated (--scenario none)" in out and "along the reference" in out


def test_design_certified_refuses_designs_that_clip_on_the_reference(cli: Cli, refs: dict[str, Path]) -> None:
    code, out, err = cli("design", "testbed-45", "--certified", "--reference", str(refs["clip"]))
    assert code == 0, err
    assert "limited by NOT free of saturation: every certified design tried it saturates on reference: motor m" in out
    assert "Peak command on reference (1 s" in out


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["simulate", "--amplitude", "nan"], "--amplitude: expected one finite amplitude [rad], or 2, one per joint "
         "(j4, j5), got 'nan'"),
        (["simulate", "--amplitude", "0.1,0.2,0.3"], "--amplitude: expected one finite amplitude [rad], or 2, one per "
         "joint (j4, j5), got '0.1,0.2,0.3'"),
        (["simulate", "--amplitude", "a"], "--amplitude: expected numbers separated by ',', got 'a'"),
        (["simulate", "--move-time", "0.5"], "--move-time: expected a scenario that takes it (trajectory, "
         "point_to_point), got --scenario step"),
        (["simulate", "--scenario", "trajectory", "--move-time", "0"], "--move-time: expected a positive time [s], "
         "got 0.0"),
        (["simulate", "--scenario", "disturbance", "--amplitude", "0.1"], "--amplitude: expected a scenario that takes "
         "it (step, trajectory, point_to_point), got --scenario disturbance"),
        (["simulate", "--reference", "REF", "--amplitude", "0.1"], "--amplitude: expected a built-in scenario's option "
         "(the reference CSV is the motion), got --reference"),
        (["certify", "--scenario", "none", "--amplitude", "0.1"], "--amplitude: expected a scenario that takes it "
         "(step, trajectory, point_to_point), got --scenario none"),
        (["certify", "--move-time", "-1"], "--move-time: expected a positive time [s], got -1.0"),
        (["certify", "--reference", "REF", "--scenario", "step"], "--reference: expected no --scenario with it (the "
         "reference is the scenario), got --scenario step"),
        (["design", "--reference", "REF", "--scenario", "none"], "--reference: expected no --scenario with it (the "
         "reference is the scenario), got --scenario none"),
        (["design", "--amplitude", "1e5"], "q_start + amplitude: expected joint j4 within its limits"),
        (["compare", "--move-time", "inf"], "--move-time: expected a positive time [s], got inf"),
    ],
)
def test_bad_moves_are_one_line(
    cli: Cli, gains_file: Path, refs: dict[str, Path], tmp_path: Path, argv: list[str], message: str
) -> None:
    command, *rest = argv
    rest = [str(refs["calm"]) if a == "REF" else a for a in rest]
    extra = {"simulate": ["--gains", str(gains_file)], "certify": ["--gains", str(gains_file)], "design": [],
             "compare": ["-o", str(tmp_path / "never")]}[command]  # fmt: skip
    code, out, err = cli(command, "testbed-45", *extra, *rest)
    assert code == 2
    assert message in assert_one_error_line(out, err)
    assert not (tmp_path / "never").exists()


def test_the_help_shows_the_options_and_an_example(cli: Cli) -> None:
    for command in ("simulate", "design", "certify", "compare"):
        text = " ".join(cli(command, "--help").out.split())
        assert "--amplitude" in text and "--move-time" in text, command
    assert "--amplitude 0.2 --move-time 2" in " ".join(cli("simulate", "--help").out.split())
    assert "--certified --reference plan.csv" in " ".join(cli("design", "--help").out.split())
