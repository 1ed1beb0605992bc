"""Time against ensemble averages: the time-averaged MSD of each trajectory, the ensemble MSD from the
start, their ratio and the ergodicity-breaking parameter (docs/statistics.md, "Ergodicity").

For each trajectory i the kernel keeps (engine.kernels.observers.Composite of MultiTauMoments and
OriginDisplacements, seeing theta every ``stride``), on the multiple-tau lag grid of
engine.observables.multitau (lags 1..p strides, then p/2 per octave up to p 2^(levels-1)):

* the time-averaged MSD  delta_i^2(D) = sum over origins t of (theta(t + D) - theta(t))^2 / (their number),
  the origins every 2^h strides at level h (decimation: every displacement exact, about T / 2^h origins);
* the displacement from the start, theta_i(D) - theta_i(0).

Per group of n trajectories and lag D (table ``ergodicity``):

* ``eamsd`` = <(theta(D) - theta(0))^2>, the ensemble MSD from t = 0;
* ``tamsd`` = <delta^2(D)>, the mean time-averaged MSD, and ``ratio`` = tamsd / eamsd (1 for an ergodic
  process; weak ergodicity breaking moves it);
* ``eb`` = <(delta^2)^2> / <delta^2>^2 - 1, the ergodicity-breaking parameter (Rytov, Burov et al.;
  Metzler, Jeon, Cherstvy & Barkai 2014, eq. 33): 4 D / (3 T) for Brownian motion at D << T (Deng &
  Barkai 2009), 0 for a deterministic line, of order 1 where single trajectories do not self-average;
  ``eb_brownian`` is that reference;
* 95% bootstrap intervals of ``ratio`` and ``eb`` over the trajectories (``_lo``, ``_hi``; the same
  resamples as alpha's, engine.analysis.bootstrap_weights); ``kurtosis`` = <x^4> / <x^2>^2 of the
  displacement from the start (3 for a Gaussian propagator).

Trajectories table: ``alpha_ta``, the log-log slope of the trajectory's own TAMSD on ``window`` (the
scatter of single-trajectory exponents).  Summary: its median and 16% / 84% quantiles over the group
(``alpha_ta``, ``alpha_ta_q16``, ``alpha_ta_q84``), and at the lag closest to the window's end
``eb_window`` and ``ta_ea_ratio`` with their intervals.

Ageing (``ages``, off by default): the ensemble MSD also from later starts t_a, <(theta(t_a + D) -
theta(t_a))^2> (engine.kernels.observers.OriginDisplacements at age t_a), table ``ageing``: a process in
equilibrium does not age (the MSD from t_a is the one from 0); a walk started out of equilibrium
approaches the TAMSD as t_a grows.
"""
from __future__ import annotations

from typing import ClassVar

import numpy as np
import pandas as pd
from pydantic import Field, model_validator

from .. import analysis
from ..analysis import default_window
from .base import Observable, Readout, nan_reduce, whole_samples
from .moments import check_window
from .multitau import MultiTauConfig


