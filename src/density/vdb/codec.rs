//! How OpenVDB stores a node's values (`io/Compression.h`): a per-node byte saying which
//! inactive values were left out and how to restore them, then the kept values as one chunk —
//! raw, zlib or Blosc — of 32-bit or half floats.
//!
//! Reading happens in two steps so leaves can be decoded in parallel: [`locate`] walks the
//! bytes of one node (cheap: chunk sizes are stored in front of compressed data), and
//! [`NodeValues::decode`] inflates and scatters them into the node's value array.

use std::fmt;

use half::f16;

use super::blosc;
use super::cursor::Cursor;
use super::error::Malformed;

/// The file's `io::COMPRESS_*` flags for one grid.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Compression(pub u32);

impl Compression {
    /// zlib-compressed value chunks.
    pub const ZIP: u32 = 0x1;
    /// Inactive values left out where the per-node byte allows it.
    pub const ACTIVE_MASK: u32 = 0x2;
    /// Blosc-compressed value chunks.
    pub const BLOSC: u32 = 0x4;

    /// Fails for flags OpenVDB does not define.
    pub(crate) fn checked(flags: u32, at: usize) -> Result<Self, Malformed> {
        if flags & !(Self::ZIP | Self::ACTIVE_MASK | Self::BLOSC) != 0 {
            return Err(Malformed::at(at, format!("unknown compression flags {flags:#x}")));
        }
        Ok(Self(flags))
    }

    fn active_mask(self) -> bool {
        self.0 & Self::ACTIVE_MASK != 0
    }

    /// The chunk codec: Blosc wins over zlib when both bits are set, as in OpenVDB's reader.
    pub fn codec(self) -> &'static str {
        if self.0 & Self::BLOSC != 0 {
            "blosc"
        } else if self.0 & Self::ZIP != 0 {
            "zip"
        } else {
            "none"
        }
    }
}

impl fmt::Display for Compression {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.codec())?;
        if self.active_mask() {
            f.write_str(" + active mask")?;
        }
        Ok(())
    }
}

/// The per-node byte: which inactive values were dropped and how they come back.
pub const NODE_CASES: [&str; 7] = [
    "NO_MASK_OR_INACTIVE_VALS",
    "NO_MASK_AND_MINUS_BG",
    "NO_MASK_AND_ONE_INACTIVE_VAL",
    "MASK_AND_NO_INACTIVE_VALS",
    "MASK_AND_ONE_INACTIVE_VAL",
    "MASK_AND_TWO_INACTIVE_VALS",
    "NO_MASK_AND_ALL_VALS",
];
const NO_MASK_OR_INACTIVE_VALS: u8 = 0;
const NO_MASK_AND_ONE_INACTIVE_VAL: u8 = 2;
const MASK_AND_NO_INACTIVE_VALS: u8 = 3;
const MASK_AND_ONE_INACTIVE_VAL: u8 = 4;
const MASK_AND_TWO_INACTIVE_VALS: u8 = 5;
const NO_MASK_AND_ALL_VALS: u8 = 6;

