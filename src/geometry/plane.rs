//! Planes and the reflection about them: the single owner of mirror math for the tracer and the
//! GPU pipeline alike.

use glam::{DMat4, DVec3, Mat4, Vec3};
use serde::{Deserialize, Serialize};

/// An oriented plane: a point on it and a unit normal pointing to its front side.
///
/// Keeping a point (rather than the offset `d`) keeps reflections accurate for geometry far
/// from the origin but near the plane: `(p - point)` is small where it matters.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Plane {
    pub point: Vec3,
    pub normal: Vec3,
}

impl Plane {
    /// # Panics
    /// In debug builds, if the input is not finite or the normal is not unit length.
    pub fn new(point: Vec3, normal: Vec3) -> Self {
        debug_assert!(point.is_finite() && normal.is_finite(), "Plane::new: non-finite input");
        debug_assert!((normal.length() - 1.0).abs() < 1e-4, "Plane::new: normal not unit");
        Plane { point, normal }
    }

    /// Signed distance, positive on the front (normal) side.
    pub fn signed_distance(&self, p: Vec3) -> f32 {
        (p - self.point).dot(self.normal)
    }

    /// [`Plane::signed_distance`] in f64, for eyes mirrored through chains of planes.
    pub fn signed_distance_f64(&self, p: DVec3) -> f64 {
        (p - self.point.as_dvec3()).dot(self.normal.as_dvec3())
    }

    /// `[n, −n·point]`: the plane as `n·x + d`, positive in front (for half-space tests).
    pub fn equation_f64(&self) -> [f64; 4] {
        let n = self.normal.as_dvec3();
        [n.x, n.y, n.z, -n.dot(self.point.as_dvec3())]
    }

    pub fn reflect_point(&self, p: Vec3) -> Vec3 {
        p - 2.0 * self.signed_distance(p) * self.normal
    }

    pub fn reflect_dir(&self, d: Vec3) -> Vec3 {
        d - 2.0 * d.dot(self.normal) * self.normal
    }

    /// [`Plane::reflect_dir`] in f64 (the mismatch classifier re-traces reflected rays in f64).
    pub fn reflect_dir_f64(&self, d: DVec3) -> DVec3 {
        let n = self.normal.as_dvec3();
        d - 2.0 * d.dot(n) * n
    }

    /// The reflection as a 4×4 matrix (computed in f64, then rounded once), for the GPU.
    pub fn reflection_matrix(&self) -> Mat4 {
        self.reflection_matrix_f64().as_mat4()
    }

    pub fn reflection_matrix_f64(&self) -> DMat4 {
        let n = self.normal.as_dvec3().normalize();
        let o = self.point.as_dvec3();
        let linear = glam::DMat3::IDENTITY - 2.0 * outer(n, n);
        let t = o - linear * o;
        DMat4::from_cols(linear.x_axis.extend(0.0), linear.y_axis.extend(0.0), linear.z_axis.extend(0.0), t.extend(1.0))
    }

    /// Parameter `t` where `origin + t·dir` meets the plane, if not parallel.
    pub fn intersect_ray(&self, origin: Vec3, dir: Vec3) -> Option<f32> {
        let denom = dir.dot(self.normal);
        if denom.abs() < 1e-30 {
            return None;
        }
        Some((self.point - origin).dot(self.normal) / denom)
    }
}

fn outer(a: DVec3, b: DVec3) -> glam::DMat3 {
    glam::DMat3::from_cols(a * b.x, a * b.y, a * b.z)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn unit(v: [f32; 3]) -> Option<Vec3> {
        let v = Vec3::from_array(v);
        (v.length() > 1e-2).then(|| v.normalize())
    }

    proptest! {
        #[test]
        fn reflect_twice_is_identity(n in prop::array::uniform3(-1.0f32..1.0), o in prop::array::uniform3(-100.0f32..100.0), p in prop::array::uniform3(-100.0f32..100.0)) {
            let Some(n) = unit(n) else { return Ok(()) };
            let plane = Plane::new(Vec3::from_array(o), n);
            let p = Vec3::from_array(p);
            let back = plane.reflect_point(plane.reflect_point(p));
            prop_assert!((back - p).length() <= 1e-4 * (1.0 + p.length() + plane.point.length()));
            let m = plane.reflection_matrix_f64();
            let twice = m * m;
            prop_assert!(twice.abs_diff_eq(DMat4::IDENTITY, 1e-9));
        }

        #[test]
        fn reflection_preserves_distances_and_flips_orientation(n in prop::array::uniform3(-1.0f32..1.0), o in prop::array::uniform3(-10.0f32..10.0), a in prop::array::uniform3(-10.0f32..10.0), b in prop::array::uniform3(-10.0f32..10.0)) {
            let Some(n) = unit(n) else { return Ok(()) };
            let plane = Plane::new(Vec3::from_array(o), n);
            let (a, b) = (Vec3::from_array(a), Vec3::from_array(b));
            let d0 = a.distance(b);
            let d1 = plane.reflect_point(a).distance(plane.reflect_point(b));
            prop_assert!((d0 - d1).abs() <= 1e-4 * (1.0 + d0));
            let m = plane.reflection_matrix_f64();
            prop_assert!((glam::DMat3::from_mat4(m).determinant() + 1.0).abs() < 1e-9);
            // The matrix and the point function agree.
            let pm = m.transform_point3(a.as_dvec3()).as_vec3();
            prop_assert!((pm - plane.reflect_point(a)).length() <= 1e-4 * (1.0 + a.length()));
            // Points on the plane stay put.
            let on = a - plane.signed_distance(a) * n;
            prop_assert!((plane.reflect_point(on) - on).length() <= 1e-4 * (1.0 + on.length()));
        }
    }
}
