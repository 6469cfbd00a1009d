"""The interactive path in milliseconds, beside its memory-bound floor, and the render time.

    python benchmarks/bench_interactive.py [--meshes bumpy100k armadillo_233k] [--k 300] [--times 100]

For each mesh (spectrum from the cache, computed once if missing):
- kₜ(x,x) at one t (the slider's colormap): one (n, k) · (k,) product;
- d[t1,t2](x, ·) from one vertex (Eq. 6) over half the samples;
- the matched set (distance + threshold);
- a recolour + render of an off-screen pyvista scene on this software-GL machine.
The floor is the bytes each query must read divided by the memory bandwidth measured in the same
run (a large array sum). Median of repeated runs.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

sys.path.insert(0, str(Path(__file__).parent))

from bench_spectrum import benchmark_mesh

from hks_viewer.core import analysis
from hks_viewer.core.cache import SpectrumCache
from hks_viewer.core.signature import SignatureField, paper_times
from hks_viewer.core.spectrum import compute_spectrum


def median_ms(fn, repeat: int = 15) -> float:
    fn()
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return 1000 * float(np.median(out))


def bandwidth_gbs() -> float:
    a = np.ones(64 * 2**20)  # 512 MB
    t = median_ms(lambda: a.sum(), 5) / 1000
    return a.nbytes / t / 1e9


def render_ms(mesh, values) -> float | None:
    try:
        import pyvista as pv

        from hks_viewer.app.scene import polydata
    except ImportError:
        return None
    plotter = pv.Plotter(off_screen=True, window_size=[1200, 900])
    poly = polydata(mesh)
    poly.point_data["values"] = values.copy()
    actor = plotter.add_mesh(poly, scalars="values", smooth_shading=True)
    plotter.show(auto_close=False)
    flip = [values, values[::-1].copy()]

    def frame():
        flip.reverse()
        poly.point_data["values"][:] = flip[0]
        actor.mapper.scalar_range = (float(values.min()), float(values.max()))
        plotter.render_window.Render()

    ms = median_ms(frame, 10)
    plotter.close()
    return ms


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--meshes", nargs="+", default=["bumpy100k", "armadillo_233k"])
    ap.add_argument("--k", type=int, default=300)
    ap.add_argument("--times", type=int, default=100)
    ap.add_argument("--threads", type=int, default=1, help="BLAS threads for the queries")
    args = ap.parse_args()
    bw = bandwidth_gbs()
    print(f"memory bandwidth (array sum, this run): {bw:.1f} GB/s; BLAS threads: {args.threads}")
    print("| mesh | vertices | k_t at one t | floor | d[t1,t2] from x | floor | matched set | render |")
    print("|---|---|---|---|---|---|---|---|")
    cache = SpectrumCache()
    for name in args.meshes:
        mesh = benchmark_mesh(name)
        if mesh is None:
            continue
        spec = compute_spectrum(mesh, k=args.k, cache=cache)
        times = paper_times(spec.evals, args.times, spec.zero_modes)
        field = SignatureField(spec.evals, spec.evecs, times, area=spec.area())
        t_mid = float(times[len(times) // 2])
        t1, t2 = float(times[0]), float(times[len(times) // 2])
        w = field.window(t1, t2)
        with threadpool_limits(args.threads):
            at_ms = median_ms(lambda f=field, t=t_mid: f.at(t))
            d_ms = median_ms(lambda f=field, a=t1, b=t2: f.distance_from(0, a, b))
            m_ms = median_ms(lambda f=field, a=t1, b=t2: analysis.matches(f, 0, a, b))
        at_floor = field.phi2.nbytes / bw / 1e6
        d_bytes = field._scaled32[:, w].nbytes + 8 * field.n_vertices
        d_floor = d_bytes / bw / 1e6
        r = render_ms(mesh, field.at(t_mid))
        render = f"{r:.0f} ms" if r is not None else "n/a"
        print(f"| {name} | {mesh.n_vertices:,} | {at_ms:.1f} ms | {at_floor:.1f} ms | {d_ms:.1f} ms "
              f"({w.stop - w.start} samples) | {d_floor:.1f} ms | {m_ms:.1f} ms | {render} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
