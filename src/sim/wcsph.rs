//! Weakly compressible SPH after Becker & Teschner (2007), "Weakly compressible SPH for free
//! surface flows", with the usual companions:
//!
//! - density by the continuity equation, over fluid and wall particles, with δ-SPH density
//!   diffusion (Molteni & Colagrossi 2009) less its hydrostatic part (Fourtakas et al. 2019);
//! - the Tait equation of state p = B((ρ/ρ0)^7 − 1), B = ρ0 c0²/7, clamped at p ≥ 0 (tension
//!   would pull splashing particles into clumps);
//! - the symmetric pressure term −Σ_j m_j (p_i/ρ_i² + p_j/ρ_j²) ∇W_ij, which conserves momentum;
//! - Monaghan's (1994) artificial viscosity Π_ij = −α c0 ħ μ_ij / ρ̄_ij on approaching pairs;
//! - Morris, Fox & Zhu's (1997) laminar viscosity for the physical μ (free-slip at walls);
//! - the Wendland (1995) C2 kernel with support h (smoothing length ħ = h/2);
//! - wall particles whose pressure is extrapolated from the fluid with the hydrostatic
//!   correction of Adami, Hu & Adams (2012), so a wall carries the weight of the fluid on it.
//!
//! With an immiscible fluid in the scene the pair terms take their multiphase form, for fluids
//! of different rest density: see [`super::multiphase`].
//!
//! Summation density was tried first: its pressure at rest is as noisy as the particle
//! arrangement (a few 10⁻⁴ in density is 10 % of the hydrostatic pressure at c0 = 20√(gH)), and
//! it is short of ρ0 at a free surface. Every sum is a gather in a fixed order, so the result is
//! bit-identical for any thread count. The pair loops are written over [`Lanes`] like the seed
//! solver's, and a test checks that the backends agree.

use rayon::prelude::*;

use super::Vector;
use super::akinci2013::{Neighbours, SurfaceTension};
use super::csf::InterfaceTension;
use super::disjoint::{Disjoint, fill_chunks};
use super::grid::Grid;
use super::kernels::WendlandC2;
use super::lanes::{Kernel, Lanes, dispatch, pad_for_lanes};
use super::lanes::{LANES, chunk_for};
use super::multiphase;
use crate::scene::Scene;

/// Material constants of one fluid.
#[derive(Clone, Copy, Debug)]
pub struct WcsphFluid {
    pub rest_density: f32,
    /// c0² (the scene's `stiffness`).
    pub sound_speed2: f32,
    /// Dynamic viscosity μ.
    pub viscosity: f32,
    /// Monaghan's α.
    pub artificial_viscosity: f32,
    /// p at ρ0.
    pub background_pressure: f32,
}

impl WcsphFluid {
    /// Tait's B = ρ0 c0²/7.
    fn b(&self) -> f32 {
        self.rest_density * self.sound_speed2 / 7.0
    }

    /// p(ρ), clamped at 0; the seventh power by multiplication, the same bits everywhere.
    #[inline(always)]
    fn pressure(&self, rho: f32) -> f32 {
        let r = rho / self.rest_density;
        let r2 = r * r;
        let r7 = r2 * r2 * r2 * r;
        (self.b() * (r7 - 1.0) + self.background_pressure).max(0.0)
    }

    /// ρ(p), the inverse of the equation of state (in f64, then rounded).
    fn density_of(&self, p: f32) -> f32 {
        let ratio = 1.0 + (f64::from(p) - f64::from(self.background_pressure)) / f64::from(self.b());
        (f64::from(self.rest_density) * ratio.max(0.0).powf(1.0 / 7.0)) as f32
    }
}

/// Fixed wall particles: layers that fill the kernel support outside each face of the box, and
/// one slab per barrier just right of it (the side the dam holds fluid on is its left).
#[derive(Debug)]
pub struct WallParticles<V: Vector> {
    /// Every wall particle and the barrier it belongs to (`None`: the box).
    all: Vec<([f32; 3], Option<usize>)>,
    /// The barriers in place when the active set was built.
    active: Option<Vec<bool>>,
    /// Active wall particles in the grid's cell order, padded like the fluid's arrays.
    x: [Vec<f32>; 3],
    grid: Grid<V>,
    /// Volume of each wall particle, spacing^d.
    volume: f32,
    /// Extrapolated pressure, the density the equation of state gives for it and p/ρ² (the
    /// last two padded by `LANES`).
    pressure: Vec<f32>,
    density: Vec<f32>,
    pressure_term: Vec<f32>,
}

impl<V: Vector> WallParticles<V> {
    /// Walls for the box `min`..`max` at `spacing`, with `layers` layers, and for barriers at
    /// each `barriers` x.
    pub fn new(min: V, max: V, spacing: f32, layers: usize, barriers: &[f32]) -> Self {
        let mut all = Vec::new();
        // Per axis: coordinates below the box, inside it (spread to fit it exactly) and above.
        let axis = |a: usize| -> (Vec<f32>, Vec<f32>, Vec<f32>) {
            let (lo, hi) = (min.axis(a), max.axis(a));
            let n = ((hi - lo) / spacing).round().max(1.0) as usize;
            let s = (hi - lo) / n as f32;
            let below = (0..layers).map(|k| lo - (k as f32 + 0.5) * spacing).collect();
            let inside = (0..n).map(|i| lo + (i as f32 + 0.5) * s).collect();
            let above = (0..layers).map(|k| hi + (k as f32 + 0.5) * spacing).collect();
            (below, inside, above)
        };
        let axes: Vec<_> = (0..V::DIM).map(axis).collect();
        let lists: Vec<Vec<(f32, bool)>> = axes
            .iter()
            .map(|(b, i, a)| {
                b.iter()
                    .map(|&c| (c, false))
                    .chain(i.iter().map(|&c| (c, true)))
                    .chain(a.iter().map(|&c| (c, false)))
                    .collect()
            })
            .collect();
        let z_list = if V::DIM == 3 { lists[2].clone() } else { vec![(0.0, true)] };
        for &(z, zin) in &z_list {
            for &(y, yin) in &lists[1] {
                for &(x, xin) in &lists[0] {
                    if !(xin && yin && zin) {
                        all.push(([x, y, z], None));
                    }
                }
            }
        }
        // A barrier: `layers` columns right of its x, over the inside of the other axes.
        let z_inside: Vec<f32> = if V::DIM == 3 { axes[2].1.clone() } else { vec![0.0] };
        for (b, &bx) in barriers.iter().enumerate() {
            for &z in &z_inside {
                for &y in &axes[1].1 {
                    for k in 0..layers {
                        all.push(([bx + (k as f32 + 0.5) * spacing, y, z], Some(b)));
                    }
                }
            }
        }
        Self {
            all,
            active: None,
            x: Default::default(),
            grid: Grid::default(),
            volume: spacing.powi(V::DIM as i32),
            pressure: Vec::new(),
            density: Vec::new(),
            pressure_term: Vec::new(),
        }
    }

