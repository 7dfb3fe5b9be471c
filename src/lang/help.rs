//! `help` text and tab completion, both generated from the [registry](super::registry).

use super::lexer::{is_word_char, lex_inner, parse_number, Item};
use super::parse::{abbreviates, completion_candidates, expects, resolve, suggest, Match};
use super::registry::{
    commands_of, CommandSpec, Constraint, KeywordSpec, Kind, COMMANDS, NOUNS, RANGE_ELEMENTS,
};

const WIDTH: usize = 96;

/// Why `help TOPIC` has no text: the message says which word and suggests the nearest one.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum HelpError {
    /// More than NOUN VERB KEYWORD (the words given).
    #[error("help takes at most three words (NOUN VERB KEYWORD), got `{0}`")]
    TooManyWords(String),
    /// A word that abbreviates several topics, verbs or keywords.
    #[error("{0}")]
    Ambiguous(String),
    /// No topic, verb or keyword of that name.
    #[error("{0}")]
    Unknown(String),
}

/// Help on `topic`: `None` for the list of commands; `"ball"` for a noun's verbs;
/// `"ball generate"` (abbreviations accepted: `"ball gen"`) for one command's doc, syntax line
/// and keyword table; `"range"` for the range phrase; `"syntax"` (or `"define"`) for the
/// rules of the language. An unknown topic is an error message suggesting the nearest one.
pub fn help_text(topic: Option<&str>) -> Result<String, HelpError> {
    let words: Vec<&str> = topic
        .map(|t| t.split_whitespace().collect())
        .unwrap_or_default();
    if words.is_empty() {
        return Ok(overview());
    }
    if words.len() > 3 {
        return Err(HelpError::TooManyWords(words.join(" ")));
    }
    #[derive(Clone, Copy)]
    enum Topic {
        Noun(&'static str),
        Range,
        Syntax,
    }
    let mut cands: Vec<(&'static str, &'static str, Topic)> = NOUNS
        .iter()
        .map(|n| (n.name, n.name, Topic::Noun(n.name)))
        .collect();
    cands.push(("range", "range", Topic::Range));
    cands.push(("syntax", "syntax", Topic::Syntax));
    cands.push(("define", "define", Topic::Syntax));
    let topic = match resolve(words[0], cands.clone()) {
        Match::One(t) => t,
        Match::Ambiguous(c) => {
            return Err(HelpError::Ambiguous(format!(
                "ambiguous help topic `{}`: could be {}",
                words[0],
                quote(&c)
            )))
        }
        Match::None => {
            return Err(HelpError::Unknown(
                match suggest(words[0], cands.iter().map(|c| c.0)) {
                    Some(s) => format!("no help on `{}`; did you mean `{s}`?", words[0]),
                    None => format!(
                        "no help on `{}`; try `help` for the list of commands",
                        words[0]
                    ),
                },
            ))
        }
    };
    let noun = match topic {
        Topic::Range if words.len() == 1 => return Ok(range_help()),
        Topic::Syntax if words.len() == 1 => return Ok(syntax_help()),
        Topic::Noun(n) => n,
        _ => {
            return Err(HelpError::Unknown(format!(
                "`help {}` takes no second word",
                words[0]
            )))
        }
    };
    let verbs: Vec<&'static CommandSpec> = commands_of(noun).collect();
    if words.len() == 3 {
        let cands = verbs.iter().flat_map(|c| {
            let c = *c;
            std::iter::once((c.verb, c.verb, c))
                .chain(c.aliases.iter().map(move |a| (*a, c.verb, c)))
        });
        return match resolve(words[1], cands) {
            Match::One(c) => keyword_help(c, words[2]),
            _ => Err(HelpError::Unknown(format!(
                "`help {noun} {}`: no such command (see `help {noun}`)",
                words[1]
            ))),
        };
    }
    if words.len() == 1 {
        if verbs.len() == 1 {
            return Ok(command_help(verbs[0]));
        }
        return Ok(noun_help(noun));
    }
    let cands = verbs.iter().flat_map(|c| {
        let c = *c;
        std::iter::once((c.verb, c.verb, c)).chain(c.aliases.iter().map(move |a| (*a, c.verb, c)))
    });
    match resolve(words[1], cands) {
        Match::One(c) => Ok(command_help(c)),
        Match::Ambiguous(c) => Err(HelpError::Ambiguous(format!(
            "ambiguous verb `{}` for `{noun}`: could be {}",
            words[1],
            quote(&c)
        ))),
        Match::None => Err(HelpError::Unknown(
            match suggest(words[1], verbs.iter().map(|c| c.verb)) {
                Some(s) => format!(
                    "unknown verb `{}` for `{noun}`; did you mean `{s}`?",
                    words[1]
                ),
                None => format!(
                    "unknown verb `{}` for `{noun}`; expected one of: {}",
                    words[1],
                    verbs.iter().map(|c| c.verb).collect::<Vec<_>>().join(", ")
                ),
            },
        )),
    }
}

fn quote(names: &[&str]) -> String {
    names
        .iter()
        .map(|n| format!("`{n}`"))
        .collect::<Vec<_>>()
        .join(", ")
}

fn overview() -> String {
    let mut s = String::from(
        "Commands are NOUN VERB keywords... [range ...]; any unique prefix will do (`ball gen num 100`).\n\
         `help NOUN VERB` documents one command (`help NOUN VERB KEYWORD` one of its keywords or laws),\n\
         `help syntax` the language, `help range` the range phrase.\n",
    );
    let w = COMMANDS
        .iter()
        .map(|c| c.full_name().len())
        .max()
        .unwrap_or(0);
    for n in NOUNS {
        s.push('\n');
        for c in commands_of(n.name) {
            s.push_str(&format!("  {:<w$}  {}\n", c.full_name(), c.doc));
        }
    }
    s.push_str(&format!(
        "\n  {:<w$}  {}\n",
        "define ... end", "a block of Rhai run in the model's global scope"
    ));
    s
}

fn noun_help(noun: &'static str) -> String {
    let n = NOUNS.iter().find(|n| n.name == noun).expect("noun");
    let mut s = format!("{}: {}\n\n", n.name, n.doc);
    for c in commands_of(noun) {
        s.push_str(&format!("  {}\n      {}\n", syntax_line(c), c.doc));
    }
    if let Some((_, d)) = super::registry::NOUN_DETAILS
        .iter()
        .find(|(n, _)| *n == noun)
    {
        s.push('\n');
        s.push_str(&wrap(d, 2));
    }
    s
}

/// The syntax line of a command: `ball create position (x,y,z) radius R [group NAME]`.
pub fn syntax_line(spec: &CommandSpec) -> String {
    syntax_parts(spec).join(" ")
}

/// The syntax line wrapped at whole items, continuation lines indented further.
fn syntax_wrapped(spec: &CommandSpec, indent: usize) -> String {
    let mut out = String::new();
    let mut cur = " ".repeat(indent);
    let mut first = true;
    for part in syntax_parts(spec) {
        if indent + 4 + part.len() > WIDTH && part.starts_with('(') && part.contains(" | ") {
            // A long group of alternatives: one alternative per line.
            out.push_str(cur.trim_end());
            out.push('\n');
            let inner = &part[1..part.len() - 1];
            for (i, alt) in inner.split(" | ").enumerate() {
                let lead = if i == 0 { "( " } else { "| " };
                out.push_str(&format!("{}{lead}{alt}\n", " ".repeat(indent + 4)));
            }
            out.push_str(&format!("{})", " ".repeat(indent + 4)));
            cur = out.split_off(out.rfind('\n').map(|i| i + 1).unwrap_or(0));
            first = false;
            continue;
        }
        if !first && cur.len() + 1 + part.len() > WIDTH {
            out.push_str(cur.trim_end());
            out.push('\n');
            cur = " ".repeat(indent + 4);
            first = true;
        }
        if !first {
            cur.push(' ');
        }
        cur.push_str(&part);
        first = false;
    }
    out.push_str(cur.trim_end());
    out.push('\n');
    out
}

fn syntax_parts(spec: &CommandSpec) -> Vec<String> {
    let mut parts: Vec<String> = vec![spec.full_name()];
    // A keyword written after a positional value that takes a sub-keyword of the same name is
    // read as that sub-keyword (`history add name H QUANTITY name W`): such keywords come first.
    let clashes = |k: &KeywordSpec| {
        spec.positional
            .iter()
            .any(|p| p.sub.iter().any(|s| s.name == k.name))
    };
    let (first, last): (Vec<KeywordSpec>, Vec<KeywordSpec>) =
        spec.keywords.iter().cloned().partition(|k| clashes(k));
    parts.extend(scope_syntax(&first, spec.rules));
    for p in spec.positional {
        let mut m = p.meta_text();
        let subs = scope_syntax(p.sub, p.rules);
        if !subs.is_empty() {
            m = format!("{m} {}", subs.join(" "));
        }
        parts.push(if p.required || m.starts_with('[') {
            m
        } else {
            format!("[{m}]")
        });
    }
    parts.extend(scope_syntax(&last, spec.rules));
    if spec.range {
        parts.push("[range ...]".into());
    }
    parts
}

fn keyword_syntax(k: &KeywordSpec) -> String {
    let mut s = k.name.to_string();
    let m = k.meta_text();
    if !m.is_empty() {
        if k.optional_value {
            s.push_str(&format!(" {m}|"));
        } else {
            s.push(' ');
            s.push_str(&m);
        }
    }
    let subs = scope_syntax(k.sub, k.rules);
    if k.optional_value {
        s.push_str(&subs.join(" ").replace(['[', ']'], ""));
    } else if !subs.is_empty() {
        s.push(' ');
        s.push_str(&subs.join(" "));
    }
    s
}

fn scope_syntax(ks: &[KeywordSpec], rules: &[Constraint]) -> Vec<String> {
    let mut out = Vec::new();
    let mut done: Vec<&str> = Vec::new();
    for k in ks {
        if done.contains(&k.name) {
            continue;
        }
        let group = rules.iter().find_map(|r| match r {
            Constraint::ExactlyOne(n) if n.contains(&k.name) => Some((n, true)),
            Constraint::AtMostOne(n) if n.contains(&k.name) => Some((n, false)),
            _ => None,
        });
        match group {
            Some((names, exactly)) => {
                let alts: Vec<String> = names
                    .iter()
                    .filter_map(|n| ks.iter().find(|k| k.name == *n))
                    .map(keyword_syntax)
                    .collect();
                done.extend(names.iter());
                out.push(if exactly {
                    format!("({})", alts.join(" | "))
                } else {
                    format!("[{}]", alts.join(" | "))
                });
            }
            None => {
                done.push(k.name);
                let s = keyword_syntax(k);
                out.push(if k.required { s } else { format!("[{s}]") });
            }
        }
    }
    out
}

/// Wraps `text` at [`WIDTH`]: consecutive lines that start at the margin form a paragraph and
/// are re-flowed; an indented line (a formula) is kept as it is.
fn wrap(text: &str, indent: usize) -> String {
    let pad = " ".repeat(indent);
    let mut out = String::new();
    let mut para: Vec<&str> = Vec::new();
    let flush = |para: &mut Vec<&str>, out: &mut String| {
        let mut cur = String::new();
        for word in para.iter().flat_map(|l| l.split_whitespace()) {
            if !cur.is_empty() && indent + cur.len() + 1 + word.len() > WIDTH {
                out.push_str(&format!("{pad}{cur}\n"));
                cur.clear();
            }
            if !cur.is_empty() {
                cur.push(' ');
            }
            cur.push_str(word);
        }
        if !cur.is_empty() {
            out.push_str(&format!("{pad}{cur}\n"));
        }
        para.clear();
    };
    for line in text.lines() {
        if line.starts_with(char::is_whitespace) && !line.trim().is_empty() {
            flush(&mut para, &mut out);
            out.push_str(&format!("{pad}{}\n", line.trim_end()));
        } else {
            para.push(line);
        }
    }
    flush(&mut para, &mut out);
    out
}

fn value_text(k: &KeywordSpec) -> String {
    match k.kind {
        Kind::Flag => "-".into(),
        _ => {
            let m = k.meta_text();
            let d = k.kind.describe();
            if m.is_empty() {
                d
            } else {
                format!("{m}: {d}")
            }
        }
    }
}

fn table(rows: &[(String, String, String, String, String)]) -> String {
    let w0 = rows.iter().map(|r| r.0.len()).max().unwrap_or(0).max(7);
    let w1 = rows
        .iter()
        .map(|r| r.1.len())
        .max()
        .unwrap_or(0)
        .clamp(5, 40);
    let w2 = rows.iter().map(|r| r.2.len()).max().unwrap_or(0).max(4);
    let w3 = rows.iter().map(|r| r.3.len()).max().unwrap_or(0).max(7);
    let mut s = format!(
        "  {:<w0$}  {:<w1$}  {:<w2$}  {:<w3$}  {}\n",
        "keyword", "value", "unit", "default", "description"
    );
    for r in rows {
        s.push_str(
            format!(
                "  {:<w0$}  {:<w1$}  {:<w2$}  {:<w3$}  {}",
                r.0, r.1, r.2, r.3, r.4
            )
            .trim_end(),
        );
        s.push('\n');
    }
    s
}

fn rows_of(
    ks: &[KeywordSpec],
    depth: usize,
    rows: &mut Vec<(String, String, String, String, String)>,
) {
    for k in ks {
        let default = if k.required {
            "required".to_string()
        } else if k.default.is_empty() {
            "-".to_string()
        } else {
            k.default.to_string()
        };
        rows.push((
            format!("{}{}", "  ".repeat(depth), k.name),
            value_text(k),
            k.unit.to_string(),
            default,
            k.doc.to_string(),
        ));
        rows_of(k.sub, depth + 1, rows);
    }
}

fn rule_text(r: &Constraint, scope: &str) -> String {
    match r {
        Constraint::ExactlyOne(n) => format!("{scope}exactly one of {}", quote(n)),
        Constraint::AtMostOne(n) => format!("{scope}at most one of {}", quote(n)),
        Constraint::AtLeastOne(n) => format!("{scope}at least one of {}", quote(n)),
        Constraint::Requires(a, b) => format!("{scope}`{a}` needs `{b}`"),
        Constraint::Excludes(a, b) => format!("{scope}`{a}` and `{b}` exclude each other"),
    }
}

fn collect_rules(ks: &[KeywordSpec], out: &mut Vec<String>) {
    for k in ks {
        for r in k.rules {
            out.push(rule_text(r, &format!("after `{}`: ", k.name)));
        }
        collect_rules(k.sub, out);
    }
}

/// The full help of one command: doc, syntax, details, keyword table, rules.
pub fn command_help(spec: &CommandSpec) -> String {
    let mut s = format!("{}: {}\n\n", spec.full_name(), spec.doc);
    s.push_str(&syntax_wrapped(spec, 2));
    if !spec.aliases.is_empty() {
        s.push_str(&format!(
            "  (also: {})\n",
            spec.aliases
                .iter()
                .map(|a| format!("{} {a}", spec.noun))
                .collect::<Vec<_>>()
                .join(", ")
        ));
    }
    if !spec.details.is_empty() {
        s.push('\n');
        s.push_str(&wrap(spec.details, 2));
    }
    let mut rows = Vec::new();
    rows_of(spec.positional, 0, &mut rows);
    for r in rows.iter_mut() {
        r.0 = format!("{} (value)", r.0.trim());
    }
    rows_of(spec.keywords, 0, &mut rows);
    if spec.range {
        rows.push((
            "range".into(),
            "ELEMENT...".into(),
            "-".into(),
            "everything".into(),
            "see `help range`".into(),
        ));
    }
    if !rows.is_empty() {
        s.push('\n');
        s.push_str(&table(&rows));
    }
    let mut rules: Vec<String> = spec.rules.iter().map(|r| rule_text(r, "")).collect();
    collect_rules(spec.keywords, &mut rules);
    if !rules.is_empty() {
        s.push('\n');
        for r in rules {
            s.push_str(&format!("  {r}\n"));
        }
    }
    s
}

/// Every keyword of `ks` and of their sub-keywords, depth first.
fn all_keywords(ks: &'static [KeywordSpec], out: &mut Vec<&'static KeywordSpec>) {
    for k in ks {
        out.push(k);
        all_keywords(k.sub, out);
    }
}

/// `help NOUN VERB WORD`: one keyword of a command (`help contact model brittle`), with its
/// sub-keywords and rules, or the keyword that takes WORD as a choice (`help plot balls
/// velocity`).
fn keyword_help(spec: &'static CommandSpec, word: &str) -> Result<String, HelpError> {
    let mut ks = Vec::new();
    all_keywords(spec.positional, &mut ks);
    all_keywords(spec.keywords, &mut ks);
    let name = spec.full_name();
    let show = |k: &'static KeywordSpec, what: String| {
        let mut s = format!("{name} {what}: {}\n\n", k.doc);
        let mut rows = Vec::new();
        rows_of(std::slice::from_ref(k), 0, &mut rows);
        s.push_str(&table(&rows));
        let mut rules = Vec::new();
        collect_rules(std::slice::from_ref(k), &mut rules);
        if !rules.is_empty() {
            s.push('\n');
            for r in rules {
                s.push_str(&format!("  {r}\n"));
            }
        }
        s.push_str(&format!("\n  (all of `{name}`: `help {name}`)\n"));
        s
    };
    match resolve(word, ks.iter().map(|k| (k.name, k.name, *k))) {
        Match::One(k) => return Ok(show(k, k.name.to_string())),
        Match::Ambiguous(c) => {
            return Err(HelpError::Ambiguous(format!(
                "ambiguous keyword `{word}` for `{name}`: could be {}",
                quote(&c)
            )))
        }
        Match::None => {}
    }
    let choices = ks
        .iter()
        .flat_map(|k| k.kind.choices().iter().map(move |c| (*c, *c, *k)));
    match resolve(word, choices) {
        Match::One(k) => {
            let c = k
                .kind
                .choices()
                .iter()
                .find(|c| abbreviates(word, c))
                .copied()
                .unwrap_or(word);
            Ok(show(k, format!("{} {c}", k.name)))
        }
        Match::Ambiguous(c) => Err(HelpError::Ambiguous(format!(
            "ambiguous word `{word}` for `{name}`: could be {}",
            quote(&c)
        ))),
        Match::None => Err(HelpError::Unknown(
            match suggest(word, ks.iter().map(|k| k.name)) {
                Some(s) => format!("`{name}` has no keyword `{word}`; did you mean `{s}`?"),
                None => format!("`{name}` has no keyword `{word}` (see `help {name}`)"),
            },
        )),
    }
}

