//! Damped reflecting walls (thesis §2.2.6) and dam barriers. A particle that has crossed a wall
//! during the drift is moved back along its velocity to the wall, r ← r − v·t_col with
//! t_col = (r⊥ − s⊥)/v⊥, its normal velocity is reflected, and the whole velocity is multiplied by
//! the damping α.

use super::Vector;

/// The box walls plus the barriers active during this step.
#[derive(Clone, Debug)]
pub struct Boundaries<V: Vector> {
    pub min: V,
    pub max: V,
    pub damping: f32,
    /// x of each barrier still holding the fluid.
    pub barriers: Vec<f32>,
    /// No walls: a particle leaving through a face comes back through the opposite one.
    pub periodic: bool,
}

impl<V: Vector> Boundaries<V> {
    /// Applies every wall to a particle that drifted from `old` to `pos` with velocity `vel`.
    #[inline]
    pub fn collide(&self, old: V, pos: &mut V, vel: &mut V) {
        if self.periodic {
            for a in 0..V::DIM {
                let (lo, hi) = (self.min.axis(a), self.max.axis(a));
                let x = pos.axis(a);
                if x < lo || x >= hi {
                    let side = hi - lo;
                    let mut w = lo + (x - lo).rem_euclid(side);
                    // rem_euclid can round up to the side itself.
                    if w >= hi {
                        w = lo;
                    }
                    pos.set_axis(a, w);
                }
            }
            return;
        }
        for &b in &self.barriers {
            // The side is the one the particle started the step on; a particle exactly on a
            // barrier counts as left of it, which is why right-side hits stop just past it.
            let (ox, x) = (old.axis(0), pos.axis(0));
            if ox <= b && x > b {
                reflect(pos, vel, 0, b, self.damping);
                pos.set_axis(0, pos.axis(0).min(b));
            } else if ox > b && x <= b {
                reflect(pos, vel, 0, b, self.damping);
                pos.set_axis(0, pos.axis(0).max(b.next_up()));
            }
        }
        for a in 0..V::DIM {
            let (lo, hi) = (self.min.axis(a), self.max.axis(a));
            let x = pos.axis(a);
            if x < lo {
                reflect(pos, vel, a, lo, self.damping);
            } else if x > hi {
                reflect(pos, vel, a, hi, self.damping);
            }
        }
        // Moving back along v after one wall can carry the particle past another (a corner, or
        // the floor under a barrier): clamp to the box and keep each barrier's side.
        *pos = pos.max_by_axis(self.min).min_by_axis(self.max);
        for &b in &self.barriers {
            let x = pos.axis(0);
            pos.set_axis(0, if old.axis(0) <= b { x.min(b) } else { x.max(b.next_up()) });
        }
    }
}

#[inline]
fn reflect<V: Vector>(pos: &mut V, vel: &mut V, axis: usize, wall: f32, damping: f32) {
    let va = vel.axis(axis);
    let t_col = (pos.axis(axis) - wall) / va;
    if t_col.is_finite() && t_col > 0.0 {
        *pos -= *vel * t_col;
    }
    // Lands on the wall exactly even where t_col was degenerate (v⊥ = 0) or rounded.
    pos.set_axis(axis, wall);
    vel.set_axis(axis, -va);
    *vel *= damping;
}

#[cfg(test)]
mod tests {
    use glam::{Vec2, Vec3};

    use super::*;

    fn walls2() -> Boundaries<Vec2> {
        Boundaries {
            min: Vec2::new(-1.0, -1.0),
            max: Vec2::new(1.0, 1.0),
            damping: 0.5,
            barriers: vec![],
            periodic: false,
        }
    }

    #[test]
    fn wall_law_on_one_particle() {
        // From x = 0.9 with v = (2, 1) for dt = 0.1 the particle reaches (1.1, 0.1): 0.05 s past
        // the wall at x = 1. It goes back along v to (1.0, 0.05), v⊥ flips, then v *= α.
        let b = walls2();
        let old = Vec2::new(0.9, 0.0);
        let mut vel = Vec2::new(2.0, 1.0);
        let mut pos = old + vel * 0.1;
        b.collide(old, &mut pos, &mut vel);
        assert!((pos - Vec2::new(1.0, 0.05)).length() < 1e-6, "{pos}");
        assert!((vel - Vec2::new(-1.0, 0.5)).length() < 1e-6, "{vel}");
    }

    #[test]
    fn corner_hit_stays_inside_in_3d() {
        let b = Boundaries {
            min: Vec3::splat(-1.0),
            max: Vec3::splat(1.0),
            damping: 1.0,
            barriers: vec![],
            periodic: false,
        };
        let old = Vec3::splat(0.95);
        let mut vel = Vec3::new(1.0, 2.0, 3.0);
        let mut pos = old + vel * 0.1;
        b.collide(old, &mut pos, &mut vel);
        assert!(pos.cmple(Vec3::splat(1.0)).all() && pos.cmpge(Vec3::splat(-1.0)).all(), "{pos}");
        assert!(vel.cmplt(Vec3::ZERO).all(), "every crossed component reflected: {vel}");
        assert!((vel.length() - Vec3::new(1.0, 2.0, 3.0).length()).abs() < 1e-5, "α = 1 keeps the speed");
    }

    #[test]
    fn barrier_and_floor_hit_in_one_step_keep_the_side() {
        // Regression: the floor's move-back along the already reflected velocity used to carry
        // a particle through the barrier it had just bounced off (seen in the dam break dumps).
        let mut b = walls2();
        b.barriers = vec![0.0];
        // Reaches (0.04, -1.13); back along v to the barrier gives (0, -1.01), still under the
        // floor, whose move-back along the reflected v = (-0.5, -1.5) used to end at x > 0.
        let old = Vec2::new(-0.01, -0.98);
        let mut vel = Vec2::new(1.0, -3.0);
        let mut pos = old + vel * 0.05;
        b.collide(old, &mut pos, &mut vel);
        assert!(pos.x <= 0.0 && pos.y >= -1.0, "{pos}");
    }

    #[test]
    fn barrier_holds_both_sides() {
        let mut b = walls2();
        b.barriers = vec![0.0];
        b.damping = 1.0;
        let mut vel = Vec2::new(1.0, 0.0);
        let old = Vec2::new(-0.05, 0.0);
        let mut pos = old + vel * 0.1;
        b.collide(old, &mut pos, &mut vel);
        assert!(pos.x <= 0.0 && vel.x < 0.0);
        let mut vel = Vec2::new(-1.0, 0.0);
        let old = Vec2::new(0.05, 0.0);
        let mut pos = old + vel * 0.1;
        b.collide(old, &mut pos, &mut vel);
        assert!(pos.x > 0.0 && vel.x > 0.0);
        // Next step from there, moving right again, the particle is free.
        let old = pos;
        let mut pos = old + vel * 0.1;
        b.collide(old, &mut pos, &mut vel);
        assert!(pos.x > old.x);
    }
}
