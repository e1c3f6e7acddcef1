//! The [`Hub`]: the bridge's shared state, and the rig registry at its
//! core — authentication (the credentials in force, replaced on reload),
//! one slot per rig (reserved while a controller says hello, then
//! connected) held by the credential that opened it, the e-stop latch that
//! reaches every connected rig, the status snapshot, and shutdown.

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, RwLock};
use std::time::Duration;

use musculoplan_api::bridge::{
    BridgeStatus, EstopResponse, Hello, LinkState, PROTOCOL_VERSION, RigLimits, RigStatus,
    Telemetry, Welcome,
};
use tokio::sync::mpsc;
use tokio_util::sync::CancellationToken;
use tokio_util::task::TaskTracker;

use super::calibration::CalibrationShared;
use super::config::{HubConfig, MIN_TOKEN_LEN};
use super::error::{HubError, HubStartError};
use super::execution::ExecShared;
use super::recent::Recent;
use super::runs::Runs;
use super::session::{Command, SessionCore};
use super::{lock, unix_now};
use crate::bridge::server::credentials::{Credential, CredentialSet, CredentialsError};
use crate::bridge::server::journal::Journal;
use crate::bridge::shared::rig_id::valid_rig_id;
use crate::bridge::shared::safety::Limits;

#[derive(Debug)]
pub(super) struct RigInfo {
    pub(super) session: u64,
    pub(super) connected: f64,
    pub(super) limits: Limits,
    pub(super) sink: String,
    pub(super) watchdog_ms: u64,
    pub(super) setpoint: [f64; 6],
    pub(super) state: LinkState,
    pub(super) telemetry: Option<Telemetry>,
    pub(super) busy: bool,
    pub(super) execution: Option<u64>,
    /// The calibration run holding the rig (its own executions only).
    pub(super) calibration: Option<u64>,
}

#[derive(Debug)]
enum Slot {
    Reserved {
        by: Arc<str>,
    },
    Connected {
        info: Arc<Mutex<RigInfo>>,
        commands: mpsc::UnboundedSender<Command>,
        by: Arc<str>,
    },
}

impl Slot {
    fn holder(&self) -> &str {
        match self {
            Slot::Reserved { by } | Slot::Connected { by, .. } => by,
        }
    }
}

struct Inner {
    config: HubConfig,
    caps: Limits,
    credentials: RwLock<Arc<CredentialSet>>,
    rigs: Mutex<HashMap<String, Slot>>,
    executions: Recent<ExecShared>,
    calibrations: Recent<CalibrationShared>,
    estop: AtomicBool,
    sessions: AtomicU64,
    journal: Journal,
    tracker: TaskTracker,
    cancel: CancellationToken,
}

/// The bridge's shared state (cheap to clone).
#[derive(Clone)]
pub struct Hub {
    inner: Arc<Inner>,
}

impl std::fmt::Debug for Hub {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Hub")
            .field("enabled", &self.enabled())
            .finish_non_exhaustive()
    }
}

impl Hub {
    /// Validates the configuration and opens the journal.
    pub async fn new(config: HubConfig) -> Result<Hub, HubStartError> {
        if config
            .token
            .as_ref()
            .is_some_and(|t| t.expose().len() < MIN_TOKEN_LEN)
        {
            return Err(HubStartError::WeakToken);
        }
        let credentials =
            Self::with_shared(&config, config.credentials.clone().unwrap_or_default())?;
        config.check_timing()?;
        // The caps' own safe set-point is unused; v_min is always valid.
        let caps = Limits::new(RigLimits {
            safe: config.caps.v_min,
            ..config.caps
        })?;
        let journal = Journal::open(config.journal.clone()).await?;
        let pruned = journal.prune(config.retention, unix_now()).await?;
        tracing::info!(
            max_age_s = config.retention.max_age.map(|a| a.as_secs()),
            max_bytes = config.retention.max_bytes,
            deleted = pruned.executions,
            frames_deleted_of = pruned.frames_of,
            bytes = pruned.bytes,
            "journal retention applied"
        );
        journal.keep_pruning(config.retention);
        Ok(Hub {
            inner: Arc::new(Inner {
                credentials: RwLock::new(Arc::new(credentials)),
                caps,
                config,
                rigs: Mutex::new(HashMap::new()),
                executions: Recent::new(),
                calibrations: Recent::new(),
                estop: AtomicBool::new(false),
                sessions: AtomicU64::new(0),
                journal,
                tracker: TaskTracker::new(),
                cancel: CancellationToken::new(),
            }),
        })
    }

