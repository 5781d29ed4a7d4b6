//! Leap-frog time integration (thesis §2.2.4): v^{t+½} = v^{t−½} + Δt a^t, then
//! r^{t+1} = r^t + Δt v^{t+½}. The first kick is a half step from v^0 (the Euler start), and the
//! velocity at t is reported as the mean of the two half-step velocities, v^{t−½} + ½Δt a^t.

use rayon::prelude::*;

use super::Vector;
use super::boundary::Boundaries;
use super::muller2003::CHUNK;

/// What went non-finite first during a step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Blowup {
    /// Index in the current (cell-sorted) order.
    pub slot: usize,
    pub quantity: &'static str,
    pub value: f32,
}

/// Kicks and drifts every particle, then applies the walls. `first` marks the half-step start.
/// Returns the lowest-index particle whose state became non-finite, if any.
pub fn leapfrog<V: Vector>(
    pos: &mut [V],
    vel: &mut [V],
    acc: &[V],
    dt: f32,
    first: bool,
    walls: &Boundaries<V>,
) -> Option<Blowup> {
    let kick = if first { 0.5 * dt } else { dt };
    pos.par_chunks_mut(CHUNK)
        .zip(vel.par_chunks_mut(CHUNK))
        .enumerate()
        .map(|(c, (pc, vc))| {
            let mut bad = None;
            for (o, (x, v)) in pc.iter_mut().zip(vc.iter_mut()).enumerate() {
                let i = c * CHUNK + o;
                *v += acc[i] * kick;
                let old = *x;
                *x += *v * dt;
                walls.collide(old, x, v);
                if bad.is_none() {
                    if !v.is_finite() {
                        bad = Some(Blowup { slot: i, quantity: "velocity", value: v.length() });
                    } else if !x.is_finite() {
                        bad = Some(Blowup { slot: i, quantity: "position", value: x.length() });
                    }
                }
            }
            bad
        })
        .reduce(|| None, |a, b| a.or(b))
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
        let mut pos = vec![x0];
        let mut vel = vec![v0];
        for n in 1..=500 {
            leapfrog(&mut pos, &mut vel, &[g], dt, n == 1, &far);
            let t = n as f32 * dt;
            let exact = x0 + v0 * t + g * (0.5 * t * t);
            // f32 rounding accumulates over 500 steps: 1e-5 relative to the scale of x.
            assert!((pos[0] - exact).length() < 1e-5 * exact.length().max(1.0), "step {n}: {} vs {exact}", pos[0]);
            let v_t = velocity_at_t(vel[0], g, dt, true);
            // After n steps the stored velocity is v^{n−½}; half a kick more gives v^n exactly.
            assert!((v_t - (v0 + g * t)).length() < 1e-4, "step {n}: {v_t}");
        }
    }
}
