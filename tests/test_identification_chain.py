"""Identification on real measurement chains: torque-sensor offsets, signal delays, faults beyond them.

Every record here is made by ``simulate_experiment`` (and, for the command line,
``flexjoint simulate-experiment``) with a known measurement chain; the truth is the
built-in test-bed or ``tests/data/bench-3.yaml`` (a matrix-coupled pair and a single
joint, three motors, another stiffness and inertia). The issue's figures: an offset
of 0.3 N m found within 0.05 N m, a delay of 1 ms within 0.2 ms, the stiffness within
2 %; a delay beyond the bound warned about by name.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import flexjoint as fj
from flexjoint.cli import main
from flexjoint.errors import ModelFileError, ValidationError
from flexjoint.identification import (
    Measurements,
    identify,
    load_measurements,
    multisine,
    simulate_experiment,
    validate,
)
from flexjoint.identification.advice import ExperimentAdvice
from flexjoint.identification.fit import COLOUR_LIMIT, Identification
from flexjoint.identification.residuals import colour_ratio, excitation_band, noise_corrected_fit
from flexjoint.model import FlexibleJointRobot, MeasurementChain, Sensors, load_model
from flexjoint.model.io import model_from_dict, model_to_dict, save_model
from flexjoint.model.measurement import delay_columns, offset_columns

DATA = Path(__file__).parent / "data"
Capsys = pytest.CaptureFixture[str]


@pytest.fixture(scope="module")
def bench3() -> FlexibleJointRobot:
    return load_model(DATA / "bench-3.yaml")


#: The multisines of ``excitation``, by the robot's fingerprint, the rate and the duration.
_EXCITATIONS: dict[tuple[str, float, float], tuple[np.ndarray, np.ndarray]] = {}


def excitation(robot: FlexibleJointRobot, rate_hz: float, duration: float) -> tuple[np.ndarray, np.ndarray]:
    """``multisine(robot, rate_hz=rate_hz, duration=duration)``, made once per robot, rate and duration (a second
    or two each: the records of this file share a few) and handed out as copies."""
    key = (robot.fingerprint, float(rate_hz), float(duration))
    if key not in _EXCITATIONS:
        _EXCITATIONS[key] = multisine(robot, rate_hz=rate_hz, duration=duration)
    t, current = _EXCITATIONS[key]
    return t.copy(), current.copy()


def record(robot: FlexibleJointRobot, offsets: dict[str, float], delays: dict[str, float], *, rate_hz: float = 2000.0,
           seed: int = 0, duration: float = 20.0) -> Measurements:  # fmt: skip
    t, current = excitation(robot, rate_hz, duration)
    chain = MeasurementChain.create(robot.n, offsets, delays)
    return simulate_experiment(robot, t, current, measurement=chain, seed=seed)


def stiffness_error(idn: Identification, truth: FlexibleJointRobot) -> float:
    """Largest relative error of the non-zero stiffness entries."""
    nz = truth.K != 0
    return float(np.max(np.abs((idn.robot.K - truth.K)[nz] / truth.K[nz])))


def parameter(idn: Identification, name: str) -> tuple[float, float]:
    p = idn.get(name)
    return p.value, p.std_error


# ------------------------------------------------------------------ the measurement chain itself


def test_the_chain_checks_its_columns_and_values() -> None:
    chain = MeasurementChain.create(2, {"tau_1": 0.3, "tau_2": 0.0}, {"q_2": -1e-3})
    assert chain.offsets == {"tau_1": 0.3} and chain.delays_s == {"q_2": -1e-3}  # zeros dropped
    np.testing.assert_array_equal(chain.offset_vector(2), [0.3, 0.0])
    np.testing.assert_array_equal(chain.delay_vector(2), [0, 0, 0, 0, 0, -1e-3])
    assert delay_columns(2) == ["theta_m_1", "theta_m_2", "tau_1", "tau_2", "q_1", "q_2"]
    assert offset_columns(3) == ["tau_1", "tau_2", "tau_3"]
    assert MeasurementChain().is_ideal and not chain.is_ideal
    cases = [
        ({"q_1": 0.1}, None, r"^measurement\.offsets\.q_1: expected a column name, one of \['tau_1', 'tau_2'\], "
                             r"got 'q_1'$"),
        ({"tau_1": float("nan")}, None, r"^measurement\.offsets\.tau_1: expected a finite value within \+-1e\+07 N m, "
                                        r"got nan$"),
        (None, {"tau_3": 1e-3}, r"^measurement\.delays_s\.tau_3: expected a column name, one of "
                                r"\['theta_m_1', .*'q_2'\], got 'tau_3'$"),
        (None, {"tau_1": 2.0}, r"^measurement\.delays_s\.tau_1: expected a finite value within \+-1 s, got 2\.0$"),
        (None, {"tau_1": True}, r"^measurement\.delays_s\.tau_1: expected a finite value within \+-1 s, got True$"),
        (None, [1.0], r"^measurement\.delays_s: expected a mapping from column names .*, got list$"),
    ]  # fmt: skip
    for offsets, delays, message in cases:
        with pytest.raises(ValidationError, match=message):
            MeasurementChain.create(2, offsets, delays)  # type: ignore[arg-type]


def test_the_model_file_carries_the_chain(testbed: FlexibleJointRobot, tmp_path: Path) -> None:
    chain = MeasurementChain.create(2, {"tau_2": -0.25}, {"tau_1": 1e-3, "theta_m_2": 2.5e-4})
    robot = replace(testbed, measurement=chain)
    path = save_model(robot, tmp_path / "tb.yaml")
    assert "measurement:" in path.read_text(encoding="utf-8")
    assert load_model(path).measurement == chain
    assert "measurement" not in model_to_dict(testbed)  # no section when there is nothing to say
    spec = model_to_dict(robot)
    spec["measurement"]["delays_s"]["q_7"] = 1e-3
    with pytest.raises(ModelFileError, match=r"^f\.yaml: measurement\.delays_s\.q_7: expected a column name, one of "):
        model_from_dict(spec, "f.yaml")
    spec["measurement"] = {"delay": {}}
    with pytest.raises(ModelFileError, match=r"^f\.yaml: measurement\.delay: unknown key$"):
        model_from_dict(spec, "f.yaml")
    with pytest.raises(ValidationError, match=r"^measurement: expected a flexjoint\.model\.MeasurementChain, got dict"):
        replace(testbed, measurement={"tau_1": 0.3})


def test_a_late_column_is_the_on_time_record_shifted(testbed: FlexibleJointRobot) -> None:
    """A delay of whole samples shifts the column by as many samples, exactly; offsets add exactly; the other
    columns do not move. Ideal sensors, so that quantisation and noise do not blur the comparison."""
    t, current = multisine(testbed, duration=4.0)
    ideal = {"sensors": Sensors.ideal(), "link_encoder_resolution": 0.0}
    # the reference runs the same fine simulation: a delay of 1e-12 s takes the path with delays
    ref = simulate_experiment(testbed, t, current, measurement=MeasurementChain.create(2, {}, {"q_1": 1e-12}), **ideal)
    chain = MeasurementChain.create(2, {"tau_2": 0.3}, {"tau_1": 1e-3, "theta_m_2": 1.5e-3, "q_1": 1e-12})
    late = simulate_experiment(testbed, t, current, measurement=chain, **ideal)
    np.testing.assert_allclose(late.tau[2:, 0], ref.tau[:-2, 0], rtol=1e-11, atol=1e-12)  # 1 ms: 2 samples at 2 kHz
    np.testing.assert_allclose(late.theta_m[3:, 1], ref.theta_m[:-3, 1], rtol=1e-11, atol=1e-12)
    np.testing.assert_allclose(late.tau[:, 1], ref.tau[:, 1] + 0.3, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(late.theta_m[:, 0], ref.theta_m[:, 0])
    np.testing.assert_array_equal(late.q, ref.q)
    assert np.all(late.tau[:2, 0] == ref.tau[0, 0])  # before t = 0 the robot rests where it starts
    # and the path with delays is the plain simulation at a finer step
    plain = simulate_experiment(testbed, t, current, substeps=8, **ideal)
    np.testing.assert_allclose(ref.theta_m, plain.theta_m, rtol=0, atol=1e-12)


# ------------------------------------------------------------------ the figures


@pytest.mark.parametrize("column", ["tau_1", "tau_2"])
def test_a_torque_offset_is_found(testbed: FlexibleJointRobot, column: str) -> None:
    data = record(testbed, {column: 0.3}, {})
    idn = identify(data, testbed)
    value, se = parameter(idn, f"offset[{column}]")
    assert abs(value - 0.3) <= 0.05 and abs(value - 0.3) <= 3 * se + 1e-3, (value, se)
    other = "tau_2" if column == "tau_1" else "tau_1"
    assert abs(idn.offsets[other]) <= 0.01
    assert idn.offsets[column] == value
    assert stiffness_error(idn, testbed) <= 0.02
    assert idn.trustworthy and idn.warnings == [], idn.warnings
    assert idn.robot.measurement.offsets[column] == pytest.approx(0.3, abs=0.05)  # the model file carries it


def test_offsets_on_another_bench(bench3: FlexibleJointRobot) -> None:
    data = record(bench3, {"tau_1": -0.3, "tau_3": 0.3}, {}, rate_hz=3000.0)
    idn = identify(data, bench3)
    for col, truth in (("tau_1", -0.3), ("tau_2", 0.0), ("tau_3", 0.3)):
        assert idn.offsets[col] == pytest.approx(truth, abs=0.05), idn.offsets
    assert stiffness_error(idn, bench3) <= 0.02
    assert idn.trustworthy, idn.warnings


@pytest.mark.parametrize("rate_hz", [2000.0, 3000.0])
def test_late_torque_signals_are_found(testbed: FlexibleJointRobot, rate_hz: float) -> None:
    """The issue's case: both torque columns 1 ms late (three samples at 3 kHz, two at 2 kHz)."""
    data = record(testbed, {}, {"tau_1": 1e-3, "tau_2": 1e-3}, rate_hz=rate_hz)
    idn = identify(data, testbed)
    for col in delay_columns(2):
        truth = 1e-3 if col.startswith("tau") else 0.0
        value, se = parameter(idn, f"delay[{col}]")
        assert abs(value - truth) <= 0.2e-3, (col, value)
        assert abs(value - truth) <= 3 * se, (col, value, se)
        assert idn.delays_s[col] == value
    assert stiffness_error(idn, testbed) <= 0.02
    assert idn.trustworthy and idn.warnings == [], idn.warnings
    # the identified model, late torque sensors and all, reproduces the record
    v = validate(idn.robot, data)
    assert v.warnings == [] and min(v.model_fits["tau"]) > 0.98, v.table()


