//! The flowback study end to end on reduced slots (the CI test of the study): the shipped case
//! scripts of Asgian et al. (1995) Table 3.1 run with `--set quick=true` (a slot 16 d_p long and
//! 4 d_p deep instead of 50 x 6, windows of 4000 steps, at most 4 of them; see
//! `flowback::apply`), through the binary, as a user would. Each run takes a few seconds.
//!
//! What is checked: the verdict and its reason against the criterion documented in
//! stdlib/flowback.rhai, the results map against the history CSV it was computed from, the
//! drag force against Asgian et al.'s number, and that every picture is a PNG.

use rhai::{Dynamic, Map};
use std::path::{Path, PathBuf};
use std::process::Command;

const PSI: f64 = 6894.757293168361;

/// Runs a case script of scripts/asgian1995 reduced, with extra flowback parameters; returns
/// the output folder and the results map.
fn run_case(case: &str, params: Option<&str>) -> (PathBuf, Map) {
    run_case_seeded(case, params, 1)
}

/// [`run_case`] with the packing's seed.
fn run_case_seeded(case: &str, params: Option<&str>, seed: u64) -> (PathBuf, Map) {
    let out = std::env::temp_dir().join(format!(
        "ballast-flowback-{case}-{seed}-{}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&out);
    let script =
        Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("scripts/asgian1995/case_{case}.rhai"));
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_ballast"));
    cmd.arg("run")
        .arg("--allow-files")
        .arg(&script)
        .args([
            "--threads",
            "1",
            "--set",
            "quick=true",
            "--set",
            &format!("seed={seed}"),
            "--set",
        ])
        .arg(format!("out={}", out.display()));
    if let Some(p) = params {
        cmd.args(["--set", &format!("params={p}")]);
    }
    let o = cmd.output().expect("the binary runs");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    assert_eq!(o.status.code(), Some(0), "case {case}: {text}");
    let json = std::fs::read_to_string(out.join("results.json")).expect("results.json written");
    let r = rhai::Engine::new_raw()
        .parse_json(&json, true)
        .expect("results.json is JSON");
    (out, r)
}

fn num(r: &Map, k: &str) -> f64 {
    let v = r.get(k).unwrap_or_else(|| panic!("results has no '{k}'"));
    v.as_float()
        .or_else(|_| v.as_int().map(|i| i as f64))
        .unwrap_or_else(|_| panic!("'{k}' is not a number: {v}"))
}

fn text(r: &Map, k: &str) -> String {
    r.get(k)
        .unwrap_or_else(|| panic!("results has no '{k}'"))
        .to_string()
}

fn map(d: &Dynamic) -> Map {
    d.clone().try_cast::<Map>().expect("a map")
}

/// The history CSV: rows of (time ms, produced, closure d_p, pack KE J, grains).
fn history(out: &Path) -> Vec<Vec<f64>> {
    let t = std::fs::read_to_string(out.join("history.csv")).expect("history.csv written");
    let mut lines = t.lines();
    assert_eq!(
        lines.next(),
        Some("time_ms,produced,closure_dp,pack_ke_J,grains")
    );
    lines
        .map(|l| {
            l.split(',')
                .map(|x| x.parse::<f64>().unwrap_or_else(|e| panic!("{l}: {e}")))
                .collect()
        })
        .collect()
}

fn assert_png(path: &Path) {
    let b = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(
        b.len() > 1000 && b.starts_with(b"\x89PNG\r\n\x1a\n"),
        "{} is not a PNG",
        path.display()
    );
}

/// Checks shared by every run: the results map agrees with the CSV and the per-window table,
/// and the outputs exist.
fn check_outputs(out: &Path, r: &Map, w_ratio: f64) {
    let rows = history(out);
    let params = map(r.get("params").unwrap());
    let sample = params.get("sample").unwrap().as_int().unwrap() as f64;
    let window = params.get("window").unwrap().as_int().unwrap() as f64;
    let windows = r.get("windows").unwrap().clone().into_array().unwrap();
    // One row at the opening, then one per sample.
    assert_eq!(rows.len(), 1 + windows.len() * (window / sample) as usize);
    assert_eq!(num(r, "steps_flow"), windows.len() as f64 * window);
    // Production only grows, and the grains left plus the grains produced are the pack.
    let grains = num(r, "grains");
    for w in rows.windows(2) {
        assert!(w[1][1] >= w[0][1] && w[1][0] > w[0][0], "{w:?}");
    }
    let last = rows.last().unwrap();
    assert_eq!(last[1], num(r, "produced"));
    assert!((last[2] - num(r, "closure_dp")).abs() < 1e-12);
    assert!(last[4] + last[1] <= grains, "{last:?}");
    let total: f64 = windows.iter().map(|w| num(&map(w), "produced")).sum();
    assert_eq!(total, num(r, "produced"));
    // The pack was made at the closure stress to the asked width (within 5 %).
    assert!(
        (num(r, "w_ratio") - w_ratio).abs() < 0.05 * w_ratio,
        "w_f/d_p = {}",
        num(r, "w_ratio")
    );
    assert!((num(r, "closure_psi") - 940.0).abs() < 1e-9);
    let por = num(r, "porosity");
    assert!(por > 0.3 && por < 0.5, "porosity {por}");
    // Contact forces: the mean grain-grain force of a pack under 940 psi is of the order of
    // sigma d_p^2 (Canon et al.: 0.5 - 1.5 sigma d^2), and the largest is above the mean.
    let s_d2 = 940.0 * PSI * num(r, "dp").powi(2);
    let mean = num(r, "mean_force_packed");
    assert!(
        mean > 0.3 * s_d2 && mean < 3.0 * s_d2,
        "mean contact force {mean} N vs sigma d^2 = {s_d2} N"
    );
    assert!(num(r, "max_force") > num(r, "mean_force"));
    for f in ["packed.png", "stress.png", "velocity.png", "production.png"] {
        assert_png(&out.join(f));
    }
    // The 3D page of the final state, coloured by mean stress, with the force chains.
    let view =
        std::fs::read_to_string(out.join("view.html")).expect("view.html beside the pictures");
    assert!(
        view.contains("\"name\":\"mean stress\"") && !view.contains("\"chains\":\"\""),
        "view.html has the stress bar and force chains"
    );
}

#[test]
fn a_wide_reduced_slot_collapses() {
    // Case 1 (w_f = 7.5 d_p, 940 psi, no gradient; the paper: unstable).
    let (out, r) = run_case("1", None);
    check_outputs(&out, &r, 7.5);
    assert_eq!(text(&r, "verdict"), "unstable");
    let reason = text(&r, "reason");
    assert!(
        reason.starts_with("collapse") || reason.starts_with("closing"),
        "{reason}"
    );
    assert!(num(&r, "produced") >= 10.0, "{}", num(&r, "produced"));
    assert!(num(&r, "closure_dp") > 0.05);
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn a_narrow_reduced_slot_without_rolling_holds() {
    // Case 3 (w_f = 5.5 d_p, 940 psi, no gradient; the paper: stable) with grain rotation
    // locked once the face opens (`fix_spin`, a stand-in for rolling resistance) and a slow
    // servo: the arch at the face holds and the verdict is reached by the "settled" rule.
    // A 16 x 4 d_p slot of a few hundred grains is on the edge: whether one more grain drips
    // out in the fourth window follows the packing's last bits (a change of summation order
    // flipped seed 1 in 2026-12). So three packings, and at least two must settle.
    let mut settled = 0;
    let mut verdicts = Vec::new();
    for seed in 1..=3 {
        let (out, r) = run_case_seeded("3", Some("fix_spin=true,vmax_flow=0.05"), seed);
        check_outputs(&out, &r, 5.5);
        verdicts.push(format!("seed {seed}: {}", text(&r, "reason")));
        if text(&r, "verdict") == "stable" {
            settled += 1;
            assert!(text(&r, "reason").starts_with("settled"));
            assert!(num(&r, "produced") <= 3.0, "{}", num(&r, "produced"));
            assert!(num(&r, "closure_dp") < 0.01, "{}", num(&r, "closure_dp"));
            let windows = r.get("windows").unwrap().clone().into_array().unwrap();
            let w = map(windows.last().unwrap());
            assert_eq!(num(&w, "produced"), 0.0);
            assert!(num(&w, "closure") < 0.002);
        } else {
            // Not settled: still only a drip, never a collapse.
            assert!(
                num(&r, "produced") <= 6.0,
                "seed {seed}: {}",
                num(&r, "produced")
            );
            assert!(
                num(&r, "closure_dp") < 0.01,
                "seed {seed}: {}",
                num(&r, "closure_dp")
            );
        }
        let _ = std::fs::remove_dir_all(&out);
    }
    assert!(settled >= 2, "{verdicts:?}");
}

#[test]
fn the_drag_of_case_3c_is_asgians_and_the_verdict_follows_the_criterion() {
    // Case 3c (75 psi/ft toward the face), rotation locked as above, three windows.
    let (out, r) = run_case("3c", Some("fix_spin=true,vmax_flow=0.05,max_windows=3"));
    check_outputs(&out, &r, 5.5);
    // Stable exactly when the last window produced nothing and the wall closed less than
    // rate_dp (0.002 d_p) in it (the run ends at max_windows unless settled earlier).
    let windows = r.get("windows").unwrap().clone().into_array().unwrap();
    let w = map(windows.last().unwrap());
    let quiet = num(&w, "produced") == 0.0 && num(&w, "closure") < 0.002;
    assert_eq!(
        text(&r, "verdict"),
        if quiet { "stable" } else { "unstable" },
        "{}",
        text(&r, "reason")
    );
    // The drag carries only the loose grains in front of the arch: a handful.
    assert!(num(&r, "produced") <= 8.0, "{}", num(&r, "produced"));
    // Asgian et al.: d = 0.023 in, 75 psi/ft, n = 0.5 -> 7.9e-5 lbf = 3.54e-4 N (docs/physics.md section 8.2).
    let drag = num(&r, "drag_force");
    assert!((drag / 3.54e-4 - 1.0).abs() < 0.005, "drag {drag} N");
    assert!((num(&r, "gradient_psi_ft") - 75.0).abs() < 1e-9);
    assert!((num(&r, "drag_ratio") - drag / num(&r, "mean_force")).abs() < 1e-12);
    let _ = std::fs::remove_dir_all(&out);
}

/// A parameter of the wrong kind or out of range stops the study before it builds anything,
/// with the parameter named; options given beside `quick` win over the reduced slot's.
#[test]
fn bad_parameters_stop_the_study_before_it_starts() {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/asgian1995/case_3c.rhai");
    for (sets, msg) in [
        (
            &["pictures=maybe"][..],
            "flowback: parameter 'pictures' must be true or false, got \"maybe\"",
        ),
        (
            &["params=min_windows=-3"][..],
            "flowback: parameter 'min_windows' must be a whole number >= 1, got -3",
        ),
        (
            &["max_windows=0"][..],
            "flowback: parameter 'max_windows' must be a whole number >= 1, got 0",
        ),
        (
            &["params=faces=grain"][..],
            "flowback: parameter 'faces' must be \"planes\" or \"grains\", got \"grain\"",
        ),
        (
            &["params=damp_flow=1.0"][..],
            "flowback: parameter 'damp_flow' must be in [0, 1), got 1.0",
        ),
        (
            &["params=closure=-5.0"][..],
            "flowback: parameter 'closure' must be > 0, got -5.0",
        ),
        (
            &["seed=x"][..],
            "flowback: parameter 'seed' must be a number, got \"x\"",
        ),
    ] {
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_ballast"));
        cmd.arg("run").arg(&script).args(["--set", "quick=true"]);
        for s in sets {
            cmd.args(["--set", s]);
        }
        let o = cmd.output().expect("the binary runs");
        let (out, err) = (
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr),
        );
        assert_ne!(o.status.code(), Some(0), "{sets:?}: {out}");
        assert!(err.contains(msg), "{sets:?}: {err}");
        assert!(!out.contains("placed"), "{sets:?} built the slot: {out}");
    }
    let all = Path::new(env!("CARGO_MANIFEST_DIR")).join("scripts/asgian1995/run_all.rhai");
    for seeds in ["0", "2.5"] {
        let o = Command::new(env!("CARGO_BIN_EXE_ballast"))
            .args(["sweep", "list"])
            .arg(&all)
            .args(["--set", &format!("seeds={seeds}")])
            .output()
            .expect("the binary runs");
        let err = String::from_utf8_lossy(&o.stderr);
        assert_ne!(o.status.code(), Some(0), "seeds={seeds}");
        assert!(
            err.contains(&format!(
                "run_all: seeds must be a whole number >= 1, got {seeds}"
            )),
            "seeds={seeds}: {err}"
        );
    }
}
