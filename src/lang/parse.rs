//! The parser: the tokens of one command to a [`Command`], every argument resolved and typed
//! against the [registry](super::registry).
//!
//! - Nouns, verbs, keywords, range elements and choice words are case-insensitive and may be
//!   abbreviated to any unique prefix; a hyphenated word also by a prefix of each part
//!   (`vel-x` for `velocity-x`). An exact match always wins. An ambiguous prefix is an error
//!   listing the candidates; an unknown word is an error suggesting the nearest valid one.
//! - Keyword search goes from the innermost open scope (the sub-keywords of the last keyword
//!   that has some) outwards to the command's keywords; a word found in an outer scope closes
//!   the inner ones.
//! - A word that is no keyword fills the next positional value, if one is pending and takes
//!   words; numbers, strings and substitutions fill pending positionals too.
//! - `@name` and `[expr]` are evaluated through [`Substitute`] when their value is read, exactly
//!   once each, before typing: a vector from a substitution fills a whole vector slot.
//! - The separators `( ) , =` are skipped, except that `(` opens a vector where one is expected;
//!   then exactly three components must come before `)`.

use super::error::{LangError, Span};
use super::lexer::{lex, Item, Script, Token, TokenKind};
use super::registry::{
    commands_of, CommandSpec, Constraint, KeywordSpec, Kind, NOUNS, RANGE_ELEMENTS,
};

/// A value produced by a substitution (`@name` or `[expr]`).
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// A real.
    Real(f64),
    /// An integer.
    Int(i64),
    /// A string.
    Str(String),
    /// A vector.
    Vec3([f64; 3]),
    /// A boolean.
    Bool(bool),
}

/// Why a substitution has no value; its text is shown after the token.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SubstituteError {
    /// No scripting engine at hand.
    #[error("substitutions are not available here")]
    Unavailable,
    /// No variable of that name (the message may suggest the nearest one).
    #[error("{0}")]
    NotFound(String),
    /// The expression failed.
    #[error("{0}")]
    Failed(String),
    /// The value cannot stand for a command value (a map, an array of 2, ...).
    #[error("{0}")]
    NotAValue(String),
}

/// Evaluates substitutions for the parser; the executor implements it over its Rhai scope.
pub trait Substitute {
    /// The value of variable `name` (`@name`). The error text is shown after the token.
    fn var(&mut self, name: &str) -> Result<Value, SubstituteError>;
    /// The value of the expression `src` (the text between `[` and `]`).
    fn expr(&mut self, src: &str) -> Result<Value, SubstituteError>;
}

/// A [`Substitute`] that refuses every substitution (no scripting engine at hand).
#[derive(Debug, Clone, Copy, Default)]
pub struct NoSubstitute;

impl Substitute for NoSubstitute {
    fn var(&mut self, _name: &str) -> Result<Value, SubstituteError> {
        Err(SubstituteError::Unavailable)
    }
    fn expr(&mut self, _src: &str) -> Result<Value, SubstituteError> {
        Err(SubstituteError::Unavailable)
    }
}

/// The typed value of an argument; which variant follows from the keyword's [`Kind`].
#[derive(Debug, Clone, PartialEq)]
pub enum ArgValue {
    /// [`Kind::Flag`], or an optional value left out.
    Flag,
    /// [`Kind::Real`] (and the real of [`Kind::RealOrWord`]).
    Real(f64),
    /// [`Kind::Int`].
    Int(i64),
    /// [`Kind::Vec3`].
    Vec3([f64; 3]),
    /// [`Kind::Str`].
    Str(String),
    /// [`Kind::Word`] (and the word of [`Kind::RealOrWord`]): the canonical choice.
    Word(&'static str),
    /// [`Kind::Reals`].
    Reals(Vec<f64>),
    /// [`Kind::Ints`].
    Ints(Vec<i64>),
    /// [`Kind::Words`]: canonical choices.
    Words(Vec<&'static str>),
    /// [`Kind::Strs`].
    Strs(Vec<String>),
    /// [`Kind::Seq`]: one value per element kind.
    List(Vec<ArgValue>),
}

/// One resolved argument: a keyword (or positional value) and its value.
#[derive(Debug, Clone, PartialEq)]
pub struct Arg {
    /// The keyword's canonical name (for a positional: its registry name).
    pub name: &'static str,
    /// Its registry entry.
    pub spec: &'static KeywordSpec,
    /// Its value.
    pub value: ArgValue,
    /// The sub-keywords given after it (`cutoff` under `gauss`, `kn` under `linear`).
    pub sub: Vec<Arg>,
    /// The keyword token (for a positional: its value).
    pub span: Span,
    /// The value's tokens (on the value's first line); the keyword itself for a flag.
    pub value_span: Span,
}

macro_rules! accessors {
    () => {
        /// The real value of `name` (an integer value is converted).
        pub fn real(&self, name: &str) -> Option<f64> {
            self.get(name).and_then(|a| a.value.as_real())
        }
        /// The integer value of `name`.
        pub fn int(&self, name: &str) -> Option<i64> {
            self.get(name).and_then(|a| a.value.as_int())
        }
        /// The vector value of `name`.
        pub fn vec3(&self, name: &str) -> Option<[f64; 3]> {
            self.get(name).and_then(|a| a.value.as_vec3())
        }
        /// The string value of `name`.
        pub fn str(&self, name: &str) -> Option<&str> {
            self.get(name).and_then(|a| a.value.as_str())
        }
        /// The choice-word value of `name`.
        pub fn word(&self, name: &str) -> Option<&'static str> {
            self.get(name).and_then(|a| a.value.as_word())
        }
        /// The reals of `name` (a single real gives a one-element slice).
        pub fn reals(&self, name: &str) -> Option<Vec<f64>> {
            self.get(name).and_then(|a| a.value.as_reals())
        }
        /// True when `name` was given.
        pub fn has(&self, name: &str) -> bool {
            self.get(name).is_some()
        }
    };
}

impl ArgValue {
    /// As a real (an integer is converted).
    pub fn as_real(&self) -> Option<f64> {
        match self {
            ArgValue::Real(v) => Some(*v),
            ArgValue::Int(i) => Some(*i as f64),
            _ => None,
        }
    }
    /// As an integer.
    pub fn as_int(&self) -> Option<i64> {
        match self {
            ArgValue::Int(i) => Some(*i),
            _ => None,
        }
    }
    /// As a vector.
    pub fn as_vec3(&self) -> Option<[f64; 3]> {
        match self {
            ArgValue::Vec3(v) => Some(*v),
            _ => None,
        }
    }
    /// As a string.
    pub fn as_str(&self) -> Option<&str> {
        match self {
            ArgValue::Str(s) => Some(s),
            _ => None,
        }
    }
    /// As a choice word.
    pub fn as_word(&self) -> Option<&'static str> {
        match self {
            ArgValue::Word(w) => Some(w),
            _ => None,
        }
    }
    /// As reals ([`ArgValue::Real`] and [`ArgValue::Int`] give one; [`ArgValue::Ints`] are
    /// converted).
    pub fn as_reals(&self) -> Option<Vec<f64>> {
        match self {
            ArgValue::Reals(v) => Some(v.clone()),
            ArgValue::Ints(v) => Some(v.iter().map(|&i| i as f64).collect()),
            ArgValue::Real(_) | ArgValue::Int(_) => self.as_real().map(|v| vec![v]),
            _ => None,
        }
    }
}

impl Arg {
    /// The sub-argument `name` (canonical).
    pub fn get(&self, name: &str) -> Option<&Arg> {
        self.sub.iter().find(|a| a.name == name)
    }
    accessors!();
}

/// What a range element selects.
#[derive(Debug, Clone, PartialEq)]
pub enum RangeFilter {
    /// Ids from `lo` to `hi`, inclusive.
    Id {
        /// First id.
        lo: i64,
        /// Last id.
        hi: i64,
    },
    /// Objects of this group.
    Group(String),
    /// The object of this name.
    Name(String),
    /// Centre coordinate `axis` (0 = x, 1 = y, 2 = z) in [`lo`, `hi`] (m).
    Position {
        /// 0, 1 or 2.
        axis: usize,
        /// Lower bound (m).
        lo: f64,
        /// Upper bound (m).
        hi: f64,
    },
}

/// One element of a range phrase; the elements of a phrase intersect.
#[derive(Debug, Clone, PartialEq)]
pub struct RangeElement {
    /// What it selects.
    pub filter: RangeFilter,
    /// The element's keyword token.
    pub span: Span,
}

