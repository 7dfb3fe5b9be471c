//! `help rhai` cannot drift from what is registered: every function and every property the
//! sources register on the Rhai engine appears in it, properties in the list of their type.

use ballast::script::{api_help, members_of};
use std::path::Path;

/// (what registers it, its name, the Rhai type of a property: `None` for a function).
fn registrations() -> Vec<(String, String, Option<&'static str>)> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files: Vec<_> = std::fs::read_dir(root.join("src/script"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    let mut out = Vec::new();
    for f in files {
        let text = std::fs::read_to_string(&f).unwrap();
        for (n, line) in text.lines().enumerate() {
            let at = format!("{}:{}", f.display(), n + 1);
            // `engine.register_fn("name", ...)`
            if let Some(name) = literal_after(line, "register_fn(\"") {
                out.push((at.clone(), name, None));
            }
            // `engine.register_get("name", |b: &mut BallRef| ...)` and the setters.
            for call in ["register_get(\"", "register_set(\"", "register_get_set(\""] {
                if let Some(name) = literal_after(line, call) {
                    out.push((at.clone(), name, type_of(line)));
                }
            }
            // The getter and setter macros: `ball_get!(engine, sh, "name", ...)`.
            for (mac, ty) in [
                ("ball_get!(", "Ball"),
                ("ball_set!(", "Ball"),
                ("wall_get!(", "Wall"),
                ("clump_get!(", "Clump"),
            ] {
                if let Some(i) = line.find(mac) {
                    if let Some(name) = literal_after(&line[i..], "\"") {
                        out.push((at.clone(), name, Some(ty)));
                    }
                }
            }
        }
    }
    out
}

fn literal_after(line: &str, open: &str) -> Option<String> {
    let i = line.find(open)? + open.len();
    let len = line[i..].find('"')?;
    Some(line[i..i + len].to_string())
}

fn type_of(line: &str) -> Option<&'static str> {
    [
        ("BallRef", "Ball"),
        ("WallRef", "Wall"),
        ("ContactV", "Contact"),
        ("ClumpRef", "Clump"),
        ("Vec3R", "vec3"),
    ]
    .into_iter()
    .find(|(rust, _)| line.contains(&format!("&mut {rust}")))
    .map(|(_, rhai)| rhai)
}

fn has_word(text: &str, word: &str) -> bool {
    text.match_indices(word).any(|(i, _)| {
        let before = text[..i]
            .chars()
            .next_back()
            .is_none_or(|c| !(c.is_alphanumeric() || c == '_'));
        let after = text[i + word.len()..]
            .chars()
            .next()
            .is_none_or(|c| !(c.is_alphanumeric() || c == '_'));
        before && after
    })
}

#[test]
fn every_registered_function_and_property_is_in_help_rhai() {
    let help = api_help();
    let regs = registrations();
    // The scan finds the registrations (a changed idiom must update this test, not skip it).
    assert!(
        regs.iter().filter(|r| r.2.is_none()).count() > 80,
        "{} functions found",
        regs.len()
    );
    assert!(regs
        .iter()
        .any(|r| r.1 == "stress_tensor" && r.2 == Some("Ball")));
    assert!(regs
        .iter()
        .any(|r| r.1 == "inertia" && r.2 == Some("Clump")));
    let mut missing = Vec::new();
    for (at, name, ty) in &regs {
        let ok = match ty {
            None => has_word(&help, name),
            Some(t) => {
                members_of(t).is_some_and(|m| m.contains(&name.as_str())) && has_word(&help, name)
            }
        };
        if !ok {
            missing.push(format!("{at}: {name} ({})", ty.unwrap_or("function")));
        }
    }
    assert!(
        missing.is_empty(),
        "registered but not in `help rhai`:\n{}",
        missing.join("\n")
    );
}
