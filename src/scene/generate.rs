//! Reproducible benchmark scenes, laid out like `scenes/bench96.json`: a
//! field of objects of the six course kinds (sphere, box, torus, cone,
//! octahedron, plane) in front of a camera, most of them out of view.
//!
//! The layout follows `tools/gen_bench96.py` (same camera, light, floor,
//! back wall, shape parameter ranges and hidden regions), with its own
//! random stream, so `--per-kind 16` gives a scene *like* bench96 (96
//! objects, 16 of each kind, the same share in view), not the same file:
//!
//! - In view: about 5/16 of the bounded objects of each kind (at least one),
//!   standing on the floor at depths 9 to 40, some of them lifted, wholly
//!   inside the view frustum; the floor and a back wall at z ≈ 70.
//! - Never seen directly by a camera ray: the rest, in turn behind the
//!   camera, beyond the sides of the frustum, beyond the maximum march
//!   distance (100) and under the floor. Hidden planes have the camera, the
//!   light and everything the camera sees on their positive side.
//!
//! Scaling to 100,000 objects: shapes shrink by `(80 / bounded)^(1/3)` once
//! there are more than bench96's 80 bounded objects, so the hidden regions
//! keep room for all of them; the visible ones stack in layers above the
//! floor once one layer is full. Overlaps are avoided with a hash grid
//! (constant work per object), trying a bounded number of positions and
//! accepting an overlap after that, so generation is linear in the count.

use crate::error::{Error, Result};
use crate::rng::Rng;
use crate::scene::Scene;
use std::collections::HashMap;
use std::fmt::Write;

/// The kinds a generated scene holds, in the order `--kinds` and counts use.
pub const KINDS: [&str; 6] = ["sphere", "box", "torus", "cone", "octahedron", "plane"];

/// The most objects a generated scene may have.
pub const MAX_OBJECTS: usize = 1_000_000;

const FOV: f64 = 30.0;
const ASPECT: f64 = 2.0;
const MAX_DISTANCE: f64 = 100.0;
const FLOOR_Y: f64 = -3.0;
const LIGHT: [f64; 3] = [0.0, 100.0, 0.0];
/// Bounded objects in bench96, below which shapes keep their full size.
const BENCH96_BOUNDED: f64 = 80.0;
/// Positions tried per object before an overlap is accepted.
const TRIES: usize = 60;
/// Largest bounding radius of a full-size shape (a box of extents 1.1).
const MAX_RADIUS: f64 = 1.906;

fn tan_v() -> f64 {
    (FOV / 2.0).to_radians().tan()
}

fn tan_h() -> f64 {
    tan_v() * ASPECT
}

/// What to generate: how many objects of each kind, and the seed.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Spec {
    /// Objects of each kind, in the order of [`KINDS`].
    pub counts: [usize; 6],
    pub seed: u64,
    /// A short name for tables and file names, such as `gen-pk16-s96`.
    pub label: String,
}

impl Spec {
    /// `n` objects of each of `kinds` (all six when empty).
    pub fn per_kind(n: usize, kinds: &[&str], seed: u64) -> Result<Spec> {
        let mask = kind_mask(kinds)?;
        if n == 0 {
            return Err(usage("--per-kind: must be at least 1, got 0"));
        }
        let counts = mask.map(|on| if on { n } else { 0 });
        Spec::checked(counts, seed, format!("gen-pk{n}{}-s{seed}", kinds_suffix(kinds)))
    }

    /// `k` objects in all, spread as evenly as possible over `kinds` (all
    /// six when empty; the first kinds get one more when `k` does not
    /// divide evenly).
    pub fn objects(k: usize, kinds: &[&str], seed: u64) -> Result<Spec> {
        let mask = kind_mask(kinds)?;
        if k == 0 {
            return Err(usage("--objects: must be at least 1, got 0"));
        }
        let on: Vec<usize> = (0..KINDS.len()).filter(|&i| mask[i]).collect();
        let mut counts = [0; 6];
        for (j, &i) in on.iter().enumerate() {
            counts[i] = k / on.len() + usize::from(j < k % on.len());
        }
        Spec::checked(counts, seed, format!("gen-k{k}{}-s{seed}", kinds_suffix(kinds)))
    }

