"""The session model alone (no Qt): picks, time window, views, state."""

import numpy as np
import pytest

from hks_viewer.core.shapes import demo_mesh
from hks_viewer.core.spectrum import compute_spectrum
from hks_viewer.model.session import VIEWS, ColourScale, Session, SpectrumSettings


@pytest.fixture(scope="module")
def ready():
    mesh = demo_mesh()
    return mesh, compute_spectrum(mesh, k=60)


@pytest.fixture
def session(ready):
    mesh, spec = ready
    s = Session(settings=SpectrumSettings(k=60, n_times=40))
    s.set_mesh(mesh)
    s.set_spectrum(spec)
    return s


def test_events_fire_and_values_are_clipped(session):
    seen = []
    session.picks_changed.connect(lambda: seen.append("picks"))
    session.t_range_changed.connect(lambda: seen.append("range"))
    session.pick(5)
    session.pick(9, add=True)
    session.pick(5, add=True)  # shift-clicking a pin again removes it
    assert session.picks == [9]
    times = session.times
    session.set_t_range(times[-1] * 10, times[0] / 10)  # reversed and out of range
    assert session.t_range == (times[0], times[-1])
    assert seen == ["picks", "picks", "picks", "range"]
    with pytest.raises(ValueError):
        session.pick(10**9)


def test_every_view_gives_a_finite_field(session):
    session.pick(100)
    for view in VIEWS:
        session.set_view(view)
        values = session.scalars()
        assert values.shape == (session.mesh.n_vertices,) and np.isfinite(values).all(), view
    session.set_view("matches")
    assert set(np.unique(session.scalars())) <= {0.0, 1.0}
    assert session.scalars()[100] == 1.0  # the pick matches itself
    session.set_view("features")
    assert len(session.feature_vertices()) == 6  # the demo shape's six protrusions


def test_state_round_trip(session, ready):
    session.pick(42)
    session.pick(77, add=True)
    session.set_t_range(session.times[3], session.times[20])
    session.colour = ColourScale("percentile", 5.0, (0.0, 1.0), "inferno")
    session.set_view("similarity", log_colour=True)
    state = session.to_state(camera={"position": [1, 2, 3], "focal_point": [0, 0, 0], "up": [0, 0, 1]})
    mesh, spec = ready
    other = Session(settings=SpectrumSettings(k=60, n_times=40))
    other.set_mesh(mesh)
    other.set_spectrum(spec)
    other.apply_state(state)
    assert other.to_state(state["camera"]) == state


def test_colour_ranges():
    v = np.arange(101.0)
    assert ColourScale("auto").range_of(v) == (0.0, 100.0)
    assert ColourScale("percentile", 10.0).range_of(v) == pytest.approx((10.0, 90.0))
    assert ColourScale("fixed", fixed=(3.0, 4.0)).range_of(v) == (3.0, 4.0)
    assert ColourScale("auto").range_of(v, log=True)[0] == 1.0  # log scales skip non-positive values
