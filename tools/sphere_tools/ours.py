"""Running `sphere`: in this process through its Python API (`import sphere`, docs/python.md), or as a binary
(SPHERE_BIN, or an older commit's build, which the metrics over commits need)."""

import json
import os
import re
import subprocess
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def binary() -> Path:
    """SPHERE_BIN, or target/release/sphere of this repository (built with `cargo build --release`)."""
    return Path(os.environ.get("SPHERE_BIN", REPO / "target" / "release" / "sphere"))


def build() -> None:
    """`cargo build --release --bin sphere` (a no-op when up to date), unless SPHERE_BIN is set."""
    if "SPHERE_BIN" not in os.environ:
        subprocess.run(["cargo", "build", "--release", "--quiet", "--bin", "sphere"], cwd=REPO, check=True)


def render(
    scene, out, size=None, spp=None, shadows=None, engine="baseline", precision="f64", extra=(), program=None
) -> float:
    """Renders `scene` to `out` with the binary; returns the wall time of the process in seconds."""
    cmd = [str(program or binary()), "render", str(scene), "-o", str(out), "--engine", engine]
    if precision != "f64":  # the default of every build, and older ones lack the flag
        cmd += ["--precision", precision]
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


def engines(program=None) -> list[str]:
    """Engine names, the default first: `sphere engines --json` of the binary (so that SPHERE_BIN may be an older
    build). Binaries from before that command existed list their engines only at the end of `render --help`."""
    program = str(program or binary())
    proc = subprocess.run([program, "engines", "--json"], capture_output=True, text=True, check=False)
    if proc.returncode == 0:
        return [e["name"] for e in json.loads(proc.stdout)]
    text = subprocess.run([program, "render", "--help"], capture_output=True, text=True, check=True).stdout
    section = text.split("Engines:", 1)[1] if "Engines:" in text else ""
    return [m.group(1) for m in re.finditer(r"^\s{2}(\S+)\s", section, re.MULTILINE)] or ["baseline"]


def info(scene, program=None) -> dict:
    """`sphere info --json SCENE`: objects by kind, lights, camera, bounds and the scene's settings."""
    cmd = [str(program or binary()), "info", "--json", str(scene)]
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if proc.returncode != 0:
        raise RuntimeError(f"sphere info --json {scene} failed ({proc.returncode}): {proc.stderr.strip()}")
    return json.loads(proc.stdout)


PRECISIONS = ["f64", "f32"]

# The EXR channel names of `sphere render` (src/output.rs), in the order of the film's channels (`sphere.CHANNELS`).
EXR_CHANNELS = ("R", "G", "B", "depth", "normal.X", "normal.Y", "normal.Z", "object_id", "steps", "stalls")


@dataclass
class Rendered:
    """One render as the tools use it: the film by EXR channel name (float32, H x W, as `exr.read` gives them),
    the render's statistics (what `render --stats-json` writes: wall_time, steps, stalls, ...) and the wall time
    of the whole call in seconds (the process for a binary, the call for the module)."""

    channels: dict
    stats: dict
    seconds: float


# Render options beyond the scene's settings: the `sphere render` flag and the Python API's keyword of each.
OPTIONS = {
    "threads": ("--threads", "threads"),
    "culling": ("--culling", "culling"),
    "stepping": ("--stepping", "stepping"),
    "epsilon": ("--epsilon", "epsilon"),
    "max_steps": ("--max-steps", "max_steps"),
}


