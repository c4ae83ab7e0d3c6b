//! OBJ + MTL loading with tobj, keeping polygon ids in file order.

use std::path::Path;

use glam::Vec3;

use super::builder::PolygonSoup;
use crate::error::{Error, Result};

/// The most vertices one polygon may have. A polygon is fan-triangulated (n − 2 triangles,
/// each subdivided for shading along its diagonals too): past this, a single face line would
/// make millions of sliver triangles, and no modelling tool writes such a face.
pub const MAX_POLYGON_VERTICES: usize = 1 << 16;

/// The MTL name of an `mtllib` line as tobj resolves it: the rest of the line after the
/// keyword, trimmed (one name, which may contain spaces).
fn mtllib_name(line: &str) -> Option<&str> {
    let mut words = line.split_whitespace();
    if words.next() != Some("mtllib") {
        return None;
    }
    Some(line.split_once(' ').unwrap_or_default().1.trim())
}

/// The MTL files an OBJ names (`mtllib`), resolved beside it exactly as the loader will open
/// them: inputs that outputs must not overwrite, and the names a failed MTL load reports.
pub fn mtl_paths(obj: &Path) -> Vec<std::path::PathBuf> {
    let Ok(bytes) = crate::util::read_input(obj) else { return Vec::new() };
    mtl_paths_in(obj, &bytes)
}

fn mtl_paths_in(obj: &Path, bytes: &[u8]) -> Vec<std::path::PathBuf> {
    let dir = obj.parent().unwrap_or(Path::new("."));
    String::from_utf8_lossy(bytes).lines().filter_map(mtllib_name).map(|n| dir.join(n)).collect()
}

/// Loads `path` as a polygon soup: faces in file order (tobj keeps models and their faces in
/// file order; faces are not triangulated), one object per `o`/`g` name, materials from the MTL.
pub fn load_obj(path: &Path) -> Result<PolygonSoup> {
    let err = |message: String| Error::Obj { path: path.to_path_buf(), message };
    if !path.exists() {
        return Err(Error::io(path, std::io::Error::new(std::io::ErrorKind::NotFound, "OBJ file not found")));
    }
    // The OBJ and every MTL are read through the checked reader, the MTLs by the names tobj
    // resolves (a name with a space included): a FIFO or device is refused, never opened by tobj.
    let bytes = crate::util::read_input(path)?;
    let mtl_error: std::cell::RefCell<Option<Error>> = std::cell::RefCell::new(None);
    let dir = path.parent().unwrap_or(Path::new("."));
    let options = tobj::LoadOptions { triangulate: false, single_index: false, ..Default::default() };
    let loaded = tobj::load_obj_buf(&mut std::io::Cursor::new(&bytes), &options, |mtl| {
        let p = dir.join(mtl);
        if !p.exists() {
            return Err(tobj::LoadError::OpenFileFailed);
        }
        match crate::util::read_input(&p) {
            Ok(b) => tobj::load_mtl_buf(&mut std::io::Cursor::new(b)),
            Err(e) => {
                mtl_error.borrow_mut().get_or_insert(e);
                Err(tobj::LoadError::OpenFileFailed)
            }
        }
    });
    if let Some(e) = mtl_error.into_inner() {
        return Err(e);
    }
    let (models, materials) = loaded.map_err(|e| err(format!("malformed OBJ: {e}")))?;
    let materials = match materials {
        Ok(m) => m,
        Err(e) => {
            let names: Vec<String> = mtl_paths_in(path, &bytes).iter().map(|p| p.display().to_string()).collect();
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
            if arity > MAX_POLYGON_VERTICES {
                return Err(err(format!(
                    "face {face_no} (object '{}') has {arity} vertices: at most {MAX_POLYGON_VERTICES} per polygon (split it into smaller polygons)",
                    model.name
                )));
            }
            if arity < 3 {
                return Err(err(format!(
                    "face {face_no} (object '{}') has {arity} vertices: lines and points are not polygons",
                    model.name
                )));
            }
            let Some(idx) = mesh.indices.get(cursor..cursor + arity) else {
                return Err(err(format!("face {face_no} refers to more vertex indices than the file holds")));
            };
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
