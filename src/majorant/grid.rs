//! The uniform-grid structures: method A, method B (tabulated), method B (direct) and the
//! age-exact grid.
//!
//! All four share one [`MajorantGrid`] of per-cell max τ and one DDA traversal; they differ
//! only in how a cell's τ_max and the segment's age range become a bound ([`CellBound`]).

use rayon::prelude::*;

use crate::density::DensityField;
use crate::density::field::DensitySource;
use crate::free_path::law::ROUNDING_GUARD;
use crate::free_path::{ExtinctionLaw, Law, Monotonicity};
use crate::geometry::{Aabb, Ray, Vec3};

use super::{Dda, GridFrame, MajorantSegment, MajorantStructure, SegmentBound};

/// Per-cell maxima of τ on a uniform grid over the medium's box, independent of the density
/// grid's resolution. Each cell's value bounds every lookup inside the cell (trilinear corner
/// voxels included; see [`DensityField::tau_max_in`]).
#[derive(Clone, Debug)]
pub struct MajorantGrid {
    bounds: Aabb,
    res: [usize; 3],
    frame: GridFrame,
    tau_max: Vec<f32>,
    /// Per-cell min τ (empty unless built [`with_minorants`](Self::with_minorants)).
    tau_min: Vec<f32>,
    /// The density is one constant: every lookup returns exactly its cell's τ_max.
    uniform: bool,
}

/// `f(lo, hi)` of every cell of a `res` grid over the unit box (box-local corners), x fastest,
/// computed in parallel over z-slabs.
fn per_cell(res: [usize; 3], f: impl Fn(Vec3, Vec3) -> f32 + Sync) -> Vec<f32> {
    let inv = Vec3::new(1.0 / res[0] as f32, 1.0 / res[1] as f32, 1.0 / res[2] as f32);
    let slab = res[0] * res[1];
    let mut out = vec![0.0f32; slab * res[2]];
    out.par_chunks_mut(slab).enumerate().for_each(|(z, row)| {
        for (i, v) in row.iter_mut().enumerate() {
            let c = Vec3::new((i % res[0]) as f32, (i / res[0]) as f32, z as f32);
            *v = f(c * inv, (c + Vec3::ONE) * inv);
        }
    });
    out
}

impl MajorantGrid {
    /// Builds the cell maxima of `field` (cells in parallel over z-slabs).
    pub fn new(field: &DensityField, res: [usize; 3]) -> Self {
        let tau_max = per_cell(res, |lo, hi| field.tau_max_in(lo, hi));
        Self {
            bounds: field.bounds(),
            res,
            frame: GridFrame::new(&field.bounds(), res),
            tau_max,
            tau_min: Vec::new(),
            uniform: matches!(field.source(), DensitySource::Constant(_)),
        }
    }

    /// The grid with per-cell minima of `field` too (for residual ratio tracking).
    pub fn with_minorants(mut self, field: &DensityField) -> Self {
        self.tau_min = per_cell(self.res, |lo, hi| field.tau_min_in(lo, hi));
        self
    }

    /// Cells per axis.
    pub fn res(&self) -> [usize; 3] {
        self.res
    }

    /// The box the grid covers.
    pub fn bounds(&self) -> Aabb {
        self.bounds
    }

    /// Per-cell max τ, x fastest.
    pub fn tau_max(&self) -> &[f32] {
        &self.tau_max
    }

    /// W: the diagonal of one cell, the longest distance a ray can travel inside it.
    pub fn cell_diagonal(&self) -> f32 {
        let r = Vec3::new(self.res[0] as f32, self.res[1] as f32, self.res[2] as f32);
        crate::geometry::scaled_length(self.bounds.extent() / r)
    }

    fn bytes(&self) -> usize {
        (self.tau_max.len() + self.tau_min.len()) * std::mem::size_of::<f32>()
    }
}

/// How one grid structure bounds σ in a cell over the age range `[s_near, s_far]`: the only
/// thing methods A, B and B-direct do differently.
pub trait CellBound: Sync {
    /// Whether the rule's segments follow the law in the age ([`SegmentBound::AgeLaw`]);
    /// otherwise they are [`SegmentBound::Constant`] at the value of [`bound`](Self::bound).
    const AGE_EXACT: bool = false;

    /// Per-law data prepared at build time (method B's table), looked up once per flight.
    fn table_for(&self, _law: Law) -> Option<&[f32]> {
        None
    }

    /// The bound of cell `cell` with max τ `tau_max`.
    fn bound<L: ExtinctionLaw>(
        &self,
        law: &L,
        table: Option<&[f32]>,
        cell: usize,
        tau_max: f32,
        s_near: f32,
        s_far: f32,
    ) -> f32;

    /// Bytes the rule stores beyond the grid.
    fn bytes(&self) -> usize {
        0
    }
}

