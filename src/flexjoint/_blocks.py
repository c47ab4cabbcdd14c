"""Joints that a linear loop does not couple: its matrices split into independent blocks, one per group of
joints (connected components), each solved on its own (eigenvalues, a matrix exponential, a Lyapunov
equation): a robot of many uncoupled joints costs many small problems instead of one large one.

A loop's state stacks ``k`` blocks of ``n`` (``[theta, dtheta, q, dq]`` and the controller's memory); joint
``j`` owns the entries ``j + b n`` of every block ``b``.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse.csgraph
from numpy.typing import NDArray

__all__ = ["block_pattern", "joint_components", "states_of"]


def block_pattern(A: NDArray[np.float64], n: int) -> NDArray[np.bool_]:
    """Which joints ``A`` couples, shape ``(n, n)``: entry ``(i, j)`` is true where any ``n x n`` block of ``A``
    (shape ``(a n, b n)``) links row joint ``i`` to column joint ``j``."""
    a, b = A.shape[0] // n, A.shape[1] // n
    return np.asarray((A.reshape(a, n, b, n) != 0.0).any(axis=(0, 2)))


def joint_components(coupled: NDArray[np.bool_]) -> list[NDArray[np.intp]]:
    """The groups of joints (sorted index arrays) that ``coupled`` (shape ``(n, n)``) links, directly or not."""
    n = coupled.shape[0]
    count, label = scipy.sparse.csgraph.connected_components(coupled | coupled.T, directed=False)
    if count == 1:
        return [np.arange(n, dtype=np.intp)]
    return [np.flatnonzero(label == c).astype(np.intp) for c in range(count)]


def states_of(joints: NDArray[np.intp], n: int, k: int) -> NDArray[np.intp]:
    """The state indices of ``joints`` in a state of ``k`` blocks of ``n``, block by block."""
    return np.concatenate([joints + b * n for b in range(k)]).astype(np.intp)
