//! View cells (a grid over the manifest's view region), their view boxes (the cell scaled by
//! k, docs/METHOD.md §2), and the six faces of a box as image planes seen from inside.

use glam::Vec3;

use crate::geometry::{Aabb, Rect3};
use crate::pvs::params::BakeParams;

/// The view region cut into `dims[0] × dims[1] × dims[2]` cells, x fastest.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CellGrid {
    pub region: Aabb,
    pub dims: [u32; 3],
}

impl CellGrid {
    pub fn new(region: Aabb, dims: [u32; 3]) -> Self {
        debug_assert!(dims.iter().all(|&d| d > 0), "CellGrid: zero dimension");
        CellGrid { region, dims }
    }

    pub fn cell_count(&self) -> usize {
        (self.dims[0] * self.dims[1] * self.dims[2]) as usize
    }

    pub fn cell_coords(&self, index: usize) -> [u32; 3] {
        let i = index as u32;
        [i % self.dims[0], (i / self.dims[0]) % self.dims[1], i / (self.dims[0] * self.dims[1])]
    }

    pub fn cell_bounds(&self, index: usize) -> Aabb {
        let c = self.cell_coords(index);
        let size = self.region.size() / Vec3::new(self.dims[0] as f32, self.dims[1] as f32, self.dims[2] as f32);
        let min = self.region.min + size * Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32);
        Aabb::new(min, min + size)
    }

    /// The cell containing `p`, or `None` outside the region. Points on an inner boundary
    /// belong to the higher cell; points on the region's max face to the last cell.
    pub fn locate(&self, p: Vec3) -> Option<usize> {
        if !p.is_finite() || !self.region.contains(p) {
            return None;
        }
        let rel = (p - self.region.min) / self.region.size().max(Vec3::splat(f32::MIN_POSITIVE));
        let mut c = [0u32; 3];
        for a in 0..3 {
            c[a] = ((rel[a] * self.dims[a] as f32).floor() as i64).clamp(0, self.dims[a] as i64 - 1) as u32;
        }
        Some((c[0] + self.dims[0] * (c[1] + self.dims[1] * c[2])) as usize)
    }

    /// The view box of a cell: the cell scaled by `k ≥ 1` about its centre, so an eye in the
    /// cell never touches the box's faces.
    pub fn view_box(&self, index: usize, k: f32) -> Aabb {
        self.cell_bounds(index).scaled(k)
    }
}

/// The six faces of a box, in this order: +x, −x, +y, −y, +z, −z.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Face {
    PosX,
    NegX,
    PosY,
    NegY,
    PosZ,
    NegZ,
}

pub const FACES: [Face; 6] = [Face::PosX, Face::NegX, Face::PosY, Face::NegY, Face::PosZ, Face::NegZ];

/// The face patch (index within a cell's sets: face-major, then row-major from the top row)
/// that texel (x, y) of face `face`'s image belongs to, with `params.face_grid` patches of
/// `face_res / face_grid` texels per side.
#[inline]
pub fn texel_patch(params: &BakeParams, face: usize, x: u32, y: u32) -> usize {
    let g = params.face_grid;
    let s = params.face_res / g;
    face * (g * g) as usize + ((y / s) * g + x / s) as usize
}

/// The rectangle of face patch `patch` ([`texel_patch`]'s numbering) of view box `vbox` split
/// g × g per face.
pub fn patch_rect(vbox: &Aabb, g: u32, patch: u32) -> Rect3 {
    let (f, ij) = (patch / (g * g), patch % (g * g));
    let (i, j) = (ij % g, ij / g);
    FACES[f as usize].rect(vbox).sub_rect(i, g - 1 - j, g, g)
}

