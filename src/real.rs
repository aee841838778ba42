//! The number type every formula in sphere is written against.
//!
//! Each SDF, the camera and the shading model are written once, generic over
//! [`Real`], and instantiated for `f64` and `f32` here, and for SIMD lanes and
//! a flop-counting type by the engines that need them. This is the same idea
//! as Mitsuba 3's retargetable variants: the formula is the single source of
//! truth, the number type decides how it runs.
//!
//! Code that must run on many lanes at once cannot branch on a comparison, so
//! comparisons return a [`Mask`] and choices are made with [`Real::select`].
//! For the scalar types the mask is a plain `bool`.

use std::fmt::Debug;
use std::ops::{Add, AddAssign, BitAnd, BitOr, Div, Mul, MulAssign, Neg, Not, Sub, SubAssign};

/// A lane mask: the result of comparing two [`Real`] values.
pub trait Mask: Copy + BitAnd<Output = Self> + BitOr<Output = Self> + Not<Output = Self> {
    /// True if the comparison held in at least one lane.
    fn any(self) -> bool;
    /// True if the comparison held in every lane.
    fn all(self) -> bool;
}

impl Mask for bool {
    #[inline(always)]
    fn any(self) -> bool {
        self
    }
    #[inline(always)]
    fn all(self) -> bool {
        self
    }
}

/// A real number (or a bundle of lanes of them) that SDFs and shading use.
pub trait Real:
    Copy
    + Debug
    + Send
    + Sync
    + 'static
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
{
    /// The result of a comparison.
    type Mask: Mask;

    /// A constant (in every lane). Constants cost no arithmetic.
    fn of(v: f64) -> Self;

    /// A stored constant (in every lane), taken in the precision the type
    /// computes in. The same value as `of(c.wide())`, without the
    /// conversion where that is single.
    #[inline(always)]
    fn constant(c: Constant) -> Self {
        Self::of(c.wide())
    }

    /// Half the spacing of the type's floats at 1 (2^-24 for f32, 2^-53 for
    /// f64): at t the spacing is at most `2 · UNIT_ROUNDOFF · t`.
    const UNIT_ROUNDOFF: f64;

    fn sqrt(self) -> Self;
    fn abs(self) -> Self;
    /// The largest whole number not above `self`.
    fn floor(self) -> Self;
    fn min(self, other: Self) -> Self;
    fn max(self, other: Self) -> Self;
    fn sin(self) -> Self;
    fn cos(self) -> Self;
    fn acos(self) -> Self;
    /// Four-quadrant arctangent of `self / x`.
    fn atan2(self, x: Self) -> Self;
    fn powf(self, e: Self) -> Self;
    fn ln(self) -> Self;

    fn lt(self, other: Self) -> Self::Mask;
    fn le(self, other: Self) -> Self::Mask;
    fn gt(self, other: Self) -> Self::Mask;
    fn ge(self, other: Self) -> Self::Mask;

    /// `if m { a } else { b }`, lane by lane.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;

    #[inline(always)]
    fn clamp(self, lo: Self, hi: Self) -> Self {
        self.max(lo).min(hi)
    }

    /// `self * self`.
    #[inline(always)]
    fn sq(self) -> Self {
        self * self
    }
}

/// A constant of the scene (a position, a rotation) kept in both
/// precisions.
///
/// `Real::of` rounds an `f64` to the type's precision where it is used:
/// for single-precision lanes a conversion and a broadcast each time a
/// constant is read. Rounded once when the scene is prepared, the constant
/// is broadcast straight from memory; the value is the same, so the images
/// are too. (What it gained: docs/benchmarks.md, "Constants and powers".)
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Constant {
    wide: f64,
    narrow: f32,
}

impl Constant {
    pub const fn new(v: f64) -> Self {
        Constant { wide: v, narrow: v as f32 }
    }

    pub const fn wide(self) -> f64 {
        self.wide
    }
}

/// The primitive float types, as a [`Constant`] gives itself to them.
pub trait Native: Copy {
    fn from_constant(c: Constant) -> Self;
}

impl Native for f64 {
    #[inline(always)]
    fn from_constant(c: Constant) -> Self {
        c.wide
    }
}

impl Native for f32 {
    #[inline(always)]
    fn from_constant(c: Constant) -> Self {
        c.narrow
    }
}

/// Exponents below this are raised by squaring in [`power`].
const SQUARING_LIMIT: f64 = 256.0;

