//! Octave (fractal Perlin) noise: the heterogeneous medium of Yagawa et al.
//! 2020.
//!
//! The seed paper builds its density as octave noise normalised to [0, 1],
//! p(x), then sets the optical thickness τ = K·p^E. Figures must be
//! reproducible bit for bit, so the generator is written out here rather than
//! borrowed: Ken Perlin's improved noise (quintic fade, 12 gradient
//! directions) over a permutation table shuffled from a fixed seed with an
//! explicitly specified procedure.

use glam::Vec3;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use rayon::prelude::*;

/// Size of the lattice permutation table; the noise repeats with this period.
const TABLE_SIZE: usize = 256;

/// Parameters of the fractal noise. Plain data so a scene description can
/// set it field by field; call [`validate`](Self::validate) on user input.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OctaveNoise {
    /// Seed for the permutation table and per-octave offsets.
    pub seed: u64,
    /// Number of summed octaves.
    pub octaves: u32,
    /// Lattice frequency of the first octave, in features per unit cube.
    pub base_frequency: f32,
    /// Frequency multiplier between successive octaves.
    pub lacunarity: f32,
    /// Amplitude multiplier between successive octaves.
    pub gain: f32,
}

impl Default for OctaveNoise {
    fn default() -> Self {
        Self { seed: 1, octaves: 6, base_frequency: 4.0, lacunarity: 2.0, gain: 0.5 }
    }
}

/// Why an [`OctaveNoise`] configuration was rejected; each message names the
/// offending field so that it can be shown to a user as is.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum NoiseConfigError {
    /// `octaves` outside 1..=16 (beyond 16, octaves are far below voxel size
    /// and the lattice period aliases).
    #[error("noise octaves must be in 1..=16, got {0}")]
    Octaves(u32),
    /// `base_frequency` not finite and positive.
    #[error("noise base_frequency must be finite and > 0, got {0}")]
    BaseFrequency(f32),
    /// `lacunarity` not finite and ≥ 1 (octaves must not get coarser).
    #[error("noise lacunarity must be finite and >= 1, got {0}")]
    Lacunarity(f32),
    /// `gain` not finite and in (0, 1] (higher octaves must not dominate).
    #[error("noise gain must be finite and in (0, 1], got {0}")]
    Gain(f32),
}

impl OctaveNoise {
    /// Checks that every parameter is in its meaningful range.
    pub fn validate(&self) -> Result<(), NoiseConfigError> {
        if !(1..=16).contains(&self.octaves) {
            return Err(NoiseConfigError::Octaves(self.octaves));
        }
        if !(self.base_frequency.is_finite() && self.base_frequency > 0.0) {
            return Err(NoiseConfigError::BaseFrequency(self.base_frequency));
        }
        if !(self.lacunarity.is_finite() && self.lacunarity >= 1.0) {
            return Err(NoiseConfigError::Lacunarity(self.lacunarity));
        }
        if !(self.gain.is_finite() && self.gain > 0.0 && self.gain <= 1.0) {
            return Err(NoiseConfigError::Gain(self.gain));
        }
        Ok(())
    }

    /// Builds the seeded tables once, for evaluating many points.
    pub fn field(&self) -> NoiseField {
        NoiseField::new(self)
    }

    /// Raw (unnormalised) fractal sum at `p` in the unit cube.
    ///
    /// Rebuilds the seeded tables on every call; use [`field`](Self::field)
    /// or [`grid`](Self::grid) for more than a few points.
    pub fn sample(&self, p: Vec3) -> f32 {
        self.field().sample(p)
    }

    /// Samples the noise at the centres of a `res` voxel grid over the unit
    /// cube and normalises the result to exactly [0, 1] (all zeros if the
    /// field is constant).
    ///
    /// Layout is x-fastest: index = x + nx·(y + ny·z). Z slices are computed
    /// in parallel; every value depends only on its position, and min/max are
    /// order-independent, so the output is identical for any thread count.
    ///
    /// # Panics
    /// If the voxel count overflows `usize`.
    pub fn grid(&self, res: [usize; 3]) -> Vec<f32> {
        let [nx, ny, nz] = res;
        let slice_len = nx.checked_mul(ny).expect("noise grid too large");
        let len = slice_len.checked_mul(nz).expect("noise grid too large");
        if len == 0 {
            return Vec::new();
        }
        let field = self.field();
        let mut values = vec![0.0; len];
        values.par_chunks_mut(slice_len).enumerate().for_each(|(z, slice)| fill_slice(&field, res, z, slice));
        normalize(&mut values);
        values
    }
}

