"""Where a plant comes to rest under a controller made for another model.

The controller computes its motor set point from its own model: ``theta_d = q_d + K_c^-1 g_c(q_d)`` (eq. 39) and
the gravity feed-forward ``(K_c + K_T) K_c^-1 g_c(q_d)`` of eq. 33 with its gravity ``g_c``. A plant whose stiffness
``K`` or gravity ``g`` differs comes to rest elsewhere. In the effective loop's form (:mod:`.effective`:
``B thdd = K_P (theta_d - theta) - K_D dtheta - (K + K_T') Delta - ... + (K_c + K_T) K_c^-1 g_c(q_d)`` with
``K_T' = K_T K_c^-1 K``), at rest (no velocities; friction compensated, as the proof assumes) with the joints
holding the links, ``K Delta = g(q)``, ``theta = q + K^-1 g(q)``::

    f(q) = K_P (theta_d - q - K^-1 g(q)) - (I + K_T K_c^-1) (g(q) - g_c(q_d)) = 0

solved by Newton's method from ``q_d`` with the plant's gravity Jacobian. With the plant's own model ``q = q_d``.
The Lyapunov conditions do not depend on where the equilibrium lies (only on the gains, the loop's matrices and
the Lipschitz bound ``alpha`` of gravity), so where they hold on the effective loop the plant converges to this
equilibrium, the only one (:class:`~.certificate.Certificate`). The offset ``q - q_d`` is what the model's error
costs at rest. Checked against the simulated plant at rest (``tests/test_equilibrium.py``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._checks import FloatArray
from ..design.gains import Gains
from ..model.robot import FlexibleJointRobot

__all__ = ["EQUILIBRIUM_TOLERANCE", "Equilibrium", "plant_equilibrium"]

#: Newton's stop: the largest residual of ``f`` [N m] relative to ``max |K_P| (1 + max |theta_d|)``
EQUILIBRIUM_TOLERANCE = 1e-14
_ITERATIONS = 50


@dataclass(frozen=True)
class Equilibrium:
    """The plant's rest state under the controller.

    Attributes
    ----------
    q : numpy.ndarray, shape (n,)
        Link positions at rest [rad] (the last iterate where ``found`` is false).
    theta_m : numpy.ndarray, shape (n,)
        Motor positions at rest [rad], motor coordinates.
    offset : numpy.ndarray, shape (n,)
        ``q - q_d`` [rad].
    found : bool
        Newton's method converged (the static equations hold to :data:`EQUILIBRIUM_TOLERANCE`).
    """

    q: FloatArray
    theta_m: FloatArray
    offset: FloatArray
    found: bool


def plant_equilibrium(plant: FlexibleJointRobot, gains: Gains, q_d: FloatArray,
                      controller: FlexibleJointRobot | None = None) -> Equilibrium:  # fmt: skip
    """The equilibrium ``plant`` reaches under ``gains`` regulating to ``q_d`` (module doc).

    Parameters
    ----------
    plant
        The robot as it is.
    gains
        The controller (its own model ``K_c, D_c, J_c``).
    q_d
        The desired link position [rad], shape ``(n,)``.
    controller
        The model the controller was made for (its gravity ``g_c``); default ``plant`` (the controller knows the
        plant's gravity, as a simulated run's does).
    """
    n = plant.n
    qd = np.asarray(q_d, dtype=float)
    K_c, _, _ = gains.controller_model(plant.K, plant.D, plant.J)
    K_inv, Kc_inv = np.linalg.inv(plant.K), np.linalg.inv(K_c)
    rb = plant.rigid_body
    g_c = (rb if controller is None else controller.rigid_body).gravity(qd)
    theta_d = qd + Kc_inv @ g_c
    ff = np.eye(n) + gains.K_T @ Kc_inv  # (K + K_T') K^-1 = I + K_T K_c^-1
    eye = np.eye(n)
    q = qd.copy()
    scale = max(float(np.max(np.abs(gains.K_P))), 1.0) * (1.0 + float(np.max(np.abs(theta_d))))
    found = False
    for _ in range(_ITERATIONS):
        g = rb.gravity(q)
        f = gains.K_P @ (theta_d - q - K_inv @ g) - ff @ (g - g_c)
        if float(np.max(np.abs(f))) <= EQUILIBRIUM_TOLERANCE * scale:
            found = True
            break
        dg = rb.gravity_jacobian(q)
        J = -gains.K_P @ (eye + K_inv @ dg) - ff @ dg
        try:
            q = q - np.linalg.solve(J, f)
        except np.linalg.LinAlgError:
            break
        if not np.all(np.isfinite(q)):
            break
    theta_m = plant.transmission.T_inv @ (q + K_inv @ rb.gravity(q))
    return Equilibrium(q, theta_m, q - qd, found)
