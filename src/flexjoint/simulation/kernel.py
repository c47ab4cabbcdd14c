"""The compiled inner loop: plant (eq. 4-6, 14), sampled controller, sensors, observer.

Everything here is numba-compiled and allocation-free inside the loop; the
readable description of what it does is in :mod:`flexjoint.simulation.simulate`.
All arrays are float64, ``n`` joints.

Plant state ``x = [theta_m, dtheta_m, q, dq]`` (motor side in motor coordinates,
link side in link coordinates), shape ``(4n,)``; the controller's view
``y = [theta_m, dtheta_m, tau, dtau]`` (measured or estimated), shape ``(4n,)``::

    J_m thdd_m = u_m - T^T (K Delta + D dDelta) - tau_fric_m          (eq. 4)
    M qdd      = K Delta + D dDelta - g(q) + tau_ext                  (eq. 5, constant M)
    Delta      = T theta_m - q                                        (eq. 6)

Stiction: each motor is either slipping or stuck. A stuck motor has zero velocity
and acceleration, the friction balancing its drive torque; it breaks away when
``|drive| > coulomb + load |tau_m|``, and then starts against kinetic friction of the
sign of the drive. A slipping motor sticks when, after an integration step, its
velocity has crossed zero or lies inside the stick band ``|dtheta_m| <= stick_velocity``
while its drive is below the breakaway level; its velocity is then set to zero.
This is the Karnopp idea with the switch at integration-step resolution: no
chattering around zero velocity and no step-size collapse.

The layout of the inputs
------------------------
:func:`pack` is the one place that packs the inputs and :func:`records` the one place
that reads the outputs; the slots are named by the constants below, used by both
and by the compiled code. There are seven arrays (:class:`KernelData`):

``P``, shape ``(n, n * BLOCK_END + VECTOR_END)``: the parameters. Matrix blocks first,
block ``BLK_X`` in columns ``n * BLK_X`` onwards (``T`` the coupling, ``K``, ``D``,
``M_inv`` = ``M^-1``, ``G_q`` = ``dg/dq``, ``gain`` = the control law's ``(n, 4n)`` gain on
``y``, ``joint_torque_model`` = ``(n, 2n)`` map of ``[tau; dtau]`` to the observer's joint
torque ``T^T (tau + D K^-1 dtau)``), then one column per motor or joint vector
``VEC_X`` at column ``n * BLOCK_END + VEC_X`` (``gravity_amplitude`` ``a``,
``motor_inertia`` ``J_m`` and its inverse, ``coulomb``, ``viscous``, ``load`` of eq. 14,
``torque_limit``, ``bias`` = ``C dq + g`` and ``q_ref``). One array on purpose: numba
reference-counts every array passed to a function, even an inlined one, and for a
2-joint robot those atomic operations cost several times the arithmetic; packing
made one plant evaluation 7x faster.

``CF``, shape ``(CF_END,)``: the scalar settings ``CF_*`` (flags as 0/1).
``IN``, shape ``(IN_END, N, n)``: per control period the command offset ``u0``, the
external torque ``tau_ext`` and the torque-sensor noise. ``REC``, shape
``(REC_END, N, n)``: what is recorded at the start of every period (:data:`RECORDS`).
``W`` (work rows ``_W_*``, carrying the stuck flags), ``S`` (the controller's memory
``_S_*``: derivative filters, observer) and ``B`` (scratch) are kept between calls, so
that a run can be split into segments (progress reports, a rigid body evaluated per
period).

Link side: ``qdd = M^-1 (K Delta + D dDelta + tau_ext - a sin(q) - b - G_q (q - q_ref))``.
For a constant-inertia model ``b = 0``, ``G_q = 0``. For a configuration-dependent one
the caller evaluates ``M^-1``, ``b = C dq + g`` and ``G_q = dg/dq`` at the start of each
control period and holds them over it (gravity linearised about ``q_ref``): the rigid
body moves slowly against a 3 kHz period, the elastic joints are integrated exactly.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
from numba import cfunc, njit, types
from numba.core.types.function_type import WrapperAddressProtocol
from numba.experimental import function_type as _function_type  # registers typeof for WrapperAddressProtocol

__all__ = ["CONTROLLER_SIGNATURE", "RECORDS", "RIGID_BODY_SIGNATURE", "KernelData", "controller_function",
           "fast_entry", "pack", "records", "rigid_body_function", "run", "unpack"]  # fmt: skip
_ = _function_type

# ---------------------------------------------------------------- the layout of P
# matrix blocks: the first column of each, in units of n (gain is 4 wide, joint_torque_model 2)
BLK_T, BLK_K, BLK_D, BLK_M_INV, BLK_G_Q, BLK_GAIN, BLK_JOINT_TORQUE_MODEL = 0, 1, 2, 3, 4, 5, 9
BLOCK_END = 11
#: name -> (first column in units of n, width in units of n)
BLOCKS: dict[str, tuple[int, int]] = {
    "T": (BLK_T, 1),
    "K": (BLK_K, 1),
    "D": (BLK_D, 1),
    "M_inv": (BLK_M_INV, 1),
    "G_q": (BLK_G_Q, 1),
    "gain": (BLK_GAIN, 4),
    "joint_torque_model": (BLK_JOINT_TORQUE_MODEL, 2),
}
# vector columns after the blocks
(
    VEC_GRAVITY_AMPLITUDE,
    VEC_MOTOR_INERTIA,
    VEC_MOTOR_INERTIA_INV,
    VEC_COULOMB,
    VEC_VISCOUS,
    VEC_LOAD,
    VEC_TORQUE_LIMIT,
    VEC_BIAS,
    VEC_Q_REF,
) = range(9)
VECTOR_END = 9
VECTORS: dict[str, int] = {
    "gravity_amplitude": VEC_GRAVITY_AMPLITUDE,
    "motor_inertia": VEC_MOTOR_INERTIA,
    "motor_inertia_inv": VEC_MOTOR_INERTIA_INV,
    "coulomb": VEC_COULOMB,
    "viscous": VEC_VISCOUS,
    "load": VEC_LOAD,
    "torque_limit": VEC_TORQUE_LIMIT,
    "bias": VEC_BIAS,
    "q_ref": VEC_Q_REF,
}
# ---------------------------------------------------------------- the scalar settings CF
(
    CF_DT,
    CF_SUBSTEPS,
    CF_STICK_VELOCITY,
    CF_FRICTION,
    CF_ENCODER_RESOLUTION,
    CF_DERIVATIVE_FILTER_COEFFICIENT,
    CF_IDEAL_DERIVATIVES,
    CF_OBSERVER_BANDWIDTH,
    CF_RIGID_BODY_PER_PERIOD,
    CF_EXTERNAL_CONTROLLER,
    CF_RIGID_BODY_MODE,
    CF_INERTIA_SCALE,
    CF_GRAVITY_SCALE,
) = range(13)
CF_END = 13
#: ``CF_RIGID_BODY_MODE``: the rigid body held in ``P`` (constant, or handed in per period); compiled
#: code evaluated in the loop at each period's start and held (``fast``); at every integrator stage (``exact``)
RB_HELD, RB_COMPILED_PERIOD, RB_COMPILED_EXACT = 0, 1, 2
SETTINGS: dict[str, int] = {
    "dt": CF_DT,
    "substeps": CF_SUBSTEPS,
    "stick_velocity": CF_STICK_VELOCITY,
    "friction": CF_FRICTION,
    "encoder_resolution": CF_ENCODER_RESOLUTION,
    "derivative_filter_coefficient": CF_DERIVATIVE_FILTER_COEFFICIENT,
    "ideal_derivatives": CF_IDEAL_DERIVATIVES,
    "observer_bandwidth": CF_OBSERVER_BANDWIDTH,
    "rigid_body_per_period": CF_RIGID_BODY_PER_PERIOD,
    "external_controller": CF_EXTERNAL_CONTROLLER,
    "rigid_body_mode": CF_RIGID_BODY_MODE,
    "inertia_scale": CF_INERTIA_SCALE,
    "gravity_scale": CF_GRAVITY_SCALE,
}
# ---------------------------------------------------------------- the series IN, the records REC
IN_U0, IN_TAU_EXT, IN_TORQUE_NOISE = range(3)
IN_END = 3
SERIES: dict[str, int] = {"u0": IN_U0, "tau_ext": IN_TAU_EXT, "torque_noise": IN_TORQUE_NOISE}
(
    REC_THETA_M,
    REC_DTHETA_M,
    REC_Q,
    REC_DQ,
    REC_U_M,
    REC_THETA_M_MEASURED,
    REC_DTHETA_M_ESTIMATED,
    REC_TAU_MEASURED,
    REC_DTAU_ESTIMATED,
    REC_TAU_FRIC_M,
    REC_FRICTION_ESTIMATE_M,
    REC_STUCK,
) = range(12)
REC_END = 12
#: record name (the simulation's signal names) -> slot of REC; the state and the view y in their order
RECORDS: dict[str, int] = {
    "theta_m": REC_THETA_M,
    "dtheta_m": REC_DTHETA_M,
    "q": REC_Q,
    "dq": REC_DQ,
    "u_m": REC_U_M,
    "theta_m_measured": REC_THETA_M_MEASURED,
    "dtheta_m_estimated": REC_DTHETA_M_ESTIMATED,
    "tau_measured": REC_TAU_MEASURED,
    "dtau_estimated": REC_DTAU_ESTIMATED,
    "tau_fric_m": REC_TAU_FRIC_M,
    "friction_estimate_m": REC_FRICTION_ESTIMATE_M,
    "stuck": REC_STUCK,
}
# rows of the work array W
_W_DE, _W_DDE, _W_TAU_E, _W_TAU_JM, _W_U, _W_EXT, _W_STUCK, _W_DRIVE, _W_C, _W_TMP, _W_TAU_MK, _W_TAU_K = range(12)
_W_ROWS = 12
# rows of the controller memory S
_S_PREV_TH, _S_PREV_TAU, _S_VEL, _S_DTAU, _S_R, _S_INTEG, _S_P0 = range(7)
_S_ROWS = 7
_B_ROWS = 10


# ---------------------------------------------------------------- an external (compiled C) controller
#: ``int period(void *memory, int64_t k, const double *y, double *out)``: one control period of an
#: external controller, called by the loop with the period ``k``, the view ``y`` (``4n``) and ``out``
#: (``2n``: the motor command ``u_m``, then the friction estimate ``-r``); pointers as integers.
CONTROLLER_SIGNATURE = types.int32(types.uintp, types.int64, types.uintp, types.uintp)


@cfunc(CONTROLLER_SIGNATURE, cache=True)
def _no_controller(memory: int, k: int, y: int, out: int) -> int:  # pragma: no cover - compiled
    """The placeholder of a run with the loop's own controller (never called then)."""
    return 0


