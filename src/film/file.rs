//! The film file: a [`Film`]'s exact sums with the pass range they hold and what they were
//! rendered from, written by `kiri render --checkpoint` and `--partial` and read by
//! `--resume` and `kiri merge`. The layout is documented byte by byte in
//! `docs/checkpoint-format.md`: magic, format version, total length, a header (Kiri's
//! version, image size, passes, fixed-point bits, exposure, dropped-sample counts, the
//! identity entries), one 104-byte record per pixel, and a SHA-256 of every byte before it.
//!
//! Reading checks the magic, the version and the declared length against the file's, then
//! the checksum over the whole file, and only then parses; every length field is checked
//! against the bytes that remain before anything is allocated. Writing is atomic: a temporary
//! file in the same folder, fsync, rename over the target, fsync of the folder, so a crash at
//! any moment leaves either the old file or the new one, never a torn one.

use std::fs::File;
use std::io::{self, BufReader, BufWriter, Read, Write};
use std::ops::Range;
use std::path::{Path, PathBuf};

use sha2::{Digest, Sha256};

use super::{BadSamples, FIXED_POINT_BITS, Film, PixelStats};
use crate::camera::MAX_IMAGE_SIDE;

/// The first eight bytes of every film file.
pub const MAGIC: [u8; 8] = *b"KIRIFILM";

/// The layout version this Kiri writes and reads.
pub const FORMAT_VERSION: u32 = 1;

/// Magic, format version, total length, header length.
const PREAMBLE_BYTES: u64 = 8 + 4 + 8 + 4;
/// One pixel: accepted count, three sums, three sums of squares.
pub const RECORD_BYTES: u64 = 8 + 6 * 16;
/// SHA-256.
const CHECKSUM_BYTES: u64 = 32;
/// Bounds that keep a corrupted length field from allocating absurdly.
const MAX_HEADER_BYTES: u64 = 16 << 20;
const MAX_STRING_BYTES: u64 = 1 << 20;
const MAX_ENTRIES: u32 = 4096;

/// What a film was rendered from: ordered `(what, value)` entries — the resolved scene and
/// every setting that changes the image, each as readable text or, when long, as a digest.
/// Two films can be resumed into or merged with each other only if their identities are
/// equal; when they are not, [`differences`](Self::differences) says what differs.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Identity {
    entries: Vec<(String, String)>,
}

impl Identity {
    /// No entries.
    pub fn new() -> Self {
        Self::default()
    }

    /// Appends an entry.
    pub fn push(&mut self, what: impl Into<String>, value: impl Into<String>) {
        self.entries.push((what.into(), value.into()));
    }

    /// The entries, in order.
    pub fn entries(&self) -> &[(String, String)] {
        &self.entries
    }

    /// One line per differing entry, `what: <value in self> vs <value in other>`, naming the
    /// two sides `self_name` and `other_name`; empty when the identities are equal.
    pub fn differences(&self, other: &Identity, self_name: &str, other_name: &str) -> Vec<String> {
        let find =
            |id: &Identity, key: &str| id.entries.iter().find(|(k, _)| k == key).map(|(_, v)| v.clone());
        let mut keys: Vec<&str> = self.entries.iter().map(|(k, _)| k.as_str()).collect();
        for (k, _) in &other.entries {
            if !keys.contains(&k.as_str()) {
                keys.push(k);
            }
        }
        keys.into_iter()
            .filter_map(|k| {
                let (a, b) = (find(self, k), find(other, k));
                (a != b).then(|| {
                    let show = |v: Option<String>| v.unwrap_or_else(|| "(absent)".into());
                    format!("{k}: {} in {self_name}, {} in {other_name}", show(a), show(b))
                })
            })
            .collect()
    }
}

/// What a film was rendered from and by: the header of its file beside the film itself.
#[derive(Clone, Debug, PartialEq)]
pub struct Provenance {
    /// The Kiri version that rendered it (`CARGO_PKG_VERSION`).
    pub kiri_version: String,
    /// The scene and settings ([`Identity`]).
    pub identity: Identity,
    /// PNG exposure in stops (does not change the EXR, so it is not part of the identity).
    pub exposure: f32,
}

/// The contents of a checkpoint or partial file.
#[derive(Clone, Debug, PartialEq)]
pub struct FilmFile {
    /// What the film was rendered from.
    pub provenance: Provenance,
    /// The sums, their pass range and dropped-sample counts.
    pub film: Film,
}