    /// Whether any credential is configured.
    pub fn enabled(&self) -> bool {
        !self.credentials().is_empty()
    }

    fn credentials(&self) -> Arc<CredentialSet> {
        self.inner
            .credentials
            .read()
            .unwrap_or_else(|p| p.into_inner())
            .clone()
    }

    /// `set` with the configured shared token added.
    fn with_shared(
        config: &HubConfig,
        mut set: CredentialSet,
    ) -> Result<CredentialSet, CredentialsError> {
        if let Some(token) = &config.token {
            set.add_shared(token.expose().as_bytes())?;
        }
        Ok(set)
    }

    /// Replaces the credentials file's entries (the shared token, if
    /// configured, stays). Requests already authorised keep their
    /// credential; the rig sessions of a credential the new file revokes
    /// (gone, or with another token or role) end: a connected session
    /// aborts its execution and closes, one still saying hello is refused.
    /// Returns the numbers of operator and rig credentials now in force.
    pub fn reload_credentials(
        &self,
        file: CredentialSet,
    ) -> Result<(usize, usize), CredentialsError> {
        let set = Arc::new(Self::with_shared(&self.inner.config, file)?);
        let counts = set.counts();
        let old = std::mem::replace(
            &mut *self
                .inner
                .credentials
                .write()
                .unwrap_or_else(|p| p.into_inner()),
            set.clone(),
        );
        let revoked = old.revoked_in(&set);
        if !revoked.is_empty() {
            self.end_sessions_of(&revoked);
        }
        Ok(counts)
    }

    /// Ends the rig sessions held by the `revoked` credentials.
    fn end_sessions_of(&self, revoked: &[Arc<str>]) {
        lock(&self.inner.rigs).retain(|rig, slot| {
            if !revoked.iter().any(|r| **r == *slot.holder()) {
                return true;
            }
            tracing::warn!(
                rig,
                credential = slot.holder(),
                "credential revoked: its session ends"
            );
            match slot {
                Slot::Connected { commands, by, .. } => {
                    let _ = commands.send(Command::Revoke {
                        credential: by.clone(),
                    });
                    // The session removes its slot as it closes.
                    true
                }
                // Its activation finds the slot gone and refuses.
                Slot::Reserved { .. } => false,
            }
        });
    }

    /// The configuration.
    pub fn config(&self) -> &HubConfig {
        &self.inner.config
    }

    /// The journal.
    pub fn journal(&self) -> &Journal {
        &self.inner.journal
    }

    /// Tracks the sessions, so that shutdown waits for them (axum's graceful
    /// shutdown does not wait for upgraded connections, axum#3003).
    pub fn tracker(&self) -> &TaskTracker {
        &self.inner.tracker
    }

