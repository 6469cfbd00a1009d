"""`hks-viewer [MESH ...]`: the entry point of the window.

Until the Qt window lands (issue 4) this prints the health report and the spectrum summary of the
mesh (the built-in demo shape when none is given), so the README's first command runs the program.
"""

from __future__ import annotations

import time


def run_window(argv: list[str]) -> int:
    from hks_viewer.core.cache import SpectrumCache
    from hks_viewer.core.mesh import load_mesh
    from hks_viewer.core.shapes import demo_mesh
    from hks_viewer.core.signature import SignatureField, paper_times
    from hks_viewer.core.spectrum import compute_spectrum
    from hks_viewer.core.topology import mesh_health

    mesh = load_mesh(argv[0]) if argv else demo_mesh()
    print(f"{mesh.name}")
    for line in mesh_health(mesh).lines():
        print(f"  {line}")
    t0 = time.perf_counter()
    spec = compute_spectrum(mesh, k=100, cache=SpectrumCache())
    times = paper_times(spec.evals, 100, spec.zero_modes)
    field = SignatureField(spec.evals, spec.evecs, times)
    print(f"  spectrum      k={spec.k}, lambda_2={spec.first_nonzero:.4g}, "
          f"{'cache hit' if spec.cache_hit else 'computed'} in {time.perf_counter() - t0:.2f} s")
    print(f"  HKS           {field.n_vertices} x {len(times)} samples, "
          f"t in [{times[0]:.3g}, {times[-1]:.3g}]")
    print("  (the interactive window arrives with issue 4; see `hks-viewer --help`)")
    return 0
