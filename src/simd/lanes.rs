//! `Lanes<T, N>`: N numbers side by side, one per ray of a packet.
//!
//! Every operation is a plain loop over a fixed-size array. Compiled inside a
//! function with AVX2 or AVX-512 enabled (see `isa.rs`), LLVM turns each loop
//! into one or a few vector instructions; compiled without, it is portable
//! scalar (or SSE2) code. So the SDFs and shading formulas, written once over
//! [`Real`], run on packets with no intrinsics and no `unsafe` here.
//!
//! Arithmetic is the same IEEE operation per lane as in the scalar types (no
//! fused multiply-add), so a lane computes bit for bit what `f32`/`f64`
//! compute: packet engines can agree exactly with the scalar ones.

use crate::real::{Constant, Mask, Native, Packet, Real, Target};
use std::ops::{Add, AddAssign, BitAnd, BitOr, Div, Mul, MulAssign, Neg, Not, Sub, SubAssign};

/// N lanes of `T` (`f32` or `f64`).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(64))]
pub struct Lanes<T, const N: usize, const ISA: u8 = PORTABLE>(pub [T; N]);

/// The instruction-set tag of [`Lanes`]: which of the kernels of
/// `simd::isa` a packet type runs in. Part of the type, so that the ISA is
/// never guessed from the lane count.
pub const PORTABLE: u8 = 0;
pub const AVX2: u8 = 1;
pub const AVX512: u8 = 2;

/// The [`Target`] of an instruction-set tag.
const fn target(isa: u8) -> Target {
    match isa {
        AVX2 => Target::Avx2,
        AVX512 => Target::Avx512,
        _ => Target::Portable,
    }
}

/// A lane mask: all bits set (−1) where true, 0 where false, in an integer as
/// wide as the float lanes, which is what vector compares produce.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(64))]
pub struct LaneMask<M, const N: usize>(pub [M; N]);

/// `[f(0), f(1), …]`, as a plain loop, for the constructors that take a
/// caller's closure and for the lane choices (select, min, max): with those
/// closures `std::array::from_fn` (a fallible
/// builder underneath) was not inlined, and a call out of a
/// `#[target_feature]` kernel runs without its vector instructions. (The
/// lane operations keep `from_fn`: a plain loop in each of their thousands
/// of inlined uses made LLVM's SROA and mem2reg passes several times
/// slower on the kernels.)
#[inline(always)]
fn lanewise<T: Copy + Default, const N: usize>(mut f: impl FnMut(usize) -> T) -> [T; N] {
    let mut out = [T::default(); N];
    for (i, x) in out.iter_mut().enumerate() {
        *x = f(i);
    }
    out
}

/// Counts `cost` operations in each of `lanes` lanes in a build with the
/// `flops` feature (see `flops.rs`): a vector operation does its work in
/// every lane, masked off or not. Nothing in a normal build.
#[inline(always)]
fn flop(lanes: usize, cost: u64) {
    #[cfg(feature = "flops")]
    crate::flops::add(lanes as u64 * cost);
    #[cfg(not(feature = "flops"))]
    let _ = (lanes, cost);
}

