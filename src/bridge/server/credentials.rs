//! Who may do what on the motor bridge: the credentials file, the lookup
//! of a presented bearer token, and the role checks. Free of I/O (the file
//! is read, and re-read on SIGHUP, by `crate::http`; the HTTP glue is
//! `crate::http::bridge::auth`).
//!
//! A credentials file (TOML) names operators and rigs, each with the
//! SHA-256 of its token in hex (`printf %s "$TOKEN" | sha256sum`), so the
//! file holds no secret:
//!
//! ```toml
//! [[operator]]
//! id = "alice"
//! token_sha256 = "…64 hex digits…"
//!
//! [[rig]]
//! id = "lab-arm-1"          # the rig id this credential may open
//! token_sha256 = "…"
//! ```
//!
//! - an **operator** starts, stops and lists executions and calibrations,
//!   reads the bridge status and resets the e-stop; it cannot open a rig's
//!   session (a leaked operator token cannot impersonate a controller);
//! - a **rig** credential opens only its own rig's session
//!   (`/v1/bridge?rig=ID`, the entry's `id`), so a rig id cannot be taken
//!   over without that rig's token, connected or not;
//! - the single `MUSCULOPLAN_BRIDGE_TOKEN` is one credential with every
//!   role ([`SHARED_ID`]), for labs that have not split their token yet;
//! - every valid credential may press the e-stop.
//!
//! A presented token is hashed and compared with every entry in constant
//! time: how long a lookup takes says nothing about which entry (if any)
//! matched, or how much of a hash did.

use std::fmt;
use std::sync::Arc;

use sha2::{Digest, Sha256};
use subtle::{ConditionallySelectable, ConstantTimeEq};

use crate::bridge::shared::rig_id::valid_rig_id;

/// The credential id of the single shared token (`MUSCULOPLAN_BRIDGE_TOKEN`).
pub const SHARED_ID: &str = "shared-token";

/// What a credential may do.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Scope {
    /// Executions, calibrations, status, e-stop and its reset; no rig session.
    Operator,
    /// The session of this one rig, and the e-stop.
    Rig(String),
    /// The shared token: every role.
    Shared,
}

/// An authenticated credential: its id and what it may do. It carries no
/// secret, so it may be logged and journalled.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Credential {
    id: Arc<str>,
    scope: Scope,
}

/// A role check that failed (403: the credential is valid, the action is
/// not its to take).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum Denied {
    /// A rig credential asked for an operator's action.
    #[error("credential {id:?} is a rig credential: this route needs an operator credential")]
    NotOperator {
        /// The credential.
        id: String,
    },
    /// An operator credential asked to open a rig session.
    #[error(
        "credential {id:?} is an operator credential: a rig session needs that rig's credential"
    )]
    NotRig {
        /// The credential.
        id: String,
    },
    /// A rig credential asked to open another rig's session.
    #[error("credential {id:?} may open rig {own:?} only, not {rig:?}")]
    OtherRig {
        /// The credential.
        id: String,
        /// The rig it may open.
        own: String,
        /// The rig it asked for.
        rig: String,
    },
}

impl Credential {
    fn new(id: &str, scope: Scope) -> Credential {
        Credential {
            id: id.into(),
            scope,
        }
    }

    /// The id, as the journal and the log record it.
    pub fn id(&self) -> &str {
        &self.id
    }

    /// The id, cheap to clone into a session or a journal record.
    pub fn shared_id(&self) -> Arc<str> {
        self.id.clone()
    }

    /// What it may do.
    pub fn scope(&self) -> &Scope {
        &self.scope
    }

    /// Ok for an operator (or the shared token).
    pub fn require_operator(&self) -> Result<(), Denied> {
        match self.scope {
            Scope::Operator | Scope::Shared => Ok(()),
            Scope::Rig(_) => Err(Denied::NotOperator {
                id: self.id.to_string(),
            }),
        }
    }

    /// Ok for `rig`'s own credential (or the shared token).
    pub fn require_rig(&self, rig: &str) -> Result<(), Denied> {
        match &self.scope {
            Scope::Shared => Ok(()),
            Scope::Rig(own) if own == rig => Ok(()),
            Scope::Rig(own) => Err(Denied::OtherRig {
                id: self.id.to_string(),
                own: own.clone(),
                rig: rig.to_string(),
            }),
            Scope::Operator => Err(Denied::NotRig {
                id: self.id.to_string(),
            }),
        }
    }
}

