//! The mismatch classifier (src/compare/classify.rs) on inputs whose answer is known: a frame
//! shifted by one pixel is `real` although the 3 × 3 rule explains it, a sub-δ shift is `edge`,
//! coplanar duplicates are `tie`, a polygon dropped from the overlay's set is `pvs`.

mod common;

use mirrorvis::compare::classify::MismatchClass;
use mirrorvis::compare::tolerance::ClassifyTolerance;
use mirrorvis::compare::{classify_mismatches, compare_and_classify, compare_frames};
use mirrorvis::gpu::VisibleSet;
use mirrorvis::ids::PolygonId;
use mirrorvis::tracer::{trace_frame, Frame};

/// `f` moved right by one pixel (the first column repeated).
fn shifted(f: &Frame) -> Frame {
    let w = f.width as usize;
    let mut g = f.clone();
    for layer in &mut g.ids {
        for row in layer.chunks_mut(w) {
            row.copy_within(0..w - 1, 1);
        }
    }
    g
}

#[test]
fn a_whole_pixel_shift_is_real_though_the_3x3_rule_explains_it() {
    let world = common::world("two-mirrors");
    let cam = world.scene.views["oblique"].camera(160, 120, world.scene.near);
    let (truth, _) = trace_frame(&world, &cam, 3);
    let moved = shifted(&truth);
    let plain = compare_frames(&truth, &moved).unwrap();
    assert!(plain.layers[0].mismatched > 100, "the view must have edges: {:?}", plain.layers[0]);
    // The 3x3 rule is fooled: every reference id is in the neighbourhood.
    assert!(plain.max_unexplained_rate() < 0.1 * plain.layers[0].mismatch_rate, "{:?}", plain.layers[0]);
    let c = compare_and_classify(&world, &cam, 3, &truth, &moved, None, &ClassifyTolerance::default()).unwrap();
    let cl = c.classes.as_ref().unwrap();
    let l0 = &cl.layers[0].counts;
    // The classifier is not: (almost) all of them are real, and the gate sees a non-zero rate.
    assert!(l0.real as f64 >= 0.9 * plain.layers[0].mismatched as f64, "{l0:?}");
    assert_eq!(l0.total(), plain.layers[0].mismatched);
    let expected_rate = l0.real as f64 / (160.0 * 120.0);
    assert!((cl.layers[0].real_rate - expected_rate).abs() < 1e-15);
    assert!(c.max_real_rate().unwrap() >= expected_rate);
    assert!(!cl.worst_real.is_empty() && cl.worst_real[0].pixels >= cl.worst_real.last().unwrap().pixels);
    // The groups count real pixels: each group is non-empty, and together they hold every real
    // pixel unless the list was cut at WORST_GROUPS.
    let grouped: usize = cl.worst_real.iter().map(|g| g.pixels).sum();
    assert!(cl.worst_real.iter().all(|g| g.pixels > 0), "{:?}", cl.worst_real);
    let all_real = cl.totals().real;
    assert!(
        grouped <= all_real
            && (cl.worst_real.len() == mirrorvis::compare::classify::WORST_GROUPS || grouped == all_real)
    );
}

/// Rotating the camera by `px` pixels moves every ray by about that much: below δ every
/// difference is an edge, well above it they are real.
#[test]
fn sub_delta_shifts_are_edges_and_larger_ones_are_real() {
    let world = common::world("two-mirrors");
    let cam = world.scene.views["oblique"].camera(160, 120, world.scene.near);
    let (truth, _) = trace_frame(&world, &cam, 2);
    let turned = |px: f32| {
        let mut c = cam;
        let b = cam.basis();
        let dist = (cam.target - cam.eye).length();
        c.target += b.right * (px * 2.0 * cam.tan_half_vfov() * cam.aspect() / cam.width as f32 * dist);
        trace_frame(&world, &c, 2).0
    };
    let tol = ClassifyTolerance { tie_epsilon: 1e-6, edge_delta_px: 0.05 };
    let small = classify_mismatches(&world, &cam, 2, &truth, &turned(0.02), None, &tol).unwrap();
    let t = small.totals();
    assert!(t.edge > 10, "a 0.02 px turn must move some edges across pixel centres: {t:?}");
    assert_eq!(t.real, 0, "{:?}", small.worst_real);
    let large = classify_mismatches(&world, &cam, 2, &truth, &turned(0.3), None, &tol).unwrap();
    let t = large.totals();
    // Mismatched pixels have an edge within 0.3 px of their centre; only those within δ = 0.05
    // (about a sixth) may be edges (measured 104 edge, 629 real).
    assert!(t.real > 3 * t.edge && t.real > 100, "a 0.3 px turn is beyond δ = 0.05: {t:?}");
}

