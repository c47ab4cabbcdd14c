"""A robustness study: many perturbed plants under one controller, serially or on a Dask cluster.

:func:`robustness` splits the sample indices into batches (``batch_size`` per task) and
evaluates them (:mod:`.sampling`):

* serially in this process (``workers=1``, no cluster: small runs and tests);
* on a local Dask cluster, one single-threaded worker process per core by default
  (``workers`` to choose);
* on an existing cluster (``scheduler="tcp://host:port"``).

Every sample's draws depend only on ``(seed, sample index)``, and the rows are put back in
index order, so the result is identical for any number of workers and any batch size. A
task whose worker dies is resubmitted by Dask (``retries``), so the run completes.

The summary (:meth:`RobustnessResult.to_dict`) gives the fractions locally stable and
extended certified, quantiles of the decay rate, the worst sample and a sensitivity
ranking. The ranking method: for every factor that varies and can move the decay rate (friction is
no part of the linearised loop), Spearman's rank correlation with the decay rate over the samples
(a monotone effect of any shape counts; the sign says whether a larger factor helps), with its 95 %
interval from :data:`BOOTSTRAP_RESAMPLES` bootstrap resamples; the factors ranked by its absolute
value, the ones left out named with why. With a scenario the quantiles of its metrics over the
locally stable samples whose run stayed finite come too, with the number of samples they cover (an
unstable plant under the torque limits may oscillate at the limits without diverging; it would
dominate them), and a ranking of every varying factor (friction too) against the RMS error.
"""

from __future__ import annotations

import copy
import math
import os
import pickle
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._json import jsonable
from .._progress import ProgressCallback, report
from ..design.gains import Gains
from ..errors import ValidationError
from ..model.robot import FlexibleJointRobot
from ..model.uncertainty import Uncertainty
from ..simulation.settings import SimulationSettings
from ..stability.certificate import DEFAULT_OFFSET_TOLERANCE, check_offset_tolerance
from ..stability.lipschitz import gravity_lipschitz
from .checkpoint import Checkpoint
from .sampling import NONLINEAR_PARAMETERS, SCENARIO_METRICS, Study, evaluate_batch, evaluate_packed

__all__ = ["RobustnessResult", "robustness"]

QUANTILES = {"p01": 0.01, "p05": 0.05, "p50": 0.5}
#: bootstrap resamples of a rank correlation's interval
BOOTSTRAP_RESAMPLES = 200


#: the default tasks per worker: small enough that the workers finish together (the last task of a 20,000-sample
#: study on two workers takes about 1 s), large enough that Dask's share of a task stays a few milliseconds
TASKS_PER_WORKER = 16


def _spearman(x: np.ndarray, y: np.ndarray) -> tuple[float, list[float]]:
    """Spearman's rank correlation of ``x`` and ``y`` and its bootstrap 95 % interval (seeded; 0 where either is
    constant). The resampled pairs keep the whole sample's ranks (Pearson's correlation of the ranks over the
    resampled pairs): no re-ranking per resample, so the interval costs two passes over the samples per resample
    (a 20,000-sample study's ranking in well under a second), and it differs from re-ranked resamples by
    ``O(1/samples)``."""
    from scipy.stats import rankdata

    if x.size < 3 or np.ptp(x) == 0 or np.ptp(y) == 0:
        return 0.0, [0.0, 0.0]
    rx, ry = rankdata(x), rankdata(y)

    def rho(a: np.ndarray, b: np.ndarray) -> float:
        a, b = a - a.mean(), b - b.mean()
        den = float(np.sqrt(np.dot(a, a) * np.dot(b, b)))
        return float(np.dot(a, b)) / den if den > 0.0 else 0.0

    rng = np.random.default_rng(0)
    boot = np.empty(BOOTSTRAP_RESAMPLES)
    for k in range(BOOTSTRAP_RESAMPLES):
        i = rng.integers(0, x.size, x.size)
        boot[k] = rho(rx[i], ry[i])
    return rho(rx, ry), [float(np.quantile(boot, 0.025)), float(np.quantile(boot, 0.975))]


#: the upper tail of the scenario metrics (larger is worse)
METRIC_QUANTILES = {"p50": 0.5, "p95": 0.95, "p99": 0.99}


