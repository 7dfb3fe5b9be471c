//! The REPL (`ballast` with no argument): commands and Rhai on one prompt, one model, one
//! set of globals and functions (see `help repl`).

use super::{parse_run_args, session_from, stop_on_ctrl_c, RunOptions, USAGE};
use crate::lang::{near_noun, needs_more_input, registry::NOUNS};
use crate::script::{members_of, Session};
use rustyline::completion::Completer;
use rustyline::error::ReadlineError;
use rustyline::highlight::Highlighter;
use rustyline::hint::Hinter;
use rustyline::history::DefaultHistory;
use rustyline::validate::{ValidationContext, ValidationResult, Validator};
use rustyline::{
    Cmd, ConditionalEventHandler, Context, Editor, Event, EventContext, EventHandler, Helper,
    KeyCode, KeyEvent, Modifiers, RepeatCount,
};
use std::borrow::Cow;
use std::cell::RefCell;
use std::io::Write;
use std::path::PathBuf;
use std::rc::Rc;
use std::sync::{Arc, Mutex};

/// The prompt of a new input.
pub const PROMPT: &str = "ballast> ";

/// The prompt of each further line of an unfinished input (as wide as [`PROMPT`]).
///
/// rustyline draws a prompt before the first line of a multi-line buffer only, so Enter on an
/// unfinished input inserts a newline and this text into the buffer itself ([`ContinueLine`]):
/// the terminal shows it, the cursor arithmetic stays right, and every line typed ahead lands
/// in the same buffer. [`strip_prompts`] takes it out again before the input runs.
pub const CONTINUATION: &str = "    ...> ";

/// `text` without the continuation prompts at the starts of its second and later lines.
pub fn strip_prompts(text: &str) -> Cow<'_, str> {
    if !text.contains(CONTINUATION) {
        return Cow::Borrowed(text);
    }
    let mut out = String::with_capacity(text.len());
    for (k, l) in text.split('\n').enumerate() {
        if k > 0 {
            out.push('\n');
            out.push_str(l.strip_prefix(CONTINUATION).unwrap_or(l));
        } else {
            out.push_str(l);
        }
    }
    Cow::Owned(out)
}

/// Enter: on an unfinished input with the cursor at its end, a new line opened by the
/// continuation prompt; otherwise rustyline's own Enter (accept, or a bare newline in the
/// middle of an unfinished input).
pub struct ContinueLine {
    /// Globals and functions of the session, as [`ReplHelper::names`] (shared with the editor's
    /// key handler, which must be `Send`).
    pub names: Arc<Mutex<Vec<String>>>,
}

impl ContinueLine {
    /// The command for Enter on `line` with the cursor at byte `pos`.
    pub fn on_enter(&self, line: &str, pos: usize) -> Option<Cmd> {
        let names = self.names.lock().ok()?;
        (pos == line.len() && input_incomplete(&strip_prompts(line), &names))
            .then(|| Cmd::Insert(1, format!("\n{CONTINUATION}")))
    }
}

impl ConditionalEventHandler for ContinueLine {
    fn handle(&self, _: &Event, _: RepeatCount, _: bool, ctx: &EventContext) -> Option<Cmd> {
        self.on_enter(ctx.line(), ctx.pos())
    }
}

/// Default journal file, in the working directory.
pub const DEFAULT_JOURNAL: &str = "ballast-journal.dem";

/// Rhai keywords offered by completion.
const RHAI_KEYWORDS: &[&str] = &[
    "let",
    "const",
    "fn",
    "if",
    "else",
    "for",
    "in",
    "while",
    "loop",
    "break",
    "continue",
    "return",
    "throw",
    "try",
    "catch",
    "import",
    "export",
    "as",
    "true",
    "false",
    "print",
    "debug",
    "switch",
    "do",
    "until",
    "private",
    "this",
    "type_of",
    "is_def_var",
    "Fn",
    "call",
    "len",
    "push",
    "quit",
];

