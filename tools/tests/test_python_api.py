"""The Python API (`import sphere`, tools/python): shapes and dtypes, agreement with the CLI's EXR to the bit,
the errors, the GIL release, Ctrl-C, and a render of every scene in scenes/."""

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import sphere

from sphere_tools import exr

ROOT = Path(__file__).resolve().parents[2]
SCENES = sorted((ROOT / "scenes").glob("*.json"))
SHOWCASE = ROOT / "scenes" / "showcase.json"


def test_render_gives_arrays_of_the_documented_shapes_and_dtypes():
    scene = sphere.Scene.load(SHOWCASE)
    r = sphere.render(scene, width=40, height=24, spp=2, precision="f32", threads=1)
    assert r.film.shape == (24, 40, 10) and r.film.dtype == np.float32
    assert r.rgb.shape == (24, 40, 3) and r.rgb.dtype == np.float32
    assert r.depth.shape == (24, 40) and r.normal.shape == (24, 40, 3)
    assert r.object_id.dtype == np.int32 and set(np.unique(r.object_id)) <= {-1, *range(len(scene))}
    assert r.steps.shape == (24, 40) and r.stalls.shape == (24, 40)
    # The per-pixel arrays are views of the film, not copies.
    assert np.shares_memory(r.rgb, r.film) and np.shares_memory(r.steps, r.film)
    hit = r.object_id >= 0
    assert hit.any()
    assert np.isfinite(r.depth[hit]).all() and np.isinf(r.depth[~hit]).all()
    assert np.allclose(np.linalg.norm(r.normal[hit], axis=-1), 1.0, atol=1e-5)
    s = r.stats
    assert s["threads"] == 1 and s["pixels"] == 40 * 24 and s["wall_time"] > 0
    assert s["rays"] == s["primary_rays"] + s["shadow_rays"] + s["reflection_rays"]
    # The pixels' steps add up to the render's counter.
    assert int(r.steps.sum(dtype=np.float64)) == s["steps"]
    assert r.settings["width"] == 40 and r.settings["spp"] == 2
    srgb = r.to_srgb8()
    assert srgb.shape == (24, 40, 3) and srgb.dtype == np.uint8


def test_the_image_equals_the_clis_exr_to_the_bit(sphere_bin, tmp_path):
    out = tmp_path / "cli.exr"
    args = ["--size", "48x27", "--spp", "2", "--precision", "f32", "--engine", "simd", "--culling", "exact"]
    subprocess.run([str(sphere_bin), "render", str(SHOWCASE), "-o", str(out), *args], check=True)
    cli = exr.read(out)
    r = sphere.render(sphere.Scene.load(SHOWCASE), width=48, height=27, spp=2, precision="f32", culling="exact")
    for i, name in enumerate(["R", "G", "B"]):
        assert np.array_equal(r.rgb[..., i].view(np.uint32), cli[name].astype(np.float32).view(np.uint32)), name
    assert np.array_equal(r.depth.view(np.uint32), cli["depth"].astype(np.float32).view(np.uint32))
    assert np.array_equal(r.object_id, cli["object_id"].astype(np.int32))
    # And saving from Python writes the same file as the CLI.
    mine = tmp_path / "py.exr"
    r.save(mine)
    again = exr.read(mine)
    assert all(np.array_equal(again[k], cli[k]) for k in cli), sorted(cli)
    # With the same header, but for the scene's name as each was given it.
    from sphere_tools import provenance

    py_made, cli_made = provenance.read(mine), provenance.read(out)
    assert py_made == dict(r.made) and py_made["engine"] == "simd" and py_made["precision"] == "f32"
    assert {k: v for k, v in py_made.items() if k != "scene"} == {k: v for k, v in cli_made.items() if k != "scene"}


def test_settings_override_for_one_render_and_the_scene_keeps_its_own():
    scene = sphere.Scene.load(SHOWCASE)
    before = scene.settings
    r = sphere.render(scene, width=16, height=9, shadows="soft", soft_k=8, max_steps=50, epsilon=1e-3)
    assert r.settings["shadows"] == "soft" and r.settings["soft_k"] == 8
    assert r.settings["max_steps"] == 50 and r.settings["epsilon"] == 1e-3
    assert scene.settings == before
    relaxed = sphere.render(scene, width=16, height=9, stepping="relaxed", relaxation=1.3, epsilon_floor=False)
    assert relaxed.settings["relaxation"] == 1.3 and relaxed.settings["epsilon_floor"] is False


