//! The camera and pixel conventions (docs/CONVENTIONS.md), owned here and nowhere else.
//!
//! Right-handed, y up, look-at view, **reversed-Z infinite** perspective (depth = near / view
//! depth, in (0, 1]), pixel (0, 0) at the top left, pixel centres at +0.5. The tracer's primary
//! ray of a pixel goes from the eye through the pixel centre; the GPU rasterises with
//! [`Camera::view_projection`]: both describe the same pinhole.

use glam::{Mat4, Vec2, Vec3, Vec4};
use serde::{Deserialize, Serialize};

/// A ray with a unit direction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    pub origin: Vec3,
    pub dir: Vec3,
}

/// NDC of the centre of pixel (x, y) in a w × h image (docs/CONVENTIONS.md).
#[inline]
pub fn pixel_center_ndc(x: u32, y: u32, w: u32, h: u32) -> Vec2 {
    pixel_point_ndc(Vec2::new(x as f32 + 0.5, y as f32 + 0.5), w, h)
}

/// NDC of the image point `p` in pixel units from the top-left corner (pixel (x, y) spans
/// [x, x + 1] × [y, y + 1]; its centre is (x + 0.5, y + 0.5)).
#[inline]
pub fn pixel_point_ndc(p: Vec2, w: u32, h: u32) -> Vec2 {
    Vec2::new(p.x / w as f32 * 2.0 - 1.0, 1.0 - p.y / h as f32 * 2.0)
}

/// [`pixel_point_ndc`] in f64 (the mismatch classifier moves sample points by fractions of a
/// pixel as small as 1e-4).
#[inline]
pub fn pixel_point_ndc_f64(p: glam::DVec2, w: u32, h: u32) -> glam::DVec2 {
    glam::DVec2::new(p.x / w as f64 * 2.0 - 1.0, 1.0 - p.y / h as f64 * 2.0)
}

/// The image point, in pixel units from the top-left corner, of an NDC point: the inverse of
/// [`pixel_point_ndc_f64`].
#[inline]
pub fn ndc_to_pixel_point_f64(ndc: glam::DVec2, w: u32, h: u32) -> glam::DVec2 {
    glam::DVec2::new((ndc.x + 1.0) / 2.0 * w as f64, (1.0 - ndc.y) / 2.0 * h as f64)
}

/// Continuous pixel coordinates of an NDC point (inverse of [`pixel_center_ndc`] minus 0.5).
#[inline]
pub fn ndc_to_pixel(ndc: Vec2, w: u32, h: u32) -> Vec2 {
    Vec2::new((ndc.x + 1.0) * 0.5 * w as f32 - 0.5, (1.0 - ndc.y) * 0.5 * h as f32 - 0.5)
}

/// The largest camera coordinate: its square (1e36) still fits in f32.
pub const MAX_COORDINATE: f32 = 1e18;

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Camera {
    pub eye: Vec3,
    pub target: Vec3,
    pub up: Vec3,
    /// Vertical field of view in degrees.
    pub vfov_deg: f32,
    pub width: u32,
    pub height: u32,
    /// Near-plane distance along the view direction; nearer geometry is clipped by both
    /// pipelines.
    pub near: f32,
}

/// The camera's orthonormal frame.
#[derive(Clone, Copy, Debug)]
pub struct CameraBasis {
    pub right: Vec3,
    pub up: Vec3,
    pub forward: Vec3,
}

impl Camera {
    /// Checks that the camera is usable; the message names the offending field.
    pub fn validate(&self) -> Result<(), String> {
        for (name, v) in [("eye", self.eye), ("target", self.target), ("up", self.up)] {
            if !v.is_finite() {
                return Err(format!("camera {name} {v} is not finite"));
            }
            // Beyond this, squared lengths overflow f32 and a far eye reads as "target equals eye".
            if v.abs().max_element() > MAX_COORDINATE {
                return Err(format!("camera {name} {v} is too large: coordinates must be within ±{MAX_COORDINATE:e}"));
            }
        }
        let f = self.target - self.eye;
        if f.length() <= 1e-12 * (1.0 + self.eye.length()) {
            return Err("camera target equals eye".into());
        }
        if f.normalize().cross(self.up.normalize_or_zero()).length() < 1e-6 {
            return Err("camera up is parallel to the view direction (or zero)".into());
        }
        if !(self.vfov_deg > 0.0 && self.vfov_deg < 179.0) {
            return Err(format!("camera vfov {} must be in (0, 179) degrees", self.vfov_deg));
        }
        if self.width == 0 || self.height == 0 {
            return Err("camera image size must be non-zero".into());
        }
        if !(self.near > 0.0 && self.near.is_finite()) {
            return Err(format!("camera near {} must be positive", self.near));
        }
        Ok(())
    }

