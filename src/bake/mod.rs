//! The precomputation of the paper (ALGORITHM.md §2–§4): view cells and their
//! view boxes, face patches, the ID sources (GPU ID buffer or ray tracer), map F sampled to
//! convergence with the incident mirror beams, map G per mirror seen, and the PVS database.

pub mod cache;
pub mod cells;
pub mod convergence;
pub mod database;
pub mod direct;
pub mod id_source;
pub mod mirrors;
pub mod params;
pub mod quadtree;
pub mod reflected;
pub mod run;

pub use cache::{cached_bake, make_source, CachedBake, SourceChoice};
pub use cells::{CellGrid, Face, FACES};
pub use database::PvsDatabase;
pub use direct::{bake_cell, CellBake, CellPvs, EyePoints};
pub use id_source::{GpuIdSource, IdSource, RayIdSource};
pub use params::{BakeParams, Preset};
pub use reflected::{bake_mirror, MirrorPvs};
pub use run::{bake, bake_with, sidecar_path, write_database, BakeReport};
