"""The feed-forward of the elastic joints as C99, next to an exported state-feedback controller (:mod:`.c_code`).

With ``feedforward=True`` the export adds what :func:`flexjoint.runtime.feedforward.reference_states` computes,
sample by sample as a planner gives the reference on the real-time computer: the ``fj_feedforward`` struct (plain
data), ``fj_feedforward_start`` and ``fj_feedforward_step`` (templates ``templates/fj_feedforward.h`` and
``templates/fj_feedforward.c``). Per sample of ``(q_d, dq_d, ddq_d, dddq_d)``:

1. ``F`` and ``dF/dt`` by the rigid body's inverse dynamics, generated as C
   (:func:`~flexjoint.model.feedforward_code.feedforward_c_code`: CasADi over adam-robotics' model of the URDF);
2. the joint torque of ``tau + D K^-1 dtau = F``, integrated exactly over each period for ``F`` linear between
   the samples, ``tau[k] = Phi tau[k-1] + G0 F[k-1] + G1 (F[k] - F[k-1]) / dt``, from the consistent start
   ``tau[0] = F[0] - D K^-1 dF[0]`` (the filter is a state in C: ``Phi``, ``G0`` and ``G1`` are the blocks of the
   matrix exponential the Python side computes, for the export's period);
3. ``dtau = (D K^-1)^-1 (F - tau)``, ``ddtau = (D K^-1)^-1 (dF - dtau)``, ``theta_d = q_d + K^-1 tau`` and its
   two derivatives, handed to ``fj_set_reference_state``;
4. unless the struct's ``friction`` is 0, the friction feed-forward
   (:func:`~flexjoint.runtime.feedforward.friction_feedforward`, the robot's friction) added to ``u_ref`` and kept
   in ``u_friction``, which ``fj_observer_command`` leaves out of the command it integrates.

``K``, ``D`` are the gains' controller model, as ``Gains.controller_model`` gives them to the Python side; the
rigid body is the robot's. Without ``feedforward`` nothing of it is written (the files are those of before).
"""

from __future__ import annotations

from dataclasses import dataclass
from string import Template
from typing import Any

import numpy as np

from ..design.gains import Gains
from ..errors import ValidationError
from ..model.feedforward_code import feedforward_c_code
from ..model.robot import FlexibleJointRobot
from ..runtime.feedforward import FRICTION_SMOOTHING_SHARE, damping_filter
from .tables import c_number, c_table, comment_safe, template

__all__ = ["FeedforwardCode", "feedforward_code"]


@dataclass(frozen=True)
class FeedforwardCode:
    """What an export adds for the feed-forward.

    Attributes
    ----------
    header : str
        The declarations, placed before the header's closing ``#endif`` (after ``fj_controller``).
    source : str
        The tables and functions, placed after ``fj_set_reference_state`` and the tables it shares (``fj_K_inv``,
        ``fj_D_K_inv``, ``fj_period``).
    manifest : dict
        The manifest's ``feedforward`` entry: how the inverse dynamics were made and the period [s].
    """

    header: str
    source: str
    manifest: dict[str, Any]


def feedforward_code(robot: FlexibleJointRobot, gains: Gains, rate_hz: float, made: str) -> FeedforwardCode:
    """The feed-forward of ``robot`` with ``gains``' controller model at ``rate_hz`` as C (module doc).

    Parameters
    ----------
    robot
        The robot (its rigid body's inverse dynamics).
    gains
        The gains (their controller model ``K``, ``D``).
    rate_hz
        The control rate [Hz]: the period the filter integrates over (checked by the export).
    made
        What the export was made from (for the comments).

    Raises
    ------
    ValidationError
        Naming ``robot.rigid_body`` for a rigid body without a C generator of its inverse dynamics, or terms that
        differ from the reference's.
    """
    code = feedforward_c_code(robot.rigid_body)
    if code is None:
        raise ValidationError(
            "robot.rigid_body", "a rigid body with a C generator of its inverse dynamics (a constant-inertia or a "
            "URDF model)", f"a {type(robot.rigid_body).__name__}",
        )  # fmt: skip
    K_c, D_c, _ = gains.controller_model(robot.K, robot.D, robot.J)
    dt = 1.0 / float(rate_hz)
    fr = robot.friction
    v_s = FRICTION_SMOOTHING_SHARE * fr.stick_velocity
    Phi, G0, G1, _, Li = damping_filter(np.asarray(K_c, dtype=float), np.asarray(D_c, dtype=float), dt)
    what = "feedforward"
    tables = "".join([
        "/* tau[k] = Phi tau[k-1] + G0 F[k-1] + G1 (F[k] - F[k-1]) / dt: tau + D K^-1 dtau = F over a period */\n",
        c_table("fj_ff_Phi", Phi, "-", what),
        c_table("fj_ff_G0", G0, "-", what),
        c_table("fj_ff_G1", G1, "s", what),
        c_table("fj_ff_L_inv", Li, "1/s: (D K^-1)^-1", what),
        "/* the friction feed-forward (runtime.feedforward.friction_feedforward): the model's eq. 14 slip branch */\n",
        c_table("fj_ff_coulomb", fr.coulomb, "N m: f_c", what),
        c_table("fj_ff_viscous", fr.viscous, "N m s/rad: f_v", what),
        c_table("fj_ff_load", fr.load, "-: mu", what),
        f"static const double fj_ff_smoothing = {c_number(v_s, what)};  /* v_s [rad/s]: tanh(dtheta_m / v_s) */\n",
    ])  # fmt: skip
    made_here = comment_safe(f"The joint-damping filter over {dt:g} s ({rate_hz:g} Hz); {code.origin}.")
    header = Template(template("fj_feedforward.h")).substitute(feedforward_made=made_here)
    source = Template(template("fj_feedforward.c")).substitute(
        feedforward_made=comment_safe(made), feedforward_tables=tables,
        inverse_dynamics_origin=comment_safe(code.origin), inverse_dynamics_source=code.source,
    )  # fmt: skip
    return FeedforwardCode(header + "\n", source, {"inverse_dynamics": code.origin, "period_s": dt})
