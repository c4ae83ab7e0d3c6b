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

/// Every index on every `f` and `l` line resolved as tobj resolves it (1-based, negative counting
/// back from the elements defined so far) and checked against the file's `v`, `vt` and `vn`
/// counts. tobj multiplies an unchecked texture or normal index by 2 or 3 and overflows on a
/// resolved index below zero or near `usize::MAX`, so no such face may reach it. Texture and
/// normal indices are checked only where the file has such elements, since tobj ignores them
/// otherwise. A `v`, `vt` or `vn` line whose numbers do not parse is named by its line (tobj
/// would say only "PositionParseError").
fn check_face_indices(bytes: &[u8]) -> std::result::Result<(), String> {
    const KINDS: [(&str, &str); 3] = [("v", "vertex"), ("vt", "texture-coordinate"), ("vn", "normal")];
    let text = String::from_utf8_lossy(bytes);
    let mut total = [0usize; 3];
    for line in text.lines() {
        if let Some(k) = KINDS.iter().position(|(key, _)| line.split_whitespace().next() == Some(key)) {
            total[k] += 1;
        }
    }
    let mut so_far = [0usize; 3];
    for (line_no, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        let keyword = words.next();
        if let Some(k) = KINDS.iter().position(|(key, _)| keyword == Some(key)) {
            // As tobj reads them: the first 3 (2 for `vt`) words are numbers.
            let needed = if k == 1 { 2 } else { 3 };
            let numbers = words.take(needed).filter(|w| w.parse::<f32>().is_ok()).count();
            if numbers < needed {
                return Err(format!(
                    "malformed OBJ: line {}: a `{}` line needs {needed} numbers, found `{}`",
                    line_no + 1,
                    KINDS[k].0,
                    line.trim()
                ));
            }
            so_far[k] += 1;
            continue;
        }
        if !matches!(keyword, Some("f" | "l")) {
            continue;
        }
        for (corner, word) in words.enumerate() {
            for (k, part) in word.split('/').enumerate().take(3) {
                let Ok(x) = part.parse::<i64>() else { continue };
                if k > 0 && total[k] == 0 {
                    continue;
                }
                let (key, kind) = KINDS[k];
                let resolved = if x < 0 { so_far[k] as i64 + x } else { x - 1 };
                if resolved < 0 || resolved >= total[k] as i64 {
                    return Err(format!(
                        "malformed OBJ: line {}: corner {} of the face has {kind} index {x}, but the file defines {} `{key}` line(s) ({} before this line); indices start at 1 and a negative one counts back from the last defined",
                        line_no + 1,
                        corner + 1,
                        total[k],
                        so_far[k]
                    ));
                }
            }
        }
    }
    Ok(())
}

/// Every colour line of an MTL (`Ka`, `Kd`, `Ks`, `Ke`) holds three values: tobj unwraps a
/// shorter one and panics, so the line is refused here, by number.
fn check_mtl_colours(bytes: &[u8]) -> std::result::Result<(), String> {
    for (line_no, line) in String::from_utf8_lossy(bytes).lines().enumerate() {
        let mut words = line.split_whitespace();
        if let Some(key @ ("Ka" | "Kd" | "Ks" | "Ke")) = words.next() {
            let values = words.count();
            if values < 3 {
                return Err(format!(
                    "line {}: `{key}` has {values} value(s), a colour needs three (r g b)",
                    line_no + 1
                ));
            }
        }
    }
    Ok(())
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
    check_face_indices(&bytes).map_err(err)?;
    let mtl_error: std::cell::RefCell<Option<Error>> = std::cell::RefCell::new(None);
    let dir = path.parent().unwrap_or(Path::new("."));
    let options = tobj::LoadOptions { triangulate: false, single_index: false, ..Default::default() };
    let loaded = tobj::load_obj_buf(&mut std::io::Cursor::new(&bytes), &options, |mtl| {
        let p = dir.join(mtl);
        if !p.exists() {
            return Err(tobj::LoadError::OpenFileFailed);
        }
        match crate::util::read_input(&p) {
            Ok(b) => match check_mtl_colours(&b) {
                Ok(()) => tobj::load_mtl_buf(&mut std::io::Cursor::new(b)),
                Err(message) => {
                    mtl_error.borrow_mut().get_or_insert(Error::Obj { path: p.clone(), message });
                    Err(tobj::LoadError::MaterialParseError)
                }
            },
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

#[cfg(test)]
mod tests {
    use super::{check_face_indices, check_mtl_colours};

    #[test]
    fn short_mtl_colours_are_refused_before_tobj_sees_them() {
        let e = check_mtl_colours(b"newmtl red\nKd 0.5 0.1 0.1\nnewmtl blue\nKs 0.5\n").unwrap_err();
        assert!(e.contains("line 4") && e.contains("`Ks` has 1 value"), "{e}");
        assert_eq!(check_mtl_colours(b"newmtl red\nKd 0.5 0.1 0.1\nKa 0 0 0\n"), Ok(()));
    }

    #[test]
    fn face_indices_are_checked_before_tobj_sees_them() {
        // Found by fuzzing: a texture index counting back past the first `vt` made tobj overflow.
        let fuzzed = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvn 0 0 1\nf 1/1/1 2/-3 3\n";
        let e = check_face_indices(fuzzed).unwrap_err();
        assert!(e.contains("line 6") && e.contains("texture-coordinate index -3"), "{e}");
        let huge = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//9223372036854775807 2//1 3//1\n";
        assert!(check_face_indices(huge).unwrap_err().contains("normal index 9223372036854775807"));
        assert!(check_face_indices(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n").unwrap_err().contains("vertex index 0"));
        // A vertex line that is not three numbers is named by its line, before its faces.
        let e = check_face_indices(b"v 0 0 0\nv 1 0 zz\nv 0 1 0\nf 1 2 3\n").unwrap_err();
        assert!(e.contains("line 2") && e.contains("`v` line needs 3 numbers"), "{e}");
        assert!(check_face_indices(b"v 0 0 0\nvt 1\n").unwrap_err().contains("`vt` line needs 2 numbers"));
        // Relative indices count back from the elements defined so far; texture indices are
        // ignored (as tobj ignores them) where the file has no `vt` at all.
        let relative = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf -3/-1 -2/-1 -1/-1\nv 0 0 1\nf 1/7 2/7 4/7\n";
        assert!(check_face_indices(relative).is_err(), "vt 7 does not exist");
        let fine = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf -3/-1 -2/-1 -1/-1\nv 0 0 1\nf 1//5 2 4\n";
        assert_eq!(check_face_indices(fine), Ok(()));
    }
}
