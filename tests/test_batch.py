"""Batched runs (simulate_batch): each run is the simulate call it stands for, bit for bit, whatever thread ran it.

Also the perturbed plants of a robustness study in the compiled loop: a scaled rigid body's compiled terms equal
the scaled Pinocchio terms, and its fast run equals its per-period run.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
import pytest

import flexjoint as fj
from flexjoint._progress import ProgressEvent
from flexjoint.design import design_mimo
from flexjoint.errors import SimulationError, ValidationError
from flexjoint.model import FlexibleJointRobot
from flexjoint.model.uncertainty import ScaledRigidBody, draw, perturbed_robot
from flexjoint.runtime.controller import StateFeedbackController
from flexjoint.simulation import point_to_point, step
from flexjoint.simulation.kernel import run_loop

UNCERTAIN = fj.Uncertainty.from_dict(
    {
        "stiffness": {"distribution": "uniform", "low": 0.8, "high": 1.2},
        "link_inertia": {"distribution": "uniform", "low": 0.7, "high": 1.4},
        "gravity": {"distribution": "uniform", "low": 0.8, "high": 1.2},
    }
)


def _same(a: fj.SimulationResult, b: fj.SimulationResult) -> None:
    assert a.signals.keys() == b.signals.keys()
    for k in a.signals:
        assert np.array_equal(a.signals[k], b.signals[k]), k
    assert a.metadata == b.metadata


def test_a_batch_of_seeds_equals_the_single_runs(testbed: FlexibleJointRobot, testbed_mimo: fj.Gains) -> None:
    gains = testbed_mimo
    sc = step(testbed, duration=0.3)
    batch = fj.simulate_batch(testbed, gains, sc, 5, seed=10, workers=2)
    assert [r.metadata["seed"] for r in batch] == [10, 11, 12, 13, 14]
    for i, res in enumerate(batch):
        _same(res, fj.simulate(testbed, gains, sc, seed=10 + i))
    # the noise differs between seeds: the runs are not copies of one another
    assert not np.array_equal(batch[0].tau_measured, batch[1].tau_measured)


def test_runs_override_gains_plant_scenario_and_options(arm: FlexibleJointRobot, arm_mimo: fj.Gains) -> None:
    """Every kind of override, on the arm's compiled loop (threads), the per-period one (serial) and exact."""
    siso = fj.design_siso(arm)
    sc = point_to_point(arm, dwell=0.02, duration=0.15)
    other = step(arm, amplitude=0.02, t_start=0.02, duration=0.1)
    plant = perturbed_robot(arm, draw(UNCERTAIN, arm, 3, 0))
    runs: list[dict[str, Any]] = [
        {},
        {"gains": siso},
        {"robot": plant, "seed": 4},
        {"scenario": other},
        {"integration": "per-period", "seed": 2},
        {"integration": "exact", "friction": False, "sensors": fj.Sensors.ideal()},
        {"compensation": "none", "rate_hz": 2000.0},
        {"gravity_compensation": False, "seed": 5},
    ]
    batch = fj.simulate_batch(arm, arm_mimo, sc, runs, workers=2)
    assert len(batch) == len(runs)
    for run, res in zip(runs, batch, strict=True):
        kw = {k: v for k, v in run.items() if k not in ("robot", "gains", "scenario")}
        single = fj.simulate(run.get("robot", arm), run.get("gains", arm_mimo), run.get("scenario", sc), **kw)
        _same(res, single)
        assert np.ptp(res.q) > 1e-3  # the arm moved
    assert [r.metadata["integration"] for r in batch] == ["fast"] * 4 + ["per-period", "exact", "fast", "fast"]


