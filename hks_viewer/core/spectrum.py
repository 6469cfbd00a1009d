"""A mesh's Laplace–Beltrami spectrum: operator + boundary condition + eigensolver + cache.

:func:`compute_spectrum` is the one entry point the CLI, the window and the figures share.

Several pieces: the spectrum of a mesh in several pieces is the union of the pieces' spectra (heat
never crosses between them), with one zero eigenvalue per piece under Neumann conditions. With
``components="all"`` (default) we compute that union and report the number of zero modes; the
time rule then uses the first *non-zero* eigenvalue, detected with a relative threshold. With
``components="largest"`` only the largest piece is kept and the other vertices are marked invalid.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from hks_viewer.core.cache import SpectrumCache, spectrum_key
from hks_viewer.core.eigensolver import ZERO_MODE_RATIO, CancelFn, ProgressFn, solve_eigenpairs
from hks_viewer.core.errors import MeshError
from hks_viewer.core.laplacian import DEFAULT_PARAMS, build_operator
from hks_viewer.core.mesh import Mesh, submesh
from hks_viewer.core.topology import (
    boundary_vertex_mask,
    edge_face_counts,
    nonmanifold_vertices,
    vertex_components,
)

BOUNDARIES = ("neumann", "dirichlet")
COMPONENT_POLICIES = ("all", "largest")


@dataclass
class Spectrum:
    """Eigenpairs of W φ = λ A φ on ``mesh``: evals (k,) ascending, evecs (n, k), mass (n,)."""

    mesh: Mesh
    evals: np.ndarray
    evecs: np.ndarray
    mass: np.ndarray
    laplacian: str
    params: dict
    boundary: str
    cache_hit: bool = False
    timings: dict[str, float] = field(default_factory=dict)
    solver: dict = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)

    @property
    def k(self) -> int:
        return len(self.evals)

    @property
    def n_vertices(self) -> int:
        return int(self.evecs.shape[0])

    @property
    def zero_modes(self) -> int:
        """Eigenvalues that are numerically zero (relative to λ_k): one per piece (Neumann)."""
        return count_zero_modes(self.evals)

    @property
    def first_nonzero(self) -> float:
        """λ₂ of the paper: the smallest eigenvalue that is not a zero mode."""
        nz = self.evals[self.zero_modes:]
        if len(nz) == 0:
            raise MeshError("every computed eigenvalue is zero: ask for a larger k")
        return float(nz[0])

    def area(self) -> float:
        return float(self.mass.sum())


def _mesh_notes(mesh: Mesh, laplacian: str, components: str) -> list[str]:
    """What the user should know about the input: pieces, non-manifold parts."""
    notes = []
    if components == "all":
        n_pieces, _ = vertex_components(mesh)
        if n_pieces > 1:
            notes.append(f"{n_pieces} pieces: the spectrum is the union of theirs "
                         f"({n_pieces} zero eigenvalues under Neumann)")
    if laplacian != "robust" and not mesh.is_point_cloud:
        _, counts = edge_face_counts(mesh.faces)
        if (counts > 2).any() or nonmanifold_vertices(mesh.faces, mesh.n_vertices).any():
            notes.append("non-manifold mesh: the 'robust' Laplacian is the safer operator here")
    return notes


def count_zero_modes(evals: np.ndarray) -> int:
    """Number of eigenvalues below ZERO_MODE_RATIO · λ_k (never mistake a numerical zero for λ₂)."""
    if len(evals) == 0:
        return 0
    return int((np.abs(evals) < ZERO_MODE_RATIO * abs(evals[-1])).sum())


def compute_spectrum(
    mesh: Mesh,
    k: int = 300,
    laplacian: str = "cotan",
    boundary: str = "neumann",
    components: str = "all",
    tol: float = 1e-10,
    params: dict | None = None,
    cache: SpectrumCache | None = None,
    progress: ProgressFn | None = None,
    cancel: CancelFn | None = None,
    workers: int | None = None,
) -> Spectrum:
    """Eigenpairs of ``mesh`` under the named operator, from the cache when it has them."""
    if boundary not in BOUNDARIES:
        raise ValueError(f"boundary must be one of {BOUNDARIES}, not {boundary!r}")
    if components not in COMPONENT_POLICIES:
        raise ValueError(f"components must be one of {COMPONENT_POLICIES}, not {components!r}")
    if k < 1:
        raise ValueError("k must be at least 1")
    progress = progress or (lambda stage, fraction: None)
    notes: list[str] = []
    timings: dict[str, float] = {}

    if components == "largest":
        n_pieces, labels = vertex_components(mesh)
        if n_pieces > 1:
            big = np.argmax(np.bincount(labels))
            mesh = submesh(mesh, labels == big, f"kept the largest of {n_pieces} pieces")
            notes.append(f"{n_pieces} pieces: kept the largest ({mesh.n_vertices} vertices); "
                         "the others are marked invalid")

    full_params = {**DEFAULT_PARAMS[laplacian], **(params or {})}
    if mesh.is_point_cloud:
        full_params = {kk: v for kk, v in full_params.items() if kk in ("mollify_factor", "n_neighbors")}
    settings = {"laplacian": laplacian, "params": full_params, "boundary": boundary,
                "components": components, "tol": tol}
    key = spectrum_key(mesh.vertices, mesh.faces, settings)
    if cache is not None:
        t0 = time.perf_counter()
        hit = cache.load(key, k)
        if hit is not None:
            evals, evecs, mass, meta = hit
            timings["cache load"] = time.perf_counter() - t0
            progress("cache", 1.0)
            return Spectrum(mesh, evals, evecs, mass, laplacian, full_params, boundary, True,
                            timings, meta.get("solver", {}), meta.get("notes", notes))

    notes += _mesh_notes(mesh, laplacian, components)  # stored with the entry: hits skip the checks
    progress("operator", 0.0)
    t0 = time.perf_counter()
    op = build_operator(mesh, laplacian, **(params or {}))
    W, A = op.stiffness, op.mass
    timings["operator"] = time.perf_counter() - t0

    keep = np.ones(mesh.n_vertices, bool)
    if boundary == "dirichlet":
        on_boundary = boundary_vertex_mask(mesh)
        if not on_boundary.any():
            notes.append("closed surface: Dirichlet and Neumann conditions coincide")
        keep = ~on_boundary
        if keep.sum() < 3:
            raise MeshError("Dirichlet conditions leave fewer than three interior vertices")
        W = W[keep][:, keep]
    A_solve = A[keep]

    t0 = time.perf_counter()
    evals, vec_inner, report = solve_eigenpairs(W, A_solve, k, tol=tol, progress=progress,
                                                cancel=cancel, workers=workers)
    timings["eigensolver"] = time.perf_counter() - t0
    if boundary == "dirichlet":
        evecs = np.zeros((mesh.n_vertices, vec_inner.shape[1]))
        evecs[keep] = vec_inner
    else:
        evecs = vec_inner
    notes += report.warnings
    solver = {"method": report.method, "bands": report.bands, "workers": report.workers,
              "max_residual": report.max_residual,
              "orthonormality_error": report.orthonormality_error, "zero_modes": report.zero_modes}
    if cache is not None:
        t0 = time.perf_counter()
        cache.store(key, evals, evecs, A, {"solver": solver, "notes": notes,
                                           "settings": settings, "name": mesh.name})
        timings["cache write"] = time.perf_counter() - t0
    return Spectrum(mesh, evals, evecs, A, laplacian, full_params, boundary, False, timings,
                    solver, notes)
