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

A third file, ``fj_controller.json``, records what the code was made from (the model's
name and fingerprint, the gains, the rate and the observer bandwidth); the
software-in-the-loop simulation (:mod:`.compiled`) reads it.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .._ccode import c_double
from .._checks import FloatArray
from .._output import check_output, json_text, output_folder
from .._version import __version__
from ..design.gains import Gains
from ..errors import ValidationError
from ..model.robot import FlexibleJointRobot
from ..runtime.controller import StateFeedbackController

__all__ = ["HEADER", "MANIFEST", "SOURCE", "ExportedController", "export_c", "gains_hash"]

HEADER = "fj_controller.h"
SOURCE = "fj_controller.c"
MANIFEST = "fj_controller.json"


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


def _c(x: float) -> str:
    if not np.isfinite(x):
        raise ValidationError("gains", "finite matrices", repr(float(x)))
    return c_double(x)


def _table(name: str, A: FloatArray, unit: str) -> str:
    A = np.asarray(A, dtype=float)
    if A.ndim == 1:
        body = ", ".join(_c(v) for v in A)
        return f"/* [{unit}] */\nstatic const double {name}[{A.shape[0]}] = {{{body}}};\n"
    rows = ",\n".join("    {" + ", ".join(_c(v) for v in row) + "}" for row in A)
    return f"/* [{unit}] */\nstatic const double {name}[{A.shape[0]}][{A.shape[1]}] = {{\n{rows}\n}};\n"


def _comment_safe(text: str) -> str:
    return text.replace("*/", "* /")


def export_c(
    robot: FlexibleJointRobot,
    gains: Gains,
    directory: str | Path,
    *,
    rate_hz: float = 3000.0,
    observer_bandwidth_hz: float = 20.0,
    gains_name: str = "gains",
) -> ExportedController:
    """Write the controller for ``robot`` with ``gains`` as C99 into ``directory`` (module doc).

    Parameters
    ----------
    robot, gains
        The robot (``T``, the torque limits, gravity) and the gains (with their controller model).
    directory
        Folder to write into; created when missing; the three files are overwritten.
    rate_hz
        Control rate [Hz]: the friction observer integrates over ``1 / rate_hz``.
    observer_bandwidth_hz
        Bandwidth ``L / (2 pi)`` of the friction observer [Hz].
    gains_name
        What the gains are called in the comments (their file name).

    Raises
    ------
    ValidationError
        For gains of another size, a rate or bandwidth that is not positive, or a rigid body
        without a C generator.
    """
    n = robot.n
    if gains.n != n:
        raise ValidationError("gains", f"gains for {n} joints", f"gains for {gains.n} joints")
    for name, value in (("rate_hz", rate_hz), ("observer_bandwidth_hz", observer_bandwidth_hz)):
        if not (np.isfinite(value) and value > 0.0):
            raise ValidationError(name, "a positive frequency [Hz]", repr(value))
    if rate_hz > 1e6:
        raise ValidationError("rate_hz", "a control rate up to 1e+06 Hz", repr(rate_hz))
    if observer_bandwidth_hz >= rate_hz / 2.0:
        raise ValidationError("observer_bandwidth_hz", f"a bandwidth below half the control rate ({rate_hz / 2:g} Hz: "
                              "the sampled observer is unstable beyond)", repr(observer_bandwidth_hz))  # fmt: skip
    ctrl = StateFeedbackController(robot, gains, q_d=np.zeros(n))
    grav = robot.rigid_body.gravity_c_code()
    if grav is None:
        raise ValidationError(
            "robot.rigid_body", "a rigid body with a C gravity generator (a constant-inertia or a URDF model, or "
            "one that implements RigidBody.gravity_c_code)", f"a {type(robot.rigid_body).__name__}",
        )  # fmt: skip
    K_c, D_c, _ = gains.controller_model(robot.K, robot.D, robot.J)
    Ki = np.linalg.inv(K_c)
    eye = np.eye(n)
    TtA = ctrl._TtA
    S = TtA @ np.hstack([gains.K_P, gains.K_D, gains.lambda_J * K_c, gains.K_T @ Ki + eye, (gains.K_S + D_c) @ Ki])
    _, _, J_c = gains.controller_model(robot.K, robot.D, robot.J)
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
    header = _header(n, _comment_safe(made), _comment_safe(joints), _comment_safe(motors), fp, gh, rate_hz,
                     observer_bandwidth_hz, limit is not None)  # fmt: skip
    source = _source(
        n, _comment_safe(made), _comment_safe(grav.origin), grav.source, ctrl.G, ctrl._R[n:], S, reference, limit,
        np.asarray(robot.motors.inertia, dtype=float), joint_torque_model, L, dt,
    )  # fmt: skip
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
    with output_folder(out, "directory") as tmp:  # the three files appear together, or none
        (tmp / HEADER).write_text(header, encoding="utf-8")
        (tmp / SOURCE).write_text(source, encoding="utf-8")
        (tmp / MANIFEST).write_text(json_text(manifest, "manifest"), encoding="utf-8")
    return ExportedController(out, out / HEADER, out / SOURCE, out / MANIFEST, n, fp, gh)


