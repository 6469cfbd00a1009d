"""Operators and eigensolver against analytic spectra: sphere, flat torus, rectangle."""

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.sparse as sp

from hks_viewer.core import eigensolver
from hks_viewer.core.errors import Cancelled
from hks_viewer.core.laplacian import build_operator, cotan_stiffness, lumped_mass
from hks_viewer.core.mesh import clean_mesh
from hks_viewer.core.shapes import grid, icosphere
from hks_viewer.core.spectrum import compute_spectrum


def sphere_exact(count):
    l = np.floor(np.sqrt(np.arange(count)))  # (l^2 <= i < (l+1)^2): multiplicity 2l+1
    return l * (l + 1)


@pytest.fixture(scope="module")
def sphere_spectrum():
    return compute_spectrum(clean_mesh(*icosphere(5)), k=100)


def test_unit_sphere_spectrum_and_multiplicities(sphere_spectrum):
    s = sphere_spectrum
    assert s.n_vertices == 10242
    exact = sphere_exact(100)
    assert abs(s.evals[0]) < 1e-8
    np.testing.assert_allclose(s.evals[1:100], exact[1:100], rtol=0.01)
    # multiplicities: the 2l+1 copies of l(l+1) sit closer together than to the next level
    for l in range(1, 9):
        block = s.evals[l * l:(l + 1) ** 2]
        assert np.ptp(block) < 0.1 * (2 * (l + 1))
    G = s.evecs.T @ (s.mass[:, None] * s.evecs)
    assert np.abs(G - np.eye(100)).max() < 1e-8
    assert s.solver["max_residual"] < 1e-8


def flat_torus_operator(nx, ny, a, b):
    """Cotan W and mass of a periodic grid on [0,a] x [0,b] (intrinsically flat torus)."""
    v, f = grid(nx, ny, a, b)
    ij = np.stack(np.meshgrid(np.arange(nx + 1), np.arange(ny + 1), indexing="ij"), -1).reshape(-1, 2)
    wrapped = (ij[:, 0] % nx) * ny + (ij[:, 1] % ny)
    corners = f.reshape(-1)
    exploded_v = v[corners]
    exploded_f = np.arange(len(corners)).reshape(-1, 3)
    W_e = cotan_stiffness(exploded_v, exploded_f)
    A_e = lumped_mass(exploded_v, exploded_f)
    P = sp.coo_matrix((np.ones(len(corners)), (np.arange(len(corners)), wrapped[corners])),
                      shape=(len(corners), nx * ny)).tocsr()
    return (P.T @ W_e @ P).tocsr(), P.T @ A_e


def test_flat_torus_spectrum():
    a, b = 1.0, 1.5
    W, A = flat_torus_operator(60, 90, a, b)
    assert np.isclose(A.sum(), a * b)
    evals, _, _ = eigensolver.solve_eigenpairs(W, A, 40)
    m, n = np.meshgrid(np.arange(-8, 9), np.arange(-8, 9))
    exact = np.sort((4 * np.pi**2 * ((m / a) ** 2 + (n / b) ** 2)).ravel())[:40]
    np.testing.assert_allclose(evals[1:], exact[1:], rtol=0.01)
    assert abs(evals[0]) < 1e-8 * evals[-1]


@pytest.mark.parametrize("boundary", ["neumann", "dirichlet"])
def test_rectangle_spectrum(boundary):
    a, b = 2.0, 1.0
    mesh = clean_mesh(*grid(80, 40, a, b))
    s = compute_spectrum(mesh, k=30, boundary=boundary)
    lo = 0 if boundary == "neumann" else 1
    m, n = np.meshgrid(np.arange(lo, 12), np.arange(lo, 12))
    exact = np.sort((np.pi**2 * ((m / a) ** 2 + (n / b) ** 2)).ravel())[:30]
    np.testing.assert_allclose(s.evals[1:] if lo == 0 else s.evals, exact[1:] if lo == 0 else exact,
                               rtol=0.015)
    if boundary == "dirichlet":  # eigenfunctions vanish on the boundary
        from hks_viewer.core.topology import boundary_vertex_mask

        assert np.abs(s.evecs[boundary_vertex_mask(mesh)]).max() == 0.0


