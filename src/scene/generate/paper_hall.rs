//! `paper-hall`: a generated building in the spirit of the paper's test scene (docs/METHOD.md §7):
//! exactly 23,872 quadrilaterals; six rooms in two rows joined by a corridor and doors; pillars,
//! tables, crates and book shelves so that most of it is hidden from most places; a floor mirror
//! (reflectance 0.18, set in the manifest) and a wall mirror (0.85) facing each other in the
//! centre room ("the hall"). Deterministic from a seed.

use glam::Vec3;

use crate::scene::builder::PolygonSoup;
use crate::util::Rng;

/// The paper's polygon count (Table 1's scene).
pub const PAPER_HALL_QUADS: usize = 23_872;

const ROOM_W: f32 = 16.0; // along x
const ROOM_D: f32 = 14.0; // along z
const CORRIDOR: f32 = 4.0;
const HEIGHT: f32 = 4.0;
const WALL: f32 = 0.4;
const DOOR_H: f32 = 2.5;
const TILE: f32 = 0.5;

/// Object names the manifest selects mirrors by.
pub const FLOOR_MIRROR_OBJECT: &str = "floor_mirror";
pub const WALL_MIRROR_OBJECT: &str = "wall_mirror";

struct Mats {
    floor: u32,
    ceiling: u32,
    wall: u32,
    pillar: u32,
    wood: u32,
    crate_: u32,
    table: u32,
    floor_mirror: u32,
    wall_mirror: u32,
    books: Vec<u32>,
}

