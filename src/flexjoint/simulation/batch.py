"""Many simulations in one call, their compiled loops side by side in threads (:func:`simulate_batch`)."""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping, Sized
from concurrent.futures import Future, ThreadPoolExecutor, as_completed
from typing import Any, Literal, overload

import numpy as np

from .._progress import ProgressCallback, report
from ..design.gains import Gains
from ..errors import SimulationError, ValidationError
from ..model.robot import FlexibleJointRobot
from .prepare import PreparedSimulation, prepare
from .result import SimulationResult
from .scenario import Scenario
from .settings import SETTINGS_FIELDS, SimulationSettings, with_options

__all__ = ["ERRORS", "RUN_KEYS", "simulate_batch"]

#: What one run of :func:`simulate_batch` may set: the robot, the controller, the scenario and the
#: settings' fields (:class:`~flexjoint.simulation.settings.SimulationSettings`)
RUN_KEYS = ("robot", "gains", "scenario", *SETTINGS_FIELDS, "feedforward", "controller")
#: The run's arguments besides the settings'
_NOT_SETTINGS = ("robot", "gains", "scenario", "feedforward", "controller")
ERRORS = ("raise", "return")

_RUNS = "a positive number of runs, or one mapping of overrides per run"


@overload
def simulate_batch(
    robot: FlexibleJointRobot, gains: Gains, scenario: Scenario, runs: int | Iterable[Mapping[str, Any]],
    settings: SimulationSettings | None = ..., *, workers: int | None = ..., errors: Literal["raise"] = ...,
    progress: ProgressCallback | None = ..., **options: Any,
) -> list[SimulationResult]: ...  # fmt: skip


@overload
def simulate_batch(
    robot: FlexibleJointRobot, gains: Gains, scenario: Scenario, runs: int | Iterable[Mapping[str, Any]],
    settings: SimulationSettings | None = ..., *, workers: int | None = ..., errors: Literal["return"],
    progress: ProgressCallback | None = ..., **options: Any,
) -> list[SimulationResult | SimulationError]: ...  # fmt: skip


def simulate_batch(
    robot: FlexibleJointRobot,
    gains: Gains,
    scenario: Scenario,
    runs: int | Iterable[Mapping[str, Any]],
    settings: SimulationSettings | None = None,
    *,
    workers: int | None = None,
    errors: str = "raise",
    progress: ProgressCallback | None = None,
    **options: Any,
) -> list[SimulationResult] | list[SimulationResult | SimulationError]:
    """Many simulations in one call, spread over the cores; one result per run, in the order of ``runs``.

    Run ``i`` is :func:`~flexjoint.simulation.simulate` with ``robot``, ``gains``, ``scenario``, ``settings``
    and ``options``, overridden by the entries of ``runs[i]`` (:data:`RUN_KEYS`: a field of the settings
    such as ``seed`` or ``rate_hz``, ``gains``, a perturbed ``robot``, another ``scenario``,
    ``feedforward``, ``controller``). Each run gives the same result as
    :func:`~flexjoint.simulation.simulate` with those arguments, bit for bit.

    The runs are prepared one after the other (the reference, the controller's offsets: milliseconds),
    then their compiled loops run in ``workers`` threads side by side: the loop releases the GIL, so a
    batch of URDF robots in ``fast`` or ``exact`` mode, or of constant-inertia robots, keeps every core
    busy with no copy of the data and no process to start. Runs in ``per-period`` mode call Python (and
    the rigid body's shared buffers) every period: they run one after the other in this thread.

    Parameters
    ----------
    robot, gains, scenario
        What every run shares unless it overrides it.
    runs
        One mapping of overrides per run (a list, or any iterable: a generator is drawn one run at a
        time, each as the previous ones run), or a number: that many runs with seeds ``seed, seed + 1,
        ...`` (``seed`` of the settings, default 0).
    settings
        The settings every run shares (:class:`~flexjoint.simulation.settings.SimulationSettings`; default
        its defaults), overridden by ``options``.
    workers
        Threads [-]; default one per core.
    errors
        ``"raise"``: the first divergence (in run order) raises its :class:`~flexjoint.errors.SimulationError`;
        ``"return"``: it takes that run's place in the list.
    progress
        Called with a :class:`~flexjoint._progress.ProgressEvent` after every finished run (unit ``"runs"``).
    **options
        Fields of the settings, ``feedforward`` or ``controller`` for every run.
    """
    if errors not in ERRORS:
        raise ValidationError("errors", f"one of {list(ERRORS)}", repr(errors))
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1):
        raise ValidationError("workers", "a positive number of threads", repr(workers))
    for name in options:
        if name not in RUN_KEYS or name in ("robot", "gains", "scenario"):
            raise ValidationError(name, f"an argument of simulate ({', '.join(RUN_KEYS[3:])})", "an unknown option")
    base = with_options(settings, {k: v for k, v in options.items() if k in SETTINGS_FIELDS}, "simulate_batch")
    if isinstance(runs, (int, np.integer)) and not isinstance(runs, bool):
        if runs < 1:
            raise ValidationError("runs", _RUNS, repr(runs))
        runs = [{"seed": base.seed + i} for i in range(int(runs))]
    elif isinstance(runs, (str, bytes, Mapping)) or not isinstance(runs, Iterable):
        raise ValidationError("runs", _RUNS, repr(runs)[:80])
    common: dict[str, Any] = {
        "robot": robot,
        "gains": gains,
        "scenario": scenario,
        "feedforward": False,
        "controller": None,
        **{k: v for k, v in options.items() if k in _NOT_SETTINGS},
    }
    total = len(runs) if isinstance(runs, Sized) else 0  # 0: not known before the runs are drawn
    n_threads = workers if workers is not None else os.cpu_count() or 1
    if total:
        n_threads = min(total, n_threads)
    prepared = _Batch()
    shared: dict[Any, Any] = {}  # what runs of other seeds share (prepare's ``shared``)
    # each run goes to the threads as soon as it is prepared: preparing the next (and whatever makes the
    # overrides of a lazy ``runs``) overlaps the loops already running
    with ThreadPoolExecutor(max_workers=max(1, n_threads), thread_name_prefix="flexjoint-batch") as pool:
        futures: list[Future[None]] = []
        serial: list[int] = []
        for i, run in enumerate(runs):
            prepared.add(_prepared(i, run, common, base, shared))
            if n_threads > 1 and prepared.sims[i].loop.mode != "per-period":
                futures.append(pool.submit(prepared.run, i))
            else:
                serial.append(i)
        if not prepared.sims:
            raise ValidationError("runs", "at least one run", "none")
        for i in serial:
            prepared.run(i)
            report(progress, prepared.tick(), max(total, len(prepared.sims)), "runs")
        for fut in as_completed(futures):
            fut.result()
            report(progress, prepared.tick(), max(total, len(prepared.sims)), "runs")
    return prepared.results(errors)