#: ``int fj_rb_terms(const double *q, const double *dq, double *M, double *h, double *G, double *g)``: compiled
#: rigid-body terms (:class:`~flexjoint.model.rigid_body_code.CompiledRigidBody`), pointers as integers
RIGID_BODY_SIGNATURE = types.int32(types.uintp, types.uintp, types.uintp, types.uintp, types.uintp, types.uintp)


@cfunc(RIGID_BODY_SIGNATURE, cache=True)
def _no_rigid_body(q: int, dq: int, M: int, h: int, G: int, g: int) -> int:  # pragma: no cover - compiled
    """The placeholder of a run whose rigid body is held in ``P`` (never called then)."""
    return 0


class _Address(WrapperAddressProtocol):
    """A C function of :data:`CONTROLLER_SIGNATURE` at a given address, as numba calls it."""

    def __init__(self, address: int, signature: Any = CONTROLLER_SIGNATURE) -> None:
        self._address = address
        self._signature = signature

    def __wrapper_address__(self) -> int:
        return self._address

    def signature(self) -> Any:
        return self._signature


def controller_function(address: int | None = None) -> Any:
    """The external controller at ``address`` (a C function of :data:`CONTROLLER_SIGNATURE`), or the
    placeholder of a run with the loop's own controller when ``None``."""
    return _no_controller if address is None else _Address(int(address))


