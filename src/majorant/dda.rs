//! 3D-DDA (Amanatides & Woo) over a uniform grid of cells.
//!
//! Robust to the cases that break naive traversals: axis-parallel rays and −0.0 components
//! (a zero component never steps: its next crossing is +∞), grazing rays whose entry point
//! rounds to just outside the grid (the cell is clamped and crossings are never allowed to lie
//! before the current parameter), and rays that end inside the grid.

use crate::geometry::{Aabb, Ray, Vec3};

/// A uniform grid's placement, precomputed once per structure so that starting a traversal
/// (once per flight and per shadow ray — millions per second) costs no division by the box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridFrame {
    min: Vec3,
    to_grid: Vec3,
    res: [i32; 3],
    stride: [i32; 3],
}

impl GridFrame {
    /// `res` cells over `bounds`.
    pub fn new(bounds: &Aabb, res: [usize; 3]) -> Self {
        let res = res.map(|r| r as i32);
        Self {
            min: bounds.min,
            to_grid: Vec3::new(res[0] as f32, res[1] as f32, res[2] as f32) / bounds.extent(),
            res,
            stride: [1, res[0], res[0] * res[1]],
        }
    }

    /// `res` cells from `min`, `to_grid` cells per world unit along each axis (for frames made
    /// per traversal, such as a refined cell's sub-grid, where the division is precomputed).
    #[inline]
    pub fn with_scale(min: Vec3, to_grid: Vec3, res: [usize; 3]) -> Self {
        let res = res.map(|r| r as i32);
        Self { min, to_grid, res, stride: [1, res[0], res[0] * res[1]] }
    }

    /// Index of the cell holding the world point `p`, points outside (or rounded outside)
    /// clamped into the boundary cells, as [`Dda::start`] clamps its entry cell.
    #[inline(always)]
    pub fn cell_of(&self, p: Vec3) -> usize {
        let g = ((p - self.min) * self.to_grid).to_array();
        let mut index = 0;
        for ((g, res), stride) in g.into_iter().zip(self.res).zip(self.stride) {
            index += (g.max(0.0) as i32).min(res - 1) * stride;
        }
        index as usize
    }
}

/// The traversal state: yields `(t0, t1, cell_index)` for each cell the ray interval crosses,
/// contiguous (each `t0` is the previous `t1`), from the interval's start to its end.
///
/// Each face crossing is computed from the integer cell it leads out of,
/// `t_min + (face − p₀)/d`, rather than by adding a per-cell Δt: the error stays a few ulp
/// however many cells are crossed, instead of growing with their number. The cell index is
/// updated incrementally (one add per step).
#[derive(Clone, Debug)]
pub struct Dda {
    t: f32,
    t_end: f32,
    t_min: f32,
    index: i32,
    /// Grid-space position at `t_min`.
    p0: [f32; 3],
    /// 1 / grid-space direction (±∞ for a zero component, never used then).
    inv_d: [f32; 3],
    /// The coordinate of the next face crossed along each axis.
    face: [f32; 3],
    /// +1 or −1 along each axis (0 if the ray does not move along it).
    dir: [f32; 3],
    /// Index change of one step along each axis.
    step: [i32; 3],
    /// Steps left along each axis before the grid's last cell.
    left: [i32; 3],
    next_t: [f32; 3],
}

impl Dda {
    /// A traversal of `[t_min, t_max]` of `ray` over `res` cells of `bounds` (for one-off
    /// use; structures keep a [`GridFrame`] and call [`Dda::start`]).
    pub fn new(bounds: &Aabb, res: [usize; 3], ray: &Ray, t_min: f32, t_max: f32) -> Self {
        Self::start(&GridFrame::new(bounds, res), ray, t_min, t_max)
    }

