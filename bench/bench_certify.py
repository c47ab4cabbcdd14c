"""Benchmark of the stability certificate: prints figures, asserts nothing about time.

Target: ``certify`` under 5 ms for 7 joints (the alpha search not counted: alpha is
passed). Measured:

1. ``certify`` on the coupled joint 4-5 test-bed (alpha passed);
2. ``certify`` on a 7-joint robot built here: one single joint and three coupled
   differential pairs with realistic symmetric positive definite blocks (the test-bed's
   pair, a stiffer proximal pair and a softer distal one), constant inertia (alpha passed);
3. the alpha search (``gravity_lipschitz``, sampled + refined) for a configuration-dependent
   gravity of a 7-joint serial chain, ``g_i = sum_{j >= i} c_j sin(q_1 + ... + q_j)``,
   with its analytic Jacobian, 2000 samples;
4. the certified design (``certified_design``) of the test-bed, and of ``medical-7dof`` (once:
   the search with its command budget, damping floor and sampled-loop check).

Run: ``python bench/bench_certify.py [repetitions]``.
"""

from __future__ import annotations

import statistics
import sys
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from flexjoint.design.state_feedback import design_mimo
from flexjoint.model import ConstantInertia, FlexibleJointRobot, Motors, RigidBody, load_model, make_group
from flexjoint.stability import LipschitzResult, certified_design, certify, gravity_lipschitz

TARGET_MS = 5.0


class SerialChainGravity(RigidBody):
    """Gravity of a planar serial chain (RigidBody protocol, constant M for the benchmark).

    ``U = sum_j c_j (1 - cos s_j)`` with ``s_j = q_1 + ... + q_j``, so that
    ``g_i = sum_{j >= i} c_j sin s_j`` and ``dg_i/dq_k = sum_{j >= max(i, k)} c_j cos s_j``.
    """

    def __init__(self, c: Any, M: Any) -> None:
        self.c = np.asarray(c, dtype=float)
        self.M = np.asarray(M, dtype=float)
        self._zeros = np.zeros(self.c.size)

    @property
    def n(self) -> int:
        return int(self.c.size)

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        return self.M

    def nonlinear_effects(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        return self._zeros

    def gravity(self, q: np.ndarray) -> np.ndarray:
        t = self.c * np.sin(np.cumsum(q))
        return np.cumsum(t[::-1])[::-1]  # g_i = sum_{j >= i} t_j

    def gravity_jacobian(self, q: np.ndarray) -> np.ndarray:
        t = self.c * np.cos(np.cumsum(q))
        tail = np.cumsum(t[::-1])[::-1]  # tail_m = sum_{j >= m} t_j
        idx = np.arange(self.n)
        return tail[np.maximum.outer(idx, idx)]

    def potential_energy(self, q: np.ndarray) -> float:
        return float(np.sum(self.c * (1.0 - np.cos(np.cumsum(q)))))


def seven_joint_robot(rigid_body: Any = None) -> FlexibleJointRobot:
    """One single joint and three differential pairs (2-3, 4-5, 6-7), link coordinates."""
    joints = tuple(f"j{i}" for i in range(1, 8))
    pairs = [
        (("j2", "j3"), [[5200.0, -1540.0], [-1540.0, 4900.0]], [[6.5, -0.5], [-0.5, 2.0]]),
        (("j4", "j5"), [[2976.0, -884.7], [-884.7, 2815.0]], [[3.89, -0.3], [-0.3, 1.0]]),
        (("j6", "j7"), [[950.0, -260.0], [-260.0, 880.0]], [[1.2, -0.1], [-0.1, 0.6]]),
    ]
    groups = [make_group(["j1"], joints, 6500.0, 8.0)]
    groups += [make_group(list(names), joints, K, D, "differential") for names, K, D in pairs]
    motors = Motors.create([0.35, 0.2, 0.2, 0.1492, 0.1492, 0.05, 0.05])
    diag = np.array([1.4, 1.1, 0.35, 0.6807, 0.0057, 0.02, 0.004])
    M = np.diag(diag)
    rng = np.random.default_rng(7)
    for i in range(7):  # a realistic full inertia: off-diagonals a fraction of sqrt(M_ii M_jj)
        for j in range(i):
            M[i, j] = M[j, i] = rng.uniform(-0.25, 0.25) * np.sqrt(diag[i] * diag[j])
    if rigid_body is None:
        rigid_body = ConstantInertia(M, [0.0, 30.0, 2.0, 18.076, 0.0, 1.5, 0.2])
    return FlexibleJointRobot("seven", joints, tuple(groups), motors, rigid_body)


def _median_ms(fn: Callable[[], object], repetitions: int, warm_up: bool = True) -> float:
    if warm_up:
        fn()
    times = []
    for _ in range(repetitions):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times)


