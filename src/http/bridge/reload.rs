//! SIGHUP re-reads the bridge's credentials file: a file that parses
//! replaces the credentials in force (the shared token stays); one that
//! does not is logged at warn with the reason, and the previous
//! credentials stay in force. Requests already authorised are not
//! affected; the rig sessions of a credential the new file revokes end
//! (`Hub::reload_credentials`).

use std::path::{Path, PathBuf};

use crate::bridge::server::credentials::{CredentialSet, CredentialsError};
use crate::bridge::server::hub::Hub;

/// Reads and parses a credentials file (blocking: call it at startup or on
/// a blocking thread).
pub fn read(path: &Path) -> Result<CredentialSet, CredentialsError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| CredentialsError::new(format!("cannot read {}: {e}", path.display())))?;
    CredentialSet::parse(&text)
}

/// Installs the SIGHUP handler (before this returns, so that a SIGHUP sent
/// once the server says it is ready never kills it) and reloads `path`
/// into `hub` on every SIGHUP until the hub shuts down.
#[cfg(unix)]
pub fn on_sighup(hub: Hub, path: PathBuf) -> std::io::Result<()> {
    use tokio::signal::unix::{SignalKind, signal};
    let mut hup = signal(SignalKind::hangup())?;
    tokio::spawn(async move {
        loop {
            tokio::select! {
                _ = hub.cancelled() => return,
                got = hup.recv() => if got.is_none() { return },
            }
            let file = path.clone();
            let read = tokio::task::spawn_blocking(move || read(&file))
                .await
                .unwrap_or_else(|e| Err(CredentialsError::new(e.to_string())));
            match read.and_then(|set| hub.reload_credentials(set)) {
                Ok((operators, rigs)) => tracing::info!(
                    path = %path.display(),
                    operators,
                    rigs,
                    "bridge credentials reloaded"
                ),
                Err(e) => tracing::warn!(
                    path = %path.display(),
                    "bridge credentials NOT reloaded, the previous ones stay in force: {e}"
                ),
            }
        }
    });
    Ok(())
}

/// No SIGHUP off Unix: the file is read at startup only.
#[cfg(not(unix))]
pub fn on_sighup(_hub: Hub, _path: PathBuf) -> std::io::Result<()> {
    Ok(())
}
