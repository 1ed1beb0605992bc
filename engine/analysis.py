"""Fits and estimators on what the kernels accumulated (pure NumPy/SciPy; no Taichi).

* :func:`fit_msd` -- alpha and D from sigma^2(t) = 2 D t^alpha (SI "Calculating the MSD"), an ordinary
  least-squares line in log-log over a lag window, with a bootstrap confidence interval over
  trajectories and a check that the two halves of the window agree.
* :func:`zeta` and :func:`bilinear_zeta` -- the exponents of the fractional moments
  S_q(t) ~ t^zeta(q) and a two-piece linear fit of zeta(q) (Levy-walk diagnostic, Rebenshtok et al.,
  PRL 112, 110601 (2014)); named zeta, not nu: nu is the bout exponent.
* :func:`fit_nu` -- the bout-length tail psi(T) ~ T^-(nu+1) by maximum likelihood on the binned
  histogram above a cutoff (own implementation of the binned power-law MLE of Virkar & Clauset, Ann.
  Appl. Stat. 8, 89 (2014)), error from the observed Fisher information.
* :func:`spectra` -- Welch power spectra of theta and of the angular velocity (paper Fig. 2 e-h).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import optimize, signal

DEFAULT_WINDOW = (10.0, 500.0)
"""Lag window of the fits (time): above the oscillation period (~5.1) and a tenth of the paper's
segment d = 5000.  The default of the msd and multitau observables' ``window``."""


@dataclass
class PowerLawFit:
    """sigma^2(t) = 2 D t^alpha on the window; interval bounds are bootstrap percentiles (95%).
    ``alpha_first_half``/``alpha_second_half`` are fits on the two halves of the window (in log t)."""

    alpha: float
    D: float
    alpha_lo: float = np.nan
    alpha_hi: float = np.nan
    D_lo: float = np.nan
    D_hi: float = np.nan
    alpha_first_half: float = np.nan
    alpha_second_half: float = np.nan
    n_lags: int = 0

    @property
    def halves_agree(self) -> bool:
        """The halves agree when each lies within the bootstrap interval widened by 0.05."""
        lo, hi = self.alpha_lo - 0.05, self.alpha_hi + 0.05
        return bool(lo <= self.alpha_first_half <= hi and lo <= self.alpha_second_half <= hi)


def _window_mask(lags, window):
    lo, hi = window
    return (lags >= lo) & (lags <= hi)


def _loglog_fit(lags, values):
    good = np.isfinite(values) & (values > 0)
    if good.sum() < 2:
        return np.nan, np.nan
    slope, intercept = np.polyfit(np.log(lags[good]), np.log(values[good]), 1)
    return slope, np.exp(intercept) / 2


def fit_msd(lags: np.ndarray, sums: np.ndarray, counts: np.ndarray, window=DEFAULT_WINDOW,
            n_boot: int = 200, seed: int = 0) -> PowerLawFit:
    """Fit sigma^2(t) = 2 D t^alpha with bootstrap over trajectories.

    ``sums`` (n_traj, n_lags) are per-trajectory sums of dtheta^2 with ``counts`` terms per lag; the
    ensemble MSD is sum over trajectories / (n_traj * counts).  Each bootstrap replicate resamples the
    trajectories with replacement and refits.
    """
    mask = _window_mask(lags, window) & (counts > 0)
    if mask.sum() < 2:
        raise ValueError(f"fit window {window} holds fewer than two lags with data (lags {lags.min():g}..{lags.max():g}); "
                         "run longer or widen the window")
    t, s, c = lags[mask], sums[:, mask], counts[mask]
    n = s.shape[0]
    alpha, D = _loglog_fit(t, s.mean(axis=0) / c)
    half = len(t) // 2
    first = _loglog_fit(t[: half + 1], s[:, : half + 1].mean(axis=0) / c[: half + 1])[0]
    second = _loglog_fit(t[half:], s[:, half:].mean(axis=0) / c[half:])[0]
    fit = PowerLawFit(alpha=alpha, D=D, alpha_first_half=first, alpha_second_half=second, n_lags=int(mask.sum()))
    if n >= 2 and n_boot > 0:
        rng = np.random.default_rng(seed)
        boots = np.array([_loglog_fit(t, s[rng.integers(0, n, n)].mean(axis=0) / c) for _ in range(n_boot)])
        fit.alpha_lo, fit.alpha_hi = np.nanpercentile(boots[:, 0], [2.5, 97.5])
        fit.D_lo, fit.D_hi = np.nanpercentile(boots[:, 1], [2.5, 97.5])
    return fit


