"""Device state of an ensemble of triangles on a sphere, advanced by the spherical kernel
(engine.kernels.sphere): the second model of the engine beside the plane's engine.ensemble.Ensemble.

>>> import numpy as np
>>> from engine import Parameters, sphere, observables as ob
>>> from engine.sphere_ensemble import SphereEnsemble
>>> prm = Parameters()
>>> x, v = sphere.normal_modes(prm, [[0.1, 0.1, 0.1]], [[0.0, np.pi / 8, 0.0]], radius=5.0)
>>> ens = SphereEnsemble(prm, x, v, radius=5.0, dt=0.01, integrator="verlet",
...                      observe=ob.ObserveConfig(msd=None, swim=ob.SwimConfig(segment=50.0)))
>>> ens.advance(10_000)
>>> r = ens.result()
>>> bool(r.ok[0]), bool(r.constraint_error_max[0] < 1e-12)
(True, True)

The states are (N, 3, 3) positions on |x_i| = R and velocities tangent to it; theta is the swimmer's
orientation against a parallel-transported frame (engine.kernels.sphere), so the planar theta observers
(msd, multitau, bouts, ergodicity) measure its rotation, and ``swim`` (engine.observables.swim) its
geodesic displacement.
"""
from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from . import backend
from .ensemble import DeviceEnsemble, spread_factor
from .kernels.readback import to_host
from .integration import Integration
from .model import Parameters
from .observables import ObserveConfig, Observers, assign_offsets
from .observables.swim import refuse_planar_only
from .results import SPHERE_DIAG_COLUMNS, LaneLayout, SphereResult, default_lanes

RELATIVE_TOLERANCE = 1e-9
"""How far from |x_i| = R and from tangency the initial states may be, relative to R and |v|."""


def check_on_sphere(x: np.ndarray, v: np.ndarray, radius: float) -> None:
    """ValueError unless x, v are (N, 3, 3), finite, every mass on |x| = R and every velocity tangent."""
    if x.ndim != 3 or x.shape[1:] != (3, 3) or v.shape != x.shape:
        raise ValueError(f"x and v must both have shape (N, 3, 3) on the sphere; got {x.shape} and {v.shape}")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(v))):
        raise ValueError("initial positions and velocities must be finite")
    off = np.abs(np.linalg.norm(x, axis=-1) - radius).max()
    if off > RELATIVE_TOLERANCE * radius:
        raise ValueError(f"every mass must lie on the sphere |x| = {radius:g}; the farthest is {off:.3g} off "
                         "(engine.sphere.onto_sphere carries planar states there)")
    radial = np.abs(np.sum(x * v, axis=-1)).max() / radius
    if radial > RELATIVE_TOLERANCE * max(1.0, np.abs(v).max()):
        raise ValueError(f"velocities must be tangent to the sphere; the largest radial part is {radial:.3g}")


class SphereEnsemble(DeviceEnsemble):
    """N triangles on the sphere of ``radius`` on the device (the arguments of engine.ensemble.Ensemble,
    with positions and velocities (N, 3, 3); integrator ``verlet`` (RATTLE, the default) or
    ``yoshida4``)."""

    def __init__(self, params: Parameters, x, v, *, radius: float, integration: Integration | None = None,
                 dt: float | None = None, integrator: str = "verlet", precision: str = "f64", arch: str = "cpu",
                 sample_stride: int = 10, observe: ObserveConfig | None = None, lanes: int | None = None,
                 threads: int | None = None, block_dim: int = 128, diag_every: int = 100):
        from .kernels.sphere import build_sphere_kernels

        if integration is None:
            integration = Integration(dt, integrator, precision, arch, sample_stride)
        if not (np.isfinite(radius) and radius > 0):
            raise ValueError(f"model.radius must be a finite number > 0; got {radius!r}")
        x, v = np.asarray(x, float), np.asarray(v, float)
        check_on_sphere(x, v, radius)
        observe = observe if observe is not None else ObserveConfig(msd=None)
        refuse_planar_only(c.name for c in observe)
        self.arch = backend.ensure(integration.arch, integration.precision, threads)
        integration = integration.with_force(threads=threads)
        self.integration, self.radius, self.params = integration, float(radius), params
        import taichi as ti

        self.dt, self.sample_stride, self.diag_every = integration.dt, integration.sample_stride, int(diag_every)
        self.observers: Observers = observe.build(self.sample_dt, params, sphere=True)
        lanes = int(lanes) if lanes is not None else default_lanes(self.arch)
        kernels = assign_offsets(self.observers.all(), lanes)
        self.n = x.shape[0]
        self.layout = LaneLayout(self.n, lanes)
        self.lanes, self.n_iter = lanes, self.layout.n_iter
        real = ti.f64 if integration.precision == "f64" else ti.f32
        xs, vs = self.layout.pad(x), self.layout.pad(v)
        from .sphere import orientation_at_pole, position

        theta0 = orientation_at_pole(xs)
        start = SimpleNamespace(params=params, theta0=theta0, swimmer=position(params, xs))
        self._allocate((xs.reshape(-1, 9), vs.reshape(-1, 9)), real, theta0, len(SPHERE_DIAG_COLUMNS), kernels, start)
        self._prm = ti.ndarray(ti.f64, shape=(11,))
        self._prm.from_numpy(np.concatenate([1.0 / params.masses, params.stiffness, params.rest_lengths,
                                             [self.radius**2, 1.0 / self.radius**2]]))
        initialise, advance = build_sphere_kernels(lanes, integration.integrator, integration.precision, kernels,
                                                   block_dim, integration.force)
        initialise(self._state, self._diag, self._prm)
        spread = spread_factor(self.n_iter, ti.lang.impl.current_cfg().cpu_max_num_threads, self.arch)
        self.drains = {name: k.drain(self) for name, k in self.observers.kernels.items() if k.needs_drain}

        def launch(n_blocks: int, sample0: int) -> None:
            advance(self._state, self._theta, self._diag, self._status, self._acc, self._prm, n_blocks,
                    self.sample_stride, self.dt, sample0, self.diag_every, spread)

        self._launch = launch
        self.samples = 0

    def result(self) -> SphereResult:
        return SphereResult.from_arrays(self.layout.from_lanes(to_host(self._state)),
                                        self.layout.from_lanes(to_host(self._theta)),
                                        self.layout.from_lanes(to_host(self._diag)),
                                        self.layout.from_lanes(to_host(self._status)),
                                        self.samples, self.sample_stride, self.dt, self.radius)

    def readouts(self) -> dict:
        """Every observable's read-back at the current sample point, by name."""
        acc, result = self.accumulators(), self.result()
        return {name: self.observers.readout(name, acc, result) for name in self.observers.kernels}


__all__ = ["SphereEnsemble", "check_on_sphere"]
