//! The pixels of a band of rows: tiles of one packet each, the stratified
//! samples of every pixel, and the AOVs of the ray through its centre.

use super::{Integrator, March, SceneDistance, Tally};
use crate::film::Pixel;
use crate::real::{MAX_LANES, Mask, Packet};
use crate::simd::isa;
use crate::stats::Counters;
use crate::vector::Vec3;

impl<S> Integrator<'_, S> {
    /// Renders the rows from `y0` on (`out.len() / width` of them, `width`
    /// pixels each) in tiles of [`isa::tile_shape`]`(L::LANES)` pixels, one
    /// packet each (one pixel for a scalar), and returns the work done.
    ///
    /// Each pixel averages spp × spp stratified camera samples in linear
    /// radiance; its AOVs (depth, normal, object, from the centre ray) come
    /// from the middle sample when spp is odd, and from one more unshaded
    /// ray through the centre when it is even. Steps and stalls count every
    /// ray traced for the pixel.
    #[inline(always)]
    pub fn band<L: Packet>(&self, y0: u32, width: usize, out: &mut [Pixel]) -> Counters
    where
        S: SceneDistance<L>,
    {
        let n = self.settings.spp;
        let rows = out.len() / width;
        let (tile_w, _) = isa::tile_shape(L::LANES);
        // Lane i of a packet is the pixel (x0 + dx(i), y0 + dy(i)).
        let dx = |i: usize| i % tile_w;
        let dy = |i: usize| i / tile_w;
        let ys = L::from_fn(|i| (y0 as usize + dy(i)) as f64);
        let origin = Vec3::<L>::of(self.camera.origin);
        let mut counters = Counters::default();
        let mut scratch = self.distance.scratch();
        for x0 in (0..width).step_by(tile_w) {
            let live = L::mask_from_fn(|i| x0 + dx(i) < width && dy(i) < rows);
            let xs = L::from_fn(|i| (x0 + dx(i)) as f64);
            let mut tally =
                Tally { steps: L::of(0.0), stalls: L::of(0.0), counters: Counters::default(), scratch: &mut scratch };
            let mut sum = Vec3::<L>::zero();
            let mut at_limit = L::mask_from_fn(|_| false);
            let mut aov: Option<(March<L>, Vec3<L>)> = None;
            for b in 0..n {
                for a in 0..n {
                    // The film position in f64, rounded once. Divided, not
                    // multiplied by 1/n: the middle sample of an odd n then
                    // sits exactly at the pixel centre.
                    let u = L::from_fn(|i| (x0 + dx(i)) as f64 + (a as f64 + 0.5) / n as f64);
                    let v = L::from_fn(|i| (y0 as usize + dy(i)) as f64 + (b as f64 + 0.5) / n as f64);
                    let d = self.camera.direction(u, v);
                    tally.counters.primary_rays += L::count(live);
                    let (radiance, m, normal) = self.radiance(d, live, &mut tally);
                    at_limit = at_limit | m.at_limit;
                    sum = sum + radiance;
                    if n % 2 == 1 && a == n / 2 && b == n / 2 {
                        aov = Some((m, normal));
                    }
                }
            }
            if aov.is_none() {
                // Even spp: one more ray through the pixel centres, unshaded.
                let d = self.camera.direction(xs + L::of(0.5), ys + L::of(0.5));
                tally.counters.primary_rays += L::count(live);
                let m = self.march(origin, d, live, L::of(-1.0), true, &mut tally);
                at_limit = at_limit | m.at_limit;
                let normal = if m.hit.any() {
                    let (normal, evals) = self.normals(origin + d * m.t, d, m.id, m.hit);
                    tally.counters.sdf_evals += evals;
                    normal
                } else {
                    Vec3::zero()
                };
                aov = Some((m, normal));
            }
            let (m, normal) = aov.expect("set above");
            let mean = sum * L::of(1.0 / (n * n) as f64);
            // Each packet's lanes are stored once, then read one by one: a
            // lane taken from a vector register at a time went through the
            // stack for every value and every lane, a store to load that the
            // processor cannot forward (a tenth of scene0's time, `perf`).
            let [r, g, b, depth, nx, ny, nz, id, steps, stalls] =
                [mean.x, mean.y, mean.z, m.t, normal.x, normal.y, normal.z, m.id, tally.steps, tally.stalls].map(|v| {
                    let mut lanes = [0.0; MAX_LANES];
                    v.store(&mut lanes);
                    lanes
                });
            let lanes = |mask| -> [bool; MAX_LANES] { std::array::from_fn(|i| i < L::LANES && L::mask_lane(mask, i)) };
            let (filled, hits) = (lanes(live), lanes(m.hit));
            for i in (0..L::LANES).filter(|&i| filled[i]) {
                let hit = hits[i];
                out[dy(i) * width + x0 + dx(i)] = Pixel {
                    rgb: [r[i] as f32, g[i] as f32, b[i] as f32],
                    depth: if hit { depth[i] as f32 } else { f32::INFINITY },
                    normal: if hit { [nx[i] as f32, ny[i] as f32, nz[i] as f32] } else { [0.0; 3] },
                    object_id: if hit { id[i] as f32 } else { Pixel::MISS_ID },
                    steps: steps[i] as f32,
                    stalls: stalls[i] as f32,
                };
            }
            tally.counters.steps += tally.steps.sum() as u64;
            tally.counters.stalls += tally.stalls.sum() as u64;
            tally.counters.pixels_at_step_limit += L::count(at_limit & live);
            counters += tally.counters;
        }
        self.distance.give_back(scratch);
        counters
    }
}
