"""The examples of docs/notebook.md, run as written on a real store named ``results``."""
import re
from pathlib import Path

from engine import runner, study as study_mod
from engine.store import Store

HERE = Path(__file__).parent


def test_the_notebook_examples_run_on_a_real_store(tmp_path, monkeypatch):
    st = study_mod.load(HERE / "studies" / "tiny.toml", ['study.name="smoke"'])
    runner.run(st, Store(tmp_path / "results"), progress=False)
    monkeypatch.chdir(tmp_path)
    blocks = re.findall(r"```python\n(.*?)```", (HERE.parent / "docs" / "notebook.md").read_text(), re.S)
    assert len(blocks) == 3
    scope: dict = {}
    for block in blocks:
        exec(compile(block, "docs/notebook.md", "exec"), scope)
    assert len(scope["summary"]) == 3 and (tmp_path / "msd.html").exists()
    assert "3 of 3 groups agree" in scope["comparison"].verdict(scope["pairs"])
    assert scope["fig_msd"].data and scope["fig_cmp"].data
