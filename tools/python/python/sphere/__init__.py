"""sphere: a fast, accurate sphere tracer for signed-distance scenes.

The Python API of the renderer, in the process: images and counters as
numpy arrays, no files and no parsing of command-line output.

    import sphere
    scene = sphere.Scene.load("scenes/showcase.json")
    r = sphere.render(scene, width=320, height=180, precision="f32")
    r.rgb            # (180, 320, 3) float32, linear radiance
    r.stats["steps"]
    r.save("out.png")

See docs/python.md for a notebook-style tour.
"""

from __future__ import annotations

import json
import os
from typing import Any

import numpy as np

from . import _native
from ._native import SceneError

__all__ = [
    "CHANNELS",
    "Render",
    "Scene",
    "SceneError",
    "__version__",
    "engines",
    "isa",
    "render",
    "sdf",
]

__version__: str = _native.__version__
#: The ten float channels of a pixel of the film, in memory order.
CHANNELS: tuple[str, ...] = tuple(_native.CHANNELS)


class Scene:
    """A loaded, validated scene: camera, lights, objects, render settings.

    Build one with :meth:`load`, :meth:`from_json` or :meth:`from_dict`;
    a malformed scene raises :class:`SceneError` whose message names the
    file (or source) and the JSON path, as the command line says it.
    """

    __slots__ = ("_native",)

    def __init__(self, native: _native.Scene) -> None:
        if not isinstance(native, _native.Scene):
            raise TypeError("use Scene.load, Scene.from_json or Scene.from_dict")
        self._native = native

    @staticmethod
    def load(path: str | os.PathLike[str]) -> Scene:
        """Reads a scene file (JSON, docs/scene-format.md)."""
        if not isinstance(path, (str, os.PathLike)):
            raise TypeError(f"path: expected a str or os.PathLike, got {type(path).__name__}")
        return Scene(_native.Scene.load(os.fspath(path)))

    @staticmethod
    def from_json(text: str, source: str = "<string>") -> Scene:
        """Parses scene JSON; ``source`` names it in error messages."""
        if not isinstance(text, str):
            raise TypeError(f"text: expected a str, got {type(text).__name__}")
        return Scene(_native.Scene.from_json(text, source))

    @staticmethod
    def from_dict(d: dict[str, Any], source: str = "<dict>") -> Scene:
        """A scene from the dict that the JSON format would parse to."""
        if not isinstance(d, dict):
            raise TypeError(f"d: expected a dict, got {type(d).__name__}")
        try:
            text = json.dumps(d, allow_nan=False)
        except (TypeError, ValueError) as e:
            raise SceneError(f"{source}: not expressible as JSON: {e}") from None
        return Scene(_native.Scene.from_json(text, source))

    def info(self) -> dict[str, Any]:
        """What ``sphere info --json`` says: objects by kind, lights, camera,
        bounds, plane culling and the settings."""
        return json.loads(self._native.info_json())

    @property
    def settings(self) -> dict[str, Any]:
        """The scene's own render settings (defaults filled in)."""
        return json.loads(self._native.settings_json())

    @property
    def source(self) -> str:
        """The file or source name the scene was read from."""
        return self._native.source

    def __len__(self) -> int:
        return len(self._native)

    def __repr__(self) -> str:
        return f"<sphere.Scene {self.source!r}: {len(self)} objects>"


class Render:
    """A finished render: the film and its views, statistics and settings.

    Every per-pixel array is a view of :attr:`film` (no copy) except
    :attr:`object_id`, which is converted to int32.
    """

    __slots__ = ("film", "made", "settings", "stats")

    def __init__(
        self,
        film: np.ndarray,
        stats: dict[str, Any],
        settings: dict[str, Any],
        made: list[tuple[str, str]] | None = None,
    ) -> None:
        #: (H, W, 10) float32: the channels of :data:`CHANNELS`.
        self.film = film
        #: Wall time (s), threads, rays by kind, steps, lane slots and
        #: occupancy, SDF evaluations, rays and pixels at the step limit,
        #: stalls (and flops in a counting build).
        self.stats = stats
        #: The settings the render used (the scene's, with the overrides).
        self.settings = settings
        #: How it was made, as the header of a saved image records it
        #: (``sphere:KEY`` attributes: renderer, revision, scene and its
        #: SHA-256, engine, precision, culling, every setting).
        self.made = list(made or [])

    @property
    def width(self) -> int:
        return self.film.shape[1]

    @property
    def height(self) -> int:
        return self.film.shape[0]

    @property
    def rgb(self) -> np.ndarray:
        """(H, W, 3) float32 linear radiance, the mean over the samples."""
        return self.film[..., 0:3]

    @property
    def depth(self) -> np.ndarray:
        """(H, W) float32 distance along the centre ray to its hit; inf on a miss."""
        return self.film[..., 3]

    @property
    def normal(self) -> np.ndarray:
        """(H, W, 3) float32 unit normal at the centre ray's hit (zero on a miss)."""
        return self.film[..., 4:7]

    @property
    def object_id(self) -> np.ndarray:
        """(H, W) int32 index of the object the centre ray hit; -1 on a miss."""
        return self.film[..., 7].astype(np.int32)

    @property
    def steps(self) -> np.ndarray:
        """(H, W) float32 march steps of every ray of the pixel (integers)."""
        return self.film[..., 8]

    @property
    def stalls(self) -> np.ndarray:
        """(H, W) float32 steps that did not move their ray (docs/precision.md)."""
        return self.film[..., 9]

    def to_srgb8(self, exposure: float | None = None) -> np.ndarray:
        """(H, W, 3) uint8: the documented tone map of PNG and PPM output,
        at the settings' exposure unless one is given."""
        e = self.settings["exposure"] if exposure is None else exposure
        return _native.to_srgb8(self.film, float(e))

    def save(self, path: str | os.PathLike[str]) -> None:
        """Writes the image as ``sphere render -o`` does (.png, .exr with
        every layer, .ppm), atomically."""
        _native.save(self.film, os.fspath(path), float(self.settings["exposure"]), self.made)

    def __repr__(self) -> str:
        return f"<sphere.Render {self.width}x{self.height}, {self.stats['wall_time']:.3f} s>"