/// `x^e`, by repeated squaring where every lane's `e` is a whole number in
/// [0, 256), else by [`Real::powf`].
///
/// Phong exponents are whole numbers in practice (every shininess of the
/// course scenes is), and so is the Mandelbulb's power: the lanes of a
/// packet then need no call to the scalar `pow` per lane (docs/benchmarks.md,
/// "Constants and powers"). At most eight squarings and eight multiplies:
/// the result is within a few units in the last place of `powf`'s.
#[inline(always)]
pub fn power<R: Real>(x: R, e: R) -> R {
    let zero = R::of(0.0);
    let whole = e.floor().ge(e) & e.ge(zero) & e.lt(R::of(SQUARING_LIMIT));
    if !whole.all() {
        return x.powf(e);
    }
    let mut result = R::of(1.0);
    let mut base = x;
    let mut n = e;
    // Bit by bit from the lowest: n = 2·half + (1 if odd).
    while n.gt(zero).any() {
        let half = (n * R::of(0.5)).floor();
        let odd = n.gt(half + half);
        result = R::select(odd, result * base, result);
        base = base * base;
        n = half;
    }
    result
}

/// A [`Real`] that is one number: it can branch and convert to `f64`.
///
/// The closest-object cache of the `algorithmic` engine, which keeps
/// per-ray state that lanes could not share, is written against this.
pub trait Scalar: Real<Mask = bool> + Packet + PartialOrd {
    fn to_f64(self) -> f64;
    fn is_finite(self) -> bool;
}

/// A [`Real`] as the integrator sees it: `LANES` numbers side by side, one
/// per ray, with access to each lane. The SIMD lanes of `simd::lanes` are
/// packets of 4 to 16 rays; a scalar (`f64`, `f32`, the flop counter) is a
/// packet of one, as Mitsuba's scalar variant is its vectorized code at
/// width one. So the march, the shading and the sample loop are written
/// once, for every engine.
pub trait Packet: Real {
    const LANES: usize;
    /// The instruction set the packet's kernels are compiled for.
    const TARGET: Target;
    fn from_fn(f: impl FnMut(usize) -> f64) -> Self;
    fn lane(self, i: usize) -> f64;
    fn mask_lane(m: Self::Mask, i: usize) -> bool;
    fn mask_from_fn(f: impl FnMut(usize) -> bool) -> Self::Mask;
    /// Sum of all lanes.
    fn sum(self) -> f64 {
        (0..Self::LANES).map(|i| self.lane(i)).sum()
    }
    /// The smallest lane (+∞ for none smaller).
    fn min_lane(self) -> f64;
    /// The largest lane (−∞ for none larger).
    fn max_lane(self) -> f64;
    /// The lanes as f64, into the first `LANES` places of `out`.
    fn store(self, out: &mut [f64]);
    /// The first `LANES` places of `from`, rounded to the lane type.
    fn load(from: &[f64]) -> Self;
    /// The number of set lanes of `m`.
    #[inline(always)]
    fn count(m: Self::Mask) -> u64 {
        (0..Self::LANES).filter(|&i| Self::mask_lane(m, i)).count() as u64
    }
}

/// The instruction set a [`Packet`] type's code is compiled for (see
/// `simd::isa`): a type-level tag, so that the kernels are entered by what
/// the type says, not by its lane count.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Target {
    /// Plain code: scalars, and lanes without a vector instruction set.
    Portable,
    Avx2,
    Avx512,
}

/// [`Packet`] for a one-lane number type that converts to and from `f64`
/// (the plain floats here, the flop counter in `flops.rs`).
macro_rules! one_lane_packet {
    ($t:ty, $to:expr, $from:expr) => {
        impl $crate::real::Packet for $t {
            const LANES: usize = 1;
            const TARGET: $crate::real::Target = $crate::real::Target::Portable;
            #[inline(always)]
            fn from_fn(mut f: impl FnMut(usize) -> f64) -> Self {
                $from(f(0))
            }
            #[inline(always)]
            fn lane(self, _i: usize) -> f64 {
                $to(self)
            }
            #[inline(always)]
            fn mask_lane(m: bool, _i: usize) -> bool {
                m
            }
            #[inline(always)]
            fn mask_from_fn(mut f: impl FnMut(usize) -> bool) -> bool {
                f(0)
            }
            #[inline(always)]
            fn sum(self) -> f64 {
                $to(self)
            }
            #[inline(always)]
            fn min_lane(self) -> f64 {
                $to(self)
            }
            #[inline(always)]
            fn max_lane(self) -> f64 {
                $to(self)
            }
            #[inline(always)]
            fn store(self, out: &mut [f64]) {
                out[0] = $to(self);
            }
            #[inline(always)]
            fn load(from: &[f64]) -> Self {
                $from(from[0])
            }
            #[inline(always)]
            fn count(m: bool) -> u64 {
                m as u64
            }
        }
    };
}
pub(crate) use one_lane_packet;

