//! The one binary container used for every large output (maps, datasets, trajectories) and
//! the atomic write that all outputs go through (`atomic`, with the checksum sidecars); the CSV
//! reader (`csv_file`) and the run folder's lock (`run_lock`) beside them.
//!
//! Layout (little-endian): magic `PIETRA01`, format version `u32`, kind (length-prefixed
//! string), scenario fingerprint `u64`, metadata (length-prefixed JSON), array count `u32`, then
//! per array: name, dtype `u8`, rows `u64`, cols `u64`, data; finally an FNV-1a 64 checksum of
//! everything before it. Loading checks magic, version, kind, sizes and checksum, and refuses a
//! corrupt or foreign file with an error that names it.

use std::path::Path;

use crate::config::fnv1a64;
use crate::error::{Error, Result};

mod atomic;
mod csv_file;
mod run_lock;
pub use atomic::{sidecar_path, verify_sidecar, write_atomic, write_with_sidecar};
pub use csv_file::CsvFile;
pub use run_lock::RunLock;

const MAGIC: &[u8; 8] = b"PIETRA01";
/// Version of the container layout; bump when the layout changes.
pub const FORMAT_VERSION: u32 = 1;

/// Typed contents of one array.
#[derive(Debug, Clone, PartialEq)]
pub enum Data {
    /// 32-bit floats.
    F32(Vec<f32>),
    /// 32-bit unsigned integers.
    U32(Vec<u32>),
    /// Bytes.
    U8(Vec<u8>),
}

impl Data {
    fn code(&self) -> u8 {
        match self {
            Data::F32(_) => 0,
            Data::U32(_) => 1,
            Data::U8(_) => 2,
        }
    }
    fn len(&self) -> usize {
        match self {
            Data::F32(v) => v.len(),
            Data::U32(v) => v.len(),
            Data::U8(v) => v.len(),
        }
    }
}

/// A named 2-D array.
#[derive(Debug, Clone, PartialEq)]
pub struct Array {
    /// Name.
    pub name: String,
    /// Rows.
    pub rows: usize,
    /// Columns.
    pub cols: usize,
    /// Row-major data.
    pub data: Data,
}

/// A container: kind, fingerprint, JSON metadata and arrays.
#[derive(Debug, Clone, PartialEq)]
pub struct Container {
    /// What the file holds, e.g. `"map"`.
    pub kind: String,
    /// Fingerprint of the scenario that made it.
    pub fingerprint: u64,
    /// Free-form metadata.
    pub meta: serde_json::Value,
    /// The arrays.
    pub arrays: Vec<Array>,
}

fn put_str(buf: &mut Vec<u8>, s: &str) {
    buf.extend_from_slice(&(s.len() as u32).to_le_bytes());
    buf.extend_from_slice(s.as_bytes());
}

struct Reader<'a> {
    buf: &'a [u8],
    pos: usize,
    path: &'a Path,
}

impl<'a> Reader<'a> {
    /// One array: its name, type code, shape and data.
    fn array(&mut self) -> Result<Array> {
        let path = self.path;
        let name = self.string()?;
        let code = self.take(1)?[0];
        let rows = self.u64()? as usize;
        let cols = self.u64()? as usize;
        let corrupt = || Error::bad_input(path, "corrupt array size");
        let len = rows.checked_mul(cols).ok_or_else(corrupt)?;
        let width = match code {
            0 | 1 => 4,
            2 => 1,
            _ => {
                return Err(Error::bad_input(
                    path,
                    format!("array {name}: unknown type {code}"),
                ));
            }
        };
        let raw = self.take(len.checked_mul(width).ok_or_else(corrupt)?)?;
        let words = || raw.chunks_exact(4).map(|c| c.try_into().expect("4"));
        let data = match code {
            0 => Data::F32(words().map(f32::from_le_bytes).collect()),
            1 => Data::U32(words().map(u32::from_le_bytes).collect()),
            _ => Data::U8(raw.to_vec()),
        };
        Ok(Array {
            name,
            rows,
            cols,
            data,
        })
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8]> {
        if self.buf.len() - self.pos < n {
            return Err(Error::bad_input(self.path, "file is truncated"));
        }
        let s = &self.buf[self.pos..self.pos + n];
        self.pos += n;
        Ok(s)
    }
    fn u32(&mut self) -> Result<u32> {
        Ok(u32::from_le_bytes(
            self.take(4)?.try_into().expect("4 bytes"),
        ))
    }
    fn u64(&mut self) -> Result<u64> {
        Ok(u64::from_le_bytes(
            self.take(8)?.try_into().expect("8 bytes"),
        ))
    }
    fn string(&mut self) -> Result<String> {
        let n = self.u32()? as usize;
        String::from_utf8(self.take(n)?.to_vec())
            .map_err(|_| Error::bad_input(self.path, "corrupt string in header"))
    }
}

