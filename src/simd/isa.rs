//! The one place with `unsafe` (the crate denies it everywhere else): choosing AVX-512, AVX2+FMA or portable code
//! at run time and calling into functions compiled for it.
//!
//! A packet kernel is written once, generic over its lane type and marked
//! `#[inline(always)]` all the way down. Each trampoline below instantiates it
//! inside a function compiled with `#[target_feature]`, so the whole kernel
//! is generated for that instruction set. Calling such a function on a CPU
//! without the feature is undefined behaviour; [`Isa`] values can only be
//! made by [`Isa::detect`] and [`Isa::by_name`], which check the CPU first,
//! and that is what makes the safe wrappers sound.
//!
//! Built with `--cfg sphere_one_isa` (`RUSTFLAGS`), every kernel runs with
//! the portable lanes and the AVX ones are never generated: a test build
//! 4-6x cheaper after a change in generic code, for mutation testing's
//! first stage (docs/mutants.md). Never for a build that is timed or
//! shipped.

#![allow(unsafe_code)]

use super::lanes::{AVX2, AVX512, Lanes, PORTABLE};
use crate::film::Pixel;
use crate::real::Packet;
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

/// Lanes of a packet of `lane_bytes`-byte numbers (4: f32, 8: f64) on `kind`.
const fn packet_lanes(kind: Kind, lane_bytes: usize) -> usize {
    match kind {
        // One native vector per packet: 16 f32 or 8 f64 lanes (docs/engines.md
        // says why two measured slower).
        Kind::Avx512 => 64 / lane_bytes,
        // Eight lanes in both precisions: f32 in one vector, f64 in two. A
        // march is a chain of dependent steps (the point, its distance, the
        // next point), and with four f64 lanes that latency was exposed:
        // eight ran course scene0 1.24x as fast (bench96 1.08x, team 03's
        // all.json 1.04x); sixteen f32 lanes in two vectors were no faster
        // (scene0 1.05x, bench96 1.00x, all.json 0.90x). docs/benchmarks.md,
        // session 23.
        Kind::Avx2 => 8,
        Kind::Portable => 16 / lane_bytes,
    }
}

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
        #[cfg(all(target_arch = "x86_64", not(sphere_one_isa)))]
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
        (packet_lanes(self.0, 4), packet_lanes(self.0, 8))
    }
}

/// Runs `f` compiled with the instruction set that packets of `L` are tagged
/// with ([`Packet::TARGET`]), if this CPU has it.
///
/// A generic function compiled on its own (not inlined) runs with the
/// crate's baseline features only. Large pieces of a packet kernel (the
/// march loop, shadow rays, normals) go through this, each as a function of
/// its own: so each is generated once per lane type, with the right vector
/// instructions, instead of being inlined into one huge row function, which
/// costs LLVM far more time to compile than the parts do.
#[inline(always)]
pub fn vectorized<L: Packet, R>(f: impl FnOnce() -> R) -> R {
    #[cfg(all(target_arch = "x86_64", not(sphere_one_isa)))]
    {
        use crate::real::Target;
        // Any code can make a value of a tagged type: the CPU is checked
        // here too (the check is a cached load).
        match L::TARGET {
            // SAFETY: the CPU has every feature the function enables.
            Target::Avx512 if Isa::detect().0 == Kind::Avx512 => return unsafe { with_avx512(f) },
            // SAFETY: as above; AVX-512 CPUs also have AVX2 and FMA.
            Target::Avx2 if Isa::detect().0 != Kind::Portable => return unsafe { with_avx2(f) },
            _ => {}
        }
    }
    f()
}

#[cfg(all(target_arch = "x86_64", not(sphere_one_isa)))]
#[target_feature(enable = "avx512f,avx512vl,avx512dq,avx2,fma")]
unsafe fn with_avx512<R>(f: impl FnOnce() -> R) -> R {
    f()
}

#[cfg(all(target_arch = "x86_64", not(sphere_one_isa)))]
#[target_feature(enable = "avx2,fma")]
unsafe fn with_avx2<R>(f: impl FnOnce() -> R) -> R {
    f()
}

/// The tile of pixels one packet of `lanes` rays covers, as (width,
/// height): as square as the lane count allows (4×4 for 16 lanes, 8×4 for
/// 32), so that a packet's rays stay close together and agree on which
/// objects they reach and when they stop.
pub const fn tile_shape(lanes: usize) -> (usize, usize) {
    let height = if lanes >= 16 {
        4
    } else if lanes >= 4 {
        2
    } else {
        1
    };
    (lanes / height, height)
}

