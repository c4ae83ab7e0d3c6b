//! Turning a manifest into a validated [`Scene`]: geometry, mirror fitting, views.

use std::collections::BTreeMap;
use std::path::Path;

use glam::{Vec2, Vec3};

use super::manifest::{Manifest, MirrorSpec, ViewSpecToml};
use super::model::*;
use crate::error::{Error, Result};
use crate::geometry::{Aabb, Plane, Rect3};
use crate::ids::PolygonId;

/// Reads and validates the scene manifest at `path`.
pub fn load_scene(path: &Path) -> Result<Scene> {
    let manifest = Manifest::read(path)?;
    let dir = path.parent().unwrap_or(Path::new("."));
    build_scene(&manifest, dir, Some(path))
}

/// Builds a scene from a parsed manifest; relative paths resolve against `dir`.
pub fn build_scene(m: &Manifest, dir: &Path, source: Option<&Path>) -> Result<Scene> {
    let manifest_path = source.map(Path::to_path_buf).unwrap_or_else(|| dir.join("scene.toml"));
    let field_err = |field: &str, message: String| Error::Manifest {
        path: manifest_path.clone(),
        message: format!("{field}: {message}"),
    };
    // Names become parts of file names (caches, `views/NAME.png`, snapshot references): plain
    // names only, never paths — one sanitiser for all of them.
    crate::util::plain_name(&m.name).map_err(|e| field_err("name", e))?;
    for name in m.views.keys() {
        crate::util::plain_name(name).map_err(|e| field_err(&format!("views.{name:?}"), e))?;
    }
    for name in m.paths.keys() {
        crate::util::plain_name(name).map_err(|e| field_err(&format!("paths.{name:?}"), e))?;
    }
    if !(m.planarity_tolerance.is_finite() && m.planarity_tolerance >= 0.0) {
        return Err(field_err(
            "planarity_tolerance",
            format!("{} must be a finite, non-negative share of the scene diagonal", m.planarity_tolerance),
        ));
    }
    let mut soup = match (&m.geometry.obj, &m.geometry.generator) {
        (Some(obj), None) => super::obj::load_obj(&dir.join(obj))?,
        (None, Some(gen)) => {
            super::generate::generate(gen, &m.geometry.params).map_err(|e| field_err("geometry.generator", e))?
        }
        _ => return Err(field_err("geometry", "give exactly one of `obj` or `generator`".into())),
    };
    let scale = m.geometry.scale.unwrap_or(1.0);
    let translate = Vec3::from_array(m.geometry.translate.unwrap_or([0.0; 3]));
    if !(scale.is_finite() && scale > 0.0 && translate.is_finite()) {
        return Err(field_err("geometry.scale/translate", "must be finite (and scale positive)".into()));
    }
    let to_world = |p: Vec3| p * scale + translate;
    if scale != 1.0 || translate != Vec3::ZERO {
        for p in &mut soup.positions {
            *p = to_world(*p);
        }
    }
    if let Some((i, p)) = soup.positions.iter().enumerate().find(|(_, p)| !p.is_finite()) {
        if scale != 1.0 || translate != Vec3::ZERO {
            return Err(field_err(
                "geometry.scale/translate",
                format!("overflow: scale {scale} and translate {translate} take vertex {} to {p}", i + 1),
            ));
        }
        return Err(Error::scene(&m.name, format!("vertex {} has a non-finite coordinate {p}", i + 1)));
    }
    if soup.polygon_count() == 0 {
        return Err(Error::scene(&m.name, "the scene is empty (no polygons)"));
    }
    if let Err(e) = check_precision(&soup.positions) {
        let field = if scale != 1.0 || translate != Vec3::ZERO {
            "geometry.scale/translate".to_string()
        } else {
            match &m.geometry.obj {
                Some(obj) => format!("geometry.obj ({}'s coordinates)", obj.display()),
                None => "geometry".to_string(),
            }
        };
        return Err(field_err(&field, e));
    }
    // Mirrors given as quads become new polygons after the file's own.
    let mut selections: Vec<(String, &MirrorSpec, Vec<PolygonId>)> = Vec::new();
    for (k, spec) in m.mirrors.iter().enumerate() {
        // A mirror's name becomes an object and material name of exports (`mirror:NAME`):
        // plain, so it cannot break their lines.
        crate::util::plain_name(&spec.name).map_err(|e| field_err(&format!("mirrors[{k}].name"), e))?;
        let field = format!("mirrors[{k}] '{}'", spec.name);
        if !(spec.reflectance > 0.0 && spec.reflectance <= 1.0) {
            return Err(field_err(&format!("{field}.reflectance"), format!("{} is outside (0, 1]", spec.reflectance)));
        }
        let n_sel = [spec.object.is_some(), spec.material.is_some(), spec.polygons.is_some(), spec.quad.is_some()]
            .iter()
            .filter(|b| **b)
            .count();
        if n_sel != 1 {
            return Err(field_err(&field, "give exactly one of `object`, `material`, `polygons` or `quad`".into()));
        }
        let ids: Vec<PolygonId> = if let Some(obj) = &spec.object {
            let Some(o) = soup.objects.iter().position(|n| n == obj) else {
                return Err(field_err(
                    &format!("{field}.object"),
                    format!("no object named '{obj}' (objects: {})", list(&soup.objects)),
                ));
            };
            (0..soup.polygon_count()).filter(|&i| soup.object[i] == o as u32).map(PolygonId::from_index).collect()
        } else if let Some(mat) = &spec.material {
            let names: Vec<String> = soup.materials.iter().map(|(n, _)| n.clone()).collect();
            let Some(mi) = names.iter().position(|n| n == mat) else {
                return Err(field_err(
                    &format!("{field}.material"),
                    format!("no material named '{mat}' (materials: {})", list(&names)),
                ));
            };
            (0..soup.polygon_count()).filter(|&i| soup.material[i] == mi as u32).map(PolygonId::from_index).collect()
        } else if let Some(ps) = &spec.polygons {
            for &p in ps {
                if p == 0 || p as usize > soup.polygon_count() {
                    return Err(field_err(
                        &format!("{field}.polygons"),
                        format!("polygon id {p} is not in 1..={}", soup.polygon_count()),
                    ));
                }
            }
            let mut seen = std::collections::HashSet::new();
            if let Some(p) = ps.iter().find(|p| !seen.insert(**p)) {
                return Err(field_err(&format!("{field}.polygons"), format!("polygon id {p} is listed twice")));
            }
            ps.iter().map(|&p| PolygonId(p)).collect()
        } else {
            let q = spec.quad.unwrap();
            let pts: Vec<Vec3> = q.iter().map(|c| to_world(Vec3::from_array(*c))).collect();
            if pts.iter().any(|p| !p.is_finite()) {
                return Err(field_err(&format!("{field}.quad"), "has a non-finite corner".into()));
            }
            let albedo = Vec3::from_array(spec.albedo.unwrap_or([0.9; 3]));
            if !albedo.is_finite() || albedo.min_element() < 0.0 {
                return Err(field_err(&format!("{field}.albedo"), format!("{albedo} must be finite and non-negative")));
            }
            let mat = soup.material(&format!("mirror:{}", spec.name), albedo);
            let obj = soup.object(&format!("mirror:{}", spec.name));
            vec![PolygonId(soup.push_polygon(&pts, mat, obj))]
        };
        if ids.is_empty() {
            return Err(field_err(&field, "selects no polygons".into()));
        }
        if let Some(h) = spec.normal_hint.map(Vec3::from_array) {
            if !h.is_finite() || h.length_squared() == 0.0 {
                return Err(field_err(
                    &format!("{field}.normal_hint"),
                    format!("{h} must be a finite, non-zero direction"),
                ));
            }
        }
        selections.push((field, spec, ids));
    }
    let bounds = Aabb::from_points(&soup.positions);
    let diag = bounds.diagonal().max(1e-30);
    let mut scene = Scene {
        name: m.name.clone(),
        source: source.map(Path::to_path_buf),
        polygon_offsets: std::mem::take(&mut soup.offsets),
        polygon_vertices: std::mem::take(&mut soup.vertices),
        polygon_material: std::mem::take(&mut soup.material),
        polygon_object: std::mem::take(&mut soup.object),
        objects: std::mem::take(&mut soup.objects),
        materials: soup.materials.iter().map(|(n, a)| Material { name: n.clone(), albedo: *a }).collect(),
        positions: std::mem::take(&mut soup.positions),
        mirrors: Vec::new(),
        polygon_mirror: Vec::new(),
        polygon_hidden: Vec::new(),
        lights: Vec::new(),
        shading: Shading {
            ambient: Vec3::from_array(m.shading.ambient),
            background: Vec3::from_array(m.shading.background),
            subdivision: m.shading.subdivision.unwrap_or(diag / 50.0),
            two_sided: m.shading.two_sided,
        },
        view_region: bounds,
        bake: BakeDensities::default(),
        unwalkable: Vec::new(),
        views: BTreeMap::new(),
        paths: BTreeMap::new(),
        bounds,
        near: m.near.unwrap_or(diag * 1e-4),
        content_hash: String::new(),
        clusters: Default::default(),
    };
    scene.polygon_mirror = vec![NO_MIRROR; scene.polygon_count()];
    scene.polygon_hidden = vec![false; scene.polygon_count()];
    let mut hidden_seen = std::collections::HashSet::new();
    for &p in &m.geometry.hide_polygons {
        if !hidden_seen.insert(p) {
            return Err(field_err("geometry.hide_polygons", format!("polygon id {p} is listed twice")));
        }
        if p == 0 || p as usize > scene.polygon_count() {
            return Err(field_err(
                "geometry.hide_polygons",
                format!("polygon id {p} is not in 1..={}", scene.polygon_count()),
            ));
        }
        scene.polygon_hidden[p as usize - 1] = true;
    }
    for (name, spec) in &m.materials {
        let albedo = Vec3::from_array(spec.albedo);
        let Some(mat) = scene.materials.iter_mut().find(|mat| &mat.name == name) else {
            let names: Vec<String> = scene.materials.iter().map(|m| m.name.clone()).collect();
            return Err(field_err(
                &format!("materials.{name}"),
                format!("no such material (materials: {})", list(&names)),
            ));
        };
        if !albedo.is_finite() || albedo.min_element() < 0.0 {
            return Err(field_err(&format!("materials.{name}.albedo"), "must be finite and non-negative".into()));
        }
        mat.albedo = albedo;
    }
    let tol = m.planarity_tolerance * diag;
    let mut mirror_names = std::collections::HashSet::new();
    for (field, spec, ids) in selections {
        let groups: Vec<(String, Vec<PolygonId>)> = if spec.each_polygon {
            ids.iter().enumerate().map(|(k, id)| (format!("{}-{}", spec.name, k + 1), vec![*id])).collect()
        } else {
            vec![(spec.name.clone(), ids)]
        };
        for (name, ids) in groups {
            if !mirror_names.insert(name.clone()) {
                return Err(field_err(&field, format!("duplicate mirror name '{name}': mirror names must be unique")));
            }
            let hint = spec.normal_hint.map(Vec3::from_array);
            let mirror =
                fit_mirror(&scene, &name, spec.reflectance, ids, tol, hint).map_err(|e| field_err(&field, e))?;
            let index = scene.mirrors.len() as u32;
            for id in &mirror.polygon_ids {
                if scene.polygon_hidden[id.index()] {
                    return Err(field_err(
                        &field,
                        format!("polygon {} is hidden (geometry.hide_polygons) and cannot be a mirror", id.0),
                    ));
                }
                if scene.polygon_mirror[id.index()] != NO_MIRROR {
                    return Err(field_err(
                        &field,
                        format!(
                            "polygon {} already belongs to mirror '{}'",
                            id.0,
                            scene.mirrors[scene.polygon_mirror[id.index()] as usize].name
                        ),
                    ));
                }
                scene.polygon_mirror[id.index()] = index;
            }
            scene.mirrors.push(mirror);
        }
    }
    for (k, l) in m.lights.iter().enumerate() {
        let light = PointLight {
            position: to_world(Vec3::from_array(l.position)),
            intensity: Vec3::from_array(l.intensity) * scale * scale,
        };
        if !light.position.is_finite() || !light.intensity.is_finite() || light.intensity.min_element() < 0.0 {
            return Err(field_err(
                &format!("lights[{k}]"),
                "position and intensity must be finite, intensity non-negative".into(),
            ));
        }
        scene.lights.push(light);
    }
    let s = &scene.shading;
    for (name, v) in [("ambient", s.ambient), ("background", s.background)] {
        if !v.is_finite() || v.min_element() < 0.0 {
            return Err(field_err(&format!("shading.{name}"), format!("{v} must be finite and non-negative")));
        }
    }
    if !(s.subdivision.is_finite() && s.subdivision > 0.0) {
        return Err(field_err("shading.subdivision", format!("{} must be a finite positive length", s.subdivision)));
    }
    let triangles = shading_triangles(&scene);
    crate::budget::check_manifest(
        &manifest_path,
        "shading.subdivision",
        format!("a shading mesh of about {triangles:.3e} triangles (subdivision {})", s.subdivision),
        (triangles * BYTES_PER_SHADING_TRIANGLE) as u64,
    )?;
    if let Some(r) = &m.view_region {
        let (a, b) = (to_world(Vec3::from_array(r.min)), to_world(Vec3::from_array(r.max)));
        if !a.is_finite() || !b.is_finite() || a.cmpgt(b).any() {
            return Err(field_err("view_region", format!("min {a} must be finite and not above max {b}")));
        }
        // A flat region has no cells to bake: its PVS would be empty and every overlay frame too.
        if (b - a).min_element() <= 0.0 {
            return Err(field_err(
                "view_region",
                format!("has zero volume (min {a}, max {b}): it needs an extent on every axis"),
            ));
        }
        scene.view_region = Aabb::new(a, b);
    }
    for (k, r) in m.bake.unwalkable.iter().enumerate() {
        let (a, b) = (to_world(Vec3::from_array(r.min)), to_world(Vec3::from_array(r.max)));
        if !a.is_finite() || !b.is_finite() || a.cmpgt(b).any() {
            return Err(field_err(
                &format!("bake.unwalkable[{k}]"),
                format!("min {a} must be finite and not above max {b}"),
            ));
        }
        scene.unwalkable.push(Aabb::new(a, b));
    }
    let b = &m.bake;
    scene.bake = BakeDensities {
        cells: b.cells.unwrap_or(scene.bake.cells),
        face_grid: b.face_grid.unwrap_or(scene.bake.face_grid),
        mirror_grid: b.mirror_grid.unwrap_or(scene.bake.mirror_grid),
        patch_grid: b.patch_grid.unwrap_or(scene.bake.patch_grid),
    };
    use crate::pvs::params::{MAX_CELLS_PER_AXIS, MAX_FACE_GRID, MAX_MIRROR_GRID, MAX_PATCH_GRID};
    if let Some(c) = scene.bake.cells.iter().find(|&&c| c == 0 || c > MAX_CELLS_PER_AXIS) {
        return Err(field_err("bake.cells", format!("{c} cells along an axis: must be in 1..={MAX_CELLS_PER_AXIS}")));
    }
    for (name, v, max) in [
        ("bake.face_grid", scene.bake.face_grid, MAX_FACE_GRID),
        ("bake.mirror_grid", scene.bake.mirror_grid, MAX_MIRROR_GRID),
        ("bake.patch_grid", scene.bake.patch_grid, MAX_PATCH_GRID),
    ] {
        if v == 0 || v > max {
            return Err(field_err(name, format!("{v} must be in 1..={max}")));
        }
    }
    for (name, v) in &m.views {
        let spec = view_spec(v, &to_world).map_err(|e| field_err(&format!("views.{name}"), e))?;
        scene.views.insert(name.clone(), spec);
    }
    for (name, p) in &m.paths {
        if p.keyframes.len() < 2 || p.frames < 2 {
            return Err(field_err(&format!("paths.{name}"), "needs at least 2 keyframes and 2 frames".into()));
        }
        if p.frames > MAX_PATH_FRAMES {
            return Err(field_err(
                &format!("paths.{name}.frames"),
                format!("{} frames: at most {MAX_PATH_FRAMES} (over nine hours at 30 frames/s)", p.frames),
            ));
        }
        let keyframes = p
            .keyframes
            .iter()
            .map(|k| view_spec(k, &to_world))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| field_err(&format!("paths.{name}"), e))?;
        scene.paths.insert(name.clone(), CameraPath { keyframes, frames: p.frames });
    }
    if !(scene.near > 0.0 && scene.near.is_finite()) {
        return Err(field_err("near", "must be positive".into()));
    }
    // The points cameras start from are computed with in f32 as well: as far out as the
    // geometry is resolved, no farther.
    let extent = scene.bounds.diagonal();
    let r = scene.view_region;
    check_point_precision(extent, r.min.abs().max(r.max.abs()).max_element())
        .map_err(|e| field_err("view_region", e))?;
    for (name, v) in &scene.views {
        check_point_precision(extent, v.eye.abs().max(v.target.abs()).max_element())
            .map_err(|e| field_err(&format!("views.{name}"), e))?;
    }
    for (name, p) in &scene.paths {
        for k in &p.keyframes {
            check_point_precision(extent, k.eye.abs().max(k.target.abs()).max_element())
                .map_err(|e| field_err(&format!("paths.{name}"), e))?;
        }
    }
    scene.content_hash = scene.compute_content_hash();
    Ok(scene)
}