/// What is wrong with a film file.
#[derive(Debug, thiserror::Error)]
pub enum FilmFileProblem {
    /// Reading or writing failed.
    #[error("{0}")]
    Io(#[from] io::Error),
    /// Shorter than the fixed preamble.
    #[error("truncated: {0} bytes, fewer than the {min} bytes of preamble and checksum", min = PREAMBLE_BYTES + CHECKSUM_BYTES)]
    Short(u64),
    /// Not a film file at all.
    #[error("not a Kiri film file (checkpoint or partial render): the magic bytes are wrong")]
    Magic,
    /// Written by a Kiri with another layout.
    #[error("film file format version {0}; this Kiri reads version {FORMAT_VERSION}")]
    Version(u32),
    /// The length in the preamble is not the file's.
    #[error("truncated or extended: the file has {actual} bytes, its preamble says {declared}")]
    Length {
        /// From the preamble.
        declared: u64,
        /// On disk.
        actual: u64,
    },
    /// The SHA-256 does not match the bytes.
    #[error("checksum mismatch: the file is corrupted")]
    Checksum,
    /// The checksum matches but a field is impossible (a writer bug, not a disk error).
    #[error("malformed: {0}")]
    Malformed(String),
}

/// A film file that could not be read or written, with its path.
#[derive(Debug, thiserror::Error)]
#[error("film file {}: {problem}", path.display())]
pub struct FilmFileError {
    /// The file.
    pub path: PathBuf,
    /// What is wrong.
    pub problem: FilmFileProblem,
}

fn malformed(what: impl Into<String>) -> FilmFileProblem {
    FilmFileProblem::Malformed(what.into())
}

impl Provenance {
    /// Writes `film` with this header to `path` atomically (see the module doc); returns the
    /// file's size in bytes.
    pub fn save_atomically(&self, film: &Film, path: &Path) -> Result<u64, FilmFileError> {
        let at = |problem: FilmFileProblem| FilmFileError { path: path.to_owned(), problem };
        let name = path.file_name().ok_or_else(|| at(malformed("the path names no file")))?;
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_owned(),
            _ => PathBuf::from("."),
        };
        let tmp = dir.join(format!(".{}.tmp", name.to_string_lossy()));
        let write = || -> io::Result<u64> {
            // A large buffer: a film of 512² pixels is 27 MB, written in few system calls.
            let mut w = BufWriter::with_capacity(1 << 20, File::create(&tmp)?);
            let bytes = self.write_to(film, &mut w)?;
            let file = w.into_inner().map_err(|e| e.into_error())?;
            file.sync_all()?;
            drop(file);
            std::fs::rename(&tmp, path)?;
            // The rename is durable only once the folder's entry is.
            #[cfg(unix)]
            File::open(&dir)?.sync_all()?;
            Ok(bytes)
        };
        write().map_err(|e| at(e.into()))
    }

    /// Writes the file's bytes for `film` to `w`; returns how many.
    pub fn write_to(&self, film: &Film, w: &mut impl Write) -> io::Result<u64> {
        let header = self.header(film);
        let total =
            PREAMBLE_BYTES + header.len() as u64 + film.pixels.len() as u64 * RECORD_BYTES + CHECKSUM_BYTES;
        let mut out = HashingWriter { inner: w, hasher: Sha256::new() };
        out.write_all(&MAGIC)?;
        out.write_all(&FORMAT_VERSION.to_le_bytes())?;
        out.write_all(&total.to_le_bytes())?;
        out.write_all(&(header.len() as u32).to_le_bytes())?;
        out.write_all(&header)?;
        let mut record = [0u8; RECORD_BYTES as usize];
        for p in &film.pixels {
            let (sum, sum_sq, n) = p.raw();
            record[..8].copy_from_slice(&n.to_le_bytes());
            for (k, v) in sum.iter().chain(&sum_sq).enumerate() {
                record[8 + 16 * k..24 + 16 * k].copy_from_slice(&v.to_le_bytes());
            }
            out.write_all(&record)?;
        }
        let digest = out.hasher.finalize();
        out.inner.write_all(&digest)?;
        Ok(total)
    }

