//! The REPL driven as a user would, through a pseudo-terminal: a command, a multi-line
//! `define`, a wrong command, tab completion, Ctrl-C during a long `model cycle`, the model
//! state afterwards, Ctrl-D, and the journal.

use rexpect::session::PtySession;
use std::process::Command;

const PROMPT: &str = "ballast> ";

fn start(dir: &std::path::Path) -> PtySession {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_ballast"));
    cmd.args(["--journal", "j.dem"])
        .current_dir(dir)
        .env("BALLAST_HISTORY", dir.join("history"))
        .env("TERM", "xterm");
    let mut p = rexpect::session::spawn_command(cmd, Some(30_000)).expect("spawn ballast");
    p.exp_string(PROMPT).expect("first prompt");
    p
}

fn line(p: &mut PtySession, text: &str) {
    p.send_line(text).unwrap();
    p.exp_string(PROMPT).unwrap_or_else(|e| panic!("after `{text}`: {e}"));
}

#[test]
fn repl_as_a_user() {
    let dir = std::env::temp_dir().join(format!("ballast-repl-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut p = start(&dir);
    line(&mut p, "model timestep fix 1e-6");
    line(&mut p, "ball create position (0,0,0) radius 0.01");
    // A multi-line define: the prompt comes back only after `end`.
    p.send_line("define").unwrap();
    p.send_line("  let n = 0;").unwrap();
    p.send_line("  fn tick() { n += 1; }").unwrap();
    p.send_line("end").unwrap();
    p.exp_string(PROMPT).unwrap();
    // Multi-line Rhai with an open brace.
    p.send_line("fn sq(x) {").unwrap();
    p.send_line("  x * x").unwrap();
    p.send_line("}").unwrap();
    p.exp_string(PROMPT).unwrap();
    p.send_line("sq(12)").unwrap();
    p.exp_string("=> 144").unwrap();
    p.exp_string(PROMPT).unwrap();
    // A wrong command: an error with its caret, and the session goes on.
    p.send_line("ball creat position (0,0,0) radius 1").unwrap();
    p.exp_string("<repl>:1:6: error: unknown verb `creat` for `ball`; did you mean `create`?").unwrap();
    p.exp_string("^^^^^").unwrap();
    p.exp_string(PROMPT).unwrap();
    // Tab completion of a command word.
    p.send("model cyc").unwrap();
    p.send("\t").unwrap();
    p.exp_string("cycle").unwrap();
    p.send_line(" 7").unwrap();
    p.exp_string(PROMPT).unwrap();
    p.send_line("print(`steps=${step()}`);").unwrap();
    p.exp_string("steps=7").unwrap();
    p.exp_string(PROMPT).unwrap();
    // Ctrl-C during a long cycle stops it at a step boundary, back at the prompt.
    line(&mut p, "callback add tick");
    p.send_line("model cycle 2000000000").unwrap();
    std::thread::sleep(std::time::Duration::from_millis(1500));
    p.send_control('c').unwrap();
    p.exp_string("interrupted at step").unwrap();
    p.exp_string("the model is intact").unwrap();
    p.exp_string(PROMPT).unwrap();
    // The model is consistent: the callback ran once per step taken.
    p.send_line("print(`check ${n == step() - 7} ${step() > 7} ${ball_count()}`);").unwrap();
    p.exp_string("check true true 1").unwrap();
    p.exp_string(PROMPT).unwrap();
    // Ctrl-C at the prompt clears the line; Ctrl-D leaves.
    p.send("model li").unwrap();
    p.send_control('c').unwrap();
    p.exp_string("input cleared").unwrap();
    p.exp_string(PROMPT).unwrap();
    p.send_control('d').unwrap();
    p.exp_eof().unwrap();
    let j = std::fs::read_to_string(dir.join("j.dem")).unwrap();
    assert!(j.contains("model timestep fix 1e-6\nball create position (0,0,0) radius 0.01\n"), "{j}");
    assert!(j.contains("define\n  let n = 0;\n  fn tick() { n += 1; }\nend\n"), "{j}");
    assert!(j.contains("; ball creat position (0,0,0) radius 1"), "{j}");
    assert!(std::fs::read_to_string(dir.join("history")).unwrap().contains("model cycle 2000000000"));
    std::fs::remove_dir_all(&dir).ok();
}
