"""Shared fixtures: the real-mesh tier reads ../shared/meshes and skips, saying so, when it is absent."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
SHARED_MESHES = Path(os.environ.get("HKS_SHARED_MESHES", REPO.parent / "shared" / "meshes"))


def _start_xvfb() -> None:
    """Start Xvfb before any QApplication exists and leave it to die after pytest (TESTING.md §1)."""
    import shutil
    import subprocess

    if os.environ.get("HKS_TEST_DISPLAY_STARTED") or not shutil.which("Xvfb"):
        return
    r, w = os.pipe()
    subprocess.Popen(["Xvfb", "-displayfd", str(w), "-screen", "0", "1600x1000x24", "-nolisten", "tcp"],
                     pass_fds=(w,), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                     start_new_session=True)
    os.close(w)
    number = b""
    while not number.endswith(b"\n"):
        chunk = os.read(r, 16)
        if not chunk:
            break
        number += chunk
    os.close(r)
    if number.strip():
        os.environ["DISPLAY"] = f":{number.decode().strip()}"
        os.environ["HKS_TEST_DISPLAY_STARTED"] = "1"


def pytest_configure(config):
    os.environ.setdefault("QT_QPA_PLATFORM", "xcb")
    os.environ.pop("PYVISTA_OFF_SCREEN", None)
    _start_xvfb()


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
