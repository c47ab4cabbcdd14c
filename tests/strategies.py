"""Random robots and random matrices for the tests: every generator in one place.

Two kinds of generators live here:

* **hypothesis strategies** (plural nouns: ``spd_matrices``, ``couplings``, ``robots``,
  ``robot_specs``, ...), for property tests with ``@given``;
* **numpy-Generator helpers** (``random_*``: ``random_spd``, ``random_robot``, ...), for
  tests that draw from a seeded ``np.random.default_rng(seed)``. Their stream of draws
  is part of the tests that use them (several are derandomized): do not reorder it.

Everything draws well-posed data only: symmetric positive definite blocks with a
bounded condition number, invertible couplings with bounded singular values, and
joints split into groups that need not be contiguous in link order.

The random robots share their pieces: :func:`draw_group` is the one place a group's
coupling, stiffness and damping are drawn, :func:`draw_groups` splits the joints into
such groups, and :func:`assemble_robot` is the one place a
:class:`~flexjoint.model.FlexibleJointRobot` is built from them. The first two take a
*source* (:class:`HypothesisSource` around hypothesis's ``draw``, or
:class:`GeneratorSource` around a numpy Generator) and a generator per block: a
function ``k -> strategy`` for hypothesis, a function ``(rng, k) -> value`` for numpy.

* :func:`robots` (hypothesis): what a model file may hold -- YAML-trap names, words or
  matrices for the couplings, optional friction, constant ``M`` -- for the model and
  model-file tests;
* :func:`random_robot` (numpy): 1-4 joints at the test-bed's scales with ``D`` not
  proportional to ``K``, for the certificate and Lyapunov tests;
* :func:`robot_specs` + :func:`build_robot` (hypothesis): :class:`GroupSpec` per group
  and a link order, ``D = lambda_D K`` exactly, for the design and controller tests, which
  need the specs to rebuild the same robot in another joint order or with other names;
* :func:`random_group_robot` (numpy): one group of ``k`` joints (a pair by default), for the condition tests
  (assembled by :func:`assemble_robot`, but drawn in its own, older order: see there).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from flexjoint.model import ConstantInertia, FlexibleJointRobot, Friction, Motors, make_group
from flexjoint.model.coupling import DIFFERENTIAL_GEAR

__all__ = [
    "DrawnGroup",
    "GeneratorSource",
    "GroupSpec",
    "HypothesisSource",
    "Source",
    "assemble_robot",
    "build_robot",
    "couplings",
    "draw_group",
    "draw_groups",
    "group_specs",
    "invertible_matrices",
    "log_uniform",
    "names",
    "orthogonal_matrices",
    "partitions",
    "random_group_robot",
    "random_orthogonal",
    "random_robot",
    "random_spd",
    "robot_specs",
    "robots",
    "sizes",
    "spd_matrices",
    "unit",
    "vectors",
]


# ================================================================ primitives
#: Floats in ``[-1, 1]``, the raw entries of random matrices (the scale is drawn apart);
#: no subnormals, whose arithmetic would only add noise far below any tolerance.
unit = st.floats(-1.0, 1.0, allow_nan=False, allow_subnormal=False)

#: Group sizes 1-4: a single joint, the differential pair, and larger coupled blocks
#: (the sizes of real coupled wrists), small enough to keep the tests fast.
sizes = st.integers(1, 4)


def log_uniform(lo: float, hi: float) -> st.SearchStrategy[float]:
    """Positive floats spread evenly over the decades ``[lo, hi]``.

    Physical parameters span decades (stiffness ~1e3, damping ~1, inertia ~1e-2): a
    uniform draw would almost never pick the small end of the range.
    """
    return st.floats(np.log10(lo), np.log10(hi)).map(lambda e: float(10.0**e))


def vectors(n: int, lo: float = -1.0, hi: float = 1.0) -> st.SearchStrategy[np.ndarray]:
    """Float vectors of shape ``(n,)`` with entries in ``[lo, hi]`` (no subnormals; the caller picks the range)."""
    return arrays(np.float64, (n,), elements=st.floats(lo, hi, allow_subnormal=False))


# ======================================================== hypothesis matrices
@st.composite
def orthogonal_matrices(draw: st.DrawFn, k: int, shift: float = 0.0) -> np.ndarray:
    """Orthogonal ``(k, k)``: the Q factor of a matrix with entries in ``[-1, 1]``, plus ``shift I`` if given.

    Any Q factor is orthogonal, so the entries' range only has to be bounded. The design
    tests use ``shift=1e-3`` (through ``spd_matrices(..., max_cond=...)`` and their
    couplings) so that hypothesis's favourite all-zero matrix factorises to ``I``.
    """
    A = draw(arrays(np.float64, (k, k), elements=unit))
    Q, _ = np.linalg.qr(A + shift * np.eye(k) if shift else A)
    return Q


@st.composite
def spd_matrices(
    draw: st.DrawFn, k: int, lo: float = 1e-2, hi: float = 1e4, max_cond: float | None = None
) -> np.ndarray:
    """Symmetric positive definite ``(k, k)`` at a scale log-uniform in ``[lo, hi]``.

    Default ``[1e-2, 1e4]``: from damping- to beyond stiffness-sized blocks, for the
    model's checks. Two forms:

    * ``max_cond=None``: ``scale (A A^T + diag(d))``, ``A`` with entries in ``[-1, 1]``,
      ``d`` in ``[0.1, 2]``; its eigenvalues lie in ``[0.1, k^2 + 2]`` times the scale, so
      the condition number is below ``10 (k^2 + 2)`` -- any shape of ellipsoid, never
      near singular;
    * ``max_cond`` given: ``V diag(scale e) V^T`` with ``e`` log-uniform in ``[1, max_cond]``
      (``V`` from ``orthogonal_matrices(k, shift=1e-3)``): the condition number is at most
      ``max_cond`` exactly, as the design tests need for blocks at the test-bed's scales.
    """
    if max_cond is None:
        A = draw(arrays(np.float64, (k, k), elements=unit))
        d = draw(vectors(k, 0.1, 2.0))
        S = draw(log_uniform(lo, hi)) * (A @ A.T + np.diag(d))
    else:
        V = draw(orthogonal_matrices(k, shift=1e-3))
        scale = draw(log_uniform(lo, hi))
        eig = scale * np.array([draw(log_uniform(1.0, max_cond)) for _ in range(k)])
        S = V @ np.diag(eig) @ V.T
    return 0.5 * (S + S.T)


@st.composite
def invertible_matrices(draw: st.DrawFn, k: int, lo: float = 0.2, hi: float = 5.0, shift: float = 0.0) -> np.ndarray:
    """Invertible ``(k, k)`` ``U diag(s) V^T``: singular values ``s`` in ``[lo, hi]``, any signs.

    The default ``[0.2, 5]`` (condition number <= 25) covers gear ratios below and above
    one while staying far from singular, so ``T^-1`` is accurate to near machine
    precision; ``shift`` is passed to :func:`orthogonal_matrices` for ``U`` and ``V``.
    """
    U = draw(orthogonal_matrices(k, shift))
    V = draw(orthogonal_matrices(k, shift))
    return U @ np.diag(draw(vectors(k, lo, hi))) @ V.T


_COUPLING_MATRICES: dict[str | None, Callable[[int], np.ndarray]] = {
    None: np.eye,
    "identity": np.eye,
    "differential": lambda k: DIFFERENTIAL_GEAR.copy(),
}


@st.composite
def couplings(
    draw: st.DrawFn,
    k: int,
    kinds: Sequence[str | None] = (None, "identity", "differential", "matrix"),
    lo: float = 0.2,
    hi: float = 5.0,
    shift: float = 0.0,
    matrices: bool = False,
) -> object:
    """A group's coupling ``T``, of one of ``kinds`` (each equally likely; ``"differential"`` only for ``k = 2``).

    Default: what a model file may give -- ``None``, ``"identity"``, ``"differential"`` or
    a matrix (``"matrix"``: from ``invertible_matrices(k, lo, hi, shift)``). ``matrices=True``
    gives the words as the matrices they stand for (``I``, eq. 3): the group then has
    ``coupling_kind == "matrix"``, as in the design tests' groups. The order of ``kinds``
    is the order hypothesis shrinks towards.
    """
    kind = draw(st.sampled_from([c for c in kinds if c != "differential" or k == 2]))
    if kind == "matrix":
        return draw(invertible_matrices(k, lo, hi, shift))
    return _COUPLING_MATRICES[kind](k) if matrices else kind


#: Joint and robot names, among them ones that YAML reads as something else when
#: written bare (booleans, null, numbers, mappings, lists, comments): the model
#: files must quote them.
names = st.sampled_from(["j1", "yes", "null", "~", "1", "2.5", "true", "a: b", "- x", "#c"]) | st.text(
    alphabet="abjxyz019 -_.", min_size=1, max_size=6
)


# ====================================================== numpy-Generator matrices
def random_orthogonal(rng: np.random.Generator, k: int) -> np.ndarray:
    """A random orthogonal ``(k, k)`` matrix: QR of a Gaussian matrix with the signs fixed (Haar distributed)."""
    Q, R = np.linalg.qr(rng.normal(size=(k, k)))
    return Q * np.sign(np.diag(R))


def random_spd(rng: np.random.Generator, k: int, scale: float, cond: float = 10.0) -> np.ndarray:
    """Symmetric positive definite ``(k, k)``, eigenvalues log-uniform in ``[scale / cond, scale]``.

    The caller fixes the size (``scale``, the largest eigenvalue) and the condition number
    bound ``cond`` (default 10: well-conditioned blocks, as at the test-bed).
    """
    U = random_orthogonal(rng, k)
    S = U @ np.diag(scale * cond ** -rng.random(k)) @ U.T
    return 0.5 * (S + S.T)


def _random_coupling(rng: np.random.Generator, k: int) -> object:
    """``"identity"``, ``"differential"`` (pairs) or ``R diag(s)``, ``s`` in ``[0.5, 2]``, each with probability 1/3.

    For ``k != 2`` the differential's third falls to ``"identity"``. ``s`` in ``[0.5, 2]``:
    gear ratios around one keep ``J = T^-T J_m T^-1`` near the motors' own scale.
    """
    kind = rng.choice(["identity", "differential" if k == 2 else "identity", "matrix"])
    return random_orthogonal(rng, k) @ np.diag(rng.uniform(0.5, 2.0, k)) if kind == "matrix" else str(kind)


# ============================================================ shared pieces
Piece = Any
"""A block's generator for a source: ``k -> strategy`` (hypothesis) or ``(rng, k) -> value`` (numpy)."""


