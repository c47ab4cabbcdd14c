"""The controller as self-contained C99 for the robot's real-time computer.

:func:`export_c` writes ``fj_controller.h`` and ``fj_controller.c``: the control law of
:class:`~flexjoint.runtime.StateFeedbackController` (eq. 33, 22 and 19 folded into one
``(n, 4n)`` gain ``G`` and an offset ``u0(q_d)``), the gravity of eq. 39 for the robot
(:meth:`~flexjoint.model.rigid.RigidBody.gravity_c_code`), the clip at the motors' torque limits, the tracking law's
reference state and the friction observer of the simulator. Every number is a
``static const`` table written with the shortest decimal that reads back to the same
double, so the C computes with exactly the matrices flexjoint certified and simulated.
No allocation, no mutable global, no I/O; C99 and ``<math.h>`` only.

The law, per control period (link coordinates unless said)::

    fj_set_reference:       [theta_d; u0] = R [q_d; g(q_d)]                 (eq. 39, 33, 22, 19)
    fj_set_reference_state: u0 = S [theta_d; dtheta_d; ddtheta_d; tau_d; dtau_d]   (tracking)
    fj_motor_command:       u_m = clip(G [theta_m; dtheta_m; tau; dtau] + u0)      (motor coordinates)
    fj_observer_command:    r = L (J_m dtheta_m - p_0 - integral),  u_m = clip(G y + u0 - r),
                            integral += (u_m - T^T (tau + D K^-1 dtau) + r) dt

with ``R = [[I, K^-1], [T^T A K_P, T^T A (K_P K^-1 + (K + K_T) K^-1)]]`` and ``A = J (lambda_J K)^-1``
for the gains' controller model, as in :mod:`flexjoint.runtime.controller`.

The fixed C is packaged text, ``templates/fj_controller.h`` and ``templates/fj_controller.c``
(with the clip, ``fj_clip_limited.c`` or ``fj_clip_unlimited.c``), filled in with
:class:`string.Template`: only what depends on the robot and the gains is generated (``$tables``,
``$gravity_source``, the ``#define`` values and the comments that say what the code was made from).

A third file, ``fj_controller.json``, records what the code was made from (the model's
name and fingerprint, the gains, the rate and the observer bandwidth); the
software-in-the-loop simulation (:mod:`.compiled`) reads it.

With ``collision=`` the files also hold the link-side collision observer (``fj_collision_update``,
:mod:`.collision`) and the manifest its gain, cutoff and thresholds; without, nothing of it.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from string import Template
from typing import Any

import numpy as np

from .._checks import FloatArray
from .._output import check_output, json_text, output_folder
from .._version import __version__
from ..design.cartesian_impedance import CartesianImpedanceGains
from ..design.gains import Gains
from ..design.impedance import ImpedanceGains
from ..errors import ValidationError
from ..model.robot import FlexibleJointRobot
from ..runtime.collision import CollisionDetection
from ..runtime.controller import StateFeedbackController
from .collision import collision_code
from .feedforward import feedforward_code
from .impedance import ExportedImpedance, export_impedance_c
from .tables import c_number, c_table, check_rates, comment_safe, template

__all__ = ["HEADER", "MANIFEST", "SOURCE", "ExportedController", "export_c", "gains_hash"]

HEADER = "fj_controller.h"
SOURCE = "fj_controller.c"
MANIFEST = "fj_controller.json"
# the clip at the motors' torque limits, or none for a model without limits (FJ_TORQUE_LIMITED 0)
_CLIP = {True: "fj_clip_limited.c", False: "fj_clip_unlimited.c"}


@dataclass(frozen=True)
class ExportedController:
    """What :func:`export_c` wrote.

    Attributes
    ----------
    directory, header, source, manifest : pathlib.Path
        The folder and its three files.
    n : int
        ``FJ_N``, the number of joints (and motors).
    model_fingerprint, gains_sha256 : str
        What the code was made from (also in its comments and macros).
    """

    directory: Path
    header: Path
    source: Path
    manifest: Path
    n: int
    model_fingerprint: str
    gains_sha256: str


def gains_hash(gains: Gains) -> str:
    """SHA-256 [hex] of the gains' JSON content with sorted keys: the same gains give the same hash."""
    return hashlib.sha256(json.dumps(gains.to_dict(), sort_keys=True).encode()).hexdigest()


_c, _table, _comment_safe, _read = c_number, c_table, comment_safe, template


