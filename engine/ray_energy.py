"""The exact energy along an amplitude ray of the normal-mode family, in closed form.

:func:`engine.initial.normal_modes` builds, for amplitudes s A and phases phi, the displacements
q = q_eq + s D and velocities v = s V (D, V: those of amplitudes A, linear in s), and then its rest-frame
step removes the centre of mass and sets the angular momentum to L_t by a rigid rotation, which adds
(L_t^2 - L^2) / (2 I) to the kinetic energy (engine.model.to_rest_frame).  With D, V and q_eq taken about
their centres of mass, the exact (nonlinear, paper eq. `hamiltonian`) energy of that state is therefore a
closed function of s with sixteen numbers per ray:

    E(s) = s^2 T + (L_t^2 - L(s)^2) / (2 I(s)) + sum_p k_p / 2 (r_p(s) - L_p)^2,
    L(s) = s L_1 + s^2 L_2,   I(s) = I_0 + 2 s J + s^2 I_2,   r_p(s)^2 = a_p + 2 s b_p + s^2 c_p,

T = sum m |V|^2 / 2, L_1 = sum m q_eq x V, L_2 = sum m D x V, I_0 = sum m |q_eq|^2, J = sum m q_eq . D,
I_2 = sum m |D|^2, and per spring p = (i, j): a_p = |e|^2, b_p = e . d, c_p = |d|^2 with e = q_eq,i - q_eq,j,
d = D_i - D_j.  Evaluating it costs a few dozen operations per trial scale instead of building the
state: 0.09 s for 10^6 trials against 0.9-1.4 s built, on the 2-core CPU of benchmarks/RESULTS.md, which
is what the exact-energy rescale of a million-cell map spends its time on
(``initial.energy_along_ray = "closed_form"``, docs/physics.md, "Initial conditions").  It equals the
built state's energy in exact arithmetic; in floating point the two differ by round-off (tested: within
1e-13 relative), so a root found on it can sit a few units in the last place of s away from the one
found on built states.

Every sum runs in a fixed order of elementwise operations (no BLAS, no reductions whose order depends on
the vector width), so the energies are the same bits on every machine (engine.fixed_order).
"""
from __future__ import annotations

import numpy as np

from . import fixed_order, model, rowblocks
from .model import PAIRS, Parameters

N_COEFFICIENTS = 16
"""T, L_1, L_2, I_0, J, I_2, L_t^2, then (a_p, b_p, c_p) for the three springs."""


def _about_centre(params: Parameters, x: np.ndarray) -> np.ndarray:
    """x (n, 3, 2) less its mass-weighted centre, summed over the masses in index order."""
    return x - (fixed_order.weighted_sum(params.masses, x) / params.total_mass)[:, None]


def coefficients(params: Parameters, amplitudes: np.ndarray, phases: np.ndarray,
                 angular_momentum: np.ndarray) -> np.ndarray:
    """The sixteen numbers of E(s) (module docstring) for each ray (rows of amplitudes, phases and L_t,
    each (n, 3), (n, 3), (n,)), shape (n, 16), in row blocks."""
    return rowblocks.map_rows(lambda rows: _coefficients(params, amplitudes[rows], phases[rows],
                                                         angular_momentum[rows]), len(amplitudes))


def _coefficients(params: Parameters, amplitudes, phases, angular_momentum) -> np.ndarray:
    from .initial import mode_displacements  # initial imports this module

    d, v = mode_displacements(params, amplitudes, phases)
    d, v = _about_centre(params, d), _about_centre(params, v)
    eq = np.broadcast_to(_about_centre(params, model.equilibrium_positions(params)), d.shape)
    m, dot, cross = params.masses, fixed_order.dot, fixed_order.cross
    out = np.empty((d.shape[0], N_COEFFICIENTS))
    out[:, 0] = 0.5 * fixed_order.weighted_sum(m, dot(v, v))
    out[:, 1] = fixed_order.weighted_sum(m, cross(eq, v))
    out[:, 2] = fixed_order.weighted_sum(m, cross(d, v))
    out[:, 3] = fixed_order.weighted_sum(m, dot(eq, eq))
    out[:, 4] = fixed_order.weighted_sum(m, dot(eq, d))
    out[:, 5] = fixed_order.weighted_sum(m, dot(d, d))
    out[:, 6] = angular_momentum * angular_momentum
    for p, (i, j) in enumerate(PAIRS):
        e, dd = eq[:, i] - eq[:, j], d[:, i] - d[:, j]
        out[:, 7 + 3 * p], out[:, 8 + 3 * p], out[:, 9 + 3 * p] = dot(e, e), dot(e, dd), dot(dd, dd)
    return out


def energies(params: Parameters, coeffs: np.ndarray, ray: np.ndarray, s: np.ndarray) -> np.ndarray:
    """E(s[k]) along ray ``ray[k]`` (rows of ``coeffs`` from :func:`coefficients`), in row blocks."""
    def block(rows):
        c, x = coeffs[ray[rows]], s[rows]
        ang = x * (c[:, 1] + x * c[:, 2])
        inertia = c[:, 3] + x * (2.0 * c[:, 4] + x * c[:, 5])
        e = x * x * c[:, 0] + (c[:, 6] - ang * ang) / (2.0 * inertia)
        for p in range(3):
            squared = c[:, 7 + 3 * p] + x * (2.0 * c[:, 8 + 3 * p] + x * c[:, 9 + 3 * p])
            r = np.sqrt(np.maximum(squared, 0.0))  # within round-off of a collapsed edge it can dip below 0
            stretch = r - params.rest_lengths[p]
            e = e + 0.5 * params.stiffness[p] * (stretch * stretch)
        return e
    return rowblocks.map_rows(block, np.asarray(s).size)