/// Builds the scene; `quads` is the exact polygon count wanted (the paper's by default).
pub fn paper_hall(seed: u64, quads: usize) -> Result<PolygonSoup, String> {
    let mut s = PolygonSoup::new();
    let m = Mats {
        floor: s.material("floor", Vec3::new(0.55, 0.5, 0.45)),
        ceiling: s.material("ceiling", Vec3::splat(0.8)),
        wall: s.material("wall", Vec3::new(0.75, 0.72, 0.65)),
        pillar: s.material("pillar", Vec3::new(0.6, 0.6, 0.62)),
        wood: s.material("shelf", Vec3::new(0.45, 0.3, 0.18)),
        crate_: s.material("crate", Vec3::new(0.6, 0.45, 0.25)),
        table: s.material("table", Vec3::new(0.35, 0.25, 0.2)),
        floor_mirror: s.material("floor_mirror", Vec3::splat(0.5)),
        wall_mirror: s.material("wall_mirror", Vec3::splat(0.9)),
        books: vec![
            s.material("book_red", Vec3::new(0.6, 0.12, 0.1)),
            s.material("book_green", Vec3::new(0.15, 0.45, 0.2)),
            s.material("book_blue", Vec3::new(0.15, 0.2, 0.55)),
            s.material("book_cream", Vec3::new(0.8, 0.75, 0.6)),
        ],
    };
    let mut rng = Rng::new(seed);
    let total_x = 3.0 * ROOM_W;
    let total_z = 2.0 * ROOM_D + CORRIDOR;
    let z_corr0 = ROOM_D;
    let z_corr1 = ROOM_D + CORRIDOR;

    // Floor and ceiling: 1 m tiles; the floor mirror is a block of floor tiles in the hall.
    let floor_obj = s.object("floor");
    let fm_obj = s.object(FLOOR_MIRROR_OBJECT);
    let ceil_obj = s.object("ceiling");
    let mut splittable_floor = Vec::new();
    for j in 0..total_z as u32 {
        for i in 0..total_x as u32 {
            let (x, z) = (i as f32, j as f32);
            let in_mirror = (20.0..28.0).contains(&x) && (3.0..11.0).contains(&z);
            let (mat, obj) = if in_mirror { (m.floor_mirror, fm_obj) } else { (m.floor, floor_obj) };
            // Counter-clockwise seen from above (+y): u = +z, v = +x gives u×v = +y? z×x = +y.
            s.quad(Vec3::new(x, 0.0, z), Vec3::Z, Vec3::X, mat, obj);
            if !in_mirror && z > 20.0 {
                splittable_floor.push(s.polygon_count() as u32);
            }
            s.quad(Vec3::new(x, HEIGHT, z), Vec3::X, Vec3::Z, m.ceiling, ceil_obj);
        }
    }

    // Walls: (axis, line position, span start, span end, doors [(a, b)]).
    let walls_obj = s.object("walls");
    let wm_obj = s.object(WALL_MIRROR_OBJECT);
    let h = WALL * 0.5;
    // (axis, position, from, to, door openings (from, to)).
    type Wall = (char, f32, f32, f32, Vec<(f32, f32)>);
    let mut walls: Vec<Wall> = vec![
        ('z', 0.0, -h, total_x + h, vec![]),
        ('z', total_z, -h, total_x + h, vec![]),
        ('x', 0.0, h, total_z - h, vec![]),
        ('x', total_x, h, total_z - h, vec![]),
        // Corridor walls with one door per room (the hall's is wider).
        ('z', z_corr0, h, total_x - h, vec![(6.0, 8.0), (22.5, 25.5), (40.0, 42.0)]),
        ('z', z_corr1, h, total_x - h, vec![(9.0, 11.0), (23.0, 25.0), (37.0, 39.0)]),
    ];
    // Walls between rooms of a row; the hall's side walls have no door (the hall is reached
    // from the corridor only), the far row's have one each.
    for c in 1..3 {
        let x = c as f32 * ROOM_W;
        walls.push(('x', x, h, z_corr0 - h, vec![]));
        walls.push(('x', x, z_corr1 + h, total_z - h, vec![(25.0, 26.5)]));
    }
    let mut wall_mirror_ids = 0;
    for (axis, pos, a, b, doors) in &walls {
        let mut cuts = vec![*a];
        for (d0, d1) in doors {
            cuts.push(*d0);
            cuts.push(*d1);
        }
        cuts.push(*b);
        for (k, seg) in cuts.chunks(2).enumerate() {
            let (s0, s1) = (seg[0], seg[1]);
            let jamb_start = k > 0;
            let jamb_end = k < doors.len();
            wall_mirror_ids +=
                wall_segment(&mut s, &m, *axis, *pos, s0, s1, 0.0, HEIGHT, jamb_start, jamb_end, walls_obj, wm_obj);
            if k < doors.len() {
                let (d0, d1) = doors[k];
                lintel(&mut s, &m, *axis, *pos, d0, d1, walls_obj);
            }
        }
    }
    if wall_mirror_ids == 0 {
        return Err("paper-hall: wall mirror not placed".into());
    }

    // Pillars: along the corridor, at the hall's sides, two in each other room.
    let pillar_obj = s.object("pillars");
    let mut pillars: Vec<(f32, f32)> = (0..12).map(|i| (2.0 + 4.0 * i as f32, z_corr0 + CORRIDOR * 0.5)).collect();
    pillars.extend([(18.0, 3.0), (30.0, 3.0), (18.0, 11.0), (30.0, 11.0)]);
    for (cx, cz) in [(8.0, 7.0), (40.0, 7.0), (8.0, 25.0), (24.0, 25.0), (40.0, 25.0)] {
        pillars.push((cx - 3.0, cz));
        pillars.push((cx + 3.0, cz));
    }
    for (x, z) in &pillars {
        pillar(&mut s, m.pillar, Vec3::new(*x, 0.0, *z), 0.6, pillar_obj);
    }

    // Tables and crates in the rooms other than the hall.
    let furniture_obj = s.object("furniture");
    let rooms = [(0.0, 0.0), (32.0, 0.0), (0.0, z_corr1), (16.0, z_corr1), (32.0, z_corr1)];
    for &(rx, rz) in &rooms {
        for t in 0..3 {
            let x = rx + 3.0 + 4.5 * t as f32 + rng.range_f32(0.0, 0.5);
            let z = rz + 9.0 + rng.range_f32(0.0, 1.0);
            table(&mut s, m.table, Vec3::new(x, 0.0, z), furniture_obj);
        }
        for _ in 0..6 {
            let w = rng.range_f32(0.5, 1.0);
            let x = rx + rng.range_f32(2.0, ROOM_W - 3.0);
            let z = rz + rng.range_f32(3.5, 6.0);
            s.aabb_box(Vec3::new(x, 0.0, z), Vec3::new(x + w, w, z + w), m.crate_, furniture_obj, true);
        }
    }

    // Book shelves: along the side walls of the non-hall rooms; books fill the remaining count.
    let shelves_obj = s.object("shelves");
    let books_obj = s.object("books");
    let mut rows = Vec::new(); // (x0, x1, y, z_back) along x, facing +z
    for &(rx, rz) in &rooms {
        for k in 0..4 {
            let x0 = rx + 1.0 + 3.6 * k as f32;
            let z_back = rz + h + 0.01;
            let (x1, depth) = (x0 + 3.0, 0.35);
            // Frame: two sides and five boards.
            s.aabb_box(
                Vec3::new(x0 - 0.04, 0.0, z_back),
                Vec3::new(x0, 2.2, z_back + depth),
                m.wood,
                shelves_obj,
                true,
            );
            s.aabb_box(
                Vec3::new(x1, 0.0, z_back),
                Vec3::new(x1 + 0.04, 2.2, z_back + depth),
                m.wood,
                shelves_obj,
                true,
            );
            for b in 0..5 {
                let y = 0.1 + 0.5 * b as f32;
                s.aabb_box(
                    Vec3::new(x0, y - 0.03, z_back),
                    Vec3::new(x1, y, z_back + depth),
                    m.wood,
                    shelves_obj,
                    false,
                );
                if b < 4 {
                    rows.push((x0, x1, y, z_back));
                }
            }
        }
    }
    let structural = s.polygon_count();
    if structural > quads {
        return Err(format!("paper-hall: {structural} structural quads exceed the requested {quads}"));
    }
    let remaining = quads - structural;
    let (books, splits) = (remaining / 5, remaining % 5);
    log::debug!(
        "paper-hall: {structural} structural quads, {books} books, {splits} split tiles, {} shelf rows",
        rows.len()
    );
    // Spread the books evenly over the shelf rows, left-aligned on each row.
    let quota = books.div_ceil(rows.len().max(1));
    let mut placed = 0;
    for &(x0, x1, y, z_back) in &rows {
        let mut x = x0 + 0.01;
        let mut on_row = 0;
        while placed < books && on_row < quota {
            let w = rng.range_f32(0.025, 0.06);
            if x + w > x1 - 0.01 {
                break;
            }
            let hgt = rng.range_f32(0.22, 0.42);
            let d = rng.range_f32(0.2, 0.3);
            let mat = m.books[rng.below(m.books.len() as u32) as usize];
            s.aabb_box(
                Vec3::new(x, y, z_back + 0.02),
                Vec3::new(x + w, y + hgt, z_back + 0.02 + d),
                mat,
                books_obj,
                true,
            );
            x += w + 0.004;
            placed += 1;
            on_row += 1;
        }
    }
    if placed < books {
        return Err(format!("paper-hall: shelves hold only {placed} of {books} books"));
    }
    // The last few quads: split floor tiles of the far rooms in two (same surface, one more quad).
    for &id in splittable_floor.iter().take(splits) {
        split_quad(&mut s, id);
    }
    debug_assert_eq!(s.polygon_count(), quads);
    Ok(s)
}

