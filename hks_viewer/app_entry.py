"""`hks-viewer [MESH ...]`: the window, or one view rendered headless with ``--screenshot``."""

from __future__ import annotations

import argparse
import sys


def _parser() -> argparse.ArgumentParser:
    from hks_viewer.cli import _Parser

    p = _Parser(prog="hks-viewer", description="Heat Kernel Signature explorer")
    p.add_argument("mesh", nargs="*", help="mesh file(s); several open side by side (a demo shape "
                   "when none is given)")
    p.add_argument("--pick", type=int, action="append", default=[], metavar="V",
                   help="pick a vertex (file id); repeat to pin more")
    p.add_argument("--t-range", type=float, nargs=2, metavar=("T1", "T2"))
    p.add_argument("--t", type=float, help="time of the k_t colour map")
    p.add_argument("--mode", choices=("hks", "similarity", "matches", "heat", "eigen", "features"),
                   default="hks")
    p.add_argument("--scaled", action="store_true")
    p.add_argument("--screenshot", metavar="OUT.png", help="render that view without a window and exit")
    p.add_argument("--size", type=int, nargs=2, default=(1200, 900), metavar=("W", "H"))
    p.add_argument("--state", metavar="FILE.json", help="restore a saved session")
    p.add_argument("--k", type=int, default=100)
    p.add_argument("--laplacian", choices=("cotan", "mesh", "robust"), default="cotan")
    p.add_argument("--demo", default="spiky_blob",
                   help="demo shape when no mesh is given, or a set of poses side by side "
                        "(e.g. --demo creature)")
    p.add_argument("--cache-dir")
    return p


def _sources(args) -> list:
    """The meshes to open: the files given, else the demo shape or the demo set's poses."""
    from hks_viewer.core.errors import HKSError
    from hks_viewer.core.shapes import DEMO_SETS, DEMO_SHAPES, demo_mesh, demo_set

    if args.mesh:
        return list(args.mesh)
    if args.demo in DEMO_SETS:
        return demo_set(args.demo)
    if args.demo not in DEMO_SHAPES:
        raise HKSError(f"unknown demo {args.demo!r}; choose from {', '.join([*DEMO_SHAPES, *DEMO_SETS])}")
    return [demo_mesh(args.demo)]


def _shapes_from(args):
    """Headless: load, compute on common times and apply the picks to the first shape."""
    from hks_viewer.core.cache import SpectrumCache
    from hks_viewer.core.mesh import load_mesh
    from hks_viewer.core.spectrum import compute_spectrum
    from hks_viewer.model.session import SpectrumSettings
    from hks_viewer.model.shapeset import ShapeSet

    sources = _sources(args)
    shapes = ShapeSet.of(len(sources), SpectrumSettings(laplacian=args.laplacian, k=args.k))
    cache = SpectrumCache(args.cache_dir)
    spectra = []
    for member, src in zip(shapes.members, sources, strict=True):
        mesh = load_mesh(src) if isinstance(src, str) else src
        member.set_mesh(mesh, src if isinstance(src, str) else None)
        spectra.append(compute_spectrum(mesh, k=args.k, laplacian=args.laplacian, cache=cache))
    shapes.set_spectra(spectra)
    _apply_args(shapes.members[0], args)
    return shapes


def _apply_args(session, args) -> None:
    if args.pick:
        ids = session.mesh.to_clean_ids(args.pick)
        session.picks = [int(v) for v in ids]
        session.picks_changed.emit()
    if args.t_range:
        session.set_t_range(*args.t_range)
    if args.t:
        session.set_t(args.t)
    session.set_view(args.mode, scaled=args.scaled)


def run_window(argv: list[str]) -> int:
    args = _parser().parse_args(argv)
    if args.screenshot:
        from hks_viewer.app.scene import render_screenshot, render_views
        from hks_viewer.core.errors import HKSError

        try:
            shapes = _shapes_from(args)
        except (HKSError, ValueError) as exc:
            print(f"hks-viewer: error: {exc}", file=sys.stderr)
            return 2
        if len(shapes) == 1:
            render_screenshot(shapes.members[0], args.screenshot, size=tuple(args.size))
        else:
            render_views(shapes.members, args.screenshot, size=tuple(args.size))
        print(f"wrote {args.screenshot}")
        return 0
    try:
        from PyQt5.QtWidgets import QApplication
    except ImportError:
        print("hks-viewer: error: the window needs the GUI extras: pip install 'hks-viewer[gui]'",
              file=sys.stderr)
        return 2
    import os

    if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY") and \
            os.environ.get("QT_QPA_PLATFORM") is None:
        print("hks-viewer: error: no display (set DISPLAY, or use --screenshot OUT.png)", file=sys.stderr)
        return 2
    from hks_viewer.app.window import MainWindow
    from hks_viewer.core.cache import SpectrumCache
    from hks_viewer.core.errors import HKSError
    from hks_viewer.model.session import SpectrumSettings, load_state
    from hks_viewer.model.shapeset import MAX_SHAPES

    try:
        sources = _sources(args)
        state = load_state(args.state) if args.state else None
    except HKSError as exc:
        print(f"hks-viewer: error: {exc}", file=sys.stderr)
        return 2
    if state is not None:
        sources = state.get("shapes") or [state.get("mesh")]
    if len(sources) > MAX_SHAPES:
        print(f"hks-viewer: error: at most {MAX_SHAPES} meshes side by side", file=sys.stderr)
        return 2
    app = QApplication.instance() or QApplication(sys.argv[:1])
    window = MainWindow(SpectrumCache(args.cache_dir), SpectrumSettings(laplacian=args.laplacian, k=args.k),
                        n_views=len(sources))
    window.show()
    if state is not None:
        window.restore_state(state)
    else:
        if args.pick or args.t_range or args.t or args.mode != "hks" or args.scaled:
            def apply_once() -> None:
                window.session.spectrum_changed.disconnect(apply_once)
                _apply_args(window.session, args)

            window.session.spectrum_changed.connect(apply_once)
        window.open_set(sources)
    return app.exec_()
