"""The user-facing errors: each carries one line that names what is wrong and what is allowed.

They live here, apart from the modules that raise them, so the CLI can catch them without importing
Taichi (``threebody list`` and ``report`` only read the store).
"""


class StudyError(ValueError):
    """A study file that cannot be run; the message is one line."""


class StoreError(ValueError):
    """A run or path that is not in the store (or not allowed)."""


class BackendError(RuntimeError):
    """The requested arch or precision cannot run on this machine."""


class RunError(RuntimeError):
    """A run stopped by what it runs on (a Dask cluster that went away, a chunk that keeps losing its
    worker, memory the device would not give); the message is one line and says how to resume."""
