//! Mirror cells and half-boxes (docs/METHOD.md §3–§4): each mirror's rectangle is split into
//! n_q × n_q cells with ids of their own (above every polygon id), and its front half-box
//! (the rectangle grown by a margin, extruded a depth h along the normal) has 5 faces of
//! n_p × n_p patches. An incident beam (q, p') is the mirror cell a viewer ray hits and the
//! front patch its line leaves the half-box through.

use glam::Vec3;
use serde::{Deserialize, Serialize};

use crate::scene::{Mirror, Scene};

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MirrorLayout {
    /// The first mirror-cell id: the polygon count + 1.
    pub base_id: u32,
    pub mirrors: u32,
    /// Mirror cells per rectangle side (n_q).
    pub mirror_grid: u32,
    /// Half-box patches per face side (n_p).
    pub patch_grid: u32,
    /// Half-box margin around the rectangle and depth, as shares of its longer side
    /// (**choice**: 0.25 and 1.0).
    pub margin: f32,
    pub depth: f32,
}

/// A mirror cell: mirror index and (i along u, j along v).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MirrorCell {
    pub mirror: u32,
    pub i: u32,
    pub j: u32,
}

impl MirrorLayout {
    pub fn new(scene: &Scene, mirror_grid: u32, patch_grid: u32) -> Self {
        MirrorLayout {
            base_id: scene.polygon_count() as u32 + 1,
            mirrors: scene.mirrors.len() as u32,
            mirror_grid,
            patch_grid,
            margin: 0.25,
            depth: 1.0,
        }
    }

    pub fn cells_per_mirror(&self) -> u32 {
        self.mirror_grid * self.mirror_grid
    }

    pub fn patches_per_half_box(&self) -> u32 {
        5 * self.patch_grid * self.patch_grid
    }

    /// Index in a mirror's G sets (`MirrorPvs::sets`) of back patch `patch` (stored under its
    /// front twin's index) and mirror cell (i, j): the one G numbering bake, lines and lookup use.
    pub fn g_set_index(&self, patch: u32, i: u32, j: u32) -> usize {
        (patch * self.cells_per_mirror() + j * self.mirror_grid + i) as usize
    }

    pub fn cell_id(&self, c: MirrorCell) -> u32 {
        self.base_id + c.mirror * self.cells_per_mirror() + c.j * self.mirror_grid + c.i
    }

    /// The mirror cell an id names, or `None` for polygon ids and the background.
    pub fn decode(&self, id: u32) -> Option<MirrorCell> {
        let k = id.checked_sub(self.base_id)?;
        let mirror = k / self.cells_per_mirror();
        if mirror >= self.mirrors {
            return None;
        }
        let r = k % self.cells_per_mirror();
        Some(MirrorCell { mirror, i: r % self.mirror_grid, j: r / self.mirror_grid })
    }

    /// The cell of mirror `m` containing point `p` (projected onto its rectangle, clamped).
    pub fn cell_at(&self, mirror: &Mirror, m: u32, p: Vec3) -> MirrorCell {
        let st = mirror.rect.param_of(p);
        let n = self.mirror_grid as f32;
        let c = |v: f32| ((v * n).floor() as i64).clamp(0, self.mirror_grid as i64 - 1) as u32;
        MirrorCell { mirror: m, i: c(st.x), j: c(st.y) }
    }

    /// Beam code of (mirror cell, front patch): unique over the whole scene.
    pub fn beam_code(&self, c: MirrorCell, patch: u32) -> u32 {
        ((c.mirror * self.cells_per_mirror() + c.j * self.mirror_grid + c.i) * self.patches_per_half_box()) + patch
    }

    pub fn decode_beam(&self, code: u32) -> (MirrorCell, u32) {
        let patch = code % self.patches_per_half_box();
        let k = code / self.patches_per_half_box();
        let mirror = k / self.cells_per_mirror();
        let r = k % self.cells_per_mirror();
        (MirrorCell { mirror, i: r % self.mirror_grid, j: r / self.mirror_grid }, patch)
    }

    /// The front half-box in the mirror's frame: (origin on the plane, unit u, unit v, unit n,
    /// extents along u, v, n).
    fn frame(&self, mirror: &Mirror) -> (Vec3, Vec3, Vec3, Vec3, Vec3) {
        let (w, h) = (mirror.rect.u.length(), mirror.rect.v.length());
        let side = w.max(h);
        let (u, v, n) = (mirror.rect.u / w, mirror.rect.v / h, mirror.plane.normal);
        let margin = self.margin * side;
        let origin = mirror.rect.origin - u * margin - v * margin;
        (origin, u, v, n, Vec3::new(w + 2.0 * margin, h + 2.0 * margin, self.depth * side))
    }