    /// A traversal of `[t_min, t_max]` of `ray`, an interval inside the frame's box (up to
    /// rounding: points just outside are clamped into the boundary cells).
    #[inline]
    pub fn start(frame: &GridFrame, ray: &Ray, t_min: f32, t_max: f32) -> Self {
        let p = (ray.at(t_min) - frame.min) * frame.to_grid;
        let d = ray.d * frame.to_grid;
        let inv = d.recip();
        let mut dda = Self {
            t: t_min,
            t_end: t_max,
            t_min,
            index: 0,
            p0: p.to_array(),
            inv_d: inv.to_array(),
            face: [0.0; 3],
            dir: [0.0; 3],
            step: [0; 3],
            left: [0; 3],
            next_t: [f32::INFINITY; 3],
        };
        for a in 0..3 {
            // Truncation is floor for p ≥ 0, and the clamp sends p < 0 to cell 0 anyway (this
            // avoids a libm floor call on baseline x86-64).
            let cell = (p[a].max(0.0) as i32).min(frame.res[a] - 1);
            dda.index += cell * frame.stride[a];
            // A zero or −0.0 component never steps: its crossing stays +∞.
            if d[a] > 0.0 {
                dda.dir[a] = 1.0;
                dda.step[a] = frame.stride[a];
                dda.left[a] = frame.res[a] - 1 - cell;
                dda.face[a] = (cell + 1) as f32;
            } else if d[a] < 0.0 {
                dda.dir[a] = -1.0;
                dda.step[a] = -frame.stride[a];
                dda.left[a] = cell;
                dda.face[a] = cell as f32;
            } else {
                continue;
            }
            dda.next_t[a] = dda.crossing(a);
        }
        dda
    }

    /// Ray parameter of the next face along axis `a`, never before the interval's start
    /// (a clamped entry point may lie past the first face by rounding).
    #[inline(always)]
    fn crossing(&self, a: usize) -> f32 {
        self.t_min + ((self.face[a] - self.p0[a]) * self.inv_d[a]).max(0.0)
    }
}

impl Iterator for Dda {
    type Item = (f32, f32, usize);

    #[inline(always)]
    fn next(&mut self) -> Option<Self::Item> {
        if self.t >= self.t_end {
            return None;
        }
        // The axis whose cell face is crossed first.
        let [nx, ny, nz] = self.next_t;
        let a = if nx < ny {
            if nx < nz { 0 } else { 2 }
        } else if ny < nz {
            1
        } else {
            2
        };
        let t0 = self.t;
        let crossing = self.next_t[a];
        let cell = self.index as usize;
        if crossing < self.t_end {
            self.t = crossing.max(t0);
            if self.left[a] == 0 {
                // Leaving the grid before t_end happens only by rounding (t_end is the box
                // exit): stay in the last cell so the cover still reaches t_end exactly.
                self.next_t[a] = f32::INFINITY;
            } else {
                self.left[a] -= 1;
                self.index += self.step[a];
                self.face[a] += self.dir[a];
                self.next_t[a] = self.crossing(a);
            }
        } else {
            self.t = self.t_end;
        }
        Some((t0, self.t, cell))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn walk(ray: Ray, res: [usize; 3]) -> Vec<(f32, f32, usize)> {
        let b = Aabb::new(Vec3::new(-1.0, -2.0, 0.0), Vec3::new(1.0, 2.0, 3.0));
        let (t0, t1) = b.intersect(&ray, 0.0, f32::INFINITY).unwrap();
        Dda::new(&b, res, &ray, t0, t1).collect()
    }

    #[test]
    fn axis_parallel_and_negative_zero_rays() {
        // Along −x at y, z inside: crosses 4 cells of a 4-wide grid, in order 3, 2, 1, 0.
        let cells = walk(Ray::new(Vec3::new(2.0, 0.1, 1.1), Vec3::new(-1.0, -0.0, 0.0)), [4, 2, 3]);
        let xs: Vec<usize> = cells.iter().map(|c| c.2 % 4).collect();
        assert_eq!(xs, vec![3, 2, 1, 0]);
        assert!((cells[0].0 - 1.0).abs() < 1e-6 && (cells[3].1 - 3.0).abs() < 1e-6);
        for w in cells.windows(2) {
            assert_eq!(w[0].1, w[1].0);
        }
    }

    #[test]
    fn grazing_ray_along_a_face() {
        // A ray lying exactly in the face y = −2 still yields a contiguous cover.
        let cells = walk(Ray::new(Vec3::new(-1.0, -2.0, 0.5), Vec3::new(1.0, 0.0, 0.0)), [5, 5, 5]);
        assert_eq!(cells.len(), 5);
        assert!((cells.last().unwrap().1 - 2.0).abs() < 1e-6);
    }
}
