use super::Sdf;
use crate::real::{Mask, Real, ln, power};
use crate::vector::Vec3;

/// The Mandelbulb fractal at unit scale (it fits in a ball of radius
/// 2^(1/(n−1)), 1.104 for power n = 8, see [`Mandelbulb::bound_radius`]),
/// with its polar axis along local y.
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
    /// Beyond bound_radius() + this margin the distance to the bounding ball
    /// is used instead of the estimator, which overestimates far away (for a
    /// point at r > bailout it returns 0.5·r·ln r, more than the distance
    /// r − 1.1 to the power-8 bulb once r ≳ 4.4).
    pub const BOUND_MARGIN: f64 = 1.0;

    /// Radius of a ball around the centre that holds the whole set: with
    /// R = 2^(1/(n−1)), a point c with |c| > R has |z₂| ≥ |c|ⁿ − |c| =
    /// |c|(|c|ⁿ⁻¹ − 1) > |c|, and by induction its orbit grows without
    /// bound, so it is not in the set.
    ///
    /// Looked up for whole powers: the estimate needs it at every
    /// evaluation, where a `powf` each was 4% of a Mandelbulb render.
    pub fn bound_radius(&self) -> f64 {
        static WHOLE: std::sync::LazyLock<[f64; 65]> =
            std::sync::LazyLock::new(|| std::array::from_fn(|k| 2f64.powf(1.0 / (k as f64 - 1.0))));
        match self.whole_power() {
            Some(k) => WHOLE[k as usize],
            None => 2f64.powf(1.0 / (self.power - 1.0)),
        }
    }

    /// The power as a whole number, when it is one (8 by default, and in
    /// every scene so far): the iteration then needs no angle, since
    /// cos nθ + i·sin nθ = (cos θ + i·sin θ)ⁿ, the same function without
    /// acos, atan2, sin and cos, which on SIMD lanes are scalar libm calls
    /// made one lane at a time (84% of a Mandelbulb scene's time with them).
    pub fn whole_power(&self) -> Option<u32> {
        (self.power.fract() == 0.0 && (1.0..=64.0).contains(&self.power)).then_some(self.power as u32)
    }
}

/// (c + i·s)ᵏ by squaring (three squarings for k = 8): for a unit complex
/// number (cos α, sin α), (cos kα, sin kα).
#[inline(always)]
fn unit_power<R: Real>(c: R, s: R, k: u32) -> (R, R) {
    let mul = |(a, b): (R, R), (x, y): (R, R)| (a * x - b * y, a * y + b * x);
    let mut base = (c, s);
    let mut k = k;
    while k & 1 == 0 {
        base = mul(base, base);
        k >>= 1;
    }
    let mut result = base;
    k >>= 1;
    while k > 0 {
        base = mul(base, base);
        if k & 1 == 1 {
            result = mul(result, base);
        }
        k >>= 1;
    }
    result
}

/// xᵏ by squaring, bit by bit from the lowest, as [`power`] does lane by
/// lane: the same products in the same order, so the same result.
#[inline(always)]
fn whole_power_of<R: Real>(x: R, k: u32) -> R {
    let mut result = R::of(1.0);
    let mut base = x;
    let mut k = k;
    while k > 0 {
        if k & 1 == 1 {
            result *= base;
        }
        base = base * base;
        k >>= 1;
    }
    result
}

impl Default for Mandelbulb {
    fn default() -> Self {
        Mandelbulb { power: Self::DEFAULT_POWER, iterations: Self::DEFAULT_ITERATIONS, bailout: Self::DEFAULT_BAILOUT }
    }
}

impl Sdf for Mandelbulb {
    #[inline(always)]
    fn distance<R: Real>(&self, p: Vec3<R>) -> R {
        self.estimate(p, self.whole_power())
    }
}

