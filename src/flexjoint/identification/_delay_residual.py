"""The delay search's residual blocks and their Gauss-Newton terms, computed on the record as it came.

The delay search (:mod:`flexjoint.identification.delays`) needs, per trial set of delays ``s``
[samples], the residuals of the three linear problems (:class:`~flexjoint.identification.linear.LinearFit`,
as its ``solve(..., errors=False)`` solves them) and their derivatives in ``s``. Solved as the final fit
solves them (every column read later by FFT interpolation, then filtered, differenced, integrated), a
trial costs some ten milliseconds, and a finite-difference Jacobian six trials. :class:`DelayResidual`
gives the same residuals, with their exact derivatives (:mod:`flexjoint.identification._projection`), in
about three:

* **Shift last.** The low-pass, the derivative stencils and the motor side's averages over shifted
  windows are linear and time-invariant, so they commute with a shift: each is applied once, to the
  record as the final fit's FFT reading holds it (:func:`spectral_rows`: the low-pass and the averages
  on its spectra, away from the ends what :func:`scipy.signal.filtfilt` gives to 1e-12), and only the
  results are read ``s`` samples later (:class:`~flexjoint.identification._projection.Shifted`) at the
  samples the problems use: every ``search_step``-th filtered sample, two instants per motor window.
* **Local interpolation.** On the filtered signals, Lagrange interpolation on six samples agrees with
  the band-limited reading to 1e-7. The motor velocity is read from the encoder's samples,
  quantisation noise and all, which six samples cannot interpolate as the FFT does: it is first read
  band-limited at every quarter of a sample (:data:`UPSAMPLE`), between which they can.
* **The torques on every sample of the windows.** The load term ``|tau_m|`` is not linear, so the torques
  are read on every sample; a window's integrals of ``|tau_m|`` and of ``tau_m`` (the target, with
  the end correction of ``MotorSide.fit``) are then fixed weightings of its samples.
* **Offsets carried on.** The offsets of problem 1 enter problems 2 and 3: their derivatives are carried
  into those problems' signals.

The residuals agree with the final fit's path to some 3e-4 of their norm away from the record's ends
(``tests/test_identification_delays.py``), where the forward and backward filter's start-up and the FFT's
wrap-around differ.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import partial
from typing import TYPE_CHECKING

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from numpy.typing import NDArray

from .._checks import FloatArray
from ._projection import Block, Shifted, gram, gram_block, sample_map
from ._signals import Advance
from .elasticity import elasticity_regressor
from .link_side import damping_regressor, link_regressor
from .motor_side import averaged

if TYPE_CHECKING:
    from ..model.robot import JointGroup
    from .linear import LinearFit

__all__ = ["UPSAMPLE", "DelayResidual", "shift_weights", "spectral_rows"]

#: Points per sample of the motor velocity's band-limited reading: on a quarter of a sample, Lagrange
#: interpolation holds the encoder's quantisation noise to 1e-3 of it. (Read from the samples themselves, the motor
#: side's gradient in its motor's delay came out three times the final fit's path's, by finite differences.)
UPSAMPLE = 4
#: The signals of problems 1 and 2, each a linear map of the filtered columns read on the search rows.
SIGNALS = ("Delta", "dDelta", "tau", "sin_q", "ddq")


def shift_weights(spread: int) -> FloatArray:
    """The weights of ``motor_side.averaged`` over the ``2 spread + 1`` shifts of a window (trapezoidal rule)."""
    if spread == 0:
        return np.ones(1)
    c = np.full(2 * spread + 1, 1.0 / (2 * spread))
    c[[0, -1]] *= 0.5
    return c


def spectral_rows(rows: list[tuple[Advance, int, FloatArray, str] | None], dt: float, chunk: int = 6) -> FloatArray:
    """Signals made of the columns of band-limited readings by linear time-invariant filters, on the samples,
    by inverse FFTs of ``chunk`` rows at a time: per row, the reading, its column, the filter's response at the
    reading's frequencies and what becomes of the column's straight line (``"line"``: itself, ``"rate"``: its
    slope [per s], ``"none"``), or None (a row left for the caller); ``dt`` [s]. Shape ``(rows, N)``; the
    readings share their FFT length."""
    from scipy.fft import irfft

    given = [(r, row) for r, row in enumerate(rows) if row is not None]
    first = given[0][1][0]
    y = np.empty((len(rows), first.N))
    spectra = np.empty((min(chunk, len(given)), first.spectra.shape[1]), dtype=complex)
    for g0 in range(0, len(given), chunk):
        part = given[g0 : g0 + chunk]
        for i, (_, (adv, col, response, _)) in enumerate(part):
            np.multiply(adv.spectra[col], response, out=spectra[i])
        out = irfft(spectra[: len(part)], n=first.nfft, axis=1)
        for i, (r, _) in enumerate(part):
            y[r] = out[i, : first.N]
    for r, (adv, col, _, line) in given:
        if line == "line":
            y[r] += adv.x0[col] + adv.slope[col] * adv.i[:, 0]
        elif line == "rate":
            y[r] += adv.slope[col] / dt
    return y


def _difference(x: FloatArray, dt: float, order: int, out: FloatArray) -> None:
    """The fourth-order central first or second difference of ``x`` (1-D) into ``out`` (``derivative_at`` at every
    sample), ``dt`` [s]; the first and last two are zeros."""
    if order == 1:
        out[2:-2] = (-x[4:] + 8.0 * x[3:-1] - 8.0 * x[1:-3] + x[:-4]) / (12.0 * dt)
    else:
        out[2:-2] = (-x[4:] + 16.0 * x[3:-1] - 30.0 * x[2:-2] + 16.0 * x[1:-3] - x[:-4]) / (12.0 * dt**2)
    out[:2], out[-2:] = 0.0, 0.0


def _mean_velocity(theta: FloatArray, spread: int, dt: float) -> FloatArray:
    """``motor_side.mean_velocity`` [rad/s] at every sample of ``theta`` [rad] (1-D); the ends are zeros."""
    out = np.empty_like(theta)
    h = max(spread, 2)
    out[:h], out[-h:] = 0.0, 0.0
    if spread == 0:
        out[2:-2] = (-theta[4:] + 8.0 * theta[3:-1] - 8.0 * theta[1:-3] + theta[:-4]) / (12.0 * dt)
    else:
        out[spread:-spread] = (theta[2 * spread :] - theta[: -2 * spread]) / (2 * spread * dt)
    return out


def _lowpass(adv: Advance, b: FloatArray, a: FloatArray) -> FloatArray:
    """The power of the filter ``b / a`` at ``adv``'s frequencies: its response forward and back."""
    z = adv.later(-1.0)  # e^(-i w)
    return np.asarray(np.abs(np.polyval(b[::-1], z) / np.polyval(a[::-1], z)) ** 2, dtype=float)


