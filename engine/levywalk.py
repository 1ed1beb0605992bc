"""Bout by bout: what the Levy-walk relation alpha = 3 - nu assumes, measured on a kept theta1 series.

The relation (paper Fig. "Levy"; Zaburdaev, Denisov & Klafter, Rev. Mod. Phys. 87, 483 (2015)) is that of
a *renewal* Levy walk: bout durations tau drawn independently from psi(tau) ~ tau^-(1+nu), every bout at
one speed.  A kept series tells whether the rotation is such a walk:

* :func:`bout_sequence` -- the bouts of one series (durations and signed angle changes between turning
  points, by the bouts observer's definition: engine.observables.bouts.turning_points);
* :func:`speed_exponent` -- the bout speed |dtheta| / tau against tau: the median speed per octave of
  tau (:func:`octave_speeds`) and the exponent beta of v(tau) ~ tau^beta fitted to those medians, with
  a bootstrap interval;
* :func:`successive_correlation` -- Spearman's rho of successive bouts' durations, with its p-value;
* :func:`skeleton`, :func:`shuffled`, :func:`renewal` -- the walk rebuilt from its bouts (straight
  lines between turning points), the same bouts in random order, and renewal walks of the measured
  durations moving at the measured speed law v(tau) or at one (root-mean-square) speed;
* :func:`levy_alpha` -- the MSD exponent of a Levy walk whose speed grows like tau^beta,
  alpha = 3 - nu + 2 beta (derived in docs/statistics.md), clipped to the ballistic and diffusive ends;
* :func:`diagnose` -- all of these for one series, as one row of numbers.

alpha of the rebuilt walks is :func:`engine.analysis.series_alpha` (time-averaged MSD over every
origin) on the same fit window for all of them, so their differences isolate what each rebuild removes:
shuffling removes the correlation between bouts and keeps each bout's speed; the renewal walk keeps
only the speed law; the one-speed walk removes that too.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import stats

from . import tails
from .analysis import series_alpha
from .observables.bouts import bout_bin, bout_bin_edges, turning_points

MIN_PER_OCTAVE = 10
"""Bouts an octave of durations needs for its median speed to enter the fit of beta."""


@dataclass
class BoutSequence:
    """Completed bouts in time order: ``start`` (time of the turning point that opens each), ``length``
    (tau, time) and ``change`` (signed angle change; successive bouts alternate in sign)."""

    start: np.ndarray
    length: np.ndarray
    change: np.ndarray

    @property
    def speed(self) -> np.ndarray:
        return np.abs(self.change) / self.length

    def __len__(self) -> int:
        return int(self.length.size)


def bout_sequence(theta: np.ndarray, sample_dt: float, window: float) -> BoutSequence:
    """The completed bouts of one series ``theta`` (samples 0..n at spacing ``sample_dt``; sample 0 the
    initial angle), smoothed over ``window`` (time) as the bouts observer does.  The angle change of a
    bout is that of theta between its two turning points."""
    theta = np.asarray(theta, float)
    width = max(1, round(window / sample_dt))
    turns = turning_points(theta, width)
    if turns.size < 2:
        empty = np.zeros(0)
        return BoutSequence(empty, empty, empty)
    turns = refined_turns(theta, turns, width)
    return BoutSequence(turns[:-1] * sample_dt, np.diff(turns) * sample_dt, np.diff(theta[turns]))


def refined_turns(theta: np.ndarray, turns: np.ndarray, width: int) -> np.ndarray:
    """Each turning point moved to the extremum of theta's centred moving average (over ``width``
    samples) within ``width`` samples of it: the observer places a turn at a block centre, up to half a
    block from the extremum, which shortens the angle change of a bout more than its duration and makes
    short bouts read slow (a spurious beta > 0 of order width / tau)."""
    smooth = np.convolve(theta, np.ones(width) / width, mode="same")
    out = turns.copy()
    for k, i in enumerate(turns):
        lo, hi = max(0, i - width), min(theta.size, i + width + 1)
        nxt = turns[k + 1] if k + 1 < turns.size else None
        prv = turns[k - 1] if k > 0 else None
        rising = smooth[i] > smooth[prv] if prv is not None else smooth[i] > smooth[nxt] if nxt is not None else True
        seg = smooth[lo:hi]
        out[k] = lo + int(np.argmax(seg) if rising else np.argmin(seg))
    return np.unique(np.maximum.accumulate(out))  # two turns moved onto one sample: that bout is gone


def octave_speeds(length: np.ndarray, speed: np.ndarray, min_length: float = 0.0, min_count: int = MIN_PER_OCTAVE,
                  statistic=np.median) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per octave of duration [2^k, 2^(k+1)) at or above ``min_length``: the geometric-mean duration,
    ``statistic`` of the speeds (default the median) and the count; octaves with fewer than ``min_count``
    bouts left out."""
    keep = (length >= min_length) & (length > 0) & np.isfinite(speed)
    length, speed = length[keep], speed[keep]
    if length.size == 0:
        return np.zeros(0), np.zeros(0), np.zeros(0, int)
    octave = np.floor(np.log2(length)).astype(int)
    rows = [(np.exp(np.mean(np.log(length[octave == k]))), statistic(speed[octave == k]), int((octave == k).sum()))
            for k in np.unique(octave) if (octave == k).sum() >= min_count]
    if not rows:
        return np.zeros(0), np.zeros(0), np.zeros(0, int)
    t, v, n = (np.array(c) for c in zip(*rows))
    return t, v, n


