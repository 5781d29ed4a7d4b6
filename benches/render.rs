//! Splatting: 100 000 particles (a random 2D cloud, density colouring) into a 1024² frame, and
//! the thesis dam break's 3000 particles into its 512² frame.

use criterion::{Criterion, criterion_group, criterion_main};
use glam::Vec2;
use liquidlight::render::Renderer;
use liquidlight::scene::Scene;
use liquidlight::sim::World;

fn cloud(n: usize, size: u32) -> Scene {
    let text = format!(
        "dimensions = 2\n[time]\ndt = 0.001\nduration = 1\n[world]\nbox_min = [0, 0]\nbox_max = [1, 1]\n\
         [[fluid]]\nh = 0.01\nrest_density = 1\nstiffness = 1\nparticle_mass = 1e-5\n\
         [[block]]\nmin = [0, 0]\nmax = [1, 0.6]\ncount = {n}\nplacement = \"random\"\n\
         [render]\nwidth = {size}\nheight = {size}\ncolour = \"density\"\ndensity_range = [0, 2]\nparticle_diameter = 0.004\n"
    );
    Scene::parse(&text, "bench").expect("valid scene")
}

fn splat(c: &mut Criterion, name: &str, scene: &Scene) {
    let mut world = World::<Vec2>::new(scene);
    let mut renderer = Renderer::new(scene);
    let view = world.view();
    let mut buffer = Some(renderer.render(&view, 0.0, None).rgb);
    c.bench_function(name, |b| {
        b.iter(|| {
            let image = renderer.render(&view, 0.0, buffer.take());
            buffer = Some(image.rgb);
        })
    });
}

fn renders(c: &mut Criterion) {
    splat(c, "render/100k_1024", &cloud(100_000, 1024));
    splat(c, "render/dam_break_3000_512", &Scene::load_path_or_builtin("dam_break_2d").expect("builtin"));
}

criterion_group!(benches, renders);
criterion_main!(benches);
