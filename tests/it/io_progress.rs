//! Progress of a long `model cycle` when standard error is not a terminal: plain lines with
//! count, percentage, rate and ETA (interval shortened with `BALLAST_PROGRESS_EVERY` so the
//! test is quick); none with `BALLAST_PROGRESS=off`; standard output is the same either way.
use std::process::Command;

const RUN: &str = "
model new
model seed 1
model domain extent 0 0.1 0 0.1 0 0.1 condition stop stop stop
ball generate number 400 radius 0.003 0.004 box 0 0.1 0 0.1 0 0.1
ball attribute density 2650
model gravity 0 0 -9.81
model cycle 6000
";

fn run(mode: &str) -> (String, String) {
    let d = std::env::temp_dir().join(format!("ballast-progress-{mode}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(d.join("p.dem"), RUN).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_ballast"))
        .args(["run", "p.dem"])
        .current_dir(&d)
        .env("BALLAST_PROGRESS", mode)
        .env("BALLAST_PROGRESS_EVERY", "0.02")
        .output()
        .unwrap();
    let _ = std::fs::remove_dir_all(&d);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    (
        String::from_utf8(out.stdout).unwrap(),
        String::from_utf8(out.stderr).unwrap(),
    )
}

#[test]
fn plain_lines_with_rate_and_eta_and_none_when_off() {
    let (out_plain, err) = run("plain");
    let lines: Vec<&str> = err
        .lines()
        .filter(|l| l.contains("/6000 steps ("))
        .collect();
    assert!(!lines.is_empty(), "no progress line in stderr:\n{err}");
    let mut last_done = 0;
    for l in &lines {
        assert!(l.starts_with("cycle: ") && l.contains(" steps/s"), "{l}");
        let done: u64 = l["cycle: ".len()..]
            .split('/')
            .next()
            .unwrap()
            .parse()
            .unwrap();
        assert!(done > last_done && done <= 6000, "{l}");
        last_done = done;
        let pct: f64 = l
            .split('(')
            .nth(1)
            .unwrap()
            .split('%')
            .next()
            .unwrap()
            .parse()
            .unwrap();
        assert!((pct - 100.0 * done as f64 / 6000.0).abs() <= 0.5, "{l}");
        if done < 6000 {
            assert!(l.contains("ETA"), "{l}");
        }
    }
    let (out_off, err_off) = run("off");
    assert!(!err_off.contains("steps/s"), "{err_off}");
    assert_eq!(
        out_plain, out_off,
        "progress must not touch standard output"
    );
}

/// `ball generate` and `ball expand` report progress too (placed balls; expansion rounds with
/// the porosity reached).
#[test]
fn generate_and_expand_show_progress() {
    let d = std::env::temp_dir().join(format!("ballast-progress-gen-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(
        d.join("g.dem"),
        "model new\nmodel domain extent 0 1 0 1 0 1\nball generate number 150000 radius 0.001 0.001 box 0 1 0 1 0 1\n\
         model new\nmodel domain extent 0 0.02 0 0.02 0 0.02 condition periodic periodic periodic\n\
         ball generate number 400 radius 0.0008 0.0012 box 0 0.02 0 0.02 0 0.02\nball expand porosity 0.45\n",
    )
    .unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_ballast"))
        .args(["run", "g.dem"])
        .current_dir(&d)
        .env("BALLAST_PROGRESS", "plain")
        .env("BALLAST_PROGRESS_EVERY", "0.005")
        .output()
        .unwrap();
    let _ = std::fs::remove_dir_all(&d);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    let gen: Vec<&str> = err
        .lines()
        .filter(|l| l.starts_with("generate: ") && l.contains("/150000 balls ("))
        .collect();
    assert!(!gen.is_empty(), "no generate progress line:\n{err}");
    let exp: Vec<&str> = err
        .lines()
        .filter(|l| l.starts_with("expand: ") && l.contains(" rounds"))
        .collect();
    assert!(!exp.is_empty(), "no expand progress line:\n{err}");
    assert!(
        exp.iter()
            .all(|l| l.contains("porosity 0.") && l.contains("(target 0.45)")),
        "{exp:?}"
    );
}