/// The scene must keep this many bits of position across its extent at its farthest
/// coordinate: extent D ≥ 2^7 × the f32 spacing (ulp) at the largest coordinate magnitude M.
pub const PRECISION_BITS: i32 = 7;

/// Precision as a checked property (docs/CONVENTIONS.md, "Float precision"). Vertices, cameras
/// and both pipelines work in f32, whose spacing at magnitude M is ulp(M) ≈ M · 2^-23: two
/// vertices closer than that are one point, and every vertex moves by up to ulp(M)/2 when the
/// scene is translated there. Refused, with that reason:
/// - D / ulp(M) < 2^[`PRECISION_BITS`] (128 steps): the scene's features — a few hundredths of
///   its extent, as the bundled scenes' cells, patches and mirrors are — are then a handful of
///   f32 steps, and the geometry itself changes (two-mirrors translated 1e6 from the origin
///   keeps 78 steps and had 3.7 % unexplained pixels; a metre-sized scene at 1e7 keeps 1.7
///   and had 54 % of its ids wrong). At 1e5 two-mirrors keeps 627 and measured 5e-5.
/// - D⁴ below f32's smallest normal with full precision (2^-126 / 2^-23) or M⁴ beyond f32's
///   largest: plane fitting and areas square squared lengths (a polygon's squared area is of
///   order D⁴), which underflow to zero ("mirror has zero area") or overflow.
fn check_precision(positions: &[Vec3]) -> Result<(), String> {
    if positions.is_empty() {
        return Ok(());
    }
    let bounds = Aabb::from_points(positions);
    let m = bounds.min.abs().max(bounds.max.abs()).max_element();
    let d = bounds.diagonal() as f64;
    let ulp = (f32::from_bits(m.to_bits() + 1) - m) as f64;
    if (m as f64).powi(4) > f32::MAX as f64 {
        return Err(format!(
            "float precision: coordinates reach {m:e}, whose fourth power (squared areas) overflows f32; scale the scene down"
        ));
    }
    // Resolution first: a scene moved far enough collapses to a point (extent 0), which is this.
    let steps = d / ulp;
    if steps < (1u64 << PRECISION_BITS) as f64 {
        return Err(format!(
            "float precision: coordinates reach {m:e}, where f32 resolves only {ulp:.3e}, so the scene's extent {d:.3e} spans {steps:.0} steps (at least {} are needed): the geometry would not be traced as given; move the scene nearer the origin (translate) or scale it up",
            1u64 << PRECISION_BITS
        ));
    }
    if d.powi(4) < (f32::MIN_POSITIVE / f32::EPSILON) as f64 {
        return Err(format!(
            "float precision: the scene's extent {d:.3e} is too small for f32 (squared areas, of order extent⁴, underflow and every polygon reads as zero area); scale the scene up"
        ));
    }
    Ok(())
}

