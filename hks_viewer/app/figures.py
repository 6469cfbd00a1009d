"""Headless reproduction of the paper's figures and Table 1 (`hks-viewer figure … --out DIR`).

The 3-D panels are drawn by the window's own scene code (:func:`render_views` over
:class:`SurfaceScene`); matplotlib lays them out beside the plots. Each figure uses the paper's
shape when ``../shared/meshes`` (or ``--meshes``) has it and our closest demo shape otherwise, and
says which in its caption. Spectra: cotan Laplacian, k = 300, 100 times by the paper's rule.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from hks_viewer.app.scene import render_views
from hks_viewer.core import analysis, shapes
from hks_viewer.core.cache import SpectrumCache
from hks_viewer.core.mesh import Mesh, load_mesh
from hks_viewer.core.signature import hks, log_position, paper_times
from hks_viewer.core.spectrum import compute_spectrum
from hks_viewer.model.session import Session, SpectrumSettings
from hks_viewer.model.shapeset import SHAPE_COLOURS, ShapeSet

FIGURES = ("1", "2", "3", "4", "5", "6", "7", "8", "9", "table1")
DEFAULT_MESHES = Path(__file__).resolve().parents[3] / "shared" / "meshes"
PANEL = (700, 620)
#: The paper's Table 1 (seconds, 2.4 GHz CPU, 2009): vertices, MATRIX, EIGEN, HKS.
PAPER_TABLE1 = (("Dancer", "9.97k", 52, 117, 0.38), ("Armadillo", "15k", 137, 183, 0.56),
                ("Octopus", "66.2k", 3236, 987, 2.38), ("Dragon", "100k", 3512, 2015, 3.65))
#: Our shapes with y up (the scanned models); our own demo shapes have z up.
Y_UP = ("armadillo", "dragon", "hand", "homer", "blub", "spot")


@dataclass
class FigureContext:
    """Where meshes come from, the cache, and the spectra computed so far (one per mesh)."""

    out: Path
    meshes: Path | None = DEFAULT_MESHES
    cache: SpectrumCache | None = None
    k: int = 300
    log: Callable[[str], None] = print
    _spectra: dict = field(default_factory=dict)

    def mesh(self, shared: str, demo: str) -> Mesh:
        """The paper's shape from the shared folder if there, else our demo shape."""
        if self.meshes is not None and (self.meshes / shared).is_file():
            m = load_mesh(self.meshes / shared)
            return replace(m, name=Path(shared).stem)
        return shapes.demo_mesh(demo)

    def spectrum(self, mesh: Mesh, k: int | None = None):
        key = (id(mesh), k or self.k)
        if key not in self._spectra:
            self._spectra[key] = (mesh, compute_spectrum(mesh, k=k or self.k, cache=self.cache))
        return self._spectra[key][1]

    def session(self, mesh: Mesh, times: np.ndarray | None = None) -> Session:
        s = Session(settings=SpectrumSettings(k=self.k))
        s.set_mesh(mesh)
        s.set_spectrum(self.spectrum(mesh), times)
        return s

    def shape_set(self, meshes: list[Mesh]) -> ShapeSet:
        ss = ShapeSet.of(len(meshes), SpectrumSettings(k=self.k))
        for m, mesh in zip(ss.members, meshes, strict=True):
            m.set_mesh(mesh)
        ss.set_spectra([self.spectrum(m) for m in meshes])
        return ss


