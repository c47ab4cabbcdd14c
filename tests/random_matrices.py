"""Seeded random matrices and robots for tests drawing with a numpy Generator (hypothesis strategies: conftest)."""

from __future__ import annotations

import numpy as np

from flexjoint.model import ConstantInertia, FlexibleJointRobot, Motors, make_group


def orthogonal(rng: np.random.Generator, k: int) -> np.ndarray:
    """A random orthogonal ``(k, k)`` matrix (QR of a Gaussian matrix, signs fixed)."""
    Q, R = np.linalg.qr(rng.normal(size=(k, k)))
    return Q * np.sign(np.diag(R))


def spd(rng: np.random.Generator, k: int, scale: float, cond: float = 10.0) -> np.ndarray:
    """Symmetric positive definite ``(k, k)`` with eigenvalues log-uniform in ``[scale / cond, scale]``."""
    U = orthogonal(rng, k)
    S = U @ np.diag(scale * cond ** -rng.random(k)) @ U.T
    return 0.5 * (S + S.T)


def random_robot(rng: np.random.Generator) -> FlexibleJointRobot:
    """A random well-posed robot: 1-4 joints in groups of 1-3 (given in any order), identity, differential
    or general couplings, D not proportional to K, a full constant M."""
    n = int(rng.integers(1, 5))
    joints = tuple(f"j{i}" for i in range(n))
    perm = [int(i) for i in rng.permutation(n)]
    groups = []
    while perm:
        k = int(rng.integers(1, min(3, len(perm)) + 1))
        ix, perm = sorted(perm[:k]), perm[k:]
        kind = rng.choice(["identity", "differential" if k == 2 else "identity", "matrix"])
        T = orthogonal(rng, k) @ np.diag(rng.uniform(0.5, 2.0, k)) if kind == "matrix" else str(kind)
        given_order = [joints[i] for i in rng.permutation(ix)]
        groups.append(make_group(given_order, joints, spd(rng, k, 10 ** rng.uniform(2.7, 3.7)), spd(rng, k, 3.0), T))
    motors = Motors.create(rng.uniform(0.05, 0.5, n))
    rigid = ConstantInertia(spd(rng, n, 10 ** rng.uniform(-1.3, 0)), rng.uniform(-20.0, 20.0, n))
    return FlexibleJointRobot("random", joints, tuple(groups), motors, rigid)
