//! The in-memory scene: polygons with ids in file order, materials, mirrors, lights and the
//! manifest's walkthrough settings.

use std::collections::BTreeMap;
use std::path::PathBuf;

use glam::Vec3;
use serde::{Deserialize, Serialize};

use crate::geometry::{Aabb, Plane, Rect3};
use crate::ids::PolygonId;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Material {
    pub name: String,
    /// Diffuse albedo (linear RGB).
    pub albedo: Vec3,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PointLight {
    pub position: Vec3,
    /// Radiant intensity (linear RGB); irradiance falls off with 1 / d².
    pub intensity: Vec3,
}

/// A planar mirror: a set of coplanar polygons with one reflectance.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Mirror {
    pub name: String,
    pub reflectance: f32,
    /// Fitted plane; its normal points to the reflective side.
    pub plane: Plane,
    /// Bounding rectangle of the mirror's polygons in its plane (`u × v` along the normal).
    pub rect: Rect3,
    pub polygon_ids: Vec<PolygonId>,
    /// Total polygon area.
    pub area: f32,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Shading {
    pub ambient: Vec3,
    pub background: Vec3,
    /// Longest edge allowed in the diffuse-shading mesh (scene units).
    pub subdivision: f32,
    /// Light both sides of every polygon (`|n·l|`), for scenes whose winding is inconsistent.
    pub two_sided: bool,
}

/// Bake densities (docs/METHOD.md §2–§4); defaults are the paper's.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct BakeDensities {
    pub cells: [u32; 3],
    pub face_grid: u32,
    pub mirror_grid: u32,
    pub patch_grid: u32,
}

