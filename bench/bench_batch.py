"""Batched runs of the arm: simulations per second one at a time and over all cores, in one run.

Issue "The whole arm in the compiled loop": ``bench/`` reports simulations per second of
``medical-7dof`` for 1 run and for a batch over all cores, and the speed-up.

``runs`` closed-loop simulations of ``point_to_point`` (``duration`` s at 3 kHz, the default
``fast`` integration, friction, the observer and the robot's sensors), each its own seed:

* ``one at a time``: ``fj.simulate`` called ``runs`` times (the baseline);
* ``batch, 1 thread``: ``fj.simulate_batch(..., workers=1)`` (what batching costs by itself);
* ``batch, all cores``: ``fj.simulate_batch(...)``, one thread per core;
* ``perturbed plants``: the batch over all cores, each run its own plant drawn from
  ``Uncertainty`` (stiffness and link inertia, as in ``robustness --scenario``);
* ``processes, all cores``: the same runs one at a time, split over one forked process per core
  (started before the clock): what the cores give to independent runs, the machine's own ceiling
  for the batch (it loses nothing to the GIL, shares nothing).

Best and median of ``repeats``, the variants interleaved so that a slow spell of the machine
hits all of them; the speed-ups also as the median of each turn's own ratio (a turn's variants ran
within about a second of one another). Run: python bench/bench_batch.py
"""

from __future__ import annotations

import multiprocessing
import os
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

import flexjoint as fj
from flexjoint.model.uncertainty import draw, perturbed_robot
from flexjoint.simulation import point_to_point

UNCERTAINTY = {
    "stiffness": {"distribution": "uniform", "low": 0.8, "high": 1.2},
    "link_inertia": {"distribution": "uniform", "low": 0.8, "high": 1.3},
}


def main(runs: int | None = None, duration: float = 2.0, repeats: int = 5, quiet: bool = False) -> dict[str, float]:
    """Measure and print; return simulations per second (best of ``repeats``) of each variant and the ratios."""
    say = (lambda *a: None) if quiet else print
    cores = os.cpu_count() or 1
    n_runs = runs if runs is not None else 8 * cores
    robot = fj.load_model("medical-7dof")
    gains = fj.design_mimo(robot)
    sc = point_to_point(robot, duration=duration)
    unc = fj.Uncertainty.from_dict(UNCERTAINTY)
    plants = [{"robot": perturbed_robot(robot, draw(unc, robot, 0, i)), "seed": i} for i in range(n_runs)]
    fj.simulate_batch(robot, gains, point_to_point(robot, duration=0.01), 2)  # compile / load
    _JOB.update(robot=robot, gains=gains, scenario=sc)  # what the forked processes inherit
    pool = ProcessPoolExecutor(cores, mp_context=multiprocessing.get_context("fork"))
    chunks = [list(range(i, n_runs, cores)) for i in range(cores)]
    list(pool.map(_one_at_a_time, [[0]] * cores))  # started and warm before the clock
    variants: dict[str, Callable[[], object]] = {
        "one at a time": lambda: [fj.simulate(robot, gains, sc, seed=i) for i in range(n_runs)],
        "batch, 1 thread": lambda: fj.simulate_batch(robot, gains, sc, n_runs, workers=1),
        "batch, all cores": lambda: fj.simulate_batch(robot, gains, sc, n_runs),
        "perturbed plants": lambda: fj.simulate_batch(robot, gains, sc, plants),
        "processes, all cores": lambda: list(pool.map(_one_at_a_time, chunks)),
    }
    times: dict[str, list[float]] = {k: [] for k in variants}
    try:
        for _ in range(repeats):
            for name, run in variants.items():
                t0 = time.perf_counter()
                run()
                times[name].append(time.perf_counter() - t0)
    finally:
        pool.shutdown()
    out: dict[str, float] = {"runs": float(n_runs), "cores": float(cores)}
    for name, ts in times.items():
        key = name.replace(",", "").replace(" ", "_")
        out[f"{key}_sims_per_s"] = n_runs / min(ts)
        out[f"{key}_median_sims_per_s"] = n_runs / float(np.median(ts))
    base = out["one_at_a_time_sims_per_s"]
    out["speedup"] = out["batch_all_cores_sims_per_s"] / base
    out["speedup_median"] = out["batch_all_cores_median_sims_per_s"] / out["one_at_a_time_median_sims_per_s"]
    single = np.asarray(times["one at a time"])
    out["speedup_per_turn"] = float(np.median(single / np.asarray(times["batch, all cores"])))
    out["processes_per_turn"] = float(np.median(single / np.asarray(times["processes, all cores"])))
    say(f"medical-7dof, {n_runs} runs of point_to_point {duration:g} s at 3 kHz (fast, friction, observer, "
        f"noise), {cores} cores; best and median of {repeats}")  # fmt: skip
    say(f"{'variant':<20} {'sims/s':>8} {'median':>8} {'x one at a time':>16} {'RTF per core':>13}")
    for name in variants:
        key = name.replace(",", "").replace(" ", "_")
        best, med = out[f"{key}_sims_per_s"], out[f"{key}_median_sims_per_s"]
        threads = 1 if name in ("one at a time", "batch, 1 thread") else cores
        say(f"{name:<20} {best:>8.1f} {med:>8.1f} {best / base:>16.2f} {best * duration / threads:>13.1f}")
    say(f"speed-up of the batch over all cores: {out['speedup']:.2f} (best), {out['speedup_median']:.2f} (median), "
        f"{out['speedup_per_turn']:.2f} (median of the turns' ratios); {cores} processes: "
        f"{out['processes_per_turn']:.2f} (median of the turns' ratios)")
    return out


_JOB: dict[str, Any] = {}


def _one_at_a_time(seeds: list[int]) -> int:
    """In a forked process: ``fj.simulate`` of the inherited job for each seed, one after the other."""
    for seed in seeds:
        fj.simulate(_JOB["robot"], _JOB["gains"], _JOB["scenario"], seed=seed)
    return len(seeds)


if __name__ == "__main__":
    main()
