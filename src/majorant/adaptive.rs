//! An adaptive partition: a coarse uniform grid whose cells are each refined into r³ sub-cells,
//! r ∈ {1, 2, 4, 8}, where the expected cost of tracking says it pays — fine cells around the
//! dense, contrasted parts of the medium, one cell for empty or smooth space. It is a two-level
//! hierarchy of uniform grids (OpenVDB's shape, with one inner level), so both levels are walked
//! by the same cheap 3D-DDA; a kd-tree over the same cost model was measured 2–3× slower per
//! segment here, its per-node descent costing more than the crossings it saved.
//!
//! **Cost of a cell.** For rays crossing the medium uniformly (isotropic random lines), a convex
//! cell of surface area A and volume V is hit with probability ∝ A and its mean chord is 4V/A
//! (Cauchy), so tracking through it costs, in expectation and up to one common factor,
//! `c_cross · A + c_collision · 4V · σ̄` — one segment per crossing and σ̄ · chord tentative
//! collisions. Every law's age-free bound is τ_max times a constant (sup_s σ = τ for gamma2,
//! davis and the exponential), so σ̄ = τ_max. Refined r times, a coarse cell costs
//! `c_setup · A + c_cross · r · A + c_collision · 4 (V / r³) Σ τ_sub` (its sub-cells' areas
//! sum to r·A, and entering it starts an inner traversal). Each coarse cell takes the cheapest r.

use rayon::prelude::*;

use crate::density::DensityField;
use crate::free_path::ExtinctionLaw;
use crate::geometry::{Aabb, Ray, Vec3};

use super::costs::TrackingCosts;
use super::dda::{Dda, GridFrame};
use super::grid::{CellBound, MajorantGrid};
use super::{MajorantSegment, MajorantStructure, SegmentBound};

/// The largest refinement of a coarse cell.
pub const MAX_REFINE: usize = 8;

/// A coarse cell: its τ_max, and where its sub-cells are (none if unrefined).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Coarse {
    /// τ_max over the whole cell.
    tau_max: f32,
    /// log₂ r: 0 for an unrefined cell.
    level: u32,
    /// Index of the first of its r³ sub-cells in the pool (x fastest).
    first: u32,
}

/// A coarse grid of `res` cells, each refined as the cost model says, with the bound rule `R`
/// (method A's age-free bound, or method B's direct far-end bound).
#[derive(Clone, Debug)]
pub struct AdaptiveGrid<R: CellBound> {
    frame: GridFrame,
    bounds: Aabb,
    res: [usize; 3],
    cell: Vec3,
    cells: Vec<Coarse>,
    /// Sub-cell τ_max of every refined cell, one block of r³ per cell.
    pool: Vec<f32>,
    /// The frame of an r³ sub-grid of the coarse cell at the origin, per level (0: unused).
    sub_to_grid: [Vec3; 4],
    rule: R,
}

/// Sub-cell maxima of one coarse cell at refinement `r`, pooled from its F³ fine maxima.
fn pooled(fine: &[f32], fine_res: [usize; 3], origin: [usize; 3], f: usize, r: usize) -> Vec<f32> {
    let k = f / r;
    let mut out = vec![0.0f32; r * r * r];
    for z in 0..f {
        for y in 0..f {
            let row = ((origin[2] + z) * fine_res[1] + origin[1] + y) * fine_res[0] + origin[0];
            for x in 0..f {
                let i = ((z / k) * r + y / k) * r + x / k;
                out[i] = out[i].max(fine[row + x]);
            }
        }
    }
    out
}

impl<R: CellBound> AdaptiveGrid<R> {
    /// Builds `res` coarse cells over `field`, each refined up to [`MAX_REFINE`] (less where the
    /// fine grid would exceed the density grid's resolution twice over), with the bound rule
    /// `rule`, choosing refinements with `costs`.
    pub fn new(field: &DensityField, res: [usize; 3], rule: R, costs: TrackingCosts) -> Self {
        let bounds = field.bounds();
        // Finer than half a voxel gains nothing: a cell's bound covers the voxels it reads.
        let limit = field.voxel_res();
        let mut f = MAX_REFINE;
        while f > 1 && (0..3).any(|a| res[a] * f > 2 * limit[a].max(1) || res[a] * f > 1024) {
            f /= 2;
        }
        let fine_res = res.map(|r| r * f);
        let fine = MajorantGrid::new(field, fine_res);
        let cell = bounds.extent() / Vec3::new(res[0] as f32, res[1] as f32, res[2] as f32);
        let area = 2.0 * (cell.x * cell.y + cell.y * cell.z + cell.z * cell.x);
        let volume = cell.x * cell.y * cell.z;
        // Choose each coarse cell's refinement (in parallel), then lay out the pool.
        let n = res[0] * res[1] * res[2];
        let choices: Vec<(f32, Vec<f32>)> = (0..n)
            .into_par_iter()
            .map(|i| {
                let origin = [(i % res[0]) * f, (i / res[0] % res[1]) * f, (i / (res[0] * res[1])) * f];
                let mut best: Option<(f32, Vec<f32>)> = None;
                let mut r = 1;
                while r <= f {
                    let sub = pooled(fine.tau_max(), fine_res, origin, f, r);
                    let sum: f32 = sub.iter().sum();
                    let setup = if r > 1 { costs.setup * area } else { 0.0 };
                    let cost = setup
                        + costs.crossing * r as f32 * area
                        + costs.collision * 4.0 * volume / (r * r * r) as f32 * sum;
                    if best.as_ref().is_none_or(|(c, _)| cost < *c) {
                        best = Some((cost, sub));
                    }
                    r *= 2;
                }
                best.expect("r = 1 is always a candidate")
            })
            .collect();
        let mut cells = Vec::with_capacity(n);
        let mut pool = Vec::new();
        for (_, sub) in choices {
            let tau_max = sub.iter().copied().fold(0.0f32, f32::max);
            if sub.len() == 1 || tau_max == 0.0 {
                cells.push(Coarse { tau_max, level: 0, first: 0 });
            } else {
                let level = (sub.len() as f32).cbrt().round().log2() as u32;
                cells.push(Coarse { tau_max, level, first: pool.len() as u32 });
                pool.extend_from_slice(&sub);
            }
        }
        pool.shrink_to_fit();
        let sub_to_grid = [0, 1, 2, 3].map(|l| Vec3::splat((1u32 << l) as f32) / cell);
        Self { frame: GridFrame::new(&bounds, res), bounds, res, cell, cells, pool, sub_to_grid, rule }
    }