/// [`check_precision`]'s resolution rule for a point (an eye, a target, a region corner) of
/// largest coordinate magnitude `m`, against the geometry's extent.
pub fn check_point_precision(extent: f32, m: f32) -> Result<(), String> {
    let ulp = (f32::from_bits(m.to_bits() + 1) - m) as f64;
    let steps = extent as f64 / ulp;
    if m.is_finite() && steps < (1u64 << PRECISION_BITS) as f64 {
        return Err(format!(
            "float precision: a coordinate of {m:e}, where f32 resolves only {ulp:.3e}, so the scene's extent {extent:.3e} spans {steps:.0} steps there (at least {} are needed): rays from there would not see the geometry as given",
            1u64 << PRECISION_BITS
        ));
    }
    Ok(())
}

/// A camera path's frames are computed up front and rendered one by one: bounded here.
pub const MAX_PATH_FRAMES: u32 = 1_000_000;

/// What one shading-mesh triangle costs at least: three vertices (position, normal, diffuse,
/// id) on the CPU, the same uploaded, and the diffuse precompute's per-vertex state.
const BYTES_PER_SHADING_TRIANGLE: f64 = 3.0 * 2.0 * 44.0;

/// The shading mesh's triangle count by the subdivision rule (docs/CONVENTIONS.md), counted by
/// the mesh's own rule ([`crate::diffuse::mesh::triangle_count`]: fan diagonals included, so a
/// polygon of many vertices is counted as the slivers it becomes).
fn shading_triangles(scene: &Scene) -> f64 {
    let l = scene.shading.subdivision;
    scene
        .polygon_ids()
        .map(|id| {
            let pts: Vec<Vec3> = scene.polygon_points(id).collect();
            crate::diffuse::mesh::triangle_count(&pts, l)
        })
        .sum()
}

