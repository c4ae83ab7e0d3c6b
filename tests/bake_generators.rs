//! Each of the bake's sampling strategies alone (the others off through `BakeParams`), against
//! a reference computed here from docs/METHOD.md's definitions, the scene and the tracer's BVH:
//! eye renders, texel jitter, sub-texel refinement and patch-border dilation (F and G), global
//! sampling, and line samples (F and G). Every strategy records through its own code path, so a
//! bug in one is hidden from tests that only look at a whole accurate bake (issue 22, item 6).
//!
//! What the references take from the crate is what defines the images and the numbering, each
//! pinned by tests of its own: the off-axis frustum's pixel rays, the eye-point sequences, the
//! view-box patch rectangles, `MirrorLayout::exit_patch` / `beam_code` (pinned against a
//! computation by hand in `pvs::sets`' tests) and `g_set_index`.

mod common;

use glam::{DVec3, Vec2, Vec3};
use mirrorvis::bake::direct::texel_jitter;
use mirrorvis::bake::global::sampled;
use mirrorvis::bake::lines::{sample_cell, sample_mirror};
use mirrorvis::bake::reflected::BackPatchEyes;
use mirrorvis::bake::{bake_cell, bake_mirror, bake_with, EyePoints, RayIdSource, SourceChoice};
use mirrorvis::geometry::{Aabb, OffAxisFrustum, Ray, Rect3};
use mirrorvis::pvs::cells::{exit_patch, patch_rect};
use mirrorvis::pvs::{BakeParams, CellGrid, CellPvs, MirrorLayout, MirrorPvs, Preset, FACES};
use mirrorvis::scene::NO_MIRROR;
use mirrorvis::tracer::inside_solid;
use mirrorvis::tracer::region::beyond_plane_tmin;
use mirrorvis::World;
use roaring::RoaringBitmap;

struct Setup {
    w: World,
    p: BakeParams,
    grid: CellGrid,
    layout: MirrorLayout,
    /// The folder of a scene written for the test, kept while it is used.
    _dir: Option<tempfile::TempDir>,
}

/// A small bake of `scene`: the manifest's cells, 4 × 4 patches of 4 × 4 texels per face,
/// 4 × 4 mirror cells, 2 × 2 patches per half-box face, and exactly 6 eye points per cell and
/// back patch (two batches of the bake's 4), so that every face and back patch is rendered
/// from every eye point. Every strategy of METHOD.md §8 off (the paper preset).
fn setup(scene: &str) -> Setup {
    setup_world(common::world(scene), None)
}

/// The mirror Cornell box on 3 × 2 × 3 cells: five mirrors that see each other, and two boxes
/// inside the view region, so that rays end inside it (and eye points fall in solid geometry).
fn cornell() -> Setup {
    let mut s = setup("CornellBox-Mirror");
    s.p.cells = [3, 2, 3];
    s.grid = CellGrid::new(s.w.scene.view_region, s.p.cells);
    s
}

/// The scenes every F test runs on.
fn f_scenes() -> [Setup; 3] {
    [setup("two-mirrors"), setup("mirror-45"), cornell()]
}

fn setup_world(w: World, dir: Option<tempfile::TempDir>) -> Setup {
    let mut p = BakeParams::preset(Preset::Paper, w.scene.bake.cells, 4, 4, 2);
    p.face_res = 16;
    (p.min_samples, p.max_samples) = (6, 6);
    let grid = CellGrid::new(w.scene.view_region, p.cells);
    let layout = MirrorLayout::new(&w.scene, p.mirror_grid, p.patch_grid);
    Setup { w, p, grid, layout, _dir: dir }
}

/// box-door's room A with a mirror quad turned 60° about the vertical, 0.3 from the wall z = 0,
/// which crosses the mirror's plane (tests/pipeline_stress.rs's case): some of G's eye points and
/// line-sample origins on the back patches lie behind that wall, so what counts is only what lies
/// beyond the mirror plane.
fn crossing_mirror() -> Setup {
    let (s, c) = 60f32.to_radians().sin_cos();
    let (centre, u, v) = (Vec3::new(2.0, 1.5, 0.3), Vec3::new(c, 0.0, s) * 0.5, Vec3::Y * 0.5);
    let quad: Vec<String> = [centre - u - v, centre + u - v, centre + u + v, centre - u + v]
        .map(|p| format!("[{}, {}, {}]", p.x, p.y, p.z))
        .to_vec();
    let text = std::fs::read_to_string(common::manifest("box-door")).unwrap().replacen(
        "[[lights]]",
        &format!("[[mirrors]]\nname = \"crossing\"\nreflectance = 0.8\nquad = [{}]\n\n[[lights]]", quad.join(", ")),
        1,
    );
    let (dir, path) = common::temp_scene(&text, &[]);
    let w = World::load(&path, &common::no_cache()).unwrap();
    setup_world(w, Some(dir))
}