/// True when `line` is a command (its first word is a command noun or a unique prefix of one,
/// used as a word, or `define`), false when it is Rhai. `names` are the globals and
/// functions, so that a lone word naming one is Rhai.
pub fn is_command(line: &str, names: &[String]) -> bool {
    let t = line.trim_start();
    let end = t
        .find(|c: char| !(c.is_alphanumeric() || c == '_' || c == '-'))
        .unwrap_or(t.len());
    let word = &t[..end];
    if word.is_empty() {
        return false;
    }
    let lw = word.to_lowercase();
    if lw == "define" {
        return true;
    }
    let rest = t[end..].trim_start();
    if let Some(c) = rest.chars().next() {
        if "=+-*/.([{;!<>%&|^?:,".contains(c) && !rest.starts_with(';') && !rest.starts_with("//") {
            return false;
        }
    } else if names.iter().any(|n| n == word) {
        return false;
    }
    let exact = NOUNS
        .iter()
        .any(|n| n.name == lw || n.aliases.contains(&lw.as_str()));
    if exact {
        return true;
    }
    if names.iter().any(|n| n == word) {
        return false;
    }
    let matches = NOUNS.iter().filter(|n| n.name.starts_with(&lw)).count();
    if matches == 1 {
        return true;
    }
    // `WORD WORD ...` where WORD is a typo of a noun (`blal create ...`): Rhai lines rarely
    // start with two bare words, so the command parser's "did you mean" helps more than a
    // Rhai syntax error.
    rest.starts_with(|c: char| c.is_alphanumeric() || c == '_')
        && !RHAI_KEYWORDS.contains(&lw.as_str())
        && near_noun(&lw).is_some()
}

/// True when Rhai text has unclosed `( [ {` (strings and comments skipped).
pub fn rhai_incomplete(text: &str) -> bool {
    let mut depth: i64 = 0;
    let c: Vec<char> = text.chars().collect();
    let mut i = 0;
    while i < c.len() {
        match c[i] {
            '/' if c.get(i + 1) == Some(&'/') => {
                while i < c.len() && c[i] != '\n' {
                    i += 1;
                }
            }
            '/' if c.get(i + 1) == Some(&'*') => {
                i += 2;
                while i + 1 < c.len() && !(c[i] == '*' && c[i + 1] == '/') {
                    i += 1;
                }
                if i + 1 >= c.len() {
                    return true;
                }
                i += 1;
            }
            q @ ('"' | '`' | '\'') => {
                i += 1;
                while i < c.len() && c[i] != q {
                    if c[i] == '\\' {
                        i += 1;
                    }
                    i += 1;
                }
                if i >= c.len() && q == '`' {
                    return true;
                }
            }
            '(' | '[' | '{' => depth += 1,
            ')' | ']' | '}' => depth -= 1,
            _ => {}
        }
        i += 1;
    }
    depth > 0
}

/// Completion, multi-line validation.
pub struct ReplHelper {
    /// Globals and functions of the session (refreshed after each input).
    pub names: Rc<RefCell<Vec<String>>>,
    /// Globals and the Rhai type of their value (`b` -> `Ball`), for completion after `b.`
    /// (refreshed after each input).
    pub types: Rc<RefCell<Vec<(String, String)>>>,
    /// The functions the session's engine has registered ([`crate::script::function_names`]).
    pub functions: Vec<String>,
}

impl ReplHelper {
    /// Candidates for `line` up to the cursor: (start byte, words).
    pub fn candidates(&self, line: &str) -> (usize, Vec<String>) {
        let names = self.names.borrow();
        if is_command(line, &names) {
            return crate::lang::complete(line);
        }
        // Rhai: the word before the cursor.
        let start = line
            .char_indices()
            .rev()
            .take_while(|(_, c)| c.is_alphanumeric() || *c == '_')
            .last()
            .map(|(i, _)| i)
            .unwrap_or(line.len());
        let word = &line[start..];
        let after_dot = line[..start].ends_with('.');
        let mut out: Vec<String> = if after_dot {
            // The members of the value's type when the word before the dot is a global;
            // else those of every handle type.
            let before = &line[..start - 1];
            let var_start = before
                .char_indices()
                .rev()
                .take_while(|(_, c)| c.is_alphanumeric() || *c == '_')
                .last()
                .map(|(i, _)| i)
                .unwrap_or(before.len());
            let var = &before[var_start..];
            let typed = self
                .types
                .borrow()
                .iter()
                .find(|(n, _)| n == var)
                .and_then(|(_, t)| members_of(t));
            let members = typed.unwrap_or_else(|| {
                ["Ball", "Wall", "Contact", "Clump", "vec3"]
                    .iter()
                    .flat_map(|t| members_of(t).unwrap_or_default())
                    .collect()
            });
            members
                .into_iter()
                .filter(|p| p.starts_with(word))
                .map(|p| p.to_string())
                .collect()
        } else {
            let mut v: Vec<String> = self
                .functions
                .iter()
                .map(String::as_str)
                .chain(RHAI_KEYWORDS.iter().copied())
                .filter(|p| p.starts_with(word))
                .map(|p| p.to_string())
                .collect();
            v.extend(names.iter().filter(|n| n.starts_with(word)).cloned());
            if line[..start].trim().is_empty() {
                // The first word may also start a command.
                v.extend(
                    NOUNS
                        .iter()
                        .filter(|n| n.name.starts_with(word))
                        .map(|n| n.name.to_string()),
                );
                if "define".starts_with(word) {
                    v.push("define".into());
                }
            }
            v
        };
        out.sort();
        out.dedup();
        (start, out)
    }
}