def _prepared(i: int, run: Any, common: dict[str, Any], base: SimulationSettings,
              shared: dict[Any, Any]) -> PreparedSimulation:  # fmt: skip
    """Run ``i`` of a batch, prepared: ``common`` and ``base`` overridden by the mapping ``run``; ``shared``:
    what it shares with the batch's other runs (:func:`~.prepare.prepare`)."""
    if not isinstance(run, Mapping):
        raise ValidationError(f"runs[{i}]", "a mapping of simulate's arguments", type(run).__name__)
    unknown = [k for k in run if k not in RUN_KEYS]
    if unknown:
        raise ValidationError(f"runs[{i}]", f"arguments of simulate ({', '.join(RUN_KEYS)})", f"{unknown[0]!r}")
    args = {**common, **{k: v for k, v in run.items() if k in _NOT_SETTINGS}}
    settings = with_options(base, {k: v for k, v in run.items() if k in SETTINGS_FIELDS}, "simulate_batch")
    return prepare(args["robot"], args["gains"], args["scenario"], settings, feedforward=args["feedforward"],
                   controller=args["controller"], shared=shared)  # fmt: skip


class _Batch:
    """The prepared runs of a batch, what they gave (a result or a divergence) and how many finished."""

    def __init__(self) -> None:
        self.sims: list[PreparedSimulation] = []
        self.out: list[SimulationResult | SimulationError | None] = []
        self.finished = 0

    def add(self, sim: PreparedSimulation) -> None:
        self.sims.append(sim)
        self.out.append(None)

    def run(self, i: int) -> None:
        """Run simulation ``i`` (in any thread) and make its result there, beside the other threads' loops (not
        after them all in the calling thread); keep the result or the divergence."""
        try:
            self.out[i] = self.sims[i].run()
        except SimulationError as exc:
            self.out[i] = exc

    def tick(self) -> int:
        """Count one more finished run; the count."""
        self.finished += 1
        return self.finished

    def results(self, errors: str) -> list[SimulationResult | SimulationError]:
        """The results in run order; the first divergence raised with ``errors="raise"``."""
        results: list[SimulationResult | SimulationError] = []
        for i, got in enumerate(self.out):
            if isinstance(got, SimulationError) and errors == "raise":
                raise SimulationError(f"run {i} of the batch: {got}", time=got.time, state=got.state)
            assert got is not None
            results.append(got)
        return results
