//! Independent references for free-path tests: the optical depth along a ray,
//! τ-profile by plane crossings (not by Kiri's DDA), integrated in closed form per voxel
//! (nearest lookup) or by adaptive Simpson quadrature (trilinear lookup).

use kiri::density::{DensityField, Lookup, field::DensitySource};
use kiri::free_path::Law;
use kiri::geometry::Ray;

/// Optical depth OD(t) = ∫_{t0}^{t} σ(τ(x(u)), s_offset + u) du along a ray, for t in
/// [t0, t1], precomputed at the pieces where the lookup changes form.
pub struct OpticalDepth {
    law: Law,
    ray: Ray,
    s_offset: f64,
    /// (t_a, t_b, tau-at-midpoint, OD at t_a)
    pieces: Vec<(f64, f64, f64, f64)>,
    field: DensityField,
    piecewise_constant: bool,
    /// Start and end of the interval.
    pub t0: f64,
    /// End of the interval.
    pub t1: f64,
}

impl OpticalDepth {
    /// The profile of `field` along `ray` on `[t0, t1]` for a flight aged `s_offset + t`.
    pub fn new(field: &DensityField, law: Law, ray: Ray, t0: f32, t1: f32, s_offset: f32) -> Self {
        let (t0, t1) = (t0 as f64, t1 as f64);
        let (res, shift, piecewise_constant) = match field.source() {
            DensitySource::Constant(_) => ([1, 1, 1], 0.0, true),
            DensitySource::Grid { grid, lookup } => match lookup {
                Lookup::Nearest => (grid.res(), 0.0, true),
                Lookup::Trilinear => (grid.res(), 0.5, false),
            },
            // The same voxel planes: a sparse grid is read as a dense one over its box.
            DensitySource::Sparse { grid, lookup } => match lookup {
                Lookup::Nearest => (grid.res(), 0.0, true),
                Lookup::Trilinear => (grid.res(), 0.5, false),
            },
        };
        // Every t where the ray crosses a voxel face (nearest) or a voxel-centre plane
        // (trilinear): between two such t the lookup is constant or a cubic in t.
        let b = field.bounds();
        let mut cuts = vec![t0, t1];
        #[allow(clippy::needless_range_loop)] // a indexes four parallel per-axis arrays
        for a in 0..3 {
            let d = ray.d[a] as f64;
            if d == 0.0 {
                continue;
            }
            let n = res[a] as f64;
            let w = (b.max[a] - b.min[a]) as f64 / n;
            for i in 0..=res[a] {
                let plane = b.min[a] as f64 + (i as f64 + shift) * w;
                let t = (plane - ray.o[a] as f64) / d;
                if t > t0 && t < t1 {
                    cuts.push(t);
                }
            }
        }
        cuts.sort_by(f64::total_cmp);
        let mut me = Self {
            law,
            ray,
            s_offset: s_offset as f64,
            pieces: Vec::new(),
            field: field.clone(),
            piecewise_constant,
            t0,
            t1,
        };
        let mut od = 0.0;
        for w in cuts.windows(2) {
            let (ta, tb) = (w[0], w[1]);
            if tb <= ta {
                continue;
            }
            let tau = field.tau(ray.at(((ta + tb) / 2.0) as f32)) as f64;
            me.pieces.push((ta, tb, tau, od));
            od += me.piece_depth(ta, tb, tau);
        }
        me
    }

    fn piece_depth(&self, ta: f64, tb: f64, tau: f64) -> f64 {
        if self.piecewise_constant {
            // Closed form per voxel: Λ(τ, s_b) − Λ(τ, s_a).
            self.law.optical_depth(tau, self.s_offset + tb) - self.law.optical_depth(tau, self.s_offset + ta)
        } else {
            let f = |t: f64| {
                let tau = self.field.tau(self.ray.at(t as f32));
                self.law.sigma(tau, (self.s_offset + t) as f32) as f64
            };
            adaptive_simpson(&f, ta, tb, 1e-7, 30)
        }
    }

    /// OD(t) for t in [t0, t1].
    pub fn at(&self, t: f64) -> f64 {
        let t = t.clamp(self.t0, self.t1);
        let i = self.pieces.partition_point(|p| p.1 < t).min(self.pieces.len().saturating_sub(1));
        match self.pieces.get(i) {
            None => 0.0,
            Some(&(ta, _, tau, od)) => od + self.piece_depth(ta, t.max(ta), tau),
        }
    }

    /// Total optical depth over [t0, t1].
    pub fn total(&self) -> f64 {
        self.at(self.t1)
    }

    /// Collision CDF F(t) = 1 − exp(−OD(t)).
    pub fn cdf(&self, t: f64) -> f64 {
        -(-self.at(t)).exp_m1()
    }
}

/// Adaptive Simpson quadrature with Richardson correction.
pub fn adaptive_simpson(f: &impl Fn(f64) -> f64, a: f64, b: f64, eps: f64, depth: u32) -> f64 {
    let m = 0.5 * (a + b);
    let (fa, fm, fb) = (f(a), f(m), f(b));
    let whole = (b - a) / 6.0 * (fa + 4.0 * fm + fb);
    recurse(f, a, b, fa, fm, fb, whole, eps, depth)
}

#[allow(clippy::too_many_arguments)]
fn recurse(
    f: &impl Fn(f64) -> f64,
    a: f64,
    b: f64,
    fa: f64,
    fm: f64,
    fb: f64,
    whole: f64,
    eps: f64,
    depth: u32,
) -> f64 {
    let m = 0.5 * (a + b);
    let (lm, rm) = (0.5 * (a + m), 0.5 * (m + b));
    let (flm, frm) = (f(lm), f(rm));
    let left = (m - a) / 6.0 * (fa + 4.0 * flm + fm);
    let right = (b - m) / 6.0 * (fm + 4.0 * frm + fb);
    let delta = left + right - whole;
    if depth == 0 || delta.abs() <= 15.0 * eps {
        return left + right + delta / 15.0;
    }
    recurse(f, a, m, fa, flm, fm, left, eps / 2.0, depth - 1)
        + recurse(f, m, b, fm, frm, fb, right, eps / 2.0, depth - 1)
}
