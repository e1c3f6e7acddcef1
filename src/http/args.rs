//! The flags of `musculoplan serve` ([`ServeArgs`], each with an
//! environment fallback) and what they configure: the service's
//! [`Config`] and the motor bridge's [`HubConfig`](crate::bridge::server::hub::HubConfig)
//! (its credentials file read, its journal's directory made).

use std::net::SocketAddr;
use std::num::NonZeroUsize;
use std::time::Duration;

use super::config::{Config, default_workers};
use super::logging::LogFormat;

/// `musculoplan serve`: flags, each with an environment fallback.
#[derive(Debug, Clone, clap::Args)]
pub struct ServeArgs {
    /// Address to listen on.
    #[arg(long, env = "MUSCULOPLAN_LISTEN", default_value = "127.0.0.1:8080")]
    pub listen: SocketAddr,
    /// Compute workers of the small lane (concurrent small plans, figures,
    /// coarse grids); default: the number of cores + 1.
    #[arg(long, env = "MUSCULOPLAN_WORKERS")]
    pub workers: Option<NonZeroUsize>,
    /// Compute workers of the study lane (studies, batches, experiments,
    /// calibrations, long simulations, dense grids); default: the number of
    /// cores + 1.
    #[arg(long, env = "MUSCULOPLAN_STUDY_WORKERS")]
    pub study_workers: Option<NonZeroUsize>,
    /// Requests that may wait for a worker of each lane before the server
    /// answers 503.
    #[arg(long, env = "MUSCULOPLAN_QUEUE", default_value_t = Config::DEFAULT_QUEUE)]
    pub queue: usize,
    /// Compute time limit per request, queueing included (504 beyond it), in ms.
    #[arg(long = "timeout-ms", env = "MUSCULOPLAN_TIMEOUT_MS", default_value_t = 30_000,
          value_parser = clap::value_parser!(u64).range(1..))]
    pub timeout_ms: u64,
    /// Largest predicted cost of one request, in integrator steps (422
    /// beyond it, before any work; docs/model.md §24). The default admits
    /// the largest study the study limits allow (5.0e8 steps).
    #[arg(long = "max-cost", env = "MUSCULOPLAN_MAX_COST",
          default_value_t = crate::cost::DEFAULT_MAX_COST,
          value_parser = clap::value_parser!(u64).range(1..))]
    pub max_cost: u64,
    /// Largest accepted request body (413 beyond it), in bytes.
    #[arg(long, env = "MUSCULOPLAN_BODY_LIMIT", default_value_t = Config::DEFAULT_BODY_LIMIT)]
    pub body_limit: usize,
    /// After SIGTERM: how long the listener keeps accepting while `/readyz`
    /// answers 503 `draining` and new work 503, before in-flight requests
    /// are finished and the process exits, in ms (0: stop accepting at once).
    #[arg(long = "drain-grace-ms", env = "MUSCULOPLAN_DRAIN_GRACE_MS",
          default_value_t = Config::DEFAULT_DRAIN_GRACE.as_millis() as u64)]
    pub drain_grace_ms: u64,
    /// Log format (the filter is `RUST_LOG`, default `info`).
    #[arg(long, env = "MUSCULOPLAN_LOG_FORMAT", value_enum, default_value_t = LogFormat::Text)]
    pub log_format: LogFormat,
    /// The motor bridge's shared bearer token, one credential with every
    /// role: read from `MUSCULOPLAN_BRIDGE_TOKEN` only (≥ 16 bytes), never
    /// a flag, so that it does not show in `ps`.
    #[arg(skip = shared_token_from_env())]
    pub bridge_token: Option<crate::bridge::shared::token::Token>,
    /// Operator and rig credentials of the motor bridge (TOML, token hashes
    /// only; docs/bridge.md); re-read on SIGHUP. With neither this nor
    /// MUSCULOPLAN_BRIDGE_TOKEN the bridge endpoints answer 503 (disabled,
    /// never open).
    #[arg(long, env = "MUSCULOPLAN_BRIDGE_CREDENTIALS")]
    pub credentials: Option<std::path::PathBuf>,
    /// Most rig sessions one bridge credential may hold at once.
    #[arg(long, env = "MUSCULOPLAN_BRIDGE_SESSIONS_PER_CREDENTIAL",
          default_value_t = NonZeroUsize::new(crate::bridge::server::hub::MAX_SESSIONS_PER_CREDENTIAL)
              .unwrap_or(NonZeroUsize::MIN))]
    pub bridge_sessions_per_credential: NonZeroUsize,
    /// TLS certificate chain (PEM, leaf first): serve HTTPS and `wss://`.
    #[arg(long, env = "MUSCULOPLAN_TLS_CERT", requires = "tls_key")]
    pub tls_cert: Option<std::path::PathBuf>,
    /// TLS private key (PEM) of `--tls-cert`.
    #[arg(long, env = "MUSCULOPLAN_TLS_KEY", requires = "tls_cert")]
    pub tls_key: Option<std::path::PathBuf>,
    /// Execution journal (SQLite) of the motor bridge; default
    /// `$XDG_STATE_HOME/musculoplan/journal.sqlite3` (else
    /// `~/.local/state/musculoplan/journal.sqlite3`), never the working
    /// directory, so a server run from a checkout leaves nothing in it.
    #[arg(long, env = "MUSCULOPLAN_JOURNAL")]
    pub journal: Option<std::path::PathBuf>,
    /// Highest tension the bridge ever streams, whatever a rig declares, in N.
    #[arg(long, env = "MUSCULOPLAN_BRIDGE_MAX_TENSION", default_value_t = 1000.0)]
    pub bridge_max_tension: f64,
    /// Fastest slew the bridge ever streams, whatever a rig declares [N/s].
    #[arg(long, env = "MUSCULOPLAN_BRIDGE_MAX_SLEW", default_value_t = 5000.0)]
    pub bridge_max_slew: f64,
    /// Heartbeat interval of bridge sessions, both ways, in ms (10..=5000).
    #[arg(long, env = "MUSCULOPLAN_BRIDGE_HEARTBEAT_MS", default_value_t = 100)]
    pub bridge_heartbeat_ms: u64,
    /// Silence after which a controller PC is given up and its execution
    /// aborted, in ms (at least two heartbeats, at most 60000).
    #[arg(long, env = "MUSCULOPLAN_BRIDGE_SILENCE_MS", default_value_t = 500)]
    pub bridge_silence_ms: u64,
    /// Time a new bridge connection has to say hello, in ms (100..=60000).
    #[arg(long, env = "MUSCULOPLAN_BRIDGE_HELLO_MS", default_value_t = 2000)]
    pub bridge_hello_ms: u64,
    /// Journal retention by age: finished executions older than this are
    /// deleted (`30d`, `36h`; units s, m, h, d; at least 1 h; `off`).
    #[arg(long, env = "MUSCULOPLAN_JOURNAL_MAX_AGE", default_value = "30d",
          value_parser = crate::bridge::server::journal::retention::parse_age)]
    pub journal_max_age: ::std::option::Option<Duration>,
    /// Journal retention by size: beyond this the oldest finished
    /// executions' frames are deleted (`1GiB`, `500MB`; at least 1 MiB; `off`).
    #[arg(long, env = "MUSCULOPLAN_JOURNAL_MAX_BYTES", default_value = "1GiB",
          value_parser = crate::bridge::server::journal::retention::parse_bytes)]
    pub journal_max_bytes: ::std::option::Option<u64>,
}

