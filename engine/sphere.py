"""The harmonic three-body system on a sphere of radius R: the model, its conserved quantities, the
swimmer's position, zero-angular-momentum initial states and a RATTLE integrator, in NumPy
(docs/physics.md, "On a sphere").  This is the independent reference the ensemble kernel's spherical
model is to be tested against; the paper's closing prediction (swimming in curved space: Wisdom,
Science 299, 1865 (2003); Avron & Kenneth, New J. Phys. 8, 68 (2006)) is what it is for.

Masses m_i at x_i in R^3 on the sphere |x_i| = R, velocities tangent to it (x_i . v_i = 0), and springs
of stiffness k_ij and rest length L_ij along the chord d_ij = |x_i - x_j|:

    V = sum_{i<j} k_ij (d_ij - L_ij)^2 / 2,   T = sum_i m_i |v_i|^2 / 2,   E = T + V.

Chord, not geodesic, by default: the chord is the straight spring of the embedding, smooth everywhere
(the geodesic distance R arccos(x_i . x_j / R^2) has a derivative singular at antipodal points), and
the two differ by d^3 / (24 R^2), a relative (L / R)^2 / 24, so both have the plane as their limit and
the same first-order curvature correction up to that factor.  V and the constraint are invariant
under rotations about the centre, so the total angular momentum J = sum_i m_i x_i x v_i (a 3-vector)
is conserved; it plays the part of the plane's linear and angular momentum together (as R -> inf, near
the pole, J_x and J_y become R times the linear momentum and J_z the angular momentum).  At J = 0 the
triangle can still move by changing its shape: the swim.

RATTLE (Andersen 1983; Leimkuhler & Reich, Simulating Hamiltonian Dynamics, sec. 7.2) with the
constraints g_i = (|x_i|^2 - R^2) / 2: a half kick with the force and a radial multiplier, a drift whose
multiplier puts every mass back on the sphere exactly (a quadratic per mass), and a half kick whose
multiplier makes v_i tangent.  It is symplectic on the constrained phase space, second order and
time-reversible, keeps |x_i| = R to round-off, and conserves J (its constraint forces are radial and the
spring forces central, so neither exerts a torque about the centre); E oscillates at O(h^2).
"""
from __future__ import annotations

import numpy as np

from . import initial
from .model import PAIRS, Parameters


def chord_forces(params: Parameters, x: np.ndarray) -> np.ndarray:
    """-dV/dx (N, 3, 3) of the chord springs at positions x (N, 3, 3)."""
    f = np.zeros_like(x)
    for (i, j), k, rest in zip(PAIRS, params.stiffness, params.rest_lengths):
        r = x[:, i] - x[:, j]
        d = np.sqrt(np.sum(r * r, axis=-1, keepdims=True))
        push = -k * (d - rest) * r / d
        f[:, i] += push
        f[:, j] -= push
    return f


def geodesic_forces(params: Parameters, x: np.ndarray) -> np.ndarray:
    """-dV_g/dx (N, 3, 3) of springs along the geodesic g_ij = R arccos(x_i . x_j / R^2): dg/dx_i =
    -R x_j / (R^2 sin(g / R)) (the part along x_i, which the constraint removes, left in), singular where
    two masses are antipodal."""
    f = np.zeros_like(x)
    radius = np.linalg.norm(x[:, 0], axis=-1)[:, None]
    for (i, j), k, rest in zip(PAIRS, params.stiffness, params.rest_lengths):
        cos = np.clip(np.sum(x[:, i] * x[:, j], axis=-1, keepdims=True) / radius**2, -1.0, 1.0)
        angle = np.arccos(cos)
        pull = k * (radius * angle - rest) / (radius * np.sin(angle))  # -dV/dx_i = pull x_j
        f[:, i] += pull * x[:, j]
        f[:, j] += pull * x[:, i]
    return f


def chord_distances(x: np.ndarray) -> np.ndarray:
    """d_ij = |x_i - x_j| for the pairs (1,2), (1,3), (2,3): (N, 3)."""
    return np.stack([np.linalg.norm(x[:, i] - x[:, j], axis=-1) for i, j in PAIRS], axis=-1)