macro_rules! lanes_impl {
    ($t:ty, $m:ty) => {
        impl<const N: usize> Mask for LaneMask<$m, N> {
            #[inline(always)]
            fn any(self) -> bool {
                // An OR-reduction rather than an early-exit search: it
                // vectorises.
                self.0.iter().fold(0, |a, &b| a | b) != 0
            }
            #[inline(always)]
            fn all(self) -> bool {
                self.0.iter().fold(-1, |a, &b| a & b) != 0
            }
        }

        impl<const N: usize> BitAnd for LaneMask<$m, N> {
            type Output = Self;
            #[inline(always)]
            fn bitand(self, o: Self) -> Self {
                flop(N, 1);
                LaneMask(std::array::from_fn(|i| self.0[i] & o.0[i]))
            }
        }

        impl<const N: usize> BitOr for LaneMask<$m, N> {
            type Output = Self;
            #[inline(always)]
            fn bitor(self, o: Self) -> Self {
                flop(N, 1);
                LaneMask(std::array::from_fn(|i| self.0[i] | o.0[i]))
            }
        }

        impl<const N: usize> Not for LaneMask<$m, N> {
            type Output = Self;
            #[inline(always)]
            fn not(self) -> Self {
                flop(N, 1);
                LaneMask(std::array::from_fn(|i| !self.0[i]))
            }
        }

        lanes_impl!(@binop $t, Add, add, AddAssign, add_assign, +);
        lanes_impl!(@binop $t, Sub, sub, SubAssign, sub_assign, -);
        lanes_impl!(@binop $t, Mul, mul, MulAssign, mul_assign, *);

        impl<const N: usize, const I: u8> Div for Lanes<$t, N, I> {
            type Output = Self;
            #[inline(always)]
            fn div(self, o: Self) -> Self {
                flop(N, 1);
                Lanes(std::array::from_fn(|i| self.0[i] / o.0[i]))
            }
        }

        impl<const N: usize, const I: u8> Neg for Lanes<$t, N, I> {
            type Output = Self;
            #[inline(always)]
            fn neg(self) -> Self {
                flop(N, 1);
                Lanes(std::array::from_fn(|i| -self.0[i]))
            }
        }

        impl<const N: usize, const I: u8> Real for Lanes<$t, N, I> {
            type Mask = LaneMask<$m, N>;
            const UNIT_ROUNDOFF: f64 = <$t as Real>::UNIT_ROUNDOFF;
            #[inline(always)]
            fn of(v: f64) -> Self {
                Lanes([v as $t; N])
            }
            #[inline(always)]
            fn constant(c: Constant) -> Self {
                Lanes([<$t as Native>::from_constant(c); N])
            }
            #[inline(always)]
            fn sqrt(self) -> Self {
                flop(N, crate::flops::TRANSCENDENTAL);
                self.map(<$t>::sqrt)
            }
            #[inline(always)]
            fn abs(self) -> Self {
                flop(N, 1);
                self.map(<$t>::abs)
            }
            #[inline(always)]
            fn floor(self) -> Self {
                flop(N, 1);
                self.map(<$t>::floor)
            }
            #[inline(always)]
            fn min(self, o: Self) -> Self {
                flop(N, 1);
                Lanes(lanewise(|i| if self.0[i] < o.0[i] { self.0[i] } else { o.0[i] }))
            }
            #[inline(always)]
            fn max(self, o: Self) -> Self {
                flop(N, 1);
                Lanes(lanewise(|i| if self.0[i] > o.0[i] { self.0[i] } else { o.0[i] }))
            }
            #[inline(always)]
            fn sin(self) -> Self {
                flop(N, crate::flops::TRANSCENDENTAL);
                self.map(<$t>::sin)
            }
            #[inline(always)]
            fn cos(self) -> Self {
                flop(N, crate::flops::TRANSCENDENTAL);
                self.map(<$t>::cos)
            }
            #[inline(always)]
            fn acos(self) -> Self {
                flop(N, crate::flops::TRANSCENDENTAL);
                self.map(<$t>::acos)
            }
            #[inline(always)]
            fn atan2(self, x: Self) -> Self {
                flop(N, crate::flops::TRANSCENDENTAL);
                Lanes(std::array::from_fn(|i| self.0[i].atan2(x.0[i])))
            }
            #[inline(always)]
            fn powf(self, e: Self) -> Self {
                flop(N, crate::flops::TRANSCENDENTAL);
                Lanes(std::array::from_fn(|i| self.0[i].powf(e.0[i])))
            }
            #[inline(always)]
            fn ln(self) -> Self {
                flop(N, crate::flops::TRANSCENDENTAL);
                self.map(<$t>::ln)
            }
            #[inline(always)]
            fn split_exponent(self) -> (Self, Self) {
                flop(N, 2);
                let parts: [($t, $t); N] = std::array::from_fn(|i| <$t as Native>::split_exponent(self.0[i]));
                (Lanes(parts.map(|p| p.0)), Lanes(parts.map(|p| p.1)))
            }
            #[inline(always)]
            fn root_scale(self) -> Self {
                flop(N, 1);
                self.map(<$t as Native>::root_scale)
            }
            #[inline(always)]
            fn lt(self, o: Self) -> Self::Mask {
                flop(N, 1);
                LaneMask(std::array::from_fn(|i| -((self.0[i] < o.0[i]) as $m)))
            }
            #[inline(always)]
            fn le(self, o: Self) -> Self::Mask {
                flop(N, 1);
                LaneMask(std::array::from_fn(|i| -((self.0[i] <= o.0[i]) as $m)))
            }
            #[inline(always)]
            fn gt(self, o: Self) -> Self::Mask {
                flop(N, 1);
                LaneMask(std::array::from_fn(|i| -((self.0[i] > o.0[i]) as $m)))
            }
            #[inline(always)]
            fn ge(self, o: Self) -> Self::Mask {
                flop(N, 1);
                LaneMask(std::array::from_fn(|i| -((self.0[i] >= o.0[i]) as $m)))
            }
            #[inline(always)]
            fn select(m: Self::Mask, a: Self, b: Self) -> Self {
                flop(N, 1);
                Lanes(lanewise(|i| if m.0[i] != 0 { a.0[i] } else { b.0[i] }))
            }
        }

        impl<const N: usize, const I: u8> Packet for Lanes<$t, N, I> {
            const LANES: usize = N;
            const TARGET: Target = target(I);
            #[inline(always)]
            fn from_fn(mut f: impl FnMut(usize) -> f64) -> Self {
                Lanes(lanewise(|i| f(i) as $t))
            }
            #[inline(always)]
            fn lane(self, i: usize) -> f64 {
                self.0[i] as f64
            }
            #[inline(always)]
            fn store(self, out: &mut [f64]) {
                for (o, x) in out[..N].iter_mut().zip(self.0) {
                    *o = x as f64;
                }
            }
            #[inline(always)]
            fn load(from: &[f64]) -> Self {
                let from = &from[..N];
                Lanes(lanewise(|i| from[i] as $t))
            }
            #[inline(always)]
            fn mask_lane(m: Self::Mask, i: usize) -> bool {
                m.0[i] != 0
            }
            /// The lanes are −1 where set: the count is their negated sum,
            /// a vector reduction rather than a test of each lane.
            #[inline(always)]
            fn count(m: Self::Mask) -> u64 {
                -m.0.iter().fold(0 as $m, |a, &b| a + b) as u64
            }
            #[inline(always)]
            fn mask_from_fn(mut f: impl FnMut(usize) -> bool) -> Self::Mask {
                LaneMask(lanewise(|i| -(f(i) as $m)))
            }
            #[inline(always)]
            fn min_lane(self) -> f64 {
                flop(N, 1);
                // Halving folds (N is a power of two): log2(N) vector
                // minima rather than a chain of N scalar ones.
                debug_assert!(N.is_power_of_two());
                let mut v = self.0;
                let mut n = N;
                while n > 1 {
                    n /= 2;
                    for i in 0..n {
                        v[i] = if v[i + n] < v[i] { v[i + n] } else { v[i] };
                    }
                }
                v[0] as f64
            }
            #[inline(always)]
            fn max_lane(self) -> f64 {
                flop(N, 1);
                let mut v = self.0;
                let mut n = N;
                while n > 1 {
                    n /= 2;
                    for i in 0..n {
                        v[i] = if v[i + n] > v[i] { v[i + n] } else { v[i] };
                    }
                }
                v[0] as f64
            }
            /// Halving folds, as [`min_lane`](Self::min_lane): a lane at a
            /// time went through the stack for each. The integrator sums
            /// counts (steps, evaluations), whole numbers that any order adds
            /// exactly (in f64, where f32 lanes could round a large total).
            #[inline(always)]
            fn sum(self) -> f64 {
                let mut v = self.0.map(|x| x as f64);
                let mut n = N;
                while n > 1 {
                    n /= 2;
                    for i in 0..n {
                        v[i] += v[i + n];
                    }
                }
                v[0] as f64
            }
        }

        impl<const N: usize, const I: u8> Lanes<$t, N, I> {
            #[inline(always)]
            fn map(self, f: impl Fn($t) -> $t) -> Self {
                Lanes(std::array::from_fn(|i| f(self.0[i])))
            }
        }
    };
    (@binop $t:ty, $tr:ident, $f:ident, $tra:ident, $fa:ident, $op:tt) => {
        impl<const N: usize, const I: u8> $tr for Lanes<$t, N, I> {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                flop(N, 1);
                Lanes(std::array::from_fn(|i| self.0[i] $op o.0[i]))
            }
        }
        impl<const N: usize, const I: u8> $tra for Lanes<$t, N, I> {
            #[inline(always)]
            fn $fa(&mut self, o: Self) {
                *self = *self $op o;
            }
        }
    };
}