    pub fn basis(&self) -> CameraBasis {
        let forward = (self.target - self.eye).normalize();
        let right = forward.cross(self.up).normalize();
        let up = right.cross(forward);
        CameraBasis { right, up, forward }
    }

    pub fn aspect(&self) -> f32 {
        self.width as f32 / self.height as f32
    }

    /// tan(vfov / 2).
    pub fn tan_half_vfov(&self) -> f32 {
        (self.vfov_deg.to_radians() * 0.5).tan()
    }

    /// World → view (camera looks down −z).
    pub fn view(&self) -> Mat4 {
        let b = self.basis();
        let e = self.eye;
        Mat4::from_cols(
            Vec4::new(b.right.x, b.up.x, -b.forward.x, 0.0),
            Vec4::new(b.right.y, b.up.y, -b.forward.y, 0.0),
            Vec4::new(b.right.z, b.up.z, -b.forward.z, 0.0),
            Vec4::new(-b.right.dot(e), -b.up.dot(e), b.forward.dot(e), 1.0),
        )
    }

    /// View → clip, reversed-Z with the far plane at infinity.
    pub fn projection(&self) -> Mat4 {
        let f = 1.0 / self.tan_half_vfov();
        Mat4::from_cols(
            Vec4::new(f / self.aspect(), 0.0, 0.0, 0.0),
            Vec4::new(0.0, f, 0.0, 0.0),
            Vec4::new(0.0, 0.0, 0.0, -1.0),
            Vec4::new(0.0, 0.0, self.near, 0.0),
        )
    }

    pub fn view_projection(&self) -> Mat4 {
        self.projection() * self.view()
    }

    /// The same matrix computed in f64 (composed with reflections before one rounding to f32,
    /// which keeps scenes far from the origin usable).
    pub fn view_projection_f64(&self) -> glam::DMat4 {
        let eye = self.eye.as_dvec3();
        let forward = (self.target.as_dvec3() - eye).normalize();
        let right = forward.cross(self.up.as_dvec3()).normalize();
        let up = right.cross(forward);
        let view = glam::DMat4::from_cols(
            glam::DVec4::new(right.x, up.x, -forward.x, 0.0),
            glam::DVec4::new(right.y, up.y, -forward.y, 0.0),
            glam::DVec4::new(right.z, up.z, -forward.z, 0.0),
            glam::DVec4::new(-right.dot(eye), -up.dot(eye), forward.dot(eye), 1.0),
        );
        let f = 1.0 / (self.vfov_deg as f64).to_radians().mul_add(0.5, 0.0).tan();
        let aspect = self.width as f64 / self.height as f64;
        let proj = glam::DMat4::from_cols(
            glam::DVec4::new(f / aspect, 0.0, 0.0, 0.0),
            glam::DVec4::new(0.0, f, 0.0, 0.0),
            glam::DVec4::new(0.0, 0.0, 0.0, -1.0),
            glam::DVec4::new(0.0, 0.0, self.near as f64, 0.0),
        );
        proj * view
    }

    /// Distance of `p` along the view direction (what the near plane clips).
    pub fn view_depth(&self, p: Vec3) -> f32 {
        (p - self.eye).dot(self.basis().forward)
    }

    /// The ray through NDC point `ndc`.
    pub fn ray_through_ndc(&self, basis: &CameraBasis, ndc: Vec2) -> Ray {
        let th = self.tan_half_vfov();
        let d = basis.forward + ndc.x * th * self.aspect() * basis.right + ndc.y * th * basis.up;
        Ray { origin: self.eye, dir: d.normalize() }
    }

    /// [`Camera::ray_through_ndc`] in f64: (origin, unit direction), the same formula, for
    /// re-intersecting a pixel's ray without the tracer's f32 rounding.
    pub fn ray_through_ndc_f64(&self, ndc: glam::DVec2) -> (glam::DVec3, glam::DVec3) {
        let eye = self.eye.as_dvec3();
        let forward = (self.target.as_dvec3() - eye).normalize();
        let right = forward.cross(self.up.as_dvec3()).normalize();
        let up = right.cross(forward);
        let th = (self.vfov_deg as f64).to_radians().mul_add(0.5, 0.0).tan();
        let aspect = self.width as f64 / self.height as f64;
        let d = forward + ndc.x * th * aspect * right + ndc.y * th * up;
        (eye, d.normalize())
    }

