"""Running the `sphere` binary of this repository."""

import json
import os
import re
import subprocess
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def binary() -> Path:
    """SPHERE_BIN, or target/release/sphere of this repository (built with `cargo build --release`)."""
    return Path(os.environ.get("SPHERE_BIN", REPO / "target" / "release" / "sphere"))


def build() -> None:
    """`cargo build --release --bin sphere` (a no-op when up to date), unless SPHERE_BIN is set."""
    if "SPHERE_BIN" not in os.environ:
        subprocess.run(["cargo", "build", "--release", "--quiet", "--bin", "sphere"], cwd=REPO, check=True)


def render(scene, out, size=None, spp=None, shadows=None, engine="baseline", precision="f64", extra=()) -> float:
    """Renders `scene` to `out`; returns the wall time of the process in seconds."""
    cmd = [str(binary()), "render", str(scene), "-o", str(out), "--engine", engine, "--precision", precision]
    if size is not None:
        cmd += ["--size", f"{size[0]}x{size[1]}"]
    if spp is not None:
        cmd += ["--spp", str(spp)]
    if shadows is not None:
        cmd += ["--shadows", shadows]
    cmd += [str(x) for x in extra]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    elapsed = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({proc.returncode}): {proc.stderr.strip()}")
    return elapsed


def engines() -> list[str]:
    """Engine names, the default first: `sphere engines --json` of the binary (so that SPHERE_BIN may be an older
    build). Binaries from before that command existed list their engines only at the end of `render --help`."""
    proc = subprocess.run([str(binary()), "engines", "--json"], capture_output=True, text=True, check=False)
    if proc.returncode == 0:
        return [e["name"] for e in json.loads(proc.stdout)]
    text = subprocess.run([str(binary()), "render", "--help"], capture_output=True, text=True, check=True).stdout
    section = text.split("Engines:", 1)[1] if "Engines:" in text else ""
    return [m.group(1) for m in re.finditer(r"^\s{2}(\S+)\s", section, re.MULTILINE)] or ["baseline"]


def info(scene) -> dict:
    """`sphere info --json SCENE`: objects by kind, lights, camera, bounds and the scene's settings."""
    proc = subprocess.run([str(binary()), "info", "--json", str(scene)], capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise RuntimeError(f"sphere info --json {scene} failed ({proc.returncode}): {proc.stderr.strip()}")
    return json.loads(proc.stdout)


PRECISIONS = ["f64", "f32"]


def sdf(scene, index: int, points, convention=None):
    """Our SDF of object `index` of `scene` at points (n, 3): in the process through the Python API (`import
    sphere`, docs/python.md) unless SPHERE_BIN names a binary, else through `sphere sdf --format f64`."""
    import numpy as np

    if "SPHERE_BIN" not in os.environ:
        try:
            import sphere
        except ImportError:
            sphere = None
        if sphere is not None:
            return sphere.sdf(sphere.Scene.load(scene), index, points, rotation_convention=convention)

    cmd = [str(binary()), "sdf", str(scene), "--object", str(index), "--format", "f64"]
    if convention:
        cmd += ["--rotation-convention", convention]
    raw = np.ascontiguousarray(points, dtype="<f8").tobytes()
    proc = subprocess.run(cmd, input=raw, capture_output=True, check=False)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed: {proc.stderr.decode().strip()}")
    return np.frombuffer(proc.stdout, dtype="<f8")


def git_sha(short=False) -> str:
    cmd = ["git", "rev-parse", "--short" if short else "HEAD"]
    if short:
        cmd.append("HEAD")
    proc = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, check=False)
    return proc.stdout.strip() or "unknown"


def git_dirty() -> bool:
    cmd = ["git", "status", "--porcelain", "--untracked-files=no"]
    proc = subprocess.run(cmd, cwd=REPO, capture_output=True, check=False)
    return bool(proc.stdout.strip())
