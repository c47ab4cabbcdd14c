"""The named layout of the compiled loop's inputs and outputs (:mod:`.kernel`): slots, packing, reading.

:func:`pack` is the one place that packs the inputs and :func:`records` the one place
that reads the outputs; the slots are named by the constants of this module, used by both
and by the compiled code. There are seven arrays (:class:`KernelData`):

``P``, shape ``(n, n * BLOCK_END + VECTOR_END)``: the parameters. Matrix blocks first,
block ``BLK_X`` in columns ``n * BLK_X`` onwards (``T`` the coupling, ``K``, ``D``,
``M_inv`` = ``M^-1``, ``G_q`` = ``dg/dq``, ``gain`` = the control law's ``(n, 4n)`` gain on
``y``, ``joint_torque_model`` = ``(n, 2n)`` map of ``[tau; dtau]`` to the observer's joint
torque ``T^T (tau + D K^-1 dtau)``), then one column per motor or joint vector
``VEC_X`` at column ``n * BLOCK_END + VEC_X`` (``gravity_amplitude`` ``a``,
``motor_inertia`` ``J_m`` and its inverse, ``coulomb``, ``viscous``, ``load`` of eq. 14,
``torque_limit``, ``bias`` = ``C dq + g``, ``q_ref`` and each motor encoder's quantum
``encoder_resolution``, 0 for none), then the column span of each row of each
block (``VEC_SPAN_LO``, ``VEC_SPAN_HI``: the loop sums a row over its nonzeros only). One array on purpose: numba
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

The two C functions the loop can call are inputs too: an external controller
(:data:`CONTROLLER_SIGNATURE`, :func:`controller_function`) and compiled rigid-body terms
(:data:`RIGID_BODY_SIGNATURE`, :func:`rigid_body_function`), each with a placeholder for a run
without one.

The compiled code reads the slot numbers as compile-time constants, and numba keys its on-disk
cache to the source file of the compiled code alone (:mod:`.kernel`), not to this one: the
kernel records the :func:`fingerprint` of the layout it was written for and refuses to load
with another, so that a change of a slot here comes with a change of the kernel's file (and a
recompilation).
"""

from __future__ import annotations

import hashlib
from typing import Any, NamedTuple

import numpy as np
from numba import cfunc, types
from numba.core.types.function_type import WrapperAddressProtocol
from numba.experimental import function_type as _function_type  # registers typeof for WrapperAddressProtocol

__all__ = ["BLOCKS", "BLOCK_END", "CF_END", "CONTROLLER_SIGNATURE", "IN_END", "RB_COMPILED_EXACT",
           "RB_COMPILED_PERIOD", "RB_HELD", "RECORDS", "REC_END", "RIGID_BODY_SIGNATURE", "SERIES", "SETTINGS",
           "VECTORS", "VECTOR_END", "KernelData", "controller_function", "fingerprint", "pack", "records",
           "rigid_body_function", "unpack"]  # fmt: skip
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
    VEC_ENCODER_RESOLUTION,
) = range(10)
#: the spans of the matrix blocks: for row ``i`` and each ``n``-wide column block ``b`` (``0 .. BLOCK_END - 1``;
#: ``gain`` is four of them, ``joint_torque_model`` two), the columns ``[lo, hi)`` of the block that hold the
#: row's nonzeros, at vector columns ``VEC_SPAN_LO + b`` and ``VEC_SPAN_HI + b`` (``lo = hi = 0`` for none)
VEC_SPAN_LO = 10
VEC_SPAN_HI = VEC_SPAN_LO + BLOCK_END
VECTOR_END = VEC_SPAN_HI + BLOCK_END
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
    "encoder_resolution": VEC_ENCODER_RESOLUTION,
}
# ---------------------------------------------------------------- the scalar settings CF
(
    CF_DT,
    CF_SUBSTEPS,
    CF_STICK_VELOCITY,
    CF_FRICTION,
    CF_DERIVATIVE_FILTER_COEFFICIENT,
    CF_IDEAL_DERIVATIVES,
    CF_OBSERVER_BANDWIDTH,
    CF_RIGID_BODY_PER_PERIOD,
    CF_EXTERNAL_CONTROLLER,
    CF_RIGID_BODY_MODE,
    CF_INERTIA_SCALE,
    CF_GRAVITY_SCALE,
    CF_SMOOTH_STEPS,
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
    "derivative_filter_coefficient": CF_DERIVATIVE_FILTER_COEFFICIENT,
    "ideal_derivatives": CF_IDEAL_DERIVATIVES,
    "observer_bandwidth": CF_OBSERVER_BANDWIDTH,
    "rigid_body_per_period": CF_RIGID_BODY_PER_PERIOD,
    "external_controller": CF_EXTERNAL_CONTROLLER,
    "rigid_body_mode": CF_RIGID_BODY_MODE,
    "inertia_scale": CF_INERTIA_SCALE,
    "gravity_scale": CF_GRAVITY_SCALE,
    "smooth_steps": CF_SMOOTH_STEPS,
}
# ---------------------------------------------------------------- the series IN, the records REC
IN_U0, IN_TAU_EXT, IN_TORQUE_NOISE, IN_FRICTION_FEEDFORWARD = range(4)
IN_END = 4
SERIES: dict[str, int] = {"u0": IN_U0, "tau_ext": IN_TAU_EXT, "torque_noise": IN_TORQUE_NOISE,
                          "friction_feedforward": IN_FRICTION_FEEDFORWARD}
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
_B_ROWS = 12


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


