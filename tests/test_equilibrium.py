"""The plant's own equilibrium under a controller made for another model (``stability.equilibrium``), and the
certificate around it: what the static equations give equals the simulated plant at rest and an independent
solution of the control law's own static balance; a robustness study's samples converge to it."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import fsolve

import flexjoint as fj
from flexjoint.cli import main
from flexjoint.model.uncertainty import Factors, Uncertainty, draw, perturbed_robot
from flexjoint.robustness import robustness
from flexjoint.runtime.controller import StateFeedbackController
from flexjoint.stability.equilibrium import plant_equilibrium

DATA = Path(__file__).parent / "data"
WIDER = {"stiffness": {"distribution": "uniform", "low": 0.7, "high": 1.3},
         "gravity": {"distribution": "uniform", "low": 0.8, "high": 1.2},
         "motor_inertia": {"distribution": "uniform", "low": 0.9, "high": 1.1}}  # fmt: skip


def _own_rest(plant: fj.FlexibleJointRobot, gains: fj.Gains, q_d: np.ndarray) -> np.ndarray:
    """The rest position from the control law as it runs (``u_m = G y + u0`` of the runtime controller, motor
    coordinates) and the plant at rest (``tau = K (T theta_m - q) = g(q)``, ``u_m = T^T tau``), solved here."""
    ctrl = StateFeedbackController(plant, gains, q_d=q_d)
    n = plant.n
    T, K = plant.T, plant.K

    def balance(x: np.ndarray) -> np.ndarray:
        theta_m, q = x[:n], x[n:]
        tau = K @ (T @ theta_m - q)
        y = np.concatenate([theta_m, np.zeros(n), tau, np.zeros(n)])
        return np.concatenate([ctrl.G @ y + ctrl.u0 - T.T @ tau, tau - plant.rigid_body.gravity(q)])

    start = np.concatenate([plant.transmission.T_inv @ ctrl.theta_d, q_d])
    with warnings.catch_warnings():  # its progress warnings: the residual is checked below
        warnings.simplefilter("ignore", RuntimeWarning)
        x = fsolve(balance, start, xtol=1e-13)
        for _ in range(3):  # polish: fsolve stops short of machine precision on torques of this size
            x = fsolve(balance, x, xtol=1e-13)
    scale = 1.0 + float(np.max(np.abs(ctrl.u0)))
    assert float(np.max(np.abs(balance(x)))) < 1e-9 * scale
    return np.asarray(x[n:])


@pytest.mark.parametrize("name", ["testbed-45", "medical-7dof"])
def test_the_rest_position_is_the_simulated_plants_and_the_laws_own(name: str) -> None:
    robot = fj.load_model(name)
    gains = fj.design(robot).gains
    scenario = fj.make_scenario("step", robot, duration=3.0)
    q_d = np.asarray(scenario.q_d(np.array([scenario.duration])))[0]
    assert np.abs(plant_equilibrium(robot, gains, q_d).offset).max() < 1e-12  # its own model: at q_d
    for index in range(3):
        plant = perturbed_robot(robot, draw(Uncertainty.from_dict(WIDER), robot, 5, index))
        rest = plant_equilibrium(plant, gains, q_d)
        assert rest.found and np.abs(rest.offset).max() > 1e-7  # the stiffness error moves it
        np.testing.assert_allclose(rest.q, _own_rest(plant, gains, q_d), rtol=0, atol=1e-11)
        run = fj.simulate(plant, gains, scenario, friction=False, sensors=fj.Sensors.ideal())
        np.testing.assert_allclose(rest.q, run.q[-1], rtol=0, atol=1e-9)  # where it came to rest


def test_a_one_percent_stiffness_error_under_gravity_keeps_the_extended_certificate(
    testbed: fj.FlexibleJointRobot,
) -> None:
    """Issue 31: stiffness uniform on [0.99, 1.01], the step scenario (its q_d under gravity): every sample
    converges to its own equilibrium, within a few urad of q_d."""
    gains = fj.design(testbed).gains
    u = Uncertainty.from_dict({"stiffness": {"distribution": "uniform", "low": 0.99, "high": 1.01}})
    s = robustness(testbed, gains, u, 20, seed=0, workers=1, scenario="step").to_dict()
    assert s["fraction_extended_certified"] == 1.0 and s["fraction_converging"] == 1.0
    assert 0.0 < s["offset_rad"]["max"] < 1e-3 and s["extended_failed_by"] == {"conditions": 0, "offset": 0}


def test_each_samples_rest_position_and_local_stability_agree_with_an_independent_computation(
    testbed: fj.FlexibleJointRobot,
) -> None:
    """A wider uncertainty, an offset tolerance the larger errors exceed: each sample's offset is the law's own
    static balance, its decay rate that of the closed loop written out here at that rest position, and a sample
    converging but too far counts as failed by the offset."""
    from test_robustness import _own_closed_loop

    gains = fj.design(testbed).gains
    u = Uncertainty.from_dict({k: WIDER[k] for k in ("stiffness", "gravity")})
    q_d = np.array([0.4, -0.3])
    res = robustness(testbed, gains, u, 12, seed=4, workers=1, q_d=q_d, offset_tolerance=1e-4)
    for row in res.rows:
        f = Factors({"stiffness": np.array([row["stiffness_j4-j5"]]), "gravity": np.array([row["gravity"]])})
        plant = perturbed_robot(testbed, f)
        q_rest = _own_rest(plant, gains, q_d)
        assert row["offset_rad"] == pytest.approx(float(np.max(np.abs(q_rest - q_d))), rel=1e-9, abs=1e-14)
        eig = np.linalg.eigvals(_own_closed_loop(plant, gains, q_rest))
        assert row["locally_stable"] == bool(np.max(eig.real) < 0)
        np.testing.assert_allclose(row["decay_rate"], np.min(-eig.real), rtol=1e-8, atol=1e-9)
        assert row["extended_certified"] == (row["converges"] and row["offset_rad"] <= 1e-4)
    s = res.to_dict()
    assert s["extended_failed_by"]["offset"] > 0 and s["offset_tolerance_rad"] == 1e-4


def test_certify_with_a_plant_file_reports_the_rest_position(tmp_path: Path,
                                                             capsys: pytest.CaptureFixture[str]) -> None:  # fmt: skip
    """``certify MODEL --gains G --plant FILE``: the controller made for MODEL on the plant of FILE; the offset
    and which part of the extended certificate failed."""
    robot = fj.load_model("testbed-45")
    gains_file = tmp_path / "g.json"
    assert main(["design", "testbed-45", "-o", str(gains_file)]) == 0
    plant = perturbed_robot(robot, Factors({"stiffness": np.array([1.3])}))
    plant_file = fj.save_model(plant, tmp_path / "plant.yaml")
    capsys.readouterr()
    argv = ["certify", "testbed-45", "--gains", str(gains_file), "--plant", str(plant_file), "--q-d", "0.4,-0.3"]
    assert main([*argv, "--json"]) == 0
    c = json.loads(capsys.readouterr().out)
    expected = plant_equilibrium(plant, fj.load_gains(gains_file), np.array([0.4, -0.3]), controller=robot)
    np.testing.assert_allclose(c["offset_rad"], expected.offset, rtol=1e-12, atol=1e-15)
    assert c["converges"] is True and c["extended_certified"] is True and c["extended_failure"] is None
    assert main([*argv, "--json", "--offset-tolerance", "1e-5"]) == 0
    c = json.loads(capsys.readouterr().out)
    assert c["extended_certified"] is False and c["extended_failure"].startswith("the rest position is ")
    assert main([*argv, "--offset-tolerance", "-1"]) == 2
    assert capsys.readouterr().err.strip() == ("flexjoint: error: --offset-tolerance: expected a non-negative "
                                               "distance [rad], got -1.0")  # fmt: skip


def test_robustness_on_the_command_line_names_the_tolerance(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    gains, unc = tmp_path / "g.json", tmp_path / "u.yaml"
    assert main(["design", "testbed-45", "-o", str(gains)]) == 0
    unc.write_text("stiffness: {distribution: uniform, low: 0.99, high: 1.01}\n", encoding="utf-8")
    argv = ["robustness", "testbed-45", "--gains", str(gains), "--uncertainty", str(unc), "--samples", "8",
            "--workers", "1", "--scenario", "step"]  # fmt: skip
    capsys.readouterr()
    assert main([*argv, "--json", "--offset-tolerance", "1e-4"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["offset_tolerance_rad"] == 1e-4 and s["fraction_extended_certified"] == 1.0
    assert main(argv) == 0
    assert "converging to their own equilibrium: 100.0%; its offset from q_d [mrad]: max " in capsys.readouterr().out
    assert main([*argv, "--offset-tolerance", "-2"]) == 2
    assert capsys.readouterr().err.strip() == ("flexjoint: error: --offset-tolerance: expected a non-negative "
                                               "distance [rad], got -2.0")  # fmt: skip



@pytest.mark.parametrize("name", ["testbed-45", "ur5"])
def test_each_failed_proof_names_the_parameter_that_alone_rules_it_out(name: str) -> None:
    """Per sample whose conditions fail: a parameter is named exactly when the certificate of the plant with that
    parameter back at its nominal value (built here through the factors) converges. A motor-inertia mismatch
    between coupled joints rules out every sample; a stiffness far off (the test-bed's joints 40 times stiffer)
    and the motor inertia rule out most together."""
    robot = fj.load_model(str(DATA / "ur5" / "ur5.yaml")) if name == "ur5" else fj.load_model(name)
    gains = fj.design(robot).gains
    spec = {**WIDER, "damping": {"distribution": "uniform", "low": 0.8, "high": 1.2}}
    if name == "testbed-45":
        spec["stiffness"] = {"distribution": "uniform", "low": 0.5, "high": 40.0}
    u = Uncertainty.from_dict(spec)
    res = robustness(robot, gains, u, 10, seed=2, workers=1)
    keys = ["stiffness", "damping", "motor_inertia", "gravity"]  # link inertia and friction: in no condition
    assert [k for k in res.rows[0] if k.startswith("ruled_out_by_")] == [f"ruled_out_by_{k}" for k in keys]
    alpha = fj.stability.gravity_lipschitz(robot.rigid_body).alpha
    for i, row in enumerate(res.rows):
        factors = draw(u, robot, 2, i)
        for k in keys:
            rest = Factors({p: v for p, v in factors.values.items() if p != k})
            f_g = float(rest.values["gravity"][0]) if "gravity" in rest.values else 1.0
            cert = fj.certify(perturbed_robot(robot, rest), gains, alpha=f_g * alpha, modes=False)
            assert row[f"ruled_out_by_{k}"] == (not row["converges"] and cert.converges), (i, k)
    s = res.to_dict()
    assert s["fraction_converging"] == 0.0
    if name == "ur5":  # motor inertia alone, on every sample
        assert s["conditions_ruled_out_by"] == {"stiffness": 0, "damping": 0, "motor_inertia": 10, "gravity": 0}
    else:  # the far stiffness and the motor inertia together on most
        assert s["conditions_ruled_out_by"]["motor_inertia"] > 0 and s["conditions_ruled_out_jointly"] > 0
    assert sum(s["conditions_ruled_out_by"].values()) + s["conditions_ruled_out_jointly"] >= 10
