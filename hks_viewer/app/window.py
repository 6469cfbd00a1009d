"""The main window: the 3-D scene, the control panel, the signature plot and the status bar.

It only assembles widgets and forwards user actions to the session; views redraw themselves from
the session's events. Spectral work runs in a :class:`SpectrumJob` thread.
"""

from __future__ import annotations

import contextlib
import csv
from pathlib import Path

import numpy as np
import pyqtgraph as pg
import vtk
from PyQt5.QtCore import QEvent, QSettings, Qt, QTimer
from PyQt5.QtGui import QKeySequence
from PyQt5.QtWidgets import (
    QAbstractSpinBox,
    QAction,
    QCheckBox,
    QComboBox,
    QDockWidget,
    QDoubleSpinBox,
    QFileDialog,
    QFormLayout,
    QGroupBox,
    QHBoxLayout,
    QInputDialog,
    QLabel,
    QMainWindow,
    QMessageBox,
    QProgressBar,
    QPushButton,
    QScrollArea,
    QSlider,
    QSpinBox,
    QVBoxLayout,
    QWidget,
)
from pyvistaqt import QtInteractor
from superqt import QDoubleRangeSlider

from hks_viewer.app.jobs import SpectrumJob
from hks_viewer.app.scene import apply_camera, build_scenes, camera_state, grid_shape
from hks_viewer.core.cache import SpectrumCache
from hks_viewer.core.export import write_ply
from hks_viewer.core.mesh import Mesh
from hks_viewer.core.shapes import DEMO_SETS, DEMO_SHAPES, demo_mesh, demo_set
from hks_viewer.core.topology import mesh_health
from hks_viewer.model.session import COLORMAPS, VIEW_HELP, VIEWS, SpectrumSettings
from hks_viewer.model.shapeset import MAX_SHAPES, SHAPE_COLOURS, ShapeSet
from hks_viewer.model.tour import TOUR, TOUR_SHAPE, apply_step

MESH_FILTER = "Meshes (*.obj *.ply *.off *.stl *.glb *.gltf *.xyz *.npz);;All files (*)"
SLIDER_STEPS = 1000
RENDER_INTERVAL_MS = 30


def _source(name: str | None) -> str | Mesh:
    """A session file's mesh entry: a path, ``demo:NAME``, or nothing (the default demo shape)."""
    if not name:
        return demo_mesh()
    if name.startswith("demo:"):
        return demo_mesh(name[5:])
    return name


