"""Initial-condition families: rest frame, exact energies, replicas, and the paper's energy landmarks."""
import numpy as np
import pytest

from engine import Parameters, initial, model


def assert_rest_frame(params, q, v, tol=1e-12):
    np.testing.assert_allclose(model.linear_momentum(params, v), 0, atol=tol)
    np.testing.assert_allclose(model.angular_momentum(params, q, v), 0, atol=tol)
    np.testing.assert_allclose(model.centre_of_mass(params, q), 0, atol=tol)


def random_modes(rng, n, scale):
    return scale * rng.uniform(0.1, 1, (n, 3)), rng.uniform(0, 2 * np.pi, (n, 3))


@pytest.mark.parametrize("name", initial.FAMILIES)
def test_families_are_in_the_rest_frame(rng, paper, name):
    a, ph = random_modes(rng, 40, 0.5)
    q, v = initial.family(name)(paper, a, ph)
    assert q.shape == (40, 3, 2)
    assert_rest_frame(paper, q, v)


def test_general_parameters_normal_modes_rest_frame(rng):
    params = Parameters(masses=(1, 2, 0.7), stiffness=(1, 0.5, 2), rest_lengths=(2, 2.5, 1.8))
    q, v = initial.normal_modes(params, *random_modes(rng, 10, 0.3))
    assert_rest_frame(params, q, v)


@pytest.mark.parametrize("name", initial.FAMILIES)
def test_rescale_hits_the_exact_energy(rng, paper, name):
    a, ph = random_modes(rng, 12, 0.2)
    energies = np.linspace(0.01, 1.5, 12)
    q, v, scaled = initial.rescale_to_energy(paper, name, a, ph, energies)
    np.testing.assert_allclose(model.energy(paper, q, v), energies, atol=1e-10, rtol=0)
    np.testing.assert_allclose(scaled / np.linalg.norm(scaled, axis=1)[:, None],
                               a / np.linalg.norm(a, axis=1)[:, None], rtol=1e-12)  # ratios kept
    assert_rest_frame(paper, q, v)


def test_energy_shell(paper):
    q, v, a, ph = initial.energy_shell(paper, 0.4, 200, seed=3)
    np.testing.assert_allclose(model.energy(paper, q, v), 0.4, atol=1e-10, rtol=0)
    assert_rest_frame(paper, q, v)
    q2, v2, a2, _ = initial.energy_shell(paper, 0.4, 200, seed=3)
    np.testing.assert_array_equal(q, q2)  # seeded


def test_replicas(paper):
    q, v = initial.normal_modes(paper, [[0.5, 0.5, 0.5], [1, 0.2, 0.3]], [[0, 1, 2], [0, 0, 0]])
    qq, vv, group, rep = initial.replicas(paper, q, v, 10, perturbation=1e-8, seed=7)
    assert qq.shape == (20, 3, 2)
    np.testing.assert_array_equal(group, np.repeat([0, 1], 10))
    np.testing.assert_array_equal(rep, np.tile(np.arange(10), 2))
    np.testing.assert_allclose(qq[rep == 0], q, atol=1e-15)
    d = np.abs(qq - np.repeat(q, 10, axis=0)).max(axis=(1, 2))
    assert np.all(d[rep > 0] > 1e-10) and np.all(d < 1e-7)
    assert_rest_frame(paper, qq, vv)


def test_msd_example_lands_in_the_levy_window(paper):
    """docs/physics.md: with Cartesian amplitudes, the SI's MSD example (A = 1.3, phi2 = pi/8) has
    0.35 < E < 0.7, the window of 1 < alpha < 2."""
    q, v = initial.normal_modes(paper, [[1.3, 1.3, 1.3]], [[0, np.pi / 8, 0]])
    assert 0.35 < model.energy(paper, q, v)[0] < 0.7


def test_small_amplitude_energy_is_quadratic(paper):
    """Shape modes: E ~ sum (K_l A_l^2 / 2) at zero phase (pure displacement)."""
    a = np.array([[1e-3, 2e-3, 1.5e-3]])
    q, v = initial.shape_modes(paper, a, np.zeros((1, 3)))
    expected = 0.5 * np.sum(np.array([3 / 8, 3 / 8, 3 / 4]) * a**2)
    assert model.energy(paper, q, v)[0] == pytest.approx(expected, rel=1e-2)


