"""Fits and estimators on what the kernels accumulated (pure NumPy/SciPy; no Taichi).

Every fit is vectorised over groups (rows): a million initial conditions are fitted in one pass of
array operations, not a Python loop.  The single-group functions are the same code with one row.

* :func:`fit_msd_groups` / :func:`fit_msd` -- alpha and D from sigma^2(t) = 2 D t^alpha (SI
  "Calculating the MSD"), an ordinary least-squares line in log-log over a lag window, with a
  bootstrap confidence interval over trajectories and a check that the two halves of the window agree.
* :func:`zeta` and :func:`bilinear_zeta_rows` / :func:`bilinear_zeta` -- the exponents of the fractional
  moments S_q(t) ~ t^zeta(q) and a two-piece linear fit of zeta(q) (Levy-walk diagnostic, Rebenshtok
  et al., PRL 112, 110601 (2014)); named zeta, not nu: nu is the bout exponent.
* :func:`fit_nu_rows` / :func:`fit_nu` -- the bout-length tail psi(T) ~ T^-(nu+1) by maximum likelihood
  on the binned histogram above a cutoff (own implementation of the binned power-law MLE of Virkar &
  Clauset, Ann. Appl. Stat. 8, 89 (2014)), error from the observed Fisher information.
* :func:`spectra` -- Welch power spectra of theta and of the angular velocity (paper Fig. 2 e-h).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import signal

DEFAULT_WINDOW = (10.0, 500.0)
"""Lag window of the fits (time): above the oscillation period (~5.1) and a tenth of the paper's
segment d = 5000.  The default of the msd and multitau observables' ``window``."""

BOOTSTRAP_BLOCK = 2**24
"""Bootstrap means computed at once at most (groups x replicates x lags), bounding the memory."""


@dataclass(frozen=True)
class FitConfig:
    """Bootstrap of the fits: ``n_boot`` resamples of the trajectories (0: no intervals), ``seed``."""

    n_boot: int = 200
    seed: int = 0


def _window_mask(lags, window):
    lo, hi = window
    return (lags >= lo) & (lags <= hi)


