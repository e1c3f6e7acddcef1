//! The listeners: the service served on a TCP listener ([`run`]) or over
//! TLS ([`run_tls`]) until a shutdown future resolves, with a graceful
//! drain, and `musculoplan serve` ([`serve`]) putting flags, log, TLS and
//! motor bridge together.

use std::future::Future;
use std::sync::Arc;

use tokio::net::TcpListener;

use super::args::ServeArgs;
use super::config::Config;
use super::logging::init_tracing;
use super::{AppState, app, metrics, tls};

/// Run the service on `listener` until `shutdown` resolves, then stop
/// accepting, let in-flight requests finish, and return.
pub async fn run(
    listener: TcpListener,
    state: AppState,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> std::io::Result<()> {
    // Small responses and the bridge's set-point frames must not wait for
    // Nagle's algorithm (with delayed ACKs, tens of ms per frame).
    let listener = axum::serve::ListenerExt::tap_io(listener, |tcp| {
        if let Err(e) = tcp.set_nodelay(true) {
            tracing::debug!("TCP_NODELAY: {e}");
        }
    });
    serve_on(listener, state, shutdown).await
}

/// [`run`] over TLS with `config`: HTTPS, and `wss://` for the bridge.
pub async fn run_tls(
    listener: TcpListener,
    config: Arc<rustls::ServerConfig>,
    state: AppState,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> std::io::Result<()> {
    serve_on(tls::TlsListener::new(listener, config)?, state, shutdown).await
}

async fn serve_on<L>(
    listener: L,
    state: AppState,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> std::io::Result<()>
where
    L: axum::serve::Listener,
    L::Addr: std::fmt::Debug,
{
    let upkeep = tokio::spawn(metrics::upkeep());
    let router = app(state.clone());
    let drain = state.clone();
    let result = axum::serve(listener, router)
        .with_graceful_shutdown(async move {
            shutdown.await;
            drain.start_draining();
            tracing::info!("shutting down: finishing in-flight requests");
            // Bridge sessions are upgraded connections, which axum does not
            // wait for (axum#3003): abort their executions, send Close
            // frames and wait for them here.
            if let Some(hub) = drain.bridge() {
                hub.shutdown().await;
            }
        })
        .await;
    upkeep.abort();
    result
}

/// `musculoplan serve`: log setup, bind, serve until `shutdown` resolves
/// (the command passes SIGINT/SIGTERM).
pub async fn serve(
    args: ServeArgs,
    shutdown: impl Future<Output = ()> + Send + 'static,
) -> std::io::Result<()> {
    init_tracing(args.log_format);
    let config = Config::from(&args);
    let tls = match (&args.tls_cert, &args.tls_key) {
        (Some(cert), Some(key)) => Some(
            crate::tls::server_config(cert, key)
                .map_err(|e| std::io::Error::other(format!("TLS: {e}")))?,
        ),
        _ => None,
    };
    let listener = TcpListener::bind(args.listen).await?;
    tracing::info!(
        addr = %listener.local_addr()?,
        tls = tls.is_some(),
        workers = config.workers,
        queue = config.queue,
        timeout_ms = config.compute_timeout.as_millis() as u64,
        body_limit = config.body_limit,
        "musculoplan listening (docs at /docs)"
    );
    if tls.is_none() && !args.listen.ip().is_loopback() {
        tracing::warn!(
            addr = %args.listen,
            "serving plain HTTP on a non-loopback address: bearer tokens and set-points \
             cross the network in clear (give --tls-cert and --tls-key)"
        );
    }
    let bridge = match args.bridge_config()? {
        Some(bridge) => {
            let journal = match &bridge.journal {
                crate::bridge::server::journal::JournalPath::File(p) => p.display().to_string(),
                crate::bridge::server::journal::JournalPath::Memory => "memory".to_string(),
            };
            let shared = bridge.token.is_some();
            let hub = crate::bridge::server::hub::Hub::new(bridge)
                .await
                .map_err(|e| std::io::Error::other(format!("motor bridge: {e}")))?;
            if shared {
                tracing::warn!(
                    credential = crate::bridge::server::credentials::SHARED_ID,
                    "MUSCULOPLAN_BRIDGE_TOKEN is one credential with every role: whoever holds \
                     it may open any rig's session and start executions; give rigs and operators \
                     their own tokens in a --credentials file"
                );
            }
            if let Some(path) = &args.credentials {
                super::bridge::reload::on_sighup(hub.clone(), path.clone())?;
                tracing::info!(path = %path.display(), "bridge credentials loaded (SIGHUP reloads them)");
            }
            tracing::info!(%journal, "motor bridge enabled at /v1/bridge");
            Some(hub)
        }
        None => {
            tracing::info!(
                "motor bridge disabled (no --credentials file and no MUSCULOPLAN_BRIDGE_TOKEN)"
            );
            None
        }
    };
    let state = AppState::with_bridge(config, bridge);
    match tls {
        Some(tls) => run_tls(listener, tls, state, shutdown).await,
        None => run(listener, state, shutdown).await,
    }
}