class Module:
    """The renderer in this process: the `sphere` module that `./tools/test` (maturin) built from this checkout."""

    def __init__(self, module):
        self.module = module
        # "g<12 hex digits>" with ".dirty" when built from uncommitted changes, or "unknown" (build.rs).
        self.revision = module.__version__.rpartition("+")[2]

    def spec(self) -> tuple:
        """What another process needs to make the same renderer (`from_spec`)."""
        return ("module", self.revision)

    def check_built_from(self, commit: str) -> None:
        """Raises unless the module was built from `commit` (a full hash): rows labelled with a commit must come
        from its code."""
        built = self.revision.removeprefix("g").removesuffix(".dirty")
        if built == "unknown" or not commit.startswith(built):
            raise RuntimeError(
                f"the installed sphere module was built from {self.revision}, but this checkout is at "
                f"{commit[:12]}: rebuild it (VIRTUAL_ENV=tools/.venv tools/.venv/bin/maturin develop --release "
                "--manifest-path tools/python/Cargo.toml) or set SPHERE_BIN to a binary built from this checkout"
            )

    def __repr__(self) -> str:
        return f"the sphere module {self.module.__version__}"

    def engines(self) -> list[str]:
        return [e["name"] for e in self.module.engines()]

    def isa(self) -> str:
        """The SIMD path the renderer takes on this machine."""
        return self.module.isa()

    def info(self, scene) -> dict:
        return self.module.Scene.load(scene).info()

    def render(self, scene, *, size=None, spp=None, shadows=None, engine="simd", precision="f64", **options):
        unknown = set(options) - set(OPTIONS)
        if unknown:
            raise TypeError(f"unknown render options: {', '.join(sorted(unknown))}")
        kw = {OPTIONS[k][1]: v for k, v in options.items() if v is not None}
        if size is not None:
            kw["width"], kw["height"] = size
        if spp is not None:
            kw["spp"] = spp
        if shadows is not None:
            kw["shadows"] = shadows
        t0 = time.perf_counter()
        r = self.module.render(self.module.Scene.load(scene), engine=engine, precision=precision, **kw)
        seconds = time.perf_counter() - t0
        channels = {name: r.film[..., i] for i, name in enumerate(EXR_CHANNELS)}
        return Rendered(channels, r.stats, seconds)


class Binary:
    """A `sphere` binary run as a subprocess, writing an EXR that is read back. An older build may lack flags of
    today's CLI (`--stats-json` came with 8971719): `flags` says which `render` takes, and a render option the
    binary lacks raises `Unsupported`."""

    def __init__(self, path):
        self.path = Path(path)
        self._flags = None

    def __repr__(self) -> str:
        return str(self.path)

    def spec(self) -> tuple:
        """What another process needs to make the same renderer (`from_spec`): the path and the file's hash, so
        that a worker without that file can be sent it (cluster.run's `ship`) and a rebuilt binary at the same
        path is a different renderer."""
        return ("binary", str(self.path), file_sha256(self.path))

    @property
    def flags(self) -> set[str]:
        """The long flags of `sphere render --help`."""
        if self._flags is None:
            cmd = [str(self.path), "render", "--help"]
            text = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
            self._flags = set(re.findall(r"(--[a-z][a-z0-9-]*)", text))
        return self._flags

    def engines(self) -> list[str]:
        return engines(self.path)

    def isa(self) -> str:
        """The SIMD path the binary takes on this machine (`sphere info --cpu`; "unknown" for builds without it)."""
        proc = subprocess.run([str(self.path), "info", "--cpu"], capture_output=True, text=True, check=False)
        found = re.search(r"^simd path: (\S+)", proc.stdout, re.MULTILINE) if proc.returncode == 0 else None
        return found.group(1) if found else "unknown"

    def info(self, scene) -> dict:
        return info(scene, self.path)

    def render(self, scene, *, size=None, spp=None, shadows=None, engine="simd", precision="f64", **options):
        from sphere_tools import exr

        extra = []
        for key, value in options.items():
            if key not in OPTIONS:
                raise TypeError(f"unknown render option: {key}")
            if value is not None:
                if OPTIONS[key][0] not in self.flags:
                    raise Unsupported(f"{self.path} has no {OPTIONS[key][0]}")
                extra += [OPTIONS[key][0], repr(value) if isinstance(value, float) else str(value)]
        if precision != "f64" and "--precision" not in self.flags:
            raise Unsupported(f"{self.path} has no --precision (f64 only)")
        with tempfile.TemporaryDirectory() as tmp:
            out = Path(tmp) / "render.exr"
            stats = Path(tmp) / "stats.json"
            if "--stats-json" in self.flags:
                extra += ["--stats-json", str(stats)]
            seconds = render(scene, out, size, spp, shadows, engine, precision, extra, program=self.path)
            return Rendered(exr.read(out), json.loads(stats.read_text()) if stats.exists() else {}, seconds)


