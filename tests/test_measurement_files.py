"""Measurement files as labs record them: a DAQ's names, units and CSV dialect, Parquet and HDF5, real
timestamps, a gap, a stuck sensor and unit mistakes, on records of a simulator of the tests' own
(``daq_records``: the test-bed's plant integrated here, not by flexjoint's simulator).

Every refusal is checked by its message: the file, the key or column, what was expected and what came.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
import yaml

from cli_runner import Cli
from daq_records import DAQ_NAMES, bench_record, daq_map, daq_table, write_daq
from flexjoint.errors import DataError, ModelFileError
from flexjoint.identification import Identification, Measurements, identify
from flexjoint.identification.advice import longest_excitation
from flexjoint.identification.columns import parse_column_map
from flexjoint.identification.excitation import MAX_SINE_EVALUATIONS
from flexjoint.identification.reader import read_table, sniff
from flexjoint.identification.timebase import regularise
from flexjoint.model import FlexibleJointRobot, load_model

#: The issue's accuracy of the clean file: K within 2 %, J_m and k_t within 5 %, friction within 10 %.
TOLERANCE = {"K": 0.02, "J_m": 0.05, "k_t": 0.05, "f_c": 0.10, "f_v": 0.10}
GAP = (4000, 4030)  # 30 samples lost at t = 2 s


@pytest.fixture(scope="module")
def robot() -> FlexibleJointRobot:
    return load_model("testbed-45")


def errors(idn: Identification, robot: FlexibleJointRobot) -> dict[str, float]:
    """The largest relative error of each kind of parameter against the truth (the model itself)."""
    r, nz = idn.robot, robot.K != 0
    rel = {"K": (r.K[nz], robot.K[nz]), "J_m": (r.motors.inertia, robot.motors.inertia),
           "k_t": (r.motors.torque_constant, robot.motors.torque_constant),
           "f_c": (r.friction.coulomb, robot.friction.coulomb), "f_v": (r.friction.viscous, robot.friction.viscous)}
    return {k: float(np.max(np.abs(np.asarray(a) / np.asarray(b) - 1.0))) for k, (a, b) in rel.items()}


@pytest.fixture(scope="module")
def clean(robot: FlexibleJointRobot) -> dict[str, np.ndarray]:
    """6 s of the test-bed at 2 kHz on a regular clock."""
    return bench_record(robot, 6.0, 0.0, seed=1)


@pytest.fixture(scope="module")
def jittered(robot: FlexibleJointRobot) -> dict[str, np.ndarray]:
    """The same experiment sampled with a jitter of +-5 % of a step."""
    return bench_record(robot, 6.0, 0.05, seed=1)


@pytest.fixture(scope="module")
def clean_fit(clean: dict[str, np.ndarray], robot: FlexibleJointRobot) -> Identification:
    m = Measurements(clean["t"], clean["current"], clean["theta_m"], clean["tau"], clean["q"], "clean")
    return identify(m.check(robot), robot)


@pytest.fixture(scope="module")
def daq(jittered: dict[str, np.ndarray], tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """The DAQ file of the jittered record with a NaN gap of 30 samples, and its column map."""
    root = tmp_path_factory.mktemp("daq")
    path = write_daq(root / "run.csv", daq_table(jittered, GAP))
    cmap = root / "daq.yaml"
    cmap.write_text(yaml.safe_dump(daq_map()), encoding="utf-8")
    return path, cmap


@pytest.fixture(scope="module")
def daq_fit(daq: tuple[Path, Path], robot: FlexibleJointRobot) -> Identification:
    return identify(Measurements.read(daq[0], robot, columns=daq[1]), robot)


# ------------------------------------------------------------------ the issue's DAQ file


def test_the_clean_record_is_within_the_issues_accuracy(clean_fit: Identification, robot: FlexibleJointRobot) -> None:
    err = errors(clean_fit, robot)
    assert all(err[k] < TOLERANCE[k] for k in TOLERANCE), err
    assert clean_fit.trustworthy, clean_fit.warnings


def test_the_daq_file_identifies_as_well_as_the_clean_record(
    daq_fit: Identification, clean_fit: Identification, robot: FlexibleJointRobot
) -> None:
    err, ref = errors(daq_fit, robot), errors(clean_fit, robot)
    assert all(err[k] < TOLERANCE[k] for k in TOLERANCE), err
    # as good as the clean record, to within the noise of another set of samples
    assert all(err[k] < max(3.0 * ref[k], 0.2 * TOLERANCE[k]) for k in TOLERANCE), (err, ref)
    assert daq_fit.trustworthy, daq_fit.warnings
    rec = daq_fit.record
    assert rec is not None and rec.filled is not None and len(rec.segments()) == 2
    assert rec.notes[0].startswith("lost samples from t = 1.99")
    assert re.match(r"the sample times deviate from the mean step 0\.5 ms by up to 9\.[0-9]+ % of it", rec.notes[1])


def test_what_was_read_is_told(daq: tuple[Path, Path], robot: FlexibleJointRobot) -> None:
    dialect, names = sniff(daq[0])
    assert names == list(DAQ_NAMES.values())
    assert dialect.describe() == ("text, ';' separated, decimal ',', a byte-order mark, 2 lines before the header, a "
                                  "unit row")
    m = Measurements.read(daq[0], robot, columns=daq[1])
    assert m.stated("theta_m_1") == "theta_m_1 (column Motor1_Pos, deg)"
    assert dict(m.file_units)["current_1"] == "mA"


def test_the_same_data_as_parquet_and_hdf5_give_the_same_estimates(
    daq: tuple[Path, Path], jittered: dict[str, np.ndarray], daq_fit: Identification, robot: FlexibleJointRobot,
    tmp_path: Path,
) -> None:  # fmt: skip
    import h5py
    import pandas as pd

    table = daq_table(jittered, GAP)
    # what the CSV holds: ten significant digits
    frame = pd.DataFrame({k: np.array([float(f"{x:.10g}") for x in v]) for k, v in table.items()})
    frame.to_parquet(tmp_path / "run.data")  # told by its content, not its name
    with h5py.File(tmp_path / "run.h5", "w") as f:
        g = f.create_group("record")
        for k in frame.columns:
            g.create_dataset(k, data=frame[k].to_numpy())
    for name in ("run.data", "run.h5"):
        fit = identify(Measurements.read(tmp_path / name, robot, columns=daq[1]), robot)
        np.testing.assert_allclose(fit.robot.K, daq_fit.robot.K, rtol=1e-9, err_msg=name)
        np.testing.assert_allclose(fit.robot.motors.inertia, daq_fit.robot.motors.inertia, rtol=1e-9, err_msg=name)
        np.testing.assert_allclose(fit.robot.friction.coulomb, daq_fit.robot.friction.coulomb, rtol=1e-9)
    # and the DataFrame itself, the Python route
    fit = identify(Measurements.from_frame(frame, robot, columns=daq_map()), robot)
    np.testing.assert_allclose(fit.robot.K, daq_fit.robot.K, rtol=1e-9)


def test_the_command_line_identifies_the_daq_file(daq: tuple[Path, Path], cli: Cli, tmp_path: Path) -> None:
    out_dir = tmp_path / "out"
    code, out, err = cli("identify", str(daq[0]), "--model", "testbed-45", "--columns", str(daq[1]), "-o", str(out_dir))
    assert code == 0, err
    assert "record: lost samples from t = 1.99" in out
    assert (out_dir / "testbed-45-identified.yaml").is_file()
    assert "- record: the sample times deviate" in (out_dir / "report.md").read_text(encoding="utf-8")


# ------------------------------------------------------------------ unit mistakes


@pytest.mark.parametrize(("units", "message"), [
    ({"theta_m": "rad", "q": "rad"}, r"K\[j4,j4\] = [0-9.]+ \(0\.0174[0-9]* x the model's 2976\), .*: a unit mistake, "
     r"not a test-bed this far from its model: the positions look 57\.3 times too large \(180/pi, degrees read as "
     r"radians\): check the unit of theta_m_1 \(column Motor1_Pos, rad; the file says deg\), theta_m_2 \(column "
     r"Motor2_Pos, rad; the file says deg\), q_1 \(column Link1_Pos, rad; the file says deg\), q_2 \(column "
     r"Link2_Pos, rad; the file says deg\) in the column map; the identified model is not trustworthy"),
    ({"current": "A"}, r"^torque_constant\[1\] = 0\.00500[0-9]* \(0\.001[0-9]* x the model's 5\), torque_constant\[2\] "
     r".*: the currents look 1000 times too large \(1000, a milli-unit read as the unit: mA as A, N mm as N m, ms as "
     r"s\): check the unit of current_1 \(column I_Motor1, A; the file says mA\), current_2 \(column I_Motor2, A; "
     r"the file says mA\) in the column map"),
])  # fmt: skip
def test_a_map_with_the_wrong_unit_warns_naming_it(
    daq: tuple[Path, Path], robot: FlexibleJointRobot, units: dict[str, str], message: str
) -> None:
    fit = identify(Measurements.read(daq[0], robot, columns=daq_map(units)), robot)
    assert not fit.trustworthy
    found = [w for w in fit.warnings if "a unit mistake, not a test-bed" in w]
    assert len(found) == 1 and re.search(message, found[0]), fit.warnings
    assert fit.advice is None  # no experiment advised when a check fails


@pytest.mark.slow
def test_strict_exits_3_on_a_unit_mistake(daq: tuple[Path, Path], cli: Cli, tmp_path: Path) -> None:
    wrong = tmp_path / "wrong.yaml"
    wrong.write_text(yaml.safe_dump(daq_map({"current": "A"})), encoding="utf-8")
    argv = ("identify", str(daq[0]), "--model", "testbed-45", "--columns", str(wrong))
    code, _, err = cli(*argv, "-o", str(tmp_path / "a"))
    assert code == 0 and "the currents look 1000 times too large" in err, err
    assert err.splitlines()[-1] == ("flexjoint: warning: a check against the model's values failed (a unit mistake, "
                                    "above): the identified model is not trustworthy")  # fmt: skip
    code, _, err = cli(*argv, "-o", str(tmp_path / "b"), "--strict")
    assert code == 3, err


@pytest.mark.parametrize(("units", "message"), [
    ({"theta_m": "rad"}, r"run\.csv: theta_m_1, theta_m_2 / q_1: expected motor positions that follow the link "
     r"position q_1 through T, in one unit \(the deflection is small: T theta_m and q span alike\), got T theta_m "
     r"spanning 5[0-9]\.[0-9]+ times q_1: a factor of 180/pi, degrees read as radians; theta_m_1 \(column Motor1_Pos, "
     r"rad; the file says deg\), theta_m_2 \(column Motor2_Pos, rad; the file says deg\) look read in the wrong unit$"),
    ({"q": "rad"}, r"got T theta_m spanning 0\.017[0-9]+ times q_1: a factor of 180/pi, degrees read as radians; q_1 "
     r"\(column Link1_Pos, rad; the file says deg\) looks read in the wrong unit$"),
])  # fmt: skip
def test_positions_in_two_units_are_refused_naming_them(
    daq: tuple[Path, Path], robot: FlexibleJointRobot, units: dict[str, str], message: str
) -> None:
    with pytest.raises(DataError, match=message):
        Measurements.read(daq[0], robot, columns=daq_map(units))


def test_motor_positions_in_encoder_counts_are_refused(
    clean: dict[str, np.ndarray], robot: FlexibleJointRobot, tmp_path: Path
) -> None:
    import pandas as pd

    counts = clean["theta_m"] / robot.sensors.encoder_resolution
    frame = pd.DataFrame({"t": clean["t"], "current_1": clean["current"][:, 0], "current_2": clean["current"][:, 1],
                          "theta_m_1": counts[:, 0], "theta_m_2": counts[:, 1], "tau_1": clean["tau"][:, 0],
                          "tau_2": clean["tau"][:, 1], "q_1": clean["q"][:, 0], "q_2": clean["q"][:, 1]})  # fmt: skip
    with pytest.raises(DataError, match=r"^<DataFrame>: theta_m_1, theta_m_2 / q_1: .* a factor of 3\.338e\+05, the "
                       r"model's motor encoder's counts per radian \(counts read as radians\); theta_m_1 \(column "
                       r"theta_m_1, rad\), theta_m_2 \(column theta_m_2, rad\) look read in the wrong "
                       r"unit$"):  # fmt: skip
        Measurements.from_frame(frame, robot)
    cpr = 2.0 * np.pi / robot.sensors.encoder_resolution
    cmap = {"time": {"column": "t", "unit": "s"}, "signals": {
        **{f"{p}_{k}": {"column": f"{p}_{k}", "unit": "N m" if p == "tau" else "A" if p == "current" else "rad"}
           for p in ("current", "tau", "q") for k in (1, 2)},
        **{f"theta_m_{k}": {"column": f"theta_m_{k}", "unit": "counts", "counts_per_rev": cpr} for k in (1, 2)}}}
    m = Measurements.from_frame(frame, robot, columns=cmap)
    np.testing.assert_allclose(m.theta_m, clean["theta_m"], rtol=1e-12, atol=1e-15)


# ------------------------------------------------------------------ faults


def test_a_stuck_torque_sensor_is_reported_with_its_time_and_left_out(
    clean: dict[str, np.ndarray], clean_fit: Identification, robot: FlexibleJointRobot
) -> None:
    tau = clean["tau"].copy()
    tau[6000:6100, 0] = 25.0  # 50 ms at t = 3 s
    m = Measurements(clean["t"], clean["current"], clean["theta_m"], tau, clean["q"], "stuck").check(robot)
    fit = identify(m, robot)
    assert fit.warnings[0] == ("tau_1: the torque sensor reads 25 N m in every sample from t = 3 s to 3.0495 s (49.5 "
                               "ms, 100 samples): clipped at the column's largest value; that span is left out of "
                               "the fit as a gap between segments")  # fmt: skip
    err = errors(fit, robot)
    assert all(err[k] < TOLERANCE[k] for k in TOLERANCE), err


def test_a_diverging_model_is_not_written_as_a_model_file(clean_fit: Identification, tmp_path: Path) -> None:
    from flexjoint.identification.report import save_identification
    from flexjoint.identification.validate import Validation

    assert clean_fit.record is not None
    m = clean_fit.record
    nan = {name: [float("nan")] * 2 for name in ("tau", "theta_m", "dtheta_m", "q")}
    val = Validation(m, None, nan, dict(nan), ["the identified model diverges at t = 1.25 ms ..."],
                     undefined="the identified model diverged at t = 1.25 ms when simulated on the measured current")
    result = save_identification(tmp_path, load_model("testbed-45"), "run.csv", m, clean_fit, val)
    assert result["model_diverges"] and not result["trustworthy"]
    assert sorted(p.name for p in tmp_path.glob("*.yaml")) == ["testbed-45-identified-DIVERGES-not-a-model.yaml",
                                                               "uncertainty.yaml"]  # fmt: skip
    assert result["warnings"][-1] == ("the identified model diverges on its own record: written as testbed-45-"
                                      "identified-DIVERGES-not-a-model.yaml, not as a model file to design with")


# ------------------------------------------------------------------ advice


def test_advised_records_are_ones_excite_makes() -> None:
    for band, rate in (((0.5, 142.2), 3000.0), ((0.5, 40.0), 2000.0), ((0.2, 900.0), 8000.0)):
        d = longest_excitation(2, band, rate)
        freqs = int(np.floor(band[1] * d)) - int(np.ceil(band[0] * d)) + 1
        assert round(d * rate) * freqs * 2 <= MAX_SINE_EVALUATIONS
        more = d + 1.0
        freqs = int(np.floor(band[1] * more)) - int(np.ceil(band[0] * more)) + 1
        assert d == 600.0 or round(more * rate) * freqs * 2 > MAX_SINE_EVALUATIONS
    assert longest_excitation(2, (0.5, 142.2), 3000.0) < 600.0  # the issue's advice of 600 s at 3 kHz


# ------------------------------------------------------------------ reading: dialects, formats, maps


def write(tmp_path: Path, name: str, text: str, encoding: str = "utf-8") -> Path:
    path = tmp_path / name
    path.write_bytes(text.encode(encoding))
    return path


@pytest.mark.parametrize(("text", "encoding"), [
    ('"Time [s]"\t"I 1"\n0\t1.5\n1\t2.5\n', "utf-8"),
    ("% exported\n\nTime [s]|I 1\n0|1.5\n1|2.5\n", "utf-8"),
    ("Time [s];I 1\ns;A\n0;1,5\n1;2,5\n", "utf-8-sig"),
    ("Time [s]\tI 1\n0\t1.5\n# a note\n1\t2.5\n", "utf-16"),
])  # fmt: skip
def test_text_dialects_read_alike(tmp_path: Path, text: str, encoding: str) -> None:
    table = read_table(write(tmp_path, "f.txt", text, encoding))
    assert table.names == ["Time [s]", "I 1"]
    np.testing.assert_array_equal(table.columns["I 1"], [1.5, 2.5])
    assert table.units["Time [s]"] == "s"


def test_white_space_separates_too(tmp_path: Path) -> None:
    table = read_table(write(tmp_path, "f.txt", "t  I_1\n0   1.5\n1 2.5\n"))
    assert table.names == ["t", "I_1"] and table.columns["I_1"].tolist() == [1.5, 2.5]


def test_a_missing_column_shows_the_header_read(tmp_path: Path, robot: FlexibleJointRobot) -> None:
    path = write(tmp_path, "f.csv", "Time;Motor1_Pos\n0;1\n1;2\n")
    with pytest.raises(DataError, match=rf"^{re.escape(str(path))}: expected the columns t, current_1, .*, got missing "
                       r"t, current_1, .* in the header read \(text, ';' separated, decimal '\.'\): Time, "
                       r"Motor1_Pos$"):  # fmt: skip
        Measurements.read(path, robot)


def test_binary_files_that_are_no_known_format_are_refused(tmp_path: Path, robot: FlexibleJointRobot) -> None:
    path = tmp_path / "f.bin"
    path.write_bytes(bytes(range(256)) * 4)
    with pytest.raises(DataError, match=r"expected a measurement file: delimited text \(UTF-8 or UTF-16\), Parquet or "
                       r"HDF5, got bytes that are none of them"):  # fmt: skip
        Measurements.read(path, robot)


@pytest.mark.parametrize(("change", "key", "message"), [
    (lambda m: m.update(extra=1), "extra", r"expected only the keys time and signals, got 'extra'"),
    (lambda m: m["signals"].pop("tau_2"), "signals.tau_2", r"expected every signal the model needs, got none for "
     r"tau_2"),
    (lambda m: m["signals"]["tau_1"].update(unit="kN m"), "signals.tau_1.unit", r"expected a torque's unit, one of "
     r"N m, N mm, got 'kN m'"),
    (lambda m: m["time"].update(unit="min"), "time.unit", r"expected a time's unit, one of s, ms, us, µs, epoch s, "
     r"epoch ms, got 'min'"),
    (lambda m: m["signals"]["q_1"].update(gain=2), "signals.q_1.gain", r"expected one of the keys column, unit, "
     r"scale, offset, counts_per_rev, got 'gain'"),
    (lambda m: m["signals"].update(tau_3={"column": "x", "unit": "N m"}), "signals.tau_3", r"expected a signal of the "
     r"model's 2 joints \(.*\), got 'tau_3'"),
    (lambda m: m["signals"]["theta_m_1"].update(unit="counts"), "signals.theta_m_1.counts_per_rev", r"expected the "
     r"encoder's counts per revolution with unit counts, got nothing"),
])  # fmt: skip
def test_a_bad_column_map_is_refused_naming_the_key(change: object, key: str, message: str) -> None:
    cmap = daq_map()
    change(cmap)  # type: ignore[operator]
    with pytest.raises(ModelFileError, match=rf"^daq\.yaml: {re.escape(key)}: {message}$"):
        parse_column_map(cmap, 2, ("j4", "j5"), "daq.yaml")


def test_joint_names_and_numbers_of_the_model_name_columns(clean: dict[str, np.ndarray], robot: FlexibleJointRobot
                                                          ) -> None:  # fmt: skip
    import pandas as pd

    cols = {"t": clean["t"], "current_1": clean["current"][:, 0], "current_2": clean["current"][:, 1],
            "theta_m_1": clean["theta_m"][:, 0], "theta_m_2": clean["theta_m"][:, 1], "tau_4": clean["tau"][:, 0],
            "tau_j5": clean["tau"][:, 1], "q_4": clean["q"][:, 0], "q_j5": clean["q"][:, 1]}  # fmt: skip
    m = Measurements.from_frame(pd.DataFrame(cols), robot)
    np.testing.assert_array_equal(m.tau, clean["tau"])
    np.testing.assert_array_equal(m.q, clean["q"])


def test_resampling_errors_are_the_documented_ones() -> None:
    rng = np.random.default_rng(0)
    h = 1.0 / 2000.0
    t = np.arange(20000) * h + rng.uniform(-0.05, 0.05, 20000) * h
    t[0] = 0.0
    for f, bound in ((20.0, 3e-7), (114.0, 1e-4)):  # timebase's module doc
        g, v, _ = regularise(t, {"x": np.sin(2 * np.pi * f * t)}, set(), "s")
        assert np.max(np.abs(v["x"] - np.sin(2 * np.pi * f * g))) < bound
    # the held current's integral is kept
    i = np.sin(2 * np.pi * 7.0 * t)
    g, v, _ = regularise(t, {"i": i}, {"i"}, "s")
    exact = np.interp(g, t, np.concatenate([[0.0], np.cumsum(i[:-1] * np.diff(t))]))
    assert np.max(np.abs(np.concatenate([[0.0], np.cumsum(v["i"][:-1]) * h]) - exact)) < 1e-7


def test_time_in_ms_read_as_seconds_says_so_and_epoch_time_starts_at_zero(
    clean: dict[str, np.ndarray], robot: FlexibleJointRobot
) -> None:
    import pandas as pd

    cols = {"t": clean["t"] * 1e3, **{f"{p}_{k}": clean[p][:, k - 1] for p in ("current", "theta_m", "tau", "q")
                                      for k in (1, 2)}}  # fmt: skip
    with pytest.raises(DataError, match=r"^<DataFrame>: t: expected a sample rate of at least 911 Hz \(8 samples per "
                       r"period of the fastest joint resonance, 113\.8 Hz\), got 2\.0 Hz \(time in ms\? declare it in "
                       r"the column map: time: \{column: \.\.\., unit: ms\}\)$"):  # fmt: skip
        Measurements.from_frame(pd.DataFrame(cols), robot)
    cmap = {"time": {"column": "t", "unit": "epoch ms"}, "signals": {
        f"{p}_{k}": {"column": f"{p}_{k}", "unit": {"current": "A", "tau": "N m"}.get(p, "rad")}
        for p in ("current", "theta_m", "tau", "q") for k in (1, 2)}}  # fmt: skip
    cols["t"] = cols["t"] + 1.7e12  # ms since 1970
    m = Measurements.from_frame(pd.DataFrame(cols), robot, columns=cmap)
    assert m.t[0] == 0.0 and m.rate_hz == pytest.approx(2000.0, rel=1e-6)


def test_hdf5_layouts_are_read_by_their_content(tmp_path: Path) -> None:
    import h5py

    a, b = np.arange(5.0), np.arange(5.0) ** 2
    with h5py.File(tmp_path / "compound.bin", "w") as f:
        rec = np.zeros(5, dtype=[("t", "f8"), ("I_1", "f4")])
        rec["t"], rec["I_1"] = a, b
        f.create_dataset("log", data=rec)
    with h5py.File(tmp_path / "matrix.h5", "w") as f:
        d = f.create_dataset("data", data=np.column_stack([a, b]))
        d.attrs["columns"] = ["t", "I_1"]
    with h5py.File(tmp_path / "other.h5", "w") as f:
        f.create_dataset("image", data=np.zeros((3, 3)))
    for name in ("compound.bin", "matrix.h5"):
        table = read_table(tmp_path / name)
        assert table.names == ["t", "I_1"] and table.form == "HDF5", name
        np.testing.assert_array_equal(table.columns["I_1"], b)
    with pytest.raises(DataError, match=r"other\.h5: expected an HDF5 file of columns: equal-length 1-D datasets, a "
                       r"compound dataset, or a 2-D dataset with a 'columns' attribute, got the datasets image "
                       r"\(3, 3\)$"):  # fmt: skip
        read_table(tmp_path / "other.h5")


def test_the_separator_and_decimal_mark_may_be_set(tmp_path: Path, cli: Cli) -> None:
    path = write(tmp_path, "f.txt", "t:I_1\n0:1,5\n1:2,5\n")
    table = read_table(path, separator=":", decimal=",")
    assert table.columns["I_1"].tolist() == [1.5, 2.5]
    with pytest.raises(DataError, match=r"expected a separator of one character \(or tab, space\), got '::'$"):
        read_table(path, separator="::")
    code, out, err = cli("identify", str(path), "--model", "testbed-45", "--sep", ":", "--decimal", ",", "-o",
                         str(tmp_path / "o"))  # fmt: skip
    assert code == 2 and out == "", err
    assert re.search(r"got missing current_1, .* in the header read \(text, ':' separated, decimal ','\): t, I_1$",
                     err.strip()), err  # fmt: skip


def test_a_long_records_delays_are_searched_on_its_middle(
    clean: dict[str, np.ndarray], clean_fit: Identification, robot: FlexibleJointRobot,
    monkeypatch: pytest.MonkeyPatch,
) -> None:  # fmt: skip
    import flexjoint.identification.fit as fit

    m = Measurements(clean["t"], clean["current"], clean["theta_m"], clean["tau"], clean["q"], "clean").check(robot)
    monkeypatch.setattr(fit, "MAX_SEARCH_SAMPLES", 6000)
    assert fit.search_part(m) == (3000, 9000)
    part = fit.identify(m, robot)
    for col, d in clean_fit.delays_s.items():  # the same delays, to a fraction of their resolution (0.1 sample)
        assert abs(part.delays_s[col] - d) < 0.02 / 2000.0, col
    np.testing.assert_allclose(part.robot.K, clean_fit.robot.K, rtol=1e-3)


def test_the_documented_python_route_from_a_dataframe(daq: tuple[Path, Path], jittered: dict[str, np.ndarray],
                                                      robot: FlexibleJointRobot, tmp_path: Path) -> None:  # fmt: skip
    """docs/identification.md, "From a pandas DataFrame, in Python", as written there."""
    import pandas as pd

    from flexjoint.identification import validate
    from flexjoint.identification.report import save_identification

    pd.DataFrame(daq_table(jittered, GAP)).to_parquet(tmp_path / "run.parquet")
    frame = pd.read_parquet(tmp_path / "run.parquet")
    meas = Measurements.from_frame(frame, robot, columns=str(daq[1]))
    idn = identify(meas, robot)
    assert idn.record is not None
    val = validate(idn.robot, idn.record)
    (tmp_path / "identified").mkdir()
    result = save_identification(tmp_path / "identified", robot, "run.parquet", idn.record, idn, val)
    assert result["trustworthy"], result["warnings"]
    assert val.note is not None and val.note.startswith("validated on the first of the record's 2 segments, t = 0-")
    assert (tmp_path / "identified" / "testbed-45-identified.yaml").is_file()


def test_a_torque_declared_in_n_mm_that_is_in_n_m_is_refused_naming_the_map(
    daq: tuple[Path, Path], robot: FlexibleJointRobot
) -> None:
    with pytest.raises(DataError, match=r"run\.csv: tau_2: expected a joint torque that varies by more than its sensor "
                       r"resolves .*, got a range of 0\.00[0-9]+ N m \(read as tau_2 \(column JointTorque_2, N mm; the "
                       r"file says N m\)\)$"):  # fmt: skip
        Measurements.read(daq[0], robot, columns=daq_map({"tau": "N mm"}))


def test_some_of_the_controllers_columns_are_refused_naming_the_record(
    clean: dict[str, np.ndarray], robot: FlexibleJointRobot
) -> None:
    import pandas as pd

    cols = {"t": clean["t"], **{f"{p}_{k}": clean[p][:, k - 1] for p in ("current", "theta_m", "tau", "q")
                                for k in (1, 2)}, "controller_current_1": clean["current"][:, 0]}  # fmt: skip
    with pytest.raises(DataError, match=r"^run-7: expected all of the columns controller_current_1, "
                       r"controller_current_2 \(a closed-loop record\) or none, got missing controller_current_2$"):
        Measurements.from_frame(pd.DataFrame(cols), robot, source="run-7")


def _dialect(table: dict[str, np.ndarray], sep: str, decimal: str, header: str, encoding: str) -> bytes:
    """The DAQ table in another dialect: separator, decimal mark, header style ("quoted", "comments", "plain")."""
    names = list(table)
    head = sep.join(f'"{c}"' if header == "quoted" else c for c in names)
    cols = [np.char.mod("%.10g", table[c]) for c in names]
    if decimal == ",":
        cols = [np.char.replace(c, ".", ",") for c in cols]
    for c, name in zip(cols, names, strict=True):
        c[np.isnan(table[name])] = ""
    lines = (["% logged by the DAQ", "// channel list below", ""] if header == "comments" else []) + [head]
    lines += [sep.join(row) for row in zip(*cols, strict=True)]
    return ("\n".join(lines) + "\n").encode(encoding)  # utf-16 and utf-8-sig write their byte-order marks


@pytest.mark.parametrize(("sep", "decimal", "header", "encoding"), [
    ("\t", ".", "quoted", "utf-8"), (",", ".", "comments", "utf-8"), (" ", ".", "plain", "utf-8"),
    ("|", ",", "plain", "utf-8"), ("\t", ",", "plain", "utf-16"), (";", ".", "quoted", "utf-8-sig"),
])  # fmt: skip
def test_the_daq_record_in_any_dialect_reads_the_same(
    daq: tuple[Path, Path], jittered: dict[str, np.ndarray], robot: FlexibleJointRobot, tmp_path: Path,
    sep: str, decimal: str, header: str, encoding: str,
) -> None:  # fmt: skip
    ref = Measurements.read(daq[0], robot, columns=daq[1])
    path = tmp_path / "variant.txt"
    path.write_bytes(_dialect(daq_table(jittered, GAP), sep, decimal, header, encoding))
    m = Measurements.read(path, robot, columns=daq[1])
    for name in ("t", "current", "theta_m", "tau", "q"):
        np.testing.assert_array_equal(getattr(m, name), getattr(ref, name), err_msg=name)
    assert m.filled is not None and np.array_equal(m.filled, ref.filled)


def test_date_times_read_as_seconds_from_the_first(clean: dict[str, np.ndarray], robot: FlexibleJointRobot,
                                          tmp_path: Path) -> None:  # fmt: skip
    import pandas as pd

    stamps = pd.Timestamp("2026-12-24 10:00:00") + pd.to_timedelta(clean["t"], unit="s")
    cols = {"Time": stamps, **{f"{p}_{k}": clean[p][:, k - 1] for p in ("current", "theta_m", "tau", "q")
                               for k in (1, 2)}}  # fmt: skip
    cmap = {"time": {"column": "Time", "unit": "epoch s"}, "signals": {
        f"{p}_{k}": {"column": f"{p}_{k}", "unit": {"current": "A", "tau": "N m"}.get(p, "rad")}
        for p in ("current", "theta_m", "tau", "q") for k in (1, 2)}}  # fmt: skip
    frame = pd.DataFrame(cols)
    frame.to_parquet(tmp_path / "stamped.parquet")
    for m in (Measurements.from_frame(frame, robot, columns=cmap),
              Measurements.read(tmp_path / "stamped.parquet", robot, columns=cmap)):
        assert m.t[0] == 0.0 and not m.notes  # exact: no resampling of a regular clock
        np.testing.assert_allclose(m.t, clean["t"], atol=1e-9)


def test_simulate_experiment_names_the_joint_columns_by_the_models_joints(cli: Cli, tmp_path: Path) -> None:
    x, m = tmp_path / "x.csv", tmp_path / "m.csv"
    assert cli("excite", "testbed-45", "-o", str(x), "--duration", "2")[0] == 0
    code, _, err = cli("simulate-experiment", "testbed-45", "--excitation", str(x), "-o", str(m), "--joint-names")
    assert code == 0, err
    assert m.read_text(encoding="utf-8").splitlines()[0] == ("t,current_1,current_2,theta_m_1,theta_m_2,tau_j4,"
                                                             "tau_j5,q_j4,q_j5")  # fmt: skip
    robot = load_model("testbed-45")
    assert Measurements.read(m, robot).tau.shape == (4000, 2)  # read by the joint names as by the numbers
