"""The 3-D scene, shared by the window and the headless screenshots (one builder, two callers).

Colour updates write the scalars in place and change the mapper's range: no new actor per frame.
"""

from __future__ import annotations

import numpy as np
import pyvista as pv

from hks_viewer.core.mesh import Mesh
from hks_viewer.model.session import VIEW_TITLES, Session

SCALARS = "values"


def polydata(mesh: Mesh) -> pv.PolyData:
    if mesh.is_point_cloud:
        return pv.PolyData(mesh.vertices.copy())
    faces = np.hstack([np.full((mesh.n_faces, 1), 3), mesh.faces]).ravel()
    return pv.PolyData(mesh.vertices.copy(), faces)


class SurfaceScene:
    """The mesh coloured by the session's current field, pick markers, feature spheres, captions.

    One scene per subplot (``index`` = (row, column)): several shapes side by side each get one.
    """

    def __init__(self, plotter: pv.Plotter, index: tuple[int, int] = (0, 0), caption_size: int = 11):
        self.plotter = plotter
        self.index = index
        self.caption_size = caption_size
        plotter.subplot(*index)
        self.renderer = plotter.renderer
        self.poly: pv.PolyData | None = None
        self.actor = None
        self.scalar_bar = None
        self._markers: list = []
        self._features = None
        self._title = None
        self.marker_radius = 0.01
        plotter.set_background("white")

    def _activate(self) -> None:
        self.plotter.subplot(*self.index)

    def set_mesh(self, mesh: Mesh) -> None:
        """Replace the surface (keeps nothing of the previous mesh)."""
        self._activate()
        self.renderer.clear_actors()
        self._markers, self._features = [], None
        self.poly = polydata(mesh)
        self.poly.point_data[SCALARS] = np.zeros(mesh.n_vertices)
        bar_key = f"value {self.index[0]}.{self.index[1]}"  # scalar bars are keyed by title
        if bar_key in self.plotter.scalar_bars:
            self.plotter.remove_scalar_bar(bar_key, render=False)
        self.actor = self.plotter.add_mesh(
            self.poly, scalars=SCALARS, cmap="viridis", smooth_shading=True,
            show_scalar_bar=True, render_points_as_spheres=mesh.is_point_cloud, point_size=6,
            scalar_bar_args={"title": bar_key, "vertical": True, "position_x": 0.88,
                             "position_y": 0.1, "height": 0.8, "width": 0.06, "color": "black",
                             "fmt": "%.3g", "title_font_size": 14, "label_font_size": 12},
        )
        self.scalar_bar = self.plotter.scalar_bars[bar_key]
        diag = float(np.linalg.norm(np.ptp(mesh.vertices, axis=0)))
        self.marker_radius = 0.012 * diag
        self._title = self.plotter.add_text("", position="upper_left", font_size=self.caption_size,
                                            color="black")
        self.renderer.reset_camera()

    def update(self, session: Session) -> tuple[float, float]:
        """Colours, markers and caption from the session's current view. Returns the colour range."""
        if self.poly is None or not session.ready:
            return (0.0, 1.0)
        self._activate()
        values = np.asarray(session.scalars(), float)
        log = session.log_colour and session.log_allowed()
        if session.view == "matches":
            clim, cmap = (0.0, 1.0), ["#d9d9d9", "#7b2cbf"]
        else:
            clim, cmap = session.colour.range_of(values, log), session.colour.cmap
            if log:
                values = np.maximum(values, clim[0])
        self.poly.point_data[SCALARS][:] = values  # marks only this array modified
        lut = self.actor.mapper.lookup_table
        lut.cmap = cmap
        if log:
            lut.SetScaleToLog10()
        else:
            lut.SetScaleToLinear()
        self.actor.mapper.scalar_range = clim
        self.scalar_bar.SetTitle(session.scalar_label())
        self.scalar_bar.SetVisibility(session.view != "matches")  # two colours need no bar
        self._set_markers(session)
        self._set_features(session)
        if hasattr(self._title, "SetInput"):
            self._title.SetInput(self.caption(session, values))
        else:  # a corner annotation: slot 2 is the upper left corner
            self._title.SetText(2, self.caption(session, values))
        return clim

    def caption(self, session: Session, values: np.ndarray) -> str:
        t1, t2 = session.t_range
        if session.custom_field is not None:  # a field computed elsewhere (a figure's panel)
            return f"{session.mesh.name}: {session.custom_field[1]}"
        line = VIEW_TITLES[session.view]
        if session.uses_t():
            line += f"   t = {session.t:.3g}"
        else:
            line += f"   [t1, t2] = [{t1:.3g}, {t2:.3g}]"
        if session.view == "eigen":
            line += f"   i = {session.eigen_index}, λ = {session.spectrum.evals[session.eigen_index]:.4g}"
        if session.view == "matches":
            line += f"   {int(values.sum())} matched (threshold {session.threshold:g})"
        picks = ", ".join(f"#{session.file_id(p)}" for p in session.picks)
        what = "picked"
        if session.reference is not None:
            what = "best match"
            if session.reference_distance is not None:
                picks += f" (d·area {session.reference_distance:.3g})"
        if self.caption_size < 11:  # a narrow view beside others: one fact per line
            return f"{session.mesh.name}\n" + line.replace("   ", "\n") + f"\n{what} {picks}"
        return f"{session.mesh.name}: {line}\n{what} {picks}"

    def _set_markers(self, session: Session) -> None:
        """One sphere per pick, made once and moved afterwards (re-adding actors costs renders)."""
        show = session.view in ("hks", "similarity", "matches", "heat", "eigen")
        picks = session.picks if show else []
        while len(self._markers) < len(picks):
            sphere = pv.Sphere(radius=self.marker_radius, center=(0.0, 0.0, 0.0))
            self._markers.append(self.plotter.add_mesh(sphere, pickable=False, reset_camera=False,
                                                       render=False))
        for i, actor in enumerate(self._markers):
            if i < len(picks):
                actor.position = session.mesh.vertices[picks[i]]
                actor.prop.color = session.pick_colour(i)
                actor.visibility = True
            else:
                actor.visibility = False

    def _set_features(self, session: Session) -> None:
        if self._features is not None:
            self.plotter.remove_actor(self._features, render=False)
            self._features = None
        if session.view != "features":
            return
        ids = session.feature_vertices()
        if len(ids) == 0:
            return
        pts = pv.PolyData(session.mesh.vertices[ids])
        glyphs = pts.glyph(geom=pv.Sphere(radius=1.3 * self.marker_radius), scale=False, orient=False)
        self._features = self.plotter.add_mesh(glyphs, color="#e41a1c", pickable=False,
                                               reset_camera=False, render=False)


