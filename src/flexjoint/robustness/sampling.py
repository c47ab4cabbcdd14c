"""One sample of a robustness study: a perturbed plant under the nominal controller.

Per sample ``i`` (factors from :func:`~flexjoint.model.uncertainty.draw` with ``(seed, i)``):

* **locally stable**: the continuous-time linearisation of the closed loop at the plant's own rest
  position (``q_d`` when its model is the controller's; see *extended certified*)
  (:func:`~flexjoint.stability.linear.closed_loop_matrix`: the plant with the perturbed
  ``K, D, J_m, M(q_d)`` and gravity stiffness; the controller of eq. 33, 22, 19 with the
  gains' own nominal model) has every eigenvalue in the open left half-plane;
* **decay rate** ``min_k -Re(lambda_k)`` [1/s] of that matrix (negative when unstable);
* **extended certified**: the Lyapunov conditions on the effective loop of the perturbed
  plant with the nominal controller (:func:`~flexjoint.stability.certificate.certify`) hold, so the
  plant converges to its own equilibrium (``converges``), and that lies within the study's offset
  tolerance of ``q_d`` (``offset_rad``, the largest ``|q - q_d|`` at rest over the joints:
  :func:`~flexjoint.stability.equilibrium.plant_equilibrium`); the conditions' smallest margin.
  ``alpha`` is the nominal one times the gravity factor (gravity scales linearly, so that is exact);
* **ruled out by** (``ruled_out_by_<parameter>``, one column per uncertain parameter the conditions depend on:
  :data:`PROOF_PARAMETERS`): for a sample
  whose conditions fail, whether they hold with that parameter alone back at its nominal value. A motor-inertia
  mismatch between joints a transmission couples makes ``W B`` asymmetric (eq. 48) whatever its size: the
  Lyapunov function of eq. 41 is then no energy function, and the cross terms of an asymmetric part with the
  position errors in ``dV/dt`` are bounded by no velocity damping, so no tolerance of the conditions covers it
  (docs/robustness.md). A sample no single parameter explains has every column false;
* with a scenario, the simulation of it on the perturbed plant (the study's
  :class:`~flexjoint.simulation.settings.SimulationSettings`, default: the robot's sensors,
  friction and observer), summarised as the worst joint's RMS and peak error [rad], the
  largest peak command as a share of its motor's limit and the largest saturation time [%];
  ``diverged`` when the run left the finite range.
"""

from __future__ import annotations

import pickle
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._checks import FloatArray
from ..design.gains import Gains
from ..errors import SimulationError
from ..model.robot import FlexibleJointRobot
from ..model.uncertainty import Factors, Uncertainty, draw, perturbed_robot
from ..reports.metrics import metrics, motor_metrics
from ..simulation.batch import simulate_batch
from ..simulation.result import SimulationResult
from ..simulation.scenario import make_scenario
from ..simulation.settings import SimulationSettings
from ..stability.certificate import DEFAULT_OFFSET_TOLERANCE, certify, conditions_hold
from ..stability.effective import effective_loop

__all__ = ["NONLINEAR_PARAMETERS", "PROOF_PARAMETERS", "SCENARIO_METRICS", "Study", "evaluate", "evaluate_batch",
           "proof_parameters"]

#: the parameters neither the linearised loop nor the Lyapunov conditions contain (friction: compensated)
NONLINEAR_PARAMETERS = ("coulomb", "viscous")

#: the per-sample summary of a scenario's simulation -> unit
SCENARIO_METRICS: dict[str, str] = {
    "rms_error_rad": "rad",
    "peak_error_rad": "rad",
    "peak_command_share": "-",
    "saturation_pct": "%",
}


@dataclass(frozen=True)
class Study:
    """What every sample needs (shipped once to every worker).

    Attributes
    ----------
    robot, gains, uncertainty
        The nominal robot, the controller and the factors' distributions.
    seed : int
        With the sample index, the seed of every draw.
    q_d : numpy.ndarray, shape (n,)
        Where the loop is linearised and certified [rad].
    alpha : float
        The nominal Lipschitz constant of gravity [N m/rad].
    scenario : str or None
        A built-in scenario to simulate per sample (made on the nominal robot), or none.
    duration : float or None
        Its duration [s] (``None``: the scenario's default).
    threads : int
        Threads for a batch's simulations (:func:`~flexjoint.simulation.simulate_batch`).
    settings : SimulationSettings or None
        How the scenario is simulated (``None``: the defaults).
    offset_tolerance : float
        The largest ``|q - q_d|`` at rest [rad] an extended certified sample may have.
    """

    robot: FlexibleJointRobot
    gains: Gains
    uncertainty: Uncertainty
    seed: int
    q_d: FloatArray
    alpha: float
    scenario: str | None = None
    duration: float | None = None
    threads: int = 1
    settings: SimulationSettings | None = None
    offset_tolerance: float = DEFAULT_OFFSET_TOLERANCE


def evaluate(study: Study, index: int, scenario: Any = None) -> dict[str, Any]:
    """Sample ``index`` (module doc): its factors and results, one flat row."""
    row, plant = _analysed(study, index)
    if scenario is not None:
        row.update(_summary(plant, simulate_batch(study.robot, study.gains, scenario, [{"robot": plant}],
                                                  study.settings, errors="return")[0]))  # fmt: skip
    return row


