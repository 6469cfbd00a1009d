"""The k smallest eigenpairs of W φ = λ A φ (A diagonal), A-orthonormal and ascending.

Band-by-band shift-invert ("spectrum slicing", as in Vallet & Lévy's Manifold Harmonics): a Krylov
solver's cost grows with the square of the number of vectors it keeps, so instead of one call for
300 eigenpairs we run several of ~50–80 eigenpairs each, at shifts σ spread through the spectrum.
Each band is our own shift-invert Lanczos with partial reorthogonalisation
(:mod:`hks_viewer.core.lanczos`; ARPACK finishes a band it cannot).

- Band 0 sits below the spectrum (W − σA positive definite); band 1 is placed by Weyl's law
  (N(μ) ≈ pieces + μ/4π on unit area). Both start at once; band 1's inertia count, sent as soon
  as it has factorised, calibrates N(λ) and places the other bands while bands 0 and 1 run, so
  every band runs in parallel processes.
- A band holds the eigenvalues nearest σ, so it certifies that it holds *every* eigenvalue in
  (σ − d, σ + d), d its farthest one. Neighbouring bands overlap; we cut them at the widest gap inside
  the overlap (clusters of repeated eigenvalues stay whole) and refill any gap with another band.
- Completeness is checked with Sylvester's law of inertia: the number of negative pivots of the
  LDLᵀ factorisation of W − σA equals the number of eigenvalues below σ.
- Every result is checked: relative residuals ‖Wφ − λAφ‖ / ‖λAφ‖ (measured in each band's worker)
  and ‖ΦᵀAΦ − I‖ over all k. Nothing falls back silently to another solver; a failure raises
  :class:`SolverError` saying what failed.

The mesh is scaled to unit area inside the solver (so that shifts mean the same for any input
scale) and eigenpairs are scaled back. Small problems (n ≤ ``DENSE_LIMIT``) use dense LAPACK.
"""

from __future__ import annotations

import itertools
import multiprocessing as mp
import os
import queue
import threading
import time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
from scipy.sparse.linalg import ArpackNoConvergence, LinearOperator, eigsh, splu
from threadpoolctl import threadpool_limits

from hks_viewer.core.errors import Cancelled, SolverError
from hks_viewer.core.lanczos import LanczosNoConvergence, ShiftOnEigenvalue, shift_invert_lanczos

DENSE_LIMIT = 1500
BAND_SIZE = 50
#: A relative residual above this is a failed solve.
RESIDUAL_LIMIT = 1e-6
#: The eigenvectors are made A-orthonormal again when ΦᵀAΦ is further than this from I: within
#: a band (in its worker, cheap) at 1e-12, over all k at 1e-9 (pairs from different bands are
#: A-orthogonal to ~2e-10 at 100k vertices; a pass over all costs a second there).
BAND_ORTHONORMAL_TO = 1e-12
ORTHONORMAL_TO = 1e-9
#: Eigenvalues below this fraction of λ_k count as zero modes (one per piece, Neumann).
ZERO_MODE_RATIO = 1e-9
#: Below this many vertices the bands run in this process (worker start-up would not pay off).
PARALLEL_MIN_VERTICES = 8_000
PARALLEL_SPAWN_MIN_VERTICES = 40_000
#: Lanczos steps allowed per wanted pair before ARPACK takes over the band (~2.1 are needed).
LANCZOS_STEPS_PER_PAIR = 3

ProgressFn = Callable[[str, float], None]
CancelFn = Callable[[], bool]


@dataclass
class SolveReport:
    """How a spectrum was computed, and how good it is."""

    method: str
    k: int
    seconds: float = 0.0
    bands: int = 0
    shifts: list[float] = field(default_factory=list)
    workers: int = 1
    max_residual: float = 0.0
    orthonormality_error: float = 0.0
    zero_modes: int = 0
    ordering: str = ""
    warnings: list[str] = field(default_factory=list)


# ------------------------------------------------------------------------------ factorisation


