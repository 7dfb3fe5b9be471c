//! The PFC-style command language (lexer, parser, keyword registry). Owned by the language work.
