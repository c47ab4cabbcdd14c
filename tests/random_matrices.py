"""Seeded random matrices for tests that draw with a numpy Generator (hypothesis strategies are in conftest)."""

from __future__ import annotations

import numpy as np


def orthogonal(rng: np.random.Generator, k: int) -> np.ndarray:
    """A random orthogonal ``(k, k)`` matrix (QR of a Gaussian matrix, signs fixed)."""
    Q, R = np.linalg.qr(rng.normal(size=(k, k)))
    return Q * np.sign(np.diag(R))


def spd(rng: np.random.Generator, k: int, scale: float, cond: float = 10.0) -> np.ndarray:
    """Symmetric positive definite ``(k, k)`` with eigenvalues log-uniform in ``[scale / cond, scale]``."""
    U = orthogonal(rng, k)
    S = U @ np.diag(scale * cond ** -rng.random(k)) @ U.T
    return 0.5 * (S + S.T)
