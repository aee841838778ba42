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
    /// libm's natural logarithm; the engines take [`ln`], which is the same
    /// to within an ulp and runs on vector lanes.
    fn ln(self) -> Self;
    /// `(m, e)` with `self = m · 2^e`, m in [1, 2) and e a whole number,
    /// for a positive, finite, normal `self` (other inputs give meaningless
    /// parts): what [`ln`] reduces its argument with.
    fn split_exponent(self) -> (Self, Self);
    /// A power of two s with `self · s²` in [1, 4) for a positive, finite,
    /// normal `self` (2^-⌊e/2⌋ for `self` = m · 2^e): a factor that brings
    /// `self`'s square root near 1, found without a square root, and exact to
    /// multiply by. For 0 and subnormals it is the largest such factor of
    /// the normal range's bottom (`self · s²` then falls below 1).
    fn root_scale(self) -> Self;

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

/// `N` constants read together (a position, a row of a rotation), each
/// precision's values side by side: a scalar `f32` reading three of them
/// loads 12 contiguous bytes, not three values 16 bytes apart, which LLVM
/// packed into a vector register with shuffles (docs/benchmarks.md, "The
/// f32 baseline"). The values are those of [`Constant`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Constants<const N: usize> {
    wide: [f64; N],
    narrow: [f32; N],
}

impl<const N: usize> Constants<N> {
    pub fn new(v: [f64; N]) -> Self {
        Constants { wide: v, narrow: v.map(|x| x as f32) }
    }

    /// Constant `i` in the precision of `R`.
    #[inline(always)]
    pub fn get<R: Real>(&self, i: usize) -> R {
        R::constant(Constant { wide: self.wide[i], narrow: self.narrow[i] })
    }
}

/// The primitive float types, as a [`Constant`] gives itself to them.
pub trait Native: Copy {
    fn from_constant(c: Constant) -> Self;
    /// See [`Real::split_exponent`]: bit operations and a subtraction, with
    /// no integer-to-float conversion (which AVX2 lacks for 64-bit lanes),
    /// so that lanes of them vectorize.
    fn split_exponent(self) -> (Self, Self);
    /// See [`Real::root_scale`]: an integer shift and subtraction on the
    /// exponent's bits.
    fn root_scale(self) -> Self;
}

impl Native for f64 {
    #[inline(always)]
    fn from_constant(c: Constant) -> Self {
        c.wide
    }
    #[inline(always)]
    fn split_exponent(self) -> (f64, f64) {
        const MANTISSA: u64 = (1 << 52) - 1;
        let bits = self.to_bits();
        let m = f64::from_bits((bits & MANTISSA) | 1023 << 52);
        // The biased exponent as the low bits of 2^52's mantissa: exactly 2^52 + field.
        let field = f64::from_bits(((bits >> 52) & 0x7ff) | 0x4330 << 48) - 4503599627370496.0;
        (m, field - 1023.0)
    }
    #[inline(always)]
    fn root_scale(self) -> f64 {
        // e = field − 1023 and ⌊e/2⌋ = ⌊(field + 1)/2⌋ − 512 (a logical
        // shift: AVX2 has no arithmetic one for 64-bit lanes); the factor's
        // field is 1023 − ⌊e/2⌋.
        let field = (self.to_bits() >> 52) & 0x7ff;
        f64::from_bits((1535 - ((field + 1) >> 1)) << 52)
    }
}

impl Native for f32 {
    #[inline(always)]
    fn from_constant(c: Constant) -> Self {
        c.narrow
    }
    #[inline(always)]
    fn split_exponent(self) -> (f32, f32) {
        const MANTISSA: u32 = (1 << 23) - 1;
        let bits = self.to_bits();
        let m = f32::from_bits((bits & MANTISSA) | 127 << 23);
        let field = f32::from_bits(((bits >> 23) & 0xff) | 0x4b00 << 16) - 8388608.0;
        (m, field - 127.0)
    }
    #[inline(always)]
    fn root_scale(self) -> f32 {
        let field = (self.to_bits() >> 23) & 0xff;
        f32::from_bits((191 - ((field + 1) >> 1)) << 23)
    }
}

