"""The compiled kernel's inputs: one named layout, packed in one place, read back the same.

:func:`flexjoint.simulation.kernel.pack` is the only writer of the layout and
:func:`~flexjoint.simulation.kernel.unpack` / :func:`~flexjoint.simulation.kernel.records`
read it; the compiled loop uses the same named slots. These tests check that every
input comes back where it was put, that no two slots overlap, and that the compiled
loop reads the slots the packer wrote (one period against the model equations).
"""

from __future__ import annotations

import inspect
import os
import re
import subprocess
import sys
from typing import Any

import numpy as np
import pytest

import flexjoint as fj
from flexjoint.simulation import kernel, layout
from scripts import ROOT


def random_inputs(n: int, N: int, seed: int) -> dict[str, Any]:
    rng = np.random.default_rng(seed)

    def mat(cols: int = 1) -> np.ndarray:
        return rng.normal(size=(n, cols * n))

    def vec() -> np.ndarray:
        return rng.uniform(0.5, 2.0, n)

    return {
        "T": mat(), "K": mat(), "D": mat(), "M_inv": mat(), "gravity_amplitude": vec(), "motor_inertia": vec(),
        "coulomb": vec(), "viscous": vec(), "load": vec(), "torque_limit": vec(), "gain": mat(4),
        "joint_torque_model": mat(2), "u0": rng.normal(size=(N, n)), "tau_ext": rng.normal(size=(N, n)),
        "torque_noise": rng.normal(size=(N, n)), "dt": 1.0 / 3000.0, "substeps": 3, "stick_velocity": 1e-3,
        "friction": True, "encoder_resolution": 3e-6 * vec(), "derivative_filter_coefficient": 0.87,
        "ideal_derivatives": False, "observer_bandwidth": 125.0, "rigid_body_per_period": True,
    }  # fmt: skip


@pytest.mark.parametrize(("n", "N", "seed"), [(1, 5, 0), (2, 7, 1), (7, 3, 2)])
def test_pack_then_unpack_gives_every_input_back(n: int, N: int, seed: int) -> None:
    given = random_inputs(n, N, seed)
    data = kernel.pack(**given)
    back = kernel.unpack(data)
    for name, value in given.items():
        if isinstance(value, np.ndarray):
            np.testing.assert_array_equal(back[name], value, err_msg=name)
        else:
            assert back[name] == value and type(back[name]) is type(value), name
    np.testing.assert_array_equal(back["motor_inertia_inv"], 1.0 / given["motor_inertia"])
    # the rigid body's per-period slots start empty
    assert not np.any(back["G_q"]) and not np.any(back["bias"]) and not np.any(back["q_ref"])
    assert data.REC.shape == (kernel.REC_END, N, n) and not np.any(data.REC)
    recs = kernel.records(data)
    assert set(recs) == set(kernel.RECORDS) and all(r.shape == (N, n) for r in recs.values())


def test_the_slots_tile_the_arrays_without_overlap() -> None:
    n = 3
    cols = [c for first, width in kernel.BLOCKS.values() for c in range(n * first, n * (first + width))]
    cols += [n * kernel.BLOCK_END + v for v in kernel.VECTORS.values()]
    cols += [n * kernel.BLOCK_END + first + b for first in (layout.VEC_SPAN_LO, layout.VEC_SPAN_HI)
             for b in range(kernel.BLOCK_END)]  # fmt: skip
    assert sorted(cols) == list(range(n * kernel.BLOCK_END + kernel.VECTOR_END))
    tables = ((kernel.SETTINGS, kernel.CF_END), (kernel.SERIES, kernel.IN_END), (kernel.RECORDS, kernel.REC_END))
    for table, end in tables:
        assert sorted(table.values()) == list(range(end))
    # the signals of a simulation are the records, named alike (plus what simulate derives from them)
    assert set(kernel.RECORDS) <= set(fj.simulation.SIGNALS)