@dataclass
class RobustnessResult:
    """Every sample's factors and results (``rows``, in sample order), and how the run was made.

    Attributes
    ----------
    rows : list of dict
        One row per sample, in sample order: ``"sample"``, each factor drawn [-] and the results
        (``"decay_rate"`` [1/s], ``"locally_stable"``, ``"extended_certified"``, ...; :meth:`column`).
    factor_names : list of str
        The factors' keys in ``rows``.
    settings : dict
        How the study was made: the model, the controller, the seed, ``q_d`` [rad], the uncertainty file's
        content, the scenario and its duration [s], the nominal ``alpha`` [N m/rad], the offset tolerance
        [rad] and the simulation settings.
    """

    rows: list[dict[str, Any]]
    factor_names: list[str]
    settings: dict[str, Any] = field(default_factory=dict)
    #: how it ran (engine, workers, batch size, wall time [s], samples per second); not in :meth:`to_dict`,
    #: which is the same for any engine
    run: dict[str, Any] = field(default_factory=dict)
    #: where the finished batches were kept while it ran (removed by :meth:`save`), if anywhere
    checkpoint: Checkpoint | None = field(default=None, repr=False)
    #: the summaries already made (:meth:`to_dict`, :meth:`sensitivity` per metric): the rows are the study's and
    #: do not change, and the printed lines, the saved summary and the figures read the same one
    _made: dict[str, Any] = field(default_factory=dict, init=False, repr=False, compare=False)

    def column(self, name: str) -> np.ndarray:
        """One column over the samples.

        Parameters
        ----------
        name
            A key of every row: ``"sample"``, a factor (:attr:`factor_names`), ``"decay_rate"`` [1/s],
            ``"locally_stable"``, ``"extended_certified"``, ... (module doc of :mod:`.sampling`).

        Returns
        -------
        numpy.ndarray, shape (samples,)
            The column, in sample order.

        Raises
        ------
        KeyError
            For a name that is no column.
        """
        return np.array([r[name] for r in self.rows])

    def sensitivity(self, metric: str = "decay_rate") -> list[dict[str, Any]]:
        """Per factor that can move ``metric``: Spearman's rank correlation with it and its bootstrap 95 %
        interval, ranked by its size (module doc). A factor that does not vary is left out, and so is friction
        for the decay rate (the linearised loop has none: :meth:`left_out`).

        Parameters
        ----------
        metric
            ``"decay_rate"`` or, with a scenario, one of its metrics (over the samples that define it).
        """
        key = f"sensitivity {metric}"
        if key not in self._made:
            self._made[key] = self._sensitivity(metric)
        return copy.deepcopy(self._made[key])

    def _sensitivity(self, metric: str) -> list[dict[str, Any]]:
        """:meth:`sensitivity`, computed."""
        y = self.column(metric).astype(float)
        keep = np.isfinite(y)
        if metric != "decay_rate":  # a scenario's metric: the samples its quantiles cover
            keep &= ~self.column("diverged").astype(bool) & self.column("locally_stable").astype(bool)
        out = []
        skip = self.left_out(metric)
        for name in self.factor_names:
            if name in skip:
                continue
            x = self.column(name)[keep]
            rho, interval = _spearman(x, y[keep])
            out.append({"factor": name, f"spearman_{metric}": rho, "interval_95": interval})
        return sorted(out, key=lambda d: -abs(d[f"spearman_{metric}"]))

    def left_out(self, metric: str = "decay_rate") -> dict[str, str]:
        """The factors :meth:`sensitivity` leaves out for ``metric``, with why.

        Parameters
        ----------
        metric
            As for :meth:`sensitivity`.
        """
        out = {}
        for name in self.factor_names:
            if np.ptp(self.column(name)) == 0:
                out[name] = "does not vary"
            elif metric == "decay_rate" and name.startswith(NONLINEAR_PARAMETERS):
                out[name] = "friction: not in the linearised loop"
        return out

    def _ruled_out(self, failing: np.ndarray) -> dict[str, Any]:
        """Of the ``failing`` samples (their conditions fail): how many each parameter alone rules out, and how many
        none does."""
        keys = [k for k in self.rows[0] if k.startswith("ruled_out_by_")]
        alone = {k.removeprefix("ruled_out_by_"): int((self.column(k).astype(bool) & failing).sum()) for k in keys}
        single = np.zeros(len(self.rows), dtype=bool)
        for k in keys:
            single |= self.column(k).astype(bool)
        return {"conditions_ruled_out_by": alone, "conditions_ruled_out_jointly": int((failing & ~single).sum())}

    def to_dict(self) -> dict[str, Any]:
        """The summary (module doc), for ``--json``."""
        if "summary" not in self._made:
            self._made["summary"] = self._summary()
        return copy.deepcopy(self._made["summary"])

    def _summary(self) -> dict[str, Any]:
        """:meth:`to_dict`, computed."""
        n = len(self.rows)
        decay = self.column("decay_rate")
        stable = self.column("locally_stable").astype(bool)
        offsets = self.column("offset_rad").astype(float)
        converges = self.column("converges").astype(bool)
        worst = self.rows[int(np.argmin(decay))]
        out: dict[str, Any] = {
            "samples": n,
            "fraction_locally_stable": float(stable.mean()),
            "fraction_extended_certified": float(self.column("extended_certified").astype(bool).mean()),
            "fraction_converging": float(converges.mean()),
            "offset_rad": {"max": float(offsets.max()),
                           **{k: float(np.quantile(offsets, q)) for k, q in METRIC_QUANTILES.items()}},
            "offset_tolerance_rad": float(self.settings.get("offset_tolerance", DEFAULT_OFFSET_TOLERANCE)),
            "extended_failed_by": {
                "conditions": int((~converges).sum()),
                "offset": int((converges & ~self.column("extended_certified").astype(bool)).sum()),
            },
            **self._ruled_out(~converges),
            "standard_error_locally_stable": float(np.sqrt(stable.mean() * (1 - stable.mean()) / n)),
            "decay_rate": {k: float(np.quantile(decay, q)) for k, q in QUANTILES.items()},
            "decay_rate_unit": "1/s",
            "redrawn": int(self.column("redrawn").sum()),
            "worst": {
                "sample": worst["sample"], "decay_rate": worst["decay_rate"],
                "factors": {k: worst[k] for k in self.factor_names},
            },
            "sensitivity": self.sensitivity(),
            "sensitivity_method": (f"Spearman rank correlation of each factor with the decay rate, its 95 % interval "
                                   f"from {BOOTSTRAP_RESAMPLES} bootstrap resamples (seeded)"),
            "sensitivity_left_out": self.left_out(),
        }
        if self.settings.get("scenario") is not None:
            diverged = self.column("diverged").astype(bool)
            out["fraction_diverged"] = float(diverged.mean())
            out["metrics_over"] = "the locally stable samples whose simulation stayed finite"
            out["metrics"] = {}
            keep = ~diverged & self.column("locally_stable").astype(bool)
            for name, unit in SCENARIO_METRICS.items():
                v = self.column(name)[keep].astype(float)
                v = v[np.isfinite(v)]  # a metric a run does not define (no move within it, no torque limit)
                out["metrics"][name] = {
                    "unit": unit, "samples": int(v.size),
                    **{k: float(np.quantile(v, q)) if v.size else None for k, q in METRIC_QUANTILES.items()},
                }
            out["sensitivity_rms_error_rad"] = self.sensitivity("rms_error_rad")
        out["settings"] = self.settings
        return jsonable(out)

    def save(self, directory: str | Path) -> Path:
        """``samples.csv``, ``samples.npz``, ``summary.json`` and the figures into ``directory``.

        Parameters
        ----------
        directory
            The folder to write into (made if missing; files of the same name replaced, others left alone). The
            files are written to a temporary folder beside it first: they appear together, or not at all.

        Returns
        -------
        pathlib.Path
            ``directory``.

        Raises
        ------
        ValidationError
            For a path that cannot take a folder (naming ``directory``), or a summary value that is not finite.
        """
        from .._output import json_text, output_folder
        from .figures import plot_robustness

        names = list(self.rows[0])
        summary = json_text(self.to_dict(), "summary")

        def cells(k: str) -> list[str]:  # a column's cells; empty for what a sample does not define (a diverged run)
            return [("1" if v else "0") if isinstance(v, (bool, np.bool_)) else repr(float(v)) if math.isfinite(v)
                    else "" for v in (r[k] for r in self.rows)]  # fmt: skip

        with output_folder(directory, "directory") as d:
            lines = [",".join(names)] + [",".join(row) for row in zip(*(cells(k) for k in names), strict=True)]
            (d / "samples.csv").write_text("\n".join(lines) + "\n", encoding="utf-8")
            # nothing non-finite in the .npz either: an undefined entry is 0 there, with a mask <name>_defined
            columns: dict[str, Any] = {}
            for k in names:
                col = self.column(k)
                if col.dtype.kind == "f" and not np.all(np.isfinite(col)):
                    columns[f"{k}_defined"] = np.isfinite(col)
                    col = np.where(np.isfinite(col), col, 0.0)
                columns[k] = col
            np.savez(d / "samples.npz", **columns)
            (d / "summary.json").write_text(summary, encoding="utf-8")
            plot_robustness(self, d)
        if self.checkpoint is not None:
            self.checkpoint.remove()
        return Path(directory)


