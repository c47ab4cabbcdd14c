"""The command line for the simulation: ``flexjoint simulate`` and ``flexjoint compare``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from cli_runner import Cli
from flexjoint import load_model
from flexjoint.design.state_feedback import design_mimo
from flexjoint.reports.metrics import METRICS
from flexjoint.simulation import load_result
from flexjoint.simulation.result import ALWAYS


def error_line(out: str, err: str) -> str:
    """The one ``flexjoint: error:`` line; any other stderr line is a progress message."""
    errors = [ln for ln in err.splitlines() if ln.startswith("flexjoint: error: ")]
    assert len(errors) == 1, err
    others = [ln for ln in err.splitlines() if ln not in errors]
    assert all(ln.startswith("flexjoint: ") and ln.endswith(" ...") for ln in others), err
    assert "Traceback" not in out + err
    return errors[0]


def only_error_line(out: str, err: str) -> str:
    """Exactly one stderr line, the error."""
    lines = err.splitlines()
    assert len(lines) == 1, err
    return error_line(out, err)


@pytest.fixture(scope="module")
def gains_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("gains") / "g.json"
    design_mimo(load_model("testbed-45")).save(path)
    return path


# ---------------------------------------------------------------- simulate
def test_simulate_writes_results_metrics_and_figures(cli: Cli, gains_file: Path, tmp_path: Path) -> None:
    out_dir = tmp_path / "run"
    code, out, err = cli(
        "simulate", "testbed-45", "--gains", str(gains_file), "-o", str(out_dir),
        "--scenario", "trajectory", "--duration", "0.2",
    )  # fmt: skip
    assert code == 0, err
    assert err.strip() == "flexjoint: simulating trajectory for 0.2 s at 3000 Hz ..."
    lines = out.splitlines()
    assert lines[0].split()[0] == "joint" and "rms_error [rad]" in lines[0]
    assert [ln.split()[0] for ln in lines[1:3]] == ["j4", "j5"]
    assert f"written to {out_dir}/" in out
    for name in ("result.npz", "result.csv", "metrics.json", "torques.png", "errors.png"):
        assert (out_dir / name).is_file(), name
    res = load_result(out_dir / "result.npz")
    assert set(res.signals) == set(ALWAYS) and len(res.t) == 601
    assert res.metadata["scenario"]["name"] == "trajectory"
    assert res.metadata["compensation"] == "observer"  # the CLI default
    assert load_result(out_dir / "result.csv").equals(res)
    rows = json.loads((out_dir / "metrics.json").read_text(encoding="utf-8"))
    assert [r["joint"] for r in rows] == ["j4", "j5"] and set(rows[0]) == {"joint", *METRICS}


def test_simulate_json_and_options(cli: Cli, gains_file: Path) -> None:
    code, out, err = cli(
        "simulate", "testbed-45", "--gains", str(gains_file), "--duration", "0.1", "--json",
        "--no-friction", "--ideal-sensors", "--compensation", "none", "--rate-hz", "4000", "--seed", "3",
    )  # fmt: skip
    # the step's command clips for a few ms, more than 5 % of this short run: a warning, nothing else
    assert code == 0 and all(ln.startswith("flexjoint: warning: motor ") for ln in err.splitlines()), err
    data = json.loads(out)
    assert data["output"] is None
    assert [r["joint"] for r in data["metrics"]] == ["j4", "j5"]
    assert data["metrics"][0]["rms_error_rad"] > 0


def test_simulate_same_seed_same_result(cli: Cli, gains_file: Path, tmp_path: Path) -> None:
    paths = []
    for name, seed in (("a", "5"), ("b", "5"), ("c", "6")):
        code, _, err = cli(
            "simulate", "testbed-45", "--gains", str(gains_file), "--duration", "0.1", "--seed", seed,
            "-o", str(tmp_path / name), "--json",
        )  # fmt: skip
        assert code == 0, err
        paths.append(tmp_path / name / "result.npz")
    a, b, c = (load_result(p) for p in paths)
    assert a.equals(b) and not a.equals(c)
    assert a.metadata["seed"] == 5 and c.metadata["seed"] == 6


@pytest.mark.parametrize(
    ("option", "message"),
    [
        (
            ["--scenario", "ramp"],
            "scenario: expected one of ['disturbance', 'hold', 'point_to_point', 'step', 'trajectory'], got 'ramp'",
        ),
        (["--duration", "-1"], "duration: expected a positive duration [s], got -1.0"),
        (["--duration", "abc"], "Invalid value for '--duration'"),
        (["--rate-hz", "-5"], "rate_hz: expected a positive controller rate [Hz], got -5.0"),
        (["--observer-bandwidth-hz", "0"], "observer_bandwidth_hz: expected a positive bandwidth [Hz], got 0.0"),
        (["--compensation", "magic"], "Invalid value for '--compensation': 'magic' is not one of 'none', 'exact', "
         "'observer'."),
        (["--integration", "rk4"], "Invalid value for '--integration': 'rk4' is not one of 'fast', 'exact', "
         "'per-period'."),
    ],
)  # fmt: skip
def test_simulate_bad_options(
    cli: Cli, gains_file: Path, tmp_path: Path, option: list[str], message: str
) -> None:
    out_dir = tmp_path / "never"
    code, out, err = cli("simulate", "testbed-45", "--gains", str(gains_file), "-o", str(out_dir), *option)
    assert code == 2
    assert message in only_error_line(out, err)  # options are checked before any progress is printed
    assert not out_dir.exists()


def test_simulate_missing_gains_file(cli: Cli, tmp_path: Path) -> None:
    code, out, err = cli("simulate", "testbed-45", "--gains", str(tmp_path / "nope.json"))
    assert code == 2
    assert only_error_line(out, err) == f"flexjoint: error: {tmp_path / 'nope.json'}: no such gains file"
    code, out, err = cli("simulate", "testbed-45")
    assert code == 2
    assert only_error_line(out, err) == (
        "flexjoint: error: --gains: expected a gains JSON file (or --controller DIR), got neither"
    )


def test_simulate_gains_of_the_wrong_size(cli: Cli, tmp_path: Path) -> None:
    path = tmp_path / "g3.json"
    Z = np.zeros((3, 3)).tolist()
    path.write_text(json.dumps({"K_P": Z, "K_D": Z, "K_T": Z, "K_S": Z, "lambda_J": 1e-4}), encoding="utf-8")
    code, out, err = cli("simulate", "testbed-45", "--gains", str(path))
    assert code == 2
    assert only_error_line(out, err).startswith(f"flexjoint: error: {path}: K_P")


def test_simulate_divergence_is_a_one_line_error(cli: Cli, gains_file: Path) -> None:
    argv = ["simulate", "testbed-45", "--gains", str(gains_file), "--rate-hz", "100"]
    code, out, err = cli(*argv, "--json")
    assert code == 2
    line = only_error_line(out, err)
    assert line.startswith("flexjoint: error: the simulation diverged at t = ") and "dq[j5]" in line
    # without --json the progress line comes first: the run started, then diverged
    code, out, err = cli(*argv)
    assert code == 2 and error_line(out, err) == line
    assert err.splitlines()[0] == "flexjoint: simulating step for 1 s at 100 Hz ..."


# ----------------------------------------------------------------- compare
def test_compare_prints_the_table_and_writes_the_report(cli: Cli, tmp_path: Path) -> None:
    out_dir = tmp_path / "report"
    code, out, err = cli("compare", "testbed-45", "-o", str(out_dir), "--duration", "0.5")
    assert code == 0, err
    assert out.startswith("testbed-45: SISO vs MIMO, every mode/joint of a group at 1.5 x the group's slowest mode (")
    assert "  SISO: " in out and "  MIMO: " in out
    header = next(ln for ln in out.splitlines() if ln.lstrip().startswith("controller"))
    assert "rms_error [rad]" in header and "torque_response [s]" in header
    rows = [ln.split()[:2] for ln in out.splitlines() if ln.split()[:1] in (["SISO"], ["MIMO"])]
    assert rows == [["SISO", "j4"], ["SISO", "j5"], ["MIMO", "j4"], ["MIMO", "j5"]] + [
        [c, m] for c in ("SISO", "MIMO") for m in ("m1", "m2")
    ]  # the joint table, then the motor-command table
    assert "noise_command [N m]" in out and "saturation [%]" in out
    claims = [ln for ln in out.splitlines() if ln.startswith("  the ")]
    assert len(claims) == 3 and all(("holds" in ln) for ln in claims), claims
    assert out.rstrip().endswith(f"report: {out_dir / 'report.md'}")
    assert "flexjoint: writing the report ..." in err
    for name in ("report.md", "torques.png", "errors.png", "metrics.csv", "metrics.json"):
        assert (out_dir / name).is_file(), name


def test_compare_json(cli: Cli, tmp_path: Path) -> None:
    out_dir = tmp_path / "r"
    code, out, err = cli("compare", "testbed-45", "-o", str(out_dir), "--duration", "0.3", "--json")
    assert code == 0 and err == ""
    data = json.loads(out)
    assert data["model"] == "testbed-45" and data["report"] == str(out_dir / "report.md")
    assert set(data["certificates"]) == {"SISO", "MIMO", "MIMO-certified"}
    assert data["settings"]["scenario"]["duration"] == 0.3
    assert {(r["controller"], r["joint"]) for r in data["metrics"]} == {
        (c, j) for c in ("SISO", "MIMO", "MIMO-certified") for j in ("j4", "j5")
    }


def test_compare_the_whole_arm(cli: Cli, tmp_path: Path) -> None:
    """medical-7dof: the natural specification and point-to-point motions through the workspace by default."""
    out_dir = tmp_path / "arm"
    code, out, err = cli("compare", "medical-7dof", "-o", str(out_dir), "--no-certified")
    assert code == 0, err
    first = out.splitlines()[0]
    assert first.startswith("medical-7dof: SISO vs MIMO, every mode (MIMO: 6.838, 131.6, ")
    assert "at 1 x its own natural frequency, damping 1; scenario point_to_point (5 s)" in first
    assert "  SISO: locally stable only" in out and "  MIMO: certified" in out
    rows = [ln.split()[:2] for ln in out.splitlines() if ln.split()[:1] in (["SISO"], ["MIMO"])]
    assert rows == [[c, f"j{i}"] for c in ("SISO", "MIMO") for i in range(1, 8)] + [
        [c, f"m{k}"] for c in ("SISO", "MIMO") for k in range(1, 8)
    ]
    code, out, err = cli(
        "compare", "medical-7dof", "-o", str(out_dir), "--spec", "natural", "--factor", "0.8",
        "--scenario", "step", "--duration", "0.2", "--json", "--no-certified",
    )  # fmt: skip
    assert code == 0 and all(ln.startswith("flexjoint: warning: ") for ln in err.splitlines()), err
    spec = json.loads(out)["settings"]
    assert spec["spec"] == "natural" and spec["factor"] == 0.8 and spec["scenario"]["name"] == "step"
    assert spec["mimo_bandwidth_hz"][0] == pytest.approx(0.8 * 6.838, rel=1e-3)


@pytest.mark.parametrize(
    ("option", "message"),
    [
        (["--scenario", "ramp"], "scenario: expected one of"),
        (["--spec", "fast"], "spec: expected one of ['group', 'natural'], got 'fast'"),
        (["--factor", "0"], "factor: expected a positive factor on the natural frequencies, got 0.0"),
        (["--compensation", "magic"], "Invalid value for '--compensation': 'magic' is not one of 'none', 'exact', "
         "'observer'."),
        (["--duration", "0"], "duration: expected a positive duration"),
    ],
)  # fmt: skip
def test_compare_bad_options(cli: Cli, tmp_path: Path, option: list[str], message: str) -> None:
    out_dir = tmp_path / "never"
    code, out, err = cli("compare", "testbed-45", "-o", str(out_dir), *option)
    assert code == 2
    assert message in only_error_line(out, err)
    assert not out_dir.exists()


@pytest.mark.parametrize("command", ["simulate", "compare"])
def test_help_has_an_example(cli: Cli, command: str) -> None:
    code, out, _ = cli(command, "--help")
    assert code == 0
    assert "Example" in out and f"flexjoint {command} testbed-45" in " ".join(out.split())


@pytest.mark.parametrize(
    ("command", "choices"),
    [
        ("simulate", ["--compensation <none|exact|observer>", "--integration <fast|exact|per-period>"]),
        ("compare", ["--compensation <none|exact|observer>", "--damping-ratio, --damping"]),
    ],
)
def test_help_lists_the_choices_of_the_modes(cli: Cli, command: str, choices: list[str]) -> None:
    """The modes are flexjoint._modes' enumerations: --help lists their names."""
    code, out, _ = cli(command, "--help")
    assert code == 0
    for text in choices:
        assert text in out


def test_the_observer_bandwidth_is_the_runs(cli: Cli, gains_file: Path) -> None:
    """``--observer-bandwidth-hz`` sets the friction observer the run uses (the default is 20 Hz): a slower one
    leaves more of the stiction in the tracking error, and the default is the same run as 20 Hz given."""
    def run(*extra: str) -> dict:
        code, out, err = cli("simulate", "testbed-45", "--gains", str(gains_file), "--scenario", "trajectory",
                             "--duration", "1", "--json", *extra)  # fmt: skip
        assert code == 0, err
        return {(r["joint"]): r for r in json.loads(out)["metrics"]}

    default, same, slow = run(), run("--observer-bandwidth-hz", "20"), run("--observer-bandwidth-hz", "2")
    assert default == same
    assert all(slow[j]["rms_error_rad"] > default[j]["rms_error_rad"] for j in default)
