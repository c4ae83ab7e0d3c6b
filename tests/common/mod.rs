//! Helpers shared by the integration tests (not part of the public API).
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use mirrorvis::{PrepareOptions, World};

pub fn scenes_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes")
}

/// Scenes too large for every test over every scene: the 1M-triangle kitchen runs in tests of
/// its own (tests/kitchen_smoke.rs, raster_vs_tracer's kitchen test) and in
/// examples/scale_report, so that each loads it once and CI stays well under its time limit.
pub const SCALE_SCENES: &[&str] = &["kitchen"];

/// Every bundled scene manifest but the scale scenes.
pub fn all_manifests() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(scenes_dir())
        .unwrap()
        .filter_map(|e| {
            let dir = e.unwrap().path();
            let p = dir.join("scene.toml");
            let scale = dir.file_name().is_some_and(|n| SCALE_SCENES.iter().any(|s| n == *s));
            (p.is_file() && !scale).then_some(p)
        })
        .collect();
    v.sort();
    v
}

pub fn manifest(name: &str) -> PathBuf {
    scenes_dir().join(name).join("scene.toml")
}

pub fn no_cache() -> PrepareOptions {
    PrepareOptions { cache_dir: None, ..Default::default() }
}

pub fn world(name: &str) -> World {
    World::load(&manifest(name), &no_cache()).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// `world` baked with `preset` by the ray source (no GPU needed), ready for lookups.
pub fn baked_runtime(world: &World, preset: mirrorvis::pvs::Preset) -> mirrorvis::walk::PvsRuntime {
    use mirrorvis::bake::{bake_with, SourceChoice};
    let params = mirrorvis::pvs::BakeParams::for_scene(preset, &world.scene);
    let (db, _) = bake_with(world, &params, SourceChoice::Ray, false).unwrap();
    mirrorvis::walk::PvsRuntime::new(&world.scene, db).unwrap()
}

/// Writes `files` (name, content) and `scene.toml` into a temporary folder.
pub fn temp_scene(manifest: &str, files: &[(&str, &str)]) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    for (name, text) in files {
        std::fs::write(dir.path().join(name), text).unwrap();
    }
    let p = dir.path().join("scene.toml");
    std::fs::write(&p, manifest).unwrap();
    (dir, p)
}

/// A unit quad OBJ (one face) plus whatever extra lines.
pub const QUAD_OBJ: &str = "v 0 0 0\nv 1 0 0\nv 1 0 1\nv 0 0 1\nf 1 2 3 4\n";

/// A bundled scene with its geometry scaled and translated (by `translate` on every axis), in a
/// temporary folder that must outlive the world's use.
pub fn transformed(name: &str, scale: f32, translate: f32) -> (tempfile::TempDir, World) {
    let text = std::fs::read_to_string(manifest(name)).unwrap();
    let text = text.replacen(
        "[geometry]\n",
        &format!("[geometry]\nscale = {scale}\ntranslate = [{translate}, {translate}, {translate}]\n"),
        1,
    );
    let (dir, p) = temp_scene(&text, &[]);
    let w = World::load(&p, &no_cache()).unwrap();
    (dir, w)
}
