//! What each stage costs on a scene (issue 12's scale case: the 1M-triangle kitchen): scene
//! load, shading mesh, BVH build, diffuse, orientation repair, GPU upload, the PVS lookup with
//! its cluster widening, and brute / frustum / overlay / ideal frames at two sizes (frame, CPU
//! and GPU time, upload); peak memory.
//! `cargo run --release --example scale_report -- scenes/kitchen/scene.toml DB.pvs`
//! (DB: a database baked from the scene, e.g. `mirrorvis bake … --out DB.pvs`; its bake time is
//! in DB.pvs.json). Prints one JSON object.

use std::time::Instant;

use mirrorvis::gpu::{GpuContext, Renderer};
use mirrorvis::walk::{FrameMode, PvsRuntime, WalkRenderer};
use mirrorvis::world::{PrepareOptions, World};

fn peak_rss_mb() -> f64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    let kb = status.lines().find(|l| l.starts_with("VmHWM:")).and_then(|l| l.split_whitespace().nth(1));
    kb.and_then(|k| k.parse::<f64>().ok()).map_or(0.0, |k| k / 1024.0)
}

fn main() {
    let mut args = std::env::args().skip(1);
    let (manifest, db) = (args.next().expect("usage: scale_report MANIFEST DB"), args.next().expect("and a DB"));
    let t = Instant::now();
    let scene = mirrorvis::scene::load_scene(std::path::Path::new(&manifest)).expect("the scene loads");
    let load_seconds = t.elapsed().as_secs_f64();
    let world = World::prepare(scene, &PrepareOptions { cache_dir: None, ..Default::default() }).expect("prepared");
    let t = Instant::now();
    let pvs = PvsRuntime::load(&world.scene, std::path::Path::new(&db)).expect("the database loads");
    let pvs_load_seconds = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let renderer = Renderer::new(GpuContext::new().expect("a GPU adapter"), &world).expect("the raster core");
    let upload_seconds = t.elapsed().as_secs_f64();
    let adapter = renderer.ctx.report.name.clone();
    let mut walk = WalkRenderer::new(&world, renderer, Some(pvs));
    let mut frames = Vec::new();
    for (w, h) in [(320, 240), (1024, 768)] {
        for (name, view) in &world.scene.views {
            let camera = view.camera(w, h, world.scene.near);
            for mode in [FrameMode::Overlay, FrameMode::Frustum, FrameMode::Brute, FrameMode::Ideal] {
                let s = walk.timed_draw(&camera, 1, mode, 3).expect("a frame");
                frames.push(serde_json::json!({
                    "view": name, "size": [w, h], "mode": mode.to_string(),
                    "frame_ms": s.frame_seconds * 1e3, "lookup_ms": s.cpu_cull_seconds * 1e3,
                    "cpu_ms": s.cpu_seconds * 1e3, "upload_bytes": s.upload_bytes,
                    "gpu_ms": s.gpu_seconds.map(|g| g * 1e3),
                    "polygons_drawn": s.polygons_drawn, "triangles_submitted": s.triangles_submitted,
                }));
            }
        }
    }
    let p = &world.prepare;
    let report = serde_json::json!({
        "scene": world.scene.name, "polygons": world.scene.polygon_count(), "adapter": adapter,
        "load_seconds": load_seconds, "shading_mesh_seconds": p.mesh_seconds, "shading_triangles": p.mesh_triangles,
        "bvh_seconds": p.bvh_seconds, "diffuse_seconds": p.diffuse_seconds,
        "orientation_seconds": p.orientation_seconds, "closed_polygons": p.closed_polygons,
        "pvs_load_seconds": pvs_load_seconds, "gpu_upload_seconds": upload_seconds,
        "peak_rss_mb": peak_rss_mb(), "frames": frames,
    });
    println!("{}", serde_json::to_string_pretty(&report).expect("serializes"));
}
