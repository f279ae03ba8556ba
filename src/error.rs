//! The library's one error type. Each variant carries the facts a user needs to fix the problem;
//! [`Error::exit_code`] maps it to the CLI's exit code (2 bad input, 1 internal failure).

use std::path::{Path, PathBuf};

/// Everything that can go wrong in the harness.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A scenario value is missing, unknown or out of range.
    #[error("{file}: {key}: {reason}")]
    InvalidConfig {
        /// The scenario file (or `<arguments>` for command-line values).
        file: String,
        /// The dotted key at fault, e.g. `terrain.cell_m`.
        key: String,
        /// Why the value is rejected.
        reason: String,
    },
    /// An input file is missing, unreadable, corrupt or holds invalid data.
    #[error("{}: {reason}", path.display())]
    BadInput {
        /// The file at fault.
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
    /// A value handed to a checked numerical function is invalid (wrong length, not a PMF,
    /// alpha out of range...).
    #[error("invalid {what}: {reason}")]
    InvalidInput {
        /// What was being checked.
        what: String,
        /// Why it is refused.
        reason: String,
    },
    /// Writing an output failed (disk full, permissions): not the user's input at fault.
    #[error("cannot write {}: {source}", path.display())]
    Write {
        /// The file that could not be written.
        path: PathBuf,
        /// The underlying I/O error.
        source: std::io::Error,
    },
    /// A simulation or numerical invariant broke; a bug, not bad input.
    #[error("internal error: {0}")]
    Internal(String),
    /// The user asked the call to stop ([`crate::interrupt::request`]); the finished units'
    /// files are kept and a rerun resumes from them.
    #[error("interrupted: the finished units are kept; run the command again to resume")]
    Interrupted,
}

impl Error {
    /// Exit code of the CLI for this error: 2 for bad input, 1 for an internal failure, 130
    /// (the shell's code for SIGINT) for an interrupted call.
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::InvalidConfig { .. } | Error::BadInput { .. } | Error::InvalidInput { .. } => 2,
            // An output the user's folder does not let us write is bad input, like an
            // unwritable --out; a full disk or a failing device is not.
            Error::Write { source, .. }
                if matches!(
                    source.kind(),
                    std::io::ErrorKind::PermissionDenied | std::io::ErrorKind::ReadOnlyFilesystem
                ) =>
            {
                2
            }
            Error::Write { .. } | Error::Internal(_) => 1,
            Error::Interrupted => 130,
        }
    }

    /// Shorthand for [`Error::InvalidConfig`].
    pub fn config(
        file: impl Into<String>,
        key: impl Into<String>,
        reason: impl Into<String>,
    ) -> Self {
        Error::InvalidConfig {
            file: file.into(),
            key: key.into(),
            reason: reason.into(),
        }
    }

    /// Shorthand for [`Error::BadInput`].
    pub fn bad_input(path: impl AsRef<Path>, reason: impl Into<String>) -> Self {
        Error::BadInput {
            path: path.as_ref().to_path_buf(),
            reason: reason.into(),
        }
    }

    /// Shorthand for [`Error::Write`].
    pub fn write(path: impl AsRef<Path>, source: std::io::Error) -> Self {
        Error::Write {
            path: path.as_ref().to_path_buf(),
            source,
        }
    }
}

/// The library's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// A scenario setting that domain code refuses without knowing which file it came from (it is
/// handed the typed part, not the scenario): whoever read the file names it with
/// [`Setting::in_file`], giving the same [`Error::InvalidConfig`] line.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{key}: {reason}")]
pub struct Setting {
    /// The dotted key at fault, e.g. `navigation.pair_margin_m`.
    pub key: String,
    /// Why the value is refused.
    pub reason: String,
}

impl Setting {
    /// A refused setting `key`.
    pub fn new(key: impl Into<String>, reason: impl Into<String>) -> Self {
        Setting {
            key: key.into(),
            reason: reason.into(),
        }
    }

    /// The error of this setting in the scenario file `file`.
    pub fn in_file(self, file: &Path) -> Error {
        Error::config(file.display().to_string(), self.key, self.reason)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::ErrorKind;

    #[test]
    fn an_unwritable_output_is_bad_input_and_a_full_disk_is_not() {
        let code =
            |k: ErrorKind| Error::write("out/export/x.npz", std::io::Error::from(k)).exit_code();
        assert_eq!(code(ErrorKind::PermissionDenied), 2);
        assert_eq!(code(ErrorKind::ReadOnlyFilesystem), 2);
        assert_eq!(code(ErrorKind::StorageFull), 1);
        assert_eq!(code(ErrorKind::Other), 1);
        assert_eq!(Error::bad_input("x", "y").exit_code(), 2);
        assert_eq!(Error::Internal("z".into()).exit_code(), 1);
        assert_eq!(Error::Interrupted.exit_code(), 130);
    }
}