/// A credentials file that cannot be used (the message names the entry and
/// the field).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("credentials: {0}")]
pub struct CredentialsError(String);

impl CredentialsError {
    /// An error about the credentials as a whole (an unreadable file).
    pub fn new(message: impl Into<String>) -> Self {
        CredentialsError(message.into())
    }
}

#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct FileEntry {
    id: String,
    token_sha256: String,
}

#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    #[serde(default)]
    operator: Vec<FileEntry>,
    #[serde(default)]
    rig: Vec<FileEntry>,
}

#[derive(Clone)]
struct Entry {
    credential: Credential,
    hash: [u8; 32],
}

/// The credentials the bridge accepts. `Debug` shows the ids, never a hash.
#[derive(Clone, Default)]
pub struct CredentialSet {
    entries: Vec<Entry>,
}

impl fmt::Debug for CredentialSet {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_list()
            .entries(self.entries.iter().map(|e| &e.credential))
            .finish()
    }
}

fn sha256(token: &[u8]) -> [u8; 32] {
    Sha256::digest(token).into()
}

fn parse_hash(field: &str, hex: &str) -> Result<[u8; 32], CredentialsError> {
    let bad = |why: &str| CredentialsError(format!("{field}: {why}"));
    let hex = hex.trim();
    if hex.len() != 64 {
        return Err(bad(&format!(
            "{} characters, not the 64 hex digits of a SHA-256 (printf %s \"$TOKEN\" | sha256sum)",
            hex.len()
        )));
    }
    if !hex.bytes().all(|b| b.is_ascii_hexdigit()) {
        return Err(bad("not hex"));
    }
    let mut out = [0u8; 32];
    for (i, pair) in hex.as_bytes().chunks_exact(2).enumerate() {
        let digit = |b: u8| (b as char).to_digit(16).unwrap_or(0) as u8;
        out[i] = digit(pair[0]) << 4 | digit(pair[1]);
    }
    if out == sha256(b"") {
        return Err(bad("the hash of the empty token"));
    }
    Ok(out)
}

impl CredentialSet {
    /// Parses a credentials file. Ids are rig-id-like (1–64 of
    /// `A–Z a–z 0–9 . _ -`) and unique across the file; no two entries may
    /// share a token; [`SHARED_ID`] is reserved; an empty file is refused
    /// (it would lock everyone out).
    pub fn parse(text: &str) -> Result<CredentialSet, CredentialsError> {
        let file: File = toml::from_str(text).map_err(|e| CredentialsError(e.to_string()))?;
        let mut set = CredentialSet::default();
        let entries = file
            .operator
            .iter()
            .enumerate()
            .map(|(i, e)| ("operator", i, e))
            .chain(file.rig.iter().enumerate().map(|(i, e)| ("rig", i, e)));
        for (kind, i, e) in entries {
            let at = format!("{kind}[{i}]");
            if !valid_rig_id(&e.id) {
                return Err(CredentialsError(format!(
                    "{at}.id: {:?} is not 1–64 of A–Z a–z 0–9 . _ -",
                    e.id
                )));
            }
            if e.id == SHARED_ID {
                return Err(CredentialsError(format!(
                    "{at}.id: {SHARED_ID:?} is reserved for MUSCULOPLAN_BRIDGE_TOKEN"
                )));
            }
            let scope = match kind {
                "operator" => Scope::Operator,
                _ => Scope::Rig(e.id.clone()),
            };
            let hash = parse_hash(&format!("{at}.token_sha256"), &e.token_sha256)?;
            set.insert(&at, Credential::new(&e.id, scope), hash)?;
        }
        if set.entries.is_empty() {
            return Err(CredentialsError(
                "no [[operator]] or [[rig]] entry: the file would lock everyone out".into(),
            ));
        }
        Ok(set)
    }

    /// Adds the shared token as the credential [`SHARED_ID`] with every role.
    pub fn add_shared(&mut self, token: &[u8]) -> Result<(), CredentialsError> {
        self.insert(
            "MUSCULOPLAN_BRIDGE_TOKEN",
            Credential::new(SHARED_ID, Scope::Shared),
            sha256(token),
        )
    }

