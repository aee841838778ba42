//! The one place with `unsafe`: choosing AVX-512, AVX2+FMA or portable code
//! at run time and calling into functions compiled for it.
//!
//! A packet kernel is written once, generic over its lane type and marked
//! `#[inline(always)]` all the way down. Each trampoline below instantiates it
//! inside a function compiled with `#[target_feature]`, so the whole kernel
//! is generated for that instruction set. Calling such a function on a CPU
//! without the feature is undefined behaviour; [`Isa`] values can only be
//! made by [`Isa::detect`] and [`Isa::by_name`], which check the CPU first,
//! and that is what makes the safe wrappers sound.

use super::lanes::{Lanes, Packet};
use crate::film::Pixel;
use crate::stats::Counters;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    Avx512,
    Avx2,
    Portable,
}

/// An instruction set this CPU supports.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Isa(Kind);

/// Packets hold this many native vectors, so that independent rays hide
/// the latency of the step-to-step dependency of the march.
pub const INTERLEAVE: usize = 2;

impl Isa {
    /// The instruction set to use: `SPHERE_ISA` (avx512, avx2 or portable)
    /// if it is set and this CPU supports it, else the widest one it has.
    pub fn choose() -> Isa {
        match std::env::var("SPHERE_ISA") {
            Ok(name) => Isa::by_name(&name).unwrap_or_else(Isa::detect),
            Err(_) => Isa::detect(),
        }
    }

    /// The widest instruction set this CPU has.
    pub fn detect() -> Isa {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f")
                && std::arch::is_x86_feature_detected!("avx512vl")
                && std::arch::is_x86_feature_detected!("avx512dq")
                && std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
            {
                return Isa(Kind::Avx512);
            }
            if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
                return Isa(Kind::Avx2);
            }
        }
        Isa(Kind::Portable)
    }

    /// The named instruction set (`avx512`, `avx2`, `portable`) if this CPU
    /// supports it.
    pub fn by_name(name: &str) -> Option<Isa> {
        let wanted = match name {
            "avx512" => Kind::Avx512,
            "avx2" => Kind::Avx2,
            "portable" => return Some(Isa(Kind::Portable)),
            _ => return None,
        };
        let best = Isa::detect().0;
        let supported = match wanted {
            Kind::Avx512 => best == Kind::Avx512,
            Kind::Avx2 => best != Kind::Portable,
            Kind::Portable => true,
        };
        supported.then_some(Isa(wanted))
    }

    pub fn name(self) -> &'static str {
        match self.0 {
            Kind::Avx512 => "avx512",
            Kind::Avx2 => "avx2",
            Kind::Portable => "portable",
        }
    }

    /// Lanes per packet for f32 and f64.
    pub fn lanes(self) -> (usize, usize) {
        let (f32s, f64s) = match self.0 {
            Kind::Avx512 => (16, 8),
            Kind::Avx2 => (8, 4),
            Kind::Portable => (4, 2),
        };
        (f32s * INTERLEAVE, f64s * INTERLEAVE)
    }
}

/// Runs `f` compiled with the instruction set that packets of `L` were made
/// for (by their width: see [`Isa::lanes`]), if this CPU has it.
///
/// A generic function compiled on its own (not inlined) runs with the
/// crate's baseline features only. Large pieces of a packet kernel (the
/// march loop, shadow rays, normals) go through this, each as a function of
/// its own: so each is generated once per lane type, with the right vector
/// instructions, instead of being inlined into one huge row function, which
/// costs LLVM far more time to compile than the parts do.
#[inline(always)]
pub fn vectorized<L: Packet, R>(f: impl FnOnce() -> R) -> R {
    let bytes = L::LANES * L::LANE_BYTES;
    #[cfg(target_arch = "x86_64")]
    {
        if bytes == 64 * INTERLEAVE && Isa::detect().0 == Kind::Avx512 {
            // SAFETY: the CPU has every feature the function enables.
            return unsafe { with_avx512(f) };
        }
        if bytes == 32 * INTERLEAVE && Isa::detect().0 != Kind::Portable {
            // SAFETY: as above; AVX-512 CPUs also have AVX2 and FMA.
            return unsafe { with_avx2(f) };
        }
    }
    let _ = bytes;
    f()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl,avx512dq,avx2,fma")]
unsafe fn with_avx512<R>(f: impl FnOnce() -> R) -> R {
    f()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn with_avx2<R>(f: impl FnOnce() -> R) -> R {
    f()
}

/// A packet kernel: renders one image row with lanes of type `L`.
pub trait RowKernel: Sync {
    fn row<L: Packet>(&self, y: u32, out: &mut [Pixel]) -> Counters;
}

/// Runs `kernel` on row `y` in single precision with the lanes of `isa`.
pub fn row_f32<K: RowKernel>(isa: Isa, kernel: &K, y: u32, out: &mut [Pixel]) -> Counters {
    match isa.0 {
        // SAFETY: an Isa of this kind exists only if the CPU has the features.
        #[cfg(target_arch = "x86_64")]
        Kind::Avx512 => unsafe { avx512_f32(kernel, y, out) },
        #[cfg(target_arch = "x86_64")]
        Kind::Avx2 => unsafe { avx2_f32(kernel, y, out) },
        _ => kernel.row::<Lanes<f32, { 4 * INTERLEAVE }>>(y, out),
    }
}

/// Runs `kernel` on row `y` in double precision with the lanes of `isa`.
pub fn row_f64<K: RowKernel>(isa: Isa, kernel: &K, y: u32, out: &mut [Pixel]) -> Counters {
    match isa.0 {
        // SAFETY: as in row_f32.
        #[cfg(target_arch = "x86_64")]
        Kind::Avx512 => unsafe { avx512_f64(kernel, y, out) },
        #[cfg(target_arch = "x86_64")]
        Kind::Avx2 => unsafe { avx2_f64(kernel, y, out) },
        _ => kernel.row::<Lanes<f64, { 2 * INTERLEAVE }>>(y, out),
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl,avx512dq,avx2,fma")]
unsafe fn avx512_f32<K: RowKernel>(kernel: &K, y: u32, out: &mut [Pixel]) -> Counters {
    kernel.row::<Lanes<f32, { 16 * INTERLEAVE }>>(y, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl,avx512dq,avx2,fma")]
unsafe fn avx512_f64<K: RowKernel>(kernel: &K, y: u32, out: &mut [Pixel]) -> Counters {
    kernel.row::<Lanes<f64, { 8 * INTERLEAVE }>>(y, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn avx2_f32<K: RowKernel>(kernel: &K, y: u32, out: &mut [Pixel]) -> Counters {
    kernel.row::<Lanes<f32, { 8 * INTERLEAVE }>>(y, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn avx2_f64<K: RowKernel>(kernel: &K, y: u32, out: &mut [Pixel]) -> Counters {
    kernel.row::<Lanes<f64, { 4 * INTERLEAVE }>>(y, out)
}
