//! The lexer: source text to [`Item`]s (one per command, continuation lines merged, or one per
//! `define ... end` block of Rhai), each token carrying its position.
//!
//! Rules:
//! - Words are runs of characters other than white space and `( ) , = ; ' " [ ] @ &`. A word
//!   that reads as a number (`12`, `-2.5`, `.5`, `1e-3`, `+4.`) is a [`TokenKind::Number`].
//! - `( ) , =` are separators and come out as their own tokens (the parser skips them except
//!   where a vector `(x,y,z)` is expected).
//! - `'text'` and `"text"` are strings (no escapes; they end on their line).
//! - `@name` is a variable substitution, `[ ... ]` an expression substitution whose raw text is
//!   kept (brackets nest; quotes inside are Rhai's: `"…"` with `\` escapes, `'c'`, `` `…` ``).
//! - `;` starts a comment to the end of the line (not inside strings or `[ ]`), and so does
//!   `//` where a token could start (after white space or a separator), as in Rhai: a prompt
//!   mixes the two languages. `//` inside a word (`out//a.csv`) or a string stays text.
//! - `&` as the last thing on a line (a comment may follow) continues the command on the next
//!   line; blank and comment-only lines in between are skipped.
//! - A line holding only `define` (a comment may follow) opens a block of Rhai that ends at a
//!   line holding only `end` (both case-insensitive). The lines between are kept verbatim as one
//!   [`Item::Define`]; they are never lexed as commands.

use super::error::{LangError, Span};

/// What a token is. The exact source text of every token is in [`Token::text`].
#[derive(Debug, Clone, PartialEq)]
pub enum TokenKind {
    /// A bare word (command, keyword, name, file name); its text is [`Token::text`].
    Word,
    /// A number literal. `int` is set when the literal has neither `.` nor an exponent and fits
    /// an `i64`.
    Number {
        /// The value.
        value: f64,
        /// The value as an integer, for literals written as integers.
        int: Option<i64>,
    },
    /// A quoted string: its content, without the quotes.
    Str(String),
    /// `@name`: the variable name, without `@`.
    Var(String),
    /// `[ ... ]`: the raw Rhai source between the outer brackets.
    Expr(String),
    /// `(`
    LParen,
    /// `)`
    RParen,
    /// `,`
    Comma,
    /// `=`
    Equals,
}

/// One token with its position.
#[derive(Debug, Clone, PartialEq)]
pub struct Token {
    /// What it is.
    pub kind: TokenKind,
    /// The exact source text (with quotes, `@`, brackets).
    pub text: String,
    /// Where it is.
    pub span: Span,
    /// True when the token follows the previous one on its line with no space between
    /// (`frame[i].png` is three glued tokens; the parser joins glued pieces of a string value).
    pub glued: bool,
}

impl Token {
    /// True for `( ) , =`.
    pub fn is_separator(&self) -> bool {
        matches!(
            self.kind,
            TokenKind::LParen | TokenKind::RParen | TokenKind::Comma | TokenKind::Equals
        )
    }
}

/// A `define ... end` block of Rhai source.
#[derive(Debug, Clone, PartialEq)]
pub struct DefineBlock {
    /// The lines between `define` and `end`, verbatim, each followed by `\n`.
    pub source: String,
    /// The file line of the first line of `source` (the line after `define`). A Rhai position
    /// (l, c) in `source` is file position (first_line + l - 1, c).
    pub first_line: usize,
    /// The `define` word.
    pub span: Span,
    /// The line of the closing `end`.
    pub end_line: usize,
}

/// One unit of a script: a command (its tokens, continuation lines merged) or a Rhai block.
#[derive(Debug, Clone, PartialEq)]
pub enum Item {
    /// The tokens of one command, never empty.
    Command(Vec<Token>),
    /// A `define ... end` block.
    Define(DefineBlock),
}