def test_without_the_delays_the_same_record_is_flagged(testbed: FlexibleJointRobot) -> None:
    """What the issue found (K 10-40 % off, exit 0, no warning) now comes with warnings naming the signals."""
    data = record(testbed, {}, {"tau_1": 1e-3, "tau_2": 1e-3})
    idn = identify(data, testbed, delays=False)
    assert stiffness_error(idn, testbed) > 0.05  # the plain fit is wrong ...
    assert not idn.trustworthy  # ... and says so
    colour = [w for w in idn.warnings if "the residual of the elasticity fit" in w]
    assert [w.split(":")[0] for w in colour] == ["tau_1", "tau_2"], idn.warnings
    assert all(float(w.split(" has ")[1].split(" times")[0]) > COLOUR_LIMIT for w in colour)
    assert "the standard errors count only noise and are not trustworthy" in colour[0]
    # what looks poorly excited is the mismatch's doing: no advice to excite more
    poor = [w for w in idn.warnings if " is poorly excited by the data " in w]
    assert poor and all(w.endswith("the residual checks failed: the model's mismatch, not the excitation, is the "
                                   "likely cause") for w in poor), poor  # fmt: skip
    assert idn.advice is None
    v = validate(idn.robot, data)
    assert any(w.startswith("tau_1: the identified model reproduces ") for w in v.warnings), v.warnings


