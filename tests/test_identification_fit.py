"""Identification (Sec. V of [LeTien2007]): parameters recovered from a synthetic test-bed experiment.

The truth is the built-in test-bed with a load-dependent friction added (so that
every friction parameter is non-zero and identifiable); the experiment is the
default multisine (0.5-40 Hz, 20 s, 2 kHz) recorded with the default sensors
(encoder quantisation, torque-sensor noise). Every parameter must be recovered
within 3 of its reported standard errors and within 5 % (K within 2 %).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from flexjoint.design.state_feedback import design_mimo
from flexjoint.errors import DataError, ValidationError
from flexjoint.identification import (
    Identification,
    Measurements,
    identify,
    multisine,
    plot_validation,
    simulate_experiment,
    validate,
)
from flexjoint.identification.fit import POOR_EXCITATION, _identified_robot
from flexjoint.identification.linear import Stages
from flexjoint.model import FlexibleJointRobot, Friction, Motors, load_model
from flexjoint.model.io import model_from_dict, model_to_dict, save_model
from flexjoint.model.measurement import delay_columns, offset_columns
from flexjoint.model.rigid import ConstantInertia
from flexjoint.stability.certificate import certify

LOAD_FRICTION = 0.05


def with_load_friction(robot: FlexibleJointRobot, mu: float) -> FlexibleJointRobot:
    f, mo = robot.friction, robot.motors
    friction = Friction.create(f.coulomb, f.viscous, [mu] * robot.n, f.stick_velocity)
    motors = Motors.create(mo.inertia, mo.torque_constant, mo.torque_limit, friction)
    return FlexibleJointRobot(robot.name, robot.joints, robot.groups, motors, robot.rigid_body, robot.description)


def true_parameters(robot: FlexibleJointRobot) -> dict[str, float]:
    """Every identified parameter of ``robot`` by its name in :class:`Identification`."""
    assert isinstance(robot.rigid_body, ConstantInertia)
    out: dict[str, float] = {}

    def sym(label: str, A: np.ndarray, joints: tuple[str, ...]) -> None:
        for a in range(len(joints)):
            for b in range(a, len(joints)):
                out[f"{label}[{joints[a]},{joints[b]}]"] = float(A[a, b])

    for g in robot.groups:
        sym("K", g.stiffness, g.joints)
        sym("D", g.damping, g.joints)
    sym("M", robot.rigid_body.M, robot.joints)
    for j, name in enumerate(robot.joints):
        out[f"a[{name}]"] = float(robot.rigid_body.a[j])
    mo, fr = robot.motors, robot.friction
    assert mo.torque_constant is not None
    for k in range(robot.n):
        for label, values in (
            ("torque_constant", mo.torque_constant),
            ("J_m", mo.inertia),
            ("f_c", fr.coulomb),
            ("f_v", fr.viscous),
            ("mu", fr.load),
        ):
            out[f"{label}[{k + 1}]"] = float(values[k])
    chain = robot.measurement  # the measurement model: offsets and delays, zero unless the truth has them
    for col, v in zip(offset_columns(robot.n), chain.offset_vector(robot.n), strict=True):
        out[f"offset[{col}]"] = float(v)
    for col, v in zip(delay_columns(robot.n), chain.delay_vector(robot.n), strict=True):
        out[f"delay[{col}]"] = float(v)
    return out


@dataclass
class Run:
    truth: FlexibleJointRobot
    data: Measurements
    idn: Identification


@pytest.fixture(scope="module")
def truth() -> FlexibleJointRobot:
    return with_load_friction(load_model("testbed-45"), LOAD_FRICTION)


@pytest.fixture(scope="module")
def excitation(truth: FlexibleJointRobot) -> tuple[np.ndarray, np.ndarray]:
    return multisine(truth)  # 0.5-40 Hz, 20 s, 2 kHz, seed 0


@pytest.fixture(scope="module")
def runs(truth: FlexibleJointRobot, excitation: tuple[np.ndarray, np.ndarray]) -> dict[int, Run]:
    """The experiment recorded with three noise seeds, each identified."""
    t, current = excitation
    out = {}
    for seed in (0, 1, 2):
        m = simulate_experiment(truth, t, current, seed=seed)
        out[seed] = Run(truth, m, identify(m.check(truth), truth))
    return out


@pytest.fixture(scope="module")
def run(runs: dict[int, Run]) -> Run:
    return runs[0]


def z_scores(run: Run) -> dict[str, float]:
    ref = true_parameters(run.truth)
    return {p.name: (p.value - ref[p.name]) / p.std_error for p in run.idn.parameters}


def table(run: Run) -> str:
    ref = true_parameters(run.truth)
    rows = []
    for p in run.idn.parameters:
        rel = f"{100 * (p.value - ref[p.name]) / ref[p.name]:+.3f} %" if ref[p.name] else "   (zero)"
        rows.append(
            f"{p.name:<20} {p.value:>12.6g} +- {p.std_error:<9.3g} truth {ref[p.name]:<9.5g} "
            f"z {(p.value - ref[p.name]) / p.std_error:+5.2f}  {rel}"
        )
    return "\n".join(rows)


# ------------------------------------------------------------------ recovery


def test_every_parameter_is_reported(run: Run) -> None:
    names = [p.name for p in run.idn.parameters]
    assert len(names) == len(set(names))
    assert set(names) == set(true_parameters(run.truth))
    assert len(names) == 3 + 3 + 3 + 2 + 2 * 5 + 2 + 6  # K, D, M (symmetric 2x2), a, five per motor, offsets, delays
    for p in run.idn.parameters:
        assert np.isfinite(p.value) and p.std_error > 0.0, p
        assert run.idn.get(p.name) is p
    assert run.idn.get("K[j4,j5]").unit == "N m/rad"
    assert run.idn.get("mu[2]").unit == "-"
    with pytest.raises(
        ValidationError,
        match=r"^name: expected one of \['K\[j4,j4\]', .*'mu\[2\]', .*'delay\[q_2\]'\], got 'K\[j5,j4\]'$",
    ):
        run.idn.get("K[j5,j4]")


def test_every_parameter_is_recovered_within_its_uncertainty_and_5_percent(run: Run) -> None:
    ref = true_parameters(run.truth)
    report = table(run)
    for p in run.idn.parameters:
        truth = ref[p.name]
        assert abs(p.value - truth) <= 3.0 * p.std_error, f"{p.name} outside 3 standard errors\n{report}"
        if truth != 0.0:
            bound = 0.02 if p.name.startswith("K[") else 0.05
            assert abs(p.value - truth) <= bound * abs(truth), f"{p.name} off by more than {bound:.0%}\n{report}"
        assert p.excited, f"{p.name} reported poorly excited\n{report}"
    assert ref["a[j5]"] == 0.0  # the balanced link: a zero truth, found within 3 standard errors of 0
    assert run.idn.warnings == []


def test_uncertainties_are_honest_over_noise_seeds(runs: dict[int, Run]) -> None:
    z = {seed: z_scores(r) for seed, r in runs.items()}
    allz = np.array([v for zs in z.values() for v in zs.values()])
    report = "\n".join(f"{name:<20} " + " ".join(f"{z[s][name]:+6.2f}" for s in z) for name in z[0])
    # few beyond 3 (about 0.3 % for Gaussian errors; a little bias of the motor-side fit is allowed for)
    assert np.mean(np.abs(allz) > 3.0) <= 0.05, f"z-scores per seed {list(z)}:\n{report}"
    # and not inflated either: the standard errors are of the size of the actual errors
    rms = float(np.sqrt(np.mean(allz**2)))
    assert 0.3 < rms < 2.0, f"rms z {rms:.2f}; z-scores per seed {list(z)}:\n{report}"
    # the estimates do move with the noise
    assert runs[0].idn.get("K[j4,j4]").value != runs[1].idn.get("K[j4,j4]").value


def test_the_same_data_give_the_same_identification(run: Run) -> None:
    again = identify(run.data, run.truth)
    assert [(p.name, p.value, p.std_error) for p in again.parameters] == [
        (p.name, p.value, p.std_error) for p in run.idn.parameters
    ]


def test_the_starting_numbers_of_the_model_do_not_matter(run: Run) -> None:
    """Only the structure (joints, groups, couplings) of the model given to identify is used."""
    spec = model_to_dict(run.truth)
    g = spec["groups"][0]
    g["stiffness"] = [[2 * v for v in row] for row in g["stiffness"]]
    g["damping"] = [[0.5 * v for v in row] for row in g["damping"]]
    spec["motors"]["inertia"] = [1.0, 2.0]
    spec["motors"]["torque_constant"] = [1.0, 1.0]
    spec["motors"]["friction"].update(coulomb=[0.0, 0.0], viscous=[0.0, 0.0], load=[0.0, 0.0])
    spec["rigid_body"] = {"kind": "constant", "mass_matrix": [[1.0, 0.0], [0.0, 1.0]], "gravity_amplitude": [0.0, 0.0]}
    idn = identify(run.data, model_from_dict(spec))
    for p, q in zip(idn.parameters, run.idn.parameters, strict=True):
        assert p.name == q.name
        assert p.value == pytest.approx(q.value, rel=1e-9, abs=1e-12), p.name


# ------------------------------------------------------------------ poorly excited data


def test_poorly_excited_parameters_are_flagged(truth: FlexibleJointRobot) -> None:
    t, current = multisine(truth, band_hz=(0.5, 2.0))  # far below the joint resonances: D hardly shows
    idn = identify(simulate_experiment(truth, t, current), truth)
    poor = [p for p in idn.parameters if not p.excited]
    assert poor, "\n".join(f"{p.name} {p.value:.4g} +- {p.std_error:.3g}" for p in idn.parameters)
    for p in poor:
        rel = p.std_error / abs(p.value)
        assert rel > POOR_EXCITATION
        msgs = [w for w in idn.warnings if w.startswith(f"{p.name} ")]
        assert len(msgs) == 1, idn.warnings
        assert msgs[0] == (
            f"{p.name} is poorly excited by the data (standard error {100 * min(rel, 9.99):.0f} % of the value): "
            "widen the excitation band or raise its amplitude"
        )
    # and one more per group whose damping the model file then takes from the model given
    kept = [w for w in idn.warnings if w.startswith("the damping D of group ")]
    assert kept == ["the damping D of group ['j4', 'j5'] is poorly determined by the data: the model file keeps the "
                    "model's (the estimates are in the table)"]  # fmt: skip
    np.testing.assert_array_equal(idn.robot.groups[0].damping, truth.groups[0].damping)
    assert len(idn.warnings) == len(poor) + len(kept)


def test_motors_that_do_not_slip_are_refused(truth: FlexibleJointRobot) -> None:
    t, current = multisine(truth, duration=4.0, peak_current=0.2)  # 1 N m: below the breakaway friction
    m = simulate_experiment(truth, t, current)
    with pytest.raises(
        ValidationError,
        match=r"^<simulated experiment>: theta_m_1: expected motor 1 slipping faster than 0\.01 rad/s for at least "
        r"20 windows of 20 samples, got \d windows$",
    ):
        identify(m, truth)


def test_bad_filter_settings_and_short_records_are_refused(run: Run) -> None:
    with pytest.raises(ValidationError, match=r"^cutoff_hz: expected a cut-off between 0 and 900 Hz .*, got 1000\.0$"):
        identify(run.data, run.truth, cutoff_hz=1000.0)
    with pytest.raises(ValidationError, match=r"^cutoff_hz: expected a cut-off between 0 and 900 Hz .*, got 0\.0$"):
        identify(run.data, run.truth, cutoff_hz=0.0)
    d = run.data
    short = Measurements(d.t[:400], d.current[:400], d.theta_m[:400], d.tau[:400], d.q[:400])
    # the filter's start-up, 120 samples at each end, and the room the delays shift in, 18 more
    with pytest.raises(ValidationError, match=r"^data: expected more than 552 samples for the 50 Hz filter, got 400$"):
        identify(short, run.truth)
    with pytest.raises(ValidationError, match=r"^data: expected more than 480 samples for the 50 Hz filter, got 400$"):
        identify(short, run.truth, delays=False)
    for bad in (0.0, -1.0, float("nan"), 1e4):
        with pytest.raises(ValidationError, match=r"^max_delay_samples: expected a bound between 0 and 1000 samples"):
            identify(run.data, run.truth, max_delay_samples=bad)


# ------------------------------------------------------------------ the identified robot


def test_the_identified_robot_has_the_identified_numbers(run: Run) -> None:
    r, idn = run.idn.robot, run.idn
    assert r.name == "testbed-45-identified"
    assert r.joints == run.truth.joints
    assert [g.joints for g in r.groups] == [g.joints for g in run.truth.groups]
    assert r.groups[0].coupling_kind == "differential"
    np.testing.assert_array_equal(r.T, run.truth.T)
    assert isinstance(r.rigid_body, ConstantInertia)
    assert r.K[0, 1] == idn.get("K[j4,j5]").value == r.K[1, 0]
    assert r.D[1, 1] == idn.get("D[j5,j5]").value
    assert r.rigid_body.M[0, 1] == idn.get("M[j4,j5]").value
    assert r.rigid_body.a[1] == idn.get("a[j5]").value
    assert r.motors.inertia[1] == idn.get("J_m[2]").value
    assert r.motors.torque_constant is not None and r.motors.torque_constant[0] == idn.get("torque_constant[1]").value
    assert r.friction.load[0] == idn.get("mu[1]").value
    # what the data cannot give is kept from the model
    np.testing.assert_array_equal(r.motors.torque_limit, run.truth.motors.torque_limit)
    assert r.friction.stick_velocity == run.truth.friction.stick_velocity
    for A in (r.K, r.D, r.rigid_body.M):
        np.testing.assert_array_equal(A, A.T)
        assert np.linalg.eigvalsh(A)[0] > 0.0


def test_the_identified_robot_round_trips_through_a_model_file(run: Run, tmp_path: Path) -> None:
    path = save_model(run.idn.robot, tmp_path / "identified.yaml")
    back = load_model(path)
    assert back == run.idn.robot
    assert back.description == run.idn.robot.description == "identified from <simulated experiment>"


def test_the_identified_robot_gets_a_certified_controller(run: Run) -> None:
    gains = design_mimo(run.idn.robot)
    cert = certify(run.idn.robot, gains)
    assert cert.certified, cert.to_dict()
    # close to the design on the true model (the identified numbers are within a fraction of a percent)
    np.testing.assert_allclose(gains.K_P, design_mimo(run.truth).K_P, rtol=0.02, atol=1e-6 * np.abs(gains.K_P).max())


def test_to_dict_has_the_blocks_and_per_motor_lists(run: Run) -> None:
    d = run.idn.to_dict()
    r = run.idn.robot
    assert r.motors.torque_constant is not None
    assert d["stiffness"] == [r.K.tolist()] and d["damping"] == [r.D.tolist()]
    for key, values in (
        ("inertia", r.motors.inertia),
        ("torque_constant", r.motors.torque_constant),
        ("coulomb", r.friction.coulomb),
        ("viscous", r.friction.viscous),
        ("load", r.friction.load),
    ):
        assert d[key] == list(values), key
    assert [p["name"] for p in d["parameters"]] == [p.name for p in run.idn.parameters]
    assert d["warnings"] == []


# ------------------------------------------------------------------ validation


def test_validation_fits(run: Run) -> None:
    v = validate(run.idn.robot, run.data)
    assert set(v.fits) == {"tau", "theta_m", "dtheta_m", "q"}
    for name, fits in v.fits.items():
        assert len(fits) == 2
        for k, fit in enumerate(fits):
            assert fit > 0.8, f"{name} channel {k + 1}: fit {fit:.3f}\n{v.table()}"
    for name in ("theta_m", "dtheta_m", "q"):
        assert min(v.fits[name]) > 0.98, v.table()
    assert v.fits["tau"][0] > 0.98, v.table()
    # tau_2 is small (0.14 N m rms against 0.02 N m of sensor noise): the noise alone caps its fit at
    # 1 - 0.02 / std(tau_2), about 0.86, and the identified model reaches that ceiling
    ceiling = 1.0 - 0.02 / float(np.std(run.data.tau[:, 1]))
    assert v.fits["tau"][1] == pytest.approx(ceiling, abs=0.01), v.table()
    lines = v.table().splitlines()
    assert lines[0].split() == ["signal", "ch", "1", "ch", "2"]
    assert [ln.split()[0] for ln in lines[1:5]] == ["tau", "theta_m", "dtheta_m", "q"]
    assert lines[5] == "without the noise (limit):"
    assert [ln.split()[0] for ln in lines[6:]] == ["tau", "theta_m", "dtheta_m", "q"]


def test_plot_validation_writes_two_figures(run: Run, tmp_path: Path) -> None:
    d = run.data
    short = Measurements(d.t[:4000], d.current[:4000], d.theta_m[:4000], d.tau[:4000], d.q[:4000])
    paths = plot_validation(validate(run.idn.robot, short), tmp_path)
    assert [p.name for p in paths] == ["current_torque.png", "position_velocity.png"]
    for p in paths:
        assert p.parent == tmp_path
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert p.stat().st_size > 10_000


def _stages_with_motor(robot: FlexibleJointRobot, k: int, kt: float, inertia: float) -> Stages:
    """The stages of a fit that found ``robot``'s parameters but ``k_t`` and ``J_m`` of motor ``k`` as given."""
    m = robot.motors
    assert m.torque_constant is not None
    motor = np.column_stack([m.torque_constant, m.inertia, m.friction.coulomb, 1.1 * m.friction.viscous,
                             m.friction.load])  # fmt: skip
    motor[k, :2] = kt, inertia
    return Stages([g.stiffness for g in robot.groups], [g.damping for g in robot.groups], np.zeros(robot.n), None,
                  None, motor, [])  # fmt: skip


