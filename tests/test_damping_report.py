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


def test_constant_inertia_is_looked_at_q_d_only(testbed: FlexibleJointRobot) -> None:
    gains = fj.design_mimo(testbed)
    (d,) = least_damped(testbed, gains)
    ev = fj.closed_loop_eigenvalues(testbed, gains)
    zeta = -ev.real / np.abs(ev)
    assert d.where == "q_d" and d.damping_ratio == pytest.approx(zeta.min())
    assert d.frequency_hz == pytest.approx(abs(d.eigenvalue) / (2 * np.pi))
    assert not d.poorly_damped and "damping ratio 0.946" in d.sentence()


def test_the_arm_at_each_worst_case() -> None:
    """medical-7dof: the per-group design leaves modes below 0.3 at two groups' worst cases (measured 0.23, 0.17)."""
    arm = fj.load_model("medical-7dof")
    gains = fj.design_mimo(arm)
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
    assert main(["design", "medical-7dof"]) == 0
    out = capsys.readouterr().out
    assert out.count("least-damped mode at ") == 5
    assert "warning: a mode at 9.29 Hz is damped only 0.17 at the worst case of group [j6, j7]" in out
    assert "does not see the inertial coupling between groups" in out
    assert main(["design", "testbed-45", "--json"]) == 0
    (d,) = json.loads(capsys.readouterr().out)["least_damped"]
    assert d["where"] == "q_d" and d["poorly_damped"] is False