def test_late_encoders_on_another_bench(bench3: FlexibleJointRobot) -> None:
    """Motor and link encoders 0.5 ms late, the torque sensors on time: only the motor side, which holds the
    current, tells this from early torque sensors."""
    delays = {**{f"theta_m_{k}": 0.5e-3 for k in (1, 2, 3)}, **{f"q_{j}": 0.5e-3 for j in (1, 2, 3)}}
    data = record(bench3, {}, delays, rate_hz=3000.0)
    idn = identify(data, bench3)
    for col in delay_columns(3):
        assert idn.delays_s[col] == pytest.approx(delays.get(col, 0.0), abs=0.2e-3), idn.delays_s
    assert stiffness_error(idn, bench3) <= 0.02
    assert idn.trustworthy, idn.warnings


def test_a_delay_beyond_the_bound_is_warned_about_by_name(testbed: FlexibleJointRobot) -> None:
    # 25 samples: beyond the bound of 10, and beyond what the other columns' shifts could make up
    data = record(testbed, {}, {"q_1": 12.5e-3}, duration=10.0)
    idn = identify(data, testbed)
    named = [w for w in idn.warnings if "the delay reached its bound of 10 samples (5 ms)" in w]
    assert "q_1" in [w.split(":")[0] for w in named], idn.warnings
    assert all(abs(idn.delays_s[w.split(":")[0]]) == pytest.approx(5e-3, rel=0.03) for w in named)
    assert "the identified parameters are not trustworthy" in named[0]
    assert not idn.trustworthy
    # a wider bound takes it in
    wide = identify(data, testbed, max_delay_samples=30)
    assert wide.delays_s["q_1"] == pytest.approx(12.5e-3, abs=0.2e-3)
    assert wide.trustworthy and stiffness_error(wide, testbed) <= 0.02, wide.warnings


