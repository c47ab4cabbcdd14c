"""The exported C controller's speed, against the Python controller, in the same run.

Issue "The controller on the robot": for medical-7dof, ``fj_motor_command`` at most
0.3 us and ``fj_set_reference`` (gravity included) at most 2 us per call on this
machine, with the ratio to the Python controller.

For each model (``testbed-45``, ``medical-7dof``; MIMO gains of ``design_mimo``) the
controller is exported (:func:`flexjoint.export.export_c`) and compiled with the flags
of the real-time build (``cc -std=c99 -O2 -Wall -Wextra -Werror -pedantic``) together
with a C timing loop. The loop calls each function ``calls`` times, each call on inputs
that change (a precomputed table of 64 input sets, walked round-robin; the outputs summed
into a checksum so that nothing is optimised away), timed with ``clock_gettime``
(``CLOCK_MONOTONIC``), the best of ``repeats`` runs. The Python figures are
:class:`~flexjoint.runtime.StateFeedbackController` on the same kind of inputs:
``motor_command`` followed by ``np.clip`` at the torque limits (what ``fj_motor_command``
does), and ``set_reference`` (Pinocchio's gravity for the arm), timed with
:func:`time.perf_counter` over the same number of calls, best of ``repeats``.

Run: python bench/bench_export_c.py
"""

from __future__ import annotations

import subprocess
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

import flexjoint as fj
from flexjoint.export import export_c
from flexjoint.export.compiled import CFLAGS, compiler
from flexjoint.runtime import StateFeedbackController

MODELS = ("testbed-45", "medical-7dof")
TABLE = 64  # input sets walked round-robin

HARNESS = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "fj_controller.h"

#define TABLE %(table)d
static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

int main(int argc, char **argv)
{
    static double y[TABLE][4][FJ_N], q[TABLE][FJ_N];
    long calls = atol(argv[1]);
    int repeats = atoi(argv[2]);
    fj_controller c;
    double u[FJ_N], sum = 0.0, best_cmd = 1e30, best_ref = 1e30;
    long k;
    int i, b, r;
    (void)argc;
    for (k = 0; k < TABLE; ++k) {
        for (i = 0; i < FJ_N; ++i) {
            q[k][i] = 0.3 * ((double)((k * 7 + i * 13) %% 17) / 17.0 - 0.5);
            for (b = 0; b < 4; ++b) {
                y[k][b][i] = 1e-3 * ((double)((k * 5 + i * 3 + b * 11) %% 19) / 19.0 - 0.5);
            }
        }
    }
    fj_init(&c);
    for (r = 0; r < repeats; ++r) {
        double t0 = now(), t1;
        for (k = 0; k < calls; ++k) {
            const long j = k %% TABLE;
            fj_motor_command(&c, y[j][0], y[j][1], y[j][2], y[j][3], u);
            sum += u[k %% FJ_N];
        }
        t1 = now();
        if (t1 - t0 < best_cmd) best_cmd = t1 - t0;
        t0 = now();
        for (k = 0; k < calls; ++k) {
            fj_set_reference(&c, q[k %% TABLE]);
            sum += c.u0[k %% FJ_N];
        }
        t1 = now();
        if (t1 - t0 < best_ref) best_ref = t1 - t0;
    }
    printf("%%.17g %%.17g %%.17g\n", best_cmd / (double)calls, best_ref / (double)calls, sum);
    return 0;
}
"""


def time_c(directory: Path, calls: int, repeats: int) -> tuple[float, float]:
    """Seconds per call of ``fj_motor_command`` and ``fj_set_reference``, from the compiled C loop."""
    cc = compiler()
    if cc is None:
        raise RuntimeError("no C compiler on the path (set CC)")
    src = directory / "bench_harness.c"
    src.write_text(HARNESS % {"table": TABLE}, encoding="utf-8")
    exe = directory / "bench_harness"
    subprocess.run([cc, *CFLAGS, f"-I{directory}", str(src), str(directory / "fj_controller.c"), "-o", str(exe),
                    "-lm"], check=True)  # fmt: skip
    out = subprocess.run([str(exe), str(calls), str(repeats)], check=True, capture_output=True, text=True)
    cmd, ref, _ = (float(v) for v in out.stdout.split())
    return cmd, ref


def time_python(robot: Any, gains: Any, calls: int, repeats: int) -> tuple[float, float]:
    """Seconds per call of the Python controller's ``motor_command`` + clip and ``set_reference``."""
    ctrl = StateFeedbackController(robot, gains)
    n = robot.n
    rng = np.random.default_rng(0)
    ys = rng.uniform(-1e-3, 1e-3, (TABLE, 4, n))
    qs = robot.operating_point + rng.uniform(-0.15, 0.15, (TABLE, n))
    limit = robot.motors.torque_limit if robot.motors.torque_limit is not None else np.full(n, np.inf)
    best_cmd = best_ref = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        for k in range(calls):
            y = ys[k % TABLE]
            np.clip(ctrl.motor_command(y[0], y[1], y[2], y[3]), -limit, limit)
        best_cmd = min(best_cmd, time.perf_counter() - t0)
        t0 = time.perf_counter()
        for k in range(calls):
            ctrl.set_reference(qs[k % TABLE])
        best_ref = min(best_ref, time.perf_counter() - t0)
    return best_cmd / calls, best_ref / calls


def main(calls: int = 1_000_000, python_calls: int = 20_000, repeats: int = 5, quiet: bool = False) -> dict[str, float]:
    """Time both for every model; return ``{<model>_<figure>: value}`` (seconds per call and ratios)."""
    out: dict[str, float] = {}
    for name in MODELS:
        robot = fj.load_model(name)
        gains = fj.design_mimo(robot)
        with tempfile.TemporaryDirectory() as tmp:
            export_c(robot, gains, tmp)
            c_cmd, c_ref = time_c(Path(tmp), calls, repeats)
        py_cmd, py_ref = time_python(robot, gains, python_calls, repeats)
        out.update({
            f"{name}_c_motor_command_us": c_cmd * 1e6, f"{name}_c_set_reference_us": c_ref * 1e6,
            f"{name}_python_motor_command_us": py_cmd * 1e6, f"{name}_python_set_reference_us": py_ref * 1e6,
            f"{name}_motor_command_ratio": py_cmd / c_cmd, f"{name}_set_reference_ratio": py_ref / c_ref,
        })  # fmt: skip
    if not quiet:
        print(f"exported C ({' '.join(CFLAGS)}) against the Python controller, per call, best of {repeats}")
        print(f"{'model':<14} {'function':<18} {'C [us]':>9} {'Python [us]':>12} {'Python / C':>11}")
        for name in MODELS:
            for fn, key in (("fj_motor_command", "motor_command"), ("fj_set_reference", "set_reference")):
                print(
                    f"{name:<14} {fn:<18} {out[f'{name}_c_{key}_us']:>9.4f} {out[f'{name}_python_{key}_us']:>12.3f} "
                    f"{out[f'{name}_{key}_ratio']:>11.0f}"
                )
        print("targets (medical-7dof): fj_motor_command <= 0.3 us, fj_set_reference <= 2 us")
    return out


if __name__ == "__main__":
    main()