@pytest.mark.parametrize("path", SCENES, ids=[p.stem for p in SCENES])
def test_every_scene_renders(path):
    scene = sphere.Scene.load(path)
    info = scene.info()
    assert info["objects"] == len(scene) == sum(info["kinds"].values())
    r = sphere.render(scene, width=24, height=14, threads=1)
    assert np.isfinite(r.rgb).all() and r.stats["primary_rays"] >= 24 * 14
    # Packet lanes by kind of march: each kind starts with one lane per ray
    # of its kind, and the kinds' steps are all the steps.
    kinds = r.stats["occupancy"]
    for kind, rays in [("camera", "primary_rays"), ("shadow", "shadow_rays"), ("reflection", "reflection_rays")]:
        assert kinds[kind]["started"] == r.stats[rays], (kind, kinds)
    assert sum(k["steps"] for k in kinds.values()) == r.stats["steps"]


def test_sdf_of_a_sphere_is_its_distance():
    scene = sphere.Scene.from_dict(
        {
            "camera": {"fov": 60, "position": [0, 0, -5]},
            "pointlights": [],
            "objects": [{"kind": "sphere", "position": [1, 2, 3], "params": {"radius": 0.5}}],
        }
    )
    p = np.array([[1, 2, 3], [4, 6, 3], [1, 2, 3.25]], dtype=np.float64)
    assert sphere.sdf(scene, 0, p).tolist() == [-0.5, 4.5, -0.25]
    assert sphere.sdf(scene, 0, [[1, 2, 4]]).dtype == np.float64
    with pytest.raises(ValueError, match=r"points: expected shape \(N, 3\)"):
        sphere.sdf(scene, 0, np.zeros((4, 2)))
    with pytest.raises(ValueError, match="object"):
        sphere.sdf(scene, 3, p)


def test_bad_scenes_raise_scene_error_with_the_json_path(tmp_path):
    sphere_at = {"kind": "sphere", "position": [0, 0, 0], "params": {"radius": -1}}
    bad = {"camera": {"fov": 60, "position": [0, 0, -5]}, "pointlights": [], "objects": [sphere_at]}
    with pytest.raises(sphere.SceneError, match=r"^<dict>: objects\[0\]\.params\.radius: must be > 0"):
        sphere.Scene.from_dict(bad)
    assert issubclass(sphere.SceneError, ValueError)
    with pytest.raises(sphere.SceneError, match=r"x.json:1:\d+: malformed JSON"):
        sphere.Scene.from_json("{", "x.json")
    with pytest.raises(sphere.SceneError, match="unknown kind"):
        sphere.Scene.from_dict({**bad, "objects": [{"kind": "blob", "position": [0, 0, 0], "params": {}}]})
    with pytest.raises(OSError, match="missing.json"):
        sphere.Scene.load(tmp_path / "missing.json")


def test_bad_arguments_name_the_argument():
    scene = sphere.Scene.load(SHOWCASE)
    cases = [
        (TypeError, "width: expected an int", {"width": "40"}),
        (TypeError, "spp: expected an int", {"spp": True}),
        (ValueError, "engine: unknown engine 'fast'", {"engine": "fast"}),
        (ValueError, "precision: unknown precision 'f16'", {"precision": "f16"}),
        (ValueError, "culling: unknown culling", {"culling": "some"}),
        (ValueError, "stepping: unknown stepping", {"stepping": "big"}),
        (ValueError, r"relaxation must be in \[1, 2\)", {"relaxation": 2.5}),
        (ValueError, "threads: must be at least 1", {"threads": 0}),
        (sphere.SceneError, "render\\(\\): width", {"width": 0}),
        (sphere.SceneError, "render\\(\\): epsilon", {"epsilon": -1.0}),
        (sphere.SceneError, "render\\(\\): epsilom: unknown field", {"epsilom": 1e-3}),
        (ValueError, "not expressible as JSON", {"epsilon": float("nan")}),
    ]
    for error, message, kwargs in cases:
        with pytest.raises(error, match=message):
            sphere.render(scene, **kwargs)


