//! Off-axis frusta: an eye and a rectangle that is the image plane. Used by the bake (view-box
//! faces, mirror rectangles) on the GPU and by the ray-driven bake: one function for both.
//! Also the frustum planes of a clip matrix and the box-outside test that every culler uses
//! (raster chunks, bake chunks, the patch quadtree, the PVS lookup).

use glam::{Mat4, Vec2, Vec3, Vec4};

use super::aabb::Aabb;
use super::camera::{pixel_center_ndc, Ray};
use super::rect::Rect3;

/// The pyramid from `eye` through `rect`, as an image of `width × height` pixels: pixel x grows
/// along `rect.u`, pixel y = 0 is the `rect.origin + rect.v` edge, so pixel blocks map to fixed
/// sub-rectangles of `rect` whatever the eye.
#[derive(Clone, Copy, Debug)]
pub struct OffAxisFrustum {
    pub eye: Vec3,
    pub rect: Rect3,
    pub width: u32,
    pub height: u32,
    /// Near-plane distance from the eye, along the rectangle's normal (towards the rectangle).
    /// Equal to [`OffAxisFrustum::plane_distance`] it clips everything before the rectangle.
    pub near: f32,
    /// Where each pixel is sampled, as an offset from its centre in pixels (each component in
    /// [−0.5, 0.5)): zero samples the centres. The rays and the clip matrix both follow it, so
    /// the GPU pass and the rays still see the same point, and it stays inside its pixel, so a
    /// pixel block still maps to its sub-rectangle of `rect` (the bake moves it per eye point to
    /// cover each texel, docs/METHOD.md §8).
    pub jitter: Vec2,
}

impl OffAxisFrustum {
    /// Distance from the eye to the rectangle's plane (positive).
    pub fn plane_distance(&self) -> f32 {
        (self.rect.origin - self.eye).dot(self.towards_normal())
    }

    /// The rectangle's unit normal oriented from the eye towards the plane.
    pub fn towards_normal(&self) -> Vec3 {
        let n = self.rect.normal();
        if (self.rect.origin - self.eye).dot(n) >= 0.0 {
            n
        } else {
            -n
        }
    }

    /// World → clip, reversed-Z: ndc.xy are the rectangle's (s, t) mapped to [−1, 1], and
    /// depth = near / (distance along the normal). Winding may flip with the rectangle's
    /// orientation: the passes that use it draw without culling.
    pub fn clip_from_world(&self) -> Mat4 {
        let n = self.towards_normal();
        let dist = self.plane_distance();
        let u2 = self.rect.u.length_squared();
        let v2 = self.rect.v.length_squared();
        let p = self.eye;
        let po = p - self.rect.origin;
        // w = ((X − P)·n) / D
        let w_row = (n / dist).extend(-n.dot(p) / dist);
        // s·w = [ (P − O)·u · w + (X − P)·u ] / |u|²
        let sw_row = (po.dot(self.rect.u) * w_row + (self.rect.u).extend(-self.rect.u.dot(p))) / u2;
        let tw_row = (po.dot(self.rect.v) * w_row + (self.rect.v).extend(-self.rect.v.dot(p))) / v2;
        // Each pixel's sample point is moved onto the pixel's centre (where the rasteriser
        // samples): ndc −= the jitter in ndc units (pixel_point_ndc's axes: x right, y up).
        let shift = Vec2::new(2.0 * self.jitter.x / self.width as f32, -2.0 * self.jitter.y / self.height as f32);
        let x_row = 2.0 * sw_row - w_row - shift.x * w_row;
        let y_row = 2.0 * tw_row - w_row - shift.y * w_row;
        let z_row = Vec4::new(0.0, 0.0, 0.0, self.near / dist);
        Mat4::from_cols(x_row, y_row, z_row, w_row).transpose()
    }

    /// The ray from the eye through pixel (x, y)'s sample point: its centre moved by
    /// [`OffAxisFrustum::jitter`] (unit direction).
    pub fn pixel_ray(&self, x: u32, y: u32) -> Ray {
        if self.jitter == Vec2::ZERO {
            return self.ray_through_ndc(pixel_center_ndc(x, y, self.width, self.height));
        }
        self.ray_at(Vec2::new(x as f32 + 0.5, y as f32 + 0.5) + self.jitter)
    }

    /// The ray from the eye through image point `p` (pixel units from the top-left corner,
    /// [`super::camera::pixel_point_ndc`]; not jittered).
    pub fn ray_at(&self, p: glam::Vec2) -> Ray {
        self.ray_through_ndc(super::camera::pixel_point_ndc(p, self.width, self.height))
    }

    fn ray_through_ndc(&self, ndc: glam::Vec2) -> Ray {
        let target = self.rect.point_at((ndc.x + 1.0) * 0.5, (ndc.y + 1.0) * 0.5);
        Ray { origin: self.eye, dir: (target - self.eye).normalize() }
    }

