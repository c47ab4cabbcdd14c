"""Every input refused cleanly, nothing non-finite written, outputs atomic, instability named.

Each example of the hardening issue is a test with its expected message: bad input gives exactly
one ``flexjoint: error:`` line on stderr and exit code 2, and leaves no output behind.
"""

from __future__ import annotations

import copy
import json
import os
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import flexjoint as fj
from flexjoint._output import atomic_file, check_finite, json_text, output_folder, safe_name
from flexjoint.cli import main
from flexjoint.errors import ValidationError

Capsys = pytest.CaptureFixture[str]
LIBRARY = Path(fj.__file__).parent / "model" / "library"


def refused(capsys: Capsys, argv: list[str], message: str) -> None:
    """``argv`` exits 2 with one error line (after any progress lines) that matches ``message``."""
    code = main(argv)
    out, err = capsys.readouterr()
    assert code == 2, (out, err)
    errors = [ln for ln in err.splitlines() if ln.startswith("flexjoint: error: ")]
    assert len(errors) == 1 and "Traceback" not in out + err, err
    others = [ln for ln in err.splitlines() if ln not in errors]
    assert all(ln.startswith("flexjoint: ") and ln.endswith(" ...") for ln in others), err
    assert re.search(message, errors[0]), errors[0]


@pytest.fixture(scope="module")
def gains(tmp_path_factory: pytest.TempPathFactory, testbed_mimo: fj.Gains) -> dict[str, Any]:
    path = tmp_path_factory.mktemp("g") / "g.json"
    testbed_mimo.save(path)
    return dict(json.loads(path.read_text()))


def gains_file(tmp_path: Path, gains: dict[str, Any], change: Any, name: str = "bad.json") -> Path:
    data = copy.deepcopy(gains)
    change(data)
    path = tmp_path / name
    path.write_text(json.dumps(data))
    return path


# ------------------------------------------------------------------ output paths
def test_an_empty_output_path_is_refused(capsys: Capsys) -> None:
    refused(capsys, ["design", "testbed-45", "-o", ""], r"^flexjoint: error: --output: expected a file to write, "
            r"got an empty path$")  # fmt: skip


def test_outputs_of_the_wrong_kind_are_refused_before_any_work(capsys: Capsys, tmp_path: Path) -> None:
    a_file = tmp_path / "a_file"
    a_file.write_text("keep me")
    refused(capsys, ["simulate", "testbed-45", "--gains", "nope.json", "-o", str(a_file)],
            rf"--output: expected a folder to write into, got {a_file}, an existing file$")  # fmt: skip
    refused(capsys, ["design", "testbed-45", "-o", str(tmp_path)],
            rf"--output: expected a file to write, got {tmp_path}, an existing folder$")  # fmt: skip
    refused(capsys, ["design", "testbed-45", "-o", str(a_file / "g.json")],
            rf"--output: expected a file to write, got {a_file / 'g.json'}, which lies under the file {a_file}$")
    refused(capsys, ["excite", "testbed-45", "-o", "/proc/flexjoint/x.csv"],
            r"--output: expected a file in a writable place, got /proc/flexjoint/x\.csv \(/proc: [A-Za-z ]+\)$")
    assert a_file.read_text() == "keep me"


def test_a_model_name_with_slashes_stays_in_the_identify_folder(tmp_path: Path, capsys: Capsys) -> None:
    text = (LIBRARY / "testbed-45.yaml").read_text()
    model = tmp_path / "evil.yaml"
    model.write_text(text.replace("name: testbed-45", "name: ../../outside/evil", 1))
    exc, meas = tmp_path / "x.csv", tmp_path / "m.csv"
    assert main(["excite", str(model), "-o", str(exc), "--duration", "4", "--band-hz", "1,40"]) == 0
    assert main(["simulate-experiment", str(model), "--excitation", str(exc), "-o", str(meas)]) == 0
    assert main(["identify", str(meas), "--model", str(model), "-o", str(tmp_path / "id")]) == 0
    capsys.readouterr()
    written = sorted(p.name for p in (tmp_path / "id").iterdir())
    assert "_.._outside_evil-identified.yaml" in written
    assert not (tmp_path.parent / "outside").exists()
    assert safe_name("../a b/c") == "_a_b_c" and safe_name("...") == "model"


def test_a_failed_run_leaves_no_output_folder(capsys: Capsys, tmp_path: Path, gains: dict[str, Any]) -> None:
    """The simulation diverges after the folder was checked: nothing is left behind, not even a temporary."""
    unstable = gains_file(tmp_path, gains, lambda d: d.__setitem__("K_P", (-np.array(d["K_P"])).tolist()))
    out = tmp_path / "run"
    refused(capsys, ["simulate", "testbed-45", "--gains", str(unstable), "--duration", "0.2", "-o", str(out),
                     "--rate-hz", "100"], r"the simulation diverged at t = ")  # fmt: skip
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.json"]


