"""Signed angle between two plane vectors using only +, -, *, / and sqrt, and the certificate that the
angle between two samples of r12 is the angle its path turned by.

SPIR-V (Taichi's vulkan arch) has no 64-bit atan2, sin or cos, so the unwrapping of theta1 cannot call
atan2 in f64 there.  With c = a x b and d = a . b, the turn angle is

    phi = 2 atan(t),  t = c / (|a| |b| + d) = tan(phi / 2),

and atan is reduced twice by the half-angle identity atan(u) = 2 atan(u / (1 + sqrt(1 + u^2))),
written homogeneously so that one division remains: then u = tan(phi / 8).  For the turns the kernel
accepts without a certificate (|phi| <= pi/2) |u| <= tan(pi/16) ~ 0.199, where the odd Taylor series
to u^23 is exact to ~1e-18; up to |phi| = pi the error stays below ~1e-10.  phi = 8 atan(u).  Every
arch runs this same code, so CPU and GPU results agree to round-off.  The turn of exactly pi
(d = -|a||b|) is returned as +pi.

**Certified unwrapping.**  theta1 is the winding of the integrated r12: of the polygon through its
positions at the whole steps (for Euler and Verlet exactly the path the drifts move it along).  Between
two sample points s = stride steps apart, the sample chord from a to b turns by phi, and the polygon
turned by the same phi exactly when the loop it closes with the chord does not wind around r12 = 0.  The
polygon's vertices have second differences at most g = kappa dt^2 A
(engine.kernels.integrators.second_difference_bound; A bounds |d^2 r12/dt^2|), so vertex n lies within
g n (s - n) / 2 <= g floor(s^2 / 4) / 2 of the chord point n / s of the way along (a discrete function
vanishing at both ends with second differences <= g lies below g n (s - n) / 2).  If the chord passes
farther than that from the origin, the straight homotopy from polygon to chord never touches it and phi
is the polygon's turn, however large (``chord_within`` tests the distance without a division).  With
stride 1 the polygon is the chord and every turn is certified (but one through r12 = 0 exactly).  From the energy, each spring's |r - L| <= sqrt(2 E / k), so

    A = sqrt(2 E) [sqrt(k12) (1/m1 + 1/m2) + sqrt(k13) / m1 + sqrt(k23) / m2].

The kernel takes E as twice the initial energy (a margin far above any energy error a run is accepted
with) and flags a turn above pi/2 only when this certificate fails (``clearance2``).
"""
import math

import taichi as ti

SERIES_TERMS = 12  # u - u^3/3 + ... - u^23/23


@ti.func
def atan_small(u):
    """atan(u) for |u| <= 0.2 by its Taylor series, Horner form in u^2."""
    u2 = u * u
    s = u * 0.0
    for k in ti.static(range(SERIES_TERMS - 1, -1, -1)):
        s = s * u2 + ((-1.0) ** k) / (2 * k + 1)
    return u * s


@ti.func
def turn_tangent(ax, ay, bx, by):
    """tan(phi / 8) of the signed angle phi from vector a to vector b, and whether phi is below pi (else
    phi = pi): the part of :func:`turn_angle` that needs square roots and the division.

    The half-angle reductions in homogeneous form, one division in all: with e0 = |a||b| + a.b,
    tan(phi / 2) = c / e0, and e_{k+1} = e_k + sqrt(e_k^2 + c^2) gives tan(phi / 2^(k+2)) = c / e_{k+1},
    a sum of positive terms (no cancellation) for every turn but one of nearly pi, where e0 cancels."""
    c = ax * by - ay * bx
    d = ax * bx + ay * by
    e0 = ti.sqrt((ax * ax + ay * ay) * (bx * bx + by * by)) + d
    c2 = c * c
    e = e0 + ti.sqrt(e0 * e0 + c2)  # c / e = tan(phi / 4)
    e += ti.sqrt(e * e + c2)  # c / e = tan(phi / 8)
    return c / e, e0 > 0.0


@ti.func
def turn_from_tangent(u, below_pi):
    """phi from :func:`turn_tangent`'s tan(phi / 8): 8 atan(u), or pi; branch-free, so that the lane loop
    vectorises."""
    return ti.select(below_pi, 8.0 * atan_small(u), math.pi)


@ti.func
def turn_angle(ax, ay, bx, by):
    """Signed angle from vector a to vector b, in (-pi, pi]."""
    u, below_pi = turn_tangent(ax, ay, bx, by)
    return turn_from_tangent(u, below_pi)


@ti.func
def chord_within(ax, ay, bx, by, r2: ti.f64):
    """Whether the segment from a to b passes within sqrt(r2) of the origin, without a division.

    With d = b - a, the nearest point is a + t d, t = -(a.d) / |d|^2 clamped to [0, 1]: an end point, or
    inside, at distance |a x d| / |d| = |a x b| / |d|, so the test is (a x b)^2 <= r2 |d|^2 there."""
    dx = bx - ax
    dy = by - ay
    dd = ti.cast(dx * dx + dy * dy, ti.f64)
    s = ti.cast(-(ax * dx + ay * dy), ti.f64)  # t |d|^2
    c = ti.cast(ax * by - ay * bx, ti.f64)
    end = ti.cast(ti.select(s <= 0.0, ax * ax + ay * ay, bx * bx + by * by), ti.f64)
    return ti.select((s > 0.0) & (s < dd), c * c <= r2 * dd, end <= r2)


@ti.func
def clearance2(energy0: ti.f64, prm, kappa: ti.template(), dt: ti.f64, stride: ti.i32) -> ti.f64:
    """(kappa A dt^2 floor(stride^2 / 4) / 2)^2 with A the bound on |d^2 r12 / dt^2| at energy
    2 * energy0 (module docstring): a sample chord farther than this from r12 = 0 turns as r12 did."""
    im1, im2 = ti.cast(prm[0], ti.f64), ti.cast(prm[1], ti.f64)
    k12, k13, k23 = ti.cast(prm[3], ti.f64), ti.cast(prm[4], ti.f64), ti.cast(prm[5], ti.f64)
    a = ti.sqrt(4.0 * ti.max(energy0, 0.0)) * (ti.sqrt(k12) * (im1 + im2) + ti.sqrt(k13) * im1 + ti.sqrt(k23) * im2)
    d = kappa * a * dt * dt * ti.cast((stride * stride) // 4, ti.f64) / 2.0
    return d * d
