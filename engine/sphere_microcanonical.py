"""Exact microcanonical sampling of the triangle on a sphere at zero total angular momentum J = 0 (the
analogue of the plane's L = 0, P = 0: engine.microcanonical), docs/physics.md "On a sphere".

The measure.  Positions x_i on the sphere |x| = R, tangent momenta p_i = m_i v_i; in mass-weighted
momenta y_i = p_i / sqrt(m_i) the energy is |y|^2 / 2 + V(x) and J = sum_i sqrt(m_i) x_i x y_i = B y with
B B^T = sum_i m_i (R^2 1 - x_i x_i^T) = I(x), the inertia tensor about the centre.  The Liouville measure
restricted to H = E and J = 0,

    d mu = delta(H - E) delta^3(J) dsigma(x_1) dsigma(x_2) dsigma(x_3) d^6 y,

(dsigma the area on the sphere) is invariant under the flow, since H and J are conserved.  For fixed
positions, delta^3(B y) = delta^3(y_par) / sqrt(det I) keeps the 3-space J = 0 of momenta, where
delta(E - V - |y|^2 / 2) leaves a 2-sphere of radius sqrt(2 (E - V)), uniformly; its area over the
radius gives the configuration density

    positions:  sqrt(E - V(x)) / sqrt(det I(x))  on {V < E} in (S^2)^3, with respect to the area,
    momenta:    y uniform on the sphere |y|^2 = 2 (E - V) in the 3-space {tangent, J = 0}.

Sampling.  The density is invariant under rotations about the centre, so mass 1 is drawn at the north
pole, mass 2 at azimuth 0 and mass 3 anywhere, and the triangle is then turned by a uniformly random
rotation.  Masses 2 and 3 are proposed uniformly on the spherical bands where their chords to mass 1
can have V < E, |d_1j - L_1j| <= sqrt(2 E / k_1j) (uniform in the cosine of the polar angle: the area),
and accepted with probability sqrt(E - V) / sqrt(det I) over a bound of it (a pilot's maximum times
:data:`BOUND_MARGIN`; a larger weight raises the bound and restarts, so the draw is exact).  The momenta
are an isotropic Gaussian in y, made tangent and freed of its rigid rotation (both orthogonal projections
in the mass-weighted metric: engine.sphere.without_angular_momentum), scaled to |y|^2 = 2 (E - V).
"""
from __future__ import annotations

import math

import numpy as np

from .model import Parameters
from .sphere import potential_energy, without_angular_momentum

BATCH = 1 << 15
"""Proposals per rejection round."""
BOUND_MARGIN = 1.5
"""The acceptance bound: this factor over the largest weight of a pilot batch."""
MAX_ROUNDS = 10_000


def inertia_determinant(params: Parameters, x: np.ndarray) -> np.ndarray:
    """det I(x), I = sum_i m_i (|x_i|^2 1 - x_i x_i^T) the inertia tensor about the centre, (N,)."""
    m = params.masses
    r2 = np.sum(x * x, axis=-1)
    inertia = np.einsum("i,ni->n", m, r2)[:, None, None] * np.eye(3) - np.einsum("i,nij,nik->njk", m, x, x)
    return np.linalg.det(inertia)


def _band(rng, n: int, lo: float, hi: float, radius: float, azimuth: bool) -> np.ndarray:
    """n points uniform (in area) on the band of chords [lo, hi] from the north pole; azimuth 0 unless
    ``azimuth``."""
    cos = rng.uniform(1 - hi**2 / (2 * radius**2), 1 - lo**2 / (2 * radius**2), n)
    phi = rng.uniform(0, 2 * math.pi, n) if azimuth else np.zeros(n)
    sin = np.sqrt(np.clip(1 - cos**2, 0, None))
    return radius * np.stack([sin * np.cos(phi), sin * np.sin(phi), cos], axis=-1)


