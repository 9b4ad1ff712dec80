//! A bounds-checked little-endian reader over the file's bytes. Every read names the field it
//! is reading, so a short or corrupt file is reported as "truncated in `<field>`" at an offset,
//! and every length read from the file is checked against the bytes remaining before anything
//! is allocated for it.

use super::error::Malformed;

/// A position in the file's bytes.
#[derive(Clone)]
pub(crate) struct Cursor<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> Cursor<'a> {
    /// A cursor at `pos` of `bytes`.
    pub fn new(bytes: &'a [u8], pos: usize) -> Self {
        Self { bytes, pos: pos.min(bytes.len()) }
    }

    /// The byte offset of the next read.
    pub fn pos(&self) -> usize {
        self.pos
    }

    /// Bytes left after the position.
    pub fn remaining(&self) -> usize {
        self.bytes.len() - self.pos
    }

    /// An error at the current position.
    pub fn error(&self, problem: impl Into<String>) -> Malformed {
        Malformed::at(self.pos, problem)
    }

    /// The next `n` bytes, which `what` describes.
    pub fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], Malformed> {
        if n > self.remaining() {
            return Err(
                self.error(format!("truncated: {what} needs {n} bytes but only {} remain", self.remaining()))
            );
        }
        let slice = &self.bytes[self.pos..self.pos + n];
        self.pos += n;
        Ok(slice)
    }

    /// Fails unless `count` items of `item_bytes` each could still fit in the file.
    pub fn check_fits(&self, count: u64, item_bytes: u64, what: &str) -> Result<(), Malformed> {
        match count.checked_mul(item_bytes) {
            Some(need) if need <= self.remaining() as u64 => Ok(()),
            _ => Err(self.error(format!(
                "{what}: {count} entries of at least {item_bytes} bytes cannot fit in the {} bytes left",
                self.remaining()
            ))),
        }
    }

    fn array<const N: usize>(&mut self, what: &str) -> Result<[u8; N], Malformed> {
        Ok(self.take(N, what)?.try_into().expect("take returned N bytes"))
    }

    /// One byte.
    pub fn u8(&mut self, what: &str) -> Result<u8, Malformed> {
        Ok(self.take(1, what)?[0])
    }

    /// A little-endian `u32`.
    pub fn u32(&mut self, what: &str) -> Result<u32, Malformed> {
        self.array(what).map(u32::from_le_bytes)
    }

    /// A little-endian `i32`.
    pub fn i32(&mut self, what: &str) -> Result<i32, Malformed> {
        self.array(what).map(i32::from_le_bytes)
    }

    /// A little-endian `i64`.
    pub fn i64(&mut self, what: &str) -> Result<i64, Malformed> {
        self.array(what).map(i64::from_le_bytes)
    }

    /// A little-endian `f32`.
    pub fn f32(&mut self, what: &str) -> Result<f32, Malformed> {
        self.array(what).map(f32::from_le_bytes)
    }

    /// A little-endian `f64`.
    pub fn f64(&mut self, what: &str) -> Result<f64, Malformed> {
        self.array(what).map(f64::from_le_bytes)
    }

    /// Three little-endian `i32`: a coordinate.
    pub fn coord(&mut self, what: &str) -> Result<[i32; 3], Malformed> {
        Ok([self.i32(what)?, self.i32(what)?, self.i32(what)?])
    }

    /// Three little-endian `f64`: a `Vec3d`.
    pub fn vec3d(&mut self, what: &str) -> Result<[f64; 3], Malformed> {
        Ok([self.f64(what)?, self.f64(what)?, self.f64(what)?])
    }

    /// `words` little-endian `u64`: a node's bit mask.
    pub fn mask(&mut self, words: usize, what: &str) -> Result<Vec<u64>, Malformed> {
        let raw = self.take(words * 8, what)?;
        Ok(raw.chunks_exact(8).map(|w| u64::from_le_bytes(w.try_into().expect("8 bytes"))).collect())
    }

    /// OpenVDB's string: a `u32` length, then that many bytes (not NUL-terminated).
    pub fn string(&mut self, what: &str) -> Result<String, Malformed> {
        let start = self.pos;
        let len = self.u32(what)? as usize;
        let raw = self.take(len, what)?;
        String::from_utf8(raw.to_vec())
            .map_err(|_| Malformed::at(start, format!("{what} is not valid UTF-8")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_little_endian_and_reports_truncation_with_the_field() {
        let bytes = [1, 0, 0, 0, 0xff, 0xff, 0xff, 0xff, 3, 0, 0, 0, b'a', b'b'];
        let mut c = Cursor::new(&bytes, 0);
        assert_eq!(c.u32("a").unwrap(), 1);
        assert_eq!(c.i32("b").unwrap(), -1);
        let e = c.string("grid name").unwrap_err();
        assert_eq!(e.offset, 12);
        assert!(e.problem.contains("grid name needs 3 bytes but only 2 remain"), "{}", e.problem);
        assert!(c.check_fits(u64::MAX, 2, "tiles").is_err());
    }
}
