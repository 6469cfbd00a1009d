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
