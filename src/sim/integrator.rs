//! Time integration. Leap-frog (thesis §2.2.4): v^{t+½} = v^{t−½} + Δt a^t, then
//! r^{t+1} = r^t + Δt v^{t+½}. The first kick is a half step from v^0 (the Euler start), and the
//! velocity at t is reported as the mean of the two half-step velocities, v^{t−½} + ½Δt a^t.
//! With a varying step the kick spans half of each neighbouring step, ½(Δt_{n−1} + Δt_n), which
//! is exactly Δt when the step is fixed. Forward Euler (thesis eq. 2.25) is kept to compare:
//! r^{t+1} = r^t + Δt v^t, v^{t+1} = v^t + Δt a^t.

use rayon::prelude::*;

use super::Vector;
use super::boundary::Boundaries;
use super::disjoint::Disjoint;
use super::lanes::chunk_for;

/// What went non-finite first during a step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Blowup {
    /// Index in the current (cell-sorted) order.
    pub slot: usize,
    pub quantity: &'static str,
    pub value: f32,
}

/// What a step of the integrator reports: the first particle that went non-finite or too fast,
/// if any, the bounding box of the new positions (the next neighbour grid needs it) and the
/// largest squared speed.
#[derive(Clone, Copy, Debug)]
pub struct StepReport<V> {
    pub blowup: Option<Blowup>,
    pub bounds: (V, V),
    pub max_speed2: f32,
}

/// How one step moves a particle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Scheme {
    /// Kick the velocity by `kick`·a, then drift.
    LeapFrog {
        kick: f32,
    },
    Euler,
}

/// Particles the integrator moves at once: its loops run over fixed-size arrays, so the
/// compiler vectorises the drift and the checks.
const BLOCK: usize = 64;