def rigid_body_function(address: int | None = None) -> Any:
    """The compiled rigid-body terms at ``address`` (:data:`RIGID_BODY_SIGNATURE`), or the placeholder."""
    return _no_rigid_body if address is None else _Address(int(address), RIGID_BODY_SIGNATURE)


@njit(cache=True, inline="always")
def _cholesky_solve(A: np.ndarray, L: np.ndarray, b: np.ndarray, factor: bool) -> None:  # pragma: no cover
    """``b <- A^-1 b`` for a symmetric positive definite ``A`` (the mass matrix), with its Cholesky
    factor ``L`` (computed into ``L`` when ``factor``, else reused)."""
    n = A.shape[0]
    if factor:
        for j in range(n):
            d = A[j, j]
            for k in range(j):
                d -= L[j, k] * L[j, k]
            L[j, j] = np.sqrt(d)
            for i in range(j + 1, n):
                v = A[i, j]
                for k in range(j):
                    v -= L[i, k] * L[j, k]
                L[i, j] = v / L[j, j]
    for i in range(n):
        v = b[i]
        for k in range(i):
            v -= L[i, k] * b[k]
        b[i] = v / L[i, i]
    for i in range(n - 1, -1, -1):
        v = b[i]
        for k in range(i + 1, n):
            v -= L[k, i] * b[k]
        b[i] = v / L[i, i]


@njit(cache=True, inline="always")
def _rigid_body_at(x: np.ndarray, rigid_fn: Any, RB: np.ndarray, f_M: float, f_g: float) -> None:  # pragma: no cover
    """The compiled rigid body at the state ``x`` into ``RB``: ``M`` (``RB[0]``), ``dg/dq`` (``RB[1]``),
    ``h = C dq + g`` (``RB[3, 0]``) and ``g`` (``RB[4, 0]``), scaled to ``f_M M``, ``f_M C dq + f_g g`` and
    ``f_g dg/dq`` when a factor differs from 1 (a perturbed plant)."""
    n = RB.shape[1]
    rigid_fn(x[2 * n : 3 * n].ctypes.data, x[3 * n :].ctypes.data, RB[0].ctypes.data, RB[3, 0].ctypes.data,
             RB[1].ctypes.data, RB[4, 0].ctypes.data)  # fmt: skip
    if f_M != 1.0 or f_g != 1.0:
        for i in range(n):
            RB[3, 0, i] = f_M * RB[3, 0, i] + (f_g - f_M) * RB[4, 0, i]
            for j in range(n):
                RB[0, i, j] *= f_M
                RB[1, i, j] *= f_g


