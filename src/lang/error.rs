//! Source positions and the one error type of the command language.

use std::fmt;

/// A place in a source text: 1-based line and column (columns count characters, a tab is one),
/// and the length in characters of the token there (at least 1), used to draw the caret.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct Span {
    /// 1-based line number.
    pub line: usize,
    /// 1-based column, in characters.
    pub col: usize,
    /// Length in characters of the marked text on that line (1 or more).
    pub len: usize,
}

impl Span {
    /// A span at `line`:`col` covering `len` characters.
    pub fn new(line: usize, col: usize, len: usize) -> Span {
        Span {
            line,
            col,
            len: len.max(1),
        }
    }

    /// The span from the start of `self` to the end of `other` when both lie on one line;
    /// `self` otherwise.
    pub fn to(self, other: Span) -> Span {
        if other.line == self.line && other.col + other.len >= self.col {
            Span::new(self.line, self.col, other.col + other.len - self.col)
        } else {
            self
        }
    }
}

/// An error of the command language (lexing, parsing, or a check the executor makes against a
/// command), positioned at the offending token.
///
/// `Display` renders it like rustc:
///
/// ```text
/// setup.dem:3:25: error: unknown keyword `radus` for `ball generate`; did you mean `radius`?
///   |
/// 3 | ball generate number 10 radus 1 2
///   |                         ^^^^^
/// ```
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LangError {
    /// The file name as given to the lexer (`<repl>`, `<command>`, a path, ...).
    pub file: String,
    /// 1-based line of the offending token.
    pub line: usize,
    /// 1-based column (in characters) of the offending token.
    pub col: usize,
    /// Caret width in characters (1 or more).
    pub len: usize,
    /// One-line message, without the `error:` prefix.
    pub message: String,
    /// The text of line `line`, for the caret display (empty if unknown).
    pub source_line: String,
}

impl LangError {
    /// An error at `span` of `file`, with `source_line` the text of that line (may be empty).
    pub fn new(file: &str, span: Span, source_line: &str, message: impl Into<String>) -> LangError {
        LangError {
            file: file.to_string(),
            line: span.line,
            col: span.col,
            len: span.len.max(1),
            message: message.into(),
            source_line: source_line.to_string(),
        }
    }

    /// The span the error points at.
    pub fn span(&self) -> Span {
        Span::new(self.line, self.col, self.len)
    }

    /// Only the first line: `FILE:LINE:COL: error: message`, the message compacted
    /// ([`compact_message`]) so that a huge token or a deep recursion prints a few lines.
    pub fn header(&self) -> String {
        let loc = format!("{}:{}:{}: ", self.file, self.line, self.col);
        format!("{loc}error: {}", compact_message(&self.message, &loc))
    }
}

/// Longest word (run without white space) an error message shows whole, in characters.
const LONGEST_WORD: usize = 80;
/// Longest message shown whole, in characters.
const LONGEST_MESSAGE: usize = 2000;
/// Characters of source shown on each side of the caret when a line is too long to show.
const SOURCE_CONTEXT: usize = 60;

/// A word of more than [`LONGEST_WORD`] characters as its start and its length.
fn shorten_word(w: &str) -> String {
    let n = w.chars().count();
    if n <= LONGEST_WORD {
        return w.to_string();
    }
    let head: String = w.chars().take(LONGEST_WORD / 2).collect();
    format!("{head}... ({n} characters)")
}

/// What an error message shows of `message`, whose error is at `loc` (`FILE:LINE:COL: `):
/// copies of `loc` that nested calls put before it are dropped, a run of one `; `-separated
/// part (a recursion's call chain) is shown once with "... N more", long words are cut, and
/// the whole is cut at [`LONGEST_MESSAGE`] characters.
pub fn compact_message(message: &str, loc: &str) -> String {
    let mut rest = message;
    let mut levels = 0;
    while let Some(r) = rest.strip_prefix(loc).filter(|_| !loc.is_empty()) {
        rest = r;
        levels += 1;
    }
    let mut parts: Vec<String> = Vec::new();
    let mut last: Option<&str> = None;
    let mut repeats = 0;
    let flush = |parts: &mut Vec<String>, repeats: usize| {
        if repeats > 0 {
            if let Some(p) = parts.last_mut() {
                p.push_str(&format!(" (... {repeats} more)"));
            }
        }
    };
    for part in rest.split("; ") {
        if last == Some(part) {
            repeats += 1;
            continue;
        }
        flush(&mut parts, repeats);
        repeats = 0;
        last = Some(part);
        parts.push(part.to_string());
    }
    flush(&mut parts, repeats);
    let mut out = parts.join("; ");
    if levels > 0 {
        out.push_str(&format!(" (... {levels} more levels at this place)"));
    }
    if out
        .split_whitespace()
        .any(|w| w.chars().count() > LONGEST_WORD)
    {
        let mut shortened = String::with_capacity(out.len().min(4 * LONGEST_MESSAGE));
        let mut word = String::new();
        for c in out.chars() {
            if c.is_whitespace() {
                shortened.push_str(&shorten_word(&word));
                word.clear();
                shortened.push(c);
            } else {
                word.push(c);
            }
        }
        shortened.push_str(&shorten_word(&word));
        out = shortened;
    }
    let n = out.chars().count();
    if n > LONGEST_MESSAGE {
        let head: String = out.chars().take(LONGEST_MESSAGE).collect();
        out = format!("{head}... ({} more characters)", n - LONGEST_MESSAGE);
    }
    out
}

