"""The controller as C99: export, compile with the real-time flags, agree with the Python controller,
reject non-finite inputs, run in the simulation loop (software in the loop) and in a C program."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from dataclasses import replace
from importlib.resources import files
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import flexjoint as fj
from flexjoint.cli import app, main
from flexjoint.errors import ModelFileError, ValidationError
from flexjoint.export import CompiledController, CompilerError, export_c
from flexjoint.export.check import check_export
from flexjoint.export.compiled import CFLAGS, compiler
from flexjoint.model.rigid import RigidBody
from flexjoint.simulation import scenario as sc
from scripts import ROOT

needs_cc = pytest.mark.skipif(compiler() is None, reason="no C compiler: 'cc' (or $CC) is not on the path")
DATA = ROOT / "tests" / "data"


@pytest.fixture(scope="module")
def exported(tmp_path_factory: pytest.TempPathFactory) -> dict[tuple[str, str], tuple[fj.FlexibleJointRobot, Path]]:
    """testbed-45 and medical-7dof with MIMO and SISO gains, each exported into its own folder."""
    out = {}
    for name in ("testbed-45", "medical-7dof"):
        robot = fj.load_model(name)
        for method, design in (("mimo", fj.design_mimo), ("siso", fj.design_siso)):
            d = tmp_path_factory.mktemp(f"{name}-{method}")
            export_c(robot, design(robot), d)
            out[(name, method)] = (robot, d)
    return out


CASES = [("testbed-45", "mimo"), ("testbed-45", "siso"), ("medical-7dof", "mimo"), ("medical-7dof", "siso")]


def test_the_files_are_self_contained_c99_with_static_const_data(exported) -> None:
    robot, d = exported[("medical-7dof", "mimo")]
    header, source = (d / "fj_controller.h").read_text(), (d / "fj_controller.c").read_text()
    manifest = json.loads((d / "fj_controller.json").read_text())
    assert "#define FJ_N 7" in header
    for text in (header, source):  # says what it was made from
        assert robot.fingerprint in text and manifest["gains_sha256"] in text and "medical-7dof" in text
    # no allocation, no I/O, no includes but math.h and the header
    assert not re.search(r"\b(malloc|calloc|realloc|free|printf|fopen|FILE)\b", source)
    assert re.findall(r"#include [<\"]([^>\"]+)", source) == ["math.h", "fj_controller.h"]
    # every file-scope object is static const (no mutable globals): declarations at column 0
    for line in source.splitlines():
        if re.match(r"(static\s+)?(const\s+)?double\b.*[=;]\s*\{?$", line) or re.match(r"static [^(]*=", line):
            assert line.startswith("static const double"), line
    # the gains as exported equal the file's (shortest round-trip literals)
    G = fj.StateFeedbackController(robot, fj.Gains.from_dict(manifest["gains"])).G
    row = re.search(r"fj_G\[7\]\[28\] = \{\n    \{([^}]*)\}", source)
    assert row is not None
    np.testing.assert_array_equal([float(v) for v in row.group(1).split(",")], G[0])


@needs_cc
@pytest.mark.parametrize("case", CASES, ids=["-".join(c) for c in CASES])
def test_the_compiled_c_agrees_with_the_python_controller(exported, case) -> None:
    """10,000 seeded inputs per function, half near the reference (commands inside the limits),
    half anywhere (mostly clipped); compiled with -std=c99 -O2 -Wall -Wextra -Werror -pedantic."""
    robot, d = exported[case]
    check = check_export(robot, CompiledController(d), samples=10_000, seed=1)
    assert check.set_reference <= 1e-12
    assert check.motor_command <= 1e-12
    assert check.set_reference_state <= 1e-12
    assert 0.2 < check.clipped < 0.8  # both regimes are exercised
    assert check.nonfinite



def test_the_fixed_c_is_the_packaged_template_with_only_the_tables_generated(exported) -> None:
    """The templates ship with the package (pyproject's package-data); every placeholder is filled and
    every line of the templates without one is in the files, in order."""
    _, d = exported[("testbed-45", "mimo")]
    folder = files("flexjoint.export") / "templates"
    clip = (folder / "fj_clip_limited.c").read_text(encoding="utf-8")
    for name in ("fj_controller.h", "fj_controller.c"):
        template = (folder / name).read_text(encoding="utf-8").replace("$clip\n", clip)
        text = (d / name).read_text(encoding="utf-8")
        assert "$" not in text
        lines = iter(text.splitlines())
        for line in template.splitlines():
            if "$" not in line:
                assert any(got == line for got in lines), f"{name}: {line!r} is not in the output, in order"
    assert "$tables" in (folder / "fj_controller.c").read_text(encoding="utf-8")
    package_data = re.search(r"\[tool\.setuptools\.package-data\]\nflexjoint = \[(.*)\]",
                             (ROOT / "pyproject.toml").read_text())  # fmt: skip
    assert package_data is not None
    assert '"export/templates/*.c"' in package_data.group(1) and '"export/templates/*.h"' in package_data.group(1)


@needs_cc
def test_a_robot_without_torque_limits_gets_no_clip(tmp_path: Path) -> None:
    robot = fj.load_model("testbed-45")
    free = replace(robot, motors=replace(robot.motors, torque_limit=None))
    export_c(free, fj.design_mimo(robot), tmp_path)
    assert "#define FJ_TORQUE_LIMITED 0" in (tmp_path / "fj_controller.h").read_text()
    source = (tmp_path / "fj_controller.c").read_text()
    assert "(void)u_m;  /* the model has no torque limits */" in source and "fj_torque_limit" not in source
    check = check_export(free, CompiledController(tmp_path), samples=2000, seed=1)
    assert check.clipped == 0.0 and check.motor_command <= 1e-12 and check.nonfinite


@needs_cc
def test_non_finite_inputs_give_the_code_the_zeros_and_the_unchanged_state(exported) -> None:
    robot, d = exported[("medical-7dof", "mimo")]
    c = CompiledController(d)
    n = robot.n
    assert c.set_reference(robot.operating_point) == 0
    state = c._c.copy()
    good = [np.full(n, 0.01) for _ in range(4)]
    assert c.motor_command(*good)[0] == 0
    for bad in (np.nan, np.inf, -np.inf):
        for slot in range(4):
            ys = [v.copy() for v in good]
            ys[slot][3] = bad
            rc, u = c.motor_command(*ys)
            assert rc != 0 and np.all(u == 0.0)
            obs = c._o.copy()
            rc, u = c.observer_command(*ys)
            assert rc != 0 and np.all(u == 0.0) and np.array_equal(c._o, obs)
        q = robot.operating_point.copy()
        q[6] = bad
        assert c.set_reference(q) != 0
        assert c.set_reference_state(q, *[np.zeros(n)] * 5) != 0
        assert np.array_equal(c._c, state)
    np.testing.assert_array_equal(c.q_d, robot.operating_point)


@needs_cc
@pytest.mark.parametrize("model", ["medical-7dof", str(DATA / "gripper_arm" / "arm.yaml"), str(DATA / "iiwa" /
                                   "iiwa.yaml")], ids=["medical-7dof", "gripper-arm-locked", "kuka-iiwa"])  # fmt: skip
def test_the_gravity_in_c_equals_pinocchios(model: str, tmp_path: Path) -> None:
    """Generated by CasADi from adam-robotics' model of the URDF (locked fingers fixed in place)."""
    robot = fj.load_model(model)
    export_c(robot, fj.design_mimo(robot), tmp_path)
    c = CompiledController(tmp_path)
    lo, hi = robot.rigid_body.joint_ranges()
    rng = np.random.default_rng(3)
    for _ in range(200):
        q = rng.uniform(lo, hi)
        want = robot.rigid_body.gravity(q)
        np.testing.assert_allclose(c.gravity(q), want, rtol=0, atol=1e-12 * np.abs(want).max())


def test_the_constant_inertia_gravity_is_a_sin_q(exported) -> None:
    _, d = exported[("testbed-45", "mimo")]
    robot = fj.load_model("testbed-45")
    source = (d / "fj_controller.c").read_text()
    for i, a in enumerate(robot.rigid_body.a):
        assert f"g[{i}] = {float(a)!r} * sin(q[{i}]);" in source


def test_a_rigid_body_without_a_generator_is_refused(tmp_path: Path) -> None:
    robot = fj.load_model("testbed-45")

    class Own(RigidBody):
        n = 2

        def mass_matrix(self, q):
            return np.eye(2)

        def nonlinear_effects(self, q, dq):
            return np.zeros(2)

        def gravity(self, q):
            return np.zeros(2)

        def potential_energy(self, q):
            return 0.0

    own = replace(robot, rigid_body=Own()) if hasattr(robot, "__dataclass_fields__") else None
    if own is None:
        pytest.skip("FlexibleJointRobot is not a dataclass")
    expected = r"robot.rigid_body: expected a rigid body with a C gravity generator \(a constant-inertia or a URDF"
    with pytest.raises(ValidationError, match=expected):
        export_c(own, fj.design_mimo(robot), tmp_path)


def test_bad_export_arguments_are_named(tmp_path: Path, arm_mimo: fj.Gains) -> None:
    robot = fj.load_model("testbed-45")
    gains = fj.design_mimo(robot)
    with pytest.raises(ValidationError, match=r"rate_hz: expected a positive frequency \[Hz\], got 0"):
        export_c(robot, gains, tmp_path, rate_hz=0)
    with pytest.raises(ValidationError, match=r"gains: expected gains for 2 joints, got gains for 7 joints"):
        export_c(robot, arm_mimo, tmp_path)
    (tmp_path / "file").write_text("")
    with pytest.raises(ValidationError, match=r"directory: expected a folder"):
        export_c(robot, gains, tmp_path / "file")
    with pytest.raises(ModelFileError, match=r"not a folder written by 'flexjoint export-c': fj_controller.h"):
        CompiledController(tmp_path)


@needs_cc
def test_no_compiler_is_a_clear_error(exported, monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    _, d = exported[("testbed-45", "mimo")]
    monkeypatch.setenv("FLEXJOINT_CACHE", str(tmp_path))  # nothing built yet
    monkeypatch.setenv("CC", "no-such-compiler-here")
    with pytest.raises(CompilerError, match=r"no C compiler: 'no-such-compiler-here' is not on the path"):
        CompiledController(d)


@needs_cc
def test_a_folder_is_compiled_once_and_its_code_named_when_it_does_not_compile(
    exported, monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    """The build is cached under a hash of the C files and the flags (the rigid body's helper): a second
    load needs no compiler; a changed file is built anew, and a broken one is named with the compiler's words."""
    _, d = exported[("testbed-45", "mimo")]
    monkeypatch.setenv("FLEXJOINT_CACHE", str(tmp_path / "cache"))
    first = CompiledController(d)
    assert first.library.parent == tmp_path / "cache" and first.library.name.startswith("controller-")
    monkeypatch.setenv("CC", "no-such-compiler-here")
    assert CompiledController(d).library == first.library
    monkeypatch.delenv("CC")
    broken = tmp_path / "broken"
    shutil.copytree(d, broken)
    (broken / "fj_controller.c").write_text((d / "fj_controller.c").read_text() + "\nint fj_broken(void) { return }\n")
    flags = r"-std=c99 -O2 -Wall -Wextra -Werror -pedantic"
    with pytest.raises(CompilerError, match=rf"(?s)broken/fj_controller.c does not compile with {flags}:\n"
                       r".*fj_controller.c:\d+:\d+: error"):  # fmt: skip
        CompiledController(broken)
    assert sorted(p.name for p in (tmp_path / "cache").iterdir()) == [first.library.name]  # nothing half-built


def _ideal_encoder(robot: fj.FlexibleJointRobot) -> fj.Sensors:
    """The robot's sensors without the encoder's quantisation (docs/export-c.md: why)."""
    return replace(robot.sensors, encoder_resolution=0.0)


@needs_cc
@pytest.mark.parametrize("name", ["testbed-45", "medical-7dof"])
def test_software_in_the_loop_reproduces_the_python_controller(exported, name: str) -> None:
    """Friction, the observer, torque noise, filtered derivatives, torque limits: the C controller
    called from the compiled loop gives the Python controller's run to 1e-9 rad."""
    robot, d = exported[(name, "mimo")]
    c = CompiledController(d)
    scenario = sc.trajectory(robot) if name == "testbed-45" else sc.point_to_point(robot, duration=1.0)
    sensors = _ideal_encoder(robot)
    a = fj.simulate(robot, c.gains, scenario, sensors=sensors)
    b = fj.simulate(robot, c.gains, scenario, sensors=sensors, controller=c)
    for key in ("q", "theta_m"):
        np.testing.assert_allclose(b.signals[key], a.signals[key], rtol=0, atol=1e-9)
    assert np.abs(a.u_m).max() > 1.0 and np.abs(b.friction_estimate_m).max() > 0.0  # it moved, the observer ran
    assert b.metadata["controller_code"] == str(d)


@needs_cc
def test_software_in_the_loop_tracks_with_the_feedforward(exported) -> None:
    """Code exported without the feed-forward is given the reference states flexjoint computes (no friction
    term: it has none), and runs as the Python controller given the same."""
    robot, d = exported[("testbed-45", "siso")]
    c = CompiledController(d)
    scenario = sc.trajectory(robot, smooth=True)
    kw = {"sensors": _ideal_encoder(robot), "feedforward": True}
    a = fj.simulate(robot, c.gains, scenario, friction_feedforward=False, **kw)
    b = fj.simulate(robot, c.gains, scenario, controller=d, **kw)
    assert not b.metadata["friction_feedforward"] and b.metadata["feedforward_by"] == "flexjoint"
    np.testing.assert_allclose(b.q, a.q, rtol=0, atol=1e-9)


@needs_cc
def test_software_in_the_loop_refuses_what_the_code_was_not_made_for(
    exported, arm: fj.FlexibleJointRobot, arm_mimo: fj.Gains
) -> None:
    robot, d = exported[("testbed-45", "mimo")]
    c = CompiledController(d)
    s = sc.step(robot)
    with pytest.raises(ValidationError, match=r"rate_hz: expected 3000 Hz, what the C code's friction observer"):
        fj.simulate(robot, c.gains, s, controller=c, rate_hz=1000.0)
    with pytest.raises(ValidationError, match=r"controller: expected C code exported from the gains simulated"):
        fj.simulate(robot, fj.design_siso(robot), s, controller=c)
    with pytest.raises(ValidationError, match=r"controller: expected C code for 7 joints"):
        fj.simulate(arm, arm_mimo, sc.step(arm), controller=c)


@needs_cc
def test_the_c_example_compiles_links_with_libm_only_and_runs(exported, tmp_path: Path) -> None:
    """examples/realtime_loop.c (docs/export-c.md) with the exported test-bed: the robot at rest on
    q_d = 0.1 rad gets T^T g(q_d); the non-finite period gives the zero command."""
    robot, d = exported[("testbed-45", "mimo")]
    exe = tmp_path / "loop"
    cmd = [compiler(), *CFLAGS, f"-I{d}", str(ROOT / "examples" / "realtime_loop.c"), str(d / "fj_controller.c"),
           "-o", str(exe), "-lm"]  # fmt: skip
    subprocess.run(cmd, check=True)
    out = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout
    assert "period 1500: non-finite measurement, zero command" in out
    got = [float(v) for v in re.findall(r"u_m\[\d\] = (\S+) N m", out)]
    want = robot.T.T @ robot.rigid_body.gravity(np.full(robot.n, 0.1))
    np.testing.assert_allclose(got, want, rtol=1e-10)


@needs_cc
def test_cli_export_c_writes_compiles_and_checks(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    g = tmp_path / "g.json"
    assert main(["design", "testbed-45", "-o", str(g)]) == 0
    capsys.readouterr()
    assert main(["export-c", "testbed-45", "--gains", str(g), "-o", str(tmp_path / "rt"), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["FJ_N"] == 2 and info["check"]["motor_command"] <= 1e-12 and info["check"]["nonfinite"]
    assert info["check"]["flags"] == list(CFLAGS) and info["check"]["samples"] == 2000
    assert main(["simulate", "testbed-45", "--controller", str(tmp_path / "rt"), "--json"]) == 0
    assert len(json.loads(capsys.readouterr().out)["motors"]) == 2
    # its observer is compiled in: another bandwidth for the run is refused, its own is accepted
    assert main(["simulate", "testbed-45", "--controller", str(tmp_path / "rt"), "--observer-bandwidth-hz", "5"]) == 2
    assert capsys.readouterr().err.strip() == (
        "flexjoint: error: --observer-bandwidth-hz: expected the 20 Hz the --controller was exported with (its "
        "observer is compiled in: export-c --observer-bandwidth-hz), got 5"
    )
    assert main(["export-c", "testbed-45", "--gains", str(g), "--rate-hz", "-1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["flexjoint: error: rate_hz: expected a positive frequency [Hz], got -1.0"]
    assert main(["simulate", "testbed-45"]) == 2
    assert capsys.readouterr().err.strip() == (
        "flexjoint: error: --gains: expected a gains JSON file (or --controller DIR), got neither"
    )
    assert main(["simulate", "testbed-45", "--controller", str(tmp_path)]) == 2
    assert "not a folder written by 'flexjoint export-c'" in capsys.readouterr().err


def test_cli_export_c_help_has_an_example() -> None:
    res = CliRunner().invoke(app, ["export-c", "--help"])
    assert res.exit_code == 0 and "Example: flexjoint design medical-7dof -o g.json && flexjoint export-c" in res.output


def test_the_controller_error_form_equals_the_offset_form() -> None:
    """u_ref = G y_ref + u0: the command on the reference, T^T g(q_d) at rest (module doc of the controller)."""
    for name in ("testbed-45", "medical-7dof"):
        robot = fj.load_model(name)
        ctrl = fj.StateFeedbackController(robot, fj.design_mimo(robot))
        rng = np.random.default_rng(0)
        for _ in range(20):
            ctrl.set_reference(rng.uniform(*robot.rigid_body.joint_ranges()))
            scale = np.abs(ctrl.G) @ np.abs(ctrl.y_ref) + np.abs(ctrl.u0)
            np.testing.assert_allclose(ctrl.G @ ctrl.y_ref + ctrl.u0, ctrl.u_ref, rtol=0, atol=1e-14 * scale.max())
            np.testing.assert_allclose(ctrl.u_ref, robot.T.T @ robot.rigid_body.gravity(ctrl.q_d), rtol=1e-12)
