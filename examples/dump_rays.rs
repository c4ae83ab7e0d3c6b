//! Writes a view's primary rays and the scene's shading-mesh triangles as raw little-endian f32
//! files (for `benches/embree_compare.py`), and times obvhs on exactly those rays on ONE thread
//! (embreex's `run()` is single-threaded), so the two figures compare core for core.
//!
//! `cargo run --release --example dump_rays -- scenes/staircase2/scene.toml default 1280x720 OUT_DIR`

use std::io::Write;
use std::time::Instant;

use mirrorvis::{PrepareOptions, World};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if args.len() != 5 {
        eprintln!("usage: dump_rays MANIFEST VIEW WxH OUT_DIR");
        std::process::exit(2);
    }
    let bvh = if std::env::var("MIRRORVIS_BVH").as_deref() == Ok("cwbvh") {
        mirrorvis::bvh::BvhKind::Cwbvh
    } else {
        mirrorvis::bvh::BvhKind::Bvh2
    };
    let world = World::load(std::path::Path::new(&args[1]), &PrepareOptions { bvh, ..Default::default() })
        .unwrap_or_else(|e| {
            eprintln!("error: {e}");
            std::process::exit(1)
        });
    let v = world.scene.views.get(&args[2]).expect("no such view");
    let (w, h) = mirrorvis::cli::parse::parse_size(&args[3]).unwrap();
    let cam = v.camera(w, h, world.scene.near);
    let out = std::path::Path::new(&args[4]);
    std::fs::create_dir_all(out).unwrap();
    // 16 × 16 tiles, the order the tracer uses (Embree gets the very same order).
    let tiled = std::env::var("MIRRORVIS_SCANLINE").is_err();
    let mut order: Vec<(u32, u32)> = Vec::with_capacity((w * h) as usize);
    if tiled {
        for ty in (0..h).step_by(16) {
            for tx in (0..w).step_by(16) {
                for y in ty..(ty + 16).min(h) {
                    for x in tx..(tx + 16).min(w) {
                        order.push((x, y));
                    }
                }
            }
        }
    } else {
        order = (0..h).flat_map(|y| (0..w).map(move |x| (x, y))).collect();
    }
    let rays: Vec<_> = order.iter().map(|&(x, y)| cam.primary_ray(x, y)).collect();
    let mut f = std::fs::File::create(out.join("rays.f32")).unwrap();
    for r in &rays {
        for c in [r.origin.to_array(), r.dir.to_array()].concat() {
            f.write_all(&c.to_le_bytes()).unwrap();
        }
    }
    // The triangles the BVH holds: the scene's own polygons, fan-triangulated.
    let mut f = std::fs::File::create(out.join("tris.f32")).unwrap();
    for (tri, _) in world.scene.triangles() {
        for v in tri {
            for c in world.scene.positions[v as usize].to_array() {
                f.write_all(&c.to_le_bytes()).unwrap();
            }
        }
    }
    // Time obvhs on one thread, best of 12 passes; rays in the order given to Embree.
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let mut best = f64::INFINITY;
    let mut hits = 0;
    pool.install(|| {
        for _ in 0..12 {
            let t0 = Instant::now();
            hits = rays
                .iter()
                .filter(|r| {
                    world.bvh.closest_hit(r.origin, r.dir, 0.0, f32::INFINITY, mirrorvis::scene::NO_MIRROR).is_some()
                })
                .count();
            best = best.min(t0.elapsed().as_secs_f64());
        }
    });
    println!(
        "{{\"rays\": {}, \"triangles\": {}, \"hits\": {}, \"obvhs_seconds\": {}, \"obvhs_mrays_per_s\": {}}}",
        rays.len(),
        world.bvh.triangle_count(),
        hits,
        best,
        rays.len() as f64 / best / 1e6
    );
}
