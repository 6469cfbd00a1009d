"""Mesh input: read any format trimesh reads, clean it, and keep a map back to the file's vertex ids.

Cleaning welds vertices at identical positions (OBJ texture seams split them), drops faces that
repeat a vertex or have no area, drops duplicate faces and unreferenced vertices. Every vertex id a
user sees or exports is the *file's* id: :attr:`Mesh.file_index` and :attr:`Mesh.file_to_clean`
translate between the two numberings.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hks_viewer.core.errors import MeshError

#: Faces whose area is below this fraction of the squared median edge length count as degenerate.
DEGENERATE_AREA_RATIO = 1e-10


@dataclass(frozen=True)
class Mesh:
    """A cleaned triangle mesh (or a point cloud when ``faces`` is empty).

    vertices : (n, 3) float64
    faces : (m, 3) int64, indices into ``vertices``; (0, 3) for a point cloud
    file_index : (n,) int64, the file's vertex id of each vertex (its first occurrence)
    file_to_clean : (n_file,) int64, our vertex of each file vertex, -1 where it was removed
    """

    vertices: np.ndarray
    faces: np.ndarray
    file_index: np.ndarray
    file_to_clean: np.ndarray
    name: str = "mesh"
    source: str | None = None
    repairs: tuple[str, ...] = field(default_factory=tuple)

    @property
    def n_vertices(self) -> int:
        return int(self.vertices.shape[0])

    @property
    def n_faces(self) -> int:
        return int(self.faces.shape[0])

    @property
    def n_file_vertices(self) -> int:
        return int(self.file_to_clean.shape[0])

    @property
    def is_point_cloud(self) -> bool:
        return self.n_faces == 0

    def to_clean_ids(self, file_ids: np.ndarray | list[int] | int) -> np.ndarray:
        """Our vertex indices of the given file vertex ids; raises MeshError for removed/unknown ids."""
        ids = np.atleast_1d(np.asarray(file_ids, dtype=np.int64))
        bad = (ids < 0) | (ids >= self.n_file_vertices)
        if bad.any():
            raise MeshError(
                f"vertex {int(ids[bad][0])} does not exist: the file has "
                f"{self.n_file_vertices} vertices (ids 0..{self.n_file_vertices - 1})"
            )
        clean = self.file_to_clean[ids]
        if (clean < 0).any():
            raise MeshError(
                f"vertex {int(ids[clean < 0][0])} was removed when cleaning the mesh "
                "(unreferenced, NaN or in a dropped piece)"
            )
        return clean

    def to_file_rows(self, values: np.ndarray, fill: float = 0.0) -> np.ndarray:
        """Scatter per-vertex ``values`` (n, ...) to the file's numbering (n_file, ...).

        Welded duplicates get copies of their vertex's value; removed vertices get ``fill``.
        """
        values = np.asarray(values)
        if self.n_file_vertices == self.n_vertices and np.array_equal(self.file_to_clean,
                                                                      np.arange(self.n_vertices)):
            return values  # nothing was removed or welded: the numberings agree
        out = np.full((self.n_file_vertices, *values.shape[1:]), fill, dtype=values.dtype)
        ok = self.file_to_clean >= 0
        out[ok] = values[self.file_to_clean[ok]]
        return out

    def face_areas(self) -> np.ndarray:
        """Area of each face, (m,)."""
        return triangle_areas(self.vertices, self.faces)

    def area(self) -> float:
        return float(self.face_areas().sum())

    def mean_edge_length(self) -> float:
        if self.is_point_cloud:
            raise MeshError("a point cloud has no edges")
        e = unique_edges(self.faces)
        return float(np.linalg.norm(self.vertices[e[:, 0]] - self.vertices[e[:, 1]], axis=1).mean())


def triangle_areas(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Area of each triangle, (m,)."""
    if len(faces) == 0:
        return np.zeros(0)
    p0, p1, p2 = (vertices[faces[:, i]] for i in range(3))
    return 0.5 * np.linalg.norm(np.cross(p1 - p0, p2 - p0), axis=1)


