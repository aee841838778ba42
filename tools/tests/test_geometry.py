"""The scene reading and meshes of the reference, against the worked examples of docs/scene-format.md."""

import numpy as np
import pytest

from sphere_tools import geometry
from sphere_tools.scene import camera_to_world, world_to_local

COURSE_W = [
    [0.75, 0.6495190528, 0.125],
    [-0.4330127019, 0.625, -0.6495190528],
    [-0.5, 0.4330127019, 0.75],
]
SPHERE_W = [
    [0.75, -0.4330127019, 0.5],
    [0.2165063509, 0.875, 0.4330127019],
    [-0.625, -0.2165063509, 0.75],
]


def test_rotation_conventions_match_the_worked_example():
    assert np.allclose(world_to_local((30, -30, -30), "course"), COURSE_W, atol=1e-9)
    assert np.allclose(world_to_local((30, -30, -30), "sphere"), SPHERE_W, atol=1e-9)
    v = np.array([0.3, -1.2, 2.5])
    assert np.allclose(world_to_local((30, -30, -30), "course") @ v, [-0.2419228634, -2.5037014427, 1.2053847577])
    assert np.allclose(world_to_local((30, -30, -30), "sphere") @ v, [1.9946152423, 0.0974836600, 1.9473076211])
    assert np.allclose(camera_to_world((30, -30, -30), "course") @ [0, 0, 1], [-0.5, 0.4330127019, 0.75])
    assert np.allclose(camera_to_world((30, -30, -30), "sphere"), np.eye(3))


@pytest.mark.parametrize(
    "rotation, offset, course, sphere",
    [
        ((0, 0, 90), (1, 0, 0), (0, 1, 0), (0, -1, 0)),
        ((90, 0, 0), (0, 1, 0), (0, 0, 1), (0, 0, -1)),
        ((0, 90, 0), (1, 0, 0), (0, 0, 1), (0, 0, 1)),
    ],
)
def test_single_axis_examples(rotation, offset, course, sphere):
    assert np.allclose(world_to_local(rotation, "course") @ offset, course, atol=1e-12)
    assert np.allclose(world_to_local(rotation, "sphere") @ offset, sphere, atol=1e-12)


def _volume(v, f):
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    return np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0


def test_meshes_are_outward_and_in_the_documented_frame():
    v, f, _, _ = geometry.local_mesh("cone", {"r_bottom": 1.0, "r_top": 0.25, "half_height": 0.5}, 64)
    assert _volume(v, f) > 0
    bottom, top = v[v[:, 1] < -0.49], v[v[:, 1] > 0.49]
    assert np.isclose(np.hypot(bottom[:, 0], bottom[:, 2]).max(), 1.0)  # wide at local y = −h
    assert np.isclose(np.hypot(top[:, 0], top[:, 2]).max(), 0.25)
    v, f, _, _ = geometry.local_mesh("torus", {"r1": 2.0, "r2": 0.5}, 64)
    assert _volume(v, f) > 0 and abs(v[:, 1]).max() <= 0.5 + 1e-12  # ring in the xz-plane, around local y
    assert np.isclose(_volume(v, f), 2 * np.pi**2 * 2.0 * 0.25, rtol=0.01)
    v, f, _, _ = geometry.local_mesh("box", {"extents": np.array([2.0, 0.5, 0.25])}, 0)
    assert np.allclose(v.max(axis=0), [2.0, 0.5, 0.25])  # half extents
    v, f, _, _ = geometry.local_mesh("boxframe", {"extents": np.array([1.0, 1.0, 1.0]), "thickness": 0.1}, 0)
    assert np.isclose(_volume(v, f), 8 - 3 * (2 * 0.9) ** 2 * 2 + 2 * (2 * 0.9) ** 3)
    v, f, _, _ = geometry.local_mesh("octahedron", {"s": 1.0}, 0)
    assert np.isclose(_volume(v, f), 4 / 3)
    v, f, normals, _ = geometry.local_mesh("mandelbulb", {"power": 8.0, "iterations": 12, "bailout": 2.0}, 0, 0.05)
    assert _volume(v, f) > 0 and np.linalg.norm(v, axis=1).max() < 2 ** (1 / 7) + 0.1
    assert np.allclose(np.linalg.norm(normals, axis=1), 1.0)


def test_placement_inverts_the_world_to_local_map():
    rng = np.random.default_rng(0)
    local = rng.normal(size=(10, 3))
    for conv in ("course", "sphere"):
        world = geometry.place(local, (1, 2, 3), (30, -30, -30), conv)
        back = (world - [1, 2, 3]) @ world_to_local((30, -30, -30), conv).T
        assert np.allclose(back, local)