#[test]
fn coplanar_duplicates_tie_and_a_dropped_set_entry_is_pvs() {
    // Two quads on the same floor (the second a copy of the first) and a wall behind.
    let obj = "v -1 0 -1\nv 1 0 -1\nv 1 0 1\nv -1 0 1\nv -1 0 -3\nv 1 0 -3\nv 1 2 -3\nv -1 2 -3\nf 1 2 3 4\nf 1 2 3 4\nf 5 6 7 8\n";
    let manifest = "name = \"dup\"\n[geometry]\nobj = \"dup.obj\"\n[[lights]]\nposition = [0, 3, 0]\nintensity = [1, 1, 1]\n[view_region]\nmin = [-0.5, 0.5, 0.5]\nmax = [0.5, 1.5, 1.5]\n[views.down]\neye = [0, 1, 1.5]\ntarget = [0, 0, -1]\n";
    let (_dir, p) = common::temp_scene(manifest, &[("dup.obj", obj)]);
    let world = mirrorvis::World::load(&p, &common::no_cache()).unwrap();
    let cam = world.scene.views["down"].camera(64, 48, world.scene.near);
    let (truth, _) = trace_frame(&world, &cam, 0);
    let seen = |id: u32| truth.ids[0].iter().filter(|&&i| i == id).count();
    let (a, b) = if seen(1) > 0 { (1, 2) } else { (2, 1) };
    assert!(seen(a) > 100, "the floor must be in view");
    // The other duplicate everywhere the tracer saw one of them.
    let mut swapped = truth.clone();
    swapped.ids[0].iter_mut().filter(|i| **i == a).for_each(|i| *i = b);
    let c = classify_mismatches(&world, &cam, 0, &truth, &swapped, None, &ClassifyTolerance::default()).unwrap();
    assert_eq!(c.totals().tie, seen(a));
    assert_eq!(c.totals().real + c.totals().edge + c.totals().pvs, 0);
    // The floor drawn as the wall (id 3) instead: the wall is behind, so not a tie; with a set
    // that lacks the floor it is pvs, without sets real.
    let mut wrong = truth.clone();
    wrong.ids[0].iter_mut().filter(|i| **i == a).for_each(|i| *i = 3);
    let sets = VisibleSet::of_polygons(vec![PolygonId(3)], Vec::new());
    let c = classify_mismatches(&world, &cam, 0, &truth, &wrong, Some(&sets), &ClassifyTolerance::default()).unwrap();
    assert!(c.totals().pvs as f64 >= 0.95 * seen(a) as f64, "{:?}", c.totals());
    assert_eq!(c.totals().tie, 0);
    // The pvs share is a rate of the frame, and the gate reads it.
    assert_eq!(c.layers[0].pvs_rate, c.totals().pvs as f64 / (64.0 * 48.0));
    assert_eq!(c.max_pvs_rate(), c.layers[0].pvs_rate);
    let c = classify_mismatches(&world, &cam, 0, &truth, &wrong, None, &ClassifyTolerance::default()).unwrap();
    assert!(c.totals().real as f64 >= 0.95 * seen(a) as f64, "{:?}", c.totals());
    assert!(c.max_real_rate() > 0.0 && c.max_pvs_rate() == 0.0);
}