# ------------------------------------------------------------------------------ helpers
def _camera(mesh: Mesh, zoom: float = 1.0, azimuth: float = 0.0) -> dict:
    """Look along the shape's thinnest horizontal axis, up as the shape stands."""
    v = mesh.vertices
    up_axis = 1 if any(mesh.name.startswith(p) for p in Y_UP) else 2
    centre = 0.5 * (v.min(axis=0) + v.max(axis=0))
    ext = np.ptp(v, axis=0)
    others = [a for a in range(3) if a != up_axis]
    look = min(others, key=lambda a: ext[a])
    side = next(a for a in others if a != look)
    dist = 2.6 * max(ext) / zoom
    direction = np.zeros(3)
    direction[look] = np.cos(np.radians(azimuth))
    direction[side] = np.sin(np.radians(azimuth))
    up = np.zeros(3)
    up[up_axis] = 1.0
    pos = centre + dist * (direction + 0.25 * up)
    return {"position": list(pos), "focal_point": list(centre), "up": list(up), "view_angle": 30.0}


def _render(sessions: list[Session], zoom: float = 1.0, azimuth: float = 0.0,
            size: tuple[int, int] = PANEL) -> list[np.ndarray]:
    """One image per session, each in its own off-screen view, drawn by the window's scene code."""
    return [render_views([s], size=size, camera=_camera(s.mesh, zoom, azimuth)) for s in sessions]


def _figure(width: float, height: float):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=110)
    FigureCanvasAgg(fig)
    return fig


def _image(ax, img: np.ndarray, title: str) -> None:
    ax.imshow(img)
    ax.set_title(title, fontsize=9)
    ax.axis("off")


def _save(ctx: FigureContext, fig, name: str, caption: str) -> Path:
    fig.suptitle(caption, fontsize=9, wrap=True)
    path = ctx.out / f"{name}.png"
    fig.savefig(path)
    ctx.log(f"wrote {path}: {caption}")
    return path


def _curves(ax, times, rows, labels, colours) -> None:
    for y, lab, c in zip(rows, labels, colours, strict=True):
        ax.plot(np.log10(times), y, color=c, lw=2, label=lab)
    ax.set_xlabel("log10 t")
    ax.set_ylabel("scaled HKS · area")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)


def _relative_threshold(s: Session, t1: float, t2: float, fraction: float = 0.1) -> float:
    """A matching threshold (d · area) at ``fraction`` of the pick's own signature norm over
    [t1, t2]. Used for both windows of a figure, so the matched set can only shrink as t2 grows."""
    return fraction * s.signatures.norm(s.picks[0], t1, t2) * s.signatures.area


def _separation_time(times: np.ndarray, a: np.ndarray, b: np.ndarray, rel: float = 0.02) -> float | None:
    """The first time from which two scaled-HKS curves differ by more than ``rel``."""
    apart = np.abs(a - b) > rel * np.maximum(np.abs(a), np.abs(b))
    idx = np.flatnonzero(apart)
    return float(times[idx[0]]) if len(idx) else None