/// Writes the raw noise for z slice `z` of a `res` grid into `slice`.
fn fill_slice(field: &NoiseField, res: [usize; 3], z: usize, slice: &mut [f32]) {
    let centre = |i: usize, n: usize| (i as f32 + 0.5) / n as f32;
    let pz = centre(z, res[2]);
    for (row, y) in slice.chunks_mut(res[0]).zip(0..) {
        let py = centre(y, res[1]);
        for (value, x) in row.iter_mut().zip(0..) {
            *value = field.sample(Vec3::new(centre(x, res[0]), py, pz));
        }
    }
}

/// Affinely maps `values` so that min → 0 and max → 1.
///
/// (v − min)/(max − min) gives exactly 0 at the minimum and exactly 1 at the
/// maximum (x/x = 1 in IEEE arithmetic), and rounding is monotone, so nothing
/// lands outside [0, 1].
fn normalize(values: &mut [f32]) {
    let (min, max) = values
        .par_iter()
        .fold(|| (f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &v| (lo.min(v), hi.max(v)))
        .reduce(|| (f32::INFINITY, f32::NEG_INFINITY), |a, b| (a.0.min(b.0), a.1.max(b.1)));
    let range = max - min;
    values.par_iter_mut().for_each(|v| {
        *v = if range > 0.0 { (*v - min) / range } else { 0.0 };
    });
}

/// An [`OctaveNoise`] with its seeded tables built, ready to evaluate.
#[derive(Debug, Clone)]
pub struct NoiseField {
    /// Permutation of 0..256, stored twice so `perm[i + j]` never wraps.
    perm: [u8; 2 * TABLE_SIZE],
    /// (frequency, amplitude, lattice offset) per octave.
    octaves: Vec<(f64, f64, [f64; 3])>,
}

impl NoiseField {
    /// Derives the tables from `config.seed`.
    ///
    /// Only raw `next_u64` outputs of PCG-64 are used (no `rand`
    /// distributions, whose algorithms may change between versions), so a
    /// seed maps to the same field forever. Each octave gets its own random
    /// lattice offset: without it, all octaves vanish together at the shared
    /// lattice points and their features line up.
    fn new(config: &OctaveNoise) -> Self {
        let mut rng = Pcg64::seed_from_u64(config.seed);
        let perm = shuffled_table(&mut rng);
        let mut frequency = f64::from(config.base_frequency);
        let mut amplitude = 1.0;
        let octaves = (0..config.octaves)
            .map(|_| {
                let offset = [(); 3].map(|()| unit_f64(&mut rng) * TABLE_SIZE as f64);
                let octave = (frequency, amplitude, offset);
                frequency *= f64::from(config.lacunarity);
                amplitude *= f64::from(config.gain);
                octave
            })
            .collect();
        Self { perm, octaves }
    }

    /// Raw fractal sum Σ gainᵏ · noise(lacunarityᵏ · base_frequency · p + offsetₖ).
    ///
    /// Evaluated in f64 so high octaves keep their sub-lattice precision.
    pub fn sample(&self, p: Vec3) -> f32 {
        let p = p.as_dvec3().to_array();
        let sum: f64 = self
            .octaves
            .iter()
            .map(|&(freq, amp, off)| amp * self.gradient_noise([0, 1, 2].map(|a| p[a] * freq + off[a])))
            .sum();
        sum as f32
    }

    /// Perlin's improved noise at `p`, roughly in [−1, 1], zero on lattice
    /// points.
    fn gradient_noise(&self, p: [f64; 3]) -> f64 {
        let floor = p.map(f64::floor);
        let cell = floor.map(|f| f.rem_euclid(TABLE_SIZE as f64) as usize);
        let [x, y, z] = [0, 1, 2].map(|a| p[a] - floor[a]);
        let [u, v, w] = [x, y, z].map(fade);
        let hash = |dx: usize, dy: usize, dz: usize| {
            let h = self.perm[cell[0] + dx] as usize + cell[1] + dy;
            let h = self.perm[h] as usize + cell[2] + dz;
            self.perm[h]
        };
        let corner = |dx: usize, dy: usize, dz: usize| {
            let offset = [dx, dy, dz].map(|d| d as f64);
            grad(hash(dx, dy, dz), x - offset[0], y - offset[1], z - offset[2])
        };
        let lerp_x = |dy, dz| lerp(u, corner(0, dy, dz), corner(1, dy, dz));
        let lerp_y = |dz| lerp(v, lerp_x(0, dz), lerp_x(1, dz));
        lerp(w, lerp_y(0), lerp_y(1))
    }
}

/// 0..256 shuffled by Fisher–Yates with multiply-shift index reduction
/// (bias ≤ 2⁻⁵⁶, irrelevant here, and fully specified by this code).
fn shuffled_table(rng: &mut Pcg64) -> [u8; 2 * TABLE_SIZE] {
    let mut table = [0_u8; TABLE_SIZE];
    for (i, v) in table.iter_mut().enumerate() {
        *v = i as u8;
    }
    for i in (1..TABLE_SIZE).rev() {
        let j = ((u128::from(rng.next_u64()) * (i as u128 + 1)) >> 64) as usize;
        table.swap(i, j);
    }
    let mut doubled = [0_u8; 2 * TABLE_SIZE];
    doubled[..TABLE_SIZE].copy_from_slice(&table);
    doubled[TABLE_SIZE..].copy_from_slice(&table);
    doubled
}

/// Uniform f64 in [0, 1) from the top 53 bits of one output.
fn unit_f64(rng: &mut Pcg64) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1_u64 << 53) as f64)
}