def test_the_compiled_loop_reads_the_packed_slots() -> None:
    """One control period with ideal sensors, no friction and one RK4 substep, against the equations
    written out here with the same inputs: the command (gain, u0, saturation) and the plant step."""
    tb = fj.load_model("testbed-45")
    n, dt = tb.n, 1.0 / 3000.0
    M, a = tb.rigid_body.constant_dynamics()  # type: ignore[misc]
    rng = np.random.default_rng(7)
    gain = rng.normal(size=(n, 4 * n)) * 10.0
    u0, ext = rng.normal(size=(1, n)), rng.normal(size=(1, n))
    limit = np.array([0.5, 50.0])
    x0 = np.concatenate([rng.normal(size=n) * 1e-2, rng.normal(size=n), rng.normal(size=n) * 1e-2, rng.normal(size=n)])
    data = kernel.pack(
        T=tb.T, K=tb.K, D=tb.D, M_inv=np.linalg.inv(M), gravity_amplitude=a, motor_inertia=tb.motors.inertia,
        coulomb=np.zeros(n), viscous=np.zeros(n), load=np.zeros(n), torque_limit=limit, gain=gain,
        joint_torque_model=np.zeros((n, 2 * n)), u0=u0, tau_ext=ext, torque_noise=np.zeros((1, n)), dt=dt,
        substeps=1, stick_velocity=1e-3, friction=False, encoder_resolution=0.0, derivative_filter_coefficient=1.0,
        ideal_derivatives=True, observer_bandwidth=0.0, rigid_body_per_period=False,
    )  # fmt: skip
    x = x0.copy()
    assert kernel.run(x, 0, 1, (np.eye(n), np.zeros(n), np.zeros((n, n))), data) == 1

    T, K, D, Jm = tb.T, tb.K, tb.D, tb.motors.inertia
    th, dth, q, dq = np.split(x0, 4)
    tau, dtau = K @ (T @ th - q), K @ (T @ dth - dq)
    u = np.clip(gain @ np.concatenate([th, dth, tau, dtau]) + u0[0], -limit, limit)
    assert abs(u[0]) == 0.5  # the saturation is exercised

    def f(s: np.ndarray) -> np.ndarray:
        th, dth, q, dq = np.split(s, 4)
        tau_e = K @ (T @ th - q) + D @ (T @ dth - dq)
        return np.concatenate([dth, (u - T.T @ tau_e) / Jm, dq, np.linalg.solve(M, tau_e - a * np.sin(q) + ext[0])])

    k1 = f(x0)
    k2 = f(x0 + 0.5 * dt * k1)
    k3 = f(x0 + 0.5 * dt * k2)
    k4 = f(x0 + dt * k3)
    want = x0 + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    np.testing.assert_allclose(x, want, rtol=1e-12, atol=1e-12)
    rec = kernel.records(data)
    np.testing.assert_array_equal(rec["u_m"][0], u)
    np.testing.assert_array_equal(np.concatenate([rec[s][0] for s in ("theta_m", "dtheta_m", "q", "dq")]), x0)
    np.testing.assert_allclose(rec["tau_measured"][0], tau, rtol=1e-14)
    np.testing.assert_allclose(rec["dtau_estimated"][0], dtau, rtol=1e-14)


def _sparse_inputs(n: int, N: int, seed: int) -> tuple[dict[str, Any], np.ndarray]:
    """:func:`random_inputs` with block-diagonal matrices (groups of 1 to 3 joints, ``T`` coupling inside them, a
    zero row of ``D``), a rigid body held in ``P``, friction and the observer on: every span of the loop is used."""
    rng = np.random.default_rng(seed)
    given = random_inputs(n, N, seed)
    sizes: list[int] = []
    while sum(sizes) < n:
        sizes.append(min(int(rng.integers(1, 4)), n - sum(sizes)))
    mask = np.zeros((n, n), dtype=bool)
    first = 0
    for size in sizes:
        mask[first : first + size, first : first + size] = True
        first += size
    for name in ("T", "K", "D", "M_inv"):
        given[name] = np.where(mask, given[name], 0.0) + (2.0 * np.eye(n) if name in ("K", "M_inv") else 0.0)
    given["D"][0] = 0.0
    given["gain"] = np.where(np.tile(mask, 4), given["gain"], 0.0)
    given["joint_torque_model"] = np.where(np.tile(mask, 2), given["joint_torque_model"], 0.0)
    given["rigid_body_per_period"] = False
    return given, mask


@pytest.mark.parametrize(("n", "seed"), [(1, 3), (5, 4), (9, 5)])
def test_the_loop_sums_each_row_over_its_span_with_the_same_result(n: int, seed: int) -> None:
    """The spans cover every nonzero of their rows, and a run over them is bit for bit the run over whole rows."""
    given, mask = _sparse_inputs(n, 40, seed)
    data = kernel.pack(**given)
    P, v0 = data.P, n * kernel.BLOCK_END
    for b in range(kernel.BLOCK_END):
        lo = P[:, v0 + layout.VEC_SPAN_LO + b].astype(int)
        hi = P[:, v0 + layout.VEC_SPAN_HI + b].astype(int)
        for i in range(n):
            row = P[i, n * b : n * (b + 1)]
            assert not np.any(row[: lo[i]]) and not np.any(row[hi[i] :]), (b, i)  # every nonzero inside
            group = np.flatnonzero(mask[i])
            assert hi[i] == 0 or (lo[i] >= group[0] and hi[i] <= group[-1] + 1), (b, i)  # inside the joint's group
    assert P[0, v0 + layout.VEC_SPAN_HI + kernel.BLOCKS["D"][0]] == 0.0  # an empty row spans nothing
    whole = kernel.pack(**given)
    whole.P[:, v0 + layout.VEC_SPAN_LO : v0 + layout.VEC_SPAN_HI] = 0.0
    whole.P[:, v0 + layout.VEC_SPAN_HI : v0 + layout.VEC_SPAN_HI + kernel.BLOCK_END] = n
    x0 = np.random.default_rng(seed).normal(size=4 * n) * 1e-2
    rigid_body = (np.eye(n), np.zeros(n), np.zeros((n, n)))
    x_span, x_whole = x0.copy(), x0.copy()
    assert kernel.run(x_span, 0, 40, rigid_body, data) == kernel.run(x_whole, 0, 40, rigid_body, whole) == 40
    assert x_span.tobytes() == x_whole.tobytes()
    assert data.REC.tobytes() == whole.REC.tobytes()


