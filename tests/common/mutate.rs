//! Mutations of valid inputs for the fuzz campaign: byte-level (truncation, bit flips, byte
//! insertion and deletion), structure-aware for binary formats (known header fields overwritten
//! with extreme integers or floats, values overwritten with NaN, ±∞, negatives) and for text
//! formats (TOML values replaced by extreme or mistyped ones, values swapped between keys,
//! lines deleted, duplicated or swapped, numbers replaced by extreme numbers).
//!
//! Extremes are where parsers go wrong: zero and negative sizes, sizes whose product overflows,
//! sizes just past what the rest of the file holds, NaN and infinity where a finite positive
//! number is expected. Every mutation is drawn from a seeded generator, so a campaign is the
//! same run to run and an input is identified by (target, index).

use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64;

/// A field of a binary header at a fixed offset.
#[derive(Clone, Copy, Debug)]
pub enum Field {
    /// A little-endian i32 (a size, a count, an enum code).
    I32(usize),
    /// A little-endian u64 (a file offset).
    U64(usize),
    /// A little-endian f32.
    F32(usize),
    /// One byte (a version, a compression code).
    U8(usize),
}

/// What the mutator knows about an input's structure.
#[derive(Clone, Debug)]
pub enum Shape {
    /// Binary: header fields at known offsets, and where the little-endian f32 values start.
    Binary {
        /// The known fields.
        fields: Vec<Field>,
        /// First byte of the f32 payload, if the payload is raw f32 (`.vol`).
        f32_data_from: Option<usize>,
    },
    /// Text (TOML, or the text header of a Radiance file): line and token mutations as well.
    Text,
}

const EXTREME_INTS: [i64; 18] = [
    0,
    -1,
    1,
    2,
    3,
    255,
    65_535,
    65_536,
    1 << 24,
    1 << 30,
    i32::MAX as i64,
    i32::MIN as i64,
    i32::MAX as i64 - 47,
    0x0001_0001,
    -65_536,
    (1 << 31) / 3,
    1_000_000,
    46_341, // 46341² just exceeds i32::MAX
];

const EXTREME_FLOATS: [f32; 12] = [
    f32::NAN,
    f32::INFINITY,
    f32::NEG_INFINITY,
    0.0,
    -0.0,
    -1.0,
    f32::MAX,
    f32::MIN,
    f32::MIN_POSITIVE,
    1e-45,
    1e30,
    -1e30,
];

const EXTREME_U64: [u64; 7] = [0, 1, u64::MAX, u64::MAX / 2, 1 << 32, 1 << 62, 8];

/// Values a TOML value may be replaced with: non-finite, huge, negative, zero, the wrong type.
const TOML_VALUES: &[&str] = &[
    "nan",
    "-nan",
    "inf",
    "-inf",
    "0",
    "-0.0",
    "-1",
    "1",
    "0.5",
    "1e-40",
    "1e39",
    "-1e39",
    "1e308",
    "3.4e38",
    "9223372036854775807",
    "-9223372036854775808",
    "4294967295",
    "4294967296",
    "2147483648",
    "65536",
    "16385",
    "\"\"",
    "\"grid-b\"",
    "\"auto\"",
    "\"no-such-thing\"",
    "\"missing.vol\"",
    "\"missing.exr\"",
    "\"missing.ply\"",
    "\"meshes/cube.obj\"",
    "[]",
    "[0, 0, 0]",
    "[1, 2]",
    "[1, 2, 3, 4]",
    "[nan, nan, nan]",
    "[inf, 0, 0]",
    "[-1, -1, -1]",
    "[1e30, 1e30, 1e30]",
    "[4294967296, 1, 1]",
    "[65536, 65536, 1]",
    "true",
    "false",
    "{}",
    "1979-05-27T07:32:00Z",
];

/// Names the scene format's closed sets use, for swapping one string value for another.
const TOML_WORDS: &[&str] = &[
    "auto",
    "global",
    "grid-a",
    "grid-b",
    "grid-b-direct",
    "global-age",
    "grid-age",
    "adaptive-a",
    "adaptive-b-direct",
    "exponential",
    "gamma2",
    "davis",
    "reciprocal",
    "entry",
    "origin",
    "nearest",
    "trilinear",
    "volpath",
    "analog",
    "equirectangular",
    "angular",
    "constant",
    "noise",
    "vol",
    "envmap",
    "bundled",
    "perspective",
    "orthographic",
    "isotropic",
    "hg",
    // The world's: shapes, materials, lights, and the seeds' medium names.
    "sphere",
    "rectangle",
    "disk",
    "box",
    "mesh",
    "diffuse",
    "dielectric",
    "roughdielectric",
    "roughconductor",
    "interface",
    "point",
    "spot",
    "directional",
    "air",
    "fog",
    "milk",
];

