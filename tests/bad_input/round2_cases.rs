//! Hostile input, round two (issue 24): one table per family — the one writer and special
//! targets, folders replaced as units, names used as file names, special files where inputs
//! are read, budgets from files and flags, closed or full stdout, caches that must check
//! themselves, values read from files, float precision. Every case runs the real binary; write
//! cases also prove nothing was destroyed (old outputs byte-identical, links and FIFOs still
//! what they were, link targets untouched).

use std::path::Path;

use super::file_cases::{baked, baked_with_report, fifo, frame, frame_files, link, MTL, OBJ_SCENE, QUAD};
use super::harness::{scene_text, Case, Stdout};

fn m45(name: &str, args: &str, expect: &[&str]) -> Case {
    Case::new(name, &format!("{args} {{d}}/scene.toml"), expect).file("scene.toml", scene_text("mirror-45"))
}

fn two(name: &str, args: &str, expect: &[&str]) -> Case {
    Case::new(name, &format!("{args} {{d}}/scene.toml"), expect).file("scene.toml", scene_text("two-mirrors"))
}

const BAKE: &str = "bake --preset fast --source ray --cells 1x1x1";
const TRACE: &str = "trace --view front --size 8x6 --depth 1";

/// A valid `stats.json` for the 8x6 frames of [`frame`], with `camera` replaced by `f`.
fn stats(f: impl FnOnce(&mut serde_json::Value)) -> Vec<u8> {
    let mut v = serde_json::json!({
        "camera": { "eye": [0.0, 0.0, 4.0], "target": [0.0, 0.0, 0.0], "up": [0.0, 1.0, 0.0],
                    "vfov_deg": 60.0, "width": 8, "height": 6, "near": 0.001 }
    });
    f(&mut v["camera"]);
    serde_json::to_vec(&v).unwrap()
}

/// `compare {d}/r {d}/t --scene {d}/scene.toml` on mirror-45, with valid frames and camera.
fn classify(name: &str, args: &str, expect: &[&str]) -> Case {
    let mut c = Case::new(name, &format!("compare {{d}}/r {{d}}/t --scene {{d}}/scene.toml {args}"), expect)
        .file("scene.toml", scene_text("mirror-45"))
        .file("r/stats.json", stats(|_| {}));
    c.files.extend(frame_files("r", &frame(8, 6, 2)));
    c.files.extend(frame_files("t", &frame(8, 6, 2)));
    c
}

fn with_file(mut c: Case, name: &str, content: impl AsRef<[u8]>) -> Case {
    c.files.retain(|(n, _)| n != name);
    c.file(name, content)
}

const RASTER: &str = "[[raster_vs_tracer]]\nviews = [\"*\"]\nsize = [8, 8]\ndepths = [1]\nmax_real = 0\nmax_tie_rate = 0.0\nmax_edge_rate = 0.0\nmax_flip_mean = 0.0\nmax_reflected_colour_difference = 0.0\nmeasured = { tie_rate = 0.0, edge_rate = 0.0, flip_mean = 0.0, reflected_colour_difference = 0.0 }\n";

fn tolerances(classify: &str, raster_edit: (&str, &str)) -> String {
    format!("[classify]\n{classify}\n{}", RASTER.replacen(raster_edit.0, raster_edit.1, 1))
}