class Unsupported(RuntimeError):
    """A render option that this (older) binary does not have."""


def from_spec(spec: tuple):
    """The renderer `spec()` described, made in this process (a Dask worker's, say): the module must be the
    same build, the binary the same file (at its path, or as shipped to this machine: `Shipment`)."""
    if spec[0] == "binary":
        path, sha = Path(spec[1]), spec[2] if len(spec) > 2 else None
        if path.exists() and (sha is None or file_sha256(path) == sha):
            return Binary(path)
        if sha is not None and shipped_path(sha).exists():
            return Binary(shipped_path(sha))
        import platform

        raise RuntimeError(
            f"no sphere binary {path} (sha256 {str(sha)[:12]}) on {platform.node()}, and none shipped here: "
            "run the tasks through cluster.run(..., ship=PATH)"
        )
    import sphere

    module = Module(sphere)
    if module.revision != spec[1]:
        raise RuntimeError(f"this machine's sphere module is {module.revision}, the run's is {spec[1]}")
    return module


_SHA256: dict = {}


def file_sha256(path) -> str:
    """The SHA-256 of the file at `path`, remembered per (path, size, mtime) in this process."""
    import hashlib

    st = Path(path).stat()
    key = (str(path), st.st_size, st.st_mtime_ns)
    if key not in _SHA256:
        _SHA256[key] = hashlib.sha256(Path(path).read_bytes()).hexdigest()
    return _SHA256[key]


def shipped_path(sha: str) -> Path:
    """Where a binary shipped to this machine is kept: SPHERE_TOOLS_CACHE (default ~/.cache/sphere-tools)
    /bin/SHA/sphere, shared by the worker processes of one machine."""
    cache = Path(os.environ.get("SPHERE_TOOLS_CACHE") or Path.home() / ".cache" / "sphere-tools")
    return cache / "bin" / sha / "sphere"


class Shipment:
    """A renderer binary sent to a worker with its tasks (cluster.run's `ship`): `install` writes it where
    `from_spec` finds it, unless the worker has the same file at its own path already."""

    def __init__(self, path):
        self.path = str(path)
        self.sha = file_sha256(path)
        self.data = Path(path).read_bytes()

    def install(self) -> None:
        own = Path(self.path)
        if own.exists() and file_sha256(own) == self.sha:
            return
        target = shipped_path(self.sha)
        if target.exists():
            return
        target.parent.mkdir(parents=True, exist_ok=True)
        tmp = target.with_name(f".sphere.{os.getpid()}.tmp")
        tmp.write_bytes(self.data)
        tmp.chmod(0o755)
        tmp.replace(target)


def backend():
    """The module when this checkout's is installed and SPHERE_BIN is not set, else the binary (built first when
    it is this repository's own target/release/sphere)."""
    if "SPHERE_BIN" not in os.environ:
        try:
            import sphere
        except ImportError:
            sphere = None
        if sphere is not None:
            return Module(sphere)
        build()
    return Binary(binary())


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


def machine(renderer=None) -> dict:
    """What a row's time was measured on: CPU model, logical cores, host name, and the SIMD path `renderer`
    takes there."""
    import platform

    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    found = {"cpu": cpu, "cores": os.cpu_count(), "host": platform.node()}
    if renderer is not None:
        found["isa"] = renderer.isa()
    return found


def git_commit_date(commit: str) -> str:
    """The committer date of `commit`, ISO 8601."""
    cmd = ["git", "show", "-s", "--format=%cI", commit]
    proc = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, check=False)
    return proc.stdout.strip() or "unknown"


def git_dirty() -> bool:
    """Uncommitted changes to tracked files, other than to the metrics history itself (reference/metrics.jsonl),
    which recording metrics changes."""
    cmd = ["git", "status", "--porcelain", "--untracked-files=no", "--", ".", ":(exclude)reference/metrics.jsonl"]
    proc = subprocess.run(cmd, cwd=REPO, capture_output=True, check=False)
    return bool(proc.stdout.strip())