def _header(
    n: int, made: str, joints: str, motors: str, fp: str, gh: str, rate_hz: float, bw: float, limited: bool
) -> str:
    return f"""/* fj_controller.h: the MIMO state-feedback controller of Le Tien, Albu-Schaeffer and
 * Hirzinger (ICRA 2007) for one robot, as C99.
 * {made}
 *
 * Units: SI. Link coordinates for q_d, theta_d, tau, dtau (joints {joints});
 * motor coordinates for theta_m, dtheta_m, u_m (motors {motors}).
 * Per period: read the sensors; fj_set_reference (or fj_set_reference_state) when the reference
 * moves; then fj_observer_command (friction observer) or fj_motor_command; send u_m.
 * Every function returns FJ_OK (0), or FJ_ERROR_NONFINITE when an input is not finite: then
 * the reference functions leave the controller unchanged and the command functions write zeros.
 */
#ifndef FJ_CONTROLLER_H
#define FJ_CONTROLLER_H

#define FJ_N {n}
#define FJ_OK 0
#define FJ_ERROR_NONFINITE 1
/* the control rate the friction observer integrates at [Hz], and its bandwidth [Hz] */
#define FJ_RATE_HZ {_c(rate_hz)}
#define FJ_OBSERVER_BANDWIDTH_HZ {_c(bw)}
/* 1 when u_m is clipped at the motors' torque limits */
#define FJ_TORQUE_LIMITED {1 if limited else 0}
#define FJ_MODEL_FINGERPRINT "{fp}"
#define FJ_GAINS_SHA256 "{gh}"

typedef struct {{
    double q_d[FJ_N];      /* desired link position [rad] */
    double theta_d[FJ_N];  /* desired motor position in link coordinates, eq. 39 [rad] */
    double u0[FJ_N];       /* command offset for q_d [N m], motor coordinates */
    /* the reference in the error form u_m = u_ref + G (y - y_ref), motor coordinates:
     * theta_m on the reference = theta_m_q + theta_m_g [rad], dtheta_m_ref [rad/s],
     * tau_ref [N m], dtau_ref [N m/s] (link coordinates) and u_ref = G y_ref + u0 [N m] */
    double theta_m_q[FJ_N];
    double theta_m_g[FJ_N];
    double dtheta_m_ref[FJ_N];
    double tau_ref[FJ_N];
    double dtau_ref[FJ_N];
    double u_ref[FJ_N];
}} fj_controller;

/* The friction observer's memory: r follows minus the motor friction [N m], motor coordinates. */
typedef struct {{
    double p0[FJ_N];        /* J_m dtheta_m at the first call [N m s] */
    double integral[FJ_N];  /* integral of (u_m - T^T (tau + D K^-1 dtau) + r) dt [N m s] */
    double r[FJ_N];         /* the observer output of the last call [N m] */
    int started;            /* 0 until the first call */
}} fj_observer;

void fj_init(fj_controller *c);  /* q_d = 0 */
int fj_set_reference(fj_controller *c, const double q_d[FJ_N]);
/* Tracking: the reference state of this period [rad], [rad], [rad/s], [rad/s^2], [N m], [N m/s]
 * (link coordinates), from the trajectory's inverse dynamics (flexjoint.runtime.feedforward). */
int fj_set_reference_state(fj_controller *c, const double q_d[FJ_N], const double theta_d[FJ_N],
                           const double dtheta_d[FJ_N], const double ddtheta_d[FJ_N],
                           const double tau_d[FJ_N], const double dtau_d[FJ_N]);
int fj_motor_command(const fj_controller *c, const double theta_m[FJ_N], const double dtheta_m[FJ_N],
                     const double tau[FJ_N], const double dtau[FJ_N], double u_m[FJ_N]);
void fj_observer_init(fj_observer *o);
/* fj_motor_command with the friction compensation -r, clipped; advances the observer by one period. */
int fj_observer_command(fj_observer *o, const fj_controller *c, const double theta_m[FJ_N],
                        const double dtheta_m[FJ_N], const double tau[FJ_N], const double dtau[FJ_N],
                        double u_m[FJ_N]);
/* g(q) [N m] of the model (link coordinates), as used by fj_set_reference. */
void fj_gravity_torque(const double q[FJ_N], double g[FJ_N]);

#endif /* FJ_CONTROLLER_H */
"""