def _beta(length, speed, min_length, min_count):
    t, v, _ = octave_speeds(length, speed, min_length, min_count)
    ok = v > 0
    if ok.sum() < 3:
        return np.nan
    return float(np.polyfit(np.log(t[ok]), np.log(v[ok]), 1)[0])


def speed_exponent(seq: BoutSequence, min_length: float = 0.0, n_boot: int = 200, seed: int = 0,
                   min_count: int = MIN_PER_OCTAVE) -> tuple[float, float, float]:
    """beta of v(tau) ~ tau^beta: least-squares slope of log(median speed per octave) on log(duration),
    bouts of at least ``min_length``, octaves with at least ``min_count`` bouts (at least three octaves);
    a 95% bootstrap interval over bouts.  (beta, lo, hi); NaN where too few octaves."""
    beta = _beta(seq.length, seq.speed, min_length, min_count)
    if not np.isfinite(beta):
        return np.nan, np.nan, np.nan
    rng = np.random.default_rng(seed)
    boot = []
    for _ in range(n_boot):
        i = rng.integers(0, len(seq), len(seq))
        boot.append(_beta(seq.length[i], seq.speed[i], min_length, min_count))
    lo, hi = np.nanpercentile(boot, [2.5, 97.5])
    return beta, float(lo), float(hi)


def successive_correlation(values: np.ndarray) -> tuple[float, float]:
    """Spearman's rho between successive entries (x_k, x_{k+1}) and its two-sided p-value against
    independence; (NaN, NaN) with fewer than 10 pairs."""
    values = np.asarray(values, float)
    if values.size < 11:
        return np.nan, np.nan
    rho, p = stats.spearmanr(values[:-1], values[1:])
    return float(rho), float(p)


def skeleton(length: np.ndarray, change: np.ndarray, sample_dt: float, duration: float | None = None) -> np.ndarray:
    """The walk of straight lines between turning points: theta at samples 0, sample_dt, ... up to
    ``duration`` (default: the bouts' total), starting at 0; the bouts follow one another from t = 0."""
    ends = np.concatenate([[0.0], np.cumsum(length)])
    angle = np.concatenate([[0.0], np.cumsum(change)])
    duration = ends[-1] if duration is None else min(duration, ends[-1])
    t = np.arange(int(duration / sample_dt) + 1) * sample_dt
    return np.interp(t, ends, angle)


def shuffled(seq: BoutSequence, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """The bouts (duration, |change|) in a random order, signs alternating as the walk's do."""
    order = rng.permutation(len(seq))
    return seq.length[order], _alternate(np.abs(seq.change[order]), seq.change[0] if len(seq) else 1.0)


def rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x))))


def speed_law(seq: BoutSequence, min_count: int = MIN_PER_OCTAVE, beyond: float = 0.0):
    """v(tau): the root-mean-square bout speed per octave of duration (:func:`octave_speeds`; the MSD is
    quadratic in the speed, so a walk at v(tau) keeps the MSD's weight of each octave), interpolated
    linearly in log-log, held constant below the first octave and continued as tau^beyond above the
    last (the few longest bouts, too few for an octave of their own, dominate the MSD)."""
    t, v, _ = octave_speeds(seq.length, seq.speed, 0.0, min_count, statistic=rms)
    ok = v > 0
    if not ok.any():
        one = rms(seq.speed)
        return lambda tau: np.full(np.shape(tau), one)
    lt, lv = np.log(t[ok]), np.log(v[ok])
    beyond = beyond if np.isfinite(beyond) else 0.0
    return lambda tau: np.exp(np.interp(np.log(tau), lt, lv) + beyond * np.clip(np.log(tau) - lt[-1], 0, None))


