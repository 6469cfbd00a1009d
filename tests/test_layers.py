"""The architecture is checked, not only agreed: layers, a display-free core, a clean ruff."""

import shutil
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def _tool(name):
    found = shutil.which(name, path=str(Path(sys.executable).parent))
    assert found, f"{name} is not installed beside {sys.executable}"
    return found


def test_import_contracts_hold():
    r = subprocess.run([_tool("lint-imports")], cwd=REPO, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr


def test_core_runs_without_qt_or_vtk():
    code = (
        "import sys; import hks_viewer.cli, hks_viewer.core.spectrum, hks_viewer.core.analysis;"
        "bad = [m for m in sys.modules if m.split('.')[0] in "
        "('PyQt5','pyvista','vtk','vtkmodules','pyqtgraph','superqt','pyvistaqt')];"
        "assert not bad, bad"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


def test_ruff_is_clean():
    r = subprocess.run([_tool("ruff"), "check", "."], cwd=REPO, capture_output=True, text=True)
    assert r.returncode == 0, r.stdout
