"""The committed reference images: reference/NAME.exr for every scenes/NAME.json, and reference/manifest.json
saying how each was made (size, samples, shadows, mesh resolution, the scene file's hash, the time it took)."""

import hashlib
import json
import platform
import time
from importlib import metadata
from pathlib import Path

from sphere_tools import exr, provenance, reference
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


def render_like(renderer, name: str, engine: str, precision: str, manifest: dict | None = None):
    """Our render of scene `name` at the settings its reference was made with (size, samples, shadows), with
    `renderer` (ours.Module or ours.Binary): what track, gate and measure compare with reference/NAME.exr."""
    entry = (manifest or load_manifest())["scenes"][name]
    return renderer.render(
        REPO / entry["scene"],
        size=(entry["width"], entry["height"]),
        spp=entry["spp"],
        shadows=entry["shadows"],
        engine=engine,
        precision=precision,
    )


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
    s = sc.settings
    entry = {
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
    exr.write(out, channels, header(entry, s))
    return entry


def header(entry: dict, settings: dict | None = None) -> dict:
    """The EXR header attributes of the reference `entry` describes: how it was made (provenance.of_reference),
    with the scene's own settings read from its file unless given."""
    made = provenance.of_reference(entry, settings if settings is not None else scene_settings(entry))
    return {"name": "sphere-reference", **provenance.attributes(made)}


def scene_settings(entry: dict) -> dict:
    """The settings of the scene file a manifest entry names (relative to the checkout unless absolute)."""
    path = Path(entry["scene"])
    return scene_mod.load(path if path.is_absolute() else REPO / path).settings


def reference_task(name: str, size, spp) -> tuple[dict, dict]:
    """One scene's reference, the unit of work of `regenerate`: (manifest entry, channels), written by the
    caller, so that a worker on another machine needs no access to this checkout's reference/ folder."""
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / f"{name}.exr"
        entry = render_to(SCENES / f"{name}.json", out, size=size, spp=spp)
        return entry, exr.read(out)


def regenerate(names=None, size=SIZE, spp=SPP, log=print, workers=None, scheduler=None) -> dict:
    """Renders the references of `names` (default: every scene), here or on a Dask cluster (one task per scene),
    writing each EXR and the manifest as each finishes (atomically). An interrupted run leaves a progress file
    (reference/.regenerate.json); a rerun with the same size, samples, shading text and library versions skips
    the scenes it lists, and a finished run removes it."""
    REFERENCES.mkdir(exist_ok=True)
    manifest = load_manifest()
    manifest["shading_sha256"] = sha256(REPO / "docs" / "shading.md")
    manifest["versions"] = {p: metadata.version(p) for p in ("mitsuba", "drjit", "manifold3d", "numpy")}
    manifest["machine"] = f"{platform.machine()}, {platform.python_implementation()} {platform.python_version()}"
    inputs = inputs_hash(manifest, size, spp)
    progress_file = REFERENCES / ".regenerate.json"
    progress = json.loads(progress_file.read_text()) if progress_file.exists() else {}
    done = set(progress.get("done", [])) if progress.get("inputs") == inputs else set()
    names = list(names or scene_names())
    todo = [n for n in names if n not in done]
    if done & set(names):
        log(f"resuming: {len(done & set(names))} references already made by the interrupted run")
    tasks = [(f"reference-{n}", reference_task, (n, size, spp)) for n in todo]
    if workers or scheduler:
        from sphere_tools import cluster

        finished = ((key.removeprefix("reference-"), out) for key, out in cluster.run(tasks, workers, scheduler, log))
    else:
        finished = ((n, reference_task(n, size, spp)) for n in todo)
    for name, (entry, channels) in finished:
        tmp = REFERENCES / f".{name}.exr.tmp"
        exr.write(tmp, channels, header(entry))
        tmp.replace(REFERENCES / f"{name}.exr")
        manifest["scenes"][name] = entry
        _write_json(MANIFEST, manifest)
        done.add(name)
        _write_json(progress_file, {"inputs": inputs, "done": sorted(done)})
        log(
            f"{name}: {entry['width']}x{entry['height']} spp {entry['spp']}, shadows {entry['shadows']}, "
            f"{entry['seconds']:.1f} s"
        )
    _write_json(MANIFEST, manifest)
    progress_file.unlink(missing_ok=True)
    return manifest


def inputs_hash(manifest: dict, size, spp) -> str:
    """What makes two regenerations the same work: size, samples, the shading text and the library versions."""
    text = json.dumps([list(size), spp, manifest["shading_sha256"], manifest["versions"]], sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


def _write_json(path, value) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(json.dumps(value, indent=2, sort_keys=True) + "\n")
    tmp.replace(path)
