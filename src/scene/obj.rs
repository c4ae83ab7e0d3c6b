//! OBJ + MTL loading with tobj, keeping polygon ids in file order.

use std::path::Path;

use glam::Vec3;

use super::builder::PolygonSoup;
use crate::error::{Error, Result};

/// The MTL files an OBJ names (`mtllib`), resolved beside it: inputs that outputs must not
/// overwrite, and the names a failed MTL load reports.
pub fn mtl_paths(obj: &Path) -> Vec<std::path::PathBuf> {
    let dir = obj.parent().unwrap_or(Path::new("."));
    let Ok(bytes) = crate::util::read_input(obj) else { return Vec::new() };
    String::from_utf8_lossy(&bytes)
        .lines()
        .filter_map(|l| l.trim_start().strip_prefix("mtllib"))
        .flat_map(|rest| rest.split_whitespace().map(|n| dir.join(n)).collect::<Vec<_>>())
        .collect()
}

/// Loads `path` as a polygon soup: faces in file order (tobj keeps models and their faces in
/// file order; faces are not triangulated), one object per `o`/`g` name, materials from the MTL.
pub fn load_obj(path: &Path) -> Result<PolygonSoup> {
    let err = |message: String| Error::Obj { path: path.to_path_buf(), message };
    if !path.exists() {
        return Err(Error::io(path, std::io::Error::new(std::io::ErrorKind::NotFound, "OBJ file not found")));
    }
    // tobj opens the OBJ and its MTLs itself: each must be a regular file of a sane size first.
    crate::util::check_input(path)?;
    for mtl in mtl_paths(path).iter().filter(|m| m.exists()) {
        crate::util::check_input(mtl)?;
    }
    let options = tobj::LoadOptions { triangulate: false, single_index: false, ..Default::default() };
    let (models, materials) = tobj::load_obj(path, &options).map_err(|e| err(format!("malformed OBJ: {e}")))?;
    let materials = match materials {
        Ok(m) => m,
        Err(e) => {
            let names: Vec<String> = mtl_paths(path).iter().map(|p| p.display().to_string()).collect();
            return Err(err(format!("its MTL library ({}) could not be loaded: {e}", names.join(", "))));
        }
    };
    for m in &materials {
        if let Some(kd) = m.diffuse {
            if !kd.iter().all(|c| c.is_finite() && *c >= 0.0) {
                return Err(err(format!("material '{}': albedo (Kd) {kd:?} must be finite and non-negative", m.name)));
            }
        }
    }
    let mut soup = PolygonSoup::new();
    let mat_ids: Vec<u32> = materials
        .iter()
        .map(|m| {
            let kd = m.diffuse.unwrap_or([0.8, 0.8, 0.8]);
            soup.material(&m.name, Vec3::from_array(kd))
        })
        .collect();
    let default_material = soup.material("(default)", Vec3::splat(0.8));
    let mut face_no = 0usize;
    for model in &models {
        let mesh = &model.mesh;
        let object = soup.object(&model.name);
        let material = mesh.material_id.and_then(|i| mat_ids.get(i).copied()).unwrap_or(default_material);
        let base = soup.positions.len() as u32;
        for (k, p) in mesh.positions.chunks_exact(3).enumerate() {
            let v = Vec3::new(p[0], p[1], p[2]);
            if !v.is_finite() {
                return Err(err(format!("object '{}': vertex {} has a non-finite coordinate {v}", model.name, k + 1)));
            }
            soup.positions.push(v);
        }
        let n_verts = mesh.positions.len() / 3;
        let arities: Vec<u32> =
            if mesh.face_arities.is_empty() { vec![3; mesh.indices.len() / 3] } else { mesh.face_arities.clone() };
        let mut cursor = 0usize;
        for arity in arities {
            face_no += 1;
            let arity = arity as usize;
            if arity < 3 {
                return Err(err(format!(
                    "face {face_no} (object '{}') has {arity} vertices: lines and points are not polygons",
                    model.name
                )));
            }
            let idx = &mesh.indices[cursor..cursor + arity];
            cursor += arity;
            if let Some(bad) = idx.iter().find(|&&i| i as usize >= n_verts) {
                return Err(err(format!("face {face_no} refers to vertex {bad} which does not exist")));
            }
            let idx: Vec<u32> = idx.iter().map(|i| base + i).collect();
            soup.push_indexed(&idx, material, object);
        }
    }
    if soup.polygon_count() == 0 {
        return Err(err("contains no faces".into()));
    }
    Ok(soup)
}