def _check(name: str, value: Any, kind: type | tuple[type, ...], what: str) -> None:
    if value is not None and (not isinstance(value, kind) or isinstance(value, bool) and kind is int):
        raise TypeError(f"{name}: expected {what}, got {type(value).__name__}")


def render(
    scene: Scene,
    *,
    width: int | None = None,
    height: int | None = None,
    spp: int | None = None,
    engine: str = "simd",
    precision: str = "f64",
    threads: int | None = None,
    culling: str | None = None,
    stepping: str | None = None,
    relaxation: float | None = None,
    epsilon_floor: bool | None = None,
    specialize: bool = True,
    **settings: Any,
) -> Render:
    """Renders ``scene`` and returns a :class:`Render`.

    Arguments override the scene's settings for this render only:
    ``width``, ``height``, ``spp`` (samples per axis) and any key of the
    scene format's ``render`` block as a keyword (``epsilon``,
    ``max_steps``, ``shadows``, ``soft_k``, ``max_depth``, ``falloff``,
    ``ambient``, ``specular``, ``background``, ``exposure``,
    ``max_distance``, ``rotation_convention``), checked as in a scene file.
    ``engine`` is one of :func:`engines`, ``precision`` "f64" or "f32",
    ``culling`` "off", "exact" or "bounded" (simd engine), ``stepping`` a
    preset ("naive", "plain", "floor", "min-step", "relaxed") with
    ``relaxation`` and ``epsilon_floor`` to adjust it; ``threads`` defaults
    to one per core.

    The GIL is released while the renderer works (renders in two Python
    threads run at once), and Ctrl-C stops a render between bands with
    ``KeyboardInterrupt``. Bad arguments raise TypeError or ValueError
    naming the argument.
    """
    if not isinstance(scene, Scene):
        raise TypeError(f"scene: expected a sphere.Scene, got {type(scene).__name__}")
    for name, value in (("width", width), ("height", height), ("spp", spp), ("threads", threads)):
        _check(name, value, int, "an int")
    for name, value in (("engine", engine), ("precision", precision), ("culling", culling), ("stepping", stepping)):
        _check(name, value, str, "a str")
    _check("relaxation", relaxation, (int, float), "a float")
    _check("epsilon_floor", epsilon_floor, bool, "a bool")
    _check("specialize", specialize, bool, "a bool")
    if threads is not None and threads < 1:
        raise ValueError(f"threads: must be at least 1, got {threads}")
    overrides = dict(settings)
    for name, value in (("width", width), ("height", height), ("spp", spp)):
        if value is not None:
            overrides[name] = value
    request = {
        "engine": engine,
        "precision": precision,
        "threads": threads,
        "culling": culling,
        "specialize": specialize,
        "stepping": stepping,
        "relaxation": None if relaxation is None else float(relaxation),
        "epsilon_floor": epsilon_floor,
        "settings": overrides,
    }
    try:
        text = json.dumps(request, allow_nan=False)
    except (TypeError, ValueError) as e:
        raise ValueError(f"settings: not expressible as JSON: {e}") from None
    film, stats, used, made = _native.render(scene._native, text)
    return Render(film, json.loads(stats), json.loads(used), made)


def sdf(scene: Scene, object_index: int, points: Any, *, rotation_convention: str | None = None) -> np.ndarray:
    """The signed distance of object ``object_index`` at ``points``
    ((N, 3) float64, converted if need be): (N,) float64."""
    if not isinstance(scene, Scene):
        raise TypeError(f"scene: expected a sphere.Scene, got {type(scene).__name__}")
    _check("object_index", object_index, int, "an int")
    if object_index < 0:
        raise ValueError(f"object_index: must be >= 0, got {object_index}")
    p = np.ascontiguousarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"points: expected shape (N, 3), got {p.shape}")
    return _native.sdf(scene._native, object_index, p, rotation_convention)


def engines() -> list[dict[str, Any]]:
    """The engines: name, summary, whether it takes ``culling``; the
    default first."""
    return json.loads(_native.engines_json())


def isa() -> str:
    """The instruction set the simd engine uses on this machine."""
    return _native.isa()