/// The one writer: targets that are not regular files are streamed only for `--json` and
/// refused elsewhere (never replaced); temporaries are exclusive and unpredictable; a full disk
/// leaves the old file; every input a command reads is known to the guard.
pub fn write_cases() -> Vec<Case> {
    let objs = |c: Case| c.file("scene.toml", OBJ_SCENE).file("m.obj", QUAD).file("m.mtl", MTL);
    let spaced_obj = "mtllib my mat.mtl\nv 0 0 0\nv 1 0 0\nv 1 0 1\nv 0 0 1\nusemtl red\nf 1 2 3 4\n";
    let pvs = baked().encode();
    let r = || frame_files("r", &frame(8, 6, 2));
    let t = || frame_files("t", &frame(8, 6, 2));
    let cmp = |name: &str, args: &str, expect: &[&str]| {
        let mut c = Case::new(name, &format!("compare {{d}}/r {{d}}/t {args}"), expect);
        c.files.extend(r());
        c.files.extend(t());
        c
    };
    let old_frame = |c: Case| {
        let mut c = c;
        c.files.extend(frame_files("o", &frame(4, 4, 1)));
        c.file("o/stats.json", "{\"old\": true}")
    };
    vec![
        m45("bake-out-dev-null", &format!("{BAKE} --out /dev/null"), &["--out", "/dev/null", "character device"])
            .check(|_, _| still_char_device("/dev/null")),
        m45("bake-out-fifo", &format!("{BAKE} --out {{d}}/db.pvs"), &["db.pvs", "FIFO"]).setup(|d| fifo(d, "db.pvs")),
        m45("bake-out-dangling-link", &format!("{BAKE} --out {{d}}/db.pvs"), &["db.pvs", "link to nothing"])
            .setup(|d| link(d, "db.pvs", "nothing", false))
            .check(|d, _| absent(&d.join("nothing"))),
        m45("bake-out-link-to-folder", &format!("{BAKE} --out {{d}}/db.pvs"), &["db.pvs", "directory"])
            .file("sub/keep", "x")
            .setup(|d| link(d, "db.pvs", "sub", false)),
        m45("bake-out-stdout", &format!("{BAKE} --out -"), &["--out", "standard output"]),
        m45("bake-out-link-to-a-file", &format!("{BAKE} --out {{d}}/db.pvs"), &["db.pvs", "symbolic link to a file"])
            .file("victim", "do not touch")
            .setup(|d| link(d, "db.pvs", "victim", false)),
        m45("bake-sidecar-is-a-fifo", &format!("{BAKE} --out {{d}}/db.pvs"), &["db.pvs.json", "FIFO"])
            .setup(|d| fifo(d, "db.pvs.json")),
        m45("bake-full-disk-keeps-old-database", &format!("{BAKE} --out {{d}}/db.pvs"), &["db.pvs", "too large"])
            .file("db.pvs", pvs.clone())
            .file_size_limit(1),
        old_frame(m45("trace-full-disk-keeps-old-frame", &format!("{TRACE} --out {{d}}/o"), &["too large"]))
            .file_size_limit(1),
        old_frame(m45("trace-planted-temporary-links", &format!("{TRACE} --out {{d}}/o"), &[]))
            .file("victim", "do not touch")
            .setup(|d| {
                // Links at the names the old writer used (`.NAME.tmp-PID`), for the next pids.
                let me = std::process::id();
                for pid in me..me + 400 {
                    for n in ["color.exr", "color.png", "ids.exr", "stats.json"] {
                        std::os::unix::fs::symlink(d.join("victim"), d.join(format!("o/.{n}.tmp-{pid}"))).unwrap();
                    }
                }
            })
            .may_change("o/")
            .succeeds(|d, _| {
                let f = mirrorvis::output::read_frame(&d.join("o")).map_err(|e| e.to_string())?;
                if (f.width, f.height) != (8, 6) {
                    return Err(format!("the new frame is {}x{}", f.width, f.height));
                }
                Ok(())
            }),
        m45("trace-lock-is-a-link", &format!("{TRACE} --out {{d}}/o"), &[".o.lock"])
            .file("victim", "do not touch")
            .setup(|d| link(d, ".o.lock", "victim", false)),
        m45("trace-out-is-a-file", &format!("{TRACE} --out {{d}}/o"), &["--out", "is a file"]).file("o", "mine"),
        m45("trace-out-dev-null", &format!("{TRACE} --out /dev/null"), &["--out", "/dev/null"])
            .check(|_, _| still_char_device("/dev/null")),
        m45("trace-out-stdout", &format!("{TRACE} --out -"), &["--out", "standard output"]),
        objs(Case::new("export-obj-dev-null", "scene {d}/scene.toml --export-obj /dev/null", &["/dev/null", "device"]))
            .check(|_, _| still_char_device("/dev/null")),
        objs(Case::new("export-mtl-is-a-fifo", "scene {d}/scene.toml --export-obj {d}/x.obj", &["x.mtl", "FIFO"]))
            .setup(|d| fifo(d, "x.mtl")),
        Case::new("export-obj-onto-mtl-named-with-a-space", "scene {d}/scene.toml --export-obj", &["my mat.mtl"])
            .arg("{d}/my mat.obj")
            .file("scene.toml", OBJ_SCENE)
            .file("m.obj", spaced_obj)
            .file("my mat.mtl", MTL),
        cmp("compare-json-link-to-stdout", "--json {d}/L", &[])
            .setup(|d| std::os::unix::fs::symlink("/proc/self/fd/1", d.join("L")).unwrap())
            .succeeds(|d, _| {
                let m = std::fs::symlink_metadata(d.join("L")).map_err(|e| e.to_string())?;
                if m.file_type().is_symlink() {
                    Ok(())
                } else {
                    Err("the link was replaced".into())
                }
            }),
        cmp("compare-json-dash-is-stdout", "--json -", &[]).succeeds(|_, _| Ok(())),
        cmp("compare-json-link-to-a-file", "--json {d}/L", &["--json", "symbolic link to a file"])
            .file("victim", "do not touch")
            .setup(|d| link(d, "L", "victim", false)),
        cmp("compare-json-fifo-without-reader", "--json {d}/j", &["j", "no reader"]).setup(|d| fifo(d, "j")),
        cmp("compare-json-onto-a-folder", "--json {d}/r", &["--json", "directory"]),
        cmp("compare-json-onto-reference-stats", "--json {d}/r/stats.json", &["--json", "stats.json"])
            .file("r/stats.json", "{}"),
        classify("compare-json-onto-manifest", "--json {d}/scene.toml", &["--json", "scene.toml"]),
        classify("compare-json-onto-tolerances", "--json {d}/tolerances.toml", &["--json", "tolerances.toml"])
            .file("tolerances.toml", tolerances("", ("", ""))),
        classify("compare-diff-onto-reference-folder", "--diff {d}/r", &["--diff", "r/color.exr"]),
        two(
            "verify-json-onto-bake-report",
            "verify --size 8x8 --views 0 --pvs {d}/db.pvs --json {d}/db.pvs.json",
            &["--json", "db.pvs.json"],
        )
        .file("db.pvs", pvs.clone())
        .file("db.pvs.json", "{}"),
        two(
            "verify-json-onto-tolerances",
            "verify --size 8x8 --views 0 --pvs {d}/db.pvs --json {d}/tolerances.toml",
            &["--json", "tolerances.toml"],
        )
        .file("db.pvs", pvs.clone())
        .file("tolerances.toml", tolerances("", ("", ""))),
        m45("snapshot-failures-onto-references", "snapshot --failures {d}/snapshots", &["--failures", "snapshots"])
            .file("snapshots.toml", SPEC)
            .file("snapshots/front-trace-8x6-d1/color.exr", "x"),
        m45(
            "snapshot-json-onto-a-reference",
            "snapshot --failures {d}/f --json {d}/snapshots/front-trace-8x6-d1/color.exr",
            &["--json", "color.exr"],
        )
        .file("snapshots.toml", SPEC)
        .file("snapshots/front-trace-8x6-d1/color.exr", "x"),
        m45("snapshot-failures-onto-scene-folder", "snapshot --failures {d}", &["--failures", "scene.toml"])
            .file("snapshots.toml", SPEC),
        Case::new(
            "demo-out-holding-manifest",
            "demo --preset fast --manifest {d}/scene.toml --out {d}",
            &["--out", "scene.toml"],
        )
        .file("scene.toml", scene_text("mirror-45")),
    ]
}