@pytest.mark.parametrize("kwargs,match", [
    (dict(amplitudes=[[np.nan, 1, 1]], phases=[[0, 0, 0]]), "amplitudes"),
    (dict(amplitudes=[[1, 1, 1]], phases=[[0, np.inf, 0]]), "phases"),
    (dict(amplitudes=[[1, 1]], phases=[[0, 0]]), "amplitudes"),
])
def test_bad_amplitudes(paper, kwargs, match):
    with pytest.raises(ValueError, match=match):
        initial.normal_modes(paper, **kwargs)


def test_bad_energy_and_family(paper):
    with pytest.raises(ValueError, match="energies"):
        initial.rescale_to_energy(paper, "normal_modes", [[1, 1, 1]], [[0, 0, 0]], [-1.0])
    with pytest.raises(ValueError, match="family"):
        initial.family("spherical_cows")


def test_rescale_takes_the_smallest_root_and_flags_the_branch(paper):
    """Along the (0, pi/8, 0) ray E(s) rises to a maximum (~0.8), dips and rises again: 0.3 and 0.75 are
    reached on the first rising branch, 0.85 and 1.0 only past the maximum (branch 1, an inverted
    triangle: w3 < 0 at t = 0).  Each scale is the first root of a fine scan of the ray."""
    energies = np.array([0.3, 0.75, 0.85, 1.0])
    q, v, _, found = initial.rescale_to_energy(paper, "normal_modes", [[1.3, 1.3, 1.3]], [[0, np.pi / 8, 0]],
                                               energies, return_info=True)
    np.testing.assert_allclose(model.energy(paper, q, v), energies, rtol=1e-13)
    assert found.branch.tolist() == [0, 0, 1, 1]
    w3 = model.cartesian_to_shape(paper, q, v).w[:, 2]
    assert (w3[:2] > 0).all() and (w3[2:] < 0).all()
    s = np.linspace(1e-3, 4.0, 20_001)
    qq, vv = initial.normal_modes(paper, 1.3 * s[:, None] * np.ones(3), np.tile([0, np.pi / 8, 0], (s.size, 1)))
    e = model.energy(paper, qq, vv)
    first = np.array([s[np.argmax(e >= target)] for target in energies])
    np.testing.assert_allclose(found.scale, first, atol=s[1] - s[0])


def test_study_groups_record_scale_branch_and_w3(tmp_path):
    from engine import study
    from engine.plan import plan

    st = study.parse({"study": {"name": "b"}, "initial": {"energy": [0.3, 0.85, 0.79], "replicas": 1}})
    groups = plan(st).groups
    assert groups.branch.tolist() == [0, 1, 0] and (groups.amplitude_scale > 0).all()
    assert groups.w3_0.iloc[0] > 0 > groups.w3_0.iloc[1]
    # the sweep crosses the ray's energy maximum (0.797) between 0.79 and 0.85: flagged at 0.85 only
    assert groups.branch_changed.tolist() == [False, True, False]


def test_branch_changes_are_flagged_per_ray():
    from engine.plan import branch_changed

    ray = np.array([[1, 0], [1, 0], [2, 0], [2, 0], [1, 0]], float)
    energy = np.array([0.5, 0.9, 0.5, 0.9, 0.7])
    branch = np.array([0, 1, 1, 1, 0])
    assert branch_changed(ray, energy, branch).tolist() == [False, True, False, False, False]
    assert not branch_changed(ray, np.full(5, np.nan), branch).any()
    partly = np.array([0.5, 0.9, np.nan, 0.9, 0.7])  # ray 2's lower energy not rescaled: nothing to compare with
    assert branch_changed(ray, partly, branch).tolist() == [False, True, False, False, False]
    one_ray = np.ones((5, 2))  # every column constant: one family, sorted by energy
    assert branch_changed(one_ray, energy, branch).tolist() == [False, True, True, False, True]
    apart = ray + np.array([[0, 0], [0, 0], [1e-13, 0], [0, 0], [0, 0]])  # rays equal to 12 decimals are one ray
    assert branch_changed(apart, energy, branch).tolist() == [False, True, False, False, False]


