//! Runtime culling of a view box's face patches (docs/METHOD.md §2): per face an implicit
//! quadtree over its g × g patches; a node whose pyramid (eye through the node's rectangle) is
//! outside the view frustum is dropped with its children, a node fully inside takes all of
//! them, only straddling nodes are refined.

use glam::{DVec3, Vec3};

use crate::geometry::Rect3;

/// Where a pyramid lies against one plane (n·x + d ≥ 0 is inside).
fn classify(eye: DVec3, corners: &[DVec3; 4], p: &[f64; 4]) -> (bool, bool) {
    let n = DVec3::new(p[0], p[1], p[2]);
    let apex = n.dot(eye) + p[3];
    let dirs = corners.map(|c| n.dot(c - eye));
    let scale = n.length() * corners.iter().map(|c| (*c - eye).length()).fold(0.0, f64::max);
    let eps = 1e-9 * scale.max(1e-30);
    // Outside: the apex is not inside and every edge ray heads away (so no point of the
    // infinite pyramid is inside). Inside: the apex is inside and every edge ray heads in.
    let outside = apex <= eps && dirs.iter().all(|&d| d < -eps);
    let inside = apex >= -eps && dirs.iter().all(|&d| d >= -eps);
    (outside, inside)
}

/// Patches (index `j · g + i`, j = image row as in [`super::sets::CellPvs`]) of `face`
/// whose pyramid from `eye` may meet the frustum `planes`. Appends to `out`.
pub fn visible_patches(eye: Vec3, face: &Rect3, g: u32, planes: &[[f64; 4]], out: &mut Vec<u32>) {
    let eye = eye.as_dvec3();
    // Patch (i, j_img) covers s ∈ [i/g, (i+1)/g], t ∈ [1 − (j+1)/g, 1 − j/g].
    fn node(
        eye: DVec3,
        face: &Rect3,
        g: u32,
        i0: u32,
        i1: u32,
        j0: u32,
        j1: u32,
        planes: &[[f64; 4]],
        all_in: bool,
        out: &mut Vec<u32>,
    ) {
        if i0 >= i1 || j0 >= j1 {
            return;
        }
        let mut fully_inside = all_in;
        if !all_in {
            let (s0, s1) = (i0 as f64 / g as f64, i1 as f64 / g as f64);
            let (t0, t1) = (1.0 - j1 as f64 / g as f64, 1.0 - j0 as f64 / g as f64);
            let (o, u, v) = (face.origin.as_dvec3(), face.u.as_dvec3(), face.v.as_dvec3());
            let corners = [o + u * s0 + v * t0, o + u * s1 + v * t0, o + u * s1 + v * t1, o + u * s0 + v * t1];
            fully_inside = true;
            for p in planes {
                let (outside, inside) = classify(eye, &corners, p);
                if outside {
                    return;
                }
                fully_inside &= inside;
            }
        }
        if fully_inside || (i1 - i0 == 1 && j1 - j0 == 1) {
            for j in j0..j1 {
                for i in i0..i1 {
                    out.push(j * g + i);
                }
            }
            return;
        }
        let (im, jm) = ((i0 + i1).div_ceil(2), (j0 + j1).div_ceil(2));
        for (a0, a1) in [(i0, im), (im, i1)] {
            for (b0, b1) in [(j0, jm), (jm, j1)] {
                if (a0, a1, b0, b1) != (i0, i1, j0, j1) {
                    node(eye, face, g, a0, a1, b0, b1, planes, false, out);
                }
            }
        }
    }
    node(eye, face, g, 0, g, 0, g, planes, false, out);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{Aabb, Camera};
    use crate::pvs::cells::FACES;
    use crate::util::Rng;

    /// Brute force: a patch is visible iff some ray from the eye through it lies in the
    /// frustum (sampled densely).
    fn sampled_visible(cam: &Camera, face: &Rect3, g: u32, rng: &mut Rng) -> Vec<bool> {
        let mut vis = vec![false; (g * g) as usize];
        for _ in 0..4000 {
            let (s, t) = (rng.next_f32(), rng.next_f32());
            let p = face.point_at(s, t);
            if let Some(ndc) = cam.project(p) {
                if ndc.x.abs() < 0.999 && ndc.y.abs() < 0.999 && ndc.z <= 1.0 {
                    let (i, j) = (((s * g as f32) as u32).min(g - 1), (((1.0 - t) * g as f32) as u32).min(g - 1));
                    vis[(j * g + i) as usize] = true;
                }
            }
        }
        vis
    }

    #[test]
    fn kept_patches_cover_everything_the_frustum_sees_and_cull_the_rest() {
        let b = Aabb::new(Vec3::new(-3.0, -3.0, -3.0), Vec3::new(3.0, 3.0, 3.0));
        let mut rng = Rng::new(11);
        let (mut kept, mut total) = (0, 0);
        for k in 0..40 {
            let eye = Vec3::new(rng.range_f32(-1.0, 1.0), rng.range_f32(-1.0, 1.0), rng.range_f32(-1.0, 1.0));
            let dir = Vec3::new(rng.range_f32(-1.0, 1.0), rng.range_f32(-0.5, 0.5), rng.range_f32(-1.0, 1.0));
            let cam = Camera {
                eye,
                target: eye + dir,
                up: Vec3::Y,
                vfov_deg: 40.0 + k as f32,
                width: 64,
                height: 48,
                near: 0.01,
            };
            let planes = crate::geometry::frustum_planes(&cam.view_projection_f64());
            for f in FACES {
                let face = f.rect(&b);
                let mut out = Vec::new();
                visible_patches(eye, &face, 10, &planes, &mut out);
                let sampled = sampled_visible(&cam, &face, 10, &mut rng);
                for (p, seen) in sampled.iter().enumerate() {
                    if *seen {
                        assert!(out.contains(&(p as u32)), "view {k} face {f:?}: patch {p} seen but culled");
                    }
                }
                kept += out.len();
                total += 100;
            }
        }
        // A 40–80° frustum sees a fraction of the 6 faces: most patches are culled.
        assert!(kept < total / 2, "kept {kept} of {total}");
    }
}