    /// Walls for a round dish of `radius` about the axis through `centre` along `axis`,
    /// inscribed in the box `min`..`max`: `layers` rings outside the rim (in 3D at every
    /// level of the box, plus the floor and ceiling layers out to the outer ring).
    pub fn dish(min: V, max: V, spacing: f32, layers: usize, (centre, radius, axis): ([f32; 3], f32, usize)) -> Self {
        let mut walls = Self::new(min, max, spacing, layers, &[]);
        let reach = radius + layers as f32 * spacing;
        let planar = |p: &[f32; 3]| -> f32 {
            (0..V::DIM).filter(|&a| a != axis).map(|a| (p[a] - centre[a]).powi(2)).sum::<f32>().sqrt()
        };
        // The box's faces across the axis (3D: floor and ceiling) within the outer ring.
        let (lo, hi) = (min.axis(axis.min(V::DIM - 1)), max.axis(axis.min(V::DIM - 1)));
        walls.all.retain(|(p, _)| V::DIM == 3 && (p[axis] < lo || p[axis] > hi) && planar(p) <= reach);
        let levels: Vec<f32> = if V::DIM == 3 {
            let n = ((hi - lo) / spacing).round().max(1.0) as usize;
            let s = (hi - lo) / n as f32;
            (0..n).map(|i| lo + (i as f32 + 0.5) * s).collect()
        } else {
            vec![0.0]
        };
        let (a, b) = if V::DIM == 2 { (0, 1) } else { (2, 0) };
        for &level in &levels {
            for k in 0..layers {
                let r = radius + (k as f32 + 0.5) * spacing;
                let count = (std::f32::consts::TAU * r / spacing).round().max(3.0) as usize;
                for i in 0..count {
                    let phi = std::f32::consts::TAU * (i as f32 + 0.5 * (k % 2) as f32) / count as f32;
                    let mut p = [0.0f32; 3];
                    p[a] = centre[a] + r * phi.cos();
                    p[b] = centre[b] + r * phi.sin();
                    if V::DIM == 3 {
                        p[axis] = level;
                    }
                    walls.all.push((p, None));
                }
            }
        }
        walls
    }

