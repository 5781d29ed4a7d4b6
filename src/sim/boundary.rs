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
    /// A round dish inside the box, turning or not.
    pub dish: Option<DishWall<V>>,
}

/// The wall of a round dish: the fluid stays within `radius` of the axis through `centre`
/// along axis `axis` (z in 2D); it turns at `omega` rad/s, so a particle it reflects keeps the
/// wall's own velocity ω × r plus its reflected relative velocity.
#[derive(Clone, Copy, Debug)]
pub struct DishWall<V: Vector> {
    pub centre: V,
    pub radius: f32,
    pub axis: usize,
    pub omega: f32,
}

impl<V: Vector> DishWall<V> {
    /// The offset from the axis (its component along the axis zeroed).
    #[inline]
    pub fn offset(&self, p: V) -> V {
        let mut r = p - self.centre;
        if self.axis < V::DIM {
            r.set_axis(self.axis, 0.0);
        }
        r
    }

    /// The plane's two axes: (x, y) in 2D, (z, x) in 3D about y, so that a positive ω turns
    /// counter-clockwise seen from the camera above.
    #[inline]
    pub fn plane(&self) -> (usize, usize) {
        if V::DIM == 2 { (0, 1) } else { (2, 0) }
    }

    /// The velocity of the dish (wall and glass) at `p`: ω × r.
    #[inline]
    pub fn velocity(&self, p: V) -> V {
        let r = self.offset(p);
        let (a, b) = self.plane();
        let mut v = V::ZERO;
        v.set_axis(a, -self.omega * r.axis(b));
        v.set_axis(b, self.omega * r.axis(a));
        v
    }

    /// Moves a particle outside the dish back onto its wall along the radius and reflects its
    /// velocity relative to the wall (normal part flipped), damped by `damping`.
    #[inline]
    fn collide(&self, pos: &mut V, vel: &mut V, damping: f32) {
        let r = self.offset(*pos);
        let d2 = r.length_squared();
        if d2 < self.radius * self.radius {
            return;
        }
        let d = d2.sqrt();
        let normal = if d > 0.0 { r * (1.0 / d) } else { V::ZERO };
        // Just inside, so that the strict check of the next step passes.
        *pos -= normal * (d - self.radius * (1.0 - 1e-6));
        let wall = self.velocity(*pos);
        let mut rel = *vel - wall;
        let vn = rel.dot(normal);
        if vn > 0.0 {
            rel -= normal * (2.0 * vn);
        }
        *vel = wall + rel * damping;
    }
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
        if let Some(dish) = &self.dish {
            dish.collide(pos, vel, self.damping);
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
            dish: None,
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
            dish: None,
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
    fn dish_reflects_relative_to_its_turning_wall() {
        let mut b = walls2();
        b.damping = 1.0;
        b.dish = Some(DishWall { centre: Vec2::ZERO, radius: 0.5, axis: 2, omega: 2.0 });
        // Moving straight out through the rim at (0.5, 0): back on the rim, the radial part
        // flipped, the wall's ω r = 1 m/s along +y kept.
        let old = Vec2::new(0.45, 0.0);
        let mut vel = Vec2::new(1.0, 1.0);
        let mut pos = Vec2::new(0.55, 0.1);
        b.collide(old, &mut pos, &mut vel);
        assert!((pos.length() - 0.5).abs() < 1e-5 && pos.length() < 0.5, "{pos}");
        let n = pos.normalize();
        let wall = Vec2::new(-n.y, n.x) * 1.0;
        assert!((vel - wall).dot(n) < 0.0, "moves inward relative to the wall: {vel}");
        assert!(((vel - wall).length() - (Vec2::new(1.0, 1.0) - wall).length()).abs() < 1e-5);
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
