//! The command language, end to end: lexing, parsing against the registry, substitutions,
//! errors with exact positions, help and completion, and robustness on nasty input.

use ballast::lang::{
    check_source, completions, help_text, lex, needs_more_input, parse_command, ArgValue, Command,
    Item, LangError, NoSubstitute, RangeFilter, Script, Span, Substitute, SubstituteError, Value,
    COMMANDS, NOUNS, RANGE_ELEMENTS,
};
use std::collections::HashMap;
use std::path::PathBuf;

/// A fake scripting engine: variables and expressions from tables; records every call.
#[derive(Default)]
struct Fake {
    vars: HashMap<String, Value>,
    exprs: HashMap<String, Value>,
    calls: Vec<String>,
}

impl Fake {
    fn new() -> Fake {
        let mut f = Fake::default();
        f.vars.insert("n".into(), Value::Int(250));
        f.vars.insert("r".into(), Value::Real(0.5e-3));
        f.vars.insert("g".into(), Value::Vec3([0.0, 0.0, -9.81]));
        f.vars.insert("grp".into(), Value::Str("sand".into()));
        f.vars.insert("flag".into(), Value::Bool(true));
        f.vars.insert("nan".into(), Value::Real(f64::NAN));
        f.exprs.insert("2*r".into(), Value::Real(1e-3));
        f.exprs
            .insert("vec3(1,2,3)".into(), Value::Vec3([1.0, 2.0, 3.0]));
        f.exprs.insert("n/2".into(), Value::Int(125));
        f.exprs.insert("len".into(), Value::Real(0.05));
        f.exprs
            .insert("\"ne\" + \"w\"".into(), Value::Str("new".into()));
        f.exprs.insert("i".into(), Value::Int(7));
        f.exprs
            .insert("\"x\" + \"y\"".into(), Value::Str("xy".into()));
        f.exprs.insert("a[1] + b[\"]\"]".into(), Value::Real(3.0));
        f
    }
}

impl Substitute for Fake {
    fn var(&mut self, name: &str) -> Result<Value, SubstituteError> {
        self.calls.push(format!("@{name}"));
        self.vars
            .get(name)
            .cloned()
            .ok_or_else(|| SubstituteError::NotFound(format!("variable `{name}` not found")))
    }
    fn expr(&mut self, src: &str) -> Result<Value, SubstituteError> {
        self.calls.push(format!("[{src}]"));
        self.exprs
            .get(src)
            .cloned()
            .ok_or_else(|| SubstituteError::Failed(format!("cannot evaluate `{src}`")))
    }
}

fn commands_of(script: &Script) -> Vec<&[ballast::lang::Token]> {
    script
        .items
        .iter()
        .filter_map(|i| match i {
            Item::Command(t) => Some(t.as_slice()),
            _ => None,
        })
        .collect()
}

fn parse_with(src: &str, subst: &mut dyn Substitute) -> Result<Command, LangError> {
    let script = lex("in.dem", src)?;
    let cmds = commands_of(&script);
    assert_eq!(cmds.len(), 1, "expected one command in {src:?}");
    parse_command(&script, cmds[0], subst)
}

fn parse(src: &str) -> Command {
    parse_with(src, &mut Fake::new()).unwrap_or_else(|e| panic!("{e}"))
}

fn err(src: &str) -> String {
    match parse_with(src, &mut Fake::new()) {
        Ok(c) => panic!("{src:?} parsed: {c:?}"),
        Err(e) => e.header(),
    }
}

fn full_err(src: &str) -> String {
    let script = match lex("in.dem", src) {
        Ok(s) => s,
        Err(e) => return e.to_string(),
    };
    let mut out = None;
    for t in commands_of(&script) {
        if let Err(e) = parse_command(&script, t, &mut Fake::new()) {
            out = Some(e.to_string());
            break;
        }
    }
    out.unwrap_or_else(|| panic!("{src:?} has no error"))
}

// ------------------------------------------------------------------------------- basics

