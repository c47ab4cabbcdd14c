"""The command line for identification: ``flexjoint excite``, ``simulate-experiment`` and ``identify``.

One synthetic experiment on the built-in test-bed, run through the three commands
once per module; the identified model file then goes through ``flexjoint design``
and ``flexjoint certify --strict``.
"""

from __future__ import annotations

import contextlib
import io
import json
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from cli_runner import Cli
from flexjoint.cli import main
from flexjoint.identification import columns_for, load_excitation, load_measurements, multisine
from flexjoint.model import load_model


def quiet_run(*argv: str) -> tuple[int, str, str]:
    """``main`` with its output captured without pytest's function-scoped capsys (for module fixtures)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(list(argv))
    return code, out.getvalue(), err.getvalue()


def only_error_line(out: str, err: str) -> str:
    lines = err.splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("flexjoint: error: "), err
    assert "Traceback" not in out + err
    return lines[0]


@dataclass
class Pipeline:
    root: Path
    excitation: Path
    measurements: Path
    out_dir: Path
    results: dict[str, tuple[int, str, str]]


@pytest.fixture(scope="module")
def pipeline(tmp_path_factory: pytest.TempPathFactory) -> Pipeline:
    root = tmp_path_factory.mktemp("identify")
    x, m, d = root / "X.csv", root / "M.csv", root / "DIR"
    results = {
        "excite": quiet_run("excite", "testbed-45", "-o", str(x)),
        "simulate-experiment": quiet_run("simulate-experiment", "testbed-45", "--excitation", str(x), "-o", str(m)),
        "identify": quiet_run("identify", str(m), "--model", "testbed-45", "-o", str(d)),
    }
    return Pipeline(root, x, m, d, results)


@pytest.fixture(scope="module")
def identify_json(pipeline: Pipeline) -> tuple[int, str, str, Path]:
    out_dir = pipeline.root / "DIR-json"
    code, out, err = quiet_run(
        "identify", str(pipeline.measurements), "--model", "testbed-45", "-o", str(out_dir), "--json"
    )
    return code, out, err, out_dir


# ------------------------------------------------------------------ the three commands


def test_the_three_commands_succeed(pipeline: Pipeline) -> None:
    for cmd, (code, _, err) in pipeline.results.items():
        assert code == 0, f"{cmd}: {err}"
        assert err == "", f"{cmd}: {err}"
    assert pipeline.results["excite"][1] == (
        f"40000 samples at 2000 Hz, 0.5-40 Hz, peaks 3.2,3.2 A: {pipeline.excitation}\n"
    )
    assert pipeline.results["simulate-experiment"][1] == (
        f"40000 samples of t, current, theta_m, tau, q written to {pipeline.measurements}\n"
    )


def test_excite_writes_the_multisine_of_its_options(pipeline: Pipeline, cli: Cli, tmp_path: Path) -> None:
    t, current = load_excitation(pipeline.excitation, 2)
    assert t.size == 40000 and t[-1] == pytest.approx(19.9995)
    np.testing.assert_allclose(np.max(np.abs(current), axis=0), [3.2, 3.2], rtol=1e-11)
    path = tmp_path / "x.csv"
    argv = ("--band-hz", "1,20", "--duration", "4", "--rate-hz", "1000", "--peak-current", "2", "--seed", "3")
    code, out, err = cli("excite", "testbed-45", "-o", str(path), *argv)
    assert code == 0 and err == "", err
    assert out == f"4000 samples at 1000 Hz, 1-20 Hz, peaks 2,2 A: {path}\n"
    t, current = load_excitation(path, 2)
    t_ref, c_ref = multisine(
        load_model("testbed-45"), band_hz=(1, 20), duration=4, rate_hz=1000, peak_current=2, seed=3
    )
    np.testing.assert_allclose(t, t_ref, rtol=1e-11, atol=0)
    np.testing.assert_allclose(current, c_ref, rtol=1e-11, atol=1e-300)


def test_simulate_experiment_writes_checked_measurements(pipeline: Pipeline) -> None:
    header = pipeline.measurements.read_text(encoding="utf-8").split("\n", 1)[0]
    assert header == ",".join(columns_for(2))
    m = load_measurements(pipeline.measurements, load_model("testbed-45"))
    assert m.t.size == 40000 and m.rate_hz == pytest.approx(2000.0)


def test_identify_prints_parameters_and_validation(pipeline: Pipeline) -> None:
    out = pipeline.results["identify"][1]
    lines = out.splitlines()
    assert lines[0].split() == ["parameter", "value", "std.", "error", "unit"]
    for name in ("K[j4,j4]", "K[j4,j5]", "D[j5,j5]", "M[j4,j5]", "a[j5]", "torque_constant[1]", "J_m[2]", "mu[2]"):
        assert any(ln.startswith(f"{name} ") for ln in lines), name
    assert "validation fit (1 - ||y - y_sim|| / ||y - mean y||):" in out
    d = pipeline.out_dir
    assert out.endswith(
        f"\nidentified model: {d / 'testbed-45-identified.yaml'}\nreport: {d / 'report.md'}\n"
        f"uncertainty from the standard errors (for flexjoint robustness): {d / 'uncertainty.yaml'}\n"
    )


def test_identify_recovers_the_test_bed(pipeline: Pipeline) -> None:
    truth = load_model("testbed-45")
    robot = load_model(pipeline.out_dir / "testbed-45-identified.yaml")
    np.testing.assert_allclose(robot.K, truth.K, rtol=0.02)
    np.testing.assert_allclose(np.diag(robot.D), np.diag(truth.D), rtol=0.05)
    np.testing.assert_allclose(robot.motors.inertia, truth.motors.inertia, rtol=0.05)
    np.testing.assert_allclose(robot.friction.coulomb, truth.friction.coulomb, rtol=0.05)
    assert robot.motors.torque_constant is not None and truth.motors.torque_constant is not None
    np.testing.assert_allclose(robot.motors.torque_constant, truth.motors.torque_constant, rtol=0.05)


# ------------------------------------------------------------------ what identify writes


def test_the_identified_model_file_designs_and_certifies(pipeline: Pipeline, cli: Cli, tmp_path: Path) -> None:
    path = pipeline.out_dir / "testbed-45-identified.yaml"
    robot = load_model(path)
    assert robot.name == "testbed-45-identified"
    assert robot.joints == ("j4", "j5")
    gains = tmp_path / "g.json"
    code, _, err = cli("design", str(path), "-o", str(gains))
    assert code == 0, err
    code, out, err = cli("certify", str(path), "--gains", str(gains), "--strict")
    assert code == 0, out + err
    assert out.startswith("testbed-45-identified: CERTIFIED"), out


def test_the_report_links_its_figures(pipeline: Pipeline) -> None:
    d = pipeline.out_dir
    assert {"report.md", "identification.json", "testbed-45-identified.yaml", "uncertainty.yaml"} <= {
        p.name for p in d.iterdir()
    }
    # the uncertainty file feeds flexjoint robustness: normal factors from the relative standard errors
    from flexjoint.model.uncertainty import load_uncertainty

    unc = load_uncertainty(d / "uncertainty.yaml").to_dict()
    assert {"stiffness", "damping", "motor_inertia"} <= set(unc)
    assert all(v["distribution"] == "normal" and 0 < v["sigma"] < 0.2 for v in unc.values())
    report = (d / "report.md").read_text(encoding="utf-8")
    assert report.startswith(f"# Identification of testbed-45 from {pipeline.measurements}\n")
    assert "40000 samples at 2000 Hz, excited 0.5-40 Hz. Model file: `testbed-45-identified.yaml`." in report
    assert "Residual checks passed: the standard errors are the noise's." in report
    assert "## Measurement chain (against the commanded current)" in report
    assert re.search(r"^\| tau_1 \| offset \| [-+][0-9.e-]+ \| [0-9.e-]+ \| N m \|$", report, re.M), report
    assert re.search(r"^\| q_2 \| delay \| [-+][0-9.e-]+ \| [0-9.e-]+ \| ms \|$", report, re.M), report
    assert "| parameter | value | std. error | unit | excited |" in report
    assert re.search(r"^\| K\[j4,j5\] \| -8[0-9.]+ \| [0-9.e-]+ \| N m/rad \| yes \|$", report, re.M), report
    assert "## Validation (identified model simulated on the measured current)" in report
    for fig in ("current_torque", "position_velocity", "residual_spectrum"):
        assert f"![{fig}]({fig}.png)" in report
        assert (d / f"{fig}.png").read_bytes()[:4] == b"\x89PNG"


def test_the_report_and_the_lines_are_the_librarys(pipeline: Pipeline, tmp_path: Path) -> None:
    """identify only prints: report.md, identification.json and the summary are built by
    :mod:`flexjoint.identification.report`, the same from the library as from the command."""
    from flexjoint.identification import identify, validate
    from flexjoint.identification.report import save_identification, summary_lines, warning_lines

    robot = load_model("testbed-45")
    meas = load_measurements(pipeline.measurements, robot)
    idn = identify(meas, robot)
    val = validate(idn.robot, meas)
    result = save_identification(tmp_path, robot, str(pipeline.measurements), meas, idn, val,
                                 final=pipeline.out_dir)  # fmt: skip
    d = pipeline.out_dir
    assert (tmp_path / "report.md").read_text(encoding="utf-8") == (d / "report.md").read_text(encoding="utf-8")
    assert json.loads((tmp_path / "identification.json").read_text(encoding="utf-8")) == json.loads(
        (d / "identification.json").read_text(encoding="utf-8")
    )
    assert result["model_file"] == str(d / "testbed-45-identified.yaml") and warning_lines(result) == []
    assert pipeline.results["identify"][1] == "\n".join(summary_lines(idn, val, "testbed-45", result)) + "\n"
    untrusted = warning_lines({"warnings": ["w"], "trustworthy": False})
    assert untrusted == ["w", "a residual check failed: the standard errors count sensor noise only and are not "
                         "trustworthy"]  # fmt: skip


def test_identification_json(pipeline: Pipeline) -> None:
    d = pipeline.out_dir
    data = json.loads((d / "identification.json").read_text(encoding="utf-8"))
    assert data["model_file"] == str(d / "testbed-45-identified.yaml")
    assert data["report"] == str(d / "report.md")
    assert set(data["fit"]) == {"tau", "theta_m", "dtheta_m", "q"}
    assert all(f > 0.8 for fits in data["fit"].values() for f in fits), data["fit"]
    robot = load_model(d / "testbed-45-identified.yaml")
    assert data["stiffness"] == [robot.K.tolist()]
    assert [p["name"] for p in data["parameters"]][:3] == ["K[j4,j4]", "K[j4,j5]", "K[j5,j5]"]


def test_identify_json(pipeline: Pipeline, identify_json: tuple[int, str, str, Path]) -> None:
    code, out, err, out_dir = identify_json
    assert code == 0 and err == "", err
    data: dict[str, Any] = json.loads(out)  # nothing but the JSON on stdout
    for key in ("stiffness", "damping"):  # one k x k block per group
        blocks = data[key]
        assert isinstance(blocks, list) and len(blocks) == 1, key
        assert np.asarray(blocks[0]).shape == (2, 2), key
    for key in ("inertia", "torque_constant", "coulomb", "viscous", "load"):  # one entry per motor
        assert isinstance(data[key], list) and len(data[key]) == 2, key
        assert all(isinstance(v, float) for v in data[key]), key
    assert data["stiffness"][0][0][1] == data["stiffness"][0][1][0] < 0.0
    # the same content as the file it writes, and as the run without --json on the same data
    assert data == json.loads((out_dir / "identification.json").read_text(encoding="utf-8"))
    plain = json.loads((pipeline.out_dir / "identification.json").read_text(encoding="utf-8"))
    assert data["parameters"] == plain["parameters"]


# ------------------------------------------------------------------ bad input


def test_bad_data_files_exit_2_with_one_error_line(pipeline: Pipeline, cli: Cli, tmp_path: Path) -> None:
    lines = pipeline.measurements.read_text(encoding="utf-8").splitlines()
    col = lines[0].split(",").index("tau_2")
    cells = lines[101].split(",")
    cells[col] = "inf"
    nan_file = tmp_path / "inf.csv"
    nan_file.write_text("\n".join([*lines[:101], ",".join(cells), *lines[102:]]) + "\n", encoding="utf-8")
    extra = tmp_path / "extra.csv"
    extra.write_text("\n".join([*lines[:7], lines[7] + ",1", *lines[8:]]) + "\n", encoding="utf-8")
    missing = tmp_path / "missing.csv"
    missing.write_text("\n".join(",".join(ln.split(",")[:-1]) for ln in lines[:200]) + "\n", encoding="utf-8")
    none = tmp_path / "none.csv"
    cases = [
        (nan_file, rf"{re.escape(str(nan_file))}: tau_2: expected finite values, got inf in data row 101$"),
        (extra, rf"{re.escape(str(extra))}: expected rows of numbers, .*got 10 values in line 8 of the file \(data "
         r"row 7\)$"),
        (missing, rf"{re.escape(str(missing))}: expected the columns .*, got missing q_2 in the header read \(text, "
         r"',' separated, decimal '\.'\): t, current_1, current_2, theta_m_1, theta_m_2, tau_1, tau_2, q_1$"),
        (none, rf"{re.escape(str(none))}: expected a measurement CSV file, got no such file$"),
    ]
    for path, message in cases:
        code, out, err = cli("identify", str(path), "--model", "testbed-45", "-o", str(tmp_path / "out"))
        assert code == 2, err
        line = only_error_line(out, err)
        assert re.match(rf"flexjoint: error: {message}", line), line
        assert out == ""
    assert not (tmp_path / "out").exists()


def test_jittered_data_are_resampled_without_a_flag(pipeline: Pipeline, cli: Cli, tmp_path: Path) -> None:
    lines = pipeline.measurements.read_text(encoding="utf-8").splitlines()
    N = len(lines) - 1
    t = np.arange(N) / 2000.0 + np.random.default_rng(3).uniform(-0.02, 0.02, N) / 2000.0
    jittered = tmp_path / "jittered.csv"
    rows = [",".join([f"{ti:.12g}", *ln.split(",")[1:]]) for ln, ti in zip(lines[1:], t, strict=True)]
    jittered.write_text("\n".join([lines[0], *rows]) + "\n", encoding="utf-8")
    code, _, err = cli("identify", str(jittered), "--model", "testbed-45", "-o", str(tmp_path / "a"))
    assert code == 0, err
    assert (tmp_path / "a" / "testbed-45-identified.yaml").is_file()
    assert "resampled onto a regular grid" in (tmp_path / "a" / "report.md").read_text()
    # --irregular is still accepted, and changes nothing
    code, _, err = cli("identify", str(jittered), "--model", "testbed-45", "-o", str(tmp_path / "b"), "--irregular")
    assert code == 0, err


def test_bad_excitation_input_exits_2(cli: Cli, tmp_path: Path) -> None:
    bad = tmp_path / "x.csv"
    bad.write_text("t,current_1,current_2\n0,0,0\n0.0005,0,0,1\n0.001,0,0\n", encoding="utf-8")
    cases = [
        (
            ("simulate-experiment", "testbed-45", "--excitation", str(bad), "-o", str(tmp_path / "m.csv")),
            rf"{re.escape(str(bad))}: expected rows of numbers, one per sample, got .*Line #3 \(got 4 columns "
            r"instead of 3\)$",
        ),
        (
            ("simulate-experiment", "testbed-45", "--excitation", str(tmp_path / "none.csv")),
            r".*none\.csv: expected an excitation CSV file, got no such file$",
        ),
        (
            ("excite", "testbed-45", "--band-hz", "40,0.5", "-o", str(tmp_path / "e.csv")),
            r"band_hz: expected 0 < f_low",
        ),
        (("excite", "testbed-45", "--band-hz", "1", "-o", str(tmp_path / "e.csv")), r"--band-hz: expected two freq"),
        (
            ("excite", "testbed-45", "--duration", "1", "-o", str(tmp_path / "e.csv")),
            r"duration: expected at least one period of f_low \(>= 2 s\), got 1\.0$",
        ),
        (
            ("excite", "testbed-45", "--peak-current", "-2", "-o", str(tmp_path / "e.csv")),
            r"peak_current: expected a positive current \[A\], got -2\.0$",
        ),
    ]
    for argv, message in cases:
        code, out, err = cli(*argv)
        assert code == 2, (argv, err)
        line = only_error_line(out, err)
        assert re.match(rf"flexjoint: error: {message}", line), line
    assert not (tmp_path / "e.csv").exists() and not (tmp_path / "m.csv").exists()


@pytest.mark.parametrize("command", ["excite", "simulate-experiment", "identify"])
def test_help_has_an_example(cli: Cli, command: str) -> None:
    code, out, _ = cli(command, "--help")
    assert code == 0
    assert "Example: flexjoint " in out
