//! The walkthrough (docs/METHOD.md §5): frames drawn from the baked database — the eye's cell, its
//! face patches culled by the quadtrees, the direct PVS and the reflected PVS of each mirror with
//! incident beams — next to the raster core's `brute` and `frustum` modes; camera paths, the
//! paper's Table 1.

pub mod frame;
pub mod path;
pub mod table1;
pub mod visible;

pub use frame::{FrameMode, FrameStats, WalkRenderer};
pub use visible::{Fallback, Fault, Lookup, PvsRuntime, PvsStats};
