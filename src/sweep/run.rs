//! Running tasks: one `ballast run` process per task (this very executable), its output in the
//! task's `run.log`, and the completion marker written atomically after the run.

use super::{state, State, Sweep, Task, DONE, FAILED, LOG, RESULTS};
use crate::io::progress::Progress;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Options of `sweep run`.
#[derive(Clone, Debug)]
pub struct LocalOptions {
    /// Processes at a time.
    pub workers: usize,
    /// Rerun only the tasks whose last run failed (the others are left as they are).
    pub retry_failed: bool,
    /// Set (by Ctrl-C) to stop the sweep: the running tasks are asked to stop.
    pub stop: Arc<AtomicBool>,
}

/// Starts a task's process: the markers and an old results.json removed first, so nothing of
/// an earlier run passes for this one's.
fn spawn(t: &Task) -> std::io::Result<Child> {
    let exe = std::env::current_exe()?;
    std::fs::create_dir_all(&t.dir)?;
    for f in [DONE, FAILED, RESULTS] {
        match std::fs::remove_file(t.dir.join(f)) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(e),
            _ => {}
        }
    }
    let log = std::fs::File::create(t.dir.join(LOG))?;
    let err = log.try_clone()?;
    let mut c = Command::new(exe);
    c.args(&t.args)
        .env("BALLAST_SWEEP_OUT", &t.dir)
        .env("BALLAST_SWEEP_TASK", t.index.to_string())
        .stdin(Stdio::null())
        .stdout(log)
        .stderr(err);
    #[cfg(unix)]
    {
        use std::os::unix::process::CommandExt;
        // Its own process group: a Ctrl-C at the terminal reaches the sweep only, which then
        // stops its tasks itself (a task interrupted on its own would look failed).
        c.process_group(0);
        #[cfg(target_os = "linux")]
        // SAFETY: prctl is async-signal-safe; it only asks the kernel to kill this child
        // should the sweep itself die (kill -9), so no task outlives it unwatched.
        unsafe {
            c.pre_exec(|| {
                libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL);
                Ok(())
            });
        }
    }
    c.spawn()
}

/// Stops a task's process and whatever it started.
fn stop(c: &mut Child) {
    signal(c, KILL);
    let _ = c.kill();
    let _ = c.wait();
}

#[cfg(unix)]
const KILL: i32 = libc::SIGKILL;
#[cfg(not(unix))]
const KILL: i32 = 9;

/// Sends `sig` to a task's process group (unix; elsewhere only a kill, of the process).
fn signal(c: &mut Child, sig: i32) {
    #[cfg(unix)]
    // SAFETY: a plain kill(2) of the child's own process group.
    unsafe {
        libc::kill(-(c.id() as i32), sig);
    }
    #[cfg(not(unix))]
    if sig == KILL {
        let _ = c.kill();
    }
}

/// How long interrupted tasks get to stop by themselves before they are killed.
const GRACE: Duration = Duration::from_secs(3);