class ErgodicityConfig(Observable):
    """The multiple-tau grid on theta every ``stride`` (time; a whole number of sample intervals): ``p``
    (even) lags per level, ``levels`` octaves, lags up to p 2^(levels-1) strides; and the ``window``
    (time) of the single-trajectory exponents alpha_ta.  The stride sets the cost (the grid's work per
    point is about 1.5 p lag updates) and the shortest lag; the default, one time unit, is 1/250 of the
    default window's start."""

    name: ClassVar[str] = "ergodicity"
    quiet_when_off: ClassVar[bool] = True
    stride: float = Field(default=1.0, gt=0, description="time between the points the grid sees")
    p: int = Field(default=8, ge=2, le=64)
    levels: int = Field(default=17, ge=1, le=30)
    window: tuple[float, float] = Field(default=default_window(5000.0), description="fit window of alpha_ta (time)")
    propagator_lags: tuple[float, ...] = Field(default=(10.0, 100.0, 1000.0), max_length=8,
                                               description="lags (time) of the increment histograms; each is "
                                                           "taken at the nearest lag of the grid")
    bins: int = Field(default=96, ge=8, le=1024, description="bins of each increment histogram")
    speeds: tuple[float, float] = Field(default=(1e-2, 3.0), description="(u0, u_max): the histograms' speed scale "
                                        "u = increment / lag, bins uniform in asinh(u / u0) over |u| <= u_max")
    ages: tuple[float, ...] = Field(default=(), max_length=4, description="ageing: the ensemble MSD also from these "
                                    "later starts t_a (time; each rounded to the stride)")
    quiet_defaults: ClassVar[tuple[str, ...]] = ("ages",)

    @model_validator(mode="after")
    def _check(self):
        check_window(self.window)
        if self.p % 2:
            raise ValueError(f"p must be even; got {self.p}")
        if not 0 < self.speeds[0] < self.speeds[1]:
            raise ValueError(f"speeds must be 0 < u0 < u_max; got {list(self.speeds)}")
        if any(t <= 0 for t in self.propagator_lags):
            raise ValueError("propagator_lags must be > 0")
        if any(t <= 0 for t in self.ages) or len(set(self.ages)) < len(self.ages):
            raise ValueError(f"ages must be distinct and > 0 (time); got {list(self.ages)}")
        return self

    def grid(self) -> MultiTauConfig:
        """The lag grid and the TAMSD, as a multiple-tau config at q = 2."""
        return MultiTauConfig(p=self.p, levels=self.levels, moments=(2.0,), window=self.window)

    def lags(self) -> np.ndarray:
        """The lags in strides, in column order (the multiple-tau grid's)."""
        return np.array([lag for lag, _ in self.grid().lag_table()])

    def stride_samples(self, sample_dt: float) -> int:
        return whole_samples("ergodicity.stride", self.stride, sample_dt)

    def histogram_lags(self, sample_dt: float) -> list[tuple[int, int]]:
        """(i, h) of each propagator lag: the grid lag i 2^h strides (i <= p, at level h) nearest in log,
        each once."""
        step = self.stride_samples(sample_dt) * sample_dt
        table = self.grid().lag_table()
        out = []
        for t in self.propagator_lags:
            lag, h = min(table, key=lambda lh: abs(np.log(lh[0] * step / t)))
            if (lag >> h, h) not in out:
                out.append((lag >> h, h))
        return out

    def resolved(self, sample_dt):
        step = self.stride_samples(sample_dt) * sample_dt
        return super().resolved(sample_dt) | {"lags": sorted(float(x) * step for x in self.lags()),
                                              "origins": f"every 2^h x {step:g} at level h (multiple-tau decimation)"}

    def age_points(self, sample_dt: float) -> list[int]:
        """Each age in points of the grid (strides), at least 1."""
        step = self.stride_samples(sample_dt) * sample_dt
        return [max(1, round(t / step)) for t in self.ages]

    def check_run(self, duration, sample_dt, observe):
        from .base import lags_in_window

        late = [t for t in self.ages if t >= duration]
        if late:
            raise ValueError(f"ergodicity.ages {late} reach the end of the run (integrate.duration = {duration:g}): "
                             "an age must leave lags after it")

        lags = self.lags() * self.stride_samples(sample_dt) * sample_dt
        lags_in_window("ergodicity.window", lags[lags <= duration * (1 + 1e-12)], self.window)

    def build(self, sample_dt, params):
        from ..kernels.observers import Composite, IncrementHistograms, OriginDisplacements

        grid = self.grid().build(sample_dt, params)
        hist = IncrementHistograms(grid, self.histogram_lags(sample_dt), self.stride_samples(sample_dt) * sample_dt,
                                   self.bins, *self.speeds)
        aged = tuple(OriginDisplacements(self.p, self.levels, a) for a in self.age_points(sample_dt))
        return Composite((hist, grid, OriginDisplacements(self.p, self.levels), *aged),  # hist first: it reads the rings
                         self.stride_samples(sample_dt))

    def readout(self, kernel, acc, result, sample_dt):
        samples = result.samples // kernel.stride  # the points the grid saw, after the origin
        table = self.grid().lag_table()
        lags = np.array([lag for lag, _ in table])
        level = np.array([h for _, h in table])
        hist, grid, origin, *aged = kernel.inners
        start = grid.offset + grid.levels * grid.p
        counts = np.maximum((samples >> level) - (lags >> level) + 1, 0)
        with np.errstate(invalid="ignore", divide="ignore"):
            tamsd = acc[:, start: start + len(lags)] / counts
        disp = acc[:, origin.offset + 1: origin.offset + 1 + len(lags)]
        kept = np.flatnonzero(lags <= samples)  # the lags the run reached, in column order (increasing)
        step = kernel.stride * sample_dt
        counts = acc[:, hist.offset: hist.offset + hist.n_columns].reshape(-1, len(hist.lags), hist.n_bins + 2)
        reached = [m for m, (i, h) in enumerate(hist.lags) if (i << h) <= samples]
        edges = hist.u0 * np.sinh(np.linspace(-hist.half_range, hist.half_range, hist.n_bins + 1))
        propagator = Propagator(np.array([(i << h) * step for i, h in hist.lags])[reached], edges, counts[:, reached])
        ageing = {k.age * step: acc[:, k.offset + 1: k.offset + 1 + len(lags)][:, kept[lags[kept] <= samples - k.age]]
                  for k in aged}
        return ErgodicityReadout(lags[kept] * step, tamsd[:, kept], disp[:, kept], result.time, self.window, propagator,
                                 ageing)