def fill_reducing_order(W: sp.spmatrix) -> tuple[np.ndarray, str]:
    """A symmetric fill-reducing vertex order for W − σA (the same for every σ), and its name.

    METIS nested dissection (pymetis) where installed: on a 100k-vertex surface it halved the
    factor's fill against SuperLU's minimum degree and made the factorisation 4× faster. Otherwise
    a fixed random relabelling, after which SuperLU's minimum degree avoids the heavy fill that some
    structured vertex orders (e.g. subdivided icosahedra) cause.
    """
    n = W.shape[0]
    try:
        import pymetis

        G = sp.csr_matrix(W, copy=True)
        G.setdiag(0)
        G.eliminate_zeros()
        adjacency = pymetis.CSRAdjacency(G.indptr, G.indices)
        perm = np.asarray(pymetis.nested_dissection(adjacency)[0], dtype=np.int64)
        if len(perm) == n and np.array_equal(np.sort(perm), np.arange(n)):
            return perm, "METIS nested dissection"
    except Exception:  # not installed, or METIS refused the graph: the fallback below is exact too
        pass
    return np.random.default_rng(12345).permutation(n), "minimum degree"


def _cholmod():
    """scikit-sparse's CHOLMOD where it is installed (an optional extra: it builds from source)."""
    if os.environ.get("HKS_VIEWER_FACTOR", "").lower() == "superlu":
        return None
    try:
        from sksparse.cholmod import cholesky

        return cholesky
    except Exception:  # not installed, or its SuiteSparse library is missing
        return None


class ShiftedFactor:
    """A factorisation of W − σA that solves and counts the eigenvalues below σ (the inertia).

    CHOLMOD's simplicial LDLᵀ where scikit-sparse is installed: it accepts indefinite shifts, D's
    negative entries are the inertia, and its solves were 2.1× faster than SuperLU's at 100k
    vertices (half the factor: L only). Otherwise SciPy's SuperLU with a symmetric ordering and no
    off-diagonal pivoting: rows and columns are permuted alike and the signs of U's diagonal are
    those of D in LDLᵀ. ``order`` from :func:`fill_reducing_order` is computed once and reused for
    every shift: given METIS's order, CHOLMOD skips its own analysis (0.96 → 0.57 s a factor at
    100k vertices, the same fill).
    """

    def __init__(self, W: sp.csr_matrix, A: np.ndarray, sigma: float,
                 order: tuple[np.ndarray, str] | None = None):
        self.sigma = sigma
        cholesky = _cholmod()
        perm, how = order if order is not None else fill_reducing_order(W)
        given = how.startswith("METIS")
        M = W - sigma * sp.diags(A)
        if cholesky is not None:
            self.backend = "CHOLMOD"
            self.perm = perm if given else None
            try:
                if given:
                    self._chol = cholesky(sp.csc_matrix(M.tocsr()[perm][:, perm]), mode="simplicial",
                                          ordering_method="natural")
                else:
                    self._chol = cholesky(sp.csc_matrix(M), mode="simplicial", ordering_method="metis")
                d = self._chol.D()
            except Exception as exc:  # CholmodError on a (numerically) singular shift
                raise RuntimeError(f"singular factor ({exc})") from None
            self.negative_pivots = int((d < 0).sum())
        else:
            self.backend = "SuperLU"
            self.perm = perm
            self.lu = splu(
                M.tocsr()[perm][:, perm].tocsc(),
                permc_spec="NATURAL" if given else "MMD_AT_PLUS_A",
                diag_pivot_thresh=0.0,
                options={"SymmetricMode": True},
            )
            d = self.lu.U.diagonal()
            symmetric_perm = np.array_equal(self.lu.perm_r, self.lu.perm_c)
            self.negative_pivots = int((d < 0).sum()) if symmetric_perm else None
        if not np.isfinite(d).all() or (np.abs(d) == 0).any():
            raise RuntimeError("singular factor")

    def solve(self, b: np.ndarray) -> np.ndarray:
        if self.perm is None:
            return self._chol(b)
        x = np.empty_like(b)
        x[self.perm] = self._chol(b[self.perm]) if self.backend == "CHOLMOD" else self.lu.solve(b[self.perm])
        return x


def _factor_near(W, A, sigma: float, scale: float, order=None) -> ShiftedFactor:
    """Factor at σ, nudging σ if it lands (numerically) on an eigenvalue."""
    last = None
    for attempt in range(4):
        s = sigma + attempt * 1e-7 * scale
        try:
            return ShiftedFactor(W, A, s, order)
        except RuntimeError as exc:
            last = exc
    raise SolverError(f"cannot factorise W - sigma*A near sigma={sigma:.6g}: {last}")


# ------------------------------------------------------------------------------------- bands


