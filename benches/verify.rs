//! verify's parts on paper-hall: a ground-truth frame at verify's size (320×240, one bounce)
//! and one set-miss-rate sample (4,096 rays from a view cell through a face patch, and from a
//! back half-box patch through a mirror cell beyond its plane). `cargo bench --bench verify`.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use mirrorvis::pvs::mirrors::MirrorLayout;
use mirrorvis::pvs::{BakeParams, CellGrid, Preset, FACES};
use mirrorvis::tracer::{trace_frame, visible_from_region, Region, RegionQuery};
use mirrorvis::{PrepareOptions, World};

fn verify_parts(c: &mut Criterion) {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/paper-hall/scene.toml");
    let world = World::load(&p, &PrepareOptions { cache_dir: None, ..Default::default() }).expect("scene loads");
    let params = BakeParams::for_scene(Preset::Paper, &world.scene);
    let grid = CellGrid::new(world.scene.view_region, params.cells);
    let layout = MirrorLayout::new(&world.scene, params.mirror_grid, params.patch_grid);
    let mut g = c.benchmark_group("verify");
    g.sample_size(10);
    let cam = world.scene.views["hall-wall"].camera(320, 240, world.scene.near);
    g.bench_function("paper-hall/trace/hall-wall/320x240/depth1", |b| b.iter(|| trace_frame(&world, &cam, 1)));
    let cell = grid.locate(world.scene.views["hall-wall"].eye).expect("in the region");
    let g10 = params.face_grid;
    let target = FACES[5].rect(&grid.view_box(cell, params.box_scale)).sub_rect(4, 4, g10, g10);
    g.throughput(Throughput::Elements(4096));
    for free in [false, true] {
        let q = RegionQuery {
            origins: Region::Box(grid.cell_bounds(cell)),
            target,
            rays: 4096,
            seed: 1,
            beyond: None,
            free_origins: free,
        };
        g.bench_function(format!("paper-hall/F-beam/4096-rays/free-origins-{free}"), |b| {
            b.iter(|| visible_from_region(&world, &q))
        });
    }
    let m = &world.scene.mirrors[1];
    let q = RegionQuery {
        origins: Region::Rect(layout.back_patch_rect(m, 12)),
        target: m.rect.sub_rect(5, 5, 10, 10),
        rays: 4096,
        seed: 1,
        beyond: Some((m.plane, 1)),
        free_origins: false,
    };
    g.bench_function("paper-hall/G-beam/4096-rays/wall", |b| b.iter(|| visible_from_region(&world, &q)));
    g.finish();
}

criterion_group!(benches, verify_parts);
criterion_main!(benches);
