//! The source's T-junctions and what closing them does (issue 22's crack): the stretches found,
//! the seconds to find them, the shading mesh with and without the filler triangles and, given
//! a size and a frame count, the `real` pixels (raster brute force against the tracer, every ID
//! layer) of the named views and seeded random ones with each mesh.
//!
//! `cargo run --release --example t_junctions -- scenes/staircase2/scene.toml [320x240 FRAMES DEPTH]`

use std::time::Instant;

use glam::Vec3;
use mirrorvis::compare::classify::classify_mismatches;
use mirrorvis::compare::tolerance::Tolerances;
use mirrorvis::diffuse::{vertex_diffuse, ShadingMesh};
use mirrorvis::gpu::{GpuContext, RasterMode, Renderer};
use mirrorvis::scene::t_junctions::edge_overlaps;
use mirrorvis::scene::ViewSpec;
use mirrorvis::{PrepareOptions, World};

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let manifest = std::path::Path::new(a.get(1).expect("usage: t_junctions MANIFEST [WxH FRAMES DEPTH]"));
    let scene = mirrorvis::scene::load_scene(manifest).expect("the scene loads");
    let t = Instant::now();
    let overlaps = edge_overlaps(&scene);
    let find_seconds = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let open = ShadingMesh::build_closing(&scene, scene.shading.subdivision, &[]);
    let open_seconds = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let closed = ShadingMesh::build(&scene, scene.shading.subdivision);
    let closed_seconds = t.elapsed().as_secs_f64();
    let mut hosts: Vec<_> = overlaps.iter().map(|o| o.host).collect();
    hosts.dedup();
    println!(
        "{}: {} polygons, {} T-junction stretches on {} host polygons, found in {:.3} s; shading mesh {} triangles \
         / {} vertices in {:.3} s without the filler, {} triangles ({} filler) / {} vertices in {:.3} s with it; {} polygons without area left out",
        scene.name,
        scene.polygon_count(),
        overlaps.len(),
        hosts.len(),
        find_seconds,
        open.triangles.len(),
        open.positions.len(),
        open_seconds,
        closed.triangles.len(),
        closed.filler_triangles,
        closed.positions.len(),
        closed_seconds,
        closed.polygons_without_area
    );
    let Some(size) = a.get(2) else { return };
    let (w, h) = mirrorvis::cli::parse::parse_size(size).expect("WxH");
    let frames: u32 = a.get(3).map_or(16, |s| s.parse().expect("FRAMES"));
    let depth: u32 = a.get(4).map_or(1, |s| s.parse().expect("DEPTH"));
    let tol = Tolerances::read(&manifest.with_file_name("tolerances.toml")).expect("tolerances").classify;
    let closed_world = World::prepare(scene, &PrepareOptions { cache_dir: None, ..Default::default() }).expect("world");
    let mut open_world =
        World::prepare(closed_world.scene.clone(), &PrepareOptions { cache_dir: None, ..Default::default() })
            .expect("world");
    open_world.mesh = open;
    open_world.vertex_diffuse = vertex_diffuse(&open_world.scene, &open_world.mesh, &open_world.bvh);
    let scene = &closed_world.scene;
    let mut views: Vec<(String, ViewSpec)> = scene.views.iter().map(|(n, v)| (n.clone(), *v)).collect();
    let mut rng = mirrorvis::util::Rng::new(7);
    let region = scene.view_region;
    while views.len() < frames as usize {
        let eye = Vec3::new(
            rng.range_f32(region.min.x, region.max.x),
            rng.range_f32(region.min.y, region.max.y),
            rng.range_f32(region.min.z, region.max.z),
        );
        let (yaw, pitch) = (rng.range_f32(0.0, std::f32::consts::TAU), rng.range_f32(-0.5, 0.5));
        let dir = Vec3::new(yaw.cos() * pitch.cos(), pitch.sin(), yaw.sin() * pitch.cos());
        views.push((
            format!("random-{}", views.len()),
            ViewSpec { eye, target: eye + dir, up: Vec3::Y, vfov_deg: 60.0 },
        ));
    }
    let mut renderers = [&open_world, &closed_world]
        .map(|world| Renderer::new(GpuContext::new().expect("an adapter"), world).expect("renderer"));
    let mut totals = [vec![0usize; depth as usize + 1], vec![0usize; depth as usize + 1]];
    let mut gpu_ms: [Vec<f64>; 2] = Default::default();
    for (name, view) in &views {
        let cam = view.camera(w, h, scene.near);
        let (reference, _) = mirrorvis::tracer::trace_frame(&closed_world, &cam, depth);
        let mut line = format!("{name:>12}:");
        for (k, world) in [&open_world, &closed_world].into_iter().enumerate() {
            let (frame, _) = renderers[k].render(&cam, depth, RasterMode::Brute).expect("frame");
            let mut gpu: Vec<f64> = (0..3)
                .map(|_| {
                    renderers[k].render(&cam, depth, RasterMode::Brute).expect("frame").1.gpu_seconds.unwrap_or(0.0)
                })
                .collect();
            gpu.sort_by(f64::total_cmp);
            gpu_ms[k].push(gpu[1] * 1e3);
            let c = classify_mismatches(world, &cam, depth, &reference, &frame, None, &tol).expect("classified");
            let real: Vec<usize> = c.layers.iter().map(|l| l.counts.real).collect();
            for g in &c.worst_real {
                println!(
                    "  {name} {}: {} real pixel(s) at layer {} near {:?}: the tracer sees polygon {}, the raster {} \
                     (eye {:?}, target {:?})",
                    ["open", "closed"][k],
                    g.pixels,
                    g.layer,
                    g.at,
                    g.reference,
                    g.test,
                    view.eye,
                    view.target
                );
            }
            for (t, r) in totals[k].iter_mut().zip(&real) {
                *t += r;
            }
            line += &format!(" {}: real per layer {real:?}, GPU {:.1} ms;", ["open", "closed"][k], gpu[1] * 1e3);
        }
        println!("{line}");
    }
    let sum = |v: &[f64]| v.iter().sum::<f64>();
    println!(
        "{} frames at {w}x{h}, depth {depth}: real pixels per layer, open {:?}, closed {:?}; brute-force GPU time \
         (sum of per-view medians of 3) {:.1} ms open, {:.1} ms closed",
        views.len(),
        totals[0],
        totals[1],
        sum(&gpu_ms[0]),
        sum(&gpu_ms[1])
    );
}
