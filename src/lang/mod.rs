//! The PFC-style command language: lexer, keyword registry, parser, help and completion.
//! Purely syntactic: it knows nothing of the physics core nor of Rhai (substitutions go through
//! the [`Substitute`] trait).
//!
//! How the executor drives it, for a file:
//!
//! ```
//! use ballast::lang::{lex, parse_command, Item, NoSubstitute};
//! let script = lex("setup.dem", "model new\nball gen num 10 rad 0.1 box 0 1 0 1 0 1").unwrap();
//! for item in &script.items {
//!     match item {
//!         Item::Define(block) => { /* run block.source in Rhai (line offset block.first_line) */ }
//!         Item::Command(tokens) => {
//!             // Parse each command just before running it, so that `@x` sees the variables
//!             // of the blocks and commands before it.
//!             let cmd = parse_command(&script, tokens, &mut NoSubstitute).unwrap();
//!             match (cmd.noun, cmd.verb) {
//!                 ("ball", "generate") => assert_eq!(cmd.int("number"), Some(10)),
//!                 _ => {}
//!             }
//!         }
//!     }
//! }
//! ```
//!
//! Errors found while executing a command (a negative radius, an unknown wall) should be made
//! with [`Script::error`] at the argument's [`Arg::value_span`], so they print like parse errors.

mod error;
pub mod fields;
pub mod help;
pub mod lexer;
pub mod parse;
pub mod registry;

pub use error::{LangError, Span};
pub use help::{command_help, complete, completions, help_text, syntax_line, HelpError};
pub use lexer::{lex, needs_more_input, DefineBlock, Item, Script, Token, TokenKind};
pub use parse::{
    check_command, check_script, check_source, near_noun, parse_command, parse_command_classified,
    parse_commands, Arg, ArgValue, Command, NoSubstitute, ParseFailure, RangeElement, RangeFilter,
    Substitute, SubstituteError, Value,
};
pub use registry::{
    CommandSpec, Constraint, KeywordSpec, Kind, NounSpec, COMMANDS, NOUNS, RANGE_ELEMENTS,
};
