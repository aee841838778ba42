//! A bounding volume hierarchy over the bounding balls of a scene's objects.
//!
//! Culling asks, for every packet of rays, which objects some ray can reach.
//! Asked of each object in turn that costs a ray–ball test per object and
//! march, which for 10,000 objects is most of the render. The hierarchy
//! groups nearby objects under axis-aligned boxes: a packet that misses a
//! box skips everything under it, so a query costs about the logarithm of
//! the object count plus the objects actually reached.
//!
//! Built once per render, top down, by the surface area heuristic: a node's
//! objects are split where the two sides' box areas, each times its object
//! count, sum least (a packet's rays meet a box about in proportion to its
//! area), over 16 bins of the centres along each axis; leaves hold up to
//! [`Bvh::LEAF`] objects. Median splits of the widest axis, the first
//! build, let boxes straddle the gaps between clusters of objects (what
//! the change measured: docs/benchmarks.md, "The hierarchy split by area").
//! Traversal uses a fixed-size stack: the render loop allocates nothing.

use glam::DVec3;

/// An axis-aligned box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    pub lo: DVec3,
    pub hi: DVec3,
}

impl Aabb {
    const EMPTY: Aabb = Aabb { lo: DVec3::INFINITY, hi: DVec3::NEG_INFINITY };

    fn of_ball(center: DVec3, radius: f64) -> Aabb {
        Aabb { lo: center - DVec3::splat(radius), hi: center + DVec3::splat(radius) }
    }

    fn union(self, o: Aabb) -> Aabb {
        Aabb { lo: self.lo.min(o.lo), hi: self.hi.max(o.hi) }
    }
}

#[derive(Clone, Copy, Debug)]
struct Node {
    bounds: Aabb,
    /// A leaf: its objects are `items[start..start + count]`. Inner node
    /// (`count == 0`): its children are nodes `start` and `start + 1`.
    start: u32,
    count: u32,
}

/// The hierarchy: boxes over the items it was built from, by index.
#[derive(Clone, Debug, Default)]
pub struct Bvh {
    nodes: Vec<Node>,
    items: Vec<u32>,
}

impl Bvh {
    /// Most objects per leaf.
    pub const LEAF: usize = 4;

    /// Builds the hierarchy over balls given as (item, centre, radius).
    pub fn build(balls: &[Ball]) -> Bvh {
        let mut bvh = Bvh { nodes: Vec::with_capacity(2 * balls.len() / Self::LEAF + 1), items: Vec::new() };
        if balls.is_empty() {
            return bvh;
        }
        let mut work: Vec<Ball> = balls.to_vec();
        bvh.nodes.push(Node { bounds: Aabb::EMPTY, start: 0, count: 0 });
        bvh.split(0, &mut work, 0, 0);
        bvh.items = work.iter().map(|b| b.0).collect();
        bvh
    }

    /// Fills node `at` (at `depth` below the root) with the balls `part`
    /// (which start at `offset` in the final item order), splitting it
    /// while it holds more than a leaf.
    fn split(&mut self, at: usize, part: &mut [Ball], offset: usize, depth: usize) {
        let bounds = part.iter().fold(Aabb::EMPTY, |b, &(_, c, r)| b.union(Aabb::of_ball(c, r)));
        if part.len() <= Self::LEAF {
            self.nodes[at] = Node { bounds, start: offset as u32, count: part.len() as u32 };
            return;
        }
        // Past `SAH_DEPTH` levels (clusters within clusters: each split may
        // peel off a few objects), median splits bound the depth.
        let centres = part.iter().fold(Aabb::EMPTY, |b, &(_, c, _)| b.union(Aabb::of_ball(c, 0.0)));
        let mid = if depth < SAH_DEPTH { sah_split(part, &centres) } else { None }
            .unwrap_or_else(|| median_split(part, &centres));
        let first = self.nodes.len();
        self.nodes[at] = Node { bounds, start: first as u32, count: 0 };
        self.nodes.push(Node { bounds: Aabb::EMPTY, start: 0, count: 0 });
        self.nodes.push(Node { bounds: Aabb::EMPTY, start: 0, count: 0 });
        let (left, right) = part.split_at_mut(mid);
        self.split(first, left, offset, depth + 1);
        self.split(first + 1, right, offset + mid, depth + 1);
    }

