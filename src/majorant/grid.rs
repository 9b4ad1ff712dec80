//! The uniform-grid structures: method A, method B (tabulated), method B (direct) and the
//! age-exact grid.
//!
//! All four share one [`MajorantGrid`] of per-cell max τ and one DDA traversal; they differ
//! only in how a cell's τ_max and the segment's age range become a bound ([`CellBound`]).
//!
//! **Extreme voxels.** A valid grid may hold a speck — one voxel of τ = 10⁹…10³⁸ among
//! ordinary ones (an opaque grain). Its cell's τ_max would make every flight or shadow ray
//! crossing the cell take ~τ_max · chord tentative collisions, hanging the render. Cells whose
//! bound is both optically huge and far above their minimum are therefore refined *along the
//! ray* ([`LocalCells`]): the cell's interval is bisected until each piece's exact range
//! ([`DensityField::tau_range_between`]) is tight (max ≤ 2 · min, at most one null per real
//! collision) or cheap (max · length ≤ 1). The bisection follows the speck's interpolated ramp
//! down to f32 resolution. A piece still unresolved there — shorter than the rounding of its
//! lookup points, where the density climbs by more than f32 can locate — keeps its exact bound
//! if it is optically moderate (crossing it is then cheap), and is stepped over if its optical
//! depth (trapezoid rule) exceeds `OPAQUE_DEPTH`: as a ray tracer resolves a surface only to
//! f32 precision, the flight then collides just beyond it, in the first resolved piece. What
//! this cannot reproduce is the optical depth *inside* such a layer — the 10⁻³⁸-thin skin of a
//! 10³⁸ speck through which its scattered light leaves — so the speck's own shading is that of
//! a surface at f32 resolution (measured: within statistical error of a 10³ speck for nearest
//! lookup, up to 25 % darker in the central pixel for trilinear).

use rayon::prelude::*;

use crate::density::DensityField;
use crate::density::field::DensitySource;
use crate::free_path::law::ROUNDING_GUARD;
use crate::free_path::{ExtinctionLaw, Law, Monotonicity};
use crate::geometry::{Aabb, Ray, Vec3};

use super::{Dda, GridFrame, MajorantSegment, MajorantStructure, PointBound, SegmentBound};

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
    /// Cells refined along the ray around extreme voxels (None: there are none).
    local: Option<Box<LocalCells>>,
    /// A finer grid of maxima read at tentative collisions (None unless built
    /// [`with_point_bound`](Self::with_point_bound)).
    point: Option<PointBound>,
}

/// A cell whose bound times its diagonal exceeds this (tentative collisions per crossing)…
const EXTREME_DEPTH: f32 = 1e3;
/// … and exceeds its minimum this many times over is refined along the ray.
const EXTREME_RATIO: f32 = 64.0;
/// Trapezoid optical depth beyond which a piece below f32 resolution is stepped over as
/// opaque (a flight would cross it with probability e⁻²⁰ ≈ 2·10⁻⁹).
const OPAQUE_DEPTH: f32 = 20.0;
/// Deepest bisection of a cell's interval (far below f32 resolution: the ulp test ends it).
const MAX_BISECTIONS: u32 = 48;

/// The cells of a [`MajorantGrid`] that are refined along the ray, with the field to refine
/// them from and what to tell the user about them.
#[derive(Clone, Debug)]
pub struct LocalCells {
    field: DensityField,
    /// Flagged cell indices, sorted.
    cells: Vec<u32>,
    /// The most extreme of them.
    pub worst: ExtremeCell,
}

/// The most extreme cell of a grid, for the warning that names it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExtremeCell {
    /// Number of refined cells.
    pub count: usize,
    /// The largest τ in them.
    pub tau_max: f32,
    /// The smallest τ in that cell.
    pub tau_min: f32,
    /// The voxel holding `tau_max` (grid index), if the density is a voxel grid.
    pub voxel: Option<[usize; 3]>,
}

impl std::fmt::Display for ExtremeCell {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{} majorant cell(s) hold extreme voxels: τ up to {:e}", self.count, self.tau_max)?;
        if let Some([x, y, z]) = self.voxel {
            write!(f, " at voxel ({x}, {y}, {z})")?;
        }
        let range = if self.tau_min > 0.0 { self.tau_max / self.tau_min } else { f32::INFINITY };
        write!(f, ", {range:.1e} times the smallest τ in its cell")
    }
}

impl LocalCells {
    fn contains(&self, cell: usize) -> bool {
        self.cells.binary_search(&(cell as u32)).is_ok()
    }
}