    /// Cancelled when the server shuts down.
    pub fn cancelled(&self) -> tokio_util::sync::WaitForCancellationFuture<'_> {
        self.inner.cancel.cancelled()
    }

    /// The credential of an `Authorization` header value (`Bearer TOKEN`),
    /// looked up by the token's hash in constant time.
    pub fn authorize(&self, header: Option<&[u8]>) -> Result<Credential, HubError> {
        let credentials = self.credentials();
        if credentials.is_empty() {
            return Err(HubError::Disabled);
        }
        let Some(value) = header else {
            return Err(HubError::Unauthorized {
                reason: "missing Authorization: Bearer token",
            });
        };
        let given = value
            .strip_prefix(b"Bearer ")
            .or_else(|| value.strip_prefix(b"bearer "))
            .ok_or(HubError::Unauthorized {
                reason: "the Authorization header must be `Bearer TOKEN`",
            })?;
        match credentials.lookup(given) {
            Some(c) if !given.is_empty() => Ok(c.clone()),
            _ => Err(HubError::Unauthorized {
                reason: "invalid bridge token",
            }),
        }
    }

    /// Whether the e-stop is latched.
    pub fn estopped(&self) -> bool {
        self.inner.estop.load(Ordering::SeqCst)
    }

    /// Reserves the rig's slot for a controller connecting with `by`: only
    /// the rig's own credential (or the shared token) may, and it must hold
    /// fewer than its most sessions.
    pub fn reserve(&self, rig: &str, by: &Credential) -> Result<Reservation, HubError> {
        if !valid_rig_id(rig) {
            return Err(HubError::invalid(
                "rig",
                format!("{rig:?} is not 1–64 of A–Z a–z 0–9 . _ -"),
            ));
        }
        // Before anything about the rig's state is told.
        by.require_rig(rig)?;
        let mut rigs = lock(&self.inner.rigs);
        if rigs.contains_key(rig) {
            return Err(HubError::RigConnected { rig: rig.into() });
        }
        let max = self.inner.config.max_sessions_per_credential;
        if rigs.values().filter(|s| s.holder() == by.id()).count() >= max {
            return Err(HubError::TooManySessions {
                id: by.id().to_string(),
                max,
            });
        }
        if rigs.len() >= self.inner.config.max_rigs {
            return Err(HubError::TooManyRigs {
                max: self.inner.config.max_rigs,
            });
        }
        rigs.insert(rig.to_string(), Slot::Reserved { by: by.shared_id() });
        Ok(Reservation {
            hub: self.clone(),
            rig: rig.to_string(),
            by: by.shared_id(),
            active: false,
        })
    }

    /// The executions.
    pub fn executions(&self) -> Runs<'_, ExecShared> {
        Runs::new(self, &self.inner.executions)
    }

    /// The calibration runs.
    pub fn calibrations(&self) -> Runs<'_, CalibrationShared> {
        Runs::new(self, &self.inner.calibrations)
    }

    /// Frees `rig`'s slot if session `session` still holds it.
    pub(super) fn release(&self, rig: &str, session: u64) {
        let mut rigs = lock(&self.inner.rigs);
        let ours = matches!(rigs.get(rig), Some(Slot::Connected { info, .. }) if lock(info).session == session);
        if ours {
            rigs.remove(rig);
        }
    }

    pub(super) fn rig(
        &self,
        rig: &str,
    ) -> Option<(Arc<Mutex<RigInfo>>, mpsc::UnboundedSender<Command>)> {
        match lock(&self.inner.rigs).get(rig) {
            Some(Slot::Connected { info, commands, .. }) => Some((info.clone(), commands.clone())),
            _ => None,
        }
    }

    /// E-stop pressed by `by`: latch, and tell every rig to drop to safe at once.
    pub fn estop(&self, reason: &str, by: &Credential) -> EstopResponse {
        self.inner.estop.store(true, Ordering::SeqCst);
        let mut rigs = Vec::new();
        let mut aborted = Vec::new();
        for (rig, slot) in lock(&self.inner.rigs).iter() {
            if let Slot::Connected { info, commands, .. } = slot {
                if let Some(id) = lock(info).execution {
                    aborted.push(id);
                }
                let estop = Command::Estop {
                    reason: reason.to_string(),
                    by: by.shared_id(),
                };
                if commands.send(estop).is_ok() {
                    rigs.push(rig.clone());
                }
            }
        }
        rigs.sort();
        aborted.sort_unstable();
        tracing::warn!(?rigs, ?aborted, credential = by.id(), "E-STOP: {reason}");
        EstopResponse {
            estop: true,
            rigs,
            aborted,
        }
    }

    /// Releases the e-stop latch (`by` is logged).
    pub fn reset_estop(&self, by: &Credential) {
        self.inner.estop.store(false, Ordering::SeqCst);
        tracing::warn!(credential = by.id(), "e-stop reset");
    }

    /// Rigs and the latch.
    pub fn status(&self) -> BridgeStatus {
        let mut rigs: Vec<RigStatus> = lock(&self.inner.rigs)
            .iter()
            .filter_map(|(rig, slot)| match slot {
                Slot::Connected { info, .. } => {
                    let i = lock(info);
                    Some(RigStatus {
                        rig: rig.clone(),
                        session: i.session,
                        connected: i.connected,
                        limits: *i.limits.raw(),
                        sink: i.sink.clone(),
                        setpoint: i.setpoint,
                        state: i.state,
                        execution: i.execution,
                        telemetry: i.telemetry,
                    })
                }
                Slot::Reserved { .. } => None,
            })
            .collect();
        rigs.sort_by(|a, b| a.rig.cmp(&b.rig));
        BridgeStatus {
            estop: self.estopped(),
            rigs,
        }
    }

    /// Shutdown: sessions abort their executions and close; waits for them
    /// (at most 5 s), then for the journal's queue.
    pub async fn shutdown(&self) {
        self.inner.cancel.cancel();
        self.inner.tracker.close();
        if tokio::time::timeout(Duration::from_secs(5), self.inner.tracker.wait())
            .await
            .is_err()
        {
            tracing::error!("bridge sessions did not end within 5 s of shutdown");
        }
        if let Err(e) = self.inner.journal.flush().await {
            tracing::error!("journal flush at shutdown failed: {e}");
        }
    }
}