def test_sign_convention_and_mass():
    mesh = clean_mesh(*icosphere(3))
    for name in ("cotan", "mesh", "robust"):
        op = build_operator(mesh, name)
        W = op.stiffness
        assert abs(W - W.T).max() < 1e-12 * abs(W).max()
        np.testing.assert_allclose(W @ np.ones(mesh.n_vertices), 0.0, atol=1e-9 * abs(W).max())
        x = np.random.default_rng(1).normal(size=mesh.n_vertices)
        assert x @ (W @ x) > 0  # positive semidefinite, not negative
        assert (op.mass > 0).all()
    np.testing.assert_allclose(build_operator(mesh).mass.sum(), mesh.area())


def test_mesh_laplace_approaches_cotan_under_refinement():
    gaps = []
    for level in (2, 3, 4):
        mesh = clean_mesh(*icosphere(level))
        cot = compute_spectrum(mesh, k=16, laplacian="cotan").evals[1:16]
        bsw = compute_spectrum(mesh, k=16, laplacian="mesh").evals[1:16]
        gaps.append(np.abs(bsw / cot - 1).max())
    assert gaps[2] < gaps[1] < gaps[0]
    assert gaps[2] < 0.05


def test_bands_match_dense_on_a_bumpy_surface(monkeypatch):
    v, f = icosphere(4)
    v = v * (1 + 0.2 * np.sin(3 * v[:, :1]) * np.cos(2 * v[:, 1:2]))
    op = build_operator(clean_mesh(v, f))
    dense = sla.eigh(op.stiffness.toarray(), np.diag(op.mass), eigvals_only=True,
                     subset_by_index=[0, 149])
    monkeypatch.setattr(eigensolver, "DENSE_LIMIT", 100)
    monkeypatch.setattr(eigensolver, "PARALLEL_MIN_VERTICES", 100)
    for workers in (1, 2):
        bands, _vecs, report = eigensolver.solve_eigenpairs(op.stiffness, op.mass, 150,
                                                           band_size=30, workers=workers)
        assert report.bands >= 4 and report.workers == workers
        assert report.method.startswith("band")
        np.testing.assert_allclose(bands, dense, rtol=1e-8, atol=1e-9)
        assert report.orthonormality_error < 1e-8


@pytest.mark.parametrize("backend", ["superlu", "cholmod"])
def test_both_factorisations_give_the_dense_spectrum_and_the_inertia(monkeypatch, backend):
    if backend == "cholmod":
        pytest.importorskip("sksparse.cholmod", reason="CHOLMOD (optional extra) not installed")
    monkeypatch.setenv("HKS_VIEWER_FACTOR", backend)
    v, f = icosphere(3)
    v = v * (1 + 0.15 * np.sin(4 * v[:, :1]))
    op = build_operator(clean_mesh(v, f))
    dense = sla.eigh(op.stiffness.toarray(), np.diag(op.mass), eigvals_only=True)
    sigma = 0.5 * (dense[40] + dense[41])
    factor = eigensolver.ShiftedFactor(op.stiffness.tocsr(), op.mass, sigma)
    assert factor.backend.lower() == backend
    assert factor.negative_pivots == 41  # Sylvester: eigenvalues below the shift
    b = np.random.default_rng(0).standard_normal(len(op.mass))
    x = factor.solve(b)
    np.testing.assert_allclose((op.stiffness - sigma * sp.diags(op.mass)) @ x, b, atol=1e-8)
    monkeypatch.setattr(eigensolver, "DENSE_LIMIT", 100)
    evals, _vecs, report = eigensolver.solve_eigenpairs(op.stiffness, op.mass, 120, band_size=30,
                                                        workers=1)
    assert backend in report.method.lower()
    np.testing.assert_allclose(evals, dense[:120], rtol=1e-8, atol=1e-9)


