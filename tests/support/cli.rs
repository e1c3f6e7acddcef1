//! The binary on the command line. Included with
//! `#[path = "support/cli.rs"] mod cli;` (it needs no server, so the lean
//! build's tests use it too).

use std::io::Write;
use std::process::{Command, Stdio};

use serde_json::Value;

/// Runs `musculoplan ARGS` with `stdin`, returning (exit code, stdout JSON):
/// a response or the error object, never anything else.
pub fn run(args: &[&str], stdin: &str) -> (i32, Value) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_musculoplan"))
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn musculoplan");
    child
        .stdin
        .take()
        .unwrap()
        .write_all(stdin.as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    let value =
        serde_json::from_str(&text).unwrap_or_else(|e| panic!("stdout is not JSON ({e}): {text}"));
    (out.status.code().unwrap_or(-1), value)
}
