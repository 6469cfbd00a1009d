"""Procedural shapes made by our own code: analytic test surfaces and the demo shapes in ``assets/``.

Deterministic: the same call gives the same arrays on every machine. ``python -m
hks_viewer.core.shapes`` rewrites the demo files in ``assets/``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from hks_viewer.core.implicit import Capsule, capsule_field, mesh_implicit, nearest_capsule
from hks_viewer.core.mesh import Mesh, clean_mesh

ASSETS = Path(__file__).resolve().parents[2] / "assets"


def icosphere(subdivisions: int = 5, radius: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Subdivided icosahedron on the sphere: 10·4^s + 2 vertices (s = 5: 10,242)."""
    t = (1.0 + 5**0.5) / 2.0
    v = np.array([[-1, t, 0], [1, t, 0], [-1, -t, 0], [1, -t, 0], [0, -1, t], [0, 1, t],
                  [0, -1, -t], [0, 1, -t], [t, 0, -1], [t, 0, 1], [-t, 0, -1], [-t, 0, 1]], float)
    f = np.array([[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9],
                  [5, 11, 4], [11, 10, 2], [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2],
                  [3, 2, 6], [3, 6, 8], [3, 8, 9], [4, 9, 5], [2, 4, 11], [6, 2, 10],
                  [8, 6, 7], [9, 8, 1]])
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    for _ in range(subdivisions):
        e = np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1)
        uniq, inv = np.unique(e, axis=0, return_inverse=True)
        inv = inv.ravel()
        mid = v[uniq].mean(axis=1)
        mid /= np.linalg.norm(mid, axis=1, keepdims=True)
        m = len(f)
        a, b, c = (inv[i * m:(i + 1) * m] + len(v) for i in range(3))  # midpoints of 01, 12, 20
        f = np.concatenate([np.stack([f[:, 0], a, c], 1), np.stack([f[:, 1], b, a], 1),
                            np.stack([f[:, 2], c, b], 1), np.stack([a, b, c], 1)])
        v = np.concatenate([v, mid])
    return v * radius, f


def grid(nx: int, ny: int, width: float = 1.0, height: float = 1.0,
         jitter: float = 0.0, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """A flat [0, width] × [0, height] rectangle in the z = 0 plane, (nx+1)(ny+1) vertices.

    Diagonals alternate so that the triangulation has no preferred direction. ``jitter`` moves
    interior vertices by that fraction of a cell (a second triangulation of the same surface).
    """
    x, y = np.meshgrid(np.linspace(0, width, nx + 1), np.linspace(0, height, ny + 1), indexing="ij")
    if jitter:
        rng = np.random.default_rng(seed)
        inner = (x > 0) & (x < width) & (y > 0) & (y < height)
        x = x + inner * rng.uniform(-jitter, jitter, x.shape) * width / nx
        y = y + inner * rng.uniform(-jitter, jitter, y.shape) * height / ny
    v = np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], 1)
    idx = np.arange((nx + 1) * (ny + 1)).reshape(nx + 1, ny + 1)
    a, b, c, d = idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]
    flip = ((np.arange(nx)[:, None] + np.arange(ny)[None, :]) % 2).astype(bool)
    t1 = np.where(flip[..., None], np.stack([a, b, d], -1), np.stack([a, b, c], -1))
    t2 = np.where(flip[..., None], np.stack([b, c, d], -1), np.stack([a, c, d], -1))
    return v, np.concatenate([t1.reshape(-1, 3), t2.reshape(-1, 3)])


def roll_into_cylinder(vertices: np.ndarray, radius: float) -> np.ndarray:
    """Bend a flat sheet (z = 0) isometrically around a cylinder of the given radius (x → arc)."""
    x, y = vertices[:, 0], vertices[:, 1]
    theta = x / radius
    return np.stack([radius * np.sin(theta), y, radius * (1.0 - np.cos(theta))], 1)


def fibonacci_directions(n: int) -> np.ndarray:
    """n nearly evenly spread unit vectors."""
    i = np.arange(n) + 0.5
    phi = np.arccos(1 - 2 * i / n)
    theta = np.pi * (1 + 5**0.5) * i
    return np.stack([np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)], 1)


def spiky_blob(n_spikes: int = 6, subdivisions: int = 5, length: float = 1.2,
               width: float = 0.35) -> tuple[np.ndarray, np.ndarray]:
    """A sphere with ``n_spikes`` smooth protrusions along evenly spread directions.

    Its HKS features at large t are the protrusion tips (paper §5.1).
    """
    v, f = icosphere(subdivisions)
    dirs = fibonacci_directions(n_spikes)
    cosang = v @ dirs.T  # (n, N)
    ang = np.arccos(np.clip(cosang, -1, 1))
    r = 1.0 + length * np.exp(-((ang / width) ** 2)).sum(axis=1)
    return v * r[:, None], f


