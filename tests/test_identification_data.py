"""Identification data: the measurement CSV and its checks, the multisine excitation, synthetic experiments.

Every refusal is checked by its message: it must name the file and the column or
the row at fault, and what was expected.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import flexjoint
from flexjoint.errors import DataError, ValidationError
from flexjoint.identification import (
    Measurements,
    columns_for,
    load_excitation,
    load_measurements,
    multisine,
    read_excitation,
    read_measurements,
    save_excitation,
    simulate_experiment,
    write_excitation,
)
from flexjoint.identification.data import MIN_SAMPLES_PER_PERIOD
from flexjoint.identification.excitation import LINK_ENCODER_RESOLUTION
from flexjoint.model import FlexibleJointRobot, load_model
from flexjoint.simulation.simulate import Sensors

HEADER_2 = ["t", "current_1", "current_2", "theta_m_1", "theta_m_2", "tau_1", "tau_2", "q_1", "q_2"]


@pytest.fixture(scope="module")
def robot() -> FlexibleJointRobot:
    return load_model("testbed-45")


@pytest.fixture(scope="module")
def excitation(robot: FlexibleJointRobot) -> tuple[np.ndarray, np.ndarray]:
    """2 s of the default multisine at 2 kHz (enough for every check, fast to simulate)."""
    return multisine(robot, duration=2.0)


@pytest.fixture(scope="module")
def experiment(robot: FlexibleJointRobot, excitation: tuple[np.ndarray, np.ndarray]) -> Measurements:
    t, current = excitation
    return simulate_experiment(robot, t, current, seed=3)


@pytest.fixture(scope="module")
def csv_lines(experiment: Measurements, tmp_path_factory: pytest.TempPathFactory) -> list[str]:
    """The experiment as written by ``save_csv``: header, then one line per sample."""
    path = experiment.save_csv(tmp_path_factory.mktemp("csv") / "m.csv")
    return path.read_text(encoding="utf-8").splitlines()


def write(tmp_path: Path, lines: list[str], name: str = "data.csv") -> Path:
    path = tmp_path / name
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def edit_cell(lines: list[str], data_row: int, column: str, value: str) -> list[str]:
    """A copy of the CSV lines with one cell replaced (``data_row`` counted from 1 after the header)."""
    out = list(lines)
    col = out[0].split(",").index(column)
    cells = out[data_row].split(",")
    cells[col] = value
    out[data_row] = ",".join(cells)
    return out


def with_time(lines: list[str], t: np.ndarray) -> list[str]:
    """A copy of the CSV lines with the time column replaced."""
    out = [lines[0]]
    for line, ti in zip(lines[1:], t, strict=True):
        out.append(",".join([f"{ti:.12g}", *line.split(",")[1:]]))
    return out


def printed(a: np.ndarray) -> np.ndarray:
    """What ``%.12g`` keeps of every value."""
    return np.array([float(f"{v:.12g}") for v in a.ravel()]).reshape(a.shape)


# ------------------------------------------------------------------ the CSV format


def test_columns_for_is_the_documented_header() -> None:
    assert columns_for(2) == HEADER_2
    assert columns_for(1) == ["t", "current_1", "theta_m_1", "tau_1", "q_1"]
    assert len(columns_for(7)) == 1 + 4 * 7


def test_write_then_read_round_trips_within_the_printed_precision(
    experiment: Measurements, robot: FlexibleJointRobot, tmp_path: Path
) -> None:
    path = experiment.save_csv(tmp_path / "m.csv")
    assert path.read_text(encoding="utf-8").splitlines()[0] == ",".join(HEADER_2)
    back = load_measurements(path, robot)
    assert back.source == str(path)
    assert back.n == 2
    assert back.rate_hz == pytest.approx(2000.0, rel=1e-9)
    for name in ("t", "current", "theta_m", "tau", "q"):
        a, b = getattr(experiment, name), getattr(back, name)
        assert b.shape == a.shape, name
        np.testing.assert_array_equal(b, printed(a), err_msg=name)
    # and the printed values are the originals to 12 significant digits
    np.testing.assert_allclose(back.tau, experiment.tau, rtol=1e-11, atol=1e-300)


def test_columns_may_come_in_any_order_with_extra_ones(
    csv_lines: list[str], robot: FlexibleJointRobot, tmp_path: Path
) -> None:
    header = csv_lines[0].split(",")
    order = list(reversed(range(len(header))))
    lines = [",".join([*(header[i] for i in order), "temperature"])]
    for line in csv_lines[1:]:
        cells = line.split(",")
        lines.append(",".join([*(cells[i] for i in order), "21.5"]))
    m = load_measurements(write(tmp_path, lines), robot)
    ref = load_measurements(write(tmp_path, csv_lines, "ref.csv"), robot)
    for name in ("t", "current", "theta_m", "tau", "q"):
        np.testing.assert_array_equal(getattr(m, name), getattr(ref, name), err_msg=name)


# ------------------------------------------------------------------ refused data


def test_missing_file(robot: FlexibleJointRobot, tmp_path: Path) -> None:
    path = tmp_path / "nowhere.csv"
    with pytest.raises(
        DataError, match=rf"^{re.escape(str(path))}: expected a measurement CSV file, got no such file$"
    ):
        load_measurements(path, robot)


def test_missing_column_is_named(csv_lines: list[str], robot: FlexibleJointRobot, tmp_path: Path) -> None:
    drop = HEADER_2.index("tau_2")
    lines = [",".join(c for i, c in enumerate(line.split(",")) if i != drop) for line in csv_lines]
    path = write(tmp_path, lines)
    with pytest.raises(
        DataError, match=rf"^{re.escape(str(path))}: expected the columns t, current_1, .*, got missing tau_2 in the "
        r"header read \(text, ',' separated, decimal '\.'\): t, current_1, current_2, theta_m_1, theta_m_2, tau_1, "
        r"q_1, q_2$",
    ):
        load_measurements(path, robot)


@pytest.mark.parametrize(("column", "value"), [("q_1", "inf"), ("tau_2", "-inf")])
def test_a_value_that_is_not_finite_is_named_by_column_and_row(
    csv_lines: list[str], robot: FlexibleJointRobot, tmp_path: Path, column: str, value: str
) -> None:
    path = write(tmp_path, edit_cell(csv_lines, 101, column, value))
    with pytest.raises(
        DataError, match=rf"^{re.escape(str(path))}: {column}: expected finite values, got {value} in data row 101$"
    ):
        load_measurements(path, robot)


def test_a_cell_that_is_not_a_number_is_named_with_the_dialect_read(
    csv_lines: list[str], robot: FlexibleJointRobot, tmp_path: Path
) -> None:
    path = write(tmp_path, edit_cell(csv_lines, 101, "current_1", "abc"))
    with pytest.raises(
        DataError, match=rf"^{re.escape(str(path))}: current_1: expected numbers, got 'abc' in data row 101 \(read as "
        r"text, ',' separated, decimal '\.'\)$",
    ):
        load_measurements(path, robot)


@pytest.mark.parametrize(("column", "value"), [("tau_2", "nan"), ("theta_m_2", "")])
def test_a_lost_value_splits_the_record(
    csv_lines: list[str], robot: FlexibleJointRobot, tmp_path: Path, column: str, value: str
) -> None:
    m = load_measurements(write(tmp_path, edit_cell(csv_lines, 101, column, value)), robot)
    assert m.filled is not None and np.flatnonzero(m.filled).tolist() == [100]
    assert m.segments() == [(0, 100), (101, len(csv_lines) - 1)]
    assert np.all(np.isfinite(m.tau)) and np.all(np.isfinite(m.theta_m))
    assert m.notes[0].startswith("lost samples from t = 0.0495 s to 0.0505 s (1 samples on the 0.5 ms grid)")


def test_nan_in_arrays_is_named_by_column_and_row(experiment: Measurements, robot: FlexibleJointRobot) -> None:
    tau = experiment.tau.copy()
    tau[41, 1] = np.nan
    m = Measurements(experiment.t, experiment.current, experiment.theta_m, tau, experiment.q, "bench-run-7")
    with pytest.raises(DataError, match=r"^bench-run-7: tau_2: expected finite values, got nan in data row 42$"):
        m.check(robot)
    t = experiment.t.copy()
    t[5] = np.inf
    m = Measurements(t, experiment.current, experiment.theta_m, experiment.tau, experiment.q, "bench-run-7")
    with pytest.raises(DataError, match=r"^bench-run-7: t: expected finite values, got inf in data row 6$"):
        m.check(robot)


def test_time_that_does_not_increase(csv_lines: list[str], robot: FlexibleJointRobot, tmp_path: Path) -> None:
    t = np.arange(len(csv_lines) - 1) / 2000.0
    t[50] = t[48]  # data row 51 goes back in time
    path = write(tmp_path, with_time(csv_lines, t))
    with pytest.raises(
        DataError,
        match=rf"^{re.escape(str(path))}: t: expected increasing time, "
        r"got t = 0\.024 s after 0\.0245 s in data row 51$",
    ):
        load_measurements(path, robot)
    t = np.arange(len(csv_lines) - 1) / 2000.0
    t[10] = t[9]  # a repeated time stamp
    with pytest.raises(
        DataError, match=r": t: expected increasing time, got t = 0\.0045 s after 0\.0045 s in data row 11$"
    ):
        load_measurements(write(tmp_path, with_time(csv_lines, t)), robot)


def test_a_gap_in_time_splits_the_record(csv_lines: list[str], robot: FlexibleJointRobot, tmp_path: Path) -> None:
    lines = csv_lines[:1001] + csv_lines[1011:]  # data rows 1001-1010 lost: t jumps from 0.4995 s to 0.505 s
    m = load_measurements(write(tmp_path, lines), robot)
    assert m.t.size == len(csv_lines) - 1  # back on the whole grid, the lost samples marked
    assert m.segments() == [(0, 1000), (1010, len(csv_lines) - 1)]
    np.testing.assert_allclose(np.diff(m.t), 0.0005, rtol=1e-9)
    assert m.notes == ("lost samples from t = 0.4995 s to 0.505 s (10 samples on the 0.5 ms grid): the record is "
                       "fitted as segments, the gap and the filter's start-up around it left out",)  # fmt: skip
    # the measured samples are the file's
    ref = load_measurements(write(tmp_path, csv_lines, "ref.csv"), robot)
    np.testing.assert_array_equal(m.tau[:1000], ref.tau[:1000])
    np.testing.assert_array_equal(m.tau[1010:], ref.tau[1010:])


def test_jittered_sampling_is_resampled_onto_a_regular_grid(
    csv_lines: list[str], robot: FlexibleJointRobot, tmp_path: Path
) -> None:
    N = len(csv_lines) - 1
    jitter = np.random.default_rng(7).uniform(-0.05, 0.05, N) / 2000.0  # +-5 % of a step
    t = np.arange(N) / 2000.0 + jitter
    path = write(tmp_path, with_time(csv_lines, t))
    m = load_measurements(path, robot)
    np.testing.assert_allclose(np.diff(m.t), 0.0005, rtol=1e-3)  # the mean step
    np.testing.assert_allclose(np.diff(m.t), np.diff(m.t)[0], rtol=1e-9)
    assert m.t[0] == printed(t)[0] and m.filled is None
    assert len(m.notes) == 1
    assert re.match(r"the sample times deviate from the mean step 0\.5[0-9]* ms by up to [0-9.]+ % of it: the record "
                    r"was resampled onto a regular grid", m.notes[0])
    # the arrays route still refuses it: nothing resamples arrays given as they are
    raw = Measurements(printed(t), m.current, m.theta_m, m.tau, m.q, "raw")
    with pytest.raises(DataError, match=r"^raw: t: expected regular sampling \(read the record with "):
        raw.check(robot)


def test_a_sample_rate_too_low_for_the_joint_resonance(
    experiment: Measurements, robot: FlexibleJointRobot, tmp_path: Path
) -> None:
    f_max = max(float(np.max(gm.free_hz)) for gm in robot.modal_analysis())
    need = MIN_SAMPLES_PER_PERIOD * f_max
    assert 113.0 < f_max < 115.0  # the test-bed's free resonance of joint 5
    sub = slice(None, None, 10)  # 200 Hz
    e = experiment
    m = Measurements(e.t[sub], e.current[sub], e.theta_m[sub], e.tau[sub], e.q[sub], "slow")
    with pytest.raises(
        DataError,
        match=rf"^slow: t: expected a sample rate of at least {need:.0f} Hz \({MIN_SAMPLES_PER_PERIOD} samples per "
        rf"period of the fastest joint resonance, {f_max:.1f} Hz\), got 200\.0 Hz$",
    ):
        m.check(robot)
    path = m.save_csv(tmp_path / "slow.csv")
    with pytest.raises(DataError, match=rf"^{re.escape(str(path))}: t: expected a sample rate of at least 911 Hz"):
        load_measurements(path, robot)
    # 1 kHz is enough (8.8 samples per period)
    fast = slice(None, None, 2)
    Measurements(e.t[fast], e.current[fast], e.theta_m[fast], e.tau[fast], e.q[fast]).check(robot)


def test_too_few_samples(csv_lines: list[str], robot: FlexibleJointRobot, tmp_path: Path) -> None:
    path = write(tmp_path, csv_lines[:6])
    with pytest.raises(DataError, match=rf"^{re.escape(str(path))}: expected at least 10 samples, got 5$"):
        load_measurements(path, robot)
    path = write(tmp_path, csv_lines[:1], "header-only.csv")
    # refused before numpy's own "Empty input file" warning could reach stderr
    expected = rf"^{re.escape(str(path))}: expected rows of numbers after the header, got none$"
    with pytest.raises(DataError, match=expected):
        load_measurements(path, robot)


def test_data_for_another_number_of_joints(experiment: Measurements, robot: FlexibleJointRobot, tmp_path: Path) -> None:
    # arrays for one joint against the two-joint model
    m = Measurements(experiment.t, *(getattr(experiment, k)[:, :1] for k in ("current", "theta_m", "tau", "q")))
    N = experiment.t.size
    with pytest.raises(
        DataError,
        match=rf"^<arrays>: current: expected shape \({N}, 2\) for the model's 2 joints, got \({N}, 1\)$",
    ):
        m.check(robot)
    # a file written for one joint: the second joint's columns are missing
    path = m.save_csv(tmp_path / "one-joint.csv")
    assert path.read_text(encoding="utf-8").splitlines()[0] == ",".join(columns_for(1))
    with pytest.raises(DataError, match=r"got missing current_2, theta_m_2, tau_2, q_2 in the header read \(text, "
                       r"',' separated, decimal '\.'\): t, current_1, theta_m_1, tau_1, q_1$"):
        load_measurements(path, robot)


@pytest.mark.parametrize(("extra", "got"), [(",1.0", 10), ("", 8)])
def test_a_row_with_the_wrong_number_of_values(
    csv_lines: list[str], robot: FlexibleJointRobot, tmp_path: Path, extra: str, got: int
) -> None:
    lines = list(csv_lines)
    lines[6] = lines[6] + extra if extra else lines[6].rsplit(",", 1)[0]
    path = write(tmp_path, lines)
    with pytest.raises(DataError) as info:
        load_measurements(path, robot)
    msg = str(info.value)
    # one line (the CLI prints it as one), naming the file and its line
    assert "\n" not in msg
    assert re.fullmatch(
        rf"{re.escape(str(path))}: expected rows of numbers, one per sample, each of 9 values as the header names, "
        rf"got {got} values in line 7 of the file \(data row 6\)",
        msg,
    ), msg


# ------------------------------------------------------------------ excitation


@pytest.fixture(scope="module")
def default_multisine(robot: FlexibleJointRobot) -> tuple[np.ndarray, np.ndarray]:
    """``multisine(robot)`` with its defaults (20 s at 2 kHz: a second to make), for the tests that read it."""
    return multisine(robot)


def test_multisine_shape_and_peak(robot: FlexibleJointRobot, default_multisine: tuple[np.ndarray, np.ndarray]) -> None:
    t, current = default_multisine
    assert t.shape == (40000,) and current.shape == (40000, 2)
    np.testing.assert_allclose(np.diff(t), 1 / 2000.0, rtol=1e-9)
    assert t[0] == 0.0
    # default peak: 40 % of the torque limit through the torque constant, 0.4 * 40 / 5 = 3.2 A
    np.testing.assert_allclose(np.max(np.abs(current), axis=0), [3.2, 3.2], rtol=1e-12)
    _, current = multisine(robot, peak_current=1.5, duration=4.0, rate_hz=1000.0)
    assert current.shape == (4000, 2)
    np.testing.assert_allclose(np.max(np.abs(current), axis=0), [1.5, 1.5], rtol=1e-12)


def test_multisine_excites_the_band_only_and_evenly(robot: FlexibleJointRobot) -> None:
    duration, rate, (lo, hi) = 4.0, 2000.0, (2.0, 30.0)
    t, current = multisine(robot, band_hz=(lo, hi), duration=duration, rate_hz=rate, seed=11)
    spec = np.abs(np.fft.rfft(current, axis=0)) ** 2
    f = np.fft.rfftfreq(t.size, 1.0 / rate)
    inside = (f >= lo - 1e-9) & (f <= hi + 1e-9)
    assert inside.sum() == round((hi - lo) * duration) + 1  # every grid frequency k / duration of the band
    out_fraction = spec[~inside].sum(axis=0) / spec.sum(axis=0)
    assert np.all(out_fraction < 1e-12), out_fraction
    # equal power at every frequency of the band
    amp = np.sqrt(spec[inside])
    assert np.all(amp.std(axis=0) / amp.mean(axis=0) < 1e-6)


def test_multisine_moves_the_motors_independently(default_multisine: tuple[np.ndarray, np.ndarray]) -> None:
    _, current = default_multisine
    rho = np.corrcoef(current.T)[0, 1]
    assert abs(rho) < 0.1, rho
    # and often reverses them (for Coulomb friction): many sign changes per second
    flips = np.count_nonzero(np.diff(np.sign(current), axis=0), axis=0)
    assert np.all(flips > 20 * 20)


def test_multisine_is_seeded(robot: FlexibleJointRobot) -> None:
    t1, a = multisine(robot, duration=2.0, seed=5)
    t2, b = multisine(robot, duration=2.0, seed=5)
    _, c = multisine(robot, duration=2.0, seed=6)
    np.testing.assert_array_equal(t1, t2)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"band_hz": (40.0, 0.5)}, r"^band_hz: expected 0 < f_low < f_high < rate/2 = 1000 Hz, got \(40, 0\.5\)$"),
        ({"band_hz": (0.0, 10.0)}, r"^band_hz: expected 0 < f_low < f_high < rate/2 = 1000 Hz, got \(0, 10\)$"),
        ({"band_hz": (0.5, 1200.0)}, r"^band_hz: expected 0 < f_low < f_high < rate/2 = 1000 Hz, got \(0\.5, 1200\)$"),
        ({"band_hz": (5.0, 5.0)}, r"^band_hz: expected 0 < f_low < f_high"),
        ({"duration": 1.0}, r"^duration: expected at least one period of f_low \(>= 2 s\), got 1\.0$"),
        ({"duration": float("nan")}, r"^duration: expected at least one period of f_low \(>= 2 s\), got nan$"),
        (
            {"band_hz": (0.6, 0.9), "duration": 2.0},
            r"^band_hz: expected a band holding a multiple of 1 / duration = 0\.5 Hz, got \(0\.6, 0\.9\)$",
        ),
        ({"peak_current": -1.0}, r"^peak_current: expected a positive current \[A\], got -1\.0$"),
        ({"peak_current": float("nan")}, r"^peak_current: expected a positive current \[A\], got nan$"),
    ],
)
def test_multisine_refuses_a_bad_band_duration_or_peak(
    robot: FlexibleJointRobot, kwargs: dict[str, object], message: str
) -> None:
    with pytest.raises(ValidationError, match=message):
        multisine(robot, **kwargs)  # type: ignore[arg-type]


def test_excitation_file_round_trip(excitation: tuple[np.ndarray, np.ndarray], tmp_path: Path) -> None:
    t, current = excitation
    path = save_excitation(tmp_path / "x.csv", t, current)
    assert path.read_text(encoding="utf-8").splitlines()[0] == "t,current_1,current_2"
    t2, c2 = load_excitation(path, 2)
    np.testing.assert_array_equal(t2, printed(t))
    np.testing.assert_array_equal(c2, printed(current))


def test_the_old_file_names_read_and_write_the_same(
    robot: FlexibleJointRobot, experiment: Measurements, excitation: tuple[np.ndarray, np.ndarray], tmp_path: Path
) -> None:
    """``read_``/``write_`` are the old names of ``load_``/``save_``: the same files, the same arrays."""
    new, old = experiment.save_csv(tmp_path / "new.csv"), experiment.write_csv(tmp_path / "old.csv")
    assert old.read_bytes() == new.read_bytes()
    a, b = load_measurements(new, robot), read_measurements(old, robot)
    for name in ("t", "current", "theta_m", "tau", "q"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    t, current = excitation
    new, old = save_excitation(tmp_path / "x-new.csv", t, current), write_excitation(tmp_path / "x-old.csv", t, current)
    assert old.read_bytes() == new.read_bytes()
    for x, y in zip(load_excitation(new, 2), read_excitation(old, 2), strict=True):
        np.testing.assert_array_equal(x, y)
    assert flexjoint.load_measurements is load_measurements and flexjoint.read_measurements is read_measurements
    for alias in (read_measurements, Measurements.write_csv, read_excitation, write_excitation):
        assert "The old name of" in (alias.__doc__ or "")


@pytest.fixture
def excitation_lines(excitation: tuple[np.ndarray, np.ndarray], tmp_path: Path) -> list[str]:
    t, current = excitation
    return save_excitation(tmp_path / "ref.csv", t, current).read_text(encoding="utf-8").splitlines()


def test_load_excitation_refuses_missing_columns_and_files(excitation_lines: list[str], tmp_path: Path) -> None:
    path = write(tmp_path, [",".join(line.split(",")[:2]) for line in excitation_lines], "x.csv")
    with pytest.raises(
        DataError,
        match=rf"^{re.escape(str(path))}: expected the columns t, current_1, current_2, got missing current_2$",
    ):
        load_excitation(path, 2)
    assert load_excitation(path, 1)[1].shape == (4000, 1)
    missing = tmp_path / "none.csv"
    with pytest.raises(
        DataError, match=rf"^{re.escape(str(missing))}: expected an excitation CSV file, got no such file$"
    ):
        load_excitation(missing, 2)


@pytest.mark.parametrize("fault", ["backwards", "repeated", "jitter", "gap"])
def test_load_excitation_refuses_bad_time(excitation_lines: list[str], tmp_path: Path, fault: str) -> None:
    N = len(excitation_lines) - 1
    t = np.arange(N) / 2000.0
    lines = excitation_lines
    if fault == "backwards":
        t[100] = t[98]
    elif fault == "repeated":
        t[100] = t[99]
    elif fault == "jitter":
        t = t + np.random.default_rng(1).uniform(-0.05, 0.05, N) / 2000.0
    if fault == "gap":
        lines = excitation_lines[:500] + excitation_lines[505:]
    else:
        lines = with_time(excitation_lines, t)
    path = write(tmp_path, lines, "x.csv")
    with pytest.raises(
        DataError,
        match=rf"^{re.escape(str(path))}: t: expected increasing, regularly sampled time, got irregular or "
        r"non-increasing steps$",
    ):
        load_excitation(path, 2)


def test_load_excitation_refuses_bad_rows(excitation_lines: list[str], tmp_path: Path) -> None:
    path = write(tmp_path, edit_cell(excitation_lines, 3, "current_2", "nan"), "nan.csv")
    with pytest.raises(DataError, match=rf"^{re.escape(str(path))}: expected finite values, got NaN or infinity$"):
        load_excitation(path, 2)
    lines = list(excitation_lines)
    lines[7] += ",0.5"
    path = write(tmp_path, lines, "extra.csv")
    with pytest.raises(
        DataError,
        match=rf"^{re.escape(str(path))}: expected rows of numbers, one per sample, got Some errors were detected ! "
        r"Line #8 \(got 4 columns instead of 3\)$",
    ):
        load_excitation(path, 2)
    path = write(tmp_path, excitation_lines[:2], "one-row.csv")
    with pytest.raises(
        DataError, match=rf"^{re.escape(str(path))}: expected at least 2 rows of 3 values, got shape \(1, 3\)$"
    ):
        load_excitation(path, 2)


# ------------------------------------------------------------------ synthetic experiments


def test_simulated_experiment_has_the_test_beds_sensors(
    robot: FlexibleJointRobot, excitation: tuple[np.ndarray, np.ndarray], experiment: Measurements
) -> None:
    t, current = excitation
    m = experiment
    assert m.source == "<simulated experiment>"
    np.testing.assert_array_equal(m.t, t)
    np.testing.assert_array_equal(m.current, current)
    assert m.check(robot) is m
    # at rest in the gravity equilibrium at q = 0 (sin 0 = 0: no deflection either)
    np.testing.assert_array_equal(m.q[0], 0.0)
    np.testing.assert_array_equal(m.theta_m[0], 0.0)
    # encoders: motor and link positions on their grids
    motor_q = Sensors().encoder_resolution
    for x, res in ((m.theta_m, motor_q), (m.q, LINK_ENCODER_RESOLUTION)):
        steps = x / res
        np.testing.assert_allclose(steps, np.round(steps), atol=1e-6)
    # torque sensor: white noise of 0.02 N m on the true torque
    exact = simulate_experiment(robot, t, current, sensors=Sensors.ideal(), link_encoder_resolution=0.0)
    err = m.tau - exact.tau
    assert err.std(axis=0) == pytest.approx([0.02, 0.02], rel=0.05)
    assert abs(np.corrcoef(err[:-1, 0], err[1:, 0])[0, 1]) < 0.05
    # the same seed gives the same record
    again = simulate_experiment(robot, t, current, seed=3)
    np.testing.assert_array_equal(again.tau, m.tau)


def test_simulated_experiment_refuses_a_current_of_the_wrong_shape(
    robot: FlexibleJointRobot, excitation: tuple[np.ndarray, np.ndarray]
) -> None:
    t, current = excitation
    with pytest.raises(ValidationError, match=r"^current: expected shape \(4000, 2\), got \(4000, 1\)$"):
        simulate_experiment(robot, t, current[:, :1])
    with pytest.raises(ValidationError, match=r"^current: expected shape \(3999, 2\), got \(4000, 2\)$"):
        simulate_experiment(robot, t[:-1], current)
