//! Map F on the analytic box-door scene, bake determinism, and GPU- against ray-sourced bakes.

mod common;

use glam::Vec3;
use mirrorvis::bake::{bake, RayIdSource, Skipped};
use mirrorvis::geometry::Rect3;
use mirrorvis::gpu::GpuContext;
use mirrorvis::gpu::IdPass;
use mirrorvis::ids::PolygonId;
use mirrorvis::pvs::mirrors::MirrorLayout;
use mirrorvis::pvs::{BakeParams, CellGrid, Preset, PvsDatabase};
use mirrorvis::tracer::{visible_from_region, Region, RegionQuery};

fn params(world: &mirrorvis::World) -> BakeParams {
    let b = world.scene.bake;
    BakeParams::preset(Preset::Fast, b.cells, b.face_grid, b.mirror_grid, b.patch_grid)
}

/// Every set of `a` beside the same set of `b`: F patches and beams, then G.
fn set_pairs<'a>(
    a: &'a PvsDatabase,
    b: &'a PvsDatabase,
) -> impl Iterator<Item = (&'a roaring::RoaringBitmap, &'a roaring::RoaringBitmap)> {
    let f = a
        .cells
        .iter()
        .zip(&b.cells)
        .flat_map(|(x, y)| x.patches.iter().zip(&y.patches).chain(x.beams.iter().zip(&y.beams)));
    f.chain(a.mirrors.iter().zip(&b.mirrors).flat_map(|(x, y)| x.sets.iter().zip(&y.sets)))
}

fn ray<'w>(w: &'w mirrorvis::World, p: &BakeParams) -> RayIdSource<'w> {
    RayIdSource::new(w, MirrorLayout::new(&w.scene, p.mirror_grid, p.patch_grid))
}

#[test]
fn box_door_cell_sees_room_b_through_the_door_and_nothing_provably_hidden() {
    let w = common::world("box-door");
    let p = params(&w);
    let (db, report) = bake(&w, &p, &mut ray(&w, &p), false).unwrap();
    assert!(report.skipped.contains(&Skipped::NoMirrors));
    let s = &w.scene;
    let object = |id: u32| s.objects[s.polygon_object[PolygonId(id).index()] as usize].clone();
    let grid = CellGrid::new(s.view_region, p.cells);
    for cell in 0..grid.cell_count() {
        let union = db.cells[cell].union();
        // Provably hidden from room A: room B's face of the divider.
        assert!(union.iter().all(|id| object(id) != "divider_b"), "cell {cell}");
        // What dense rays from the cell through the door see in room B is (nearly all) in F.
        let door = Rect3::new(Vec3::new(1.5, 0.0, 4.05), Vec3::X, Vec3::Y * 2.0);
        let vis = visible_from_region(
            &w,
            &RegionQuery {
                origins: Region::Box(grid.cell_bounds(cell)),
                target: door,
                rays: 20_000,
                seed: 3,
                beyond: None,
                free_origins: true,
            },
        );
        let (mut total, mut missed) = (0u32, 0u32);
        for (id, n) in &vis.hits {
            if object(id.0) == "b_walls" {
                total += n;
                if !union.contains(id.0) {
                    missed += n;
                }
            }
        }
        assert!(total > 10_000, "cell {cell}: {total}");
        // By weight: the chance that a random ray through the door sees a polygon F lacks.
        assert!((missed as f64) < 0.01 * total as f64, "cell {cell}: missed {missed} of {total}");
    }
}