def test_a_motor_the_data_leave_undetermined_keeps_the_models_values_and_a_determined_sign_error_is_refused(
    run: Run,
) -> None:
    """A motor a stiff loop held too still gives noise for ``k_t`` and ``J_m`` (the iiwa's wrist: both negative,
    standard errors of 100 % and more): the model file keeps the model's motor, with a warning; the same negative
    values well determined are a reversed sign or swapped columns, refused."""
    robot = run.truth
    st = _stages_with_motor(robot, 1, -5.45, -0.0862)
    warnings: list[str] = []
    kept = _identified_robot(robot, run.data, st, {}, {}, warnings, poor={"torque_constant[2]", "J_m[2]"})
    assert warnings == ["motor 2: the data leave its torque constant and inertia undetermined (k_t = -5.45 N m/A, "
                        "J_m = -0.0862 kg m^2): the model file keeps the model's motor, its friction too: excite it "
                        "more, or hold it more softly"]  # fmt: skip
    assert kept.motors.torque_constant is not None and robot.motors.torque_constant is not None
    assert kept.motors.torque_constant[1] == robot.motors.torque_constant[1]
    assert kept.motors.inertia[1] == robot.motors.inertia[1]
    assert kept.friction.viscous[1] == robot.friction.viscous[1]  # the model's, not the fit's 1.1 x
    assert kept.friction.viscous[0] == pytest.approx(1.1 * robot.friction.viscous[0])
    with pytest.raises(DataError, match=r"current_2 / theta_m_2: expected a motor that accelerates with its current "
                                        r"\(positive J_m and torque constant\), got J_m\[2\] = -0.0862 kg m\^2, "
                                        r"k_t\[2\] = -5.45 N m/A: a sign reversed"):  # fmt: skip
        _identified_robot(robot, run.data, st, {}, {}, [], poor={"J_m[2]"})
