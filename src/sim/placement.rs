//! Initial particle placement: a regular lattice (near equilibrium, the default) or the thesis'
//! seeded uniform random fill of the "liquid cube".

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;

use crate::scene::{Block, Placement, Scene};

/// The initial state of every particle, in block order (the order of particle ids).
#[derive(Debug, Default)]
pub struct InitialState {
    pub positions: Vec<[f32; 3]>,
    pub velocities: Vec<[f32; 3]>,
    pub fluids: Vec<u16>,
}

pub fn place(scene: &Scene) -> InitialState {
    let dim = scene.dimensions;
    let total = scene.particle_count() as usize;
    let mut out = InitialState {
        positions: Vec::with_capacity(total),
        velocities: Vec::with_capacity(total),
        fluids: Vec::with_capacity(total),
    };
    for (index, block) in scene.blocks.iter().enumerate() {
        let before = out.positions.len();
        match block.placement {
            Placement::Lattice => lattice(block, dim, &mut out.positions),
            Placement::Random => random(block, dim, block_seed(scene.seed, index), &mut out.positions),
        }
        let added = out.positions.len() - before;
        match block.taylor_green {
            Some(u) => {
                let (lo, hi) = (scene.world.box_min, scene.world.box_max);
                for p in &out.positions[before..] {
                    let v = taylor_green_velocity(u, *p, lo, hi);
                    out.velocities.push(std::array::from_fn(|a| block.velocity[a] + v[a]));
                }
            }
            None => out.velocities.extend(std::iter::repeat_n(block.velocity, added)),
        }
        out.fluids.extend(std::iter::repeat_n(block.fluid as u16, added));
    }
    out
}

/// The 2D Taylor–Green vortex of amplitude `u` over the periodic box `lo`..`hi`:
/// u = −U cos(k_x x) sin(k_y y), v = U (k_x/k_y) sin(k_x x) cos(k_y y), k = 2π/side, which is
/// divergence-free (and the classic field for a square box).
pub fn taylor_green_velocity(u: f32, p: [f32; 3], lo: [f32; 3], hi: [f32; 3]) -> [f32; 3] {
    let k = |a: usize| 2.0 * std::f64::consts::PI / f64::from(hi[a] - lo[a]);
    let (kx, ky) = (k(0), k(1));
    let (x, y) = (f64::from(p[0] - lo[0]) * kx, f64::from(p[1] - lo[1]) * ky);
    let u = f64::from(u);
    [(-u * x.cos() * y.sin()) as f32, (u * kx / ky * x.sin() * y.cos()) as f32, 0.0]
}

/// The pressure of that vortex, less the mean: p = −ρ U²/4 (cos 2k_x x + (k_x/k_y)² cos 2k_y y).
pub fn taylor_green_pressure(u: f32, rho: f32, p: [f32; 3], lo: [f32; 3], hi: [f32; 3]) -> f32 {
    let k = |a: usize| 2.0 * std::f64::consts::PI / f64::from(hi[a] - lo[a]);
    let (kx, ky) = (k(0), k(1));
    let (x, y) = (f64::from(p[0] - lo[0]) * kx, f64::from(p[1] - lo[1]) * ky);
    let u = f64::from(u);
    (-f64::from(rho) * u * u / 4.0 * ((2.0 * x).cos() + (kx / ky).powi(2) * (2.0 * y).cos())) as f32
}

/// Independent, reproducible streams per block: the scene seed mixed with the block index.
fn block_seed(seed: u64, block: usize) -> u64 {
    seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ (block as u64).wrapping_add(1).wrapping_mul(0xD1B5_4A32_D192_ED03)
}

fn lattice(block: &Block, dim: usize, out: &mut Vec<[f32; 3]>) {
    let l = block.lattice(dim);
    let [nx, ny, nz] = l.n;
    // x fastest, then z, then y: a partial last layer lies on top.
    let mut placed = 0;
    'fill: for iy in 0..ny {
        for iz in 0..nz {
            for ix in 0..nx {
                if placed == l.count {
                    break 'fill;
                }
                let idx = [ix, iy, iz];
                let mut p = [0.0f32; 3];
                for a in 0..dim {
                    p[a] = l.first[a] + idx[a] as f32 * l.spacing[a];
                }
                out.push(p);
                placed += 1;
            }
        }
    }
}

fn random(block: &Block, dim: usize, seed: u64, out: &mut Vec<[f32; 3]>) {
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    for _ in 0..block.particle_count(dim) {
        let mut p = [0.0f32; 3];
        for a in 0..dim {
            let u: f32 = rng.random();
            p[a] = block.min[a] + u * (block.max[a] - block.min[a]);
        }
        out.push(p);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{Fill, Scene};

    fn scene(top: &str, extra: &str) -> Scene {
        let text = format!(
            "{top}dimensions = 2\n[time]\ndt = 0.001\nduration = 0.01\n[world]\nbox_min = [0, 0]\nbox_max = [1, 1]\n\
             [[fluid]]\nh = 0.1\nrest_density = 1000\nstiffness = 1\nparticle_mass = 1\n{extra}"
        );
        Scene::parse(&text, "test").unwrap()
    }

    #[test]
    fn lattice_count_is_exact_and_inside_the_block() {
        let s = scene("", "[[block]]\nmin = [0.1, 0.1]\nmax = [0.6, 0.9]\ncount = 1000\n");
        let state = place(&s);
        assert_eq!(state.positions.len(), 1000);
        for p in &state.positions {
            assert!((0.1..=0.6).contains(&p[0]) && (0.1..=0.9).contains(&p[1]), "{p:?}");
        }
    }

    #[test]
    fn lattice_spacing_is_respected() {
        let s = scene("", "[[block]]\nmin = [0, 0]\nmax = [0.5, 0.25]\nspacing = 0.05\n");
        assert_eq!(s.blocks[0].fill, Fill::Spacing(0.05));
        let state = place(&s);
        assert_eq!(state.positions.len(), 50);
        assert!((state.positions[1][0] - state.positions[0][0] - 0.05).abs() < 1e-6);
        assert!((state.positions[0][0] - 0.025).abs() < 1e-6);
    }

    #[test]
    fn random_placement_is_seeded() {
        let a =
            place(&scene("seed = 5\n", "[[block]]\nmin = [0, 0]\nmax = [1, 1]\ncount = 10\nplacement = \"random\"\n"));
        let b =
            place(&scene("seed = 5\n", "[[block]]\nmin = [0, 0]\nmax = [1, 1]\ncount = 10\nplacement = \"random\"\n"));
        let c =
            place(&scene("seed = 6\n", "[[block]]\nmin = [0, 0]\nmax = [1, 1]\ncount = 10\nplacement = \"random\"\n"));
        assert_eq!(a.positions, b.positions);
        assert_ne!(a.positions, c.positions);
    }
}