/// `f(lo, hi)` of every cell of a `res` grid over the unit box (box-local corners), x fastest,
/// computed in parallel over z-slabs.
pub(super) fn per_cell(res: [usize; 3], f: impl Fn(Vec3, Vec3) -> f32 + Sync) -> Vec<f32> {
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
        let mut grid = Self {
            bounds: field.bounds(),
            res,
            frame: GridFrame::new(&field.bounds(), res),
            tau_max,
            tau_min: Vec::new(),
            uniform: matches!(field.source(), DensitySource::Constant(_)),
            local: None,
            point: None,
        };
        grid.local = grid.find_extreme_cells(field).map(Box::new);
        grid
    }

    /// The cells whose bound would explode flights ([`EXTREME_DEPTH`], [`EXTREME_RATIO`]).
    fn find_extreme_cells(&self, field: &DensityField) -> Option<LocalCells> {
        let diagonal = self.cell_diagonal();
        let inv = Vec3::new(1.0 / self.res[0] as f32, 1.0 / self.res[1] as f32, 1.0 / self.res[2] as f32);
        let corner = |i: usize| {
            Vec3::new(
                (i % self.res[0]) as f32,
                (i / self.res[0] % self.res[1]) as f32,
                (i / (self.res[0] * self.res[1])) as f32,
            ) * inv
        };
        let mut cells = Vec::new();
        let mut worst: Option<(usize, f32, f32)> = None;
        for (i, &tau) in self.tau_max.iter().enumerate() {
            if tau * diagonal <= EXTREME_DEPTH || tau.is_nan() {
                continue;
            }
            let lo = corner(i);
            let min = field.tau_min_in(lo, lo + inv);
            if tau > EXTREME_RATIO * min {
                cells.push(i as u32);
                if worst.is_none_or(|(_, t, _)| tau > t) {
                    worst = Some((i, tau, min));
                }
            }
        }
        let (i, tau_max, tau_min) = worst?;
        let voxel = match field.source() {
            DensitySource::Grid { grid, .. } => {
                let res = grid.res();
                let lo = corner(i);
                let range = |a: usize, x: f32| ((x * res[a] as f32) as usize).min(res[a] - 1);
                let ilo = [0, 1, 2].map(|a| range(a, lo[a]));
                let ihi = [0, 1, 2].map(|a| range(a, lo[a] + inv[a]));
                Some(crate::density::exact_range::argmax_in(grid, ilo, ihi).0)
            }
            DensitySource::Constant(_) | DensitySource::Sparse { .. } => None,
        };
        let count = cells.len();
        Some(LocalCells {
            field: field.clone(),
            cells,
            worst: ExtremeCell { count, tau_max, tau_min, voxel },
        })
    }

    /// The cells refined along the ray around extreme voxels, if any.
    pub fn extreme_cells(&self) -> Option<&ExtremeCell> {
        self.local.as_ref().map(|l| &l.worst)
    }

    /// Whether the grid keeps per-cell minima ([`with_minorants`](Self::with_minorants)).
    pub fn has_minorants(&self) -> bool {
        !self.tau_min.is_empty()
    }

    /// The grid with per-cell minima of `field` too (for residual ratio tracking).
    pub fn with_minorants(mut self, field: &DensityField) -> Self {
        self.tau_min = per_cell(self.res, |lo, hi| field.tau_min_in(lo, hi));
        self
    }

    /// The grid without per-cell minima (their memory freed).
    pub fn without_minorants(self) -> Self {
        Self { tau_min: Vec::new(), ..self }
    }

    /// The grid with a [`PointBound`] of `field` at `res` cells, or at [`PointBound::res_for`]
    /// its own resolution if `res` is None (then unchanged where that gives none).
    pub fn with_point_bound(self, field: &DensityField, res: Option<[usize; 3]>) -> Self {
        let res = res.or_else(|| PointBound::res_for(field, self.res));
        Self { point: res.map(|res| PointBound::new(field, res)), ..self }
    }

    /// The grid without its point bound.
    pub fn without_point_bound(self) -> Self {
        Self { point: None, ..self }
    }

    /// The point bound, if the grid keeps one.
    pub fn point_bound(&self) -> Option<&PointBound> {
        self.point.as_ref()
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
        (self.tau_max.len() + self.tau_min.len() + self.local.as_ref().map_or(0, |l| l.cells.len()))
            * std::mem::size_of::<f32>()
            + self.point.as_ref().map_or(0, PointBound::bytes)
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

/// Where the bisection of one refined cell's interval stands: the next piece is the k-th of
/// 2^level equal pieces of `[t0, t1]`.
#[derive(Clone, Copy, Debug)]
struct Bisection {
    t0: f32,
    t1: f32,
    level: u32,
    k: u64,
}

/// The traversal of one flight through a grid structure.
pub struct GridSegments<'a, L: ExtinctionLaw, B: CellBound> {
    /// The ray, for the pieces of refined cells.
    ray: Ray,
    local: Option<&'a LocalCells>,
    /// The refined cell being bisected, if any.
    bisection: Option<Bisection>,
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

    #[inline(always)]
    fn next(&mut self) -> Option<MajorantSegment> {
        if let Some(b) = self.bisection {
            return Some(self.next_piece(b));
        }
        let (t_min, t_max, cell) = self.dda.next()?;
        if let Some(local) = self.local
            && local.contains(cell)
        {
            return Some(self.next_piece(Bisection { t0: t_min, t1: t_max, level: 0, k: 0 }));
        }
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

impl<L: ExtinctionLaw, B: CellBound> GridSegments<'_, L, B> {
    /// The next piece of a refined cell: the first piece of the in-order dyadic bisection of
    /// `[t0, t1]`, from where `b` stands, that is tight, cheap or at f32 resolution.
    #[cold]
    fn next_piece(&mut self, mut b: Bisection) -> MajorantSegment {
        let local = self.local.expect("only refined cells are bisected");
        loop {
            let n = (1u64 << b.level) as f64;
            let (t0, len) = (f64::from(b.t0), f64::from(b.t1) - f64::from(b.t0));
            let a = (t0 + len * b.k as f64 / n) as f32;
            let z = if b.k + 1 == 1u64 << b.level { b.t1 } else { (t0 + len * (b.k + 1) as f64 / n) as f32 };
            let (pa, pz) = (self.ray.at(a), self.ray.at(z));
            let (max, min) = local.field.tau_range_between(pa, pz);
            let (s_near, s_far) = (self.s_offset + a, self.s_offset + z);
            // No table: method B's bins belong to the whole cell; every rule's untabulated
            // bound at the piece's own max is valid.
            let bound = |tau: f32| {
                if tau > 0.0 { self.bound.bound(&self.law, None, 0, tau, s_near, s_far) } else { 0.0 }
            };
            let sigma_maj = bound(max);
            // Resolved in space: the rule's bound at the piece's max is within 2× of its bound at
            // the piece's min (what refining further could gain), or the piece is cheap. (How
            // loose the rule itself is in the age is the rule's business, not the bisection's.)
            let tight = sigma_maj <= 2.0 * bound(min) || sigma_maj * (z - a) <= 1.0;
            // Unresolved: the piece is shorter than the rounding of the lookup points on it
            // (measured in position, not in t, which may be near 0 at a flight's start).
            let resolution = 4.0 * f32::EPSILON * pa.abs().max(pz.abs()).max_element().max(f32::MIN_POSITIVE);
            let unresolved = z - a <= resolution || b.level >= MAX_BISECTIONS;
            if !tight && !unresolved {
                b.level += 1;
                b.k *= 2;
                continue;
            }
            // Emit [a, z]; then step to the next piece: the right sibling, or up while the
            // piece just done was a right child.
            b.k += 1;
            while b.level > 0 && b.k.is_multiple_of(2) {
                b.k /= 2;
                b.level -= 1;
            }
            self.bisection = (b.level > 0).then_some(b);
            if !tight {
                // Below f32 resolution. Where the piece is optically thin or moderate its own
                // bound is cheap (σ̄·length ≤ 2 × the trapezoid depth) and exact; an opaque one
                // is stepped over (see the module docs).
                let depth = 0.5 * (z - a) * (sigma_maj + bound(min));
                if depth > OPAQUE_DEPTH {
                    return MajorantSegment {
                        t_min: a,
                        t_max: z,
                        sigma_maj: 0.0,
                        tau_max: 0.0,
                        bound: SegmentBound::Constant,
                        tau_min: 0.0,
                    };
                }
            }
            let shape = if self.shape == SegmentBound::Constant {
                SegmentBound::Constant
            } else {
                SegmentBound::AgeLaw
            };
            return MajorantSegment {
                t_min: a,
                t_max: z,
                sigma_maj,
                tau_max: max,
                bound: shape,
                tau_min: min,
            };
        }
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

    /// The structure without per-cell minima.
    pub fn without_minorants(self) -> Self {
        Self { grid: self.grid.without_minorants(), ..self }
    }

    /// The structure with a point bound ([`MajorantGrid::with_point_bound`]).
    pub fn with_point_bound(self, field: &DensityField, res: Option<[usize; 3]>) -> Self {
        Self { grid: self.grid.with_point_bound(field, res), ..self }
    }

    /// The structure without its point bound.
    pub fn without_point_bound(self) -> Self {
        Self { grid: self.grid.without_point_bound(), ..self }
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
            ray: *ray,
            local: self.grid.local.as_deref(),
            bisection: None,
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

    #[inline(always)]
    fn point_tau_max(&self, p: Vec3, segment_tau_max: f32) -> f32 {
        match &self.grid.point {
            Some(point) => point.tau_max_at(p).min(segment_tau_max),
            None => segment_tau_max,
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