def loglog_fit_rows(t: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares line log v = log(2 D) + alpha log t through every row of ``values`` (R, L) at the
    abscissae ``t`` (L,).  Entries that are not finite or not > 0 are left out of their row; a row
    with fewer than two left gives NaN.  Returns (alpha, D), arrays (R,)."""
    values = np.atleast_2d(values)
    x = np.log(np.asarray(t, float))
    good = np.isfinite(values) & (values > 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        y = np.where(good, np.log(np.where(good, values, 1.0)), 0.0)
    w = good.astype(float)
    n = w.sum(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        xm = (w @ x) / n
        ym = y.sum(axis=1) / n
        dx = np.where(good, x[None, :] - xm[:, None], 0.0)
        slope = (dx * (y - ym[:, None] * w)).sum(axis=1) / (dx * dx).sum(axis=1)
        intercept = ym - slope * xm
    slope = np.where(n >= 2, slope, np.nan)
    return slope, np.where(n >= 2, np.exp(intercept) / 2, np.nan)


@dataclass
class PowerLawFit:
    """sigma^2(t) = 2 D t^alpha on the window, per group (arrays, or floats for one group); interval
    bounds are bootstrap percentiles (95%).  ``alpha_first_half``/``alpha_second_half`` are fits on the
    two halves of the window (in log t)."""

    alpha: np.ndarray
    D: np.ndarray
    alpha_lo: np.ndarray
    alpha_hi: np.ndarray
    D_lo: np.ndarray
    D_hi: np.ndarray
    alpha_first_half: np.ndarray
    alpha_second_half: np.ndarray
    n_lags: int = 0

    @property
    def halves_agree(self):
        """The halves agree when each lies within the bootstrap interval widened by 0.05."""
        lo, hi = self.alpha_lo - 0.05, self.alpha_hi + 0.05
        return (lo <= self.alpha_first_half) & (self.alpha_first_half <= hi) & \
            (lo <= self.alpha_second_half) & (self.alpha_second_half <= hi)

    def row(self, i: int) -> "PowerLawFit":
        """Group i alone, as floats."""
        return PowerLawFit(*(float(np.asarray(getattr(self, f))[i]) for f in
                             ("alpha", "D", "alpha_lo", "alpha_hi", "D_lo", "D_hi", "alpha_first_half",
                              "alpha_second_half")), n_lags=self.n_lags)


def fit_msd_groups(lags: np.ndarray, sums: np.ndarray, counts: np.ndarray, window=DEFAULT_WINDOW,
                   n_boot: int = 200, seed: int = 0) -> PowerLawFit:
    """Fit sigma^2(t) = 2 D t^alpha for g groups of n trajectories each, with a bootstrap over trajectories.

    ``sums`` (g, n, n_lags) are per-trajectory sums of dtheta^2 with ``counts`` terms per lag; a group's
    MSD is the mean over its trajectories / counts.  Each bootstrap replicate resamples the n
    trajectories with replacement (the same n_boot index sets, from ``seed``, for every group) and refits.
    """
    mask = _window_mask(lags, window) & (counts > 0)
    if mask.sum() < 2:
        raise ValueError(f"fit window {window} holds fewer than two lags with data (lags {lags.min():g}..{lags.max():g}); "
                         "run longer or widen the window")
    t, s, c = lags[mask], sums[:, :, mask], counts[mask]
    g, n, L = s.shape
    mean = s.mean(axis=1) / c
    alpha, D = loglog_fit_rows(t, mean)
    half = len(t) // 2
    first = loglog_fit_rows(t[: half + 1], mean[:, : half + 1])[0]
    second = loglog_fit_rows(t[half:], mean[:, half:])[0]
    lo = np.full((4, g), np.nan)
    if n >= 2 and n_boot > 0:
        idx = np.random.default_rng(seed).integers(0, n, (n_boot, n))
        weights = np.zeros((n_boot, n))
        np.add.at(weights, (np.arange(n_boot)[:, None], idx), 1.0)
        weights /= n
        step = max(1, BOOTSTRAP_BLOCK // (n_boot * max(n, L)))
        for a in range(0, g, step):
            boot = np.einsum("bn,gnl->gbl", weights, s[a: a + step]) / c  # (groups, replicates, lags)
            ab, Db = (x.reshape(-1, n_boot) for x in loglog_fit_rows(t, boot.reshape(-1, L)))
            with np.errstate(all="ignore"):
                lo[0:2, a: a + step] = np.nanpercentile(ab, [2.5, 97.5], axis=1)
                lo[2:4, a: a + step] = np.nanpercentile(Db, [2.5, 97.5], axis=1)
    return PowerLawFit(alpha, D, lo[0], lo[1], lo[2], lo[3], first, second, n_lags=int(mask.sum()))


def fit_msd(lags: np.ndarray, sums: np.ndarray, counts: np.ndarray, window=DEFAULT_WINDOW,
            n_boot: int = 200, seed: int = 0) -> PowerLawFit:
    """:func:`fit_msd_groups` for one group: ``sums`` (n_traj, n_lags); returns floats."""
    return fit_msd_groups(lags, sums[None], counts, window, n_boot, seed).row(0)


def zeta(lags: np.ndarray, moments_mean: np.ndarray, window=DEFAULT_WINDOW) -> np.ndarray:
    """zeta(q): log-log slope of S_q on the window, for moments_mean (n_lags, n_q) -> (n_q,), or
    (groups, n_lags, n_q) -> (groups, n_q)."""
    mask = _window_mask(lags, window)
    m = np.asarray(moments_mean)
    rows = np.moveaxis(m[..., mask, :], -1, -2)  # (..., n_q, lags in window)
    return loglog_fit_rows(lags[mask], rows.reshape(-1, rows.shape[-1]))[0].reshape(rows.shape[:-1])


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


@dataclass
class NuFit:
    """Tail exponent nu of psi(T) ~ T^-(nu+1) above t_min, its standard error, and the bouts used;
    arrays per group (floats for one)."""

    nu: np.ndarray
    nu_err: np.ndarray
    t_min: float
    n_tail: np.ndarray

    @property
    def levy_alpha(self):
        """The Levy-walk prediction alpha = 3 - nu (valid for 1 < nu < 2)."""
        return 3.0 - self.nu


NU_BOUNDS = (0.05, 10.0)
NU_ITERATIONS = 60


def fit_nu_rows(edges: np.ndarray, counts: np.ndarray, t_min: float) -> NuFit:
    """Binned power-law MLE for every row of counts (groups, n_bins): P(bin [a, b)) = (a/t0)^-nu - (b/t0)^-nu
    for bins with a >= t_min (t0 the first such edge), the last bin open to infinity.

    The negative log-likelihood -sum_i n_i log P_i is convex in nu (each term is nu log(a_i/t0) -
    log(1 - (b_i/a_i)^-nu)), so its minimum in NU_BOUNDS is found by safeguarded Newton steps on the
    derivative (bisection where Newton leaves the bracket), to round-off; the error is
    1/sqrt(d^2 NLL / d nu^2) there (observed Fisher information).  Groups with fewer than 5 tail bouts
    or fewer than two occupied tail bins give NaN."""
    edges = np.asarray(edges, float)
    counts = np.atleast_2d(np.asarray(counts, float))
    lo, hi = edges[:-1], edges[1:].copy()
    hi[-1] = np.inf
    use = lo >= t_min
    n = counts[:, use]
    a, b = lo[use], hi[use]
    n_tail = n.sum(axis=1)
    valid = (n_tail >= 5) & ((n > 0).sum(axis=1) >= 2)
    if not use.any():
        return NuFit(np.full(counts.shape[0], np.nan), np.full(counts.shape[0], np.nan), float(t_min), n_tail)
    t0 = a[0]
    u = np.log(a / t0)  # log x_i, x = a / t0 >= 1
    v = np.where(np.isinf(b), np.inf, np.log(b / t0))

    def derivatives(nu):
        """d NLL/d nu and d^2 NLL/d nu^2 at nu (groups,)."""
        nu = nu[:, None]
        ex, ey = np.exp(-nu * u), np.where(np.isinf(v), 0.0, np.exp(-nu * np.where(np.isinf(v), 0.0, v)))
        lv = np.where(np.isinf(v), 0.0, v)
        p = np.maximum(ex - ey, 1e-300)
        d1 = -u * ex + lv * ey
        d2 = u * u * ex - lv * lv * ey
        g1 = -(n * d1 / p).sum(axis=1)
        g2 = -(n * (d2 / p - (d1 / p) ** 2)).sum(axis=1)
        return g1, g2

    left = np.full(counts.shape[0], NU_BOUNDS[0])
    right = np.full(counts.shape[0], NU_BOUNDS[1])
    nu = np.full(counts.shape[0], 1.5)
    with np.errstate(all="ignore"):
        for _ in range(NU_ITERATIONS):
            g1, g2 = derivatives(nu)
            left = np.where(g1 < 0, nu, left)
            right = np.where(g1 >= 0, nu, right)
            newton = nu - g1 / g2
            inside = np.isfinite(newton) & (newton > left) & (newton < right) & (g2 > 0)
            step = np.where(inside, newton, 0.5 * (left + right))
            done = np.all((np.abs(step - nu) <= 1e-14 * nu) | ~valid)
            nu = step
            if done:
                break
        g1, g2 = derivatives(nu)
        err = np.where(g2 > 0, 1 / np.sqrt(g2), np.nan)
    return NuFit(np.where(valid, nu, np.nan), np.where(valid, err, np.nan), float(t0), n_tail)


def fit_nu(edges: np.ndarray, counts: np.ndarray, t_min: float) -> NuFit:
    """:func:`fit_nu_rows` for one histogram; returns floats."""
    f = fit_nu_rows(edges, np.asarray(counts, float)[None], t_min)
    return NuFit(float(f.nu[0]), float(f.nu_err[0]), f.t_min, int(f.n_tail[0]))


def spectra(theta: np.ndarray, sample_dt: float, nperseg: int = 4096):
    """Welch spectra of theta(t) and of the angular velocity (finite differences), per angular frequency.

    Returns (omega, P_theta, P_velocity); omega = 2 pi f."""
    theta = np.asarray(theta, float)
    nperseg = min(nperseg, theta.size)
    f, p_theta = signal.welch(theta - theta.mean(), fs=1 / sample_dt, nperseg=nperseg)
    vel = np.diff(theta) / sample_dt
    _, p_vel = signal.welch(vel - vel.mean(), fs=1 / sample_dt, nperseg=min(nperseg, vel.size))
    return 2 * np.pi * f, p_theta, p_vel[: f.size]
