//! Geometry shared by every stage: boxes, planes and the reflection about them, rectangles,
//! the camera and the off-axis frustum. Geometry does no I/O and never depends on the scene,
//! the tracer or the GPU module: they all call it.

pub mod aabb;
pub mod camera;
pub mod frustum;
pub mod plane;
pub mod rect;

pub use aabb::Aabb;
pub use camera::{pixel_center_ndc, Camera, Ray};
pub use frustum::{box_corner_distance, box_outside, frustum_planes, OffAxisFrustum, NEAR_PLANE};
pub use plane::Plane;
pub use rect::Rect3;