impl Container {
    /// A new empty container.
    pub fn new(kind: &str, fingerprint: u64, meta: serde_json::Value) -> Container {
        Container {
            kind: kind.to_string(),
            fingerprint,
            meta,
            arrays: Vec::new(),
        }
    }

    /// Adds an array; `data.len()` must equal `rows * cols`.
    pub fn push(&mut self, name: &str, rows: usize, cols: usize, data: Data) {
        assert_eq!(
            data.len(),
            rows * cols,
            "array {name}: {} values for {rows} x {cols}",
            data.len()
        );
        self.arrays.push(Array {
            name: name.to_string(),
            rows,
            cols,
            data,
        });
    }

    /// Serialises to bytes.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut buf = Vec::new();
        buf.extend_from_slice(MAGIC);
        buf.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        put_str(&mut buf, &self.kind);
        buf.extend_from_slice(&self.fingerprint.to_le_bytes());
        put_str(&mut buf, &self.meta.to_string());
        buf.extend_from_slice(&(self.arrays.len() as u32).to_le_bytes());
        for a in &self.arrays {
            put_str(&mut buf, &a.name);
            buf.push(a.data.code());
            buf.extend_from_slice(&(a.rows as u64).to_le_bytes());
            buf.extend_from_slice(&(a.cols as u64).to_le_bytes());
            match &a.data {
                Data::F32(v) => v
                    .iter()
                    .for_each(|x| buf.extend_from_slice(&x.to_le_bytes())),
                Data::U32(v) => v
                    .iter()
                    .for_each(|x| buf.extend_from_slice(&x.to_le_bytes())),
                Data::U8(v) => buf.extend_from_slice(v),
            }
        }
        let sum = fnv1a64(&buf);
        buf.extend_from_slice(&sum.to_le_bytes());
        buf
    }

    /// Parses bytes read from `path` (named in errors), expecting `kind`.
    pub fn from_bytes(buf: &[u8], path: &Path, kind: &str) -> Result<Container> {
        if buf.len() < MAGIC.len() + 12 || &buf[..8] != MAGIC {
            return Err(Error::bad_input(path, "not a pietra data file (bad magic)"));
        }
        let body = &buf[..buf.len() - 8];
        let stored = u64::from_le_bytes(buf[buf.len() - 8..].try_into().expect("8 bytes"));
        let mut r = Reader {
            buf: body,
            pos: 8,
            path,
        };
        let version = r.u32()?;
        if version != FORMAT_VERSION {
            return Err(Error::bad_input(
                path,
                format!("format version {version}, this build reads version {FORMAT_VERSION}"),
            ));
        }
        if fnv1a64(body) != stored {
            return Err(Error::bad_input(
                path,
                "checksum mismatch: the file is corrupt",
            ));
        }
        let found = r.string()?;
        if found != kind {
            return Err(Error::bad_input(
                path,
                format!("holds '{found}', expected '{kind}'"),
            ));
        }
        let fingerprint = r.u64()?;
        let meta = serde_json::from_str(&r.string()?)
            .map_err(|e| Error::bad_input(path, format!("corrupt metadata: {e}")))?;
        let n = r.u32()? as usize;
        let mut arrays = Vec::with_capacity(n.min(64));
        for _ in 0..n {
            arrays.push(r.array()?);
        }
        if r.pos != body.len() {
            return Err(Error::bad_input(
                path,
                "trailing bytes after the last array",
            ));
        }
        Ok(Container {
            kind: found,
            fingerprint,
            meta,
            arrays,
        })
    }

    /// Reads and parses a file.
    pub fn read(path: &Path, kind: &str) -> Result<Container> {
        let buf =
            std::fs::read(path).map_err(|e| Error::bad_input(path, format!("cannot read: {e}")))?;
        Container::from_bytes(&buf, path, kind)
    }

    /// Writes atomically.
    pub fn write(&self, path: &Path) -> Result<()> {
        write_atomic(path, &self.to_bytes())
    }

    fn get(&self, name: &str, path: &Path) -> Result<&Array> {
        self.arrays
            .iter()
            .find(|a| a.name == name)
            .ok_or_else(|| Error::bad_input(path, format!("array '{name}' is missing")))
    }

    /// Whether the container has an array `name`.
    pub fn has(&self, name: &str) -> bool {
        self.arrays.iter().any(|a| a.name == name)
    }

    /// The f32 array `name`, checked to have `cols` columns (any number of rows if `rows` is None).
    pub fn f32s(
        &self,
        name: &str,
        rows: Option<usize>,
        cols: usize,
        path: &Path,
    ) -> Result<&[f32]> {
        let a = self.get(name, path)?;
        check_shape(a, rows, cols, path)?;
        match &a.data {
            Data::F32(v) => Ok(v),
            _ => Err(Error::bad_input(
                path,
                format!("array '{name}' has the wrong type"),
            )),
        }
    }

    /// The u32 array `name`, shape-checked like [`Container::f32s`].
    pub fn u32s(
        &self,
        name: &str,
        rows: Option<usize>,
        cols: usize,
        path: &Path,
    ) -> Result<&[u32]> {
        let a = self.get(name, path)?;
        check_shape(a, rows, cols, path)?;
        match &a.data {
            Data::U32(v) => Ok(v),
            _ => Err(Error::bad_input(
                path,
                format!("array '{name}' has the wrong type"),
            )),
        }
    }

    /// The u8 array `name`, shape-checked like [`Container::f32s`].
    pub fn u8s(&self, name: &str, rows: Option<usize>, cols: usize, path: &Path) -> Result<&[u8]> {
        let a = self.get(name, path)?;
        check_shape(a, rows, cols, path)?;
        match &a.data {
            Data::U8(v) => Ok(v),
            _ => Err(Error::bad_input(
                path,
                format!("array '{name}' has the wrong type"),
            )),
        }
    }
}