/// What an ID image shows along `ray` from `tmin` with mirror `skip` left out (METHOD.md §3):
/// the first polygon hit, or for a mirror polygon hit from its front side the id of the mirror
/// cell the hit projects into (clamped); 0 for nothing.
fn seen(s: &Setup, skip: u32, ray: &Ray, tmin: f32) -> u32 {
    let Some(h) = s.w.bvh.closest_hit(ray.origin, ray.dir, tmin, f32::INFINITY, skip) else { return 0 };
    let scene = &s.w.scene;
    match scene.mirror_of(h.polygon) {
        Some(m) if ray.dir.dot(scene.mirrors[m].plane.normal) < 0.0 => {
            let st = scene.mirrors[m].rect.param_of(ray.origin + ray.dir * h.t);
            let nq = s.layout.mirror_grid;
            let c = |v: f32| ((v * nq as f32).floor() as i64).clamp(0, nq as i64 - 1) as u32;
            s.layout.base_id + m as u32 * nq * nq + c(st.y) * nq + c(st.x)
        }
        _ => h.polygon.0,
    }
}

/// The incident beam (METHOD.md §4) that `id`, seen along `ray`, adds: for a mirror cell, the
/// cell and the front patch where the line from the ray's hit on the mirror plane back through
/// its origin leaves the half-box; None for a polygon.
fn beam(s: &Setup, id: u32, ray: &Ray) -> Option<u32> {
    let c = s.layout.decode(id)?;
    let mirror = &s.w.scene.mirrors[c.mirror as usize];
    let t = mirror.plane.intersect_ray(ray.origin, ray.dir)?;
    let front = s.layout.exit_patch(mirror, ray.origin + ray.dir * t, ray.origin)?;
    Some(s.layout.beam_code(c, front))
}

/// The ID image of `fr` (row-major from the top row), one ray per pixel sample point.
fn image(s: &Setup, fr: &OffAxisFrustum, skip: u32) -> Vec<u32> {
    (0..fr.width * fr.height)
        .map(|i| {
            let r = fr.pixel_ray(i % fr.width, i / fr.width);
            seen(s, skip, &r, fr.near_t(&r))
        })
        .collect()
}

/// What one render records (METHOD.md §2, §8): every texel's id with its own ray, and with
/// `refine_rays` = k the k × k sub-texel rays (at the centres of a k × k split) of each texel
/// whose id differs from a 4-neighbour's, each id other than the texel's own and the background
/// once per texel, with the first ray that saw it. As (texel x, texel y, id, ray).
fn texel_samples(s: &Setup, fr: &OffAxisFrustum, img: &[u32], skip: u32) -> Vec<(u32, u32, u32, Ray)> {
    let (w, h) = (fr.width, fr.height);
    let at = |x: u32, y: u32| img[(y * w + x) as usize];
    let mut out: Vec<(u32, u32, u32, Ray)> = Vec::new();
    for y in 0..h {
        for x in 0..w {
            if at(x, y) != 0 {
                out.push((x, y, at(x, y), fr.pixel_ray(x, y)));
            }
        }
    }
    let k = s.p.refine_rays;
    if k < 2 {
        return out;
    }
    for y in 0..h {
        for x in 0..w {
            let id = at(x, y);
            let edge = (x > 0 && at(x - 1, y) != id)
                || (x + 1 < w && at(x + 1, y) != id)
                || (y > 0 && at(x, y - 1) != id)
                || (y + 1 < h && at(x, y + 1) != id);
            if !edge {
                continue;
            }
            let mut found: Vec<u32> = Vec::new();
            for j in 0..k {
                for i in 0..k {
                    let ray = fr.ray_at(Vec2::new(
                        x as f32 + (i as f32 + 0.5) / k as f32,
                        y as f32 + (j as f32 + 0.5) / k as f32,
                    ));
                    let sub = seen(s, skip, &ray, fr.near_t(&ray));
                    if sub != 0 && sub != id && !found.contains(&sub) {
                        found.push(sub);
                        out.push((x, y, sub, ray));
                    }
                }
            }
        }
    }
    out
}

