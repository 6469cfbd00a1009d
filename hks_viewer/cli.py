"""The `hks-viewer` command: batch subcommands over the core, and the window.

Vertex ids on the command line and in every output are the *file's* ids. Bad input ends with exit
code 2 and one line on stderr, never a traceback.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from pathlib import Path

import numpy as np

from hks_viewer.core.errors import Cancelled, HKSError

SUBCOMMANDS = ("compute", "info", "cache", "features", "figure")


class UsageError(HKSError):
    pass


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit code 2
        raise UsageError(f"{self.prog}: {message}")


def _add_cache_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--cache-dir", help="cache folder (default: $HKS_VIEWER_CACHE or the user cache)")
    p.add_argument("--no-cache", action="store_true", help="neither read nor write the cache")


def _add_spectrum_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("mesh", help="mesh or point-cloud file (OBJ, PLY, OFF, STL, GLB, ...)")
    p.add_argument("--k", type=int, default=300, help="number of eigenpairs (default 300)")
    p.add_argument("--laplacian", choices=("cotan", "mesh", "robust"), default="cotan")
    p.add_argument("--boundary", choices=("neumann", "dirichlet"), default="neumann")
    p.add_argument("--components", choices=("all", "largest"), default="all",
                   help="several pieces: the union of their spectra (all) or the largest only")
    p.add_argument("--tol", type=float, default=1e-10, help="eigensolver tolerance")
    p.add_argument("--geodesic", action="store_true",
                   help="mesh Laplacian: geodesic instead of Euclidean neighbourhoods")
    _add_cache_args(p)


def build_parser() -> dict[str, argparse.ArgumentParser]:
    compute = _Parser(prog="hks-viewer compute", description="eigenpairs and HKS to an npz")
    _add_spectrum_args(compute)
    compute.add_argument("--times", type=int, default=100, help="number of times (default 100)")
    compute.add_argument("--tmin", type=float, help="first time (default 4 ln10 / lambda_k)")
    compute.add_argument("--tmax", type=float, help="last time (default 4 ln10 / lambda_2)")
    compute.add_argument("--times-like", metavar="REF.npz", help="take the times of an earlier result")
    compute.add_argument("--scaled", action="store_true", help="hks divided by the heat trace")
    compute.add_argument("--drop-constant", action="store_true",
                         help="leave out the constant eigenpair (as the authors' code does)")
    compute.add_argument("--distance-from", type=int, metavar="VERTEX",
                         help="add d[t1,t2](VERTEX, .) as 'distance' (file vertex id)")
    compute.add_argument("--t-range", type=float, nargs=2, metavar=("T1", "T2"),
                         help="window of --distance-from (default: all times)")
    compute.add_argument("--out", required=True, help="output .npz")

    info = _Parser(prog="hks-viewer info", description="mesh health report")
    info.add_argument("mesh")

    cache = _Parser(prog="hks-viewer cache", description="inspect or clear the spectrum cache")
    cache.add_argument("action", choices=("info", "clear"))
    _add_cache_args(cache)

    features = _Parser(prog="hks-viewer features", description="HKS feature points (paper 5.1)")
    _add_spectrum_args(features)
    features.add_argument("--t", type=float, help="time (default: 3/4 of the way along log t)")
    features.add_argument("--times", type=int, default=100)
    features.add_argument("--out", help="write the file's vertex ids as a JSON list")

    figure = _Parser(prog="hks-viewer figure",
                     description="reproduce the paper's figures headless (PNG) and Table 1 (Markdown)")
    figure.add_argument("which", nargs="+", metavar="{1,...,9,table1,all}",
                        help="figure numbers, table1, or all")
    figure.add_argument("--out", required=True, help="output folder")
    figure.add_argument("--meshes", default=None,
                        help="folder with the paper's shapes (default ../shared/meshes beside the "
                             "checkout; demo shapes where a mesh is absent)")
    figure.add_argument("--k", type=int, default=300)
    _add_cache_args(figure)
    return {"compute": compute, "info": info, "cache": cache, "features": features, "figure": figure}


def _cache_from(args):
    from hks_viewer.core.cache import SpectrumCache

    return None if getattr(args, "no_cache", False) else SpectrumCache(args.cache_dir)


def _spectrum(args, mesh):
    from hks_viewer.core.spectrum import compute_spectrum

    params = {"neighbourhood": "geodesic"} if args.geodesic and args.laplacian == "mesh" else None
    return compute_spectrum(mesh, k=args.k, laplacian=args.laplacian, boundary=args.boundary,
                            components=args.components, tol=args.tol, params=params,
                            cache=_cache_from(args))


def _times(args, spectrum) -> np.ndarray:
    from hks_viewer.core.signature import LN10x4, log_times, paper_times

    if args.times_like:
        try:
            with np.load(args.times_like, allow_pickle=False) as ref:
                return np.asarray(ref["times"], float)
        except (OSError, KeyError, ValueError) as exc:
            raise UsageError(f"--times-like {args.times_like}: cannot read its times ({exc})") from None
    if args.tmin is None and args.tmax is None:
        return paper_times(spectrum.evals, args.times, spectrum.zero_modes)
    tmin = args.tmin if args.tmin is not None else LN10x4 / spectrum.evals[-1]
    tmax = args.tmax if args.tmax is not None else LN10x4 / spectrum.first_nonzero
    return log_times(tmin, tmax, args.times)


def cmd_compute(args) -> int:
    from hks_viewer.core.mesh import load_mesh
    from hks_viewer.core.signature import SignatureField, hks

    t0 = time.perf_counter()
    mesh = load_mesh(args.mesh)
    t_load = time.perf_counter() - t0
    spec = _spectrum(args, mesh)
    mesh = spec.mesh  # the piece actually used (components=largest drops the others)
    times = _times(args, spec)
    t1 = time.perf_counter()
    values = hks(spec.evals, spec.evecs, times, scaled=args.scaled, drop_constant=args.drop_constant)
    t_hks = time.perf_counter() - t1
    out = {
        "evals": spec.evals,
        "evecs": mesh.to_file_rows(spec.evecs),
        "mass": _mass_in_file_rows(mesh, spec.mass),
        "times": times,
        "hks": mesh.to_file_rows(values),
        "valid": mesh.file_to_clean >= 0,
        "vertex_map": mesh.file_to_clean,
        "faces": mesh.file_index[mesh.faces],
    }
    if args.distance_from is not None:
        vertex = int(mesh.to_clean_ids(args.distance_from)[0])
        field = SignatureField(spec.evals, spec.evecs, times, drop_constant=args.drop_constant,
                               area=spec.area())
        lo, hi = args.t_range if args.t_range else (times[0], times[-1])
        out["distance"] = mesh.to_file_rows(field.distance_from(vertex, lo, hi))
        out["t_range"] = np.array([lo, hi])
    elif args.t_range:
        raise UsageError("--t-range needs --distance-from")
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    np.savez(args.out, **out)
    lam2 = spec.first_nonzero
    stages = {"load": t_load, **spec.timings, "hks": t_hks}
    print(f"mesh        {mesh.name}: {mesh.n_vertices} vertices, {mesh.n_faces} faces"
          + (f" ({'; '.join(mesh.repairs)})" if mesh.repairs else ""))
    print(f"operator    {spec.laplacian}, {spec.boundary} boundary, k={spec.k}"
          + (f", {spec.zero_modes} zero modes" if spec.zero_modes != 1 else ""))
    print(f"spectrum    lambda_2={lam2:.6g}  lambda_k={spec.evals[-1]:.6g}"
          + (f"  residual<={spec.solver['max_residual']:.1e}" if spec.solver else ""))
    print(f"times       {len(times)} from {times[0]:.4g} to {times[-1]:.4g}")
    print("seconds     " + "  ".join(f"{k} {v:.2f}" for k, v in stages.items()))
    print(f"cache       {'hit' if spec.cache_hit else ('off' if args.no_cache else 'miss (stored)')}")
    for w in spec.warnings:
        print(f"note        {w}")
    print(f"wrote       {args.out}")
    return 0


def _mass_in_file_rows(mesh, mass):
    """Areas in the file's numbering: a welded vertex's area on its first copy, 0 on the others,
    so that Σ mass is the area and evecsᵀ diag(mass) evecs = I also in file rows."""
    out = np.zeros(mesh.n_file_vertices)
    out[mesh.file_index] = mass
    return out


def cmd_info(args) -> int:
    from hks_viewer.core.mesh import load_mesh
    from hks_viewer.core.topology import mesh_health

    mesh = load_mesh(args.mesh)
    print(f"{Path(args.mesh).name}")
    for line in mesh_health(mesh).lines():
        print(f"  {line}")
    return 0


def cmd_cache(args) -> int:
    from hks_viewer.core.cache import SpectrumCache

    cache = SpectrumCache(args.cache_dir)
    if args.action == "clear":
        n = cache.clear()
        print(f"removed {n} files from {cache.folder}")
        return 0
    entries = cache.entries()
    total = sum(e.size for e in entries)
    print(f"cache folder {cache.folder}")
    print(f"{len(entries)} entries, {total / 1e6:.1f} MB")
    for e in entries:
        m = e.meta
        if m.get("damaged"):
            print(f"  {e.key[:12]}  damaged ({e.size / 1e6:.1f} MB)")
            continue
        s = m.get("settings", {})
        print(f"  {e.key[:12]}  {m.get('name', '?'):<16} n={m.get('n_vertices')} k={m.get('k')} "
              f"{s.get('laplacian')}/{s.get('boundary')}  {e.size / 1e6:.1f} MB  "
              f"{time.strftime('%Y-%m-%d %H:%M', time.localtime(m.get('created', 0)))}")
    return 0


def cmd_features(args) -> int:
    from hks_viewer.core.analysis import feature_points, feature_time
    from hks_viewer.core.mesh import load_mesh
    from hks_viewer.core.signature import hks, paper_times

    mesh = load_mesh(args.mesh)
    if mesh.is_point_cloud:
        raise UsageError("feature points need a mesh with faces (the 2-ring)")
    spec = _spectrum(args, mesh)
    mesh = spec.mesh
    times = paper_times(spec.evals, args.times, spec.zero_modes)
    t = args.t if args.t is not None else feature_time(times)
    values = hks(spec.evals, spec.evecs, np.array([t]))[:, 0]
    ids = [int(i) for i in mesh.file_index[feature_points(mesh, values)]]
    print(f"{len(ids)} feature points at t={t:.4g}: {ids}")
    if args.out:
        Path(args.out).write_text(json.dumps(ids) + "\n")
    return 0


def cmd_figure(args) -> int:
    try:
        from hks_viewer.app.figures import DEFAULT_MESHES, make_figures
    except ImportError as exc:
        raise UsageError(f"hks-viewer figure needs the GUI extras (pip install 'hks-viewer[gui]'): "
                         f"{exc}") from None
    t0 = time.perf_counter()
    try:
        make_figures(args.which, args.out, args.meshes or DEFAULT_MESHES, cache=_cache_from(args),
                     k=args.k)
    except OSError as exc:
        raise UsageError(f"hks-viewer figure: cannot write to {args.out}: {exc.strerror or exc}") from None
    print(f"done in {time.perf_counter() - t0:.0f} s")
    return 0


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    warnings.simplefilter("default")
    parsers = build_parser()
    try:
        if argv and argv[0] in SUBCOMMANDS:
            args = parsers[argv[0]].parse_args(argv[1:])
            return {"compute": cmd_compute, "info": cmd_info, "cache": cmd_cache,
                    "features": cmd_features, "figure": cmd_figure}[argv[0]](args)
        if argv and argv[0] in ("-h", "--help"):
            print(_HELP)
            return 0
        from hks_viewer.app_entry import run_window

        return run_window(argv)
    except (HKSError, ValueError) as exc:
        kind = "cancelled" if isinstance(exc, Cancelled) else "error"
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        print(f"hks-viewer: {kind}: {msg}" if not isinstance(exc, UsageError) else msg,
              file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("hks-viewer: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into `head` and closed early
        return 0
    except MemoryError:
        print("hks-viewer: error: out of memory (try a smaller --k)", file=sys.stderr)
        return 2


_HELP = """usage: hks-viewer [MESH ...]                 open the window (a demo shape without MESH)
       hks-viewer compute MESH --out F.npz ...  eigenpairs, times and HKS to an npz
       hks-viewer info MESH                     mesh health report
       hks-viewer features MESH [--out F.json]  feature points (file vertex ids)
       hks-viewer cache {info,clear}            the spectrum cache
       hks-viewer figure {1..9,table1,all} --out DIR   the paper's figures, headless

'hks-viewer SUBCOMMAND --help' lists each subcommand's options."""
