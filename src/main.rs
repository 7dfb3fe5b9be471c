//! The `ballast` binary: thin; the library does the work.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

/// Counts live and peak heap bytes, for the memory figures of `ballast bench`.
struct PeakAlloc;
static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for PeakAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            let live = LIVE.fetch_add(layout.size(), Ordering::Relaxed) + layout.size();
            PEAK.fetch_max(live, Ordering::Relaxed);
        }
        p
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) };
        LIVE.fetch_sub(layout.size(), Ordering::Relaxed);
    }
}

#[global_allocator]
static GLOBAL: PeakAlloc = PeakAlloc;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("bench") => match args.get(1).map(String::as_str) {
            Some("settle") => {
                let opts = match ballast::bench::parse_settle_args(&args[2..]) {
                    Ok(o) => o,
                    Err(e) => {
                        eprintln!("error: {e}");
                        std::process::exit(2);
                    }
                };
                if let Err(e) = ballast::bench::run_settle(&opts, &|| PEAK.load(Ordering::Relaxed)) {
                    eprintln!("error: {e}");
                    std::process::exit(1);
                }
            }
            _ => {
                eprintln!("usage: ballast bench settle [--n N] [--settle S] [--steps S] [--threads T[,T..]] [--lammps-data FILE]");
                std::process::exit(2);
            }
        },
        Some("--version") => println!("ballast {}", env!("CARGO_PKG_VERSION")),
        _ => println!("ballast {}", env!("CARGO_PKG_VERSION")),
    }
}