/// Replaces quad `id` by its first half and appends the second half as a new polygon.
fn split_quad(s: &mut PolygonSoup, id: u32) {
    let i = (id - 1) as usize;
    let idx: Vec<u32> = s.vertices[s.offsets[i] as usize..s.offsets[i + 1] as usize].to_vec();
    let p: Vec<Vec3> = idx.iter().map(|&v| s.positions[v as usize]).collect();
    let (m01, m32) = ((p[0] + p[1]) * 0.5, (p[3] + p[2]) * 0.5);
    // First half in place: p0, m01, m32, p3.
    s.positions[idx[1] as usize] = m01;
    s.positions[idx[2] as usize] = m32;
    let (mat, obj) = (s.material[i], s.object[i]);
    s.push_polygon(&[m01, p[1], p[2], m32], mat, obj);
}

/// Tile boundaries: the span's ends plus every multiple of `TILE` inside it, so tiles line up
/// across walls (and a mirror region can be an exact set of tiles).
fn tile_cuts(a: f32, b: f32) -> Vec<f32> {
    let mut cuts = vec![a];
    let mut k = (a / TILE).floor() as i32 + 1;
    while (k as f32) * TILE < b - 1e-4 {
        let c = k as f32 * TILE;
        if c > a + 1e-4 {
            cuts.push(c);
        }
        k += 1;
    }
    cuts.push(b);
    cuts
}

/// Maps (along, up, across) wall coordinates to world space.
fn wall_point(axis: char, pos: f32, along: f32, y: f32, across: f32) -> Vec3 {
    match axis {
        'z' => Vec3::new(along, y, pos + across),
        _ => Vec3::new(pos + across, y, along),
    }
}

/// Is this wall tile part of the wall mirror? (The hall's back wall, inner face.)
fn in_wall_mirror(axis: char, pos: f32, across: f32, along: f32, y: f32) -> bool {
    axis == 'z' && pos == 0.0 && across > 0.0 && (20.0..28.0).contains(&along) && (0.5..3.5).contains(&y)
}