fn range_help() -> String {
    let mut s = String::from(
        "range: ends a command and selects the objects it applies to; several elements intersect.\n\n  \
         range ELEMENT VALUES [ELEMENT VALUES]...\n\n",
    );
    let mut rows = Vec::new();
    rows_of(RANGE_ELEMENTS, 0, &mut rows);
    s.push_str(&table(&rows));
    s.push_str("\n  e.g. `ball attribute density 2650 range group sand position-z 0 0.01`\n");
    s
}

fn syntax_help() -> String {
    String::from(
        "The command language (modelled on PFC 5+):\n\n\
  - A command is NOUN VERB, then keywords with their values, then an optional `range` phrase.\n\
  - Case does not matter; any unique prefix of a command or keyword is accepted\n\
    (`ball gen num 100`, `mo cyc 10`); hyphenated words by a prefix of each part (`vel-x`).\n\
  - Separators: spaces and `( ) , =`. Vectors are `(x,y,z)` or three numbers.\n\
  - `;` starts a comment, and so does `//` where a token could start (not inside a string\n\
    or a word such as `out//a.csv`); `&` at the end of a line continues the command.\n\
  - Strings in single or double quotes; a bare word or number also serves as a name.\n\
  - `@name` is the value of a Rhai variable; `[expr]` the value of a Rhai expression.\n\
    Either may give a whole vector.\n\
  - A line `define` starts a block of Rhai that ends at a line `end`; it runs in the model's\n\
    global scope: its functions and top-level variables stay available to `@name`, `[expr]`,\n\
    later blocks and callbacks.\n\
  - Values are SI units throughout; `help NOUN VERB` lists each keyword's unit and default.\n",
    )
}