#[test]
fn same_seed_same_file_and_a_different_seed_differs() {
    let w = common::world("two-mirrors");
    let p = params(&w);
    let (a, _) = bake(&w, &p, &mut ray(&w, &p), false).unwrap();
    let (b, _) = bake(&w, &p, &mut ray(&w, &p), false).unwrap();
    assert_eq!(a.encode(), b.encode());
    let (c, _) = bake(&w, &BakeParams { seed: 2, ..p }, &mut ray(&w, &p), false).unwrap();
    assert_ne!(a.encode(), c.encode());
    // And it reads back, checked against the scene hash.
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("t.pvs");
    a.write(&path).unwrap();
    assert_eq!(PvsDatabase::read(&path, w.scene.content_hash()).unwrap(), a);
    // So do the draw-cluster sets `bake` writes: same bytes from the same seed, read back
    // whole, and a set per patch that is the drawn clusters of the sampled one.
    let in_clusters = |d: &PvsDatabase| d.clone().in_clusters(&w.scene);
    assert_eq!(in_clusters(&a).encode(), in_clusters(&b).encode());
    in_clusters(&a).write(&path).unwrap();
    let back = PvsDatabase::read(&path, w.scene.content_hash()).unwrap();
    back.validate_for(&w.scene, &path).unwrap();
    assert_eq!(back, in_clusters(&a));
    let table = w.scene.clusters();
    for (sampled, drawn) in a.cells.iter().zip(&back.cells) {
        for (s, d) in sampled.patches.iter().zip(&drawn.patches) {
            let polygons = s.iter().filter(|&id| (id as usize) <= w.scene.polygon_count());
            assert!(polygons.map(|id| table.cluster_of(mirrorvis::ids::PolygonId(id))).all(|k| d.contains(k)));
        }
    }
}

#[test]
fn gpu_and_ray_bakes_agree() {
    for scene in ["box-door", "veach-ajar", "mirror-45", "two-mirrors"] {
        let w = common::world(scene);
        let mut p = params(&w);
        p.cells = [2, 1, 2];
        let (ray, _) = bake(&w, &p, &mut self::ray(&w, &p), false).unwrap();
        let mut gpu_source = IdPass::new(
            GpuContext::new().expect("a GPU adapter"),
            &w,
            &MirrorLayout::new(&w.scene, p.mirror_grid, p.patch_grid),
        )
        .unwrap();
        let (gpu, _) = bake(&w, &p, &mut gpu_source, false).unwrap();
        let (mut both, mut only_ray, mut only_gpu) = (0u64, 0u64, 0u64);
        {
            for (pa, pb) in set_pairs(&ray, &gpu) {
                both += (pa & pb).len();
                only_ray += (pa - pb).len();
                only_gpu += (pb - pa).len();
            }
        }
        let differ = (only_ray + only_gpu) as f64 / (both + only_ray + only_gpu) as f64;
        println!(
            "{scene}: patch entries in both {both}, ray only {only_ray}, gpu only {only_gpu}: {:.2} % differ",
            differ * 100.0
        );
        // Same eye points and resolution: the sets differ only by sub-pixel edge decisions.
        assert!(differ < 0.02, "{scene}: {differ}");
    }
}

#[test]
fn mirror_cells_replace_the_mirror_and_record_incident_beams() {
    let w = common::world("mirror-45");
    let p = params(&w);
    let layout = MirrorLayout::new(&w.scene, p.mirror_grid, p.patch_grid);
    let (db, report) = bake(&w, &p, &mut ray(&w, &p), false).unwrap();
    assert_eq!(report.mirrors_seen, vec!["mirror".to_string()]);
    assert!(report.incident_beams > 0);
    for (c, cell) in db.cells.iter().enumerate() {
        let union = cell.union();
        // The view region is in front of the mirror: it is seen as cells, never as polygon 1.
        assert!(!union.contains(1), "cell {c}");
        let cells_seen: Vec<_> = union.iter().filter_map(|id| layout.decode(id)).collect();
        assert!(cells_seen.len() > 10, "cell {c}: {}", cells_seen.len());
        // Every patch that sees a mirror cell has a beam for that cell, and only for cells it sees.
        for (patch, beams) in cell.patches.iter().zip(&cell.beams) {
            let seen: std::collections::BTreeSet<_> =
                patch.iter().filter_map(|id| layout.decode(id)).map(|m| (m.i, m.j)).collect();
            let beamed: std::collections::BTreeSet<_> =
                beams.iter().map(|b| layout.decode_beam(b).0).map(|m| (m.i, m.j)).collect();
            assert_eq!(seen, beamed, "cell {c}");
        }
    }
    // A database round trip keeps the beams.
    assert_eq!(PvsDatabase::decode(&db.encode(), std::path::Path::new("m.pvs")).unwrap(), db);
}

