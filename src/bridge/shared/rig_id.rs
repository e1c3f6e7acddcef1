//! Rig ids: the controller checks its `--rig`, the server the rigs its
//! credentials name and the sessions that connect, by the same rule.

/// Rig ids: 1–64 of `A–Z a–z 0–9 . _ -` (they travel in a URL and a log).
pub const MAX_RIG_ID: usize = 64;

/// Checks a rig id.
pub fn valid_rig_id(id: &str) -> bool {
    !id.is_empty()
        && id.len() <= MAX_RIG_ID
        && id
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'.' || b == b'_' || b == b'-')
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ids_are_short_url_safe_words() {
        assert!(valid_rig_id("arm-1.left_2"));
        assert!(valid_rig_id(&"a".repeat(MAX_RIG_ID)));
        assert!(!valid_rig_id(""));
        assert!(!valid_rig_id(&"a".repeat(MAX_RIG_ID + 1)));
        assert!(!valid_rig_id("arm 1"));
        assert!(!valid_rig_id("arm/1"));
        assert!(!valid_rig_id("bras-é"));
    }
}
