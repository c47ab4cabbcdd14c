"""Shared hypothesis strategies and fixtures for the model-layer tests.

The strategies draw well-posed parameters only: symmetric positive definite
blocks with a bounded condition number, invertible couplings with singular
values in ``[0.2, 5]``, and random partitions of the joints into groups of 1-4
(not contiguous in link order).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from flexjoint.model import (
    ConstantInertia,
    FlexibleJointRobot,
    Friction,
    Motors,
    load_model,
    make_group,
)

settings.register_profile(
    "flexjoint",
    max_examples=40,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
settings.load_profile("flexjoint")

unit = st.floats(-1.0, 1.0, allow_nan=False, allow_subnormal=False)
sizes = st.integers(1, 4)


def log_uniform(lo: float, hi: float) -> st.SearchStrategy[float]:
    """Positive floats spread evenly over the decades ``[lo, hi]``."""
    return st.floats(np.log10(lo), np.log10(hi)).map(lambda e: float(10.0**e))


def vectors(n: int, lo: float = -1.0, hi: float = 1.0) -> st.SearchStrategy[np.ndarray]:
    """Float vectors of shape ``(n,)`` with entries in ``[lo, hi]``."""
    return arrays(np.float64, (n,), elements=st.floats(lo, hi, allow_subnormal=False))


@st.composite
def spd_matrices(draw: st.DrawFn, k: int, lo: float = 1e-2, hi: float = 1e4) -> np.ndarray:
    """Symmetric positive definite ``(k, k)``, condition number below ``10 (k^2 + 2)``."""
    A = draw(arrays(np.float64, (k, k), elements=unit))
    d = draw(vectors(k, 0.1, 2.0))
    S = draw(log_uniform(lo, hi)) * (A @ A.T + np.diag(d))
    return 0.5 * (S + S.T)


@st.composite
def orthogonal_matrices(draw: st.DrawFn, k: int) -> np.ndarray:
    """Orthogonal ``(k, k)`` (the Q factor of a random matrix)."""
    Q, _ = np.linalg.qr(draw(arrays(np.float64, (k, k), elements=unit)))
    return Q


@st.composite
def invertible_matrices(draw: st.DrawFn, k: int) -> np.ndarray:
    """Invertible ``(k, k)`` ``U diag(s) V^T``, singular values in ``[0.2, 5]``, any signs."""
    U = draw(orthogonal_matrices(k))
    V = draw(orthogonal_matrices(k))
    return U @ np.diag(draw(vectors(k, 0.2, 5.0))) @ V.T


@st.composite
def partitions(draw: st.DrawFn, n: int) -> list[list[int]]:
    """A partition of ``0..n-1`` into groups of 1-4 indices, each sorted, not contiguous."""
    perm = draw(st.permutations(range(n)))
    out: list[list[int]] = []
    while perm:
        k = draw(st.integers(1, min(4, len(perm))))
        out.append(sorted(perm[:k]))
        perm = perm[k:]
    return out


@st.composite
def couplings(draw: st.DrawFn, k: int) -> object:
    """What a model file may give as a coupling: None, a word or an invertible matrix."""
    words = [None, "identity"] + (["differential"] if k == 2 else [])
    return draw(
        st.sampled_from([*words, "matrix"]).flatmap(lambda w: invertible_matrices(k) if w == "matrix" else st.just(w))
    )


#: Names that YAML reads as something else when written bare.
names = st.sampled_from(["j1", "yes", "null", "~", "1", "2.5", "true", "a: b", "- x", "#c"]) | st.text(
    alphabet="abjxyz019 -_.", min_size=1, max_size=6
)


@st.composite
def robots(draw: st.DrawFn, max_joints: int = 6) -> FlexibleJointRobot:
    """A random well-posed robot: groups, couplings, motors (maybe friction), constant M."""
    n = draw(st.integers(1, max_joints))
    joints = draw(st.lists(names, min_size=n, max_size=n, unique=True))
    groups = []
    for gi, ix in enumerate(draw(partitions(n))):
        k = len(ix)
        given = draw(st.permutations(ix))  # the file may list a group's joints in any order
        groups.append(
            make_group(
                [joints[i] for i in given],
                joints,
                draw(spd_matrices(k)),
                draw(spd_matrices(k)),
                draw(couplings(k)),
                where=f"groups[{gi}]",
            )
        )
    positive = vectors(n, 1e-3, 10.0)
    friction = None
    if draw(st.booleans()):
        friction = Friction.create(
            draw(vectors(n, 0.0, 5.0)),
            draw(vectors(n, 0.0, 5.0)),
            draw(st.none() | vectors(n, 0.0, 0.5)),
            draw(log_uniform(1e-5, 1e-1)),
        )
    motors = Motors.create(draw(positive), draw(st.none() | positive), draw(st.none() | positive), friction)
    rigid = ConstantInertia(draw(spd_matrices(n, 1e-3, 10.0)), draw(st.none() | vectors(n, -50.0, 50.0)))
    return FlexibleJointRobot(draw(names), tuple(joints), tuple(groups), motors, rigid, draw(st.just("") | names))


@pytest.fixture(scope="session")
def testbed() -> FlexibleJointRobot:
    """The built-in coupled joint 4-5 test-bed ([LeTien2007], Table I)."""
    return load_model("testbed-45")