def _motor_responses(adv: Advance, spread: int, dt: float) -> tuple[FloatArray, FloatArray]:
    """At ``adv``'s frequencies: the average over ``+- spread`` samples (``motor_side.averaged``), ``sin(h w)
    cot(w / 2) / (2 h)``, and the mean velocity over the same span (``motor_side.mean_velocity``; the central
    difference for ``spread`` 0) [per s]."""
    one = adv.later(1.0)  # e^(i w)
    if spread == 0:
        return np.ones(one.size), 1j * (16.0 * one.imag - 2.0 * (one * one).imag) / (12.0 * dt)
    sin_h = adv.later(float(spread)).imag
    average = np.ones(one.size)
    average[1:] = sin_h[1:] * (1.0 + one.real[1:]) / (2.0 * spread * one.imag[1:])  # cot(w / 2) = (1 + cos) / sin
    return average, 1j * sin_h / (spread * dt)


def _elastic_builder(k: int, offsets: bool, E: FloatArray) -> FloatArray:
    """Problem 1's regressor of a group of ``k`` joints on the signals ``E``: its deflections, then one."""
    return elasticity_regressor(E[:, :k], offsets, E[:, k] if offsets else 1.0)


def _link_builder(groups: Sequence[JointGroup], n: int, urdf: bool, E: FloatArray) -> FloatArray:
    """Problem 2's regressor on the signals ``E``: ``dDelta`` (a URDF's), or ``ddq``, ``sin q`` and ``dDelta``."""
    if urdf:
        return damping_regressor(groups, n, E)
    return link_regressor(groups, n, E[:, :n], E[:, n : 2 * n], E[:, 2 * n :])


