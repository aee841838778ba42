//! Exact floating-point operation counts, with the SPHERE paper's cost
//! measure: 1 per add, subtract, multiply, divide, comparison, min, max, abs
//! and select (a blend: the paper's logical operations), 30 per square root
//! and per transcendental function (sin, cos, acos, atan2, pow, ln, tan).
//!
//! [`Counted<T>`] is a number type like `f32` or `f64` that also counts
//! every operation it performs into a per-thread counter. Because every SDF,
//! the camera and the shading are written once over [`Real`], plugging this
//! type into the same generic code counts exactly what that code executes:
//! there are no hand-placed counters to keep in step with the formulas.
//!
//! The type always exists (its tests run in every build). The cargo
//! feature `flops` makes the engines use it: the scalar engines march in
//! `Counted<f64>`/`Counted<f32>`, and the SIMD lanes count `LANES`
//! operations per vector operation (masked-off lanes included: that is the
//! work the vector unit does). A counting build is slower; its timings mean
//! nothing, so GFlop/s are computed from the time of the normal build
//! (`tools/flops` does both).
//!
//! Not counted: branches on scalar comparisons' results (control flow, not
//! arithmetic) and the per-frame setup done in `glam` (camera basis,
//! rotation matrices), which does not grow with the image.

use crate::real::{Real, Scalar};
use std::cell::Cell;
use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

/// Cost of a square root or a transcendental function.
pub const TRANSCENDENTAL: u64 = 30;

thread_local! {
    static FLOPS: Cell<u64> = const { Cell::new(0) };
}

/// Adds `n` operations to this thread's count.
#[inline(always)]
pub fn add(n: u64) {
    FLOPS.with(|c| c.set(c.get() + n));
}

/// This thread's count since the last `take`, which resets it.
pub fn take() -> u64 {
    FLOPS.with(|c| c.replace(0))
}

/// A float that counts its operations (see the module documentation).
#[derive(Clone, Copy, Debug, PartialEq, PartialOrd, Default)]
pub struct Counted<T>(pub T);

macro_rules! binop {
    ($t:ty, $tr:ident, $f:ident, $tra:ident, $fa:ident, $op:tt) => {
        impl $tr for Counted<$t> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                add(1);
                Counted(self.0 $op o.0)
            }
        }
        impl $tra for Counted<$t> {
            #[inline(always)]
            fn $fa(&mut self, o: Self) {
                *self = *self $op o;
            }
        }
    };
}

macro_rules! counted {
    ($t:ty) => {
        binop!($t, Add, add, AddAssign, add_assign, +);
        binop!($t, Sub, sub, SubAssign, sub_assign, -);
        binop!($t, Mul, mul, MulAssign, mul_assign, *);

        impl Div for Counted<$t> {
            type Output = Self;
            #[inline(always)]
            fn div(self, o: Self) -> Self {
                add(1);
                Counted(self.0 / o.0)
            }
        }

        impl Neg for Counted<$t> {
            type Output = Self;
            /// A sign flip is an exclusive or of the sign bit: one logical op.
            #[inline(always)]
            fn neg(self) -> Self {
                add(1);
                Counted(-self.0)
            }
        }

        impl Real for Counted<$t> {
            type Mask = bool;
            const UNIT_ROUNDOFF: f64 = <$t as Real>::UNIT_ROUNDOFF;
            #[inline(always)]
            fn of(v: f64) -> Self {
                Counted(<$t as Real>::of(v))
            }
            #[inline(always)]
            fn sqrt(self) -> Self {
                add(TRANSCENDENTAL);
                Counted(self.0.sqrt())
            }
            #[inline(always)]
            fn abs(self) -> Self {
                add(1);
                Counted(self.0.abs())
            }
            #[inline(always)]
            fn floor(self) -> Self {
                add(1);
                Counted(self.0.floor())
            }
            #[inline(always)]
            fn min(self, o: Self) -> Self {
                add(1);
                Counted(Real::min(self.0, o.0))
            }
            #[inline(always)]
            fn max(self, o: Self) -> Self {
                add(1);
                Counted(Real::max(self.0, o.0))
            }
            #[inline(always)]
            fn sin(self) -> Self {
                add(TRANSCENDENTAL);
                Counted(self.0.sin())
            }
            #[inline(always)]
            fn cos(self) -> Self {
                add(TRANSCENDENTAL);
                Counted(self.0.cos())
            }
            #[inline(always)]
            fn acos(self) -> Self {
                add(TRANSCENDENTAL);
                Counted(self.0.acos())
            }
            #[inline(always)]
            fn atan2(self, x: Self) -> Self {
                add(TRANSCENDENTAL);
                Counted(self.0.atan2(x.0))
            }
            #[inline(always)]
            fn powf(self, e: Self) -> Self {
                add(TRANSCENDENTAL);
                Counted(self.0.powf(e.0))
            }
            #[inline(always)]
            fn ln(self) -> Self {
                add(TRANSCENDENTAL);
                Counted(self.0.ln())
            }
            /// Bit operations and the exponent's subtraction.
            #[inline(always)]
            fn split_exponent(self) -> (Self, Self) {
                add(2);
                let (m, e) = self.0.split_exponent();
                (Counted(m), Counted(e))
            }
            /// Bit operations and a subtraction on the exponent.
            #[inline(always)]
            fn root_scale(self) -> Self {
                add(1);
                Counted(self.0.root_scale())
            }
            #[inline(always)]
            fn lt(self, o: Self) -> bool {
                add(1);
                self.0 < o.0
            }
            #[inline(always)]
            fn le(self, o: Self) -> bool {
                add(1);
                self.0 <= o.0
            }
            #[inline(always)]
            fn gt(self, o: Self) -> bool {
                add(1);
                self.0 > o.0
            }
            #[inline(always)]
            fn ge(self, o: Self) -> bool {
                add(1);
                self.0 >= o.0
            }
            #[inline(always)]
            fn select(m: bool, a: Self, b: Self) -> Self {
                add(1);
                if m { a } else { b }
            }
        }

        impl Scalar for Counted<$t> {
            #[inline(always)]
            fn to_f64(self) -> f64 {
                self.0 as f64
            }
            #[inline(always)]
            fn is_finite(self) -> bool {
                self.0.is_finite()
            }
        }

        crate::real::one_lane_packet!(
            Counted<$t>,
            |x: Counted<$t>| x.0 as f64,
            |x: f64| Counted(x as $t)
        );
    };
}

