"""The table of identified parameters: each estimate named, with its unit and standard error, judged excited or not.

Names: ``K[ja,jb]`` and ``D[ja,jb]`` per group entry (upper triangle), ``M[ja,jb]``,
``a[j]``, per motor ``k`` (from 1) ``torque_constant[k]``, ``J_m[k]``, ``f_c[k]``,
``f_v[k]``, ``mu[k]``, and ``offset[tau_j]``, ``delay[column]`` for the measurement model.
A joint parameter is excited when its relative standard error is at most
:data:`~flexjoint.identification.advice.POOR_EXCITATION` (or, where zero is a fair value,
the estimate is within 3 standard errors of zero); an offset or a delay when its standard
error is at most its resolution (:data:`OFFSET_RESOLUTION` of its torque signal's standard
deviation, :data:`~flexjoint.identification.delays.DELAY_RESOLUTION` samples).
"""

from __future__ import annotations

import numpy as np

from .._checks import FloatArray
from ..model.robot import FlexibleJointRobot
from ._regression import sym_pairs
from .advice import POOR_EXCITATION
from .delays import DELAY_FLOOR, DELAY_RESOLUTION
from .linear import Stages
from .motor_side import MOTOR_PARAMETERS
from .result import Parameter

__all__ = ["MORE_EXCITATION", "OFFSET_RESOLUTION", "PAYLOAD_RESOLUTION", "ParameterTable"]

#: What a poorly excited parameter's warning advises (replaced when a residual check failed).
MORE_EXCITATION = "widen the excitation band or raise its amplitude"
#: Share of the weakest motor's torque limit a payload parameter's standard error may move the joint torques by.
PAYLOAD_RESOLUTION = 0.01
#: Standard error above which an offset is poorly determined, as a share of its torque signal's standard deviation.
OFFSET_RESOLUTION = 0.01


