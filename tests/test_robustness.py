"""Robustness under parameter uncertainty: uncertainty files, perturbed plants, the Monte Carlo study
(serial and on a local Dask cluster, identical), its summary, the command line."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

import flexjoint as fj
from flexjoint._progress import ProgressEvent
from flexjoint.cli import main
from flexjoint.errors import ModelFileError, ValidationError
from flexjoint.identification.fit import Identification, Parameter, uncertainty_from_identification
from flexjoint.model.uncertainty import (
    Factors,
    ScaledRigidBody,
    Uncertainty,
    draw,
    load_uncertainty,
    perturbed_robot,
)
from flexjoint.robustness import robustness

#: wide enough on the test-bed that part of the plants lose stability (stiff joints beyond ~20x)
WIDE = {"stiffness": {"distribution": "uniform", "low": 0.5, "high": 40.0},
        "damping": {"distribution": "lognormal", "sigma": 1.0}}  # fmt: skip


# ------------------------------------------------------------------ the file


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"stifness": {"distribution": "uniform", "low": 1, "high": 2}}, r"stifness: unknown parameter"),
        ({"damping": {"distribution": "gamma", "sigma": 1}}, r"damping.distribution: expected uniform, normal or "),
        ({"damping": {"distribution": "uniform", "low": 0.0, "high": 2}}, r"damping.low: expected a positive factor"),
        ({"damping": {"distribution": "uniform", "low": 2.0, "high": 1}}, r"damping.high: expected at least low"),
        ({"gravity": {"distribution": "normal", "sigma": -0.1}}, r"gravity.sigma: expected a positive spread"),
        ({"gravity": {"distribution": "normal"}}, r"gravity.sigma: required by normal"),
        ({"gravity": {"distribution": "normal", "sigma": 0.1, "low": 1}}, r"gravity.low: not a parameter of normal"),
        ({"coulomb": {"distribution": "lognormal", "sigma": "x"}}, r"coulomb.sigma: expected a finite number"),
        ({"coulomb": 3}, r"coulomb: expected \{distribution: uniform\|normal\|lognormal"),
        # the same checks, through pydantic: every message names the key, what was expected and what came
        ({"coulomb": None}, r"coulomb: expected \{distribution: uniform\|normal\|lognormal, \.\.\.\}, got None$"),
        ({"coulomb": {"sigma": 1}}, r"coulomb: expected \{distribution: uniform\|normal\|lognormal, \.\.\.\}, "
                                    r"got \{'sigma': 1\}$"),
        ({"damping": {"distribution": None}},
         r"damping\.distribution: expected uniform, normal or lognormal, got None$"),
        ({"damping": {"distribution": "uniform", "low": True, "high": 2}}, r"damping\.low: expected a finite number, "
                                                                          r"got True$"),
        ({"damping": {"distribution": "uniform", "low": 1, "high": 10**400}},
         r"damping\.high: expected a finite number, got 1000000000"),
        ({"damping": {"distribution": "lognormal", "sigma": float("inf")}},
         r"damping\.sigma: expected a finite number, got inf$"),
        ({"damping": {"distribution": "uniform", "low": 1, "high": 2, "sigma": 1}},
         r"damping\.sigma: not a parameter of uniform \(it takes \['high', 'low'\]\)$"),
        ({"damping": {"distribution": "uniform", "high": 2}}, r"damping\.low: required by uniform$"),
        ({"damping": {"distribution": "uniform", "low": 0.5, "high": 2000}},
         r"damping\.high: expected a factor from 0\.001 to 1000 \(a plausible plant, not another robot\), got 2000$"),
        ({1: {"distribution": "normal", "sigma": 1}}, r"1: unknown parameter \(expected one of \['stiffness', "),
        ([1, 2], r"expected a mapping of parameters, got list$"),
    ],
)  # fmt: skip
def test_bad_uncertainty_files_are_refused_naming_the_key(data, message) -> None:
    with pytest.raises(ModelFileError, match=message):
        Uncertainty.from_dict(data, "u.yaml")


def test_the_uncertainty_example_of_the_docs_loads(tmp_path: Path) -> None:
    """docs/robustness.md's file: each distribution with its parameters, an empty file perturbs nothing."""
    text = (Path(__file__).parents[1] / "docs" / "robustness.md").read_text(encoding="utf-8")
    block = text.split("```yaml\n", 1)[1].split("```", 1)[0]
    path = tmp_path / "u.yaml"
    path.write_text(block, encoding="utf-8")
    u = load_uncertainty(path)
    assert list(u.parameters) == list(fj.model.uncertainty.PARAMETERS)
    assert u.parameters["damping"].describe() == "lognormal sigma 0.5"
    assert u.parameters["motor_inertia"].describe() == "normal sigma 0.05"
    assert u.parameters["stiffness"].describe() == "uniform [0.7, 1.3]"
    path.write_text("", encoding="utf-8")
    assert load_uncertainty(path).parameters == {}