def geodesic_distances(x: np.ndarray) -> np.ndarray:
    """g_ij = R arccos(x_i . x_j / R^2), (N, 3)."""
    radius = np.linalg.norm(x[:, 0], axis=-1)[:, None]
    dots = np.stack([np.sum(x[:, i] * x[:, j], axis=-1) for i, j in PAIRS], axis=-1)
    return radius * np.arccos(np.clip(dots / radius**2, -1.0, 1.0))


def potential_energy(params: Parameters, x: np.ndarray, distances=chord_distances) -> np.ndarray:
    """V = sum k_ij (d_ij - L_ij)^2 / 2 along ``distances`` (chord by default, or geodesic_distances)."""
    return np.sum(params.stiffness / 2 * (distances(x) - params.rest_lengths) ** 2, axis=-1)


def energy(params: Parameters, x: np.ndarray, v: np.ndarray, distances=chord_distances) -> np.ndarray:
    return 0.5 * np.einsum("i,nij,nij->n", params.masses, v, v) + potential_energy(params, x, distances)


def angular_momentum(params: Parameters, x: np.ndarray, v: np.ndarray) -> np.ndarray:
    """J = sum_i m_i x_i x v_i, (N, 3)."""
    return np.einsum("i,nij->nj", params.masses, np.cross(x, v))


def position(params: Parameters, x: np.ndarray) -> np.ndarray:
    """The swimmer's position on the unit sphere: the centre of mass sum m_i x_i / M, normalised (N, 3)."""
    c = np.einsum("i,nij->nj", params.masses, x)
    return c / np.linalg.norm(c, axis=-1, keepdims=True)


def rattle_step(params: Parameters, x: np.ndarray, v: np.ndarray, h: float, radius: float,
                force=chord_forces) -> tuple[np.ndarray, np.ndarray]:
    """One RATTLE step of size h (positions and velocities (N, 3, 3), on the sphere of ``radius``).

    With d = h v + h^2 F / (2 m) the unconstrained displacement, the drift's multiplier c (x_new = x + d +
    c x) solves |x|^2 c^2 + 2 c (|x|^2 + x . d) + (|x|^2 - R^2 + 2 x . d + |d|^2) = 0 (the root near 0,
    written without cancellation), and the half-kicked velocity v + h F / (2 m) + (c / h) x is carried
    as such, never formed as (x_new - x) / h, which would lose the digits of x to the subtraction."""
    inv_m = (1.0 / params.masses)[None, :, None]
    kick = v + 0.5 * h * inv_m * force(params, x)
    d = h * kick
    xx = np.sum(x * x, axis=-1, keepdims=True)
    xd = np.sum(x * d, axis=-1, keepdims=True)
    b = xx + xd
    k = (xx - radius * radius) + 2 * xd + np.sum(d * d, axis=-1, keepdims=True)
    c = -k / (b + np.sqrt(b * b - xx * k))
    half = kick + (c / h) * x
    x_new = x + h * half
    u = half + 0.5 * h * inv_m * force(params, x_new)
    v_new = u - np.sum(u * x_new, axis=-1, keepdims=True) * x_new / np.sum(x_new * x_new, axis=-1, keepdims=True)
    return x_new, v_new


def integrate(params: Parameters, x: np.ndarray, v: np.ndarray, h: float, steps: int, radius: float,
              every: int = 1, force=chord_forces):
    """RATTLE for ``steps`` steps; returns the states every ``every`` steps from t = 0 ((K, N, 3, 3) each)."""
    xs, vs = [x.copy()], [v.copy()]
    for n in range(1, steps + 1):
        x, v = rattle_step(params, x, v, h, radius, force)
        if n % every == 0:
            xs.append(x.copy())
            vs.append(v.copy())
    return np.array(xs), np.array(vs)


