//! The long-running subcommands: each builds its tokio runtime, runs until
//! SIGINT/SIGTERM and turns the outcome into an exit code.

use std::process::ExitCode;
#[cfg(feature = "server")]
use std::time::Duration;

use musculoplan::bridge::client::{self, BridgeArgs, Config};
use tokio_util::sync::CancellationToken;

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
    let result = runtime.block_on(musculoplan::http::serve(args));
    // A computation whose request already timed out cannot be interrupted;
    // it must not hold the process long after shutdown.
    runtime.shutdown_timeout(Duration::from_secs(5));
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("musculoplan: {e}");
            ExitCode::FAILURE
        }
    }
}

/// Cancels `token` on SIGINT or SIGTERM.
async fn cancel_on_signal(token: CancellationToken) {
    #[cfg(unix)]
    let term = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let term = std::future::pending::<()>();
    tokio::select! {
        _ = tokio::signal::ctrl_c() => {}
        _ = term => {}
    }
    token.cancel();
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
        tokio::spawn(cancel_on_signal(token.clone()));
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