def test_the_output_helpers_are_atomic(tmp_path: Path) -> None:
    target = tmp_path / "f.txt"
    target.write_text("old")
    with pytest.raises(RuntimeError), atomic_file(target) as tmp:
        tmp.write_text("half")
        raise RuntimeError("the writer failed")
    assert target.read_text() == "old" and sorted(p.name for p in tmp_path.iterdir()) == ["f.txt"]
    folder = tmp_path / "out"
    with pytest.raises(RuntimeError), output_folder(folder) as d:
        (d / "a.txt").write_text("a")
        raise RuntimeError("the writer failed")
    assert not folder.exists() and sorted(p.name for p in tmp_path.iterdir()) == ["f.txt"]
    folder.mkdir()
    (folder / "mine.txt").write_text("user's")
    with output_folder(folder) as d:
        (d / "a.txt").write_text("a")
    assert sorted(p.name for p in folder.iterdir()) == ["a.txt", "mine.txt"]


def test_nothing_non_finite_is_written(tmp_path: Path, testbed_mimo: fj.Gains) -> None:
    with pytest.raises(ValidationError, match=r"^metrics: expected finite numbers to write, got rows\[1\]\.x = nan$"):
        json_text({"rows": [{"x": 1.0}, {"x": float("nan")}]}, "metrics")
    with pytest.raises(ValidationError, match=r"^result\.q: expected finite numbers to write, got inf at index"):
        check_finite("result", {"q": np.array([[0.0, np.inf]])})
    g = copy.deepcopy(testbed_mimo)  # the shared gains stay as designed
    g.K_P[0, 0] = np.nan
    with pytest.raises(ValidationError, match=r"^gains: expected finite numbers to write, got K_P\[0\]\[0\] = nan$"):
        g.save(tmp_path / "g.json")
    assert not list(tmp_path.iterdir())


# ------------------------------------------------------------------ finite but extreme numbers
@pytest.mark.parametrize(
    ("option", "message"),
    [
        (["--lambda-j", "1e308"], r"lambda_J: expected a shaped inertia within 1e\+06 of the motor inertias \(.* s\^2 "
                                  r"for this robot\), got 1e\+308$"),
        (["--damping", "1e308"], r"damping_ratio: expected a damping ratio up to 100, got 1e\+308$"),
        (["--lqr-q", "1,0.1,1,0.1", "--lqr-r", "1e-300"],
         r"lqr: expected weights Q, R whose Riccati equation has a stabilising solution, got Q = \[1\.0, 0\.1, 1\.0, "
         r"0\.1\], R = 1e-300"),
        (["--poles", "-1e308,-1e308,-1e308,-1e308;-60,-60,-80,-80"],
         r"poles\[0\]: expected poles within 6\.28e\+06 rad/s of the origin \(beyond any controller's rate\)"),
        (["--bandwidth-hz", "1e308"],
         r"bandwidth_hz: expected a bandwidth up to 1e\+06 Hz \(beyond any controller's rate\), got 1e\+308$"),
    ],
)
def test_extreme_design_options_are_named(capsys: Capsys, option: list[str], message: str) -> None:
    refused(capsys, ["design", "testbed-45", *option], message)


def test_a_singular_controller_model_is_named(capsys: Capsys, tmp_path: Path, gains: dict[str, Any]) -> None:
    zeros = {k: [[0, 0], [0, 0]] for k in "KDJ"}
    zero = gains_file(tmp_path, gains, lambda d: d.__setitem__("controller_model", zeros))
    refused(capsys, ["simulate", "testbed-45", "--gains", str(zero)],
            r"bad\.json: controller_model\.K: expected a positive definite matrix \(a stiffness \[N m/rad\]; the "
            r"controller model is singular otherwise\), got smallest eigenvalue 0$")  # fmt: skip