#[test]
fn map_g_holds_what_rays_see_through_each_mirror_cell() {
    use mirrorvis::tracer::{visible_from_region, Region, RegionQuery};
    for scene in ["mirror-45", "two-mirrors"] {
        let w = common::world(scene);
        let p = params(&w);
        let layout = MirrorLayout::new(&w.scene, p.mirror_grid, p.patch_grid);
        let (db, _) = bake(&w, &p, &mut ray(&w, &p), false).unwrap();
        let (mut total, mut missed) = (0u64, 0u64);
        for (m, g) in db.mirrors.iter().enumerate() {
            assert!(g.baked, "{scene}: mirror {m} is seen, so G is baked");
            let mirror = &w.scene.mirrors[m];
            // A seeded sample of (back patch, mirror cell) beams, each with dense random rays.
            let mut rng = mirrorvis::util::Rng::new(5 + m as u64);
            for _ in 0..40 {
                let patch = rng.below(layout.patches_per_half_box());
                let (i, j) = (rng.below(layout.mirror_grid), rng.below(layout.mirror_grid));
                let cell = mirror.rect.sub_rect(i, j, layout.mirror_grid, layout.mirror_grid);
                let q = RegionQuery {
                    origins: Region::Rect(layout.back_patch_rect(mirror, patch)),
                    target: cell,
                    rays: 2000,
                    seed: rng.next_u32() as u64,
                    beyond: Some((mirror.plane, m as u32)),
                    free_origins: false,
                };
                let vis = visible_from_region(&w, &q);
                let set = g.set(&layout, patch, i, j);
                for (id, n) in &vis.hits {
                    // The ray source shows other mirrors as mirror cells: compare polygons only.
                    if w.scene.mirror_of(*id).is_some() {
                        continue;
                    }
                    total += *n as u64;
                    if !set.contains(id.0) {
                        missed += *n as u64;
                    }
                }
            }
        }
        let rate = missed as f64 / total.max(1) as f64;
        println!("{scene}: G miss rate by weight {rate:.4} over {total} ray hits");
        assert!(total > 1000 && rate < 0.02, "{scene}: {rate} of {total}");
    }
    // Mirrors that face each other see each other in G: two-mirrors' G of mirror a holds cells of b.
    let w = common::world("two-mirrors");
    let p = params(&w);
    let layout = MirrorLayout::new(&w.scene, p.mirror_grid, p.patch_grid);
    let (db, _) = bake(&w, &p, &mut ray(&w, &p), false).unwrap();
    let sees_b =
        db.mirrors[0].sets.iter().flat_map(|s| s.iter()).filter_map(|id| layout.decode(id)).any(|c| c.mirror == 1);
    assert!(sees_b);
}

#[test]
fn the_mirror_budget_caps_every_back_patch_of_every_seen_mirror() {
    // Two mirrors, both seen: a budget of 4 eye points per back patch of the two caps each
    // patch at the fast preset's minimum of 4; without it they take up to mirror_samples.
    let w = common::world("two-mirrors");
    let layout = MirrorLayout::new(&w.scene, params(&w).mirror_grid, params(&w).patch_grid);
    let back_patches = 2 * layout.patches_per_half_box();
    let free = BakeParams { mirror_samples: 12, ..params(&w) };
    let capped = BakeParams { mirror_budget: 4 * back_patches, ..free };
    assert_eq!(capped.back_patch_max_samples(back_patches as usize), capped.min_samples);
    let most = |p: &BakeParams| {
        let (db, _) = bake(&w, p, &mut ray(&w, p), false).unwrap();
        assert!(db.mirrors.iter().all(|g| g.baked));
        db.mirrors.iter().flat_map(|g| g.samples.iter().copied()).max().unwrap()
    };
    assert_eq!(most(&capped), capped.min_samples);
    assert!(most(&free) > capped.min_samples, "without the budget some back patch takes more");
}