impl Mandelbulb {
    /// zᵏ in the bulb's spherical sense, r^k·(sin kθ cos kφ, cos kθ,
    /// sin kθ sin kφ), for a whole power k, without angles and without
    /// normalising z: with ρ the distance from the polar axis,
    /// (y + iρ)ᵏ = rᵏ(cos kθ + i·sin kθ) and (x + iz)ᵏ = ρᵏ(cos kφ + i·sin kφ),
    /// so the result is (Im A · Re B / ρᵏ, Re A, Im A · Im B / ρᵏ) for A and B
    /// those powers. (x, z) is first scaled by a power of two s near 1/ρ
    /// (from ρ²'s exponent, [`Real::root_scale`]: no square root on that
    /// path, and exact), so that B and (sρ)ᵏ neither underflow nor overflow
    /// for a point near the axis. Only ρ's square root and one division are
    /// left, off each other's path: an iteration's chain of dependent
    /// operations is about a quarter shorter than with cos θ = y/r,
    /// sin θ = ρ/r, cos φ = x/ρ, sin φ = z/ρ (four divisions after the square
    /// roots), and the bulb's iteration is bound by that chain's latency.
    #[inline(always)]
    fn whole_step<R: Real>(z: Vec3<R>, k: u32) -> Vec3<R> {
        let zero = R::of(0.0);
        let rho2 = z.x.sq() + z.z.sq();
        let rho = rho2.sqrt();
        let (a_re, a_im) = unit_power(z.y, rho, k);
        let s = rho2.root_scale();
        let (b_re, b_im) = unit_power(z.x * s, z.z * s, k);
        // (sρ)ᵏ: from (sρ)² = s²ρ² for even k (no square root; ρ²·s, then ·s:
        // s² alone overflows f32 for a subnormal ρ²).
        let rho_k = if k.is_multiple_of(2) { whole_power_of(rho2 * s * s, k / 2) } else { whole_power_of(rho * s, k) };
        // On the axis (ρ = 0) sin kθ = 0: the point stays on it. (φ is
        // then undefined; A's imaginary part is exactly 0.)
        let off_axis = rho2.gt(zero);
        let inv = R::select(off_axis, R::of(1.0) / R::select(off_axis, rho_k, R::of(1.0)), zero);
        Vec3::new(a_im * (b_re * inv), a_re, a_im * (b_im * inv))
    }

    /// The distance estimate at `p`, iterating without angles when given
    /// the power as a whole number `whole`, with them otherwise.
    #[inline(always)]
    fn estimate<R: Real>(&self, p: Vec3<R>, whole: Option<u32>) -> R {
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
            let r_pow = match whole {
                // The same products as `power` makes for lanes of one whole exponent, without
                // its per-bit floor, compares and selects.
                Some(k) => whole_power_of(r, k - 1),
                None => power(r, n - one),
            };
            let new_z = match whole {
                Some(k) => Self::whole_step(z, k),
                None => {
                    // clamp also maps the 0/0 of z = 0 to a finite angle.
                    let cos_theta = (z.y / r).clamp(-one, one);
                    let theta = cos_theta.acos() * n;
                    let phi = z.z.atan2(z.x) * n;
                    let (sin_nt, cos_nt, sin_np, cos_np) = (theta.sin(), theta.cos(), phi.sin(), phi.cos());
                    Vec3::new(sin_nt * cos_np, cos_nt, sin_nt * sin_np) * (r_pow * r)
                }
            };
            let new_dr = n * r_pow * dr + one;
            z = Vec3::select(active, new_z + p, z);
            dr = R::select(active, new_dr, dr);
            r = z.length();
            active = active & r.le(bailout);
        }
        let r = r.max(R::of(1e-30));
        let estimate = R::of(0.5) * ln(r) * r / dr;
        let to_bound = p.length() - R::of(self.bound_radius());
        R::select(to_bound.gt(R::of(Self::BOUND_MARGIN)), to_bound, estimate)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sdf::test_support::*;

    #[test]
    fn whole_powers_are_the_products_power_makes() {
        for k in [0, 1, 2, 7, 8, 31] {
            for x in [0.0f64, 1e-3, 0.7, 1.0, 1.3, 2.0] {
                assert_eq!(whole_power_of(x, k).to_bits(), power(x, k as f64).to_bits(), "{x}^{k}");
                assert_eq!(whole_power_of(x as f32, k).to_bits(), power(x as f32, k as f32).to_bits(), "{x}^{k} f32");
            }
        }
    }

    #[test]
    fn the_bound_radius_is_the_formulas() {
        for k in 2..=32 {
            let m = Mandelbulb { power: k as f64, ..Mandelbulb::default() };
            assert_eq!(m.bound_radius(), 2f64.powf(1.0 / (k as f64 - 1.0)), "power {k}");
        }
        let m = Mandelbulb { power: 7.5, ..Mandelbulb::default() };
        assert_eq!(m.bound_radius(), 2f64.powf(1.0 / 6.5));
    }

