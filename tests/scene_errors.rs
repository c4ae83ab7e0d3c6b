//! Bad input: every case gets a clear error naming the file and the field, never a panic.

mod common;

use common::temp_scene;
use mirrorvis::scene::load_scene;

fn load_err(manifest: &str, files: &[(&str, &str)]) -> String {
    let (_dir, p) = temp_scene(manifest, files);
    match load_scene(&p) {
        Ok(_) => panic!("expected an error for manifest:\n{manifest}"),
        Err(e) => e.to_string(),
    }
}

const HEAD: &str = "name = \"t\"\n[geometry]\nobj = \"m.obj\"\n";

#[test]
fn missing_obj_file_names_the_file() {
    let e = load_err(HEAD, &[]);
    assert!(e.contains("m.obj") && e.contains("not found"), "{e}");
}

#[test]
fn missing_manifest_names_the_file() {
    let e = load_scene(std::path::Path::new("/nonexistent/scene.toml")).unwrap_err().to_string();
    assert!(e.contains("/nonexistent/scene.toml"), "{e}");
}

#[test]
fn malformed_obj_is_reported() {
    let e = load_err(HEAD, &[("m.obj", "v 0 0 0\nv 1 0 zz\nf 1 2 3\n")]);
    assert!(e.contains("m.obj") && e.contains("malformed"), "{e}");
    let e = load_err(HEAD, &[("m.obj", "v 0 0 0\nv 1 0 0\nf 1 2 9\n")]);
    assert!(e.contains("m.obj"), "{e}");
    let e = load_err(HEAD, &[("m.obj", "v 0 0 0\nv 1 0 0\nl 1 2\n")]);
    assert!(e.contains("m.obj") && e.contains("2 vertices"), "{e}");
}

#[test]
fn nan_and_inf_coordinates_are_rejected() {
    for bad in ["nan", "inf", "-inf"] {
        let obj = format!("v 0 0 0\nv 1 {bad} 0\nv 1 0 1\nf 1 2 3\n");
        let e = load_err(HEAD, &[("m.obj", &obj)]);
        assert!(e.contains("m.obj") && e.contains("non-finite") && e.contains("vertex 2"), "{bad}: {e}");
    }
    let e = load_err(
        &format!("{HEAD}[[mirrors]]\nname = \"q\"\nreflectance = 0.5\nquad = [[0,0,0],[1,0,0],[1,nan,1],[0,0,1]]\n"),
        &[("m.obj", common::QUAD_OBJ)],
    );
    assert!(e.contains("mirrors[0] 'q'.quad") && e.contains("non-finite"), "{e}");
}

#[test]
fn empty_scene_is_rejected() {
    let e = load_err(HEAD, &[("m.obj", "# nothing\nv 0 0 0\n")]);
    assert!(e.contains("no faces"), "{e}");
}

#[test]
fn non_planar_mirror_names_polygon_and_distance() {
    let obj = "o flat\nv 0 0 0\nv 1 0 0\nv 1 0 1\nv 0 0 1\nf 1 2 3 4\no bent\nv 1 0 0\nv 2 0.5 0\nv 2 0.5 1\nv 1 0 1\nf 5 6 7 8\n";
    let m = format!("{HEAD}[[mirrors]]\nname = \"m\"\nmaterial = \"(default)\"\nreflectance = 0.5\n");
    let e = load_err(&m, &[("m.obj", obj)]);
    assert!(e.contains("not planar") && e.contains("polygon ") && e.contains("from the fitted plane"), "{e}");
    assert!(e.contains("scene.toml") && e.contains("mirrors[0] 'm'"), "{e}");
}

#[test]
fn zero_area_mirror_is_rejected() {
    let obj = "o z\nv 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\no other\nv 0 1 0\nv 1 1 0\nv 0 1 1\nf 4 5 6\n";
    let e =
        load_err(&format!("{HEAD}[[mirrors]]\nname = \"m\"\nobject = \"z\"\nreflectance = 0.5\n"), &[("m.obj", obj)]);
    assert!(e.contains("zero area"), "{e}");
}