    fn checked(counts: [usize; 6], seed: u64, label: String) -> Result<Spec> {
        let total: usize = counts.iter().sum();
        if total > MAX_OBJECTS {
            return Err(usage(&format!("a generated scene may hold at most {MAX_OBJECTS} objects, asked for {total}")));
        }
        Ok(Spec { counts, seed, label })
    }

    pub fn total(&self) -> usize {
        self.counts.iter().sum()
    }

    /// The scene as JSON text (one object per line).
    pub fn to_json(&self) -> String {
        Generator::new(self).run()
    }

    /// The scene, loaded through the validating loader like a file.
    pub fn scene(&self) -> Result<Scene> {
        Scene::from_json(&self.to_json(), &self.label)
    }
}

fn usage(message: &str) -> Error {
    Error::Usage { message: message.to_string() }
}

fn kind_mask(kinds: &[&str]) -> Result<[bool; 6]> {
    if kinds.is_empty() {
        return Ok([true; 6]);
    }
    let mut mask = [false; 6];
    for k in kinds {
        match KINDS.iter().position(|x| x == k) {
            Some(i) => mask[i] = true,
            None => {
                return Err(usage(&format!(
                    "--kinds: unknown kind \"{k}\" (generated scenes hold: {})",
                    KINDS.join(", ")
                )));
            }
        }
    }
    Ok(mask)
}

fn kinds_suffix(kinds: &[&str]) -> String {
    if kinds.is_empty() || KINDS.iter().all(|k| kinds.contains(k)) {
        String::new()
    } else {
        let mut v: Vec<&str> = KINDS.iter().copied().filter(|k| kinds.contains(k)).collect();
        v.dedup();
        format!("-{}", v.join("+"))
    }
}

/// Rounds to 3 decimals, as bench96 is written.
fn r3(x: f64) -> f64 {
    let r = (x * 1000.0).round() / 1000.0;
    if r == 0.0 { 0.0 } else { r }
}

fn num(x: f64) -> String {
    let x = r3(x);
    if x.fract() == 0.0 && x.abs() < 1e15 { format!("{}", x as i64) } else { format!("{x}") }
}

fn vec3(v: [f64; 3]) -> String {
    format!("{{\"x\": {}, \"y\": {}, \"z\": {}}}", num(v[0]), num(v[1]), num(v[2]))
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// Whether a ball is wholly inside the view frustum, in front of the
/// camera, nearer than the maximum distance and above the floor.
fn in_view(p: [f64; 3], radius: f64) -> bool {
    let [x, y, z] = p;
    if z - radius < 1.0 || dist(p, [0.0; 3]) + radius > MAX_DISTANCE || y - radius < FLOOR_Y - 1e-9 {
        return false;
    }
    let (th, tv) = (tan_h(), tan_v());
    [1.0, -1.0].iter().all(|a| (a * x + th * z) / th.hypot(1.0) >= radius && (a * y + tv * z) / tv.hypot(1.0) >= radius)
}

/// Whether no camera ray can reach the ball directly.
fn never_seen(p: [f64; 3], radius: f64) -> bool {
    let [x, y, z] = p;
    if dist(p, [0.0; 3]) - radius > MAX_DISTANCE || y + radius < FLOOR_Y || z + radius < 0.0 {
        return true;
    }
    let th = tan_h();
    [1.0, -1.0].iter().any(|a| -(a * x + th * z) / th.hypot(1.0) > radius + 0.5)
}

/// Bounded objects placed so far, hashed by cell for the overlap test.
struct Grid {
    cell: f64,
    cells: HashMap<[i64; 3], Vec<([f64; 3], f64)>>,
}

impl Grid {
    fn key(&self, p: [f64; 3]) -> [i64; 3] {
        p.map(|c| (c / self.cell).floor() as i64)
    }

    /// No placed ball within `gap` of this one. Balls are at most
    /// `cell / 2 - gap` in radius, so only neighbouring cells matter.
    fn free(&self, p: [f64; 3], radius: f64, gap: f64) -> bool {
        let [i, j, k] = self.key(p);
        for di in -1..=1 {
            for dj in -1..=1 {
                for dk in -1..=1 {
                    if let Some(v) = self.cells.get(&[i + di, j + dj, k + dk])
                        && v.iter().any(|&(q, r)| dist(p, q) <= radius + r + gap)
                    {
                        return false;
                    }
                }
            }
        }
        true
    }

    fn insert(&mut self, p: [f64; 3], radius: f64) {
        let key = self.key(p);
        self.cells.entry(key).or_default().push((p, radius));
    }
}

#[derive(Clone, Copy)]
enum Hidden {
    Behind,
    Side,
    Far,
    Below,
}

struct Generator<'a> {
    spec: &'a Spec,
    rng: Rng,
    /// Size scale of the bounded shapes.
    scale: f64,
    gap: f64,
    /// Extra height above the floor for visible objects once a layer is full.
    extra_height: f64,
    grid: Grid,
}