#[test]
fn unwalkable_cells_are_not_sampled_and_are_reported() {
    let text = std::fs::read_to_string(common::manifest("box-door")).unwrap();
    // Mark room A's far half (z > 2) unwalkable: two of the four cells.
    let text = text.replace("[bake]\n", "[bake]\nunwalkable = [{ min = [0, 0, 2.0], max = [4, 3, 4] }]\n");
    let (_d, path) = common::temp_scene(&text, &[]);
    let w = mirrorvis::World::load(&path, &common::no_cache()).unwrap();
    assert_eq!(w.scene.unwalkable.len(), 1);
    let p = params(&w);
    let (db, report) = bake(&w, &p, &mut ray(&w, &p), false).unwrap();
    let baked: Vec<bool> = db.cells.iter().map(|c| c.is_baked()).collect();
    assert_eq!(baked.iter().filter(|b| !**b).count(), 2, "{baked:?}");
    assert!(db.cells.iter().filter(|c| !c.is_baked()).all(|c| c.union().is_empty() && c.renders == 0));
    assert!(report.skipped.contains(&Skipped::UnwalkableCells { cells: 2 }), "{:?}", report.skipped);
    assert_ne!(w.scene.content_hash(), common::world("box-door").scene.content_hash());
}

#[test]
fn cells_inside_solid_geometry_are_skipped_and_reported() {
    // box-door with the view region inside the divider slab (z ∈ [4, 4.1]), plus one cell in
    // room A: the slab cell has no free space, the room cell is baked.
    let manifest = std::fs::read_to_string(common::manifest("box-door")).unwrap();
    let manifest = manifest
        .replace("min = [0.5, 1.0, 0.5]", "min = [0.2, 1.0, 4.02]")
        .replace("max = [3.5, 1.8, 3.5]", "max = [1.2, 1.8, 4.08]")
        .replace("cells = [2, 1, 2]", "cells = [1, 1, 1]");
    let (_dir, path) = common::temp_scene(&manifest, &[]);
    let w = mirrorvis::World::load(&path, &common::no_cache()).unwrap();
    let p = params(&w);
    let (db, report) = bake(&w, &p, &mut ray(&w, &p), false).unwrap();
    assert!(!db.cells[0].is_baked());
    assert!(report.skipped.contains(&Skipped::SolidCells { cells: 1 }), "{:?}", report.skipped);
    // The room itself has free space everywhere: nothing skipped, no eye point rejected.
    let w = common::world("box-door");
    let p = params(&w);
    let (db, report) = bake(&w, &p, &mut ray(&w, &p), false).unwrap();
    assert!(db.cells.iter().all(|c| c.is_baked()));
    assert!(
        !report.skipped.iter().any(|s| matches!(s, Skipped::SolidCells { .. } | Skipped::SolidEyePoints { .. })),
        "{:?}",
        report.skipped
    );
}