#[allow(clippy::too_many_arguments)]
fn wall_segment(
    s: &mut PolygonSoup,
    m: &Mats,
    axis: char,
    pos: f32,
    a: f32,
    b: f32,
    y0: f32,
    y1: f32,
    jamb_start: bool,
    jamb_end: bool,
    obj: u32,
    mirror_obj: u32,
) -> usize {
    let h = WALL * 0.5;
    let mut mirror_tiles = 0;
    let along_cuts = tile_cuts(a, b);
    let y_cuts = tile_cuts(y0, y1);
    for across in [-h, h] {
        for yj in y_cuts.windows(2) {
            for ai in along_cuts.windows(2) {
                let o = wall_point(axis, pos, ai[0], yj[0], across);
                let u = wall_point(axis, pos, ai[1], yj[0], across) - o;
                let v = wall_point(axis, pos, ai[0], yj[1], across) - o;
                // Face outwards from the wall's centre line.
                let outward = wall_point(axis, pos, 0.0, 0.0, across) - wall_point(axis, pos, 0.0, 0.0, 0.0);
                let (u, v) = if u.cross(v).dot(outward) > 0.0 { (u, v) } else { (v, u) };
                let mirror = in_wall_mirror(axis, pos, across, ai[0], yj[0]);
                if mirror {
                    mirror_tiles += 1;
                }
                let (mat, o_id) = if mirror { (m.wall_mirror, mirror_obj) } else { (m.wall, obj) };
                s.quad(o, u, v, mat, o_id);
            }
        }
    }
    // Door jambs: the end faces up to the door height.
    for (at, enabled, sign) in [(a, jamb_start, -1.0f32), (b, jamb_end, 1.0)] {
        if enabled {
            let o = wall_point(axis, pos, at, y0, -h);
            let u = wall_point(axis, pos, at, y0, h) - o;
            let v = Vec3::Y * DOOR_H.min(y1 - y0);
            let outward =
                (wall_point(axis, pos, at + sign, 0.0, 0.0) - wall_point(axis, pos, at, 0.0, 0.0)).normalize();
            let (u, v) = if u.cross(v).dot(outward) > 0.0 { (u, v) } else { (v, u) };
            s.quad(o, u, v, m.wall, obj);
        }
    }
    mirror_tiles
}

/// The wall above a door: two faces and the underside.
fn lintel(s: &mut PolygonSoup, m: &Mats, axis: char, pos: f32, d0: f32, d1: f32, obj: u32) {
    let h = WALL * 0.5;
    for across in [-h, h] {
        let o = wall_point(axis, pos, d0, DOOR_H, across);
        let u = wall_point(axis, pos, d1, DOOR_H, across) - o;
        let v = Vec3::Y * (HEIGHT - DOOR_H);
        let outward = wall_point(axis, pos, 0.0, 0.0, across) - wall_point(axis, pos, 0.0, 0.0, 0.0);
        let (u, v) = if u.cross(v).dot(outward) > 0.0 { (u, v) } else { (v, u) };
        s.tiled_quad(o, u, v, ((d1 - d0) / TILE).round().max(1.0) as u32, 3, m.wall, obj);
    }
    let o = wall_point(axis, pos, d0, DOOR_H, -h);
    let u = wall_point(axis, pos, d1, DOOR_H, -h) - o;
    let v = wall_point(axis, pos, d0, DOOR_H, h) - o;
    let (u, v) = if u.cross(v).y < 0.0 { (u, v) } else { (v, u) };
    s.quad(o, u, v, m.wall, obj);
}

/// A square pillar from floor to ceiling, its four faces in 0.5 m bands.
fn pillar(s: &mut PolygonSoup, mat: u32, base_center: Vec3, width: f32, obj: u32) {
    let hw = width * 0.5;
    let min = base_center - Vec3::new(hw, 0.0, hw);
    let (x, z) = (Vec3::X * width, Vec3::Z * width);
    let bands = (HEIGHT / TILE) as u32;
    let up = Vec3::Y * HEIGHT;
    // u × v points outwards on every face.
    s.tiled_quad(min, up, x, bands, 1, mat, obj); // -z
    s.tiled_quad(min + z, x, up, 1, bands, mat, obj); // +z
    s.tiled_quad(min, z, up, 1, bands, mat, obj); // -x
    s.tiled_quad(min + x, up, z, bands, 1, mat, obj); // +x
}

/// A table: a top and four legs.
fn table(s: &mut PolygonSoup, mat: u32, corner: Vec3, obj: u32) {
    let (w, d, hgt, t, leg) = (2.0, 1.0, 0.75, 0.05, 0.06);
    s.aabb_box(corner + Vec3::new(0.0, hgt - t, 0.0), corner + Vec3::new(w, hgt, d), mat, obj, false);
    for (lx, lz) in [(0.05, 0.05), (w - 0.05 - leg, 0.05), (0.05, d - 0.05 - leg), (w - 0.05 - leg, d - 0.05 - leg)] {
        let p = corner + Vec3::new(lx, 0.0, lz);
        s.aabb_box(p, p + Vec3::new(leg, hgt - t, leg), mat, obj, true);
    }
}