/// The texel blocks (block x, block y) of `px` × `px` texels whose sets a sample in texel
/// (x, y) of a `res` × `res` image joins: its own, and with dilation every block one of its 8
/// neighbours lies in (an id seen next to a block border joins the set across it).
fn blocks(x: u32, y: u32, res: u32, px: u32, dilate: bool) -> Vec<(u32, u32)> {
    let mut out = vec![(x / px, y / px)];
    if dilate {
        for ny in y.saturating_sub(1)..=(y + 1).min(res - 1) {
            for nx in x.saturating_sub(1)..=(x + 1).min(res - 1) {
                if !out.contains(&(nx / px, ny / px)) {
                    out.push((nx / px, ny / px));
                }
            }
        }
    }
    out
}

/// A cell's sets of map F and its incident beams, per face patch.
#[derive(Clone, Debug, PartialEq)]
struct Sets {
    patches: Vec<RoaringBitmap>,
    beams: Vec<RoaringBitmap>,
}

impl Sets {
    fn empty(s: &Setup) -> Sets {
        let n = s.p.patches_per_cell();
        Sets { patches: vec![RoaringBitmap::new(); n], beams: vec![RoaringBitmap::new(); n] }
    }

    fn of(pvs: &CellPvs) -> Sets {
        Sets { patches: pvs.patches.clone(), beams: pvs.beams.clone() }
    }

    fn add(&mut self, patch: usize, id: u32, beam: Option<u32>) {
        self.patches[patch].insert(id);
        if let Some(b) = beam {
            self.beams[patch].insert(b);
        }
    }

    fn entries(&self) -> u64 {
        self.patches.iter().chain(&self.beams).map(|b| b.len()).sum()
    }
}

/// Fails with the first set where `got` and `want` differ, and what each lacks.
fn assert_same(got: &[RoaringBitmap], want: &[RoaringBitmap], what: &str) {
    assert_eq!(got.len(), want.len(), "{what}: set count");
    for (k, (g, w)) in got.iter().zip(want).enumerate() {
        assert!(g == w, "{what}, set {k}: baked lacks {:?}, reference lacks {:?}", w - g, g - w);
    }
}

/// The frustum of face `rect` from `eye`: near plane at min(scene near, half the distance to
/// the face plane), METHOD.md §2.
fn face_frustum(s: &Setup, eye: Vec3, rect: Rect3, jitter: Vec2) -> OffAxisFrustum {
    let res = s.p.face_res;
    let mut fr = OffAxisFrustum { eye, rect, width: res, height: res, near: 0.0, jitter };
    fr.near = s.w.scene.near.min(fr.plane_distance() * 0.5);
    fr
}

/// F of `cell` from its eye renders: every face image from every eye point (with its texel
/// jitter), what `texel_samples` finds in it joining the patches of `blocks`, mirror cells with
/// their beams.
fn reference_f(s: &Setup, cell: usize) -> Sets {
    let (res, g) = (s.p.face_res, s.p.face_grid);
    let px = res / g;
    let vbox = s.grid.view_box(cell, s.p.box_scale);
    let mut out = Sets::empty(s);
    let eyes: Vec<Vec3> = EyePoints::new(&s.w, &s.grid, cell, &s.p).take(s.p.max_samples as usize).collect();
    assert_eq!(eyes.len() as u32, s.p.max_samples);
    for (k, &eye) in eyes.iter().enumerate() {
        let jitter = texel_jitter(&s.p, cell as u64, k as u32);
        for (f, face) in FACES.iter().enumerate() {
            let fr = face_frustum(s, eye, face.rect(&vbox), jitter);
            let img = image(s, &fr, NO_MIRROR);
            for (x, y, id, ray) in texel_samples(s, &fr, &img, NO_MIRROR) {
                for (bx, by) in blocks(x, y, res, px, s.p.dilate) {
                    out.add(f * (g * g) as usize + (by * g + bx) as usize, id, beam(s, id, &ray));
                }
            }
        }
    }
    out
}

