//! SPH interpolation onto a regular grid of points: the colour field c(x) = Σ_j (m_j/ρ_j) W(x − x_j)
//! (≈ 1 inside the fluid, 0 away from it) and Shepard averages of up to three per-particle
//! attributes, a(x) = Σ_j V_j a_j W / Σ_j V_j W. Surfaces are drawn from these; W is the poly6
//! kernel of the density. Each node gathers over its own candidates through the neighbour grid
//! (nodes far from every particle cost one cell lookup), in parallel over rows, with the solver's
//! lane kernels: deterministic for any thread count and CPU.

use rayon::prelude::*;

use super::Vector;
use super::grid::{CandidateRanges, Grid};
use super::lanes::{Kernel, LANES, Lanes, dispatch};

/// Sample points: node (i, j, k) at `origin` + (i, j, k)·`cell`, i fastest; `dims[2]` is 1 in 2D.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NodeGrid<V: Vector> {
    pub origin: V,
    pub cell: f32,
    pub dims: [usize; 3],
}

impl<V: Vector> NodeGrid<V> {
    pub fn len(&self) -> usize {
        self.dims.iter().product()
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    pub fn node(&self, i: usize) -> V {
        let [nx, ny, _] = self.dims;
        let idx = [i % nx, (i / nx) % ny, i / (nx * ny)];
        V::from_fn(|d| self.origin.axis(d) + idx[d] as f32 * self.cell)
    }
}

/// The fields at every node.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SampledField {
    pub colour: Vec<f32>,
    /// Shepard averages of the attributes (0 where no particle is near).
    pub attributes: Vec<[f32; 3]>,
}

