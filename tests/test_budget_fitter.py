"""The budget fitter stage by stage (:class:`flexjoint.design.budget_fitter.BudgetFitter`).

Each stage against its own promise, on the test-bed (two modes of one differential pair,
40 N m limits): a setting's evaluation is the design and its noise; a single step lowers
the worst motor's share or is not taken; the explored grid point keeps the group within
the budget with the fastest slowest pole, else lowers it most; an unstable loop slows
its fastest mode; the fit ends within the budget or says it did not.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np
import pytest

import flexjoint as fj
from flexjoint.design import Gains
from flexjoint.design.budget import budget_design
from flexjoint.design.budget_fitter import (
    DAMPING_RATIO_FLOOR,
    EXPLORE_DAMPING_RATIOS,
    EXPLORE_SPEED_FACTORS,
    SLOWDOWN,
    SOFTEN,
    BudgetFitter,
    FitConfig,
    Move,
    Setting,
)
from flexjoint.model import FlexibleJointRobot


@pytest.fixture(scope="module")
def locked(testbed: FlexibleJointRobot) -> list[float]:
    return [m.locked_hz for m in fj.design_mimo(testbed).modes]


def fitter_for(robot: FlexibleJointRobot, f0: Sequence[float], config: FitConfig) -> BudgetFitter:
    def design_at(speed_factors: Sequence[float], damping_ratios: Sequence[float]) -> Gains:
        bw = [v * f for v, f in zip(speed_factors, f0, strict=True)]
        return fj.design_mimo(robot, bandwidth_hz=bw, damping_ratio=list(damping_ratios))

    return BudgetFitter(robot, design_at, f0, [0] * len(f0), config)


@pytest.fixture(scope="module")
def fitter(testbed: FlexibleJointRobot, locked: list[float]) -> BudgetFitter:
    return fitter_for(testbed, locked, FitConfig(0.05))


@pytest.fixture(scope="module")
def rule(fitter: BudgetFitter) -> Setting:
    """The paper's rule: over the budget on motor 1 (7.9 %)."""
    return fitter.evaluate([1.0, 1.0], [1.0, 1.0])


def test_a_setting_is_its_design_and_its_noise(
    testbed: FlexibleJointRobot, fitter: BudgetFitter, rule: Setting
) -> None:
    assert rule.speed_factors == (1.0, 1.0) and rule.damping_ratios == (1.0, 1.0) and rule.stable
    assert rule.gains is not None and rule.noise is not None
    np.testing.assert_array_equal(rule.gains.K_P, fj.design_mimo(testbed).K_P)
    np.testing.assert_array_equal(rule.noise.rms_Nm, fj.command_noise(testbed, rule.gains, sources=False).rms_Nm)  # type: ignore[arg-type]
    assert rule.noise.from_torque_sensors_Nm is None  # the sources on request only (with_sources)
    frac = rule.noise.fraction_of_limit()
    assert frac is not None and fitter.share(rule.noise) == float(np.max(frac)) > 0.05
    assert fitter.group_share(rule.noise, 0) == fitter.share(rule.noise)
    assert not fitter.within(rule)
    # no design there: a setting without gains or noise, not an exception
    bad = fitter.evaluate([1e9, 1.0], [1.0, 1.0])
    assert bad.gains is None and bad.noise is None and not bad.stable and not fitter.within(bad)


def test_without_a_budget_only_the_sampled_loop_counts(testbed: FlexibleJointRobot, locked: list[float]) -> None:
    free = fitter_for(testbed, locked, FitConfig(None))
    rule = free.evaluate([1.0, 1.0], [1.0, 1.0])
    assert not free.limited and free.share(rule.noise) == 0.0 and free.within(rule)  # type: ignore[arg-type]
    assert not free.within(free.evaluate([4.0, 4.0], [1.0, 1.0]))  # unstable as sampled at 3 kHz


