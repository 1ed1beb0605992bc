"""The atlas's pure functions on known input: motion classes, regime fractions and their intervals,
the variance the energy explains, outliers, the colour mapping of crossings, and the two claims."""
import numpy as np
import pandas as pd
import pytest
from scipy import stats

from dashboard import figures
from engine import atlas, regimes
from claims.synthetic import atlas_summary as synthetic

DURATION = 1e5


def test_classes_at_their_thresholds():
    summary = pd.DataFrame({"alpha": [2.0, 1.9, 1.89, 1.11, 1.1, 0.9, 0.89, 0.3, 0.3, np.nan],
                            "rms_turn": [9, 9, 9, 9, 9, 9, 9, 0.5, 50.0, 9]})
    assert list(regimes.classify(summary)) == ["ballistic", "ballistic", "Levy-like", "Levy-like", "diffusive",
                                               "diffusive", "subdiffusive", "non-rotating", "subdiffusive", "unfitted"]
    bound = regimes.regular_bound(DURATION)
    assert bound == pytest.approx(10 * np.log(1e5) / 1e5)
    lam = pd.DataFrame({"lyapunov": [bound / 2, bound * 2, np.nan]})
    assert list(regimes.regular(lam, DURATION)) == [True, False, False]


def test_regime_fractions_count_every_class_with_exact_intervals():
    table = atlas.classified(synthetic({0.2: {"ballistic": 30}, 0.5: {"ballistic": 3, "Levy-like": 27},
                                        1.2: {"diffusive": 28, "non-rotating": 2}}), DURATION)
    fr = atlas.regime_fractions(table).set_index(["energy", "regime"])
    assert len(fr) == 3 * len(regimes.CLASSES)
    assert fr.loc[(0.5, "Levy-like"), "fraction"] == pytest.approx(0.9)
    assert fr.loc[(0.2, "diffusive"), "count"] == 0 and fr.loc[(0.2, "diffusive"), "lo"] == 0
    assert fr.groupby(level="energy").fraction.sum().tolist() == pytest.approx([1, 1, 1])
    ci = stats.binomtest(3, 30).proportion_ci(0.95, method="exact")
    assert fr.loc[(0.5, "ballistic"), ["lo", "hi"]].tolist() == pytest.approx([ci.low, ci.high])
    assert fr.loc[(0.2, "ballistic"), "hi"] == 1.0


def test_energy_explains_all_or_nothing():
    rng = np.random.default_rng(1)
    e = np.repeat(np.linspace(0.1, 1.5, 10), 50)
    fixed = atlas.classified(pd.DataFrame({"energy_target": e, "energy": e, "alpha": 2 - e / 1.5, "rms_turn": 20.0}), DURATION)
    assert atlas.energy_explains(fixed)[0] == pytest.approx(1.0)
    noise = atlas.classified(pd.DataFrame({"energy_target": e, "energy": e, "alpha": rng.uniform(1, 2, e.size),
                                           "rms_turn": 20.0}), DURATION)
    eta2, lo, hi, n = atlas.energy_explains(noise)
    assert n == e.size and eta2 < 0.05 and lo <= eta2 <= hi
    half = atlas.classified(pd.DataFrame({"energy_target": e, "energy": e, "rms_turn": 20.0,
                                          "alpha": 2 - e / 1.5 + rng.normal(0, np.std(e / 1.5), e.size)}), DURATION)
    assert 0.4 < atlas.energy_explains(half)[0] < 0.6  # equal variance from E and from noise


def test_outliers_are_the_minority_class_of_their_energy():
    counts = {0.5: {"Levy-like": 40, "ballistic": 8}, 1.0: {"diffusive": 40, "ballistic": 6}, 0.2: {"ballistic": 30}}
    odd = atlas.outliers(atlas.classified(synthetic(counts), DURATION))
    assert len(odd) == 14 and set(odd.regime.astype(str)) == {"ballistic"}


def test_crossings_take_their_trajectorys_value():
    table = atlas.classified(synthetic({0.5: {"Levy-like": 2, "ballistic": 1}, 1.0: {"diffusive": 2}}), DURATION)
    points = pd.DataFrame({"group": [0, 0, 1, 2, 3, 4], "J1_over_J2": [0.1, 0.2, 0.3, 0.4, 0.5, 0.6],
                           "psi1": [1.0, 1.0, 2.0, 3.0, 4.0, 5.0]})
    crossings = atlas.coloured_crossings(points, table, 0.52, "alpha")
    assert crossings.group.tolist() == [0, 0, 1, 2] and crossings.shell_energy.unique().tolist() == [0.5]
    assert crossings.value.tolist() == [1.5, 1.5, 1.5, 2.0]
    assert crossings.regime.tolist() == ["Levy-like"] * 3 + ["ballistic"]
    fig = figures.coloured_section_figure(crossings, "alpha", bins=10)
    z = np.array(fig.data[0].z, dtype=float)
    assert np.nanmax(z) == 2.0 and np.nanmin(z) == 1.5 and np.isfinite(z).sum() == 4
    assert {int(g) for g in np.array(fig.data[0].customdata).ravel() if g >= 0} == {0, 1, 2}


def test_atlas_figures_draw_the_tables():
    table = atlas.classified(synthetic({0.2: {"ballistic": 30}, 0.5: {"ballistic": 3, "Levy-like": 27}}), DURATION)
    fig = figures.regime_fractions_figure(atlas.regime_fractions(table))
    assert {t.name for t in fig.data} == {"ballistic", "Levy-like"} and fig.layout.barmode == "stack"
    assert len(figures.alpha_distribution_figure(table).data) == 2
    assert figures.alpha_lyapunov_figure(table, regimes.regular_bound(DURATION)).layout.xaxis.type == "log"
    assert "no atlas" in figures.regime_fractions_figure(pd.DataFrame()).layout.annotations[0].text


def test_a_class_is_resolved_only_when_the_interval_stays_in_its_band():
    summary = pd.DataFrame({"alpha": [1.5, 1.5, 1.0, 1.95, 1.95, 0.2, 1.5],
                            "alpha_lo": [1.3, 1.05, 0.95, 1.92, 1.85, 0.1, np.nan],
                            "alpha_hi": [1.7, 1.6, 1.05, 1.98, 2.0, 0.3, np.nan],
                            "alpha_sys": [0.05, 0.0, 0.06, 0.0, 0.0, 0.1, 0.0], "rms_turn": [9, 9, 9, 9, 9, 0.3, 9]})
    assert list(regimes.resolved(summary)) == [True, False, False, True, False, True, False]
    table = atlas.classified(summary.assign(energy=0.5, energy_target=0.5), DURATION)
    fr = atlas.regime_fractions(table).set_index("regime")
    assert fr.loc["Levy-like", "count"] == 3 and fr.loc["Levy-like", "resolved"] == 1
    assert fr.loc["ballistic", "resolved"] == 1 and fr.loc["non-rotating", "resolved"] == 1
