"""``flexjoint design``: the thin CLI over design_mimo / design_siso."""

from __future__ import annotations

import json

import numpy as np
import pytest

import flexjoint
from cli_runner import Cli
from flexjoint import design_mimo, load_gains
from flexjoint.design.budget import budget_design

GAIN_NAMES = ("K_P", "K_D", "K_T", "K_S")


def test_design_prints_modes_and_gain_matrices(cli: Cli) -> None:
    code, out, err = cli("design", "testbed-45")
    assert code == 0, err
    assert err == ""
    assert out.startswith("MIMO design for testbed-45 (bandwidth rule fitted to the command budget, certified; "
                          "structure: groups)")  # fmt: skip
    assert "Modes (by group, then ascending M_Q)" in out
    for name in GAIN_NAMES:
        assert f"\n{name} [" in out
    assert "lambda_J = " in out
    # the printed K_P is the API's K_P
    K_P = design_mimo(flexjoint.load_model("testbed-45")).K_P
    block = out.split("\nK_P [N m/rad]")[1].split("\n\n")[0].splitlines()[1:3]
    np.testing.assert_allclose(np.array([[float(v) for v in row.split()] for row in block]), K_P, rtol=1e-4)


def test_design_siso(cli: Cli) -> None:
    code, out, err = cli("design", "testbed-45", "--method", "siso")
    assert code == 0, err
    assert out.startswith("SISO design for testbed-45")
    assert "group [j4]" in out and "group [j5]" in out


def test_design_writes_loadable_gains(cli: Cli, tmp_path) -> None:
    path = tmp_path / "siso.json"
    code, out, err = cli("design", "testbed-45", "--method", "siso", "-o", str(path))
    assert code == 0, err
    assert f"gains written to {path}" in out
    gains = load_gains(path, n=2)
    want = budget_design(flexjoint.load_model("testbed-45"), method="siso").gains  # the default rule, fitted
    assert gains.method == "siso"
    for name in GAIN_NAMES:
        np.testing.assert_array_equal(getattr(gains, name), getattr(want, name))


def test_design_json(cli: Cli) -> None:
    code, out, err = cli("design", "testbed-45", "--json")
    assert code == 0, err
    data = json.loads(out)
    assert {"K_P", "K_D", "K_T", "K_S", "lambda_J"} <= set(data)
    want = budget_design(flexjoint.load_model("testbed-45")).gains
    for name in GAIN_NAMES:
        np.testing.assert_allclose(np.array(data[name]), getattr(want, name), rtol=1e-15)
    assert data["lambda_J"] == want.lambda_J


@pytest.mark.parametrize(
    "args",
    [
        ["--poles", "-300,-400,-500+100j,-500-100j; -40,-60,-80+30j,-80-30j"],
        ["--bandwidth-hz", "60,8", "--damping", "0.8"],
        ["--bandwidth-hz", "60,8", "--damping-ratio", "0.8,0.9"],
        ["--lqr-q", "1,0,1,0", "--lqr-r", "0.01"],
        ["--lambda-j", "1e-5"],
    ],
)
def test_design_options_reach_the_api(cli: Cli, args) -> None:
    code, out, err = cli("design", "testbed-45", "--json", *args)
    assert code == 0, err
    data = json.loads(out)
    if "--poles" in args:
        assert data["design"]["rule"] == "poles"
        assert data["modes"][1]["requested"][0] == [-80.0, -30.0]
    if "--lambda-j" in args:
        assert data["lambda_J"] == 1e-5
    if "--lqr-q" in args:
        assert data["design"] == {"rule": "lqr", "lqr": [{"Q": [1.0, 0.0, 1.0, 0.0], "R": 0.01}] * 2}


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--poles", "1,-2,-3,-4; -1,-2,-3,-4"], "poles[0]: expected poles with negative real part, got 1+0j"),
        (["--poles", "-1,-2,-3,-4"], "poles: expected one list of four poles per mode (2 modes), got 1 list(s)"),
        (["--poles", "-1,-2,-3; -1,-2,-3,-4"], "poles[0]: expected exactly four poles per mode, got 3"),
        (["--poles", "-1,-2,x,-4; -1,-2,-3,-4"], "--poles: expected complex numbers such as -20+5j"),
        (["--lambda-j", "-1"], "lambda_J: expected a positive value [s^2]"),
        (["--lambda-j", "0"], "lambda_J: expected a positive value [s^2]"),
        (["--method", "foo"], "Invalid value for '--method': 'foo' is not one of 'mimo', 'siso'."),
        (["--lqr-q", "1,1,1,1"], "--lqr-q/--lqr-r: expected both LQR weights, got only one of them"),
        (["--lqr-q", "1,1,1", "--lqr-r", "1"], "lqr.Q: expected 4 weights or a 4x4 matrix"),
        (["--bandwidth-hz", "ten"], "--bandwidth-hz: expected numbers separated by ','"),
        (["--damping-ratio", "x"], "--damping-ratio: expected numbers separated by ',', got 'x'"),
        (["--damping", "x"], "--damping-ratio: expected numbers separated by ',', got 'x'"),
        (["--poles", "-1,-2,-3,-4; -1,-2,-3,-4", "--damping", "0.5"], "design options: expected one per-mode method"),
        (["--lambda-j", "abc"], "Invalid value for '--lambda-j'"),
        (["--nope"], "No such option: --nope"),
    ],
)
def test_bad_options_exit_2_with_one_error_line(cli: Cli, args, message) -> None:
    code, out, err = cli("design", "testbed-45", *args)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("flexjoint: error: ")
    assert message in lines[0]
    assert out == ""


def test_an_unknown_model_is_one_error_line(cli: Cli) -> None:
    code, _, err = cli("design", "no-such-model")
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and err.startswith("flexjoint: error: ")


def test_design_help_has_an_example(cli: Cli) -> None:
    code, out, _ = cli("design", "--help")
    assert code == 0
    assert "Example" in out
    assert "flexjoint design testbed-45" in out
    for option in ("--method", "--poles", "--lambda-j", "--output", "--json", "--damping-ratio, --damping"):
        assert option in out
    assert "--method <mimo|siso>" in out  # the choices, from flexjoint._modes.Method


def test_design_help_keeps_the_units(cli: Cli) -> None:
    """Regression: rich markup read ``[rad/s]`` and ``[s^2]`` as style tags and dropped them."""
    code, out, _ = cli("design", "--help")
    assert code == 0
    text = " ".join(out.split())
    assert "Four poles [rad/s] per mode" in text
    assert "lambda_J [s^2] (eq. 22)" in text
    assert "Bandwidth rule [Hz]" in text


def test_coupled_designs_at_the_operating_point_as_its_help_says(cli: Cli) -> None:
    """The help said "at q = 0"; the design takes the full M(q) at the robot's home (else zeros)."""
    from pathlib import Path

    code, out, _ = cli("design", "--help")
    text = " ".join(out.split())
    assert code == 0 and "--coupled Decouple all joints together with the full M(q) at the robot's operating point " \
        "(home, else q = 0)" in text and "M(q) at q = 0 (" not in text  # fmt: skip
    arm = Path(__file__).parent / "data" / "gripper_arm" / "arm.yaml"
    code, out, _ = cli("design", str(arm), "--coupled", "--scenario", "none", "--json")
    data = json.loads(out)
    assert code == 0 and data["design"]["coupled"] is True
    assert data["configuration"] == [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]  # the arm's home