    fn insert(
        &mut self,
        at: &str,
        credential: Credential,
        hash: [u8; 32],
    ) -> Result<(), CredentialsError> {
        if self
            .entries
            .iter()
            .any(|e| e.credential.id == credential.id)
        {
            return Err(CredentialsError(format!(
                "{at}.id: {:?} appears twice",
                credential.id()
            )));
        }
        if let Some(twin) = self.entries.iter().find(|e| e.hash == hash) {
            return Err(CredentialsError(format!(
                "{at}: the same token as {:?} (one token, one credential)",
                twin.credential.id()
            )));
        }
        self.entries.push(Entry { credential, hash });
        Ok(())
    }

    /// The credential whose token this is. Every entry is compared, in
    /// constant time, whatever matches.
    pub fn lookup(&self, token: &[u8]) -> Option<&Credential> {
        let hash = sha256(token);
        let mut found = u64::MAX;
        for (i, e) in self.entries.iter().enumerate() {
            found.conditional_assign(&(i as u64), e.hash.ct_eq(&hash));
        }
        usize::try_from(found)
            .ok()
            .and_then(|i| self.entries.get(i))
            .map(|e| &e.credential)
    }

    /// The ids of this set's credentials that `newer` no longer grants as
    /// they were: gone, or with another token or role. Their holders'
    /// sessions end when `newer` takes over.
    pub fn revoked_in(&self, newer: &CredentialSet) -> Vec<Arc<str>> {
        self.entries
            .iter()
            .filter(|e| {
                !newer
                    .entries
                    .iter()
                    .any(|n| n.credential == e.credential && n.hash == e.hash)
            })
            .map(|e| e.credential.id.clone())
            .collect()
    }

