"""engine.comparison (two runs of the same groups) and the dashboard's address and export names."""
import numpy as np
import pandas as pd
import pytest

from engine import comparison


def summary(alpha, half, sys=0.0, energy=(0.3, 0.6, 1.2)):
    alpha = np.asarray(alpha, float)
    return pd.DataFrame({"group": range(len(alpha)), "energy": energy[: len(alpha)], "alpha": alpha,
                         "alpha_lo": alpha - half, "alpha_hi": alpha + half, "alpha_sys": sys})


def test_the_difference_and_its_uncertainty():
    """Two intervals of half-width h (no systematic) give d_err = sqrt(2) h; a systematic s widens each
    to h + s.  Overlap and agreement follow the widened intervals, and |d| <= TIE agrees regardless."""
    a = summary([1.9, 1.5, 1.0], 0.05)
    b = summary([1.9, 1.62, 1.01], 0.05)
    pairs = comparison.paired(a, b)
    np.testing.assert_allclose(pairs.d_alpha, [0.0, 0.12, 0.01], atol=1e-12)
    np.testing.assert_allclose(pairs.d_err, np.sqrt(2) * 0.05)
    assert pairs.overlap.tolist() == [True, False, True] and pairs.consistent.tolist() == [True, False, True]
    widened = comparison.paired(summary([1.9, 1.5, 1.0], 0.05, sys=0.02), summary([1.9, 1.62, 1.01], 0.05, sys=0.02))
    np.testing.assert_allclose(widened.d_err, np.sqrt(2) * 0.07)
    assert widened.consistent.tolist() == [True, True, True]  # 0.12 <= 2 x 0.07: the widened intervals touch
    point = comparison.paired(summary([1.96], 0.0), summary([1.975], 0.0))  # zero-width intervals
    assert point.consistent.tolist() == [True] and not point.overlap.iloc[0]
    assert "2 of 3 groups agree" in comparison.verdict(pairs) and "max |d alpha| 0.12" in comparison.verdict(pairs)


def test_runs_of_different_groups_are_refused():
    with pytest.raises(ValueError, match="group 0 has E = 0.3 in one run and 0.4"):
        comparison.paired(summary([1.9], 0.05), summary([1.9], 0.05, energy=(0.4,)))
    with pytest.raises(ValueError, match="no alpha_lo"):
        comparison.paired(summary([1.9], 0.05).drop(columns="alpha_lo"), summary([1.9], 0.05))
    only = comparison.paired(summary([1.9, 1.5, 1.0], 0.05), summary([1.9], 0.05))
    assert only.group.tolist() == [0]  # the groups both have


def test_the_address_names_the_selection_and_keeps_the_rest():
    from dashboard.app import runs_from_search, search_with_runs

    refs = ["tiny/20260101-000000-abcdef", "b/20260102-000000-000000"]
    assert runs_from_search(f"?runs={refs[0]},{refs[1]}") == refs
    assert runs_from_search("?run=a/20260101-000000-abcdef&group=3") is None
    assert runs_from_search("?runs=../../etc,tiny%2F..,a/b/c") == []  # only run references are taken
    search = search_with_runs("?run=a/20260101-000000-abcdef&group=3", refs)
    assert search == f"?run=a/20260101-000000-abcdef&group=3&runs={refs[0]},{refs[1]}"
    assert runs_from_search(search) == refs
    assert search_with_runs(search, []) == "?run=a/20260101-000000-abcdef&group=3"
    assert search_with_runs("", None) == ""


def test_export_names_say_what_and_which_run():
    from dashboard.components import config, export_name

    assert export_name("alpha_energy", ["tiny/20260101-000000-abcdef"]) == "threebody_alpha_energy_tiny_20260101-000000-abcdef"
    assert export_name("msd_group3", ["a/1", "b/2", "c/3"]) == "threebody_msd_group3_a_1+2"
    assert export_name("poincare", [None]) == "threebody_poincare"
    assert config("x")["toImageButtonOptions"]["format"] == "svg"
    assert config("x", image_format="png")["toImageButtonOptions"]["format"] == "png"
    assert config("x", image_format="exe")["toImageButtonOptions"]["format"] == "svg"  # only the known formats
