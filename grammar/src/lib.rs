//! The `.ivn` domain language: a pest grammar and the spanned syntax tree it produces.
//!
//! This crate only knows syntax. [`parse`] turns source text into an [`ast::Spec`] or one
//! [`SyntaxError`]; it never panics, whatever the input (see `tests/` and the fuzz suite).
//! Name resolution, type checking and everything after live in `ivntr-compiler`.

pub mod ast;
mod parse;

pub use parse::{MAX_DEPTH, MAX_SOURCE_BYTES, SyntaxError, parse, parse_robot};
