"""Our shift-invert Lanczos (partial reorthogonalisation) against dense LAPACK on a real surface."""

import numpy as np
import pytest
import scipy.linalg as sla
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from hks_viewer.core import eigensolver, lanczos
from hks_viewer.core.laplacian import build_operator
from hks_viewer.core.mesh import clean_mesh
from hks_viewer.core.shapes import grid, icosphere


@pytest.fixture(scope="module")
def bumpy():
    """A 2,562-vertex bumpy sphere, unit area, with its full dense spectrum."""
    v, f = icosphere(4)
    v = v * (1 + 0.2 * np.sin(3 * v[:, :1]) * np.cos(2 * v[:, 1:2]))
    op = build_operator(clean_mesh(v, f))
    W, A = op.stiffness.tocsc(), op.mass / op.mass.sum()
    evals, evecs = sla.eigh(W.toarray(), np.diag(A))
    return W, A, evals, evecs


def _band(W, A, sigma, nev, max_steps=400, v0=None):
    lu = splu((W - sigma * sp.diags(A)).tocsc())
    v0 = np.random.default_rng(3).standard_normal(len(A)) if v0 is None else v0
    return lanczos.shift_invert_lanczos(lu.solve, A, sigma, nev, 1e-10, v0, max_steps)


def _nearest(evals, sigma, nev):
    return np.sort(evals[np.argsort(np.abs(evals - sigma))[:nev]])


def test_a_band_in_the_middle_of_the_spectrum_matches_lapack(bumpy):
    W, A, evals, _ = bumpy
    sigma = 0.5 * (evals[120] + evals[121]) + 0.1  # eigenvalues on both sides of the shift
    vals, vecs, steps = _band(W, A, sigma, 40)
    np.testing.assert_allclose(vals, _nearest(evals, sigma, 40), rtol=1e-10)
    residual = np.linalg.norm(W @ vecs - (A[:, None] * vecs) * vals, axis=0)
    assert (residual / (vals * np.linalg.norm(A[:, None] * vecs, axis=0))).max() < 1e-8
    assert np.abs(vecs.T @ (A[:, None] * vecs) - np.eye(40)).max() < 1e-8
    assert 40 < steps < 3 * 40 + 60


def test_without_reorthogonalisation_the_basis_falls_apart(bumpy, monkeypatch):
    """The ω-recurrence is what keeps the Ritz pairs right: switched off, copies of converged
    eigenvalues ("ghosts") appear and the vectors lose A-orthogonality."""
    W, A, evals, _ = bumpy
    sigma = evals[60] + 0.3 * (evals[61] - evals[60])
    monkeypatch.setattr(lanczos, "REORTHOGONALISE_AT", np.inf)
    vals, vecs, _ = _band(W, A, sigma, 40)
    ghosts = np.abs(np.diff(vals)).min() < 1e-9 * np.abs(vals).max()
    wrong = not np.allclose(vals, _nearest(evals, sigma, 40), rtol=1e-8)
    lost = np.abs(vecs.T @ (A[:, None] * vecs) - np.eye(40)).max() > 1e-3
    assert ghosts or wrong or lost


def test_a_start_in_an_invariant_subspace_still_finds_the_band(bumpy):
    W, A, evals, evecs = bumpy
    sigma = evals[30] + 0.4 * (evals[31] - evals[30])
    v0 = evecs[:, 28] + evecs[:, 31] + evecs[:, 33]  # Krylov space of dimension 3: a breakdown
    vals, _, _ = _band(W, A, sigma, 12, v0=v0)
    np.testing.assert_allclose(vals, _nearest(evals, sigma, 12), rtol=1e-9)


def test_too_few_steps_is_reported_not_returned(bumpy):
    W, A, evals, _ = bumpy
    sigma = evals[100] + 0.37 * (evals[101] - evals[100])
    with pytest.raises(lanczos.LanczosNoConvergence, match="of 40 eigenpairs converged in 45"):
        _band(W, A, sigma, 40, max_steps=45)


def test_a_shift_on_an_eigenvalue_is_refused_with_a_better_one(bumpy):
    """Found by the test above: at σ = λ₁₀₀ the band "converged" in 40 steps, every pair wrong."""
    W, A, evals, _ = bumpy
    with pytest.raises(lanczos.ShiftOnEigenvalue) as caught:
        _band(W, A, evals[100], 40)
    better = caught.value.better
    gaps = np.abs(evals - better)
    assert gaps.min() > 0.2 * np.diff(evals[99:102]).min()  # well clear of every eigenvalue


def test_a_band_whose_shift_lands_on_an_eigenvalue_moves_it(bumpy):
    W, A, evals, _ = bumpy
    band = eigensolver._solve_band(W.tocsr(), A, evals[100], 30, 1e-10, 1.0, None,
                                   order=eigensolver.fill_reducing_order(W))
    assert band.sigma != evals[100]
    np.testing.assert_allclose(band.evals, _nearest(evals, band.sigma, 30), rtol=1e-9)