def test_an_uncertainty_file_round_trips(tmp_path: Path) -> None:
    u = Uncertainty.from_dict({**WIDE, "motor_inertia": {"distribution": "normal", "sigma": 0.05}})
    back = load_uncertainty(u.save(tmp_path / "u.yaml"))
    assert back.to_dict() == u.to_dict()
    with pytest.raises(ModelFileError, match=r"no such uncertainty file"):
        load_uncertainty(tmp_path / "none.yaml")


def test_draws_depend_only_on_seed_and_index(testbed: fj.FlexibleJointRobot) -> None:
    robot = testbed
    u = Uncertainty.from_dict({**WIDE, "coulomb": {"distribution": "normal", "sigma": 2.0}})
    a = draw(u, robot, 7, 123)
    b = draw(u, robot, 7, 123)
    assert all(np.array_equal(a.values[k], b.values[k]) for k in a.values)
    assert not np.array_equal(draw(u, robot, 7, 124).values["stiffness"], a.values["stiffness"])
    # a wide normal: non-positive factors are redrawn, and counted
    draws = [draw(u, robot, 1, i) for i in range(200)]
    assert all(np.all(d.values["coulomb"] > 0) for d in draws)
    assert sum(d.redrawn for d in draws) > 0
    assert a.values["stiffness"].shape == (1,) and a.values["coulomb"].shape == (2,)


def test_a_perturbed_plant_scales_what_its_factors_say(testbed: fj.FlexibleJointRobot) -> None:
    robot = testbed
    f = Factors({"stiffness": np.array([2.0]), "damping": np.array([0.5]), "motor_inertia": np.array([1.5, 3.0]),
                 "link_inertia": np.array([1.2]), "gravity": np.array([0.9]), "coulomb": np.array([2.0, 1.0]),
                 "viscous": np.array([1.0, 4.0])})  # fmt: skip
    p = perturbed_robot(robot, f)
    np.testing.assert_allclose(p.K, 2.0 * robot.K)
    np.testing.assert_allclose(p.D, 0.5 * robot.D)
    np.testing.assert_allclose(p.motors.inertia, [1.5, 3.0] * robot.motors.inertia)
    q = np.array([0.3, -0.2])
    np.testing.assert_allclose(p.mass_matrix(q), 1.2 * robot.mass_matrix(q))
    np.testing.assert_allclose(p.rigid_body.gravity(q), 0.9 * robot.rigid_body.gravity(q))
    np.testing.assert_allclose(p.friction.coulomb, [2.0, 1.0] * robot.friction.coulomb)
    np.testing.assert_allclose(p.friction.viscous, [1.0, 4.0] * robot.friction.viscous)
    assert p.rigid_body.constant_dynamics() is not None  # the test-bed stays constant-inertia (fast simulation)


def test_a_urdf_plant_is_scaled_through_its_interface(arm: fj.FlexibleJointRobot) -> None:
    robot = arm
    p = perturbed_robot(robot, Factors({"link_inertia": np.array([1.3]), "gravity": np.array([1.1])}))
    assert isinstance(p.rigid_body, ScaledRigidBody)
    q, dq = robot.operating_point + 0.1, np.full(7, 0.2)
    np.testing.assert_allclose(p.mass_matrix(q), 1.3 * robot.mass_matrix(q))
    np.testing.assert_allclose(p.rigid_body.nonlinear_effects(q, dq), 1.3 * robot.rigid_body.nonlinear_effects(q, dq))
    np.testing.assert_allclose(p.rigid_body.gravity_jacobian(q), 1.1 * robot.rigid_body.gravity_jacobian(q))


# ------------------------------------------------------------------ the study


