//! Diagnostic (issue 13): renders a view brute force on the default adapter, traces it,
//! classifies the mismatches and, for every `real` pixel of layer 0, lists the shading-mesh
//! triangle edges whose projection passes within 0.01 px of the pixel centre and how many
//! triangles use each edge (same two vertex positions, bit for bit). An edge used once that is
//! not on the scene's outline is a T-junction, where vertex snapping can open a crack.
//!
//! `cargo run --example crack_probe -- scenes/staircase2/scene.toml default 320x240`

use std::collections::HashMap;

use glam::{DVec2, DVec4};
use mirrorvis::compare::classify::{classify_mismatches, MismatchClass};
use mirrorvis::compare::tolerance::Tolerances;
use mirrorvis::gpu::{GpuContext, RasterMode, Renderer};
use mirrorvis::{PrepareOptions, World};

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let manifest = std::path::Path::new(&a[1]);
    let world = World::load(manifest, &PrepareOptions { cache_dir: None, ..Default::default() }).unwrap();
    let tol = Tolerances::read(&manifest.with_file_name("tolerances.toml")).unwrap().classify;
    let (w, h) = mirrorvis::cli::parse::parse_size(&a[3]).unwrap();
    let cam = world.scene.views.get(&a[2]).expect("view").camera(w, h, world.scene.near);
    let (reference, _) = mirrorvis::tracer::trace_frame(&world, &cam, 1);
    let mut renderer = Renderer::new(GpuContext::new().unwrap(), &world).unwrap();
    let (frame, _) = renderer.render(&cam, 1, RasterMode::Brute).unwrap();
    let c = classify_mismatches(&world, &cam, 1, &reference, &frame, None, &tol).unwrap();
    println!("totals {:?}", c.totals());
    let vp = cam.view_projection_f64();
    let m = &world.mesh;
    let screen = |i: u32| -> Option<DVec2> {
        let c = vp * DVec4::from((m.positions[i as usize].as_dvec3(), 1.0));
        (c.w > 0.0).then(|| DVec2::new((c.x / c.w + 1.0) / 2.0 * w as f64, (1.0 - c.y / c.w) / 2.0 * h as f64))
    };
    let key = |i: u32| m.positions[i as usize].to_array().map(f32::to_bits);
    let mut edges: HashMap<([u32; 3], [u32; 3]), usize> = HashMap::new();
    for t in &m.triangles {
        for k in 0..3 {
            let (p, q) = (key(t[k]), key(t[(k + 1) % 3]));
            *edges.entry(if p < q { (p, q) } else { (q, p) }).or_default() += 1;
        }
    }
    for id in a[4..].iter().map(|s| s.parse::<u32>().unwrap()) {
        let pts: Vec<String> = world
            .scene
            .polygon_points(mirrorvis::ids::PolygonId(id))
            .map(|v| {
                let c = vp * DVec4::from((v.as_dvec3(), 1.0));
                format!(
                    "{v:?} -> ({:.3}, {:.3})",
                    (c.x / c.w + 1.0) / 2.0 * w as f64,
                    (1.0 - c.y / c.w) / 2.0 * h as f64
                )
            })
            .collect();
        println!("polygon {id}: {}", pts.join("; "));
    }
    for p in c.pixels.iter().filter(|p| p.class == MismatchClass::Real) {
        println!("real pixel ({}, {}) layer {}: tracer {} raster {}", p.x, p.y, p.layer, p.reference, p.test);
        if p.layer != 0 {
            continue;
        }
        let centre = DVec2::new(p.x as f64 + 0.5, p.y as f64 + 0.5);
        for (ti, t) in m.triangles.iter().enumerate() {
            for k in 0..3 {
                let (i, j) = (t[k], t[(k + 1) % 3]);
                let (Some(s0), Some(s1)) = (screen(i), screen(j)) else { continue };
                let d = s1 - s0;
                let s = ((centre - s0).dot(d) / d.length_squared()).clamp(0.0, 1.0);
                let dist = (s0 + d * s - centre).length();
                if dist < 0.01 && d.length() > 1e-6 {
                    let (pk, qk) = (key(i), key(j));
                    let n = edges[&if pk < qk { (pk, qk) } else { (qk, pk) }];
                    println!(
                        "  triangle {ti} of polygon {}: edge {k} {dist:.4} px away, {:.2} px long, used by {n}",
                        m.triangle_polygon[ti].0,
                        d.length()
                    );
                }
            }
        }
    }
}

/// `crack_probe MANIFEST VIEW WxH ids...` also prints those polygons' vertices in pixels.
#[allow(dead_code)]
fn unused() {}
