"""Bring your own robot (issue 13): an operating point (``home``), start and linearisation options, and
the smaller things a new user hit. The arm is ``tests/data/gripper_arm``: a URDF with a gripper whose
q = 0 is outside joint 4's range."""

from __future__ import annotations

import inspect
import json
import re
from pathlib import Path

import numpy as np
import pytest

import flexjoint as fj
from flexjoint._progress import ProgressEvent
from flexjoint.cli import main
from flexjoint.design.budget import budget_design
from flexjoint.reports.compare import same_controller
from flexjoint.reports.metrics import motor_metrics

DATA = Path(__file__).parent / "data"
ARM = DATA / "gripper_arm" / "arm.yaml"
HOME = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])


@pytest.fixture(scope="module")
def arm() -> fj.FlexibleJointRobot:
    return fj.load_model(ARM)


@pytest.fixture(scope="module")
def default_gains(arm: fj.FlexibleJointRobot) -> fj.Gains:
    fit = budget_design(arm)
    assert fit.gains is not None
    return fit.gains


def test_home_is_where_it_starts_and_is_analysed(arm: fj.FlexibleJointRobot, default_gains: fj.Gains) -> None:
    """With home set: point_to_point starts there and stays within the limits; certify linearises there; the
    default design passes certify at home and its point-to-point run clips no motor (issue 13, done when 2-3)."""
    np.testing.assert_array_equal(arm.home, HOME)
    lo, hi = arm.rigid_body.joint_limits()
    assert not (lo[3] <= 0.0 <= hi[3])  # q = 0 is outside joint 4's range
    sc = fj.make_scenario("point_to_point", arm)
    np.testing.assert_array_equal(sc.q_start, HOME)
    res = fj.simulate(arm, default_gains, sc, seed=0)
    np.testing.assert_allclose(res.q[0], HOME, atol=1e-9)
    assert np.all(res.q >= lo - 1e-9) and np.all(res.q <= hi + 1e-9)
    assert np.all(res.q_d >= lo) and np.all(res.q_d <= hi)
    assert all(m["saturation_pct"] == 0.0 for m in motor_metrics(res))
    cert = fj.certify(arm, default_gains)
    np.testing.assert_array_equal(cert.q_d, HOME)
    assert cert.certified
    # the noise and damping are predicted at home too
    np.testing.assert_array_equal(fj.command_noise(arm, default_gains).q_d, HOME)
    for name in ("step", "trajectory", "disturbance"):
        np.testing.assert_array_equal(fj.make_scenario(name, arm).q_start, HOME)


def test_home_is_checked(tmp_path: Path) -> None:
    text = ARM.read_text()
    (tmp_path / "arm.urdf").write_text((ARM.parent / "arm.urdf").read_text())
    bad = tmp_path / "bad.yaml"
    bad.write_text(text.replace("home: [0.0, -0.785, 0.0, -2.356,", "home: [0.0, -0.785, 0.0, 0.0,"))
    with pytest.raises(
        fj.ModelFileError, match=r"home: expected joint arm_joint4 within its limits \[-3.072, -0.0698\]"
    ):
        fj.load_model(bad)
    bad.write_text(text.replace("home: [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]", "home: [0.0, 1.0]"))
    with pytest.raises(fj.ModelFileError, match=r"home: expected shape \(7,\)"):
        fj.load_model(bad)
    # without home, a scenario from the default start says how to choose one
    bad.write_text("\n".join(line for line in text.splitlines() if not line.startswith("home:")) + "\n")
    robot = fj.load_model(bad)
    assert robot.home is None
    with pytest.raises(
        fj.ValidationError, match=r"set home in the model file, or --q-start\): expected joint arm_joint4"
    ):
        fj.make_scenario("point_to_point", robot)


