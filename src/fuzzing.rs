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

/// A scene's `tolerances.toml`: parsed and validated (every value finite and in range).
pub fn tolerances_parse(data: &[u8]) {
    if let Ok(text) = std::str::from_utf8(data) {
        if let Ok(t) = crate::compare::tolerance::Tolerances::parse(text, Path::new("tolerances.toml")) {
            // What validation lets through must be usable as is.
            assert!(t.classify.edge_delta_px.is_finite() && t.classify.tie_epsilon.is_finite());
            for r in &t.raster_vs_tracer {
                let _ = r.loose_bounds();
            }
        }
    }
}

/// A `snapshots.toml`: parsed and validated (sizes and depths budgeted, names plain, bounds
/// finite).
pub fn snapshot_spec_parse(data: &[u8]) {
    if let Ok(text) = std::str::from_utf8(data) {
        if let Ok(s) = crate::verify::snapshot::SnapshotSpec::parse(text, Path::new("snapshots.toml")) {
            for c in &s.cases {
                // A case's name is a folder name: never a path.
                assert!(crate::util::plain_name(&c.name()).is_ok(), "{}", c.name());
            }
        }
    }
}

/// A frame folder's `stats.json`: the recorded camera parsed and validated for a 64x48 frame.
pub fn stats_json_camera(data: &[u8]) {
    if let Ok(text) = std::str::from_utf8(data) {
        if let Ok(c) = crate::output::parse_recorded_camera(text, Path::new("stats.json"), (64, 48)) {
            // A validated camera gives finite rays through every pixel.
            let basis = c.basis();
            assert!(basis.forward.is_finite() && basis.right.is_finite() && basis.up.is_finite());
        }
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

/// Bytes of fuzz input read as small numbers; zeros once it runs out (any input is a case).
struct Draw<'a>(&'a [u8], usize);

impl Draw<'_> {
    fn byte(&mut self) -> u32 {
        let b = self.0.get(self.1).copied().unwrap_or(0);
        self.1 += 1;
        b as u32
    }
    fn below(&mut self, n: u32) -> u32 {
        let v = self.byte() | self.byte() << 8 | self.byte() << 16;
        v % n.max(1)
    }
    /// One in `n`.
    fn chance(&mut self, n: u32) -> bool {
        self.below(n) == 0
    }
}

