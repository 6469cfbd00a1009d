"""The command line: npz contract in the file's numbering, one-line errors with exit code 2."""

import json
import subprocess
import sys

import numpy as np
import pytest

from hks_viewer.cli import main
from hks_viewer.core.shapes import icosphere


@pytest.fixture
def seam_obj(tmp_path):
    """An icosphere written with every vertex twice (a seam everywhere) and one unused vertex."""
    v, f = icosphere(3)
    n = len(v)
    lines = [f"v {x:.17g} {y:.17g} {z:.17g}" for x, y, z in np.concatenate([v, v])]
    lines.append("v 9 9 9")
    # faces alternate between the two copies
    ff = f + (np.arange(len(f)) % 2)[:, None] * n
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in ff]
    p = tmp_path / "seams.obj"
    p.write_text("\n".join(lines) + "\n")
    return p, n


def test_compute_writes_the_contract_in_file_numbering(tmp_path, seam_obj, cache_dir, capsys):
    path, n = seam_obj
    out = tmp_path / "r.npz"
    assert main(["compute", str(path), "--k", "30", "--times", "20", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "lambda_2" in text and "cache       miss" in text
    d = np.load(out)
    n_file = 2 * n + 1
    assert d["evals"].shape == (30,) and d["evecs"].shape == (n_file, 30)
    assert d["mass"].shape == (n_file,) and d["times"].shape == (20,)
    assert d["hks"].shape == (n_file, 20) and d["valid"].shape == (n_file,)
    assert d["valid"][:-1].all() and not d["valid"][-1]
    # welded copies carry the same values; the mass counts each surface point once
    np.testing.assert_array_equal(d["evecs"][:n], d["evecs"][n:2 * n])
    G = d["evecs"].T @ (d["mass"][:, None] * d["evecs"])
    assert np.abs(G - np.eye(30)).max() < 1e-8
    lam = d["evals"]
    np.testing.assert_allclose(d["times"][[0, -1]], 4 * np.log(10) / lam[[-1, 1]])
    assert np.isfinite(d["hks"]).all()
    assert main(["compute", str(path), "--k", "30", "--times", "20", "--out", str(out)]) == 0
    assert "cache       hit" in capsys.readouterr().out


def test_distance_times_like_and_scaled(tmp_path, cache_dir):
    v, f = icosphere(3)
    p = tmp_path / "s.obj"
    p.write_text("".join(f"v {a} {b} {c}\n" for a, b, c in v)
                 + "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in f))
    ref = tmp_path / "ref.npz"
    assert main(["compute", str(p), "--k", "20", "--tmin", "0.01", "--tmax", "1", "--times", "10",
                 "--out", str(ref)]) == 0
    out = tmp_path / "o.npz"
    assert main(["compute", str(p), "--k", "20", "--times-like", str(ref), "--scaled",
                 "--distance-from", "7", "--t-range", "0.05", "0.5", "--out", str(out)]) == 0
    d = np.load(out)
    np.testing.assert_array_equal(d["times"], np.load(ref)["times"])
    assert d["distance"].shape == (len(v),) and d["distance"][7] == 0.0
    # scaled HKS integrates to one at every t
    np.testing.assert_allclose(d["mass"] @ d["hks"], 1.0, rtol=1e-8)


def test_features_json(tmp_path, cache_dir):
    from hks_viewer.core.shapes import spiky_blob, tip_vertices

    v, f = spiky_blob(5, 4)
    p = tmp_path / "blob.obj"
    p.write_text("".join(f"v {a} {b} {c}\n" for a, b, c in v)
                 + "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in f))
    out = tmp_path / "f.json"
    assert main(["features", str(p), "--k", "60", "--out", str(out)]) == 0
    ids = json.loads(out.read_text())
    assert sorted(ids) == sorted(int(i) for i in tip_vertices(5, 4))


@pytest.mark.parametrize(
    "args",
    [
        ["compute", "missing.obj", "--out", "x.npz"],
        ["compute", "--out", "x.npz"],
        ["compute", "BAD", "--out", "x.npz"],
        ["compute", "GOOD", "--distance-from", "99999", "--out", "x.npz"],
        ["info", "BAD"],
        ["compute", "GOOD", "--laplacian", "nonsense", "--out", "x.npz"],
    ],
)
def test_bad_input_exit_2_one_line_no_traceback(tmp_path, args, cache_dir):
    bad = tmp_path / "bad.off"
    bad.write_text("OFF\n3 1 0\n0 0 0\n1 0 0\n")
    good = tmp_path / "good.obj"
    good.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0.2\nf 1 2 3\nf 2 4 3\n")
    args = [str(bad) if a == "BAD" else str(good) if a == "GOOD" else a for a in args]
    args = [str(tmp_path / a) if a == "x.npz" else a for a in args]
    r = subprocess.run([sys.executable, "-m", "hks_viewer", *args], capture_output=True, text=True)
    assert r.returncode == 2, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert "Traceback" not in r.stderr


def test_info_and_cache_commands(tmp_path, capsys, cache_dir):
    p = tmp_path / "quad.obj"
    p.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n")
    assert main(["info", str(p)]) == 0
    out = capsys.readouterr().out
    assert "boundary      1 loops, 4 edges" in out and "genus         0" in out
    assert main(["compute", str(p), "--k", "3", "--times", "5", "--out", str(tmp_path / "q.npz")]) == 0
    capsys.readouterr()
    assert main(["cache", "info"]) == 0
    assert "1 entries" in capsys.readouterr().out
    assert main(["cache", "clear"]) == 0
    assert main(["cache", "info", "--cache-dir", str(cache_dir)]) == 0
    assert "0 entries" in capsys.readouterr().out