impl Default for BakeDensities {
    fn default() -> Self {
        BakeDensities { cells: [10, 1, 10], face_grid: 10, mirror_grid: 10, patch_grid: 5 }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ViewSpec {
    pub eye: Vec3,
    pub target: Vec3,
    pub up: Vec3,
    pub vfov_deg: f32,
}

impl ViewSpec {
    /// This view as a camera of the given image size and near plane.
    pub fn camera(&self, width: u32, height: u32, near: f32) -> crate::geometry::Camera {
        crate::geometry::Camera {
            eye: self.eye,
            target: self.target,
            up: self.up,
            vfov_deg: self.vfov_deg,
            width,
            height,
            near,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CameraPath {
    pub keyframes: Vec<ViewSpec>,
    pub frames: u32,
}

pub const NO_MIRROR: u32 = u32::MAX;

#[derive(Clone, Debug)]
pub struct Scene {
    pub name: String,
    /// The manifest this scene came from (for messages), if any.
    pub source: Option<PathBuf>,
    pub positions: Vec<Vec3>,
    /// CSR offsets into `polygon_vertices`; polygon id `i + 1` is `offsets[i]..offsets[i + 1]`.
    pub polygon_offsets: Vec<u32>,
    pub polygon_vertices: Vec<u32>,
    pub polygon_material: Vec<u32>,
    pub polygon_object: Vec<u32>,
    pub objects: Vec<String>,
    pub materials: Vec<Material>,
    pub mirrors: Vec<Mirror>,
    /// Per polygon index: the index of its mirror, or [`NO_MIRROR`].
    pub polygon_mirror: Vec<u32>,
    /// Per polygon index: kept for its id but not drawn or traced.
    pub polygon_hidden: Vec<bool>,
    pub lights: Vec<PointLight>,
    pub shading: Shading,
    pub view_region: Aabb,
    pub bake: BakeDensities,
    /// Manifest-marked regions the eye never enters (`bake.unwalkable`).
    pub unwalkable: Vec<Aabb>,
    pub views: BTreeMap<String, ViewSpec>,
    pub paths: BTreeMap<String, CameraPath>,
    pub bounds: Aabb,
    /// Default near-plane distance for cameras in this scene.
    pub near: f32,
    pub(crate) content_hash: String,
    /// Built on first use from the finished scene (`clusters()`).
    pub(crate) clusters: std::sync::OnceLock<super::clusters::ClusterTable>,
}

impl Scene {
    pub fn polygon_count(&self) -> usize {
        self.polygon_material.len()
    }

    /// Vertex indices of polygon `id` (ids count from 1).
    ///
    /// # Panics
    /// If `id` is 0 or beyond the last polygon.
    pub fn polygon(&self, id: PolygonId) -> &[u32] {
        let i = id.index();
        &self.polygon_vertices[self.polygon_offsets[i] as usize..self.polygon_offsets[i + 1] as usize]
    }

    pub fn polygon_points(&self, id: PolygonId) -> impl Iterator<Item = Vec3> + '_ {
        self.polygon(id).iter().map(|&v| self.positions[v as usize])
    }

    pub fn polygon_ids(&self) -> impl Iterator<Item = PolygonId> {
        (1..=self.polygon_count() as u32).map(PolygonId)
    }

    /// How far beyond a mirror's plane reflected geometry must lie to be seen in it: one
    /// millionth of the scene's diagonal (both pipelines clip there).
    pub fn mirror_clip_epsilon(&self) -> f32 {
        self.bounds.diagonal() * 1e-6
    }

    /// Polygons that are drawn and traced (all but the manifest's hidden ones).
    pub fn drawn_polygon_ids(&self) -> impl Iterator<Item = PolygonId> + '_ {
        self.polygon_ids().filter(|id| !self.polygon_hidden[id.index()])
    }

    /// Newell normal (length = twice the area... divided by two: the vector area).
    pub fn polygon_vector_area(&self, id: PolygonId) -> Vec3 {
        let pts: Vec<Vec3> = self.polygon_points(id).collect();
        vector_area(&pts)
    }

    /// The scene cut into clusters of at most [`super::clusters::CLUSTER_TRIANGLES`] fan
    /// triangles: the unit the walkthrough culls and draws (built once, on first use).
    pub fn clusters(&self) -> &super::clusters::ClusterTable {
        self.clusters.get_or_init(|| super::clusters::ClusterTable::of(self, super::clusters::CLUSTER_TRIANGLES))
    }

    /// The mirror a polygon belongs to.
    pub fn mirror_of(&self, id: PolygonId) -> Option<usize> {
        match self.polygon_mirror.get(id.index()) {
            Some(&m) if m != NO_MIRROR => Some(m as usize),
            _ => None,
        }
    }

    /// Fan triangulation of every polygon, in polygon order: (vertex indices, polygon id).
    pub fn triangles(&self) -> Vec<([u32; 3], PolygonId)> {
        let mut out = Vec::with_capacity(self.polygon_vertices.len());
        for id in self.drawn_polygon_ids() {
            let p = self.polygon(id);
            for k in 1..p.len() - 1 {
                out.push(([p[0], p[k], p[k + 1]], id));
            }
        }
        out
    }

    /// Hash of everything that determines images and bakes (geometry, materials, mirrors,
    /// lights, shading, view region, densities, the near plane — every camera of a bake uses
    /// it); views and paths are excluded.
    pub fn content_hash(&self) -> &str {
        &self.content_hash
    }

    pub(crate) fn compute_content_hash(&self) -> String {
        let mut h = crate::util::ContentHasher::default();
        // v2: `near` joined the hash (a bake's eye renders clip at it).
        h.str("mirrorvis-scene-v2");
        h.f32s(&self.positions.iter().flat_map(|p| p.to_array()).collect::<Vec<_>>());
        h.u32s(&self.polygon_offsets).u32s(&self.polygon_vertices).u32s(&self.polygon_material);
        h.u32s(&self.polygon_hidden.iter().enumerate().filter(|(_, h)| **h).map(|(i, _)| i as u32).collect::<Vec<_>>());
        for m in &self.materials {
            h.str(&m.name).f32s(&m.albedo.to_array());
        }
        for m in &self.mirrors {
            h.str(&m.name).f32s(&[m.reflectance]);
            h.u32s(&m.polygon_ids.iter().map(|p| p.0).collect::<Vec<_>>());
            h.f32s(&m.plane.normal.to_array());
        }
        for l in &self.lights {
            h.f32s(&l.position.to_array()).f32s(&l.intensity.to_array());
        }
        let s = &self.shading;
        h.f32s(&s.ambient.to_array()).f32s(&s.background.to_array()).f32s(&[s.subdivision]);
        h.bytes(&[s.two_sided as u8]);
        h.f32s(&self.view_region.min.to_array()).f32s(&self.view_region.max.to_array());
        for u in &self.unwalkable {
            h.f32s(&u.min.to_array()).f32s(&u.max.to_array());
        }
        let b = &self.bake;
        h.u32s(&[b.cells[0], b.cells[1], b.cells[2], b.face_grid, b.mirror_grid, b.patch_grid]);
        h.f32s(&[self.near]);
        h.finish_hex()
    }
}

/// Vector area of a polygon (Newell's method): direction = normal by winding, length = area.
pub fn vector_area(pts: &[Vec3]) -> Vec3 {
    // Relative to the first vertex: keeps precision far from the origin.
    let o = pts[0];
    let mut n = Vec3::ZERO;
    for i in 1..pts.len().saturating_sub(1) {
        n += (pts[i] - o).cross(pts[i + 1] - o);
    }
    n * 0.5
}