#[test]
fn abbreviations_and_case() {
    let c = parse("BALL Gen NUM 100 RAD 1e-3 2e-3");
    assert_eq!((c.noun, c.verb), ("ball", "generate"));
    assert_eq!(c.int("number"), Some(100));
    assert_eq!(
        c.get("radius").unwrap().value,
        ArgValue::Reals(vec![1e-3, 2e-3])
    );
    let c = parse("mo cyc 10");
    assert_eq!(
        (c.noun, c.verb, c.int("steps")),
        ("model", "cycle", Some(10))
    );
    // Exact match beats a longer candidate; hyphenated prefixes per part.
    let c = parse("ball fix velocity v-z vel-y");
    let names: Vec<&str> = c.args.iter().map(|a| a.name).collect();
    assert_eq!(names, ["velocity", "velocity-z", "velocity-y"]);
    // Aliases.
    assert_eq!(parse("model step 5").verb, "cycle");
    assert_eq!(parse("ball init dens 2650").verb, "attribute");
    assert_eq!(parse("cont par kn 1 norm 2 sh 3").verb, "parallel-bond");
    // Choice words by prefix.
    let c = parse("plot balls col vel view yz file 'a b.svg'");
    assert_eq!(c.word("color-by"), Some("velocity"));
    assert_eq!(c.word("view"), Some("yz"));
    assert_eq!(c.str("file"), Some("a b.svg"));
}

#[test]
fn ambiguity_lists_candidates() {
    assert_eq!(
        err("m new"),
        "in.dem:1:1: error: ambiguous command `m`: could be `measure`, `model`"
    );
    assert_eq!(
        err("model s 3"),
        "in.dem:1:7: error: ambiguous verb `s` for `model`: could be `save`, `seed`, `solve`, `step`"
    );
    assert_eq!(
        err("ball fix v"),
        "in.dem:1:10: error: ambiguous keyword `v` for `ball fix`: could be `velocity`, `velocity-x`, `velocity-y`, `velocity-z`"
    );
    assert_eq!(
        err("contact model linear kn 1 damp 0.1"),
        "in.dem:1:27: error: ambiguous keyword `damp` for `contact model linear`: could be `damp-normal`, `damp-shear`"
    );
    assert_eq!(
        err("plot balls view x file a.png"),
        "in.dem:1:17: error: ambiguous value `x` for `view`: could be `xy`, `xz`"
    );
    assert_eq!(
        err("ball delete range pos 0 1"),
        "in.dem:1:19: error: ambiguous range element `pos`: could be `position-x`, `position-y`, `position-z`"
    );
}

#[test]
fn typos_get_suggestions() {
    assert_eq!(
        err("bll gen num 1 rad 1"),
        "in.dem:1:1: error: unknown command `bll`; did you mean `ball`?"
    );
    assert_eq!(
        err("ball genrate num 1 rad 1"),
        "in.dem:1:6: error: unknown verb `genrate` for `ball`; did you mean `generate`?"
    );
    assert_eq!(
        err("ball generate number 10 radus 1 2"),
        "in.dem:1:25: error: unknown keyword `radus` for `ball generate`; did you mean `radius`?"
    );
    assert_eq!(
        err("cycle 100"),
        "in.dem:1:1: error: unknown command `cycle`; did you mean `model cycle`?"
    );
    assert_eq!(
        err("ball gen num 5 rad 1 cutoff 1 2"),
        "in.dem:1:22: error: `cutoff` must follow `gauss` in `ball generate`"
    );
    assert_eq!(err("plot balls color-by strss file a.png"), "in.dem:1:21: error: `color-by` expects one of stress, velocity, vx, vy, vz, spin, force, force-applied, force-fluid, coordination, radius, mass, density, damp, position-x, position-y, position-z, displacement, group, none, found `strss`; did you mean `stress`?");
    assert_eq!(
        err("ball delete range grup a"),
        "in.dem:1:19: error: unknown range element `grup`; did you mean `group`?"
    );
    assert_eq!(
        err("model domain extent 0 1 0 1 0 1 condition stop periodik"),
        "in.dem:1:48: error: unknown word `periodik` in `model domain`; did you mean `periodic`?"
    );
    assert_eq!(
        err("ball gen num 5 rad 1 zzzzzzzz"),
        "in.dem:1:22: error: unknown keyword `zzzzzzzz` for `ball generate`; expected one of: number, radius, gauss, box, tries, group, density, seed"
    );
}

