//! Writing a scene as OBJ + MTL whose face order is the polygon-id order, so an outside tool can
//! check our ids (face k of the file is polygon id k).

use std::fmt::Write as _;
use std::path::Path;

use super::model::Scene;
use crate::error::Result;
use crate::util::write_atomic;

pub fn export_obj(scene: &Scene, obj_path: &Path) -> Result<()> {
    let mtl_path = obj_path.with_extension("mtl");
    let mtl_name = mtl_path.file_name().unwrap().to_string_lossy().into_owned();
    let mut obj = String::new();
    let _ = writeln!(
        obj,
        "# mirrorvis export of scene '{}' ({} polygons); face k is polygon id k",
        scene.name,
        scene.polygon_count()
    );
    let _ = writeln!(obj, "mtllib {mtl_name}");
    for p in &scene.positions {
        let _ = writeln!(obj, "v {} {} {}", p.x, p.y, p.z);
    }
    let (mut cur_obj, mut cur_mat) = (u32::MAX, u32::MAX);
    for id in scene.polygon_ids() {
        let (o, m) = (scene.polygon_object[id.index()], scene.polygon_material[id.index()]);
        if o != cur_obj {
            let _ = writeln!(obj, "o {}", scene.objects[o as usize]);
            cur_obj = o;
            cur_mat = u32::MAX;
        }
        if m != cur_mat {
            let _ = writeln!(obj, "usemtl {}", scene.materials[m as usize].name);
            cur_mat = m;
        }
        obj.push('f');
        for v in scene.polygon(id) {
            let _ = write!(obj, " {}", v + 1);
        }
        obj.push('\n');
    }
    let mut mtl = String::new();
    for m in &scene.materials {
        let _ = writeln!(mtl, "newmtl {}\nKd {} {} {}\n", m.name, m.albedo.x, m.albedo.y, m.albedo.z);
    }
    write_atomic(&mtl_path, mtl.as_bytes())?;
    write_atomic(obj_path, obj.as_bytes())
}