    /// The textbook estimator, written here on its own in plain f64: iterate
    /// z ← zⁿ + p in spherical form while |z| ≤ bailout, with the running
    /// derivative dr ← n·|z|ⁿ⁻¹·dr + 1, and return ½·ln r·r/dr.
    fn textbook(m: &Mandelbulb, p: [f64; 3]) -> f64 {
        let (mut z, mut dr) = (p, 1.0);
        let mut r = (z[0] * z[0] + z[1] * z[1] + z[2] * z[2]).sqrt();
        for _ in 0..m.iterations {
            if r > m.bailout {
                break;
            }
            let (theta, phi) = ((z[1] / r).clamp(-1.0, 1.0).acos() * m.power, z[2].atan2(z[0]) * m.power);
            dr = m.power * r.powf(m.power - 1.0) * dr + 1.0;
            let rn = r.powf(m.power);
            z = [rn * theta.sin() * phi.cos() + p[0], rn * theta.cos() + p[1], rn * theta.sin() * phi.sin() + p[2]];
            r = (z[0] * z[0] + z[1] * z[1] + z[2] * z[2]).sqrt();
        }
        0.5 * r.ln() * r / dr
    }

    /// Inside the bound's margin the distance is the textbook estimator's,
    /// for a whole and a fractional power, at points that escape after a few
    /// iterations and at points that never do.
    #[test]
    fn the_estimate_is_the_textbook_one() {
        for power in [8.0, 7.5] {
            let m = Mandelbulb { power, ..Mandelbulb::default() };
            for p in [[0.3, 0.8, 0.2], [1.0, 0.1, -0.4], [0.05, 0.02, 0.01], [-0.6, -0.5, 0.7], [0.0, 1.1, 0.0]] {
                let (ours, theirs) = (d(&m, p[0], p[1], p[2]), textbook(&m, p));
                assert!(
                    (ours - theirs).abs() <= 1e-9 * theirs.abs().max(1e-3),
                    "power {power} at {p:?}: {ours}, {theirs}"
                );
            }
        }
    }

    #[test]
    fn outside_inside_and_far() {
        let s = Mandelbulb::default();
        // Far away: the bounding ball.
        close(d(&s, 0.0, 0.0, 10.0), 10.0 - 2f64.powf(1.0 / 7.0));
        // The origin is in the set (z stays 0): distance ≤ 0.
        assert!(d(&s, 0.0, 0.0, 0.0) <= 0.0);
        // Outside the bound ball but inside the margin: positive.
        assert!(d(&s, 0.0, 0.0, 1.5) > 0.0);
        assert!(d(&s, 0.0, 1.2, 0.0) > 0.0);
        // Along +x the surface is crossed between 0.5 and 1.3.
        assert!(d(&s, 0.5, 0.0, 0.0) < 0.0);
        assert!(d(&s, 1.3, 0.0, 0.0) > 0.0);
    }

    #[test]
    fn every_point_beyond_the_bound_escapes() {
        // Iterate the orbit directly (no estimator) for points just outside
        // the bound radius of several powers: all of them must escape.
        for power in [2.0, 3.0, 8.0, 12.0] {
            let s = Mandelbulb { power, ..Mandelbulb::default() };
            let radius = s.bound_radius() * 1.001;
            for i in 0..500 {
                let (a, b) = (i as f64 * 2.399_963, (i as f64 / 250.0 - 1.0).clamp(-1.0, 1.0).asin());
                let c = [radius * a.cos() * b.cos(), radius * b.sin(), radius * a.sin() * b.cos()];
                let mut z = c;
                let mut escaped = false;
                for _ in 0..200 {
                    let r = (z[0] * z[0] + z[1] * z[1] + z[2] * z[2]).sqrt();
                    if r > 1e6 {
                        escaped = true;
                        break;
                    }
                    let theta = (z[1] / r).clamp(-1.0, 1.0).acos() * power;
                    let phi = z[2].atan2(z[0]) * power;
                    let rn = r.powf(power);
                    z = [
                        rn * theta.sin() * phi.cos() + c[0],
                        rn * theta.cos() + c[1],
                        rn * theta.sin() * phi.sin() + c[2],
                    ];
                }
                assert!(escaped, "power {power}: {c:?} did not escape");
            }
        }
    }

    #[test]
    fn whole_powers_of_unit_numbers_are_the_angle_multiples() {
        for k in 1..=32 {
            for i in 0..50 {
                let a = i as f64 * 0.1357 - 3.0;
                let (c, s) = unit_power(a.cos(), a.sin(), k);
                let (want_c, want_s) = ((k as f64 * a).cos(), (k as f64 * a).sin());
                assert!((c - want_c).abs() < 1e-13 && (s - want_s).abs() < 1e-13, "k {k}, angle {a}: {c}, {s}");
            }
        }
    }

