//! `ballast bench flowback`: the flowback study's case 3c as the demo runs it, pictures off —
//! the slot of about 1,800 grains generated, packed and consolidated at the closure stress
//! (Hertz–Mindlin, servo-controlled walls), then `--windows` verdict windows of flow through the
//! open face (exactly that many: the verdict is not checked earlier, so every run takes the same
//! number of steps). Each thread count runs the whole job, alternating within each repeat;
//! prints the steps per second and a fingerprint of the final state, the same at every thread
//! count because results do not depend on it.

use crate::cli::CliError;
use crate::script::{Session, SessionOptions};
use std::time::Instant;

/// The case script the demo runs.
const CASE: &str = include_str!("../../scripts/asgian1995/case_3c.rhai");

/// Options of `ballast bench flowback`.
#[derive(Clone, Debug)]
pub struct FlowbackOptions {
    /// Verdict windows of flow after the packing (20,000 steps each).
    pub windows: u64,
    /// Thread counts to time with.
    pub threads: Vec<usize>,
    /// Runs per thread count (alternated).
    pub repeats: usize,
    /// Seed of the slot.
    pub seed: u64,
}

impl Default for FlowbackOptions {
    fn default() -> Self {
        FlowbackOptions {
            windows: 1,
            threads: vec![1, 2],
            repeats: 1,
            seed: 1,
        }
    }
}

/// Parse `ballast bench flowback [--windows W] [--threads T[,T..]] [--repeats R] [--seed S]`.
pub fn parse_args(args: &[String]) -> Result<FlowbackOptions, crate::cli::CliError> {
    let a = super::Args::parse(args, &["--windows", "--threads", "--repeats", "--seed"])?;
    let mut o = FlowbackOptions::default();
    a.set("--windows", &mut o.windows)?;
    a.threads(&mut o.threads)?;
    a.set("--repeats", &mut o.repeats)?;
    a.set("--seed", &mut o.seed)?;
    if o.windows == 0 || o.repeats == 0 || o.windows > i64::MAX as u64 || o.seed > i64::MAX as u64 {
        return Err(crate::cli::CliError::Usage(
            "--windows and --repeats must be >= 1, --seed >= 0".into(),
        ));
    }
    Ok(o)
}

/// One run of the job.
struct Run {
    steps: u64,
    seconds: f64,
    grains: usize,
    /// FNV-1a hash of the final positions' and velocities' bits.
    state: u64,
}

fn run_once(o: &FlowbackOptions, threads: usize, out: &str) -> Result<Run, CliError> {
    let mut s = Session::new(SessionOptions {
        capture: true,
        // The demo writes its results; here they go to the bench's own temporary folder.
        allow_files: true,
        ..Default::default()
    });
    s.model_mut()
        .world
        .set_threads(threads)
        .map_err(|e| format!("--threads: {e}"))?;
    s.set_global("pictures", false.into());
    s.set_global("seed", (o.seed as i64).into());
    s.set_global("out", out.to_string().into());
    s.set_global("max_windows", (o.windows as i64).into());
    s.set_global("params", format!("min_windows={}", o.windows).into());
    let t0 = Instant::now();
    let _verdict = s
        .run_rhai("scripts/asgian1995/case_3c.rhai", CASE)
        .map_err(|e| e.to_string())?;
    let seconds = t0.elapsed().as_secs_f64();
    let m = s.model();
    let w = &m.world;
    let mut state: u64 = 0xcbf2_9ce4_8422_2325;
    for v in w.balls().pos.iter().chain(&w.balls().vel) {
        for x in v.iter() {
            state = (state ^ x.to_bits()).wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
    Ok(Run {
        steps: w.step_count(),
        seconds,
        grains: w.balls().len(),
        state,
    })
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Runs `ballast bench flowback` and prints one line per run and a summary.
pub fn run(o: &FlowbackOptions) -> Result<(), CliError> {
    let dir = std::env::temp_dir().join(format!("ballast-bench-flowback-{}", std::process::id()));
    let out = dir.to_string_lossy().to_string();
    println!(
        "# ballast bench flowback: case 3c (pictures off), packing + {} window(s) of flow, seed {}, threads {:?}, {} repeat(s)",
        o.windows, o.seed, o.threads, o.repeats
    );
    let mut rates: Vec<Vec<f64>> = vec![Vec::new(); o.threads.len()];
    let mut first: Option<(u64, u64)> = None;
    let mut identical = true;
    for _ in 0..o.repeats {
        for (k, &t) in o.threads.iter().enumerate() {
            let r = run_once(o, t, &out);
            let _ = std::fs::remove_dir_all(&dir);
            let r = r?;
            let rate = r.steps as f64 / r.seconds;
            println!(
                "ballast flowback threads={t} steps={} seconds={:.3} steps_per_s={rate:.1} grains_left={} state={:016x}",
                r.steps, r.seconds, r.grains, r.state
            );
            identical &= *first.get_or_insert((r.steps, r.state)) == (r.steps, r.state);
            rates[k].push(rate);
        }
    }
    println!("# summary: median steps/s per thread count, and its ratio to the first");
    let base = median(rates[0].clone());
    for (k, &t) in o.threads.iter().enumerate() {
        let m = median(rates[k].clone());
        println!("threads={t} steps_per_s={m:.1} ratio={:.3}", m / base);
    }
    if identical {
        println!("# final state bit-identical in every run");
        Ok(())
    } else {
        Err(CliError::Failed(
            "the final state differs between runs (results must not depend on the thread count)"
                .into(),
        ))
    }
}
