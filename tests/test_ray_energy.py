"""The closed-form energy along a normal-mode amplitude ray (engine/ray_energy.py) and the exact-energy
rescale that uses it (``energy_along_ray = "closed_form"``): the built states' energies to round-off,
the same roots and branches as the built path, the built path's bits untouched."""
import numpy as np
import pytest

from engine import Parameters, initial, model, ray_energy, study
from engine.plan import plan

GENERAL = Parameters(masses=(1, 2, 0.7), stiffness=(1, 0.5, 2), rest_lengths=(2, 2.5, 1.8))


@pytest.mark.parametrize("params", [Parameters(), GENERAL], ids=["paper", "general"])
def test_closed_form_is_the_built_states_energy(rng, params):
    """At 2000 random (ray, scale) pairs, half of them carrying L != 0, E(s) in closed form equals the
    energy of the state normal_modes builds to 1e-13 relative, plus where a spring is barely stretched
    the cancellation in r_p - L_p: an error of a few eps L_p in r_p moves k (r_p - L_p)^2 / 2 by
    ~ eps L_p k |r_p - L_p| <= eps L_p sqrt(2 k E) (at E ~ 1e-5 that is 1e-13 of E by itself)."""
    n = 2000
    a, ph = rng.uniform(0.1, 1.5, (n, 3)), rng.uniform(0, 2 * np.pi, (n, 3))
    ang = np.where(rng.uniform(size=n) < 0.5, rng.uniform(-1, 1, n), 0.0)
    s = rng.uniform(0.0, 1.2, n)
    q, v = initial.normal_modes(params, a * s[:, None], ph, angular_momentum=ang)
    built = model.energy(params, q, v)
    closed = ray_energy.energies(params, ray_energy.coefficients(params, a, ph, ang), np.arange(n), s)
    cancellation = 16 * np.finfo(float).eps * params.rest_lengths.max() * np.sqrt(2 * params.stiffness.max() * built)
    assert np.all(np.abs(closed - built) <= 1e-13 * built + cancellation)
    # at s = 0 only the rigid rotation of the equilibrium triangle is left: L^2 / (2 I_0)
    at_rest = ray_energy.energies(params, ray_energy.coefficients(params, a, ph, ang), np.arange(n), np.zeros(n))
    eq = model.equilibrium_positions(params)
    np.testing.assert_allclose(at_rest, ang**2 / (2 * model.moment_of_inertia(params, eq)), rtol=1e-14, atol=1e-28)  # the springs at rest: (sqrt(a_p) - L_p)^2 ~ 1e-32


