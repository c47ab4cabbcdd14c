"""Residual checks of identification: is what the model leaves over only noise?

A model that fits leaves residuals that are sensor noise: a flat spectrum (white
noise), with as much power in the excitation band as above it. A model that misses
something (a delay beyond its bound, a nonlinear stiffness, a sensor fault) leaves
part of the excited signal in the residual: power in the excitation band above the
noise floor. Both checks here compare the band with the floor, so they need no
assumed noise level and hold for any sample rate and sensor:

* :func:`colour_ratio`: mean power density of the residual in the excitation band
  over the noise floor (the median density above the band); about 1 for white
  residuals.
* :func:`noise_corrected_fit`: the validation fit ``1 - ||y - y_sim|| / ||y - mean y||``
  with the noise floor's share of the misfit taken out: 1 when the model explains
  everything but the noise, whatever the noise level.

The excitation band is read off the commanded current (:func:`excitation_band`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .._checks import FloatArray

__all__ = ["colour_ratio", "excitation_band", "noise_corrected_fit", "plot_residuals"]

#: Share of the current's peak power density that still counts as excited.
BAND_LEVEL = 0.01


def _periodogram(x: FloatArray, rate_hz: float) -> tuple[FloatArray, FloatArray]:
    """One-sided periodogram of the columns of ``x``, shape ``(N,)`` or ``(N, c)``: frequencies [Hz], power.
    (:mod:`scipy.fft`: the same transform, a third faster than :mod:`numpy.fft` on a record whose length has a
    large prime factor, as the samples a delay search leaves often do: 39 724 = 4 x 9931.)"""
    from scipy.fft import rfft

    X = rfft(x - x.mean(axis=0), axis=0)
    return np.asarray(np.fft.rfftfreq(x.shape[0], 1.0 / rate_hz), dtype=float), np.asarray(np.abs(X) ** 2, dtype=float)


def excitation_band(current: FloatArray, rate_hz: float) -> tuple[float, float]:
    """``(f_low, f_high)`` [Hz]: where the commanded current's summed power density, smoothed over
    0.5 Hz, is above :data:`BAND_LEVEL` of its peak (the edges moved back in by half the smoothing);
    ``current`` shape ``(N, n)`` [A]."""
    f, P = _periodogram(current, rate_hz)
    p = P.sum(axis=1) if P.ndim == 2 else P
    df = float(f[1] - f[0]) if f.size > 1 else 1.0
    w = 2 * round(0.25 / df) + 1  # odd: centred
    smooth = np.convolve(p, np.ones(w) / w, mode="same")
    smooth[0] = 0.0
    on = np.flatnonzero(smooth >= BAND_LEVEL * float(np.max(smooth)))
    lo, hi = int(on[0]), int(on[-1])
    if hi - lo > w:
        lo, hi = lo + w // 2, hi - w // 2
    return float(f[lo]), float(f[hi])


def _floor(f: FloatArray, P: FloatArray, band: tuple[float, float], rate_hz: float) -> float | None:
    """Median power above ``1.5 f_high`` (noise only) and below 0.45 x the rate; None without such a range."""
    sel = (f > 1.5 * band[1]) & (f < 0.45 * rate_hz)
    if np.count_nonzero(sel) < 16:
        return None
    # the median of a chi-square(2) periodogram is ln 2 times its mean
    return float(np.median(P[sel]) / np.log(2.0))


def colour_ratio(residual: FloatArray, rate_hz: float, band: tuple[float, float]) -> float | None:
    """Mean power density of ``residual`` (shape ``(N,)``) in ``band`` [Hz] over the noise floor above it.

    About 1 for white residuals; None when the record has no frequencies above the
    band to measure the floor on.
    """
    f, P = _periodogram(residual, rate_hz)
    floor = _floor(f, P, band, rate_hz)
    inside = (f >= band[0]) & (f <= band[1])
    if floor is None or floor <= 0.0 or not inside.any():
        return None
    return float(np.mean(P[inside]) / floor)


def noise_corrected_fit(y: FloatArray, y_sim: FloatArray, rate_hz: float, band: tuple[float, float],
                        noise: FloatArray | None = None) -> float:  # fmt: skip
    """``1 - sqrt(max(E - E_noise, 0)) / ||y - mean y||`` for one channel, shape ``(N,)``.

    ``E`` is the misfit's energy up to ``1.5 f_high``, where the model acts, and
    ``E_noise`` the noise's share of it: with ``noise`` (shape ``(N,)``, what the sensors' noise alone makes of
    the channel, e.g. a closed loop's response to it, simulated), that signal's energy there; otherwise the
    floor measured above the band (white noise, as in :func:`colour_ratio`); without frequencies above the
    band, the plain fit.
    """
    e = y - y_sim
    f, P = _periodogram(e, rate_hz)
    den = float(np.sum((y - y.mean()) ** 2))
    if den == 0.0:
        return float("nan")
    # Parseval for the one-sided periodogram: sum x^2 = (P[0] + 2 sum P[1:]) / N (the Nyquist bin aside)
    weight = np.full(f.shape, 2.0)
    weight[0] = 1.0
    N = e.shape[0]
    low = f <= 1.5 * band[1]
    E = float(np.sum(weight[low] * P[low])) / N
    if noise is not None:
        E_noise = float(np.sum(weight[low] * _periodogram(np.asarray(noise, dtype=float), rate_hz)[1][low])) / N
        return 1.0 - float(np.sqrt(max(E - E_noise, 0.0) / den))
    floor = _floor(f, P, band, rate_hz)
    E_high = float(np.sum(weight[~low] * P[~low])) / N
    if floor is None:
        return 1.0 - float(np.sqrt(E + E_high) / np.sqrt(den))
    E_noise = float(np.sum(weight[low])) * floor / N
    return 1.0 - float(np.sqrt(max(E - E_noise, 0.0) / den))


def plot_residuals(residual: FloatArray, rate_hz: float, band: tuple[float, float], out_dir: str | Path,
                   limit: float, names: list[str] | None = None) -> Path:  # fmt: skip
    """``residual_spectrum.png``: per column of ``residual`` (shape ``(N, n)``), its power spectral density
    (Welch, [unit^2/Hz]) with the excitation ``band`` shaded, the noise floor measured above it and the
    floor times ``limit``, where the check of :func:`colour_ratio` would fail."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt
    from scipy.signal import welch

    n = residual.shape[1]
    names = names or [f"tau_{j + 1}" for j in range(n)]
    fig, axes = plt.subplots(n, 1, figsize=(9, 2.8 * n), sharex=True, squeeze=False)
    seg = int(min(residual.shape[0], max(256, round(4.0 * rate_hz))))  # about 0.25 Hz resolution
    for j in range(n):
        ax = axes[j, 0]
        f, P = welch(residual[:, j], fs=rate_hz, nperseg=seg)
        ax.semilogy(f[1:], P[1:], lw=0.8, label="residual tau - offset - K Delta")
        ax.axvspan(band[0], band[1], color="C2", alpha=0.12, label="excitation band")
        above = (f > 1.5 * band[1]) & (f < 0.45 * rate_hz)
        if above.any():
            floor = float(np.median(P[above]))
            ax.axhline(floor, color="k", lw=0.8, ls="--", label="noise floor (above the band)")
            ax.axhline(limit * floor, color="C3", lw=0.8, ls=":", label=f"{limit:g} x floor (check limit)")
        ratio = colour_ratio(residual[:, j], rate_hz, band)
        title = f"{names[j]}: in-band / floor = {ratio:.3g}" if ratio is not None else f"{names[j]}: no floor"
        ax.set_title(title, fontsize=9)
        ax.set_xscale("log")
        ax.set_ylabel("PSD [N^2 m^2/Hz]")
        ax.grid(True, which="both", alpha=0.3)
    axes[0, 0].legend(loc="best", fontsize=8)
    axes[-1, 0].set_xlabel("f [Hz]")
    fig.tight_layout()
    path = Path(out_dir) / "residual_spectrum.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