/// A reserved rig slot; released on drop unless activated.
#[derive(Debug)]
pub struct Reservation {
    hub: Hub,
    rig: String,
    by: Arc<str>,
    active: bool,
}

impl Reservation {
    /// The rig id.
    pub fn rig(&self) -> &str {
        &self.rig
    }

    /// Validates the hello and turns the reservation into a session.
    /// On error the slot is released (when the reservation drops).
    pub fn activate(
        mut self,
        hello: &Hello,
    ) -> Result<(SessionCore, mpsc::UnboundedReceiver<Command>, Welcome), String> {
        if hello.protocol != PROTOCOL_VERSION {
            return Err(format!(
                "protocol {} not supported (server speaks {PROTOCOL_VERSION})",
                hello.protocol
            ));
        }
        let limits = self
            .hub
            .inner
            .caps
            .intersect(&hello.limits)
            .map_err(|e| format!("invalid limits: {e}"))?;
        if !(1..=60_000).contains(&hello.watchdog_ms) {
            return Err(format!(
                "watchdog_ms {} is outside 1..60000",
                hello.watchdog_ms
            ));
        }
        let setpoint = limits
            .check("setpoint", &hello.setpoint)
            .map(|()| hello.setpoint)
            .map_err(|e| e.to_string())?;
        let session = self.hub.inner.sessions.fetch_add(1, Ordering::SeqCst) + 1;
        let info = Arc::new(Mutex::new(RigInfo {
            session,
            connected: unix_now(),
            limits,
            sink: hello.sink.chars().take(32).collect(),
            watchdog_ms: hello.watchdog_ms,
            setpoint,
            state: LinkState::Idle,
            telemetry: None,
            busy: false,
            execution: None,
            calibration: None,
        }));
        let (tx, rx) = mpsc::unbounded_channel();
        {
            let mut rigs = lock(&self.hub.inner.rigs);
            // The slot is gone if the credential was revoked since.
            if !matches!(rigs.get(&self.rig), Some(Slot::Reserved { by }) if *by == self.by) {
                return Err(format!("credential {:?} revoked", &*self.by));
            }
            rigs.insert(
                self.rig.clone(),
                Slot::Connected {
                    info: info.clone(),
                    commands: tx,
                    by: self.by.clone(),
                },
            );
        }
        self.active = true;
        let config = &self.hub.inner.config;
        let welcome = Welcome {
            protocol: PROTOCOL_VERSION,
            rig: self.rig.clone(),
            session,
            heartbeat_ms: config.heartbeat.as_millis() as u64,
            timeout_ms: config.timeout.as_millis() as u64,
            limits: *limits.raw(),
        };
        let core = SessionCore::new(
            self.hub.clone(),
            std::mem::take(&mut self.rig),
            session,
            info,
            self.by.clone(),
        );
        Ok((core, rx, welcome))
    }
}

