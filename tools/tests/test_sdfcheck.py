"""Our SDFs against distances to independent meshes (sphere_tools/sdfcheck.py), at a CI-sized resolution."""

import tempfile

import numpy as np
import pytest

from sphere_tools import sdfcheck


@pytest.fixture(scope="module")
def report(sphere_bin):
    return sdfcheck.run(segments=64, points=200, seed=3, log=print)


@pytest.mark.parametrize("kind", list(sdfcheck.CONFIGS))
def test_kind_passes(kind, report):
    r = report[kind]
    assert r["ok"], r
    assert r["sign_agreement"] == 1.0
    if r["exact"]:
        # Exact SDFs: outside, the error stays within the mesh's own tessellation bound.
        assert r["outside_max_error_over_tolerance"] <= 1.0


def _summary_of(kind, mesh_params, our_params, rotation, convention, ours_convention=None):
    rng = np.random.default_rng(5)
    with tempfile.TemporaryDirectory() as tmp:
        res = sdfcheck.check_config(
            kind,
            mesh_params,
            rotation,
            convention,
            64,
            200,
            rng,
            tmp,
            ours_as=(our_params, rotation, ours_convention or convention),
        )
    return sdfcheck.summarize(kind, [res])


def test_a_swapped_cone_is_caught(sphere_bin):
    right = [1.0, 0.3, 0.8]
    assert _summary_of("cone", right, right, (20, 0, -25), "course")["ok"]
    assert not _summary_of("cone", right, [0.3, 1.0, 0.8], (20, 0, -25), "course")["ok"]


def test_the_other_rotation_convention_is_caught(sphere_bin):
    box = {"extents": [1.0, 0.5, 0.25]}
    assert not _summary_of("box", box, box, (30, -30, -30), "course", ours_convention="sphere")["ok"]


def test_igl_and_trimesh_agree(sphere_bin):
    from sphere_tools import geometry

    rng = np.random.default_rng(2)
    for kind, params in [("torus", {"r1": 1.0, "r2": 0.3}), ("box", {"extents": np.array([1.0, 0.5, 0.25])})]:
        v, f, _, _ = geometry.local_mesh(kind, params, 32)
        pts = rng.uniform(-1.6, 1.6, (300, 3))
        a = sdfcheck.mesh_signed_distance(v, f, pts, "igl")
        b = sdfcheck.mesh_signed_distance(v, f, pts, "trimesh")
        assert np.abs(a - b).max() < 1e-6, kind