/// The face patch through which the line from `p` (inside view box `vb`) along `d` leaves the
/// box: the patch whose texel block the face image from `p` shows that direction in.
pub fn exit_patch(params: &BakeParams, vb: &Aabb, p: Vec3, d: Vec3) -> Option<usize> {
    let mut best = (f32::INFINITY, usize::MAX);
    for a in 0..3 {
        let t = if d[a] > 0.0 {
            (vb.max[a] - p[a]) / d[a]
        } else if d[a] < 0.0 {
            (vb.min[a] - p[a]) / d[a]
        } else {
            continue;
        };
        // FACES is [+X, −X, +Y, −Y, +Z, −Z].
        if t < best.0 {
            best = (t, 2 * a + (d[a] < 0.0) as usize);
        }
    }
    let (t, f) = best;
    if !(t.is_finite() && t >= 0.0) {
        return None;
    }
    let rect = FACES[f].rect(vb);
    let rel = p + d * t - rect.origin;
    let (s, tt) = (rel.dot(rect.u) / rect.u.length_squared(), rel.dot(rect.v) / rect.v.length_squared());
    let res = params.face_res;
    let texel = |c: f32| ((c * res as f32).floor() as i64).clamp(0, res as i64 - 1) as u32;
    // Pixel x grows along u; row 0 is the rect's origin + v edge.
    Some(texel_patch(params, f, texel(s), texel(1.0 - tt)))
}