class KernelData(NamedTuple):
    """Everything :func:`run_loop` reads and writes besides the state (module doc), from :func:`pack`;
    then the external controller (:func:`controller_function`) and its memory address, and the compiled
    rigid body (:func:`rigid_body_function`) with its scratch ``RB`` (``M``, ``dg/dq``, a Cholesky factor,
    ``h`` and a right-hand side, ``g`` and the factor's reciprocal diagonal)."""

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
    encoder_resolution: float | np.ndarray,
    derivative_filter_coefficient: float,
    ideal_derivatives: bool,
    observer_bandwidth: float,
    rigid_body_per_period: bool,
    controller: tuple[Any, int] | None = None,
    rigid_body: tuple[Any, int] | None = None,
    inertia_scale: float = 1.0,
    gravity_scale: float = 1.0,
    friction_feedforward: np.ndarray | None = None,
    smooth_steps: int | None = None,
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
    smooth_steps
        RK4 steps of a smooth period, one in which no motor's friction switches (at most ``substeps``; default
        ``substeps``): the loop tries the period in these, and takes it again in ``substeps`` where a motor
        sticks, reverses or breaks away.
    stick_velocity, friction
        The stick band [rad/s]; whether the plant has friction.
    encoder_resolution, derivative_filter_coefficient, ideal_derivatives
        Encoder quantum [rad] of every motor or per motor (0 for none); ``1 - exp(-2 pi f_c dt)`` of the derivative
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
    friction_feedforward
        Per control period, shape ``(N, n)``: the friction feed-forward inside ``u0`` [N m], motor coordinates;
        the friction observer leaves it out of the command it integrates, so that it estimates the friction
        the feed-forward leaves (default zeros).
    """
    n = int(np.shape(T)[0])
    N = int(np.shape(u0)[0])
    P = np.zeros((n, n * BLOCK_END + VECTOR_END))
    blocks = {"T": T, "K": K, "D": D, "M_inv": M_inv, "gain": gain, "joint_torque_model": joint_torque_model}
    for name, block in blocks.items():
        first, width = BLOCKS[name]
        P[:, n * first : n * (first + width)] = block
    v0 = n * BLOCK_END
    Jm = np.asarray(motor_inertia, dtype=float)
    for name, vec in (
        ("gravity_amplitude", gravity_amplitude), ("motor_inertia", Jm), ("motor_inertia_inv", 1.0 / Jm),
        ("coulomb", coulomb), ("viscous", viscous), ("load", load), ("torque_limit", torque_limit),
        ("encoder_resolution", encoder_resolution),
    ):  # fmt: skip
        P[:, v0 + VECTORS[name]] = vec
    CF = np.zeros(CF_END)
    for name, value in (
        ("dt", dt), ("substeps", substeps), ("stick_velocity", stick_velocity), ("friction", friction),
        ("derivative_filter_coefficient", derivative_filter_coefficient),
        ("ideal_derivatives", ideal_derivatives), ("observer_bandwidth", observer_bandwidth),
        ("rigid_body_per_period", rigid_body_per_period), ("external_controller", controller is not None),
        ("inertia_scale", inertia_scale), ("gravity_scale", gravity_scale),
        ("smooth_steps", substeps if smooth_steps is None else min(int(smooth_steps), int(substeps))),
    ):  # fmt: skip
        CF[SETTINGS[name]] = float(value)
    function, memory = (controller_function(), 0) if controller is None else controller
    rigid_fn, mode = (rigid_body_function(), RB_HELD) if rigid_body is None else rigid_body
    CF[CF_RIGID_BODY_MODE] = float(mode)
    _set_spans(P, held=rigid_body is None and not rigid_body_per_period)
    IN = np.empty((IN_END, N, n))
    IN[IN_U0], IN[IN_TAU_EXT], IN[IN_TORQUE_NOISE] = u0, tau_ext, torque_noise
    IN[IN_FRICTION_FEEDFORWARD] = 0.0 if friction_feedforward is None else friction_feedforward
    return KernelData(
        P, CF, IN, np.zeros((_W_ROWS, n)), np.zeros((_S_ROWS, n)), np.zeros((_B_ROWS, 4 * n)),
        np.zeros((REC_END, N, n)), function, np.uint64(memory), rigid_fn, np.zeros((5, n, n)),
    )  # fmt: skip


def _set_spans(P: np.ndarray, held: bool) -> None:
    """The spans of ``P``'s matrix blocks (``VEC_SPAN_LO``, ``VEC_SPAN_HI``): the compiled loop sums each row of a
    block over its span only, so that joints the matrices do not couple cost no arithmetic (a model of 200
    single joints is 200 small problems). The order of every sum is kept, so the results are the same as over
    the whole row. ``M_inv`` and ``G_q`` span whole rows unless ``held`` (the loop writes them per period)."""
    n = P.shape[0]
    v0 = n * BLOCK_END
    nonzero = P[:, :v0].reshape(n, BLOCK_END, n) != 0.0  # [row, block, column]; NaN counts as nonzero
    has = nonzero.any(axis=2)
    lo = np.where(has, nonzero.argmax(axis=2), 0)
    hi = np.where(has, n - nonzero[:, :, ::-1].argmax(axis=2), 0)
    if not held:
        lo[:, [BLK_M_INV, BLK_G_Q]], hi[:, [BLK_M_INV, BLK_G_Q]] = 0, n
    P[:, v0 + VEC_SPAN_LO : v0 + VEC_SPAN_LO + BLOCK_END] = lo
    P[:, v0 + VEC_SPAN_HI : v0 + VEC_SPAN_HI + BLOCK_END] = hi


def unpack(data: KernelData) -> dict[str, Any]:
    """Every named input of :func:`pack` read back from the layout (for tests and inspection).

    Matrix blocks and vectors by their names (plus ``G_q``, ``bias``, ``q_ref`` and the
    derived ``motor_inertia_inv``), settings as floats (``substeps``, ``smooth_steps`` ints, flags bools),
    series as ``(N, n)`` views.
    """
    P = data.P
    n = P.shape[0]
    out: dict[str, Any] = {name: P[:, n * a : n * (a + w)] for name, (a, w) in BLOCKS.items()}
    out.update({name: P[:, n * BLOCK_END + v] for name, v in VECTORS.items()})
    for name, i in SETTINGS.items():
        value = float(data.CF[i])
        if name in ("substeps", "smooth_steps", "rigid_body_mode"):
            out[name] = int(value)
        else:
            out[name] = value > 0.0 if name in _FLAGS else value
    out.update({name: data.IN[i] for name, i in SERIES.items()})
    return out


_FLAGS = ("friction", "ideal_derivatives", "rigid_body_per_period", "external_controller")


def records(data: KernelData) -> dict[str, np.ndarray]:
    """The recorded signals (:data:`RECORDS`), each a view of shape ``(N, n)``; the one place that reads ``REC``."""
    return {name: data.REC[i] for name, i in RECORDS.items()}


def fingerprint() -> str:
    """SHA-256 [16 hex digits] of every slot number of the layout, by name: the constants of this module
    the compiled code reads (module doc)."""
    slots = sorted((name, value) for name, value in globals().items() if name.lstrip("_").isupper()
                   and type(value) is int)  # fmt: skip
    return hashlib.sha256(repr(slots).encode()).hexdigest()[:16]
