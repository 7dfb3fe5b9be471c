//! `help rhai` and completion cannot drift from what is registered: the engine's own function
//! table ([`ballast::script::registered`]) and the documentation tables name the same
//! functions, properties, setters and methods, in both directions.

use ballast::script::{
    api_help, registered, Registered, Session, SessionOptions, BALL_METHODS, BALL_PROPERTIES,
    CLUMP_METHODS, CLUMP_PROPERTIES, CONTACT_PROPERTIES, RHAI_FUNCTIONS, SYS_FUNCTIONS,
    VEC3_MEMBERS, WALL_PROPERTIES,
};
use std::collections::BTreeSet;

fn engine_api() -> Vec<Registered> {
    registered(Session::new(SessionOptions::default()).engine())
}

/// The documented properties (`props`) and methods of a Rhai type.
fn documented(of: &str) -> (&'static [&'static str], &'static [&'static str]) {
    match of {
        "Ball" => (BALL_PROPERTIES, BALL_METHODS),
        "Wall" => (WALL_PROPERTIES, &[]),
        "Contact" => (CONTACT_PROPERTIES, &[]),
        "Clump" => (CLUMP_PROPERTIES, CLUMP_METHODS),
        // `to_array` is a method; x, y, z are properties.
        "vec3" => (&VEC3_MEMBERS[..3], &VEC3_MEMBERS[3..]),
        other => panic!("no documentation list for the type {other}"),
    }
}

/// The names after `settable:` in the paragraph of `help rhai` that starts with `heading`.
fn settable_in_help(help: &str, heading: &str) -> BTreeSet<String> {
    let at = help
        .find(heading)
        .unwrap_or_else(|| panic!("`help rhai` has no `{heading}`"));
    let rest = &help[at..];
    let s = rest.find("settable:").expect("a settable list") + "settable:".len();
    rest[s..]
        .lines()
        .next()
        .unwrap()
        .split(',')
        .map(|w| w.trim().to_string())
        .filter(|w| !w.is_empty())
        .collect()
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
fn every_registered_function_is_documented_and_every_documented_one_registered() {
    let api = engine_api();
    let table: BTreeSet<&str> = RHAI_FUNCTIONS
        .iter()
        .chain(SYS_FUNCTIONS)
        .map(|(n, _, _)| *n)
        .collect();
    let mut undocumented = Vec::new();
    let mut functions = BTreeSet::new();
    for r in &api {
        let Registered::Function { name, receiver } = r else {
            continue;
        };
        functions.insert(name.as_str());
        let method = receiver.is_some_and(|t| documented(t).1.contains(&name.as_str()));
        if !(table.contains(name.as_str()) || method) {
            undocumented.push(format!("{name} (receiver {receiver:?})"));
        }
    }
    // The list is read from the engine: it holds the model functions and the file helpers.
    assert!(functions.len() > 80, "{} functions found", functions.len());
    for f in ["cycle", "ball_servo", "write_text", "run_jobs", "plot_xy"] {
        assert!(functions.contains(f), "{f} not found among {functions:?}");
    }
    assert!(
        undocumented.is_empty(),
        "registered but in no documentation table:\n{}",
        undocumented.join("\n")
    );
    // A documented function is registered, except the hook a script defines itself.
    let hooks: Vec<&str> = RHAI_FUNCTIONS
        .iter()
        .filter(|(_, sig, _)| sig.starts_with("fn "))
        .map(|(n, _, _)| *n)
        .collect();
    assert_eq!(hooks, ["on_bond_break"]);
    let unregistered: Vec<&&str> = table
        .iter()
        .filter(|n| !functions.contains(**n) && !hooks.contains(n))
        .collect();
    assert!(
        unregistered.is_empty(),
        "documented but not registered: {unregistered:?}"
    );
    let help = api_help();
    for n in &table {
        assert!(has_word(&help, n), "`help rhai` does not show {n}");
    }
}

#[test]
fn every_registered_property_and_method_is_documented_and_back() {
    let api = engine_api();
    let help = api_help();
    for of in ["Ball", "Wall", "Contact", "Clump", "vec3"] {
        let (props, methods) = documented(of);
        let got: BTreeSet<&str> = api
            .iter()
            .filter_map(|r| match r {
                Registered::Property { of: o, name, .. } if *o == of => Some(name.as_str()),
                _ => None,
            })
            .collect();
        let listed: BTreeSet<&str> = props.iter().copied().collect();
        assert_eq!(
            got, listed,
            "{of}: registered properties vs the documented list"
        );
        for m in methods {
            assert!(
                api.iter().any(|r| matches!(r,
                    Registered::Function { name, receiver: Some(t) } if name == m && *t == of)),
                "{of}.{m}() is documented but not registered"
            );
        }
        for p in props.iter().chain(methods) {
            assert!(has_word(&help, p), "`help rhai` does not show {of}.{p}");
        }
    }
    // The setters, against the `settable:` lists of `help rhai`.
    for (of, heading) in [
        ("Ball", "Ball handles"),
        ("Wall", "Wall handles"),
        ("Clump", "Clump handles"),
        ("vec3", "vec3 values"),
    ] {
        let set: BTreeSet<String> = api
            .iter()
            .filter_map(|r| match r {
                Registered::Property {
                    of: o,
                    name,
                    settable: true,
                } if *o == of => Some(name.clone()),
                _ => None,
            })
            .collect();
        assert_eq!(
            set,
            settable_in_help(&help, heading),
            "{of}: registered setters vs `help rhai`"
        );
    }
    assert!(
        !api.iter().any(|r| matches!(
            r,
            Registered::Property {
                of: "Contact",
                settable: true,
                ..
            }
        )),
        "Contact has a setter that `help rhai` does not document"
    );
}

#[test]
fn completion_offers_exactly_the_registered_functions() {
    let names = ballast::script::function_names(Session::new(SessionOptions::default()).engine());
    let api = engine_api();
    let from_api: BTreeSet<&str> = api
        .iter()
        .filter_map(|r| match r {
            Registered::Function { name, .. } => Some(name.as_str()),
            _ => None,
        })
        .collect();
    assert_eq!(
        names.iter().map(String::as_str).collect::<BTreeSet<_>>(),
        from_api
    );
    assert!(names.windows(2).all(|w| w[0] < w[1]), "sorted, each once");
    // The standard library and operators are not ballast's to document.
    for n in ["print", "len", "+", "to_string", "get$pos"] {
        assert!(!names.iter().any(|m| m == n), "{n} offered");
    }
}
