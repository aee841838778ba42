//! SIMD support: lane types for packets of rays and the run-time choice of
//! instruction set.

pub mod isa;
pub mod lanes;

pub use crate::real::Packet;
pub use isa::Isa;
pub use lanes::{LaneMask, Lanes};
