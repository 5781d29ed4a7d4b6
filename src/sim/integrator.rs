//! Leap-frog time integration (thesis §2.2.4): v^{t+½} = v^{t−½} + Δt a^t, then
//! r^{t+1} = r^t + Δt v^{t+½}. The first kick is a half step from v^0 (the Euler start), and the
//! velocity at t is reported as the mean of the two half-step velocities, v^{t−½} + ½Δt a^t.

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

/// What a step of the integrator reports: the first particle that went non-finite, if any, and
/// the bounding box of the new positions (the next neighbour grid needs it).
#[derive(Clone, Copy, Debug)]
pub struct StepReport<V> {
    pub blowup: Option<Blowup>,
    pub bounds: (V, V),
}

/// Kicks and drifts the `n` (≥ 1) particles whose components are in `x`, `v` and `a`, then
/// applies the walls. `first` marks the half-step start.
pub fn leapfrog<V: Vector>(
    x: [Disjoint<'_, f32>; 3],
    v: [Disjoint<'_, f32>; 3],
    a: [&[f32]; 3],
    n: usize,
    dt: f32,
    first: bool,
    walls: &Boundaries<V>,
) -> StepReport<V> {
    let kick = if first { 0.5 * dt } else { dt };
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
                kick_drift(&mut p, &mut u, V::from_xyz(acc), kick, dt, walls);
                let (p3, u3) = (p.to_xyz(), u.to_xyz());
                for d in 0..V::DIM {
                    xs[d][o] = p3[d];
                    vs[d][o] = u3[d];
                }
                lo = lo.min_by_axis(p);
                hi = hi.max_by_axis(p);
                if bad.is_none() {
                    if !u.is_finite() {
                        bad = Some(Blowup { slot: i, quantity: "velocity", value: u.length() });
                    } else if !p.is_finite() {
                        bad = Some(Blowup { slot: i, quantity: "position", value: p.length() });
                    }
                }
            }
            StepReport { blowup: bad, bounds: (lo, hi) }
        })
        .reduce(
            || StepReport { blowup: None, bounds: (V::splat_xyz(f32::INFINITY), V::splat_xyz(f32::NEG_INFINITY)) },
            |a, b| StepReport {
                blowup: a.blowup.or(b.blowup),
                bounds: (a.bounds.0.min_by_axis(b.bounds.0), a.bounds.1.max_by_axis(b.bounds.1)),
            },
        )
}

/// One particle: v += a·kick, r += v·dt, then the walls.
#[inline(always)]
pub fn kick_drift<V: Vector>(p: &mut V, v: &mut V, a: V, kick: f32, dt: f32, walls: &Boundaries<V>) {
    *v += a * kick;
    let old = *p;
    *p += *v * dt;
    walls.collide(old, p, v);
}

/// v^t from v^{t−½} and a^t (or v^0 before the first step).
#[inline]
pub fn velocity_at_t<V: Vector>(vel_half: V, acc: V, dt: f32, started: bool) -> V {
    if started { vel_half + acc * (0.5 * dt) } else { vel_half }
}

#[cfg(test)]
mod tests {
    use glam::Vec2;

    use super::*;

    #[test]
    fn exact_for_constant_acceleration() {
        // With the half-step start, leap-frog reproduces x0 + v0 t + ½ g t² at every step.
        let far = Boundaries { min: Vec2::splat(-1e6), max: Vec2::splat(1e6), damping: 1.0, barriers: vec![] };
        let (x0, v0, g, dt) = (Vec2::new(0.1, 2.0), Vec2::new(0.5, 3.0), Vec2::new(0.0, -9.8), 0.004f32);
        let mut x = [vec![x0.x], vec![x0.y], vec![]];
        let mut v = [vec![v0.x], vec![v0.y], vec![]];
        let a = [vec![g.x], vec![g.y], vec![]];
        for n in 1..=500 {
            let xs = super::super::disjoint::components(&mut x, 2);
            let vs = super::super::disjoint::components(&mut v, 2);
            leapfrog(xs, vs, [&a[0], &a[1], &a[2]], 1, dt, n == 1, &far);
            let t = n as f32 * dt;
            let exact = x0 + v0 * t + g * (0.5 * t * t);
            let pos = Vec2::new(x[0][0], x[1][0]);
            // f32 rounding accumulates over 500 steps: 1e-5 relative to the scale of x.
            assert!((pos - exact).length() < 1e-5 * exact.length().max(1.0), "step {n}: {pos} vs {exact}");
            let v_t = velocity_at_t(Vec2::new(v[0][0], v[1][0]), g, dt, true);
            // After n steps the stored velocity is v^{n−½}; half a kick more gives v^n exactly.
            assert!((v_t - (v0 + g * t)).length() < 1e-4, "step {n}: {v_t}");
        }
    }
}
