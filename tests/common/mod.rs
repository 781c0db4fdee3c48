//! Helpers shared by the tests that run the readers of our recordings.

use std::path::PathBuf;

/// Bytes of a child's output as text.
pub fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// The `rerun` command (pip package rerun-sdk): where `pip install --user`
/// puts it, or on the PATH.
pub fn rerun() -> PathBuf {
    let user = std::env::var("HOME").map(|h| PathBuf::from(h).join(".local/bin/rerun"));
    match user {
        Ok(p) if p.exists() => p,
        _ => PathBuf::from("rerun"),
    }
}