    /// The primary ray of pixel (x, y): from the eye through the pixel centre.
    pub fn primary_ray(&self, x: u32, y: u32) -> Ray {
        self.ray_through_ndc(&self.basis(), pixel_center_ndc(x, y, self.width, self.height))
    }

    /// NDC of a world point, or `None` behind the eye.
    pub fn project(&self, p: Vec3) -> Option<Vec3> {
        let c = self.view_projection() * p.extend(1.0);
        (c.w > 0.0).then(|| c.truncate() / c.w)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn cam(eye: Vec3, target: Vec3, vfov: f32, w: u32, h: u32) -> Camera {
        Camera { eye, target, up: Vec3::Y, vfov_deg: vfov, width: w, height: h, near: 0.01 }
    }

    proptest! {
        #[test]
        fn centre_ray_passes_through_target(e in prop::array::uniform3(-50.0f32..50.0), t in prop::array::uniform3(-50.0f32..50.0), vfov in 10.0f32..120.0) {
            let c = cam(Vec3::from_array(e), Vec3::from_array(t), vfov, 64, 64);
            prop_assume!(c.validate().is_ok());
            prop_assume!((c.target - c.eye).normalize().y.abs() < 0.99);
            // Even-sized image: the centre lies between pixels; NDC (0, 0) is the target.
            let r = c.ray_through_ndc(&c.basis(), Vec2::ZERO);
            let to_target = (c.target - c.eye).normalize();
            prop_assert!(r.dir.dot(to_target) > 1.0 - 1e-5);
            // Odd-sized: the centre pixel's ray is the same ray.
            let c2 = Camera { width: 65, height: 33, ..c };
            let r2 = c2.primary_ray(32, 16);
            prop_assert!(r2.dir.dot(to_target) > 1.0 - 1e-5);
        }

        #[test]
        fn pixel_ndc_round_trips(x in 0u32..2000, y in 0u32..2000, w in 1u32..2000, h in 1u32..2000) {
            let (x, y) = (x % w, y % h);
            let p = ndc_to_pixel(pixel_center_ndc(x, y, w, h), w, h);
            prop_assert!((p.x - x as f32).abs() < 1e-2 && (p.y - y as f32).abs() < 1e-2);
        }

        #[test]
        fn f64_image_points_round_trip_and_agree_with_f32(px in 0.0f64..2000.0, py in 0.0f64..2000.0, w in 1u32..2000, h in 1u32..2000) {
            let p = glam::DVec2::new(px, py);
            let ndc = pixel_point_ndc_f64(p, w, h);
            prop_assert!((ndc_to_pixel_point_f64(ndc, w, h) - p).abs().max_element() < 1e-9);
            let single = pixel_point_ndc(p.as_vec2(), w, h);
            prop_assert!((ndc.as_vec2() - single).abs().max_element() < 1e-5 * (1.0 + ndc.abs().max_element() as f32));
        }

        #[test]
        fn primary_ray_projects_to_its_pixel(x in 0u32..320, y in 0u32..200, vfov in 20.0f32..100.0) {
            let c = cam(Vec3::new(1.0, 2.0, 3.0), Vec3::new(-4.0, 1.0, -2.0), vfov, 320, 200);
            let r = c.primary_ray(x, y);
            let ndc = c.project(r.origin + 7.0 * r.dir).unwrap();
            let p = ndc_to_pixel(ndc.truncate(), 320, 200);
            prop_assert!((p.x - x as f32).abs() < 1e-2 && (p.y - y as f32).abs() < 1e-2, "{p} vs {x},{y}");
            // Reversed-Z: depth = near / view depth.
            let d = c.view_depth(r.origin + 7.0 * r.dir);
            prop_assert!((ndc.z - c.near / d).abs() < 1e-6);
        }
    }

    #[test]
    fn pixel_zero_is_top_left() {
        let n = pixel_center_ndc(0, 0, 4, 2);
        assert!(n.x < 0.0 && n.y > 0.0);
        let c = cam(Vec3::ZERO, -Vec3::Z, 90.0, 4, 2);
        let r = c.primary_ray(0, 0);
        assert!(r.dir.x < 0.0 && r.dir.y > 0.0);
    }

    #[test]
    fn validate_names_bad_fields() {
        let mut c = cam(Vec3::ZERO, -Vec3::Z, 60.0, 4, 4);
        assert!(c.validate().is_ok());
        c.eye.x = f32::NAN;
        assert!(c.validate().unwrap_err().contains("eye"));
        let c = cam(Vec3::ZERO, Vec3::Y, 60.0, 4, 4);
        assert!(c.validate().unwrap_err().contains("parallel"));
    }
}
