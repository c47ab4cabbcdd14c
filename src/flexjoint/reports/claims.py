"""The paper's experimental claims (Sec. V, Figs. 5-6 of [LeTien2007]), checked on one comparison.

With the MIMO controller, compared with the SISO baseline on the coupled joints 4-5:

1. the torque of joint 5 has less noise: ``rms_torque_ripple_Nm`` of j5, MIMO below SISO;
2. the torque of joint 4 responds faster: ``torque_response_s`` of j4, MIMO below SISO;
3. the position error of joint 4 is considerably lower: ``rms_error_rad`` of j4, MIMO
   below SISO (the paper says "considerably"; the check is "lower", and the relative
   difference is given so that a reader can judge "considerably").

Every number is taken from the comparison's metrics (:mod:`.metrics`), never from a table.
The paper's joints are the test-bed's pair: on a robot with joints named ``j4`` and
``j5`` those, otherwise the first two joints of the first coupled group (joint 4's role
to the first, joint 5's to the second). A robot without a group of two or more joints
has no claims to check.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ..model.robot import FlexibleJointRobot

__all__ = ["CLAIMS", "Claim", "check_claims", "paper_joints"]

#: (what the paper says, the role of the joint (4 or 5), the metric, its unit).
CLAIMS: tuple[tuple[str, int, str, str], ...] = (
    ("the torque of joint 5 has less noise", 5, "rms_torque_ripple_Nm", "N m"),
    ("the torque of joint 4 responds faster", 4, "torque_response_s", "s"),
    ("the position error of joint 4 is considerably lower", 4, "rms_error_rad", "rad"),
)


@dataclass(frozen=True)
class Claim:
    """One claim in one run: the two numbers it compares and whether it holds.

    Attributes
    ----------
    claim : str
        What the paper says.
    joint : str
        The joint of this robot in that role.
    metric, unit : str
        The metric compared (:data:`~flexjoint.reports.metrics.METRICS`) and its unit.
    siso, mimo : float or None
        Its values for the two controllers (``None`` when the metric is undefined in the run).
    holds : bool or None
        ``mimo < siso`` (``None`` when a value is missing).
    relative : float or None
        ``(siso - mimo) / siso``: how much lower MIMO is (negative when higher).
    """

    claim: str
    joint: str
    metric: str
    unit: str
    siso: float | None
    mimo: float | None
    holds: bool | None
    relative: float | None

    def to_dict(self) -> dict[str, Any]:
        """JSON content, one key per attribute."""
        return dict(self.__dict__)

    def sentence(self) -> str:
        """The claim and its verdict in one line, with the numbers."""
        if self.holds is None:
            return f"{self.claim} ({self.joint}, {self.metric}): not measurable in this run"
        verdict = "holds" if self.holds else "does NOT hold"
        return (
            f"{self.claim} ({self.joint}, {self.metric}): {verdict}; MIMO {self.mimo:.4g} vs SISO {self.siso:.4g} "
            f"{self.unit} ({100 * (self.relative or 0.0):+.1f} %)"
        )


def paper_joints(robot: FlexibleJointRobot) -> tuple[str, str] | None:
    """The joints in the roles of the paper's joints 4 and 5 (module doc), or ``None``."""
    if "j4" in robot.joints and "j5" in robot.joints:
        return "j4", "j5"
    for g in robot.groups:
        if g.size >= 2:
            return g.joints[0], g.joints[1]
    return None


def check_claims(robot: FlexibleJointRobot, siso: list[dict[str, Any]], mimo: list[dict[str, Any]]) -> list[Claim]:
    """The three claims on per-joint metrics of the SISO and the MIMO run (rows of :func:`metrics`)."""
    roles = paper_joints(robot)
    if roles is None:
        return []
    by_joint = {"SISO": {r["joint"]: r for r in siso}, "MIMO": {r["joint"]: r for r in mimo}}
    out = []
    for text, role, metric, unit in CLAIMS:
        joint = roles[0] if role == 4 else roles[1]
        s, m = by_joint["SISO"][joint][metric], by_joint["MIMO"][joint][metric]
        known = s is not None and m is not None
        holds = bool(m < s) if known else None
        rel = float((s - m) / s) if known and s != 0 else None
        out.append(Claim(text, joint, metric, unit, s, m, holds, rel))
    return out