impl<'a> Generator<'a> {
    fn new(spec: &'a Spec) -> Self {
        let bounded: usize = spec.counts[..5].iter().sum();
        let scale = (BENCH96_BOUNDED / bounded.max(1) as f64).cbrt().min(1.0);
        let gap = 0.3 * scale;
        let visible: usize = spec.counts[..5].iter().map(|&n| visible_count(n)).sum();
        // Floor area in view between depths 9 and 40 (90 % of the width),
        // and how many shapes one layer holds at 40 % cover.
        let floor = 0.9 * tan_h() * (40.0f64.powi(2) - 9.0f64.powi(2));
        let footprint = (2.0 * 1.3 * scale).powi(2);
        let layers = visible as f64 / (0.4 * floor / footprint);
        let extra_height = (layers - 1.0).max(0.0) * 2.6 * scale;
        let cell = 2.0 * MAX_RADIUS * scale + gap;
        Generator {
            spec,
            rng: Rng::new(spec.seed),
            scale,
            gap,
            extra_height,
            grid: Grid { cell, cells: HashMap::new() },
        }
    }

    fn run(mut self) -> String {
        let mut objects: Vec<String> = Vec::with_capacity(self.spec.total());
        let planes = self.spec.counts[5];
        if planes >= 1 {
            objects.push(self.plane([0.0, 1.0, 0.0], FLOOR_Y, Some([0.75, 0.75, 0.72])));
        }
        if planes >= 2 {
            objects.push(self.plane([0.04, 0.0, -1.0], -70.0, Some([0.45, 0.5, 0.6])));
        }
        if planes > 2 {
            let ends = ray_ends();
            for i in 0..planes - 2 {
                objects.push(self.hidden_plane(i, &ends));
            }
        }
        for (kind_index, &kind) in KINDS[..5].iter().enumerate() {
            let n = self.spec.counts[kind_index];
            let visible = visible_count(n);
            for i in 0..n {
                let place = if i < visible {
                    None
                } else {
                    Some([Hidden::Behind, Hidden::Side, Hidden::Far, Hidden::Below][(i - visible) % 4])
                };
                objects.push(self.bounded(kind, place));
            }
        }
        // Interleave kinds so that the file order carries no meaning.
        self.rng.shuffle(&mut objects);

        let mut out = String::with_capacity(objects.iter().map(|o| o.len() + 6).sum::<usize>() + 512);
        let _ = writeln!(out, "{{");
        let _ = writeln!(
            out,
            "  \"camera\": {{\"fov\": {}, \"position\": {}, \"rotation\": {}}},",
            num(FOV),
            vec3([0.0; 3]),
            vec3([0.0; 3])
        );
        let _ =
            writeln!(out, "  \"pointlight\": {{\"position\": {}, \"emission\": {}}},", vec3(LIGHT), vec3([90.0; 3]));
        let _ = writeln!(out, "  \"render\": {{\"width\": 1000, \"height\": 500}},");
        let _ = writeln!(out, "  \"objects\": [");
        for (i, o) in objects.iter().enumerate() {
            let _ = writeln!(out, "    {o}{}", if i + 1 < objects.len() { "," } else { "" });
        }
        let _ = writeln!(out, "  ]");
        let _ = writeln!(out, "}}");
        out
    }

