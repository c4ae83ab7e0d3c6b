//! Bad scene manifests: unknown keys in every table, NaN/∞/zero/negative values, degenerate
//! geometry, duplicated names and ids, bad references, generator parameters that would
//! allocate without bound. Each runs `mirrorvis scene` (load and validate only).

use super::harness::Case;

const BASE: &str = r#"name = "t"
[geometry]
generator = "mirror-45"
params = { tiles = 2 }

[[mirrors]]
name = "mirror"
object = "mirror"
reflectance = 0.9

[[lights]]
position = [2.0, 0.0, 2.0]
intensity = [6, 6, 6]

[shading]
ambient = [0.1, 0.1, 0.1]
subdivision = 0.5

[view_region]
min = [-0.5, -0.5, 2.0]
max = [0.5, 0.5, 4.0]

[bake]
cells = [2, 1, 2]

[views.front]
eye = [0.0, 0.0, 4.0]
target = [0.0, 0.0, 0.0]

[paths.p]
frames = 3
keyframes = [{ eye = [0.0, 0.0, 4.0], target = [0.0, 0.0, 0.0] }, { eye = [0.1, 0.0, 3.0], target = [0.0, 0.0, 0.0] }]
"#;

/// BASE with `from` replaced by `to` (which must occur), loaded by `mirrorvis scene`.
fn edit(name: &str, from: &str, to: &str, expect: &[&str]) -> Case {
    assert!(BASE.contains(from), "{name}: '{from}' is not in the base manifest");
    with(name, &BASE.replacen(from, to, 1), expect)
}

/// BASE with `text` appended.
fn add(name: &str, text: &str, expect: &[&str]) -> Case {
    with(name, &format!("{BASE}\n{text}\n"), expect)
}

fn with(name: &str, manifest: &str, expect: &[&str]) -> Case {
    let mut e = vec!["scene.toml"];
    e.extend_from_slice(expect);
    Case::new(name, "scene {d}/scene.toml", &e).file("scene.toml", manifest)
}

const MIRROR: &str = "object = \"mirror\"\nreflectance = 0.9";