impl fmt::Display for LangError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.header())?;
        if self.source_line.is_empty() && self.col <= 1 {
            return Ok(());
        }
        let num = self.line.to_string();
        let pad = " ".repeat(num.len());
        // Tabs are shown as one space so that the caret lines up with the column count.
        let shown: String = self
            .source_line
            .chars()
            .map(|c| if c == '\t' || c.is_control() { ' ' } else { c })
            .collect();
        let shown = shown.trim_end();
        let width = shown.chars().count();
        // The caret may sit just past the end of the line (a missing value), never further.
        let col = self.col.clamp(1, width + 1);
        let len = if col > width {
            1
        } else {
            self.len.clamp(1, width + 1 - col)
        };
        // A long line shows a window around the caret, and a long caret its start.
        let len = len.min(SOURCE_CONTEXT);
        let first = (col - 1).saturating_sub(SOURCE_CONTEXT);
        let last = (col - 1 + len + SOURCE_CONTEXT).min(width);
        let mut window: String = shown.chars().skip(first).take(last - first).collect();
        let mut caret_at = col - 1 - first;
        if first > 0 {
            window.insert_str(0, "...");
            caret_at += 3;
        }
        if last < width {
            window.push_str("...");
        }
        write!(
            f,
            "\n{pad} |\n{num} | {window}\n{pad} | {}{}",
            " ".repeat(caret_at),
            "^".repeat(len)
        )
    }
}

impl std::error::Error for LangError {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renders_like_rustc() {
        let e = LangError::new("a.dem", Span::new(3, 5, 3), "ball gen numb 5", "oops");
        assert_eq!(
            e.to_string(),
            "a.dem:3:5: error: oops\n  |\n3 | ball gen numb 5\n  |     ^^^"
        );
    }

    #[test]
    fn caret_is_clamped_to_the_line() {
        let e = LangError::new("f", Span::new(12, 40, 9), "ab", "m");
        assert_eq!(e.to_string(), "f:12:40: error: m\n   |\n12 | ab\n   |   ^");
        let e = LangError::new("f", Span::new(1, 2, 50), "a\tbc", "m");
        assert_eq!(e.to_string(), "f:1:2: error: m\n  |\n1 | a bc\n  |  ^^^");
    }

    #[test]
    fn a_huge_token_is_shown_short() {
        // A 10 MB word: message, source line and caret each stay short, the caret on the word.
        let word = "x".repeat(10_000_000);
        let line = format!("ball create position (0,0,0) radius 0.1 {word} 5");
        let e = LangError::new(
            "f.dem",
            Span::new(1, 41, word.len()),
            &line,
            format!("unknown keyword `{word}` for `ball create`"),
        );
        let text = e.to_string();
        assert!(text.len() < 600, "{} bytes", text.len());
        let x39 = "x".repeat(39);
        assert_eq!(text.lines().next().unwrap(), format!("f.dem:1:41: error: unknown keyword `{x39}... (10000002 characters) for `ball create`"));
        let x120 = "x".repeat(120);
        assert_eq!(
            text.lines().nth(2).unwrap(),
            format!("1 | ball create position (0,0,0) radius 0.1 {x120}...")
        );
        assert_eq!(
            text.lines().nth(3).unwrap(),
            format!("  | {}{}", " ".repeat(40), "^".repeat(60))
        );
        // Far along a long line, the window starts with `...` and the caret follows it.
        let line = format!("{} bad", "a ".repeat(500));
        let e = LangError::new("f", Span::new(1, 1002, 3), &line, "m");
        let text = e.to_string();
        let src = text.lines().nth(2).unwrap();
        let caret = text.lines().nth(3).unwrap();
        assert!(src.starts_with("1 | ...") && src.ends_with(" bad"), "{src}");
        assert_eq!(caret.find('^'), src.find("bad"));
        // A short line is untouched.
        let e = LangError::new("f", Span::new(1, 5, 3), "ball gen numb 5", "m");
        assert_eq!(
            e.to_string(),
            "f:1:5: error: m\n  |\n1 | ball gen numb 5\n  |     ^^^"
        );
    }

    #[test]
    fn a_recursion_prints_one_place() {
        let loc = "t.dem:2:11: ";
        let msg = format!(
            "{}too deep (in `f();`, column 1){}",
            loc.repeat(15),
            "; in function `f` called at <command>:2:2".repeat(15)
        );
        assert_eq!(
            compact_message(&msg, loc),
            "too deep (in `f();`, column 1); in function `f` called at <command>:2:2 (... 14 more) (... 15 more levels at this place)"
        );
        assert_eq!(compact_message("a; b; a", loc), "a; b; a");
        let long = "y ".repeat(3000);
        assert!(compact_message(&long, "").ends_with("... (4000 more characters)"));
    }
}
