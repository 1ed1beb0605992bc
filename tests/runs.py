"""Watching a run that another process is writing to a store."""
import json
import time
from pathlib import Path


def published_manifests(store: Path) -> list[Path]:
    """The manifests of the runs published in ``store``.  A new run directory is made under a hidden name
    and renamed into place (engine.store.Store.new_run), so a hidden one is left out: its manifest may be
    gone by the time it is read."""
    return [m for m in Path(store).glob("*/*/manifest.json") if not m.parent.name.startswith(".")]


def manifests_once_past(store: Path, progress: float, timeout: float) -> list[Path]:
    """Poll until the first published run's manifest in ``store`` reports more than ``progress`` (or
    ``timeout`` s pass); the published manifests then."""
    deadline, manifests = time.time() + timeout, []
    while time.time() < deadline:
        manifests = published_manifests(store)
        if manifests and json.loads(manifests[0].read_text()).get("progress", 0) > progress:
            break
        time.sleep(0.05)
    return manifests
