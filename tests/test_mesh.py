"""Mesh input: cleaning keeps the file's vertex numbering; the health report counts correctly."""

import numpy as np
import pytest

from hks_viewer.core.errors import MeshError
from hks_viewer.core.mesh import clean_mesh, load_mesh
from hks_viewer.core.shapes import grid, icosphere
from hks_viewer.core.topology import mesh_health


def test_weld_drop_and_map_back_to_file_ids():
    # two triangles of a square written with a seam (vertex 4 duplicates vertex 1), an unused
    # vertex 5, a degenerate face and a duplicate face
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [1, 0, 0], [9, 9, 9]], float)
    f = np.array([[0, 1, 2], [4, 3, 2], [0, 0, 2], [2, 1, 0]])
    m = clean_mesh(v, f)
    assert m.n_vertices == 4 and m.n_faces == 2
    assert m.file_to_clean[4] == m.file_to_clean[1]
    assert m.file_to_clean[5] == -1
    assert list(m.file_index) == [0, 1, 2, 3]
    assert any("welded 1" in r for r in m.repairs)
    assert any("degenerate" in r for r in m.repairs)
    assert any("duplicate faces" in r for r in m.repairs)
    assert any("unreferenced" in r for r in m.repairs)
    rows = m.to_file_rows(np.arange(4.0) + 10)
    assert rows.tolist() == [10, 11, 12, 13, 11, 0]
    with pytest.raises(MeshError, match="removed"):
        m.to_clean_ids(5)
    with pytest.raises(MeshError, match="does not exist"):
        m.to_clean_ids(6)


def test_obj_reader_keeps_file_order_and_triangulates(tmp_path):
    p = tmp_path / "quad.obj"
    p.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/1 4/1\n")
    m = load_mesh(p)
    assert m.n_faces == 2 and m.n_vertices == 4
    assert any("triangulated 1" in r for r in m.repairs)
    np.testing.assert_allclose(m.area(), 1.0)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", "empty"),
        ("this is not a mesh\n", "cannot read|no vertices"),
        ("v 0 0 0\nv 1 0 0\nv nan 1 0\nf 1 2 3\n", "NaN"),
        ("v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n", "degenerate"),
        ("v 0 0 0\nv 1 0 0\nf 1 2 7\n", "refers to vertex"),
    ],
)
def test_bad_files_give_one_line_errors(tmp_path, text, message):
    p = tmp_path / "bad.obj"
    p.write_text(text)
    with pytest.raises(MeshError, match=message) as err:
        load_mesh(p)
    assert "\n" not in str(err.value)


def test_point_cloud_is_kept_whole(tmp_path):
    pts = np.random.default_rng(0).normal(size=(50, 3))
    m = clean_mesh(pts, None)
    assert m.is_point_cloud and m.n_vertices == 50


def test_health_of_closed_sphere_and_open_sheet():
    h = mesh_health(clean_mesh(*icosphere(3)))
    assert (h.components, h.boundary_loops, h.genus, h.euler_characteristic) == (1, 0, 0, 2)
    assert h.orientable and h.is_manifold
    np.testing.assert_allclose(h.area, 4 * np.pi, rtol=5e-3)
    h = mesh_health(clean_mesh(*grid(6, 4)))
    assert (h.boundary_loops, h.genus, h.components) == (1, 0, 1)
    assert h.boundary_edges == 2 * (6 + 4)


def test_health_flags_nonmanifold_pieces_and_moebius():
    # three triangles on one edge
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1]], float)
    h = mesh_health(clean_mesh(v, [[0, 1, 2], [0, 1, 3], [0, 1, 4]]))
    assert h.nonmanifold_edges == 1 and h.genus is None
    # two fans touching at one vertex (a bow tie)
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [-1, 0, 0], [-1, -1, 0]], float)
    h = mesh_health(clean_mesh(v, [[0, 1, 2], [0, 3, 4]]))
    assert h.nonmanifold_vertices == 1 and h.nonmanifold_edges == 0
    # a Moebius strip: a 2 x n grid glued with a twist
    n = 12
    t = np.arange(n) * 2 * np.pi / n
    verts = []
    for s in (-0.3, 0.3):
        verts.append(np.stack([(1 + s * np.cos(t / 2)) * np.cos(t), (1 + s * np.cos(t / 2)) * np.sin(t),
                               s * np.sin(t / 2)], 1))
    verts = np.concatenate(verts)
    faces = []
    for i in range(n):
        j = (i + 1) % n
        a, b = i, i + n
        c, d = (j, j + n) if j else (n, 0)  # the twist swaps the two rails
        faces += [[a, c, b], [b, c, d]]
    h = mesh_health(clean_mesh(verts, faces))
    assert h.orientable is False and h.boundary_loops == 1 and h.genus is None


@pytest.mark.real_meshes
def test_spot_becomes_one_closed_surface(shared_meshes):
    for name in ("spot.obj", "spot_low.obj"):
        m = load_mesh(shared_meshes / name)
        h = mesh_health(m)
        assert (h.components, h.boundary_edges, h.genus) == (1, 0, 0), name


@pytest.mark.real_meshes
def test_real_mesh_counts(shared_meshes):
    h = mesh_health(load_mesh(shared_meshes / "torus.obj"))
    assert h.genus == 1 and h.is_closed
    bunny = load_mesh(shared_meshes / "robustness" / "stanford-bunny.obj")
    assert bunny.n_file_vertices - bunny.n_vertices == 1113
    assert mesh_health(bunny).boundary_loops == 5
    h = mesh_health(load_mesh(shared_meshes / "robustness" / "platonic_shelf.obj"))
    assert h.components == 5