def tip_vertices(n_spikes: int = 6, subdivisions: int = 5) -> np.ndarray:
    """The vertex of :func:`spiky_blob` nearest each protrusion's axis."""
    v, _ = icosphere(subdivisions)
    return np.argmax(v @ fibonacci_directions(n_spikes).T, axis=0)


# ------------------------------------------------------------------ the paper's Fig. 5 bar
#: A horizontal bar with three upright protrusions: two identical ones (one near the bar's end, one
#: in the middle) and a longer one. Their tips have isometric neighbourhoods at small scales; at
#: larger scales the heat feels where on the bar each protrusion stands and how long it is.
BAR_CAPSULES = (
    Capsule((-4.0, 0.0, 0.0), (4.0, 0.0, 0.0), 0.5),
    Capsule((-3.0, 0.0, 0.0), (-3.0, 0.0, 1.5), 0.25),
    Capsule((0.0, 0.0, 0.0), (0.0, 0.0, 1.5), 0.25),
    Capsule((2.5, 0.0, 0.0), (2.5, 0.0, 2.3), 0.25),
)
BAR_BLEND = 0.2


def fig5_bar(spacing: float = 0.07) -> tuple[np.ndarray, np.ndarray]:
    """The synthetic model of the paper's Fig. 5 (about 9,600 vertices)."""
    return mesh_implicit(capsule_field(BAR_CAPSULES, BAR_BLEND), (-4.6, -0.6, -0.6),
                         (4.6, 0.6, 2.6), spacing)


def fig5_points(vertices: np.ndarray) -> np.ndarray:
    """The four marked points of Fig. 5: tips of protrusions 1 (end), 2 (middle), 3 (long) and
    the bar's far end (4)."""
    targets = np.array([BAR_CAPSULES[1].b, BAR_CAPSULES[2].b, BAR_CAPSULES[3].b, (4.0, 0.0, 0.0)])
    targets = targets + np.array([[0, 0, 0.25], [0, 0, 0.25], [0, 0, 0.25], [0.5, 0, 0]])
    return np.array([int(np.argmin(np.linalg.norm(vertices - t, axis=1))) for t in targets])


# ------------------------------------------------------------------ the articulated creature
@dataclass(frozen=True)
class Part:
    """One limb: its capsule (a = joint end) and where along it the bend happens (fractions)."""

    name: str
    capsule: Capsule
    bend: tuple[float, float] = (0.0, 0.0)


#: A four-legged creature whose parts all differ (legs of four lengths, a head on a neck, a thin
#: tail), so that each part can be told from the others by its signature; no mirror symmetry.
CREATURE_PARTS = (
    Part("body", Capsule((-1.0, 0.0, 0.0), (1.0, 0.0, 0.0), 0.42)),
    Part("neck", Capsule((0.85, 0.0, 0.1), (1.45, 0.0, 0.8), 0.17), (0.5, 0.9)),
    Part("head", Capsule((1.42, 0.0, 0.86), (1.9, 0.0, 0.72), 0.24)),
    Part("tail", Capsule((-0.95, 0.0, 0.08), (-2.15, 0.0, 0.5), 0.09), (0.45, 0.8)),
    Part("front_left", Capsule((0.72, 0.22, -0.2), (0.78, 0.32, -1.3), 0.13), (0.4, 0.7)),
    Part("front_right", Capsule((0.72, -0.22, -0.2), (0.78, -0.32, -1.05), 0.13), (0.4, 0.7)),
    Part("back_left", Capsule((-0.72, 0.22, -0.2), (-0.8, 0.32, -1.15), 0.15), (0.4, 0.7)),
    Part("back_right", Capsule((-0.72, -0.22, -0.2), (-0.8, -0.32, -1.45), 0.15), (0.4, 0.7)),
)
CREATURE_BLEND = 0.15
_Y, _Z = (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)
#: Pose name -> {part: (bend angle in radians, rotation axis)}; the head follows the neck.
CREATURE_POSES: dict[str, dict[str, tuple[float, tuple[float, float, float]]]] = {
    "rest": {},
    "walk": {"front_left": (0.5, _Y), "back_right": (0.4, _Y), "front_right": (-0.4, _Y),
             "back_left": (-0.5, _Y), "tail": (0.6, _Z), "neck": (0.45, _Z)},
    "graze": {"front_left": (-0.45, _Y), "front_right": (0.35, _Y), "back_left": (0.3, _Y),
              "back_right": (-0.3, _Y), "neck": (0.9, _Y), "tail": (-0.5, _Y)},
    "sit": {"back_left": (0.8, _Y), "back_right": (0.7, _Y), "front_left": (-0.25, _Y),
            "front_right": (-0.3, _Y), "neck": (-0.6, _Z), "tail": (-0.7, _Z)},
}