/// Bakes every cell's F alone and compares it with [`reference_f`]; returns the references.
fn check_f(s: &Setup, what: &str) -> Vec<Sets> {
    let mut src = RayIdSource::new(&s.w, s.layout);
    (0..s.grid.cell_count())
        .map(|cell| {
            let baked = bake_cell(&mut src, &s.w, &s.layout, &s.grid, cell, &s.p, None).unwrap().pvs;
            assert_eq!(baked.samples, s.p.max_samples);
            let want = reference_f(s, cell);
            let what = format!("{} {what}, cell {cell}", s.w.scene.name);
            assert_same(&baked.patches, &want.patches, &format!("{what}: patches"));
            assert_same(&baked.beams, &want.beams, &format!("{what}: beams"));
            want
        })
        .collect()
}

fn entries(sets: &[Sets]) -> u64 {
    sets.iter().map(Sets::entries).sum()
}

fn beams(sets: &[Sets]) -> u64 {
    sets.iter().flat_map(|s| &s.beams).map(|b| b.len()).sum()
}

/// Eye renders alone, and with texel jitter: each texel's id joins exactly its own block's
/// patch, a mirror cell with the beam of the texel's ray.
#[test]
fn eye_renders_record_each_texel_in_its_patch_with_its_beam() {
    for mut s in f_scenes() {
        let scene = s.w.scene.name.clone();
        let plain = check_f(&s, "eye renders");
        assert!(beams(&plain) > 100, "{scene}: mirror cells are seen with beams: {}", beams(&plain));
        s.p.jitter = true;
        let jittered = check_f(&s, "jittered eye renders");
        assert_ne!(plain, jittered, "{scene}: the jitter moves some sample onto another id or beam");
    }
}

/// Sub-texel refinement alone: the texel rays' sets plus the new ids of the k × k rays in every
/// texel beside an id change, with the beams of the rays that found them.
#[test]
fn refinement_adds_what_the_sub_texel_rays_of_edge_texels_see() {
    for mut s in f_scenes() {
        let scene = s.w.scene.name.clone();
        let plain: u64 = (0..s.grid.cell_count()).map(|c| reference_f(&s, c).entries()).sum();
        s.p.refine_rays = 3;
        let refined = entries(&check_f(&s, "refinement"));
        assert!(refined > plain, "{scene}: refinement added nothing ({plain} → {refined})");
    }
}

/// Patch-border dilation alone: a texel's id joins its own patch and the patches its 8
/// neighbours lie in, with its own ray's beam.
#[test]
fn dilation_adds_each_texel_to_the_patches_across_the_borders_it_touches() {
    for mut s in f_scenes() {
        let scene = s.w.scene.name.clone();
        let plain: u64 = (0..s.grid.cell_count()).map(|c| reference_f(&s, c).entries()).sum();
        s.p.dilate = true;
        let dilated = entries(&check_f(&s, "dilation"));
        assert!(dilated > plain, "{scene}: dilation added nothing ({plain} → {dilated})");
    }
}

/// Within this share of a rectangle's side from its border (or of a cell's size from its
/// faces), rounding may decide either way: such answers are allowed, not required.
const TOL: f64 = 1e-4;

/// Which of `rects` the ray `o + s·d` (s > 0) crosses: the one it crosses at least [`TOL`]
/// inside if no other is within [`TOL`] (what must be recorded), and every one it crosses
/// within [`TOL`] (what may be).
fn crossed(rects: impl Iterator<Item = (u32, Rect3)>, o: DVec3, d: DVec3) -> (Option<u32>, Vec<u32>) {
    let (mut sure, mut near) = (None, Vec::new());
    for (k, r) in rects {
        let (ro, u, v) = (r.origin.as_dvec3(), r.u.as_dvec3(), r.v.as_dvec3());
        let n = u.cross(v);
        let s = (ro - o).dot(n) / d.dot(n);
        if !(s.is_finite() && s > 0.0) {
            continue;
        }
        let q = o + d * s - ro;
        let (a, b) = (q.dot(u) / u.length_squared(), q.dot(v) / v.length_squared());
        let within = |c: f64, tol: f64| (-tol..=1.0 + tol).contains(&c);
        if within(a, TOL) && within(b, TOL) {
            near.push(k);
            if within(a, -TOL) && within(b, -TOL) {
                sure = Some(k);
            }
        }
    }
    (sure.filter(|_| near.len() == 1), near)
}

