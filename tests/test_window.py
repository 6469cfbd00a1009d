"""The window in a real Qt window on Xvfb with real VTK rendering (TESTING.md)."""

import json
import os

import numpy as np
import pytest

pytest.importorskip("pyvistaqt")
pytestmark = pytest.mark.skipif(not os.environ.get("DISPLAY"), reason="needs Xvfb (not found)")

from PyQt5.QtCore import QEvent, QPoint, QPointF, QSettings, Qt  # noqa: E402
from PyQt5.QtGui import QMouseEvent  # noqa: E402
from PyQt5.QtTest import QTest  # noqa: E402
from PyQt5.QtWidgets import QApplication, QMessageBox  # noqa: E402

from hks_viewer.app.window import MainWindow  # noqa: E402
from hks_viewer.core.cache import SpectrumCache  # noqa: E402
from hks_viewer.core.shapes import demo_mesh  # noqa: E402
from hks_viewer.model.session import SpectrumSettings  # noqa: E402


@pytest.fixture
def window(qtbot, tmp_path):
    QSettings.setDefaultFormat(QSettings.IniFormat)
    QSettings.setPath(QSettings.IniFormat, QSettings.UserScope, str(tmp_path / "settings"))
    w = MainWindow(SpectrumCache(tmp_path / "cache"), SpectrumSettings(k=60, n_times=50))
    qtbot.addWidget(w)
    w.show()
    qtbot.waitExposed(w)
    with qtbot.waitSignal(w.session.spectrum_changed, timeout=60000):
        w.open_mesh(demo_mesh())
    qtbot.wait(50)
    return w


def grab_colours(w):
    w._recolour_now()
    img = w.plotter.screenshot(return_img=True)[..., :3]
    return img.astype(int)