def test_runs_of_other_seeds_share_the_offsets(
    testbed: FlexibleJointRobot, testbed_mimo: fj.Gains, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The controller's offsets along the scenario are computed once for the runs that differ only in what
    they do not depend on (the seed, the noise, the friction), again for a run that changes them."""
    calls: list[int] = []
    offsets = StateFeedbackController.offsets

    def counted(self: StateFeedbackController, q_d: Any) -> Any:
        calls.append(len(q_d))
        return offsets(self, q_d)

    monkeypatch.setattr(StateFeedbackController, "offsets", counted)
    sc = step(testbed, duration=0.1)
    runs = [{}, {"seed": 3}, {"friction": False}, {"gravity_compensation": False}, {"rate_hz": 2000.0}, {}]
    batch = fj.simulate_batch(testbed, testbed_mimo, sc, runs, workers=2)
    assert calls == [301, 301, 201]
    monkeypatch.setattr(StateFeedbackController, "offsets", offsets)
    for run, res in zip(runs, batch, strict=True):
        _same(res, fj.simulate(testbed, testbed_mimo, sc, **run))


def test_a_batch_takes_the_settings_and_its_runs_override_their_fields(testbed: FlexibleJointRobot) -> None:
    gains = design_mimo(testbed)
    sc = step(testbed, duration=0.2)
    settings = fj.SimulationSettings(rate_hz=2000.0, compensation="exact", seed=3)
    batch = fj.simulate_batch(testbed, gains, sc, [{}, {"seed": 4, "substeps": 3}], settings, workers=2)
    _same(batch[0], fj.simulate(testbed, gains, sc, settings))
    _same(batch[1], fj.simulate(testbed, gains, sc, replace(settings, seed=4, substeps=3)))
    # keyword options replace the settings' fields for every run; a number of runs counts from their seed
    seeds = fj.simulate_batch(testbed, gains, sc, 2, settings, seed=8, workers=2)
    assert [r.metadata["seed"] for r in seeds] == [8, 9] and {r.metadata["rate_hz"] for r in seeds} == {2000.0}
    _same(seeds[1], fj.simulate(testbed, gains, sc, settings, seed=9))


def test_progress_counts_every_run_once(testbed: FlexibleJointRobot) -> None:
    seen: list[ProgressEvent] = []
    sc = step(testbed, duration=0.05)
    fj.simulate_batch(testbed, design_mimo(testbed), sc, 4, progress=seen.append)
    assert [(e.done, e.total, e.unit) for e in seen] == [(1, 4, "runs"), (2, 4, "runs"), (3, 4, "runs"), (4, 4, "runs")]


def test_a_generator_of_runs_is_drawn_as_it_goes(testbed: FlexibleJointRobot, testbed_mimo: fj.Gains) -> None:
    gains = testbed_mimo
    sc = step(testbed, duration=0.05)
    batch = fj.simulate_batch(testbed, gains, sc, ({"seed": s} for s in (7, 8, 9)), workers=2)
    assert [r.metadata["seed"] for r in batch] == [7, 8, 9]
    _same(batch[1], fj.simulate(testbed, gains, sc, seed=8))


def test_a_diverging_run_raises_or_takes_its_place(testbed: FlexibleJointRobot, testbed_mimo: fj.Gains) -> None:
    gains = testbed_mimo
    sc = step(testbed, duration=0.5)
    runs: list[dict[str, Any]] = [{}, {"rate_hz": 100.0}, {}]  # the default design sampled at 100 Hz diverges
    first = r"^run 1 of the batch: the simulation diverged at t = [0-9.e-]+ s: "
    with pytest.raises(SimulationError, match=first) as info:
        fj.simulate_batch(testbed, gains, sc, runs)
    assert info.value.time is not None and 0.0 < info.value.time < 0.5 and info.value.state is not None
    out = fj.simulate_batch(testbed, gains, sc, runs, errors="return")
    assert isinstance(out[1], SimulationError) and "diverged" in str(out[1])
    assert isinstance(out[0], fj.SimulationResult) and isinstance(out[2], fj.SimulationResult)
    _same(out[2], fj.simulate(testbed, gains, sc))


RUNS = "a positive number of runs, or one mapping of overrides per run"


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"runs": 0}, rf"^runs: expected {RUNS}, got 0$"),
        ({"runs": []}, r"^runs: expected at least one run, got none$"),
        ({"runs": "abc"}, rf"^runs: expected {RUNS}, got 'abc'$"),
        ({"runs": [{"seed": 1}, 3]}, r"^runs\[1\]: expected a mapping of simulate's arguments, got int$"),
        ({"runs": [{"sed": 1}]}, r"^runs\[0\]: expected arguments of simulate \(robot, gains, .*\), got 'sed'$"),
        ({"runs": [{"progress": print}]}, r"^runs\[0\]: expected arguments of simulate .*, got 'progress'$"),
        ({"runs": 2, "workers": 0}, r"^workers: expected a positive number of threads, got 0$"),
        ({"runs": 2, "errors": "ignore"}, r"^errors: expected one of \['raise', 'return'\], got 'ignore'$"),
        ({"runs": 2, "duration": 1.0}, r"^duration: expected an argument of simulate \(rate_hz, .*\), got an unknown "),
        ({"runs": [{"settings": None}]}, r"^runs\[0\]: expected arguments of simulate .*, got 'settings'$"),
        ({"runs": [{"seed": 1}, {"compensation": "x"}]}, r"^compensation: expected one of \['none', 'exact', "),
        ({"runs": [{"rate_hz": -1.0}]}, r"^rate_hz: expected a positive controller rate \[Hz\], got -1.0$"),
    ],
)
def test_bad_batches_are_refused_with_the_argument_named(
    testbed: FlexibleJointRobot, kwargs: dict[str, Any], message: str, testbed_mimo: fj.Gains
) -> None:
    with pytest.raises(ValidationError, match=message):
        fj.simulate_batch(testbed, testbed_mimo, step(testbed, duration=0.05), **kwargs)


def test_the_loop_releases_the_gil() -> None:
    """What lets the batch's threads run side by side."""
    assert run_loop.targetoptions.get("nogil") is True


# ------------------------------------------------------------------ perturbed plants in the compiled loop
@pytest.mark.parametrize(("f_M", "f_g"), [(1.0, 1.0), (1.3, 1.0), (1.0, 0.8), (0.75, 1.25)])
def test_scaled_compiled_terms_equal_the_scaled_pinocchio_terms(
    arm: FlexibleJointRobot, f_M: float, f_g: float
) -> None:
    rb = ScaledRigidBody(arm.rigid_body, f_M, f_g)
    c = rb.compiled_terms()
    assert (c.inertia_scale, c.gravity_scale) == (f_M, f_g)
    assert c.library == arm.rigid_body.compiled_terms().library  # the same code: nothing built per sample
    rng = np.random.default_rng(5)
    lo, hi = arm.rigid_body.joint_ranges()
    for _ in range(3):
        q, dq = rng.uniform(lo, hi), rng.uniform(-2.0, 2.0, arm.n)
        M, h, G = c.terms(q, dq)
        np.testing.assert_allclose(M, rb.mass_matrix(q), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(h, rb.nonlinear_effects(q, dq) + rb.gravity(q), rtol=1e-12, atol=1e-11)
        np.testing.assert_allclose(G, rb.gravity_jacobian(q), rtol=1e-12, atol=1e-11)
        np.testing.assert_allclose(rb.gravity_batch(q[None])[0], rb.gravity(q), rtol=1e-12, atol=1e-11)
    # nested scaling multiplies the factors
    twice = ScaledRigidBody(rb, 2.0, 0.5).compiled_terms()
    assert (twice.inertia_scale, twice.gravity_scale) == (2.0 * f_M, 0.5 * f_g)


def test_a_perturbed_arm_runs_fast_as_it_runs_per_period(arm: FlexibleJointRobot, arm_mimo: fj.Gains) -> None:
    """The fast mode holds the same (scaled) rigid body per period as the Python per-period loop: equal runs."""
    plant = replace(arm, rigid_body=ScaledRigidBody(arm.rigid_body, 1.3, 0.85))
    sc = point_to_point(arm, dwell=0.02, duration=0.3)
    kw: dict[str, Any] = {"friction": False, "sensors": fj.Sensors.ideal()}
    fast = fj.simulate(plant, arm_mimo, sc, integration="fast", **kw)
    slow = fj.simulate(plant, arm_mimo, sc, integration="per-period", **kw)
    assert fast.metadata["integration"] == "fast"
    np.testing.assert_allclose(fast.q, slow.q, rtol=0, atol=1e-12)
    # and the perturbation is seen: the nominal plant moves differently
    nominal = fj.simulate(arm, arm_mimo, sc, integration="fast", **kw)
    assert np.max(np.abs(nominal.q - fast.q)) > 1e-5