/// The parameter interval of the line `o + t·d` inside `b` grown by `grow` × its size.
fn span(b: &Aabb, grow: f64, o: DVec3, d: DVec3) -> Option<(f64, f64)> {
    let (lo, hi) = (b.min.as_dvec3(), b.max.as_dvec3());
    let g = (hi - lo) * grow;
    let (mut t0, mut t1) = (f64::NEG_INFINITY, f64::INFINITY);
    for a in 0..3 {
        if d[a] == 0.0 {
            if o[a] < lo[a] - g[a] || o[a] > hi[a] + g[a] {
                return None;
            }
            continue;
        }
        let (ta, tb) = ((lo[a] - g[a] - o[a]) / d[a], (hi[a] + g[a] - o[a]) / d[a]);
        (t0, t1) = (t0.max(ta.min(tb)), t1.min(ta.max(tb)));
    }
    (t0 < t1).then_some((t0, t1))
}

/// Global sampling alone (METHOD.md §8): one texel ray in 16 of every cell's renders is also a
/// sample of every other cell it crosses before its hit, joining the patch through which its
/// line leaves that cell's view box, a mirror cell with the beam of its line. Against the bake
/// without it: every crossing the reference is sure of is in the merged sets, and everything
/// global sampling added is allowed by some sampled ray.
#[test]
fn global_samples_join_every_cell_their_ray_crosses_with_its_patch_and_beam() {
    for mut s in f_scenes() {
        let scene = s.w.scene.name.clone();
        let (plain, _) = bake_with(&s.w, &s.p, SourceChoice::Ray, false).unwrap();
        s.p.global_sampling = true;
        let (db, _) = bake_with(&s.w, &s.p, SourceChoice::Ray, false).unwrap();
        let cells = s.grid.cell_count();
        let (mut must, mut may) = (vec![Sets::empty(&s); cells], vec![Sets::empty(&s); cells]);
        let g = s.p.face_grid;
        let mut samples = 0;
        for own in 0..cells {
            let vbox = s.grid.view_box(own, s.p.box_scale);
            for (k, eye) in EyePoints::new(&s.w, &s.grid, own, &s.p).take(s.p.max_samples as usize).enumerate() {
                for (f, face) in FACES.iter().enumerate() {
                    let fr = face_frustum(&s, eye, face.rect(&vbox), Vec2::ZERO);
                    // The bake picks its sample texels by pixel index and the cell's render count
                    // (every face of every eye point is rendered here, in order).
                    let salt = ((6 * k + f + 1) as u64) << 24;
                    for (px, &id) in image(&s, &fr, NO_MIRROR).iter().enumerate() {
                        if id == 0 || !sampled(px as u64 ^ salt) {
                            continue;
                        }
                        samples += 1;
                        let ray = fr.pixel_ray(px as u32 % s.p.face_res, px as u32 / s.p.face_res);
                        let tmin = fr.near_t(&ray) as f64;
                        let hit = s.w.bvh.closest_hit(ray.origin, ray.dir, tmin as f32, f32::INFINITY, NO_MIRROR);
                        let t_hit = hit.expect("the texel's id was hit").t as f64;
                        let (o, d) = (ray.origin.as_dvec3(), ray.dir.as_dvec3());
                        // The beam: the front patch the line crosses back from its hit on the mirror.
                        let front = s.layout.decode(id).map(|c| {
                            let m = &s.w.scene.mirrors[c.mirror as usize];
                            let (n, q) = (m.plane.normal.as_dvec3(), m.plane.point.as_dvec3());
                            let x = o + d * ((q - o).dot(n) / d.dot(n));
                            let fronts = (0..s.layout.patches_per_half_box()).map(|p| {
                                let b = s.layout.back_patch_rect(m, p);
                                (
                                    p,
                                    Rect3::new(
                                        m.plane.reflect_point(b.origin),
                                        m.plane.reflect_dir(b.u),
                                        m.plane.reflect_dir(b.v),
                                    ),
                                )
                            });
                            let (sure, near) = crossed(fronts, x, -d);
                            let code = |p: u32| s.layout.beam_code(c, p);
                            (sure.map(code), near.into_iter().map(code).collect::<Vec<_>>())
                        });
                        for c in (0..cells).filter(|&c| c != own) {
                            let b = s.grid.cell_bounds(c);
                            let Some((a0, a1)) = span(&b, TOL, o, d) else { continue };
                            let (a0, a1) = (a0.max(tmin - 1e-6), a1.min(t_hit));
                            if a0 >= a1 {
                                continue;
                            }
                            let vb = s.grid.view_box(c, s.p.box_scale);
                            let rects = (0..6 * g * g).map(|p| (p, patch_rect(&vb, g, p)));
                            let (sure, near) = crossed(rects, o + d * (0.5 * (a0 + a1)), d);
                            for &p in &near {
                                may[c].patches[p as usize].insert(id);
                                for &code in front.iter().flat_map(|f| &f.1) {
                                    may[c].beams[p as usize].insert(code);
                                }
                            }
                            // Sure: the ray runs inside the shrunk cell before its hit.
                            let inside = span(&b, -1e-3, o, d)
                                .is_some_and(|(b0, b1)| b0.max(tmin + 1e-6) < b1.min(t_hit * (1.0 - 1e-3)));
                            if let (true, Some(p)) = (inside, sure) {
                                let beam = match &front {
                                    Some((Some(code), _)) => Some(*code),
                                    _ => None,
                                };
                                must[c].add(p as usize, id, beam);
                            }
                        }
                    }
                }
            }
        }
        let (mut required, mut added) = (0u64, 0u64);
        for c in 0..cells {
            let (got, before) = (Sets::of(&db.cells[c]), Sets::of(&plain.cells[c]));
            let pairs = got.patches.iter().zip(&before.patches).zip(must[c].patches.iter().zip(&may[c].patches));
            let beam_pairs = got.beams.iter().zip(&before.beams).zip(must[c].beams.iter().zip(&may[c].beams));
            for (kind, list) in [("patch", pairs.collect::<Vec<_>>()), ("beam", beam_pairs.collect())] {
                for (k, ((got, before), (must, may))) in list.into_iter().enumerate() {
                    assert!(before.is_subset(got), "{scene} cell {c} {kind} {k}: global sampling lost entries");
                    assert!(must.is_subset(got), "{scene} cell {c} {kind} {k}: lacks {:?}", must - got);
                    let new = got - before;
                    assert!(new.is_subset(may), "{scene} cell {c} {kind} {k}: no sample allows {:?}", &new - may);
                    (required, added) = (required + must.len(), added + new.len());
                }
            }
        }
        let beams_required: u64 = must.iter().flat_map(|m| &m.beams).map(|b| b.len()).sum();
        println!("{scene}: {samples} samples, {required} entries required, {added} added");
        assert!(added > 0 && required > 40 && beams_required > 10, "{scene}: {required} ({beams_required} beams)");
    }
}

