//! The multiphase form of the WCSPH solver ([`super::wcsph`]), for immiscible fluids of
//! different rest density (a scene with a fluid that has `miscible = false`):
//!
//! - each particle keeps its own fluid's Tait equation, p = B_f((ρ/ρ0_f)^7 − 1) with
//!   B_f = ρ0_f c0²/7, so the pressure is continuous across an interface while the density
//!   jumps by the ratio of the rest densities;
//! - the pressure force is −Σ_j m_j (p_i + p_j)/(ρ_i ρ_j) ∇W_ij, that is
//!   −(1/ρ_i) Σ_j V_j (p_i + p_j) ∇W_ij with V_j = m_j/ρ_j (Colagrossi & Landrini 2003,
//!   "Numerical simulation of interfacial flows by smoothed particle hydrodynamics", J. Comput.
//!   Phys. 191; the volume form of Hu & Adams 2006): it depends on the neighbours' volumes, not
//!   their densities, so a light particle next to heavy ones is not pushed by the density jump;
//! - the continuity equation in its volume form, dρ_i/dt = ρ_i Σ_j V_j v_ij·∇W_ij (Colagrossi &
//!   Landrini 2003), for the same reason, with wall particles of volume V_b;
//! - the δ-SPH density diffusion (Molteni & Colagrossi 2009, Fourtakas et al. 2019) only between
//!   particles of the same fluid: its ψ_ij ∝ ρ_j − ρ_i assumes one ρ0, and across an interface
//!   it would carry density from the heavy fluid into the light one;
//! - Monaghan's artificial viscosity with the pair's mean density, as in the one-fluid form;
//! - walls: pressure extrapolated with each fluid neighbour's own density (Adami, Hu & Adams
//!   2012, eq. 27, which is written for several phases) and the force
//!   −(1/ρ_i) Σ_b V_b (p_i + p_b) ∇W_ib;
//! - a start in hydrostatic equilibrium through stacked blocks: a particle's pressure is the
//!   weight of every block above it, each at its fluid's ρ0 ([`stacked_pressure`]).
//!
//! The fluids stay apart because each particle belongs to one fluid for good, and the
//! interface is as sharp as the particles are; its tension, when a scene sets
//! `interface_tension`, is the continuum surface force of [`super::csf`].

use rayon::prelude::*;

use super::lanes::Lanes;
use super::lanes::chunk_for;
use crate::scene::Scene;

/// Whether `scene` needs the multiphase form: one of its fluids is immiscible.
pub(super) fn needed(scene: &Scene) -> bool {
    scene.fluids.iter().any(|f| !f.miscible)
}

/// Each particle's fluid index as f32, what the density pass compares.
pub(super) fn fill_tags(tag: &mut [f32], fluid: &[u16]) {
    let chunk = chunk_for(tag.len());
    tag.par_chunks_mut(chunk).enumerate().for_each(|(c, out)| {
        for (t, &f) in out.iter_mut().zip(&fluid[c * chunk..]) {
            *t = f32::from(f);
        }
    });
}

/// The pair term of dρ_i/dt (before the kernel's t³ and gradient constant):
/// V_j [ρ_i v_ij·x_ij − 2δħc0 (ρ_j − ρ_i − Δρ^H_ij)], the diffusion only when j is of i's fluid.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn rate_term<L: Lanes>(
    s: L,
    rho_i: L::F,
    vol: L::F,
    vd: L::F,
    two_delta: L::F,
    drho: L::F,
    tag_i: L::F,
    tag_j: L::F,
) -> L::F {
    let d = s.sub(tag_j, tag_i);
    let same = s.lt(s.mul(d, d), s.splat(0.25));
    s.mul(vol, s.sub(s.mul(rho_i, vd), s.mul(two_delta, s.keep(drho, same))))
}

/// The pair factor of the force between fluid particles: V_j (p_i + p_j)/ρ_i + m_j Π_ij, so that
/// Σ_j of it times ∇W_ij is m_j (p_i + p_j)/(ρ_i ρ_j) + m_j Π_ij (Colagrossi & Landrini 2003).
#[inline(always)]
pub(super) fn pair_pressure<L: Lanes>(
    s: L,
    m: L::F,
    vol: L::F,
    p_i: L::F,
    p_j: L::F,
    inv_rho_i: L::F,
    pi: L::F,
) -> L::F {
    s.mul_add(s.mul(vol, s.add(p_i, p_j)), inv_rho_i, s.mul(m, pi))
}

/// The same for a wall particle of volume V_b, pressure p_b = (p_b/ρ_b²) ρ_b² and lent mass m_b
/// (for the artificial viscosity): V_b (p_i + p_b)/ρ_i + m_b Π_ib.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn wall_pressure_pair<L: Lanes>(
    s: L,
    mb: L::F,
    vb: L::F,
    p_i: L::F,
    pt_b: L::F,
    rho_b: L::F,
    inv_rho_i: L::F,
    pi: L::F,
) -> L::F {
    let p_b = s.mul(pt_b, s.mul(rho_b, rho_b));
    s.mul_add(s.mul(vb, s.add(p_i, p_b)), inv_rho_i, s.mul(mb, pi))
}

/// The hydrostatic pressure of each particle at `positions`, with gravity `g` (m/s²) along
/// −`up` (a unit vector): the weight of the blocks above it, Σ over the blocks that cover the
/// particle's column of ρ̄_block g × the height of the block above the particle, where ρ̄ is the
/// block's mass over its volume (ρ0 for a lattice block of mass ρ0 dx^d; blocks that overlap,
/// two random blocks mixed in one box, each count with their share). Columns are tested on the
/// axes across gravity (|up_a| < 0.5), so the stacking is exact for gravity along an axis. A
/// lone lattice block gives ρ0 g × depth below its top, as the one-fluid start does.
pub(super) fn stacked_pressure(scene: &Scene, positions: &[[f32; 3]], g: f32, up: [f32; 3]) -> Vec<f32> {
    let dim = scene.dimensions;
    let dot = |p: [f32; 3]| (0..dim).map(|a| p[a] * up[a]).sum::<f32>();
    let spans: Vec<(f32, f32, f32)> = scene
        .blocks
        .iter()
        .map(|b| {
            let corners = (0..1usize << dim)
                .map(|c| dot(std::array::from_fn(|a| if c >> a & 1 == 0 { b.min[a] } else { b.max[a] })));
            let (lo, hi) = corners.fold((f32::MAX, f32::MIN), |(lo, hi), h| (lo.min(h), hi.max(h)));
            let volume: f32 = (0..dim).map(|a| b.max[a] - b.min[a]).product();
            let mass = b.particle_count(dim) as f32 * scene.fluids[b.fluid].particle_mass;
            (lo, hi, if volume > 0.0 { mass / volume } else { 0.0 })
        })
        .collect();
    let chunk = chunk_for(positions.len());
    let mut p = vec![0.0; positions.len()];
    p.par_chunks_mut(chunk).enumerate().for_each(|(c, out)| {
        for (o, x) in out.iter_mut().zip(&positions[c * chunk..]) {
            let height = dot(*x);
            let mut sum = 0.0f32;
            for (b, &(lo, hi, rho)) in scene.blocks.iter().zip(&spans) {
                let covers = (0..dim).all(|a| up[a].abs() >= 0.5 || (b.min[a] <= x[a] && x[a] <= b.max[a]));
                if covers && height < hi {
                    sum += rho * g * (hi - height.max(lo));
                }
            }
            *o = sum;
        }
    });
    p
}