    fn header(&self, film: &Film) -> Vec<u8> {
        let mut h = Vec::new();
        let put_str = |h: &mut Vec<u8>, s: &str| {
            h.extend_from_slice(&(s.len() as u32).to_le_bytes());
            h.extend_from_slice(s.as_bytes());
        };
        put_str(&mut h, &self.kiri_version);
        for v in [film.width, film.height, film.passes.start, film.passes.end, FIXED_POINT_BITS] {
            h.extend_from_slice(&v.to_le_bytes());
        }
        h.extend_from_slice(&self.exposure.to_le_bytes());
        for v in [film.bad.nan, film.bad.infinite, film.bad.out_of_range] {
            h.extend_from_slice(&v.to_le_bytes());
        }
        h.extend_from_slice(&(self.identity.entries.len() as u32).to_le_bytes());
        for (k, v) in &self.identity.entries {
            put_str(&mut h, k);
            put_str(&mut h, v);
        }
        h
    }
}

impl FilmFile {
    /// Writes the file to `path` atomically ([`Provenance::save_atomically`]).
    pub fn save_atomically(&self, path: &Path) -> Result<u64, FilmFileError> {
        self.provenance.save_atomically(&self.film, path)
    }

    /// Writes the file's bytes to `w` ([`Provenance::write_to`]).
    pub fn write_to(&self, w: &mut impl Write) -> io::Result<u64> {
        self.provenance.write_to(&self.film, w)
    }

    /// Reads and checks the film file at `path`.
    pub fn read(path: &Path) -> Result<Self, FilmFileError> {
        let at = |problem: FilmFileProblem| FilmFileError { path: path.to_owned(), problem };
        let open = || File::open(path).map(BufReader::new).map_err(|e| at(e.into()));
        let len = std::fs::metadata(path).map_err(|e| at(e.into()))?.len();
        verify(open()?, len).map_err(at)?;
        parse(open()?, len).map_err(at)
    }

    /// Checks and parses a film file's bytes; `name` is how errors refer to it.
    pub fn decode(bytes: &[u8], name: &str) -> Result<Self, FilmFileError> {
        let at = |problem: FilmFileProblem| FilmFileError { path: name.into(), problem };
        verify(bytes, bytes.len() as u64).map_err(at)?;
        parse(bytes, bytes.len() as u64).map_err(at)
    }
}

struct HashingWriter<'a, W: Write> {
    inner: &'a mut W,
    hasher: Sha256,
}

impl<W: Write> Write for HashingWriter<'_, W> {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.hasher.update(&buf[..n]);
        Ok(n)
    }
    fn flush(&mut self) -> io::Result<()> {
        self.inner.flush()
    }
}

/// The preamble's checks and the checksum over the whole file of `len` bytes.
fn verify(mut r: impl Read, len: u64) -> Result<(), FilmFileProblem> {
    if len < PREAMBLE_BYTES + CHECKSUM_BYTES {
        return Err(FilmFileProblem::Short(len));
    }
    let mut preamble = [0u8; PREAMBLE_BYTES as usize];
    r.read_exact(&mut preamble)?;
    if preamble[..8] != MAGIC {
        return Err(FilmFileProblem::Magic);
    }
    let version = u32::from_le_bytes(preamble[8..12].try_into().expect("4 bytes"));
    if version != FORMAT_VERSION {
        return Err(FilmFileProblem::Version(version));
    }
    let declared = u64::from_le_bytes(preamble[12..20].try_into().expect("8 bytes"));
    if declared != len {
        return Err(FilmFileProblem::Length { declared, actual: len });
    }
    let mut hasher = Sha256::new();
    hasher.update(preamble);
    let mut rest = r.take(len - PREAMBLE_BYTES - CHECKSUM_BYTES);
    let mut buf = vec![0u8; 1 << 16];
    loop {
        let n = rest.read(&mut buf)?;
        if n == 0 {
            break;
        }
        hasher.update(&buf[..n]);
    }
    let mut r = rest.into_inner();
    let mut stored = [0u8; CHECKSUM_BYTES as usize];
    r.read_exact(&mut stored)?;
    if hasher.finalize()[..] != stored {
        return Err(FilmFileProblem::Checksum);
    }
    Ok(())
}

/// Reads fields from the header's bytes, each checked against what remains.
struct Fields<'a> {
    bytes: &'a [u8],
}