# ------------------------------------------------------------------------------ figures
def figure_1(ctx: FigureContext) -> Path:
    """Dragon: scaled HKS at four points; matches of point 1 over the small half and all t's."""
    mesh = ctx.mesh("dragon.obj", "creature_rest")
    s = ctx.session(mesh)
    f, times = s.signatures, s.times
    feats = analysis.feature_points(mesh, f.at(analysis.feature_time(times)))
    # the paper hand-picked four claws; we pick by rule: the feature point whose three nearest
    # other features over the smaller half of the t's are nearest, and those three
    middle = log_position(times, 0.5)
    small_w, large_w = f.window(times[0], middle), f.window(middle, times[-1])
    sig = f.scaled[feats, small_w]
    d = np.linalg.norm(sig[:, None] - sig[None], axis=2)
    np.fill_diagonal(d, np.inf)
    centre = int(np.argmin(np.sort(d, axis=1)[:, :3].sum(axis=1)))
    points = [int(feats[centre])] + [int(feats[j]) for j in np.argsort(d[centre])[:3]]
    first = points[0]
    rows = np.array([f.scaled[p] for p in points])
    rel_small = float(np.ptp(rows[:, small_w], axis=0).max() / rows[:, small_w].mean())
    rel_large = float(np.ptp(rows[:, large_w], axis=0).max() / rows[:, large_w].mean())
    s.picks = points
    s.set_view("hks", scaled=True)
    s.set_t(log_position(times, 0.6))
    top = _render([s])[0]
    s.picks = [first]
    s.set_view("matches", threshold=_relative_threshold(s, times[0], log_position(times, 0.5)))
    s.set_t_range(times[0], log_position(times, 0.5))
    small = _render([s])[0]
    n_small = int(s.scalars().sum())
    s.set_t_range(times[0], times[-1])
    full = _render([s])[0]
    n_full = int(s.scalars().sum())
    fig = _figure(11, 9)
    axes = fig.subplots(2, 2)
    _image(axes[0, 0], top, f"{mesh.name}: points 1–4 (red, blue, green, purple)")
    _curves(axes[0, 1], times, [f.scaled[p] * f.area for p in points], [f"point {i + 1}" for i in range(4)],
            [s.pick_colour(i) for i in range(4)])
    _image(axes[1, 0], small, f"close to point 1 over the smaller half of t: {n_small} vertices")
    _image(axes[1, 1], full, f"close to point 1 over all t: {n_full} vertices")
    return _save(ctx, fig, "fig1", f"Fig. 1 on {mesh.name}: the four curves differ by at most "
                 f"{100 * rel_small:.0f} % over the smaller half of t and by up to {100 * rel_large:.0f} % "
                 f"over the larger half; matches of point 1 shrink from {n_small} to {n_full} vertices")


def figure_2(ctx: FigureContext) -> Path:
    """Horse: the heat kernel of a neighbourhood D against the whole shape's, as t grows."""
    mesh = ctx.mesh("horse.ply", "creature_rest")
    spec = ctx.spectrum(mesh)
    times = paper_times(spec.evals, 100, spec.zero_modes)
    s = ctx.session(mesh)
    x = s.default_pick()
    radius = 0.4 * np.sqrt(spec.area())
    loc = analysis.heat_kernel_locality(mesh, spec.evals, spec.evecs, spec.mass, x, radius, times,
                                        cache=ctx.cache)
    rel = loc["error"] / loc["norm"]
    j = int(np.argmax(rel > 0.05)) if (rel > 0.05).any() else len(times) - 1
    # D from light grey to red; outside D one band of dark grey (the paper shows ∂D in dark grey)
    top = float(loc["kernel"][:, j].max())
    eps = top / 63.0
    values = np.full(mesh.n_vertices, -0.5 * eps)
    values[loc["inside"]] = np.maximum(loc["kernel"][:, j], 0.0)
    from matplotlib.colors import LinearSegmentedColormap, to_hex

    reds = LinearSegmentedColormap.from_list("grey_red", ["#e6e6e6", "#ff2a1a", "#8b0000"])
    s.picks = [x]
    s.set_view("heat")
    s.colour.cmap = ["#808080"] + [to_hex(reds(i / 62)) for i in range(63)]
    s.colour.mode, s.colour.fixed = "fixed", (-eps, top)
    s.custom_field = (values, "k^D_t(x, ·) (dark grey: outside D)")
    image = _render([s])[0]
    fig = _figure(12, 5.2)
    a, b = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1.1, 1]})
    _image(a, image, f"(a) k^D_t(x, ·) at t = {times[j]:.3g} (D: {int(loc['inside'].sum())} vertices "
           "within 0.4·√area)")
    b.loglog(times, rel, color="k", lw=2)
    b.axvline(times[j], color="#d62728", ls="--", label="5 %")
    b.set_xlabel("t")
    b.set_ylabel("‖k_t(x, ·) − k^D_t(x, ·)‖₂ / ‖k_t(x, ·)‖₂")
    b.grid(alpha=0.3, which="both")
    b.legend(fontsize=8)
    b.set_title("(b) difference for various t", fontsize=9)
    return _save(ctx, fig, "fig2", f"Fig. 2 on {mesh.name}: the neighbourhood's heat kernel equals the "
                 f"whole shape's (relative L2 difference {rel[0]:.0e} at tmin) until heat "
                 f"reaches ∂D: 5 % at t = {times[j]:.3g}")