impl Completer for ReplHelper {
    type Candidate = String;
    fn complete(
        &self,
        line: &str,
        pos: usize,
        _ctx: &Context<'_>,
    ) -> rustyline::Result<(usize, Vec<String>)> {
        let (start, mut words) = self.candidates(&line[..pos]);
        // A unique command word is followed by a space, ready for the next word.
        if words.len() == 1
            && is_command(&line[..pos], &self.names.borrow())
            && !line[pos..].starts_with(' ')
        {
            words[0].push(' ');
        }
        Ok((start, words))
    }
}

impl Hinter for ReplHelper {
    type Hint = String;
}

impl Highlighter for ReplHelper {}

impl Validator for ReplHelper {
    fn validate(&self, ctx: &mut ValidationContext) -> rustyline::Result<ValidationResult> {
        Ok(
            if input_incomplete(&strip_prompts(ctx.input()), &self.names.borrow()) {
                ValidationResult::Incomplete
            } else {
                ValidationResult::Valid(None)
            },
        )
    }
}

impl Helper for ReplHelper {}

/// True while an input needs more lines: an open `define` block, a trailing `&`, or Rhai with
/// unclosed brackets.
pub fn input_incomplete(text: &str, names: &[String]) -> bool {
    if is_command(text, names) {
        needs_more_input(text)
    } else {
        rhai_incomplete(text)
    }
}

/// What one input did.
#[derive(Debug, PartialEq)]
pub enum Outcome {
    /// Ran; `Some(text)` is a Rhai value to show.
    Ok(Option<String>),
    /// Failed with this (already rendered) error.
    Error(String),
    /// `quit`/`exit`.
    Quit,
}

/// The REPL's state apart from the terminal: a session and its journal.
pub struct Repl {
    /// The session.
    pub session: Session,
    journal: Option<std::fs::File>,
    count: usize,
}

impl Repl {
    /// A REPL over `session`, journaling to `journal` (appended).
    pub fn new(session: Session, journal: Option<PathBuf>) -> Repl {
        let journal = journal.and_then(|p| {
            let f = std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(&p);
            match f {
                Ok(mut f) => {
                    let secs = std::time::SystemTime::now()
                        .duration_since(std::time::UNIX_EPOCH)
                        .map(|d| d.as_secs())
                        .unwrap_or(0);
                    let _ = writeln!(
                        f,
                        "; ballast {} REPL session (unix time {secs})",
                        env!("CARGO_PKG_VERSION")
                    );
                    Some(f)
                }
                Err(e) => {
                    eprintln!("warning: cannot open the journal '{}': {e}", p.display());
                    None
                }
            }
        });
        Repl {
            session,
            journal,
            count: 0,
        }
    }

    /// Globals and the Rhai type names of their values (for completion after `NAME.`).
    pub fn types(&self) -> Vec<(String, String)> {
        self.session.global_types()
    }

    /// Globals and function names (for completion and command detection).
    pub fn names(&self) -> Vec<String> {
        let mut v = self.session.global_names();
        v.extend(
            self.session
                .function_names()
                .into_iter()
                .filter(|n| !n.starts_with("anon$")),
        );
        v
    }

    /// Appends one input: commands as typed, Rhai inside `define ... end`, the value shown
    /// (if any) as a `; => VALUE` comment (a replay does not echo values). A failed input that
    /// ran (a cycle stopped by Ctrl-C or a callback error, a Rhai error part-way) follows its
    /// error and a `program failed` line saying where an interrupt stopped it, so the replay
    /// does the same and goes on; one that changed nothing (a refused command, Rhai that did
    /// not compile) is commented out below its error.
    fn journal(&mut self, text: &str, is_cmd: bool, result: Result<Option<&str>, (&str, bool)>) {
        let ran = match result {
            Ok(_) => true,
            // A failed command changes nothing, unless it had stepped or ran other inputs.
            Err((_, changed)) if is_cmd => changed,
            Err(_) => self.session.engine().compile(text).is_ok(),
        };
        let stop = self.session.stop_seen();
        let Some(f) = self.journal.as_mut() else {
            return;
        };
        let body = if is_cmd {
            text.to_string()
        } else {
            format!("define\n{text}\nend")
        };
        let mut s = String::new();
        match result {
            Ok(shown) => {
                s.push_str(&format!("{body}\n"));
                for l in shown.unwrap_or("").lines() {
                    s.push_str(&format!("; => {l}\n"));
                }
            }
            Err((err, _)) => {
                for l in err.lines().take(1) {
                    s.push_str(&format!("; error: {l}\n"));
                }
                if ran {
                    s.push_str("program failed");
                    if let Some(p) = stop {
                        if let Some(step) = p.step {
                            s.push_str(&format!(" step {step}"));
                        }
                        s.push_str(&format!(" operations {}", p.operations));
                    }
                    s.push_str(&format!("\n{body}\n"));
                } else {
                    for l in body.lines() {
                        s.push_str(&format!("; {l}\n"));
                    }
                }
            }
        }
        let _ = write!(f, "{s}");
        let _ = f.flush();
    }

