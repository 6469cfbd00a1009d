"""`hks-viewer figure`: the paper's figures headless, on the demo shapes (no shared meshes needed)."""

import os
import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip("pyvista")
pytestmark = pytest.mark.skipif(not os.environ.get("DISPLAY"), reason="needs Xvfb (not found)")


def _image(path):
    from matplotlib.image import imread

    return imread(path)[..., :3]


def test_figures_on_demo_shapes_are_drawn_and_say_what_they_show(tmp_path):
    from hks_viewer.app.figures import make_figures
    from hks_viewer.core.cache import SpectrumCache

    lines = []
    paths = make_figures(["5", "8", "table1"], tmp_path, meshes=None, cache=SpectrumCache(tmp_path / "c"),
                         k=100, log=lines.append)
    assert [p.name for p in paths] == ["fig5.png", "fig8.png", "table1.md"]
    for p in paths[:2]:
        img = _image(p)
        assert img.shape[0] > 500 and img.shape[1] > 800
        # not blank: surfaces drawn (non-white), and coloured pixels (curves, matched sets)
        assert (img.min(axis=2) < 0.9).mean() > 0.02, p.name
        colourful = (img.max(axis=2) - img.min(axis=2)) > 0.2
        assert colourful.mean() > 3e-4, p.name
    log = "\n".join(lines)
    assert "leaves point 1" in log  # Fig. 5 found where the curves separate
    assert "creature_rest" in log and "true partner" in log
    table = paths[2].read_text()
    assert "| Armadillo | 15k | 137 | 183 | 0.56 |" in table  # the paper's row beside ours
    assert "fig5_bar" in table or "creature_rest" in table


def test_figure_cli_rejects_unknown_figures_in_one_line(tmp_path):
    r = subprocess.run([sys.executable, "-m", "hks_viewer", "figure", "12", "--out", str(tmp_path)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and "unknown figure '12'" in r.stderr
    assert "Traceback" not in r.stderr
    blocked = tmp_path / "file"
    blocked.write_text("not a folder")
    r = subprocess.run([sys.executable, "-m", "hks_viewer", "figure", "5", "--out", str(blocked / "x")],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "cannot write" in r.stderr


def test_fig5_curves_of_identical_tips_agree_at_small_t_and_part_later():
    from hks_viewer.core import shapes
    from hks_viewer.core.signature import SignatureField, paper_times
    from hks_viewer.core.spectrum import compute_spectrum

    mesh = shapes.demo_mesh("fig5_bar")
    spec = compute_spectrum(mesh, k=200)
    times = paper_times(spec.evals, 100, spec.zero_modes)
    f = SignatureField(spec.evals, spec.evecs, times, area=spec.area())
    p = shapes.fig5_points(mesh.vertices)
    rel = np.abs(f.scaled[p[0]] - f.scaled[p[1]]) / f.scaled[p[0]]
    assert rel[:30].max() < 0.01  # isometric neighbourhoods: equal at small scales
    assert rel.max() > 0.1  # and told apart at large ones
    longer = np.abs(f.scaled[p[0]] - f.scaled[p[2]]) / f.scaled[p[0]]
    assert np.argmax(longer > 0.02) < np.argmax(rel > 0.02)  # the longer one departs earlier