def export_c(
    robot: FlexibleJointRobot,
    gains: Gains | ImpedanceGains | CartesianImpedanceGains,
    directory: str | Path,
    *,
    rate_hz: float = 3000.0,
    observer_bandwidth_hz: float = 20.0,
    gains_name: str = "gains",
    collision: CollisionDetection | None = None,
    feedforward: bool = False,
) -> ExportedController | ExportedImpedance:
    """Write the controller for ``robot`` with ``gains`` as C99 into ``directory`` (module doc); an impedance
    controller is written by :func:`~flexjoint.export.impedance.export_impedance_c` (``fj_impedance.h``,
    ``fj_impedance.c``, ``fj_impedance.json``, docs/export-c.md).

    Parameters
    ----------
    robot, gains
        The robot (``T``, the torque limits, gravity) and the gains (with their controller model), or a joint or
        Cartesian impedance controller (:class:`~flexjoint.design.impedance.ImpedanceGains`,
        :class:`~flexjoint.design.cartesian_impedance.CartesianImpedanceGains`).
    directory
        Folder to write into; created when missing; the three files are overwritten.
    rate_hz
        Control rate [Hz]: the friction observer integrates over ``1 / rate_hz``.
    observer_bandwidth_hz
        Bandwidth ``L / (2 pi)`` of the friction observer [Hz].
    gains_name
        What the gains are called in the comments (their file name).
    collision
        Add the link-side collision observer with this gain, cutoff and thresholds (``fj_collision_update``,
        :mod:`.collision`, docs/export-c.md); ``None`` (the default) for none: then nothing of it is written.
    feedforward
        Add the feed-forward of the elastic joints from the reference and its derivatives, sample by sample
        (``fj_feedforward_start``, ``fj_feedforward_step``, :mod:`.feedforward`); state-feedback gains only.

    Raises
    ------
    ValidationError
        For gains of another size, a rate or bandwidth that is not positive, or a rigid body
        without a C generator.
    """
    if not isinstance(gains, Gains):
        if feedforward:
            raise ValidationError("feedforward", "state-feedback gains (an impedance law has no feed-forward)",
                                  type(gains).__name__)  # fmt: skip
        return export_impedance_c(robot, gains, directory, rate_hz=rate_hz, observer_bandwidth_hz=observer_bandwidth_hz,
                                  name=gains_name, collision=collision)  # fmt: skip
    n = robot.n
    if gains.n != n:
        raise ValidationError("gains", f"gains for {n} joints", f"gains for {gains.n} joints")
    check_rates(rate_hz, observer_bandwidth_hz)
    ctrl = StateFeedbackController(robot, gains, q_d=np.zeros(n))
    grav = robot.rigid_body.gravity_c_code()
    if grav is None:
        raise ValidationError(
            "robot.rigid_body", "a rigid body with a C gravity generator (a constant-inertia or a URDF model, or "
            "one that implements RigidBody.gravity_c_code)", f"a {type(robot.rigid_body).__name__}",
        )  # fmt: skip
    K_c, D_c, J_c = gains.controller_model(robot.K, robot.D, robot.J)
    Ki = np.linalg.inv(K_c)
    eye = np.eye(n)
    TtA = ctrl._TtA
    S = TtA @ np.hstack([gains.K_P, gains.K_D, gains.lambda_J * K_c, gains.K_T @ Ki + eye, (gains.K_S + D_c) @ Ki])
    reference = {
        "fj_K_inv": (Ki, "rad/(N m): K^-1 of eq. 39"),
        "fj_T_inv": (robot.transmission.T_inv, "-: link to motor coordinates"),
        "fj_T_inv_K_inv": (ctrl._T_inv_Kc_inv, "rad/(N m): T^-1 K^-1"),
        "fj_T": (robot.T, "-: theta = T theta_m (eq. 18); u_m = T^T u (eq. 19)"),
        "fj_J": (J_c, "kg m^2: J of eq. 22, link coordinates"),
        "fj_D_K_inv": (D_c @ Ki, "s: D K^-1"),
    }
    joint_torque_model = np.hstack([robot.T.T, robot.T.T @ robot.D @ np.linalg.inv(robot.K)])
    limit = robot.motors.torque_limit
    dt = 1.0 / float(rate_hz)
    L = 2.0 * np.pi * float(observer_bandwidth_hz)
    fp = robot.fingerprint
    gh = gains_hash(gains)
    made = (
        f"Made by flexjoint {__version__} from model {robot.name!r} (fingerprint {fp}) and gains "
        f"{gains_name!r} ({gains.method}, sha256 {gh})."
    )
    joints = ", ".join(f"{i}: {j}" for i, j in enumerate(robot.joints))
    motors = ", ".join(f"{i}: m{i + 1}" for i in range(n))
    out = check_output(directory, "directory", "folder")
    observer = None if collision is None else collision_code(robot, collision, rate_hz, made)
    ff = feedforward_code(robot, gains, rate_hz, made) if feedforward else None
    extra_header = ("" if ff is None else ff.header) + ("" if observer is None else observer.header)
    header = _header(n, _comment_safe(made), _comment_safe(joints), _comment_safe(motors), fp, gh, rate_hz,
                     observer_bandwidth_hz, limit is not None, extra_header)  # fmt: skip
    tables = _tables(ctrl.G, ctrl._R[n:], S, reference, limit, np.asarray(robot.motors.inertia, dtype=float),
                     joint_torque_model, L, dt)  # fmt: skip
    source = _source(_comment_safe(made), _comment_safe(grav.origin), grav.source, tables, limit is not None,
                     ("" if ff is None else ff.source) + ("" if observer is None else observer.source))  # fmt: skip
    manifest: dict[str, Any] = {
        "flexjoint_version": __version__,
        "model": {"name": robot.name, "fingerprint": fp},
        "joints": list(robot.joints),
        "gains_name": gains_name,
        "gains_sha256": gh,
        "gains": gains.to_dict(),
        "rate_hz": float(rate_hz),
        "observer_bandwidth_hz": float(observer_bandwidth_hz),
        "torque_limit_Nm": None if limit is None else [float(v) for v in limit],
        "gravity": grav.origin,
        "files": [HEADER, SOURCE],
    }
    if observer is not None:
        manifest["collision"] = observer.manifest
    if ff is not None:
        manifest["feedforward"] = ff.manifest
    with output_folder(out, "directory") as tmp:  # the three files appear together, or none
        (tmp / HEADER).write_text(header, encoding="utf-8")
        (tmp / SOURCE).write_text(source, encoding="utf-8")
        (tmp / MANIFEST).write_text(json_text(manifest, "manifest"), encoding="utf-8")
    return ExportedController(out, out / HEADER, out / SOURCE, out / MANIFEST, n, fp, gh)


