//! The production pipeline's GPU side on wgpu: a headless device, the scene uploaded once, the
//! raster frame (brute-force, frustum-culled or caller-chosen sets, planar mirrors through the
//! stencil) and the bake's ID pass.
//!
//! Architecture invariant: the GPU module reads the scene, the shading mesh and its diffuse
//! values from [`crate::world::World`] and the camera/reflection math from
//! [`crate::geometry`]; it never re-derives them, and it never depends on `bake` or `walk`.

pub mod chunks;
pub mod context;
pub mod frame;
pub mod id_pass;
pub mod readback;
pub mod texture;
pub mod uniforms;
pub mod upload;

pub use context::{AdapterReport, DeviceKind, GpuContext};
pub use frame::{FrameMode, OcclusionStats, RasterMode, RasterStats, Renderer, SetUnit, VisibleSet};
pub use id_pass::IdPass;
