"""``fj.design``: the one entry point for a design, and the gains ``flexjoint design`` writes with the same options."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import flexjoint as fj
from cli_runner import CliDesign
from design_helpers import DesignOf
from flexjoint._modes import Method
from flexjoint._output import json_text
from flexjoint.cli import main
from flexjoint.design.budget import budget_design
from flexjoint.reports.actuators import RESTATED_NOTES, command_peaks

DATA = Path(__file__).parent / "data"
IIWA = str(DATA / "iiwa" / "iiwa.yaml")
UR5 = str(DATA / "ur5" / "ur5.yaml")
PANDA = str(DATA / "panda" / "panda.yaml")


def _written(capsys: pytest.CaptureFixture[str], tmp_path: Path, *argv: str) -> tuple[dict, str]:
    """The gains file ``flexjoint design ... -o g.json`` writes, and what it prints."""
    path = tmp_path / "g.json"
    code = main(["design", *argv, "-o", str(path)])
    out, err = capsys.readouterr()
    assert code == 0, err
    return json.loads(path.read_text(encoding="utf-8")), out


def _content(result: fj.DesignResult) -> dict:
    """The gains as their JSON file holds them."""
    return json.loads(json_text(result.gains.to_dict(), "gains"))


@pytest.mark.parametrize(
    ("model", "certified"),
    [
        ("testbed-45", False),
        ("medical-7dof", False),
        (IIWA, False),
        (UR5, False),
        (PANDA, False),
        ("testbed-45", True),
        pytest.param("medical-7dof", True, marks=pytest.mark.slow),
        pytest.param(UR5, True, marks=pytest.mark.slow),
    ],
    ids=["testbed-45", "medical-7dof", "iiwa", "ur5", "panda", "testbed-45-certified", "medical-7dof-certified",
         "ur5-certified"],
)
def test_the_cli_writes_the_gains_design_returns(
    cli_design: CliDesign, design_of: DesignOf, model: str, certified: bool
) -> None:
    """Issue 26, done when: ``fj.design(robot)`` equals ``flexjoint design MODEL -o g.json``, default and
    ``--certified``; the notes the design makes are the lines the command prints."""
    _, result = design_of(model, certified=certified)  # fj.design(fj.load_model(model), certified=certified)
    run, path = cli_design(model, *(["--certified"] if certified else []))  # flexjoint design MODEL ... -o g.json
    assert run.code == 0, run.err
    written, out = json.loads(path.read_text(encoding="utf-8")), run.out
    assert _content(result) == written
    for note in result.notes:  # printed, or folded into the warning on the same problem (reports.actuators)
        folded = any(note.startswith(head) and f"\n{warning}" in out for head, warning in RESTATED_NOTES.items())
        assert f"\n{note}\n" in out or folded
    assert result.search is not None and result.certificate is result.search.certificate
    assert result.notes[-1 if result.search.damping_floor_met else -2].startswith("structure: ")
    if certified:
        assert result.rule == "certified" and result.fit is None
        assert result.gains.design["saturation_free"] in (True, False)  # the saturation test ran
    elif result.rule == "budget":
        assert result.fit is not None and result.search.speed_factor == 1.0
        assert result.notes[: len(result.fit.changes(result.robot))] == tuple(result.fit.changes(result.robot))


def test_the_per_mode_options_are_the_cli_options(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, testbed: fj.FlexibleJointRobot
) -> None:
    """Per-mode options make the explicit rule; ``damping_ratio`` is zeta (``--damping-ratio``, ``--damping``)."""
    result = fj.design(testbed, method="siso", bandwidth_hz=[10.0, 12.0], damping_ratio=0.7, lambda_J=1e-5)
    assert result.rule == "explicit" and result.fit is None and result.search is None and result.notes == ()
    argv = ("testbed-45", "--method", "siso", "--bandwidth-hz", "10,12", "--lambda-j", "1e-5", "--scenario", "none")
    for spelling in ("--damping-ratio", "--damping"):
        written, _ = _written(capsys, tmp_path, *argv, spelling, "0.7")
        assert _content(result) == written
    assert result.gains.method == "siso" and result.gains.lambda_J == 1e-5
    z = [-p.real / abs(p) for m in result.gains.modes for p in m.requested]
    np.testing.assert_allclose(z, 0.7)
    # the certificate of a rule that does not search is computed on demand, once
    cert = result.certificate
    assert cert is result.certificate and cert.verdict == fj.certify(testbed, result.gains).verdict


def test_the_default_is_the_budget_fitted_rule(testbed: fj.FlexibleJointRobot) -> None:
    """Method by name or member; the default is the budget fit as it is where that is certified and damped;
    no budget gives the paper's rule as it is (the command line's ``0``)."""
    result = fj.design(testbed, method=Method.MIMO)
    fit = budget_design(testbed)
    assert result.rule == "budget" and fit.gains is not None and np.array_equal(result.gains.K_P, fit.gains.K_P)
    assert result.command_budget == 0.05 and result.gains.design["command_budget_met"] is True
    assert result.notes and result.notes[0].startswith("the command budget changed mode 1 [j4, j5]")
    plain = fj.design(testbed, command_budget=None)
    assert plain.notes == ("structure: groups (each joint group decoupled on its own)",)
    assert np.array_equal(plain.gains.K_T, fj.design_mimo(testbed).K_T)
    assert fj.design(testbed, method="siso").gains.method == "siso"
    assert "gains" in repr(result) and "robot" not in repr(result)
    # the saturation test's run of the design comes with it (its report does not simulate it again)
    assert result.peaks is not None and result.peaks.scenario == "trajectory"
    assert np.array_equal(result.peaks.peak_Nm, command_peaks(testbed, result.gains).peak_Nm)
    assert fj.design(testbed, scenario="none").peaks is None


def test_a_budget_that_cannot_be_met_is_said(testbed: fj.FlexibleJointRobot) -> None:
    """No fit within the budget: the search returns the fastest certified design and says it is over budget."""
    result = fj.design(testbed, command_budget=0.001, scenario="none")
    assert result.rule == "certified" and result.search is not None and not result.search.budget_met
    assert "NOT within the command budget" in result.search.limited_by and "motor m" in result.search.limited_by
    assert any(n.startswith("the default rule's fits") for n in result.notes)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"method": "pid"}, r"^method: expected 'mimo' or 'siso', got 'pid'$"),
        ({"command_budget": 0.0}, r"^command_budget: expected a share of the torque limit in \(0, 1\), got 0.0$"),
        ({"command_budget": float("nan")}, r"^command_budget: expected a share of the torque limit in \(0, 1\)"),
        ({"scenario": "walk"}, r"^scenario: expected one of \['disturbance', 'hold', 'point_to_point', 'step', "
                               r"'trajectory'\] or 'none', got 'walk'$"),
        ({"coupled": True, "method": "siso"}, r"^coupled: expected the MIMO design, got method 'siso'$"),
        ({"certified": True, "damping_ratio": 0.5, "lambda_J": 1e-5},
         r"^certified: expected no per-mode options \(the search chooses them\), got damping_ratio, lambda_J$"),
        ({"poles": [[-1, -2, -3, -4]]}, r"^poles: expected one list of four poles per mode \(2 modes\), got 1 list"),
    ],
)  # fmt: skip
def test_bad_arguments_are_design_errors(testbed: fj.FlexibleJointRobot, kwargs: dict, message: str) -> None:
    with pytest.raises(fj.DesignError, match=message):
        fj.design(testbed, **kwargs)


def test_the_old_spelling_is_not_in_the_new_api(testbed: fj.FlexibleJointRobot) -> None:
    with pytest.raises(TypeError, match="damping"):
        fj.design(testbed, damping=0.7)  # type: ignore[call-arg]


def test_the_certified_search_in_the_coupled_structure(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    """``--certified --coupled``: the search in the coupled structure only; ``--coupled`` needs MIMO."""
    result = fj.design(fj.load_model(UR5), certified=True, coupled=True, scenario="none")
    assert result.search is not None and result.search.structure == "coupled"
    written, out = _written(capsys, tmp_path, UR5, "--certified", "--coupled", "--scenario", "none")
    assert _content(result) == written and "structure: coupled" in out
    assert main(["design", UR5, "--coupled", "--method", "siso"]) == 2
    assert capsys.readouterr().err.strip() == "flexjoint: error: --coupled: expected the MIMO design, got --method siso"


def test_a_design_that_clips_everywhere_says_so(tmp_path: Path) -> None:
    """Friction of 1e6 N m (within the bounds): every candidate clips on the reference scenario; the design is
    made, and says it is not free of saturation (the search is not stopped by a run)."""
    import yaml

    doc = yaml.safe_load((Path(fj.__file__).parent / "model" / "library" / "testbed-45.yaml").read_text())
    doc["motors"]["friction"]["coulomb"] = [1e6, 1e6]
    (tmp_path / "t.yaml").write_text(yaml.safe_dump(doc), encoding="utf-8")
    result = fj.design(fj.load_model(tmp_path / "t.yaml"))
    assert result.search is not None and result.search.saturation_free is False
    assert result.search.limited_by.startswith("NOT free of saturation: every certified design tried it saturates on "
                                               "trajectory: motor m")  # fmt: skip