class MainWindow(QMainWindow):
    """hks-viewer's window. ``cache=None`` uses the user cache; pass a SpectrumCache to override.

    ``n_views`` > 1 shows that many shapes side by side (Fig. 8): :meth:`open_set` fills them,
    ``self.shapes`` keeps them in step and ``self.session`` is the first of them (the one the
    controls read; the others mirror it).
    """

    def __init__(self, cache: SpectrumCache | None = None, settings: SpectrumSettings | None = None,
                 n_views: int = 1):
        super().__init__()
        self.setWindowTitle("hks-viewer")
        self.resize(1400 if n_views == 1 else 1700, 900)
        self.setAcceptDrops(True)
        self.cache = cache if cache is not None else SpectrumCache()
        self.shapes = ShapeSet.of(n_views, settings or SpectrumSettings())
        self.session = self.shapes.members[0]
        self.others: list[MainWindow] = []  # side-by-side windows opened from this one
        self.tour_step: int | None = None
        self.job: SpectrumJob | None = None
        self.pending_state: dict | None = None
        self.qsettings = QSettings("hks-viewer", "hks-viewer")
        self._syncing = False
        self._press_pos = None
        self._last_clim = (0.0, 1.0)

        self.plotter = QtInteractor(self, shape=grid_shape(n_views), border=n_views > 1)
        self.setCentralWidget(self.plotter.interactor)
        self.scenes = build_scenes(self.plotter, n_views)
        self.scene = self.scenes[0]
        if n_views > 1:
            self.plotter.link_views()
        self._build_controls()
        self._build_plot()
        self._build_features_panel()
        self._build_tour()
        self._build_status()
        self._build_menus()
        self._install_picking()

        self._render_timer = QTimer(self, singleShot=True, interval=RENDER_INTERVAL_MS)
        self._render_timer.timeout.connect(self._recolour_now)
        self._play_timer = QTimer(self, interval=60)
        self._play_timer.timeout.connect(self._advance_play)

        self._mds_timer = QTimer(self, singleShot=True, interval=150)
        self._mds_timer.timeout.connect(self._update_embedding)

        s = self.session
        s.spectrum_changed.connect(self._on_spectrum_changed)
        self.shapes.picks_changed.connect(self._on_picks_changed)
        s.t_range_changed.connect(self._on_t_range_changed)
        s.t_changed.connect(self._on_t_changed)
        s.view_changed.connect(self._on_view_changed)
        self._set_enabled(False)

    # =============================================================== building the window
    def _build_controls(self) -> None:
        panel = QWidget()
        layout = QVBoxLayout(panel)

        view_box = QGroupBox("View")
        form = QFormLayout(view_box)
        self.view_combo = QComboBox()
        self.view_combo.addItems(VIEWS)
        self.view_combo.currentTextChanged.connect(lambda v: self.session.set_view(v))
        form.addRow("show", self.view_combo)
        self.help_label = QLabel()
        self.help_label.setWordWrap(True)
        self.help_label.setStyleSheet("color: #444;")
        self.help_label.setMinimumHeight(64)
        form.addRow(self.help_label)
        self.scaled_check = QCheckBox("scaled by heat trace")
        self.scaled_check.toggled.connect(lambda on: self.session.set_view(self.session.view, scaled=on))
        self.log_check = QCheckBox("log colour scale")
        self.log_check.toggled.connect(lambda on: self.session.set_view(self.session.view, log_colour=on))
        form.addRow(self.scaled_check)
        form.addRow(self.log_check)
        self.threshold_spin = QDoubleSpinBox(decimals=3, minimum=0.001, maximum=5.0, singleStep=0.005)
        self.threshold_spin.setValue(self.session.threshold)
        self.threshold_spin.valueChanged.connect(
            lambda v: self.session.set_view(self.session.view, threshold=v))
        form.addRow("match threshold", self.threshold_spin)
        self.eigen_spin = QSpinBox(minimum=0, maximum=1)
        self.eigen_spin.setValue(1)
        self.eigen_spin.valueChanged.connect(
            lambda v: self.session.set_view(self.session.view, eigen_index=v))
        form.addRow("eigenfunction", self.eigen_spin)
        layout.addWidget(view_box)

        time_box = QGroupBox("Time (log scale)")
        tform = QFormLayout(time_box)
        self.t_slider = QSlider(Qt.Horizontal, minimum=0, maximum=SLIDER_STEPS)
        self.t_slider.valueChanged.connect(self._on_t_slider)
        self.t_spin = QDoubleSpinBox(decimals=5, minimum=1e-9, maximum=1e9)
        self.t_spin.editingFinished.connect(lambda: self.session.set_t(self.t_spin.value()))
        self.play_button = QPushButton("Play")
        self.play_button.setCheckable(True)
        self.play_button.toggled.connect(self._on_play)
        row = QHBoxLayout()
        row.addWidget(self.t_spin)
        row.addWidget(self.play_button)
        tform.addRow("t", self.t_slider)
        tform.addRow("", row)
        self.range_slider = QDoubleRangeSlider(Qt.Horizontal)
        self.range_slider.setRange(0.0, 1.0)
        self.range_slider.valueChanged.connect(self._on_range_slider)
        tform.addRow("[t1, t2]", self.range_slider)
        self.t1_spin = QDoubleSpinBox(decimals=5, minimum=1e-9, maximum=1e9)
        self.t2_spin = QDoubleSpinBox(decimals=5, minimum=1e-9, maximum=1e9)
        for spin in (self.t1_spin, self.t2_spin):
            spin.editingFinished.connect(
                lambda: self.session.set_t_range(self.t1_spin.value(), self.t2_spin.value()))
        row = QHBoxLayout()
        row.addWidget(self.t1_spin)
        row.addWidget(self.t2_spin)
        tform.addRow("", row)
        layout.addWidget(time_box)

        colour_box = QGroupBox("Colours")
        cform = QFormLayout(colour_box)
        self.cmap_combo = QComboBox()
        self.cmap_combo.addItems(COLORMAPS)
        self.cmap_combo.currentTextChanged.connect(self._on_colour_controls)
        cform.addRow("colormap", self.cmap_combo)
        self.range_mode = QComboBox()
        self.range_mode.addItems(["auto", "percentile", "fixed"])
        self.range_mode.currentTextChanged.connect(self._on_colour_controls)
        cform.addRow("range", self.range_mode)
        self.percentile_spin = QDoubleSpinBox(decimals=1, minimum=0.0, maximum=49.0, value=2.0)
        self.percentile_spin.valueChanged.connect(self._on_colour_controls)
        cform.addRow("clip %", self.percentile_spin)
        self.lo_spin = QDoubleSpinBox(decimals=6, minimum=-1e12, maximum=1e12)
        self.hi_spin = QDoubleSpinBox(decimals=6, minimum=-1e12, maximum=1e12)
        for spin in (self.lo_spin, self.hi_spin):
            spin.editingFinished.connect(self._on_fixed_range)
        row = QHBoxLayout()
        row.addWidget(self.lo_spin)
        row.addWidget(self.hi_spin)
        cform.addRow("fixed", row)
        reset = QPushButton("Reset colours")
        reset.clicked.connect(self._reset_colours)
        cform.addRow(reset)
        layout.addWidget(colour_box)

        pick_box = QGroupBox("Picks")
        pform = QFormLayout(pick_box)
        self.picks_label = QLabel("click a vertex; shift-click pins more")
        self.picks_label.setWordWrap(True)
        pform.addRow(self.picks_label)
        self.goto_spin = QSpinBox(minimum=0, maximum=0)
        go = QPushButton("Go")
        go.clicked.connect(self._goto_vertex)
        clear = QPushButton("Clear pins")
        clear.clicked.connect(lambda: self.session.clear_picks())
        row = QHBoxLayout()
        row.addWidget(self.goto_spin)
        row.addWidget(go)
        row.addWidget(clear)
        pform.addRow("vertex #", row)
        layout.addWidget(pick_box)

        spec_box = QGroupBox("Spectrum")
        sform = QFormLayout(spec_box)
        st = self.session.settings
        self.op_combo = QComboBox()
        self.op_combo.addItems(["cotan", "mesh", "robust"])
        self.op_combo.setCurrentText(st.laplacian)
        self.k_spin = QSpinBox(minimum=10, maximum=2000, value=st.k, singleStep=50)
        self.times_spin = QSpinBox(minimum=10, maximum=1000, value=st.n_times)
        self.bc_combo = QComboBox()
        self.bc_combo.addItems(["neumann", "dirichlet"])
        self.bc_combo.setCurrentText(st.boundary)
        sform.addRow("Laplacian", self.op_combo)
        sform.addRow("eigenpairs k", self.k_spin)
        sform.addRow("times", self.times_spin)
        sform.addRow("boundary", self.bc_combo)
        self.recompute_button = QPushButton("Recompute")
        self.recompute_button.clicked.connect(self.recompute)
        health = QPushButton("Health report…")
        health.clicked.connect(self.show_health)
        row = QHBoxLayout()
        row.addWidget(self.recompute_button)
        row.addWidget(health)
        sform.addRow(row)
        self.spectrum_label = QLabel("")
        self.spectrum_label.setWordWrap(True)
        sform.addRow(self.spectrum_label)
        layout.addWidget(spec_box)
        layout.addStretch(1)

        for spin in panel.findChildren(QAbstractSpinBox):  # their size hints follow huge ranges
            spin.setMinimumWidth(70)
            spin.setMaximumWidth(160)
        scroll = QScrollArea()
        scroll.setWidget(panel)
        scroll.setWidgetResizable(True)
        scroll.setMinimumWidth(420)
        scroll.setHorizontalScrollBarPolicy(Qt.ScrollBarAlwaysOff)
        dock = QDockWidget("Controls", self)
        dock.setObjectName("controls")
        dock.setWidget(scroll)
        dock.setFeatures(QDockWidget.DockWidgetMovable | QDockWidget.DockWidgetFloatable)
        self.addDockWidget(Qt.RightDockWidgetArea, dock)
        self.controls_dock = dock

    def _build_plot(self) -> None:
        pg.setConfigOptions(antialias=True, background="w", foreground="k")
        self.plot = pg.PlotWidget()
        self.plot.setLabel("bottom", "log10 t")
        self.plot.setLabel("left", "scaled HKS · area")
        self.plot.showGrid(x=True, y=True, alpha=0.3)
        self.legend = self.plot.addLegend(offset=(-10, 10))
        self.region = pg.LinearRegionItem(brush=pg.mkBrush(120, 120, 255, 40))
        self.region.setZValue(-10)
        self.region.sigRegionChanged.connect(self._on_region_dragged)
        self.plot.addItem(self.region)
        self.t_line = pg.InfiniteLine(angle=90, pen=pg.mkPen("#888", style=Qt.DashLine))
        self.plot.addItem(self.t_line)
        self.curves: list = []
        self.plot.setMinimumHeight(200)
        dock = QDockWidget("Signatures", self)
        dock.setObjectName("signatures")
        dock.setWidget(self.plot)
        dock.setFeatures(QDockWidget.DockWidgetMovable | QDockWidget.DockWidgetFloatable)
        self.addDockWidget(Qt.BottomDockWidgetArea, dock)
        self.plot_dock = dock

    def _build_features_panel(self) -> None:
        """Figs. 9–10: the features of every shape embedded by classical MDS of d[t1,t2]."""
        self.mds_plot = pg.PlotWidget()
        self.mds_plot.setLabel("bottom", "MDS 1")
        self.mds_plot.setLabel("left", "MDS 2")
        self.mds_plot.showGrid(x=True, y=True, alpha=0.2)
        self.mds_plot.setMinimumWidth(260)
        self.mds_plot.setAspectLocked(True)  # distances read alike along both axes
        self.mds_dots = pg.ScatterPlotItem(size=11, hoverable=True)
        self.mds_dots.sigClicked.connect(self._on_mds_clicked)
        self.mds_plot.addItem(self.mds_dots)
        self.mds_title = QLabel("feature points by signature (classical MDS); click a dot")
        self.mds_title.setWordWrap(True)
        box = QWidget()
        lay = QVBoxLayout(box)
        lay.setContentsMargins(2, 2, 2, 2)
        lay.addWidget(self.mds_title)
        lay.addWidget(self.mds_plot)
        dock = QDockWidget("Features (MDS)", self)
        dock.setObjectName("features")
        dock.setWidget(box)
        dock.setFeatures(QDockWidget.DockWidgetMovable | QDockWidget.DockWidgetFloatable
                         | QDockWidget.DockWidgetClosable)
        self.addDockWidget(Qt.BottomDockWidgetArea, dock)
        self.splitDockWidget(self.plot_dock, dock, Qt.Horizontal)
        self.features_dock = dock
        self.embedding = None

    def _update_embedding(self) -> None:
        if not self.shapes.ready or not self.features_dock.isVisible():
            return
        s = self.session
        t = s.t if s.view == "features" else None
        emb = self.shapes.feature_embedding(t)
        self.embedding = emb
        spots = [{"pos": tuple(p), "data": (int(i), int(v)), "brush": pg.mkBrush(SHAPE_COLOURS[i]),
                  "pen": pg.mkPen("k", width=0.5)} for p, i, v in zip(emb.points, emb.shape, emb.vertex,
                                                                      strict=True)]
        self.mds_dots.setData(spots)
        per = np.bincount(emb.shape, minlength=len(self.shapes))
        names = ", ".join(f"<span style='color:{SHAPE_COLOURS[i]}'>{m.mesh.name}</span> {per[i]}"
                          for i, m in enumerate(self.shapes.members))
        spread = float(np.ptp(emb.points, axis=0).max()) if len(emb.points) else 0.0
        self.mds_title.setText(f"features at t = {emb.t:.3g}, embedded by d[{emb.t_range[0]:.3g}, "
                               f"{emb.t_range[1]:.3g}]: {names}; widest spread {spread:.3g} d·area "
                               f"(match threshold {self.session.threshold:g})")

    def _on_mds_clicked(self, _item, points, *_args) -> None:
        if not points:
            return
        shape, vertex = points[0].data()
        self.shapes.pick(shape, vertex)

    def _build_tour(self) -> None:
        box = QWidget()
        lay = QVBoxLayout(box)
        self.tour_title = QLabel()
        self.tour_title.setStyleSheet("font-weight: bold;")
        self.tour_text = QLabel()
        self.tour_text.setWordWrap(True)
        row = QHBoxLayout()
        self.tour_back = QPushButton("◀ Back")
        self.tour_next = QPushButton("Next ▶")
        self.tour_back.clicked.connect(lambda: self.show_tour_step(self.tour_step - 1))
        self.tour_next.clicked.connect(lambda: self.show_tour_step(self.tour_step + 1))
        row.addWidget(self.tour_back)
        row.addWidget(self.tour_next)
        lay.addWidget(self.tour_title)
        lay.addWidget(self.tour_text)
        lay.addLayout(row)
        dock = QDockWidget("Guided tour", self)
        dock.setObjectName("tour")
        dock.setWidget(box)
        self.addDockWidget(Qt.RightDockWidgetArea, dock)
        dock.hide()
        self.tour_dock = dock

    def start_tour(self) -> None:
        """The paper's storyline on the Fig. 5 bar, one step at a time (Help ▸ Guided tour)."""
        if len(self.shapes) > 1:
            QMessageBox.information(self, "hks-viewer", "The tour runs in a window with one view: "
                                    "start it from the main window.")
            return
        self.tour_dock.show()
        if self.session.ready and self.session.mesh.name == TOUR_SHAPE:
            self.show_tour_step(0)
            return

        def begin() -> None:
            self.session.spectrum_changed.disconnect(begin)
            self.show_tour_step(0)

        self.session.spectrum_changed.connect(begin)
        self.open_mesh(demo_mesh(TOUR_SHAPE))

    def show_tour_step(self, i: int) -> None:
        i = int(np.clip(i, 0, len(TOUR) - 1))
        self.tour_step = i
        step = TOUR[i]
        self.tour_title.setText(f"{i + 1}/{len(TOUR)}  {step.title}")
        self.tour_text.setText(step.text)
        self.tour_back.setEnabled(i > 0)
        self.tour_next.setEnabled(i < len(TOUR) - 1)
        if self.session.ready and self.session.mesh.name == TOUR_SHAPE:
            apply_step(self.session, step)

    def _build_status(self) -> None:
        self.status_label = QLabel("")
        self.progress = QProgressBar(maximum=1000)
        self.progress.setFixedWidth(220)
        self.progress.hide()
        self.cancel_button = QPushButton("Cancel")
        self.cancel_button.hide()
        self.cancel_button.clicked.connect(self.cancel_job)
        bar = self.statusBar()
        bar.addWidget(self.status_label, 1)
        bar.addPermanentWidget(self.progress)
        bar.addPermanentWidget(self.cancel_button)

    def _build_menus(self) -> None:
        m = self.menuBar().addMenu("&File")
        self._action(m, "&Open…", self.open_dialog, QKeySequence.Open)
        self.recent_menu = m.addMenu("Open &Recent")
        self._action(m, "Open side &by side…", self.open_side_by_side_dialog, "Ctrl+Shift+O")
        demos = m.addMenu("&Demo shapes")
        for name in DEMO_SHAPES:
            self._action(demos, name, lambda _=False, n=name: self.open_mesh(demo_mesh(n)))
        demos.addSeparator()
        for name, members in DEMO_SETS.items():
            self._action(demos, f"{name} ({len(members)} poses side by side)",
                         lambda _=False, n=name: self.open_side_by_side(demo_set(n)))
        m.addSeparator()
        self._action(m, "Save &screenshot…", self.screenshot_dialog, "Ctrl+S")
        self._action(m, "Export &curves…", self.export_curves_dialog)
        self._action(m, "Export &field…", self.export_field_dialog)
        self._action(m, "Save s&ession…", self.save_session_dialog)
        self._action(m, "&Load session…", self.load_session_dialog)
        m.addSeparator()
        self._action(m, "&Quit", self.close, QKeySequence.Quit)
        v = self.menuBar().addMenu("&View")
        self._action(v, "Mesh &health report…", self.show_health)
        self._action(v, "&Reset camera", self.reset_cameras)
        self.link_action = None
        if len(self.shapes) > 1:
            self.link_action = self._action(v, "&Link cameras", self._on_link_cameras)
            self.link_action.setCheckable(True)
            self.link_action.setChecked(True)
        v.addAction(self.features_dock.toggleViewAction())
        h = self.menuBar().addMenu("&Help")
        self._action(h, "About this &view", lambda: QMessageBox.information(
            self, self.session.view, VIEW_HELP[self.session.view]), "F1")
        self._action(h, "Guided &tour", self.start_tour)
        self._action(h, "&About hks-viewer", lambda: QMessageBox.about(
            self, "hks-viewer", "Heat Kernel Signature explorer (Sun, Ovsjanikov & Guibas, SGP 2009)."))
        self._refresh_recent()

    def _action(self, menu, text, slot, shortcut=None) -> QAction:
        a = QAction(text, self)
        a.triggered.connect(slot)
        if shortcut:
            a.setShortcut(QKeySequence(shortcut))
        menu.addAction(a)
        return a

    def reset_cameras(self) -> None:
        for scene in self.scenes:
            scene.renderer.reset_camera()
        self.plotter.render()

    def _on_link_cameras(self, on: bool) -> None:
        if on:
            self.plotter.link_views()
        else:
            cam = camera_state(self.scenes[0].renderer)
            self.plotter.unlink_views()  # each view gets its own camera, starting where it was
            for scene in self.scenes:
                apply_camera(scene.renderer, cam)
        self.plotter.render()

    # ================================================================ opening and computing
    def open_mesh(self, source: str | Mesh) -> None:
        """Load (path) and compute the spectrum in the background; the open mesh stays until then.

        A window with several views takes one mesh per view: use :meth:`open_set`.
        """
        if len(self.shapes) > 1:
            self.open_side_by_side([source])
            return
        self.open_set([source])

    def open_set(self, sources: list[str | Mesh]) -> None:
        """Load and compute one mesh per view (in the background, the open meshes stay until then)."""
        if len(sources) != len(self.shapes):
            raise ValueError(f"this window shows {len(self.shapes)} shapes, got {len(sources)}")
        if self.job is not None:
            self.cancel_job()
            self.job.wait(5000)
        self._apply_spectrum_controls()
        source = sources[0]
        self.job = SpectrumJob(sources, SpectrumSettings(**vars(self.session.settings)), self.cache, self)
        self.job.progress.connect(self._on_job_progress)
        self.job.succeeded.connect(self._on_job_done)
        self.job.failed.connect(self._on_job_failed)
        self.job.cancelled.connect(self._on_job_cancelled)
        self.job.finished.connect(self._on_job_finished)
        name = source.name if isinstance(source, Mesh) else Path(source).name
        if len(sources) > 1:
            name += f" and {len(sources) - 1} more"
        self.status_label.setText(f"computing the spectrum of {name}…")
        self.progress.setValue(0)
        self.progress.show()
        self.cancel_button.show()
        self.job.start()

    def open_side_by_side(self, sources: list[str | Mesh]) -> MainWindow | None:
        """A new window with one view per source (this one stays as it is)."""
        if not 1 <= len(sources) <= MAX_SHAPES:
            QMessageBox.warning(self, "hks-viewer", f"side by side takes 1 to {MAX_SHAPES} meshes")
            return None
        self._apply_spectrum_controls()
        w = MainWindow(self.cache, SpectrumSettings(**vars(self.session.settings)), n_views=len(sources))
        self.others.append(w)
        w.show()
        w.open_set(list(sources))
        return w

    def open_side_by_side_dialog(self) -> None:
        folder = self.qsettings.value("last_dir", str(Path.home()))
        paths, _ = QFileDialog.getOpenFileNames(self, "Open meshes side by side", folder, MESH_FILTER)
        if paths:
            self.open_side_by_side(paths)

    def recompute(self) -> None:
        if all(m.mesh is not None for m in self.shapes.members):
            self.open_set([m.mesh_path or m.mesh for m in self.shapes.members])

    def cancel_job(self) -> None:
        if self.job is not None:
            self.job.cancel()

    def _apply_spectrum_controls(self) -> None:
        st = self.session.settings
        st.laplacian, st.k = self.op_combo.currentText(), self.k_spin.value()
        st.n_times, st.boundary = self.times_spin.value(), self.bc_combo.currentText()

    def _on_job_progress(self, stage: str, fraction: float) -> None:
        self.progress.setFormat(f"{stage} %p%")
        self.progress.setValue(int(1000 * fraction))

    def _on_job_done(self, meshes, spectra, paths) -> None:
        for member, scene, mesh, path in zip(self.shapes.members, self.scenes, meshes, paths,
                                             strict=True):
            if mesh is not member.mesh:
                member.set_mesh(mesh, path)
                scene.set_mesh(mesh)
                if path:
                    self._remember(path)
        self.shapes.set_spectra(spectra)
        if len(self.shapes) > 1:
            self._on_spectrum_changed()  # the first member announced itself before the others
            if self._cameras_linked():
                self.plotter.link_views()
        spectrum, mesh = spectra[0], meshes[0]
        hits = sum(s.cache_hit for s in spectra)
        secs = sum(sum(s.timings.values()) for s in spectra)
        hit = "cache hit" if hits == len(spectra) else f"computed in {secs:.1f} s"
        names = mesh.name if len(meshes) == 1 else f"{len(meshes)} shapes"
        self.status_label.setText(f"{names}: {mesh.n_vertices} vertices, k={spectrum.k}, {hit}")
        if self.shapes.warning:
            self.status_label.setText(f"{names}: {self.shapes.warning}")
            QMessageBox.warning(self, "hks-viewer", self.shapes.warning)
        if self.pending_state is not None:
            state, self.pending_state = self.pending_state, None
            self.apply_state(state)

    def _on_job_failed(self, message: str) -> None:
        self.status_label.setText(f"failed: {message}")
        QMessageBox.warning(self, "hks-viewer", message)

    def _on_job_cancelled(self) -> None:
        self.status_label.setText("computation cancelled; the open mesh is unchanged")

    def _on_job_finished(self) -> None:
        self.progress.hide()
        self.cancel_button.hide()
        self.job = None

    # ================================================================== session → views
    def _cameras_linked(self) -> bool:
        return self.link_action is not None and self.link_action.isChecked()

    def _on_spectrum_changed(self) -> None:
        s = self.session
        if not self.shapes.ready:
            return
        self._set_enabled(True)
        self._syncing = True
        self.eigen_spin.setMaximum(s.spectrum.k - 1)
        self.goto_spin.setMaximum(s.mesh.n_file_vertices - 1)
        self._syncing = False
        lam = s.spectrum
        self.spectrum_label.setText(
            f"{lam.laplacian}, {lam.boundary}: k={lam.k}, λ₂={lam.first_nonzero:.4g}, "
            f"λ_k={lam.evals[-1]:.4g}" + (f"\n{'; '.join(lam.warnings)}" if lam.warnings else ""))
        self.plot.setXRange(np.log10(s.times[0]), np.log10(s.times[-1]), padding=0.02)
        self._sync_time_controls()
        self._redraw_curves()
        self._update_picks_label()
        self._update_help()
        self._recolour_now()
        self._mds_timer.start()  # after the first frame, not before it

    def _on_picks_changed(self) -> None:
        self._redraw_curves()
        self._update_picks_label()
        self._schedule_recolour()

    def _on_t_range_changed(self) -> None:
        self._sync_time_controls()
        self._schedule_recolour()
        self._mds_timer.start()

    def _on_t_changed(self) -> None:
        self._sync_time_controls()
        self._schedule_recolour()

    def _on_view_changed(self) -> None:
        self._syncing = True
        s = self.session
        self.view_combo.setCurrentText(s.view)
        self.scaled_check.setChecked(s.scaled)
        self.log_check.setChecked(s.log_colour)
        self.threshold_spin.setValue(s.threshold)
        self.eigen_spin.setValue(s.eigen_index)
        self._syncing = False
        self._update_help()
        self._schedule_recolour()
        if s.view == "features":
            self._mds_timer.start()

    def _update_help(self) -> None:
        s = self.session
        self.help_label.setText(VIEW_HELP[s.view])
        self.scaled_check.setEnabled(s.view == "hks")
        self.log_check.setEnabled(s.log_allowed())
        self.threshold_spin.setEnabled(s.view == "matches")
        self.eigen_spin.setEnabled(s.view == "eigen")

    def _schedule_recolour(self) -> None:
        if not self._render_timer.isActive():
            self._render_timer.start()

    def _recolour_now(self) -> None:
        if not self.shapes.ready:
            return
        for scene, member in zip(self.scenes[1:], self.shapes.members[1:], strict=True):
            scene.update(member)
        self._last_clim = self.scene.update(self.session)
        if self.session.colour.mode != "fixed":
            self._syncing = True
            self.lo_spin.setValue(self._last_clim[0])
            self.hi_spin.setValue(self._last_clim[1])
            self._syncing = False
        self.plotter.render()

    def _redraw_curves(self) -> None:
        s = self.session
        for c in self.curves:
            self.plot.removeItem(c)
        self.legend.clear()
        self.curves = []
        if not s.ready:
            return
        x = np.log10(s.times)
        for label, colour, y in self.shapes.curves():
            self.curves.append(self.plot.plot(x, y, pen=pg.mkPen(colour, width=2), name=label))

    def _update_picks_label(self) -> None:
        parts = [f"<span style='color:{colour}'>■</span> {label}"
                 for label, colour, _ in self.shapes.curves()]
        self.picks_label.setText(("  " if len(self.shapes) == 1 else "<br>").join(parts))

    def _sync_time_controls(self) -> None:
        """Slider, spin boxes, plot region and t line from the session (no feedback loops)."""
        s = self.session
        if not s.ready:
            return
        self._syncing = True
        lo, hi = np.log10(s.times[0]), np.log10(s.times[-1])
        self.range_slider.setRange(lo, hi)
        self.range_slider.setValue((np.log10(s.t_range[0]), np.log10(s.t_range[1])))
        self.t_slider.setValue(round((np.log10(s.t) - lo) / (hi - lo) * SLIDER_STEPS))
        for spin, value in ((self.t1_spin, s.t_range[0]), (self.t2_spin, s.t_range[1]),
                            (self.t_spin, s.t)):
            spin.setValue(value)
        self.region.setRegion((np.log10(s.t_range[0]), np.log10(s.t_range[1])))
        self.t_line.setValue(np.log10(s.t))
        self._syncing = False

    # ================================================================== controls → session
    def _on_t_slider(self, value: int) -> None:
        if self._syncing or not self.session.ready:
            return
        lo, hi = np.log10(self.session.times[[0, -1]])
        self.session.set_t(10 ** (lo + value / SLIDER_STEPS * (hi - lo)))

    def _on_range_slider(self, values) -> None:
        if self._syncing or not self.session.ready:
            return
        self.session.set_t_range(10 ** values[0], 10 ** values[1])

    def _on_region_dragged(self) -> None:
        if self._syncing or not self.session.ready:
            return
        a, b = self.region.getRegion()
        self.session.set_t_range(10**a, 10**b)

    def _on_colour_controls(self, *_args) -> None:
        if self._syncing:
            return
        c = self.session.colour
        c.cmap, c.mode = self.cmap_combo.currentText(), self.range_mode.currentText()
        c.percentile = self.percentile_spin.value()
        if c.mode == "fixed":
            c.fixed = self._last_clim
        self._schedule_recolour()

    def _on_fixed_range(self) -> None:
        if self._syncing:
            return
        self.range_mode.setCurrentText("fixed")
        self.session.colour.mode = "fixed"
        self.session.colour.fixed = (self.lo_spin.value(), self.hi_spin.value())
        self._schedule_recolour()

    def _reset_colours(self) -> None:
        self.range_mode.setCurrentText("auto")
        self.cmap_combo.setCurrentText("viridis")
        self.session.colour.mode, self.session.colour.cmap = "auto", "viridis"
        self._schedule_recolour()

    def _on_play(self, on: bool) -> None:
        if on and self.session.view not in ("heat", "hks"):
            self.session.set_view("heat")
        self.play_button.setText("Pause" if on else "Play")
        (self._play_timer.start if on else self._play_timer.stop)()

    def _advance_play(self) -> None:
        v = self.t_slider.value() + 8
        self.t_slider.setValue(0 if v > SLIDER_STEPS else v)

    def _goto_vertex(self) -> None:
        src = self.shapes.source
        try:
            (v,) = self.shapes.members[src].mesh.to_clean_ids(self.goto_spin.value())
        except Exception as exc:
            self.status_label.setText(str(exc))
            return
        self.shapes.pick(src, int(v))

    def _set_enabled(self, on: bool) -> None:
        for w in (self.view_combo, self.t_slider, self.range_slider, self.play_button):
            w.setEnabled(on)

    # ============================================================================ picking
    def _install_picking(self) -> None:
        """Pick on release of a left click that did not move (a drag still rotates).

        Mouse events are watched with a Qt event filter on the render widget: VTK's own release
        observers are not reliably reached once the interactor style handles the event.
        """
        self.picker = vtk.vtkCellPicker()
        self.picker.SetTolerance(1e-6)
        self.picker.PickFromListOn()
        self._locator_for = None
        self.plotter.interactor.setMouseTracking(True)
        self.plotter.interactor.installEventFilter(self)
        self._hover_timer = QTimer(self, singleShot=True, interval=40)
        self._hover_timer.timeout.connect(self._hover_now)
        self._hover_pos = None

    def _display_pos(self, event) -> tuple[int, int]:
        """Qt widget coordinates → VTK display pixels (origin bottom left, device pixels)."""
        widget = self.plotter.interactor
        ratio = widget.devicePixelRatio()
        return round(event.x() * ratio), round((widget.height() - event.y() - 1) * ratio)

    def eventFilter(self, obj, event) -> bool:
        if obj is self.plotter.interactor:
            kind = event.type()
            if kind == QEvent.MouseButtonPress and event.button() == Qt.LeftButton:
                self._press_pos = self._display_pos(event)
            elif kind == QEvent.MouseButtonRelease and event.button() == Qt.LeftButton:
                self._on_release(self._display_pos(event),
                                 bool(event.modifiers() & Qt.ShiftModifier))
            elif kind == QEvent.MouseMove:
                self._hover_pos = self._display_pos(event)
                if self._press_pos is None and not self._hover_timer.isActive():
                    self._hover_timer.start()
        return super().eventFilter(obj, event)

    def view_at(self, x: int, y: int) -> int | None:
        """Which of the side-by-side views holds display position (x, y)."""
        width, height = self.plotter.ren_win.GetSize()
        for i, scene in enumerate(self.scenes):
            x0, y0, x1, y1 = scene.renderer.GetViewport()
            if x0 * width <= x < x1 * width and y0 * height <= y < y1 * height:
                return i
        return None

    def pick_at(self, x: int, y: int) -> int | None:
        """The visible vertex under display position (x, y) (VTK pixels, origin bottom left) in
        whichever view is there; :meth:`view_at` says which."""
        i = self.view_at(x, y)
        if i is None:
            return None
        scene, mesh = self.scenes[i], self.shapes.members[i].mesh
        actor = scene.actor
        if actor is None or mesh is None:
            return None
        self.picker.InitializePickList()
        self.picker.AddPickList(actor)
        if self._locator_for is not actor:
            self.picker.RemoveAllLocators()
            locator = vtk.vtkStaticCellLocator()
            locator.SetDataSet(scene.poly)
            locator.BuildLocator()
            self.picker.AddLocator(locator)
            self._locator_for = actor
        if not self.picker.Pick(x, y, 0, scene.renderer):
            return None
        cell = self.picker.GetCellId()
        if cell < 0:
            return None
        if mesh.is_point_cloud:
            return int(self.picker.GetPointId())
        corners = mesh.faces[cell]
        pos = np.array(self.picker.GetPickPosition())
        return int(corners[np.argmin(np.linalg.norm(mesh.vertices[corners] - pos, axis=1))])

    def _on_release(self, pos: tuple[int, int], shift: bool) -> None:
        start, self._press_pos = self._press_pos, None
        if start is None or abs(pos[0] - start[0]) + abs(pos[1] - start[1]) > 3:
            return  # a drag rotates; it does not pick
        v = self.pick_at(*pos)
        if v is not None and self.shapes.ready:
            self.shapes.pick(self.view_at(*pos), v, add=shift)

    def _hover_now(self) -> None:
        if self._hover_pos is None or not self.shapes.ready:
            return
        v = self.pick_at(*self._hover_pos)
        if v is None:
            return
        i = self.view_at(*self._hover_pos)
        s = self.shapes.members[i]
        p = s.mesh.vertices[v]
        value = self.scenes[i].poly.point_data["values"][v]
        self.status_label.setText(f"vertex #{s.file_id(v)}  ({p[0]:.4g}, {p[1]:.4g}, {p[2]:.4g})  "
                                  f"{s.scalar_label()} = {value:.5g}")

    # ====================================================================== files, state
    def open_dialog(self) -> None:
        folder = self.qsettings.value("last_dir", str(Path.home()))
        path, _ = QFileDialog.getOpenFileName(self, "Open mesh", folder, MESH_FILTER)
        if path:
            self.qsettings.setValue("last_dir", str(Path(path).parent))
            self.open_mesh(path)

    def _remember(self, path: str) -> None:
        recent = [p for p in (self.qsettings.value("recent", []) or []) if p != path]
        self.qsettings.setValue("recent", [path, *recent][:10])
        self.qsettings.setValue("last_dir", str(Path(path).parent))
        self._refresh_recent()

    def _refresh_recent(self) -> None:
        self.recent_menu.clear()
        for p in self.qsettings.value("recent", []) or []:
            self._action(self.recent_menu, p, lambda _=False, q=p: self.open_mesh(q))

    def dragEnterEvent(self, event) -> None:
        if event.mimeData().hasUrls():
            event.acceptProposedAction()

    def dropEvent(self, event) -> None:
        urls = [u.toLocalFile() for u in event.mimeData().urls() if u.isLocalFile()]
        if len(urls) == 1:
            self.open_mesh(urls[0])
        elif urls:  # several files dropped at once: side by side
            self.open_side_by_side(urls[:MAX_SHAPES])

    def show_health(self) -> None:
        if self.session.mesh is None:
            return
        lines = mesh_health(self.session.mesh).lines()
        box = QMessageBox(self)
        box.setWindowTitle(f"Health of {self.session.mesh.name}")
        box.setText("<pre>" + "\n".join(lines) + "</pre>")
        box.show()

    def _ask_save(self, title: str, filt: str) -> str | None:
        folder = self.qsettings.value("last_dir", str(Path.home()))
        path, _ = QFileDialog.getSaveFileName(self, title, folder, filt)
        return path or None

    def _save_with(self, write, title: str, filt: str) -> None:
        """Ask for a file name, then write; a failed write is a dialog, not a traceback."""
        path = self._ask_save(title, filt)
        if not path:
            return
        try:
            write(path)
        except OSError as exc:
            QMessageBox.warning(self, "hks-viewer", f"could not write {path}: {exc.strerror or exc}")

    def screenshot_dialog(self) -> None:
        path = self._ask_save("Save screenshot", "PNG (*.png)")
        if not path:
            return
        scale, ok = QInputDialog.getInt(self, "Screenshot", "resolution scale (× window size)", 2, 1, 6)
        if ok:
            self.save_screenshot(path, scale=scale)

    def save_screenshot(self, path: str, scale: int = 1) -> None:
        self.plotter.screenshot(path, scale=scale)

    def export_curves_dialog(self) -> None:
        self._save_with(self.export_curves, "Export curves", "CSV (*.csv);;PNG (*.png)")

    def export_curves(self, path: str) -> None:
        s = self.session
        if path.lower().endswith(".png"):
            from pyqtgraph.exporters import ImageExporter

            ImageExporter(self.plot.plotItem).export(path)
            return
        with open(path, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["t", *[f"vertex_{s.file_id(v)}" for v, _ in s.curves()]])
            for j, t in enumerate(s.times):
                w.writerow([f"{t:.8g}", *[f"{y[j]:.8g}" for _, y in s.curves()]])

    def export_field_dialog(self) -> None:
        self._save_with(self.export_field, "Export field",
                        "NPZ (*.npz);;CSV (*.csv);;PLY with scalars (*.ply)")

    def export_field(self, path: str) -> None:
        """The current per-vertex field in the file's numbering (NPZ, CSV) or on the mesh (PLY)."""
        s = self.session
        values = s.scalars()
        if path.lower().endswith(".ply"):
            write_ply(path, s.mesh.vertices, s.mesh.faces, {s.view: values})
            return
        rows = s.mesh.to_file_rows(values)
        valid = s.mesh.file_to_clean >= 0
        if path.lower().endswith(".csv"):
            with open(path, "w", newline="") as fh:
                w = csv.writer(fh)
                w.writerow(["vertex", s.view])
                for i in np.flatnonzero(valid):
                    w.writerow([int(i), f"{rows[i]:.8g}"])
        else:
            np.savez(path, values=rows, valid=valid, view=np.array(s.view))

    def state(self) -> dict:
        return self.shapes.to_state(camera_state(self.scenes[0].renderer))

    def save_session_dialog(self) -> None:
        from hks_viewer.model.session import save_state

        self._save_with(lambda path: save_state(path, self.state()), "Save session", "Session (*.json)")

    def load_session_dialog(self) -> None:
        path, _ = QFileDialog.getOpenFileName(self, "Load session", "", "Session (*.json)")
        if path:
            self.load_session(path)

    def load_session(self, path: str) -> None:
        from hks_viewer.core.errors import HKSError
        from hks_viewer.model.session import load_state

        try:
            state = load_state(path)
        except HKSError as exc:
            QMessageBox.warning(self, "hks-viewer", str(exc))
            return
        self.restore_state(state)

    def restore_state(self, state: dict) -> None:
        """Open the state's mesh with its settings, then apply picks, t-range, view and camera."""
        st = state.get("settings", {})
        self.op_combo.setCurrentText(st.get("laplacian", "cotan"))
        self.k_spin.setValue(int(st.get("k", 100)))
        self.times_spin.setValue(int(st.get("n_times", 100)))
        self.bc_combo.setCurrentText(st.get("boundary", "neumann"))
        try:
            sources = [_source(name) for name in state.get("shapes") or [state.get("mesh")]]
        except ValueError as exc:
            QMessageBox.warning(self, "hks-viewer", f"could not restore the session: {exc}")
            return
        if len(sources) != len(self.shapes):  # another number of views: a window of its own
            w = self.open_side_by_side(sources)
            if w is not None:
                w.pending_state = state  # applied once its spectra are in
            return
        self.pending_state = state
        self.open_set(sources)

    def apply_state(self, state: dict) -> None:
        try:
            self.shapes.apply_state(state)
        except Exception as exc:
            QMessageBox.warning(self, "hks-viewer", f"could not restore the session: {exc}")
            return
        c = self.session.colour
        self._syncing = True
        self.cmap_combo.setCurrentText(c.cmap)
        self.range_mode.setCurrentText(c.mode)
        self.percentile_spin.setValue(c.percentile)
        self._syncing = False
        if state.get("camera"):
            apply_camera(self.plotter, state["camera"])
        self._recolour_now()

    def showEvent(self, event) -> None:
        super().showEvent(event)
        if not getattr(self, "_sized", False):  # the 3-D view gets most of the window
            self._sized = True
            self.resizeDocks([self.plot_dock], [max(220, self.height() // 4)], Qt.Vertical)
            self.resizeDocks([self.controls_dock], [440], Qt.Horizontal)

    def closeEvent(self, event) -> None:
        self._play_timer.stop()
        if self.job is not None:
            self.job.cancel()
            self.job.wait(10000)
        self._release_gl()
        super().closeEvent(event)

    def _release_gl(self) -> None:
        """Close the VTK view while its GL context is alive.

        pyvistaqt 0.14 connects a ``functools.partial`` to the context's ``destroyed`` signal;
        under PyQt5 that slot segfaulted when the window was deleted later (seen in every run of
        the window tests). We disconnect it and drop the context wrappers ourselves, which is
        what that slot does.
        """
        widget = self.plotter.interactor
        ctx = widget.context() if hasattr(widget, "context") else None
        if ctx is not None:
            with contextlib.suppress(TypeError, RuntimeError):
                ctx.destroyed.disconnect()
        self.plotter.close()
        forget = getattr(widget, "_forget_context", None)
        if forget is not None:
            with contextlib.suppress(Exception):
                forget()