#[test]
fn reflectance_outside_unit_interval_is_rejected() {
    for r in ["0.0", "1.5", "-0.2", "nan"] {
        let e = load_err(
            &format!("{HEAD}[[mirrors]]\nname = \"m\"\npolygons = [1]\nreflectance = {r}\n"),
            &[("m.obj", common::QUAD_OBJ)],
        );
        assert!(e.contains("reflectance") && e.contains("outside (0, 1]"), "{r}: {e}");
    }
}

#[test]
fn unknown_selections_and_fields_are_named() {
    let e = load_err(
        &format!("{HEAD}[[mirrors]]\nname = \"m\"\nobject = \"nope\"\nreflectance = 0.5\n"),
        &[("m.obj", common::QUAD_OBJ)],
    );
    assert!(e.contains("no object named 'nope'"), "{e}");
    let e = load_err(
        &format!("{HEAD}[[mirrors]]\nname = \"m\"\npolygons = [7]\nreflectance = 0.5\n"),
        &[("m.obj", common::QUAD_OBJ)],
    );
    assert!(e.contains("polygon id 7"), "{e}");
    let e = load_err(&format!("{HEAD}colour = 3\n"), &[("m.obj", common::QUAD_OBJ)]);
    assert!(e.contains("scene.toml") && e.contains("colour"), "{e}");
    let e = load_err("name = \"t\"\n[geometry]\ngenerator = \"nope\"\n", &[]);
    assert!(e.contains("unknown generator 'nope'"), "{e}");
    let e = load_err(&format!("{HEAD}[views.v]\neye = [0,1,0]\ntarget = [0,1,0]\n"), &[("m.obj", common::QUAD_OBJ)]);
    assert!(e.contains("views.v") && e.contains("target equals eye"), "{e}");
}

#[test]
fn unknown_view_name_lists_the_views() {
    let (_d, p) =
        temp_scene(&format!("{HEAD}[views.front]\neye = [0,1,3]\ntarget = [0,0,0]\n"), &[("m.obj", common::QUAD_OBJ)]);
    let scene = load_scene(&p).unwrap();
    let args = mirrorvis::cli::CameraArgs {
        view: Some("back".into()),
        eye: None,
        target: None,
        up: "0,1,0".into(),
        vfov: 60.0,
        size: "8x8".into(),
    };
    let e = args.camera(&scene).unwrap_err().to_string();
    assert!(e.contains("no view named 'back'") && e.contains("front"), "{e}");
}

#[test]
fn polygon_ids_follow_file_order_across_objects_and_materials() {
    let obj = "mtllib m.mtl\no a\nusemtl red\nv 0 0 0\nv 1 0 0\nv 1 1 0\nf 1 2 3\nusemtl blue\nf 1 3 2\no b\nusemtl red\nv 5 0 0\nv 6 0 0\nv 6 1 0\nv 5 1 0\nf 4 5 6 7\n";
    let mtl = "newmtl red\nKd 1 0 0\nnewmtl blue\nKd 0 0 1\n";
    let (_d, p) = temp_scene(HEAD, &[("m.obj", obj), ("m.mtl", mtl)]);
    let s = load_scene(&p).unwrap();
    assert_eq!(s.polygon_count(), 3);
    use mirrorvis::ids::PolygonId;
    assert_eq!(s.polygon(PolygonId(3)).len(), 4);
    let names: Vec<&str> =
        s.polygon_ids().map(|id| s.materials[s.polygon_material[id.index()] as usize].name.as_str()).collect();
    assert_eq!(names, ["red", "blue", "red"]);
    let objs: Vec<&str> = s.polygon_ids().map(|id| s.objects[s.polygon_object[id.index()] as usize].as_str()).collect();
    assert_eq!(objs, ["a", "a", "b"]);
}
