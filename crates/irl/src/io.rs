//! Reading and writing numpy `.npz` / `.npy` files, with errors that name the file and key,
//! and outputs that appear all at once (written to a temporary file beside the target, then
//! renamed), so a failure or a kill never leaves a half-written file.
//!
//! Readers are lenient about dtypes the way numpy users are: a float array may be stored as
//! f32 or f64, an index array as any integer type.

use std::fs::File;
use std::io::{BufReader, BufWriter, Write};
use std::path::{Path, PathBuf};

use ndarray::{Array, Array0, ArrayD, Dimension, IxDyn};
use ndarray_npy::{NpzReader, NpzWriter, ReadNpzError, WritableElement, WriteNpzError};

use crate::error::{Error, Result};

/// An open `.npz` file with the names of its arrays.
pub struct NpzIn {
    path: PathBuf,
    reader: NpzReader<BufReader<File>>,
    names: Vec<String>,
}

impl NpzIn {
    /// Open `path`; an error if it does not exist or is not an npz (zip) archive.
    pub fn open(path: &Path) -> Result<Self> {
        let file = File::open(path).map_err(|e| Error::io(path, e))?;
        let mut reader = NpzReader::new(BufReader::new(file)).map_err(|e| {
            Error::invalid(format!(
                "{}: not a numpy .npz archive (expected a zip file of .npy arrays): {e}",
                path.display()
            ))
        })?;
        let names = reader
            .names()
            .map_err(|e| Error::invalid(format!("{}: unreadable npz: {e}", path.display())))?;
        Ok(NpzIn {
            path: path.to_path_buf(),
            reader,
            names,
        })
    }

    /// The file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The array names (without the `.npy` suffix).
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// Whether the archive holds `key`.
    pub fn has(&self, key: &str) -> bool {
        self.names.iter().any(|n| n == key)
    }

    /// An [`Error::Invalid`] naming this file and `key`.
    pub fn err(&self, key: &str, msg: impl std::fmt::Display) -> Error {
        Error::invalid(format!("{}: key `{key}`: {msg}", self.path.display()))
    }

    fn require(&self, key: &str) -> Result<()> {
        if self.has(key) {
            Ok(())
        } else {
            Err(Error::invalid(format!(
                "{}: missing key `{key}` (keys present: {})",
                self.path.display(),
                self.names.join(", ")
            )))
        }
    }

    fn read_dyn<T: ndarray_npy::ReadableElement>(
        &mut self,
        key: &str,
    ) -> std::result::Result<ArrayD<T>, ReadNpzError> {
        self.reader.by_name::<ndarray::OwnedRepr<T>, IxDyn>(key)
    }

    /// Refuse a member whose `.npy` header declares more data than the member holds, before
    /// anything is allocated for it: its declared uncompressed size, and for a compressed
    /// member at most what deflate can expand its compressed bytes to (1032:1).
    fn check_size(&self, key: &str) -> Result<()> {
        use std::io::Read;
        let file = File::open(&self.path).map_err(|e| Error::io(&self.path, e))?;
        let mut zip = zip::ZipArchive::new(BufReader::new(file))
            .map_err(|e| self.err(key, format!("unreadable zip archive: {e}")))?;
        let mut member = zip
            .by_name(&format!("{key}.npy"))
            .map_err(|e| self.err(key, format!("unreadable member: {e}")))?;
        let stored = member.compression() == zip::CompressionMethod::Stored;
        let limit = if stored {
            member.size()
        } else {
            member
                .size()
                .min(member.compressed_size().saturating_mul(1032))
        };
        let mut head = Vec::new();
        (&mut member)
            .take(1 << 16)
            .read_to_end(&mut head)
            .map_err(|e| self.err(key, format!("unreadable member: {e}")))?;
        let (header_end, bytes) = npy_data_bytes(&head).map_err(|m| self.err(key, m))?;
        let holds = limit.saturating_sub(header_end as u64);
        if bytes > holds as u128 {
            return Err(self.err(
                key,
                format!(
                    "the .npy header declares {bytes} bytes of data, but the member holds at most {holds}"
                ),
            ));
        }
        Ok(())
    }

    /// A float array of dimension `D` (stored as f64 or f32); every entry must be finite.
    pub fn f64_array<D: Dimension>(&mut self, key: &str) -> Result<Array<f64, D>> {
        let a = self.float_array::<D>(key)?;
        self.finite(key, a)
    }