impl Face {
    /// The face of `b` as an image plane (u × v points out of the box): pixel x grows along
    /// `u`, pixel y = 0 is the `origin + v` edge ([`crate::geometry::OffAxisFrustum`]'s
    /// convention), so pixel block (i, j) of a g × g split is `rect.sub_rect(i, g − 1 − j, g, g)`
    /// whatever the eye.
    pub fn rect(self, b: &Aabb) -> Rect3 {
        let (lo, hi) = (b.min, b.max);
        let s = hi - lo;
        match self {
            Face::PosX => Rect3::new(Vec3::new(hi.x, lo.y, hi.z), Vec3::new(0.0, 0.0, -s.z), Vec3::new(0.0, s.y, 0.0)),
            Face::NegX => Rect3::new(Vec3::new(lo.x, lo.y, lo.z), Vec3::new(0.0, 0.0, s.z), Vec3::new(0.0, s.y, 0.0)),
            Face::PosY => Rect3::new(Vec3::new(lo.x, hi.y, hi.z), Vec3::new(s.x, 0.0, 0.0), Vec3::new(0.0, 0.0, -s.z)),
            Face::NegY => Rect3::new(Vec3::new(lo.x, lo.y, lo.z), Vec3::new(s.x, 0.0, 0.0), Vec3::new(0.0, 0.0, s.z)),
            Face::PosZ => Rect3::new(Vec3::new(lo.x, lo.y, hi.z), Vec3::new(s.x, 0.0, 0.0), Vec3::new(0.0, s.y, 0.0)),
            Face::NegZ => Rect3::new(Vec3::new(hi.x, lo.y, lo.z), Vec3::new(-s.x, 0.0, 0.0), Vec3::new(0.0, s.y, 0.0)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn grid() -> CellGrid {
        CellGrid::new(Aabb::new(Vec3::new(-1.0, 0.0, 2.0), Vec3::new(9.0, 2.0, 12.0)), [10, 1, 5])
    }

    proptest! {
        #[test]
        fn locate_finds_the_cell_whose_bounds_contain_the_point(x in -1.0f32..9.0, y in 0.0f32..2.0, z in 2.0f32..12.0) {
            let g = grid();
            let p = Vec3::new(x, y, z);
            let c = g.locate(p).unwrap();
            prop_assert!(g.cell_bounds(c).scaled(1.0 + 1e-4).contains(p));
            prop_assert!(g.view_box(c, 3.0).contains(p));
        }
    }

    #[test]
    fn boundaries_and_outside() {
        let g = grid();
        assert_eq!(g.cell_count(), 50);
        assert_eq!(g.locate(g.region.min), Some(0));
        assert_eq!(g.locate(g.region.max), Some(49));
        assert_eq!(g.locate(Vec3::new(0.0, 1.0, 2.0)), Some(1), "an inner boundary belongs to the higher cell");
        assert_eq!(g.locate(Vec3::new(9.01, 1.0, 5.0)), None);
        assert_eq!(g.locate(Vec3::new(f32::NAN, 1.0, 5.0)), None);
        for i in 0..50 {
            assert_eq!(g.locate(g.cell_bounds(i).center()), Some(i));
        }
    }

    #[test]
    fn faces_face_inwards_and_tile_the_box() {
        let b = Aabb::new(Vec3::new(0.0, 0.0, 0.0), Vec3::new(2.0, 4.0, 6.0));
        let centre = b.center();
        let mut area = 0.0;
        for f in FACES {
            let r = f.rect(&b);
            // Every face has u × v pointing outwards (one orientation for all six).
            assert!(r.normal().dot(r.center() - centre) > 0.0, "{f:?}");
            for c in r.corners() {
                assert!(b.scaled(1.0 + 1e-5).contains(c));
            }
            area += r.area();
        }
        assert!((area - 2.0 * (2.0 * 4.0 + 4.0 * 6.0 + 2.0 * 6.0)).abs() < 1e-4);
    }

    #[test]
    fn exit_patch_is_the_patch_whose_texels_show_that_direction() {
        let g = grid();
        let params = BakeParams::preset(crate::pvs::Preset::Paper, g.dims, 10, 10, 5);
        let mut rng = crate::util::Rng::new(5);
        let cell = 7;
        let vb = g.view_box(cell, params.box_scale);
        let b = g.cell_bounds(cell);
        let res = params.face_res;
        for _ in 0..400 {
            let eye = b.min + b.size() * Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32());
            let f = rng.below(6) as usize;
            let (x, y) = (rng.below(res), rng.below(res));
            let fr = crate::geometry::OffAxisFrustum {
                eye,
                rect: FACES[f].rect(&vb),
                width: res,
                height: res,
                near: 0.0,
                jitter: glam::Vec2::ZERO,
            };
            let r = fr.pixel_ray(x, y);
            assert_eq!(
                exit_patch(&params, &vb, eye, r.dir),
                Some(texel_patch(&params, f, x, y)),
                "face {f} texel ({x}, {y})"
            );
        }
    }

    /// A line from anywhere in a cell to a point of patch `p`'s rectangle leaves the view box
    /// through patch `p`: the set a uniform line sample lands in is the patch it was drawn for.
    #[test]
    fn a_line_to_a_patch_leaves_the_view_box_through_it() {
        let params = BakeParams::preset(crate::pvs::Preset::Accurate, [3, 2, 4], 10, 4, 3);
        let grid = CellGrid::new(Aabb::new(Vec3::new(-2.0, 0.0, 1.0), Vec3::new(7.0, 3.0, 9.0)), params.cells);
        let mut rng = crate::util::Rng::new(11);
        for k in 0..2000 {
            let cell = rng.below(grid.cell_count() as u32) as usize;
            let (b, vbox) = (grid.cell_bounds(cell), grid.view_box(cell, params.box_scale));
            let o = b.min + b.size() * Vec3::new(rng.next_f32(), rng.next_f32(), rng.next_f32()) * 0.998 + 0.001;
            let patch = rng.below(params.patches_per_cell() as u32);
            // Away from the patch's own border, where rounding may pick the neighbour.
            let (s, t) = (rng.next_f32() * 0.98 + 0.01, rng.next_f32() * 0.98 + 0.01);
            let target = patch_rect(&vbox, params.face_grid, patch).point_at(s, t);
            let got = exit_patch(&params, &vbox, o, (target - o).normalize());
            assert_eq!(got, Some(patch as usize), "line {k}: cell {cell}, from {o} to {target}");
        }
    }
}
