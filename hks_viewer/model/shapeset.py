"""Several shapes side by side (paper Fig. 8): one Session per shape, kept in step; no widgets.

Every member shares the same times (:func:`common_times`), so signatures compare across shapes.
A pick on any shape makes it the *source*: the other members get its scaled HKS as their
reference, colour their surfaces by d[t1,t2] to it and mark their best match. The time window,
the single t and the view are mirrored from whichever member changed to all the others.
The features-and-MDS panel (Figs. 9–10) reads :meth:`ShapeSet.feature_embedding`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hks_viewer.core import analysis
from hks_viewer.core.signature import common_times, shared_range
from hks_viewer.core.spectrum import Spectrum
from hks_viewer.model.session import Event, Session, SpectrumSettings

#: One colour per shape (curves, MDS dots); the pick colours stay for pins within a shape.
SHAPE_COLOURS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2",
                 "#17becf")
MAX_SHAPES = len(SHAPE_COLOURS)


@dataclass
class Embedding:
    """Classical MDS of the features of all shapes: points (m, 2), and where each came from."""

    points: np.ndarray
    shape: np.ndarray
    vertex: np.ndarray
    t: float
    t_range: tuple[float, float]


class ShapeSet:
    """The members of one window and which of them holds the pick."""

    def __init__(self, members: list[Session]):
        if not 1 <= len(members) <= MAX_SHAPES:
            raise ValueError(f"between 1 and {MAX_SHAPES} shapes side by side")
        self.members = members
        self.source = 0
        self._mirroring = False
        self.warning: str | None = None  # what the user should know about the common times
        self._features: dict[int, tuple] = {}  # member -> (signatures, t, feature vertices)
        self.picks_changed = Event()
        for i, m in enumerate(members):
            m.picks_changed.connect(lambda i=i: self._on_member_picks(i))
            m.t_range_changed.connect(lambda i=i: self._mirror(i, "t_range"))
            m.t_changed.connect(lambda i=i: self._mirror(i, "t"))
            m.view_changed.connect(lambda i=i: self._mirror(i, "view"))

    @classmethod
    def of(cls, n: int, settings: SpectrumSettings | None = None) -> ShapeSet:
        settings = settings or SpectrumSettings()
        return cls([Session(settings=settings if i == 0 else SpectrumSettings(**vars(settings)))
                    for i in range(n)])

    def __len__(self) -> int:
        return len(self.members)

    @property
    def ready(self) -> bool:
        return all(m.ready for m in self.members)

    # ------------------------------------------------------------------------ spectra
    def set_spectra(self, spectra: list[Spectrum]) -> None:
        """Install every member's spectrum on common times, then point all at the first's pick."""
        if len(spectra) != len(self.members):
            raise ValueError("one spectrum per shape")
        n_times = self.members[0].settings.n_times
        times = None
        self.warning = None
        if len(spectra) > 1:
            evals, zeros = [s.evals for s in spectra], [s.zero_modes for s in spectra]
            times = common_times(evals, n_times, zeros)
            if shared_range(evals, zeros) is None:
                self.warning = ("the shapes' time ranges do not overlap (very different sizes?): "
                                "the first shape's times are used and cross-shape distances mean "
                                "little; scale the meshes alike")
        self._mirroring = True
        try:
            for m, s in zip(self.members, spectra, strict=True):
                m.set_spectrum(s, times)
        finally:
            self._mirroring = False
        self.source = 0
        for what in ("t_range", "t", "view"):  # whatever the first member was set to meanwhile
            self._mirror(0, what)
        self._update_references()

    # ------------------------------------------------------------------------ picks
    def pick(self, shape: int, vertex: int, add: bool = False) -> None:
        """Pick ``vertex`` on member ``shape``; pins (``add``) only on the shape that is the source."""
        self.members[shape].pick(vertex, add=add and shape == self.source)

    def _on_member_picks(self, i: int) -> None:
        if self._mirroring:
            return
        self.source = i
        self._update_references()

    def _update_references(self) -> None:
        """The source's signature becomes every other member's reference; mark their best matches."""
        src = self.members[self.source]
        if not self.ready:
            self.picks_changed.emit()
            return
        row = src.signatures.scaled[src.picks[0]]
        for i, m in enumerate(self.members):
            m.reference = None if i == self.source else row
            m.reference_distance = None
            if i != self.source:
                best, m.reference_distance = m.best_match()
                m.picks = [best]
        self.picks_changed.emit()

    def matched_vertex(self, shape: int) -> int:
        return self.members[shape].picks[0]

    # ------------------------------------------------------------------------ mirroring
    def _mirror(self, i: int, what: str) -> None:
        if self._mirroring:
            return
        src = self.members[i]
        self._mirroring = True
        try:
            for m in self.members:
                if m is src or not m.ready:
                    continue
                if what == "t_range":
                    m.set_t_range(*src.t_range)
                elif what == "t":
                    m.set_t(src.t)
                else:
                    m.set_view(src.view, scaled=src.scaled, log_colour=src.log_colour,
                               threshold=src.threshold, eigen_index=src.eigen_index)
        finally:
            self._mirroring = False
        if what == "t_range" and len(self) > 1 and self.ready:
            self._update_references()  # the best match depends on the window

    # ------------------------------------------------------------------------ session files
    def to_state(self, camera: dict | None = None) -> dict:
        """The first member's state (times, view, colours) plus every shape and the source's picks."""
        state = self.members[0].to_state(camera)
        if len(self) > 1:
            src = self.members[self.source]
            state["shapes"] = [m.source_name() for m in self.members]
            state["source"] = self.source
            state["picks"] = [src.file_id(p) for p in src.picks]
        return state

    def apply_state(self, state: dict) -> None:
        """Restore a :meth:`to_state` (spectra already set on the same shapes)."""
        source = int(state.get("source", 0))
        first = dict(state)
        if source:
            first.pop("picks", None)
        self.members[0].apply_state(first)
        if source and state.get("picks") and 0 <= source < len(self):
            m = self.members[source]
            (v,) = m.mesh.to_clean_ids(state["picks"][:1])
            self.pick(source, int(v))

    # ------------------------------------------------------------------------ plot and panel
    def curves(self) -> list[tuple[str, str, np.ndarray]]:
        """(label, colour, scaled HKS · area over all times) for the plot.

        One shape: its pins in their pick colours. Several: the source's pick and every other
        shape's best match, each in its shape's colour.
        """
        if len(self) == 1:
            m = self.members[0]
            return [(f"#{m.file_id(v)}", m.pick_colour(i), y) for i, (v, y) in enumerate(m.curves())]
        out = []
        order = [self.source] + [i for i in range(len(self)) if i != self.source]
        for i in order:
            m = self.members[i]
            v = m.picks[0]
            tag = "pick" if i == self.source else "best match"
            out.append((f"{m.mesh.name} #{m.file_id(v)} ({tag})", SHAPE_COLOURS[i],
                        m.signatures.scaled[v] * m.signatures.area))
        return out

    def _feature_points(self, i: int, t: float) -> np.ndarray:
        """Member i's feature points at t, kept until t or its spectrum changes (the panel asks
        again at every move of the range slider, which does not change them)."""
        m = self.members[i]
        hit = self._features.get(i)
        if hit is None or hit[0] is not m.signatures or hit[1] != t:
            hit = (m.signatures, t, analysis.feature_points(m.mesh, m.signatures.at(t)))
            self._features[i] = hit
        return hit[2]

    def feature_embedding(self, t: float | None = None,
                          t_range: tuple[float, float] | None = None) -> Embedding:
        """Feature points of every shape (2-ring maxima of kₜ at a large t, §5.1) and their classical
        MDS embedding by d[t1,t2] (Figs. 9b–c, 10)."""
        first = self.members[0]
        times = first.times
        t = analysis.feature_time(times) if t is None else t
        t1, t2 = first.t_range if t_range is None else t_range
        rows, shape, vertex = [], [], []
        for i, m in enumerate(self.members):
            ids = self._feature_points(i, t)
            w = m.signatures.window(t1, t2)
            rows.append(m.signatures.scaled[ids, w] * m.signatures.area)
            shape += [i] * len(ids)
            vertex += list(ids)
        sig = np.concatenate(rows) if rows else np.zeros((0, 1))
        step = first.signatures.log_step
        pts = analysis.classical_mds(analysis.signature_distances(sig, step)) if len(sig) > 1 \
            else np.zeros((len(sig), 2))
        return Embedding(pts, np.array(shape, np.int64), np.array(vertex, np.int64), t, (t1, t2))