def robustness(
    robot: FlexibleJointRobot,
    gains: Gains,
    uncertainty: Uncertainty,
    samples: int,
    *,
    seed: int = 0,
    q_d: object | None = None,
    scenario: str | None = None,
    duration: float | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    batch_size: int | None = None,
    threads: int | None = None,
    settings: SimulationSettings | None = None,
    offset_tolerance: float = DEFAULT_OFFSET_TOLERANCE,
    checkpoint: str | Path | None = None,
    resume: bool = False,
    progress: ProgressCallback | None = None,
) -> RobustnessResult:
    """Evaluate ``samples`` perturbed plants under ``gains`` (module doc).

    Parameters
    ----------
    robot, gains, uncertainty
        The nominal robot, the controller (it keeps its nominal model) and the factors.
    samples, seed
        How many samples, and the seed of their draws.
    q_d
        Where to linearise and certify [rad]; default the scenario's final ``q_d`` with a
        scenario, else the robot's operating point.
    scenario, duration
        A built-in scenario to simulate per sample, and its duration [s].
    workers
        ``1``: serial, in this process; more: a local Dask cluster of that many single-threaded
        worker processes; default one per core (serial when there is one core).
    scheduler
        The address of an existing Dask scheduler (``tcp://host:port``) instead of a local cluster.
    batch_size
        Samples per task; default such that every worker gets about :data:`TASKS_PER_WORKER` tasks.
    threads
        Threads per worker for a task's simulations, side by side
        (:func:`~flexjoint.simulation.simulate_batch`); default one per core in this process, 1 on a
        Dask worker (it has a core of its own).
    settings
        How the scenario is simulated on every plant (:class:`~flexjoint.simulation.settings.SimulationSettings`;
        default its defaults). Its ``seed`` is the simulations' (sensor noise), ``seed`` above the draws'.
    offset_tolerance
        The largest distance [rad] of a plant's rest position from ``q_d`` (per joint) for the sample to count as
        extended certified (default 1 mrad): a plant whose stiffness or gravity differs from the controller's
        model converges to an equilibrium of its own (:func:`~flexjoint.stability.equilibrium.plant_equilibrium`).
    checkpoint
        A folder to keep every finished batch in as it comes (:class:`~.checkpoint.Checkpoint`), so that a stopped
        study can resume; :meth:`RobustnessResult.save` removes it (``flexjoint robustness -o DIR`` keeps it in
        ``DIR/unfinished``). Default: none.
    resume
        Continue the study the ``checkpoint`` folder holds: its samples are kept and only the missing ones
        computed; the result is that of an uninterrupted run.
    progress
        Called with a :class:`~flexjoint._progress.ProgressEvent` after every finished batch (the samples
        done and in all, unit ``"samples"``).
    """
    _check_arguments(samples, workers, scheduler, duration, seed, batch_size, threads, settings, offset_tolerance)
    if resume and checkpoint is None:
        raise ValidationError("resume", "a checkpoint folder to resume from", "none")
    from ..simulation.scenario import make_scenario

    n = robot.n
    if q_d is None:
        if scenario is not None:
            sc = make_scenario(scenario, robot, **({} if duration is None else {"duration": duration}))
            q_lin = np.asarray(sc.q_d(np.array([sc.duration])), dtype=float)[0]
        else:
            q_lin = robot.operating_point.copy()
    else:
        from .._checks import as_vector

        q_lin = as_vector(q_d, "q_d", n)
    alpha = float(gravity_lipschitz(robot.rigid_body).alpha)
    cores = os.cpu_count() or 1
    n_workers = workers if workers is not None else (1 if scheduler is None and cores == 1 else cores)
    in_process = scheduler is None and n_workers == 1
    n_threads = threads if threads is not None else (cores if in_process else 1)
    study = Study(robot, gains, uncertainty, int(seed), q_lin, alpha, scenario, duration, int(n_threads), settings,
                  float(offset_tolerance))
    size = batch_size or max(1, -(-samples // (TASKS_PER_WORKER * n_workers)))
    record = {
        "model": robot.name, "controller": gains.method, "seed": int(seed), "q_d": q_lin,
        "uncertainty": uncertainty.to_dict(), "scenario": scenario, "duration": duration,
        "alpha_nominal": alpha, "offset_tolerance": float(offset_tolerance),
    }  # fmt: skip
    if settings is not None:
        record["simulation"] = settings.to_dict()
    store = None
    if checkpoint is not None:
        store = Checkpoint(checkpoint, {**record, "gains": gains.to_dict()}, resume=resume)
    kept = [] if store is None else [r for i, r in sorted(store.rows.items()) if i < samples]
    todo = sorted(set(range(samples)) - {int(r["sample"]) for r in kept})
    batches = [todo[i:i + size] for i in range(0, len(todo), size)]
    t0 = time.perf_counter()
    if kept:
        report(progress, len(kept), samples, "samples", f"resumed: {len(kept)} samples kept")
    if in_process or not batches:
        rows: list[dict[str, Any]] = list(kept)
        for b in batches:
            done = evaluate_batch(study, b)
            if store is not None:
                store.add(done)
            rows.extend(done)
            report(progress, len(rows), samples, "samples")
        engine = "serial"
    else:
        rows = kept + _on_dask(study, batches, n_workers, scheduler, progress, samples, store, len(kept))
        engine = "dask" if scheduler is None else f"dask {scheduler}"
    rows.sort(key=lambda r: r["sample"])
    wall = time.perf_counter() - t0
    factor_names = [k for k in rows[0] if k not in _RESULT_KEYS and not k.startswith("ruled_out_by_")]
    run = {"engine": engine, "workers": n_workers, "threads": n_threads, "batch_size": size, "wall_time_s": wall,
           "samples_per_s": len(todo) / wall if wall > 0 else float("inf"), "resumed_samples": len(kept)}  # fmt: skip
    return RobustnessResult(rows, factor_names, record, run, store)


def _check_arguments(samples: Any, workers: int | None, scheduler: str | None, duration: float | None, seed: int,
                     batch_size: int | None, threads: int | None, settings: Any, offset_tolerance: float) -> None:
    """The checks of :func:`robustness`'s arguments, each error naming its argument."""
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 1:
        raise ValidationError("samples", "a positive number of samples", repr(samples))
    if samples > MAX_SAMPLES:
        raise ValidationError("samples", f"at most {MAX_SAMPLES:.0e} samples (their rows are kept in memory)",
                              repr(samples))  # fmt: skip
    if workers is not None and (isinstance(workers, bool) or workers < 1):
        raise ValidationError("workers", "a positive number of worker processes", repr(workers))
    if workers is not None and scheduler is None and workers > MAX_LOCAL_WORKERS:
        raise ValidationError("workers", f"at most {MAX_LOCAL_WORKERS} worker processes on this machine (a cluster "
                              "of more: --scheduler)", repr(workers))  # fmt: skip
    if duration is not None and not (np.isfinite(duration) and duration > 0.0):
        raise ValidationError("duration", "a positive duration [s]", repr(duration))
    if scheduler is not None:
        check_scheduler_address(scheduler)
    from .._checks import check_seed

    check_seed(seed)
    if batch_size is not None and batch_size < 1:
        raise ValidationError("batch_size", "a positive number of samples per task", repr(batch_size))
    if threads is not None and (isinstance(threads, bool) or threads < 1):
        raise ValidationError("threads", "a positive number of threads per worker", repr(threads))
    if settings is not None and not isinstance(settings, SimulationSettings):
        raise ValidationError("settings", "a SimulationSettings", type(settings).__name__)
    check_offset_tolerance(offset_tolerance)


_RESULT_KEYS = {"sample", "redrawn", "locally_stable", "decay_rate", "extended_certified", "smallest_margin",
                "converges", "offset_rad", "diverged", *SCENARIO_METRICS}  # fmt: skip


#: The most samples of one study (every row is kept, with its factors)
MAX_SAMPLES = 10**7
#: The most local worker processes (each one a Python process with the robot and numba loaded)
MAX_LOCAL_WORKERS = 256


def check_scheduler_address(address: str) -> str:
    """A Dask scheduler address ``tcp://host:port`` (or ``tls://``), checked before any work."""
    import re

    m = re.fullmatch(r"(tcp|tls)://(\[[0-9A-Fa-f:]+\]|[A-Za-z0-9_.-]+):([0-9]{1,5})", address)
    if m is None or not 0 < int(m.group(3)) < 65536:
        raise ValidationError("scheduler", "a Dask scheduler address tcp://HOST:PORT", repr(address)[:80])
    return address


#: Dask's settings for the local cluster of a study: no dashboard reads what these measure, which an idle
#: cluster of two workers spent about 11 % of a core on (this process 4.7 %, each worker 3.3 %, measured on a
#: 2-core machine; 1.3 % with these): the workers' profiles of their own stacks every 10 ms, the event loop's
#: tick every 20 ms, the system monitor every 0.5 s and the nannies' memory checks every 0.1 s.
LOCAL_CLUSTER_CONFIG: dict[str, Any] = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.worker.memory.monitor-interval": "1s",
}


def _load_reporting() -> None:
    """Import what the summary and the figures need (scipy's ranks, matplotlib's figures; no backend chosen
    here): about 0.6 s that a cluster's caller spends while its workers compute, instead of after them."""
    import matplotlib.figure  # noqa: F401
    import scipy.stats  # noqa: F401


def _on_dask(
    study: Study, batches: list[list[int]], workers: int, scheduler: str | None,
    progress: ProgressCallback | None, total: int, store: Checkpoint | None = None, kept: int = 0,
) -> list[dict[str, Any]]:  # fmt: skip
    import sys
    import tempfile

    import dask
    import distributed  # noqa: F401 - its defaults in dask's configuration before the block below sets a key of it

    config: dict[str, Any] = {}
    if scheduler is None:
        config.update(LOCAL_CLUSTER_CONFIG)
    if scheduler is None and sys.platform.startswith("linux"):
        # local workers forked from this process, which has flexjoint imported: measured on the test-bed, the
        # cluster is ready in 0.2 s instead of 0.9 s and then 4.7 to 5.7 s of both spawned workers importing it
        config["distributed.worker.multiprocessing-method"] = "fork"
    # the local cluster's scratch space (dask-scratch-space) in a folder of its own, removed with the cluster
    with tempfile.TemporaryDirectory(prefix="flexjoint-dask-") as scratch, \
            dask.config.set({"temporary-directory": scratch, **config}):  # fmt: skip
        return _on_cluster(study, batches, workers, scheduler, progress, total, store, kept)


def _on_cluster(
    study: Study, batches: list[list[int]], workers: int, scheduler: str | None,
    progress: ProgressCallback | None, total: int, store: Checkpoint | None, kept: int,
) -> list[dict[str, Any]]:  # fmt: skip
    from distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler is None:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                               silence_logs=40)  # fmt: skip
        client = Client(cluster)
    else:
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, ValueError, TimeoutError) as exc:
            raise ValidationError("scheduler", "the address of a running Dask scheduler", f"{scheduler} "
                                  f"({' '.join(str(exc).split())[:120]})") from None  # fmt: skip
    try:
        shipped = client.scatter(study, broadcast=True)
        futures = [client.submit(evaluate_packed, shipped, b, retries=3, pure=False) for b in batches]
        _load_reporting()  # while the workers compute, this process would only wait
        rows: list[dict[str, Any]] = []
        seen = set(client.scheduler_info()["workers"])
        lost: set[str] = set()
        for fut in as_completed(futures):
            done = pickle.loads(fut.result())  # what evaluate_packed pickled, in this process
            if store is not None:
                store.add(done)
            rows.extend(done)
            now = set(client.scheduler_info()["workers"])
            lost |= seen - now  # a worker that died: the scheduler runs its tasks again elsewhere
            seen |= now
            stage = f"{len(lost)} worker(s) lost, their tasks run again" if lost else ""
            report(progress, kept + len(rows), total, "samples", stage)
        return rows
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