    fn colour(&mut self) -> [f64; 3] {
        // Saturated but not garish: each channel in 0.1..0.6, one pushed up.
        let mut c = [0.0; 3].map(|_: f64| self.rng.uniform(0.1, 0.6));
        let i = self.rng.below(3);
        c[i] = self.rng.uniform(0.6, 0.9);
        c
    }

    fn material(&mut self, mirror_chance: f64) -> String {
        let reflection = if self.rng.chance(mirror_chance) { r3(self.rng.uniform(0.3, 0.8)) } else { 0.0 };
        let shininess = [10, 15, 20, 30, 50, 80][self.rng.below(6)];
        let colour = self.colour();
        format!("\"reflection\": {}, \"shininess\": {shininess}, \"color\": {}", num(reflection), vec3(colour))
    }

    /// Random parameters of a bounded kind, and its bounding radius (of the
    /// rounded parameters).
    fn shape(&mut self, kind: &str) -> (String, f64) {
        let s = self.scale;
        let mut u = |a: f64, b: f64| r3(s * self.rng.uniform(a, b));
        match kind {
            "sphere" => {
                let r = u(0.6, 1.5).max(0.001);
                (format!("{{\"radius\": {}}}", num(r)), r)
            }
            "box" => {
                let e = [u(0.35, 1.1), u(0.35, 1.1), u(0.35, 1.1)].map(|x| x.max(0.001));
                (format!("{{\"extents\": {}}}", vec3(e)), (e[0] * e[0] + e[1] * e[1] + e[2] * e[2]).sqrt())
            }
            "torus" => {
                let r1 = u(0.6, 1.2).max(0.002);
                let r2 = r3(self.rng.uniform(0.15 * s, (0.45 * s).min(0.5 * r1))).max(0.001);
                (format!("{{\"r1\": {}, \"r2\": {}}}", num(r1), num(r2)), r1 + r2)
            }
            "cone" => {
                let rb = u(0.4, 1.1).max(0.001);
                let rt = r3(self.rng.uniform(0.0, 0.6 * rb));
                let hh = r3(s * self.rng.uniform(0.5, 1.3)).max(0.001);
                (format!("[{}, {}, {}]", num(rb), num(rt), num(hh)), rb.hypot(hh))
            }
            "octahedron" => {
                let size = u(0.6, 1.4).max(0.001);
                (format!("{{\"s\": {}}}", num(size)), size)
            }
            other => unreachable!("not a bounded kind: {other}"),
        }
    }

    fn bounded(&mut self, kind: &str, hidden: Option<Hidden>) -> String {
        let (params, radius) = self.shape(kind);
        let p = match hidden {
            None => self.visible_position(radius),
            Some(h) => self.hidden_position(radius, h),
        };
        self.grid.insert(p, radius);
        let rotation = [self.rng.uniform(-90.0, 90.0), self.rng.uniform(-180.0, 180.0), self.rng.uniform(-90.0, 90.0)];
        let material = self.material(0.2);
        format!(
            "{{\"kind\": \"{kind}\", \"position\": {}, \"rotation\": {}, {material}, \"params\": {params}}}",
            vec3(p),
            vec3(rotation)
        )
    }

