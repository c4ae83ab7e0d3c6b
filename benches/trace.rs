//! Ground-truth tracer throughput (Mrays/s) on paper-hall and staircase2, BVH2 against CWBVH,
//! and the diffuse precompute. `cargo bench --bench trace`.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use mirrorvis::bvh::{BvhKind, SceneBvh};
use mirrorvis::diffuse::{vertex_diffuse, ShadingMesh};
use mirrorvis::geometry::Camera;
use mirrorvis::tracer::trace_frame;
use mirrorvis::{PrepareOptions, World};

fn world(name: &str, bvh: BvhKind) -> World {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes").join(name).join("scene.toml");
    World::load(&p, &PrepareOptions { bvh, cache_dir: None }).expect("scene loads")
}

fn camera(w: &World, view: &str, width: u32, height: u32) -> Camera {
    w.scene.views[view].camera(width, height, w.scene.near)
}

fn frames(c: &mut Criterion) {
    let mut g = c.benchmark_group("trace_frame");
    g.sample_size(10);
    for (scene, view, kinds) in [
        ("paper-hall", "hall-wall", &[BvhKind::Bvh2, BvhKind::Cwbvh][..]),
        ("paper-hall", "library", &[BvhKind::Bvh2][..]),
        ("staircase2", "default", &[BvhKind::Bvh2][..]),
    ] {
        for &kind in kinds {
            let w = world(scene, kind);
            let cam = camera(&w, view, 640, 480);
            let (_, stats) = trace_frame(&w, &cam, 3);
            g.throughput(Throughput::Elements(stats.rays));
            g.bench_function(format!("{scene}/{view}/{kind:?}/640x480/depth3"), |b| {
                b.iter(|| trace_frame(&w, &cam, 3))
            });
        }
    }
    g.finish();
}

fn precompute(c: &mut Criterion) {
    let mut g = c.benchmark_group("precompute");
    g.sample_size(10);
    for scene in ["paper-hall", "staircase2"] {
        let w = world(scene, BvhKind::Bvh2);
        g.bench_function(format!("{scene}/shading_mesh"), |b| {
            b.iter(|| ShadingMesh::build(&w.scene, w.scene.shading.subdivision))
        });
        g.bench_function(format!("{scene}/bvh2_build"), |b| b.iter(|| SceneBvh::build(&w.scene, BvhKind::Bvh2)));
        g.throughput(Throughput::Elements(w.mesh.positions.len() as u64));
        g.bench_function(format!("{scene}/vertex_diffuse"), |b| b.iter(|| vertex_diffuse(&w.scene, &w.mesh, &w.bvh)));
    }
    g.finish();
}

criterion_group!(benches, frames, precompute);
criterion_main!(benches);