lanes_impl!(f32, i32);
lanes_impl!(f64, i64);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sdf::{Cone, Octahedron, Sdf};
    use crate::vector::Vec3;

    #[test]
    fn lanes_compute_what_scalars_compute() {
        // The same SDFs, per lane, bit for bit.
        let cone = Cone { bottom_radius: 1.0, top_radius: 0.4, half_height: 0.8 };
        let octa = Octahedron { size: 1.3 };
        let xs: [f64; 8] = [0.1, -1.7, 2.3, 0.0, 0.5, -0.25, 3.0, 1e-3];
        let p = Vec3::new(
            Lanes::<f32, 8>::from_fn(|i| xs[i]),
            Lanes::from_fn(|i| xs[7 - i]),
            Lanes::from_fn(|i| xs[(i + 3) % 8]),
        );
        let dc = cone.distance(p);
        let dq = octa.distance(p);
        for i in 0..8 {
            let q = Vec3::new(xs[i] as f32, xs[7 - i] as f32, xs[(i + 3) % 8] as f32);
            assert_eq!(dc.0[i], cone.distance(q));
            assert_eq!(dq.0[i], octa.distance(q));
        }
    }

    #[test]
    fn lanes_take_the_root_scale_scalars_take() {
        let xs = [0.3, 7.0, 1e-200, 0.0, 1e-310, 5e300, 1.0, 2.0];
        let wide = Lanes::<f64, 8>(xs).root_scale();
        let narrow = Lanes::<f32, 8>(xs.map(|x| x.min(1e30) as f32)).root_scale();
        for (i, x) in xs.into_iter().enumerate() {
            assert_eq!(wide.0[i], Real::root_scale(x), "{x}");
            assert_eq!(narrow.0[i], Real::root_scale(x.min(1e30) as f32), "{x}");
        }
    }

    #[test]
    fn lanes_take_the_logarithm_scalars_take() {
        let xs: [f64; 8] = [1e-30, 0.3, 1.0, 1.5, 2.0, 7.25, 1e10, 3e300];
        let wide = crate::real::ln(Lanes::<f64, 8>::from_fn(|i| xs[i]));
        let narrow = crate::real::ln(Lanes::<f32, 8>::from_fn(|i| xs[i].min(1e30)));
        for (i, x) in xs.into_iter().enumerate() {
            assert_eq!(wide.0[i].to_bits(), crate::real::ln(x).to_bits(), "{x}");
            assert_eq!(narrow.0[i].to_bits(), crate::real::ln(x.min(1e30) as f32).to_bits(), "{x}");
        }
        // One lane outside the polynomial's range sends the packet to libm, lane by lane.
        let mixed = crate::real::ln(Lanes::<f64, 4>([0.0, 1.0, 2.0, 4.0]));
        assert_eq!(mixed.0[0], f64::NEG_INFINITY);
        assert_eq!(mixed.0[3], 4f64.ln());
    }

    #[test]
    fn masks() {
        let a = Lanes::<f64, 4>([1.0, 2.0, 3.0, 4.0]);
        let b = Lanes::<f64, 4>::of(2.5);
        let m = a.lt(b);
        assert_eq!(m.0, [-1, -1, 0, 0]);
        assert!(m.any() && !m.all());
        assert!((!m | m).all());
        assert!(!(m & !m).any());
        assert_eq!(Lanes::select(m, a, b).0, [1.0, 2.0, 2.5, 2.5]);
        assert_eq!(a.sum(), 10.0);
        assert_eq!(a.min_lane(), 1.0);
        assert_eq!(a.max_lane(), 4.0);
        let odd = Lanes::<f32, 8>([3.0, -1.0, 7.0, 2.0, 9.5, 0.0, -4.0, 8.0]);
        assert_eq!((odd.min_lane(), odd.max_lane()), (-4.0, 9.5));
    }
}
