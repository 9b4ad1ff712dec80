//! Hints to the memory system, the only place Kiri uses `unsafe`: a software prefetch, and
//! advice that a large array be backed by huge pages. Neither changes what a program computes;
//! both only change how soon memory it reads arrives.
//!
//! Next-event estimation draws an environment direction at every scattering event, and the
//! drawn cell's slot and texels are almost never in cache (a 1024 × 512 map's tables are
//! 14 MB). The draw depends only on random numbers, not on where the path is, so the
//! integrator draws them before tracking the free flight and prefetches what the draw will
//! read: the misses are then served while the flight is tracked instead of stalling the draw.
//! The surface BVH prefetches the children a ray will visit while it visits their siblings.
//!
//! Incoherent rays through a large mesh's BVH touch a new 4 KiB page at nearly every node and
//! leaf, so the page walks cost as much as the cache misses: backed by 2 MiB pages, the
//! 1.3 M-triangle benchmark traces about a quarter faster (`kiri bench-rays`). Linux gives
//! transparent huge pages to memory advised so (`MADV_HUGEPAGE`), where the system's setting
//! is `madvise`, as it is by default on many distributions.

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

/// Hints the CPU to bring every cache line `value` (of any size, a slice too) touches into
/// all cache levels.
#[inline(always)]
pub fn prefetch_all<T: ?Sized>(value: &T) {
    const LINE: usize = 64;
    let start = value as *const T as *const u8 as usize;
    let bytes = size_of_val(value);
    if bytes == 0 {
        return;
    }
    let mut line = start & !(LINE - 1);
    while line < start + bytes {
        prefetch_address(line);
        line += LINE;
    }
}

#[inline(always)]
fn prefetch_address(address: usize) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: as in `prefetch`: a prefetch of any address, mapped or not, never faults.
    #[allow(unsafe_code)]
    unsafe {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        _mm_prefetch::<_MM_HINT_T0>(address as *const i8);
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = address;
}

/// A copy of `items` in memory advised to be backed by huge pages (on Linux; elsewhere a plain
/// copy). For large arrays read in random order; the advice is given before the copy first
/// touches the pages, so that they are allocated huge.
pub fn huge_page_copy<T: Copy>(items: &[T]) -> Vec<T> {
    let mut v: Vec<T> = Vec::with_capacity(items.len());
    advise_huge_pages(v.as_ptr().cast(), v.capacity() * size_of::<T>());
    v.extend_from_slice(items);
    v
}

/// Advises the kernel to back the whole pages inside `[start, start + bytes)` by huge
/// pages. Only regions of at least one huge page (2 MiB) are worth it.
fn advise_huge_pages(start: *const u8, bytes: usize) {
    #[cfg(target_os = "linux")]
    {
        const HUGE_PAGE: usize = 2 << 20;
        if bytes < HUGE_PAGE {
            return;
        }
        // SAFETY: sysconf only reads a system constant. The advised range lies inside an
        // allocation this process owns (`start` and `bytes` describe a Vec's capacity), and
        // MADV_HUGEPAGE changes only how the kernel backs the pages, never their contents; a
        // refusal (an error return, e.g. where transparent huge pages are disabled) leaves
        // the memory as it was.
        #[allow(unsafe_code)]
        unsafe {
            let page = match libc::sysconf(libc::_SC_PAGESIZE) {
                p if p > 0 => p as usize,
                _ => return,
            };
            let first = (start as usize).next_multiple_of(page);
            let end = (start as usize + bytes) / page * page;
            if end > first {
                libc::madvise(first as *mut libc::c_void, end - first, libc::MADV_HUGEPAGE);
            }
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = (start, bytes);
}