/// Moves the `n` (≥ 1) particles whose components are in `x`, `v` and `a` by `dt`, then applies
/// the walls. A particle faster than `speed_limit` counts as a blow-up.
#[allow(clippy::too_many_arguments)]
pub fn advance<V: Vector>(
    x: [Disjoint<'_, f32>; 3],
    v: [Disjoint<'_, f32>; 3],
    a: [&[f32]; 3],
    n: usize,
    dt: f32,
    scheme: Scheme,
    speed_limit: f32,
    walls: &Boundaries<V>,
) -> StepReport<V> {
    let limit2 = speed_limit * speed_limit;
    let chunk = chunk_for(n);
    let empty = || StepReport {
        blowup: None,
        bounds: (V::splat_xyz(f32::INFINITY), V::splat_xyz(f32::NEG_INFINITY)),
        max_speed2: 0.0,
    };
    (0..n.div_ceil(chunk))
        .into_par_iter()
        .map(|c| {
            let range = c * chunk..((c + 1) * chunk).min(n);
            // SAFETY: every task takes its own chunk of indices, so the ranges are disjoint.
            let mut xs: [&mut [f32]; 3] =
                std::array::from_fn(|d| if d < V::DIM { unsafe { x[d].range(range.clone()) } } else { &mut [] });
            let mut vs: [&mut [f32]; 3] =
                std::array::from_fn(|d| if d < V::DIM { unsafe { v[d].range(range.clone()) } } else { &mut [] });
            let mut report = empty();
            for start in (0..range.len()).step_by(BLOCK) {
                let end = (start + BLOCK).min(range.len());
                let block = Block::<V> {
                    x: xs.each_mut().map(|s| s.get_mut(start..end).unwrap_or_default()),
                    v: vs.each_mut().map(|s| s.get_mut(start..end).unwrap_or_default()),
                    a: a.map(|s| s.get(range.start + start..range.start + end).unwrap_or_default()),
                    first: range.start + start,
                    _dim: std::marker::PhantomData,
                };
                block.advance(dt, scheme, walls, limit2, &mut report);
            }
            report
        })
        .reduce(empty, |a, b| StepReport {
            blowup: a.blowup.or(b.blowup),
            bounds: (a.bounds.0.min_by_axis(b.bounds.0), a.bounds.1.max_by_axis(b.bounds.1)),
            max_speed2: a.max_speed2.max(b.max_speed2),
        })
}

/// Up to `BLOCK` consecutive particles of one task.
struct Block<'a, V> {
    x: [&'a mut [f32]; 3],
    v: [&'a mut [f32]; 3],
    a: [&'a [f32]; 3],
    /// The slot of the block's first particle.
    first: usize,
    // Ties the block to its dimension.
    _dim: std::marker::PhantomData<V>,
}

impl<V: Vector> Block<'_, V> {
    /// Moves each particle by one step of `scheme` (leap-frog: v += kick·a, then x += dt·v;
    /// Euler: x += dt·v, then v += dt·a), then applies the walls: first every particle's kick
    /// and drift, with a check that it stayed strictly inside the walls and on its side of each
    /// barrier; then `collide`, one particle at a time, for the few that did not. Adds the
    /// block's bounds, largest squared speed and first blow-up to `report`.
    #[inline(always)]
    fn advance(self, dt: f32, scheme: Scheme, walls: &Boundaries<V>, limit2: f32, report: &mut StepReport<V>) {
        let Block { x, v, a, first, .. } = self;
        let len = x[0].len();
        let mut p = [[0.0f32; BLOCK]; 3];
        let mut u = [[0.0f32; BLOCK]; 3];
        let mut inside = [true; BLOCK];
        for d in 0..V::DIM {
            let (lo, hi) = (walls.min.axis(d), walls.max.axis(d));
            let (pd, ud, ad) = (&mut p[d][..len], &mut u[d][..len], &a[d][..len]);
            let (xd, vd) = (&x[d][..len], &v[d][..len]);
            match scheme {
                Scheme::LeapFrog { kick } => {
                    for j in 0..len {
                        ud[j] = vd[j] + ad[j] * kick;
                        pd[j] = xd[j] + ud[j] * dt;
                    }
                }
                Scheme::Euler => {
                    for j in 0..len {
                        pd[j] = xd[j] + vd[j] * dt;
                        ud[j] = vd[j] + ad[j] * dt;
                    }
                }
            }
            // Strict bounds (NaN fails them): on a wall, the walls' clamp could change the sign
            // of a zero, so such a particle takes the exact path.
            let inside = &mut inside[..len];
            if walls.periodic {
                for j in 0..len {
                    inside[j] &= pd[j] >= lo && pd[j] < hi;
                }
            } else {
                for j in 0..len {
                    inside[j] &= pd[j] > lo && pd[j] < hi;
                }
            }
        }
        if !walls.periodic {
            for &b in &walls.barriers {
                let past = b.next_up();
                for j in 0..len {
                    inside[j] &= if x[0][j] <= b { p[0][j] < b } else { p[0][j] > past };
                }
            }
        }
        if let Some(dish) = &walls.dish {
            let r2 = dish.radius * dish.radius;
            let c = dish.centre.to_xyz();
            for j in 0..len {
                let mut d2 = 0.0;
                for d in 0..V::DIM {
                    if d != dish.axis {
                        let o = p[d][j] - c[d];
                        d2 += o * o;
                    }
                }
                inside[j] &= d2 < r2;
            }
        }
        for j in 0..len {
            if !inside[j] {
                let (mut pv, mut uv) = (V::from_fn(|d| p[d][j]), V::from_fn(|d| u[d][j]));
                walls.collide(V::from_fn(|d| x[d][j]), &mut pv, &mut uv);
                let (pj, uj) = (pv.to_xyz(), uv.to_xyz());
                for d in 0..V::DIM {
                    (p[d][j], u[d][j]) = (pj[d], uj[d]);
                }
            }
        }
        for d in 0..V::DIM {
            x[d].copy_from_slice(&p[d][..len]);
            v[d].copy_from_slice(&u[d][..len]);
            // The reductions below run over whole blocks: a short block is padded with its
            // first particle, which changes no bound, speed or check.
            let (p0, u0) = (p[d][0], u[d][0]);
            p[d][len..].fill(p0);
            u[d][len..].fill(u0);
        }
        // |u|² as `Vector::length_squared` sums it: x² + y² (+ z²), left to right.
        let mut speed2 = [0.0f32; BLOCK];
        for d in 0..V::DIM {
            for j in 0..BLOCK {
                speed2[j] = if d == 0 { u[d][j] * u[d][j] } else { speed2[j] + u[d][j] * u[d][j] };
            }
        }
        // Bounds and the largest speed in eight running lanes, by compare and select, which
        // vectorises (f32::min's NaN rule does not). A NaN is skipped either way, and any
        // order of an exact min or max gives the same value.
        let (mut lo, mut hi) = (report.bounds.0.to_xyz(), report.bounds.1.to_xyz());
        let mut finite = true;
        for d in 0..V::DIM {
            let (mut low, mut high, mut fin) = ([lo[d]; 8], [hi[d]; 8], [true; 8]);
            for c in p[d].chunks_exact(8) {
                for k in 0..8 {
                    low[k] = if c[k] < low[k] { c[k] } else { low[k] };
                    high[k] = if c[k] > high[k] { c[k] } else { high[k] };
                    fin[k] &= c[k].is_finite();
                }
            }
            lo[d] = low.iter().fold(lo[d], |m, &x| m.min(x));
            hi[d] = high.iter().fold(hi[d], |m, &x| m.max(x));
            finite &= fin.iter().all(|&f| f);
        }
        report.bounds = (V::from_xyz(lo), V::from_xyz(hi));
        let (mut top, mut below) = ([report.max_speed2; 8], [true; 8]);
        for c in speed2.chunks_exact(8) {
            for k in 0..8 {
                top[k] = if c[k] > top[k] { c[k] } else { top[k] };
                // False for a NaN speed too.
                below[k] &= c[k] <= limit2;
            }
        }
        report.max_speed2 = top.iter().fold(report.max_speed2, |m, &x| m.max(x));
        let fast = below.iter().all(|&b| b);
        if report.blowup.is_none() && !(fast && finite) {
            report.blowup = (0..len).find_map(|j| {
                let (pv, uv) = (V::from_fn(|d| p[d][j]), V::from_fn(|d| u[d][j]));
                let slot = first + j;
                if !uv.is_finite() {
                    Some(Blowup { slot, quantity: "velocity", value: uv.length() })
                } else if !pv.is_finite() {
                    Some(Blowup { slot, quantity: "position", value: pv.length() })
                } else if speed2[j] > limit2 {
                    Some(Blowup { slot, quantity: "speed", value: speed2[j].sqrt() })
                } else {
                    None
                }
            });
        }
    }
}

/// The velocity at the current time. Leap-frog stores v^{t−½}: half of the last step's kick
/// more gives v^t (before the first step it stores v^0). Euler stores v^t itself.
#[inline]
pub fn velocity_at_t<V: Vector>(stored: V, acc: V, last_dt: f32, started: bool, scheme_is_leapfrog: bool) -> V {
    if started && scheme_is_leapfrog { stored + acc * (0.5 * last_dt) } else { stored }
}

#[cfg(test)]
mod tests {
    use glam::Vec2;

    use super::*;

    #[test]
    fn exact_for_constant_acceleration() {
        // With the half-step start, leap-frog reproduces x0 + v0 t + ½ g t² at every step.
        let far = Boundaries {
            min: Vec2::splat(-1e6),
            max: Vec2::splat(1e6),
            damping: 1.0,
            barriers: vec![],
            periodic: false,
            dish: None,
        };
        let (x0, v0, g, dt) = (Vec2::new(0.1, 2.0), Vec2::new(0.5, 3.0), Vec2::new(0.0, -9.8), 0.004f32);
        let mut x = [vec![x0.x], vec![x0.y], vec![]];
        let mut v = [vec![v0.x], vec![v0.y], vec![]];
        let a = [vec![g.x], vec![g.y], vec![]];
        for n in 1..=500 {
            let xs = super::super::disjoint::components(&mut x, 2);
            let vs = super::super::disjoint::components(&mut v, 2);
            let kick = if n == 1 { 0.5 * dt } else { dt };
            advance(xs, vs, [&a[0], &a[1], &a[2]], 1, dt, Scheme::LeapFrog { kick }, f32::INFINITY, &far);
            let t = n as f32 * dt;
            let exact = x0 + v0 * t + g * (0.5 * t * t);
            let pos = Vec2::new(x[0][0], x[1][0]);
            // f32 rounding accumulates over 500 steps: 1e-5 relative to the scale of x.
            assert!((pos - exact).length() < 1e-5 * exact.length().max(1.0), "step {n}: {pos} vs {exact}");
            let v_t = velocity_at_t(Vec2::new(v[0][0], v[1][0]), g, dt, true, true);
            // After n steps the stored velocity is v^{n−½}; half a kick more gives v^n exactly.
            assert!((v_t - (v0 + g * t)).length() < 1e-4, "step {n}: {v_t}");
        }
    }
}

#[cfg(test)]
mod scheme_tests {
    use glam::Vec2;

    use super::*;

    #[test]
    fn euler_is_first_order_and_leapfrog_second() {
        // A particle on a spring, a = −ω²x, from the origin at speed ω, over a quarter period
        // (exact: x = 1). Euler's error halves with dt, leap-frog's falls four times and is far
        // smaller at equal dt. (Whole periods are a poor test: the errors cancel there.)
        let far = Boundaries {
            min: Vec2::splat(-1e6),
            max: Vec2::splat(1e6),
            damping: 1.0,
            barriers: vec![],
            periodic: false,
            dish: None,
        };
        let error = |leapfrog: bool, steps: usize| {
            let omega = 1.0f32;
            let dt = std::f32::consts::FRAC_PI_2 / steps as f32;
            let mut x = [vec![0.0f32], vec![0.0], vec![]];
            let mut v = [vec![omega], vec![0.0], vec![]];
            for n in 0..steps {
                let a = [vec![x[0][0] * -(omega * omega)], vec![x[1][0] * -(omega * omega)], vec![]];
                let scheme = if leapfrog {
                    Scheme::LeapFrog { kick: if n == 0 { 0.5 * dt } else { dt } }
                } else {
                    Scheme::Euler
                };
                let xs = super::super::disjoint::components(&mut x, 2);
                let vs = super::super::disjoint::components(&mut v, 2);
                advance(xs, vs, [&a[0], &a[1], &a[2]], 1, dt, scheme, f32::INFINITY, &far);
            }
            (x[0][0] - 1.0).abs()
        };
        let (l1, l2) = (error(true, 50), error(true, 100));
        let (e1, e2) = (error(false, 50), error(false, 100));
        assert!(l1 / l2 > 3.5 && l1 / l2 < 4.5, "leap-frog order: {l1} / {l2}");
        assert!(e1 / e2 > 1.8 && e1 / e2 < 2.3, "Euler order: {e1} / {e2}");
        assert!(l1 < e1 / 20.0, "leap-frog {l1} vs Euler {e1}");
    }
}
