"""The state of one exploration session, with change events; no widgets, no VTK.

Views subscribe to the events and pull what they need; the session never calls a view. All vertex
ids stored here are our (cleaned) indices; :meth:`Session.file_id` translates for display and export.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hks_viewer.core import analysis
from hks_viewer.core.mesh import Mesh
from hks_viewer.core.signature import SignatureField, log_position, paper_times
from hks_viewer.core.spectrum import Spectrum

VIEWS = ("hks", "similarity", "matches", "heat", "eigen", "features")
VIEW_TITLES = {
    "hks": "HKS  k_t(x,x)",
    "similarity": "distance d[t1,t2](x, ·)",
    "matches": "matches of x at [t1,t2]",
    "heat": "heat kernel k_t(x, ·)",
    "eigen": "eigenfunction φ_i",
    "features": "feature points",
}
#: What each view shows, in a sentence or two (the window's help and tooltips).
VIEW_HELP = {
    "hks": "Colour is k_t(x,x), the heat that stays at x after time t: high on protrusions and at "
           "positive curvature, low in saddles. Move the t slider: small t sees fine detail, large t "
           "the overall shape.",
    "similarity": "Colour is the paper's multi-scale distance d[t1,t2] (Eq. 6) from the picked vertex: "
                  "dark means a similar signature over the chosen scales. Widen the window toward "
                  "large t and only globally similar points stay dark.",
    "matches": "Highlighted vertices have a signature within the threshold of the pick at [t1,t2] "
               "(paper Fig. 7). At small scales every similar tip matches; at all scales only true "
               "counterparts do.",
    "heat": "Colour is k_t(x, ·), the heat at time t from a unit source at the pick (Fig. 2a). Press "
            "play to watch it spread.",
    "eigen": "Colour is one eigenfunction φ_i of the Laplace–Beltrami operator (Fig. 4): its sign is "
             "arbitrary, which is why the HKS (a sum of squares) is used instead.",
    "features": "Spheres mark vertices whose k_t(x,x) beats every vertex in their 2-ring at a large t "
                "(§5.1): the tips of protrusions.",
}
PICK_COLOURS = ("#e41a1c", "#377eb8", "#4daf4a", "#984ea3", "#ff7f00", "#a65628", "#f781bf",
                "#17becf")


class Event:
    """A minimal signal: ``connect(callback)``, ``emit(*args)``; ``blocked()`` mutes it."""

    def __init__(self) -> None:
        self._callbacks: list[Callable] = []
        self._blocked = 0

    def connect(self, callback: Callable) -> None:
        self._callbacks.append(callback)

    def disconnect(self, callback: Callable) -> None:
        if callback in self._callbacks:
            self._callbacks.remove(callback)

    def emit(self, *args) -> None:
        if not self._blocked:
            for cb in list(self._callbacks):
                cb(*args)


@dataclass
class SpectrumSettings:
    laplacian: str = "cotan"
    k: int = 100
    n_times: int = 100
    boundary: str = "neumann"


COLORMAPS = ("viridis", "inferno", "coolwarm", "turbo", "jet", "magma", "cividis")


@dataclass
class ColourScale:
    """How values map to colours: auto (min..max), percentile clip, or a fixed range."""

    mode: str = "auto"
    percentile: float = 2.0
    fixed: tuple[float, float] = (0.0, 1.0)
    cmap: str = "viridis"

    def range_of(self, values: np.ndarray, log: bool = False) -> tuple[float, float]:
        v = values[np.isfinite(values)]
        if log:
            v = v[v > 0]
        if len(v) == 0:
            return (0.0, 1.0)
        if self.mode == "fixed":
            lo, hi = self.fixed
        elif self.mode == "percentile":
            lo, hi = np.percentile(v, [self.percentile, 100 - self.percentile])
        else:
            lo, hi = float(v.min()), float(v.max())
        if hi <= lo:
            hi = lo + (abs(lo) * 1e-6 or 1e-12)
        return float(lo), float(hi)


@dataclass
class Session:
    """Meshes loaded, spectrum, picks, time window and view of one window."""

    settings: SpectrumSettings = field(default_factory=SpectrumSettings)
    mesh: Mesh | None = None
    mesh_path: str | None = None
    spectrum: Spectrum | None = None
    signatures: SignatureField | None = None
    picks: list[int] = field(default_factory=list)
    t_range: tuple[float, float] = (0.0, 0.0)
    t: float = 0.0
    view: str = "hks"
    scaled: bool = False
    log_colour: bool = False
    threshold: float = analysis.DEFAULT_MATCH_THRESHOLD
    eigen_index: int = 1
    features: np.ndarray | None = None
    colour: ColourScale = field(default_factory=ColourScale)
    #: A scaled-HKS row from another shape on the same times: the similarity and matches views
    #: then measure d[t1,t2] to it instead of to this shape's own pick (cross-shape, Fig. 8).
    reference: np.ndarray | None = None
    #: d[t1,t2] · area of the best match to the reference (shown beside the matching threshold).
    reference_distance: float | None = None
    #: (values (n,), label): a field computed elsewhere (a figure's curvature, |φ|, k^D) shown
    #: instead of the view's own; None for the view's field.
    custom_field: tuple[np.ndarray, str] | None = None

    def __post_init__(self) -> None:
        self.mesh_changed = Event()
        self.spectrum_changed = Event()
        self.picks_changed = Event()
        self.t_range_changed = Event()
        self.t_changed = Event()
        self.view_changed = Event()

    # ------------------------------------------------------------------------ mesh and spectrum
    def set_mesh(self, mesh: Mesh, path: str | None = None) -> None:
        self.mesh, self.mesh_path = mesh, path
        self.spectrum = self.signatures = self.features = None
        self.picks = []
        self.mesh_changed.emit()

    def set_spectrum(self, spectrum: Spectrum, times: np.ndarray | None = None) -> None:
        """Install a computed spectrum: times by the paper's rule (or the given common times),
        t-range and t in the middle."""
        if spectrum.mesh is not self.mesh:  # e.g. components=largest kept one piece
            self.mesh = spectrum.mesh
        self.spectrum = spectrum
        self.reference = None
        if times is None:
            times = paper_times(spectrum.evals, self.settings.n_times, spectrum.zero_modes)
        self.signatures = SignatureField(spectrum.evals, spectrum.evecs, times, area=spectrum.area())
        self.features = None
        self.t_range = (float(times[0]), log_position(times, 0.5))
        self.t = log_position(times, 0.25)
        self.picks = [p for p in self.picks if p < spectrum.n_vertices]
        if not self.picks:
            self.picks = [self.default_pick()]
        self.spectrum_changed.emit()

    def default_pick(self) -> int:
        """A vertex worth looking at: the one with the largest kₜ(x,x) at a large t (a tip)."""
        if self.signatures is None:
            return 0
        return int(np.argmax(self.signatures.at(analysis.feature_time(self.signatures.times))))

    @property
    def times(self) -> np.ndarray:
        return self.signatures.times if self.signatures is not None else np.array([1.0, 2.0])

    @property
    def ready(self) -> bool:
        return self.signatures is not None

    def source_name(self) -> str | None:
        """Where the mesh came from, for a session file: its path, or ``demo:NAME``."""
        if self.mesh_path:
            return self.mesh_path
        return f"demo:{self.mesh.name}" if self.mesh is not None else None

    def file_id(self, vertex: int) -> int:
        return int(self.mesh.file_index[vertex])

    # ------------------------------------------------------------------------------- picks
    def pick(self, vertex: int, add: bool = False) -> None:
        """Make ``vertex`` the primary pick, or pin it beside the others (``add``)."""
        vertex = int(vertex)
        if self.mesh is None or not 0 <= vertex < self.mesh.n_vertices:
            raise ValueError(f"no vertex {vertex}")
        if add:
            if vertex in self.picks:
                self.picks.remove(vertex)
                if not self.picks:
                    self.picks = [vertex]
            elif len(self.picks) < len(PICK_COLOURS):
                self.picks.append(vertex)
        else:
            self.picks = [vertex] + [p for p in self.picks[1:] if p != vertex]
        self.picks_changed.emit()

    def clear_picks(self) -> None:
        self.picks = self.picks[:1]
        self.picks_changed.emit()

    def pick_colour(self, i: int) -> str:
        return PICK_COLOURS[i % len(PICK_COLOURS)]

    # ------------------------------------------------------------------------------- time
    def set_t_range(self, t1: float, t2: float) -> None:
        lo, hi = sorted((float(t1), float(t2)))
        times = self.times
        lo, hi = max(lo, times[0]), min(hi, times[-1])
        if hi < lo:
            hi = lo
        if (lo, hi) != self.t_range:
            self.t_range = (lo, hi)
            self.t_range_changed.emit()

    def set_t(self, t: float) -> None:
        t = float(np.clip(t, self.times[0], self.times[-1]))
        if t != self.t:
            self.t = t
            self.t_changed.emit()

    # ------------------------------------------------------------------------------- view
    def set_view(self, view: str, **options) -> None:
        if view not in VIEWS:
            raise ValueError(f"unknown view {view!r}; choose from {', '.join(VIEWS)}")
        self.view = view
        for key, value in options.items():
            if not hasattr(self, key):
                raise ValueError(f"unknown view option {key!r}")
            setattr(self, key, value)
        self.view_changed.emit()

    def log_allowed(self) -> bool:
        """Log colour only for positive fields (HKS, heat kernel, distance)."""
        return self.view in ("hks", "features", "similarity")

    def uses_t(self) -> bool:
        """Whether the current view follows the single-t control (else the t-range)."""
        return self.view in ("hks", "heat", "features")

    def scalars(self) -> np.ndarray:
        """The per-vertex field the current view colours the surface with, (n,)."""
        if self.custom_field is not None:
            return self.custom_field[0]
        f, spec = self.signatures, self.spectrum
        x = self.picks[0]
        if self.view == "hks":
            return f.at(self.t, scaled=self.scaled) * (f.area if self.scaled else 1.0)
        if self.view in ("similarity", "matches"):
            d = self.distance_field() * f.area
            return d if self.view == "similarity" else (d <= self.threshold).astype(float)
        if self.view == "heat":
            return analysis.heat_kernel(spec.evals, spec.evecs, x, self.t)
        if self.view == "eigen":
            i = int(np.clip(self.eigen_index, 0, spec.k - 1))
            return spec.evecs[:, i] * np.sqrt(spec.area())
        return f.at(self.t)  # features: shown over the HKS at that t

    def distance_field(self) -> np.ndarray:
        """d[t1,t2] from the pick (or from the other shape's reference signature) to every vertex.

        The last result is kept: side by side, the best match and the colours of one frame need
        the same field (the cache holds its inputs, so identity checks cannot be fooled).
        """
        f, ref = self.signatures, self.reference
        pick = self.picks[0] if ref is None else None
        memo = getattr(self, "_distance_memo", None)
        if memo is not None and memo[0] is f and memo[1] is ref and memo[2:4] == (pick, self.t_range):
            return memo[4]
        if ref is None:
            d = f.distance_from(self.picks[0], *self.t_range)
        else:
            w = f.window(*self.t_range)
            d = f.distance_to_signature(ref[w], w)
        self._distance_memo = (f, ref, pick, self.t_range, d)
        return d

    def best_match(self) -> tuple[int, float]:
        """The vertex whose signature over [t1,t2] is nearest the reference (or the pick), and its
        d[t1,t2] · area (compare with the matching threshold)."""
        d = self.distance_field()
        v = int(np.argmin(d))
        return v, float(d[v] * self.signatures.area)

    def scalar_label(self) -> str:
        if self.custom_field is not None:
            return self.custom_field[1]
        if self.view == "hks":
            return "k_t(x,x) · area / H(t)" if self.scaled else "k_t(x,x)"
        return {"similarity": "d · area", "matches": "matched", "heat": "k_t(x, ·)",
                "eigen": f"φ_{self.eigen_index} · √area", "features": "k_t(x,x)"}[self.view]

    def feature_vertices(self) -> np.ndarray:
        """Feature points (§5.1) at the current t, computed on demand."""
        if self.mesh is None or self.mesh.is_point_cloud or not self.ready:
            return np.zeros(0, np.int64)
        return analysis.feature_points(self.mesh, self.signatures.at(self.t))

    def curves(self) -> list[tuple[int, np.ndarray]]:
        """(vertex, scaled HKS · area over all times) of each pick, for the plot."""
        f = self.signatures
        return [(p, f.scaled[p] * f.area) for p in self.picks]

    # ------------------------------------------------------------------------------- state
    def to_state(self, camera: dict | None = None) -> dict:
        """The session as JSON-ready data (file vertex ids)."""
        return {
            "format": "hks-viewer-session/1",
            "mesh": self.source_name(),
            "settings": vars(self.settings).copy(),
            "picks": [self.file_id(p) for p in self.picks] if self.mesh is not None else [],
            "t_range": list(self.t_range),
            "t": self.t,
            "view": self.view,
            "scaled": self.scaled,
            "log_colour": self.log_colour,
            "threshold": self.threshold,
            "eigen_index": self.eigen_index,
            "colour": {"mode": self.colour.mode, "percentile": self.colour.percentile,
                       "fixed": list(self.colour.fixed), "cmap": self.colour.cmap},
            "camera": camera,
        }

    def apply_state(self, state: dict) -> None:
        """Restore picks, t-range and view from :meth:`to_state` data (spectrum already set)."""
        if self.mesh is not None and state.get("picks"):
            self.picks = [int(v) for v in self.mesh.to_clean_ids(state["picks"])]
            self.picks_changed.emit()
        if state.get("colour"):
            c = state["colour"]
            self.colour = ColourScale(c.get("mode", "auto"), float(c.get("percentile", 2.0)),
                                      tuple(c.get("fixed", (0.0, 1.0))), c.get("cmap", "viridis"))
        if state.get("t_range"):
            self.set_t_range(*state["t_range"])
        if state.get("t"):
            self.set_t(state["t"])
        self.set_view(state.get("view", "hks"), scaled=bool(state.get("scaled", False)),
                      log_colour=bool(state.get("log_colour", False)),
                      threshold=float(state.get("threshold", self.threshold)),
                      eigen_index=int(state.get("eigen_index", 1)))


def save_state(path: str | Path, state: dict) -> None:
    Path(path).write_text(json.dumps(state, indent=2) + "\n")


def load_state(path: str | Path) -> dict:
    from hks_viewer.core.errors import HKSError

    try:
        data = json.loads(Path(path).read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise HKSError(f"{path}: not a session file ({exc})") from None
    if not isinstance(data, dict) or not str(data.get("format", "")).startswith("hks-viewer-session"):
        raise HKSError(f"{path}: not an hks-viewer session file")
    return data
