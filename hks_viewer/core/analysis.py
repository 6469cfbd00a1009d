"""Analysis built on the spectrum (paper §§2–5): heat kernel, diffusion, GPS, features, MDS, curvature.

Vertex indices here are our (cleaned) indices; the CLI and the window translate the file's ids.
"""

from __future__ import annotations

import weakref

import numpy as np
import scipy.sparse as sp

from hks_viewer.core.mesh import Mesh
from hks_viewer.core.signature import SignatureField, log_position

#: Default matching threshold on d[t1,t2](x, y) · A_M: distances in units of the mean scaled HKS
#: (1 / area), so the same value works on any shape size and sample count. Like the paper's
#: absolute threshold it lets matched sets only shrink as the window grows.
DEFAULT_MATCH_THRESHOLD = 0.05
#: Default time of feature detection, as a position in log t between tmin (0) and tmax (1).
FEATURE_LOG_POSITION = 0.75


def heat_kernel(evals: np.ndarray, evecs: np.ndarray, source: int, t: float) -> np.ndarray:
    """kₜ(x, ·) = Σᵢ e^{−λᵢt} φᵢ(x) φᵢ(·) from a source vertex x (Eq. 3, Fig. 2a), (n,)."""
    return evecs @ (np.exp(-evals * t) * evecs[source])


def diffuse(evals: np.ndarray, evecs: np.ndarray, mass: np.ndarray, f: np.ndarray,
            t: float) -> np.ndarray:
    """Heat diffusion u_t = Φ e^{−Λt} Φᵀ A f of an initial function f (§4, e^{−tL} f), (n,)."""
    return evecs @ (np.exp(-evals * t) * (evecs.T @ (mass * f)))


def diffusion_distance(evals: np.ndarray, evecs: np.ndarray, source: int, t: float) -> np.ndarray:
    """d_t(x, ·) with d_t²(x,y) = Σᵢ e^{−λᵢt} (φᵢ(x) − φᵢ(y))² (§3), (n,)."""
    w = np.exp(-evals * t)
    d2 = ((evecs - evecs[source]) ** 2) @ w
    return np.sqrt(np.maximum(d2, 0.0))


def eccentricity(evals: np.ndarray, evecs: np.ndarray, mass: np.ndarray, t: float) -> np.ndarray:
    """ecc_t(x) = (1/A_M) ∫ d_t²(x,y) dy = kₜ(x,x) + H(t)/A_M − (2/A_M) Σᵢ e^{−λᵢt} φᵢ(x) ∫φᵢ."""
    w = np.exp(-evals * t)
    area = mass.sum()
    integrals = evecs.T @ mass  # ∫ φᵢ
    return (evecs**2) @ w + w.sum() / area - 2.0 / area * (evecs @ (w * integrals))


def global_point_signature(evals: np.ndarray, evecs: np.ndarray, n_zero: int) -> np.ndarray:
    """GPS(x) = (φ₁(x)/√λ₁, φ₂(x)/√λ₂, …) over the non-zero modes (Rustamov 2007), (n, k − n_zero)."""
    return evecs[:, n_zero:] / np.sqrt(evals[n_zero:])


def matches(field: SignatureField, vertex: int, t1: float, t2: float,
            threshold: float = DEFAULT_MATCH_THRESHOLD) -> np.ndarray:
    """Vertices y with d[t1,t2](x, y) · A_M ≤ threshold (Figs. 7, 8), ascending."""
    d = field.distance_from(vertex, t1, t2)
    return np.flatnonzero(d * field.area <= threshold)


def matches_across(source: SignatureField, vertex: int, target: SignatureField, t1: float,
                   t2: float, threshold: float = DEFAULT_MATCH_THRESHOLD) -> np.ndarray:
    """Vertices of another shape within the threshold of x's signature; both fields must share times."""
    if len(source.times) != len(target.times) or not np.allclose(source.times, target.times):
        raise ValueError("signatures are comparable only on common times: build both fields "
                         "with the same times")
    w = source.window(t1, t2)
    d = target.distance_to_signature(source.scaled[vertex, w], w)
    return np.flatnonzero(d * source.area <= threshold)


