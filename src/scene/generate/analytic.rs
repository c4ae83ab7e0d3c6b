//! Small scenes whose answers are known in closed form (the strongest ground truth).
//!
//! - `two-mirrors`: a corridor x ∈ [−w/2, w/2], y ∈ [0, h], z ∈ [0, l] closed by two facing
//!   mirrors at z = 0 and z = l; its side walls are tiled into `segments` strips along z, so the
//!   polygon a ray ends on after k bounces follows from unfolding the corridor.
//! - `box-door`: room A (z ∈ [0, 4]) and room B (z ∈ [4.1, 8]) joined by a door in a 0.1-thick
//!   wall; room B's walls are tiled 0.5 × 0.5, so what is seen through the door is known.
//! - `mirror-45`: a mirror through the origin at 45° (normal (1, 0, 1)/√2) and a tiled target
//!   wall at x = 5: a camera on +z looking down −z sees the wall in the mirror.

use glam::Vec3;

use crate::scene::builder::PolygonSoup;

/// Two facing mirrors. Ids: 1 = mirror at z = 0 (facing +z), 2 = mirror at z = l (facing −z),
/// then the x = −w/2 wall strips (z ascending), then the x = +w/2 strips, then floor, ceiling.
pub fn two_mirrors(w: f32, h: f32, l: f32, segments: u32) -> PolygonSoup {
    let mut s = PolygonSoup::new();
    let mirror = s.material("mirror", Vec3::splat(0.9));
    let wall = s.material("wall", Vec3::new(0.7, 0.6, 0.5));
    let floor = s.material("floor", Vec3::splat(0.5));
    let (a, b) = (s.object("mirror_a"), s.object("mirror_b"));
    let walls = s.object("walls");
    let hw = w * 0.5;
    s.quad(Vec3::new(-hw, 0.0, 0.0), Vec3::X * w, Vec3::Y * h, mirror, a);
    s.quad(Vec3::new(hw, 0.0, l), -Vec3::X * w, Vec3::Y * h, mirror, b);
    s.tiled_quad(Vec3::new(-hw, 0.0, 0.0), Vec3::Y * h, Vec3::Z * l, 1, segments, wall, walls);
    s.tiled_quad(Vec3::new(hw, 0.0, 0.0), Vec3::Z * l, Vec3::Y * h, segments, 1, wall, walls);
    s.quad(Vec3::new(-hw, 0.0, 0.0), Vec3::Z * l, Vec3::X * w, floor, walls);
    s.quad(Vec3::new(-hw, h, 0.0), Vec3::X * w, Vec3::Z * l, floor, walls);
    s
}

/// The corridor's strip id hit by a horizontal ray from (x0, ·, z0) with direction (dx, 0, dz),
/// and the number of mirror bounces before it (closed form by unfolding).
pub fn two_mirrors_expected(w: f32, l: f32, segments: u32, x0: f32, z0: f32, dx: f32, dz: f32) -> (u32, u32, Vec<u32>) {
    let hw = w * 0.5;
    // Unfolded: x moves freely, z moves in a line; a wall is reached at t_wall.
    let t_wall = if dx > 0.0 { (hw - x0) / dx } else { (-hw - x0) / dx };
    let z_unfolded = z0 + dz * t_wall;
    // Mirror crossings: multiples of l passed between z0 and z_unfolded.
    let k = (z_unfolded / l).floor() as i64; // which copy of the corridor
    let bounces = if k >= 0 { k as u32 } else { (-k) as u32 };
    // Layer ids before the wall: the mirrors alternate, starting with the first one crossed.
    let mut mirrors = Vec::new();
    for i in 0..bounces {
        let going_down = if dz < 0.0 { i % 2 == 0 } else { i % 2 == 1 };
        mirrors.push(if going_down { 1 } else { 2 });
    }
    let z_local = z_unfolded - k as f32 * l;
    let z_real = if k.rem_euclid(2) == 0 { z_local } else { l - z_local };
    let strip = ((z_real / l * segments as f32).floor() as u32).min(segments - 1);
    let id = if dx < 0.0 { 3 + strip } else { 3 + segments + strip };
    (id, bounces, mirrors)
}