@njit(cache=True, inline="always")
def _deflection(x: np.ndarray, P: np.ndarray, W: np.ndarray) -> None:  # pragma: no cover - compiled
    """``W[DE] = T theta_m - q``, ``W[DDE] = T dtheta_m - dq`` (eq. 6)."""
    n = P.shape[0]
    for i in range(n):
        th = 0.0
        dth = 0.0
        for j in range(n):
            th += P[i, n * BLK_T + j] * x[j]
            dth += P[i, n * BLK_T + j] * x[n + j]
        W[_W_DE, i] = th - x[2 * n + i]
        W[_W_DDE, i] = dth - x[3 * n + i]


@njit(cache=True, inline="always")
def _joint_torque(x: np.ndarray, P: np.ndarray, W: np.ndarray) -> None:  # pragma: no cover - compiled
    """``W[TAU_E] = K Delta + D dDelta`` (link), ``W[TAU_JM] = T^T W[TAU_E]`` (motor), and the
    elastic joint torque in motor coordinates ``W[TAU_MK] = T^T K Delta``: the ``tau_m`` of the
    load-dependent friction (eq. 14)."""
    n = P.shape[0]
    _deflection(x, P, W)
    for i in range(n):
        s_k = 0.0
        s_d = 0.0
        for j in range(n):
            s_k += P[i, n * BLK_K + j] * W[_W_DE, j]
            s_d += P[i, n * BLK_D + j] * W[_W_DDE, j]
        W[_W_TAU_K, i] = s_k
        W[_W_TAU_E, i] = s_k + s_d
    for k in range(n):
        s = 0.0
        s_k = 0.0
        for i in range(n):
            s += P[i, n * BLK_T + k] * W[_W_TAU_E, i]
            s_k += P[i, n * BLK_T + k] * W[_W_TAU_K, i]
        W[_W_TAU_JM, k] = s
        W[_W_TAU_MK, k] = s_k


@njit(cache=True, inline="always")
def _drive_and_breakaway(x: np.ndarray, P: np.ndarray, W: np.ndarray) -> None:  # pragma: no cover - compiled
    """Per motor: ``W[DRIVE]``, the net torque apart from friction, and the breakaway level
    ``W[C] = coulomb + load |tau_m|``, ``tau_m = T^T K Delta``."""
    n = P.shape[0]
    _joint_torque(x, P, W)
    v0 = n * BLOCK_END
    for k in range(n):
        W[_W_DRIVE, k] = W[_W_U, k] - W[_W_TAU_JM, k]
        W[_W_C, k] = P[k, v0 + VEC_COULOMB] + P[k, v0 + VEC_LOAD] * abs(W[_W_TAU_MK, k])


@njit(cache=True, inline="always")
def _derivative(
    x: np.ndarray, P: np.ndarray, W: np.ndarray, friction: bool, dx: np.ndarray, exact: bool, rigid_fn: Any,
    RB: np.ndarray, f_M: float, f_g: float,
) -> None:  # pragma: no cover - compiled
    """``dx = f(x)`` of the plant (module doc) for the command ``W[U]`` and torque ``W[EXT]``; with ``exact``
    the link side from the compiled rigid body at ``x`` itself (factors ``f_M``, ``f_g``:
    :func:`_rigid_body_at`): ``M(q) qdd = K Delta + D dDelta + tau_ext - h``."""
    n = P.shape[0]
    v0 = n * BLOCK_END
    _joint_torque(x, P, W)
    for k in range(n):
        dx[k] = x[n + k]
        if W[_W_STUCK, k] > 0.0:
            dx[n + k] = 0.0
            continue
        drive = W[_W_U, k] - W[_W_TAU_JM, k]
        f = 0.0
        if friction:
            c = P[k, v0 + VEC_COULOMB] + P[k, v0 + VEC_LOAD] * abs(W[_W_TAU_MK, k])  # load term on tau_m = T^T tau
            v = x[n + k]
            if v > 0.0:
                f = c + P[k, v0 + VEC_VISCOUS] * v
            elif v < 0.0:
                f = -c + P[k, v0 + VEC_VISCOUS] * v
            elif drive > 0.0:  # just broken away: kinetic friction against the drive
                f = c
            elif drive < 0.0:
                f = -c
        dx[n + k] = (drive - f) * P[k, v0 + VEC_MOTOR_INERTIA_INV]
    if exact:
        _rigid_body_at(x, rigid_fn, RB, f_M, f_g)
        for i in range(n):
            RB[3, 1, i] = W[_W_TAU_E, i] + W[_W_EXT, i] - RB[3, 0, i]
            dx[2 * n + i] = x[3 * n + i]
        _cholesky_solve(RB[0], RB[2], RB[3, 1], True)
        for i in range(n):
            dx[3 * n + i] = RB[3, 1, i]
        return
    for i in range(n):
        s_g = 0.0
        for j in range(n):
            s_g += P[i, n * BLK_G_Q + j] * (x[2 * n + j] - P[j, v0 + VEC_Q_REF])
        W[_W_TMP, i] = (
            W[_W_TAU_E, i] - P[i, v0 + VEC_GRAVITY_AMPLITUDE] * np.sin(x[2 * n + i]) + W[_W_EXT, i]
            - P[i, v0 + VEC_BIAS] - s_g
        )  # fmt: skip
    for i in range(n):
        s = 0.0
        for j in range(n):
            s += P[i, n * BLK_M_INV + j] * W[_W_TMP, j]
        dx[2 * n + i] = x[3 * n + i]
        dx[3 * n + i] = s