    /// [`NpzIn::f64_array`] without the finiteness check: for readers that pick a layout by
    /// the stored type and then check the values ([`NpzIn::finite`]).
    pub fn float_array<D: Dimension>(&mut self, key: &str) -> Result<Array<f64, D>> {
        self.require(key)?;
        self.check_size(key)?;
        let a: ArrayD<f64> = match self.read_dyn::<f64>(key) {
            Ok(a) => a,
            Err(first) => match self.read_dyn::<f32>(key) {
                Ok(a) => a.mapv(f64::from),
                Err(_) => return Err(self.err(key, format!("expected a float64 array: {first}"))),
            },
        };
        self.with_dim::<f64, D>(key, a)
    }

    /// `a` (read from `key`) if every entry is finite; else the first that is not, named.
    pub fn finite<D: Dimension>(&self, key: &str, a: Array<f64, D>) -> Result<Array<f64, D>> {
        if let Some((i, v)) = a.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(self.err(
                key,
                format!("entry {i} (flat index) is {v}, expected a finite number"),
            ));
        }
        Ok(a)
    }

    /// An integer array of dimension `D` (stored as any signed or unsigned integer type).
    pub fn i64_array<D: Dimension>(&mut self, key: &str) -> Result<Array<i64, D>> {
        self.require(key)?;
        self.check_size(key)?;
        let a: ArrayD<i64> = if let Ok(a) = self.read_dyn::<i64>(key) {
            a
        } else if let Ok(a) = self.read_dyn::<i32>(key) {
            a.mapv(i64::from)
        } else if let Ok(a) = self.read_dyn::<u32>(key) {
            a.mapv(i64::from)
        } else if let Ok(a) = self.read_dyn::<i16>(key) {
            a.mapv(i64::from)
        } else if let Ok(a) = self.read_dyn::<u16>(key) {
            a.mapv(i64::from)
        } else if let Ok(a) = self.read_dyn::<i8>(key) {
            a.mapv(i64::from)
        } else if let Ok(a) = self.read_dyn::<u8>(key) {
            a.mapv(i64::from)
        } else {
            match self.read_dyn::<u64>(key) {
                Ok(a) => {
                    if let Some(v) = a.iter().find(|&&v| v > i64::MAX as u64) {
                        return Err(self.err(key, format!("value {v} does not fit in int64")));
                    }
                    a.mapv(|v| v as i64)
                }
                Err(e) => return Err(self.err(key, format!("expected an integer array: {e}"))),
            }
        };
        self.with_dim::<i64, D>(key, a)
    }

    /// A boolean array of dimension `D`.
    pub fn bool_array<D: Dimension>(&mut self, key: &str) -> Result<Array<bool, D>> {
        self.require(key)?;
        self.check_size(key)?;
        let a = self
            .read_dyn::<bool>(key)
            .map_err(|e| self.err(key, format!("expected a bool array: {e}")))?;
        self.with_dim::<bool, D>(key, a)
    }

    /// A float scalar (a 0-d array, or an array of one element).
    pub fn f64_scalar(&mut self, key: &str) -> Result<f64> {
        let a = self.f64_array::<IxDyn>(key)?;
        if a.len() != 1 {
            return Err(self.err(
                key,
                format!("expected a scalar, found shape {:?}", a.shape()),
            ));
        }
        Ok(a.iter().next().copied().unwrap_or_default())
    }

    /// An integer scalar (a 0-d array, or an array of one element).
    pub fn i64_scalar(&mut self, key: &str) -> Result<i64> {
        let a = self.i64_array::<IxDyn>(key)?;
        if a.len() != 1 {
            return Err(self.err(
                key,
                format!("expected a scalar, found shape {:?}", a.shape()),
            ));
        }
        Ok(a.iter().next().copied().unwrap_or_default())
    }

    fn with_dim<T, D: Dimension>(&self, key: &str, a: ArrayD<T>) -> Result<Array<T, D>> {
        let shape = a.shape().to_vec();
        a.into_dimensionality::<D>().map_err(|_| {
            self.err(
                key,
                format!(
                    "expected a {}-dimensional array, found shape {shape:?}",
                    D::NDIM.map_or("n".to_string(), |n| n.to_string())
                ),
            )
        })
    }
}

