//! The command registry is the one list: every registered command has a handler and every
//! handler a registry entry, and a keyword left out gets the default the registry documents
//! (the one `help` prints), not a second value written in the executor.

use ballast::exec::{handler, HANDLERS};
use ballast::lang::registry::{CommandSpec, COMMANDS};
use ballast::script::{Session, SessionOptions};
use std::collections::BTreeSet;

#[test]
fn every_registered_command_has_a_handler_and_every_handler_a_command() {
    let registered: BTreeSet<(&str, &str)> = COMMANDS.iter().map(|c| (c.noun, c.verb)).collect();
    let handled: BTreeSet<(&str, &str)> = HANDLERS.iter().map(|(n, v, _)| (*n, *v)).collect();
    assert_eq!(
        registered.len(),
        COMMANDS.len(),
        "a command registered twice"
    );
    assert_eq!(handled.len(), HANDLERS.len(), "a command handled twice");
    let no_handler: Vec<_> = registered.difference(&handled).collect();
    let no_entry: Vec<_> = handled.difference(&registered).collect();
    assert!(
        no_handler.is_empty(),
        "registered without a handler: {no_handler:?}"
    );
    assert!(
        no_entry.is_empty(),
        "handled but not registered: {no_entry:?}"
    );
    assert!(COMMANDS.len() > 50, "{} commands", COMMANDS.len());
    for c in COMMANDS {
        assert!(handler(c.noun, c.verb).is_some(), "{}", c.full_name());
    }
    assert!(handler("ball", "explode").is_none());
}

/// The registry's default text of `noun verb` keyword `path` (`["auto", "safety"]` for a
/// sub-keyword).
fn default_of(noun: &str, verb: &str, path: &[&str]) -> &'static str {
    let spec: &CommandSpec = COMMANDS
        .iter()
        .find(|c| c.noun == noun && c.verb == verb)
        .unwrap();
    let mut kw = spec.find_param(path[0]).unwrap();
    for p in &path[1..] {
        kw = kw.find_sub(p).unwrap();
    }
    assert!(
        kw.default_real().is_some(),
        "{noun} {verb} {path:?}: default {:?} is not a number",
        kw.default
    );
    kw.default
}

/// The model (world and outputs, as `{:?}`) after `setup` then `command`.
fn state_after(setup: &str, command: &str) -> String {
    let mut s = Session::new(SessionOptions {
        capture: true,
        ..Default::default()
    });
    s.run_commands("<setup>", setup)
        .unwrap_or_else(|e| panic!("{setup}: {e}"));
    s.run_commands("<case>", command)
        .unwrap_or_else(|e| panic!("{command}: {e}"));
    let m = s.model();
    format!("{:?}\n{:?}", m.world, m.output)
}

const CLUMPS: &str = "model domain extent -1 1 -1 1 -1 1\n\
                      clump template name t spheres 0 0 0 0.1 0.06 0 0 0.08\n";
const BALLS: &str = "model domain extent -1 1 -1 1 -1 1\n\
                     ball create position (0,0,0) radius 0.1\n\
                     ball create position (0.15,0,0) radius 0.1\n\
                     contact model linear kn 1e6\n\
                     ball attribute density 2500\n\
                     model gravity (0,0,-9.81)\n";
const WALL: &str = "model domain extent -1 1 -1 1 -1 1\n\
                    ball create position (0,0,0.09) radius 0.1\n\
                    contact model linear kn 1e6\n\
                     ball attribute density 2500\n\
                    wall create name w position (0,0,0) normal (0,0,1) kn 1e6\n";

/// setup, command with `{}` where the keyword goes, noun, verb, keyword path, another value.
type Case = (
    &'static str,
    &'static str,
    &'static str,
    &'static str,
    &'static [&'static str],
    &'static str,
);

