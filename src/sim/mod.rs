//! The SPH simulation: neighbour grid, solver, integrator and boundaries behind one facade,
//! [`World`]. It is generic over [`Vector`] (`glam::Vec2` or `Vec3`) and knows nothing of pixels,
//! files or the command line.
//!
//! Particle arrays are kept in cell order (re-sorted every step) so that neighbour loops read
//! contiguous memory; each particle carries its id, and outputs are written in id order.

pub mod boundary;
pub mod grid;
pub mod integrator;
pub mod kernels;
pub mod muller2003;
pub mod placement;
mod vector;

pub use vector::Vector;

use rayon::prelude::*;

use boundary::Boundaries;
use grid::Grid;
use integrator::{leapfrog, velocity_at_t};
use kernels::Muller2003Kernels;
use muller2003::{FluidConstants, Muller2003};

use crate::scene::Scene;

/// A simulation that went non-finite: where and what, so the user can fix the scene.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error(
    "the simulation became unstable at step {step} (t = {time:.4} s): particle {particle} has a \
     non-finite {quantity}; try a smaller [time] dt (now {dt} s) or a lower stiffness"
)]
pub struct Unstable {
    pub step: u64,
    pub time: f64,
    /// Particle id (its index in block order).
    pub particle: u32,
    pub quantity: &'static str,
    pub dt: f32,
}

/// Barrier as the simulation needs it.
#[derive(Clone, Copy, Debug)]
struct Barrier {
    x: f32,
    release_at: Option<f64>,
}

/// The simulated particles and everything needed to advance them.
#[derive(Debug)]
pub struct World<V: Vector> {
    pos: Vec<V>,
    /// v^{t−½} once stepping has begun; v^0 before.
    vel: Vec<V>,
    acc: Vec<V>,
    density: Vec<f32>,
    mass: Vec<f32>,
    fluid: Vec<u16>,
    id: Vec<u32>,
    scratch: Scratch<V>,
    grid: Grid<V>,
    solver: Muller2003,
    walls: Boundaries<V>,
    barriers: Vec<Barrier>,
    gravity: [f32; 3],
    gravity_axis: [f32; 3],
    gravity_rotation: f32,
    grid_cell_factor: f32,
    dt: f32,
    step: u64,
    /// Density and accelerations are those of the current positions.
    forces_fresh: bool,
}

#[derive(Debug, Default)]
struct Scratch<V> {
    vectors: Vec<V>,
    floats: Vec<f32>,
    shorts: Vec<u16>,
    ints: Vec<u32>,
}

/// Read access to the particles at the current time, in cell order.
#[derive(Clone, Copy, Debug)]
pub struct ParticleView<'a, V: Vector> {
    pub positions: &'a [V],
    pub densities: &'a [f32],
    pub pressures: &'a [f32],
    pub fluids: &'a [u16],
    pub ids: &'a [u32],
    vel_half: &'a [V],
    acc: &'a [V],
    dt: f32,
    started: bool,
}

impl<V: Vector> ParticleView<'_, V> {
    pub fn len(&self) -> usize {
        self.positions.len()
    }
    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }
    /// Velocity at the current time: the mean of the two half-step velocities around it.
    #[inline]
    pub fn velocity(&self, i: usize) -> V {
        velocity_at_t(self.vel_half[i], self.acc[i], self.dt, self.started)
    }
}

