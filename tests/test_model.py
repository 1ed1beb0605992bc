"""The model: coordinate maps, conserved quantities and linear modes against the paper's SI."""
import math

import numpy as np
import pytest

from engine import Parameters, model
from conftest import random_states


@pytest.mark.parametrize("masses", [(1, 1, 1), (1.0, 2.0, 0.5)])
def test_cartesian_shape_round_trip(rng, masses):
    params = Parameters(masses=masses, stiffness=(1, 1.5, 0.7), rest_lengths=(2, 2.2, 1.9))
    q, v = random_states(rng, 50, params)
    q, v = q - model.centre_of_mass(params, q)[:, None], v - model.centre_of_mass(params, v)[:, None]
    s = model.cartesian_to_shape(params, q, v)
    q2, v2 = model.shape_to_cartesian(params, s.w, s.p, s.theta1, s.angular_momentum)
    np.testing.assert_allclose(q2, q, atol=1e-12)
    np.testing.assert_allclose(v2, v, atol=1e-12)
    # Jacobi round trip and the kinetic energy in Jacobi coordinates
    rho = model.cartesian_to_jacobi(params, q)
    np.testing.assert_allclose(model.jacobi_to_cartesian(params, *rho), q, atol=1e-12)
    r1d, r2d = model.cartesian_to_jacobi(params, v)
    np.testing.assert_allclose(0.5 * (np.sum(r1d**2, -1) + np.sum(r2d**2, -1)),
                               model.kinetic_energy(params, v), rtol=1e-12)


def test_shape_variables_match_main_text_formulas(rng, paper):
    """Paper eq. `jacobi` in r13, r23 (unit masses) equals the Hopf-map definition."""
    q, _ = random_states(rng, 30)
    w = model.jacobi_to_shape(*model.cartesian_to_jacobi(paper, q))
    r13, r23 = q[:, 0] - q[:, 2], q[:, 1] - q[:, 2]
    n13, n23, dot = np.sum(r13**2, -1), np.sum(r23**2, -1), np.sum(r13 * r23, -1)
    np.testing.assert_allclose(w[:, 0], (n23 + n13 - 4 * dot) / 6, atol=1e-12)
    np.testing.assert_allclose(w[:, 1], (n23 - n13) / (2 * math.sqrt(3)), atol=1e-12)
    np.testing.assert_allclose(w[:, 2], (r13[:, 0] * r23[:, 1] - r13[:, 1] * r23[:, 0]) / math.sqrt(3), atol=1e-12)


def test_reduced_hamiltonian_at_zero_angular_momentum(rng, paper):
    """H_red = w |p|^2 + V(w) with r_ij(w) = sqrt(2 (w - w.b_ij)) equals H for L = 0 states."""
    q, v = random_states(rng, 30)
    q, v = model.to_rest_frame(paper, q, v)
    s = model.cartesian_to_shape(paper, q, v)
    np.testing.assert_allclose(s.angular_momentum, 0, atol=1e-12)
    wn = np.linalg.norm(s.w, axis=-1)
    b = np.array([[-1, 0, 0], [0.5, math.sqrt(3) / 2, 0], [0.5, -math.sqrt(3) / 2, 0]])
    r = np.sqrt(2 * (wn[:, None] - s.w @ b.T))
    np.testing.assert_allclose(r, model.pair_distances(q), rtol=1e-12)
    h_red = wn * np.sum(s.p**2, -1) + 0.5 * np.sum((r - 2.0) ** 2, -1)
    np.testing.assert_allclose(h_red, model.energy(paper, q, v), rtol=1e-12)
    np.testing.assert_allclose(model.shape_energy(paper, s.w, s.p), h_red, rtol=1e-12)


def test_equilibrium_is_the_si_configuration(paper):
    q = model.equilibrium_positions(paper)[0]
    s3 = math.sqrt(3)
    np.testing.assert_allclose(q, [[0, s3 / 3 * 2], [-1, -s3 / 6 * 2], [1, -s3 / 6 * 2]], atol=1e-14)
    np.testing.assert_allclose(model.equilibrium_shape(paper), [0, 0, 2], atol=1e-14)


def test_si_dynamical_matrix_and_b_rows_are_left_eigenvectors(paper):
    modes = model.normal_modes(paper)
    np.testing.assert_allclose(modes.dynamical_matrix, model.SI_DYNAMICAL_MATRIX, atol=1e-14)
    lam = np.array([-3, -1.5, -1.5, 0, 0, 0])
    np.testing.assert_allclose(model.SI_B_MATRIX @ model.SI_DYNAMICAL_MATRIX,
                               lam[:, None] * model.SI_B_MATRIX, atol=1e-14)
    np.testing.assert_allclose(modes.frequencies[:3], [math.sqrt(3), math.sqrt(1.5), math.sqrt(1.5)])


