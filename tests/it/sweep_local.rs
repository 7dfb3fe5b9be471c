//! `ballast sweep` on this machine, through the binary: the task list, running with workers,
//! resume after an interrupt (no task lost, none run twice to completion), a failing task,
//! definition errors before anything runs, `sweep task` from SLURM_ARRAY_TASK_ID with chunks,
//! the sbatch script, status and merge.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

fn ballast(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ballast"))
        .args(args)
        .current_dir(dir)
        .env("BALLAST_PROGRESS", "plain")
        .env_remove("SLURM_ARRAY_TASK_ID")
        .output()
        .expect("the binary runs")
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ballast-sweep-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The task script: a ball dropped from `h + seed` mm (see the file).
const TASK: &str = include_str!("../sweep_data/task.rhai");

fn setup(d: &Path, def: &str) {
    std::fs::write(d.join("task.rhai"), TASK).unwrap();
    std::fs::write(d.join("sweep.rhai"), def).unwrap();
}

fn counts(counter: &Path) -> std::collections::BTreeMap<String, usize> {
    let mut m = std::collections::BTreeMap::new();
    for l in std::fs::read_to_string(counter).unwrap_or_default().lines() {
        *m.entry(l.to_string()).or_insert(0) += 1;
    }
    m
}

#[test]
fn list_run_merge_and_the_numbers() {
    let d = tmp("basic");
    setup(
        &d,
        r#"#{ script: "task.rhai", out: "out", grid: #{ h: [0.1, 0.2] }, seeds: 2, folder: "h{h}/seed{seed}" }"#,
    );
    let o = ballast(&["sweep", "list", "sweep.rhai"], &d);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let out = String::from_utf8_lossy(&o.stdout).to_string();
    assert_eq!(
        out,
        "sweep.rhai: 4 tasks, writing under out\n0  h=0.1 seed=1  out/h0.1/seed1\n1  h=0.1 seed=2  out/h0.1/seed2\n2  h=0.2 seed=1  out/h0.2/seed1\n3  h=0.2 seed=2  out/h0.2/seed2\n"
    );
    let o = ballast(&["sweep", "run", "sweep.rhai", "--workers", "2"], &d);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(
        text(&o).contains("4 of 4 tasks done, 0 failed"),
        "{}",
        text(&o)
    );
    assert!(d.join("out/h0.2/seed1/run.log").is_file());
    let o = ballast(&["sweep", "merge", "sweep.rhai"], &d);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    // Free fall for 0.02 s (the ball is far above the plane): z = z0 - g t^2 / 2, vz = -g t,
    // to the integrator's O(dt) error (semi-implicit Euler: 1e-5 s steps, < 1e-5 m).
    let csv = std::fs::read_to_string(d.join("out/merged.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some("task,h,seed,steps,verdict,vz,z,z0"));
    for (k, l) in lines.enumerate() {
        let c: Vec<&str> = l.split(',').collect();
        assert_eq!(c[0], k.to_string());
        let z0: f64 = c[7].parse().unwrap();
        let expect = [0.1, 0.1, 0.2, 0.2][k] + 0.001 * [1.0, 2.0, 1.0, 2.0][k];
        assert_eq!(z0, expect, "{l}");
        let z: f64 = c[6].parse().unwrap();
        let vz: f64 = c[5].parse().unwrap();
        assert!(
            (z - (z0 - 0.5 * 9.81 * 0.02f64.powi(2))).abs() < 1e-5,
            "{l}"
        );
        assert!((vz + 9.81 * 0.02).abs() < 1e-9, "{l}");
        assert_eq!(c[4], "high");
    }
    // The summary: two combinations (h), two seeds each; z0 = h + 1.5 mm on average.
    let sum = std::fs::read_to_string(d.join("out/merged-summary.csv")).unwrap();
    let rows: Vec<&str> = sum.lines().collect();
    assert_eq!(rows.len(), 3, "{sum}");
    assert!(
        rows[0].starts_with("h,runs,steps.mean,steps.std,steps.min,steps.max,verdict=high,vz.mean"),
        "{sum}"
    );
    let h2: Vec<&str> = rows[2].split(',').collect();
    assert_eq!(
        &h2[..7],
        &["0.2", "2", "2000.0", "0.0", "2000.0", "2000.0", "1.0"],
        "{sum}"
    );
    let md = std::fs::read_to_string(d.join("out/merged-summary.md")).unwrap();
    assert!(md.starts_with("| h | runs | steps (mean ± sd) | verdict | vz (mean ± sd) | z (mean ± sd) | z0 (mean ± sd) |\n|---|"), "{md}");
    assert!(md.contains("| 0.1 | 2 | 2000 ± 0 | high 2/2 |"), "{md}");
    assert!(md.contains("| 0.1 | 2 | 2000 ± 0 | high 2/2 | -0.1962 ± 0 | 0.09954 ± 7.1e-4 | 0.1015 ± 7.1e-4 |\n"), "{md}");
    let js = std::fs::read_to_string(d.join("out/merged.json")).unwrap();
    assert!(js.starts_with("{\"sweep\":\"sweep\",\"tasks\":[{\"index\":0,\"folder\":\"out/h0.1/seed1\",\"params\":{\"h\":0.1,\"seed\":1},\"results\":{"), "{js}");
    // A rerun finds everything done and runs nothing.
    let o = ballast(&["sweep", "run", "sweep.rhai"], &d);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(
        text(&o).contains("4 done already; running 0"),
        "{}",
        text(&o)
    );
    let o = ballast(&["sweep", "status", "sweep.rhai"], &d);
    assert_eq!(
        String::from_utf8_lossy(&o.stdout),
        "sweep sweep: 4 tasks: 4 done, 0 failed, 0 missing\n"
    );
    assert_eq!(o.status.code(), Some(0));
    // The same from another folder (as a cluster node names the definition by another path).
    let name = format!("{}/sweep.rhai", d.file_name().unwrap().to_string_lossy());
    let o = ballast(&["sweep", "status", &name], d.parent().unwrap());
    assert_eq!(
        String::from_utf8_lossy(&o.stdout),
        "sweep sweep: 4 tasks: 4 done, 0 failed, 0 missing\n",
        "{}",
        text(&o)
    );
}

#[test]
fn resume_after_an_interrupt_runs_no_task_twice() {
    let d = tmp("resume");
    let counter = d.join("runs.txt");
    setup(
        &d,
        &format!(
            r#"#{{ script: "task.rhai", out: "out", seeds: 6, set: #{{ delay: 0.4, counter: "{}" }} }}"#,
            counter.display()
        ),
    );
    let mut child = Command::new(env!("CARGO_BIN_EXE_ballast"))
        .args(["sweep", "run", "sweep.rhai", "--workers", "2"])
        .current_dir(&d)
        .env("BALLAST_PROGRESS", "off")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // Interrupt (SIGINT, as Ctrl-C) once two tasks are complete, while others run.
    let t0 = Instant::now();
    while counts(&counter).len() < 2 {
        assert!(t0.elapsed() < Duration::from_secs(60), "no task finished");
        std::thread::sleep(Duration::from_millis(20));
    }
    let ok = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(ok.success());
    let st = child.wait().unwrap();
    assert_eq!(st.code(), Some(1), "an interrupted sweep ends with 1");
    let first = counts(&counter);
    assert!(first.len() >= 2 && first.len() < 6, "{first:?}");
    let o = ballast(&["sweep", "status", "sweep.rhai"], &d);
    let s = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(
        s.contains(&format!(
            "{} done, 0 failed, {} missing",
            first.len(),
            6 - first.len()
        )),
        "{s} {first:?}"
    );
    // No stray task went on running after the interrupt.
    std::thread::sleep(Duration::from_millis(800));
    assert_eq!(
        counts(&counter),
        first,
        "a task outlived the interrupted sweep"
    );
    let o = ballast(&["sweep", "run", "sweep.rhai", "--workers", "2"], &d);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(
        text(&o).contains(&format!(
            "{} done already; running {}",
            first.len(),
            6 - first.len()
        )),
        "{}",
        text(&o)
    );
    let all = counts(&counter);
    assert_eq!(all.len(), 6, "{all:?}");
    assert!(
        all.values().all(|&n| n == 1),
        "a task ran to completion twice: {all:?}"
    );
}

#[test]
fn a_failing_task_is_reported_and_the_others_go_on() {
    let d = tmp("fail");
    setup(
        &d,
        r#"#{ script: "task.rhai", out: "out", seeds: [1, 2, 3], set: #{ fail_seed: 2 } }"#,
    );
    let o = ballast(&["sweep", "run", "sweep.rhai", "--workers", "1"], &d);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let t = text(&o);
    assert!(
        t.contains("task 1 failed (exit code 2); see out/seed=2/run.log"),
        "{t}"
    );
    assert!(t.contains("2 of 3 tasks done, 1 failed"), "{t}");
    let log = std::fs::read_to_string(d.join("out/seed=2/run.log")).unwrap();
    assert!(log.contains("deliberate failure of seed 2"), "{log}");
    assert!(
        d.join("out/seed=3/results.json").is_file(),
        "the task after the failure ran"
    );
    let o = ballast(&["sweep", "status", "sweep.rhai"], &d);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        text(&o).contains(
            "3 tasks: 2 done, 1 failed, 0 missing\n  task 1 failed: see out/seed=2/run.log"
        ),
        "{}",
        text(&o)
    );
    // A plain rerun keeps the failure; merge merges the others and says what is missing.
    let o = ballast(&["sweep", "run", "sweep.rhai"], &d);
    assert!(
        text(&o).contains("1 failed (kept; --retry-failed reruns them); running 0"),
        "{}",
        text(&o)
    );
    let o = ballast(&["sweep", "merge", "sweep.rhai"], &d);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(
        text(&o).contains("merged 2 of 3 tasks") && text(&o).contains("0 missing, 1 failed"),
        "{}",
        text(&o)
    );
    // Fixed (the definition's `set` changes, so every task's command changes): all rerun.
    setup(
        &d,
        r#"#{ script: "task.rhai", out: "out", seeds: [1, 2, 3], set: #{ fail_seed: 0 } }"#,
    );
    let o = ballast(&["sweep", "run", "sweep.rhai", "--retry-failed"], &d);
    assert_eq!(
        o.status.code(),
        Some(1),
        "changed commands count as missing, not failed: {}",
        text(&o)
    );
    assert!(
        text(&o).contains("0 done already; running 0"),
        "{}",
        text(&o)
    );
    let o = ballast(&["sweep", "run", "sweep.rhai"], &d);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(
        text(&o).contains("3 of 3 tasks done, 0 failed"),
        "{}",
        text(&o)
    );
}

#[test]
fn retry_failed_reruns_only_the_failed() {
    let d = tmp("retry");
    let counter = d.join("runs.txt");
    // The failure depends on a file, not on the definition, so the commands stay the same.
    let task = TASK.replace(
        "if is_def_var(\"fail_seed\")",
        "if file_exists(`${out}/../../fail`) && is_def_var(\"fail_seed\")",
    );
    std::fs::write(d.join("task.rhai"), task).unwrap();
    std::fs::write(
        d.join("sweep.rhai"),
        format!(r#"#{{ script: "task.rhai", out: "out", seeds: 3, set: #{{ fail_seed: 3, counter: "{}" }} }}"#, counter.display()),
    )
    .unwrap();
    std::fs::write(d.join("fail"), "").unwrap();
    let o = ballast(&["sweep", "run", "sweep.rhai", "--workers", "2"], &d);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    std::fs::remove_file(d.join("fail")).unwrap();
    let o = ballast(&["sweep", "run", "sweep.rhai", "--retry-failed"], &d);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(
        text(&o).contains("2 done already, 1 failed (rerun now); running 1"),
        "{}",
        text(&o)
    );
    let c = counts(&counter);
    assert_eq!(c.len(), 3, "{c:?}");
    assert!(c.values().all(|&n| n == 1), "{c:?}");
}

#[test]
fn definition_errors_come_before_anything_runs() {
    let d = tmp("errors");
    std::fs::write(d.join("task.rhai"), TASK).unwrap();
    let cases: &[(&str, &str)] = &[
        // unknown parameter: not declared in `params`
        (
            "#{ script: \"task.rhai\", out: \"out\",\n   params: #{ h: \"drop height, m\", seed: \"seed\" },\n   grid: #{ hh: [0.1] } }",
            "s.rhai:3:13: error: grid: unknown parameter 'hh' (the definition's `params` declares: h, seed)",
        ),
        // unknown parameter: the script never mentions it
        ("#{ script: \"task.rhai\", out: \"out\", grid: #{ height: [0.1, 0.2] } }", "s.rhai:1:46: error: parameter 'height' is not used by the script 'task.rhai'"),
        // not an identifier
        ("#{ script: \"task.rhai\", out: \"out\", grid: #{ \"2h\": [0.1] } }", "error: grid: '2h' is not a valid parameter name"),
        // empty grid
        ("#{ script: \"task.rhai\", out: \"out\",\n  grid: #{ h: [] } }", "s.rhai:2:12: error: grid: the list of 'h' is empty, so the grid has no task"),
        ("#{ script: \"task.rhai\", out: \"out\", seeds: 0 }", "error: 'seeds' is 0: the sweep needs at least one seed"),
        ("#{ script: \"task.rhai\", out: \"out\" }", "error: the sweep has no parameter: give `grid`, `cases` or `seeds`"),
        // missing script
        ("#{ script: \"nope.rhai\", out: \"out\", seeds: 2 }", "s.rhai:1:4: error: task 0: the script 'nope.rhai' does not exist"),
        ("#{ out: \"out\", seeds: 2 }", "error: the sweep definition needs `script`"),
        // other mistakes
        ("#{ script: \"task.rhai\", out: \"out\", seeds: 2, sedes: 3 }", "s.rhai:1:47: error: unknown key 'sedes' in the sweep definition"),
        ("#{ script: \"task.rhai\", out: \"out\", seeds: 2, folder: \"same\" }", "error: tasks 0 and 1 would both write to 'out/same'"),
        ("let x = ;\n#{}", "s.rhai:1:9: error:"),
        ("42", "error: a sweep definition must end with a map"),
    ];
    for (def, want) in cases {
        std::fs::write(d.join("s.rhai"), def).unwrap();
        for sub in ["list", "run"] {
            let o = ballast(&["sweep", sub, "s.rhai"], &d);
            assert_eq!(o.status.code(), Some(2), "{def}: {}", text(&o));
            let e = String::from_utf8_lossy(&o.stderr).to_string();
            assert!(e.contains(want), "{def}\nwanted: {want}\ngot: {e}");
        }
        assert!(!d.join("out").exists(), "{def}: something ran");
    }
    let o = ballast(&["sweep", "list", "missing.rhai"], &d);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o).contains("cannot read the sweep definition 'missing.rhai'"),
        "{}",
        text(&o)
    );
    let o = ballast(&["sweep", "frobnicate", "s.rhai"], &d);
    assert!(
        o.status.code() == Some(2) && text(&o).contains("unknown sweep subcommand 'frobnicate'"),
        "{}",
        text(&o)
    );
    let o = ballast(&["sweep", "run", "s.rhai", "--workers", "zero"], &d);
    assert!(
        o.status.code() == Some(2)
            && text(&o).contains("--workers: expected a whole number, got 'zero'"),
        "{}",
        text(&o)
    );
}

#[test]
fn set_values_reach_the_definition() {
    let d = tmp("sets");
    setup(&d, "let n = if is_def_var(\"seeds\") { seeds } else { 2 };\n#{ script: \"task.rhai\", out: `out${n}`, seeds: n }");
    let o = ballast(&["sweep", "list", "sweep.rhai", "--set", "seeds=3"], &d);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(
        String::from_utf8_lossy(&o.stdout).starts_with("sweep.rhai: 3 tasks, writing under out3\n"),
        "{}",
        text(&o)
    );
}

#[test]
fn sweep_task_reads_the_array_index_and_runs_its_chunk() {
    let d = tmp("task");
    let counter = d.join("runs.txt");
    setup(
        &d,
        &format!(
            r#"#{{ script: "task.rhai", out: "out", seeds: 5, set: #{{ counter: "{}" }} }}"#,
            counter.display()
        ),
    );
    let task = |env: Option<&str>, extra: &[&str]| {
        let mut c = Command::new(env!("CARGO_BIN_EXE_ballast"));
        c.args(["sweep", "task", "sweep.rhai"])
            .args(extra)
            .current_dir(&d)
            .env_remove("SLURM_ARRAY_TASK_ID");
        if let Some(e) = env {
            c.env("SLURM_ARRAY_TASK_ID", e);
        }
        c.output().unwrap()
    };
    // Array element 1 of chunks of 2: tasks 2 and 3.
    let o = task(Some("1"), &["--chunk", "2"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let ran: Vec<String> = counts(&counter).into_keys().collect();
    assert_eq!(ran, ["out/seed=3", "out/seed=4"]);
    // The last element of chunks of 2 holds one task (4).
    let o = task(Some("2"), &["--chunk", "2"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert_eq!(counts(&counter).len(), 3);
    // A resubmitted element skips its done tasks.
    let o = task(Some("1"), &["--chunk", "2"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(
        text(&o).contains("task 2: already done (out/seed=3)"),
        "{}",
        text(&o)
    );
    assert!(
        counts(&counter).values().all(|&n| n == 1),
        "{:?}",
        counts(&counter)
    );
    assert!(d.join("out/seed=5/sweep.done").is_file());
    // --task picks one task; past the end and without an index are errors.
    let o = task(None, &["--task", "0"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(d.join("out/seed=1/sweep.done").is_file());
    let o = task(Some("18446744073709551615"), &["--chunk", "3"]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let o = task(Some("9"), &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o).contains("task 9 is past the end of the list (5 tasks, 0 to 4)"),
        "{}",
        text(&o)
    );
    let o = task(None, &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o).contains("needs --task I, or SLURM_ARRAY_TASK_ID"),
        "{}",
        text(&o)
    );
    let o = ballast(&["sweep", "status", "sweep.rhai"], &d);
    assert!(
        text(&o).contains("5 tasks: 4 done, 0 failed, 1 missing"),
        "{}",
        text(&o)
    );
}

#[test]
fn the_sbatch_script_chunks_past_max_array_size() {
    let d = tmp("sbatch");
    setup(
        &d,
        r#"#{ script: "task.rhai", out: "out", seeds: 7, name: "drop" }"#,
    );
    let o = ballast(
        &[
            "sweep",
            "slurm",
            "sweep.rhai",
            "--max-array-size",
            "3",
            "--partition",
            "debug",
            "--time",
            "0:10:00",
            "--max-running",
            "2",
            "--sbatch-option",
            "--mem=1G",
            "--set",
            "x=1",
        ],
        &d,
    );
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let s = std::fs::read_to_string(d.join("out/sweep.sbatch")).unwrap();
    let cwd = &d;
    // 7 tasks, at most 3 elements: 3 tasks per element, elements 0-2.
    assert!(s.contains("#SBATCH --array=0-2%2\n"), "{s}");
    assert!(s.contains("#SBATCH --job-name=drop\n#SBATCH --array=0-2%2\n#SBATCH --ntasks=1\n#SBATCH --cpus-per-task=1\n"), "{s}");
    assert!(
        s.contains("#SBATCH --partition=debug\n#SBATCH --time=0:10:00\n#SBATCH --mem=1G\n"),
        "{s}"
    );
    assert!(
        s.contains(&format!("#SBATCH --chdir={}\n", cwd.display())),
        "{s}"
    );
    assert!(
        s.contains(" sweep task sweep.rhai --chunk 3 --set x=1\n"),
        "{s}"
    );
    assert!(s.starts_with("#!/bin/bash\n"));
}

#[test]
fn no_task_outlives_a_killed_sweep() {
    let d = tmp("kill9");
    let counter = d.join("runs.txt");
    setup(
        &d,
        &format!(
            r#"#{{ script: "task.rhai", out: "out", seeds: 2, set: #{{ delay: 2.0, counter: "{}" }} }}"#,
            counter.display()
        ),
    );
    let mut child = Command::new(env!("CARGO_BIN_EXE_ballast"))
        .args(["sweep", "run", "sweep.rhai", "--workers", "2"])
        .current_dir(&d)
        .env("BALLAST_PROGRESS", "off")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // Both tasks have started (their logs exist); then the sweep is killed outright.
    let t0 = Instant::now();
    while !(d.join("out/seed=1/run.log").is_file() && d.join("out/seed=2/run.log").is_file()) {
        assert!(
            t0.elapsed() < Duration::from_secs(30),
            "the tasks did not start"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(200));
    child.kill().unwrap();
    child.wait().unwrap();
    // The tasks would have finished 2 s after they started: they died with the sweep.
    std::thread::sleep(Duration::from_millis(2500));
    assert_eq!(
        counts(&counter).len(),
        0,
        "a task ran on after its sweep was killed"
    );
    let o = ballast(&["sweep", "status", "sweep.rhai"], &d);
    assert!(
        text(&o).contains("2 tasks: 0 done, 0 failed, 2 missing"),
        "{}",
        text(&o)
    );
}
