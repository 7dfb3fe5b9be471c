//! The REPL's journal replays what happened, bit for bit: a cycle stopped by Ctrl-C, a Rhai
//! loop stopped by Ctrl-C (inside a cycle or between two Rhai operations), a cycle stopped by a
//! callback error, and a Rhai error part-way through an input.

use ballast::cli::repl::{Outcome, Repl};
use ballast::script::{Session, SessionOptions};
use std::path::PathBuf;
use std::time::Duration;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ballast-journal-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Runs `input`, pressing Ctrl-C after `after`; returns the error.
fn interrupted(r: &mut Repl, input: &str, after: Duration) -> String {
    let stop = r.session.interrupt_flag();
    let t = std::thread::spawn(move || {
        std::thread::sleep(after);
        stop.store(true, std::sync::atomic::Ordering::SeqCst);
    });
    let out = r.handle(input);
    t.join().unwrap();
    match out {
        Outcome::Error(e) => e,
        o => panic!("`{input}` was not interrupted: {o:?}"),
    }
}

/// Everything the replay must reproduce: step, time, every ball's position, velocity and
/// spin as bits, and the Rhai globals.
fn state(s: &Session) -> (u64, u64, Vec<u64>, Vec<String>) {
    let m = s.model();
    let w = &m.world;
    let mut bits = Vec::new();
    for i in 0..w.balls().len() {
        for v in [w.balls().pos[i], w.balls().vel[i], w.balls().spin[i]] {
            bits.extend([v.x.to_bits(), v.y.to_bits(), v.z.to_bits()]);
        }
    }
    drop(m);
    let globals = s
        .global_names()
        .iter()
        .map(|n| format!("{n}={:?}", s.global(n)))
        .collect();
    (w_step(s), s.model().world.time().to_bits(), bits, globals)
}

fn w_step(s: &Session) -> u64 {
    s.model().world.step_count()
}

