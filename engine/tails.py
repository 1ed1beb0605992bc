"""The bout-length tail psi(T) ~ T^-(nu+1) from log-binned histograms (SI "Calculating the PDF"),
vectorised over groups: every function takes ``counts`` (groups, n_bins) over ``edges`` (n_bins + 1),
the last bin open to infinity, and treats each row on its own.

* :func:`fit_nu_rows` -- the binned maximum-likelihood exponent above a cutoff (Virkar & Clauset, Ann.
  Appl. Stat. 8, 89 (2014)), its error from the observed Fisher information, and the Kolmogorov-Smirnov
  distance between the fitted and the observed tail.
* :func:`scan_nu_rows` -- that fit at every candidate cutoff (each bin's lower edge), and the cutoff of
  least KS distance (the recipe of Clauset, Shalizi & Newman, SIAM Rev. 51, 661 (2009), in its binned
  form): nu(t_min) is the table a reader needs to see how much the exponent depends on the cutoff.
* :func:`gof_rows` -- the goodness-of-fit p-value of that choice by the semi-parametric bootstrap of
  Clauset et al. (synthetic histograms: the observed body below the cutoff, the fitted power law above,
  each refitted with its own cutoff choice).
* :func:`lognormal_lr_rows` -- Vuong's likelihood-ratio test of the power-law tail against a log-normal
  tail above the same cutoff (positive R favours the power law; p small: the sign is significant).

Own code, not the ``powerlaw`` package (Alstott et al. 2014): that package fits raw samples, and the
kernels keep only a log-binned histogram of bout lengths per trajectory (storing every bout of a
million trajectories would not fit), so the binned likelihoods above are needed.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

NU_BOUNDS = (0.05, 10.0)
NU_ITERATIONS = 60
MIN_TAIL = 50
"""Bouts a candidate cutoff must leave above it (Clauset et al. warn that the KS choice is unreliable
for tails of a few tens of samples); with fewer, the cutoff is not a candidate."""
GOF_REJECT = 0.1
"""A tail whose goodness-of-fit p (:func:`gof_rows`) is below this is ruled out as a power law (Clauset et al.
2009 use 0.1)."""
GOF_ROWS = 20_000
"""Synthetic histograms refitted together in :func:`gof_rows` (bounds its memory: rows x bins x ~10 arrays)."""


def _bins(edges):
    lo, hi = np.asarray(edges[:-1], float), np.asarray(edges[1:], float).copy()
    hi[-1] = np.inf
    return lo, hi


@dataclass
class NuFit:
    """nu of psi(T) ~ T^-(nu+1) above ``t_min`` with its standard error, the bouts above the cutoff and
    the KS distance of the fit; arrays per group (floats for one)."""

    nu: np.ndarray
    nu_err: np.ndarray
    t_min: np.ndarray
    n_tail: np.ndarray
    ks: np.ndarray

    @property
    def levy_alpha(self):
        """The Levy-walk prediction alpha = 3 - nu (valid for 1 < nu < 2)."""
        return 3.0 - self.nu


def _fit_from(lo, hi, counts, start):
    """Binned power-law MLE of every row of counts using bins start[r].. (start (R,) ints).

    P(bin [a, b)) = (a/t0)^-nu - (b/t0)^-nu with t0 the lower edge of the first used bin.  The negative
    log-likelihood -sum n_i log P_i is convex in nu (each term is nu log(a_i/t0) - log(1 - (b_i/a_i)^-nu)),
    so its minimum in NU_BOUNDS is found by safeguarded Newton steps on the derivative (bisection where
    Newton leaves the bracket), to round-off; the error is 1/sqrt(d^2 NLL / d nu^2) (observed Fisher
    information).  Rows with fewer than 5 bouts or fewer than two occupied bins above the cutoff give NaN.
    Returns (nu, err, n_tail, ks, t0)."""
    rows = counts.shape[0]
    start = np.broadcast_to(np.asarray(start), (rows,))
    use = np.arange(lo.size)[None, :] >= start[:, None]
    n = np.where(use, counts, 0.0)
    t0 = lo[np.minimum(start, lo.size - 1)]
    u = np.where(use, np.log(np.maximum(lo[None, :] / t0[:, None], 1.0)), 0.0)
    finite_hi = np.isfinite(hi)[None, :] & use
    v = np.where(finite_hi, np.log(np.where(np.isfinite(hi), hi, 1.0)[None, :] / t0[:, None]), 0.0)
    n_tail = n.sum(axis=1)
    valid = (n_tail >= 5) & ((n > 0).sum(axis=1) >= 2)

    def survival(nu):
        ex = np.exp(-nu[:, None] * u)
        ey = np.where(finite_hi, np.exp(-nu[:, None] * v), 0.0)
        return ex, ey

    def derivatives(nu):
        ex, ey = survival(nu)
        p = np.maximum(ex - ey, 1e-300)
        d1 = -u * ex + v * ey
        d2 = u * u * ex - v * v * ey
        return -(n * d1 / p).sum(axis=1), -(n * (d2 / p - (d1 / p) ** 2)).sum(axis=1)

    left, right = np.full(rows, NU_BOUNDS[0]), np.full(rows, NU_BOUNDS[1])
    nu = np.full(rows, 1.5)
    with np.errstate(all="ignore"):
        for _ in range(NU_ITERATIONS):
            g1, g2 = derivatives(nu)
            left = np.where(g1 < 0, nu, left)
            right = np.where(g1 >= 0, nu, right)
            newton = nu - g1 / g2
            inside = np.isfinite(newton) & (newton >= left) & (newton <= right) & (g2 > 0)
            step = np.where(inside, newton, 0.5 * (left + right))
            done = np.all((np.abs(step - nu) <= 1e-12 * nu) | ~valid)
            nu = step
            if done:
                break
        g1, g2 = derivatives(nu)
        err = np.where(g2 > 0, 1 / np.sqrt(g2), np.nan)
        # KS distance of the tail: the observed and fitted survival at every finite upper edge
        _, ey = survival(nu)
        observed = (n_tail[:, None] - np.cumsum(n, axis=1)) / n_tail[:, None]
        ks = np.where(finite_hi, np.abs(observed - ey), 0.0).max(axis=1)
    bad = ~valid
    return (np.where(bad, np.nan, nu), np.where(bad, np.nan, err), n_tail, np.where(bad, np.nan, ks), t0)


def fit_nu_rows(edges: np.ndarray, counts: np.ndarray, t_min) -> NuFit:
    """Binned power-law MLE above a fixed cutoff ``t_min`` (time; scalar or one per row): the bins whose
    lower edge is >= t_min, t0 the first such edge (see :func:`_fit_from`)."""
    lo, hi = _bins(edges)
    counts = np.atleast_2d(np.asarray(counts, float))
    t_min = np.broadcast_to(np.asarray(t_min, float), (counts.shape[0],))
    start = np.searchsorted(lo, t_min * (1 - 1e-12), side="left")
    if (start >= lo.size).all():
        nan = np.full(counts.shape[0], np.nan)
        return NuFit(nan, nan, nan, np.zeros(counts.shape[0]), nan)
    nu, err, n_tail, ks, t0 = _fit_from(lo, hi, counts, np.minimum(start, lo.size - 1))
    return NuFit(nu, err, t0, n_tail, ks)


def fit_nu(edges: np.ndarray, counts: np.ndarray, t_min: float) -> NuFit:
    """:func:`fit_nu_rows` for one histogram; returns floats."""
    f = fit_nu_rows(edges, np.asarray(counts, float)[None], t_min)
    return NuFit(*(float(np.asarray(getattr(f, k))[0]) for k in ("nu", "nu_err", "t_min", "n_tail", "ks")))


@dataclass
class NuScan:
    """The fit at every candidate cutoff: ``t_min`` (n_bins,) the bins' lower edges; ``nu``, ``nu_err``,
    ``n_tail``, ``ks`` (groups, n_bins), NaN where the cutoff is not a candidate (fewer than
    ``MIN_TAIL`` bouts above it); ``best`` (groups,) the bin of least KS distance (-1: no candidate)."""

    t_min: np.ndarray
    nu: np.ndarray
    nu_err: np.ndarray
    n_tail: np.ndarray
    ks: np.ndarray
    best: np.ndarray

    def chosen(self) -> NuFit:
        """The fit at each group's chosen cutoff (NaN for groups without a candidate)."""
        rows = np.arange(self.best.size)
        b = np.maximum(self.best, 0)
        pick = [np.where(self.best >= 0, x[rows, b], np.nan) for x in (self.nu, self.nu_err, self.n_tail, self.ks)]
        t_min = np.where(self.best >= 0, self.t_min[b], np.nan)
        return NuFit(pick[0], pick[1], t_min, np.where(self.best >= 0, pick[2], 0.0), pick[3])