/// A PVS database built from the input — valid checksums, random contents: grids, counts,
/// ids and beam codes mostly in range for the fuzz scene, sometimes at or past their ends —
/// encoded, decoded and validated against the scene. Checksums cannot reject it, so this
/// reaches what byte-level mutation rarely does: the meaning checks. Rules: never panic; a
/// decoded file equals what was encoded; a file built entirely in range is accepted (no false
/// refusal); one that is accepted serves lookups without a panic.
pub fn database_structured(data: &[u8]) {
    use crate::pvs::database::DatabaseHeader;
    use crate::pvs::{BakeParams, CellPvs, MirrorPvs, PvsDatabase, SourceName};
    use roaring::RoaringBitmap;
    let mut d = Draw(data, 0);
    let scene = mirror_scene();
    let face_grid = 1 + d.below(3);
    let max_samples = 1 + d.below(8);
    // Drawn in this order (the fuzz corpus's inputs decode to the same databases).
    let cells = [1 + d.below(3), 1 + d.below(2), 1 + d.below(2)];
    let face_res = face_grid * (1 + d.below(4));
    let (mirror_grid, patch_grid) = (1 + d.below(4), 1 + d.below(3));
    // Clustered databases too: their lookups widen every set.
    let cluster_polygons = 16 * d.below(2);
    let params = BakeParams {
        face_res,
        min_samples: 1,
        max_samples,
        stop_after: 1,
        stop_growth: 0.0,
        seed: 1,
        cluster_polygons,
        ..BakeParams::preset(crate::pvs::Preset::Paper, cells, face_grid, mirror_grid, patch_grid)
    };
    let layout = MirrorLayout::new(scene, params.mirror_grid, params.patch_grid);
    let id_end = layout.base_id + layout.mirrors * layout.cells_per_mirror();
    let beam_end = layout.mirrors * layout.cells_per_mirror() * layout.patches_per_half_box();
    let mut clean = true;
    // Half the inputs build an in-range database (checking no false refusal), half a hostile one.
    let hostile = d.chance(2);
    // An id in 1..end, or (rarely) one at an edge: 0, end, u32::MAX.
    let value = |d: &mut Draw, lo: u32, end: u32, clean: &mut bool| -> u32 {
        if hostile && d.chance(40) {
            *clean = false;
            [0, end, u32::MAX][d.below(3) as usize]
        } else {
            lo + d.below(end - lo)
        }
    };
    let sets = |d: &mut Draw, n: usize, lo: u32, end: u32, clean: &mut bool| -> Vec<RoaringBitmap> {
        (0..n).map(|_| (0..d.below(4)).map(|_| value(d, lo, end, clean)).collect()).collect()
    };
    let mut region = scene.view_region;
    if hostile && d.chance(30) {
        clean = false;
        region.max.x += 1.0;
    }
    let header = DatabaseHeader {
        scene: scene.name.clone(),
        scene_hash: scene.content_hash().to_string(),
        params,
        region,
        source: SourceName::Ray,
        renders: d.below(1000) as u64,
        ids: crate::pvs::SetIds::Polygons,
    };
    let n_cells = params.cells.iter().product::<u32>() as usize;
    let n_patches = params.patches_per_cell();
    let cells: Vec<CellPvs> = (0..n_cells)
        .map(|_| {
            let samples = d.below(max_samples + 1);
            let mut renders = if samples == 0 { 0 } else { d.below(6 * samples + 1) };
            if hostile && d.chance(40) {
                clean = false;
                renders = 6 * samples + 1;
            }
            let (patches, beams) = if samples == 0 {
                (vec![RoaringBitmap::new(); n_patches], vec![RoaringBitmap::new(); n_patches])
            } else {
                let p = sets(&mut d, n_patches, 1, id_end, &mut clean);
                let b = if d.chance(4) { Vec::new() } else { sets(&mut d, n_patches, 0, beam_end, &mut clean) };
                (p, b)
            };
            CellPvs { samples, renders, patches, beams }
        })
        .collect();
    let per = layout.patches_per_half_box() as usize;
    let mirrors: Vec<MirrorPvs> = (0..scene.mirrors.len())
        .map(|_| {
            if d.chance(3) {
                return MirrorPvs::unbaked();
            }
            let samples = (0..per).map(|_| d.below(max_samples + 1)).collect();
            let sets = sets(&mut d, per * layout.cells_per_mirror() as usize, 1, id_end, &mut clean);
            MirrorPvs { baked: true, samples, sets }
        })
        .collect();
    let db = PvsDatabase { header, cells, mirrors };
    let path = Path::new("fuzz.pvs");
    let mut back = PvsDatabase::decode(&db.encode(), path).expect("a database built to the format decodes");
    assert_eq!(back, db, "decode(encode(db)) differs from db");
    let verdict = back.validate_for(scene, path);
    assert!(!clean || verdict.is_ok(), "an in-range database was refused: {verdict:?}");
    if verdict.is_ok() {
        // Half the accepted ones are served in draw clusters, as `bake` writes them: the
        // conversion keeps a valid database valid, and a cluster count that is not the scene's
        // is refused.
        if d.chance(2) {
            back = back.in_clusters(scene);
            let again = PvsDatabase::decode(&back.encode(), path).expect("a converted database decodes");
            assert_eq!(again, back, "decode(encode(db)) differs from db in clusters");
            again.validate_for(scene, path).expect("a converted database validates");
            let mut stale = again.clone();
            if let crate::pvs::SetIds::Clusters { clusters, .. } = &mut stale.header.ids {
                *clusters += 1;
            }
            assert!(stale.validate_for(scene, path).is_err(), "another cluster count was accepted");
        }
        let runtime = crate::walk::PvsRuntime::new(scene, back).expect("a validated database loads");
        for k in 0..4 {
            let r = scene.view_region;
            let mut f = || d.below(1001) as f32 / 1000.0;
            let eye = r.min + (r.max - r.min) * Vec3::new(f(), f(), f());
            let dir = [Vec3::NEG_Z, Vec3::X, Vec3::new(1.0, 0.3, 1.0), Vec3::NEG_X][k];
            let camera = crate::geometry::Camera {
                eye,
                target: eye + dir,
                up: Vec3::Y,
                vfov_deg: 60.0,
                width: 8,
                height: 8,
                near: scene.near,
            };
            let _ = runtime.lookup(scene, &camera);
        }
    }
}
