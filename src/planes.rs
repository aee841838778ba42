//! A hierarchy over a scene's planes, for scenes with many of them.
//!
//! A plane is a half-space, unbounded: no ball or box holds it, so the
//! [bounding volume hierarchy](crate::bvh) cannot cull it, and a packet of
//! rays tested every plane of the scene, one by one, for the few its
//! segments come near. At 100,000 generated objects (16,666 planes) that
//! scan was most of the render's time. Planes with *similar normals* can be
//! bounded together instead. For planes `nᵢ · p − oᵢ` and any vector `c`
//! and point `q`,
//!
//! ```text
//! nᵢ · p − oᵢ = c · (p − q) + (nᵢ − c) · (p − q) − (oᵢ − nᵢ · q)
//!             ≥ c · (p − q) − s · |p − q| − h
//! ```
//!
//! where `s` is, per component, the largest `|nᵢ − c|` of the group, `|·|`
//! is taken per component, and `h` is the largest `oᵢ − nᵢ · q`. So a group
//! is bounded below by one plane, `c`, tilted away by its normals' spread
//! around `q`, and a packet whose segments' box lies above that bound (by
//! the culling margin) skips the whole group ([`Group::lowest_in`]).
//!
//! The groups nest: median splits along the widest of the normals'
//! components (scaled by a length, so that they weigh like offsets) and
//! the offsets, leaves of up to [`PlaneTree::LEAF`] planes. `q` is the
//! point of a group's middle plane nearest a given point (the camera),
//! where rays start. Traversal is the hierarchy's own ([`depth_first`]):
//! the render loop allocates nothing.
//!
//! (Asked at every step of a march instead, for the planes that step can
//! reach, the tree cut the distance evaluations of a 100,000-object render
//! 27-fold but visited about 200 groups a step and took longer at 10,000
//! objects: docs/benchmarks.md.)

use crate::bvh::{Linked, depth_first};
use glam::DVec3;

/// One plane as the tree takes it: an item index and `normal · p − offset`
/// (world frame).
#[derive(Clone, Copy, Debug)]
pub struct HalfSpace {
    pub item: u32,
    pub normal: DVec3,
    pub offset: f64,
}

impl HalfSpace {
    fn distance(&self, p: DVec3) -> f64 {
        self.normal.dot(p) - self.offset
    }
}

/// The planes that wall in `eye`: of those with `eye` on their positive
/// side, the ones first met along rays from `eye` in `DIRECTIONS` directions
/// spread evenly over the sphere, the `most` met most often (all of them
/// when there are at most `most`).
///
/// Why: a ray that starts on the positive side of a plane and heads toward
/// it cannot march past it (the scene's distance is at most the plane's,
/// which falls to zero where the ray crosses it), so a packet's segments
/// end at their first such plane, and the objects beyond it are not its
/// candidates. The walls around the camera are the planes camera rays,
/// and the shadow and reflection rays from what they hit, most often end
/// at. Any subset would be correct; these are the ones worth testing.
pub fn walls(planes: &[HalfSpace], eye: DVec3, most: usize) -> Vec<HalfSpace> {
    let facing: Vec<HalfSpace> = planes.iter().copied().filter(|h| h.distance(eye) > 0.0).collect();
    if facing.len() <= most {
        return facing;
    }
    const DIRECTIONS: usize = 1024;
    // A Fibonacci sphere, directions in arrays so that the loop over them
    // vectorises: 16,666 planes take about 17 million tests.
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    let (mut xs, mut ys, mut zs) = ([0.0; DIRECTIONS], [0.0; DIRECTIONS], [0.0; DIRECTIONS]);
    for (i, ((x, y), z)) in xs.iter_mut().zip(&mut ys).zip(&mut zs).enumerate() {
        *z = 1.0 - (2 * i + 1) as f64 / DIRECTIONS as f64;
        let r = (1.0 - *z * *z).sqrt();
        let phi = golden * i as f64;
        (*x, *y) = (r * phi.cos(), r * phi.sin());
    }
    let mut first = [f64::INFINITY; DIRECTIONS];
    let mut which = [u32::MAX; DIRECTIONS];
    for (k, h) in facing.iter().enumerate() {
        let height = h.distance(eye);
        let n = h.normal;
        let slots = first.iter_mut().zip(which.iter_mut());
        for ((first, which), ((x, y), z)) in slots.zip(xs.iter().zip(&ys).zip(&zs)) {
            // Toward the plane at rate `approach`, met at height / approach.
            let approach = -(n.x * x + n.y * y + n.z * z);
            if approach > 0.0 && height < *first * approach {
                *first = height / approach;
                *which = k as u32;
            }
        }
    }
    let mut met = vec![0u32; facing.len()];
    for &k in which.iter().filter(|&&k| k != u32::MAX) {
        met[k as usize] += 1;
    }
    let mut order: Vec<usize> = (0..facing.len()).filter(|&k| met[k] > 0).collect();
    order.sort_by_key(|&k| (std::cmp::Reverse(met[k]), k));
    order.truncate(most);
    order.into_iter().map(|k| facing[k]).collect()
}