/// Tab completion of `line` (the text before the cursor): the byte offset where the word being
/// completed starts, and the candidate words (sorted) that replace it. Completes nouns, verbs,
/// keywords (of every open scope, minus those already given), range elements and choice values.
pub fn complete(line: &str) -> (usize, Vec<String>) {
    let start = line
        .char_indices()
        .rev()
        .take_while(|(_, c)| is_word_char(*c))
        .last()
        .map(|(i, _)| i)
        .unwrap_or(line.len());
    let partial = line[start..].to_lowercase();
    let before = &line[..start];
    if before.ends_with('@') || (!partial.is_empty() && parse_number(&partial).is_some()) {
        return (start, Vec::new());
    }
    let Ok(script) = lex_inner("<line>", before) else {
        return (start, Vec::new());
    };
    // Inside a comment: nothing to complete.
    if before.contains(';') {
        if let Ok(full) = lex_inner("<line>", line) {
            let n = |s: &super::lexer::Script| {
                s.items
                    .iter()
                    .map(|i| match i {
                        Item::Command(t) => t.len(),
                        _ => 0,
                    })
                    .sum::<usize>()
            };
            if n(&full) == n(&script) && !partial.is_empty() {
                return (start, Vec::new());
            }
        }
    }
    let tokens: &[super::lexer::Token] = match script.items.last() {
        Some(Item::Command(t)) => t,
        Some(Item::Define(_)) => return (start, Vec::new()),
        None => &[],
    };
    let mut out: Vec<String> = completion_candidates(&script, tokens)
        .into_iter()
        .filter(|c| abbreviates(&partial, c))
        .map(|c| c.to_string())
        .collect();
    out.sort();
    out.dedup();
    (start, out)
}

