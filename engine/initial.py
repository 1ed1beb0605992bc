"""Initial-condition families (docs/physics.md, "Readings of the paper" and "Initial conditions").

Every function returns ``(q, v)`` arrays of shape (N, 3, 2) with the centre of mass at the origin,
zero linear momentum P and the angular momentum L asked for (0 unless ``angular_momentum`` is given;
docs/physics.md, "Angular momentum"); :func:`check_rest_frame` asserts it.

* :func:`normal_modes` -- the paper's: amplitudes and phases of the *Cartesian* modes u1..u3 (SI
  "Cartesian Linearization"; u1 the sqrt 3 stretch, u2 and u3 the degenerate sqrt(3/2) pair).
* :func:`shape_modes` -- the theory's: dw_l = A_l cos(omega_l t + phi_l) about w_eq = (0, 0, 2)
  (dw1, dw2 the degenerate pair, dw3 the sqrt 3 stretch); theta1 = 0.  Eq. `constVel` holds here.
* :func:`rescale_to_energy` -- keep amplitude ratios and phases, rescale the overall amplitude so that
  the exact (nonlinear) energy equals the requested E.
* :func:`energy_shell` -- random states on the exact energy shell (sampling measure documented there).
* :func:`engine.microcanonical.sample` -- the exact microcanonical measure at P = L = 0 (the atlas's).
* :func:`section_states` -- states on the Poincare section dw3 = 0 at given Birkhoff coordinates.
* :func:`replicas` -- copies of each state perturbed by ~1e-8 (paper: 10 replicas).
"""
from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Callable

import numpy as np

from . import fixed_order, model, ray_energy, rowblocks
from .groups import unique_rows
from .model import Parameters

FAMILIES = ("normal_modes", "shape_modes")


def _rows(name: str, value, n: int | None = None) -> np.ndarray:
    arr = np.atleast_2d(np.asarray(value, dtype=float))
    if arr.shape[-1] != 3:
        raise ValueError(f"{name} must have three entries per initial condition; got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite; got {arr.tolist()}")
    if n is not None and arr.shape[0] not in (1, n):
        raise ValueError(f"{name} has {arr.shape[0]} rows; expected 1 or {n}")
    return arr


def _broadcast(amplitudes, phases):
    a = _rows("amplitudes", amplitudes)
    ph = _rows("phases", phases, a.shape[0])
    n = max(a.shape[0], ph.shape[0])
    return np.broadcast_to(a, (n, 3)), np.broadcast_to(ph, (n, 3))


