//! Slurm: an sbatch script for a job array over the task list (`sweep slurm`), its submission,
//! and the status of the tasks with the job's from `squeue`/`sacct`.

use super::{status, Sweep};
use std::path::{Path, PathBuf};
use std::process::Command;

/// Options of `sweep slurm`.
#[derive(Clone, Debug, Default)]
pub struct SlurmOptions {
    /// `--partition`.
    pub partition: Option<String>,
    /// `--time` (Slurm's format, e.g. `2:00:00`): the limit of one array element.
    pub time: Option<String>,
    /// `--account`.
    pub account: Option<String>,
    /// At most this many array elements run at once (`--array=...%K`).
    pub max_running: Option<usize>,
    /// The cluster's MaxArraySize (default: from `scontrol show config`, else 1001).
    pub max_array_size: Option<usize>,
    /// CPUs per array element (default 1: each task runs on one thread).
    pub cpus_per_task: Option<usize>,
    /// More `#SBATCH` options, verbatim (e.g. `--mem=2G`).
    pub extra: Vec<String>,
    /// Submit the script with `sbatch` and print the job id.
    pub submit: bool,
}

/// The job id of the last submission is kept here, for `sweep status`.
const JOB_FILE: &str = "slurm/job_id";

fn quote(s: &str) -> String {
    if !s.is_empty()
        && s.chars()
            .all(|c| c.is_alphanumeric() || "/._-=+:,@%".contains(c))
    {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', "'\\''"))
    }
}

/// MaxArraySize from `scontrol show config`, if Slurm answers.
fn cluster_max_array_size() -> Option<usize> {
    let out = Command::new("scontrol")
        .args(["show", "config"])
        .output()
        .ok()?;
    let text = String::from_utf8_lossy(&out.stdout);
    text.lines().find_map(|l| {
        let (k, v) = l.split_once('=')?;
        (k.trim() == "MaxArraySize")
            .then(|| v.trim().parse().ok())
            .flatten()
    })
}

/// Tasks per array element so that the array has at most `max_array_size` elements; and the
/// number of elements. Element `e` runs tasks `e*chunk .. (e+1)*chunk`.
pub fn chunking(tasks: usize, max_array_size: usize) -> (usize, usize) {
    let max = max_array_size.max(1);
    let chunk = tasks.div_ceil(max).max(1);
    (chunk, tasks.div_ceil(chunk))
}

/// The sbatch script for `s`: a job array whose element `e` runs `ballast sweep task FILE
/// --chunk C` (tasks `e*C ..`), from the folder `cwd`, with the executable `exe`.
pub fn slurm_script(
    s: &Sweep,
    o: &SlurmOptions,
    exe: &Path,
    cwd: &Path,
    max_array_size: usize,
) -> (String, usize, usize) {
    let (chunk, elements) = chunking(s.tasks.len(), max_array_size);
    let abs = |p: &Path| {
        if p.is_absolute() {
            p.to_path_buf()
        } else {
            cwd.join(p)
        }
    };
    let out = abs(&s.out);
    let mut t = String::from("#!/bin/bash\n");
    t += &format!("#SBATCH --job-name={}\n", quote(&s.name));
    t += &format!(
        "#SBATCH --array=0-{}{}\n",
        elements - 1,
        o.max_running.map(|k| format!("%{k}")).unwrap_or_default()
    );
    t += "#SBATCH --ntasks=1\n";
    t += &format!("#SBATCH --cpus-per-task={}\n", o.cpus_per_task.unwrap_or(1));
    t += &format!(
        "#SBATCH --output={}\n",
        quote(&out.join("slurm/%A_%a.out").to_string_lossy())
    );
    t += &format!("#SBATCH --chdir={}\n", quote(&cwd.to_string_lossy()));
    for (k, v) in [
        ("partition", &o.partition),
        ("time", &o.time),
        ("account", &o.account),
    ] {
        if let Some(v) = v {
            t += &format!("#SBATCH --{k}={}\n", quote(v));
        }
    }
    for e in &o.extra {
        t += &format!("#SBATCH {e}\n");
    }
    t += &format!(
        "# Written by `ballast sweep slurm`: {} tasks, {chunk} per array element; each task's log is in its folder (run.log).\n",
        s.tasks.len()
    );
    // The definition as named here: the job starts in `cwd` (--chdir).
    let mut cmd = vec![
        exe.to_string_lossy().into_owned(),
        "sweep".into(),
        "task".into(),
        s.file.to_string_lossy().into_owned(),
    ];
    cmd.extend(["--chunk".to_string(), chunk.to_string()]);
    for (n, v) in &s.sets {
        cmd.extend(["--set".to_string(), format!("{n}={v}")]);
    }
    t += &format!(
        "exec {}\n",
        cmd.iter().map(|a| quote(a)).collect::<Vec<_>>().join(" ")
    );
    (t, chunk, elements)
}