# ------------------------------------------------------------------ the residual checks


def test_colour_ratio_and_noise_corrected_fit() -> None:
    rng = np.random.default_rng(7)
    rate, N = 2000.0, 40000
    t = np.arange(N) / rate
    band = (0.5, 40.0)
    white = rng.normal(0.0, 0.1, N)
    assert colour_ratio(white, rate, band) == pytest.approx(1.0, abs=0.15)
    in_band = white + 0.05 * np.sin(2 * np.pi * 7.3 * t) + 0.05 * np.sin(2 * np.pi * 23.1 * t)
    # two sines on the frequency grid, each (A N / 2)^2 in its bin, over the band's bins of N sigma^2 each
    bins = np.count_nonzero((np.fft.rfftfreq(N, 1 / rate) >= 0.5) & (np.fft.rfftfreq(N, 1 / rate) <= 40.0))
    expected = 1.0 + 2 * (0.05 * N / 2) ** 2 / (bins * N * 0.1**2)
    assert colour_ratio(in_band, rate, band) == pytest.approx(expected, rel=0.15)
    assert expected > 2 * COLOUR_LIMIT
    assert colour_ratio(white, rate, (0.5, 700.0)) is None  # no room above the band for the floor
    y = np.sin(2 * np.pi * 3.0 * t) + np.sin(2 * np.pi * 17.0 * t)
    noise = rng.normal(0.0, 0.3, N)
    measured = y + noise
    plain = 1 - np.linalg.norm(noise) / np.linalg.norm(measured - np.mean(measured))
    assert plain < 0.8  # the noise caps the plain fit ...
    assert noise_corrected_fit(measured, y, rate, band) == pytest.approx(1.0, abs=0.02)  # ... not the model's
    wrong = np.sin(2 * np.pi * 3.0 * t) + 0.8 * np.sin(2 * np.pi * 17.0 * t)
    expected = 1 - np.linalg.norm(0.2 * np.sin(2 * np.pi * 17.0 * t)) / np.linalg.norm(measured - np.mean(measured))
    assert noise_corrected_fit(measured, wrong, rate, band) == pytest.approx(expected, abs=0.02)
    assert expected < 0.9


@pytest.mark.parametrize("band", [(0.5, 40.0), (1.0, 20.0), (2.0, 120.0)])
def test_the_excitation_band_is_read_off_the_current(testbed: FlexibleJointRobot, band: tuple[float, float]) -> None:
    _, current = multisine(testbed, band_hz=band, duration=10.0)
    lo, hi = excitation_band(current, 2000.0)
    assert lo == pytest.approx(band[0], abs=0.15) and hi == pytest.approx(band[1], abs=0.15)


