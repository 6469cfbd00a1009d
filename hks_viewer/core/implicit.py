"""Closed surfaces from implicit functions: capsules blended by a smooth minimum, meshed by surface nets.

The demo shapes (the paper's Fig. 5 bar, the articulated creature) are unions of capsules. A signed
distance-like function f (negative inside) is sampled on a grid; *naive surface nets* put one vertex
in every grid cell the surface crosses (the mean of the cell's edge crossings) and one quad across
every crossed grid edge. The vertices are then pulled onto f = 0 by Newton steps and relaxed along
the surface so that the triangles are close to equilateral. Everything is vectorised and
deterministic: the same parameters give the same arrays on every machine.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

Field = Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True)
class Capsule:
    """The points within ``radius`` of the segment a–b."""

    a: tuple[float, float, float]
    b: tuple[float, float, float]
    radius: float

    def distance(self, p: np.ndarray) -> np.ndarray:
        a, b = np.asarray(self.a, float), np.asarray(self.b, float)
        ab = b - a
        s = np.clip(((p - a) @ ab) / max(float(ab @ ab), 1e-300), 0.0, 1.0)
        return np.linalg.norm(p - (a + s[:, None] * ab), axis=1) - self.radius


def smooth_union(values: Sequence[np.ndarray], blend: float) -> np.ndarray:
    """Polynomial smooth minimum of several fields (fillets of size ~``blend`` where they meet)."""
    out = values[0]
    for v in values[1:]:
        h = np.maximum(blend - np.abs(out - v), 0.0) / blend
        out = np.minimum(out, v) - h * h * blend / 4.0
    return out


def capsule_field(capsules: Sequence[Capsule], blend: float) -> Field:
    return lambda p: smooth_union([c.distance(p) for c in capsules], blend)


def nearest_capsule(capsules: Sequence[Capsule], points: np.ndarray) -> np.ndarray:
    """For each point, the index of the capsule whose surface is nearest (the part it belongs to)."""
    return np.argmin(np.stack([c.distance(points) for c in capsules], axis=1), axis=1)


def _grid_axes(lo: np.ndarray, hi: np.ndarray, spacing: float) -> list[np.ndarray]:
    counts = np.ceil((hi - lo) / spacing).astype(int) + 3
    return [lo[i] - spacing + spacing * np.arange(counts[i]) for i in range(3)]


def surface_nets(field: Field, lo: Sequence[float], hi: Sequence[float],
                 spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """Triangle mesh of {f = 0} inside the box [lo, hi] (f must be positive on the box's border)."""
    axes = _grid_axes(np.asarray(lo, float), np.asarray(hi, float), spacing)
    shape = tuple(len(a) for a in axes)
    gx, gy, gz = np.meshgrid(*axes, indexing="ij")
    values = field(np.stack([gx.ravel(), gy.ravel(), gz.ravel()], 1)).reshape(shape)
    values = np.where(values == 0.0, 1e-12, values)  # no vertex exactly on the surface
    inside = values < 0
    origin = np.array([a[0] for a in axes])
    cells = tuple(s - 1 for s in shape)

    # Edge crossings along each axis, accumulated into the (up to 4) cells around each edge.
    total = np.zeros(cells + (3,))
    count = np.zeros(cells)
    for axis in range(3):
        lo_sl = [slice(None)] * 3
        hi_sl = [slice(None)] * 3
        lo_sl[axis], hi_sl[axis] = slice(0, -1), slice(1, None)
        v0, v1 = values[tuple(lo_sl)], values[tuple(hi_sl)]
        crossed = (v0 < 0) != (v1 < 0)
        frac = np.where(crossed, v0 / np.where(crossed, v0 - v1, 1.0), 0.0)
        idx = np.indices(crossed.shape).astype(float)
        idx[axis] += frac
        pos = np.moveaxis(idx, 0, -1) * spacing + origin
        others = [a for a in range(3) if a != axis]
        for d0 in (0, 1):
            for d1 in (0, 1):
                sl = [slice(None)] * 3
                sl[others[0]] = slice(d0, d0 + cells[others[0]])
                sl[others[1]] = slice(d1, d1 + cells[others[1]])
                c = crossed[tuple(sl)]
                total += np.where(c[..., None], pos[tuple(sl)], 0.0)
                count += c
    active = count > 0
    cell_id = np.full(cells, -1, np.int64)
    cell_id[active] = np.arange(int(active.sum()))
    vertices = total[active] / count[active][:, None]

    quads = []
    for axis in range(3):
        o1, o2 = (axis + 1) % 3, (axis + 2) % 3  # (o1, o2, axis) is right-handed
        lo_sl = [slice(None)] * 3
        hi_sl = [slice(None)] * 3
        lo_sl[axis], hi_sl[axis] = slice(0, -1), slice(1, None)
        crossed = inside[tuple(lo_sl)] != inside[tuple(hi_sl)]
        starts_inside = inside[tuple(lo_sl)]
        # Only edges with four cells around them (the field is positive on the border anyway).
        border = np.zeros(crossed.shape, bool)
        for o in (o1, o2):
            sl = [slice(None)] * 3
            sl[o] = 0
            border[tuple(sl)] = True
            sl[o] = -1
            border[tuple(sl)] = True
        e = np.argwhere(crossed & ~border)
        flip = starts_inside[tuple(e.T)]

        def cell(d1: int, d2: int, e=e, o1=o1, o2=o2) -> np.ndarray:
            c = e.copy()
            c[:, o1] -= d1
            c[:, o2] -= d2
            return cell_id[tuple(c.T)]

        q = np.stack([cell(1, 1), cell(0, 1), cell(0, 0), cell(1, 0)], 1)
        q[~flip] = q[~flip][:, ::-1]  # outward normal along +axis when leaving the inside
        quads.append(q)
    quads = np.concatenate(quads)
    return vertices, _split_quads(vertices, quads)


def _split_quads(v: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Two triangles per quad, cut along the shorter diagonal."""
    d02 = np.linalg.norm(v[q[:, 0]] - v[q[:, 2]], axis=1)
    d13 = np.linalg.norm(v[q[:, 1]] - v[q[:, 3]], axis=1)
    short02 = d02 <= d13
    t_a = np.where(short02[:, None], q[:, [0, 1, 2]], q[:, [0, 1, 3]])
    t_b = np.where(short02[:, None], q[:, [0, 2, 3]], q[:, [1, 2, 3]])
    return np.concatenate([t_a, t_b])


def project(field: Field, points: np.ndarray, step: float, iterations: int = 4) -> np.ndarray:
    """Newton steps toward f = 0 along the finite-difference gradient."""
    p = points.copy()
    eye = np.eye(3) * step
    for _ in range(iterations):
        f = field(p)
        g = np.stack([(field(p + eye[i]) - field(p - eye[i])) / (2 * step) for i in range(3)], 1)
        p -= (f / np.maximum((g * g).sum(axis=1), 1e-12))[:, None] * g
    return p


def relax(field: Field, vertices: np.ndarray, faces: np.ndarray, step: float,
          rounds: int = 6, weight: float = 0.5) -> np.ndarray:
    """Move every vertex toward the mean of its neighbours, then back onto the surface."""
    n = len(vertices)
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    adj = sp.coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(n, n)).tocsr()
    adj = ((adj + adj.T) > 0).astype(float)
    degree = np.asarray(adj.sum(axis=1)).ravel()
    v = vertices
    for _ in range(rounds):
        mean = (adj @ v) / degree[:, None]
        v = project(field, v + weight * (mean - v), step, iterations=3)
    return v


def mesh_implicit(field: Field, lo: Sequence[float], hi: Sequence[float],
                  spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """Surface nets, projection onto f = 0 and relaxation: a clean closed triangle mesh."""
    v, f = surface_nets(field, lo, hi, spacing)
    v = project(field, v, 0.05 * spacing)
    return relax(field, v, f, 0.05 * spacing), f
