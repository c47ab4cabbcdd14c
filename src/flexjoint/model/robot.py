"""The flexible-joint robot: joint groups, motors and link-side dynamics (eq. 4-8, 17-20 in [LeTien2007]).

In motor coordinates (eq. 4-6)::

    u_m = J_m thdd_m + T^T (tau + D K^-1 dtau) + tau_fric_m
    tau + D K^-1 dtau = M(q) qdd + C(q, dq) dq + g(q)
    tau = K (T theta_m - q)

and in link coordinates (eq. 17-20), with ``theta = T theta_m``::

    u = J thdd + tau + D K^-1 dtau,   u = T^-T (u_m - tau_fric_m),   J = T^-T J_m T^-1.

``K`` and ``D`` are block diagonal over the joint groups (eq. 8), each block
symmetric positive definite, in link coordinates.
"""

from __future__ import annotations

import functools
import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._checks import (
    FloatArray,
    as_vector,
    check_positive,
    check_range,
)
from .._json import jsonable
from ..errors import ValidationError
from .coupling import Transmission
from .friction import Friction
from .group import JointGroup, make_group
from .measurement import MeasurementChain
from .modal import GroupModes, double_diagonalize, free_frequencies_hz, locked_hz
from .rigid import RigidBody
from .sensors import Sensors
from .worst_case import WorstCase, worst_case_configuration

__all__ = ["FlexibleJointRobot", "JointGroup", "Motors", "make_group"]  # the group's are re-exported


#: The largest joint angle accepted in a configuration or reference [rad], for joints without limits too
MAX_ANGLE = 1e4
#: The largest ratio of the eigenvalues of the motor inertia in link coordinates ``J``: beyond it ``J`` is singular
#: in floating point (a coupling ``diag(1e6, 1e-6)`` makes it 1e24), and the gains file refuses a design's controller
#: model with it
MAX_INERTIA_SPREAD = 1e12
#: The range of a motor's torque limit [N m] (a limit of 1e-300 made the command budget's shares 1e300 %)
MIN_TORQUE_LIMIT, MAX_TORQUE_LIMIT = 1e-6, 1e6


def _equal_or_none(a: FloatArray | None, b: FloatArray | None) -> bool:
    if a is None or b is None:
        return a is None and b is None
    return bool(np.array_equal(a, b))


@dataclass(frozen=True, eq=False)
class Motors:
    """The motors, in motor coordinates, one entry per motor.

    Attributes
    ----------
    inertia : numpy.ndarray, shape (n,)
        ``J_m`` [kg m^2]: rotor inertia reflected through the gear (diagonal of ``J_m``).
    torque_constant : numpy.ndarray or None, shape (n,)
        [N m/A], torque per ampere after the gear; ``None`` when unknown.
    torque_limit : numpy.ndarray or None, shape (n,)
        [N m], largest motor torque after the gear; ``None`` for unlimited.
    friction : Friction or None
        Eq. 14; ``None`` for no friction.
    """

    inertia: FloatArray
    torque_constant: FloatArray | None = None
    torque_limit: FloatArray | None = None
    friction: Friction | None = None

    @classmethod
    def create(
        cls,
        inertia: object,
        torque_constant: object | None = None,
        torque_limit: object | None = None,
        friction: Friction | None = None,
    ) -> Motors:
        """Validate and build; every array must have one entry per motor.

        Parameters
        ----------
        inertia, torque_constant, torque_limit, friction
            The attributes above ([kg m^2], [N m/A], [N m], eq. 14), arrays of shape ``(n,)``, positive
            (inertia 1e-9 to 1e4, torque constant 1e-6 to 1e4, limit :data:`MIN_TORQUE_LIMIT` to
            :data:`MAX_TORQUE_LIMIT`);
            ``None`` for an unknown torque constant, no torque limit, no friction.
        """
        J_m = check_positive(as_vector(inertia, "motors.inertia"), "motors.inertia")
        check_range(J_m, "motors.inertia", "a motor inertia", "kg m^2", 1e4, 1e-9)
        n = J_m.shape[0]
        kt = None
        if torque_constant is not None:
            kt = check_positive(as_vector(torque_constant, "motors.torque_constant", n), "motors.torque_constant")
            check_range(kt, "motors.torque_constant", "a torque constant", "N m/A", 1e4, 1e-6)
        lim = None
        if torque_limit is not None:
            lim = check_positive(as_vector(torque_limit, "motors.torque_limit", n), "motors.torque_limit")
            check_range(lim, "motors.torque_limit", "a torque limit", "N m", MAX_TORQUE_LIMIT, MIN_TORQUE_LIMIT)
        if friction is not None and friction.n != n:
            raise ValidationError("motors.friction", f"{n} motors", f"{friction.n}")
        return cls(J_m, kt, lim, friction)

    @property
    def n(self) -> int:
        """Number of motors."""
        return int(self.inertia.shape[0])

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Motors):
            return NotImplemented
        fa, fb = self.friction, other.friction
        same_friction = (fa is None and fb is None) or (
            fa is not None
            and fb is not None
            and fa.stick_velocity == fb.stick_velocity
            and all(
                np.array_equal(x, y)
                for x, y in ((fa.coulomb, fb.coulomb), (fa.viscous, fb.viscous), (fa.load, fb.load))
            )
        )
        return (
            bool(np.array_equal(self.inertia, other.inertia))
            and _equal_or_none(self.torque_constant, other.torque_constant)
            and _equal_or_none(self.torque_limit, other.torque_limit)
            and same_friction
        )

    __hash__ = None  # type: ignore[assignment]