def figure_3(ctx: FigureContext) -> Path:
    """kₜ(x,x) at one small t on three shapes of equal area, one colour scale; curvature below."""
    from scipy.stats import spearmanr

    # hand and Homer where the shared folder has them; our spiky blob stands in for the trim-star
    meshes = [ctx.mesh("hand.obj", "creature_rest"), ctx.mesh("homer.off", "fig5_bar"),
              shapes.demo_mesh("spiky_blob")]
    unit = [replace(m, vertices=m.vertices / np.sqrt(m.area())) for m in meshes]  # area 1
    sessions = [ctx.session(m) for m in unit]
    t = max(s.times[0] for s in sessions) * 2.0  # small, yet faithful on every shape
    values = [s.signatures.at(t) for s in sessions]
    lo, hi = np.percentile(np.concatenate(values), [2, 98])
    curv = [analysis.angle_defect_curvature(s.mesh, s.spectrum.mass) for s in sessions]
    corr = []
    for s in sessions:
        s.set_view("hks")
        s.set_t(t)
        s.colour.mode, s.colour.fixed, s.colour.cmap = "fixed", (float(lo), float(hi)), "jet"
    for v, c in zip(values, curv, strict=True):
        corr.append(float(spearmanr(v, c).statistic))
    top = _render(sessions)
    bottom = []
    for s, c in zip(sessions, curv, strict=True):
        lim = float(np.percentile(np.abs(c), 95))
        s.colour.fixed, s.colour.cmap = (-lim, lim), "coolwarm"
        s.custom_field = (c, "Gaussian curvature")
        bottom.append(_render([s])[0])
    fig = _figure(13, 8)
    axes = fig.subplots(2, 3)
    for i in range(len(sessions)):
        _image(axes[0, i], top[i], f"{meshes[i].name}: k_t(x,x), t = {t:.2g} (area 1)")
        _image(axes[1, i], bottom[i], f"angle-defect curvature (Spearman ρ with k_t: {corr[i]:.2f})")
    return _save(ctx, fig, "fig3", "Fig. 3: k_t(x,x) at one small t on shapes scaled to area 1, one "
                 "colour scale (blue low, red high); high where the Gaussian curvature is positive, "
                 "low where it is negative")


def figure_4(ctx: FigureContext) -> Path:
    """|φ| of one eigenfunction on two shapes (not preserved by the bilateral symmetry)."""
    specs = [(ctx.mesh("dragon.obj", "creature_rest"), 4), (ctx.mesh("armadillo.obj", "fig5_bar"), 8)]
    images, titles = [], []
    for mesh, i in specs:
        s = ctx.session(mesh)
        s.set_view("eigen", eigen_index=i)
        s.custom_field = (np.abs(s.scalars()), f"|φ_{i}| · √area")
        s.colour.cmap = "jet"
        images += _render([s])
        ev = s.spectrum.evals
        gap = min(ev[i] - ev[i - 1], ev[i + 1] - ev[i]) / ev[i]
        titles.append(f"{mesh.name}: |φ_{i}|, λ = {ev[i]:.4g} (nearest other λ {100 * gap:.1f} % away)")
    fig = _figure(12, 5.5)
    for ax, img, title in zip(fig.subplots(1, 2), images, titles, strict=True):
        _image(ax, img, title)
    return _save(ctx, fig, "fig4", "Fig. 4: absolute values of single eigenfunctions (φ_0 is the "
                 "constant); blue low, red high")