/// Stops running tasks after an interrupt: each is asked to stop (SIGINT: a `ballast run`
/// ends at the next step); one that ends well meanwhile (it was past its last step) is
/// recorded as done, so it does not run again; the others leave no marker and are killed
/// after [`GRACE`]. Returns how many ended done.
fn stop_all(running: &mut Vec<(&Task, Child, Instant)>) -> usize {
    #[cfg(unix)]
    for (_, c, _) in running.iter_mut() {
        signal(c, libc::SIGINT);
    }
    let t0 = Instant::now();
    let mut done = 0;
    while !running.is_empty() && t0.elapsed() < GRACE {
        let mut k = 0;
        while k < running.len() {
            match running[k].1.try_wait() {
                Ok(None) => k += 1,
                Ok(Some(st)) => {
                    let (t, _, t1) = running.swap_remove(k);
                    if st.success()
                        && matches!(finish(t, Ok(st), t1.elapsed().as_secs_f64()), Outcome::Done)
                    {
                        done += 1;
                    }
                }
                Err(_) => {
                    let (_, mut c, _) = running.swap_remove(k);
                    stop(&mut c);
                }
            }
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    for (_, c, _) in running.iter_mut() {
        stop(c);
    }
    done
}

/// How a finished run went.
enum Outcome {
    Done,
    Failed(String),
}

/// Records a finished run: `sweep.done` when it exited 0 and left a results.json that is a
/// JSON object, `sweep.failed` otherwise; both start with the task's command line.
fn finish(t: &Task, status: std::io::Result<ExitStatus>, seconds: f64) -> Outcome {
    let log = t.dir.join(LOG);
    let why = match status {
        Err(e) => Some(format!("could not run: {e}")),
        Ok(s) if !s.success() => Some(match s.code() {
            Some(c) => format!("exit code {c}"),
            None => "killed by a signal".to_string(),
        }),
        Ok(_) => match std::fs::read_to_string(t.dir.join(RESULTS)) {
            Err(_) => Some(format!(
                "exit code 0 but no {RESULTS} in {}",
                t.dir.display()
            )),
            Ok(text) => match super::merge::parse_object(&text) {
                Ok(_) => None,
                Err(e) => Some(format!(
                    "{} is not a JSON object: {e}",
                    t.dir.join(RESULTS).display()
                )),
            },
        },
    };
    let key = super::marker_key(t);
    let (file, body, outcome) = match why {
        None => (
            DONE,
            format!("{key}\nseconds {seconds:.3}\n"),
            Outcome::Done,
        ),
        Some(w) => (
            FAILED,
            format!("{key}\n{w}\nlog {}\n", log.display()),
            Outcome::Failed(w),
        ),
    };
    if let Err(e) = crate::io::write_atomic(&t.dir.join(file), body.as_bytes()) {
        return Outcome::Failed(format!("cannot write {file}: {e}"));
    }
    outcome
}

/// `sweep task`: runs one task here and waits for it; a set `stop` (Ctrl-C) stops it. Returns
/// 0 when it is done, 1 otherwise.
pub fn run_task(t: &Task, stop: &AtomicBool) -> i32 {
    let t0 = Instant::now();
    let mut c = match spawn(t) {
        Ok(c) => c,
        Err(e) => {
            let _ = finish(t, Err(e), 0.0);
            eprintln!(
                "task {}: failed to start; see {}",
                t.index,
                t.dir.join(FAILED).display()
            );
            return 1;
        }
    };
    let status = loop {
        if stop.load(Ordering::Relaxed) {
            let mut r = vec![(t, c, t0)];
            if stop_all(&mut r) == 1 {
                println!(
                    "task {}: done in {:.1} s ({})",
                    t.index,
                    t0.elapsed().as_secs_f64(),
                    t.dir.display()
                );
                return 0;
            }
            eprintln!(
                "task {}: interrupted (its results are not kept as complete)",
                t.index
            );
            return 1;
        }
        match c.try_wait() {
            Ok(Some(s)) => break Ok(s),
            Ok(None) => std::thread::sleep(Duration::from_millis(50)),
            Err(e) => break Err(e),
        }
    };
    match finish(t, status, t0.elapsed().as_secs_f64()) {
        Outcome::Done => {
            println!(
                "task {}: done in {:.1} s ({})",
                t.index,
                t0.elapsed().as_secs_f64(),
                t.dir.display()
            );
            0
        }
        Outcome::Failed(w) => {
            eprintln!(
                "task {}: failed ({w}); see {}",
                t.index,
                t.dir.join(LOG).display()
            );
            1
        }
    }
}

/// `sweep run`: the tasks not yet done (or, with `retry_failed`, those that failed), `workers`
/// processes at a time, with one progress line. Returns 0 when every task is done, 1 when one
/// failed or the sweep was interrupted (finished tasks stay done; a rerun resumes).
pub fn run_local(s: &Sweep, o: &LocalOptions) -> i32 {
    let states: Vec<State> = s.tasks.iter().map(state).collect();
    let count = |x: State| states.iter().filter(|&&y| y == x).count();
    let (done0, failed0) = (count(State::Done), count(State::Failed));
    let todo: Vec<&Task> = s
        .tasks
        .iter()
        .zip(&states)
        .filter(|(_, st)| {
            if o.retry_failed {
                **st == State::Failed
            } else {
                **st == State::Missing
            }
        })
        .map(|(t, _)| t)
        .collect();
    let mut head = format!(
        "sweep {}: {} tasks, {done0} done already",
        s.name,
        s.tasks.len()
    );
    if failed0 > 0 {
        head += &if o.retry_failed {
            format!(", {failed0} failed (rerun now)")
        } else {
            format!(", {failed0} failed (kept; --retry-failed reruns them)")
        };
    }
    eprintln!(
        "{head}; running {} with {} workers (logs: FOLDER/{LOG})",
        todo.len(),
        o.workers.min(todo.len().max(1))
    );
    let mut progress = Progress::new("sweep", Some(todo.len() as u64), "tasks");
    let mut running: Vec<(&Task, Child, Instant)> = Vec::new();
    let (mut next, mut done, mut failed) = (0, 0, Vec::new());
    while next < todo.len() || !running.is_empty() {
        if o.stop.load(Ordering::Relaxed) {
            let n = running.len();
            let ended = stop_all(&mut running);
            done += ended;
            progress.finish();
            eprintln!(
                "sweep {}: interrupted; stopped {} running tasks (their results are not kept), {} tasks done; run it again to resume",
                s.name,
                n - ended,
                done0 + done
            );
            return 1;
        }
        while running.len() < o.workers && next < todo.len() {
            let t = todo[next];
            next += 1;
            match spawn(t) {
                Ok(c) => running.push((t, c, Instant::now())),
                Err(e) => {
                    let _ = finish(t, Err(e), 0.0);
                    failed.push(t);
                }
            }
        }
        let mut k = 0;
        while k < running.len() {
            let st = match running[k].1.try_wait() {
                Ok(None) => {
                    k += 1;
                    continue;
                }
                Ok(Some(st)) => Ok(st),
                Err(e) => Err(e),
            };
            let (t, _, t0) = running.swap_remove(k);
            match finish(t, st, t0.elapsed().as_secs_f64()) {
                Outcome::Done => done += 1,
                Outcome::Failed(w) => {
                    eprintln!(
                        "sweep {}: task {} failed ({w}); see {}",
                        s.name,
                        t.index,
                        t.dir.join(LOG).display()
                    );
                    failed.push(t);
                }
            }
        }
        let r = running.len();
        let f = failed.len();
        progress.set_with((done + f) as u64, || {
            format!("{done} done, {f} failed, {r} running")
        });
        std::thread::sleep(Duration::from_millis(50));
    }
    progress.finish();
    let total_failed = if o.retry_failed {
        failed.len()
    } else {
        failed0 + failed.len()
    };
    eprintln!(
        "sweep {}: {} of {} tasks done, {} failed",
        s.name,
        done0 + done,
        s.tasks.len(),
        total_failed
    );
    for t in &failed {
        eprintln!(
            "  task {} failed: see {}",
            t.index,
            t.dir.join(LOG).display()
        );
    }
    i32::from(total_failed > 0 || done0 + done < s.tasks.len())
}
