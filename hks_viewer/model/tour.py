"""The guided tour: the paper's storyline (Figs. 1 → 2 → 3 → 6 → 7 → 9) as steps on the Fig. 5 bar.

A step says which view to show, which of the bar's four marked points to pick, and where t and
[t1, t2] sit, as positions along log t between tmin (0) and tmax (1), so that a step means the
same on any spectrum. :func:`apply_step` sets a session to it; the window only shows the text.
"""

from __future__ import annotations

from dataclasses import dataclass

from hks_viewer.core.analysis import DEFAULT_MATCH_THRESHOLD
from hks_viewer.core.shapes import fig5_points
from hks_viewer.core.signature import log_position
from hks_viewer.model.session import Session

TOUR_SHAPE = "fig5_bar"


@dataclass(frozen=True)
class TourStep:
    title: str
    text: str
    view: str
    picks: tuple[int, ...] = (0,)  # indices into the bar's four marked points
    t: float = 0.25  # position along log t
    t_range: tuple[float, float] = (0.0, 0.5)
    scaled: bool = False
    threshold: float = DEFAULT_MATCH_THRESHOLD


TOUR = (
    TourStep("Fig. 1 — one curve per point",
             "Four points are pinned: the tips of two identical protrusions (red, blue), the tip of "
             "a longer one (green) and the end of the bar (purple). The plot shows their scaled HKS "
             "over log t: the tips agree at small t and separate at large t, once the heat has felt "
             "where each protrusion stands.", "hks", picks=(0, 1, 2, 3), t=0.15, scaled=True),
    TourStep("Fig. 2 — heat spreads from a point",
             "The colour is k_t(x, ·), the heat at time t from a unit source at the red tip. At "
             "small t it stays near the source, so only a small neighbourhood matters (the HKS is "
             "multi-scale). Press Play to watch it spread.", "heat", t=0.3),
    TourStep("Fig. 3 — small t sees curvature",
             "At a small t, k_t(x,x) ≈ (4πt)⁻¹(1 + K t/3): it is high where the Gaussian curvature "
             "is positive (the round tips and the bar's ends) and low in the saddles where the "
             "protrusions meet the bar.", "hks", t=0.05),
    TourStep("Fig. 6 — distance at small scales",
             "The colour is d[t1,t2] from the red tip, with t1 and t2 both small: every protrusion "
             "tip looks alike (dark), because their small neighbourhoods are isometric.",
             "similarity", t_range=(0.0, 0.15)),
    TourStep("Fig. 6 — distance over all scales",
             "Now t2 is large: only the tip whose whole surroundings resemble the red one's stays "
             "dark. Drag the right handle of the range slider back and forth to see the change.",
             "similarity", t_range=(0.0, 1.0)),
    TourStep("Fig. 7 — matches at small scales",
             "Highlighted vertices are within the threshold of the red tip over the small scales: "
             "all three protrusion tips match.", "matches", t_range=(0.0, 0.15)),
    TourStep("Fig. 7 — matches at middle scales",
             "Widen the window and the longer protrusion drops out: its tip differs once the heat "
             "reaches the base of the shorter ones. The identical protrusion still matches.",
             "matches", t_range=(0.0, 0.4)),
    TourStep("Fig. 7 — matches over all scales",
             "Over all scales only the red tip itself is left: the identical protrusion stands "
             "elsewhere on the bar, and at large t the heat feels that.", "matches",
             t_range=(0.0, 1.0)),
    TourStep("Fig. 9 — feature points",
             "Spheres mark the vertices whose k_t(x,x) beats every vertex in their 2-ring at a large "
             "t: the tips and the bar's ends. The Features panel embeds them by their signatures "
             "(classical MDS); click a dot to find its vertex.", "features", t=0.75),
)


def apply_step(session: Session, step: TourStep) -> None:
    """Set picks, t, [t1, t2] and view of a session showing the tour shape to ``step``."""
    if not session.ready:
        raise ValueError("the tour needs a computed spectrum")
    points = fig5_points(session.mesh.vertices)
    session.picks = [int(points[i]) for i in step.picks]
    session.picks_changed.emit()
    times = session.times
    session.set_t_range(log_position(times, step.t_range[0]), log_position(times, step.t_range[1]))
    session.set_t(log_position(times, step.t))
    session.set_view(step.view, scaled=step.scaled, threshold=step.threshold)
