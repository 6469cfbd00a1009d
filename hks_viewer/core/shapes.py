"""Procedural shapes made by our own code: analytic test surfaces and the demo shapes in ``assets/``.

Deterministic: the same call gives the same arrays on every machine. ``python -m
hks_viewer.core.shapes`` rewrites the demo files in ``assets/``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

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


DEMO_SHAPES = {
    "spiky_blob": lambda: spiky_blob(6, 5),
    "sphere": lambda: icosphere(4),
}


def demo_mesh(name: str = "spiky_blob") -> Mesh:
    """A demo shape as a cleaned mesh (from ``assets/`` if the file is there, else made now)."""
    if name not in DEMO_SHAPES:
        raise ValueError(f"unknown demo shape {name!r}; choose from {', '.join(DEMO_SHAPES)}")
    v, f = DEMO_SHAPES[name]()
    return clean_mesh(v, f, name=name)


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