# ------------------------------------------------------------------ gains files
@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda d: d["K_P"][0].__setitem__(0, 1e308),
         r"K_P: expected gains up to 1e\+12 in size \(larger is no controller\), got 1e\+308$"),
        (lambda d: d.__setitem__("configuration", "abc"),
         r"configuration: expected an array of real numbers, got str \(text\)$"),
        (lambda d: d.__setitem__("configuration", {}),
         r"configuration: expected an array of real numbers, got dict \(a mapping, not a list of numbers\)$"),
        (lambda d: (d.pop("design"), d.__setitem__("spec", [1, 2])),
         r"design: expected a mapping \(the design's record\), got list$"),
        (lambda d: d.__setitem__("joints", ["zz0", "zz1"]),
         r"joints: expected the model's joints \['j4', 'j5'\], got \['zz0', 'zz1'\]$"),
        (lambda d: d.__setitem__("lambda_J", 10**400), r"lambda_J: expected a positive number \[s\^2\], got 1000000"),
        (lambda d: d.__setitem__("K_D", [[10**400, 0], [0, 1]]),
         r"K_D: expected an array of real numbers, got list \(an integer too large for a float\)$"),
    ],
)
def test_bad_gains_files_are_named(
    capsys: Capsys, tmp_path: Path, gains: dict[str, Any], change: Any, message: str
) -> None:
    path = gains_file(tmp_path, gains, change)
    refused(capsys, ["simulate", "testbed-45", "--gains", str(path), "--duration", "0.05"], rf"bad\.json: {message}")


@pytest.mark.parametrize("suffix", ["json", "yaml"])
def test_deeply_nested_files_are_refused(capsys: Capsys, tmp_path: Path, suffix: str) -> None:
    path = tmp_path / f"deep.{suffix}"
    path.write_text("[" * 100_000 + "]" * 100_000)
    if suffix == "json":
        refused(capsys, ["simulate", "testbed-45", "--gains", str(path)],
                r"deep\.json: not a readable JSON file \(nested too deeply\)$")  # fmt: skip
    else:
        refused(capsys, ["show", str(path)], r"deep\.yaml: not a readable YAML file \(nested too deeply: more than "
                r"100 levels of brackets\)$")  # fmt: skip


def test_yaml_anchors_are_refused(capsys: Capsys, tmp_path: Path, gains: dict[str, Any]) -> None:
    path = tmp_path / "u.yaml"
    path.write_text("a: &x [1, 2]\nb: *x\n")
    g = gains_file(tmp_path, gains, lambda d: None, "g.json")
    refused(capsys, ["robustness", "testbed-45", "--gains", str(g), "--uncertainty", str(path)],
            r"u\.yaml: YAML anchors and aliases \(&, \*\) are not accepted$")  # fmt: skip


# ------------------------------------------------------------------ sizes
@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--duration", "1e308"], r"duration: expected a run of at most [0-9.e+]+ samples at 3000 Hz \(2 GiB of "
                                  r"arrays, about [0-9.e+]+ s\), got 1e\+308 s \(inf samples\)$"),
        (["--rate-hz", "1e12"],
         r"rate_hz: expected a controller rate up to 1e\+06 Hz, got 1000000000000\.0$"),
        (["--duration", "1e6"],
         r"duration: expected a run of at most .* samples at 3000 Hz .*, got 1e\+06 s \(3e\+09 "),
        (["--seed", "-1"], r"seed: expected a non-negative integer, got -1$"),
    ],
)
def test_run_sizes_and_seeds_are_checked_before_any_work(
    capsys: Capsys, tmp_path: Path, gains: dict[str, Any], argv: list[str], message: str
) -> None:
    path = gains_file(tmp_path, gains, lambda d: None, "g.json")
    code = main(["simulate", "testbed-45", "--gains", str(path), *argv])
    _, err = capsys.readouterr()
    assert code == 2 and len(err.splitlines()) == 1, err  # refused before the progress line
    assert re.search(message, err.strip()), err


def test_a_huge_excitation_is_refused(capsys: Capsys, tmp_path: Path) -> None:
    refused(capsys, ["excite", "testbed-45", "--duration", "1e9", "-o", str(tmp_path / "x.csv")],
            r"duration: expected a run of at most .* samples at 2000 Hz .*, got 1e\+09 s \(2e\+12 samples\)$")
    refused(capsys, ["excite", "testbed-45", "--peak-current", "1e308", "-o", str(tmp_path / "x.csv")],
            r"peak_current: expected a peak motor 1 can take: at most 8 A \(its torque limit 40 N m through its "
            r"torque constant\), got 1e\+308 A$")  # fmt: skip
    assert not list(tmp_path.iterdir())


def test_a_run_shorter_than_its_first_move_has_metrics(capsys: Capsys, tmp_path: Path, gains: dict[str, Any]) -> None:
    path = gains_file(tmp_path, gains, lambda d: None, "g.json")
    code = main(["simulate", "testbed-45", "--gains", str(path), "--scenario", "point_to_point", "--duration", "0.01",
                 "--json"])  # fmt: skip
    out, err = capsys.readouterr()
    assert code == 0, err
    rows = json.loads(out)["metrics"]
    assert rows[0]["rms_error_rad"] is None and rows[0]["torque_response_s"] is None


