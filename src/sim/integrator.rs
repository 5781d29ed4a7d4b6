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
use super::muller2003::chunk_for;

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
    (0..n.div_ceil(chunk))
        .into_par_iter()
        .map(|c| {
            let range = c * chunk..((c + 1) * chunk).min(n);
            // SAFETY: every task takes its own chunk of indices, so the ranges are disjoint.
            let xs: [&mut [f32]; 3] =
                std::array::from_fn(|d| if d < V::DIM { unsafe { x[d].range(range.clone()) } } else { &mut [] });
            let vs: [&mut [f32]; 3] =
                std::array::from_fn(|d| if d < V::DIM { unsafe { v[d].range(range.clone()) } } else { &mut [] });
            let mut bad = None;
            let mut lo = V::splat_xyz(f32::INFINITY);
            let mut hi = V::splat_xyz(f32::NEG_INFINITY);
            let mut max_speed2 = 0.0f32;
            for (o, i) in range.enumerate() {
                let mut p = [0.0f32; 3];
                let mut u = [0.0f32; 3];
                let mut acc = [0.0f32; 3];
                for d in 0..V::DIM {
                    p[d] = xs[d][o];
                    u[d] = vs[d][o];
                    acc[d] = a[d][i];
                }
                let (mut p, mut u) = (V::from_xyz(p), V::from_xyz(u));
                move_particle(&mut p, &mut u, V::from_xyz(acc), dt, scheme, walls);
                let (p3, u3) = (p.to_xyz(), u.to_xyz());
                for d in 0..V::DIM {
                    xs[d][o] = p3[d];
                    vs[d][o] = u3[d];
                }
                lo = lo.min_by_axis(p);
                hi = hi.max_by_axis(p);
                let speed2 = u.length_squared();
                max_speed2 = max_speed2.max(speed2);
                if bad.is_none() {
                    if !u.is_finite() {
                        bad = Some(Blowup { slot: i, quantity: "velocity", value: u.length() });
                    } else if !p.is_finite() {
                        bad = Some(Blowup { slot: i, quantity: "position", value: p.length() });
                    } else if speed2 > limit2 {
                        bad = Some(Blowup { slot: i, quantity: "speed", value: speed2.sqrt() });
                    }
                }
            }
            StepReport { blowup: bad, bounds: (lo, hi), max_speed2 }
        })
        .reduce(
            || StepReport {
                blowup: None,
                bounds: (V::splat_xyz(f32::INFINITY), V::splat_xyz(f32::NEG_INFINITY)),
                max_speed2: 0.0,
            },
            |a, b| StepReport {
                blowup: a.blowup.or(b.blowup),
                bounds: (a.bounds.0.min_by_axis(b.bounds.0), a.bounds.1.max_by_axis(b.bounds.1)),
                max_speed2: a.max_speed2.max(b.max_speed2),
            },
        )
}

/// One particle by one step, then the walls.
#[inline(always)]
pub fn move_particle<V: Vector>(p: &mut V, v: &mut V, a: V, dt: f32, scheme: Scheme, walls: &Boundaries<V>) {
    let old = *p;
    match scheme {
        Scheme::LeapFrog { kick } => {
            *v += a * kick;
            *p += *v * dt;
        }
        Scheme::Euler => {
            *p += *v * dt;
            *v += a * dt;
        }
    }
    walls.collide(old, p, v);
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
        };
        let error = |leapfrog: bool, steps: usize| {
            let omega = 1.0f32;
            let dt = std::f32::consts::FRAC_PI_2 / steps as f32;
            let (mut p, mut v) = (Vec2::ZERO, Vec2::new(omega, 0.0));
            for n in 0..steps {
                let a = p * -(omega * omega);
                let scheme = if leapfrog {
                    Scheme::LeapFrog { kick: if n == 0 { 0.5 * dt } else { dt } }
                } else {
                    Scheme::Euler
                };
                move_particle(&mut p, &mut v, a, dt, scheme, &far);
            }
            (p.x - 1.0).abs()
        };
        let (l1, l2) = (error(true, 50), error(true, 100));
        let (e1, e2) = (error(false, 50), error(false, 100));
        assert!(l1 / l2 > 3.5 && l1 / l2 < 4.5, "leap-frog order: {l1} / {l2}");
        assert!(e1 / e2 > 1.8 && e1 / e2 < 2.3, "Euler order: {e1} / {e2}");
        assert!(l1 < e1 / 20.0, "leap-frog {l1} vs Euler {e1}");
    }
}