const SPEC: &str = "[[cases]]\nview = \"front\"\nmode = \"trace\"\nsize = [8, 6]\ndepth = 1\nmax_unexplained_id_mismatch = 0.0\nmax_flip_mean = 0.0\n";

fn still_char_device(p: &str) -> Result<(), String> {
    use std::os::unix::fs::FileTypeExt;
    match std::fs::symlink_metadata(p) {
        Ok(m) if m.file_type().is_char_device() => Ok(()),
        _ => Err(format!("{p} is no longer a character device")),
    }
}

fn absent(p: &Path) -> Result<(), String> {
    if std::fs::symlink_metadata(p).is_ok() {
        Err(format!("{} was created", p.display()))
    } else {
        Ok(())
    }
}

/// Holds `{d}/.o.lock` locked (flock) for the rest of the test process, as a running writer.
fn hold_lock(d: &Path) {
    use std::os::fd::AsRawFd;
    let f = std::fs::File::create(d.join(".o.lock")).unwrap();
    // SAFETY: flock on a descriptor `f` owns.
    assert_eq!(unsafe { libc::flock(f.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) }, 0);
    std::mem::forget(f);
}

/// A folder is replaced as one unit: locked against a second writer, swapped in whole (the
/// old one intact on any failure), never a folder holding inputs or other folders.
pub fn folder_cases() -> Vec<Case> {
    let old_frame = |c: Case| {
        let mut c = c;
        c.files.extend(frame_files("o", &frame(4, 4, 1)));
        c.file("o/stats.json", "{\"old\": true}")
    };
    let pvs = baked().encode();
    vec![
        old_frame(m45("trace-second-writer-is-refused", &format!("{TRACE} --out {{d}}/o"), &["another mirrorvis run"]))
            .setup(hold_lock),
        old_frame(m45(
            "trace-out-holds-another-folder",
            &format!("{TRACE} --out {{d}}/o"),
            &["holds the folder 'keep'"],
        ))
        .file("o/keep/x", "mine"),
        m45("trace-out-is-the-scene-folder", &format!("{TRACE} --out {{d}}"), &["--out", "scene.toml"]),
        old_frame(m45(
            "trace-out-is-a-link-to-a-folder",
            &format!("{TRACE} --out {{d}}/L"),
            &["--out", "symbolic link"],
        ))
        .setup(|d| link(d, "L", "o", false)),
        m45("trace-out-dotdot", &format!("{TRACE} --out {{d}}/o/.."), &["--out"]).file("o/keep", "x"),
        m45("render-out-is-the-scene-folder", "render --view front --size 8x6 --out {d}", &["--out", "scene.toml"]),
        two(
            "walk-out-is-the-scene-folder",
            "walk --path down --mode brute --size 8x8 --out {d}",
            &["--out", "scene.toml"],
        ),
        two(
            "verify-report-is-a-file",
            "verify --size 8x8 --views 0 --pvs {d}/db.pvs --report {d}/rep",
            &["--report", "is a file"],
        )
        .file("db.pvs", pvs.clone())
        .file("rep", "mine"),
        two(
            "table1-out-holding-pvs",
            "table1 --size 8x8 --repeats 1 --pvs {d}/o/db.pvs --out {d}/o",
            &["--out", "db.pvs"],
        )
        .file("o/db.pvs", pvs.clone()),
        two("sweep-plot-is-the-scene-folder", "sweep --plot {d}", &["--plot", "scene.toml"]),
        old_frame(m45("trace-replaces-the-folder-whole", &format!("{TRACE} --out {{d}}/o"), &[]))
            .file("o/notes.txt", "mine")
            .may_change("o/")
            .succeeds(|d, _| {
                let f = mirrorvis::output::read_frame(&d.join("o")).map_err(|e| e.to_string())?;
                let s = std::fs::read_to_string(d.join("o/stats.json")).map_err(|e| e.to_string())?;
                let v: serde_json::Value = serde_json::from_str(&s).map_err(|e| e.to_string())?;
                if (f.width, f.height, f.ids.len()) != (8, 6, 2) || v["camera"]["width"] != 8 {
                    return Err("the folder mixes the old frame and the new".into());
                }
                if std::fs::read(d.join("o/notes.txt")).map_err(|e| e.to_string())? != b"mine" {
                    return Err("a file the command does not write was lost".into());
                }
                Ok(())
            }),
        old_frame(m45("trace-removes-a-killed-writers-leftovers", &format!("{TRACE} --out {{d}}/o"), &[]))
            .file(".o.new-killed/color.exr", "half")
            .file(".o.old-killed/color.exr", "old")
            .may_change("o/")
            .may_change(".o.")
            .succeeds(|d, _| {
                for n in [".o.new-killed", ".o.old-killed"] {
                    absent(&d.join(n))?;
                }
                Ok(())
            }),
    ]
}

