"""The exported controller against MuJoCo in one C program: its time per control period, with baselines in the same run.

Issue "Tracking on the real-time computer": the MuJoCo loop in C (``export-c --mujoco``, no Python in the loop)
reports the time per control period of the controller and of MuJoCo. medical-7dof, its default design exported at
3 kHz with the feed-forward, frictionless plant (the MJCF of ``to_mjcf``, RK4 at the period), ideal sensors,
``point_to_point`` for ``duration`` seconds:

* **C, regulator**: ``fj_set_reference`` + ``fj_motor_command`` per period (sensors read from MuJoCo's state);
* **C, tracking**: ``fj_feedforward_step`` + ``fj_motor_command`` on the smooth move;
* ``mj_step`` per period (measured inside the same program);
* baselines timed in the same run: the same MuJoCo model stepped with flexjoint's Python controller from a Python
  loop (``bench_mujoco.mujoco_closed_loop``, whole period), and ``fj.simulate`` (compiled loop, whole run / periods);
* the largest link difference of the C loop from ``simulate --integration exact`` [rad].

Run: python bench/bench_mujoco_c.py
"""

from __future__ import annotations

import importlib.util
import tempfile
import time
from pathlib import Path
from types import ModuleType

import mujoco
import numpy as np

import flexjoint as fj
from flexjoint.export import export_c
from flexjoint.export.mujoco_loop import build_mujoco_loop, run_mujoco_loop, write_mujoco_loop
from flexjoint.model import to_mjcf
from flexjoint.model.sensors import Sensors

RATE_HZ = 3000.0


def _sibling(name: str) -> ModuleType:
    """``bench/<name>.py`` (the Python-loop baseline lives there)."""
    path = Path(__file__).with_name(f"{name}.py")
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def main(duration: float = 2.0, quiet: bool = False) -> dict[str, float]:
    """Measure and print; return the figures (microseconds per control period, ratios, differences)."""
    say = (lambda *a: None) if quiet else print
    robot = fj.load_model("medical-7dof")
    gains = fj.design(robot).gains
    regulator = fj.make_scenario("point_to_point", robot, duration=duration)
    smooth = fj.make_scenario("point_to_point", robot, duration=duration, smooth=True)
    t = np.arange(round(duration * RATE_HZ) + 1) / RATE_HZ
    D = smooth.reference.derivatives(t)
    out: dict[str, float] = {}
    with tempfile.TemporaryDirectory() as tmp:
        export_c(robot, gains, tmp, rate_hz=RATE_HZ, feedforward=True)
        _, model = write_mujoco_loop(robot, tmp, RATE_HZ, friction=False)
        exe = build_mujoco_loop(Path(tmp))
        runs = {}
        for key, table, sc, ff in (("regulator", regulator.q_d(t), regulator, False),
                                   ("tracking", np.hstack([D[k] for k in range(4)]), smooth, True)):  # fmt: skip
            best = min((run_mujoco_loop(exe, robot, table, model=model, observer=False, friction_feedforward=False)
                        for _ in range(3)), key=lambda r: r.controller_us + r.mujoco_us)  # fmt: skip
            runs[key] = best
            exact = fj.simulate(robot, gains, sc, friction=False, sensors=Sensors.ideal(), integration="exact",
                                feedforward=ff)  # fmt: skip
            out[f"c_{key}_controller_us"] = best.controller_us
            out[f"c_{key}_mujoco_us"] = best.mujoco_us
            out[f"c_{key}_max_q_difference_rad"] = float(np.abs(best.q - exact.q).max())
    # baselines in the same run: MuJoCo stepped from a Python loop with the Python controller; fj.simulate
    mj_model = mujoco.MjModel.from_xml_string(to_mjcf(robot, timestep=1.0 / RATE_HZ, friction=False))
    python_loop = _sibling("bench_mujoco").mujoco_closed_loop
    seconds = min(python_loop(robot, gains, regulator, mj_model, observer=False)[1] for _ in range(2))
    periods = t.size
    out["python_loop_period_us"] = 1e6 * seconds / periods
    fj.simulate(robot, gains, fj.make_scenario("point_to_point", robot, duration=0.01), friction=False)  # warm
    best = np.inf
    for _ in range(2):
        t0 = time.perf_counter()
        fj.simulate(robot, gains, regulator, friction=False, sensors=Sensors.ideal())
        best = min(best, time.perf_counter() - t0)
    out["flexjoint_simulate_period_us"] = 1e6 * best / periods
    c_period = out["c_regulator_controller_us"] + out["c_regulator_mujoco_us"]
    out["python_loop_over_c"] = out["python_loop_period_us"] / c_period
    out["simulate_over_c"] = out["flexjoint_simulate_period_us"] / c_period
    say(f"medical-7dof, {duration:g} s point_to_point at {RATE_HZ:g} Hz, MuJoCo {runs['regulator'].mujoco_version} "
        f"(RK4 at the period, no friction), per control period [us], best of 3")  # fmt: skip
    for key in ("regulator", "tracking"):
        say(f"  C loop, {key:<9}: controller {out[f'c_{key}_controller_us']:7.3f}  mj_step "
            f"{out[f'c_{key}_mujoco_us']:7.2f}   vs simulate --integration exact: "
            f"{out[f'c_{key}_max_q_difference_rad']:.1e} rad")  # fmt: skip
    say(f"  baseline, MuJoCo from a Python loop with the Python controller: {out['python_loop_period_us']:7.2f} "
        f"({out['python_loop_over_c']:.1f} x the C loop's period)")
    say(f"  baseline, fj.simulate (compiled loop, whole run / periods):    {out['flexjoint_simulate_period_us']:7.2f} "
        f"({out['simulate_over_c']:.2f} x)")
    return out


if __name__ == "__main__":
    main()
