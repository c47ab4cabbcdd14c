"""Benchmark of the closed-loop simulation: prints figures, asserts nothing about time.

The case: the coupled joint 4-5 test-bed, trajectory scenario, friction on (eq. 14 with
stiction), controller at 3 kHz with the default sensors (encoder quantisation, torque
noise, filtered derivatives), friction observer on, 2 RK4 substeps per period (the
defaults), for the SISO and the MIMO gains.

Figures:

1. the real-time factor RTF = simulated seconds per wall-clock second of ``simulate``,
   best of ``repeats`` runs after a warm-up call; target RTF >= 200;
2. the time split of that best run: the compiled loop
   (``flexjoint.simulation.kernel.run_loop``, timed by wrapping it for the duration of
   the measurement: ``simulate`` looks it up at each call) versus the Python set-up
   around it (scenario sampling, controller precomputation, result assembly);
3. the kernel cost model from runs with 1 and 2 substeps: a fixed cost per control
   period (sensors, control law, observer, recording) plus a cost per RK4 substep
   (four plant derivatives and the stick/slip logic);
4. the first call in this process (numba loads the cached machine code, or compiles
   when there is no cache) and a cold compile of the loop (a fresh dispatcher of the same
   Python function without cache: what a first run after installing costs).

Run: ``python bench/bench_simulate.py [duration_s] [repeats]``.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from flexjoint import load_model
from flexjoint.design.state_feedback import design_mimo, design_siso
from flexjoint.simulation import kernel, simulate, trajectory

TARGET_RTF = 200.0
RATE_HZ = 3000.0


class _KernelTimer:
    """Wraps ``kernel.run_loop`` while active: records the wall time and the arguments of each call."""

    def __init__(self) -> None:
        self.times: list[float] = []
        self.last_args: tuple[Any, ...] = ()
        self._orig: Callable[..., int] = kernel.run_loop

    def __enter__(self) -> _KernelTimer:
        orig = self._orig

        def timed(*args: Any) -> int:
            self.last_args = args
            t0 = time.perf_counter()
            out = orig(*args)
            self.times.append(time.perf_counter() - t0)
            return int(out)

        kernel.run_loop = timed
        return self

    def __exit__(self, *exc: object) -> None:
        kernel.run_loop = self._orig


def _best(run: Callable[[], object], repeats: int) -> tuple[float, float]:
    """Best wall time of ``run`` [s] and the kernel time of that run [s]."""
    best, best_kernel = float("inf"), float("nan")
    with _KernelTimer() as timer:
        for _ in range(repeats):
            timer.times.clear()
            t0 = time.perf_counter()
            run()
            wall = time.perf_counter() - t0
            if not timer.times:
                raise RuntimeError("simulate no longer looks up kernel.run_loop at call time: nothing to time")
            if wall < best:
                best, best_kernel = wall, sum(timer.times)
    return best, best_kernel


def cold_compile_s(args: tuple[Any, ...]) -> float:
    """Compile the loop afresh (no cache) and run it once with ``args``; wall time [s]."""
    import numba

    fresh = numba.njit(cache=False)(kernel.run_loop.py_func)
    copies = tuple(a.copy() if isinstance(a, np.ndarray) else a for a in args)
    t0 = time.perf_counter()
    fresh(*copies)
    return time.perf_counter() - t0


def main(duration: float = 2.0, repeats: int = 5, cold_compile: bool = True) -> dict[str, float]:
    """Measure and print; returns the figures (RTF [-], times [s], per-step costs [us])."""
    robot = load_model("testbed-45")
    gains = {"SISO": design_siso(robot), "MIMO": design_mimo(robot)}
    sc = trajectory(robot, duration=duration)
    steps = int(np.floor(duration * RATE_HZ + 1e-9)) + 1

    def run(g: Any, substeps: int = 2) -> Callable[[], object]:
        return lambda: simulate(robot, g, sc, rate_hz=RATE_HZ, substeps=substeps, compensation="observer")

    t0 = time.perf_counter()
    with _KernelTimer() as timer:
        simulate(robot, gains["MIMO"], trajectory(robot, duration=0.01), rate_hz=RATE_HZ, compensation="observer")
    first_call = time.perf_counter() - t0
    args = timer.last_args

    figures: dict[str, float] = {"first_call_s": first_call}
    for label, g in gains.items():
        run(g)()  # warm-up
        wall, kern = _best(run(g), repeats)
        key = label.lower()
        figures[f"rtf_{key}"] = duration / wall
        figures[f"wall_{key}_s"] = wall
        figures[f"kernel_{key}_s"] = kern
        figures[f"python_{key}_s"] = wall - kern
    _, k1 = _best(run(gains["MIMO"], substeps=1), repeats)
    k2 = figures["kernel_mimo_s"]
    figures["kernel_per_step_us"] = 1e6 * k2 / steps
    figures["kernel_per_substep_us"] = 1e6 * (k2 - k1) / steps
    figures["kernel_per_period_us"] = 1e6 * (2 * k1 - k2) / steps
    if cold_compile:
        figures["cold_compile_s"] = cold_compile_s(args)

    print("flexjoint simulate benchmark: testbed-45, trajectory, friction + observer, default sensors")
    print(
        f"  {duration:g} s simulated at {RATE_HZ:.0f} Hz ({steps} control periods, 2 RK4 substeps), best of {repeats}"
    )
    for label in gains:
        key = label.lower()
        rtf, wall = figures[f"rtf_{key}"], figures[f"wall_{key}_s"]
        kern, py = figures[f"kernel_{key}_s"], figures[f"python_{key}_s"]
        verdict = "met" if rtf >= TARGET_RTF else "NOT met"
        print(f"  {label}: real-time factor {rtf:7.1f}   target >= {TARGET_RTF:g}: {verdict}")
        print(
            f"        wall {1e3 * wall:8.2f} ms = kernel {1e3 * kern:8.2f} ms ({100 * kern / wall:4.1f} %)"
            f" + Python set-up {1e3 * py:6.2f} ms"
        )
    print(
        f"  kernel cost: {figures['kernel_per_step_us']:.3f} us per control period = "
        f"{figures['kernel_per_period_us']:.3f} us fixed (sensors, control law, observer, record) + "
        f"2 x {figures['kernel_per_substep_us']:.3f} us per RK4 substep (4 plant derivatives, stick/slip)"
    )
    print(f"  first call in this process (cached machine code, or compile): {first_call:6.2f} s")
    if cold_compile:
        print(f"  cold compile of the loop (numba, no cache):                  {figures['cold_compile_s']:6.2f} s")
    return figures


if __name__ == "__main__":  # pragma: no cover
    main(
        float(sys.argv[1]) if len(sys.argv) > 1 else 2.0,
        int(sys.argv[2]) if len(sys.argv) > 2 else 5,
    )
