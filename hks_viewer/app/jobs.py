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
    """Loads a mesh (if given a path) and computes its spectrum; signals arrive on the GUI thread."""

    progress = pyqtSignal(str, float)
    succeeded = pyqtSignal(object, object, object)  # mesh, spectrum, path
    failed = pyqtSignal(str)
    cancelled = pyqtSignal()

    def __init__(self, source: str | Mesh, settings: SpectrumSettings, cache: SpectrumCache | None,
                 parent=None):
        super().__init__(parent)
        self.source = source
        self.settings = settings
        self.cache = cache
        self._cancel = threading.Event()

    def cancel(self) -> None:
        self._cancel.set()

    def run(self) -> None:  # runs in the worker thread
        try:
            if isinstance(self.source, Mesh):
                mesh, path = self.source, None
            else:
                self.progress.emit("reading", 0.0)
                mesh, path = load_mesh(self.source), str(self.source)
            s = self.settings
            spec = compute_spectrum(mesh, k=s.k, laplacian=s.laplacian, boundary=s.boundary,
                                    cache=self.cache, progress=self.progress.emit,
                                    cancel=self._cancel.is_set)
            if self._cancel.is_set():
                raise Cancelled("computation cancelled")
            self.succeeded.emit(spec.mesh, spec, path)
        except Cancelled:
            self.cancelled.emit()
        except (HKSError, ValueError) as exc:
            self.failed.emit(str(exc).splitlines()[0] if str(exc) else type(exc).__name__)
        except MemoryError:
            self.failed.emit("out of memory: try a smaller k")
        except Exception as exc:  # never let a worker die silently
            traceback.print_exc()
            self.failed.emit(f"unexpected error: {type(exc).__name__}: {exc}")