def scan_nu_rows(edges: np.ndarray, counts: np.ndarray, min_tail: int = MIN_TAIL, first_bin: int = 0) -> NuScan:
    """:func:`_fit_from` with the cutoff at every bin from ``first_bin`` on (loop over cutoffs, vectorised
    over groups; it stops once no group keeps ``min_tail`` bouts above the cutoff), and the cutoff of
    least KS distance per group."""
    lo, hi = _bins(edges)
    counts = np.atleast_2d(np.asarray(counts, float))
    g, k = counts.shape
    out = {name: np.full((g, k), np.nan) for name in ("nu", "nu_err", "n_tail", "ks")}
    above = counts[:, ::-1].cumsum(axis=1)[:, ::-1]  # bouts at and above each bin
    for b in range(first_bin, k):
        rows = np.flatnonzero(above[:, b] >= min_tail)
        if rows.size == 0:
            break
        nu, err, n_tail, ks, _ = _fit_from(lo, hi, counts[rows], np.full(rows.size, b))
        for name, x in zip(("nu", "nu_err", "n_tail", "ks"), (nu, err, n_tail, ks)):
            out[name][rows, b] = x
    ks = np.where(np.isfinite(out["ks"]), out["ks"], np.inf)
    best = np.where(np.isfinite(ks).any(axis=1), np.argmin(ks, axis=1), -1)
    return NuScan(lo, out["nu"], out["nu_err"], out["n_tail"], out["ks"], best)


