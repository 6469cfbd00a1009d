"""The on-disk cache: hits, k reuse, canonical keys, damaged entries, location overrides."""

import numpy as np
import pytest

from hks_viewer.core.cache import SpectrumCache, default_cache_dir
from hks_viewer.core.mesh import clean_mesh
from hks_viewer.core.shapes import icosphere
from hks_viewer.core.spectrum import compute_spectrum


@pytest.fixture
def mesh():
    return clean_mesh(*icosphere(3))


def test_second_request_hits_and_smaller_k_reuses(tmp_path, mesh):
    cache = SpectrumCache(tmp_path)
    first = compute_spectrum(mesh, k=40, cache=cache)
    assert not first.cache_hit
    again = compute_spectrum(mesh, k=40, cache=cache)
    assert again.cache_hit
    np.testing.assert_array_equal(again.evals, first.evals)
    smaller = compute_spectrum(mesh, k=25, cache=cache)
    assert smaller.cache_hit and smaller.k == 25
    np.testing.assert_array_equal(smaller.evecs, first.evecs[:, :25])
    bigger = compute_spectrum(mesh, k=50, cache=cache)
    assert not bigger.cache_hit
    assert len(cache.entries()) == 1  # the larger entry replaced the smaller one


def test_key_is_canonical_but_sees_every_parameter(tmp_path):
    v, f = icosphere(3)
    cache = SpectrumCache(tmp_path)
    compute_spectrum(clean_mesh(v, f), k=20, cache=cache)
    # float32 copy of exactly representable data, int32 faces: the same entry
    v32 = v.astype(np.float32).astype(np.float64)
    compute_spectrum(clean_mesh(v32, f.astype(np.int32)), k=20, cache=cache)
    n_after_dtype = len(cache.entries())
    assert compute_spectrum(clean_mesh(v, f.astype(np.int32)), k=20, cache=cache).cache_hit
    assert not compute_spectrum(clean_mesh(v, f), k=20, cache=cache, laplacian="robust").cache_hit
    assert not compute_spectrum(clean_mesh(v, f), k=20, cache=cache, tol=1e-8).cache_hit
    assert not compute_spectrum(clean_mesh(v, f), k=20, cache=cache, laplacian="mesh",
                                params={"h_factor": 3.0}).cache_hit
    assert len(cache.entries()) == n_after_dtype + 3


@pytest.mark.parametrize("damage", ["truncate", "garble"])
def test_damaged_entry_is_recomputed_with_a_warning(tmp_path, mesh, damage):
    cache = SpectrumCache(tmp_path)
    good = compute_spectrum(mesh, k=20, cache=cache)
    (entry,) = tmp_path.glob("*.npz")
    data = bytearray(entry.read_bytes())
    if damage == "truncate":
        entry.write_bytes(bytes(data[: len(data) // 2]))
    else:
        mid = len(data) // 2
        data[mid:mid + 64] = bytes(64)
        entry.write_bytes(bytes(data))
    with pytest.warns(UserWarning, match="damaged"):
        again = compute_spectrum(mesh, k=20, cache=cache)
    assert not again.cache_hit
    np.testing.assert_allclose(again.evals, good.evals)
    assert compute_spectrum(mesh, k=20, cache=cache).cache_hit  # rewritten


def test_no_temporary_files_are_left(tmp_path, mesh):
    cache = SpectrumCache(tmp_path)
    compute_spectrum(mesh, k=10, cache=cache)
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".tmp")] == []
    assert cache.clear() == 1 and cache.entries() == []


def test_location_from_environment(tmp_path, monkeypatch):
    monkeypatch.setenv("HKS_VIEWER_CACHE", str(tmp_path / "x"))
    assert default_cache_dir() == tmp_path / "x"
    monkeypatch.delenv("HKS_VIEWER_CACHE")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert default_cache_dir() == tmp_path / "xdg" / "hks-viewer"
