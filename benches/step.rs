//! One simulation step of the seed model on a lattice block at rest (the `scenes/bench` setup):
//! 10k, 100k and 1M particles in 2D (h = 2 dx), 100k in 3D (h = 2.2 dx), on the default pool.

use criterion::{Criterion, criterion_group, criterion_main};
use glam::{Vec2, Vec3};
use liquidlight::scene::Scene;
use liquidlight::sim::{Vector, World};

/// A block of about `n` particles at spacing 0.01 in the corner of a larger tank.
fn block(dim: usize, n: usize) -> Scene {
    let side = (n as f64).powf(1.0 / dim as f64).round() * 0.01;
    let v = |x: f64, y: f64, z: f64| if dim == 2 { format!("[{x}, {y}]") } else { format!("[{x}, {y}, {z}]") };
    let (h, mass) = if dim == 2 { (0.02, 0.09856) } else { (0.022, 0.000986) };
    let c2 = 100.0 * 2.0 * 9.81 * side;
    let text = format!(
        "dimensions = {dim}\n[time]\ndt = {}\nduration = 1\n[world]\ngravity = {}\nbox_min = {}\nbox_max = {}\n\
         wall_damping = 0.5\n[[fluid]]\nh = {h}\nrest_density = 1000\nstiffness = {c2}\nviscosity = 10\n\
         particle_mass = {mass}\n[[block]]\nmin = {}\nmax = {}\nspacing = 0.01\n[render]\nframes = false\n",
        0.2 * h / c2.sqrt(),
        v(0.0, -9.81, 0.0),
        v(0.0, 0.0, 0.0),
        v(2.0 * side, 1.25 * side, side),
        v(0.0, 0.0, 0.0),
        v(side, side, side),
    );
    Scene::parse(&text, "bench").expect("valid bench scene")
}

fn step<V: Vector>(c: &mut Criterion, name: &str, scene: &Scene) {
    let mut world = World::<V>::new(scene);
    for _ in 0..3 {
        world.step().expect("stable");
    }
    let mut group = c.benchmark_group("step");
    group.sample_size(if world.len() > 500_000 { 10 } else { 30 });
    group.bench_function(name, |b| b.iter(|| world.step().expect("stable")));
    group.finish();
}

fn steps(c: &mut Criterion) {
    step::<Vec2>(c, "2d_10k", &block(2, 10_000));
    step::<Vec2>(c, "2d_100k", &block(2, 100_000));
    step::<Vec2>(c, "2d_1m", &block(2, 1_000_000));
    step::<Vec3>(c, "3d_100k", &block(3, 100_000));
}

criterion_group!(benches, steps);
criterion_main!(benches);