def _scales(params: Parameters, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """1 + sum m |r| and 1 + sum m |v| per state: the scales the rest-frame tolerance is relative to.  Summed
    in index order (fixed_order), which rounds a quarter of them one ulp apart from the einsum they were
    before: a threshold set 1e-12 of them (:func:`nominal_angular_momentum`) can decide differently only
    for an L within an ulp of it."""
    m = params.masses
    return (fixed_order.weighted_sum(m, np.sqrt(fixed_order.dot(q, q))) + 1.0,
            fixed_order.weighted_sum(m, np.sqrt(fixed_order.dot(v, v))) + 1.0)


REST_TOLERANCE = 1e-12
"""Centre of mass, P and L - L_target allowed, relative to the natural scales (:func:`check_rest_frame`)."""


def nominal_angular_momentum(params: Parameters, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """L of each state, with 0 where it is within :func:`check_rest_frame`'s tolerance of 0: the L a state
    was built with (the round-off of a state built at L = 0 is not a rotation)."""
    ang = model.angular_momentum(params, q, v)
    scale_q, scale_v = _scales(params, q, v)
    return np.where(np.abs(ang) > REST_TOLERANCE * scale_q * scale_v, ang, 0.0)


def check_rest_frame(params: Parameters, q: np.ndarray, v: np.ndarray, tol: float = REST_TOLERANCE, L=0.0) -> None:
    """Raise if a state has its centre of mass off the origin, or P or L - ``L`` above round-off.

    The tolerance is relative to the natural scales sum m |r| and sum m |r| |v| (:func:`_scales`).
    The residuals come from the coordinates' columns in a few elementwise operations (5-8x sooner than
    engine.model's einsums over 10^6 states); L about the centre of mass as sum m r x v - (M R) x P / M.
    """
    m, dot, cross = params.masses, fixed_order.dot, fixed_order.cross
    scale_q, scale_v = _scales(params, q, v)
    mr, p = fixed_order.weighted_sum(m, q), fixed_order.weighted_sum(m, v)  # M R and P, each (n, 2)
    com, mom = np.sqrt(dot(mr, mr)), np.sqrt(dot(p, p))
    ang = np.abs(fixed_order.weighted_sum(m, cross(q, v)) - cross(mr, p) / params.total_mass - np.asarray(L, dtype=float))
    if np.any(com > tol * scale_q) or np.any(mom > tol * scale_v) or np.any(ang > tol * scale_q * scale_v):
        raise AssertionError(
            f"initial state not in the rest frame: max |R| M = {com.max():.3g}, |P| = {mom.max():.3g}, "
            f"|L - L_target| = {ang.max():.3g}"
        )


def _finish(params: Parameters, q: np.ndarray, v: np.ndarray, check: bool = True, L=0.0):
    """The rest frame with angular momentum L restored (and, with ``check``, asserted), in row blocks."""
    L = np.asarray(L, dtype=float)

    def block(rows):
        L_rows = L if L.ndim == 0 else L[rows]
        qb, vb = model.to_rest_frame(params, q[rows], v[rows], L_rows)
        if check:
            check_rest_frame(params, qb, vb, L=L_rows)
        return qb, vb
    return rowblocks.map_rows(block, q.shape[0])


def _in_row_blocks(builder):
    """A family's builder applied in blocks of rows on all cores (engine.rowblocks): the same states,
    to the bit, 2-5x sooner for 10^6 of them."""
    @functools.wraps(builder)
    def in_blocks(params: Parameters, amplitudes, phases, check: bool = True, angular_momentum=0.0):
        a, ph = _broadcast(amplitudes, phases)
        ang = np.asarray(angular_momentum, dtype=float)
        ang = ang if ang.ndim == 0 else np.broadcast_to(ang.reshape(-1), (a.shape[0],))
        return rowblocks.map_rows(lambda rows: builder(params, a[rows], ph[rows], check,
                                                       ang if ang.ndim == 0 else ang[rows]), a.shape[0])
    return in_blocks


@_in_row_blocks
def normal_modes(params: Parameters, amplitudes, phases, check: bool = True, angular_momentum=0.0):
    """The paper's initial conditions: u_l(t) = A_l cos(omega_l t + phi_l) for l = 1..3, u4..u6 = 0.

    dr = B^-1 u(0) and dv = B^-1 u'(0) about :func:`engine.model.equilibrium_positions`, then the
    centre-of-mass motion and the second-order rigid rotation Omega = L / I are removed, and a rigid
    rotation carrying ``angular_momentum`` (one per state or one for all) is added; its energy
    L^2 / (2 I) counts in E.  ``check`` asserts the rest frame (the exact-energy search skips it for
    its trial states).
    """
    dr, dv = mode_displacements(params, amplitudes, phases)
    return _finish(params, model.equilibrium_positions(params) + dr, dv, check, angular_momentum)


def mode_displacements(params: Parameters, amplitudes, phases) -> tuple[np.ndarray, np.ndarray]:
    """The displacements dr = B^-1 u(0) and velocities dv = B^-1 u'(0), each (N, 3, 2), of the Cartesian
    modes u_l = A_l cos(omega_l t + phi_l), l = 1..3 (:func:`normal_modes` before its rest-frame step)."""
    a, ph = _broadcast(amplitudes, phases)
    modes = model.normal_modes(params)
    binv_t = fixed_order.inverse(modes.B).T
    u = np.zeros((a.shape[0], 6))
    u_dot = np.zeros((a.shape[0], 6))
    u[:, :3] = a * np.cos(ph)
    u_dot[:, :3] = -a * modes.frequencies[:3] * np.sin(ph)
    dr, dv = fixed_order.matmul(u, binv_t), fixed_order.matmul(u_dot, binv_t)  # SI ordering x1, x2, x3, y1, y2, y3

    def to_xy(flat):
        return np.stack([flat[:, :3], flat[:, 3:]], axis=-1)

    return to_xy(dr), to_xy(dv)


@_in_row_blocks
def shape_modes(params: Parameters, amplitudes, phases, check: bool = True, angular_momentum=0.0):
    """dw_l = A_l cos(omega_l t + phi_l) about w_eq at t = 0, p = w'/(2w), theta1 = 0, and the rigid
    rotation carrying ``angular_momentum`` (L / I added to theta1', its energy L^2 / (2 I) in E).

    For the paper's parameters w_eq = (0, 0, 2), omega = (sqrt(3/2), sqrt(3/2), sqrt 3); the mean
    rotation rate at small amplitude is eq. `constVel`: (1/16) sqrt(3/2) A1 A2 sin(phi1 - phi2).
    """
    a, ph = _broadcast(amplitudes, phases)
    sm = model.shape_modes(params)
    w = sm.w_eq + a * np.cos(ph)
    if np.any(w[:, 2] <= 0) or np.any(np.linalg.norm(w, axis=-1) + w[:, 0] <= 0):
        raise ValueError("shape_modes: amplitudes reach a collinear or collision shape (w3 <= 0); use smaller ones")
    w_dot = -a * sm.frequencies * np.sin(ph)
    p = w_dot / (2 * np.linalg.norm(w, axis=-1)[:, None])
    q, v = model.shape_to_cartesian(params, w, p, 0.0, 0.0)
    return _finish(params, q, v, check, angular_momentum)


Builder = Callable[[Parameters, np.ndarray, np.ndarray], tuple]


def family(name: str) -> Builder:
    try:
        return {"normal_modes": normal_modes, "shape_modes": shape_modes}[name]
    except KeyError:
        raise ValueError(f"family must be one of {', '.join(FAMILIES)}; got {name!r}") from None


SCAN_BUDGET = 4_000_000
"""Energy evaluations of the scan along the amplitude rays at most (K points per distinct ray)."""
SCAN_POINTS = (16, 256)
"""Scan points per ray, at least and at most."""
REFINE_BLOCK = 1 << 17
"""Rows refined together: few enough that the refinement's arrays stay in cache, many enough that the
tail of rows still open costs few calls (10^6 map cells: 7.5 s built, 2.5 s closed form, against 9.6 and
3.1 s in one block)."""


@dataclass
class Rescaled:
    """What :func:`rescale_to_energy` found per state: the amplitude ``scale`` s, and ``branch``, the
    number of maxima of E(s) along the ray below s (0: the first rising branch from the equilibrium)."""

    scale: np.ndarray
    branch: np.ndarray


def _energies(params, builder, a, ph, s, L) -> np.ndarray:
    """Exact energy of builder(s a, ph) at angular momentum L per row; inf where the family cannot build
    the state.  In blocks of rows on all cores (engine.rowblocks)."""
    return rowblocks.map_rows(lambda rows: _block_energies(params, builder, a[rows], ph[rows], s[rows], L[rows]),
                              s.size)


def _block_energies(params, builder, a, ph, s, L) -> np.ndarray:
    """:func:`_energies` of one block (a family raises for the whole block, so a failing block is split
    until the failing rows are found)."""
    try:
        q, v = builder(params, a * s[:, None], ph, check=False, angular_momentum=L)  # trial states: checked at the end
        return model.energy(params, q, v)
    except ValueError:
        if s.size == 1:
            return np.full(1, np.inf)
        h = s.size // 2
        return np.concatenate([_block_energies(params, builder, a[:h], ph[:h], s[:h], L[:h]),
                               _block_energies(params, builder, a[h:], ph[h:], s[h:], L[h:])])


ENERGY_ALONG_RAY = ("built", "closed_form")
"""How :func:`rescale_to_energy` evaluates E(s): by building each trial state, or (normal_modes only) by
engine.ray_energy's closed form."""


def rescale_to_energy(params: Parameters, builder: Builder | str, amplitudes, phases, energies,
                      max_scale: float = 1e3, return_info: bool = False, angular_momentum=0.0,
                      energy_along_ray: str = "built"):
    """Scale each amplitude vector by the *smallest* s > 0 at which the exact energy of builder(s A, phi)
    equals E.

    Along an amplitude ray E(s) is not monotonic (phases (0, pi/8, 0): a maximum of 0.797 at s = 2.45,
    a dip to 0.701 at 3.57), so an energy can have several roots on different branches.  Each distinct
    ray (amplitude direction and phases: an (E, phase) grid of a million cells has a thousand) is
    scanned at K points of (0, s_hi] (s_hi by doubling until every target of the ray is reached; K from
    16 to 256 within SCAN_BUDGET evaluations); a state's bracket is the first scan interval where the
    running maximum of E reaches its target, so E(lo) < E <= E(hi) there, and the Illinois method
    (bracketing regula falsi) refines it to round-off in ~10 evaluations instead of bisection's ~55.
    Of the two final bracket ends the one closer in energy is taken (E hit to ~1e-15 relative).

    With ``angular_momentum`` L (one per state or one for all) every state carries a rigid rotation
    whose energy L^2 / (2 I) counts in E, so E(0) is L^2 / (2 I) of the equilibrium triangle instead of
    0, and an energy at or below it is refused: the scan starts there (a centrifugally stretched triangle
    has a little less, 0.1226 against 0.125 at L = 1, which this family does not reach; the microcanonical
    family samples every state).  The rays are then the distinct (amplitude direction, phases, L).

    ``energy_along_ray`` says how E(s) is evaluated in the scan and the refinement: ``"built"`` builds
    every trial state and takes its energy (the bits of every stored paper study); ``"closed_form"``
    (normal_modes only) evaluates engine.ray_energy's E(s) from sixteen numbers per ray, ten times
    sooner a trial.  The two agree to round-off, so the scales found can differ in their last bits (and a
    chaotic trajectory then in its details); the states returned are built either way, so E is hit to
    round-off either way.

    Returns (q, v, scaled_amplitudes), and with ``return_info`` also a :class:`Rescaled`.
    """
    builder = family(builder) if isinstance(builder, str) else builder
    a, ph = _broadcast(amplitudes, phases)
    e_target = np.asarray(energies, dtype=float).reshape(-1)
    if not np.all(np.isfinite(e_target)) or np.any(e_target <= 0):
        raise ValueError(f"energies must be finite and > 0; got {e_target.tolist()}")
    n = max(a.shape[0], e_target.size)
    a, ph = np.broadcast_to(a, (n, 3)), np.broadcast_to(ph, (n, 3))
    e_target = np.broadcast_to(e_target, (n,))
    ang = np.broadcast_to(np.asarray(angular_momentum, dtype=float).reshape(-1), (n,))
    if np.any(np.all(a == 0, axis=1)):
        raise ValueError("cannot rescale an all-zero amplitude vector to an energy")
    rays, ray = unique_rows(np.concatenate([a, ph, ang[:, None]], axis=1))
    ra, rp, rl = rays[:, :3], rays[:, 3:6], rays[:, 6]
    along = _energy_along_rays(params, builder, ra, rp, rl, energy_along_ray)
    every_ray = np.arange(rays.shape[0])
    e_rest = np.zeros(rays.shape[0])  # E(0): the equilibrium triangle's rotational energy L^2 / (2 I)
    turning = rl != 0
    if turning.any():
        e_rest[turning] = along(every_ray[turning], np.zeros(turning.sum()))
        low = e_target <= e_rest[ray]
        if low.any():
            i = int(np.flatnonzero(low)[0])
            raise ValueError(f"energy {e_target[i]:g} is at or below {e_rest[ray[i]]:.6g}, the energy L^2 / (2 I) of the "
                             f"equilibrium triangle carrying angular_momentum = {ang[i]:g}, where the amplitude scan "
                             "starts (a centrifugally stretched triangle can have a little less; use the microcanonical "
                             "family there)")
    need = np.zeros(rays.shape[0])
    np.maximum.at(need, ray, e_target)
    hi_ray = np.ones(rays.shape[0])
    for _ in range(60):
        below = along(every_ray, hi_ray) < need
        if not below.any():
            break
        hi_ray = np.where(below, hi_ray * 2, hi_ray)
    else:
        raise ValueError(f"rescale_to_energy: the requested energy is not reached below scale {hi_ray.max():.3g}")
    if hi_ray.max() > max_scale:
        raise ValueError(f"rescale_to_energy: energies {e_target.max():.3g} need amplitude scale {hi_ray.max():.3g}")
    k_points = int(np.clip(SCAN_BUDGET // rays.shape[0], *SCAN_POINTS))
    grid = hi_ray[:, None] * (np.arange(1, k_points + 1) / k_points)  # (rays, K)
    scan = along(np.repeat(every_ray, k_points), grid.reshape(-1)).reshape(grid.shape)
    running = np.maximum.accumulate(scan, axis=1)
    peaks = np.zeros_like(scan, dtype=np.int64)  # maxima of E(s) at or below each scan point
    peaks[:, 1:-1] = (scan[:, 1:-1] > scan[:, :-2]) & (scan[:, 1:-1] > scan[:, 2:])
    peaks = np.cumsum(peaks, axis=1)
    def bracket_and_refine(rows):
        """A block's brackets from the scan, refined to round-off, and its branches.  Each row's refinement
        is its own, so blocks give the bits of one loop over all rows, sooner (their arrays stay in cache)."""
        r, target = ray[rows], e_target[rows]
        k = _first_reaching(running, r, target)  # first scan point that reaches E
        below = np.maximum(k - 1, 0)
        lo, hi = np.where(k > 0, grid[r, below], 0.0), grid[r, k]
        e_lo, e_hi = np.where(k > 0, scan[r, below], e_rest[r]), scan[r, k]
        return _illinois(lambda i, x: along(r[i], x), target, lo, hi, e_lo, e_hi), np.where(k > 0, peaks[r, below], 0)

    s, branch = rowblocks.map_rows(bracket_and_refine, n, block=REFINE_BLOCK)
    q, v = builder(params, a * s[:, None], ph, angular_momentum=ang)
    out = (q, v, a * s[:, None])
    return out + (Rescaled(scale=s, branch=branch.astype(np.int64)),) if return_info else out


def _energy_along_rays(params: Parameters, builder: Builder, amplitudes, phases, angular_momentum, how: str):
    """``along(k, s)``: the exact energy of ray k[i] (rows of amplitudes, phases, angular_momentum) at
    scale s[i], by building the states or in closed form (:func:`rescale_to_energy`)."""
    if how == "built":
        return lambda k, s: _energies(params, builder, amplitudes[k], phases[k], s, angular_momentum[k])
    if how != "closed_form":
        raise ValueError(f"energy_along_ray must be one of {', '.join(ENERGY_ALONG_RAY)}; got {how!r}")
    if builder is not normal_modes:
        raise ValueError("energy_along_ray = 'closed_form' is the normal_modes family's (its states are linear in "
                         "the amplitude scale); use 'built' for this family")
    coeffs = ray_energy.coefficients(params, amplitudes, phases, angular_momentum)
    return lambda k, s: ray_energy.energies(params, coeffs, k, s)


def _illinois(energy_of, target, lo, hi, e_lo, e_hi, iterations: int = 100) -> np.ndarray:
    """Refine brackets E(lo) < target <= E(hi) by the Illinois method to round-off; returns the end closer
    in energy.  ``energy_of(rows, s)`` evaluates the rows given.  Each row's steps depend on that row alone;
    the rows still open are kept packed (a row leaves when its bracket cannot shrink or it hits E exactly),
    so an iteration costs what its open rows do."""
    scale = np.empty_like(lo)

    def settle(rows, l, h, el, eh, t):
        scale[rows] = np.where(np.abs(eh - t) <= np.abs(el - t), h, l)

    shut = ~(hi - lo > 0)
    settle(shut, lo[shut], hi[shut], e_lo[shut], e_hi[shut], target[shut])
    rows, l, h, el, eh, t = (arr[~shut] for arr in (np.arange(lo.size), lo, hi, e_lo, e_hi, target))
    fl, fh = el - t, eh - t  # Illinois weights these; el, eh stay true
    side = np.zeros(rows.size, np.int8)  # which end the last step moved: 1 upper, -1 lower
    for _ in range(iterations):
        if not rows.size:
            break
        with np.errstate(invalid="ignore", divide="ignore"):
            x = (l * fh - h * fl) / (fh - fl)
        x = np.where((x > l) & (x < h), x, 0.5 * (l + h))
        e = energy_of(rows, x)
        f = e - t
        up = f >= 0  # x becomes the upper end
        fh, fl = np.where(up, f, np.where(side == -1, 0.5 * fh, fh)), np.where(up, np.where(side == 1, 0.5 * fl, fl), f)
        h, l, eh, el = np.where(up, x, h), np.where(up, l, x), np.where(up, e, eh), np.where(up, el, e)
        side = np.where(up, 1, -1).astype(np.int8)
        mid = 0.5 * (l + h)
        done = (f == 0) | (mid <= l) | (mid >= h)
        if done.any():
            settle(rows[done], l[done], h[done], el[done], eh[done], t[done])
            rows, l, h, el, eh, t, fl, fh, side = (arr[~done] for arr in (rows, l, h, el, eh, t, fl, fh, side))
    settle(rows, l, h, el, eh, t)
    return scale


def _first_reaching(running: np.ndarray, r: np.ndarray, target: np.ndarray) -> np.ndarray:
    """For each row, the first index k of the non-decreasing row ``running[r]`` with running[r, k] >= target
    (which the last entry is), by bisection: log2 K gathers per row instead of all K."""
    lo, hi = np.zeros(r.size, np.int64), np.full(r.size, running.shape[1] - 1)
    while np.any(lo < hi):
        mid = (lo + hi) // 2
        reached = running[r, mid] >= target
        hi, lo = np.where(reached, mid, hi), np.where(reached, lo, mid + 1)
    return lo


def energy_shell(params: Parameters, energy: float, n: int, seed: int = 0, energy_along_ray: str = "built"):
    """n random states with exact energy E, P = 0, L = 0 (the paper's "random initial conditions").

    Sampling measure: the microcanonical measure of the *linearised* system, pushed radially onto the
    exact shell.  For three harmonic modes that measure is uniform in the mode angles phi_l and uniform
    on the simplex of mode energies (Dirichlet(1, 1, 1)), since dp dq = dI dphi.  We draw those in the
    Cartesian normal-mode coordinates of :func:`normal_modes`, then :func:`rescale_to_energy` moves each
    state along its amplitude ray to the exact energy; the measure is exact as E -> 0 and a documented
    approximation above.  ``energy_along_ray`` is :func:`rescale_to_energy`'s.  Returns (q, v,
    amplitudes, phases).
    """
    if n < 1:
        raise ValueError(f"n must be >= 1; got {n}")
    rng = np.random.default_rng(seed)
    unit_energy = np.empty(3)
    eps = 1e-5
    for l in range(3):  # energy of mode l at unit amplitude, from the quadratic limit
        amp = np.zeros((1, 3))
        amp[0, l] = eps
        q, v = normal_modes(params, amp, np.zeros((1, 3)))
        unit_energy[l] = model.energy(params, q, v)[0] / eps**2
    shares = rng.dirichlet(np.ones(3), size=n)
    phases = rng.uniform(0, 2 * np.pi, size=(n, 3))
    amplitudes = np.sqrt(shares * energy / unit_energy)
    q, v, amplitudes = rescale_to_energy(params, normal_modes, amplitudes, phases, np.full(n, energy),
                                         energy_along_ray=energy_along_ray)
    return q, v, amplitudes, phases


def section_states(params: Parameters, energy: float, j1_over_j2, psi1, pair_share: float = 0.5, psi2: float = 0.0):
    """States on the section dw3 = 0 crossed upward (docs/poincare.md) at Birkhoff coordinates
    (J1/J2, psi1), energy E, with the degenerate pair holding the linearised share ``pair_share`` of E
    (omega J2 = pair_share E) and psi2 fixed: the seeds of an alpha map on the section's own coordinates.

    Mode l of the pair gets H_l = omega I_l (I1 = (J1/J2) J2, I2 = J2 - I1), amplitude
    sqrt(8 H_l) / omega and phase phi1 = psi1 + psi2, phi2 = psi2 (dw_l = A cos phi, dp_l = -(A omega/4)
    sin phi); dw3 = 0 and p3 > 0 takes the rest of the exact energy, p3 = sqrt((E - V(w) - |w| (p1^2 +
    p2^2)) / |w|).  The Birkhoff coordinates of the state are then exactly (J1/J2, psi1).  Returns
    (q, v, reachable): rows where the pair alone exceeds E are NaN and reachable False.
    """
    sm = model.shape_modes(params)
    x, psi1 = np.broadcast_arrays(np.asarray(j1_over_j2, float).reshape(-1), np.asarray(psi1, float).reshape(-1))
    if np.any((x < 0) | (x > 1)):
        raise ValueError("J1_over_J2 must lie in [0, 1]")
    if not 0 < pair_share <= 1:
        raise ValueError(f"pair_share must be in (0, 1]; got {pair_share}")
    om = sm.frequencies[:2]
    j2 = pair_share * energy / om[0]
    actions = np.column_stack([x * j2, (1 - x) * j2])
    phases = np.column_stack([psi1 + psi2, np.full(x.size, psi2)])
    amp = np.sqrt(8 * om * actions) / om
    w = np.tile(sm.w_eq, (x.size, 1))
    p = np.zeros_like(w)
    w[:, :2] += amp * np.cos(phases)
    p[:, :2] = -amp * om / 4 * np.sin(phases)
    wn = np.linalg.norm(w, axis=1)
    rest = energy - model.shape_potential(params, w) - wn * np.sum(p[:, :2] ** 2, axis=1)
    reachable = rest > 0
    p[:, 2] = np.sqrt(np.clip(rest, 0, None) / wn)
    q, v = model.shape_to_cartesian(params, w, p, 0.0)
    q, v = _finish(params, q, v)
    q[~reachable], v[~reachable] = np.nan, np.nan
    return q, v, reachable


def replicas(params: Parameters, q: np.ndarray, v: np.ndarray, n_replicas: int, perturbation: float = 1e-8,
             seed: int = 0, angular_momentum=0.0):
    """Repeat each of the N states n_replicas times; replica 0 is the state itself, replica r > 0 has
    Gaussian perturbations of standard deviation ``perturbation`` added to every position and velocity
    component, then the rest frame restored (P = 0, L = ``angular_momentum`` of its state, one per
    state or one for all, centre of mass at the origin).

    Output order is group-major: index = group * n_replicas + replica.  Returns (q, v, group, replica).
    """
    qq, vv, group, replica = perturbed_copies(q, v, n_replicas, perturbation, seed)
    ang = np.broadcast_to(np.asarray(angular_momentum, dtype=float).reshape(-1), (q.shape[0],))
    qq, vv = _finish(params, qq, vv, L=np.repeat(ang, n_replicas))
    return qq, vv, group, replica


def perturbed_copies(q: np.ndarray, v: np.ndarray, n_replicas: int, perturbation: float, seed: int):
    """Each state n_replicas times, group-major; replica r > 0 with Gaussian kicks of standard deviation
    ``perturbation`` on every component (positions first, then velocities, from ``seed``), nothing
    restored: the part of :func:`replicas` the plane and the sphere (engine.sphere.replicas) share.
    Returns (q, v, group, replica)."""
    if n_replicas < 1:
        raise ValueError(f"replicas must be >= 1; got {n_replicas}")
    if not np.isfinite(perturbation) or perturbation < 0:
        raise ValueError(f"perturbation must be finite and >= 0; got {perturbation}")
    n = q.shape[0]
    rng = np.random.default_rng(seed)
    qq = np.repeat(q, n_replicas, axis=0)
    vv = np.repeat(v, n_replicas, axis=0)
    replica = np.tile(np.arange(n_replicas), n)
    kick = replica > 0
    qq[kick] += perturbation * rng.standard_normal(qq[kick].shape)
    vv[kick] += perturbation * rng.standard_normal(vv[kick].shape)
    return qq, vv, np.repeat(np.arange(n), n_replicas), replica


def shadow(params: Parameters, q: np.ndarray, v: np.ndarray, distance: float, seed: int = 0, first: int = 0,
           total: int | None = None):
    """A shadow state for each (q, v) at phase-space distance ~``distance`` with the same energy, P = 0
    and the same L (for the Lyapunov exponent, engine.kernels.observers.Lyapunov): a random Gaussian
    direction in the 12 Cartesian components (:func:`shadow_directions`) scaled to ``distance``, the rest
    frame restored with the reference's L (:func:`nominal_angular_momentum`), then the shape velocities
    scaled so that the energy is the reference's: the rigid rotation carrying L is taken off, v scaled
    by sqrt((E - V - L^2 / (2 I)) / T_shape), and put back (scaling keeps P zero).

    ``q`` and ``v`` are rows ``first`` .. ``first + len(q)`` of an ensemble of ``total`` states (default:
    the whole ensemble); each row's shadow depends on its own state and its row only, so an ensemble's
    shadows computed block by block, or one trajectory's alone, are the bits of one call over all rows."""
    n = q.shape[0]
    total = n if total is None else int(total)
    if not 0 <= first <= total - n:
        raise ValueError(f"shadow: rows {first} .. {first + n} are not rows of an ensemble of {total}")
    ang = rowblocks.map_rows(lambda rows: nominal_angular_momentum(params, q[rows], v[rows]), n)

    def block(rows):  # the rest per row, in row blocks on all cores (engine.rowblocks): the same bits
        qr, vr = q[rows], v[rows]
        dqr, dvr = shadow_directions(seed, total, slice(first + rows.start, first + rows.stop))
        norm = np.sqrt(np.sum(dqr**2, axis=(1, 2)) + np.sum(dvr**2, axis=(1, 2)))[:, None, None]
        qs, vs = _finish(params, qr + distance * dqr / norm, vr + distance * dvr / norm)
        kinetic = model.kinetic_energy(params, vs)
        target = model.energy(params, qr, vr) - model.potential_energy(params, qs)
        L = ang[rows]
        turning = (L != 0)[:, None, None]  # the rows at L != 0; at L = 0 the rest frame of _finish is the shadow's
        if turning.any():
            target = target - L**2 / (2 * model.moment_of_inertia(params, qs))
        vs = vs * np.sqrt(np.clip(target, 0, None) / np.where(kinetic > 0, kinetic, 1.0))[:, None, None]
        if turning.any():
            qt, vt = model.to_rest_frame(params, qs, vs, L)
            qs, vs = np.where(turning, qt, qs), np.where(turning, vt, vs)
        return qs, vs
    return rowblocks.map_rows(block, n)


def shadow_directions(seed: int, total: int, rows: slice) -> tuple[np.ndarray, np.ndarray]:
    """Rows ``rows`` of the Lyapunov shadows' random directions for an ensemble of ``total`` states: the
    standard normals (dq, dv), each (rows, 3, 2), that ``g = np.random.default_rng(seed)`` gives as
    ``g.standard_normal((total, 3, 2))`` for all dq and then again for all dv, without drawing the
    whole: the draws are one stream in order (the generator keeps no spare normal), so rows a .. b
    are the draws that follow the generator's state at a, found from the states recorded every
    :data:`DIRECTION_MARK` rows of each (:func:`_direction_marks`, one pass per seed and size)."""
    if not 0 <= rows.start <= rows.stop <= total:
        raise ValueError(f"shadow_directions: rows {rows.start} .. {rows.stop} are not rows of an ensemble of {total}")
    marks = _direction_marks(int(seed), int(total), DIRECTION_MARK)
    return tuple(_draw_rows(states, rows, DIRECTION_MARK) for states in marks)


DIRECTION_MARK = rowblocks.ROW_BLOCK
"""Rows between the recorded generator states of :func:`shadow_directions` (a block of rows starts
at most this many rows of draws after a state)."""


@functools.lru_cache(maxsize=4)
def _direction_marks(seed: int, total: int, mark: int) -> tuple[list, list]:
    """The generator's state before rows 0, M, 2M, ... (M = ``mark``) of the dq draws and of the dv draws
    of :func:`shadow_directions` (one pass through the 12 ``total`` normals, drawn into one buffer of M
    rows)."""
    rng = np.random.default_rng(seed)
    buffer = np.empty((mark, 3, 2))
    marks = ([], [])
    for states in marks:
        for a in range(0, total, mark):
            states.append(rng.bit_generator.state)
            rng.standard_normal(out=buffer[:min(mark, total - a)])
    return marks


def _draw_rows(states: list, rows: slice, mark: int) -> np.ndarray:
    """The draws of rows ``rows`` (3 x 2 normals each) of the stream whose states at every ``mark`` rows
    are ``states``."""
    if rows.stop <= rows.start:
        return np.empty((0, 3, 2))
    k = rows.start // mark
    rng = np.random.Generator(np.random.PCG64())  # default_rng's bit generator, at the recorded state
    rng.bit_generator.state = states[k]
    skip = rows.start - k * mark
    if skip:
        rng.standard_normal(out=np.empty((skip, 3, 2)))
    return rng.standard_normal((rows.stop - rows.start, 3, 2))
