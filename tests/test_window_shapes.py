"""Several shapes side by side, the features panel and the tour, in a real window on Xvfb."""

import os

import numpy as np
import pytest

pytest.importorskip("pyvistaqt")
pytestmark = pytest.mark.skipif(not os.environ.get("DISPLAY"), reason="needs Xvfb (not found)")

from PyQt5.QtCore import QPoint, QSettings, Qt  # noqa: E402
from PyQt5.QtTest import QTest  # noqa: E402

from hks_viewer.app.window import MainWindow  # noqa: E402
from hks_viewer.core.cache import SpectrumCache  # noqa: E402
from hks_viewer.core.shapes import demo_set  # noqa: E402
from hks_viewer.model.session import SpectrumSettings  # noqa: E402
from hks_viewer.model.tour import TOUR  # noqa: E402


@pytest.fixture
def settings_dir(tmp_path):
    QSettings.setDefaultFormat(QSettings.IniFormat)
    QSettings.setPath(QSettings.IniFormat, QSettings.UserScope, str(tmp_path / "settings"))
    return tmp_path


@pytest.fixture
def poses(qtbot, settings_dir):
    w = MainWindow(SpectrumCache(settings_dir / "cache"), SpectrumSettings(k=60, n_times=50), n_views=3)
    qtbot.addWidget(w)
    w.show()
    qtbot.waitExposed(w)
    with qtbot.waitSignal(w.shapes.picks_changed, timeout=60000):
        w.open_set(demo_set("creature")[:3])
    qtbot.waitUntil(lambda: w.job is None, timeout=10000)
    qtbot.wait(50)
    return w


def view_pixels(w, i):
    """The rendered pixels of view i (the screenshot is split along the views' viewports)."""
    w._recolour_now()
    img = w.plotter.screenshot(return_img=True)[..., :3].astype(int)
    h, width = img.shape[:2]
    x0, y0, x1, y1 = w.scenes[i].renderer.GetViewport()
    return img[int((1 - y1) * h):int((1 - y0) * h), int(x0 * width):int(x1 * width)]


def visible_vertex(w, i):
    """A vertex of view i seen near that view's centre, and its display position."""
    ren = w.scenes[i].renderer
    mesh = w.shapes.members[i].mesh
    cam = np.array(ren.camera.position)
    x0, y0, x1, y1 = ren.GetViewport()
    width, height = w.plotter.ren_win.GetSize()
    cx, cy = 0.5 * (x0 + x1) * width, 0.5 * (y0 + y1) * height
    best = None
    for v in range(0, mesh.n_vertices, 7):
        ren.SetWorldPoint(*mesh.vertices[v], 1.0)
        ren.WorldToDisplay()
        x, y, _ = ren.GetDisplayPoint()
        score = abs(x - cx) + abs(y - cy) + 50 * np.linalg.norm(mesh.vertices[v] - cam)
        if best is None or score < best[0]:
            best = (score, v, x, y)
    return best[1], best[2], best[3]


def click(w, x, y):
    ratio = w.plotter.interactor.devicePixelRatio()
    height = w.plotter.interactor.height()
    QTest.mouseClick(w.plotter.interactor, Qt.LeftButton, Qt.NoModifier,
                     QPoint(round(x / ratio), round(height - y / ratio)))


def test_a_pick_on_one_view_updates_every_view(poses, qtbot):
    w = poses
    s = w.shapes
    assert [len(sc.poly.points) for sc in w.scenes] == [m.mesh.n_vertices for m in s.members]
    w.session.set_view("similarity")
    times = w.session.times
    w.session.set_t_range(times[0], times[-1])
    qtbot.wait(80)
    before = [view_pixels(w, i) for i in range(3)]
    vertex, x, y = visible_vertex(w, 2)
    click(w, x, y)
    qtbot.wait(80)
    assert s.source == 2  # the click landed on the third view
    picked = s.members[2].picks[0]
    mesh = s.members[2].mesh
    assert np.linalg.norm(mesh.vertices[picked] - mesh.vertices[vertex]) < 3 * mesh.mean_edge_length()
    after = [view_pixels(w, i) for i in range(3)]
    for i in range(3):  # every view recoloured, not only the clicked one
        changed = np.abs(after[i] - before[i]).sum(axis=2) > 30
        assert changed.mean() > 0.01, f"view {i} did not change"
    # the others mark their best match at the true partner's part (one connectivity)
    for i in (0, 1):
        other = s.members[i]
        assert other.reference is not None
        best = other.picks[0]
        assert np.linalg.norm(other.mesh.vertices[best] - other.mesh.vertices[picked]) < 0.25 * np.sqrt(
            other.spectrum.area()) + 0.5
        assert w.scenes[i]._markers[0].visibility
    # the plot has one curve per shape and the t-range moved every member
    assert len(w.curves) == 3
    w.range_slider.setValue((np.log10(times[0]), np.log10(times[10])))
    qtbot.wait(80)
    assert all(abs(m.t_range[1] / times[10] - 1) < 0.05 for m in s.members)