/// A scene of the OBJ text `obj`, seen by view `front` from (0, 0, 5) towards the origin.
fn world_of(obj: &str) -> (tempfile::TempDir, mirrorvis::World) {
    world_hiding(obj, &[], "")
}

/// [`world_of`] with the polygons `hide` hidden (`hide_polygons`) and `extra` appended to the
/// manifest.
fn world_hiding(obj: &str, hide: &[u32], extra: &str) -> (tempfile::TempDir, mirrorvis::World) {
    let manifest = format!("name = \"probe\"\n[geometry]\nobj = \"p.obj\"\nhide_polygons = {hide:?}\n[shading]\ntwo_sided = true\n[[lights]]\nposition = [0, 0, 4]\nintensity = [1, 1, 1]\n[view_region]\nmin = [-0.5, -0.5, 4]\nmax = [0.5, 0.5, 4.5]\n[views.front]\neye = [0, 0, 5]\ntarget = [0, 0, 0]\nvfov = 40\n{extra}");
    let (dir, p) = common::temp_scene(&manifest, &[("p.obj", obj)]);
    (dir, mirrorvis::World::load(&p, &common::no_cache()).unwrap())
}

/// Axis-aligned quads facing +z, `(x0, x1, y0, y1, z)` each, with ids in this order; `hide`
/// hidden.
fn quads_scene(quads: &[(f64, f64, f64, f64, f64)], hide: &[u32]) -> (tempfile::TempDir, mirrorvis::World) {
    quads_world(quads, hide, "")
}

/// [`quads_scene`] with `extra` appended to the manifest (a mirror).
fn quads_world(
    quads: &[(f64, f64, f64, f64, f64)],
    hide: &[u32],
    extra: &str,
) -> (tempfile::TempDir, mirrorvis::World) {
    let mut obj = String::new();
    for (i, &(x0, x1, y0, y1, z)) in quads.iter().enumerate() {
        obj += &format!("v {x0} {y0} {z}\nv {x1} {y0} {z}\nv {x1} {y1} {z}\nv {x0} {y1} {z}\n");
        let b = 4 * i + 1;
        obj += &format!("f {} {} {} {}\n", b, b + 1, b + 2, b + 3);
    }
    world_hiding(&obj, hide, extra)
}

/// The pixel of the 160 × 120 frames the two tests below place edges next to.
const PIXEL: (u32, u32) = (80, 60);

/// Where pixel PIXEL's centre ray meets the plane z, and a pixel's width there (view `front`'s
/// camera: the geometry is placed before the world exists).
fn centre_at(z: f64) -> (f64, f64, f64) {
    let p = film_point_on_plane((0.0, 0.0), glam::DVec3::new(0.0, 0.0, z), glam::DVec3::Z);
    let depth = 5.0 - z;
    (p.x, p.y, 2.0 * depth * 20f64.to_radians().tan() / 120.0)
}

/// Where the ray of view `front`'s camera through PIXEL's centre moved by `offset` pixels meets
/// the plane through `point` with normal `normal`.
fn film_point_on_plane(offset: (f64, f64), point: glam::DVec3, normal: glam::DVec3) -> glam::DVec3 {
    let cam = mirrorvis::geometry::Camera {
        eye: glam::Vec3::new(0.0, 0.0, 5.0),
        target: glam::Vec3::ZERO,
        up: glam::Vec3::Y,
        vfov_deg: 40.0,
        width: 160,
        height: 120,
        near: 0.01,
    };
    let (fx, fy) = (PIXEL.0 as f64 + 0.5 + offset.0, PIXEL.1 as f64 + 0.5 + offset.1);
    let (o, d) = cam.ray_through_ndc_f64(glam::DVec2::new(fx / 80.0 - 1.0, 1.0 - fy / 60.0));
    o + d * ((point - o).dot(normal) / d.dot(normal))
}

/// The class `classify_mismatches` gives pixel `at` of the traced frame when the tested frame
/// shows polygon `shown` there instead.
fn class_if_shown(world: &mirrorvis::World, at: (u32, u32), shown: u32, delta: f64) -> MismatchClass {
    class_if_shown_in(world, at, 0, shown, delta)
}

