"""Spectral core benchmark: seconds per stage and the ratio against plain ``eigsh``, same run.

    python benchmarks/bench_spectrum.py [--k 300] [--meshes armadillo dragon bumpy100k armadillo_233k]
                                        [--no-baseline] [--pyfmaps]

For each mesh: load, operator assembly, our band-by-band eigensolver (two processes), HKS at 100
times; then the baseline ``scipy.sparse.linalg.eigsh(W, k, M=A, sigma=-1e-8)`` (SuperLU, one BLAS
thread) on the same matrices, and pyfmaps' ``TriMesh.process`` where that package is installed.
Peak memory is the resident set of the process and of its worker processes. Real meshes come from
../shared/meshes (skipped with a message where absent); ``bumpy100k`` is made here (100k vertices).
"""

from __future__ import annotations

import argparse
import resource
import sys
import time
from pathlib import Path

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import eigsh
from threadpoolctl import threadpool_limits

from hks_viewer.core.eigensolver import solve_eigenpairs
from hks_viewer.core.laplacian import build_operator
from hks_viewer.core.mesh import Mesh, clean_mesh, load_mesh
from hks_viewer.core.signature import hks, paper_times

SHARED = Path(__file__).resolve().parents[2] / "shared" / "meshes"
FILES = {"armadillo": "armadillo.obj", "dragon": "dragon.obj", "armadillo_233k": "armadillo_233k.ply",
         "horse": "horse.ply"}


def bumpy_torus(n_major: int = 400, n_minor: int = 250) -> Mesh:
    """A closed torus with irregular bumps (no symmetry, no repeated eigenvalues): 100k vertices."""
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, n_major, endpoint=False),
                       np.linspace(0, 2 * np.pi, n_minor, endpoint=False), indexing="ij")
    r = 0.45 * (1 + 0.15 * np.sin(3 * u + 1) * np.cos(2 * v) + 0.08 * np.cos(7 * u - 2 * v + 0.5))
    R = 1.0 + 0.1 * np.sin(2 * u)
    pts = np.stack([(R + r * np.cos(v)) * np.cos(u), (R + r * np.cos(v)) * np.sin(u), r * np.sin(v)], -1)
    idx = np.arange(n_major * n_minor).reshape(n_major, n_minor)
    a, b = idx, np.roll(idx, -1, axis=0)
    c, d = np.roll(b, -1, axis=1), np.roll(a, -1, axis=1)
    faces = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
    return clean_mesh(pts.reshape(-1, 3), faces, name="bumpy100k")


_SAMPLER = """
import os, sys, time
root = int(sys.argv[1])
def rss(pid):
    try:
        with open(f"/proc/{pid}/status") as fh:
            return next(int(l.split()[1]) for l in fh if l.startswith("VmRSS:")) / 1024
    except (OSError, StopIteration):
        return 0.0
def tree():
    pids = [root]
    for e in os.listdir("/proc"):
        if e.isdigit():
            try:
                with open(f"/proc/{e}/stat") as fh:
                    if int(fh.read().rsplit(")", 1)[1].split()[1]) == root and int(e) != os.getpid():
                        pids.append(int(e))
            except (OSError, ValueError, IndexError):
                pass
    return pids
peak = 0.0
while True:
    now = sum(rss(p) for p in tree())
    if now > peak:
        peak = now
        print(f"{peak:.0f}", flush=True)
    time.sleep(0.05)
"""


class TreeMemory:
    """Summed resident memory of this process and its children, sampled every 50 ms from /proc by
    a separate process (a sampling thread here would change the solver's fork/spawn choice). The
    figure to hold against a memory budget: the processes' own peaks need not coincide."""

    def __enter__(self):
        import os
        import subprocess

        self._proc = subprocess.Popen([sys.executable, "-c", _SAMPLER, str(os.getpid())],
                                      stdout=subprocess.PIPE, text=True)
        time.sleep(0.2)
        return self

    def __exit__(self, *exc):
        time.sleep(0.1)
        self._proc.terminate()
        out, _ = self._proc.communicate()
        lines = out.split()
        self.peak = float(lines[-1]) if lines else float("nan")


