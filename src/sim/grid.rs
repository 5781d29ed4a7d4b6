//! Uniform-grid neighbour search (thesis §2.2.5.2), built each step by a counting sort of the
//! particles by cell. The caller reorders its particle arrays into cell order, so that the
//! candidates of a particle are a few contiguous index ranges: one per row of neighbouring cells
//! (3 in 2D, 9 in 3D when the cell side is at least h).
//!
//! The grid spans the bounding box of the particles, not the scene box, so a small block in a
//! large tank costs a few cells, and the cell count is capped near the particle count (cells grow
//! when the particles are sparse): the sort stays O(N) whatever the scene.

use std::ops::Range;

use rayon::prelude::*;

use super::Vector;

/// Slack on the cell side so that float rounding in the cell index can never put two particles
/// closer than h more than one cell apart.
const CELL_SLACK: f32 = 1.0 + 1e-5;

#[derive(Debug)]
pub struct Grid<V: Vector> {
    origin: V,
    inv_cell: f32,
    /// Cells per axis; the third is 1 in 2D.
    dims: [usize; 3],
    /// How many cells each side of a particle's own cell may hold neighbours.
    reach: usize,
    /// `cell_start[c]..cell_start[c + 1]` are the sorted slots of cell `c`; one extra entry.
    cell_start: Vec<u32>,
    /// Cell of each particle, in the caller's current order, then in sorted order.
    keys: Vec<u32>,
    sorted_keys: Vec<u32>,
    /// `order[slot]` = index before sorting of the particle now in `slot`.
    order: Vec<u32>,
}

impl<V: Vector> Default for Grid<V> {
    fn default() -> Self {
        Self {
            origin: V::ZERO,
            inv_cell: 1.0,
            dims: [1; 3],
            reach: 1,
            cell_start: Vec::new(),
            keys: Vec::new(),
            sorted_keys: Vec::new(),
            order: Vec::new(),
        }
    }
}

impl<V: Vector> Grid<V> {
    /// Sorts `positions` into cells of side `cell_factor · h` (at least h/8) and returns the
    /// permutation: slot `s` of the new order holds the particle that was at `order[s]`. The sort
    /// is stable, so equal scenes give equal orders whatever the thread count.
    pub fn rebuild(&mut self, positions: &[V], h: f32, cell_factor: f32) -> &[u32] {
        let n = positions.len();
        let (lo, hi) = bounds(positions);
        let mut cell = (cell_factor.max(0.125) * h) * CELL_SLACK;
        // Keep the cell count O(N): sparse particles in a big box get bigger cells.
        let max_cells = (2 * n + 4096) as f64;
        loop {
            let dims = cell_dims::<V>(lo, hi, cell);
            if dims.iter().map(|&d| d as f64).product::<f64>() <= max_cells {
                self.dims = dims;
                break;
            }
            cell *= 1.25;
        }
        self.origin = lo;
        self.inv_cell = 1.0 / cell;
        self.reach = (h / cell).ceil().max(1.0) as usize;

        let (origin, inv_cell, dims) = (self.origin, self.inv_cell, self.dims);
        self.keys.resize(n, 0);
        self.keys
            .par_iter_mut()
            .zip(positions.par_iter())
            .with_min_len(4096)
            .for_each(|(key, &p)| *key = cell_key(p, origin, inv_cell, dims));

        let cells = dims[0] * dims[1] * dims[2];
        self.cell_start.clear();
        self.cell_start.resize(cells + 1, 0);
        for &k in &self.keys {
            self.cell_start[k as usize + 1] += 1;
        }
        for c in 0..cells {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        // Scatter with a moving cursor per cell; `sorted_keys` doubles as the cursor array.
        self.order.resize(n, 0);
        self.sorted_keys.clear();
        self.sorted_keys.extend_from_slice(&self.cell_start[..cells]);
        for (i, &k) in self.keys.iter().enumerate() {
            let slot = &mut self.sorted_keys[k as usize];
            self.order[*slot as usize] = i as u32;
            *slot += 1;
        }
        self.sorted_keys.resize(n, 0);
        let keys = &self.keys;
        self.sorted_keys
            .par_iter_mut()
            .zip(self.order.par_iter())
            .with_min_len(4096)
            .for_each(|(sk, &o)| *sk = keys[o as usize]);
        &self.order
    }

    /// Calls `f` with each contiguous range of sorted slots that may hold neighbours (within h)
    /// of the particle in `slot`. Ranges include the particle itself.
    #[inline(always)]
    pub fn for_each_candidate_range(&self, slot: usize, mut f: impl FnMut(Range<usize>)) {
        let key = self.sorted_keys[slot] as usize;
        let [nx, ny, nz] = self.dims;
        let cx = key % nx;
        let cy = (key / nx) % ny;
        let cz = key / (nx * ny);
        let r = self.reach;
        let x0 = cx.saturating_sub(r);
        let x1 = (cx + r).min(nx - 1);
        let (y0, y1) = (cy.saturating_sub(r), (cy + r).min(ny - 1));
        let (z0, z1) = if V::DIM == 3 { (cz.saturating_sub(r), (cz + r).min(nz - 1)) } else { (0, 0) };
        for z in z0..=z1 {
            for y in y0..=y1 {
                let row = (z * ny + y) * nx;
                let start = self.cell_start[row + x0] as usize;
                let end = self.cell_start[row + x1 + 1] as usize;
                if start < end {
                    f(start..end);
                }
            }
        }
    }

    /// Number of cells in the current grid (for memory and diagnostics).
    pub fn cell_count(&self) -> usize {
        self.dims.iter().product()
    }
}

fn bounds<V: Vector>(positions: &[V]) -> (V, V) {
    let first = positions.first().copied().unwrap_or(V::ZERO);
    positions
        .par_iter()
        .with_min_len(4096)
        .fold(|| (first, first), |(lo, hi), &p| (lo.min_by_axis(p), hi.max_by_axis(p)))
        .reduce(|| (first, first), |(a, b), (c, d)| (a.min_by_axis(c), b.max_by_axis(d)))
}

fn cell_dims<V: Vector>(lo: V, hi: V, cell: f32) -> [usize; 3] {
    let mut dims = [1usize; 3];
    for (a, d) in dims.iter_mut().enumerate().take(V::DIM) {
        let extent = (hi.axis(a) - lo.axis(a)).max(0.0);
        *d = (extent / cell) as usize + 1;
    }
    dims
}

#[inline(always)]
fn cell_key<V: Vector>(p: V, origin: V, inv_cell: f32, dims: [usize; 3]) -> u32 {
    let mut key = 0usize;
    let mut stride = 1usize;
    for (a, &d) in dims.iter().enumerate().take(V::DIM) {
        let c = (((p.axis(a) - origin.axis(a)) * inv_cell) as usize).min(d - 1);
        key += c * stride;
        stride *= d;
    }
    key as u32
}

#[cfg(test)]
mod tests {
    use glam::{Vec2, Vec3};
    use rand::{Rng, SeedableRng};
    use rand_pcg::Pcg64Mcg;

