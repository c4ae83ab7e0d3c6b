//! The PVS vocabulary (docs/METHOD.md §2–§4), shared by the stage that writes it (`bake`) and
//! the stages that read it (`walk`, `verify`): view cells and their boxes' face patches, the
//! mirror layout (mirror cells, half-box patches, beam codes), the runtime patch quadtree, the
//! polygon clusters a looked-up set is widened to, the baked sets, the same sets in the scene's
//! draw clusters, and the database file.
//!
//! Architecture invariant: `pvs` never depends on `bake`, `gpu`, `walk` or `verify`.

pub mod cells;
pub mod clusters;
pub mod database;
pub mod draw_sets;
pub mod mirrors;
pub mod params;
pub mod quadtree;
pub mod runs;
pub mod sets;

pub use cells::{CellGrid, Face, FACES};
pub use clusters::Clusters;
pub use database::{PvsDatabase, SetIds};
pub use draw_sets::DrawSets;
pub use mirrors::MirrorLayout;
pub use params::{BakeParams, Preset, SourceName};
pub use sets::{CellPvs, MirrorPvs};