/// Inputs of the interpolation, in the particles' cell order, padded by `LANES`.
pub(crate) struct Particles<'a> {
    pub x: [&'a [f32]; 3],
    /// m/ρ of each particle.
    pub volume: &'a [f32],
    pub attributes: [&'a [f32]; 3],
    /// How many of `attributes` to average (0 to 3; the rest are left 0).
    pub attribute_count: usize,
    pub h2: f32,
    /// The poly6 normalisation.
    pub poly6: f32,
}

pub(crate) fn sample<V: Vector>(grid: &Grid<V>, p: &Particles<'_>, nodes: &NodeGrid<V>, field: &mut SampledField) {
    let n = nodes.len();
    field.colour.clear();
    field.colour.resize(n, 0.0);
    field.attributes.clear();
    field.attributes.resize(n, [0.0; 3]);
    let [nx, ny, nz] = nodes.dims;
    if n == 0 {
        return;
    }
    // Along x, each node column's grid cell (the same in every row).
    let columns: Vec<Option<usize>> =
        (0..nx).map(|i| grid.cell_along(0, nodes.origin.axis(0) + i as f32 * nodes.cell)).collect();
    // Bands: runs of consecutive rows whose nodes lie in the same layer of grid cells, so that
    // a band's nodes in one column run share their candidates.
    let layer = |r: usize| -> Option<[usize; 2]> {
        let y = grid.cell_along(1, nodes.origin.axis(1) + (r % ny) as f32 * nodes.cell)?;
        let z = if V::DIM == 3 { grid.cell_along(2, nodes.origin.axis(2) + (r / ny) as f32 * nodes.cell)? } else { 0 };
        Some([y, z])
    };
    let mut bands = Vec::new();
    let (mut colour, mut attributes) = (&mut field.colour[..], &mut field.attributes[..]);
    let mut r0 = 0;
    while r0 < ny * nz {
        let key = layer(r0);
        let mut r1 = r0 + 1;
        while r1 < ny * nz && r1 % ny != 0 && layer(r1) == key {
            r1 += 1;
        }
        let (c, rest_c) = std::mem::take(&mut colour).split_at_mut((r1 - r0) * nx);
        let (a, rest_a) = std::mem::take(&mut attributes).split_at_mut((r1 - r0) * nx);
        (colour, attributes) = (rest_c, rest_a);
        if let Some(key) = key {
            bands.push(Band { grid, p, nodes, columns: &columns, first: r0 * nx, key, colour: c, attributes: a });
        }
        r0 = r1;
    }
    let attributes = p.attribute_count;
    bands.into_par_iter().for_each(|band| match attributes {
        0 => dispatch(Sampler::<'_, V, 0>(band)),
        1 => dispatch(Sampler::<'_, V, 1>(band)),
        _ => dispatch(Sampler::<'_, V, 3>(band)),
    });
}

/// Whole rows of nodes, from node `first`, in one layer `key` (y, z) of grid cells.
struct Band<'a, V: Vector> {
    grid: &'a Grid<V>,
    p: &'a Particles<'a>,
    nodes: &'a NodeGrid<V>,
    columns: &'a [Option<usize>],
    first: usize,
    key: [usize; 2],
    colour: &'a mut [f32],
    attributes: &'a mut [[f32; 3]],
}

/// A band of nodes, `K` attributes averaged.
struct Sampler<'a, V: Vector, const K: usize>(Band<'a, V>);

/// Nodes that fall in one grid cell share their candidates: up to this many are summed per
/// candidate load (each node's sums keep their order, so the bits do not change).
const GROUP: usize = 4;

impl<V: Vector, const K: usize> Kernel for Sampler<'_, V, K> {
    type Output = ();
    #[inline(always)]
    fn run<L: Lanes>(self, s: L) {
        let band = self.0;
        let nx = band.columns.len();
        let rows = band.colour.len() / nx;
        let mut i0 = 0;
        while i0 < nx {
            let column = band.columns[i0];
            let mut i1 = i0 + 1;
            while i1 < nx && band.columns[i1] == column {
                i1 += 1;
            }
            let cell = match column {
                Some(x) => Some([x, band.key[0], band.key[1]]),
                None => None,
            };
            let ranges = band.grid.ranges_in(cell);
            if !ranges.as_slice().is_empty() {
                // The run's nodes, row by row, GROUP at a time, the rest one by one.
                let mut group = [0usize; GROUP];
                let mut g = 0;
                for r in 0..rows {
                    for i in i0..i1 {
                        group[g] = r * nx + i;
                        g += 1;
                        if g == GROUP {
                            let (c, a) =
                                node_group::<V, L, GROUP, K>(s, band.p, band.nodes, band.first, group, &ranges);
                            for k in 0..GROUP {
                                band.colour[group[k]] = c[k];
                                band.attributes[group[k]] = a[k];
                            }
                            g = 0;
                        }
                    }
                }
                for &node in &group[..g] {
                    let (c, a) = node_group::<V, L, 1, K>(s, band.p, band.nodes, band.first, [node], &ranges);
                    band.colour[node] = c[0];
                    band.attributes[node] = a[0];
                }
            }
            i0 = i1;
        }
    }
}

/// The colour field and `K` attribute averages at the `G` nodes `first + local[g]`, which
/// share the candidate `ranges`. No closures in here: a closure is compiled without the caller's
/// target features, and the lane intrinsics inside it would become calls.
#[inline(always)]
fn node_group<V: Vector, L: Lanes, const G: usize, const K: usize>(
    s: L,
    p: &Particles<'_>,
    nodes: &NodeGrid<V>,
    first: usize,
    local: [usize; G],
    ranges: &CandidateRanges,
) -> ([f32; G], [[f32; 3]; G]) {
    let (h2, zero) = (s.splat(p.h2), s.splat(0.0));
    let len = p.volume.len().saturating_sub(LANES);
    let mut xi = [[zero; 3]; G];
    for g in 0..G {
        let x = nodes.node(first + local[g]);
        for d in 0..V::DIM {
            xi[g][d] = s.splat(x.axis(d));
        }
    }
    let mut c = [zero; G];
    let mut a = [[zero; 3]; G];
    for &(start, end) in ranges.as_slice() {
        assert!(end as usize <= len);
        let mut j = start as usize;
        while j < end as usize {
            let mut xs = [zero; 3];
            for d in 0..V::DIM {
                // SAFETY: j < end <= len, and every array holds len + LANES values.
                xs[d] = unsafe { s.load(p.x[d], j) };
            }
            // SAFETY: as above.
            let volume = unsafe { s.load(p.volume, j) };
            let mut attr = [zero; 3];
            for k in 0..K {
                // SAFETY: as above.
                attr[k] = unsafe { s.load(p.attributes[k], j) };
            }
            let valid = s.first(end - j as u32);
            for g in 0..G {
                let mut r2 = zero;
                for d in 0..V::DIM {
                    let t = s.sub(xi[g][d], xs[d]);
                    r2 = s.mul_add(t, t, r2);
                }
                let w = s.sub(h2, r2);
                let vw = s.keep(s.mul(s.mul(s.mul(w, w), w), volume), s.lt_in(valid, r2, h2));
                c[g] = s.add(c[g], vw);
                for k in 0..K {
                    a[g][k] = s.mul_add(vw, attr[k], a[g][k]);
                }
            }
            j += LANES;
        }
    }
    let mut colour = [0.0; G];
    let mut averages = [[0.0; 3]; G];
    for g in 0..G {
        let sum = s.sum(c[g]);
        colour[g] = p.poly6 * sum;
        let inv = if sum > 0.0 { 1.0 / sum } else { 0.0 };
        for k in 0..K {
            averages[g][k] = s.sum(a[g][k]) * inv;
        }
    }
    (colour, averages)
}

#[cfg(test)]
mod tests {
    use glam::Vec2;

    use crate::scene::Scene;
    use crate::sim::World;

    use super::*;

    #[test]
    fn colour_field_of_a_lattice_block_is_one_inside_and_zero_outside() {
        // A 1 × 1 block of spacing 0.02 (h = 2.5 spacings): inside, Σ V W is the kernel's
        // partition of unity, 1 up to the lattice's discretisation, measured +1.05 % at every
        // interior node (the discrete sum against the integral): 2 % allows it. Beyond h from
        // every particle the field is exactly 0.
        let text = "dimensions = 2\n[time]\ndt = 0.001\nduration = 0.01\n[world]\nbox_min = [-2, -2]\nbox_max = [2, 2]\n\
                    [[fluid]]\nh = 0.05\nrest_density = 1000\nstiffness = 1\nparticle_mass = 0.4\n\
                    [[block]]\nmin = [-0.5, -0.5]\nmax = [0.5, 0.5]\nspacing = 0.02\n";
        let scene = Scene::parse(text, "field").unwrap();
        let mut world = World::<Vec2>::new(&scene);
        let view = world.view();
        let attribute = vec![7.0; view.len() + LANES];
        let nodes = NodeGrid { origin: Vec2::new(-1.5, 0.0), cell: 0.05, dims: [61, 1, 1] };
        let mut f = SampledField::default();
        view.sample_field(&nodes, [&attribute, &[], &[]], 1, &mut f);
        for (k, &c) in f.colour.iter().enumerate() {
            let x = nodes.node(k).x;
            if x.abs() < 0.4 {
                assert!((c - 1.0).abs() < 0.02, "inside at x = {x}: {c}");
                assert!((f.attributes[k][0] - 7.0).abs() < 1e-4, "Shepard average of a constant");
            } else if x.abs() > 0.5 + 0.05 {
                assert_eq!(c, 0.0, "outside at x = {x}");
            }
        }
    }
}
