//! Per-vertex diffuse radiance:
//! `D_v = albedo · (ambient + Σ_l I_l · max(0, n·l̂) / d² · visible(v, l))`.

use glam::Vec3;
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;

use super::mesh::ShadingMesh;
use crate::bvh::SceneBvh;
use crate::scene::Scene;

/// Computes D for every vertex of `mesh`; shadow rays are traced through `bvh` (built over the
/// same mesh). Shows a progress bar on large meshes when stderr is a terminal.
pub fn vertex_diffuse(scene: &Scene, mesh: &ShadingMesh, bvh: &SceneBvh) -> Vec<Vec3> {
    let eps = scene.bounds.diagonal() * 1e-5;
    let n = mesh.positions.len();
    let bar = if n > 200_000 {
        let b = ProgressBar::new(n as u64);
        b.set_style(
            ProgressStyle::with_template("diffuse {bar:30} {pos}/{len} vertices  {per_sec}  eta {eta}").unwrap(),
        );
        b
    } else {
        ProgressBar::hidden()
    };
    const CHUNK: usize = 4096;
    let mut out = vec![Vec3::ZERO; n];
    out.par_chunks_mut(CHUNK).enumerate().for_each(|(c, chunk)| {
        for (k, d) in chunk.iter_mut().enumerate() {
            let v = c * CHUNK + k;
            *d = shade_vertex(scene, mesh, bvh, v, eps);
        }
        bar.inc(chunk.len() as u64);
    });
    bar.finish_and_clear();
    out
}

fn shade_vertex(scene: &Scene, mesh: &ShadingMesh, bvh: &SceneBvh, v: usize, eps: f32) -> Vec3 {
    let polygon = mesh.vertex_polygon[v];
    let albedo = scene.materials[scene.polygon_material[polygon.index()] as usize].albedo;
    let p = mesh.positions[v];
    let n = mesh.normals[v];
    let mut irradiance = scene.shading.ambient;
    if n == Vec3::ZERO {
        return albedo * irradiance;
    }
    for light in &scene.lights {
        let to_light = light.position - p;
        let d2 = to_light.length_squared();
        if d2 <= 0.0 {
            continue;
        }
        let dist = d2.sqrt();
        let l = to_light / dist;
        let mut cos = n.dot(l);
        let mut normal = n;
        if scene.shading.two_sided && cos < 0.0 {
            cos = -cos;
            normal = -n;
        }
        if cos <= 0.0 {
            continue;
        }
        // Offset along the lit side's normal and start a little out, so that neither the
        // vertex's own polygon nor a neighbour sharing the vertex shadows it by rounding.
        let origin = p + normal * eps;
        if !bvh.occluded(origin, l, eps, dist - 2.0 * eps, polygon) {
            irradiance += light.intensity * cos / d2;
        }
    }
    albedo * irradiance
}