# ------------------------------------------------------------------ measurements and models
@pytest.fixture(scope="module")
def measurements(tmp_path_factory: pytest.TempPathFactory) -> tuple[list[str], np.ndarray]:
    d = tmp_path_factory.mktemp("m")
    assert main(["excite", "testbed-45", "-o", str(d / "x.csv"), "--duration", "4", "--band-hz", "1,40"]) == 0
    assert main(["simulate-experiment", "testbed-45", "--excitation", str(d / "x.csv"), "-o", str(d / "m.csv")]) == 0
    header = (d / "m.csv").read_text().splitlines()[0].split(",")
    return header, np.loadtxt(d / "m.csv", delimiter=",", skiprows=1)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda h, a: a.__setitem__((slice(None), h.index("q_1")), 0.1),
         r"m\.csv: q_1: expected a link position that varies \(a constant column cannot be fitted: the sensor is "
         r"stuck, not connected, or the axis was not excited\), got 0\.1 rad in every row$"),
        (lambda h, a: a.__setitem__((slice(None), h.index("tau_1")), 0.0),
         r"m\.csv: tau_1: expected a joint torque that varies .*, got 0 N m in every row$"),
        (lambda h, a: a.__setitem__((slice(None), slice(1, None)), a[:, 1:] * 1e300),
         r"m\.csv: current_1: expected a motor current within 10000 A \(a sensor's range\), got .*e\+300 A$"),
    ],
)
def test_measurements_that_cannot_be_fitted_are_refused(
    capsys: Capsys, tmp_path: Path, measurements: tuple[list[str], np.ndarray], change: Any, message: str
) -> None:
    header, table = measurements
    data = table.copy()
    change(header, data)
    path = tmp_path / "m.csv"
    np.savetxt(path, data, delimiter=",", header=",".join(header), comments="", fmt="%.12g")
    refused(capsys, ["identify", str(path), "--model", "testbed-45", "-o", str(tmp_path / "id")], message)
    assert not (tmp_path / "id").exists()


@pytest.mark.parametrize(
    ("mass", "message"),
    [
        ("nan", r"link 'link1' inertial\.mass: expected a mass in \[0, 1e\+06\] kg, got 'nan'$"),
        ("abc", r"link 'link1' inertial\.mass: expected a mass \[kg\], got 'abc'$"),
        ("0", r"inertial: expected links with mass, got a total mass of 0 kg$"),
    ],
)
def test_bad_urdf_masses_are_named(capsys: Capsys, tmp_path: Path, mass: str, message: str) -> None:
    urdf = (LIBRARY / "medical-7dof.urdf").read_text()
    count = None if mass == "0" else 1  # every link massless, or the first link's mass bad
    urdf = re.sub(r'<mass value="[0-9.]+"/>', f'<mass value="{mass}"/>', urdf, count=count or 0)
    (tmp_path / "medical-7dof.urdf").write_text(urdf)
    (tmp_path / "arm.yaml").write_text((LIBRARY / "medical-7dof.yaml").read_text())
    refused(capsys, ["show", str(tmp_path / "arm.yaml")], rf"medical-7dof\.urdf: {message}")


def test_a_vanishing_stick_band_is_refused(capsys: Capsys, tmp_path: Path) -> None:
    text = (LIBRARY / "testbed-45.yaml").read_text()
    assert "stick_velocity" in text
    path = tmp_path / "m.yaml"
    path.write_text(re.sub(r"stick_velocity: [0-9.e-]+", "stick_velocity: 1.0e-300", text))
    refused(capsys, ["show", str(path)], r"m\.yaml: motors\.friction\.stick_velocity: expected a stick band from "
            r"1e-09 to 1 rad/s .*, got 1e-300$")  # fmt: skip


# ------------------------------------------------------------------ instability named
def test_negated_position_gains_warn_and_fail_strict(capsys: Capsys, tmp_path: Path, gains: dict[str, Any]) -> None:
    neg = gains_file(tmp_path, gains, lambda d: d.__setitem__("K_P", (-np.array(d["K_P"])).tolist()))
    assert main(["certify", "testbed-45", "--gains", str(neg), "--strict"]) == 3
    capsys.readouterr()
    assert main(["simulate", "testbed-45", "--gains", str(neg)]) == 0
    _, err = capsys.readouterr()
    warnings = [ln for ln in err.splitlines() if ln.startswith("flexjoint: warning: ")]
    assert any(ln.startswith("flexjoint: warning: motor 1 is at its torque limit in ") for ln in warnings), err
    assert any(ln.startswith("flexjoint: warning: joint j5 runs away: its error grows to ") for ln in warnings), err
    assert main(["simulate", "testbed-45", "--gains", str(neg), "--strict", "--json"]) == 3
    out, _ = capsys.readouterr()
    health = json.loads(out)["health"]
    assert {f["kind"] for f in health} == {"saturation", "runaway"}
    assert all(f["time_s"] > 0.0 for f in health)