fn view_named(case: &str, name: &str) -> Case {
    let text =
        format!("{}\n[views.\"{name}\"]\neye = [0.0, 0.0, 4.0]\ntarget = [0.0, 0.0, 0.0]\n", scene_text("mirror-45"));
    Case::new(case, "scene {d}/scene.toml", &["scene.toml", "views.", "plain name"]).file("scene.toml", text)
}

/// Names from manifests and specs become file names through one sanitiser or are refused.
pub fn name_cases() -> Vec<Case> {
    let path_named = format!(
        "{}\n[paths.\"../p\"]\nframes = 2\nkeyframes = [{{ eye = [0.0, 0.0, 4.0], target = [0.0, 0.0, 0.0] }}, {{ eye = [0.0, 0.1, 4.0], target = [0.0, 0.0, 0.0] }}]\n",
        scene_text("mirror-45")
    );
    let bad_view =
        format!("{}\n[views.\"../../x\"]\neye = [0.0, 0.0, 4.0]\ntarget = [0.0, 0.0, 0.0]\n", scene_text("mirror-45"));
    vec![
        view_named("view-parent-dirs", "../../../x"),
        view_named("view-absolute", "/abs/x"),
        view_named("view-slash", "a/b"),
        view_named("view-backslash", "a\\\\b"),
        view_named("view-empty", ""),
        view_named("view-dot", "."),
        view_named("view-nul", "a\\u0000b"),
        view_named("view-control-character", "a\\u0007b"),
        view_named("view-newline", "a\\nb"),
        view_named("view-leading-dash", "-rf"),
        view_named("view-hidden", ".x"),
        view_named("view-too-long", &"v".repeat(300)),
        Case::new("mirror-name-with-a-newline", "scene {d}/scene.toml", &["scene.toml", "mirrors[0].name"]).file(
            "scene.toml",
            scene_text("mirror-45").replacen("name = \"mirror\"", "name = \"m\\nmtllib /etc/passwd\"", 1),
        ),
        Case::new("path-parent-dirs", "scene {d}/scene.toml", &["scene.toml", "paths.", "plain name"])
            .file("scene.toml", path_named),
        Case::new(
            "demo-view-parent-dirs",
            "demo --preset fast --manifest {d}/scene.toml --out {d}/o",
            &["views.", "plain name"],
        )
        .file("scene.toml", bad_view.clone()),
        Case::new(
            "verify-report-view-parent-dirs",
            "verify --pvs {d}/x.pvs --report {d}/r {d}/scene.toml",
            &["views.", "plain name"],
        )
        .file("scene.toml", bad_view.clone()),
        Case::new("snapshot-view-parent-dirs", "snapshot {d}/scene.toml --failures {d}/f", &["views.", "plain name"])
            .file("scene.toml", bad_view)
            .file("snapshots.toml", SPEC),
        m45("snapshot-case-view-parent-dirs", "snapshot --failures {d}/f", &["snapshots.toml", "cases[0].view"])
            .file("snapshots.toml", SPEC.replace("\"front\"", "\"../../x\"")),
        m45("snapshot-case-view-absolute", "snapshot --failures {d}/f", &["snapshots.toml", "cases[0].view"])
            .file("snapshots.toml", SPEC.replace("\"front\"", "\"/tmp/x\"")),
        m45("snapshot-case-view-newline", "snapshot --failures {d}/f", &["snapshots.toml", "cases[0].view"])
            .file("snapshots.toml", SPEC.replace("\"front\"", "\"a\\nb\"")),
        // A view name within the 200-byte limit whose case folder (view-mode-size-depth) is past it.
        m45("snapshot-case-folder-name-too-long", "snapshot --failures {d}/f", &["snapshots.toml", "folder name"])
            .file("snapshots.toml", SPEC.replace("\"front\"", &format!("\"{}\"", "v".repeat(195)))),
    ]
}

/// The diffuse cache entry's name for mirror-45 (computed by loading it once, with a cache).
fn diffuse_entry() -> String {
    static NAME: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    NAME.get_or_init(|| {
        let d = tempfile::tempdir().unwrap();
        let m = d.path().join("scene.toml");
        std::fs::write(&m, scene_text("mirror-45")).unwrap();
        let cache = d.path().join("c");
        let opts = mirrorvis::PrepareOptions { cache_dir: Some(cache.clone()), ..Default::default() };
        mirrorvis::World::load(&m, &opts).unwrap();
        let e = std::fs::read_dir(&cache).unwrap().next().unwrap().unwrap();
        format!(".cache/{}", e.file_name().to_string_lossy())
    })
    .clone()
}