@dataclass
class Band:
    """One shift's eigenpairs and the interval it certifies complete."""

    sigma: float
    evals: np.ndarray
    evecs: np.ndarray | None
    negative_pivots: int | None
    lower: float  # every eigenvalue in (lower, upper) is in this band
    upper: float
    notes: list[str] = field(default_factory=list)
    #: per pair: ‖Wφ − λAφ‖, ‖Aφ‖ and ‖φ‖, computed where the band ran (the check's numerators and
    #: both of its denominators: whether a pair is a zero mode is decided on the whole spectrum)
    residual_parts: np.ndarray | None = None


def _solve_band(W, A, sigma: float, nev: int, tol: float, scale: float, cancel: CancelFn | None,
                seed: int = 0, deflate: np.ndarray | None = None, order=None,
                announce: Callable[[float, int | None], None] | None = None) -> Band:
    """Eigenpairs nearest σ. ``deflate`` (n, p), A-orthonormal eigenvectors already known, are
    projected out of the shift-inverted operator so that missing copies of a repeated eigenvalue
    (which single-vector Lanczos can skip) become visible. ``announce(σ, count)`` is told the
    inertia count as soon as the factor exists."""
    n = W.shape[0]
    nev = min(nev, n - 2)
    factor = _factor_near(W, A, sigma, scale, order)
    if announce is not None:  # the inertia count plans the other bands long before this one ends
        announce(factor.sigma, factor.negative_pivots)
    calls = [0]

    def project(y):
        return y if deflate is None else y - deflate @ (deflate.T @ (A * y))

    def shifted_solve(b):  # reads `factor` when called: the retry below may replace it
        return project(factor.solve(b))

    def apply(x):  # ARPACK's operator: the same, checking for a cancel (our Lanczos checks itself)
        calls[0] += 1
        if cancel is not None and calls[0] % 16 == 0 and cancel():
            raise Cancelled("computation cancelled")
        return shifted_solve(x)

    v0 = project(np.random.default_rng(seed).standard_normal(n))
    notes = []
    try:
        for attempt in range(3):
            try:
                vals, vecs, _ = shift_invert_lanczos(shifted_solve, A, factor.sigma, nev, tol, v0,
                                                     LANCZOS_STEPS_PER_PAIR * nev + 100, cancel)
                break
            except ShiftOnEigenvalue as exc:  # move the shift off the eigenvalue and start again
                if attempt == 2:
                    raise SolverError(f"cannot place a shift near sigma={sigma:.6g}: {exc}") from None
                factor = _factor_near(W, A, exc.better, scale, order)
    except LanczosNoConvergence as exc:  # ARPACK, with restarts, from the same start; checked below
        notes.append(f"band at sigma={factor.sigma:.4g}: {exc}; ARPACK finished it")
        vals, vecs = _arpack_band(W, A, nev, factor.sigma, LinearOperator((n, n), matvec=apply,
                                                                         dtype=np.float64), tol, v0)
    if (np.diff(vals) < 0).any():  # ARPACK usually returns them ascending: no copy then
        order = np.argsort(vals)
        vals, vecs = vals[order], vecs[:, order]
    vecs = np.asfortranarray(vecs)
    _orthonormalise(vecs, A, BAND_ORTHONORMAL_TO)
    parts = _residual_parts(W, A, vals, vecs)
    d = np.abs(vals - factor.sigma).max()
    margin = 1e-7 * max(d, abs(factor.sigma), 1e-12)  # a cluster at the far edge may be cut
    below_all = factor.sigma < 0
    return Band(
        sigma=factor.sigma,
        evals=vals,
        evecs=vecs,
        negative_pivots=factor.negative_pivots,
        lower=-np.inf if below_all else factor.sigma - d + margin,
        upper=factor.sigma + d - margin,
        notes=notes,
        residual_parts=parts,
    )


def _orthonormalise(V: np.ndarray, A: np.ndarray, tolerance: float, block: int = 16384) -> float:
    """Make Vᵀ A V = I in place (one Cholesky factor of the Gram matrix, n·m² flops) when it is
    off by more than ``tolerance``; returns max |Vᵀ A V − I| before. By row blocks: no (n, m)
    temporary."""
    m = V.shape[1]
    G = np.zeros((m, m))
    for r in range(0, len(V), block):
        rows = V[r:r + block]
        G += rows.T @ (A[r:r + block, None] * rows)
    err = float(np.abs(G - np.eye(m)).max())
    if tolerance < err <= 1e-3:
        L = np.linalg.cholesky(G)
        for r in range(0, len(V), block):
            V[r:r + block] = sla.solve_triangular(L, V[r:r + block].T, lower=True).T
    return err


