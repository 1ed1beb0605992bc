"""The paper's claims, one module per paper study, each set beside our numbers from stored tables.

Every claim module holds its criteria constants, the features it extracts from the stored tables, a
``claims(runs)`` giving :class:`Claim` rows (the paper's statement and number, ours with an interval,
the criterion used to call it agreeing, stated so a reader can disagree with it, and the verdict) and a
``figures(runs)`` giving the figures behind them; it registers itself (``register``) and the report
evaluates the modules in the order below.  The criteria were written before the CPU-size runs; those
revised after a first run are listed, with the reason and the first outcome, in docs/REPRODUCTION.md.
The paper's own numbers are in :mod:`engine.paper`; features two modules share in :mod:`.features`.

Adding a claim: a module here (its studies, constants, features, ``claims``, ``figures``, and
``register(__name__, STUDIES, claims, figures)`` at the end), its import below, and its test file
``tests/claims/test_<module>.py``.

Sources of the claims: main text (regimes, D slope, alpha = 3 - nu, Fig. 2 spectra, eq. constVel),
SI "Calculating the MSD" (alpha = 1.85), SI "Poincare sections" (fixed points), SI Methods (robustness);
beyond the paper: angular momentum L != 0 (angular_momentum), the swim on a sphere (sphere).
"""
from .base import AGREES, DISAGREES, NO_DATA, REGISTRY, Claim, Home, Run, Runs, register  # noqa: F401

from . import (alpha_energy, msd_example, levy, fig2, low_energy, poincare, robustness,  # noqa: F401,E402
               unequal_masses, segment_scan, zero_rest_length, reflections, reflection_strobe, high_energy, atlas,
               angular_momentum, sphere)