/// A valid diffuse cache entry for mirror-45, as written by a first run.
fn diffuse_bytes() -> Vec<u8> {
    static BYTES: std::sync::OnceLock<Vec<u8>> = std::sync::OnceLock::new();
    BYTES
        .get_or_init(|| {
            let d = tempfile::tempdir().unwrap();
            let m = d.path().join("scene.toml");
            std::fs::write(&m, scene_text("mirror-45")).unwrap();
            let cache = d.path().join("c");
            let opts = mirrorvis::PrepareOptions { cache_dir: Some(cache.clone()), ..Default::default() };
            mirrorvis::World::load(&m, &opts).unwrap();
            let e = std::fs::read_dir(&cache).unwrap().next().unwrap().unwrap();
            std::fs::read(e.path()).unwrap()
        })
        .clone()
}

/// Inputs read through the checked reader: FIFOs, devices and folders where a file is read are
/// refused (or, for a cache entry, passed over and recomputed), never hung on.
pub fn special_read_cases() -> Vec<Case> {
    let pvs = baked().encode();
    let spaced = "mtllib my mat.mtl\nv 0 0 0\nv 1 0 0\nv 1 0 1\nv 0 0 1\nusemtl red\nf 1 2 3 4\n";
    let entry = diffuse_entry();
    let entry_fifo = |d: &Path| {
        std::fs::create_dir_all(d.join(".cache")).unwrap();
        fifo(d, &diffuse_entry());
    };
    vec![
        m45("diffuse-cache-entry-is-a-fifo", &format!("{TRACE} --out {{d}}/o"), &[&entry[7..], "FIFO"])
            .setup(entry_fifo)
            .may_change("o/")
            .succeeds(|_, _| Ok(())),
        m45("diffuse-cache-entry-is-a-folder", &format!("{TRACE} --out {{d}}/o"), &["directory"])
            .setup(|d| std::fs::create_dir_all(d.join(diffuse_entry())).unwrap())
            .may_change("o/")
            .succeeds(|_, _| Ok(())),
        two("bake-report-is-a-fifo", "verify --size 8x8 --views 0 --pvs {d}/db.pvs", &["db.pvs.json", "FIFO"])
            .file("db.pvs", pvs.clone())
            .setup(|d| fifo(d, "db.pvs.json")),
        two("bake-report-is-a-folder", "verify --size 8x8 --views 0 --pvs {d}/db.pvs", &["db.pvs.json", "directory"])
            .file("db.pvs", pvs.clone())
            .file("db.pvs.json/keep", "x"),
        classify("tolerances-is-a-fifo", "", &["tolerances.toml", "FIFO"]).setup(|d| fifo(d, "tolerances.toml")),
        classify("tolerances-is-a-folder", "", &["tolerances.toml", "directory"]).file("tolerances.toml/keep", "x"),
        with_file(classify("stats-json-is-a-fifo", "", &["stats.json", "FIFO"]), "r/stats.json", "").setup(|d| {
            std::fs::remove_file(d.join("r/stats.json")).unwrap();
            fifo(d, "r/stats.json")
        }),
        Case::new("mtl-named-with-a-space-is-a-fifo", "scene {d}/scene.toml", &["my mat.mtl", "FIFO"])
            .file("scene.toml", OBJ_SCENE)
            .file("m.obj", spaced)
            .setup(|d| fifo(d, "my mat.mtl")),
        Case::new("mtl-is-dev-zero", "scene {d}/scene.toml", &["/dev/zero", "device"])
            .file("scene.toml", OBJ_SCENE)
            .file("m.obj", QUAD.replace("mtllib m.mtl", "mtllib /dev/zero")),
        Case::new("mtl-is-a-folder", "scene {d}/scene.toml", &["m.mtl", "directory"])
            .file("scene.toml", OBJ_SCENE)
            .file("m.obj", QUAD)
            .file("m.mtl/keep", "x"),
        m45("snapshot-reference-is-a-fifo", "snapshot --failures {d}/f", &["snapshots failed"])
            .file("snapshots.toml", SPEC)
            .setup(|d| {
                std::fs::create_dir_all(d.join("snapshots/front-trace-8x6-d1")).unwrap();
                fifo(d, "snapshots/front-trace-8x6-d1/color.exr")
            }),
        two("database-is-a-fifo-for-verify", "verify --size 8x8 --views 0 --pvs {d}/db.pvs", &["db.pvs", "FIFO"])
            .setup(|d| fifo(d, "db.pvs")),
    ]
}

/// An OBJ with one polygon of `n` vertices on a circle of radius `r`.
fn polygon(n: usize, r: f64) -> String {
    let mut s = String::with_capacity(n * 40);
    for k in 0..n {
        let a = k as f64 * std::f64::consts::TAU / n as f64;
        s += &format!("v {} 0 {}\n", r * a.cos(), r * a.sin());
    }
    s += "f";
    for k in 1..=n {
        s += &format!(" {k}");
    }
    s + "\n"
}