/// A lexed source text: its items, plus its name and lines for positioned errors.
#[derive(Debug, Clone, PartialEq)]
pub struct Script {
    /// The file name given to [`lex`].
    pub file: String,
    /// The source lines (without line ends), for error display.
    pub lines: Vec<String>,
    /// The commands and blocks, in source order.
    pub items: Vec<Item>,
}

impl Script {
    /// The text of 1-based line `line` ("" if out of range).
    pub fn line_text(&self, line: usize) -> &str {
        line.checked_sub(1)
            .and_then(|i| self.lines.get(i))
            .map(|s| s.as_str())
            .unwrap_or("")
    }

    /// An error at `span` in this script, with the source line for the caret display.
    pub fn error(&self, span: Span, message: impl Into<String>) -> LangError {
        LangError::new(&self.file, span, self.line_text(span.line), message)
    }
}

/// Lexes `text` (named `file` in errors) into items.
///
/// Errors: an unterminated string or `[ ]`, an unmatched `]`, `@` without a name, `&` in the
/// middle of a line, a number out of range, `define` with something after it on its line, a
/// `define` block without its `end`, an `end` without `define`.
pub fn lex(file: &str, text: &str) -> Result<Script, LangError> {
    lex_inner(file, text).map_err(|e| e.error)
}

/// True when `text` is an unfinished input that more lines could complete: an open `define`
/// block, or a last line ending with the continuation `&`. A REPL reads more lines while this
/// holds.
pub fn needs_more_input(text: &str) -> bool {
    match lex_inner("<input>", text) {
        Err(e) => e.incomplete,
        Ok(_) => {
            // A trailing `&` on the last line lexes fine (the command just ends), but the user
            // meant to continue.
            let last = text.lines().last().unwrap_or("");
            let mut lx = LineLexer::new(last, 1);
            matches!(lx.run(), Ok(true))
        }
    }
}

pub(crate) struct LexError {
    pub(crate) error: LangError,
    pub(crate) incomplete: bool,
}

pub(crate) fn lex_inner(file: &str, text: &str) -> Result<Script, LexError> {
    let lines: Vec<String> = text
        .split('\n')
        .map(|l| l.strip_suffix('\r').unwrap_or(l).to_string())
        .collect();
    let mut script = Script {
        file: file.to_string(),
        lines,
        items: Vec::new(),
    };
    let err = |script: &Script, span: Span, msg: String, incomplete: bool| LexError {
        error: script.error(span, msg),
        incomplete,
    };
    let mut current: Vec<Token> = Vec::new();
    let mut continuing = false;
    let mut i = 0;
    while i < script.lines.len() {
        let line_no = i + 1;
        let line = script.lines[i].clone();
        if !continuing {
            match block_marker(&line) {
                Some(Marker::Define { col, trailing }) => {
                    if let Some(tcol) = trailing {
                        return Err(err(
                            &script,
                            Span::new(line_no, tcol, 1),
                            "`define` stands alone on its line: the Rhai code goes on the \
                             following lines, up to a line `end`"
                                .into(),
                            false,
                        ));
                    }
                    let span = Span::new(line_no, col, 6);
                    let mut j = i + 1;
                    let mut source = String::new();
                    while j < script.lines.len() && !is_end_line(&script.lines[j]) {
                        source.push_str(&script.lines[j]);
                        source.push('\n');
                        j += 1;
                    }
                    if j == script.lines.len() {
                        return Err(err(
                            &script,
                            span,
                            "this `define` block has no closing line `end`".into(),
                            true,
                        ));
                    }
                    script.items.push(Item::Define(DefineBlock {
                        source,
                        first_line: line_no + 1,
                        span,
                        end_line: j + 1,
                    }));
                    i = j + 1;
                    continue;
                }
                Some(Marker::End { col }) => {
                    return Err(err(
                        &script,
                        Span::new(line_no, col, 3),
                        "`end` without a `define` block to close".into(),
                        false,
                    ));
                }
                None => {}
            }
        }
        let mut lx = LineLexer::new(&line, line_no);
        let cont = lx
            .run()
            .map_err(|(span, msg)| err(&script, span, msg, false))?;
        // A blank or comment-only line does not end a continued command.
        let blank = lx.tokens.is_empty() && !cont;
        current.append(&mut lx.tokens);
        continuing = cont || (continuing && blank);
        if !continuing && !current.is_empty() {
            script
                .items
                .push(Item::Command(std::mem::take(&mut current)));
        }
        i += 1;
    }
    if !current.is_empty() {
        script.items.push(Item::Command(current));
    }
    Ok(script)
}

