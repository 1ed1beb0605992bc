"""The harmonic three-body model: parameters, coordinate maps, conserved quantities, linear modes.

Three point masses in the plane joined pairwise by springs (paper eq. `hamiltonian`)::

    H = sum_i |p_i|^2 / (2 m_i) + sum_<ij> k_ij / 2 (r_ij - L_ij)^2

A state is a pair of arrays ``q, v`` of shape ``(N, 3, 2)``: positions and velocities of the three
masses (index 0, 1, 2 are masses 1, 2, 3), for ``N`` independent triangles.  Pairs are ordered
``(1,2), (1,3), (2,3)`` everywhere (stiffness, rest lengths, distances).

Coordinates (SI "Reduction to Shape Space", with the typo in rho2 corrected, see docs/physics.md):

* mass-weighted Jacobi vectors
  ``rho1 = sqrt(mu1) (r1 - r2)``,  ``mu1 = m1 m2 / (m1 + m2)``,
  ``rho2 = sqrt(mu2) (r3 - (m1 r1 + m2 r2)/(m1 + m2))``,  ``mu2 = (m1 + m2) m3 / M``;
  in the centre-of-mass frame ``T = (|rho1'|^2 + |rho2'|^2) / 2``;
* shape variables (Hopf map) ``w1 = (|rho1|^2 - |rho2|^2)/2``, ``w2 = rho1.rho2``,
  ``w3 = -rho1 x rho2`` and ``w = |w| = (|rho1|^2 + |rho2|^2)/2``;
* reduced momenta ``p = w' / (2 w)``, so that at zero angular momentum ``T = w |p|^2``;
* orientation ``theta1`` = angle of ``r12 = r1 - r2`` with the x axis.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from . import fixed_order

PAIRS = ((0, 1), (0, 2), (1, 2))
"""Mass index pairs of the three springs, in the order (1,2), (1,3), (2,3)."""

SQRT3 = math.sqrt(3.0)

SI_DYNAMICAL_MATRIX = 0.25 * np.array(
    [
        [-2, 1, 1, 0, SQRT3, -SQRT3],
        [1, -5, 4, SQRT3, -SQRT3, 0],
        [1, 4, -5, -SQRT3, 0, SQRT3],
        [0, SQRT3, -SQRT3, -6, 3, 3],
        [SQRT3, -SQRT3, 0, 3, -3, 0],
        [-SQRT3, 0, SQRT3, 3, 0, -3],
    ]
)
"""SI "Cartesian Linearization": d^2/dt^2 (dx1,dx2,dx3,dy1,dy2,dy3) = (k/m) SI_DYNAMICAL_MATRIX @ (...)."""

SI_B_MATRIX = np.array(
    [
        [0, SQRT3, -SQRT3, -2, 1, 1],
        [1 / SQRT3, -2 / SQRT3, 1 / SQRT3, -1, 0, 1],
        [-1 / SQRT3, -1 / SQRT3, 2 / SQRT3, -1, 1, 0],
        [-SQRT3 / 2, 0, 0, 0.5, 0, 1],
        [SQRT3 / 2, 0, 0, 0.5, 1, 0],
        [1, 1, 1, 0, 0, 0],
    ]
)
"""SI's normal-mode matrix ``u = B dr`` (ordering x1,x2,x3,y1,y2,y3): u1 symmetric stretch (sqrt 3),
u2, u3 the degenerate pair (sqrt(3/2)), u4..u6 zero modes."""


def _as_triple(name: str, value, allow_zero: bool = False) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(3, float(arr))
    if arr.shape != (3,):
        raise ValueError(f"{name} must be one number or a list of three numbers, got {value!r}")
    if not np.all(np.isfinite(arr)) or np.any(arr < 0) or (np.any(arr == 0) and not allow_zero):
        raise ValueError(f"{name} must be finite and {'>= 0' if allow_zero else '> 0'}, got {arr.tolist()}")
    return arr


@dataclass(frozen=True)
class Parameters:
    """Masses ``m_i`` and springs ``k_ij``, ``L_ij`` (pairs ordered (1,2), (1,3), (2,3)).

    Defaults are the paper's: m = 1, k = 1, L = 2 (equilateral equilibrium, time unit sqrt(m/k)).
    A single number is broadcast to all three.
    """

    masses: np.ndarray = field(default_factory=lambda: np.ones(3))
    stiffness: np.ndarray = field(default_factory=lambda: np.ones(3))
    rest_lengths: np.ndarray = field(default_factory=lambda: np.full(3, 2.0))

    def __post_init__(self):
        object.__setattr__(self, "masses", _as_triple("masses", self.masses))
        object.__setattr__(self, "stiffness", _as_triple("stiffness", self.stiffness))
        object.__setattr__(self, "rest_lengths", _as_triple("rest_lengths", self.rest_lengths, allow_zero=True))
        a, b, c = sorted(self.rest_lengths)
        if a + b <= c and not self.zero_rest_length:
            raise ValueError(
                f"rest_lengths {self.rest_lengths.tolist()} violate the triangle inequality: "
                "no triangular equilibrium exists (all three zero is the integrable limit, allowed)"
            )

    @property
    def zero_rest_length(self) -> bool:
        """True for springs of zero rest length: the integrable limit (three isotropic 2-D oscillators in
        Jacobi coordinates, docs/physics.md), with no equilibrium triangle and no collision singularity."""
        return bool(np.all(self.rest_lengths == 0.0))

    @property
    def collision_energy(self) -> float:
        """A lower bound on the energy at which two masses can meet, min k_ij L_ij^2 / 2 (the spring's own
        energy at r_ij = 0; exactly 2 for the paper's parameters); inf for zero rest length, where r_ij = 0 is no
        singularity of the force (theta1 is undefined only on that measure-zero set)."""
        return np.inf if self.zero_rest_length else float(np.min(self.stiffness * self.rest_lengths**2) / 2)

    @property
    def total_mass(self) -> float:
        return float(self.masses.sum())

    @property
    def is_paper(self) -> bool:
        """True for the paper's uniform parameters m = 1, k = 1, L = 2."""
        return bool(
            np.all(self.masses == 1.0) and np.all(self.stiffness == 1.0) and np.all(self.rest_lengths == 2.0)
        )

    @property
    def jacobi_reduced_masses(self) -> tuple[float, float]:
        m1, m2, m3 = self.masses
        return m1 * m2 / (m1 + m2), (m1 + m2) * m3 / (m1 + m2 + m3)


# ----------------------------------------------------------------------------- conserved quantities


def pair_distances(q: np.ndarray) -> np.ndarray:
    """Distances ``r_ij``, shape (N, 3), pairs ordered (1,2), (1,3), (2,3)."""
    return np.stack([np.linalg.norm(q[:, i] - q[:, j], axis=-1) for i, j in PAIRS], axis=-1)


def potential_energy(params: Parameters, q: np.ndarray) -> np.ndarray:
    """``V = sum_<ij> k_ij/2 (r_ij - L_ij)^2``."""
    r = pair_distances(q)
    return 0.5 * np.sum(params.stiffness * (r - params.rest_lengths) ** 2, axis=-1)


def kinetic_energy(params: Parameters, v: np.ndarray) -> np.ndarray:
    return 0.5 * np.sum(params.masses[:, None] * v**2, axis=(-2, -1))


def energy(params: Parameters, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Total energy H of each triangle (paper eq. `hamiltonian`)."""
    return kinetic_energy(params, v) + potential_energy(params, q)


def centre_of_mass(params: Parameters, x: np.ndarray) -> np.ndarray:
    return np.einsum("i,nid->nd", params.masses, x) / params.total_mass


def linear_momentum(params: Parameters, v: np.ndarray) -> np.ndarray:
    """``P = sum_i m_i v_i``, shape (N, 2)."""
    return np.einsum("i,nid->nd", params.masses, v)


def angular_momentum(params: Parameters, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``L = sum_i m_i (r_i - R) x (v_i - V)`` about the centre of mass, shape (N,)."""
    dq = q - centre_of_mass(params, q)[:, None]
    dv = v - centre_of_mass(params, v)[:, None]
    return np.einsum("i,ni->n", params.masses, fixed_order.cross(dq, dv))


def moment_of_inertia(params: Parameters, q: np.ndarray) -> np.ndarray:
    """``I = sum_i m_i |r_i|^2`` of positions with the centre of mass at the origin, shape (N,); in shape
    coordinates I = 2 |w| (the mass-weighted Jacobi vectors have |rho1|^2 + |rho2|^2 = 2 |w|)."""
    return np.einsum("i,ni->n", params.masses, np.sum(q**2, axis=-1))


def to_rest_frame(params: Parameters, q: np.ndarray, v: np.ndarray, L=0.0) -> tuple[np.ndarray, np.ndarray]:
    """Move the centre of mass to the origin at rest, and set the angular momentum to ``L`` (a number or
    one per state; 0 by default) by a rigid rotation: v -= (L(q, v) - L_target) / I  z x r.

    At L_target = 0 this is how the linear-mode initial conditions lose the second-order angular momentum
    the linear map leaves (docs/physics.md, "Readings of the paper").  A rigid rotation adds
    (L_target^2 - L^2) / (2 I) to the kinetic energy and changes nothing else (T = T_shape + L^2 / (2 I)).
    """
    q = q - centre_of_mass(params, q)[:, None]
    v = v - centre_of_mass(params, v)[:, None]
    omega = (angular_momentum(params, q, v) - np.asarray(L, dtype=float)) / moment_of_inertia(params, q)
    # v -= Omega z x r,  z x (x, y) = (-y, x)
    v = v - omega[:, None, None] * np.stack([-q[..., 1], q[..., 0]], axis=-1)
    return q, v


# ----------------------------------------------------------------------------- coordinate maps


def cartesian_to_jacobi(params: Parameters, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mass-weighted Jacobi vectors (rho1, rho2) of positions (or, linearly, velocities) x (N,3,2)."""
    m1, m2, _ = params.masses
    mu1, mu2 = params.jacobi_reduced_masses
    rho1 = math.sqrt(mu1) * (x[:, 0] - x[:, 1])
    rho2 = math.sqrt(mu2) * (x[:, 2] - (m1 * x[:, 0] + m2 * x[:, 1]) / (m1 + m2))
    return rho1, rho2


def jacobi_to_cartesian(params: Parameters, rho1: np.ndarray, rho2: np.ndarray) -> np.ndarray:
    """Inverse of :func:`cartesian_to_jacobi` in the centre-of-mass frame (R = 0)."""
    m1, m2, m3 = params.masses
    mu1, mu2 = params.jacobi_reduced_masses
    m12 = m1 + m2
    d12 = rho1 / math.sqrt(mu1)
    d3 = rho2 / math.sqrt(mu2)  # r3 - R12
    r3 = m12 / params.total_mass * d3
    r12_centre = -m3 / params.total_mass * d3
    r1 = r12_centre + m2 / m12 * d12
    r2 = r12_centre - m1 / m12 * d12
    return np.stack([r1, r2, r3], axis=1)


def shape_coordinates(params: Parameters, q: np.ndarray) -> np.ndarray:
    """Shape coordinates w (N, 3) of positions q (N, 3, 2) (the Hopf map of the Jacobi vectors; w3 > 0 for
    the equilibrium's orientation, 0 on the collinear shapes)."""
    return jacobi_to_shape(*cartesian_to_jacobi(params, q))


def jacobi_to_shape(rho1: np.ndarray, rho2: np.ndarray) -> np.ndarray:
    """Shape variables w = (w1, w2, w3) (Hopf map), shape (N, 3)."""
    return np.stack(
        [
            0.5 * (np.sum(rho1**2, -1) - np.sum(rho2**2, -1)),
            np.sum(rho1 * rho2, -1),
            -fixed_order.cross(rho1, rho2),
        ],
        axis=-1,
    )


def shape_velocity(rho1, rho2, rho1_dot, rho2_dot) -> np.ndarray:
    """Time derivative of w along (rho, rho')."""
    return np.stack(
        [
            np.sum(rho1 * rho1_dot, -1) - np.sum(rho2 * rho2_dot, -1),
            np.sum(rho1_dot * rho2, -1) + np.sum(rho1 * rho2_dot, -1),
            -(fixed_order.cross(rho1_dot, rho2) + fixed_order.cross(rho1, rho2_dot)),
        ],
        axis=-1,
    )


@dataclass(frozen=True)
class ShapeState:
    """Reduced description of N triangles: shape w, reduced momenta p = w'/(2w), orientation theta1,
    and the angular momentum L (zero for every state this project integrates)."""

    w: np.ndarray
    p: np.ndarray
    theta1: np.ndarray
    angular_momentum: np.ndarray


def cartesian_to_shape(params: Parameters, q: np.ndarray, v: np.ndarray) -> ShapeState:
    """Cartesian state -> (w, p, theta1, L).  theta1 is the wrapped angle of r12 in (-pi, pi]."""
    q, v = q - centre_of_mass(params, q)[:, None], v - centre_of_mass(params, v)[:, None]
    rho1, rho2 = cartesian_to_jacobi(params, q)
    rho1_dot, rho2_dot = cartesian_to_jacobi(params, v)
    w = jacobi_to_shape(rho1, rho2)
    w_dot = shape_velocity(rho1, rho2, rho1_dot, rho2_dot)
    wn = np.linalg.norm(w, axis=-1)
    r12 = q[:, 0] - q[:, 1]
    theta1 = np.arctan2(r12[:, 1], r12[:, 0])
    ang = fixed_order.cross(rho1, rho1_dot) + fixed_order.cross(rho2, rho2_dot)
    return ShapeState(w=w, p=w_dot / (2 * wn[:, None]), theta1=theta1, angular_momentum=ang)


def theta1_rate(w: np.ndarray, w_dot: np.ndarray, angular_momentum=0.0) -> np.ndarray:
    """The connection, paper eq. `theta1`: theta1' = (w2 w3' - w3 w2') / (2 w (w + w1)) + L / (2 w)."""
    wn = np.linalg.norm(w, axis=-1)
    geometric = (w[..., 1] * w_dot[..., 2] - w[..., 2] * w_dot[..., 1]) / (2 * wn * (wn + w[..., 0]))
    return geometric + angular_momentum / (2 * wn)


def shape_to_cartesian(
    params: Parameters, w: np.ndarray, p: np.ndarray, theta1, angular_momentum=0.0
) -> tuple[np.ndarray, np.ndarray]:
    """(w, p, theta1, L) -> Cartesian (q, v) in the centre-of-mass frame.

    rho1 = sqrt(w + w1) e(theta1), rho2 = sqrt(w - w1) e(theta1 + beta) with beta = atan2(-w3, w2);
    theta1' follows from the connection (paper eq. `theta1`).  Undefined on the collision ray
    w + w1 = 0 (rho1 = 0) and where rho2 = 0.
    """
    w = np.atleast_2d(w)
    p = np.atleast_2d(p)
    n = w.shape[0]
    theta1 = np.broadcast_to(np.asarray(theta1, dtype=float), (n,))
    wn = np.linalg.norm(w, axis=-1)
    w_dot = 2 * wn[:, None] * p
    wn_dot = np.sum(w * w_dot, -1) / wn
    a, b = np.sqrt(wn + w[:, 0]), np.sqrt(wn - w[:, 0])
    a_dot = (wn_dot + w_dot[:, 0]) / (2 * a)
    b_dot = (wn_dot - w_dot[:, 0]) / (2 * b)
    beta = np.arctan2(-w[:, 2], w[:, 1])
    beta_dot = (w[:, 2] * w_dot[:, 1] - w[:, 1] * w_dot[:, 2]) / (w[:, 1] ** 2 + w[:, 2] ** 2)
    theta_dot = theta1_rate(w, w_dot, angular_momentum)

    def unit(angle):
        return np.stack([np.cos(angle), np.sin(angle)], -1)

    def perp(angle):
        return np.stack([-np.sin(angle), np.cos(angle)], -1)

    phi2 = theta1 + beta
    rho1 = a[:, None] * unit(theta1)
    rho2 = b[:, None] * unit(phi2)
    rho1_dot = a_dot[:, None] * unit(theta1) + (a * theta_dot)[:, None] * perp(theta1)
    rho2_dot = b_dot[:, None] * unit(phi2) + (b * (theta_dot + beta_dot))[:, None] * perp(phi2)
    return jacobi_to_cartesian(params, rho1, rho2), jacobi_to_cartesian(params, rho1_dot, rho2_dot)


def shape_squared_distances(params: Parameters, w: np.ndarray) -> np.ndarray:
    """Squared pair distances r_ij^2 (N, 3) of shapes w (N, 3), pairs ordered (1,2), (1,3), (2,3).

    From |rho1|^2 = w + w1, |rho2|^2 = w - w1, rho1.rho2 = w2 and r3 - r1 = rho2/sqrt(mu2) - (m2/m12)
    rho1/sqrt(mu1), r3 - r2 = rho2/sqrt(mu2) + (m1/m12) rho1/sqrt(mu1): linear in (w, w1, w2), and
    independent of w3's sign (a triangle and its mirror image have the same sides).
    """
    w = np.atleast_2d(w)
    m1, m2, _ = params.masses
    mu1, mu2 = params.jacobi_reduced_masses
    wn = np.linalg.norm(w, axis=-1)
    s1, s2, cross = (wn + w[:, 0]) / mu1, (wn - w[:, 0]) / mu2, w[:, 1] / math.sqrt(mu1 * mu2)
    f1, f2 = m1 / (m1 + m2), m2 / (m1 + m2)
    return np.stack([s1, s2 + f2**2 * s1 - 2 * f2 * cross, s2 + f1**2 * s1 + 2 * f1 * cross], axis=-1)


def shape_potential(params: Parameters, w: np.ndarray) -> np.ndarray:
    """V(w) = sum_<ij> k_ij/2 (r_ij(w) - L_ij)^2 on shape space."""
    r = np.sqrt(np.clip(shape_squared_distances(params, w), 0.0, None))
    return 0.5 * np.sum(params.stiffness * (r - params.rest_lengths) ** 2, axis=-1)


def shape_energy(params: Parameters, w: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Reduced Hamiltonian H_red = w |p|^2 + V(w) (zero angular momentum)."""
    return np.linalg.norm(w, axis=-1) * np.sum(np.atleast_2d(p)**2, -1) + shape_potential(params, w)


# ----------------------------------------------------------------------------- equilibrium and modes


def equilibrium_positions(params: Parameters) -> np.ndarray:
    """An equilibrium triangle (r_ij = L_ij), centre of mass at the origin, r23 along +x, mass 1 above,
    so that w3 > 0.  For the paper's parameters this is the SI's linearisation point."""
    l12, l13, l23 = params.rest_lengths
    # place r2 = (0, 0), r3 = (l23, 0), r1 above the x axis
    x1 = (l12**2 - l13**2 + l23**2) / (2 * l23)
    y1 = math.sqrt(max(l12**2 - x1**2, 0.0))
    q = np.array([[[x1, y1], [0.0, 0.0], [l23, 0.0]]])
    return q - centre_of_mass(params, q)[:, None]


def equilibrium_shape(params: Parameters) -> np.ndarray:
    """w at equilibrium, shape (3,).  (0, 0, 2) for the paper's parameters."""
    return shape_coordinates(params, equilibrium_positions(params))[0]


def potential_hessian(params: Parameters, q: np.ndarray) -> np.ndarray:
    """Analytic Hessian of V at one configuration q (3, 2), in the SI ordering (x1,x2,x3,y1,y2,y3).

    For each spring with unit vector n and length r: d^2V = k [n n^T + (1 - L/r)(I - n n^T)].
    """
    hess = np.zeros((6, 6))
    for (i, j), k, rest in zip(PAIRS, params.stiffness, params.rest_lengths):
        d = q[i] - q[j]
        r = float(np.linalg.norm(d))
        n = d / r
        block = k * (np.outer(n, n) + (1 - rest / r) * (np.eye(2) - np.outer(n, n)))
        for a, sa in ((i, 1.0), (j, -1.0)):
            for b, sb in ((i, 1.0), (j, -1.0)):
                for da in range(2):
                    for db in range(2):
                        hess[da * 3 + a, db * 3 + b] += sa * sb * block[da, db]
    return hess


@dataclass(frozen=True)
class NormalModes:
    """Linear normal modes about :func:`equilibrium_positions`.

    ``B`` maps a displacement ``dr`` (SI ordering x1,x2,x3,y1,y2,y3) to mode coordinates ``u = B dr``;
    rows 0..2 are the vibrations (ordered as the SI: the highest, symmetric-stretch frequency first),
    rows 3..5 the zero modes.  ``frequencies`` has the six omega_l (0 for the zero modes).
    """

    B: np.ndarray
    frequencies: np.ndarray
    dynamical_matrix: np.ndarray


def normal_modes(params: Parameters, numeric: bool = False) -> NormalModes:
    """Normal modes from the Hessian: ``dr'' = A dr`` with ``A = -M^-1 Hess V``.

    For the paper's parameters the SI's B matrix is returned (its rows are left eigenvectors of A:
    checked by the tests), so amplitudes A_i mean exactly what they mean in the paper.  Otherwise the
    rows are the left eigenvectors of A from a symmetric eigen-decomposition of M^-1/2 Hess M^-1/2,
    scaled to the SI's row norms (sqrt 12 for the first vibration, 2 for the others); the basis of a
    degenerate eigenspace is then whatever the decomposition returns.  ``numeric=True`` forces the
    numerical path for the paper's parameters too (the tests compare it with the SI).
    """
    hess = potential_hessian(params, equilibrium_positions(params)[0])
    m6 = np.concatenate([params.masses, params.masses])
    dyn = -hess / m6[:, None]
    if params.is_paper and not numeric:
        return NormalModes(B=SI_B_MATRIX.copy(), frequencies=np.array([SQRT3, *[math.sqrt(1.5)] * 2, 0, 0, 0]),
                           dynamical_matrix=dyn)
    minv_sqrt = 1 / np.sqrt(m6)
    evals, evecs = np.linalg.eigh(minv_sqrt[:, None] * hess * minv_sqrt[None, :])
    order = np.argsort(-evals)
    evals, evecs = evals[order], evecs[:, order]
    # left eigenvector of A = -M^-1 H:  y^T A = lambda y^T  with y = M^{1/2} e
    rows = (evecs * np.sqrt(m6)[:, None]).T
    norms = np.array([math.sqrt(12.0), 2.0, 2.0, 2.0, 2.0, 2.0])
    rows = rows / np.linalg.norm(rows, axis=1)[:, None] * norms[:, None]
    freqs = np.sqrt(np.clip(evals, 0.0, None))
    freqs[3:] = 0.0
    return NormalModes(B=rows, frequencies=freqs, dynamical_matrix=dyn)


@dataclass(frozen=True)
class ShapeModes:
    """Linearised reduced dynamics about the equilibrium shape ``w_eq``:
    ``H_red ~ w_eq |dp|^2 + dw^T K dw / 2``, so ``omega_l^2 = 2 w_eq K_ll`` along the axes dw_l
    (paper: K = diag(3/8, 3/8, 3/4), omega = (sqrt(3/2), sqrt(3/2), sqrt 3))."""

    w_eq: np.ndarray
    stiffness: np.ndarray
    frequencies: np.ndarray


def shape_modes(params: Parameters, step: float = 1e-4) -> ShapeModes:
    """Shape-space modes from a central-difference Hessian K of V(w) at w_eq.

    The family `shape_modes` drives the axes dw1, dw2, dw3 independently, which are normal modes only
    when K is diagonal (the paper's parameters and any with the same symmetry); otherwise this raises.
    """
    w_eq = equilibrium_shape(params)

    def v_of(w):  # via the triangle: the difference quotients carry ~1e-8 round-off that depends on the path
        q, _ = shape_to_cartesian(params, w[None], np.zeros((1, 3)), 0.0)
        return potential_energy(params, q)[0]

    k = np.zeros((3, 3))
    for a in range(3):
        for b in range(3):
            ea, eb = np.eye(3)[a] * step, np.eye(3)[b] * step
            k[a, b] = (v_of(w_eq + ea + eb) - v_of(w_eq + ea - eb) - v_of(w_eq - ea + eb) + v_of(w_eq - ea - eb)) / (
                4 * step**2
            )
    off = np.abs(k - np.diag(np.diag(k))).max()
    if off > 1e-6 * np.abs(np.diag(k)).max():
        raise ValueError(
            "shape_modes: the shape-space Hessian is not diagonal for these parameters, so the axes dw1..dw3 "
            "are not normal modes; use the 'normal_modes' family instead"
        )
    wn = float(np.linalg.norm(w_eq))
    return ShapeModes(w_eq=w_eq, stiffness=np.diag(k).copy(), frequencies=np.sqrt(2 * wn * np.diag(k)))
