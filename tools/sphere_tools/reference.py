"""The reference renderer: Mitsuba 3 finds intersections with triangle meshes of the shapes, Dr.Jit computes the
shading of docs/shading.md for all rays at once (variant llvm_ad_rgb, CPU).

What comes from Mitsuba: `scene.ray_intersect` (camera and reflection rays) and `scene.ray_test` (shadow rays).
Nothing else: no sensor, BSDF or integrator. The camera rays, the Phong terms, hard shadows, mirror reflections,
the depth cut-off, background and supersampling are written here from the document. Geometry comes from
`geometry.py` (manifold3d), never from the Rust SDF code. Soft shadows have no ray-traced equivalent: this
renderer only does `none` and `hard` (the comparisons render `sphere` with `--shadows hard` too).
"""

import math
import time

import numpy as np

from sphere_tools import geometry, mitsuba_env
from sphere_tools.scene import Scene, camera_to_world, world_to_local

KINDS = ["sphere", "plane", "box", "torus", "cone", "octahedron", "boxframe", "mandelbulb"]
KIND = {k: i for i, k in enumerate(KINDS)}
OFFSET_EPSILONS = 10.0  # shading.md section 9: shadow and reflection rays start 10·ε along the facing normal
# A plane is a Mitsuba `rectangle` this many units across each way from the camera's foot on it: far beyond any
# camera or reflection ray (max_distance) and any light of the scenes here.
PLANE_HALF_SIZE = 1.0e4
DEFAULT_SEGMENTS = 256  # circular segments of sphere, torus and cone meshes
DEFAULT_MANDELBULB_SPACING = 0.01  # grid spacing of the Mandelbulb's marching cubes (local units)


def camera_rays(scene: Scene, width: int, height: int, n: int, centre_only: bool = False):
    """Origins are all the camera position; directions (f64, shape (count, 3)) of every sample of every pixel,
    ordered pixel by pixel (row-major from the top left) and, within a pixel, b (outer) then a (inner)."""
    s = scene.settings
    c = camera_to_world(scene.camera_rotation, s["rotation_convention"])
    tan_half = math.tan(scene.fov * math.pi / 180.0 / 2.0)
    aspect = width / height
    if centre_only:
        offsets = np.array([0.5])
    else:
        offsets = (np.arange(n) + 0.5) / n
    ys, xs, bs, as_ = np.meshgrid(np.arange(height), np.arange(width), offsets, offsets, indexing="ij")
    u = (xs + as_).ravel()
    v = (ys + bs).ravel()
    x = (2.0 * u / width - 1.0) * tan_half * aspect
    y = (1.0 - 2.0 * v / height) * tan_half
    d = np.stack([x, y, np.ones_like(x)], axis=1) @ c.T
    return d / np.linalg.norm(d, axis=1, keepdims=True)