def test_the_soften_and_slow_steps_stop_at_their_floors(fitter: BudgetFitter, rule: Setting) -> None:
    steps = fitter.soften_steps(rule, [0, 1])
    assert steps == [((1.0, 1.0), (SOFTEN, 1.0)), ((1.0, 1.0), (1.0, SOFTEN))]
    at_floor = dataclasses.replace(rule, damping_ratios=(DAMPING_RATIO_FLOOR, DAMPING_RATIO_FLOOR * 1.1))
    assert fitter.soften_steps(at_floor, [0, 1]) == [((1.0, 1.0), (DAMPING_RATIO_FLOOR, DAMPING_RATIO_FLOOR))]
    assert fitter.slow_steps(rule, [1]) == [((1.0, SLOWDOWN), (1.0, 1.0))]
    slow = dataclasses.replace(rule, speed_factors=(0.2, 0.3))  # the floor is 0.2
    assert fitter.slow_steps(slow, [0, 1]) == [((0.2, 0.3 * SLOWDOWN), (1.0, 1.0))]


@pytest.mark.parametrize("kind", ["soften", "slow"])
def test_a_step_lowers_the_worst_share_most_or_is_not_taken(fitter: BudgetFitter, rule: Setting, kind: str) -> None:
    assert rule.noise is not None
    now = fitter.share(rule.noise)
    steps = (fitter.soften_steps if kind == "soften" else fitter.slow_steps)(rule, [0, 1])
    shares = [fitter.share(s.noise) for s in map(lambda st: fitter.evaluate(*st), steps) if s.stable]  # type: ignore[arg-type]
    taken = fitter.best_step(steps, now)
    if taken is None:
        assert all(v >= now * (1 - 1e-9) for v in shares)
    else:
        assert taken.noise is not None and fitter.share(taken.noise) == min(shares) < now
        assert (taken.speed_factors, taken.damping_ratios) in steps
    # a step that cannot beat the current share is never taken
    assert fitter.best_step(steps, 0.0) is None
    if kind == "soften":  # measured: softening mode 1 (the fast one) lowers motor 1's noise
        assert taken is not None and taken.damping_ratios == (SOFTEN, 1.0)


def test_the_step_softens_before_it_slows(fitter: BudgetFitter, rule: Setting, locked: list[float]) -> None:
    nxt = fitter.step(rule)
    assert nxt is not None and nxt.speed_factors == rule.speed_factors and nxt.damping_ratios != rule.damping_ratios
    only_slow = fitter_for(fitter.robot, locked, FitConfig(0.05, moves=(Move.SLOW,)))
    slowed = only_slow.step(rule)
    assert slowed is None or (slowed.damping_ratios == rule.damping_ratios and slowed.speed_factors != (1.0, 1.0))


def test_the_explored_point_keeps_the_group_within_the_budget_or_lowers_it_most(
    testbed: FlexibleJointRobot, locked: list[float]
) -> None:
    """The grid point of the explore stage, against every point of the grid evaluated here."""
    for budget in (0.05, 0.005):  # one the grid can meet, one it cannot (then: the point that lowers it most)
        fitter = fitter_for(testbed, locked, FitConfig(budget))
        start = fitter.evaluate([1.0, 1.0], [1.0, 1.0])
        assert start.noise is not None
        now = fitter.group_share(start.noise, 0)
        points = []
        for i in range(2):
            for fs in EXPLORE_SPEED_FACTORS:
                for zeta in EXPLORE_DAMPING_RATIOS:
                    s, z = [1.0, 1.0], [1.0, 1.0]
                    s[i], z[i] = fs, zeta
                    if s[i] < fitter.config.speed_factor_floor or (fs == 1.0 and zeta == 1.0):
                        continue
                    r = fitter.evaluate(s, z)
                    if r.stable:
                        slowest = fs * locked[i] * (zeta if zeta < 1.0 else zeta - np.sqrt(zeta**2 - 1.0))
                        points.append((r, fitter.group_share(r.noise, 0), slowest))  # type: ignore[arg-type]
        chosen = fitter.explore(start, 0)
        assert chosen is not None and chosen.noise is not None
        changed = [i for i in range(2) if (chosen.speed_factors[i], chosen.damping_ratios[i]) != (1.0, 1.0)]
        assert len(changed) == 1  # one mode at a time
        within = [p for p in points if p[1] <= budget]
        v = fitter.group_share(chosen.noise, 0)
        if within:
            assert v <= budget
            fastest = max(p[2] for p in within)
            (match,) = [p for p in within if p[0].speed_factors == chosen.speed_factors
                        and p[0].damping_ratios == chosen.damping_ratios]  # fmt: skip
            assert match[2] == fastest
        else:
            assert v == min(p[1] for p in points) < now
        if budget == 0.05:
            assert within  # the grid meets 5 %
        else:
            assert not within  # 0.5 % is below every grid point of one mode (measured: 0.83 % at best)