fn check_shape(a: &Array, rows: Option<usize>, cols: usize, path: &Path) -> Result<()> {
    if a.cols != cols || rows.is_some_and(|r| r != a.rows) {
        return Err(Error::bad_input(
            path,
            format!(
                "array '{}' is {} x {}, expected {} x {cols}",
                a.name,
                a.rows,
                a.cols,
                rows.map_or("n".to_string(), |r| r.to_string())
            ),
        ));
    }
    Ok(())
}

/// The checksum a container file ends with, after checking the whole file (magic, version,
/// checksum, kind): what downstream files record to be tied to this one's content.
pub fn file_checksum(path: &Path, kind: &str) -> Result<u64> {
    let buf =
        std::fs::read(path).map_err(|e| Error::bad_input(path, format!("cannot read: {e}")))?;
    Container::from_bytes(&buf, path, kind)?;
    Ok(u64::from_le_bytes(
        buf[buf.len() - 8..].try_into().expect("8 bytes"),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Container {
        let mut c = Container::new("test", 42, serde_json::json!({"a": 1}));
        c.push(
            "x",
            2,
            3,
            Data::F32(vec![1.0, 2.0, 3.0, 4.0, 5.0, f32::MIN_POSITIVE]),
        );
        c.push("i", 1, 2, Data::U32(vec![7, u32::MAX]));
        c.push("b", 3, 1, Data::U8(vec![0, 1, 255]));
        c
    }

    #[test]
    fn round_trip() {
        let c = sample();
        let p = Path::new("mem");
        assert_eq!(Container::from_bytes(&c.to_bytes(), p, "test").unwrap(), c);
    }

    #[test]
    fn every_corruption_is_refused() {
        let bytes = sample().to_bytes();
        let p = Path::new("f.bin");
        for i in (0..bytes.len()).step_by(3) {
            let mut b = bytes.clone();
            b[i] ^= 0x5a;
            let e = Container::from_bytes(&b, p, "test").unwrap_err();
            assert_eq!(e.exit_code(), 2, "flip at {i}");
        }
        for n in [0, 5, 20, bytes.len() - 1] {
            assert!(
                Container::from_bytes(&bytes[..n], p, "test").is_err(),
                "truncated to {n}"
            );
        }
        let e = Container::from_bytes(&bytes, p, "other")
            .unwrap_err()
            .to_string();
        assert!(e.contains("expected 'other'"), "{e}");
    }

    #[test]
    fn shape_checks_name_the_array() {
        let c = sample();
        let e = c
            .f32s("x", Some(2), 4, Path::new("f"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("'x' is 2 x 3"), "{e}");
        assert!(c.u32s("x", None, 3, Path::new("f")).is_err());
        assert!(c.f32s("nope", None, 3, Path::new("f")).is_err());
    }

    #[test]
    fn atomic_write_leaves_no_temporary() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("sub/out.bin");
        write_atomic(&p, b"hello").unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"hello");
        let names: Vec<_> = std::fs::read_dir(p.parent().unwrap())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names.len(), 1);
    }

    #[test]
    fn concurrent_atomic_writes_of_one_file_never_fail() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("same.bin");
        std::thread::scope(|s| {
            for t in 0..8u8 {
                let p = &p;
                s.spawn(move || {
                    for _ in 0..50 {
                        write_atomic(p, &[t; 1000]).unwrap();
                    }
                });
            }
        });
        let b = std::fs::read(&p).unwrap();
        assert!(b.len() == 1000 && b.iter().all(|&x| x == b[0]));
        assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 1);
    }

    #[test]
    fn a_sidecar_refuses_a_cut_flipped_or_foreign_file() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("r.rrd");
        write_with_sidecar(&p, b"recording bytes", 7).unwrap();
        verify_sidecar(&p, 7).unwrap();
        assert!(verify_sidecar(&p, 8).is_err(), "another tie");
        std::fs::write(&p, b"recording").unwrap();
        assert!(verify_sidecar(&p, 7).is_err(), "cut short");
        std::fs::write(&p, b"recording bytez").unwrap();
        assert!(verify_sidecar(&p, 7).is_err(), "same size, other bytes");
        write_with_sidecar(&p, b"recording bytes", 7).unwrap();
        std::fs::remove_file(sidecar_path(&p)).unwrap();
        assert!(verify_sidecar(&p, 7).is_err(), "no sidecar");
    }

    #[test]
    fn file_checksum_is_the_containers_own_and_refuses_corruption() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("c.bin");
        let c = sample();
        c.write(&p).unwrap();
        let bytes = c.to_bytes();
        let want = u64::from_le_bytes(bytes[bytes.len() - 8..].try_into().unwrap());
        assert_eq!(file_checksum(&p, "test").unwrap(), want);
        let mut b = bytes.clone();
        b[20] ^= 1;
        std::fs::write(&p, b).unwrap();
        assert!(file_checksum(&p, "test").is_err());
    }
}