    /// Runs one input (possibly several lines).
    pub fn handle(&mut self, text: &str) -> Outcome {
        let t = text.trim();
        if t.is_empty() {
            return Outcome::Ok(None);
        }
        if matches!(t, "quit" | "exit" | "quit()" | "exit()") {
            return Outcome::Quit;
        }
        self.session.clear_interrupt();
        self.session.begin_input();
        self.count += 1;
        let names = self.names();
        let is_cmd = is_command(text, &names);
        let step_before = self.session.model().world.step_count();
        let r = if is_cmd {
            self.session.run_commands("<repl>", text).map(|_| None)
        } else {
            let file = "<repl>".to_string();
            self.session.run_rhai(&file, text).map(|v| {
                if v.is_unit() {
                    None
                } else {
                    Some(self.session.display(&v))
                }
            })
        };
        match r {
            Ok(v) => {
                self.journal(text, is_cmd, Ok(v.as_deref()));
                Outcome::Ok(v)
            }
            Err(e) => {
                let s = e.to_string();
                // Steps taken, an interrupt, or an error inside a called file, a `define`
                // block or a callback: the input ran in part.
                let changed = self.session.model().world.step_count() != step_before
                    || self.session.stop_seen().is_some()
                    || !e.notes.is_empty()
                    || e.kind == crate::exec::ErrorKind::Script;
                self.journal(text, is_cmd, Err((&s, changed)));
                Outcome::Error(s)
            }
        }
    }
}

fn history_path() -> Option<PathBuf> {
    if let Ok(p) = std::env::var("BALLAST_HISTORY") {
        return Some(PathBuf::from(p));
    }
    std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".ballast_history"))
}