def test_a_rigid_body_written_per_period_spans_whole_rows() -> None:
    """``M_inv`` and ``G_q`` are written by the loop when the rigid body comes per period: their spans are whole."""
    n = 4
    data = kernel.pack(**(random_inputs(n, 3, 0) | {"M_inv": np.eye(n), "rigid_body_per_period": True}))
    v0 = n * kernel.BLOCK_END
    for name in ("M_inv", "G_q"):
        b = kernel.BLOCKS[name][0]
        assert np.all(data.P[:, v0 + layout.VEC_SPAN_LO + b] == 0.0)
        assert np.all(data.P[:, v0 + layout.VEC_SPAN_HI + b] == n)


def test_the_kernel_exports_the_layout_it_was_written_for(monkeypatch: pytest.MonkeyPatch) -> None:
    """The layout lives in its own module; the kernel exports its names and records its fingerprint (numba's
    cache is keyed to kernel.py alone, so a changed slot must come with a change of kernel.py)."""
    for name in layout.__all__:
        assert getattr(kernel, name) is getattr(layout, name), name
    assert set(layout.__all__) | {"LAYOUT_FINGERPRINT", "PLANT_FINGERPRINT", "fast_entry", "run", "run_loop"} == set(
        kernel.__all__
    )
    assert kernel.LAYOUT_FINGERPRINT == layout.fingerprint()
    # the plant's compiled helpers are linked into run_loop's cached code, whose cache is keyed to kernel.py: the
    # kernel names the plant's source it was compiled with
    from flexjoint.simulation import plant

    assert kernel.PLANT_FINGERPRINT == plant.fingerprint()
    for slot in ("BLK_GAIN", "CF_DT", "REC_Q", "_W_STUCK", "_S_R"):
        with monkeypatch.context() as m:
            m.setattr(layout, slot, getattr(layout, slot) + 1)
            assert layout.fingerprint() != kernel.LAYOUT_FINGERPRINT, slot


@pytest.mark.slow
def test_each_compiled_helper_of_the_period_is_compiled_once(tmp_path: Any) -> None:
    """The flags of a period reach the plant's helpers as runtime values: numba compiles each helper once, not
    once per literal argument (six versions of the period's integration took minutes to compile). In a fresh
    process with an empty cache, where numba compiles rather than loads."""
    code = (
        "import flexjoint as fj\n"
        "from flexjoint.simulation import plant, step\n"
        "r = fj.load_model('testbed-45')\n"
        "fj.simulate(r, fj.design_mimo(r), step(r, duration=0.01))\n"
        "names = ('_advance', '_start_step', '_derivative', '_drive_and_breakaway', '_deflection', '_any_sine')\n"
        "print(' '.join(f'{k}={len(getattr(plant, k).signatures)}' for k in names))\n"
    )
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    counts = dict(item.split("=") for item in done.stdout.split())
    # _derivative: once with the joint torques given (a step's first stage), once computing them
    assert counts == {"_advance": "1", "_start_step": "1", "_derivative": "2", "_drive_and_breakaway": "1",
                      "_deflection": "1", "_any_sine": "1"}, counts  # fmt: skip


def test_the_architecture_doc_counts_run_loops_arguments() -> None:
    text = (ROOT / "docs" / "architecture.md").read_text(encoding="utf-8")
    said = re.search(r"`run_loop` takes (\d+)\s+arguments", text)
    assert said is not None
    assert int(said.group(1)) == len(inspect.signature(kernel.run_loop.py_func).parameters) == 17
    for name in ("CF", "IN", "REC"):  # the shapes the table gives
        end = {"CF": kernel.CF_END, "IN": kernel.IN_END, "REC": kernel.REC_END}[name]
        assert re.search(rf"\| `{name}` \| `\({end}[,)]", text), name
