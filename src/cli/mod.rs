//! The command's plumbing, part of the `musculoplan` binary (not of the
//! library): [`io`], how a subcommand reads its request and prints its
//! answer, and [`runtime`], the runtimes of `serve` and `bridge`.

pub mod io;
pub mod runtime;