def test_a_band_lanczos_cannot_finish_goes_to_arpack_and_says_so(bumpy, monkeypatch):
    W, A, evals, _ = bumpy

    def give_up(*args, **kwargs):
        raise lanczos.LanczosNoConvergence(3, 30, 190)

    monkeypatch.setattr(eigensolver, "shift_invert_lanczos", give_up)
    monkeypatch.setattr(eigensolver, "DENSE_LIMIT", 100)
    vals, _, report = eigensolver.solve_eigenpairs(W, A, 60, band_size=30, workers=1)
    np.testing.assert_allclose(vals, evals[:60], rtol=1e-8, atol=1e-9)
    assert any("ARPACK finished it" in w for w in report.warnings)


def test_band_zero_sits_below_the_spectrum_but_not_at_zero():
    """At σ = 0⁻ the zero mode's θ = 1/(0 − σ) swamps the other Ritz values (measured: a band
    of 80 at σ = −1e-8 never converged); band 0's shift keeps W − σA definite and θ within 21×."""
    for size in (30, 50, 80, 120):
        sigma = eigensolver.bottom_shift(size)
        top = 4 * np.pi * size  # Weyl on unit area
        assert sigma < 0 and (top - sigma) / -sigma < 25


def test_the_bottom_band_holds_the_bottom(bumpy):
    W, A, evals, _ = bumpy
    band = eigensolver._solve_band(W.tocsr(), A, eigensolver.bottom_shift(40), 40, 1e-10, 1.0, None,
                                   order=eigensolver.fill_reducing_order(W))
    assert band.sigma < 0 and band.lower == -np.inf
    np.testing.assert_allclose(band.evals, evals[:40], rtol=1e-9, atol=1e-9)


def test_a_long_thin_strip_keeps_its_lowest_pairs_accurate():
    """λ₁ of a 40 × 1 strip is ~1/2000 of the bottom band's top, where a relative residual is most
    fragile (an indefinite shift inside the spectrum, tried, left the dragon's λ₁ at 4e-8)."""
    v, f = grid(400, 10, width=40.0, height=1.0, jitter=0.2)
    op = build_operator(clean_mesh(v, f))
    vals, _vecs, report = eigensolver.solve_eigenpairs(op.stiffness, op.mass, 60, band_size=30, workers=1)
    exact = np.sort([np.pi ** 2 * (m * m / 1600 + q * q) for m in range(80) for q in range(3)])[:60]
    np.testing.assert_allclose(vals[1:12], exact[1:12], rtol=0.01)
    assert report.max_residual < 1e-8


def test_the_other_bands_are_planned_from_band_one_count():
    """Band 1 (placed by Weyl) found 111 eigenvalues below σ₁ = 1400: the rest share [143.5, 305)."""
    plan = eigensolver._plan_rest(300, 4, 85, 10, 1, 1400.0, 111)
    assert len(plan) == 2
    slope = 110 / 1400.0
    (s2, n2), (s3, n3) = plan
    assert n2 == n3 == 91
    np.testing.assert_allclose([1 + s2 * slope, 1 + s3 * slope], [143.5 + 45.5, 143.5 + 81 + 45.5])
    # band 1 much higher than planned: a band of its own fills the gap above band 0
    gap = eigensolver._plan_rest(300, 4, 85, 10, 1, 1400.0, 160)
    assert len(gap) == 3 and 1 + gap[0][0] * (159 / 1400.0) == pytest.approx(0.5 * (85 + 117.5))


def test_several_large_pieces_give_every_zero_mode_through_the_bands():
    """Repeated zero modes (one per piece) are what single-vector Lanczos skips; inertia catches
    them and deflation recovers them (n above the dense limit, so the bands run)."""
    parts = [icosphere(3), icosphere(3, radius=0.5), icosphere(3, radius=0.7)]
    v = np.concatenate([p[0] + [6 * i, 0, 0] for i, p in enumerate(parts)])
    offsets = np.cumsum([0] + [len(p[0]) for p in parts])
    f = np.concatenate([p[1] + o for p, o in zip(parts, offsets, strict=False)])
    op = build_operator(clean_mesh(v, f))
    vals, _vecs, report = eigensolver.solve_eigenpairs(op.stiffness, op.mass, 60, workers=1)
    assert report.zero_modes == 3 and report.method.startswith("band")
    dense = sla.eigh(op.stiffness.toarray(), np.diag(op.mass), eigvals_only=True, subset_by_index=[0, 59])
    np.testing.assert_allclose(vals, dense, rtol=1e-8, atol=1e-8)