/// Every count, size and depth from a file or flag is budgeted before it allocates.
pub fn budget_cases() -> Vec<Case> {
    let spec = |size: &str, depth: &str, mode: &str| {
        format!("[[cases]]\nview = \"front\"\nmode = \"{mode}\"\nsize = {size}\ndepth = {depth}\nmax_unexplained_id_mismatch = 0.0\nmax_flip_mean = 0.0\n")
    };
    let snap = |name: &str, text: String, expect: &[&str]| {
        m45(name, "snapshot --failures {d}/f", expect).file("snapshots.toml", text)
    };
    let poly = |name: &str, n: usize, expect: &[&str]| {
        Case::new(name, "scene {d}/scene.toml", expect)
            .file("scene.toml", "name = \"o\"\n[geometry]\nobj = \"m.obj\"\n")
            .file("m.obj", polygon(n, 1.0))
    };
    vec![
        snap("snapshot-size-100000", spec("[100000, 100000]", "1", "trace"), &["snapshots.toml", "cases[0].size"]),
        snap("snapshot-size-zero", spec("[0, 6]", "1", "trace"), &["snapshots.toml", "cases[0].size"]),
        snap("snapshot-size-negative", spec("[-1, 6]", "1", "trace"), &["snapshots.toml", "size"]),
        snap("snapshot-size-one-side", spec("[8]", "1", "trace"), &["snapshots.toml", "size"]),
        snap("snapshot-depth-u32-max", spec("[8, 6]", "4294967295", "trace"), &["snapshots.toml", "cases[0].depth"]),
        snap("snapshot-depth-negative", spec("[8, 6]", "-1", "trace"), &["snapshots.toml", "depth"]),
        snap("snapshot-depth-5-raster", spec("[8, 6]", "5", "brute"), &["snapshots.toml", "cases[0].depth"]),
        snap("snapshot-frame-over-memory", spec("[16384, 16384]", "64", "trace"), &["snapshots.toml", "limit"]),
        snap("snapshot-10001-cases", spec("[8, 6]", "1", "trace").repeat(10_001), &["snapshots.toml", "cases"]),
        snap(
            "snapshot-duplicate-case",
            spec("[8, 6]", "1", "trace").repeat(2),
            &["snapshots.toml", "cases[1]", "second case"],
        ),
        classify("compare-depth-u32-max", "--depth 4294967295", &["--depth"]),
        classify("compare-depth-65", "--depth 65", &["--depth"]),
        poly("polygon-of-a-million-vertices", 1_000_000, &["m.obj", "1000000 vertices"]),
        poly("polygon-of-70000-vertices", 70_000, &["m.obj", "70000 vertices"]),
        poly("polygon-of-60000-vertices-subdivided", 60_000, &["scene.toml", "shading.subdivision", "limit"]),
    ]
}

/// A closed or full stdout: a quiet exit (141) on a closed pipe, a clear error on a full one,
/// never a panic.
pub fn closed_output_cases() -> Vec<Case> {
    let pvs = baked().encode();
    let quiet = |_: &Path, err: &str| if err.contains("error") { Err(format!("not quiet: {err}")) } else { Ok(()) };
    let cmp = |name: &str, args: &str, expect: &[&str], out: Stdout| {
        let mut c = Case::new(name, &format!("compare {{d}}/r {{d}}/t {args}"), expect).stdout(out);
        c.files.extend(frame_files("r", &frame(8, 6, 2)));
        c.files.extend(frame_files("t", &frame(8, 6, 2)));
        c
    };
    vec![
        m45("scene-to-dev-full", "scene", &["stdout", "No space left"]).stdout(Stdout::Full),
        m45("scene-json-to-dev-full", "scene --json", &["stdout", "No space left"]).stdout(Stdout::Full),
        m45("scene-lint-to-dev-full", "scene --lint", &["stdout", "No space left"]).stdout(Stdout::Full),
        m45("scene-to-closed-pipe", "scene", &[]).stdout(Stdout::Closed).check(quiet),
        m45("scene-json-to-closed-pipe", "scene --json", &[]).stdout(Stdout::Closed).check(quiet),
        Case::new("inspect-to-dev-full", "inspect {d}/db.pvs", &["stdout", "No space left"])
            .file("db.pvs", pvs.clone())
            .stdout(Stdout::Full),
        Case::new("inspect-to-closed-pipe", "inspect {d}/db.pvs", &[])
            .file("db.pvs", pvs.clone())
            .stdout(Stdout::Closed)
            .check(quiet),
        cmp("compare-to-dev-full", "", &["stdout", "No space left"], Stdout::Full),
        cmp("compare-to-closed-pipe", "", &[], Stdout::Closed).check(quiet),
        cmp("compare-json-dash-to-dev-full", "--json -", &["No space left"], Stdout::Full),
        Case::new("help-to-dev-full", "--help", &[]).stdout(Stdout::Full),
        Case::new("version-to-closed-pipe", "--version", &[]).stdout(Stdout::Closed),
    ]
}