def test_closed_form_rescale_finds_the_built_roots(rng, paper):
    """Over 400 rays and energies across the first maximum of E(s) (so both branches occur), the closed
    form lands on the same branch and within 1e-12 relative of the built path's scale (round-off of E
    moves the root by ~eps / (dE/ds) / s: a few ulps, hundreds where E(s) is flat), hits E as closely,
    and builds states in the rest frame with the amplitude ratios kept."""
    n = 400
    a, ph = rng.uniform(0.5, 1.5, (n, 3)), rng.uniform(0, 2 * np.pi, (n, 3))
    a[::2], ph[::2] = 1.3, 0.0  # and the paper's rays (0, phi, 0), whose E(s) has a maximum near 0.8
    ph[::2, 1] = rng.uniform(0.2, 0.8, n // 2)
    energies = rng.uniform(0.05, 1.4, n)
    ang = np.where(rng.uniform(size=n) < 0.25, 0.3, 0.0)
    runs = {how: initial.rescale_to_energy(paper, "normal_modes", a, ph, energies, return_info=True,
                                           angular_momentum=ang, energy_along_ray=how)
            for how in initial.ENERGY_ALONG_RAY}
    built, (qc, vc, scaled, closed) = runs["built"][3], runs["closed_form"]
    assert set(built.branch.tolist()) == {0, 1}
    np.testing.assert_array_equal(closed.branch, built.branch)
    np.testing.assert_allclose(closed.scale, built.scale, rtol=1e-12, atol=0)
    assert (closed.scale != built.scale).any()  # not the same path: the test would not see a mix-up
    np.testing.assert_allclose(model.energy(paper, qc, vc), energies, rtol=1e-14, atol=0)
    np.testing.assert_allclose(model.angular_momentum(paper, qc, vc), ang, atol=1e-12)
    np.testing.assert_allclose(scaled, a * closed.scale[:, None], rtol=0, atol=0)


def test_energy_shell_takes_the_closed_form_too(paper):
    q, v, a, ph = initial.energy_shell(paper, 0.4, 300, seed=3, energy_along_ray="closed_form")
    _, _, ab, phb = initial.energy_shell(paper, 0.4, 300, seed=3)
    np.testing.assert_array_equal(ph, phb)  # the same draws
    np.testing.assert_allclose(a, ab, rtol=1e-12, atol=0)
    np.testing.assert_allclose(model.energy(paper, q, v), 0.4, rtol=1e-14, atol=0)


def test_closed_form_is_refused_where_states_are_not_linear_in_the_scale(paper):
    with pytest.raises(ValueError, match="normal_modes family's"):
        initial.rescale_to_energy(paper, "shape_modes", [[1, 1, 1]], [[0, 0.3, 0]], [0.3], energy_along_ray="closed_form")
    with pytest.raises(ValueError, match="must be one of built, closed_form"):
        initial.rescale_to_energy(paper, "normal_modes", [[1, 1, 1]], [[0, 0.3, 0]], [0.3], energy_along_ray="fast")
    with pytest.raises(study.StudyError, match="family 'microcanonical' is not"):
        study.parse({"study": {"name": "m"}, "initial": {"family": "microcanonical", "energy": [0.3],
                                                        "energy_along_ray": "closed_form"}})
    with pytest.raises(study.StudyError, match="this study asks for none"):  # a setting that would do nothing
        study.parse({"study": {"name": "m"}, "initial": {"energy_along_ray": "closed_form"}})


def test_a_study_plans_with_the_closed_form_and_keeps_its_default_fingerprint():
    """The setting reaches the plan (the groups' scales differ from the built plan's in their last bits
    only), it is part of the study's fingerprint when set, and a study that leaves it at "built" keeps the
    fingerprint it had before the setting existed (quiet default: stored runs stay resumable)."""
    spec = {"study": {"name": "m"}, "initial": {"energy": [0.3, 0.6, 0.85], "replicas": 2,
                                               "grid": [{"parameter": "phase_difference", "start": 0.1,
                                                         "stop": 1.5, "num": 4}]}}
    built = study.parse(spec)
    closed = study.parse({**spec, "initial": {**spec["initial"], "energy_along_ray": "closed_form"}})
    assert "energy_along_ray" not in built.model_dump(mode="json")["initial"]
    assert closed.model_dump(mode="json")["initial"]["energy_along_ray"] == "closed_form"
    assert built.fingerprint() != closed.fingerprint()
    pb, pc = plan(built).groups, plan(closed).groups
    np.testing.assert_allclose(pc.amplitude_scale, pb.amplitude_scale, rtol=1e-12, atol=0)
    assert pc.branch.tolist() == pb.branch.tolist()


def test_closed_form_stays_finite_at_a_collapsed_edge(paper):
    """Along the pure u1 ray the edge vectors shrink along themselves, so r_p(s)^2 = a + 2 s b + s^2 c
    reaches 0 at one scale, where its round-off can fall below 0: the energy there is that of the
    collapsed springs, finite, not NaN (which would break the scan's running maximum)."""
    c = ray_energy.coefficients(paper, np.array([[1.0, 0.0, 0.0]]), np.zeros((1, 3)), np.zeros(1))
    collapse = -c[0, 8] / c[0, 9]  # where a + 2 s b + s^2 c is smallest: 0 for parallel vectors
    s = collapse * (1 + np.linspace(-1e-13, 1e-13, 101))
    e = ray_energy.energies(paper, c, np.zeros(s.size, np.int64), s)
    assert np.all(np.isfinite(e))
