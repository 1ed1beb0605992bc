"""Exact microcanonical sampling of the energy shell at zero linear momentum and a given angular momentum.

The measure (derived in docs/physics.md, "The microcanonical measure at L = 0"): in the centre-of-mass
frame the mass-weighted Jacobi vectors rho = (rho1, rho2) in R^4 and their momenta pi = rho' are
canonical, H = |pi|^2/2 + V(rho), and L = a(rho) . pi with |a(rho)| = |rho|.  The Liouville measure
restricted to H = E and L = 0,

    d mu = delta(H - E) delta(L) d^4rho d^4pi,

is invariant under the flow (H and L are conserved).  For a fixed configuration the momenta lie on a
2-sphere of radius sqrt(2 (E - V)) in the 3-plane a . pi = 0, uniformly, and integrating them out
leaves the configuration density sqrt(E - V(rho)) / |rho|.  Through the Hopf map rho -> w (shape, with
|w| = |rho|^2 / 2) and the fibre angle theta1, d^4rho = d^3w d theta1 / (2 |w|), so

    shapes:       density  sqrt(E - V(w)) / |w|^(3/2)  on {V(w) < E} in R^3 (both signs of w3),
    orientation:  theta1 uniform in [0, 2 pi),
    momenta:      p = w' / (2 |w|) uniform on the sphere |w| |p|^2 = E - V(w)

(the horizontal part of the Hopf map is conformal, |w'| = |rho| |rho'|, so a uniform sphere of
momenta pi maps to a uniform sphere of p).  Any masses, stiffnesses and rest lengths.

At angular momentum L != 0 (docs/physics.md, "The microcanonical measure at fixed (E, L)") the
constraint a . pi = L is an affine 3-plane: pi = (L / |rho|^2) a + pi_h with pi_h in the plane a . pi = 0,
and |pi|^2 / 2 = |pi_h|^2 / 2 + L^2 / (2 I), I = |rho|^2 = 2 |w|.  The momenta are again a uniform
2-sphere, of radius sqrt(2 (E - V_eff)), about the rigid rotation (L / I) a, with the effective
potential V_eff = V + L^2 / (4 |w|), and the same integration gives the shape density
sqrt(E - V_eff(w)) / |w|^(3/2): every formula above with V replaced by V_eff, and the rigid rotation
carrying L added to the velocities.  L = 0 is the same code path and the same numbers.

Shapes are drawn by rejection from the better of two exact proposals (chosen by a pilot batch):
``box``, uniform in a box around {V < E} built from the spring-length bounds |r_ij - L_ij| <=
sqrt(2 E / k_ij) (r_ij^2 is linear in (|w|, w1, w2)), good at small E; and ``radial``, |w| with density
|w|^(1/2) on the same range and w / |w| uniform on the sphere, which needs no lower bound on |w| (so it
works at any E, collisions included).
"""
from __future__ import annotations

import math
from itertools import product

import numpy as np

from . import fixed_order, model
from .model import Parameters

PILOT = 1 << 14
"""Proposals per candidate in the pilot that picks the proposal with the higher acceptance."""
BATCH = 1 << 16
"""Proposals per rejection round."""
MAX_ROUNDS = 10_000