def figure_5(ctx: FigureContext) -> Path:
    """The synthetic bar: scaled HKS of its four marked points; where pairs of curves separate."""
    mesh = shapes.demo_mesh("fig5_bar")
    s = ctx.session(mesh)
    f, times = s.signatures, s.times
    points = [int(p) for p in shapes.fig5_points(mesh.vertices)]
    s.picks = points
    s.set_view("hks", scaled=True)
    s.set_t(log_position(times, 0.3))
    image = _render([s], zoom=1.6, size=(1100, 520))[0]
    rows = [f.scaled[p] * f.area for p in points]
    found = [(t, i + 1) for i in (1, 2, 3) if (t := _separation_time(times, rows[0], rows[i])) is not None]
    marks = [(t, f"t{j + 1}", i) for j, (t, i) in enumerate(sorted(found))]
    fig = _figure(11, 8.5)
    a, b = fig.subplots(2, 1, gridspec_kw={"height_ratios": [1, 1.1]})
    _image(a, image, "the synthetic model: tips of two identical protrusions (1, 2), of a longer one (3), "
           "and the bar's end (4)")
    _curves(b, times, rows, [f"point {i + 1}" for i in range(4)], [s.pick_colour(i) for i in range(4)])
    for t, lab, _ in marks:
        b.axvline(np.log10(t), color="#555", ls=":")
        b.text(np.log10(t), b.get_ylim()[1], lab, ha="center", va="bottom", fontsize=9)
    text = ", ".join(f"{lab} = {t:.3g}: point {i} leaves point 1" for t, lab, i in marks)
    return _save(ctx, fig, "fig5", f"Fig. 5: {text} (first time the curves differ by 2 %)")


def figure_6(ctx: FigureContext) -> Path:
    """d[t1,t2] from one point: t1, t2 both small; t1 small and t2 large."""
    mesh = ctx.mesh("armadillo.obj", "creature_rest")
    s = ctx.session(mesh)
    times = s.times
    s.picks = [s.default_pick()]
    s.colour.cmap = "jet_r"  # red near, blue far, as in the paper
    s.set_view("similarity")
    s.set_t_range(times[0], log_position(times, 0.3))
    left = _render([s])[0]
    s.set_t_range(times[0], times[-1])
    right = _render([s])[0]
    fig = _figure(12, 5.8)
    a, b = fig.subplots(1, 2)
    _image(a, left, f"t1, t2 small: [{times[0]:.3g}, {log_position(times, 0.3):.3g}]")
    _image(b, right, f"t1 small, t2 large: [{times[0]:.3g}, {times[-1]:.3g}]")
    return _save(ctx, fig, "fig6", f"Fig. 6 on {mesh.name}: d[t1,t2] to the marked point, red (similar) "
                 "to blue; at small scales every tip is red, at all scales only the points whose whole "
                 "surroundings resemble the pick's")


def figure_7(ctx: FigureContext) -> Path:
    """Self-matching on several shapes: matches over small t's (top) and all t's (bottom)."""
    names = [("armadillo.obj", "fig5_bar"), ("homer.off", "spiky_blob"), ("hand.obj", "creature_rest")]
    sessions = [ctx.session(ctx.mesh(a, b)) for a, b in names]
    tops, bottoms, counts = [], [], []
    for s in sessions:
        times = s.times
        s.picks = [s.default_pick()]
        s.set_view("matches", threshold=_relative_threshold(s, times[0], log_position(times, 0.35)))
        s.set_t_range(times[0], log_position(times, 0.35))
        tops += _render([s])
        n_small = int(s.scalars().sum())
        s.set_t_range(times[0], times[-1])
        bottoms += _render([s])
        counts.append((n_small, int(s.scalars().sum())))
    fig = _figure(13, 8.5)
    axes = fig.subplots(2, 3)
    for i, s in enumerate(sessions):
        _image(axes[0, i], tops[i], f"{s.mesh.name}: small t's, {counts[i][0]} matched")
        _image(axes[1, i], bottoms[i], f"all t's, {counts[i][1]} matched")
    return _save(ctx, fig, "fig7", "Fig. 7: vertices (purple) matched with the marked point; top over "
                 "small t's, bottom over all t's")