def test_the_api_returns_the_flags_and_raises_nothing() -> None:
    robot = fj.load_model("testbed-45")
    g = fj.design_mimo(robot)
    healthy = fj.simulate(robot, g, fj.step(robot, duration=0.5))
    assert healthy.metadata["health"] == [] and healthy.warnings == []
    from dataclasses import replace

    res = fj.simulate(robot, replace(g, K_P=-g.K_P), fj.step(robot, duration=0.5))
    kinds = [(f["kind"], f.get("motor", f.get("joint"))) for f in res.metadata["health"]]
    assert ("saturation", 1) in kinds and ("runaway", "j5") in kinds
    assert len(res.warnings) == len(kinds)


def test_output_file_permissions_are_kept_plain(tmp_path: Path, testbed_mimo: fj.Gains) -> None:
    """A written file is readable by others as a plain write would leave it (mkstemp makes 0600 files)."""
    path = testbed_mimo.save(tmp_path / "g.json")
    mode = os.stat(path).st_mode & 0o777
    assert mode & 0o044 == 0o044, oct(mode)


@pytest.mark.parametrize(
    ("old", "new", "message"),
    [
        ("[[2976.0, -884.7], [-884.7, 2815.0]]", "[[1e308, 0], [0, 1e308]]",
         r"groups\[0\]\.stiffness: expected a joint stiffness up to 1e\+09 N m/rad in size, got 1e\+308 at index 0$"),
        ("[[3.89, -0.3], [-0.3, 1.0]]", "[[1e308, 0], [0, 1]]",
         r"groups\[0\]\.damping: expected a joint damping up to 1e\+06 N m s/rad in size, got 1e\+308 at index 0$"),
        ("inertia: [0.1492, 0.1492]", "inertia: [1e-300, 1e-300]",
         r"motors\.inertia: expected a motor inertia from 1e-09 to 10000 kg m\^2, got 1e-300 at index 0$"),
        ("torque_limit: [40.0, 40.0]", "torque_limit: [1e308, 1e308]",
         r"motors\.torque_limit: expected a torque limit from 1e-06 to 1e\+06 N m, got 1e\+308 at index 0$"),
        # below the ranges: a stiffness of 1e-300 stopped the design in np.roots (LinAlgError), a torque limit of
        # 1e-300 printed a command noise of 1e300 % of it, a link inertia of 1e-300 blamed a bandwidth never given
        ("[[2976.0, -884.7], [-884.7, 2815.0]]", "[[1e-300, 0], [0, 1e-300]]",
         r"groups\[0\]\.stiffness: expected a joint stiffness of at least 0\.001 N m/rad in every direction, got "
         r"smallest eigenvalue 1e-300$"),
        ("torque_limit: [40.0, 40.0]", "torque_limit: [1e-300, 40.0]",
         r"motors\.torque_limit: expected a torque limit from 1e-06 to 1e\+06 N m, got 1e-300 at index 0$"),
        ("mass_matrix: [[0.6807, 0.0057], [0.0057, 0.0057]]", "mass_matrix: [[1e-300, 0], [0, 1e-300]]",
         r"rigid_body\.mass_matrix: expected a link inertia of at least 1e-09 kg m\^2 in every direction, got "
         r"smallest eigenvalue 1e-300$"),
        # a coupling diag(1e6, 1e-6) makes J singular: the gains file refused the design's controller model
        ("coupling: differential", "coupling: [[1e6, 0], [0, 1e-6]]",
         r"motors\.inertia: expected motor inertias whose J = T\^-T J_m T\^-1 in link coordinates \(with the groups' "
         r"couplings\) has eigenvalues within 1e\+12 of each other, got eigenvalues from 1\.49e-13 to 1\.49e\+11 "
         r"kg m\^2$"),
        # a variance of 1e600 stopped the predicted noise (OverflowError)
        ("rigid_body:", "sensors: {encoder_resolution: 1e300}\nrigid_body:",
         r"sensors\.encoder_resolution: expected a value up to 1 rad, got 1e\+300$"),
        ("rigid_body:", "sensors: {torque_noise: 1e300}\nrigid_body:",
         r"sensors\.torque_noise: expected a value up to 1e\+07 N m, got 1e\+300$"),
        ("torque_constant: [5.0, 5.0]", "torque_constant: [1e-300, 5]",
         r"motors\.torque_constant: expected a torque constant from 1e-06 to 10000 N m/A, got 1e-300 at index 0$"),
        ("gravity_amplitude: [18.076, 0.0]", "gravity_amplitude: [1e308, 0.0]",
         r"rigid_body\.gravity_amplitude: expected a gravity torque up to 1e\+07 N m in size, got 1e\+308 at index 0$"),
        ("coulomb: [1.9461, 1.9461]", "coulomb: [1e308, 1]",
         r"motors\.friction\.coulomb: expected a Coulomb friction up to 1e\+06 N m in size, got 1e\+308 at index 0$"),
    ],
)
def test_absurd_model_numbers_are_named(capsys: Capsys, tmp_path: Path, old: str, new: str, message: str) -> None:
    """Finite but beyond any robot: named before a design or simulation computes with them (``1e308`` without a
    dot is a number, as in YAML 1.2)."""
    text = (LIBRARY / "testbed-45.yaml").read_text()
    assert old in text
    path = tmp_path / "m.yaml"
    path.write_text(text.replace(old, new))
    for command in (["show", str(path)], ["design", str(path)]):
        refused(capsys, command, rf"m\.yaml: {message}")


