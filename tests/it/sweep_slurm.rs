//! `ballast sweep` on a real Slurm cluster: a 4-task array submitted through `sweep slurm
//! --submit`, waited for (at most 120 s), merged, and compared with `sweep run` of the same
//! definition here: the merged tables must be equal byte for byte (every number to the bit).
//!
//! Needs a cluster (`ci/slurm-up.sh` makes a single-node one on this machine), so it is
//! ignored by default: `cargo test --test it -- --ignored sweep_slurm::` (.ci/run does).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

fn ballast(args: &[&str], dir: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ballast"))
        .args(args)
        .current_dir(dir)
        .env("BALLAST_PROGRESS", "off")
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

fn study(root: &Path, name: &str) -> PathBuf {
    let d = root.join(name);
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(d.join("task.rhai"), include_str!("../sweep_data/task.rhai")).unwrap();
    std::fs::write(d.join("sweep.rhai"), r#"#{ script: "task.rhai", out: "out", name: "ballast-ci", grid: #{ h: [0.1, 0.25] }, seeds: 2 }"#).unwrap();
    d
}

#[test]
#[ignore = "needs a Slurm cluster: ci/slurm-up.sh, then cargo test --test it -- --ignored sweep_slurm::"]
fn a_job_array_merges_to_the_same_tables_as_a_local_run() {
    let root = std::env::temp_dir().join(format!("ballast-sweep-slurm-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let local = study(&root, "local");
    let cluster = study(&root, "cluster");

    let o = ballast(&["sweep", "run", "sweep.rhai", "--workers", "2"], &local);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let o = ballast(&["sweep", "merge", "sweep.rhai"], &local);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));

    let o = ballast(
        &[
            "sweep",
            "slurm",
            "sweep.rhai",
            "--submit",
            "--time",
            "0:05:00",
            "--max-running",
            "2",
        ],
        &cluster,
    );
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let id = String::from_utf8_lossy(&o.stdout).trim().to_string();
    assert!(
        !id.is_empty() && id.chars().all(|c| c.is_ascii_digit()),
        "job id: {}",
        text(&o)
    );
    let script = std::fs::read_to_string(cluster.join("out/sweep.sbatch")).unwrap();
    assert!(script.contains("#SBATCH --array=0-3%2\n"), "{script}");

    // Wait for the array: every task done (status exits 0), or fail after 120 s with what
    // Slurm and the task folders say.
    let t0 = Instant::now();
    loop {
        let o = ballast(&["sweep", "status", "sweep.rhai"], &cluster);
        if o.status.code() == Some(0) {
            assert!(
                text(&o).contains("4 tasks: 4 done, 0 failed, 0 missing"),
                "{}",
                text(&o)
            );
            break;
        }
        assert!(
            !text(&o).contains("failed: see"),
            "a task failed on the cluster: {}",
            text(&o)
        );
        if t0.elapsed() > Duration::from_secs(120) {
            let q = Command::new("squeue")
                .output()
                .map(|o| text(&o))
                .unwrap_or_default();
            panic!(
                "the job array {id} did not finish in 120 s: {}\nsqueue:\n{q}",
                text(&o)
            );
        }
        std::thread::sleep(Duration::from_millis(500));
    }
    // Slurm ran every element: its output files exist.
    for e in 0..4 {
        assert!(
            cluster.join(format!("out/slurm/{id}_{e}.out")).is_file(),
            "element {e}"
        );
    }
    let o = ballast(&["sweep", "merge", "sweep.rhai"], &cluster);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    for f in [
        "merged.csv",
        "merged-summary.csv",
        "merged-summary.md",
        "merged.json",
    ] {
        let a = std::fs::read_to_string(local.join("out").join(f)).unwrap();
        let b = std::fs::read_to_string(cluster.join("out").join(f)).unwrap();
        assert_eq!(
            a, b,
            "{f} differs between the local run and the Slurm array"
        );
    }
    let csv = std::fs::read_to_string(cluster.join("out/merged.csv")).unwrap();
    assert_eq!(csv.lines().count(), 5, "{csv}");
    let _ = std::fs::remove_dir_all(&root);
}
