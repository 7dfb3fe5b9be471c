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

    /// Only the first line: `FILE:LINE:COL: error: message`.
    pub fn header(&self) -> String {
        format!(
            "{}:{}:{}: error: {}",
            self.file, self.line, self.col, self.message
        )
    }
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
        write!(
            f,
            "\n{pad} |\n{num} | {shown}\n{pad} | {}{}",
            " ".repeat(col - 1),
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
}
