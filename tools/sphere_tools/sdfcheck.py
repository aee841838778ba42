"""Our SDFs (the real Rust code, through `sphere sdf`) against signed distances to independent meshes.

For each kind, at two sizes and three rotations (both rotation conventions), points are sampled near the surface,
in and around the bounding box, and far away. The mesh is the kind's manifold3d mesh (geometry.py) placed with the
documented convention. The signed distance to it comes from libigl (`igl.point_mesh_squared_distance`, the sign
from `igl.winding_number`) or from trimesh (`trimesh.proximity.signed_distance`, positive inside there, so negated).
libigl is the default: trimesh took 43 s for the torus alone at 128 segments (libigl: 30× less), and its ray-cast
sign is unreliable on the Mandelbulb's marching-cubes mesh (97.9 % sign agreement with the estimator against
99.96 % for winding numbers); both agree to 2e-8 on the basic kinds (a test checks that). The
tolerance of each configuration is the mesh's tessellation bound from geometry.py (exact meshes: rounding only),
which bounds |true distance − mesh distance| everywhere (distances to two surfaces differ by at most their
Hausdorff distance). Checked per kind:

- sign: every point farther than the tolerance from the mesh has the mesh's sign;
- bound (what sphere tracing needs): sdf(p) ≤ mesh distance + tolerance outside, and |sdf(p)| ≤ |mesh distance| +
  tolerance inside (scene-format.md: inside, the magnitude may be smaller, never larger);
- exact outside (every kind but the Mandelbulb): sdf(p) ≥ mesh distance − tolerance for points outside.

The Mandelbulb's is a distance *estimator* whose surface is where the estimate is 0; its mesh is marching cubes
of the estimator (geometry.mandelbulb) with grid spacing h, and the tolerance is the cell diagonal √3·h. Only the
sign and the bound where the estimate is positive (where a ray steps by it) are checked for it: inside the set the
estimate's magnitude is no distance (measured: −0.08 at 0.009 from the mesh), and sphere tracing never steps by it.
"""

import json
import math
import tempfile
import time
from pathlib import Path

import numpy as np

from sphere_tools import geometry, ours

# Rounding slack on top of the tessellation bound, relative to the shape's size (float64 meshes and distances).
ROUNDING = 1e-9
MANDELBULB_SPACING = 0.03
ROTATIONS = [((0.0, 0.0, 0.0), "course"), ((30.0, -30.0, -30.0), "course"), ((65.0, 10.0, 25.0), "sphere")]
POSITION = (0.3, -0.2, 0.5)

# Two parameter sets per kind: the scene file's spelling of params.
CONFIGS = {
    "sphere": [{"radius": 1.0}, {"radius": 0.35}],
    "box": [{"extents": [1.0, 0.5, 0.25]}, {"extents": [0.3, 1.2, 0.7]}],
    "torus": [{"r1": 1.0, "r2": 0.3}, {"r1": 0.5, "r2": 0.45}],
    "cone": [[1.0, 0.5, 1.0], [0.2, 0.9, 0.5], [0.6, 0.0, 0.8]],
    "octahedron": [{"s": 1.0}, {"s": 0.4}],
    "boxframe": [{"extents": [1.0, 0.8, 0.6], "thickness": 0.1}, {"extents": [0.5, 0.5, 1.0], "thickness": 0.2}],
    "mandelbulb": [{}],
}
EXACT = {"sphere", "box", "torus", "cone", "octahedron", "boxframe"}


def _scene_json(kind, params, rotation, convention) -> str:
    obj = {"kind": kind, "position": list(POSITION), "rotation": list(rotation)}
    if params or kind != "mandelbulb":
        obj["params"] = params
    return json.dumps(
        {
            "camera": {"fov": 40, "position": [0, 0, -10]},
            "pointlights": [],
            "objects": [obj],
            "render": {"rotation_convention": convention},
        }
    )


