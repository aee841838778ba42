use super::Sdf;
use crate::real::{Mask, Real};
use crate::vector::Vec3;

/// The Mandelbulb fractal at unit scale (it fits in a ball of radius
/// [`Mandelbulb::BOUND_RADIUS`] for power 8), with its polar axis along local y.
///
/// Iteration: z ← r^n·(sin nθ cos nφ, cos nθ, sin nθ sin nφ) + p with
/// r = |z|, θ = acos(z_y / r), φ = atan2(z_z, z_x), starting at z = p, for at
/// most `iterations` steps or until r > `bailout`. Distance estimate:
/// 0.5·ln(r)·r / dr with dr ← n·r^(n−1)·dr + 1, dr₀ = 1.
#[derive(Clone, Debug, PartialEq)]
pub struct Mandelbulb {
    pub power: f64,
    pub iterations: u32,
    pub bailout: f64,
}

impl Mandelbulb {
    pub const DEFAULT_POWER: f64 = 8.0;
    pub const DEFAULT_ITERATIONS: u32 = 12;
    pub const DEFAULT_BAILOUT: f64 = 2.0;
    /// A ball that holds the power-8 bulb (its surface reaches about 1.14).
    pub const BOUND_RADIUS: f64 = 1.2;
    /// Beyond BOUND_RADIUS + this margin the distance to the bounding ball is
    /// used instead of the estimator, which overestimates far away (for a
    /// point at r > bailout it returns 0.5·r·ln r, more than r − 1.2 once
    /// r ≳ 4.4).
    pub const BOUND_MARGIN: f64 = 1.0;
}

impl Default for Mandelbulb {
    fn default() -> Self {
        Mandelbulb { power: Self::DEFAULT_POWER, iterations: Self::DEFAULT_ITERATIONS, bailout: Self::DEFAULT_BAILOUT }
    }
}

impl Sdf for Mandelbulb {
    #[inline(always)]
    fn distance<R: Real>(&self, p: Vec3<R>) -> R {
        let one = R::of(1.0);
        let n = R::of(self.power);
        let bailout = R::of(self.bailout);
        let mut z = p;
        let mut dr = one;
        let mut r = z.length();
        // Lanes still iterating; written with masks so that SIMD lanes can
        // run it together. For scalar types `any` is the bool itself.
        let mut active = r.le(bailout);
        for _ in 0..self.iterations {
            if !active.any() {
                break;
            }
            // clamp also maps the 0/0 of z = 0 to a finite angle.
            let theta = (z.y / r).clamp(-one, one).acos() * n;
            let phi = z.z.atan2(z.x) * n;
            let r_pow = r.powf(n - one);
            let new_dr = n * r_pow * dr + one;
            let zr = r_pow * r;
            let sin_theta = theta.sin();
            let new_z = Vec3::new(sin_theta * phi.cos(), theta.cos(), sin_theta * phi.sin()) * zr + p;
            z = Vec3::select(active, new_z, z);
            dr = R::select(active, new_dr, dr);
            r = z.length();
            active = active & r.le(bailout);
        }
        let r = r.max(R::of(1e-30));
        let estimate = R::of(0.5) * r.ln() * r / dr;
        let to_bound = p.length() - R::of(Self::BOUND_RADIUS);
        R::select(to_bound.gt(R::of(Self::BOUND_MARGIN)), to_bound, estimate)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sdf::test_support::*;

    #[test]
    fn outside_inside_and_far() {
        let s = Mandelbulb::default();
        // Far away: the bounding ball.
        close(d(&s, 0.0, 0.0, 10.0), 10.0 - Mandelbulb::BOUND_RADIUS);
        // The origin is in the set (z stays 0): distance ≤ 0.
        assert!(d(&s, 0.0, 0.0, 0.0) <= 0.0);
        // Just outside the bound ball but inside the margin: positive.
        assert!(d(&s, 0.0, 0.0, 1.5) > 0.0);
        // Along +x the surface is crossed between 0.5 and 1.3.
        assert!(d(&s, 0.5, 0.0, 0.0) < 0.0);
        assert!(d(&s, 1.3, 0.0, 0.0) > 0.0);
    }

    #[test]
    fn estimator_never_exceeds_distance_to_a_known_inside_point() {
        // The origin is inside the bulb, so the distance from p to the
        // surface is at most |p|; a conservative estimator must respect that.
        let s = Mandelbulb::default();
        for i in 0..200 {
            let a = i as f64 * 0.37;
            let b = i as f64 * 0.11;
            let r = 0.3 + (i as f64) * 0.02;
            let p = (r * a.cos() * b.cos(), r * b.sin(), r * a.sin() * b.cos());
            let dist = d(&s, p.0, p.1, p.2);
            assert!(dist <= r + 1e-12, "{dist} > {r} at {p:?}");
            assert!(dist.is_finite());
        }
    }
}