def test_numeric_modes_match_the_si(paper):
    num = model.normal_modes(paper, numeric=True)
    np.testing.assert_allclose(num.frequencies, [math.sqrt(3), math.sqrt(1.5), math.sqrt(1.5), 0, 0, 0], atol=1e-7)
    # each numeric row lies in the span of the SI rows of the same frequency
    for rows in ([0], [1, 2], [3, 4, 5]):
        basis = model.SI_B_MATRIX[rows]
        for r in num.B[rows]:
            coef, *_ = np.linalg.lstsq(basis.T, r, rcond=None)
            np.testing.assert_allclose(basis.T @ coef, r, atol=1e-10)
    np.testing.assert_allclose(num.B @ num.dynamical_matrix, -num.frequencies[:, None] ** 2 * num.B, atol=1e-10)


def test_shape_mode_frequencies(paper):
    sm = model.shape_modes(paper)
    np.testing.assert_allclose(sm.stiffness, [3 / 8, 3 / 8, 3 / 4], rtol=1e-6)
    np.testing.assert_allclose(sm.frequencies, [math.sqrt(1.5), math.sqrt(1.5), math.sqrt(3)], rtol=1e-6)


def test_unequal_mass_lifts_degeneracy():
    modes = model.normal_modes(Parameters(masses=(1, 1, 1.5)))
    assert abs(modes.frequencies[1] - modes.frequencies[2]) > 1e-3
    np.testing.assert_allclose(modes.B @ modes.dynamical_matrix, -modes.frequencies[:, None] ** 2 * modes.B,
                               atol=1e-10)


def test_geometric_phase_of_a_closed_loop(paper):
    """A loop of shapes rotates the triangle by half the solid angle it encloses (paper, text after eq.
    `theta1`).  Integrate the connection along a prescribed loop at polar angle chi about +w3, and check
    that the Cartesian reconstruction has L = 0 all along and that r12 turned by Omega/2 in magnitude.

    Sign, in this project's conventions (w3 = -rho1 x rho2 > 0 at equilibrium, the same conventions that
    reproduce the sign of eq. `constVel`): the cap loop traversed counter-clockwise about +w3 turns r12
    by +Omega/2, i.e. by minus half the solid angle of the cap when it is taken clockwise (on the right of
    the path); the paper's "-1/2 dOmega" leaves that orientation implicit."""
    chi, radius, n = 0.6, 2.0, 20001
    psi = np.linspace(0, 2 * np.pi, n)
    w = radius * np.stack([np.sin(chi) * np.cos(psi), np.sin(chi) * np.sin(psi), np.full(n, np.cos(chi))], -1)
    w_dot = radius * np.stack([-np.sin(chi) * np.sin(psi), np.sin(chi) * np.cos(psi), np.zeros(n)], -1)
    rate = model.theta1_rate(w, w_dot)
    theta = np.concatenate([[0], np.cumsum(0.5 * (rate[1:] + rate[:-1]) * np.diff(psi))])
    solid_angle = 2 * np.pi * (1 - np.cos(chi))
    assert theta[-1] == pytest.approx(solid_angle / 2, rel=1e-6)
    # the reconstructed motion has zero angular momentum and r12 really turns by theta
    q, v = model.shape_to_cartesian(paper, w, w_dot / (2 * radius), theta)
    np.testing.assert_allclose(model.angular_momentum(paper, q, v), 0, atol=1e-12)
    r12 = q[:, 0] - q[:, 1]
    turned = np.unwrap(np.arctan2(r12[:, 1], r12[:, 0]))
    assert turned[-1] - turned[0] == pytest.approx(solid_angle / 2, rel=1e-6)
    np.testing.assert_allclose(model.pair_distances(q[:1]), model.pair_distances(q[-1:]), atol=1e-12)


@pytest.mark.parametrize("field,value", [("masses", (1, 0, 1)), ("masses", -1.0), ("stiffness", (1, np.nan, 1)),
                                         ("rest_lengths", (1, 1, 3)), ("rest_lengths", (1, 1))])
def test_bad_parameters(field, value):
    with pytest.raises(ValueError, match=field):
        Parameters(**{field: value})


def test_fixed_order_products_and_inverse_match_blas(rng):
    """engine.fixed_order (the initial states' BLAS-free linear algebra) agrees with NumPy's BLAS and
    LAPACK to round-off, sums in index order (the result is the left-to-right sum, bit for bit), and
    refuses a singular matrix."""
    from engine import fixed_order

    x, m = rng.standard_normal((50, 6)), rng.standard_normal((6, 4))
    np.testing.assert_allclose(fixed_order.matmul(x, m), x @ m, rtol=1e-13, atol=1e-14)
    by_hand = ((((x[:, 0, None] * m[0] + x[:, 1, None] * m[1]) + x[:, 2, None] * m[2]) + x[:, 3, None] * m[3])
               + x[:, 4, None] * m[4]) + x[:, 5, None] * m[5]
    assert np.array_equal(fixed_order.matmul(x, m), by_hand)
    a = rng.standard_normal((6, 6))
    np.testing.assert_allclose(fixed_order.inverse(a) @ a, np.eye(6), atol=1e-12)
    np.testing.assert_allclose(fixed_order.inverse(a), np.linalg.inv(a), rtol=1e-10, atol=1e-12)
    with pytest.raises(ValueError, match="singular"):
        fixed_order.inverse(np.ones((3, 3)))