def _sample_points(mesh, radius, n, rng):
    import trimesh

    surf, face = trimesh.sample.sample_surface(mesh, n, seed=int(rng.integers(1 << 31)))
    near = surf + mesh.face_normals[face] * rng.uniform(-0.05, 0.05, (n, 1)) * radius
    lo, hi = mesh.bounds
    centre, half = (lo + hi) / 2, (hi - lo) / 2 * 1.25
    box = centre + rng.uniform(-1, 1, (n, 3)) * half
    dirs = rng.normal(size=(n // 2, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    far = centre + dirs * radius * rng.uniform(2.0, 10.0, (n // 2, 1))
    return {"near": near, "box": box, "far": far}


def mesh_signed_distance(vertices, faces, points, backend: str) -> np.ndarray:
    """Signed distance to a closed triangle mesh, negative inside."""
    if backend == "igl":
        import igl

        # Exact closest-point distance; the sign from the (exact) generalized winding number, > 1/2 inside.
        # (igl.signed_distance with the fast-winding-number sign was off by up to 3e-3 in magnitude here.)
        f = faces.astype(np.int64)
        dist = np.sqrt(igl.point_mesh_squared_distance(points, vertices, f)[0])
        inside = igl.winding_number(vertices, f, points) > 0.5
        return np.where(inside, -dist, dist)
    if backend == "trimesh":
        import trimesh

        mesh = trimesh.Trimesh(vertices, faces, process=False)
        return -trimesh.proximity.signed_distance(mesh, points)
    raise ValueError(f"unknown backend {backend!r} (igl or trimesh)")


def check_config(kind, params, rotation, convention, segments, n, rng, tmp, backend="igl", ours_as=None):
    """One configuration. `ours_as` = (params, rotation, convention) gives the Rust side a different object than
    the mesh (the tests use it to show that a wrong parameter order or convention is caught)."""
    import trimesh

    from sphere_tools.scene import parse_params

    p = parse_params(kind, params)
    if kind == "mandelbulb":
        v, f, _, h = geometry.mandelbulb(p["power"], p["iterations"], p["bailout"], MANDELBULB_SPACING)
        tol = math.sqrt(3.0) * h
    else:
        v, f, _, err = geometry.local_mesh(kind, p, segments)
    radius = float(np.linalg.norm(v, axis=1).max())
    if kind != "mandelbulb":
        tol = err + ROUNDING * radius
    world = geometry.place(v, POSITION, rotation, convention)
    mesh = trimesh.Trimesh(world, f, process=False)
    scene = Path(tmp) / f"{kind}.json"
    scene.write_text(_scene_json(kind, *(ours_as or (params, rotation, convention))))
    classes = _sample_points(mesh, radius, n, rng)
    pts = np.concatenate(list(classes.values()))
    labels = np.concatenate([[k] * len(v) for k, v in classes.items()])
    mesh_d = mesh_signed_distance(world, f, pts, backend)
    our_d = ours.sdf(scene, 0, pts)
    return {"tol": tol, "mesh": mesh_d, "ours": our_d, "labels": labels, "triangles": len(f)}


def summarize(kind, results) -> dict:
    mesh = np.concatenate([r["mesh"] for r in results])
    our = np.concatenate([r["ours"] for r in results])
    tol = np.concatenate([np.full(len(r["mesh"]), r["tol"]) for r in results])
    err = np.abs(our - mesh)
    rel = err / tol
    decided = np.abs(mesh) > tol
    sign_ok = np.sign(our[decided]) == np.sign(mesh[decided])
    bound_excess = np.abs(our) - (np.abs(mesh) + tol)
    if kind not in EXACT:
        # Where the estimate is positive a ray steps by it: that is where it must not overshoot.
        bound_excess = np.where(our > 0, bound_excess, -np.inf)
    outside = mesh > tol
    exact_excess = (mesh - tol) - our
    report = {
        "points": len(mesh),
        "configurations": len(results),
        "triangles_max": int(max(r["triangles"] for r in results)),
        "tolerance_max": float(tol.max()),
        "sign_agreement": float(sign_ok.mean()) if decided.any() else 1.0,
        "sign_disagreements": int((~sign_ok).sum()),
        "undecided_within_tolerance": int((~decided).sum()),
        "max_abs_error": float(err.max()),
        "p99_abs_error": float(np.percentile(err, 99)),
        "max_error_over_tolerance": float(rel.max()),
        "p99_error_over_tolerance": float(np.percentile(rel, 99)),
        "outside_max_error_over_tolerance": float(rel[outside].max()) if outside.any() else 0.0,
        "bound_violations": int((bound_excess > 0).sum()),
        "bound_worst_excess": float(bound_excess.max()),
        "exact": kind in EXACT,
    }
    ok = report["sign_disagreements"] == 0 and report["bound_violations"] == 0
    if kind in EXACT:
        report["exact_violations_outside"] = int((exact_excess[outside] > 0).sum())
        ok = ok and report["exact_violations_outside"] == 0
    report["ok"] = bool(ok)
    return report


def run(kinds=None, segments=128, points=400, seed=1, backend="igl", log=print) -> dict:
    rng = np.random.default_rng(seed)
    kinds = kinds or list(CONFIGS)
    report = {}
    with tempfile.TemporaryDirectory() as tmp:
        for kind in kinds:
            t0 = time.perf_counter()
            results = [
                check_config(kind, params, rot, conv, segments, points, rng, tmp, backend)
                for params in CONFIGS[kind]
                for rot, conv in ROTATIONS
            ]
            r = summarize(kind, results)
            r["seconds"] = round(time.perf_counter() - t0, 2)
            report[kind] = r
            log(
                f"{kind:10} {'ok ' if r['ok'] else 'FAIL'} sign {r['sign_agreement']:.4f} "
                f"max|err| {r['max_abs_error']:.3g} p99 {r['p99_abs_error']:.3g} "
                f"(max/tol {r['max_error_over_tolerance']:.3g}, outside {r['outside_max_error_over_tolerance']:.3g}) "
                f"tol {r['tolerance_max']:.3g} bound violations {r['bound_violations']} "
                f"{r['points']} points, {r['seconds']} s"
            )
    return report