enum Marker {
    /// `define` at column `col`; `trailing` is the column of anything after it.
    Define { col: usize, trailing: Option<usize> },
    /// `end` at column `col`.
    End { col: usize },
}

/// Recognises a line starting with the word `define` or holding only `end`.
fn block_marker(line: &str) -> Option<Marker> {
    let chars: Vec<char> = line.chars().collect();
    let start = chars.iter().position(|c| !c.is_whitespace())?;
    let mut end = start;
    while end < chars.len() && is_word_char(chars[end]) {
        end += 1;
    }
    let word: String = chars[start..end].iter().collect::<String>().to_lowercase();
    let rest = chars[end..]
        .iter()
        .position(|c| !c.is_whitespace())
        .map(|k| end + k);
    let rest_is_comment = rest.map(|k| comment_at(&chars, k)).unwrap_or(true);
    match word.as_str() {
        "define" => Some(Marker::Define {
            col: start + 1,
            trailing: if rest_is_comment {
                None
            } else {
                rest.map(|k| k + 1)
            },
        }),
        "end" if rest_is_comment => Some(Marker::End { col: start + 1 }),
        _ => None,
    }
}

fn is_end_line(line: &str) -> bool {
    matches!(block_marker(line), Some(Marker::End { .. }))
}

/// True when a comment (`;` or `//`) starts at `chars[k]`, a position where a token could start.
fn comment_at(chars: &[char], k: usize) -> bool {
    chars[k] == ';' || (chars[k] == '/' && chars.get(k + 1) == Some(&'/'))
}

/// True for characters that may appear in a word.
pub(crate) fn is_word_char(c: char) -> bool {
    !c.is_whitespace()
        && !matches!(
            c,
            '(' | ')' | ',' | '=' | ';' | '\'' | '"' | '[' | ']' | '@' | '&'
        )
}

/// Reads `s` as a number literal: optional sign, digits with an optional `.` (at least one
/// digit in all), optional exponent. Returns the value and, for integer literals, the integer.
pub(crate) fn parse_number(s: &str) -> Option<(f64, Option<i64>)> {
    let b = s.as_bytes();
    let n = b.len();
    let mut i = 0;
    if i < n && (b[i] == b'+' || b[i] == b'-') {
        i += 1;
    }
    let d0 = i;
    while i < n && b[i].is_ascii_digit() {
        i += 1;
    }
    let mut digits = i - d0;
    let mut is_int = true;
    if i < n && b[i] == b'.' {
        is_int = false;
        i += 1;
        let f0 = i;
        while i < n && b[i].is_ascii_digit() {
            i += 1;
        }
        digits += i - f0;
    }
    if digits == 0 {
        return None;
    }
    if i < n && (b[i] == b'e' || b[i] == b'E') {
        is_int = false;
        i += 1;
        if i < n && (b[i] == b'+' || b[i] == b'-') {
            i += 1;
        }
        let e0 = i;
        while i < n && b[i].is_ascii_digit() {
            i += 1;
        }
        if i == e0 {
            return None;
        }
    }
    if i != n {
        return None;
    }
    let v: f64 = s.parse().ok()?;
    let int = if is_int { s.parse::<i64>().ok() } else { None };
    Some((v, int))
}

struct LineLexer {
    chars: Vec<char>,
    line: usize,
    pos: usize,
    last_end: Option<usize>,
    tokens: Vec<Token>,
}

type LineResult<T> = Result<T, (Span, String)>;

