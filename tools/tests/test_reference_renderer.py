"""The reference renderer on its own: Mitsuba's LLVM back end works here, and the reference reproduces the
documented test vectors of the minimal scene of docs/scene-format.md (values from `sphere render`)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from sphere_tools import mitsuba_env, reference
from sphere_tools import scene as scene_mod

SMOKE = """
from sphere_tools import mitsuba_env
mi, dr = mitsuba_env.load()
scene = mi.load_dict({"type": "scene", "integrator": {"type": "path"},
    "sensor": {"type": "perspective", "film": {"type": "hdrfilm", "width": 8, "height": 6},
               "sampler": {"type": "independent", "sample_count": 4}},
    "ball": {"type": "sphere"}, "sky": {"type": "constant"}})
image = mi.render(scene)
m = dr.maximum(mi.Float(1.0, 3.0), mi.Float(2.0, 2.0))
print(image.shape, list(m))
"""


def test_mitsuba_render_runs():
    """`mi.render` and a float dr.maximum: with Debian's LLVM 15 both abort the process (uncatchable), so they
    run in a child process whose exit code is checked."""
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).resolve().parents[1]))
    cmd = [sys.executable, "-c", SMOKE]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300, env=env, check=False)
    assert proc.returncode == 0, f"exit {proc.returncode}: {proc.stderr[-2000:]}"
    assert "(6, 8, 3) [2.0, 3.0]" in proc.stdout, proc.stdout


def test_libllvm_is_not_15():
    mitsuba_env.load()
    assert "15" not in os.path.basename(os.environ["DRJIT_LIBLLVM_PATH"]), os.environ["DRJIT_LIBLLVM_PATH"]


MINIMAL = {
    "camera": {"fov": 40, "position": [0, 1, -6], "rotation": [-10, 0, 0]},
    "pointlight": {"position": [3, 5, -3], "emission": [6, 6, 6]},
    "objects": [
        {
            "kind": "plane",
            "position": [0, 0, 0],
            "color": [0.6, 0.6, 0.6],
            "params": {"normal": [0, 1, 0], "displacement": -1},
        },
        {
            "kind": "sphere",
            "position": [0, 0, 0],
            "color": [0.8, 0.2, 0.2],
            "reflection": 0.3,
            "shininess": 40,
            "params": {"radius": 1},
        },
    ],
    "render": {"width": 200, "height": 100},
}

# (x, y): linear RGB, depth, normal, object_id — the table of docs/scene-format.md, "A complete minimal scene".
VECTORS = {
    (0, 0): ((0, 0, 0), np.inf, (0, 0, 0), -1),
    (100, 50): ((0.258514, 0.064628, 0.064628), 5.085594, (0.018510, 0.098679, -0.994947), 1),
    (120, 40): ((0.499313, 0.124828, 0.124828), 5.742580, (0.845509, 0.401898, -0.351557), 1),
    (130, 30): ((0.036457, 0.036457, 0.036457), 61.086910, (0, 1, 0), 0),
    (100, 90): ((0.500029, 0.500029, 0.500029), 4.493731, (0, 1, 0), 0),
    (60, 80): ((0.394430, 0.394430, 0.394430), 5.423944, (0, 1, 0), 0),
}


@pytest.fixture(scope="module")
def minimal(tmp_path_factory):
    path = tmp_path_factory.mktemp("minimal") / "minimal.json"
    path.write_text(json.dumps(MINIMAL))
    channels, _, mesh_error = reference.render(scene_mod.load(path))
    return channels, mesh_error


def test_reference_reproduces_the_documented_pixels(minimal, tmp_path):
    ch, mesh_error = minimal
    path = tmp_path / "minimal.json"
    path.write_text(json.dumps(MINIMAL))
    dirs = reference.camera_rays(scene_mod.load(path), 200, 100, 1, centre_only=True).reshape(100, 200, 3)
    for (x, y), (rgb, depth, normal, obj) in VECTORS.items():
        got = [float(ch[c][y, x]) for c in "RGB"]
        # Colours to 2e-3: float32 shading on hit points moved by up to the mesh error (shading.md §11).
        assert np.allclose(got, rgb, atol=2e-3), f"pixel ({x}, {y}): {got} vs {rgb}"
        assert int(ch["object_id"][y, x]) == obj
        if np.isinf(depth):
            assert np.isinf(ch["depth"][y, x])
        else:
            # Sphere tracing stops up to ε early, the mesh lies up to mesh_error inside the sphere: along the ray
            # that is (ε + mesh_error) / cos θ, plus float32 rounding of the depth.
            cos = abs(float(np.dot(dirs[y, x], normal)))
            tol = (1e-4 + mesh_error[obj]) / cos + 1e-6 * depth
            assert abs(float(ch["depth"][y, x]) - depth) < tol, (x, y, float(ch["depth"][y, x]), depth, tol)
        n = [float(ch[f"normal.{a}"][y, x]) for a in "XYZ"]
        assert np.allclose(n, normal, atol=2e-3), f"normal at ({x}, {y}): {n} vs {normal}"


def test_camera_rays_follow_the_documented_model(tmp_path):
    path = tmp_path / "minimal.json"
    path.write_text(json.dumps(MINIMAL))
    d = reference.camera_rays(scene_mod.load(path), 200, 100, 1, centre_only=True).reshape(100, 200, 3)
    assert np.allclose(d[90, 100], [0.0034911230, -0.4450444232, 0.8955016881], atol=1e-9)
    assert np.allclose(d[0, 0], [-0.5631086021, 0.1408804989, 0.8142858143], atol=1e-9)
