"""reproduction.claims.segment_scan: every segment length against d = 5000."""
import pandas as pd

from reproduction.claims import AGREES, DISAGREES, NO_DATA
from reproduction.claims import segment_scan

from .synthetic import manifest


def run(d, shift=0.0):
    m = manifest(study={"observe": {"msd": {"segment": d}}})
    s = pd.DataFrame({"group": [0, 1], "energy": [0.2, 1.3], "alpha": [2.0, 1.0], "alpha_lo": [1.99, 0.95],
                      "alpha_hi": [2.0, 1.05], "alpha_sys": 0.01})
    return (f"s/{d}", m, s.assign(alpha=s.alpha + shift, alpha_lo=s.alpha_lo + shift, alpha_hi=s.alpha_hi + shift))


def test_segment_claim_compares_every_d_with_5000():
    assert segment_scan.segment_claim([run(5000.0), run(1000.0, 0.01), run(25000.0, -0.015)]).verdict == AGREES
    assert segment_scan.segment_claim([run(5000.0), run(1000.0, 0.2)]).verdict == DISAGREES
    assert segment_scan.segment_claim([run(1000.0)]).verdict == NO_DATA


def test_the_segment_is_read_from_the_stored_settings_first():
    """A run that stored its resolved settings (schema 2) is read from them, not from its study."""
    m = manifest(study={"observe": {"msd": {"segment": 1000.0}}}, fits={"observe": {"msd": {"segment": 2500.0}}})
    assert segment_scan.segment(m) == 2500.0