@dataclass
class _Motor:
    """One motor's windows (``MotorSide._columns``): what its equation reads of each column at the windows'
    starts and ends (the starts, then the ends), and how its base signals make its regressor and target.

    Its base signals per window, the columns of ``base``: the current's integral, the mean velocity's change,
    ``-sign (t_b - t_a)``, the change of each motor column's and each driven joint's ``q``'s average over the
    shifts, the load term ``-sign int |tau_m|``, the target ``int tau_m`` (``MotorSide.fit``), and for a
    closed loop the five instruments. Its slope entries: the velocity (its motor's delay), each motor column,
    each driven joint's ``q``, each driven joint's torque in the load term, then in the target, then the
    offsets' share of the load term and of the target.
    """

    k: int
    windows: int
    joints: NDArray[np.intp]  # the joints the motor drives
    velocity: Shifted  # the motor's own mean velocity
    theta: list[Shifted]  # per motor column: its average over the shifts
    q: list[Shifted]  # per driven joint: its average over the shifts
    sign: FloatArray  # (windows,): the velocity's
    length: FloatArray  # (windows,): t_b - t_a [s]
    first: NDArray[np.intp]  # (windows,): the first of the torques' samples (of DelayResidual.torques) a window weighs
    load: FloatArray  # (L,): their weights in the load term [s]
    target: FloatArray  # (L,): and in the target, with the end correction [s]
    base: FloatArray  # (windows, b): the base signals, the fixed ones filled in
    A: FloatArray  # (b, 1, p): the regressor's map
    Az: FloatArray | None  # (b, 1, p): the instruments' (closed loop), or None
    du: FloatArray  # (e, 3 n, b): how each slope entry moves the base signals along each delay
    dy: FloatArray  # (e, 3 n, 1): and the target


