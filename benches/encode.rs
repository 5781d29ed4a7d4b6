//! Rendering and encoding one dam-break frame (512², t = 2 s): the render into a recycled
//! buffer, PNG as written, and the GIF writer (palette
//! lookup, changed rectangle, LZW) for a frame following another.

use criterion::{Criterion, criterion_group, criterion_main};
use glam::Vec2;
use liquidlight::output::gif::GifWriter;
use liquidlight::output::png;
use liquidlight::render::Renderer;
use liquidlight::scene::Scene;
use liquidlight::sim::World;

fn encode(c: &mut Criterion) {
    let scene = Scene::load_path_or_builtin("dam_break_2d").expect("builtin");
    let mut world = World::<Vec2>::new(&scene);
    let mut renderer = Renderer::new(&scene);
    for _ in 0..500 {
        world.step().expect("stable");
    }
    let t = world.time();
    let a = renderer.render(&world.view(), t, None);
    for _ in 0..8 {
        world.step().expect("stable");
    }
    let t = world.time();
    let b = renderer.render(&world.view(), t, None);
    let mut buffer = Some(b.rgb.clone());
    c.bench_function("encode/render_512", |bench| {
        bench.iter(|| buffer = Some(renderer.render(&world.view(), t, buffer.take()).rgb))
    });
    let dir = std::env::temp_dir().join(format!("liquidlight-encode-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    c.bench_function("encode/png_512", |bench| bench.iter(|| png::write(&dir.join("f.png"), &b).unwrap()));
    let mut gif = GifWriter::create(&dir.join("a.gif"), 512, 512, 30.0, renderer.frame_colours()).unwrap();
    gif.add_frame(&a).unwrap();
    let mut flip = false;
    c.bench_function("encode/gif_frame_512", |bench| {
        bench.iter(|| {
            flip = !flip;
            gif.add_frame(if flip { &b } else { &a }).unwrap()
        })
    });
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(benches, encode);
criterion_main!(benches);
