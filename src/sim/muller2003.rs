//! The seed model: Müller, Charypar & Gross (2003) SPH with the Desbrun & Cani (1996) equation of
//! state p = k(ρ − ρ0), as SPEC.md restates thesis §2.2:
//!
//! - ρ_i = Σ_j m_j W_poly6(r_ij) (the particle itself included);
//! - f_i^p = −Σ_j m_j (p_i + p_j)/(2ρ_j) ∇W_spiky(r_ij);
//! - f_i^v = μ Σ_j m_j (v_j − v_i)/ρ_j ∇²W_visc(r_ij), with μ = (μ_i + μ_j)/2 between fluids;
//! - a_i = (f_i^p + f_i^v)/ρ_i + g.
//!
//! Both passes are gather loops (each particle sums over its own neighbours, in grid order), so
//! the result does not depend on how rayon splits the work.

use rayon::prelude::*;

use super::Vector;
use super::grid::Grid;
use super::kernels::Muller2003Kernels;

/// Particles per parallel task: large enough that task overhead is small.
pub const CHUNK: usize = 1024;

/// Material constants of one fluid.
#[derive(Clone, Copy, Debug)]
pub struct FluidConstants {
    pub rest_density: f32,
    pub stiffness: f32,
    pub viscosity: f32,
}

/// The seed solver and its per-particle scratch, reused every step.
#[derive(Debug)]
pub struct Muller2003 {
    pub kernels: Muller2003Kernels,
    fluids: Vec<FluidConstants>,
    pressure: Vec<f32>,
    /// m_j/ρ_j, p_j m_j/ρ_j and μ_j m_j/ρ_j: what the force pass needs of each neighbour.
    volume: Vec<f32>,
    pressure_volume: Vec<f32>,
    viscosity_volume: Vec<f32>,
}

impl Muller2003 {
    pub fn new(kernels: Muller2003Kernels, fluids: Vec<FluidConstants>) -> Self {
        Self {
            kernels,
            fluids,
            pressure: Vec::new(),
            volume: Vec::new(),
            pressure_volume: Vec::new(),
            viscosity_volume: Vec::new(),
        }
    }

    /// Pressure of each particle from the last density pass.
    pub fn pressure(&self) -> &[f32] {
        &self.pressure
    }

    /// Summation density into `density`.
    pub fn density<V: Vector>(&self, grid: &Grid<V>, pos: &[V], mass: &[f32], density: &mut [f32]) {
        let k = &self.kernels;
        density.par_chunks_mut(CHUNK).enumerate().for_each(|(c, out)| {
            for (o, rho) in out.iter_mut().enumerate() {
                let i = c * CHUNK + o;
                let xi = pos[i];
                let mut sum = 0.0f32;
                grid.for_each_candidate_range(i, |range| {
                    for j in range {
                        let d = xi - pos[j];
                        sum += mass[j] * k.poly6(d.length_squared());
                    }
                });
                *rho = sum;
            }
        });
    }

    /// Accelerations at the current state into `acc`, gravity included.
    #[allow(clippy::too_many_arguments)]
    pub fn accelerations<V: Vector>(
        &mut self,
        grid: &Grid<V>,
        pos: &[V],
        vel: &[V],
        mass: &[f32],
        fluid: &[u16],
        density: &[f32],
        gravity: V,
        acc: &mut [V],
    ) {
        let n = pos.len();
        for v in [&mut self.pressure, &mut self.volume, &mut self.pressure_volume, &mut self.viscosity_volume] {
            v.resize(n, 0.0);
        }
        let fluids = &self.fluids;
        (
            self.pressure.par_chunks_mut(CHUNK),
            self.volume.par_chunks_mut(CHUNK),
            self.pressure_volume.par_chunks_mut(CHUNK),
            self.viscosity_volume.par_chunks_mut(CHUNK),
        )
            .into_par_iter()
            .enumerate()
            .for_each(|(c, (p, vol, pvol, mvol))| {
                for o in 0..p.len() {
                    let i = c * CHUNK + o;
                    let f = &fluids[fluid[i] as usize];
                    p[o] = f.stiffness * (density[i] - f.rest_density);
                    vol[o] = mass[i] / density[i];
                    pvol[o] = p[o] * vol[o];
                    mvol[o] = f.viscosity * vol[o];
                }
            });

        let k = &self.kernels;
        let (pressure, volume, pvolume, mvolume) =
            (&self.pressure, &self.volume, &self.pressure_volume, &self.viscosity_volume);
        acc.par_chunks_mut(CHUNK).enumerate().for_each(|(c, out)| {
            for (o, a) in out.iter_mut().enumerate() {
                let i = c * CHUNK + o;
                let (xi, vi, pi) = (pos[i], vel[i], pressure[i]);
                let mui = fluids[fluid[i] as usize].viscosity;
                let mut fp = V::ZERO;
                let mut fv = V::ZERO;
                grid.for_each_candidate_range(i, |range| {
                    for j in range {
                        let d = xi - pos[j];
                        let r2 = d.length_squared();
                        // r2 > 0 skips the particle itself (and exact duplicates, whose
                        // direction is undefined).
                        if r2 < k.h2 && r2 > 0.0 {
                            let r = r2.sqrt();
                            let grad = k.spiky_grad_magnitude(r) / r;
                            fp += d * ((pi * volume[j] + pvolume[j]) * grad);
                            fv += (vel[j] - vi) * ((mui * volume[j] + mvolume[j]) * k.visc_laplacian(r));
                        }
                    }
                });
                *a = (fp + fv) * (0.5 / density[i]) + gravity;
            }
        });
    }
}
