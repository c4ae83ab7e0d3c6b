//! The bodies of the fuzz targets (`fuzz/`), here so that a stable-toolchain test
//! (`tests/fuzz_smoke.rs`) can run them on a seeded corpus when cargo-fuzz is not available.
//! The rule for every one: never panic, never hang; errors are fine.

use std::path::Path;
use std::sync::OnceLock;

use glam::Vec3;

use crate::geometry::Rect3;
use crate::pvs::mirrors::{MirrorCell, MirrorLayout};
use crate::scene::Scene;

/// A scene manifest: parsed, and built when its geometry is a small generator.
pub fn manifest_parse(data: &[u8]) {
    if let Ok(text) = std::str::from_utf8(data) {
        let path = Path::new("fuzz.toml");
        if let Ok(m) = crate::scene::manifest::Manifest::from_str(text, path) {
            // Only generated geometry, and not the big one: no file access from fuzz input.
            if m.geometry.obj.is_none() && m.geometry.generator.as_deref() != Some("paper-hall") {
                let _ = crate::scene::build_scene(&m, Path::new("/nonexistent"), None);
            }
        }
    }
}

/// An OBJ file loaded (written to a per-process temporary file first).
pub fn obj_load(data: &[u8]) {
    let dir = std::env::temp_dir().join(format!("mirrorvis-fuzz-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&dir);
    let obj = dir.join("m.obj");
    if std::fs::write(&obj, data).is_ok() {
        let _ = crate::scene::obj::load_obj(&obj);
    }
}

/// A PVS database decoded.
pub fn database_decode(data: &[u8]) {
    let _ = crate::pvs::PvsDatabase::decode(data, Path::new("fuzz.pvs"));
}

fn mirror_scene() -> &'static Scene {
    static SCENE: OnceLock<Scene> = OnceLock::new();
    SCENE.get_or_init(|| {
        let text = "name = \"fuzz\"\n[geometry]\ngenerator = \"mirror-45\"\n[[mirrors]]\nname = \"m\"\npolygons = [1]\nreflectance = 0.9\n[view_region]\nmin = [-1, -1, -1]\nmax = [1, 1, 1]\n";
        let m = crate::scene::manifest::Manifest::from_str(text, Path::new("fuzz.toml")).expect("built-in manifest");
        crate::scene::build_scene(&m, Path::new("/nonexistent"), None).expect("built-in scene")
    })
}

/// The beam / patch index math: mirror-cell ids and beam codes round-trip for any grid sizes
/// the bake accepts, exit patches and back-patch rectangles of arbitrary (also non-finite)
/// points stay in range, and the patch quadtree returns only patches of its grid.
pub fn beam_patch_math(data: &[u8]) {
    let byte = |k: usize| data.get(k).copied().unwrap_or(0);
    let f = |k: usize| -> f32 {
        let b = [byte(k), byte(k + 1), byte(k + 2), byte(k + 3)];
        f32::from_le_bytes(b)
    };
    let scene = mirror_scene();
    let mirror_grid = 1 + byte(0) as u32 % 256;
    let patch_grid = 1 + byte(1) as u32 % 64;
    let layout = MirrorLayout::new(scene, mirror_grid, patch_grid);
    let c = MirrorCell { mirror: 0, i: byte(2) as u32 % mirror_grid, j: byte(3) as u32 % mirror_grid };
    assert_eq!(layout.decode(layout.cell_id(c)), Some(c));
    let patch = u32::from_le_bytes([byte(4), byte(5), byte(6), byte(7)]) % layout.patches_per_half_box();
    assert_eq!(layout.decode_beam(layout.beam_code(c, patch)), (c, patch));
    assert!(layout.decode(layout.base_id - 1).is_none());
    let mirror = &scene.mirrors[0];
    let x = Vec3::new(f(8), f(12), f(16));
    let towards = Vec3::new(f(20), f(24), f(28));
    if let Some(p) = layout.exit_patch(mirror, x, towards) {
        assert!(p < layout.patches_per_half_box(), "exit patch {p} of {}", layout.patches_per_half_box());
    }
    let r = layout.back_patch_rect(mirror, patch);
    assert!(r.origin.is_finite() && r.u.is_finite() && r.v.is_finite());
    // The quadtree against arbitrary planes (finite ones: the camera guarantees that much).
    let g = 1 + byte(32) as u32 % 32;
    let planes: Vec<[f64; 4]> = (0..1 + byte(33) as usize % 6)
        .map(|k| [f(34 + 16 * k) as f64, f(38 + 16 * k) as f64, f(42 + 16 * k) as f64, f(46 + 16 * k) as f64])
        .filter(|p| p.iter().all(|v| v.is_finite()))
        .collect();
    let face = Rect3::new(Vec3::new(-1.0, -1.0, 2.0), Vec3::X * 2.0, Vec3::Y * 2.0);
    let mut out = Vec::new();
    crate::pvs::quadtree::visible_patches(Vec3::ZERO, &face, g, &planes, &mut out);
    assert!(out.iter().all(|&p| p < g * g));
    let mut sorted = out.clone();
    sorted.sort_unstable();
    sorted.dedup();
    assert_eq!(sorted.len(), out.len(), "a patch reported twice");
}
