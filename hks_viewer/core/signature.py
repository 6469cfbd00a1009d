"""The Heat Kernel Signature and its distance (paper §§3–5).

- HKS, Eq. 4: kₜ(x,x) = Σᵢ e^{−λᵢt} φᵢ(x)², with Φᵀ A Φ = I.
- Heat trace: H(t) = Σᵢ e^{−λᵢt} = ∫ kₜ(x,x) dx.
- Scaled HKS (§5): kₜ(x,x) / H(t), whose integral over the surface is one at every t.
- Times (§5): T samples uniform in log t over [4 ln 10 / λ_k, 4 ln 10 / λ₂], λ₂ the first non-zero
  eigenvalue. Signatures of different shapes are comparable only on common times: pass the same
  ``times`` to every shape.
- Distance, Eq. 6: d[t1,t2](x,x') = (∫_{t1}^{t2} (s(x,t) − s(x',t))² d log t)^{1/2}, s the scaled HKS.
  Quadrature: the rectangle rule on the uniform log-t grid, d² ≈ Σⱼ Δ · (s(x,tⱼ) − s(x',tⱼ))²
  over the samples tⱼ in [t1, t2], Δ the log-t step. The paper's plain L2 norm of the sampled
  vectors is ours divided by √Δ; ours does not change with the number of samples, so one threshold
  means the same thing at T = 50 and T = 200.

Underflow: every exponential is taken relative to the smallest eigenvalue used, e^{−(λᵢ−λ_ref)t};
the factor e^{−λ_ref t} cancels in the scaled HKS and is applied to raw values at the end (the
authors multiply by e^{λ₂t} for the same reason).
"""

from __future__ import annotations

import numpy as np

from hks_viewer.core.errors import MeshError

LN10x4 = 4.0 * np.log(10.0)
#: float32 values below this are flushed to zero: denormal arithmetic is slow and adds nothing here.
FLOAT32_TINY = 1e-30


def log_times(tmin: float, tmax: float, n_times: int) -> np.ndarray:
    """``n_times`` samples uniform in log t over [tmin, tmax]."""
    if not (0 < tmin < tmax) or not np.isfinite(tmax):
        raise ValueError(f"need 0 < tmin < tmax, got tmin={tmin!r}, tmax={tmax!r}")
    if n_times < 2:
        raise ValueError("need at least two times")
    return np.geomspace(tmin, tmax, n_times)


def paper_times(evals: np.ndarray, n_times: int = 100, zero_modes: int | None = None) -> np.ndarray:
    """The paper's rule: [4 ln 10 / λ_k, 4 ln 10 / λ₂], λ₂ the first non-zero eigenvalue."""
    from hks_viewer.core.spectrum import count_zero_modes

    z = count_zero_modes(evals) if zero_modes is None else zero_modes
    nonzero = np.asarray(evals)[z:]
    if len(nonzero) < 2:
        raise MeshError("need at least two non-zero eigenvalues for the time range: increase k")
    return log_times(LN10x4 / nonzero[-1], LN10x4 / nonzero[0], n_times)


def shared_range(spectra_evals: list[np.ndarray],
                 zero_modes: list[int] | None = None) -> tuple[float, float] | None:
    """The intersection of the shapes' paper ranges [tmin, tmax], or None if they do not overlap."""
    ranges = [paper_times(ev, 2, None if zero_modes is None else zero_modes[i])
              for i, ev in enumerate(spectra_evals)]
    lo, hi = max(r[0] for r in ranges), min(r[-1] for r in ranges)
    return (float(lo), float(hi)) if lo < hi else None


def common_times(spectra_evals: list[np.ndarray], n_times: int = 100,
                 zero_modes: list[int] | None = None) -> np.ndarray:
    """Times shared by several shapes, so that their signatures are comparable (Fig. 8).

    The paper's range of each shape, intersected: tmin the largest of the tmins (every shape has
    enough eigenpairs there), tmax the smallest of the tmaxs. Shapes of very different sizes have
    no overlap; then the first shape's range is used and distances across shapes mean little.
    """
    shared = shared_range(spectra_evals, zero_modes)
    if shared is None:
        first = paper_times(spectra_evals[0], 2, None if zero_modes is None else zero_modes[0])
        shared = (first[0], first[-1])
    return log_times(shared[0], shared[1], n_times)


def log_position(times: np.ndarray, position: float) -> float:
    """The time ``position`` of the way along log t from the first time (0) to the last (1)."""
    lt = np.log(np.asarray(times, float)[[0, -1]])
    return float(np.exp(lt[0] + position * (lt[1] - lt[0])))


def log_step(times: np.ndarray) -> float:
    """Δ log t of a uniform log-t grid (checked)."""
    lt = np.log(np.asarray(times, float))
    steps = np.diff(lt)
    if len(steps) == 0:
        return 1.0
    if np.ptp(steps) > 1e-6 * abs(steps.mean()):
        raise ValueError("times must be uniform in log t")
    return float(steps.mean())


def _used(evals: np.ndarray, evecs: np.ndarray, drop_constant: bool):
    """The eigenpairs a signature uses; the authors' option drops the constant (first) pair."""
    if drop_constant:
        from hks_viewer.core.spectrum import count_zero_modes

        z = max(count_zero_modes(evals), 1)
        return evals[z:], evecs[:, z:]
    return evals, evecs


def heat_trace(evals: np.ndarray, times: np.ndarray, drop_constant: bool = False) -> np.ndarray:
    """H(t) = Σᵢ e^{−λᵢt} at each time, (T,)."""
    lam = np.asarray(evals, float)
    if drop_constant:
        from hks_viewer.core.spectrum import count_zero_modes

        lam = lam[max(count_zero_modes(lam), 1):]
    return np.exp(-np.outer(lam, np.asarray(times, float))).sum(axis=0)