fn list(names: &[String]) -> String {
    let mut s: Vec<&str> = names.iter().map(String::as_str).take(12).collect();
    if names.len() > 12 {
        s.push("…");
    }
    s.join(", ")
}

fn view_spec(v: &ViewSpecToml, to_world: &impl Fn(Vec3) -> Vec3) -> Result<ViewSpec, String> {
    let vfov = match v.hfov {
        Some(h) => {
            let aspect = v.hfov_aspect.unwrap_or(4.0 / 3.0);
            if !(aspect.is_finite() && aspect > 0.0) {
                return Err(format!("hfov_aspect {aspect} must be a finite positive width/height ratio"));
            }
            if !(h > 0.0 && h < 179.0) {
                return Err(format!("hfov {h} must be in (0, 179) degrees"));
            }
            2.0 * ((h.to_radians() * 0.5).tan() / aspect).atan().to_degrees()
        }
        None => v.vfov,
    };
    let spec = ViewSpec {
        eye: to_world(Vec3::from_array(v.eye)),
        target: to_world(Vec3::from_array(v.target)),
        up: Vec3::from_array(v.up),
        vfov_deg: vfov,
    };
    let cam = crate::geometry::Camera {
        eye: spec.eye,
        target: spec.target,
        up: spec.up,
        vfov_deg: vfov,
        width: 1,
        height: 1,
        near: 1.0,
    };
    cam.validate()?;
    Ok(spec)
}

