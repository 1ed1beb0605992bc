"""Fits and estimators on what the kernels accumulated (pure NumPy/SciPy; no Taichi).

Every fit is vectorised over groups (rows): a million initial conditions are fitted in one pass of
array operations, not a Python loop.  The single-group functions are the same code with one row.

* :func:`fit_msd_groups` / :func:`fit_msd` -- alpha from sigma^2(t) = 2 K t^alpha (SI "Calculating the
  MSD"), an ordinary least-squares line in log-log over a lag window stated relative to the segment
  (:data:`DEFAULT_WINDOW_FRACTION`), refitted on a shorter and a longer window for the window systematic
  ``alpha_sys``; the diffusion coefficient D = MSD / (2 t) where alpha ~ 1; bootstrap intervals over
  trajectories.
* :func:`zeta`, :func:`zeta_intervals` and :func:`bilinear_zeta_rows` / :func:`bilinear_zeta` -- the
  exponents of the fractional moments S_q(t) ~ t^zeta(q) with bootstrap intervals and a two-piece linear fit of zeta(q) (Levy-walk diagnostic, Rebenshtok
  et al., PRL 112, 110601 (2014)); named zeta, not nu: nu is the bout exponent (engine.tails).
* :func:`spectra` and :func:`spectral_slope` -- Welch power spectra of theta and of the angular velocity
  (paper Fig. 2 e-h), and a log-log slope over a band.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

DEFAULT_WINDOW_FRACTION = (1 / 20, 1 / 2)
"""Default fit window of the segment estimator, as fractions of the segment d: [d/20, d/2] (for the
paper's d = 5000, lags 250-2500).  The paper fits "when t is big enough" that the short-time
oscillations have died out (SI "Calculating the MSD"): at d/20 = 50 oscillation periods for d = 5000.
The window moves with ``segment``; an absolute window stays possible."""

SYSTEMATIC_SCALES = (0.4, 2.0)
"""The window is refitted scaled by these factors (for the default, [d/50, d/5] and [d/10, d]); half the
spread of the three alphas is ``alpha_sys``, the window systematic."""

DIFFUSIVE_TOLERANCE = 0.1
"""D = MSD / (2 t) is a diffusion coefficient only where |alpha - 1| <= this (else NaN)."""

COLLAPSED_WIDTH = 1e-3
"""A bootstrap interval of alpha narrower than this is flagged ``alpha_ci_collapsed``: the replicas did not
separate (a regular orbit, Lyapunov exponent ~ 0), so the interval measures nothing."""

BOOTSTRAP_BLOCK = 2**24
"""Bootstrap means computed at once at most (groups x replicates x lags), bounding the memory."""


def default_window(segment: float) -> tuple[float, float]:
    """[d/20, d/2] for segment d (DEFAULT_WINDOW_FRACTION)."""
    return segment * DEFAULT_WINDOW_FRACTION[0], segment * DEFAULT_WINDOW_FRACTION[1]


def systematic_windows(window) -> tuple[tuple[float, float], ...]:
    """The shorter and the longer window of the window systematic (SYSTEMATIC_SCALES)."""
    return tuple((f * window[0], f * window[1]) for f in SYSTEMATIC_SCALES)


@dataclass(frozen=True)
class FitConfig:
    """Bootstrap of the fits: ``n_boot`` resamples of the trajectories (0: no intervals), ``seed``."""

    n_boot: int = 200
    seed: int = 0


def _window_mask(lags, window):
    lo, hi = window
    return (lags >= lo) & (lags <= hi)


def loglog_fit_rows(t: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares line log v = log(2 K) + alpha log t through every row of ``values`` (R, L) at the
    abscissae ``t`` (L,).  Entries that are not finite or not > 0 are left out of their row; a row
    with fewer than two left gives NaN.  Returns (alpha, K), arrays (R,)."""
    values = np.atleast_2d(values)
    x = np.log(np.asarray(t, float))
    good = np.isfinite(values) & (values > 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        y = np.where(good, np.log(np.where(good, values, 1.0)), 0.0)
    w = good.astype(float)
    n = w.sum(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):  # row by row reductions, not BLAS: a row's fit does not
        xm = (w * x[None, :]).sum(axis=1) / n             # depend on the rows beside it (a replay fits one alone)
        ym = y.sum(axis=1) / n
        dx = np.where(good, x[None, :] - xm[:, None], 0.0)
        slope = (dx * (y - ym[:, None] * w)).sum(axis=1) / (dx * dx).sum(axis=1)
        intercept = ym - slope * xm
    slope = np.where(n >= 2, slope, np.nan)
    return slope, np.where(n >= 2, np.exp(intercept) / 2, np.nan)


def diffusion_rows(t: np.ndarray, values: np.ndarray) -> np.ndarray:
    """D = MSD(t) / (2 t) averaged over the lags t (log-spaced lags: an average in log t), per row."""
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.nanmean(np.where(np.isfinite(values), values, np.nan) / (2 * np.asarray(t, float)), axis=-1)


@dataclass
class PowerLawFit:
    """sigma^2(t) = 2 K t^alpha on the window, per group (arrays, or floats for one group).

    ``alpha``/``K`` are the fit on the window, ``alpha_shorter``/``alpha_longer`` on the windows of the
    systematic (:func:`systematic_windows`); ``D`` is MSD/(2t) averaged over the window where
    |alpha - 1| <= DIFFUSIVE_TOLERANCE, NaN elsewhere; ``rms_turn`` the root-mean-square turning angle at
    the window's longest lag.  ``*_lo``/``*_hi`` are 95% bootstrap percentiles over trajectories."""

    alpha: np.ndarray
    alpha_lo: np.ndarray
    alpha_hi: np.ndarray
    alpha_shorter: np.ndarray
    alpha_longer: np.ndarray
    K: np.ndarray
    K_lo: np.ndarray
    K_hi: np.ndarray
    D: np.ndarray
    D_lo: np.ndarray
    D_hi: np.ndarray
    rms_turn: np.ndarray
    n_lags: int = 0

    FIELDS = ("alpha", "alpha_lo", "alpha_hi", "alpha_shorter", "alpha_longer", "K", "K_lo", "K_hi", "D", "D_lo",
              "D_hi", "rms_turn")

    @property
    def alpha_sys(self):
        """Window systematic: half the spread of alpha over the window and the two of the systematic
        (0 for an exact power law)."""
        a = np.stack(np.broadcast_arrays(self.alpha, self.alpha_shorter, self.alpha_longer))
        with np.errstate(all="ignore"):
            return np.where(np.isfinite(self.alpha), (np.nanmax(a, axis=0) - np.nanmin(a, axis=0)) / 2, np.nan)

    @property
    def alpha_ci_collapsed(self):
        """The bootstrap interval is narrower than COLLAPSED_WIDTH (replicas that never separated)."""
        return np.asarray(self.alpha_hi - self.alpha_lo) < COLLAPSED_WIDTH

    @property
    def diffusive(self):
        """|alpha - 1| <= DIFFUSIVE_TOLERANCE: where D is reported."""
        return np.abs(np.asarray(self.alpha) - 1) <= DIFFUSIVE_TOLERANCE

    def row(self, i: int) -> "PowerLawFit":
        """Group i alone, as floats."""
        return PowerLawFit(*(float(np.asarray(getattr(self, f))[i]) for f in self.FIELDS), n_lags=self.n_lags)


def bootstrap_weights(n: int, n_boot: int, seed: int) -> np.ndarray:
    """(n_boot, n) weights of the bootstrap over a group's n trajectories: row b holds how often each
    trajectory is drawn in replicate b (n draws with replacement, from ``seed``), over n, so that a
    replicate's mean is ``weights[b] @ values``.  Every fit draws the same sets for the same (n, seed),
    so the intervals of alpha, D and zeta(q) come from the same resamples."""
    idx = np.random.default_rng(seed).integers(0, n, (n_boot, n))
    weights = np.zeros((n_boot, n))
    np.add.at(weights, (np.arange(n_boot)[:, None], idx), 1.0)
    return weights / n


def fit_msd_groups(lags: np.ndarray, sums: np.ndarray, counts: np.ndarray, window,
                   n_boot: int = 200, seed: int = 0) -> PowerLawFit:
    """Fit sigma^2(t) = 2 K t^alpha for g groups of n trajectories each, with a bootstrap over trajectories.

    ``sums`` (g, n, n_lags) are per-trajectory sums of dtheta^2 with ``counts`` terms per lag; a group's
    MSD is the mean over its trajectories / counts.  Each bootstrap replicate resamples the n
    trajectories with replacement (the same n_boot index sets, from ``seed``, for every group) and refits
    alpha, K and D on the window.
    """
    mask = _window_mask(lags, window) & (counts > 0)
    if mask.sum() < 2:
        raise ValueError(f"fit window {tuple(window)} holds fewer than two lags with data (lags {lags.min():g}.."
                         f"{lags.max():g}); run longer or widen the window")
    have = counts > 0
    t_all, c_all = lags[have], counts[have]
    g, n, _ = sums.shape
    mean_all = sums[:, :, have].mean(axis=1) / c_all
    inside = mask[have]
    t, s, c = lags[mask], sums[:, :, mask], counts[mask]
    L = t.size
    alpha, K = loglog_fit_rows(t, mean_all[:, inside])
    variants = []
    for w in systematic_windows(window):
        m = _window_mask(t_all, w)
        variants.append(loglog_fit_rows(t_all[m], mean_all[:, m])[0] if m.sum() >= 2 else np.full(g, np.nan))
    D = diffusion_rows(t, mean_all[:, inside])
    rms = np.sqrt(mean_all[:, inside][:, -1])
    lo = np.full((6, g), np.nan)
    if n >= 2 and n_boot > 0:
        weights = bootstrap_weights(n, n_boot, seed)
        step = max(1, BOOTSTRAP_BLOCK // (n_boot * max(n, L)))
        d_traj = (s / (c * 2 * t)).mean(axis=2)  # D is linear in the MSD: its replicates are weights @ d_traj
        for a in range(0, g, step):
            boot = np.einsum("bn,gnl->gbl", weights, s[a: a + step]) / c  # (groups, replicates, lags)
            ab, Kb = (x.reshape(-1, n_boot) for x in loglog_fit_rows(t, boot.reshape(-1, L)))
            Db = d_traj[a: a + step] @ weights.T
            with np.errstate(all="ignore"):
                for k, x in enumerate((ab, Kb, Db)):
                    pct = np.percentile if np.isfinite(x).all() else np.nanpercentile
                    lo[2 * k: 2 * k + 2, a: a + step] = pct(x, [2.5, 97.5], axis=1)
    diffusive = np.abs(alpha - 1) <= DIFFUSIVE_TOLERANCE
    D_lo, D_hi = (np.where(diffusive, x, np.nan) for x in (lo[4], lo[5]))
    return PowerLawFit(alpha, lo[0], lo[1], variants[0], variants[1], K, lo[2], lo[3], np.where(diffusive, D, np.nan),
                       D_lo, D_hi, rms, n_lags=int(mask.sum()))


def fit_msd(lags: np.ndarray, sums: np.ndarray, counts: np.ndarray, window, n_boot: int = 200,
            seed: int = 0) -> PowerLawFit:
    """:func:`fit_msd_groups` for one group: ``sums`` (n_traj, n_lags); returns floats."""
    return fit_msd_groups(lags, sums[None], counts, window, n_boot, seed).row(0)


def zeta(lags: np.ndarray, moments_mean: np.ndarray, window) -> np.ndarray:
    """zeta(q): log-log slope of S_q on the window, for moments_mean (n_lags, n_q) -> (n_q,), or
    (groups, n_lags, n_q) -> (groups, n_q)."""
    mask = _window_mask(lags, window)
    m = np.asarray(moments_mean)
    rows = np.moveaxis(m[..., mask, :], -1, -2)  # (..., n_q, lags in window)
    return loglog_fit_rows(lags[mask], rows.reshape(-1, rows.shape[-1]))[0].reshape(rows.shape[:-1])


def zeta_intervals(lags: np.ndarray, sums: np.ndarray, counts: np.ndarray, window, n_boot: int = 200,
                   seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """95% bootstrap percentiles of zeta(q) for g groups of n trajectories each: ``sums`` (g, n, n_lags,
    n_q) are per-trajectory sums of |dtheta|^q with ``counts`` (n_lags,) terms per lag.  Each replicate
    resamples the n trajectories (:func:`bootstrap_weights`, the resamples of alpha's interval) and
    refits every zeta on the window.  Returns (lo, hi), each (g, n_q); NaN where n < 2 or n_boot = 0."""
    g, n, _, n_q = sums.shape
    lo, hi = np.full((g, n_q), np.nan), np.full((g, n_q), np.nan)
    mask = _window_mask(lags, window) & (counts > 0)
    if n < 2 or n_boot <= 0 or mask.sum() < 2:
        return lo, hi
    weights, s, c, L = bootstrap_weights(n, n_boot, seed), sums[:, :, mask], counts[mask], int(mask.sum())
    step = max(1, BOOTSTRAP_BLOCK // (n_boot * max(n, L) * n_q))
    for a in range(0, g, step):
        boot = np.einsum("bn,gnlq->gbql", weights, s[a: a + step]) / c  # (groups, replicates, n_q, lags)
        z = loglog_fit_rows(lags[mask], boot.reshape(-1, L))[0].reshape(-1, n_boot, n_q)
        with np.errstate(all="ignore"):
            pct = np.percentile if np.isfinite(z).all() else np.nanpercentile
            lo[a: a + step], hi[a: a + step] = pct(z, [2.5, 97.5], axis=1)
    return lo, hi


@dataclass
class BilinearZeta:
    """zeta(q) = s1 q for q <= q_c and s1 q_c + s2 (q - q_c) above (continuous at q_c); arrays per group
    (floats for one)."""

    slope_low: np.ndarray
    slope_high: np.ndarray
    q_c: np.ndarray
    rms: np.ndarray


def bilinear_zeta_rows(q: np.ndarray, z: np.ndarray, n_breaks: int = 401) -> BilinearZeta:
    """Least-squares two-piece line through the origin for every row of z (groups, n_q), the breakpoint
    scanned on a grid of n_breaks values over [min q, max q].

    For breakpoint c the basis is b1 = min(q, c), b2 = max(q - c, 0); the 2x2 normal equations of every
    breakpoint and group are solved at once, and the mean squared residual follows from the same sums,
    (|z|^2 - s1 r1 - s2 r2) / n_q (at the solution s.A.s = s.r), so no (groups x breakpoints x n_q)
    array is formed.  Of breakpoints whose residual is within round-off (1e-12 |z|^2) of the
    least, the first is taken."""
    q, z = np.asarray(q, float), np.atleast_2d(np.asarray(z, float))
    qc = np.linspace(q.min(), q.max(), n_breaks)
    b1, b2 = np.minimum(q, qc[:, None]), np.maximum(q - qc[:, None], 0.0)  # (n_breaks, n_q)
    a11, a12, a22 = (b1 * b1).sum(1), (b1 * b2).sum(1), (b2 * b2).sum(1)
    det = a11 * a22 - a12 * a12
    r1, r2 = z @ b1.T, z @ b2.T  # (groups, n_breaks)
    zz = (z * z).sum(axis=1, keepdims=True)
    one = det <= 1e-12  # the breakpoint at max q: b2 = 0, a one-slope line
    with np.errstate(invalid="ignore", divide="ignore"):
        s1 = (a22 * r1 - a12 * r2) / det
        s2 = (a11 * r2 - a12 * r1) / det
        s1[:, one], s2[:, one] = r1[:, one] / a11[one], 0.0
        # at the least-squares solution s.A.s = s.r, so the residual is |z|^2 - s.r
        msr = np.maximum((zz - s1 * r1 - s2 * r2) / q.size, 0.0)
    msr[~np.isfinite(msr)] = np.inf
    best = np.argmax(msr <= msr.min(axis=1, keepdims=True) + 1e-12 * zz / q.size, axis=1)
    rows = np.arange(z.shape[0])
    finite = np.isfinite(z).all(axis=1)
    pick = np.stack([s1[rows, best], s2[rows, best], qc[best], np.sqrt(msr[rows, best])])
    return BilinearZeta(*np.where(finite, pick, np.nan))


def bilinear_zeta(q: np.ndarray, z: np.ndarray, n_breaks: int = 401) -> BilinearZeta:
    """:func:`bilinear_zeta_rows` for one zeta(q) curve; returns floats."""
    b = bilinear_zeta_rows(q, np.asarray(z, float)[None], n_breaks)
    return BilinearZeta(*(float(getattr(b, f)[0]) for f in ("slope_low", "slope_high", "q_c", "rms")))


def welch_length(n_samples: int, segments: int = 8, shortest: int = 256) -> int:
    """Welch segment length: the largest power of two that gives at least ``segments`` segments (at 50%
    overlap about twice as many), so the lowest resolved frequency is as low as the series allows."""
    return max(min(shortest, n_samples), 1 << max(0, int(np.log2(max(1, n_samples // segments)))))


def spectra(theta: np.ndarray, sample_dt: float, nperseg: int | None = None):
    """Welch spectra of theta(t) and of the angular velocity (finite differences), per angular frequency;
    ``nperseg`` None: :func:`welch_length`.

    Returns (omega, P_theta, P_velocity); omega = 2 pi f."""
    from scipy import signal  # here, not at import: with what it loads, 50 MiB of every run's resident memory

    theta = np.asarray(theta, float)
    nperseg = min(nperseg or welch_length(theta.size), theta.size)
    f, p_theta = signal.welch(theta - theta.mean(), fs=1 / sample_dt, nperseg=nperseg)
    vel = np.diff(theta) / sample_dt
    _, p_vel = signal.welch(vel - vel.mean(), fs=1 / sample_dt, nperseg=min(nperseg, vel.size))
    return 2 * np.pi * f, p_theta, p_vel[: f.size]


def spectral_slope(omega: np.ndarray, power: np.ndarray, lo: float, hi: float) -> float:
    """Least-squares slope of log P against log omega over lo < omega < hi (NaN with fewer than 3 bins)."""
    band = (omega > lo) & (omega < hi) & (power > 0)
    if band.sum() < 3:
        return np.nan
    return float(np.polyfit(np.log(omega[band]), np.log(power[band]), 1)[0])


def local_slopes(omega: np.ndarray, power: np.ndarray, lo: float, hi: float, width: float = 0.5,
                 points_per_decade: int = 10) -> tuple[np.ndarray, np.ndarray]:
    """The spectrum's local log-log slope as a curve: at centres log-spaced ``points_per_decade`` per decade
    over [lo, hi], the least-squares slope of log P against log omega over the ``width`` decades around
    each centre (NaN where fewer than 3 bins).  Returns (centres, slopes)."""
    n = max(2, int(np.ceil(np.log10(hi / lo) * points_per_decade)) + 1)
    centres = np.geomspace(lo, hi, n)
    half = 10 ** (width / 2)
    return centres, np.array([spectral_slope(omega, power, c / half, c * half) for c in centres])


def widest_band(centres: np.ndarray, slopes: np.ndarray, target: float, tolerance: float) -> tuple[float, float]:
    """The widest run of consecutive centres whose local slope is within ``tolerance`` of ``target``:
    (lowest, highest centre) of that run, (nan, nan) if none."""
    ok = np.isfinite(slopes) & (np.abs(slopes - target) <= tolerance)
    best, start = (np.nan, np.nan), None
    for i, good in enumerate(np.append(ok, False)):
        if good and start is None:
            start = i
        elif not good and start is not None:
            if not np.isfinite(best[0]) or centres[i - 1] / centres[start] > best[1] / best[0]:
                best = (float(centres[start]), float(centres[i - 1]))
            start = None
    return best


def lowest_decade(omega: np.ndarray) -> tuple[float, float]:
    """The lowest decade of frequency a Welch spectrum resolves: from twice its frequency spacing (the
    first bin is distorted by the window and the mean removal) to ten times that."""
    d = float(omega[1] - omega[0])
    return 2 * d, 20 * d


@dataclass
class LineSplitting:
    """Two spectral lines near a frequency and their beat (paper Fig. 2 b/f).

    ``omega_1`` <= ``omega_2``: the two strongest local maxima of the angular-velocity spectrum within the
    band (equal when there is one); ``ratio``: the weaker's power over the stronger's (0 for one line);
    ``resolution``: the spectrum's bin spacing; ``beat_period``: the period of the strongest slow
    modulation of the band's amplitude (the Hilbert envelope of the band-passed velocity), to compare with
    2 pi / (omega_2 - omega_1); ``omega``, ``power``: the spectrum inside the band (for a figure)."""

    omega_1: float
    omega_2: float
    ratio: float
    resolution: float
    beat_period: float
    omega: np.ndarray
    power: np.ndarray

    @property
    def splitting(self) -> float:
        return self.omega_2 - self.omega_1

    @property
    def predicted_beat(self) -> float:
        return 2 * np.pi / self.splitting if self.splitting > 0 else np.inf


def line_splitting(theta: np.ndarray, sample_dt: float, centre: float, half_width: float = 0.25,
                   segments: int = 4, min_separation: int = 3) -> LineSplitting:
    """The splitting of the line at ``centre`` (angular frequency) in the spectrum of d theta/dt.

    Welch spectrum of the velocity with ``segments`` segments (resolution 2 pi segments / T); local maxima
    inside centre (1 -+ half_width); the strongest, and the strongest of those at least ``min_separation``
    bins from it.  The beat: the velocity band-passed to that band (FFT mask), its Hilbert envelope, and
    the period of the envelope's periodogram maximum above the lowest four bins (the slow drift)."""
    from scipy import signal  # as in spectra

    vel = np.diff(np.asarray(theta, float)) / sample_dt
    vel = vel - vel.mean()
    n = vel.size
    f, p = signal.welch(vel, fs=1 / sample_dt, nperseg=max(256, n // segments))
    omega = 2 * np.pi * f
    band = np.flatnonzero((omega > centre * (1 - half_width)) & (omega < centre * (1 + half_width)))
    peaks = band[1:-1][(p[band[1:-1]] >= p[band[:-2]]) & (p[band[1:-1]] >= p[band[2:]])]
    if peaks.size == 0:
        return LineSplitting(np.nan, np.nan, np.nan, float(omega[1] - omega[0]), np.nan, omega[band], p[band])
    first = peaks[np.argmax(p[peaks])]
    apart = peaks[np.abs(peaks - first) >= min_separation]
    second = apart[np.argmax(p[apart])] if apart.size else first
    w1, w2 = sorted((float(omega[first]), float(omega[second])))
    ratio = float(p[second] / p[first]) if apart.size else 0.0
    spectrum = np.fft.rfft(vel)
    w = 2 * np.pi * np.fft.rfftfreq(n, sample_dt)
    spectrum[(w < centre * (1 - half_width)) | (w > centre * (1 + half_width))] = 0.0
    envelope = np.abs(signal.hilbert(np.fft.irfft(spectrum, n)))
    env = np.abs(np.fft.rfft(envelope - envelope.mean())) ** 2
    we = 2 * np.pi * np.fft.rfftfreq(n, sample_dt)
    k = 4 + int(np.argmax(env[4:]))
    return LineSplitting(w1, w2, ratio, float(omega[1] - omega[0]), float(2 * np.pi / we[k]), omega[band], p[band])


def series_alpha(theta: np.ndarray, sample_dt: float, window: tuple[float, float], n_lags: int = 24) -> float:
    """alpha from one stored series: the time-averaged MSD <(theta(t0 + t) - theta(t0))^2> over every
    origin, at ``n_lags`` log-spaced lags inside ``window`` (time), fitted by a straight line in log-log.
    An offline check, not the engine's estimator (which accumulates segments in the kernel)."""
    theta = np.asarray(theta, float)
    lags = np.unique(np.round(np.geomspace(window[0], window[1], n_lags) / sample_dt).astype(int))
    lags = lags[(lags >= 1) & (lags < theta.size)]
    if lags.size < 2:
        return np.nan
    msd = np.array([np.mean((theta[k:] - theta[:-k]) ** 2) for k in lags])
    return float(np.polyfit(np.log(lags * sample_dt), np.log(msd), 1)[0])


def held_where(values: np.ndarray, keep: np.ndarray) -> np.ndarray:
    """``values`` held at their last kept sample (``keep`` True), NaN before the first: a series strobed
    only where ``keep`` holds."""
    idx = np.where(keep, np.arange(values.size), -1)
    idx = np.maximum.accumulate(idx)
    out = np.asarray(values, float)[np.maximum(idx, 0)].copy()
    out[idx < 0] = np.nan
    return out
