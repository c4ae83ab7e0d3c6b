//! `mirrorvis scene`: a summary of a loaded scene, as text or JSON.

use serde::Serialize;

use super::model::Scene;
use crate::geometry::{Aabb, Plane};

#[derive(Debug, Serialize)]
pub struct SceneSummary {
    pub name: String,
    pub content_hash: String,
    pub polygons: usize,
    pub triangles: usize,
    pub vertices: usize,
    pub materials: usize,
    pub objects: usize,
    pub bounds: Aabb,
    pub view_region: Aabb,
    pub mirrors: Vec<MirrorSummary>,
    pub lights: usize,
    pub views: Vec<String>,
    pub paths: Vec<String>,
}

#[derive(Debug, Serialize)]
pub struct MirrorSummary {
    pub name: String,
    pub reflectance: f32,
    pub plane: Plane,
    pub area: f32,
    pub rect_size: [f32; 2],
    pub polygon_ids: Vec<u32>,
}

pub fn summarize(scene: &Scene) -> SceneSummary {
    SceneSummary {
        name: scene.name.clone(),
        content_hash: scene.content_hash().to_string(),
        polygons: scene.polygon_count(),
        triangles: scene.polygon_ids().map(|id| scene.polygon(id).len() - 2).sum(),
        vertices: scene.positions.len(),
        materials: scene.materials.len(),
        objects: scene.objects.len(),
        bounds: scene.bounds,
        view_region: scene.view_region,
        mirrors: scene
            .mirrors
            .iter()
            .map(|m| MirrorSummary {
                name: m.name.clone(),
                reflectance: m.reflectance,
                plane: m.plane,
                area: m.area,
                rect_size: [m.rect.u.length(), m.rect.v.length()],
                polygon_ids: m.polygon_ids.iter().map(|p| p.0).collect(),
            })
            .collect(),
        lights: scene.lights.len(),
        views: scene.views.keys().cloned().collect(),
        paths: scene.paths.keys().cloned().collect(),
    }
}

impl std::fmt::Display for SceneSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f, "scene {}  (hash {})", self.name, &self.content_hash[..16])?;
        writeln!(
            f,
            "  polygons {}  triangles {}  vertices {}  materials {}  objects {}",
            self.polygons, self.triangles, self.vertices, self.materials, self.objects
        )?;
        writeln!(f, "  bounds {} .. {}", self.bounds.min, self.bounds.max)?;
        writeln!(f, "  view region {} .. {}", self.view_region.min, self.view_region.max)?;
        writeln!(f, "  lights {}", self.lights)?;
        writeln!(f, "  mirrors {}", self.mirrors.len())?;
        for m in &self.mirrors {
            writeln!(
                f,
                "    {:<16} k_r {:.2}  normal {:.3}  point {:.3}  area {:.3}  rect {:.3} x {:.3}  polygons {}",
                m.name,
                m.reflectance,
                m.plane.normal,
                m.plane.point,
                m.area,
                m.rect_size[0],
                m.rect_size[1],
                m.polygon_ids.len()
            )?;
        }
        writeln!(f, "  views {}", self.views.join(", "))?;
        write!(f, "  paths {}", self.paths.join(", "))
    }
}