impl LineLexer {
    fn new(line: &str, line_no: usize) -> LineLexer {
        LineLexer {
            chars: line.chars().collect(),
            line: line_no,
            pos: 0,
            last_end: None,
            tokens: Vec::new(),
        }
    }

    fn span(&self, start: usize, end: usize) -> Span {
        Span::new(self.line, start + 1, end - start)
    }

    fn text(&self, start: usize, end: usize) -> String {
        self.chars[start..end].iter().collect()
    }

    fn push(&mut self, kind: TokenKind, start: usize, end: usize) {
        let glued = self.last_end == Some(start);
        self.tokens.push(Token {
            kind,
            text: self.text(start, end),
            span: self.span(start, end),
            glued,
        });
        self.last_end = Some(end);
    }

    /// Lexes the line; returns whether it ends with the continuation `&`.
    fn run(&mut self) -> LineResult<bool> {
        while self.pos < self.chars.len() {
            let c = self.chars[self.pos];
            let start = self.pos;
            match c {
                c if c.is_whitespace() => self.pos += 1,
                _ if comment_at(&self.chars, start) => return Ok(false),
                '&' => {
                    let rest = self.chars[start + 1..]
                        .iter()
                        .position(|c| !c.is_whitespace());
                    match rest {
                        None => return Ok(true),
                        Some(k) if comment_at(&self.chars, start + 1 + k) => return Ok(true),
                        Some(_) => {
                            return Err((
                                self.span(start, start + 1),
                                "`&` continues a command only at the end of a line".into(),
                            ))
                        }
                    }
                }
                '(' | ')' | ',' | '=' => {
                    let kind = match c {
                        '(' => TokenKind::LParen,
                        ')' => TokenKind::RParen,
                        ',' => TokenKind::Comma,
                        _ => TokenKind::Equals,
                    };
                    self.pos += 1;
                    self.push(kind, start, self.pos);
                }
                '\'' | '"' => {
                    let close = self.chars[start + 1..].iter().position(|&d| d == c);
                    match close {
                        None => {
                            return Err((self.span(start, start + 1), "unterminated string".into()))
                        }
                        Some(k) => {
                            let content = self.text(start + 1, start + 1 + k);
                            self.pos = start + k + 2;
                            self.push(TokenKind::Str(content), start, self.pos);
                        }
                    }
                }
                '@' => {
                    let mut end = start + 1;
                    while end < self.chars.len()
                        && (self.chars[end].is_alphanumeric() || self.chars[end] == '_')
                    {
                        end += 1;
                    }
                    let first_ok = end > start + 1 && !self.chars[start + 1].is_ascii_digit();
                    if !first_ok {
                        return Err((
                            self.span(start, end.max(start + 1)),
                            "`@` must be followed by a variable name".into(),
                        ));
                    }
                    if end < self.chars.len() && is_word_char(self.chars[end]) {
                        let mut stop = end;
                        while stop < self.chars.len() && is_word_char(self.chars[stop]) {
                            stop += 1;
                        }
                        return Err((
                            self.span(start, stop),
                            format!(
                                "`@` takes a variable name only; write `[{}]` for an expression",
                                self.text(start + 1, stop)
                            ),
                        ));
                    }
                    let name = self.text(start + 1, end);
                    self.pos = end;
                    self.push(TokenKind::Var(name), start, end);
                }
                '[' => {
                    let end = self.bracket_end(start)?;
                    let content = self.text(start + 1, end - 1);
                    self.pos = end;
                    self.push(TokenKind::Expr(content), start, end);
                }
                ']' => return Err((self.span(start, start + 1), "unmatched `]`".into())),
                _ => {
                    let mut end = start;
                    while end < self.chars.len() && is_word_char(self.chars[end]) {
                        end += 1;
                    }
                    let text = self.text(start, end);
                    let kind = match parse_number(&text) {
                        Some((v, _)) if !v.is_finite() => {
                            return Err((
                                self.span(start, end),
                                format!("number `{text}` is out of range"),
                            ))
                        }
                        Some((value, int)) => TokenKind::Number { value, int },
                        None => TokenKind::Word,
                    };
                    self.pos = end;
                    self.push(kind, start, end);
                }
            }
        }
        Ok(false)
    }

