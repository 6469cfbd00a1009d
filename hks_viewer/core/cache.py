"""Content-addressed on-disk cache of spectra.

The key is a SHA-256 of canonical float64 vertices and int64 faces (so float32 and float64 copies of
one mesh share an entry), the operator and all its parameters, the boundary condition, the piece
policy, the solver tolerance and the format version. k is *not* in the key: an entry holding k'
eigenpairs answers every request with k ≤ k'. Entries are single uncompressed ``.npz`` files (zip
CRCs catch garbled bytes) written to a temporary file and renamed into place, so a crash never
leaves half an entry under a real name. Nothing is pickled.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
import time
import warnings
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

FORMAT_VERSION = 1
ENV_VAR = "HKS_VIEWER_CACHE"


def default_cache_dir() -> Path:
    """``$HKS_VIEWER_CACHE``, else ``$XDG_CACHE_HOME/hks-viewer``, else ``~/.cache/hks-viewer``."""
    if os.environ.get(ENV_VAR):
        return Path(os.environ[ENV_VAR]).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "hks-viewer"


def spectrum_key(vertices: np.ndarray, faces: np.ndarray, settings: dict) -> str:
    """Hex digest identifying a spectrum request (all but k)."""
    h = hashlib.sha256()
    header = {"format": FORMAT_VERSION, **settings}
    h.update(json.dumps(header, sort_keys=True, default=str).encode())
    v = np.ascontiguousarray(vertices, dtype="<f8")
    f = np.ascontiguousarray(faces, dtype="<i8")
    h.update(np.asarray(v.shape, "<i8").tobytes())
    h.update(v.tobytes())
    h.update(np.asarray(f.shape, "<i8").tobytes())
    h.update(f.tobytes())
    return h.hexdigest()


@dataclass(frozen=True)
class CacheEntry:
    path: Path
    key: str
    meta: dict
    size: int


class SpectrumCache:
    """Spectra on disk under one folder, one ``<key>.npz`` an entry."""

    def __init__(self, folder: str | os.PathLike | None = None):
        self.folder = Path(folder).expanduser() if folder else default_cache_dir()

    def _path(self, key: str) -> Path:
        return self.folder / f"{key}.npz"

    def load(self, key: str, k: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, dict] | None:
        """(evals[:k], evecs[:, :k], mass, meta) if an entry with at least k pairs exists, else None.

        A damaged entry (truncated, garbled, wrong shapes) is deleted with a warning, and None
        returned so the caller recomputes.
        """
        path = self._path(key)
        if not path.exists():
            return None
        try:
            with np.load(path, allow_pickle=False) as data:
                meta = json.loads(str(data["meta"]))
                if meta.get("k", 0) < k:
                    return None
                evals = data["evals"]
                evecs = data["evecs"]
                mass = data["mass"]
            n = meta["n_vertices"]
            ok = (
                evals.shape == (meta["k"],)
                and evecs.shape == (n, meta["k"])
                and mass.shape == (n,)
                and np.isfinite(evals).all()
                and np.isfinite(mass).all()
            )
            if not ok:
                raise ValueError("inconsistent shapes or non-finite values")
        except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile, json.JSONDecodeError) as exc:
            warnings.warn(
                f"cache entry {path.name} is damaged ({type(exc).__name__}); recomputing",
                stacklevel=2,
            )
            path.unlink(missing_ok=True)
            return None
        if evecs.shape[1] > k:
            evecs = np.ascontiguousarray(evecs[:, :k])
        return evals[:k], evecs, mass, meta

    def store(self, key: str, evals: np.ndarray, evecs: np.ndarray, mass: np.ndarray,
              meta: dict) -> Path | None:
        """Write an entry atomically (temporary file + rename). Returns its path, None on failure."""
        meta = {**meta, "k": len(evals), "n_vertices": int(evecs.shape[0]),
                "format": FORMAT_VERSION, "created": time.time()}
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            fd, tmp = tempfile.mkstemp(prefix=".tmp-", suffix=".npz", dir=self.folder)
            try:
                with os.fdopen(fd, "wb") as fh:
                    np.savez(fh, evals=np.asarray(evals, np.float64),
                             evecs=np.asarray(evecs, np.float64),
                             mass=np.asarray(mass, np.float64), meta=np.array(json.dumps(meta)))
                os.replace(tmp, self._path(key))
            finally:
                if os.path.exists(tmp):
                    os.unlink(tmp)
        except OSError as exc:
            warnings.warn(f"could not write the cache ({exc}); continuing without it", stacklevel=2)
            return None
        return self._path(key)

    def entries(self) -> list[CacheEntry]:
        """Every readable entry's metadata (header only: eigenvectors are not read)."""
        out = []
        if not self.folder.is_dir():
            return out
        for path in sorted(self.folder.glob("*.npz")):
            try:
                with np.load(path, allow_pickle=False) as data:
                    meta = json.loads(str(data["meta"]))
            except Exception:  # a damaged entry is still listed, so `cache clear` can remove it
                meta = {"damaged": True}
            out.append(CacheEntry(path, path.stem, meta, path.stat().st_size))
        return out

    def clear(self) -> int:
        """Delete every entry (and stray temporary files); returns how many files went."""
        if not self.folder.is_dir():
            return 0
        count = 0
        for path in list(self.folder.glob("*.npz")) + list(self.folder.glob(".tmp-*")):
            path.unlink(missing_ok=True)
            count += 1
        return count