class KernelData(NamedTuple):
    """Everything :func:`run_loop` reads and writes besides the state (module doc), from :func:`pack`;
    then the external controller (:func:`controller_function`) and its memory address, and the compiled
    rigid body (:func:`rigid_body_function`) with its scratch ``RB`` (``M``, ``dg/dq``, a Cholesky factor,
    ``h`` and a right-hand side, ``g``)."""

    P: np.ndarray
    CF: np.ndarray
    IN: np.ndarray
    W: np.ndarray
    S: np.ndarray
    B: np.ndarray
    REC: np.ndarray
    controller: Any
    controller_memory: np.uint64
    rigid_fn: Any
    RB: np.ndarray


def pack(
    *,
    T: np.ndarray,
    K: np.ndarray,
    D: np.ndarray,
    M_inv: np.ndarray,
    gravity_amplitude: np.ndarray,
    motor_inertia: np.ndarray,
    coulomb: np.ndarray,
    viscous: np.ndarray,
    load: np.ndarray,
    torque_limit: np.ndarray,
    gain: np.ndarray,
    joint_torque_model: np.ndarray,
    u0: np.ndarray,
    tau_ext: np.ndarray,
    torque_noise: np.ndarray,
    dt: float,
    substeps: int,
    stick_velocity: float,
    friction: bool,
    encoder_resolution: float,
    derivative_filter_coefficient: float,
    ideal_derivatives: bool,
    observer_bandwidth: float,
    rigid_body_per_period: bool,
    controller: tuple[Any, int] | None = None,
    rigid_body: tuple[Any, int] | None = None,
    inertia_scale: float = 1.0,
    gravity_scale: float = 1.0,
) -> KernelData:
    """Pack the loop's inputs into the named layout (module doc); the one place that does.

    Parameters
    ----------
    T, K, D, M_inv
        ``(n, n)``: coupling, stiffness [N m/rad], damping [N m s/rad] (link
        coordinates) and the inverse mass matrix [1/(kg m^2)] held for the run (any
        value when the rigid body is evaluated per period).
    gravity_amplitude
        ``a`` [N m] of ``g_i = a_i sin q_i`` (zeros when evaluated per period).
    motor_inertia, coulomb, viscous, load, torque_limit
        Per motor: ``J_m`` [kg m^2], friction of eq. 14 (``coulomb`` [N m], ``viscous``
        [N m s/rad], ``load`` [-]) and the saturation [N m] (``inf`` for none).
    gain, joint_torque_model
        ``(n, 4n)``: ``u_m = gain y + u0`` (eq. 33, 22, 19 precomputed); ``(n, 2n)``:
        ``[tau; dtau]`` to the observer's joint torque in motor coordinates.
    u0, tau_ext, torque_noise
        Per control period, shape ``(N, n)``: command offset [N m], external link
        torque [N m], torque-sensor noise [N m].
    dt, substeps
        Control period [s] and RK4 steps per period.
    stick_velocity, friction
        The stick band [rad/s]; whether the plant has friction.
    encoder_resolution, derivative_filter_coefficient, ideal_derivatives
        Encoder quantum [rad] (0 for none); ``1 - exp(-2 pi f_c dt)`` of the derivative
        filters; exact derivatives instead.
    observer_bandwidth
        ``2 pi observer_bandwidth_hz`` [rad/s] of the friction observer; 0 for none.
    rigid_body_per_period
        The rigid body is handed to :func:`run_loop` per period (configuration dependent).
    controller
        ``(function, memory)``: an external controller (:func:`controller_function`) that computes
        the command, observer and saturation included, in place of ``gain``, ``u0`` and the
        loop's observer (``observer_bandwidth`` should be 0 then); the plant still saturates at
        ``torque_limit``. ``None``: the loop's own controller.
    rigid_body
        ``(function, mode)``: compiled rigid-body terms (:func:`rigid_body_function`) evaluated in the
        loop, at each period's start (``RB_COMPILED_PERIOD``) or at every integrator stage
        (``RB_COMPILED_EXACT``); ``rigid_body_per_period`` must be false then. ``None``: held in ``P``.
    inertia_scale, gravity_scale
        ``f_M``, ``f_g`` [-]: the compiled rigid body as ``f_M M``, ``f_M C dq + f_g g``, ``f_g dg/dq`` (a
        perturbed plant, :class:`~flexjoint.model.uncertainty.ScaledRigidBody`).
    """
    n = int(np.shape(T)[0])
    N = int(np.shape(u0)[0])
    P = np.zeros((n, n * BLOCK_END + VECTOR_END))
    for name, block in (
        ("T", T), ("K", K), ("D", D), ("M_inv", M_inv), ("gain", gain), ("joint_torque_model", joint_torque_model),
    ):  # fmt: skip
        first, width = BLOCKS[name]
        P[:, n * first : n * (first + width)] = block
    v0 = n * BLOCK_END
    Jm = np.asarray(motor_inertia, dtype=float)
    for name, vec in (
        ("gravity_amplitude", gravity_amplitude), ("motor_inertia", Jm), ("motor_inertia_inv", 1.0 / Jm),
        ("coulomb", coulomb), ("viscous", viscous), ("load", load), ("torque_limit", torque_limit),
    ):  # fmt: skip
        P[:, v0 + VECTORS[name]] = vec
    CF = np.zeros(CF_END)
    for name, value in (
        ("dt", dt), ("substeps", substeps), ("stick_velocity", stick_velocity), ("friction", friction),
        ("encoder_resolution", encoder_resolution), ("derivative_filter_coefficient", derivative_filter_coefficient),
        ("ideal_derivatives", ideal_derivatives), ("observer_bandwidth", observer_bandwidth),
        ("rigid_body_per_period", rigid_body_per_period), ("external_controller", controller is not None),
        ("inertia_scale", inertia_scale), ("gravity_scale", gravity_scale),
    ):  # fmt: skip
        CF[SETTINGS[name]] = float(value)
    function, memory = (controller_function(), 0) if controller is None else controller
    rigid_fn, mode = (rigid_body_function(), RB_HELD) if rigid_body is None else rigid_body
    CF[CF_RIGID_BODY_MODE] = float(mode)
    IN = np.empty((IN_END, N, n))
    IN[IN_U0], IN[IN_TAU_EXT], IN[IN_TORQUE_NOISE] = u0, tau_ext, torque_noise
    return KernelData(
        P, CF, IN, np.zeros((_W_ROWS, n)), np.zeros((_S_ROWS, n)), np.zeros((_B_ROWS, 4 * n)),
        np.zeros((REC_END, N, n)), function, np.uint64(memory), rigid_fn, np.zeros((5, n, n)),
    )  # fmt: skip


