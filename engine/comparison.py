"""Two runs of the same groups side by side: the difference of alpha per group with its uncertainty.

This is the robustness question of the SI Methods (is alpha the same with another dt, integrator,
precision or estimator setting?) asked group by group.  Each run's alpha carries a 95% bootstrap
interval [alpha_lo, alpha_hi] and a window systematic alpha_sys; the interval used here is the bootstrap
interval widened by alpha_sys on each side, the combined uncertainty the report judges claims with.

For the difference d = alpha_b - alpha_a, each widened interval is read as a Gaussian 95% interval,
sigma = (width / 2) / 1.96, and the two runs as independent, so the 95% half-width of d is
1.96 sqrt(sigma_a^2 + sigma_b^2).  The window systematic is not independent between two runs of the
same groups (both see the same MSD curvature), so this half-width is conservative.
"""
from __future__ import annotations

import numpy as np
import pandas as pd

Z95 = 1.959963984540054
"""The two-sided 95% point of the standard normal."""
SAME_ENERGY = 1e-6
"""Relative energy difference above which two groups with the same index are not the same group."""
TIE = 0.02
"""|d alpha| below which two values agree whatever their intervals (alpha is quoted to two decimals;
a regular orbit's replicas are nearly identical, so its bootstrap interval is far narrower)."""
EXPONENTS = ("alpha", "nu")
"""The dimensionless exponents, quoted to two decimals, that :data:`TIE` applies to; a statistic with a
scale (D, K_alpha, lambda) agrees only where its intervals overlap."""


def tie_for(column: str) -> float:
    """|d| below which two values of ``column`` agree whatever their intervals: TIE for an exponent, 0 else."""
    return TIE if column in EXPONENTS else 0.0


def _widened(summary: pd.DataFrame, column: str) -> tuple[pd.Series, pd.Series]:
    sys = summary[f"{column}_sys"].fillna(0.0) if f"{column}_sys" in summary else 0.0
    return summary[f"{column}_lo"] - sys, summary[f"{column}_hi"] + sys


def paired(a: pd.DataFrame, b: pd.DataFrame, column: str = "alpha", tie: float | None = None) -> pd.DataFrame:
    """``column`` (alpha, or any statistic with ``_lo``/``_hi`` interval columns and an optional ``_sys``
    systematic, such as nu) of the groups both summaries have, one row per group (the result's columns
    keep alpha's names whatever ``column`` is): ``energy`` (of a; NaN where a summary has none), ``alpha_a``,
    ``alpha_b``, their widened intervals ``lo_a, hi_a, lo_b, hi_b``, ``d_alpha`` = b - a, ``d_err`` (its 95%
    half-width, see the module docstring), ``overlap`` (the widened intervals overlap) and ``consistent``
    (overlap, or |d alpha| <= ``tie``, by default :func:`tie_for` the column).  Groups are matched by index;
    a ValueError names the first group whose energies differ (the runs are not of the same groups)."""
    tie = tie_for(column) if tie is None else tie
    cols = ["group", column, f"{column}_lo", f"{column}_hi"]
    for name, df in (("first", a), ("second", b)):
        missing = [c for c in cols if c not in df]
        if missing:
            raise ValueError(f"the {name} run's summary has no {', '.join(missing)}")
    a, b = (df if "energy" in df else df.assign(energy=np.nan) for df in (a, b))
    cols.insert(1, "energy")
    left, right = (df.assign(**dict(zip(("lo", "hi"), _widened(df, column))))[cols + ["lo", "hi"]]
                   .rename(columns={column: "alpha"}) for df in (a, b))
    both = left.merge(right, on="group", suffixes=("_a", "_b"))
    off = ~np.isclose(both.energy_a, both.energy_b, rtol=SAME_ENERGY, atol=0.0, equal_nan=True)
    if off.any():
        row = both[off].iloc[0]
        raise ValueError(f"group {int(row.group)} has E = {row.energy_a:.6g} in one run and {row.energy_b:.6g} in the "
                         "other: the runs are not of the same groups")
    d = both.alpha_b - both.alpha_a
    sigma = lambda lo, hi: (hi - lo) / 2 / Z95  # noqa: E731
    err = Z95 * np.hypot(sigma(both.lo_a, both.hi_a), sigma(both.lo_b, both.hi_b))
    overlap = (both.lo_b <= both.hi_a) & (both.hi_b >= both.lo_a)
    return pd.DataFrame({"group": both.group, "energy": both.energy_a, "alpha_a": both.alpha_a, "alpha_b": both.alpha_b,
                         "lo_a": both.lo_a, "hi_a": both.hi_a, "lo_b": both.lo_b, "hi_b": both.hi_b, "d_alpha": d,
                         "d_err": err, "overlap": overlap, "consistent": overlap | (d.abs() <= tie)})


def verdict(pairs: pd.DataFrame, column: str = "alpha", tie: float | None = None) -> str:
    """One line: how many groups agree, the largest |d|, and the mean of d / d_err (near 0 when neither
    run is biased against the other); ``column`` and ``tie`` as given to :func:`paired`."""
    good = pairs.dropna(subset=["d_alpha"])
    if good.empty:
        return f"no group has {column} in both runs"
    tie = tie_for(column) if tie is None else tie
    with np.errstate(invalid="ignore", divide="ignore"):
        pull = (good.d_alpha / good.d_err).replace([np.inf, -np.inf], np.nan)
    rule = f"widened intervals overlap or |d {column}| <= {tie:g}" if tie else "widened intervals overlap"
    return (f"{int(good.consistent.sum())} of {len(good)} groups agree ({rule}); "
            f"max |d {column}| {good.d_alpha.abs().max():.3g}; mean d {column} {good.d_alpha.mean():+.3g}; "
            f"mean d / its 95% half-width {pull.mean():+.2f}")


def settings_diff(a: dict, b: dict) -> list[tuple[str, object, object]]:
    """What two studies as run (a manifest's ``study``: the file with its ``--set`` overrides applied)
    set differently: (dotted key, value in a, value in b), sorted by key; a key only one of them sets
    has None on the other side.  Lists compare whole.

    >>> settings_diff({"integrate": {"dt": 0.01, "integrator": "euler"}}, {"integrate": {"dt": 0.005, "integrator": "euler"}})
    [('integrate.dt', 0.01, 0.005)]
    """
    def flat(d, prefix=""):
        out = {}
        for key, value in (d or {}).items():
            if isinstance(value, dict):
                out.update(flat(value, f"{prefix}{key}."))
            else:
                out[f"{prefix}{key}"] = value
        return out

    fa, fb = flat(a), flat(b)
    return [(k, fa.get(k), fb.get(k)) for k in sorted(fa.keys() | fb.keys()) if fa.get(k) != fb.get(k)]
