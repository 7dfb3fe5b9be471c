//! ballast: a programmable, parallel, deterministic Discrete Element Method code.
//!
//! Layers, in dependency order: `core` (world, detection, contact laws, integration) knows
//! nothing of `lang` (the command language) or the binary.
#![warn(missing_docs)]

pub mod bench;
pub mod cli;
pub mod core;
pub mod exec;
pub mod io;
pub mod lang;
pub mod plot;
pub mod script;
pub mod sweep;
pub mod view;
