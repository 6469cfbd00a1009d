"""Shift-invert Lanczos with partial reorthogonalisation, for one band of W φ = λ A φ.

The operator is S = (W − σA)⁻¹A, self-adjoint in the A-inner product; its largest |θ| are the
eigenvalues λ = σ + 1/θ nearest the shift σ. Lanczos builds an A-orthonormal Krylov basis of S
and a tridiagonal T whose eigenvalues (Ritz values) converge to those θ.

Why not ARPACK: at 100k vertices ARPACK spent as long on its own work as on the solves, because
it keeps the basis fully orthogonal at every step (and restarts). In floating point a Lanczos
basis only loses orthogonality as Ritz values converge, and *semi*-orthogonality is enough for
accurate Ritz pairs (Simon, "The Lanczos algorithm with partial reorthogonalization", Math. Comp.
1984). We estimate the loss with Simon's ω-recurrence (no extra products) and reorthogonalise
only when it passes ``REORTHOGONALISE_AT``, two steps in a row, as Simon prescribes. Measured on a
100k-vertex band of 80 pairs: 3.8 s against ARPACK's 7.1 s, 168 solves instead of 185 and the
rest of the work 2.4× smaller; the Ritz vectors come out A-orthonormal to ~5e-10 with relative
residuals ~2e-10.

No restarts: the basis grows until every wanted Ritz value has converged (~2 vectors a pair).
The Ritz vectors are "purified" by one more application of S, as ARPACK does in shift-invert
mode, which damps the high-frequency part of their error.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.linalg import eigh_tridiagonal

from hks_viewer.core.errors import Cancelled

EPS = float(np.finfo(np.float64).eps)
#: Reorthogonalise when the estimated |q_j · A q_i| passes this. Measured on a 100k band of 80: ε^¾,
#: 98 reorthogonalisations in 168 steps, residuals 2e-10; √ε (Simon's semi-orthogonality), 56, but
#: residuals 4e-7; ε^0.65, 74, 2e-9 (prototype: 4.5, 4.0 and 4.1 s a band).
REORTHOGONALISE_AT = EPS ** 0.75
CHECK_EVERY = 8
#: A Ritz value this many times larger than the next means σ sits (nearly) on an eigenvalue: the
#: tridiagonal eigensolve is accurate to ε·max|θ| only, so the other pairs would be garbage (the
#: residual estimates with them; measured: a band at σ = λ "converged" in 40 steps, all wrong).
SHIFT_TOO_CLOSE = 1e3


class ShiftOnEigenvalue(RuntimeError):
    """σ is too close to one eigenvalue; ``better`` is a shift half-way to its nearest neighbour,
    on the far side."""

    def __init__(self, sigma: float, nearest: float, second: float):
        self.better = nearest - 0.5 * (second - nearest)
        super().__init__(f"shift {sigma:.8g} is within {abs(nearest - sigma):.2g} of the eigenvalue "
                         f"{nearest:.8g}; use {self.better:.8g}")


class LanczosNoConvergence(RuntimeError):
    """The wanted Ritz values had not all converged within the step limit."""

    def __init__(self, converged: int, wanted: int, steps: int):
        super().__init__(f"{converged} of {wanted} eigenpairs converged in {steps} Lanczos steps")
        self.converged = converged


def shift_invert_lanczos(
    solve: Callable[[np.ndarray], np.ndarray],
    A: np.ndarray,
    sigma: float,
    nev: int,
    tol: float,
    v0: np.ndarray,
    max_steps: int,
    cancel: Callable[[], bool] | None = None,
) -> tuple[np.ndarray, np.ndarray, int]:
    """The ``nev`` eigenpairs of W φ = λ A φ nearest σ: (λ ascending, Φ (n, nev) A-normalised, steps).

    ``solve(b)`` returns (W − σA)⁻¹ b; ``A`` is the diagonal of A. Converged means an estimated
    relative residual ‖(W − λA) φ‖ / |λ| ‖Aφ‖ ≤ tol for every wanted pair (see :func:`_converged`).
    """
    n = len(A)
    max_steps = int(min(max_steps, n - 1))
    Q = np.empty((max_steps + 1, n))  # rows: the basis (untouched rows cost no memory)
    alpha = np.zeros(max_steps)
    beta = np.zeros(max_steps)
    omega = np.zeros(max_steps + 1)  # ω(q_j, q_i), i ≤ j: estimated loss of orthogonality
    omega_prev = np.zeros(max_steps + 1)
    omega[0] = 1.0
    Q[0] = v0 / np.sqrt(v0 @ (A * v0))
    rng = np.random.default_rng(1)
    norm_estimate = 0.0
    again = False  # Simon: after reorthogonalising q_j, reorthogonalise q_{j+1} too
    for j in range(max_steps):
        if cancel is not None and j % 16 == 15 and cancel():
            raise Cancelled("computation cancelled")
        w = solve(A * Q[j])
        if j > 0:
            w -= beta[j - 1] * Q[j - 1]
        a = float((A * w) @ Q[j])
        alpha[j] = a
        w -= a * Q[j]
        b = float(np.sqrt(w @ (A * w)))
        norm_estimate = max(norm_estimate, abs(a) + b + (beta[j - 1] if j > 0 else 0.0))
        new = np.zeros(max_steps + 1)
        if b > 0.0:
            if j > 0:
                # β_j ω_{j+1,i} = β_i ω_{j,i+1} + (α_i − α_j) ω_{j,i} + β_{i−1} ω_{j,i−1} − β_{j−1} ω_{j−1,i}
                i = np.arange(j)
                below = np.concatenate([[0.0], omega[: j - 1]])
                beta_below = np.concatenate([[0.0], beta[: j - 1]])
                t = (beta[i] * omega[i + 1] + (alpha[i] - a) * omega[i] + beta_below * below
                     - beta[j - 1] * omega_prev[i]) / b
                new[:j] = t + np.copysign(2.0 * EPS * norm_estimate / b, t)
            new[j] = 2.0 * EPS * norm_estimate / b
        breakdown = b <= 1e3 * EPS * (abs(a) + (beta[j - 1] if j > 0 else 0.0))
        if breakdown:  # an invariant subspace: go on from a fresh direction
            w = rng.standard_normal(n)
            again = True
        if again or np.abs(new[: j + 1]).max() > REORTHOGONALISE_AT:
            basis = Q[: j + 1]
            before = np.sqrt(w @ (A * w))
            for _ in range(2):  # classical Gram–Schmidt; a second pass only if the first cancelled
                w -= basis.T @ (basis @ (A * w))
                after = np.sqrt(w @ (A * w))
                if after > 0.7 * before:
                    break
                before = after
            if breakdown:
                b_next, beta[j] = after, 0.0  # T splits: the new block is independent
            else:
                b_next = beta[j] = after
            new[: j + 1] = EPS
            again = not again
        else:
            b_next = beta[j] = b
        Q[j + 1] = w / b_next
        new[j + 1] = 1.0
        omega_prev, omega = omega, new
        steps = j + 1
        if steps % CHECK_EVERY == 0 or steps == max_steps:
            converged, (theta, coef) = _converged(alpha, beta, steps, nev, tol, sigma)
            if len(theta) > 1 and abs(theta[0]) > SHIFT_TOO_CLOSE * abs(theta[1]):
                raise ShiftOnEigenvalue(sigma, sigma + 1.0 / theta[0], sigma + 1.0 / theta[1])
            if converged == nev:
                break
    else:
        if converged < nev:
            raise LanczosNoConvergence(converged, nev, steps)
    # Ritz vectors Q s, purified: (1/θ) S (Q s) = Q s + (β s_last / θ) q_{steps}
    weights = np.vstack([coef, beta[steps - 1] * coef[-1] / theta])
    vecs = (weights.T @ Q[: steps + 1]).T
    vecs /= np.sqrt(np.einsum("ij,i,ij->j", vecs, A, vecs))
    vals = sigma + 1.0 / theta
    ascending = np.argsort(vals)
    return vals[ascending], vecs[:, ascending], steps


def _converged(alpha, beta, steps, nev, tol, sigma):
    """How many of the nev largest-|θ| Ritz pairs meet the tolerance, and those pairs.

    ‖S y − θ y‖ = |β s_last| becomes, for the purified vector, ‖(W − λA) y‖ ≈ |β s_last| / θ², so a
    relative residual ‖(W − λA) y‖ / |λ| ‖A y‖ ≤ tol asks |β s_last| ≤ tol·|θ|·|λ θ|. ARPACK's test
    (≤ tol·|θ|) is looser by |λ − σ|/|λ|, which is large for pairs far below σ. |λ| is floored at
    1 % of |σ| for the zero modes.
    """
    theta, S = eigh_tridiagonal(alpha[:steps], beta[: steps - 1])
    wanted = np.argsort(-np.abs(theta))[:nev]  # largest |θ| first
    th = theta[wanted]
    lam = np.maximum(np.abs(sigma + 1.0 / th), 0.01 * abs(sigma))
    residual = np.abs(beta[steps - 1] * S[-1, wanted])
    ok = int((residual <= tol * np.abs(th) * np.minimum(1.0, lam * np.abs(th))).sum())
    return ok, (th, S[:, wanted])