    /// Along-ray distance at which the pixel ray crosses the near plane.
    pub fn near_t(&self, ray: &Ray) -> f32 {
        self.near / ray.dir.dot(self.towards_normal()).max(1e-30)
    }
}

/// Plane `p`'s value (`n·x + d`) at the corner of `b` furthest along its normal (`far`), or least
/// far: the box is wholly outside where the far corner's is negative, wholly inside where the
/// near corner's is not (the one corner rule of every box-against-plane test).
#[inline]
pub fn box_corner_distance(p: &[f64; 4], b: &Aabb, far: bool) -> f64 {
    let pick = |n: f64, lo: f32, hi: f32| if (n >= 0.0) == far { hi } else { lo } as f64;
    p[0] * pick(p[0], b.min.x, b.max.x)
        + p[1] * pick(p[1], b.min.y, b.max.y)
        + p[2] * pick(p[2], b.min.z, b.max.z)
        + p[3]
}

/// Is the box entirely on the negative side of one of the planes (`n·x + d < 0`)?
pub fn box_outside(planes: &[[f64; 4]], b: &Aabb) -> bool {
    planes.iter().any(|p| box_corner_distance(p, b, true) < 0.0)
}

/// The index of the near plane (w − z ≥ 0) among [`frustum_planes`]'.
pub const NEAR_PLANE: usize = 4;

/// Frustum planes (n·x + d ≥ 0 inside) of a reversed-Z infinite clip matrix: left, right,
/// bottom, top, near.
pub fn frustum_planes(clip: &glam::DMat4) -> Vec<[f64; 4]> {
    let r = |i: usize| glam::DVec4::new(clip.x_axis[i], clip.y_axis[i], clip.z_axis[i], clip.w_axis[i]);
    let (r0, r1, r2, r3) = (r(0), r(1), r(2), r(3));
    [r3 + r0, r3 - r0, r3 + r1, r3 - r1, r3 - r2].iter().map(|p| p.to_array()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::camera::ndc_to_pixel;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn pixel_rays_project_back_to_their_pixels(ex in -0.9f32..0.9, ey in -0.9f32..0.9, ez in 0.1f32..3.0, x in 0u32..16, y in 0u32..16, flip in any::<bool>(), jx in -0.5f32..0.5, jy in -0.5f32..0.5) {
            let rect = if flip {
                Rect3::new(Vec3::new(1.0, -1.0, 0.0), Vec3::new(-2.0, 0.0, 0.0), Vec3::new(0.0, 2.0, 0.0))
            } else {
                Rect3::new(Vec3::new(-1.0, -1.0, 0.0), Vec3::new(2.0, 0.0, 0.0), Vec3::new(0.0, 2.0, 0.0))
            };
            let f = OffAxisFrustum { eye: Vec3::new(ex, ey, ez), rect, width: 16, height: 16, near: 0.01, jitter: Vec2::new(jx, jy) };
            let r = f.pixel_ray(x, y);
            let m = f.clip_from_world();
            // Unjittered, the same ray goes through the jittered point of the pixel.
            let plain = OffAxisFrustum { jitter: Vec2::ZERO, ..f }.clip_from_world();
            let c = plain * (r.origin + 2.0 * r.dir).extend(1.0);
            let p = ndc_to_pixel(c.truncate().truncate() / c.w, 16, 16);
            prop_assert!((p.x - x as f32 - jx).abs() < 1e-2 && (p.y - y as f32 - jy).abs() < 1e-2, "{p}");
            for t in [0.5f32, 2.0, 9.0] {
                let c = m * (r.origin + t * r.dir).extend(1.0);
                prop_assert!(c.w > 0.0);
                let ndc = c.truncate() / c.w;
                let p = ndc_to_pixel(ndc.truncate(), 16, 16);
                prop_assert!((p.x - x as f32).abs() < 1e-2 && (p.y - y as f32).abs() < 1e-2, "{p}");
                let depth_along = (r.dir * t).dot(f.towards_normal());
                prop_assert!((ndc.z - f.near / depth_along).abs() < 1e-5);
            }
        }
    }

    #[test]
    fn near_at_plane_distance_clips_before_the_rect() {
        let rect = Rect3::new(Vec3::new(-1.0, -1.0, 0.0), Vec3::X * 2.0, Vec3::Y * 2.0);
        let mut f =
            OffAxisFrustum { eye: Vec3::new(0.0, 0.0, 2.0), rect, width: 8, height: 8, near: 0.0, jitter: Vec2::ZERO };
        f.near = f.plane_distance();
        assert!((f.near - 2.0).abs() < 1e-6);
        let m = f.clip_from_world();
        let on_plane = m * Vec3::new(0.2, 0.3, 0.0).extend(1.0);
        assert!((on_plane.z / on_plane.w - 1.0).abs() < 1e-6);
        let before = m * Vec3::new(0.0, 0.0, 1.0).extend(1.0);
        assert!(before.z / before.w > 1.0, "in front of the rect must be clipped");
    }
}