/// Where a `.npy`'s data starts and how many bytes its header declares (shape × item size),
/// from the file's first bytes; an error message when the header cannot be read.
fn npy_data_bytes(b: &[u8]) -> std::result::Result<(usize, u128), String> {
    let bad = |m: &str| format!("not a readable .npy header: {m}");
    if b.len() < 10 || &b[..6] != b"\x93NUMPY" {
        return Err(bad("missing the \\x93NUMPY magic"));
    }
    let (len, off): (usize, usize) = match b[6] {
        1 => (u16::from_le_bytes([b[8], b[9]]) as usize, 10),
        2 | 3 => {
            let l = b.get(8..12).ok_or_else(|| bad("truncated"))?;
            (u32::from_le_bytes([l[0], l[1], l[2], l[3]]) as usize, 12)
        }
        v => return Err(bad(&format!("version {v}"))),
    };
    let text = b
        .get(off..off.saturating_add(len))
        .and_then(|h| std::str::from_utf8(h).ok())
        .ok_or_else(|| bad("truncated or not text"))?;
    let field = |name: &str| {
        text.split(&format!("'{name}':"))
            .nth(1)
            .map(str::trim_start)
            .ok_or_else(|| bad(&format!("no '{name}'")))
    };
    let descr = field("descr")?;
    let descr = descr
        .strip_prefix('\'')
        .and_then(|d| d.split('\'').next())
        .ok_or_else(|| bad("'descr' is not a string"))?;
    let item: u128 = descr
        .trim_start_matches(['<', '>', '|', '='])
        .get(1..)
        .and_then(|n| n.parse().ok())
        .ok_or_else(|| bad(&format!("item size of '{descr}'")))?;
    let shape = field("shape")?;
    let shape = shape
        .strip_prefix('(')
        .and_then(|s| s.split(')').next())
        .ok_or_else(|| bad("'shape' is not a tuple"))?;
    let mut n: u128 = 1;
    for d in shape.split(',').map(str::trim).filter(|d| !d.is_empty()) {
        let d: u128 = d.parse().map_err(|_| bad(&format!("shape entry '{d}'")))?;
        n = n.saturating_mul(d);
    }
    Ok((off + len, n.saturating_mul(item)))
}

/// Read a single-array `.npy` file as floats (f64 or f32), every entry finite.
pub fn read_npy_f64<D: Dimension>(path: &Path) -> Result<Array<f64, D>> {
    let open = || File::open(path).map_err(|e| Error::io(path, e));
    {
        use std::io::Read;
        let mut head = Vec::new();
        open()?
            .take(1 << 16)
            .read_to_end(&mut head)
            .map_err(|e| Error::io(path, e))?;
        let len = std::fs::metadata(path)
            .map_err(|e| Error::io(path, e))?
            .len();
        let (header_end, bytes) = npy_data_bytes(&head)
            .map_err(|m| Error::invalid(format!("{}: {m}", path.display())))?;
        let holds = len.saturating_sub(header_end as u64);
        if bytes > holds as u128 {
            return Err(Error::invalid(format!(
                "{}: the .npy header declares {bytes} bytes of data, but the file holds {holds}",
                path.display()
            )));
        }
    }
    let a: ArrayD<f64> = match ndarray_npy::ReadNpyExt::read_npy(BufReader::new(open()?)) {
        Ok(a) => a,
        Err(first) => {
            let r: std::result::Result<ArrayD<f32>, _> =
                ndarray_npy::ReadNpyExt::read_npy(BufReader::new(open()?));
            match r {
                Ok(a) => a.mapv(f64::from),
                Err(_) => {
                    return Err(Error::invalid(format!(
                        "{}: expected a float64 .npy array: {first}",
                        path.display()
                    )));
                }
            }
        }
    };
    let shape = a.shape().to_vec();
    let a = a.into_dimensionality::<D>().map_err(|_| {
        Error::invalid(format!(
            "{}: expected a {}-dimensional array, found shape {shape:?}",
            path.display(),
            D::NDIM.map_or("n".to_string(), |n| n.to_string())
        ))
    })?;
    if let Some((i, v)) = a.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(Error::invalid(format!(
            "{}: entry {i} (flat index) is {v}, expected a finite number",
            path.display()
        )));
    }
    Ok(a)
}

/// What a file is, told by its first bytes.
enum FileKind {
    /// A zip archive (an `.npz`).
    Npz,
    /// A `.npy` array.
    Npy,
    Other,
}