pub fn cases() -> Vec<Case> {
    vec![
        // Unknown keys, one per table.
        add("unknown-top-level-key", "colour = 1", &["colour"]),
        edit("unknown-geometry-key", "generator = ", "objfile = 1\ngenerator = ", &["objfile"]),
        edit("unknown-generator-param", "tiles = 2", "tiles = 2, tilez = 3", &["tilez"]),
        edit("unknown-mirror-key", MIRROR, &format!("{MIRROR}\nshiny = true"), &["shiny"]),
        edit("unknown-light-key", "intensity = [6, 6, 6]", "intensity = [6, 6, 6]\ncolor = 1", &["color"]),
        edit("unknown-shading-key", "subdivision = 0.5", "subdivision = 0.5\ngamma = 2", &["gamma"]),
        edit("unknown-view-region-key", "max = [0.5, 0.5, 4.0]", "max = [0.5, 0.5, 4.0]\nmid = 1", &["mid"]),
        edit("unknown-bake-key", "cells = [2, 1, 2]", "cells = [2, 1, 2]\nsamples = 3", &["samples"]),
        add("unknown-unwalkable-key", "[[bake.unwalkable]]\nmin = [0, 0, 0]\nmax = [1, 1, 1]\nsize = 2", &["size"]),
        edit("unknown-view-key", "target = [0.0, 0.0, 0.0]\n\n[paths", "target = [0.0, 0.0, 0.0]\nroll = 3\n\n[paths", &["roll"]),
        edit("unknown-path-key", "frames = 3", "frames = 3\nloop = true", &["loop"]),
        edit("unknown-keyframe-key", "{ eye = [0.0, 0.0, 4.0],", "{ fov = 3, eye = [0.0, 0.0, 4.0],", &["fov"]),
        add("unknown-material-key", "[materials.target]\nalbedo = [1, 1, 1]\nkd = 2", &["kd"]),
        // Syntax and types.
        with("toml-syntax-error", "name = \"t\"\n[geometry\n", &[]),
        with("toml-duplicate-key", &format!("name = \"u\"\n{BASE}"), &["name"]),
        with("empty-manifest", "", &["name"]),
        Case::new("manifest-not-utf8", "scene {d}/scene.toml", &["scene.toml"]).file("scene.toml", b"name = \"\xff\xfe\"\n"),
        edit("wrong-type-reflectance", "reflectance = 0.9", "reflectance = \"high\"", &["reflectance"]),
        // Names used in paths, duplicates.
        edit("name-with-parent-dir", "name = \"t\"", "name = \"../../evil\"", &["name"]),
        edit("name-with-slash", "name = \"t\"", "name = \"a/b\"", &["name"]),
        edit("name-empty", "name = \"t\"", "name = \"\"", &["name"]),
        add("mirror-name-duplicate", "[[mirrors]]\nname = \"mirror\"\npolygons = [2]\nreflectance = 0.5", &["mirror", "duplicate"]),
        edit("mirror-polygon-listed-twice", MIRROR, "polygons = [1, 1]\nreflectance = 0.9", &["polygons", "twice"]),
        add("mirror-each-polygon-name-clash", "[[mirrors]]\nname = \"w\"\npolygons = [2, 3]\neach_polygon = true\nreflectance = 0.5\n[[mirrors]]\nname = \"w-1\"\npolygons = [4]\nreflectance = 0.5", &["w-1", "duplicate"]),
        add("mirror-polygon-in-two-mirrors", "[[mirrors]]\nname = \"again\"\npolygons = [1]\nreflectance = 0.5", &["already belongs"]),
        edit("hide-polygons-duplicate", "generator = \"mirror-45\"", "generator = \"mirror-45\"\nhide_polygons = [3, 3]", &["hide_polygons", "twice"]),
        edit("hide-polygons-zero", "generator = \"mirror-45\"", "generator = \"mirror-45\"\nhide_polygons = [0]", &["hide_polygons"]),
        edit("hide-polygons-out-of-range", "generator = \"mirror-45\"", "generator = \"mirror-45\"\nhide_polygons = [4294967295]", &["hide_polygons"]),
        edit("hide-a-mirror-polygon", "generator = \"mirror-45\"", "generator = \"mirror-45\"\nhide_polygons = [1]", &["hidden"]),
        // Mirrors: selection, reflectance, geometry.
        edit("mirror-reflectance-nan", "reflectance = 0.9", "reflectance = nan", &["reflectance"]),
        edit("mirror-reflectance-zero", "reflectance = 0.9", "reflectance = 0.0", &["reflectance"]),
        edit("mirror-reflectance-above-one", "reflectance = 0.9", "reflectance = 1.5", &["reflectance"]),
        edit("mirror-reflectance-inf", "reflectance = 0.9", "reflectance = inf", &["reflectance"]),
        edit("mirror-object-unknown", "object = \"mirror\"", "object = \"nope\"", &["nope"]),
        edit("mirror-material-unknown", "object = \"mirror\"", "material = \"nope\"", &["nope"]),
        edit("mirror-two-selectors", "object = \"mirror\"", "object = \"mirror\"\npolygons = [1]", &["exactly one"]),
        edit("mirror-no-selector", "object = \"mirror\"\n", "", &["exactly one"]),
        edit("mirror-polygon-zero", "object = \"mirror\"", "polygons = [0]", &["polygons"]),
        edit("mirror-polygon-out-of-range", "object = \"mirror\"", "polygons = [99999]", &["polygons"]),
        edit("mirror-polygons-empty", "object = \"mirror\"", "polygons = []", &["selects no polygons"]),
        edit("mirror-not-planar", "object = \"mirror\"", "polygons = [1, 2]", &["not planar"]),
        edit("mirror-quad-nan", "object = \"mirror\"", "quad = [[0, 0, 0], [1, 0, 0], [1, nan, 0], [0, 1, 0]]", &["quad"]),
        edit("mirror-quad-zero-area", "object = \"mirror\"", "quad = [[0, 0, 0], [0, 0, 0], [0, 0, 0], [0, 0, 0]]", &["zero area"]),
        edit("mirror-quad-not-planar", "object = \"mirror\"", "quad = [[0, 0, 0], [1, 0, 0], [1, 1, 1], [0, 1, 0]]", &["not planar"]),
        edit("mirror-quad-overflow", "object = \"mirror\"", "quad = [[0, 0, 0], [3e38, 0, 0], [3e38, 3e38, 0], [0, 3e38, 0]]", &["overflow"]),
        edit("mirror-quad-albedo-nan", "object = \"mirror\"", "quad = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]\nalbedo = [nan, 0, 0]", &["albedo"]),
        edit("mirror-quad-albedo-negative", "object = \"mirror\"", "quad = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]\nalbedo = [-1, 0, 0]", &["albedo"]),
        edit("mirror-normal-hint-zero", MIRROR, &format!("{MIRROR}\nnormal_hint = [0, 0, 0]"), &["normal_hint"]),
        edit("mirror-normal-hint-nan", MIRROR, &format!("{MIRROR}\nnormal_hint = [nan, 0, 0]"), &["normal_hint"]),
        add("planarity-tolerance-nan", "planarity_tolerance = nan", &["planarity_tolerance"]),
        with("planarity-tolerance-negative", &BASE.replacen("[geometry]", "planarity_tolerance = -1.0\n[geometry]", 1), &["planarity_tolerance"]),
        // Geometry, generators and their budgets.
        edit("geometry-neither", "generator = \"mirror-45\"\n", "", &["exactly one"]),
        edit("geometry-both", "generator = \"mirror-45\"", "generator = \"mirror-45\"\nobj = \"x.obj\"", &["exactly one"]),
        edit("generator-unknown", "\"mirror-45\"", "\"mirror-46\"", &["mirror-46"]),
        edit("generator-tiles-zero", "tiles = 2", "tiles = 0", &["tiles"]),
        edit("generator-tiles-string", "tiles = 2", "tiles = \"2\"", &["tiles"]),
        edit("generator-tiles-huge", "tiles = 2", "tiles = 100000", &["tiles", "limit"]),
        edit("generator-tiles-negative", "tiles = 2", "tiles = -3", &["tiles"]),
        with("generator-segments-2e9", &two_mirrors("segments = 2000000000"), &["segments", "limit"]),
        with("generator-width-nan", &two_mirrors("width = nan"), &["width"]),
        with("generator-width-negative", &two_mirrors("width = -2.0"), &["width"]),
        with("generator-width-zero", &two_mirrors("width = 0.0"), &["width"]),
        with("generator-width-1e30", &two_mirrors("width = 1e30"), &["width"]),
        with("generator-paper-hall-quads-2e9", "name = \"p\"\n[geometry]\ngenerator = \"paper-hall\"\nparams = { quads = 2000000000 }\n", &["quads"]),
        with("generator-paper-hall-quads-few", "name = \"p\"\n[geometry]\ngenerator = \"paper-hall\"\nparams = { quads = 5 }\n", &["quads"]),
        edit("scale-zero", "generator = \"mirror-45\"", "generator = \"mirror-45\"\nscale = 0.0", &["scale"]),
        edit("scale-negative", "generator = \"mirror-45\"", "generator = \"mirror-45\"\nscale = -1.0", &["scale"]),
        edit("scale-nan", "generator = \"mirror-45\"", "generator = \"mirror-45\"\nscale = nan", &["scale"]),
        edit("scale-overflow", "generator = \"mirror-45\"", "generator = \"mirror-45\"\nscale = 1e38", &["scale", "overflow"]),
        edit("translate-inf", "generator = \"mirror-45\"", "generator = \"mirror-45\"\ntranslate = [inf, 0, 0]", &["translate"]),
        // Lights, shading, materials.
        edit("light-position-nan", "position = [2.0, 0.0, 2.0]", "position = [nan, 0.0, 2.0]", &["lights[0]"]),
        edit("light-intensity-negative", "intensity = [6, 6, 6]", "intensity = [-6, 6, 6]", &["lights[0]"]),
        edit("light-intensity-inf", "intensity = [6, 6, 6]", "intensity = [inf, 6, 6]", &["lights[0]"]),
        edit("ambient-nan", "ambient = [0.1, 0.1, 0.1]", "ambient = [nan, 0.1, 0.1]", &["ambient"]),
        edit("ambient-negative", "ambient = [0.1, 0.1, 0.1]", "ambient = [-0.1, 0.1, 0.1]", &["ambient"]),
        edit("background-inf", "subdivision = 0.5", "subdivision = 0.5\nbackground = [inf, 0, 0]", &["background"]),
        edit("subdivision-zero", "subdivision = 0.5", "subdivision = 0.0", &["subdivision"]),
        edit("subdivision-negative", "subdivision = 0.5", "subdivision = -1.0", &["subdivision"]),
        edit("subdivision-nan", "subdivision = 0.5", "subdivision = nan", &["subdivision"]),
        // The mesh caps splits per edge at 512, so a tiny length costs 512² per polygon: with
        // 40,000 polygons that is ~2e10 triangles.
        with(
            "subdivision-tiny",
            &BASE.replacen("subdivision = 0.5", "subdivision = 1e-7", 1).replacen("tiles = 2", "tiles = 200", 1),
            &["subdivision", "limit"],
        ),
        add("material-unknown", "[materials.nope]\nalbedo = [1, 1, 1]", &["materials.nope"]),
        add("material-albedo-nan", "[materials.target]\nalbedo = [nan, 1, 1]", &["albedo"]),
        add("material-albedo-negative", "[materials.target]\nalbedo = [-1, 1, 1]", &["albedo"]),
        // View region, bake densities.
        edit("view-region-min-above-max", "min = [-0.5, -0.5, 2.0]", "min = [0.6, -0.5, 2.0]", &["view_region"]),
        edit("view-region-zero-volume", "min = [-0.5, -0.5, 2.0]", "min = [-0.5, 0.5, 2.0]", &["view_region", "zero volume"]),
        edit("view-region-nan", "min = [-0.5, -0.5, 2.0]", "min = [nan, -0.5, 2.0]", &["view_region"]),
        edit("view-region-inf", "max = [0.5, 0.5, 4.0]", "max = [inf, 0.5, 4.0]", &["view_region"]),
        add("unwalkable-min-above-max", "[[bake.unwalkable]]\nmin = [1, 1, 1]\nmax = [0, 0, 0]", &["bake.unwalkable[0]"]),
        add("unwalkable-nan", "[[bake.unwalkable]]\nmin = [nan, 1, 1]\nmax = [2, 2, 2]", &["bake.unwalkable[0]"]),
        edit("bake-cells-zero", "cells = [2, 1, 2]", "cells = [0, 1, 2]", &["bake.cells"]),
        edit("bake-cells-u32-max", "cells = [2, 1, 2]", "cells = [4294967295, 1, 1]", &["bake.cells"]),
        edit("bake-cells-negative", "cells = [2, 1, 2]", "cells = [-2, 1, 2]", &["cells"]),
        edit("bake-face-grid-zero", "cells = [2, 1, 2]", "cells = [2, 1, 2]\nface_grid = 0", &["bake.face_grid"]),
        edit("bake-mirror-grid-huge", "cells = [2, 1, 2]", "cells = [2, 1, 2]\nmirror_grid = 100000", &["bake.mirror_grid"]),
        edit("bake-patch-grid-huge", "cells = [2, 1, 2]", "cells = [2, 1, 2]\npatch_grid = 65", &["bake.patch_grid"]),
        // Views and paths.
        edit("view-eye-nan", "eye = [0.0, 0.0, 4.0]\ntarget", "eye = [nan, 0.0, 4.0]\ntarget", &["views.front"]),
        edit("view-eye-1e30", "eye = [0.0, 0.0, 4.0]\ntarget", "eye = [1e30, 1e30, 1e30]\ntarget", &["views.front", "too large"]),
        edit("view-target-equals-eye", "target = [0.0, 0.0, 0.0]\n\n[paths", "target = [0.0, 0.0, 4.0]\n\n[paths", &["views.front", "target equals eye"]),
        edit("view-vfov-zero", "target = [0.0, 0.0, 0.0]\n\n[paths", "target = [0.0, 0.0, 0.0]\nvfov = 0\n\n[paths", &["vfov"]),
        edit("view-vfov-nan", "target = [0.0, 0.0, 0.0]\n\n[paths", "target = [0.0, 0.0, 0.0]\nvfov = nan\n\n[paths", &["vfov"]),
        edit("view-hfov-nan", "target = [0.0, 0.0, 0.0]\n\n[paths", "target = [0.0, 0.0, 0.0]\nhfov = nan\n\n[paths", &["views.front"]),
        edit("view-hfov-aspect-zero", "target = [0.0, 0.0, 0.0]\n\n[paths", "target = [0.0, 0.0, 0.0]\nhfov = 60\nhfov_aspect = 0\n\n[paths", &["hfov_aspect"]),
        edit("view-hfov-aspect-negative", "target = [0.0, 0.0, 0.0]\n\n[paths", "target = [0.0, 0.0, 0.0]\nhfov = 60\nhfov_aspect = -1\n\n[paths", &["hfov_aspect"]),
        edit("view-up-zero", "target = [0.0, 0.0, 0.0]\n\n[paths", "target = [0.0, 0.0, 0.0]\nup = [0, 0, 0]\n\n[paths", &["up"]),
        edit("path-frames-4e9", "frames = 3", "frames = 4000000000", &["paths.p", "frames"]),
        edit("path-frames-one", "frames = 3", "frames = 1", &["paths.p"]),
        edit("path-one-keyframe", ", { eye = [0.1, 0.0, 3.0], target = [0.0, 0.0, 0.0] }]", "]", &["paths.p"]),
        edit("path-keyframe-nan", "{ eye = [0.1, 0.0, 3.0]", "{ eye = [nan, 0.0, 3.0]", &["paths.p"]),
        // Near plane.
        add("near-zero", "near = 0.0", &["near"]),
        add("near-negative", "near = -1.0", &["near"]),
        add("near-nan", "near = nan", &["near"]),
        add("near-inf", "near = inf", &["near"]),
    ]
    .into_iter()
    .map(fix_top_level)
    .collect()
}

/// Keys appended after the last table would land in it; top-level ones go first instead.
fn fix_top_level(mut c: Case) -> Case {
    for (_, content) in &mut c.files {
        let text = String::from_utf8_lossy(content).into_owned();
        for key in ["colour = 1", "planarity_tolerance = nan", "near = 0.0", "near = -1.0", "near = nan", "near = inf"]
        {
            let tail = format!("\n{key}\n");
            if text.ends_with(&tail) {
                *content = format!("{key}\n{}", &text[..text.len() - tail.len()]).into_bytes();
            }
        }
    }
    c
}

fn two_mirrors(param: &str) -> String {
    format!("name = \"t2\"\n[geometry]\ngenerator = \"two-mirrors\"\nparams = {{ {param} }}\n")
}
