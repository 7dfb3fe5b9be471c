//! The REPL driven as a user would, through a pseudo-terminal: a command, a multi-line
//! `define`, a wrong command, tab completion, Ctrl-C during a long `model cycle`, the model
//! state afterwards, Ctrl-D, and the journal.

use rexpect::session::PtySession;
use std::process::Command;

const PROMPT: &str = "ballast> ";
/// The prompt of the continuation lines of an unfinished input.
const CONTINUATION: &str = "    ...> ";

fn start(dir: &std::path::Path) -> PtySession {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_ballast"));
    cmd.args(["--journal", "j.dem"])
        .current_dir(dir)
        .env("BALLAST_HISTORY", dir.join("history"))
        .env("TERM", "xterm");
    let mut p = rexpect::session::spawn_command(cmd, Some(30_000)).expect("spawn ballast");
    fresh(&mut p, "the first prompt");
    p
}

/// Waits for the prompt of a new `readline` call. rustyline redraws the prompt while a
/// multi-line input is being edited, so the prompt alone does not prove the last input ran;
/// each new `readline` first switches bracketed paste on (`ESC [?2004h`, TERM=xterm). Input
/// sent before that may be read ahead by the previous `readline` and dropped with it.
fn fresh(p: &mut PtySession, after: &str) {
    p.exp_string("\x1b[?2004h")
        .unwrap_or_else(|e| panic!("after {after}: {e}"));
    p.exp_string(PROMPT)
        .unwrap_or_else(|e| panic!("after {after}: {e}"));
}

fn line(p: &mut PtySession, text: &str) {
    p.send_line(text).unwrap();
    fresh(p, &format!("`{text}`"));
}

/// Types `text` without Enter (rexpect buffers `send` until a flush).
fn typ(p: &mut PtySession, text: &str) {
    p.send(text).unwrap();
    p.flush().unwrap();
}

fn expect(p: &mut PtySession, text: &str) {
    p.exp_string(text)
        .unwrap_or_else(|e| panic!("expected `{text}`: {e}"));
}

#[test]
fn repl_as_a_user() {
    let dir = std::env::temp_dir().join(format!("ballast-repl-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut p = start(&dir);
    line(&mut p, "model timestep fix 1e-6");
    line(&mut p, "ball create position (0,0,0) radius 0.01");
    // A multi-line define, typed ahead without waiting for prompts: nothing runs before
    // `end`, each line after the first shows the continuation prompt, and every line runs.
    p.send_line("define").unwrap();
    p.send_line("  let n = 0;").unwrap();
    p.send_line("  fn tick() { n += 1; }").unwrap();
    p.send_line("  print(\"defined \" + n);").unwrap();
    p.send_line("end").unwrap();
    for text in [
        "  let n = 0;",
        "  fn tick() { n += 1; }",
        "  print(\"defined \" + n);",
        "end",
    ] {
        expect(&mut p, CONTINUATION);
        expect(&mut p, text);
    }
    expect(&mut p, "defined 0");
    fresh(&mut p, "the define block");
    // Multi-line Rhai with an open brace; the function persists.
    p.send_line("fn sq(x) {").unwrap();
    p.send_line("  x * x").unwrap();
    p.send_line("} sq(11)").unwrap();
    expect(&mut p, CONTINUATION);
    expect(&mut p, "  x * x");
    expect(&mut p, CONTINUATION);
    expect(&mut p, "} sq(11)");
    expect(&mut p, "=> 121");
    fresh(&mut p, "the multi-line function");
    p.send_line("sq(12)").unwrap();
    expect(&mut p, "=> 144");
    fresh(&mut p, "sq(12)");
    // A wrong command: an error with its caret, and the session goes on.
    p.send_line("ball craete position (0,0,0) radius 1")
        .unwrap();
    expect(
        &mut p,
        "<repl>:1:6: error: unknown verb `craete` for `ball`; did you mean `create`?",
    );
    expect(&mut p, "  |      ^^^^^^");
    fresh(&mut p, "the wrong command");
    // Help on an abbreviated command, from the registry.
    p.send_line("help model cyc").unwrap();
    expect(&mut p, "model cycle N [calm I]");
    fresh(&mut p, "help model cyc");
    // Tab completion of a command word.
    typ(&mut p, "model cyc");
    typ(&mut p, "\t");
    expect(&mut p, "cycle");
    p.send_line(" 7").unwrap();
    fresh(&mut p, "model cycle 7");
    p.send_line("print(`steps=${step()}`);").unwrap();
    expect(&mut p, "steps=7");
    fresh(&mut p, "print steps");
    // Ctrl-C during a long cycle stops it at a step boundary, back at the prompt.
    line(&mut p, "callback add tick");
    p.send_line("model cycle 2000000000").unwrap();
    std::thread::sleep(std::time::Duration::from_millis(1500));
    p.send_control('c').unwrap();
    expect(&mut p, "interrupted (Ctrl-C) at step");
    expect(&mut p, "the model is intact");
    fresh(&mut p, "Ctrl-C");
    // The model is consistent: the callback ran once per step taken, the ball is there.
    p.send_line("print(`check ${n == step() - 7} ${step() > 7} ${ball_count()}`);")
        .unwrap();
    expect(&mut p, "check true true 1");
    fresh(&mut p, "the check");
    // Completion of a keyword and of a Rhai function; Ctrl-C at the prompt clears the line.
    typ(&mut p, "ball attribute dens");
    typ(&mut p, "\t");
    expect(&mut p, "density");
    p.send_control('c').unwrap();
    expect(&mut p, "input cleared");
    fresh(&mut p, "a completed keyword");
    typ(&mut p, "ball_cou");
    typ(&mut p, "\t");
    expect(&mut p, "ball_count");
    p.send_control('c').unwrap();
    expect(&mut p, "input cleared");
    fresh(&mut p, "a completed function");
    // Ctrl-C at the prompt clears the line; Ctrl-D leaves.
    typ(&mut p, "model li");
    p.send_control('c').unwrap();
    expect(&mut p, "input cleared");
    fresh(&mut p, "Ctrl-C at the prompt");
    p.send_control('d').unwrap();
    p.exp_eof().unwrap();
    let j = std::fs::read_to_string(dir.join("j.dem")).unwrap();
    assert!(
        j.contains("model timestep fix 1e-6\nball create position (0,0,0) radius 0.01\n"),
        "{j}"
    );
    assert!(
        j.contains(
            "define\n  let n = 0;\n  fn tick() { n += 1; }\n  print(\"defined \" + n);\nend\n"
        ),
        "{j}"
    );
    assert!(j.contains("; ball craete position (0,0,0) radius 1"), "{j}");
    assert!(std::fs::read_to_string(dir.join("history"))
        .unwrap()
        .contains("model cycle 2000000000"));
    std::fs::remove_dir_all(&dir).ok();
}