/// Line samples of cell `cell` on top of `before`, checked: each ray handed on (every new find
/// among them) is a first hit from a free point of the cell, and the sets grow by exactly the
/// records of those rays, each in the patch its line leaves the view box through (with a mirror
/// cell's beam). Returns the grown sets.
fn checked_line_samples(s: &Setup, cell: usize, before: &CellPvs) -> CellPvs {
    let what = format!("{} cell {cell}", s.w.scene.name);
    let g = s.p.face_grid;
    let (b, vbox) = (s.grid.cell_bounds(cell), s.grid.view_box(cell, s.p.box_scale));
    let mut after = before.clone();
    let spread = sample_cell(&s.w, &s.layout, &s.grid, cell, &s.p, &mut after);
    let mut want = Sets::of(before);
    for r in &spread {
        let (o, d) = (r.ray.origin, r.ray.dir);
        assert!(b.contains(o) && !inside_solid(&s.w, o), "{what}: origin {o} not a free point of the cell");
        assert!(r.tmin == 0.0 && (d.length() - 1.0).abs() < 1e-5, "{what}: {r:?}");
        assert_eq!(r.id, seen(s, NO_MIRROR, &r.ray, 0.0), "{what}: not the first hit of {r:?}");
        let patch = exit_patch(&s.p, &vbox, o, d).unwrap();
        let rects = (0..6 * g * g).map(|p| (p, patch_rect(&vbox, g, p)));
        let (_, near) = crossed(rects, o.as_dvec3(), d.as_dvec3());
        assert!(near.contains(&(patch as u32)), "{what}: the line leaves through {near:?}, not {patch}");
        want.add(patch, r.id, beam(s, r.id, &r.ray));
    }
    assert_same(&after.patches, &want.patches, &format!("{what}: patches"));
    assert_same(&after.beams, &want.beams, &format!("{what}: beams"));
    after
}

/// The mirrors some set of `pvs` holds a cell of.
fn mirrors_seen(s: &Setup, pvs: &CellPvs) -> std::collections::BTreeSet<u32> {
    pvs.union().iter().filter_map(|id| s.layout.decode(id)).map(|c| c.mirror).collect()
}

