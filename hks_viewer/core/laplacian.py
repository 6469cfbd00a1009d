"""Discrete Laplace–Beltrami operators as a pair (W, A): L = A⁻¹ W (paper §4).

Sign convention (tested): W is symmetric positive semidefinite (W·1 = 0 on every piece, so
eigenvalues are ≥ 0) and A is a positive diagonal of vertex areas; the eigenproblem is W φ = λ A φ.
This is robust-laplacian's convention, and the negative of igl's ``cotmatrix``.

- ``cotan``: cotangent stiffness, Aᵢ = ⅓ of the area of the faces around i (the authors' mass).
- ``mesh``: the mesh-Laplace operator of Belkin, Sun & Wang (SoCG 2008) with the HKS authors'
  parameterisation: h = 2 × mean edge length, neighbours within 3h,
  wᵢⱼ = 4/(π h⁴) · exp(−‖pᵢ − pⱼ‖² / h²) · Aᵢ Aⱼ,  Wᵢᵢ = −Σⱼ Wᵢⱼ.
- ``robust``: the tufted intrinsic Laplacian of Sharp & Crane (robust-laplacian), the operator for
  non-manifold meshes and point clouds.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

from hks_viewer.core.errors import MeshError
from hks_viewer.core.mesh import Mesh, triangle_areas, unique_edges

LAPLACIANS = ("cotan", "mesh", "robust")

#: Defaults of each operator's parameters (all part of the cache key).
DEFAULT_PARAMS: dict[str, dict[str, object]] = {
    "cotan": {},
    "mesh": {"h_factor": 2.0, "radius_factor": 3.0, "neighbourhood": "euclidean"},
    "robust": {"mollify_factor": 1e-5, "n_neighbors": 30},
}


@dataclass(frozen=True)
class Operator:
    """W (n, n) sparse symmetric PSD and the diagonal of A (n,), plus what built them."""

    stiffness: sp.csr_matrix
    mass: np.ndarray
    name: str
    params: dict[str, object] = field(default_factory=dict)


def lumped_mass(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Aᵢ = one third of the area of the faces around vertex i, (n,)."""
    area3 = np.repeat(triangle_areas(vertices, faces) / 3.0, 3)
    return np.bincount(faces.ravel(), weights=area3, minlength=len(vertices))


def cotan_stiffness(vertices: np.ndarray, faces: np.ndarray) -> sp.csr_matrix:
    """Cotangent stiffness W: Wᵢⱼ = −½ (cot αᵢⱼ + cot βᵢⱼ), Wᵢᵢ = −Σⱼ Wᵢⱼ (PSD)."""
    n = len(vertices)
    rows, cols, vals = [], [], []
    for k in range(3):  # the corner k is opposite the edge (i, j)
        i, j, o = faces[:, (k + 1) % 3], faces[:, (k + 2) % 3], faces[:, k]
        u, v = vertices[i] - vertices[o], vertices[j] - vertices[o]
        cross = np.linalg.norm(np.cross(u, v), axis=1)
        cot = np.einsum("ij,ij->i", u, v) / np.maximum(cross, np.finfo(float).tiny)
        rows += [i, j]
        cols += [j, i]
        vals += [-0.5 * cot, -0.5 * cot]
    off = sp.coo_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)
    ).tocsr()
    diag = -np.asarray(off.sum(axis=1)).ravel()
    return (off + sp.diags(diag)).tocsr()


def mesh_laplace(
    mesh: Mesh,
    h_factor: float = 2.0,
    radius_factor: float = 3.0,
    neighbourhood: str = "euclidean",
) -> Operator:
    """Belkin–Sun–Wang mesh-Laplace operator with the HKS authors' parameters (see module doc).

    Neighbourhoods are found with a KD-tree (``euclidean``) or by Dijkstra along edges limited to
    the radius (``geodesic``, what the paper's Table 1 timed; much slower; edge paths slightly
    overestimate geodesics, so these balls are a little smaller). The kernel always uses the
    Euclidean distance ‖pᵢ − pⱼ‖, as in the operator's definition.
    """
    vertices, faces = mesh.vertices, mesh.faces
    n = len(vertices)
    area = lumped_mass(vertices, faces)
    h = h_factor * mesh.mean_edge_length()
    radius = radius_factor * h
    if neighbourhood == "euclidean":
        pairs = cKDTree(vertices).query_pairs(radius, output_type="ndarray")
        i, j = pairs[:, 0], pairs[:, 1]
        d2 = np.sum((vertices[i] - vertices[j]) ** 2, axis=1)
    elif neighbourhood == "geodesic":  # the ball is geodesic, the kernel stays Euclidean (BSW)
        i, j, _ = _geodesic_pairs(vertices, faces, radius)
        d2 = np.sum((vertices[i] - vertices[j]) ** 2, axis=1)
    else:
        raise ValueError(f"neighbourhood must be 'euclidean' or 'geodesic', not {neighbourhood!r}")
    w = 4.0 / (np.pi * h**4) * np.exp(-d2 / h**2) * area[i] * area[j]
    off = sp.coo_matrix((np.concatenate([-w, -w]), (np.concatenate([i, j]), np.concatenate([j, i]))),
                        shape=(n, n)).tocsr()
    diag = -np.asarray(off.sum(axis=1)).ravel()
    params = {"h_factor": h_factor, "radius_factor": radius_factor, "neighbourhood": neighbourhood}
    return Operator((off + sp.diags(diag)).tocsr(), area, "mesh", params)