def test_the_gil_is_released_during_a_render():
    """A Python thread keeps counting while a render runs; with the GIL held it could not.

    The switch interval is cut to 0.1 ms so that the counting the thread gets in while the GIL changes hands
    around the call is small against a render of 50 ms or more; the count during the render must reach a
    quarter of the thread's own rate (measured while the main thread sleeps) times the render's wall time."""
    scene = sphere.Scene.load(SHOWCASE)
    count = [0]
    stop = threading.Event()

    def counter():
        while not stop.is_set():
            count[0] += 1

    interval = sys.getswitchinterval()
    sys.setswitchinterval(1e-4)
    try:
        t = threading.Thread(target=counter)
        t.start()
        start, at = count[0], time.perf_counter()
        time.sleep(0.1)
        rate = (count[0] - start) / (time.perf_counter() - at)
        before = count[0]
        r = sphere.render(scene, width=320, height=180, spp=2, threads=1)
        during = count[0] - before
        stop.set()
        t.join()
    finally:
        sys.setswitchinterval(interval)
    wall = r.stats["wall_time"]
    assert wall > 0.05, r.stats
    assert during > 0.25 * rate * wall, (during, rate, wall)


def test_two_renders_in_two_threads_overlap():
    """A short render made in the main thread while a long one runs in another finishes first (with the GIL held
    through a render, the main thread could not even wake up before the long render ended), and both images
    equal the same renders made one at a time."""
    scene = sphere.Scene.load(SHOWCASE)
    long, short = {"width": 480, "height": 270, "spp": 2, "threads": 1}, {"width": 32, "height": 18, "threads": 1}
    results, finished = {}, []
    entered = threading.Event()

    def run(name, kw):
        if name == "long":
            entered.set()
        results[name] = sphere.render(scene, **kw)
        finished.append(name)

    t = threading.Thread(target=run, args=("long", long))
    t.start()
    entered.wait()
    time.sleep(0.05)
    run("short", short)
    t.join()
    assert finished == ["short", "long"], {k: r.stats["wall_time"] for k, r in results.items()}
    for name, kw in (("long", long), ("short", short)):
        np.testing.assert_array_equal(results[name].film, sphere.render(scene, **kw).film)


def test_ctrl_c_stops_a_render_with_keyboard_interrupt():
    code = (
        "import sys, sphere\n"
        f"scene = sphere.Scene.load({str(SHOWCASE)!r})\n"
        "print('ready', flush=True)\n"
        "try:\n"
        "    sphere.render(scene, width=4000, height=2000, spp=4, threads=1)\n"
        "except KeyboardInterrupt:\n"
        "    print('interrupted', flush=True)\n"
        "    sys.exit(3)\n"
    )
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True, env=dict(os.environ))
    assert p.stdout.readline().strip() == "ready"
    time.sleep(0.5)
    start = time.monotonic()
    p.send_signal(signal.SIGINT)
    out, _ = p.communicate(timeout=60)
    assert p.returncode == 3 and "interrupted" in out
    # Between bands: far sooner than the whole render (minutes at this size).
    assert time.monotonic() - start < 30


def test_version_engines_and_isa():
    assert sphere.__version__.startswith("0.1.0+")
    names = [e["name"] for e in sphere.engines()]
    assert names[0] == "simd" and {"baseline", "algorithmic", "simd"} <= set(names)
    assert sphere.isa() in {"portable", "avx2", "avx512"}
    assert sphere.CHANNELS[:3] == ("r", "g", "b") and len(sphere.CHANNELS) == 10


def test_info_matches_the_clis_json(sphere_bin):
    out = subprocess.run([str(sphere_bin), "info", "--json", str(SHOWCASE)], check=True, capture_output=True, text=True)
    assert json.loads(out.stdout) == sphere.Scene.load(SHOWCASE).info()
