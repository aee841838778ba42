#!/usr/bin/env python3
"""Generate scenes/bench96.json: a 96-object benchmark scene in the spirit of
the SPHERE paper's (16 each of sphere, plane, box, torus, cone, octahedron).

Roughly a quarter of the objects are in view: 5 bounded objects of each kind
stand on or above a floor in front of the camera, together with the floor and
a far back wall. The other 11 of each kind are placed where camera rays never
see them directly: behind the camera, off to the sides, beyond the maximum
march distance (100) or under the floor. The 14 hidden planes lie behind the
camera, under the floor or farther than 100 from it, each with the camera and
the light on its positive side, so none of them covers the image.

Standard library only; the seed is fixed, so the output is reproducible:

    python3 tools/gen_bench96.py          # writes scenes/bench96.json
"""

import json
import math
import random
from pathlib import Path

SEED = 96
OUT = Path(__file__).resolve().parent.parent / "scenes" / "bench96.json"

FOV = 30.0  # vertical, degrees
ASPECT = 2.0  # 1000 x 500
MAX_DISTANCE = 100.0  # the renderer's default max_distance
FLOOR_Y = -3.0
LIGHT = (0.0, 100.0, 0.0)

TAN_V = math.tan(math.radians(FOV / 2))
TAN_H = TAN_V * ASPECT

rng = random.Random(SEED)


def r3(x):
    x = round(x, 3)
    return int(x) if x == int(x) else x


def vec(x, y, z):
    return {"x": r3(x), "y": r3(y), "z": r3(z)}


def uniform(a, b):
    return rng.uniform(a, b)


def colour():
    # Saturated but not garish: each channel in 0.1..0.9, one channel pushed up.
    c = [uniform(0.1, 0.6) for _ in range(3)]
    c[rng.randrange(3)] = uniform(0.6, 0.9)
    return vec(*c)


def material(obj, mirror_chance=0.2):
    obj["reflection"] = r3(uniform(0.3, 0.8)) if rng.random() < mirror_chance else 0
    obj["shininess"] = rng.choice([10, 15, 20, 30, 50, 80])
    obj["color"] = colour()
    return obj


# Shapes: random parameters and a bounding radius about the local origin.
def shape(kind):
    if kind == "sphere":
        r = uniform(0.6, 1.5)
        return {"radius": r3(r)}, r
    if kind == "box":
        e = [uniform(0.35, 1.1) for _ in range(3)]
        return {"extents": vec(*e)}, math.sqrt(sum(x * x for x in e))
    if kind == "torus":
        r1 = uniform(0.6, 1.2)
        r2 = uniform(0.15, min(0.45, 0.5 * r1))
        return {"r1": r3(r1), "r2": r3(r2)}, r1 + r2
    if kind == "cone":
        rb = uniform(0.4, 1.1)
        rt = uniform(0.0, 0.6 * rb)
        hh = uniform(0.5, 1.3)
        return [r3(rb), r3(rt), r3(hh)], math.hypot(rb, hh)
    if kind == "octahedron":
        s = uniform(0.6, 1.4)
        return {"s": r3(s)}, s
    raise ValueError(kind)


def rotation():
    return vec(uniform(-90, 90), uniform(-180, 180), uniform(-90, 90))


def in_view(p, radius):
    """Whether a ball is wholly inside the view frustum, in front of the
    camera, nearer than the maximum distance and above the floor."""
    x, y, z = p
    if z - radius < 1.0 or math.dist(p, (0, 0, 0)) + radius > MAX_DISTANCE:
        return False
    if y - radius < FLOOR_Y - 1e-9:
        return False
    # Distance of the centre to each side plane of the frustum, inwards.
    for a in (1.0, -1.0):
        if (a * x + TAN_H * z) / math.hypot(1.0, TAN_H) < radius:
            return False
        if (a * y + TAN_V * z) / math.hypot(1.0, TAN_V) < radius:
            return False
    return True


def never_seen(p, radius):
    """Whether no camera ray can reach the ball directly: outside the
    frustum, behind the camera, beyond the maximum distance, or under the
    floor (which every downward ray hits first)."""
    x, y, z = p
    if math.dist(p, (0, 0, 0)) - radius > MAX_DISTANCE:
        return True
    if y + radius < FLOOR_Y:
        return True
    if z + radius < 0:
        return True
    # Beyond the left or right side plane of the frustum (with a margin).
    for a in (1.0, -1.0):
        if -(a * x + TAN_H * z) / math.hypot(1.0, TAN_H) > radius + 0.5:
            return True
    return False


placed = []  # (position, radius) of bounded objects, to avoid overlaps


def free(p, radius, gap=0.3):
    return all(math.dist(p, q) > radius + r + gap for q, r in placed)


def visible_position(radius):
    for _ in range(10000):
        z = uniform(9.0, 40.0)
        half_w = TAN_H * z * 0.9
        x = uniform(-half_w, half_w)
        y = FLOOR_Y + radius + (uniform(0.0, 1.5) if rng.random() < 0.4 else 0.0)
        p = (x, y, z)
        if in_view(p, radius) and free(p, radius):
            return p
    raise RuntimeError("no room for a visible object")


