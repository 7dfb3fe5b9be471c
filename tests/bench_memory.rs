//! The counting allocator of `ballast bench`: live and peak heap follow `alloc`, `alloc_zeroed`,
//! `realloc` and `dealloc`, and a `realloc` is the system's (one block at a time), not an
//! allocation, a copy and a free that would count both blocks at once.
use ballast::bench::memory::{live_bytes, peak_bytes, reset_peak, start_counting, PeakAlloc};

#[global_allocator]
static GLOBAL: PeakAlloc = PeakAlloc;

const MB: usize = 1 << 20;

#[test]
fn counts_realloc_and_zeroed_blocks_once() {
    start_counting();
    let base = live_bytes();
    // alloc_zeroed: the whole block counts while it lives.
    let zeros = vec![0u8; 8 * MB];
    assert!(zeros.iter().all(|&b| b == 0));
    let live = live_bytes() - base;
    assert!((8 * MB..8 * MB + MB / 4).contains(&live), "{live} B live");
    drop(zeros);
    // realloc: growing 8 MiB to 16 MiB holds at most the new block (a quarter MiB allowed for
    // the test harness's own allocations), never both.
    let mut v: Vec<u8> = Vec::with_capacity(8 * MB);
    v.resize(8 * MB, 1);
    reset_peak();
    let before = live_bytes();
    v.reserve_exact(16 * MB - v.len());
    let grown = peak_bytes() - before;
    assert!(
        grown <= 8 * MB + MB / 4,
        "peak {grown} B above the block before the realloc"
    );
    let live = live_bytes() - base;
    assert!((16 * MB..16 * MB + MB / 4).contains(&live), "{live} B live");
    assert!(v.iter().all(|&b| b == 1));
    drop(v);
    let left = live_bytes() as isize - base as isize;
    assert!(
        left.abs() < (MB / 4) as isize,
        "{left} B left after freeing"
    );
}
