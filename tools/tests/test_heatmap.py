"""`sphere-tools heatmap`: the stalls layer of our EXR as a PNG, on a synthetic file and on a render that stalls."""

import json

import numpy as np

from sphere_tools import cli, exr, ours

# The scene of tests/stalls.rs: a sphere a million units away, hit epsilon 1e-6, where f32 steps stall when the
# epsilon is kept absolute (--no-epsilon-floor).
FAR = {
    "camera": {"fov": 40, "position": [0, 0, 0]},
    "pointlight": {"position": [0, 0, 0], "emission": [1, 1, 1]},
    "objects": [{"kind": "sphere", "position": [0, 0, 1000000], "params": {"radius": 200000}}],
    "render": {"width": 24, "height": 12, "epsilon": 1e-6, "max_distance": 2e6, "max_steps": 200},
}


def test_heatmap_of_a_synthetic_layer(tmp_path, capsys):
    stalls = np.zeros((3, 4), dtype=np.float32)
    stalls[0, 0], stalls[1, 2], stalls[2, 3] = 10, 20, 30
    zeros = np.zeros((3, 4), dtype=np.float32)
    path = tmp_path / "x.exr"
    exr.write(path, {"R": zeros, "G": zeros, "B": zeros, "stalls": stalls}, lossless=True)
    assert cli.main(["heatmap", str(path)]) == 0
    out = capsys.readouterr().out
    assert "stalls: 3 of 12 pixels nonzero, total 60, max 30" in out, out
    assert (tmp_path / "x.stalls.png").read_bytes().startswith(b"\x89PNG")
    assert cli.main(["heatmap", str(path), "--channel", "steps"]) == 2
    err = capsys.readouterr().err
    assert "no channel 'steps'" in err and "stalls" in err and err.count("\n") == 1, err


def test_heatmap_of_a_render_that_stalls(sphere_bin, tmp_path, capsys):
    scene = tmp_path / "far.json"
    scene.write_text(json.dumps(FAR))
    for precision in ("f32", "f64"):
        image = tmp_path / f"far-{precision}.exr"
        ours.render(scene, image, engine="simd", precision=precision, extra=("--no-epsilon-floor",))
        total = exr.read(image)["stalls"].sum()
        assert (total > 0) == (precision == "f32"), (precision, total)
        assert cli.main(["heatmap", str(image), "-o", str(tmp_path / f"{precision}.png")]) == 0
    assert (tmp_path / "f32.png").stat().st_size > 0
    assert "stalls: " in capsys.readouterr().out
    # With the epsilon floor (the default) nothing stalls.
    floored = tmp_path / "far-floor.exr"
    ours.render(scene, floored, engine="simd", precision="f32")
    assert exr.read(floored)["stalls"].sum() == 0
