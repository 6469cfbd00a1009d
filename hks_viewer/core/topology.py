"""Mesh topology and the health report: boundary, non-manifold edges and vertices, pieces, genus.

All vectorised (sparse graphs and sorting), so a 250k-vertex mesh is checked in well under a second.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from hks_viewer.core.mesh import Mesh, unique_rows


def _half_edges(faces: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Directed half-edges (a, b), their face and undirected edge id. Returns (he, face, edge_id)."""
    he = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    face = np.tile(np.arange(len(faces)), 3)
    _, _, edge_id = unique_rows(np.sort(he, axis=1))
    return he, face, edge_id


def edge_face_counts(faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Undirected edges (e, 2) and how many faces hold each, (e,)."""
    he = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    edges, _, inverse = unique_rows(he)
    return edges, np.bincount(inverse, minlength=len(edges))


def boundary_vertex_mask(mesh: Mesh) -> np.ndarray:
    """(n,) bool: vertices on an edge that belongs to a single face."""
    mask = np.zeros(mesh.n_vertices, bool)
    if mesh.is_point_cloud:
        return mask
    edges, counts = edge_face_counts(mesh.faces)
    mask[edges[counts == 1].ravel()] = True
    return mask


def vertex_components(mesh: Mesh) -> tuple[int, np.ndarray]:
    """Connected pieces through faces: (count, (n,) label)."""
    if mesh.is_point_cloud:
        return 1, np.zeros(mesh.n_vertices, np.int64)
    e = mesh.faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    g = sp.coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(mesh.n_vertices,) * 2)
    n, labels = connected_components(g, directed=False)
    return int(n), labels.astype(np.int64)


def nonmanifold_vertices(faces: np.ndarray, n_vertices: int) -> np.ndarray:
    """(n,) bool: vertices whose faces form more than one fan (e.g. two cones meeting at a tip).

    Corners (face, vertex) around a vertex are linked when their faces share an edge at that vertex;
    a manifold vertex has one linked group.
    """
    m = len(faces)
    corner = np.arange(3 * m).reshape(m, 3)  # corner id of (face f, slot s) = 3 f + s
    he, face, edge_id = _half_edges(faces)
    slot_a = np.concatenate([np.zeros(m, int), np.ones(m, int), np.full(m, 2)])
    slot_b = (slot_a + 1) % 3
    ca, cb = corner[face, slot_a], corner[face, slot_b]
    # per undirected edge, link the corners of consecutive half-edges in sorted order
    order = np.argsort(edge_id, kind="stable")
    same = edge_id[order][1:] == edge_id[order][:-1]
    i, j = order[:-1][same], order[1:][same]
    # half-edges i, j share an edge {u, w}; link the corner at u in both faces, and at w
    ua = he[i, 0]
    ca_j = np.where(he[j, 0] == ua, ca[j], cb[j])
    cb_j = np.where(he[j, 0] == ua, cb[j], ca[j])
    rows = np.concatenate([ca[i], cb[i]])
    cols = np.concatenate([ca_j, cb_j])
    g = sp.coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(3 * m, 3 * m))
    _, label = connected_components(g, directed=False)
    vert_of_corner = faces.ravel()
    pairs = np.unique(np.stack([vert_of_corner, label]), axis=1)
    fans = np.bincount(pairs[0], minlength=n_vertices)
    return fans > 1


def is_orientable(faces: np.ndarray) -> bool:
    """Whether the faces can be oriented consistently (checked on manifold edges only).

    Faces f, g on one edge agree when they walk it in opposite directions. On the doubled graph
    (f, +), (f, -) the surface is orientable iff no (f, +) is connected to its own (f, -).
    """
    m = len(faces)
    he, face, edge_id = _half_edges(faces)
    counts = np.bincount(edge_id)
    order = np.argsort(edge_id, kind="stable")
    same = edge_id[order][1:] == edge_id[order][:-1]
    i, j = order[:-1][same], order[1:][same]
    keep = counts[edge_id[i]] == 2
    i, j = i[keep], j[keep]
    fi, fj = face[i], face[j]
    agree = he[i, 0] == he[j, 1]  # opposite directions: consistent orientation
    rows = np.concatenate([fi, fi + m])
    cols = np.concatenate([np.where(agree, fj, fj + m), np.where(agree, fj + m, fj)])
    g = sp.coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(2 * m, 2 * m))
    _, label = connected_components(g, directed=False)
    return bool((label[:m] != label[m:]).all())


def _count_loops(boundary_edges: np.ndarray, n_vertices: int) -> int:
    if len(boundary_edges) == 0:
        return 0
    g = sp.coo_matrix(
        (np.ones(len(boundary_edges)), (boundary_edges[:, 0], boundary_edges[:, 1])),
        shape=(n_vertices, n_vertices),
    )
    _, label = connected_components(g, directed=False)
    return len(np.unique(label[boundary_edges[:, 0]]))


@dataclass(frozen=True)
class MeshHealth:
    """What a user needs to know about a mesh before trusting its spectrum."""

    n_vertices: int
    n_faces: int
    n_file_vertices: int
    n_edges: int
    boundary_edges: int
    boundary_loops: int
    nonmanifold_edges: int
    nonmanifold_vertices: int
    components: int
    largest_component: int
    orientable: bool | None
    euler_characteristic: int | None
    genus: int | None
    area: float
    bbox_min: tuple[float, float, float]
    bbox_max: tuple[float, float, float]
    repairs: tuple[str, ...]

    @property
    def is_manifold(self) -> bool:
        return self.nonmanifold_edges == 0 and self.nonmanifold_vertices == 0

    @property
    def is_closed(self) -> bool:
        return self.boundary_edges == 0

    def advice(self) -> list[str]:
        """Plain-language warnings a viewer or CLI shows next to the numbers."""
        out = []
        if self.n_faces == 0:
            out.append("point cloud: use the 'robust' Laplacian (point-cloud mode)")
        if not self.is_manifold and self.n_faces:
            out.append("non-manifold: the 'robust' (tufted) Laplacian is the safe choice")
        if self.components > 1:
            out.append(
                f"{self.components} pieces: each has its own zero eigenvalue; heat never crosses "
                "between pieces"
            )
        return out

    def lines(self) -> list[str]:
        """The report as aligned text lines (the `hks-viewer info` output)."""
        lo, hi = np.array(self.bbox_min), np.array(self.bbox_max)
        genus = "n/a (non-manifold or non-orientable)" if self.genus is None else str(self.genus)
        rows = [
            ("vertices", f"{self.n_vertices} (file: {self.n_file_vertices})"),
            ("faces", str(self.n_faces)),
            ("edges", str(self.n_edges)),
            ("boundary", f"{self.boundary_loops} loops, {self.boundary_edges} edges"),
            ("non-manifold", f"{self.nonmanifold_edges} edges, {self.nonmanifold_vertices} vertices"),
            ("components", f"{self.components} (largest: {self.largest_component} vertices)"),
            ("orientable", "n/a" if self.orientable is None else ("yes" if self.orientable else "no")),
            ("euler char.", "n/a" if self.euler_characteristic is None else str(self.euler_characteristic)),
            ("genus", genus),
            ("area", f"{self.area:.6g}"),
            ("bbox", f"[{lo[0]:.4g}, {lo[1]:.4g}, {lo[2]:.4g}] .. [{hi[0]:.4g}, {hi[1]:.4g}, {hi[2]:.4g}]"),
            ("repaired", "; ".join(self.repairs) if self.repairs else "nothing"),
        ]
        out = [f"{k:<13} {v}" for k, v in rows]
        out += [f"{'note':<13} {a}" for a in self.advice()]
        return out


def mesh_health(mesh: Mesh) -> MeshHealth:
    """Compute the health report of a cleaned mesh."""
    n = mesh.n_vertices
    n_comp, labels = vertex_components(mesh)
    largest = int(np.bincount(labels).max()) if n else 0
    bb_min = tuple(float(x) for x in mesh.vertices.min(axis=0))
    bb_max = tuple(float(x) for x in mesh.vertices.max(axis=0))
    if mesh.is_point_cloud:
        return MeshHealth(
            n, 0, mesh.n_file_vertices, 0, 0, 0, 0, 0, 1, n, None, None, None, 0.0, bb_min, bb_max,
            mesh.repairs,
        )
    edges, counts = edge_face_counts(mesh.faces)
    bnd = edges[counts == 1]
    nm_edges = int((counts > 2).sum())
    nm_verts = int(nonmanifold_vertices(mesh.faces, n).sum())
    orientable = is_orientable(mesh.faces)
    chi = n - len(edges) + mesh.n_faces
    loops = _count_loops(bnd, n)
    genus = None
    if nm_edges == 0 and nm_verts == 0 and orientable:
        # chi = sum over pieces of (2 - 2 g_c - b_c)
        genus = (2 * n_comp - loops - chi) // 2
    return MeshHealth(
        n_vertices=n,
        n_faces=mesh.n_faces,
        n_file_vertices=mesh.n_file_vertices,
        n_edges=len(edges),
        boundary_edges=len(bnd),
        boundary_loops=loops,
        nonmanifold_edges=nm_edges,
        nonmanifold_vertices=nm_verts,
        components=n_comp,
        largest_component=largest,
        orientable=orientable,
        euler_characteristic=chi,
        genus=genus,
        area=mesh.area(),
        bbox_min=bb_min,
        bbox_max=bb_max,
        repairs=mesh.repairs,
    )