def _pose_meshes(ctx: FigureContext, n: int) -> list[Mesh]:
    folder = ctx.meshes / "poses" / "centaur" if ctx.meshes is not None else None
    if folder is not None and folder.is_dir():
        files = sorted(folder.glob("*.off"))[:n]
        return [replace(load_mesh(p), name=p.stem) for p in files]
    return shapes.demo_set("creature")[:n]


def figure_8(ctx: FigureContext) -> Path:
    """Four poses: matches of a point picked on the first, over half of the t's and all of them."""
    meshes = _pose_meshes(ctx, 4)
    ss = ctx.shape_set(meshes)
    first = ss.members[0]
    times = first.times
    ss.pick(0, first.default_pick())
    first.set_view("matches", threshold=_relative_threshold(first, times[0], log_position(times, 0.5)))
    rows = []
    for window in ((times[0], log_position(times, 0.5)), (times[0], times[-1])):
        first.set_t_range(*window)
        rows.append([render_views([m], size=(640, 640), camera=_camera(m.mesh, zoom=1.2))
                     for m in ss.members])
    picks = np.random.default_rng(0).choice(first.mesh.n_vertices, 300, replace=False)
    acc = [analysis.correspondence_accuracy(first.signatures, m.signatures, m.mesh, picks)["within_geodesic"]
           for m in ss.members[1:]]
    fig = _figure(14, 7.5)
    axes = fig.subplots(2, len(meshes))
    for j, m in enumerate(ss.members):
        _image(axes[0, j], rows[0][j], f"{m.mesh.name}: half of the t's")
        _image(axes[1, j], rows[1][j], "all t's")
    return _save(ctx, fig, "fig8", f"Fig. 8 on {len(meshes)} poses ({meshes[0].name} …): matches of the "
                 f"point picked on the first; best match within 0.25·√area of the true partner for "
                 f"{', '.join(f'{100 * a:.0f} %' for a in acc)} of 300 random picks")


def figure_9(ctx: FigureContext) -> Path:
    """Feature points on three poses, and their classical MDS at two scales, coloured by pose."""
    meshes = _pose_meshes(ctx, 3)
    ss = ctx.shape_set(meshes)
    for m in ss.members:
        m.set_view("features")
        m.set_t(analysis.feature_time(m.times))
    images = [render_views([m], size=(520, 520), camera=_camera(m.mesh)) for m in ss.members]
    times = ss.members[0].times
    embeddings = [ss.feature_embedding(t_range=(times[0], log_position(times, 0.5))),
                  ss.feature_embedding(t_range=(log_position(times, 0.5), times[-1]))]
    fig = _figure(14, 8.5)
    grid = fig.add_gridspec(2, 3)
    for j, (m, img) in enumerate(zip(ss.members, images, strict=True)):
        n = int((embeddings[0].shape == j).sum())
        _image(fig.add_subplot(grid[0, j]), img, f"(a) {m.mesh.name}: {n} feature points")
    for j, (emb, label) in enumerate(zip(embeddings, ("(b) small scales", "(c) large scales"), strict=True)):
        ax = fig.add_subplot(grid[1, j])
        for i, m in enumerate(ss.members):
            sel = emb.shape == i
            ax.scatter(emb.points[sel, 0], emb.points[sel, 1], s=40, color=SHAPE_COLOURS[i],
                       edgecolor="k", lw=0.4, label=m.mesh.name)
        ax.set_title(f"{label}: d[{emb.t_range[0]:.3g}, {emb.t_range[1]:.3g}]", fontsize=9)
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
    ax = fig.add_subplot(grid[1, 2])
    ax.axis("off")
    ax.text(0, 0.5, "Each dot is one feature point; the same feature on\nthe three poses lands in one "
            "cluster, and different\nfeatures (feet, head, tail) in different ones.", fontsize=9)
    return _save(ctx, fig, "fig9", f"Fig. 9 on {len(meshes)} poses: features at a large t and their "
                 "classical MDS embedding by signature distance, coloured by pose")


