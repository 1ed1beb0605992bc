"""The two sources of rotation at angular momentum L != 0: the drift L / I and the shape changes.

With L != 0 the orientation obeys theta1' = (geometric term of the L = 0 case) + L / I(shape) (paper
eq. `theta1`; docs/physics.md, "Angular momentum"), so the raw theta1 walk gets a drift whose rate
fluctuates with the chaotic shape.  This observable takes the drift out in the kernel,

    theta_g(t) = theta1(t) - L integral_0^t dt' / I(t'),

the rotation that shape changes alone produce (comparable with the L = 0 walk at any L; equal to theta1
at L = 0 exactly), and fits theta_g's MSD with the paper's segment estimator on the settings given here
(by default those of ``[observe.msd]``: a study that sets ``initial.angular_momentum`` gets this
observable with them, engine.study), and with ``bouts`` (by default ``[observe.bouts]``'s settings, if
that is on) theta_g's bouts and their tail exponent.  The raw theta1 statistics are untouched.

Trajectories table: ``angular_momentum`` (L at t = 0), ``rotation_rate`` ((theta1(T) - theta1(0)) / T),
``drift_rate`` (L <1 / I> over the run: the time average of L / I) and ``rotation_rate_geometric``
(their difference: theta_g(T) / T).  Summary: the group means of those rates with a 95% interval over
the group's trajectories (mean +- 1.96 standard errors; NaN with one trajectory), and the MSD fit of theta_g, named like the raw one with a ``_geometric`` suffix before any ``_lo`` / ``_hi`` /
``_sys``: ``alpha_geometric``, ``alpha_geometric_lo``, ``K_alpha_geometric``, ``D_geometric``, ..., and
with bouts ``nu_geometric``, ``nu_geometric_lo``, ``n_bouts_geometric``, ...  Kernel part:
engine.kernels.observers.GeometricRotation around engine.kernels.observers.SegmentMoments (and Bouts).
"""
from __future__ import annotations

from typing import ClassVar

import numpy as np
from pydantic import Field

from .base import Observable, Readout
from .bouts import BoutsConfig
from .msd import MSDConfig

RATES = ("rotation_rate", "drift_rate", "rotation_rate_geometric")
"""Per-trajectory rates (radians per time unit) whose group means the summary keeps with an interval."""
FITS = ("alpha", "alpha_lo", "alpha_hi", "alpha_sys", "K_alpha", "K_alpha_lo", "K_alpha_hi", "D", "D_lo", "D_hi",
        "diffusive")
"""The MSD fit's summary columns (engine.observables.moments.SUMMARY_FITS) kept for theta_g."""
BOUT_FITS = ("nu", "nu_lo", "nu_hi", "nu_t_min", "nu_gof_p", "n_bouts_tail", "n_bouts")
"""The bouts' summary columns (engine.observables.bouts) kept for theta_g."""
Z95 = 1.959963984540054


def geometric_column(name: str) -> str:
    """``alpha`` -> ``alpha_geometric``, ``alpha_lo`` -> ``alpha_geometric_lo``, ``K_alpha_sys`` ->
    ``K_alpha_geometric_sys``: the suffix goes before an interval's or systematic's ending."""
    for end in ("_lo", "_hi", "_sys"):
        if name.endswith(end):
            return name[: -len(end)] + "_geometric" + end
    return name + "_geometric"


class RotationConfig(Observable):
    """theta_g's MSD on a ``segment`` (time), ``n_lags`` lags and fit ``window`` (None: [d/20, d/2]),
    as in :class:`engine.observables.msd.MSDConfig` (the MSD only: one moment, no rows), and theta_g's
    ``bouts`` (a :class:`engine.observables.bouts.BoutsConfig`; None: none)."""

    name: ClassVar[str] = "rotation"
    quiet_when_off: ClassVar[bool] = True
    segment: float = Field(default=5000.0, gt=0)
    n_lags: int = Field(default=40, ge=2, le=200)
    window: tuple[float, float] | None = Field(default=None, description="fit window (time); None: [d/20, d/2]")
    bouts: BoutsConfig | None = Field(default=None, description="theta_g's bouts and nu (None: none)")

    def msd(self) -> MSDConfig:
        """The MSD of theta_g as an MSD config."""
        return MSDConfig(segment=self.segment, n_lags=self.n_lags, window=self.window, moments=(2.0,),
                         bilinear=False, rows="none")

    def check_run(self, duration, sample_dt, observe):
        try:
            self.msd().check_run(duration, sample_dt, observe)
            if self.bouts is not None:
                self.bouts.check_run(duration, sample_dt, observe)
        except ValueError as e:
            raise ValueError(str(e).replace("msd.", "rotation.").replace("bouts.", "rotation.bouts.")) from None

    def resolved(self, sample_dt):
        msd = self.msd().resolved(sample_dt)
        return super().resolved(sample_dt) | {k: msd[k] for k in ("lags", "fit_window", "systematic_windows")}

    def build(self, sample_dt, params):
        from ..kernels.observers import GeometricRotation

        inners = (self.msd().build(sample_dt, params),)
        if self.bouts is not None:
            inners += (self.bouts.build(sample_dt, params),)
        return GeometricRotation(inners, params.masses, sample_dt)

    def readout(self, kernel, acc, result, sample_dt):
        o = kernel.offset
        time = result.time if result.time > 0 else np.nan
        ang = acc[:, o + kernel.L]
        rates = {"rotation_rate": (result.theta - acc[:, o + kernel.THETA0]) / time,
                 "drift_rate": ang * acc[:, o + kernel.INTEGRAL] / time}
        rates["rotation_rate_geometric"] = rates["rotation_rate"] - rates["drift_rate"]
        fits = [(self.msd().readout(kernel.inners[0], acc, result, sample_dt), FITS)]
        if self.bouts is not None:
            fits.append((self.bouts.readout(kernel.inners[1], acc, result, sample_dt), BOUT_FITS))
        return RotationReadout(ang, rates, fits)


class RotationReadout(Readout):
    """The rates per trajectory and their group means with intervals; the summary columns of theta_g's
    readouts (``fits``: (readout, the columns kept) pairs), renamed by :func:`geometric_column`."""

    def __init__(self, angular_momentum: np.ndarray, rates: dict, fits: list):
        self.angular_momentum, self.rates, self.fits = angular_momentum, rates, fits

    def trajectory_columns(self):
        return {"angular_momentum": self.angular_momentum} | self.rates

    def group_summary(self, groups, fit, summary):
        out, n = {}, groups.n_ok
        for name, x in self.rates.items():
            mean = groups.mean(x)
            with np.errstate(invalid="ignore", divide="ignore"):
                var = groups.mean((x - mean[groups.inverse]) ** 2) * n / (n - 1)  # two passes: no cancellation
                half = np.where(n >= 2, Z95 * np.sqrt(var / n), np.nan)
            out |= {name: mean, name + "_lo": mean - half, name + "_hi": mean + half}
        for readout, kept in self.fits:
            fitted = readout.group_summary(groups, fit, {})
            out |= {geometric_column(c): fitted[c] for c in kept if c in fitted}
        return out

    def warnings(self):
        return [f"rotation (theta_g): {w}" for readout, _ in self.fits for w in readout.warnings()]