/// A group of planes and the plane below all of them (see the module
/// text).
#[derive(Clone, Copy, Debug)]
pub struct Group {
    centre: DVec3,
    origin: DVec3,
    spread: DVec3,
    high: f64,
    /// A leaf: its planes are `items[start..start + count]`. Inner node
    /// (`count == 0`): its children are nodes `start` and `start + 1`.
    start: u32,
    count: u32,
}

impl Group {
    /// A lower bound of the distance to every plane of the group from every
    /// point of the box `centre ± half` (`half` ≥ 0; zero for a point).
    #[inline(always)]
    pub fn lowest_in(&self, centre: DVec3, half: DVec3) -> f64 {
        let r = centre - self.origin;
        // Over the box, c · (p − q) ≥ c · r − |c| · half and
        // |p − q| ≤ |r| + half, per component.
        self.centre.dot(r) - self.centre.abs().dot(half) - self.spread.dot(r.abs() + half) - self.high
    }
}

impl Linked for Group {
    #[inline(always)]
    fn link(&self) -> (u32, u32) {
        (self.start, self.count)
    }
}

/// The hierarchy: groups over the planes it was built from, by item.
#[derive(Clone, Debug, Default)]
pub struct PlaneTree {
    nodes: Vec<Group>,
    items: Vec<u32>,
}

impl PlaneTree {
    /// Most planes per leaf.
    pub const LEAF: usize = 4;

    /// Builds the tree over `planes`, with group origins chosen near `eye`;
    /// a difference of normals weighs as much as `scale` times that
    /// difference in offset when groups are split.
    pub fn build(planes: &[HalfSpace], eye: DVec3, scale: f64) -> PlaneTree {
        let mut tree = PlaneTree { nodes: Vec::with_capacity(2 * planes.len() / Self::LEAF + 1), items: Vec::new() };
        if planes.is_empty() {
            return tree;
        }
        let mut work = planes.to_vec();
        tree.nodes.push(Self::group(&work, eye));
        tree.split(0, &mut work, 0, eye, scale);
        tree.items = work.iter().map(|h| h.item).collect();
        tree
    }

    /// The bounding plane of `part` (see the module text).
    fn group(part: &[HalfSpace], eye: DVec3) -> Group {
        let lo = part.iter().fold(DVec3::INFINITY, |m, h| m.min(h.normal));
        let hi = part.iter().fold(DVec3::NEG_INFINITY, |m, h| m.max(h.normal));
        let centre = (lo + hi) * 0.5;
        let spread = (hi - lo) * 0.5;
        // The point of the middle plane c · p = mean offset nearest `eye`
        // (any point gives a bound; this one keeps |p − q| small where
        // rays are).
        let mean = part.iter().map(|h| h.offset).sum::<f64>() / part.len() as f64;
        let c2 = centre.length_squared();
        let origin = if c2 > 1e-12 { eye - centre * ((centre.dot(eye) - mean) / c2) } else { eye };
        let high = part.iter().map(|h| h.offset - h.normal.dot(origin)).fold(f64::NEG_INFINITY, f64::max);
        Group { centre, origin, spread, high, start: 0, count: 0 }
    }