def zeta(lags: np.ndarray, moments_mean: np.ndarray, window=DEFAULT_WINDOW) -> np.ndarray:
    """zeta(q) for each column of moments_mean (n_lags, n_q): log-log slope on the window."""
    mask = _window_mask(lags, window)
    return np.array([_loglog_fit(lags[mask], moments_mean[mask, j])[0] for j in range(moments_mean.shape[1])])


@dataclass
class BilinearZeta:
    """zeta(q) = s1 q for q <= q_c and s1 q_c + s2 (q - q_c) above (continuous at q_c)."""

    slope_low: float
    slope_high: float
    q_c: float
    rms: float


def bilinear_zeta(q: np.ndarray, z: np.ndarray, n_breaks: int = 401) -> BilinearZeta:
    """Least-squares two-piece line through the origin, the breakpoint scanned on a grid of n_breaks
    values over [min q, max q]; the 2x2 normal equations of every breakpoint are solved at once."""
    q, z = np.asarray(q, float), np.asarray(z, float)
    qc = np.linspace(q.min(), q.max(), n_breaks)[:, None]
    b1, b2 = np.minimum(q, qc), np.maximum(q - qc, 0.0)  # (n_breaks, n_q)
    a11, a12, a22 = (b1 * b1).sum(1), (b1 * b2).sum(1), (b2 * b2).sum(1)
    r1, r2 = (b1 * z).sum(1), (b2 * z).sum(1)
    det = a11 * a22 - a12 * a12
    with np.errstate(invalid="ignore", divide="ignore"):
        s1 = np.where(det > 1e-12, (a22 * r1 - a12 * r2) / det, r1 / a11)
        s2 = np.where(det > 1e-12, (a11 * r2 - a12 * r1) / det, 0.0)
    rms = np.sqrt(np.mean((b1 * s1[:, None] + b2 * s2[:, None] - z) ** 2, axis=1))
    best = int(np.nanargmin(rms))
    return BilinearZeta(float(s1[best]), float(s2[best]), float(qc[best, 0]), float(rms[best]))


@dataclass
class NuFit:
    """Tail exponent nu of psi(T) ~ T^-(nu+1) above t_min, its standard error, and the bouts used."""

    nu: float
    nu_err: float
    t_min: float
    n_tail: int

    @property
    def levy_alpha(self) -> float:
        """The Levy-walk prediction alpha = 3 - nu (valid for 1 < nu < 2)."""
        return 3.0 - self.nu


def fit_nu(edges: np.ndarray, counts: np.ndarray, t_min: float) -> NuFit:
    """Binned power-law MLE: P(bin [a, b)) = (a^-nu - b^-nu) / t0^-nu for bins with a >= t_min = t0, the
    last bin open to infinity.  Maximises sum_i n_i log P_i over nu in (0.05, 10)."""
    edges, counts = np.asarray(edges, float), np.asarray(counts, float)
    lo, hi = edges[:-1], edges[1:].copy()
    hi[-1] = np.inf
    use = lo >= t_min
    n, a, b = counts[use], lo[use], hi[use]
    keep = n > 0
    if n.sum() < 5 or keep.sum() < 2:
        return NuFit(np.nan, np.nan, float(t_min), int(n.sum()))
    t0 = a[0]

    def nll(nu):
        p = ((a / t0) ** -nu - np.where(np.isinf(b), 0.0, (b / t0) ** -nu))
        return -np.sum(n[keep] * np.log(np.maximum(p[keep], 1e-300)))

    res = optimize.minimize_scalar(nll, bounds=(0.05, 10.0), method="bounded", options={"xatol": 1e-8})
    h = 1e-4 * max(res.x, 1.0)
    curvature = (nll(res.x + h) - 2 * nll(res.x) + nll(res.x - h)) / h**2
    err = 1 / np.sqrt(curvature) if curvature > 0 else np.nan
    return NuFit(float(res.x), float(err), float(t0), int(n.sum()))


def spectra(theta: np.ndarray, sample_dt: float, nperseg: int = 4096):
    """Welch spectra of theta(t) and of the angular velocity (finite differences), per angular frequency.

    Returns (omega, P_theta, P_velocity); omega = 2 pi f."""
    theta = np.asarray(theta, float)
    nperseg = min(nperseg, theta.size)
    f, p_theta = signal.welch(theta - theta.mean(), fs=1 / sample_dt, nperseg=nperseg)
    vel = np.diff(theta) / sample_dt
    _, p_vel = signal.welch(vel - vel.mean(), fs=1 / sample_dt, nperseg=min(nperseg, vel.size))
    return 2 * np.pi * f, p_theta, p_vel[: f.size]


@dataclass(frozen=True)
class FitConfig:
    """Bootstrap of the fits: ``n_boot`` resamples of the trajectories (0: no intervals), ``seed``."""

    n_boot: int = 200
    seed: int = 0