/// A parsed command.
#[derive(Debug, Clone, PartialEq)]
pub struct Command {
    /// Canonical noun.
    pub noun: &'static str,
    /// Canonical verb ("" for `help`).
    pub verb: &'static str,
    /// Its registry entry.
    pub spec: &'static CommandSpec,
    /// Keywords and positional values, in the order given.
    pub args: Vec<Arg>,
    /// The range phrase (empty: everything).
    pub range: Vec<RangeElement>,
    /// From the noun to the last token on the noun's line.
    pub span: Span,
}

impl Command {
    /// The argument `name` (canonical keyword or positional name, top level).
    pub fn get(&self, name: &str) -> Option<&Arg> {
        self.args.iter().find(|a| a.name == name)
    }
    accessors!();

    /// The real value of `name`, or else its registry default read as a number.
    pub fn real_or_default(&self, name: &str) -> Option<f64> {
        self.real(name)
            .or_else(|| self.spec.find_param(name).and_then(|k| k.default_real()))
    }

    /// `noun verb`.
    pub fn full_name(&self) -> String {
        self.spec.full_name()
    }
}

/// Parses the tokens of one command (an [`Item::Command`] of `script`), evaluating
/// substitutions through `subst`.
pub fn parse_command(
    script: &Script,
    tokens: &[Token],
    subst: &mut dyn Substitute,
) -> Result<Command, LangError> {
    parse_command_classified(script, tokens, subst).map_err(|f| f.error)
}

/// Why a command did not parse: the error, and whether it is a bad value.
#[derive(Debug)]
pub struct ParseFailure {
    /// The positioned error.
    pub error: LangError,
    /// A number of the right form that the command cannot take (a fraction where a count is
    /// wanted, a non-finite value): a bad value (exit code 1), not a syntax error (2).
    pub bad_value: bool,
}

/// [`parse_command`], telling a bad value from a syntax error.
pub fn parse_command_classified(
    script: &Script,
    tokens: &[Token],
    subst: &mut dyn Substitute,
) -> Result<Command, ParseFailure> {
    let mut p = Parser::new(script, tokens, Some(subst), false);
    p.run().map_err(|s| ParseFailure {
        bad_value: matches!(s, Stop::BadValue(_)),
        error: s.into_error(script),
    })
}

/// Checks the tokens of one command without evaluating substitutions (each may stand for any
/// value): what `ballast check` does.
pub fn check_command(script: &Script, tokens: &[Token]) -> Result<(), LangError> {
    let mut p = Parser::new(script, tokens, None, false);
    p.run().map(|_| ()).map_err(|s| s.into_error(script))
}

/// Checks every command of a lexed script (define blocks are not looked into).
pub fn check_script(script: &Script) -> Result<(), LangError> {
    for item in &script.items {
        if let Item::Command(t) = item {
            check_command(script, t)?;
        }
    }
    Ok(())
}

/// Lexes and checks a whole source text.
pub fn check_source(file: &str, text: &str) -> Result<(), LangError> {
    check_script(&lex(file, text)?)
}

/// Lexes and parses a text of commands only (for `command("...")` from Rhai). All
/// substitutions are evaluated before any command runs; a `define` block is an error.
pub fn parse_commands(
    file: &str,
    text: &str,
    subst: &mut dyn Substitute,
) -> Result<Vec<Command>, LangError> {
    let script = lex(file, text)?;
    let mut out = Vec::new();
    for item in &script.items {
        match item {
            Item::Command(t) => out.push(parse_command(&script, t, subst)?),
            Item::Define(d) => {
                return Err(script.error(d.span, "a `define` block cannot be used here"))
            }
        }
    }
    Ok(out)
}

// ------------------------------------------------------------------------------------------
// Name resolution

/// True when `word` (lower case) abbreviates `cand`: a prefix of it, or, for hyphenated words,
/// a non-empty prefix of each part (`vel-x` -> `velocity-x`).
pub(crate) fn abbreviates(word: &str, cand: &str) -> bool {
    if word.is_empty() {
        return true;
    }
    if cand.starts_with(word) {
        return true;
    }
    if word.contains('-') {
        let ws: Vec<&str> = word.split('-').collect();
        let cs: Vec<&str> = cand.split('-').collect();
        return ws.len() == cs.len()
            && ws
                .iter()
                .zip(&cs)
                .all(|(w, c)| !w.is_empty() && c.starts_with(w));
    }
    false
}

pub(crate) enum Match<T> {
    One(T),
    Ambiguous(Vec<&'static str>),
    None,
}

/// Resolves `word` among candidates given as (spelling, canonical, value).
pub(crate) fn resolve<T: Copy>(
    word: &str,
    cands: impl IntoIterator<Item = (&'static str, &'static str, T)>,
) -> Match<T> {
    let w = word.to_lowercase();
    let cands: Vec<_> = cands.into_iter().collect();
    if let Some(&(_, _, t)) = cands.iter().find(|(s, _, _)| *s == w) {
        return Match::One(t);
    }
    let mut hits: Vec<(&'static str, &'static str, T)> = Vec::new();
    for &(s, c, t) in &cands {
        if abbreviates(&w, s) {
            match hits.iter_mut().find(|h| h.1 == c) {
                Some(h) => {
                    if s == c {
                        h.0 = s;
                    }
                }
                None => hits.push((s, c, t)),
            }
        }
    }
    match hits.len() {
        0 => Match::None,
        1 => Match::One(hits[0].2),
        _ => {
            let mut names: Vec<&'static str> = hits.iter().map(|h| h.0).collect();
            names.sort();
            Match::Ambiguous(names)
        }
    }
}

/// Optimal-string-alignment edit distance (a transposition counts 1), over characters.
pub(crate) fn edit_distance(a: &str, b: &str) -> usize {
    let a: Vec<char> = a.chars().collect();
    let b: Vec<char> = b.chars().collect();
    let (n, m) = (a.len(), b.len());
    let mut d = vec![vec![0usize; m + 1]; n + 1];
    for (i, row) in d.iter_mut().enumerate() {
        row[0] = i;
    }
    for (j, cell) in d[0].iter_mut().enumerate() {
        *cell = j;
    }
    for i in 1..=n {
        for j in 1..=m {
            let cost = usize::from(a[i - 1] != b[j - 1]);
            let mut v = (d[i - 1][j] + 1)
                .min(d[i][j - 1] + 1)
                .min(d[i - 1][j - 1] + cost);
            if i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1] {
                v = v.min(d[i - 2][j - 2] + 1);
            }
            d[i][j] = v;
        }
    }
    d[n][m]
}

/// The command noun `word` is a likely typo of (`blal` -> `ball`), if any.
pub fn near_noun(word: &str) -> Option<&'static str> {
    suggest(word, NOUNS.iter().map(|n| n.name))
}

/// The candidate nearest to `word`, when near enough to be a likely typo (the commands'
/// words, and the script layer's names of functions and globals).
pub(crate) fn suggest<'a>(word: &str, cands: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let w = word.to_lowercase();
    let n = w.chars().count();
    let limit = ((n + 1) / 3).max(1);
    let mut best: Option<(usize, &'a str)> = None;
    for c in cands {
        let mut d = edit_distance(&w, c);
        if n >= 4 && c.chars().count() > n {
            // A mistyped abbreviation: compare with the candidate's prefix of the same length.
            let prefix: String = c.chars().take(n).collect();
            d = d.min(edit_distance(&w, &prefix));
        }
        if d <= limit && best.map(|(bd, _)| d < bd).unwrap_or(true) {
            best = Some((d, c));
        }
    }
    best.map(|(_, c)| c)
}

fn quoted_list(names: &[&str]) -> String {
    names
        .iter()
        .map(|n| format!("`{n}`"))
        .collect::<Vec<_>>()
        .join(", ")
}

// ------------------------------------------------------------------------------------------
// The parser

/// What the parser wanted when the tokens ran out (completion mode).
#[derive(Debug, Clone)]
pub(crate) enum Expect {
    Noun,
    Verb(&'static str),
    /// A value with these choice words (possibly none).
    Choices(&'static [&'static str]),
    /// A keyword of the open scopes (the parser state tells which).
    Keyword,
    RangeElement,
}

pub(crate) enum Stop {
    Error(LangError),
    /// A number of the right form that the command cannot take ([`ParseFailure::bad_value`]).
    BadValue(LangError),
    Complete(Expect),
}