def test_several_pieces_give_one_zero_mode_each():
    v1, f1 = icosphere(3)
    v2, f2 = icosphere(3, radius=0.5)
    v = np.concatenate([v1, v2 + [5, 0, 0]])
    f = np.concatenate([f1, f2 + len(v1)])
    s = compute_spectrum(clean_mesh(v, f), k=20)
    assert s.zero_modes == 2
    # lambda_2 of the paper is the first non-zero: the big sphere's l=1 eigenvalue, 2
    np.testing.assert_allclose(s.first_nonzero, 2.0, rtol=0.02)
    big = compute_spectrum(clean_mesh(v, f), k=20, components="largest")
    assert big.n_vertices == len(v1) and big.zero_modes == 1
    assert (big.mesh.file_to_clean[len(v1):] == -1).all()


def test_cancel_stops_the_solver(monkeypatch):
    monkeypatch.setattr(eigensolver, "DENSE_LIMIT", 100)
    op = build_operator(clean_mesh(*icosphere(4)))
    seen = []
    with pytest.raises(Cancelled):
        eigensolver.solve_eigenpairs(op.stiffness, op.mass, 200,
                                     progress=lambda stage, frac: seen.append(frac),
                                     cancel=lambda: len(seen) >= 1)
    assert seen and seen[0] < 1.0


def test_progress_reaches_one():
    op = build_operator(clean_mesh(*icosphere(4)))
    seen = []
    eigensolver.solve_eigenpairs(op.stiffness, op.mass, 60, progress=lambda s, f: seen.append(f))
    assert seen[-1] == 1.0 and all(0 <= x <= 1 for x in seen)


def test_bands_from_a_non_main_thread_use_spawned_workers(monkeypatch):
    """The window computes in a Qt thread: forking there is unsafe, so spawned workers are used."""
    import threading

    monkeypatch.setattr(eigensolver, "DENSE_LIMIT", 100)
    monkeypatch.setattr(eigensolver, "PARALLEL_SPAWN_MIN_VERTICES", 100)
    op = build_operator(clean_mesh(*icosphere(4)))
    out = {}

    def run():
        out["result"] = eigensolver.solve_eigenpairs(op.stiffness, op.mass, 120, band_size=40, workers=2)

    t = threading.Thread(target=run)
    t.start()
    t.join(120)
    evals, _, report = out["result"]
    assert report.workers == 2
    np.testing.assert_allclose(evals[1:4], 2.0, rtol=0.01)  # l = 1 on the unit sphere


def test_mesh_laplace_geodesic_neighbourhoods_agree_with_euclidean_on_a_sphere():
    mesh = clean_mesh(*icosphere(3))
    euclid = compute_spectrum(mesh, k=10, laplacian="mesh").evals
    geo = compute_spectrum(mesh, k=10, laplacian="mesh", params={"neighbourhood": "geodesic"}).evals
    # on a smooth, finely meshed surface the 3h balls nearly coincide
    np.testing.assert_allclose(geo[1:], euclid[1:], rtol=0.05)
    assert not np.allclose(geo[1:], euclid[1:], rtol=1e-9)  # but they are different neighbourhoods


def test_point_cloud_uses_the_robust_operator():
    from hks_viewer.core.errors import MeshError

    v, _ = icosphere(4)
    cloud = clean_mesh(v, None)
    with pytest.raises(MeshError, match="point cloud"):
        compute_spectrum(cloud, k=10)
    s = compute_spectrum(cloud, k=10, laplacian="robust")
    np.testing.assert_allclose(s.evals[1:4], 2.0, rtol=0.05)  # unit sphere, l = 1


def test_worker_failure_falls_back_to_one_process_and_says_so(monkeypatch):
    monkeypatch.setattr(eigensolver, "DENSE_LIMIT", 100)
    monkeypatch.setattr(eigensolver, "PARALLEL_MIN_VERTICES", 100)

    class NoPool:
        def __init__(self, *args, **kwargs):
            raise RuntimeError("An attempt has been made to start a new process before ...")

    monkeypatch.setattr(eigensolver, "ProcessPoolExecutor", NoPool)
    op = build_operator(clean_mesh(*icosphere(4)))
    evals, _, report = eigensolver.solve_eigenpairs(op.stiffness, op.mass, 100, band_size=40, workers=2)
    assert report.workers == 1 and any("one process" in w for w in report.warnings)
    np.testing.assert_allclose(evals[1:4], 2.0, rtol=0.01)