    /// The front patch through which the line from `x` (on the mirror) towards `towards`
    /// leaves the front half-box — beyond `towards` if it is inside the box (the paper's
    /// Fig. 3 case). `None` if the line does not go to the front side.
    pub fn exit_patch(&self, mirror: &Mirror, x: Vec3, towards: Vec3) -> Option<u32> {
        let (o, u, v, n, ext) = self.frame(mirror);
        let d = towards - x;
        let (p, dl) =
            (Vec3::new((x - o).dot(u), (x - o).dot(v), (x - o).dot(n)), Vec3::new(d.dot(u), d.dot(v), d.dot(n)));
        if dl.z <= 0.0 {
            return None;
        }
        // Exit distance along each axis (the start is inside the box).
        let exit = |a: usize| -> f32 {
            if dl[a] > 0.0 {
                (ext[a] - p[a]) / dl[a]
            } else if dl[a] < 0.0 {
                -p[a] / dl[a]
            } else {
                f32::INFINITY
            }
        };
        let (tx, ty, tz) = (exit(0), exit(1), exit(2));
        let t = tx.min(ty).min(tz).max(0.0);
        let q = p + dl * t;
        let g = self.patch_grid as f32;
        let cell = |a: f32, len: f32| ((a / len * g).floor() as i64).clamp(0, self.patch_grid as i64 - 1) as u32;
        // Faces: 0 the cap (n = depth), 1 / 2 the u sides (0 / max), 3 / 4 the v sides.
        let (face, a, b) = if tz <= tx && tz <= ty {
            (0, cell(q.x, ext.x), cell(q.y, ext.y))
        } else if tx <= ty {
            (if dl.x < 0.0 { 1 } else { 2 }, cell(q.y, ext.y), cell(q.z, ext.z))
        } else {
            (if dl.y < 0.0 { 3 } else { 4 }, cell(q.x, ext.x), cell(q.z, ext.z))
        };
        Some(face * self.patch_grid * self.patch_grid + b * self.patch_grid + a)
    }

    /// Back patch `patch` (the mirror image of front patch `patch`) as a rectangle.
    pub fn back_patch_rect(&self, mirror: &Mirror, patch: u32) -> crate::geometry::Rect3 {
        let (o, u, v, n, ext) = self.frame(mirror);
        let g = self.patch_grid;
        let face = patch / (g * g);
        let (a, b) = ((patch % (g * g)) % g, (patch % (g * g)) / g);
        let (fa, fb) = (a as f32 / g as f32, b as f32 / g as f32);
        let back_n = -n;
        let (origin, du, dv) = match face {
            0 => (o + back_n * ext.z, u * ext.x, v * ext.y),
            1 | 2 => (o + if face == 2 { u * ext.x } else { Vec3::ZERO }, v * ext.y, back_n * ext.z),
            _ => (o + if face == 4 { v * ext.y } else { Vec3::ZERO }, u * ext.x, back_n * ext.z),
        };
        crate::geometry::Rect3::new(origin + du * fa + dv * fb, du / g as f32, dv / g as f32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn scene() -> Scene {
        crate::scene::bundled("mirror-45")
    }

    #[test]
    fn cell_ids_round_trip_and_never_collide_with_polygons() {
        let s = scene();
        let l = MirrorLayout::new(&s, 10, 5);
        assert!(l.decode(s.polygon_count() as u32).is_none());
        assert!(l.decode(0).is_none());
        for j in 0..10 {
            for i in 0..10 {
                let c = MirrorCell { mirror: 0, i, j };
                let id = l.cell_id(c);
                assert!(id > s.polygon_count() as u32);
                assert_eq!(l.decode(id), Some(c));
                for p in [0, 7, 124] {
                    assert_eq!(l.decode_beam(l.beam_code(c, p)), (c, p));
                }
            }
        }
        assert!(l.decode(l.cell_id(MirrorCell { mirror: 0, i: 9, j: 9 }) + 1).is_none());
    }

    proptest! {
        #[test]
        fn exit_patch_is_where_the_line_leaves_and_mirrors_its_back_patch(s in 0.0f32..1.0, t in 0.0f32..1.0, e in prop::array::uniform3(-6.0f32..6.0)) {
            let sc = scene();
            let m = &sc.mirrors[0];
            let l = MirrorLayout::new(&sc, 10, 5);
            let x = m.rect.point_at(s, t);
            let eye = Vec3::from_array(e);
            prop_assume!(m.plane.signed_distance(eye) > 1e-3);
            let p = l.exit_patch(m, x, eye).unwrap();
            prop_assert!(p < l.patches_per_half_box());
            // The reflected line (from the mirror image of the eye through x, continued) passes
            // through the back patch: the back patch is the mirror image of the front one.
            let back = l.back_patch_rect(m, p);
            let virtual_eye = m.plane.reflect_point(eye);
            // The line x → virtual eye leaves the back half-box through `back`.
            let dir = virtual_eye - x;
            let bn = back.normal();
            let tt = (back.origin - x).dot(bn) / dir.dot(bn);
            let hit = x + dir * tt;
            let st = back.param_of(hit);
            prop_assert!(st.x > -1e-3 && st.x < 1.0 + 1e-3 && st.y > -1e-3 && st.y < 1.0 + 1e-3, "{st}");
        }
    }
}