/// Fits a plane to the polygons, checks coplanarity, and computes the mirror rectangle.
fn fit_mirror(
    scene: &Scene,
    name: &str,
    reflectance: f32,
    ids: Vec<PolygonId>,
    tol: f32,
    hint: Option<Vec3>,
) -> Result<Mirror, String> {
    let mut vector_area = Vec3::ZERO;
    let mut area = 0.0f32;
    let mut weighted = Vec3::ZERO;
    // Centroid relative to a reference vertex, for precision far from the origin.
    let reference = scene.polygon_points(ids[0]).next().unwrap();
    for &id in &ids {
        let pts: Vec<Vec3> = scene.polygon_points(id).collect();
        let va = super::model::vector_area(&pts);
        vector_area += va;
        let a = va.length();
        area += a;
        let c = pts.iter().map(|p| *p - reference).sum::<Vec3>() / pts.len() as f32;
        weighted += c * a;
    }
    // Overflow first: an infinite area would otherwise read as "cancels out" below.
    if !area.is_finite() || !vector_area.is_finite() || !weighted.is_finite() {
        return Err(format!("mirror '{name}': its area overflows f32 (coordinates too large for this scene)"));
    }
    if area <= 1e-12 * scene.bounds.diagonal().powi(2) || vector_area.length() <= 1e-6 * area {
        return Err(format!("mirror '{name}' has zero area (or its polygons cancel out)"));
    }
    let mut normal = vector_area.normalize();
    if let Some(h) = hint {
        if normal.dot(h) < 0.0 {
            normal = -normal;
        }
    }
    let point = reference + weighted / area;
    let plane = Plane::new(point, normal);
    for &id in &ids {
        for p in scene.polygon_points(id) {
            let d = plane.signed_distance(p).abs();
            if d > tol {
                return Err(format!("mirror '{name}' is not planar: polygon {} has a vertex {d:.3e} from the fitted plane (tolerance {tol:.3e})", id.0));
            }
        }
    }
    // Rectangle axes: along the longest edge of the largest polygon, projected into the plane.
    let largest = *ids
        .iter()
        .max_by(|a, b| scene.polygon_vector_area(**a).length().total_cmp(&scene.polygon_vector_area(**b).length()))
        .unwrap();
    let pts: Vec<Vec3> = scene.polygon_points(largest).collect();
    let mut edge = Vec3::ZERO;
    for i in 0..pts.len() {
        let e = pts[(i + 1) % pts.len()] - pts[i];
        if e.length() > edge.length() {
            edge = e;
        }
    }
    let u = (edge - edge.dot(normal) * normal).normalize();
    let v = normal.cross(u);
    let (mut lo, mut hi) = (Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY));
    for &id in &ids {
        for p in scene.polygon_points(id) {
            let d = p - point;
            let st = Vec2::new(d.dot(u), d.dot(v));
            lo = lo.min(st);
            hi = hi.max(st);
        }
    }
    let rect = Rect3::new(point + lo.x * u + lo.y * v, u * (hi.x - lo.x), v * (hi.y - lo.y));
    Ok(Mirror { name: name.to_string(), reflectance, plane, rect, polygon_ids: ids, area })
}

