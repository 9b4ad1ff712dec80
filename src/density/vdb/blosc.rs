//! A safe decoder for the Blosc 1 buffers OpenVDB writes (`bloscToStream`: LZ4, byte shuffle of
//! 4-byte items, one block). Written here rather than bound from c-blosc because c-blosc's
//! decompressor is not memory-safe on untrusted input (the `blosc` crate marks it `unsafe` for
//! that reason) and Kiri forbids unsafe code; every offset below is checked against the buffer.
//!
//! Layout (c-blosc `blosc.c`): a 16-byte header — format version (2), compressor version,
//! flags, item size, then `u32` uncompressed size, block size and total compressed size — then,
//! unless the buffer is a plain copy, one `i32` start offset per block. A block is `item size`
//! independently compressed streams ("splits") when it was split, else one; each stream is an
//! `i32` length and that many bytes, stored raw when the length equals the stream's size.
//! Shuffled blocks hold byte 0 of every item, then byte 1, and so on.

const HEADER_BYTES: usize = 16;
const DOSHUFFLE: u8 = 0x1;
const MEMCPYED: u8 = 0x2;
const DOBITSHUFFLE: u8 = 0x4;
const FUTURE_FLAG: u8 = 0x8;
const DONT_SPLIT: u8 = 0x10;
/// c-blosc splits only items up to this size, and only blocks of at least `MIN_BUFFERSIZE` items.
const MAX_SPLITS: usize = 16;
const MIN_BUFFERSIZE: usize = 128;

/// Decompresses `src` into exactly `out.len()` bytes; `scratch` holds shuffled blocks.
pub(crate) fn decompress_exact(src: &[u8], out: &mut [u8], scratch: &mut Vec<u8>) -> Result<(), String> {
    if src.len() < HEADER_BYTES {
        return Err(format!("Blosc chunk of {} bytes is shorter than its 16-byte header", src.len()));
    }
    let word = |i: usize| u32::from_le_bytes(src[i..i + 4].try_into().expect("4 bytes")) as usize;
    let (version, flags, typesize) = (src[0], src[2], src[3] as usize);
    let (nbytes, blocksize, cbytes) = (word(4), word(8), word(12));
    if version != 2 {
        return Err(format!("Blosc format version {version} is not supported (expected 2)"));
    }
    if nbytes != out.len() {
        return Err(format!("Blosc chunk holds {nbytes} bytes where {} were expected", out.len()));
    }
    if cbytes > src.len() || cbytes < HEADER_BYTES {
        return Err(format!("Blosc chunk claims {cbytes} compressed bytes but has {}", src.len()));
    }
    let src = &src[..cbytes];
    if nbytes == 0 {
        return Ok(());
    }
    if flags & FUTURE_FLAG != 0 || flags & DOBITSHUFFLE != 0 {
        return Err(format!("Blosc flags {flags:#04x} (bit shuffle or unknown) are not supported"));
    }
    if blocksize == 0 || typesize == 0 {
        return Err("Blosc chunk with a zero block or item size".into());
    }
    if flags & MEMCPYED != 0 {
        if cbytes != nbytes + HEADER_BYTES {
            return Err("Blosc plain-copy chunk has the wrong size".into());
        }
        out.copy_from_slice(&src[HEADER_BYTES..]);
        return Ok(());
    }
    let codec = Codec::from_flags(flags)?;
    let nblocks = nbytes.div_ceil(blocksize);
    if HEADER_BYTES + 4 * nblocks > cbytes {
        return Err(format!("Blosc chunk too short for its {nblocks} block offsets"));
    }
    scratch.resize(blocksize.min(nbytes), 0);
    for (j, dest) in out.chunks_mut(blocksize).enumerate() {
        let start = word(HEADER_BYTES + 4 * j);
        let leftover = dest.len() < blocksize;
        let shuffled = flags & DOSHUFFLE != 0 && typesize > 1;
        let split = flags & DONT_SPLIT == 0
            && typesize <= MAX_SPLITS
            && dest.len() / typesize >= MIN_BUFFERSIZE
            && !leftover;
        let nsplits = if split { typesize } else { 1 };
        let target: &mut [u8] = if shuffled { &mut scratch[..dest.len()] } else { dest };
        decode_block(src, start, nsplits, codec, target)?;
        if shuffled {
            unshuffle(typesize, &scratch[..dest.len()], dest);
        }
    }
    Ok(())
}

/// The compressor of a Blosc buffer (flag bits 5-7).
#[derive(Clone, Copy)]
enum Codec {
    Lz4,
    Zlib,
}

