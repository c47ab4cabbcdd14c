"""A joint group: a single joint or the joints coupled by one transmission (eq. 1, 3, 8 in [LeTien2007]).

Each group has its own coupling ``T_i`` (``theta_i = T_i theta_m,i``), stiffness ``K_i`` and damping
``D_i`` in link coordinates; the robot's ``K``, ``D`` and ``T`` are block diagonal over the groups.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .._checks import (
    FloatArray,
    as_matrix,
    check_invertible,
    check_positive_definite,
    check_range,
    check_smallest_eigenvalue,
)
from ..errors import ValidationError
from .coupling import DIFFERENTIAL_GEAR

__all__ = ["MAX_STIFFNESS", "MIN_STIFFNESS", "JointGroup", "make_group"]

#: The range of a joint stiffness [N m/rad]: the entries of ``K_i`` up to the largest, its smallest eigenvalue
#: at least the smallest (a hair spring is 1e-6; the elastic joints of robots are 1e2 to 1e6). A stiffness of
#: 1e-300 overflowed ``eig(K^-1 J)`` and every design after it.
MIN_STIFFNESS, MAX_STIFFNESS = 1e-3, 1e9


@dataclass(frozen=True, eq=False)
class JointGroup:
    """A single joint or a set of joints coupled by their transmission.

    Attributes
    ----------
    joints : tuple of str
        The group's joint names, in the robot's link order.
    indices : tuple of int
        Their positions in the robot's joint list.
    coupling : numpy.ndarray, shape (k, k)
        ``T_i`` of eq. 1: ``theta_i = T_i theta_m,i``.
    stiffness : numpy.ndarray, shape (k, k)
        ``K_i`` [N m/rad], link coordinates, symmetric positive definite.
    damping : numpy.ndarray, shape (k, k)
        ``D_i`` [N m s/rad], link coordinates, symmetric positive definite.
    coupling_kind : str
        ``"identity"``, ``"differential"`` (eq. 3) or ``"matrix"``: how the model
        file wrote the coupling.
    """

    joints: tuple[str, ...]
    indices: tuple[int, ...]
    coupling: FloatArray
    stiffness: FloatArray
    damping: FloatArray
    coupling_kind: str = "matrix"

    @property
    def size(self) -> int:
        """Number of joints in the group."""
        return len(self.joints)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, JointGroup):
            return NotImplemented
        return (
            self.joints == other.joints
            and self.indices == other.indices
            and self.coupling_kind == other.coupling_kind
            and all(
                np.array_equal(a, b)
                for a, b in (
                    (self.coupling, other.coupling),
                    (self.stiffness, other.stiffness),
                    (self.damping, other.damping),
                )
            )
        )

    __hash__ = None  # type: ignore[assignment]


def make_group(
    joints: Sequence[str],
    all_joints: Sequence[str],
    stiffness: object,
    damping: object,
    coupling: object | str | None = None,
    where: str = "group",
) -> JointGroup:
    """Validate one group's data and build its :class:`JointGroup`.

    Parameters
    ----------
    joints
        The group's joint names.
    all_joints
        The robot's joints in link order (the group is re-sorted to that order).
    stiffness, damping
        ``K_i`` [N m/rad] and ``D_i`` [N m s/rad] in the order of ``joints`` as given;
        a number for a group of one. ``K_i`` within :data:`MIN_STIFFNESS` (smallest
        eigenvalue) and :data:`MAX_STIFFNESS` (entries), ``D_i`` entries up to 1e6.
    coupling
        ``None`` or ``"identity"``, ``"differential"`` (eq. 3, pairs only), or a square matrix.
    where
        Prefix for error messages (``groups[1]``).
    """
    k = len(joints)
    missing = [j for j in joints if j not in all_joints]
    if missing:
        raise ValidationError(f"{where}.joints", f"names among {list(all_joints)}", f"unknown {missing}")
    K = check_range(as_matrix(stiffness, f"{where}.stiffness", k), f"{where}.stiffness", "a joint stiffness",
                    "N m/rad", MAX_STIFFNESS)  # fmt: skip
    K = check_positive_definite(K, f"{where}.stiffness")
    check_smallest_eigenvalue(K, f"{where}.stiffness", "a joint stiffness", "N m/rad", MIN_STIFFNESS)
    D = check_range(as_matrix(damping, f"{where}.damping", k), f"{where}.damping", "a joint damping", "N m s/rad", 1e6)
    D = check_positive_definite(D, f"{where}.damping")
    kind: str
    if coupling is None or (isinstance(coupling, str) and coupling == "identity"):
        T = np.eye(k)
        kind = "identity"
    elif isinstance(coupling, str):
        if coupling != "differential":
            raise ValidationError(f"{where}.coupling", "'identity', 'differential' or a square matrix", repr(coupling))
        if k != 2:
            raise ValidationError(f"{where}.coupling", "a group of 2 joints for 'differential'", f"{k} joints")
        T = DIFFERENTIAL_GEAR.copy()
        kind = "differential"
    else:
        T = check_invertible(as_matrix(coupling, f"{where}.coupling", k), f"{where}.coupling")
        kind = "matrix"
    # re-sort to link order
    order = sorted(range(k), key=lambda a: list(all_joints).index(joints[a]))
    idx = tuple(list(all_joints).index(joints[a]) for a in order)
    P = np.ix_(order, order)
    # motors follow their joints: rows (joints) and columns (motors) are permuted alike
    T = T[P]
    if kind == "differential" and not np.array_equal(T, DIFFERENTIAL_GEAR):
        kind = "matrix"  # the pair was written against link order: keep the permuted block
    return JointGroup(tuple(joints[a] for a in order), idx, T, K[P], D[P], kind)
