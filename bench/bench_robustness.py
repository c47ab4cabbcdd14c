"""Robustness study throughput: samples per second, serial and on a local Dask cluster, in the same run.

Issue "Robustness under parameter uncertainty": samples per second, serial and on the
local cluster, on both models, and the speed-up on this machine's cores.

Per model (``testbed-45``, ``medical-7dof``; MIMO gains of ``design_mimo``) and an
uncertainty on every parameter of the file format, the same samples are evaluated:

* serially (``workers=1``: this process, no cluster), before the cluster starts;
* on a local Dask cluster with one single-threaded worker process per core, started
  before the timing (its start-up is reported on its own), warmed by a small study (a
  worker's first task imports flexjoint and rebuilds the robot) and reached through its
  scheduler address, as ``--scheduler`` does.

BLAS runs single-threaded in this process as in the workers (set before numpy loads), so
the serial figure is one core's. Each sample: the perturbed plant, the eigenvalues of its linearised closed
loop, and the
Lyapunov certificate of the effective loop (no simulation). The summaries of the two
runs must be equal (they are compared).

Run: python bench/bench_robustness.py

``python bench/bench_robustness.py --command`` times the whole command instead, as a user runs it
(start-up, the cluster, the summary and the figures included): ``flexjoint robustness testbed-45``
with 20,000 samples of the stiffness, damping and gravity factors (:data:`COMMAND_UNCERTAINTY`), ``--workers 1``
and ``--workers 2`` in turns, each its own process; the medians, each turn's ratio and whether the two
``summary.json`` are the same. Each turn also runs two serial commands of half the samples side by side
(other seeds): what the machine's cores give to independent processes, the ceiling of the cluster's ratio.
"""

from __future__ import annotations

import os

# single-threaded BLAS here too, as in every Dask worker: the serial baseline is one core, and an
# idle multi-threaded BLAS in this process would spin against the workers (measured: 2x slower)
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import json  # noqa: E402
import statistics  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import flexjoint as fj  # noqa: E402
from flexjoint.model.uncertainty import Uncertainty  # noqa: E402
from flexjoint.robustness import robustness  # noqa: E402

UNCERTAINTY = {
    "stiffness": {"distribution": "uniform", "low": 0.7, "high": 1.3},
    "damping": {"distribution": "lognormal", "sigma": 0.5},
    "motor_inertia": {"distribution": "normal", "sigma": 0.05},
    "link_inertia": {"distribution": "uniform", "low": 1.0, "high": 1.5},
    "gravity": {"distribution": "uniform", "low": 0.9, "high": 1.3},
    "coulomb": {"distribution": "uniform", "low": 0.5, "high": 2.0},
    "viscous": {"distribution": "uniform", "low": 0.5, "high": 2.0},
}
SAMPLES = {"testbed-45": 8000, "medical-7dof": 1600}
#: the whole command's study: the factors the linearised loop and the proof depend on
COMMAND_UNCERTAINTY = {
    "stiffness": {"distribution": "uniform", "low": 0.8, "high": 1.2},
    "damping": {"distribution": "uniform", "low": 0.5, "high": 1.5},
    "gravity": {"distribution": "uniform", "low": 0.9, "high": 1.1},
}


def main(scale: float = 1.0, quiet: bool = False) -> dict[str, float]:
    """Time both engines per model; ``scale`` multiplies the sample counts. Returns the figures.

    The workers' share: the time their tasks computed (Dask's task stream), over workers x the study's wall
    time; the rest is the scheduler's and the transfers' (submitting, shipping the rows back) and the
    workers' idle ends."""
    from distributed import Client, LocalCluster, get_task_stream

    cores = os.cpu_count() or 1
    u = Uncertainty.from_dict(UNCERTAINTY)
    out: dict[str, float] = {"cores": float(cores)}
    studies = {}
    for name, n in SAMPLES.items():  # serial first, with no cluster alive on the machine
        robot = fj.load_model(name)
        gains = fj.design_mimo(robot)
        samples = max(2 * cores, int(n * scale))
        robustness(robot, gains, u, min(samples, 4), workers=1)  # warm: imports, caches
        studies[name] = (robot, gains, samples, robustness(robot, gains, u, samples, workers=1))
    import dask as dask_config

    # the cluster's scratch space (dask-scratch-space) in a folder of its own, removed with it
    scratch = tempfile.TemporaryDirectory(prefix="bench-robustness-")
    t0 = time.perf_counter()
    with dask_config.config.set({"temporary-directory": scratch.name}):
        cluster = LocalCluster(n_workers=cores, threads_per_worker=1, processes=True, dashboard_address=None,
                               silence_logs=40)  # fmt: skip
    startup = time.perf_counter() - t0
    out["cluster_startup_s"] = startup
    watch = Client(cluster)  # reads the scheduler's task stream
    try:
        for name, (robot, gains, samples, serial) in studies.items():
            # warm the workers: their first task imports flexjoint and rebuilds the robot
            robustness(robot, gains, u, 4 * cores, scheduler=cluster.scheduler_address, batch_size=1)
            with get_task_stream(client=watch) as stream:
                dask = robustness(robot, gains, u, samples, scheduler=cluster.scheduler_address)
            computed = sum(float(ss["stop"]) - float(ss["start"]) for task in stream.data
                           for ss in task.get("startstops", ()) if ss.get("action") == "compute")  # fmt: skip
            out[f"{name}_workers_share"] = computed / (cores * float(dask.run["wall_time_s"]))
            if json.dumps(serial.to_dict()) != json.dumps(dask.to_dict()):
                raise RuntimeError(f"{name}: the cluster's summary differs from the serial one")
            s, d = serial.run["samples_per_s"], dask.run["samples_per_s"]
            out.update({f"{name}_samples": float(samples), f"{name}_serial_samples_per_s": s,
                        f"{name}_dask_samples_per_s": d, f"{name}_speedup": d / s})  # fmt: skip
    finally:
        watch.close()
        cluster.close()
        scratch.cleanup()
    if not quiet:
        print(f"robustness samples per second: serial vs a local Dask cluster of {cores} single-threaded workers")
        print(f"(cluster start-up {startup:.2f} s, not in the figures; identical summaries checked)")
        print(f"{'model':<14} {'samples':>8} {'serial [1/s]':>13} {'dask [1/s]':>11} {'speed-up':>9} "
              f"{'workers computing':>18}")  # fmt: skip
        for name in SAMPLES:
            print(f"{name:<14} {out[f'{name}_samples']:>8.0f} {out[f'{name}_serial_samples_per_s']:>13.1f} "
                  f"{out[f'{name}_dask_samples_per_s']:>11.1f} {out[f'{name}_speedup']:>9.2f} "
                  f"{out[f'{name}_workers_share']:>17.1%}")  # fmt: skip
    return out


