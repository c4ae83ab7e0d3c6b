//! Raw little-endian dumps of what the tracer sees, for the Embree scripts in `benches/`.
//!
//! Three modes:
//!
//! - `dump_rays MANIFEST VIEW WxH OUT_DIR` (speed, for `benches/embree_compare.py`): a view's
//!   primary rays (`rays.f32`, origin + direction, 16 × 16 tile order — or scanlines with
//!   `MIRRORVIS_SCANLINE`) and the BVH's triangles (`tris.f32`), then times obvhs on exactly those
//!   rays on ONE thread (embreex's `run()` is single-threaded), so the two figures compare core
//!   for core. `MIRRORVIS_BVH=cwbvh` times the CWBVH.
//! - `dump_rays layers MANIFEST WxH DEPTHS OUT_DIR [VIEW]` (ground-truth check, for
//!   `benches/embree_check.py`): for every named view (or VIEW) and each depth in DEPTHS (e.g.
//!   `1,2,3`), the tracer's own frame ID layers. Writes `scene.json` (polygons, the mirrors with
//!   their planes and polygon ids, `mirror_clip_epsilon`, the classifier's tolerances from
//!   `tolerances.toml`, the views), `tris.f32` (the BVH's triangles: the drawn polygons,
//!   fan-triangulated), `tri_polygon.u32` (each triangle's polygon id) and per view
//!   `views/NAME/{camera.json, rays.f32, ids_d<D>.u32}`: per pixel (row-major from the top row)
//!   origin, direction and t_min of the primary ray exactly as `trace_ndc` builds it, and
//!   (D + 1) layers of W × H polygon ids.
//! - `dump_rays rays CAMERA_JSON FILM_F64 OUT_F32`: rays of the camera through film points
//!   (pairs of f64 in pixel units, x right and y down from the top-left corner, so a pixel
//!   centre is (x + 0.5, y + 0.5)), as origin, direction, t_min (7 f32 each). The check's `edge`
//!   class traces such rays a fraction of a pixel from a centre; the camera is never
//!   re-derived outside the crate.

use std::io::Write;
use std::path::Path;
use std::time::Instant;

use mirrorvis::geometry::Camera;
use mirrorvis::{PrepareOptions, World};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    match args.get(1).map(String::as_str) {
        Some("layers") if (6..=7).contains(&args.len()) => layers(&args[2..]),
        Some("rays") if args.len() == 5 => film_rays(&args[2..]),
        Some(_) if args.len() == 5 => speed(&args[1..]),
        _ => {
            eprintln!(
                "usage: dump_rays MANIFEST VIEW WxH OUT_DIR\n       dump_rays layers MANIFEST WxH DEPTHS OUT_DIR [VIEW]\n       dump_rays rays CAMERA_JSON FILM_F64 OUT_F32"
            );
            std::process::exit(2);
        }
    }
}

fn fail(e: impl std::fmt::Display) -> ! {
    eprintln!("error: {e}");
    std::process::exit(1)
}

fn load(manifest: &str) -> World {
    let bvh = if std::env::var("MIRRORVIS_BVH").as_deref() == Ok("cwbvh") {
        mirrorvis::bvh::BvhKind::Cwbvh
    } else {
        mirrorvis::bvh::BvhKind::Bvh2
    };
    World::load(Path::new(manifest), &PrepareOptions { bvh, ..Default::default() }).unwrap_or_else(|e| fail(e))
}

fn writer(path: &Path) -> std::io::BufWriter<std::fs::File> {
    std::io::BufWriter::new(std::fs::File::create(path).unwrap_or_else(|e| fail(format!("{}: {e}", path.display()))))
}

fn put_f32(f: &mut impl Write, values: &[f32]) {
    for c in values {
        f.write_all(&c.to_le_bytes()).unwrap();
    }
}

/// The triangles the BVH holds: the drawn polygons, fan-triangulated (`Scene::triangles`), as
/// `tris.f32`; with `ids`, each triangle's polygon id as `tri_polygon.u32`.
fn write_triangles(world: &World, out: &Path, ids: bool) -> usize {
    let tris = world.scene.triangles();
    let mut f = writer(&out.join("tris.f32"));
    for (tri, _) in &tris {
        for v in tri {
            put_f32(&mut f, &world.scene.positions[*v as usize].to_array());
        }
    }
    if ids {
        let mut f = writer(&out.join("tri_polygon.u32"));
        for (_, id) in &tris {
            f.write_all(&id.0.to_le_bytes()).unwrap();
        }
    }
    tris.len()
}

/// Origin, direction and t_min of the camera's ray through NDC point `ndc`, as the tracer's
/// `trace_ndc` builds it (the near plane clips by view depth).
fn ray_record(camera: &Camera, basis: &mirrorvis::geometry::camera::CameraBasis, ndc: glam::Vec2) -> [f32; 7] {
    let r = camera.ray_through_ndc(basis, ndc);
    let tmin = camera.near / r.dir.dot(basis.forward);
    [r.origin.x, r.origin.y, r.origin.z, r.dir.x, r.dir.y, r.dir.z, tmin]
}

