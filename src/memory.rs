//! A software prefetch hint: the one place Kiri uses `unsafe`.
//!
//! Next-event estimation draws an environment direction at every scattering event, and the
//! drawn cell's slot and texels are almost never in cache (a 1024 × 512 map's tables are
//! 14 MB). The draw depends only on random numbers, not on where the path is, so the
//! integrator draws them before tracking the free flight and prefetches what the draw will
//! read: the misses are then served while the flight is tracked instead of stalling the draw.

/// Hints the CPU to bring the cache line holding `value` into all cache levels. A no-op on
/// other architectures.
#[inline(always)]
pub fn prefetch<T>(value: &T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: `_mm_prefetch` only hints the cache; it never faults, reads nothing into the
    // program and has no effect on memory semantics. The pointer comes from a reference.
    #[allow(unsafe_code)]
    unsafe {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        _mm_prefetch::<_MM_HINT_T0>((value as *const T).cast());
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = value;
}