def test_yaml_numbers_and_the_text_that_looks_like_them() -> None:
    """YAML 1.2's floats are numbers; text of dots and underscores without a digit stays text (hypothesis found
    ``name: ._`` read as a float that could not be converted)."""
    from flexjoint._input import yaml_load

    for text, value in (("1e-3", 1e-3), ("2E5", 2e5), ("-.5", -0.5), ("._5", "._5"), ("1_000.5", 1000.5),
                        ("._", "._"), ("-._", "-._"), ("._e5", "._e5"), (".", ".")):  # fmt: skip
        assert yaml_load(f"x: {text}", "s.yaml") == {"x": value}, text


def test_libyaml_reads_every_shipped_file_as_the_python_parser_does() -> None:
    """Model files are read with libyaml's parser (a 200-joint mass matrix is 40 000 numbers): the same content,
    YAML 1.2 floats and the refusal of a key written twice as with PyYAML's own parser."""
    import yaml

    from flexjoint import _input
    from flexjoint.model.io import _read_yaml, _UniqueKeyLoader

    files = [*LIBRARY.glob("*.yaml"), *(Path(__file__).parent / "data").rglob("*.yaml")]
    assert len(files) >= 8
    fast = _input._with_libyaml(_UniqueKeyLoader)
    assert yaml.__with_libyaml__ and fast is not _UniqueKeyLoader  # the C parser is what CI runs
    for path in files:
        text = path.read_text()
        assert _read_yaml(text, path.name) == yaml.load(text, Loader=_input._yaml12(_UniqueKeyLoader)), path.name
    with pytest.raises(fj.ModelFileError, match=r"d\.yaml: line 2: not valid YAML \(key 'a' is written twice\)"):
        _read_yaml("a: 1\na: 2\n", "d.yaml")
    unclosed = r"s\.yaml: line 2: not valid YAML \(did not find expected ',' or '\]'\)"
    with pytest.raises(fj.ModelFileError, match=unclosed):
        _read_yaml("a: [1, 2\n", "s.yaml")


@pytest.mark.parametrize(
    ("body", "message"),
    [
        ("stiffness: {distribution: uniform, low: 1e308, high: 1e308}",
         r"stiffness\.low: expected a factor from 0\.001 to 1000 \(a plausible plant, not another robot\), "
         r"got 1e\+308$"),
        ("stiffness: {distribution: normal, sigma: 1e308}",
         r"stiffness\.sigma: expected a spread up to 100 for normal \(its factors stay within 0\.001 to 1000\), "
         r"got 1e\+308$"),
        ("stiffness: {distribution: lognormal, sigma: 1000}",
         r"stiffness\.sigma: expected a spread up to 1 for lognormal .*, got 1000$"),
    ],
)
def test_absurd_uncertainties_are_named(
    capsys: Capsys, tmp_path: Path, gains: dict[str, Any], body: str, message: str
) -> None:
    path = tmp_path / "u.yaml"
    path.write_text(body + "\n")
    g = gains_file(tmp_path, gains, lambda d: None, "g.json")
    refused(capsys, ["robustness", "testbed-45", "--gains", str(g), "--uncertainty", str(path), "--workers", "1"],
            rf"u\.yaml: {message}")  # fmt: skip


