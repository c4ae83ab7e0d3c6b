//! A prepared scene: the scene, its diffuse-shading mesh, the BVH over that mesh and the
//! per-vertex diffuse component. What the tracer reads and what the GPU pipeline uploads.

use std::path::{Path, PathBuf};
use std::time::Instant;

use glam::Vec3;
use serde::Serialize;

use crate::bvh::{BvhKind, SceneBvh};
use crate::diffuse::{cache, vertex_diffuse, ShadingMesh};
use crate::error::Result;
use crate::scene::Scene;
use crate::tracer::Orientation;

pub struct World {
    pub scene: Scene,
    pub mesh: ShadingMesh,
    pub bvh: SceneBvh,
    /// Diffuse radiance per mesh vertex.
    pub vertex_diffuse: Vec<Vec3>,
    /// Which side of each polygon is outside (the free-space test's input): the declared
    /// winding, or for `shading.two_sided` scenes the repaired winding of closed surfaces.
    pub orientation: Orientation,
    pub prepare: PrepareReport,
}

#[derive(Clone, Debug)]
pub struct PrepareOptions {
    pub bvh: BvhKind,
    /// Diffuse cache folder; `None` disables caching.
    pub cache_dir: Option<PathBuf>,
}

impl Default for PrepareOptions {
    fn default() -> Self {
        PrepareOptions { bvh: BvhKind::default(), cache_dir: Some(cache::default_cache_dir()) }
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct PrepareReport {
    pub mesh_triangles: usize,
    /// The source's T-junction stretches and the shading mesh's triangles closing them.
    pub t_junctions: usize,
    pub filler_triangles: usize,
    /// Polygons without area, not drawn.
    pub polygons_without_area: usize,
    pub mesh_vertices: usize,
    pub mesh_seconds: f64,
    pub bvh_kind: BvhKind,
    pub bvh_triangles: usize,
    pub bvh_seconds: f64,
    pub diffuse_seconds: f64,
    pub diffuse_cached: bool,
    /// Polygons in closed surfaces with a known inside, and the seconds it took to find them.
    pub closed_polygons: usize,
    pub orientation_seconds: f64,
}

impl World {
    pub fn prepare(scene: Scene, options: &PrepareOptions) -> Result<World> {
        let t0 = Instant::now();
        let mesh = ShadingMesh::build(&scene, scene.shading.subdivision);
        let mesh_seconds = t0.elapsed().as_secs_f64();
        let bvh = SceneBvh::build(&scene, options.bvh);
        let t1 = Instant::now();
        let key = cache::diffuse_key(scene.content_hash(), mesh.positions.len());
        let mut cached = None;
        if let Some(dir) = &options.cache_dir {
            let path = cache::cache_path(dir, &key);
            match cache::read(&path, &key, mesh.positions.len()) {
                Ok(v) => cached = v,
                Err(e) => log::warn!("{e}; recomputing the diffuse component"),
            }
        }
        let diffuse_cached = cached.is_some();
        let vertex_diffuse = match cached {
            Some(v) => v,
            None => {
                let v = vertex_diffuse(&scene, &mesh, &bvh);
                if let Some(dir) = &options.cache_dir {
                    if let Err(e) = cache::write(&cache::cache_path(dir, &key), &key, &v) {
                        log::warn!("could not write the diffuse cache: {e}");
                    }
                }
                v
            }
        };
        let diffuse_seconds = t1.elapsed().as_secs_f64();
        let t2 = Instant::now();
        let orientation =
            if scene.shading.two_sided { Orientation::repaired(&scene) } else { Orientation::declared(&scene) };
        let orientation_seconds = t2.elapsed().as_secs_f64();
        let prepare = PrepareReport {
            mesh_triangles: mesh.triangles.len(),
            t_junctions: mesh.t_junctions,
            filler_triangles: mesh.filler_triangles,
            polygons_without_area: mesh.polygons_without_area,
            mesh_vertices: mesh.positions.len(),
            mesh_seconds,
            bvh_kind: options.bvh,
            bvh_triangles: bvh.triangle_count(),
            bvh_seconds: bvh.build_time.as_secs_f64(),
            diffuse_seconds,
            diffuse_cached,
            closed_polygons: orientation.closed_polygons,
            orientation_seconds,
        };
        Ok(World { scene, mesh, bvh, vertex_diffuse, orientation, prepare })
    }

    /// Loads the manifest at `path` and prepares it.
    pub fn load(path: &Path, options: &PrepareOptions) -> Result<World> {
        World::prepare(crate::scene::load_scene(path)?, options)
    }

    /// Diffuse radiance at a hit, interpolated with its barycentrics (the same values the
    /// rasteriser interpolates perspective-correctly).
    #[inline]
    pub fn diffuse_at(&self, hit: &crate::bvh::Hit, point: Vec3) -> Vec3 {
        self.mesh.interpolate(
            &self.scene,
            hit.polygon,
            hit.fan,
            self.bvh.barycentrics(hit, point),
            &self.vertex_diffuse,
        )
    }
}