    /// The whole-power iteration (no angles) is the trigonometric one: the
    /// same estimate, to rounding, at points in, near and outside the bulb,
    /// on the polar axis and at the origin, for several powers.
    #[test]
    fn the_angle_free_iteration_is_the_trigonometric_one() {
        for power in [2.0, 3.0, 8.0, 9.0] {
            let s = Mandelbulb { power, ..Mandelbulb::default() };
            let k = s.whole_power();
            assert_eq!(k, Some(power as u32));
            let mut points = vec![(0.0, 0.0, 0.0), (0.0, 0.7, 0.0), (0.0, -0.9, 0.0), (0.0, 1.5, 0.0)];
            for i in 0..400 {
                let (a, b, r) = (i as f64 * 0.37, i as f64 * 0.11, 0.2 + (i % 40) as f64 * 0.03);
                points.push((r * a.cos() * b.cos(), r * b.sin(), r * a.sin() * b.cos()));
            }
            for (x, y, z) in points {
                let p = Vec3::new(x, y, z);
                let (u, v) = (s.estimate(p, k), s.estimate(p, None));
                assert!((u - v).abs() <= 1e-9 * (1.0 + v.abs()), "power {power} at ({x}, {y}, {z}): {u} vs {v}");
            }
        }
    }

    /// The iteration step without angles is r^k·(sin kθ cos kφ, cos kθ,
    /// sin kθ sin kφ) from libm's angles, computed in f64, also where z is
    /// so near the polar axis that ρᵏ underflows (f32 with ρ = 1e-20: ρ⁸ is
    /// 1e-160), on the axis itself (where φ is undefined and the point
    /// stays on the axis) and at z = 0.
    #[test]
    fn whole_steps_are_the_spherical_power_near_and_on_the_axis() {
        let want = |z: [f64; 3], k: u32| {
            let r = (z[0] * z[0] + z[1] * z[1] + z[2] * z[2]).sqrt();
            if r == 0.0 {
                return [0.0; 3];
            }
            // θ by atan2 (acos(y/r) rounds to 0 within 1e-8 of the axis).
            let rho = (z[0] * z[0] + z[2] * z[2]).sqrt();
            let (theta, phi) = (rho.atan2(z[1]) * k as f64, z[2].atan2(z[0]) * k as f64);
            let rk = r.powi(k as i32);
            [rk * theta.sin() * phi.cos(), rk * theta.cos(), rk * theta.sin() * phi.sin()]
        };
        // Tiny components are checked to their own size only near θ = 0
        // (just off the axis, y > 0): elsewhere a tiny sin kθ comes from kθ
        // near a multiple of π, where the reference's rounding of kθ is
        // larger than the value.
        let close = |got: [f64; 3], want: [f64; 3], tol: f64, relative: bool, what: &str| {
            let scale = want.iter().fold(0.0f64, |m, w| m.max(w.abs()));
            for i in 0..3 {
                // Each component within tol of the largest, and tiny ones
                // also to their own size (near the axis x and z are 1e-19
                // of y).
                let err = (got[i] - want[i]).abs();
                assert!(err <= tol * scale, "{what}: {got:?} vs {want:?}");
                if relative && want[i].abs() < 1e-6 * scale {
                    assert!(err <= 1e3 * tol * want[i].abs(), "{what}, component {i}: {got:?} vs {want:?}");
                }
                assert!(got[i].is_finite(), "{what}: {got:?}");
            }
        };
        for k in [2, 3, 7, 8, 9] {
            for z in [
                [0.3, -0.7, 0.4],
                [1e-20, 0.5, 2e-20],
                [-3e-12, -1.1, 1e-12],
                [0.0, 0.8, 0.0],
                [0.0, 0.0, 0.0],
                [1.2, 1e-9, -0.3],
            ] {
                let near_axis = z[1] > 0.0 && z[0].abs() + z[2].abs() < 1e-6 * z[1];
                let g = Mandelbulb::whole_step(Vec3::new(z[0], z[1], z[2]), k);
                close([g.x, g.y, g.z], want(z, k), 1e-13, near_axis, &format!("f64 k {k} at {z:?}"));
                let zf = z.map(|c| c as f32);
                let g = Mandelbulb::whole_step(Vec3::new(zf[0], zf[1], zf[2]), k);
                let w = want(zf.map(f64::from), k);
                close([g.x as f64, g.y as f64, g.z as f64], w, 1e-5, near_axis, &format!("f32 k {k} at {z:?}"));
            }
        }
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
