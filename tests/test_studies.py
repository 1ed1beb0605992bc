"""The shipped study files: every one valid, the paper's studies in two sizes, and --set overrides."""
import re
from pathlib import Path

import pytest

from engine import study as study_mod

STUDIES = Path(__file__).parent.parent / "studies"


PAPER = sorted(p.stem for p in STUDIES.glob("paper_*.toml") if not p.stem.endswith("_full"))


def test_every_shipped_study_is_valid():
    files = sorted(STUDIES.glob("*.toml"))
    assert len(files) >= 20
    for f in files:
        st = study_mod.load(f)
        assert st.study.name == f.stem, f"{f}: study name should match the file name"


@pytest.mark.parametrize("name", PAPER)
def test_paper_studies_come_in_two_sizes(name):
    """The *_full twin runs the same initial conditions and observers at the paper's size."""
    cpu, full = study_mod.load(STUDIES / f"{name}.toml"), study_mod.load(STUDIES / f"{name}_full.toml")
    assert full.integrate.duration > cpu.integrate.duration
    assert full.integrate.dt == cpu.integrate.dt
    assert cpu.integrate.dt == 0.01 or cpu.initial.allow_collisions  # the paper's dt, unless masses can collide
    assert full.initial.family == cpu.initial.family and full.initial.grid == cpu.initial.grid
    if cpu.initial.family != "energy_shell":
        assert full.groups().equals(cpu.groups())
    assert full.initial.replicas >= cpu.initial.replicas


def test_set_overrides_reach_the_study_and_bad_ones_fail_with_one_line():
    st = study_mod.load(STUDIES / "paper_robustness.toml", ["integrate.dt=0.005", "integrate.integrator=verlet",
                                                            "observe.msd.segment=2500"])
    assert (st.integrate.dt, st.integrate.integrator, st.observe.msd.segment) == (0.005, "verlet", 2500.0)
    for bad, text in (("integrate.dtt=1", "[integrate] dtt: unknown key"), ("integrate", "SECTION.KEY=VALUE"),
                      ("integrate.dt=-1", "[integrate] dt")):
        with pytest.raises(study_mod.StudyError, match=re.escape(text)):
            study_mod.load(STUDIES / "paper_robustness.toml", [bad])


