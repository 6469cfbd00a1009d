"""The guided tour says what the user will see: each claim checked on the Fig. 5 bar."""

import numpy as np
import pytest

from hks_viewer.core.shapes import demo_mesh, fig5_points
from hks_viewer.core.spectrum import compute_spectrum
from hks_viewer.model.session import Session, SpectrumSettings
from hks_viewer.model.tour import TOUR, TOUR_SHAPE, apply_step


@pytest.fixture(scope="module", params=[100, 200])
def bar(request, tmp_path_factory):
    from hks_viewer.core.cache import SpectrumCache

    mesh = demo_mesh(TOUR_SHAPE)
    s = Session(settings=SpectrumSettings(k=request.param))
    s.set_mesh(mesh)
    s.set_spectrum(compute_spectrum(mesh, k=request.param,
                                    cache=SpectrumCache(tmp_path_factory.mktemp("c"))))
    return s, fig5_points(mesh.vertices)


def step(title):
    return next(s for s in TOUR if s.title.startswith(title))


def test_tour_follows_the_papers_storyline():
    figures = [s.title.split(" — ")[0] for s in TOUR]
    assert list(dict.fromkeys(figures)) == ["Fig. 1", "Fig. 2", "Fig. 3", "Fig. 6", "Fig. 7", "Fig. 9"]


def test_every_step_applies(bar):
    s, _ = bar
    for st in TOUR:
        apply_step(s, st)
        assert s.view == st.view and len(s.picks) == len(st.picks)
        assert np.isfinite(s.scalars()).all()


def test_matches_steps_show_what_their_text_says(bar):
    s, tips = bar
    matched = {}
    for title in ("Fig. 7 — matches at small", "Fig. 7 — matches at middle", "Fig. 7 — matches over all"):
        apply_step(s, step(title))
        matched[title] = s.scalars()[tips[:3]].astype(bool).tolist()
    assert matched["Fig. 7 — matches at small"] == [True, True, True]  # all three tips
    assert matched["Fig. 7 — matches at middle"] == [True, True, False]  # the longer one drops out
    assert matched["Fig. 7 — matches over all"] == [True, False, False]  # only the tip itself


def test_distance_steps_darken_the_tips_at_small_scales_only(bar):
    s, tips = bar
    apply_step(s, step("Fig. 6 — distance at small"))
    small = s.scalars()
    apply_step(s, step("Fig. 6 — distance over all"))
    full = s.scalars()
    # the other tips are among the nearest few percent at small scales ...
    assert (small[tips[1:3]] < np.percentile(small, 5)).all()
    # ... and the longer protrusion's tip moves away once t2 is large
    assert full[tips[2]] / np.median(full) > small[tips[2]] / np.median(small)


def test_curvature_step_is_high_on_tips_and_low_in_saddles(bar):
    s, tips = bar
    apply_step(s, step("Fig. 3"))
    k = s.scalars()
    from hks_viewer.core.analysis import angle_defect_curvature

    curv = angle_defect_curvature(s.mesh, s.spectrum.mass)
    assert (k[tips[:3]] > np.percentile(k, 90)).all()
    assert k[curv < np.percentile(curv, 2)].mean() < np.median(k)  # the saddles at the bases