/// Line samples of F alone (METHOD.md §8), on top of the cell's eye renders as the bake runs
/// them and on empty sets: [`checked_line_samples`]; from nothing they find every mirror the
/// eye renders see (so no mirror's rays are dropped unrecorded).
#[test]
fn line_samples_of_f_are_first_hits_from_the_cell_recorded_where_their_line_leaves() {
    for mut s in f_scenes() {
        let scene = s.w.scene.name.clone();
        let mut src = RayIdSource::new(&s.w, s.layout);
        let plain: Vec<CellPvs> = (0..s.grid.cell_count())
            .map(|c| bake_cell(&mut src, &s.w, &s.layout, &s.grid, c, &s.p, None).unwrap().pvs)
            .collect();
        s.p.line_rays = 4;
        let mut grown = 0;
        let (mut by_eyes, mut by_lines) = (std::collections::BTreeSet::new(), std::collections::BTreeSet::new());
        for (cell, before) in plain.iter().enumerate() {
            let after = checked_line_samples(&s, cell, before);
            grown += Sets::of(&after).entries() - Sets::of(before).entries();
            // The bake runs them after the same eye points.
            let baked = bake_cell(&mut src, &s.w, &s.layout, &s.grid, cell, &s.p, None).unwrap().pvs;
            assert!(baked == after, "{scene} cell {cell}: the bake's line samples differ");
            let alone = checked_line_samples(&s, cell, &CellPvs::skipped(&s.p, true));
            by_eyes.extend(mirrors_seen(&s, before));
            by_lines.extend(mirrors_seen(&s, &alone));
        }
        assert!(grown > 0, "{scene}: line samples added nothing");
        assert!(!by_eyes.is_empty() && by_lines == by_eyes, "{scene}: mirrors seen {by_lines:?}, by eye {by_eyes:?}");
    }
}

/// Map G of mirror `m` from its eye renders (METHOD.md §3): from the first `samples[p]` eye
/// points of each back patch p, the mirror rectangle as the image plane with the near plane ε
/// beyond the mirror plane and the mirror left out; what `texel_samples` finds in pixel block
/// (i, j) (row 0 the rectangle's far edge) joins F_m[q, p] of the cells of `blocks`.
fn reference_g(s: &Setup, m: u32, samples: &[u32]) -> Vec<RoaringBitmap> {
    reference_g_near(s, m, samples, true)
}

/// [`reference_g`], or with `beyond` false its images from the eye on (no near plane).
fn reference_g_near(s: &Setup, m: u32, samples: &[u32], beyond: bool) -> Vec<RoaringBitmap> {
    let mirror = &s.w.scene.mirrors[m as usize];
    let nq = s.layout.mirror_grid;
    let px = s.p.face_res / s.p.face_grid;
    let res = nq * px;
    let mut sets = vec![RoaringBitmap::new(); (s.layout.patches_per_half_box() * s.layout.cells_per_mirror()) as usize];
    for p in 0..s.layout.patches_per_half_box() {
        let eyes = BackPatchEyes::new(&s.p, &s.layout, mirror, m, p);
        for k in 0..samples[p as usize] {
            let mut fr = OffAxisFrustum {
                eye: eyes.point(k),
                rect: mirror.rect,
                width: res,
                height: res,
                near: 0.0,
                jitter: Vec2::ZERO,
            };
            if beyond {
                fr.near = fr.plane_distance() + s.w.scene.mirror_clip_epsilon();
            }
            let img = image(s, &fr, m);
            for (x, y, id, _) in texel_samples(s, &fr, &img, m) {
                for (bx, by) in blocks(x, y, res, px, s.p.dilate) {
                    sets[s.layout.g_set_index(p, bx, nq - 1 - by)].insert(id);
                }
            }
        }
    }
    sets
}

/// Bakes G of every mirror alone and compares it with [`reference_g`]; returns the entries.
fn check_g(s: &Setup, what: &str) -> u64 {
    let mut src = RayIdSource::new(&s.w, s.layout);
    let mut total = 0;
    for m in 0..s.w.scene.mirrors.len() as u32 {
        let g = bake_mirror(&mut src, &s.w, &s.layout, m, &s.p, s.p.max_samples).unwrap();
        assert!(g.samples.iter().all(|&n| n == s.p.max_samples));
        let want = reference_g(s, m, &g.samples);
        assert_same(&g.sets, &want, &format!("{} {what}, mirror {m}", s.w.scene.name));
        if s._dir.is_some() {
            // The scene is one where the near plane beyond the mirror decides what counts.
            assert!(reference_g_near(s, m, &g.samples, false) != want, "the wall never came before the mirror");
        }
        total += g.sets.iter().map(|b| b.len()).sum::<u64>();
    }
    total
}

