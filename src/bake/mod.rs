//! The precomputation of the paper (ALGORITHM.md §2–§4), in progress: view cells and their
//! view boxes, face patches, and the ID sources (GPU ID buffer or ray tracer) that the F and G
//! bakes sample. See the issue list for what is still to come (beams, G, the database).

pub mod cells;
pub mod id_source;

pub use cells::{CellGrid, Face, FACES};
pub use id_source::{GpuIdSource, IdSource, RayIdSource};