def test_q_start_and_q_d_options(tmp_path: Path, capsys: pytest.CaptureFixture[str], default_gains: fj.Gains) -> None:
    gains = tmp_path / "g.json"
    default_gains.save(gains)
    start = "0.1,-0.6,0.0,-2.0,0.0,1.4,0.5"
    assert main(["simulate", str(ARM), "--gains", str(gains), "--scenario", "step", "--duration", "0.2",
                 "--q-start", start, "--json"]) == 0  # fmt: skip
    capsys.readouterr()
    assert main(["certify", str(ARM), "--gains", str(gains), "--q-d", start, "--scenario", "none", "--json"]) == 0
    cert = json.loads(capsys.readouterr().out)
    np.testing.assert_allclose(cert["q_d"], [float(v) for v in start.split(",")])
    assert cert["command_noise"]["q_d"] == pytest.approx([float(v) for v in start.split(",")])
    for argv in (
        ["simulate", str(ARM), "--gains", str(gains), "--q-start", "0,0,0,0,0,0,0"],
        ["certify", str(ARM), "--gains", str(gains), "--q-d", "0,0,0,0,0,0,0"],
        ["compare", str(ARM), "--q-start", "0,0,0,0,0,0,0"],
    ):
        assert main(argv) == 2
        err = capsys.readouterr().err.strip()
        assert err.endswith("expected joint arm_joint4 within its limits [-3.072, -0.0698] rad, got 0 rad"), err
        assert "\n" not in err
    assert main(["simulate", str(ARM), "--gains", str(gains), "--q-start", "0,1"]) == 2
    assert "--q-start: expected 7 positions [rad], one per joint (arm_joint1," in capsys.readouterr().err


def test_design_says_where_its_worst_case_is(capsys: pytest.CaptureFixture[str], arm: fj.FlexibleJointRobot) -> None:
    """The default is the coupled design at home on this arm (it says so); each joint alone is designed at its
    group's worst case, and says where."""
    assert main(["design", str(ARM), "--scenario", "none"]) == 0
    out = capsys.readouterr().out
    assert "structure: coupled" in out and f"M taken at q = {np.round(arm.operating_point, 4).tolist()} rad" in out
    assert main(["design", str(ARM), "--scenario", "none", "--method", "siso"]) == 0
    out = capsys.readouterr().out
    for wc in arm.worst_case:
        joint = arm.groups[wc.group].joints[0]
        assert f"group [{joint}]:" in out
    assert out.count("M taken at the group's worst case q = [") == arm.n


def test_one_progress_line_per_second(testbed: fj.FlexibleJointRobot) -> None:
    calls: list[ProgressEvent] = []
    gains = fj.design_mimo(testbed)
    fj.simulate(testbed, gains, fj.step(testbed, duration=2.0), progress=calls.append)
    assert [round(e.done, 6) for e in calls] == [1.0, 2.0]  # not the last, partial second again
    assert {(e.unit, round(e.total, 3)) for e in calls} == {("s", 2.0)}


def test_one_default_for_the_friction_compensation() -> None:
    from flexjoint.simulation.simulate import DEFAULT_COMPENSATION, check_simulation_options

    assert DEFAULT_COMPENSATION == "observer"
    # simulate, simulate_batch, compare, command_peaks and robustness take it from the settings
    assert fj.SimulationSettings().compensation == DEFAULT_COMPENSATION
    assert inspect.signature(check_simulation_options).parameters["compensation"].default == DEFAULT_COMPENSATION
    from typer.main import get_command

    from flexjoint.cli import app

    cli = get_command(app)
    for name in ("simulate", "compare"):
        (opt,) = [p for p in cli.commands[name].params if p.name == "compensation"]  # type: ignore[attr-defined]
        assert opt.default == DEFAULT_COMPENSATION


def test_gains_know_their_model(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], testbed: fj.FlexibleJointRobot, testbed_mimo: fj.Gains
) -> None:
    g = testbed_mimo
    assert g.model == {"name": "testbed-45", "fingerprint": testbed.fingerprint}
    path = g.save(tmp_path / "g.json")
    loaded = fj.load_gains(path, 2)
    assert loaded.model == g.model and loaded.designed_for(testbed) is None
    # a model that differs in one stiffness value is another model
    text = (Path(fj.__file__).parent / "model" / "library" / "testbed-45.yaml").read_text()
    other_file = tmp_path / "stiffer.yaml"
    other_file.write_text(text.replace("name: testbed-45", "name: stiffer").replace("2976.0", "3100.0"))
    other = fj.load_model(other_file)
    assert other.fingerprint != testbed.fingerprint
    assert fj.load_model("testbed-45").fingerprint == testbed.fingerprint  # the same model, the same print
    assert loaded.designed_for(other) == (
        f"gains designed for model 'testbed-45' (fingerprint {testbed.fingerprint}), used with 'stiffer' "
        f"(fingerprint {other.fingerprint})"
    )
    assert main(["simulate", str(other_file), "--gains", str(path), "--duration", "0.1", "--json"]) == 0
    assert "warning: --gains: gains designed for model 'testbed-45'" in capsys.readouterr().err
    assert main(["simulate", str(other_file), "--gains", str(path), "--strict"]) == 2
    assert "--gains: expected gains designed for 'stiffer' (--strict), got gains designed" in capsys.readouterr().err
    assert main(["certify", str(other_file), "--gains", str(path), "--strict", "--scenario", "none"]) == 2
    # a hand-written file (only the five keys) says nothing about its model and is taken as it is
    hand = tmp_path / "hand.json"
    hand.write_text(
        json.dumps(
            {k: v for k, v in json.loads(path.read_text()).items() if k in ("K_P", "K_D", "K_T", "K_S", "lambda_J")}
        )
    )
    assert fj.load_gains(hand, 2).designed_for(other) is None


