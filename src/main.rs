//! `musculoplan`: the command line. With no subcommand it serves HTTP with
//! the defaults (so `cargo run --release` starts the server).

use std::process::ExitCode;
use std::time::Duration;

use clap::{Parser, Subcommand};

#[derive(Debug, Parser)]
#[command(version, about, args_conflicts_with_subcommands = true)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    /// Flags of `serve`, accepted without the subcommand too.
    #[command(flatten)]
    serve: musculoplan::http::ServeArgs,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Serve the HTTP API (the default).
    Serve(musculoplan::http::ServeArgs),
    /// Print the OpenAPI document as YAML (`musculoplan openapi > openapi.yaml`).
    Openapi,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        None => serve(cli.serve),
        Some(Command::Serve(args)) => serve(args),
        Some(Command::Openapi) => {
            print!("{}", musculoplan::http::openapi::yaml());
            ExitCode::SUCCESS
        }
    }
}

fn serve(args: musculoplan::http::ServeArgs) -> ExitCode {
    let runtime = match tokio::runtime::Builder::new_multi_thread().enable_all().build() {
        Ok(rt) => rt,
        Err(e) => {
            eprintln!("musculoplan: cannot start the runtime: {e}");
            return ExitCode::FAILURE;
        }
    };
    let result = runtime.block_on(musculoplan::http::serve(args));
    // A computation whose request already timed out cannot be interrupted;
    // do not let it hold the process after shutdown.
    runtime.shutdown_timeout(Duration::from_secs(5));
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("musculoplan: {e}");
            ExitCode::FAILURE
        }
    }
}