#[test]
fn value_errors_name_keyword_type_and_unit() {
    assert_eq!(
        err("ball create position (1,2,3) radius"),
        "in.dem:1:30: error: missing value for `radius`: expected a real in m"
    );
    assert_eq!(
        err("ball create position (1,2,3) radius big"),
        "in.dem:1:37: error: `radius` expects a real in m, found word `big`"
    );
    assert_eq!(
        err("ball create position (1,2) radius 1"),
        "in.dem:1:22: error: `position` expects a vector (x,y,z) in m, found 2 components"
    );
    assert_eq!(
        err("ball create position (1,2,3,4) radius 1"),
        "in.dem:1:22: error: `position` expects a vector (x,y,z) in m, found 4 components"
    );
    assert_eq!(
        err("ball create position 1 2 radius 1"),
        "in.dem:1:22: error: `position` expects a vector (x,y,z) in m, found 2 components"
    );
    assert_eq!(
        err("ball create position (1,2,3"),
        "in.dem:1:22: error: unclosed `(` in the vector of `position`"
    );
    assert_eq!(
        err("model cycle 2.5"),
        "in.dem:1:13: error: `model cycle` expects an integer, found number `2.5`"
    );
    assert_eq!(
        err("model cycle"),
        "in.dem:1:7: error: `model cycle` needs N (an integer)"
    );
    assert_eq!(
        err("model domain extent 0 1 0 1"),
        "in.dem:1:14: error: `extent` expects 6 reals (xl xu yl yu zl zu) in m, found only 4"
    );
    assert_eq!(
        err("wall create name bot position (0,0,0) normal (0,0,1) kn 'stiff'"),
        "in.dem:1:57: error: `kn` expects a real in N/m, found string 'stiff'"
    );
    assert_eq!(
        err("ball gen rad 1"),
        "in.dem:1:6: error: `ball generate` needs `number` (an integer)"
    );
    assert_eq!(
        err("wall servo name top"),
        "in.dem:1:6: error: `wall servo` needs one of `stress`, `force`, `off`"
    );
    assert_eq!(err("wall servo name top stress 1 off"), "in.dem:1:30: error: `stress` and `off` cannot be given together: `wall servo` takes one of `stress`, `force`, `off`");
    assert_eq!(
        err("wall create name w position (0,0,0) normal (0,0,1) kn 1 shear 2"),
        "in.dem:1:57: error: `shear` cannot be combined with `kn`"
    );
    assert_eq!(
        err("measure create name m position (0,0,0)"),
        "in.dem:1:23: error: `position` needs `radius` too"
    );
    assert_eq!(
        err("contact model linear ks 1"),
        "in.dem:1:15: error: `linear` needs `kn` (a real in N/m)"
    );
    assert_eq!(
        err("ball gen num 1 num 2 rad 1"),
        "in.dem:1:16: error: `number` is given twice"
    );
    assert_eq!(
        err("model new now"),
        "in.dem:1:11: error: unexpected word `now`: `model new` takes no keywords"
    );
    assert_eq!(
        err("ball gen 5"),
        "in.dem:1:10: error: unexpected number `5` in `ball generate`: expected a keyword"
    );
    assert_eq!(err("ball delete range"), "in.dem:1:13: error: `range` needs at least one element: id, group, name, position-x, position-y, position-z");
    assert_eq!(
        err("ball delete range group a id"),
        "in.dem:1:27: error: missing value for `range id`: expected 1 to 2 integers"
    );
    assert_eq!(
        err("ball attribute density 2650 range group a damp 0.7"),
        "in.dem:1:43: error: unknown range element `damp`; expected one of: id, group, name, position-x, position-y, position-z (the range phrase must end the command)"
    );
}

#[test]
fn error_rendering_is_exact() {
    assert_eq!(
        full_err("model new\nball generate number 10 radus 1 2"),
        "in.dem:2:25: error: unknown keyword `radus` for `ball generate`; did you mean `radius`?\n  |\n2 | ball generate number 10 radus 1 2\n  |                         ^^^^^"
    );
    // Inside a continuation line, the position is the token's own line and column.
    assert_eq!(
        full_err("ball generate number 10 &\n    radius 1 2 &   ; the radii\n    bx 0 1 0 1 0 1"),
        "in.dem:3:5: error: unknown keyword `bx` for `ball generate`; did you mean `box`?\n  |\n3 |     bx 0 1 0 1 0 1\n  |     ^^"
    );
    assert_eq!(
        full_err("model new\nball create position (0,0,0) radius 'r"),
        "in.dem:2:37: error: unterminated string\n  |\n2 | ball create position (0,0,0) radius 'r\n  |                                     ^"
    );
}

// ------------------------------------------------------------------------------- lexing

