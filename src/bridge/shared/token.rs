//! The bridge's bearer token as a type that cannot be printed by accident.
//!
//! The token authenticates whoever may move the rig's motors, so it must not
//! end up in a log line or a panic message through a `{:?}` of the structs
//! that carry it (`ServeArgs`, `BridgeArgs`, the client and hub
//! configurations). `Debug` shows only its length; the bytes are reached
//! through [`Token::expose`], at the two places that need them (the
//! constant-time comparison in `hub`, the `Authorization` header in `client`).

use std::fmt;

/// A bearer token. `Debug` never shows its value.
#[derive(Clone, PartialEq, Eq)]
pub struct Token(String);

impl Token {
    /// The token's text, for authentication only.
    pub fn expose(&self) -> &str {
        &self.0
    }
}

impl fmt::Debug for Token {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Token(<redacted, {} bytes>)", self.0.len())
    }
}

impl From<String> for Token {
    fn from(s: String) -> Self {
        Token(s)
    }
}

impl From<&str> for Token {
    fn from(s: &str) -> Self {
        Token(s.to_owned())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn debug_shows_the_length_never_the_value() {
        let t = Token::from("correct-horse-battery-staple");
        let shown = format!("{t:?} {:?}", Some(t.clone()));
        assert!(!shown.contains("horse"), "{shown}");
        assert!(shown.contains("28 bytes"), "{shown}");
        assert_eq!(t.expose(), "correct-horse-battery-staple");
    }
}