const CASES: &[Case] = &[
    (
        BALLS,
        "ball servo name p stress 1e3 area 1e-2 direction (0,0,-1) {} range id 1 1\nmodel cycle 3",
        "ball",
        "servo",
        &["gain"],
        "0.2",
    ),
    (
        BALLS,
        "ball servo name p stress 1e3 area 1e-2 direction (0,0,-1) {} range id 1 1\nmodel cycle 3",
        "ball",
        "servo",
        &["velocity-max"],
        "0.01",
    ),
    (
        CLUMPS,
        "clump create template t position (0,0,0) {}",
        "clump",
        "create",
        &["damp"],
        "0.3",
    ),
    (
        CLUMPS,
        "clump create template t position (0,0,0) {}",
        "clump",
        "create",
        &["scale"],
        "2",
    ),
    (
        CLUMPS,
        "clump create template t position (0,0,0) {}",
        "clump",
        "create",
        &["density"],
        "1000",
    ),
    (
        CLUMPS,
        "clump generate template t number 4 {}",
        "clump",
        "generate",
        &["tries"],
        "1",
    ),
    (
        CLUMPS,
        "clump generate template t number 4 {}",
        "clump",
        "generate",
        &["scale"],
        "1.5",
    ),
    (
        CLUMPS,
        "clump generate template t number 4 {}",
        "clump",
        "generate",
        &["density"],
        "1000",
    ),
    (
        BALLS,
        "model timestep auto {}",
        "model",
        "timestep",
        &["auto", "safety"],
        "0.5",
    ),
    (
        BALLS,
        "model timestep auto {}",
        "model",
        "timestep",
        &["auto", "interval"],
        "100",
    ),
    (BALLS, "model cycle 20 {}", "model", "cycle", &["calm"], "3"),
    (
        BALLS,
        "history add name h ball.pos.z id 0 {}\nmodel cycle 30",
        "history",
        "add",
        &["every"],
        "7",
    ),
    (
        "model domain extent -1 1 -1 1 -1 1\n",
        "wall create name w position (0,0,0) normal (0,0,1) shear 1e9 {}",
        "wall",
        "create",
        &["poisson"],
        "0.3",
    ),
    (
        WALL,
        "wall servo name w stress 1e3 {}\nmodel cycle 5",
        "wall",
        "servo",
        &["gain"],
        "0.2",
    ),
    (
        WALL,
        "wall servo name w stress 1e3 {}\nmodel cycle 5",
        "wall",
        "servo",
        &["velocity-max"],
        "1e-4",
    ),
];

#[test]
fn an_omitted_keyword_gets_the_default_the_registry_documents() {
    for (setup, command, noun, verb, path, other) in CASES {
        // `{}` stands where the keyword (or, after its parent, the sub-keyword) goes.
        let given =
            |value: &str| command.replace("{}", &format!("{} {value}", path[path.len() - 1]));
        let default = default_of(noun, verb, path);
        let omitted = state_after(setup, &command.replace("{}", ""));
        assert_eq!(
            omitted,
            state_after(setup, &given(default)),
            "`{noun} {verb}` without {path:?} differs from {path:?} = {default} (its documented default)"
        );
        // The keyword is seen: another value changes the model.
        assert_ne!(
            omitted,
            state_after(setup, &given(other)),
            "`{noun} {verb}` {path:?} {other} changes nothing: the case tests nothing"
        );
    }
}

#[test]
fn the_registry_density_default_is_the_core_s() {
    // A ball or clump made without a density gets the core's; the registry shows the same.
    for (noun, verb) in [("clump", "create"), ("clump", "generate")] {
        let d: f64 = default_of(noun, verb, &["density"]).parse().unwrap();
        assert_eq!(d, ballast::core::world::DEFAULT_DENSITY, "{noun} {verb}");
    }
}

/// The word and size defaults of the pictures, the page and the live view are the registry's:
/// a spec with an option left out gives the same drawing options as one that names the
/// registry's default (plot history's height was once documented as a fixed 900 px).
#[test]
fn the_word_defaults_of_the_outputs_are_the_registry_s() {
    use ballast::exec::{html_spec, PlotBallsSpec, PlotFluidSpec, PlotHistorySpec};
    let text = |noun, verb, key| {
        let d = COMMANDS
            .iter()
            .find(|c| c.noun == noun && c.verb == verb)
            .and_then(|c| c.find_param(key))
            .unwrap()
            .default;
        assert!(!d.is_empty(), "{noun} {verb} {key} documents no default");
        d.to_string()
    };
    let nums = |noun, verb, key| -> Vec<f64> {
        text(noun, verb, key)
            .split_whitespace()
            .map(|w| w.parse().unwrap())
            .collect()
    };
    let omitted = PlotBallsSpec {
        file: "x.png".into(),
        ..Default::default()
    };
    let named = PlotBallsSpec {
        color_by: Some(text("plot", "balls", "color-by")),
        view: Some(text("plot", "balls", "view")),
        size: Some(nums("plot", "balls", "size")),
        ..omitted.clone()
    };
    assert_eq!(
        format!("{:?}", omitted.options().unwrap()),
        format!("{:?}", named.options().unwrap())
    );
    let omitted = PlotHistorySpec {
        file: "h.png".into(),
        names: vec!["a".into()],
        ..Default::default()
    };
    let named = PlotHistorySpec {
        size: Some(nums("plot", "history", "size")),
        ..omitted.clone()
    };
    assert_eq!(
        format!("{:?}", omitted.options().unwrap()),
        format!("{:?}", named.options().unwrap())
    );
    let omitted = PlotFluidSpec {
        file: "f.png".into(),
        ..Default::default()
    };
    let named = PlotFluidSpec {
        field: Some(text("plot", "fluid", "field")),
        view: Some(text("plot", "fluid", "view")),
        size: Some(nums("plot", "fluid", "size")),
        ..omitted.clone()
    };
    assert_eq!(
        format!("{:?}", omitted.options().unwrap()),
        format!("{:?}", named.options().unwrap())
    );
    let page = html_spec("v.html");
    assert_eq!(
        Some(page.color_by),
        ballast::plot::ColorBy::parse(&text("export", "html", "color-by")).ok()
    );
    assert_eq!(page.every.to_string(), text("export", "html", "every"));
}
