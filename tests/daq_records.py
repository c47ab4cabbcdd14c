"""Records of the test-bed as a data-acquisition system would write them, from a simulator of their own.

:func:`simulate_testbed` integrates the test-bed's plant (eq. 4-6 with a smooth Coulomb friction, ``f_c
tanh(v / 2 mrad/s)``, indistinguishable from the sign above the fit's 10 mrad/s) by classical Runge-Kutta,
written here in plain Python with no code of flexjoint's simulator, at the record's own sample times (the
current held from each sample to the next, as a drive holds its command), with the test-bed's encoder
quanta and torque-sensor noise. :func:`write_daq` writes it as a DAQ would: its own column names in another
order, time in ms, positions in degrees, current in mA, ``;`` with decimal commas, a byte-order mark,
comment lines and a unit row.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from flexjoint.identification import multisine
from flexjoint.model import FlexibleJointRobot

#: The DAQ's names of the format's signals, in the order it writes them.
DAQ_NAMES = {"tau_2": "JointTorque_2", "t": "Time", "current_1": "I_Motor1", "q_1": "Link1_Pos",
             "theta_m_2": "Motor2_Pos", "current_2": "I_Motor2", "tau_1": "JointTorque_1",
             "theta_m_1": "Motor1_Pos", "q_2": "Link2_Pos"}  # fmt: skip
#: Their units as the DAQ writes them.
DAQ_UNITS = {"t": "ms", "current": "mA", "theta_m": "deg", "q": "deg", "tau": "N m"}
#: Smoothing velocity of the Coulomb friction [rad/s].
EPS = 2e-3


def simulate_testbed(robot: FlexibleJointRobot, t: np.ndarray, current: np.ndarray, seed: int = 0,
                     substeps: int = 4) -> dict[str, np.ndarray]:  # fmt: skip
    """The test-bed's record at the sample times ``t`` [s] under ``current`` [A] (held from each sample to the
    next): ``t``, ``current``, ``theta_m``, ``tau``, ``q`` in SI units."""
    (T11, T12), (T21, T22) = robot.T
    (K11, K12), (_, K22) = robot.K
    (D11, D12), (_, D22) = robot.D
    Mq, a = robot.rigid_body.constant_dynamics()  # type: ignore[misc]
    (M11, M12), (_, M22) = Mq
    det = M11 * M22 - M12 * M12
    Jm = robot.motors.inertia
    kt = robot.motors.torque_constant
    fc, fv = robot.friction.coulomb, robot.friction.viscous

    def rhs(x: list[float], u1: float, u2: float) -> list[float]:
        th1, th2, w1, w2, q1, q2, v1, v2 = x
        d1, d2 = T11 * th1 + T12 * th2 - q1, T21 * th1 + T22 * th2 - q2
        e1, e2 = T11 * w1 + T12 * w2 - v1, T21 * w1 + T22 * w2 - v2
        s1 = K11 * d1 + K12 * d2 + D11 * e1 + D12 * e2
        s2 = K12 * d1 + K22 * d2 + D12 * e1 + D22 * e2
        m1 = T11 * s1 + T21 * s2  # T^T tau
        m2 = T12 * s1 + T22 * s2
        a1 = (u1 - m1 - fc[0] * math.tanh(w1 / EPS) - fv[0] * w1) / Jm[0]
        a2 = (u2 - m2 - fc[1] * math.tanh(w2 / EPS) - fv[1] * w2) / Jm[1]
        r1, r2 = s1 - a[0] * math.sin(q1), s2 - a[1] * math.sin(q2)
        b1, b2 = (M22 * r1 - M12 * r2) / det, (M11 * r2 - M12 * r1) / det
        return [w1, w2, a1, a2, v1, v2, b1, b2]

    N = t.shape[0]
    X = np.zeros((N, 8))
    x = [0.0] * 8
    u = current * kt[None, :]
    for i in range(N):
        X[i] = x
        if i == N - 1:
            break
        h = (t[i + 1] - t[i]) / substeps
        u1, u2 = float(u[i, 0]), float(u[i, 1])
        for _ in range(substeps):
            k1 = rhs(x, u1, u2)
            k2 = rhs([xi + 0.5 * h * ki for xi, ki in zip(x, k1, strict=True)], u1, u2)
            k3 = rhs([xi + 0.5 * h * ki for xi, ki in zip(x, k2, strict=True)], u1, u2)
            k4 = rhs([xi + h * ki for xi, ki in zip(x, k3, strict=True)], u1, u2)
            x = [xi + h / 6.0 * (p + 2 * q + 2 * r + s) for xi, p, q, r, s in zip(x, k1, k2, k3, k4, strict=True)]
    theta_m, q = X[:, :2], X[:, 4:6]
    tau = (theta_m @ robot.T.T - q) @ robot.K.T  # the sensor reads the spring (eq. 6), the damper acts beside it
    rng = np.random.default_rng(seed)
    sens = robot.sensors
    res_m, res_q = sens.encoder_resolution, sens.link_encoder_resolution
    return {"t": t, "current": current, "theta_m": np.round(theta_m / res_m) * res_m,
            "tau": tau + rng.normal(0.0, sens.torque_noise, tau.shape), "q": np.round(q / res_q) * res_q}


def bench_record(robot: FlexibleJointRobot, duration: float, jitter: float, seed: int) -> dict[str, np.ndarray]:
    """The default multisine for ``duration`` [s] at 2 kHz, sampled with a uniform jitter of ``+-jitter`` of a
    step (the instants at which the drive took each command and the sensors were read)."""
    t0, current = multisine(robot, duration=duration, rate_hz=2000.0, seed=seed)
    t = t0 + np.random.default_rng(seed + 100).uniform(-jitter, jitter, t0.size) / 2000.0
    t[0] = 0.0
    return simulate_testbed(robot, t, current, seed=seed)


def daq_table(rec: dict[str, np.ndarray], gap: tuple[int, int] | None = None) -> dict[str, np.ndarray]:
    """The record's columns in the DAQ's names and units (:data:`DAQ_NAMES`, :data:`DAQ_UNITS`), with the rows
    ``gap`` ``[start, stop)`` lost (NaN in every column but the time)."""
    out: dict[str, np.ndarray] = {}
    for sig, name in DAQ_NAMES.items():
        if sig == "t":
            v = rec["t"] * 1e3
        else:
            prefix, k = sig.rsplit("_", 1)
            v = rec[prefix][:, int(k) - 1].copy()
            v = v * 1e3 if prefix == "current" else np.degrees(v) if prefix in ("theta_m", "q") else v
            if gap is not None:
                v[gap[0] : gap[1]] = np.nan
        out[name] = v
    return out


def write_daq(path: Path, table: dict[str, np.ndarray]) -> Path:
    """The DAQ file: a byte-order mark, two comment lines, ``;``-separated header and unit row, decimal commas."""
    units = {name: DAQ_UNITS[sig.rsplit("_", 1)[0] if sig != "t" else "t"] for sig, name in DAQ_NAMES.items()}
    names = list(table)
    lines = ["# DAQ export, test-bed joints 4-5", "# sampled by the acquisition card's own clock", ";".join(names),
             ";".join(f"[{units[c]}]" for c in names)]  # fmt: skip
    cols = [np.char.replace(np.char.mod("%.10g", table[c]), ".", ",") for c in names]
    for c, name in zip(cols, names, strict=True):
        c[np.isnan(table[name])] = ""
    lines += [";".join(row) for row in zip(*cols, strict=True)]
    path.write_bytes(b"\xef\xbb\xbf" + ("\r\n".join(lines) + "\r\n").encode("utf-8"))
    return path


def daq_map(units: dict[str, str] | None = None) -> dict[str, object]:
    """The column map of the DAQ file (its content); ``units`` overrides a signal kind's unit (a wrong map)."""
    u = {**DAQ_UNITS, **(units or {})}
    signals = {sig: {"column": name, "unit": u[sig.rsplit("_", 1)[0]]} for sig, name in DAQ_NAMES.items() if sig != "t"}
    return {"time": {"column": "Time", "unit": u["t"]}, "signals": signals}
