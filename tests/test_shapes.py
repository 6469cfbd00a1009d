"""Demo shapes: made by our code, closed and clean, shipped in assets/ exactly as regenerated."""

import numpy as np
import pytest

from hks_viewer.core import shapes
from hks_viewer.core.implicit import Capsule, capsule_field, mesh_implicit
from hks_viewer.core.mesh import clean_mesh, load_mesh
from hks_viewer.core.topology import mesh_health


def test_surface_nets_sphere_is_closed_round_and_outward():
    v, f = mesh_implicit(capsule_field([Capsule((0, 0, 0), (0, 0, 0), 1.0)], 0.1),
                         (-1.1, -1.1, -1.1), (1.1, 1.1, 1.1), 0.08)
    h = mesh_health(clean_mesh(v, f))
    assert (h.boundary_edges, h.nonmanifold_edges, h.nonmanifold_vertices, h.genus) == (0, 0, 0, 0)
    np.testing.assert_allclose(np.linalg.norm(v, axis=1), 1.0, atol=1e-6)  # projected onto f = 0
    volume = np.einsum("ij,ij->i", v[f[:, 0]], np.cross(v[f[:, 1]], v[f[:, 2]])).sum() / 6
    assert volume == pytest.approx(4 / 3 * np.pi, rel=0.01)  # positive: normals point outward
    assert h.area == pytest.approx(4 * np.pi, rel=0.01)


@pytest.mark.parametrize("name", [n for n in shapes.DEMO_SHAPES if n != "rectangle"])
def test_demo_shapes_are_closed_genus_zero_manifolds(name):
    h = mesh_health(shapes.demo_mesh(name))
    assert h.boundary_edges == 0 and h.nonmanifold_edges == 0 and h.nonmanifold_vertices == 0
    assert h.components == 1 and h.genus == 0
    assert 2000 <= h.n_vertices <= 12000  # small enough to ship, fine enough for k = 300


def test_assets_are_what_the_generator_makes(tmp_path):
    written = shapes.write_assets(tmp_path)
    for path in written:
        shipped = shapes.ASSETS / path.name
        assert shipped.is_file(), f"{path.name} missing from assets/: run python -m hks_viewer.core.shapes"
        assert shipped.read_bytes() == path.read_bytes(), f"{path.name} differs from its generator"


def test_creature_poses_share_connectivity_and_are_nearly_isometric():
    meshes = shapes.demo_set("creature")
    rest = meshes[0]
    e = rest.faces[:, [0, 1]]
    base = np.linalg.norm(rest.vertices[e[:, 0]] - rest.vertices[e[:, 1]], axis=1)
    for m in meshes[1:]:
        assert np.array_equal(m.faces, rest.faces)
        assert not np.allclose(m.vertices, rest.vertices)  # the pose really moved
        length = np.linalg.norm(m.vertices[e[:, 0]] - m.vertices[e[:, 1]], axis=1)
        change = np.abs(length / base - 1)
        assert np.median(change) < 1e-9 and np.percentile(change, 90) < 0.05
        assert m.area() == pytest.approx(rest.area(), rel=0.01)


def test_fig5_points_are_tips_and_the_bar_end():
    m = shapes.demo_mesh("fig5_bar")
    pts = m.vertices[shapes.fig5_points(m.vertices)]
    np.testing.assert_allclose(pts[:3, 2], [1.75, 1.75, 2.55], atol=0.02)
    assert pts[3, 0] == pytest.approx(4.5, abs=0.02)


def test_demo_mesh_reads_the_shipped_file_like_a_user_file():
    m = shapes.demo_mesh("creature_walk")
    assert m.name == "creature_walk"
    same = load_mesh(shapes.ASSETS / "creature_walk.ply")
    np.testing.assert_array_equal(m.vertices, same.vertices)
    # and the file holds what the generator makes (read back, vertex for vertex; PLY stores float32)
    v, f = shapes.DEMO_SHAPES["creature_walk"]()
    made = clean_mesh(v, f)
    np.testing.assert_allclose(m.vertices, made.vertices, rtol=0, atol=1e-6)
    np.testing.assert_array_equal(m.faces, made.faces)
