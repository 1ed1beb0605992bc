"""The angular velocity's autocorrelation and the Green-Kubo diffusion coefficient, from a kept theta1
series (table ``series``; docs/statistics.md, "Velocity autocorrelation and Green-Kubo").

With samples theta_0..theta_n every h and the mean velocities v_k = (theta_{k+1} - theta_k) / h:

* C(j) = sum_k v_k v_{k+j} / (n - j), the time-averaged velocity autocorrelation (FFT, zero-padded; no
  mean is removed: the walk's drift is part of its transport);
* the running Green-Kubo integral I(j h) = h (C(0) / 2 + C(1) + ... + C(j)).  For a stationary series
  the time-averaged MSD is exactly MSD(m h) = h^2 sum_{|j| < m} (m - |j|) C(j), so
  (MSD((m + 1) h) - MSD(m h)) / (2 h) = I(m h): I(t) is half the MSD's slope, and where sigma^2 = 2 D t
  (alpha = 1) it plateaus at D (Green-Kubo, D = int_0^inf C(t) dt);
* D_GK, the mean of I(t) over the log-spaced lags of a fit window, the MSD's D's window (engine.analysis:
  D = MSD(t) / (2 t) averaged over the window in log t), with a 95% interval from independent blocks of
  the series (Student t over the blocks' D_GK).
"""
from __future__ import annotations

import numpy as np
from scipy import stats

BLOCKS = 10
"""Blocks of the series whose D_GK give its interval (each longer than the window's longest lag)."""


def velocity_autocorrelation(theta: np.ndarray, h: float, max_lag: int) -> np.ndarray:
    """C(j), j = 0..max_lag (rad^2 / time^2) of one series ``theta`` sampled every ``h``."""
    v = np.diff(np.asarray(theta, dtype=float)) / h
    n = v.size
    if max_lag >= n:
        raise ValueError(f"max_lag {max_lag} needs a series of more than {max_lag + 1} samples; it has {n + 1}")
    size = 1 << int(np.ceil(np.log2(2 * n)))
    spectrum = np.fft.rfft(v, size)
    raw = np.fft.irfft(spectrum * np.conj(spectrum), size)[: max_lag + 1]
    return raw / (n - np.arange(max_lag + 1))


def running_integral(c: np.ndarray, h: float) -> np.ndarray:
    """I(j h) = h (C(0) / 2 + C(1) + ... + C(j)), j = 0..len(c) - 1."""
    return h * (np.cumsum(c) - 0.5 * c[0])


def _window_mean(integral: np.ndarray, h: float, window: tuple[float, float], points: int = 32) -> float:
    """The mean of I over ``points`` log-spaced lags of ``window`` (interpolated between samples)."""
    lags = np.geomspace(window[0], window[1], points)
    return float(np.mean(np.interp(lags, h * np.arange(integral.size), integral)))


def green_kubo(theta: np.ndarray, h: float, window: tuple[float, float], blocks: int = BLOCKS) -> dict:
    """D_GK of one series over ``window`` (time), with its 95% interval over ``blocks`` blocks
    (``D_gk_lo``, ``D_gk_hi``; NaN when a block is shorter than twice the window's end), and the curves
    ``lag``, ``C``, ``I`` up to the window's end."""
    max_lag = int(np.ceil(window[1] / h)) + 1
    c = velocity_autocorrelation(theta, h, max_lag)
    integral = running_integral(c, h)
    out = {"D_gk": _window_mean(integral, h, window), "D_gk_lo": np.nan, "D_gk_hi": np.nan,
           "lag": h * np.arange(max_lag + 1), "C": c, "I": integral}
    size = (len(theta) - 1) // max(blocks, 1)
    if blocks >= 2 and size > 2 * max_lag:
        per = np.array([_window_mean(running_integral(velocity_autocorrelation(theta[b * size: (b + 1) * size + 1], h,
                                                                               max_lag), h), h, window)
                        for b in range(blocks)])
        half = stats.t.ppf(0.975, blocks - 1) * per.std(ddof=1) / np.sqrt(blocks)
        out["D_gk_lo"], out["D_gk_hi"] = out["D_gk"] - half, out["D_gk"] + half
    return out