def test_matches_view_shows_the_matched_set_on_all_shapes(poses, qtbot):
    w = poses
    s = w.shapes
    w.session.set_view("matches", threshold=0.1)
    nose = int(np.argmax(s.members[0].mesh.vertices[:, 0]))
    s.pick(0, nose)
    qtbot.wait(80)
    for i, m in enumerate(s.members):
        matched = np.flatnonzero(w.scenes[i].poly.point_data["values"] > 0.5)
        assert len(matched) > 0
        # matched vertices on every pose sit on the head end, as the pick does
        assert np.median(m.mesh.vertices[matched, 0]) > 1.4, i


def test_mds_dot_click_picks_its_vertex(poses, qtbot):
    w = poses
    w.features_dock.show()
    w._update_embedding()
    emb = w.embedding
    assert emb is not None and len(emb.points) >= 6 and set(emb.shape) == {0, 1, 2}
    j = int(np.flatnonzero(emb.shape == 1)[0])
    spot = w.mds_dots.points()[j]
    w._on_mds_clicked(w.mds_dots, [spot])
    qtbot.wait(50)
    assert w.shapes.source == 1 and w.shapes.members[1].picks[0] == emb.vertex[j]


def test_guided_tour_steps_set_view_picks_and_range(qtbot, settings_dir):
    w = MainWindow(SpectrumCache(settings_dir / "cache"), SpectrumSettings(k=60, n_times=50))
    qtbot.addWidget(w)
    w.show()
    qtbot.waitExposed(w)
    with qtbot.waitSignal(w.session.spectrum_changed, timeout=60000):
        w.start_tour()
    qtbot.wait(50)
    assert w.tour_dock.isVisible() and w.tour_step == 0
    assert w.session.mesh.name == "fig5_bar" and len(w.session.picks) == 4
    assert len(w.curves) == 4
    seen = []
    for i in range(1, len(TOUR)):
        QTest.mouseClick(w.tour_next, Qt.LeftButton)
        qtbot.wait(20)
        assert w.session.view == TOUR[i].view
        assert w.view_combo.currentText() == TOUR[i].view
        seen.append(w.session.t_range)
        assert TOUR[i].title in w.tour_title.text()
    assert not w.tour_next.isEnabled()
    assert len(set(seen)) > 2  # the steps really move the time window
    QTest.mouseClick(w.tour_back, Qt.LeftButton)
    assert w.session.view == TOUR[-2].view


def test_dropping_several_files_opens_them_side_by_side(qtbot, settings_dir):
    from PyQt5.QtCore import QMimeData, QPointF, QUrl
    from PyQt5.QtGui import QDropEvent

    from hks_viewer.core.shapes import ASSETS

    w = MainWindow(SpectrumCache(settings_dir / "cache"), SpectrumSettings(k=60, n_times=50))
    qtbot.addWidget(w)
    w.show()
    paths = [str(ASSETS / "creature_rest.ply"), str(ASSETS / "creature_sit.ply")]
    mime = QMimeData()
    mime.setUrls([QUrl.fromLocalFile(p) for p in paths])
    w.dropEvent(QDropEvent(QPointF(50, 50), Qt.CopyAction, mime, Qt.LeftButton, Qt.NoModifier))
    assert len(w.others) == 1 and w.session.mesh is None  # this window keeps what it had
    other = w.others[0]
    qtbot.addWidget(other)
    qtbot.waitUntil(lambda: other.shapes.ready and other.job is None, timeout=60000)
    assert [m.mesh_path for m in other.shapes.members] == paths
    assert len(other.scenes) == 2 and other.link_action.isChecked()


def test_side_by_side_session_round_trips_through_a_file(poses, qtbot, settings_dir):
    from hks_viewer.model.session import load_state, save_state

    w = poses
    times = w.session.times
    w.session.set_view("similarity")
    w.session.set_t_range(times[2], times[30])
    w.shapes.pick(2, 1234)
    path = settings_dir / "three.json"
    save_state(path, w.state())
    state = load_state(path)
    assert state["shapes"] == ["demo:creature_rest", "demo:creature_walk", "demo:creature_graze"]
    fresh = MainWindow(SpectrumCache(settings_dir / "cache"), SpectrumSettings(k=60, n_times=50))
    qtbot.addWidget(fresh)
    fresh.restore_state(state)
    assert len(fresh.others) == 1  # three shapes: restored in a window with three views
    other = fresh.others[0]
    qtbot.addWidget(other)
    qtbot.waitUntil(lambda: other.shapes.ready and other.pending_state is None, timeout=60000)
    assert other.shapes.source == 2 and other.shapes.members[2].picks[0] == 1234
    assert other.session.view == "similarity"
    assert all(abs(m.t_range[1] / times[30] - 1) < 1e-6 for m in other.shapes.members)