impl<V: Vector> World<V> {
    pub fn new(scene: &Scene) -> Self {
        assert_eq!(scene.dimensions, V::DIM, "scene dimension and vector type differ");
        let init = placement::place(scene);
        let n = init.positions.len();
        let fluids: Vec<FluidConstants> = scene
            .fluids
            .iter()
            .map(|f| FluidConstants { rest_density: f.rest_density, stiffness: f.stiffness, viscosity: f.viscosity })
            .collect();
        let h = scene.fluids[0].h;
        let w = &scene.world;
        Self {
            pos: init.positions.iter().map(|&p| V::from_xyz(p)).collect(),
            vel: init.velocities.iter().map(|&v| V::from_xyz(v)).collect(),
            acc: vec![V::ZERO; n],
            density: vec![0.0; n],
            mass: init.fluids.iter().map(|&f| scene.fluids[f as usize].particle_mass).collect(),
            fluid: init.fluids,
            id: (0..n as u32).collect(),
            scratch: Scratch::default(),
            grid: Grid::default(),
            solver: Muller2003::new(Muller2003Kernels::new(V::DIM, h), fluids),
            walls: Boundaries {
                min: V::from_xyz(w.box_min),
                max: V::from_xyz(w.box_max),
                damping: w.wall_damping,
                barriers: Vec::new(),
            },
            barriers: scene.barriers.iter().map(|b| Barrier { x: b.x, release_at: b.release_at }).collect(),
            gravity: w.gravity,
            gravity_axis: scene.render.view_axis(scene.dimensions),
            gravity_rotation: w.gravity_rotation,
            grid_cell_factor: w.grid_cell_factor,
            dt: scene.time.dt,
            step: 0,
            forces_fresh: false,
        }
    }

    pub fn len(&self) -> usize {
        self.pos.len()
    }
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }
    /// Steps taken so far.
    pub fn step_index(&self) -> u64 {
        self.step
    }
    /// Simulated time in seconds.
    pub fn time(&self) -> f64 {
        self.step as f64 * f64::from(self.dt)
    }

    /// Gravity at time `t`: the scene's vector turned about the view axis by ω·t.
    pub fn gravity_at(&self, t: f64) -> V {
        let g = glam::Vec3::from_array(self.gravity);
        if self.gravity_rotation == 0.0 {
            return V::from_xyz(self.gravity);
        }
        let turn = glam::Quat::from_axis_angle(
            glam::Vec3::from_array(self.gravity_axis),
            (f64::from(self.gravity_rotation) * t) as f32,
        );
        V::from_xyz((turn * g).to_array())
    }

    /// Brings density and accelerations up to the current positions (once per time level).
    pub fn update_forces(&mut self) {
        if self.forces_fresh {
            return;
        }
        self.sort_into_cells();
        let gravity = self.gravity_at(self.time());
        self.solver.density(&self.grid, &self.pos, &self.mass, &mut self.density);
        self.solver.accelerations(
            &self.grid,
            &self.pos,
            &self.vel,
            &self.mass,
            &self.fluid,
            &self.density,
            gravity,
            &mut self.acc,
        );
        self.forces_fresh = true;
    }

    /// Advances the simulation by one time step.
    pub fn step(&mut self) -> Result<(), Unstable> {
        self.update_forces();
        let t = self.time();
        self.walls.barriers.clear();
        self.walls.barriers.extend(self.barriers.iter().filter(|b| b.release_at.is_none_or(|r| t < r)).map(|b| b.x));
        let blowup = leapfrog(&mut self.pos, &mut self.vel, &self.acc, self.dt, self.step == 0, &self.walls);
        self.step += 1;
        self.forces_fresh = false;
        match blowup {
            None => Ok(()),
            Some(b) => Err(Unstable {
                step: self.step,
                time: self.time(),
                particle: self.id[b.slot],
                quantity: b.quantity,
                dt: self.dt,
            }),
        }
    }

    /// The particles at the current time (forces are brought up to date first).
    pub fn view(&mut self) -> ParticleView<'_, V> {
        self.update_forces();
        ParticleView {
            positions: &self.pos,
            densities: &self.density,
            pressures: self.solver.pressure(),
            fluids: &self.fluid,
            ids: &self.id,
            vel_half: &self.vel,
            acc: &self.acc,
            dt: self.dt,
            started: self.step > 0,
        }
    }

    /// Reorders every per-particle array into the grid's cell order.
    fn sort_into_cells(&mut self) {
        let order = self.grid.rebuild(&self.pos, self.solver.kernels.h, self.grid_cell_factor);
        let s = &mut self.scratch;
        permute(&mut self.pos, order, &mut s.vectors);
        permute(&mut self.vel, order, &mut s.vectors);
        permute(&mut self.mass, order, &mut s.floats);
        permute(&mut self.fluid, order, &mut s.shorts);
        permute(&mut self.id, order, &mut s.ints);
    }

    /// Approximate bytes of simulation state per particle (for `check` and memory limits).
    pub fn bytes_per_particle() -> usize {
        let v = std::mem::size_of::<V>();
        // pos, vel, acc, scratch vector; density, mass, pressure and three force-pass arrays;
        // fluid, id; grid keys, sorted keys and order; about one cell per particle.
        4 * v + 6 * 4 + 2 + 4 + 3 * 4 + 4
    }
}

