"""Shared fixtures: the real-mesh tier reads ../shared/meshes and skips, saying so, when it is absent."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED_MESHES = Path(os.environ.get("HKS_SHARED_MESHES", REPO.parent / "shared" / "meshes"))


@pytest.fixture(scope="session")
def shared_meshes() -> Path:
    if not SHARED_MESHES.is_dir():
        pytest.skip(f"real-mesh tier skipped: {SHARED_MESHES} is absent")
    return SHARED_MESHES


@pytest.fixture
def cache_dir(tmp_path, monkeypatch) -> Path:
    folder = tmp_path / "cache"
    monkeypatch.setenv("HKS_VIEWER_CACHE", str(folder))
    return folder