/// Map G's eye renders alone, then with refinement, then with dilation (across mirror-cell
/// borders): each back patch's sets hold exactly what the rays from its eye points through
/// each mirror cell see beyond the mirror.
#[test]
fn map_g_holds_what_the_rays_from_each_back_patch_eye_see_through_each_mirror_cell() {
    for mut s in [setup("two-mirrors"), setup("mirror-45"), crossing_mirror(), cornell()] {
        let scene = s.w.scene.name.clone();
        let plain = check_g(&s, "eye renders");
        assert!(plain > 100, "{scene}: {plain}");
        s.p.refine_rays = 3;
        let refined = check_g(&s, "refinement");
        assert!(refined > plain, "{scene}: refinement added nothing to G");
        s.p.refine_rays = 0;
        s.p.dilate = true;
        let dilated = check_g(&s, "dilation");
        assert!(dilated > plain, "{scene}: dilation added nothing to G");
    }
}

/// Line samples of G alone: each ray that found something new starts on its back patch, passes
/// through its mirror cell and sees that id first beyond the mirror plane; G grows by exactly
/// those.
#[test]
fn line_samples_of_g_are_first_hits_beyond_the_mirror_through_their_cell() {
    for s in [setup("two-mirrors"), setup("mirror-45"), crossing_mirror(), cornell()] {
        let scene = s.w.scene.name.clone();
        let mut src = RayIdSource::new(&s.w, s.layout);
        let (nq, cells) = (s.layout.mirror_grid, s.layout.cells_per_mirror());
        let (mut grown, mut behind_something) = (0, 0);
        for m in 0..s.w.scene.mirrors.len() as u32 {
            let mirror = &s.w.scene.mirrors[m as usize];
            let before: MirrorPvs = bake_mirror(&mut src, &s.w, &s.layout, m, &s.p, s.p.max_samples).unwrap();
            let mut lines = s.p;
            lines.line_rays = 4;
            let mut after = before.clone();
            let found = sample_mirror(&s.w, &s.layout, m, &lines, &mut after);
            let mut want = before.sets.clone();
            for (set, r) in &found {
                let what = format!("{scene} mirror {m}, set {set}: {r:?}");
                let (p, q) = (*set as u32 / cells, *set as u32 % cells);
                // On its back patch.
                let back = s.layout.back_patch_rect(mirror, p);
                let st = back.param_of(r.ray.origin);
                let off_plane = (r.ray.origin - back.origin).dot(back.normal()).abs();
                assert!(st.min_element() > -1e-4 && st.max_element() < 1.0 + 1e-4 && off_plane < 1e-4, "{what}");
                // Through its mirror cell.
                let t = mirror.plane.intersect_ray(r.ray.origin, r.ray.dir).unwrap();
                let cell = mirror.rect.param_of(r.ray.origin + r.ray.dir * t) * nq as f32;
                let inside = |c: f32, k: u32| c > k as f32 - 1e-3 && c < (k + 1) as f32 + 1e-3;
                assert!(inside(cell.x, q % nq) && inside(cell.y, q / nq), "{what}: crosses the mirror at {cell}");
                // Its first hit beyond the plane.
                let tmin = beyond_plane_tmin(&s.w, &mirror.plane, r.ray.origin, r.ray.dir);
                assert_eq!(Some(r.tmin), tmin, "{what}");
                assert!(r.id != 0 && r.id == seen(&s, m, &r.ray, r.tmin), "{what}");
                behind_something += (seen(&s, m, &r.ray, 0.0) != r.id) as u32;
                want[*set].insert(r.id);
            }
            assert_same(&after.sets, &want, &format!("{scene} mirror {m}: line samples"));
            grown += after.sets.iter().zip(&before.sets).map(|(a, b)| a.len() - b.len()).sum::<u64>();
            // The bake runs them after the same eye points.
            let baked = bake_mirror(&mut src, &s.w, &s.layout, m, &lines, lines.max_samples).unwrap();
            assert!(baked == after, "{scene} mirror {m}: the bake's line samples differ");
        }
        assert!(grown > 0, "{scene}: line samples added nothing to G");
        if s._dir.is_some() {
            assert!(behind_something > 0, "{scene}: no origin behind the wall: the plane rule went untested");
        }
    }
}