/// Caches are content-addressed and self-checking: a damaged, edited or foreign entry is never
/// served — it is recomputed (the run succeeds and the entry is made again).
pub fn cache_cases() -> Vec<Case> {
    let good = diffuse_bytes();
    let entry = diffuse_entry();
    let remade = |d: &Path, err: &str| {
        let e = std::fs::read(d.join(diffuse_entry())).map_err(|e| e.to_string())?;
        if e != diffuse_bytes() {
            return Err("the entry was not made again".into());
        }
        if !err.contains("recomputing") {
            return Err("no warning that the entry was recomputed".into());
        }
        Ok(())
    };
    let case = |name: &str, bytes: Vec<u8>, expect: &[&str]| {
        m45(name, &format!("{TRACE} --out {{d}}/o"), expect)
            .file(&entry, bytes)
            .may_change("o/")
            .may_change(".cache/")
            .succeeds(remade)
    };
    let mut flipped = good.clone();
    let at = flipped.len() / 2;
    flipped[at] ^= 1;
    let mut other_key = good.clone();
    other_key[8] = if other_key[8] == b'0' { b'1' } else { b'0' };
    vec![
        case("diffuse-entry-edited", flipped, &["checksum"]),
        case("diffuse-entry-truncated", good[..good.len() - 5].to_vec(), &["size mismatch"]),
        case("diffuse-entry-of-another-key", other_key, &["key mismatch"]),
        case("diffuse-entry-empty", Vec::new(), &["bad magic"]),
        m45("diffuse-entry-is-a-link-to-dev-zero", &format!("{TRACE} --out {{d}}/o"), &["device"])
            .setup(|d| {
                std::fs::create_dir_all(d.join(".cache")).unwrap();
                std::os::unix::fs::symlink("/dev/zero", d.join(diffuse_entry())).unwrap()
            })
            .may_change("o/")
            .succeeds(|_, _| still_char_device("/dev/zero")),
    ]
}

/// Values read from files are validated like the manifest's (finite, in range, named).
pub fn value_cases() -> Vec<Case> {
    let tol = |name: &str, classify_line: &str, raster: (&str, &str), expect: &[&str]| {
        let mut e = vec!["tolerances.toml"];
        e.extend_from_slice(expect);
        classify(name, "", &e).file("tolerances.toml", tolerances(classify_line, raster))
    };
    let cam = |name: &str, f: fn(&mut serde_json::Value), expect: &[&str]| {
        let mut e = vec!["stats.json", "camera"];
        e.extend_from_slice(expect);
        with_file(classify(name, "", &e), "r/stats.json", stats(f))
    };
    let snap = |name: &str, from: &str, to: &str, expect: &[&str]| {
        let mut e = vec!["snapshots.toml"];
        e.extend_from_slice(expect);
        m45(name, "snapshot --failures {d}/f", &e).file("snapshots.toml", SPEC.replacen(from, to, 1))
    };
    let (db, report) = baked_with_report();
    let bytes = db.encode();
    let mut r = serde_json::to_value(report).unwrap();
    r["database_xxh3"] = format!("{:032x}", xxhash_rust::xxh3::xxh3_128(&bytes)).into();
    r["direct_seconds"] = (-1.0).into();
    let negative_report = serde_json::to_vec(&r).unwrap();
    let no = ("", "");
    vec![
        tol("tolerance-edge-delta-nan", "edge_delta_px = nan", no, &["classify.edge_delta_px"]),
        tol("tolerance-edge-delta-negative", "edge_delta_px = -1.0", no, &["classify.edge_delta_px"]),
        tol("tolerance-edge-delta-inf", "edge_delta_px = inf", no, &["classify.edge_delta_px"]),
        tol("tolerance-edge-delta-huge", "edge_delta_px = 1e9", no, &["classify.edge_delta_px"]),
        tol("tolerance-tie-epsilon-nan", "tie_epsilon = nan", no, &["classify.tie_epsilon"]),
        tol("tolerance-tie-epsilon-negative", "tie_epsilon = -1e-6", no, &["classify.tie_epsilon"]),
        tol("tolerance-tie-epsilon-one", "tie_epsilon = 1.0", no, &["classify.tie_epsilon"]),
        tol(
            "tolerance-bound-nan",
            "",
            ("max_tie_rate = 0.0", "max_tie_rate = nan"),
            &["raster_vs_tracer[0].max_tie_rate"],
        ),
        tol(
            "tolerance-measured-negative",
            "",
            ("edge_rate = 0.0,", "edge_rate = -1.0,"),
            &["raster_vs_tracer[0].measured.edge_rate"],
        ),
        tol("tolerance-size-zero", "", ("size = [8, 8]", "size = [0, 8]"), &["raster_vs_tracer[0].size"]),
        tol("tolerance-depth-99", "", ("depths = [1]", "depths = [99]"), &["raster_vs_tracer[0].depths"]),
        tol("tolerance-no-views", "", ("views = [\"*\"]", "views = []"), &["raster_vs_tracer[0].views"]),
        tol("tolerance-unknown-field", "edge_delta = 0.1", no, &["edge_delta"]),
        classify("tolerance-not-toml", "", &["tolerances.toml"]).file("tolerances.toml", "[classify\n"),
        cam("camera-target-equals-eye", |c| c["target"] = serde_json::json!([0.0, 0.0, 4.0]), &["target equals eye"]),
        cam("camera-up-zero", |c| c["up"] = serde_json::json!([0.0, 0.0, 0.0]), &["up"]),
        cam("camera-up-along-view", |c| c["up"] = serde_json::json!([0.0, 0.0, 1.0]), &["up"]),
        cam("camera-vfov-zero", |c| c["vfov_deg"] = 0.0.into(), &["vfov"]),
        cam("camera-vfov-null", |c| c["vfov_deg"] = serde_json::Value::Null, &[]),
        cam("camera-near-negative", |c| c["near"] = (-1.0).into(), &["near"]),
        cam("camera-eye-1e30", |c| c["eye"] = serde_json::json!([1e30, 0.0, 0.0]), &["too large"]),
        cam("camera-other-size", |c| c["width"] = 16.into(), &["16x6", "8x6"]),
        cam("camera-missing", |c| *c = serde_json::Value::Null, &[]),
        with_file(classify("stats-json-not-json", "", &["stats.json", "not JSON"]), "r/stats.json", "{camera"),
        classify("max-real-rate-negative", "--max-real-rate=-1", &["--max-real-rate"]),
        classify("max-real-rate-nan", "--max-real-rate NaN", &["--max-real-rate"]),
        classify("max-real-rate-above-one", "--max-real-rate 2", &["--max-real-rate"]),
        snap("snapshot-flip-bound-nan", "max_flip_mean = 0.0", "max_flip_mean = nan", &["cases[0].max_flip_mean"]),
        snap(
            "snapshot-unexplained-bound-inf",
            "max_unexplained_id_mismatch = 0.0",
            "max_unexplained_id_mismatch = inf",
            &["cases[0].max_unexplained_id_mismatch"],
        ),
        snap(
            "snapshot-real-bound-negative",
            "max_flip_mean = 0.0",
            "max_flip_mean = 0.0\nmax_real_rate = -1.0",
            &["cases[0].max_real_rate"],
        ),
        snap(
            "snapshot-classify-delta-nan",
            "[[cases]]",
            "[classify]\nedge_delta_px = nan\n[[cases]]",
            &["classify.edge_delta_px"],
        ),
        Case::new("database-of-another-near", "inspect {d}/db.pvs --manifest {d}/scene.toml", &["db.pvs", "stale"])
            .file("scene.toml", scene_text("two-mirrors").replacen("[geometry]", "near = 0.05\n[geometry]", 1))
            .file("db.pvs", bytes.clone()),
        two(
            "bake-report-negative-seconds",
            "verify --size 8x8 --views 0 --pvs {d}/db.pvs",
            &["db.pvs.json", "direct_seconds"],
        )
        .file("db.pvs", bytes.clone())
        .file("db.pvs.json", negative_report),
    ]
}