def hks(
    evals: np.ndarray,
    evecs: np.ndarray,
    times: np.ndarray,
    scaled: bool = False,
    drop_constant: bool = False,
) -> np.ndarray:
    """kₜ(x,x) for every vertex and time, (n, T), in one BLAS product (Φ∘Φ) · e^{−λ tᵀ}.

    ``scaled`` divides by the heat trace H(t) (§5).
    """
    lam, phi = _used(np.asarray(evals, float), np.asarray(evecs), drop_constant)
    times = np.atleast_1d(np.asarray(times, float))
    ref = lam[0]
    decay = np.exp(-np.outer(lam - ref, times))  # (k, T), never underflows to all-zero
    decay[decay < 1e-300] = 0.0  # denormals make BLAS many times slower and add nothing
    values = np.empty((phi.shape[0], len(times)))
    for s in range(0, phi.shape[0], 8192):  # row blocks: no (n, k) temporary
        block = phi[s:s + 8192]
        values[s:s + 8192] = (block * block) @ decay
    if scaled:
        return values / decay.sum(axis=0)
    return values * np.exp(-ref * times)


class SignatureField:
    """Per-mesh store for the interactive path: Φ∘Φ and the scaled-HKS block, queried cheaply.

    Built once per spectrum and set of times (geometry-central's "compute once, query often"):
    a slider move costs one (n, k) · (k,) product (:meth:`at`), a pick one (n, T) · (T,) product
    (:meth:`distance_from`); neither touches the eigenvectors again.
    """

    def __init__(self, evals: np.ndarray, evecs: np.ndarray, times: np.ndarray,
                 drop_constant: bool = False, area: float | None = None):
        lam, phi = _used(np.asarray(evals, float), np.asarray(evecs), drop_constant)
        self.evals = lam
        self.times = np.asarray(times, float)
        self.log_step = log_step(self.times)
        # float32 copies for the queries: half the bytes to read, and the display needs no more
        self.phi2 = np.ascontiguousarray(phi * phi, dtype=np.float32)  # (n, k)
        self.phi2[self.phi2 < FLOAT32_TINY] = 0.0  # no denormals (4x slower products, measured)
        self.scaled = np.ascontiguousarray(hks(lam, phi, self.times, scaled=True))  # (n, T)
        self._scaled32 = self.scaled.astype(np.float32)
        self.trace = heat_trace(lam, self.times)
        # the scaled HKS integrates to one, so its typical value is 1 / area: the unit of distances
        self.area = float(area) if area is not None else float(1.0 / self.scaled[:, 0].mean())

    @property
    def n_vertices(self) -> int:
        return int(self.phi2.shape[0])

    def at(self, t: float, scaled: bool = False) -> np.ndarray:
        """kₜ(x,x) at any single t (not only at the samples), (n,)."""
        w = np.exp(-(self.evals - self.evals[0]) * t)
        w32 = w.astype(np.float32)
        w32[w32 < FLOAT32_TINY] = 0.0
        values = (self.phi2 @ w32).astype(np.float64)
        return values / w.sum() if scaled else values * np.exp(-self.evals[0] * t)

    def window(self, t1: float, t2: float) -> slice:
        """The samples tⱼ with t1 ≤ tⱼ ≤ t2 (a contiguous slice; at least one sample)."""
        lo, hi = min(t1, t2), max(t1, t2)
        eps = 1e-9 * self.log_step
        j1 = int(np.searchsorted(np.log(self.times), np.log(lo) - eps, side="left"))
        j2 = int(np.searchsorted(np.log(self.times), np.log(hi) + eps, side="right"))
        if j2 <= j1:  # a window between two samples: take the nearest one
            j = int(np.argmin(np.abs(np.log(self.times) - 0.5 * (np.log(lo) + np.log(hi)))))
            return slice(j, j + 1)
        return slice(j1, j2)

    def signature(self, vertex: int, t1: float | None = None, t2: float | None = None) -> np.ndarray:
        """Scaled HKS of one vertex over the window (all times by default)."""
        w = slice(None) if t1 is None else self.window(t1, t2)
        return self.scaled[vertex, w]

    def distance_from(self, vertex: int, t1: float, t2: float) -> np.ndarray:
        """d[t1,t2](x, ·) of Eq. 6 from one vertex to every vertex, (n,)."""
        w = self.window(t1, t2)
        d = self.distance_to_signature(self.scaled[vertex, w], w)
        d[vertex] = 0.0
        return d

    def distance_to_signature(self, signature: np.ndarray, w: slice) -> np.ndarray:
        """d[t1,t2] from a scaled-HKS vector on window ``w`` (e.g. of another shape on the same
        times) to every vertex. Differences are taken directly (no ‖a‖² + ‖b‖² − 2a·b
        cancellation), in row blocks that stay in cache, so the cost is one read of the window."""
        block = self._scaled32[:, w]
        sig = np.asarray(signature, np.float32)
        out = np.empty(self.n_vertices)
        for s in range(0, self.n_vertices, 4096):
            diff = block[s:s + 4096] - sig
            out[s:s + 4096] = np.einsum("ij,ij->i", diff, diff)
        return np.sqrt(out * self.log_step)

    def norm(self, vertex: int, t1: float, t2: float) -> float:
        """(∫ s(x,t)² d log t)^{1/2} over the window: the scale of distances from x."""
        row = self.scaled[vertex, self.window(t1, t2)]
        return float(np.sqrt((row @ row) * self.log_step))