/// The deterministic generator of input `index` of the target named `target`.
pub fn rng_for(campaign_seed: u64, target: &str, index: u64) -> Pcg64 {
    // FNV-1a of the name keeps the targets' streams apart and stable when targets are added.
    let name = target
        .bytes()
        .fold(0xcbf2_9ce4_8422_2325u64, |h, b| (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3));
    let mut seed = [0u8; 32];
    seed[..8].copy_from_slice(&campaign_seed.to_le_bytes());
    seed[8..16].copy_from_slice(&name.to_le_bytes());
    seed[16..24].copy_from_slice(&index.to_le_bytes());
    Pcg64::from_seed(seed)
}

/// One to three mutations of `seed`.
pub fn mutate(seed: &[u8], shape: &Shape, rng: &mut Pcg64) -> Vec<u8> {
    let mut bytes = seed.to_vec();
    let rounds = 1 + usize::from(rng.random_bool(0.4)) + usize::from(rng.random_bool(0.2));
    for _ in 0..rounds {
        // Half structure-aware, half plain bytes.
        if rng.random_bool(0.5) {
            match shape {
                Shape::Binary { fields, f32_data_from } => {
                    binary_mutation(&mut bytes, fields, *f32_data_from, rng)
                }
                Shape::Text => text_mutation(&mut bytes, rng),
            }
        } else {
            byte_mutation(&mut bytes, rng);
        }
    }
    bytes
}

fn byte_mutation(bytes: &mut Vec<u8>, rng: &mut Pcg64) {
    let len = bytes.len();
    match rng.random_range(0..4) {
        0 => bytes.truncate(rng.random_range(0..=len)),
        1 if len > 0 => {
            for _ in 0..rng.random_range(1..=8) {
                let i = rng.random_range(0..len);
                bytes[i] ^= 1 << rng.random_range(0..8);
            }
        }
        2 => {
            let at = rng.random_range(0..=len);
            let n = rng.random_range(1..=16);
            let fill: Vec<u8> = (0..n).map(|_| rng.random()).collect();
            bytes.splice(at..at, fill);
        }
        _ if len > 0 => {
            let at = rng.random_range(0..len);
            let n = rng.random_range(1..=16.min(len - at));
            bytes.drain(at..at + n);
        }
        _ => bytes.push(rng.random()),
    }
}

fn binary_mutation(bytes: &mut [u8], fields: &[Field], f32_data_from: Option<usize>, rng: &mut Pcg64) {
    fn put(bytes: &mut [u8], at: usize, value: &[u8]) {
        if at + value.len() <= bytes.len() {
            bytes[at..at + value.len()].copy_from_slice(value);
        }
    }
    let data_values = f32_data_from.is_some() && rng.random_bool(0.25);
    if fields.is_empty() || data_values {
        // A payload value (or, without a known payload, any aligned word) becomes an extreme.
        let from = f32_data_from.unwrap_or(0);
        if bytes.len() >= from + 4 {
            let at = from + 4 * rng.random_range(0..(bytes.len() - from) / 4);
            let v = EXTREME_FLOATS[rng.random_range(0..EXTREME_FLOATS.len())];
            put(bytes, at, &v.to_le_bytes());
        }
        return;
    }
    match fields[rng.random_range(0..fields.len())] {
        Field::I32(at) => {
            let v = EXTREME_INTS[rng.random_range(0..EXTREME_INTS.len())];
            put(bytes, at, &(v as i32).to_le_bytes());
        }
        Field::U64(at) => {
            let v = EXTREME_U64[rng.random_range(0..EXTREME_U64.len())];
            put(bytes, at, &v.to_le_bytes());
        }
        Field::F32(at) => {
            let v = EXTREME_FLOATS[rng.random_range(0..EXTREME_FLOATS.len())];
            put(bytes, at, &v.to_le_bytes());
        }
        Field::U8(at) => {
            let v = [0u8, 1, 2, 3, 4, 9, 0x7f, 0x80, 0xff][rng.random_range(0..9)];
            put(bytes, at, &[v]);
        }
    }
}