    /// Wall particles in use (box and barriers in place).
    pub fn len(&self) -> usize {
        self.pressure.len()
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Makes the active set the box plus the barriers flagged in `barriers`, and sorts it into
    /// its grid (only when that set changes: walls do not move).
    /// Positions of the active wall particles, in their grid's order.
    pub(super) fn positions(&self) -> [&[f32]; 3] {
        [&self.x[0], &self.x[1], &self.x[2]]
    }

    pub(super) fn grid(&self) -> &Grid<V> {
        &self.grid
    }

    /// Volume of one wall particle.
    pub(super) fn volume(&self) -> f32 {
        self.volume
    }

    pub(super) fn activate(&mut self, barriers: &[bool], h: f32) {
        if self.active.as_deref() == Some(barriers) {
            return;
        }
        let chosen: Vec<[f32; 3]> = self
            .all
            .iter()
            .filter(|(_, b)| b.is_none_or(|b| barriers.get(b).copied().unwrap_or(false)))
            .map(|&(p, _)| p)
            .collect();
        let n = chosen.len();
        let raw: [Vec<f32>; 3] = std::array::from_fn(|d| chosen.iter().map(|p| p[d]).collect());
        let order = self.grid.rebuild([&raw[0], &raw[1], &raw[2]], n, None, h, 1.0).to_vec();
        for d in 0..3 {
            self.x[d] = if d < V::DIM {
                let mut c: Vec<f32> = order.iter().map(|&o| raw[d][o as usize]).collect();
                c.resize(n + LANES, 0.0);
                c
            } else {
                Vec::new()
            };
        }
        self.pressure = vec![0.0; n];
        self.density = vec![0.0; n + LANES];
        self.pressure_term = vec![0.0; n + LANES];
        self.active = Some(barriers.to_vec());
    }
}

/// The WCSPH solver and its per-particle scratch.
#[derive(Debug)]
pub struct Wcsph<V: Vector> {
    pub kernel: WendlandC2,
    fluids: Vec<WcsphFluid>,
    /// What the pair loops read of each neighbour, all padded by `LANES`: density, m/ρ,
    /// pressure, p/ρ², α c0 and μ.
    rho: Vec<f32>,
    volume: Vec<f32>,
    pressure: Vec<f32>,
    pressure_term: Vec<f32>,
    alpha_c: Vec<f32>,
    viscosity: Vec<f32>,
    /// dρ/dt of each particle.
    rate: Vec<f32>,
    walls: Option<WallParticles<V>>,
    /// Sides of a periodic box, if the box is periodic.
    period: Option<[f32; 3]>,
    /// ∇C_i = Σ_j V_j ∇W_ij per component (periodic boxes): what particle shifting follows.
    concentration_gradient: [Vec<f32>; 3],
    /// The multiphase form of [`multiphase`] (a scene with an immiscible fluid), and each
    /// particle's fluid index as f32 (padded), which it reads.
    multiphase: bool,
    tag: Vec<f32>,
    /// Surface tension (Akinci et al. 2013) and interface tension (CSF), only when the scene
    /// sets a tension: other scenes run no tension pass.
    surface_tension: Option<Box<SurfaceTension<V>>>,
    interface_tension: Option<Box<InterfaceTension<V>>>,
    /// The larger of each fluid's surface and interface tension, N/m.
    tension_sigma: Vec<f32>,
}

/// δ of the density diffusion: 0.1, the value Molteni & Colagrossi and Antuono et al. use.
const DELTA: f32 = 0.1;

/// Inputs of a pass, in the particles' cell order, padded by `LANES`.
pub struct State<'a> {
    pub x: [&'a [f32]; 3],
    pub v: [&'a [f32]; 3],
    pub mass: &'a [f32],
    pub fluid: &'a [u16],
}

impl<V: Vector> Wcsph<V> {
    pub fn new(h: f32, fluids: Vec<WcsphFluid>, walls: Option<WallParticles<V>>) -> Self {
        Self {
            kernel: WendlandC2::new(V::DIM, h),
            fluids,
            rho: Vec::new(),
            volume: Vec::new(),
            pressure: Vec::new(),
            pressure_term: Vec::new(),
            alpha_c: Vec::new(),
            viscosity: Vec::new(),
            rate: Vec::new(),
            walls,
            period: None,
            concentration_gradient: Default::default(),
            multiphase: false,
            tag: Vec::new(),
            surface_tension: None,
            interface_tension: None,
            tension_sigma: Vec::new(),
        }
    }

    /// Takes the surface and interface tensions of `scene`'s fluids (none if all are 0).
    pub fn set_tension(&mut self, scene: &Scene) {
        self.surface_tension = SurfaceTension::of(scene).map(Box::new);
        self.interface_tension = InterfaceTension::of(scene).map(Box::new);
        self.tension_sigma = scene.fluids.iter().map(|f| f.surface_tension.max(f.interface_tension)).collect();
    }

    /// A bound on the energy the tensions can give the flow, J: σ times the surface of every
    /// particle as a droplet of its own, π dx (2D, per metre of depth) or π dx² (3D) with
    /// dx = (m/ρ0)^(1/d). The guard's energy budget adds it (0 without tension).
    pub fn tension_energy(&self, mass: &[f32], fluid: &[u16]) -> f64 {
        if self.tension_sigma.iter().all(|&s| s == 0.0) {
            return 0.0;
        }
        let d = V::DIM as f64;
        let per_particle = |f: u16, m: f32| {
            let dx = (f64::from(m) / f64::from(self.fluids[f as usize].rest_density)).powf(1.0 / d);
            f64::from(self.tension_sigma[f as usize]) * std::f64::consts::PI * dx.powf(d - 1.0)
        };
        fluid.iter().zip(mass).map(|(&f, &m)| per_particle(f, m)).sum()
    }

    /// Switches to the multiphase formulation of [`multiphase`].
    pub fn set_multiphase(&mut self) {
        self.multiphase = true;
    }

    pub fn is_multiphase(&self) -> bool {
        self.multiphase
    }

    /// ∇C of each particle from the last force pass, in a periodic box (else `None`).
    pub fn concentration_gradient(&self) -> Option<[&[f32]; 3]> {
        self.period?;
        let g = &self.concentration_gradient;
        Some([&g[0], &g[1], &g[2]])
    }

    /// Makes the box `min`..`max` periodic: pairs are taken to their nearest image.
    pub fn set_periodic(&mut self, min: V, max: V) {
        self.period = Some(std::array::from_fn(|d| if d < V::DIM { max.axis(d) - min.axis(d) } else { 1.0 }));
    }

    /// Changes fluid `f`'s viscosity μ (a timeline's `set`).
    pub fn set_viscosity(&mut self, f: usize, viscosity: f32) {
        self.fluids[f].viscosity = viscosity;
    }

    pub fn fluid(&self, f: u16) -> &WcsphFluid {
        &self.fluids[f as usize]
    }

    /// m/ρ of each particle, padded by `LANES` (what the surface sampler reads).
    pub fn volume(&self) -> &[f32] {
        &self.volume
    }

    pub fn max_rest_density(&self) -> f32 {
        self.fluids.iter().map(|f| f.rest_density).fold(0.0, f32::max)
    }

    /// Pressure of each particle from the last density update.
    pub fn pressure(&self) -> &[f32] {
        &self.pressure[..self.pressure.len().saturating_sub(LANES)]
    }

    pub fn walls(&self) -> Option<&WallParticles<V>> {
        self.walls.as_ref()
    }

    /// Puts the barriers flagged in `barriers` in place (wall particles only).
    pub fn set_barriers(&mut self, barriers: &[bool]) {
        let h = self.kernel.h;
        if let Some(w) = self.walls.as_mut() {
            w.activate(barriers, h);
        }
    }

    fn pair_constants(&self, gravity: V) -> PairConstants {
        let k = self.kernel;
        let hbar = 0.5 * k.h;
        PairConstants {
            h2: k.h2,
            inv_h: k.inv_h,
            hbar,
            eps: 0.01 * hbar * hbar,
            gravity: gravity.to_xyz(),
            period: self.period,
        }
    }

    /// Advances every density by `dt` with the continuity equation and updates the pressures:
    /// ρ_i += dt [Σ_j m_j v_ij·∇W_ij + Σ_b m_b v_i·∇W_ib + D_i], at the current positions with
    /// the velocities that moved the particles there (v at the half step). D_i is the δ-SPH
    /// density diffusion of Molteni & Colagrossi (2009), δ ħ c0 Σ_j ψ_ij·∇W_ij m_j/ρ_j with
    /// ψ_ij = 2(ρ_j − ρ_i − Δρ^H_ij) x_ji/r², where the hydrostatic difference
    /// Δρ^H_ij = (ρ0/c0²) g·x_ji is taken out (Fourtakas et al. 2019), so that a column at rest
    /// keeps its density gradient. `dt = 0` only computes the pressures. Returns the largest
    /// density and the first slot whose density is not finite or exceeds `limit`.
    pub fn continuity(
        &mut self,
        grid: &Grid<V>,
        s: &State<'_>,
        density: &mut [f32],
        dt: f32,
        gravity: V,
        limit: f32,
    ) -> (f32, Option<usize>) {
        let n = density.len();
        // The lane loops read up to LANES past any slot without bounds checks: prove the padding.
        for d in 0..V::DIM {
            assert!(s.x[d].len() >= n + LANES && s.v[d].len() >= n + LANES, "unpadded arrays");
        }
        assert!(s.mass.len() >= n + LANES && s.fluid.len() >= n, "unpadded mass array");
        self.rate.resize(n, 0.0);
        let chunk = chunk_for(n);
        if self.multiphase {
            pad_for_lanes(&mut self.tag, n);
            multiphase::fill_tags(&mut self.tag[..n], &s.fluid[..n]);
        }
        if dt > 0.0 {
            // The densities the particles had, in this step's cell order, and their volumes:
            // every slot below n is written here, in parallel; the padding stays zero.
            for v in [&mut self.rho, &mut self.volume] {
                pad_for_lanes(v, n);
            }
            let mass = &s.mass[..n];
            (self.rho[..n].par_chunks_mut(chunk), self.volume[..n].par_chunks_mut(chunk))
                .into_par_iter()
                .enumerate()
                .for_each(|(c, (rho, vol))| {
                    let at = c * chunk;
                    rho.copy_from_slice(&density[at..at + rho.len()]);
                    for ((v, &m), &r) in vol.iter_mut().zip(&mass[at..]).zip(rho.iter()) {
                        *v = m / r;
                    }
                });
            let ctx = PairCtx {
                len: n,
                x: s.x,
                v: s.v,
                mass: s.mass,
                fluid: s.fluid,
                rho: &self.rho,
                volume: &self.volume,
                pressure_term: &[],
                alpha_c: &[],
                viscosity: &[],
                tag: &self.tag,
                multiphase: self.multiphase,
                k: self.pair_constants(gravity),
                per_fluid: self.fluids.iter().map(|f| FluidTerms::of(f, self.kernel.h)).collect(),
                walls: self.walls.as_ref().map(WallView::of),
            };
            let grad = self.kernel.grad_constant();
            self.rate.par_chunks_mut(chunk).enumerate().for_each(|(c, out)| {
                dispatch(RateJob { ctx: &ctx, grid, first: c * chunk, out });
                for r in out.iter_mut() {
                    *r *= grad;
                }
            });
        }
        for v in [
            &mut self.rho,
            &mut self.volume,
            &mut self.pressure,
            &mut self.pressure_term,
            &mut self.alpha_c,
            &mut self.viscosity,
        ] {
            // The loop below writes every slot below n.
            pad_for_lanes(v, n);
        }
        let (rate, fluids) = (&self.rate, &self.fluids);
        (
            density.par_chunks_mut(chunk),
            self.rho[..n].par_chunks_mut(chunk),
            self.volume[..n].par_chunks_mut(chunk),
            self.pressure[..n].par_chunks_mut(chunk),
            self.pressure_term[..n].par_chunks_mut(chunk),
            (self.alpha_c[..n].par_chunks_mut(chunk), self.viscosity[..n].par_chunks_mut(chunk)),
        )
            .into_par_iter()
            .enumerate()
            .map(|(c, (density, rho, vol, p, pt, (ac, mu)))| {
                let (mut max, mut bad) = (0.0f32, None);
                for o in 0..rho.len() {
                    let i = c * chunk + o;
                    if dt > 0.0 {
                        density[o] += dt * rate[i];
                    }
                    let f = &fluids[s.fluid[i] as usize];
                    rho[o] = density[o];
                    p[o] = f.pressure(rho[o]);
                    vol[o] = s.mass[i] / rho[o];
                    pt[o] = p[o] / (rho[o] * rho[o]);
                    ac[o] = f.artificial_viscosity * f.sound_speed2.sqrt();
                    mu[o] = f.viscosity;
                    max = max.max(rho[o]);
                    if bad.is_none() && !(rho[o] <= limit && rho[o] > 0.0) {
                        bad = Some(i);
                    }
                }
                (max, bad)
            })
            .reduce(|| (0.0, None), |a, b| (a.0.max(b.0), a.1.or(b.1)))
    }

    /// The density at which fluid `f` has pressure `p`.
    pub fn density_at_pressure(&self, f: u16, p: f32) -> f32 {
        self.fluids[f as usize].density_of(p)
    }

    /// The density of a fluid `f` particle at `depth` below a free surface, at rest under
    /// gravity `g`: the starting density, so a column starts in equilibrium.
    pub fn hydrostatic_density(&self, f: u16, g: f32, depth: f32) -> f32 {
        let fluid = &self.fluids[f as usize];
        fluid.density_of(fluid.rest_density * g * depth.max(0.0))
    }

    /// Each wall particle's pressure, extrapolated from its fluid neighbours (Adami et al. 2012,
    /// eq. 27, walls at rest): p_b = [Σ_f p_f W_bf + g · Σ_f ρ_f (x_b − x_f) W_bf] / Σ_f W_bf,
    /// and from it the wall's density (first fluid's equation of state) and p_b/ρ_b².
    fn wall_pressure(&mut self, grid: &Grid<V>, s: &State<'_>, n: usize, gravity: V) {
        let first = self.fluids[0];
        let ctx = PairCtx {
            len: n,
            x: s.x,
            v: s.v,
            mass: s.mass,
            fluid: s.fluid,
            rho: &self.rho,
            volume: &self.volume,
            pressure_term: &self.pressure,
            alpha_c: &[],
            viscosity: &[],
            tag: &[],
            multiphase: false,
            k: self.pair_constants(gravity),
            per_fluid: Vec::new(),
            walls: None,
        };
        let Some(w) = self.walls.as_mut() else { return };
        let wx: [&[f32]; 3] = [&w.x[0], &w.x[1], &w.x[2]];
        let nw = w.pressure.len();
        let chunk = chunk_for(nw);
        w.pressure.par_chunks_mut(chunk).enumerate().for_each(|(c, out)| {
            dispatch(WallPressureJob { ctx: &ctx, grid, wx, first: c * chunk, out });
        });
        for b in 0..nw {
            let p = w.pressure[b].max(0.0);
            w.pressure[b] = p;
            let rho = first.density_of(p);
            w.density[b] = rho;
            w.pressure_term[b] = p / (rho * rho);
        }
    }

    /// Accelerations of the `n` particles, gravity included, into `acc`, from the densities of
    /// the last [`Self::continuity`]. Returns the largest squared acceleration.
    pub fn accelerations(
        &mut self,
        grid: &Grid<V>,
        s: &State<'_>,
        gravity: V,
        acc: [Disjoint<'_, f32>; 3],
        n: usize,
    ) -> f32 {
        for d in 0..V::DIM {
            assert!(acc[d].len() >= n, "short acceleration array");
        }
        assert!(self.rho.len() >= n + LANES, "continuity first");
        self.wall_pressure(grid, s, n, gravity);
        let ctx = PairCtx {
            len: n,
            x: s.x,
            v: s.v,
            mass: s.mass,
            fluid: s.fluid,
            rho: &self.rho,
            volume: &self.volume,
            // The multiphase force reads p itself (see `multiphase::pair_pressure`).
            pressure_term: if self.multiphase { &self.pressure } else { &self.pressure_term },
            alpha_c: &self.alpha_c,
            viscosity: &self.viscosity,
            tag: &[],
            multiphase: self.multiphase,
            k: self.pair_constants(gravity),
            per_fluid: self.fluids.iter().map(|f| FluidTerms::of(f, self.kernel.h)).collect(),
            walls: self.walls.as_ref().map(WallView::of),
        };
        let grad = self.kernel.grad_constant();
        let g = gravity.to_xyz();
        let chunk = chunk_for(n);
        let near = Neighbours {
            grid,
            x: s.x,
            fluid: s.fluid,
            mass: s.mass,
            rho: &self.rho,
            volume: &self.volume,
            period: self.period,
            kernel: self.kernel,
            n,
        };
        let surface = self.surface_tension.as_mut().map(|t| t.accelerations(&near));
        let interface = self.interface_tension.as_mut().map(|t| t.accelerations(&near));
        if self.period.is_some() {
            // Every slot is written below.
            for d in 0..V::DIM {
                self.concentration_gradient[d].resize(n, 0.0);
            }
            let [g0, g1, g2] = &mut self.concentration_gradient;
            let outs = [Disjoint::new(g0), Disjoint::new(g1), Disjoint::new(g2)];
            (0..n.div_ceil(chunk)).into_par_iter().for_each(|c| {
                let range = c * chunk..((c + 1) * chunk).min(n);
                // SAFETY: every task takes its own chunk of indices, so the ranges are disjoint.
                let mut out: [&mut [f32]; 3] =
                    std::array::from_fn(|d| if d < V::DIM { unsafe { outs[d].range(range.clone()) } } else { &mut [] });
                dispatch(GradCJob { ctx: &ctx, grid, first: range.start, out: &mut out });
                for d in 0..V::DIM {
                    for v in out[d].iter_mut() {
                        *v *= grad;
                    }
                }
            });
        }
        fill_chunks(acc, n, V::DIM, chunk, |range, out| {
            dispatch(ForceJob { ctx: &ctx, grid, first: range.start, out });
            for d in 0..V::DIM {
                for a in out[d].iter_mut() {
                    *a = *a * grad + g[d];
                }
            }
            for tension in [surface, interface].into_iter().flatten() {
                for d in 0..V::DIM {
                    for (a, t) in out[d].iter_mut().zip(&tension[d][range.clone()]) {
                        *a += t;
                    }
                }
            }
        })
    }
}

/// Constants of the pair terms.
#[derive(Clone, Copy)]
struct PairConstants {
    h2: f32,
    inv_h: f32,
    /// The smoothing length ħ = h/2 of the artificial viscosity and δ-SPH.
    hbar: f32,
    /// 0.01 ħ²: keeps 1/(r² + ε) finite for close pairs.
    eps: f32,
    gravity: [f32; 3],
    /// Sides of a periodic box (pair vectors are taken to the nearest image), or `None`.
    period: Option<[f32; 3]>,
}

/// x_i − x_j at its nearest periodic image: a difference beyond half a side wraps by a side.
#[inline(always)]
pub(super) fn nearest_image<L: Lanes>(s: L, d: L::F, side: f32) -> L::F {
    let (l, half) = (s.splat(side), s.splat(0.5 * side));
    let minus_half = s.splat(-0.5 * side);
    s.add(s.sub(d, s.keep(l, s.lt(half, d))), s.keep(l, s.lt(d, minus_half)))
}

/// Per-fluid factors of the pair terms for particle i.
#[derive(Clone, Copy)]
struct FluidTerms {
    /// 2 δ ħ c0, the δ-SPH coefficient.
    two_delta: f32,
    /// ρ0/c0², which turns g·x into the hydrostatic density difference.
    hydrostatic: f32,
    /// Mass a wall particle lends this fluid: ρ0 × wall volume is applied by the caller.
    rest_density: f32,
    alpha_c: f32,
}

impl FluidTerms {
    fn of(f: &WcsphFluid, h: f32) -> Self {
        let c0 = f.sound_speed2.sqrt();
        Self {
            two_delta: 2.0 * DELTA * 0.5 * h * c0,
            hydrostatic: f.rest_density / f.sound_speed2,
            rest_density: f.rest_density,
            alpha_c: f.artificial_viscosity * c0,
        }
    }
}

/// The active wall particles as the pair loops read them.
struct WallView<'a, V: Vector> {
    x: [&'a [f32]; 3],
    density: &'a [f32],
    pressure_term: &'a [f32],
    volume: f32,
    grid: &'a Grid<V>,
}

impl<'a, V: Vector> WallView<'a, V> {
    fn of(w: &'a WallParticles<V>) -> Self {
        Self {
            x: [&w.x[0], &w.x[1], &w.x[2]],
            density: &w.density,
            pressure_term: &w.pressure_term,
            volume: w.volume,
            grid: &w.grid,
        }
    }
}

/// What a pass reads, all in cell order and padded by `LANES` (arrays a pass does not use are
/// empty).
struct PairCtx<'a, V: Vector> {
    len: usize,
    x: [&'a [f32]; 3],
    v: [&'a [f32]; 3],
    mass: &'a [f32],
    fluid: &'a [u16],
    rho: &'a [f32],
    volume: &'a [f32],
    /// p/ρ² in the force pass (p in the multiphase form); p itself in the wall-pressure pass.
    pressure_term: &'a [f32],
    alpha_c: &'a [f32],
    viscosity: &'a [f32],
    /// Fluid index of each particle as f32 (the multiphase density pass only).
    tag: &'a [f32],
    /// The multiphase form of the rate and force passes.
    multiphase: bool,
    k: PairConstants,
    per_fluid: Vec<FluidTerms>,
    walls: Option<WallView<'a, V>>,
}

struct RateJob<'a, V: Vector> {
    ctx: &'a PairCtx<'a, V>,
    grid: &'a Grid<V>,
    first: usize,
    out: &'a mut [f32],
}

impl<V: Vector> Kernel for RateJob<'_, V> {
    type Output = ();
    #[inline(always)]
    fn run<L: Lanes>(self, s: L) {
        for o in 0..self.out.len() {
            self.out[o] = if self.ctx.multiphase {
                rate_of::<V, L, true>(s, self.ctx, self.grid, self.first + o)
            } else {
                rate_of::<V, L, false>(s, self.ctx, self.grid, self.first + o)
            };
        }
    }
}

struct GradCJob<'a, 'b, V: Vector> {
    ctx: &'a PairCtx<'a, V>,
    grid: &'a Grid<V>,
    first: usize,
    out: &'a mut [&'b mut [f32]; 3],
}

impl<V: Vector> Kernel for GradCJob<'_, '_, V> {
    type Output = ();
    #[inline(always)]
    fn run<L: Lanes>(self, s: L) {
        for o in 0..self.out[0].len() {
            let g = grad_c_of::<V, L>(s, self.ctx, self.grid, self.first + o);
            for d in 0..V::DIM {
                self.out[d][o] = g[d];
            }
        }
    }
}

/// Σ_j V_j t³ x_ij: ∇C_i divided by the kernel's gradient constant.
#[inline(always)]
fn grad_c_of<V: Vector, L: Lanes>(s: L, ctx: &PairCtx<'_, V>, grid: &Grid<V>, i: usize) -> [f32; 3] {
    let k = ctx.k;
    let (zero, one, h2, inv_h) = (s.splat(0.0), s.splat(1.0), s.splat(k.h2), s.splat(k.inv_h));
    let mut xi = [zero; 3];
    for d in 0..V::DIM {
        xi[d] = s.splat(ctx.x[d][i]);
    }
    let mut acc = [zero; 3];
    for &(start, end) in grid.candidate_ranges(i).as_slice() {
        assert!(end as usize <= ctx.len);
        let mut c = start as usize;
        while c < end as usize {
            let mut dx = [zero; 3];
            let mut r2 = zero;
            for d in 0..V::DIM {
                // SAFETY: c < end <= len, and every array holds len + LANES values.
                dx[d] = s.sub(xi[d], unsafe { s.load(ctx.x[d], c) });
                if let Some(p) = k.period {
                    dx[d] = nearest_image(s, dx[d], p[d]);
                }
                r2 = s.mul_add(dx[d], dx[d], r2);
            }
            let ok = s.lt_in(s.lt_in(s.first(end - c as u32), r2, h2), zero, r2);
            if s.any(ok) {
                let t = s.sub(one, s.mul(s.sqrt(r2), inv_h));
                // SAFETY: as above.
                let vol = unsafe { s.load(ctx.volume, c) };
                let f = s.keep(s.mul(s.mul(s.mul(t, t), t), vol), ok);
                for d in 0..V::DIM {
                    acc[d] = s.mul_add(f, dx[d], acc[d]);
                }
            }
            c += LANES;
        }
    }
    let mut g = [0.0; 3];
    for d in 0..V::DIM {
        g[d] = s.sum(acc[d]);
    }
    g
}

struct ForceJob<'a, 'b, V: Vector> {
    ctx: &'a PairCtx<'a, V>,
    grid: &'a Grid<V>,
    first: usize,
    out: &'a mut [&'b mut [f32]; 3],
}