def unique_rows(a: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Like ``np.unique(a, axis=0, return_index=True, return_inverse=True)`` for a 2-D array, by
    lexsort (several times faster). Returns (unique rows, first index of each, inverse)."""
    a = np.asarray(a)
    if len(a) == 0:
        return a, np.zeros(0, np.int64), np.zeros(0, np.int64)
    order = np.lexsort(a.T[::-1])
    sorted_rows = a[order]
    new = np.ones(len(a), bool)
    new[1:] = (sorted_rows[1:] != sorted_rows[:-1]).any(axis=1)
    group = np.cumsum(new) - 1
    inverse = np.empty(len(a), np.int64)
    inverse[order] = group
    first = np.full(int(group[-1]) + 1, len(a), np.int64)
    np.minimum.at(first, group, order)
    return sorted_rows[new], first, inverse


def unique_edges(faces: np.ndarray) -> np.ndarray:
    """The undirected edges of a triangle list, (e, 2) with e[:, 0] < e[:, 1]."""
    half = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    return unique_rows(np.sort(half, axis=1))[0]


# --------------------------------------------------------------------------------------- reading


def _read_obj(path: Path) -> tuple[np.ndarray, np.ndarray, int]:
    """Vertices and triangles of an OBJ in the file's own `v` order (trimesh renumbers on UV seams).

    Returns vertices, triangles and the number of polygons with more than three sides. Files whose
    `v` lines have three numbers and whose faces are all triangles with positive indices (the
    common case) are parsed in bulk by numpy; anything else line by line.
    """
    with open(path, encoding="utf-8", errors="replace") as fh:
        text = fh.read().replace("\\\r\n", " ").replace("\\\n", " ")  # line continuations
    lines = text.splitlines()
    vlines = [ln[2:] for ln in lines if ln.startswith("v ")]
    flines = [ln[2:] for ln in lines if ln.startswith("f ")]
    try:
        vtok = " ".join(vlines).split()
        ftok = re.sub(r"/\S*", "", " ".join(flines)).split()
        if len(vtok) == 3 * len(vlines) and len(ftok) == 3 * len(flines) and "-" not in "".join(ftok):
            vertices = np.array(vtok, dtype=np.float64).reshape(-1, 3)
            faces = np.array(ftok, dtype=np.int64).reshape(-1, 3) - 1
            return vertices, faces, 0
    except ValueError:
        pass  # odd content: the careful parser below says what is wrong
    verts: list[list[str]] = []
    tris: list[tuple[int, int, int]] = []
    n_polygons = 0
    for line in lines:
        if line.startswith("v "):
            verts.append(line.split()[1:4])
        elif line.startswith("f "):
            idx = []
            for tok in line.split()[1:]:
                i = int(tok.split("/", 1)[0])
                idx.append(i - 1 if i > 0 else len(verts) + i)
            if len(idx) < 3:
                continue
            if len(idx) > 3:
                n_polygons += 1
            tris.extend((idx[0], idx[j], idx[j + 1]) for j in range(1, len(idx) - 1))
    if any(len(v) < 3 for v in verts):
        raise MeshError("a 'v' line has fewer than three coordinates")
    vertices = np.array(verts, dtype=np.float64).reshape(-1, 3)
    faces = np.array(tris, dtype=np.int64).reshape(-1, 3)
    return vertices, faces, n_polygons


def _read_with_trimesh(path: Path) -> tuple[np.ndarray, np.ndarray]:
    import trimesh

    loaded = trimesh.load(str(path), process=False)
    if isinstance(loaded, trimesh.Scene):
        geoms = list(loaded.dump()) if loaded.geometry else []
        meshes = [g for g in geoms if isinstance(g, trimesh.Trimesh)]
        clouds = [g for g in geoms if isinstance(g, trimesh.PointCloud)]
        if meshes:
            loaded = trimesh.util.concatenate(meshes)
        elif clouds:
            loaded = trimesh.PointCloud(np.concatenate([c.vertices for c in clouds]))
        else:
            raise MeshError("the file holds no mesh and no points")
    if isinstance(loaded, trimesh.Trimesh):
        return np.asarray(loaded.vertices, np.float64), np.asarray(loaded.faces, np.int64)
    if isinstance(loaded, trimesh.PointCloud):
        return np.asarray(loaded.vertices, np.float64), np.zeros((0, 3), np.int64)
    raise MeshError(f"the file holds a {type(loaded).__name__}, not a mesh or a point cloud")


def load_mesh(path: str | os.PathLike) -> Mesh:
    """Read and clean a mesh or point cloud file; every failure is a one-line :class:`MeshError`."""
    path = Path(path)
    if not path.exists():
        raise MeshError(f"{path}: no such file")
    if path.is_dir():
        raise MeshError(f"{path}: is a folder, not a mesh file")
    if path.stat().st_size == 0:
        raise MeshError(f"{path}: the file is empty")
    n_polygons = 0
    try:
        if path.suffix.lower() == ".obj":
            vertices, faces, n_polygons = _read_obj(path)
        else:
            vertices, faces = _read_with_trimesh(path)
    except MeshError as exc:
        raise MeshError(f"{path.name}: {exc}") from None
    except Exception as exc:  # trimesh raises many kinds; the user needs one line
        reason = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise MeshError(f"{path.name}: cannot read this file ({reason[:200]})") from None
    extra = (f"triangulated {n_polygons} polygons",) if n_polygons else ()
    try:
        return clean_mesh(vertices, faces, name=path.stem, source=str(path), repairs=extra)
    except MeshError as exc:
        raise MeshError(f"{path.name}: {exc}") from None


# -------------------------------------------------------------------------------------- cleaning


def clean_mesh(
    vertices: np.ndarray,
    faces: np.ndarray | None = None,
    name: str = "mesh",
    source: str | None = None,
    repairs: tuple[str, ...] = (),
) -> Mesh:
    """Weld, drop degenerate/duplicate faces and unreferenced vertices; keep the file's numbering.

    vertices : (n_file, 3) ; faces : (m, 3) or None for a point cloud.
    """
    vertices = np.asarray(vertices, dtype=np.float64)
    if vertices.ndim != 2 or vertices.shape[1] != 3 or len(vertices) == 0:
        raise MeshError("the file has no vertices" if vertices.size == 0 else "vertices must be 3-D")
    faces = np.zeros((0, 3), np.int64) if faces is None else np.asarray(faces, dtype=np.int64)
    faces = faces.reshape(-1, 3)
    n_file = len(vertices)
    notes = list(repairs)
    if len(faces) and (faces.min() < 0 or faces.max() >= n_file):
        bad = faces[(faces < 0) | (faces >= n_file)][0]
        raise MeshError(f"a face refers to vertex {bad + 1} but the file has {n_file} vertices")

    finite = np.isfinite(vertices).all(axis=1)
    point_cloud = len(faces) == 0
    if not finite.all():
        referenced = np.zeros(n_file, bool)
        referenced[faces.ravel()] = True
        if point_cloud or (~finite & referenced).any():
            raise MeshError(f"{int((~finite).sum())} vertices have NaN or infinite coordinates")

    # weld exact duplicates, numbering welded vertices in order of first appearance in the file
    ok_idx = np.flatnonzero(finite)
    _, first, inverse = unique_rows(vertices[ok_idx])
    rank = np.empty(len(first), np.int64)
    rank[np.argsort(first, kind="stable")] = np.arange(len(first))
    label = np.full(n_file, -1, np.int64)
    label[ok_idx] = rank[inverse]
    welded = vertices[ok_idx[np.sort(first)]]
    if len(first) < len(ok_idx):
        notes.append(f"welded {len(ok_idx) - len(first)} duplicate vertices")

    if not point_cloud:
        f = label[faces]
        repeated = (f[:, 0] == f[:, 1]) | (f[:, 1] == f[:, 2]) | (f[:, 2] == f[:, 0])
        f = f[~repeated]
        areas = triangle_areas(welded, f)
        edges = unique_edges(f) if len(f) else np.zeros((0, 2), np.int64)
        scale = np.median(np.linalg.norm(welded[edges[:, 0]] - welded[edges[:, 1]], axis=1)) if len(
            edges
        ) else 0.0
        flat = areas <= DEGENERATE_AREA_RATIO * scale**2
        f = f[~flat]
        if repeated.sum() + flat.sum():
            notes.append(f"dropped {int(repeated.sum() + flat.sum())} degenerate faces")
        _, keep, _ = unique_rows(np.sort(f, axis=1))
        if len(keep) < len(f):
            notes.append(f"dropped {len(f) - len(keep)} duplicate faces")
        f = f[np.sort(keep)]
        if len(f) == 0:
            raise MeshError("no face is left: every face is degenerate (zero area)")
        used = np.zeros(len(welded), bool)
        used[f.ravel()] = True
    else:
        f = np.zeros((0, 3), np.int64)
        used = np.ones(len(welded), bool)

    compact = np.full(len(welded), -1, np.int64)
    compact[used] = np.arange(int(used.sum()))
    n_unused = int((~used).sum())
    if n_unused:
        notes.append(f"dropped {n_unused} unreferenced vertices")
    if (~finite).any():
        notes.append(f"dropped {int((~finite).sum())} unreferenced vertices with NaN coordinates")
    file_to_clean = np.where(label >= 0, compact[np.maximum(label, 0)], -1)
    file_index = ok_idx[np.sort(first)][used]
    return Mesh(
        vertices=np.ascontiguousarray(welded[used]),
        faces=np.ascontiguousarray(compact[f]),
        file_index=file_index.astype(np.int64),
        file_to_clean=file_to_clean.astype(np.int64),
        name=name,
        source=source,
        repairs=tuple(notes),
    )


def submesh(mesh: Mesh, keep_vertices: np.ndarray, note: str) -> Mesh:
    """The part of ``mesh`` on the vertices where ``keep_vertices`` (n,) bool holds, faces inside."""
    keep_vertices = np.asarray(keep_vertices, bool)
    new = np.full(mesh.n_vertices, -1, np.int64)
    new[keep_vertices] = np.arange(int(keep_vertices.sum()))
    faces = mesh.faces[keep_vertices[mesh.faces].all(axis=1)]
    ftc = np.where(mesh.file_to_clean >= 0, new[np.maximum(mesh.file_to_clean, 0)], -1)
    return Mesh(
        vertices=mesh.vertices[keep_vertices],
        faces=new[faces],
        file_index=mesh.file_index[keep_vertices],
        file_to_clean=ftc,
        name=mesh.name,
        source=mesh.source,
        repairs=(*mesh.repairs, note),
    )