def _own_closed_loop(robot: fj.FlexibleJointRobot, gains: fj.Gains, q_d: np.ndarray) -> np.ndarray:
    """The closed loop written out here from eq. 4-6, 22, 33 (not flexjoint's closed_loop_matrix): deviations
    x = [theta, dtheta, q, dq] (link coordinates); the torque sensor reads the spring, tau = K (theta - q)."""
    n = robot.n
    K, D, J, M = robot.K, robot.D, robot.J, robot.mass_matrix(q_d)
    G = robot.rigid_body.gravity_jacobian(q_d)
    Kc, Dc, Jc = gains.K_c, gains.D_c, gains.J_c
    Kci = np.linalg.inv(Kc)
    A = Jc @ np.linalg.inv(gains.lambda_J * Kc)
    I, Z = np.eye(n), np.zeros((n, n))
    # measurements as linear maps of x
    th, dth = np.hstack([I, Z, Z, Z]), np.hstack([Z, I, Z, Z])
    q, dq = np.hstack([Z, Z, I, Z]), np.hstack([Z, Z, Z, I])
    tau, dtau = K @ (th - q), K @ (dth - dq)
    w = -gains.K_P @ th - gains.K_D @ dth - gains.K_T @ Kci @ tau - gains.K_S @ Kci @ dtau
    u = A @ w + (I - A) @ (tau + Dc @ Kci @ dtau)
    spring = K @ (th - q) + D @ (dth - dq)
    return np.vstack([dth, np.linalg.solve(J, u - spring), dq, np.linalg.solve(M, spring - G @ q)])


def test_the_fraction_locally_stable_agrees_with_an_independent_computation(
    testbed: fj.FlexibleJointRobot, testbed_mimo: fj.Gains
) -> None:
    """Same definition, own matrix, own draws: within three binomial standard errors; and on the same
    plants, every verdict equal."""
    robot, gains = testbed, testbed_mimo
    u = Uncertainty.from_dict(WIDE)
    N = 400
    res = robustness(robot, gains, u, N, seed=11, workers=1)
    summary = res.to_dict()
    p = summary["fraction_locally_stable"]
    assert 0.1 < p < 0.95  # the uncertainty is wide enough to matter
    rng = np.random.default_rng(2024)
    own = []
    for _ in range(N):
        fk, fd = rng.uniform(0.5, 40.0), np.exp(1.0 * rng.standard_normal())
        plant = perturbed_robot(robot, Factors({"stiffness": np.array([fk]), "damping": np.array([fd])}))
        own.append(np.max(np.linalg.eigvals(_own_closed_loop(plant, gains, robot.operating_point)).real) < 0)
    p_own = float(np.mean(own))
    se = np.sqrt(p * (1 - p) / N + p_own * (1 - p_own) / N)
    assert abs(p - p_own) <= 3 * se, (p, p_own, se)
    for row in res.rows[:100]:
        f = Factors({"stiffness": np.array([row["stiffness_j4-j5"]]), "damping": np.array([row["damping_j4-j5"]])})
        eig = np.linalg.eigvals(_own_closed_loop(perturbed_robot(robot, f), gains, robot.operating_point))
        assert row["locally_stable"] == bool(np.max(eig.real) < 0)
        np.testing.assert_allclose(row["decay_rate"], np.min(-eig.real), rtol=1e-8, atol=1e-9)
    # the ranking names stiffness first: it is what destabilises
    assert summary["sensitivity"][0]["factor"] == "stiffness_j4-j5"
    assert summary["worst"]["factors"]["stiffness_j4-j5"] > 15.0