    /// Draws positions until `ok` holds and the ball overlaps nothing; after
    /// [`TRIES`] draws takes the last one for which `ok` held (an overlap is
    /// harmless to a render), or `fallback`.
    fn place(
        &mut self,
        radius: f64,
        draw: impl Fn(&mut Rng) -> [f64; 3],
        ok: impl Fn([f64; 3]) -> bool,
        fallback: [f64; 3],
    ) -> [f64; 3] {
        let mut last = None;
        for _ in 0..TRIES {
            // Round first, so that what is checked is what is written.
            let p = draw(&mut self.rng).map(r3);
            if !ok(p) {
                continue;
            }
            if self.grid.free(p, radius, self.gap) {
                return p;
            }
            last = Some(p);
        }
        last.unwrap_or(fallback)
    }

    fn visible_position(&mut self, radius: f64) -> [f64; 3] {
        let (lift, extra, th) = (1.5 * self.scale, self.extra_height, tan_h());
        let draw = move |rng: &mut Rng| {
            let z = rng.uniform(9.0, 40.0);
            let half_w = th * z * 0.9;
            let x = rng.uniform(-half_w, half_w);
            let mut y = FLOOR_Y + radius + 0.001;
            if rng.chance(0.4) {
                y += rng.uniform(0.0, lift);
            }
            if extra > 0.0 {
                y += rng.uniform(0.0, extra);
            }
            [x, y, z]
        };
        // In the middle of the view at depth 25, on the floor.
        let fallback = [0.0, r3(FLOOR_Y + radius + 0.001), 25.0];
        self.place(radius, draw, |p| in_view(p, radius), fallback)
    }

    fn hidden_position(&mut self, radius: f64, where_: Hidden) -> [f64; 3] {
        let th = tan_h();
        let low = FLOOR_Y + radius;
        let draw = move |rng: &mut Rng| match where_ {
            Hidden::Behind => [rng.uniform(-25.0, 25.0), rng.uniform(low, low.max(12.0)), rng.uniform(-40.0, -3.0)],
            Hidden::Side => {
                let z = rng.uniform(0.0, 60.0);
                let side = if rng.chance(0.5) { -1.0 } else { 1.0 };
                let x = side * (th * z + rng.uniform(8.0, 30.0));
                [x, rng.uniform(low, low.max(8.0)), z]
            }
            Hidden::Far => [rng.uniform(-60.0, 60.0), rng.uniform(low, low.max(30.0)), rng.uniform(110.0, 180.0)],
            Hidden::Below => {
                [rng.uniform(-30.0, 30.0), rng.uniform(-30.0, FLOOR_Y - radius - 0.5), rng.uniform(5.0, 80.0)]
            }
        };
        // Far beyond the maximum distance, always unseen.
        let fallback = [0.0, 0.0, r3(MAX_DISTANCE + 50.0 + radius)];
        self.place(radius, draw, |p| never_seen(p, radius), fallback)
    }

    /// The plane n·p = displacement (n normalised, then rounded as written).
    fn plane(&mut self, normal: [f64; 3], displacement: f64, colour: Option<[f64; 3]>) -> String {
        let (n, d) = plane_params(normal, displacement);
        let mut material = self.material(0.0);
        if let Some(c) = colour {
            // Same draws as a random colour, then the fixed one replaces it.
            let cut = material.find("\"color\"").expect("material has a colour");
            material.truncate(cut);
            material.push_str(&format!("\"color\": {}", vec3(c)));
        }
        format!(
            "{{\"kind\": \"plane\", \"position\": {}, \"rotation\": {}, {material}, \"params\": {{\"normal\": {}, \"displacement\": {}}}}}",
            vec3([0.0; 3]),
            vec3([0.0; 3]),
            vec3(n),
            num(d)
        )
    }

