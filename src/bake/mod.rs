//! The precomputation of the paper (docs/METHOD.md §2–§4): map F sampled to convergence per
//! view cell with the incident mirror beams, map G per mirror seen, from an ID source (the GPU
//! ID pass or rays), written as a [`crate::pvs::PvsDatabase`]; bakes cached by content.
//!
//! Dependencies run one way: `cache` → `run` → (`direct`, `reflected`) → (`lines`, `refine`) →
//! `global` → `source`; `reflected` also uses `direct`'s sampling helpers (Halton, texel jitter,
//! block borders).

pub mod cache;
pub mod convergence;
pub mod direct;
pub mod global;
pub mod lines;
pub mod refine;
pub mod reflected;
pub mod run;
pub mod source;

pub use cache::{cached_bake, CachedBake};
pub use direct::{bake_cell, CellBake, EyePoints};
pub use reflected::bake_mirror;
pub use run::{bake, bake_with, sidecar_path, write_database, BakeReport, Skipped};
pub use source::{make_source, IdSource, RayIdSource, SourceChoice};
