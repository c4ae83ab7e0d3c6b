//! Lists the unexplained ID mismatches between two frame folders, with what the polygons are.
//! `cargo run --example unexplained -- MANIFEST REFERENCE_DIR TEST_DIR`
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let scene = mirrorvis::scene::load_scene(std::path::Path::new(&a[1])).unwrap();
    let r = mirrorvis::output::read_frame(std::path::Path::new(&a[2])).unwrap();
    let t = mirrorvis::output::read_frame(std::path::Path::new(&a[3])).unwrap();
    for layer in 0..r.ids.len() {
        for (x, y, e, g) in mirrorvis::compare::unexplained_pixels(&r, &t, layer) {
            let describe = |id: u32| {
                if id == 0 {
                    return "background".to_string();
                }
                let p = mirrorvis::ids::PolygonId(id);
                let va = scene.polygon_vector_area(p);
                format!(
                    "{id} '{}' area {:.2e} normal {:.2}",
                    scene.objects[scene.polygon_object[p.index()] as usize],
                    va.length(),
                    va.normalize_or_zero()
                )
            };
            println!("layer {layer} ({x},{y}): expected {} got {}", describe(e), describe(g));
        }
    }
}