class DelayResidual:
    """The residual blocks of the delay search at trial delays, with their Gauss-Newton terms (module doc).

    Parameters
    ----------
    problem
        The linear problems (:class:`~flexjoint.identification.linear.LinearFit`): their filter, rows, windows.
    shifters
        The band-limited readings of ``theta_m``, ``tau`` and ``q`` as recorded
        (:class:`~flexjoint.identification._signals.Advance`, shape ``(N, n)`` each, of one FFT length).
    """

    def __init__(self, problem: LinearFit, shifters: list[Advance]) -> None:
        n, dt, ms = problem.n, problem.dt, problem.motor_side
        self.problem, self.n, self.T, self.c = problem, n, problem.robot.T, 3 * n
        adv_th, adv_tau, adv_q = shifters
        adv_sin = Advance(np.sin(adv_q.x), 0, nfft=adv_q.nfft)
        low = _lowpass(adv_q, problem.b, problem.a)
        # problems 1 and 2, per delay: theta_m_k and its rate; tau_j; q_j, sin q_j, the rate and acceleration of
        # q_j (the rates and accelerations, None here, are the filtered signals' central differences)
        rows: list[tuple[Advance, int, FloatArray, str] | None] = []
        for k in range(n):
            rows += [(adv_th, k, low, "line"), None]
        rows += [(adv_tau, j, low, "line") for j in range(n)]
        for j in range(n):
            rows += [(adv_q, j, low, "line"), (adv_sin, j, low, "line"), None, None]
        sizes = [2] * n + [1] * n + [4] * n
        # the motor side: the motor columns and the joints' q averaged over each spread's shifts; each motor's
        # velocity a 1 / UPSAMPLE sample later, 2 / UPSAMPLE, ...
        spreads = sorted({ms.spreads[k] for k, w in enumerate(ms.windows) if w is not None})
        responses = {h: _motor_responses(adv_q, h, dt) for h in spreads}  # average, mean velocity
        for h in spreads:
            average = responses[h][0]
            rows += [(adv_th, i, average, "line") for i in range(n)] + [(adv_q, j, average, "line") for j in range(n)]
        later = [adv_th.later(1.0 / UPSAMPLE)]  # a 1 / UPSAMPLE sample later, 2 / UPSAMPLE, ...
        while len(later) < UPSAMPLE - 1:
            later.append(later[-1] * later[0])
        moving = [k for k, w in enumerate(ms.windows) if w is not None]
        for k in moving:
            velocity = responses[ms.spreads[k]][1]
            rows += [(adv_th, k, velocity * shift, "rate") for shift in later]
        y = spectral_rows(rows, dt)  # (rows, N): the Shifted below read views of it
        edges = np.cumsum([0, *sizes])
        for k in range(n):
            _difference(y[2 * k], dt, 1, y[2 * k + 1])
        for j in range(n):
            row = int(edges[2 * n + j])
            _difference(y[row], dt, 1, y[row + 2])
            _difference(y[row], dt, 2, y[row + 3])
        search = problem.search_rows
        self.rows = [Shifted(y[edges[d] : edges[d + 1]], search) for d in range(3 * n)]
        self._setup_rows(search.size)
        first = int(edges[-1])
        averages = {h: y[first + 2 * n * i : first + 2 * n * (i + 1)] for i, h in enumerate(spreads)}
        first += 2 * n * len(spreads)
        N = adv_q.N
        #: the torques on the trimmed samples and one more at either end (the motor side's target)
        tau = np.ascontiguousarray(adv_tau.x.T)
        self.torques = [Shifted(tau[j : j + 1], np.arange(ms.edge - 1, N - ms.edge + 1)) for j in range(n)]
        self._read = np.empty((2 * n, N - 2 * ms.edge + 2))  # per trial: the torques read, then their rates
        self.motors: list[_Motor | None] = [None] * n
        for i, k in enumerate(moving):
            h = ms.spreads[k]
            fine = np.empty((1, N * UPSAMPLE))
            fine[0, ::UPSAMPLE] = _mean_velocity(adv_th.x[:, k], h, dt)  # on the samples: the stencil itself
            for j in range(1, UPSAMPLE):
                fine[0, j::UPSAMPLE] = y[first + (UPSAMPLE - 1) * i + j - 1]
            self.motors[k] = self._motor_terms(k, averages[h], fine)

    def _setup_rows(self, R: int) -> None:
        """Problems 1 and 2: their base signals on the search rows (the filtered signals read, one, and with a URDF
        its rigid-body torque), slope entries (the signals read, and one for the offsets) and maps."""
        n, c, problem = self.n, self.c, self.problem
        reads = sum(f.signals.shape[0] for f in self.rows)
        owner = np.concatenate([np.full(f.signals.shape[0], d) for d, f in enumerate(self.rows)])
        self.one = reads  # the base signal one, then the rigid-body torques
        rb = problem._rb_search
        self.nbase = reads + 1 + (0 if rb is None else n)
        #: per trial: the base signals, then the slope entries (the reads' rates, then one), one a row, on the
        #: search rows
        self.Z = np.empty((self.nbase + reads + 1, R))
        self.Z[reads] = 1.0
        self.Z[-1] = 1.0
        if rb is not None:
            self.Z[reads + 1 : self.nbase] = rb.T
        maps = {name: np.zeros((self.nbase, n)) for name in SIGNALS}  # each signal of SIGNALS on the base ones
        for d, b in enumerate(np.flatnonzero(np.diff(owner, prepend=-1))):
            kind, j = divmod(d, n)
            if kind == 0:  # Delta = theta_m T^T - q
                maps["Delta"][b], maps["dDelta"][b + 1] = self.T[:, j], self.T[:, j]
            elif kind == 1:
                maps["tau"][b, j] = 1.0
            else:
                for name, i, sign in (("Delta", 0, -1.0), ("sin_q", 1, 1.0), ("dDelta", 2, -1.0), ("ddq", 3, 1.0)):
                    maps[name][b + i, j] = sign

        def moves(M: FloatArray) -> FloatArray:  # (e, c, width): each read's rate moves its signals along its delay
            out = np.zeros((reads + 1, c, M.shape[1]))
            out[np.arange(reads), owner] = M[:reads]
            return out

        groups = problem.robot.groups
        self.elastic = []  # per group: joints, Mu, My, A, du, dy
        for g in groups:
            ix, k = list(g.indices), g.size
            Mu = maps["Delta"][:, ix]
            if problem.fit_offsets:  # the offsets' signal: one
                Mu = np.column_stack([Mu, np.eye(self.nbase)[:, self.one]])
            A = sample_map(partial(_elastic_builder, k, problem.fit_offsets), Mu.shape[1])
            My = maps["tau"][:, ix]
            self.elastic.append((ix, Mu, My, A, moves(Mu), moves(My)))
        names = ["dDelta"] if problem.urdf else ["ddq", "sin_q", "dDelta"]
        Mu = np.column_stack([maps[name] for name in names])
        My = maps["tau"].copy()  # tau - offsets (the row of one, per trial) - the rigid-body torque
        if rb is not None:
            My[reads + 1 :] = -np.eye(n)
        A = sample_map(partial(_link_builder, groups, n, problem.urdf), Mu.shape[1])
        self.link = (Mu, My, A, moves(Mu), moves(My))

    def _motor_terms(self, k: int, averages: FloatArray, fine: FloatArray) -> _Motor:
        """Motor ``k``'s windows (:class:`_Motor`): ``averages`` are the motor columns' and the joints' ``q``'s
        averages over its shifts (``(2 n, N)``), ``fine`` its mean velocity at every ``1 / UPSAMPLE`` sample."""
        ms, dt, n, T, c = self.problem.motor_side, self.problem.dt, self.n, self.T, self.c
        w, h = ms.windows[k], ms.spreads[k]
        assert w is not None
        joints = np.flatnonzero(T[:, k])
        nj, W, width = joints.size, w.starts.size, int(w.ends[0] - w.starts[0])
        points = np.concatenate([w.starts, w.ends]) + ms.edge  # read as ends less starts
        # a window's running integral at its end less at its start, averaged over the shifts, weighs the samples
        # from h before its start to h after its end (shift weights * trapezoidal rule); the target's end
        # correction, -dt^2/12 times the averaged central difference at the end less at the start, one more
        shifts = shift_weights(h)
        trapezoid = np.full(width + 1, dt)
        trapezoid[[0, -1]] *= 0.5
        load = np.zeros(width + 2 * h + 3)
        load[1:-1] = np.convolve(shifts, trapezoid)
        slope = (np.concatenate([[0.0, 0.0], shifts]) - np.concatenate([shifts, [0.0, 0.0]])) / (2.0 * dt)
        target = load.copy()
        target[: 2 * h + 3] += dt**2 / 12.0 * slope
        target[width:] -= dt**2 / 12.0 * slope
        # base signals: current, velocity, -sign length, theta (n), q (nj), load, target, instruments
        th0, q0 = 3, 3 + n
        iload, itarget = q0 + nj, q0 + nj + 1
        b = itarget + 1 + (0 if ms.instruments is None else 5)
        base = np.zeros((W, b))
        base[:, 0] = averaged(ms.c_cur[:, k], w.ends, h) - averaged(ms.c_cur[:, k], w.starts, h)
        base[:, 2] = -w.sign * (w.ends - w.starts) * dt
        A = np.zeros((b, 1, 5 + nj))  # X: current, -velocity, -sign length, -theta_k, load, -Delta_j of each joint
        A[0, 0, 0], A[1, 0, 1], A[2, 0, 2], A[th0 + k, 0, 3], A[iload, 0, 4] = 1.0, -1.0, 1.0, -1.0, 1.0
        for col, j in enumerate(joints, start=5):
            A[th0 : th0 + n, 0, col] = -T[j]
            A[q0 + col - 5, 0, col] = 1.0
        Az = None
        if ms.instruments is not None:  # the instruments, then the damping's columns as their own
            base[:, itarget + 1 :] = ms.instruments[k]
            Az = np.zeros_like(A)
            Az[itarget + 1 :, 0, :5] = np.eye(5)
            Az[:, :, 5:] = A[:, :, 5:]
        # slope entries: velocity, theta (n), q (nj), tau in the load (nj), tau in the target (nj), two offsets'
        cols = [1, *range(th0, th0 + n), *range(q0, q0 + nj), *([iload] * nj), *([itarget] * nj)]
        dirs = [k, *range(n), *(2 * n + joints), *(n + joints), *(n + joints)]
        du = np.zeros((len(cols) + 2, c, b))
        du[np.arange(len(cols)), dirs, cols] = 1.0
        dy = np.zeros((len(cols) + 2, c, 1))
        dy[np.arange(len(cols) - nj, len(cols)), n + joints, 0] = 1.0
        return _Motor(
            k, W, joints, Shifted(fine, points, UPSAMPLE, pairs=True),
            [Shifted(averages[i : i + 1], points, pairs=True) for i in range(n)],
            [Shifted(averages[n + j : n + j + 1], points, pairs=True) for j in joints], w.sign,
            (w.ends - w.starts) * dt, w.starts - h, load, target, base, A, Az, du, dy,
        )  # fmt: skip

    def __call__(self, s: FloatArray) -> list[Block]:
        """The blocks at the delays ``s`` [samples] (the order of
        :func:`~flexjoint.model.measurement.delay_columns`): their residuals, as
        ``LinearFit.solve(..., errors=False).residuals`` gives them, and ``J^T J``, ``J^T r`` in ``s``."""
        row, Z = 0, self.Z
        for i, f in enumerate(self.rows):
            m = f.signals.shape[0]
            f.read_into(s[i], Z[row : row + m].reshape(-1), Z[self.nbase + row : self.nbase + row + m].reshape(-1))
            row += m
        Q = gram(Z)
        S, D = Z[: self.nbase].T, Z[self.nbase :].T
        blocks, offsets, d_off = [], np.zeros(self.n), np.zeros((self.c, self.n))
        for ix, Mu, My, A, du, dy in self.elastic:
            block = gram_block(S, D, Q, Mu, My, A, du, dy)
            if self.problem.fit_offsets:
                offsets[ix], d_off[:, ix] = block.beta[-len(ix) :], block.dbeta[:, -len(ix) :]
            blocks.append(block)
        Mu, My, A, du, dy = self.link
        My, dy = My.copy(), dy.copy()
        My[self.one], dy[self.one] = -offsets, -d_off  # the torques less the offsets
        blocks.append(gram_block(S, D, Q, Mu, My, A, du, dy))
        for j, f in enumerate(self.torques):
            v, d = f(s[self.n + j])
            self._read[j], self._read[self.n + j] = v[:, 0], d[:, 0]
        for m in self.motors:  # a motor without windows: LinearFit's residual of one zero
            blocks.append(self._motor(m, s, self._read, offsets, d_off) if m is not None else
                          Block(np.zeros(1), np.zeros((self.c, self.c)), np.zeros(self.c), np.zeros(0),
                                np.zeros((self.c, 0))))  # fmt: skip
        return blocks

    def _motor(self, m: _Motor, s: FloatArray, torques: FloatArray, offsets: FloatArray,
               d_off: FloatArray) -> Block:  # fmt: skip
        """Problem 3 for one motor: the equation of ``MotorSide.fit`` (:class:`_Motor`), with its derivatives;
        ``torques``: on the samples of :attr:`torques`, each joint's torque, then their rates in their delays."""
        n, T, W, k, nj = self.n, self.T, m.windows, m.k, m.joints.size
        base, rates = m.base.copy(), np.empty((W, m.du.shape[0]))
        th0, q0 = 3, 3 + n
        iload, itarget = q0 + nj, q0 + nj + 1

        v, d = m.velocity(s[k])  # each the end's reading less the start's, per window
        base[:, 1], rates[:, 0] = v[:, 0], d[:, 0]
        for i, f in enumerate(m.theta):
            v, d = f(s[i])
            base[:, th0 + i], rates[:, 1 + i] = v[:, 0], d[:, 0]
        for i, (f, j) in enumerate(zip(m.q, m.joints, strict=True)):
            v, d = f(s[2 * n + j])
            base[:, q0 + i], rates[:, 1 + n + i] = v[:, 0], d[:, 0]
        # the load term, -sign int |tau_m|, and the target, int tau_m, tau_m = (tau - o) T on the windows' samples
        # (sums by einsum, not matrix-vector products, which OpenBLAS spreads on threads: _projection.ONE_THREAD)
        rows = np.concatenate([m.joints, n + m.joints])
        window = sliding_window_view(torques, m.load.size, axis=1)[rows[:, None], m.first[None, :]]  # (2 nj, W, L)
        weight = T[m.joints, k]
        tau_m = np.einsum("jwl,j->wl", window[:nj], weight) - offsets[m.joints] @ weight
        sign = np.sign(tau_m)
        base[:, iload] = -m.sign * np.einsum("wl,l->w", np.abs(tau_m), m.load)
        base[:, itarget] = np.einsum("wl,l->w", tau_m, m.target)
        rate = window[nj:] * weight[:, None, None]  # (nj, W, L)
        rates[:, 1 + n + nj : 1 + n + 2 * nj] = -m.sign[:, None] * np.einsum("jwl,wl,l->wj", rate, sign, m.load)
        rates[:, 1 + n + 2 * nj : 1 + n + 3 * nj] = np.einsum("jwl,l->wj", rate, m.target)
        rates[:, -2], rates[:, -1] = m.sign * np.einsum("wl,l->w", sign, m.load), -m.length
        moved = d_off @ T[:, k]  # each delay's change of the offsets' share of tau_m_k
        du, dy = m.du.copy(), m.dy.copy()
        du[-2, :, iload], du[-1, :, itarget], dy[-1, :, 0] = moved, moved, moved
        My = np.zeros((base.shape[1], 1))
        My[itarget, 0] = 1.0
        both = np.vstack([base.T, rates.T])
        return gram_block(base, rates, gram(both), np.eye(base.shape[1]), My, m.A, du, dy, m.Az)