    use super::*;

    fn grid_neighbours<V: Vector>(pos: &[V], h: f32, factor: f32) -> Vec<Vec<u32>> {
        let mut grid = Grid::<V>::default();
        let order = grid.rebuild(pos, h, factor).to_vec();
        let sorted: Vec<V> = order.iter().map(|&o| pos[o as usize]).collect();
        let mut out = vec![Vec::new(); pos.len()];
        for slot in 0..pos.len() {
            let mut list = Vec::new();
            grid.for_each_candidate_range(slot, |range| {
                for j in range {
                    if (sorted[slot] - sorted[j]).length_squared() < h * h {
                        list.push(order[j]);
                    }
                }
            });
            list.sort_unstable();
            out[order[slot] as usize] = list;
        }
        out
    }

    fn brute_force<V: Vector>(pos: &[V], h: f32) -> Vec<Vec<u32>> {
        pos.iter()
            .map(|&p| (0..pos.len() as u32).filter(|&j| (p - pos[j as usize]).length_squared() < h * h).collect())
            .collect()
    }

    #[test]
    fn grid_matches_brute_force_on_random_clouds() {
        let mut rng = Pcg64Mcg::seed_from_u64(7);
        for factor in [0.5_f32, 1.0, 2.0, 4.0] {
            let p2: Vec<Vec2> =
                (0..2000).map(|_| Vec2::new(rng.random_range(-1.0..1.0), rng.random_range(-0.3..0.7))).collect();
            assert_eq!(grid_neighbours(&p2, 0.07, factor), brute_force(&p2, 0.07), "2D factor {factor}");
            let p3: Vec<Vec3> =
                (0..2000).map(|_| Vec3::new(rng.random::<f32>(), rng.random::<f32>(), rng.random::<f32>())).collect();
            assert_eq!(grid_neighbours(&p3, 0.11, factor), brute_force(&p3, 0.11), "3D factor {factor}");
        }
    }

    #[test]
    fn pairs_at_the_support_edge() {
        // A pair at 0.9999 h is neighbours; at h and 1.0001 h it is not (r² < h² is strict).
        let h = 0.068_f32;
        for (scale, expect) in [(0.9999_f32, true), (1.0, false), (1.0001, false)] {
            let pos = vec![Vec2::new(0.3, 0.2), Vec2::new(0.3 + h * scale, 0.2)];
            let n = grid_neighbours(&pos, h, 1.0);
            assert_eq!(n[0].contains(&1), expect, "scale {scale}");
            let pos3 = vec![Vec3::new(0.1, 0.2, 0.3), Vec3::new(0.1, 0.2, 0.3 + h * scale)];
            assert_eq!(grid_neighbours(&pos3, h, 1.0)[0].contains(&1), expect, "3D scale {scale}");
        }
    }

    #[test]
    fn sparse_particles_in_a_huge_box_keep_the_cell_count_bounded() {
        let pos = vec![Vec3::new(-1000.0, 0.0, 0.0), Vec3::new(1000.0, 5.0, -700.0), Vec3::ZERO];
        let mut grid = Grid::<Vec3>::default();
        grid.rebuild(&pos, 0.01, 1.0);
        assert!(grid.cell_count() <= 2 * 3 + 4096);
        assert_eq!(grid_neighbours(&pos, 0.01, 1.0), brute_force(&pos, 0.01));
    }
}