def _residual_parts(W, A, evals, V, chunk: int = 32) -> np.ndarray:
    """(m, 3): ‖Wφ − λAφ‖, ‖Aφ‖, ‖φ‖ of each column, in column chunks (no (n, m) temporaries)."""
    parts = np.empty((V.shape[1], 3))
    for c in range(0, V.shape[1], chunk):
        X = np.ascontiguousarray(V[:, c:c + chunk])
        AX = A[:, None] * X
        R = W @ X
        R -= AX * evals[c:c + chunk]
        parts[c:c + chunk, 0] = np.sqrt(np.einsum("ij,ij->j", R, R))
        parts[c:c + chunk, 1] = np.sqrt(np.einsum("ij,ij->j", AX, AX))
        parts[c:c + chunk, 2] = np.sqrt(np.einsum("ij,ij->j", X, X))
    return parts


def _arpack_band(W, A, nev, sigma, op, tol, v0):
    """ARPACK's implicitly restarted Lanczos: slower here, kept for a band our Lanczos cannot finish."""
    n = W.shape[0]
    M = sp.diags(A).tocsr()
    for ncv in (min(n - 1, max(int(1.5 * nev) + 1, 40)), min(n - 1, 2 * nev + 1)):
        try:
            return eigsh(W, k=nev, M=M, sigma=sigma, which="LM", OPinv=op, ncv=ncv, tol=tol, v0=v0)
        except ArpackNoConvergence as exc:
            found = len(exc.eigenvalues)
    raise SolverError(f"no convergence at sigma={sigma:.6g} ({found} of {nev} eigenpairs, "
                      "Lanczos and ARPACK)")


# -------------------------------------------------------------------------- worker processes

_WORKER: dict[str, object] = {}


def _worker_init(W, A, tol, scale, order, cancel_event, counts):
    _WORKER.update(W=W, A=A, tol=tol, scale=scale, order=order, cancel=cancel_event, counts=counts)
    threadpool_limits(1)


def _worker_band(sigma: float, nev: int, announce: bool = False) -> Band:
    ev = _WORKER["cancel"]
    tell = (lambda s, c: _WORKER["counts"].put((s, c))) if announce else None
    return _solve_band(_WORKER["W"], _WORKER["A"], sigma, nev, _WORKER["tol"], _WORKER["scale"],
                       ev.is_set, order=_WORKER["order"], announce=tell)


# --------------------------------------------------------------------------------- the solver


def solve_eigenpairs(
    W: sp.spmatrix,
    A: np.ndarray,
    k: int,
    tol: float = 1e-10,
    band_size: int | None = None,
    workers: int | None = None,
    progress: ProgressFn | None = None,
    cancel: CancelFn | None = None,
) -> tuple[np.ndarray, np.ndarray, SolveReport]:
    """The k smallest eigenpairs of W φ = λ A φ: evals (k,) ascending, evecs (n, k), Φᵀ A Φ = I.

    W : (n, n) sparse symmetric PSD ; A : (n,) positive vertex areas.
    ``progress(stage, fraction)`` is called as bands finish; ``cancel()`` returning True stops the
    work with :class:`Cancelled`.
    """
    t0 = time.perf_counter()
    W = sp.csr_matrix(W, dtype=np.float64)
    A = np.asarray(A, dtype=np.float64)
    n = W.shape[0]
    if n < 2:
        raise SolverError("need at least two vertices")
    report = SolveReport(method="", k=k)
    if k > n:
        report.warnings.append(f"k={k} exceeds the {n} vertices; computing all {n}")
        k = n
    report.k = k
    total_area = float(A.sum())
    An = A / total_area  # unit area: eigenvalues mu = lambda * area
    progress = progress or (lambda stage, fraction: None)

    with threadpool_limits(1):
        if n <= DENSE_LIMIT or k > n - 3:
            report.method = "dense (LAPACK)"
            mu, phi = _dense(W, An, k)
            parts = None
        else:
            backend = "CHOLMOD" if _cholmod() is not None else "SuperLU"
            report.method = f"band-by-band shift-invert ({backend})"
            mu, phi, parts = _bands(W, An, k, tol, band_size, workers, progress, cancel, report)
        _check(W, An, mu, phi, report, parts)  # on unit area: relative residuals do not change
        evals = mu / total_area
        phi /= np.sqrt(total_area)
        evecs = phi
    report.seconds = time.perf_counter() - t0
    progress("eigensolver", 1.0)
    return evals, evecs, report


