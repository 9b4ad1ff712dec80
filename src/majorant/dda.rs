//! 3D-DDA (Amanatides & Woo) over a uniform grid of cells.
//!
//! Robust to the cases that break naive traversals: axis-parallel rays and −0.0 components
//! (a zero component never steps: its next crossing is +∞), grazing rays whose entry point
//! rounds to just outside the grid (the cell is clamped and crossings are never allowed to lie
//! before the current parameter), and rays that end inside the grid.

use crate::geometry::{Aabb, Ray, Vec3};

/// The traversal state: yields `(t0, t1, cell_index)` for each cell the ray interval crosses,
/// contiguous (each `t0` is the previous `t1`), from the interval's start to its end.
#[derive(Clone, Debug)]
pub struct Dda {
    t: f32,
    t_end: f32,
    cell: [i32; 3],
    step: [i32; 3],
    exit: [i32; 3],
    next_t: [f32; 3],
    delta_t: [f32; 3],
    stride: [i32; 3],
}

impl Dda {
    /// Traversal of `[t_min, t_max]` (already clipped to `bounds`) through a grid of `res`
    /// cells over `bounds`.
    pub fn new(bounds: &Aabb, res: [usize; 3], ray: &Ray, t_min: f32, t_max: f32) -> Self {
        let res_i = [res[0] as i32, res[1] as i32, res[2] as i32];
        let to_grid = Vec3::new(res[0] as f32, res[1] as f32, res[2] as f32) / bounds.extent();
        // Grid-space position at t_min and grid-space direction (t stays the world parameter).
        let p = (ray.at(t_min) - bounds.min) * to_grid;
        let d = ray.d * to_grid;
        let mut dda = Self {
            t: t_min,
            t_end: t_max,
            cell: [0; 3],
            step: [0; 3],
            exit: [0; 3],
            next_t: [f32::INFINITY; 3],
            delta_t: [f32::INFINITY; 3],
            stride: [1, res_i[0], res_i[0] * res_i[1]],
        };
        for a in 0..3 {
            // Truncation is floor for p ≥ 0, and the clamp sends p < 0 to cell 0 anyway (this
            // avoids a libm floor call on baseline x86-64).
            dda.cell[a] = (p[a].max(0.0) as i32).min(res_i[a] - 1);
            let c = dda.cell[a] as f32;
            if d[a] > 0.0 {
                dda.step[a] = 1;
                dda.exit[a] = res_i[a];
                dda.delta_t[a] = 1.0 / d[a];
                dda.next_t[a] = t_min + ((c + 1.0 - p[a]) / d[a]).max(0.0);
            } else if d[a] < 0.0 {
                dda.step[a] = -1;
                dda.exit[a] = -1;
                dda.delta_t[a] = -1.0 / d[a];
                dda.next_t[a] = t_min + ((c - p[a]) / d[a]).max(0.0);
            } else {
                // Handle zero and −0.0 components: the ray never leaves this slab of cells.
                dda.exit[a] = i32::MIN;
            }
        }
        dda
    }

    /// Linear index of the current cell (x fastest).
    #[inline(always)]
    fn index(&self) -> usize {
        (self.cell[0] * self.stride[0] + self.cell[1] * self.stride[1] + self.cell[2] * self.stride[2])
            as usize
    }
}

impl Iterator for Dda {
    type Item = (f32, f32, usize);

    #[inline]
    fn next(&mut self) -> Option<Self::Item> {
        if self.t >= self.t_end {
            return None;
        }
        // The axis whose cell face is crossed first.
        let a = if self.next_t[0] < self.next_t[1] {
            if self.next_t[0] < self.next_t[2] { 0 } else { 2 }
        } else if self.next_t[1] < self.next_t[2] {
            1
        } else {
            2
        };
        let t0 = self.t;
        let t1 = self.next_t[a].min(self.t_end);
        let cell = self.index();
        self.t = t1;
        if self.next_t[a] < self.t_end {
            if self.cell[a] + self.step[a] == self.exit[a] {
                // Leaving the grid before t_end happens only by rounding (t_end is the box
                // exit): stay in the last cell so the cover still reaches t_end exactly.
                self.next_t[a] = f32::INFINITY;
            } else {
                self.cell[a] += self.step[a];
                self.next_t[a] += self.delta_t[a];
            }
        }
        Some((t0, t1, cell))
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