#[test]
fn comments_strings_and_separators() {
    let c = parse("ball create position=(1, 2, 3) radius=0.5 group 'a;b' ; a comment; radius 9");
    assert_eq!(c.vec3("position"), Some([1.0, 2.0, 3.0]));
    assert_eq!(c.real("radius"), Some(0.5));
    assert_eq!(c.str("group"), Some("a;b"));
    let c = parse("model domain extent=(-1,1, -1,1, 0,.5) condition=stop");
    assert_eq!(
        c.reals("extent"),
        Some(vec![-1.0, 1.0, -1.0, 1.0, 0.0, 0.5])
    );
    assert_eq!(
        c.get("condition").unwrap().value,
        ArgValue::Words(vec!["stop"])
    );
    let c = parse("ball gen num 5 rad 1 group \"two words\"");
    assert_eq!(c.str("group"), Some("two words"));
}

#[test]
fn vectors_in_both_forms() {
    let a = parse("model gravity (0, 0, -9.81)");
    let b = parse("model gravity 0 0 -9.81");
    let c = parse("model gravity @g");
    let d = parse("model gravity (@g)");
    for x in [&a, &b, &c, &d] {
        assert_eq!(x.vec3("gravity"), Some([0.0, 0.0, -9.81]));
    }
    let e = parse("ball attribute velocity [vec3(1,2,3)] spin (0,[2*r],0)");
    assert_eq!(e.vec3("velocity"), Some([1.0, 2.0, 3.0]));
    assert_eq!(e.vec3("spin"), Some([0.0, 1e-3, 0.0]));
}

#[test]
fn continuation_lines() {
    let script = lex("c.dem", "ball generate number 10 &\n  radius 1e-3 2e-3 & ; comment after &\n\n  box 0 1 0 1 0 1\nmodel new").unwrap();
    let cmds = commands_of(&script);
    assert_eq!(
        cmds.len(),
        2,
        "an empty line after `&` is part of the continuation"
    );
    let c = parse_command(&script, cmds[0], &mut NoSubstitute).unwrap();
    assert_eq!(c.reals("box"), Some(vec![0.0, 1.0, 0.0, 1.0, 0.0, 1.0]));
    assert_eq!(c.get("radius").unwrap().span, Span::new(2, 3, 6));
    assert_eq!(c.get("box").unwrap().value_span, Span::new(4, 7, 11));
    assert!(needs_more_input("ball gen &"));
    assert!(needs_more_input("ball gen &\n"));
    assert!(!needs_more_input("ball gen num 1"));
}

#[test]
fn define_blocks_are_kept_raw() {
    let src = "model new\ndefine\n  let x = [1, 2]; // ; not a comment, & not a continuation\n  model_new(); 'quote\nend\nmodel seed @x";
    let script = lex("d.dem", src).unwrap();
    assert_eq!(script.items.len(), 3);
    match &script.items[1] {
        Item::Define(d) => {
            assert_eq!(d.source, "  let x = [1, 2]; // ; not a comment, & not a continuation\n  model_new(); 'quote\n");
            assert_eq!(d.first_line, 3);
            assert_eq!(d.end_line, 5);
        }
        other => panic!("{other:?}"),
    }
    assert!(check_source("d.dem", src).is_ok());
    assert!(needs_more_input("define\n  let a = 1;"));
    assert_eq!(
        lex("d.dem", "model new\nDEFINE\nlet a = 1;")
            .unwrap_err()
            .header(),
        "d.dem:2:1: error: this `define` block has no closing line `end`"
    );
}

// ------------------------------------------------------------------------------- substitutions

#[test]
fn substitutions_fill_slots_before_typing() {
    let mut f = Fake::new();
    let c = parse_with(
        "ball gen num @n rad @r [2*r] box 0 [len] 0 1 0 1 group @grp",
        &mut f,
    )
    .unwrap();
    assert_eq!(c.int("number"), Some(250));
    assert_eq!(c.reals("radius"), Some(vec![0.5e-3, 1e-3]));
    assert_eq!(c.reals("box"), Some(vec![0.0, 0.05, 0.0, 1.0, 0.0, 1.0]));
    assert_eq!(c.str("group"), Some("sand"));
    // Each substitution evaluated exactly once, in order.
    assert_eq!(f.calls, ["@n", "@r", "[2*r]", "[len]", "@grp"]);

    // An integer slot takes an integral real; a string slot takes a number's text;
    // a choice slot takes a string.
    let c = parse("model cycle [n/2]");
    assert_eq!(c.int("steps"), Some(125));
    let c = parse("plot balls view [\"x\" + \"y\"] file out[i].png");
    assert_eq!(c.word("view"), Some("xy"));
    assert_eq!(c.str("file"), Some("out7.png"));
    assert!(err("plot balls view [\"ne\" + \"w\"] file a.png")
        .contains("`view` expects one of xz|xy|yz, found `new`"));
    // Brackets with quotes and nesting.
    assert_eq!(
        parse("model cycle 1 calm [a[1] + b[\"]\"]]").int("calm"),
        Some(3)
    );
}