/// Room A, a door, room B. Returns the soup; object `b_walls` holds room B's tiled surfaces,
/// `divider_b` the dividing wall's room-B face (provably hidden from room A).
pub fn box_door() -> PolygonSoup {
    let mut s = PolygonSoup::new();
    let wall = s.material("wall", Vec3::splat(0.7));
    let floor = s.material("floor", Vec3::new(0.5, 0.45, 0.4));
    let a = s.object("a_walls");
    let div_a = s.object("divider_a");
    let div_b = s.object("divider_b");
    let div_jamb = s.object("divider_jambs");
    let b = s.object("b_walls");
    let (w, h) = (4.0, 3.0);
    // Room A: z ∈ [0, 4], faces pointing inwards.
    s.quad(Vec3::ZERO, Vec3::Z * 4.0, Vec3::X * w, floor, a);
    s.quad(Vec3::new(0.0, h, 0.0), Vec3::X * w, Vec3::Z * 4.0, wall, a);
    s.quad(Vec3::ZERO, Vec3::X * w, Vec3::Y * h, wall, a);
    s.quad(Vec3::ZERO, Vec3::Y * h, Vec3::Z * 4.0, wall, a);
    s.quad(Vec3::new(w, 0.0, 0.0), Vec3::Z * 4.0, Vec3::Y * h, wall, a);
    // Divider z ∈ [4, 4.1] with a door x ∈ [1.5, 2.5], y ∈ [0, 2].
    for (z, obj, facing_a) in [(4.0, div_a, true), (4.1, div_b, false)] {
        let parts = [(0.0, 1.5, 0.0, h), (2.5, w, 0.0, h), (1.5, 2.5, 2.0, h)];
        for (x0, x1, y0, y1) in parts {
            let o = Vec3::new(x0, y0, z);
            let (u, v) = (Vec3::X * (x1 - x0), Vec3::Y * (y1 - y0));
            if facing_a {
                s.quad(o, v, u, wall, obj);
            } else {
                s.quad(o, u, v, wall, obj);
            }
        }
    }
    s.quad(Vec3::new(1.5, 0.0, 4.0), Vec3::Y * 2.0, Vec3::Z * 0.1, wall, div_jamb);
    s.quad(Vec3::new(2.5, 0.0, 4.0), Vec3::Z * 0.1, Vec3::Y * 2.0, wall, div_jamb);
    s.quad(Vec3::new(1.5, 2.0, 4.0), Vec3::Z * 0.1, Vec3::X * 1.0, wall, div_jamb);
    // Room B: z ∈ [4.1, 8], tiled 0.5 × 0.5 (the floor 0.5 × 0.5 too, minus the 0.1 sliver).
    let d = 8.0 - 4.1;
    s.tiled_quad(Vec3::new(0.0, 0.0, 4.1), Vec3::Z * d, Vec3::X * w, 8, 8, floor, b);
    s.tiled_quad(Vec3::new(0.0, h, 4.1), Vec3::X * w, Vec3::Z * d, 8, 8, wall, b);
    s.tiled_quad(Vec3::new(w, 0.0, 8.0), -Vec3::X * w, Vec3::Y * h, 8, 6, wall, b);
    s.tiled_quad(Vec3::new(0.0, 0.0, 4.1), Vec3::Y * h, Vec3::Z * d, 6, 8, wall, b);
    s.tiled_quad(Vec3::new(w, 0.0, 4.1), Vec3::Z * d, Vec3::Y * h, 8, 6, wall, b);
    s
}

/// The 45° mirror and its target wall. Ids: 1 = mirror, then the target wall tiles
/// (`n × n` over z ∈ [−2, 2], y ∈ [−2, 2], row-major from z = −2, y = −2 upwards), then a
/// backdrop behind the camera.
pub fn mirror_45(n: u32) -> PolygonSoup {
    let mut s = PolygonSoup::new();
    let mirror = s.material("mirror", Vec3::splat(0.9));
    let wall = s.material("target", Vec3::new(0.3, 0.6, 0.8));
    let m = s.object("mirror");
    let t = s.object("target");
    let r = std::f32::consts::FRAC_1_SQRT_2;
    // u along (1, 0, −1)/√2, v along +y: u × v ∝ (1, 0, 1).
    let u = Vec3::new(r, 0.0, -r) * 2.0;
    s.quad(-0.5 * u - Vec3::Y, u, Vec3::Y * 2.0, mirror, m);
    // Target wall at x = 5 facing −x: tiles over z and y.
    s.tiled_quad(Vec3::new(5.0, -2.0, -2.0), Vec3::Z * 4.0, Vec3::Y * 4.0, n, n, wall, t);
    s
}