    /// The i-th hidden plane: in turn behind the camera (5 of 14), under the
    /// floor (3), far ahead (3), far left, far right and above the light.
    fn hidden_plane(&mut self, i: usize, ends: &[[f64; 3]]) -> String {
        const PATTERN: [u8; 14] = [0, 0, 0, 0, 0, 1, 1, 1, 2, 2, 2, 3, 4, 5];
        for _ in 0..1000 {
            let r = &mut self.rng;
            let (normal, d) = match PATTERN[i % PATTERN.len()] {
                0 => ([r.uniform(-0.3, 0.3), r.uniform(-0.3, 0.3), 1.0], r.uniform(-40.0, -4.0)),
                1 => ([r.uniform(-0.1, 0.1), 1.0, r.uniform(-0.1, 0.1)], r.uniform(-40.0, -8.0)),
                2 => ([r.uniform(-0.3, 0.3), r.uniform(-0.2, 0.2), -1.0], -r.uniform(110.0, 200.0)),
                3 => ([1.0, 0.0, r.uniform(-0.2, 0.2)], -r.uniform(105.0, 130.0)),
                4 => ([-1.0, 0.0, r.uniform(-0.2, 0.2)], -r.uniform(105.0, 130.0)),
                _ => ([r.uniform(-0.1, 0.1), -1.0, r.uniform(-0.1, 0.1)], -r.uniform(120.0, 150.0)),
            };
            if plane_is_hidden(normal, d, ends) {
                return self.plane(normal, d, None);
            }
        }
        // A plane facing the camera 10 behind it hides nothing.
        self.plane([0.0, 0.0, 1.0], -10.0, None)
    }
}

/// Bounded objects of a kind that stand in view: 5 of bench96's 16, at
/// least one.
fn visible_count(n: usize) -> usize {
    if n == 0 { 0 } else { ((n as f64 * 5.0 / 16.0).round() as usize).clamp(1, n) }
}

/// The unit normal and displacement as the file will hold them (the loader
/// normalises the rounded normal again; the difference is below 1e-3).
fn plane_params(normal: [f64; 3], displacement: f64) -> ([f64; 3], f64) {
    let len = (normal[0] * normal[0] + normal[1] * normal[1] + normal[2] * normal[2]).sqrt();
    (normal.map(|c| r3(c / len)), r3(displacement))
}

/// End points of camera rays over the image: at the floor or at the
/// maximum distance. The region they sweep is what the camera sees.
fn ray_ends() -> Vec<[f64; 3]> {
    let (th, tv) = (tan_h(), tan_v());
    let mut ends = Vec::with_capacity(33 * 17);
    for i in 0..33 {
        for j in 0..17 {
            let d = [(2.0 * i as f64 / 32.0 - 1.0) * th, (1.0 - 2.0 * j as f64 / 16.0) * tv, 1.0];
            let len = dist(d, [0.0; 3]);
            let d = d.map(|c| c / len);
            let mut t = MAX_DISTANCE;
            if d[1] < 0.0 {
                t = t.min(FLOOR_Y / d[1]);
            }
            ends.push(d.map(|c| c * t));
        }
    }
    ends
}