impl FileKind {
    fn of(path: &Path) -> Result<FileKind> {
        use std::io::Read;
        let mut magic = [0u8; 6];
        let n = File::open(path)
            .and_then(|mut f| f.read(&mut magic))
            .map_err(|e| Error::io(path, e))?;
        Ok(match &magic[..n] {
            [b'P', b'K', ..] => FileKind::Npz,
            b"\x93NUMPY" => FileKind::Npy,
            _ => FileKind::Other,
        })
    }
}

/// A float vector from a `.npy` file, or from key `key` of an `.npz` file. The kind is told
/// by the file's first bytes (a zip archive or a `.npy` header), not by its name, so a
/// misnamed file still reads, and anything else is one clear error.
pub fn read_vector(path: &Path, key: &str) -> Result<ndarray::Array1<f64>> {
    match FileKind::of(path)? {
        FileKind::Npz => NpzIn::open(path)?.f64_array::<ndarray::Ix1>(key),
        FileKind::Npy => read_npy_f64::<ndarray::Ix1>(path),
        FileKind::Other => Err(Error::invalid(format!(
            "{}: expected a numpy .npy array or an .npz archive with key `{key}`",
            path.display()
        ))),
    }
}

/// A read-only map of an `.npz` file and where its uncompressed members' bytes lie: large
/// arrays are then read in place, without a copy.
pub(crate) struct MappedNpz {
    map: memmap2::Mmap,
    /// (key without `.npy`, offset of the data, length) of each stored member.
    members: Vec<(String, usize, usize)>,
}

impl MappedNpz {
    /// `None` when the file cannot be mapped or is not a zip archive.
    pub(crate) fn open(path: &Path) -> Option<MappedNpz> {
        let file = File::open(path).ok()?;
        // SAFETY: a private read-only map, dropped once the arrays are read. A file rewritten
        // meanwhile the way irl (and any atomic writer) writes, a new file renamed over the
        // path, leaves the mapped one whole (tested below); only another program truncating
        // this very file during the read could make it fault, mmap's known caveat.
        let map = unsafe { memmap2::Mmap::map(&file) }.ok()?;
        let mut members = Vec::new();
        {
            let mut zip = zip::ZipArchive::new(std::io::Cursor::new(&map[..])).ok()?;
            for i in 0..zip.len() {
                let f = zip.by_index_raw(i).ok()?;
                if f.compression() != zip::CompressionMethod::Stored {
                    continue;
                }
                if let Some(key) = f.name().strip_suffix(".npy") {
                    members.push((key.to_string(), f.data_start() as usize, f.size() as usize));
                }
            }
        }
        Some(MappedNpz { map, members })
    }

    /// The data bytes of member `key` when it is a 1-D C-order little-endian int64 (`b'i'`) or
    /// float64 (`b'f'`) `.npy`; `None` otherwise.
    pub(crate) fn vector(&self, key: &str) -> Option<(u8, &[u8])> {
        let &(_, start, len) = self.members.iter().find(|m| m.0 == key)?;
        let b = self.map.get(start..start.checked_add(len)?)?;
        if b.len() < 10 || &b[..6] != b"\x93NUMPY" {
            return None;
        }
        let (header_len, off) = match b[6] {
            1 => (u16::from_le_bytes([b[8], b[9]]) as usize, 10),
            2 | 3 => (
                u32::from_le_bytes(b.get(8..12)?.try_into().ok()?) as usize,
                12,
            ),
            _ => return None,
        };
        let header = std::str::from_utf8(b.get(off..off + header_len)?).ok()?;
        let kind = if header.contains("'descr': '<i8'") {
            b'i'
        } else if header.contains("'descr': '<f8'") {
            b'f'
        } else {
            return None;
        };
        if !header.contains("'fortran_order': False") {
            return None;
        }
        let shape = header.split("'shape': (").nth(1)?;
        let n: usize = shape[..shape.find(')')?]
            .strip_suffix(',')?
            .trim()
            .parse()
            .ok()?;
        let data = b.get(off + header_len..)?;
        (data.len() == n.checked_mul(8)?).then_some((kind, data))
    }
}