impl Stop {
    fn bad_value(self) -> Stop {
        match self {
            Stop::Error(e) => Stop::BadValue(e),
            s => s,
        }
    }

    fn into_error(self, script: &Script) -> LangError {
        match self {
            Stop::Error(e) | Stop::BadValue(e) => e,
            // Not reachable outside completion mode; kept total rather than panicking.
            Stop::Complete(_) => script.error(Span::new(1, 1, 1), "incomplete command"),
        }
    }
}

type PResult<T> = Result<T, Stop>;

/// A scalar read from one token.
enum Sc {
    Num(f64, Option<i64>),
    Word(String),
    Str(String),
    Vec3([f64; 3]),
    Bool(bool),
    /// A substitution in check or completion mode: any value.
    Unknown,
}

struct Frame {
    specs: &'static [KeywordSpec],
    rules: &'static [Constraint],
    args: Vec<Arg>,
    /// The keyword that opened this scope (None for the command level).
    owner: Option<(&'static KeywordSpec, Span)>,
}

/// What a value is being read for, for messages.
struct Ctx {
    spec: &'static KeywordSpec,
    /// "`radius`", "`model cycle`" or "`history add` QUANTITY".
    what: String,
    /// The keyword token (for a positional: the first value token).
    at: Span,
}

/// The pseudo-keyword that starts a range phrase.
static RANGE_KEYWORD: KeywordSpec = KeywordSpec {
    name: "range",
    kind: Kind::Flag,
    meta: "ELEMENT...",
    unit: "-",
    default: "everything",
    doc: "select objects: id A [B] | group G | name N | position-x|y|z A B (elements intersect)",
    required: false,
    optional_value: false,
    sub: &[],
    rules: &[],
};

pub(crate) struct Parser<'a, 's> {
    script: &'a Script,
    toks: &'a [Token],
    pos: usize,
    subst: Option<&'s mut dyn Substitute>,
    completing: bool,
    cmd: Option<&'static CommandSpec>,
    cmd_span: Span,
    frames: Vec<Frame>,
    next_positional: usize,
    /// A choice list that ended with the tokens before it was full (completion).
    open_list: Option<&'static [&'static str]>,
    range: Vec<RangeElement>,
    range_used: bool,
}

impl<'a, 's> Parser<'a, 's> {
    pub(crate) fn new(
        script: &'a Script,
        toks: &'a [Token],
        subst: Option<&'s mut dyn Substitute>,
        completing: bool,
    ) -> Self {
        Parser {
            script,
            toks,
            pos: 0,
            subst,
            completing,
            cmd: None,
            cmd_span: Span::new(1, 1, 1),
            frames: Vec::new(),
            next_positional: 0,
            open_list: None,
            range: Vec::new(),
            range_used: false,
        }
    }

    fn err<T>(&self, span: Span, msg: impl Into<String>) -> PResult<T> {
        Err(Stop::Error(self.script.error(span, msg)))
    }