/// `ballast` (the REPL); returns the exit code.
pub fn run(args: &[String]) -> i32 {
    let o: RunOptions = match parse_run_args(args) {
        Ok(o) => o,
        Err(e) => return super::report(&e),
    };
    if !o.files.is_empty() {
        eprintln!("error: to run files use `ballast run FILE...`\n{USAGE}");
        return 2;
    }
    if o.view.is_some() {
        eprintln!("error: --view is an option of `ballast run`; in the REPL, `view start [port P]` serves the live view");
        return 2;
    }
    let session = match session_from(&o) {
        Ok(s) => s,
        Err(e) => return super::report(&e),
    };
    stop_on_ctrl_c(&session.interrupt_flag());
    let journal = o
        .journal
        .clone()
        .unwrap_or_else(|| PathBuf::from(DEFAULT_JOURNAL));
    let mut repl = Repl::new(session, Some(journal));
    let names = Rc::new(RefCell::new(repl.names()));
    let mut rl: Editor<ReplHelper, DefaultHistory> = match Editor::new() {
        Ok(e) => e,
        Err(e) => {
            eprintln!("error: cannot start the line editor: {e}");
            return 1;
        }
    };
    let types = Rc::new(RefCell::new(repl.types()));
    let functions = crate::script::function_names(repl.session.engine());
    rl.set_helper(Some(ReplHelper {
        names: names.clone(),
        types: types.clone(),
        functions,
    }));
    // Enter is `\r` from a terminal, `\n` (Ctrl-J) from a pipe or a test's pseudo-terminal.
    let shared_names = Arc::new(Mutex::new(repl.names()));
    for key in [
        KeyEvent(KeyCode::Enter, Modifiers::NONE),
        KeyEvent::ctrl('J'),
        KeyEvent::ctrl('M'),
    ] {
        rl.bind_sequence(
            key,
            EventHandler::Conditional(Box::new(ContinueLine {
                names: shared_names.clone(),
            })),
        );
    }
    let hist = history_path();
    if let Some(h) = &hist {
        let _ = rl.load_history(h);
    }
    println!(
        "ballast {} — commands (`help`) and Rhai (`help rhai`) on one prompt; Ctrl-C stops a cycle, Ctrl-D or `quit` leaves.",
        env!("CARGO_PKG_VERSION")
    );
    loop {
        match rl.readline(PROMPT) {
            Ok(line) => {
                if !line.trim().is_empty() {
                    // With its prompts, so a recalled block looks as it was typed.
                    let _ = rl.add_history_entry(line.as_str());
                    if let Some(h) = &hist {
                        let _ = rl.save_history(h);
                    }
                }
                match repl.handle(&strip_prompts(&line)) {
                    Outcome::Ok(Some(v)) => println!("=> {v}"),
                    Outcome::Ok(None) => {}
                    Outcome::Error(e) => {
                        if e.contains("interrupted") {
                            eprintln!();
                        }
                        eprintln!("{e}")
                    }
                    Outcome::Quit => break,
                }
                *names.borrow_mut() = repl.names();
                if let Ok(mut n) = shared_names.lock() {
                    *n = repl.names();
                }
                *types.borrow_mut() = repl.types();
                let _ = std::io::stdout().flush();
            }
            Err(ReadlineError::Interrupted) => {
                println!("(Ctrl-C: input cleared; Ctrl-D or `quit` leaves)");
            }
            Err(ReadlineError::Eof) => break,
            Err(e) => {
                eprintln!("error: {e}");
                return 1;
            }
        }
    }
    0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_misspelt_noun_is_a_command() {
        let names = vec!["bal".to_string(), "x".to_string()];
        assert!(is_command(
            "blal create position (0,0,0) radius 0.1",
            &names
        ));
        assert!(is_command("modle cycle 10", &names));
        assert!(is_command("model cycle 10 // settle", &names));
        // Rhai stays Rhai: keywords, assignments, calls, a global of that name.
        for rhai in [
            "let x = 1;",
            "bal.pos",
            "x = 2",
            "print(x)",
            "bal create",
            "for b in balls() { }",
            "balls()",
            "blal",
        ] {
            assert!(!is_command(rhai, &names), "{rhai}");
        }
    }

    #[test]
    fn enter_opens_a_continuation_line_while_the_input_is_unfinished() {
        let h = ContinueLine {
            names: Arc::new(Mutex::new(Vec::new())),
        };
        let cont = Some(Cmd::Insert(1, format!("\n{CONTINUATION}")));
        let block = format!("define\n{CONTINUATION}  let n = 0;");
        assert_eq!(h.on_enter("define", 6), cont);
        assert_eq!(h.on_enter(&block, block.len()), cont);
        assert_eq!(h.on_enter("fn sq(x) {", 10), cont);
        assert_eq!(h.on_enter("ball create radius 0.1 &", 24), cont);
        let done = format!("{block}\n{CONTINUATION}end");
        assert_eq!(h.on_enter(&done, done.len()), None, "a closed block runs");
        assert_eq!(h.on_enter("model cycle 10", 14), None);
        // The cursor inside the text: rustyline's own Enter.
        assert_eq!(h.on_enter("define", 3), None);
        assert_eq!(
            strip_prompts(&done),
            "define\n  let n = 0;\nend",
            "the prompts are not part of the input"
        );
        // A pasted block has no prompts; an indented line keeps its indentation.
        assert_eq!(strip_prompts("define\n  x\nend"), "define\n  x\nend");
    }

    #[test]
    fn completion_after_a_dot_offers_the_type_s_members() {
        let h = ReplHelper {
            names: Rc::new(RefCell::new(vec!["b".into(), "w".into()])),
            types: Rc::new(RefCell::new(vec![
                ("b".into(), "Ball".into()),
                ("w".into(), "Wall".into()),
            ])),
            functions: crate::script::function_names(
                Session::new(crate::script::SessionOptions::default()).engine(),
            ),
        };
        let (_, c) = h.candidates("b.st");
        assert_eq!(c, ["stress", "stress_tensor"]);
        let (_, c) = h.candidates("b.f");
        assert_eq!(
            c,
            [
                "fix",
                "fixity",
                "force",
                "force_applied",
                "force_fluid",
                "free"
            ]
        );
        assert!(
            !h.candidates("b.").1.contains(&"ball1".to_string()),
            "contact properties offered for a ball"
        );
        assert_eq!(h.candidates("w.st").1, ["stiffness", "stress"]);
        assert_eq!(h.candidates("w.a").1, ["area"]);
        // An unknown variable gets every handle's members.
        assert!(h.candidates("c.ball").1.contains(&"ball1".to_string()));
        assert!(h
            .candidates("write_t")
            .1
            .contains(&"write_text".to_string()));
    }
}
