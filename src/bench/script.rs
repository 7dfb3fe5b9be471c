//! `ballast bench script`: the cost of the Rhai bridge, printed as a
//! table. Targets: a callback called every step with an empty body < 5 µs per call; a Rhai
//! loop reading `pos` of every ball < 1 µs per ball; a bulk read of all positions into a Rhai
//! array < 50 ns per ball.

use crate::cli::CliError;
use crate::core::{vec3, Timestep};
use crate::script::{Session, SessionOptions};
use std::time::Instant;

/// Options of `ballast bench script`.
#[derive(Clone, Debug)]
pub struct ScriptBenchOptions {
    /// Balls for the per-ball loops.
    pub balls: usize,
    /// Steps for the callback measurement.
    pub steps: u64,
    /// Repetitions of each per-ball measurement (the best is kept).
    pub repeats: usize,
}

impl Default for ScriptBenchOptions {
    fn default() -> Self {
        ScriptBenchOptions {
            balls: 10_000,
            steps: 20_000,
            repeats: 5,
        }
    }
}

/// One measured figure.
#[derive(Clone, Debug)]
pub struct Figure {
    /// What was measured.
    pub name: &'static str,
    /// Cost, ns per unit.
    pub ns: f64,
    /// The unit ("call", "ball").
    pub per: &'static str,
    /// Target, ns per unit (None: reference figure).
    pub target: Option<f64>,
}

fn session() -> Session {
    Session::new(SessionOptions {
        capture: true,
        ..Default::default()
    })
}

fn best_of(repeats: usize, mut f: impl FnMut() -> f64) -> f64 {
    (0..repeats.max(1))
        .map(|_| f())
        .fold(f64::INFINITY, f64::min)
}

/// Runs the measurements.
pub fn measure(o: &ScriptBenchOptions) -> Result<Vec<Figure>, String> {
    let mut out = Vec::new();
    // (1) Callback every step, empty body: steps with and without it, on a one-ball model.
    let steps_time = |with_cb: bool| -> Result<f64, String> {
        let mut s = session();
        {
            let mut m = s.model_mut();
            let w = &mut m.world;
            w.add_ball(vec3(0.0, 0.0, 0.0), 1e-3, 2650.0, 0)
                .map_err(|e| e.to_string())?;
            w.set_timestep(Timestep::Fixed(1e-6))
                .map_err(|e| e.to_string())?;
        }
        let _ = s
            .run_rhai("<bench>", "fn empty() { }")
            .map_err(|e| e.to_string())?;

        if with_cb {
            s.run_commands("<bench>", "callback add empty every 1")
                .map_err(|e| e.to_string())?;
        }
        s.run_commands("<bench>", "model cycle 100")
            .map_err(|e| e.to_string())?;
        let t = Instant::now();
        s.run_commands("<bench>", &format!("model cycle {}", o.steps))
            .map_err(|e| e.to_string())?;
        let el = t.elapsed().as_secs_f64();
        if with_cb && s.callbacks().is_empty() {
            return Err("the callback was not installed".into());
        }
        Ok(el)
    };
    let base = best_of(o.repeats.min(3), || steps_time(false).unwrap_or(f64::NAN));
    let with = best_of(o.repeats.min(3), || steps_time(true).unwrap_or(f64::NAN));
    out.push(Figure {
        name: "step of a 1-ball model, no callback",
        ns: base / o.steps as f64 * 1e9,
        per: "step",
        target: None,
    });
    out.push(Figure {
        name: "callback every step, empty body",
        ns: (with - base) / o.steps as f64 * 1e9,
        per: "call",
        target: Some(5000.0),
    });

    // (2) and (3): per-ball loops on a lattice of N balls.
    let mut s = session();
    {
        let mut m = s.model_mut();
        let n = o.balls;
        let side = (n as f64).cbrt().ceil() as usize;
        let mut k = 0;
        'outer: for i in 0..side {
            for j in 0..side {
                for l in 0..side {
                    if k == n {
                        break 'outer;
                    }
                    let p = vec3(i as f64 * 3e-3, j as f64 * 3e-3, l as f64 * 3e-3);
                    m.world
                        .add_ball(p, 1e-3, 2650.0, 0)
                        .map_err(|e| e.to_string())?;
                    k += 1;
                }
            }
        }
    }
    let n = o.balls as f64;
    let mut time_rhai = |src: &str| -> f64 {
        best_of(o.repeats, || {
            let t = Instant::now();
            match s.run_rhai("<bench>", src) {
                Ok(_) => t.elapsed().as_secs_f64(),
                Err(_) => f64::NAN,
            }
        })
    };
    let count_loop = time_rhai(&format!("let c = 0; for i in 0..{} {{ c += 1; }}", o.balls));
    out.push(Figure {
        name: "Rhai loop `for i in 0..n { c += 1; }` (reference)",
        ns: count_loop / n * 1e9,
        per: "iteration",
        target: None,
    });
    let pos_loop = time_rhai("let s = 0.0; for b in balls() { let p = b.pos; s += p.x; }");
    out.push(Figure {
        name: "Rhai loop reading `b.pos` of every ball",
        ns: pos_loop / n * 1e9,
        per: "ball",
        target: Some(1000.0),
    });
    let bulk = time_rhai("let p = positions();");
    out.push(Figure {
        name: "bulk `positions()` into an array of vec3",
        ns: bulk / n * 1e9,
        per: "ball",
        target: Some(50.0),
    });
    let flat = time_rhai("let p = positions_flat();");
    out.push(Figure {
        name: "bulk `positions_flat()` into an array of floats",
        ns: flat / n * 1e9,
        per: "ball",
        target: Some(50.0),
    });
    Ok(out)
}

/// Formats the table (Markdown).
pub fn table(figs: &[Figure]) -> String {
    let mut s = String::from("| measurement | cost | target |\n|---|---:|---:|\n");
    for f in figs {
        let cost = if f.ns >= 1000.0 {
            format!("{:.2} µs/{}", f.ns / 1000.0, f.per)
        } else {
            format!("{:.0} ns/{}", f.ns, f.per)
        };
        let target = match f.target {
            Some(t) if t >= 1000.0 => {
                format!("< {} µs {}", t / 1000.0, if f.ns < t { "✓" } else { "✗" })
            }
            Some(t) => format!("< {t} ns {}", if f.ns < t { "✓" } else { "✗" }),
            None => "—".into(),
        };
        s.push_str(&format!("| {} | {} | {} |\n", f.name, cost, target));
    }
    s
}

/// Parse `ballast bench script [--balls N] [--steps S] [--repeats R]`.
pub fn parse_args(args: &[String]) -> Result<ScriptBenchOptions, crate::cli::CliError> {
    let a = super::Args::parse(args, &["--balls", "--steps", "--repeats"])?;
    let mut o = ScriptBenchOptions::default();
    a.set("--balls", &mut o.balls)?;
    a.set("--steps", &mut o.steps)?;
    a.set("--repeats", &mut o.repeats)?;
    if o.balls == 0 || o.steps == 0 || o.repeats == 0 {
        return Err(crate::cli::CliError::Usage(
            "--balls, --steps and --repeats must be >= 1".into(),
        ));
    }
    Ok(o)
}

/// Runs `ballast bench script` and prints its table.
pub fn run(o: &ScriptBenchOptions) -> Result<(), CliError> {
    println!(
        "ballast bench script: {} balls, {} steps, best of {} runs",
        o.balls, o.steps, o.repeats
    );
    print!("{}", table(&measure(o)?));
    Ok(())
}
