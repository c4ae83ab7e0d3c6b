//! What occlusion culling keeps in a scene's named views against what it could keep: per view
//! the frustum-culled and the occlusion-culled frame (the third at the camera: a steady
//! history), then the exact test on the CPU — each cluster's box against the farthest depth over
//! every pixel of its projection — for the scene's id-run clusters and for spatial
//! (Morton-ordered) clusters of the same caps: the bound any box-based occlusion test of these
//! clusters meets (benches/README.md, "Occlusion culling").
//! `cargo run --release --example occlusion_probe -- SCENE.toml [WxH] [DEPTH]` (depth 0: the
//! direct view's pyramid is the one read back).
use mirrorvis::gpu::{GpuContext, RasterMode, Renderer};
use mirrorvis::{PrepareOptions, World};

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let manifest = std::path::PathBuf::from(&args[1]);
    let (w, h) = args.get(2).map_or((320, 240), |s| {
        let (a, b) = s.split_once('x').expect("WxH");
        (a.parse().unwrap(), b.parse().unwrap())
    });
    let depth: u32 = args.get(3).map_or(1, |d| d.parse().unwrap());
    let world = World::load(&manifest, &PrepareOptions::default()).expect("scene");
    let mut r = Renderer::new(GpuContext::new().expect("adapter"), &world).expect("renderer");
    for (name, view) in &world.scene.views {
        let cam = view.camera(w, h, world.scene.near);
        let f = r.draw(&cam, depth, RasterMode::Frustum).unwrap();
        r.draw(&cam, depth, RasterMode::Occlusion).unwrap();
        r.draw(&cam, depth, RasterMode::Occlusion).unwrap();
        let o = r.draw(&cam, depth, RasterMode::Occlusion).unwrap();
        let report = o.occlusion.as_ref().unwrap();
        let ms = |s: Option<f64>| s.map_or("-".to_string(), |s| format!("{:.1}", s * 1e3));
        println!(
            "{name}: frustum {} tris / {:.1} ms (GPU {}); occlusion {} tris / {:.1} ms (GPU {}, of which pyramid {}, selection {}); {:?}",
            f.triangles_direct + f.triangles_reflected,
            f.wall_seconds * 1e3,
            ms(f.gpu_seconds),
            o.triangles_direct + o.triangles_reflected,
            o.wall_seconds * 1e3,
            ms(o.gpu_seconds),
            ms(report.pyramid_seconds),
            ms(report.select_seconds),
            report.levels
        );
        let pyr = r.occlusion_pyramid().unwrap();
        let stats = |v: &[f32]| {
            (
                v.iter().cloned().fold(f32::MAX, f32::min),
                v.iter().cloned().fold(0.0, f32::max),
                v.iter().sum::<f32>() / v.len() as f32,
            )
        };
        for (k, l) in pyr.iter().enumerate().take(2) {
            println!("  level {k}: {} texels, min/max/mean {:?}", l.len(), stats(l));
        }
        // The exact test on the CPU: each frustum-kept cluster's nearest corner depth against
        // the farthest depth over its whole pixel rectangle (level 0), for the scene's id-run
        // clusters and for spatial (Morton-ordered) clusters of the same caps.
        let vp = cam.view_projection_f64();
        let depth0 = &pyr[0];
        let occluded_box = |b: &mirrorvis::geometry::Aabb| -> Option<bool> {
            let mut lo = [f64::MAX; 2];
            let mut hi = [f64::MIN; 2];
            let mut near = 0.0f64;
            for k in 0..8 {
                let p = glam::DVec3::new(
                    if k & 1 != 0 { b.max.x } else { b.min.x } as f64,
                    if k & 2 != 0 { b.max.y } else { b.min.y } as f64,
                    if k & 4 != 0 { b.max.z } else { b.min.z } as f64,
                );
                let q = vp * p.extend(1.0);
                if q.w <= 1e-9 {
                    return Some(false);
                }
                lo[0] = lo[0].min(q.x / q.w);
                lo[1] = lo[1].min(q.y / q.w);
                hi[0] = hi[0].max(q.x / q.w);
                hi[1] = hi[1].max(q.y / q.w);
                near = near.max(q.z / q.w);
            }
            if hi[0] < -1.0 || lo[0] > 1.0 || hi[1] < -1.0 || lo[1] > 1.0 {
                return None;
            }
            let x0 = (((lo[0] * 0.5 + 0.5) * w as f64).floor().max(0.0) as u32).min(w - 1);
            let x1 = (((hi[0] * 0.5 + 0.5) * w as f64).floor().max(0.0) as u32).min(w - 1);
            let y0 = (((0.5 - hi[1] * 0.5) * h as f64).floor().max(0.0) as u32).min(h - 1);
            let y1 = (((0.5 - lo[1] * 0.5) * h as f64).floor().max(0.0) as u32).min(h - 1);
            let mut far = f32::MAX;
            for y in y0..=y1 {
                for x in x0..=x1 {
                    far = far.min(depth0[(y * w + x) as usize]);
                }
            }
            Some((near as f32) < far)
        };
        let scene = &world.scene;
        let table = scene.clusters();
        let (mut occ_t, mut tot_t) = (0u64, 0u64);
        for k in 0..table.count() {
            if table.mirror[k].is_some() {
                continue;
            }
            let tris: u64 = table
                .members(k as u32)
                .map(|id| scene.polygon(mirrorvis::ids::PolygonId(id)).len().saturating_sub(2) as u64)
                .sum();
            match occluded_box(&table.bounds[k]) {
                Some(true) => {
                    occ_t += tris;
                    tot_t += tris;
                }
                Some(false) => tot_t += tris,
                None => {}
            }
        }
        println!(
            "  exact test, id-run clusters: {occ_t} of {tot_t} in-frustum triangles occluded ({:.1} %)",
            100.0 * occ_t as f64 / tot_t.max(1) as f64
        );
        // Morton clusters.
        let mut sb = mirrorvis::geometry::Aabb::EMPTY;
        for &p in &scene.positions {
            sb.grow(p);
        }
        let n = scene.polygon_count();
        let mut keyed: Vec<(u64, u32)> = (0..n)
            .filter(|&i| scene.mirror_of(mirrorvis::ids::PolygonId::from_index(i)).is_none())
            .map(|i| {
                let id = mirrorvis::ids::PolygonId::from_index(i);
                let mut b = mirrorvis::geometry::Aabb::EMPTY;
                scene.polygon_points(id).for_each(|p| b.grow(p));
                let c = (b.min + b.max) * 0.5;
                let u = (c - sb.min) / (sb.max - sb.min).max(glam::Vec3::splat(1e-9));
                let q = |v: f32| (v.clamp(0.0, 1.0) * 2097151.0) as u64;
                let spread = |mut x: u64| {
                    x &= 0x1fffff;
                    x = (x | x << 32) & 0x1f00000000ffff;
                    x = (x | x << 16) & 0x1f0000ff0000ff;
                    x = (x | x << 8) & 0x100f00f00f00f00f;
                    x = (x | x << 4) & 0x10c30c30c30c30c3;
                    x = (x | x << 2) & 0x1249249249249249;
                    x
                };
                (spread(q(u.x)) | spread(q(u.y)) << 1 | spread(q(u.z)) << 2, id.0)
            })
            .collect();
        keyed.sort_unstable();
        let cap = mirrorvis::scene::ClusterTable::max_extent(scene);
        let (mut occ_m, mut tot_m, mut count_m) = (0u64, 0u64, 0u64);
        let mut open: Option<(mirrorvis::geometry::Aabb, u64)> = None;
        let mut flush = |b: &mirrorvis::geometry::Aabb, t: u64| {
            count_m += 1;
            match occluded_box(b) {
                Some(true) => {
                    occ_m += t;
                    tot_m += t;
                }
                Some(false) => tot_m += t,
                None => {}
            }
        };
        for &(_, id) in &keyed {
            let pid = mirrorvis::ids::PolygonId(id);
            let mut own = mirrorvis::geometry::Aabb::EMPTY;
            scene.polygon_points(pid).for_each(|p| own.grow(p));
            let t = scene.polygon(pid).len().saturating_sub(2).max(1) as u64;
            if let Some((b, tt)) = open.as_mut() {
                let g = mirrorvis::geometry::Aabb::new(b.min.min(own.min), b.max.max(own.max));
                if *tt + t <= 128 && g.size().max_element() <= cap {
                    *b = g;
                    *tt += t;
                    continue;
                }
                let (bb, ttt) = (*b, *tt);
                flush(&bb, ttt);
            }
            open = Some((own, t));
        }
        if let Some((b, t)) = open {
            flush(&b, t);
        }
        println!(
            "  exact test, Morton clusters ({count_m}): {occ_m} of {tot_m} in-frustum triangles occluded ({:.1} %)",
            100.0 * occ_m as f64 / tot_m.max(1) as f64
        );
    }
}
