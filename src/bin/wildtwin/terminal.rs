//! What the command line prints for the user: text and JSON on stdout (a
//! failed write an error, not a panic), counted nouns, and commands the
//! user can paste.

use anyhow::Result;
use std::path::Path;

/// `println!` that is an error (exit status 1) when stdout cannot be
/// written (a full disk, a closed file), instead of a panic; a closed pipe
/// ends the program quietly (SIGPIPE: `restore_default_sigpipe` in main).
macro_rules! say {
    ($($arg:tt)*) => {
        $crate::print_text(&format!("{}\n", format_args!($($arg)*)))?
    };
}

/// Print `text` on stdout; a failed write (a full disk, a closed file) is
/// an error of its own (exit status 1), not a panic.
pub fn print_text(text: &str) -> Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes())
        .and_then(|()| out.flush())
        .map_err(|e| anyhow::anyhow!("writing to standard output: {e}"))
}

/// Print `value` as pretty JSON on stdout, as [`print_text`].
pub fn print_json(value: &impl serde::Serialize) -> Result<()> {
    print_text(&format!("{}\n", serde_json::to_string_pretty(value)?))
}

/// How the user runs this program again: `wildtwin` when that name on the
/// PATH is this program, else its path (relative to the working folder
/// when inside it, as `target/release/wildtwin` after `cargo build
/// --release`), so that a command printed for the user works as printed.
pub fn own_command() -> String {
    let Ok(exe) = std::env::current_exe().and_then(|p| p.canonicalize()) else {
        return "wildtwin".into();
    };
    let on_path = std::env::var_os("PATH").is_some_and(|paths| {
        std::env::split_paths(&paths).any(|d| d.join("wildtwin").canonicalize().is_ok_and(|p| p == exe))
    });
    if on_path {
        return "wildtwin".into();
    }
    let here = std::env::current_dir().and_then(|d| d.canonicalize());
    let shown = match here.as_ref().map(|d| exe.strip_prefix(d)) {
        Ok(Ok(relative)) => Path::new(".").join(relative),
        _ => exe.clone(),
    };
    shell_word(&shown.display().to_string())
}

/// `n` things, in the singular for one: `1 car`, `3 cars`.
pub fn plural(n: usize, thing: &str) -> String {
    if n == 1 {
        format!("1 {thing}")
    } else {
        format!("{n} {thing}s")
    }
}

/// `word` quoted for a POSIX shell where it needs it.
pub fn shell_word(word: &str) -> String {
    let plain = |c: char| c.is_ascii_alphanumeric() || "/._-+=:,@%".contains(c);
    if !word.is_empty() && word.chars().all(plain) {
        word.to_string()
    } else {
        format!("'{}'", word.replace('\'', r"'\''"))
    }
}