/// [`class_if_shown`] for ID layer `layer` of frames traced `layer` bounces deep.
fn class_if_shown_in(world: &mirrorvis::World, at: (u32, u32), layer: usize, shown: u32, delta: f64) -> MismatchClass {
    let cam = world.scene.views["front"].camera(160, 120, world.scene.near);
    let (truth, _) = trace_frame(world, &cam, layer as u32);
    let mut test = truth.clone();
    let i = (at.1 * 160 + at.0) as usize;
    assert_ne!(truth.ids[layer][i], shown, "the tracer already shows {shown} at {at:?}");
    test.ids[layer][i] = shown;
    let tol = ClassifyTolerance { tie_epsilon: 1e-6, edge_delta_px: delta };
    let c = classify_mismatches(world, &cam, layer as u32, &truth, &test, None, &tol).unwrap();
    assert_eq!(c.pixels.len(), 1);
    c.pixels[0].class
}

/// A face that meets the front face at a shared silhouette edge and is hidden behind it
/// everywhere else is in front only on that edge: no ring ray sees it, yet a rasteriser that
/// snaps the edge across a pixel centre 0.3 δ away may show it (a tie at the edge). That pixel
/// is an edge; the same face shown three pixels from the edge is real.
#[test]
fn a_face_hidden_but_for_its_shared_silhouette_edge_is_an_edge_there_and_real_elsewhere() {
    let delta = 0.01;
    let (cx, _, px) = centre_at(0.0);
    // The front face F (z = 0) ends 0.3 δ left of the centre; the side face S runs from that
    // edge back to z = -1, where the camera sees it behind F; a wall W at z = -3 behind both.
    let edge = cx - 0.3 * delta * px;
    let obj = format!(
        "v -2 -1 0\nv {edge} -1 0\nv {edge} 1 0\nv -2 1 0\nv {edge} -1 0\nv {edge} -1 -1\nv {edge} 1 -1\nv {edge} 1 0\nv -9 -9 -3\nv 9 -9 -3\nv 9 9 -3\nv -9 9 -3\nf 1 2 3 4\nf 5 6 7 8\nf 9 10 11 12\n"
    );
    let (_dir, world) = world_of(&obj);
    assert_eq!(class_if_shown(&world, PIXEL, 2, delta), MismatchClass::Edge);
    assert_eq!(class_if_shown(&world, (PIXEL.0 + 3, PIXEL.1), 2, delta), MismatchClass::Real);
    // The wall shown where F is, 3 px inside F: real.
    assert_eq!(class_if_shown(&world, (PIXEL.0 - 3, PIXEL.1), 3, delta), MismatchClass::Real);
}

/// A polygon B whose outline passes 0.3 δ from the centre, behind a sliver S (z = 0.5) that
/// covers B's side of the centre up to 0.2 δ: B is in front nowhere within δ (S hides it), but
/// snapping may drop the sliver's edge and move B's across the centre. An edge. With S reaching
/// 2 δ past the centre, S surely covers it, and B shown there is real. B is the scene's last
/// polygon; a hidden copy of it, or an id past the last, shown there is real (never drawn).
#[test]
fn a_polygon_behind_a_sliver_that_snapping_may_drop_is_an_edge_and_behind_a_wide_one_real() {
    let delta = 0.01;
    let (bx, _, bpx) = centre_at(0.0);
    let (sx, _, spx) = centre_at(0.5);
    let b = (-2.0, bx - 0.3 * delta * bpx, -1.0, 1.0, 0.0);
    let wall = (-9.0, 9.0, -9.0, 9.0, -3.0);
    let narrow = quads_scene(&[(sx - 2.0 * delta * spx, sx - 0.2 * delta * spx, -1.0, 1.0, 0.5), wall, b, b], &[3]);
    assert_eq!(class_if_shown(&narrow.1, PIXEL, 4, delta), MismatchClass::Edge);
    assert_eq!(class_if_shown(&narrow.1, PIXEL, 3, delta), MismatchClass::Real);
    assert_eq!(class_if_shown(&narrow.1, PIXEL, 5, delta), MismatchClass::Real);
    // A sliver that covers the centre, but only by 0.2 δ: the tracer sees it there, yet its
    // outline is as uncertain as B's.
    let over = quads_scene(&[(sx - 2.0 * delta * spx, sx + 0.2 * delta * spx, -1.0, 1.0, 0.5), wall, b, b], &[3]);
    assert_eq!(class_if_shown(&over.1, PIXEL, 4, delta), MismatchClass::Edge);
    let wide = quads_scene(&[(sx - 2.0 * delta * spx, sx + 2.0 * delta * spx, -1.0, 1.0, 0.5), wall, b, b], &[3]);
    assert_eq!(class_if_shown(&wide.1, PIXEL, 4, delta), MismatchClass::Real);
}

