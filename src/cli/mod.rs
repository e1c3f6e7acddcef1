//! The command's plumbing, part of the `musculoplan` binary (not of the
//! library): [`io`], how a subcommand reads its request and prints its
//! answer; [`runtime`], the runtimes of `serve` and `bridge`; [`signal`],
//! the SIGINT/SIGTERM both run until.

pub mod io;
pub mod runtime;
pub mod signal;
