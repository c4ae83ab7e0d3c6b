//! The production pipeline's raster core on wgpu: a headless device, the scene uploaded once,
//! ID/colour passes and brute-force planar mirrors through the stencil (the classic
//! virtual-image method), in `brute` and `frustum` modes.
//!
//! Architecture invariant: the GPU module reads the scene, the shading mesh and its diffuse
//! values from [`crate::world::World`] and the camera/reflection math from
//! [`crate::geometry`]; it never re-derives them.

pub mod context;
pub mod frame;
pub mod readback;
pub mod upload;

pub use context::{AdapterReport, GpuContext};
pub use frame::{RasterMode, RasterStats, Renderer, VisibleSet};
