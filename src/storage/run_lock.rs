//! The run folder's lock: one stage (or one stage's shards) at a time in a folder.

use std::io::Write;
use std::path::Path;

use super::atomic::{host, remove_stale_temporaries};
use crate::error::{Error, Result};

/// An advisory lock on a run folder (`<out>/.lock`, holding the owner's process id), held for
/// the life of the value; the operating system releases it when the process ends, however it
/// ends, so a killed run never leaves the folder locked.
///
/// A folder the lock created and nothing else was written to (the stage failed on bad input
/// before its first write) is removed again on drop, so a refused run leaves nothing behind.
#[derive(Debug)]
pub struct RunLock {
    _file: std::fs::File,
    /// A second lock file held with it (a shard's `.lock-<stage>-<k>-of-<n>`).
    _shard: Option<std::fs::File>,
    dir: std::path::PathBuf,
    /// The outermost folder `acquire` created (None: the run folder existed).
    created: Option<std::path::PathBuf>,
}

impl Drop for RunLock {
    fn drop(&mut self) {
        let Some(root) = &self.created else {
            return;
        };
        let only_lock = std::fs::read_dir(&self.dir).is_ok_and(|rd| {
            let names: Vec<_> = rd.flatten().map(|e| e.file_name()).collect();
            names
                .iter()
                .all(|n| n.to_string_lossy().starts_with(".lock"))
        });
        if only_lock {
            if let Ok(rd) = std::fs::read_dir(&self.dir) {
                for e in rd.flatten() {
                    let _ = std::fs::remove_file(e.path());
                }
            }
            // Folders that were empty before; `remove_dir` leaves a non-empty one alone.
            for d in self.dir.ancestors() {
                if std::fs::remove_dir(d).is_err() || d == root.as_path() {
                    break;
                }
            }
        }
    }
}

impl RunLock {
    /// Takes the lock on `out` (creating the folder), or refuses with bad input naming the
    /// process that holds it.
    pub fn acquire(out: &Path) -> Result<RunLock> {
        let (mut file, created) = Self::open(out)?;
        let path = out.join(".lock");
        match file.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                let holder = std::fs::read_to_string(&path).unwrap_or_default();
                let holder = holder.trim();
                return Err(Error::bad_input(
                    out,
                    format!(
                        "run folder in use by {} (or by the shards of a sharded run); wait for it to finish or use another --out",
                        if holder.is_empty() {
                            "another process".to_string()
                        } else {
                            format!("process {holder}")
                        }
                    ),
                ));
            }
            Err(std::fs::TryLockError::Error(e)) => {
                return Err(Error::bad_input(
                    out,
                    format!("cannot lock the run folder: {e}"),
                ));
            }
        }
        remove_stale_temporaries(out);
        // No shard can be running (each holds `.lock` shared): their own locks go too.
        if let Ok(rd) = std::fs::read_dir(out) {
            for e in rd.flatten() {
                if e.file_name().to_string_lossy().starts_with(".lock-") {
                    let _ = std::fs::remove_file(e.path());
                }
            }
        }
        use std::io::Seek;
        let _ = file.set_len(0);
        let _ = file.seek(std::io::SeekFrom::Start(0));
        let _ = write!(file, "{}", std::process::id());
        let _ = file.flush();
        Ok(RunLock {
            _file: file,
            _shard: None,
            dir: out.to_path_buf(),
            created,
        })
    }

    /// A shared hold on `out`'s `.lock`: holders of shared locks run side by side, an
    /// exclusive [`RunLock::acquire`] waits for them, and they for it (a sharded stage's lock,
    /// `shard::Shard::lock`, adds the shard's own lock file with [`RunLock::also_hold`]). Stale
    /// temporaries are left alone: another holder may be writing.
    pub fn acquire_shared(out: &Path) -> Result<RunLock> {
        let (file, created) = Self::open(out)?;
        match file.try_lock_shared() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                let holder = std::fs::read_to_string(out.join(".lock")).unwrap_or_default();
                return Err(Error::bad_input(
                    out,
                    format!(
                        "run folder in use by an unsharded run (process {}); wait for it to finish or use another --out",
                        holder.trim()
                    ),
                ));
            }
            Err(std::fs::TryLockError::Error(e)) => {
                return Err(Error::bad_input(
                    out,
                    format!("cannot lock the run folder: {e}"),
                ));
            }
        }
        Ok(RunLock {
            _file: file,
            _shard: None,
            dir: out.to_path_buf(),
            created,
        })
    }

    /// Also holds an exclusive lock on `name` in the run folder (`host:pid` written in it) for
    /// the life of the value, or refuses with bad input: `busy(holder)` says who holds it.
    pub fn also_hold(mut self, name: &str, busy: impl FnOnce(&str) -> String) -> Result<RunLock> {
        let out = self.dir.clone();
        let path = out.join(name);
        let mut own = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(|e| {
                Error::bad_input(&out, format!("cannot write in the run folder (--out): {e}"))
            })?;
        match own.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                let holder = std::fs::read_to_string(&path).unwrap_or_default();
                return Err(Error::bad_input(&out, busy(holder.trim())));
            }
            Err(std::fs::TryLockError::Error(e)) => {
                return Err(Error::bad_input(
                    &out,
                    format!("cannot lock the run folder: {e}"),
                ));
            }
        }
        use std::io::Seek;
        let _ = own.set_len(0);
        let _ = own.seek(std::io::SeekFrom::Start(0));
        let _ = write!(own, "{}:{}", host(), std::process::id());
        let _ = own.flush();
        self._shard = Some(own);
        Ok(self)
    }

    /// Creates the run folder if needed and opens its `.lock`; returns the outermost folder it
    /// created.
    fn open(out: &Path) -> Result<(std::fs::File, Option<std::path::PathBuf>)> {
        let created = out
            .ancestors()
            .take_while(|a| !a.as_os_str().is_empty() && !a.exists())
            .last()
            .map(Path::to_path_buf);
        std::fs::create_dir_all(out).map_err(|e| {
            Error::bad_input(out, format!("cannot create the run folder (--out): {e}"))
        })?;
        let file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(out.join(".lock"))
            .map_err(|e| {
                Error::bad_input(out, format!("cannot write in the run folder (--out): {e}"))
            })?;
        Ok((file, created))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_lock_on_a_run_folder_is_refused_and_freed_on_drop() {
        let d = tempfile::tempdir().unwrap();
        let a = RunLock::acquire(d.path()).unwrap();
        let e = RunLock::acquire(d.path()).unwrap_err();
        assert_eq!(e.exit_code(), 2);
        let msg = e.to_string();
        assert!(
            msg.contains(&format!("in use by process {}", std::process::id())),
            "{msg}"
        );
        // A lock file that does not name its process.
        std::fs::OpenOptions::new()
            .write(true)
            .open(d.path().join(".lock"))
            .unwrap()
            .set_len(0)
            .unwrap();
        let msg = RunLock::acquire(d.path()).unwrap_err().to_string();
        assert!(msg.contains("in use by another process"), "{msg}");
        assert!(!msg.contains('?'), "{msg}");
        drop(a);
        RunLock::acquire(d.path()).unwrap();
    }
}