    fn peek(&self) -> Option<&'a Token> {
        self.toks.get(self.pos)
    }

    fn skip_seps(&mut self) {
        while self.peek().map(|t| t.is_separator()).unwrap_or(false) {
            self.pos += 1;
        }
    }

    /// Skips `, =` only (keeps `(` and `)`, which matter for vectors).
    fn skip_soft_seps(&mut self) {
        while matches!(
            self.peek().map(|t| &t.kind),
            Some(TokenKind::Comma | TokenKind::Equals)
        ) {
            self.pos += 1;
        }
    }

    fn cmd_name(&self) -> String {
        self.cmd.map(|c| c.full_name()).unwrap_or_default()
    }

    /// The command name plus the owners of frames 1..=upto: "`contact model linear`".
    fn scope_name(&self, upto: usize) -> String {
        let mut s = self.cmd_name();
        for f in self.frames.iter().take(upto + 1).skip(1) {
            if let Some((k, _)) = f.owner {
                s.push(' ');
                s.push_str(k.name);
            }
        }
        s
    }

    // -------------------------------------------------------------------------- driver

    pub(crate) fn run(&mut self) -> PResult<Command> {
        let spec = self.command_head()?;
        self.frames.push(Frame {
            specs: spec.keywords,
            rules: spec.rules,
            args: Vec::new(),
            owner: None,
        });
        loop {
            let pending_vec = self
                .pending_positional()
                .map(|k| k.kind == Kind::Vec3)
                .unwrap_or(false);
            if pending_vec {
                self.skip_soft_seps();
                if matches!(self.peek().map(|t| &t.kind), Some(TokenKind::RParen)) {
                    self.skip_seps();
                }
            } else {
                self.skip_seps();
            }
            let Some(tok) = self.peek() else { break };
            if tok.kind == TokenKind::Word {
                match self.lookup_keyword(&tok.text)? {
                    Some((_, k)) if std::ptr::eq(k, &RANGE_KEYWORD) => {
                        self.pos += 1;
                        self.pop_frames_to(0)?;
                        self.parse_range(tok.span)?;
                        break;
                    }
                    Some((fi, k)) => {
                        self.pos += 1;
                        self.pop_frames_to(fi)?;
                        self.take_keyword(k, tok.span)?;
                    }
                    None => {
                        let takes_words = self
                            .pending_positional()
                            .map(|k| {
                                matches!(
                                    k.kind,
                                    Kind::Str
                                        | Kind::Strs { .. }
                                        | Kind::Word(_)
                                        | Kind::RealOrWord(_)
                                )
                            })
                            .unwrap_or(false);
                        if takes_words {
                            self.take_positional()?;
                        } else {
                            return Err(self.unknown_keyword(tok));
                        }
                    }
                }
            } else if self.pending_positional().is_some() {
                self.take_positional()?;
            } else {
                let found = describe_token(tok);
                let msg = if spec.keywords.is_empty() && spec.positional.is_empty() {
                    format!(
                        "unexpected {found}: `{}` takes nothing more",
                        spec.full_name()
                    )
                } else {
                    format!(
                        "unexpected {found} in `{}`: expected a keyword",
                        self.scope_name(self.frames.len() - 1)
                    )
                };
                return self.err(tok.span, msg);
            }
        }
        if self.completing {
            return Err(Stop::Complete(Expect::Keyword));
        }
        self.pop_frames_to(0)?;
        let frame = self.frames.pop().expect("command frame");
        self.check_frame(&frame, None)?;
        for k in &spec.positional[self.next_positional.min(spec.positional.len())..] {
            if k.required {
                return self.err(
                    self.cmd_span,
                    format!(
                        "`{}` needs {} ({})",
                        spec.full_name(),
                        k.meta_text(),
                        expects(k)
                    ),
                );
            }
        }
        let first = self.toks[0].span;
        let last = self
            .toks
            .iter()
            .rev()
            .find(|t| t.span.line == first.line)
            .map(|t| t.span)
            .unwrap_or(first);
        Ok(Command {
            noun: spec.noun,
            verb: spec.verb,
            spec,
            args: frame.args,
            range: std::mem::take(&mut self.range),
            span: first.to(last),
        })
    }

    fn command_head(&mut self) -> PResult<&'static CommandSpec> {
        let Some(tok) = self.peek() else {
            if self.completing {
                return Err(Stop::Complete(Expect::Noun));
            }
            return self.err(Span::new(1, 1, 1), "empty command");
        };
        if tok.kind != TokenKind::Word {
            return self.err(
                tok.span,
                format!("expected a command, found {}", describe_token(tok)),
            );
        }
        self.pos += 1;
        let nouns = NOUNS.iter().flat_map(|n| {
            std::iter::once((n.name, n.name, n.name))
                .chain(n.aliases.iter().map(move |a| (*a, n.name, n.name)))
        });
        let noun = match resolve(&tok.text, nouns) {
            Match::One(n) => n,
            Match::Ambiguous(c) => {
                return self.err(
                    tok.span,
                    format!(
                        "ambiguous command `{}`: could be {}",
                        tok.text,
                        quoted_list(&c)
                    ),
                )
            }
            Match::None => {
                let w = tok.text.to_lowercase();
                let msg = if let Some(s) = suggest(&w, NOUNS.iter().map(|n| n.name)) {
                    format!("unknown command `{}`; did you mean `{s}`?", tok.text)
                } else if let Some(c) = super::registry::COMMANDS
                    .iter()
                    .find(|c| !c.verb.is_empty() && c.verb == w)
                {
                    format!(
                        "unknown command `{}`; did you mean `{}`?",
                        tok.text,
                        c.full_name()
                    )
                } else {
                    let all: Vec<&str> = NOUNS.iter().map(|n| n.name).collect();
                    format!(
                        "unknown command `{}`; the commands are {}",
                        tok.text,
                        all.join(", ")
                    )
                };
                return self.err(tok.span, msg);
            }
        };
        self.cmd_span = tok.span;
        let verbs: Vec<&'static CommandSpec> = commands_of(noun).collect();
        if verbs.len() == 1 && verbs[0].verb.is_empty() {
            self.cmd = Some(verbs[0]);
            return Ok(verbs[0]);
        }
        let names: Vec<&str> = verbs.iter().map(|c| c.verb).collect();
        self.skip_seps();
        let Some(vt) = self.peek() else {
            if self.completing {
                return Err(Stop::Complete(Expect::Verb(noun)));
            }
            return self.err(
                tok.span,
                format!("`{noun}` needs a verb: {}", names.join(", ")),
            );
        };
        if vt.kind != TokenKind::Word {
            return self.err(
                vt.span,
                format!(
                    "expected a verb for `{noun}` ({}), found {}",
                    names.join(", "),
                    describe_token(vt)
                ),
            );
        }
        self.pos += 1;
        let cands = verbs.iter().flat_map(|c| {
            let c = *c;
            std::iter::once((c.verb, c.verb, c))
                .chain(c.aliases.iter().map(move |a| (*a, c.verb, c)))
        });
        match resolve(&vt.text, cands) {
            Match::One(c) => {
                self.cmd = Some(c);
                self.cmd_span = vt.span;
                Ok(c)
            }
            Match::Ambiguous(c) => self.err(
                vt.span,
                format!(
                    "ambiguous verb `{}` for `{noun}`: could be {}",
                    vt.text,
                    quoted_list(&c)
                ),
            ),
            Match::None => {
                let msg = match suggest(&vt.text, names.iter().copied()) {
                    Some(s) => format!(
                        "unknown verb `{}` for `{noun}`; did you mean `{s}`?",
                        vt.text
                    ),
                    None => format!(
                        "unknown verb `{}` for `{noun}`; expected one of: {}",
                        vt.text,
                        names.join(", ")
                    ),
                };
                self.err(vt.span, msg)
            }
        }
    }

    /// "`model cycle`" for a command's only positional, "`history add` QUANTITY" otherwise.
    fn positional_name(&self, spec: &KeywordSpec) -> String {
        match self.cmd {
            Some(c) if c.positional.len() == 1 => format!("`{}`", c.full_name()),
            _ => format!("`{}` {}", self.cmd_name(), spec.meta_text()),
        }
    }

    pub(crate) fn pending_positional(&self) -> Option<&'static KeywordSpec> {
        self.cmd
            .and_then(|c| c.positional.get(self.next_positional))
    }

    /// The candidates of frame `fi`: its keywords, plus `range` at the command level.
    fn frame_cands(&self, fi: usize) -> Vec<&'static KeywordSpec> {
        let mut v: Vec<&'static KeywordSpec> = self.frames[fi].specs.iter().collect();
        if fi == 0 && self.cmd.map(|c| c.range).unwrap_or(false) {
            v.push(&RANGE_KEYWORD);
        }
        v
    }

    /// Finds `word` among the keywords of the open scopes: an exact name in any scope first,
    /// innermost first; then a unique prefix, innermost scope first.
    fn lookup_keyword(&self, word: &str) -> PResult<Option<(usize, &'static KeywordSpec)>> {
        let w = word.to_lowercase();
        for fi in (0..self.frames.len()).rev() {
            if let Some(k) = self.frame_cands(fi).into_iter().find(|k| k.name == w) {
                return Ok(Some((fi, k)));
            }
        }
        for fi in (0..self.frames.len()).rev() {
            let cands = self.frame_cands(fi);
            match resolve(&w, cands.iter().map(|k| (k.name, k.name, *k))) {
                Match::One(k) => return Ok(Some((fi, k))),
                Match::Ambiguous(c) => {
                    let tok = self.peek().map(|t| t.span).unwrap_or(self.cmd_span);
                    return self.err(
                        tok,
                        format!(
                            "ambiguous keyword `{word}` for `{}`: could be {}",
                            self.scope_name(fi),
                            quoted_list(&c)
                        ),
                    );
                }
                Match::None => {}
            }
        }
        Ok(None)
    }

    fn unknown_keyword(&self, tok: &Token) -> Stop {
        let w = tok.text.to_lowercase();
        let top = self.frames.len() - 1;
        let spec = self.cmd.expect("command");
        // A sub-keyword of a keyword whose scope is not open?
        fn find_owner(ks: &'static [KeywordSpec], w: &str) -> Option<(&'static str, &'static str)> {
            for k in ks {
                if let Some(s) = k
                    .sub
                    .iter()
                    .find(|s| s.name == w || (w.len() >= 2 && abbreviates(w, s.name)))
                {
                    return Some((s.name, k.name));
                }
                if let Some(r) = find_owner(k.sub, w) {
                    return Some(r);
                }
            }
            None
        }
        let mut all: Vec<&'static str> = Vec::new();
        for fi in (0..self.frames.len()).rev() {
            all.extend(self.frame_cands(fi).iter().map(|k| k.name));
        }
        // A mistyped word of a choice list that is still open (`condition destroy periodik`).
        let list_hint = self.open_list.and_then(|l| suggest(&w, l.iter().copied()));
        let msg = if let Some(s) = list_hint {
            format!(
                "unknown word `{}` in `{}`; did you mean `{s}`?",
                tok.text,
                self.scope_name(top)
            )
        } else if spec.keywords.is_empty() && !spec.range {
            format!(
                "unexpected word `{}`: `{}` takes no keywords",
                tok.text,
                spec.full_name()
            )
        } else if let Some(s) = suggest(&w, all.iter().copied()) {
            format!(
                "unknown keyword `{}` for `{}`; did you mean `{s}`?",
                tok.text,
                self.scope_name(top)
            )
        } else if let Some((sub, owner)) =
            find_owner(spec.keywords, &w).or_else(|| find_owner(spec.positional, &w))
        {
            format!("`{sub}` must follow `{owner}` in `{}`", spec.full_name())
        } else {
            format!(
                "unknown keyword `{}` for `{}`; expected one of: {}",
                tok.text,
                self.scope_name(top),
                all.join(", ")
            )
        };
        Stop::Error(self.script.error(tok.span, msg))
    }

    /// Closes the scopes above frame `fi`, checking each and attaching its arguments to its
    /// owner.
    fn pop_frames_to(&mut self, fi: usize) -> PResult<()> {
        while self.frames.len() > fi + 1 {
            let f = self.frames.pop().expect("frame");
            self.check_frame(&f, f.owner)?;
            let parent = self.frames.last_mut().expect("parent frame");
            if let Some(owner) = parent.args.last_mut() {
                owner.sub = f.args;
            }
        }
        Ok(())
    }

    fn take_keyword(&mut self, spec: &'static KeywordSpec, span: Span) -> PResult<()> {
        self.open_list = None;
        let top = self.frames.len() - 1;
        if self.frames[top].args.iter().any(|a| a.name == spec.name) {
            return self.err(span, format!("`{}` is given twice", spec.name));
        }
        let ctx = Ctx {
            spec,
            what: format!("`{}`", spec.name),
            at: span,
        };
        let (value, value_span) =
            if spec.kind == Kind::Flag || (spec.optional_value && !self.value_follows()) {
                (ArgValue::Flag, span)
            } else {
                self.read_value(&ctx)?
            };
        self.frames[top].args.push(Arg {
            name: spec.name,
            spec,
            value,
            sub: Vec::new(),
            span,
            value_span,
        });
        if !spec.sub.is_empty() {
            self.frames.push(Frame {
                specs: spec.sub,
                rules: spec.rules,
                args: Vec::new(),
                owner: Some((spec, span)),
            });
        }
        Ok(())
    }

    /// True when the next token (separators skipped) can start a value.
    fn value_follows(&self) -> bool {
        let mut i = self.pos;
        while self
            .toks
            .get(i)
            .map(|t| matches!(t.kind, TokenKind::Comma | TokenKind::Equals))
            .unwrap_or(false)
        {
            i += 1;
        }
        matches!(
            self.toks.get(i).map(|t| &t.kind),
            Some(
                TokenKind::Number { .. }
                    | TokenKind::Str(_)
                    | TokenKind::Var(_)
                    | TokenKind::Expr(_)
                    | TokenKind::LParen
            )
        )
    }

    fn take_positional(&mut self) -> PResult<()> {
        self.open_list = None;
        self.pop_frames_to(0)?;
        let spec = self.pending_positional().expect("pending positional");
        self.next_positional += 1;
        let at = self.peek().map(|t| t.span).unwrap_or(self.cmd_span);
        let ctx = Ctx {
            spec,
            what: self.positional_name(spec),
            at,
        };
        let (value, value_span) = self.read_value(&ctx)?;
        self.frames[0].args.push(Arg {
            name: spec.name,
            spec,
            value,
            sub: Vec::new(),
            span: value_span,
            value_span,
        });
        if !spec.sub.is_empty() {
            self.frames.push(Frame {
                specs: spec.sub,
                rules: spec.rules,
                args: Vec::new(),
                owner: Some((spec, value_span)),
            });
        }
        Ok(())
    }

    // -------------------------------------------------------------------------- checks

    fn check_frame(&self, f: &Frame, owner: Option<(&'static KeywordSpec, Span)>) -> PResult<()> {
        let (scope, at) = match owner {
            Some((k, s)) => (format!("`{}`", k.name), s),
            None => (format!("`{}`", self.cmd_name()), self.cmd_span),
        };
        let given = |n: &str| f.args.iter().find(|a| a.name == n);
        for a in &f.args {
            let k = a.spec;
            if k.optional_value {
                let subs: Vec<&str> = k.sub.iter().map(|s| s.name).collect();
                if a.value == ArgValue::Flag && a.sub.is_empty() {
                    return self.err(
                        a.span,
                        format!(
                            "`{}` needs a value ({}) or {}",
                            k.name,
                            expects(k),
                            quoted_list(&subs)
                        ),
                    );
                }
                if a.value != ArgValue::Flag {
                    if let Some(s) = a.sub.first() {
                        return self.err(
                            s.span,
                            format!(
                                "`{}` takes a value or {}, not both",
                                k.name,
                                quoted_list(&subs)
                            ),
                        );
                    }
                }
            }
        }
        for k in f.specs {
            if k.required && given(k.name).is_none() {
                // The same word after a positional value that takes it went to that value.
                let taken = f.args.iter().find_map(|a| {
                    a.sub
                        .iter()
                        .find(|s| s.name == k.name)
                        .map(|s| (a.spec.meta_text(), s.span))
                });
                if let Some((owner, span)) = taken {
                    return self.err(
                        span,
                        format!(
                            "{scope} needs `{}` ({}) before {owner}: this `{}` belongs to {owner}",
                            k.name,
                            expects(k),
                            k.name
                        ),
                    );
                }
                return self.err(at, format!("{scope} needs `{}` ({})", k.name, expects(k)));
            }
        }
        for r in f.rules {
            match *r {
                Constraint::ExactlyOne(names) | Constraint::AtMostOne(names) => {
                    let present: Vec<&Arg> =
                        f.args.iter().filter(|a| names.contains(&a.name)).collect();
                    if present.len() > 1 {
                        return self.err(
                            present[1].span,
                            format!(
                                "`{}` and `{}` cannot be given together: {scope} takes one of {}",
                                present[0].name,
                                present[1].name,
                                quoted_list(names)
                            ),
                        );
                    }
                    if present.is_empty() && matches!(r, Constraint::ExactlyOne(_)) {
                        return self
                            .err(at, format!("{scope} needs one of {}", quoted_list(names)));
                    }
                }
                Constraint::AtLeastOne(names) => {
                    if !f.args.iter().any(|a| names.contains(&a.name)) {
                        return self.err(
                            at,
                            format!("{scope} needs at least one of {}", quoted_list(names)),
                        );
                    }
                }
                Constraint::Requires(a, b) => {
                    if let (Some(x), None) = (given(a), given(b)) {
                        return self.err(x.span, format!("`{a}` needs `{b}` too"));
                    }
                }
                Constraint::Excludes(a, b) => {
                    if let (Some(x), Some(y)) = (given(a), given(b)) {
                        let (first, second) = if x.span.line < y.span.line
                            || (x.span.line == y.span.line && x.span.col < y.span.col)
                        {
                            (x, y)
                        } else {
                            (y, x)
                        };
                        return self.err(
                            second.span,
                            format!("`{}` cannot be combined with `{}`", second.name, first.name),
                        );
                    }
                }
            }
        }
        Ok(())
    }

    // -------------------------------------------------------------------------- range

    fn parse_range(&mut self, span: Span) -> PResult<()> {
        self.range_used = true;
        let names: Vec<&'static str> = RANGE_ELEMENTS.iter().map(|k| k.name).collect();
        loop {
            self.skip_seps();
            let Some(tok) = self.peek() else { break };
            if tok.kind != TokenKind::Word {
                return self.err(
                    tok.span,
                    format!(
                        "expected a range element ({}), found {}",
                        names.join(", "),
                        describe_token(tok)
                    ),
                );
            }
            let spec = match resolve(
                &tok.text,
                RANGE_ELEMENTS.iter().map(|k| (k.name, k.name, k)),
            ) {
                Match::One(k) => k,
                Match::Ambiguous(c) => {
                    return self.err(
                        tok.span,
                        format!(
                            "ambiguous range element `{}`: could be {}",
                            tok.text,
                            quoted_list(&c)
                        ),
                    )
                }
                Match::None => {
                    let mut msg = match suggest(&tok.text, names.iter().copied()) {
                        Some(s) => {
                            format!("unknown range element `{}`; did you mean `{s}`?", tok.text)
                        }
                        None => format!(
                            "unknown range element `{}`; expected one of: {}",
                            tok.text,
                            names.join(", ")
                        ),
                    };
                    let is_kw = self.cmd.map(|c| {
                        let w = tok.text.to_lowercase();
                        c.keywords.iter().any(|k| abbreviates(&w, k.name))
                    });
                    if is_kw == Some(true) {
                        msg.push_str(" (the range phrase must end the command)");
                    }
                    return self.err(tok.span, msg);
                }
            };
            self.pos += 1;
            let ctx = Ctx {
                spec,
                what: format!("`range {}`", spec.name),
                at: tok.span,
            };
            let (value, _) = self.read_value(&ctx)?;
            let filter = match (spec.name, value) {
                ("id", ArgValue::Ints(v)) => RangeFilter::Id {
                    lo: v[0],
                    hi: *v.get(1).unwrap_or(&v[0]),
                },
                ("group", ArgValue::Str(s)) => RangeFilter::Group(s),
                ("name", ArgValue::Str(s)) => RangeFilter::Name(s),
                (n, ArgValue::Reals(v)) if n.starts_with("position-") => {
                    let axis = match n {
                        "position-x" => 0,
                        "position-y" => 1,
                        _ => 2,
                    };
                    RangeFilter::Position {
                        axis,
                        lo: v[0],
                        hi: v[1],
                    }
                }
                _ => return self.err(tok.span, "internal: unexpected range value"),
            };
            self.range.push(RangeElement {
                filter,
                span: tok.span,
            });
        }
        if self.completing {
            return Err(Stop::Complete(Expect::RangeElement));
        }
        if self.range.is_empty() {
            return self.err(
                span,
                format!("`range` needs at least one element: {}", names.join(", ")),
            );
        }
        Ok(())
    }

    // -------------------------------------------------------------------------- values

    /// The end-of-tokens outcome while a value of `kind` is wanted.
    fn eof<T>(&self, c: &Ctx, kind: &Kind) -> PResult<T> {
        if self.completing {
            return Err(Stop::Complete(Expect::Choices(kind.choices())));
        }
        self.err(
            c.at,
            format!("missing value for {}: expected {}", c.what, expects(c.spec)),
        )
    }

    fn wrong<T>(&self, c: &Ctx, tok: &Token) -> PResult<T> {
        if is_non_finite_word(tok) {
            return self.bad_value(
                tok.span,
                format!(
                    "{} expects {}: `{}` is not a number (values must be finite)",
                    c.what,
                    expects(c.spec),
                    tok.text
                ),
            );
        }
        let e = self.err(
            tok.span,
            format!(
                "{} expects {}, found {}",
                c.what,
                expects(c.spec),
                describe_token(tok)
            ),
        );
        // A number of the wrong form (`1.5` for a count) is a bad value, as `-5` is.
        if matches!(tok.kind, TokenKind::Number { .. }) {
            return e.map_err(Stop::bad_value);
        }
        e
    }

    fn bad_value<T>(&self, span: Span, msg: impl Into<String>) -> PResult<T> {
        Err(Stop::BadValue(self.script.error(span, msg)))
    }

    fn wrong_subst<T>(&self, c: &Ctx, tok: &Token, sc: &Sc) -> PResult<T> {
        let got = match sc {
            Sc::Num(v, _) => format!("the number {v}"),
            Sc::Word(s) | Sc::Str(s) => format!("the string {s:?}"),
            Sc::Vec3(v) => format!("the vector ({}, {}, {})", v[0], v[1], v[2]),
            Sc::Bool(b) => format!("{b}"),
            Sc::Unknown => "a value".into(),
        };
        self.err(
            tok.span,
            format!(
                "{} expects {}, but `{}` gave {got}",
                c.what,
                expects(c.spec),
                tok.text
            ),
        )
    }

    /// Reads one scalar token (consuming it); substitutions are evaluated here.
    fn scalar(&mut self, tok: &Token) -> PResult<Sc> {
        self.pos += 1;
        let v = match &tok.kind {
            TokenKind::Number { value, int } => return Ok(Sc::Num(*value, *int)),
            TokenKind::Word => return Ok(Sc::Word(tok.text.clone())),
            TokenKind::Str(s) => return Ok(Sc::Str(s.clone())),
            TokenKind::Var(name) => match self.subst.as_mut() {
                None => return Ok(Sc::Unknown),
                Some(s) => s.var(name),
            },
            TokenKind::Expr(src) => match self.subst.as_mut() {
                None => return Ok(Sc::Unknown),
                Some(s) => s.expr(src),
            },
            _ => {
                self.pos -= 1;
                return self.err(
                    tok.span,
                    format!("expected a value, found {}", describe_token(tok)),
                );
            }
        };
        match v {
            Err(msg) => self.err(tok.span, format!("`{}`: {msg}", tok.text)),
            Ok(Value::Real(x)) => Ok(Sc::Num(x, None)),
            Ok(Value::Int(i)) => Ok(Sc::Num(i as f64, Some(i))),
            Ok(Value::Str(s)) => Ok(Sc::Str(s)),
            Ok(Value::Vec3(v)) => Ok(Sc::Vec3(v)),
            Ok(Value::Bool(b)) => Ok(Sc::Bool(b)),
        }
    }

    fn finite(&self, c: &Ctx, tok: &Token, v: f64) -> PResult<f64> {
        if v.is_finite() {
            Ok(v)
        } else {
            self.bad_value(
                tok.span,
                format!(
                    "{} expects a finite number, but `{}` gave {v}",
                    c.what, tok.text
                ),
            )
        }
    }

    fn read_value(&mut self, c: &Ctx) -> PResult<(ArgValue, Span)> {
        let start = self.pos;
        let kind = c.spec.kind;
        let v = self.read_kind(c, &kind)?;
        let first = self.toks[start..self.pos]
            .iter()
            .find(|t| !t.is_separator())
            .map(|t| t.span);
        let span = match first {
            Some(f) => {
                let last = self.toks[start..self.pos]
                    .iter()
                    .rev()
                    .find(|t| t.span.line == f.line)
                    .map(|t| t.span)
                    .unwrap_or(f);
                f.to(last)
            }
            None => c.at,
        };
        Ok((v, span))
    }

    fn read_kind(&mut self, c: &Ctx, kind: &Kind) -> PResult<ArgValue> {
        Ok(match kind {
            Kind::Flag => ArgValue::Flag,
            Kind::Real => ArgValue::Real(self.read_real(c, kind)?),
            Kind::Int => ArgValue::Int(self.read_int(c, kind)?),
            Kind::Vec3 => ArgValue::Vec3(self.read_vec3(c)?),
            Kind::Str => ArgValue::Str(self.read_str(c, kind)?),
            Kind::Word(choices) => ArgValue::Word(self.read_choice(c, kind, choices)?),
            Kind::Reals { min, max } => {
                let mut v = Vec::new();
                while v.len() < *max {
                    self.skip_seps();
                    match self.peek() {
                        Some(t) if is_numeric_start(t) => v.push(self.read_real(c, kind)?),
                        _ => break,
                    }
                }
                self.check_count(c, kind, v.len(), *min)?;
                ArgValue::Reals(v)
            }
            Kind::Ints { min, max } => {
                let mut v = Vec::new();
                while v.len() < *max {
                    self.skip_seps();
                    match self.peek() {
                        Some(t) if is_numeric_start(t) => v.push(self.read_int(c, kind)?),
                        _ => break,
                    }
                }
                self.check_count(c, kind, v.len(), *min)?;
                ArgValue::Ints(v)
            }
            Kind::Words { choices, min, max } => {
                let mut v = Vec::new();
                while v.len() < *max {
                    self.skip_seps();
                    let Some(t) = self.peek() else {
                        if v.len() >= *min {
                            self.open_list = Some(choices);
                        }
                        break;
                    };
                    let ok = match t.kind {
                        TokenKind::Word | TokenKind::Str(_) => {
                            let text = match &t.kind {
                                TokenKind::Str(s) => s.as_str(),
                                _ => t.text.as_str(),
                            };
                            !matches!(
                                resolve(text, choices.iter().map(|w| (*w, *w, *w))),
                                Match::None
                            )
                        }
                        TokenKind::Var(_) | TokenKind::Expr(_) => true,
                        _ => false,
                    };
                    if !ok {
                        self.open_list = Some(choices);
                        break;
                    }
                    v.push(self.read_choice(c, kind, choices)?);
                }
                self.check_count(c, kind, v.len(), *min)?;
                ArgValue::Words(v)
            }
            Kind::Strs { min, max } => {
                let mut v = Vec::new();
                while v.len() < *max {
                    self.skip_seps();
                    let Some(t) = self.peek() else { break };
                    match t.kind {
                        TokenKind::Word => {
                            let w = t.text.to_lowercase();
                            let is_kw = (0..self.frames.len()).any(|fi| {
                                self.frame_cands(fi).iter().any(|k| abbreviates(&w, k.name))
                            });
                            if is_kw {
                                break;
                            }
                        }
                        TokenKind::Number { .. }
                        | TokenKind::Str(_)
                        | TokenKind::Var(_)
                        | TokenKind::Expr(_) => {}
                        _ => break,
                    }
                    v.push(self.read_str(c, kind)?);
                }
                self.check_count(c, kind, v.len(), *min)?;
                ArgValue::Strs(v)
            }
            Kind::RealOrWord(choices) => {
                self.skip_seps();
                match self.peek() {
                    None => return self.eof(c, kind),
                    Some(t) if matches!(t.kind, TokenKind::Word | TokenKind::Str(_)) => {
                        ArgValue::Word(self.read_choice(c, kind, choices)?)
                    }
                    Some(t) if matches!(t.kind, TokenKind::Var(_) | TokenKind::Expr(_)) => {
                        let t = t.clone();
                        match self.scalar(&t)? {
                            Sc::Num(v, _) => ArgValue::Real(self.finite(c, &t, v)?),
                            Sc::Str(s) | Sc::Word(s) => {
                                ArgValue::Word(self.choice_of(c, &t, &s, choices)?)
                            }
                            Sc::Unknown => ArgValue::Real(0.0),
                            other => return self.wrong_subst(c, &t, &other),
                        }
                    }
                    Some(_) => ArgValue::Real(self.read_real(c, kind)?),
                }
            }
            Kind::Seq(kinds) => {
                let mut v = Vec::new();
                for k in kinds.iter() {
                    v.push(self.read_kind(c, k)?);
                }
                ArgValue::List(v)
            }
        })
    }

    fn check_count(&self, c: &Ctx, kind: &Kind, got: usize, min: usize) -> PResult<()> {
        if got >= min {
            return Ok(());
        }
        match self.peek() {
            None => {
                if got == 0 || self.completing {
                    return self.eof(c, kind);
                }
                self.err(
                    c.at,
                    format!("{} expects {}, found only {got}", c.what, expects(c.spec)),
                )
            }
            Some(t) => {
                if got == 0 {
                    return self.wrong(c, t);
                }
                self.err(
                    t.span,
                    format!(
                        "{} expects {}, found only {got} before {}",
                        c.what,
                        expects(c.spec),
                        describe_token(t)
                    ),
                )
            }
        }
    }

    fn read_real(&mut self, c: &Ctx, kind: &Kind) -> PResult<f64> {
        self.skip_seps();
        let Some(t) = self.peek() else {
            return self.eof(c, kind);
        };
        match t.kind {
            TokenKind::Number { value, .. } => {
                self.pos += 1;
                Ok(value)
            }
            TokenKind::Var(_) | TokenKind::Expr(_) => match self.scalar(t)? {
                Sc::Num(v, _) => self.finite(c, t, v),
                Sc::Unknown => Ok(0.0),
                other => self.wrong_subst(c, t, &other),
            },
            _ => self.wrong(c, t),
        }
    }

    fn read_int(&mut self, c: &Ctx, kind: &Kind) -> PResult<i64> {
        self.skip_seps();
        let Some(t) = self.peek() else {
            return self.eof(c, kind);
        };
        let as_int = |v: f64, int: Option<i64>| -> Option<i64> {
            int.or_else(|| {
                (v.fract() == 0.0 && v.abs() <= 9.007_199_254_740_992e15).then_some(v as i64)
            })
        };
        match t.kind {
            TokenKind::Number { value, int } => match as_int(value, int) {
                Some(i) => {
                    self.pos += 1;
                    Ok(i)
                }
                None => self.wrong(c, t),
            },
            TokenKind::Var(_) | TokenKind::Expr(_) => match self.scalar(t)? {
                Sc::Num(v, int) => match as_int(v, int) {
                    Some(i) => Ok(i),
                    None => self.wrong_subst(c, t, &Sc::Num(v, int)),
                },
                Sc::Unknown => Ok(0),
                other => self.wrong_subst(c, t, &other),
            },
            _ => self.wrong(c, t),
        }
    }

    fn read_vec3(&mut self, c: &Ctx) -> PResult<[f64; 3]> {
        let kind = Kind::Vec3;
        self.skip_soft_seps();
        let Some(t) = self.peek() else {
            return self.eof(c, &kind);
        };
        let arity = |p: &Self, span: Span, n: usize| -> PResult<[f64; 3]> {
            p.err(
                span,
                format!(
                    "{} expects {}, found {n} component{}",
                    c.what,
                    expects(c.spec),
                    if n == 1 { "" } else { "s" }
                ),
            )
        };
        match t.kind {
            TokenKind::LParen => {
                let open = t.span;
                self.pos += 1;
                let mut vals: Vec<f64> = Vec::new();
                let mut whole: Option<[f64; 3]> = None;
                loop {
                    self.skip_soft_seps();
                    let Some(t) = self.peek() else {
                        if self.completing {
                            return Err(Stop::Complete(Expect::Choices(&[])));
                        }
                        return self.err(open, format!("unclosed `(` in the vector of {}", c.what));
                    };
                    match t.kind {
                        TokenKind::RParen => {
                            let close = t.span;
                            self.pos += 1;
                            if let Some(v) = whole {
                                if vals.is_empty() {
                                    return Ok(v);
                                }
                            }
                            let n = vals.len() + if whole.is_some() { 3 } else { 0 };
                            if n != 3 {
                                return arity(self, open.to(close), n);
                            }
                            return Ok([vals[0], vals[1], vals[2]]);
                        }
                        TokenKind::Number { value, .. } => {
                            self.pos += 1;
                            vals.push(value);
                        }
                        TokenKind::Var(_) | TokenKind::Expr(_) => match self.scalar(t)? {
                            Sc::Num(v, _) => vals.push(self.finite(c, t, v)?),
                            Sc::Vec3(v) if whole.is_none() && vals.is_empty() => whole = Some(v),
                            Sc::Unknown => vals.push(0.0),
                            other => return self.wrong_subst(c, t, &other),
                        },
                        _ => return self.wrong(c, t),
                    }
                    if vals.len() + if whole.is_some() { 3 } else { 0 } > 3 {
                        return arity(
                            self,
                            open.to(t.span),
                            vals.len() + if whole.is_some() { 3 } else { 0 },
                        );
                    }
                }
            }
            TokenKind::Number { .. } | TokenKind::Var(_) | TokenKind::Expr(_) => {
                let first_tok = t;
                let first = match t.kind {
                    TokenKind::Number { value, .. } => {
                        self.pos += 1;
                        value
                    }
                    _ => match self.scalar(t)? {
                        Sc::Vec3(v) => return Ok(v),
                        Sc::Num(v, _) => self.finite(c, t, v)?,
                        Sc::Unknown => {
                            // In check mode a substitution may be a whole vector: take two more
                            // numbers only if they follow.
                            self.skip_soft_seps();
                            if !self.peek().map(is_numeric_start).unwrap_or(false) {
                                return Ok([0.0; 3]);
                            }
                            0.0
                        }
                        other => return self.wrong_subst(c, t, &other),
                    },
                };
                let mut vals = vec![first];
                while vals.len() < 3 {
                    self.skip_soft_seps();
                    match self.peek() {
                        Some(t) if is_numeric_start(t) => vals.push(self.read_real(c, &kind)?),
                        None if self.completing => {
                            return Err(Stop::Complete(Expect::Choices(&[])))
                        }
                        Some(t) if is_non_finite_word(t) => return self.wrong(c, t),
                        _ => {
                            let last = self.toks[self.pos - 1].span;
                            return arity(self, first_tok.span.to(last), vals.len());
                        }
                    }
                }
                Ok([vals[0], vals[1], vals[2]])
            }
            _ => self.wrong(c, t),
        }
    }

    fn read_str(&mut self, c: &Ctx, kind: &Kind) -> PResult<String> {
        self.skip_seps();
        let Some(t) = self.peek() else {
            return self.eof(c, kind);
        };
        if t.kind == TokenKind::Word && *kind == Kind::Str {
            // A bare keyword where a name is expected is almost surely a forgotten value.
            let w = t.text.to_lowercase();
            let clash =
                (0..self.frames.len()).any(|fi| self.frame_cands(fi).iter().any(|k| k.name == w));
            if clash && c.what.starts_with('`') && !c.what.contains(' ') {
                return self.err(
                    t.span,
                    format!(
                        "missing value for {}: expected {}, found the keyword `{w}` (quote it to use it as a name)",
                        c.what,
                        expects(c.spec)
                    ),
                );
            }
        }
        let mut s = self.str_piece(c, t)?;
        // Glued pieces form one string: frame[i].png
        while let Some(n) = self.peek() {
            let piece = matches!(
                n.kind,
                TokenKind::Word
                    | TokenKind::Number { .. }
                    | TokenKind::Str(_)
                    | TokenKind::Var(_)
                    | TokenKind::Expr(_)
            );
            if !(n.glued && piece) {
                break;
            }
            s.push_str(&self.str_piece(c, n)?);
        }
        Ok(s)
    }

    fn str_piece(&mut self, c: &Ctx, t: &Token) -> PResult<String> {
        match t.kind {
            TokenKind::Word | TokenKind::Number { .. } => {
                self.pos += 1;
                Ok(t.text.clone())
            }
            TokenKind::Str(ref s) => {
                self.pos += 1;
                Ok(s.clone())
            }
            TokenKind::Var(_) | TokenKind::Expr(_) => match self.scalar(t)? {
                Sc::Str(s) | Sc::Word(s) => Ok(s),
                Sc::Num(_, Some(i)) => Ok(i.to_string()),
                Sc::Num(v, None) => Ok(format!("{v}")),
                Sc::Bool(b) => Ok(b.to_string()),
                Sc::Unknown => Ok(String::new()),
                other => self.wrong_subst(c, t, &other),
            },
            _ => self.wrong(c, t),
        }
    }

    fn read_choice(
        &mut self,
        c: &Ctx,
        kind: &Kind,
        choices: &'static [&'static str],
    ) -> PResult<&'static str> {
        self.skip_seps();
        let Some(t) = self.peek() else {
            return self.eof(c, kind);
        };
        let text = match &t.kind {
            TokenKind::Word => t.text.clone(),
            TokenKind::Str(s) => s.clone(),
            TokenKind::Var(_) | TokenKind::Expr(_) => match self.scalar(t)? {
                Sc::Str(s) | Sc::Word(s) => {
                    return self.choice_of(c, t, &s, choices);
                }
                Sc::Unknown => return Ok(choices.first().copied().unwrap_or("")),
                other => return self.wrong_subst(c, t, &other),
            },
            _ => return self.wrong(c, t),
        };
        let r = self.choice_of(c, t, &text, choices)?;
        self.pos += 1;
        Ok(r)
    }

    fn choice_of(
        &self,
        c: &Ctx,
        t: &Token,
        text: &str,
        choices: &'static [&'static str],
    ) -> PResult<&'static str> {
        match resolve(text, choices.iter().map(|w| (*w, *w, *w))) {
            Match::One(w) => Ok(w),
            Match::Ambiguous(cands) => self.err(
                t.span,
                format!(
                    "ambiguous value `{text}` for {}: could be {}",
                    c.what,
                    quoted_list(&cands)
                ),
            ),
            Match::None => {
                let hint = match suggest(text, choices.iter().copied()) {
                    Some(s) => format!("; did you mean `{s}`?"),
                    None => String::new(),
                };
                self.err(
                    t.span,
                    format!(
                        "{} expects one of {}, found `{text}`{hint}",
                        c.what,
                        crate::lang::registry::choice_list(choices)
                    ),
                )
            }
        }
    }
}