def table_1(ctx: FigureContext) -> Path:
    """Our stage timings (fresh, no cache) next to the paper's Table 1, as Markdown."""
    runs = (("armadillo.obj", "creature_rest", "mesh", {"neighbourhood": "geodesic"}),
            ("armadillo.obj", "creature_rest", "cotan", None),
            ("dragon.obj", "fig5_bar", "cotan", None),
            ("armadillo_233k.ply", "spiky_blob", "cotan", None))
    rows, methods = [], set()
    for shared, demo, op, params in runs:
        mesh = ctx.mesh(shared, demo)
        t0 = time.perf_counter()
        spec = compute_spectrum(mesh, k=ctx.k, laplacian=op, params=params, cache=None)
        wall = time.perf_counter() - t0
        methods.add(spec.solver.get("method", "?"))
        times = paper_times(spec.evals, 100, spec.zero_modes)
        t0 = time.perf_counter()
        hks(spec.evals, spec.evecs, times)
        t_hks = time.perf_counter() - t0
        label = "mesh-Laplace, geodesic (the paper's)" if params else op
        rows.append((mesh.name, f"{mesh.n_vertices / 1000:.1f}k", label, spec.timings.get("operator", 0.0),
                     spec.timings.get("eigensolver", 0.0), t_hks, wall))
        ctx.log(f"  table 1: {mesh.name} {label}: {wall:.1f} s")
    lines = ["# Table 1: timing for computing the HKS (300 eigenpairs, 100 times)", "",
             f"Ours: this machine (2 cores), {', '.join(sorted(methods))}, no cache.", "",
             "| model | vertices | operator | MATRIX (s) | EIGEN (s) | HKS (s) | wall (s) |",
             "|---|---|---|---|---|---|---|"]
    lines += [f"| {n} | {v} | {o} | {a:.2f} | {b:.2f} | {c:.2f} | {w:.2f} |" for n, v, o, a, b, c, w in rows]
    lines += ["", "The paper: 2.4 GHz CPU, 16 GB, 2009; MATRIX is the mesh-Laplace operator with "
              "geodesic neighbourhoods; EIGEN Matlab's eigs.", "",
              "| model | vertices | MATRIX (s) | EIGEN (s) | HKS (s) |", "|---|---|---|---|---|"]
    lines += [f"| {n} | {v} | {a} | {b} | {c} |" for n, v, a, b, c in PAPER_TABLE1]
    path = ctx.out / "table1.md"
    path.write_text("\n".join(lines) + "\n")
    ctx.log(f"wrote {path}")
    return path


MAKERS = {"1": figure_1, "2": figure_2, "3": figure_3, "4": figure_4, "5": figure_5, "6": figure_6,
          "7": figure_7, "8": figure_8, "9": figure_9, "table1": table_1}


def make_figures(which: list[str], out: str | Path, meshes: str | Path | None = DEFAULT_MESHES,
                 cache: SpectrumCache | None = None, k: int = 300,
                 log: Callable[[str], None] = print) -> list[Path]:
    """Make the named figures (``all`` for every one) into ``out``."""
    names = list(FIGURES) if "all" in which else which
    bad = [n for n in names if n not in MAKERS]
    if bad:
        raise ValueError(f"unknown figure {bad[0]!r}; choose from {', '.join(FIGURES)} or all")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    folder = Path(meshes) if meshes is not None else None
    if folder is not None and not folder.is_dir():
        log(f"note: {folder} is absent; using the demo shapes")
        folder = None
    ctx = FigureContext(out=out, meshes=folder, cache=cache, k=k, log=log)
    paths = []
    for n in names:
        t0 = time.perf_counter()
        paths.append(MAKERS[n](ctx))
        log(f"  ({time.perf_counter() - t0:.1f} s)")
    return paths