/// The candidate words of [`complete`] alone.
pub fn completions(line_prefix: &str) -> Vec<String> {
    complete(line_prefix).1
}

/// The phrase for a keyword's value type and unit ("a real in m"), as used in errors.
pub fn describe_value(k: &KeywordSpec) -> String {
    expects(k)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn topics() {
        assert!(help_text(None).unwrap().contains("ball generate"));
        let g = help_text(Some("ball gen")).unwrap();
        assert!(g.starts_with("ball generate: "), "{g}");
        assert!(
            g.contains("ball generate number N radius RLO [RHI] [gauss [cutoff LO HI]]"),
            "{g}"
        );
        assert!(help_text(Some("ball")).unwrap().contains("ball fix"));
        assert!(help_text(Some("range")).unwrap().contains("position-x"));
        assert!(help_text(Some("syntax")).unwrap().contains("define"));
        assert_eq!(
            help_text(Some("bal genrate")).unwrap_err().to_string(),
            "unknown verb `genrate` for `ball`; did you mean `generate`?"
        );
        assert_eq!(
            help_text(Some("p")).unwrap_err().to_string(),
            "ambiguous help topic `p`: could be `plot`, `program`"
        );
        assert_eq!(
            help_text(Some("wal")).map(|s| s.starts_with("wall:")),
            Ok(true)
        );
        assert_eq!(
            help_text(Some("zzz")).unwrap_err().to_string(),
            "no help on `zzz`; try `help` for the list of commands"
        );
        // Every command has help.
        for c in COMMANDS {
            let t = help_text(Some(&c.full_name())).unwrap();
            assert!(t.starts_with(&format!("{}: ", c.full_name())), "{t}");
        }
        assert!(help_text(Some("wall servo"))
            .unwrap()
            .contains("advances the wall"));
    }

    #[test]
    fn help_on_one_keyword() {
        let b = help_text(Some("contact model brittle")).unwrap();
        assert!(
            b.starts_with("contact model brittle: linear elastic with breakable cohesion"),
            "{b}"
        );
        assert!(b.contains("tension") && b.contains("N     required"), "{b}");
        assert!(!b.contains("hertz"), "other laws are left out: {b}");
        // Abbreviations, and a choice word names the keyword that takes it.
        assert!(help_text(Some("co mo brit"))
            .unwrap()
            .starts_with("contact model brittle: "));
        let v = help_text(Some("plot balls displacement")).unwrap();
        assert!(
            v.starts_with("plot balls color-by displacement: field that colours the balls"),
            "{v}"
        );
        assert_eq!(
            help_text(Some("contact model britle"))
                .unwrap_err()
                .to_string(),
            "`contact model` has no keyword `britle`; did you mean `brittle`?"
        );
        assert_eq!(
            help_text(Some("a b c d")).unwrap_err(),
            HelpError::TooManyWords("a b c d".into())
        );
        assert!(matches!(help_text(Some("p")), Err(HelpError::Ambiguous(_))));
        assert!(matches!(help_text(Some("zzz")), Err(HelpError::Unknown(_))));
        assert_eq!(
            help_text(Some("a b c d")).unwrap_err().to_string(),
            "help takes at most three words (NOUN VERB KEYWORD), got `a b c d`"
        );
    }

    #[test]
    fn completion() {
        assert_eq!(completions("ba"), ["ball"]);
        assert_eq!(completions("m"), ["measure", "model"]);
        assert_eq!(completions("model s"), ["save", "seed", "solve"]);
        assert_eq!(complete("ball gen"), (5, vec!["generate".to_string()]));
        assert_eq!(completions("ball generate number 10 r"), ["radius"]);
        assert_eq!(completions("ball generate number 10 gauss c"), ["cutoff"]);
        assert_eq!(
            completions("model domain extent 0 1 0 1 0 1 condition "),
            CONDITIONS_SORTED
        );
        assert_eq!(completions("plot balls color-by s"), ["spin", "stress"]);
        assert_eq!(
            completions("ball fix vel"),
            ["velocity", "velocity-x", "velocity-y", "velocity-z"]
        );
        assert_eq!(
            completions("ball delete range "),
            [
                "group",
                "id",
                "name",
                "position-x",
                "position-y",
                "position-z"
            ]
        );
        assert_eq!(
            completions("contact model linear kn 1e8 "),
            [
                "damp-normal",
                "damp-shear",
                "dashpot-mode",
                "friction",
                "ks",
                "range",
                "restitution",
                "rolling-damping",
                "rolling-friction",
                "rolling-model",
            ]
            .iter()
            .map(|s| s.to_string())
            .collect::<Vec<_>>()
            .tap_sort()
        );
        assert_eq!(completions("help ba"), ["ball"]);
        assert_eq!(completions("help ball g"), ["generate"]);
        assert!(completions("ball gen 'unterminated").is_empty());
        assert!(completions("model cycle 1").is_empty());
        assert_eq!(
            completions("fluid grid inlet "),
            ["x-high", "x-low", "y-high", "y-low", "z-high", "z-low"]
        );
    }

    const CONDITIONS_SORTED: [&str; 3] = ["destroy", "periodic", "stop"];

    trait TapSort {
        fn tap_sort(self) -> Self;
    }
    impl TapSort for Vec<String> {
        fn tap_sort(mut self) -> Self {
            self.sort();
            self
        }
    }
}