    /// Calls `leaf` with every item under a box that `reaches` accepts
    /// (and all of whose ancestors it accepts).
    #[inline(always)]
    pub fn visit(&self, mut reaches: impl FnMut(&Aabb) -> bool, mut leaf: impl FnMut(u32)) {
        depth_first(
            &self.nodes,
            &self.items,
            &mut (),
            #[inline(always)]
            |_, node| reaches(&node.bounds),
            #[inline(always)]
            |_, item| leaf(item),
            "bounding volume hierarchy",
        );
    }
}

/// An object as the build sees it: (item, centre, radius).
type Ball = (u32, DVec3, f64);

/// Levels split by area; deeper ones are split at the median (see
/// [`Bvh::split`]), so that the depth stays within the traversal's stack.
const SAH_DEPTH: usize = 32;

/// Splits `part` at its middle along the widest axis of its `centres`' box;
/// returns the size of the first half.
fn median_split(part: &mut [Ball], centres: &Aabb) -> usize {
    let axis = widest(centres.hi - centres.lo);
    let mid = part.len() / 2;
    part.select_nth_unstable_by(mid, |a, b| a.1[axis].total_cmp(&b.1[axis]));
    mid
}

fn widest(extent: DVec3) -> usize {
    if extent.x >= extent.y && extent.x >= extent.z {
        0
    } else if extent.y >= extent.z {
        1
    } else {
        2
    }
}

/// Which of `bins` equal slices of `centres` along `axis` holds `c`.
fn bin_of(c: DVec3, centres: &Aabb, axis: usize, bins: usize) -> usize {
    let at = (c[axis] - centres.lo[axis]) / (centres.hi[axis] - centres.lo[axis]);
    ((at * bins as f64) as usize).min(bins - 1)
}

/// Half the surface area of a box (0 for an empty one).
fn half_area(b: &Aabb) -> f64 {
    let e = (b.hi - b.lo).max(DVec3::ZERO);
    e.x * e.y + e.y * e.z + e.z * e.x
}

/// The binned surface-area split of `part`: the plane, among `BINS - 1`
/// along each axis of the centres' box, that minimizes the summed area
/// times object count of the two sides. Partitions `part` and returns the
/// size of the first side, or `None` if every centre is in one bin.
/// `centres` is the box of the centres.
fn sah_split(part: &mut [Ball], centres: &Aabb) -> Option<usize> {
    const BINS: usize = 16;
    let extent = centres.hi - centres.lo;
    let mut best: Option<(f64, usize, usize)> = None;
    for axis in 0..3 {
        if extent[axis] <= 0.0 {
            continue;
        }
        let mut boxes = [Aabb::EMPTY; BINS];
        let mut counts = [0usize; BINS];
        for &(_, c, r) in part.iter() {
            let i = bin_of(c, centres, axis, BINS);
            boxes[i] = boxes[i].union(Aabb::of_ball(c, r));
            counts[i] += 1;
        }
        // Area times count of the left side for splits after bin i.
        let mut left = [0.0; BINS];
        let (mut b, mut n) = (Aabb::EMPTY, 0);
        for i in 0..BINS - 1 {
            b = b.union(boxes[i]);
            n += counts[i];
            left[i] = half_area(&b) * n as f64;
        }
        let (mut b, mut n) = (Aabb::EMPTY, 0);
        for i in (1..BINS).rev() {
            b = b.union(boxes[i]);
            n += counts[i];
            let count_left = part.len() - n;
            if count_left == 0 || n == 0 {
                continue;
            }
            let cost = left[i - 1] + half_area(&b) * n as f64;
            if best.is_none_or(|(c, _, _)| cost < c) {
                best = Some((cost, axis, i));
            }
        }
    }
    let (_, axis, split) = best?;
    let mut first = 0;
    for i in 0..part.len() {
        if bin_of(part[i].1, centres, axis, BINS) < split {
            part.swap(i, first);
            first += 1;
        }
    }
    (first > 0 && first < part.len()).then_some(first)
}