def _source(
    n: int, made: str, gravity_origin: str, gravity_source: str, G: FloatArray, R_u: FloatArray, S: FloatArray,
    reference: dict[str, tuple[FloatArray, str]], limit: FloatArray | None, J_m: FloatArray, JTM: FloatArray,
    L: float, dt: float,
) -> str:  # fmt: skip
    clip = (
        "static void fj_clip(double u_m[FJ_N])\n{\n    int i;\n    for (i = 0; i < FJ_N; ++i) {\n"
        "        if (u_m[i] > fj_torque_limit[i]) {\n            u_m[i] = fj_torque_limit[i];\n"
        "        } else if (u_m[i] < -fj_torque_limit[i]) {\n            u_m[i] = -fj_torque_limit[i];\n"
        "        }\n    }\n}\n"
        if limit is not None
        else "static void fj_clip(double u_m[FJ_N])\n{\n    (void)u_m;  /* the model has no torque limits */\n}\n"
    )
    tables = "".join(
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
    return f"""/* fj_controller.c: see fj_controller.h.
 * {made}
 */
#include <math.h>
#include "fj_controller.h"

{tables}
/* {gravity_origin} */
{gravity_source}
static int fj_finite(const double *x, int count)
{{
    int i;
    for (i = 0; i < count; ++i) {{
        if (!isfinite(x[i])) {{
            return 0;
        }}
    }}
    return 1;
}}

{clip}
static void fj_zero(double u_m[FJ_N])
{{
    int i;
    for (i = 0; i < FJ_N; ++i) {{
        u_m[i] = 0.0;
    }}
}}

/* s = A x, summed from the first column (the order flexjoint's Python controller uses) */
static void fj_product(int rows, int cols, const double *A, const double *x, double *s)
{{
    int i, j;
    for (i = 0; i < rows; ++i) {{
        double acc = 0.0;
        for (j = 0; j < cols; ++j) {{
            acc += A[i * cols + j] * x[j];
        }}
        s[i] = acc;
    }}
}}

/* u_m = u_ref + G (y - y_ref): G y + u0 in its well-conditioned error form */
static void fj_law(const fj_controller *c, const double theta_m[FJ_N], const double dtheta_m[FJ_N],
                   const double tau[FJ_N], const double dtau[FJ_N], double u_m[FJ_N])
{{
    double e[4 * FJ_N];
    int i, j;
    for (j = 0; j < FJ_N; ++j) {{
        e[j] = (theta_m[j] - c->theta_m_q[j]) - c->theta_m_g[j];
        e[FJ_N + j] = dtheta_m[j] - c->dtheta_m_ref[j];
        e[2 * FJ_N + j] = tau[j] - c->tau_ref[j];
        e[3 * FJ_N + j] = dtau[j] - c->dtau_ref[j];
    }}
    for (i = 0; i < FJ_N; ++i) {{
        double s = 0.0;
        for (j = 0; j < 4 * FJ_N; ++j) {{
            s += fj_G[i][j] * e[j];
        }}
        u_m[i] = s + c->u_ref[i];
    }}
}}

static int fj_inputs_finite(const double theta_m[FJ_N], const double dtheta_m[FJ_N], const double tau[FJ_N],
                            const double dtau[FJ_N])
{{
    return fj_finite(theta_m, FJ_N) && fj_finite(dtheta_m, FJ_N) && fj_finite(tau, FJ_N) && fj_finite(dtau, FJ_N);
}}

void fj_gravity_torque(const double q[FJ_N], double g[FJ_N])
{{
    fj_gravity(q, g);
}}

void fj_init(fj_controller *c)
{{
    double zero[FJ_N];
    int i;
    for (i = 0; i < FJ_N; ++i) {{
        zero[i] = 0.0;
    }}
    (void)fj_set_reference(c, zero);
}}

int fj_set_reference(fj_controller *c, const double q_d[FJ_N])
{{
    double x[2 * FJ_N];  /* [q_d; g(q_d)] */
    double u0[FJ_N], corr[FJ_N], th_q[FJ_N], th_g[FJ_N], u_ref[FJ_N];
    int i;
    if (!fj_finite(q_d, FJ_N)) {{
        return FJ_ERROR_NONFINITE;
    }}
    for (i = 0; i < FJ_N; ++i) {{
        x[i] = q_d[i];
    }}
    fj_gravity(q_d, x + FJ_N);
    if (!fj_finite(x + FJ_N, FJ_N)) {{
        return FJ_ERROR_NONFINITE;
    }}
    fj_product(FJ_N, 2 * FJ_N, &fj_R_u[0][0], x, u0);
    fj_product(FJ_N, FJ_N, &fj_K_inv[0][0], x + FJ_N, corr);
    fj_product(FJ_N, FJ_N, &fj_T_inv[0][0], x, th_q);
    fj_product(FJ_N, FJ_N, &fj_T_inv_K_inv[0][0], x + FJ_N, th_g);
    for (i = 0; i < FJ_N; ++i) {{  /* u_ref = T^T g(q_d) */
        int j;
        double s = 0.0;
        for (j = 0; j < FJ_N; ++j) {{
            s += fj_T[j][i] * x[FJ_N + j];
        }}
        u_ref[i] = s;
    }}
    for (i = 0; i < FJ_N; ++i) {{
        c->q_d[i] = x[i];
        c->theta_d[i] = x[i] + corr[i];  /* eq. 39 */
        c->u0[i] = u0[i];
        c->theta_m_q[i] = th_q[i];
        c->theta_m_g[i] = th_g[i];
        c->dtheta_m_ref[i] = 0.0;
        c->tau_ref[i] = x[FJ_N + i];
        c->dtau_ref[i] = 0.0;
        c->u_ref[i] = u_ref[i];
    }}
    return FJ_OK;
}}

int fj_set_reference_state(fj_controller *c, const double q_d[FJ_N], const double theta_d[FJ_N],
                           const double dtheta_d[FJ_N], const double ddtheta_d[FJ_N],
                           const double tau_d[FJ_N], const double dtau_d[FJ_N])
{{
    const double *parts[5];
    double u0[FJ_N], th_q[FJ_N], dth[FJ_N], jdd[FJ_N], ddt[FJ_N], w[FJ_N], u_ref[FJ_N];
    int i, j, b;
    parts[0] = theta_d;
    parts[1] = dtheta_d;
    parts[2] = ddtheta_d;
    parts[3] = tau_d;
    parts[4] = dtau_d;
    if (!fj_finite(q_d, FJ_N)) {{
        return FJ_ERROR_NONFINITE;
    }}
    for (b = 0; b < 5; ++b) {{
        if (!fj_finite(parts[b], FJ_N)) {{
            return FJ_ERROR_NONFINITE;
        }}
    }}
    for (i = 0; i < FJ_N; ++i) {{
        double s = 0.0;
        for (b = 0; b < 5; ++b) {{
            for (j = 0; j < FJ_N; ++j) {{
                s += fj_S[i][b * FJ_N + j] * parts[b][j];
            }}
        }}
        u0[i] = s;
    }}
    /* on the reference state (eq. 22, 23): u = J theta_d'' + tau_d + D K^-1 dtau_d, u_m = T^T u */
    fj_product(FJ_N, FJ_N, &fj_T_inv[0][0], theta_d, th_q);
    fj_product(FJ_N, FJ_N, &fj_T_inv[0][0], dtheta_d, dth);
    fj_product(FJ_N, FJ_N, &fj_J[0][0], ddtheta_d, jdd);
    fj_product(FJ_N, FJ_N, &fj_D_K_inv[0][0], dtau_d, ddt);
    for (i = 0; i < FJ_N; ++i) {{
        w[i] = (jdd[i] + tau_d[i]) + ddt[i];
    }}
    for (i = 0; i < FJ_N; ++i) {{
        double s = 0.0;
        for (j = 0; j < FJ_N; ++j) {{
            s += fj_T[j][i] * w[j];
        }}
        u_ref[i] = s;
    }}
    for (i = 0; i < FJ_N; ++i) {{
        c->q_d[i] = q_d[i];
        c->theta_d[i] = theta_d[i];
        c->u0[i] = u0[i];
        c->theta_m_q[i] = th_q[i];
        c->theta_m_g[i] = 0.0;
        c->dtheta_m_ref[i] = dth[i];
        c->tau_ref[i] = tau_d[i];
        c->dtau_ref[i] = dtau_d[i];
        c->u_ref[i] = u_ref[i];
    }}
    return FJ_OK;
}}

int fj_motor_command(const fj_controller *c, const double theta_m[FJ_N], const double dtheta_m[FJ_N],
                     const double tau[FJ_N], const double dtau[FJ_N], double u_m[FJ_N])
{{
    if (!fj_inputs_finite(theta_m, dtheta_m, tau, dtau)) {{
        fj_zero(u_m);
        return FJ_ERROR_NONFINITE;
    }}
    fj_law(c, theta_m, dtheta_m, tau, dtau, u_m);
    fj_clip(u_m);
    return FJ_OK;
}}

void fj_observer_init(fj_observer *o)
{{
    int i;
    for (i = 0; i < FJ_N; ++i) {{
        o->p0[i] = 0.0;
        o->integral[i] = 0.0;
        o->r[i] = 0.0;
    }}
    o->started = 0;
}}

int fj_observer_command(fj_observer *o, const fj_controller *c, const double theta_m[FJ_N],
                        const double dtheta_m[FJ_N], const double tau[FJ_N], const double dtau[FJ_N],
                        double u_m[FJ_N])
{{
    int i, j;
    if (!fj_inputs_finite(theta_m, dtheta_m, tau, dtau)) {{
        fj_zero(u_m);
        return FJ_ERROR_NONFINITE;
    }}
    fj_law(c, theta_m, dtheta_m, tau, dtau, u_m);
    if (!o->started) {{
        for (i = 0; i < FJ_N; ++i) {{
            o->p0[i] = fj_motor_inertia[i] * dtheta_m[i];
        }}
        o->started = 1;
    }}
    for (i = 0; i < FJ_N; ++i) {{
        o->r[i] = fj_observer_gain * (fj_motor_inertia[i] * dtheta_m[i] - o->p0[i] - o->integral[i]);
        u_m[i] -= o->r[i];
    }}
    fj_clip(u_m);
    for (i = 0; i < FJ_N; ++i) {{
        double s = 0.0;
        for (j = 0; j < FJ_N; ++j) {{
            s += fj_joint_torque_model[i][j] * tau[j];
        }}
        for (j = 0; j < FJ_N; ++j) {{
            s += fj_joint_torque_model[i][FJ_N + j] * dtau[j];
        }}
        o->integral[i] += (u_m[i] - s + o->r[i]) * fj_period;
    }}
    return FJ_OK;
}}
"""
