"""The scene format (docs/scene-format.md), read independently of the Rust loader.

Only what the reference renderer needs: values, defaults and the two rotation conventions. Validation is the
Rust loader's job; scenes given to the reference are ones `sphere` accepts.
"""

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sphere_tools.errors import UserError

DEFAULT_SETTINGS = {
    "width": 1000,
    "height": 500,
    "spp": 1,
    "max_depth": 3,
    "shadows": "hard",
    "soft_k": 16.0,
    "falloff": "linear",
    "ambient": 0.05,
    "specular": 0.5,
    "background": [0.0, 0.0, 0.0],
    "exposure": 1.0,
    "epsilon": 1e-4,
    "max_distance": 100.0,
    "max_steps": 1000,
    "rotation_convention": "course",
}

MANDELBULB_DEFAULTS = {"power": 8.0, "iterations": 12, "bailout": 2.0}


def vec(v) -> np.ndarray:
    """A vector written as [x, y, z] or {"x":, "y":, "z":}."""
    if isinstance(v, dict):
        v = [v["x"], v["y"], v["z"]]
    return np.array([float(c) for c in v], dtype=np.float64)


def rot_x(deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]], dtype=np.float64)


def rot_y(deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]], dtype=np.float64)


def rot_z(deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]], dtype=np.float64)


def world_to_local(rotation, convention: str) -> np.ndarray:
    """W of docs/scene-format.md, Rotations: local = W · (p − position)."""
    a, b, g = (float(x) for x in rotation)
    if convention == "course":
        return rot_z(g) @ rot_y(-b) @ rot_x(a)
    if convention == "sphere":
        return (rot_z(g) @ rot_y(b) @ rot_x(a)).T
    raise ValueError(f"unknown rotation convention {convention!r}")


def camera_to_world(rotation, convention: str) -> np.ndarray:
    """C of docs/scene-format.md: the camera's frame; the `sphere` convention ignores the camera rotation."""
    if convention == "sphere":
        return np.eye(3)
    return world_to_local(rotation, convention).T


@dataclass
class Object:
    index: int
    kind: str
    params: dict
    position: np.ndarray
    rotation: np.ndarray
    color: np.ndarray
    reflection: float
    shininess: float


@dataclass
class Scene:
    path: Path
    fov: float
    camera_position: np.ndarray
    camera_rotation: np.ndarray
    lights: list  # of (position, emission)
    objects: list
    settings: dict = field(default_factory=dict)

    def with_overrides(self, **overrides) -> "Scene":
        """A copy with render settings replaced (`None` values are ignored)."""
        settings = dict(self.settings)
        settings.update({k: v for k, v in overrides.items() if v is not None})
        return Scene(
            self.path,
            self.fov,
            self.camera_position,
            self.camera_rotation,
            self.lights,
            self.objects,
            settings,
        )


def parse_params(kind: str, params) -> dict:
    if kind == "sphere":
        return {"radius": float(params["radius"])}
    if kind == "plane":
        n = vec(params["normal"])
        return {"normal": n / np.linalg.norm(n), "displacement": float(params["displacement"])}
    if kind == "box":
        return {"extents": vec(params["extents"])}
    if kind == "torus":
        return {"r1": float(params["r1"]), "r2": float(params["r2"])}
    if kind == "cone":
        if isinstance(params, list):
            r_bottom, r_top, half_height = (float(x) for x in params)
        else:
            r_bottom, r_top, half_height = (float(params[k]) for k in ("r_bottom", "r_top", "half_height"))
        return {"r_bottom": r_bottom, "r_top": r_top, "half_height": half_height}
    if kind == "octahedron":
        return {"s": float(params["s"])}
    if kind == "boxframe":
        return {"extents": vec(params["extents"]), "thickness": float(params["thickness"])}
    if kind == "mandelbulb":
        p = dict(MANDELBULB_DEFAULTS)
        p.update(params or {})
        return {"power": float(p["power"]), "iterations": int(p["iterations"]), "bailout": float(p["bailout"])}
    raise ValueError(f"unknown kind {kind!r}")


def load(path) -> Scene:
    """The scene file at `path`. Malformed JSON or a missing field is a UserError naming the file (and the line
    and column, or the field); the Rust parser's stricter checks are `sphere info`'s."""
    path = Path(path)
    try:
        text = path.read_text()
    except UnicodeDecodeError:
        raise UserError(f"{path}: not UTF-8 text (a scene is JSON)") from None
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as e:
        raise UserError(f"{path}:{e.lineno}:{e.colno}: malformed JSON: {e.msg}") from None
    try:
        return _from_doc(doc, path)
    except KeyError as e:
        raise UserError(f"{path}: missing field {e.args[0]!r}") from None
    except (TypeError, ValueError, IndexError, AttributeError) as e:
        raise UserError(f"{path}: not a scene of the format docs/scene-format.md describes ({e})") from None


def _from_doc(doc, path: Path) -> Scene:
    cam = doc["camera"]
    lights_doc = doc["pointlights"] if "pointlights" in doc else [doc["pointlight"]]
    lights = [(vec(light["position"]), vec(light["emission"])) for light in lights_doc]
    objects = []
    for i, o in enumerate(doc["objects"]):
        objects.append(
            Object(
                index=i,
                kind=o["kind"],
                params=parse_params(o["kind"], o.get("params")),
                position=vec(o["position"]),
                rotation=vec(o.get("rotation", [0, 0, 0])),
                color=vec(o.get("color", [0.8, 0.8, 0.8])),
                reflection=float(o.get("reflection", 0.0)),
                shininess=float(o.get("shininess", 15.0)),
            )
        )
    settings = dict(DEFAULT_SETTINGS)
    settings.update(doc.get("render", {}))
    settings["background"] = vec(settings["background"]).tolist()
    return Scene(
        path=path,
        fov=float(cam["fov"]),
        camera_position=vec(cam["position"]),
        camera_rotation=vec(cam.get("rotation", [0, 0, 0])),
        lights=lights,
        objects=objects,
        settings=settings,
    )
