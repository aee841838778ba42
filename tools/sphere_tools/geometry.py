"""Triangle meshes of the shape kinds, built from manifold3d's own constructors (and, for the Mandelbulb, marching
cubes of a numpy distance estimator), independently of the Rust SDF code. Every mesh is in the shape's local
frame (docs/scene-format.md); `place` applies the object's position and rotation.

Each builder also returns the mesh's tessellation error bound: the largest distance between the mesh and the true
surface, from the geometry of the construction (chord sagitta of inscribed polygons), not from a measurement.
"""

import math

import manifold3d as mf
import numpy as np

from sphere_tools.scene import rot_x, world_to_local

# manifold3d's cylinder and revolve are built around +z; our kinds are around local +y. Rx(−90°) maps +z to +y
# and is a proper rotation (det +1), so triangle orientation (outward normals) is kept.
Z_TO_Y = rot_x(-90.0)


def sagitta(radius: float, segments: int) -> float:
    """Largest distance between a circle and its inscribed regular polygon of `segments` sides."""
    return radius * (1.0 - math.cos(math.pi / segments))


def _mesh(manifold: mf.Manifold, rotate: np.ndarray | None = None):
    m = manifold.to_mesh64()
    v = np.asarray(m.vert_properties, dtype=np.float64)[:, :3]
    f = np.asarray(m.tri_verts, dtype=np.int64)
    if rotate is not None:
        v = v @ rotate.T
    return v, f


def sphere(radius: float, segments: int):
    v, f = _mesh(mf.Manifold.sphere(radius, segments))
    # Every vertex lies on the sphere, so the mesh is inscribed: its deepest point is the foot of the centre on
    # the plane of some triangle. The bound is exact for this mesh.
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    n = np.cross(b - a, c - a)
    plane_dist = np.abs(np.einsum("ij,ij->i", n, a)) / np.linalg.norm(n, axis=1)
    return v, f, float(radius - plane_dist.min())


def box(extents):
    e = np.asarray(extents, dtype=np.float64)
    v, f = _mesh(mf.Manifold.cube((2 * e).tolist(), True))
    return v, f, 0.0


def torus(r1: float, r2: float, segments: int):
    circle = mf.CrossSection.circle(r2, segments).translate((r1, 0.0))
    v, f = _mesh(mf.Manifold.revolve(circle, segments), Z_TO_Y)
    # Tube polygon inscribed in the tube circle, plus the ring polygon inscribed at the outer radius.
    return v, f, sagitta(r2, segments) + sagitta(r1 + r2, segments)


def cone(r_bottom: float, r_top: float, half_height: float, segments: int):
    solid = mf.Manifold.cylinder(2 * half_height, r_bottom, r_top, segments, True)
    v, f = _mesh(solid, Z_TO_Y)
    return v, f, sagitta(max(r_bottom, r_top), segments)


def octahedron(s: float):
    pts = [[s, 0, 0], [-s, 0, 0], [0, s, 0], [0, -s, 0], [0, 0, s], [0, 0, -s]]
    v, f = _mesh(mf.Manifold.hull_points(np.array(pts, dtype=np.float64)))
    return v, f, 0.0


def boxframe(extents, thickness: float):
    e = np.asarray(extents, dtype=np.float64)
    frame = mf.Manifold.cube((2 * e).tolist(), True)
    for axis in range(3):
        # Remove a bar through the box along `axis`, leaving the edge bars of the other two axes.
        size = 2 * (e - thickness)
        size[axis] = 2 * e[axis] + 2.0
        frame = frame - mf.Manifold.cube(size.tolist(), True)
    v, f = _mesh(frame)
    return v, f, 0.0


def mandelbulb_de(p: np.ndarray, power: float, iterations: int, bailout: float) -> np.ndarray:
    """The distance estimator of docs/scene-format.md (`mandelbulb`), vectorised over points p of shape (n, 3)."""
    p = np.asarray(p, dtype=np.float64)
    zx, zy, zz = p[:, 0].copy(), p[:, 1].copy(), p[:, 2].copy()
    dr = np.ones(len(p))
    r = np.sqrt(zx * zx + zy * zy + zz * zz)
    active = r <= bailout
    with np.errstate(invalid="ignore", divide="ignore"):
        for _ in range(iterations):
            if not active.any():
                break
            c = zy / r
            c = np.where(np.isnan(c), -1.0, np.clip(c, -1.0, 1.0))
            theta = np.arccos(c) * power
            phi = np.arctan2(zz, zx) * power
            r_pow = r ** (power - 1.0)
            new_dr = power * r_pow * dr + 1.0
            zr = r_pow * r
            nx = zr * np.sin(theta) * np.cos(phi) + p[:, 0]
            ny = zr * np.cos(theta) + p[:, 1]
            nz = zr * np.sin(theta) * np.sin(phi) + p[:, 2]
            zx, zy, zz = np.where(active, nx, zx), np.where(active, ny, zy), np.where(active, nz, zz)
            dr = np.where(active, new_dr, dr)
            r = np.sqrt(zx * zx + zy * zy + zz * zz)
            active = active & (r <= bailout)
        r = np.maximum(r, 1e-30)
        estimate = 0.5 * np.log(r) * r / dr
    bound = 2.0 ** (1.0 / (power - 1.0))
    to_bound = np.linalg.norm(p, axis=1) - bound
    return np.where(to_bound > 1.0, to_bound, estimate)