/// A packet kernel: renders a band of image rows, `width` pixels wide,
/// with lanes of type `L`, in tiles of [`tile_shape`]`(L::LANES)`.
pub trait BandKernel<L: Packet>: Sync {
    fn band(&self, y0: u32, width: usize, out: &mut [Pixel]) -> Counters;
}

/// The packet types of single-precision kernels, one per instruction set.
type Avx512F32 = Lanes<f32, { packet_lanes(Kind::Avx512, 4) }, AVX512>;
type Avx2F32 = Lanes<f32, { packet_lanes(Kind::Avx2, 4) }, AVX2>;
type PortableF32 = Lanes<f32, { packet_lanes(Kind::Portable, 4) }, PORTABLE>;
/// The packet types of double-precision kernels.
type Avx512F64 = Lanes<f64, { packet_lanes(Kind::Avx512, 8) }, AVX512>;
type Avx2F64 = Lanes<f64, { packet_lanes(Kind::Avx2, 8) }, AVX2>;
type PortableF64 = Lanes<f64, { packet_lanes(Kind::Portable, 8) }, PORTABLE>;

/// A kernel for every single-precision packet type.
pub trait KernelsF32: BandKernel<Avx512F32> + BandKernel<Avx2F32> + BandKernel<PortableF32> {}
impl<K: BandKernel<Avx512F32> + BandKernel<Avx2F32> + BandKernel<PortableF32>> KernelsF32 for K {}

/// A kernel for every double-precision packet type.
pub trait KernelsF64: BandKernel<Avx512F64> + BandKernel<Avx2F64> + BandKernel<PortableF64> {}
impl<K: BandKernel<Avx512F64> + BandKernel<Avx2F64> + BandKernel<PortableF64>> KernelsF64 for K {}

/// Runs `kernel` on the band from row `y0` in single precision with the
/// lanes of `isa`.
pub fn band_f32<K: KernelsF32>(isa: Isa, kernel: &K, y0: u32, width: usize, out: &mut [Pixel]) -> Counters {
    match isa.0 {
        // SAFETY: an Isa of this kind exists only if the CPU has the features.
        #[cfg(all(target_arch = "x86_64", not(sphere_one_isa)))]
        Kind::Avx512 => unsafe { avx512_f32(kernel, y0, width, out) },
        #[cfg(all(target_arch = "x86_64", not(sphere_one_isa)))]
        Kind::Avx2 => unsafe { avx2_f32(kernel, y0, width, out) },
        _ => BandKernel::<PortableF32>::band(kernel, y0, width, out),
    }
}

/// Runs `kernel` on the band from row `y0` in double precision with the
/// lanes of `isa`.
pub fn band_f64<K: KernelsF64>(isa: Isa, kernel: &K, y0: u32, width: usize, out: &mut [Pixel]) -> Counters {
    match isa.0 {
        // SAFETY: as in band_f32.
        #[cfg(all(target_arch = "x86_64", not(sphere_one_isa)))]
        Kind::Avx512 => unsafe { avx512_f64(kernel, y0, width, out) },
        #[cfg(all(target_arch = "x86_64", not(sphere_one_isa)))]
        Kind::Avx2 => unsafe { avx2_f64(kernel, y0, width, out) },
        _ => BandKernel::<PortableF64>::band(kernel, y0, width, out),
    }
}

#[cfg(all(target_arch = "x86_64", not(sphere_one_isa)))]
#[target_feature(enable = "avx512f,avx512vl,avx512dq,avx2,fma")]
unsafe fn avx512_f32<K: KernelsF32>(kernel: &K, y0: u32, width: usize, out: &mut [Pixel]) -> Counters {
    BandKernel::<Avx512F32>::band(kernel, y0, width, out)
}

#[cfg(all(target_arch = "x86_64", not(sphere_one_isa)))]
#[target_feature(enable = "avx512f,avx512vl,avx512dq,avx2,fma")]
unsafe fn avx512_f64<K: KernelsF64>(kernel: &K, y0: u32, width: usize, out: &mut [Pixel]) -> Counters {
    BandKernel::<Avx512F64>::band(kernel, y0, width, out)
}

#[cfg(all(target_arch = "x86_64", not(sphere_one_isa)))]
#[target_feature(enable = "avx2,fma")]
unsafe fn avx2_f32<K: KernelsF32>(kernel: &K, y0: u32, width: usize, out: &mut [Pixel]) -> Counters {
    BandKernel::<Avx2F32>::band(kernel, y0, width, out)
}

#[cfg(all(target_arch = "x86_64", not(sphere_one_isa)))]
#[target_feature(enable = "avx2,fma")]
unsafe fn avx2_f64<K: KernelsF64>(kernel: &K, y0: u32, width: usize, out: &mut [Pixel]) -> Counters {
    BandKernel::<Avx2F64>::band(kernel, y0, width, out)
}