/// A small square T lying in the plane of a large floor F that covers the pixel centre (z = 0
/// both, F first), 0.3 δ from the centre and between the rings' points, so no ring ray meets it:
/// F is at T's depth, a tie, not a surface in front of T, and T shown is an edge. The same square
/// 0.1 in front of F is hidden by nothing either; behind F (0.1 back) F surely covers it: real.
#[test]
fn a_surface_tied_with_the_tested_polygon_is_not_in_front_of_it() {
    let delta = 0.01;
    let (cx, cy, px) = centre_at(0.0);
    let square = |z: f64| {
        let (x, y, p) = centre_at(z);
        (x - 0.45 * delta * p, x - 0.3 * delta * p, y - 0.05 * delta * p, y + 0.05 * delta * p, z)
    };
    let floor = (cx - 50.0 * px, cx + 50.0 * px, cy - 50.0 * px, cy + 50.0 * px, 0.0);
    let wall = (-9.0, 9.0, -9.0, 9.0, -3.0);
    for (z, class) in [(0.0, MismatchClass::Edge), (0.1, MismatchClass::Edge), (-0.1, MismatchClass::Real)] {
        let (_dir, world) = quads_scene(&[floor, wall, square(z)], &[]);
        assert_eq!(class_if_shown(&world, PIXEL, 3, delta), class, "the square at z = {z}");
    }
}

/// Manifest lines for a mirror quad filling view `front`: the plane z = 0, facing the camera.
const MIRROR_AT_Z0: &str =
    "[[mirrors]]\nname = \"m\"\nquad = [[-9, -9, 0], [9, -9, 0], [9, 9, 0], [-9, 9, 0]]\nreflectance = 0.8\n";

/// The sliver case turned by 90° (outlines above the centre, not beside it) and seen in a
/// mirror: the quads stand behind the camera (z = 8, 7.5 and 11), a mirror at z = 0 shows them,
/// and the tested id is layer 1's. The outlines are mirrored before they are projected.
#[test]
fn the_sliver_case_holds_turned_and_in_a_mirror() {
    let delta = 0.01;
    // The mirror image of z is -z: the camera sees the quad at z through the mirror at -z.
    let (_, by, bpx) = centre_at(-8.0);
    let (_, sy, spx) = centre_at(-7.5);
    let b = (-1.0, 1.0, by + 0.3 * delta * bpx, 2.0, 8.0);
    let wall = (-9.0, 9.0, -9.0, 9.0, 11.0);
    let sliver = |reach: f64| (-1.0, 1.0, sy + reach * delta * spx, sy + 2.0 * delta * spx, 7.5);
    for (reach, class) in [(0.2, MismatchClass::Edge), (-0.2, MismatchClass::Edge), (-2.0, MismatchClass::Real)] {
        let (_dir, world) = quads_world(&[sliver(reach), wall, b], &[], MIRROR_AT_Z0);
        assert_eq!(class_if_shown_in(&world, PIXEL, 1, 3, delta), class, "sliver from {reach} delta");
    }
}