/// `MUSCULOPLAN_BRIDGE_TOKEN`, if set and not empty.
fn shared_token_from_env() -> Option<crate::bridge::shared::token::Token> {
    std::env::var("MUSCULOPLAN_BRIDGE_TOKEN")
        .ok()
        .filter(|t| !t.is_empty())
        .map(Into::into)
}

impl ServeArgs {
    /// The journal file: `--journal`, else the user's state directory
    /// (`$XDG_STATE_HOME`, else `$HOME/.local/state`) under `musculoplan/`.
    /// `None` when neither variable is set and no path was given.
    pub fn journal_path(&self) -> Option<std::path::PathBuf> {
        if let Some(p) = &self.journal {
            return Some(p.clone());
        }
        let state = std::env::var_os("XDG_STATE_HOME")
            .filter(|v| !v.is_empty())
            .map(std::path::PathBuf::from)
            .or_else(|| {
                std::env::var_os("HOME")
                    .filter(|v| !v.is_empty())
                    .map(|h| std::path::PathBuf::from(h).join(".local/state"))
            })?;
        Some(state.join("musculoplan").join("journal.sqlite3"))
    }

    /// The bridge's configuration, if a token or a credentials file is
    /// set (the file is read here); an error when the file is unusable or
    /// the journal has no place to go.
    pub fn bridge_config(&self) -> std::io::Result<Option<crate::bridge::server::hub::HubConfig>> {
        let token = self.bridge_token.clone().filter(|t| !t.expose().is_empty());
        let credentials = match &self.credentials {
            Some(path) => Some(
                super::bridge::reload::read(path)
                    .map_err(|e| std::io::Error::other(format!("motor bridge: {e}")))?,
            ),
            None => None,
        };
        if token.is_none() && credentials.is_none() {
            return Ok(None);
        }
        let journal = self.journal_path().ok_or_else(|| {
            std::io::Error::other(
                "motor bridge: no journal path (set --journal / MUSCULOPLAN_JOURNAL, or \
                 XDG_STATE_HOME or HOME for the default)",
            )
        })?;
        if let Some(dir) = journal.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|e| {
                std::io::Error::other(format!(
                    "motor bridge: journal directory {}: {e}",
                    dir.display()
                ))
            })?;
        }
        let mut config = crate::bridge::server::hub::HubConfig {
            token,
            credentials,
            max_sessions_per_credential: self.bridge_sessions_per_credential.get(),
            journal: crate::bridge::server::journal::JournalPath::File(journal),
            ..Default::default()
        };
        config.caps.v_max = [self.bridge_max_tension; 6];
        config.caps.slew = self.bridge_max_slew;
        config.heartbeat = Duration::from_millis(self.bridge_heartbeat_ms);
        config.timeout = Duration::from_millis(self.bridge_silence_ms);
        config.hello_timeout = Duration::from_millis(self.bridge_hello_ms);
        config.retention = crate::bridge::server::journal::retention::Retention {
            max_age: self.journal_max_age,
            max_bytes: self.journal_max_bytes,
        };
        config
            .check_timing()
            .map_err(|e| std::io::Error::other(format!("motor bridge: {e}")))?;
        Ok(Some(config))
    }
}