def _distance_to_shape(params: Parameters) -> np.ndarray:
    """The 3x3 matrix M with (|w|, w1, w2) = M (r12^2, r13^2, r23^2): the inverse of the linear map of
    :func:`engine.model.shape_squared_distances`, evaluated on three independent shapes."""
    basis = np.array([[1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [1.0, 0.0, 1.0]])  # (|w|, w1, w2) with w3 = 0
    w = np.column_stack([basis[:, 1], basis[:, 2], np.sqrt(np.clip(basis[:, 0]**2 - basis[:, 1]**2 - basis[:, 2]**2, 0, None))])
    s = model.shape_squared_distances(params, w)  # rows: s(basis_k); s = A x, so S = X A^T
    a = fixed_order.matmul(fixed_order.inverse(basis), s).T
    return fixed_order.inverse(a)


class ShapeBounds:
    """Bounds of the region V(w) < E: |w| in [w_lo, w_hi], w1 and w2 in boxes, |w3| in [w3_lo, w_hi]."""

    def __init__(self, params: Parameters, energy: float):
        reach = np.sqrt(2 * energy / params.stiffness)
        lo = np.clip(params.rest_lengths - reach, 0, None) ** 2
        hi = (params.rest_lengths + reach) ** 2
        corners = np.array(list(product(*zip(lo, hi))))  # the 8 corners of the box of r_ij^2
        x = fixed_order.matmul(corners, _distance_to_shape(params).T)  # (|w|, w1, w2) at the corners (linear: extremes there)
        self.w_lo, self.w_hi = max(float(x[:, 0].min()), 0.0), float(x[:, 0].max())
        self.w1 = float(x[:, 1].min()), float(x[:, 1].max())
        self.w2 = float(x[:, 2].min()), float(x[:, 2].max())
        planar = max(abs(self.w1[0]), abs(self.w1[1])) ** 2 + max(abs(self.w2[0]), abs(self.w2[1])) ** 2
        self.w3_lo = math.sqrt(max(self.w_lo**2 - planar, 0.0))


def effective_potential(params: Parameters, w: np.ndarray, L: float) -> np.ndarray:
    """V_eff(w) = V(w) + L^2 / (4 |w|): the shape potential plus the rotational energy L^2 / (2 I)."""
    v = model.shape_potential(params, w)
    return v + L**2 / (4 * np.linalg.norm(w, axis=-1)) if L else v


def _propose_box(b: ShapeBounds, energy: float, params: Parameters, rng, n: int, L: float = 0.0):
    """Uniform in the box, weight sqrt(E - V_eff) / |w|^(3/2) relative to its bound sqrt(E) / w_lo^(3/2)
    (V_eff >= V, so the box around {V < E} holds {V_eff < E})."""
    w3 = rng.uniform(b.w3_lo, b.w_hi, n) * rng.choice((-1.0, 1.0), n)
    w = np.column_stack([rng.uniform(*b.w1, n), rng.uniform(*b.w2, n), w3])
    wn = np.linalg.norm(w, axis=1)
    kinetic = energy - effective_potential(params, w, L)
    with np.errstate(invalid="ignore"):
        ratio = np.sqrt(np.clip(kinetic, 0, None) / energy) * (b.w_lo / wn) ** 1.5
    return w, (kinetic > 0) & (rng.uniform(size=n) < ratio)


def _propose_radial(b: ShapeBounds, energy: float, params: Parameters, rng, n: int, L: float = 0.0):
    """|w| with density |w|^(1/2) on [w_lo, w_hi] and a uniform direction; weight sqrt((E - V_eff) / E)."""
    lo, hi = b.w_lo**1.5, b.w_hi**1.5
    wn = (lo + rng.uniform(size=n) * (hi - lo)) ** (2 / 3)
    u = rng.standard_normal((n, 3))
    w = wn[:, None] * u / np.linalg.norm(u, axis=1)[:, None]
    kinetic = energy - effective_potential(params, w, L)
    return w, (kinetic > 0) & (rng.uniform(size=n) < np.sqrt(np.clip(kinetic, 0, None) / energy))


def _uniform_sphere(rng, n: int) -> np.ndarray:
    u = rng.standard_normal((n, 3))
    return u / np.linalg.norm(u, axis=1)[:, None]


def shapes(params: Parameters, energy: float, n: int, rng, L: float = 0.0) -> tuple[np.ndarray, str]:
    """n shapes w (n, 3) from the density sqrt(E - V_eff(w)) / |w|^(3/2) at angular momentum L, and the
    proposal used."""
    bounds = ShapeBounds(params, energy)
    proposals = {"radial": _propose_radial}
    if bounds.w_lo > 0:
        proposals["box"] = _propose_box
    rate = {name: f(bounds, energy, params, rng, PILOT, L)[1].mean() for name, f in proposals.items()}
    name = max(rate, key=rate.get)
    if rate[name] == 0:
        raise ValueError(f"microcanonical: no shape with V + L^2 / (2 I) < E = {energy:g} (L = {L:g}) found in "
                         f"{PILOT} proposals")
    propose = proposals[name]
    out, have = [], 0
    for _ in range(MAX_ROUNDS):
        if have >= n:
            break
        w, keep = propose(bounds, energy, params, rng, BATCH, L)
        out.append(w[keep])
        have += int(keep.sum())
    else:
        raise ValueError(f"microcanonical: acceptance too low at E = {energy:g}")
    return np.concatenate(out)[:n], name


def sample(params: Parameters, energy: float, n: int, seed: int | list[int] = 0,
           angular_momentum: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """n states (q, v) drawn from the microcanonical measure at energy E with P = 0 and L = ``angular_momentum``.

    Shapes from :func:`shapes`, theta1 uniform, reduced momenta uniform on their sphere, the round-off
    L and P of the map to Cartesian coordinates removed, the shape velocities scaled by
    sqrt((E - V_eff) / T) so that E is hit to round-off (a scaling keeps P = L = 0), then the rigid
    rotation carrying L added (engine.model.to_rest_frame), which adds exactly its L^2 / (2 I).
    """
    if not (np.isfinite(energy) and energy > 0):
        raise ValueError(f"energy must be finite and > 0; got {energy}")
    if n < 1:
        raise ValueError(f"n must be >= 1; got {n}")
    if not np.isfinite(angular_momentum):
        raise ValueError(f"angular_momentum must be finite; got {angular_momentum}")
    rng = np.random.default_rng(seed)
    L = float(angular_momentum)
    w, _ = shapes(params, energy, n, rng, L)
    wn = np.linalg.norm(w, axis=1)
    kinetic = energy - effective_potential(params, w, L)
    p = np.sqrt(kinetic / wn)[:, None] * _uniform_sphere(rng, n)
    q, v = model.shape_to_cartesian(params, w, p, rng.uniform(0, 2 * np.pi, n), 0.0)
    q, v = model.to_rest_frame(params, q, v)  # L and P of the map's round-off (1e-11 near collisions)
    t = model.kinetic_energy(params, v)
    rotation = L**2 / (2 * model.moment_of_inertia(params, q)) if L else 0.0
    v *= np.sqrt((energy - model.potential_energy(params, q) - rotation) / t)[:, None, None]
    if L:
        q, v = model.to_rest_frame(params, q, v, L)
    return q, v