#[test]
fn substitution_errors() {
    assert_eq!(
        err("model cycle @nope"),
        "in.dem:1:13: error: `@nope`: variable `nope` not found"
    );
    assert_eq!(
        err("model cycle [1+]"),
        "in.dem:1:13: error: `[1+]`: cannot evaluate `1+`"
    );
    assert_eq!(
        err("model cycle @grp"),
        "in.dem:1:13: error: `model cycle` expects an integer, but `@grp` gave the string \"sand\""
    );
    assert_eq!(
        err("model cycle @r"),
        "in.dem:1:13: error: `model cycle` expects an integer, but `@r` gave the number 0.0005"
    );
    assert_eq!(
        err("ball create position (0,0,0) radius @g"),
        "in.dem:1:37: error: `radius` expects a real in m, but `@g` gave the vector (0, 0, -9.81)"
    );
    assert_eq!(
        err("ball create position (0,0,0) radius @nan"),
        "in.dem:1:37: error: `radius` expects a finite number, but `@nan` gave NaN"
    );
    assert_eq!(
        err("ball create position (@g, 1) radius 1"),
        "in.dem:1:22: error: `position` expects a vector (x,y,z) in m, found 4 components"
    );
    // Without a scripting engine.
    let s = lex("x", "model cycle @n").unwrap();
    let e = parse_command(&s, commands_of(&s)[0], &mut NoSubstitute).unwrap_err();
    assert_eq!(
        e.header(),
        "x:1:13: error: `@n`: substitutions are not available here"
    );
    // Check mode accepts any substitution.
    assert!(check_source(
        "x",
        "model cycle @n\nmodel gravity @g\nball create position (@a,[b],0) radius @r"
    )
    .is_ok());
}

// ------------------------------------------------------------------------------- ranges, scopes

#[test]
fn ranges_intersect() {
    let c = parse("ball attribute density 2650 range group sand id 1 100 position-z 0 1e-2 name w");
    assert_eq!(c.real("density"), Some(2650.0));
    let f: Vec<RangeFilter> = c.range.iter().map(|r| r.filter.clone()).collect();
    assert_eq!(
        f,
        vec![
            RangeFilter::Group("sand".into()),
            RangeFilter::Id { lo: 1, hi: 100 },
            RangeFilter::Position {
                axis: 2,
                lo: 0.0,
                hi: 1e-2
            },
            RangeFilter::Name("w".into()),
        ]
    );
    assert_eq!(c.range[1].span, Span::new(1, 46, 2));
    let c = parse("ball delete range id 5 pos-x 0 1");
    assert_eq!(c.range[0].filter, RangeFilter::Id { lo: 5, hi: 5 });
    assert_eq!(
        c.range[1].filter,
        RangeFilter::Position {
            axis: 0,
            lo: 0.0,
            hi: 1.0
        }
    );
    assert!(parse("ball delete").range.is_empty());
    assert_eq!(
        err("model new range id 1"),
        "in.dem:1:11: error: unexpected word `range`: `model new` takes no keywords"
    );
}