def _analysed(study: Study, index: int) -> tuple[dict[str, Any], FlexibleJointRobot]:
    """Sample ``index``'s row without the scenario, and its plant."""
    robot = study.robot
    factors = draw(study.uncertainty, robot, study.seed, index)
    plant = perturbed_robot(robot, factors)
    f_g = float(factors.values["gravity"][0]) if "gravity" in factors.values else 1.0
    cert = certify(plant, study.gains, alpha=f_g * study.alpha, q_d=study.q_d, offset_tolerance=study.offset_tolerance,
                   modes=False)  # linearised where the plant comes to rest (q_d when the model is the plant's)
    decay = cert.decay_rate
    row: dict[str, Any] = {
        "sample": int(index),
        **factors.columns(robot),
        "redrawn": int(factors.redrawn),
        "locally_stable": bool(decay > 0.0),
        "decay_rate": decay,
        "extended_certified": bool(cert.extended_certified),
        "converges": bool(cert.converges),
        "offset_rad": float(np.max(np.abs(cert.offset), initial=0.0)),
        "smallest_margin": min(float(c.margin) for c in cert.lyapunov_conditions),
        **_ruled_out_by(study, plant, factors, all(c.holds for c in cert.lyapunov_conditions)),
    }
    return row, plant


#: the uncertain parameters the Lyapunov conditions depend on -> the plant's matrix each scales (gravity: ``alpha``)
PROOF_PARAMETERS = {"stiffness": "K", "damping": "D", "motor_inertia": "J", "gravity": "alpha"}


def proof_parameters(uncertainty: Uncertainty) -> list[str]:
    """The uncertain parameters the Lyapunov conditions depend on (:data:`PROOF_PARAMETERS`: not friction, which
    the proof compensates, nor the link inertia, which no condition holds), in
    :data:`~flexjoint.model.uncertainty.PARAMETERS` order: a ``ruled_out_by_<parameter>`` column each."""
    return [k for k in uncertainty.parameters if k in PROOF_PARAMETERS]


def _ruled_out_by(study: Study, plant: FlexibleJointRobot, factors: Factors, hold: bool) -> dict[str, bool]:
    """Per parameter of :func:`proof_parameters`: whether it alone rules the sample's proof out, i.e. the
    conditions (which do not ``hold`` as drawn) hold with that parameter at its nominal value (its matrix the
    nominal robot's) and every other factor as drawn (module doc)."""
    keys = proof_parameters(study.uncertainty)
    out = dict.fromkeys((f"ruled_out_by_{k}" for k in keys), False)
    if hold:
        return out
    f_g = float(factors.values["gravity"][0]) if "gravity" in factors.values else 1.0
    for k in keys:
        if np.all(factors.values[k] == 1.0):
            continue
        matrix = PROOF_PARAMETERS[k]
        nominal = {} if matrix == "alpha" else {matrix: getattr(study.robot, matrix)}
        loop = effective_loop(plant, study.gains, **nominal)
        alpha = study.alpha * (1.0 if matrix == "alpha" else f_g)
        out[f"ruled_out_by_{k}"] = conditions_hold(plant, alpha, loop)
    return out


def _summary(plant: FlexibleJointRobot, res: SimulationResult | SimulationError) -> dict[str, Any]:
    """The scenario's columns of a sample (module doc) from its simulation, or its divergence."""
    if isinstance(res, SimulationError):
        return {**{k: float("nan") for k in SCENARIO_METRICS}, "diverged": True}
    rows, motors = metrics(res), motor_metrics(res)
    limit = plant.motors.torque_limit
    share = (
        max(m["peak_command_Nm"] / float(lim) for m, lim in zip(motors, limit, strict=True))
        if limit is not None
        else float("nan")
    )  # fmt: skip
    def worst(key: str) -> float:  # nan for a metric with no samples to it (a run ending before its first move)
        return max((float(r[key]) for r in rows if r[key] is not None), default=float("nan"))

    return {
        "rms_error_rad": worst("rms_error_rad"),
        "peak_error_rad": worst("peak_error_rad"),
        "peak_command_share": float(share),
        "saturation_pct": max(float(m["saturation_pct"]) for m in motors),
        "diverged": False,
    }


def evaluate_batch(study: Study, indices: list[int]) -> list[dict[str, Any]]:
    """The samples ``indices`` (a task of the engine): the scenario is made once per batch and the batch's
    simulations run side by side (:func:`~flexjoint.simulation.simulate_batch`, ``study.threads``
    threads), each sample analysed while the previous ones' simulations run."""
    if study.scenario is None:
        return [_analysed(study, i)[0] for i in indices]
    kwargs = {} if study.duration is None else {"duration": study.duration}
    scenario = make_scenario(study.scenario, study.robot, **kwargs)
    analysed: list[tuple[dict[str, Any], FlexibleJointRobot]] = []

    def runs() -> Iterator[dict[str, Any]]:
        for i in indices:
            analysed.append(_analysed(study, i))
            yield {"robot": analysed[-1][1]}

    sims = simulate_batch(
        study.robot, study.gains, scenario, runs(), study.settings, workers=study.threads, errors="return"
    )
    for (row, plant), res in zip(analysed, sims, strict=True):
        row.update(_summary(plant, res))
    return [row for row, _ in analysed]


def evaluate_packed(study: Study, indices: list[int]) -> bytes:
    """:func:`evaluate_batch`'s rows pickled into one object (a task of a cluster): Dask ships a list's items
    one by one, a pickle for each sample's row, and the caller's process unpickled 20,000 of them
    beside its scheduler; one object per task instead (``pickle.loads`` gives the rows)."""
    return pickle.dumps(evaluate_batch(study, indices), protocol=pickle.HIGHEST_PROTOCOL)