fn is_numeric_start(t: &Token) -> bool {
    matches!(
        t.kind,
        TokenKind::Number { .. } | TokenKind::Var(_) | TokenKind::Expr(_)
    )
}

/// "a real in m", "a vector (x,y,z) in m/s", "an integer".
pub(crate) fn expects(k: &KeywordSpec) -> String {
    let d = k.kind.describe();
    let unit_matters = !matches!(
        k.kind,
        Kind::Flag | Kind::Str | Kind::Word(_) | Kind::Strs { .. } | Kind::Words { .. }
    );
    let meta = match k.kind {
        Kind::Reals { min, .. } if min > 1 && !k.meta.is_empty() => format!(" ({})", k.meta),
        _ => String::new(),
    };
    if unit_matters && !k.unit.is_empty() && k.unit != "-" {
        format!("{d}{meta} in {}", k.unit)
    } else {
        format!("{d}{meta}")
    }
}

/// True for a word that spells a non-finite number (`nan`, `inf`, `-infinity`): the lexer
/// reads only finite literals as numbers.
fn is_non_finite_word(t: &Token) -> bool {
    let w = t.text.trim_start_matches(['+', '-']).to_ascii_lowercase();
    t.kind == TokenKind::Word && matches!(w.as_str(), "nan" | "inf" | "infinity")
}