def two_ring(mesh: Mesh) -> sp.csr_matrix:
    """(n, n) boolean adjacency of the 2-ring (neighbours and their neighbours, not the vertex)."""
    f = mesh.faces
    e = f[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    n = mesh.n_vertices
    adj = sp.coo_matrix((np.ones(len(e), bool), (e[:, 0], e[:, 1])), shape=(n, n)).tocsr()
    adj = adj + adj.T
    ring2 = (adj + adj @ adj).tocsr()
    ring2.setdiag(False)
    ring2.eliminate_zeros()
    return ring2


_RINGS: dict[int, tuple[weakref.ref, sp.coo_matrix]] = {}


def _two_ring_of(mesh: Mesh) -> sp.coo_matrix:
    """The 2-ring of a mesh, built once per mesh object (the features panel asks at every move)."""
    hit = _RINGS.get(id(mesh))
    if hit is not None and hit[0]() is mesh:
        return hit[1]
    for key in [k for k, (ref, _) in _RINGS.items() if ref() is None]:
        del _RINGS[key]
    ring = two_ring(mesh).tocoo()
    _RINGS[id(mesh)] = (weakref.ref(mesh), ring)
    return ring


def feature_points(mesh: Mesh, values: np.ndarray) -> np.ndarray:
    """Vertices x with values[x] > values[y] for every y in the 2-ring of x (§5.1, Fig. 9a).

    Ties are broken deterministically: among equal values the lower vertex index counts as larger.
    """
    n = mesh.n_vertices
    order = np.lexsort((-np.arange(n), values))  # ascending value, then descending index
    rank = np.empty(n, np.int64)
    rank[order] = np.arange(n)
    ring = _two_ring_of(mesh)
    best = np.full(n, -1, np.int64)
    np.maximum.at(best, ring.row, rank[ring.col])
    return np.flatnonzero(rank > best)


def feature_time(times: np.ndarray, position: float = FEATURE_LOG_POSITION) -> float:
    """The default large t of feature detection: ``position`` of the way along log t."""
    return log_position(times, position)


def classical_mds(distances: np.ndarray, dim: int = 2) -> np.ndarray:
    """Classical (Torgerson) MDS of a distance matrix, (m, dim) (Figs. 9b–c, 10)."""
    D2 = np.asarray(distances, float) ** 2
    m = len(D2)
    J = np.eye(m) - 1.0 / m
    B = -0.5 * J @ D2 @ J
    vals, vecs = np.linalg.eigh(B)
    idx = np.argsort(vals)[::-1][:dim]
    return vecs[:, idx] * np.sqrt(np.maximum(vals[idx], 0.0))


def signature_distances(signatures: np.ndarray, log_step: float) -> np.ndarray:
    """Pairwise d (Eq. 6, our quadrature) between rows of scaled-HKS windows, (m, m)."""
    s = np.asarray(signatures, float)
    sq = (s * s).sum(axis=1)
    d2 = sq[:, None] + sq[None, :] - 2.0 * s @ s.T
    d = np.sqrt(np.maximum(d2, 0.0) * log_step)
    np.fill_diagonal(d, 0.0)
    return d


def hks_curvature(field: SignatureField, t: float) -> np.ndarray:
    """Small-t estimate of Gaussian curvature from kₜ(x,x) = (4πt)⁻¹ (1 + K t/3 + …) (§3, Fig. 3)."""
    return 3.0 / t * (4.0 * np.pi * t * field.at(t) - 1.0)


def angle_defect_curvature(mesh: Mesh, mass: np.ndarray | None = None) -> np.ndarray:
    """Discrete Gaussian curvature (2π − Σ angles)/Aᵢ (π − Σ on the boundary), (n,)."""
    from hks_viewer.core.laplacian import lumped_mass
    from hks_viewer.core.topology import boundary_vertex_mask

    v, f = mesh.vertices, mesh.faces
    angles = np.zeros_like(f, dtype=float)
    for k in range(3):
        a = v[f[:, (k + 1) % 3]] - v[f[:, k]]
        b = v[f[:, (k + 2) % 3]] - v[f[:, k]]
        cos = np.einsum("ij,ij->i", a, b) / np.maximum(
            np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1), 1e-300)
        angles[:, k] = np.arccos(np.clip(cos, -1.0, 1.0))
    total = np.bincount(f.ravel(), weights=angles.ravel(), minlength=mesh.n_vertices)
    full = np.where(boundary_vertex_mask(mesh), np.pi, 2.0 * np.pi)
    area = lumped_mass(v, f) if mass is None else mass
    return (full - total) / area