impl Linked for Node {
    #[inline(always)]
    fn link(&self) -> (u32, u32) {
        (self.start, self.count)
    }
}

/// A node of a binary tree laid out as [`Bvh`]'s (and
/// [`PlaneTree`](crate::planes::PlaneTree)'s): `(start, count)`, a leaf of
/// the items `items[start..start + count]` or, with `count == 0`, an inner
/// node whose children are nodes `start` and `start + 1`.
pub(crate) trait Linked {
    fn link(&self) -> (u32, u32);
}

/// Depth bound of the traversal stack (which holds at most one node more
/// than the tree is deep): area splits for [`SAH_DEPTH`] levels, then
/// median splits, which add log2(n / leaf size) + 1, far below this for any
/// scene that fits in memory.
const STACK: usize = 64;

/// Calls `leaf` with every item under a node that `accept` takes (and all
/// of whose ancestors it takes), depth first from node 0, both with
/// `state` (so that `leaf` may tighten `accept`). A fixed-size stack: no
/// allocation. `what` names the tree in the message if it is too deep.
#[inline(always)]
pub(crate) fn depth_first<N: Linked, S>(
    nodes: &[N],
    items: &[u32],
    state: &mut S,
    mut accept: impl FnMut(&mut S, &N) -> bool,
    mut leaf: impl FnMut(&mut S, u32),
    what: &str,
) {
    if nodes.is_empty() {
        return;
    }
    let mut stack = [0u32; STACK];
    let mut top = 1;
    while top > 0 {
        top -= 1;
        let node = &nodes[stack[top] as usize];
        if !accept(state, node) {
            continue;
        }
        let (start, count) = node.link();
        if count > 0 {
            for &item in &items[start as usize..(start + count) as usize] {
                leaf(state, item);
            }
        } else {
            assert!(top + 2 <= STACK, "{what} deeper than {STACK}");
            stack[top] = start + 1;
            stack[top + 1] = start;
            top += 2;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    fn balls(n: usize, seed: u64) -> Vec<(u32, DVec3, f64)> {
        let mut rng = Rng::new(seed);
        let mut u = || rng.next_f64() * 2.0 - 1.0;
        (0..n as u32).map(|i| (i, DVec3::new(u() * 50.0, u() * 50.0, u() * 50.0), 0.1 + u().abs() * 3.0)).collect()
    }

    /// Every item is in exactly one leaf, and every box holds its items.
    #[test]
    fn leaves_cover_every_ball_once() {
        for n in [0, 1, 3, 4, 5, 97, 1000] {
            let b = balls(n, n as u64);
            let bvh = Bvh::build(&b);
            let mut seen = vec![0; n];
            bvh.visit(|_| true, |i| seen[i as usize] += 1);
            assert!(seen.iter().all(|&s| s == 1), "n = {n}");
            for node in &bvh.nodes {
                let items = if node.count > 0 {
                    bvh.items[node.start as usize..(node.start + node.count) as usize].to_vec()
                } else {
                    continue;
                };
                for i in items {
                    let (_, c, r) = b[i as usize];
                    let ball = Aabb::of_ball(c, r);
                    assert!(node.bounds.lo.cmple(ball.lo).all() && node.bounds.hi.cmpge(ball.hi).all());
                }
            }
        }
    }

    /// Two clusters, 90 objects and 10 far away: the median split put 40 of
    /// the first with the 10 under one box as wide as the scene; the area
    /// split gives each cluster a box of its own.
    #[test]
    fn area_splits_keep_clusters_apart() {
        let mut b = balls(100, 3);
        for (i, ball) in b.iter_mut().enumerate() {
            ball.1 = ball.1 * 0.1 + if i < 90 { DVec3::ZERO } else { DVec3::splat(1000.0) };
            ball.2 = 0.1;
        }
        let bvh = Bvh::build(&b);
        let root = bvh.nodes[0];
        assert_eq!(root.count, 0, "the root is split");
        for child in [root.start, root.start + 1] {
            let e = bvh.nodes[child as usize].bounds;
            assert!((e.hi - e.lo).max_element() < 20.0, "child {child} spans {:?}", e.hi - e.lo);
        }
    }

    /// Centres at x = 2^i: each area split peels off a few objects, and the
    /// median splits below [`SAH_DEPTH`] keep the depth within the stack.
    #[test]
    fn depth_stays_within_the_stack() {
        let b: Vec<Ball> = (0..400u32).map(|i| (i, DVec3::new(2f64.powi(i as i32), 0.0, 0.0), 0.5)).collect();
        let bvh = Bvh::build(&b);
        let mut seen = vec![0; b.len()];
        bvh.visit(|_| true, |i| seen[i as usize] += 1);
        assert!(seen.iter().all(|&s| s == 1));
    }

    /// Centres at ±2^k (k = 0..199, one on each side): each area split peels off a few of the farthest,
    /// from one end or the other, so the chain of what is left runs down
    /// through left and right children alike. From [`SAH_DEPTH`] levels
    /// down, every split must be at the median, which holds only if both
    /// child calls pass the depth on (a wrong depth on either side lets
    /// that side peel on).
    #[test]
    fn splits_past_the_area_depth_are_at_the_median() {
        let b: Vec<Ball> = (0..400u32)
            .map(|i| {
                let x = 2f64.powi((i / 2) as i32);
                (i, DVec3::new(if i % 2 == 0 { x } else { -x }, 0.0, 0.0), 0.5)
            })
            .collect();
        let bvh = Bvh::build(&b);
        fn size(bvh: &Bvh, at: u32) -> u32 {
            let node = bvh.nodes[at as usize];
            if node.count > 0 { node.count } else { size(bvh, node.start) + size(bvh, node.start + 1) }
        }
        // Inner nodes at or past the area depth, as left and as right children.
        let mut deep = [0; 2];
        let mut stack = vec![(0u32, 0usize, 0usize)];
        while let Some((at, depth, side)) = stack.pop() {
            let node = bvh.nodes[at as usize];
            if node.count > 0 {
                continue;
            }
            if depth >= SAH_DEPTH {
                deep[side] += 1;
                let (left, all) = (size(&bvh, node.start), size(&bvh, at));
                assert_eq!(left, all / 2, "node {at} at depth {depth} split {left} of {all}");
            }
            stack.extend([(node.start, depth + 1, 0), (node.start + 1, depth + 1, 1)]);
        }
        assert!(deep.iter().all(|&d| d > 0), "inner nodes past the area depth, left and right: {deep:?}");
    }

    /// A median split halves along the axis the centres spread over most,
    /// here y (x spans 1, y spans 10), even where x has the larger values.
    #[test]
    fn a_median_split_halves_the_widest_axis() {
        let mut b: Vec<Ball> =
            (0..10u32).map(|i| (i, DVec3::new(100.0 + (i % 2) as f64, (i * 7 % 10) as f64 + 0.5, 0.0), 0.1)).collect();
        let centres = b.iter().fold(Aabb::EMPTY, |a, &(_, c, _)| a.union(Aabb::of_ball(c, 0.0)));
        assert_eq!(median_split(&mut b, &centres), 5);
        let below = b[..5].iter().map(|x| x.1.y).fold(f64::MIN, f64::max);
        let above = b[5..].iter().map(|x| x.1.y).fold(f64::MAX, f64::min);
        assert!(below < above, "the halves overlap along y: {below} >= {above}");
    }

    /// The widest axis, the first of equals on a tie.
    #[test]
    fn the_widest_axis_is_the_longest_extent() {
        for (x, y, z, axis) in [
            (3.0, 1.0, 2.0, 0),
            (1.0, 3.0, 2.0, 1),
            (1.0, 2.0, 3.0, 2),
            (3.0, 1.0, 4.0, 2),
            (3.0, 4.0, 1.0, 1),
            (2.0, 2.0, 1.0, 0),
            (2.0, 1.0, 2.0, 0),
            (1.0, 2.0, 2.0, 1),
        ] {
            assert_eq!(widest(DVec3::new(x, y, z)), axis, "extent ({x}, {y}, {z})");
        }
    }

    /// Bins are equal slices of the centres' box from its low side, the
    /// last one closed; areas are those of the box's faces.
    #[test]
    fn bins_slice_the_centres_box_and_areas_are_half_the_surface() {
        let centres = Aabb { lo: DVec3::splat(10.0), hi: DVec3::new(20.0, 30.0, 50.0) };
        for (x, bin) in [(10.0, 0), (11.5, 1), (15.0, 5), (19.99, 9), (20.0, 9)] {
            assert_eq!(bin_of(DVec3::new(x, 0.0, 0.0), &centres, 0, 10), bin, "x = {x}");
        }
        assert_eq!(bin_of(DVec3::new(0.0, 0.0, 30.0), &centres, 2, 10), 5);
        let b = Aabb { lo: DVec3::new(-1.0, 1.0, 2.0), hi: DVec3::new(1.0, 4.0, 7.0) };
        assert_eq!(half_area(&b), 2.0 * 3.0 + 3.0 * 5.0 + 5.0 * 2.0);
        assert_eq!(half_area(&Aabb::EMPTY), 0.0);
    }

    /// Small balls evenly along x: the cheapest area split is at the middle
    /// (peeling a few off an end would leave one side as long as the whole),
    /// on either side of the origin.
    #[test]
    fn an_area_split_of_an_even_row_is_at_its_middle() {
        for from in [0.5, -64.5] {
            let mut b: Vec<Ball> = (0..64u32).map(|i| (i, DVec3::new(from + i as f64, 0.0, 0.0), 0.1)).collect();
            let centres = b.iter().fold(Aabb::EMPTY, |a, &(_, c, _)| a.union(Aabb::of_ball(c, 0.0)));
            assert_eq!(sah_split(&mut b, &centres), Some(32), "from {from}");
            assert!(b[..32].iter().all(|x| x.0 < 32), "the first side holds the low half");
        }
    }

    /// A query visits exactly the balls whose box it accepts, here those
    /// overlapping a region, and prunes the rest.
    #[test]
    fn queries_find_what_a_scan_finds() {
        let b = balls(2000, 7);
        let bvh = Bvh::build(&b);
        let region = Aabb { lo: DVec3::new(-10.0, -5.0, -20.0), hi: DVec3::new(5.0, 8.0, 0.0) };
        let overlaps = |a: &Aabb| a.lo.cmple(region.hi).all() && a.hi.cmpge(region.lo).all();
        let mut tested = 0;
        let mut found = Vec::new();
        bvh.visit(
            |a| {
                tested += 1;
                overlaps(a)
            },
            |i| {
                let (_, c, r) = b[i as usize];
                if overlaps(&Aabb::of_ball(c, r)) {
                    found.push(i);
                }
            },
        );
        found.sort();
        let scan: Vec<u32> = b.iter().filter(|(_, c, r)| overlaps(&Aabb::of_ball(*c, *r))).map(|x| x.0).collect();
        assert_eq!(found, scan);
        assert!(tested < bvh.nodes.len() / 2, "{tested} of {} boxes tested", bvh.nodes.len());
    }
}
