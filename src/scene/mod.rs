//! Scenes: the manifest, OBJ loading, generated scenes, mirror fitting, and export.

pub mod builder;
pub mod clusters;
pub mod export;
pub mod generate;
pub mod lint;
pub mod load;
pub mod manifest;
pub mod model;
pub mod obj;
pub mod summary;
pub mod t_junctions;

pub use clusters::{ClusterTable, CLUSTER_TRIANGLES};
pub use load::{build_scene, load_scene};

/// `scenes/NAME/scene.toml` of this repository, loaded: the unit tests' scenes.
#[cfg(test)]
pub fn bundled(name: &str) -> Scene {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes").join(name).join("scene.toml");
    load_scene(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}
/// A scene of `soup`'s polygons (no mirrors, none hidden, bounds their box) on a generator's
/// manifest: the unit tests' hand-made geometry.
#[cfg(test)]
pub fn from_soup(soup: &builder::PolygonSoup) -> Scene {
    let text = "name = \"t\"\n[geometry]\ngenerator = \"box-door\"\n";
    let manifest = manifest::Manifest::from_str(text, std::path::Path::new("t.toml")).unwrap();
    let mut scene = build_scene(&manifest, std::path::Path::new("."), None).unwrap();
    scene.positions = soup.positions.clone();
    scene.polygon_offsets = soup.offsets.clone();
    scene.polygon_vertices = soup.vertices.clone();
    scene.polygon_material = soup.material.clone();
    scene.polygon_object = soup.object.clone();
    scene.polygon_mirror = vec![NO_MIRROR; soup.polygon_count()];
    scene.polygon_hidden = vec![false; soup.polygon_count()];
    scene.bounds = crate::geometry::Aabb::from_points(&soup.positions);
    scene
}
pub use model::*;