/// A small square T in the plane of a large floor F seen at a grazing 3°, 0.3 δ above the centre
/// (where the floor is farther) and between the rings' points. Along the ray through T's
/// nearest outline point the floor is 3.6e-4 farther than along the centre's, so only T's
/// plane, met by the centre's ray, ties it with F: an edge. The same square lifted off the
/// floor by 1 % of its distance, behind it as seen from the camera, is real.
#[test]
fn a_tested_polygon_coplanar_with_a_grazing_floor_ties_with_it() {
    let delta = 0.01;
    let normal = glam::DVec3::new(0.0, 1.0, 0.05).normalize();
    let p0 = film_point_on_plane((0.0, 0.0), glam::DVec3::new(0.0, 0.0, -5.0), glam::DVec3::Z);
    let (u, v) = (glam::DVec3::X, normal.cross(glam::DVec3::X));
    for (lift, class) in [(0.0, MismatchClass::Edge), (-0.1, MismatchClass::Real)] {
        let plane = p0 + normal * lift;
        let corner = |dx: f64, dy: f64| film_point_on_plane((dx * delta, dy * delta), plane, normal);
        let floor =
            [p0 - 20.0 * u - 8.0 * v, p0 + 20.0 * u - 8.0 * v, p0 + 20.0 * u + 8.0 * v, p0 - 20.0 * u + 8.0 * v];
        let square = [corner(-0.05, -0.3), corner(0.05, -0.3), corner(0.05, -0.45), corner(-0.05, -0.45)];
        let mut obj = String::new();
        for p in floor.iter().chain(&square) {
            obj += &format!("v {} {} {}\n", p.x, p.y, p.z);
        }
        obj += "f 1 2 3 4\nf 5 6 7 8\n";
        let (_dir, world) = world_of(&obj);
        assert_eq!(class_if_shown(&world, PIXEL, 2, delta), class, "the square lifted by {lift}");
    }
}

/// The `pvs` class for a reflected layer: quads seen in a mirror, and an overlay frame whose
/// reflected set for that mirror lacks one of them (it shows the wall behind instead). Every such
/// pixel is pvs while the mirror's set lacks it, and real once the set holds it (the frame is then
/// wrong for another reason).
#[test]
fn a_polygon_missing_from_a_mirror_s_reflected_set_is_pvs_in_layer_1() {
    let (_dir, world) = quads_world(&[(-1.0, 1.0, -1.0, 1.0, 8.0), (-9.0, 9.0, -9.0, 9.0, 11.0)], &[], MIRROR_AT_Z0);
    let cam = world.scene.views["front"].camera(160, 120, world.scene.near);
    let (truth, _) = trace_frame(&world, &cam, 1);
    let mirror_id = 3;
    assert!(truth.ids[0].iter().all(|&i| i == mirror_id), "the mirror fills the view");
    let quad_pixels = truth.ids[1].iter().filter(|&&i| i == 1).count();
    assert!(quad_pixels > 100, "the quad is seen in the mirror: {quad_pixels} pixels");
    let mut test = truth.clone();
    test.ids[1].iter_mut().filter(|i| **i == 1).for_each(|i| *i = 2);
    let tol = ClassifyTolerance::default();
    let all = vec![PolygonId(1), PolygonId(2), PolygonId(mirror_id)];
    for (reflected, pvs) in [(vec![PolygonId(2)], true), (vec![PolygonId(1), PolygonId(2)], false)] {
        let sets = VisibleSet::of_polygons(all.clone(), vec![(mirrorvis::ids::MirrorId(0), reflected)]);
        let c = classify_mismatches(&world, &cam, 1, &truth, &test, Some(&sets), &tol).unwrap();
        let l1 = c.layers[1].counts;
        assert_eq!(l1.total(), quad_pixels, "{l1:?}");
        if pvs {
            // pvs is decided before edge: the quad's border pixels are pvs too.
            assert_eq!(l1.pvs, quad_pixels, "{l1:?}");
        } else {
            assert_eq!(l1.pvs, 0, "{l1:?}");
            assert!(l1.real as f64 > 0.9 * quad_pixels as f64, "{l1:?}");
        }
        assert_eq!(c.layers[0].counts.total(), 0);
    }
}
