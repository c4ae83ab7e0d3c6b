//! The precomputed, view-independent diffuse component (paper §2, docs/CONVENTIONS.md):
//! subdivide, light each vertex with shadow rays through the BVH, cache it on disk.

pub mod cache;
pub mod lighting;
pub mod mesh;

pub use lighting::vertex_diffuse;
pub use mesh::ShadingMesh;