# ------------------------------------------------------------------ experiment advice


def test_poor_excitation_comes_with_advice_that_excite_produces(testbed: FlexibleJointRobot, tmp_path: Path,
                                                                 capsys: Capsys) -> None:  # fmt: skip
    t, current = multisine(testbed, band_hz=(0.5, 2.0))  # far below the joint resonances
    data = simulate_experiment(testbed, t, current)
    idn = identify(data, testbed, delays=False)
    poor = [p.name for p in idn.parameters if not p.excited]
    assert any(name.startswith("D[") for name in poor), poor
    advice = idn.advice
    assert isinstance(advice, ExperimentAdvice)
    f_res = float(np.max(idn.robot.modal_analysis()[0].free_hz))
    assert advice.band_hz[1] >= 1.2 * f_res > 2.0  # past the resonance, where the damping shows
    assert advice.rate_hz == pytest.approx(2000.0)
    assert len(advice.reasons) == len(poor)
    d_reason = next(r for r in advice.reasons if r.startswith("D["))
    assert f"below the group's resonance at {f_res:.3g} Hz" in d_reason
    limit = testbed.motors.torque_limit / testbed.motors.torque_constant  # type: ignore[operator]
    assert len(advice.peak_current) == 2
    assert all(0 < p <= lim for p, lim in zip(advice.peak_current, limit, strict=True))
    assert idn.to_dict()["advice"]["command"] == advice.command("testbed-45")
    assert advice.command("testbed-45").startswith("flexjoint excite testbed-45 --band-hz 0.5,")
    # flexjoint excite --advice makes exactly that excitation
    js = tmp_path / "identification.json"
    js.write_text(json.dumps(idn.to_dict()), encoding="utf-8")
    out = tmp_path / "x.csv"
    assert main(["excite", "testbed-45", "--advice", str(js), "-o", str(out)]) == 0
    capsys.readouterr()
    from flexjoint.identification import load_excitation

    _, c2 = load_excitation(out, 2)
    t_ref, c_ref = multisine(testbed, band_hz=advice.band_hz, peak_current=advice.peak_current,
                             duration=advice.duration_s, rate_hz=advice.rate_hz)  # fmt: skip
    np.testing.assert_allclose(c2, c_ref, rtol=1e-10, atol=1e-12)
    # and the advised experiment does excite the damping
    better = identify(simulate_experiment(testbed, t_ref, c_ref), testbed, delays=False)
    assert all(better.get(name).excited for name in poor if name.startswith("D[")), better.warnings


def test_the_advised_command_runs_as_printed_and_lowers_the_standard_error(
    testbed: FlexibleJointRobot, tmp_path: Path, capsys: Capsys
) -> None:
    import shlex

    model = tmp_path / "bed model.yaml"  # a file, with a space: the command names it, quoted
    fj.save_model(testbed, model)
    t, current = multisine(testbed, band_hz=(0.5, 2.0), duration=10.0)
    data = tmp_path / "m.csv"
    simulate_experiment(testbed, t, current).save_csv(data)
    assert main(["identify", str(data), "--model", str(model), "-o", str(tmp_path / "id1"), "--no-delays"]) == 0
    out = capsys.readouterr().out
    printed = next(line.strip() for line in out.splitlines() if line.strip().startswith("flexjoint excite"))
    command = printed.split("  (or:")[0]
    argv = shlex.split(command)
    assert argv[:3] == ["flexjoint", "excite", str(model)], argv
    advised = json.loads((tmp_path / "id1" / "identification.json").read_text())["advice"]
    assert advised["command"] == command
    excitation = tmp_path / "advised.csv"
    assert main([*argv[1:], "-o", str(excitation)]) == 0, capsys.readouterr().err  # as printed
    capsys.readouterr()
    from flexjoint.identification import load_excitation

    t2, c2 = load_excitation(excitation, 2)
    first = identify(load_measurements(data, testbed), testbed, delays=False)
    again = identify(simulate_experiment(testbed, t2, c2), testbed, delays=False)
    poor = [p for p in first.parameters if not p.excited]
    assert poor
    for p in poor:  # each parameter the first record left poorly excited is better determined now
        assert again.get(p.name).std_error < p.std_error, (p.name, again.get(p.name), p)