counted!(f64);
counted!(f32);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sdf::{Cuboid, Sdf, Sphere, Torus};
    use crate::vector::Vec3;

    fn count<T>(f: impl FnOnce() -> T) -> (T, u64) {
        take();
        let v = f();
        (v, take())
    }

    #[test]
    fn each_operation_costs_what_the_paper_says() {
        let (a, b) = (Counted(3.0_f64), Counted(4.0_f64));
        assert_eq!(count(|| a + b).1, 1);
        assert_eq!(count(|| a * b - a / b).1, 3);
        assert_eq!(count(|| (a * a + b * b).sqrt()).1, 2 + 1 + TRANSCENDENTAL);
        assert_eq!(count(|| Real::min(a, b).abs()).1, 2);
        assert_eq!(count(|| Counted::select(a.lt(b), a, b)).1, 2);
        assert_eq!(count(|| a.powf(b).sin()).1, 2 * TRANSCENDENTAL);
        assert_eq!(count(|| Counted::<f64>::of(2.5)).1, 0, "constants are free");
        assert_eq!(count(|| a + b).0, Counted(7.0));
    }

    /// Counts of whole SDFs, by hand from their formulas; a change to a
    /// formula changes these on purpose.
    #[test]
    fn sdf_counts_follow_the_formulas() {
        let p = Vec3::new(Counted(1.0_f64), Counted(2.0), Counted(0.5));
        // |p| − r: 3 mul + 2 add, sqrt, 1 sub.
        let (d, n) = count(|| Sphere { radius: 1.0 }.distance(p));
        assert_eq!(n, 3 + 2 + TRANSCENDENTAL + 1);
        assert!((d.0 - (1.0_f64 + 4.0 + 0.25).sqrt() + 1.0).abs() < 1e-12);
        // The counted result equals the plain one.
        let plain = Torus { ring_radius: 1.0, tube_radius: 0.25 }.distance(Vec3::new(1.0, 2.0, 0.5));
        let (counted, n) = count(|| Torus { ring_radius: 1.0, tube_radius: 0.25 }.distance(p));
        assert_eq!(counted.0, plain);
        assert!(n > 2 * TRANSCENDENTAL, "a torus takes two square roots, got {n}");
        let (_, n_box) = count(|| Cuboid { half_extents: glam::DVec3::ONE }.distance(p));
        assert!(n_box > TRANSCENDENTAL, "a box takes a square root, got {n_box}");
    }

    #[test]
    fn counts_are_per_thread() {
        take();
        add(5);
        let other = std::thread::spawn(|| {
            add(7);
            take()
        })
        .join()
        .unwrap();
        assert_eq!(other, 7);
        assert_eq!(take(), 5);
    }
}
