//! Heap accounting for the memory figures of `ballast bench`: the binary installs
//! [`PeakAlloc`] as its global allocator; library users who do not get zeros. Counting is off
//! until a benchmark calls [`start_counting`], so ordinary runs (and the many small allocations
//! of Rhai values) pay one relaxed load per allocation, not two atomic updates.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicIsize, Ordering};

/// The system allocator, counting live and peak heap bytes once counting is on.
pub struct PeakAlloc;
static COUNTING: AtomicBool = AtomicBool::new(false);
// Signed: blocks allocated before counting started may be freed after it (a few bytes of
// start-up, so the figures stay exact to that).
static LIVE: AtomicIsize = AtomicIsize::new(0);
static PEAK: AtomicIsize = AtomicIsize::new(0);

/// Count `delta` bytes more in use (fewer where negative), and a new peak if it is one.
#[inline]
fn count(delta: isize) {
    if COUNTING.load(Ordering::Relaxed) {
        let live = LIVE.fetch_add(delta, Ordering::Relaxed) + delta;
        // A plain load first: the read-modify-write only when this is a new peak, so small
        // short-lived allocations (Rhai values) pay one atomic add, not two.
        if delta > 0 && live > PEAK.load(Ordering::Relaxed) {
            PEAK.fetch_max(live, Ordering::Relaxed);
        }
    }
}

// SAFETY: forwards every call to the system allocator unchanged; only counts. `realloc` and
// `alloc_zeroed` are forwarded too, so growing a vector can extend it in place and a zeroed
// block can come from fresh zero pages, as without counting.
unsafe impl GlobalAlloc for PeakAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            count(layout.size() as isize);
        }
        p
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc_zeroed(layout) };
        if !p.is_null() {
            count(layout.size() as isize);
        }
        p
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let p = unsafe { System.realloc(ptr, layout, new_size) };
        // On failure the old block stays as it was.
        if !p.is_null() {
            count(new_size as isize - layout.size() as isize);
        }
        p
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) };
        count(-(layout.size() as isize));
    }
}

/// Count every allocation from now on (for the rest of the process).
pub fn start_counting() {
    COUNTING.store(true, Ordering::Relaxed);
}

/// Heap bytes in use now (counted since [`start_counting`]).
pub fn live_bytes() -> usize {
    LIVE.load(Ordering::Relaxed).max(0) as usize
}

/// Largest heap in use since counting started or the last [`reset_peak`], bytes.
pub fn peak_bytes() -> usize {
    PEAK.load(Ordering::Relaxed).max(0) as usize
}

/// Start a new peak measurement from the heap in use now.
pub fn reset_peak() {
    PEAK.store(LIVE.load(Ordering::Relaxed), Ordering::Relaxed);
}