/// Quintic fade 6t⁵ − 15t⁴ + 10t³: C² continuous, unlike Perlin's original
/// cubic, so the density has no visible second-derivative creases.
fn fade(t: f64) -> f64 {
    t * t * t * (t * (t * 6.0 - 15.0) + 10.0)
}

fn lerp(t: f64, a: f64, b: f64) -> f64 {
    a + t * (b - a)
}

/// Dot product of (x, y, z) with one of the 12 cube-edge gradients picked by
/// the low 4 bits of `hash` (4 of the 12 repeated to fill 16 slots), exactly
/// as in Perlin's 2002 reference implementation.
fn grad(hash: u8, x: f64, y: f64, z: f64) -> f64 {
    let h = hash & 15;
    let u = if h < 8 { x } else { y };
    let v = match h {
        0..=3 => y,
        12 | 14 => x,
        _ => z,
    };
    let u = if h & 1 == 0 { u } else { -u };
    let v = if h & 2 == 0 { v } else { -v };
    u + v
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::RngExt;

    #[test]
    fn same_seed_same_grid() {
        let noise = OctaveNoise::default();
        let a = noise.grid([17, 9, 5]);
        let b = noise.grid([17, 9, 5]);
        assert_eq!(a, b);
    }

    #[test]
    fn grid_independent_of_thread_count() {
        let noise = OctaveNoise::default();
        let single = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let a = single.install(|| noise.grid([16, 16, 16]));
        assert_eq!(a, noise.grid([16, 16, 16]));
    }

    #[test]
    fn different_seed_different_grid() {
        let a = OctaveNoise::default().grid([16, 16, 16]);
        let other = OctaveNoise { seed: 2, ..OctaveNoise::default() };
        let b = other.grid([16, 16, 16]);
        let differing = a.iter().zip(&b).filter(|(x, y)| x != y).count();
        assert!(differing > a.len() * 9 / 10, "{differing} of {}", a.len());
    }

    #[test]
    fn grid_is_normalized_with_spread() {
        let g = OctaveNoise::default().grid([32, 32, 32]);
        assert_eq!(g.len(), 32 * 32 * 32);
        assert!(g.iter().all(|v| (0.0..=1.0).contains(v)));
        assert!(g.contains(&0.0) && g.contains(&1.0));
        let mean = g.iter().sum::<f32>() / g.len() as f32;
        let var = g.iter().map(|v| (v - mean).powi(2)).sum::<f32>() / g.len() as f32;
        eprintln!("normalized noise: mean {mean:.3}, std {:.3}", var.sqrt());
        assert!(var.sqrt() > 0.05, "std {}", var.sqrt());
        assert!((0.2..0.8).contains(&mean), "mean {mean}");
    }

    #[test]
    fn grid_layout_is_x_fastest_at_cell_centres() {
        let noise = OctaveNoise::default();
        let res = [4, 3, 2];
        let raw: Vec<f32> = (0..2)
            .flat_map(|z| (0..3).flat_map(move |y| (0..4).map(move |x| [x, y, z])))
            .map(|[x, y, z]| {
                let c = |i: usize, n: usize| (i as f32 + 0.5) / n as f32;
                noise.sample(Vec3::new(c(x, 4), c(y, 3), c(z, 2)))
            })
            .collect();
        let (min, max) = raw.iter().fold((f32::MAX, f32::MIN), |(a, b), &v| (a.min(v), b.max(v)));
        let expected: Vec<f32> = raw.iter().map(|v| (v - min) / (max - min)).collect();
        assert_eq!(noise.grid(res), expected);
    }

    #[test]
    fn degenerate_grids() {
        assert!(OctaveNoise::default().grid([0, 4, 4]).is_empty());
        // A single voxel is constant, hence all zeros.
        assert_eq!(OctaveNoise::default().grid([1, 1, 1]), vec![0.0]);
    }

    #[test]
    fn noise_is_continuous() {
        let field = OctaveNoise::default().field();
        let mut rng = Pcg64::seed_from_u64(4);
        let mut point = || Vec3::new(rng.random(), rng.random(), rng.random());
        let mut max_small = 0.0_f32;
        let mut mean_large = 0.0_f32;
        for _ in 0..2000 {
            let (p, q) = (point(), point());
            let dir = (q - p).normalize();
            max_small = max_small.max((field.sample(p + 1e-5 * dir) - field.sample(p)).abs());
            mean_large += (field.sample(q) - field.sample(p)).abs() / 2000.0;
        }
        eprintln!("continuity: max |Δ| at 1e-5 = {max_small:.2e}, mean |Δ| far = {mean_large:.3}");
        assert!(max_small < 2e-3, "{max_small}");
        assert!(mean_large > 0.1, "{mean_large}");
    }

    #[test]
    fn gradient_noise_vanishes_on_lattice() {
        let field = OctaveNoise::default().field();
        for p in [[0.0, 0.0, 0.0], [3.0, 7.0, 255.0], [-1.0, 12.0, 300.0]] {
            assert_eq!(field.gradient_noise(p), 0.0);
        }
    }

    #[test]
    fn permutation_is_a_permutation() {
        let table = shuffled_table(&mut Pcg64::seed_from_u64(1));
        let mut seen = [false; TABLE_SIZE];
        table[..TABLE_SIZE].iter().for_each(|&v| seen[v as usize] = true);
        assert!(seen.iter().all(|&s| s));
        assert_eq!(table[..TABLE_SIZE], table[TABLE_SIZE..]);
    }

    #[test]
    fn validation_names_the_field() {
        let ok = OctaveNoise::default();
        assert_eq!(ok.validate(), Ok(()));
        let cases = [
            (OctaveNoise { octaves: 0, ..ok }, "octaves"),
            (OctaveNoise { octaves: 17, ..ok }, "octaves"),
            (OctaveNoise { base_frequency: 0.0, ..ok }, "base_frequency"),
            (OctaveNoise { base_frequency: f32::NAN, ..ok }, "base_frequency"),
            (OctaveNoise { lacunarity: 0.9, ..ok }, "lacunarity"),
            (OctaveNoise { lacunarity: f32::INFINITY, ..ok }, "lacunarity"),
            (OctaveNoise { gain: 0.0, ..ok }, "gain"),
            (OctaveNoise { gain: 1.5, ..ok }, "gain"),
        ];
        for (config, field) in cases {
            let message = config.validate().unwrap_err().to_string();
            assert!(message.contains(field), "{message}");
        }
        assert_eq!(OctaveNoise { octaves: 16, gain: 1.0, lacunarity: 1.0, ..ok }.validate(), Ok(()));
    }

    #[test]
    fn grid_128_cubed_is_fast() {
        let start = std::time::Instant::now();
        let g = OctaveNoise::default().grid([128, 128, 128]);
        let elapsed = start.elapsed();
        eprintln!("128³ octave noise grid: {elapsed:?}");
        assert_eq!(g.len(), 128 * 128 * 128);
        // Generous: ~0.1 s in release on one core; debug builds are slower.
        let limit = if cfg!(debug_assertions) { 120.0 } else { 10.0 };
        assert!(elapsed.as_secs_f64() < limit, "{elapsed:?}");
    }

    #[test]
    fn known_value_is_stable() {
        // Pins the seed → field mapping: if this changes, published figures
        // can no longer be reproduced.
        let v = OctaveNoise::default().sample(Vec3::new(0.3, 0.6, 0.9));
        assert_eq!(v, -0.232_591_14);
    }

    /// Ken Perlin's reference permutation (improved noise, 2002).
    const PERLIN_PERM: [u8; TABLE_SIZE] = [
        151, 160, 137, 91, 90, 15, 131, 13, 201, 95, 96, 53, 194, 233, 7, 225, 140, 36, 103, 30, 69, 142, 8,
        99, 37, 240, 21, 10, 23, 190, 6, 148, 247, 120, 234, 75, 0, 26, 197, 62, 94, 252, 219, 203, 117, 35,
        11, 32, 57, 177, 33, 88, 237, 149, 56, 87, 174, 20, 125, 136, 171, 168, 68, 175, 74, 165, 71, 134,
        139, 48, 27, 166, 77, 146, 158, 231, 83, 111, 229, 122, 60, 211, 133, 230, 220, 105, 92, 41, 55, 46,
        245, 40, 244, 102, 143, 54, 65, 25, 63, 161, 1, 216, 80, 73, 209, 76, 132, 187, 208, 89, 18, 169,
        200, 196, 135, 130, 116, 188, 159, 86, 164, 100, 109, 198, 173, 186, 3, 64, 52, 217, 226, 250, 124,
        123, 5, 202, 38, 147, 118, 126, 255, 82, 85, 212, 207, 206, 59, 227, 47, 16, 58, 17, 182, 189, 28,
        42, 223, 183, 170, 213, 119, 248, 152, 2, 44, 154, 163, 70, 221, 153, 101, 155, 167, 43, 172, 9, 129,
        22, 39, 253, 19, 98, 108, 110, 79, 113, 224, 232, 178, 185, 112, 104, 218, 246, 97, 228, 251, 34,
        242, 193, 238, 210, 144, 12, 191, 179, 162, 241, 81, 51, 145, 235, 249, 14, 239, 107, 49, 192, 214,
        31, 181, 199, 106, 157, 184, 84, 204, 176, 115, 121, 50, 45, 127, 4, 150, 254, 138, 236, 205, 93,
        222, 114, 67, 29, 24, 72, 243, 141, 128, 195, 78, 66, 215, 61, 156, 180,
    ];

    #[test]
    #[allow(clippy::approx_constant)] // Perlin's published test point, not π.
    fn matches_perlin_reference_implementation() {
        // With Perlin's own table, noise(3.14, 42, 7) is the widely quoted
        // 0.13691995878400012 of his Java reference code.
        let mut perm = [0; 2 * TABLE_SIZE];
        perm[..TABLE_SIZE].copy_from_slice(&PERLIN_PERM);
        perm[TABLE_SIZE..].copy_from_slice(&PERLIN_PERM);
        let field = NoiseField { perm, octaves: Vec::new() };
        let v = field.gradient_noise([3.14, 42.0, 7.0]);
        assert!((v - 0.136_919_958_784).abs() < 1e-12, "{v}");
    }
}