impl Drop for Reservation {
    fn drop(&mut self) {
        if !self.active {
            let mut rigs = lock(&self.hub.inner.rigs);
            if matches!(rigs.get(&self.rig), Some(Slot::Reserved { .. })) {
                rigs.remove(&self.rig);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bridge::server::hub::testing::{
        TOKEN, by, connected, hello, hub, request, sha256_hex,
    };
    use crate::http::error::status_of;
    use musculoplan_api::bridge::{ExecutionState, ServerMessage};
    use tokio::time::Instant;

    #[tokio::test]
    async fn rig_slots_are_bounded_and_freed_on_disconnect() {
        let h = Hub::new(HubConfig {
            token: Some(TOKEN.into()),
            max_rigs: 2,
            ..HubConfig::default()
        })
        .await
        .unwrap();
        let (mut first, _rx) = connected(&h, "rig-a").await;
        let pending = h.reserve("rig-b", &by(&h)).unwrap();
        // Connected or still connecting, both slots are taken.
        let Err(err) = h.reserve("rig-c", &by(&h)) else {
            panic!("a third rig must be refused")
        };
        assert!(matches!(err, HubError::TooManyRigs { max: 2 }), "{err:?}");
        assert_eq!(
            (
                status_of(err.code()).as_u16(),
                err.code().as_str(),
                err.field()
            ),
            (503, "too_many_rigs", Some("rig"))
        );
        // A reservation that never says hello gives its slot back ...
        drop(pending);
        let (_second, _rx2) = connected(&h, "rig-c").await;
        assert!(matches!(
            h.reserve("rig-d", &by(&h)),
            Err(HubError::TooManyRigs { .. })
        ));
        // ... and so does a session that ends.
        first.on_disconnect("test");
        assert!(h.reserve("rig-d", &by(&h)).is_ok());
    }

    #[tokio::test]
    async fn authorization_is_required_and_checked() {
        let disabled = Hub::new(HubConfig::default()).await.unwrap();
        assert!(matches!(
            disabled.authorize(Some(b"Bearer x")),
            Err(HubError::Disabled)
        ));
        assert!(!disabled.enabled());
        let h = hub().await;
        assert!(matches!(
            h.authorize(None),
            Err(HubError::Unauthorized { .. })
        ));
        assert!(matches!(
            h.authorize(Some(b"Bearer wrong-token-000000")),
            Err(HubError::Unauthorized { .. })
        ));
        assert!(matches!(
            h.authorize(Some(format!("Basic {TOKEN}").as_bytes())),
            Err(HubError::Unauthorized { .. })
        ));
        assert!(matches!(
            h.authorize(Some(format!("Bearer {TOKEN}x").as_bytes())),
            Err(HubError::Unauthorized { .. })
        ));
        assert!(
            h.authorize(Some(format!("Bearer {TOKEN}").as_bytes()))
                .is_ok()
        );
        assert!(matches!(
            Hub::new(HubConfig {
                token: Some("short".into()),
                ..HubConfig::default()
            })
            .await,
            Err(HubStartError::WeakToken)
        ));
    }

    #[tokio::test]
    async fn a_revoked_rig_credential_ends_its_session_and_refuses_its_hello() {
        use crate::bridge::server::credentials::CredentialSet;
        let entry = |kind: &str, id: &str, token: &str| {
            format!(
                "[[{kind}]]\nid = \"{id}\"\ntoken_sha256 = \"{}\"\n",
                sha256_hex(token)
            )
        };
        let (op, arm, spare) = (
            entry("operator", "op", "operator-token-0123"),
            entry("rig", "arm", "arm-token-0123456789"),
            entry("rig", "spare", "spare-token-0123456"),
        );
        let h = Hub::new(HubConfig {
            credentials: Some(CredentialSet::parse(&format!("{op}{arm}{spare}")).unwrap()),
            ..HubConfig::default()
        })
        .await
        .unwrap();
        let who = |t: &str| h.authorize(Some(format!("Bearer {t}").as_bytes())).unwrap();
        let operator = who("operator-token-0123");
        let (mut core, mut rx, _) = h
            .reserve("arm", &who("arm-token-0123456789"))
            .unwrap()
            .activate(&hello())
            .unwrap();
        // "spare" has passed the upgrade but not yet said hello.
        let saying_hello = h.reserve("spare", &who("spare-token-0123456")).unwrap();
        let st = h
            .executions()
            .start(&request("arm"), [50.0; 6], "{}".into(), &operator)
            .await
            .unwrap();
        let t0 = Instant::now();
        core.on_command(rx.try_recv().unwrap(), t0);
        assert!(!core.on_tick(t0, t0).messages.is_empty());

        // The new file rotates arm's token and drops spare; op is unchanged.
        let rotated = entry("rig", "arm", "arm-token-rotated-0123");
        h.reload_credentials(CredentialSet::parse(&format!("{op}{rotated}")).unwrap())
            .unwrap();
        let revoke = rx.try_recv().unwrap();
        assert!(matches!(&revoke, Command::Revoke { credential } if &**credential == "arm"));
        let r = core.on_command(revoke, t0);
        let reason = "credential \"arm\" revoked".to_string();
        assert_eq!(
            r.messages,
            vec![SessionCore::notice(
                st.id,
                ExecutionState::Aborted,
                Some(reason.clone())
            )]
        );
        assert_eq!(r.close, Some(reason));
        assert_eq!(
            h.executions().get(st.id).await.unwrap().state,
            ExecutionState::Aborted
        );
        assert_eq!(
            saying_hello.activate(&hello()).unwrap_err(),
            "credential \"spare\" revoked"
        );
        // The operator's credential was kept as it was: it still works,
        // and nothing else was ended.
        assert!(rx.try_recv().is_err());
        assert_eq!(who("operator-token-0123").id(), "op");
    }

    #[tokio::test]
    async fn rig_sessions_need_the_rigs_own_credential_and_are_bounded_per_credential() {
        use crate::bridge::server::credentials::CredentialSet;
        let file = format!(
            "[[operator]]\nid = \"op\"\ntoken_sha256 = \"{}\"\n[[rig]]\nid = \"arm\"\ntoken_sha256 = \"{}\"\n",
            sha256_hex("operator-token-0123"),
            sha256_hex("arm-token-0123456789")
        );
        let h = Hub::new(HubConfig {
            token: Some(TOKEN.into()),
            credentials: Some(CredentialSet::parse(&file).unwrap()),
            max_sessions_per_credential: 2,
            ..HubConfig::default()
        })
        .await
        .unwrap();
        let who = |t: &str| h.authorize(Some(format!("Bearer {t}").as_bytes())).unwrap();
        let (op, arm, shared) = (
            who("operator-token-0123"),
            who("arm-token-0123456789"),
            by(&h),
        );
        assert_eq!(
            (op.id(), arm.id(), shared.id()),
            ("op", "arm", "shared-token")
        );
        // Refused before the rig's state is looked at, with the field.
        for (cred, rig) in [(&op, "arm"), (&arm, "other")] {
            let e = h.reserve(rig, cred).unwrap_err();
            assert_eq!(
                (status_of(e.code()).as_u16(), e.code().as_str(), e.field()),
                (403, "forbidden", Some("rig"))
            );
        }
        let own = h.reserve("arm", &arm).unwrap();
        assert!(matches!(
            h.reserve("arm", &arm),
            Err(HubError::RigConnected { .. })
        ));
        // The shared token opens any rig, up to its bound (reservations count).
        let a = h.reserve("a", &shared).unwrap();
        let _b = h.reserve("b", &shared).unwrap();
        let e = h.reserve("c", &shared).unwrap_err();
        assert_eq!(
            (status_of(e.code()).as_u16(), e.to_string()),
            (
                429,
                "credential \"shared-token\" already holds 2 rig sessions, its limit".into()
            )
        );
        drop(a);
        assert!(h.reserve("c", &shared).is_ok());
        drop(own);
        // A reload replaces the file's credentials; the shared token stays.
        assert_eq!(
            h.reload_credentials(CredentialSet::default()).unwrap(),
            (0, 0)
        );
        assert!(h.authorize(Some(b"Bearer arm-token-0123456789")).is_err());
        assert!(
            h.authorize(Some(format!("Bearer {TOKEN}").as_bytes()))
                .is_ok()
        );
        assert!(matches!(
            h.authorize(Some(b"Bearer ")),
            Err(HubError::Unauthorized { .. })
        ));
    }

    #[tokio::test]
    async fn one_session_per_rig_and_bad_hellos_free_the_slot() {
        let h = hub().await;
        let r = h.reserve("rig-1", &by(&h)).unwrap();
        assert!(matches!(
            h.reserve("rig-1", &by(&h)),
            Err(HubError::RigConnected { .. })
        ));
        drop(r);
        let mut bad = hello();
        bad.protocol = 99;
        assert!(h.reserve("rig-1", &by(&h)).unwrap().activate(&bad).is_err());
        let mut bad = hello();
        bad.setpoint[0] = 300.0;
        assert!(
            h.reserve("rig-1", &by(&h))
                .unwrap()
                .activate(&bad)
                .unwrap_err()
                .contains("setpoint")
        );
        let mut bad = hello();
        bad.limits.v_min[1] = 300.0;
        assert!(h.reserve("rig-1", &by(&h)).unwrap().activate(&bad).is_err());
        let (mut core, _rx) = connected(&h, "rig-1").await;
        assert!(matches!(
            h.reserve("rig-1", &by(&h)),
            Err(HubError::RigConnected { .. })
        ));
        assert_eq!(h.status().rigs.len(), 1);
        core.on_disconnect("test");
        assert!(h.reserve("rig-1", &by(&h)).is_ok());
        assert!(matches!(
            h.reserve("bad id!", &by(&h)),
            Err(HubError::Invalid { .. })
        ));
    }

    #[tokio::test]
    async fn estop_aborts_everything_latches_and_resets() {
        let h = hub().await;
        let (mut a, mut rx_a) = connected(&h, "a").await;
        let (mut b, mut rx_b) = connected(&h, "b").await;
        let st = h
            .executions()
            .start(&request("a"), [50.0; 6], "{}".into(), &by(&h))
            .await
            .unwrap();
        let t0 = Instant::now();
        a.on_command(rx_a.try_recv().unwrap(), t0);
        a.on_tick(t0, t0);
        let resp = h.estop("operator", &by(&h));
        assert_eq!(
            (resp.rigs.clone(), resp.aborted.clone()),
            (vec!["a".to_string(), "b".to_string()], vec![st.id])
        );
        let ra = a.on_command(rx_a.try_recv().unwrap(), t0);
        assert!(matches!(&ra.messages[0], ServerMessage::Estop(e) if e.reason == "operator"));
        assert!(
            matches!(&ra.messages[1], ServerMessage::Execution(n) if n.state == ExecutionState::Aborted)
        );
        let rb = b.on_command(rx_b.try_recv().unwrap(), t0);
        assert_eq!(rb.messages.len(), 1, "idle rig gets the e-stop only");
        assert_eq!(
            h.executions().get(st.id).await.unwrap().state,
            ExecutionState::Aborted
        );
        assert!(matches!(
            h.executions()
                .start(&request("a"), [1.0; 6], "{}".into(), &by(&h))
                .await,
            Err(HubError::Estopped)
        ));
        h.reset_estop(&by(&h));
        assert!(
            h.executions()
                .start(&request("a"), [1.0; 6], "{}".into(), &by(&h))
                .await
                .is_ok()
        );
    }
}