fn plane_is_hidden(normal: [f64; 3], displacement: f64, ends: &[[f64; 3]]) -> bool {
    let (n, d) = plane_params(normal, displacement);
    let len = dist(n, [0.0; 3]);
    let side = |p: &[f64; 3]| (n[0] * p[0] + n[1] * p[1] + n[2] * p[2]) / len - d;
    [[0.0; 3], LIGHT].iter().chain(ends).all(|p| side(p) > 0.5)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sdf::Shape;

    fn kind_counts(scene: &Scene) -> HashMap<&'static str, usize> {
        let mut m = HashMap::new();
        for o in &scene.objects {
            *m.entry(o.shape.kind()).or_insert(0) += 1;
        }
        m
    }

    #[test]
    fn per_kind_counts() {
        for n in [1, 2, 4, 16, 64] {
            let scene = Spec::per_kind(n, &[], 96).unwrap().scene().unwrap();
            assert_eq!(scene.objects.len(), 6 * n);
            let counts = kind_counts(&scene);
            for k in KINDS {
                assert_eq!(counts[k], n, "{k} with --per-kind {n}");
            }
        }
    }

    #[test]
    fn object_counts_spread_over_kinds() {
        let spec = Spec::objects(1000, &[], 1).unwrap();
        assert_eq!(spec.counts, [167, 167, 167, 167, 166, 166]);
        assert_eq!(spec.scene().unwrap().objects.len(), 1000);
        assert_eq!(Spec::objects(1, &[], 1).unwrap().counts, [1, 0, 0, 0, 0, 0]);
        let spheres = Spec::objects(10, &["sphere", "plane"], 1).unwrap();
        assert_eq!(spheres.counts, [5, 0, 0, 0, 0, 5]);
        assert_eq!(spheres.label, "gen-k10-sphere+plane-s1");
        assert_eq!(Spec::per_kind(3, &[], 7).unwrap().label, "gen-pk3-s7");
    }

    #[test]
    fn bad_specs_are_refused() {
        let msg = |r: Result<Spec>| r.unwrap_err().to_string();
        assert!(msg(Spec::per_kind(0, &[], 1)).contains("--per-kind"));
        assert!(msg(Spec::objects(0, &[], 1)).contains("--objects"));
        assert!(msg(Spec::objects(MAX_OBJECTS + 1, &[], 1)).contains("at most"));
        assert!(msg(Spec::objects(5, &["cube"], 1)).contains("--kinds: unknown kind \"cube\""));
    }

    #[test]
    fn deterministic_for_a_seed() {
        let a = Spec::per_kind(8, &[], 5).unwrap().to_json();
        assert_eq!(a, Spec::per_kind(8, &[], 5).unwrap().to_json());
        assert_ne!(a, Spec::per_kind(8, &[], 6).unwrap().to_json());
    }

    #[test]
    fn a_quarter_in_view_the_rest_hidden() {
        let scene = Spec::per_kind(16, &[], 96).unwrap().scene().unwrap();
        let (mut seen, mut hidden) = (0, 0);
        for o in &scene.objects {
            let Some(r) = o.shape.bounding_radius() else { continue };
            let p = o.position.to_array();
            if in_view(p, r) {
                seen += 1;
            } else {
                assert!(never_seen(p, r), "{o:?} is neither in view nor hidden");
                hidden += 1;
            }
        }
        // 5 of 16 per bounded kind, as in bench96.
        assert_eq!((seen, hidden), (25, 55));
        let ends = ray_ends();
        let planes: Vec<_> = scene
            .objects
            .iter()
            .filter_map(|o| match &o.shape {
                Shape::Plane(p) => Some(p.clone()),
                _ => None,
            })
            .collect();
        let hidden_planes = planes.iter().filter(|p| plane_is_hidden(p.normal.to_array(), p.displacement, &ends));
        // All but the floor and the back wall.
        assert_eq!(hidden_planes.count(), 14);
    }

    #[test]
    fn scales_to_large_counts() {
        // Generation is linear (hash grid); 100,000 takes well under a second
        // in release builds, but the test keeps to 20,000 for debug runs.
        let spec = Spec::objects(20_000, &[], 3).unwrap();
        let scene = spec.scene().unwrap();
        assert_eq!(scene.objects.len(), 20_000);
        let counts = kind_counts(&scene);
        assert!(KINDS.iter().all(|k| counts[k] >= 3333), "{counts:?}");
        // Every bounded object is either wholly in view or never seen.
        for o in &scene.objects {
            if let Some(r) = o.shape.bounding_radius() {
                let p = o.position.to_array();
                assert!(in_view(p, r) || never_seen(p, r), "{o:?}");
            }
        }
    }
}