def test_an_unstable_loop_slows_its_fastest_mode(testbed: FlexibleJointRobot, locked: list[float]) -> None:
    fitter = fitter_for(testbed, locked, FitConfig(None))
    fast = fitter.evaluate([4.0, 4.0], [1.0, 1.0])
    assert not fast.stable
    slowed = fitter.slow_unstable(fast)
    assert slowed is not None
    nxt, j = slowed
    assert j == int(np.argmax(locked)) and nxt.speed_factors[j] == 4.0 * SLOWDOWN
    assert nxt.speed_factors[1 - j] == 4.0 and nxt.damping_ratios == fast.damping_ratios
    at_floor = fitter.evaluate([0.2, 0.2], [1.0, 1.0])
    assert fitter.slow_unstable(at_floor) is None
    # without the move an unstable loop ends the fit, not met
    refused = fitter_for(testbed, locked, FitConfig(None, moves=(Move.SOFTEN, Move.SLOW))).fit([4.0, 4.0], [1.0, 1.0])
    assert not refused.met and refused.speed_factors == (4.0, 4.0) and refused.rate_limited == ()
    fit = fitter.fit([4.0, 4.0], [1.0, 1.0])
    assert fit.met and fit.rate_limited and set(fit.rate_limited) <= set(fit.slowed)


def test_finish_names_what_changed(fitter: BudgetFitter, rule: Setting) -> None:
    end = fitter.evaluate([1.0, 0.85], [0.72, 1.0])
    out = fitter.finish(rule, end, True, {2})
    assert out.slowed == (2,) and out.softened == (1,) and out.rate_limited == (2,) and out.met
    assert out.speed_factors == (1.0, 0.85) and out.damping_ratios == (0.72, 1.0)
    assert out.start_damping_ratios == (1.0, 1.0) and out.start_noise is rule.noise and out.noise is end.noise
    assert out.base_hz == tuple(fitter.locked_hz) and out.rate_hz == fitter.config.rate_hz


def test_the_fit_ends_within_the_budget_and_is_what_it_records(
    fitter: BudgetFitter, testbed: FlexibleJointRobot
) -> None:
    fit = fitter.fit([1.0, 1.0], [1.0, 1.0])
    assert fit.met and fit.softened == (1,) and fit.slowed == ()
    again = fitter.evaluate(fit.speed_factors, fit.damping_ratios)
    assert again.noise is not None and fit.noise is not None and fitter.within(again)
    np.testing.assert_array_equal(again.noise.rms_Nm, fit.noise.rms_Nm)  # type: ignore[arg-type]
    split = fitter.with_sources(fit)
    assert split.noise is not None and split.noise.from_torque_sensors_Nm is not None
    np.testing.assert_allclose(split.noise.rms_Nm, fit.noise.rms_Nm, rtol=1e-6)  # type: ignore[arg-type]
    # with only the slowing move, the fit slows and the damping stays
    slow = fitter_for(testbed, fitter.locked_hz, FitConfig(0.05, moves=(Move.SLOW,)))
    slowed = slow.fit([1.0, 1.0], [1.0, 1.0])
    assert slowed.softened == () and slowed.damping_ratios == (1.0, 1.0) and slowed.slowed


def test_the_configuration_is_frozen() -> None:
    config = FitConfig(0.05)
    assert config.moves == tuple(Move) and config.speed_factor_floor == 0.2
    assert config.damping_ratio_floor == DAMPING_RATIO_FLOOR
    with pytest.raises(dataclasses.FrozenInstanceError):
        config.budget = 0.1  # type: ignore[misc]


def test_the_default_rule_records_damping_ratios(testbed: FlexibleJointRobot) -> None:
    fit = budget_design(testbed)
    assert fit.gains is not None
    d = fit.gains.design
    assert "damping" not in d and d["damping_ratio"] == list(fit.damping_ratios)
    assert d["bandwidth_hz"] == [v * m.locked_hz for v, m in zip(fit.speed_factors, fj.design_mimo(testbed).modes,
                                                                 strict=True)]  # fmt: skip
    assert d["fitted_modes"] == [1] and d["command_budget"] == 0.05 and d["command_budget_met"] is True