/// `sweep slurm`: writes OUT/sweep.sbatch; with `submit`, submits it and prints the job id.
pub fn main(s: &Sweep, o: &SlurmOptions) -> i32 {
    let (exe, cwd) = match (std::env::current_exe(), std::env::current_dir()) {
        (Ok(e), Ok(c)) => (e, c),
        (Err(e), _) | (_, Err(e)) => {
            eprintln!("error: cannot find the ballast executable or the working folder: {e}");
            return 1;
        }
    };
    let max = o
        .max_array_size
        .or_else(cluster_max_array_size)
        .unwrap_or(1001);
    let (text, chunk, elements) = slurm_script(s, o, &exe, &cwd, max);
    let path = s.out.join("sweep.sbatch");
    if let Err(e) = std::fs::create_dir_all(s.out.join("slurm"))
        .map_err(|e| e.to_string())
        .and_then(|_| crate::io::write_atomic(&path, text.as_bytes()).map_err(|e| e.to_string()))
    {
        eprintln!("error: cannot write {}: {e}", path.display());
        return 1;
    }
    eprintln!(
        "sweep {}: wrote {} ({} tasks as array 0-{}, {chunk} per element)",
        s.name,
        path.display(),
        s.tasks.len(),
        elements - 1
    );
    if !o.submit {
        println!("{}", path.display());
        return 0;
    }
    let out = match Command::new("sbatch").arg("--parsable").arg(&path).output() {
        Ok(o) => o,
        Err(e) => {
            eprintln!("error: cannot run sbatch: {e} (is Slurm installed here?)");
            return 1;
        }
    };
    if !out.status.success() {
        eprintln!(
            "error: sbatch failed: {}",
            String::from_utf8_lossy(&out.stderr).trim()
        );
        return 1;
    }
    let reply = String::from_utf8_lossy(&out.stdout);
    let id = reply.trim().split(';').next().unwrap_or("").to_string();
    if id.is_empty() || !id.chars().all(|c| c.is_ascii_digit()) {
        eprintln!("error: sbatch answered '{}', not a job id", reply.trim());
        return 1;
    }
    if let Err(e) = crate::io::write_atomic(&s.out.join(JOB_FILE), format!("{id}\n").as_bytes()) {
        eprintln!(
            "warning: cannot record the job id in {}: {e}",
            s.out.join(JOB_FILE).display()
        );
    }
    eprintln!(
        "sweep {}: submitted job {id}; `ballast sweep status {}` follows it",
        s.name,
        s.file.display()
    );
    println!("{id}");
    0
}

/// Counts of the job's array elements by state, from `squeue` (running or pending) or else
/// `sacct` (finished, where accounting is kept); None when neither answers.
fn job_states(id: &str) -> Option<(String, Vec<(String, usize)>)> {
    let count = |text: &str| {
        let mut m = std::collections::BTreeMap::<String, usize>::new();
        for l in text.lines() {
            if let Some(st) = l.split_whitespace().nth(1) {
                *m.entry(st.to_string()).or_default() += 1;
            }
        }
        m.into_iter().collect::<Vec<_>>()
    };
    if let Ok(o) = Command::new("squeue")
        .args(["-h", "-r", "-j", id, "-o", "%i %T"])
        .output()
    {
        let c = count(&String::from_utf8_lossy(&o.stdout));
        if o.status.success() && !c.is_empty() {
            return Some(("squeue".into(), c));
        }
    }
    if let Ok(o) = Command::new("sacct")
        .args(["-n", "-X", "-P", "-j", id, "-o", "JobID,State"])
        .output()
    {
        let c = count(&String::from_utf8_lossy(&o.stdout).replace('|', " "));
        if o.status.success() && !c.is_empty() {
            return Some(("sacct".into(), c));
        }
    }
    None
}

/// `sweep status`: done / failed / missing from the task folders, and the Slurm job's states
/// when a job was submitted and Slurm answers. Returns 0 when every task is done, else 1.
pub fn print_status(s: &Sweep) -> i32 {
    let (d, f, m, failed) = status(s);
    println!(
        "sweep {}: {} tasks: {d} done, {f} failed, {m} missing",
        s.name,
        s.tasks.len()
    );
    for (i, log) in &failed {
        println!("  task {i} failed: see {}", log.display());
    }
    let job: PathBuf = s.out.join(JOB_FILE);
    if let Ok(id) = std::fs::read_to_string(&job) {
        let id = id.trim();
        match job_states(id) {
            Some((from, c)) => {
                let parts: Vec<String> = c.iter().map(|(st, n)| format!("{n} {st}")).collect();
                println!("Slurm job {id} ({from}): {}", parts.join(", "));
            }
            None => {
                println!("Slurm job {id}: no longer queued (squeue and sacct know nothing more)")
            }
        }
    }
    i32::from(d < s.tasks.len())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chunks_cover_every_task_once() {
        assert_eq!(chunking(4, 1001), (1, 4));
        assert_eq!(chunking(1001, 1001), (1, 1001));
        assert_eq!(chunking(1002, 1001), (2, 501));
        assert_eq!(chunking(10, 3), (4, 3));
        for (n, max) in [(10, 3), (7, 7), (5000, 1001), (1, 1)] {
            let (c, e) = chunking(n, max);
            assert!(e <= max, "{n} {max}");
            assert!(
                e * c >= n && (e - 1) * c < n,
                "{n} {max}: every element has a task"
            );
        }
    }

    #[test]
    fn quoting() {
        assert_eq!(quote("/a/b.rhai"), "/a/b.rhai");
        assert_eq!(quote("a b"), "'a b'");
        assert_eq!(quote("it's"), "'it'\\''s'");
    }
}
