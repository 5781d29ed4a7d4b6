//! Cameras: 2D fits the box to the image; 3D orbits the box centre (yaw, pitch, zoom) with an
//! orthographic or perspective projection. Both roll with rotating gravity, so gravity stays
//! pointing down on screen and the tank appears to turn.

use glam::{Quat, Vec3};

use crate::scene::{Projection, Scene};

/// A point on screen: pixel coordinates (y down), depth (larger is farther) and the scale in
/// pixels per world unit at that depth.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Projected {
    pub x: f32,
    pub y: f32,
    pub depth: f32,
    pub scale: f32,
}

#[derive(Clone, Debug)]
pub struct Camera {
    centre: Vec3,
    /// Toward the viewer; the roll axis.
    back: Vec3,
    right: Vec3,
    up: Vec3,
    perspective: bool,
    /// Orthographic: pixels per world unit. Perspective: focal length in pixels.
    scale: f32,
    /// Perspective: distance from the eye to the centre.
    distance: f32,
    /// Radius of the box's bounding sphere.
    radius: f32,
    half_w: f32,
    half_h: f32,
}

impl Camera {
    pub fn new(scene: &Scene) -> Self {
        let w = &scene.world;
        let r = &scene.render;
        let lo = Vec3::from_array(w.box_min);
        let hi = Vec3::from_array(w.box_max);
        let centre = (lo + hi) * 0.5;
        let radius = ((hi - lo) * 0.5).length();
        let (half_w, half_h) = (r.width as f32 * 0.5, r.height as f32 * 0.5);
        let back = Vec3::from_array(r.view_axis(scene.dimensions));
        let (right, up) = basis(back);
        let mut camera =
            Camera { centre, back, right, up, perspective: false, scale: 1.0, distance: 0.0, radius, half_w, half_h };
        if scene.dimensions == 2 {
            // Fit the box; a turning tank is fitted by its circumscribed circle so no corner
            // ever leaves the image. A drawn outline gets two pixels of margin to stay whole.
            let size = hi - lo;
            let margin = if r.box_outline.is_some() { 4.0 } else { 0.0 };
            let (fw, fh) = (2.0 * half_w - margin, 2.0 * half_h - margin);
            let fit = if w.gravity_rotation != 0.0 {
                fw.min(fh) / size.truncate().length()
            } else {
                (fw / size.x).min(fh / size.y)
            };
            camera.scale = fit * r.zoom;
        } else {
            match r.projection {
                Projection::Orthographic => camera.scale = half_w.min(half_h) / radius * r.zoom,
                Projection::Perspective => {
                    let half_fov = (r.fov * 0.5).to_radians();
                    camera.perspective = true;
                    camera.distance = radius / half_fov.sin();
                    camera.scale = half_w.min(half_h) / half_fov.tan() * r.zoom;
                }
            }
        }
        camera
    }

    /// The camera turned by `angle` radians about the view axis (counter-clockwise as seen by
    /// the viewer), matching gravity turned by the same angle.
    pub fn rolled(&self, angle: f32) -> Camera {
        if angle == 0.0 {
            return self.clone();
        }
        let q = Quat::from_axis_angle(self.back, angle);
        Camera { right: q * self.right, up: q * self.up, ..self.clone() }
    }

    /// Projects a world point; `None` if it is behind a perspective camera.
    #[inline]
    pub fn project(&self, p: [f32; 3]) -> Option<Projected> {
        let q = Vec3::from_array(p) - self.centre;
        let (x, y, z) = (q.dot(self.right), q.dot(self.up), q.dot(self.back));
        if self.perspective {
            let depth = self.distance - z;
            if depth < 1e-3 * self.radius {
                return None;
            }
            let s = self.scale / depth;
            Some(Projected { x: self.half_w + x * s, y: self.half_h - y * s, depth, scale: s })
        } else {
            Some(Projected {
                x: self.half_w + x * self.scale,
                y: self.half_h - y * self.scale,
                depth: -z,
                scale: self.scale,
            })
        }
    }