/// The UTF-8 text stored as bytes (uint8) under `key` of the `.npz` at `path` (as `irl learn`
/// writes `stop` and `final_state`); `None` when the file is not an `.npz` or has no `key`.
pub fn read_text(path: &Path, key: &str) -> Result<Option<String>> {
    if !matches!(FileKind::of(path)?, FileKind::Npz) {
        return Ok(None);
    }
    let mut f = NpzIn::open(path)?;
    if !f.has(key) {
        return Ok(None);
    }
    let bytes = f.i64_array::<ndarray::Ix1>(key)?;
    let bytes: Option<Vec<u8>> = bytes.iter().map(|&b| u8::try_from(b).ok()).collect();
    bytes
        .and_then(|b| String::from_utf8(b).ok())
        .map(Some)
        .ok_or_else(|| f.err(key, "expected UTF-8 text stored as uint8 bytes"))
}

/// Write `path` atomically: `fill` writes into a temporary file in the same directory, which
/// is renamed onto `path` only when `fill` succeeds (and removed otherwise). A failure or a
/// kill leaves the old file or none, never a partial one. Atomic but not forced to disk: no
/// fsync (numpy's `savez` has none either), which would cost more than a whole `irl plan` of
/// a small gridworld (docs/design/defaults.md).
pub fn atomic_write<T>(
    path: &Path,
    fill: impl FnOnce(&mut BufWriter<File>) -> Result<T>,
) -> Result<T> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = path
        .file_name()
        .ok_or_else(|| Error::invalid(format!("{}: not a file path", path.display())))?;
    let tmp = dir.join(format!(
        ".{}.tmp{}",
        name.to_string_lossy(),
        std::process::id()
    ));
    let result = (|| {
        let file = File::create(&tmp).map_err(|e| Error::io(&tmp, e))?;
        let mut w = BufWriter::new(file);
        let out = fill(&mut w)?;
        let file = w
            .into_inner()
            .map_err(|e| Error::io(&tmp, e.into_error()))?;
        drop(file);
        std::fs::rename(&tmp, path).map_err(|e| Error::io(path, e))?;
        Ok(out)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Collects named arrays and writes them as one `.npz`, atomically.
pub struct NpzOut<'w> {
    writer: NpzWriter<&'w mut BufWriter<File>>,
}

impl NpzOut<'_> {
    /// Add an array under `key`.
    pub fn add<T, S, D>(&mut self, key: &str, a: &ndarray::ArrayBase<S, D>) -> Result<()>
    where
        T: WritableElement,
        S: ndarray::Data<Elem = T>,
        D: Dimension,
    {
        self.writer
            .add_array(key, a)
            .map_err(|e| npz_write_error(key, e))
    }

    /// Add a scalar (a 0-d array) under `key`.
    pub fn add_scalar<T: WritableElement + Clone>(&mut self, key: &str, v: T) -> Result<()> {
        self.add(key, &Array0::from_elem((), v))
    }
}

fn npz_write_error(key: &str, e: WriteNpzError) -> Error {
    Error::Numeric(format!("writing key `{key}`: {e}"))
}