    /// Fills node `at` (already bounding `part`, which starts at `offset`
    /// in the final item order), splitting it while it holds more than a
    /// leaf.
    fn split(&mut self, at: usize, part: &mut [HalfSpace], offset: usize, eye: DVec3, scale: f64) {
        if part.len() <= Self::LEAF {
            self.nodes[at].start = offset as u32;
            self.nodes[at].count = part.len() as u32;
            return;
        }
        // Coordinates of a plane: its normal (scaled) and its distance
        // from the eye; split along the widest.
        let key = |h: &HalfSpace, axis: usize| if axis < 3 { h.normal[axis] * scale } else { -h.distance(eye) };
        let width = |axis: usize| {
            let (lo, hi) = part.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), h| {
                let k = key(h, axis);
                (lo.min(k), hi.max(k))
            });
            hi - lo
        };
        let axis = (0..4).max_by(|&a, &b| width(a).total_cmp(&width(b))).unwrap_or(0);
        let mid = part.len() / 2;
        part.select_nth_unstable_by(mid, |a, b| key(a, axis).total_cmp(&key(b, axis)));
        let first = self.nodes.len();
        self.nodes[at].start = first as u32;
        let (left, right) = part.split_at_mut(mid);
        self.nodes.push(Self::group(left, eye));
        self.nodes.push(Self::group(right, eye));
        self.split(first, left, offset, eye, scale);
        self.split(first + 1, right, offset + mid, eye, scale);
    }

    /// Calls `leaf` with every plane of a group that `near` accepts (and
    /// all of whose enclosing groups it accepts), both with `state`, which
    /// `leaf` may change to tighten `near` as planes are found (groups are
    /// tried depth first).
    #[inline(always)]
    pub fn visit<S>(&self, state: &mut S, near: impl FnMut(&mut S, &Group) -> bool, leaf: impl FnMut(&mut S, u32)) {
        depth_first(&self.nodes, &self.items, state, near, leaf, "plane tree");
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// Planes like the generator's hidden ones: a few families of nearly
    /// parallel normals at scattered offsets.
    fn planes(n: usize, seed: u64) -> Vec<HalfSpace> {
        let mut rng = Rng::new(seed);
        let mut u = |a: f64, b: f64| a + (b - a) * rng.next_f64();
        (0..n as u32)
            .map(|item| {
                let normal = match item % 3 {
                    0 => DVec3::new(u(-0.3, 0.3), u(-0.3, 0.3), 1.0),
                    1 => DVec3::new(u(-0.1, 0.1), 1.0, u(-0.1, 0.1)),
                    _ => DVec3::new(u(-1.0, 1.0), u(-1.0, 1.0), u(-1.0, 1.0)),
                }
                .normalize();
                HalfSpace { item, normal, offset: u(-40.0, -4.0) }
            })
            .collect()
    }

    /// The planes under node `at`.
    fn under(tree: &PlaneTree, at: usize) -> Vec<u32> {
        let mut found = Vec::new();
        let mut todo = vec![at];
        while let Some(i) = todo.pop() {
            let g = &tree.nodes[i];
            if g.count > 0 {
                found.extend_from_slice(&tree.items[g.start as usize..(g.start + g.count) as usize]);
            } else {
                todo.extend([g.start as usize, g.start as usize + 1]);
            }
        }
        found
    }

    /// Every plane is in exactly one leaf, and every group's bound is below
    /// each of its planes at points all over (so no query can skip a plane
    /// it needs).
    #[test]
    fn groups_bound_their_planes_from_below() {
        let mut rng = Rng::new(5);
        let points: Vec<DVec3> = (0..200)
            .map(|_| DVec3::new(rng.next_f64() - 0.5, rng.next_f64() - 0.5, rng.next_f64() - 0.5) * 300.0)
            .collect();
        for n in [1, 3, 4, 5, 97, 1000] {
            let h = planes(n, n as u64);
            let tree = PlaneTree::build(&h, DVec3::new(0.0, 1.0, -3.0), 25.0);
            let mut seen = vec![0; n];
            tree.visit(&mut seen, |_, _| true, |seen, i| seen[i as usize] += 1);
            assert!(seen.iter().all(|&s| s == 1), "n = {n}");
            assert_eq!(tree.items.len(), n);
            // A plane's groups are its leaf and every node above it.
            for (at, node) in tree.nodes.iter().enumerate() {
                let under = under(&tree, at);
                for &p in &points {
                    let low = node.lowest_in(p, DVec3::ZERO);
                    for &i in &under {
                        let d = h[i as usize].distance(p);
                        assert!(low <= d + 1e-9 * (1.0 + d.abs()), "n = {n}, node {at}: {low} above {d}");
                    }
                }
            }
        }
    }

    /// A group's bound over a box is below every one of its planes at the
    /// box's corners (where a plane's least distance over a box is), for
    /// boxes small and large, near and far.
    #[test]
    fn box_bounds_are_below_every_plane_at_every_corner() {
        let h = planes(200, 3);
        let tree = PlaneTree::build(&h, DVec3::new(0.0, 1.0, -3.0), 25.0);
        let mut rng = Rng::new(9);
        for _ in 0..40 {
            let centre = DVec3::new(rng.uniform(-60.0, 60.0), rng.uniform(-60.0, 60.0), rng.uniform(-60.0, 60.0));
            let half = DVec3::new(rng.uniform(0.0, 30.0), rng.uniform(0.0, 30.0), rng.uniform(0.0, 30.0));
            for (i, g) in tree.nodes.iter().enumerate() {
                let low = g.lowest_in(centre, half);
                let under = under(&tree, i);
                for corner in 0..8 {
                    let s = DVec3::new(
                        if corner & 1 == 0 { -1.0 } else { 1.0 },
                        if corner & 2 == 0 { -1.0 } else { 1.0 },
                        if corner & 4 == 0 { -1.0 } else { 1.0 },
                    );
                    for &item in &under {
                        let d = h[item as usize].distance(centre + s * half);
                        assert!(low <= d + 1e-9 * (1.0 + d.abs()), "group {i}: {low} above {d}");
                    }
                }
            }
        }
    }

    /// A query for what is within a distance of a point finds exactly the
    /// planes a scan finds, testing fewer groups than half the planes.
    #[test]
    fn queries_find_what_a_scan_finds() {
        let h = planes(3000, 11);
        let tree = PlaneTree::build(&h, DVec3::ZERO, 25.0);
        for (p, within) in [(DVec3::new(2.0, 1.0, 5.0), 12.0), (DVec3::new(-10.0, -3.0, -2.0), 1.5)] {
            let tested = std::cell::Cell::new(0);
            let mut found = Vec::new();
            tree.visit(
                &mut found,
                |_, g| {
                    tested.set(tested.get() + 1);
                    g.lowest_in(p, DVec3::ZERO) <= within
                },
                |found, i| {
                    if h[i as usize].distance(p) <= within {
                        found.push(i);
                    }
                },
            );
            found.sort();
            let scan: Vec<u32> = h.iter().filter(|x| x.distance(p) <= within).map(|x| x.item).collect();
            assert_eq!(found, scan, "at {p}");
            let tested = tested.get();
            println!("at {p}: {} planes within {within}, {tested} of {} groups tested", found.len(), tree.nodes.len());
            assert!(tested < h.len() / 2, "{tested} groups tested at {p}: no fewer than a scan's half");
        }
    }

    /// In a room of six walls with 200 planes outside it, parallel to its
    /// walls and farther out, and 20 planes the eye is below: the walls
    /// around the eye are the room's six (every direction meets one of them
    /// first), whatever the order of the planes; with few planes, every one
    /// the eye is above.
    #[test]
    fn walls_are_the_planes_around_the_eye() {
        let eye = DVec3::new(0.5, -0.25, 1.0);
        let axes = [DVec3::X, DVec3::Y, DVec3::Z, -DVec3::X, -DVec3::Y, -DVec3::Z];
        // n · p − offset ≥ 0 inside: offset −(5 + far) puts the wall 5 + far
        // from the origin, facing in.
        let mut h: Vec<HalfSpace> = (0..206u32)
            .map(|item| {
                let far = if item < 6 { 0.0 } else { 1.0 + item as f64 * 0.1 };
                HalfSpace { item, normal: axes[item as usize % 6], offset: -(5.0 + far) }
            })
            .collect();
        // The eye is below these (they face away from it).
        h.extend((0..20u32).map(|i| HalfSpace { item: 206 + i, normal: axes[i as usize % 6], offset: 3.0 }));
        let mut rng = Rng::new(2);
        for round in 0..3 {
            let found = walls(&h, eye, 32);
            let mut items: Vec<u32> = found.iter().map(|w| w.item).collect();
            items.sort();
            assert_eq!(items, vec![0, 1, 2, 3, 4, 5], "round {round}");
            // Shuffled: the answer does not depend on the order.
            for i in (1..h.len()).rev() {
                h.swap(i, (rng.next_f64() * (i + 1) as f64) as usize % (i + 1));
            }
        }
        let few: Vec<HalfSpace> = h.iter().copied().filter(|w| w.item < 10 || w.item >= 220).collect();
        let mut items: Vec<u32> = walls(&few, eye, 32).iter().map(|w| w.item).collect();
        items.sort();
        assert_eq!(items, vec![0, 1, 2, 3, 4, 5, 6, 7, 8, 9]);
    }
}
