//! The typed errors above the core: [`HostError`] from the scripting host and [`CliError`]
//! from the command line carry a kind that callers match on, a message that says what was
//! wrong, and the exit code of the command that met them (that of `ExecError`).

use ballast::cli::{check_file, parse_run_args, session_from, CliError};
use ballast::exec::{ErrorKind, Host, HostError};
use ballast::io::save::HostState;
use ballast::script::{Session, SessionOptions};
use std::path::PathBuf;

fn session() -> Session {
    Session::new(SessionOptions {
        capture: true,
        ..Default::default()
    })
}

fn args(v: &[&str]) -> Vec<String> {
    v.iter().map(|s| s.to_string()).collect()
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ballast-error-kinds-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn host_errors_have_kinds_and_the_exit_code_of_their_command() {
    let mut s = session();
    s.run_commands(
        "t.dem",
        "define\n  fn tick() { 1 }\n  fn name() { \"x\" }\n  fn boom() { throw \"no\"; }\nend",
    )
    .unwrap();
    let mut h = s.host();
    match h.callback_add("tik", 1) {
        Err(HostError::NotFound(m)) => assert!(m.contains("did you mean `tick`"), "{m}"),
        other => panic!("expected NotFound, got {other:?}"),
    }
    match h.callback_remove("tick") {
        Err(e @ HostError::NotFound(_)) => {
            assert_eq!(e.to_string(), "`tick` is not a callback (there are none)");
            assert_eq!((e.kind(), e.exit_code()), (ErrorKind::Model, 1));
        }
        other => panic!("expected NotFound, got {other:?}"),
    }
    assert_eq!(h.call_number("tick").unwrap(), 1.0);
    assert!(matches!(
        h.call_number("nosuch"),
        Err(HostError::NotFound(_))
    ));
    match h.call_number("name") {
        Err(e @ HostError::BadArgument(_)) => {
            assert_eq!(e.to_string(), "`name()` returned a string, not a number");
            assert_eq!(e.exit_code(), 1);
        }
        other => panic!("expected BadArgument, got {other:?}"),
    }
    match h.call_number("boom") {
        Err(e @ HostError::Script(_)) => {
            let m = e.to_string();
            assert!(m.starts_with("in `boom()`: ") && m.contains("no"), "{m}");
            assert_eq!((e.kind(), e.exit_code()), (ErrorKind::Script, 2));
        }
        other => panic!("expected Script, got {other:?}"),
    }
    // A saved state whose source does not compile is refused, and nothing changes.
    let bad = HostState {
        function_sources: vec!["fn broken( {".into()],
        ..Default::default()
    };
    assert!(matches!(
        h.restore_state(&bad),
        Err(HostError::BadArgument(_))
    ));
    assert_eq!(
        h.call_number("tick").unwrap(),
        1.0,
        "the functions were kept"
    );
    // Through the command, the kind decides the exit code.
    let e = s.run_commands("t.dem", "callback add nosuch").unwrap_err();
    assert_eq!((e.kind, e.exit_code()), (ErrorKind::Model, 1));
    assert_eq!((e.error.line, e.error.col), (1, 14), "{e}");
    // From Rhai, the message is the Rhai error's.
    let e = s
        .run_rhai("r.rhai", "remove_callback(\"nosuch\");")
        .unwrap_err();
    assert!(e.to_string().contains("`nosuch` is not a callback"), "{e}");
}

#[test]
fn command_line_errors_have_kinds_messages_and_exit_codes() {
    let cases: &[(&[&str], &str)] = &[
        (&["--bogus"], "unknown option '--bogus'"),
        (&["--threads"], "--threads needs a value"),
        (
            &["--threads", "x"],
            "--threads: expected a number of threads, got 'x'",
        ),
        (&["--set", "1a=2"], "--set: '1a' is not a variable name"),
        (
            &["--max-seconds=-1"],
            "--max-seconds: expected seconds >= 0, got '-1'",
        ),
        (&["--allow-files=yes"], "--allow-files takes no value"),
    ];
    for (a, message) in cases {
        match parse_run_args(&args(a)) {
            Err(e @ CliError::Usage(_)) => {
                assert_eq!(e.to_string(), *message);
                assert_eq!(e.report(), format!("error: {message}"));
                assert_eq!(e.exit_code(), 2);
            }
            other => panic!("{a:?}: expected a usage error, got {other:?}"),
        }
    }
    let o = parse_run_args(&args(&["a.dem", "--threads", "2"])).unwrap();
    assert_eq!((o.threads, o.files.len()), (Some(2), 1));
    assert!(session_from(&o).is_ok());
}

#[test]
fn check_errors_say_what_and_where() {
    let d = tmp("check");
    let missing = d.join("missing.dem");
    match check_file(&missing, &[]) {
        Err(e @ CliError::Io(_)) => {
            assert!(
                e.report().starts_with("error: cannot read '"),
                "{}",
                e.report()
            );
            assert_eq!(e.exit_code(), 2);
        }
        other => panic!("expected Io, got {other:?}"),
    }
    let bad = d.join("bad.dem");
    std::fs::write(
        &bad,
        "model domain extent -1 1 -1 1 -1 1\nball creat position (0,0,0)\n",
    )
    .unwrap();
    match check_file(&bad, &[]) {
        Err(CliError::Run(e)) => {
            assert_eq!((e.kind, e.exit_code()), (ErrorKind::Parse, 2));
            assert_eq!((e.error.line, e.error.col), (2, 6), "{e}");
            assert!(e.error.file.ends_with("bad.dem"), "{e}");
        }
        other => panic!("expected a positioned parse error, got {other:?}"),
    }
    let rhai = d.join("bad.rhai");
    std::fs::write(&rhai, "let x = ;\n").unwrap();
    match check_file(&rhai, &[]) {
        Err(CliError::Run(e)) => assert_eq!((e.kind, e.error.line), (ErrorKind::Parse, 1), "{e}"),
        other => panic!("expected a positioned parse error, got {other:?}"),
    }
    let good = d.join("good.dem");
    std::fs::write(&good, "model domain extent -1 1 -1 1 -1 1\n").unwrap();
    check_file(&good, &[]).unwrap();
}

#[test]
fn bench_options_are_usage_errors() {
    use ballast::bench::{parse_thread_list, settle, Args};
    let a = args(&["--n", "10", "--n", "20"]);
    match Args::parse(&a, &["--n"]) {
        Err(e @ CliError::Usage(_)) => assert_eq!(e.to_string(), "--n is given twice"),
        other => panic!("expected a usage error, got {:?}", other.err()),
    }
    let a = args(&["--x", "1"]);
    assert!(
        matches!(Args::parse(&a, &["--n"]), Err(CliError::Usage(m)) if m == "unknown option '--x' (expected --n)")
    );
    assert!(matches!(parse_thread_list("1,0"), Err(CliError::Usage(_))));
    assert_eq!(parse_thread_list("1, 2").unwrap(), [1, 2]);
    let e = settle::parse_settle_args(&args(&["--n", "0"])).unwrap_err();
    assert_eq!(
        (e.to_string().as_str(), e.exit_code()),
        ("--n and --tile must be >= 1", 2)
    );
    let e = settle::parse_settle_args(&args(&["--n", "many"])).unwrap_err();
    assert!(
        matches!(&e, CliError::Usage(m) if m.starts_with("--n 'many': ")),
        "{e}"
    );
}

/// Every layer above the core gives its errors a kind: the session state a save file holds,
/// the live view, help, substitutions, saved Rhai values, the benches and the sweeps.
#[test]
fn each_layer_s_errors_have_kinds() {
    use ballast::io::history::StateError;
    use ballast::io::save::SessionState;
    // A restored history that does not line up; a reference that is not finite.
    let mut s = session();
    s.run_commands("t.dem", "history add name t time every 1")
        .unwrap();
    let mut state = SessionState::default();
    state.output.histories = s.model().output.histories.clone();
    assert_eq!(state.check(), Ok(()));
    state.output.histories.list[0].every = 0;
    assert_eq!(state.check(), Err(StateError::History("t".into())));
    assert_eq!(
        state.check().unwrap_err().to_string(),
        "history 't' is inconsistent"
    );
    state.output.histories.list[0].every = 1;
    state.output.reference = Some(vec![(0, [f64::NAN, 0.0, 0.0])]);
    assert_eq!(state.check(), Err(StateError::Reference));

    // The live view: a port that is taken.
    use ballast::view::server::{Live, LiveError, LiveOptions};
    use std::sync::atomic::AtomicBool;
    use std::sync::Arc;
    let first = Live::start(
        LiveOptions {
            port: 0,
            ..Default::default()
        },
        Arc::new(AtomicBool::new(false)),
    )
    .unwrap();
    let taken = LiveOptions {
        port: first.addr().port(),
        ..Default::default()
    };
    match Live::start(taken, Arc::new(AtomicBool::new(false))) {
        Err(e @ LiveError::Listen { .. }) => {
            assert!(e.to_string().ends_with("(choose another port)"), "{e}")
        }
        other => panic!("expected Listen, got {:?}", other.err()),
    }
    drop(first);

    // Help on an unknown or ambiguous topic.
    use ballast::lang::{help_text, HelpError};
    assert!(matches!(help_text(Some("zzz")), Err(HelpError::Unknown(_))));
    assert!(matches!(help_text(Some("p")), Err(HelpError::Ambiguous(_))));
    assert_eq!(
        help_text(Some("a b c d")),
        Err(HelpError::TooManyWords("a b c d".into()))
    );

    // A substitution of no value, and of a value that cannot stand in a command.
    use ballast::lang::{NoSubstitute, Substitute, SubstituteError};
    assert_eq!(NoSubstitute.var("x"), Err(SubstituteError::Unavailable));
    let mut h = s.host();
    assert!(matches!(h.var("nosuch"), Err(SubstituteError::NotFound(_))));
    assert!(matches!(
        h.expr("#{a: 1}"),
        Err(SubstituteError::NotAValue(_))
    ));
    assert!(matches!(h.expr("1 +"), Err(SubstituteError::Failed(_))));
    drop(h);
    assert!(matches!(s.eval("1 +"), Err(HostError::Script(_))));

    // Saved Rhai values.
    use ballast::script::{from_saved, to_saved, SavedValueError};
    let v = s.eval("Fn(\"abs\").curry(1)").unwrap();
    assert!(matches!(to_saved(&v), Err(SavedValueError::Unsaveable(_))));
    let bad = ballast::io::save::Value::Handle("Ball".into(), "x".into());
    assert!(matches!(
        from_saved(&bad),
        Err(SavedValueError::BadHandle(_))
    ));

    // A bench's input file that cannot be read is an I/O error, not a failed run.
    match ballast::bench::settle::read_lammps_data("/nonexistent/ballast.data") {
        Err(e @ CliError::Io(_)) => assert_eq!(e.exit_code(), 2),
        other => panic!("expected Io, got {:?}", other.err().map(|e| e.to_string())),
    }

    // A sweep definition that cannot be read, or that is not valid.
    use ballast::sweep::{Sweep, SweepError};
    let d = tmp("sweep");
    assert!(matches!(
        Sweep::load(&d.join("none.rhai"), &[]),
        Err(SweepError::Io(_))
    ));
    std::fs::write(d.join("bad.rhai"), "let x = ;").unwrap();
    assert!(matches!(
        Sweep::load(&d.join("bad.rhai"), &[]),
        Err(SweepError::Definition(_))
    ));
    let _ = std::fs::remove_dir_all(&d);
}