def hidden_position(radius, where):
    for _ in range(10000):
        if where == "behind":
            p = (uniform(-25, 25), uniform(FLOOR_Y + radius, 12), uniform(-40, -3))
        elif where == "side":
            z = uniform(0, 60)
            side = rng.choice((-1, 1))
            x = side * (TAN_H * z + uniform(8, 30))
            p = (x, uniform(FLOOR_Y + radius, 8), z)
        elif where == "far":
            p = (uniform(-60, 60), uniform(FLOOR_Y + radius, 30), uniform(110, 180))
        elif where == "below":
            p = (uniform(-30, 30), uniform(-30, FLOOR_Y - radius - 0.5), uniform(5, 80))
        else:
            raise ValueError(where)
        if never_seen(p, radius) and free(p, radius):
            return p
    raise RuntimeError(f"no room for a hidden object ({where})")


def make_bounded(kind, visible, where=None):
    params, radius = shape(kind)
    p = visible_position(radius) if visible else hidden_position(radius, where)
    placed.append((p, radius))
    obj = {"kind": kind, "position": vec(*p), "rotation": rotation()}
    return material(obj), params


def plane(normal, displacement, colour_=None):
    """The plane n·p = displacement with n = normal normalised; a random
    colour unless one is given. Planes are never reflective."""
    length = math.sqrt(sum(c * c for c in normal))
    n = tuple(c / length for c in normal)
    obj = {"kind": "plane", "position": vec(0, 0, 0), "rotation": vec(0, 0, 0)}
    material(obj, mirror_chance=0.0)
    if colour_ is not None:
        obj["color"] = vec(*colour_)
    obj["params"] = {"normal": vec(*n), "displacement": r3(displacement)}
    return obj


def ray_ends():
    """End points of camera rays over the image: at the floor or at the
    maximum distance. The region they sweep is what the camera sees."""
    ends = []
    for i in range(33):
        for j in range(17):
            d = ((2 * i / 32 - 1) * TAN_H, (1 - 2 * j / 16) * TAN_V, 1.0)
            length = math.sqrt(sum(c * c for c in d))
            d = tuple(c / length for c in d)
            t = MAX_DISTANCE
            if d[1] < 0:
                t = min(t, FLOOR_Y / d[1])
            ends.append(tuple(c * t for c in d))
    return ends


def plane_is_hidden(obj, ends):
    n = obj["params"]["normal"]
    n = (n["x"], n["y"], n["z"])
    d = obj["params"]["displacement"]
    return all(sum(a * b for a, b in zip(n, p)) - d > 0.5 for p in [(0.0, 0.0, 0.0), LIGHT] + ends)


def hidden_planes():
    """14 planes no camera ray reaches directly; each draw is retried until
    the camera, the light and everything the camera sees lie on its positive
    side."""
    ends = ray_ends()
    makers = (
        # Behind the camera, facing it (about z = d, tilted a little).
        [lambda: ((uniform(-0.3, 0.3), uniform(-0.3, 0.3), 1.0), uniform(-40, -4))] * 5
        # Under the floor.
        + [lambda: ((uniform(-0.1, 0.1), 1.0, uniform(-0.1, 0.1)), uniform(-40, -8))] * 3
        # Far ahead, beyond the maximum distance, facing the camera.
        + [lambda: ((uniform(-0.3, 0.3), uniform(-0.2, 0.2), -1.0), -uniform(110, 200))] * 3
        # Far to the left and right, facing inwards.
        + [lambda: ((1.0, 0.0, uniform(-0.2, 0.2)), -uniform(105, 130))]
        + [lambda: ((-1.0, 0.0, uniform(-0.2, 0.2)), -uniform(105, 130))]
        # A ceiling above the light.
        + [lambda: ((uniform(-0.1, 0.1), -1.0, uniform(-0.1, 0.1)), -uniform(120, 150))]
    )
    out = []
    for make in makers:
        for _ in range(1000):
            obj = plane(*make())
            if plane_is_hidden(obj, ends):
                out.append(obj)
                break
        else:
            raise RuntimeError("could not place a hidden plane")
    return out


def main():
    kinds = ["sphere", "box", "torus", "cone", "octahedron"]
    objects = [
        plane((0, 1, 0), FLOOR_Y, (0.75, 0.75, 0.72)),  # the floor
        plane((0.04, 0.0, -1.0), -70.0, (0.45, 0.5, 0.6)),  # a far back wall, nearer than max_distance
    ]
    objects += hidden_planes()
    hidden_places = ["behind", "side", "far", "below"] * 2 + ["behind", "side", "far"]
    for kind in kinds:
        for _ in range(5):
            obj, params = make_bounded(kind, visible=True)
            obj["params"] = params
            objects.append(obj)
        for where in hidden_places:
            obj, params = make_bounded(kind, visible=False, where=where)
            obj["params"] = params
            objects.append(obj)
    # Interleave kinds so that the file order carries no meaning.
    rng.shuffle(objects)
    counts = {}
    for o in objects:
        counts[o["kind"]] = counts.get(o["kind"], 0) + 1
    assert len(objects) == 96 and set(counts.values()) == {16}, counts

    scene = {
        "camera": {"fov": r3(FOV), "position": vec(0, 0, 0), "rotation": vec(0, 0, 0)},
        "pointlight": {"position": vec(*LIGHT), "emission": vec(90, 90, 90)},
        "objects": objects,
        "render": {"width": 1000, "height": 500},
    }
    OUT.parent.mkdir(parents=True, exist_ok=True)
    with open(OUT, "w") as f:
        json.dump(scene, f, indent=2)
        f.write("\n")
    print(f"wrote {OUT}: {len(objects)} objects ({', '.join(f'{k} {n}' for k, n in sorted(counts.items()))})")


if __name__ == "__main__":
    main()
