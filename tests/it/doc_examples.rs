//! Every runnable example of README.md and docs/*.md runs without error.
//!
//! # Marking convention for fenced code blocks in the user docs
//!
//! Every fenced block names its language on the opening fence:
//!
//! - ` ```dem ` — a command file: runs as `ballast run` runs a `.dem` file.
//! - ` ```rhai ` — a Rhai file: runs as `ballast run` runs a `.rhai` file.
//! - ` ```text ` — never run as a whole: syntax synopses (`KEYWORD VALUE [option ...]`),
//!   printed output, error messages. If it contains lines that start with the REPL prompt
//!   `ballast> `, it is a REPL session: those inputs (a line ending in an open `define` or
//!   bracket continues on the next prompt line) run in order through the REPL's own input
//!   handling, on one model; the lines after an input are what it prints, and must be
//!   exactly that (an input shown without output is not checked; lines before the first
//!   prompt, such as `$ ballast`, are not output).
//! - ` ```sh ` — shell commands: never run here.
//!
//! A ` ```dem ` or ` ```rhai ` block that is a template (it needs values or files the reader
//! supplies) is marked ` ```dem no-run ` / ` ```rhai no-run `. A fence with no language is an
//! error, so every new block is either run or explicitly skipped. Each block runs in a fresh
//! session in its own temporary directory (files it writes land there: the working directory,
//! so the tests that run blocks do so alone in a child process); keep examples small enough to
//! run in about a second in a test build.

use crate::common::alone;
use ballast::cli::repl::{input_incomplete, Outcome, Repl};
use ballast::script::{Session, SessionOptions};
use std::path::{Path, PathBuf};

/// One fenced block: where it starts, its info string and its lines.
struct Block {
    file: String,
    line: usize,
    info: String,
    body: Vec<String>,
}

