//! The ground truth: an exact ray tracer over the BVH (mirror reflections to a maximum depth,
//! the shading model of docs/CONVENTIONS.md) and from-region visibility by ray sampling.
//!
//! Architecture invariant: the tracer never depends on the GPU module.

pub mod frame;
pub mod orientation;
pub mod region;
pub mod solid;

pub use frame::{trace_frame, trace_ndc, trace_path, Frame, TraceStats};
pub use orientation::{Orientation, Side};
pub use region::{visible_from_region, Region, RegionQuery, RegionVisibility};
pub use solid::{free_space_testable, inside_solid};