def _header(
    n: int, made: str, joints: str, motors: str, fp: str, gh: str, rate_hz: float, bw: float, limited: bool,
    collision: str,
) -> str:  # fmt: skip
    return Template(_read(HEADER)).substitute(
        made=made, joints=joints, motors=motors, n=n, rate_hz=_c(rate_hz), observer_bandwidth_hz=_c(bw),
        torque_limited=1 if limited else 0, model_fingerprint=fp, gains_sha256=gh, collision_header=collision,
    )  # fmt: skip


def _tables(
    G: FloatArray, R_u: FloatArray, S: FloatArray, reference: dict[str, tuple[FloatArray, str]],
    limit: FloatArray | None, J_m: FloatArray, JTM: FloatArray, L: float, dt: float,
) -> str:  # fmt: skip
    """The ``static const`` tables of the source, each with its unit, in the order the template reads them."""
    return "".join(
        [
            "/* u_m = G [theta_m; dtheta_m; tau; dtau] + u0: eq. 33, 22 and 19 in one gain */\n",
            _table("fj_G", G, "N m/rad, N m s/rad, -, s"),
            "/* u0 = R_u [q_d; g(q_d)]: the offset of eq. 33 for q_d */\n",
            _table("fj_R_u", R_u, "N m/rad, -"),
            *(_table(name, A, unit) for name, (A, unit) in reference.items()),
            "/* u0 = S [theta_d; dtheta_d; ddtheta_d; tau_d; dtau_d]: the tracking law */\n",
            _table("fj_S", S, "N m/rad, N m s/rad, N m s^2/rad, -, s"),
            _table("fj_torque_limit", limit, "N m, per motor") if limit is not None else "",
            "/* the friction observer: motor inertias, [tau; dtau] -> T^T (tau + D K^-1 dtau), L, dt */\n",
            _table("fj_motor_inertia", J_m, "kg m^2"),
            _table("fj_joint_torque_model", JTM, "-, s"),
            f"static const double fj_observer_gain = {_c(L)};  /* L = 2 pi bandwidth [1/s] */\n",
            f"static const double fj_period = {_c(dt)};  /* [s] */\n",
        ]
    )


def _source(made: str, gravity_origin: str, gravity_source: str, tables: str, limited: bool, collision: str) -> str:
    return Template(_read(SOURCE)).substitute(
        made=made, tables=tables, gravity_origin=gravity_origin, gravity_source=gravity_source,
        clip=_read(_CLIP[limited]), collision_source=collision,
    )