fn blocks(path: &Path) -> Vec<Block> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let file = path
        .strip_prefix(root())
        .unwrap_or(path)
        .display()
        .to_string();
    let mut out = Vec::new();
    let mut open: Option<Block> = None;
    for (k, l) in text.lines().enumerate() {
        let t = l.trim_start();
        if let Some(rest) = t.strip_prefix("```") {
            match open.take() {
                Some(b) => out.push(b),
                None => {
                    open = Some(Block {
                        file: file.clone(),
                        line: k + 1,
                        info: rest.trim().to_string(),
                        body: Vec::new(),
                    })
                }
            }
        } else if let Some(b) = open.as_mut() {
            b.body.push(l.to_string());
        }
    }
    assert!(open.is_none(), "{file}: a fenced block is not closed");
    out
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn doc_files() -> Vec<PathBuf> {
    let mut v = vec![root().join("README.md")];
    let mut docs: Vec<PathBuf> = std::fs::read_dir(root().join("docs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "md"))
        .collect();
    docs.sort();
    v.extend(docs);
    v
}

/// The REPL inputs of a session block, each with the output lines shown after it: each
/// `ballast> ` line, with the prompt lines after it while the input is incomplete; lines before
/// the first prompt (`$ ballast`) are not output.
fn repl_inputs(body: &[String]) -> Vec<(String, Vec<String>)> {
    let mut inputs: Vec<(String, Vec<String>)> = Vec::new();
    let mut cur = String::new();
    for l in body {
        match l.strip_prefix("ballast> ") {
            Some(p) => {
                if !cur.is_empty() {
                    cur.push('\n');
                }
                cur.push_str(p);
                if !input_incomplete(&cur, &[]) {
                    inputs.push((std::mem::take(&mut cur), Vec::new()));
                }
            }
            None => {
                if let Some(last) = inputs.last_mut() {
                    last.1.push(l.clone());
                }
            }
        }
    }
    if !cur.is_empty() {
        inputs.push((cur, Vec::new()));
    }
    inputs
}

/// Runs one block in a fresh session in `dir`; `Err` says what failed.
fn run_block(b: &Block, dir: &Path) -> Result<bool, String> {
    let mut words = b.info.split_whitespace();
    let lang = words.next().unwrap_or("");
    let no_run = words.any(|w| w == "no-run");
    let session = || {
        Session::new(SessionOptions {
            capture: true,
            ..Default::default()
        })
    };
    // Files the examples write go to `dir`: the process's working directory, which is why
    // the callers run alone in a child process.
    std::env::set_current_dir(dir).unwrap();
    // Blank lines in front keep each line's number in the document, so an error reads
    // `docs/packing.md:12:5`.
    let name = b.file.clone();
    let text = format!("{}{}", "\n".repeat(b.line), b.body.join("\n"));
    let is_session = b.body.iter().any(|l| l.starts_with("ballast> "));
    match (lang, no_run) {
        ("dem" | "rhai", true) | ("sh", _) => Ok(false),
        ("text", _) if !is_session => Ok(false),
        ("dem", false) => session()
            .run_commands(&name, &text)
            .map(|_| true)
            .map_err(|e| e.to_string()),
        ("rhai", false) => session()
            .run_rhai(&name, &text)
            .map(|_| true)
            .map_err(|e| e.to_string()),
        ("text", _) => {
            let mut repl = Repl::new(session(), None);
            for (input, shown) in repl_inputs(&b.body) {
                let mut out = match repl.handle(&input) {
                    Outcome::Error(e) => return Err(format!("input `{input}`:\n{e}")),
                    Outcome::Ok(v) => v.map(|v| format!("{v}\n")).unwrap_or_default(),
                    Outcome::Quit => String::new(),
                };
                out.insert_str(0, &repl.session.take_output());
                // Output shown in the document is what the input prints (none shown: not checked).
                let got: Vec<&str> = out.lines().collect();
                if !shown.is_empty() && got != shown.iter().map(String::as_str).collect::<Vec<_>>()
                {
                    return Err(format!(
                        "input `{input}` printed\n{}\nbut the document shows\n{}",
                        got.join("\n"),
                        shown.join("\n")
                    ));
                }
            }
            Ok(true)
        }
        _ => Err(format!(
            "fence language `{}`: expected dem, rhai, text or sh (see tests/it/doc_examples.rs)",
            b.info
        )),
    }
}

#[test]
fn every_runnable_doc_block_runs() {
    if !alone("doc_examples::every_runnable_doc_block_runs") {
        return;
    }
    let base = std::env::temp_dir().join(format!("ballast-doc-examples-{}", std::process::id()));
    let mut failures = Vec::new();
    let mut ran = 0;
    for f in doc_files() {
        for (k, b) in blocks(&f).iter().enumerate() {
            let dir = base.join(format!("{}-{k}", f.file_stem().unwrap().to_string_lossy()));
            std::fs::create_dir_all(&dir).unwrap();
            let t0 = std::time::Instant::now();
            match run_block(b, &dir) {
                Ok(true) => {
                    ran += 1;
                    eprintln!(
                        "{}:{}: ran in {:.2} s",
                        b.file,
                        b.line,
                        t0.elapsed().as_secs_f64()
                    );
                }
                Ok(false) => {}
                Err(e) => failures.push(format!("{}:{}: {e}", b.file, b.line)),
            }
        }
    }
    let _ = std::fs::remove_dir_all(&base);
    assert!(
        failures.is_empty(),
        "{} doc block(s) failed:\n{}",
        failures.len(),
        failures.join("\n\n")
    );
    // The README's session and the packing, scripting and output examples at least.
    assert!(ran >= 8, "only {ran} runnable blocks found");
}

#[test]
fn the_marking_convention_is_enforced() {
    if !alone("doc_examples::the_marking_convention_is_enforced") {
        return;
    }
    let d = std::env::temp_dir().join(format!("ballast-doc-conv-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let mk = |info: &str, body: &[&str]| Block {
        file: "x.md".into(),
        line: 1,
        info: info.into(),
        body: body.iter().map(|s| s.to_string()).collect(),
    };
    // An unmarked fence is refused; a failing command is reported; a synopsis is skipped.
    assert!(run_block(&mk("", &["model new"]), &d)
        .unwrap_err()
        .contains("fence language"));
    assert!(run_block(&mk("dem", &["model cycle 1.5"]), &d).is_err());
    assert_eq!(
        run_block(&mk("dem no-run", &["ball create radius R"]), &d),
        Ok(false)
    );
    assert_eq!(
        run_block(&mk("text", &["ball create position (x,y,z) radius R"]), &d),
        Ok(false)
    );
    // A REPL session: prompt lines run (a `define` spans prompt lines); the lines after an
    // input are what it prints.
    let session = |shown: &str| {
        mk(
            "text",
            &[
                "$ ballast",
                "ballast> define",
                "ballast>   let n = 2;",
                "ballast> end",
                "ballast> ball create position (0,0,0) radius [n]",
                "ballast> ball_count() + n",
                shown,
            ],
        )
    };
    let s = session("3");
    let inputs = repl_inputs(&s.body);
    assert_eq!(inputs.len(), 3);
    assert_eq!(inputs[0], ("define\n  let n = 2;\nend".to_string(), vec![]));
    assert_eq!(inputs[2].1, vec!["3".to_string()]);
    assert_eq!(run_block(&s, &d), Ok(true));
    assert!(run_block(&session("4"), &d)
        .unwrap_err()
        .contains("but the document shows\n4"));
    let bad = mk(
        "text",
        &[
            "ballast> ball create position (0,0,0) radus 0.1",
            "ballast> model list",
        ],
    );
    assert!(run_block(&bad, &d)
        .unwrap_err()
        .contains("unknown keyword `radus`"));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn local_damping_default_is_the_same_in_code_help_and_docs() {
    use ballast::core::world::DEFAULT_LOCAL_DAMPING;
    let mut s = Session::new(SessionOptions {
        capture: true,
        ..Default::default()
    });
    s.run_commands("t.dem", "ball create position (0,0,0) radius 0.1\nball generate number 3 radius 0.01 box -1 1 -1 1 -1 1")
        .unwrap();
    assert_eq!(DEFAULT_LOCAL_DAMPING, 0.0);
    assert!(s
        .model()
        .world
        .balls()
        .damp
        .iter()
        .all(|&d| d == DEFAULT_LOCAL_DAMPING));
    // `help` gives the default in the keyword table and says what quasi-static work uses.
    for topic in ["ball attribute", "model damping"] {
        let h = ballast::lang::help::help_text(Some(topic)).unwrap();
        let line = h
            .lines()
            .find(|l| l.contains("local damping coefficient"))
            .unwrap_or_else(|| panic!("{h}"));
        assert!(
            line.contains("0.7 for quasi-static work") && !line.contains("default 0.7"),
            "{line}"
        );
        // keyword, "A:", "a", "real", unit "-", then the default.
        let words: Vec<&str> = line.split_whitespace().collect();
        assert_eq!(words[5], "0", "{line}");
    }
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    assert!(readme.contains("Local damping is 0 unless set"));
    let physics = std::fs::read_to_string(root().join("docs/physics.md")).unwrap();
    assert!(physics.contains("**The default is 0**"));
}