#[test]
fn interrupted_and_failed_inputs_replay_bit_for_bit() {
    // A journalled failure that succeeds on replay is an error: the replay has diverged.
    let mut s = Session::new(SessionOptions {
        capture: true,
        ..Default::default()
    });
    let e = s
        .run_commands("j.dem", "program failed\nmodel new\n")
        .unwrap_err();
    assert_eq!(e.exit_code(), 1);
    assert!(e.to_string().starts_with("j.dem:2:1: error: this input failed when the journal was written (`program failed` on line 1) but succeeds here"), "{e}");
    let e = s
        .run_commands("j.dem", "model new\nprogram failed")
        .unwrap_err();
    assert!(
        e.to_string().starts_with(
            "j.dem:2:1: error: `program failed` must be followed by the input that failed"
        ),
        "{e}"
    );
    // An expected failure is passed over, and the file goes on.
    s.run_commands(
        "j.dem",
        "program failed\nwall delete name nowhere\nmodel new\n",
    )
    .unwrap();

    let d = tmp("replay");
    let j = d.join("j.dem");
    let s = Session::new(SessionOptions {
        capture: true,
        ..Default::default()
    });
    let mut r = Repl::new(s, Some(j.clone()));
    for cmd in [
        "model domain extent -1 1 -1 1 -1 1",
        "model gravity 0 0 -9.81",
        "model timestep fix 1e-4",
        "wall create name floor plane position (0,0,-0.5) normal (0,0,1)",
        "ball generate number 40 radius 0.02 0.04 box -0.4 0.4 -0.4 0.4 -0.4 0.4",
        "ball attribute density 2650",
        "contact model linear kn 1e5 friction 0.3",
    ] {
        assert_eq!(r.handle(cmd), Outcome::Ok(None), "{cmd}");
    }
    assert_eq!(
        r.handle("let calls = 0;\nfn tick() { calls += 1; }"),
        Outcome::Ok(None)
    );
    assert_eq!(r.handle("callback add tick every 3"), Outcome::Ok(None));

    // 1. A long cycle stopped by Ctrl-C.
    let e = interrupted(&mut r, "model cycle 2000000000", Duration::from_millis(400));
    assert!(e.contains("interrupted (Ctrl-C) at step"), "{e}");
    let after_cycle = w_step(&r.session);
    assert!(after_cycle > 0);

    // 2. A Rhai loop of cycles stopped by Ctrl-C.
    assert_eq!(r.handle("let rounds = 0;"), Outcome::Ok(None));
    let e = interrupted(
        &mut r,
        "loop { cycle(7); rounds += 1; }",
        Duration::from_millis(400),
    );
    assert!(e.contains("interrupted"), "{e}");
    assert!(w_step(&r.session) > after_cycle);

    // 3. A Rhai loop that changes the model between two Rhai operations, no cycle.
    assert_eq!(r.handle("let spins = 0;"), Outcome::Ok(None));
    let e = interrupted(
        &mut r,
        "let b = balls()[0];\nloop { spins += 1; b.spin = vec3(0.0, 0.0, spins * 1e-6); }",
        Duration::from_millis(300),
    );
    assert!(e.contains("interrupted"), "{e}");

    // 4. A cycle stopped by a callback error.
    assert_eq!(
        r.handle(&format!(
            "fn bad() {{ if step() >= {} {{ throw \"boom\"; }} }}",
            w_step(&r.session) + 25
        )),
        Outcome::Ok(None)
    );
    assert_eq!(r.handle("callback add bad every 5"), Outcome::Ok(None));
    let out = r.handle("model cycle 100");
    assert!(
        matches!(&out, Outcome::Error(e) if e.contains("boom")),
        "{out:?}"
    );
    assert_eq!(r.handle("callback remove bad"), Outcome::Ok(None));

    // 5. A Rhai input that fails part-way keeps what it did before; a typo changes nothing.
    let out = r.handle("calls += 1000;\nno_such_function();");
    assert!(matches!(out, Outcome::Error(_)), "{out:?}");
    assert!(matches!(r.handle("model cycle ten"), Outcome::Error(_)));
    assert_eq!(r.handle("model cycle 11"), Outcome::Ok(None));
    let before = state(&r.session);
    assert_eq!(r.handle("quit"), Outcome::Quit);

    let journal = std::fs::read_to_string(&j).unwrap();
    if std::env::var_os("SHOW_JOURNAL").is_some() {
        eprintln!("{journal}");
    }
    assert!(journal.contains("program failed step "), "{journal}");
    assert!(journal.contains("\nmodel cycle 2000000000\n"), "{journal}");
    assert!(
        journal.contains("; model cycle ten\n"),
        "a parse error is commented out:\n{journal}"
    );

    // The replay, as `ballast run` does it, ends in the same state bit for bit.
    let mut s2 = Session::new(SessionOptions {
        capture: true,
        ..Default::default()
    });
    s2.run_file(&j).unwrap_or_else(|e| panic!("{e}\n{journal}"));
    let after = state(&s2);
    assert_eq!(after.0, before.0, "step count\n{journal}");
    assert_eq!(after.1, before.1, "time");
    assert_eq!(after.3, before.3, "globals");
    assert!(
        after.2 == before.2,
        "positions, velocities or spins differ\n{journal}"
    );

    // And so does the binary.
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_ballast"))
        .arg("run")
        .arg(&j)
        .current_dir(&d)
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    std::fs::remove_dir_all(d).unwrap();
}

/// Each session has its own stop flag: Ctrl-C of one (its flag set, as the CLI's handler does)
/// stops that session's cycle and leaves another session of the same process running.
#[test]
fn interrupting_one_session_leaves_another_running() {
    let setup = "model domain extent -1 1 -1 1 -1 1\nmodel timestep fix 1e-4\n\
                 ball create position (0,0,0) radius 0.05\nball attribute density 2650\n\
                 contact model linear kn 1e5\n";
    let session = || {
        let mut s = Session::new(SessionOptions {
            capture: true,
            ..Default::default()
        });
        s.run_commands("setup.dem", setup).unwrap();
        s
    };
    let (mut stopped, mut running) = (session(), session());
    stopped.request_interrupt();
    running.run_commands("c.dem", "model cycle 50").unwrap();
    assert_eq!(running.model().world.step_count(), 50);
    let e = stopped.run_commands("c.dem", "model cycle 50").unwrap_err();
    assert!(e.to_string().contains("interrupted"), "{e}");
    assert!(stopped.model().world.step_count() < 50);
    // Cleared, the stopped session runs again.
    stopped.clear_interrupt();
    stopped.run_commands("c.dem", "model cycle 50").unwrap();
    assert_eq!(stopped.model().world.step_count(), 50);
}
