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
//! Summation density was tried first: its pressure at rest is as noisy as the particle
//! arrangement (a few 10⁻⁴ in density is 10 % of the hydrostatic pressure at c0 = 20√(gH)), and
//! it is short of ρ0 at a free surface. Every sum is a gather in a fixed order, so the result is
//! bit-identical for any thread count. The loops are plain scalar code for now.

use rayon::prelude::*;

use super::Vector;
use super::disjoint::Disjoint;
use super::grid::Grid;
use super::muller2003::{LANES, chunk_for};

/// The Wendland C2 kernel with support radius h: W = α (1 − q)⁴ (1 + 4q), q = r/h ≤ 1, with
/// α = 7/(π h²) in 2D and 21/(2π h³) in 3D; ∇W = −20 α (1 − q)³ / h² · r.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WendlandC2 {
    pub h: f32,
    pub h2: f32,
    inv_h: f32,
    alpha: f32,
}

impl WendlandC2 {
    pub fn new(dim: usize, h: f32) -> Self {
        let hd = f64::from(h);
        let alpha = if dim == 2 {
            7.0 / (std::f64::consts::PI * hd * hd)
        } else {
            21.0 / (2.0 * std::f64::consts::PI * hd * hd * hd)
        };
        Self { h, h2: h * h, inv_h: 1.0 / h, alpha: alpha as f32 }
    }

    /// W at distance r.
    #[inline(always)]
    pub fn w(&self, r: f32) -> f32 {
        let q = r * self.inv_h;
        if q >= 1.0 {
            return 0.0;
        }
        let t = 1.0 - q;
        let t2 = t * t;
        self.alpha * t2 * t2 * (1.0 + 4.0 * q)
    }

    /// F with ∇W(r) = F · r (F ≤ 0).
    #[inline(always)]
    pub fn grad_factor(&self, r: f32) -> f32 {
        let q = r * self.inv_h;
        if q >= 1.0 {
            return 0.0;
        }
        let t = 1.0 - q;
        -20.0 * self.alpha * t * t * t * self.inv_h * self.inv_h
    }
}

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
        (self.b() * (r7 - 1.0)).max(0.0)
    }

    /// ρ(p), the inverse of the equation of state (in f64, then rounded).
    fn density_of(&self, p: f32) -> f32 {
        let ratio = 1.0 + f64::from(p) / f64::from(self.b());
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
    /// Extrapolated pressure and the density the equation of state gives for it.
    pressure: Vec<f32>,
    density: Vec<f32>,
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
        }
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
    fn activate(&mut self, barriers: &[bool], h: f32) {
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
        self.density = vec![0.0; n];
        self.active = Some(barriers.to_vec());
    }

    #[inline(always)]
    fn position(&self, b: usize) -> V {
        let mut p = [0.0f32; 3];
        for d in 0..V::DIM {
            p[d] = self.x[d][b];
        }
        V::from_xyz(p)
    }
}

/// The WCSPH solver and its per-particle scratch.
#[derive(Debug)]
pub struct Wcsph<V: Vector> {
    pub kernel: WendlandC2,
    fluids: Vec<WcsphFluid>,
    pressure: Vec<f32>,
    /// m/ρ of each particle, padded by `LANES` (what the surface sampler reads).
    volume: Vec<f32>,
    /// dρ/dt of each particle.
    rate: Vec<f32>,
    walls: Option<WallParticles<V>>,
}

/// δ of the density diffusion: 0.1, the value Molteni & Colagrossi and Antuono et al. use.
const DELTA: f32 = 0.1;