def _tail_probabilities(lo, hi, nu, t0):
    """P(bin) of the power law above t0 (zero below it), rows (R, n_bins)."""
    with np.errstate(all="ignore"):
        x_lo = np.where(lo[None, :] >= t0[:, None] * (1 - 1e-12), (lo[None, :] / t0[:, None]) ** -nu[:, None], 0.0)
        x_hi = np.where(np.isfinite(hi)[None, :] & (lo[None, :] >= t0[:, None] * (1 - 1e-12)),
                        (np.where(np.isfinite(hi), hi, 1.0)[None, :] / t0[:, None]) ** -nu[:, None], 0.0)
    return np.maximum(x_lo - x_hi, 0.0)


def gof_rows(edges: np.ndarray, counts: np.ndarray, scan: NuScan, n_samples: int = 100, seed: int = 0,
             min_tail: int = MIN_TAIL) -> np.ndarray:
    """Goodness-of-fit p-value of each group's power-law tail (Clauset et al. 2009, sec. 4.1, binned):
    ``n_samples`` synthetic histograms of the group's total bout count, each bout above the cutoff with
    the observed tail fraction and then drawn from the fitted power law, else from the observed body;
    each refitted with its own KS-chosen cutoff.  p is the fraction whose KS distance is at least the
    observed one (p < 0.1: the power law is ruled out).  NaN for groups without a fit."""
    lo, hi = _bins(edges)
    counts = np.atleast_2d(np.asarray(counts, float))
    fit = scan.chosen()
    p = np.full(counts.shape[0], np.nan)
    rows = np.flatnonzero(np.isfinite(fit.nu))
    if rows.size == 0 or n_samples <= 0:
        return p
    rng = np.random.default_rng(seed)
    c, b = counts[rows], scan.best[rows]
    total = c.sum(axis=1)
    tail_p = _tail_probabilities(lo, hi, fit.nu[rows], fit.t_min[rows])
    tail_p /= tail_p.sum(axis=1, keepdims=True)
    body = np.where(np.arange(lo.size)[None, :] < b[:, None], c, 0.0)
    body_n = body.sum(axis=1)
    body_p = np.where(body_n[:, None] > 0, body / np.maximum(body_n, 1)[:, None], 0.0)
    body_p[body_n == 0, 0] = 1.0  # unused (no body bouts to draw), but a valid distribution
    exceed = np.zeros(rows.size)
    per_block = max(1, GOF_ROWS // rows.size)  # samples drawn and refitted together, as rows of one scan
    for first in range(0, n_samples, per_block):
        m = min(per_block, n_samples - first)
        total_m, frac = np.tile(total.astype(np.int64), m), np.tile(fit.n_tail[rows] / total, m)
        n_tail = rng.binomial(total_m, frac)
        synth = rng.multinomial(n_tail, np.tile(tail_p, (m, 1))) + rng.multinomial(total_m - n_tail, np.tile(body_p, (m, 1)))
        ks = scan_nu_rows(edges, synth.astype(float), min_tail).chosen().ks.reshape(m, rows.size)
        exceed += np.where(np.isfinite(ks), ks >= fit.ks[rows], True).sum(axis=0)
    p[rows] = exceed / n_samples
    return p


def _lognormal_nll(mu, log_s, lo, hi, n, t0):
    """Negative log-likelihood of the binned log-normal tail above t0 (mu, log sigma in log-time units,
    log t relative to log t0), rows (R,); and the per-bin log-probabilities (R, n_bins)."""
    from scipy import special  # here, not at import: a run that fits no bouts leaves SciPy unloaded (13 MiB more)

    s = np.exp(log_s)[:, None]
    z_lo = (np.log(np.maximum(lo[None, :] / t0[:, None], 1e-300)) - mu[:, None]) / s
    z_hi = (np.log(np.where(np.isfinite(hi), hi, 1.0)[None, :] / t0[:, None]) - mu[:, None]) / s
    log_sf_lo = special.log_ndtr(-z_lo)
    log_sf_hi = np.where(np.isfinite(hi)[None, :], special.log_ndtr(-z_hi), -np.inf)
    log_norm = special.log_ndtr(mu[:, None] / s)  # survival at t0 (z = -mu / s)
    with np.errstate(all="ignore"):
        log_p = log_sf_lo + np.log1p(-np.exp(log_sf_hi - log_sf_lo)) - log_norm
    log_p = np.where(n > 0, log_p, 0.0)
    return -(n * log_p).sum(axis=1), log_p


def lognormal_lr_rows(edges: np.ndarray, counts: np.ndarray, fit: NuFit, iterations: int = 80):
    """Vuong's test of the fitted power-law tail against a log-normal tail above the same cutoff.

    The log-normal's (mu, log sigma) maximise the binned likelihood, by Levenberg-Marquardt steps with
    a finite-difference gradient and Hessian per group (vectorised).  R = sum_i n_i (log P_i^PL - log
    P_i^LN) over the tail bins; p = erfc(|R| / sqrt(2 n s^2)) with s^2 the variance of the per-bout
    log ratio (Clauset et al. 2009, sec. 5.1).  Returns (R, p); NaN for groups without a fit."""
    from scipy import special  # as in _lognormal_nll

    lo, hi = _bins(edges)
    counts = np.atleast_2d(np.asarray(counts, float))
    g = counts.shape[0]
    R, p = np.full(g, np.nan), np.full(g, np.nan)
    rows = np.flatnonzero(np.isfinite(fit.nu))
    if rows.size == 0:
        return R, p
    t0 = fit.t_min[rows]
    use = lo[None, :] >= t0[:, None] * (1 - 1e-12)
    n = np.where(use, counts[rows], 0.0)
    n_tail = n.sum(axis=1)
    mid = np.log(np.where(np.isfinite(hi), np.sqrt(lo * np.where(np.isfinite(hi), hi, 1.0)), 2 * lo)[None, :] / t0[:, None])
    m0 = (n * mid).sum(axis=1) / n_tail
    s0 = np.sqrt(np.maximum((n * (mid - m0[:, None]) ** 2).sum(axis=1) / n_tail, 0.01))
    x = np.stack([m0, np.log(s0)], axis=1)
    damping = np.full(rows.size, 1e-3)
    h = 1e-4

    def nll(y):
        return _lognormal_nll(np.clip(y[:, 0], -200, 50), np.clip(y[:, 1], -4, 4), lo, hi, n, t0)[0]

    with np.errstate(all="ignore"):
        f = nll(x)
        for _ in range(iterations):
            e = np.eye(2) * h
            fp = np.stack([nll(x + e[i]) for i in range(2)], axis=1)
            fm = np.stack([nll(x - e[i]) for i in range(2)], axis=1)
            grad = (fp - fm) / (2 * h)
            f11 = nll(x + e[0] + e[1])
            hess = np.empty((rows.size, 2, 2))
            hess[:, 0, 0] = (fp[:, 0] - 2 * f + fm[:, 0]) / h**2
            hess[:, 1, 1] = (fp[:, 1] - 2 * f + fm[:, 1]) / h**2
            hess[:, 0, 1] = hess[:, 1, 0] = (f11 - fp[:, 0] - fp[:, 1] + f) / h**2
            lm = hess + damping[:, None, None] * np.abs(np.diagonal(hess, axis1=1, axis2=2)).max(axis=1)[:, None, None] \
                * np.eye(2) + 1e-12 * np.eye(2)
            step = -np.linalg.solve(lm, grad[:, :, None])[:, :, 0]
            step = np.where(np.isfinite(step), step, 0.0)
            trial = x + step
            ft = nll(trial)
            better = ft < f
            x = np.where(better[:, None], trial, x)
            f = np.where(better, ft, f)
            damping = np.where(better, damping / 3, damping * 4)
        _, log_ln = _lognormal_nll(np.clip(x[:, 0], -200, 50), np.clip(x[:, 1], -4, 4), lo, hi, n, t0)
        pl = _tail_probabilities(lo, hi, fit.nu[rows], t0)
        log_pl = np.where(n > 0, np.log(np.maximum(pl / pl.sum(axis=1, keepdims=True), 1e-300)), 0.0)
        ratio = log_pl - log_ln
        r = (n * ratio).sum(axis=1)
        var = (n * (ratio - (r / n_tail)[:, None]) ** 2).sum(axis=1) / n_tail
        R[rows] = r
        p[rows] = np.where(var > 0, special.erfc(np.abs(r) / np.sqrt(2 * n_tail * var)), 1.0)
    return R, p