/// The byte ranges of the values of `key = value` lines (up to a trailing comment).
fn value_spans(text: &str) -> Vec<(usize, usize)> {
    let mut spans = Vec::new();
    let mut line_start = 0;
    for line in text.split_inclusive('\n') {
        if let Some(eq) = line.find('=') {
            let value = &line[eq + 1..];
            let end = value.find(" #").unwrap_or(value.trim_end().len());
            let lead = value.len() - value.trim_start().len();
            if lead < end {
                spans.push((line_start + eq + 1 + lead, line_start + eq + 1 + end));
            }
        }
        line_start += line.len();
    }
    spans
}

/// The byte ranges of the numbers in `text` (digits, with a leading sign and a fraction).
fn number_spans(text: &str) -> Vec<(usize, usize)> {
    let b = text.as_bytes();
    let mut spans = Vec::new();
    let mut i = 0;
    while i < b.len() {
        if b[i].is_ascii_digit() && (i == 0 || !b[i - 1].is_ascii_alphanumeric() && b[i - 1] != b'_') {
            let start = if i > 0 && (b[i - 1] == b'-' || b[i - 1] == b'+') { i - 1 } else { i };
            let mut end = i;
            while end < b.len() && (b[end].is_ascii_digit() || b[end] == b'.') {
                end += 1;
            }
            if end == b.len() || !b[end].is_ascii_alphabetic() {
                spans.push((start, end));
            }
            i = end;
        } else {
            i += 1;
        }
    }
    spans
}

fn text_mutation(bytes: &mut Vec<u8>, rng: &mut Pcg64) {
    let Ok(text) = std::str::from_utf8(bytes) else {
        return byte_mutation(bytes, rng);
    };
    let mut text = text.to_owned();
    let pick = |rng: &mut Pcg64, v: &[&'static str]| v[rng.random_range(0..v.len())];
    match rng.random_range(0..7) {
        0 | 1 => {
            let spans = value_spans(&text);
            if !spans.is_empty() {
                let (a, b) = spans[rng.random_range(0..spans.len())];
                text.replace_range(a..b, pick(rng, TOML_VALUES));
            }
        }
        2 => {
            // Two values trade places (a string where a number was, an array where a table was).
            let spans = value_spans(&text);
            if spans.len() >= 2 {
                let i = rng.random_range(0..spans.len());
                let j = rng.random_range(0..spans.len());
                let (lo, hi) =
                    if spans[i].0 <= spans[j].0 { (spans[i], spans[j]) } else { (spans[j], spans[i]) };
                if lo.1 <= hi.0 {
                    let (va, vb) = (text[lo.0..lo.1].to_owned(), text[hi.0..hi.1].to_owned());
                    text.replace_range(hi.0..hi.1, &va);
                    text.replace_range(lo.0..lo.1, &vb);
                }
            }
        }
        3 => {
            let spans = number_spans(&text);
            if !spans.is_empty() {
                let (a, b) = spans[rng.random_range(0..spans.len())];
                let v = if rng.random_bool(0.5) {
                    EXTREME_INTS[rng.random_range(0..EXTREME_INTS.len())].to_string()
                } else {
                    pick(rng, &["nan", "inf", "-inf", "1e39", "-0.0", "1e-45", "99999999999999999999"])
                        .to_owned()
                };
                text.replace_range(a..b, &v);
            }
        }
        4 => {
            // A quoted word becomes another of the format's names.
            let quotes: Vec<usize> = text.match_indices('"').map(|(i, _)| i).collect();
            if quotes.len() >= 2 {
                let k = 2 * rng.random_range(0..quotes.len() / 2);
                text.replace_range(quotes[k] + 1..quotes[k + 1], pick(rng, TOML_WORDS));
            }
        }
        _ => {
            let mut lines: Vec<String> = text.split_inclusive('\n').map(str::to_owned).collect();
            if !lines.is_empty() {
                let i = rng.random_range(0..lines.len());
                let j = rng.random_range(0..lines.len());
                match rng.random_range(0..3) {
                    0 => {
                        lines.remove(i);
                    }
                    1 => {
                        let l = lines[i].clone();
                        lines.insert(j, l);
                    }
                    _ => lines.swap(i, j),
                }
            }
            text = lines.concat();
        }
    }
    *bytes = text.into_bytes();
}