@pytest.mark.parametrize("device", ["/dev/null", "/dev/full"])
def test_a_device_is_never_replaced_by_an_output(capsys: Capsys, device: str) -> None:
    """An atomic write renames a temporary onto its target: onto /dev/null, as root, it would replace the device."""
    import stat

    refused(capsys, ["design", "testbed-45", "-o", device],
            rf"--output: expected a file to write, got {device}, an existing special file \(a device or a pipe\)$")
    assert stat.S_ISCHR(os.stat(device).st_mode)


# ------------------------------------------------------------------ extreme numbers
@pytest.mark.parametrize(
    ("value", "message"),
    [
        (1e-320, r"lambda_J: expected a shaped inertia factor of at least 1e-24 s\^2 \(smaller shapes no motor's "
                 r"inertia\), got 1e-320$"),
        (1e-24, r"lambda_J: expected a shaped inertia within 1e\+06 of the model's motor inertias \(7\.89e-11 to 149 "
                r"s\^2\), got 1e-24$"),
    ],
)
def test_a_lambda_j_that_shapes_no_motor_is_refused(
    capsys: Capsys, tmp_path: Path, gains: dict[str, Any], value: float, message: str
) -> None:
    """A subnormal lambda_J made (lambda_J K)^-1 infinite and certify stopped in eigvalsh ("Eigenvalues did not
    converge"); one a million below the model's eig(K^-1 J) certified a loop with a positive eigenvalue."""
    path = gains_file(tmp_path, gains, lambda d: d.__setitem__("lambda_J", value))
    refused(capsys, ["certify", "testbed-45", "--gains", str(path)], rf"bad\.json: {message}")


def test_a_subnormal_lambda_j_is_refused_by_the_api(testbed_mimo: fj.Gains) -> None:
    fields = {f: getattr(testbed_mimo, f) for f in ("joints", "K_P", "K_D", "K_T", "K_S")}
    with pytest.raises(ValidationError, match=r"^lambda_J: expected a shaped inertia factor of at least 1e-24 s\^2 "
                       r"\(smaller shapes no motor's inertia\), got 1e-320$"):  # fmt: skip
        fj.Gains(**fields, lambda_J=1e-320)


def test_a_closed_loop_that_overflows_is_named(testbed: fj.FlexibleJointRobot, testbed_mimo: fj.Gains) -> None:
    from dataclasses import replace

    huge = replace(testbed_mimo, K_P=1e308 * np.eye(2))  # J (lambda_J K)^-1 K_P overflows
    with pytest.raises(ValidationError, match=r"^gains: expected gains whose linearised closed loop has finite "
                       r"entries, got entries beyond the float range \(the gains, lambda_J or the model's numbers "
                       r"overflow it\)$"):  # fmt: skip
        fj.closed_loop_eigenvalues(testbed, huge)


def test_gains_whose_k_t_cancels_k_are_certified_as_failing(capsys: Capsys, tmp_path: Path,
                                                            gains: dict[str, Any]) -> None:  # fmt: skip
    """K + K_T singular stopped certify in inv ("Singular matrix"); now the conditions with W fail, named."""
    path = gains_file(tmp_path, gains, lambda d: d.__setitem__("K_T", [[-2976.0, 884.7], [884.7, -2815.0]]))
    assert main(["certify", "testbed-45", "--gains", str(path), "--scenario", "none"]) == 0
    out = capsys.readouterr().out
    assert "NOT CERTIFIED" in out and "note: K + K_T is singular" in out
    assert "  43, 48  NO            -1  W B positive definite (motor kinetic energy) [j4, j5]" in out


def urdf_model(tmp_path: Path, gravity: str) -> Path:
    """medical-7dof with its URDF's absolute path and the given ``gravity`` line."""
    text = (LIBRARY / "medical-7dof.yaml").read_text()
    assert "path: medical-7dof.urdf" in text
    path = tmp_path / "m.yaml"
    path.write_text(text.replace("path: medical-7dof.urdf", f"path: {LIBRARY / 'medical-7dof.urdf'}\n  {gravity}"))
    return path