def command(samples: int = 20000, turns: int = 3, workers: int = 2, quiet: bool = False) -> dict[str, float]:
    """The whole ``flexjoint robustness`` command with ``--workers 1`` and ``--workers {workers}``, in turns
    (module doc); wall times [s] and the speed-up (median of the turns' ratios)."""
    say = (lambda *a: None) if quiet else print
    with tempfile.TemporaryDirectory(prefix="bench-robustness-command-") as tmp:
        d = Path(tmp)
        robot = fj.load_model("testbed-45")
        (d / "g.json").write_text(json.dumps(fj.design_mimo(robot).to_dict()), encoding="utf-8")
        (d / "u.json").write_text(json.dumps(COMMAND_UNCERTAINTY), encoding="utf-8")  # JSON is YAML
        env = {k: v for k, v in os.environ.items() if k not in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS",
                                                                 "MKL_NUM_THREADS")}  # as a user's shell has it

        def argv(w: int, n: int, seed: int = 0) -> list[str]:
            return [sys.executable, "-m", "flexjoint.cli", "robustness", "testbed-45", "--gains", str(d / "g.json"),
                    "--uncertainty", str(d / "u.json"), "--samples", str(n), "--workers", str(w), "--seed",
                    str(seed), "-o", str(d / f"w{w}-{n}-{seed}")]  # fmt: skip

        def run(w: int) -> float:
            t0 = time.perf_counter()
            subprocess.run(argv(w, samples), check=True, capture_output=True, env=env, cwd=tmp)
            return time.perf_counter() - t0

        def side_by_side() -> float:
            t0 = time.perf_counter()
            jobs = [subprocess.Popen(argv(1, samples // workers, 1 + i), stdout=subprocess.DEVNULL,
                                     stderr=subprocess.DEVNULL, env=env, cwd=tmp) for i in range(workers)]  # fmt: skip
            if any(job.wait() != 0 for job in jobs):
                raise RuntimeError("a serial robustness command failed")
            return time.perf_counter() - t0

        walls: dict[int, list[float]] = {1: [], workers: []}
        apart: list[float] = []
        for _ in range(turns):
            for w in walls:
                walls[w].append(run(w))
            apart.append(side_by_side())
        same = (d / f"w1-{samples}-0" / "summary.json").read_bytes() == (
            d / f"w{workers}-{samples}-0" / "summary.json"
        ).read_bytes()
    ratios = [a / b for a, b in zip(walls[1], walls[workers], strict=True)]
    ceiling = [a / b for a, b in zip(walls[1], apart, strict=True)]
    out = {"samples": float(samples), "serial_s": statistics.median(walls[1]),
           "workers_s": statistics.median(walls[workers]), "speedup": statistics.median(ratios),
           "side_by_side_s": statistics.median(apart), "ceiling": statistics.median(ceiling),
           "same_summary": float(same)}  # fmt: skip
    say(f"flexjoint robustness testbed-45, {samples} samples, whole command, {turns} turns")
    say("  --workers 1: " + ", ".join(f"{t:.2f}" for t in walls[1]) + " s")
    say(f"  --workers {workers}: " + ", ".join(f"{t:.2f}" for t in walls[workers]) + " s")
    say(f"  {workers} serial commands of {samples // workers} samples side by side: "
        + ", ".join(f"{t:.2f}" for t in apart) + " s")
    say("  ratio per turn: " + ", ".join(f"{r:.2f}" for r in ratios) + f"; median {out['speedup']:.2f}; "
        f"summary.json {'identical' if same else 'DIFFERENT'}")
    say("  the machine's ceiling per turn (serial over side by side): " + ", ".join(f"{r:.2f}" for r in ceiling)
        + f"; median {out['ceiling']:.2f}")
    return out


if __name__ == "__main__":
    if "--command" in sys.argv[1:]:
        command()
    else:
        main()