impl<V: Vector> Kernel for ForceJob<'_, '_, V> {
    type Output = ();
    #[inline(always)]
    fn run<L: Lanes>(self, s: L) {
        for o in 0..self.out[0].len() {
            let a = if self.ctx.multiphase {
                force_of::<V, L, true>(s, self.ctx, self.grid, self.first + o)
            } else {
                force_of::<V, L, false>(s, self.ctx, self.grid, self.first + o)
            };
            for d in 0..V::DIM {
                self.out[d][o] = a[d];
            }
        }
    }
}

struct WallPressureJob<'a, V: Vector> {
    ctx: &'a PairCtx<'a, V>,
    grid: &'a Grid<V>,
    wx: [&'a [f32]; 3],
    first: usize,
    out: &'a mut [f32],
}

impl<V: Vector> Kernel for WallPressureJob<'_, V> {
    type Output = ();
    #[inline(always)]
    fn run<L: Lanes>(self, s: L) {
        for o in 0..self.out.len() {
            self.out[o] = wall_pressure_of::<V, L>(s, self.ctx, self.grid, self.wx, self.first + o);
        }
    }
}

/// dρ_i/dt divided by the kernel's gradient constant (see [`WendlandC2::grad_constant`]).
#[inline(always)]
fn rate_of<V: Vector, L: Lanes, const MULTI: bool>(s: L, ctx: &PairCtx<'_, V>, grid: &Grid<V>, i: usize) -> f32 {
    // No closures in here: a closure is compiled without the caller's target features.
    let k = ctx.k;
    let (zero, one, h2, inv_h) = (s.splat(0.0), s.splat(1.0), s.splat(k.h2), s.splat(k.inv_h));
    let terms = ctx.per_fluid[ctx.fluid[i] as usize];
    let (mut xi, mut vi, mut hg) = ([zero; 3], [zero; 3], [zero; 3]);
    for d in 0..V::DIM {
        xi[d] = s.splat(ctx.x[d][i]);
        vi[d] = s.splat(ctx.v[d][i]);
        hg[d] = s.splat(terms.hydrostatic * k.gravity[d]);
    }
    let (rho_i, two_delta) = (s.splat(ctx.rho[i]), s.splat(terms.two_delta));
    let tag_i = s.splat(if MULTI { ctx.tag[i] } else { 0.0 });
    let mut acc = zero;
    for &(start, end) in grid.candidate_ranges(i).as_slice() {
        // One bounds check per range; the loads below stay inside the padded arrays.
        assert!(end as usize <= ctx.len);
        let mut c = start as usize;
        while c < end as usize {
            let mut dx = [zero; 3];
            let mut r2 = zero;
            for d in 0..V::DIM {
                // SAFETY: c < end <= len, and every array holds len + LANES values.
                dx[d] = s.sub(xi[d], unsafe { s.load(ctx.x[d], c) });
                if let Some(p) = k.period {
                    dx[d] = nearest_image(s, dx[d], p[d]);
                }
                r2 = s.mul_add(dx[d], dx[d], r2);
            }
            let ok = s.lt_in(s.lt_in(s.first(end - c as u32), r2, h2), zero, r2);
            if s.any(ok) {
                let t = s.sub(one, s.mul(s.sqrt(r2), inv_h));
                let t3 = s.mul(s.mul(t, t), t);
                let (mut vd, mut gd) = (zero, zero);
                for d in 0..V::DIM {
                    // SAFETY: as above.
                    let vj = unsafe { s.load(ctx.v[d], c) };
                    vd = s.mul_add(s.sub(vi[d], vj), dx[d], vd);
                    gd = s.mul_add(hg[d], dx[d], gd);
                }
                // SAFETY: as above.
                let (m, vol, rho) = unsafe { (s.load(ctx.mass, c), s.load(ctx.volume, c), s.load(ctx.rho, c)) };
                // ρ_j − ρ_i − Δρ^H_ij with Δρ^H_ij = (ρ0/c0²) g·x_ji = −(ρ0/c0²) g·x_ij.
                let drho = s.add(s.sub(rho, rho_i), gd);
                let term = if MULTI {
                    // SAFETY: as above.
                    let tag = unsafe { s.load(ctx.tag, c) };
                    multiphase::rate_term(s, rho_i, vol, vd, two_delta, drho, tag_i, tag)
                } else {
                    s.sub(s.mul(m, vd), s.mul(s.mul(two_delta, vol), drho))
                };
                acc = s.add(acc, s.keep(s.mul(t3, term), ok));
            }
            c += LANES;
        }
    }
    let mut sum = s.sum(acc);
    if let Some(w) = &ctx.walls {
        // Walls at rest: v_ib = v_i; mass ρ0 V_b.
        let mut wall = zero;
        let cell = w.grid.cell_at(V::from_xyz([ctx.x[0][i], ctx.x[1][i], if V::DIM == 3 { ctx.x[2][i] } else { 0.0 }]));
        for &(start, end) in w.grid.ranges_in(cell).as_slice() {
            assert!(end as usize + LANES <= w.x[0].len());
            let mut c = start as usize;
            while c < end as usize {
                let (mut r2, mut vd) = (zero, zero);
                for d in 0..V::DIM {
                    // SAFETY: c < end and the wall arrays hold end + LANES values (asserted).
                    let t = s.sub(xi[d], unsafe { s.load(w.x[d], c) });
                    r2 = s.mul_add(t, t, r2);
                    vd = s.mul_add(vi[d], t, vd);
                }
                let ok = s.lt_in(s.lt_in(s.first(end - c as u32), r2, h2), zero, r2);
                if s.any(ok) {
                    let t = s.sub(one, s.mul(s.sqrt(r2), inv_h));
                    wall = s.add(wall, s.keep(s.mul(s.mul(s.mul(t, t), t), vd), ok));
                }
                c += LANES;
            }
        }
        // The multiphase form takes ρ_i V_b for the wall's mass (volume-based continuity).
        let density = if MULTI { ctx.rho[i] } else { terms.rest_density };
        sum += density * w.volume * s.sum(wall);
    }
    sum
}