/// Inputs of a pass, in the particles' cell order.
pub struct State<'a> {
    pub x: [&'a [f32]; 3],
    pub v: [&'a [f32]; 3],
    pub mass: &'a [f32],
    pub fluid: &'a [u16],
}

#[inline(always)]
fn at<V: Vector>(c: &[&[f32]; 3], i: usize) -> V {
    let mut p = [0.0f32; 3];
    for d in 0..V::DIM {
        p[d] = c[d][i];
    }
    V::from_xyz(p)
}

impl<V: Vector> Wcsph<V> {
    pub fn new(h: f32, fluids: Vec<WcsphFluid>, walls: Option<WallParticles<V>>) -> Self {
        Self {
            kernel: WendlandC2::new(V::DIM, h),
            fluids,
            pressure: Vec::new(),
            volume: Vec::new(),
            rate: Vec::new(),
            walls,
        }
    }

    pub fn fluid(&self, f: u16) -> &WcsphFluid {
        &self.fluids[f as usize]
    }

    pub fn volume(&self) -> &[f32] {
        &self.volume
    }

    pub fn max_rest_density(&self) -> f32 {
        self.fluids.iter().map(|f| f.rest_density).fold(0.0, f32::max)
    }

    pub fn pressure(&self) -> &[f32] {
        &self.pressure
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

    /// Advances every density by `dt` with the continuity equation and updates the pressures:
    /// ρ_i += dt [Σ_j m_j v_ij·∇W_ij + Σ_b m_b v_i·∇W_ib + D_i], at the current positions with
    /// the velocities that moved the particles there (v at the half step). D_i is the δ-SPH
    /// density diffusion of Molteni & Colagrossi (2009), δ ħ c0 Σ_j ψ_ij·∇W_ij m_j/ρ_j with
    /// ψ_ij = 2(ρ_j − ρ_i − Δρ^H_ij) x_ji/r², where the hydrostatic difference
    /// Δρ^H_ij = (ρ0/c0²) g·x_ji is taken out (Fourtakas et al. 2019), so that a column at rest
    /// keeps its density gradient. `dt = 0` only computes the pressures. Returns the largest
    /// density and the first slot whose density is not finite or exceeds `limit`.
    #[allow(clippy::too_many_arguments)]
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
        let kernel = self.kernel;
        self.pressure.resize(n, 0.0);
        self.volume.clear();
        self.volume.resize(n + LANES, 0.0);
        self.rate.resize(n, 0.0);
        let (fluids, walls) = (&self.fluids, self.walls.as_ref());
        let chunk = chunk_for(n);
        if dt > 0.0 {
            let old: &[f32] = density;
            let hbar = 0.5 * kernel.h;
            self.rate.par_chunks_mut(chunk).enumerate().for_each(|(c, rate)| {
                for (o, out) in rate.iter_mut().enumerate() {
                    let i = c * chunk + o;
                    let (xi, vi): (V, V) = (at(&s.x, i), at(&s.v, i));
                    let fi = &fluids[s.fluid[i] as usize];
                    let rho_i = old[i];
                    let delta = DELTA * hbar * fi.sound_speed2.sqrt();
                    let hydrostatic = fi.rest_density / fi.sound_speed2;
                    let mut sum = 0.0f32;
                    grid.for_each_candidate_range(i, |range| {
                        for j in range {
                            let d = xi - at::<V>(&s.x, j);
                            let r2 = d.length_squared();
                            if !(r2 < kernel.h2 && r2 > 0.0) {
                                continue;
                            }
                            let f = kernel.grad_factor(r2.sqrt());
                            let vij = vi - at::<V>(&s.v, j);
                            // ψ_ij·∇W_ij = −2 F (ρ_j − ρ_i − Δρ^H) with ∇W_ij = F x_ij.
                            let drho = old[j] - rho_i - hydrostatic * gravity.dot(-d);
                            sum += s.mass[j] * (f * vij.dot(d) - delta * 2.0 * f * drho / old[j]);
                        }
                    });
                    if let Some(w) = walls {
                        let mb = fi.rest_density * w.volume;
                        for &(lo, hi) in w.grid.ranges_in(w.grid.cell_at(xi)).as_slice() {
                            for b in lo as usize..hi as usize {
                                let d = xi - w.position(b);
                                let r2 = d.length_squared();
                                if r2 < kernel.h2 && r2 > 0.0 {
                                    sum += mb * kernel.grad_factor(r2.sqrt()) * vi.dot(d);
                                }
                            }
                        }
                    }
                    *out = sum;
                }
            });
        }
        let rate = &self.rate;
        (density.par_chunks_mut(chunk), self.pressure.par_chunks_mut(chunk), self.volume[..n].par_chunks_mut(chunk))
            .into_par_iter()
            .enumerate()
            .map(|(c, (rho, p, vol))| {
                let (mut max, mut bad) = (0.0f32, None);
                for o in 0..rho.len() {
                    let i = c * chunk + o;
                    if dt > 0.0 {
                        rho[o] += dt * rate[i];
                    }
                    let f = &fluids[s.fluid[i] as usize];
                    p[o] = f.pressure(rho[o]);
                    vol[o] = s.mass[i] / rho[o];
                    max = max.max(rho[o]);
                    if bad.is_none() && !(rho[o] <= limit && rho[o] > 0.0) {
                        bad = Some(i);
                    }
                }
                (max, bad)
            })
            .reduce(|| (0.0, None), |a, b| (a.0.max(b.0), a.1.or(b.1)))
    }

    /// The density of a fluid `f` particle at `depth` below a free surface, at rest under
    /// gravity `g`: the starting density, so a column starts in equilibrium.
    pub fn hydrostatic_density(&self, f: u16, g: f32, depth: f32) -> f32 {
        let fluid = &self.fluids[f as usize];
        fluid.density_of(fluid.rest_density * g * depth.max(0.0))
    }

    /// Each wall particle's pressure, extrapolated from its fluid neighbours (Adami et al. 2012,
    /// eq. 27, walls at rest): p_b = [Σ_f p_f W_bf + g · Σ_f ρ_f (x_b − x_f) W_bf] / Σ_f W_bf.
    fn wall_pressure(&mut self, grid: &Grid<V>, s: &State<'_>, density: &[f32], gravity: V) {
        let kernel = self.kernel;
        let first = self.fluids[0];
        let pressure = &self.pressure;
        let Some(w) = self.walls.as_mut() else { return };
        let (wx, wgrid) = (&w.x, &w.grid);
        let _ = wgrid;
        w.pressure.par_iter_mut().zip(w.density.par_iter_mut()).enumerate().with_min_len(256).for_each(
            |(b, (pb, rb))| {
                let xb: V = at(&[&wx[0], &wx[1], &wx[2]], b);
                let (mut sw, mut sp, mut sg) = (0.0f32, 0.0f32, 0.0f32);
                for &(lo, hi) in grid.ranges_in(grid.cell_at(xb)).as_slice() {
                    for f in lo as usize..hi as usize {
                        let d = xb - at::<V>(&s.x, f);
                        let r2 = d.length_squared();
                        if r2 < kernel.h2 {
                            let wbf = kernel.w(r2.sqrt());
                            sw += wbf;
                            sp += pressure[f] * wbf;
                            sg += density[f] * gravity.dot(d) * wbf;
                        }
                    }
                }
                *pb = if sw > 0.0 { ((sp + sg) / sw).max(0.0) } else { 0.0 };
                *rb = first.density_of(*pb);
            },
        );
    }

    /// Accelerations of the `n` particles, gravity included, into `acc`. Returns the largest
    /// squared acceleration.
    pub fn accelerations(
        &mut self,
        grid: &Grid<V>,
        s: &State<'_>,
        density: &[f32],
        gravity: V,
        acc: [Disjoint<'_, f32>; 3],
        n: usize,
    ) -> f32 {
        self.wall_pressure(grid, s, density, gravity);
        let kernel = self.kernel;
        let hbar = 0.5 * kernel.h;
        let eps = 0.01 * hbar * hbar;
        let (fluids, pressure, walls) = (&self.fluids, &self.pressure, self.walls.as_ref());
        let chunk = chunk_for(n);
        (0..n.div_ceil(chunk))
            .into_par_iter()
            .map(|c| {
                let range = c * chunk..((c + 1) * chunk).min(n);
                // SAFETY: every task takes its own chunk of indices, so the ranges are disjoint.
                let out: [&mut [f32]; 3] =
                    std::array::from_fn(|d| if d < V::DIM { unsafe { acc[d].range(range.clone()) } } else { &mut [] });
                let mut max = 0.0f32;
                for (o, i) in range.enumerate() {
                    let (xi, vi): (V, V) = (at(&s.x, i), at(&s.v, i));
                    let fi = &fluids[s.fluid[i] as usize];
                    let (rho_i, p_i) = (density[i], pressure[i]);
                    let pi_term = p_i / (rho_i * rho_i);
                    let ci = fi.sound_speed2.sqrt();
                    let mut a = V::ZERO;
                    grid.for_each_candidate_range(i, |range| {
                        for j in range {
                            let d = xi - at::<V>(&s.x, j);
                            let r2 = d.length_squared();
                            if !(r2 < kernel.h2 && r2 > 0.0) {
                                continue;
                            }
                            let grad = d * kernel.grad_factor(r2.sqrt());
                            let fj = &fluids[s.fluid[j] as usize];
                            let rho_j = density[j];
                            let mut coef = pi_term + pressure[j] / (rho_j * rho_j);
                            let vij = vi - at::<V>(&s.v, j);
                            let vr = vij.dot(d);
                            let alpha = 0.5 * (fi.artificial_viscosity + fj.artificial_viscosity);
                            if vr < 0.0 && alpha > 0.0 {
                                let mu = hbar * vr / (r2 + eps);
                                let c = 0.5 * (ci + fj.sound_speed2.sqrt());
                                coef += -alpha * c * mu / (0.5 * (rho_i + rho_j));
                            }
                            a -= grad * (s.mass[j] * coef);
                            let mu_sum = fi.viscosity + fj.viscosity;
                            if mu_sum > 0.0 {
                                let lap = s.mass[j] * mu_sum / (rho_i * rho_j) * grad.dot(d) / (r2 + eps);
                                a += vij * lap;
                            }
                        }
                    });
                    if let Some(w) = walls {
                        let mb = fi.rest_density * w.volume;
                        for &(lo, hi) in w.grid.ranges_in(w.grid.cell_at(xi)).as_slice() {
                            for b in lo as usize..hi as usize {
                                let d = xi - w.position(b);
                                let r2 = d.length_squared();
                                if !(r2 < kernel.h2 && r2 > 0.0) {
                                    continue;
                                }
                                let grad = d * kernel.grad_factor(r2.sqrt());
                                let rho_b = w.density[b];
                                let mut coef = pi_term + w.pressure[b] / (rho_b * rho_b);
                                let vr = vi.dot(d);
                                if vr < 0.0 && fi.artificial_viscosity > 0.0 {
                                    let mu = hbar * vr / (r2 + eps);
                                    coef += -fi.artificial_viscosity * ci * mu / (0.5 * (rho_i + rho_b));
                                }
                                a -= grad * (mb * coef);
                            }
                        }
                    }
                    a += gravity;
                    for d in 0..V::DIM {
                        out[d][o] = a.axis(d);
                    }
                    max = max.max(a.length_squared());
                }
                max
            })
            .reduce(|| 0.0, f32::max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ∫ W dV = 1, by a fine midpoint rule over the support (2D rings, 3D shells).
    #[test]
    fn wendland_c2_is_normalised_in_2d_and_3d() {
        for dim in [2, 3] {
            let k = WendlandC2::new(dim, 0.3);
            let steps = 20_000;
            let dr = 0.3 / steps as f64;
            let total: f64 = (0..steps)
                .map(|s| {
                    let r = (s as f64 + 0.5) * dr;
                    let shell =
                        if dim == 2 { 2.0 * std::f64::consts::PI * r } else { 4.0 * std::f64::consts::PI * r * r };
                    f64::from(k.w(r as f32)) * shell * dr
                })
                .sum();
            assert!((total - 1.0).abs() < 1e-4, "{dim}D: ∫W = {total}");
        }
    }

    /// The gradient factor is dW/dr / r, checked against a central difference.
    #[test]
    fn wendland_c2_gradient_matches_the_derivative() {
        let k = WendlandC2::new(2, 0.2);
        for &r in &[0.01f32, 0.05, 0.1, 0.15, 0.19] {
            let e = 1e-4;
            let numeric = (f64::from(k.w(r + e)) - f64::from(k.w(r - e))) / (2.0 * f64::from(e));
            let analytic = f64::from(k.grad_factor(r)) * f64::from(r);
            assert!((numeric - analytic).abs() < 1e-3 * analytic.abs().max(1.0), "r = {r}: {numeric} vs {analytic}");
        }
        assert_eq!(k.w(0.2), 0.0);
        assert_eq!(k.grad_factor(0.25), 0.0);
    }

    #[test]
    fn tait_pressure_inverts() {
        let f = WcsphFluid { rest_density: 1000.0, sound_speed2: 400.0, viscosity: 0.0, artificial_viscosity: 0.0 };
        assert_eq!(f.pressure(1000.0), 0.0);
        assert_eq!(f.pressure(990.0), 0.0, "clamped below ρ0");
        let p = f.pressure(1010.0);
        // Linearised: dp/dρ = c0² at ρ0.
        assert!((p / 10.0 / 400.0 - 1.0).abs() < 0.04, "p = {p}");
        assert!((f.density_of(p) - 1010.0).abs() < 1e-3);
    }
}