impl Fields<'_> {
    fn take(&mut self, n: u64, what: &str) -> Result<&[u8], FilmFileProblem> {
        if n > self.bytes.len() as u64 {
            return Err(malformed(format!(
                "{what} needs {n} bytes, the header has {} left",
                self.bytes.len()
            )));
        }
        let (head, tail) = self.bytes.split_at(n as usize);
        self.bytes = tail;
        Ok(head)
    }
    fn u32(&mut self, what: &str) -> Result<u32, FilmFileProblem> {
        Ok(u32::from_le_bytes(self.take(4, what)?.try_into().expect("4 bytes")))
    }
    fn u64(&mut self, what: &str) -> Result<u64, FilmFileProblem> {
        Ok(u64::from_le_bytes(self.take(8, what)?.try_into().expect("8 bytes")))
    }
    fn string(&mut self, what: &str) -> Result<String, FilmFileProblem> {
        let n = self.u32(what)? as u64;
        if n > MAX_STRING_BYTES {
            return Err(malformed(format!("{what} claims {n} bytes (at most {MAX_STRING_BYTES})")));
        }
        String::from_utf8(self.take(n, what)?.to_vec()).map_err(|_| malformed(format!("{what} is not UTF-8")))
    }
}

/// Parses a file of `len` bytes whose preamble and checksum [`verify`] accepted.
fn parse(mut r: impl Read, len: u64) -> Result<FilmFile, FilmFileProblem> {
    let mut preamble = [0u8; PREAMBLE_BYTES as usize];
    r.read_exact(&mut preamble)?;
    let header_len = u32::from_le_bytes(preamble[20..24].try_into().expect("4 bytes")) as u64;
    if header_len > MAX_HEADER_BYTES || header_len > len - PREAMBLE_BYTES - CHECKSUM_BYTES {
        return Err(malformed(format!("header length {header_len} does not fit a {len}-byte file")));
    }
    let mut header = vec![0u8; header_len as usize];
    r.read_exact(&mut header)?;
    let mut f = Fields { bytes: &header };
    let kiri_version = f.string("Kiri version")?;
    let (width, height) = (f.u32("width")?, f.u32("height")?);
    let passes: Range<u32> = f.u32("first pass")?..f.u32("end pass")?;
    let bits = f.u32("fixed-point bits")?;
    let exposure = f32::from_bits(f.u32("exposure")?);
    let bad = BadSamples {
        nan: f.u64("NaN count")?,
        infinite: f.u64("inf count")?,
        out_of_range: f.u64("range count")?,
    };
    let entries = f.u32("identity entry count")?;
    if entries > MAX_ENTRIES {
        return Err(malformed(format!("{entries} identity entries (at most {MAX_ENTRIES})")));
    }
    let mut identity = Identity::new();
    for _ in 0..entries {
        let what = f.string("identity key")?;
        let value = f.string("identity value")?;
        identity.push(what, value);
    }
    if !f.bytes.is_empty() {
        return Err(malformed(format!("{} unread header bytes", f.bytes.len())));
    }
    if !(1..=MAX_IMAGE_SIDE).contains(&width) || !(1..=MAX_IMAGE_SIDE).contains(&height) {
        return Err(malformed(format!("image size {width}x{height}")));
    }
    if passes.start > passes.end {
        return Err(malformed(format!("pass range {}..{} is reversed", passes.start, passes.end)));
    }
    if bits != FIXED_POINT_BITS {
        return Err(malformed(format!("{bits} fixed-point bits; this Kiri uses {FIXED_POINT_BITS}")));
    }
    if !exposure.is_finite() {
        return Err(malformed(format!("exposure {exposure}")));
    }
    let pixels = width as u64 * height as u64;
    let expected = PREAMBLE_BYTES + header_len + pixels * RECORD_BYTES + CHECKSUM_BYTES;
    if expected != len {
        return Err(malformed(format!("{width}x{height} pixels need a {expected}-byte file, it has {len}")));
    }
    let mut film = Film::starting_at(width, height, passes.start);
    film.passes = passes.clone();
    film.bad = bad;
    let mut record = [0u8; RECORD_BYTES as usize];
    for (i, px) in film.pixels.iter_mut().enumerate() {
        r.read_exact(&mut record)?;
        let n = u64::from_le_bytes(record[..8].try_into().expect("8 bytes"));
        let v: [i128; 6] = std::array::from_fn(|k| {
            i128::from_le_bytes(record[8 + 16 * k..24 + 16 * k].try_into().expect("16"))
        });
        if n > passes.len() as u64 || v[3..].iter().any(|&s| s < 0) {
            return Err(malformed(format!(
                "pixel {i}: {n} samples in {} passes, or a negative sum of squares",
                passes.len()
            )));
        }
        *px = PixelStats::from_raw([v[0], v[1], v[2]], [v[3], v[4], v[5]], n);
    }
    Ok(FilmFile { provenance: Provenance { kiri_version, identity, exposure }, film })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::color::Rgb;

    fn sample_file() -> FilmFile {
        let mut film = Film::starting_at(3, 2, 5);
        for pass in 0..4 {
            for (i, p) in film.pixels.iter_mut().enumerate() {
                let v = (i as f32 + 1.0) * 0.37 + pass as f32 * 1e-3;
                assert_eq!(p.add(Rgb::new(v, 2.0 * v, -v)), None);
            }
            film.passes.end += 1;
        }
        film.bad = BadSamples { nan: 3, infinite: 1, out_of_range: 2 };
        let mut identity = Identity::new();
        identity.push("seed", "7");
        identity.push("camera", "Camera { … }");
        FilmFile { provenance: Provenance { kiri_version: "0.1.0".into(), identity, exposure: -1.5 }, film }
    }

    fn encode(f: &FilmFile) -> Vec<u8> {
        let mut bytes = Vec::new();
        let n = f.write_to(&mut bytes).unwrap();
        assert_eq!(n, bytes.len() as u64);
        bytes
    }

    #[test]
    fn round_trip() {
        let f = sample_file();
        assert_eq!(FilmFile::decode(&encode(&f), "mem").unwrap(), f);
        let dir = std::env::temp_dir().join(format!("kiri-film-file-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("round-trip.kfilm");
        let bytes = f.save_atomically(&path).unwrap();
        assert_eq!(bytes, std::fs::metadata(&path).unwrap().len());
        assert_eq!(FilmFile::read(&path).unwrap(), f);
        assert!(!dir.join(".round-trip.kfilm.tmp").exists(), "the temporary file was renamed");
    }

    #[test]
    fn every_truncation_is_rejected() {
        let bytes = encode(&sample_file());
        for len in 0..bytes.len() {
            let err = FilmFile::decode(&bytes[..len], "cut").expect_err(&format!("{len} bytes accepted"));
            let ok = match err.problem {
                FilmFileProblem::Short(n) => n == len as u64 && n < PREAMBLE_BYTES + CHECKSUM_BYTES,
                FilmFileProblem::Length { declared, actual } => {
                    actual == len as u64 && declared == bytes.len() as u64
                }
                _ => false,
            };
            assert!(ok, "{len} bytes: {err}");
        }
        let mut longer = bytes.clone();
        longer.push(0);
        assert!(matches!(
            FilmFile::decode(&longer, "x").unwrap_err().problem,
            FilmFileProblem::Length { .. }
        ));
    }

    #[test]
    fn every_flipped_byte_is_rejected() {
        let bytes = encode(&sample_file());
        for i in 0..bytes.len() {
            for flip in [0x01u8, 0x80, 0xff] {
                let mut bad = bytes.clone();
                bad[i] ^= flip;
                let err =
                    FilmFile::decode(&bad, "flipped").expect_err(&format!("byte {i} ^ {flip:#x} accepted"));
                // Outside the preamble's fields, only the checksum can tell.
                if i >= PREAMBLE_BYTES as usize {
                    assert!(matches!(err.problem, FilmFileProblem::Checksum), "byte {i}: {err}");
                }
            }
        }
    }

    #[test]
    fn foreign_files_and_versions_are_named() {
        let mut bytes = encode(&sample_file());
        let err = FilmFile::decode(
            b"P6\n3 2\n255\n012345678901234567890123456789012345678901234567890123456789",
            "img.ppm",
        )
        .unwrap_err();
        assert!(err.to_string().contains("not a Kiri film file"), "{err}");
        bytes[8] = 9;
        let err = FilmFile::decode(&bytes, "future.kfilm").unwrap_err();
        assert_eq!(
            err.to_string(),
            "film file future.kfilm: film file format version 9; this Kiri reads version 1"
        );
        let missing = FilmFile::read(Path::new("no/such/film.kfilm")).unwrap_err();
        assert!(matches!(missing.problem, FilmFileProblem::Io(_)) && missing.to_string().contains("no/such"));
    }

    #[test]
    fn identity_differences_name_the_entries() {
        let mut a = Identity::new();
        a.push("seed", "1");
        a.push("camera", "c");
        let mut b = Identity::new();
        b.push("seed", "2");
        b.push("camera", "c");
        b.push("light", "l");
        assert!(a.differences(&a.clone(), "x", "y").is_empty());
        assert_eq!(
            a.differences(&b, "the checkpoint", "this render"),
            [
                "seed: 1 in the checkpoint, 2 in this render",
                "light: (absent) in the checkpoint, l in this render"
            ]
        );
    }
}
