"""The delay search's residual and its derivatives (``flexjoint.identification._delay_residual``).

The search minimises the three problems' residuals over the delays by variable projection; its Gauss-Newton
terms ``J^T J`` and ``J^T r`` per block are computed analytically (the exact Jacobian of the projected
residual, the offsets of problem 1 carried into problems 2 and 3), from signals filtered once and read at
trial shifts by local interpolation. Here, on a short seeded record: those terms against central finite
differences of the residual blocks, at seeded trial delays, for least squares, instrumental variables (a
closed-loop record) and a URDF's damping-only link side; the residuals against those of the final fit's path
(every column read by FFT interpolation, then ``LinearFit.solve``); the interpolation; the reduced problem the
trust region is given.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from flexjoint.identification import multisine, simulate_experiment
from flexjoint.identification._delay_residual import DelayResidual
from flexjoint.identification._projection import TAPS, Block, Shifted, lagrange_weights
from flexjoint.identification.data import Measurements
from flexjoint.identification.delays import Advance, corrected, reduced
from flexjoint.identification.linear import LinearFit
from flexjoint.model import MeasurementChain, load_model
from flexjoint.model.robot import FlexibleJointRobot

PAD = 18  # the shifts' margin of the default bound (10 samples and motor_side.SHIFT_MARGIN)


@pytest.fixture(scope="module")
def testbed() -> FlexibleJointRobot:
    return load_model("testbed-45")


@pytest.fixture(scope="module")
def record(testbed: FlexibleJointRobot) -> Measurements:
    """4 s at 2 kHz with an offset and two late columns."""
    t, current = multisine(testbed, rate_hz=2000.0, duration=4.0)
    chain = MeasurementChain.create(2, {"tau_1": 0.2}, {"tau_1": 1e-3, "theta_m_1": 0.4e-3})
    return simulate_experiment(testbed, t, current, measurement=chain)


def _problem(record: Measurements, testbed: FlexibleJointRobot, kind: str) -> tuple[LinearFit, list[Advance]]:
    data = record
    if kind == "closed loop":  # a controller's share of the current: the motor side by instrumental variables
        data = dataclasses.replace(record, controller_current=0.1 * record.current)
    problem = LinearFit(data, testbed, 50.0, 0.01, 0.01, PAD, kind != "no offsets")
    if kind == "rigid body":  # as for a URDF: the link side holds D alone, less a fixed rigid-body torque
        problem.urdf = True
        problem._rb_search = np.random.default_rng(3).standard_normal((problem.search_rows.size, testbed.n))
    return problem, [Advance(x, PAD) for x in (data.theta_m, data.tau, data.q)]


def _trials() -> list[np.ndarray]:
    rng = np.random.default_rng(7)
    return [rng.uniform(-3.0, 3.0, 6) + 0.25, np.array([0.8, 0.1, 2.1, 0.2, -0.3, 1.4]) + 0.37]


@pytest.mark.parametrize("kind", ["open loop", "closed loop", "rigid body", "no offsets"])
def test_the_gauss_newton_terms_are_those_of_finite_differences(record: Measurements, testbed: FlexibleJointRobot,
                                                                kind: str) -> None:  # fmt: skip
    residual = DelayResidual(*_problem(record, testbed, kind))
    h = 1e-5  # [samples]; the trials keep clear of whole samples, where the interpolation's slope is not smooth
    for s in _trials():
        blocks = residual(s)
        plus, minus = [], []
        for c in range(s.size):
            step = np.zeros(s.size)
            step[c] = h
            plus.append([b.residual for b in residual(s + step)])
            minus.append([b.residual for b in residual(s - step)])
        for i, b in enumerate(blocks):
            J = np.column_stack([(p[i] - m[i]) / (2 * h) for p, m in zip(plus, minus, strict=True)])
            np.testing.assert_allclose(b.jtr, J.T @ b.residual, rtol=1e-5, atol=1e-9 * np.abs(b.jtr).max())
            np.testing.assert_allclose(b.jtj, J.T @ J, rtol=1e-4, atol=1e-6 * np.abs(b.jtj).max())


def test_the_residuals_are_those_of_the_final_fit(record: Measurements, testbed: FlexibleJointRobot) -> None:
    """Away from the record's ends, where the forward and backward filter's start-up and the FFT's wrap-around
    differ (20 search rows, 180 samples, of either end), to 3e-4 of the block: a few 1e-7 of the signals."""
    problem, shifters = _problem(record, testbed, "open loop")
    residual = DelayResidual(problem, shifters)
    rows = [g.size for g in testbed.groups] + [testbed.n]  # per sample, in problems 1 and 2
    for s in (np.zeros(6), *_trials()):
        exact = problem.solve(*corrected(shifters, s), errors=False).residuals
        for i, (b, r) in enumerate(zip(residual(s), exact, strict=True)):
            ends = 20 * rows[i] if i < len(rows) else 0  # the motor side's windows keep clear of the ends
            inner = slice(ends, r.size - ends)
            assert np.linalg.norm(b.residual[inner] - r[inner]) <= 3e-4 * np.linalg.norm(r[inner]), i
            assert np.linalg.norm(b.residual - r) <= 1e-2 * np.linalg.norm(r), i


def test_the_interpolation_is_exact_for_polynomials_and_their_slopes() -> None:
    rng = np.random.default_rng(11)
    coef = rng.standard_normal(TAPS)  # degree TAPS - 1: the most it reproduces
    i = np.arange(60, dtype=float)
    poly = np.polynomial.Polynomial(coef / 30.0 ** np.arange(TAPS))
    reader = Shifted(poly(i)[None, :], np.arange(10, 50, 3))
    for s in (-4.6, -1.0, 0.0, 0.37, 2.999, 5.5):
        value, slope = reader(s)
        np.testing.assert_allclose(value[:, 0], poly(reader.points + s), rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(slope[:, 0], poly.deriv()(reader.points + s), rtol=1e-8, atol=1e-8)
        k, w = lagrange_weights(s)
        assert k == np.floor(s) and w[:, 0].sum() == pytest.approx(1.0)
        assert w[:, 1].sum() == pytest.approx(0.0, abs=1e-9)


def test_the_reduced_problem_keeps_the_norm_and_the_gauss_newton_terms() -> None:
    rng = np.random.default_rng(5)
    blocks, scales = [], [0.5, 2.0, 3.0]
    for m in (40, 25, 10):
        J, r = rng.standard_normal((m, 4)), rng.standard_normal(m)
        blocks.append(Block(r, J.T @ J, J.T @ r, np.zeros(1), np.zeros((4, 1))))
    f, Jr = reduced(blocks, scales)
    assert f.shape == (5,) and Jr.shape == (5, 4)
    assert f @ f == pytest.approx(sum(b.residual @ b.residual / c**2 for b, c in zip(blocks, scales, strict=True)))
    np.testing.assert_allclose(Jr.T @ Jr, sum(b.jtj / c**2 for b, c in zip(blocks, scales, strict=True)))
    np.testing.assert_allclose(Jr.T @ f, sum(b.jtr / c**2 for b, c in zip(blocks, scales, strict=True)))