/// The traversal of one flight through a grid structure.
pub struct GridSegments<'a, L: ExtinctionLaw, B: CellBound> {
    dda: Dda,
    tau_max: &'a [f32],
    tau_min: &'a [f32],
    bound: &'a B,
    table: Option<&'a [f32]>,
    law: L,
    s_offset: f32,
    /// The shape of every segment (only [`CellBound::AGE_EXACT`] rules use the age shapes).
    shape: SegmentBound,
}

impl<L: ExtinctionLaw, B: CellBound> Iterator for GridSegments<'_, L, B> {
    type Item = MajorantSegment;

    #[inline]
    fn next(&mut self) -> Option<MajorantSegment> {
        let (t_min, t_max, cell) = self.dda.next()?;
        let tau_max = self.tau_max[cell];
        let (s_near, s_far) = (self.s_offset + t_min, self.s_offset + t_max);
        let sigma_maj = if tau_max > 0.0 {
            self.bound.bound(&self.law, self.table, cell, tau_max, s_near, s_far)
        } else {
            0.0
        };
        let tau_min = self.tau_min.get(cell).copied().unwrap_or(0.0);
        Some(MajorantSegment { t_min, t_max, sigma_maj, tau_max, bound: self.shape, tau_min })
    }
}

/// A uniform grid of per-cell max τ with a bound rule `R`.
#[derive(Clone, Debug)]
pub struct GridMajorant<R: CellBound> {
    grid: MajorantGrid,
    rule: R,
}

impl<R: CellBound> GridMajorant<R> {
    /// The underlying grid.
    pub fn grid(&self) -> &MajorantGrid {
        &self.grid
    }

    /// The structure with per-cell minima of `field` on its segments.
    pub fn with_minorants(self, field: &DensityField) -> Self {
        Self { grid: self.grid.with_minorants(field), ..self }
    }

    /// The bound rule.
    pub fn rule(&self) -> &R {
        &self.rule
    }
}

impl<R: CellBound> MajorantStructure for GridMajorant<R> {
    const AGE_EXACT: bool = R::AGE_EXACT;
    type Segments<'a, L: ExtinctionLaw + 'a>
        = GridSegments<'a, L, R>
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
        GridSegments {
            dda: Dda::start(&self.grid.frame, ray, t_min, t_max),
            tau_max: &self.grid.tau_max,
            tau_min: &self.grid.tau_min,
            bound: &self.rule,
            table: self.rule.table_for(law.as_law()),
            law,
            s_offset,
            shape: match (R::AGE_EXACT, self.grid.uniform) {
                (false, _) => SegmentBound::Constant,
                (true, false) => SegmentBound::AgeLaw,
                (true, true) => SegmentBound::AgeLawExact,
            },
        }
    }

    fn bytes(&self) -> usize {
        self.grid.bytes() + self.rule.bytes()
    }
}

/// `grid-a`, the seed's method A.
pub type GridA = GridMajorant<MethodA>;
/// `grid-b`, the seed's method B with its table of age bins.
pub type GridB = GridMajorant<MethodB>;
/// `grid-b-direct`, method B's bound computed directly.
pub type GridBDirect = GridMajorant<MethodBDirect>;
/// `grid-age`, the age-exact grid.
pub type GridAge = GridMajorant<MethodAge>;

/// Method A: a cell's bound is sup_s σ(τ_cell, s) (= τ_cell for `gamma2`), whatever the age.
#[derive(Clone, Copy, Debug, Default)]
pub struct MethodA;

impl GridA {
    /// Method A over `grid`.
    pub fn new(grid: MajorantGrid) -> Self {
        Self { grid, rule: MethodA }
    }
}

impl CellBound for MethodA {
    #[inline(always)]
    fn bound<L: ExtinctionLaw>(
        &self,
        law: &L,
        _: Option<&[f32]>,
        _: usize,
        tau_max: f32,
        _: f32,
        _: f32,
    ) -> f32 {
        law.sigma_sup(tau_max) * ROUNDING_GUARD
    }
}

/// Method B without a table: the s-dependent bound computed from the segment's age range —
/// the far end for laws increasing in s, the near end for decreasing ones (Eq. (23)) — as
/// tight as a per-segment constant can be.
#[derive(Clone, Copy, Debug, Default)]
pub struct MethodBDirect;

impl GridBDirect {
    /// Direct method B over `grid`.
    pub fn new(grid: MajorantGrid) -> Self {
        Self { grid, rule: MethodBDirect }
    }
}

impl CellBound for MethodBDirect {
    #[inline(always)]
    fn bound<L: ExtinctionLaw>(
        &self,
        law: &L,
        _: Option<&[f32]>,
        _: usize,
        tau_max: f32,
        s_near: f32,
        s_far: f32,
    ) -> f32 {
        law.bound(tau_max, s_near, s_far)
    }
}

