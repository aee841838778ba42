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

    /// Half the spacing of the type's floats at 1 (2^-24 for f32, 2^-53 for
    /// f64): at t the spacing is at most `2 · UNIT_ROUNDOFF · t`.
    const UNIT_ROUNDOFF: f64;

    fn sqrt(self) -> Self;
    fn abs(self) -> Self;
    fn min(self, other: Self) -> Self;
    fn max(self, other: Self) -> Self;
    fn sin(self) -> Self;
    fn cos(self) -> Self;
    fn acos(self) -> Self;
    /// Four-quadrant arctangent of `self / x`.
    fn atan2(self, x: Self) -> Self;
    fn powf(self, e: Self) -> Self;
    fn ln(self) -> Self;
    fn tan(self) -> Self;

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

/// A [`Real`] that is one number: it can branch and convert to `f64`.
///
/// The scalar march loops (the `baseline` engine) are written against this.
pub trait Scalar: Real<Mask = bool> + PartialOrd {
    fn to_f64(self) -> f64;
    fn is_finite(self) -> bool;
    /// The type's name as `--precision` spells it.
    const NAME: &'static str;
}

macro_rules! impl_real_for_float {
    ($t:ty, $name:literal) => {
        impl Real for $t {
            const UNIT_ROUNDOFF: f64 = <$t>::EPSILON as f64 / 2.0;
            type Mask = bool;
            #[inline(always)]
            fn of(v: f64) -> Self {
                v as $t
            }
            #[inline(always)]
            fn sqrt(self) -> Self {
                <$t>::sqrt(self)
            }
            #[inline(always)]
            fn abs(self) -> Self {
                <$t>::abs(self)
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
            fn tan(self) -> Self {
                <$t>::tan(self)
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
            const NAME: &'static str = $name;
        }
    };
}

impl_real_for_float!(f64, "f64");
impl_real_for_float!(f32, "f32");

#[cfg(test)]
mod tests {
    use super::*;

    fn generic_abs_diff<R: Real>(a: R, b: R) -> R {
        R::select(a.gt(b), a - b, b - a)
    }

    #[test]
    fn select_and_compare_agree_with_branches() {
        assert_eq!(generic_abs_diff(3.0_f64, 5.0), 2.0);
        assert_eq!(generic_abs_diff(5.0_f32, 3.0), 2.0);
        assert_eq!(Real::min(2.0_f64, -1.0), -1.0);
        assert_eq!(Real::max(2.0_f64, -1.0), 2.0);
        assert_eq!(1.5_f64.clamp(0.0, 1.0), 1.0);
    }
}