def test_the_report_says_what_friction_the_model_has(tmp_path: Path) -> None:
    robot = fj.load_model(DATA / "iiwa" / "iiwa.yaml")  # no friction in its model file
    cmp = fj.compare(robot, certified=False, duration=0.6)
    report = cmp.write_report(tmp_path / "r").read_text()
    assert "the model has no motor friction" in report and "friction on" not in report
    # single-joint groups: SISO and MIMO are the same controller, and the comparison says so
    assert same_controller(cmp.gains["SISO"], cmp.gains["MIMO"])
    assert any("SISO and MIMO are the same controller on this robot" in note for note in cmp.settings["notes"])
    assert "**Note:** SISO and MIMO are the same controller" in report
    tb = fj.compare(fj.load_model("testbed-45"), certified=False, duration=0.3)
    assert tb.settings["notes"] == [] and not same_controller(tb.gains["SISO"], tb.gains["MIMO"])
    assert "motor friction on, compensation: observer" in tb.write_report(tmp_path / "t").read_text()


def test_figures_scale_to_what_matters_and_show_every_result() -> None:
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    from flexjoint.reports.plots import _STYLES, _robust_limits

    _fig, ax = plt.subplots()
    y = np.sin(np.linspace(0, 20, 3000)) * 0.01
    spike = y.copy()
    spike[100] = 5.0  # a step's first instant in the velocity error
    ax.plot(spike)
    _robust_limits(ax, [spike])
    lo, hi = ax.get_ylim()
    assert hi < 0.05 and lo > -0.05
    assert any("peak \u00b15 off scale" in t.get_text() for t in ax.texts)
    _fig2, ax2 = plt.subplots()
    ax2.plot(y)
    before = ax2.get_ylim()
    _robust_limits(ax2, [y])  # nothing off scale: left alone
    assert ax2.get_ylim() == before and not ax2.texts
    plt.close("all")
    assert len(set(_STYLES)) == len(_STYLES) >= 3


@pytest.mark.slow
def test_the_worked_example_of_the_docs(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """docs/model.md, the arm with a gripper from the URDF as shipped to compare: every command as printed there."""
    for name in ("arm.yaml", "arm.urdf"):
        (tmp_path / name).write_text((ARM.parent / name).read_text())
    model, gains = str(tmp_path / "arm.yaml"), str(tmp_path / "arm-gains.json")
    assert main(["show", model]) == 0
    out = capsys.readouterr().out
    assert "locked URDF joint finger_joint1 at 0.02" in out and "home (operating point)" in out
    assert main(["design", model, "-o", gains]) == 0
    out = capsys.readouterr().out
    changed = r"the command budget changed mode \d \[[a-z_0-9, ]*arm_joint7\]: damping ratio lowered to 0\.52"
    assert re.search(changed, out)
    assert "Peak command on point_to_point" in out and "clipped at" not in out and "above the budget" not in out
    assert main(["certify", model, "--gains", gains, "--scenario", "none"]) == 0
    out = capsys.readouterr().out
    assert "CERTIFIED" in out and "Linearised closed loop at q_d = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]" in out
    assert main(["simulate", model, "--gains", gains, "--scenario", "point_to_point", "--json"]) == 0
    run = json.loads(capsys.readouterr().out)
    assert all(m["saturation_pct"] == 0.0 for m in run["motors"])
    assert main(["compare", model, "-o", str(tmp_path / "report"), "--json"]) == 0
    cmp = json.loads(capsys.readouterr().out)
    assert cmp["settings"]["scenario"]["name"] == "point_to_point"
    assert any("the same controller" in note for note in cmp["settings"]["notes"])
    assert all(m["saturation_pct"] == 0.0 for m in cmp["motors"])