fn speed(args: &[String]) {
    let world = load(&args[0]);
    let v = world.scene.views.get(&args[1]).unwrap_or_else(|| fail(format!("no view '{}'", args[1])));
    let (w, h) = mirrorvis::cli::parse::parse_size(&args[2]).unwrap_or_else(|e| fail(e));
    let cam = v.camera(w, h, world.scene.near);
    let out = Path::new(&args[3]);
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
    let mut f = writer(&out.join("rays.f32"));
    for r in &rays {
        put_f32(&mut f, &[r.origin.to_array(), r.dir.to_array()].concat());
    }
    drop(f);
    write_triangles(&world, out, false);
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

fn layers(args: &[String]) {
    let t0 = Instant::now();
    let manifest = &args[0];
    let world = load(manifest);
    let load_seconds = t0.elapsed().as_secs_f64();
    let scene = &world.scene;
    let (w, h) = mirrorvis::cli::parse::parse_size(&args[1]).unwrap_or_else(|e| fail(e));
    let depths: Vec<u32> = args[2]
        .split(',')
        .map(|d| d.trim().parse().unwrap_or_else(|_| fail(format!("bad depth list '{}'", args[2]))))
        .collect();
    let out = Path::new(&args[3]);
    let views: Vec<&String> = match args.get(4) {
        Some(v) if scene.views.contains_key(v) => vec![v],
        Some(v) => fail(format!("no view '{v}'")),
        None => scene.views.keys().collect(),
    };
    let tol =
        mirrorvis::compare::tolerance::Tolerances::classify_beside(Path::new(manifest)).unwrap_or_else(|e| fail(e));
    std::fs::create_dir_all(out.join("views")).unwrap();
    let triangles = write_triangles(&world, out, true);
    let t1 = Instant::now();
    let mut view_json = Vec::new();
    for name in views {
        let camera = scene.views[name].camera(w, h, scene.near);
        if let Err(e) = camera.validate() {
            fail(format!("view {name}: {e}"));
        }
        let dir = out.join("views").join(name);
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::write(dir.join("camera.json"), serde_json::to_string_pretty(&camera).unwrap()).unwrap();
        let basis = camera.basis();
        let mut f = writer(&dir.join("rays.f32"));
        for y in 0..h {
            for x in 0..w {
                put_f32(&mut f, &ray_record(&camera, &basis, mirrorvis::geometry::pixel_center_ndc(x, y, w, h)));
            }
        }
        drop(f);
        for &d in &depths {
            mirrorvis::tracer::frame::check_trace(&camera, d).unwrap_or_else(|e| fail(e));
            let (frame, _) = mirrorvis::tracer::trace_frame(&world, &camera, d);
            let mut f = writer(&dir.join(format!("ids_d{d}.u32")));
            for layer in &frame.ids {
                for id in layer {
                    f.write_all(&id.to_le_bytes()).unwrap();
                }
            }
        }
        view_json.push(serde_json::json!({ "name": name, "dir": format!("views/{name}"), "camera": camera }));
    }
    let mirrors: Vec<_> = scene
        .mirrors
        .iter()
        .map(|m| {
            serde_json::json!({
                "name": m.name,
                "point": m.plane.point.to_array(),
                "normal": m.plane.normal.to_array(),
                "polygon_ids": m.polygon_ids.iter().map(|p| p.0).collect::<Vec<_>>(),
            })
        })
        .collect();
    let header = serde_json::json!({
        "manifest": manifest,
        "width": w,
        "height": h,
        "depths": depths,
        "polygons": scene.polygon_count(),
        "triangles": triangles,
        "mirror_clip_epsilon": scene.mirror_clip_epsilon(),
        "tie_epsilon": tol.tie_epsilon,
        "edge_delta_px": tol.edge_delta_px,
        "edge_slack": mirrorvis::bvh::EDGE_SLACK,
        "mirrors": mirrors,
        "views": view_json,
        "load_seconds": load_seconds,
        "prepare": world.prepare,
        "trace_seconds": t1.elapsed().as_secs_f64(),
    });
    std::fs::write(out.join("scene.json"), serde_json::to_string_pretty(&header).unwrap()).unwrap();
}

fn film_rays(args: &[String]) {
    let camera: Camera = serde_json::from_str(&std::fs::read_to_string(&args[0]).unwrap_or_else(|e| fail(e)))
        .unwrap_or_else(|e| fail(e));
    camera.validate().unwrap_or_else(|e| fail(e));
    let bytes = std::fs::read(&args[1]).unwrap_or_else(|e| fail(e));
    if bytes.len() % 16 != 0 {
        fail("film points: expected pairs of f64");
    }
    let basis = camera.basis();
    let (w, h) = (camera.width as f64, camera.height as f64);
    let mut f = writer(Path::new(&args[2]));
    for p in bytes.chunks_exact(16) {
        let u = f64::from_le_bytes(p[..8].try_into().unwrap());
        let v = f64::from_le_bytes(p[8..].try_into().unwrap());
        // The NDC of a film point, as the classifier's rays near a centre compute it.
        let ndc = glam::Vec2::new((u / w * 2.0 - 1.0) as f32, (1.0 - v / h * 2.0) as f32);
        put_f32(&mut f, &ray_record(&camera, &basis, ndc));
    }
}