@pytest.mark.slow
def test_a_local_dask_cluster_gives_the_serial_numbers(testbed: fj.FlexibleJointRobot, testbed_mimo: fj.Gains,
                                                        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Two worker processes, another batch size, the serial path: identical rows and summaries (the --json
    output), also when the cluster resumes a study the serial path began; the workers' scratch space
    (``dask-scratch-space``) is not left in the temporary folder."""
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    robot, gains = testbed, testbed_mimo
    u = Uncertainty.from_dict({**WIDE, "motor_inertia": {"distribution": "normal", "sigma": 0.1}})
    serial = robustness(robot, gains, u, 120, seed=3, workers=1)
    begun = robustness(robot, gains, u, 60, seed=3, workers=1, batch_size=7, checkpoint=tmp_path / "ck")
    assert json.dumps(begun.rows) == json.dumps(serial.rows[:60])
    seen: list[ProgressEvent] = []
    cluster = robustness(robot, gains, u, 120, seed=3, workers=2, batch_size=23, progress=seen.append,
                         checkpoint=tmp_path / "ck", resume=True)  # fmt: skip
    assert cluster.run["engine"] == "dask" and cluster.run["workers"] == 2 and cluster.run["resumed_samples"] == 60
    assert json.dumps(serial.to_dict()) == json.dumps(cluster.to_dict())
    assert (seen[0].done, seen[0].stage) == (60, "resumed: 60 samples kept")  # then one per task, in any order
    assert len(seen) == 4 and seen[-1].done == 120 and all(e.stage == "" for e in seen[1:])
    assert [r["sample"] for r in cluster.rows] == list(range(120))
    assert len(list((tmp_path / "ck").glob("batch-*.npz"))) == 9 + 3  # the serial batches, then the cluster's
    assert cluster.checkpoint is not None
    cluster.checkpoint.remove()
    assert list(tmp_path.iterdir()) == []  # no dask-scratch-space left behind


def test_a_scenario_adds_the_simulated_metrics(
    testbed: fj.FlexibleJointRobot, testbed_mimo: fj.Gains, tmp_path: Path
) -> None:
    robot, gains = testbed, testbed_mimo
    u = Uncertainty.from_dict({"stiffness": {"distribution": "uniform", "low": 0.8, "high": 1.2},
                               "coulomb": {"distribution": "uniform", "low": 0.5, "high": 2.0}})  # fmt: skip
    res = robustness(robot, gains, u, 12, seed=0, workers=1, scenario="step", duration=0.3)
    s = res.to_dict()
    assert s["fraction_diverged"] == 0.0
    for name in ("rms_error_rad", "peak_error_rad", "peak_command_share", "saturation_pct"):
        q = s["metrics"][name]
        assert np.isfinite(q["p50"]) and q["p50"] <= q["p95"] <= q["p99"]
    assert 0.0 < s["metrics"]["peak_command_share"]["p99"] <= 1.0
    # the batch's simulations side by side in threads: the same rows as one thread
    assert res.run["threads"] == (os.cpu_count() or 1)
    one = robustness(robot, gains, u, 12, seed=0, workers=1, threads=1, scenario="step", duration=0.3)
    assert one.run["threads"] == 1 and one.rows == res.rows
    out = res.save(tmp_path / "rob")
    for f in ("samples.csv", "samples.npz", "summary.json", "decay_rate.png", "factors.png"):
        assert (out / f).is_file()
    header = (out / "samples.csv").read_text().splitlines()[0].split(",")
    assert {"sample", "stiffness_j4-j5", "coulomb_m1", "decay_rate", "rms_error_rad"} <= set(header)
    assert len(np.load(out / "samples.npz")["decay_rate"]) == 12


def test_the_settings_are_those_of_every_scenario_run(testbed: fj.FlexibleJointRobot, testbed_mimo: fj.Gains) -> None:
    """``settings=`` reaches each plant's simulation; progress counts the samples."""
    robot, gains = testbed, testbed_mimo
    u = Uncertainty.from_dict({"stiffness": {"distribution": "uniform", "low": 0.8, "high": 1.2}})
    settings = fj.SimulationSettings(rate_hz=2000.0, compensation="exact", seed=4)
    seen: list[ProgressEvent] = []
    res = robustness(robot, gains, u, 3, seed=1, workers=1, batch_size=2, scenario="step", duration=0.2,
                     settings=settings, progress=seen.append)  # fmt: skip
    assert [(e.done, e.total, e.unit) for e in seen] == [(2, 3, "samples"), (3, 3, "samples")]
    assert res.to_dict()["settings"]["simulation"] == settings.to_dict()
    plant = perturbed_robot(robot, draw(u, robot, 1, 2))
    run = fj.simulate(plant, gains, fj.step(robot, duration=0.2), settings)
    assert res.rows[2]["rms_error_rad"] == max(r["rms_error_rad"] for r in fj.metrics(run))
    default = robustness(robot, gains, u, 3, seed=1, workers=1, scenario="step", duration=0.2)
    assert default.rows[2]["rms_error_rad"] != res.rows[2]["rms_error_rad"] and "simulation" not in default.settings
    with pytest.raises(ValidationError, match=r"^settings: expected a SimulationSettings, got dict$"):
        robustness(robot, gains, u, 3, settings={"seed": 1})  # type: ignore[arg-type]


def test_the_arm_under_a_payload(tmp_path: Path) -> None:
    robot = fj.load_model("medical-7dof")
    gains = fj.design_mimo(robot)
    u = Uncertainty.from_dict({"link_inertia": {"distribution": "uniform", "low": 1.0, "high": 1.5},
                               "gravity": {"distribution": "uniform", "low": 0.9, "high": 1.3}})  # fmt: skip
    s = robustness(robot, gains, u, 8, workers=1).to_dict()
    assert s["samples"] == 8 and s["fraction_locally_stable"] == 1.0
    assert {x["factor"] for x in s["sensitivity"]} == {"link_inertia", "gravity"}


def test_bad_study_arguments_are_named(testbed: fj.FlexibleJointRobot, testbed_mimo: fj.Gains) -> None:
    robot, gains = testbed, testbed_mimo
    u = Uncertainty.from_dict(WIDE)
    with pytest.raises(ValidationError, match=r"samples: expected a positive number of samples, got 0"):
        robustness(robot, gains, u, 0)
    with pytest.raises(ValidationError, match=r"workers: expected a positive number of worker processes, got 0"):
        robustness(robot, gains, u, 5, workers=0)
    with pytest.raises(ValidationError, match=r"threads: expected a positive number of threads per worker, got 0"):
        robustness(robot, gains, u, 5, threads=0)


def test_identification_writes_an_uncertainty_from_its_standard_errors(testbed: fj.FlexibleJointRobot) -> None:
    robot = testbed
    params = [Parameter("K[j4,j4]", 100.0, 2.0, "N m/rad", True), Parameter("K[j4,j5]", 10.0, 5.0, "N m/rad", True),
              Parameter("K[j5,j5]", 200.0, 1.0, "N m/rad", True), Parameter("J_m[1]", 0.01, 0.0005, "kg m^2", True),
              Parameter("J_m[2]", 0.02, 0.0002, "kg m^2", True), Parameter("f_c[1]", 0.0, 0.01, "N m", True),
              Parameter("torque_constant[1]", 1.0, 0.1, "N m/A", True)]  # fmt: skip
    u = uncertainty_from_identification(Identification(params, robot))
    assert u.to_dict() == {"stiffness": {"distribution": "normal", "sigma": 0.02},
                           "motor_inertia": {"distribution": "normal", "sigma": 0.05}}  # fmt: skip


def test_cli_robustness(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    g, uf = tmp_path / "g.json", tmp_path / "u.yaml"
    assert main(["design", "testbed-45", "-o", str(g)]) == 0
    Uncertainty.from_dict(WIDE).save(uf)
    capsys.readouterr()
    argv = ["robustness", "testbed-45", "--gains", str(g), "--uncertainty", str(uf), "--samples", "60"]
    argv += ["--workers", "1"]
    assert main([*argv, "--json", "-o", str(tmp_path / "rob")]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["samples"] == 60 and set(s["decay_rate"]) == {"p01", "p05", "p50"}
    assert (tmp_path / "rob" / "decay_rate.png").is_file()
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "locally stable:" in out
    assert "sensitivity (Spearman rank correlation with the decay rate, bootstrap 95 % interval):" in out
    (tmp_path / "bad.yaml").write_text("stiffness: {distribution: uniform, low: -1, high: 2}\n")
    assert main([*argv[:4], "--uncertainty", str(tmp_path / "bad.yaml"), "--workers", "1"]) == 2
    assert capsys.readouterr().err.strip() == (
        f"flexjoint: error: {tmp_path / 'bad.yaml'}: stiffness.low: expected a positive factor, got -1"
    )


def test_the_arm_with_a_scenario_on_dask_equals_the_threads_in_process(
    arm: fj.FlexibleJointRobot, arm_mimo: fj.Gains
) -> None:
    """Perturbed URDF plants in the compiled loop on the workers (the compiled rigid body loaded from the
    cache there): the same rows as the in-process threads."""
    robot, gains = arm, arm_mimo
    u = Uncertainty.from_dict({"stiffness": {"distribution": "uniform", "low": 0.8, "high": 1.2},
                               "link_inertia": {"distribution": "uniform", "low": 0.8, "high": 1.3}})  # fmt: skip
    kw = {"seed": 2, "scenario": "point_to_point", "duration": 0.9}
    here = robustness(robot, gains, u, 6, workers=1, **kw)  # type: ignore[arg-type]
    there = robustness(robot, gains, u, 6, workers=2, batch_size=3, **kw)  # type: ignore[arg-type]
    assert there.run["engine"] == "dask" and there.run["threads"] == 1
    assert json.dumps(here.rows) == json.dumps(there.rows)
    assert not any(r["diverged"] for r in here.rows) and min(r["rms_error_rad"] for r in here.rows) > 0.0


def test_the_ranking_leaves_out_what_cannot_move_a_metric_and_states_its_confidence(
    testbed: fj.FlexibleJointRobot, testbed_mimo: fj.Gains, tmp_path: Path
) -> None:
    """Friction is no part of the linearised loop: left out of the decay rate's ranking, with why, and ranked
    against the scenario's RMS error; a factor that does not vary is left out of both; every rank correlation
    lies in its bootstrap interval; the metric quantiles say how many samples they cover; ``factors.png`` is
    drawn when every sample is stable."""
    u = Uncertainty.from_dict({"stiffness": {"distribution": "uniform", "low": 0.8, "high": 1.2},
                               "coulomb": {"distribution": "uniform", "low": 0.5, "high": 1.5},
                               "gravity": {"distribution": "uniform", "low": 1.0, "high": 1.0}})  # fmt: skip
    res = robustness(testbed, testbed_mimo, u, 16, seed=2, workers=1, scenario="step", duration=0.3)
    s = res.to_dict()
    assert s["fraction_locally_stable"] == 1.0
    assert [r["factor"] for r in s["sensitivity"]] == ["stiffness_j4-j5"]
    assert s["sensitivity_left_out"] == {"gravity": "does not vary", "coulomb_m1": "friction: not in the linearised "
                                         "loop", "coulomb_m2": "friction: not in the linearised loop"}  # fmt: skip
    assert {r["factor"] for r in s["sensitivity_rms_error_rad"]} == {"stiffness_j4-j5", "coulomb_m1", "coulomb_m2"}
    for r in s["sensitivity"] + s["sensitivity_rms_error_rad"]:
        rho = r.get("spearman_decay_rate", r.get("spearman_rms_error_rad"))
        lo, hi = r["interval_95"]
        assert -1.0 <= lo <= rho <= hi <= 1.0, r
    assert s["metrics"]["rms_error_rad"]["samples"] == 16
    paths = res.save(tmp_path / "out")
    assert (tmp_path / "out" / "factors.png").is_file(), paths


@pytest.mark.slow
def test_a_study_survives_a_lost_worker(testbed: fj.FlexibleJointRobot, testbed_mimo: fj.Gains,
                                        tmp_path: Path) -> None:  # fmt: skip
    """A worker of a 2-worker local cluster killed (SIGKILL) during a 2000-sample study: its tasks run again, the
    progress says so, and the JSON summary equals an undisturbed serial run byte for byte."""
    import os
    import signal

    from distributed import Client, LocalCluster

    robot, gains = testbed, testbed_mimo
    u = Uncertainty.from_dict(WIDE)
    undisturbed = json.dumps(robustness(robot, gains, u, 2000, seed=5, workers=1).to_dict())
    seen: list[ProgressEvent] = []
    import dask

    # the test's own cluster: its scratch space in the test's folder, not left in TMPDIR
    with dask.config.set({"temporary-directory": str(tmp_path)}), \
            LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                         silence_logs=50) as cluster, Client(cluster) as client:  # fmt: skip
        killed: list[int] = []

        def kill_one(event: ProgressEvent) -> None:
            seen.append(event)
            if not killed and event.done >= 300:
                pid = next(iter(client.run(os.getpid).values()))
                os.kill(pid, signal.SIGKILL)
                killed.append(pid)

        res = robustness(robot, gains, u, 2000, seed=5, scheduler=cluster.scheduler_address, batch_size=50,
                         progress=kill_one)  # fmt: skip
        client.wait_for_workers(2, timeout=60)  # the nanny's new worker up before the cluster closes
    assert killed, "no worker was killed"
    assert json.dumps(res.to_dict()) == undisturbed
    assert [r["sample"] for r in res.rows] == list(range(2000))
    assert seen[-1].done == 2000 and seen[-1].stage == "1 worker(s) lost, their tasks run again"