def main(
    repetitions: int = 200, design_repetitions: int = 3, samples: int = 2000, whole_arm: bool = True
) -> dict[str, float]:
    """Measure and print; returns the figures [ms] (``whole_arm``: also the arm's certified design, about 15 s)."""
    testbed = load_model("testbed-45")
    arm = load_model("medical-7dof")
    _ = arm.worst_case  # searched once per robot, not part of the design's time
    g_tb = design_mimo(testbed)
    alpha_tb = gravity_lipschitz(testbed.rigid_body)
    seven = seven_joint_robot()
    g_7 = design_mimo(seven)
    alpha_7 = gravity_lipschitz(seven.rigid_body)
    cert_7 = certify(seven, g_7, alpha=alpha_7)
    chain = SerialChainGravity([0.0, 25.0, 3.0, 12.0, 0.5, 1.5, 0.2], seven.rigid_body.mass_matrix(np.zeros(7)))

    found: list[LipschitzResult] = []
    figures = {
        "certify_testbed_ms": _median_ms(lambda: certify(testbed, g_tb, alpha=alpha_tb), repetitions),
        "certify_7_joints_ms": _median_ms(lambda: certify(seven, g_7, alpha=alpha_7), repetitions),
        "alpha_search_7_joints_ms": _median_ms(
            lambda: found.append(gravity_lipschitz(chain, samples=samples)), max(1, min(repetitions, 5)), warm_up=False
        ),
        "certified_design_testbed_ms": _median_ms(lambda: certified_design(testbed), design_repetitions, warm_up=False),
    }
    if whole_arm:
        figures["certified_design_7dof_ms"] = _median_ms(lambda: certified_design(arm), 1, warm_up=False)
    lip = found[-1]
    print("flexjoint certify benchmark (median wall time)")
    print(f"  certify, test-bed (2 joints, alpha passed):        {figures['certify_testbed_ms']:8.3f} ms")
    print(
        f"  certify, 7 joints (1 + 3 pairs, alpha passed):     {figures['certify_7_joints_ms']:8.3f} ms"
        f"   target < {TARGET_MS:g} ms: {'met' if figures['certify_7_joints_ms'] < TARGET_MS else 'NOT met'}"
    )
    print(f"    (7-joint verdict: {cert_7.verdict}, decay rate {cert_7.decay_rate:.3g} 1/s)")
    print(
        f"  alpha search, 7-joint serial chain, {samples} samples: {figures['alpha_search_7_joints_ms']:8.1f} ms"
        f"   (alpha = {lip.alpha:.4g} N m/rad)"
    )
    print(f"  certified design, test-bed:                        {figures['certified_design_testbed_ms']:8.1f} ms")
    if whole_arm:
        print(f"  certified design, medical-7dof (once):             {figures['certified_design_7dof_ms']:8.1f} ms")
    print(f"  repetitions: {repetitions} (certify), {design_repetitions} (certified design)")
    return figures


if __name__ == "__main__":  # pragma: no cover
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 200)