class Source(Protocol):
    """Where a shared piece takes its random values from."""

    def integer(self, lo: int, hi: int) -> int:
        """An integer in ``[lo, hi]`` (both included)."""
        ...

    def permutation(self, items: Sequence[int]) -> list[int]:
        """The ``items`` in a random order."""
        ...

    def take(self, piece: Piece, k: int) -> Any:
        """A value of ``piece`` for a block of size ``k``."""
        ...


@dataclass(frozen=True)
class HypothesisSource:
    """A :class:`Source` inside an ``@st.composite`` (pieces: ``k -> strategy``)."""

    draw: st.DrawFn

    def integer(self, lo: int, hi: int) -> int:
        return self.draw(st.integers(lo, hi))

    def permutation(self, items: Sequence[int]) -> list[int]:
        return list(self.draw(st.permutations(items)))

    def take(self, piece: Piece, k: int) -> Any:
        return self.draw(piece(k))


@dataclass(frozen=True)
class GeneratorSource:
    """A :class:`Source` on a numpy Generator (pieces: ``(rng, k) -> value``)."""

    rng: np.random.Generator

    def integer(self, lo: int, hi: int) -> int:
        return int(self.rng.integers(lo, hi + 1))

    def permutation(self, items: Sequence[int]) -> list[int]:
        return [int(i) for i in self.rng.permutation(np.asarray(items))]

    def take(self, piece: Piece, k: int) -> Any:
        return piece(self.rng, k)


