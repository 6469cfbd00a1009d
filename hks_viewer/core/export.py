"""Writing per-vertex fields: binary PLY with named scalar properties (readable by MeshLab, trimesh)."""

from __future__ import annotations

import os

import numpy as np


def write_ply(path: str | os.PathLike, vertices: np.ndarray, faces: np.ndarray,
              fields: dict[str, np.ndarray]) -> None:
    """Binary little-endian PLY: x, y, z and one float property per field, then the triangles."""
    n = len(vertices)
    names = [k.replace(" ", "_") for k in fields]
    dtype = np.dtype([("x", "<f4"), ("y", "<f4"), ("z", "<f4")] + [(k, "<f4") for k in names])
    rows = np.empty(n, dtype)
    rows["x"], rows["y"], rows["z"] = vertices[:, 0], vertices[:, 1], vertices[:, 2]
    for k, values in zip(names, fields.values(), strict=True):
        rows[k] = np.asarray(values, np.float32)
    tris = np.empty(len(faces), np.dtype([("n", "u1"), ("v", "<i4", (3,))]))
    tris["n"], tris["v"] = 3, faces
    header = ["ply", "format binary_little_endian 1.0", "comment written by hks-viewer",
              f"element vertex {n}", "property float x", "property float y", "property float z",
              *[f"property float {k}" for k in names],
              f"element face {len(faces)}", "property list uchar int vertex_indices", "end_header", ""]
    with open(path, "wb") as fh:
        fh.write("\n".join(header).encode("ascii"))
        fh.write(rows.tobytes())
        fh.write(tris.tobytes())