class Propagator:
    """The increment histograms of every trajectory: ``counts`` (N, lags, bins + 2: underflow, the bins,
    overflow) at ``lags`` (time), over speed bin ``edges`` (rad per time unit)."""

    def __init__(self, lags, edges, counts):
        self.lags, self.edges, self.counts = lags, edges, counts

    def rows(self, groups, sel) -> pd.DataFrame | None:
        """Per group with good trajectories, lag and bin: the pooled count, the bin in speed (u_lo, u_hi)
        and in increment (dtheta_lo, dtheta_hi = u lag), the density P(dtheta, t) = count / (n dtheta)
        over all n increments at that lag (outside ones counted in ``n_outside``)."""
        has = groups.has_members[sel]
        if not has.any() or not self.lags.size:
            return None
        pooled = groups.sum(self.counts, sel)[has]  # (g, lags, bins + 2)
        ids = groups.ids[sel][has]
        g, n_lags, n_bins = pooled.shape[0], self.lags.size, self.edges.size - 1
        inside = pooled[:, :, 1:-1]
        total = pooled.sum(axis=2, keepdims=True)
        width = np.diff(self.edges)[None, None, :] * self.lags[None, :, None]
        with np.errstate(invalid="ignore", divide="ignore"):
            density = inside / (total * width)
        lag = np.broadcast_to(self.lags[None, :, None], inside.shape)
        return pd.DataFrame({
            "group": np.repeat(ids.astype(np.int64), n_lags * n_bins), "lag": lag.reshape(-1),
            "u_lo": np.tile(self.edges[:-1], g * n_lags), "u_hi": np.tile(self.edges[1:], g * n_lags),
            "dtheta_lo": (self.edges[:-1][None, None, :] * lag).reshape(-1),
            "dtheta_hi": (self.edges[1:][None, None, :] * lag).reshape(-1),
            "count": inside.reshape(-1), "density": density.reshape(-1),
            "n_outside": np.repeat((pooled[:, :, 0] + pooled[:, :, -1]).reshape(-1), n_bins)})


