"""One call from a notebook: initial conditions in, final states, theta and diagnostics out.

>>> import numpy as np
>>> from engine import Parameters, initial, simulate
>>> prm = Parameters()                                   # the paper's m = k = 1, L = 2
>>> q, v = initial.shape_modes(prm, [[0.1, 0.1, 0.0]], [[np.pi / 2, 0.0, 0.0]])
>>> res = simulate(q, v, dt=0.01, duration=1000.0)       # symplectic Euler, f64, CPU
>>> bool(res.ok.all()), res.theta.shape
(True, (1,))

With statistics (on-the-fly MSD, moments, bouts, Lyapunov) merged per group of replicas:

>>> from engine import observables as ob
>>> q, v, group, replica = initial.replicas(prm, q, v, 4, perturbation=1e-8)
>>> cfg = ob.ObserveConfig(msd=ob.MSDConfig(segment=2000.0, window=(200.0, 1000.0)))
>>> tables = measure(q, v, group=group, replica=replica, dt=0.01, duration=10000.0, observe=cfg)
>>> round(float(tables.summary.alpha[0]))        # steady rotation: ballistic at lags >> the period
2

On a sphere of radius R (engine.sphere, docs/physics.md "On a sphere"), the swim and the orientation:

>>> from engine import sphere
>>> x, v = sphere.normal_modes(prm, [[0.1, 0.1, 0.1]], [[0.0, np.pi / 8, 0.0]], radius=5.0)
>>> cfg = ob.ObserveConfig(msd=None, swim=ob.SwimConfig(segment=1000.0, window=(50.0, 500.0)))
>>> tables = measure_sphere(x, v, radius=5.0, dt=0.01, duration=2000.0, observe=cfg)
>>> bool(tables.swim.msd.max() < 1e-5)            # a small stroke: the centre of mass only quivers
True
"""
from __future__ import annotations

import math

import numpy as np

from . import model
from .analysis import FitConfig
from .ensemble import Ensemble
from .integration import Integration
from .model import Parameters
from .observables import ObserveConfig, SwimConfig
from .observables.base import check_sample_count
from .observables.poincare import crossings_table
from .results import EnsembleResult
from .tables import Tables, group_tables


def steps_for(duration: float, integration: Integration) -> int:
    """Number of steps for a duration, which must be a whole number of sample strides."""
    if not isinstance(duration, (int, float)) or not math.isfinite(duration) or duration <= 0:
        raise ValueError(f"duration must be a finite number > 0; got {duration!r}")
    dt, stride = integration.dt, integration.sample_stride
    n = round(duration / dt)
    if abs(n * dt - duration) > 1e-9 * duration or n % stride:
        raise ValueError(f"duration / dt = {duration / dt:g} must be a whole multiple of sample_stride ({stride})")
    check_sample_count(duration, integration.sample_dt)
    return n


def _integrate(ens: Ensemble, n_steps: int, slice_steps: int | None, progress) -> None:
    slice_steps = slice_steps or n_steps
    if slice_steps % ens.sample_stride:
        raise ValueError(f"slice_steps ({slice_steps}) must be a multiple of sample_stride ({ens.sample_stride})")
    while ens.steps < n_steps:
        ens.advance(min(slice_steps, n_steps - ens.steps))
        if progress is not None:
            progress(ens)


def simulate(q, v, *, dt: float, duration: float, integrator: str = "euler", precision: str = "f64",
             arch: str = "cpu", params: Parameters | None = None, sample_stride: int = 10,
             lanes: int | None = None, slice_steps: int | None = None, observe: ObserveConfig | None = None,
             progress=None, force: str = "divide") -> EnsembleResult:
    """Integrate the states (q, v) for ``duration`` with time step ``dt`` and return an EnsembleResult.

    The run is split into time slices of ``slice_steps`` steps (default: one slice) over the same device
    state; ``progress(ensemble)`` is called after each slice; ``force`` is the form of the springs' L / r
    (engine.kernels.forces: divide, rsqrt or auto).  See :class:`engine.ensemble.Ensemble` for every
    other parameter.
    """
    params = params or Parameters()
    integration = Integration(dt, integrator, precision, arch, sample_stride, force)
    n_steps = steps_for(duration, integration)
    ens = Ensemble(params, q, v, integration=integration, lanes=lanes, observe=observe)
    _integrate(ens, n_steps, slice_steps, progress)
    return ens.result()