/// The pair part of particle i's acceleration, divided by the kernel's gradient constant.
#[inline(always)]
fn force_of<V: Vector, L: Lanes, const MULTI: bool>(s: L, ctx: &PairCtx<'_, V>, grid: &Grid<V>, i: usize) -> [f32; 3] {
    // No closures in here (see rate_of).
    let k = ctx.k;
    let (zero, one, h2, inv_h, eps) = (s.splat(0.0), s.splat(1.0), s.splat(k.h2), s.splat(k.inv_h), s.splat(k.eps));
    let terms = ctx.per_fluid[ctx.fluid[i] as usize];
    let (mut xi, mut vi) = ([zero; 3], [zero; 3]);
    for d in 0..V::DIM {
        xi[d] = s.splat(ctx.x[d][i]);
        vi[d] = s.splat(ctx.v[d][i]);
    }
    let rho_i = ctx.rho[i];
    let (rho_iv, pt_i, ac_i, mu_i) =
        (s.splat(rho_i), s.splat(ctx.pressure_term[i]), s.splat(ctx.alpha_c[i]), s.splat(ctx.viscosity[i]));
    let minus_hbar = s.splat(-k.hbar);
    let inv_rho_i = s.splat(1.0 / rho_i);
    // Σ t³ m_j coef_j x_ij (pressure and artificial viscosity) and Σ t³ V_j μ_ij r²/(r²+ε) v_ij.
    let (mut ap, mut al) = ([zero; 3], [zero; 3]);
    for &(start, end) in grid.candidate_ranges(i).as_slice() {
        // One bounds check per range; the loads below stay inside the padded arrays.
        assert!(end as usize <= ctx.len);
        let mut c = start as usize;
        while c < end as usize {
            let mut dx = [zero; 3];
            let mut r2 = zero;
            for d in 0..V::DIM {
                // SAFETY: c < end <= len, and every array holds len + LANES values.
                dx[d] = s.sub(xi[d], unsafe { s.load(ctx.x[d], c) });
                if let Some(p) = k.period {
                    dx[d] = nearest_image(s, dx[d], p[d]);
                }
                r2 = s.mul_add(dx[d], dx[d], r2);
            }
            let ok = s.lt_in(s.lt_in(s.first(end - c as u32), r2, h2), zero, r2);
            if s.any(ok) {
                let t = s.sub(one, s.mul(s.sqrt(r2), inv_h));
                let t3 = s.keep(s.mul(s.mul(t, t), t), ok);
                let mut vij = [zero; 3];
                let mut vr = zero;
                for d in 0..V::DIM {
                    // SAFETY: as above.
                    vij[d] = s.sub(vi[d], unsafe { s.load(ctx.v[d], c) });
                    vr = s.mul_add(vij[d], dx[d], vr);
                }
                // SAFETY: as above.
                let (m, vol, rho, pt, ac, mu) = unsafe {
                    (
                        s.load(ctx.mass, c),
                        s.load(ctx.volume, c),
                        s.load(ctx.rho, c),
                        s.load(ctx.pressure_term, c),
                        s.load(ctx.alpha_c, c),
                        s.load(ctx.viscosity, c),
                    )
                };
                let inv = s.div(one, s.add(r2, eps));
                // Monaghan: Π_ij = −ᾱc ħ v_ij·x_ij/(r² + ε) / ρ̄_ij on approaching pairs, with
                // ᾱc = (α_i c_i + α_j c_j)/2 and ρ̄ = (ρ_i + ρ_j)/2.
                let pi = s.div(s.mul(s.mul(s.add(ac_i, ac), minus_hbar), s.mul(vr, inv)), s.add(rho_iv, rho));
                let pi = s.keep(pi, s.lt(vr, zero));
                let fp = if MULTI {
                    s.mul(t3, multiphase::pair_pressure(s, m, vol, pt_i, pt, inv_rho_i, pi))
                } else {
                    s.mul(t3, s.mul(m, s.add(s.add(pt_i, pt), pi)))
                };
                let fl = s.mul(t3, s.mul(s.mul(vol, s.add(mu_i, mu)), s.mul(r2, inv)));
                for d in 0..V::DIM {
                    ap[d] = s.mul_add(fp, dx[d], ap[d]);
                    al[d] = s.mul_add(fl, vij[d], al[d]);
                }
            }
            c += LANES;
        }
    }
    // Walls: pressure and artificial viscosity only (free slip), wall velocity 0.
    let mut aw = [zero; 3];
    if let Some(w) = &ctx.walls {
        let (mb, vb) = (s.splat(terms.rest_density * w.volume), s.splat(w.volume));
        let ac_i = s.splat(2.0 * terms.alpha_c);
        let cell = w.grid.cell_at(V::from_xyz([ctx.x[0][i], ctx.x[1][i], if V::DIM == 3 { ctx.x[2][i] } else { 0.0 }]));
        for &(start, end) in w.grid.ranges_in(cell).as_slice() {
            assert!(end as usize + LANES <= w.density.len());
            let mut c = start as usize;
            while c < end as usize {
                let mut dx = [zero; 3];
                let (mut r2, mut vr) = (zero, zero);
                for d in 0..V::DIM {
                    // SAFETY: c < end and the wall arrays hold end + LANES values (asserted).
                    dx[d] = s.sub(xi[d], unsafe { s.load(w.x[d], c) });
                    r2 = s.mul_add(dx[d], dx[d], r2);
                    vr = s.mul_add(vi[d], dx[d], vr);
                }
                let ok = s.lt_in(s.lt_in(s.first(end - c as u32), r2, h2), zero, r2);
                if s.any(ok) {
                    let t = s.sub(one, s.mul(s.sqrt(r2), inv_h));
                    let t3 = s.keep(s.mul(s.mul(t, t), t), ok);
                    // SAFETY: as above.
                    let (rho, pt) = unsafe { (s.load(w.density, c), s.load(w.pressure_term, c)) };
                    let pi = s.div(s.mul(s.mul(ac_i, minus_hbar), vr), s.mul(s.add(r2, eps), s.add(rho_iv, rho)));
                    let pi = s.keep(pi, s.lt(vr, zero));
                    let fp = if MULTI {
                        s.mul(t3, multiphase::wall_pressure_pair(s, mb, vb, pt_i, pt, rho, inv_rho_i, pi))
                    } else {
                        s.mul(t3, s.mul(mb, s.add(s.add(pt_i, pt), pi)))
                    };
                    for d in 0..V::DIM {
                        aw[d] = s.mul_add(fp, dx[d], aw[d]);
                    }
                }
                c += LANES;
            }
        }
    }
    // ∇W_ij = F x_ij with F = grad_constant · t³: the caller multiplies by the constant.
    let mut a = [0.0; 3];
    for d in 0..V::DIM {
        a[d] = -(s.sum(ap[d]) + s.sum(aw[d])) + s.sum(al[d]) / rho_i;
    }
    a
}