/// How the kept values are stored.
#[derive(Clone, Copy, Debug)]
enum Chunk<'a> {
    /// Nothing stored (a half-float node that keeps no values).
    Empty,
    /// Plain little-endian values.
    Raw(&'a [u8]),
    /// A zlib stream.
    Zip(&'a [u8]),
    /// A Blosc buffer.
    Blosc(&'a [u8]),
}

/// One node's stored values, located but not yet decoded.
#[derive(Clone, Debug)]
pub(crate) struct NodeValues<'a> {
    /// The per-node case (an index of [`NODE_CASES`]).
    pub case: u8,
    inactive: [f32; 2],
    selection: Option<&'a [u8]>,
    stored: usize,
    half: bool,
    chunk: Chunk<'a>,
    /// Offset of the chunk, for errors.
    offset: usize,
}

/// Walks one node's stored values: `count` values of which `active` are active; returns them
/// located, with the cursor past them.
pub(crate) fn locate<'a>(
    cur: &mut Cursor<'a>,
    compression: Compression,
    half: bool,
    background: f32,
    count: usize,
    active: usize,
) -> Result<NodeValues<'a>, Malformed> {
    let case = cur.u8("per-node compression byte")?;
    if case as usize >= NODE_CASES.len() {
        return Err(Malformed::at(
            cur.pos() - 1,
            format!("per-node compression byte {case} is not one of 0-6"),
        ));
    }
    let mut inactive = [if case == NO_MASK_OR_INACTIVE_VALS { background } else { -background }, background];
    if matches!(case, NO_MASK_AND_ONE_INACTIVE_VAL | MASK_AND_ONE_INACTIVE_VAL | MASK_AND_TWO_INACTIVE_VALS) {
        // Always full floats, even in a half-float grid (OpenVDB writes them truncated to half).
        inactive[0] = cur.f32("inactive value")?;
        if case == MASK_AND_TWO_INACTIVE_VALS {
            inactive[1] = cur.f32("second inactive value")?;
        }
    }
    let selection = match case {
        MASK_AND_NO_INACTIVE_VALS | MASK_AND_ONE_INACTIVE_VAL | MASK_AND_TWO_INACTIVE_VALS => {
            Some(cur.take(count / 8, "inactive-value selection mask")?)
        }
        _ => None,
    };
    let stored = if compression.active_mask() && case != NO_MASK_AND_ALL_VALS { active } else { count };
    let value_bytes = if half { 2 } else { 4 };
    let nbytes = stored * value_bytes;
    let offset = cur.pos();
    let chunk = if half && stored == 0 {
        // OpenVDB's half reader returns before touching the stream when nothing is kept.
        Chunk::Empty
    } else if compression.0 & (Compression::BLOSC | Compression::ZIP) != 0 {
        let size = cur.i64("compressed chunk size")?;
        if size <= 0 {
            // A negative size marks data stored uncompressed.
            if size.unsigned_abs() != nbytes as u64 {
                return Err(Malformed::at(
                    offset,
                    format!(
                        "uncompressed chunk of {} bytes where {nbytes} were expected",
                        size.unsigned_abs()
                    ),
                ));
            }
            Chunk::Raw(cur.take(nbytes, "uncompressed node values")?)
        } else {
            let data = cur.take(usize::try_from(size).unwrap_or(usize::MAX), "compressed node values")?;
            if compression.0 & Compression::BLOSC != 0 { Chunk::Blosc(data) } else { Chunk::Zip(data) }
        }
    } else {
        Chunk::Raw(cur.take(nbytes, "node values")?)
    };
    Ok(NodeValues { case, inactive, selection, stored, half, chunk, offset })
}

/// Buffers and a zlib state reused across the nodes one thread decodes: a fresh inflater
/// zeroes tens of kilobytes, more than a leaf's whole payload.
pub(crate) struct Scratch {
    inflater: flate2::Decompress,
    bytes: Vec<u8>,
    blosc: Vec<u8>,
}

impl Default for Scratch {
    fn default() -> Self {
        Self { inflater: flate2::Decompress::new(true), bytes: Vec::new(), blosc: Vec::new() }
    }
}

impl NodeValues<'_> {
    /// Decodes into `out` (the node's `count` values, in OpenVDB's order) given its value mask.
    pub fn decode(
        &self,
        value_mask: &[u64],
        out: &mut [f32],
        scratch: &mut Scratch,
    ) -> Result<(), Malformed> {
        let value_bytes = if self.half { 2 } else { 4 };
        let nbytes = self.stored * value_bytes;
        let raw: &[u8] = match self.chunk {
            Chunk::Empty => &[],
            Chunk::Raw(raw) => raw,
            Chunk::Zip(data) => {
                scratch.bytes.resize(nbytes, 0);
                inflate_exact(&mut scratch.inflater, data, &mut scratch.bytes)
                    .map_err(|p| Malformed::at(self.offset, p))?;
                &scratch.bytes
            }
            Chunk::Blosc(data) => {
                scratch.bytes.resize(nbytes, 0);
                blosc::decompress_exact(data, &mut scratch.bytes, &mut scratch.blosc)
                    .map_err(|p| Malformed::at(self.offset, p))?;
                &scratch.bytes
            }
        };
        debug_assert_eq!(raw.len(), nbytes);
        let value = |i: usize| -> f32 {
            if self.half {
                f16::from_le_bytes([raw[2 * i], raw[2 * i + 1]]).to_f32()
            } else {
                f32::from_le_bytes(raw[4 * i..4 * i + 4].try_into().expect("4 bytes"))
            }
        };
        if self.stored == out.len() {
            for (i, v) in out.iter_mut().enumerate() {
                *v = value(i);
            }
            return Ok(());
        }
        // Only the active values were kept: scatter them and restore the inactive ones.
        let mut next = 0;
        for (i, v) in out.iter_mut().enumerate() {
            if value_mask[i / 64] >> (i % 64) & 1 == 1 {
                *v = value(next);
                next += 1;
            } else {
                let selected = self.selection.is_some_and(|s| s[i / 8] >> (i % 8) & 1 == 1);
                *v = self.inactive[selected as usize];
            }
        }
        debug_assert_eq!(next, self.stored);
        Ok(())
    }
}

