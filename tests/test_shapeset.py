"""Several shapes in step (no Qt): common times, a pick on one shape drives the others."""

import numpy as np
import pytest

from hks_viewer.core.shapes import demo_set
from hks_viewer.core.spectrum import compute_spectrum
from hks_viewer.model.session import SpectrumSettings
from hks_viewer.model.shapeset import ShapeSet


@pytest.fixture(scope="module")
def spectra(tmp_path_factory):
    from hks_viewer.core.cache import SpectrumCache

    cache = SpectrumCache(tmp_path_factory.mktemp("cache"))
    return [compute_spectrum(m, k=80, cache=cache) for m in demo_set("creature")[:3]]


@pytest.fixture
def shapes(spectra):
    s = ShapeSet.of(3, SpectrumSettings(k=80, n_times=50))
    for m, spec in zip(s.members, spectra, strict=True):
        m.set_mesh(spec.mesh)
    s.set_spectra(spectra)
    return s


def test_members_share_times_inside_every_shapes_own_range(shapes, spectra):
    from hks_viewer.core.signature import paper_times

    t = shapes.members[0].times
    for m, spec in zip(shapes.members, spectra, strict=True):
        np.testing.assert_array_equal(m.times, t)
        own = paper_times(spec.evals, 50, spec.zero_modes)
        assert own[0] <= t[0] * (1 + 1e-12) and t[-1] <= own[-1] * (1 + 1e-12)


def test_pick_on_any_shape_moves_the_best_match_on_all(shapes):
    seen = []
    shapes.picks_changed.connect(lambda: seen.append(shapes.source))
    times = shapes.members[0].times
    shapes.members[0].set_t_range(times[0], times[-1])  # all scales: only the true partner is near
    tip = int(np.argmax(shapes.members[1].mesh.vertices[:, 0]))  # the nose, in the walk pose
    shapes.pick(1, tip)
    assert seen[-1] == 1 and shapes.source == 1
    first = shapes.members[1].mesh.vertices
    for i in (0, 2):
        m = shapes.members[i]
        assert m.reference is not None
        # one connectivity: the best match of the nose lies on the same head end (radius 0.24)
        v = shapes.matched_vertex(i)
        assert np.linalg.norm(m.mesh.vertices[v] - m.mesh.vertices[tip]) < 0.3
        m.set_view("similarity")
        d = m.scalars()
        assert np.argmin(d) == v and d[v] < 0.2 * np.median(d)
    assert np.allclose(first, shapes.members[1].mesh.vertices)
    assert shapes.members[1].reference is None  # the source measures from its own pick


def test_window_view_and_t_mirror_across_members(shapes):
    m0, m2 = shapes.members[0], shapes.members[2]
    times = m0.times
    m2.set_t_range(times[3], times[20])
    assert m0.t_range == m2.t_range == shapes.members[1].t_range
    m0.set_view("matches", threshold=0.1)
    assert all(m.view == "matches" and m.threshold == 0.1 for m in shapes.members)
    m0.set_t(times[10])
    assert all(m.t == times[10] for m in shapes.members)


def test_curves_and_feature_embedding(shapes):
    shapes.pick(0, 10)
    curves = shapes.curves()
    assert len(curves) == 3 and "pick" in curves[0][0] and "best match" in curves[1][0]
    emb = shapes.feature_embedding()
    assert emb.points.shape == (len(emb.shape), 2) and set(emb.shape) == {0, 1, 2}
    # the same feature on two poses embeds close together: each dot's nearest other dot from
    # another shape is nearer than the typical spread
    d = np.linalg.norm(emb.points[:, None] - emb.points[None], axis=2)
    d[emb.shape[:, None] == emb.shape[None, :]] = np.inf
    assert np.median(d.min(axis=1)) < 0.2 * np.ptp(emb.points[:, 0])


def test_shapes_of_very_different_sizes_are_flagged(spectra):
    from dataclasses import replace

    big = replace(spectra[1], evals=spectra[1].evals / 1e4)  # the same shape 100x larger
    s = ShapeSet.of(2, SpectrumSettings(k=80, n_times=50))
    for m, spec in zip(s.members, (spectra[0], big), strict=True):
        m.set_mesh(spec.mesh)
    s.set_spectra([spectra[0], big])
    assert s.warning and "do not overlap" in s.warning
    np.testing.assert_array_equal(s.members[1].times, s.members[0].times)  # the first shape's
    assert np.isfinite(s.members[1].signatures.scaled).all()
    ok = ShapeSet.of(2, SpectrumSettings(k=80, n_times=50))
    for m, spec in zip(ok.members, spectra[:2], strict=True):
        m.set_mesh(spec.mesh)
    ok.set_spectra(list(spectra[:2]))
    assert ok.warning is None