def _creature_capsules() -> list[Capsule]:
    return [p.capsule for p in CREATURE_PARTS]


def creature_rest(spacing: float = 0.045) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rest mesh of the creature and the part index of each vertex (about 8,000 vertices)."""
    caps = _creature_capsules()
    v, f = mesh_implicit(capsule_field(caps, CREATURE_BLEND), (-2.3, -0.6, -1.65),
                         (2.2, 0.6, 1.2), spacing)
    return v, f, nearest_capsule(caps, v)


def _rotation(axis: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """Rotation matrices (m, 3, 3) about one unit axis by m angles (Rodrigues)."""
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    s, c = np.sin(angles)[:, None, None], np.cos(angles)[:, None, None]
    return np.eye(3) + s * k + (1 - c) * (k @ k)


def pose_creature(vertices: np.ndarray, parts: np.ndarray, pose: str) -> np.ndarray:
    """Bend the rest mesh into ``pose``: a skinning deformation, one connectivity for every pose.

    Each limb turns about a pivot on its axis; the angle ramps smoothly (smoothstep) from 0 to the
    pose's angle over the limb's bend interval, so the surface stays connected and nearly isometric
    away from the joints.
    """
    if pose not in CREATURE_POSES:
        raise ValueError(f"unknown pose {pose!r}; choose from {', '.join(CREATURE_POSES)}")
    out = vertices.copy()
    names = [p.name for p in CREATURE_PARTS]
    for name, (angle, axis) in CREATURE_POSES[pose].items():
        i = names.index(name)
        part = CREATURE_PARTS[i]
        members = parts == i
        if name == "neck":  # the head rides on the neck's end
            members |= parts == names.index("head")
        a, b = np.asarray(part.capsule.a), np.asarray(part.capsule.b)
        length = float(np.linalg.norm(b - a))
        d = (b - a) / length
        s0, s1 = part.bend
        pivot = a + s0 * length * d
        p = out[members]
        s = ((p - a) @ d) / length
        w = np.clip((s - s0) / (s1 - s0), 0.0, 1.0)
        w = w * w * (3 - 2 * w)
        rot = _rotation(np.asarray(axis, float) / np.linalg.norm(axis), angle * w)
        out[members] = pivot + np.einsum("mij,mj->mi", rot, p - pivot)
    return out


def creature(pose: str = "rest") -> tuple[np.ndarray, np.ndarray]:
    v, f, parts = creature_rest()
    return pose_creature(v, parts, pose), f


def creature_parts() -> tuple[str, ...]:
    return tuple(p.name for p in CREATURE_PARTS)


def _rectangle() -> tuple[np.ndarray, np.ndarray]:
    return grid(60, 40, 1.5, 1.0)


# ------------------------------------------------------------------ the demo shapes in assets/
DEMO_SHAPES: dict[str, Callable[[], tuple[np.ndarray, np.ndarray]]] = {
    "spiky_blob": lambda: spiky_blob(6, 5),
    "fig5_bar": fig5_bar,
    **{f"creature_{pose}": (lambda pose=pose: creature(pose)) for pose in CREATURE_POSES},
    "sphere": lambda: icosphere(4),
    "rectangle": _rectangle,
}
#: Sets of shapes opened side by side (one connectivity: vertex i corresponds across them).
DEMO_SETS = {"creature": tuple(f"creature_{pose}" for pose in CREATURE_POSES)}


def demo_mesh(name: str = "spiky_blob") -> Mesh:
    """A demo shape as a cleaned mesh (from ``assets/`` if the file is there, else made now)."""
    if name not in DEMO_SHAPES:
        raise ValueError(f"unknown demo shape {name!r}; choose from {', '.join(DEMO_SHAPES)}")
    path = ASSETS / f"{name}.ply"
    if path.is_file():
        from hks_viewer.core.mesh import load_mesh

        return replace(load_mesh(path), name=name)
    v, f = DEMO_SHAPES[name]()
    return clean_mesh(v, f, name=name)


def demo_set(name: str) -> list[Mesh]:
    """The meshes of a demo set (e.g. the creature's poses), in order."""
    if name not in DEMO_SETS:
        raise ValueError(f"unknown demo set {name!r}; choose from {', '.join(DEMO_SETS)}")
    return [demo_mesh(n) for n in DEMO_SETS[name]]


def write_assets(folder: Path = ASSETS) -> list[Path]:
    """Write every demo shape as a binary PLY into ``folder``."""
    import trimesh

    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for name, make in DEMO_SHAPES.items():
        v, f = make()
        path = folder / f"{name}.ply"
        trimesh.Trimesh(v, f, process=False).export(path)
        out.append(path)
    return out


if __name__ == "__main__":
    for p in write_assets():
        print(p)