@dataclass(frozen=True)
class DrawnGroup:
    """One drawn group: its joints as a model lists them, its stiffness ``K``, damping ``D`` and coupling ``T``.

    ``listed``: indices into the robot's joints; ``K``, ``D`` and ``T`` are in that order; ``D`` is ``None`` when the
    generator sets it later (``D = lambda_D K`` in :func:`build_robot`).
    """

    listed: tuple[int, ...]
    K: np.ndarray
    D: np.ndarray | None
    T: object


def draw_group(
    src: Source, ix: Sequence[int], *, coupling: Piece, stiffness: Piece, damping: Piece | None, shuffle: bool
) -> DrawnGroup:
    """The one place a group is drawn: coupling ``T``, the order its joints are listed in, ``K``, ``D``, in that order.

    ``ix`` are the group's joints (indices into the robot's joints). With ``shuffle`` the
    group lists them in a random order, as a model file may; without, in the order of
    ``ix``. ``damping=None`` draws no ``D``. The order of the draws is fixed: the seeded
    :func:`random_robot` depends on it.
    """
    k = len(ix)
    T = src.take(coupling, k)
    listed = src.permutation(ix) if shuffle else list(ix)
    K = src.take(stiffness, k)
    D = None if damping is None else src.take(damping, k)
    return DrawnGroup(tuple(listed), K, D, T)


