//! Every file wildtwin writes goes through [`Output`]: a recording, a
//! telegram, a CSV, a profile, a sweep's run records and tables, a report.
//!
//! - The file is written beside its target as `NAME.partial` and renamed
//!   over it when complete (after an fsync), so it is whole or absent.
//! - A target that exists and is not a regular file (a character or block
//!   device such as `/dev/null`, a FIFO, a socket, a folder) is refused
//!   before any work: a rename would replace it with a regular file.
//! - A symbolic link to a regular file is followed: the file it names is
//!   replaced and the link is kept. A link to anything else, or to nothing,
//!   is refused.
//! - The folder the file goes into must exist.
//! - A `NAME.partial` left by a run that was killed (SIGKILL, a power cut)
//!   is replaced, and [`Output::stale_partial`] says there was one.
//!
//! Errors name the path the user gave, not the temporary one.

use std::fs::File;
use std::path::{Path, PathBuf};

/// Why a file cannot be written.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// The target exists and a rename would destroy what it is.
    #[error("{path}: is {kind}, not a regular file; give a file's path")]
    NotAFile { path: String, kind: &'static str },
    #[error("{path}: the folder {folder} does not exist")]
    NoFolder { path: String, folder: String },
    #[error("{path}: cannot write: {cause}")]
    Io { path: String, cause: std::io::Error },
}

/// A file to be written whole or not at all (module docs).
#[derive(Debug)]
pub struct Output {
    /// The path the user gave, for messages.
    given: PathBuf,
    /// The regular file to replace: `given`, or the file its link names.
    target: PathBuf,
    partial: PathBuf,
}

/// What a file of this type is, in words.
fn kind_of(file_type: std::fs::FileType) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    if file_type.is_dir() {
        "a folder"
    } else if file_type.is_char_device() {
        "a character device"
    } else if file_type.is_block_device() {
        "a block device"
    } else if file_type.is_fifo() {
        "a FIFO"
    } else if file_type.is_socket() {
        "a socket"
    } else {
        "not a regular file"
    }
}

impl Output {
    /// Check that `path` can be written (module docs), before any work.
    pub fn check(path: &Path) -> Result<Self, OutputError> {
        let given = path.to_path_buf();
        let name = || path.display().to_string();
        let target = match std::fs::symlink_metadata(path) {
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => path.to_path_buf(),
            Err(cause) => return Err(OutputError::Io { path: name(), cause }),
            Ok(m) if m.is_file() => path.to_path_buf(),
            Ok(m) if m.file_type().is_symlink() => match std::fs::metadata(path) {
                Ok(t) if t.is_file() => {
                    std::fs::canonicalize(path).map_err(|cause| OutputError::Io { path: name(), cause })?
                }
                Ok(t) => {
                    return Err(OutputError::NotAFile {
                        path: name(),
                        kind: kind_of(t.file_type()),
                    });
                }
                Err(_) => {
                    return Err(OutputError::NotAFile {
                        path: name(),
                        kind: "a link to nothing",
                    });
                }
            },
            Ok(m) => {
                return Err(OutputError::NotAFile {
                    path: name(),
                    kind: kind_of(m.file_type()),
                });
            }
        };
        let folder = match target.parent() {
            Some(f) if !f.as_os_str().is_empty() => f.to_path_buf(),
            _ => PathBuf::from("."),
        };
        if !folder.is_dir() {
            return Err(OutputError::NoFolder {
                path: name(),
                folder: folder.display().to_string(),
            });
        }
        let mut partial = target.as_os_str().to_owned();
        partial.push(".partial");
        Ok(Self {
            given,
            target,
            partial: PathBuf::from(partial),
        })
    }

    /// The path the user gave.
    pub fn path(&self) -> &Path {
        &self.given
    }

    /// The temporary file the output is written to.
    pub fn partial(&self) -> &Path {
        &self.partial
    }

    /// Whether a `.partial` of an earlier, killed run is there (it will be
    /// replaced).
    pub fn stale_partial(&self) -> bool {
        self.partial.exists()
    }

    /// An error of `cause` about this output, naming the user's path.
    pub fn error(&self, cause: std::io::Error) -> OutputError {
        OutputError::Io {
            path: self.given.display().to_string(),
            cause,
        }
    }

    /// Create the temporary file (replacing a stale one).
    pub fn create(&self) -> Result<File, OutputError> {
        File::create(&self.partial).map_err(|e| self.error(e))
    }

    /// The temporary file is complete: make it the target.
    pub fn commit(&self) -> Result<(), OutputError> {
        let synced = File::open(&self.partial).and_then(|f| f.sync_all());
        let renamed = synced.and_then(|()| std::fs::rename(&self.partial, &self.target));
        renamed.map_err(|e| {
            self.abandon();
            self.error(e)
        })
    }

    /// Remove the temporary file: the target is left as it was.
    pub fn abandon(&self) {
        let _ = std::fs::remove_file(&self.partial);
    }

    /// Write the file with `fill`, handed the temporary file: it becomes
    /// the target if `fill` succeeds, and is removed if it fails.
    pub fn fill<E: From<OutputError>>(&self, fill: impl FnOnce(File) -> Result<(), E>) -> Result<(), E> {
        match self.create().map_err(E::from).and_then(fill) {
            Ok(()) => Ok(self.commit()?),
            Err(e) => {
                self.abandon();
                Err(e)
            }
        }
    }

    /// Write `bytes` as the whole file.
    pub fn write(&self, bytes: &[u8]) -> Result<(), OutputError> {
        self.fill(|mut f| std::io::Write::write_all(&mut f, bytes).map_err(|e| self.error(e)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("wildtwin-output-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn a_device_a_folder_and_a_dangling_link_are_refused_untouched() {
        let dir = scratch("refused");
        let e = Output::check(Path::new("/dev/null")).unwrap_err();
        assert_eq!(
            e.to_string(),
            "/dev/null: is a character device, not a regular file; give a file's path"
        );
        let e = Output::check(&dir).unwrap_err();
        assert!(
            e.to_string()
                .ends_with("is a folder, not a regular file; give a file's path"),
            "{e}"
        );
        let link = dir.join("dangling");
        std::os::unix::fs::symlink(dir.join("nothing"), &link).unwrap();
        let e = Output::check(&link).unwrap_err();
        assert!(e.to_string().contains("is a link to nothing"), "{e}");
        let e = Output::check(&dir.join("no/such/folder/x.mcap")).unwrap_err();
        assert!(e.to_string().contains("does not exist"), "{e}");
        assert!(Path::new("/dev/null").exists());
    }

    #[test]
    fn a_link_to_a_file_is_followed_and_kept() {
        let dir = scratch("link");
        let file = dir.join("real.csv");
        std::fs::write(&file, "old").unwrap();
        let link = dir.join("link.csv");
        std::os::unix::fs::symlink(&file, &link).unwrap();
        Output::check(&link).unwrap().write(b"new").unwrap();
        assert!(std::fs::symlink_metadata(&link).unwrap().file_type().is_symlink());
        assert_eq!(std::fs::read_to_string(&file).unwrap(), "new");
    }

    #[test]
    fn a_stale_partial_is_reported_and_replaced() {
        let dir = scratch("stale");
        let path = dir.join("x.mcap");
        std::fs::write(dir.join("x.mcap.partial"), "killed").unwrap();
        let out = Output::check(&path).unwrap();
        assert!(out.stale_partial());
        out.write(b"whole").unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "whole");
        assert!(!dir.join("x.mcap.partial").exists());
    }
}