    /// The index just past the `]` closing the `[` at `start`.
    fn bracket_end(&self, start: usize) -> LineResult<usize> {
        let n = self.chars.len();
        let mut depth = 0usize;
        let mut i = start;
        while i < n {
            match self.chars[i] {
                '[' => depth += 1,
                ']' => {
                    depth -= 1;
                    if depth == 0 {
                        return Ok(i + 1);
                    }
                }
                q @ ('"' | '\'' | '`') => {
                    // Skip a Rhai string or character literal, honouring `\` escapes.
                    i += 1;
                    while i < n && self.chars[i] != q {
                        if self.chars[i] == '\\' {
                            i += 1;
                        }
                        i += 1;
                    }
                    if i >= n {
                        return Err((
                            self.span(start, n),
                            "unterminated string inside `[ ... ]`".into(),
                        ));
                    }
                }
                _ => {}
            }
            i += 1;
        }
        Err((
            self.span(start, start + 1),
            "unclosed `[`: an expression `[ ... ]` must close on its line".into(),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn toks(src: &str) -> Vec<Token> {
        let s = lex("t", src).unwrap();
        assert_eq!(s.items.len(), 1, "{:?}", s.items);
        match &s.items[0] {
            Item::Command(t) => t.clone(),
            _ => panic!("not a command"),
        }
    }

    fn texts(src: &str) -> Vec<String> {
        toks(src).into_iter().map(|t| t.text).collect()
    }

    #[test]
    fn numbers() {
        assert_eq!(parse_number("12"), Some((12.0, Some(12))));
        assert_eq!(parse_number("-2.5"), Some((-2.5, None)));
        assert_eq!(parse_number(".5"), Some((0.5, None)));
        assert_eq!(parse_number("1e-3"), Some((1e-3, None)));
        assert_eq!(parse_number("+4."), Some((4.0, None)));
        assert_eq!(parse_number("1.e5"), Some((1e5, None)));
        for w in [
            "-", ".", "e5", "1e", "1e+", "inf", "nan", "1.2.3", "3d", "--1", "0x10", "-x",
        ] {
            assert_eq!(parse_number(w), None, "{w}");
        }
    }

    #[test]
    fn kinds_and_positions() {
        let t = toks("ball gen num=100 rad (1,2) 'a b' \"c\" @x [f(1, [2])] -2.5e1");
        let k: Vec<_> = t.iter().map(|t| t.kind.clone()).collect();
        assert_eq!(k[0], TokenKind::Word);
        assert_eq!(k[3], TokenKind::Equals);
        assert_eq!(
            k[4],
            TokenKind::Number {
                value: 100.0,
                int: Some(100)
            }
        );
        assert_eq!(k[6], TokenKind::LParen);
        assert_eq!(k[10], TokenKind::RParen);
        assert_eq!(k[11], TokenKind::Str("a b".into()));
        assert_eq!(k[12], TokenKind::Str("c".into()));
        assert_eq!(k[13], TokenKind::Var("x".into()));
        assert_eq!(k[14], TokenKind::Expr("f(1, [2])".into()));
        assert_eq!(
            k[15],
            TokenKind::Number {
                value: -25.0,
                int: None
            }
        );
        assert_eq!(t[2].span, Span::new(1, 10, 3));
        assert_eq!(t[14].span, Span::new(1, 41, 11));
        assert!(!t[2].glued && t[3].glued && t[4].glued);
    }

    #[test]
    fn comments_and_continuation() {
        assert_eq!(texts("a b ; c d"), ["a", "b"]);
        assert_eq!(
            texts("a 'x;y' [s(\";\")] ; z"),
            ["a", "'x;y'", "[s(\";\")]"]
        );
        let s = lex("t", "ball gen &\n  num 5 & ; note\n rad 1\nmodel new").unwrap();
        assert_eq!(s.items.len(), 2);
        let Item::Command(t) = &s.items[0] else {
            panic!()
        };
        assert_eq!(
            t.iter().map(|t| t.text.as_str()).collect::<Vec<_>>(),
            ["ball", "gen", "num", "5", "rad", "1"]
        );
        assert_eq!(t[4].span, Span::new(3, 2, 3));
        assert!(lex("t", "a & b").is_err());
        assert_eq!(texts("[a && b]"), ["[a && b]"]);
    }

    #[test]
    fn slash_slash_comments() {
        assert_eq!(texts("model cycle 10 // settle"), ["model", "cycle", "10"]);
        assert_eq!(
            texts("ball create position (0,0,0)// here"),
            ["ball", "create", "position", "(", "0", ",", "0", ",", "0", ")"]
        );
        assert!(lex("t", "//only a comment\n  // and another")
            .unwrap()
            .items
            .is_empty());
        // Text, not a comment: inside a string, a word or an expression.
        assert_eq!(
            texts("model save 'a//b.sav' out//c.csv [x // y]"),
            ["model", "save", "'a//b.sav'", "out//c.csv", "[x // y]"]
        );
        assert_eq!(texts("a / b"), ["a", "/", "b"]);
        let s = lex(
            "t",
            "ball gen & // more below
  num 5
define // setup
 let x = 1;
end // of setup",
        )
        .unwrap();
        assert_eq!(s.items.len(), 2);
        let Item::Command(t) = &s.items[0] else {
            panic!()
        };
        assert_eq!(
            t.iter().map(|t| t.text.as_str()).collect::<Vec<_>>(),
            ["ball", "gen", "num", "5"]
        );
        assert!(matches!(&s.items[1], Item::Define(d) if d.source == " let x = 1;\n"));
    }

    #[test]
    fn define_blocks() {
        let s = lex(
            "t",
            "model new\nDefine ; setup\n  let x = [1, 2];\n  end_it();\n END\nmodel cycle @x",
        )
        .unwrap();
        assert_eq!(s.items.len(), 3);
        let Item::Define(d) = &s.items[1] else {
            panic!()
        };
        assert_eq!(d.source, "  let x = [1, 2];\n  end_it();\n");
        assert_eq!(d.first_line, 3);
        assert_eq!(d.end_line, 5);
        assert_eq!(d.span, Span::new(2, 1, 6));
        let e = lex("t", "define\nlet a = 1;\n").unwrap_err();
        assert_eq!(
            e.header(),
            "t:1:1: error: this `define` block has no closing line `end`"
        );
        assert!(needs_more_input("define\nlet a = 1;\n"));
        assert!(needs_more_input("ball gen &"));
        assert!(!needs_more_input("ball gen"));
        let e = lex("t", "  end").unwrap_err();
        assert_eq!(
            e.header(),
            "t:1:3: error: `end` without a `define` block to close"
        );
        let e = lex("t", "define foo\nend").unwrap_err();
        assert_eq!((e.line, e.col), (1, 8));
    }

    #[test]
    fn lexer_errors() {
        let h = |s: &str| lex("f", s).unwrap_err().header();
        assert_eq!(h("a 'bc"), "f:1:3: error: unterminated string");
        assert_eq!(
            h("a [1 + [2]"),
            "f:1:3: error: unclosed `[`: an expression `[ ... ]` must close on its line"
        );
        assert_eq!(h("a ]"), "f:1:3: error: unmatched `]`");
        assert_eq!(
            h("a @ b"),
            "f:1:3: error: `@` must be followed by a variable name"
        );
        assert_eq!(
            h("a @b.c"),
            "f:1:3: error: `@` takes a variable name only; write `[b.c]` for an expression"
        );
        assert_eq!(h("a 1e999"), "f:1:3: error: number `1e999` is out of range");
    }
}
