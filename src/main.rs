//! The `ballast` binary: thin; the library does the work.

#[global_allocator]
static GLOBAL: ballast::bench::memory::PeakAlloc = ballast::bench::memory::PeakAlloc;

fn main() {
    // Rust ignores SIGPIPE, so printing to a closed pipe (`ballast bench settle | head`)
    // would panic; like other Unix tools, end quietly instead.
    #[cfg(unix)]
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let args: Vec<String> = std::env::args().skip(1).collect();
    let code = ballast::cli::main(&args, &ballast::bench::memory::peak_bytes);
    std::process::exit(code);
}
