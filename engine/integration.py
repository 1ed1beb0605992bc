"""How an ensemble is integrated: one frozen object, passed from the study through the plan, the chunks
and the executors to the ensemble, and the one place its allowed values are listed.

>>> from engine.integration import Integration
>>> Integration(dt=0.01).sample_dt
0.1
>>> Integration(dt=0.01, integrator="rk4")
Traceback (most recent call last):
...
ValueError: integrator must be one of euler, verlet, yoshida4; got 'rk4'
"""
from __future__ import annotations

import dataclasses
import math
import numbers
from dataclasses import dataclass

INTEGRATORS = ("euler", "verlet", "yoshida4")
"""Symplectic Euler (the paper's), velocity Verlet, Yoshida's fourth order (engine.kernels.integrators)."""
SPHERE_INTEGRATORS = ("verlet", "yoshida4")
"""The integrators of the spherical model: RATTLE (the constrained velocity Verlet) and Yoshida's
fourth-order composition of it; symplectic Euler has no constrained form there (engine.kernels.sphere)."""
PRECISIONS = ("f64", "f32")
ARCHES = ("cpu", "cuda", "vulkan", "auto")
"""Taichi's arches the engine runs on (engine.backend); ``auto`` takes the first GPU it finds."""
FORCES = ("divide", "rsqrt")
"""The forms of the springs' L / r in the kernels (engine.kernels.forces): a division by a square root,
or an f32 reciprocal square root refined by Newton steps; they differ at round-off."""
FORCE_SETTINGS = FORCES + ("auto",)
"""``auto``: the form measured faster on this machine (engine.calibration.fastest_force), resolved when
a run is planned and recorded in its manifest."""


def check_choice(name: str, value, allowed: tuple[str, ...]) -> None:
    if value not in allowed:
        raise ValueError(f"{name} must be one of {', '.join(allowed)}; got {value!r}")


@dataclass(frozen=True)
class Integration:
    """The time step ``dt``, the ``integrator``, the ``precision`` of state and arithmetic (accumulators
    are always f64), the ``arch``, ``sample_stride``, the steps between two sample points (theta1's
    unwrapping, the observers), and ``force``, the form of the springs' L / r (:data:`FORCE_SETTINGS`)."""

    dt: float
    integrator: str = "euler"
    precision: str = "f64"
    arch: str = "cpu"
    sample_stride: int = 10
    force: str = "divide"

    def __post_init__(self):
        if not isinstance(self.dt, numbers.Real) or isinstance(self.dt, bool) or not math.isfinite(self.dt) or self.dt <= 0:
            raise ValueError(f"dt must be a finite number > 0; got {self.dt!r}")
        if not isinstance(self.sample_stride, numbers.Integral) or isinstance(self.sample_stride, bool) \
                or self.sample_stride < 1:
            raise ValueError(f"sample_stride must be a positive integer; got {self.sample_stride!r}")
        check_choice("integrator", self.integrator, INTEGRATORS)
        check_choice("precision", self.precision, PRECISIONS)
        check_choice("arch", self.arch, ARCHES)
        check_choice("force", self.force, FORCE_SETTINGS)
        object.__setattr__(self, "dt", float(self.dt))
        object.__setattr__(self, "sample_stride", int(self.sample_stride))

    @property
    def sample_dt(self) -> float:
        """Time between two sample points: dt * sample_stride."""
        return self.dt * self.sample_stride

    def with_force(self, force: str | None = None, threads: int | None = None) -> "Integration":
        """This integration with ``force`` resolved: ``auto`` becomes ``force`` if given (a run's recorded
        choice), else the form measured faster here (engine.calibration.fastest_force: loads Taichi, and
        times both once per machine and settings); any other setting is kept."""
        if self.force != "auto":
            return self
        if force is None:
            from .calibration import fastest_force

            force = fastest_force(self, threads)
        check_choice("force", force, FORCES)
        return dataclasses.replace(self, force=force)