/// The age-exact grid: inside a cell the majorant is σ̄(s) = σ(τ_cell, s) · guard, the law
/// itself at the cell's τ bound, at every age of the segment ([`SegmentBound::AgeLaw`]) — as
/// tight as a bound that knows only τ_cell can be, with no age bins and no per-segment sup. The
/// traversal samples its tentative collisions by inverting the law's optical depth. The
/// constant [`bound`](CellBound::bound) it also reports is σ̄'s sup over the segment's ages, as
/// method B-direct's, for whoever wants one number per segment.
#[derive(Clone, Copy, Debug, Default)]
pub struct MethodAge;

impl GridAge {
    /// The age-exact grid over `grid`.
    pub fn new(grid: MajorantGrid) -> Self {
        Self { grid, rule: MethodAge }
    }
}

impl CellBound for MethodAge {
    const AGE_EXACT: bool = true;

    /// The constant companion bound is method B-direct's.
    #[inline(always)]
    fn bound<L: ExtinctionLaw>(
        &self,
        law: &L,
        table: Option<&[f32]>,
        cell: usize,
        tau_max: f32,
        s_near: f32,
        s_far: f32,
    ) -> f32 {
        MethodBDirect.bound(law, table, cell, tau_max, s_near, s_far)
    }
}

/// Method B as published: with W the cell diagonal, every cell stores σ̃(τ_cell, kW) for
/// k = 0 … n, n = ⌈box diagonal / W⌉, and a segment uses the bin of its **far** end's age (the
/// smallest k with s_far ≤ kW; the near end would under-bound and bias the result). For a law
/// decreasing in s the bin is the largest kW ≤ s_near. Ages beyond the last bin (possible on
/// first flights that start outside the box) use sup_s σ.
#[derive(Clone, Debug)]
pub struct MethodB {
    bin_width: f32,
    inv_bin_width: f32,
    bins: usize,
    tables: Vec<(Law, Vec<f32>)>,
}

impl GridB {
    /// Method B over `grid`, tabulated for each s-dependent law in `laws`.
    pub fn new(grid: MajorantGrid, laws: &[Law]) -> Self {
        let bin_width = grid.cell_diagonal();
        let bins = (grid.bounds().diagonal() / bin_width).ceil() as usize;
        let mut tables: Vec<(Law, Vec<f32>)> = Vec::new();
        for &law in laws {
            if law.monotonicity() == Monotonicity::Constant || tables.iter().any(|(l, _)| *l == law) {
                continue;
            }
            let table = grid
                .tau_max()
                .iter()
                .flat_map(|&tau| {
                    (0..=bins).map(move |k| law.sigma(tau, k as f32 * bin_width) * ROUNDING_GUARD)
                })
                .collect();
            tables.push((law, table));
        }
        Self { grid, rule: MethodB { bin_width, inv_bin_width: 1.0 / bin_width, bins, tables } }
    }
}

impl MethodB {
    /// W, the width of one age bin (the cell diagonal).
    pub fn bin_width(&self) -> f32 {
        self.bin_width
    }

    /// n: bins per cell are k = 0 … n.
    pub fn bins(&self) -> usize {
        self.bins
    }
}

impl CellBound for MethodB {
    fn table_for(&self, law: Law) -> Option<&[f32]> {
        self.tables.iter().find(|(l, _)| *l == law).map(|(_, t)| t.as_slice())
    }

    fn bytes(&self) -> usize {
        self.tables.iter().map(|(_, t)| t.len() * std::mem::size_of::<f32>()).sum()
    }

    #[inline(always)]
    fn bound<L: ExtinctionLaw>(
        &self,
        law: &L,
        table: Option<&[f32]>,
        cell: usize,
        tau_max: f32,
        s_near: f32,
        s_far: f32,
    ) -> f32 {
        let Some(table) = table else {
            // An s-independent law (or one the structure was not built for): no bins to use.
            return law.sigma_sup(tau_max) * ROUNDING_GUARD;
        };
        let row = &table[cell * (self.bins + 1)..(cell + 1) * (self.bins + 1)];
        match L::MONOTONICITY {
            Monotonicity::Increasing => {
                // Smallest k with s_far ≤ kW. The bin edge is recomputed in the table's own
                // arithmetic so a rounding of the division can never pick a bin below s_far.
                let mut k = (s_far * self.inv_bin_width).ceil() as usize;
                if k <= self.bins && (k as f32) * self.bin_width < s_far {
                    k += 1;
                }
                row.get(k).copied().unwrap_or_else(|| law.sigma_sup(tau_max) * ROUNDING_GUARD)
            }
            Monotonicity::Decreasing => {
                let mut k = ((s_near * self.inv_bin_width).floor() as usize).min(self.bins);
                if k > 0 && (k as f32) * self.bin_width > s_near {
                    k -= 1;
                }
                row[k]
            }
            Monotonicity::Constant => law.sigma_sup(tau_max) * ROUNDING_GUARD,
        }
    }
}