/// Write an `.npz` at `path` atomically; `fill` adds the arrays.
pub fn write_npz(path: &Path, fill: impl FnOnce(&mut NpzOut<'_>) -> Result<()>) -> Result<()> {
    atomic_write(path, |w| {
        let mut out = NpzOut {
            writer: NpzWriter::new(w),
        };
        fill(&mut out)?;
        let w = out
            .writer
            .finish()
            .map_err(|e| Error::io(path, std::io::Error::other(e.to_string())))?;
        w.flush().map_err(|e| Error::io(path, e))?;
        Ok(())
    })
}

/// Write a single array as `.npy` at `path`, atomically.
pub fn write_npy<T, S, D>(path: &Path, a: &ndarray::ArrayBase<S, D>) -> Result<()>
where
    T: WritableElement,
    S: ndarray::Data<Elem = T>,
    D: Dimension,
{
    atomic_write(path, |w| {
        ndarray_npy::WriteNpyExt::write_npy(a, &mut *w)
            .map_err(|e| Error::io(path, std::io::Error::other(e.to_string())))
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::{Array1, Array2, Ix1, Ix2, array};

    /// The map's justification: rewriting the input as `irl` writes every file (a temporary
    /// file renamed over it), even shorter, while it is mapped, leaves the map reading the
    /// old bytes, without a fault.
    #[test]
    fn a_mapped_file_rewritten_atomically_keeps_its_bytes() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("m.npz");
        let big = Array1::from_iter((0..100_000).map(|i| i as f64));
        write_npz(&p, |o| o.add("x", &big)).unwrap();
        let map = MappedNpz::open(&p).unwrap();
        write_npz(&p, |o| o.add("x", &array![1.0f64])).unwrap();
        let (kind, bytes) = map.vector("x").unwrap();
        assert_eq!(kind, b'f');
        assert_eq!(bytes.len(), 8 * 100_000);
        let last = f64::from_le_bytes(bytes[bytes.len() - 8..].try_into().unwrap());
        assert_eq!(last, 99_999.0);
        assert_eq!(
            NpzIn::open(&p)
                .unwrap()
                .f64_array::<Ix1>("x")
                .unwrap()
                .len(),
            1
        );
    }

    #[test]
    fn round_trip_and_dtype_leniency() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.npz");
        write_npz(&p, |o| {
            o.add("x", &array![[1.0f64, 2.0], [3.0, 4.0]])?;
            o.add("y", &array![1.5f32, 2.5])?;
            o.add("i", &array![1i32, 2, 3])?;
            o.add_scalar("h", 7i64)?;
            o.add("b", &array![true, false])
        })
        .unwrap();
        let mut f = NpzIn::open(&p).unwrap();
        let x: Array2<f64> = f.f64_array::<Ix2>("x").unwrap();
        assert_eq!(x[[1, 0]], 3.0);
        let y: Array1<f64> = f.f64_array::<Ix1>("y").unwrap();
        assert_eq!(y[1], 2.5);
        assert_eq!(f.i64_array::<Ix1>("i").unwrap()[2], 3);
        assert_eq!(f.i64_scalar("h").unwrap(), 7);
        assert!(!f.bool_array::<Ix1>("b").unwrap()[1]);
        let e = f.f64_array::<Ix1>("x").unwrap_err().to_string();
        assert!(e.contains("key `x`") && e.contains("1-dimensional"), "{e}");
        let e = f.f64_array::<Ix1>("nope").unwrap_err().to_string();
        assert!(e.contains("missing key `nope`"), "{e}");
        // no temporary file is left behind
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    #[test]
    fn read_vector_tells_npy_from_npz_by_content() {
        let dir = tempfile::tempdir().unwrap();
        let (npy, npz) = (dir.path().join("r.npy"), dir.path().join("r.npz"));
        write_npy(&npy, &array![1.0, 2.0]).unwrap();
        write_npz(&npz, |o| o.add("reward", &array![3.0, 4.0])).unwrap();
        assert_eq!(read_vector(&npy, "reward").unwrap(), array![1.0, 2.0]);
        assert_eq!(read_vector(&npz, "reward").unwrap(), array![3.0, 4.0]);
        // a misnamed file still reads by its content
        let odd = dir.path().join("r.dat");
        std::fs::copy(&npz, &odd).unwrap();
        assert_eq!(read_vector(&odd, "reward").unwrap(), array![3.0, 4.0]);
        let e = read_vector(&npz, "nope").unwrap_err().to_string();
        assert!(e.contains("missing key `nope`"), "{e}");
        let junk = dir.path().join("j.npy");
        std::fs::write(&junk, b"hello world").unwrap();
        let e = read_vector(&junk, "reward").unwrap_err();
        assert!(
            e.is_bad_input() && e.to_string().contains("expected a numpy"),
            "{e}"
        );
    }

    #[test]
    fn not_a_zip_is_invalid() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("bad.npz");
        std::fs::write(&p, b"hello").unwrap();
        let e = NpzIn::open(&p).err().unwrap();
        assert!(e.is_bad_input());
        assert!(e.to_string().contains("not a numpy .npz"), "{e}");
    }

    #[test]
    fn nonfinite_is_rejected_with_index() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("n.npz");
        write_npz(&p, |o| o.add("r", &array![0.0, f64::NAN])).unwrap();
        let e = NpzIn::open(&p)
            .unwrap()
            .f64_array::<Ix1>("r")
            .unwrap_err()
            .to_string();
        assert!(e.contains("entry 1") && e.contains("NaN"), "{e}");
    }

    #[test]
    fn failed_write_leaves_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("f.npz");
        let r = write_npz(&p, |o| {
            o.add("x", &array![1.0])?;
            Err(Error::invalid("stop"))
        });
        assert!(r.is_err());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }
}