impl From<&ServeArgs> for Config {
    fn from(args: &ServeArgs) -> Self {
        Config {
            workers: args.workers.map_or_else(default_workers, NonZeroUsize::get),
            study_workers: args
                .study_workers
                .map_or_else(default_workers, NonZeroUsize::get),
            queue: args.queue,
            compute_timeout: Duration::from_millis(args.timeout_ms),
            body_limit: args.body_limit,
            drain_grace: Duration::from_millis(args.drain_grace_ms),
            max_cost: args.max_cost,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn serve_flags_parse_into_the_config() {
        use clap::Parser;
        #[derive(Parser)]
        struct Cli {
            #[command(flatten)]
            serve: ServeArgs,
        }
        let cli = Cli::try_parse_from(["x"]).unwrap();
        assert_eq!(cli.serve.listen, "127.0.0.1:8080".parse().unwrap());
        let c = Config::from(&cli.serve);
        assert_eq!(c.queue, Config::DEFAULT_QUEUE);
        assert_eq!(c.compute_timeout, Duration::from_secs(30));
        assert_eq!(c.workers, default_workers());
        assert_eq!(c.study_workers, default_workers());
        assert_eq!(c.drain_grace, Config::DEFAULT_DRAIN_GRACE);
        assert_eq!(c.max_cost, crate::cost::DEFAULT_MAX_COST);
        let cli = Cli::try_parse_from([
            "x",
            "--listen",
            "0.0.0.0:9000",
            "--workers",
            "3",
            "--study-workers",
            "2",
            "--queue",
            "0",
            "--timeout-ms",
            "250",
            "--body-limit",
            "4096",
            "--max-cost",
            "1000000",
            "--log-format",
            "json",
            "--drain-grace-ms",
            "1500",
        ])
        .unwrap();
        let c = Config::from(&cli.serve);
        assert_eq!(
            c,
            Config {
                workers: 3,
                study_workers: 2,
                queue: 0,
                compute_timeout: Duration::from_millis(250),
                body_limit: 4096,
                drain_grace: Duration::from_millis(1500),
                max_cost: 1_000_000,
            }
        );
        assert_eq!(cli.serve.log_format, LogFormat::Json);
        assert!(Cli::try_parse_from(["x", "--workers", "0"]).is_err());
        assert!(Cli::try_parse_from(["x", "--timeout-ms", "0"]).is_err());
        // The bridge token reaches the hub, but never a `{:?}` of the flags.
        let secret = "a-token-of-at-least-16-bytes";
        let dir = std::env::temp_dir().join(format!("musculoplan-flags-{}", std::process::id()));
        let journal = dir.join("state").join("j.sqlite3");
        let mut cli = Cli::try_parse_from(["x", "--journal", journal.to_str().unwrap()]).unwrap();
        // No flag takes a token: it would show in `ps`.
        assert!(Cli::try_parse_from(["x", "--bridge-token", secret]).is_err());
        cli.serve.bridge_token = Some(secret.into());
        let hub = cli
            .serve
            .bridge_config()
            .unwrap()
            .expect("a token enables the bridge");
        assert_eq!(hub.token.as_ref().map(|t| t.expose()), Some(secret));
        // The journal's directory is made, so the hub can open the file.
        assert!(journal.parent().unwrap().is_dir());
        let shown = format!("{:?} {hub:?}", cli.serve);
        assert!(!shown.contains(secret), "{shown}");
        std::fs::remove_dir_all(&dir).unwrap();
        // Without --journal the default is the user's state directory,
        // never the working directory.
        let cli = Cli::try_parse_from(["x"]).unwrap();
        if let Some(default) = cli.serve.journal_path() {
            assert!(
                default.ends_with("musculoplan/journal.sqlite3"),
                "{default:?}"
            );
            assert!(default.is_absolute(), "{default:?}");
        }
    }

    #[test]
    fn bridge_timeouts_and_journal_retention_are_serve_flags() {
        use clap::Parser;
        #[derive(Parser)]
        struct Cli {
            #[command(flatten)]
            serve: ServeArgs,
        }
        let dir = std::env::temp_dir().join(format!("musculoplan-timeouts-{}", std::process::id()));
        let journal = dir.join("j.sqlite3");
        let config = |extra: &[&str]| {
            let mut args = vec!["x", "--journal", journal.to_str().unwrap()];
            args.extend(extra);
            // The token comes from the environment only; set as if it had.
            Cli::try_parse_from(args).map(|mut cli| {
                cli.serve.bridge_token = Some("a-token-of-at-least-16-bytes".into());
                cli.serve.bridge_config()
            })
        };
        // The documented defaults.
        let hub = config(&[]).unwrap().unwrap().unwrap();
        assert_eq!(
            (hub.heartbeat, hub.timeout, hub.hello_timeout),
            (
                Duration::from_millis(100),
                Duration::from_millis(500),
                Duration::from_secs(2)
            )
        );
        assert_eq!(
            hub.retention,
            crate::bridge::server::journal::retention::Retention::default()
        );
        let hub = config(&[
            "--bridge-heartbeat-ms",
            "50",
            "--bridge-silence-ms",
            "150",
            "--bridge-hello-ms",
            "500",
            "--journal-max-age",
            "7d",
            "--journal-max-bytes",
            "off",
        ])
        .unwrap()
        .unwrap()
        .unwrap();
        assert_eq!(
            (hub.heartbeat, hub.timeout, hub.hello_timeout),
            (
                Duration::from_millis(50),
                Duration::from_millis(150),
                Duration::from_millis(500)
            )
        );
        assert_eq!(hub.retention.max_age, Some(Duration::from_secs(7 * 86_400)));
        assert_eq!(hub.retention.max_bytes, None);
        // Nonsense is refused, naming the flag and the bound.
        for (extra, message) in [
            (
                &["--bridge-heartbeat-ms", "0"][..],
                "--bridge-heartbeat-ms 0: the heartbeat interval must be 10..=5000 ms",
            ),
            (
                &[
                    "--bridge-heartbeat-ms",
                    "10000",
                    "--bridge-silence-ms",
                    "30000",
                ],
                "--bridge-heartbeat-ms 10000",
            ),
            (
                &["--bridge-silence-ms", "150"],
                "--bridge-silence-ms 150: the silence timeout must be at least two heartbeats (200 ms)",
            ),
            (&["--bridge-silence-ms", "600000"], "at most 60000 ms"),
            (
                &["--bridge-hello-ms", "5"],
                "--bridge-hello-ms 5: the hello timeout must be 100..=60000 ms",
            ),
        ] {
            let e = config(extra).unwrap().unwrap_err().to_string();
            assert!(e.contains(message), "{extra:?}: {e}");
        }
        for (extra, message) in [
            (&["--journal-max-age", "10m"][..], "1 h minimum"),
            (&["--journal-max-bytes", "12 parsecs"], "unknown unit"),
            (&["--bridge-hello-ms", "soon"], "--bridge-hello-ms"),
        ] {
            let Err(e) = config(extra) else {
                panic!("{extra:?} accepted")
            };
            assert!(e.to_string().contains(message), "{extra:?}: {e}");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