def mandelbulb(power: float, iterations: int, bailout: float, spacing: float, level: float = 0.0):
    """Marching cubes (scikit-image) of the estimator on a grid of `spacing`, at `level`.

    manifold3d's `level_set` would be the natural constructor, but it calls a Python function once per grid
    point (about 5 µs each here): some 10⁷ calls at a useful resolution. The grid is evaluated with numpy instead.
    Returns vertices, faces, vertex normals (central differences of the estimator) and the grid spacing as the
    error scale (the extracted surface is only as fine as the grid).
    """
    from skimage.measure import marching_cubes

    bound = 2.0 ** (1.0 / (power - 1.0)) + 2 * spacing
    n = math.ceil(2 * bound / spacing) + 1
    axis = -bound + spacing * np.arange(n)
    gx, gy, gz = np.meshgrid(axis, axis, axis, indexing="ij")
    pts = np.stack([gx.ravel(), gy.ravel(), gz.ravel()], axis=1)
    field = np.empty(len(pts))
    for start in range(0, len(pts), 1 << 20):
        field[start : start + (1 << 20)] = mandelbulb_de(pts[start : start + (1 << 20)], power, iterations, bailout)
    field = field.reshape(n, n, n)
    verts, faces, _, _ = marching_cubes(field, level=level, spacing=(spacing,) * 3)
    verts = verts - bound
    # Outward triangles (positive enclosed volume), whatever convention marching_cubes follows.
    a, b, c = verts[faces[:, 0]], verts[faces[:, 1]], verts[faces[:, 2]]
    if np.einsum("ij,ij->i", a, np.cross(b, c)).sum() < 0:
        faces = faces[:, ::-1]
    # marching_cubes orients faces towards increasing values (outside); keep them outward.
    h = 1e-5
    grad = np.zeros_like(verts)
    for k in range(3):
        dp = np.zeros(3)
        dp[k] = h
        grad[:, k] = mandelbulb_de(verts + dp, power, iterations, bailout) - mandelbulb_de(
            verts - dp, power, iterations, bailout
        )
    norm = np.linalg.norm(grad, axis=1, keepdims=True)
    normals = np.where(norm > 0, grad / np.where(norm > 0, norm, 1.0), 0.0)
    return verts, faces.astype(np.int64), normals, spacing


def local_mesh(kind: str, params: dict, segments: int, mandelbulb_spacing: float = 0.01, level: float = 0.0):
    """(vertices, faces, vertex normals or None, error bound) of a bounded kind in its local frame."""
    if kind == "sphere":
        v, f, err = sphere(params["radius"], segments)
    elif kind == "box":
        v, f, err = box(params["extents"])
    elif kind == "torus":
        v, f, err = torus(params["r1"], params["r2"], segments)
    elif kind == "cone":
        v, f, err = cone(params["r_bottom"], params["r_top"], params["half_height"], segments)
    elif kind == "octahedron":
        v, f, err = octahedron(params["s"])
    elif kind == "boxframe":
        v, f, err = boxframe(params["extents"], params["thickness"])
    elif kind == "mandelbulb":
        return mandelbulb(params["power"], params["iterations"], params["bailout"], mandelbulb_spacing, level)
    else:
        raise ValueError(f"no mesh for kind {kind!r}")
    return v, f, None, err


def place(vertices: np.ndarray, position, rotation, convention: str) -> np.ndarray:
    """Local → world: p_world = Wᵀ · p_local + position (as rows: p_local · W + position)."""
    w = world_to_local(rotation, convention)
    return vertices @ w + np.asarray(position, dtype=np.float64)


def rotate_normals(normals: np.ndarray, rotation, convention: str) -> np.ndarray:
    return normals @ world_to_local(rotation, convention)