def _dense(W, An, k):
    vals, vecs = sla.eigh(W.toarray(), np.diag(An), subset_by_index=[0, k - 1])
    return vals, vecs


def default_band_size(n: int) -> int:
    """Eigenpairs per band. Measured here: 50 is best to ~50k vertices; beyond, the factor fills in
    (a solve costs more) and 80 a band was 25 % cheaper per eigenpair at 100k."""
    return BAND_SIZE if n < 50_000 else 80


def _band_layout(k: int, preferred: int, workers: int) -> tuple[int, int, int]:
    """(bands, eigenpairs a band, overlap) covering k: a multiple of the workers when that keeps
    bands within 1.25 × the preferred size, so that no process idles in the last round."""
    overlap = max(6, preferred // 8)
    n_bands = max(1, int(np.ceil(k / (preferred - overlap))))
    if workers > 1 and n_bands > workers:
        down = workers * (n_bands // workers)
        n_bands = down if int(np.ceil(k / down)) + overlap <= 1.25 * preferred else (
            workers * int(np.ceil(n_bands / workers)))
    return n_bands, int(np.ceil(k / n_bands)) + overlap, overlap


def bottom_shift(size: int) -> float:
    """Band 0's shift, below the whole spectrum (W − σA positive definite).

    Not at 0⁻: the zero mode's θ = 1/(0 − σ) would dwarf the band's other θ and swamp their
    accuracy in the tridiagonal eigensolve (a band at σ = −1e-8 never converged). At 5 % of the
    band's expected top (Weyl: μ ≈ 4π·size on unit area) the θ span only ~20×. Not inside the
    spectrum either: with 40 % of the band below σ it took 144–160 Lanczos steps instead of 200 for
    80 pairs at 100k, but the indefinite solves limited the lowest pairs' relative residual to
    ~ε·σ/λ (4e-8 for the dragon's λ₁, σ/λ₁ = 140).
    """
    return -0.05 * 4.0 * np.pi * size


def _second_shift(pieces: int, size: int, overlap: int) -> float:
    """Band 1's shift from Weyl's law alone (unit area: N(μ) ≈ pieces + μ/4π), aimed a quarter of an
    overlap low: measured on eight meshes here, N(4π·120) was 117–128, so a gap to band 0 is rare
    (and :func:`_plan_rest` gives it a band of its own)."""
    centre = (size - overlap) + size / 2 - overlap / 4
    return 4.0 * np.pi * max(centre - pieces, 1.0)


def _plan_rest(k: int, n_bands: int, size: int, overlap: int, pieces: int, sigma1: float,
               count1: int | None) -> list[tuple[float, int]]:
    """(shift, eigenpairs) of the bands after band 0 (indices [0, size)) and band 1 (at σ₁, with
    count₁ eigenvalues below it, so indices ≈ count₁ ± size/2).

    The counting function is modelled as N(μ) ≈ pieces + c·μ (Weyl's law on a surface), c from
    Sylvester's count at σ₁ — band 1's own factorisation, so no extra one. A gap between bands 0
    and 1 gets a band of its own; the indices above band 1 up to k are shared out evenly among
    the remaining bands, each overlapping the next.
    """
    if count1 is not None and count1 > pieces + 10:
        slope = (count1 - pieces) / sigma1
    else:
        slope, count1 = 1.0 / (4.0 * np.pi), int(pieces + sigma1 / (4.0 * np.pi))

    def shift(index: float) -> float:
        return max(index - pieces, 1.0) / slope

    plan = []
    bottom1 = count1 - size / 2
    if bottom1 > size - overlap / 2:
        plan.append((shift(0.5 * (size + bottom1)), size))
    start = count1 + size / 2 - overlap  # the first index above band 1 still to cover
    rest = n_bands - 2
    if rest > 0 and start + overlap < k:
        per = int(np.ceil((k + overlap / 2 - start) / rest)) + overlap
        for j in range(rest):
            plan.append((shift(start + j * (per - overlap) + per / 2), per))
    return plan


def _run_bands_in_processes(W, An, k, tol, scale, order, size, overlap, n_workers, can_fork,
                            first_shifts, rest_shifts, bands, report_progress, cancel) -> None:
    """Solve the bands (and any refills) in a pool of worker processes. Bands 0 and 1 need no
    planning and start at once; band 1's worker sends its inertia count as soon as it has
    factorised, and the other bands are planned from it while bands 0 and 1 run."""
    ctx = mp.get_context("fork" if can_fork else "spawn")
    event, counts = ctx.Event(), ctx.Queue()
    pool = ProcessPoolExecutor(n_workers, mp_context=ctx, initializer=_worker_init,
                               initargs=(W, An, tol, scale, order, event, counts))

    def stop_if_cancelled():
        if cancel is not None and cancel():
            event.set()
            raise Cancelled("computation cancelled")

    try:
        first = first_shifts()
        pending = {pool.submit(_worker_band, first[0][0], first[0][1])}
        todo = []
        if len(first) > 1:
            second = pool.submit(_worker_band, first[1][0], first[1][1], True)
            pending.add(second)
            while True:
                try:
                    todo = rest_shifts(*counts.get(timeout=0.1))
                    break
                except queue.Empty:
                    stop_if_cancelled()
                    if second.done():  # ended (or failed: its error says why) unheard
                        band = second.result()
                        todo = rest_shifts(band.sigma, band.negative_pivots)
                        break
        n_planned = len(todo) + len(first)
        while todo or pending:
            pending |= {pool.submit(_worker_band, s, nev) for s, nev in todo}
            while pending:
                done, pending = wait(pending, timeout=0.1, return_when=FIRST_COMPLETED)
                stop_if_cancelled()
                for fut in done:
                    bands.append(fut.result())
                    report_progress()
            todo = [(s, size) for s in _next_shifts(bands, k, size, overlap)]
            if len(bands) > 2 * n_planned + 12:
                raise SolverError("band-by-band solver could not cover the spectrum (gaps remain)")
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _bands(W, An, k, tol, band_size, workers, progress, cancel, report):
    n = W.shape[0]
    scale = max(abs(W.diagonal()).max() / An.min(), 1.0) * 1e-6
    if cancel is not None and cancel():
        raise Cancelled("computation cancelled")
    n_workers = workers if workers is not None else min(2, os.cpu_count() or 1)
    # fork is cheap but unsafe beside other threads (the window computes in a Qt thread, which
    # Python sees as a dummy thread); spawn costs a second of start-up, worth it on big meshes only
    can_fork = threading.current_thread() is threading.main_thread() and threading.active_count() == 1
    parallel = n_workers > 1 and n >= (PARALLEL_MIN_VERTICES if can_fork else PARALLEL_SPAWN_MIN_VERTICES)
    n_bands, size, overlap = _band_layout(k, band_size or default_band_size(n),
                                          n_workers if parallel else 1)
    parallel = parallel and n_bands > 1
    report.workers = n_workers if parallel else 1
    bands: list[Band] = []
    order = fill_reducing_order(W)
    report.ordering = order[1]

    def report_progress():
        progress("eigensolver", min(0.99, _count_below(bands, _contiguous_upper(bands)) / k))

    from scipy.sparse.csgraph import connected_components

    pieces = connected_components(W, directed=False)[0]

    def first_shifts():
        """Band 0 below the spectrum and, when there are more, band 1 placed by Weyl's law."""
        first = [(bottom_shift(size), size)]
        return first if n_bands == 1 else [*first, (_second_shift(pieces, size, overlap), size)]

    def rest_shifts(sigma1, count1):
        return _plan_rest(k, n_bands, size, overlap, pieces, sigma1, count1)

    try:
        return _bands_checked(W, An, k, tol, scale, order, size, overlap, n_bands, n_workers,
                              can_fork, parallel, first_shifts, rest_shifts, bands, report_progress,
                              cancel, report)
    except (Cancelled, SolverError):
        raise
    except Exception as exc:  # ARPACK or a worker raised something unexpected: say what
        raise SolverError(f"eigensolver failed: {type(exc).__name__}: {exc}") from None


def _bands_checked(W, An, k, tol, scale, order, size, overlap, n_bands, n_workers, can_fork, parallel,
                   first_shifts, rest_shifts, bands, report_progress, cancel, report):
    if parallel:
        try:
            _run_bands_in_processes(W, An, k, tol, scale, order, size, overlap, n_workers, can_fork,
                                    first_shifts, rest_shifts, bands, report_progress, cancel)
        except (Cancelled, SolverError):
            raise
        except (BrokenProcessPool, RuntimeError, OSError) as exc:
            # the workers could not start (e.g. a script without a __main__ guard under spawn):
            # the same bands run here, one after another
            report.warnings.append(f"worker processes failed ({type(exc).__name__}); "
                                   "bands ran in one process")
            report.workers = 1
            bands.clear()
            parallel = False
    if not parallel:
        todo = first_shifts()
        while todo:
            for s, nev in todo:
                bands.append(_solve_band(W, An, s, nev, tol, scale, cancel, order=order))
                report_progress()
            if len(bands) == 2 and n_bands > 1:  # band 1 has run: its count plans the rest
                todo = rest_shifts(bands[1].sigma, bands[1].negative_pivots)
                if todo:
                    continue
            todo = [(s, size) for s in _next_shifts(bands, k, size, overlap)]
            if len(bands) > 2 * n_bands + 12:
                raise SolverError("band-by-band solver could not cover the spectrum (gaps remain)")
    report.shifts = [float(b.sigma) for b in sorted(bands, key=lambda b: b.sigma)]
    report.warnings.extend(note for b in bands for note in b.notes)
    return _finish(W, An, bands, k, tol, scale, cancel, report, order)


def _sorted_intervals(bands):
    return sorted(((b.lower, b.upper) for b in bands), key=lambda iv: iv[0])


def _contiguous_upper(bands) -> float:
    """Top of the certified range that starts at the bottom of the spectrum."""
    ivs = _sorted_intervals(bands)
    hi = ivs[0][1]
    for lo, up in ivs[1:]:
        if lo > hi:
            break
        hi = max(hi, up)
    return hi


def _next_shifts(bands, k: int, band_size: int, overlap: int) -> list[float]:
    """Shifts for new bands: one inside each gap between certified intervals, else one above."""
    ivs = _sorted_intervals(bands)
    shifts = []
    hi = ivs[0][1]
    for lo, up in ivs[1:]:
        if lo > hi:
            shifts.append(0.5 * (lo + hi))
        hi = max(hi, up)
    if shifts:
        return shifts
    if _count_below(bands, hi) >= k:
        return []
    top = max(bands, key=lambda b: b.upper)
    spacing = max((top.evals[-1] - top.evals[0]) / max(len(top.evals) - 1, 1), 1e-12)
    return [hi + (band_size / 2 - overlap) * spacing]


def _count_below(bands, hi: float) -> int:
    ordered = sorted(bands, key=lambda b: b.sigma)
    cuts = _cuts(ordered)
    return sum(int(((b.evals >= lo) & (b.evals < up) & (b.evals < hi)).sum())
               for b, (lo, up) in zip(ordered, cuts, strict=True))


def _cuts(ordered) -> list[tuple[float, float]]:
    """Ownership interval [lo, up) of each band (sorted by sigma): cut at the widest gap in overlaps."""
    bounds = [-np.inf]
    for a, b in itertools.pairwise(ordered):
        lo, hi = b.lower, a.upper
        if lo > hi:  # no overlap: the gap was refilled by another band, or this is a true gap
            bounds.append(0.5 * (lo + hi))
            continue
        vals = np.concatenate([a.evals, b.evals])
        vals = np.sort(vals[(vals > lo) & (vals < hi)])
        pts = np.concatenate([[lo], vals, [hi]])
        g = np.argmax(np.diff(pts))
        bounds.append(0.5 * (pts[g] + pts[g + 1]))
    bounds.append(np.inf)
    return list(itertools.pairwise(bounds))


def _merge(bands, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Every band's certified eigenvalues (all of them, ascending: the inertia check counts them)
    and the k lowest pairs: (all eigenvalues, eigenvalues (m,), vectors (n, m), residual parts)."""
    ordered = sorted(bands, key=lambda b: b.sigma)
    picks = []
    for b, (lo, up) in zip(ordered, _cuts(ordered), strict=True):
        sel = (b.evals >= lo) & (b.evals < up) & (b.evals > b.lower) & (b.evals < b.upper)
        picks.append(np.flatnonzero(sel))
    mu = np.concatenate([b.evals[p] for b, p in zip(ordered, picks, strict=True)])
    order = np.argsort(mu, kind="stable")
    m = min(k, len(mu))
    column = np.full(len(mu), -1, np.int64)
    column[order[:m]] = np.arange(m)  # where each kept pair goes in ascending order
    phi = np.empty((ordered[0].evecs.shape[0], m), order="F")  # column copies are contiguous
    parts = np.empty((m, 3))
    at = 0
    for b, p in zip(ordered, picks, strict=True):
        cols = column[at:at + len(p)]
        kept = cols >= 0
        phi[:, cols[kept]] = b.evecs[:, p[kept]]
        parts[cols[kept]] = b.residual_parts[p[kept]]
        at += len(p)
        b.evecs = None  # free as we go (the bands hold most of the memory)
    return mu[order], mu[order[:m]], phi, parts


def _inertia_mismatch(bands, mu: np.ndarray, k: int):
    """First shift where Sylvester's count disagrees with the eigenvalues found below it.

    Returns (previous shift or −inf, shift, missing count) or None when every checked shift agrees.
    """
    top = mu[k - 1] if len(mu) >= k else np.inf
    prev = -np.inf
    for b in sorted(bands, key=lambda b: b.sigma):
        if b.negative_pivots is None or b.sigma <= 0:
            continue
        if b.sigma > top and len(mu) >= k:
            break
        delta = b.negative_pivots - int((mu < b.sigma).sum())
        if delta != 0:
            return prev, b.sigma, delta
        prev = b.sigma
    return None


def _finish(W, An, bands, k, tol, scale, cancel, report, order=None):
    """Merge the bands, then prove completeness by inertia, recovering skipped repeated copies.
    Returns the k lowest (eigenvalues, vectors, residual parts)."""
    mu, vals, phi, parts = _merge(bands, k)
    for _ in range(8):
        bad = _inertia_mismatch(bands, mu, k)
        if bad is None:
            break
        lo, sigma, missing = bad
        if missing < 0:
            raise SolverError(
                f"completeness check failed below sigma={sigma:.6g}: {-missing} eigenvalues "
                "counted twice"
            )
        # deflate what is known around sigma; the missing copies are then the nearest ones
        width = sigma - max(lo, 0.0)
        near = (vals > lo - width) & (vals < sigma + width)
        extra = _solve_band(W, An, sigma, missing + 6, tol, scale, cancel, seed=len(bands),
                            deflate=phi[:, near], order=order)
        new = (extra.evals > lo) & (extra.evals < sigma)
        if not new.any():
            break
        report.warnings.append(
            f"recovered {int(new.sum())} repeated eigenvalue(s) below sigma={sigma:.4g} by deflation"
        )
        mu = np.sort(np.concatenate([mu, extra.evals[new]]))
        vals = np.concatenate([vals, extra.evals[new]])
        phi = np.hstack([phi, extra.evecs[:, new]])
        parts = np.concatenate([parts, extra.residual_parts[new]])
        ascending = np.argsort(vals, kind="stable")[:k]
        vals, phi, parts = vals[ascending], phi[:, ascending], parts[ascending]
    bad = _inertia_mismatch(bands, mu, k)
    if bad is not None:
        raise SolverError(
            f"completeness check failed at sigma={bad[1]:.6g}: {bad[2]} eigenvalue(s) missing "
            "(inertia count)"
        )
    if len(vals) < k:
        raise SolverError(f"only {len(vals)} of {k} eigenpairs were found")
    report.bands = len(bands)
    return vals, np.asfortranarray(phi), parts


def _check(W, A, evals, evecs, report: SolveReport, parts: np.ndarray | None = None) -> None:
    """Residual and A-orthonormality checks; makes Φᵀ A Φ = I to ``ORTHONORMAL_TO`` in place; raises
    on a failed solve. ``parts`` (:func:`_residual_parts`, from the bands) saves recomputing the
    residuals when the vectors did not have to change here."""
    if not (np.isfinite(evals).all() and np.isfinite(evecs).all()):
        raise SolverError("the eigensolver returned NaN or infinite values")
    with threadpool_limits(os.cpu_count() or 1):  # the band workers are done: use every core
        err = _orthonormalise(evecs, A, ORTHONORMAL_TO)
    report.orthonormality_error = err
    if err > 1e-3:
        raise SolverError(f"eigenvectors are far from A-orthonormal (max |PhiT A Phi - I| = {err:.1e})")
    if parts is None or err > ORTHONORMAL_TO:
        parts = _residual_parts(W, A, evals, evecs)
    lam_k = max(abs(evals[-1]), 1e-300)
    zero = np.abs(evals) < ZERO_MODE_RATIO * lam_k
    w_norm = abs(W).sum(axis=1).max()
    denom = np.where(zero, w_norm * parts[:, 2], np.abs(evals) * parts[:, 1])
    rel = parts[:, 0] / np.maximum(denom, 1e-300)
    report.max_residual = float(rel.max())
    report.zero_modes = int(zero.sum())
    if report.max_residual > RESIDUAL_LIMIT:
        worst = int(np.argmax(rel))
        raise SolverError(
            f"eigenpair {worst} did not converge: relative residual {rel[worst]:.2e} "
            f"(limit {RESIDUAL_LIMIT:.0e})"
        )
