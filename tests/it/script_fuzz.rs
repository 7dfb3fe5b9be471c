//! No input makes ballast panic: the corpus in `tests/corpus/script/` (and the command-language
//! corpus in `tests/corpus/lang/`) is replayed as commands and as Rhai, then a few thousand
//! inputs generated from a fixed seed out of commands, keywords, numbers, substitutions and
//! Rhai fragments. A failing input is printed; add it to the corpus when fixing it.

use ballast::lang::registry::{COMMANDS, NOUNS};
use ballast::script::{Session, SessionOptions};
use std::panic::{catch_unwind, AssertUnwindSafe};

fn session() -> Session {
    let s = Session::new(SessionOptions {
        capture: true,
        ..Default::default()
    });
    s.set_max_seconds(Some(0.25));
    s
}

/// Runs `input` both ways in a fresh session with a populated model; returns the panic text.
fn try_input(input: &str) -> Option<String> {
    let r = catch_unwind(AssertUnwindSafe(|| {
        let mut s = session();
        let _ = s.run_commands(
            "setup",
            "model domain extent -1 1 -1 1 -1 1\nball create position (0,0,0) radius 0.1\n\
             ball create position (0.15,0,0) radius 0.1 group g\nwall create plane name w position (0,0,-0.1) normal (0,0,1)\n\
             model timestep fix 1e-4\ndefine\n  let x = 1;\n  fn f() { x += 1; }\nend",
        );
        let _ = s.run_commands("fuzz.dem", input);
        s.set_max_seconds(Some(0.25));
        let _ = s.run_rhai("fuzz.rhai", input);
        let _ = s.take_output();
        // The model stays usable.
        s.set_max_seconds(Some(1.0));
        let _ = s.run_commands("after", "model list\nball list\nwall list");
    }));
    r.err().map(|e| {
        e.downcast_ref::<String>()
            .cloned()
            .or_else(|| e.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_default()
    })
}

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
    fn pick<'a>(&mut self, v: &[&'a str]) -> &'a str {
        v[(self.next() % v.len() as u64) as usize]
    }
}

fn generate(rng: &mut Rng) -> String {
    let mut words: Vec<&str> = NOUNS.iter().map(|n| n.name).collect();
    for c in COMMANDS {
        words.push(c.verb);
        for k in c.keywords.iter().chain(c.positional) {
            words.push(k.name);
            for s in k.sub {
                words.push(s.name);
            }
        }
    }
    let frags = [
        "0",
        "1",
        "-1",
        "0.5",
        "1e-3",
        "1e308",
        "-1e308",
        "1e-320",
        "3",
        "100",
        "(",
        ")",
        ",",
        "=",
        "(0,0,0)",
        "(1,2)",
        "@x",
        "@nosuch",
        "[x]",
        "[x + 1]",
        "[vec3(1,2,3)]",
        "[\"s\"]",
        "[ball_count()]",
        "[cycle(2)]",
        "[1/0]",
        "range",
        "id 0 1",
        "group g",
        "name w",
        "position-x -1 1",
        "'quoted'",
        "\"w\"",
        "&\n",
        ";",
        "\n",
        "define\nx += 1;\nend\n",
        "ball(0)",
        ".pos",
        ".vel = vec3(0,0,1);",
        "balls()",
        "contacts()",
        "walls()",
        "wall(\"w\")",
        "command(\"model cycle 2\");",
        "cycle(3);",
        "solve(#{cycles: 5});",
        "f();",
        "let y = ",
        "x",
        "{",
        "}",
        "[",
        "]",
        "fn h() { h() }",
        "h();",
        "positions();",
        "set_velocities(velocities());",
        "vec3(1, 2, 3)",
        "callback(f, 1);",
        "import \"units\" as u;",
        "u::psi(1)",
        "for b in balls() { b.radius = 0.05; }",
        "throw \"t\";",
        "ball(99)",
        "b.free();",
        ".fix(\"spin\");",
        "let b = ball(1);",
        "command(\"ball delete range id 1\");",
        "b.pos",
        "model new\n",
        "help",
    ];
    let n = 1 + rng.next() % 12;
    let mut s = String::new();
    for _ in 0..n {
        let w = if rng.next().is_multiple_of(2) {
            rng.pick(&words)
        } else {
            rng.pick(&frags)
        };
        s.push_str(w);
        s.push(if rng.next().is_multiple_of(5) {
            '\n'
        } else {
            ' '
        });
    }
    s
}

fn corpus(dir: &str) -> Vec<(String, String)> {
    let d = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(dir);
    let mut out = Vec::new();
    if let Ok(rd) = std::fs::read_dir(&d) {
        let mut paths: Vec<_> = rd
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.is_file())
            .collect();
        paths.sort();
        for p in paths {
            if let Ok(t) = std::fs::read_to_string(&p) {
                out.push((p.display().to_string(), t));
            }
        }
    }
    out
}

fn on_big_stack(f: impl FnOnce() + Send + 'static) {
    std::thread::Builder::new()
        .stack_size(256 << 20)
        .spawn(f)
        .unwrap()
        .join()
        .unwrap();
}

#[test]
fn corpus_replays_without_panic() {
    on_big_stack(|| {
        let mut all = corpus("tests/corpus/script");
        assert!(all.len() >= 30, "the script corpus is missing");
        all.extend(corpus("tests/corpus/lang"));
        let mut failures = Vec::new();
        for (name, text) in &all {
            if let Some(p) = try_input(text) {
                failures.push(format!("{name}: {p}\n---\n{text}\n---"));
            }
        }
        assert!(failures.is_empty(), "{}", failures.join("\n"));
    });
}

#[test]
fn generated_inputs_do_not_panic() {
    on_big_stack(|| {
        let mut rng = Rng(0x9E37_79B9_7F4A_7C15);
        let n: usize = std::env::var("BALLAST_FUZZ_N")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(1500);
        let mut failures = Vec::new();
        for _ in 0..n {
            let input = generate(&mut rng);
            if let Some(p) = try_input(&input) {
                failures.push(format!("{p}\n---\n{input}\n---"));
                if failures.len() > 5 {
                    break;
                }
            }
        }
        assert!(failures.is_empty(), "{}", failures.join("\n"));
    });
}