#[test]
fn sub_keywords_nest() {
    let c = parse("ball gen num 10 rad 1 2 gauss cutoff 0.75 1.25 box 0 1 0 1 0 1");
    let g = c.get("gauss").unwrap();
    assert_eq!(g.value, ArgValue::Flag);
    assert_eq!(g.reals("cutoff"), Some(vec![0.75, 1.25]));
    assert!(c.has("box"));
    let c = parse("contact model linear kn 1e8 fric 0.5 damp-n 0.2 range group G");
    let l = c.get("linear").unwrap();
    assert_eq!(
        (l.real("kn"), l.real("friction"), l.real("damp-normal")),
        (Some(1e8), Some(0.5), Some(0.2))
    );
    assert_eq!(c.range[0].filter, RangeFilter::Group("G".into()));
    let c = parse("model timestep auto safety 0.5");
    assert_eq!(c.get("auto").unwrap().real("safety"), Some(0.5));
    assert_eq!(parse("model timestep auto").real_or_default("fix"), None);
    assert_eq!(parse("model timestep fix 1e-6").real("fix"), Some(1e-6));
    // `radius multiply M` vs `radius R`.
    let c = parse("ball attribute radius multiply 1.1");
    assert_eq!(c.get("radius").unwrap().real("multiply"), Some(1.1));
    assert_eq!(
        parse("ball attribute radius 2e-3").real("radius"),
        Some(2e-3)
    );
    // The same keyword name at two levels: the history's name, then the quantity's wall.
    let c = parse("history add name closure wall.position-z name top every 100");
    assert_eq!(c.str("name"), Some("closure"));
    let q = c.get("quantity").unwrap();
    assert_eq!(q.value, ArgValue::Str("wall.position-z".into()));
    assert_eq!(q.str("name"), Some("top"));
    assert_eq!(c.int("every"), Some(100));
    // Defaults from the registry.
    assert_eq!(
        parse("wall servo name top stress 1e6").real_or_default("gain"),
        Some(0.5)
    );
}

#[test]
fn mixed_kinds() {
    let c = parse("fluid grid cells 10 4 2 visc 1e-3 dens 1000 inlet x-h 2e5");
    assert_eq!(
        c.get("cells").unwrap().value,
        ArgValue::Ints(vec![10, 4, 2])
    );
    assert_eq!(
        c.get("inlet").unwrap().value,
        ArgValue::List(vec![ArgValue::Word("x-high"), ArgValue::Real(2e5)])
    );
    assert_eq!(
        parse("fluid gradient (1,0,0) porosity loc").word("porosity"),
        Some("local")
    );
    assert_eq!(
        parse("fluid gradient (1,0,0) porosity 0.4").real("porosity"),
        Some(0.4)
    );
    let c = parse("plot history produced 'closure' f out.png");
    assert_eq!(
        c.get("histories").unwrap().value,
        ArgValue::Strs(vec!["produced".into(), "closure".into()])
    );
    assert_eq!(c.str("file"), Some("out.png"));
    let c = parse("help ball gen");
    assert_eq!(
        c.get("topic").unwrap().value,
        ArgValue::Strs(vec!["ball".into(), "gen".into()])
    );
    assert!(parse("help").args.is_empty());
}

#[test]
fn every_spec_command_parses_in_its_example_form() {
    let path = corpus_dir().join("ok-spec-forms.dem");
    let text = std::fs::read_to_string(&path).unwrap();
    let script = lex("ok-spec-forms.dem", &text).unwrap();
    let mut seen = std::collections::HashSet::new();
    for t in commands_of(&script) {
        let c = parse_command(&script, t, &mut Fake::new()).unwrap_or_else(|e| panic!("{e}"));
        seen.insert(c.full_name());
    }
    for c in COMMANDS {
        assert!(
            seen.contains(&c.full_name()),
            "no example of `{}` in ok-spec-forms.dem",
            c.full_name()
        );
    }
}

#[test]
fn the_asgian_example_parses() {
    /// Every substitution gives 1.0 (or the closure stress).
    struct Ones;
    impl Substitute for Ones {
        fn var(&mut self, _: &str) -> Result<Value, SubstituteError> {
            Ok(Value::Real(6.48e6))
        }
        fn expr(&mut self, _: &str) -> Result<Value, SubstituteError> {
            Ok(Value::Real(1.0))
        }
    }
    let text = std::fs::read_to_string(corpus_dir().join("ok-asgian-3c.dem")).unwrap();
    let script = lex("asgian-3c.dem", &text).unwrap();
    let mut names = Vec::new();
    for item in &script.items {
        match item {
            Item::Command(t) => names.push(
                parse_command(&script, t, &mut Ones)
                    .unwrap_or_else(|e| panic!("{e}"))
                    .full_name(),
            ),
            Item::Define(_) => names.push("define".into()),
        }
    }
    assert_eq!(names.len(), 22);
    assert_eq!(names[2], "define");
    assert_eq!(names[3], "model domain");
    let servo = parse_command(&script, commands_of(&script)[10], &mut Ones).unwrap();
    assert_eq!(
        (servo.full_name().as_str(), servo.real("stress")),
        ("wall servo", Some(6.48e6))
    );
}

