//! `cargo bench`: the step cost of the settle-N workload, without the CLI.
//!
//! A plain harness (no criterion, so `cargo test` compiles nothing extra): builds the settle-N
//! lattice, lets it fall and collide for a while, then times steps and prints µs per
//! particle-step for 1 and 2 threads. `ballast bench settle` is the full benchmark (settled bed,
//! LAMMPS comparison, memory); this is the quick check while editing the force pass.
use std::time::Instant;

fn main() {
    let n: usize = std::env::var("BALLAST_BENCH_N")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(4000);
    for threads in [1, 2] {
        let mut w = ballast::bench::settle::settle_world(n, 1);
        w.set_threads(threads).expect("thread pool");
        w.cycle(5000, |_| false).expect("settling steps");
        let steps: u64 = 2000;
        let t0 = Instant::now();
        w.cycle(steps, |_| false).expect("timed steps");
        let s = t0.elapsed().as_secs_f64();
        println!(
            "settle-{n} ({threads} thread{}): {:.4} µs per particle-step, {:.3e} particle-steps/s",
            if threads == 1 { "" } else { "s" },
            1e6 * s / (n as u64 * steps) as f64,
            (n as u64 * steps) as f64 / s
        );
    }
}