def test_a_gravity_beyond_100_g_is_refused(capsys: Capsys, tmp_path: Path) -> None:
    """gravity: [0, 0, -1e12] overflowed the sampled loop of the design (LinAlgError from budget_design)."""
    path = urdf_model(tmp_path, "gravity: [0, 0, -1e12]")
    for command in (["show", str(path)], ["design", str(path)]):
        refused(capsys, command, r"m\.yaml: rigid_body\.gravity: expected a gravity vector up to 1000 m/s\^2 long "
                r"\(100 g\), got \|g\| = 1e\+12 m/s\^2$")  # fmt: skip
    from flexjoint.model.pinocchio_model import PinocchioModel

    with pytest.raises(ValidationError, match=r"^gravity: expected a gravity vector up to 1000 m/s\^2 long \(100 g\), "
                       r"got \|g\| = 1\.73e\+03 m/s\^2$"):  # fmt: skip
        PinocchioModel(LIBRARY / "medical-7dof.urdf", [f"j{i}" for i in range(1, 8)], (1e3, 1e3, 1e3))


def test_a_loop_that_overflows_its_sampling_is_a_design_error(
    testbed: fj.FlexibleJointRobot, testbed_mimo: fj.Gains
) -> None:
    """The exact discretisation of the predicted noise overflows: a DesignError naming the robot or the gains
    (np.linalg.eigvals stopped on it: "Array must not contain infs or NaNs")."""
    from dataclasses import replace

    from flexjoint.design.command_noise import command_noise
    from flexjoint.errors import DesignError
    from flexjoint.model import ConstantInertia

    upright = replace(testbed, rigid_body=ConstantInertia(1e-6 * np.eye(2), [1e7, 1e7]))  # g' = -1e7 N m/rad at pi
    with pytest.raises(DesignError, match=r"^robot: expected a plant whose loop sampled at 3000 Hz has finite "
                       r"entries, got entries beyond the float range \(its stiffness, inertia or gravity numbers "
                       r"overflow the exact discretisation\)$"):  # fmt: skip
        command_noise(upright, testbed_mimo, q_d=[np.pi, np.pi])
    with pytest.raises(DesignError, match=r"^gains: expected gains whose loop sampled at 3000 Hz has finite entries, "
                       r"got entries beyond the float range \(the gains or lambda_J overflow the motor command\)$"):
        command_noise(testbed, replace(testbed_mimo, K_P=1e308 * np.eye(2)))


def test_a_mode_whose_polynomial_overflows_is_a_design_error() -> None:
    from flexjoint.design.mode_gains import ModeGains, mode_poles
    from flexjoint.errors import DesignError

    with pytest.raises(DesignError, match=r"^mode: expected gains and a mode whose characteristic polynomial has "
                       r"finite coefficients, got \[1\.0, 0\.0, inf, 0\.0, 1e\+307\] \(M_Q = 10 s\^2, lambda_J = 1 "
                       r"s\^2, lambda_D = 0 s\)$"):  # fmt: skip
        mode_poles(10.0, 1.0, 0.0, ModeGains(1e308, 0.0, 0.0, 0.0))


def test_gains_no_gains_file_holds_are_not_written(capsys: Capsys, tmp_path: Path) -> None:
    """A damping of 1e6 N m s/rad needs K_T = 1e13: design -o wrote a file that certify then refused."""
    text = (LIBRARY / "testbed-45.yaml").read_text().replace("[[3.89, -0.3], [-0.3, 1.0]]", "[[1e6, 0], [0, 1e6]]")
    (tmp_path / "m.yaml").write_text(text)
    out = tmp_path / "g.json"
    refused(capsys, ["design", str(tmp_path / "m.yaml"), "--scenario", "none", "-o", str(out)],
            r"^flexjoint: error: K_T: expected gains up to 1e\+12 in size to save \(larger is no controller, and no "
            r"gains file holds it\), got 9\.98e\+12$")  # fmt: skip
    assert not out.exists()


@pytest.mark.parametrize(
    ("old", "new"),
    [
        ("[[3.89, -0.3], [-0.3, 1.0]]", "[[1e-300, 0], [0, 1e-300]]"),  # ZeroDivisionError: the norms underflowed
        ("name: testbed-45", "name: testbed-45\nhome: [10000.0, -10000.0]"),  # a home the gains file refused
    ],
)
def test_extreme_but_valid_models_are_designed_and_certified(capsys: Capsys, tmp_path: Path, old: str,
                                                             new: str) -> None:  # fmt: skip
    text = (LIBRARY / "testbed-45.yaml").read_text()
    assert old in text
    (tmp_path / "m.yaml").write_text(text.replace(old, new))
    model, gains = str(tmp_path / "m.yaml"), str(tmp_path / "g.json")
    assert main(["design", model, "--scenario", "none", "-o", gains]) == 0
    assert "least-damped mode at q_d" in capsys.readouterr().out
    assert main(["certify", model, "--gains", gains, "--scenario", "none", "--json"]) == 0
    out, err = capsys.readouterr()
    assert not err and json.loads(out)["least_damped"]