macro_rules! impl_real_for_float {
    ($t:ty) => {
        impl Real for $t {
            const UNIT_ROUNDOFF: f64 = <$t>::EPSILON as f64 / 2.0;
            type Mask = bool;
            #[inline(always)]
            fn of(v: f64) -> Self {
                v as $t
            }
            #[inline(always)]
            fn constant(c: Constant) -> Self {
                <$t as Native>::from_constant(c)
            }
            #[inline(always)]
            fn sqrt(self) -> Self {
                <$t>::sqrt(self)
            }
            #[inline(always)]
            fn abs(self) -> Self {
                <$t>::abs(self)
            }
            #[inline(always)]
            fn floor(self) -> Self {
                <$t>::floor(self)
            }
            // `a < b ? a : b` rather than `f64::min`: it is what the SIMD
            // min instructions compute, so every back end agrees, and it
            // avoids the NaN handling `f64::min` pays for.
            #[inline(always)]
            fn min(self, other: Self) -> Self {
                if self < other { self } else { other }
            }
            #[inline(always)]
            fn max(self, other: Self) -> Self {
                if self > other { self } else { other }
            }
            #[inline(always)]
            fn sin(self) -> Self {
                <$t>::sin(self)
            }
            #[inline(always)]
            fn cos(self) -> Self {
                <$t>::cos(self)
            }
            #[inline(always)]
            fn acos(self) -> Self {
                <$t>::acos(self)
            }
            #[inline(always)]
            fn atan2(self, x: Self) -> Self {
                <$t>::atan2(self, x)
            }
            #[inline(always)]
            fn powf(self, e: Self) -> Self {
                <$t>::powf(self, e)
            }
            #[inline(always)]
            fn ln(self) -> Self {
                <$t>::ln(self)
            }
            #[inline(always)]
            fn lt(self, other: Self) -> bool {
                self < other
            }
            #[inline(always)]
            fn le(self, other: Self) -> bool {
                self <= other
            }
            #[inline(always)]
            fn gt(self, other: Self) -> bool {
                self > other
            }
            #[inline(always)]
            fn ge(self, other: Self) -> bool {
                self >= other
            }
            #[inline(always)]
            fn select(m: bool, a: Self, b: Self) -> Self {
                if m { a } else { b }
            }
        }

        impl Scalar for $t {
            #[inline(always)]
            fn to_f64(self) -> f64 {
                self as f64
            }
            #[inline(always)]
            fn is_finite(self) -> bool {
                <$t>::is_finite(self)
            }
        }

        one_lane_packet!($t, |x: $t| x as f64, |x: f64| x as $t);
    };
}

impl_real_for_float!(f64);
impl_real_for_float!(f32);

#[cfg(test)]
mod tests {
    use super::*;

    fn generic_abs_diff<R: Real>(a: R, b: R) -> R {
        R::select(a.gt(b), a - b, b - a)
    }

    #[test]
    fn power_by_squaring_agrees_with_powf() {
        for e in [0.0, 1.0, 2.0, 5.0, 15.0, 33.0, 60.0, 88.0, 255.0] {
            for x in [0.0, 1e-3, 0.25, 0.5, 0.9, 0.999, 1.0] {
                let (got, want) = (power(x, e), f64::powf(x, e));
                assert!((got - want).abs() <= 1e-14 * want, "{x}^{e}: {got} against {want}");
                let (got, want) = (power(x as f32, e as f32), f32::powf(x as f32, e as f32));
                assert!((got - want).abs() <= 1e-5 * want, "{x}^{e} in f32: {got} against {want}");
            }
        }
        // Not whole, negative or too large: powf itself.
        for e in [0.5, 2.5, -1.0, 256.0, 1000.0] {
            assert_eq!(power(0.7_f64, e), 0.7_f64.powf(e), "0.7^{e}");
        }
    }

    #[test]
    fn select_and_compare_agree_with_branches() {
        assert_eq!(generic_abs_diff(3.0_f64, 5.0), 2.0);
        assert_eq!(generic_abs_diff(5.0_f32, 3.0), 2.0);
        assert_eq!(Real::min(2.0_f64, -1.0), -1.0);
        assert_eq!(Real::max(2.0_f64, -1.0), 2.0);
        // The trait's clamp, not the inherent `f64::clamp`.
        assert_eq!(Real::clamp(1.5_f64, 0.0, 1.0), 1.0);
        assert_eq!(Real::clamp(-0.5_f32, 0.0, 1.0), 0.0);
        assert_eq!(Real::clamp(0.25_f64, 0.0, 1.0), 0.25);
    }
}