def render_screenshot(session: Session, path: str, size: tuple[int, int] = (1200, 900),
                      scale: int = 1, camera: dict | None = None) -> None:
    """Render the session's current view off-screen to a PNG (the headless path)."""
    plotter = pv.Plotter(off_screen=True, window_size=list(size))
    scene = SurfaceScene(plotter)
    scene.set_mesh(session.mesh)
    scene.update(session)
    if camera:
        apply_camera(plotter, camera)
    plotter.screenshot(path, scale=scale)
    plotter.close()


def grid_shape(n: int) -> tuple[int, int]:
    """Rows and columns for n views side by side (one row up to four)."""
    return (1, n) if n <= 4 else (2, (n + 1) // 2)


def build_scenes(plotter: pv.Plotter, n: int) -> list[SurfaceScene]:
    """One scene per subplot of a plotter made with ``shape=grid_shape(n)``."""
    cols = grid_shape(n)[1]
    size = 11 if n == 1 else 8
    return [SurfaceScene(plotter, (i // cols, i % cols), caption_size=size) for i in range(n)]


def render_views(sessions: list, path: str | None = None, size: tuple[int, int] = (1200, 900),
                 camera: dict | None = None, link: bool = True) -> np.ndarray:
    """Render several sessions side by side off-screen (the headless path of linked views).

    Returns the image (h, w, 3); writes it to ``path`` when given.
    """
    plotter = pv.Plotter(off_screen=True, window_size=list(size), shape=grid_shape(len(sessions)),
                         border=False)
    scenes = build_scenes(plotter, len(sessions))
    for scene, session in zip(scenes, sessions, strict=True):
        scene.set_mesh(session.mesh)
        scene.update(session)
        if camera:
            apply_camera(scene.renderer, camera)
    if link and len(sessions) > 1 and not camera:
        plotter.link_views()
    image = plotter.screenshot(path, return_img=True)
    plotter.close()
    return image


def camera_state(plotter) -> dict:
    """Camera of a plotter (its active renderer) or of one renderer."""
    c = plotter.camera
    return {"position": list(c.position), "focal_point": list(c.focal_point), "up": list(c.up),
            "view_angle": float(c.view_angle)}


def apply_camera(plotter, cam: dict) -> None:
    """Set the camera of a plotter (its active renderer) or of one renderer."""
    c = plotter.camera
    c.position, c.focal_point, c.up = cam["position"], cam["focal_point"], cam["up"]
    c.view_angle = cam.get("view_angle", c.view_angle)