class ErgodicityReadout(Readout):
    """Per-trajectory TAMSD and displacements from the start (N, n_lags) at ``lags`` (time) of a run of
    duration ``time``; the group rows and summary of the module docstring.  The intervals use the run's
    bootstrap (``fit``, told by engine.tables.GroupStatistics before any rows or summary are read)."""

    table: ClassVar[str] = "ergodicity"
    extra_tables: ClassVar[tuple[str, ...]] = ("propagator", "ageing")

    def __init__(self, lags, tamsd, displacement, time, window, propagator: Propagator | None = None,
                 ageing: dict | None = None):
        self.lags, self.tamsd, self.disp, self.time, self.window = lags, tamsd, displacement, time, tuple(window)
        self.propagator = propagator
        self.ageing = ageing or {}  # age (time) -> displacements from it (N, the lags it reached)
        self.fit = analysis.FitConfig()  # until told the run's (engine.tables.GroupStatistics)
        inside = (lags >= window[0]) & (lags <= window[1])  # a non-finite row is skipped by the fit, row by row
        self.alpha_ta = np.full(tamsd.shape[0], np.nan)
        if inside.sum() >= 2:
            with np.errstate(invalid="ignore", divide="ignore"):
                self.alpha_ta = analysis.loglog_fit_rows(lags[inside], tamsd[:, inside])[0]
        self.reference = int(np.argmin(np.abs(np.log(lags / window[1])))) if lags.size else 0

    def trajectory_columns(self):
        return {"alpha_ta": self.alpha_ta}

    def statistics(self, members: np.ndarray, lags=slice(None)) -> dict:
        """The table's columns for g groups of n trajectories (``members`` (g, n)) at the lags ``lags``
        (an index into the lag grid), each (g, lags)."""
        ta, x2 = self.tamsd[members][:, :, lags], self.disp[members][:, :, lags] ** 2  # (g, n, L)
        m1, m2, ea = ta.mean(axis=1), (ta**2).mean(axis=1), x2.mean(axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            out = {"eamsd": ea, "tamsd": m1, "ratio": m1 / ea, "eb": m2 / m1**2 - 1,
                   "kurtosis": (x2**2).mean(axis=1) / ea**2}
            for c in ("ratio", "eb"):
                out[c + "_lo"], out[c + "_hi"] = np.full_like(m1, np.nan), np.full_like(m1, np.nan)
            n, n_boot = members.shape[1], self.fit.n_boot
            if n >= 2 and n_boot > 0:
                w = analysis.bootstrap_weights(n, n_boot, self.fit.seed)  # (B, n): the resamples of alpha's interval
                b1, b2 = np.einsum("bn,gnl->gbl", w, ta), np.einsum("bn,gnl->gbl", w, ta**2)
                bea = np.einsum("bn,gnl->gbl", w, x2)
                for c, boot in (("ratio", b1 / bea), ("eb", b2 / b1**2 - 1)):
                    out[c + "_lo"], out[c + "_hi"] = np.percentile(boot, [2.5, 97.5], axis=1)
        return out

    def group_rows(self, groups, sel):
        parts = []
        for where, members in groups.blocks(sel):
            g, n_lags = where.size, self.lags.size
            df = pd.DataFrame({"group": np.repeat(groups.ids[where].astype(np.int64), n_lags),
                               "lag": np.tile(self.lags, g), "n": np.repeat(groups.n_ok[where], n_lags)})
            for c, v in self.statistics(members).items():
                df[c] = v.reshape(-1)
            df["eb_brownian"] = np.tile(4 * self.lags / (3 * self.time), g)
            parts.append(df)
        if not parts:
            return None
        df = pd.concat(parts, ignore_index=True)
        return df.iloc[np.argsort(df.group.to_numpy(), kind="stable")].reset_index(drop=True)

    def extra_rows(self, name, groups, sel):
        if name == "propagator":
            return self.propagator.rows(groups, sel) if self.propagator is not None else None
        return self.ageing_rows(groups, sel) if name == "ageing" else None

    def ageing_rows(self, groups, sel) -> pd.DataFrame | None:
        """Per group, age t_a and lag D: ``eamsd`` = <(theta(t_a + D) - theta(t_a))^2> over the group's good
        trajectories, the ensemble MSD from the later start, beside ``eamsd_0`` (from t = 0) and ``tamsd``
        at the same lag, and ``n``."""
        parts = []
        for age, disp in self.ageing.items():
            for where, members in groups.blocks(sel):
                g, n_lags = where.size, disp.shape[1]
                parts.append(pd.DataFrame({
                    "group": np.repeat(groups.ids[where].astype(np.int64), n_lags), "age": age,
                    "lag": np.tile(self.lags[:n_lags], g), "n": np.repeat(groups.n_ok[where], n_lags),
                    "eamsd": (disp[members] ** 2).mean(axis=1).reshape(-1),
                    "eamsd_0": (self.disp[members][:, :, :n_lags] ** 2).mean(axis=1).reshape(-1),
                    "tamsd": self.tamsd[members][:, :, :n_lags].mean(axis=1).reshape(-1)}))
        if not parts:
            return None
        df = pd.concat(parts, ignore_index=True)
        return df.iloc[np.lexsort((df.age.to_numpy(), df.group.to_numpy()))].reset_index(drop=True)

    def group_summary(self, groups, fit, summary):
        self.fit = fit
        n, j = len(groups), self.reference
        out = {c: np.full(n, np.nan) for c in ("alpha_ta", "alpha_ta_q16", "alpha_ta_q84", "eb_window", "eb_window_lo",
                                               "eb_window_hi", "ta_ea_ratio", "ta_ea_ratio_lo", "ta_ea_ratio_hi")}
        for where, members in groups.blocks():
            a = self.alpha_ta[members]
            # a group whose exponents are all NaN: NaN is the answer
            out["alpha_ta"][where] = nan_reduce(lambda x: np.nanmedian(x, axis=1), a, 1)
            out["alpha_ta_q16"][where], out["alpha_ta_q84"][where] = nan_reduce(
                lambda x: np.nanpercentile(x, [16, 84], axis=1), a, 1)
            s = self.statistics(members, slice(j, j + 1))
            for name, c in (("eb_window", "eb"), ("ta_ea_ratio", "ratio")):
                for end in ("", "_lo", "_hi"):
                    out[name + end][where] = s[c + end][:, 0]
        return out