/// ln 2 in two parts, the high one with 11 trailing zero bits so that
/// `e · LN2_HI` is exact for every binary exponent `e` of an f64 (fdlibm's
/// split).
const LN2_HI: f64 = 0.693_147_180_369_123_8;
const LN2_LO: f64 = 1.908_214_929_270_587_7e-10;

/// The natural logarithm by a polynomial, in the type's own arithmetic,
/// where every lane is positive, finite and normal; else [`Real::ln`]
/// (libm, which SIMD lanes call one lane at a time).
///
/// x = m · 2^e with m = 1 + f in [√½, √2), and ln m = 2·atanh(s) with
/// s = f/(2 + f), |s| ≤ 0.1716: ln m = f − (f²/2 − s·(f²/2 + R)) with
/// R = 2z/3 + 2z²/5 + 2z³/7 + … and z = s² ≤ 0.0295 (fdlibm's arrangement:
/// f is exact and the rest a small correction to it), summed to z⁹ in f64
/// and to z⁴ in f32, where the next term is below a quarter of the unit
/// roundoff (z¹⁰/21 < 2.3e-17, z⁵/11 < 2.1e-9). Within 1 ulp of libm's `ln`
/// over the whole range (`real::tests::ln_agrees_with_libm` measures it).
/// Written once for every number type, so every engine takes the same
/// logarithm to the bit.
#[inline(always)]
pub fn ln<R: Real>(x: R) -> R {
    let min_normal = if R::UNIT_ROUNDOFF < 1e-10 { f64::MIN_POSITIVE } else { f32::MIN_POSITIVE as f64 };
    let usable = x.ge(R::of(min_normal)) & x.lt(R::of(f64::INFINITY));
    if !usable.all() {
        return x.ln();
    }
    let one = R::of(1.0);
    let (m, e) = x.split_exponent();
    // [1, 2) to [√½, √2), so that |s| stays small on both sides of 1.
    let high = m.gt(R::of(std::f64::consts::SQRT_2));
    let m = R::select(high, m * R::of(0.5), m);
    let e = R::select(high, e + one, e);
    let f = m - one;
    let s = f / (f + R::of(2.0));
    let z = s * s;
    let terms: &[f64] = if R::UNIT_ROUNDOFF < 1e-10 {
        &[2.0 / 3.0, 2.0 / 5.0, 2.0 / 7.0, 2.0 / 9.0, 2.0 / 11.0, 2.0 / 13.0, 2.0 / 15.0, 2.0 / 17.0, 2.0 / 19.0]
    } else {
        &[2.0 / 3.0, 2.0 / 5.0, 2.0 / 7.0, 2.0 / 9.0]
    };
    let mut q = R::of(terms[terms.len() - 1]);
    for &t in terms[..terms.len() - 1].iter().rev() {
        q = q * z + R::of(t);
    }
    let r = z * q;
    let half_f2 = R::of(0.5) * f * f;
    e * R::of(LN2_HI) - ((half_f2 - (s * (half_f2 + r) + e * R::of(LN2_LO))) - f)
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

/// The widest packet (16 f32 lanes of AVX-512): room for the lanes of any
/// [`Packet`] (see [`Packet::store`]).
pub const MAX_LANES: usize = 16;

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
            fn split_exponent(self) -> (Self, Self) {
                <$t as Native>::split_exponent(self)
            }
            #[inline(always)]
            fn root_scale(self) -> Self {
                <$t as Native>::root_scale(self)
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

    /// How many floats lie between `a` and `b` (both positive, finite, or both negative).
    fn ulps_f64(a: f64, b: f64) -> u64 {
        (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs()
    }

    fn ulps_f32(a: f32, b: f32) -> u64 {
        (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs()
    }

    /// Numbers spread over every binade of the type (`exponents`), and
    /// densely around 1, where ln is smallest and its relative error largest.
    fn ln_arguments(exponents: std::ops::Range<i32>) -> Vec<f64> {
        let mut state = 0x2545_f491_4f6c_dd1d_u64;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut xs = Vec::new();
        for e in exponents {
            for _ in 0..200 {
                xs.push((1.0 + next()) * 2f64.powi(e));
            }
        }
        for _ in 0..100_000 {
            xs.push(0.5 + 1.5 * next());
        }
        xs.extend([1.0, 2.0, 0.5, std::f64::consts::SQRT_2, std::f64::consts::E, 1.0 + 1e-9, 1.0 - 1e-9]);
        xs
    }

    #[test]
    fn ln_agrees_with_libm() {
        // f64 against libm's ln; f32 against the f64 logarithm rounded to f32
        // (the correctly rounded f32 result in all but ties).
        let worst64 =
            ln_arguments(-1021..1023).into_iter().map(|x| (ulps_f64(ln(x), x.ln()), x)).max_by_key(|w| w.0).unwrap();
        assert!(worst64.0 <= 1, "f64: {} ulps at {}", worst64.0, worst64.1);
        let worst32 = ln_arguments(-125..127)
            .into_iter()
            .map(|x| x as f32)
            .map(|x| (ulps_f32(ln(x), (x as f64).ln() as f32), x))
            .max_by_key(|w| w.0)
            .unwrap();
        assert!(worst32.0 <= 1, "f32: {} ulps at {}", worst32.0, worst32.1);
        // Outside the polynomial's range: libm's answers.
        for x in [0.0, -1.0, f64::INFINITY, f64::NAN, 1e-310] {
            assert_eq!(ln(x).to_bits(), x.ln().to_bits(), "{x}");
        }
        assert_eq!(ln(1e-40f32).to_bits(), 1e-40f32.ln().to_bits());
        // The exact cases.
        assert_eq!((ln(1.0), ln(1.0f32)), (0.0, 0.0));
        assert_eq!(ln(2.0), std::f64::consts::LN_2);
    }

    #[test]
    fn split_exponent_takes_numbers_apart() {
        for (x, m, e) in [(1.0, 1.0, 0.0), (3.0, 1.5, 1.0), (0.375, 1.5, -2.0), (1e-30, 1.2676506002282295, -100.0)] {
            assert_eq!(Real::split_exponent(x), (m, e), "{x}");
            assert_eq!(Real::split_exponent(x as f32), ((x as f32 / 2f32.powi(e as i32)), e as f32), "{x} as f32");
        }
        assert_eq!(Real::split_exponent(f64::MIN_POSITIVE), (1.0, -1022.0));
        assert_eq!(Real::split_exponent(f32::MIN_POSITIVE), (1.0, -126.0));
        assert_eq!(Real::split_exponent(f64::MAX), (2.0 - f64::EPSILON, 1023.0));
        assert_eq!(Real::split_exponent(f32::MAX), (2.0 - f32::EPSILON, 127.0));
    }

    /// x·s² in [1, 4) with s a power of two, over every binade of both
    /// types (and lanes give the scalars' factors); subnormals get 2^512 and
    /// 2^64, below which x·s² may fall but does not overflow. (Lanes:
    /// `simd::lanes::tests::lanes_take_the_root_scale_scalars_take`.)
    #[test]
    fn root_scale_brings_square_roots_near_one() {
        let power_of_two = |s: f64| s > 0.0 && s.to_bits() & ((1 << 52) - 1) == 0;
        for e in -1022..=1023 {
            for m in [1.0, 1.5, 1.999_999] {
                let x = m * 2f64.powi(e);
                let s = Real::root_scale(x);
                assert!(power_of_two(s) && (1.0..4.0).contains(&(x * s * s)), "{x}: {s}");
            }
        }
        for e in -126..=127 {
            for m in [1.0f32, 1.5, 1.999_999] {
                let x = m * 2f32.powi(e);
                let s = Real::root_scale(x);
                assert!(power_of_two(s as f64) && (1.0..4.0).contains(&(x * s * s)), "{x}: {s}");
            }
        }
        assert_eq!((Real::root_scale(0.0f64), Real::root_scale(1e-310f64)), (2f64.powi(512), 2f64.powi(512)));
        assert_eq!((Real::root_scale(0.0f32), Real::root_scale(1e-40f32)), (2f32.powi(64), 2f32.powi(64)));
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