def test_row_blocks_give_the_bits_of_one_call(rng, paper, monkeypatch):
    """engine.rowblocks: the builders, the exact-energy rescale (scan, brackets and Illinois steps over
    blocks of rows on threads, the refinement in blocks of initial.REFINE_BLOCK rows), the replicas and the Lyapunov shadows give the same bits in blocks of 64
    rows as in one block, at L = 0 and L != 0; rows of shape_modes that cannot be built are found inside
    their block (inf energy at the same rows)."""
    from engine import rowblocks

    a, ph = random_modes(rng, 100, 0.4)
    ang = np.where(rng.uniform(size=100) < 0.5, 0.2, 0.0)
    energies = rng.uniform(0.3, 1.4, 100)
    scales = np.linspace(0.5, 12.0, 100)

    def everything():
        q, v = initial.normal_modes(paper, a, ph, angular_momentum=ang)
        qs, vs, scaled = initial.rescale_to_energy(paper, "normal_modes", a, ph, energies, angular_momentum=ang)
        qr, vr, _, _ = initial.replicas(paper, qs, vs, 3, seed=2, angular_momentum=ang)
        shadow = initial.shadow(paper, qr, vr, 1e-6, seed=5)
        shape = initial._energies(paper, initial.shape_modes, a, ph, scales, ang)
        return q, v, qs, vs, scaled, qr, vr, *shadow, shape

    monkeypatch.setattr(rowblocks, "ROW_BLOCK", 1 << 20)
    whole = everything()
    assert np.isinf(whole[-1]).any() and np.isfinite(whole[-1]).any()
    monkeypatch.setattr(rowblocks, "ROW_BLOCK", 64)
    monkeypatch.setattr(initial, "REFINE_BLOCK", 48)  # the refinement over several blocks too
    for one, blocked in zip(whole, everything()):
        assert one.tobytes() == blocked.tobytes()


def test_row_blocks_keep_the_callers_floating_point_error_handling():
    """np.errstate is per thread: the blocks run under the caller's (an overflow the plan refuses anyway
    is not printed from the threads)."""
    import warnings

    from engine import rowblocks

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with np.errstate(over="ignore"):
            out = rowblocks.map_rows(lambda rows: np.exp(np.full(rows.stop - rows.start, 1000.0)), 4096, block=64)
    assert np.isinf(out).all()
    with pytest.warns(RuntimeWarning, match="overflow"), np.errstate(over="warn"):
        rowblocks.map_rows(lambda rows: np.exp(np.full(rows.stop - rows.start, 1000.0)), 4096, block=64)


def test_row_blocks_refuse_blocks_that_differ_from_the_first():
    """map_rows writes each block into arrays the first block shaped: a block of another dtype or
    trailing shape is an error, not a silent cast or broadcast (np.concatenate promoted or raised)."""
    from engine import rowblocks

    with pytest.raises(ValueError, match="every block must give the same kind"):
        rowblocks.map_rows(lambda rows: np.zeros(rows.stop - rows.start, np.int64 if rows.start else np.float64), 256,
                           block=64)
    with pytest.raises(ValueError, match="every block must give the same kind"):
        rowblocks.map_rows(lambda rows: np.zeros((rows.stop - rows.start, 1 if rows.start else 3)), 256, block=64)
    out = rowblocks.map_rows(lambda rows: (np.arange(rows.start, rows.stop), np.ones((rows.stop - rows.start, 2))), 200,
                             block=64)
    assert out[0].tolist() == list(range(200)) and out[1].shape == (200, 2)


def test_rest_frame_check_catches_each_residual(rng, paper):
    """check_rest_frame passes built states (at L = 0.3) and states moved by round-off, and raises for a
    centre of mass, a momentum or an angular momentum off by 1e-9 in one state of fifty (the tolerance:
    1e-12 of the scales 1 + sum m |r| ~ 7, 1 + sum m |v| ~ 1.5)."""
    a, ph = random_modes(rng, 50, 0.5)
    q, v = initial.normal_modes(paper, a, ph, angular_momentum=0.3)
    initial.check_rest_frame(paper, q, v, L=0.3)
    initial.check_rest_frame(paper, q + 1e-15, v - 1e-15, L=0.3)
    with pytest.raises(AssertionError, match="not in the rest frame"):
        initial.check_rest_frame(paper, q, v, L=0.3 + 1e-9)
    rotated = v.copy()
    rotated[7] += 1e-9 * np.stack([-q[7, :, 1], q[7, :, 0]], axis=-1)  # a rigid rotation: L + 1e-9 I
    moved, pushed = q.copy(), v.copy()
    moved[7] += 1e-9
    pushed[7] += 1e-9
    for qq, vv in ((moved, v), (q, pushed), (q, rotated)):
        with pytest.raises(AssertionError, match="not in the rest frame"):
            initial.check_rest_frame(paper, qq, vv, L=0.3)


