"""The command line for models: ``flexjoint models`` and ``flexjoint show``."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from cli_runner import Cli
from flexjoint import ModelFileError, __version__
from flexjoint.cli import main
from flexjoint.model import FlexibleJointRobot, available_models, model_to_dict


def assert_one_error_line(out: str, err: str) -> str:
    """stderr is exactly one ``flexjoint: error:`` line and nothing else speaks of a traceback."""
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("flexjoint: error: ")
    assert "Traceback" not in out + err
    return lines[0]


def test_models(cli: Cli) -> None:
    code, out, err = cli("models")
    assert code == 0
    assert err == ""
    lines = out.splitlines()
    assert [ln.split()[0] for ln in lines] == available_models()
    assert any(ln.startswith("testbed-45 ") and "2 joints" in ln for ln in lines)
    assert any(ln.startswith("medical-7dof ") and "7 joints" in ln for ln in lines)
    code, out, _ = cli("models", "--json")
    assert code == 0
    rows = json.loads(out)
    assert [r["name"] for r in rows] == available_models()
    assert {r["name"]: r["joints"] for r in rows}["testbed-45"] == ["j4", "j5"]


def test_show_text(cli: Cli, testbed: FlexibleJointRobot) -> None:
    code, out, err = cli("show", "testbed-45")
    assert code == 0
    assert err == ""
    assert out.startswith("testbed-45: ")
    for text in (
        "Link coordinates",
        "Motor coordinates",
        "K  stiffness [N m/rad]",
        "D  damping [N m s/rad]",
        "[kg m^2]",
        "Open-loop modes",
        "M_Q [s^2]",
        "locked [Hz]",
        "motors free",
        "coupling differential",
    ):
        assert text in out
    modes = out[out.index("Open-loop modes") :]
    for gm in testbed.modal_analysis():
        for hz in [*gm.locked_hz, *gm.free_hz]:
            assert f"{hz:.4g}" in modes


def test_show_json(cli: Cli, testbed: FlexibleJointRobot) -> None:
    code, out, err = cli("show", "testbed-45", "--json")
    assert code == 0
    assert err == ""
    data = json.loads(out)
    assert {"name", "link", "motor", "modes"} <= set(data)
    assert data["name"] == "testbed-45"
    np.testing.assert_allclose(data["link"]["K_Nm_per_rad"], testbed.K)
    np.testing.assert_allclose(data["link"]["J_kgm2"], testbed.J)
    T = np.array(data["motor"]["T"])
    # motor-side stiffness is the congruence T^T K T of the link-side one
    np.testing.assert_allclose(data["motor"]["K_m_Nm_per_rad"], T.T @ testbed.K @ T)
    (mode,) = data["modes"]
    (gm,) = testbed.modal_analysis()
    np.testing.assert_allclose(mode["locked_hz"], gm.locked_hz)
    np.testing.assert_allclose(mode["free_hz"], gm.free_hz)
    np.testing.assert_allclose(mode["M_Q_s2"], gm.M_Q)


def test_show_a_model_file(cli: Cli, testbed: FlexibleJointRobot, tmp_path: Path) -> None:
    data = model_to_dict(testbed)
    data["name"] = "copy"
    data["motors"].pop("friction")
    data["motors"].pop("torque_limit")
    path = tmp_path / "copy.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    code, out, err = cli("show", str(path))
    assert code == 0, err
    assert out.startswith("copy: ")
    assert "friction" not in out
    assert "torque limit" not in out


def test_unknown_model_is_one_line_and_exit_2(cli: Cli) -> None:
    code, out, err = cli("show", "no-such-robot")
    assert code == 2
    line = assert_one_error_line(out, err)
    assert line.startswith("flexjoint: error: no-such-robot: expected a model file or a built-in model")


def test_bad_model_file_names_file_and_key(cli: Cli, testbed: FlexibleJointRobot, tmp_path: Path) -> None:
    data = model_to_dict(testbed)
    data["groups"][0]["stiffness"] = [[2976.0, 3000.0], [3000.0, 2815.0]]
    path = tmp_path / "bad-robot.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    code, out, err = cli("show", str(path), "--json")
    assert code == 2
    assert out == ""
    line = assert_one_error_line(out, err)
    assert line.startswith(f"flexjoint: error: {path}: groups[0].stiffness: expected a positive definite matrix")


def test_invalid_yaml_is_one_line(cli: Cli, tmp_path: Path) -> None:
    path = tmp_path / "broken.yaml"
    path.write_text("name: [x\n", encoding="utf-8")
    code, out, err = cli("show", str(path))
    assert code == 2
    assert f"{path}: line " in assert_one_error_line(out, err)


def test_debug_shows_the_exception(cli: Cli) -> None:
    with pytest.raises(ModelFileError, match=r"^no-such-robot: "):
        main(["--debug", "show", "no-such-robot"])


@pytest.mark.parametrize(
    ("argv", "text"),
    [
        (["show"], "Missing argument"),
        (["bogus"], "No such command 'bogus'"),
        (["show", "x", "--colour"], "No such option"),
    ],
)
def test_usage_errors_are_one_line(cli: Cli, argv: list[str], text: str) -> None:
    code, out, err = cli(*argv)
    assert code == 2
    assert text in assert_one_error_line(out, err)


@pytest.mark.parametrize("argv", [["--help"], ["models", "--help"], ["show", "--help"], ["export-mjcf", "--help"]])
def test_help_has_an_example(cli: Cli, argv: list[str]) -> None:
    code, out, _ = cli(*argv)
    assert code == 0
    assert "Example" in out


def test_version(cli: Cli) -> None:
    code, out, err = cli("--version")
    assert (code, out, err) == (0, f"flexjoint {__version__}\n", "")


def test_console_script() -> None:
    exe = shutil.which("flexjoint", path=str(Path(sys.executable).parent)) or shutil.which("flexjoint")
    assert exe is not None, "the flexjoint console script is not installed"
    done = subprocess.run([exe, "show", "testbed-45"], capture_output=True, text=True, timeout=60, check=False)
    assert done.returncode == 0, done.stderr
    assert "Open-loop modes" in done.stdout
    bad = subprocess.run([exe, "show", "no-such-robot"], capture_output=True, text=True, timeout=60, check=False)
    assert bad.returncode == 2
    assert bad.stderr.startswith("flexjoint: error: no-such-robot: ")
    assert len(bad.stderr.splitlines()) == 1


def test_python_m_runs_the_command_line() -> None:
    done = subprocess.run([sys.executable, "-m", "flexjoint.cli", "--version"], capture_output=True, text=True,
                          timeout=60, check=False)  # fmt: skip
    assert (done.returncode, done.stdout, done.stderr) == (0, f"flexjoint {__version__}\n", "")


#: Every command, and whether it has --json.
COMMANDS = {
    "models": True, "show": True, "export-mjcf": False, "export-c": True, "design": True, "certify": True,
    "simulate": True, "compare": True, "robustness": True, "excite": False, "simulate-experiment": False,
    "identify": True,
}  # fmt: skip


def test_the_command_line_is_a_package_of_thin_modules() -> None:
    """One module per command family, none over 400 lines; the commands in the order of ``--help``."""
    from typer.main import get_command

    import flexjoint.cli as cli

    assert Path(cli.__file__).name == "__init__.py"
    sizes = {p.name: len(p.read_text(encoding="utf-8").splitlines()) for p in Path(cli.__file__).parent.glob("*.py")}
    assert {"_common.py", "model.py", "design.py", "simulate.py", "export.py", "robustness.py", "identify.py"} <= set(
        sizes
    )
    assert max(sizes.values()) <= 400, sizes
    assert list(get_command(cli.app).commands) == list(COMMANDS)  # type: ignore[attr-defined]


@pytest.mark.parametrize("command", list(COMMANDS))
def test_every_command_has_help_with_an_example(cli: Cli, command: str) -> None:
    code, out, _ = cli(command, "--help")
    assert code == 0
    text = " ".join(out.split())
    assert "Example: flexjoint " in text
    assert ("--json" in text) == COMMANDS[command]


def test_export_mjcf_writes_a_model_mujoco_loads(cli: Cli, tmp_path: Path) -> None:
    mujoco = pytest.importorskip("mujoco")
    out_file = tmp_path / "arm.xml"
    code, out, err = cli("export-mjcf", "medical-7dof", "-o", str(out_file), "--integrator", "implicitfast")
    assert code == 0 and err == ""
    assert out.strip() == f"medical-7dof: MJCF (implicitfast, time step 0.0003333 s) written to {out_file}"
    m = mujoco.MjModel.from_xml_path(str(out_file))
    assert m.nq == 14 and m.opt.timestep == pytest.approx(1.0 / 3000.0)
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert float(np.max(m.dof_frictionloss)) > 0.0  # motor friction on by default
    code, _, _ = cli("export-mjcf", "medical-7dof", "-o", str(out_file), "--no-friction", "--rate-hz", "1000")
    m = mujoco.MjModel.from_xml_path(str(out_file))
    assert code == 0 and float(np.max(m.dof_frictionloss)) == 0.0 and m.opt.timestep == pytest.approx(1e-3)


@pytest.mark.parametrize(
    ("argv", "text"),
    [
        (["testbed-45"], "robot.rigid_body: expected a PinocchioModel (a URDF robot) for MJCF, got a ConstantInertia"),
        (["medical-7dof", "--integrator", "foo"], "integrator: expected one of ['RK4', 'implicitfast', 'implicit',"),
        (["medical-7dof", "--rate-hz", "0"], "--rate-hz: expected a positive rate [Hz], got 0.0"),
    ],
)
def test_export_mjcf_bad_input(cli: Cli, tmp_path: Path, argv: list[str], text: str) -> None:
    target = tmp_path / "never.xml"
    code, out, err = cli("export-mjcf", *argv, "-o", str(target))
    assert code == 2
    assert text in assert_one_error_line(out, err)
    assert not target.exists()
