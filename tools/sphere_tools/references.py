"""The committed reference images: reference/NAME.exr for every scenes/NAME.json, and reference/manifest.json
saying how each was made (size, samples, shadows, mesh resolution, the scene file's hash, the time it took)."""

import hashlib
import json
import platform
import time
from importlib import metadata

from sphere_tools import exr, reference
from sphere_tools import scene as scene_mod
from sphere_tools.ours import REPO

SCENES = REPO / "scenes"
REFERENCES = REPO / "reference"
MANIFEST = REFERENCES / "manifest.json"
# Modest, so that the committed EXRs stay small and CI's renders of ours at the same settings stay quick: the
# baseline engine takes about 70 s for all twelve scenes at this size on two cores.
SIZE = (320, 180)
SPP = 3


def sha256(path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def scene_names() -> list[str]:
    return sorted(p.stem for p in SCENES.glob("*.json"))


def load_manifest() -> dict:
    return json.loads(MANIFEST.read_text()) if MANIFEST.exists() else {"scenes": {}}


def reference_settings(sc: scene_mod.Scene, shadows: str | None = None) -> tuple[scene_mod.Scene, str]:
    """The scene as the reference renders it. Soft shadows have no ray-traced equivalent: they become hard, and
    `sphere` is compared with `--shadows hard`."""
    chosen = shadows or sc.settings["shadows"]
    if chosen == "soft":
        chosen = "hard"
    return sc.with_overrides(shadows=chosen), chosen


def render_to(scene_path, out, size=None, spp=None, shadows=None, max_depth=None, convention=None, segments=None):
    """Renders the reference of one scene into `out`; returns the manifest entry."""
    sc = scene_mod.load(scene_path)
    overrides = {"max_depth": max_depth, "rotation_convention": convention, "spp": spp}
    if size is not None:
        overrides.update(width=size[0], height=size[1])
    sc = sc.with_overrides(**overrides)
    soft_in_scene = sc.settings["shadows"] == "soft"
    sc, chosen = reference_settings(sc, shadows)
    segments = segments or reference.DEFAULT_SEGMENTS
    t0 = time.perf_counter()
    channels, timing, mesh_error = reference.render(sc, segments)
    wall = time.perf_counter() - t0
    exr.write(out, channels, {"name": "sphere-reference"})
    s = sc.settings
    return {
        "scene": str(scene_path.resolve().relative_to(REPO))
        if scene_path.resolve().is_relative_to(REPO)
        else str(scene_path),
        "scene_sha256": sha256(scene_path),
        "width": int(s["width"]),
        "height": int(s["height"]),
        "spp": int(s["spp"]),
        "shadows": chosen,
        "soft_shadows_replaced": soft_in_scene and shadows is None,
        "max_depth": int(s["max_depth"]),
        "rotation_convention": s["rotation_convention"],
        "segments": segments,
        "mandelbulb_spacing": reference.DEFAULT_MANDELBULB_SPACING,
        "mesh_error": {str(k): v for k, v in mesh_error.items()},
        "seconds": round(wall, 3),
        "seconds_build": round(timing["build_s"], 3),
        "seconds_trace": round(timing["trace_s"], 3),
    }


def regenerate(names=None, size=SIZE, spp=SPP, log=print) -> dict:
    """Renders the references of `names` (default: every scene) and rewrites the manifest."""
    REFERENCES.mkdir(exist_ok=True)
    manifest = load_manifest()
    manifest["shading_sha256"] = sha256(REPO / "docs" / "shading.md")
    manifest["versions"] = {p: metadata.version(p) for p in ("mitsuba", "drjit", "manifold3d", "numpy")}
    manifest["machine"] = f"{platform.machine()}, {platform.python_implementation()} {platform.python_version()}"
    for name in names or scene_names():
        entry = render_to(SCENES / f"{name}.json", REFERENCES / f"{name}.exr", size=size, spp=spp)
        manifest["scenes"][name] = entry
        log(
            f"{name}: {entry['width']}x{entry['height']} spp {entry['spp']}, shadows {entry['shadows']}, {entry['seconds']:.1f} s"
        )
    MANIFEST.write_text(json.dumps(manifest, indent=2, sort_keys=True) + "\n")
    return manifest