def test_the_shadows_directions_are_the_whole_draws_read_row_by_row(monkeypatch):
    """engine.initial.shadow_directions gives rows of the two whole draws of default_rng(seed) (dq for
    every state, then dv), for rows inside, across and at the ends of the recorded marks."""
    n, seed = 50, 11
    draw = np.random.default_rng(seed)
    dq, dv = draw.standard_normal((n, 3, 2)), draw.standard_normal((n, 3, 2))
    for mark in (7, initial.DIRECTION_MARK):  # the marks of each spacing are their own (cached by it)
        monkeypatch.setattr(initial, "DIRECTION_MARK", mark)
        for rows in (slice(0, n), slice(0, 1), slice(3, 4), slice(7, 14), slice(5, 23), slice(49, 50), slice(20, 20)):
            got_q, got_v = initial.shadow_directions(seed, n, rows)
            assert got_q.tobytes() == dq[rows].tobytes() and got_v.tobytes() == dv[rows].tobytes(), (mark, rows)
    with pytest.raises(ValueError, match="not rows of an ensemble of 50"):
        initial.shadow_directions(seed, n, slice(n - 2, n + 5))  # would read the velocities' draws for positions


def test_a_shadow_is_the_one_drawn_for_the_whole_ensemble_and_depends_on_its_row_only():
    """A trajectory's Lyapunov shadow is fixed by its state, the seed and its row: at L = 0 the bits of the
    definition applied to the whole ensemble at once (one draw of all directions), and, in an ensemble
    that mixes L = 0 and L != 0, computed alone (first = j: a replayed trajectory's) or in blocks it is
    its shadow in the whole, at its reference's energy and L."""
    from engine import microcanonical

    prm = Parameters()
    q0, v0 = microcanonical.sample(prm, 1.0, 40, seed=2)
    draw = np.random.default_rng(4)
    dq, dv = draw.standard_normal(q0.shape), draw.standard_normal(v0.shape)
    norm = np.sqrt(np.sum(dq**2, axis=(1, 2)) + np.sum(dv**2, axis=(1, 2)))[:, None, None]
    qs, vs = initial._finish(prm, q0 + 1e-6 * dq / norm, v0 + 1e-6 * dv / norm)
    target = model.energy(prm, q0, v0) - model.potential_energy(prm, qs)
    vs = vs * np.sqrt(np.clip(target, 0, None) / model.kinetic_energy(prm, vs))[:, None, None]
    got = initial.shadow(prm, q0, v0, 1e-6, seed=4)
    assert got[0].tobytes() == qs.tobytes() and got[1].tobytes() == vs.tobytes()

    q1, v1 = microcanonical.sample(prm, 1.0, 6, seed=3, angular_momentum=0.5)
    q, v = np.concatenate([q0[:6], q1])[[0, 6, 1, 7, 8, 2, 3, 9, 10, 4, 5, 11]], np.concatenate([v0[:6], v1])[
        [0, 6, 1, 7, 8, 2, 3, 9, 10, 4, 5, 11]]
    whole = initial.shadow(prm, q, v, 1e-6, seed=4)
    for j in range(12):
        alone = initial.shadow(prm, q[j:j + 1], v[j:j + 1], 1e-6, seed=4, first=j, total=12)
        assert alone[0].tobytes() == whole[0][j:j + 1].tobytes() and alone[1].tobytes() == whole[1][j:j + 1].tobytes()
    halves = [initial.shadow(prm, q[s], v[s], 1e-6, seed=4, first=s.start, total=12) for s in (slice(0, 5), slice(5, 12))]
    assert np.concatenate([h[0] for h in halves]).tobytes() == whole[0].tobytes()
    np.testing.assert_allclose(model.angular_momentum(prm, *whole), model.angular_momentum(prm, q, v), atol=1e-13)
    np.testing.assert_allclose(model.energy(prm, *whole), model.energy(prm, q, v), rtol=1e-12)
    with pytest.raises(ValueError, match="not rows of an ensemble of 12"):
        initial.shadow(prm, q[:3], v[:3], 1e-6, first=10, total=12)
