//! The long-running subcommands: each builds its tokio runtime, runs until
//! SIGINT/SIGTERM and turns the outcome into an exit code.

use std::process::ExitCode;
#[cfg(feature = "server")]
use std::time::Duration;

use musculoplan::bridge::controller::client::{self, BridgeArgs, Config};
use tokio_util::sync::CancellationToken;

use super::signal::terminated;

/// Runs the HTTP server until SIGINT/SIGTERM.
#[cfg(feature = "server")]
pub fn serve(args: musculoplan::http::ServeArgs) -> ExitCode {
    let runtime = match tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
    {
        Ok(rt) => rt,
        Err(e) => {
            eprintln!("musculoplan: cannot start the runtime: {e}");
            return ExitCode::FAILURE;
        }
    };
    let result = runtime.block_on(musculoplan::http::serve(args, terminated()));
    // An abandoned computation stops at its next cancellation checkpoint;
    // the bound keeps anything still unwinding from holding the process.
    runtime.shutdown_timeout(Duration::from_secs(5));
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("musculoplan: {e}");
            ExitCode::FAILURE
        }
    }
}

/// `musculoplan bridge`: runs until SIGINT/SIGTERM, then puts the rig to
/// its safe set-point and prints a summary event on standard error.
pub fn bridge(args: BridgeArgs) -> ExitCode {
    let mut filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("warn"));
    // tungstenite logs the whole handshake request, the bearer token
    // included, at trace level: never below debug there, whatever RUST_LOG
    // asks (a later directive for the same target replaces the user's).
    if let Ok(cap) = "tungstenite::handshake::client=debug".parse() {
        filter = filter.add_directive(cap);
    }
    tracing_subscriber::fmt()
        .with_writer(std::io::stderr)
        .with_env_filter(filter)
        .init();
    let config = match Config::from_args(&args) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("musculoplan bridge: {e}");
            return ExitCode::from(2);
        }
    };
    let runtime = match tokio::runtime::Runtime::new() {
        Ok(r) => r,
        Err(e) => {
            eprintln!("musculoplan bridge: cannot start the runtime: {e}");
            return ExitCode::FAILURE;
        }
    };
    runtime.block_on(async {
        let token = CancellationToken::new();
        let cancel = token.clone();
        tokio::spawn(async move {
            terminated().await;
            cancel.cancel();
        });
        match client::run(config, token).await {
            Ok(summary) => {
                client::event("summary", serde_json::json!(summary));
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("musculoplan bridge: {e}");
                ExitCode::FAILURE
            }
        }
    })
}
