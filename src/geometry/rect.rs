//! Rectangles in 3-D: view-box faces, mirror rectangles, half-box patches.

use glam::{Vec2, Vec3};
use serde::{Deserialize, Serialize};

/// A rectangle `origin + s·u + t·v`, s, t ∈ [0, 1]; `u` and `v` are orthogonal edge vectors.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Rect3 {
    pub origin: Vec3,
    pub u: Vec3,
    pub v: Vec3,
}

impl Rect3 {
    pub fn new(origin: Vec3, u: Vec3, v: Vec3) -> Self {
        debug_assert!(origin.is_finite() && u.is_finite() && v.is_finite(), "Rect3::new: non-finite");
        Rect3 { origin, u, v }
    }

    pub fn point_at(&self, s: f32, t: f32) -> Vec3 {
        self.origin + s * self.u + t * self.v
    }

    pub fn normal(&self) -> Vec3 {
        self.u.cross(self.v).normalize_or_zero()
    }

    pub fn area(&self) -> f32 {
        self.u.cross(self.v).length()
    }

    pub fn center(&self) -> Vec3 {
        self.point_at(0.5, 0.5)
    }

    pub fn corners(&self) -> [Vec3; 4] {
        [self.point_at(0.0, 0.0), self.point_at(1.0, 0.0), self.point_at(1.0, 1.0), self.point_at(0.0, 1.0)]
    }

    /// (s, t) of the orthogonal projection of `p` onto the rectangle's plane.
    pub fn param_of(&self, p: Vec3) -> Vec2 {
        let d = p - self.origin;
        Vec2::new(d.dot(self.u) / self.u.length_squared(), d.dot(self.v) / self.v.length_squared())
    }

    /// The sub-rectangle (i, j) of an n_s × n_t grid (i along u, j along v).
    pub fn sub_rect(&self, i: u32, j: u32, n_s: u32, n_t: u32) -> Rect3 {
        let du = self.u / n_s as f32;
        let dv = self.v / n_t as f32;
        Rect3::new(self.origin + i as f32 * du + j as f32 * dv, du, dv)
    }
}