/// `data[s] = data[order[s]]` for all slots, through `scratch` (no allocation once warm).
fn permute<T: Copy + Send + Sync>(data: &mut Vec<T>, order: &[u32], scratch: &mut Vec<T>) {
    scratch.clear();
    scratch.par_extend(order.par_iter().with_min_len(4096).map(|&o| data[o as usize]));
    std::mem::swap(data, scratch);
}

#[cfg(test)]
mod tests {
    use glam::{Vec2, Vec3};

    use super::*;

    fn cloud_scene(dim: usize) -> Scene {
        let v = |x: f32| if dim == 2 { format!("[{x}, {x}]") } else { format!("[{x}, {x}, {x}]") };
        let text = format!(
            "dimensions = {dim}\n[time]\ndt = 0.001\nduration = 0.01\n[world]\ngravity = {}\nbox_min = {}\nbox_max = {}\n\
             [[fluid]]\nh = 0.1\nrest_density = 100\nstiffness = 50\nviscosity = 0.5\nparticle_mass = 0.02\n\
             [[fluid]]\nname = \"oil\"\nh = 0.1\nrest_density = 60\nstiffness = 20\nviscosity = 2\nparticle_mass = 0.01\n\
             [[block]]\nfluid = \"fluid\"\nmin = {}\nmax = {}\ncount = 400\nplacement = \"random\"\nvelocity = {}\n\
             [[block]]\nfluid = \"oil\"\nmin = {}\nmax = {}\ncount = 300\nplacement = \"random\"\n",
            v(0.0),
            v(-10.0),
            v(10.0),
            v(0.0),
            v(0.5),
            v(0.3),
            v(0.2),
            v(0.6),
        );
        Scene::parse(&text, "cloud").unwrap()
    }

    /// Σ m_i a_i over all particles, and Σ |m_i a_i| for scale.
    fn total_force<V: Vector>(world: &mut World<V>) -> (V, f32) {
        world.update_forces();
        let mut sum = V::ZERO;
        let mut scale = 0.0;
        for (a, m) in world.acc.iter().zip(&world.mass) {
            sum += *a * *m;
            scale += (*a * *m).length();
        }
        (sum, scale)
    }

    #[test]
    fn pairwise_forces_conserve_momentum() {
        // No gravity, walls far away: pressure and viscosity forces are antisymmetric pairwise,
        // so the total force vanishes up to f32 rounding (1e-5 of the summed magnitudes).
        let (sum, scale) = total_force(&mut World::<Vec2>::new(&cloud_scene(2)));
        assert!(sum.length() < 1e-5 * scale, "2D: {sum} vs {scale}");
        let (sum, scale) = total_force(&mut World::<Vec3>::new(&cloud_scene(3)));
        assert!(sum.length() < 1e-5 * scale, "3D: {sum} vs {scale}");
    }

    #[test]
    fn ids_follow_particles_through_sorting() {
        let scene = cloud_scene(2);
        let init = placement::place(&scene);
        let mut world = World::<Vec2>::new(&scene);
        let view = world.view();
        for (i, &id) in view.ids.iter().enumerate() {
            let p = init.positions[id as usize];
            assert_eq!(view.positions[i], Vec2::new(p[0], p[1]));
            assert_eq!(view.fluids[i], init.fluids[id as usize]);
        }
    }

    #[test]
    fn gravity_rotates_about_the_view_axis() {
        let mut scene = cloud_scene(2);
        scene.world.gravity = [0.0, -10.0, 0.0];
        scene.world.gravity_rotation = std::f32::consts::FRAC_PI_2;
        let world = World::<Vec2>::new(&scene);
        // A quarter turn counter-clockwise after 1 s: down becomes +x.
        let g = world.gravity_at(1.0);
        assert!((g - Vec2::new(10.0, 0.0)).length() < 1e-4, "{g}");
    }
}
