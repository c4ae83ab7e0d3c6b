//! Diagnostic (docs/PLATFORM.md, GL's depth precision): for a pixel centre's primary ray, the
//! f64 distance to the plane of each given polygon, its view depth and its reversed-Z window
//! depth (near / view depth), and where the polygon's vertices land on screen — how far apart two
//! surfaces a frame swapped are, against what a depth buffer resolves.
//!
//! `cargo run --release --example depth_gap -- scenes/staircase2/scene.toml default 320x240 54 72 28239 21075`
//! (a view not in the manifest as `EYE@TARGET`, e.g. `-9.92,1.27,-1.03@-10.86,1.15,-1.35`)
use glam::{DVec2, DVec3};
use mirrorvis::geometry::camera::{ndc_to_pixel_point_f64, pixel_point_ndc_f64};
use mirrorvis::{PrepareOptions, World};
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let manifest = std::path::Path::new(&a[1]);
    let world = World::load(manifest, &PrepareOptions { cache_dir: None, ..Default::default() }).unwrap();
    let (w, h) = mirrorvis::cli::parse::parse_size(&a[3]).unwrap();
    // A named view, or `EYE@TARGET` (x,y,z each; up +y, 60°) for one that is not in the manifest.
    let view = match a[2].split_once('@') {
        Some((eye, target)) => mirrorvis::scene::ViewSpec {
            eye: mirrorvis::cli::parse::parse_vec3("EYE", eye).unwrap(),
            target: mirrorvis::cli::parse::parse_vec3("TARGET", target).unwrap(),
            up: glam::Vec3::Y,
            vfov_deg: 60.0,
        },
        None => *world.scene.views.get(&a[2]).expect("view"),
    };
    let cam = view.camera(w, h, world.scene.near);
    let (x, y): (f64, f64) = (a[4].parse().unwrap(), a[5].parse().unwrap());
    let ndc = pixel_point_ndc_f64(DVec2::new(x + 0.5, y + 0.5), w, h);
    let (o, d) = cam.ray_through_ndc_f64(ndc);
    let fwd = (cam.target.as_dvec3() - o).normalize();
    println!("near {}", cam.near);
    let vp = cam.view_projection_f64();
    for id in a[6..].iter().map(|s| s.parse::<u32>().unwrap()) {
        let p: Vec<DVec3> = world.scene.polygon_points(mirrorvis::ids::PolygonId(id)).map(|v| v.as_dvec3()).collect();
        let n = (p[1] - p[0]).cross(p[2] - p[0]).normalize();
        let t = (p[0] - o).dot(n) / d.dot(n);
        let z = t * d.dot(fwd);
        let px: Vec<String> = p
            .iter()
            .map(|v| {
                let c = vp * v.extend(1.0);
                let s = ndc_to_pixel_point_f64(DVec2::new(c.x, c.y) / c.w, w, h);
                format!("({:.4}, {:.4}) w {:.4}", s.x, s.y, c.w)
            })
            .collect();
        println!(
            "polygon {id}: t {t:.9} view depth {z:.9} window depth {:.9e}; on screen {}",
            cam.near as f64 / z,
            px.join(" ")
        );
    }
}