    /// Coarse cells per axis.
    pub fn res(&self) -> [usize; 3] {
        self.res
    }

    /// How many coarse cells are refined at each level (r = 1, 2, 4, 8).
    pub fn refinement_histogram(&self) -> [usize; 4] {
        let mut h = [0; 4];
        for c in &self.cells {
            h[c.level as usize] += 1;
        }
        h
    }

    /// The bound rule.
    pub fn rule(&self) -> &R {
        &self.rule
    }

    /// The frame of coarse cell `index`'s sub-grid at `level`.
    #[inline]
    fn sub_frame(&self, index: usize, level: u32) -> GridFrame {
        let c = [index % self.res[0], index / self.res[0] % self.res[1], index / (self.res[0] * self.res[1])];
        let min = self.bounds.min + self.cell * Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32);
        GridFrame::with_scale(min, self.sub_to_grid[level as usize], [1 << level; 3])
    }
}

/// The traversal of one flight: the coarse DDA, and inside a refined cell the DDA of its
/// sub-grid over the coarse segment.
pub struct AdaptiveSegments<'a, L: ExtinctionLaw, R: CellBound> {
    grid: &'a AdaptiveGrid<R>,
    outer: Dda,
    /// The sub-grid being walked and the pool index of its first sub-cell.
    inner: Option<(Dda, usize)>,
    ray: Ray,
    law: L,
    s_offset: f32,
}

impl<L: ExtinctionLaw, R: CellBound> AdaptiveSegments<'_, L, R> {
    #[inline(always)]
    fn segment(&self, t_min: f32, t_max: f32, tau_max: f32, cell: usize) -> MajorantSegment {
        let sigma_maj = if tau_max > 0.0 {
            let (s_near, s_far) = (self.s_offset + t_min, self.s_offset + t_max);
            self.grid.rule.bound(&self.law, None, cell, tau_max, s_near, s_far)
        } else {
            0.0
        };
        MajorantSegment { t_min, t_max, sigma_maj, tau_max, bound: SegmentBound::Constant, tau_min: 0.0 }
    }
}

impl<L: ExtinctionLaw, R: CellBound> Iterator for AdaptiveSegments<'_, L, R> {
    type Item = MajorantSegment;

    #[inline]
    fn next(&mut self) -> Option<MajorantSegment> {
        loop {
            if let Some((dda, first)) = &mut self.inner {
                if let Some((t0, t1, sub)) = dda.next() {
                    let i = *first + sub;
                    return Some(self.segment(t0, t1, self.grid.pool[i], i));
                }
                self.inner = None;
            }
            let (t0, t1, index) = self.outer.next()?;
            let c = self.grid.cells[index];
            if c.level == 0 {
                return Some(self.segment(t0, t1, c.tau_max, index));
            }
            let frame = self.grid.sub_frame(index, c.level);
            self.inner = Some((Dda::start(&frame, &self.ray, t0, t1), c.first as usize));
        }
    }
}

impl<R: CellBound> MajorantStructure for AdaptiveGrid<R> {
    type Segments<'a, L: ExtinctionLaw + 'a>
        = AdaptiveSegments<'a, L, R>
    where
        R: 'a;

    fn segments<'a, L: ExtinctionLaw + 'a>(
        &'a self,
        ray: &Ray,
        t_min: f32,
        t_max: f32,
        law: L,
        s_offset: f32,
    ) -> Self::Segments<'a, L> {
        AdaptiveSegments {
            grid: self,
            outer: Dda::start(&self.frame, ray, t_min, t_max),
            inner: None,
            ray: *ray,
            law,
            s_offset,
        }
    }

    fn bytes(&self) -> usize {
        self.cells.len() * std::mem::size_of::<Coarse>() + self.pool.len() * std::mem::size_of::<f32>()
    }
}