// ------------------------------------------------------------------------------- help, completion

#[test]
fn help_and_completion_read_the_registry() {
    let h = help_text(Some("ball gen")).unwrap();
    assert!(h.contains("  ball generate number N radius RLO [RHI] [gauss [cutoff LO HI]] [box xl xu yl yu zl zu]"), "{h}");
    assert!(h.contains("  tries     T: an integer               -       20000         most placement attempts in all"), "{h}");
    let all = help_text(None).unwrap();
    for c in COMMANDS {
        assert!(all.contains(&c.full_name()));
    }
    assert_eq!(
        completions(""),
        NOUNS
            .iter()
            .map(|n| n.name.to_string())
            .collect::<Vec<_>>()
            .tap(|v| v.sort())
    );
    assert_eq!(completions("ball gen num 10 g"), ["gauss", "group"]);
    assert_eq!(
        completions("wall servo name top stress 1 "),
        ["area", "gain", "velocity-max"]
    );
    assert_eq!(
        completions("ball list range id 1 2 "),
        RANGE_ELEMENTS
            .iter()
            .map(|k| k.name.to_string())
            .collect::<Vec<_>>()
            .tap(|v| v.sort())
    );
    assert_eq!(completions("plot balls view "), ["xy", "xz", "yz"]);
}

trait Tap: Sized {
    fn tap(self, f: impl FnOnce(&mut Self)) -> Self;
}
impl<T> Tap for T {
    fn tap(mut self, f: impl FnOnce(&mut Self)) -> Self {
        f(&mut self);
        self
    }
}

// ------------------------------------------------------------------------------- robustness

fn corpus_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/corpus/lang")
}