mod properties {
    use super::*;
    use mirrorvis::bake::{bake_cell, EyePoints, IdSource};
    use mirrorvis::geometry::OffAxisFrustum;
    use mirrorvis::pvs::FACES;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(12))]

        /// More eye points never shrink a set (the sequence is a prefix of itself).
        #[test]
        fn pvs_is_monotone_in_samples(cell in 0usize..8, n in 1u32..6, extra in 1u32..6) {
            let w = common::world("two-mirrors");
            let mut p = params(&w);
            let grid = CellGrid::new(w.scene.view_region, p.cells);
            let layout = MirrorLayout::new(&w.scene, p.mirror_grid, p.patch_grid);
            let mut src = ray(&w, &p);
            let at = |p: &mut BakeParams, k: u32, src: &mut RayIdSource| {
                p.min_samples = k;
                p.max_samples = k;
                bake_cell(src, &w, &layout, &grid, cell, p, None).unwrap().pvs
            };
            let few = at(&mut p, n, &mut src);
            let more = at(&mut p, n + extra, &mut src);
            prop_assert_eq!(few.samples, n);
            for (a, b) in few.patches.iter().zip(&more.patches) {
                prop_assert!(a.is_subset(b));
            }
            for (a, b) in few.beams.iter().zip(&more.beams) {
                prop_assert!(a.is_subset(b));
            }
        }
    }

    /// Re-rendering the faces from any sampled eye point shows only ids that F holds for the
    /// patch each pixel belongs to: the union over patches covers the per-pixel visible sets.
    #[test]
    fn per_pixel_sets_of_sampled_eyes_are_in_their_patches() {
        let w = common::world("two-mirrors");
        let mut p = params(&w);
        // Every face rendered from every eye point (a converged face is no longer rendered).
        (p.min_samples, p.max_samples) = (6, 6);
        // With each eye point's texel jitter: the re-renders below sample the same points.
        p.jitter = true;
        let grid = CellGrid::new(w.scene.view_region, p.cells);
        let layout = MirrorLayout::new(&w.scene, p.mirror_grid, p.patch_grid);
        let mut src = ray(&w, &p);
        let (g, s) = (p.face_grid, p.face_res / p.face_grid);
        for cell in 0..grid.cell_count() {
            let baked = bake_cell(&mut src, &w, &layout, &grid, cell, &p, None).unwrap().pvs;
            let vbox = grid.view_box(cell, p.box_scale);
            let eyes: Vec<Vec3> = EyePoints::new(&w, &grid, cell, &p).take(baked.samples as usize).collect();
            assert_eq!(eyes.len() as u32, baked.samples);
            for (k, eye) in eyes.into_iter().enumerate() {
                let jitter = mirrorvis::bake::direct::texel_jitter(&p, cell as u64, k as u32);
                let frusta: Vec<OffAxisFrustum> = FACES
                    .iter()
                    .map(|f| {
                        let mut fr = OffAxisFrustum {
                            eye,
                            rect: f.rect(&vbox),
                            width: p.face_res,
                            height: p.face_res,
                            near: 0.0,
                            jitter,
                        };
                        fr.near = w.scene.near.min(fr.plane_distance() * 0.5);
                        fr
                    })
                    .collect();
                for (f, img) in src.render_batch(&frusta).unwrap().iter().enumerate() {
                    for (px, &id) in img.iter().enumerate().filter(|(_, id)| **id != 0) {
                        let (x, y) = (px as u32 % p.face_res, px as u32 / p.face_res);
                        let patch = f * (g * g) as usize + ((y / s) * g + x / s) as usize;
                        assert!(
                            baked.patches[patch].contains(id),
                            "cell {cell} face {f} pixel ({x}, {y}): id {id} not in patch {patch}"
                        );
                    }
                }
            }
        }
    }
}

/// Global sampling (`bake::global`), line samples (`bake::lines`) and patch-border dilation
/// only grow the sets of F (patches and incident beams) and G: with convergence out of the way
/// the same eye points come before them, so every set holds what it held without the option
/// and some hold more, on both scenes; and none brings in box-door's divider face (room B's
/// side), which no point of the view region sees.
#[test]
fn sampling_options_only_add_and_add_nothing_provably_hidden() {
    for scene in ["box-door", "two-mirrors"] {
        let w = common::world(scene);
        // Every face and back patch takes all its eye points: what they add cannot stop one early.
        let p = BakeParams { min_samples: params(&w).max_samples, ..params(&w) };
        let (plain, _) = bake(&w, &p, &mut ray(&w, &p), false).unwrap();
        for (what, grown) in [
            ("global sampling", BakeParams { global_sampling: true, ..p }),
            ("line samples", BakeParams { line_rays: 16, ..p }),
            ("dilation", BakeParams { dilate: true, ..p }),
        ] {
            let (db, _) = bake(&w, &grown, &mut ray(&w, &grown), false).unwrap();
            let (mut held, mut added) = (0u64, 0u64);
            for (sa, sb) in set_pairs(&plain, &db) {
                assert!(sa.is_subset(sb), "{scene}, {what}: a set lost entries");
                held += sa.len();
                added += sb.len() - sa.len();
            }
            println!("{scene}: {what} added {added} entries to {held}");
            assert!(added > 0, "{scene}: {what} added nothing");
            if scene == "box-door" {
                let s = &w.scene;
                let object = |id: u32| s.objects[s.polygon_object[PolygonId(id).index()] as usize].clone();
                for (cell, c) in db.cells.iter().enumerate() {
                    assert!(c.union().iter().all(|id| object(id) != "divider_b"), "{what}: cell {cell}");
                }
            }
        }
    }
}