fn describe_token(t: &Token) -> String {
    match &t.kind {
        TokenKind::Word => format!("word `{}`", t.text),
        TokenKind::Number { .. } => format!("number `{}`", t.text),
        TokenKind::Str(_) => format!("string {}", t.text),
        TokenKind::Var(_) | TokenKind::Expr(_) => format!("`{}`", t.text),
        _ => format!("`{}`", t.text),
    }
}

/// Completion support: the candidate words after `tokens` (one command's tokens, the last
/// partial word excluded), before filtering by the partial word.
pub(crate) fn completion_candidates(script: &Script, tokens: &[Token]) -> Vec<&'static str> {
    let mut p = Parser::new(script, tokens, None, true);
    let expect = match p.run() {
        Err(Stop::Complete(e)) => e,
        _ => return Vec::new(),
    };
    let mut out: Vec<&'static str> = Vec::new();
    match expect {
        Expect::Noun => out.extend(NOUNS.iter().map(|n| n.name)),
        Expect::Verb(noun) => out.extend(commands_of(noun).map(|c| c.verb)),
        Expect::Choices(c) => out.extend(c.iter().copied()),
        Expect::RangeElement => out.extend(RANGE_ELEMENTS.iter().map(|k| k.name)),
        Expect::Keyword => {
            let spec = p.cmd.expect("command");
            if spec.noun == "help" {
                // Topics: a noun (or `range`, `syntax`), then a verb of that noun.
                let given: Vec<String> = p.frames[0]
                    .args
                    .first()
                    .and_then(|a| match &a.value {
                        ArgValue::Strs(v) => Some(v.clone()),
                        _ => None,
                    })
                    .unwrap_or_default();
                match given.len() {
                    0 => {
                        out.extend(NOUNS.iter().map(|n| n.name));
                        out.extend(["range", "syntax"]);
                    }
                    1 => {
                        if let Match::One(n) =
                            resolve(&given[0], NOUNS.iter().map(|n| (n.name, n.name, n.name)))
                        {
                            out.extend(commands_of(n).map(|c| c.verb).filter(|v| !v.is_empty()));
                        }
                    }
                    _ => {}
                }
                return out;
            }
            if let Some(l) = p.open_list {
                out.extend(l.iter().copied());
            }
            if let Some(k) = p.pending_positional() {
                out.extend(k.kind.choices().iter().copied());
            }
            for fi in (0..p.frames.len()).rev() {
                let f = &p.frames[fi];
                let given = |n: &str| f.args.iter().any(|a| a.name == n);
                for k in p.frame_cands(fi) {
                    let used = given(k.name) || (std::ptr::eq(k, &RANGE_KEYWORD) && p.range_used);
                    // Leave out what a rule forbids next to what is already given.
                    let excluded = f.rules.iter().any(|r| match *r {
                        Constraint::ExactlyOne(n) | Constraint::AtMostOne(n) => {
                            n.contains(&k.name) && n.iter().any(|m| given(m))
                        }
                        Constraint::Excludes(a, b) => {
                            (a == k.name && given(b)) || (b == k.name && given(a))
                        }
                        _ => false,
                    });
                    if !used && !excluded {
                        out.push(k.name);
                    }
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse1(src: &str) -> Result<Command, LangError> {
        let s = lex("t.dem", src)?;
        let Item::Command(t) = &s.items[0] else {
            panic!("not a command")
        };
        parse_command(&s, t, &mut NoSubstitute)
    }

    fn err(src: &str) -> String {
        parse1(src).unwrap_err().header()
    }

    #[test]
    fn abbreviation_rules() {
        assert!(abbreviates("vel-x", "velocity-x"));
        assert!(abbreviates("v-x", "velocity-x"));
        assert!(!abbreviates("v-", "velocity-x"));
        assert!(!abbreviates("-x", "velocity-x"));
        assert!(abbreviates("velocity-", "velocity-x"));
        assert!(!abbreviates("vx", "velocity-x"));
    }

    #[test]
    fn distances() {
        assert_eq!(edit_distance("radus", "radius"), 1);
        assert_eq!(edit_distance("raduis", "radius"), 1);
        assert_eq!(edit_distance("", "abc"), 3);
        assert_eq!(suggest("radus", ["radius", "range"]), Some("radius"));
        assert_eq!(suggest("genr", ["generate", "create"]), Some("generate"));
        assert_eq!(suggest("zzzzzz", ["radius", "range"]), None);
    }

    #[test]
    fn basic() {
        let c = parse1("ball gen num 100 rad 1e-3 2e-3 box 0 1 0 1 0 1").unwrap();
        assert_eq!((c.noun, c.verb), ("ball", "generate"));
        assert_eq!(c.int("number"), Some(100));
        assert_eq!(c.reals("radius"), Some(vec![1e-3, 2e-3]));
        assert_eq!(c.span, Span::new(1, 1, 46));
    }

    #[test]
    fn errors() {
        assert_eq!(err("model s 1"), "t.dem:1:7: error: ambiguous verb `s` for `model`: could be `save`, `seed`, `solve`, `step`");
        assert_eq!(
            err("model new 3"),
            "t.dem:1:11: error: unexpected number `3`: `model new` takes nothing more"
        );
        assert_eq!(
            err("model cycle"),
            "t.dem:1:7: error: `model cycle` needs N (an integer)"
        );
        assert_eq!(
            err("cycle 10"),
            "t.dem:1:1: error: unknown command `cycle`; did you mean `model cycle`?"
        );
        assert_eq!(
            err("ball attribute radius"),
            "t.dem:1:16: error: `radius` needs a value (a real in m) or `multiply`"
        );
        assert_eq!(
            err("ball attribute radius 1 multiply 2"),
            "t.dem:1:25: error: `radius` takes a value or `multiply`, not both"
        );
        assert_eq!(err("wall create name position (0,0,0) normal (0,0,1)"), "t.dem:1:18: error: missing value for `name`: expected a string, found the keyword `position` (quote it to use it as a name)");
    }
}