#[cfg(test)]
mod precision_tests {
    use super::*;

    fn cube(scale: f32, offset: f32) -> Vec<Vec3> {
        (0..8).map(|k| Vec3::new((k & 1) as f32, (k >> 1 & 1) as f32, (k >> 2 & 1) as f32) * scale + offset).collect()
    }

    #[test]
    fn coordinates_beyond_what_f32_resolves_at_the_scene_size_are_refused() {
        // A metre cube: fine at the origin and at 1e5 (222 steps), refused at 1e6 (27) and 1e7 (1.7).
        assert!(check_precision(&cube(1.0, 0.0)).is_ok());
        assert!(check_precision(&cube(1.0, 1e5)).is_ok());
        for offset in [1e6, 1e7, -3e7] {
            let e = check_precision(&cube(1.0, offset)).unwrap_err();
            assert!(e.starts_with("float precision") && e.contains("steps"), "{e}");
        }
        // Scale alone keeps relative precision, until squared areas underflow or overflow.
        assert!(check_precision(&cube(1e-6, 0.0)).is_ok());
        assert!(check_precision(&cube(1e6, 0.0)).is_ok());
        assert!(check_precision(&cube(1e-12, 0.0)).unwrap_err().contains("too small"));
        assert!(check_precision(&cube(1e12, 0.0)).unwrap_err().contains("overflows"));
        // A camera point: as far out as the geometry is resolved.
        assert!(check_point_precision(1.7, 1e5).is_ok());
        assert!(check_point_precision(1.7, 1e7).is_err());
    }
}