def onto_sphere(q: np.ndarray, v: np.ndarray, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Planar states (N, 3, 2) (centre of mass at the origin) carried to the sphere around the north
    pole by the exponential map (azimuthal equidistant: a planar point at distance s in direction phi
    goes to the point at arc length s along the great circle in that direction), velocities by its
    differential.  Distances from the pole and the angles between them are kept; the chords between
    the masses shrink by O(s^2 / R^2)."""
    s = np.linalg.norm(q, axis=-1)
    safe = np.where(s > 0, s, 1.0)
    e = q / safe[..., None]                               # unit direction in the plane
    ds = np.sum(v * e, axis=-1)                           # radial and angular planar velocity
    dphi_s = e[..., 0] * v[..., 1] - e[..., 1] * v[..., 0]  # s dphi/dt
    ang = s / radius
    sin, cos = np.sin(ang), np.cos(ang)
    x = np.concatenate([radius * sin[..., None] * e, radius * cos[..., None]], axis=-1)
    radial = np.concatenate([cos[..., None] * e, -sin[..., None]], axis=-1)    # d/ds of the point, unit
    across = np.concatenate([np.stack([-e[..., 1], e[..., 0]], axis=-1), np.zeros_like(s)[..., None]], axis=-1)
    scale = np.where(s > 0, radius * sin / safe, 1.0)     # the azimuthal circle's radius over s
    vv = ds[..., None] * radial + (dphi_s * scale)[..., None] * across
    return x, vv


def without_angular_momentum(params: Parameters, x: np.ndarray, v: np.ndarray) -> np.ndarray:
    """v with the rigid rotation omega x x that carries J removed (I omega = J, I the inertia tensor about
    the centre): J = 0 after, and v stays tangent ((omega x x_i) . x_i = 0)."""
    m = params.masses
    r2 = np.sum(x * x, axis=-1)
    inertia = (np.einsum("i,ni->n", m, r2)[:, None, None] * np.eye(3)
               - np.einsum("i,nij,nik->njk", m, x, x))
    omega = np.linalg.solve(inertia, angular_momentum(params, x, v)[..., None])[..., 0]
    return v - np.cross(omega[:, None, :], x)


def normal_modes(params: Parameters, amplitudes, phases, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """The paper's normal-mode family carried onto the sphere (:func:`onto_sphere` of
    engine.initial.normal_modes), at J = 0 (:func:`without_angular_momentum`)."""
    q, v = initial.normal_modes(params, amplitudes, phases)
    x, vx = onto_sphere(q, v, radius)
    return x, without_angular_momentum(params, x, vx)


def replicas(params: Parameters, x: np.ndarray, v: np.ndarray, n_replicas: int, perturbation: float, seed: int,
             radius: float):
    """engine.initial.replicas on the sphere: replica 0 is the state itself, replica r > 0 has Gaussian
    perturbations of standard deviation ``perturbation`` added to every component, then the masses put
    back on the sphere (along the radius), the velocities made tangent and J = 0 restored
    (:func:`without_angular_momentum`).  Group-major order; returns (x, v, group, replica)."""
    xx, vv, group, replica = initial.perturbed_copies(x, v, n_replicas, perturbation, seed)
    kick = replica > 0
    xk = xx[kick] * (radius / np.linalg.norm(xx[kick], axis=-1, keepdims=True))
    vk = vv[kick] - np.sum(vv[kick] * xk, axis=-1, keepdims=True) * xk / radius**2
    xx[kick], vv[kick] = xk, without_angular_momentum(params, xk, vk)
    return xx, vv, group, replica


def orientation_at_pole(x: np.ndarray) -> np.ndarray:
    """theta1 seen from the north pole: the angle of r1 - r2 projected on the pole's tangent plane (the
    plane's theta1 in the flat limit, near the pole)."""
    r = x[:, 0] - x[:, 1]
    return np.arctan2(r[:, 1], r[:, 0])


__all__ = ["angular_momentum", "chord_distances", "chord_forces", "energy", "geodesic_distances", "geodesic_forces",
           "integrate", "normal_modes", "onto_sphere", "orientation_at_pole", "position", "potential_energy",
           "rattle_step", "replicas", "without_angular_momentum"]