class Reference:
    """A scene loaded into Mitsuba, with the per-object data the shading gathers."""

    def __init__(self, scene: Scene, segments: int = DEFAULT_SEGMENTS, mandelbulb_spacing=DEFAULT_MANDELBULB_SPACING):
        self.mi, self.dr = mitsuba_env.load()
        mi = self.mi
        self.scene = scene
        s = scene.settings
        conv = s["rotation_convention"]
        shapes = {}
        cols = {k: [] for k in ["kind", "px", "py", "pz", "p0", "p1", "p2", "nx", "ny", "nz", "cr", "cg", "cb"]}
        cols.update({k: [] for k in ["refl", "shin"] + [f"w{i}{j}" for i in range(3) for j in range(3)]})
        self.mesh_error = {}
        for o in scene.objects:
            w = world_to_local(o.rotation, conv)
            key = f"obj{o.index}"
            p = [0.0, 0.0, 0.0]
            nw = np.zeros(3)
            if o.kind == "plane":
                nw = w.T @ o.params["normal"]
                offset = o.params["displacement"] + float(nw @ o.position)  # plane: nw · x = offset
                p[0] = offset
                foot = scene.camera_position - (float(nw @ scene.camera_position) - offset) * nw
                helper = np.array([1.0, 0.0, 0.0]) if abs(nw[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
                u = np.cross(helper, nw)
                u /= np.linalg.norm(u)
                v = np.cross(nw, u)
                m = np.eye(4)
                m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = u * PLANE_HALF_SIZE, v * PLANE_HALF_SIZE, nw, foot
                shapes[key] = {"type": "rectangle", "to_world": mi.ScalarTransform4f(m.tolist())}
                self.mesh_error[o.index] = 0.0
            else:
                level = s["epsilon"] if o.kind == "mandelbulb" else 0.0
                verts, faces, normals, err = geometry.local_mesh(o.kind, o.params, segments, mandelbulb_spacing, level)
                self.mesh_error[o.index] = err
                verts = geometry.place(verts, o.position, o.rotation, conv)
                mesh = mi.Mesh(key, len(verts), len(faces), has_vertex_normals=normals is not None)
                params = mi.traverse(mesh)
                params["vertex_positions"] = mi.Float(verts.astype(np.float32).ravel())
                params["faces"] = mi.UInt32(faces.astype(np.uint32).ravel())
                if normals is not None:
                    wn = geometry.rotate_normals(normals, o.rotation, conv)
                    params["vertex_normals"] = mi.Float(wn.astype(np.float32).ravel())
                params.update()
                shapes[key] = mesh
                if o.kind == "sphere":
                    p[0] = o.params["radius"]
                elif o.kind == "torus":
                    p[0], p[1] = o.params["r1"], o.params["r2"]
                elif o.kind == "cone":
                    p = [o.params["r_bottom"], o.params["r_top"], o.params["half_height"]]
            cols["kind"].append(KIND[o.kind])
            for k, val in zip(["px", "py", "pz"], o.position):
                cols[k].append(float(val))
            for k, val in zip(["p0", "p1", "p2"], p):
                cols[k].append(float(val))
            for k, val in zip(["nx", "ny", "nz"], nw):
                cols[k].append(float(val))
            for k, val in zip(["cr", "cg", "cb"], o.color):
                cols[k].append(float(val))
            cols["refl"].append(o.reflection)
            cols["shin"].append(o.shininess)
            for i in range(3):
                for j in range(3):
                    cols[f"w{i}{j}"].append(float(w[i, j]))
        self.mscene = mi.load_dict({"type": "scene", **shapes})
        # scene.shapes() order is not the load_dict order: map each shape's registry id to its object index by id().
        ids = {}
        for shape in self.mscene.shapes():
            reg = int(np.asarray(self.dr.reinterpret_array(mi.UInt32, mi.ShapePtr(shape)))[0])
            ids[reg] = int(shape.id()[3:])
        table = np.zeros(max(ids, default=0) + 1, dtype=np.uint32)
        for reg, index in ids.items():
            table[reg] = index
        self.table = mi.UInt32(table)
        self.cols = {k: (mi.UInt32(v) if k == "kind" else mi.Float(v)) for k, v in cols.items()}

    # -- tracing ------------------------------------------------------------------------------------------------

    def _intersect(self, o, d, active):
        """First hit within max_distance: (hit mask, object index, hit point, facing normal)."""
        mi, dr = self.mi, self.dr
        ray = mi.Ray3f(o, d)
        ray.maxt = mi.Float(float(self.scene.settings["max_distance"]))
        si = self.mscene.ray_intersect(ray, active)
        hit = active & si.is_valid()
        reg = dr.reinterpret_array(mi.UInt32, si.shape)
        idx = dr.gather(mi.UInt32, self.table, reg, hit)

        def g(name):
            return dr.gather(type(self.cols[name]), self.cols[name], idx, hit)

        kind = g("kind")
        pos = mi.Vector3f(g("px"), g("py"), g("pz"))
        w = [[g(f"w{i}{j}") for j in range(3)] for i in range(3)]

        def to_local(v):
            return mi.Vector3f(*[w[i][0] * v.x + w[i][1] * v.y + w[i][2] * v.z for i in range(3)])

        def to_world(v):
            return mi.Vector3f(*[w[0][j] * v.x + w[1][j] * v.y + w[2][j] * v.z for j in range(3)])

        # Planes: the exact intersection with the plane equation (a huge rectangle's interpolated point is coarse).
        plane_n = mi.Vector3f(g("nx"), g("ny"), g("nz"))
        t_plane = (g("p0") - dr.dot(plane_n, o)) / dr.dot(plane_n, d)
        is_plane = kind == KIND["plane"]
        t = dr.select(is_plane, t_plane, si.t)
        p = dr.select(is_plane, o + d * t_plane, si.p)

        # The analytic normal of the curved kinds at the hit point; face normals are exact for the flat kinds.
        pl = to_local(p - pos)
        p0, p1, p2 = g("p0"), g("p1"), g("p2")
        rho = dr.sqrt(pl.x * pl.x + pl.z * pl.z)
        inv_rho = dr.select(rho > 0, 1.0 / rho, 0.0)
        k_torus = (rho - p0) * inv_rho
        n_torus = mi.Vector3f(pl.x * k_torus, pl.y, pl.z * k_torus)
        ng_local = to_local(si.n)
        on_cap = dr.abs(ng_local.y) > 0.9999
        n_cone_side = mi.Vector3f(2.0 * p2 * pl.x * inv_rho, p0 - p1, 2.0 * p2 * pl.z * inv_rho)
        n_cone_cap = mi.Vector3f(0.0, dr.select(pl.y > 0, 1.0, -1.0), 0.0)
        n_cone = dr.select(on_cap, n_cone_cap, n_cone_side)
        n_local = dr.select(kind == KIND["sphere"], pl, dr.select(kind == KIND["torus"], n_torus, n_cone))
        analytic = (kind == KIND["sphere"]) | (kind == KIND["torus"]) | (kind == KIND["cone"])
        n = dr.select(analytic, to_world(n_local), dr.select(kind == KIND["mandelbulb"], si.sh_frame.n, si.n))
        n = dr.normalize(n)
        # Face the ray: decided by the geometric normal, which is what the ray actually crossed.
        n = dr.select(dr.dot(si.n, d) > 0, -n, n)
        return hit, idx, t, p, n

    def _shade(self, hit, idx, p, n, d):
        """Local radiance (shading.md section 4) and the offset origin q."""
        mi, dr = self.mi, self.dr
        s = self.scene.settings
        eps = float(s["epsilon"])

        def g(name):
            return dr.gather(mi.Float, self.cols[name], idx, hit)

        albedo = mi.Color3f(g("cr"), g("cg"), g("cb"))
        shininess = g("shin")
        q = p + n * (OFFSET_EPSILONS * eps)
        view = -d
        local = albedo * float(s["ambient"])
        for light_pos, emission in self.scene.lights:
            lp = mi.Point3f(*[float(c) for c in light_pos])
            to_light = lp - p
            r = dr.norm(to_light)
            l_dir = to_light / r
            ndl = dr.dot(n, l_dir)
            lit = hit & (ndl > 0)
            if s["shadows"] == "hard":
                seg = lp - q
                dist = dr.norm(seg)
                sray = mi.Ray3f(q, seg / dist)
                sray.maxt = dist
                lit &= ~self.mscene.ray_test(sray, lit)
            elif s["shadows"] != "none":
                raise ValueError(f"the reference renders shadows none or hard, not {s['shadows']!r}")
            r_vec = 2.0 * ndl * n - l_dir
            base = dr.maximum(dr.dot(r_vec, view), 0.0)
            # IEEE pow: 0^0 = 1 (shininess 0 gives a constant highlight), 0^s = 0 otherwise.
            spec = dr.select(base > 0, dr.power(base, shininess), dr.select(shininess == 0, 1.0, 0.0))
            response = albedo * ndl + float(s["specular"]) * spec
            if s["falloff"] == "none":
                fall = mi.Float(1.0)
            elif s["falloff"] == "linear":
                fall = 1.0 / r
            else:
                fall = (1.0 / (4.0 * math.pi)) / (r * r)
            e = mi.Color3f(*[float(c) for c in emission])
            local += dr.select(lit, e * response * fall, 0.0)
        return local, q

    def radiance(self, d_np: np.ndarray) -> np.ndarray:
        """Linear radiance (f64 array (count, 3)) of camera rays with directions d_np."""
        mi, dr = self.mi, self.dr
        s = self.scene.settings
        count = len(d_np)
        o = mi.Point3f(*[dr.full(mi.Float, float(c), count) for c in self.scene.camera_position])
        d = mi.Vector3f(*[mi.Float(d_np[:, k].astype(np.float32)) for k in range(3)])
        weight = dr.full(mi.Float, 1.0, count)
        active = dr.full(mi.Bool, True, count)
        total = mi.Color3f(0.0)
        background = mi.Color3f(*[float(c) for c in s["background"]])
        max_depth = int(s["max_depth"])
        for depth in range(max_depth + 1):
            hit, idx, _, p, n = self._intersect(o, d, active)
            miss = active & ~hit
            total += dr.select(miss, background * weight, 0.0)
            local, q = self._shade(hit, idx, p, n, d)
            refl = dr.gather(mi.Float, self.cols["refl"], idx, hit)
            total += dr.select(hit, local * ((1.0 - refl) * weight), 0.0)
            # Beyond max_depth the reflected share is black (shading.md section 6): simply not added.
            active = hit & (refl > 0) & (depth < max_depth)
            weight = weight * refl
            d = d - 2.0 * dr.dot(d, n) * n
            o = q
            dr.eval(total, weight, active, o, d)
        return np.stack([np.asarray(total[k], dtype=np.float64) for k in range(3)], axis=1)

    def aovs(self, d_np: np.ndarray):
        mi, dr = self.mi, self.dr
        count = len(d_np)
        o = mi.Point3f(*[dr.full(mi.Float, float(c), count) for c in self.scene.camera_position])
        d = mi.Vector3f(*[mi.Float(d_np[:, k].astype(np.float32)) for k in range(3)])
        hit, idx, t, _, n = self._intersect(o, d, dr.full(mi.Bool, True, count))
        hit_np = np.asarray(hit)
        depth = np.where(hit_np, np.asarray(t), np.inf)
        obj = np.where(hit_np, np.asarray(idx).astype(np.int64), -1)
        normal = np.stack([np.where(hit_np, np.asarray(n[k]), 0.0) for k in range(3)], axis=1)
        return depth, normal, obj


def render(scene: Scene, segments: int = DEFAULT_SEGMENTS, mandelbulb_spacing=DEFAULT_MANDELBULB_SPACING):
    """Channels (as the EXR of `sphere render` names them, float32 H×W) and timings in seconds."""
    s = scene.settings
    width, height, n = int(s["width"]), int(s["height"]), int(s["spp"])
    t0 = time.perf_counter()
    ref = Reference(scene, segments, mandelbulb_spacing)
    t1 = time.perf_counter()
    radiance = ref.radiance(camera_rays(scene, width, height, n))
    # Mean of the samples' linear radiance, in f64, then stored as f32 (shading.md section 1).
    pixel = radiance.reshape(height, width, n * n, 3).mean(axis=2)
    depth, normal, obj = ref.aovs(camera_rays(scene, width, height, 1, centre_only=True))
    t2 = time.perf_counter()
    channels = {
        "R": pixel[..., 0],
        "G": pixel[..., 1],
        "B": pixel[..., 2],
        "depth": depth.reshape(height, width),
        "normal.X": normal[:, 0].reshape(height, width),
        "normal.Y": normal[:, 1].reshape(height, width),
        "normal.Z": normal[:, 2].reshape(height, width),
        "object_id": obj.reshape(height, width),
    }
    channels = {k: np.ascontiguousarray(v, dtype=np.float32) for k, v in channels.items()}
    timing = {"build_s": t1 - t0, "trace_s": t2 - t1, "total_s": t2 - t0}
    return channels, timing, ref.mesh_error
