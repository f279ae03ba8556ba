//! Atomic writes (a temporary file renamed over the target) and the checksum sidecars of files
//! that are not containers.

use std::io::Write;
use std::path::Path;

use crate::config::fnv1a64;
use crate::error::{Error, Result};

/// Writes `bytes` to `path` atomically: a temporary file in the same folder (named after this
/// process and a counter, so concurrent writers never share one), flushed, then renamed over the
/// target, so a killed run never leaves a half file that a re-run would trust. A failed write
/// removes its temporary.
///
/// Test hook: when the environment variable `PIETRA_FAIL_WRITE` is set and `path` contains its
/// value, the write fails as a full disk would (`ENOSPC`) after the temporary is created; the
/// reliability tests use it to show a clear error and a clean recovery.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    use std::sync::atomic::{AtomicU64, Ordering};
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).map_err(|e| Error::write(dir, e))?;
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_default();
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    // Host and process in the name: shards on machines sharing the folder never collide.
    let tmp = dir.join(format!(".{name}.{}.{}.{n}.tmp", host(), std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp).map_err(|e| Error::write(&tmp, e))?;
        if injected_failure(path) {
            return Err(Error::write(
                path,
                std::io::Error::from_raw_os_error(28), // ENOSPC
            ));
        }
        f.write_all(bytes).map_err(|e| Error::write(path, e))?;
        f.sync_all().map_err(|e| Error::write(path, e))?;
        drop(f);
        std::fs::rename(&tmp, path).map_err(|e| Error::write(path, e))
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// This machine's host name as a file-name-safe word (`/proc/sys/kernel/hostname`, else
/// `$HOSTNAME`, else `host`), read once.
pub(super) fn host() -> &'static str {
    static HOST: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    HOST.get_or_init(|| {
        let raw = std::fs::read_to_string("/proc/sys/kernel/hostname")
            .ok()
            .or_else(|| std::env::var("HOSTNAME").ok())
            .unwrap_or_default();
        let clean: String = raw
            .trim()
            .chars()
            .filter(|c| c.is_ascii_alphanumeric() || *c == '-' || *c == '_')
            .take(64)
            .collect();
        if clean.is_empty() {
            "host".into()
        } else {
            clean
        }
    })
}

/// Whether the `PIETRA_FAIL_WRITE` test hook asks this write to fail.
fn injected_failure(path: &Path) -> bool {
    std::env::var_os("PIETRA_FAIL_WRITE")
        .is_some_and(|v| !v.is_empty() && path.to_string_lossy().contains(&*v.to_string_lossy()))
}

/// Removes the temporaries (`.<name>.<host>.<pid>.<n>.tmp`) that killed writers left under `dir`;
/// called with the run folder's lock held, when no other process can be writing there.
pub(super) fn remove_stale_temporaries(dir: &Path) {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return;
    };
    for e in rd.flatten() {
        let p = e.path();
        let name = e.file_name().to_string_lossy().to_string();
        match e.file_type() {
            Ok(t) if t.is_dir() => remove_stale_temporaries(&p),
            Ok(t) if t.is_file() && name.starts_with('.') && name.ends_with(".tmp") => {
                let _ = std::fs::remove_file(&p);
            }
            _ => {}
        }
    }
}

/// The checksum sidecar of a file that is not a container (a Rerun recording): `<file>.sum`.
pub fn sidecar_path(path: &Path) -> std::path::PathBuf {
    let mut name = path.as_os_str().to_owned();
    name.push(".sum");
    std::path::PathBuf::from(name)
}

/// Writes `bytes` to `path` atomically, then its sidecar (size, FNV-1a 64 and `tie`, what the
/// file was made from); [`verify_sidecar`] trusts the file only when all three match, so a file
/// cut short by a kill or a full disk, or one made from other inputs, is made again.
pub fn write_with_sidecar(path: &Path, bytes: &[u8], tie: u64) -> Result<()> {
    write_atomic(path, bytes)?;
    let sum = serde_json::json!({
        "bytes": bytes.len(),
        "fnv1a64": format!("{:016x}", fnv1a64(bytes)),
        "tie": format!("{tie:016x}"),
    });
    write_atomic(&sidecar_path(path), sum.to_string().as_bytes())
}

/// Checks `path` against its sidecar and `tie` (see [`write_with_sidecar`]).
pub fn verify_sidecar(path: &Path, tie: u64) -> Result<()> {
    let side = sidecar_path(path);
    let text = std::fs::read_to_string(&side)
        .map_err(|e| Error::bad_input(&side, format!("cannot read the checksum sidecar: {e}")))?;
    let sum: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| Error::bad_input(&side, format!("corrupt checksum sidecar: {e}")))?;
    let bytes =
        std::fs::read(path).map_err(|e| Error::bad_input(path, format!("cannot read: {e}")))?;
    if sum["bytes"] != serde_json::json!(bytes.len())
        || sum["fnv1a64"] != serde_json::json!(format!("{:016x}", fnv1a64(&bytes)))
    {
        return Err(Error::bad_input(
            path,
            "size or checksum differs from its sidecar: the file is incomplete or corrupt",
        ));
    }
    if sum["tie"] != serde_json::json!(format!("{tie:016x}")) {
        return Err(Error::bad_input(path, "was made from other inputs"));
    }
    Ok(())
}
