//! The bake cache a user's second `demo` / `walk` relies on (issue 13): a second call is served
//! from the cache with identical sets, a changed scene (here a shading parameter, which enters
//! the scene's content hash) is baked again rather than served stale, and `--source auto`
//! picks the ray source on a CPU adapter.

mod common;

use mirrorvis::bake::{cached_bake, SourceChoice};
use mirrorvis::gpu::GpuContext;
use mirrorvis::pvs::{BakeParams, Preset, SourceName};

fn world_with_ambient(ambient: f32) -> (tempfile::TempDir, mirrorvis::World) {
    let text = std::fs::read_to_string(common::manifest("two-mirrors")).unwrap();
    let text = text.replace("ambient = [0.1, 0.1, 0.1]", &format!("ambient = [{ambient}, {ambient}, {ambient}]"));
    assert!(text.contains(&format!("ambient = [{ambient}")), "the manifest's ambient line moved");
    let (dir, p) = common::temp_scene(&text, &[]);
    let w = mirrorvis::World::load(&p, &common::no_cache()).unwrap();
    (dir, w)
}

#[test]
fn second_bake_is_served_from_the_cache_and_a_changed_scene_is_not() {
    let cache = tempfile::tempdir().unwrap();
    let (_d, world) = world_with_ambient(0.1);
    let params = BakeParams::for_scene(Preset::Fast, &world.scene);
    let first = cached_bake(&world, &params, SourceChoice::Ray, cache.path(), false).unwrap();
    assert!(!first.from_cache);
    let second = cached_bake(&world, &params, SourceChoice::Ray, cache.path(), false).unwrap();
    assert!(second.from_cache, "the second bake was not served from {}", second.path.display());
    assert_eq!(second.path, first.path);
    assert_eq!(second.db.encode(), first.db.encode(), "the cached sets differ from the baked ones");

    // Same geometry, another ambient term: the content hash changes, so the cache must miss.
    let (_d2, changed) = world_with_ambient(0.2);
    assert_ne!(changed.scene.content_hash(), world.scene.content_hash());
    let third = cached_bake(&changed, &params, SourceChoice::Ray, cache.path(), false).unwrap();
    assert!(!third.from_cache, "a scene with another shading parameter was served a stale bake");
    assert_ne!(third.path, first.path);
    // A stale file under the new key is not trusted either: the database checks the hash.
    std::fs::copy(&first.path, &third.path).unwrap();
    let fourth = cached_bake(&changed, &params, SourceChoice::Ray, cache.path(), false).unwrap();
    assert!(!fourth.from_cache, "a database of another scene hash was served");
}

#[test]
fn auto_source_picks_rays_on_a_cpu_adapter() {
    let (_d, world) = world_with_ambient(0.1);
    let params = BakeParams::for_scene(Preset::Fast, &world.scene);
    let cache = tempfile::tempdir().unwrap();
    let cpu = GpuContext::new().unwrap().report.is_cpu();
    let auto = cached_bake(&world, &params, SourceChoice::Auto, cache.path(), false).unwrap();
    let expected = if cpu { SourceName::Ray } else { SourceName::Gpu };
    assert_eq!(auto.report.as_ref().unwrap().source, expected, "auto on a cpu={cpu} adapter");
    if cpu {
        // The same source gives the same bytes (a bake depends only on scene and parameters).
        let rays = cached_bake(&world, &params, SourceChoice::Ray, cache.path(), false).unwrap();
        assert!(!rays.from_cache, "auto and ray must be cached under different keys");
        assert_eq!(auto.db.encode(), rays.db.encode());
    }
}

/// The cache is content-addressed and self-checking (issue 24): what sits under an entry's
/// name is served only if it is the bake of exactly this key, with its own report beside it.
#[test]
fn a_tampered_or_foreign_entry_is_never_served() {
    let cache = tempfile::tempdir().unwrap();
    let (_d, world) = world_with_ambient(0.1);
    let params = BakeParams::for_scene(Preset::Fast, &world.scene);
    let first = cached_bake(&world, &params, SourceChoice::Ray, cache.path(), false).unwrap();
    let good = std::fs::read(&first.path).unwrap();
    let sidecar = mirrorvis::bake::sidecar_path(&first.path);
    let good_report = std::fs::read(&sidecar).unwrap();

    // A valid database of the same scene with other parameters (another seed), with an honest
    // report of its own bytes, placed under this key's name: baked again, not served.
    let mut other = params;
    other.seed += 1;
    let foreign_dir = tempfile::tempdir().unwrap();
    let foreign = cached_bake(&world, &other, SourceChoice::Ray, foreign_dir.path(), false).unwrap();
    std::fs::copy(&foreign.path, &first.path).unwrap();
    std::fs::copy(mirrorvis::bake::sidecar_path(&foreign.path), &sidecar).unwrap();
    let served = cached_bake(&world, &params, SourceChoice::Ray, cache.path(), false).unwrap();
    assert!(!served.from_cache, "a database of other parameters was served");
    assert_eq!(served.db.header.params.seed, params.seed);
    assert_eq!(std::fs::read(&first.path).unwrap(), good, "the entry was not made again");

    // The right database with a missing, edited or foreign report: baked again.
    for report in
        [None, Some(b"{}".to_vec()), Some(std::fs::read(mirrorvis::bake::sidecar_path(&foreign.path)).unwrap())]
    {
        let _ = std::fs::remove_file(&sidecar);
        if let Some(r) = &report {
            std::fs::write(&sidecar, r).unwrap();
        }
        let again = cached_bake(&world, &params, SourceChoice::Ray, cache.path(), false).unwrap();
        assert!(!again.from_cache, "served beside the report {:?}", report.as_deref().map(String::from_utf8_lossy));
    }
    // Intact entry and report: served, and the report binds these bytes.
    let intact = cached_bake(&world, &params, SourceChoice::Ray, cache.path(), false).unwrap();
    assert!(intact.from_cache);
    assert_eq!(intact.database_xxh3, format!("{:032x}", xxhash_rust::xxh3::xxh3_128(&good)));
    assert_ne!(good_report, b"{}");
}