def unpack(data: KernelData) -> dict[str, Any]:
    """Every named input of :func:`pack` read back from the layout (for tests and inspection).

    Matrix blocks and vectors by their names (plus ``G_q``, ``bias``, ``q_ref`` and the
    derived ``motor_inertia_inv``), settings as floats (``substeps`` an int, flags bools),
    series as ``(N, n)`` views.
    """
    P = data.P
    n = P.shape[0]
    out: dict[str, Any] = {name: P[:, n * a : n * (a + w)] for name, (a, w) in BLOCKS.items()}
    out.update({name: P[:, n * BLOCK_END + v] for name, v in VECTORS.items()})
    for name, i in SETTINGS.items():
        value = float(data.CF[i])
        if name in ("substeps", "rigid_body_mode"):
            out[name] = int(value)
        else:
            out[name] = value > 0.0 if name in _FLAGS else value
    out.update({name: data.IN[i] for name, i in SERIES.items()})
    return out


_FLAGS = ("friction", "ideal_derivatives", "rigid_body_per_period", "external_controller")


def records(data: KernelData) -> dict[str, np.ndarray]:
    """The recorded signals (:data:`RECORDS`), each a view of shape ``(N, n)``; the one place that reads ``REC``."""
    return {name: data.REC[i] for name, i in RECORDS.items()}