    /// The screen positions of points (xs[i], ys[i]) of the plane z = 0 through an orthographic
    /// camera (2D), into `sx` and `sy`: [`Self::project`]'s arithmetic, bit for bit, in a loop
    /// the compiler vectorises.
    pub fn project_plane(&self, xs: &[f32], ys: &[f32], sx: &mut Vec<f32>, sy: &mut Vec<f32>) {
        debug_assert!(!self.perspective, "2D cameras are orthographic");
        let (c, r, u) = (self.centre, self.right, self.up);
        // Vec3::dot's order: (x·x′ + y·y′) + z·z′, with z = 0 − centre.z.
        let qz = 0.0 - c.z;
        let (rz, uz) = (qz * r.z, qz * u.z);
        sx.clear();
        sy.clear();
        sx.extend(
            xs.iter().zip(ys).map(|(&x, &y)| self.half_w + ((x - c.x) * r.x + (y - c.y) * r.y + rz) * self.scale),
        );
        sy.extend(
            xs.iter().zip(ys).map(|(&x, &y)| self.half_h - ((x - c.x) * u.x + (y - c.y) * u.y + uz) * self.scale),
        );
    }

    /// Pixels per world unit at the centre of the view.
    pub fn scale_at_centre(&self) -> f32 {
        if self.perspective { self.scale / self.distance } else { self.scale }
    }

    /// The world point (in the plane z = 0) under screen point (x, y): the inverse of `project`
    /// for a 2D camera.
    #[inline]
    pub fn unproject_2d(&self, x: f32, y: f32) -> [f32; 2] {
        let (sx, sy) = ((x - self.half_w) / self.scale, (self.half_h - y) / self.scale);
        let w = self.centre + self.right * sx + self.up * sy;
        [w.x, w.y]
    }

    /// Depths of the nearest and farthest points of the box's bounding sphere: a fixed range
    /// for depth shading, so colours do not flicker as the fluid moves.
    pub fn depth_range(&self) -> (f32, f32) {
        if self.perspective {
            (self.distance - self.radius, self.distance + self.radius)
        } else {
            (-self.radius, self.radius)
        }
    }
}

/// Right and up vectors for a camera looking along −back, with world +y as up.
fn basis(back: Vec3) -> (Vec3, Vec3) {
    let right = Vec3::Y.cross(back);
    let right = if right.length_squared() < 1e-12 { Vec3::X } else { right.normalize() };
    (right, back.cross(right))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene(dim: usize, render: &str, world_extra: &str) -> Scene {
        let v = |a: &str, b: &str| if dim == 2 { format!("[{a}, {b}]") } else { format!("[{a}, {b}, {a}]") };
        let text = format!(
            "dimensions = {dim}\n[time]\ndt = 0.01\nduration = 1\n[world]\nbox_min = {}\nbox_max = {}\n{world_extra}\n\
             [[fluid]]\nh = 0.1\nrest_density = 1\nstiffness = 1\nparticle_mass = 1\n\
             [[block]]\nmin = {}\nmax = {}\ncount = 4\n[render]\nwidth = 200\nheight = 100\n{render}",
            v("-2", "-1"),
            v("2", "1"),
            v("0", "0"),
            v("0.5", "0.5")
        );
        Scene::parse(&text, "camera").unwrap()
    }

    #[test]
    fn flat_camera_fits_the_box() {
        let cam = Camera::new(&scene(2, "", ""));
        let a = cam.project([-2.0, -1.0, 0.0]).unwrap();
        let b = cam.project([2.0, 1.0, 0.0]).unwrap();
        assert!((a.x - 0.0).abs() < 1e-4 && (a.y - 100.0).abs() < 1e-4, "{a:?}");
        assert!((b.x - 200.0).abs() < 1e-4 && (b.y - 0.0).abs() < 1e-4, "{b:?}");
    }

    #[test]
    fn rolled_camera_keeps_turned_gravity_pointing_down() {
        let cam = Camera::new(&scene(2, "", "gravity_rotation = 1.0"));
        let angle = 0.7f32;
        let rolled = cam.rolled(angle);
        let g = Quat::from_rotation_z(angle) * Vec3::new(0.0, -1.0, 0.0);
        let o = rolled.project([0.0, 0.0, 0.0]).unwrap();
        let p = rolled.project(g.to_array()).unwrap();
        assert!((p.x - o.x).abs() < 1e-3 && p.y > o.y, "{o:?} {p:?}");
    }

    #[test]
    fn perspective_puts_near_points_lower_in_depth_and_larger() {
        let cam = Camera::new(&scene(3, "projection = \"perspective\"\nyaw = 0\npitch = 0", ""));
        let near = cam.project([0.0, 0.0, 1.0]).unwrap();
        let far = cam.project([0.0, 0.0, -1.0]).unwrap();
        assert!(near.depth < far.depth && near.scale > far.scale);
        let (d0, d1) = cam.depth_range();
        assert!(d0 <= near.depth && far.depth <= d1);
    }
}