    /// Number of credentials.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// Whether there is none.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// Operator and rig credentials (the shared token counts as neither).
    pub fn counts(&self) -> (usize, usize) {
        self.entries
            .iter()
            .fold((0, 0), |(o, r), e| match e.credential.scope {
                Scope::Operator => (o + 1, r),
                Scope::Rig(_) => (o, r + 1),
                Scope::Shared => (o, r),
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hex(token: &str) -> String {
        sha256(token.as_bytes())
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect()
    }

    fn file() -> String {
        format!(
            "[[operator]]\nid = \"alice\"\ntoken_sha256 = \"{}\"\n\n\
             [[rig]]\nid = \"arm-1\"\ntoken_sha256 = \"{}\"\n\n\
             [[rig]]\nid = \"arm-2\"\ntoken_sha256 = \"{}\"\n",
            hex("alice-token-0123456789"),
            hex("arm-1-token-0123456789"),
            hex("arm-2-token-0123456789").to_uppercase(),
        )
    }

    #[test]
    fn a_credential_gone_or_with_another_token_or_role_is_revoked() {
        let old = CredentialSet::parse(&file()).unwrap();
        assert!(old.revoked_in(&old).is_empty());
        // arm-1 keeps its token; arm-2's is rotated; alice becomes a rig
        // credential (another role); nobody else is left.
        let newer = CredentialSet::parse(&format!(
            "[[rig]]\nid = \"arm-1\"\ntoken_sha256 = \"{}\"\n\
             [[rig]]\nid = \"arm-2\"\ntoken_sha256 = \"{}\"\n\
             [[rig]]\nid = \"alice\"\ntoken_sha256 = \"{}\"\n",
            hex("arm-1-token-0123456789"),
            hex("arm-2-token-rotated-0123"),
            hex("alice-token-0123456789"),
        ))
        .unwrap();
        let revoked = old.revoked_in(&newer);
        let ids: Vec<&str> = revoked.iter().map(|id| &**id).collect();
        assert_eq!(ids, ["alice", "arm-2"]);
    }

    #[test]
    fn tokens_map_to_their_credentials_and_roles() {
        let set = CredentialSet::parse(&file()).unwrap();
        assert_eq!((set.len(), set.counts()), (3, (1, 2)));
        let alice = set.lookup(b"alice-token-0123456789").unwrap();
        assert_eq!((alice.id(), alice.scope()), ("alice", &Scope::Operator));
        assert_eq!(alice.require_operator(), Ok(()));
        assert_eq!(
            alice.require_rig("arm-1").unwrap_err().to_string(),
            "credential \"alice\" is an operator credential: a rig session needs that rig's credential"
        );
        // Upper-case hex is accepted.
        let arm2 = set.lookup(b"arm-2-token-0123456789").unwrap();
        assert_eq!(arm2.require_rig("arm-2"), Ok(()));
        assert_eq!(
            arm2.require_rig("arm-1"),
            Err(Denied::OtherRig {
                id: "arm-2".into(),
                own: "arm-2".into(),
                rig: "arm-1".into()
            })
        );
        assert!(matches!(
            arm2.require_operator(),
            Err(Denied::NotOperator { .. })
        ));
        assert!(set.lookup(b"arm-2-token-012345678").is_none());
        assert!(set.lookup(b"").is_none());
    }

    #[test]
    fn the_shared_token_has_every_role() {
        let mut set = CredentialSet::default();
        set.add_shared(b"shared-token-0123456789").unwrap();
        let c = set.lookup(b"shared-token-0123456789").unwrap();
        assert_eq!(c.id(), SHARED_ID);
        assert_eq!(c.require_operator(), Ok(()));
        assert_eq!(c.require_rig("any-rig"), Ok(()));
        assert_eq!(set.counts(), (0, 0));
        // Alongside a file, but not with a token one of its entries has.
        let mut set = CredentialSet::parse(&file()).unwrap();
        let e = set.add_shared(b"alice-token-0123456789").unwrap_err();
        assert!(e.to_string().contains("the same token as \"alice\""), "{e}");
    }

    #[test]
    fn bad_files_are_refused_naming_the_entry() {
        let h = hex("some-token-0123456789");
        let h2 = hex("other-token-0123456789");
        for (text, expect) in [
            ("", "no [[operator]] or [[rig]] entry"),
            ("[[operator]]\nid = \"a\"\n", "missing field `token_sha256`"),
            (
                &format!("[[rig]]\nid = \"a\"\ntoken_sha256 = \"{h}\"\ntoken = \"x\"\n"),
                "unknown field `token`",
            ),
            (
                &format!("[[rigs]]\nid = \"a\"\ntoken_sha256 = \"{h}\"\n"),
                "unknown field `rigs`",
            ),
            (
                "[[rig]]\nid = \"a\"\ntoken_sha256 = \"abc\"\n",
                "rig[0].token_sha256: 3 characters",
            ),
            (
                &format!(
                    "[[rig]]\nid = \"a\"\ntoken_sha256 = \"{}\"\n",
                    "g".repeat(64)
                ),
                "rig[0].token_sha256: not hex",
            ),
            (
                &format!("[[rig]]\nid = \"a\"\ntoken_sha256 = \"{}\"\n", hex("")),
                "rig[0].token_sha256: the hash of the empty token",
            ),
            (
                &format!("[[operator]]\nid = \"lab arm\"\ntoken_sha256 = \"{h}\"\n"),
                "operator[0].id: \"lab arm\" is not",
            ),
            (
                &format!("[[operator]]\nid = \"shared-token\"\ntoken_sha256 = \"{h}\"\n"),
                "operator[0].id: \"shared-token\" is reserved",
            ),
            (
                &format!(
                    "[[operator]]\nid = \"a\"\ntoken_sha256 = \"{h}\"\n[[rig]]\nid = \"a\"\ntoken_sha256 = \"{h2}\"\n"
                ),
                "rig[0].id: \"a\" appears twice",
            ),
            (
                &format!(
                    "[[rig]]\nid = \"a\"\ntoken_sha256 = \"{h}\"\n[[rig]]\nid = \"b\"\ntoken_sha256 = \"{h}\"\n"
                ),
                "rig[1]: the same token as \"a\"",
            ),
        ] {
            let e = CredentialSet::parse(text).unwrap_err().to_string();
            assert!(e.contains(expect), "{text:?}: {e}");
        }
    }

    #[test]
    fn debug_shows_ids_never_hashes() {
        let set = CredentialSet::parse(&file()).unwrap();
        let shown = format!("{set:?}");
        assert!(
            shown.contains("alice") && shown.contains("arm-2"),
            "{shown}"
        );
        assert!(!shown.contains(&hex("alice-token-0123456789")), "{shown}");
    }
}
