//! The `ballast` binary: thin; the library does the work.

#[global_allocator]
static GLOBAL: ballast::memory::PeakAlloc = ballast::memory::PeakAlloc;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let code = ballast::cli::main(&args, &ballast::memory::peak_bytes);
    std::process::exit(code);
}