def _proposals(params: Parameters, energy: float, radius: float, rng, n: int):
    """n triangles with mass 1 at the pole, mass 2 at azimuth 0, and their weights sqrt(E - V) / sqrt(det I)."""
    reach = np.sqrt(2 * energy / params.stiffness)
    bands = []
    for j in (1, 2):  # the springs (1,2) and (1,3): PAIRS[0], PAIRS[1]
        lo = max(params.rest_lengths[j - 1] - reach[j - 1], 0.0)
        hi = min(params.rest_lengths[j - 1] + reach[j - 1], 2 * radius)
        bands.append((lo, hi))
    x = np.zeros((n, 3, 3))
    x[:, 0, 2] = radius
    x[:, 1] = _band(rng, n, *bands[0], radius, azimuth=False)
    x[:, 2] = _band(rng, n, *bands[1], radius, azimuth=True)
    slack = energy - potential_energy(params, x)
    weight = np.sqrt(np.clip(slack, 0, None)) / np.sqrt(inertia_determinant(params, x))
    return x, weight


def random_rotations(rng, n: int) -> np.ndarray:
    """n rotation matrices uniform on SO(3) (from uniform unit quaternions), (n, 3, 3)."""
    q = rng.normal(size=(n, 4))
    w, a, b, c = (q / np.linalg.norm(q, axis=1, keepdims=True)).T
    return np.stack([np.stack([1 - 2 * (b * b + c * c), 2 * (a * b - c * w), 2 * (a * c + b * w)], -1),
                     np.stack([2 * (a * b + c * w), 1 - 2 * (a * a + c * c), 2 * (b * c - a * w)], -1),
                     np.stack([2 * (a * c - b * w), 2 * (b * c + a * w), 1 - 2 * (a * a + b * b)], -1)], axis=1)


def sample(params: Parameters, energy: float, n: int, radius: float, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """n states (positions, velocities (n, 3, 3)) from the microcanonical measure at energy E and J = 0
    on the sphere of ``radius`` (module docstring)."""
    if not (math.isfinite(energy) and energy > 0):
        raise ValueError(f"energy must be a finite number > 0; got {energy!r}")
    if not (math.isfinite(radius) and radius > 0):
        raise ValueError(f"radius must be a finite number > 0; got {radius!r}")
    if min(params.rest_lengths) <= 0:
        raise ValueError("the spherical model needs rest lengths > 0")
    rng = np.random.default_rng(seed)
    bound = BOUND_MARGIN * _proposals(params, energy, radius, rng, BATCH)[1].max()
    if not bound > 0:
        raise ValueError(f"no triangle on the sphere of radius {radius:g} has V < E = {energy:g}")
    kept, count = [], 0
    for _ in range(MAX_ROUNDS):
        x, weight = _proposals(params, energy, radius, rng, BATCH)
        if weight.max() > bound:  # the bound was too low: start again above this weight
            bound, kept, count = BOUND_MARGIN * weight.max(), [], 0
            continue
        accepted = x[rng.uniform(0, bound, BATCH) < weight]
        kept.append(accepted)
        count += len(accepted)
        if count >= n:
            break
    else:
        raise RuntimeError(f"the rejection sampler kept {count} of {n} states in {MAX_ROUNDS} rounds")
    x = np.concatenate(kept)[:n]
    x = np.einsum("nij,nkj->nki", random_rotations(rng, n), x)
    x *= radius / np.linalg.norm(x, axis=-1, keepdims=True)  # the rotation's round-off, off the sphere
    y = rng.normal(size=x.shape)
    u = y / np.sqrt(params.masses)[None, :, None]
    u -= np.sum(u * x, axis=-1, keepdims=True) * x / radius**2
    u = without_angular_momentum(params, x, u)
    kinetic = 0.5 * np.einsum("i,nij,nij->n", params.masses, u, u)
    u *= np.sqrt((energy - potential_energy(params, x)) / kinetic)[:, None, None]
    return x, u


__all__ = ["inertia_determinant", "random_rotations", "sample"]