class ParameterTable:
    """The parameters in the order added, and a warning for each one the data leave poorly excited."""

    def __init__(self) -> None:
        self.parameters: list[Parameter] = []
        self.warnings: list[str] = []

    def add(self, name: str, v: float, se: float, unit: str, zero_ok: bool = False, tol: float | None = None,
            nominal: float = 0.0) -> None:  # fmt: skip
        """One parameter: estimate ``v`` and standard error ``se`` [``unit``]; ``zero_ok``: an estimate
        within 3 ``se`` of zero counts as excited, unless the model given (``nominal``, its value there) says the
        parameter is not zero; ``tol``: an absolute resolution instead of a relative one. The relative error is
        taken against the larger of the estimate and the nominal value: a friction estimate at a fraction of the
        model's is no better determined for being small."""
        scale = max(abs(v), abs(nominal))
        rel = se / scale if scale != 0 else np.inf
        zero_ok = zero_ok and nominal == 0.0
        if tol is not None:  # an absolute resolution: a delay or an offset may well be zero
            excited = bool(se <= tol)
        else:
            excited = bool(rel <= POOR_EXCITATION or (zero_ok and abs(v) <= 3.0 * se))
        if not excited:
            share = f"{100 * min(rel, 9.99):.0f} % of the value" if tol is None else f"{se:.3g} {unit}"
            self.warnings.append(f"{name} is poorly excited by the data (standard error {share}): {MORE_EXCITATION}")
        self.parameters.append(Parameter(name, float(v), float(se), unit, excited, tol))

    def add_joint_parameters(self, st: Stages, robot: FlexibleJointRobot) -> None:
        """``K``, ``M``, ``a`` (a constant-inertia test-bed only), ``D`` and the motor side's parameters, in that
        order."""
        for gi, g in enumerate(robot.groups):
            se = st.errors[f"K{gi}"]
            for c, (a, b) in enumerate(sym_pairs(g.size)):
                self.add(f"K[{g.joints[a]},{g.joints[b]}]", st.K[gi][a, b], se[c], "N m/rad", zero_ok=a != b)
        if st.M is not None and st.a is not None:  # a constant-inertia test-bed (an arm keeps its URDF's)
            se = st.errors["M"]
            for c, (a, b) in enumerate(sym_pairs(robot.n)):
                self.add(f"M[{robot.joints[a]},{robot.joints[b]}]", st.M[a, b], se[c], "kg m^2", zero_ok=a != b)
            se = st.errors["a"]
            for j in range(robot.n):
                self.add(f"a[{robot.joints[j]}]", st.a[j], se[j], "N m", zero_ok=True)
        for gi, g in enumerate(robot.groups):
            se = st.errors[f"D{gi}"]
            for c, (a, b) in enumerate(sym_pairs(g.size)):
                self.add(f"D[{g.joints[a]},{g.joints[b]}]", st.D[gi][a, b], se[c], "N m s/rad", zero_ok=a != b)
        if st.payload is not None and st.payload_scale is not None:  # --rigid-body: a payload the data may see
            self.add_payload(st.payload, st.errors["payload"], st.payload_scale, robot)
        mo = robot.motors
        fr = robot.friction
        kt = mo.torque_constant if mo.torque_constant is not None else np.zeros(robot.n)
        nominal = np.column_stack([kt, mo.inertia, fr.coulomb, fr.viscous, fr.load])  # the order of MOTOR_PARAMETERS
        for k in range(robot.n):
            for c, (name, unit, z) in enumerate(MOTOR_PARAMETERS):
                self.add(f"{name}[{k + 1}]", st.motor[k, c], st.errors[f"motor{k}"][c], unit, zero_ok=z,
                         nominal=float(nominal[k, c]))  # fmt: skip

    def add_payload(self, phi: FloatArray, se: FloatArray, scale: FloatArray, robot: FlexibleJointRobot) -> None:
        """A payload on the last link: ``payload.mass`` [kg] and ``payload.m*c_x`` .. ``m*c_z`` [kg m] (its first
        moments in the last joint's frame), each determined when its standard error moves the joint torques by
        less than :data:`PAYLOAD_RESOLUTION` of the weakest motor's torque limit (``scale``: the largest torque per
        unit of each on the record); a warning names those the data do not determine."""
        lim = robot.motors.torque_limit
        least = float(np.min(lim)) if lim is not None else float(np.max(scale))
        for c, (name, unit) in enumerate((("payload.mass", "kg"), ("payload.m*c_x", "kg m"), ("payload.m*c_y", "kg m"),
                                          ("payload.m*c_z", "kg m"))):  # fmt: skip
            before = len(self.warnings)
            tol = PAYLOAD_RESOLUTION * least / max(float(scale[c]), 1e-300)
            self.add(name, phi[c], se[c], unit, tol=tol)
            if len(self.warnings) > before:  # say why: a payload shows only as the arm moves through poses
                self.warnings[-1] = (f"{name} is not determined by the data (standard error {se[c]:.3g} {unit}): a "
                                     "payload shows in the gravity and inertia of the last link as the arm moves "
                                     "through different poses; excited around one pose, it is confused with the "
                                     "torque sensors' offsets")  # fmt: skip

    def add_offsets(self, st: Stages, robot: FlexibleJointRobot, tau: FloatArray) -> dict[str, float]:
        """The torque-sensor offsets, judged against :data:`OFFSET_RESOLUTION` of the measured torques
        ``tau`` [N m], shape ``(N, n)``; returned as ``tau_j`` -> offset [N m]."""
        offsets: dict[str, float] = {}
        tau_std = np.std(tau, axis=0)
        for gi, g in enumerate(robot.groups):
            se = st.errors[f"offsets{gi}"]
            for r, j in enumerate(g.indices):
                col = f"tau_{j + 1}"
                offsets[col] = float(st.offsets[j])
                self.add(f"offset[{col}]", st.offsets[j], se[r], "N m", tol=OFFSET_RESOLUTION * float(tau_std[j]))
        return offsets

    def add_delays(self, s: FloatArray, s_se: FloatArray, columns: list[str], rate_hz: float) -> dict[str, float]:
        """The delays ``s`` [samples] with their standard errors ``s_se`` [samples] (floored at
        :data:`~flexjoint.identification.delays.DELAY_FLOOR`), in seconds at ``rate_hz`` [Hz]; returned as
        column -> delay [s]."""
        delays: dict[str, float] = {}
        dt = 1.0 / rate_hz
        for c, col in enumerate(columns):
            delays[col] = float(s[c] * dt)
            se_c = float(np.hypot(s_se[c], DELAY_FLOOR)) * dt
            self.add(f"delay[{col}]", s[c] * dt, se_c, "s", tol=DELAY_RESOLUTION * dt)
        return delays
