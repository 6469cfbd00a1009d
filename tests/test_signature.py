"""Signatures and analysis (paper §§2–5) against analytic answers and the paper's claims."""

import numpy as np
import pytest

from hks_viewer.core import analysis
from hks_viewer.core.mesh import clean_mesh
from hks_viewer.core.shapes import grid, icosphere, roll_into_cylinder, spiky_blob, tip_vertices
from hks_viewer.core.signature import SignatureField, heat_trace, hks, log_times, paper_times
from hks_viewer.core.spectrum import compute_spectrum


@pytest.fixture(scope="module")
def sphere():
    return compute_spectrum(clean_mesh(*icosphere(5)), k=300)


@pytest.fixture(scope="module")
def blob():
    mesh = clean_mesh(*spiky_blob(6, 4))
    return mesh, compute_spectrum(mesh, k=120)


def test_sphere_hks_is_constant_and_equals_trace_over_area(sphere):
    times = paper_times(sphere.evals, 50)
    h = hks(sphere.evals, sphere.evecs, times)
    expected = heat_trace(sphere.evals, times) / sphere.area()
    np.testing.assert_allclose(h, np.broadcast_to(expected, h.shape), rtol=0.01)
    assert np.abs(h / expected - 1)[:, len(times) // 4:].max() < 3e-3  # beyond the smallest t
    # scaled HKS integrates to one at every t, with or without the constant pair
    for drop in (False, True):
        s = hks(sphere.evals, sphere.evecs, times, scaled=True, drop_constant=drop)
        np.testing.assert_allclose(sphere.mass @ s, 1.0, rtol=1e-10)


def test_time_rule_and_underflow_safety(sphere):
    times = paper_times(sphere.evals, 100)
    lam = sphere.evals
    np.testing.assert_allclose(times[[0, -1]], 4 * np.log(10) / lam[[-1, 1]])
    np.testing.assert_allclose(np.diff(np.log(times)), np.log(times[1] / times[0]))
    far = np.array([1e3, 1e6])  # e^{-lambda t} underflows for every lambda > 0
    s = hks(lam, sphere.evecs, far, scaled=True, drop_constant=True)
    assert np.isfinite(s).all() and (s > 0).all()
    np.testing.assert_allclose(sphere.mass @ s, 1.0)


def test_value_at_any_t_matches_the_block(sphere):
    times = paper_times(sphere.evals, 20)
    field = SignatureField(sphere.evals, sphere.evecs, times)
    # the interactive copies are float32: agreement to single precision
    np.testing.assert_allclose(field.at(times[7]), hks(sphere.evals, sphere.evecs, times)[:, 7], rtol=1e-5)
    t = np.sqrt(times[7] * times[8])  # between samples
    np.testing.assert_allclose(field.at(t, scaled=True),
                               hks(sphere.evals, sphere.evecs, [t], scaled=True)[:, 0], rtol=1e-5)


def test_curvature_from_small_t_expansion(sphere):
    field = SignatureField(sphere.evals, sphere.evecs, paper_times(sphere.evals, 20))
    K = analysis.hks_curvature(field, 0.08)
    assert abs(np.median(K) - 1.0) < 0.15  # unit sphere: K = 1
    Kd = analysis.angle_defect_curvature(sphere.mesh)
    np.testing.assert_allclose(np.median(Kd), 1.0, rtol=0.02)


def test_isometric_bend_leaves_hks_unchanged():
    v, f = grid(60, 20, 3.0, 1.0)
    flat = compute_spectrum(clean_mesh(v, f), k=60)
    rolled = compute_spectrum(clean_mesh(roll_into_cylinder(v, radius=1.5), f), k=60)
    times = paper_times(flat.evals, 30)
    a = hks(flat.evals, flat.evecs, times, scaled=True)
    b = hks(rolled.evals, rolled.evecs, times, scaled=True)
    assert np.abs(a / b - 1).max() < 0.01
    # and the bend is not trivial: vertices moved far
    assert np.abs(roll_into_cylinder(v, 1.5) - v).max() > 1.0


def test_stable_under_remeshing():
    def height_field(n):
        v, f = grid(n, n, 1.0, 1.0)
        v[:, 2] = 0.15 * np.sin(2 * np.pi * v[:, 0]) * np.cos(np.pi * v[:, 1])
        return compute_spectrum(clean_mesh(v, f), k=80)

    fine, coarse = height_field(60), height_field(40)
    times = log_times(1e-3, 1e-1, 20)
    a = hks(fine.evals, fine.evecs, times, scaled=True).reshape(61, 61, -1)[::3, ::3]
    b = hks(coarse.evals, coarse.evecs, times, scaled=True).reshape(41, 41, -1)[::2, ::2]
    assert np.median(np.abs(a / b - 1)) < 0.02


def test_distance_properties_and_window(blob):
    _mesh, spec = blob
    times = paper_times(spec.evals, 40)
    field = SignatureField(spec.evals, spec.evecs, times)
    t1, t2 = times[5], times[25]
    d0 = field.distance_from(0, t1, t2)
    assert d0[0] == 0.0 and (d0 >= 0).all()
    d7 = field.distance_from(7, t1, t2)
    np.testing.assert_allclose(d0[7], d7[0], rtol=1e-5)
    # equals the rectangle rule computed directly, on exactly the samples in [t1, t2]
    w = field.window(t1, t2)
    assert (w.start, w.stop) == (5, 26)
    s = hks(spec.evals, spec.evecs, times, scaled=True)
    direct = np.sqrt(((s[:, 5:26] - s[0, 5:26]) ** 2).sum(axis=1) * np.log(times[1] / times[0]))
    np.testing.assert_allclose(d0, direct, rtol=1e-4, atol=1e-6 * d0.max())
    # independent of the sample count (our quadrature)
    dense = SignatureField(spec.evals, spec.evecs, log_times(t1, t2, 200)).distance_from(0, t1, t2)
    sparse = SignatureField(spec.evals, spec.evecs, log_times(t1, t2, 50)).distance_from(0, t1, t2)
    np.testing.assert_allclose(dense, sparse, rtol=0.05, atol=1e-3 * d0.max())


def test_matching_shrinks_as_window_grows(blob):
    mesh, spec = blob
    times = paper_times(spec.evals, 60)
    field = SignatureField(spec.evals, spec.evecs, times, area=spec.area())
    tip = int(tip_vertices(6, 4)[0])
    small = analysis.matches(field, tip, times[0], times[15])
    middle = analysis.matches(field, tip, times[0], times[30])
    large = analysis.matches(field, tip, times[0], times[-1])
    assert tip in large
    assert set(large) <= set(middle) <= set(small)
    assert len(large) < len(small)
    # at small scales the other tips look alike: most of them are matched
    tips = tip_vertices(6, 4)
    near_tips = [np.linalg.norm(mesh.vertices[small] - mesh.vertices[t], axis=1).min() < 0.3 for t in tips]
    assert sum(near_tips) >= 4


def test_features_are_the_protrusion_tips(blob):
    mesh, spec = blob
    times = paper_times(spec.evals, 100)
    t = analysis.feature_time(times)
    found = analysis.feature_points(mesh, hks(spec.evals, spec.evecs, [t])[:, 0])
    assert sorted(found) == sorted(tip_vertices(6, 4))


def test_feature_ties_are_deterministic():
    mesh = clean_mesh(*grid(6, 6))
    values = np.zeros(mesh.n_vertices)  # all tied: exactly one vertex (the lowest index) wins
    assert list(analysis.feature_points(mesh, values)) == [0]


def test_heat_kernel_conserves_heat_and_diffusion_relatives(sphere):
    lam, phi, A = sphere.evals, sphere.evecs, sphere.mass
    t = 0.1
    k = analysis.heat_kernel(lam, phi, 5, t)
    np.testing.assert_allclose(A @ k, 1.0, rtol=1e-8)  # ∫ k_t(x, y) dy = 1
    f = np.zeros(len(A))
    f[5] = 1.0 / A[5]
    np.testing.assert_allclose(analysis.diffuse(lam, phi, A, f, t), k, rtol=1e-8, atol=1e-10)
    d = analysis.diffusion_distance(lam, phi, 5, t)
    ecc = analysis.eccentricity(lam, phi, A, t)
    np.testing.assert_allclose(ecc[5], (A @ d**2) / A.sum(), rtol=1e-8)
    gps = analysis.global_point_signature(lam, phi, 1)
    assert gps.shape == (len(A), len(lam) - 1)


def test_classical_mds_recovers_a_planar_configuration():
    pts = np.random.default_rng(3).normal(size=(12, 2))
    D = np.linalg.norm(pts[:, None] - pts[None], axis=2)
    Y = analysis.classical_mds(D)
    np.testing.assert_allclose(np.linalg.norm(Y[:, None] - Y[None], axis=2), D, atol=1e-8)


def test_matching_across_shapes_needs_common_times(blob):
    _mesh, spec = blob
    times = paper_times(spec.evals, 30)
    a = SignatureField(spec.evals, spec.evecs, times)
    b = SignatureField(spec.evals, spec.evecs, times * 1.1)
    with pytest.raises(ValueError, match="common times"):
        analysis.matches_across(a, 0, b, times[0], times[-1])
    same = analysis.matches_across(a, 3, a, times[0], times[-1])
    np.testing.assert_array_equal(same, analysis.matches(a, 3, times[0], times[-1]))


def test_mds_of_feature_signatures_uses_the_eq6_distance(blob):
    mesh, spec = blob
    times = paper_times(spec.evals, 60)
    field = SignatureField(spec.evals, spec.evecs, times, area=spec.area())
    feats = analysis.feature_points(mesh, field.at(analysis.feature_time(times)))
    t1, t2 = times[0], times[40]
    w = field.window(t1, t2)
    D = analysis.signature_distances(field.scaled[feats, w], field.log_step)
    for i, f in enumerate(feats):  # the same numbers as d[t1,t2] from each feature
        np.testing.assert_allclose(D[i], field.distance_from(int(f), t1, t2)[feats], rtol=1e-4,
                                   atol=1e-6 * D.max())
    Y = analysis.classical_mds(D)
    assert Y.shape == (len(feats), 2) and np.isfinite(Y).all()