def front_vertex(w):
    """A vertex facing the camera near the middle of the view, and its display position."""
    cam = np.array(w.plotter.camera.position)
    v = w.session.mesh.vertices
    toward = cam - v
    toward /= np.linalg.norm(toward, axis=1, keepdims=True)
    normals = v - v.mean(axis=0)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    facing = np.flatnonzero((normals * toward).sum(axis=1) > 0.95)
    ren = w.plotter.renderer
    best = None
    for i in facing[:: max(1, len(facing) // 200)]:
        ren.SetWorldPoint(*v[i], 1.0)
        ren.WorldToDisplay()
        x, y, _ = ren.GetDisplayPoint()
        size = ren.GetSize()
        score = abs(x - size[0] / 2) + abs(y - size[1] / 2)
        if best is None or score < best[0]:
            best = (score, int(i), x, y)
    return best[1], best[2], best[3]


def qt_point(w, x, y):
    ratio = w.plotter.interactor.devicePixelRatio()
    height = w.plotter.interactor.height()
    return QPoint(round(x / ratio), round(height - y / ratio))


def test_click_picks_the_visible_vertex_and_drag_does_not(window, qtbot):
    w = window
    vertex, x, y = front_vertex(w)
    QTest.mouseClick(w.plotter.interactor, Qt.LeftButton, Qt.NoModifier, qt_point(w, x, y))
    qtbot.wait(50)
    picked = w.session.picks[0]
    mesh = w.session.mesh
    edge = mesh.mean_edge_length()
    assert np.linalg.norm(mesh.vertices[picked] - mesh.vertices[vertex]) < 1.5 * edge
    # the picked vertex is on the near side, not one hidden behind it
    cam = np.array(w.plotter.camera.position)
    assert np.linalg.norm(cam - mesh.vertices[picked]) < np.linalg.norm(cam - mesh.vertices.mean(0))
    # a drag (press, move 60 px with the button held, release) rotates the camera, picks nothing
    before_cam = np.array(w.plotter.camera.position)
    widget = w.plotter.interactor
    start = qt_point(w, x, y)
    QTest.mousePress(widget, Qt.LeftButton, Qt.NoModifier, start)
    for dx in range(10, 61, 10):
        move = QMouseEvent(QEvent.MouseMove, QPointF(start + QPoint(dx, 0)), Qt.NoButton,
                           Qt.LeftButton, Qt.NoModifier)
        QApplication.sendEvent(widget, move)
        qtbot.wait(5)
    QTest.mouseRelease(widget, Qt.LeftButton, Qt.NoModifier, start + QPoint(60, 0))
    qtbot.wait(50)
    assert w.session.picks[0] == picked
    assert np.linalg.norm(np.array(w.plotter.camera.position) - before_cam) > 1e-3


def test_slider_changes_colours_and_plot_region_and_back(window, qtbot):
    w = window
    w.session.set_view("similarity")
    before = grab_colours(w)
    region_before = w.region.getRegion()
    lo, _hi = w.range_slider.value()
    w.range_slider.setValue((lo, lo + 0.15 * (w.range_slider.maximum() - w.range_slider.minimum())))
    qtbot.wait(80)
    after = grab_colours(w)
    assert np.abs(after - before).sum(axis=2).astype(bool).mean() > 0.01
    region_after = w.region.getRegion()
    assert abs(region_after[1] - region_before[1]) > 0.05
    # and the other way: dragging the plot region moves the slider
    w.region.setRegion((region_before[0], region_before[1]))
    qtbot.wait(80)
    np.testing.assert_allclose(w.range_slider.value(), region_before, atol=1e-6)
    np.testing.assert_allclose(np.log10(w.session.t_range), region_before, atol=1e-6)


def test_three_pins_give_three_curves_in_marker_colours(window, qtbot):
    w = window
    w.session.pick(10)
    w.session.pick(2000, add=True)
    w.session.pick(5000, add=True)
    qtbot.wait(50)
    assert len(w.curves) == 3
    for i, c in enumerate(w.curves):
        assert c.opts["pen"].color().name() == w.session.pick_colour(i)
        np.testing.assert_allclose(c.yData, w.session.signatures.scaled[w.session.picks[i]]
                                   * w.session.signatures.area)
    shown = [a for a in w.scene._markers if a.visibility]
    assert len(shown) == 3
    for a, p in zip(shown, w.session.picks, strict=True):
        np.testing.assert_allclose(a.position, w.session.mesh.vertices[p])
    marker_colours = [tuple(a.prop.color.int_rgb) for a in shown]
    curve_colours = [c.opts["pen"].color().getRgb()[:3] for c in w.curves]
    assert marker_colours == curve_colours


def test_cancel_stops_a_long_computation(window, qtbot, tmp_path):
    from hks_viewer.core.mesh import clean_mesh
    from hks_viewer.core.shapes import icosphere

    w = window
    shown = w.session.mesh
    w.k_spin.setValue(600)
    big = clean_mesh(*icosphere(6), name="big")
    w.open_mesh(big)
    qtbot.waitUntil(lambda: w.progress.isVisible(), timeout=5000)
    qtbot.wait(1500)
    with qtbot.waitSignal(w.job.cancelled, timeout=20000):
        QTest.mouseClick(w.cancel_button, Qt.LeftButton)
    qtbot.waitUntil(lambda: w.job is None, timeout=10000)
    assert w.session.mesh is shown
    assert "cancelled" in w.status_label.text()
    assert not w.progress.isVisible()


def test_bad_file_gives_a_dialog_and_the_mesh_stays(window, qtbot, tmp_path, monkeypatch):
    w = window
    shown = w.session.mesh
    seen = []
    monkeypatch.setattr(QMessageBox, "warning", lambda *a, **k: seen.append(a[2]))
    bad = tmp_path / "bad.off"
    bad.write_text("OFF\n3 1 0\n0 0 0\n")
    with qtbot.assertNotEmitted(w.session.mesh_changed):
        w.open_mesh(str(bad))
        qtbot.waitUntil(lambda: w.job is None, timeout=20000)
    assert len(seen) == 1 and "bad.off" in seen[0] and "\n" not in seen[0]
    assert w.session.mesh is shown and w.session.ready


def test_state_json_round_trips(window, qtbot, tmp_path):
    w = window
    s = w.session
    s.pick(100)
    s.pick(4000, add=True)
    s.set_t_range(s.times[5], s.times[30])
    s.set_view("matches", threshold=0.07)
    w.plotter.camera.azimuth = 30
    state = w.state()
    path = tmp_path / "s.json"
    path.write_text(json.dumps(state))
    w2 = MainWindow(w.cache, SpectrumSettings(k=60, n_times=50))
    qtbot.addWidget(w2)
    w2.show()
    from hks_viewer.model.session import load_state

    with qtbot.waitSignal(w2.session.spectrum_changed, timeout=60000):
        w2.restore_state(load_state(path))
    qtbot.wait(50)
    again = w2.state()
    for key in ("picks", "view", "threshold", "settings"):
        assert again[key] == state[key], key
    np.testing.assert_allclose(again["t_range"], state["t_range"])
    np.testing.assert_allclose(again["camera"]["position"], state["camera"]["position"], rtol=1e-6)


def test_command_line_renders_a_view_headless(tmp_path):
    """`hks-viewer MESH --pick V --t-range T1 T2 --mode M --screenshot OUT.png` renders and exits."""
    import subprocess
    import sys

    from PIL import Image

    from hks_viewer.core.shapes import spiky_blob

    v, f = spiky_blob(6, 4)
    mesh = tmp_path / "blob.obj"
    mesh.write_text("".join(f"v {a} {b} {c}\n" for a, b, c in v)
                    + "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in f))
    shots = {}
    for mode in ("similarity", "matches", "features"):
        out = tmp_path / f"{mode}.png"
        r = subprocess.run([sys.executable, "-m", "hks_viewer", str(mesh), "--pick", "17", "--pick", "900",
                            "--t-range", "0.05", "0.5", "--mode", mode, "--k", "60", "--size", "640", "480",
                            "--screenshot", str(out), "--cache-dir", str(tmp_path / "c")],
                           capture_output=True, text=True, timeout=180)
        assert r.returncode == 0, r.stderr
        img = np.asarray(Image.open(out).convert("RGB"))
        assert img.shape == (480, 640, 3)
        assert len(np.unique(img.reshape(-1, 3), axis=0)) > 50  # a coloured surface, not a blank frame
        shots[mode] = img
    assert np.abs(shots["similarity"].astype(int) - shots["matches"]).sum() > 0
    r = subprocess.run([sys.executable, "-m", "hks_viewer", str(mesh), "--pick", "999999", "--screenshot",
                        str(tmp_path / "x.png"), "--cache-dir", str(tmp_path / "c")],
                       capture_output=True, text=True, timeout=180)
    assert r.returncode == 2 and "does not exist" in r.stderr and "Traceback" not in r.stderr


def test_exports_write_what_the_window_shows(window, qtbot, tmp_path):
    import csv

    w = window
    s = w.session
    s.pick(10)
    s.pick(300, add=True)
    s.set_view("similarity")
    w.export_curves(str(tmp_path / "c.csv"))
    with open(tmp_path / "c.csv") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["t", f"vertex_{s.file_id(10)}", f"vertex_{s.file_id(300)}"]
    assert len(rows) == 1 + len(s.times)
    np.testing.assert_allclose([float(r[1]) for r in rows[1:]], s.curves()[0][1], rtol=1e-6)
    w.export_curves(str(tmp_path / "c.png"))
    w.export_field(str(tmp_path / "f.npz"))
    d = np.load(tmp_path / "f.npz")
    np.testing.assert_allclose(d["values"], s.scalars(), rtol=1e-12)
    w.export_field(str(tmp_path / "f.csv"))
    w.export_field(str(tmp_path / "f.ply"))
    import trimesh

    ply = trimesh.load(tmp_path / "f.ply", process=False)
    assert len(ply.vertices) == s.mesh.n_vertices and len(ply.faces) == s.mesh.n_faces
    stored = ply.metadata["_ply_raw"]["vertex"]["data"]["similarity"]
    np.testing.assert_allclose(stored, s.scalars(), rtol=1e-6)
    w.save_screenshot(str(tmp_path / "s.png"), scale=2)
    from PIL import Image

    small = Image.open(tmp_path / "c.png")
    big = Image.open(tmp_path / "s.png")
    assert big.size[0] == 2 * w.plotter.window_size[0] and small.size[0] > 100


def test_hover_reports_vertex_and_value(window, qtbot):
    w = window
    vertex, x, y = front_vertex(w)
    QTest.mouseMove(w.plotter.interactor, qt_point(w, x, y))
    qtbot.waitUntil(lambda: "vertex #" in w.status_label.text(), timeout=3000)
    text = w.status_label.text()
    assert w.session.scalar_label() in text
    shown = int(text.split("#")[1].split()[0])
    mesh = w.session.mesh
    hovered = int(mesh.to_clean_ids(shown)[0])
    assert np.linalg.norm(mesh.vertices[hovered] - mesh.vertices[vertex]) < 1.5 * mesh.mean_edge_length()


def test_drop_a_file_opens_it(window, qtbot, tmp_path):
    from PyQt5.QtCore import QMimeData, QUrl
    from PyQt5.QtGui import QDropEvent

    from hks_viewer.core.shapes import icosphere

    v, f = icosphere(3)
    path = tmp_path / "ball.obj"
    path.write_text("".join(f"v {a} {b} {c}\n" for a, b, c in v)
                    + "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in f))
    mime = QMimeData()
    mime.setUrls([QUrl.fromLocalFile(str(path))])
    event = QDropEvent(QPointF(50, 50), Qt.CopyAction, mime, Qt.LeftButton, Qt.NoModifier)
    with qtbot.waitSignal(window.session.spectrum_changed, timeout=60000):
        window.dropEvent(event)
    assert window.session.mesh.name == "ball" and window.session.mesh_path == str(path)
    recent = QSettings("hks-viewer", "hks-viewer").value("recent", [])
    assert recent and recent[0] == str(path)