def nearest_signatures(queries: np.ndarray, targets: np.ndarray, chunk: int = 2048) -> np.ndarray:
    """For each row of ``queries``, the index of the nearest row of ``targets`` (Euclidean)."""
    sq = (targets * targets).sum(axis=1)
    out = np.empty(len(queries), np.int64)
    for s in range(0, len(queries), chunk):
        out[s:s + chunk] = np.argmin(sq[None, :] - 2.0 * queries[s:s + chunk] @ targets.T, axis=1)
    return out


def edge_graph(mesh: Mesh) -> sp.csr_matrix:
    """The mesh's edges weighted by their lengths (symmetric), for graph geodesics."""
    f = mesh.faces
    e = np.unique(np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1), axis=0)
    w = np.linalg.norm(mesh.vertices[e[:, 0]] - mesh.vertices[e[:, 1]], axis=1)
    n = mesh.n_vertices
    g = sp.coo_matrix((w, (e[:, 0], e[:, 1])), shape=(n, n))
    return (g + g.T).tocsr()


def correspondence_accuracy(source: SignatureField, target: SignatureField, target_mesh: Mesh,
                            picks: np.ndarray, t1: float | None = None, t2: float | None = None,
                            radius_in_sqrt_area: float = 0.25) -> dict:
    """How often the best cross-shape match of a pick lands on its true partner (same index).

    For shapes with one connectivity (poses), the best match of pick x is the vertex of the
    target whose signature over [t1, t2] is nearest x's. It is correct when it lies within
    ``radius_in_sqrt_area`` · √area of vertex x on the target, measured along the surface (edge
    path length, which never undercuts the geodesic) and, more leniently, straight in space.
    """
    if len(source.times) != len(target.times) or not np.allclose(source.times, target.times):
        raise ValueError("signatures are comparable only on common times")
    from scipy.sparse.csgraph import dijkstra

    t1 = source.times[0] if t1 is None else t1
    t2 = source.times[-1] if t2 is None else t2
    w = source.window(t1, t2)
    picks = np.asarray(picks, np.int64)
    best = nearest_signatures(source.scaled[picks, w], target.scaled[:, w])
    radius = radius_in_sqrt_area * np.sqrt(target.area)
    euclid = np.linalg.norm(target_mesh.vertices[best] - target_mesh.vertices[picks], axis=1)
    geo = dijkstra(edge_graph(target_mesh), indices=picks, limit=1.01 * radius)
    along = geo[np.arange(len(picks)), best]
    return {"picks": len(picks), "radius": float(radius),
            "within_geodesic": float(np.mean(along <= radius)),
            "within_euclidean": float(np.mean(euclid <= radius)),
            "best": best}


def heat_kernel_locality(mesh: Mesh, evals: np.ndarray, evecs: np.ndarray, mass: np.ndarray,
                         source: int, radius: float, times: np.ndarray, k_region: int = 200,
                         cache=None) -> dict:
    """Fig. 2: the heat kernel of a neighbourhood D of x against the one of the whole shape.

    D is the ball of edge-path radius ``radius`` around x; k^D is its heat kernel with Dirichlet
    conditions on ∂D (heat that leaves D is lost). Returns D's vertex mask, k^D_t(x, ·) on D at
    each time (n_D, T) and the A-weighted L2 difference ‖kₜ(x, ·) − k^D_t(x, ·)‖ (T,), with k^D
    taken as zero outside D. The difference stays tiny until heat from x reaches ∂D.
    """
    from scipy.sparse.csgraph import dijkstra

    from hks_viewer.core.mesh import submesh
    from hks_viewer.core.spectrum import compute_spectrum

    dist = dijkstra(edge_graph(mesh), indices=int(source), limit=radius)
    inside = np.isfinite(dist)
    region = submesh(mesh, inside, note="heat-kernel neighbourhood (Fig. 2)")
    spec_d = compute_spectrum(region, k=min(k_region, region.n_vertices // 2), boundary="dirichlet",
                              cache=cache)
    src_d = int(np.cumsum(inside)[source] - 1)
    times = np.asarray(times, float)
    decay = np.exp(-np.outer(evals, times))  # (k, T)
    full = evecs @ (decay * evecs[source][:, None])  # (n, T)
    kd = spec_d.evecs @ (np.exp(-np.outer(spec_d.evals, times)) * spec_d.evecs[src_d][:, None])
    diff = full.copy()
    diff[inside] -= kd
    error = np.sqrt(mass @ (diff * diff))
    return {"inside": inside, "kernel": kd, "error": error,
            "norm": np.sqrt(mass @ (full * full)), "region": region}