/// Inflates a zlib stream into exactly `out.len()` bytes: a stream that ends early, runs past
/// (a decompression bomb) or is corrupt is an error, and nothing beyond `out` is allocated.
pub(crate) fn inflate_exact(z: &mut flate2::Decompress, data: &[u8], out: &mut [u8]) -> Result<(), String> {
    z.reset(true);
    let status = z
        .decompress(data, out, flate2::FlushDecompress::Finish)
        .map_err(|e| format!("corrupt zlib chunk: {e}"))?;
    let produced = z.total_out() as usize;
    match status {
        flate2::Status::StreamEnd if produced == out.len() => Ok(()),
        flate2::Status::StreamEnd => {
            Err(format!("zlib chunk inflates to {produced} bytes where {} were expected", out.len()))
        }
        _ if produced == out.len() => {
            Err(format!("zlib chunk inflates to more than the {} bytes expected", out.len()))
        }
        _ => Err(format!("zlib chunk is truncated: {produced} of {} bytes inflated", out.len())),
    }
}

#[cfg(test)]
mod tests {
    use std::io::Write;

    use super::*;

    fn zlib(bytes: &[u8]) -> Vec<u8> {
        let mut e = flate2::write::ZlibEncoder::new(Vec::new(), flate2::Compression::default());
        e.write_all(bytes).unwrap();
        e.finish().unwrap()
    }

    #[test]
    fn inflate_refuses_bombs_and_short_streams() {
        let data = zlib(&[7u8; 4096]);
        let z = &mut flate2::Decompress::new(true);
        let mut exact = vec![0u8; 4096];
        inflate_exact(z, &data, &mut exact).unwrap();
        assert!(exact.iter().all(|&b| b == 7));
        let mut small = vec![0u8; 2048];
        assert!(inflate_exact(z, &data, &mut small).unwrap_err().contains("more than"));
        let mut big = vec![0u8; 8192];
        assert!(inflate_exact(z, &data, &mut big).unwrap_err().contains("4096 bytes where 8192"));
        assert!(inflate_exact(z, &data[..data.len() / 2], &mut exact).is_err());
        // The reused state decodes a good stream again after the failures.
        inflate_exact(z, &data, &mut exact).unwrap();
    }

    #[test]
    fn mask_compressed_node_scatters_active_values_and_restores_inactive_ones() {
        // Case 4: one stored inactive value 0.5, and the background where the selection mask is
        // set (OpenVDB's writer selects the background, its reader restores it so).
        let count = 64;
        let mut bytes = vec![MASK_AND_ONE_INACTIVE_VAL];
        bytes.extend(0.5f32.to_le_bytes());
        let selection: u64 = 0b1000; // voxel 3 holds the background
        bytes.extend(selection.to_le_bytes());
        bytes.extend(1.5f32.to_le_bytes());
        bytes.extend(2.5f32.to_le_bytes());
        let value_mask = [0b0110u64]; // voxels 1 and 2 active
        let mut cur = Cursor::new(&bytes, 0);
        let node = locate(&mut cur, Compression(Compression::ACTIVE_MASK), false, 0.25, count, 2).unwrap();
        assert_eq!(cur.remaining(), 0);
        let mut out = vec![0.0; count];
        node.decode(&value_mask, &mut out, &mut Scratch::default()).unwrap();
        assert_eq!(&out[..5], &[0.5, 1.5, 2.5, 0.25, 0.5]);
    }
}