/// Expected target tile id in [`mirror_45`] for a reflected ray that reached (5, y, z).
pub fn mirror_45_tile(n: u32, y: f32, z: f32) -> Option<u32> {
    if !(-2.0..2.0).contains(&y) || !(-2.0..2.0).contains(&z) {
        return None;
    }
    let i = ((z + 2.0) / 4.0 * n as f32).floor() as u32;
    let j = ((y + 2.0) / 4.0 * n as f32).floor() as u32;
    Some(2 + j * n + i)
}

/// A room x ∈ [0, 6], y ∈ [0, 3], z ∈ [0, 6] (faces pointing inwards) with a mirror on the
/// z = 0 wall and a UV sphere of `rings × segments` quads (triangles at the poles) on a plinth:
/// at the bake's texel size (≈ 1.1° per texel) its polygons are several times smaller than a
/// texel, at a 320×240 frame's about one pixel — the sub-texel case a sampled PVS misses.
/// Ids: 1 = mirror, then the room's six faces, the plinth, then the sphere ring by ring.
pub fn dense_sphere(rings: u32, segments: u32) -> PolygonSoup {
    let mut s = PolygonSoup::new();
    let mirror = s.material("mirror", Vec3::splat(0.9));
    let wall = s.material("wall", Vec3::splat(0.7));
    let ball = s.material("ball", Vec3::new(0.8, 0.3, 0.2));
    let (m, room, plinth, sphere) = (s.object("mirror"), s.object("room"), s.object("plinth"), s.object("sphere"));
    let (w, h) = (6.0, 3.0);
    s.quad(Vec3::new(1.5, 0.3, 0.001), Vec3::X * 3.0, Vec3::Y * 2.4, mirror, m);
    s.quad(Vec3::ZERO, Vec3::Z * w, Vec3::X * w, wall, room);
    s.quad(Vec3::new(0.0, h, 0.0), Vec3::X * w, Vec3::Z * w, wall, room);
    s.quad(Vec3::ZERO, Vec3::X * w, Vec3::Y * h, wall, room);
    s.quad(Vec3::new(w, 0.0, w), -Vec3::X * w, Vec3::Y * h, wall, room);
    s.quad(Vec3::ZERO, Vec3::Y * h, Vec3::Z * w, wall, room);
    s.quad(Vec3::new(w, 0.0, 0.0), Vec3::Z * w, Vec3::Y * h, wall, room);
    s.aabb_box(Vec3::new(2.7, 0.0, 1.7), Vec3::new(3.3, 0.85, 2.3), wall, plinth, true);
    // 2 cm above the plinth: a sphere touching it would tie in depth at the contact.
    let (centre, r) = (Vec3::new(3.0, 1.22, 2.0), 0.35);
    let point = |i: u32, j: u32| {
        let (theta, phi) =
            (std::f32::consts::PI * i as f32 / rings as f32, std::f32::consts::TAU * j as f32 / segments as f32);
        centre + r * Vec3::new(theta.sin() * phi.cos(), theta.cos(), theta.sin() * phi.sin())
    };
    for i in 0..rings {
        for j in 0..segments {
            let (a, b, c, d) = (point(i, j), point(i + 1, j), point(i + 1, j + 1), point(i, j + 1));
            // Outward: from the north pole (i = 0) down, then along φ.
            if i == 0 {
                s.push_polygon(&[a, c, b], ball, sphere);
            } else if i + 1 == rings {
                s.push_polygon(&[a, d, b], ball, sphere);
            } else {
                s.push_polygon(&[a, d, c, b], ball, sphere);
            }
        }
    }
    s
}