def _split(src: Source, n: int, max_size: int, each: Callable[[list[int]], Any]) -> list[Any]:
    """Joints ``0..n-1`` in a random order, cut into runs of 1-``max_size``; ``each`` of the sorted runs."""
    perm = src.permutation(range(n))
    out = []
    while perm:
        k = src.integer(1, min(max_size, len(perm)))
        ix, perm = sorted(perm[:k]), perm[k:]
        out.append(each(ix))
    return out


def draw_groups(src: Source, n: int, max_size: int, **pieces: Any) -> list[DrawnGroup]:
    """Joints ``0..n-1`` split at random into groups of 1-``max_size`` (not contiguous), each by :func:`draw_group`.

    ``pieces``: the keyword arguments of :func:`draw_group` (``coupling``, ``stiffness``,
    ``damping``, ``shuffle``). Each group is drawn right after its size.
    """
    return _split(src, n, max_size, lambda ix: draw_group(src, ix, **pieces))


def assemble_robot(
    joints: Sequence[str],
    groups: Sequence[DrawnGroup],
    motors: Motors,
    rigid: ConstantInertia,
    name: str = "random",
    description: str = "",
) -> FlexibleJointRobot:
    """The one place a random robot is built: each group through ``make_group``, as from a model file.

    ``joints`` are in link order; a group's errors would name it ``groups[i]``.
    """
    made = tuple(
        make_group([joints[i] for i in g.listed], joints, g.K, g.D, g.T, where=f"groups[{gi}]")
        for gi, g in enumerate(groups)
    )
    return FlexibleJointRobot(name, tuple(joints), made, motors, rigid, description)


# ====================================================== robots for the model
@st.composite
def partitions(draw: st.DrawFn, n: int, max_size: int = 4) -> list[list[int]]:
    """A partition of ``0..n-1`` into groups of 1-``max_size`` indices, each sorted, not contiguous.

    Groups need not be contiguous in link order (a wrist's coupled joints may sit
    anywhere in the chain), which is what the model's bookkeeping has to get right.
    """
    return _split(HypothesisSource(draw), n, max_size, lambda ix: ix)