def _labels(n: int, group, replica) -> tuple[np.ndarray, np.ndarray]:
    """The group and replica of n trajectories: as given, or one group of one replica each."""
    return (np.arange(n) if group is None else np.asarray(group),
            np.zeros(n, int) if replica is None else np.asarray(replica))


def measure_sphere(x, v, *, radius: float, group=None, replica=None, dt: float, duration: float,
                   observe: ObserveConfig | None = None, fit: FitConfig = FitConfig(), integrator: str = "verlet",
                   precision: str = "f64", arch: str = "cpu", params: Parameters | None = None,
                   sample_stride: int = 10, lanes: int | None = None, slice_steps: int | None = None,
                   progress=None, force: str = "divide") -> Tables:
    """:func:`measure` for the spherical model: states (N, 3, 3) on the sphere of ``radius``
    (engine.sphere_ensemble.SphereEnsemble), observables of the orientation (msd, multitau, bouts,
    ergodicity) and of the swim (default: the swim alone).  The tables' ``swim`` holds the arc
    displacement's moments and the summary its ``swim_*`` fits."""
    from . import sphere
    from .sphere_ensemble import SphereEnsemble

    params = params or Parameters()
    observe = observe if observe is not None else ObserveConfig(msd=None, swim=SwimConfig())
    integration = Integration(dt, integrator, precision, arch, sample_stride, force)
    n_steps = steps_for(duration, integration)
    observe.check_run(duration, integration.sample_dt)
    x, v = np.asarray(x, float), np.asarray(v, float)
    group, replica = _labels(x.shape[0], group, replica)
    ens = SphereEnsemble(params, x, v, radius=radius, integration=integration, lanes=lanes, observe=observe)
    _integrate(ens, n_steps, slice_steps, progress)
    return group_tables(ens.result(), ens.accumulators(), ens.observers, group, replica,
                        sphere.energy(params, x, v), fit=fit)


def measure(q, v, *, group=None, replica=None, dt: float, duration: float,
            observe: ObserveConfig | None = None, fit: FitConfig = FitConfig(),
            integrator: str = "euler", precision: str = "f64", arch: str = "cpu", params: Parameters | None = None,
            sample_stride: int = 10, lanes: int | None = None, slice_steps: int | None = None, seed: int = 0,
            progress=None, force: str = "divide") -> Tables:
    """Integrate with the observables of ``observe`` (default: the MSD) and return the per-group tables
    (engine.tables.Tables: summary with alpha, D, zeta(q), nu, Lyapunov; msd; bouts; series; poincare).

    ``group`` and ``replica`` (from engine.initial.replicas) default to one group per trajectory.  A
    series is kept for every trajectory.  ``force`` as for :func:`simulate`.
    """
    params = params or Parameters()
    observe = observe if observe is not None else ObserveConfig()
    integration = Integration(dt, integrator, precision, arch, sample_stride, force)
    n_steps = steps_for(duration, integration)
    observe.check_run(duration, integration.sample_dt)  # before integrating: no run is lost to its fits
    q, v = np.asarray(q, float), np.asarray(v, float)
    group, replica = _labels(q.shape[0], group, replica)
    ens = Ensemble(params, q, v, integration=integration, lanes=lanes, observe=observe, seed=seed)
    _integrate(ens, n_steps, slice_steps, progress)
    energy = model.energy(params, q, v)
    tables = group_tables(ens.result(), ens.accumulators(), ens.observers, group, replica, energy, fit=fit)
    if observe.series is not None:
        tables.series = observe.series.table(ens.points("series"), ens.sample_dt, group, replica)
    if observe.poincare is not None:
        tables.poincare = crossings_table(ens.points("poincare"), params)
        idx = tables.poincare.trajectory.to_numpy()
        tables.poincare.insert(1, "group", group[idx])
        tables.poincare.insert(2, "energy", energy[idx])
        tables.poincare_dropped = ens.dropped("poincare")
    return tables
