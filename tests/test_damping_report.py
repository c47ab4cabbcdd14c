"""The least-damped modes of the linearised loop where the design and the certificate look."""

from __future__ import annotations

import json

import numpy as np
import pytest

import flexjoint as fj
from flexjoint.cli import main
from flexjoint.model import FlexibleJointRobot
from flexjoint.stability import least_damped
from flexjoint.stability.linear import DAMPING_WARNING


def test_constant_inertia_is_looked_at_q_d_only(testbed: FlexibleJointRobot, testbed_mimo: fj.Gains) -> None:
    gains = testbed_mimo
    (d,) = least_damped(testbed, gains)
    ev = fj.closed_loop_eigenvalues(testbed, gains)
    zeta = -ev.real / np.abs(ev)
    assert d.where == "q_d" and d.damping_ratio == pytest.approx(zeta.min())
    assert d.frequency_hz == pytest.approx(abs(d.eigenvalue) / (2 * np.pi))
    assert not d.poorly_damped and "damping ratio 0.946" in d.sentence()


def test_the_arm_at_each_worst_case(arm: FlexibleJointRobot, arm_mimo: fj.Gains) -> None:
    """medical-7dof: the per-group design leaves modes below 0.3 at two groups' worst cases (measured 0.23, 0.17)."""
    gains = arm_mimo
    found = least_damped(arm, gains)
    assert [d.where for d in found] == ["q_d"] + [
        f"the worst case of group [{', '.join(g.joints)}]" for g in arm.groups
    ]
    for d, wc in zip(found[1:], arm.worst_case, strict=True):
        np.testing.assert_array_equal(d.q, wc.q)
        ev = fj.closed_loop_eigenvalues(arm, gains, wc.q)
        assert d.damping_ratio == pytest.approx(float(np.min(-ev.real / np.abs(ev))))
    poor = [d for d in found if d.poorly_damped]
    assert len(poor) == 2 and all(d.damping_ratio < DAMPING_WARNING for d in poor)


def test_design_prints_and_warns(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["design", "medical-7dof", "--scenario", "none"]) == 0
    out = capsys.readouterr().out
    assert out.count("least-damped mode at ") == 5
    # the default rule (fitted to the command budget) leaves two worst cases below 0.3, and says which and why
    assert "warning: a mode at 10.7 Hz is damped only 0.17 at the worst case of group [j6, j7]" in out
    assert "warning: a mode at 39.4 Hz is damped only 0.23 at the worst case of group [j2, j3]" in out
    assert "does not see the inertial coupling between groups (--coupled" in out
    assert "the command budget lowered the damping or speed of mode(s) 2, 4, 6" in out
    assert main(["design", "testbed-45", "--json"]) == 0
    (d,) = json.loads(capsys.readouterr().out)["least_damped"]
    assert d["where"] == "q_d" and d["poorly_damped"] is False


def test_the_coupled_design_sees_the_inertia_between_groups(arm: FlexibleJointRobot) -> None:
    """design_mimo(coupled=True) at q: one modal problem with the full M(q); at that configuration its
    least-damped mode is better damped than the per-group design's at the same q (measured at the worst
    case of [j2, j3]: 0.23 -> 0.49), and the certificate evaluates its conditions on the whole robot."""
    from flexjoint.design.budget import budget_design
    from flexjoint.stability.certificate import coupled_blocks
    from flexjoint.stability.effective import effective_loop

    q = arm.worst_case[1].q

    def zeta(g: fj.Gains) -> float:
        ev = fj.closed_loop_eigenvalues(arm, g, q)
        return float(np.min(-ev.real / np.abs(ev)))

    per = budget_design(arm, q=q).gains
    whole = budget_design(arm, q=q, coupled=True).gains
    assert whole.design["coupled"] is True and len(whole.groups) == 1 and len(whole.modes) == arm.n
    assert np.max(np.abs(whole.K_P[np.ix_([0], [1, 2])])) > 0  # gains across groups
    assert zeta(per) < 0.3 < 0.45 < zeta(whole)
    assert coupled_blocks(arm, effective_loop(arm, per)) == [g.indices for g in arm.groups]
    assert coupled_blocks(arm, effective_loop(arm, whole)) == [tuple(range(arm.n))]
    cert = fj.certify(arm, whole, q_d=q)
    assert {c.group for c in cert.conditions if c.kind.name == "DAMPING"} == {arm.joints}