@dataclass(frozen=True, eq=False)
class FlexibleJointRobot:
    """A robot with elastic joints and coupled transmissions (immutable).

    Parameters
    ----------
    name
        A short name (``testbed-45``).
    joints
        Joint names in link order, length ``n``.
    groups
        A partition of the joints into groups (:class:`JointGroup`).
    motors
        The ``n`` motors; motor ``k`` belongs to the group of joint ``k``.
    rigid_body
        Link-side dynamics (:class:`~flexjoint.model.rigid.RigidBody`).
    description
        One line about the robot.
    sensors
        What the controller measures (:class:`~flexjoint.model.sensors.Sensors`); default
        a 21-bit motor encoder, 0.02 N m torque-sensor noise, 1 kHz derivative filters.
    home
        The operating point [rad], shape ``(n,)``, within the joint limits: where scenarios
        start and where the design and the certificate look when no configuration is given
        (:attr:`operating_point`); default ``None`` (zeros).
    measurement
        How a test-bed records its signals: torque-sensor offsets and signal delays
        (:class:`~flexjoint.model.measurement.MeasurementChain`), used by synthetic
        experiments; default none.

    Attributes
    ----------
    transmission : Transmission
        ``T`` (eq. 7) and the coordinate conversions.
    K, D : numpy.ndarray, shape (n, n)
        Stiffness [N m/rad] and damping [N m s/rad], link coordinates, block diagonal.
    J_m : numpy.ndarray, shape (n, n)
        Motor inertia [kg m^2], motor coordinates, diagonal.
    J : numpy.ndarray, shape (n, n)
        Motor inertia in link coordinates, ``T^-T J_m T^-1`` (eq. 20).
    """

    name: str
    joints: tuple[str, ...]
    groups: tuple[JointGroup, ...]
    motors: Motors
    rigid_body: RigidBody
    description: str = ""
    sensors: Sensors = field(default_factory=Sensors)
    home: FloatArray | None = None
    measurement: MeasurementChain = field(default_factory=MeasurementChain)
    transmission: Transmission = field(init=False)
    K: FloatArray = field(init=False)
    D: FloatArray = field(init=False)
    J_m: FloatArray = field(init=False)
    J: FloatArray = field(init=False)

    def __post_init__(self) -> None:
        setattr_ = object.__setattr__  # frozen: the derived fields are set once, here
        setattr_(self, "joints", tuple(self.joints))
        setattr_(self, "groups", tuple(self.groups))
        n = len(self.joints)
        if len(set(self.joints)) != n:
            dup = sorted({j for j in self.joints if self.joints.count(j) > 1})
            raise ValidationError("joints", "unique joint names", f"duplicates {dup}")
        seen: list[int] = []
        for g in self.groups:
            seen.extend(g.indices)
        if sorted(seen) != list(range(n)):
            raise ValidationError("groups", f"a partition of the {n} joints", f"group indices {sorted(seen)}")
        if self.motors.n != n:
            raise ValidationError("motors", f"{n} motors (one per joint)", f"{self.motors.n}")
        if not isinstance(self.sensors, Sensors):
            raise ValidationError("sensors", "a flexjoint.model.Sensors", type(self.sensors).__name__)
        self.sensors.check(n=n, joints=self.joints)
        if not isinstance(self.measurement, MeasurementChain):
            raise ValidationError("measurement", "a flexjoint.model.MeasurementChain", type(self.measurement).__name__)
        MeasurementChain.create(n, self.measurement.offsets, self.measurement.delays_s)  # the columns exist
        if not isinstance(self.rigid_body, RigidBody):
            raise ValidationError(
                "rigid_body",
                "a flexjoint.model.RigidBody (subclass it: n, mass_matrix, nonlinear_effects, gravity, "
                "potential_energy)",
                type(self.rigid_body).__name__,
            )
        if self.rigid_body.n != n:
            raise ValidationError("rigid_body", f"dynamics of {n} joints", f"{self.rigid_body.n}")
        if self.home is not None:
            home = as_vector(self.home, "home", n)
            home.setflags(write=False)
            setattr_(self, "home", home)
            self.check_within_limits(home, "home")
        transmission = Transmission([g.coupling for g in self.groups], [g.indices for g in self.groups])
        K = np.zeros((n, n))
        D = np.zeros((n, n))
        for g in self.groups:
            sel = np.ix_(g.indices, g.indices)
            K[sel] = g.stiffness
            D[sel] = g.damping
        J_m = np.diag(self.motors.inertia)
        J = transmission.inertia_to_link(J_m)
        ev = np.linalg.eigvalsh(0.5 * (J + J.T))  # as a gains file's controller model must be (design.gains_file)
        if ev[0] <= ev[-1] / MAX_INERTIA_SPREAD:
            raise ValidationError(
                "motors.inertia", f"motor inertias whose J = T^-T J_m T^-1 in link coordinates (with the groups' "
                f"couplings) has eigenvalues within {MAX_INERTIA_SPREAD:.0e} of each other",
                f"eigenvalues from {ev[0]:.3g} to {ev[-1]:.3g} kg m^2",
            )  # fmt: skip
        setattr_(self, "transmission", transmission)
        setattr_(self, "K", K)
        setattr_(self, "D", D)
        setattr_(self, "J_m", J_m)
        setattr_(self, "J", 0.5 * (J + J.T))

    # ------------------------------------------------------------------ basics
    @property
    def n(self) -> int:
        """Number of joints (and of motors)."""
        return len(self.joints)

    @property
    def T(self) -> FloatArray:
        """The coupling matrix ``T`` (eq. 7), shape ``(n, n)``."""
        return self.transmission.T

    @property
    def friction(self) -> Friction:
        """Motor friction (eq. 14); zero friction when the model has none."""
        return self.motors.friction if self.motors.friction is not None else Friction.none(self.n)

    def index(self, joint: str) -> int:
        """Position of a joint in link order.

        Parameters
        ----------
        joint
            A joint's name, one of :attr:`joints`.
        """
        try:
            return self.joints.index(joint)
        except ValueError:
            raise ValidationError("joint", f"one of {list(self.joints)}", repr(joint)) from None

    def group_of(self, joint: str | int) -> int:
        """Index of the group that holds a joint (by name or link index).

        Parameters
        ----------
        joint
            A joint's name, or its index in link order.
        """
        i = self.index(joint) if isinstance(joint, str) else int(joint)
        for gi, g in enumerate(self.groups):
            if i in g.indices:
                return gi
        raise ValidationError("joint", f"an index in 0..{self.n - 1}", str(joint))

    def is_coupled(self) -> bool:
        """True when any group has more than one joint with off-diagonal coupling."""
        off = self.K - np.diag(np.diag(self.K))
        Moff = self.mass_matrix(np.zeros(self.n))
        Moff = Moff - np.diag(np.diag(Moff))
        return bool(np.any(off) or np.any(self.J - np.diag(np.diag(self.J))) or np.any(Moff))

    def mass_matrix(self, q: object) -> FloatArray:
        """``M(q)`` [kg m^2], shape ``(n, n)``.

        Parameters
        ----------
        q
            Link positions [rad], shape ``(n,)``.
        """
        return self.rigid_body.mass_matrix(as_vector(q, "q", self.n))

    @functools.cached_property
    def worst_case(self) -> tuple[WorstCase, ...]:
        """Per group, the configuration where its inertia block is heaviest (:mod:`.worst_case`).

        Computed on first use (tens of milliseconds per group for a URDF robot) and kept:
        the robot is immutable, so a design sweep searches once.
        """
        rb = self.rigid_body
        return tuple(
            worst_case_configuration(rb.mass_matrix, g.indices, rb.joint_ranges(), group=gi)
            for gi, g in enumerate(self.groups)
        )

    @functools.cached_property
    def fingerprint(self) -> str:
        """A short hash [hex] of everything that shapes the dynamics and the design: the joints,
        ``K``, ``D``, ``J_m``, ``T``, the motors' limits and friction, the sensors (not the link encoder, which
        the controller does not read), the rigid body (for a URDF: its file's bytes and the locked joints) and
        ``home``. Gains record it
        (:attr:`~flexjoint.design.gains.Gains.model`) so that they can tell the model they were made for."""
        h = hashlib.sha256()
        h.update(json.dumps(list(self.joints)).encode())
        for A in (self.K, self.D, self.J_m, self.T, self.operating_point):
            h.update(np.ascontiguousarray(A, dtype=float).tobytes())
        mo = self.motors
        for v in (mo.torque_limit, None if mo.friction is None else mo.friction.coulomb,
                  None if mo.friction is None else mo.friction.viscous):  # fmt: skip
            h.update(b"-" if v is None else np.ascontiguousarray(v, dtype=float).tobytes())
        read = self.sensors.to_dict()
        del read["link_encoder_resolution"]  # the controller reads no link encoder (and older gains keep their model)
        h.update(json.dumps(read, sort_keys=True, default=str).encode())
        try:
            entry = dict(self.rigid_body.model_file_entry(None))
        except ValidationError:  # a user's rigid body: its class and its dynamics at the operating point
            q = self.operating_point
            entry = {"class": type(self.rigid_body).__name__}
            for A in (self.rigid_body.mass_matrix(q), self.rigid_body.gravity(q)):
                h.update(np.ascontiguousarray(A, dtype=float).tobytes())
        path = entry.pop("path", None)
        h.update(json.dumps(jsonable(entry), sort_keys=True, default=str).encode())
        if path is not None and Path(path).is_file():
            h.update(Path(path).read_bytes())
        return h.hexdigest()[:16]

    @property
    def operating_point(self) -> FloatArray:
        """``home`` [rad], or zeros for a robot without one, shape ``(n,)`` (a fresh array)."""
        return np.zeros(self.n) if self.home is None else np.array(self.home)

    def configuration(self, q: object | None, name: str = "q") -> FloatArray:
        """A configuration [rad], shape ``(n,)``: ``q`` checked against the joint limits, or the operating point.

        Parameters
        ----------
        q
            Link positions [rad], shape ``(n,)``; ``None`` for the operating point (:attr:`operating_point`).
        name
            The argument's name, for the messages.

        Raises
        ------
        ValidationError
            For a wrong shape or a joint outside its limits, naming the joint.
        """
        if q is None:
            return self.operating_point
        return self.check_within_limits(as_vector(q, name, self.n), name)

    def check_within_limits(self, q: object, name: str = "q") -> FloatArray:
        """Check configurations against the rigid body's joint limits; return them as an array.

        Parameters
        ----------
        q
            Positions [rad], shape ``(n,)`` or ``(k, n)``.
        name
            The argument's name, for the message (``waypoints``).

        Raises
        ------
        ValidationError
            Naming the row (for ``(k, n)``), the joint, its limits and the value.
        """
        Q = np.asarray(q, dtype=float)
        lo, hi = self.rigid_body.joint_limits()
        # a joint without limits still turns less than MAX_ANGLE (about 1600 turns): beyond is no configuration
        lo, hi = np.maximum(lo, -MAX_ANGLE), np.minimum(hi, MAX_ANGLE)
        bad = np.argwhere((Q < lo) | (Q > hi) | ~np.isfinite(Q))
        if bad.size:
            where = tuple(int(v) for v in bad[0])
            j = where[-1]
            label = f"{name}[{where[0]}]" if Q.ndim == 2 else name
            raise ValidationError(
                label,
                f"joint {self.joints[j]} within its limits [{lo[j]:.4g}, {hi[j]:.4g}] rad",
                f"{Q[where]:.4g} rad",
            )
        return Q

    def block(self, A: FloatArray, group: int) -> FloatArray:
        """The ``(k, k)`` block of an ``(n, n)`` matrix that belongs to a group.

        Parameters
        ----------
        A, group
            A matrix in link coordinates, shape ``(n, n)`` (``K``, ``D``, ``J``, ``M(q)``, a gain, ...), and
            the group's index in :attr:`groups`.
        """
        ix = self.groups[group].indices
        return A[np.ix_(ix, ix)]

    # ---------------------------------------------------- coordinate conversion
    def motor_command_to_link(self, u_m: object, tau_fric_m: object | None = None) -> FloatArray:
        """Motor torques to the link-coordinate input, ``u = T^-T (u_m - tau_fric_m)`` (eq. 19).

        Parameters
        ----------
        u_m, tau_fric_m
            Motor torques and motor friction torques [N m], motor coordinates, shape ``(n,)``; no friction by default.
        """
        u_m = as_vector(u_m, "u_m", self.n)
        if tau_fric_m is not None:
            u_m = u_m - as_vector(tau_fric_m, "tau_fric_m", self.n)
        return self.transmission.T_inv.T @ u_m

    def link_command_to_motor(self, u: object, tau_fric_m: object | None = None) -> FloatArray:
        """Inverse of eq. 19: ``u_m = T^T u + tau_fric_m``.

        Parameters
        ----------
        u, tau_fric_m
            Input torques [N m], link coordinates, and the motor friction torques to add [N m], motor
            coordinates, shape ``(n,)`` each; no friction by default.
        """
        u_m = self.transmission.T.T @ as_vector(u, "u", self.n)
        if tau_fric_m is not None:
            u_m = u_m + as_vector(tau_fric_m, "tau_fric_m", self.n)
        return u_m

    # ----------------------------------------------------------- modal analysis
    def modal_analysis(self, q: object | None = None) -> list[GroupModes]:
        """Open-loop modes of every group at configuration ``q`` (default: zeros).

        For group ``i`` the eigenproblem of ``K_i`` and the group's block ``M_i`` of
        ``M(q)`` (eq. 24): mode shapes ``Q_i``, modal inertias ``M_Q,i`` and the
        locked-motor natural frequencies; also the free-motor resonances.

        Parameters
        ----------
        q
            Link positions [rad] at which ``M(q)`` is evaluated, shape ``(n,)``; default zeros.

        Returns
        -------
        list of GroupModes
            One entry per group, in group order; modes ascending in ``M_Q``.
        """
        qv = np.zeros(self.n) if q is None else as_vector(q, "q", self.n)
        M = self.rigid_body.mass_matrix(qv)
        out = []
        for gi, g in enumerate(self.groups):
            K_i = g.stiffness
            M_i = self.block(M, gi)
            Q, M_Q = double_diagonalize(K_i, M_i)
            locked = locked_hz(M_Q)
            free = free_frequencies_hz(K_i, self.block(self.J, gi), M_i)
            out.append(GroupModes(gi, g.joints, Q, M_Q, locked, free))
        return out

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, FlexibleJointRobot):
            return NotImplemented
        return (
            self.name == other.name
            and self.joints == other.joints
            and self.groups == other.groups
            and self.motors == other.motors
            and self.rigid_body == other.rigid_body
            and self.sensors == other.sensors
            and np.array_equal(self.operating_point, other.operating_point)
            and (self.home is None) == (other.home is None)
        )

    __hash__ = None  # type: ignore[assignment]