@njit(cache=True, nogil=True)
def run_loop(
    x: np.ndarray,
    k_start: int,
    k_end: int,
    rb_M_inv: np.ndarray,
    rb_bias: np.ndarray,
    rb_G_q: np.ndarray,
    P: np.ndarray,
    CF: np.ndarray,
    IN: np.ndarray,
    W: np.ndarray,
    S: np.ndarray,
    B: np.ndarray,
    REC: np.ndarray,
    controller: Any,
    controller_memory: np.uint64,
    rigid_fn: Any,
    RB: np.ndarray,
) -> int:  # pragma: no cover - compiled
    """Run controller periods ``k_start .. k_end - 1``; return ``k_end``, or the period whose integration diverged.

    Per period ``k``: measure (encoder quantisation, torque noise), estimate the
    derivatives (filtered differences or ideal), observer, command
    ``u_m = gain y + u0[k] - r`` saturated at ``torque_limit``, then hold it while the
    plant is integrated over ``dt`` with ``substeps`` RK4 steps and the stiction logic.
    With ``rigid_body_per_period`` the rigid body of the period is taken first from
    ``rb_M_inv`` (only its upper triangle is read: Pinocchio fills that one),
    ``rb_bias`` ``= C dq + g`` and ``rb_G_q`` ``= dg/dq``, evaluated by the caller at the
    period's start state, and linearised about the period's ``q`` (module doc); one
    period per call then. Otherwise they are ignored and ``P`` holds the rigid body.
    Recorded at the start of each period (``REC``): the state, the command, the
    controller's view ``y``, the true friction, the observer output and the stuck
    flags. ``x``, ``W`` and ``S`` carry the run from one call to the next. With an external
    controller (``CF_EXTERNAL_CONTROLLER``) the command and friction estimate of each period come
    from ``controller(controller_memory, k, y, out)`` instead (:func:`pack`).
    """
    n = P.shape[0]
    v0 = n * BLOCK_END
    dt = CF[CF_DT]
    substeps = int(CF[CF_SUBSTEPS])
    eps = CF[CF_STICK_VELOCITY]
    friction = CF[CF_FRICTION] > 0.0
    enc_res = CF[CF_ENCODER_RESOLUTION]
    filt = CF[CF_DERIVATIVE_FILTER_COEFFICIENT]
    ideal_derivatives = CF[CF_IDEAL_DERIVATIVES] > 0.0
    observer_bandwidth = CF[CF_OBSERVER_BANDWIDTH]
    rb_update = CF[CF_RIGID_BODY_PER_PERIOD] > 0.0
    external = CF[CF_EXTERNAL_CONTROLLER] > 0.0
    rb_mode = int(CF[CF_RIGID_BODY_MODE])
    exact = rb_mode == RB_COMPILED_EXACT
    f_M = CF[CF_INERTIA_SCALE]
    f_g = CF[CF_GRAVITY_SCALE]
    h = dt / substeps
    # scratch rows (no allocation per call: the 7-DOF loop calls this once per period)
    k1 = B[0]
    k2 = B[1]
    k3 = B[2]
    k4 = B[3]
    xs = B[4]
    y = B[5]
    u = B[6, :n]
    tau_true = B[7, :n]
    dtau_true = B[8, :n]
    tjm = B[9, :n]
    prev_th = S[_S_PREV_TH]
    prev_tau = S[_S_PREV_TAU]
    vel = S[_S_VEL]
    dtau = S[_S_DTAU]
    r = S[_S_R]
    integ = S[_S_INTEG]
    p0 = S[_S_P0]
    for k in range(k_start, k_end):
        if rb_update:
            for i in range(n):
                for j in range(n):
                    P[i, n * BLK_M_INV + j] = rb_M_inv[i, j] if i <= j else rb_M_inv[j, i]
                    P[i, n * BLK_G_Q + j] = rb_G_q[i, j]
                P[i, v0 + VEC_BIAS] = rb_bias[i]
                P[i, v0 + VEC_Q_REF] = x[2 * n + i]
        elif rb_mode == RB_COMPILED_PERIOD:
            # the compiled rigid body at the period's start, held over it as the per-period path does
            _rigid_body_at(x, rigid_fn, RB, f_M, f_g)
            for j in range(n):
                for i in range(n):
                    RB[3, 1, i] = 1.0 if i == j else 0.0
                _cholesky_solve(RB[0], RB[2], RB[3, 1], j == 0)
                for i in range(n):
                    P[i, n * BLK_M_INV + j] = RB[3, 1, i]
            for i in range(n):
                for j in range(n):
                    P[i, n * BLK_G_Q + j] = RB[1, i, j]
                P[i, v0 + VEC_BIAS] = RB[3, 0, i]
                P[i, v0 + VEC_Q_REF] = x[2 * n + i]
        # ---- true joint torque and rate at the sample
        _deflection(x, P, W)
        for i in range(n):
            s_t = 0.0
            s_d = 0.0
            for j in range(n):
                s_t += P[i, n * BLK_K + j] * W[_W_DE, j]
                s_d += P[i, n * BLK_K + j] * W[_W_DDE, j]
            tau_true[i] = s_t
            dtau_true[i] = s_d
        # ---- sensors
        for i in range(n):
            th = x[i]
            if enc_res > 0.0:
                th = np.round(th / enc_res) * enc_res
            y[i] = th
            y[2 * n + i] = tau_true[i] + IN[IN_TORQUE_NOISE, k, i]
        # ---- derivatives
        if ideal_derivatives:
            for i in range(n):
                vel[i] = x[n + i]
                dtau[i] = dtau_true[i]
        elif k == 0:
            for i in range(n):
                vel[i] = x[n + i]
                dtau[i] = dtau_true[i]
        else:
            for i in range(n):
                vel[i] += filt * ((y[i] - prev_th[i]) / dt - vel[i])
                dtau[i] += filt * ((y[2 * n + i] - prev_tau[i]) / dt - dtau[i])
        for i in range(n):
            prev_th[i] = y[i]
            prev_tau[i] = y[2 * n + i]
            y[n + i] = vel[i]
            y[3 * n + i] = dtau[i]
        if external:
            # ---- the external controller: u_m into B[6, :n] (= u), its friction estimate -r after it
            controller(controller_memory, k, y.ctypes.data, B[6].ctypes.data)
            for i in range(n):
                r[i] = -B[6, n + i]
        else:
            # ---- control law (precomputed eq. 33 + 22 + 19)
            for i in range(n):
                s_u = IN[IN_U0, k, i]
                for j in range(4 * n):
                    s_u += P[i, n * BLK_GAIN + j] * y[j]
                u[i] = s_u
        # ---- momentum observer on the motor side: r -> -tau_fric
        if observer_bandwidth > 0.0 and not external:
            for i in range(n):
                s_ = 0.0
                for j in range(2 * n):
                    s_ += P[i, n * BLK_JOINT_TORQUE_MODEL + j] * y[2 * n + j]
                tjm[i] = s_
            if k == 0:
                for i in range(n):
                    p0[i] = P[i, v0 + VEC_MOTOR_INERTIA] * vel[i]
            for i in range(n):
                r[i] = observer_bandwidth * (P[i, v0 + VEC_MOTOR_INERTIA] * vel[i] - p0[i] - integ[i])
                u[i] -= r[i]
        for i in range(n):
            limit = P[i, v0 + VEC_TORQUE_LIMIT]
            if u[i] > limit:
                u[i] = limit
            elif u[i] < -limit:
                u[i] = -limit
        if observer_bandwidth > 0.0 and not external:
            for i in range(n):
                integ[i] += (u[i] - tjm[i] + r[i]) * dt
        # ---- record
        for b in range(4):
            for i in range(n):
                REC[REC_THETA_M + b, k, i] = x[b * n + i]
                REC[REC_THETA_M_MEASURED + b, k, i] = y[b * n + i]
        for i in range(n):
            W[_W_U, i] = u[i]
            W[_W_EXT, i] = IN[IN_TAU_EXT, k, i]
        _drive_and_breakaway(x, P, W)
        for i in range(n):
            REC[REC_U_M, k, i] = u[i]
            REC[REC_FRICTION_ESTIMATE_M, k, i] = -r[i]
            REC[REC_STUCK, k, i] = W[_W_STUCK, i]
            c = W[_W_C, i]
            if not friction:
                REC[REC_TAU_FRIC_M, k, i] = 0.0
            elif W[_W_STUCK, i] > 0.0:
                REC[REC_TAU_FRIC_M, k, i] = max(-c, min(c, W[_W_DRIVE, i]))
            else:
                v = x[n + i]
                sg = 1.0 if v > 0.0 else (-1.0 if v < 0.0 else 0.0)
                REC[REC_TAU_FRIC_M, k, i] = c * sg + P[i, v0 + VEC_VISCOUS] * v
        # ---- plant over one period, zero-order hold
        for _ in range(substeps):
            if friction:
                _drive_and_breakaway(x, P, W)
                for i in range(n):
                    if W[_W_STUCK, i] > 0.0 and abs(W[_W_DRIVE, i]) > W[_W_C, i]:
                        W[_W_STUCK, i] = 0.0
            _derivative(x, P, W, friction, k1, exact, rigid_fn, RB, f_M, f_g)
            for i in range(4 * n):
                xs[i] = x[i] + 0.5 * h * k1[i]
            _derivative(xs, P, W, friction, k2, exact, rigid_fn, RB, f_M, f_g)
            for i in range(4 * n):
                xs[i] = x[i] + 0.5 * h * k2[i]
            _derivative(xs, P, W, friction, k3, exact, rigid_fn, RB, f_M, f_g)
            for i in range(4 * n):
                xs[i] = x[i] + h * k3[i]
            _derivative(xs, P, W, friction, k4, exact, rigid_fn, RB, f_M, f_g)
            for i in range(n):
                xs[i] = x[n + i]  # velocities before the step
            for j in range(4 * n):
                x[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
            if friction:
                for i in range(n):
                    if W[_W_STUCK, i] > 0.0:
                        continue
                    prev, v = xs[i], x[n + i]
                    if (prev > 0.0 and v <= 0.0) or (prev < 0.0 and v >= 0.0) or abs(v) <= eps:
                        x[n + i] = 0.0
                        _drive_and_breakaway(x, P, W)
                        if abs(W[_W_DRIVE, i]) <= W[_W_C, i]:
                            W[_W_STUCK, i] = 1.0
                        else:
                            x[n + i] = v
        for i in range(4 * n):
            if not np.isfinite(x[i]) or abs(x[i]) > 1e8:
                return k  # the period whose integration left the finite range
    return k_end


def run(
    x: np.ndarray,
    k_start: int,
    k_end: int,
    rigid_body: tuple[np.ndarray, np.ndarray, np.ndarray],
    data: KernelData,
) -> int:
    """:func:`run_loop` on packed data: ``run_loop(x, k_start, k_end, *rigid_body, *data)``."""
    return int(run_loop(x, k_start, k_end, *rigid_body, *data))  # type: ignore[arg-type]


def fast_entry(x: np.ndarray, rigid_body: tuple[np.ndarray, np.ndarray, np.ndarray], data: KernelData) -> Any:
    """The compiled entry point of :func:`run_loop` for these argument types, without numba's dispatch.

    The 7-DOF loop calls the kernel once per control period, and the dispatcher's type
    resolution costs several microseconds a call. Compiles (or loads) the loop for the
    types first. Falls back to the dispatcher when numba does not expose the entry point.
    """
    args = (x, 0, 0, *rigid_body, *data)
    run_loop(*args)
    try:
        sig = tuple(run_loop.typeof_pyval(v) for v in args)
        return run_loop.overloads[sig].entry_point  # type: ignore[attr-defined]
    except (KeyError, AttributeError):  # pragma: no cover - keep the dispatcher
        return run_loop
