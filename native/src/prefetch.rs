//! Prefetch hints for the long arrays the kernel streams through.
//!
//! The steps work on small windows in cache and touch the caller's arrays (input,
//! details, output) in bursts. Without a hint, each burst waits for memory; asking for
//! the next burst's lines while the current one is computed hides that wait.

use crate::algebra::Q;

/// Ask for the cache lines of `data` (into L1 and L2), one hint per 64-byte line.
#[inline(always)]
pub fn prefetch(data: &[Q]) {
    #[cfg(target_arch = "x86_64")]
    for i in (0..data.len()).step_by(2) {
        // SAFETY: a hint only, for an address inside `data`; it cannot fault.
        unsafe {
            std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_T0 }>(data.as_ptr().add(i) as *const i8);
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = data;
}

/// Ask for the cache lines of `data` with the intent to write them (`prefetchw`), so
/// that the stores to them do not wait for the lines to be read first.
#[inline(always)]
pub fn prefetch_write(data: &mut [Q]) {
    #[cfg(target_arch = "x86_64")]
    for i in (0..data.len()).step_by(2) {
        // SAFETY: a hint only, for an address inside `data`; it cannot fault.
        unsafe {
            std::arch::x86_64::_mm_prefetch::<{ std::arch::x86_64::_MM_HINT_ET0 }>(data.as_ptr().add(i) as *const i8);
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = data;
}