impl Codec {
    fn from_flags(flags: u8) -> Result<Self, String> {
        match flags >> 5 {
            1 => Ok(Codec::Lz4),
            3 => Ok(Codec::Zlib),
            0 => Err("Blosc compressor BloscLZ is not supported (OpenVDB writes LZ4)".into()),
            2 => Err("Blosc compressor Snappy is not supported (OpenVDB writes LZ4)".into()),
            4 => Err("Blosc compressor Zstd is not supported (OpenVDB writes LZ4)".into()),
            n => Err(format!("unknown Blosc compressor {n}")),
        }
    }
}

fn decode_block(
    src: &[u8],
    start: usize,
    nsplits: usize,
    codec: Codec,
    dest: &mut [u8],
) -> Result<(), String> {
    let neblock = dest.len() / nsplits;
    if neblock * nsplits != dest.len() {
        return Err("Blosc block does not divide into its streams".into());
    }
    let mut at = start;
    for stream in dest.chunks_mut(neblock) {
        let len_bytes = src.get(at..at + 4).ok_or("Blosc stream offset past the chunk")?;
        let len = i32::from_le_bytes(len_bytes.try_into().expect("4 bytes"));
        at += 4;
        let len = usize::try_from(len).map_err(|_| "negative Blosc stream length")?;
        let data = src.get(at..at.saturating_add(len)).ok_or("Blosc stream runs past the chunk")?;
        at += len;
        if len == neblock {
            stream.copy_from_slice(data);
            continue;
        }
        let produced = match codec {
            Codec::Lz4 => lz4_flex::block::decompress_into(data, stream)
                .map_err(|e| format!("corrupt LZ4 stream: {e}"))?,
            Codec::Zlib => {
                let mut z = flate2::Decompress::new(true);
                z.decompress(data, stream, flate2::FlushDecompress::Finish)
                    .map_err(|e| format!("corrupt zlib stream in Blosc chunk: {e}"))?;
                z.total_out() as usize
            }
        };
        if produced != neblock {
            return Err(format!("Blosc stream decodes to {produced} bytes where {neblock} were expected"));
        }
    }
    Ok(())
}

/// Undoes the byte shuffle: `src` holds byte b of item i at `b * items + i`.
fn unshuffle(typesize: usize, src: &[u8], dest: &mut [u8]) {
    let items = src.len() / typesize;
    for (i, item) in dest.chunks_exact_mut(typesize).enumerate() {
        for (b, byte) in item.iter_mut().enumerate() {
            *byte = src[b * items + i];
        }
    }
    let tail = items * typesize;
    dest[tail..].copy_from_slice(&src[tail..]);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header(flags: u8, typesize: u8, nbytes: u32, blocksize: u32, cbytes: u32) -> Vec<u8> {
        let mut h = vec![2, 1, flags, typesize];
        for w in [nbytes, blocksize, cbytes] {
            h.extend(w.to_le_bytes());
        }
        h
    }

    #[test]
    fn decodes_a_shuffled_split_lz4_block() {
        // 256 little-endian u32 items, shuffled, split into 4 LZ4 streams (as c-blosc would).
        let items: Vec<u32> = (0..256u32).map(|i| i * 7919).collect();
        let plain: Vec<u8> = items.iter().flat_map(|v| v.to_le_bytes()).collect();
        let mut shuffled = vec![0u8; plain.len()];
        for i in 0..256 {
            for b in 0..4 {
                shuffled[b * 256 + i] = plain[4 * i + b];
            }
        }
        let mut body = Vec::new();
        for stream in shuffled.chunks(256) {
            let c = lz4_flex::block::compress(stream);
            body.extend((c.len() as i32).to_le_bytes());
            body.extend(c);
        }
        let cbytes = (16 + 4 + body.len()) as u32;
        let mut src = header(DOSHUFFLE | (1 << 5), 4, 1024, 1024, cbytes);
        src.extend(20u32.to_le_bytes());
        src.extend(body);
        let mut out = vec![0u8; 1024];
        let s = &mut Vec::new();
        decompress_exact(&src, &mut out, s).unwrap();
        assert_eq!(out, plain);
        // Claims of another size, a truncated buffer and a flipped compressor are errors.
        assert!(decompress_exact(&src, &mut vec![0u8; 2048], s).is_err());
        assert!(decompress_exact(&src[..src.len() - 10], &mut out, s).is_err());
        let mut bad = src.clone();
        bad[2] = DOSHUFFLE | (4 << 5);
        assert!(decompress_exact(&bad, &mut out, s).unwrap_err().contains("Zstd"));
    }

    #[test]
    fn plain_copy_and_empty_buffers() {
        let mut src = header(MEMCPYED, 4, 8, 8, 24);
        src.extend([1, 2, 3, 4, 5, 6, 7, 8]);
        let mut out = vec![0u8; 8];
        decompress_exact(&src, &mut out, &mut Vec::new()).unwrap();
        assert_eq!(out, [1, 2, 3, 4, 5, 6, 7, 8]);
        decompress_exact(&header(0, 4, 0, 0, 16), &mut [], &mut Vec::new()).unwrap();
    }
}