def _geodesic_pairs(vertices: np.ndarray, faces: np.ndarray, radius: float, chunk: int = 512):
    """Vertex pairs i < j whose shortest edge-path distance is within ``radius``."""
    from scipy.sparse.csgraph import dijkstra

    e = unique_edges(faces)
    length = np.linalg.norm(vertices[e[:, 0]] - vertices[e[:, 1]], axis=1)
    n = len(vertices)
    graph = sp.coo_matrix((length, (e[:, 0], e[:, 1])), shape=(n, n)).tocsr()
    out_i, out_j, out_d = [], [], []
    for start in range(0, n, chunk):
        src = np.arange(start, min(start + chunk, n))
        dist = dijkstra(graph, directed=False, indices=src, limit=radius)
        r, c = np.nonzero(np.isfinite(dist))
        keep = src[r] < c
        out_i.append(src[r[keep]])
        out_j.append(c[keep])
        out_d.append(dist[r[keep], c[keep]] ** 2)
    return np.concatenate(out_i), np.concatenate(out_j), np.concatenate(out_d)


def robust(mesh: Mesh, mollify_factor: float = 1e-5, n_neighbors: int = 30) -> Operator:
    """Tufted intrinsic Laplacian (robust-laplacian); point-cloud Laplacian when there are no faces."""
    import robust_laplacian

    if mesh.is_point_cloud:
        if mesh.n_vertices <= n_neighbors:
            raise MeshError(f"a point cloud needs more than {n_neighbors} points")
        W, M = robust_laplacian.point_cloud_laplacian(
            mesh.vertices, mollify_factor=mollify_factor, n_neighbors=n_neighbors
        )
        params: dict[str, object] = {"mollify_factor": mollify_factor, "n_neighbors": n_neighbors}
    else:
        W, M = robust_laplacian.mesh_laplacian(
            mesh.vertices, mesh.faces, mollify_factor=mollify_factor
        )
        params = {"mollify_factor": mollify_factor}
    return Operator(sp.csr_matrix(W), np.asarray(M.diagonal(), dtype=np.float64), "robust", params)


def build_operator(mesh: Mesh, laplacian: str = "cotan", **params) -> Operator:
    """Build the named operator (``cotan``, ``mesh`` or ``robust``) with its parameters."""
    if laplacian not in LAPLACIANS:
        raise ValueError(f"unknown Laplacian {laplacian!r}; choose from {', '.join(LAPLACIANS)}")
    if mesh.is_point_cloud and laplacian != "robust":
        raise MeshError(
            f"this is a point cloud (no faces): the {laplacian!r} Laplacian needs triangles; "
            "use --laplacian robust"
        )
    full = {**DEFAULT_PARAMS[laplacian], **params}
    if laplacian == "cotan":
        op = Operator(cotan_stiffness(mesh.vertices, mesh.faces),
                      lumped_mass(mesh.vertices, mesh.faces), "cotan", {})
    elif laplacian == "mesh":
        op = mesh_laplace(mesh, **{k: full[k] for k in ("h_factor", "radius_factor", "neighbourhood")})
    else:
        keys = ("mollify_factor", "n_neighbors") if mesh.is_point_cloud else ("mollify_factor",)
        op = robust(mesh, **{k: full[k] for k in keys})
    if not (op.mass > 0).all():
        bad = int((op.mass <= 0).sum())
        raise MeshError(f"{bad} vertices have zero area under the {laplacian!r} operator")
    return op