def test_no_advice_when_everything_is_excited(testbed: FlexibleJointRobot, tmp_path: Path, capsys: Capsys) -> None:
    idn = identify(record(testbed, {}, {}), testbed, delays=False)
    assert idn.advice is None and idn.to_dict()["advice"] is None
    js = tmp_path / "i.json"
    js.write_text(json.dumps(idn.to_dict()), encoding="utf-8")
    assert main(["excite", "testbed-45", "--advice", str(js), "-o", str(tmp_path / "x.csv")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("flexjoint: error: --advice: expected an identification whose advice is not empty")
    assert len(err.splitlines()) == 1


# ------------------------------------------------------------------ the command line


def test_the_commands_make_and_find_offsets_and_delays(tmp_path: Path, capsys: Capsys) -> None:
    x, m, out = tmp_path / "x.csv", tmp_path / "m.csv", tmp_path / "idn"
    assert main(["excite", "testbed-45", "-o", str(x)]) == 0
    argv = ["simulate-experiment", "testbed-45", "--excitation", str(x), "-o", str(m),
            "--offset", "tau_1=0.3", "--delay", "tau_1=0.001", "--delay", "tau_2=0.001"]  # fmt: skip
    assert main(argv) == 0
    said = capsys.readouterr().out
    assert said.endswith(", tau_1 +0.3 N m, tau_1 1 ms late, tau_2 1 ms late\n"), said
    assert main(["identify", str(m), "--model", "testbed-45", "-o", str(out), "--json"]) == 0
    stdout, stderr = capsys.readouterr()
    assert stderr == "", stderr
    data = json.loads(stdout)
    assert set(data["offsets"]) == {"tau_1", "tau_2"}
    assert data["offsets"]["tau_1"] == pytest.approx(0.3, abs=0.05)
    assert set(data["delays_s"]) == set(delay_columns(2))
    assert data["delays_s"]["tau_2"] == pytest.approx(1e-3, abs=0.2e-4)
    assert data["trustworthy"] is True and data["warnings"] == []
    K = np.asarray(data["stiffness"][0])
    np.testing.assert_allclose(K, load_model("testbed-45").K, rtol=0.02)
    chain = load_model(out / "testbed-45-identified.yaml").measurement
    assert chain.offsets["tau_1"] == pytest.approx(0.3, abs=0.05)
    assert chain.delays_s["tau_1"] == pytest.approx(1e-3, abs=2e-4)
    report = (out / "report.md").read_text(encoding="utf-8")
    assert "| tau_1 | offset | +0.3" in report and "| tau_2 | delay | +1.0" in report


def test_a_fault_beyond_the_model_exits_0_only_with_the_warning(tmp_path: Path, capsys: Capsys) -> None:
    x, m = tmp_path / "x.csv", tmp_path / "m.csv"
    assert main(["excite", "testbed-45", "-o", str(x), "--duration", "10"]) == 0
    assert main(["simulate-experiment", "testbed-45", "--excitation", str(x), "-o", str(m),
                 "--delay", "tau_2=0.008"]) == 0  # fmt: skip
    capsys.readouterr()
    argv = ["identify", str(m), "--model", "testbed-45", "--max-delay-samples", "5"]
    assert main([*argv, "-o", str(tmp_path / "a")]) == 0
    err = capsys.readouterr().err
    lines = err.splitlines()
    bound = "flexjoint: warning: tau_2: the delay reached its bound of 5 samples"
    assert any(ln.startswith(bound) for ln in lines), err
    assert lines[-1] == ("flexjoint: warning: a residual check failed: the standard errors count sensor noise only "
                         "and are not trustworthy")  # fmt: skip
    assert all(ln.startswith("flexjoint: warning: ") for ln in lines)
    data = json.loads((tmp_path / "a" / "identification.json").read_text(encoding="utf-8"))
    assert data["trustworthy"] is False
    assert any(w.startswith("tau_2: the delay reached its bound") for w in data["warnings"])
    report = (tmp_path / "a" / "report.md").read_text(encoding="utf-8")
    assert "**The standard errors count sensor noise only and are not trustworthy: see the warnings.**" in report
    # --strict: the same files, and exit code 3
    assert main([*argv, "-o", str(tmp_path / "b"), "--strict"]) == 3
    assert (tmp_path / "b" / "identification.json").is_file()


@pytest.mark.parametrize(
    ("option", "message"),
    [
        (["--offset", "tau_9=1"], r"--offset tau_9: expected a column name, one of \['tau_1', 'tau_2'\], got 'tau_9'"),
        (["--offset", "q_1=0.1"], r"--offset q_1: expected a column name, one of \['tau_1', 'tau_2'\], got 'q_1'"),
        (["--offset", "tau_1"], r"--offset: expected COLUMN=VALUE, such as tau_1=0\.3, got 'tau_1'"),
        (["--offset", "tau_1=abc"], r"--offset: expected COLUMN=VALUE, such as tau_1=0\.3, got 'tau_1=abc'"),
        (["--delay", "tau_1=nan"], r"--delay tau_1: expected a finite value within \+-1 s, got nan"),
        (["--delay", "tau_1=2"], r"--delay tau_1: expected a finite value within \+-1 s, got 2\.0"),
        (["--delay", "=1"], r"--delay: expected COLUMN=VALUE, such as tau_1=0\.3, got '=1'"),
    ],
)
def test_bad_chain_options_exit_2(tmp_path: Path, capsys: Capsys, option: list[str], message: str) -> None:
    x = tmp_path / "x.csv"
    assert main(["excite", "testbed-45", "-o", str(x), "--duration", "2"]) == 0
    capsys.readouterr()
    code = main(["simulate-experiment", "testbed-45", "--excitation", str(x), "-o", str(tmp_path / "m.csv"), *option])
    err = capsys.readouterr().err
    assert code == 2, err
    assert len(err.splitlines()) == 1
    import re

    assert re.fullmatch(f"flexjoint: error: {message}\n", err), err
    assert not (tmp_path / "m.csv").exists()


def test_a_bad_delay_bound_exits_2(tmp_path: Path, capsys: Capsys) -> None:
    for bad in ("0", "-3", "nan", "5000"):
        code = main(["identify", "nowhere.csv", "--model", "testbed-45", "--max-delay-samples", bad])
        err = capsys.readouterr().err
        assert code == 2, err
        expected = f"--max-delay-samples: expected a bound between 0 and 1000 samples, got {float(bad)!r}"
        assert err == f"flexjoint: error: {expected}\n"


def test_an_identified_model_that_diverges_is_a_warning(testbed: FlexibleJointRobot, tmp_path: Path) -> None:
    """Far beyond the measurement model the projected fit can be a robot the record's rate cannot simulate: the
    validation says so instead of failing, and its figures show the measurement alone."""
    from flexjoint.identification import plot_validation
    from flexjoint.model import JointGroup

    g = testbed.groups[0]
    stiff = replace(testbed, groups=(JointGroup(g.joints, g.indices, g.coupling, 1e4 * g.stiffness, g.damping,
                                                g.coupling_kind),))  # fmt: skip
    data = record(testbed, {}, {}, duration=4.0)
    v = validate(stiff, data)
    assert v.simulated is None
    assert len(v.warnings) == 1 and v.warnings[0].startswith("the identified model diverges at t = "), v.warnings
    assert "when simulated on the measured current: it does not describe this test-bed" in v.warnings[0]
    assert all(np.isnan(f) for fits in (*v.fits.values(), *v.model_fits.values()) for f in fits)
    assert [p.name for p in plot_validation(v, tmp_path)] == ["current_torque.png", "position_velocity.png"]
    assert v.undefined is not None and v.undefined.startswith("the identified model diverged at t = "), v.undefined
    table = v.table()
    assert "nan" not in table.lower() and "undefined" in table.splitlines()[1], table
    assert table.splitlines()[-1] == f"undefined: {v.undefined}", table