/// Substitutions with values drawn from a seed: every type, including non-finite reals.
struct Chaos(u64);
impl Chaos {
    fn next(&mut self) -> u64 {
        // xorshift64*
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn value(&mut self) -> Result<Value, SubstituteError> {
        Ok(match self.next() % 9 {
            0 => Value::Real(f64::NAN),
            1 => Value::Real(f64::INFINITY),
            2 => Value::Int(i64::MIN),
            3 => Value::Int(self.next() as i64 % 1000),
            4 => Value::Str(["", "stress", "x", "'", "a b"][(self.next() % 5) as usize].into()),
            5 => Value::Vec3([1.0, f64::NAN, -0.0]),
            6 => Value::Bool(true),
            7 => return Err(SubstituteError::Failed("boom".into())),
            _ => Value::Real((self.next() % 2000) as f64 / 7.0 - 100.0),
        })
    }
}
impl Substitute for Chaos {
    fn var(&mut self, _: &str) -> Result<Value, SubstituteError> {
        self.value()
    }
    fn expr(&mut self, _: &str) -> Result<Value, SubstituteError> {
        self.value()
    }
}

/// Everything a user can do with a text: lex, check, parse, complete each prefix, ask help.
/// Errors must point inside the text.
fn exercise(name: &str, text: &str, seed: u64) {
    let lines: Vec<&str> = text.split('\n').collect();
    let in_text = |e: &LangError| {
        assert!(
            e.line >= 1 && e.line <= lines.len().max(1),
            "{name}: line {} out of range\n{text:?}\n{e}",
            e.line
        );
        let len = lines
            .get(e.line - 1)
            .map(|l| l.trim_end_matches('\r').chars().count())
            .unwrap_or(0);
        assert!(
            e.col >= 1 && e.col <= len + 1,
            "{name}: col {} past line end {len}\n{text:?}\n{e}",
            e.col
        );
        let _ = e.to_string();
    };
    let _ = needs_more_input(text);
    if let Err(e) = check_source(name, text) {
        in_text(&e);
    }
    if let Ok(script) = lex(name, text) {
        for t in commands_of(&script) {
            for s in [seed, seed ^ 0x9e37_79b9_7f4a_7c15, 1] {
                match parse_command(&script, t, &mut Chaos(s | 1)) {
                    Err(e) => in_text(&e),
                    Ok(c) => {
                        let _ = c.full_name();
                    }
                }
            }
            let _ = parse_command(&script, t, &mut NoSubstitute);
        }
    }
    for line in lines.iter().take(20) {
        let cut: Vec<usize> = line
            .char_indices()
            .map(|(i, _)| i)
            .chain([line.len()])
            .collect();
        for &i in cut.iter().step_by((cut.len() / 40).max(1)) {
            let (start, words) = ballast::lang::complete(&line[..i]);
            assert!(start <= i && line.is_char_boundary(start));
            let _ = words;
        }
        let _ = help_text(Some(line));
    }
}

#[test]
fn corpus_of_nasty_inputs_never_panics() {
    let mut n = 0;
    for entry in std::fs::read_dir(corpus_dir()).unwrap() {
        let path = entry.unwrap().path();
        let bytes = std::fs::read(&path).unwrap();
        let text = String::from_utf8_lossy(&bytes).into_owned();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        exercise(&name, &text, 7);
        if name.starts_with("ok-") {
            check_source(&name, &text).unwrap_or_else(|e| panic!("{e}"));
        }
        n += 1;
    }
    assert!(n >= 10, "corpus missing ({n} files)");
}

fn vocabulary() -> Vec<String> {
    let mut v: Vec<String> = Vec::new();
    for c in COMMANDS {
        v.push(c.noun.into());
        v.push(c.verb.into());
        fn kws(ks: &[ballast::lang::KeywordSpec], v: &mut Vec<String>) {
            for k in ks {
                v.push(k.name.into());
                v.extend(k.kind.choices().iter().map(|s| s.to_string()));
                kws(k.sub, v);
            }
        }
        kws(c.keywords, &mut v);
        kws(c.positional, &mut v);
    }
    v.extend(RANGE_ELEMENTS.iter().map(|k| k.name.to_string()));
    for s in [
        "range",
        "define",
        "end",
        "1",
        "-2.5",
        ".5",
        "1e-3",
        "1e999",
        "99999999999999999999",
        "(",
        ")",
        ",",
        "=",
        "&",
        ";",
        "@x",
        "@",
        "[1]",
        "[",
        "]",
        "[[]]",
        "'s'",
        "'",
        "\"",
        "(1,2,3)",
        "(1,2)",
        "()",
        "&\n",
        "\n",
        "\t",
        "é",
        "v-x",
        "pos-",
        "-",
        "--",
        "a-b-c",
        "\r\n",
        "``",
        "[`]`]",
        "m",
        "b",
        "g",
    ] {
        v.push(s.into());
    }
    v
}

#[test]
fn random_token_soups_never_panic() {
    let vocab = vocabulary();
    let mut rng = Chaos(0x0123_4567_89ab_cdef);
    for case in 0..3000u64 {
        let n = 1 + (rng.next() % 14) as usize;
        let mut s = String::new();
        for _ in 0..n {
            s.push_str(&vocab[(rng.next() % vocab.len() as u64) as usize]);
            if !rng.next().is_multiple_of(5) {
                s.push(' ');
            }
        }
        exercise(&format!("soup{case}"), &s, case + 1);
    }
}

#[test]
fn random_strings_never_panic() {
    let alphabet: Vec<char> = "abgnmrxz019.-+eE ()[],=;&@'\"`\\\t\n\r_éß🎈"
        .chars()
        .collect();
    let mut rng = Chaos(0xfeed_beef_dead_cafe);
    for case in 0..3000u64 {
        let n = (rng.next() % 40) as usize;
        let s: String = (0..n)
            .map(|_| alphabet[(rng.next() % alphabet.len() as u64) as usize])
            .collect();
        exercise(&format!("str{case}"), &s, case + 1);
    }
}

/// A command keyword written after a positional value that takes a sub-keyword of the same
/// name goes to the value: the error says so at that word, and the synopsis puts the command's
/// own keyword first (`history add name H QUANTITY [id N] [name NAME]`).
#[test]
fn a_keyword_taken_by_the_positional_value_is_explained() {
    assert_eq!(
        err("history add time name t"),
        "in.dem:1:18: error: `history add` needs `name` (a string) before QUANTITY: this `name` \
         belongs to QUANTITY"
    );
    let c = parse("history add name t wall.stress name top every 5");
    assert_eq!(
        c.get("name").map(|a| a.value.clone()),
        Some(ArgValue::Str("t".into()))
    );
    let help = help_text(Some("history add")).unwrap();
    assert!(
        help.contains("history add name H QUANTITY [id N] [name NAME] [every N]"),
        "{help}"
    );
}