def peak_mb() -> tuple[float, float]:
    own = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    kids = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    return own, kids


def benchmark_mesh(name: str) -> Mesh | None:
    """A benchmark mesh by name (None, with a message, when its file is absent)."""
    if name == "bumpy100k":
        return bumpy_torus()
    path = SHARED / FILES[name]
    if not path.exists():
        print(f"  {name}: skipped ({path} is absent)")
        return None
    return load_mesh(path)


def run(name: str, k: int, baseline: bool, use_pyfmaps: bool) -> dict | None:
    t0 = time.perf_counter()
    mesh = benchmark_mesh(name)
    if mesh is None:
        return None
    row = {"mesh": name, "n": mesh.n_vertices, "load": time.perf_counter() - t0}
    t0 = time.perf_counter()
    op = build_operator(mesh, "cotan")
    row["operator"] = time.perf_counter() - t0
    with TreeMemory() as tree:
        evals, evecs, report = solve_eigenpairs(op.stiffness, op.mass, k)
    row["tree_peak_mb"] = tree.peak
    row["eigen"] = report.seconds
    row["bands"] = report.bands
    row["workers"] = report.workers
    row["residual"] = report.max_residual
    row["peak_mb"] = peak_mb()
    t0 = time.perf_counter()
    with threadpool_limits(1):
        hks(evals, evecs, paper_times(evals, 100))
    row["hks"] = time.perf_counter() - t0
    if baseline:
        t0 = time.perf_counter()
        with threadpool_limits(1):
            ref = eigsh(op.stiffness, k, M=sp.diags(op.mass), sigma=-1e-8 / op.mass.sum(),
                        return_eigenvectors=True)[0]
        row["eigsh"] = time.perf_counter() - t0
        row["agree"] = float(np.abs(np.sort(ref)[1:] / evals[1:] - 1).max())
    if use_pyfmaps:
        try:
            from pyFM.mesh import TriMesh  # pyfmaps

            t0 = time.perf_counter()
            tm = TriMesh(mesh.vertices, mesh.faces)
            tm.process(k=k, intrinsic=False, verbose=False)
            row["pyfmaps"] = time.perf_counter() - t0
        except Exception as exc:  # not installed, or its API differs
            row["pyfmaps"] = f"n/a ({type(exc).__name__})"
    return row


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--k", type=int, default=300)
    ap.add_argument("--meshes", nargs="+", default=["armadillo", "dragon", "bumpy100k", "armadillo_233k"])
    ap.add_argument("--no-baseline", action="store_true")
    ap.add_argument("--pyfmaps", action="store_true")
    args = ap.parse_args()
    print(f"k={args.k}; seconds; ratio = plain eigsh / ours (same matrices, same run)")
    rows = []
    for name in args.meshes:
        row = run(name, args.k, not args.no_baseline, args.pyfmaps)
        if row is None:
            continue
        rows.append(row)
        ratio = f"{row['eigsh'] / row['eigen']:.1f}x" if "eigsh" in row else "-"
        print(f"  {name}: n={row['n']} load {row['load']:.2f} operator {row['operator']:.2f} "
              f"eigen {row['eigen']:.1f} ({row['bands']} bands, {row['workers']} proc) "
              f"hks {row['hks']:.2f} | eigsh {row.get('eigsh', float('nan')):.1f} -> {ratio} "
              f"| pyfmaps {row.get('pyfmaps', '-')} | residual {row['residual']:.1e} "
              f"| peak MB {row['peak_mb'][0]:.0f} (+workers {row['peak_mb'][1]:.0f}; "
              f"all processes at once {row['tree_peak_mb']:.0f})", flush=True)
    print("\n| mesh | vertices | load | operator | eigenpairs | HKS | plain eigsh | speed-up |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        e = f"{r['eigsh']:.1f}" if "eigsh" in r else "-"
        s = f"{r['eigsh'] / r['eigen']:.1f}x" if "eigsh" in r else "-"
        print(f"| {r['mesh']} | {r['n']:,} | {r['load']:.2f} | {r['operator']:.2f} | {r['eigen']:.1f} "
              f"| {r['hks']:.2f} | {e} | {s} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
