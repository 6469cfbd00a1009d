"""Every file a real user may feed the tool gives a result or a one-line error: no hang, no NaN."""

import subprocess
import sys

import numpy as np
import pytest

from tests.conftest import SHARED_MESHES

ROBUSTNESS = sorted((SHARED_MESHES / "robustness").glob("*")) if SHARED_MESHES.is_dir() else []


@pytest.mark.real_meshes
@pytest.mark.parametrize("path", ROBUSTNESS, ids=[p.name for p in ROBUSTNESS])
@pytest.mark.parametrize("laplacian", ["cotan", "robust"])
def test_result_or_one_line_error(path, laplacian, tmp_path, shared_meshes):
    out = tmp_path / "r.npz"
    r = subprocess.run(
        [sys.executable, "-m", "hks_viewer", "compute", str(path), "--k", "100", "--times", "20",
         "--laplacian", laplacian, "--out", str(out), "--no-cache"],
        capture_output=True, text=True, timeout=240,
    )
    assert "Traceback" not in r.stderr
    if r.returncode != 0:
        assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
        return
    d = np.load(out)
    for key in ("evals", "evecs", "mass", "times", "hks"):
        assert np.isfinite(d[key]).all(), key
    assert d["valid"].any()
    lam = d["evals"]
    assert (np.diff(lam) >= -1e-9 * abs(lam).max()).all()


def test_robustness_tier_present_or_skipped(shared_meshes):
    assert len(ROBUSTNESS) >= 10
