"""Spectral work off the GUI thread: load + spectrum in a QThread, with progress and Cancel."""

from __future__ import annotations

import threading
import traceback

from PyQt5.QtCore import QThread, pyqtSignal

from hks_viewer.core.cache import SpectrumCache
from hks_viewer.core.errors import Cancelled, HKSError
from hks_viewer.core.mesh import Mesh, load_mesh
from hks_viewer.core.spectrum import compute_spectrum
from hks_viewer.model.session import SpectrumSettings


class SpectrumJob(QThread):
    """Loads meshes (when given paths) and computes their spectra, one after the other.

    Signals arrive on the GUI thread; ``succeeded`` carries lists (meshes, spectra, paths) in the
    order of the sources, and only once every shape is done.
    """

    progress = pyqtSignal(str, float)
    succeeded = pyqtSignal(object, object, object)  # meshes, spectra, paths
    failed = pyqtSignal(str)
    cancelled = pyqtSignal()

    def __init__(self, sources: list[str | Mesh], settings: SpectrumSettings,
                 cache: SpectrumCache | None, parent=None):
        super().__init__(parent)
        self.sources = list(sources)
        self.settings = settings
        self.cache = cache
        self._cancel = threading.Event()

    def cancel(self) -> None:
        self._cancel.set()

    def run(self) -> None:  # runs in the worker thread
        try:
            meshes, spectra, paths = [], [], []
            n = len(self.sources)
            for i, source in enumerate(self.sources):
                def report(stage: str, fraction: float, i=i) -> None:
                    label = stage if n == 1 else f"shape {i + 1}/{n}: {stage}"
                    self.progress.emit(label, (i + fraction) / n)

                if isinstance(source, Mesh):
                    mesh, path = source, None
                else:
                    report("reading", 0.0)
                    mesh, path = load_mesh(source), str(source)
                s = self.settings
                spec = compute_spectrum(mesh, k=s.k, laplacian=s.laplacian, boundary=s.boundary,
                                        cache=self.cache, progress=report, cancel=self._cancel.is_set)
                if self._cancel.is_set():
                    raise Cancelled("computation cancelled")
                meshes.append(spec.mesh)
                spectra.append(spec)
                paths.append(path)
            self.succeeded.emit(meshes, spectra, paths)
        except Cancelled:
            self.cancelled.emit()
        except (HKSError, ValueError) as exc:
            self.failed.emit(str(exc).splitlines()[0] if str(exc) else type(exc).__name__)
        except MemoryError:
            self.failed.emit("out of memory: try a smaller k")
        except Exception as exc:  # never let a worker die silently
            traceback.print_exc()
            self.failed.emit(f"unexpected error: {type(exc).__name__}: {exc}")
