"""Paper claims on real shapes: pose invariance (centaur, wolf) and feature counts (armadillo).

    python benchmarks/report_signatures.py

Poses (TOSCA: vertex i is the same point in every pose): with times common to all poses (taken
from pose 0), the mean relative difference of the scaled HKS between pose 0 and each other pose,
and the fraction of vertices whose nearest signature (d over all times) in the other pose lies
within 0.25·√area of their true partner (Euclidean distance in that pose).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from hks_viewer.core import analysis
from hks_viewer.core.cache import SpectrumCache
from hks_viewer.core.mesh import load_mesh
from hks_viewer.core.signature import SignatureField, hks, paper_times
from hks_viewer.core.spectrum import compute_spectrum

SHARED = Path(__file__).resolve().parents[2] / "shared" / "meshes"


def pose_report(folder: Path, k: int = 300, cache: SpectrumCache | None = None) -> list[dict]:
    files = sorted(folder.glob("*.off"))
    meshes = [load_mesh(f) for f in files]
    specs = [compute_spectrum(m, k=k, cache=cache) for m in meshes]
    times = paper_times(specs[0].evals, 100, specs[0].zero_modes)
    sigs = [hks(s.evals, s.evecs, times, scaled=True) for s in specs]
    rows = []
    for m, s, sig, f in zip(meshes[1:], specs[1:], sigs[1:], files[1:], strict=True):
        rel = float(np.mean(np.abs(sig - sigs[0]) / sigs[0]))
        nearest = analysis.nearest_signatures(sigs[0], sig)
        err = np.linalg.norm(m.vertices[nearest] - m.vertices, axis=1)
        frac = float(np.mean(err <= 0.25 * np.sqrt(s.area())))
        rows.append({"pose": f.stem, "mean_rel_diff": rel, "within_quarter_sqrt_area": frac})
    return rows


def armadillo_features(cache: SpectrumCache | None = None) -> tuple[int, float]:
    mesh = load_mesh(SHARED / "armadillo.obj")
    spec = compute_spectrum(mesh, k=300, cache=cache)
    times = paper_times(spec.evals, 100, spec.zero_modes)
    t = analysis.feature_time(times)
    field = SignatureField(spec.evals, spec.evecs, times, area=spec.area())
    return len(analysis.feature_points(mesh, field.at(t))), t


def main() -> int:
    if not SHARED.is_dir():
        print(f"skipped: {SHARED} is absent")
        return 0
    cache = SpectrumCache()
    for name in ("centaur", "wolf"):
        for r in pose_report(SHARED / "poses" / name, cache=cache):
            print(f"{name:8} pose {r['pose']:9} mean relative difference of scaled HKS "
                  f"{r['mean_rel_diff']:.4f}; nearest signature within 0.25 sqrt(area) of the true "
                  f"partner: {100 * r['within_quarter_sqrt_area']:.1f} %")
    n, t = armadillo_features(cache)
    print(f"armadillo: {n} feature points at t = {t:.4g} (3/4 along log t); the paper found 18")
    return 0


if __name__ == "__main__":
    sys.exit(main())