/// Float precision is a checked property: coordinates beyond what f32 resolves at the scene's
/// size are refused with that reason.
pub fn precision_cases() -> Vec<Case> {
    let moved = |name: &str, scene: &str, line: &str| {
        Case::new(name, "scene {d}/scene.toml", &["scene.toml", "geometry.scale/translate", "float precision"])
            .file("scene.toml", scene_text(scene).replacen("[geometry]\n", &format!("[geometry]\n{line}\n"), 1))
    };
    let far_obj = |name: &str, offset: f64, expect: &[&str]| {
        let obj = (0..4)
            .map(|k| {
                let (x, z) = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)][k];
                format!("v {} {} {}\n", offset + x, offset, offset + z)
            })
            .collect::<String>()
            + "f 1 2 3 4\n";
        Case::new(name, "scene {d}/scene.toml", expect)
            .file("scene.toml", "name = \"o\"\n[geometry]\nobj = \"m.obj\"\n")
            .file("m.obj", obj)
    };
    let tiny_obj = "v 0 0 0\nv 1e-12 0 0\nv 1e-12 0 1e-12\nv 0 0 1e-12\nf 1 2 3 4\n";
    vec![
        moved("translate-1e7", "mirror-45", "translate = [1e7, 0, 0]"),
        moved("translate-3e7", "mirror-45", "translate = [3e7, 0, 0]"),
        moved("translate-1e6-two-mirrors", "two-mirrors", "translate = [1e6, 1e6, 1e6]"),
        moved("translate-negative-1e7", "mirror-45", "translate = [0, -1e7, 0]"),
        moved("scale-1e-12", "mirror-45", "scale = 1e-12"),
        moved("scale-1e12", "mirror-45", "scale = 1e12"),
        moved("scale-1e-3-translate-1e4", "mirror-45", "scale = 1e-3\ntranslate = [1e4, 0, 0]"),
        Case::new("view-eye-at-1e7", "scene {d}/scene.toml", &["scene.toml", "views.far", "float precision"]).file(
            "scene.toml",
            format!("{}\n[views.far]\neye = [1e7, 0.0, 4.0]\ntarget = [0.0, 0.0, 0.0]\n", scene_text("mirror-45")),
        ),
        Case::new("view-region-at-1e7", "scene {d}/scene.toml", &["scene.toml", "view_region", "float precision"])
            .file("scene.toml", scene_text("two-mirrors").replace("max = [0.8, 1.5, 3.5]", "max = [1e7, 1.5, 3.5]")),
        m45(
            "flag-eye-at-1e7",
            "trace --eye 1e7,0,4 --target 0,0,0 --size 8x6 --out {d}/o",
            &["--eye", "float precision"],
        ),
        far_obj("obj-coordinates-at-1e8", 1e8, &["scene.toml", "geometry.obj", "float precision"]),
        Case::new("obj-coordinates-at-1e-12", "scene {d}/scene.toml", &["geometry.obj", "float precision"])
            .file("scene.toml", "name = \"o\"\n[geometry]\nobj = \"m.obj\"\n")
            .file("m.obj", tiny_obj),
    ]
}