@st.composite
def robots(draw: st.DrawFn, max_joints: int = 6) -> FlexibleJointRobot:
    """A random well-posed robot as a model file may give it, for the model and model-file tests.

    1-``max_joints`` joints with :data:`names` (YAML traps included), a partition into
    groups of 1-4 listed in any order, ``K`` and ``D`` from ``spd_matrices(k)`` (any scale
    in ``[1e-2, 1e4]``: the model must not assume ``D << K``), couplings as words or
    matrices (:func:`couplings`), motor inertias, optional torque constants and torque
    limits in ``[1e-3, 10]``, friction half of the time (Coulomb and viscous in ``[0, 5]``,
    optional load-dependent in ``[0, 0.5]``, stick velocity in ``[1e-5, 0.1]``), a constant
    ``M`` of scale ``[1e-3, 10]`` with optional gravity torques in ``[-50, 50]``, and a
    name and optional description.
    """
    n = draw(st.integers(1, max_joints))
    joints = draw(st.lists(names, min_size=n, max_size=n, unique=True))
    groups = draw_groups(
        HypothesisSource(draw), n, 4, coupling=couplings, stiffness=spd_matrices, damping=spd_matrices, shuffle=True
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
    return assemble_robot(joints, groups, motors, rigid, draw(names), draw(st.just("") | names))


# ============================================ robots for the stability tests
def random_robot(rng: np.random.Generator) -> FlexibleJointRobot:
    """A random well-posed robot at the test-bed's scales, for the certificate and Lyapunov tests.

    1-4 joints ``j0..``, in groups of 1-3 listed in any order, identity, differential or
    general couplings (:func:`_random_coupling`); ``K`` of size ``10^[2.7, 3.7]`` (around
    the test-bed's ~1e3 N m/rad), ``D`` of size 3 and independent of ``K`` (so not
    proportional to it, the case the certificate must handle), both with condition
    number <= 10; motor inertias in ``[0.05, 0.5]``; a full constant ``M`` of size
    ``10^[-1.3, 0]`` with gravity torques in ``[-20, 20]``.
    """
    src = GeneratorSource(rng)
    n = src.integer(1, 4)
    joints = tuple(f"j{i}" for i in range(n))
    groups = draw_groups(
        src,
        n,
        3,
        coupling=_random_coupling,
        stiffness=lambda rng, k: random_spd(rng, k, 10 ** rng.uniform(2.7, 3.7)),
        damping=lambda rng, k: random_spd(rng, k, 3.0),
        shuffle=True,
    )
    motors = Motors.create(rng.uniform(0.05, 0.5, n))
    rigid = ConstantInertia(random_spd(rng, n, 10 ** rng.uniform(-1.3, 0)), rng.uniform(-20.0, 20.0, n))
    return assemble_robot(joints, groups, motors, rigid)


def random_group_robot(rng: np.random.Generator, k: int = 2) -> FlexibleJointRobot:
    """A random well-posed robot of one group of ``k`` joints (``a, b`` for a pair), for the condition tests.

    ``K`` of size ``10^[2.5, 4]``, ``D`` of size ``10^[-0.5, 1]``, ``M`` of size
    ``10^[-2, 0]``, each with condition number <= 20 (wider than :func:`random_robot`:
    the conditions are scanned across their boundaries); for a pair a differential,
    identity or ``R diag(s)`` coupling (``s`` in ``[0.3, 3]``), otherwise identity;
    motor inertias in ``[0.05, 0.5]``, gravity torques in ``[0, 30]``.

    Its draws come in the order ``K, D, T`` (not :func:`draw_group`'s): the
    derandomized condition tests are pinned to this stream.
    """
    joints = ("a", "b") if k == 2 else tuple(f"j{i}" for i in range(k))
    K = random_spd(rng, k, 10 ** rng.uniform(2.5, 4.0), 20.0)
    D = random_spd(rng, k, 10 ** rng.uniform(-0.5, 1.0), 20.0)
    coupling = rng.choice(["differential", "identity", "matrix"]) if k == 2 else "identity"
    T = (random_orthogonal(rng, k) @ np.diag(rng.uniform(0.3, 3.0, k))) if coupling == "matrix" else str(coupling)
    motors = Motors.create(rng.uniform(0.05, 0.5, k))
    rigid = ConstantInertia(random_spd(rng, k, 10 ** rng.uniform(-2, 0), 20.0), rng.uniform(0.0, 30.0, k))
    return assemble_robot(joints, [DrawnGroup(tuple(range(k)), K, D, T)], motors, rigid)


# ============================================== robots for the design tests
# Well-posed robots at the scales of the paper's test-bed (K ~ 1e3 N m/rad,
# M ~ 1e-2..1 kg m^2, J ~ 0.1 kg m^2), with damping exactly proportional to stiffness.


@dataclass(frozen=True)
class GroupSpec:
    """One group in its own joint order: ``K``, ``M`` blocks, coupling ``T``, motor inertias ``J_m``, gravity torques.

    ``M``, ``J_m`` and ``gravity`` are the group's share of the robot's (block diagonal)
    inertia, motors and constant gravity; ``D`` is set by :func:`build_robot`.
    """

    K: np.ndarray
    M: np.ndarray
    T: np.ndarray
    J_m: np.ndarray
    gravity: np.ndarray

    @property
    def size(self) -> int:
        return self.K.shape[0]


def _design_coupling(k: int) -> st.SearchStrategy[object]:
    return couplings(k, ("identity", "matrix", "differential"), 0.3, 3.0, shift=1e-3, matrices=True)


@st.composite
def group_specs(draw: st.DrawFn, k: int) -> GroupSpec:
    """One group of ``k`` joints at the test-bed's scales, for the design tests.

    Coupling: identity, the differential gear (pairs) or a matrix with singular values in
    ``[0.3, 3]``, always as a matrix; ``K`` of scale ``[1e2, 1e4]`` and ``M`` of scale
    ``[1e-3, 1]``, both with condition number <= 10 (the modal decomposition stays well
    conditioned); motor inertias in ``[1e-2, 1]``, gravity torques in ``[-30, 30]``.
    """
    g = draw_group(
        HypothesisSource(draw),
        range(k),
        coupling=_design_coupling,
        stiffness=lambda k: spd_matrices(k, 1e2, 1e4, max_cond=10.0),
        damping=None,
        shuffle=False,
    )
    return GroupSpec(
        K=g.K,
        M=draw(spd_matrices(k, 1e-3, 1.0, max_cond=10.0)),
        T=np.asarray(g.T),  # matrices=True: always a matrix
        J_m=np.array([draw(log_uniform(1e-2, 1.0)) for _ in range(k)]),
        gravity=np.array([draw(st.floats(-30.0, 30.0)) for _ in range(k)]),
    )


@st.composite
def robot_specs(draw: st.DrawFn, max_groups: int = 3) -> tuple[list[GroupSpec], list[int], float]:
    """``(specs, order, lambda_D)`` for :func:`build_robot`, for the design and controller tests.

    1-``max_groups`` groups of 1-3 joints (:func:`group_specs`), a link order (a
    permutation: groups need not be contiguous) and ``lambda_D`` in ``[1e-4, 1e-2]`` s
    (modal damping ratios from well below to near the test-bed's).
    """
    sizes = draw(st.lists(st.integers(1, 3), min_size=1, max_size=max_groups))
    specs = [draw(group_specs(k)) for k in sizes]
    order = draw(st.permutations(range(sum(sizes))))
    lambda_D = draw(log_uniform(1e-4, 1e-2))
    return specs, list(order), lambda_D


def build_robot(
    specs: Sequence[GroupSpec],
    lambda_D: float | None = 1e-3,
    order: Sequence[int] | None = None,
    names: Sequence[str] | None = None,
    damping: Sequence[np.ndarray] | None = None,
) -> FlexibleJointRobot:
    """A robot from group specs; ``D_i = lambda_D K_i`` exactly unless ``damping`` is given.

    The canonical joints are the groups' joints one after the other (``names``,
    default ``j1..jn``); ``order`` lists the canonical indices in link order. ``M`` is
    block diagonal over the groups (the design takes only the group blocks).
    """
    n = sum(s.size for s in specs)
    canon = list(names) if names is not None else [f"j{i + 1}" for i in range(n)]
    order = list(range(n)) if order is None else list(order)
    joints = [canon[i] for i in order]
    link_of = {name: joints.index(name) for name in canon}
    M = np.zeros((n, n))
    J_m = np.zeros(n)
    a = np.zeros(n)
    groups = []
    start = 0
    for gi, s in enumerate(specs):
        ix = [link_of[nm] for nm in canon[start : start + s.size]]
        M[np.ix_(ix, ix)] = s.M
        J_m[ix] = s.J_m  # motor k belongs to joint k (make_group permutes T rows and columns alike)
        a[ix] = s.gravity
        D = lambda_D * s.K if damping is None else damping[gi]
        groups.append(DrawnGroup(tuple(ix), s.K, D, s.T))
        start += s.size
    return assemble_robot(joints, groups, Motors.create(J_m), ConstantInertia(M, a))
