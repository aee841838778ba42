//! The shading model, written once for every number type. Each formula here
//! is stated in `docs/shading.md`; change both together.

use crate::real::{Real, power};
use crate::settings::Falloff;
use crate::vector::Vec3;

/// Irradiance scale of a point light at distance `r` (before the cosine).
#[inline(always)]
pub fn falloff<R: Real>(falloff: Falloff, r: R) -> R {
    match falloff {
        Falloff::None => R::of(1.0),
        Falloff::Linear => R::of(1.0) / r,
        Falloff::Quadratic => R::of(1.0 / (4.0 * std::f64::consts::PI)) / (r * r),
    }
}

/// Phong's diffuse + specular response to one light, per unit of the
/// light's irradiance, for unit normal `n`, unit direction to the light `l`
/// and unit direction to the viewer `v`. Zero for a light behind the surface.
/// `specular: None` leaves out the specular term, which is what a
/// coefficient of 0 gives (0 · (r·v)^shininess is 0: r·v is clamped to
/// [0, 1]), without its power.
#[inline(always)]
pub fn phong<R: Real>(
    n: Vec3<R>,
    l: Vec3<R>,
    v: Vec3<R>,
    albedo: Vec3<R>,
    specular: Option<R>,
    shininess: R,
) -> Vec3<R> {
    let zero = R::of(0.0);
    let n_dot_l = n.dot(l);
    let facing = n_dot_l.gt(zero);
    let highlight = match specular {
        Some(specular) => {
            // Mirror direction of the light about n: 2(n·l)n − l.
            let r = n * (R::of(2.0) * n_dot_l) - l;
            specular * power(r.dot(v).max(zero), shininess)
        }
        None => zero,
    };
    let response = albedo * n_dot_l + Vec3::splat(highlight);
    Vec3::select(facing, response, Vec3::zero())
}

/// The tone map of 8-bit outputs: exposure, clamp to [0, 1], sRGB encoding,
/// rounding to the nearest of 256 levels. `linear` is the pixel's mean
/// radiance over its samples (samples are averaged before this, never after).
#[inline]
pub fn tone_map(linear: f32, exposure: f64) -> u8 {
    let v = ((linear as f64) * exposure).clamp(0.0, 1.0);
    let encoded = if v <= 0.003_130_8 { 12.92 * v } else { 1.055 * v.powf(1.0 / 2.4) - 0.055 };
    (encoded * 255.0).round() as u8
}

/// [`tone_map`] for one exposure, by table: the least f32 radiance of each
/// of the 255 levels above 0, found once by bisection over the floats with
/// `tone_map` itself, so that a pixel takes a binary search instead of a
/// `pow` and gets the same level (the map only rises with the radiance).
/// The formula's `pow` was 4.6% of the samples of a 2000x1000 scene0 render
/// with its PNG (`perf record`, 1 thread), about 7% of the render's time.
pub struct ToneMap {
    /// `least[k - 1]`: the least radiance that maps to level k or above.
    least: [f32; 255],
    exposure: f64,
}

impl ToneMap {
    pub fn new(exposure: f64) -> Self {
        // Non-negative finite floats are ordered as their bits; every
        // negative one maps to 0. Infinities and NaN go to the formula.
        let level = |bits: u32| tone_map(f32::from_bits(bits), exposure);
        let least = std::array::from_fn(|i| {
            let k = i as u8 + 1;
            let (mut lo, mut hi) = (0_u32, f32::MAX.to_bits());
            if level(hi) < k {
                return f32::INFINITY;
            }
            // level(lo) < k <= level(hi) (level(0) is 0).
            while hi - lo > 1 {
                let mid = lo + (hi - lo) / 2;
                if level(mid) >= k { hi = mid } else { lo = mid }
            }
            f32::from_bits(hi)
        });
        ToneMap { least, exposure }
    }

    /// The 8-bit level of a pixel's mean radiance, as [`tone_map`] gives it.
    #[inline]
    pub fn level(&self, linear: f32) -> u8 {
        if !linear.is_finite() {
            return tone_map(linear, self.exposure);
        }
        self.least.partition_point(|&t| t <= linear) as u8
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_gives_the_levels_of_the_formula() {
        for exposure in [1.0, 2.0, 0.37, 10.0, 0.0, 1e-300] {
            let table = ToneMap::new(exposure);
            // Every float in [0, 4] at a stride, and each level's edges.
            let mut probes: Vec<f32> = (0..=4.0_f32.to_bits()).step_by(997).map(f32::from_bits).collect();
            for &t in table.least.iter().filter(|t| t.is_finite()) {
                probes.extend([f32::from_bits(t.to_bits() - 1), t, f32::from_bits(t.to_bits() + 1)]);
            }
            probes.extend([-1.0, -0.0, f32::NAN, f32::INFINITY, f32::MAX, 1e-30]);
            for x in probes {
                assert_eq!(table.level(x), tone_map(x, exposure), "radiance {x:e} at exposure {exposure}");
            }
        }
    }

    #[test]
    fn phong_terms() {
        let n = Vec3::new(0.0, 1.0, 0.0);
        let albedo = Vec3::new(0.5, 0.25, 1.0);
        // Light straight above, viewer straight above: cosine 1, highlight 1.
        let c = phong(n, n, n, albedo, Some(0.5), 10.0);
        assert_eq!(c, Vec3::new(1.0, 0.75, 1.5));
        // Light behind the surface: nothing.
        let c = phong(n, -n, n, albedo, Some(0.5), 10.0);
        assert_eq!(c, Vec3::zero());
        // Light at 60° from the normal, viewer on the mirror side.
        let l = Vec3::new(3f64.sqrt() / 2.0, 0.5, 0.0);
        let v = Vec3::new(-(3f64.sqrt()) / 2.0, 0.5, 0.0);
        let c = phong(n, l, v, albedo, Some(1.0), 2.0);
        // Without the specular term: exactly a coefficient of 0.
        assert_eq!(phong(n, l, v, albedo, None, 2.0), phong(n, l, v, albedo, Some(0.0), 2.0));
        assert_ne!(phong(n, l, v, albedo, None, 2.0), c);
        assert!((c.x - (0.25 + 1.0)).abs() < 1e-12);
    }

    #[test]
    fn falloffs() {
        assert_eq!(falloff(Falloff::None, 4.0), 1.0);
        assert_eq!(falloff(Falloff::Linear, 4.0), 0.25);
        assert!((falloff(Falloff::Quadratic, 2.0) - 1.0 / (16.0 * std::f64::consts::PI)).abs() < 1e-15);
    }

    #[test]
    fn srgb_tone_map() {
        assert_eq!(tone_map(0.0, 1.0), 0);
        assert_eq!(tone_map(1.0, 1.0), 255);
        assert_eq!(tone_map(7.0, 1.0), 255);
        assert_eq!(tone_map(-1.0, 1.0), 0);
        // Linear 0.5 encodes to 0.7354 → 188.
        assert_eq!(tone_map(0.5, 1.0), 188);
        assert_eq!(tone_map(0.25, 2.0), 188);
        // The linear toe: 0.002 → 12.92·0.002·255 = 6.6 → 7.
        assert_eq!(tone_map(0.002, 1.0), 7);
    }
}