def renewal(seq: BoutSequence, rng: np.random.Generator, one_speed: bool = False,
            beyond: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """A renewal walk from the measured bouts: their durations in a random order (a permutation, not
    draws with replacement, which would often miss the few longest bouts that dominate a heavy-tailed
    walk), each moving at the measured speed law v(tau) (:func:`speed_law`), or with ``one_speed`` at the
    bouts' root-mean-square speed (the Levy walk of the relation alpha = 3 - nu).  Returns (durations, changes),
    signs alternating."""
    length = seq.length[rng.permutation(len(seq))]
    speed = np.full(length.size, rms(seq.speed)) if one_speed else speed_law(seq, beyond=beyond)(length)
    return length, _alternate(speed * length, 1.0)


def _alternate(magnitude: np.ndarray, first_sign: float) -> np.ndarray:
    sign = np.where(np.arange(magnitude.size) % 2 == 0, 1.0, -1.0) * np.sign(first_sign or 1.0)
    return magnitude * sign


def levy_alpha(nu, beta=0.0):
    """MSD exponent of a Levy walk with bout tail psi(tau) ~ tau^-(1+nu) and speed v(tau) ~ tau^beta:
    3 - nu + 2 beta for 1 + 2 beta < nu < 2 + 2 beta, 2 (ballistic) below, 1 (diffusive) above
    (docs/statistics.md).  beta = 0 is the paper's alpha = 3 - nu."""
    return np.clip(3.0 - np.asarray(nu, float) + 2.0 * np.asarray(beta, float), 1.0, 2.0)


def tail_nu(seq: BoutSequence, block: float, n_bins: int = 80) -> tails.NuFit:  # floats, one series
    """nu of the series' own bouts: the observer's log bins (in smoothing blocks of ``block`` time) and
    least-KS cutoff from two blocks on (engine.tails), so it can be set beside beta from the same bouts."""
    blocks = np.maximum(1, np.floor(seq.length / block * (1 + 1e-12))).astype(int)  # bin [n, n + 1) blocks holds n
    counts = np.bincount([min(bout_bin(int(b)), n_bins - 1) for b in blocks], minlength=n_bins)[None].astype(float)
    edges = bout_bin_edges(n_bins) * block
    first = int(np.searchsorted(edges[:-1], 2 * block * (1 - 1e-12)))
    f = tails.scan_nu_rows(edges, counts, first_bin=first).chosen()
    return tails.NuFit(*(float(np.asarray(getattr(f, k))[0]) for k in ("nu", "nu_err", "t_min", "n_tail", "ks")))


@dataclass
class Diagnosis:
    """One series' bout-by-bout numbers (NaN where a quantity could not be formed)."""

    n_bouts: int
    nu: float
    nu_t_min: float
    beta: float
    beta_lo: float
    beta_hi: float
    beta_tail: float
    rho_length: float
    rho_length_p: float
    alpha_series: float
    alpha_skeleton: float
    alpha_shuffled: float
    alpha_renewal: float
    alpha_one_speed: float

    @property
    def levy(self) -> float:
        """3 - nu (the paper's relation)."""
        return float(levy_alpha(self.nu))

    @property
    def levy_speed(self) -> float:
        """3 - nu + 2 beta, beta of the tail's bouts (those above nu's cutoff)."""
        return float(levy_alpha(self.nu, self.beta_tail))


def diagnose(theta: np.ndarray, sample_dt: float, window: float, fit_window: tuple[float, float],
             shuffles: int = 4, seed: int = 0) -> Diagnosis:
    """The bouts of one series and what they say about the Levy-walk relation: nu of its own bouts,
    beta over all bouts and over the tail (bouts at or above nu's cutoff), Spearman's rho of successive
    durations, and alpha on ``fit_window`` of the series (from its first turning point to its last: the
    censored first and last bouts left out, as in the rebuilds), of its skeleton, of the skeleton with its bouts
    shuffled and of the renewal walks from its bouts (means over ``shuffles`` permutations)."""
    seq = bout_sequence(theta, sample_dt, window)
    nan = np.nan
    if len(seq) < 20:
        return Diagnosis(len(seq), *([nan] * 13))
    rng = np.random.default_rng(seed)
    fit = tail_nu(seq, max(1, round(window / sample_dt)) * sample_dt)
    beta, lo, hi = speed_exponent(seq, seed=seed)
    beta_tail = _beta(seq.length, seq.speed, fit.t_min if np.isfinite(fit.t_min) else 0.0, MIN_PER_OCTAVE)
    rho, p = successive_correlation(seq.length)
    duration = float(seq.length.sum())
    first = int(round(seq.start[0] / sample_dt))  # the series over the completed bouts only, as the rebuilds
    last = first + int(round(duration / sample_dt))

    def alpha(length, change):
        return series_alpha(skeleton(length, change, sample_dt, duration), sample_dt, fit_window)

    mean = lambda make: float(np.nanmean([alpha(*make()) for _ in range(shuffles)]))  # noqa: E731
    return Diagnosis(len(seq), float(fit.nu), float(fit.t_min), beta, lo, hi, beta_tail, rho, p,
                     series_alpha(theta[first:last + 1], sample_dt, fit_window), alpha(seq.length, seq.change),
                     mean(lambda: shuffled(seq, rng)), mean(lambda: renewal(seq, rng, beyond=beta_tail)),
                     mean(lambda: renewal(seq, rng, one_speed=True)))
