"""The swim on a sphere (spherical model only): the swimmer's geodesic displacement over lags, its
exponent and coefficient with the paper's estimators, and the swimming velocity's statistics.

The swimmer's position is the unit vector n of the centre of mass (engine.sphere.position); over a lag
t it moves by the arc s = R psi, psi the angle between n(t0) and n(t0 + t).  The kernel part
(engine.kernels.swim.SwimMoments) cuts the run into segments as the paper's MSD estimator does
(engine.observables.msd) and sums |psi|^q per trajectory; the read-back scales them to arc length
(|s|^q = R^q |psi|^q) and fits <s^2>(t) = 2 K t^alpha on the window with the same bootstrap as theta's
MSD (engine.analysis.fit_msd_groups), so swim_alpha, swim_K_alpha and swim_D = <s^2> / (2 t) (where swim_alpha
is within the diffusive tolerance of 1) read as theta's do; the diffusion coefficient of the 2-D walk on
the sphere in the usual convention, <s^2> = 4 D t, is half of swim_D.

**Saturation.**  On a sphere the displacement is bounded: once the swimmer has forgotten where it
started, n is uniform and <psi^2> = int_0^pi psi^2 sin(psi) dpsi / 2 = (pi^2 - 4) / 2 = 2.93 rad^2.  A
power law holds only well below it, so the read-back reports ``swim_saturation``, <s^2> at the window's
longest lag over R^2 (pi^2 - 4) / 2, and warns above :data:`SATURATION_LIMIT`.

**Velocity.**  The swimming velocity over the window's shortest lag t_v (default: the segment's d/20,
many strokes) is s(t_v) / t_v; its statistics over all segments are the moments at t_v:
``swim_speed`` = <s> / t_v (needs q = 1), ``swim_speed_rms`` = sqrt(<s^2>) / t_v and
``swim_kurtosis`` = <s^4> / <s^2>^2 (needs q = 4): 1 for a steady swim of one speed, 2 for a Gaussian
2-D displacement.

Study files: ``[observe.swim]`` with the keys of ``[observe.msd]`` (docs/study-format.md).
"""
from __future__ import annotations

import math
from typing import ClassVar

import numpy as np
from pydantic import Field

from .moments import Moments, MomentsReadout, half_integer_orders
from .msd import MSDConfig

SATURATION = (math.pi**2 - 4) / 2
"""<psi^2> of a position uniform on the sphere (rad^2): where the swim MSD saturates."""
SATURATION_LIMIT = 0.1
"""The share of the saturation the fit window's longest lag may reach before the read-back warns."""
PLANAR_ONLY = ("lyapunov", "poincare", "rotation")
"""Observables of the planar model the spherical kernel does not carry (a shadow, a section, a rigid
rotation by L)."""


def refuse_planar_only(names) -> None:
    """ValueError, naming the first, if any of the observables ``names`` is planar-only."""
    planar = [name for name in names if name in PLANAR_ONLY]
    if planar:
        raise ValueError(f"observe.{planar[0]} belongs to the planar model; on a sphere: msd, multitau, bouts, "
                         "ergodicity (of the orientation), series and swim")


class SwimConfig(MSDConfig):
    """The keys of the msd observable, for the swimmer's arc displacement; moments q = 1, 2, 4 by
    default (the speed, the MSD, the kurtosis) and no bilinear fit of zeta(q)."""

    name: ClassVar[str] = "swim"
    quiet_when_off: ClassVar[bool] = True
    moments: tuple[float, ...] = Field(default=(1.0, 2.0, 4.0), min_length=1, max_length=16)
    bilinear: bool = Field(default=False, description="fit zeta(q) by two lines (three or more moments)")

    def build(self, sample_dt, params):
        from ..kernels.swim import SwimMoments

        seg, lags = self.segment_and_lags(sample_dt)
        return SwimMoments(seg, lags, half_integer_orders(self.moments), params.masses)

    def readout(self, kernel, acc, result, sample_dt):
        radius = getattr(result, "radius", None)
        if radius is None:
            raise ValueError("the swim observable belongs to the spherical model (model.geometry = \"sphere\")")
        samples = result.samples
        lags = np.array(kernel.lags)
        q = np.array(kernel.twice) / 2
        sums = acc[:, kernel.offset + 3: kernel.offset + kernel.n_columns].reshape(-1, len(lags), len(q)) * radius**q
        counts = np.where(samples >= lags, (samples - lags) // kernel.segment + 1, 0)
        return SwimReadout(Moments(lags * sample_dt, q, sums, counts), self.fit_window, radius,
                           bilinear=self.bilinear, rows=self.rows)


class SwimReadout(MomentsReadout):
    """Rows of the ``swim`` table (the msd table's columns, for the arc displacement) and the summary's
    ``swim_*`` columns: the fits of :class:`engine.observables.moments.MomentsReadout`, the saturation
    and the velocity statistics (module docstring)."""

    table = "swim"
    summary_in_parts = False  # its saturation warning names the worst group of the whole run

    def __init__(self, moments: Moments, window, radius: float, bilinear: bool = False, rows: str = "moments"):
        super().__init__(moments, "segments", window, bilinear=bilinear, rows=rows)
        self.radius = float(radius)

    def group_summary(self, groups, fit, summary):
        out = {f"swim_{c}": v for c, v in super().group_summary(groups, fit, {}).items()}
        m, (lo, hi) = self.m, self.window
        inside = np.flatnonzero((m.lags >= lo) & (m.lags <= hi) & (m.counts > 0))
        n = len(groups)
        extra = {c: np.full(n, np.nan) for c in ("swim_saturation", "swim_speed", "swim_speed_rms", "swim_kurtosis")}
        if inside.size and 2.0 in m.moments:
            first, last = inside[0], inside[-1]
            order = list(m.moments)
            mean = np.concatenate([self.means(groups, slice(a, min(n, a + 4096))) for a in range(0, n, 4096)])
            s2 = mean[:, :, order.index(2.0)]
            extra["swim_saturation"] = s2[:, last] / (self.radius**2 * SATURATION)
            t_v = m.lags[first]
            extra["swim_speed_rms"] = np.sqrt(s2[:, first]) / t_v
            if 1.0 in order:
                extra["swim_speed"] = mean[:, first, order.index(1.0)] / t_v
            if 4.0 in order:
                with np.errstate(invalid="ignore", divide="ignore"):
                    extra["swim_kurtosis"] = mean[:, first, order.index(4.0)] / s2[:, first] ** 2
            worst = np.nanmax(extra["swim_saturation"]) if np.isfinite(extra["swim_saturation"]).any() else np.nan
            if worst > SATURATION_LIMIT:
                self._warnings.append(f"swim: the MSD at the window's end reaches {worst:.0%} of its saturation "
                                      f"R^2 (pi^2 - 4)/2 on the sphere: the power law is bent there; fit a shorter window")
        return out | extra


__all__ = ["PLANAR_ONLY", "SATURATION", "refuse_planar_only", "SATURATION_LIMIT", "SwimConfig", "SwimReadout"]