/// Σ_f (p_f + ρ_f g·x_bf) W_bf / Σ_f W_bf for wall particle b (the caller clamps at 0).
#[inline(always)]
fn wall_pressure_of<V: Vector, L: Lanes>(s: L, ctx: &PairCtx<'_, V>, grid: &Grid<V>, wx: [&[f32]; 3], b: usize) -> f32 {
    let k = ctx.k;
    let (zero, one, four, h2, inv_h) = (s.splat(0.0), s.splat(1.0), s.splat(4.0), s.splat(k.h2), s.splat(k.inv_h));
    let (mut xb, mut g) = ([zero; 3], [zero; 3]);
    let mut p = [0.0f32; 3];
    for d in 0..V::DIM {
        p[d] = wx[d][b];
        xb[d] = s.splat(p[d]);
        g[d] = s.splat(k.gravity[d]);
    }
    let (mut sw, mut sp) = (zero, zero);
    for &(start, end) in grid.ranges_in(grid.cell_at(V::from_xyz(p))).as_slice() {
        assert!(end as usize <= ctx.len);
        let mut c = start as usize;
        while c < end as usize {
            let (mut r2, mut gd) = (zero, zero);
            for d in 0..V::DIM {
                // SAFETY: c < end <= len, and every array holds len + LANES values.
                let t = s.sub(xb[d], unsafe { s.load(ctx.x[d], c) });
                r2 = s.mul_add(t, t, r2);
                gd = s.mul_add(g[d], t, gd);
            }
            let ok = s.lt_in(s.first(end - c as u32), r2, h2);
            if s.any(ok) {
                let q = s.mul(s.sqrt(r2), inv_h);
                let t = s.sub(one, q);
                let t2 = s.mul(t, t);
                // W/α = (1 − q)⁴ (1 + 4q); α cancels in the ratio.
                let w = s.keep(s.mul(s.mul(t2, t2), s.mul_add(four, q, one)), ok);
                // SAFETY: as above.
                let (pf, rho) = unsafe { (s.load(ctx.pressure_term, c), s.load(ctx.rho, c)) };
                sw = s.add(sw, w);
                sp = s.mul_add(w, s.mul_add(rho, gd, pf), sp);
            }
            c += LANES;
        }
    }
    let sw = s.sum(sw);
    if sw > 0.0 { s.sum(sp) / sw } else { 0.0 }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tait_pressure_inverts() {
        let f = WcsphFluid {
            rest_density: 1000.0,
            sound_speed2: 400.0,
            viscosity: 0.0,
            artificial_viscosity: 0.0,
            background_pressure: 0.0,
        };
        assert_eq!(f.pressure(1000.0), 0.0);
        assert_eq!(f.pressure(990.0), 0.0, "clamped below ρ0");
        let p = f.pressure(1010.0);
        // Linearised: dp/dρ = c0² at ρ0.
        assert!((p / 10.0 / 400.0 - 1.0).abs() < 0.04, "p = {p}");
        assert!((f.density_of(p) - 1010.0).abs() < 1e-3);
    }
}
