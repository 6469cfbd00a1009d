"""Real shapes: the HKS is (nearly) pose-invariant on TOSCA poses, and finds the Armadillo's tips."""

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))


@pytest.mark.real_meshes
@pytest.mark.parametrize(("name", "min_fraction"), [("wolf", 0.9), ("centaur", 0.7)])
def test_pose_invariance(shared_meshes, name, min_fraction, capsys):
    from report_signatures import pose_report

    rows = pose_report(shared_meshes / "poses" / name, k=200)
    for r in rows:
        print(f"{name} {r['pose']}: mean relative difference {r['mean_rel_diff']:.4f}, "
              f"nearest signature within 0.25 sqrt(area): {100 * r['within_quarter_sqrt_area']:.1f} %")
        assert r["mean_rel_diff"] < 0.06
        assert r["within_quarter_sqrt_area"] > min_fraction


def test_demo_creature_matches_land_on_the_true_partner(tmp_path):
    """Cross-shape matching on the shipped pose set (no shared meshes needed)."""
    import numpy as np

    from hks_viewer.core import analysis
    from hks_viewer.core.cache import SpectrumCache
    from hks_viewer.core.shapes import demo_set
    from hks_viewer.core.signature import SignatureField, paper_times
    from hks_viewer.core.spectrum import compute_spectrum

    meshes = demo_set("creature")
    specs = [compute_spectrum(m, k=100, cache=SpectrumCache(tmp_path)) for m in meshes]
    times = paper_times(specs[0].evals, 100, specs[0].zero_modes)
    fields = [SignatureField(s.evals, s.evecs, times, area=s.area()) for s in specs]
    picks = np.random.default_rng(0).choice(meshes[0].n_vertices, 300, replace=False)
    for m, f in zip(meshes[1:], fields[1:], strict=True):
        r = analysis.correspondence_accuracy(fields[0], f, m, picks)
        print(f"{m.name}: best match within 0.25 sqrt(area) along the surface for "
              f"{100 * r['within_geodesic']:.1f} % of picks")
        assert r["within_geodesic"] > 0.85
    # the measure can fail: against the walk pose with its vertices shuffled, best matches
    # land on the true partner almost never
    shuffled = SignatureField(specs[1].evals, specs[1].evecs[np.random.default_rng(1).permutation(
        meshes[1].n_vertices)], times, area=specs[1].area())
    assert analysis.correspondence_accuracy(fields[0], shuffled, meshes[1], picks)["within_geodesic"] < 0.3
